//! The simulated scene: what the sensors see — the scenario's walls and objects plus obstacles
//! the planner does not know, some of which appear or move during a run; laser ray casting and
//! clearance against it. Shapes stay [`planner::geometry::Shape`]; positions are
//! [`controllers::math`] types ([`crate::poses`] converts).

use controllers::math::{Pose2, Vec2};
use std::sync::Arc;

use planner::geometry::{Shape, Vector};
use planner::occupancy::OccupancyGrid;
use planner::world::World;

use crate::poses;

/// When an obstacle exists and how it moves: present from `appears_at` (inclusive) to
/// `vanishes_at` (exclusive), moving at `velocity` between `moving_from` and `moving_until`
/// and standing still before and after.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    /// Time it appears, seconds.
    pub appears_at: f64,
    /// Time it vanishes, seconds (∞: never).
    pub vanishes_at: f64,
    /// Velocity while moving, m/s, map frame.
    pub velocity: Vec2,
    /// Start of the movement, seconds.
    pub moving_from: f64,
    /// End of the movement, seconds.
    pub moving_until: f64,
}

impl Motion {
    /// Always there, never moving.
    pub const STATIC: Motion = Motion {
        appears_at: f64::NEG_INFINITY,
        vanishes_at: f64::INFINITY,
        velocity: Vec2::ZERO,
        moving_from: 0.0,
        moving_until: 0.0,
    };
}

/// One obstacle of the simulated world.
#[derive(Debug, Clone, PartialEq)]
pub struct SimObstacle {
    /// Name, for reports (`table1`, `wall 0`, `u-bottom`).
    pub name: String,
    /// Outline.
    pub shape: Shape,
    /// Pose at time 0 (or when its movement starts), map frame.
    pub pose: Pose2,
    /// True when the planner knows it (it is in the scenario).
    pub known: bool,
    /// Presence and movement.
    pub motion: Motion,
}

impl SimObstacle {
    /// True when the obstacle exists at `time`.
    pub fn present(&self, time: f64) -> bool {
        time >= self.motion.appears_at && time < self.motion.vanishes_at
    }

    /// Pose at `time`.
    pub fn pose_at(&self, time: f64) -> Pose2 {
        let motion = &self.motion;
        let moved = (time.clamp(motion.moving_from, motion.moving_until.max(motion.moving_from))
            - motion.moving_from)
            .max(0.0);
        Pose2 {
            position: self.pose.position + motion.velocity * moved,
            yaw: self.pose.yaw,
        }
    }

    /// Distance from `point` to the outline at `time`; 0 inside.
    pub fn distance_at(&self, time: f64, point: Vec2) -> f64 {
        let pose = poses::planner_pose(self.pose_at(time));
        self.shape.distance_at(&pose, &poses::point(point))
    }

    /// Distance along the ray from `origin` in unit `direction` to the outline at `time`, up to
    /// `max_range`; 0 when the origin is inside.
    pub fn cast_at(&self, time: f64, origin: Vec2, direction: Vec2, max_range: f64) -> Option<f64> {
        let pose = poses::planner_pose(self.pose_at(time));
        let direction = Vector::new(direction.x, direction.y);
        self.shape
            .cast_ray_at(&pose, &poses::point(origin), &direction, max_range)
    }
}

/// The map rectangle (its border is a wall) and every obstacle in it.
#[derive(Debug, Clone, PartialEq)]
pub struct SimScene {
    /// Lower corner of the map, metres.
    pub map_min: Vec2,
    /// Upper corner of the map, metres.
    pub map_max: Vec2,
    /// Walls, objects and unknown obstacles.
    pub obstacles: Vec<SimObstacle>,
    /// The scenario's occupancy grid, if its map is one: the laser sees its blocked cells (the
    /// planner's rule: occupied and unknown ones) as the simulated world's static walls.
    pub grid: Option<Arc<OccupancyGrid>>,
}

impl SimScene {
    /// The world's map, walls and objects with a shape where its initial state has them, all
    /// known and static.
    pub fn from_world(world: &World) -> Self {
        let mut obstacles = Vec::new();
        for (index, wall) in world.walls.iter().enumerate() {
            let (shape, pose) = wall.as_rect();
            obstacles.push(SimObstacle {
                name: format!("wall {index}"),
                shape,
                pose: poses::pose2(&pose),
                known: true,
                motion: Motion::STATIC,
            });
        }
        let state = world.initial_state();
        for (index, object) in world.objects.iter().enumerate() {
            // Where the world's state has it: a removed or carried object is no obstacle.
            if let (Some(shape), Some(pose)) = (object.shape, world.placed_pose(index, &state)) {
                obstacles.push(SimObstacle {
                    name: object.id.clone(),
                    shape,
                    pose: poses::pose2(&pose),
                    known: true,
                    motion: Motion::STATIC,
                });
            }
        }
        Self {
            map_min: poses::vec2(world.map.min),
            map_max: poses::vec2(world.map.max),
            obstacles,
            grid: world.grid.clone(),
        }
    }

    /// Removes the obstacle named `name`; true when there was one.
    pub fn remove(&mut self, name: &str) -> bool {
        let before = self.obstacles.len();
        self.obstacles.retain(|o| o.name != name);
        self.obstacles.len() != before
    }

    /// Distance from `point` to the map border (0 outside the map).
    pub fn border_distance(&self, point: Vec2) -> f64 {
        let dx = (point.x - self.map_min.x).min(self.map_max.x - point.x);
        let dy = (point.y - self.map_min.y).min(self.map_max.y - point.y);
        dx.min(dy).max(0.0)
    }

    /// Distance from `point` to the nearest obstacle outline or the border at `time`, and the
    /// name of what is nearest (`None` for the border).
    pub fn nearest_at(&self, time: f64, point: Vec2) -> (f64, Option<&str>) {
        let mut best = (self.border_distance(point), None);
        if let Some(grid) = &self.grid {
            let distance = grid.clearance(&poses::point(point));
            if distance < best.0 {
                best = (distance, Some("the map"));
            }
        }
        for obstacle in self.obstacles.iter().filter(|o| o.present(time)) {
            let distance = obstacle.distance_at(time, point);
            if distance < best.0 {
                best = (distance, Some(obstacle.name.as_str()));
            }
        }
        best
    }

    /// Where the ray from `origin` (inside the map) leaves the map, metres.
    fn border_range(&self, origin: Vec2, direction: Vec2) -> f64 {
        let along = |o: f64, d: f64, lo: f64, hi: f64| {
            if d > 1e-12 {
                (hi - o) / d
            } else if d < -1e-12 {
                (lo - o) / d
            } else {
                f64::INFINITY
            }
        };
        along(origin.x, direction.x, self.map_min.x, self.map_max.x)
            .min(along(origin.y, direction.y, self.map_min.y, self.map_max.y))
            .max(0.0)
    }

    /// True ranges of a laser at `pose` at `time` for beams `angle_min + i · angle_increment`
    /// (robot frame), each capped at `max_range`, written into `ranges`.
    ///
    /// A beam is cast against an obstacle only when it passes within the obstacle's bounding
    /// circle (two dot products), so the ray casts grow with what the laser sees.
    pub fn cast_scan(
        &self,
        time: f64,
        pose: Pose2,
        angle_min: f64,
        angle_increment: f64,
        max_range: f64,
        ranges: &mut [f64],
    ) {
        let origin = pose.position;
        let directions: Vec<Vec2> = (0..ranges.len())
            .map(|beam| Vec2::from_angle(pose.yaw + angle_min + beam as f64 * angle_increment))
            .collect();
        for (range, &direction) in ranges.iter_mut().zip(&directions) {
            *range = self.border_range(origin, direction).min(max_range);
        }
        if let Some(grid) = &self.grid {
            for (range, &direction) in ranges.iter_mut().zip(&directions) {
                let direction = Vector::new(direction.x, direction.y);
                if let Some(hit) = grid.cast_ray(&poses::point(origin), &direction, *range) {
                    *range = range.min(hit);
                }
            }
        }
        for obstacle in self.obstacles.iter().filter(|o| o.present(time)) {
            let offset = obstacle.pose_at(time).position - origin;
            let bound = obstacle.shape.circumradius();
            let inside = offset.norm_squared() <= bound * bound;
            if offset.norm() - bound > max_range {
                continue;
            }
            for (range, &direction) in ranges.iter_mut().zip(&directions) {
                if !inside && (offset.dot(direction) <= 0.0 || offset.cross(direction).abs() > bound) {
                    continue;
                }
                if let Some(hit) = obstacle.cast_at(time, origin, direction, *range) {
                    *range = range.min(hit);
                }
            }
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use std::f64::consts::PI;

    pub(crate) fn room_with(obstacles: Vec<SimObstacle>) -> SimScene {
        SimScene {
            map_min: Vec2::new(0.0, 0.0),
            map_max: Vec2::new(6.0, 4.0),
            obstacles,
            grid: None,
        }
    }

    pub(crate) fn disc(name: &str, x: f64, y: f64, radius: f64) -> SimObstacle {
        SimObstacle {
            name: name.to_owned(),
            shape: Shape::Circle { radius },
            pose: Pose2::new(x, y, 0.0),
            known: false,
            motion: Motion::STATIC,
        }
    }

    #[test]
    fn rays_hit_border_circle_and_rotated_box_at_known_ranges() {
        let mut box_obstacle = disc("box", 1.0, 3.0, 0.0);
        box_obstacle.shape = Shape::Rect {
            length: 1.0,
            width: 0.4,
        };
        box_obstacle.pose.yaw = PI / 2.0; // 0.4 wide along x, 1.0 along y
        let world = room_with(vec![disc("post", 4.0, 1.0, 0.5), box_obstacle]);
        // Full circle, one beam per degree, from (1, 1) facing +x.
        let mut ranges = vec![0.0; 360];
        world.cast_scan(0.0, Pose2::new(1.0, 1.0, 0.0), 0.0, PI / 180.0, 20.0, &mut ranges);
        assert!((ranges[0] - 2.5).abs() < 1e-9, "post ahead: {}", ranges[0]);
        assert!((ranges[90] - 1.5).abs() < 1e-9, "box to the left: {}", ranges[90]);
        assert!((ranges[180] - 1.0).abs() < 1e-9, "border behind: {}", ranges[180]);
        assert!(
            (ranges[270] - 1.0).abs() < 1e-9,
            "border to the right: {}",
            ranges[270]
        );
        // The same scan from a robot facing +y sees the box straight ahead.
        world.cast_scan(
            0.0,
            Pose2::new(1.0, 1.0, PI / 2.0),
            0.0,
            PI / 180.0,
            20.0,
            &mut ranges,
        );
        assert!((ranges[0] - 1.5).abs() < 1e-9);
        // A clockwise scan agrees.
        world.cast_scan(
            0.0,
            Pose2::new(1.0, 1.0, 0.0),
            0.0,
            -PI / 180.0,
            20.0,
            &mut ranges,
        );
        assert!((ranges[270] - 1.5).abs() < 1e-9);
        assert!((ranges[0] - 2.5).abs() < 1e-9);
    }

    #[test]
    fn scan_beams_match_brute_force_casting() {
        let world = room_with(vec![
            disc("a", 2.0, 2.0, 0.3),
            disc("b", 0.6, 0.5, 0.2),
            disc("c", 5.0, 3.0, 0.6),
        ]);
        let pose = Pose2::new(1.2, 1.4, 2.5);
        let (angle_min, increment) = (-0.75 * PI, 1.5 * PI / 1080.0);
        let mut ranges = vec![0.0; 1081];
        world.cast_scan(0.0, pose, angle_min, increment, 10.0, &mut ranges);
        for (beam, &range) in ranges.iter().enumerate() {
            let direction = Vec2::from_angle(pose.yaw + angle_min + beam as f64 * increment);
            let mut expected = world.border_range(pose.position, direction).min(10.0);
            for obstacle in &world.obstacles {
                if let Some(hit) = obstacle.cast_at(0.0, pose.position, direction, expected) {
                    expected = expected.min(hit);
                }
            }
            assert!(
                (range - expected).abs() < 1e-12,
                "beam {beam}: {range} vs {expected}"
            );
        }
    }

    #[test]
    fn moving_obstacle_appears_moves_and_vanishes() {
        let mut person = disc("person", 3.0, 0.5, 0.25);
        person.motion = Motion {
            appears_at: 1.0,
            vanishes_at: 10.0,
            velocity: Vec2::new(0.0, 1.0),
            moving_from: 2.0,
            moving_until: 3.5,
        };
        assert!(!person.present(0.5));
        assert!(person.present(1.0));
        assert_eq!(person.pose_at(1.5).position, Vec2::new(3.0, 0.5));
        assert!((person.pose_at(3.0).position.y - 1.5).abs() < 1e-12);
        assert!((person.pose_at(9.0).position.y - 2.0).abs() < 1e-12);
        assert!(!person.present(10.0));
        let world = room_with(vec![person]);
        let (distance, name) = world.nearest_at(5.0, Vec2::new(3.0, 3.0));
        assert!((distance - 0.75).abs() < 1e-12);
        assert_eq!(name, Some("person"));
        assert_eq!(world.nearest_at(0.0, Vec2::new(3.0, 3.0)), (1.0, None));
    }

    #[test]
    fn the_laser_sees_the_occupancy_grid() {
        // 2 × 2 m of 0.1 m cells, a wall along column 15 (x 1.5–1.6).
        let mut cells = vec![0i8; 400];
        for row in 0..20 {
            cells[row * 20 + 15] = 100;
        }
        let grid = OccupancyGrid::from_cells(20, 20, 0.1, [0.0, 0.0, 0.0], cells).unwrap();
        let mut scene = room_with(Vec::new());
        scene.map_max = Vec2::new(2.0, 2.0);
        scene.grid = Some(Arc::new(grid));
        let mut ranges = vec![0.0; 2];
        scene.cast_scan(0.0, Pose2::new(0.5, 1.0, 0.0), 0.0, PI, 10.0, &mut ranges);
        assert!((ranges[0] - 1.0).abs() < 1e-9, "the wall ahead: {}", ranges[0]);
        assert!(
            (ranges[1] - 0.5).abs() < 1e-9,
            "the grid's edge behind: {}",
            ranges[1]
        );
        let (distance, name) = scene.nearest_at(0.0, Vec2::new(1.2, 1.0));
        assert!((distance - 0.3).abs() < 1e-9 && name == Some("the map"));
    }
}
