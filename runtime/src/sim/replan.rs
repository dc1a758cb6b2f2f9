//! A simple re-planner for the follower's `Stuck` hook: grid A* over the known obstacles, the
//! obstacles the laser has seen, and a virtual obstacle at each subgoal the follower got stuck
//! at (§4.6.4 adds an obstacle potential there; the potential-field planner will take this
//! role; this grid version stands in for it in the simulator and the tests).
//!
//! Cells are `cell` metres square; a cell is blocked when its centre lies within the robot
//! radius plus a margin of an obstacle. Moves go to the 8 neighbours at their length; the
//! heuristic is the octile distance, so A* returns a shortest grid path. Ties in the open list
//! are broken by cell index, so the result is deterministic. The path is then shortened by
//! line of sight over free cells.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use controllers::math::Vec2;

use super::world::SimWorld;

/// Grid A* over an occupancy grid that grows as the robot learns about its world.
#[derive(Debug, Clone)]
pub struct GridReplanner {
    origin: Vec2,
    cell: f64,
    columns: usize,
    rows: usize,
    inflation: f64,
    blocked: Vec<bool>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Open {
    estimate: f64,
    index: usize,
}

impl Eq for Open {}

impl Ord for Open {
    fn cmp(&self, other: &Self) -> Ordering {
        // BinaryHeap is a max-heap: the lowest estimate, then the lowest index, first.
        other
            .estimate
            .total_cmp(&self.estimate)
            .then_with(|| other.index.cmp(&self.index))
    }
}

impl PartialOrd for Open {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl GridReplanner {
    /// A grid over `world`'s map with its **known** obstacles (as at time 0) and the border
    /// blocked for a robot of `robot_radius` plus `margin`.
    pub fn new(world: &SimWorld, robot_radius: f64, margin: f64, cell: f64) -> Self {
        let size = world.map_max - world.map_min;
        let columns = (size.x / cell).ceil().max(1.0) as usize;
        let rows = (size.y / cell).ceil().max(1.0) as usize;
        let inflation = robot_radius + margin;
        let mut known = world.clone();
        known.obstacles.retain(|o| o.known);
        let mut planner = Self {
            origin: world.map_min,
            cell,
            columns,
            rows,
            inflation,
            blocked: vec![false; columns * rows],
        };
        for index in 0..planner.blocked.len() {
            let centre = planner.centre(index);
            planner.blocked[index] = known.nearest_at(0.0, centre).0 < inflation;
        }
        planner
    }

    fn centre(&self, index: usize) -> Vec2 {
        let (column, row) = (index % self.columns, index / self.columns);
        self.origin + Vec2::new((column as f64 + 0.5) * self.cell, (row as f64 + 0.5) * self.cell)
    }

    fn index_of(&self, point: Vec2) -> Option<usize> {
        let local = point - self.origin;
        let (column, row) = ((local.x / self.cell).floor(), (local.y / self.cell).floor());
        (column >= 0.0 && row >= 0.0 && (column as usize) < self.columns && (row as usize) < self.rows)
            .then(|| row as usize * self.columns + column as usize)
    }

    /// Blocks every cell whose centre is within `radius` (plus the inflation) of `centre`.
    pub fn add_obstacle_disc(&mut self, centre: Vec2, radius: f64) {
        let reach = radius + self.inflation;
        let span = (reach / self.cell).ceil() as i64 + 1;
        let Some(middle) = self.index_of(centre) else {
            return;
        };
        let (column, row) = ((middle % self.columns) as i64, (middle / self.columns) as i64);
        for dr in -span..=span {
            for dc in -span..=span {
                let (c, r) = (column + dc, row + dr);
                if c < 0 || r < 0 || c >= self.columns as i64 || r >= self.rows as i64 {
                    continue;
                }
                let index = r as usize * self.columns + c as usize;
                if self.centre(index).distance(centre) < reach {
                    self.blocked[index] = true;
                }
            }
        }
    }

    /// Blocks the cells around obstacle points the laser has seen (map frame).
    pub fn add_observed_points(&mut self, points_map: &[Vec2]) {
        for &point in points_map {
            self.add_obstacle_disc(point, 0.0);
        }
    }

    /// True when the cell containing `point` is blocked (outside the map counts as blocked).
    pub fn is_blocked(&self, point: Vec2) -> bool {
        self.index_of(point).is_none_or(|index| self.blocked[index])
    }

    /// A path from `start` to `goal`, first point `start`, last `goal`; `None` when the goal is
    /// blocked or unreachable. Blocked cells within `inflation` of the start are passable, so a
    /// robot that stands closer to an obstacle than the margin can still leave.
    pub fn plan(&self, start: Vec2, goal: Vec2) -> Option<Vec<Vec2>> {
        let start_index = self.index_of(start)?;
        let goal_index = self.index_of(goal)?;
        if self.blocked[goal_index] {
            return None;
        }
        let escape = self.inflation + self.cell;
        let passable = |index: usize| !self.blocked[index] || self.centre(index).distance(start) <= escape;
        let heuristic = |index: usize| {
            let d = self.centre(index) - self.centre(goal_index);
            let (dx, dy) = (d.x.abs(), d.y.abs());
            dx.max(dy) + (std::f64::consts::SQRT_2 - 1.0) * dx.min(dy)
        };
        let mut cost = vec![f64::INFINITY; self.blocked.len()];
        let mut parent = vec![usize::MAX; self.blocked.len()];
        let mut open = BinaryHeap::new();
        cost[start_index] = 0.0;
        open.push(Open {
            estimate: heuristic(start_index),
            index: start_index,
        });
        while let Some(Open { estimate, index }) = open.pop() {
            if index == goal_index {
                break;
            }
            if estimate > cost[index] + heuristic(index) + 1e-12 {
                continue;
            }
            let (column, row) = ((index % self.columns) as i64, (index / self.columns) as i64);
            for (dc, dr) in [
                (1, 0),
                (-1, 0),
                (0, 1),
                (0, -1),
                (1, 1),
                (1, -1),
                (-1, 1),
                (-1, -1),
            ] {
                let (c, r) = (column + dc, row + dr);
                if c < 0 || r < 0 || c >= self.columns as i64 || r >= self.rows as i64 {
                    continue;
                }
                let next = r as usize * self.columns + c as usize;
                if !passable(next) {
                    continue;
                }
                // No corner cutting between two blocked cells.
                if dc != 0 && dr != 0 {
                    let side_a = r as usize * self.columns + column as usize;
                    let side_b = row as usize * self.columns + c as usize;
                    if !passable(side_a) || !passable(side_b) {
                        continue;
                    }
                }
                let step = if dc != 0 && dr != 0 {
                    std::f64::consts::SQRT_2
                } else {
                    1.0
                } * self.cell;
                let candidate = cost[index] + step;
                if candidate < cost[next] {
                    cost[next] = candidate;
                    parent[next] = index;
                    open.push(Open {
                        estimate: candidate + heuristic(next),
                        index: next,
                    });
                }
            }
        }
        if !cost[goal_index].is_finite() {
            return None;
        }
        let mut cells = vec![goal_index];
        while let Some(&last) = cells.last() {
            if last == start_index {
                break;
            }
            cells.push(parent[last]);
        }
        cells.reverse();
        let mut points: Vec<Vec2> = cells.iter().map(|&index| self.centre(index)).collect();
        points[0] = start;
        *points.last_mut().unwrap() = goal;
        Some(self.shorten(&points, &passable))
    }

    /// String pulling: from each kept point, jump to the farthest later point in line of sight.
    fn shorten(&self, points: &[Vec2], passable: &impl Fn(usize) -> bool) -> Vec<Vec2> {
        let mut kept = vec![points[0]];
        let mut from = 0;
        while from + 1 < points.len() {
            let mut to = from + 1;
            for candidate in (from + 2..points.len()).rev() {
                if self.line_of_sight(points[from], points[candidate], passable) {
                    to = candidate;
                    break;
                }
            }
            kept.push(points[to]);
            from = to;
        }
        kept
    }

    fn line_of_sight(&self, from: Vec2, to: Vec2, passable: &impl Fn(usize) -> bool) -> bool {
        let samples = ((to - from).norm() / (0.25 * self.cell)).ceil().max(1.0) as usize;
        (0..=samples).all(|k| {
            let point = from + (to - from) * (k as f64 / samples as f64);
            self.index_of(point).is_some_and(passable)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::world::{Motion, SimObstacle};
    use controllers::math::Pose2;
    use planner::geometry::Shape;

    fn room() -> SimWorld {
        SimWorld {
            map_min: Vec2::new(0.0, 0.0),
            map_max: Vec2::new(6.0, 4.0),
            obstacles: vec![SimObstacle {
                name: "wall".to_owned(),
                shape: Shape::Rect {
                    length: 0.2,
                    width: 3.0,
                },
                pose: Pose2::new(3.0, 1.5, 0.0),
                known: true,
                motion: Motion::STATIC,
            }],
        }
    }

    #[test]
    fn path_goes_round_known_wall_and_keeps_clearance() {
        let world = room();
        let planner = GridReplanner::new(&world, 0.22, 0.05, 0.05);
        let path = planner.plan(Vec2::new(1.0, 1.0), Vec2::new(5.0, 1.0)).unwrap();
        assert_eq!(path[0], Vec2::new(1.0, 1.0));
        assert_eq!(*path.last().unwrap(), Vec2::new(5.0, 1.0));
        // Every point of the path (sampled) is clear of the wall by the robot radius.
        for pair in path.windows(2) {
            for k in 0..=20 {
                let point = pair[0] + (pair[1] - pair[0]) * (k as f64 / 20.0);
                assert!(world.nearest_at(0.0, point).0 >= 0.22, "{point:?}");
            }
        }
        // It has to pass above the wall's end at y = 3.
        assert!(path.iter().any(|p| p.y > 3.0));
    }

    #[test]
    fn virtual_obstacle_blocks_and_unreachable_goal_is_none() {
        let world = room();
        let mut planner = GridReplanner::new(&world, 0.22, 0.05, 0.05);
        // Close the gap above the wall.
        planner.add_obstacle_disc(Vec2::new(3.0, 3.5), 0.5);
        assert!(planner.plan(Vec2::new(1.0, 1.0), Vec2::new(5.0, 1.0)).is_none());
        assert!(planner.is_blocked(Vec2::new(3.0, 3.5)));
        assert!(planner.plan(Vec2::new(1.0, 1.0), Vec2::new(3.0, 1.0)).is_none());
    }
}
