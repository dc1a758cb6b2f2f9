//! `astron base-driver --sim | --ros2 BRIDGE.toml [--config C] [--robot R] [--initial-pose x,y,yaw]
//! [--command-timeout S]`.

use std::path::PathBuf;

use runtime::config::ranges;
use runtime::config::BaseDriverConfig;

/// Command-line options of `astron base-driver`.
#[derive(Debug, clap::Args)]
pub struct BaseDriverArgs {
    /// Simulate the wheels.
    #[arg(long, conflicts_with = "ros2")]
    pub sim: bool,
    /// Drive a ROS 2 base's `cmd_vel` over Zenoh, as the bridge config BRIDGE.toml says
    /// (its `[zenoh]`, `[ros]`, `topics.cmd_vel`, `topics.odom`, `rates.cmd_vel`, `[frames]`).
    #[arg(long, value_name = "BRIDGE.toml")]
    pub ros2: Option<PathBuf>,
    /// Configuration file (TOML).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Topic prefix; overrides the file.
    #[arg(long)]
    pub robot: Option<String>,
    /// Simulation start pose `x,y,yaw`; overrides the file.
    #[arg(long, value_parser = parse_pose, allow_hyphen_values = true)]
    pub initial_pose: Option<[f64; 3]>,
    /// Stop when no fresh command for this long, seconds; overrides the file.
    #[arg(long, value_parser = super::within(ranges::COMMAND_TIMEOUT_S))]
    pub command_timeout: Option<f64>,
    /// The iceoryx2 root.
    #[command(flatten)]
    pub ipc: super::IpcArgs,
}

/// Parses `x,y,yaw`.
fn parse_pose(text: &str) -> Result<[f64; 3], String> {
    let values: Vec<f64> = text
        .split(',')
        .map(|v| v.trim().parse::<f64>().map_err(|e| format!("{v:?}: {e}")))
        .collect::<Result<_, _>>()?;
    match values[..] {
        [x, y, yaw] => {
            for (value, range) in [
                (x, ranges::COORDINATE_M),
                (y, ranges::COORDINATE_M),
                (yaw, ranges::YAW_RAD),
            ] {
                range
                    .check(value, "--initial-pose")
                    .map_err(|invalid| invalid.message)?;
            }
            Ok([x, y, yaw])
        }
        _ => Err("expected three numbers x,y,yaw".to_string()),
    }
}

/// The file's configuration with the command line's overrides, then the driver until SIGINT /
/// SIGTERM.
pub fn run(args: &BaseDriverArgs) -> anyhow::Result<()> {
    if !args.sim && args.ros2.is_none() {
        anyhow::bail!(
            "choose the base: --sim (simulated wheels) or --ros2 BRIDGE.toml (a ROS 2 base over Zenoh)"
        );
    }
    let mut config = match &args.config {
        Some(path) => BaseDriverConfig::load(path)?,
        None => BaseDriverConfig::default(),
    };
    if let Some(robot) = &args.robot {
        config.robot.clone_from(robot);
    }
    if let Some(pose) = args.initial_pose {
        config.initial_pose = pose;
    }
    if let Some(timeout) = args.command_timeout {
        config.command_timeout = timeout;
    }
    match &args.ros2 {
        Some(bridge) => {
            let mut bridge = runtime::ros2::config::BridgeConfig::load(bridge)?;
            bridge.robot.clone_from(&config.robot);
            runtime::ros2::base::run(config, &bridge, &args.ipc.open()?)?;
        }
        None => runtime::processes::base_driver::run(config, &args.ipc.open()?)?,
    }
    Ok(())
}
