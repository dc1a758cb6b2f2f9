//! A generated café with people to approach, shared by the MPF benchmark, the tick-histogram
//! example and the no-allocation test (included with `#[path]`; not a target of its own).
#![allow(dead_code)]

use planner::geometry::Point;
use planner::mpf::approach::{offline_people, ApproachParams, ApproachPlanner};
use planner::mpf::field::PersonEstimate;
use planner::mpf::sensing::SensingModel;
use planner::synthetic::{cafe, CafeSpec};
use planner::world::{ApproachTask, World};

/// A café, a planner for it, the people to approach and the robot's start.
pub struct Scene {
    /// The world.
    pub world: World,
    /// The planner over the world's initial state.
    pub planner: ApproachPlanner,
    /// The people, with reliability 0.8.
    pub people: Vec<PersonEstimate>,
    /// The robot's start (the café's lower-left corner).
    pub robot: Point,
}

/// A café of `tables` tables; the `people` seated customers furthest into the café (highest
/// object index) are the ones to approach, so the path crosses the café.
pub fn cafe_scene(tables: usize, people: usize) -> Scene {
    let mut world = cafe(&CafeSpec {
        tables,
        seed: 1,
        interactive: false,
    });
    let mut seated: Vec<usize> = (0..world.objects.len())
        .filter(|&i| world.objects[i].label == "person" && world.objects[i].seated_on.is_some())
        .collect();
    seated.reverse();
    seated.truncate(people);
    world.task.approach = Some(ApproachTask {
        people: seated,
        voice_importance: 0.9,
        reliability: 0.8,
    });
    let state = world.initial_state();
    let planner =
        ApproachPlanner::for_world(&world, &state, ApproachParams::default(), SensingModel::default())
            .expect("a café has a grid");
    let people = offline_people(&world, &state);
    let robot = world.robot.pose.position;
    Scene {
        world,
        planner,
        people,
        robot,
    }
}

/// Reliabilities that change every tick: person i at tick t has 0.5 + 0.45·sin(0.07·t + i).
pub fn vary_reliabilities(people: &mut [PersonEstimate], tick: usize) {
    for (i, person) in people.iter_mut().enumerate() {
        person.reliability = 0.5 + 0.45 * (0.07 * tick as f64 + i as f64).sin();
    }
}
