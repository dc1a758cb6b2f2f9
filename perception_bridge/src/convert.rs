//! Conversions between wire types and planner types.
//!
//! - [`world_with_objects`]: the runtime's world snapshot — the scenario's map, walls, robot
//!   and task with the objects perception currently reports;
//! - [`objects_frame`]: the other way, a world in one of its states as the semantic map a
//!   mapping process would publish (the simulator uses it);
//! - [`person_observation`]: one recognised person as the tracker's observation.
//!
//! Every conversion validates first: a wire value that is not finite, a name that is not
//! UTF-8, or a relation to an object the frame does not contain gives a [`ConvertError`]
//! naming the field, never a panic.

use core::fmt;

use planner::geometry::{Pose, Shape};
use planner::world::{Object, ObjectIndex, Placement, World, WorldState};

use crate::tracking::{Joint, PersonObservation, JOINT_COUNT};
use crate::wire::{
    relation_kind, shape_kind, Header, ObjectWire, ObjectsFrame, PersonWire, WireError, WireName, MAX_OBJECTS,
};

/// Why wire data could not become planner data, or the other way.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ConvertError {
    /// The payload itself is malformed.
    Wire(WireError),
    /// An object relates to an id the frame does not contain.
    UnknownRelationTarget {
        /// The object's id.
        object: String,
        /// The id it names.
        target: String,
    },
    /// Two objects have the same id.
    DuplicateId(String),
    /// The world has more objects than a frame holds.
    TooManyObjects(usize),
    /// An id or label does not fit a wire name.
    NameTooLong(String),
}

impl fmt::Display for ConvertError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ConvertError::Wire(error) => write!(f, "{error}"),
            ConvertError::UnknownRelationTarget { object, target } => {
                write!(
                    f,
                    "objects.relation_target: {object} relates to unknown object {target:?}"
                )
            }
            ConvertError::DuplicateId(id) => write!(f, "objects.id: {id:?} appears twice"),
            ConvertError::TooManyObjects(count) => {
                write!(
                    f,
                    "objects.count: {count} objects exceed the capacity {MAX_OBJECTS}"
                )
            }
            ConvertError::NameTooLong(name) => write!(f, "objects.id: {name:?} is too long for the wire"),
        }
    }
}

impl std::error::Error for ConvertError {}

impl From<WireError> for ConvertError {
    fn from(error: WireError) -> Self {
        ConvertError::Wire(error)
    }
}

/// The scenario's map, walls, robot and task, with `objects` in place of the scenario's
/// objects, each in the placement its relation gives ([`relation_kind`]: seated on, on, in,
/// held by a person, held by the robot, removed, free); the robot's `holding` comes from the
/// object marked held by the robot (none: empty hands). Objects keep frame order, so the same
/// frame gives the same world, and the world's [`World::initial_state`] is the perceived
/// state: [`objects_frame`] of it gives the frame back.
pub fn world_with_objects(template: &World, objects: &[ObjectWire]) -> Result<World, ConvertError> {
    let mut ids: Vec<&str> = Vec::with_capacity(objects.len());
    for object in objects {
        object.validate()?;
        let id = object.id.validated("objects.id")?;
        if ids.contains(&id) {
            return Err(ConvertError::DuplicateId(id.to_string()));
        }
        ids.push(id);
    }
    let mut world = World {
        objects: Vec::with_capacity(objects.len()),
        ..template.clone()
    };
    world.robot.holding = None;
    for (index, object) in objects.iter().enumerate() {
        let id = ids[index];
        let target = object.relation_target.validated("objects.relation_target")?;
        let resolve = || {
            ids.iter()
                .position(|&other| other == target)
                .ok_or_else(|| ConvertError::UnknownRelationTarget {
                    object: id.to_string(),
                    target: target.to_string(),
                })
        };
        let (mut seated_on, mut on, mut held_by, mut inside, mut removed) = (None, None, None, None, false);
        match object.relation {
            relation_kind::SEATED_ON => seated_on = Some(resolve()?),
            relation_kind::ON => on = Some(resolve()?),
            relation_kind::HELD_BY => held_by = Some(resolve()?),
            relation_kind::IN => inside = Some(resolve()?),
            relation_kind::HELD_BY_ROBOT => world.robot.holding = Some(index),
            relation_kind::REMOVED => removed = true,
            _ => {}
        }
        let shape = match object.shape_kind {
            shape_kind::CIRCLE => Some(Shape::Circle {
                radius: object.dimensions[0],
            }),
            shape_kind::RECT => Some(Shape::Rect {
                length: object.dimensions[0],
                width: object.dimensions[1],
            }),
            _ => None,
        };
        world.objects.push(Object {
            id: id.to_string(),
            label: object.label.validated("objects.label")?.to_string(),
            pose: Pose::new(object.pose[0], object.pose[1], object.pose[2]),
            shape,
            seated_on,
            on,
            held_by,
            inside,
            removed,
        });
    }
    Ok(world)
}

/// The wire relation of `placement` for object `object` of `world`: its [`relation_kind`]
/// code and the related object, if the relation names one. `In` a person's own chair is
/// `SEATED_ON`, any other `In` is `IN`.
pub fn placement_relation(
    world: &World,
    object: ObjectIndex,
    placement: Placement,
) -> (u8, Option<ObjectIndex>) {
    match placement {
        Placement::Free => (relation_kind::NONE, None),
        Placement::Removed => (relation_kind::REMOVED, None),
        Placement::In(chair) if world.objects[object].seated_on == Some(chair) => {
            (relation_kind::SEATED_ON, Some(chair))
        }
        Placement::In(container) => (relation_kind::IN, Some(container)),
        Placement::On(support) => (relation_kind::ON, Some(support)),
        Placement::HeldBy(person) => (relation_kind::HELD_BY, Some(person)),
        Placement::HeldByRobot => (relation_kind::HELD_BY_ROBOT, None),
    }
}

/// `world` in `state` as a semantic map, one entry per object in world order: each at its
/// placed pose ([`World::placed_pose`]) with its relation ([`placement_relation`]); objects
/// without a pose of their own in `state` (carried, removed) keep their scenario pose, which
/// for a removed one is where it was last seen. Nothing is lost: [`world_with_objects`] of
/// the frame is a world whose initial state is `state` with the same placed poses.
pub fn objects_frame(
    world: &World,
    state: &WorldState,
    header: Header,
    revision: u64,
) -> Result<ObjectsFrame, ConvertError> {
    let mut frame = ObjectsFrame {
        header,
        revision,
        ..ObjectsFrame::default()
    };
    if world.objects.len() > MAX_OBJECTS {
        return Err(ConvertError::TooManyObjects(world.objects.len()));
    }
    let name = |text: &str| WireName::new(text).ok_or_else(|| ConvertError::NameTooLong(text.to_string()));
    for (index, object) in world.objects.iter().enumerate() {
        let placement = state.placements[index];
        let pose = world.placed_pose(index, state).unwrap_or(object.pose);
        let (relation, target) = placement_relation(world, index, placement);
        let (kind, dimensions) = match object.shape {
            Some(Shape::Circle { radius }) => (shape_kind::CIRCLE, [radius, 0.0]),
            Some(Shape::Rect { length, width }) => (shape_kind::RECT, [length, width]),
            None => (shape_kind::NONE, [0.0, 0.0]),
        };
        frame.objects[index] = ObjectWire {
            id: name(&object.id)?,
            label: name(&object.label)?,
            pose: [pose.position.x, pose.position.y, pose.yaw],
            shape_kind: kind,
            relation,
            reserved: [0; 6],
            dimensions,
            relation_target: match target {
                Some(target) => name(&world.objects[target].id)?,
                None => WireName::EMPTY,
            },
        };
    }
    frame.count = world.objects.len() as u32;
    Ok(frame)
}

/// One recognised person as the tracker's observation at `stamp_ns`; the numbers must have
/// been validated ([`crate::wire::PersonsFrame::validated`]).
pub fn person_observation(person: &PersonWire, stamp_ns: u64) -> PersonObservation {
    let mut joints = [Joint::default(); JOINT_COUNT];
    for (joint, wire) in joints.iter_mut().zip(&person.joints) {
        *joint = Joint {
            position_map: wire.position_map.map(f64::from),
            confidence: f64::from(wire.confidence),
        };
    }
    PersonObservation { stamp_ns, joints }
}

#[cfg(test)]
mod tests {
    use super::*;
    use planner::scenario::load_scenario;

    fn exp2() -> World {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../fixtures/scenarios/astron-exp2.json"
        );
        load_scenario(std::path::Path::new(path)).unwrap()
    }

    #[test]
    fn a_world_survives_the_round_trip_through_the_wire() {
        let world = exp2();
        let frame = objects_frame(&world, &world.initial_state(), Header::default(), 1).unwrap();
        let back = world_with_objects(&world, frame.validated().unwrap()).unwrap();
        assert_eq!(back, world);
    }

    #[test]
    fn removed_objects_stay_in_the_map_marked_removed_and_bad_relations_are_errors() {
        let world = exp2();
        let mut state = world.initial_state();
        let person = world.objects.iter().position(|o| o.label == "person").unwrap();
        state.placements[person] = Placement::Removed;
        let frame = objects_frame(&world, &state, Header::default(), 2).unwrap();
        assert_eq!(
            frame.validated().unwrap()[person].relation,
            relation_kind::REMOVED
        );
        let back = world_with_objects(&world, frame.validated().unwrap()).unwrap();
        assert_eq!(back.objects.len(), world.objects.len());
        assert!(back.objects[person].removed);
        assert!(!back.is_obstacle(person, &back.initial_state()));

        let mut objects = frame.validated().unwrap().to_vec();
        objects[0].relation = relation_kind::ON;
        objects[0].relation_target = WireName::new("nowhere").unwrap();
        assert!(matches!(
            world_with_objects(&world, &objects),
            Err(ConvertError::UnknownRelationTarget { .. })
        ));
        objects[0] = objects[1];
        assert!(matches!(
            world_with_objects(&world, &objects),
            Err(ConvertError::DuplicateId(_))
        ));
    }

    /// Most world states visited per fixture (breadth first); a fixture with more (the
    /// 200-chair café has 2^200) is checked on its first ones.
    const STATES_PER_FIXTURE: usize = 300;

    fn knowledge_of(world: &World) -> planner::knowledge::Knowledge {
        use planner::knowledge::{load_knowledge, Knowledge};
        use planner::world::KnowledgeChoice;
        match &world.knowledge {
            KnowledgeChoice::Astron => Knowledge::astron(),
            KnowledgeChoice::Wdag => Knowledge::wdag(),
            KnowledgeChoice::File(path) => load_knowledge(path).unwrap(),
        }
    }

    /// Every world state the knowledge reaches from each bundled scenario (breadth first, up to
    /// [`STATES_PER_FIXTURE`]), as a frame and back: the perceived world starts in that state,
    /// every object at the same placed pose, its scene graph and action instances are the
    /// scenario's in that state, and its own frame is the same frame.
    #[test]
    fn every_state_the_knowledge_reaches_survives_the_objects_frame() {
        use planner::scene::SceneGraph;
        use std::collections::{BTreeSet, VecDeque};
        let folder = concat!(env!("CARGO_MANIFEST_DIR"), "/../fixtures/scenarios");
        let mut paths: Vec<_> = std::fs::read_dir(folder)
            .unwrap()
            .map(|entry| entry.unwrap().path())
            .filter(|path| path.extension().is_some_and(|e| e == "json"))
            .collect();
        paths.sort();
        assert!(paths.len() >= 20, "the bundled scenarios are found");
        let mut placements_seen = BTreeSet::new();
        let mut total = 0;
        for path in paths {
            let world = load_scenario(&path).unwrap();
            if world.objects.len() > MAX_OBJECTS {
                // Too big for the wire, and said so (the 200-chair café).
                let error = objects_frame(&world, &world.initial_state(), Header::default(), 1);
                assert!(matches!(error, Err(ConvertError::TooManyObjects(_))));
                continue;
            }
            let knowledge = knowledge_of(&world);
            let mut seen = BTreeSet::from([world.initial_state()]);
            let mut queue = VecDeque::from([world.initial_state()]);
            let mut visited = 0;
            while let Some(state) = queue.pop_front() {
                visited += 1;
                let name = &world.name;
                let frame = objects_frame(&world, &state, Header::default(), 1).unwrap();
                let back = world_with_objects(&world, frame.validated().unwrap()).unwrap();
                let perceived = back.initial_state();
                assert_eq!(perceived, state, "{name}: the perceived state");
                for object in 0..world.objects.len() {
                    assert_eq!(
                        back.placed_pose(object, &perceived),
                        world.placed_pose(object, &state),
                        "{name}: the pose of {}",
                        world.objects[object].id
                    );
                    placements_seen.insert(placement_relation(&world, object, state.placements[object]).0);
                }
                assert_eq!(
                    SceneGraph::new(&back, &perceived),
                    SceneGraph::new(&world, &state),
                    "{name}: the scene graph"
                );
                assert_eq!(
                    knowledge.instances(&back, &perceived),
                    knowledge.instances(&world, &state),
                    "{name}: the actions"
                );
                let again = objects_frame(&back, &perceived, Header::default(), 1).unwrap();
                assert_eq!(
                    again.validated().unwrap(),
                    frame.validated().unwrap(),
                    "{name}: the frame"
                );
                for instance in knowledge.instances(&world, &state) {
                    let (next, _) = knowledge.apply(&instance, &state);
                    if seen.len() < STATES_PER_FIXTURE && seen.insert(next.clone()) {
                        queue.push_back(next);
                    }
                }
            }
            total += visited;
        }
        // 222 states over the 22 fixtures when this was written (wdag-exp1: 64, mpf-4.6: 35).
        assert!(total >= 200, "{total} states checked");
        // Free, seated on, on, held by a person, held by the robot, in, removed: every
        // relation occurs.
        assert_eq!(
            placements_seen.into_iter().collect::<Vec<_>>(),
            (relation_kind::NONE..=relation_kind::MAX).collect::<Vec<_>>(),
            "every relation is covered"
        );
    }
}
