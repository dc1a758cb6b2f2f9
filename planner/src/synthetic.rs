//! Generated cafés for scaling benchmarks and property tests: a grid of tables, each with two
//! chairs (about half of them taken by seated customers), some customers standing in the aisles.
//!
//! Generation is deterministic in the seed (a xorshift generator; no global randomness).

use std::collections::BTreeSet;

use crate::geometry::{Aabb, Point, Pose, Shape};
use crate::world::{KnowledgeChoice, Object, Robot, Subsystem, Task, World};

/// Grid pitch between table centres, metres (x, y).
const PITCH: (f64, f64) = (2.3, 1.9);
/// Border margin to the first table centre, metres.
const MARGIN: f64 = 1.3;

/// What to generate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CafeSpec {
    /// Number of tables.
    pub tables: usize,
    /// Generator seed.
    pub seed: u64,
    /// Whether the robot has a speaker and a manipulator (otherwise navigation only, and the
    /// scene has no standing people).
    pub interactive: bool,
}

struct XorShift(u64);

impl XorShift {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    /// Uniform in [-1, 1).
    fn symmetric(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
    fn chance(&mut self, probability: f64) -> bool {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64 <= probability
    }
}

/// A café of `spec.tables` tables; the robot starts in the lower-left corner, the goal is in the
/// upper-right one.
pub fn cafe(spec: &CafeSpec) -> World {
    let mut random = XorShift(spec.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1);
    let columns = ((spec.tables as f64 * 1.3).sqrt().ceil() as usize).max(1);
    let rows = spec.tables.div_ceil(columns).max(1);
    let max = Point::new(
        2.0 * MARGIN + (columns - 1) as f64 * PITCH.0,
        2.0 * MARGIN + (rows - 1) as f64 * PITCH.1,
    );
    let mut objects = Vec::new();
    for table in 0..spec.tables {
        let (column, row) = (table % columns, table / columns);
        let centre = Point::new(
            MARGIN + column as f64 * PITCH.0 + 0.1 * random.symmetric(),
            MARGIN + row as f64 * PITCH.1 + 0.1 * random.symmetric(),
        );
        let yaw = 0.15 * random.symmetric();
        let table_index = objects.len();
        objects.push(Object {
            id: format!("table{}", table + 1),
            label: "table".to_owned(),
            pose: Pose {
                position: centre,
                yaw,
            },
            shape: Some(Shape::Rect {
                length: 0.8,
                width: 0.8,
            }),
            seated_on: None,
            on: None,
            held_by: None,
            inside: None,
            removed: false,
        });
        for (side, offset) in [(0, -0.62), (1, 0.62)] {
            let chair = objects.len();
            let position = centre + nalgebra::Vector2::new(offset * yaw.cos(), offset * yaw.sin());
            let facing = if side == 0 {
                yaw
            } else {
                yaw + std::f64::consts::PI
            };
            objects.push(Object {
                id: format!("chair{}", 2 * table + side + 1),
                label: "chair".to_owned(),
                pose: Pose {
                    position,
                    yaw: facing,
                },
                shape: Some(Shape::Rect {
                    length: 0.42,
                    width: 0.42,
                }),
                seated_on: None,
                on: None,
                held_by: None,
                inside: None,
                removed: false,
            });
            if random.chance(0.5) {
                objects.push(Object {
                    id: format!("customer{}", 2 * table + side + 1),
                    label: "person".to_owned(),
                    pose: Pose {
                        position,
                        yaw: facing,
                    },
                    shape: Some(Shape::Circle { radius: 0.22 }),
                    seated_on: Some(chair),
                    on: None,
                    held_by: None,
                    inside: None,
                    removed: false,
                });
            }
        }
        if random.chance(0.3) {
            objects.push(Object {
                id: format!("bottle{}", table + 1),
                label: "bottle".to_owned(),
                pose: objects[table_index].pose,
                shape: None,
                seated_on: None,
                on: Some(table_index),
                held_by: None,
                inside: None,
                removed: false,
            });
        }
        // A standing customer in the aisle above the table, now and then.
        if spec.interactive && row + 1 < rows && random.chance(0.25) {
            objects.push(Object {
                id: format!("standing{}", table + 1),
                label: "person".to_owned(),
                pose: Pose {
                    position: centre + nalgebra::Vector2::new(0.3 * random.symmetric(), 0.5 * PITCH.1),
                    yaw: 0.0,
                },
                shape: Some(Shape::Circle { radius: 0.25 }),
                seated_on: None,
                on: None,
                held_by: None,
                inside: None,
                removed: false,
            });
        }
    }
    let subsystems: BTreeSet<Subsystem> = if spec.interactive {
        [Subsystem::MobileBase, Subsystem::Speaker, Subsystem::Manipulator].into()
    } else {
        [Subsystem::MobileBase].into()
    };
    World {
        name: format!("synthetic-cafe-{}-tables", spec.tables),
        map: Aabb {
            min: Point::new(0.0, 0.0),
            max,
        },
        grid: None,
        walls: Vec::new(),
        objects,
        robot: Robot {
            footprint: Shape::Circle { radius: 0.22 },
            subsystems,
            actions: None,
            pose: Pose::new(0.35, 0.35, 0.0),
            holding: None,
        },
        task: Task {
            goal: Some(Point::new(max.x - 0.35, max.y - 0.35)),
            ..Task::default()
        },
        knowledge: KnowledgeChoice::Astron,
    }
}

/// A café for the WDAG with `movable` free chairs (two per table, both pushable), a robot with a
/// manipulator holding nothing, and a goal in the far corner: 2^movable reachable world states.
pub fn wdag_cafe(movable: usize, seed: u64) -> World {
    let mut world = cafe(&CafeSpec {
        tables: movable.div_ceil(2).max(1),
        seed,
        interactive: false,
    });
    // Free every chair (no seated customers, no bottles), and keep exactly `movable` chairs.
    world.objects.retain(|o| o.label == "table" || o.label == "chair");
    let mut chairs = 0;
    world.objects.retain(|o| {
        if o.label != "chair" {
            return true;
        }
        chairs += 1;
        chairs <= movable
    });
    world.name = format!("synthetic-wdag-cafe-{movable}-movable");
    world.robot.subsystems = [Subsystem::MobileBase, Subsystem::Manipulator].into();
    world.knowledge = KnowledgeChoice::Wdag;
    world
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn generated_cafe_has_requested_tables_and_free_start_and_goal() {
        for tables in [1, 5, 20, 80] {
            let world = cafe(&CafeSpec {
                tables,
                seed: 7,
                interactive: true,
            });
            assert_eq!(
                world.objects.iter().filter(|o| o.label == "table").count(),
                tables
            );
            let collision = world.collision_world(&world.initial_state());
            let radius = world.robot.radius();
            assert!(collision.point_free(&world.robot.pose.position, radius));
            assert!(collision.point_free(&world.task.goal.unwrap(), radius));
        }
    }

    #[test]
    fn wdag_cafe_has_requested_movable_chairs() {
        for movable in [4, 7, 16] {
            let world = wdag_cafe(movable, 1);
            assert_eq!(
                world.objects.iter().filter(|o| o.label == "chair").count(),
                movable
            );
            assert!(world
                .objects
                .iter()
                .all(|o| o.label != "person" && o.label != "bottle"));
        }
    }

    #[test]
    fn same_seed_gives_same_cafe() {
        let spec = CafeSpec {
            tables: 20,
            seed: 3,
            interactive: true,
        };
        assert_eq!(cafe(&spec), cafe(&spec));
        assert_ne!(cafe(&spec), cafe(&CafeSpec { seed: 4, ..spec }));
    }
}
