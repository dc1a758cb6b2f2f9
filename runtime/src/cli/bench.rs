//! `astron bench latency [--profile strict|ci] [--budgets B] [--config C] [--recording R]
//! [--cpu N] [--json]`:
//! the control loop at real-time pace against a recording, its histograms held to a budget.
//! Without `--budgets`, `--config` or `--recording` it uses the files bundled into the binary
//! (`runtime::bundled`), so an installed `astron` measures without a source tree.

use std::path::PathBuf;

use runtime::bundled;
use runtime::replay::latency::{self, BudgetProfile, LatencyBudgets, RuntimeSource};
use runtime::replay::RecordingSource;

/// Command-line options of `astron bench`.
#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// What to measure.
    #[command(subcommand)]
    pub bench: Bench,
}

/// The benchmarks.
#[derive(Debug, clap::Subcommand)]
pub enum Bench {
    /// The control loop against a recording at real-time pace; histograms and budgets.
    Latency(LatencyArgs),
}

/// Command-line options of `astron bench latency`.
#[derive(Debug, clap::Args)]
pub struct LatencyArgs {
    /// Budgets file (TOML) [default: the bundled fixtures/config/latency-budgets.toml].
    #[arg(long)]
    pub budgets: Option<PathBuf>,
    /// Budget profile: `strict` (the goals) or `ci` (loose, for a shared machine).
    #[arg(long, value_enum, default_value_t = ProfileArg::Strict)]
    pub profile: ProfileArg,
    /// Runtime configuration (scenario, rates, limits) [default: the bundled
    /// fixtures/config/cafe-demo.toml and its scenario].
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Recording whose inputs feed the loop [default: the bundled
    /// fixtures/recordings/cafe-demo.mcap].
    #[arg(long)]
    pub recording: Option<PathBuf>,
    /// Pin the loop thread to this CPU (as `control.cpu` does for `astron run`).
    #[arg(long, value_name = "N")]
    pub cpu: Option<usize>,
    /// Print the result as one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// Which budget of the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ProfileArg {
    /// The goals of the onboard-runtime issue.
    Strict,
    /// Loose, for a shared CI machine.
    Ci,
}

/// `astron bench …`; returns whether the budget was met.
pub fn run(args: &BenchArgs) -> anyhow::Result<bool> {
    let Bench::Latency(args) = &args.bench;
    runtime::platform::os::install_termination_handler();
    let budgets = match &args.budgets {
        Some(path) => LatencyBudgets::load(path)?,
        None => LatencyBudgets::bundled()?,
    };
    let profile = match args.profile {
        ProfileArg::Strict => BudgetProfile::Strict,
        ProfileArg::Ci => BudgetProfile::Ci,
    };
    let budget = budgets.profile(profile);
    let runtime = match &args.config {
        Some(path) => RuntimeSource::File(path),
        None => RuntimeSource::Bundled,
    };
    let recording = match &args.recording {
        Some(path) => RecordingSource::File(path),
        None => RecordingSource::Memory {
            name: bundled::CAFE_RECORDING_NAME,
            bytes: bundled::CAFE_RECORDING,
        },
    };
    let run = latency::measure(runtime, recording, budget, args.cpu)?;
    let misses = latency::check(&run.stats, budget);
    if args.json {
        println!("{}", latency::json_report(&run, profile, budget, &misses));
    } else {
        print!("{}", latency::report(&run, profile, budget, &misses));
    }
    Ok(misses.is_empty())
}
