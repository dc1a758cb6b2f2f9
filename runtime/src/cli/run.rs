//! `astron run --config C [--report FILE]`, and with `--replay IN.mcap` the same runtime
//! against a recording.

use std::path::PathBuf;

use runtime::replay::{ReplayPace, ReplayRun};

/// Command-line options of `astron run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// Runtime configuration (TOML, DESIGN.md §4).
    #[arg(long)]
    pub config: PathBuf,
    /// Write what was executed (steps, outcomes, times) as JSON to this file on exit.
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
    /// Replay mode: take the inputs from this recording instead of the topics, and open no
    /// iceoryx2 port (`runtime::replay`).
    #[arg(long, value_name = "IN.mcap")]
    pub replay: Option<PathBuf>,
    /// Replay mode: write the commands produced (`base/cmd_vel`, `hri/request`, `camera/gaze`)
    /// to this MCAP file.
    #[arg(long, value_name = "OUT.mcap", requires = "replay")]
    pub out_commands: Option<PathBuf>,
    /// Replay mode: `virtual` steps a virtual clock tick by tick without sleeping and plans
    /// in the loop thread (deterministic: the same recording gives the same commands, bit for
    /// bit); `realtime` runs the loop at wall-clock speed with the worker thread, as on the
    /// robot (for latency measurements).
    #[arg(long, value_enum, default_value_t = PaceArg::Virtual, requires = "replay")]
    pub pace: PaceArg,
    /// Replay mode: replay the valid prefix of a damaged recording instead of refusing it.
    #[arg(long, requires = "replay")]
    pub salvage: bool,
    /// The iceoryx2 root (not used with --replay, which opens no port).
    #[command(flatten)]
    pub ipc: super::IpcArgs,
}

/// How a replay advances time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PaceArg {
    /// A virtual clock, one control period per tick, no sleeping; planning in the loop thread.
    Virtual,
    /// The recording's time base at wall-clock speed; planning in the worker thread.
    Realtime,
}

/// Runs the runtime on the topics, or against the recording of `--replay`; returns whether
/// the task was done.
pub fn run(args: &RunArgs) -> anyhow::Result<bool> {
    let report = args.report.as_deref();
    let Some(recording) = &args.replay else {
        return Ok(runtime::onboard::run(&args.config, report, &args.ipc.open()?)?);
    };
    let pace = match args.pace {
        PaceArg::Virtual => ReplayPace::Virtual,
        PaceArg::Realtime => ReplayPace::Realtime,
    };
    Ok(runtime::replay::run(
        &args.config,
        recording,
        ReplayRun {
            pace,
            salvage: args.salvage,
            out_commands: args.out_commands.as_deref(),
            report,
        },
    )?)
}
