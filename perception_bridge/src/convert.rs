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
use planner::world::{Object, Placement, World, WorldState};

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
/// objects; the robot's `holding` comes from the object marked held by the robot (none: empty
/// hands). Objects keep frame order, so the same frame gives the same world.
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
        let (mut seated_on, mut on) = (None, None);
        match object.relation {
            relation_kind::SEATED_ON => seated_on = Some(resolve()?),
            relation_kind::ON => on = Some(resolve()?),
            relation_kind::HELD_BY_ROBOT => world.robot.holding = Some(index),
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
        });
    }
    Ok(world)
}

/// `world` in `state` as a semantic map: removed objects are left out (they are out of the
/// way, as a person who stepped aside); moved ones are at their placed pose; carried ones have
/// no pose of their own (the robot's, or the holder's, is used).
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
    let name = |text: &str| WireName::new(text).ok_or_else(|| ConvertError::NameTooLong(text.to_string()));
    let mut count = 0;
    for (index, object) in world.objects.iter().enumerate() {
        let placement = state.placements[index];
        if placement == Placement::Removed {
            continue;
        }
        if count == MAX_OBJECTS {
            return Err(ConvertError::TooManyObjects(world.objects.len()));
        }
        let pose = world.placed_pose(index, state).unwrap_or(object.pose);
        let (relation, target) = match placement {
            Placement::In(chair) if object.seated_on == Some(chair) => {
                (relation_kind::SEATED_ON, Some(chair))
            }
            Placement::On(support) => (relation_kind::ON, Some(support)),
            Placement::HeldBy(person) => (relation_kind::HELD_BY, Some(person)),
            Placement::HeldByRobot => (relation_kind::HELD_BY_ROBOT, None),
            _ => (relation_kind::NONE, None),
        };
        let carried = matches!(placement, Placement::HeldBy(_) | Placement::HeldByRobot);
        let (kind, dimensions) = match object.shape {
            Some(Shape::Circle { radius }) if !carried => (shape_kind::CIRCLE, [radius, 0.0]),
            Some(Shape::Rect { length, width }) if !carried => (shape_kind::RECT, [length, width]),
            _ => (shape_kind::NONE, [0.0, 0.0]),
        };
        frame.objects[count] = ObjectWire {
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
        count += 1;
    }
    frame.count = count as u32;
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
    fn removed_objects_leave_the_map_and_relations_to_them_are_errors() {
        let world = exp2();
        let mut state = world.initial_state();
        let person = world.objects.iter().position(|o| o.label == "person").unwrap();
        state.placements[person] = Placement::Removed;
        let frame = objects_frame(&world, &state, Header::default(), 2).unwrap();
        let back = world_with_objects(&world, frame.validated().unwrap()).unwrap();
        assert_eq!(back.objects.len(), world.objects.len() - 1);
        assert!(back.object_index(&world.objects[person].id).is_none());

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
}
