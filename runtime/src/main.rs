//! `astron`: the onboard runtime's command line.
//!
//! Exit codes: 0 success; 1 bad input (the message names the file, the position and the field);
//! 2 the planner found no strategy that reaches the goal, or a run ended without its task done.

mod cli;

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use cli::Outcome;

/// astron: action-graph planning and the onboard runtime for service robots.
#[derive(Debug, Parser)]
#[command(name = "astron", version)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Build the action graph of a scenario and print every strategy and the best plan.
    Plan(cli::plan::PlanArgs),
    /// Multimodal potential field of an approach task: destination, path, expected reliabilities.
    Approach(cli::approach::ApproachArgs),
    /// The whole stack in simulation, each part its own process, under a supervisor.
    Demo(cli::demo::DemoArgs),
    /// The onboard runtime: control loop, action-graph worker, executor.
    Run(cli::run::RunArgs),
    /// The base driver process: command watchdog, limits, (simulated) wheels.
    BaseDriver(cli::base_driver::BaseDriverArgs),
    /// The ROS 2 bridge over Zenoh: ROS topics ↔ astron's topics, fleet access.
    Bridge(cli::bridge::BridgeArgs),
    /// The simulated world process: laser, persons, semantic map, HRI executive.
    SimWorld(cli::sim_world::SimWorldArgs),
    /// Record every topic into an MCAP file.
    Record(cli::recording::RecordArgs),
    /// Publish a recording back into the topics (hardware-in-loop replay).
    Replay(cli::recording::ReplayArgs),
    /// Recording → JSON-encoded MCAP for general viewers, or for Foxglove (--foxglove).
    Export(cli::recording::ExportArgs),
    /// An unfinished recording (killed recorder) → a finished one with summary and indexes.
    Recover(cli::recording::RecoverArgs),
    /// Measurements against budgets (exit 2 when a budget is missed).
    Bench(cli::bench::BenchArgs),
    /// Give the running runtime a task, cancel it, or follow its status.
    Task(cli::task::TaskArgs),
    /// Replace the running runtime's static map: publish a nav2 map on the `map` topic.
    Map(cli::map::MapArgs),
    /// A Foxglove live view of a running robot's topics, as a process of its own.
    View(cli::view::ViewArgs),
}

fn main() -> ExitCode {
    // Usage errors exit 1 like every other bad input; 2 means "no strategy reaches the goal".
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(error) => {
            let _ = error.print();
            return ExitCode::from(if error.use_stderr() { 1 } else { 0 });
        }
    };
    // Process logs go through one non-blocking writer; a bad RUST_LOG is bad input.
    let logging = match runtime::platform::logging::init() {
        Ok(guard) => guard,
        Err(error) => {
            eprintln!("astron: {error}");
            return ExitCode::from(1);
        }
    };
    let done = Outcome::done_or_unreachable;
    let ran = |()| Outcome::Reached;
    let result = match cli.command {
        Command::Plan(args) => cli::plan::run(&args),
        Command::Approach(args) => cli::approach::run(&args),
        Command::Demo(args) => cli::demo::run(&args).map(done),
        Command::Run(args) => cli::run::run(&args).map(done),
        Command::BaseDriver(args) => cli::base_driver::run(&args).map(ran),
        Command::Bridge(args) => cli::bridge::run(&args).map(ran),
        Command::SimWorld(args) => cli::sim_world::run(&args).map(ran),
        Command::Record(args) => cli::recording::record(&args).map(ran),
        Command::Replay(args) => cli::recording::replay(&args).map(ran),
        Command::Export(args) => cli::recording::export(&args).map(ran),
        Command::Recover(args) => cli::recording::recover(&args).map(ran),
        Command::Bench(args) => cli::bench::run(&args).map(done),
        Command::Task(args) => cli::task::run(&args),
        Command::Map(args) => cli::map::run(&args).map(ran),
        Command::View(args) => cli::view::run(&args).map(ran),
    };
    // Queued log lines first, so the final message stays the last line.
    drop(logging);
    match result {
        Ok(Outcome::Reached) => ExitCode::SUCCESS,
        Ok(Outcome::Unreachable) => ExitCode::from(2),
        Err(error) => {
            eprintln!("astron: {error:#}");
            ExitCode::from(1)
        }
    }
}
