//! astron's topics as Foxglove's well-known messages.
//!
//! [`Converter`] takes the frames of a run in log-time order (from a recording, or live from
//! the topics) and gives the Foxglove messages they imply:
//!
//! | channel | schema | from |
//! |---|---|---|
//! | `/scan` | `foxglove.LaserScan` | `perception/scan`, in the laser frame |
//! | `/tf` | `foxglove.FrameTransforms` | `localization/pose` (map → base), the mountings (base → laser, camera), `camera/gaze` (the camera's pan) |
//! | `/pose` | `foxglove.PoseInFrame` | `localization/pose` |
//! | `/scene` | `foxglove.SceneUpdate` | the static outline (walls, the map's border, every strategy's path and the best one's action positions as planned from the scenario's start), `perception/objects` with each object's placement (removed, moved, held), the people, `runtime/plan`, the MPF destination and the points where steps ended |
//! | `/map` | `foxglove.Grid` | `map` (occupancy, one `int8` cell per field) |
//! | `/log` | `foxglove.Log` | the run's events: task states, HRI requests and results, executor steps; live, also the process's own log lines ([`log_line`]) |
//!
//! Timestamps are wall-clock time (what Foxglove's timeline shows): the frame's monotonic stamp
//! plus [`Converter::offset_ns`], the wall clock's lead over the monotonic clock when the run
//! was recorded. A frame that fails validation gives nothing and is counted in
//! [`Converter::refused`].

use std::collections::BTreeMap;

use foxglove::messages as fg;
use perception_bridge::recording::Payload;
use perception_bridge::wire::{
    self, executor_state, outcome, relation_kind, shape_kind, task_state, Header, ObjectWire,
};

use crate::config::FramesConfig;

/// A Foxglove channel this room writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum FoxChannel {
    /// `/scan`.
    Scan,
    /// `/tf`.
    Transforms,
    /// `/pose`.
    Pose,
    /// `/scene`.
    Scene,
    /// `/map`.
    Map,
    /// `/log`.
    Log,
    /// `/field`: the approach task's potential field (live only: recordings have no field).
    Field,
}

impl FoxChannel {
    /// Every channel.
    pub const ALL: [FoxChannel; 7] = [
        FoxChannel::Scan,
        FoxChannel::Transforms,
        FoxChannel::Pose,
        FoxChannel::Scene,
        FoxChannel::Map,
        FoxChannel::Log,
        FoxChannel::Field,
    ];

    /// Its topic.
    pub const fn topic(self) -> &'static str {
        match self {
            FoxChannel::Scan => "/scan",
            FoxChannel::Transforms => "/tf",
            FoxChannel::Pose => "/pose",
            FoxChannel::Scene => "/scene",
            FoxChannel::Map => "/map",
            FoxChannel::Log => "/log",
            FoxChannel::Field => "/field",
        }
    }

    /// Its position in [`FoxChannel::ALL`].
    pub const fn index(self) -> usize {
        self as usize
    }
}

/// One Foxglove message.
#[derive(Debug, Clone, PartialEq)]
pub enum FoxMessage {
    /// On `/scan`.
    Scan(fg::LaserScan),
    /// On `/tf`.
    Transforms(fg::FrameTransforms),
    /// On `/pose`.
    Pose(fg::PoseInFrame),
    /// On `/scene`.
    Scene(fg::SceneUpdate),
    /// On `/map`.
    Map(fg::Grid),
    /// On `/log`.
    Log(fg::Log),
    /// On `/field`.
    Field(fg::Grid),
}

impl FoxMessage {
    /// Its channel.
    pub fn channel(&self) -> FoxChannel {
        match self {
            FoxMessage::Scan(_) => FoxChannel::Scan,
            FoxMessage::Transforms(_) => FoxChannel::Transforms,
            FoxMessage::Pose(_) => FoxChannel::Pose,
            FoxMessage::Scene(_) => FoxChannel::Scene,
            FoxMessage::Map(_) => FoxChannel::Map,
            FoxMessage::Log(_) => FoxChannel::Log,
            FoxMessage::Field(_) => FoxChannel::Field,
        }
    }

    /// Appends its protobuf encoding to `buf`.
    pub fn encode(&self, buf: &mut Vec<u8>) {
        use foxglove::Encode as _;
        // Encoding into a Vec cannot run out of space, the only encode error.
        let _ = match self {
            FoxMessage::Scan(m) => m.encode(buf),
            FoxMessage::Transforms(m) => m.encode(buf),
            FoxMessage::Pose(m) => m.encode(buf),
            FoxMessage::Scene(m) => m.encode(buf),
            FoxMessage::Map(m) => m.encode(buf),
            FoxMessage::Log(m) => m.encode(buf),
            FoxMessage::Field(m) => m.encode(buf),
        };
    }
}

/// A channel's schema: `foxglove.<Type>`, protobuf, the SDK's file descriptor set.
pub fn schema(channel: FoxChannel) -> foxglove::Schema {
    use foxglove::Encode;
    let schema = match channel {
        FoxChannel::Scan => fg::LaserScan::get_schema(),
        FoxChannel::Transforms => fg::FrameTransforms::get_schema(),
        FoxChannel::Pose => fg::PoseInFrame::get_schema(),
        FoxChannel::Scene => fg::SceneUpdate::get_schema(),
        FoxChannel::Map | FoxChannel::Field => fg::Grid::get_schema(),
        FoxChannel::Log => fg::Log::get_schema(),
    };
    // Every well-known message of the SDK has its schema.
    schema.expect("foxglove well-known messages carry their schema")
}

/// A line of the process's own log ([`crate::platform::logging::tap_log_lines`]) as a
/// `foxglove.Log` on `/log`.
pub fn log_line(line: &crate::platform::logging::LogLine) -> FoxMessage {
    let level = match line.level {
        tracing::Level::ERROR => fg::log::Level::Error,
        tracing::Level::WARN => fg::log::Level::Warning,
        tracing::Level::INFO => fg::log::Level::Info,
        _ => fg::log::Level::Debug,
    };
    FoxMessage::Log(fg::Log {
        timestamp: Some(timestamp(line.wall_ns)),
        level: level as i32,
        message: line.message.clone(),
        name: line.name.clone(),
        file: line.file.to_string(),
        line: line.line,
    })
}

/// Wall-clock nanoseconds as a Foxglove timestamp.
pub fn timestamp(wall_ns: u64) -> fg::Timestamp {
    fg::Timestamp::new(
        (wall_ns / 1_000_000_000).min(u64::from(u32::MAX)) as u32,
        (wall_ns % 1_000_000_000) as u32,
    )
}

/// The static part of the scene: what does not come over the topics.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Outline {
    /// The map rectangle `[min_x, min_y, max_x, max_y]`, drawn as its border.
    pub map: Option<[f64; 4]>,
    /// Walls: centre `[x, y, yaw]` and `[length, thickness]`.
    pub walls: Vec<([f64; 3], [f64; 2])>,
    /// Every reachable strategy of the action graph planned from the scenario's start: its
    /// name (the changes it makes), whether it is the best, and the path it drives.
    pub strategies: Vec<(String, bool, Vec<[f64; 2]>)>,
    /// The best strategy's actions: label and target (`speech2 person2`), and where the robot
    /// stands for it.
    pub actions: Vec<(String, [f64; 2])>,
}

impl Outline {
    /// The scenario's map border and walls, and its action graph's strategies as planned from
    /// its start (as `astron plan` prints them). A scenario whose knowledge does not load or
    /// whose graph cannot be built shows its walls only: the picture is not worth failing
    /// for, and the runtime reports such errors itself.
    pub fn of_world(world: &planner::world::World) -> Self {
        let mut outline = Self::walls_of(world);
        let Ok(knowledge) = crate::onboard::knowledge_of(world) else {
            return outline;
        };
        let params = planner::action_graph::ActionGraphParams::default();
        let Ok(graph) =
            planner::methods::build(world, &knowledge, planner::methods::Method::ActionGraph, &params)
        else {
            return outline;
        };
        let result = graph.plan(&knowledge);
        for (index, strategy) in result.strategies.iter().enumerate() {
            let Some(plan) = &strategy.plan else { continue };
            let name = if strategy.changes.is_empty() {
                "movement only".to_string()
            } else {
                let changes: Vec<String> = strategy.changes.iter().map(|c| c.describe(world)).collect();
                changes.join(", ")
            };
            let best = result.best == Some(index);
            let mut path: Vec<[f64; 2]> = Vec::new();
            for step in &plan.steps {
                match step {
                    planner::plan::PlanStep::Movement { path: polyline, .. } => {
                        path.extend(polyline.iter().map(|p| [p.x, p.y]));
                    }
                    planner::plan::PlanStep::Action { instance, at, .. } if best => {
                        let label = &knowledge.actions[instance.action].label;
                        let target = &world.objects[instance.target].id;
                        outline.actions.push((format!("{label} {target}"), [at.x, at.y]));
                    }
                    planner::plan::PlanStep::Action { .. } => {}
                }
            }
            outline.strategies.push((name, best, path));
        }
        outline
    }

    /// The scenario's map border and walls only.
    pub fn walls_of(world: &planner::world::World) -> Self {
        let map = [world.map.min.x, world.map.min.y, world.map.max.x, world.map.max.y];
        let walls = world
            .walls
            .iter()
            .map(|wall| {
                let dx = wall.to.x - wall.from.x;
                let dy = wall.to.y - wall.from.y;
                let centre = [
                    (wall.from.x + wall.to.x) / 2.0,
                    (wall.from.y + wall.to.y) / 2.0,
                    dy.atan2(dx),
                ];
                (centre, [dx.hypot(dy), wall.thickness])
            })
            .collect();
        Self {
            map: Some(map),
            walls,
            ..Self::default()
        }
    }
}

/// An object as the scene shows it, and where it was first seen.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Seen {
    first: ObjectWire,
    last: ObjectWire,
}

/// The gap between scene updates that change nothing but the destination (10 Hz at most).
const SCENE_PERIOD_NS: u64 = 100_000_000;

/// The longest gap between scene updates, changed or not: a viewer that connects late sees
/// the walls, strategies and objects within a second even when nothing moves.
const SCENE_KEEPALIVE_NS: u64 = 1_000_000_000;

/// The most step points, HRI requests and task states the converter keeps (a runtime in
/// service for days runs thousands of tasks; the oldest are forgotten first).
const MAX_KEPT: usize = 64;

/// Turns astron frames into Foxglove messages; see the module documentation.
#[derive(Debug)]
pub struct Converter {
    frames: FramesConfig,
    /// Wall clock minus monotonic clock, ns.
    offset_ns: i128,
    outline: Outline,
    objects: BTreeMap<String, Seen>,
    /// Object ids in the order first seen (for stable entity order).
    people: Vec<[f64; 3]>,
    plan: Vec<[f64; 2]>,
    destination: Option<[f64; 2]>,
    robot: Option<[f64; 3]>,
    camera_pan: f64,
    /// `(step index, label, where it ended)` for the steps the executor finished.
    steps: Vec<(u32, String, [f64; 2])>,
    current_step: Option<(u32, String)>,
    executor_state: Option<u8>,
    task_states: BTreeMap<u64, u8>,
    requests: BTreeMap<u64, String>,
    scene_dirty: bool,
    last_scene_ns: Option<u64>,
    refused: u64,
}

impl Converter {
    /// A converter for a robot with `frames`, whose monotonic stamps are `offset_ns` behind the
    /// wall clock, drawing `outline` under the objects.
    pub fn new(frames: FramesConfig, offset_ns: i128, outline: Outline) -> Self {
        Self {
            frames,
            offset_ns,
            outline,
            objects: BTreeMap::new(),
            people: Vec::new(),
            plan: Vec::new(),
            destination: None,
            robot: None,
            camera_pan: 0.0,
            steps: Vec::new(),
            current_step: None,
            executor_state: None,
            task_states: BTreeMap::new(),
            requests: BTreeMap::new(),
            scene_dirty: true,
            last_scene_ns: None,
            refused: 0,
        }
    }

    /// Wall clock minus monotonic clock, ns.
    pub fn offset_ns(&self) -> i128 {
        self.offset_ns
    }

    /// A new reading of the wall clock's lead (a live view follows an NTP step this way).
    pub fn set_offset_ns(&mut self, offset_ns: i128) {
        self.offset_ns = offset_ns;
    }

    /// Frames that failed validation and gave no message.
    pub fn refused(&self) -> u64 {
        self.refused
    }

    /// Monotonic ns as wall-clock ns.
    pub fn wall_ns(&self, monotonic_ns: u64) -> u64 {
        (i128::from(monotonic_ns) + self.offset_ns).clamp(0, i128::from(u64::MAX)) as u64
    }

    /// The Foxglove messages `payload` implies, received at `log_ns` (monotonic), appended to
    /// `out`.
    pub fn convert(&mut self, payload: &Payload, log_ns: u64, out: &mut Vec<FoxMessage>) {
        let ok = match payload {
            Payload::Scan(frame) => self.scan(frame, out),
            Payload::Pose(frame) => self.pose(frame, out),
            Payload::Objects(frame) => self.objects(frame),
            Payload::Persons(frame) => self.persons(frame),
            Payload::Plan(frame) => self.plan(frame),
            Payload::Status(frame) => self.status(frame, out),
            Payload::Gaze(frame) => self.gaze(frame),
            Payload::Map(frame) => self.map(frame, out),
            Payload::TaskStatus(frame) => self.task_status(frame, out),
            Payload::HriRequest(frame) => self.hri_request(frame, out),
            Payload::HriResult(frame) => self.hri_result(frame, out),
            Payload::CmdVel(_) | Payload::Odometry(_) | Payload::TaskRequest(_) => true,
        };
        if !ok {
            self.refused += 1;
        }
        let since = self.last_scene_ns.map(|last| log_ns.saturating_sub(last));
        let due = since.is_none_or(|gap| gap >= SCENE_PERIOD_NS);
        let keepalive = since.is_some_and(|gap| gap >= SCENE_KEEPALIVE_NS);
        if (self.scene_dirty && due) || keepalive {
            out.push(FoxMessage::Scene(self.scene(log_ns)));
            self.scene_dirty = false;
            self.last_scene_ns = Some(log_ns);
        }
    }

    /// The scene, if something changed since the last one went out (throttled updates wait
    /// for the next frame; at the end of a run there is none): at `log_ns` (monotonic).
    pub fn flush(&mut self, log_ns: u64) -> Option<FoxMessage> {
        if !self.scene_dirty {
            return None;
        }
        self.scene_dirty = false;
        self.last_scene_ns = Some(log_ns);
        Some(FoxMessage::Scene(self.scene(log_ns)))
    }

    fn stamp(&self, header: &Header) -> Option<fg::Timestamp> {
        Some(timestamp(self.wall_ns(header.stamp_ns)))
    }

    fn scan(&mut self, frame: &wire::ScanFrame, out: &mut Vec<FoxMessage>) -> bool {
        let Ok(ranges) = frame.validated() else {
            return false;
        };
        let last = ranges.len().saturating_sub(1) as f64;
        out.push(FoxMessage::Scan(fg::LaserScan {
            timestamp: self.stamp(&frame.header),
            frame_id: self.frames.laser.clone(),
            pose: Some(pose([0.0; 3])),
            start_angle: f64::from(frame.angle_min),
            end_angle: f64::from(frame.angle_min) + last * f64::from(frame.angle_increment),
            // A beam with no return reads `range_max` or more (or +inf) on the wire; Foxglove's
            // LaserScan has no range limits and would draw it as a point at that range, so it
            // goes out as NaN, which Foxglove does not draw. So does one below `range_min`.
            ranges: ranges
                .iter()
                .map(|&r| {
                    if r.is_finite() && r >= frame.range_min && r < frame.range_max {
                        f64::from(r)
                    } else {
                        f64::NAN
                    }
                })
                .collect(),
            intensities: Vec::new(),
        }));
        true
    }

    fn pose(&mut self, frame: &wire::PoseFrame, out: &mut Vec<FoxMessage>) -> bool {
        let Ok((x, y, yaw)) = frame.validated() else {
            return false;
        };
        self.robot = Some([x, y, yaw]);
        let stamp = self.stamp(&frame.header);
        let transform = |parent: &str, child: &str, at: [f64; 3]| fg::FrameTransform {
            timestamp: stamp,
            parent_frame_id: parent.to_string(),
            child_frame_id: child.to_string(),
            translation: Some(fg::Vector3 {
                x: at[0],
                y: at[1],
                z: 0.0,
            }),
            rotation: Some(yaw_quaternion(at[2])),
        };
        let camera = self.frames.camera_mount;
        let frames = &self.frames;
        out.push(FoxMessage::Transforms(fg::FrameTransforms {
            transforms: vec![
                transform(&frames.map, &frames.base, [x, y, yaw]),
                transform(&frames.base, &frames.laser, frames.laser_mount),
                transform(
                    &frames.base,
                    &frames.camera,
                    [camera[0], camera[1], camera[2] + self.camera_pan],
                ),
            ],
        }));
        out.push(FoxMessage::Pose(fg::PoseInFrame {
            timestamp: stamp,
            frame_id: self.frames.map.clone(),
            pose: Some(pose([x, y, yaw])),
        }));
        true
    }

    fn gaze(&mut self, frame: &wire::Gaze) -> bool {
        if !frame.pan.is_finite() {
            return false;
        }
        self.camera_pan = frame.pan;
        true
    }

    fn objects(&mut self, frame: &wire::ObjectsFrame) -> bool {
        let Ok(objects) = frame.validated() else {
            return false;
        };
        let mut present = BTreeMap::new();
        for object in objects {
            let Ok(id) = object.id.validated("objects.id") else {
                return false;
            };
            present.insert(id.to_string(), *object);
        }
        for (id, object) in &present {
            self.objects
                .entry(id.clone())
                .and_modify(|seen| seen.last = *object)
                .or_insert(Seen {
                    first: *object,
                    last: *object,
                });
        }
        // An object the semantic map no longer lists is gone from the world as perceived.
        for (id, seen) in self.objects.iter_mut() {
            if !present.contains_key(id) {
                seen.last.relation = relation_kind::REMOVED;
            }
        }
        self.scene_dirty = true;
        true
    }

    fn persons(&mut self, frame: &wire::PersonsFrame) -> bool {
        let Ok(persons) = frame.validated() else {
            return false;
        };
        self.people = persons
            .iter()
            .filter_map(|person| {
                let seen: Vec<_> = person.joints.iter().filter(|j| j.confidence > 0.0).collect();
                if seen.is_empty() {
                    return None;
                }
                let n = seen.len() as f64;
                let sum = seen.iter().fold([0.0; 3], |acc, j| {
                    [
                        acc[0] + f64::from(j.position_map[0]),
                        acc[1] + f64::from(j.position_map[1]),
                        acc[2] + f64::from(j.position_map[2]),
                    ]
                });
                Some([sum[0] / n, sum[1] / n, sum[2] / n])
            })
            .collect();
        self.scene_dirty = true;
        true
    }

    fn plan(&mut self, frame: &wire::PlanPath) -> bool {
        let Ok(points) = frame.validated() else {
            return false;
        };
        if self.plan != points {
            self.plan = points.to_vec();
            self.scene_dirty = true;
        }
        true
    }

    fn status(&mut self, frame: &wire::RuntimeStatus, out: &mut Vec<FoxMessage>) -> bool {
        let [dx, dy] = frame.destination;
        let destination =
            (dx.is_finite() && dy.is_finite() && frame.executor_state == executor_state::EXECUTING)
                .then_some([dx, dy]);
        if destination != self.destination {
            self.destination = destination;
            self.scene_dirty = true;
        }
        let label = frame
            .step_label
            .validated("status.step_label")
            .unwrap_or("")
            .to_string();
        let step = (frame.step_index, label);
        if self.current_step.as_ref() != Some(&step) {
            // A step with no label is the executor between plans: no step ended there.
            if let (Some((index, label)), Some([x, y, _])) = (self.current_step.take(), self.robot) {
                if !label.is_empty() {
                    if self.steps.len() == MAX_KEPT {
                        self.steps.remove(0);
                    }
                    self.steps.push((index, label, [x, y]));
                    self.scene_dirty = true;
                }
            }
            if !step.1.is_empty() {
                out.push(self.log(
                    &frame.header,
                    fg::log::Level::Info,
                    format!("step {}: {}", step.0, step.1),
                ));
            }
            self.current_step = Some(step);
        }
        if self.executor_state != Some(frame.executor_state) {
            self.executor_state = Some(frame.executor_state);
            let level = match frame.executor_state {
                executor_state::FAILED | executor_state::UNREACHABLE => fg::log::Level::Warning,
                _ => fg::log::Level::Info,
            };
            out.push(self.log(
                &frame.header,
                level,
                format!("executor {}", executor_state_name(frame.executor_state)),
            ));
        }
        true
    }

    fn map(&mut self, frame: &wire::MapFrame, out: &mut Vec<FoxMessage>) -> bool {
        let Ok(cells) = frame.validated() else {
            return false;
        };
        let [x, y, yaw] = [frame.origin_x, frame.origin_y, frame.origin_yaw];
        out.push(FoxMessage::Map(fg::Grid {
            timestamp: self.stamp(&frame.header),
            frame_id: self.frames.map.clone(),
            pose: Some(pose([x, y, yaw])),
            column_count: frame.width,
            cell_size: Some(fg::Vector2 {
                x: frame.resolution,
                y: frame.resolution,
            }),
            row_stride: frame.width,
            cell_stride: 1,
            fields: vec![fg::PackedElementField {
                name: "occupancy".to_string(),
                offset: 0,
                r#type: fg::packed_element_field::NumericType::Int8 as i32,
            }],
            data: cells.iter().map(|&c| c as u8).collect::<Vec<u8>>().into(),
        }));
        true
    }

    fn task_status(&mut self, frame: &wire::TaskStatus, out: &mut Vec<FoxMessage>) -> bool {
        let known = self.task_states.contains_key(&frame.task_id);
        if self.task_states.insert(frame.task_id, frame.state) == Some(frame.state) {
            return true;
        }
        if !known && frame.state != task_state::IDLE {
            // A new task: the points where the last one's steps ended are history.
            self.steps.clear();
            self.scene_dirty = true;
        }
        while self.task_states.len() > MAX_KEPT {
            self.task_states.pop_first();
        }
        let reason = frame.reason.validated("task_status.reason").unwrap_or("");
        let level = match frame.state {
            task_state::FAILED | task_state::REJECTED => fg::log::Level::Warning,
            _ => fg::log::Level::Info,
        };
        let mut text = format!("task {} {}", frame.task_id, task_state::name(frame.state));
        if !reason.is_empty() {
            text.push_str(": ");
            text.push_str(reason);
        }
        out.push(self.log(&frame.header, level, text));
        true
    }

    fn hri_request(&mut self, frame: &wire::HriRequest, out: &mut Vec<FoxMessage>) -> bool {
        let (Ok(action), Ok(target)) = (
            frame.action.validated("hri_request.action"),
            frame.target.validated("hri_request.target"),
        ) else {
            return false;
        };
        let text = format!("hri request {}: {action} {target}", frame.request_id);
        self.requests
            .insert(frame.request_id, format!("{action} {target}"));
        while self.requests.len() > MAX_KEPT {
            self.requests.pop_first();
        }
        out.push(self.log(&frame.header, fg::log::Level::Info, text));
        true
    }

    fn hri_result(&mut self, frame: &wire::HriResult, out: &mut Vec<FoxMessage>) -> bool {
        let what = self.requests.remove(&frame.request_id).unwrap_or_default();
        let (level, name) = match frame.outcome {
            outcome::SUCCEEDED => (fg::log::Level::Info, "succeeded"),
            outcome::FAILED => (fg::log::Level::Warning, "failed"),
            outcome::REJECTED => (fg::log::Level::Warning, "rejected"),
            outcome::CANCELLED => (fg::log::Level::Info, "cancelled"),
            _ => return false,
        };
        let text = format!("hri result {}: {what} {name}", frame.request_id);
        out.push(self.log(&frame.header, level, text));
        true
    }

    fn log(&self, header: &Header, level: fg::log::Level, message: String) -> FoxMessage {
        FoxMessage::Log(fg::Log {
            timestamp: self.stamp(header),
            level: level as i32,
            message,
            name: "astron".to_string(),
            file: String::new(),
            line: 0,
        })
    }

    /// A copy of the approach field as a `foxglove.Grid` on `/field`: one `float32` field
    /// `potential` per cell (`NaN` where blocked), in the map frame.
    pub fn field(&self, snapshot: &crate::onboard::field_tap::FieldSnapshot) -> FoxMessage {
        let mut data = Vec::with_capacity(4 * snapshot.potential.len());
        for value in &snapshot.potential {
            data.extend_from_slice(&value.to_le_bytes());
        }
        FoxMessage::Field(fg::Grid {
            timestamp: Some(timestamp(self.wall_ns(snapshot.stamp_ns))),
            frame_id: self.frames.map.clone(),
            pose: Some(pose([snapshot.origin[0], snapshot.origin[1], 0.0])),
            column_count: snapshot.columns as u32,
            cell_size: Some(fg::Vector2 {
                x: snapshot.resolution,
                y: snapshot.resolution,
            }),
            row_stride: 4 * snapshot.columns as u32,
            cell_stride: 4,
            fields: vec![fg::PackedElementField {
                name: "potential".to_string(),
                offset: 0,
                r#type: fg::packed_element_field::NumericType::Float32 as i32,
            }],
            data: data.into(),
        })
    }

    /// The whole scene now: every entity, after deleting the previous ones.
    pub fn scene(&self, log_ns: u64) -> fg::SceneUpdate {
        let stamp = Some(timestamp(self.wall_ns(log_ns)));
        let map = self.frames.map.clone();
        let entity = |id: String| fg::SceneEntity {
            timestamp: stamp,
            frame_id: map.clone(),
            id,
            ..Default::default()
        };
        let mut entities = Vec::new();
        if self.outline.map.is_some() || !self.outline.walls.is_empty() {
            let mut outline = entity("outline".to_string());
            if let Some([x0, y0, x1, y1]) = self.outline.map {
                outline.lines.push(line(
                    fg::line_primitive::Type::LineLoop,
                    &[[x0, y0], [x1, y0], [x1, y1], [x0, y1]],
                    0.05,
                    GREY,
                ));
            }
            for &(centre, [length, thickness]) in &self.outline.walls {
                outline.cubes.push(fg::CubePrimitive {
                    // Standing on the floor: the cube's pose is its centre.
                    pose: Some(pose(centre).with_z(0.5)),
                    size: Some(fg::Vector3 {
                        x: length,
                        y: thickness,
                        z: 1.0,
                    }),
                    color: Some(GREY),
                });
            }
            entities.push(outline);
        }
        if !self.outline.strategies.is_empty() {
            let mut strategies = entity("strategies".to_string());
            for (index, (name, best, path)) in self.outline.strategies.iter().enumerate() {
                if path.len() < 2 {
                    continue;
                }
                let (thickness, colour) = if *best {
                    (0.05, STRATEGY_BEST)
                } else {
                    (0.02, STRATEGY_COLOURS[index % STRATEGY_COLOURS.len()])
                };
                strategies
                    .lines
                    .push(line(fg::line_primitive::Type::LineStrip, path, thickness, colour));
                let [x, y] = path[path.len() / 2];
                let caption = if *best {
                    format!("{name} (best)")
                } else {
                    name.clone()
                };
                strategies.texts.push(text([x, y, 0.1], &caption));
            }
            entities.push(strategies);
        }
        if !self.outline.actions.is_empty() {
            let mut actions = entity("actions".to_string());
            for (label, [x, y]) in &self.outline.actions {
                actions.spheres.push(fg::SpherePrimitive {
                    pose: Some(pose([*x, *y, 0.0]).with_z(0.05)),
                    size: Some(fg::Vector3 {
                        x: 0.12,
                        y: 0.12,
                        z: 0.12,
                    }),
                    color: Some(STEP),
                });
                actions.texts.push(text([*x, *y, 0.35], label));
            }
            entities.push(actions);
        }
        for (id, seen) in &self.objects {
            let object = seen.last;
            let label = object.label.validated("objects.label").unwrap_or("");
            let target = object
                .relation_target
                .validated("objects.relation_target")
                .unwrap_or("");
            let mut object_entity = entity(format!("object/{id}"));
            let mut caption = id.clone();
            let solid = match object.relation {
                relation_kind::REMOVED => {
                    caption.push_str(" (removed)");
                    false
                }
                relation_kind::HELD_BY => {
                    caption.push_str(&format!(" (held by {target})"));
                    true
                }
                relation_kind::HELD_BY_ROBOT => {
                    caption.push_str(" (held by the robot)");
                    true
                }
                _ => true,
            };
            let moved =
                ((object.pose[0] - seen.first.pose[0]).hypot(object.pose[1] - seen.first.pose[1])) > 0.02;
            if moved && object.relation != relation_kind::REMOVED {
                caption.push_str(" (moved)");
                let mut ghost = entity(format!("ghost/{id}"));
                shape_into(&mut ghost, &seen.first, label, ghost_colour(label));
                entities.push(ghost);
            }
            let colour = if solid { colour(label) } else { ghost_colour(label) };
            shape_into(&mut object_entity, &object, label, colour);
            object_entity.texts.push(text(
                [object.pose[0], object.pose[1], height(label) + 0.2],
                &caption,
            ));
            object_entity.metadata.push(fg::KeyValuePair {
                key: "label".to_string(),
                value: label.to_string(),
            });
            entities.push(object_entity);
        }
        if !self.people.is_empty() {
            let mut people = entity("people".to_string());
            for &[x, y, _] in &self.people {
                people.cylinders.push(fg::CylinderPrimitive {
                    pose: Some(pose([x, y, 0.0]).with_z(0.85)),
                    size: Some(fg::Vector3 {
                        x: 0.4,
                        y: 0.4,
                        z: 1.7,
                    }),
                    bottom_scale: 1.0,
                    top_scale: 1.0,
                    color: Some(PERSON),
                });
            }
            entities.push(people);
        }
        if self.plan.len() >= 2 {
            let mut plan = entity("plan".to_string());
            plan.lines
                .push(line(fg::line_primitive::Type::LineStrip, &self.plan, 0.04, PLAN));
            entities.push(plan);
        }
        if let Some([x, y]) = self.destination {
            let mut destination = entity("destination".to_string());
            destination.spheres.push(fg::SpherePrimitive {
                pose: Some(pose([x, y, 0.0]).with_z(0.05)),
                size: Some(fg::Vector3 {
                    x: 0.15,
                    y: 0.15,
                    z: 0.15,
                }),
                color: Some(DESTINATION),
            });
            destination.texts.push(text([x, y, 0.3], "destination"));
            entities.push(destination);
        }
        if !self.steps.is_empty() {
            let mut steps = entity("steps".to_string());
            for (index, label, [x, y]) in &self.steps {
                steps.spheres.push(fg::SpherePrimitive {
                    pose: Some(pose([*x, *y, 0.0]).with_z(0.05)),
                    size: Some(fg::Vector3 {
                        x: 0.1,
                        y: 0.1,
                        z: 0.1,
                    }),
                    color: Some(STEP),
                });
                steps
                    .texts
                    .push(text([*x, *y, 0.25], &format!("{index}: {label}")));
            }
            entities.push(steps);
        }
        fg::SceneUpdate {
            deletions: vec![fg::SceneEntityDeletion {
                timestamp: stamp,
                r#type: fg::scene_entity_deletion::Type::All as i32,
                id: String::new(),
            }],
            entities,
        }
    }
}

fn executor_state_name(state: u8) -> &'static str {
    match state {
        executor_state::WAITING_FOR_PLAN => "waiting for a plan",
        executor_state::EXECUTING => "executing",
        executor_state::DONE => "done",
        executor_state::STOPPED => "stopped",
        executor_state::UNREACHABLE => "unreachable",
        executor_state::FAILED => "failed",
        executor_state::IDLE => "idle",
        _ => "unknown",
    }
}

const GREY: fg::Color = rgba(0.45, 0.45, 0.45, 1.0);
const PLAN: fg::Color = rgba(0.1, 0.45, 0.95, 1.0);
const DESTINATION: fg::Color = rgba(0.95, 0.2, 0.2, 1.0);
const STEP: fg::Color = rgba(0.95, 0.6, 0.1, 1.0);
const PERSON: fg::Color = rgba(0.85, 0.55, 0.4, 0.8);
const STRATEGY_BEST: fg::Color = rgba(0.1, 0.8, 0.3, 0.9);
/// The other strategies' colours, faint beside the best.
const STRATEGY_COLOURS: [fg::Color; 4] = [
    rgba(0.6, 0.4, 0.9, 0.5),
    rgba(0.9, 0.7, 0.2, 0.5),
    rgba(0.3, 0.7, 0.9, 0.5),
    rgba(0.9, 0.4, 0.6, 0.5),
];

const fn rgba(r: f64, g: f64, b: f64, a: f64) -> fg::Color {
    fg::Color { r, g, b, a }
}

/// How tall an object is drawn, by its label (the scene format has no heights).
fn height(label: &str) -> f64 {
    match label {
        "table" => 0.75,
        "chair" => 0.9,
        "person" => 1.7,
        "shelf" | "rack" => 1.8,
        _ => 0.3,
    }
}

fn colour(label: &str) -> fg::Color {
    match label {
        "table" => rgba(0.55, 0.4, 0.25, 1.0),
        "chair" => rgba(0.3, 0.6, 0.3, 1.0),
        "person" => PERSON,
        _ => rgba(0.6, 0.6, 0.75, 1.0),
    }
}

/// The faint version of an object's colour: where it stood before it was removed or moved.
fn ghost_colour(label: &str) -> fg::Color {
    fg::Color {
        a: 0.15,
        ..colour(label)
    }
}

fn shape_into(entity: &mut fg::SceneEntity, object: &ObjectWire, label: &str, colour: fg::Color) {
    let h = height(label);
    let [x, y, yaw] = object.pose;
    let at = Some(pose([x, y, yaw]).with_z(h / 2.0));
    match object.shape_kind {
        shape_kind::CIRCLE => entity.cylinders.push(fg::CylinderPrimitive {
            pose: at,
            size: Some(fg::Vector3 {
                x: 2.0 * object.dimensions[0],
                y: 2.0 * object.dimensions[0],
                z: h,
            }),
            bottom_scale: 1.0,
            top_scale: 1.0,
            color: Some(colour),
        }),
        shape_kind::RECT => entity.cubes.push(fg::CubePrimitive {
            pose: at,
            size: Some(fg::Vector3 {
                x: object.dimensions[0],
                y: object.dimensions[1],
                z: h,
            }),
            color: Some(colour),
        }),
        _ => entity.spheres.push(fg::SpherePrimitive {
            pose: at,
            size: Some(fg::Vector3 {
                x: 0.1,
                y: 0.1,
                z: 0.1,
            }),
            color: Some(colour),
        }),
    }
}

fn text(at: [f64; 3], caption: &str) -> fg::TextPrimitive {
    fg::TextPrimitive {
        pose: Some(pose([at[0], at[1], 0.0]).with_z(at[2])),
        billboard: true,
        font_size: 14.0,
        scale_invariant: true,
        color: Some(rgba(1.0, 1.0, 1.0, 1.0)),
        text: caption.to_string(),
    }
}

fn line(
    kind: fg::line_primitive::Type,
    points: &[[f64; 2]],
    thickness: f64,
    colour: fg::Color,
) -> fg::LinePrimitive {
    fg::LinePrimitive {
        r#type: kind as i32,
        pose: Some(pose([0.0; 3])),
        thickness,
        scale_invariant: false,
        points: points
            .iter()
            .map(|&[x, y]| fg::Point3 { x, y, z: 0.02 })
            .collect(),
        color: Some(colour),
        colors: Vec::new(),
        indices: Vec::new(),
    }
}

/// A rotation by `yaw` about z.
fn yaw_quaternion(yaw: f64) -> fg::Quaternion {
    let half = yaw / 2.0;
    fg::Quaternion {
        x: 0.0,
        y: 0.0,
        z: half.sin(),
        w: half.cos(),
    }
}

/// A planar pose `[x, y, yaw]` at height 0.
fn pose([x, y, yaw]: [f64; 3]) -> fg::Pose {
    fg::Pose {
        position: Some(fg::Vector3 { x, y, z: 0.0 }),
        orientation: Some(yaw_quaternion(yaw)),
    }
}

/// Raising a pose.
trait WithZ {
    fn with_z(self, z: f64) -> Self;
}

impl WithZ for fg::Pose {
    fn with_z(mut self, z: f64) -> Self {
        if let Some(position) = self.position.as_mut() {
            position.z = z;
        }
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use perception_bridge::wire::WireName;

    fn object(id: &str, label: &str, x: f64, relation: u8) -> ObjectWire {
        ObjectWire {
            id: WireName::new(id).unwrap(),
            label: WireName::new(label).unwrap(),
            pose: [x, 1.0, 0.0],
            shape_kind: shape_kind::CIRCLE,
            relation,
            dimensions: [0.25, 0.0],
            ..ObjectWire::default()
        }
    }

    fn objects_frame(objects: &[ObjectWire]) -> Payload {
        let mut frame = Box::<wire::ObjectsFrame>::default();
        frame.count = objects.len() as u32;
        frame.objects[..objects.len()].copy_from_slice(objects);
        Payload::Objects(frame)
    }

    fn converter() -> Converter {
        Converter::new(
            FramesConfig::default(),
            1_700_000_000_000_000_000,
            Outline::default(),
        )
    }

    fn last_scene(out: &[FoxMessage]) -> &fg::SceneUpdate {
        out.iter()
            .rev()
            .find_map(|m| match m {
                FoxMessage::Scene(scene) => Some(scene),
                _ => None,
            })
            .expect("a scene update")
    }

    fn entity<'a>(scene: &'a fg::SceneUpdate, id: &str) -> Option<&'a fg::SceneEntity> {
        scene.entities.iter().find(|e| e.id == id)
    }

    #[test]
    fn a_removed_object_stays_only_as_a_faint_ghost_and_a_moved_one_at_its_new_place() {
        let mut converter = converter();
        let mut out = Vec::new();
        let chair = object("chair2", "chair", 2.0, relation_kind::NONE);
        let person = object("person1", "person", 4.0, relation_kind::NONE);
        converter.convert(&objects_frame(&[chair, person]), 0, &mut out);
        let scene = last_scene(&out);
        let drawn = entity(scene, "object/chair2").unwrap();
        assert_eq!(drawn.cylinders[0].color.unwrap().a, 1.0);

        // chair2 is taken away (relation REMOVED); person1 steps 1 m aside.
        let chair_removed = ObjectWire {
            relation: relation_kind::REMOVED,
            ..chair
        };
        let person_moved = object("person1", "person", 5.0, relation_kind::NONE);
        out.clear();
        converter.convert(
            &objects_frame(&[chair_removed, person_moved]),
            200_000_000,
            &mut out,
        );
        let scene = last_scene(&out);
        let removed = entity(scene, "object/chair2").unwrap();
        assert!(
            removed.cylinders[0].color.unwrap().a < 0.5,
            "a removed chair is drawn solid"
        );
        assert!(removed.texts[0].text.ends_with("(removed)"));
        let moved = entity(scene, "object/person1").unwrap();
        assert_eq!(moved.cylinders[0].pose.unwrap().position.unwrap().x, 5.0);
        let ghost = entity(scene, "ghost/person1").expect("a ghost where it stood");
        assert_eq!(ghost.cylinders[0].pose.unwrap().position.unwrap().x, 4.0);
        assert!(ghost.cylinders[0].color.unwrap().a < 0.5);
        // Each update replaces the whole scene.
        assert_eq!(scene.deletions.len(), 1);

        // An object the map stops listing is removed, too.
        out.clear();
        converter.convert(&objects_frame(&[person_moved]), 400_000_000, &mut out);
        let gone = entity(last_scene(&out), "object/chair2").unwrap();
        assert!(gone.cylinders[0].color.unwrap().a < 0.5);
    }

    #[test]
    fn stamps_are_wall_clock_and_a_bad_scan_is_refused() {
        let mut converter = converter();
        let mut out = Vec::new();
        let mut scan = Box::<wire::ScanFrame>::default();
        scan.header.stamp_ns = 5_000_000_000;
        scan.angle_min = -1.0;
        scan.angle_increment = 0.5;
        scan.range_min = 0.1;
        scan.range_max = 10.0;
        scan.count = 5;
        scan.ranges[..5].copy_from_slice(&[1.0, 2.0, 3.0, 4.0, 5.0]);
        converter.convert(&Payload::Scan(scan.clone()), 5_000_000_000, &mut out);
        let FoxMessage::Scan(laser) = &out[0] else {
            panic!("no scan: {out:?}");
        };
        let stamp = laser.timestamp.unwrap();
        assert_eq!(stamp.sec(), 1_700_000_005);
        assert_eq!(laser.frame_id, "laser");
        assert_eq!(laser.ranges, [1.0, 2.0, 3.0, 4.0, 5.0]);
        assert!((laser.end_angle - 1.0).abs() < 1e-9);

        // No return (at range_max, beyond it, +inf) and below range_min: not drawn (NaN).
        scan.ranges[..5].copy_from_slice(&[10.0, 12.0, f32::INFINITY, 0.05, 4.0]);
        out.clear();
        converter.convert(&Payload::Scan(scan.clone()), 5_050_000_000, &mut out);
        let FoxMessage::Scan(laser) = &out[0] else {
            panic!("no scan: {out:?}");
        };
        assert_eq!(laser.ranges.iter().filter(|r| r.is_nan()).count(), 4);
        assert_eq!(laser.ranges[4], 4.0);

        scan.ranges[2] = f32::NAN;
        out.clear();
        converter.convert(&Payload::Scan(scan), 5_100_000_000, &mut out);
        assert!(!out.iter().any(|m| matches!(m, FoxMessage::Scan(_))));
        assert_eq!(converter.refused(), 1);
    }

    #[test]
    fn a_pose_gives_the_transform_tree_and_the_scene_is_throttled() {
        let mut converter = converter();
        let mut out = Vec::new();
        let pose = wire::PoseFrame {
            x: 1.0,
            y: 2.0,
            yaw: std::f64::consts::FRAC_PI_2,
            ..Default::default()
        };
        converter.convert(&Payload::Pose(pose), 0, &mut out);
        let FoxMessage::Transforms(tf) = &out[0] else {
            panic!("no tf: {out:?}");
        };
        let names: Vec<_> = tf
            .transforms
            .iter()
            .map(|t| (t.parent_frame_id.as_str(), t.child_frame_id.as_str()))
            .collect();
        assert_eq!(
            names,
            [
                ("map", "base_link"),
                ("base_link", "laser"),
                ("base_link", "camera")
            ]
        );
        let rotation = tf.transforms[0].rotation.unwrap();
        assert!((rotation.z - std::f64::consts::FRAC_PI_4.sin()).abs() < 1e-12);
        // The first call drew the (empty) scene; objects 50 ms later wait for the 10 Hz slot.
        let chair = object("chair1", "chair", 2.0, relation_kind::NONE);
        out.clear();
        converter.convert(&objects_frame(&[chair]), 50_000_000, &mut out);
        assert!(!out.iter().any(|m| matches!(m, FoxMessage::Scene(_))));
        converter.convert(&Payload::Pose(pose), 100_000_000, &mut out);
        assert!(entity(last_scene(&out), "object/chair1").is_some());
        // Nothing changes for a second: the scene goes out again anyway (a late viewer).
        out.clear();
        for k in 1..=10 {
            converter.convert(&Payload::Pose(pose), 100_000_000 + k * 100_000_000, &mut out);
        }
        assert_eq!(
            out.iter().filter(|m| matches!(m, FoxMessage::Scene(_))).count(),
            1
        );
    }
}
