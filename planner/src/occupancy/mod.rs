//! Occupancy-grid maps: the static map of a real robot, as SLAM makes it (DESIGN.md §4).
//!
//! An [`OccupancyGrid`] holds cells with the values of ROS's `nav_msgs/OccupancyGrid`: −1 unknown,
//! 0 (free) to 100 (occupied). Row 0 is the bottom row, cell `(0, 0)`'s lower-left corner stands
//! at the origin pose, columns run along the origin's x axis. [`load_map`] reads a nav2
//! `map_server` YAML file and its PGM or PNG image ([`load`]); [`OccupancyGrid::from_cells`]
//! takes cells from elsewhere (the `map` topic).
//!
//! **Planning rule.** A cell *blocks* when it is unknown or its value is at least
//! [`BLOCKED_FROM`] (50): trinary maps (0, 100, −1) block exactly their occupied and unknown
//! cells; scale maps block the upper half of the uncertain band between the thresholds; space
//! outside the grid blocks too. Unknown space is never planned through.
//!
//! **Clearance** comes from an exact Euclidean distance transform of the blocked cells
//! (Felzenszwalb & Huttenlocher's lower-envelope algorithm, with the nearest blocked cell per
//! cell). The clearance of a point is its exact distance to the square of the nearest blocked
//! cell found at its own cell and the eight around it, and to the grid's edge: the nearest blocked
//! cell of a point is, in every map, one of the nine cells' nearest but in contrived ties one
//! resolution apart; the answer never exceeds the true distance by more than that rare tie's
//! difference. Segments are swept by sphere tracing on that clearance (steps of the clearance
//! beyond the radius, at least [`MIN_SWEEP_STEP`] of a cell), so a sweep is exact up to half of
//! that step (1.6 mm at 5 cm cells).
//!
//! **Speckle.** SLAM leaves isolated occupied cells in free space. Each is a Voronoi site of its
//! own and would surround itself with diagram edges; [`OccupancyGrid::components`] finds the
//! 8-connected blocked components, and the movement graph takes only components of more than
//! `speckle_max_cells` cells as diagram sites, with tangent nodes around the small ones. Every
//! blocked cell, speckle included, stays an obstacle for clearance: nothing is planned through a
//! speckle, it is only not a site of the diagram.
//!
//! **Sites.** [`OccupancyGrid::boundary_points`] leaves out the boundary cells that cannot be
//! the nearest site of any place where the robot's disc fits (free space too narrow for it,
//! such as the depot's grey band outside its walls): the diagram where the robot fits is the
//! same without them, and the triangulation has half the sites on the depot.

use std::sync::Arc;

// The collision world (`crate::geometry`) holds a grid, so this module sits below it and names
// nalgebra's types itself rather than importing geometry's aliases (the same types).
/// A point in the map frame, metres (`crate::geometry::Point`).
type Point = nalgebra::Point2<f64>;
type Vector = nalgebra::Vector2<f64>;

pub mod load;

pub use load::{load_map, MapError, MapErrorKind};

/// Smallest cell value that blocks planning (unknown, −1, blocks as well).
pub const BLOCKED_FROM: i8 = 50;

/// Value of an unknown cell (`nav_msgs/OccupancyGrid`).
pub const UNKNOWN: i8 = -1;

/// Smallest step of a segment sweep, in cells (1/16: 3 mm at 5 cm cells).
pub const MIN_SWEEP_STEP: f64 = 1.0 / 16.0;

/// Why cells could not become an [`OccupancyGrid`].
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum GridError {
    /// Width or height is 0.
    #[error("the grid is empty ({width} × {height} cells)")]
    Empty {
        /// Columns.
        width: usize,
        /// Rows.
        height: usize,
    },
    /// More cells than [`crate::limits::MAX_GRID_CELLS`] or a side over
    /// [`crate::limits::MAX_GRID_SIDE`].
    #[error("the grid has {width} × {height} cells, more than the limit of {max_side} a side and {max_cells} in all")]
    TooLarge {
        /// Columns.
        width: usize,
        /// Rows.
        height: usize,
        /// The side limit.
        max_side: usize,
        /// The cell-count limit.
        max_cells: usize,
    },
    /// The cell count is not width × height.
    #[error("{cells} cells given for {width} × {height}")]
    SizeMismatch {
        /// Columns.
        width: usize,
        /// Rows.
        height: usize,
        /// Cells given.
        cells: usize,
    },
    /// The resolution is not a finite number within the limits.
    #[error("resolution {0} m is not within {min}–{max} m", min = crate::limits::MIN_GRID_RESOLUTION, max = crate::limits::MAX_GRID_RESOLUTION)]
    Resolution(f64),
    /// The origin is not finite or lies beyond [`crate::limits::MAX_COORDINATE`].
    #[error("origin ({0}, {1}, {2}) is not finite or lies beyond the coordinate limit")]
    Origin(f64, f64, f64),
    /// A cell value is neither −1 nor in 0..=100.
    #[error("cell {index} has value {value}, not −1 (unknown) or 0–100")]
    CellValue {
        /// Index of the cell, row-major from the bottom row.
        index: usize,
        /// Its value.
        value: i8,
    },
    /// The grid's extent breaks the map limits (side or area).
    #[error("the grid covers {side_x:.1} × {side_y:.1} m, beyond the map limits")]
    Extent {
        /// Extent along x of the bounding box, metres.
        side_x: f64,
        /// Extent along y, metres.
        side_y: f64,
    },
}

/// An 8-connected component of blocked cells.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Component {
    /// Number of cells.
    pub cells: usize,
    /// Lowest column and row.
    pub min: (usize, usize),
    /// Highest column and row.
    pub max: (usize, usize),
}

/// An occupancy grid ready for planning: its cells, and the distance transform of its blocked
/// cells. Cheap to share: planners hold it behind an [`Arc`].
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyGrid {
    width: usize,
    height: usize,
    resolution: f64,
    origin: [f64; 3],
    cells: Vec<i8>,
    /// Per cell: index of the nearest blocked cell (by centre), `u32::MAX` when none is.
    nearest: Vec<u32>,
    components: Vec<Component>,
    /// Per cell: the component it belongs to, `u32::MAX` when free.
    component_of: Vec<u32>,
    /// [`OccupancyGrid::boundary_points`] of every component, made once with the grid (off
    /// the control loop): a follower's known obstacles.
    outline: Vec<Point>,
    /// Blocked cells with a free 4-neighbour, row-major: the candidates of
    /// [`OccupancyGrid::boundary_points`].
    boundary_cells: Vec<u32>,
    /// `(sin, cos)` of the origin's yaw, taken once rather than at every query.
    rotation: (f64, f64),
}

impl OccupancyGrid {
    /// A grid from `nav_msgs/OccupancyGrid` cells (row-major, bottom row first), validated against
    /// [`crate::limits`].
    ///
    /// ```
    /// use planner::geometry::Point;
    /// use planner::occupancy::OccupancyGrid;
    /// // 4 × 3 cells of 1 m, one occupied cell at column 2, row 1.
    /// let mut cells = vec![0i8; 12];
    /// cells[4 + 2] = 100;
    /// let grid = OccupancyGrid::from_cells(4, 3, 1.0, [0.0, 0.0, 0.0], cells).unwrap();
    /// assert!(grid.blocked_at(&Point::new(2.5, 1.5)));
    /// assert!((grid.clearance(&Point::new(0.5, 1.5)) - 0.5).abs() < 1e-12);
    /// ```
    pub fn from_cells(
        width: usize,
        height: usize,
        resolution: f64,
        origin: [f64; 3],
        cells: Vec<i8>,
    ) -> Result<Self, GridError> {
        use crate::limits::{MAX_COORDINATE, MAX_GRID_CELLS, MAX_GRID_SIDE, MAX_MAP_AREA, MAX_MAP_SIDE};
        if width == 0 || height == 0 {
            return Err(GridError::Empty { width, height });
        }
        if width > MAX_GRID_SIDE || height > MAX_GRID_SIDE || width.saturating_mul(height) > MAX_GRID_CELLS {
            return Err(GridError::TooLarge {
                width,
                height,
                max_side: MAX_GRID_SIDE,
                max_cells: MAX_GRID_CELLS,
            });
        }
        if cells.len() != width * height {
            return Err(GridError::SizeMismatch {
                width,
                height,
                cells: cells.len(),
            });
        }
        if !(resolution.is_finite()
            && (crate::limits::MIN_GRID_RESOLUTION..=crate::limits::MAX_GRID_RESOLUTION)
                .contains(&resolution))
        {
            return Err(GridError::Resolution(resolution));
        }
        let [x, y, yaw] = origin;
        if !(x.is_finite() && y.is_finite() && yaw.is_finite())
            || x.abs() > MAX_COORDINATE
            || y.abs() > MAX_COORDINATE
            || yaw.abs() > 100.0
        {
            return Err(GridError::Origin(x, y, yaw));
        }
        if let Some(index) = cells
            .iter()
            .position(|&v| !(v == UNKNOWN || (0..=100).contains(&v)))
        {
            return Err(GridError::CellValue {
                index,
                value: cells[index],
            });
        }
        let mut grid = Self {
            width,
            height,
            resolution,
            origin,
            cells,
            nearest: Vec::new(),
            components: Vec::new(),
            component_of: Vec::new(),
            outline: Vec::new(),
            boundary_cells: Vec::new(),
            rotation: yaw.sin_cos(),
        };
        let (min, max) = grid.bounds();
        let (side_x, side_y) = (max.x - min.x, max.y - min.y);
        if side_x > MAX_MAP_SIDE || side_y > MAX_MAP_SIDE || side_x * side_y > MAX_MAP_AREA {
            return Err(GridError::Extent { side_x, side_y });
        }
        grid.nearest = nearest_blocked(&grid);
        (grid.components, grid.component_of) = blocked_components(&grid);
        grid.boundary_cells = boundary_cells(&grid);
        grid.outline = grid.boundary_points(0, 0.0);
        Ok(grid)
    }

    /// Every blocked cell with a free 4-neighbour, speckle included, and the cells beyond the
    /// grid's free edge cells: [`OccupancyGrid::boundary_points`]`(0, 0.0)`, made with the grid.
    pub fn outline(&self) -> &[Point] {
        &self.outline
    }

    /// The grid behind an [`Arc`], as the world and the collision world hold it.
    pub fn shared(self) -> Arc<Self> {
        Arc::new(self)
    }

    /// Columns.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Rows.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Side of a cell, metres.
    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// Pose `[x, y, yaw]` of cell `(0, 0)`'s lower-left corner in the map frame.
    pub fn origin(&self) -> [f64; 3] {
        self.origin
    }

    /// Cell values, row-major, bottom row first.
    pub fn cells(&self) -> &[i8] {
        &self.cells
    }

    /// Value of the cell at column `column`, row `row`.
    pub fn value(&self, column: usize, row: usize) -> i8 {
        self.cells[row * self.width + column]
    }

    /// True when the cell with this index blocks planning (see the [module docs](self)).
    pub fn blocks(&self, index: usize) -> bool {
        let value = self.cells[index];
        value == UNKNOWN || value >= BLOCKED_FROM
    }

    /// The 8-connected blocked components, in order of their first cell (row-major).
    pub fn components(&self) -> &[Component] {
        &self.components
    }

    /// The component of the blocked cell with this index; `None` for a free cell.
    pub fn component_of(&self, index: usize) -> Option<usize> {
        let component = self.component_of[index];
        (component != u32::MAX).then_some(component as usize)
    }

    /// The lower and upper corner of the box around the grid in the map frame.
    pub fn bounds(&self) -> (Point, Point) {
        let corners = self.corners();
        let (mut min, mut max) = (corners[0], corners[0]);
        for corner in &corners[1..] {
            min = Point::new(min.x.min(corner.x), min.y.min(corner.y));
            max = Point::new(max.x.max(corner.x), max.y.max(corner.y));
        }
        (min, max)
    }

    /// The grid's corners in the map frame, counter-clockwise from the origin.
    pub fn corners(&self) -> [Point; 4] {
        let (w, h) = (
            self.width as f64 * self.resolution,
            self.height as f64 * self.resolution,
        );
        [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)].map(|(x, y)| self.to_map(x, y))
    }

    /// A point of the grid frame (metres from the origin along its axes) in the map frame.
    pub fn to_map(&self, x: f64, y: f64) -> Point {
        let (sin, cos) = self.rotation;
        Point::new(self.origin[0], self.origin[1]) + Vector::new(cos * x - sin * y, sin * x + cos * y)
    }

    /// The centre of a cell in the map frame.
    pub fn cell_centre(&self, column: usize, row: usize) -> Point {
        self.to_map(
            (column as f64 + 0.5) * self.resolution,
            (row as f64 + 0.5) * self.resolution,
        )
    }

    /// A map point in the grid frame, metres.
    fn to_grid(&self, point: &Point) -> (f64, f64) {
        let (sin, cos) = self.rotation;
        let relative = point - Point::new(self.origin[0], self.origin[1]);
        (
            cos * relative.x + sin * relative.y,
            -sin * relative.x + cos * relative.y,
        )
    }

    /// The cell `(column, row)` containing a map point, `None` outside the grid.
    pub fn cell_at(&self, point: &Point) -> Option<(usize, usize)> {
        let (x, y) = self.to_grid(point);
        let (column, row) = ((x / self.resolution).floor(), (y / self.resolution).floor());
        (column >= 0.0 && row >= 0.0 && column < self.width as f64 && row < self.height as f64)
            .then_some((column as usize, row as usize))
    }

    /// True when the point lies in a blocked cell or outside the grid.
    pub fn blocked_at(&self, point: &Point) -> bool {
        self.cell_at(point)
            .is_none_or(|(column, row)| self.blocks(row * self.width + column))
    }

    /// Distance from a map point to the nearest blocked cell or the grid's edge, metres; 0 in a
    /// blocked cell and outside the grid. See the [module docs](self) for its accuracy.
    pub fn clearance(&self, point: &Point) -> f64 {
        let (x, y) = self.to_grid(point);
        let res = self.resolution;
        let (column, row) = ((x / res).floor(), (y / res).floor());
        if !(column >= 0.0 && row >= 0.0 && column < self.width as f64 && row < self.height as f64) {
            return 0.0;
        }
        let (column, row) = (column as usize, row as usize);
        if self.blocks(row * self.width + column) {
            return 0.0;
        }
        let edge = x
            .min(self.width as f64 * res - x)
            .min(y)
            .min(self.height as f64 * res - y)
            .max(0.0);
        // Squared distances, one square root at the end (`hypot` per candidate was a quarter
        // of the depot's movement-graph build).
        let mut best_squared = edge * edge;
        let mut last = u32::MAX;
        for r in row.saturating_sub(1)..(row + 2).min(self.height) {
            for c in column.saturating_sub(1)..(column + 2).min(self.width) {
                let nearest = self.nearest[r * self.width + c];
                if nearest == u32::MAX || nearest == last {
                    continue;
                }
                last = nearest;
                let (nc, nr) = (
                    (nearest as usize % self.width) as f64,
                    (nearest as usize / self.width) as f64,
                );
                let dx = (nc * res - x).max(x - (nc + 1.0) * res).max(0.0);
                let dy = (nr * res - y).max(y - (nr + 1.0) * res).max(0.0);
                best_squared = best_squared.min(dx * dx + dy * dy);
            }
        }
        best_squared.sqrt()
    }

    /// True when a disc of `radius` swept from `from` to `to` keeps clear of every blocked cell
    /// and inside the grid (sphere tracing; see the [module docs](self)).
    pub fn segment_free(&self, from: &Point, to: &Point, radius: f64) -> bool {
        let length = (to - from).norm();
        let step = MIN_SWEEP_STEP * self.resolution;
        let mut travelled = 0.0;
        loop {
            let t = if length > 0.0 {
                (travelled / length).min(1.0)
            } else {
                1.0
            };
            let point = from + (to - from) * t;
            let clearance = self.clearance(&point);
            // A zero radius (line of sight) still needs the point off blocked cells.
            if clearance < radius || (radius <= 0.0 && clearance <= 0.0) {
                return false;
            }
            if t >= 1.0 {
                return true;
            }
            travelled += (clearance - radius).max(step);
        }
    }

    /// Distance along the ray from `origin` in the unit `direction` to the first blocked cell or
    /// the grid's edge, up to `max_range`: `None` when nothing is hit within it, 0 when `origin`
    /// is in a blocked cell or outside the grid. Cell by cell (Amanatides & Woo's traversal), so
    /// the cost grows with the range in cells, not with the grid.
    pub fn cast_ray(&self, origin: &Point, direction: &Vector, max_range: f64) -> Option<f64> {
        let (x, y) = self.to_grid(origin);
        let (sin, cos) = self.rotation;
        let (dx, dy) = (
            cos * direction.x + sin * direction.y,
            -sin * direction.x + cos * direction.y,
        );
        let res = self.resolution;
        let (mut column, mut row) = ((x / res).floor(), (y / res).floor());
        let inside = |c: f64, r: f64| c >= 0.0 && r >= 0.0 && c < self.width as f64 && r < self.height as f64;
        if !inside(column, row) || self.blocks(row as usize * self.width + column as usize) {
            return Some(0.0);
        }
        let step = |d: f64| if d > 0.0 { 1.0 } else { -1.0 };
        let (step_x, step_y) = (step(dx), step(dy));
        // Ray length to the next vertical / horizontal cell line, and between two of them.
        let next = |p: f64, cell: f64, d: f64| {
            if d.abs() < 1e-15 {
                f64::INFINITY
            } else {
                let line = if d > 0.0 { (cell + 1.0) * res } else { cell * res };
                (line - p) / d
            }
        };
        let (mut t_x, mut t_y) = (next(x, column, dx), next(y, row, dy));
        let delta = |d: f64| {
            if d.abs() < 1e-15 {
                f64::INFINITY
            } else {
                res / d.abs()
            }
        };
        let (delta_x, delta_y) = (delta(dx), delta(dy));
        loop {
            let t = if t_x < t_y {
                column += step_x;
                let t = t_x;
                t_x += delta_x;
                t
            } else {
                row += step_y;
                let t = t_y;
                t_y += delta_y;
                t
            };
            if t > max_range {
                return None;
            }
            if !inside(column, row) || self.blocks(row as usize * self.width + column as usize) {
                return Some(t.max(0.0));
            }
        }
    }

    /// The Voronoi sites of the movement graph: blocked cells on the boundary of components of
    /// more than `speckle_max_cells` cells (those with a free 4-neighbour), as their centres in
    /// the map frame, row-major; then, for each free cell on the grid's edge, the centre of the
    /// cell beyond it (outside the grid is blocked), row-major. Of these, only the sites that
    /// can be the nearest site of a point with a clearance of at least `fit_radius` are listed
    /// (all of them when `fit_radius` is below 1.21 cells).
    ///
    /// **Which sites can matter.** The movement graph keeps only Voronoi vertices where a disc
    /// of `fit_radius` R fits, and the diagram there is the same without the sites that are
    /// nobody's nearest site there. Let p be such a point and s its nearest site. A cell
    /// centre is at least half a cell further than the cell's square, so s is at least
    /// R − 0.5 cells from p (the clearance's rare tie error, below a cell, included). Let q be
    /// the point of the segment p–s at ρ = R − 0.5 cells from s: the segment lies in the
    /// Voronoi cell of s, so q's nearest site is s, and the centre of q's cell c lies within
    /// ρ + 0.71 cells of s and at least ρ − 0.71 cells from every site. The nearest blocked
    /// centre of a free cell is a boundary cell (the cell one step from it towards c is nearer
    /// still, so it is free), hence a site unless it is speckle; a blocked cell in line with c
    /// on the grid's edge is nearer c than the cell beyond it. So c has speckle as its nearest
    /// blocked cell, or its nearest blocked centre and the centre of the nearest cell beyond
    /// the edge are both at least ρ − 0.71 cells away.
    /// A site is kept when some cell within ρ + 0.71 cells of it passes that test (q lies in
    /// the grid unless the segment leaves it through a speckle cell on the edge: with speckle
    /// there, every cell beyond the edge is kept). On the
    /// depot this leaves out most of the grey band outside the walls (free by map_server's
    /// rule, up to 10 cells wide) and the walls' outer side: sites that only cost
    /// triangulation time. Every node and edge is still checked against the grid's clearance.
    pub fn boundary_points(&self, speckle_max_cells: usize, fit_radius: f64) -> Vec<Point> {
        let (width, height) = (self.width, self.height);
        let res = self.resolution;
        let is_speckle = |index: usize| {
            let component = self.component_of[index];
            component != u32::MAX && self.components[component as usize].cells <= speckle_max_cells
        };
        // In cells: ρ, the test's distance and the reach of the scan round a site, each rounded
        // towards keeping a site.
        let rho = fit_radius / res - 0.5;
        let half_diagonal = std::f64::consts::FRAC_1_SQRT_2;
        let (threshold, reach) = (rho - half_diagonal - 1e-9, rho + half_diagonal + 1e-9);
        let filter = threshold > 0.0;
        let threshold_squared = threshold * threshold;
        let passes = |index: usize| {
            let (column, row) = (index % width, index / width);
            let nearest = self.nearest[index];
            if nearest == u32::MAX {
                return true;
            }
            if is_speckle(nearest as usize) {
                return true;
            }
            // To the centre of the nearest cell beyond the edge (a site when the cell inside is
            // free, else that blocked cell is a nearer blocked centre).
            let beyond = column.min(width - 1 - column).min(row).min(height - 1 - row) as f64 + 1.0;
            let (dc, dr) = (
                (nearest as usize % width) as f64 - column as f64,
                (nearest as usize / width) as f64 - row as f64,
            );
            beyond >= threshold && dc * dc + dr * dr >= threshold_squared
        };
        // Cell offsets within the reach, farthest first: a passing cell whose nearest blocked
        // cell is no speckle lies at least `threshold` from the site, so most kept sites stop
        // early.
        let span = reach.max(0.0).floor() as i64;
        let mut offsets: Vec<(i64, i64)> = (-span..=span)
            .flat_map(|dr| (-span..=span).map(move |dc| (dc, dr)))
            .filter(|&(dc, dr)| ((dc * dc + dr * dr) as f64) <= reach * reach)
            .collect();
        offsets.sort_by_key(|&(dc, dr)| std::cmp::Reverse(dc * dc + dr * dr));
        // Per cell: 0 not tested yet, 1 fails, 2 passes (the scans round neighbouring sites
        // overlap).
        let mut tested = vec![0u8; if filter { width * height } else { 0 }];
        // `(column, row)` may lie one cell outside the grid (the cells beyond its edge).
        let mut matters = |column: i64, row: i64| {
            !filter
                || offsets.iter().any(|&(dc, dr)| {
                    let (c, r) = (column + dc, row + dr);
                    if c < 0 || r < 0 || c as usize >= width || r as usize >= height {
                        return false;
                    }
                    let index = r as usize * width + c as usize;
                    if tested[index] == 0 {
                        tested[index] = 1 + u8::from(passes(index));
                    }
                    tested[index] == 2
                })
        };
        let mut points = Vec::new();
        for &cell in &self.boundary_cells {
            let index = cell as usize;
            if is_speckle(index) {
                continue;
            }
            let (column, row) = (index % width, index / width);
            if matters(column as i64, row as i64) {
                points.push(self.cell_centre(column, row));
            }
        }
        // A segment from a place where the disc fits may leave the grid through a speckle cell
        // on its edge at a grazing angle, where the argument gives no cell to test: with such
        // speckle every cell beyond the edge stays a site.
        let edge_speckle = self.speckle(speckle_max_cells).any(|component| {
            component.min.0 == 0
                || component.min.1 == 0
                || component.max.0 + 1 == width
                || component.max.1 + 1 == height
        });
        let mut push_beyond = |column: usize, row: usize| {
            if self.blocks(row * width + column) {
                return;
            }
            let (c, r) = (column as i64, row as i64);
            let beyond = [
                (column == 0, c - 1, r),
                (column + 1 == width, c + 1, r),
                (row == 0, c, r - 1),
                (row + 1 == height, c, r + 1),
            ];
            for (on_edge, x, y) in beyond {
                if on_edge && (edge_speckle || matters(x, y)) {
                    points.push(self.to_map((x as f64 + 0.5) * res, (y as f64 + 0.5) * res));
                }
            }
        };
        for row in 0..height {
            if row == 0 || row + 1 == height {
                (0..width).for_each(|column| push_beyond(column, row));
            } else {
                push_beyond(0, row);
                if width > 1 {
                    push_beyond(width - 1, row);
                }
            }
        }
        points
    }

    /// The components of at most `speckle_max_cells` cells: the speckle the diagram leaves out.
    pub fn speckle(&self, speckle_max_cells: usize) -> impl Iterator<Item = &Component> {
        self.components
            .iter()
            .filter(move |c| c.cells <= speckle_max_cells)
    }
}

/// Per cell, the index of the nearest blocked cell by centre distance (exact Euclidean feature
/// transform: one pass of the 1-D lower envelope of parabolas along each column, then along each
/// row; Felzenszwalb & Huttenlocher, "Distance transforms of sampled functions", 2012).
fn nearest_blocked(grid: &OccupancyGrid) -> Vec<u32> {
    let (width, height) = (grid.width, grid.height);
    let infinite = f64::INFINITY;
    // Pass 1, along columns: per cell, the row of the nearest blocked cell in its column.
    let mut column_row = vec![u32::MAX; width * height];
    let mut column_distance = vec![infinite; width * height];
    let mut f = vec![0.0; height.max(width)];
    let mut envelope = Envelope::new(height.max(width));
    for column in 0..width {
        for row in 0..height {
            f[row] = if grid.blocks(row * width + column) {
                0.0
            } else {
                infinite
            };
        }
        envelope.solve(&f[..height], |row, source, distance| {
            column_row[row * width + column] = if distance.is_finite() {
                source as u32
            } else {
                u32::MAX
            };
            column_distance[row * width + column] = distance;
        });
    }
    // Pass 2, along rows, over the squared column distances.
    let mut nearest = vec![u32::MAX; width * height];
    for row in 0..height {
        f[..width].copy_from_slice(&column_distance[row * width..(row + 1) * width]);
        envelope.solve(&f[..width], |column, source, distance| {
            if distance.is_finite() {
                let source_row = column_row[row * width + source];
                nearest[row * width + column] = source_row * width as u32 + source as u32;
            }
        });
    }
    nearest
}

/// The lower envelope of parabolas `(q − p)² + f(p)` for one line of cells.
struct Envelope {
    vertex: Vec<usize>,
    boundary: Vec<f64>,
}

impl Envelope {
    fn new(length: usize) -> Self {
        Self {
            vertex: vec![0; length],
            boundary: vec![0.0; length + 1],
        }
    }

    /// Calls `out(q, p, d)` for every cell `q`: `p` the cell whose parabola is lowest at `q`,
    /// `d = (q − p)² + f(p)`; `d` is infinite when every `f` is.
    fn solve(&mut self, f: &[f64], mut out: impl FnMut(usize, usize, f64)) {
        let n = f.len();
        let first = f.iter().position(|v| v.is_finite());
        let Some(first) = first else {
            for q in 0..n {
                out(q, 0, f64::INFINITY);
            }
            return;
        };
        let mut k = 0;
        self.vertex[0] = first;
        self.boundary[0] = f64::NEG_INFINITY;
        self.boundary[1] = f64::INFINITY;
        let key = |p: usize| f[p] + (p * p) as f64;
        for q in first + 1..n {
            if !f[q].is_finite() {
                continue;
            }
            let mut s = (key(q) - key(self.vertex[k])) / (2.0 * (q - self.vertex[k]) as f64);
            // boundary[0] is −∞, so k never goes below 0.
            while s <= self.boundary[k] {
                k -= 1;
                s = (key(q) - key(self.vertex[k])) / (2.0 * (q - self.vertex[k]) as f64);
            }
            k += 1;
            self.vertex[k] = q;
            self.boundary[k] = s;
            self.boundary[k + 1] = f64::INFINITY;
        }
        let mut k = 0;
        for q in 0..n {
            while self.boundary[k + 1] < q as f64 {
                k += 1;
            }
            let p = self.vertex[k];
            let d = q as f64 - p as f64;
            out(q, p, d * d + f[p]);
        }
    }
}

/// The 8-connected blocked components (flood fill, row-major start order).
fn blocked_components(grid: &OccupancyGrid) -> (Vec<Component>, Vec<u32>) {
    let (width, height) = (grid.width, grid.height);
    let mut component_of = vec![u32::MAX; width * height];
    let mut components = Vec::new();
    let mut stack = Vec::new();
    for start in 0..width * height {
        if component_of[start] != u32::MAX || !grid.blocks(start) {
            continue;
        }
        let id = components.len() as u32;
        let mut component = Component {
            cells: 0,
            min: (start % width, start / width),
            max: (start % width, start / width),
        };
        component_of[start] = id;
        stack.push(start);
        while let Some(index) = stack.pop() {
            let (column, row) = (index % width, index / width);
            component.cells += 1;
            component.min = (component.min.0.min(column), component.min.1.min(row));
            component.max = (component.max.0.max(column), component.max.1.max(row));
            for r in row.saturating_sub(1)..(row + 2).min(height) {
                for c in column.saturating_sub(1)..(column + 2).min(width) {
                    let next = r * width + c;
                    if component_of[next] == u32::MAX && grid.blocks(next) {
                        component_of[next] = id;
                        stack.push(next);
                    }
                }
            }
        }
        components.push(component);
    }
    (components, component_of)
}

/// Blocked cells with a free 4-neighbour, row-major.
fn boundary_cells(grid: &OccupancyGrid) -> Vec<u32> {
    let (width, height) = (grid.width, grid.height);
    let free = |c: usize, r: usize| !grid.blocks(r * width + c);
    let mut cells = Vec::new();
    for row in 0..height {
        for column in 0..width {
            if !grid.blocks(row * width + column) {
                continue;
            }
            let on_boundary = (column > 0 && free(column - 1, row))
                || (column + 1 < width && free(column + 1, row))
                || (row > 0 && free(column, row - 1))
                || (row + 1 < height && free(column, row + 1));
            if on_boundary {
                cells.push((row * width + column) as u32);
            }
        }
    }
    cells
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(width: usize, height: usize, blocked: &[(usize, usize)]) -> OccupancyGrid {
        let mut cells = vec![0i8; width * height];
        for &(column, row) in blocked {
            cells[row * width + column] = 100;
        }
        OccupancyGrid::from_cells(width, height, 0.05, [1.0, -2.0, 0.0], cells).unwrap()
    }

    /// Brute force: distance from a point to the nearest blocked square or the grid's edge.
    fn brute_clearance(grid: &OccupancyGrid, point: &Point) -> f64 {
        let (x, y) = grid.to_grid(point);
        let res = grid.resolution;
        let mut best = x
            .min(grid.width as f64 * res - x)
            .min(y)
            .min(grid.height as f64 * res - y);
        for index in 0..grid.cells.len() {
            if grid.blocks(index) {
                let (c, r) = ((index % grid.width) as f64, (index / grid.width) as f64);
                let dx = (c * res - x).max(x - (c + 1.0) * res).max(0.0);
                let dy = (r * res - y).max(y - (r + 1.0) * res).max(0.0);
                best = best.min(dx.hypot(dy));
            }
        }
        best.max(0.0)
    }

    #[test]
    fn feature_transform_finds_the_nearest_blocked_centre() {
        let blocked = [(3, 4), (17, 2), (9, 11), (10, 11), (0, 13), (19, 0)];
        let grid = grid(20, 14, &blocked);
        for index in 0..grid.cells.len() {
            let (c, r) = ((index % 20) as i64, (index / 20) as i64);
            let best = blocked
                .iter()
                .map(|&(bc, br)| (bc as i64 - c).pow(2) + (br as i64 - r).pow(2))
                .min()
                .unwrap();
            let nearest = grid.nearest[index] as usize;
            let (nc, nr) = ((nearest % 20) as i64, (nearest / 20) as i64);
            assert_eq!((nc - c).pow(2) + (nr - r).pow(2), best, "cell {c},{r}");
        }
    }

    #[test]
    fn clearance_matches_brute_force_on_scattered_cells() {
        let blocked: Vec<(usize, usize)> = (0..40).map(|i| ((i * 7) % 31, (i * 11) % 23)).collect();
        let grid = grid(31, 23, &blocked);
        let mut worst: f64 = 0.0;
        for i in 0..2000 {
            let x = 1.0 + (i as f64 * 0.618_034).fract() * 31.0 * 0.05;
            let y = -2.0 + (i as f64 * 0.414_214).fract() * 23.0 * 0.05;
            let point = Point::new(x, y);
            let exact = brute_clearance(&grid, &point);
            let fast = grid.clearance(&point);
            assert!(fast >= exact - 1e-12, "never below the truth at {point:?}");
            worst = worst.max(fast - exact);
        }
        assert!(worst < 0.05, "within one cell: {worst}");
    }

    #[test]
    fn a_segment_past_a_cell_is_free_only_for_a_small_disc() {
        let grid = grid(40, 20, &[(20, 10)]);
        // Cell (20, 10) spans x 2.00–2.05, y −1.50…−1.45 in the map frame.
        let (from, to) = (Point::new(1.2, -1.3), Point::new(2.8, -1.3));
        assert!(grid.segment_free(&from, &to, 0.1));
        assert!(!grid.segment_free(&from, &to, 0.2));
        assert!(!grid.segment_free(&Point::new(1.2, -1.475), &Point::new(2.8, -1.475), 0.0));
        assert!(
            !grid.segment_free(&from, &Point::new(3.5, -1.3), 0.0),
            "leaves the grid"
        );
    }

    #[test]
    fn rays_stop_at_the_first_blocked_cell_or_the_edge() {
        let grid = grid(40, 20, &[(20, 10)]);
        // From (1.52, −1.475) along +x: the cell's left side at x = 2.0.
        let origin = Point::new(1.52, -1.475);
        let hit = grid.cast_ray(&origin, &Vector::new(1.0, 0.0), 5.0).unwrap();
        assert!((hit - 0.48).abs() < 1e-12, "{hit}");
        assert_eq!(grid.cast_ray(&origin, &Vector::new(1.0, 0.0), 0.4), None);
        // Along −x: the grid's edge at x = 1.0.
        let edge = grid.cast_ray(&origin, &Vector::new(-1.0, 0.0), 5.0).unwrap();
        assert!((edge - 0.52).abs() < 1e-12, "{edge}");
        // Diagonally into the cell's corner region.
        let diagonal = Vector::new(1.0, 1.0).normalize();
        let from = Point::new(1.92, -1.6);
        let hit = grid.cast_ray(&from, &diagonal, 5.0).unwrap();
        assert!((hit - 0.1 * std::f64::consts::SQRT_2).abs() < 1e-9, "{hit}");
        assert_eq!(grid.cast_ray(&Point::new(2.02, -1.47), &diagonal, 5.0), Some(0.0));
    }

    #[test]
    fn components_are_eight_connected_and_speckle_has_no_boundary_points() {
        let mut blocked: Vec<(usize, usize)> = (0..10).map(|c| (c, 5)).collect();
        blocked.extend([(15, 15), (16, 16)]);
        let grid = grid(20, 20, &blocked);
        assert_eq!(grid.components().len(), 2);
        assert_eq!(grid.components()[1].cells, 2, "diagonal neighbours join");
        // The wall's 10 cells, and one point beyond each of the 79 free cells on the edge.
        assert_eq!(grid.boundary_points(2, 0.0).len(), 10 + 79);
        assert_eq!(grid.boundary_points(0, 0.0).len(), 12 + 79, "the speckle too");
        assert_eq!(grid.speckle(2).count(), 1);
    }

    /// For points on a fine lattice where a disc of `fit_radius` fits, the nearest of all sites
    /// is among the sites kept for that radius; returns how many points were checked.
    pub(crate) fn assert_nearest_sites_kept(
        grid: &OccupancyGrid,
        speckle: usize,
        fit_radius: f64,
        step: f64,
    ) -> usize {
        let all = grid.boundary_points(speckle, 0.0);
        let kept: std::collections::HashSet<(u64, u64)> = grid
            .boundary_points(speckle, fit_radius)
            .iter()
            .map(|p| (p.x.to_bits(), p.y.to_bits()))
            .collect();
        let (min, max) = grid.bounds();
        let mut checked = 0;
        let mut y = min.y + 0.37 * step;
        while y < max.y {
            let mut x = min.x + 0.61 * step;
            while x < max.x {
                let point = Point::new(x, y);
                x += step;
                if grid.clearance(&point) < fit_radius {
                    continue;
                }
                checked += 1;
                let nearest = all
                    .iter()
                    .min_by(|a, b| {
                        (*a - point)
                            .norm_squared()
                            .total_cmp(&(*b - point).norm_squared())
                    })
                    .unwrap();
                assert!(
                    kept.contains(&(nearest.x.to_bits(), nearest.y.to_bits())),
                    "the nearest site {nearest:?} of {point:?} was left out"
                );
            }
            y += step;
        }
        checked
    }

    #[test]
    fn sites_of_free_space_too_narrow_for_the_disc_are_left_out_and_no_nearest_site_is() {
        // A room of 26 × 16 cells inside a wall three cells thick, with a free band of 3 cells
        // between the wall and the grid's edge (as the depot's grey border), a 2-cell gap in
        // the wall to the band, and a speckle cell in the room.
        let (width, height) = (38, 28);
        let mut blocked = Vec::new();
        for column in 3..35 {
            blocked.extend([3, 4, 5, 22, 23, 24].map(|row| (column, row)));
        }
        for row in 6..22 {
            if row != 12 && row != 13 {
                blocked.extend([(3, row), (4, row), (5, row)]);
            }
            blocked.extend([(32, row), (33, row), (34, row)]);
        }
        blocked.push((20, 15));
        let grid = grid(width, height, &blocked);
        // A 0.24 m disc: 4.8 cells, it fits in the room, not in the band.
        let radius = 0.24;
        let all = grid.boundary_points(1, 0.0);
        let kept = grid.boundary_points(1, radius);
        // Band: every cell beyond the edge, and the wall's outer layer (two cells further from
        // the room than the inner one, beyond the reach of the test).
        let (min, max) = grid.bounds();
        let band = 4.0 * 0.05;
        let in_band =
            |p: &Point| p.x < min.x + band || p.x > max.x - band || p.y < min.y + band || p.y > max.y - band;
        assert!(all.iter().filter(|p| in_band(p)).count() > 200);
        let kept_in_band = kept.iter().filter(|p| in_band(p)).count();
        assert_eq!(kept_in_band, 0, "band sites kept");
        // Every site on the room's side of the wall is kept.
        let room_side = all.iter().filter(|p| !in_band(p)).count();
        assert_eq!(kept.iter().filter(|p| !in_band(p)).count(), room_side);
        let checked = assert_nearest_sites_kept(&grid, 1, radius, 0.0123);
        assert!(checked > 500, "{checked} points checked");
        // Below 1.21 cells nothing is left out.
        assert_eq!(grid.boundary_points(1, 0.06).len(), all.len());
        // Speckle on the grid's edge keeps every cell beyond the edge.
        blocked.push((0, 20));
        let grid = self::grid(width, height, &blocked);
        let outside = |p: &&Point| p.x < min.x || p.x > max.x || p.y < min.y || p.y > max.y;
        let all_outside = grid.boundary_points(1, 0.0).iter().filter(outside).count();
        assert!(all_outside > 100);
        assert_eq!(
            grid.boundary_points(1, radius).iter().filter(outside).count(),
            all_outside
        );
        assert_nearest_sites_kept(&grid, 1, radius, 0.0123);
    }

    #[test]
    fn rotated_grid_maps_points_through_its_origin() {
        let mut cells = vec![0i8; 4 * 2];
        cells[3] = 100;
        let grid =
            OccupancyGrid::from_cells(4, 2, 1.0, [10.0, 0.0, std::f64::consts::FRAC_PI_2], cells).unwrap();
        // Column 3, row 0 of a grid turned 90°: x 9..10, y 3..4.
        assert!(grid.blocked_at(&Point::new(9.5, 3.5)));
        assert!(!grid.blocked_at(&Point::new(9.5, 2.5)));
        assert!(grid.blocked_at(&Point::new(10.5, 0.5)), "outside the grid");
        let (min, max) = grid.bounds();
        assert!((min.x - 8.0).abs() < 1e-12 && (max.y - 4.0).abs() < 1e-12);
    }

    #[test]
    fn bad_cells_are_refused_with_the_reason() {
        let origin = [0.0, 0.0, 0.0];
        assert!(matches!(
            OccupancyGrid::from_cells(3, 3, 0.05, origin, vec![0; 8]),
            Err(GridError::SizeMismatch { cells: 8, .. })
        ));
        assert!(matches!(
            OccupancyGrid::from_cells(3, 3, -0.05, origin, vec![0; 9]),
            Err(GridError::Resolution(_))
        ));
        assert!(matches!(
            OccupancyGrid::from_cells(3, 3, 0.05, origin, vec![101; 9]),
            Err(GridError::CellValue { index: 0, value: 101 })
        ));
        assert!(matches!(
            OccupancyGrid::from_cells(100_000, 100_000, 0.05, origin, Vec::new()),
            Err(GridError::TooLarge { .. })
        ));
        assert!(matches!(
            OccupancyGrid::from_cells(2, 2, 0.05, [f64::NAN, 0.0, 0.0], vec![0; 4]),
            Err(GridError::Origin(..))
        ));
    }
}
