//! `astron demo [SCENARIO] [--out DIR]`: the whole stack in simulation, supervised.

use std::path::PathBuf;

use runtime::config::ranges;
use runtime::processes::supervisor::{self, DemoOptions};

/// Command-line options of `astron demo`.
#[derive(Debug, clap::Args)]
pub struct DemoArgs {
    /// Scenario (default: the bundled café, `fixtures/scenarios/astron-exp2.json`).
    pub scenario: Option<PathBuf>,
    /// Output folder for `run.mcap`, `run.svg`, `execution.json`, `runtime.toml`.
    #[arg(long, default_value = "astron-demo")]
    pub out: PathBuf,
    /// Topic prefix (default: `demo-<pid>`, so demos and tests do not meet).
    #[arg(long)]
    pub robot: Option<String>,
    /// Give up after this many seconds.
    #[arg(long, default_value_t = 180.0, value_parser = super::within(ranges::DEMO_TIMEOUT_S))]
    pub timeout: f64,
    /// Make every action with this label fail in the simulated world (repeatable).
    #[arg(long = "fail-action", value_name = "LABEL")]
    pub fail_actions: Vec<String>,
    /// Seconds the simulated executive takes per action.
    #[arg(long, default_value_t = 1.0, value_parser = super::within(ranges::ACTION_DELAY_S))]
    pub action_delay: f64,
    /// Simulated laser rate, Hz.
    #[arg(long, default_value_t = 20.0, value_parser = super::within(ranges::SCAN_HZ))]
    pub scan_hz: f64,
    /// Simulated person recognition rate, Hz.
    #[arg(long, default_value_t = 5.0, value_parser = super::within(ranges::PERSONS_HZ))]
    pub persons_hz: f64,
    /// The laser's pose on the base, `X,Y,YAW` (metres, radians): written to the runtime's
    /// config (`frames.laser_mount`) and given to the simulated laser.
    #[arg(long, value_name = "X,Y,YAW", value_delimiter = ',', allow_hyphen_values = true,
          default_values_t = [0.0, 0.0, 0.0])]
    pub laser_mount: Vec<f64>,
    /// The camera's pose on the base, `X,Y,YAW` (`frames.camera_mount`, and the simulated
    /// camera's).
    #[arg(long, value_name = "X,Y,YAW", value_delimiter = ',', allow_hyphen_values = true,
          default_values_t = [0.0, 0.0, 0.0])]
    pub camera_mount: Vec<f64>,
    /// Do not start the recorder (no `run.mcap`), to measure what recording costs.
    #[arg(long)]
    pub no_record: bool,
    /// Run the ROS 2 bridge too, listening on this Zenoh endpoint (`tcp/127.0.0.1:7447`), so
    /// ROS 2 tools see the simulated robot's scan, odom, cmd_vel and plan (zenoh-bridge-ros2dds
    /// keys: connect `zenoh-bridge-ros2dds -e ENDPOINT`, or a Zenoh client, to it).
    #[arg(long, value_name = "ENDPOINT")]
    pub ros2: Option<String>,
    /// Serve a Foxglove live view of the run (WebSocket, Foxglove's protocol) on ADDR, by
    /// default 127.0.0.1:8765: the scan, transforms, pose, scene with the café's walls, log and
    /// the raw topics, and an approach task's potential field. It runs in the runtime's process,
    /// on a thread of its own.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = runtime::foxglove::live::DEFAULT_ADDR)]
    pub foxglove: Option<std::net::SocketAddr>,
    /// The iceoryx2 root, passed on to every child.
    #[command(flatten)]
    pub ipc: super::IpcArgs,
}

/// Runs the demo; returns whether the task was done.
pub fn run(args: &DemoArgs) -> anyhow::Result<bool> {
    let ipc = args.ipc.open()?;
    Ok(supervisor::run(
        &DemoOptions {
            scenario: args.scenario.clone(),
            out: args.out.clone(),
            robot: args.robot.clone(),
            timeout: args.timeout,
            fail_actions: args.fail_actions.clone(),
            action_delay: args.action_delay,
            scan_hz: args.scan_hz,
            persons_hz: args.persons_hz,
            laser_mount: super::mount(&args.laser_mount, "--laser-mount")?,
            camera_mount: super::mount(&args.camera_mount, "--camera-mount")?,
            record: !args.no_record,
            ros2: args.ros2.clone(),
            foxglove: args.foxglove,
        },
        &ipc,
    )?)
}
