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
    /// Serve a Foxglove live view (WebSocket, Foxglove's protocol) on ADDR, by default
    /// 127.0.0.1:8765 (this machine only): the scan, transforms, pose, scene, log and the raw
    /// topics, from a thread of its own that never blocks the loop. Not with --replay.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = runtime::foxglove::live::DEFAULT_ADDR,
          conflicts_with = "replay")]
    pub foxglove: Option<std::net::SocketAddr>,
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
        let ipc = args.ipc.open()?;
        let (live, tap) = match args.foxglove {
            Some(addr) => {
                // 640 k cells: a 40 × 40 m floor at 5 cm; two 2.5 MB buffers, made here once.
                let (tap, feed) = runtime::onboard::field_tap::field_tap(640_000, 2.0);
                (Some(start_live_view(&args.config, addr, &ipc, feed)?), Some(tap))
            }
            None => (None, None),
        };
        let done = runtime::onboard::run_with(&args.config, report, &ipc, tap)?;
        if let Some(live) = live {
            let stats = live.stop();
            tracing::info!(
                "Foxglove live view: {} frame(s) taken, {} message(s) sent, {} left out by its rates",
                stats.received,
                stats.sent,
                stats.throttled
            );
        }
        return Ok(done);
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

/// The live view of the robot `config` names, its scenario's walls drawn under the objects.
fn start_live_view(
    config: &std::path::Path,
    addr: std::net::SocketAddr,
    ipc: &runtime::transport::IpcRoot,
    field: runtime::onboard::field_tap::FieldFeed,
) -> anyhow::Result<runtime::foxglove::live::LiveView> {
    use runtime::foxglove::{live, Outline};
    let config = runtime::config::RuntimeConfig::load(config)?;
    // The walls are a picture only: a scenario that does not load leaves the scene without them
    // (the runtime itself reports the scenario's errors).
    let outline = planner::scenario::load_scenario(&config.scenario)
        .map(|world| Outline::of_world(&world))
        .unwrap_or_default();
    let view = live::LiveView::start(
        live::LiveOptions {
            addr,
            robot: config.robot.clone(),
            frames: config.frames.clone(),
            outline,
            field: Some(field),
        },
        ipc,
    )?;
    tracing::info!(
        "Foxglove live view on ws://{} (open it in Foxglove: Open connection)",
        view.addr()
    );
    Ok(view)
}
