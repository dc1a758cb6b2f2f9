//! The re-planner behind the rig's `Stuck` hook: the planner's own grid A*
//! (`planner::mpf::astar`, the path search of the approach task) over the known obstacles, the
//! obstacles the laser has seen, and a virtual obstacle at each subgoal the follower got stuck
//! at (§4.6.4 adds an obstacle potential there).
//!
//! Cells are `cell` metres square; a cell is blocked when its centre lies within the robot
//! radius plus a margin of an obstacle. The step cost is the step's length (the potential is
//! zero everywhere, so the search returns a shortest 8-connected path without corner cutting).
//! The path is then shortened by line of sight over free cells.

use controllers::math::Vec2;
use planner::geometry::{Aabb, Point};
use planner::mpf::astar::{PathSearch, StepCost};
use planner::mpf::grid::Grid;
use runtime::poses;
use runtime::sim::scene::SimScene;

/// Grid A* over an occupancy grid that grows as the robot learns about its world.
#[derive(Debug, Clone)]
pub struct GridReplanner {
    grid: Grid,
    inflation: f64,
    blocked: Vec<bool>,
    potential: Vec<f64>,
}

impl GridReplanner {
    /// A grid over `world`'s map with its **known** obstacles (as at time 0) and the border
    /// blocked for a robot of `robot_radius` plus `margin`.
    pub fn new(world: &SimScene, robot_radius: f64, margin: f64, cell: f64) -> Self {
        let map = Aabb {
            min: poses::point(world.map_min),
            max: poses::point(world.map_max),
        };
        let grid = Grid::covering(&map, cell).expect("the simulated map is a finite rectangle");
        let inflation = robot_radius + margin;
        let mut known = world.clone();
        known.obstacles.retain(|o| o.known);
        let blocked = (0..grid.len())
            .map(|cell| known.nearest_at(0.0, poses::vec2(grid.centre(cell))).0 < inflation)
            .collect();
        Self {
            potential: vec![0.0; grid.len()],
            grid,
            inflation,
            blocked,
        }
    }

    /// Blocks every cell whose centre is within `radius` (plus the inflation) of `centre`.
    pub fn add_obstacle_disc(&mut self, centre: Vec2, radius: f64) {
        let reach = radius + self.inflation;
        let Some(((first_column, last_column), (first_row, last_row))) =
            self.grid.window(&poses::point(centre), reach)
        else {
            return;
        };
        for row in first_row..=last_row {
            for column in first_column..=last_column {
                let cell = self.grid.index(column, row);
                if poses::vec2(self.grid.centre(cell)).distance(centre) < reach {
                    self.blocked[cell] = true;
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
        self.grid
            .cell_at(&poses::point(point))
            .is_none_or(|cell| self.blocked[cell])
    }

    /// A path from `start` to `goal`, first point `start`, last `goal`; `None` when the goal is
    /// blocked or unreachable. Blocked cells within `inflation` of the start are passable, so a
    /// robot that stands closer to an obstacle than the margin can still leave.
    pub fn plan(&self, start: Vec2, goal: Vec2) -> Option<Vec<Vec2>> {
        let start_cell = self.grid.cell_at(&poses::point(start))?;
        let goal_cell = self.grid.cell_at(&poses::point(goal))?;
        if self.blocked[goal_cell] {
            return None;
        }
        let escape = self.inflation + self.grid.resolution;
        let passable: Vec<bool> = (0..self.grid.len())
            .map(|cell| !self.blocked[cell] || poses::vec2(self.grid.centre(cell)).distance(start) <= escape)
            .collect();
        let blocked: Vec<bool> = passable.iter().map(|free| !free).collect();
        let mut search = PathSearch::for_grid(&self.grid);
        let length_only = StepCost {
            weight: 0.0,
            minimum: 0.0,
        };
        search
            .search(
                &self.grid,
                &self.potential,
                &blocked,
                length_only,
                start_cell,
                goal_cell,
            )
            .ok()?;
        let cells = search.path();
        let mut points: Vec<Vec2> = cells
            .iter()
            .map(|&cell| poses::vec2(self.grid.centre(cell as usize)))
            .collect();
        points[0] = start;
        if let Some(last) = points.last_mut() {
            *last = goal;
        }
        Some(self.shorten(&points, &passable))
    }

    /// String pulling: from each kept point, jump to the farthest later point in line of sight.
    fn shorten(&self, points: &[Vec2], passable: &[bool]) -> Vec<Vec2> {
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

    fn line_of_sight(&self, from: Vec2, to: Vec2, passable: &[bool]) -> bool {
        let samples = ((to - from).norm() / (0.25 * self.grid.resolution))
            .ceil()
            .max(1.0) as usize;
        (0..=samples).all(|k| {
            let point = from + (to - from) * (k as f64 / samples as f64);
            self.grid
                .cell_at(&Point::new(point.x, point.y))
                .is_some_and(|cell| passable[cell])
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use controllers::math::Pose2;
    use planner::geometry::Shape;
    use runtime::sim::scene::{Motion, SimObstacle};

    fn room() -> SimScene {
        SimScene {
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
            grid: None,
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
