//! `astron bridge --config C`: its own process between the robot's iceoryx2 topics and a Zenoh
//! session that speaks ROS 2 (CDR, in the key style of the config).
//!
//! - **In** (a ROS robot): `LaserScan` → `perception/scan`; `Odometry` and amcl's
//!   `PoseWithCovarianceStamped` → `localization/pose`; `PoseStamped` goals → a goto task on
//!   `task/request`; `OccupancyGrid` → `map`; `astron_msgs/Persons` → `perception/persons`.
//! - **Out**: the task status and the runtime status as JSON in `std_msgs/String`; with
//!   `directions` set to "out" (watching a simulated robot), astron's scan, odometry, pose and
//!   commands as ROS messages.
//! - **Fleet**: astron's own `task/request`, `task/status` and `runtime/status` under
//!   `astron/<robot>/…` (postcard, the recording's encoding), for `astron task --zenoh`.
//!
//! **The pose.** amcl publishes where the robot was when it last corrected, a few times a second;
//! odometry comes at the base's rate. As a ROS navigation stack does with tf (map → odom from
//! amcl, odom → base_link from odometry), the bridge keeps the correction `map ← odom` from
//! each amcl pose and the odometry of the same instant (the odometry sample nearest its stamp),
//! and publishes `map ← odom ∘ odom ← base` at every odometry sample. Before the first odometry,
//! or without the odom topic, amcl's poses go through as they are.
//!
//! **Stamps** are rebased from the wall clock onto `CLOCK_MONOTONIC` ([`super::clock`]); a frame
//! stamped in the future is refused and counted.
//!
//! **Nothing here can hold up the control loop**: the loop never waits on this process; Zenoh's
//! threads hand samples over through a bounded inbox (a flood drops and counts, never queues);
//! outgoing puts drop rather than block when the network is congested, so a dead or slow Zenoh
//! peer costs the runtime nothing. Every refused frame is counted by topic and reason; the counts
//! go out once a second on `astron/<robot>/bridge/status` (JSON) and are printed at exit.

use std::collections::{BTreeMap, VecDeque};
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;

use perception_bridge::recording::Payload;
use perception_bridge::recording::Topic as RecordedTopic;
use perception_bridge::ros2::convert::{self, ConvertError};
use perception_bridge::ros2::msg::{
    Header as RosHeader, LaserScan, OccupancyGrid, Odometry as RosOdometry, Path as RosPath, Persons,
    PoseStamped, PoseWithCovarianceStamped, RosMessage, StringMsg, Time, Twist, TwistStamped,
};
use perception_bridge::wire::{
    task_kind, MapFrame, ObjectsFrame, PersonsFrame, PlanPath, PoseFrame, RuntimeStatus, ScanFrame,
    TaskRequest, TaskStatus,
};
use serde::Serialize;
use zenoh::Wait as _;

use crate::platform::os;
use crate::ros2::clock::{self, Now, Rebased};
use crate::ros2::config::{BridgeConfig, Direction};
use crate::ros2::keys::{Keys, Qos, RosType};
use crate::ros2::link::{declare_token, Arrival, InCounts, Inbox, RosPublisher, ZenohError};
use crate::ros2::session::{self, SessionError};
use crate::transport::{
    CmdVelTopic, IpcError, IpcRoot, MapTopic, Notifier, Objects, Odom, Persons as PersonsTopic, PlanTopic,
    Ports, Pose, Publisher, Role, Scan, Status, Subscriber, TaskRequests, TaskStatusTopic,
    TASK_REQUEST_READY,
};

/// Why the bridge stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    /// The configuration.
    #[error("configuration: {0}")]
    Config(#[from] crate::config::InvalidValue),
    /// The Zenoh session.
    #[error(transparent)]
    Session(#[from] SessionError),
    /// A Zenoh declaration.
    #[error(transparent)]
    Zenoh(#[from] ZenohError),
    /// iceoryx2.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The semantic map's scenario.
    #[error(transparent)]
    Load(#[from] crate::onboard::LoadError),
    /// The semantic map's scenario has objects the wire cannot carry.
    #[error("semantic_map.scenario: {0}")]
    Objects(#[from] perception_bridge::convert::ConvertError),
}

/// The inbound topics.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum InTopic {
    /// LaserScan.
    Scan,
    /// Odometry.
    Odom,
    /// amcl's pose.
    Pose,
    /// RViz goals.
    Goal,
    /// Occupancy grids.
    Map,
    /// astron_msgs/Persons.
    People,
    /// astron's own task requests from the fleet.
    FleetTask,
}

impl InTopic {
    /// The topic's name in counts and messages.
    pub fn name(self) -> &'static str {
        match self {
            InTopic::Scan => "scan",
            InTopic::Odom => "odom",
            InTopic::Pose => "pose",
            InTopic::Goal => "goal",
            InTopic::Map => "map",
            InTopic::People => "people",
            InTopic::FleetTask => "fleet_task",
        }
    }
}

/// What became of one inbound topic's samples.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct TopicCounts {
    /// Arrived from Zenoh.
    pub received: u64,
    /// Published on iceoryx2.
    pub forwarded: u64,
    /// Not a CDR encoding of the type (cut short, a lying length, bad encapsulation).
    pub malformed: u64,
    /// On a key of another type.
    pub wrong_type: u64,
    /// In a frame the config does not name for the topic.
    pub wrong_frame: u64,
    /// Decoded, but refused: non-finite numbers, too many ranges, a grid whose data does not
    /// match its size.
    pub invalid: u64,
    /// Stamped ahead of this machine's clock.
    pub future_stamped: u64,
    /// Dropped because the bridge had not taken the previous ones.
    pub backlog: u64,
}

/// The bridge's report: per inbound topic, and what went out.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct BridgeReport {
    /// Inbound topics by name.
    pub inbound: BTreeMap<&'static str, TopicCounts>,
    /// Outbound messages sent, by ROS topic name.
    pub outbound: BTreeMap<String, u64>,
    /// The last refusal's reason, by topic, for the log.
    #[serde(skip)]
    pub last_refusal: BTreeMap<&'static str, String>,
}

/// How a refused frame is counted.
enum Refusal {
    Malformed(String),
    WrongFrame(String),
    Invalid(String),
    Future,
}

impl From<ConvertError> for Refusal {
    fn from(error: ConvertError) -> Self {
        match error {
            ConvertError::Frame { .. } => Refusal::WrongFrame(error.to_string()),
            _ => Refusal::Invalid(error.to_string()),
        }
    }
}

/// `map ← odom` from amcl and the odometry, and the pose at each odometry sample.
#[derive(Debug, Default)]
struct PoseFusion {
    /// Recent odometry: monotonic stamp, `[x, y, yaw]` in the odom frame.
    odometry: VecDeque<(u64, [f64; 3])>,
    map_from_odom: Option<[f64; 3]>,
}

/// Odometry kept to match amcl's stamps: 2 s at 50 Hz.
const ODOMETRY_KEPT: usize = 100;

impl PoseFusion {
    /// A localisation estimate `map ← base` at `stamp`: the new correction; returns the pose to
    /// publish now (the estimate itself).
    fn localisation(&mut self, stamp: u64, map_base: [f64; 3]) -> [f64; 3] {
        if let Some(&(_, odom_base)) = self
            .odometry
            .iter()
            .min_by_key(|(odom_stamp, _)| odom_stamp.abs_diff(stamp))
        {
            self.map_from_odom = Some(compose(map_base, inverse(odom_base)));
        }
        map_base
    }

    /// An odometry sample; the pose in the map once there is a correction.
    fn odometry(&mut self, stamp: u64, odom_base: [f64; 3]) -> Option<[f64; 3]> {
        if self.odometry.len() == ODOMETRY_KEPT {
            self.odometry.pop_front();
        }
        self.odometry.push_back((stamp, odom_base));
        self.map_from_odom
            .map(|correction| compose(correction, odom_base))
    }
}

/// `a ∘ b` of planar poses `[x, y, yaw]`.
pub fn compose(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    let (sin, cos) = a[2].sin_cos();
    [
        a[0] + cos * b[0] - sin * b[1],
        a[1] + sin * b[0] + cos * b[1],
        controllers::math::wrap_angle(a[2] + b[2]),
    ]
}

/// The inverse of a planar pose.
pub fn inverse(a: [f64; 3]) -> [f64; 3] {
    let (sin, cos) = a[2].sin_cos();
    [
        -(cos * a[0] + sin * a[1]),
        sin * a[0] - cos * a[1],
        controllers::math::wrap_angle(-a[2]),
    ]
}

/// The iceoryx2 side of the bridge.
struct Ipc {
    scan_out: Option<Publisher<Scan>>,
    pose_out: Option<Publisher<Pose>>,
    persons_out: Option<Publisher<PersonsTopic>>,
    map_out: Option<Publisher<MapTopic>>,
    tasks_out: Publisher<TaskRequests>,
    task_ready: Notifier,
    task_status_in: Subscriber<TaskStatusTopic>,
    status_in: Subscriber<Status>,
    plan_in: Option<Subscriber<PlanTopic>>,
    scan_in: Option<Subscriber<Scan>>,
    odom_in: Option<Subscriber<Odom>>,
    pose_in: Option<Subscriber<Pose>>,
    persons_in: Option<Subscriber<PersonsTopic>>,
    cmd_vel_in: Option<Subscriber<CmdVelTopic>>,
    objects_out: Option<(Publisher<Objects>, Box<ObjectsFrame>)>,
    _ports: Ports,
}

/// The ROS side's outgoing topics.
#[derive(Default)]
struct RosOut {
    task_status: Option<RosPublisher>,
    status: Option<RosPublisher>,
    scan: Option<RosPublisher>,
    odom: Option<RosPublisher>,
    pose: Option<RosPublisher>,
    cmd_vel: Option<RosPublisher>,
    plan: Option<RosPublisher>,
    fleet_task_status: Option<zenoh::pubsub::Publisher<'static>>,
    fleet_status: Option<zenoh::pubsub::Publisher<'static>>,
    bridge_status: Option<zenoh::pubsub::Publisher<'static>>,
}

/// Runs the bridge until SIGINT / SIGTERM; returns its counts.
pub fn run(config: BridgeConfig, ipc: &IpcRoot) -> Result<BridgeReport, BridgeError> {
    let _span = tracing::info_span!("bridge", robot = %config.robot).entered();
    config.validate()?;
    os::install_termination_handler();
    let session = session::open(&config.zenoh)?;
    let mut keys = Keys::new(&config.ros, session.zid().to_string());
    let _node_token = declare_token(&session, keys.node_token().as_deref())?;
    let ports = Ports::for_role(ipc, &config.robot, Role::Bridge)?;
    let d = &config.directions;
    let t = &config.topics;
    let on = |name: &str, direction: Direction, wanted: Direction| !name.is_empty() && direction == wanted;

    // Inbound: one inbox for every Zenoh subscription.
    let inbox = Inbox::<InTopic>::new(256);
    let mut counts: BTreeMap<InTopic, Arc<InCounts>> = BTreeMap::new();
    let mut subscriptions = Vec::new();
    let mut tokens = Vec::new();
    let mut subscribe =
        |topic: InTopic, name: &str, ty: RosType, qos: Qos, keys: &mut Keys| -> Result<(), BridgeError> {
            let counter = Arc::new(InCounts::default());
            counts.insert(topic, counter.clone());
            let key = keys.subscription_key(name, ty);
            let checker = keys.clone();
            subscriptions.push(inbox.subscribe(&session, key, topic, counter, move |key| {
                checker.key_has_type(key, ty)
            })?);
            let entity = keys.entity(crate::ros2::keys::Direction::Subscribe, name, ty, qos);
            tokens.push(declare_token(&session, entity.token.as_deref())?);
            Ok(())
        };
    if on(&t.scan, d.scan, Direction::In) {
        subscribe(
            InTopic::Scan,
            &t.scan,
            RosType::of::<LaserScan>(),
            Qos::SENSOR_DATA,
            &mut keys,
        )?;
    }
    if on(&t.odom, d.odom, Direction::In) {
        subscribe(
            InTopic::Odom,
            &t.odom,
            RosType::of::<RosOdometry>(),
            Qos::DEFAULT,
            &mut keys,
        )?;
    }
    if on(&t.pose, d.pose, Direction::In) {
        subscribe(
            InTopic::Pose,
            &t.pose,
            RosType::of::<PoseWithCovarianceStamped>(),
            Qos::DEFAULT,
            &mut keys,
        )?;
    }
    if !t.goal.is_empty() {
        subscribe(
            InTopic::Goal,
            &t.goal,
            RosType::of::<PoseStamped>(),
            Qos::DEFAULT,
            &mut keys,
        )?;
    }
    if !t.map.is_empty() {
        subscribe(
            InTopic::Map,
            &t.map,
            RosType::of::<OccupancyGrid>(),
            Qos::MAP,
            &mut keys,
        )?;
    }
    if on(&t.people, d.people, Direction::In) {
        subscribe(
            InTopic::People,
            &t.people,
            RosType::of::<Persons>(),
            Qos::SENSOR_DATA,
            &mut keys,
        )?;
    }
    if config.fleet.enabled {
        let counter = Arc::new(InCounts::default());
        counts.insert(InTopic::FleetTask, counter.clone());
        subscriptions.push(inbox.subscribe(
            &session,
            fleet_key(&config.robot, RecordedTopic::TaskRequest),
            InTopic::FleetTask,
            counter,
            |_| true,
        )?);
    }

    // Outbound.
    let string_type = RosType::of::<StringMsg>();
    let mut out = RosOut::default();
    let declare = |name: &str, ty: RosType, qos: Qos, urgent: bool, keys: &mut Keys| {
        RosPublisher::declare(&session, keys, name, ty, qos, urgent).map(Some)
    };
    if !t.task_status.is_empty() {
        out.task_status = declare(&t.task_status, string_type, Qos::DEFAULT, false, &mut keys)?;
    }
    if !t.status.is_empty() {
        out.status = declare(&t.status, string_type, Qos::DEFAULT, false, &mut keys)?;
    }
    if on(&t.scan, d.scan, Direction::Out) {
        out.scan = declare(
            &t.scan,
            RosType::of::<LaserScan>(),
            Qos::SENSOR_DATA,
            false,
            &mut keys,
        )?;
    }
    if on(&t.odom, d.odom, Direction::Out) {
        out.odom = declare(
            &t.odom,
            RosType::of::<RosOdometry>(),
            Qos::DEFAULT,
            false,
            &mut keys,
        )?;
    }
    if on(&t.pose, d.pose, Direction::Out) {
        out.pose = declare(
            &t.pose,
            RosType::of::<PoseWithCovarianceStamped>(),
            Qos::DEFAULT,
            false,
            &mut keys,
        )?;
    }
    if !t.plan.is_empty() {
        out.plan = declare(&t.plan, RosType::of::<RosPath>(), Qos::DEFAULT, false, &mut keys)?;
    }
    if on(&t.cmd_vel, d.cmd_vel, Direction::Out) {
        let ty = if config.ros.cmd_vel_stamped {
            RosType::of::<TwistStamped>()
        } else {
            RosType::of::<Twist>()
        };
        out.cmd_vel = declare(&t.cmd_vel, ty, Qos::DEFAULT, true, &mut keys)?;
    }
    let plain = |key: String| {
        session
            .declare_publisher(key.clone())
            .congestion_control(zenoh::qos::CongestionControl::Drop)
            .wait()
            .map_err(|e| ZenohError::new("publisher", &key, e))
    };
    if config.fleet.enabled {
        out.fleet_task_status = Some(plain(fleet_key(&config.robot, RecordedTopic::TaskStatus))?);
        out.fleet_status = Some(plain(fleet_key(&config.robot, RecordedTopic::Status))?);
    }
    out.bridge_status = Some(plain(format!("astron/{}/bridge/status", config.robot))?);

    let ipc_ports = Ipc {
        scan_out: on(&t.scan, d.scan, Direction::In)
            .then(|| ports.publisher())
            .transpose()?,
        pose_out: on(&t.pose, d.pose, Direction::In)
            .then(|| ports.publisher())
            .transpose()?,
        persons_out: on(&t.people, d.people, Direction::In)
            .then(|| ports.publisher())
            .transpose()?,
        map_out: (!t.map.is_empty()).then(|| ports.publisher()).transpose()?,
        tasks_out: ports.publisher()?,
        task_ready: ports.notifier(TASK_REQUEST_READY)?,
        task_status_in: ports.subscriber()?,
        status_in: ports.subscriber()?,
        plan_in: out.plan.is_some().then(|| ports.subscriber()).transpose()?,
        scan_in: out.scan.is_some().then(|| ports.subscriber()).transpose()?,
        odom_in: out.odom.is_some().then(|| ports.subscriber()).transpose()?,
        pose_in: out.pose.is_some().then(|| ports.subscriber()).transpose()?,
        persons_in: None,
        cmd_vel_in: out.cmd_vel.is_some().then(|| ports.subscriber()).transpose()?,
        objects_out: match static_objects(&config)? {
            Some(frame) => Some((ports.publisher()?, frame)),
            None => None,
        },
        _ports: ports,
    };
    tracing::info!(
        "robot {} on Zenoh {} (listen {:?}, connect {:?}), {} keys, {} subscription(s)",
        config.robot,
        session.zid(),
        config.zenoh.listen,
        config.zenoh.connect,
        match config.ros.style {
            crate::ros2::config::KeyStyle::Ros2dds => "zenoh-bridge-ros2dds",
            crate::ros2::config::KeyStyle::RmwZenoh => "rmw_zenoh",
        },
        subscriptions.len()
    );
    let mut bridge = Bridge::new(config, ipc_ports, out, counts);
    while !os::termination_requested() {
        match inbox.receiver.recv_timeout(Duration::from_millis(2)) {
            Ok(arrival) => bridge.take(arrival)?,
            Err(crossbeam_channel::RecvTimeoutError::Timeout) => {}
            Err(crossbeam_channel::RecvTimeoutError::Disconnected) => break,
        }
        bridge.send_outbound()?;
    }
    drop(subscriptions);
    drop(tokens);
    let report = bridge.report();
    tracing::info!("stopping; {}", summary_line(&report));
    let _ = session.close().wait();
    Ok(report)
}

/// The semantic map of `semantic_map.scenario`, if the config names one.
fn static_objects(config: &BridgeConfig) -> Result<Option<Box<ObjectsFrame>>, BridgeError> {
    let path = &config.semantic_map.scenario;
    if path.as_os_str().is_empty() {
        return Ok(None);
    }
    let world = planner::scenario::load_scenario(path).map_err(crate::onboard::LoadError::from)?;
    let frame = perception_bridge::convert::objects_frame(
        &world,
        &world.initial_state(),
        perception_bridge::wire::Header::default(),
        1,
    )?;
    Ok(Some(Box::new(frame)))
}

/// `astron/<robot>/<topic>`: astron's own topics over Zenoh.
pub fn fleet_key(robot: &str, topic: RecordedTopic) -> String {
    format!("astron/{robot}/{}", topic.name())
}

/// One line of counts: what was forwarded and what was refused, by topic.
pub fn summary_line(report: &BridgeReport) -> String {
    let mut line = String::new();
    for (name, c) in &report.inbound {
        if !line.is_empty() {
            line.push_str("; ");
        }
        line.push_str(&format!("{name}: {} in, {} forwarded", c.received, c.forwarded));
        for (count, what) in [
            (c.malformed, "malformed"),
            (c.wrong_type, "of another type"),
            (c.wrong_frame, "in another frame"),
            (c.invalid, "invalid"),
            (c.future_stamped, "stamped in the future"),
            (c.backlog, "dropped (backlog)"),
        ] {
            if count > 0 {
                line.push_str(&format!(", {count} {what}"));
            }
        }
    }
    line
}

struct Bridge {
    config: BridgeConfig,
    ipc: Ipc,
    out: RosOut,
    counts: BTreeMap<InTopic, Arc<InCounts>>,
    report: BridgeReport,
    fusion: PoseFusion,
    scan: Box<ScanFrame>,
    map: Box<MapFrame>,
    persons: Box<PersonsFrame>,
    last_status_ns: u64,
    last_report_ns: u64,
    last_objects_ns: u64,
    pending_plan: Option<Box<PlanPath>>,
    plan_waiting: bool,
    last_plan_ns: u64,
    logged: BTreeMap<&'static str, u64>,
    postcard: Vec<u8>,
}

impl Bridge {
    fn new(config: BridgeConfig, ipc: Ipc, out: RosOut, counts: BTreeMap<InTopic, Arc<InCounts>>) -> Self {
        let mut report = BridgeReport::default();
        for topic in counts.keys() {
            report.inbound.insert(topic.name(), TopicCounts::default());
        }
        Self {
            config,
            ipc,
            out,
            counts,
            report,
            fusion: PoseFusion::default(),
            scan: Box::default(),
            map: MapFrame::new_boxed(),
            persons: Box::default(),
            last_status_ns: 0,
            last_report_ns: 0,
            last_objects_ns: 0,
            pending_plan: None,
            plan_waiting: false,
            last_plan_ns: 0,
            logged: BTreeMap::new(),
            postcard: Vec::with_capacity(4096),
        }
    }

    fn counts_of(&mut self, topic: InTopic) -> &mut TopicCounts {
        self.report.inbound.entry(topic.name()).or_default()
    }

    fn take(&mut self, arrival: Arrival<InTopic>) -> Result<(), BridgeError> {
        let topic = arrival.topic;
        let bytes = arrival.payload.to_bytes();
        match self.forward(topic, &bytes, arrival.received) {
            Ok(()) => self.counts_of(topic).forwarded += 1,
            Err(Refused::Ipc(error)) => return Err(error.into()),
            Err(Refused::Frame(refusal)) => self.refused(topic, refusal),
        }
        Ok(())
    }

    fn refused(&mut self, topic: InTopic, refusal: Refusal) {
        let counts = self.counts_of(topic);
        let message = match refusal {
            Refusal::Malformed(message) => {
                counts.malformed += 1;
                message
            }
            Refusal::WrongFrame(message) => {
                counts.wrong_frame += 1;
                message
            }
            Refusal::Invalid(message) => {
                counts.invalid += 1;
                message
            }
            Refusal::Future => {
                counts.future_stamped += 1;
                "stamped ahead of this machine's clock".to_string()
            }
        };
        // Logged the first time and then at most every 100th, so a flood cannot fill the log.
        let seen = self.logged.entry(topic.name()).or_insert(0);
        if seen.is_multiple_of(100) {
            tracing::warn!(
                "refused a {} message ({} so far): {message}",
                topic.name(),
                *seen + 1
            );
        }
        *seen += 1;
        self.report.last_refusal.insert(topic.name(), message);
    }

    fn forward(&mut self, topic: InTopic, bytes: &[u8], received: Now) -> Result<(), Refused> {
        let frames = &self.config.frames;
        match topic {
            InTopic::Scan => {
                let scan = decode::<LaserScan>(bytes)?;
                convert::check_frame("scan", &frames.laser, &scan.header.frame_id).map_err(Refusal::from)?;
                let stamp = rebase(&scan.header.stamp, received)?;
                convert::scan_to_wire(&scan, stamp, &mut self.scan).map_err(Refusal::from)?;
                if let Some(publisher) = &mut self.ipc.scan_out {
                    publisher.publish_from(&self.scan)?;
                }
            }
            InTopic::Odom => {
                let odom = decode::<RosOdometry>(bytes)?;
                convert::check_frame("odom", &frames.odom, &odom.header.frame_id).map_err(Refusal::from)?;
                convert::check_frame("odom.child_frame_id", &frames.base, &odom.child_frame_id)
                    .map_err(Refusal::from)?;
                let stamp = rebase(&odom.header.stamp, received)?;
                let wire = convert::odometry_to_wire(&odom, stamp).map_err(Refusal::from)?;
                if let Some(pose) = self.fusion.odometry(stamp, [wire.x, wire.y, wire.yaw]) {
                    self.publish_pose(stamp, pose)?;
                }
            }
            InTopic::Pose => {
                let estimate = decode::<PoseWithCovarianceStamped>(bytes)?;
                convert::check_frame("pose", &frames.map, &estimate.header.frame_id)
                    .map_err(Refusal::from)?;
                let stamp = rebase(&estimate.header.stamp, received)?;
                let frame = convert::pose_to_wire(&estimate.pose.pose, stamp).map_err(Refusal::from)?;
                let pose = self.fusion.localisation(stamp, [frame.x, frame.y, frame.yaw]);
                self.publish_pose(stamp, pose)?;
            }
            InTopic::Goal => {
                let goal = decode::<PoseStamped>(bytes)?;
                convert::check_frame("goal", &frames.map, &goal.header.frame_id).map_err(Refusal::from)?;
                let pose = convert::pose_to_wire(&goal.pose, received.monotonic_ns).map_err(Refusal::from)?;
                let request = TaskRequest {
                    kind: task_kind::GOTO,
                    has_yaw: 1,
                    goal: [pose.x, pose.y, pose.yaw],
                    tolerance: self.config.goals.tolerance,
                    yaw_tolerance: self.config.goals.yaw_tolerance,
                    ..TaskRequest::default()
                };
                self.send_task(request, received)?;
            }
            InTopic::Map => {
                let grid = decode::<OccupancyGrid>(bytes)?;
                convert::check_frame("map", &frames.map, &grid.header.frame_id).map_err(Refusal::from)?;
                convert::occupancy_grid_to_wire(&grid, received.monotonic_ns, &mut self.map)
                    .map_err(Refusal::from)?;
                if let Some(publisher) = &mut self.ipc.map_out {
                    publisher.publish_from(&self.map)?;
                }
            }
            InTopic::People => {
                let persons = decode::<Persons>(bytes)?;
                convert::check_frame("people", &frames.map, &persons.header.frame_id)
                    .map_err(Refusal::from)?;
                let stamp = rebase(&persons.header.stamp, received)?;
                convert::persons_to_wire(&persons, stamp, &mut self.persons).map_err(Refusal::from)?;
                if let Some(publisher) = &mut self.ipc.persons_out {
                    publisher.publish_from(&self.persons)?;
                }
            }
            InTopic::FleetTask => {
                let request = match Payload::decode(RecordedTopic::TaskRequest, bytes) {
                    Ok(Payload::TaskRequest(request)) => *request,
                    Ok(_) => return Err(Refusal::Malformed("not a task request".to_string()).into()),
                    Err(error) => return Err(Refusal::Malformed(error.to_string()).into()),
                };
                // The sender's id is kept: its statuses name it, and the sender follows them.
                self.ipc.tasks_out.publish(TaskRequest {
                    header: perception_bridge::wire::Header {
                        stamp_ns: received.monotonic_ns,
                        seq: 0,
                    },
                    ..request
                })?;
                self.ipc.task_ready.notify()?;
            }
        }
        Ok(())
    }

    fn publish_pose(&mut self, stamp: u64, [x, y, yaw]: [f64; 3]) -> Result<(), Refused> {
        if let Some(publisher) = &mut self.ipc.pose_out {
            publisher.publish(PoseFrame {
                header: perception_bridge::wire::Header {
                    stamp_ns: stamp,
                    seq: 0,
                },
                x,
                y,
                yaw,
            })?;
        }
        Ok(())
    }

    fn send_task(&mut self, mut request: TaskRequest, received: Now) -> Result<(), Refused> {
        // The id the statuses will name: the monotonic clock's ns, unique on this machine
        // (as `astron task` numbers its requests).
        request.id = received.monotonic_ns.max(1);
        request.header.stamp_ns = received.monotonic_ns;
        self.ipc.tasks_out.publish(request)?;
        self.ipc.task_ready.notify()?;
        tracing::info!(
            "goal ({:.2}, {:.2}, {:.2}) sent as task {}",
            request.goal[0],
            request.goal[1],
            request.goal[2],
            request.id
        );
        Ok(())
    }

    /// Whatever astron published since the last call goes out.
    fn send_outbound(&mut self) -> Result<(), BridgeError> {
        let now = Now::read();
        // Task statuses: every one (they change rarely and each matters).
        let mut statuses: Vec<TaskStatus> = Vec::new();
        self.ipc
            .task_status_in
            .drain(&mut |status: &TaskStatus| statuses.push(*status))?;
        for status in statuses {
            if let Some(publisher) = &mut self.out.task_status {
                let json = task_status_json(&status);
                publisher.put(&StringMsg { data: json }.to_cdr())?;
                *self
                    .report
                    .outbound
                    .entry(self.config.topics.task_status.clone())
                    .or_default() += 1;
            }
            if let Some(publisher) = &self.out.fleet_task_status {
                self.postcard.clear();
                if Payload::TaskStatus(Box::new(status))
                    .encode(&mut self.postcard)
                    .is_ok()
                {
                    publisher
                        .put(self.postcard.clone())
                        .wait()
                        .map_err(|e| ZenohError::new("put", "task/status", e))?;
                }
            }
        }
        // Runtime status: the newest, at most `rates.status` a second.
        let mut newest: Option<RuntimeStatus> = None;
        self.ipc
            .status_in
            .drain(&mut |status: &RuntimeStatus| newest = Some(*status))?;
        let status_period = (1e9 / self.config.rates.status) as u64;
        if let Some(status) = newest {
            if now.monotonic_ns.saturating_sub(self.last_status_ns) >= status_period {
                self.last_status_ns = now.monotonic_ns;
                if let Some(publisher) = &mut self.out.status {
                    publisher.put(
                        &StringMsg {
                            data: runtime_status_json(&status),
                        }
                        .to_cdr(),
                    )?;
                    *self
                        .report
                        .outbound
                        .entry(self.config.topics.status.clone())
                        .or_default() += 1;
                }
                if let Some(publisher) = &self.out.fleet_status {
                    self.postcard.clear();
                    if Payload::Status(Box::new(status))
                        .encode(&mut self.postcard)
                        .is_ok()
                    {
                        publisher
                            .put(self.postcard.clone())
                            .wait()
                            .map_err(|e| ZenohError::new("put", "runtime/status", e))?;
                    }
                }
            }
        }
        self.send_plan(now)?;
        self.mirror(now)?;
        if let Some((publisher, frame)) = &mut self.ipc.objects_out {
            if now.monotonic_ns.saturating_sub(self.last_objects_ns) >= 1_000_000_000 {
                self.last_objects_ns = now.monotonic_ns;
                frame.header.stamp_ns = now.monotonic_ns;
                publisher.publish_from(frame)?;
            }
        }
        if now.monotonic_ns.saturating_sub(self.last_report_ns) >= 1_000_000_000 {
            self.last_report_ns = now.monotonic_ns;
            let report = self.report();
            if let (Some(publisher), Ok(json)) = (&self.out.bridge_status, serde_json::to_vec(&report)) {
                publisher
                    .put(json)
                    .wait()
                    .map_err(|e| ZenohError::new("put", "bridge/status", e))?;
            }
        }
        Ok(())
    }

    /// The newest plan as a `nav_msgs/Path`, at most `rates.plan` a second; a plan that came
    /// sooner waits for its turn (only the newest is kept).
    fn send_plan(&mut self, now: Now) -> Result<(), BridgeError> {
        let Some(subscriber) = &self.ipc.plan_in else {
            return Ok(());
        };
        let pending = &mut self.pending_plan;
        subscriber.visit_newest(|plan: &PlanPath| {
            if plan.validated().is_ok() {
                **pending.get_or_insert_with(Box::default) = *plan;
                self.plan_waiting = true;
            }
        })?;
        let period = (1e9 / self.config.rates.plan) as u64;
        if !self.plan_waiting || now.monotonic_ns.saturating_sub(self.last_plan_ns) < period {
            return Ok(());
        }
        let (Some(plan), Some(publisher)) = (&self.pending_plan, &mut self.out.plan) else {
            return Ok(());
        };
        let points = plan.validated().unwrap_or(&[]);
        let message = convert::path_message(
            &self.config.frames.map,
            clock::to_wall(plan.header.stamp_ns, now),
            points,
        );
        publisher.put(&message.to_cdr())?;
        self.plan_waiting = false;
        self.last_plan_ns = now.monotonic_ns;
        *self
            .report
            .outbound
            .entry(self.config.topics.plan.clone())
            .or_default() += 1;
        Ok(())
    }

    /// astron → ROS for a watched (simulated) robot.
    fn mirror(&mut self, now: Now) -> Result<(), BridgeError> {
        let (t, frames) = (&self.config.topics, &self.config.frames);
        if let (Some(subscriber), Some(publisher)) = (&self.ipc.scan_in, &mut self.out.scan) {
            let mut newest = None;
            subscriber.visit_newest(|scan: &ScanFrame| {
                newest = Some(convert::scan_from_wire(
                    scan,
                    clock::to_wall(scan.header.stamp_ns, now),
                    &frames.laser,
                ));
            })?;
            if let Some(scan) = newest {
                publisher.put(&scan.to_cdr())?;
                *self.report.outbound.entry(t.scan.clone()).or_default() += 1;
            }
        }
        if let (Some(subscriber), Some(publisher)) = (&self.ipc.odom_in, &mut self.out.odom) {
            let mut sent = 0;
            let mut failed = None;
            subscriber.drain(&mut |odom: &perception_bridge::wire::Odometry| {
                let message = convert::odometry_from_wire(
                    odom,
                    clock::to_wall(odom.header.stamp_ns, now),
                    &frames.odom,
                    &frames.base,
                );
                if let Err(error) = publisher.put(&message.to_cdr()) {
                    failed = Some(error);
                }
                sent += 1;
            })?;
            if let Some(error) = failed {
                return Err(error.into());
            }
            *self.report.outbound.entry(t.odom.clone()).or_default() += sent;
        }
        if let (Some(subscriber), Some(publisher)) = (&self.ipc.pose_in, &mut self.out.pose) {
            let mut newest = None;
            subscriber.visit_newest(|pose: &PoseFrame| newest = Some(*pose))?;
            if let Some(pose) = newest {
                let message = convert::pose_with_covariance_from_wire(
                    &pose,
                    clock::to_wall(pose.header.stamp_ns, now),
                    &frames.map,
                );
                publisher.put(&message.to_cdr())?;
                *self.report.outbound.entry(t.pose.clone()).or_default() += 1;
            }
        }
        if let (Some(subscriber), Some(publisher)) = (&self.ipc.cmd_vel_in, &mut self.out.cmd_vel) {
            let stamped = self.config.ros.cmd_vel_stamped;
            let base = frames.base.clone();
            let mut sent = 0;
            let mut failed = None;
            subscriber.drain(&mut |command: &perception_bridge::wire::CmdVel| {
                let twist = convert::cmd_vel_to_twist(command);
                let bytes = if stamped {
                    TwistStamped {
                        header: RosHeader {
                            stamp: clock::to_wall(command.header.stamp_ns, now),
                            frame_id: base.clone(),
                        },
                        twist,
                    }
                    .to_cdr()
                } else {
                    twist.to_cdr()
                };
                if let Err(error) = publisher.put(&bytes) {
                    failed = Some(error);
                }
                sent += 1;
            })?;
            if let Some(error) = failed {
                return Err(error.into());
            }
            *self.report.outbound.entry(t.cmd_vel.clone()).or_default() += sent;
        }
        let _ = &self.ipc.persons_in;
        Ok(())
    }

    /// The counts now, Zenoh's callback counts folded in.
    fn report(&mut self) -> BridgeReport {
        for (topic, counter) in &self.counts {
            let counts = self.report.inbound.entry(topic.name()).or_default();
            counts.received = counter.received.load(Ordering::Relaxed);
            counts.wrong_type = counter.wrong_type.load(Ordering::Relaxed);
            counts.backlog = counter.backlog.load(Ordering::Relaxed);
        }
        self.report.clone()
    }
}

/// A frame refused (counted), or iceoryx2 failing (the bridge stops).
enum Refused {
    Frame(Refusal),
    Ipc(IpcError),
}

impl From<Refusal> for Refused {
    fn from(refusal: Refusal) -> Self {
        Refused::Frame(refusal)
    }
}

impl From<IpcError> for Refused {
    fn from(error: IpcError) -> Self {
        Refused::Ipc(error)
    }
}

fn decode<M: RosMessage>(bytes: &[u8]) -> Result<M, Refusal> {
    M::from_cdr(bytes).map_err(|error| Refusal::Malformed(format!("{}: {error}", M::TYPE_NAME)))
}

fn rebase(stamp: &Time, now: Now) -> Result<u64, Refusal> {
    match clock::to_monotonic(stamp, now) {
        Rebased::Past(stamp) | Rebased::Unstamped(stamp) => Ok(stamp),
        Rebased::Future => Err(Refusal::Future),
    }
}

/// A task status as the JSON the ROS side gets (`std_msgs/String`).
pub fn task_status_json(status: &TaskStatus) -> String {
    serde_json::json!({
        "task_id": status.task_id,
        "kind": task_kind::name(status.kind),
        "state": perception_bridge::wire::task_state::name(status.state),
        "reason": status.reason.validated("reason").unwrap_or_default(),
        "step_index": status.step_index,
        "step": status.step_label.validated("step").unwrap_or_default(),
        "remaining_cost": status.remaining_cost,
        "strategy": status.strategy.validated("strategy").unwrap_or_default(),
        "line": crate::processes::task_client::describe(status),
    })
    .to_string()
}

/// A runtime status as the JSON the ROS side gets.
pub fn runtime_status_json(status: &RuntimeStatus) -> String {
    let summary = |s: &perception_bridge::wire::LatencySummary| serde_json::json!({"p50_us": s.p50_ns as f64 / 1e3, "p99_us": s.p99_ns as f64 / 1e3, "max_us": s.max_ns as f64 / 1e3});
    let people = (status.people as usize).min(status.reliabilities.len());
    serde_json::json!({
        "ticks": status.ticks,
        "overruns": status.overruns,
        "skipped_periods": status.skipped_periods,
        "execution": summary(&status.execution),
        "wake_latency": summary(&status.wake_latency),
        "frame_age": summary(&status.frame_age),
        "rejected": crate::onboard::inputs::InputTopic::NAMES.iter().zip(status.rejected).map(|(name, count)| (name.to_string(), count)).collect::<BTreeMap<_, _>>(),
        "executor_state": status.executor_state,
        "step_index": status.step_index,
        "step": status.step_label.validated("step").unwrap_or_default(),
        "destination": status.destination,
        "reliabilities": &status.reliabilities[..people],
        "silent": status.silent,
    })
    .to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compose_and_inverse_undo_each_other() {
        let a = [1.0, 2.0, 0.7];
        let b = [-0.3, 0.4, -2.0];
        let back = compose(inverse(a), compose(a, b));
        for (x, y) in back.iter().zip(b) {
            assert!((x - y).abs() < 1e-12, "{back:?} vs {b:?}");
        }
    }

    #[test]
    fn the_pose_follows_odometry_from_the_last_correction() {
        let mut fusion = PoseFusion::default();
        // The robot started at (2, 1) facing +y; odometry counts from there.
        assert_eq!(fusion.odometry(100, [0.0, 0.0, 0.0]), None);
        let start = [2.0, 1.0, std::f64::consts::FRAC_PI_2];
        fusion.localisation(100, start);
        // One metre forward in odometry is one metre along +y in the map.
        let pose = fusion.odometry(200, [1.0, 0.0, 0.0]).unwrap();
        assert!(
            (pose[0] - 2.0).abs() < 1e-12 && (pose[1] - 2.0).abs() < 1e-12,
            "{pose:?}"
        );
        // A late correction is matched with the odometry of its own instant, not the newest.
        fusion.odometry(300, [2.0, 0.0, 0.0]);
        fusion.localisation(200, [2.1, 2.0, std::f64::consts::FRAC_PI_2]);
        let pose = fusion.odometry(400, [3.0, 0.0, 0.0]).unwrap();
        assert!(
            (pose[0] - 2.1).abs() < 1e-9 && (pose[1] - 4.0).abs() < 1e-9,
            "{pose:?}"
        );
    }
}
