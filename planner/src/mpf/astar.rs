//! 8-connected grid A* over the potential field (§4.6.3), with buffers that are allocated once.
//!
//! **Step cost.** The dissertation's step cost C·(P(m) − P(n)) telescopes: every path from start
//! to goal costs P(goal) − P(start), and steps can be negative (DESIGN.md §7). This search uses
//!
//! ```text
//! cost(n → m) = len(n, m) · (1 + C · max(0, P(m) − P_min))
//! ```
//!
//! with `len` the step length in metres (one cell or √2 cells), P_min the field's minimum over
//! free cells (the destination's value) and C the weight of the potential: never negative,
//! never below the step length, and lower along low potential (away from obstacles, towards the
//! people).
//!
//! **Heuristics** ([`Heuristic`]). The octile distance in metres bounds the length part of every
//! path's cost. In free space a step costs 1 + C·|P_min| per metre, so that bound sees little
//! more than half of a long path's cost and A* floods the aisles. The goal-ring bound
//! (`GoalRings`) adds a lower bound of the potential part: the least extra cost on every ring of
//! octile distance a path towards the goal must cross. Both are consistent, so A* returns a
//! cheapest path and expands no cell twice; [`PathSearch::search`] builds the ring bound when
//! the search is large enough to pay for it.
//!
//! Moves: the 8 neighbours; a diagonal move needs both cells it passes beside to be free (no
//! corner cutting). The outermost ring of cells is never entered. Ties in the open list leave in
//! an order fixed by the search's own sequence of operations, so the path is the same bit for
//! bit on every run.

use crate::geometry::Point;
use crate::mpf::grid::{CellIndex, Grid};

/// Default weight C of the potential in the step cost.
pub const DEFAULT_STEP_COST_WEIGHT: f64 = 1.0;

const NO_PARENT: u32 = u32::MAX;

/// The step-cost parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepCost {
    /// Weight C of the potential.
    pub weight: f64,
    /// P_min: the potential that costs nothing extra (the field's minimum over free cells).
    pub minimum: f64,
}

impl StepCost {
    /// The cost of a step of `length` metres into a cell of potential `potential`.
    #[inline]
    pub fn step(&self, length: f64, potential: f64) -> f64 {
        length * (1.0 + self.extra(potential))
    }

    /// The cost per metre above the length, C·max(0, P − P_min), of a cell of potential
    /// `potential`.
    #[inline]
    pub fn extra(&self, potential: f64) -> f64 {
        self.weight * (potential - self.minimum).max(0.0)
    }
}

/// Which admissible heuristic a search uses. Both are consistent, so either finds a cheapest
/// path and never expands a cell twice; they differ in how many cells they expand.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Heuristic {
    /// The octile distance in metres: a lower bound of the step cost's length part only.
    Octile,
    /// The octile distance plus a lower bound of the potential part, from the field's least
    /// extra cost on each ring of octile distance around the goal (the goal-ring bound, see the
    /// module documentation). Costs one pass over the grid per search; the approach tick uses
    /// it on long searches ([`PathSearch::chooses_rings`]).
    GoalRings,
}

/// [`PathSearch::search`] builds the goal-ring bound when (start-to-goal octile distance in
/// cells)² is at least this share of the grid's cells ([`PathSearch::chooses_rings`]).
pub const RING_BOUND_MIN_SHARE: f64 = 0.5;

/// Rings per cell of octile distance around the goal.
const RINGS_PER_CELL: usize = 2;
/// Rings a ring's bound looks back over towards the goal: a step is at most √2 cells long, and
/// ⌈√2 · [`RINGS_PER_CELL`]⌉ = 3.
const RING_LOOKBACK: usize = 3;
const _: () = assert!(RING_LOOKBACK * RING_LOOKBACK >= 2 * RINGS_PER_CELL * RINGS_PER_CELL);

/// The goal-ring bound of the potential part of the cost-to-go, built for one search.
///
/// Let φ(n) be the octile distance from cell n to the goal (metres) and e(m) = C·max(0, P(m) −
/// P_min) the extra cost per metre of entering m, so a step n → m costs len·(1 + e(m)). A move
/// changes φ by at most its length, so a path from n to the goal passes every value of φ
/// between φ(n) and 0, each within one step of a cell it enters. Cut φ into rings of
/// 1 / [`RINGS_PER_CELL`] cell and let `least(k)` be the least e over the free cells of rings
/// k − [`RING_LOOKBACK`] ..= k; then
///
/// ```text
/// h(n) = G(φ(n)),   G(φ) = ∫₀^φ (1 + least(ring of t)) dt
/// ```
///
/// is consistent: for a step n → m with φ(n) > φ(m), every t in [φ(m), φ(n)] lies less than
/// one step beyond φ(m), so least(ring of t) ≤ e(m) and G(φ(n)) − G(φ(m)) ≤ (φ(n) − φ(m))·(1 +
/// e(m)) ≤ len·(1 + e(m)); a step away from the goal lowers nothing. With G(0) = 0 it is a lower
/// bound of every path's cost, and at least the octile distance.
///
/// Far from the people every free cell costs 1 + C·|P_min| per metre, and a ring is cheap only
/// where it crosses a person's well, so many rings carry nearly the full extra cost the octile
/// distance leaves out. On the 160 k-cell benchmark café it expands about 37 % fewer cells
/// than the octile distance alone (BENCHMARKS.md, "Multimodal potential field").
///
/// A cell's ring is computed in integers by [`ring_of`], so the build and the heuristic agree on
/// every cell's ring exactly.
#[derive(Debug, Clone, Default)]
struct GoalRings {
    /// ⌊2(√2 − 1)·k⌋ for k up to the grid's longer side.
    part: Vec<usize>,
    /// Per ring, the least extra cost of a free cell on it (∞ where no free cell is).
    least: Vec<f64>,
    /// Per ring, G at its inner edge and G's slope across it.
    table: Vec<(f64, f64)>,
}

impl GoalRings {
    /// Buffers for grids of `columns × rows` cells, so building for such a grid never allocates.
    fn for_grid(columns: usize, rows: usize) -> Self {
        let rings = RINGS_PER_CELL * (columns + rows);
        let mut bound = Self {
            part: Vec::new(),
            least: Vec::with_capacity(rings),
            table: Vec::with_capacity(rings),
        };
        bound.fill_part(columns.max(rows));
        bound
    }

    /// ⌊2(√2 − 1)·k⌋ for k in `0..side`.
    fn fill_part(&mut self, side: usize) {
        self.part.clear();
        self.part
            .extend((0..side).map(|k| (2.0 * (std::f64::consts::SQRT_2 - 1.0) * k as f64) as usize));
    }

    /// Builds the bound for a search towards the cell at `goal` (column, row). Allocates only
    /// when max(columns, rows) differs from, or columns + rows exceeds, what it was made or last
    /// built for.
    fn build(
        &mut self,
        grid: &Grid,
        potential: &[f64],
        blocked: &[bool],
        cost: StepCost,
        goal: (usize, usize),
    ) {
        let (columns, rows) = (grid.columns, grid.rows);
        let side = columns.max(rows);
        if self.part.len() != side {
            self.fill_part(side);
        }
        // φ < columns + rows cells.
        let rings = RINGS_PER_CELL * (columns + rows);
        self.least.clear();
        self.least.resize(rings, f64::INFINITY);
        let (goal_column, goal_row) = goal;
        for row in 0..rows {
            let dy = row.abs_diff(goal_row);
            let cells = row * columns..(row + 1) * columns;
            for (column, (&p, &blocked)) in potential[cells.clone()].iter().zip(&blocked[cells]).enumerate() {
                if blocked {
                    continue;
                }
                let ring = ring_of(&self.part, column.abs_diff(goal_column), dy);
                let extra = cost.extra(p);
                if extra < self.least[ring] {
                    self.least[ring] = extra;
                }
            }
        }
        let width = grid.resolution / RINGS_PER_CELL as f64;
        self.table.clear();
        self.table.resize(rings, (0.0, 0.0));
        let mut below = 0.0;
        for ring in 0..rings {
            let least = self.least[ring.saturating_sub(RING_LOOKBACK)..=ring]
                .iter()
                .fold(f64::INFINITY, |a, &b| a.min(b));
            // No free cell within a step of the ring: no step enters one, any slope ≥ 1 holds.
            let slope = 1.0 + if least.is_finite() { least } else { 0.0 };
            self.table[ring] = (below, slope * width);
            below += slope * width;
        }
    }

    /// h for a cell `dx`, `dy` cells from the goal, `octile` of them in octile distance.
    #[inline]
    fn bound(&self, dx: usize, dy: usize, octile: f64) -> f64 {
        let ring = ring_of(&self.part, dx, dy);
        let (below, across) = self.table[ring];
        // The share of the ring below the cell, in [0, 1) up to rounding.
        below + across * (RINGS_PER_CELL as f64 * octile - ring as f64)
    }
}

/// The ring of a cell `dx`, `dy` cells from the goal: ⌊[`RINGS_PER_CELL`] · octile distance⌋,
/// in integers (`part[k]` = ⌊2(√2 − 1)·k⌋), so the bound's build and its lookups agree exactly.
#[inline]
fn ring_of(part: &[usize], dx: usize, dy: usize) -> usize {
    RINGS_PER_CELL * dx.max(dy) + part[dx.min(dy)]
}

/// The octile distance in cells for offsets of `dx` and `dy` cells.
#[inline]
fn octile_cells(dx: f64, dy: f64) -> f64 {
    dx.max(dy) + (std::f64::consts::SQRT_2 - 1.0) * dx.min(dy)
}

/// Why no path was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum PathSearchError {
    /// The buffers were made for a grid of another size, or the field slices do not match it.
    #[error("the path search was made for {expected} cells, the grid has {actual}")]
    GridMismatch {
        /// Cells the search was made for.
        expected: usize,
        /// Cells given.
        actual: usize,
    },
    /// The start cell is outside the grid or on its outermost ring.
    #[error("the start cell {0} is outside the grid's interior")]
    StartOutside(CellIndex),
    /// The goal cell is blocked, on the outermost ring, or outside the grid.
    #[error("the goal cell {0} is blocked")]
    GoalBlocked(CellIndex),
    /// No free path joins start and goal.
    #[error("no free path joins the start and the goal")]
    Unreachable,
}

/// The open list: an indexed 4-ary min-heap of estimates f = g + h, kept as `f64` bits (f ≥ 0,
/// so the bits order like the values and compare as integers), with the cells in a parallel
/// array and each cell's place in the heap, so an improved cell moves up in place
/// (decrease-key) instead of being pushed again. Each cell is in the list at most once, so it
/// never holds more than one entry per cell; that capacity is reserved up front.
///
/// Sifting compares keys only, and a sift-down picks the least of four children with two
/// independent comparisons and a third, so a pop walks half the levels of a binary heap with
/// short dependency chains. Replayed alone, the open-list operations of a 160 000-cell search
/// (114 000 pushes, 113 000 pops, never more than ~1 500 entries) took about half of that
/// search's time in a binary heap with lazy deletion. Against std's `BinaryHeap` of (f, cell)
/// with lazy deletion, the 4-ary heap alone made the search about 17 % faster and
/// decrease-key, which removes the ~47 000 stale pops, about 16 % more (BENCHMARKS.md). A
/// monotone bucket ring was slower in the search: its linked buckets scatter over memory.
///
/// Equal estimates leave in an order fixed by the sequence of operations, so a search is the
/// same bit for bit on every run.
#[derive(Debug, Clone)]
struct OpenList {
    keys: Vec<u64>,
    cells: Vec<u32>,
    /// Each cell's index in `keys` and `cells`, or [`ABSENT`].
    position: Vec<u32>,
}

/// [`OpenList::position`] of a cell not in the list.
const ABSENT: u32 = u32::MAX;

impl OpenList {
    /// A list for cells `0..cells`.
    fn with_capacity(cells: usize) -> Self {
        Self {
            keys: Vec::with_capacity(cells),
            cells: Vec::with_capacity(cells),
            position: vec![ABSENT; cells],
        }
    }

    fn clear(&mut self) {
        for &cell in &self.cells {
            self.position[cell as usize] = ABSENT;
        }
        self.keys.clear();
        self.cells.clear();
    }

    /// Puts `key` and `cell` at `hole` and records the cell's place.
    #[inline]
    fn place(&mut self, hole: usize, key: u64, cell: u32) {
        self.keys[hole] = key;
        self.cells[hole] = cell;
        self.position[cell as usize] = hole as u32;
    }

    /// Places `key` and `cell` at `hole` or above it, moving larger parents down.
    #[inline]
    fn sift_up(&mut self, mut hole: usize, key: u64, cell: u32) {
        while hole > 0 {
            let parent = (hole - 1) / 4;
            let parent_key = self.keys[parent];
            if parent_key <= key {
                break;
            }
            self.place(hole, parent_key, self.cells[parent]);
            hole = parent;
        }
        self.place(hole, key, cell);
    }

    /// Adds `cell` with `estimate`, or lowers its estimate to `estimate` when it is in the list
    /// already (the search only ever lowers one).
    #[inline]
    fn push(&mut self, estimate: f64, cell: u32) {
        let key = estimate.to_bits();
        let at = self.position[cell as usize];
        if at != ABSENT {
            debug_assert!(key <= self.keys[at as usize], "an estimate only ever falls");
            self.sift_up(at as usize, key, cell);
            return;
        }
        let hole = self.keys.len();
        self.keys.push(key);
        self.cells.push(cell);
        self.sift_up(hole, key, cell);
    }

    #[inline]
    fn pop(&mut self) -> Option<u32> {
        let top = *self.cells.first()?;
        self.position[top as usize] = ABSENT;
        let (Some(key), Some(cell)) = (self.keys.pop(), self.cells.pop()) else {
            return None;
        };
        let len = self.keys.len();
        if len == 0 {
            return Some(top);
        }
        let mut hole = 0;
        loop {
            let first = 4 * hole + 1;
            if first >= len {
                break;
            }
            let least = if first + 3 < len {
                let children = &self.keys[first..first + 4];
                let a = usize::from(children[1] < children[0]);
                let b = 2 + usize::from(children[3] < children[2]);
                first + if children[b] < children[a] { b } else { a }
            } else {
                let mut least = first;
                for child in first + 1..len {
                    if self.keys[child] < self.keys[least] {
                        least = child;
                    }
                }
                least
            };
            if self.keys[least] >= key {
                break;
            }
            self.place(hole, self.keys[least], self.cells[least]);
            hole = least;
        }
        self.place(hole, key, cell);
        Some(top)
    }
}

/// Bit of [`Node::stamp`] that marks a closed node.
const CLOSED_BIT: u32 = 1 << 31;

/// Search state of one cell in 24 bytes, kept together so a relaxation reads one place in memory.
#[derive(Debug, Clone, Copy)]
struct Node {
    cost_to_reach: f64,
    /// The heuristic, computed when the search first reaches the cell (the ring bound costs a
    /// table lookup, so it is worth keeping).
    heuristic: f64,
    parent: u32,
    /// The search generation that last touched the node (older values mean "unseen"), with
    /// [`CLOSED_BIT`] set once it is expanded.
    stamp: u32,
}

/// A reusable A* search over grids of one size.
///
/// The open list ([`OpenList`]) holds each open cell once and lowers its estimate in place when
/// the cell is reached more cheaply; its capacity of one entry per cell is reserved up front.
/// Made with [`PathSearch::for_grid`], no search on that grid allocates; made with
/// [`PathSearch::new`], the first search that builds the ring bound allocates its small tables.
///
/// ```
/// use planner::geometry::{Aabb, Point};
/// use planner::mpf::astar::{PathSearch, StepCost};
/// use planner::mpf::grid::Grid;
///
/// let map = Aabb { min: Point::new(0.0, 0.0), max: Point::new(1.0, 1.0) };
/// let grid = Grid::covering(&map, 0.1).unwrap();
/// let (potential, blocked) = (vec![0.0; grid.len()], vec![false; grid.len()]);
/// let mut search = PathSearch::new(grid.len());
/// let cost = StepCost { weight: 1.0, minimum: 0.0 };
/// let length = search.search(&grid, &potential, &blocked, cost, grid.index(1, 1), grid.index(4, 1)).unwrap();
/// assert!((length - 0.3).abs() < 1e-12);
/// assert_eq!(search.path().len(), 4);
/// ```
#[derive(Debug, Clone)]
pub struct PathSearch {
    generation: u32,
    nodes: Vec<Node>,
    open: OpenList,
    path: Vec<u32>,
    rings: GoalRings,
    expanded: usize,
}

impl PathSearch {
    /// Buffers for `grid`'s size, the ring bound's included: no search on such a grid allocates.
    pub fn for_grid(grid: &Grid) -> Self {
        Self {
            rings: GoalRings::for_grid(grid.columns, grid.rows),
            ..Self::new(grid.len())
        }
    }

    /// Buffers for grids of `cells` cells; the ring bound's small tables are allocated by the
    /// first search that builds it ([`PathSearch::for_grid`] reserves them too).
    pub fn new(cells: usize) -> Self {
        Self {
            generation: 0,
            nodes: vec![
                Node {
                    cost_to_reach: 0.0,
                    heuristic: 0.0,
                    parent: NO_PARENT,
                    stamp: 0,
                };
                cells
            ],
            open: OpenList::with_capacity(cells),
            path: Vec::with_capacity(cells),
            rings: GoalRings::default(),
            expanded: 0,
        }
    }

    /// The cells of the last path found, start first.
    pub fn path(&self) -> &[u32] {
        &self.path
    }

    /// How many cells the last search expanded.
    pub fn expanded(&self) -> usize {
        self.expanded
    }

    /// A cheapest path from `start` to `goal` on `grid` with the step cost `cost` over
    /// `potential`, never entering `blocked` cells (the start may be blocked: the robot may
    /// begin inside an inflated obstacle and leave it). Returns the path's cost; the path is
    /// [`PathSearch::path`].
    ///
    /// Guided by the goal-ring bound ([`Heuristic::GoalRings`]) when the search is expected to
    /// be large enough to pay for its pass over the grid, by the octile distance otherwise; see
    /// [`PathSearch::chooses_rings`].
    pub fn search(
        &mut self,
        grid: &Grid,
        potential: &[f64],
        blocked: &[bool],
        cost: StepCost,
        start: CellIndex,
        goal: CellIndex,
    ) -> Result<f64, PathSearchError> {
        let heuristic = if Self::chooses_rings(grid, start, goal) {
            Heuristic::GoalRings
        } else {
            Heuristic::Octile
        };
        self.search_with(grid, potential, blocked, cost, start, goal, heuristic)
    }

    /// Whether [`PathSearch::search`] builds the goal-ring bound: when the octile distance φ
    /// from start to goal, in cells, squared, is at least [`RING_BOUND_MIN_SHARE`] of the
    /// grid's cells. The bound's pass over the grid costs about 1.8 ns a cell (a plain minimum
    /// over the potential takes 0.8); what it saves grows with the search, roughly with φ². On
    /// the benchmark cafés (BENCHMARKS.md): 40 k cells, φ²/cells = 0.30 and 0.47: the octile
    /// search is 86 and 52 µs faster; 160 k cells, φ²/cells = 0.53 and 2.05: the ring bound is
    /// 0.13 and 2.1 ms faster.
    pub fn chooses_rings(grid: &Grid, start: CellIndex, goal: CellIndex) -> bool {
        let ((start_column, start_row), (goal_column, goal_row)) =
            (grid.column_row(start), grid.column_row(goal));
        let distance = octile_cells(
            start_column.abs_diff(goal_column) as f64,
            start_row.abs_diff(goal_row) as f64,
        );
        distance * distance >= RING_BOUND_MIN_SHARE * grid.len() as f64
    }

    /// [`PathSearch::search`] with the given heuristic: the same cost whichever it is (both are
    /// admissible), a different number of cells expanded.
    #[allow(clippy::too_many_arguments)]
    pub fn search_with(
        &mut self,
        grid: &Grid,
        potential: &[f64],
        blocked: &[bool],
        cost: StepCost,
        start: CellIndex,
        goal: CellIndex,
        heuristic: Heuristic,
    ) -> Result<f64, PathSearchError> {
        let cells = self.nodes.len();
        for actual in [grid.len(), potential.len(), blocked.len()] {
            if actual != cells {
                return Err(PathSearchError::GridMismatch {
                    expected: cells,
                    actual,
                });
            }
        }
        if start >= cells || grid.is_frame(start) {
            return Err(PathSearchError::StartOutside(start));
        }
        if goal >= cells || grid.is_frame(goal) || (blocked[goal] && goal != start) {
            return Err(PathSearchError::GoalBlocked(goal));
        }
        self.begin();
        let generation = self.generation;
        let columns = grid.columns;
        let (last_column, last_row) = (grid.columns - 1, grid.rows - 1);
        let (goal_column, goal_row) = grid.column_row(goal);
        let resolution = grid.resolution;
        let diagonal = std::f64::consts::SQRT_2 * resolution;
        let rings = match heuristic {
            Heuristic::Octile => None,
            Heuristic::GoalRings => {
                self.rings
                    .build(grid, potential, blocked, cost, (goal_column, goal_row));
                Some(&self.rings)
            }
        };
        let heuristic = |column: usize, row: usize| -> f64 {
            let (dx, dy) = (column.abs_diff(goal_column), row.abs_diff(goal_row));
            let octile = octile_cells(dx as f64, dy as f64);
            match rings {
                None => resolution * octile,
                Some(rings) => rings.bound(dx, dy, octile),
            }
        };
        let (start_column, start_row) = grid.column_row(start);
        let start_heuristic = heuristic(start_column, start_row);
        self.nodes[start] = Node {
            cost_to_reach: 0.0,
            heuristic: start_heuristic,
            parent: NO_PARENT,
            stamp: generation,
        };
        self.open.push(start_heuristic, start as u32);

        while let Some(node) = self.open.pop() {
            let node_index = node as usize;
            // Each open cell is in the list once, and a closed one is never reopened (the
            // heuristic is consistent).
            debug_assert_eq!(self.nodes[node_index].stamp & CLOSED_BIT, 0);
            self.nodes[node_index].stamp |= CLOSED_BIT;
            if node_index == goal {
                let total = self.nodes[node_index].cost_to_reach;
                let mut cell = node;
                while cell != NO_PARENT {
                    self.path.push(cell);
                    cell = self.nodes[cell as usize].parent;
                }
                self.path.reverse();
                return Ok(total);
            }
            self.expanded += 1;
            let (column, row) = (node_index % columns, node_index / columns);
            let base_cost = self.nodes[node_index].cost_to_reach;
            // The node is never on the frame, so every neighbour index exists; a neighbour on
            // the frame is not free. A diagonal needs both straight cells beside it free.
            let east = column + 1 < last_column && !blocked[node_index + 1];
            let west = column > 1 && !blocked[node_index - 1];
            let north = row + 1 < last_row && !blocked[node_index + columns];
            let south = row > 1 && !blocked[node_index - columns];
            let moves = [
                (east, node_index + 1, column + 1, row, resolution),
                (west, node_index - 1, column - 1, row, resolution),
                (north, node_index + columns, column, row + 1, resolution),
                (south, node_index - columns, column, row - 1, resolution),
                (
                    east && north,
                    node_index + columns + 1,
                    column + 1,
                    row + 1,
                    diagonal,
                ),
                (
                    west && north,
                    node_index + columns - 1,
                    column - 1,
                    row + 1,
                    diagonal,
                ),
                (
                    east && south,
                    node_index - columns + 1,
                    column + 1,
                    row - 1,
                    diagonal,
                ),
                (
                    west && south,
                    node_index - columns - 1,
                    column - 1,
                    row - 1,
                    diagonal,
                ),
            ];
            for (free, next, next_column, next_row, length) in moves {
                if !free || blocked[next] {
                    continue;
                }
                let neighbour = &mut self.nodes[next];
                let seen = neighbour.stamp & !CLOSED_BIT == generation;
                if seen && neighbour.stamp & CLOSED_BIT != 0 {
                    continue;
                }
                let reached = base_cost + cost.step(length, potential[next]);
                if seen && reached >= neighbour.cost_to_reach {
                    continue;
                }
                let estimate = if seen {
                    neighbour.heuristic
                } else {
                    heuristic(next_column, next_row)
                };
                *neighbour = Node {
                    cost_to_reach: reached,
                    heuristic: estimate,
                    parent: node,
                    stamp: generation,
                };
                self.open.push(reached + estimate, next as u32);
            }
        }
        Err(PathSearchError::Unreachable)
    }

    fn begin(&mut self) {
        self.generation = (self.generation + 1) & !CLOSED_BIT;
        if self.generation == 0 {
            for node in &mut self.nodes {
                node.stamp = 0;
            }
            self.generation = 1;
        }
        self.open.clear();
        self.path.clear();
        self.expanded = 0;
    }
}

/// Simplifies a grid path into a polyline: `start` (the robot's own position) first, then the
/// cell centres Ramer–Douglas–Peucker keeps at `tolerance` metres, the last cell's centre last.
/// `keep` and `stack` are scratch buffers (cleared here; no allocation once they have the
/// path's length as capacity).
pub fn simplify_path(
    grid: &Grid,
    cells: &[u32],
    start: Point,
    tolerance: f64,
    keep: &mut Vec<bool>,
    stack: &mut Vec<(usize, usize)>,
    out: &mut Vec<Point>,
) {
    out.clear();
    keep.clear();
    stack.clear();
    if cells.is_empty() {
        return;
    }
    let point = |i: usize| {
        if i == 0 {
            start
        } else {
            grid.centre(cells[i] as usize)
        }
    };
    keep.resize(cells.len(), false);
    keep[0] = true;
    keep[cells.len() - 1] = true;
    if cells.len() > 2 {
        stack.push((0, cells.len() - 1));
    }
    while let Some((first, last)) = stack.pop() {
        let (a, b) = (point(first), point(last));
        let direction = b - a;
        let length = direction.norm();
        let mut worst = (0.0, first);
        for i in first + 1..last {
            let offset = point(i) - a;
            let distance = if length > 0.0 {
                (direction.x * offset.y - direction.y * offset.x).abs() / length
            } else {
                offset.norm()
            };
            if distance > worst.0 {
                worst = (distance, i);
            }
        }
        if worst.0 > tolerance {
            keep[worst.1] = true;
            if worst.1 - first > 1 {
                stack.push((first, worst.1));
            }
            if last - worst.1 > 1 {
                stack.push((worst.1, last));
            }
        }
    }
    for (i, kept) in keep.iter().enumerate() {
        if *kept {
            out.push(point(i));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Aabb;

    fn grid(columns: usize, rows: usize) -> Grid {
        let map = Aabb {
            min: Point::new(0.0, 0.0),
            max: Point::new(columns as f64 * 0.1, rows as f64 * 0.1),
        };
        Grid::covering(&map, 0.1).unwrap()
    }

    /// The moves a search may make from `cell`: (entered cell, length).
    fn moves(grid: &Grid, blocked: &[bool], cell: usize) -> Vec<(usize, f64)> {
        let (column, row) = grid.column_row(cell);
        let free = |c: i64, r: i64| {
            c > 0
                && r > 0
                && c < grid.columns as i64 - 1
                && r < grid.rows as i64 - 1
                && !blocked[grid.index(c as usize, r as usize)]
        };
        let (c, r) = (column as i64, row as i64);
        let mut out = Vec::new();
        for (dc, dr) in [
            (1, 0),
            (-1, 0),
            (0, 1),
            (0, -1),
            (1, 1),
            (-1, 1),
            (1, -1),
            (-1, -1),
        ] {
            let diagonal = dc != 0 && dr != 0;
            if free(c + dc, r + dr) && (!diagonal || (free(c + dc, r) && free(c, r + dr))) {
                let length = if diagonal { std::f64::consts::SQRT_2 } else { 1.0 } * grid.resolution;
                out.push((grid.index((c + dc) as usize, (r + dr) as usize), length));
            }
        }
        out
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]
        /// The property the search's exactness rests on: the ring bound never falls by more
        /// than a step's cost along a step, is 0 at the goal, and is never below the octile
        /// distance.
        #[test]
        fn goal_ring_bound_is_consistent(
            columns in 3usize..40,
            rows in 3usize..40,
            seed in proptest::prelude::any::<u64>(),
            blocked_share in 0.0f64..0.4,
            weight in 0.0f64..4.0,
            smooth in proptest::prelude::any::<bool>(),
        ) {
            let grid = grid(columns, rows);
            let mut next = crate::mpf::uniform_sequence(seed);
            let (wx, wy) = (next() * columns as f64, next() * rows as f64);
            let (potential, blocked): (Vec<f64>, Vec<bool>) = (0..grid.len())
                .map(|cell| {
                    let (c, r) = grid.column_row(cell);
                    // A well, smooth or with noise: rings both cheap and dear.
                    let d = ((c as f64 - wx).powi(2) + (r as f64 - wy).powi(2)).sqrt();
                    let well = -(-d / 4.0).exp();
                    let p = if smooth { well } else { well + next() - 0.5 };
                    (p, next() < blocked_share)
                })
                .unzip();
            let goal_column = 1 + (next() * (columns - 2) as f64) as usize;
            let goal = grid.index(goal_column, 1 + (next() * (rows - 2) as f64) as usize);
            let minimum = (0..grid.len()).filter(|&c| !blocked[c]).map(|c| potential[c]).fold(0.0, f64::min);
            let cost = StepCost { weight, minimum };
            let (goal_column, goal_row) = grid.column_row(goal);
            let mut rings = GoalRings::default();
            rings.build(&grid, &potential, &blocked, cost, (goal_column, goal_row));
            let h = |cell: usize| {
                let (c, r) = grid.column_row(cell);
                let (dx, dy) = (c.abs_diff(goal_column), r.abs_diff(goal_row));
                let octile = octile_cells(dx as f64, dy as f64);
                (rings.bound(dx, dy, octile), grid.resolution * octile)
            };
            proptest::prop_assert!(h(goal).0.abs() < 1e-12, "h(goal) = {}", h(goal).0);
            for cell in 0..grid.len() {
                let (here, octile) = h(cell);
                proptest::prop_assert!(here >= octile - 1e-12, "h {} below the octile {}", here, octile);
                for (next, length) in moves(&grid, &blocked, cell) {
                    let step = cost.step(length, potential[next]);
                    proptest::prop_assert!(
                        here <= step + h(next).0 + 1e-12,
                        "h({}) = {} > step {} + h({}) = {}", cell, here, step, next, h(next).0
                    );
                }
            }
        }
    }

    #[test]
    fn goal_ring_bound_is_exact_where_the_extra_cost_is_uniform() {
        // P = 0 everywhere and P_min = −0.5: every step costs 1.5 × its length, the ring bound
        // is 1.5 × the octile distance (the true cost-to-go on an open grid) and A* walks
        // straight to the goal; the octile distance alone sees two thirds of it and floods.
        let grid = grid(80, 80);
        let (potential, blocked) = (vec![0.0; grid.len()], vec![false; grid.len()]);
        let cost = StepCost {
            weight: 1.0,
            minimum: -0.5,
        };
        let (start, goal) = (grid.index(5, 10), grid.index(70, 60));
        let mut search = PathSearch::new(grid.len());
        let rings = search
            .search_with(
                &grid,
                &potential,
                &blocked,
                cost,
                start,
                goal,
                Heuristic::GoalRings,
            )
            .unwrap();
        let ring_expanded = search.expanded();
        let octile = search
            .search_with(&grid, &potential, &blocked, cost, start, goal, Heuristic::Octile)
            .unwrap();
        let octile_expanded = search.expanded();
        assert!((rings - octile).abs() < 1e-9);
        assert!((rings - 1.5 * 0.1 * (65.0 + 50.0 * (std::f64::consts::SQRT_2 - 1.0))).abs() < 1e-9);
        // Only cells on cheapest paths (the 16 × 51 parallelogram between the two) have
        // f = cost; ties among them leave in push order.
        assert!(ring_expanded <= 16 * 51, "ring bound expanded {ring_expanded}");
        assert!(
            octile_expanded > 5 * ring_expanded,
            "octile {octile_expanded}, rings {ring_expanded}"
        );
    }

    #[test]
    fn search_builds_the_ring_bound_only_for_long_searches() {
        // A uniform extra cost, on which the two heuristics expand different numbers of cells.
        let grid = grid(100, 100);
        let (potential, blocked) = (vec![0.0; grid.len()], vec![false; grid.len()]);
        let cost = StepCost {
            weight: 1.0,
            minimum: -0.5,
        };
        let mut search = PathSearch::for_grid(&grid);
        for (start, goal, rings) in [
            (grid.index(50, 50), grid.index(55, 50), false),
            (grid.index(5, 5), grid.index(95, 95), true),
        ] {
            assert_eq!(PathSearch::chooses_rings(&grid, start, goal), rings);
            let heuristic = if rings {
                Heuristic::GoalRings
            } else {
                Heuristic::Octile
            };
            let other = if rings {
                Heuristic::Octile
            } else {
                Heuristic::GoalRings
            };
            let expanded = |search: &mut PathSearch, heuristic| {
                search
                    .search_with(&grid, &potential, &blocked, cost, start, goal, heuristic)
                    .unwrap();
                search.expanded()
            };
            let (chosen, unchosen) = (expanded(&mut search, heuristic), expanded(&mut search, other));
            assert_ne!(chosen, unchosen);
            search
                .search(&grid, &potential, &blocked, cost, start, goal)
                .unwrap();
            assert_eq!(search.expanded(), chosen);
        }
    }

    #[test]
    fn open_list_pops_in_order_of_estimate() {
        // Pushes and pops interleaved as in a search: estimates at or above the last one popped,
        // coarse, so many are equal. Each pop must give an entry of the least estimate held.
        let mut open = OpenList::with_capacity(20_000);
        let mut reference = std::collections::BinaryHeap::new();
        let mut estimates = Vec::new();
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut last = 0.0;
        let mut popped = 0;
        for _ in 0..20_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            if state % 5 < 3 || reference.is_empty() {
                let estimate = last + ((state >> 40) % 64) as f64 * 0.125;
                open.push(estimate, estimates.len() as u32);
                estimates.push(estimate);
                reference.push(std::cmp::Reverse(estimate.to_bits()));
            } else {
                let cell = open.pop().unwrap();
                let std::cmp::Reverse(least) = reference.pop().unwrap();
                assert_eq!(estimates[cell as usize].to_bits(), least);
                last = f64::from_bits(least);
                popped += 1;
            }
        }
        while let Some(std::cmp::Reverse(least)) = reference.pop() {
            let cell = open.pop().unwrap();
            assert_eq!(estimates[cell as usize].to_bits(), least);
        }
        assert_eq!(open.pop(), None);
        assert!(popped > 5_000);
    }

    #[test]
    fn open_grid_path_costs_the_octile_distance() {
        let grid = grid(12, 8);
        let (potential, blocked) = (vec![0.0; grid.len()], vec![false; grid.len()]);
        let mut search = PathSearch::new(grid.len());
        let cost = StepCost {
            weight: 2.0,
            minimum: 0.0,
        };
        let total = search
            .search(
                &grid,
                &potential,
                &blocked,
                cost,
                grid.index(1, 1),
                grid.index(9, 4),
            )
            .unwrap();
        assert!((total - 0.1 * (5.0 + 3.0 * std::f64::consts::SQRT_2)).abs() < 1e-12);
    }

    #[test]
    fn wall_forces_a_detour_without_corner_cutting() {
        let grid = grid(10, 10);
        let mut blocked = vec![false; grid.len()];
        for row in 0..8 {
            blocked[grid.index(5, row)] = true;
        }
        let potential = vec![0.0; grid.len()];
        let mut search = PathSearch::new(grid.len());
        let cost = StepCost {
            weight: 1.0,
            minimum: 0.0,
        };
        search
            .search(
                &grid,
                &potential,
                &blocked,
                cost,
                grid.index(2, 2),
                grid.index(7, 2),
            )
            .unwrap();
        for pair in search.path().windows(2) {
            let (a, b) = (
                grid.column_row(pair[0] as usize),
                grid.column_row(pair[1] as usize),
            );
            assert!(!blocked[pair[1] as usize]);
            if a.0 != b.0 && a.1 != b.1 {
                assert!(!blocked[grid.index(b.0, a.1)] && !blocked[grid.index(a.0, b.1)]);
            }
        }
        assert!(search.path().iter().any(|&c| grid.column_row(c as usize).1 == 8));
    }

    #[test]
    fn enclosed_goal_is_unreachable_and_blocked_goal_is_an_error() {
        let grid = grid(10, 10);
        let mut blocked = vec![false; grid.len()];
        for (column, row) in [(6, 5), (7, 5), (8, 5), (6, 6), (8, 6), (6, 7), (7, 7), (8, 7)] {
            blocked[grid.index(column, row)] = true;
        }
        let potential = vec![0.0; grid.len()];
        let mut search = PathSearch::new(grid.len());
        let cost = StepCost {
            weight: 1.0,
            minimum: 0.0,
        };
        let goal = grid.index(7, 6);
        assert_eq!(
            search.search(&grid, &potential, &blocked, cost, grid.index(2, 2), goal),
            Err(PathSearchError::Unreachable)
        );
        assert_eq!(
            search.search(
                &grid,
                &potential,
                &blocked,
                cost,
                grid.index(2, 2),
                grid.index(6, 5)
            ),
            Err(PathSearchError::GoalBlocked(grid.index(6, 5)))
        );
        assert_eq!(
            search.search(&grid, &potential, &blocked, cost, 0, goal),
            Err(PathSearchError::StartOutside(0))
        );
    }

    #[test]
    fn simplified_path_keeps_the_ends_and_the_corner() {
        let grid = grid(10, 10);
        let cells: Vec<u32> = [(1, 1), (2, 1), (3, 1), (4, 1), (4, 2), (4, 3), (4, 4)]
            .iter()
            .map(|&(c, r)| grid.index(c, r) as u32)
            .collect();
        let (mut keep, mut stack, mut out) = (Vec::new(), Vec::new(), Vec::new());
        let start = Point::new(0.14, 0.16);
        simplify_path(&grid, &cells, start, 0.05, &mut keep, &mut stack, &mut out);
        assert_eq!(out.len(), 3);
        assert_eq!(out[0], start);
        assert!((out[1] - grid.centre(grid.index(4, 1))).norm() < 1e-12);
        assert!((out[2] - grid.centre(grid.index(4, 4))).norm() < 1e-12);
    }
}
