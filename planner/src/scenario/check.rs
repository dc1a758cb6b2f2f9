//! Validation of a parsed scenario file into a [`World`]: finite numbers, positive sizes, unique
//! ids, references that resolve, goal-scene facts whose relation and names are known, a robot and
//! a goal inside the map, a goal outside every obstacle, and a robot footprint that starts clear
//! of every obstacle. Every error is placed in the file's text ([`crate::json_span`]).

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::sync::Arc;

use crate::action_graph::{
    resolve_goal_facts, ActionGraphBuildError, DEFAULT_GOAL_TOLERANCE, MAX_GOAL_TOLERANCE,
};
use crate::geometry::{Aabb, ObstacleKey, Point, Pose, Shape};
use crate::json_span::{locate_nearest, FieldPath};
use crate::limits::{
    MAX_COORDINATE, MAX_GOAL_FACTS, MAX_MAP_AREA, MAX_MAP_SIDE, MAX_OBJECTS, MAX_OUTLINE_LENGTH, MAX_SIZE,
    MAX_WALLS, MIN_SIZE,
};
use crate::occupancy::OccupancyGrid;
use crate::world::{
    ApproachTask, GoalFact, KnowledgeChoice, Object, ObjectIndex, Robot, Subsystem, Task, Wall, World,
};

use super::error::{ScenarioError, ScenarioErrorKind};
use super::schema::{
    ApproachFile, Fixed, MapFile, ObjectFile, RobotFile, ScenarioFile, ShapeFile, TaskFile, WallFile,
};

/// Each object's index by its id.
type ObjectIds<'f> = BTreeMap<&'f str, ObjectIndex>;

/// Each object's own fields, by index, before the `on` chains are followed.
struct ObjectPlacements {
    poses: Vec<Option<Pose>>,
    shapes: Vec<Option<Shape>>,
    seated_on: Vec<Option<ObjectIndex>>,
    on: Vec<Option<ObjectIndex>>,
}

/// Checks a parsed file and builds the world; every error is placed in `text`.
pub(super) struct Checker<'a> {
    pub(super) text: &'a str,
    pub(super) origin: &'a Path,
}

impl Checker<'_> {
    fn error(&self, field: &FieldPath, kind: ScenarioErrorKind) -> ScenarioError {
        let (line, column) = locate_nearest(self.text, field.segments());
        ScenarioError {
            file: self.origin.to_path_buf(),
            line,
            column,
            field: field.to_string(),
            kind,
        }
    }

    pub(super) fn world(&self, file: &ScenarioFile) -> Result<World, ScenarioError> {
        let root = FieldPath::default();
        // Counts first: every later check is at least linear in them.
        self.at_most(
            file.walls.len(),
            MAX_WALLS,
            ("walls", "MAX_WALLS"),
            &root.key("walls"),
        )?;
        self.at_most(
            file.objects.len(),
            MAX_OBJECTS,
            ("objects", "MAX_OBJECTS"),
            &root.key("objects"),
        )?;
        let goal_facts = file
            .task
            .as_ref()
            .and_then(|task| task.goal_scene.as_ref())
            .map_or(0, Vec::len);
        let goal_scene_field = root.key("task").key("goal_scene");
        self.at_most(
            goal_facts,
            MAX_GOAL_FACTS,
            ("goal-scene facts", "MAX_GOAL_FACTS"),
            &goal_scene_field,
        )?;
        let (map, grid) = self.map(&file.map, &root.key("map"))?;
        let walls = file
            .walls
            .iter()
            .enumerate()
            .map(|(i, wall)| self.wall(wall, &map, &root.key("walls").index(i)))
            .collect::<Result<Vec<_>, _>>()?;
        let objects = self.objects(&file.objects, &map, &root.key("objects"))?;
        self.outlines_short_enough(&map, &walls, &objects, &root)?;
        let ids: ObjectIds<'_> = objects
            .iter()
            .enumerate()
            .map(|(i, object)| (object.id.as_str(), i))
            .collect();
        let robot = self.robot(&file.robot, &map, &ids, &root.key("robot"))?;
        let task = match &file.task {
            Some(task) => self.task(task, &map, &ids, &root.key("task"))?,
            None => Task::default(),
        };
        let knowledge = self.knowledge(file.knowledge.as_deref(), &root.key("knowledge"))?;
        let world = World {
            name: file.name.clone(),
            map,
            grid,
            walls,
            objects,
            robot,
            task,
            knowledge,
        };
        if let Some(task) = &file.task {
            self.goal_scene_resolves(&world, task, &goal_scene_field)?;
        }
        self.goal_clear(&world, &root.key("task").key("goal"))?;
        self.footprint_clear(&world, &root.key("robot").key("pose"))?;
        Ok(world)
    }

    fn finite(&self, values: &[f64], field: &FieldPath) -> Result<(), ScenarioError> {
        match values.iter().position(|value| !value.is_finite()) {
            Some(i) => Err(self.error(&field.index(i), ScenarioErrorKind::NotFinite)),
            None => Ok(()),
        }
    }

    fn point(&self, values: &Fixed<f64, 2>, field: &FieldPath) -> Result<Point, ScenarioError> {
        self.finite(&values.0, field)?;
        Ok(Point::new(values.0[0], values.0[1]))
    }

    fn pose(&self, values: &Fixed<f64, 3>, field: &FieldPath) -> Result<Pose, ScenarioError> {
        self.finite(&values.0, field)?;
        Ok(Pose::new(values.0[0], values.0[1], values.0[2]))
    }

    /// A list of `count` entries has at most `max`; the error sits on the first entry past it.
    fn at_most(
        &self,
        count: usize,
        max: usize,
        (what, constant): (&'static str, &'static str),
        field: &FieldPath,
    ) -> Result<(), ScenarioError> {
        if count > max {
            let kind = ScenarioErrorKind::TooMany { what, max, constant };
            return Err(self.error(&field.index(max), kind));
        }
        Ok(())
    }

    /// A size: finite, positive, and within [`MIN_SIZE`, `MAX_SIZE`].
    fn size(&self, value: f64, field: &FieldPath) -> Result<f64, ScenarioError> {
        if !value.is_finite() {
            return Err(self.error(field, ScenarioErrorKind::NotFinite));
        }
        if value <= 0.0 {
            return Err(self.error(field, ScenarioErrorKind::NonPositiveSize { value }));
        }
        if !(MIN_SIZE..=MAX_SIZE).contains(&value) {
            let kind = ScenarioErrorKind::OutOfRange {
                value,
                min: MIN_SIZE,
                max: MAX_SIZE,
            };
            return Err(self.error(field, kind));
        }
        Ok(value)
    }

    fn in_unit_interval(&self, value: f64, field: &FieldPath) -> Result<f64, ScenarioError> {
        self.in_range(value, (0.0, 1.0), field)
    }

    /// A finite value within the closed interval `[min, max]`.
    fn in_range(&self, value: f64, (min, max): (f64, f64), field: &FieldPath) -> Result<f64, ScenarioError> {
        if !value.is_finite() {
            return Err(self.error(field, ScenarioErrorKind::NotFinite));
        }
        if !(min..=max).contains(&value) {
            let kind = ScenarioErrorKind::OutOfRange { value, min, max };
            return Err(self.error(field, kind));
        }
        Ok(value)
    }

    fn not_empty<'s>(&self, value: &'s str, field: &FieldPath) -> Result<&'s str, ScenarioError> {
        if value.is_empty() {
            return Err(self.error(field, ScenarioErrorKind::Empty));
        }
        Ok(value)
    }

    fn inside_map(
        &self,
        map: &Aabb,
        point: &Point,
        what: &'static str,
        field: &FieldPath,
    ) -> Result<(), ScenarioError> {
        if !map.contains_within(point, 0.0) {
            let kind = ScenarioErrorKind::OutsideMap {
                what,
                point: [point.x, point.y],
            };
            return Err(self.error(field, kind));
        }
        Ok(())
    }

    fn reference(
        &self,
        id: &str,
        ids: &ObjectIds<'_>,
        field: &FieldPath,
    ) -> Result<ObjectIndex, ScenarioError> {
        ids.get(id)
            .copied()
            .ok_or_else(|| self.error(field, ScenarioErrorKind::UnknownReference { id: id.to_owned() }))
    }

    /// The map: an occupancy grid (its bounding box as the rectangle), or the rectangle:
    /// corners within [`MAX_COORDINATE`] of the origin, `min` below `max`, sides up to
    /// [`MAX_MAP_SIDE`] and area up to [`MAX_MAP_AREA`].
    fn map(
        &self,
        file: &MapFile,
        field: &FieldPath,
    ) -> Result<(Aabb, Option<Arc<OccupancyGrid>>), ScenarioError> {
        let schema = |message: &str| self.error(field, ScenarioErrorKind::Schema(message.to_owned()));
        let (min, max) = match (&file.min, &file.max, &file.occupancy) {
            (None, None, Some(path)) => {
                let path = self.origin.parent().unwrap_or(Path::new("")).join(path);
                let grid = crate::occupancy::load_map(&path)
                    .map_err(|e| self.error(&field.key("occupancy"), ScenarioErrorKind::Map(Box::new(e))))?;
                let (min, max) = grid.bounds();
                return Ok((Aabb { min, max }, Some(grid.shared())));
            }
            (Some(min), Some(max), None) => (min, max),
            (_, _, Some(_)) => {
                return Err(schema(
                    "a map is either {\"min\": …, \"max\": …} or {\"occupancy\": \"PATH.yaml\"}",
                ))
            }
            (None, _, None) => return Err(schema("missing field `min`")),
            (Some(_), None, None) => return Err(schema("missing field `max`")),
        };
        Ok((self.rectangle(min, max, field)?, None))
    }

    fn rectangle(
        &self,
        file_min: &Fixed<f64, 2>,
        file_max: &Fixed<f64, 2>,
        field: &FieldPath,
    ) -> Result<Aabb, ScenarioError> {
        let min = self.point(file_min, &field.key("min"))?;
        let max = self.point(file_max, &field.key("max"))?;
        for (name, corner) in [("min", file_min), ("max", file_max)] {
            if let Some(i) = corner.0.iter().position(|c| c.abs() > MAX_COORDINATE) {
                let kind = ScenarioErrorKind::OutOfRange {
                    value: corner.0[i],
                    min: -MAX_COORDINATE,
                    max: MAX_COORDINATE,
                };
                return Err(self.error(&field.key(name).index(i), kind));
            }
        }
        if !(min.x < max.x && min.y < max.y) {
            let kind = ScenarioErrorKind::EmptyMap {
                min: file_min.0,
                max: file_max.0,
            };
            return Err(self.error(&field.key("max"), kind));
        }
        let (width, height) = (max.x - min.x, max.y - min.y);
        if width.max(height) > MAX_MAP_SIDE || width * height > MAX_MAP_AREA {
            return Err(self.error(
                &field.key("max"),
                ScenarioErrorKind::MapTooLarge { width, height },
            ));
        }
        Ok(Aabb { min, max })
    }

    fn wall(&self, file: &WallFile, map: &Aabb, field: &FieldPath) -> Result<Wall, ScenarioError> {
        let from = self.point(&file.from, &field.key("from"))?;
        let to = self.point(&file.to, &field.key("to"))?;
        self.inside_map(map, &from, "wall end", &field.key("from"))?;
        self.inside_map(map, &to, "wall end", &field.key("to"))?;
        if (to - from).norm() <= 0.0 {
            return Err(self.error(&field.key("to"), ScenarioErrorKind::ZeroLengthWall));
        }
        let thickness = self.size(file.thickness, &field.key("thickness"))?;
        Ok(Wall { from, to, thickness })
    }

    /// The map border, the walls and the objects' shapes, in that order, are at most
    /// [`MAX_OUTLINE_LENGTH`] long together; the error names the first outline past it.
    fn outlines_short_enough(
        &self,
        map: &Aabb,
        walls: &[Wall],
        objects: &[Object],
        root: &FieldPath,
    ) -> Result<(), ScenarioError> {
        let extent = map.max - map.min;
        let mut total = 2.0 * (extent.x + extent.y);
        let wall_outlines = walls
            .iter()
            .enumerate()
            .map(|(i, wall)| (root.key("walls").index(i), wall.as_rect().0.perimeter()));
        let object_outlines = objects.iter().enumerate().filter_map(|(i, object)| {
            let shape = object.shape?;
            Some((root.key("objects").index(i).key("shape"), shape.perimeter()))
        });
        for (field, length) in wall_outlines.chain(object_outlines) {
            total += length;
            if total > MAX_OUTLINE_LENGTH {
                return Err(self.error(&field, ScenarioErrorKind::OutlinesTooLong { total }));
            }
        }
        Ok(())
    }

    fn shape(&self, file: &ShapeFile, field: &FieldPath) -> Result<Shape, ScenarioError> {
        match (&file.rect, file.circle) {
            (Some(rect), None) => {
                let rect_field = field.key("rect");
                self.finite(&rect.0, &rect_field)?;
                Ok(Shape::Rect {
                    length: self.size(rect.0[0], &rect_field.index(0))?,
                    width: self.size(rect.0[1], &rect_field.index(1))?,
                })
            }
            (None, Some(radius)) => Ok(Shape::Circle {
                radius: self.size(radius, &field.key("circle"))?,
            }),
            _ => Err(self.error(
                field,
                ScenarioErrorKind::Schema(
                    "a shape is either {\"rect\": [length, width]} or {\"circle\": radius}".to_owned(),
                ),
            )),
        }
    }

    /// The objects, in file order: ids first (unique, non-empty), then each object's own
    /// fields and references, then `on` cycles, then the poses objects take from what they
    /// stand on.
    fn objects(
        &self,
        files: &[ObjectFile],
        map: &Aabb,
        field: &FieldPath,
    ) -> Result<Vec<Object>, ScenarioError> {
        let ids = self.object_ids(files, field)?;
        let placed = self.object_placements(files, map, &ids, field)?;
        self.on_without_cycles(files, &placed.on, field)?;
        self.resolved_objects(files, &placed, field)
    }

    /// Each object's index by id; ids and labels non-empty, ids unique.
    fn object_ids<'f>(
        &self,
        files: &'f [ObjectFile],
        field: &FieldPath,
    ) -> Result<ObjectIds<'f>, ScenarioError> {
        let mut ids = ObjectIds::new();
        for (i, file) in files.iter().enumerate() {
            let object_field = field.index(i);
            let id = self.not_empty(&file.id, &object_field.key("id"))?;
            self.not_empty(&file.label, &object_field.key("label"))?;
            if let Some(&first) = ids.get(id) {
                let kind = ScenarioErrorKind::DuplicateId {
                    id: id.to_owned(),
                    first,
                };
                return Err(self.error(&object_field.key("id"), kind));
            }
            ids.insert(id, i);
        }
        Ok(ids)
    }

    /// Each object's pose (inside the map; absent only for an object `on` another), shape, and
    /// resolved `seated_on` and `on` references.
    fn object_placements(
        &self,
        files: &[ObjectFile],
        map: &Aabb,
        ids: &ObjectIds<'_>,
        field: &FieldPath,
    ) -> Result<ObjectPlacements, ScenarioError> {
        let mut placed = ObjectPlacements {
            poses: Vec::with_capacity(files.len()),
            shapes: Vec::with_capacity(files.len()),
            seated_on: Vec::with_capacity(files.len()),
            on: Vec::with_capacity(files.len()),
        };
        for (i, file) in files.iter().enumerate() {
            let object_field = field.index(i);
            let pose = match &file.pose {
                Some(values) => {
                    let pose_field = object_field.key("pose");
                    let pose = self.pose(values, &pose_field)?;
                    self.inside_map(map, &pose.position, "object position", &pose_field)?;
                    Some(pose)
                }
                None if file.on.is_none() => {
                    return Err(self.error(&object_field, ScenarioErrorKind::MissingPose));
                }
                None => None,
            };
            let shape = match &file.shape {
                Some(shape) => Some(self.shape(shape, &object_field.key("shape"))?),
                None => None,
            };
            let chair = match &file.seated_on {
                Some(id) => {
                    let seated_field = object_field.key("seated_on");
                    let chair = self.reference(id, ids, &seated_field)?;
                    if chair == i {
                        let kind = ScenarioErrorKind::ReferenceCycle { id: id.clone() };
                        return Err(self.error(&seated_field, kind));
                    }
                    Some(chair)
                }
                None => None,
            };
            let support = match &file.on {
                Some(id) => Some(self.reference(id, ids, &object_field.key("on"))?),
                None => None,
            };
            placed.poses.push(pose);
            placed.shapes.push(shape);
            placed.seated_on.push(chair);
            placed.on.push(support);
        }
        Ok(placed)
    }

    /// No object rests on itself through a chain of `on`: a chain longer than the object count
    /// has come round to an object twice.
    fn on_without_cycles(
        &self,
        files: &[ObjectFile],
        on: &[Option<ObjectIndex>],
        field: &FieldPath,
    ) -> Result<(), ScenarioError> {
        for (i, file) in files.iter().enumerate() {
            let mut current = i;
            for _ in 0..files.len() {
                match on[current] {
                    Some(support) if support == i => {
                        let id = file.on.clone().unwrap_or_default();
                        let kind = ScenarioErrorKind::ReferenceCycle { id };
                        return Err(self.error(&field.index(i).key("on"), kind));
                    }
                    Some(support) => current = support,
                    None => break,
                }
            }
        }
        Ok(())
    }

    /// The objects, each without a pose of its own taking the pose at the end of its `on`
    /// chain.
    fn resolved_objects(
        &self,
        files: &[ObjectFile],
        placed: &ObjectPlacements,
        field: &FieldPath,
    ) -> Result<Vec<Object>, ScenarioError> {
        let mut objects = Vec::with_capacity(files.len());
        for (i, file) in files.iter().enumerate() {
            // Without cycles, every chain ends at an object with a pose (objects without one
            // stand `on` another, as checked above).
            let mut current = i;
            let pose = loop {
                match (placed.poses[current], placed.on[current]) {
                    (Some(pose), _) => break pose,
                    (None, Some(support)) => current = support,
                    (None, None) => {
                        return Err(self.error(&field.index(current), ScenarioErrorKind::MissingPose))
                    }
                }
            };
            objects.push(Object {
                id: file.id.clone(),
                label: file.label.clone(),
                pose,
                shape: placed.shapes[i],
                seated_on: placed.seated_on[i],
                on: placed.on[i],
                held_by: None,
                inside: None,
                removed: false,
            });
        }
        Ok(objects)
    }

    fn robot(
        &self,
        file: &RobotFile,
        map: &Aabb,
        ids: &ObjectIds<'_>,
        field: &FieldPath,
    ) -> Result<Robot, ScenarioError> {
        let footprint = self.shape(&file.footprint, &field.key("footprint"))?;
        let mut subsystems = BTreeSet::new();
        for (i, name) in file.subsystems.iter().enumerate() {
            let subsystem = Subsystem::from_name(name).ok_or_else(|| {
                let kind = ScenarioErrorKind::UnknownSubsystem { name: name.clone() };
                self.error(&field.key("subsystems").index(i), kind)
            })?;
            subsystems.insert(subsystem);
        }
        let actions = match &file.actions {
            Some(labels) => {
                let mut actions = BTreeSet::new();
                for (i, label) in labels.iter().enumerate() {
                    actions.insert(self.not_empty(label, &field.key("actions").index(i))?.to_owned());
                }
                Some(actions)
            }
            None => None,
        };
        let pose_field = field.key("pose");
        let pose = self.pose(&file.pose, &pose_field)?;
        self.inside_map(map, &pose.position, "robot position", &pose_field)?;
        let holding = match &file.holding {
            Some(id) => Some(self.reference(id, ids, &field.key("holding"))?),
            None => None,
        };
        Ok(Robot {
            footprint,
            subsystems,
            actions,
            pose,
            holding,
        })
    }

    fn task(
        &self,
        file: &TaskFile,
        map: &Aabb,
        ids: &ObjectIds<'_>,
        field: &FieldPath,
    ) -> Result<Task, ScenarioError> {
        let goal = match &file.goal {
            Some(values) => {
                let goal_field = field.key("goal");
                let goal = self.point(values, &goal_field)?;
                self.inside_map(map, &goal, "goal", &goal_field)?;
                Some(goal)
            }
            None => None,
        };
        let mut goal_scene = Vec::new();
        for (i, fact) in file.goal_scene.iter().flatten().enumerate() {
            let fact_field = field.key("goal_scene").index(i);
            for (j, part) in fact.0.iter().enumerate() {
                self.not_empty(part, &fact_field.index(j))?;
            }
            let [subject, relation, object] = fact.0.clone();
            goal_scene.push(GoalFact {
                subject,
                relation,
                object,
            });
        }
        let approach = match &file.approach {
            Some(approach) => Some(self.approach(approach, ids, &field.key("approach"))?),
            None => None,
        };
        if goal.is_none() && goal_scene.is_empty() && approach.is_none() {
            return Err(self.error(field, ScenarioErrorKind::EmptyTask));
        }
        let goal_tolerance = match file.goal_tolerance {
            Some(value) => self.in_range(value, (0.0, MAX_GOAL_TOLERANCE), &field.key("goal_tolerance"))?,
            None => DEFAULT_GOAL_TOLERANCE,
        };
        Ok(Task {
            goal,
            goal_tolerance,
            goal_scene,
            approach,
        })
    }

    fn approach(
        &self,
        file: &ApproachFile,
        ids: &ObjectIds<'_>,
        field: &FieldPath,
    ) -> Result<ApproachTask, ScenarioError> {
        let people_field = field.key("people");
        if file.people.is_empty() {
            return Err(self.error(&people_field, ScenarioErrorKind::Empty));
        }
        let people = file
            .people
            .iter()
            .enumerate()
            .map(|(i, id)| self.reference(id, ids, &people_field.index(i)))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(ApproachTask {
            people,
            voice_importance: self.in_unit_interval(file.voice_importance, &field.key("voice_importance"))?,
            reliability: self.in_unit_interval(file.reliability, &field.key("reliability"))?,
        })
    }

    fn knowledge(
        &self,
        knowledge: Option<&str>,
        field: &FieldPath,
    ) -> Result<KnowledgeChoice, ScenarioError> {
        Ok(match knowledge {
            None | Some("astron") => KnowledgeChoice::Astron,
            Some("wdag") => KnowledgeChoice::Wdag,
            Some(path) => {
                self.not_empty(path, field)?;
                let folder = self.origin.parent().unwrap_or(Path::new(""));
                KnowledgeChoice::File(folder.join(path))
            }
        })
    }

    /// Every goal-scene fact names a known relation and, on both ends, an object id, a label of
    /// some object, `robot` or one of the robot's subsystems. The action graph resolves the
    /// facts the same way ([`resolve_goal_facts`]); checking here places the error on the word.
    fn goal_scene_resolves(
        &self,
        world: &World,
        file: &TaskFile,
        field: &FieldPath,
    ) -> Result<(), ScenarioError> {
        let facts = file.goal_scene.as_deref().unwrap_or_default();
        match resolve_goal_facts(world) {
            Ok(_) => Ok(()),
            Err(ActionGraphBuildError::UnknownGoalRelation { index, relation }) => {
                let kind = ScenarioErrorKind::UnknownGoalRelation { relation };
                Err(self.error(&field.index(index).index(1), kind))
            }
            Err(ActionGraphBuildError::UnknownGoalName { index, name }) => {
                // The subject is resolved before the object, so the first part that carries the
                // name is the one rejected.
                let part = facts
                    .get(index)
                    .and_then(|fact| fact.0.iter().position(|word| *word == name))
                    .unwrap_or(0);
                let kind = ScenarioErrorKind::UnknownGoalName { name };
                Err(self.error(&field.index(index).index(part), kind))
            }
            // Resolving names returns no other error.
            Err(_) => Ok(()),
        }
    }

    /// The goal must not lie inside a wall or an object's shape (an object the robot holds
    /// travels with it and is no obstacle).
    fn goal_clear(&self, world: &World, field: &FieldPath) -> Result<(), ScenarioError> {
        let Some(goal) = world.task.goal else {
            return Ok(());
        };
        let held = world.robot.holding;
        let obstacles = world.obstacles(&world.initial_state(), |i| Some(i) == held);
        let blocker = obstacles
            .iter()
            .find(|o| o.distance_to_point(&goal) <= 0.0)
            .map(|o| o.key)
            .or_else(|| {
                world
                    .grid
                    .as_ref()?
                    .blocked_at(&goal)
                    .then_some(ObstacleKey::Grid)
            });
        match blocker {
            Some(key) => {
                let kind = ScenarioErrorKind::InsideObstacle {
                    point: [goal.x, goal.y],
                    obstacle: world.obstacle_name(key),
                };
                Err(self.error(field, kind))
            }
            None => Ok(()),
        }
    }

    /// The robot's footprint disc at its start must stay inside the map and off every obstacle
    /// except the object it holds. Touching counts as clear, as in
    /// [`CollisionWorld::point_free`](crate::geometry::CollisionWorld::point_free).
    fn footprint_clear(&self, world: &World, field: &FieldPath) -> Result<(), ScenarioError> {
        let radius = world.robot.radius();
        let position = world.robot.pose.position;
        let held = world.robot.holding;
        let collision_world = crate::geometry::CollisionWorld::new(
            world.map,
            world.obstacles(&world.initial_state(), |i| Some(i) == held),
        );
        let blocker = if collision_world.border_clearance(&position) < radius {
            Some(ObstacleKey::Border)
        } else {
            collision_world
                .obstacles
                .iter()
                .find(|o| o.distance_to_point(&position) < radius)
                .map(|o| o.key)
                .or_else(|| (world.grid.as_ref()?.clearance(&position) < radius).then_some(ObstacleKey::Grid))
        };
        match blocker {
            Some(key) => {
                let kind = ScenarioErrorKind::FootprintCollides {
                    radius,
                    obstacle: world.obstacle_name(key),
                };
                Err(self.error(field, kind))
            }
            None => Ok(()),
        }
    }
}
