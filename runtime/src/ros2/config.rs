//! The bridge's TOML file (`astron bridge --config`, `astron base-driver --ros2`): the Zenoh
//! session, the ROS 2 key style, topic names, frames and rates. Unknown keys are errors, and
//! every error names the file, the line and column, and the field.
//!
//! ```toml
//! robot = "robot"                 # astron's topic prefix (astron/<robot>/…)
//!
//! [zenoh]
//! mode = "peer"                   # "peer" or "client" (through a router)
//! listen = ["tcp/127.0.0.1:7447"] # default: localhost only
//! connect = []                    # routers or peers to reach, e.g. "tcp/10.0.0.2:7447"
//! expose = false                  # must be true to listen on anything but loopback
//! config_file = ""                # Zenoh's own JSON5 config (TLS, access control, users),
//!                                 # read first; the keys above then override it
//!
//! [ros]
//! style = "ros2dds"               # "ros2dds" (zenoh-bridge-ros2dds keys) or "rmw_zenoh"
//! namespace = ""                  # ROS namespace: "/tb3" puts every topic under tb3/
//! domain = 0                      # rmw_zenoh: ROS_DOMAIN_ID
//! node = "astron_bridge"          # rmw_zenoh: the node name `ros2 node list` shows
//! cmd_vel_stamped = false         # publish geometry_msgs/TwistStamped instead of Twist
//!
//! [topics]                        # ROS topic names; "" leaves a topic out
//! scan = "/scan"                  # in:  sensor_msgs/LaserScan            → perception/scan
//! odom = "/odom"                  # in:  nav_msgs/Odometry                → base/odom, pose
//! pose = "/amcl_pose"             # in:  geometry_msgs/PoseWithCovarianceStamped → pose
//! goal = "/goal_pose"             # in:  geometry_msgs/PoseStamped        → task/request goto
//! map = "/map"                    # in:  nav_msgs/OccupancyGrid           → map
//! people = "/astron/persons"      # in:  astron_msgs/Persons              → perception/persons
//! cmd_vel = "/cmd_vel"            # out: geometry_msgs/Twist (or TwistStamped)
//! plan = "/plan"                  # out: nav_msgs/Path (the current plan)
//! task_status = "/astron/task_status"  # out: std_msgs/String, JSON of task/status
//! status = "/astron/status"       # out: std_msgs/String, JSON of runtime/status
//!
//! [directions]                    # "in": ROS → astron (a ROS robot), "out": astron → ROS
//! scan = "in"                     # (watching a simulated robot), "off"; defaults below
//! odom = "in"
//! pose = "in"
//! people = "in"
//! cmd_vel = "base"                # "base": `astron base-driver --ros2` sends it, with the
//!                                 # watchdog; "out": the bridge mirrors it; "off"
//!
//! [goals]                         # goal_pose → a goto task
//! tolerance = 0.3                 # metres
//! yaw_tolerance = 0.3             # radians
//!
//! [rates]                         # Hz: how often outgoing topics are sent at most
//! plan = 2.0
//! status = 1.0
//! cmd_vel = 20.0                  # the base back-end's heartbeat (zero when stale)
//!
//! [fleet]
//! enabled = true                  # astron/<robot>/task/* and runtime/status over Zenoh
//!
//! [semantic_map]                  # a robot without object perception: the scenario's
//! scenario = ""                   # objects, published on perception/objects once a second
//!                                 # (relative to this file; "" for none)
//!
//! [frames]                        # REP-105 names, as in the runtime's config
//! map = "map"
//! odom = "odom"
//! base = "base_link"
//! laser = "laser"
//! ```

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::config::{load_toml, ConfigError, FramesConfig, InvalidValue};

/// The whole file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BridgeConfig {
    /// astron's topic prefix.
    pub robot: String,
    /// The Zenoh session.
    pub zenoh: ZenohConfig,
    /// The ROS 2 side: key style, namespace, node.
    pub ros: RosConfig,
    /// ROS topic names.
    pub topics: TopicNames,
    /// Which way each topic goes.
    pub directions: Directions,
    /// How goals become tasks.
    pub goals: GoalConfig,
    /// Rates of outgoing topics.
    pub rates: RatesConfig,
    /// astron's own topics over Zenoh.
    pub fleet: FleetConfig,
    /// A static semantic map.
    pub semantic_map: SemanticMapConfig,
    /// Frame names.
    pub frames: FramesConfig,
}

impl Default for BridgeConfig {
    fn default() -> Self {
        Self {
            robot: "robot".to_string(),
            zenoh: ZenohConfig::default(),
            ros: RosConfig::default(),
            topics: TopicNames::default(),
            directions: Directions::default(),
            goals: GoalConfig::default(),
            rates: RatesConfig::default(),
            fleet: FleetConfig { enabled: true },
            semantic_map: SemanticMapConfig::default(),
            frames: FramesConfig::default(),
        }
    }
}

/// Peer or client.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ZenohMode {
    /// Talks to peers directly and to routers; what rmw_zenoh's nodes are.
    Peer,
    /// Talks only through the router it connects to.
    Client,
}

impl ZenohMode {
    /// The name Zenoh's configuration uses.
    pub fn name(self) -> &'static str {
        match self {
            ZenohMode::Peer => "peer",
            ZenohMode::Client => "client",
        }
    }
}

/// `[zenoh]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ZenohConfig {
    /// Peer or client.
    pub mode: ZenohMode,
    /// Endpoints to listen on.
    pub listen: Vec<String>,
    /// Endpoints to connect to.
    pub connect: Vec<String>,
    /// Allows listening on addresses other than loopback.
    pub expose: bool,
    /// Zenoh's own JSON5 configuration, relative to this file; "" for none.
    pub config_file: PathBuf,
}

impl Default for ZenohConfig {
    fn default() -> Self {
        Self {
            mode: ZenohMode::Peer,
            listen: vec!["tcp/127.0.0.1:7447".to_string()],
            connect: Vec::new(),
            expose: false,
            config_file: PathBuf::new(),
        }
    }
}

/// How ROS 2 topics become Zenoh keys.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum KeyStyle {
    /// `zenoh-bridge-ros2dds`: `/scan` is `scan` (under the namespace), no type in the key.
    Ros2dds,
    /// rmw_zenoh: `<domain>/<topic>/<type>/<type hash>`, with liveliness tokens and attachments.
    RmwZenoh,
}

/// `[ros]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RosConfig {
    /// The key style.
    pub style: KeyStyle,
    /// ROS namespace of every topic ("" or "/": none).
    pub namespace: String,
    /// rmw_zenoh's domain id.
    pub domain: u32,
    /// rmw_zenoh's node name.
    pub node: String,
    /// `cmd_vel` as `geometry_msgs/TwistStamped`.
    pub cmd_vel_stamped: bool,
}

impl Default for RosConfig {
    fn default() -> Self {
        Self {
            style: KeyStyle::Ros2dds,
            namespace: String::new(),
            domain: 0,
            node: "astron_bridge".to_string(),
            cmd_vel_stamped: false,
        }
    }
}

/// `[topics]`: ROS topic names, "" for a topic left out.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TopicNames {
    /// In: LaserScan.
    pub scan: String,
    /// In: Odometry.
    pub odom: String,
    /// In: PoseWithCovarianceStamped (amcl).
    pub pose: String,
    /// In: PoseStamped goals.
    pub goal: String,
    /// In: OccupancyGrid.
    pub map: String,
    /// In: astron_msgs/Persons.
    pub people: String,
    /// Out: Twist or TwistStamped.
    pub cmd_vel: String,
    /// Out: Path.
    pub plan: String,
    /// Out: task status as JSON in std_msgs/String.
    pub task_status: String,
    /// Out: runtime status as JSON in std_msgs/String.
    pub status: String,
}

impl Default for TopicNames {
    fn default() -> Self {
        Self {
            scan: "/scan".to_string(),
            odom: "/odom".to_string(),
            pose: "/amcl_pose".to_string(),
            goal: "/goal_pose".to_string(),
            map: "/map".to_string(),
            people: "/astron/persons".to_string(),
            cmd_vel: "/cmd_vel".to_string(),
            plan: "/plan".to_string(),
            task_status: "/astron/task_status".to_string(),
            status: "/astron/status".to_string(),
        }
    }
}

impl TopicNames {
    /// Every topic with its field name, for checks and messages.
    pub fn all(&self) -> [(&'static str, &str); 10] {
        [
            ("topics.scan", &self.scan),
            ("topics.odom", &self.odom),
            ("topics.pose", &self.pose),
            ("topics.goal", &self.goal),
            ("topics.map", &self.map),
            ("topics.people", &self.people),
            ("topics.cmd_vel", &self.cmd_vel),
            ("topics.plan", &self.plan),
            ("topics.task_status", &self.task_status),
            ("topics.status", &self.status),
        ]
    }
}

/// Which way a topic goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// ROS → astron: a ROS robot's sensor.
    In,
    /// astron → ROS: watching astron's topics (a simulated robot) with ROS tools.
    Out,
    /// `cmd_vel` only: sent by `astron base-driver --ros2`, the base back-end with the watchdog.
    Base,
    /// Not bridged.
    Off,
}

/// `[directions]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Directions {
    /// `scan`: in or out.
    pub scan: Direction,
    /// `odom`: in (used for the pose) or out.
    pub odom: Direction,
    /// `pose`: in (amcl) or out (astron's pose as PoseWithCovarianceStamped).
    pub pose: Direction,
    /// `people`: in or out.
    pub people: Direction,
    /// `cmd_vel`: base, out or off.
    pub cmd_vel: Direction,
}

impl Default for Directions {
    fn default() -> Self {
        Self {
            scan: Direction::In,
            odom: Direction::In,
            pose: Direction::In,
            people: Direction::In,
            cmd_vel: Direction::Base,
        }
    }
}

impl Directions {
    /// For watching a simulated robot: everything astron has goes out to ROS.
    pub fn mirror() -> Self {
        Self {
            scan: Direction::Out,
            odom: Direction::Out,
            pose: Direction::Out,
            people: Direction::Out,
            cmd_vel: Direction::Out,
        }
    }

    fn validate(&self) -> Result<(), InvalidValue> {
        for (direction, field) in [
            (self.scan, "directions.scan"),
            (self.odom, "directions.odom"),
            (self.pose, "directions.pose"),
            (self.people, "directions.people"),
        ] {
            if direction == Direction::Base {
                return Err(InvalidValue::new(
                    field,
                    "\"base\" is for cmd_vel only; use \"in\", \"out\" or \"off\"".to_string(),
                ));
            }
        }
        if self.cmd_vel == Direction::In {
            return Err(InvalidValue::new(
                "directions.cmd_vel",
                "astron does not take velocity commands from ROS; use \"base\", \"out\" or \"off\""
                    .to_string(),
            ));
        }
        Ok(())
    }
}

/// `[goals]`: how a `goal_pose` becomes a goto task.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GoalConfig {
    /// How far from the goal the robot may stop, metres.
    pub tolerance: f64,
    /// How far from the goal's yaw it may end, radians.
    pub yaw_tolerance: f64,
}

impl Default for GoalConfig {
    fn default() -> Self {
        Self {
            tolerance: 0.3,
            yaw_tolerance: 0.3,
        }
    }
}

/// `[rates]`, Hz.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RatesConfig {
    /// The plan, at most.
    pub plan: f64,
    /// Runtime status, at most.
    pub status: f64,
    /// The base back-end's command heartbeat.
    pub cmd_vel: f64,
}

impl Default for RatesConfig {
    fn default() -> Self {
        Self {
            plan: 2.0,
            status: 1.0,
            cmd_vel: 20.0,
        }
    }
}

/// `[fleet]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FleetConfig {
    /// astron's task topics and status over Zenoh.
    pub enabled: bool,
}

impl Default for FleetConfig {
    fn default() -> Self {
        Self { enabled: true }
    }
}

/// `[semantic_map]`.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SemanticMapConfig {
    /// A scenario whose objects are published as the semantic map; empty for none.
    pub scenario: PathBuf,
}

impl BridgeConfig {
    /// Reads and checks the file; `zenoh.config_file` becomes relative to it.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let mut config: BridgeConfig = load_toml(path)?;
        if let Err(invalid) = config.validate() {
            let text = std::fs::read_to_string(path).unwrap_or_default();
            return Err(invalid.at(&text, path));
        }
        let dir = path.parent().unwrap_or(Path::new("."));
        for file in [&mut config.zenoh.config_file, &mut config.semantic_map.scenario] {
            if !file.as_os_str().is_empty() && file.is_relative() {
                *file = dir.join(&*file);
            }
        }
        Ok(config)
    }

    /// Checks names, endpoints and rates.
    pub fn validate(&self) -> Result<(), InvalidValue> {
        crate::config::check_robot_name(&self.robot, "robot")?;
        for (field, name) in self.topics.all() {
            if !name.is_empty() && !valid_ros_name(name) {
                return Err(InvalidValue::new(
                    field,
                    format!("{name:?} is not a ROS topic name (letters, digits, '_' and '/', not starting with a digit)"),
                ));
            }
        }
        if !self.ros.namespace.is_empty() && self.ros.namespace != "/" && !valid_ros_name(&self.ros.namespace)
        {
            return Err(InvalidValue::new(
                "ros.namespace",
                format!("{:?} is not a ROS namespace", self.ros.namespace),
            ));
        }
        if !valid_ros_name(&self.ros.node) || self.ros.node.contains('/') {
            return Err(InvalidValue::new(
                "ros.node",
                format!("{:?} is not a ROS node name", self.ros.node),
            ));
        }
        if self.ros.domain > 232 {
            return Err(InvalidValue::new(
                "ros.domain",
                format!("{} is outside ROS 2's domain ids 0–232", self.ros.domain),
            ));
        }
        for (value, field) in [
            (self.rates.plan, "rates.plan"),
            (self.rates.status, "rates.status"),
            (self.rates.cmd_vel, "rates.cmd_vel"),
        ] {
            if !(value.is_finite() && (0.1..=1000.0).contains(&value)) {
                return Err(InvalidValue::new(
                    field,
                    format!("{value} Hz is outside 0.1–1000 Hz"),
                ));
            }
        }
        self.directions.validate()?;
        crate::config::ranges::GOAL_TOLERANCE_M.check(self.goals.tolerance, "goals.tolerance")?;
        crate::config::ranges::YAW_TOLERANCE_RAD.check(self.goals.yaw_tolerance, "goals.yaw_tolerance")?;
        for endpoint in &self.zenoh.listen {
            check_endpoint(endpoint, "zenoh.listen")?;
            if !self.zenoh.expose && !is_loopback_endpoint(endpoint) {
                return Err(InvalidValue::new(
                    "zenoh.listen",
                    format!(
                        "{endpoint:?} is reachable from other machines; set zenoh.expose = true to allow it (and see README \"Connecting a ROS 2 robot\" for TLS and access control)"
                    ),
                ));
            }
        }
        for endpoint in &self.zenoh.connect {
            check_endpoint(endpoint, "zenoh.connect")?;
        }
        self.frames.validate()
    }
}

/// A ROS 2 name: segments of letters, digits and `_`, separated by `/`, a segment not starting
/// with a digit (REP-144's rules, `~` and substitutions left out).
pub fn valid_ros_name(name: &str) -> bool {
    let body = name.strip_prefix('/').unwrap_or(name);
    !body.is_empty()
        && body.split('/').all(|segment| {
            !segment.is_empty()
                && !segment.starts_with(|c: char| c.is_ascii_digit())
                && segment.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        })
}

fn check_endpoint(endpoint: &str, field: &'static str) -> Result<(), InvalidValue> {
    let known = ["tcp/", "tls/"];
    if !known.iter().any(|p| endpoint.starts_with(p)) || !endpoint.contains(':') {
        return Err(InvalidValue::new(
            field,
            format!("{endpoint:?} is not a Zenoh endpoint this build speaks (tcp/HOST:PORT, or tls/HOST:PORT with the `tls` feature)"),
        ));
    }
    if endpoint.starts_with("tls/") && !cfg!(feature = "tls") {
        return Err(InvalidValue::new(
            field,
            format!(
                "{endpoint:?}: this build has no TLS transport (build the runtime with `--features tls`)"
            ),
        ));
    }
    Ok(())
}

/// Whether an endpoint listens on loopback only (`127.x`, `[::1]`, `localhost`).
pub fn is_loopback_endpoint(endpoint: &str) -> bool {
    let address = endpoint.split_once('/').map_or(endpoint, |(_, rest)| rest);
    let address = address.split('#').next().unwrap_or(address);
    let host = match address.rsplit_once(':') {
        Some((host, _port)) => host,
        None => address,
    };
    let host = host.trim_start_matches('[').trim_end_matches(']');
    host == "localhost"
        || host == "::1"
        || host
            .parse::<std::net::Ipv4Addr>()
            .is_ok_and(|ip| ip.is_loopback())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_defaults_are_valid_and_listen_on_localhost_only() {
        let config = BridgeConfig::default();
        config.validate().unwrap();
        assert!(config.zenoh.listen.iter().all(|e| is_loopback_endpoint(e)));
    }

    #[test]
    fn listening_beyond_loopback_must_be_asked_for() {
        let mut config = BridgeConfig::default();
        config.zenoh.listen = vec!["tcp/0.0.0.0:7447".to_string()];
        let error = config.validate().unwrap_err();
        assert_eq!(error.field, "zenoh.listen");
        config.zenoh.expose = true;
        config.validate().unwrap();
    }

    #[test]
    fn errors_name_the_file_line_and_field() {
        let dir = std::env::temp_dir().join(format!("astron-bridge-config-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bridge.toml");
        std::fs::write(&path, "robot = \"r\"\n[topics]\nscan = \"/9scan\"\n").unwrap();
        let error = BridgeConfig::load(&path).unwrap_err();
        assert_eq!((error.line, error.column), (3, 8), "{error}");
        assert!(error.message.contains("topics.scan"), "{error}");
        std::fs::write(&path, "[ros]\nstyle = \"dds\"\n").unwrap();
        let error = BridgeConfig::load(&path).unwrap_err();
        assert_eq!(error.line, 2, "{error}");
        std::fs::write(&path, "[zenoh]\nlisten = [\"udp/1.2.3.4:1\"]\n").unwrap();
        assert!(BridgeConfig::load(&path)
            .unwrap_err()
            .message
            .contains("zenoh.listen"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_bundled_turtlebot_configs_load() {
        for name in ["ros2-turtlebot.toml", "ros2-turtlebot-rmw-zenoh.toml"] {
            let path = Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../fixtures/config")
                .join(name);
            let config = BridgeConfig::load(&path).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(config.frames.laser, "base_scan", "{name}");
        }
    }

    #[test]
    fn ros_names() {
        assert!(valid_ros_name("/scan"));
        assert!(valid_ros_name("tb3/scan"));
        assert!(!valid_ros_name("/"));
        assert!(!valid_ros_name("/a//b"));
        assert!(!valid_ros_name("/2d"));
        assert!(!valid_ros_name("/a-b"));
    }
}
