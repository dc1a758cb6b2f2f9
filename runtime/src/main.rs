//! `astron`: the onboard runtime's command line.
//!
//! Exit codes: 0 success; 1 bad input (the message names the file, the position and the field);
//! 2 the planner found no strategy that reaches the goal, or a run ended without its task done.

mod cli;

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context as _;
use clap::{Parser, Subcommand, ValueEnum};
use planner::action_graph::ActionGraphParams;
use planner::knowledge::{load_knowledge, Knowledge};
use planner::methods::{self, Method};
use planner::world::{KnowledgeChoice, World};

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
    Plan(PlanArgs),
    /// Multimodal potential field of an approach task: destination, path, expected reliabilities.
    Approach(cli::approach::ApproachArgs),
    /// The whole stack in simulation, each part its own process, under a supervisor.
    Demo(runtime::processes::supervisor::DemoArgs),
    /// The onboard runtime: control loop, action-graph worker, executor.
    Run(runtime::onboard::RunArgs),
    /// The base driver process: command watchdog, limits, (simulated) wheels.
    BaseDriver(runtime::processes::base_driver::BaseDriverArgs),
    /// The simulated world process: laser, persons, semantic map, HRI executive.
    SimWorld(runtime::processes::sim_world::SimWorldArgs),
    /// Record every topic into an MCAP file.
    Record(runtime::processes::recorder::RecordArgs),
    /// Publish a recording back into the topics (hardware-in-loop replay).
    Replay(runtime::processes::recorder::ReplayArgs),
    /// Recording → JSON-encoded MCAP for general viewers.
    Export(runtime::processes::recorder::ExportArgs),
    /// Measurements against budgets (exit 2 when a budget is missed).
    Bench(runtime::replay::latency::BenchArgs),
}

#[derive(Debug, clap::Args)]
struct PlanArgs {
    /// Scenario file (JSON, DESIGN.md §4).
    scenario: PathBuf,
    /// Knowledge: `astron`, `wdag`, or a knowledge file; overrides the scenario's choice.
    #[arg(long)]
    knowledge: Option<String>,
    /// Planning method.
    #[arg(long, value_enum, default_value_t = MethodArg::ActionGraph)]
    method: MethodArg,
    /// Print the JSON report instead of text.
    #[arg(long)]
    json: bool,
    /// Build layers only as the search reaches them (action graph; reports the one strategy
    /// found).
    #[arg(long)]
    lazy: bool,
    /// Most world states to build before giving up.
    #[arg(long, value_name = "N", default_value_t = 4096)]
    max_states: usize,
    /// Also draw the map, the layers, every strategy and the plan to this SVG file.
    #[arg(long, value_name = "OUT")]
    svg: Option<PathBuf>,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum MethodArg {
    /// The multi-layer action graph.
    ActionGraph,
    /// One layer; interactable objects passable at their action's cost.
    PriorOnly,
    /// One layer; objects actions would clear already gone, no actions.
    PosteriorOnly,
    /// Fewest actions first, each checked on the motion of its state.
    Tamp,
    /// Navigation among movable obstacles.
    Namo,
}

impl From<MethodArg> for Method {
    fn from(method: MethodArg) -> Self {
        match method {
            MethodArg::ActionGraph => Method::ActionGraph,
            MethodArg::PriorOnly => Method::PriorOnly,
            MethodArg::PosteriorOnly => Method::PosteriorOnly,
            MethodArg::Tamp => Method::Tamp,
            MethodArg::Namo => Method::Namo,
        }
    }
}

/// What `plan` ended with.
enum Outcome {
    Reached,
    Unreachable,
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
    let result = match cli.command {
        Command::Plan(args) => plan(&args),
        Command::Approach(args) => cli::approach::run(&args),
        Command::Demo(args) => runtime::processes::supervisor::run(&args).map(done_or_unreachable),
        Command::Run(args) => runtime::onboard::run(&args).map(done_or_unreachable),
        Command::BaseDriver(args) => runtime::processes::base_driver::run(&args).map(|()| Outcome::Reached),
        Command::SimWorld(args) => runtime::processes::sim_world::run(&args).map(|()| Outcome::Reached),
        Command::Record(args) => runtime::processes::recorder::record(&args).map(|()| Outcome::Reached),
        Command::Replay(args) => runtime::processes::recorder::replay(&args).map(|()| Outcome::Reached),
        Command::Export(args) => runtime::processes::recorder::export(&args).map(|()| Outcome::Reached),
        Command::Bench(args) => runtime::replay::latency::run(&args).map(done_or_unreachable),
    };
    match result {
        Ok(Outcome::Reached) => ExitCode::SUCCESS,
        Ok(Outcome::Unreachable) => ExitCode::from(2),
        Err(error) => {
            eprintln!("astron: {error:#}");
            ExitCode::from(1)
        }
    }
}

/// A process that ends without its task done exits 2, like a plan that reaches nothing.
fn done_or_unreachable(done: bool) -> Outcome {
    if done {
        Outcome::Reached
    } else {
        Outcome::Unreachable
    }
}

pub(crate) fn resolve_knowledge(world: &World, argument: Option<&str>) -> anyhow::Result<Knowledge> {
    let choice = match argument {
        None => world.knowledge.clone(),
        Some("astron") => KnowledgeChoice::Astron,
        Some("wdag") => KnowledgeChoice::Wdag,
        Some(path) => KnowledgeChoice::File(PathBuf::from(path)),
    };
    match choice {
        KnowledgeChoice::Astron => Ok(Knowledge::astron()),
        KnowledgeChoice::Wdag => Ok(Knowledge::wdag()),
        KnowledgeChoice::File(path) => Ok(load_knowledge(&path)?),
    }
}

fn plan(args: &PlanArgs) -> anyhow::Result<Outcome> {
    let world = planner::scenario::load_scenario(&args.scenario)?;
    let knowledge = resolve_knowledge(&world, args.knowledge.as_deref())?;
    let method = Method::from(args.method);

    let started = Instant::now();
    let params = ActionGraphParams {
        lazy: args.lazy,
        max_states: args.max_states,
        ..ActionGraphParams::default()
    };
    let graph = methods::build(&world, &knowledge, method, &params)
        .with_context(|| format!("{}: building the action graph", args.scenario.display()))?;
    let built = Instant::now();
    let result = graph.plan(&knowledge);
    let planned = Instant::now();
    let execution = result
        .best_plan()
        .map(|plan| planner::executability::check_plan(&world, &knowledge, plan).map(|_| ()));

    let report = cli::plan_report::PlanReport::new(
        &world,
        &knowledge,
        method.name(),
        (
            graph.graph.layers.len(),
            graph.graph.node_count(),
            graph.graph.edge_count(),
        ),
        (
            (built - started).as_secs_f64() * 1e3,
            (planned - built).as_secs_f64() * 1e3,
        ),
        &result,
        execution.as_ref(),
    );
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", report.to_text(&knowledge));
    }
    if let Some(out) = &args.svg {
        let title = format!("{} · {}", world.name, method.name());
        write_file(
            out,
            &runtime::draw::render(&world, &graph.graph, &result, &knowledge, &title),
        )?;
    }
    Ok(if report.best.is_some() {
        Outcome::Reached
    } else {
        Outcome::Unreachable
    })
}

fn write_file(path: &Path, contents: &str) -> anyhow::Result<()> {
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).with_context(|| format!("creating {}", parent.display()))?;
    }
    std::fs::write(path, contents).with_context(|| format!("writing {}", path.display()))
}
