#![allow(missing_docs)]
//! Criterion benchmarks of the multimodal potential field.
//!
//! - `tick/<cells>`: one planning tick (field update for 8 people with changing reliabilities,
//!   destination, A*, path simplification) on generated cafés of about 40 000 and 160 000 cells;
//! - `tick_moving/<cells>`: the same with every person's pose changed every tick, so all eight
//!   stencils are recomputed (the worst case);
//! - the path search alone on the same cost grid (the field of the scene), same start, goal and
//!   step cost; the setup asserts all three find the same cost:
//!   - `astar/pathfinding/<cells>`: the `pathfinding` crate's A* with the octile distance;
//!   - `astar/ours_octile/<cells>`: ours with the same heuristic;
//!   - `astar/ours_rings/<cells>`: ours with the goal-ring bound;
//!   - `astar/ours/<cells>`: ours as the planning tick runs it (`PathSearch::search`, which
//!     builds the goal-ring bound on the 160 k café and not on the 40 k one).
//!
//! Run: `cargo bench -p planner --bench mpf`. BENCHMARKS.md reports the figures.

#[path = "../tests/support/mpf_scene.rs"]
mod mpf_scene;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use pathfinding::num_traits::Zero;
use planner::geometry::Vector;
use planner::mpf::astar::{Heuristic, PathSearch, StepCost};
use planner::mpf::grid::Grid;

/// Café sizes: 16 tables ≈ 40 000 cells, 80 tables ≈ 160 000 cells.
const CAFES: [usize; 2] = [16, 80];

fn tick(c: &mut Criterion) {
    let mut group = c.benchmark_group("tick");
    for tables in CAFES {
        let mut scene = mpf_scene::cafe_scene(tables, 8);
        let cells = scene.planner.field().grid().len();
        let mut people = scene.people.clone();
        let mut t = 0;
        group.bench_function(BenchmarkId::from_parameter(cells), |b| {
            b.iter(|| {
                t += 1;
                mpf_scene::vary_reliabilities(&mut people, t);
                scene.planner.plan(&people, 0.9, scene.robot).unwrap()
            })
        });
    }
    group.finish();
    let mut group = c.benchmark_group("tick_moving");
    for tables in CAFES {
        let mut scene = mpf_scene::cafe_scene(tables, 8);
        let cells = scene.planner.field().grid().len();
        let mut people = scene.people.clone();
        let mut t = 0;
        group.bench_function(BenchmarkId::from_parameter(cells), |b| {
            b.iter(|| {
                t += 1;
                mpf_scene::vary_reliabilities(&mut people, t);
                let shift = if t % 2 == 0 { 0.001 } else { -0.001 };
                for person in people.iter_mut() {
                    person.pose_map_person.position += Vector::new(shift, 0.0);
                }
                scene.planner.plan(&people, 0.9, scene.robot).unwrap()
            })
        });
    }
    group.finish();
}

/// A total order on path costs for `pathfinding`, which needs `Ord`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Cost(f64);

impl Eq for Cost {}
impl PartialOrd for Cost {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Cost {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}
impl std::ops::Add for Cost {
    type Output = Cost;
    fn add(self, other: Cost) -> Cost {
        Cost(self.0 + other.0)
    }
}
impl Zero for Cost {
    fn zero() -> Self {
        Cost(0.0)
    }
    fn is_zero(&self) -> bool {
        self.0 == 0.0
    }
}

/// `pathfinding`'s A* with the same moves, step cost and heuristic as `PathSearch`.
fn pathfinding_astar(
    grid: &Grid,
    potential: &[f64],
    blocked: &[bool],
    cost: StepCost,
    start: usize,
    goal: usize,
) -> Option<f64> {
    let (goal_column, goal_row) = grid.column_row(goal);
    let resolution = grid.resolution;
    let free = |column: usize, row: usize| {
        column > 0
            && row > 0
            && column + 1 < grid.columns
            && row + 1 < grid.rows
            && !blocked[grid.index(column, row)]
    };
    let successors = |&(column, row): &(usize, usize)| {
        let mut next = Vec::with_capacity(8);
        let (east, west) = (free(column + 1, row), free(column - 1, row));
        let (north, south) = (free(column, row + 1), free(column, row - 1));
        let diagonal = std::f64::consts::SQRT_2 * resolution;
        for (ok, c, r, length) in [
            (east, column + 1, row, resolution),
            (west, column - 1, row, resolution),
            (north, column, row + 1, resolution),
            (south, column, row - 1, resolution),
            (
                east && north && free(column + 1, row + 1),
                column + 1,
                row + 1,
                diagonal,
            ),
            (
                west && north && free(column - 1, row + 1),
                column - 1,
                row + 1,
                diagonal,
            ),
            (
                east && south && free(column + 1, row - 1),
                column + 1,
                row - 1,
                diagonal,
            ),
            (
                west && south && free(column - 1, row - 1),
                column - 1,
                row - 1,
                diagonal,
            ),
        ] {
            if ok {
                next.push(((c, r), Cost(cost.step(length, potential[grid.index(c, r)]))));
            }
        }
        next
    };
    let heuristic =
        |&(column, row): &(usize, usize)| Cost(octile_metres(grid, (column, row), (goal_column, goal_row)));
    pathfinding::prelude::astar(&grid.column_row(start), successors, heuristic, |&node| {
        node == (goal_column, goal_row)
    })
    .map(|(_, total)| total.0)
}

/// The octile distance in metres between two cells given as (column, row).
fn octile_metres(grid: &Grid, a: (usize, usize), b: (usize, usize)) -> f64 {
    let (dx, dy) = (a.0.abs_diff(b.0) as f64, a.1.abs_diff(b.1) as f64);
    grid.resolution * (dx.max(dy) + (std::f64::consts::SQRT_2 - 1.0) * dx.min(dy))
}

fn astar(c: &mut Criterion) {
    let mut group = c.benchmark_group("astar");
    for tables in CAFES {
        let mut scene = mpf_scene::cafe_scene(tables, 8);
        let plan = scene.planner.plan(&scene.people, 0.9, scene.robot).unwrap();
        let field = scene.planner.field();
        let grid = *field.grid();
        let (potential, blocked) = (field.potential().to_vec(), field.blocked().to_vec());
        let cost = StepCost {
            weight: scene.planner.params().step_cost_weight,
            minimum: plan.destination_potential,
        };
        let start = grid.cell_at(&scene.robot).unwrap();
        let goal = plan.destination_cell;
        let cells = grid.len();
        let mut search = PathSearch::new(cells);
        let theirs = pathfinding_astar(&grid, &potential, &blocked, cost, start, goal).unwrap();
        let ours = search
            .search(&grid, &potential, &blocked, cost, start, goal)
            .unwrap();
        assert!((ours - theirs).abs() < 1e-9, "ours {ours}, pathfinding {theirs}");
        let mut expanded = Vec::new();
        for heuristic in [Heuristic::Octile, Heuristic::GoalRings] {
            let found = search
                .search_with(&grid, &potential, &blocked, cost, start, goal, heuristic)
                .unwrap();
            assert!(
                (found - theirs).abs() < 1e-9,
                "ours ({heuristic:?}) {found}, pathfinding {theirs}"
            );
            expanded.push(search.expanded());
        }
        eprintln!(
            "astar/{cells}: start and goal {:.1} m apart (octile), {} cells expanded with the octile \
             distance, {} with the ring bound; search() builds it: {}",
            octile_metres(&grid, grid.column_row(start), grid.column_row(goal)),
            expanded[0],
            expanded[1],
            PathSearch::chooses_rings(&grid, start, goal)
        );
        group.bench_function(BenchmarkId::new("ours", cells), |b| {
            b.iter(|| {
                search
                    .search(&grid, &potential, &blocked, cost, start, goal)
                    .unwrap()
            })
        });
        group.bench_function(BenchmarkId::new("ours_rings", cells), |b| {
            b.iter(|| {
                search
                    .search_with(
                        &grid,
                        &potential,
                        &blocked,
                        cost,
                        start,
                        goal,
                        Heuristic::GoalRings,
                    )
                    .unwrap()
            })
        });
        group.bench_function(BenchmarkId::new("ours_octile", cells), |b| {
            b.iter(|| {
                search
                    .search_with(&grid, &potential, &blocked, cost, start, goal, Heuristic::Octile)
                    .unwrap()
            })
        });
        group.bench_function(BenchmarkId::new("pathfinding", cells), |b| {
            b.iter(|| pathfinding_astar(&grid, &potential, &blocked, cost, start, goal).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, tick, astar);
criterion_main!(benches);
