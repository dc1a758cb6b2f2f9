//! `astron sim-world SCENARIO`: the simulated world process.

use std::path::PathBuf;

use runtime::config::ranges;
use runtime::processes::sim_world::SimWorldOptions;

/// Command-line options of `astron sim-world`.
#[derive(Debug, clap::Args)]
pub struct SimWorldArgs {
    /// Scenario file (JSON, DESIGN.md §4).
    pub scenario: PathBuf,
    /// Topic prefix.
    #[arg(long, default_value = "robot")]
    pub robot: String,
    /// Seconds an action takes.
    #[arg(long, default_value_t = 1.0, value_parser = super::within(ranges::ACTION_DELAY_S))]
    pub action_delay: f64,
    /// Make every action with this label fail (repeatable).
    #[arg(long = "fail-action", value_name = "LABEL")]
    pub fail_actions: Vec<String>,
    /// Seed of the sensor noise.
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
    /// Laser rate, Hz.
    #[arg(long, default_value_t = 20.0, value_parser = super::within(ranges::SCAN_HZ))]
    pub scan_hz: f64,
    /// Person recognition rate, Hz (Table 4.3: 5 Hz).
    #[arg(long, default_value_t = 5.0, value_parser = super::within(ranges::PERSONS_HZ))]
    pub persons_hz: f64,
    /// The laser's pose on the base, `X,Y,YAW` (metres, radians; the runtime config's
    /// `frames.laser_mount`): the simulated rays start there.
    #[arg(long, value_name = "X,Y,YAW", value_delimiter = ',', allow_hyphen_values = true,
          default_values_t = [0.0, 0.0, 0.0])]
    pub laser_mount: Vec<f64>,
    /// The camera's pose on the base, `X,Y,YAW` (`frames.camera_mount`): people are
    /// recognised as seen from there.
    #[arg(long, value_name = "X,Y,YAW", value_delimiter = ',', allow_hyphen_values = true,
          default_values_t = [0.0, 0.0, 0.0])]
    pub camera_mount: Vec<f64>,
    /// The iceoryx2 root.
    #[command(flatten)]
    pub ipc: super::IpcArgs,
}

/// Runs the simulated world until SIGINT / SIGTERM.
pub fn run(args: &SimWorldArgs) -> anyhow::Result<()> {
    let laser_mount = super::mount(&args.laser_mount, "--laser-mount")?;
    let camera_mount = super::mount(&args.camera_mount, "--camera-mount")?;
    let ipc = args.ipc.open()?;
    runtime::processes::sim_world::run(
        &SimWorldOptions {
            scenario: args.scenario.clone(),
            robot: args.robot.clone(),
            action_delay: args.action_delay,
            fail_actions: args.fail_actions.clone(),
            seed: args.seed,
            scan_hz: args.scan_hz,
            persons_hz: args.persons_hz,
            laser_mount: pose2(laser_mount),
            camera_mount: pose2(camera_mount),
        },
        &ipc,
    )?;
    Ok(())
}

fn pose2([x, y, yaw]: [f64; 3]) -> controllers::math::Pose2 {
    controllers::math::Pose2::new(x, y, yaw)
}
