//! Action positions from an action model's field (§4.7.3), for the WDAG's handover: the action
//! model (an expression in `d` and `theta` around the target person) plus the obstacle
//! potential; its local minima, found by comparing the field with a minimum-filtered copy, that
//! lie below a threshold (default −0.8, §4.8.2) are the action's positions.
//!
//! Pure: the caller passes one world state's obstacles (the target person's body included) and
//! the person's pose; nothing here knows about the action graph.
//!
//! For §4.8.2's comparison of ways to choose handover positions: the field's *single minimum*
//! is the first position of `action_positions(…, f64::INFINITY, …)` (every local minimum,
//! deepest first); the *local minima below the threshold* are `action_positions(…, -0.8, …)`;
//! the expected reliability at a position is
//! [`SensingModel::expected_reliability`](crate::mpf::sensing::SensingModel::expected_reliability).

use crate::geometry::{Aabb, Obstacle, Point, Pose};
use crate::mpf::expression::Expression;
use crate::mpf::field::{ObstacleMap, ObstacleParams};
use crate::mpf::grid::{Grid, GridError, DEFAULT_RESOLUTION};
use crate::mpf::sensing::angle_from_front;
use crate::occupancy::OccupancyGrid;

/// Threshold on the combined field below which a local minimum is an action position (§4.8.2).
pub const DEFAULT_ACTION_POSITION_THRESHOLD: f64 = -0.8;

/// A handover action model with the properties of Fig. 4.12's intent: a well of depth 1 at the
/// handover distance d_a = 1.0 m (Table 3.1) straight in front of the person, the image
/// characteristic's shape (this crate's documented replacement of eq. 4.3, peak moved to d_a),
/// so positions where the robot sees the person's posture best come first.
pub const DEFAULT_HANDOVER_MODEL: &str = "0 - (2 * d^2 / (1 + d^4))^2 * (1 - 0.0036 * abs(theta) * 180 / PI)";

/// Parameters of the action-position search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActionPositionParams {
    /// Grid cell size, metres.
    pub resolution: f64,
    /// Obstacle potential shape (the same as the approach field's by default).
    pub obstacle: ObstacleParams,
    /// The action model is evaluated within this distance of the person; 0 beyond, metres.
    pub model_cutoff: f64,
    /// Half-width of the minimum filter's square window, metres: minima closer than this to a
    /// deeper one are the same minimum.
    pub window_radius: f64,
}

impl Default for ActionPositionParams {
    fn default() -> Self {
        Self {
            resolution: DEFAULT_RESOLUTION,
            obstacle: ObstacleParams::default(),
            model_cutoff: 3.0,
            window_radius: 0.15,
        }
    }
}

/// One action position: where the robot stands, and the combined field's value there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActionPosition {
    /// Position (a cell centre), map frame.
    pub position: Point,
    /// Action model plus obstacle potential at the position.
    pub value: f64,
}

/// Why action positions cannot be computed.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum ActionPositionError {
    /// The grid cannot cover the map.
    #[error(transparent)]
    Grid(#[from] GridError),
    /// The person's pose or the robot radius is not finite, or the threshold is NaN.
    #[error("the person's pose and the robot radius must be finite, the threshold a number")]
    NonFinite,
}

/// The action positions around the person at `pose_map_person`: local minima of
/// `model(d, theta) + P^O` below `threshold`, deepest first (ties: lower cell index). Cells the
/// robot disc cannot occupy are never positions. Empty when no minimum is deep enough; with
/// `threshold` = +∞, every local minimum. For several people in one world state,
/// [`ActionPositionField`] lays the obstacle potential once.
pub fn action_positions(
    map: &Aabb,
    obstacles: &[Obstacle],
    robot_radius: f64,
    pose_map_person: &Pose,
    model: &Expression,
    threshold: f64,
    params: &ActionPositionParams,
) -> Result<Vec<ActionPosition>, ActionPositionError> {
    ActionPositionField::new(map, obstacles, robot_radius, params)?.positions(
        pose_map_person,
        model,
        threshold,
    )
}

/// The obstacle potential of one world state on the action-position grid, for the positions of
/// any number of people in that state.
#[derive(Debug, Clone)]
pub struct ActionPositionField {
    grid: Grid,
    obstacle_map: ObstacleMap,
    params: ActionPositionParams,
}

impl ActionPositionField {
    /// The grid over `map` and the potential of its border and `obstacles` for a robot disc of
    /// `robot_radius`.
    pub fn new(
        map: &Aabb,
        obstacles: &[Obstacle],
        robot_radius: f64,
        params: &ActionPositionParams,
    ) -> Result<Self, ActionPositionError> {
        if !robot_radius.is_finite() {
            return Err(ActionPositionError::NonFinite);
        }
        let grid = Grid::covering(map, params.resolution)?;
        let obstacle_map = ObstacleMap::build(&grid, map, obstacles, robot_radius, &params.obstacle);
        Ok(Self {
            grid,
            obstacle_map,
            params: *params,
        })
    }

    /// The same field with an occupancy grid's potential added ([`ObstacleMap::add_occupancy`]).
    pub fn with_occupancy(mut self, occupancy: Option<&OccupancyGrid>, robot_radius: f64) -> Self {
        if let Some(occupancy) = occupancy {
            self.obstacle_map
                .add_occupancy(&self.grid, occupancy, robot_radius, &self.params.obstacle);
        }
        self
    }

    /// See [`action_positions`].
    pub fn positions(
        &self,
        pose_map_person: &Pose,
        model: &Expression,
        threshold: f64,
    ) -> Result<Vec<ActionPosition>, ActionPositionError> {
        let finite = pose_map_person.position.x.is_finite()
            && pose_map_person.position.y.is_finite()
            && pose_map_person.yaw.is_finite()
            && !threshold.is_nan();
        if !finite {
            return Err(ActionPositionError::NonFinite);
        }
        let (grid, params, obstacle_map) = (&self.grid, &self.params, &self.obstacle_map);
        let Some(((column_low, column_high), (row_low, row_high))) =
            grid.window(&pose_map_person.position, params.model_cutoff)
        else {
            return Ok(Vec::new());
        };
        let (columns, rows) = (column_high + 1 - column_low, row_high + 1 - row_low);
        // The combined field on the window; +∞ where the robot cannot stand or the model is
        // undefined.
        let mut field = vec![f64::INFINITY; columns * rows];
        for row in 0..rows {
            for column in 0..columns {
                let cell = grid.index(column_low + column, row_low + row);
                let offset = grid.centre(cell) - pose_map_person.position;
                let distance = offset.norm();
                if obstacle_map.blocked[cell] || distance > params.model_cutoff {
                    continue;
                }
                let angle = angle_from_front(pose_map_person.yaw, offset.x, offset.y);
                let value = model.evaluate(distance, angle) + obstacle_map.potential[cell];
                if !value.is_nan() {
                    field[row * columns + column] = value;
                }
            }
        }
        let half = (params.window_radius / params.resolution).round().max(1.0) as usize;
        let filtered = minimum_filter(&field, columns, rows, half);
        let mut candidates: Vec<(f64, usize)> = (0..field.len())
            .filter(|&k| field[k] < threshold && field[k] == filtered[k])
            .map(|k| (field[k], k))
            .collect();
        candidates.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        // A plateau or a shallow twin within the window of a deeper minimum is that minimum.
        let mut accepted: Vec<(f64, usize)> = Vec::new();
        for (value, k) in candidates {
            let (column, row) = (k % columns, k / columns);
            let near = accepted.iter().any(|&(_, other)| {
                column.abs_diff(other % columns) <= half && row.abs_diff(other / columns) <= half
            });
            if !near {
                accepted.push((value, k));
            }
        }
        Ok(accepted
            .into_iter()
            .map(|(value, k)| ActionPosition {
                position: grid.centre(grid.index(column_low + k % columns, row_low + k / columns)),
                value,
            })
            .collect())
    }
}

/// The minimum over the (2·half + 1)² square window around every cell of a `columns` × `rows`
/// array (clipped at the edges); separable, rows then columns.
pub fn minimum_filter(values: &[f64], columns: usize, rows: usize, half: usize) -> Vec<f64> {
    let mut along_rows = vec![f64::INFINITY; values.len()];
    for row in 0..rows {
        for column in 0..columns {
            let low = column.saturating_sub(half);
            let high = (column + half).min(columns - 1);
            along_rows[row * columns + column] = values[row * columns + low..=row * columns + high]
                .iter()
                .copied()
                .fold(f64::INFINITY, f64::min);
        }
    }
    let mut result = vec![f64::INFINITY; values.len()];
    for row in 0..rows {
        let low = row.saturating_sub(half);
        let high = (row + half).min(rows - 1);
        for column in 0..columns {
            result[row * columns + column] = (low..=high)
                .map(|r| along_rows[r * columns + column])
                .fold(f64::INFINITY, f64::min);
        }
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{ObstacleKey, Shape};

    fn map() -> Aabb {
        Aabb {
            min: Point::new(0.0, 0.0),
            max: Point::new(6.0, 6.0),
        }
    }

    fn person_body(pose: &Pose) -> Obstacle {
        Obstacle::new(ObstacleKey::Object(0), Shape::Circle { radius: 0.25 }, *pose)
    }

    #[test]
    fn open_space_gives_one_position_in_front_at_the_handover_distance() {
        let person = Pose::new(3.0, 3.0, 0.5);
        let model = Expression::parse(DEFAULT_HANDOVER_MODEL).unwrap();
        let positions = action_positions(
            &map(),
            &[person_body(&person)],
            0.22,
            &person,
            &model,
            DEFAULT_ACTION_POSITION_THRESHOLD,
            &ActionPositionParams::default(),
        )
        .unwrap();
        assert_eq!(positions.len(), 1, "{positions:?}");
        let offset = positions[0].position - person.position;
        assert!((offset.norm() - 1.0).abs() < 0.06, "{offset:?}");
        assert!(angle_from_front(person.yaw, offset.x, offset.y).abs() < 0.06);
        assert!((positions[0].value + 1.0).abs() < 0.01);
    }

    #[test]
    fn obstacle_in_the_well_splits_it_into_two_positions() {
        let person = Pose::new(3.0, 2.0, std::f64::consts::FRAC_PI_2);
        // A table right where the well is deepest, 1 m in front of the person.
        let table = Obstacle::new(
            ObstacleKey::Object(1),
            Shape::Rect {
                length: 0.5,
                width: 0.5,
            },
            Pose::new(3.0, 3.0, 0.0),
        );
        let model = Expression::parse(DEFAULT_HANDOVER_MODEL).unwrap();
        let positions = action_positions(
            &map(),
            &[person_body(&person), table],
            0.22,
            &person,
            &model,
            -0.7,
            &ActionPositionParams::default(),
        )
        .unwrap();
        assert_eq!(positions.len(), 2, "{positions:?}");
        let (left, right) = (positions[0].position, positions[1].position);
        assert!(
            (left.x - 3.0) * (right.x - 3.0) < 0.0,
            "one on each side: {positions:?}"
        );
        assert!(
            (positions[0].value - positions[1].value).abs() < 1e-6,
            "mirror images"
        );
        for position in &positions {
            assert!(table.distance_to_point(&position.position) >= 0.22);
        }
    }

    #[test]
    fn threshold_filters_shallow_minima() {
        let person = Pose::new(3.0, 3.0, 0.0);
        let shallow = Expression::parse("0 - 0.5 * exp(0 - 20 * (d - 1)^2)").unwrap();
        let params = ActionPositionParams::default();
        let none = action_positions(&map(), &[], 0.22, &person, &shallow, -0.8, &params).unwrap();
        assert!(none.is_empty());
        // A ring-shaped plateau: many equal cells, still found as separate, well-spaced minima.
        let ring = action_positions(&map(), &[], 0.22, &person, &shallow, -0.4, &params).unwrap();
        assert!(!ring.is_empty());
        for (i, a) in ring.iter().enumerate() {
            for b in &ring[i + 1..] {
                assert!((a.position - b.position).norm() > params.window_radius);
            }
        }
    }

    #[test]
    fn minimum_filter_takes_the_window_minimum() {
        let values = [5.0, 4.0, 3.0, 9.0, 1.0, 7.0, 6.0, 2.0, 8.0];
        let filtered = minimum_filter(&values, 3, 3, 1);
        assert_eq!(filtered, vec![1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]);
        let row = minimum_filter(&[3.0, 1.0, 4.0, 1.5, 9.0], 5, 1, 1);
        assert_eq!(row, vec![1.0, 1.0, 1.0, 1.5, 1.5]);
    }

    #[test]
    fn non_finite_pose_is_an_error() {
        let model = Expression::parse(DEFAULT_HANDOVER_MODEL).unwrap();
        let pose = Pose::new(f64::NAN, 1.0, 0.0);
        let result = action_positions(
            &map(),
            &[],
            0.22,
            &pose,
            &model,
            -0.8,
            &ActionPositionParams::default(),
        );
        assert_eq!(result, Err(ActionPositionError::NonFinite));
    }
}
