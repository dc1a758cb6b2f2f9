#![allow(missing_docs)]
//! How many cells the approach tick's path search expands with other admissible heuristics (the
//! goal-ring bound it uses among them), and two reference searches: the study behind
//! BENCHMARKS.md's "What was tried for the 160 k tick". Every search here is a plain, independent
//! A* over the field's cost grid (same moves, same step cost `len · (1 + C·max(0, P − P_min))` as
//! `planner::mpf::astar`) that re-opens closed cells, so inconsistent heuristics stay exact; each
//! row checks its cost against the octile search's. Counts, not times: the variants are written for
//! clarity.
//!
//! Run: `cargo run --release -p planner --example mpf_search_study [TABLES] [TICK]` (default
//! the 80-table café at tick 10 of the `reliabilities` pattern of `mpf_ticks`).

#[path = "../tests/support/mpf_scene.rs"]
mod mpf_scene;

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use planner::geometry::Point;
use planner::mpf::field::PersonEstimate;
use planner::mpf::grid::Grid;

const MOVES: [(i64, i64); 8] = [
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (-1, 1),
    (1, -1),
    (-1, -1),
];
const SQRT_2: f64 = std::f64::consts::SQRT_2;

/// The cell a move from `cell` enters, when the search may make it (no frame, no blocked cell,
/// no corner cutting).
fn step(grid: &Grid, blocked: &[bool], cell: usize, dc: i64, dr: i64) -> Option<usize> {
    let (column, row) = grid.column_row(cell);
    let (c, r) = (column as i64 + dc, row as i64 + dr);
    if c < 1 || r < 1 || c >= grid.columns as i64 - 1 || r >= grid.rows as i64 - 1 {
        return None;
    }
    let next = grid.index(c as usize, r as usize);
    let corner = dc != 0
        && dr != 0
        && (blocked[grid.index(c as usize, row)] || blocked[grid.index(column, r as usize)]);
    (!blocked[next] && !corner).then_some(next)
}

fn length(grid: &Grid, dc: i64, dr: i64) -> f64 {
    if dc != 0 && dr != 0 {
        SQRT_2 * grid.resolution
    } else {
        grid.resolution
    }
}

/// Least cost from every cell to the `sources`, a step into cell m costing `len · weight(m)`.
fn distances_to(grid: &Grid, blocked: &[bool], weight: &dyn Fn(usize) -> f64, sources: &[usize]) -> Vec<f64> {
    let mut best = vec![f64::INFINITY; grid.len()];
    let mut open = BinaryHeap::new();
    for &source in sources {
        best[source] = 0.0;
        open.push(Reverse((0u64, source)));
    }
    while let Some(Reverse((bits, cell))) = open.pop() {
        let here = f64::from_bits(bits);
        if here > best[cell] {
            continue;
        }
        for (dc, dr) in MOVES {
            // The move from `from` into `cell` is the reverse of this one.
            if let Some(from) = step(grid, blocked, cell, -dc, -dr) {
                let reached = here + length(grid, dc, dr) * weight(cell);
                if reached < best[from] {
                    best[from] = reached;
                    open.push(Reverse((reached.to_bits(), from)));
                }
            }
        }
    }
    best
}

/// A* with re-opening; returns the cost and the number of expansions.
fn search(
    grid: &Grid,
    blocked: &[bool],
    weight: &[f64],
    h: &dyn Fn(usize) -> f64,
    start: usize,
    goal: usize,
) -> (f64, usize) {
    let mut best = vec![f64::INFINITY; grid.len()];
    let mut closed = vec![false; grid.len()];
    let mut open = BinaryHeap::new();
    best[start] = 0.0;
    open.push(Reverse((h(start).to_bits(), start)));
    let mut expanded = 0;
    while let Some(Reverse((_, cell))) = open.pop() {
        if closed[cell] {
            continue;
        }
        closed[cell] = true;
        if cell == goal {
            return (best[cell], expanded);
        }
        expanded += 1;
        for (dc, dr) in MOVES {
            if let Some(next) = step(grid, blocked, cell, dc, dr) {
                let reached = best[cell] + length(grid, dc, dr) * weight[next];
                if reached < best[next] {
                    best[next] = reached;
                    closed[next] = false;
                    open.push(Reverse(((reached + h(next)).to_bits(), next)));
                }
            }
        }
    }
    (f64::INFINITY, expanded)
}

/// Bidirectional NBA* (Pijls and Post) with octile heuristics both ways.
fn nba(
    grid: &Grid,
    blocked: &[bool],
    weight: &[f64],
    start: usize,
    goal: usize,
    octile: &dyn Fn(usize, usize) -> f64,
) -> (f64, usize) {
    let mut best = [vec![f64::INFINITY; grid.len()], vec![f64::INFINITY; grid.len()]];
    let mut done = vec![false; grid.len()];
    let mut open = [BinaryHeap::new(), BinaryHeap::new()];
    let (target, origin) = ([goal, start], [start, goal]);
    best[0][start] = 0.0;
    best[1][goal] = 0.0;
    let first = octile(start, goal);
    open[0].push(Reverse((first.to_bits(), start)));
    open[1].push(Reverse((first.to_bits(), goal)));
    let (mut meeting, mut expanded, mut top) = (f64::INFINITY, 0, [first, first]);
    while !open[0].is_empty() && !open[1].is_empty() {
        let side = usize::from(open[0].len() > open[1].len());
        let other = 1 - side;
        let Reverse((_, cell)) = open[side].pop().unwrap();
        if !done[cell] {
            done[cell] = true;
            let here = best[side][cell];
            if here + octile(cell, target[side]) < meeting
                && here + top[other] - octile(cell, origin[side]) < meeting
            {
                expanded += 1;
                for (dc, dr) in MOVES {
                    let Some(next) = step(grid, blocked, cell, dc, dr) else {
                        continue;
                    };
                    if done[next] {
                        continue;
                    }
                    // Forward, a step enters `next`; backward, the forward step enters `cell`.
                    let entered = if side == 0 { next } else { cell };
                    let reached = here + length(grid, dc, dr) * weight[entered];
                    if reached < best[side][next] {
                        best[side][next] = reached;
                        open[side].push(Reverse(((reached + octile(next, target[side])).to_bits(), next)));
                        meeting = meeting.min(reached + best[other][next]);
                    }
                }
            }
        }
        if let Some(Reverse((bits, _))) = open[side].peek() {
            top[side] = f64::from_bits(*bits);
        }
    }
    (meeting, expanded)
}

/// The potential part's lower bound from K × K blocks: each block's least extra weight over its
/// 3 × 3 block neighbourhood, a Dijkstra over blocks (K cells per block step), zero around the
/// goal's block. A K-step piece of any path starts in a block and stays in its neighbourhood,
/// and is at least K cells long, so this bounds the potential part (not consistently).
fn block_bound(grid: &Grid, blocked: &[bool], extra: &[f64], goal: usize, k: usize) -> Vec<f64> {
    let (columns, rows) = (grid.columns.div_ceil(k), grid.rows.div_ceil(k));
    let block = |cell: usize| {
        let (c, r) = grid.column_row(cell);
        (r / k) * columns + c / k
    };
    let mut least = vec![f64::INFINITY; columns * rows];
    for cell in (0..grid.len()).filter(|&c| !blocked[c]) {
        least[block(cell)] = least[block(cell)].min(extra[cell]);
    }
    let around = |b: usize| {
        let (c, r) = ((b % columns) as i64, (b / columns) as i64);
        (-1..=1)
            .flat_map(move |dr| (-1..=1).map(move |dc| (c + dc, r + dr)))
            .filter(move |&(c, r)| c >= 0 && r >= 0 && c < columns as i64 && r < rows as i64)
            .map(move |(c, r)| r as usize * columns + c as usize)
    };
    let dilated: Vec<f64> = (0..least.len())
        .map(|b| around(b).map(|n| least[n]).fold(f64::INFINITY, f64::min))
        .collect();
    let mut best = vec![f64::INFINITY; least.len()];
    let mut open = BinaryHeap::new();
    for b in around(block(goal)) {
        best[b] = 0.0;
        open.push(Reverse((0u64, b)));
    }
    let piece = k as f64 * grid.resolution;
    while let Some(Reverse((bits, b))) = open.pop() {
        let here = f64::from_bits(bits);
        if here > best[b] {
            continue;
        }
        for a in around(b) {
            let reached = here + piece * dilated[a];
            if dilated[a].is_finite() && reached < best[a] {
                best[a] = reached;
                open.push(Reverse((reached.to_bits(), a)));
            }
        }
    }
    (0..grid.len())
        .map(|cell| best[block(cell)])
        .map(|d| if d.is_finite() { d } else { 0.0 })
        .collect()
}

/// Chained-disc lengths: the least length of a path from each cell to the goal outside discs
/// (centre, radius), chained through the discs (the people-disc bound an earlier build's search used).
fn outside_length(grid: &Grid, goal: Point, centres: &[Point], radii: &[f64]) -> impl Fn(Point) -> f64 {
    let slack = SQRT_2 * grid.resolution;
    let n = centres.len();
    let mut chain: Vec<f64> = (0..n)
        .map(|i| {
            if radii[i] < 0.0 {
                f64::INFINITY
            } else {
                ((goal - centres[i]).norm() - radii[i] - slack).max(0.0)
            }
        })
        .collect();
    for _ in 0..n {
        for i in (0..n).filter(|&i| radii[i] >= 0.0) {
            for j in (0..n).filter(|&j| radii[j] >= 0.0 && j != i) {
                let gap = ((centres[i] - centres[j]).norm() - radii[i] - radii[j] - slack).max(0.0);
                chain[i] = chain[i].min(chain[j] + gap);
            }
        }
    }
    let (centres, radii) = (centres.to_vec(), radii.to_vec());
    move |p: Point| {
        let direct = ((p - goal).norm() - slack).max(0.0);
        (0..centres.len())
            .map(|i| ((p - centres[i]).norm() - radii[i] - slack).max(0.0) + chain[i])
            .fold(direct, f64::min)
    }
}

fn main() {
    let mut args = std::env::args()
        .skip(1)
        .map(|a| a.parse::<usize>().expect("a number"));
    let (tables, tick) = (args.next().unwrap_or(80), args.next().unwrap_or(10));
    let mut scene = mpf_scene::cafe_scene(tables, 8);
    let mut people = scene.people.clone();
    mpf_scene::vary_reliabilities(&mut people, tick);
    // The image-only and voice-only fields, for the poses-only bound.
    let only = |reliability: f64| -> Vec<PersonEstimate> {
        people
            .iter()
            .map(|p| PersonEstimate { reliability, ..*p })
            .collect()
    };
    scene.planner.plan(&only(0.0), 0.9, scene.robot).unwrap();
    let image_only = scene.planner.field().potential().to_vec();
    scene.planner.plan(&only(1.0), 1.0, scene.robot).unwrap();
    let voice_only = scene.planner.field().potential().to_vec();
    let plan = scene.planner.plan(&people, 0.9, scene.robot).unwrap();
    let field = scene.planner.field();
    let grid = *field.grid();
    let (potential, blocked, obstacle) = (field.potential(), field.blocked(), field.obstacle_potential());
    let c = scene.planner.params().step_cost_weight;
    let minimum = plan.destination_potential;
    let weight: Vec<f64> = potential
        .iter()
        .map(|p| 1.0 + c * (p - minimum).max(0.0))
        .collect();
    let extra: Vec<f64> = weight.iter().map(|w| w - 1.0).collect();
    let (start, goal) = (grid.cell_at(&scene.robot).unwrap(), plan.destination_cell);
    let octile_between = |a: usize, b: usize| {
        let ((ac, ar), (bc, br)) = (grid.column_row(a), grid.column_row(b));
        let (dx, dy) = (ac.abs_diff(bc) as f64, ar.abs_diff(br) as f64);
        grid.resolution * (dx.max(dy) + (SQRT_2 - 1.0) * dx.min(dy))
    };
    let octile = |n: usize| octile_between(n, goal);
    let centres: Vec<Point> = people.iter().map(|p| p.pose_map_person.position).collect();
    let cutoff = scene.planner.params().field.person_cutoff;
    let e = -c * minimum;
    let goal_point = grid.centre(goal);

    let (reference, octile_expanded) = search(&grid, blocked, &weight, &octile, start, goal);
    println!(
        "café of {tables} tables ({} cells), tick {tick}: path cost {reference:.6}",
        grid.len()
    );
    println!("| heuristic | cells expanded | h(start) |\n|---|---|---|");
    let row = |name: &str, (cost, expanded): (f64, usize), h_start: f64| {
        assert!(
            (cost - reference).abs() < 1e-9,
            "{name}: {cost} against {reference}"
        );
        println!("| {name} | {expanded} | {h_start:.2} |");
    };
    row("octile", (reference, octile_expanded), octile(start));
    let one_level = |n: usize| {
        let p = grid.centre(n);
        let nearest = centres
            .iter()
            .map(|c| (p - c).norm())
            .fold(f64::INFINITY, f64::min);
        octile(n) + e * (nearest - cutoff - SQRT_2 * grid.resolution).max(0.0)
    };
    row(
        "one-level people-disc bound",
        search(&grid, blocked, &weight, &one_level, start, goal),
        one_level(start),
    );
    let chained = outside_length(&grid, goal_point, &centres, &vec![cutoff; centres.len()]);
    let chained_h = |n: usize| octile(n) + e * chained(grid.centre(n));
    row(
        "chained discs",
        search(&grid, blocked, &weight, &chained_h, start, goal),
        chained_h(start),
    );
    // Four levels: discs around each person holding the free cells nearer to them of extra
    // weight below e·k/4.
    let levels = 4;
    let mut radii = vec![vec![-1.0f64; centres.len()]; levels];
    for cell in (0..grid.len()).filter(|&c| !blocked[c] && extra[c] < e) {
        let p = grid.centre(cell);
        let (i, d) = centres
            .iter()
            .map(|c| (p - c).norm())
            .enumerate()
            .fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
        for (k, level) in radii.iter_mut().enumerate() {
            if extra[cell] < e * (k + 1) as f64 / levels as f64 {
                level[i] = level[i].max(d + 1e-9);
            }
        }
    }
    let level_lengths: Vec<_> = radii
        .iter()
        .map(|r| outside_length(&grid, goal_point, &centres, r))
        .collect();
    let levelled = |n: usize| {
        octile(n)
            + level_lengths
                .iter()
                .map(|l| e / levels as f64 * l(grid.centre(n)))
                .sum::<f64>()
    };
    row(
        "four levels of chained discs",
        search(&grid, blocked, &weight, &levelled, start, goal),
        levelled(start),
    );
    let length_to_goal = distances_to(&grid, blocked, &|_| 1.0, &[goal]);
    let geodesic = |n: usize| length_to_goal[n].max(octile(n)) + e * chained(grid.centre(n));
    row(
        "exact length (perfect ALT) + chained discs",
        search(&grid, blocked, &weight, &geodesic, start, goal),
        geodesic(start),
    );
    for k in [2, 4] {
        let blocks = block_bound(&grid, blocked, &extra, goal, k);
        let h = |n: usize| octile(n) + blocks[n];
        row(
            &format!("{k} × {k} block bound"),
            search(&grid, blocked, &weight, &h, start, goal),
            h(start),
        );
    }
    row(
        "bidirectional NBA*, octile",
        nba(&grid, blocked, &weight, start, goal, &octile_between),
        octile(start),
    );
    let poses_only: Vec<f64> = (0..grid.len())
        .map(|i| image_only[i] + voice_only[i] - obstacle[i])
        .collect();
    let zero: Vec<usize> = (0..grid.len())
        .filter(|&i| !blocked[i] && poses_only[i] <= minimum)
        .collect();
    let poses_bound = distances_to(&grid, blocked, &|m| c * (poses_only[m] - minimum).max(0.0), &zero);
    let poses_h = |n: usize| {
        octile(n)
            + if poses_bound[n].is_finite() {
                poses_bound[n]
            } else {
                0.0
            }
    };
    row(
        "distance field from the poses alone",
        search(&grid, blocked, &weight, &poses_h, start, goal),
        poses_h(start),
    );
    // The goal-ring bound (`planner::mpf::astar`'s `Heuristic::GoalRings`), from its
    // definition: half-cell rings of octile distance φ around the goal, each ring's slope 1 +
    // the least extra cost of a free cell within one diagonal step nearer the goal, h = ∫ slope.
    let width = grid.resolution / 2.0;
    let ring_of = |n: usize| (octile(n) / width) as usize;
    let rings = (0..grid.len()).map(ring_of).max().unwrap() + 1;
    let mut on_ring = vec![f64::INFINITY; rings];
    for cell in (0..grid.len()).filter(|&c| !blocked[c]) {
        on_ring[ring_of(cell)] = on_ring[ring_of(cell)].min(extra[cell]);
    }
    let reach = (SQRT_2 * grid.resolution / width).ceil() as usize;
    let mut inner_edge = vec![0.0; rings + 1];
    for k in 0..rings {
        let least = on_ring[k.saturating_sub(reach)..=k]
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        inner_edge[k + 1] = inner_edge[k] + width * (1.0 + if least.is_finite() { least } else { 0.0 });
    }
    let ring_bound = |n: usize| {
        let (k, phi) = (ring_of(n), octile(n));
        inner_edge[k] + (inner_edge[k + 1] - inner_edge[k]) * (phi - k as f64 * width) / width
    };
    row(
        "goal rings (the search's bound on long searches)",
        search(&grid, blocked, &weight, &ring_bound, start, goal),
        ring_bound(start),
    );
    let extra_to_goal = distances_to(&grid, blocked, &|m| extra[m], &[goal]);
    let exact_parts = |n: usize| length_to_goal[n].max(octile(n)) + extra_to_goal[n];
    row(
        "exact length + exact potential part (reference)",
        search(&grid, blocked, &weight, &exact_parts, start, goal),
        exact_parts(start),
    );
    let cost_to_go = distances_to(&grid, blocked, &|m| weight[m], &[goal]);
    row(
        "perfect (reference)",
        search(&grid, blocked, &weight, &|n| cost_to_go[n], start, goal),
        cost_to_go[start],
    );
    let zero_at_zero: Vec<f64> = potential.iter().map(|p| 1.0 + c * p.max(0.0)).collect();
    let (other_cost, other_expanded) = search(&grid, blocked, &zero_at_zero, &octile, start, goal);
    println!("\nstep cost len·(1 + C·max(0, P)) instead (another cost, path cost {other_cost:.3}): octile expands {other_expanded}");
}
