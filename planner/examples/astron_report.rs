#![allow(missing_docs)]
// The counting allocator below is the one unsafe part: it forwards to the system allocator.
#![allow(unsafe_code)]
//! Prints the ASTRON figures of BENCHMARKS.md that criterion does not: graph sizes per fixture,
//! scaling over generated cafés, and path quality against the visibility-graph reference.
//!
//! Run: `cargo run --release -p planner --example astron_report`.
//!
//! Times here are medians of repeated single runs (`Instant`), for the scaling table only; the
//! fixture timings in BENCHMARKS.md come from criterion (`cargo bench -p planner`).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// Counts live heap bytes and their peak, to report the peak memory of a construction.
struct PeakCounter;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

// SAFETY: every call is forwarded unchanged to the system allocator; the counters are atomics
// that never influence the returned memory.
unsafe impl GlobalAlloc for PeakCounter {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: same contract as the caller's.
        let pointer = unsafe { System.alloc(layout) };
        if !pointer.is_null() {
            let live = LIVE.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
            PEAK.fetch_max(live, Ordering::Relaxed);
        }
        pointer
    }
    unsafe fn dealloc(&self, pointer: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(pointer, layout) };
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
    }
}

#[global_allocator]
static ALLOCATOR: PeakCounter = PeakCounter;

/// Peak heap bytes above the level at the call, while `work` runs.
fn peak_bytes<T>(work: impl FnOnce() -> T) -> (T, usize) {
    let base = LIVE.load(Ordering::Relaxed);
    PEAK.store(base, Ordering::Relaxed);
    let value = work();
    (value, PEAK.load(Ordering::Relaxed).saturating_sub(base))
}

use planner::action_graph::ActionGraphParams;
use planner::geometry::Point;
use planner::knowledge::Knowledge;
use planner::methods::{self, Method};
use planner::plan::PlanStep;
use planner::reference::{shortest_path, shortest_path_keeping, KeptClearance};
use planner::synthetic::{cafe, wdag_cafe, CafeSpec};
use planner::world::World;

#[path = "../tests/support/astron_fixtures.rs"]
mod astron_fixtures;

use astron_fixtures::{fixture, FIXTURES};

fn median_ms(mut samples: Vec<f64>) -> f64 {
    samples.sort_by(f64::total_cmp);
    samples[samples.len() / 2]
}

fn sizes_and_times(world: &World, runs: usize) -> (usize, usize, usize, usize, f64, f64) {
    let knowledge = Knowledge::astron();
    let params = ActionGraphParams::default();
    let (mut build, mut plan) = (Vec::new(), Vec::new());
    let mut last = None;
    for _ in 0..runs {
        let started = Instant::now();
        let graph = methods::build(world, &knowledge, Method::ActionGraph, &params).unwrap();
        let built = Instant::now();
        let result = graph.plan(&knowledge);
        plan.push(built.elapsed().as_secs_f64() * 1e3);
        build.push((built - started).as_secs_f64() * 1e3);
        last = Some((graph, result));
    }
    let (graph, result) = last.unwrap();
    (
        graph.graph.layers.len(),
        graph.graph.node_count(),
        graph.graph.edge_count(),
        result.strategies.iter().filter(|s| s.cost.is_some()).count(),
        median_ms(build),
        median_ms(plan),
    )
}

/// One start/goal pair of the path-quality table.
#[derive(Clone, Copy)]
struct PairQuality {
    start: Point,
    goal: Point,
    plan: f64,
    /// Reference inflated by the robot radius only.
    radius_reference: f64,
    /// Reference inflated by radius + clearance margin, or the radius only where that does not
    /// fit the pair (see `kept` and `shortest_path_keeping`).
    fair_reference: f64,
    kept: KeptClearance,
}

/// Plan length against both references for `pairs` random free start/goal pairs of a
/// navigation-only world; pairs the radius-only reference cannot connect are skipped.
fn path_quality(world: &World, pairs: usize, seed: u64) -> Vec<PairQuality> {
    let knowledge = Knowledge::astron();
    let params = ActionGraphParams::default();
    let margin = params.movement.clearance_margin;
    let collision = world.collision_world(&world.initial_state());
    // The planner leads only through passages that leave `passage_clearance` beside the robot
    // (DESIGN.md §7): the reference follows the same rule, a disc that much larger, and the
    // margin beyond it that the paths keep where there is room.
    let passage = params.movement.passage_clearance.max(0.0);
    let radius = world.robot.radius() + passage;
    let margin = (margin - passage).max(0.0);
    let mut state = seed | 1;
    let mut random = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let (min, max) = (world.map.min, world.map.max);
    let mut free_point = || loop {
        let point = Point::new(
            min.x + random() * (max.x - min.x),
            min.y + random() * (max.y - min.y),
        );
        if collision.point_free(&point, radius + 0.02) {
            return point;
        }
    };
    let mut results = Vec::new();
    while results.len() < pairs {
        let (start, goal) = (free_point(), free_point());
        if (goal - start).norm() < 1.0 {
            continue;
        }
        let Some(reference) = shortest_path(&collision, start, goal, radius) else {
            continue;
        };
        let (fair, kept) = shortest_path_keeping(&collision, start, goal, radius, margin)
            .expect("the radius-only reference connects the pair");
        let mut scene = world.clone();
        scene.robot.pose.position = start;
        scene.task.goal = Some(goal);
        let graph = methods::build(&scene, &knowledge, Method::ActionGraph, &params).unwrap();
        let result = graph.plan(&knowledge);
        let Some(plan) = result.best_plan() else {
            println!("  planner found no path where the reference did: {start:?} → {goal:?}");
            continue;
        };
        assert!(plan.steps.iter().all(|s| matches!(s, PlanStep::Movement { .. })));
        results.push(PairQuality {
            start,
            goal,
            plan: plan.cost,
            radius_reference: reference.length,
            fair_reference: fair.length,
            kept,
        });
    }
    results
}

/// Mean and max of `values` (NaN for an empty list).
fn mean_max(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut sum, mut count, mut max) = (0.0, 0usize, f64::NEG_INFINITY);
    for value in values {
        sum += value;
        count += 1;
        max = max.max(value);
    }
    if count == 0 {
        (f64::NAN, f64::NAN)
    } else {
        (sum / count as f64, max)
    }
}

/// Table rows for `results`: radius-only reference; fair reference (margin, radius only where the
/// margin does not fit, see `shortest_path_keeping`); fair reference over the margin-kept pairs only.
fn quality_row(name: &str, results: &[PairQuality]) {
    let (radius_mean, radius_max) = mean_max(results.iter().map(|q| q.plan / q.radius_reference));
    let (fair_mean, fair_max) = mean_max(results.iter().map(|q| q.plan / q.fair_reference));
    let kept: Vec<&PairQuality> = results
        .iter()
        .filter(|q| q.kept == KeptClearance::Margin)
        .collect();
    let (kept_mean, kept_max) = mean_max(kept.iter().map(|q| q.plan / q.fair_reference));
    let fair_min = results
        .iter()
        .map(|q| q.plan / q.fair_reference)
        .fold(f64::INFINITY, f64::min);
    println!(
        "| {name} | {} | {radius_mean:.3} | {radius_max:.3} | {fair_mean:.3} | {fair_max:.3} | {fair_min:.3} | {} / {} | {kept_mean:.3} | {kept_max:.3} |",
        results.len(),
        results.iter().filter(|q| q.kept == KeptClearance::EndWithinMargin).count(),
        results.iter().filter(|q| q.kept == KeptClearance::RouteTooNarrow).count(),
    );
}

fn main() {
    println!("## Fixtures (layers, nodes, edges, reachable strategies)\n");
    println!(
        "| fixture | layers | nodes | edges | reachable strategies | build ms (median of 20) | plan ms |"
    );
    println!("|---|---|---|---|---|---|---|");
    for name in FIXTURES {
        let (layers, nodes, edges, reachable, build, plan) = sizes_and_times(&fixture(name), 20);
        println!("| {name} | {layers} | {nodes} | {edges} | {reachable} | {build:.2} | {plan:.3} |");
    }

    println!("\n## Scaling over generated cafés (robot with speaker and manipulator)\n");
    println!("| tables | objects | layers | nodes | edges | build ms (median of 5) | plan ms |");
    println!("|---|---|---|---|---|---|---|");
    for tables in [5usize, 20, 80] {
        let world = cafe(&CafeSpec {
            tables,
            seed: 1,
            interactive: true,
        });
        let (layers, nodes, edges, _, build, plan) = sizes_and_times(&world, 5);
        println!(
            "| {tables} | {} | {layers} | {nodes} | {edges} | {build:.1} | {plan:.1} |",
            world.objects.len()
        );
    }

    println!("\n## WDAG: world states and times (eager construction)\n");
    println!("| scene | movable objects | world states (layers) | nodes | edges | build ms (median of 5) | plan ms |");
    println!("|---|---|---|---|---|---|---|");
    let wdag = Knowledge::wdag();
    let wdag_row = |name: &str, movable: String, world: &World| {
        let params = ActionGraphParams::default();
        let (mut build, mut plan) = (Vec::new(), Vec::new());
        let mut sizes = None;
        for _ in 0..5 {
            let started = Instant::now();
            match methods::build(world, &wdag, Method::ActionGraph, &params) {
                Ok(graph) => {
                    let built = Instant::now();
                    let _ = graph.plan(&wdag);
                    plan.push(built.elapsed().as_secs_f64() * 1e3);
                    build.push((built - started).as_secs_f64() * 1e3);
                    sizes = Some((
                        graph.graph.layers.len(),
                        graph.graph.node_count(),
                        graph.graph.edge_count(),
                    ));
                }
                Err(error) => {
                    println!(
                        "| {name} | {movable} | {error} | — | — | {:.1} | — |",
                        started.elapsed().as_secs_f64() * 1e3
                    );
                    return;
                }
            }
        }
        let (layers, nodes, edges) = sizes.unwrap();
        println!(
            "| {name} | {movable} | {layers} | {nodes} | {edges} | {:.1} | {:.2} |",
            median_ms(build),
            median_ms(plan)
        );
    };
    wdag_row(
        "wdag-exp1",
        "2 bottles, 2 chairs, 1 person".to_owned(),
        &fixture("wdag-exp1"),
    );
    for movable in [4usize, 8, 12, 16] {
        wdag_row(
            &format!("generated, {movable} chairs"),
            movable.to_string(),
            &wdag_cafe(movable, 1),
        );
    }

    println!("\n## WDAG: eager versus lazy construction on generated cafés\n");
    println!("| movable chairs | eager layers | eager ms | eager peak MiB | lazy layers | lazy ms | lazy peak MiB | same cost |");
    println!("|---|---|---|---|---|---|---|---|");
    for movable in [4usize, 8, 12, 16] {
        let world = wdag_cafe(movable, 1);
        let run = |lazy: bool| {
            let params = ActionGraphParams {
                lazy,
                ..ActionGraphParams::default()
            };
            let mut times = Vec::new();
            let mut outcome = None;
            for _ in 0..3 {
                let started = Instant::now();
                let (result, peak) = peak_bytes(|| {
                    methods::build(&world, &wdag, Method::ActionGraph, &params).map(|graph| {
                        (
                            graph.graph.layers.len(),
                            graph.plan(&wdag).best_plan().map(|p| p.cost),
                        )
                    })
                });
                times.push(started.elapsed().as_secs_f64() * 1e3);
                outcome = Some((result, peak));
            }
            let (result, peak) = outcome.unwrap();
            (result, median_ms(times), peak as f64 / (1024.0 * 1024.0))
        };
        let (eager, eager_ms, eager_peak) = run(false);
        let (lazy, lazy_ms, lazy_peak) = run(true);
        let (eager_layers, eager_cost) = match &eager {
            Ok((layers, cost)) => (layers.to_string(), *cost),
            Err(_) => ("cap (4096)".to_owned(), None),
        };
        let (lazy_layers, lazy_cost) = match &lazy {
            Ok((layers, cost)) => (layers.to_string(), *cost),
            Err(error) => (format!("{error}"), None),
        };
        let same = match (eager_cost, lazy_cost) {
            (Some(e), Some(l)) => {
                if (e - l).abs() < 1e-9 {
                    "yes".to_owned()
                } else {
                    format!("no ({e:.3} vs {l:.3})")
                }
            }
            _ => "— (eager capped)".to_owned(),
        };
        println!(
            "| {movable} | {eager_layers} | {eager_ms:.1} | {eager_peak:.1} | {lazy_layers} | {lazy_ms:.1} | {lazy_peak:.1} | {same} |"
        );
    }

    println!("\n## Path quality: plan length / reference shortest length (navigation only)\n");
    println!(
        "Radius: reference inflated by the robot radius plus the passage clearance (the planner's rule, \
         DESIGN.md §7) only. Fair: inflated by radius + clearance margin ({} m), radius only for the pairs where start or goal is within the margin of an obstacle or the \
         margin path leaves the radius path's route (\"fallback\": end within margin / route too narrow).\n",
        ActionGraphParams::default().movement.clearance_margin
    );
    println!("| scene | pairs | radius mean | radius max | fair mean | fair max | fair min | fallback (end / route) | fair mean, margin kept | fair max, margin kept |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let mut scenes: Vec<(String, World)> =
        vec![("astron-exp3-robot1".to_owned(), fixture("astron-exp3-robot1"))];
    for tables in [5usize, 20] {
        scenes.push((
            format!("generated café, {tables} tables"),
            cafe(&CafeSpec {
                tables,
                seed: 2,
                interactive: false,
            }),
        ));
    }
    let mut all = Vec::new();
    for (name, world) in &scenes {
        let results = path_quality(world, 20, 11);
        quality_row(name, &results);
        all.extend(results.into_iter().map(|q| (name.clone(), q)));
    }
    let pairs: Vec<PairQuality> = all.iter().map(|(_, q)| *q).collect();
    quality_row("all", &pairs);
    println!("\nWorst pairs against the fair reference (ratio > 1.08):\n");
    let mut worst: Vec<&(String, PairQuality)> = all
        .iter()
        .filter(|(_, q)| q.plan / q.fair_reference > 1.08)
        .collect();
    worst.sort_by(|a, b| (b.1.plan / b.1.fair_reference).total_cmp(&(a.1.plan / a.1.fair_reference)));
    for (name, q) in worst {
        println!(
            "- {name}: ({:.3}, {:.3}) → ({:.3}, {:.3}), direct {:.3} m, plan {:.3} m, fair reference {:.3} m ({:?}), radius reference {:.3} m, fair ratio {:.3}",
            q.start.x,
            q.start.y,
            q.goal.x,
            q.goal.y,
            (q.goal - q.start).norm(),
            q.plan,
            q.fair_reference,
            q.kept,
            q.radius_reference,
            q.plan / q.fair_reference,
        );
    }
}
