//! One planning tick of the approach (§4.6): update the field for the people as recognised
//! now, choose the destination, search the path, simplify it. [`ApproachPlanner`] owns every
//! buffer, so a tick after the first does not allocate.

use crate::geometry::{Aabb, Obstacle, Point, Pose, Shape};
use crate::mpf::astar::{simplify_path, PathSearch, PathSearchError, StepCost, DEFAULT_STEP_COST_WEIGHT};
use crate::mpf::destination::{field_minimum, nearest_free_place};
use crate::mpf::field::{
    EscapePotentialFullError, FieldParams, FieldUpdateError, MultimodalField, PersonEstimate,
};
use crate::mpf::grid::{CellIndex, Grid, GridError, DEFAULT_RESOLUTION};
use crate::mpf::sensing::SensingModel;
use crate::world::{ObjectIndex, World, WorldState};

/// Parameters of the approach planner.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ApproachParams {
    /// Grid cell size, metres.
    pub resolution: f64,
    /// The field's shape.
    pub field: FieldParams,
    /// Weight C of the potential in the A* step cost.
    pub step_cost_weight: f64,
    /// Ramer–Douglas–Peucker tolerance of the reported polyline, metres.
    pub path_tolerance: f64,
}

impl Default for ApproachParams {
    fn default() -> Self {
        Self {
            resolution: DEFAULT_RESOLUTION,
            field: FieldParams::default(),
            step_cost_weight: DEFAULT_STEP_COST_WEIGHT,
            path_tolerance: 0.5 * DEFAULT_RESOLUTION,
        }
    }
}

/// How the destination was chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DestinationKind {
    /// The multimodal field's minimum (§4.6.2).
    FieldMinimum,
    /// Nobody is recognised: the free place nearest the target table (§4.6.1).
    NearestFreePlace,
}

/// The result of one planning tick; the path is [`ApproachPlanner::path`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ApproachPlan {
    /// Destination (a cell centre), map frame.
    pub destination: Point,
    /// Destination cell.
    pub destination_cell: CellIndex,
    /// How the destination was chosen.
    pub kind: DestinationKind,
    /// Field value at the destination.
    pub destination_potential: f64,
    /// The A* path's cost (metres weighted by the potential, see [`crate::mpf::astar`]).
    pub cost: f64,
    /// Cells A* expanded.
    pub expanded: usize,
}

/// Why an approach planner cannot be made.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum ApproachBuildError {
    /// The grid cannot cover the map.
    #[error(transparent)]
    Grid(#[from] GridError),
    /// The robot radius is not a non-negative finite number.
    #[error("the robot radius {0} m is not a non-negative number")]
    BadRobotRadius(f64),
}

/// Why a planning tick produced no plan.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum ApproachError {
    /// The robot's position is outside the grid (or on its outermost ring, or not finite).
    #[error("the robot at ({x:.2}, {y:.2}) is outside the planning grid")]
    RobotOutsideGrid {
        /// Robot x, map frame.
        x: f64,
        /// Robot y, map frame.
        y: f64,
    },
    /// The people or the voice importance were refused.
    #[error(transparent)]
    Field(#[from] FieldUpdateError),
    /// Nobody is recognised and no target table is set.
    #[error("nobody is recognised and there is no target table to wait at")]
    NoTarget,
    /// Every cell is blocked.
    #[error("no free cell for a destination")]
    NoFreeCell,
    /// The destination cannot be reached.
    #[error(transparent)]
    Path(#[from] PathSearchError),
}

/// The approach planner of one map: the field, the search and the output buffers.
#[derive(Debug, Clone)]
pub struct ApproachPlanner {
    params: ApproachParams,
    field: MultimodalField,
    search: PathSearch,
    target_table: Option<(Shape, Pose)>,
    keep: Vec<bool>,
    stack: Vec<(usize, usize)>,
    path: Vec<Point>,
}

impl ApproachPlanner {
    /// A planner over `map` with the static `obstacles` (the people to approach excluded), for a
    /// robot disc of `robot_radius`.
    pub fn new(
        map: &Aabb,
        obstacles: &[Obstacle],
        robot_radius: f64,
        params: ApproachParams,
        sensing: SensingModel,
    ) -> Result<Self, ApproachBuildError> {
        if !(robot_radius.is_finite() && robot_radius >= 0.0) {
            return Err(ApproachBuildError::BadRobotRadius(robot_radius));
        }
        let grid = Grid::covering(map, params.resolution)?;
        let cells = grid.len();
        Ok(Self {
            params,
            field: MultimodalField::new(grid, map, obstacles, robot_radius, params.field, sensing),
            search: PathSearch::for_grid(&grid),
            target_table: None,
            keep: Vec::with_capacity(cells),
            stack: Vec::with_capacity(cells),
            path: Vec::with_capacity(cells),
        })
    }

    /// A planner for a scenario's approach task in `state`: every obstacle but the people to
    /// approach is static; the target table is [`target_table`]'s.
    pub fn for_world(
        world: &World,
        state: &WorldState,
        params: ApproachParams,
        sensing: SensingModel,
    ) -> Result<Self, ApproachBuildError> {
        let people = world
            .task
            .approach
            .as_ref()
            .map(|a| a.people.as_slice())
            .unwrap_or(&[]);
        let obstacles = world.obstacles(state, |i| people.contains(&i));
        let mut planner = Self::new(&world.map, &obstacles, world.robot.radius(), params, sensing)?;
        if let Some(grid) = &world.grid {
            planner.field.add_occupancy(grid);
        }
        if let Some(table) = target_table(world, state) {
            planner.target_table = world.objects[table].shape.zip(world.placed_pose(table, state));
        }
        Ok(planner)
    }

    /// Sets the table to wait at while nobody is recognised (§4.6.1).
    pub fn set_target_table(&mut self, table: Option<(Shape, Pose)>) {
        self.target_table = table;
    }

    /// The field of the last tick.
    pub fn field(&self) -> &MultimodalField {
        &self.field
    }

    /// The parameters.
    pub fn params(&self) -> &ApproachParams {
        &self.params
    }

    /// The simplified path of the last successful tick: the robot's position first, the
    /// destination last.
    pub fn path(&self) -> &[Point] {
        &self.path
    }

    /// The grid cells of the last successful tick's path.
    pub fn path_cells(&self) -> &[u32] {
        self.search.path()
    }

    /// Adds an obstacle-shaped potential at `point` (§4.6.4, local-minimum escape); the next
    /// [`ApproachPlanner::plan`] re-plans with it.
    pub fn add_escape_potential(
        &mut self,
        point: Point,
        radius: f64,
    ) -> Result<(), EscapePotentialFullError> {
        self.field.add_escape_potential(point, radius)
    }

    /// Removes every escape potential.
    pub fn clear_escape_potentials(&mut self) {
        self.field.clear_escape_potentials();
    }

    /// One planning tick: the field for `people` and voice importance w_S, the destination,
    /// and the path from `robot` to it.
    pub fn plan(
        &mut self,
        people: &[PersonEstimate],
        voice_importance: f64,
        robot: Point,
    ) -> Result<ApproachPlan, ApproachError> {
        let grid = *self.field.grid();
        let robot_cell = grid.cell_at(&robot).filter(|&cell| !grid.is_frame(cell)).ok_or(
            ApproachError::RobotOutsideGrid {
                x: robot.x,
                y: robot.y,
            },
        )?;
        self.path.clear();
        self.field.update(people, voice_importance)?;
        let potential = self.field.potential();
        let blocked = self.field.blocked();
        let minimum = field_minimum(&grid, potential, blocked, &robot).ok_or(ApproachError::NoFreeCell)?;
        let (destination_cell, kind) = if people.is_empty() {
            let (shape, pose) = self.target_table.ok_or(ApproachError::NoTarget)?;
            let cell = nearest_free_place(
                &grid,
                self.field.obstacle_potential(),
                blocked,
                &shape,
                &pose,
                &robot,
            )
            .ok_or(ApproachError::NoFreeCell)?;
            (cell, DestinationKind::NearestFreePlace)
        } else {
            (minimum, DestinationKind::FieldMinimum)
        };
        let step_cost = StepCost {
            weight: self.params.step_cost_weight,
            minimum: potential[minimum],
        };
        // The search picks its heuristic: the goal-ring bound on long searches, where it
        // expands about 37 % fewer cells, the octile distance on short ones, where the ring
        // bound's pass over the grid costs more than it saves (BENCHMARKS.md).
        let cost = self
            .search
            .search(&grid, potential, blocked, step_cost, robot_cell, destination_cell)?;
        simplify_path(
            &grid,
            self.search.path(),
            robot,
            self.params.path_tolerance,
            &mut self.keep,
            &mut self.stack,
            &mut self.path,
        );
        Ok(ApproachPlan {
            destination: grid.centre(destination_cell),
            destination_cell,
            kind,
            destination_potential: potential[destination_cell],
            cost,
            expanded: self.search.expanded(),
        })
    }
}

/// The people of a scenario's approach task as the field sees them offline: their scenario
/// poses, each with the task's assumed reliability. Empty without an approach task.
pub fn offline_people(world: &World, state: &WorldState) -> Vec<PersonEstimate> {
    let Some(approach) = &world.task.approach else {
        return Vec::new();
    };
    approach
        .people
        .iter()
        .filter_map(|&person| world.placed_pose(person, state))
        .map(|pose_map_person| PersonEstimate {
            pose_map_person,
            reliability: approach.reliability,
        })
        .collect()
}

/// The table of the approach task: the table (label `table`) nearest the centroid of the people
/// to approach; ties go to the lower index. `None` without an approach task or tables.
pub fn target_table(world: &World, state: &WorldState) -> Option<ObjectIndex> {
    let approach = world.task.approach.as_ref()?;
    let positions: Vec<Point> = approach
        .people
        .iter()
        .filter_map(|&person| world.placed_pose(person, state).map(|pose| pose.position))
        .collect();
    if positions.is_empty() {
        return None;
    }
    let centroid = positions.iter().fold(Point::origin(), |sum, p| sum + p.coords) / positions.len() as f64;
    world
        .objects
        .iter()
        .enumerate()
        .filter(|(_, object)| object.label == "table")
        .filter_map(|(i, _)| {
            world
                .placed_pose(i, state)
                .map(|pose| (i, (pose.position - centroid).norm()))
        })
        .fold(
            None,
            |best: Option<(ObjectIndex, f64)>, (i, distance)| match best {
                Some((_, best_distance)) if best_distance <= distance => best,
                _ => Some((i, distance)),
            },
        )
        .map(|(i, _)| i)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::ObstacleKey;

    fn room() -> ApproachPlanner {
        let map = Aabb {
            min: Point::new(0.0, 0.0),
            max: Point::new(5.0, 4.0),
        };
        let table = Obstacle::new(
            ObstacleKey::Object(0),
            Shape::Rect {
                length: 1.0,
                width: 0.6,
            },
            Pose::new(2.5, 2.0, 0.0),
        );
        let mut planner = ApproachPlanner::new(
            &map,
            &[table],
            0.22,
            ApproachParams::default(),
            SensingModel::default(),
        )
        .unwrap();
        planner.set_target_table(Some((table.shape, table.pose)));
        planner
    }

    #[test]
    fn robot_outside_the_grid_is_a_clear_error() {
        let mut planner = room();
        let error = planner.plan(&[], 0.5, Point::new(7.0, 1.0)).unwrap_err();
        assert_eq!(error, ApproachError::RobotOutsideGrid { x: 7.0, y: 1.0 });
        assert_eq!(
            error.to_string(),
            "the robot at (7.00, 1.00) is outside the planning grid"
        );
        assert!(matches!(
            planner.plan(&[], 0.5, Point::new(f64::NAN, 1.0)),
            Err(ApproachError::RobotOutsideGrid { .. })
        ));
    }

    #[test]
    fn nobody_recognised_waits_at_the_target_table() {
        let mut planner = room();
        let plan = planner.plan(&[], 0.5, Point::new(0.5, 0.5)).unwrap();
        assert_eq!(plan.kind, DestinationKind::NearestFreePlace);
        let table_pose = Pose::new(2.5, 2.0, 0.0);
        let shape = Shape::Rect {
            length: 1.0,
            width: 0.6,
        };
        let gap = crate::mpf::field::signed_distance(&shape, &table_pose, &plan.destination);
        assert!(gap > 0.22 && gap < 0.6, "gap {gap}");
        planner.set_target_table(None);
        assert_eq!(
            planner.plan(&[], 0.5, Point::new(0.5, 0.5)),
            Err(ApproachError::NoTarget)
        );
    }

    #[test]
    fn path_runs_from_the_robot_to_the_destination() {
        let mut planner = room();
        let person = PersonEstimate {
            pose_map_person: Pose::new(1.5, 2.0, 0.0),
            reliability: 0.5,
        };
        let robot = Point::new(4.5, 0.5);
        let plan = planner.plan(&[person], 0.9, robot).unwrap();
        let path = planner.path();
        assert_eq!(path[0], robot);
        assert_eq!(*path.last().unwrap(), plan.destination);
        assert!(plan.cost >= (plan.destination - robot).norm() - 0.1);
        assert_eq!(plan.kind, DestinationKind::FieldMinimum);
    }

    #[test]
    fn escape_potential_moves_the_destination() {
        let mut planner = room();
        let person = PersonEstimate {
            pose_map_person: Pose::new(1.0, 1.0, 0.0),
            reliability: 0.5,
        };
        let robot = Point::new(4.5, 3.5);
        let first = planner.plan(&[person], 0.1, robot).unwrap();
        planner.add_escape_potential(first.destination, 0.1).unwrap();
        let second = planner.plan(&[person], 0.1, robot).unwrap();
        assert!((second.destination - first.destination).norm() > 0.2);
        planner.clear_escape_potentials();
        assert_eq!(
            planner.plan(&[person], 0.1, robot).unwrap().destination,
            first.destination
        );
    }
}
