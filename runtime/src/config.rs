//! The runtime configuration file (TOML, DESIGN.md §4): typed, unknown keys are errors,
//! validated once at start-up; nothing is looked up by string in the loop.
//!
//! ```toml
//! robot = "robot"                 # topic prefix astron/<robot>/…
//! scenario = "cafe.json"          # map, walls, robot, task and knowledge (relative to this file)
//!
//! [control]
//! rate_hz = 20.0                  # control loop
//! planning_rate_hz = 10.0         # potential-field / tracker tick
//! spin_us = 0                     # busy-wait this long before each deadline
//! realtime_priority = 0           # SCHED_FIFO priority of the loop thread; 0 = do not ask
//! lock_memory = false             # mlockall
//! cpu = 1                         # pin the loop thread to this CPU (default: not pinned)
//!
//! [timeouts]                      # seconds
//! pose = 0.5
//! scan = 0.5
//! odom = 0.5
//! hri = 10.0
//! silence = 2.0                   # scan, pose or odometry missing this long: reported, no task starts
//!
//! [replan]
//! object_moved = 0.10             # metres an object must move to trigger a re-plan
//!
//! [limits]
//! max_vx = 0.5
//! max_wz = 1.2
//!
//! [task]                          # the progress check (runtime::onboard::progress)
//! progress_timeout = 30.0         # seconds without getting closer: the task fails
//! max_replans = 5                 # re-plans without progress in between: the task fails
//! timeout = 600.0                 # seconds for the whole task
//! from_scenario = true            # start the scenario's task, if it has one; else wait on task/request
//!
//! [frames]                        # REP-105 frame names and sensor mountings
//! map = "map"
//! odom = "odom"
//! base = "base_link"
//! laser = "laser"
//! camera = "camera"
//! laser_mount = [0.0, 0.0, 0.0]   # base_link → laser: x, y (m), yaw (rad)
//! camera_mount = [0.0, 0.0, 0.0]  # base_link → camera
//! ```
//!
//! Every number has a documented range ([`ranges`]), checked once at start-up.
//!
//! The base driver has its own file ([`BaseDriverConfig`], `deploy/base-driver.toml`).

use std::path::{Path, PathBuf};

use serde::Deserialize;

/// The whole configuration of `astron run`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RuntimeConfig {
    /// Topic prefix: `astron/<robot>/…`.
    #[serde(default = "default_robot")]
    pub robot: String,
    /// Scenario with the map, the robot and the task; relative paths are resolved against the
    /// config file's folder.
    pub scenario: PathBuf,
    /// Loop rates and real-time settings.
    #[serde(default)]
    pub control: ControlConfig,
    /// Input staleness limits.
    #[serde(default)]
    pub timeouts: TimeoutConfig,
    /// Re-plan triggers.
    #[serde(default)]
    pub replan: ReplanConfig,
    /// Velocity limits of the follower.
    #[serde(default)]
    pub limits: LimitsConfig,
    /// When a task that makes no progress fails.
    #[serde(default)]
    pub task: TaskConfig,
    /// Frame names and where the sensors are mounted on the base (REP-105).
    #[serde(default)]
    pub frames: FramesConfig,
    /// Stop the process with exit code 0 once the task is done (the demo uses this).
    #[serde(default)]
    pub exit_when_done: bool,
}

fn default_robot() -> String {
    "robot".to_string()
}

/// Loop rates and real-time settings.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControlConfig {
    /// Control loop rate, Hz.
    pub rate_hz: f64,
    /// Planning tick rate (tracker, potential field), Hz; at most the control rate.
    pub planning_rate_hz: f64,
    /// Busy-wait before each deadline, microseconds.
    pub spin_us: u64,
    /// SCHED_FIFO priority for the loop thread; 0 = stay SCHED_OTHER.
    pub realtime_priority: i32,
    /// Lock the process's memory.
    pub lock_memory: bool,
    /// Pin the loop thread to this CPU (its helper threads stay unpinned); `None`: not pinned.
    pub cpu: Option<usize>,
}

impl Default for ControlConfig {
    fn default() -> Self {
        Self {
            rate_hz: 20.0,
            planning_rate_hz: 10.0,
            spin_us: 0,
            realtime_priority: 0,
            lock_memory: false,
            cpu: None,
        }
    }
}

/// Input staleness limits, seconds.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TimeoutConfig {
    /// Pose older than this stops the robot.
    pub pose: f64,
    /// Scan older than this stops the robot.
    pub scan: f64,
    /// Odometry older than this: the base driver is reported missing.
    pub odom: f64,
    /// An HRI request without a result after this long has failed.
    pub hri: f64,
    /// Scan, pose or odometry not received for this long is reported (once, and in
    /// `runtime/status`), and a task request is rejected while it lasts.
    pub silence: f64,
}

impl Default for TimeoutConfig {
    fn default() -> Self {
        Self {
            pose: 0.5,
            scan: 0.5,
            odom: 0.5,
            hri: 10.0,
            silence: 2.0,
        }
    }
}

/// Re-plan triggers.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReplanConfig {
    /// An object moving farther than this (metres) is a world change.
    pub object_moved: f64,
}

impl Default for ReplanConfig {
    fn default() -> Self {
        Self { object_moved: 0.10 }
    }
}

/// Velocity limits of the follower.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LimitsConfig {
    /// Forward speed, m/s.
    pub max_vx: f64,
    /// Turn rate, rad/s.
    pub max_wz: f64,
}

impl Default for LimitsConfig {
    fn default() -> Self {
        Self {
            max_vx: 0.5,
            max_wz: 1.2,
        }
    }
}

/// When a task that makes no progress fails ([`crate::onboard::progress`]).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TaskConfig {
    /// Seconds without progress after which the task fails.
    pub progress_timeout: f64,
    /// Re-plans without progress in between after which the task fails.
    pub max_replans: u32,
    /// Seconds the whole task may take.
    pub timeout: f64,
    /// Start the scenario's task at start-up, if the scenario has one. Without it (or with
    /// `false`) the runtime stands, `idle`, until a task arrives on `task/request`.
    pub from_scenario: bool,
}

impl Default for TaskConfig {
    fn default() -> Self {
        Self {
            progress_timeout: 30.0,
            max_replans: 5,
            timeout: 600.0,
            from_scenario: true,
        }
    }
}

/// Frame names (REP-105) and the sensors' mountings on the base: `base_link → laser` and
/// `base_link → camera` as `[x, y, yaw]` (metres, radians; REP-103 axes). The runtime moves
/// every scan from the laser frame into the base frame before the follower and the safety stop
/// see it ([`controllers::scan::LaserScan::reproject_into`]); the simulator casts its rays from
/// the mounted laser. The names appear in `runtime/status` and in recordings.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FramesConfig {
    /// The fixed world frame of poses and objects.
    pub map: String,
    /// The odometry frame.
    pub odom: String,
    /// The robot's base frame.
    pub base: String,
    /// The laser's frame.
    pub laser: String,
    /// The RGB-D camera's frame.
    pub camera: String,
    /// The laser's pose in the base frame, `[x, y, yaw]`.
    pub laser_mount: [f64; 3],
    /// The camera's pose in the base frame, `[x, y, yaw]`.
    pub camera_mount: [f64; 3],
}

impl Default for FramesConfig {
    fn default() -> Self {
        Self {
            map: "map".to_string(),
            odom: "odom".to_string(),
            base: "base_link".to_string(),
            laser: "laser".to_string(),
            camera: "camera".to_string(),
            laser_mount: [0.0; 3],
            camera_mount: [0.0; 3],
        }
    }
}

impl FramesConfig {
    /// The laser's pose in the base frame.
    pub fn laser_mount_pose(&self) -> controllers::math::Pose2 {
        let [x, y, yaw] = self.laser_mount;
        controllers::math::Pose2::new(x, y, yaw)
    }

    /// The frame names as `runtime/status` carries them (validated names always fit).
    pub fn wire_names(&self) -> perception_bridge::wire::FrameNames {
        use perception_bridge::wire::WireName;
        let name = |name: &str| WireName::new(name).unwrap_or(WireName::EMPTY);
        perception_bridge::wire::FrameNames {
            map: name(&self.map),
            odom: name(&self.odom),
            base: name(&self.base),
            laser: name(&self.laser),
            camera: name(&self.camera),
        }
    }

    /// The camera's pose in the base frame.
    pub fn camera_mount_pose(&self) -> controllers::math::Pose2 {
        let [x, y, yaw] = self.camera_mount;
        controllers::math::Pose2::new(x, y, yaw)
    }

    /// Checks names (a wire name each: 1 to 32 bytes of letters, digits, `_`, `-`, `.`, `/`;
    /// all different) and mountings ([`ranges::MOUNT_OFFSET_M`], [`ranges::MOUNT_YAW_RAD`]).
    pub fn validate(&self) -> Result<(), InvalidValue> {
        let names: [(&str, &'static str); 5] = [
            (&self.map, "frames.map"),
            (&self.odom, "frames.odom"),
            (&self.base, "frames.base"),
            (&self.laser, "frames.laser"),
            (&self.camera, "frames.camera"),
        ];
        let allowed = |c: char| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.' | '/');
        for (i, &(name, field)) in names.iter().enumerate() {
            if name.is_empty()
                || name.len() > perception_bridge::wire::NAME_BYTES
                || !name.chars().all(allowed)
            {
                return Err(InvalidValue::new(
                    field,
                    format!(
                        "must be 1 to {} letters, digits, '-', '_', '.' or '/', not {name:?}",
                        perception_bridge::wire::NAME_BYTES
                    ),
                ));
            }
            if let Some((_, other)) = names[..i].iter().find(|(earlier, _)| *earlier == name) {
                return Err(InvalidValue::new(field, format!("{name:?} is already {other}")));
            }
        }
        for (mount, field) in [
            (self.laser_mount, "frames.laser_mount"),
            (self.camera_mount, "frames.camera_mount"),
        ] {
            ranges::MOUNT_OFFSET_M.check(mount[0], field)?;
            ranges::MOUNT_OFFSET_M.check(mount[1], field)?;
            ranges::MOUNT_YAW_RAD.check(mount[2], field)?;
        }
        Ok(())
    }
}

/// Configuration of the base driver (TOML, unknown keys are errors).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BaseDriverConfig {
    /// Topic prefix.
    pub robot: String,
    /// Odometry and control rate, Hz.
    pub rate_hz: f64,
    /// Stop when no fresh command for this long, seconds.
    pub command_timeout: f64,
    /// The motor controller's own command timeout, seconds: a base whose driver process
    /// stalls (SIGSTOP, a hung bus) stops after this long on its own. On hardware, set the
    /// motor controller's watchdog to this value; the simulated base models it.
    pub motor_timeout: f64,
    /// Own hard limits.
    pub max_vx: f64,
    /// Own hard limits.
    pub max_wz: f64,
    /// Own acceleration limit, m/s².
    pub max_ax: f64,
    /// Own angular acceleration limit, rad/s².
    pub max_aw: f64,
    /// Simulation: the pose the base starts at, map frame.
    pub initial_pose: [f64; 3],
}

impl Default for BaseDriverConfig {
    fn default() -> Self {
        Self {
            robot: "robot".to_string(),
            rate_hz: 50.0,
            command_timeout: 0.5,
            motor_timeout: 0.1,
            max_vx: 0.6,
            max_wz: 1.5,
            max_ax: 1.5,
            max_aw: 4.0,
            initial_pose: [0.0, 0.0, 0.0],
        }
    }
}

impl BaseDriverConfig {
    /// Reads and validates a base-driver configuration file (same rules as
    /// [`RuntimeConfig::load`]).
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let text = read_text(path)?;
        let config: BaseDriverConfig = parse_toml(&text, path)?;
        config.validate().map_err(|invalid| invalid.at(&text, path))?;
        Ok(config)
    }

    /// Checks every value against its documented range (see [`ranges`]).
    pub fn validate(&self) -> Result<(), InvalidValue> {
        check_robot_name(&self.robot, "robot")?;
        ranges::BASE_RATE_HZ.check(self.rate_hz, "rate_hz")?;
        ranges::COMMAND_TIMEOUT_S.check(self.command_timeout, "command_timeout")?;
        // The watchdog looks once a period: a timeout shorter than two periods stops a base
        // whose commands are on time.
        if self.command_timeout < 2.0 / self.rate_hz {
            return Err(InvalidValue::new(
                "command_timeout",
                format!(
                    "{} s is shorter than two periods at rate_hz = {}",
                    self.command_timeout, self.rate_hz
                ),
            ));
        }
        ranges::MOTOR_TIMEOUT_S.check(self.motor_timeout, "motor_timeout")?;
        if self.motor_timeout < 2.0 / self.rate_hz || self.motor_timeout > self.command_timeout {
            return Err(InvalidValue::new(
                "motor_timeout",
                format!(
                    "{} s must be at least two periods ({} s) and at most command_timeout ({} s)",
                    self.motor_timeout,
                    2.0 / self.rate_hz,
                    self.command_timeout
                ),
            ));
        }
        ranges::MAX_VX.check(self.max_vx, "max_vx")?;
        ranges::MAX_WZ.check(self.max_wz, "max_wz")?;
        ranges::MAX_AX.check(self.max_ax, "max_ax")?;
        ranges::MAX_AW.check(self.max_aw, "max_aw")?;
        check_pose(self.initial_pose, "initial_pose")
    }
}

/// The documented range of one configuration value or flag, inclusive at both ends.
///
/// A finite positive number is not enough for a safety value (DESIGN.md §7): a watchdog
/// timeout of `1e308` disables the watchdog, a loop rate of `2e9` rounds the period to zero.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    /// Smallest allowed value.
    pub min: f64,
    /// Largest allowed value.
    pub max: f64,
    /// Unit, for the message.
    pub unit: &'static str,
}

impl Range {
    /// `value` if it is finite and within the range; otherwise an error naming `field`.
    pub fn check(&self, value: f64, field: &'static str) -> Result<f64, InvalidValue> {
        if value.is_finite() && (self.min..=self.max).contains(&value) {
            Ok(value)
        } else {
            Err(InvalidValue::new(field, self.explain(value)))
        }
    }

    /// Why `value` is out of this range, for a message.
    pub fn explain(&self, value: f64) -> String {
        format!("must be {} to {} {}, not {value}", self.min, self.max, self.unit)
    }
}

/// The ranges of every number in the configuration files and on the command line.
pub mod ranges {
    use super::Range;

    const fn range(min: f64, max: f64, unit: &'static str) -> Range {
        Range { min, max, unit }
    }

    /// `control.rate_hz`: the loop sleeps to an absolute deadline; below 1 Hz the follower's
    /// commands outlive the base driver's watchdog, above 1 kHz a period is shorter than a
    /// tick's work.
    pub const CONTROL_RATE_HZ: Range = range(1.0, 1000.0, "Hz");
    /// `astron map publish --rate`: a map is 1 MiB; more than 10 a second only loads the
    /// runtime's converter, which keeps the newest.
    pub const MAP_RATE_HZ: Range = range(0.01, 10.0, "Hz");
    /// `control.planning_rate_hz`; also at most `control.rate_hz`.
    pub const PLANNING_RATE_HZ: Range = range(0.5, 100.0, "Hz");
    /// `timeouts.pose`, `timeouts.scan`, `timeouts.odom`: the robot stops when its perception
    /// is older than this, so the maximum is a safety limit.
    pub const PERCEPTION_TIMEOUT_S: Range = range(0.01, 2.0, "s");
    /// `timeouts.hri`: a person or an arm that does not answer within this has failed.
    pub const HRI_TIMEOUT_S: Range = range(0.1, 600.0, "s");
    /// A task's goal tolerance (`astron task goto --tolerance`), as `task/request` allows.
    pub const GOAL_TOLERANCE_M: Range = range(0.0, 2.0, "m");
    /// A task's yaw tolerance (`astron task goto --yaw-tolerance`).
    pub const YAW_TOLERANCE_RAD: Range = range(0.0, std::f64::consts::PI, "rad");
    /// A weight or probability.
    pub const UNIT: Range = range(0.0, 1.0, "");
    /// `timeouts.silence`: longer than any input's period, short enough to notice a dead driver.
    pub const SILENCE_TIMEOUT_S: Range = range(0.1, 60.0, "s");
    /// `replan.object_moved`.
    pub const OBJECT_MOVED_M: Range = range(0.01, 5.0, "m");
    /// `limits.max_vx`, both files: a service robot among people.
    pub const MAX_VX: Range = range(0.01, 1.5, "m/s");
    /// `limits.max_wz`, both files.
    pub const MAX_WZ: Range = range(0.01, 4.0, "rad/s");
    /// Base driver `rate_hz`.
    pub const BASE_RATE_HZ: Range = range(5.0, 1000.0, "Hz");
    /// Base driver `command_timeout` (and `--command-timeout`): the watchdog. 2 s at 0.5 m/s
    /// is a metre driven blind; more is not a watchdog.
    pub const COMMAND_TIMEOUT_S: Range = range(0.01, 2.0, "s");
    /// Base driver `motor_timeout`: the motor controller's own watchdog.
    pub const MOTOR_TIMEOUT_S: Range = range(0.01, 0.5, "s");
    /// Base driver `max_ax`.
    pub const MAX_AX: Range = range(0.01, 10.0, "m/s²");
    /// Base driver `max_aw`.
    pub const MAX_AW: Range = range(0.01, 20.0, "rad/s²");
    /// A coordinate of a pose in the map frame.
    pub const COORDINATE_M: Range = range(-1e5, 1e5, "m");
    /// A yaw.
    pub const YAW_RAD: Range = range(-100.0, 100.0, "rad");
    /// `task.progress_timeout`: longer than a person takes to step aside, shorter than a
    /// customer waits.
    pub const PROGRESS_TIMEOUT_S: Range = range(1.0, 3600.0, "s");
    /// `task.timeout`.
    pub const TASK_TIMEOUT_S: Range = range(1.0, 86_400.0, "s");
    /// `astron demo --timeout`.
    pub const DEMO_TIMEOUT_S: Range = range(1.0, 86_400.0, "s");
    /// `--action-delay` of the simulated HRI executive.
    pub const ACTION_DELAY_S: Range = range(0.0, 60.0, "s");
    /// `--scan-hz` of the simulated laser (DESIGN.md §3: 10–40 Hz on the robot).
    pub const SCAN_HZ: Range = range(1.0, 100.0, "Hz");
    /// `--persons-hz` of the simulated person recognition (Table 4.3: 5 Hz).
    pub const PERSONS_HZ: Range = range(0.5, 50.0, "Hz");
    /// `astron record --duration`.
    pub const RECORD_DURATION_S: Range = range(0.01, 1e6, "s");
    /// `astron replay --speed`.
    pub const REPLAY_SPEED: Range = range(0.01, 1000.0, "× real time");
    /// `frames.laser_mount`, `frames.camera_mount` x and y: a sensor on the base, not beside it.
    pub const MOUNT_OFFSET_M: Range = range(-2.0, 2.0, "m");
    /// `frames.laser_mount`, `frames.camera_mount` yaw: one turn.
    pub const MOUNT_YAW_RAD: Range = range(-core::f64::consts::PI, core::f64::consts::PI, "rad");
}

/// A value outside its range: the field (dotted TOML path, or a flag) and what is wrong.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct InvalidValue {
    /// The field, as written in the file (`control.rate_hz`) or on the command line.
    pub field: &'static str,
    /// What is wrong.
    pub message: String,
}

impl InvalidValue {
    pub(crate) fn new(field: &'static str, message: String) -> Self {
        Self { field, message }
    }

    /// The error positioned at the field's value in the TOML `text` of `path` (the file's
    /// start when the field is not written there, i.e. a default or an override is wrong).
    pub fn at(&self, text: &str, path: &Path) -> ConfigError {
        let (line, column) =
            value_offset(text, self.field).map_or((1, 1), |offset| line_column(text, offset));
        ConfigError {
            file: path.display().to_string(),
            line,
            column,
            message: self.to_string(),
        }
    }
}

/// The byte offset of the value of the dotted key `field` in the TOML `text`.
fn value_offset(text: &str, field: &str) -> Option<usize> {
    let document = toml::de::DeTable::parse(text).ok()?;
    let mut keys = field.split('.');
    let mut value = document.get_ref().get(keys.next()?)?;
    for key in keys {
        match value.get_ref() {
            toml::de::DeValue::Table(table) => value = table.get(key)?,
            _ => return None,
        }
    }
    Some(value.span().start)
}

fn check_pose(pose: [f64; 3], field: &'static str) -> Result<(), InvalidValue> {
    ranges::COORDINATE_M.check(pose[0], field)?;
    ranges::COORDINATE_M.check(pose[1], field)?;
    ranges::YAW_RAD.check(pose[2], field)?;
    Ok(())
}

pub(crate) fn check_robot_name(robot: &str, field: &'static str) -> Result<(), InvalidValue> {
    let allowed = |c: char| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.');
    if !robot.is_empty() && robot.len() <= 64 && robot.chars().all(allowed) {
        Ok(())
    } else {
        Err(InvalidValue::new(
            field,
            format!("must be 1 to 64 letters, digits, '-', '_' or '.', not {robot:?}"),
        ))
    }
}

/// Why a configuration file was refused: the file, and the position and field where known.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{file}:{line}:{column}: {message}")]
pub struct ConfigError {
    /// The file.
    pub file: String,
    /// 1-based line (0: the whole file).
    pub line: usize,
    /// 1-based column.
    pub column: usize,
    /// What is wrong, naming the field.
    pub message: String,
}

fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// Parses the TOML `text` of the file `path` into `T`; errors name the file, the position and
/// the field.
pub fn parse_toml<T: for<'de> Deserialize<'de>>(text: &str, path: &Path) -> Result<T, ConfigError> {
    toml::from_str(text).map_err(|error| {
        let (line, column) = error.span().map_or((1, 1), |span| line_column(text, span.start));
        ConfigError {
            file: path.display().to_string(),
            line,
            column,
            message: error.message().to_string(),
        }
    })
}

impl RuntimeConfig {
    /// Reads and validates `path`; the scenario path becomes absolute (relative to the file).
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        Self::parse(&read_text(path)?, path)
    }

    /// Parses and validates `text`, the contents of the file `path` (which errors name and the
    /// scenario path is relative to).
    pub fn parse(text: &str, path: &Path) -> Result<Self, ConfigError> {
        let mut config: RuntimeConfig = parse_toml(text, path)?;
        if config.scenario.is_relative() {
            let folder = path.parent().unwrap_or(Path::new("."));
            config.scenario = folder.join(&config.scenario);
        }
        config.validate().map_err(|invalid| invalid.at(text, path))?;
        Ok(config)
    }

    /// Checks every value against its documented range (see [`ranges`]) and the values
    /// against each other.
    pub fn validate(&self) -> Result<(), InvalidValue> {
        check_robot_name(&self.robot, "robot")?;
        let control = &self.control;
        ranges::CONTROL_RATE_HZ.check(control.rate_hz, "control.rate_hz")?;
        ranges::PLANNING_RATE_HZ.check(control.planning_rate_hz, "control.planning_rate_hz")?;
        if control.planning_rate_hz > control.rate_hz {
            return Err(InvalidValue::new(
                "control.planning_rate_hz",
                "must not exceed control.rate_hz".to_string(),
            ));
        }
        if let Some(cpu) = control.cpu {
            if cpu >= 1024 {
                return Err(InvalidValue::new(
                    "control.cpu",
                    format!("{cpu} is not a CPU number (0 to 1023)"),
                ));
            }
        }
        if !(0..=99).contains(&control.realtime_priority) {
            return Err(InvalidValue::new(
                "control.realtime_priority",
                "must be 0 to 99".to_string(),
            ));
        }
        if control.spin_us as f64 * 1e-6 >= 1.0 / control.rate_hz {
            return Err(InvalidValue::new(
                "control.spin_us",
                "must be shorter than one period".to_string(),
            ));
        }
        let timeouts = &self.timeouts;
        ranges::PERCEPTION_TIMEOUT_S.check(timeouts.pose, "timeouts.pose")?;
        ranges::PERCEPTION_TIMEOUT_S.check(timeouts.scan, "timeouts.scan")?;
        ranges::PERCEPTION_TIMEOUT_S.check(timeouts.odom, "timeouts.odom")?;
        ranges::HRI_TIMEOUT_S.check(timeouts.hri, "timeouts.hri")?;
        ranges::SILENCE_TIMEOUT_S.check(timeouts.silence, "timeouts.silence")?;
        ranges::OBJECT_MOVED_M.check(self.replan.object_moved, "replan.object_moved")?;
        ranges::MAX_VX.check(self.limits.max_vx, "limits.max_vx")?;
        ranges::MAX_WZ.check(self.limits.max_wz, "limits.max_wz")?;
        ranges::PROGRESS_TIMEOUT_S.check(self.task.progress_timeout, "task.progress_timeout")?;
        ranges::TASK_TIMEOUT_S.check(self.task.timeout, "task.timeout")?;
        if !(1..=100).contains(&self.task.max_replans) {
            return Err(InvalidValue::new(
                "task.max_replans",
                "must be 1 to 100".to_string(),
            ));
        }
        self.frames.validate()
    }
}

/// Reads a TOML file into `T`; errors name the file, the position and the field.
pub fn load_toml<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<T, ConfigError> {
    parse_toml(&read_text(path)?, path)
}

/// The largest configuration file read, bytes: a config is a page of TOML.
pub const MAX_CONFIG_BYTES: u64 = 1 << 20;

/// The file's text: a regular file of at most [`MAX_CONFIG_BYTES`] in UTF-8 (a FIFO or a
/// device is refused, never waited on); an error names the file.
fn read_text(path: &Path) -> Result<String, ConfigError> {
    let refused = |message: String| ConfigError {
        file: path.display().to_string(),
        line: 0,
        column: 0,
        message,
    };
    let bytes = planner::input_file::read_limited(path, MAX_CONFIG_BYTES)
        .map_err(|error| refused(error.to_string()))?;
    String::from_utf8(bytes).map_err(|error| refused(format!("not UTF-8: {error}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<RuntimeConfig, ConfigError> {
        parse_toml(text, Path::new("test.toml"))
    }

    #[test]
    fn a_minimal_config_takes_the_documented_defaults() {
        let config = parse("scenario = \"cafe.json\"\n").unwrap();
        assert_eq!(config.robot, "robot");
        assert_eq!(config.control.rate_hz, 20.0);
        assert_eq!(config.control.planning_rate_hz, 10.0);
        assert_eq!(config.timeouts.pose, 0.5);
        assert!(config.validate().is_ok());
    }

    #[test]
    fn an_unknown_key_is_an_error_with_its_position() {
        let error = parse("scenario = \"a.json\"\n[control]\nrate_hz = 20.0\nrate_hzz = 5.0\n").unwrap_err();
        assert_eq!((error.line, error.column), (4, 1));
        assert!(error.message.contains("rate_hzz"), "{error}");
    }

    #[test]
    fn the_deployment_examples_are_valid() {
        let folder = Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy");
        let text = std::fs::read_to_string(folder.join("runtime.toml")).unwrap();
        let config: RuntimeConfig = parse_toml(&text, Path::new("runtime.toml")).unwrap();
        assert_eq!(config.validate(), Ok(()));
        assert!(config.control.lock_memory && config.control.realtime_priority > 0);
        let base = BaseDriverConfig::load(&folder.join("base-driver.toml")).unwrap();
        assert_eq!(base.command_timeout, 0.5);
    }

    #[test]
    fn out_of_range_values_name_their_field() {
        let config =
            parse("scenario = \"a.json\"\n[control]\nrate_hz = 20.0\nplanning_rate_hz = 40.0\n").unwrap();
        assert_eq!(config.validate().unwrap_err().field, "control.planning_rate_hz");
        let config = parse("scenario = \"a.json\"\n[timeouts]\npose = -1.0\n").unwrap();
        assert_eq!(config.validate().unwrap_err().field, "timeouts.pose");
        let config = parse("scenario = \"a.json\"\n[control]\ncpu = 4096\n").unwrap();
        assert_eq!(config.validate().unwrap_err().field, "control.cpu");
        let config = parse("scenario = \"a.json\"\n[control]\ncpu = 1\n").unwrap();
        assert_eq!(config.control.cpu, Some(1));
        assert!(config.validate().is_ok());
    }

    #[test]
    fn frames_default_to_rep105_names_and_a_centred_laser() {
        let config = parse("scenario = \"a.json\"\n").unwrap();
        assert_eq!(config.frames.base, "base_link");
        assert_eq!(config.frames.laser, "laser");
        assert_eq!(config.frames.map, "map");
        assert_eq!(config.frames.laser_mount, [0.0; 3]);
    }

    #[test]
    fn frames_parse_mountings_and_check_their_ranges() {
        let config = parse(
            "scenario = \"a.json\"\n[frames]\nbase = \"base_footprint\"\nlaser = \"front_laser\"\nlaser_mount = [0.2, 0.0, 0.1]\n",
        )
        .unwrap();
        assert_eq!(config.validate(), Ok(()));
        assert_eq!(
            config.frames.laser_mount_pose(),
            controllers::math::Pose2::new(0.2, 0.0, 0.1)
        );
        for (text, field) in [
            ("[frames]\nlaser_mount = [3.0, 0.0, 0.0]\n", "frames.laser_mount"),
            (
                "[frames]\ncamera_mount = [0.0, 0.0, 4.0]\n",
                "frames.camera_mount",
            ),
            ("[frames]\nlaser = \"\"\n", "frames.laser"),
            ("[frames]\ncamera = \"has space\"\n", "frames.camera"),
            ("[frames]\nlaser = \"base_link\"\n", "frames.laser"),
        ] {
            let config = parse(&format!("scenario = \"a.json\"\n{text}")).unwrap();
            assert_eq!(config.validate().unwrap_err().field, field, "{text}");
        }
        let error = parse("scenario = \"a.json\"\n[frames]\nlaser_frame = \"x\"\n").unwrap_err();
        assert!(error.message.contains("laser_frame"), "{error}");
        let error = parse("scenario = \"a.json\"\n[frames]\nlaser_mount = [0.1, 0.0]\n").unwrap_err();
        assert_eq!(error.line, 3, "{error}");
    }
}
