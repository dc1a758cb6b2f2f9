//! `astron bridge --config C [--robot R] [--listen ENDPOINT]…`: the ROS 2 bridge over Zenoh.

use std::path::PathBuf;

use runtime::ros2::config::BridgeConfig;

/// Command-line options of `astron bridge`.
#[derive(Debug, clap::Args)]
pub struct BridgeArgs {
    /// The bridge's configuration (TOML); without it, the defaults (a TurtleBot-like robot's
    /// topic names, zenoh-bridge-ros2dds keys, listening on tcp/127.0.0.1:7447).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Topic prefix; overrides the file.
    #[arg(long)]
    pub robot: Option<String>,
    /// Zenoh endpoint to listen on, replacing the file's (repeatable).
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// Zenoh endpoint to connect to, replacing the file's (repeatable).
    #[arg(long, value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// The iceoryx2 root.
    #[command(flatten)]
    pub ipc: super::IpcArgs,
}

/// The file with the command line's overrides.
pub fn config_of(
    path: Option<&PathBuf>,
    robot: Option<&String>,
    listen: &[String],
    connect: &[String],
) -> anyhow::Result<BridgeConfig> {
    let mut config = match path {
        Some(path) => BridgeConfig::load(path)?,
        None => BridgeConfig::default(),
    };
    if let Some(robot) = robot {
        config.robot.clone_from(robot);
    }
    if !listen.is_empty() {
        config.zenoh.listen = listen.to_vec();
    }
    if !connect.is_empty() {
        config.zenoh.connect = connect.to_vec();
    }
    config.validate()?;
    Ok(config)
}

/// Runs the bridge until SIGINT / SIGTERM.
pub fn run(args: &BridgeArgs) -> anyhow::Result<()> {
    let config = config_of(
        args.config.as_ref(),
        args.robot.as_ref(),
        &args.listen,
        &args.connect,
    )?;
    runtime::ros2::bridge::run(config, &args.ipc.open()?)?;
    Ok(())
}
