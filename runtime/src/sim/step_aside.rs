//! Where a simulated person goes when asked to let the robot through: a free place near them,
//! clear of the robot's way and of every obstacle, instead of vanishing from the world.
//!
//! The robot asks from its action position `at` and then drives on through where the person
//! stood, so its way is taken as the corridor from `at` through the person's position and
//! [`CORRIDOR_BEYOND`] further on. Candidates lie to either side of that line (perpendicular
//! first, then turned by up to 75° towards and away from the robot), at [`STEP_DISTANCES`] from
//! the person; the side tried first is drawn from the seeded generator, the rest of the order is
//! fixed, so a seed gives the same place every run. A candidate is taken when the person's disc
//! (plus [`STEP_CLEARANCE`]) is inside the map, clear of every obstacle of the world (the person
//! excluded) and clear of the corridor by the robot's and the person's radius plus the same
//! margin.

use planner::geometry::{CollisionWorld, Point, Pose, Vector};
use planner::world::{ObjectIndex, World, WorldState};

use super::noise::XorShift64Star;

/// How far beyond the person the robot's way is kept clear, metres.
pub const CORRIDOR_BEYOND: f64 = 3.0;
/// Distances from the person's position that are tried, nearest first, metres.
pub const STEP_DISTANCES: [f64; 6] = [0.7, 0.9, 1.1, 1.4, 1.7, 2.0];
/// Free margin around the person at the new place, metres.
pub const STEP_CLEARANCE: f64 = 0.1;
/// Turns away from the perpendicular that are tried, degrees, in order.
const TURNS_DEG: [f64; 11] = [
    0.0, 15.0, -15.0, 30.0, -30.0, 45.0, -45.0, 60.0, -60.0, 75.0, -75.0,
];

/// The free place person `person` of `world` (in `state`, where it still stands) steps aside
/// to when the robot at `at` asks to pass; `None` when there is none within reach. Facing the
/// way the robot goes.
pub fn step_aside_place(
    world: &World,
    state: &WorldState,
    person: ObjectIndex,
    at: Point,
    random: &mut XorShift64Star,
) -> Option<Pose> {
    let pose = world.placed_pose(person, state)?;
    let here = pose.position;
    let radius = world.objects[person].shape.map_or(0.25, |s| s.circumradius());
    let towards = here - at;
    let direction = if towards.norm() > 1e-6 {
        towards / towards.norm()
    } else {
        Vector::new(pose.yaw.cos(), pose.yaw.sin())
    };
    let corridor_end = here + direction * CORRIDOR_BEYOND;
    let corridor_clearance = world.robot.radius() + radius + STEP_CLEARANCE;
    let collisions = CollisionWorld::new(world.map, world.obstacles(state, |object| object == person));
    let first_side = if random.next_unit() < 0.5 { 1.0 } else { -1.0 };
    for distance in STEP_DISTANCES {
        for side in [first_side, -first_side] {
            for turn in TURNS_DEG {
                let angle = side * (90.0 + turn).to_radians();
                let (sin, cos) = angle.sin_cos();
                let offset = Vector::new(
                    cos * direction.x - sin * direction.y,
                    sin * direction.x + cos * direction.y,
                );
                let candidate = here + offset * distance;
                if segment_distance(candidate, at, corridor_end) < corridor_clearance {
                    continue;
                }
                // Clear of the map border too.
                if !collisions.point_free(&candidate, radius + STEP_CLEARANCE) {
                    continue;
                }
                return Some(Pose {
                    position: candidate,
                    yaw: direction.y.atan2(direction.x),
                });
            }
        }
    }
    None
}

/// Distance from `point` to the segment `from`–`to`.
fn segment_distance(point: Point, from: Point, to: Point) -> f64 {
    let along = to - from;
    let length_squared = along.norm_squared();
    let t = if length_squared > 0.0 {
        ((point - from).dot(&along) / length_squared).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (point - (from + along * t)).norm()
}
