//! Choosing the destination (§4.6.1–4.6.2): the field's minimum over free cells, or, with
//! nobody recognised, the free place nearest the target table.

use crate::geometry::{Point, Pose, Shape};
use crate::mpf::field::signed_distance;
use crate::mpf::grid::{CellIndex, Grid};

/// Potentials within this of each other count as equal when choosing the minimum, so mirror-
/// symmetric places (equal up to rounding) are decided by the documented tie rule. The
/// people's terms are computed in f32 (`field`), so mirror images can differ by a few 1e-7.
pub const TIE_TOLERANCE: f64 = 1e-6;

/// Obstacle potential up to which a cell counts as a free place for the fallback destination
/// (with the default obstacle potential: about 0.1 m of clearance or more).
pub const FREE_PLACE_POTENTIAL: f64 = 0.05;

/// The free cell (not blocked, not on the grid's outer ring) of least potential; ties (within
/// [`TIE_TOLERANCE`]) go to the cell nearest `robot`, then to the lower index. `None` when every
/// cell is blocked. The potentials must be finite (the field's are).
///
/// The cells are visited in index order and the running best only falls, so a row whose free
/// cells all lie above the best so far plus the tolerance cannot change it and is skipped after
/// a branch-free minimum over it; only rows that hold a new best or a tie are walked cell by cell.
pub fn field_minimum(grid: &Grid, potential: &[f64], blocked: &[bool], robot: &Point) -> Option<CellIndex> {
    let columns = grid.columns;
    if columns < 3 {
        return None;
    }
    let mut best: Option<(CellIndex, f64, f64)> = None;
    for row in 1..grid.rows.saturating_sub(1) {
        let cells = row * columns + 1..(row + 1) * columns - 1;
        if let Some((_, best_value, _)) = best {
            if row_minimum(&potential[cells.clone()], &blocked[cells.clone()]) > best_value + TIE_TOLERANCE {
                continue;
            }
        }
        for cell in cells {
            if blocked[cell] {
                continue;
            }
            let value = potential[cell];
            match best {
                Some((_, best_value, _)) if value > best_value + TIE_TOLERANCE => {}
                Some((_, best_value, best_distance)) if value >= best_value - TIE_TOLERANCE => {
                    let distance = (grid.centre(cell) - robot).norm_squared();
                    if distance < best_distance {
                        best = Some((cell, value.min(best_value), distance));
                    }
                }
                _ => best = Some((cell, value, (grid.centre(cell) - robot).norm_squared())),
            }
        }
    }
    best.map(|(cell, _, _)| cell)
}

/// The least potential of the free cells of a row (∞ if none), in four independent lanes so
/// the comparisons do not wait on each other.
fn row_minimum(potential: &[f64], blocked: &[bool]) -> f64 {
    let free = |p: f64, b: bool| if b { f64::INFINITY } else { p };
    let lesser = |a: f64, b: f64| if b < a { b } else { a };
    let mut lanes = [f64::INFINITY; 4];
    let (values, flags) = (potential.chunks_exact(4), blocked.chunks_exact(4));
    let tail = values
        .remainder()
        .iter()
        .zip(flags.remainder())
        .fold(f64::INFINITY, |m, (&p, &b)| lesser(m, free(p, b)));
    for (values, flags) in values.zip(flags) {
        for lane in 0..4 {
            lanes[lane] = lesser(lanes[lane], free(values[lane], flags[lane]));
        }
    }
    lesser(
        lesser(lanes[0], lanes[1]),
        lesser(lesser(lanes[2], lanes[3]), tail),
    )
}

/// The free place nearest the target table's outline (§4.6.1): the cell, not blocked and with
/// obstacle potential at most [`FREE_PLACE_POTENTIAL`], of least distance to the outline of
/// `shape` at `pose`; ties go to the cell nearest `robot`, then to the lower index.
pub fn nearest_free_place(
    grid: &Grid,
    obstacle_potential: &[f64],
    blocked: &[bool],
    shape: &Shape,
    pose: &Pose,
    robot: &Point,
) -> Option<CellIndex> {
    let mut best: Option<(CellIndex, f64, f64)> = None;
    for row in 1..grid.rows.saturating_sub(1) {
        for column in 1..grid.columns.saturating_sub(1) {
            let cell = grid.index(column, row);
            if blocked[cell] || obstacle_potential[cell] > FREE_PLACE_POTENTIAL {
                continue;
            }
            let centre = grid.centre(cell);
            let distance = signed_distance(shape, pose, &centre);
            let to_robot = (centre - robot).norm_squared();
            let better = match best {
                None => true,
                Some((_, best_distance, best_to_robot)) => {
                    distance < best_distance - TIE_TOLERANCE
                        || (distance <= best_distance + TIE_TOLERANCE && to_robot < best_to_robot)
                }
            };
            if better {
                best = Some((cell, distance, to_robot));
            }
        }
    }
    best.map(|(cell, _, _)| cell)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Aabb;

    fn grid() -> Grid {
        let map = Aabb {
            min: Point::new(0.0, 0.0),
            max: Point::new(1.0, 1.0),
        };
        Grid::covering(&map, 0.1).unwrap()
    }

    #[test]
    fn equal_minima_go_to_the_cell_nearest_the_robot() {
        let grid = grid();
        let mut potential = vec![0.0; grid.len()];
        let left = grid.index(2, 5);
        let right = grid.index(7, 5);
        potential[left] = -1.0;
        potential[right] = -1.0 + 1e-12;
        let blocked = vec![false; grid.len()];
        assert_eq!(
            field_minimum(&grid, &potential, &blocked, &Point::new(0.9, 0.5)),
            Some(right)
        );
        assert_eq!(
            field_minimum(&grid, &potential, &blocked, &Point::new(0.1, 0.5)),
            Some(left)
        );
        potential[left] = -1.1;
        assert_eq!(
            field_minimum(&grid, &potential, &blocked, &Point::new(0.9, 0.5)),
            Some(left)
        );
    }

    /// The definition, cell by cell, without the row skip.
    fn minimum_by_definition(
        grid: &Grid,
        potential: &[f64],
        blocked: &[bool],
        robot: &Point,
    ) -> Option<CellIndex> {
        let mut best: Option<(CellIndex, f64, f64)> = None;
        for row in 1..grid.rows.saturating_sub(1) {
            for column in 1..grid.columns.saturating_sub(1) {
                let cell = grid.index(column, row);
                if blocked[cell] {
                    continue;
                }
                let value = potential[cell];
                let distance = (grid.centre(cell) - robot).norm_squared();
                best = match best {
                    Some((_, v, _)) if value > v + TIE_TOLERANCE => best,
                    Some((_, v, d)) if value >= v - TIE_TOLERANCE => {
                        if distance < d {
                            Some((cell, value.min(v), distance))
                        } else {
                            best
                        }
                    }
                    _ => Some((cell, value, distance)),
                };
            }
        }
        best.map(|(cell, _, _)| cell)
    }

    proptest::proptest! {
        /// Skipping rows changes nothing, ties within the tolerance and chains of them included.
        #[test]
        fn row_skipping_finds_the_defined_minimum(
            columns in 1usize..30,
            rows in 1usize..30,
            seed in proptest::prelude::any::<u64>(),
            levels in 1u32..6,
            blocked_share in 0.0f64..0.9,
        ) {
            let max = Point::new(columns as f64 * 0.1, rows as f64 * 0.1);
            let map = Aabb { min: Point::new(0.0, 0.0), max };
            let grid = Grid::covering(&map, 0.1).unwrap();
            let mut next = crate::mpf::uniform_sequence(seed);
            // Few distinct levels, each spread by less than the tolerance: many ties.
            let (potential, blocked): (Vec<f64>, Vec<bool>) = (0..grid.len())
                .map(|_| {
                    let level = (next() * levels as f64) as u32 as f64;
                    (-level + next() * 2.0 * TIE_TOLERANCE, next() < blocked_share)
                })
                .unzip();
            let robot = Point::new(next() * columns as f64 * 0.1, next() * rows as f64 * 0.1);
            proptest::prop_assert_eq!(
                field_minimum(&grid, &potential, &blocked, &robot),
                minimum_by_definition(&grid, &potential, &blocked, &robot)
            );
        }
    }

    #[test]
    fn blocked_cells_are_never_the_minimum() {
        let grid = grid();
        let mut potential = vec![0.0; grid.len()];
        let cell = grid.index(4, 4);
        potential[cell] = -5.0;
        let mut blocked = vec![true; grid.len()];
        assert_eq!(
            field_minimum(&grid, &potential, &blocked, &Point::new(0.5, 0.5)),
            None
        );
        blocked[cell] = false;
        assert_eq!(
            field_minimum(&grid, &potential, &blocked, &Point::new(0.5, 0.5)),
            Some(cell)
        );
    }

    #[test]
    fn fallback_is_the_free_cell_nearest_the_table() {
        let grid = grid();
        let potential = vec![0.0; grid.len()];
        let mut blocked = vec![false; grid.len()];
        let table = Pose::new(0.5, 0.5, 0.0);
        let shape = Shape::Rect {
            length: 0.4,
            width: 0.2,
        };
        for cell in 0..grid.len() {
            blocked[cell] = signed_distance(&shape, &table, &grid.centre(cell)) < 0.15;
        }
        let cell = nearest_free_place(
            &grid,
            &potential,
            &blocked,
            &shape,
            &table,
            &Point::new(0.5, 0.05),
        )
        .unwrap();
        let centre = grid.centre(cell);
        assert!(centre.y < 0.5, "on the robot's side: {centre:?}");
        assert!((signed_distance(&shape, &table, &centre) - 0.15).abs() < 0.1);
    }
}
