//! The world model: map, walls, scene objects, the robot and its task, as validated from a
//! scenario file, plus the world state that actions change.

use std::collections::BTreeSet;

use crate::geometry::{sample_border, Aabb, CollisionWorld, Obstacle, ObstacleKey, Point, Pose, Shape};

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
    /// The person holding this object (a bottle handed over). Scenario files have no such
    /// field; a perceived world (the semantic map) does.
    pub held_by: Option<ObjectIndex>,
    /// The object this one is in when that is not a person's chair (a chair pushed under its
    /// table), as a perceived world says; its pose is then where it stands in there.
    pub inside: Option<ObjectIndex>,
    /// Known but out of the way (a person who left, a chair taken away), as a perceived world
    /// says: no obstacle, in no relation.
    pub removed: bool,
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
#[derive(Debug, Clone, PartialEq)]
pub struct Task {
    /// Robot position to reach.
    pub goal: Option<Point>,
    /// How far from `goal` the robot may stop when its footprint cannot occupy `goal` itself
    /// (a goal beside a table), metres, in `[0, MAX_GOAL_TOLERANCE]`: each layer plans to the
    /// nearest reachable place within it ([`crate::action_graph::blocked_goal`] explains a goal
    /// beyond it). Default [`DEFAULT_GOAL_TOLERANCE`](crate::action_graph::DEFAULT_GOAL_TOLERANCE);
    /// a go-to-pose task sets its own.
    pub goal_tolerance: f64,
    /// Scene-graph facts that must hold.
    pub goal_scene: Vec<GoalFact>,
    /// People to approach.
    pub approach: Option<ApproachTask>,
}

impl Default for Task {
    fn default() -> Self {
        Self {
            goal: None,
            goal_tolerance: crate::action_graph::DEFAULT_GOAL_TOLERANCE,
            goal_scene: Vec::new(),
            approach: None,
        }
    }
}

impl Task {
    /// True when the task asks for nothing (a scenario without `task`: `astron run` then
    /// waits for tasks on `task/request`).
    pub fn is_empty(&self) -> bool {
        self.goal.is_none() && self.goal_scene.is_empty() && self.approach.is_none()
    }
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
    /// Map rectangle; its border is a wall. For an occupancy-grid map, the grid's bounding box.
    pub map: Aabb,
    /// The occupancy-grid map (`"map": {"occupancy": …}`), if the scenario has one: its blocked
    /// cells are static obstacles under the objects.
    pub grid: Option<std::sync::Arc<crate::occupancy::OccupancyGrid>>,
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

/// Where an object is in a world state: the relation that places it (§3.3.3).
///
/// A placement names a relation, not coordinates, so equal states reached in different orders
/// are equal values; [`World::placed_pose`] derives a representative pose from it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Placement {
    /// Standing where the scenario put it, on and in nothing.
    Free,
    /// No longer in the way (a person who stepped aside, a chair moved out of the way).
    Removed,
    /// On a supporting object (a bottle on a table).
    On(ObjectIndex),
    /// In another object (a person seated on a chair, a chair pushed under its table).
    In(ObjectIndex),
    /// In the robot's manipulator.
    HeldByRobot,
    /// Held by a person (after a handover).
    HeldBy(ObjectIndex),
}

impl Placement {
    /// The object this placement relates to: the support, the container or the holder.
    pub fn related_object(self) -> Option<ObjectIndex> {
        match self {
            Placement::On(object) | Placement::In(object) | Placement::HeldBy(object) => Some(object),
            Placement::Free | Placement::Removed | Placement::HeldByRobot => None,
        }
    }
}

/// A world state: the robot's state (what its manipulator holds) and the environment (where
/// every object is), as one placement per object in [`World::objects`] order.
///
/// The form is canonical: two states are equal exactly when every object has the same
/// placement, however they were reached. Ordering and hashing are derived, so states can key
/// ordered maps deterministically.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct WorldState {
    /// One placement per object.
    pub placements: Vec<Placement>,
}

impl WorldState {
    /// True when the object has not been removed.
    pub fn present(&self, object: ObjectIndex) -> bool {
        self.placements[object] != Placement::Removed
    }

    /// The object in the robot's manipulator, if any.
    pub fn held(&self) -> Option<ObjectIndex> {
        self.placements.iter().position(|p| *p == Placement::HeldByRobot)
    }

    /// Objects whose placement differs from `other`'s, ascending.
    pub fn differences(&self, other: &WorldState) -> Vec<ObjectIndex> {
        (0..self.placements.len())
            .filter(|&i| self.placements[i] != other.placements[i])
            .collect()
    }
}

/// How far inside its support's outline a placed object stands, metres.
const PLACE_SPOT_INSET: f64 = 0.1;
/// Spacing of further rounds of spots on a support, metres.
const PLACE_SPOT_SPACING: f64 = 0.15;
/// A placement spot this near an object already standing on the support is taken, metres.
const PLACE_SPOT_TAKEN: f64 = 0.05;
/// How far a pushed chair stays inside its table's outline, metres.
const TUCK_INSET: f64 = 0.02;

impl World {
    /// Index of the object with this id.
    pub fn object_index(&self, id: &str) -> Option<ObjectIndex> {
        self.objects.iter().position(|o| o.id == id)
    }

    /// The state described by the scenario: bottles on their tables, people on their chairs,
    /// the held object in the robot's manipulator, everything else free. A perceived world's
    /// objects may also be held by a person, inside another object or removed.
    pub fn initial_state(&self) -> WorldState {
        WorldState {
            placements: self
                .objects
                .iter()
                .enumerate()
                .map(|(i, object)| {
                    if object.removed {
                        Placement::Removed
                    } else if self.robot.holding == Some(i) {
                        Placement::HeldByRobot
                    } else if let Some(person) = object.held_by {
                        Placement::HeldBy(person)
                    } else if let Some(container) = object.inside {
                        Placement::In(container)
                    } else if let Some(chair) = object.seated_on {
                        Placement::In(chair)
                    } else if let Some(support) = object.on {
                        Placement::On(support)
                    } else {
                        Placement::Free
                    }
                })
                .collect(),
        }
    }

    /// The representative pose of an object in `state`; `None` when it is removed or carried.
    ///
    /// - free, or in / on the object the scenario (or the perceived world) put it in or on: the
    ///   scenario pose;
    /// - on another object: the k-th spot of the support (k = rank by index among the objects
    ///   moved onto it): 0.1 m inside the middle of its +x, −x, +y, −y sides, then further in;
    /// - in another object (a chair pushed under its table): the point of the support's outline
    ///   nearest to the object's scenario position, moved inwards until the object's circumscribed
    ///   disc is [`TUCK_INSET`] inside the outline (the support's centre if it is too small).
    pub fn placed_pose(&self, object: ObjectIndex, state: &WorldState) -> Option<Pose> {
        let scenario = &self.objects[object];
        match state.placements[object] {
            Placement::Free => Some(scenario.pose),
            Placement::Removed | Placement::HeldByRobot | Placement::HeldBy(_) => None,
            Placement::On(support) if scenario.on == Some(support) => Some(scenario.pose),
            Placement::In(container)
                if scenario.seated_on == Some(container) || scenario.inside == Some(container) =>
            {
                Some(scenario.pose)
            }
            Placement::On(support) => {
                let rank = (0..object)
                    .filter(|&j| {
                        state.placements[j] == Placement::On(support) && self.objects[j].on != Some(support)
                    })
                    .count();
                let support_pose = self.placed_pose(support, state)?;
                let (half_x, half_y) = match self.objects[support].shape {
                    Some(Shape::Rect { length, width }) => (0.5 * length, 0.5 * width),
                    Some(Shape::Circle { radius }) => (radius, radius),
                    None => (0.0, 0.0),
                };
                // Spots just inside the middle of each side (+x, −x, +y, −y), then the same
                // sides again further in; reachable from beside the support.
                let (sin, cos) = support_pose.yaw.sin_cos();
                let spot = |k: usize| {
                    let round = (k / 4) as f64;
                    let inset_x = (PLACE_SPOT_INSET + round * PLACE_SPOT_SPACING).min(half_x);
                    let inset_y = (PLACE_SPOT_INSET + round * PLACE_SPOT_SPACING).min(half_y);
                    let (x, y) = match k % 4 {
                        0 => (half_x - inset_x, 0.0),
                        1 => (inset_x - half_x, 0.0),
                        2 => (0.0, half_y - inset_y),
                        _ => (0.0, inset_y - half_y),
                    };
                    support_pose.position + crate::geometry::Vector::new(cos * x - sin * y, sin * x + cos * y)
                };
                // A spot where an object stands on this support by the world's own account
                // (a perceived world's bottle placed there before) is taken: the rank-th free
                // spot, so a world rebased on what was placed predicts the same spots.
                let standing = |j: usize| {
                    j != object
                        && state.placements[j] == Placement::On(support)
                        && self.objects[j].on == Some(support)
                };
                let taken = |k: usize| {
                    let at = spot(k);
                    (0..self.objects.len()).any(|j| {
                        standing(j) && (self.objects[j].pose.position - at).norm() < PLACE_SPOT_TAKEN
                    })
                };
                let standing_count = (0..self.objects.len()).filter(|&j| standing(j)).count();
                let k = (0..=rank + standing_count)
                    .filter(|&k| !taken(k))
                    .nth(rank)
                    .unwrap_or(rank);
                Some(Pose {
                    position: spot(k),
                    yaw: support_pose.yaw,
                })
            }
            Placement::In(container) => {
                let container_pose = self.placed_pose(container, state)?;
                let inset = scenario.shape.map_or(0.0, |s| s.circumradius()) + TUCK_INSET;
                let (sin, cos) = container_pose.yaw.sin_cos();
                let relative = scenario.pose.position - container_pose.position;
                let (local_x, local_y) = (
                    cos * relative.x + sin * relative.y,
                    -sin * relative.x + cos * relative.y,
                );
                let (half_x, half_y) = match self.objects[container].shape {
                    Some(Shape::Rect { length, width }) => (0.5 * length, 0.5 * width),
                    Some(Shape::Circle { radius }) => (
                        radius / std::f64::consts::SQRT_2,
                        radius / std::f64::consts::SQRT_2,
                    ),
                    None => (0.0, 0.0),
                };
                let limit_x = (half_x - inset).max(0.0);
                let limit_y = (half_y - inset).max(0.0);
                // Nearest outline point, then inwards along the axis of the nearer side.
                let (x, y) = if (half_x - local_x.abs()) <= (half_y - local_y.abs()) {
                    (limit_x.copysign(local_x), local_y.clamp(-limit_y, limit_y))
                } else {
                    (local_x.clamp(-limit_x, limit_x), limit_y.copysign(local_y))
                };
                Some(Pose {
                    position: container_pose.position
                        + crate::geometry::Vector::new(cos * x - sin * y, sin * x + cos * y),
                    yaw: scenario.pose.yaw,
                })
            }
        }
    }

    /// True when the object is an obstacle in `state`: it has a shape, stands somewhere, and is
    /// not carried.
    pub fn is_obstacle(&self, object: ObjectIndex, state: &WorldState) -> bool {
        self.objects[object].shape.is_some() && self.placed_pose(object, state).is_some()
    }

    /// Obstacles of the world in `state`: walls and placed objects with a shape, skipping any
    /// object for which `passable` is true.
    pub fn obstacles(&self, state: &WorldState, passable: impl Fn(ObjectIndex) -> bool) -> Vec<Obstacle> {
        let walls = self.walls.iter().enumerate().map(|(i, wall)| {
            let (shape, pose) = wall.as_rect();
            Obstacle::new(ObstacleKey::Wall(i), shape, pose)
        });
        let objects = self.objects.iter().enumerate().filter_map(|(i, object)| {
            let shape = object.shape?;
            let pose = self.placed_pose(i, state)?;
            (!passable(i)).then(|| Obstacle::new(ObstacleKey::Object(i), shape, pose))
        });
        walls.chain(objects).collect()
    }

    /// Replaces the static map by an occupancy grid (the `map` topic's update): the map
    /// rectangle becomes the grid's bounding box, the walls stay. Whether the robot and the goal
    /// still stand clear is for the caller's next plan to find (an unreachable goal, a start
    /// inside an obstacle).
    pub fn set_static_map(&mut self, grid: std::sync::Arc<crate::occupancy::OccupancyGrid>) {
        let (min, max) = grid.bounds();
        self.map = Aabb { min, max };
        self.grid = Some(grid);
    }

    /// The collision world of `state`.
    pub fn collision_world(&self, state: &WorldState) -> CollisionWorld {
        CollisionWorld::new(self.map, self.obstacles(state, |_| false)).with_grid(self.grid.clone())
    }

    /// Points on every outline of the world in `state`, no further apart than `spacing`
    /// (at least 1 mm): the map border ([`sample_border`]), then an occupancy grid's blocked
    /// boundary cells ([`OccupancyGrid::outline`](crate::occupancy::OccupancyGrid::outline), at
    /// its resolution, made with the grid), then the walls as rectangles, then
    /// the objects with a shape that stand somewhere in `state`, in file order, each by
    /// [`Shape::sample_outline`]. The map as a follower's known obstacles.
    pub fn outline_points(&self, state: &WorldState, spacing: f64) -> Vec<Point> {
        let objects = self.objects.iter().enumerate().filter_map(|(i, object)| {
            let shape = object.shape?;
            Some((shape, self.placed_pose(i, state)?))
        });
        self.outline_points_of(objects, spacing)
    }

    /// [`World::outline_points`] for every object with a shape at its scenario pose, whatever
    /// the state (a held or removed object included): the outline the runtime's executor gives
    /// the follower today.
    pub fn scenario_outline_points(&self, spacing: f64) -> Vec<Point> {
        let objects = self
            .objects
            .iter()
            .filter_map(|object| Some((object.shape?, object.pose)));
        self.outline_points_of(objects, spacing)
    }

    fn outline_points_of(&self, objects: impl Iterator<Item = (Shape, Pose)>, spacing: f64) -> Vec<Point> {
        let spacing = spacing.max(1e-3);
        let mut points = Vec::new();
        sample_border(&self.map, spacing, &mut points);
        if let Some(grid) = &self.grid {
            // Every blocked cell with a free neighbour, speckle included (clearance treats
            // it as an obstacle too), at the grid's own spacing.
            points.extend_from_slice(grid.outline());
        }
        let walls = self.walls.iter().map(Wall::as_rect);
        for (shape, pose) in walls.chain(objects) {
            shape.sample_outline(&pose, spacing, &mut points);
        }
        points
    }

    /// Name of the obstacle behind a key, for messages.
    pub fn obstacle_name(&self, key: ObstacleKey) -> String {
        match key {
            ObstacleKey::Border | ObstacleKey::BorderSide(_) => "the map border".to_owned(),
            ObstacleKey::Wall(i) => format!("wall {i}"),
            ObstacleKey::Object(i) => self.objects[i].id.clone(),
            ObstacleKey::Grid => "an occupied or unknown cell of the map".to_owned(),
        }
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;
    use crate::geometry::sample_border;
    use crate::scenario::parse_scenario;

    fn room_with_wall_and_chair() -> World {
        let text = r#"{ "name": "outline", "map": { "min": [0.0, 0.0], "max": [2.0, 1.0] },
  "walls": [ { "from": [0.5, 0.0], "to": [0.5, 0.4] } ],
  "objects": [ { "id": "chair1", "label": "chair", "pose": [1.0, 0.6, 0.3], "shape": { "rect": [0.45, 0.45] } } ],
  "robot": { "footprint": { "circle": 0.1 }, "subsystems": ["mobile_base"], "pose": [1.6, 0.3, 0.0] },
  "task": { "goal": [1.8, 0.8] } }"#;
        parse_scenario(text, Path::new("outline.json")).unwrap()
    }

    #[test]
    fn outline_is_border_then_walls_then_placed_objects() {
        let world = room_with_wall_and_chair();
        let spacing = 0.1;
        let mut expected = Vec::new();
        sample_border(&world.map, spacing, &mut expected);
        let border = expected.len();
        assert_eq!(border, 20 + 10 + 20 + 10);
        let (wall_shape, wall_pose) = world.walls[0].as_rect();
        wall_shape.sample_outline(&wall_pose, spacing, &mut expected);
        let without_chair = expected.len();
        let chair = &world.objects[0];
        chair
            .shape
            .unwrap()
            .sample_outline(&chair.pose, spacing, &mut expected);
        assert_eq!(
            expected.len() - without_chair,
            4 * 5,
            "0.45 m edges at 0.1 m: 5 points each"
        );

        let state = world.initial_state();
        assert_eq!(world.outline_points(&state, spacing), expected);
        assert_eq!(world.scenario_outline_points(spacing), expected);

        let mut removed = state.clone();
        removed.placements[0] = Placement::Removed;
        assert_eq!(world.outline_points(&removed, spacing), expected[..without_chair]);
        // Today's behaviour keeps the scenario's objects whatever the state.
        assert_eq!(world.scenario_outline_points(spacing).len(), expected.len());
        // The spacing is at least 1 mm.
        assert_eq!(
            world.outline_points(&state, 0.0),
            world.outline_points(&state, 1e-3)
        );
    }

    /// A world on an occupancy grid: its outline has the border, then every blocked cell
    /// bordering free space (speckle too), so the follower knows the walls behind it.
    #[test]
    fn outline_of_a_grid_map_has_its_blocked_boundary_cells() {
        // 6 × 4 cells of 0.5 m: a 2 × 2 block and one speckle cell.
        #[rustfmt::skip]
        let cells = vec![
            0, 0, 0, 0, 0, 0,
            0, 100, 100, 0, 0, 0,
            0, 100, 100, 0, 100, 0,
            0, 0, 0, 0, 0, 0,
        ];
        let grid = crate::occupancy::OccupancyGrid::from_cells(6, 4, 0.5, [0.0, 0.0, 0.0], cells).unwrap();
        let mut world = room_with_wall_and_chair();
        world.set_static_map(grid.shared());
        let points = world.outline_points(&world.initial_state(), 0.1);
        for (x, y) in [
            (0.75, 0.75),
            (1.25, 0.75),
            (0.75, 1.25),
            (1.25, 1.25),
            (2.25, 1.25),
        ] {
            assert!(
                points
                    .iter()
                    .any(|p| (p.x - x).abs() < 1e-9 && (p.y - y).abs() < 1e-9),
                "no outline point at the blocked cell ({x}, {y})"
            );
        }
        // Nothing inside free cells.
        assert!(!points
            .iter()
            .any(|p| (p.x - 0.25).abs() < 1e-9 && (p.y - 0.25).abs() < 1e-9));
    }

    /// wdag-exp2-2 tidies two bottles onto table4. Planned offline they go to spots 0 and 1;
    /// re-planned from the world as perceived after the first (bottle1 standing on table4 at
    /// spot 0 by the world's own account), the second still goes to spot 1, not onto bottle1.
    #[test]
    fn a_spot_taken_by_a_standing_object_is_skipped_so_a_rebased_world_predicts_the_same_spot() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../fixtures/scenarios/wdag-exp2-2.json"
        );
        let world = crate::scenario::load_scenario(Path::new(path)).unwrap();
        let (bottle1, bottle2) = (
            world.object_index("bottle1").unwrap(),
            world.object_index("bottle2").unwrap(),
        );
        let table4 = world.object_index("table4").unwrap();
        let mut both = world.initial_state();
        both.placements[bottle1] = Placement::On(table4);
        both.placements[bottle2] = Placement::On(table4);
        let spot0 = world.placed_pose(bottle1, &both).unwrap();
        let spot1 = world.placed_pose(bottle2, &both).unwrap();
        assert!((spot0.position - spot1.position).norm() > 0.3);

        let mut rebased = world.clone();
        rebased.robot.holding = None;
        rebased.objects[bottle1].on = Some(table4);
        rebased.objects[bottle1].pose = spot0;
        let mut second = rebased.initial_state();
        assert_eq!(second.placements[bottle1], Placement::On(table4));
        second.placements[bottle2] = Placement::On(table4);
        assert_eq!(rebased.placed_pose(bottle2, &second), Some(spot1));
        assert_eq!(rebased.placed_pose(bottle1, &second), Some(spot0));
    }
}
