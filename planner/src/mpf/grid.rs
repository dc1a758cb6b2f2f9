//! The regular grid the potential field and the path search live on.

use crate::geometry::{Aabb, Point};

/// Default cell size, metres (issue: 0.05 m).
pub const DEFAULT_RESOLUTION: f64 = 0.05;
/// Most cells a grid may have (cell indices are stored as `u32` by the path search).
pub const MAX_CELLS: usize = 1 << 26;

/// Index of a cell: `row · columns + column`, row 0 at the map's lower edge.
pub type CellIndex = usize;

/// Why a grid cannot be laid over a map.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum GridError {
    /// The resolution is not a positive finite number.
    #[error("the grid resolution {0} m is not positive")]
    BadResolution(f64),
    /// The map rectangle is empty or not finite.
    #[error("the map rectangle is empty")]
    EmptyMap,
    /// The grid would have more than [`MAX_CELLS`] cells.
    #[error("the grid would have {0} cells, more than the {MAX_CELLS} allowed")]
    TooLarge(usize),
}

/// A grid of square cells covering a map rectangle from its lower-left corner; the last row and
/// column may reach past the map's upper and right edges by less than one cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    /// Lower-left corner of cell 0, map frame.
    pub origin: Point,
    /// Cell size, metres.
    pub resolution: f64,
    /// Cells per row.
    pub columns: usize,
    /// Rows.
    pub rows: usize,
}

impl Grid {
    /// The grid covering `map` with cells of `resolution` metres.
    pub fn covering(map: &Aabb, resolution: f64) -> Result<Self, GridError> {
        if !(resolution.is_finite() && resolution > 0.0) {
            return Err(GridError::BadResolution(resolution));
        }
        let extent = map.max - map.min;
        if !(extent.x.is_finite() && extent.y.is_finite() && extent.x > 0.0 && extent.y > 0.0) {
            return Err(GridError::EmptyMap);
        }
        // A map that is a whole number of cells wide must not get an extra column from rounding.
        let count = |length: f64| ((length / resolution) - 1e-9).ceil().max(1.0);
        let (columns, rows) = (count(extent.x), count(extent.y));
        let cells = columns * rows;
        if cells > MAX_CELLS as f64 {
            return Err(GridError::TooLarge(cells.min(usize::MAX as f64) as usize));
        }
        Ok(Self {
            origin: map.min,
            resolution,
            columns: columns as usize,
            rows: rows as usize,
        })
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.columns * self.rows
    }

    /// True when the grid has no cells (never for a grid from [`Grid::covering`]).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The index of the cell in `column`, `row`.
    #[inline]
    pub fn index(&self, column: usize, row: usize) -> CellIndex {
        row * self.columns + column
    }

    /// The column and row of a cell.
    #[inline]
    pub fn column_row(&self, cell: CellIndex) -> (usize, usize) {
        (cell % self.columns, cell / self.columns)
    }

    /// The centre of a cell, map frame.
    #[inline]
    pub fn centre(&self, cell: CellIndex) -> Point {
        let (column, row) = self.column_row(cell);
        Point::new(
            self.origin.x + (column as f64 + 0.5) * self.resolution,
            self.origin.y + (row as f64 + 0.5) * self.resolution,
        )
    }

    /// The cell containing `point`, or `None` when it lies outside the grid (or is not finite).
    pub fn cell_at(&self, point: &Point) -> Option<CellIndex> {
        let column = ((point.x - self.origin.x) / self.resolution).floor();
        let row = ((point.y - self.origin.y) / self.resolution).floor();
        let inside = column >= 0.0 && row >= 0.0 && column < self.columns as f64 && row < self.rows as f64;
        inside.then(|| self.index(column as usize, row as usize))
    }

    /// True for the cells of the outermost ring, which the path search never enters (they lie
    /// within half a cell of the map border, inside any robot footprint's clearance).
    #[inline]
    pub fn is_frame(&self, cell: CellIndex) -> bool {
        let (column, row) = self.column_row(cell);
        column == 0 || row == 0 || column + 1 == self.columns || row + 1 == self.rows
    }

    /// The inclusive column and row ranges of the cells whose centres may lie within `radius`
    /// of `centre`, clipped to the grid; `None` when no cell does.
    pub fn window(&self, centre: &Point, radius: f64) -> Option<((usize, usize), (usize, usize))> {
        let low_x = ((centre.x - radius - self.origin.x) / self.resolution - 0.5)
            .ceil()
            .max(0.0);
        let high_x = ((centre.x + radius - self.origin.x) / self.resolution - 0.5).floor();
        let low_y = ((centre.y - radius - self.origin.y) / self.resolution - 0.5)
            .ceil()
            .max(0.0);
        let high_y = ((centre.y + radius - self.origin.y) / self.resolution - 0.5).floor();
        let high_x = high_x.min(self.columns as f64 - 1.0);
        let high_y = high_y.min(self.rows as f64 - 1.0);
        if !(low_x <= high_x && low_y <= high_y) {
            return None;
        }
        Some((
            (low_x as usize, high_x as usize),
            (low_y as usize, high_y as usize),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(x: f64, y: f64) -> Aabb {
        Aabb {
            min: Point::new(-1.0, 2.0),
            max: Point::new(-1.0 + x, 2.0 + y),
        }
    }

    #[test]
    fn whole_number_of_cells_gets_no_extra_column() {
        let grid = Grid::covering(&map(10.0, 10.0), 0.05).unwrap();
        assert_eq!((grid.columns, grid.rows), (200, 200));
        let grid = Grid::covering(&map(1.01, 0.3), 0.1).unwrap();
        assert_eq!((grid.columns, grid.rows), (11, 3));
    }

    #[test]
    fn cell_round_trip_and_outside_points() {
        let grid = Grid::covering(&map(2.0, 1.0), 0.1).unwrap();
        for cell in [0, 7, 19, 20, grid.len() - 1] {
            assert_eq!(grid.cell_at(&grid.centre(cell)), Some(cell));
        }
        assert_eq!(grid.cell_at(&Point::new(-1.01, 2.5)), None);
        assert_eq!(grid.cell_at(&Point::new(0.0, 3.01)), None);
        assert_eq!(grid.cell_at(&Point::new(f64::NAN, 2.5)), None);
        assert!(grid.is_frame(0) && grid.is_frame(grid.index(19, 4)) && !grid.is_frame(grid.index(1, 1)));
    }

    #[test]
    fn window_holds_every_cell_within_the_radius() {
        let grid = Grid::covering(&map(3.0, 3.0), 0.1).unwrap();
        let centre = Point::new(0.23, 3.61);
        let ((x0, x1), (y0, y1)) = grid.window(&centre, 0.5).unwrap();
        for cell in 0..grid.len() {
            let (column, row) = grid.column_row(cell);
            let inside_window = (x0..=x1).contains(&column) && (y0..=y1).contains(&row);
            if (grid.centre(cell) - centre).norm() <= 0.5 {
                assert!(inside_window);
            }
        }
        assert_eq!(grid.window(&Point::new(10.0, 10.0), 0.5), None);
    }

    #[test]
    fn degenerate_maps_and_resolutions_are_errors() {
        assert_eq!(Grid::covering(&map(0.0, 1.0), 0.1), Err(GridError::EmptyMap));
        assert_eq!(
            Grid::covering(&map(1.0, 1.0), 0.0),
            Err(GridError::BadResolution(0.0))
        );
        assert!(matches!(
            Grid::covering(&map(1e4, 1e4), 0.01),
            Err(GridError::TooLarge(_))
        ));
    }
}
