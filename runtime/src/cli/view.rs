//! `astron view --foxglove [ADDR]`: the Foxglove live view as a process of its own, beside a
//! running stack (a robot's runtime started without `--foxglove`, a replay into the topics),
//! until SIGINT / SIGTERM or `--duration`.

use std::path::PathBuf;
use std::time::Duration;

use runtime::config::{ranges, FramesConfig, RuntimeConfig};
use runtime::foxglove::live::{LiveOptions, LiveView, DEFAULT_ADDR};
use runtime::foxglove::Outline;
use runtime::platform::os;

/// Command-line options of `astron view`.
#[derive(Debug, clap::Args)]
pub struct ViewArgs {
    /// Where the view listens (Foxglove's WebSocket protocol); this machine only by default.
    #[arg(long, value_name = "ADDR", default_value = DEFAULT_ADDR)]
    pub foxglove: std::net::SocketAddr,
    /// Topic prefix (overrides the config's `robot`).
    #[arg(long)]
    pub robot: Option<String>,
    /// The runtime config: robot name, frames and mountings, and the scenario whose walls are
    /// drawn.
    #[arg(long, value_name = "C")]
    pub config: Option<PathBuf>,
    /// Draw this scenario's walls and map border (overrides the config's scenario).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Stop after this many seconds.
    #[arg(long, value_parser = super::within(ranges::RECORD_DURATION_S))]
    pub duration: Option<f64>,
    /// The iceoryx2 root.
    #[command(flatten)]
    pub ipc: super::IpcArgs,
}

/// Serves the view until stopped; prints what it did and what it cost.
pub fn run(args: &ViewArgs) -> anyhow::Result<()> {
    let config = args.config.as_deref().map(RuntimeConfig::load).transpose()?;
    let robot = args
        .robot
        .clone()
        .or_else(|| config.as_ref().map(|c| c.robot.clone()))
        .unwrap_or_else(|| "robot".to_string());
    let frames = config
        .as_ref()
        .map_or_else(FramesConfig::default, |c| c.frames.clone());
    let scenario = args
        .scenario
        .clone()
        .or_else(|| config.as_ref().map(|c| c.scenario.clone()));
    let outline = match &scenario {
        Some(path) => Outline::of_world(&planner::scenario::load_scenario(path)?),
        None => Outline::default(),
    };
    let _span = tracing::info_span!("view", robot = %robot).entered();
    os::install_termination_handler();
    let view = LiveView::start(
        LiveOptions {
            addr: args.foxglove,
            robot: robot.clone(),
            frames,
            outline,
            field: None,
        },
        &args.ipc.open()?,
    )?;
    tracing::info!("Foxglove live view of {robot} on ws://{}", view.addr());
    let start = os::monotonic_ns();
    let until = args.duration.map(|seconds| start + (seconds * 1e9) as u64);
    while !os::termination_requested() && until.is_none_or(|until| os::monotonic_ns() < until) {
        std::thread::sleep(Duration::from_millis(50));
    }
    let stats = view.stop();
    let seconds = (os::monotonic_ns() - start) as f64 * 1e-9;
    let cpu_seconds = os::process_cpu_ns() as f64 * 1e-9;
    tracing::info!(
        "{} frame(s) taken, {} message(s) sent, {} left out by its rates, {} refused; \
         cpu {:.2} s in {:.1} s ({:.1} % of a core)",
        stats.received,
        stats.sent,
        stats.throttled,
        stats.refused,
        cpu_seconds,
        seconds,
        100.0 * cpu_seconds / seconds.max(1e-9)
    );
    Ok(())
}
