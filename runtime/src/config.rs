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
//!
//! [timeouts]                      # seconds
//! pose = 0.5
//! scan = 0.5
//! odom = 0.5
//! hri = 10.0
//!
//! [replan]
//! object_moved = 0.10             # metres an object must move to trigger a re-plan
//!
//! [limits]
//! max_vx = 0.5
//! max_wz = 1.2
//! ```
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
}

impl Default for ControlConfig {
    fn default() -> Self {
        Self {
            rate_hz: 20.0,
            planning_rate_hz: 10.0,
            spin_us: 0,
            realtime_priority: 0,
            lock_memory: false,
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
}

impl Default for TimeoutConfig {
    fn default() -> Self {
        Self {
            pose: 0.5,
            scan: 0.5,
            odom: 0.5,
            hri: 10.0,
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
            max_vx: 0.6,
            max_wz: 1.5,
            max_ax: 1.5,
            max_aw: 4.0,
            initial_pose: [0.0, 0.0, 0.0],
        }
    }
}

impl BaseDriverConfig {
    /// Reads a base-driver configuration file (same rules as [`RuntimeConfig::load`]).
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        load_toml(path)
    }

    /// Checks the values the driver cannot run without; the error names the fields.
    pub fn validate(&self) -> Result<(), &'static str> {
        if self.rate_hz > 0.0 && self.command_timeout > 0.0 {
            Ok(())
        } else {
            Err("rate_hz and command_timeout must be positive")
        }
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
        config.validate().map_err(|(field, message)| {
            let (line, column) = text
                .find(field.rsplit('.').next().unwrap_or(field))
                .map_or((1, 1), |offset| line_column(text, offset));
            ConfigError {
                file: path.display().to_string(),
                line,
                column,
                message: format!("{field}: {message}"),
            }
        })?;
        Ok(config)
    }

    /// Checks value ranges; the error names the field.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        let positive = |value: f64, field: &'static str| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err((field, format!("must be a positive number, not {value}")))
            }
        };
        positive(self.control.rate_hz, "control.rate_hz")?;
        positive(self.control.planning_rate_hz, "control.planning_rate_hz")?;
        if self.control.planning_rate_hz > self.control.rate_hz {
            return Err((
                "control.planning_rate_hz",
                "must not exceed control.rate_hz".to_string(),
            ));
        }
        if !(0..=99).contains(&self.control.realtime_priority) {
            return Err(("control.realtime_priority", "must be 0 to 99".to_string()));
        }
        if self.control.spin_us as f64 * 1e-6 >= 1.0 / self.control.rate_hz {
            return Err(("control.spin_us", "must be shorter than one period".to_string()));
        }
        positive(self.timeouts.pose, "timeouts.pose")?;
        positive(self.timeouts.scan, "timeouts.scan")?;
        positive(self.timeouts.odom, "timeouts.odom")?;
        positive(self.timeouts.hri, "timeouts.hri")?;
        positive(self.replan.object_moved, "replan.object_moved")?;
        positive(self.limits.max_vx, "limits.max_vx")?;
        positive(self.limits.max_wz, "limits.max_wz")?;
        if self.robot.is_empty() || self.robot.contains(['/', ' ']) {
            return Err((
                "robot",
                "must be a non-empty name without '/' or spaces".to_string(),
            ));
        }
        Ok(())
    }
}

/// Reads a TOML file into `T`; errors name the file, the position and the field.
pub fn load_toml<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<T, ConfigError> {
    parse_toml(&read_text(path)?, path)
}

/// The file's text; an I/O error names the file.
fn read_text(path: &Path) -> Result<String, ConfigError> {
    std::fs::read_to_string(path).map_err(|error| ConfigError {
        file: path.display().to_string(),
        line: 0,
        column: 0,
        message: error.to_string(),
    })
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
        assert_eq!(config.validate().unwrap_err().0, "control.planning_rate_hz");
        let config = parse("scenario = \"a.json\"\n[timeouts]\npose = -1.0\n").unwrap();
        assert_eq!(config.validate().unwrap_err().0, "timeouts.pose");
    }
}
