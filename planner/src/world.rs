//! The world model: map, walls, scene objects, the robot and its task, as validated from a
//! scenario file, plus the world state that actions change.

use std::collections::BTreeSet;

use crate::geometry::{Aabb, CollisionWorld, Obstacle, ObstacleKey, Point, Pose, Shape};

/// Default wall thickness when a scenario wall does not give one, metres.
pub const DEFAULT_WALL_THICKNESS: f64 = 0.1;

/// A robot subsystem (DESIGN.md §4; Table 2.1 ties actions to them).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Subsystem {
    /// Differential-drive base.
    MobileBase,
    /// Loudspeaker for speech.
    Speaker,
    /// Arm with gripper.
    Manipulator,
    /// RGB-D camera.
    Camera,
    /// Microphone.
    Microphone,
}

impl Subsystem {
    /// Every subsystem, in declaration order.
    pub const ALL: [Subsystem; 5] = [
        Subsystem::MobileBase,
        Subsystem::Speaker,
        Subsystem::Manipulator,
        Subsystem::Camera,
        Subsystem::Microphone,
    ];

    /// The name used in scenario and knowledge files.
    pub fn name(self) -> &'static str {
        match self {
            Subsystem::MobileBase => "mobile_base",
            Subsystem::Speaker => "speaker",
            Subsystem::Manipulator => "manipulator",
            Subsystem::Camera => "camera",
            Subsystem::Microphone => "microphone",
        }
    }

    /// The subsystem with this file name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|s| s.name() == name)
    }
}

/// A wall segment with thickness.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wall {
    /// One end of the wall's centre line.
    pub from: Point,
    /// The other end.
    pub to: Point,
    /// Thickness, metres.
    pub thickness: f64,
}

impl Wall {
    /// The wall as a rectangle: centre pose and shape. The rectangle extends half the thickness
    /// beyond each end, so walls that meet at a corner leave no gap.
    pub fn as_rect(&self) -> (Shape, Pose) {
        let direction = self.to - self.from;
        let centre = self.from + direction * 0.5;
        let yaw = direction.y.atan2(direction.x);
        (
            Shape::Rect {
                length: direction.norm() + self.thickness,
                width: self.thickness,
            },
            Pose {
                position: centre,
                yaw,
            },
        )
    }
}

/// Index of an object in [`World::objects`].
pub type ObjectIndex = usize;

/// A scene object: furniture, a person, a bottle.
#[derive(Debug, Clone, PartialEq)]
pub struct Object {
    /// Unique id from the scenario.
    pub id: String,
    /// Semantic label (`person`, `chair`, `table`, `bottle`, or any other word).
    pub label: String,
    /// Pose in the map frame. An object placed `on` another without its own pose takes the
    /// supporting object's pose.
    pub pose: Pose,
    /// Footprint; `None` for objects that are no obstacle of their own (a bottle on a table).
    pub shape: Option<Shape>,
    /// The chair a person sits on.
    pub seated_on: Option<ObjectIndex>,
    /// The object this one stands on (a bottle on a table).
    pub on: Option<ObjectIndex>,
}

/// The robot as configured by the scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    /// Footprint outline; planning uses its circumscribed disc.
    pub footprint: Shape,
    /// Subsystems the robot has.
    pub subsystems: BTreeSet<Subsystem>,
    /// Action labels the robot may use (Table 2.4 configures robots this way); `None` = every
    /// action its subsystems afford.
    pub actions: Option<BTreeSet<String>>,
    /// Start pose.
    pub pose: Pose,
    /// Object held by the manipulator.
    pub holding: Option<ObjectIndex>,
}

impl Robot {
    /// Radius of the disc used for clearance checks: the footprint's circumradius.
    pub fn radius(&self) -> f64 {
        self.footprint.circumradius()
    }

    /// True when the robot is configured to use the action with this label.
    pub fn may_use(&self, action_label: &str) -> bool {
        self.actions
            .as_ref()
            .is_none_or(|allowed| allowed.contains(action_label))
    }
}

/// People to approach (the potential-field task).
#[derive(Debug, Clone, PartialEq)]
pub struct ApproachTask {
    /// The people, by object index.
    pub people: Vec<ObjectIndex>,
    /// Voice importance w_S in [0, 1] (Table 4.2).
    pub voice_importance: f64,
    /// Recognition reliability assumed for every person offline, in [0, 1].
    pub reliability: f64,
}

/// One scene-graph fact of a goal: `subject relation object`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GoalFact {
    /// Object id or label.
    pub subject: String,
    /// Relation name (`on`, `holds`, `in`, …).
    pub relation: String,
    /// Object id or label.
    pub object: String,
}

/// What the robot is asked to achieve.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Task {
    /// Robot position to reach.
    pub goal: Option<Point>,
    /// Scene-graph facts that must hold.
    pub goal_scene: Vec<GoalFact>,
    /// People to approach.
    pub approach: Option<ApproachTask>,
}

/// Which action knowledge a scenario asks for.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum KnowledgeChoice {
    /// Built-in ASTRON knowledge (Tables 2.1–2.2, 2.5).
    #[default]
    Astron,
    /// Built-in WDAG knowledge (Table 3.1).
    Wdag,
    /// A knowledge file, resolved relative to the scenario's folder.
    File(std::path::PathBuf),
}

/// A validated scenario: one environment, one robot, one task.
#[derive(Debug, Clone, PartialEq)]
pub struct World {
    /// Scenario name.
    pub name: String,
    /// Map rectangle; its border is a wall.
    pub map: Aabb,
    /// Wall segments inside the map.
    pub walls: Vec<Wall>,
    /// Scene objects in file order.
    pub objects: Vec<Object>,
    /// The robot.
    pub robot: Robot,
    /// The task.
    pub task: Task,
    /// Which knowledge to plan with.
    pub knowledge: KnowledgeChoice,
}

/// The environment part of a world state in ASTRON: which objects actions have removed.
///
/// Ordered sets keep iteration, hashing and printing deterministic.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct WorldState {
    /// Objects no longer in the way, in the order independent form of a set.
    pub removed: BTreeSet<ObjectIndex>,
}

impl WorldState {
    /// True when the object is still in the environment.
    pub fn present(&self, object: ObjectIndex) -> bool {
        !self.removed.contains(&object)
    }
}

impl World {
    /// Index of the object with this id.
    pub fn object_index(&self, id: &str) -> Option<ObjectIndex> {
        self.objects.iter().position(|o| o.id == id)
    }

    /// True when a person sits on the chair (and both are present in `state`).
    pub fn chair_occupied(&self, chair: ObjectIndex, state: &WorldState) -> bool {
        self.objects
            .iter()
            .enumerate()
            .any(|(i, o)| state.present(i) && o.seated_on == Some(chair))
    }

    /// Obstacles of the world in `state`: walls and present objects with a shape, skipping any
    /// object for which `passable` is true.
    pub fn obstacles(&self, state: &WorldState, passable: impl Fn(ObjectIndex) -> bool) -> Vec<Obstacle> {
        let walls = self.walls.iter().enumerate().map(|(i, wall)| {
            let (shape, pose) = wall.as_rect();
            Obstacle::new(ObstacleKey::Wall(i), shape, pose)
        });
        let objects = self.objects.iter().enumerate().filter_map(|(i, object)| {
            let shape = object.shape?;
            (state.present(i) && !passable(i))
                .then(|| Obstacle::new(ObstacleKey::Object(i), shape, object.pose))
        });
        walls.chain(objects).collect()
    }

    /// The collision world of `state`.
    pub fn collision_world(&self, state: &WorldState) -> CollisionWorld {
        CollisionWorld::new(self.map, self.obstacles(state, |_| false))
    }

    /// Name of the obstacle behind a key, for messages.
    pub fn obstacle_name(&self, key: ObstacleKey) -> String {
        match key {
            ObstacleKey::Border | ObstacleKey::BorderSide(_) => "the map border".to_owned(),
            ObstacleKey::Wall(i) => format!("wall {i}"),
            ObstacleKey::Object(i) => self.objects[i].id.clone(),
        }
    }
}
