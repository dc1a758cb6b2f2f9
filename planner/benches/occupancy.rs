#![allow(missing_docs)]
//! Criterion benchmarks of occupancy-grid maps on the depot (nav2's, 604 × 307 cells of 5 cm,
//! 30.2 × 15.35 m): loading the map files (YAML + PGM, distance transform, components), the
//! movement graph with and without the speckle rule, the action-graph build of
//! `grid-depot.json` and its plan.
//!
//! Run: `cargo bench -p planner --bench occupancy`. BENCHMARKS.md ("Occupancy grids") reports
//! the figures against the goals (build ≤ 30 ms, plan ≤ 2 ms).

use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};
use planner::action_graph::ActionGraphParams;
use planner::knowledge::Knowledge;
use planner::methods::{self, Method};
use planner::movement::{MovementGraph, MovementParams};
use planner::scenario::load_scenario;

fn depot(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let world = load_scenario(&root.join("fixtures/scenarios/grid-depot.json")).unwrap();
    let collision = world.collision_world(&world.initial_state());
    let radius = world.robot.radius();
    let knowledge = Knowledge::astron();
    let params = ActionGraphParams::default();
    let mut group = c.benchmark_group("depot");
    group.bench_function("load_map", |b| {
        b.iter(|| planner::occupancy::load_map(&root.join("fixtures/maps/depot.yaml")).unwrap())
    });
    group.bench_function("movement_graph", |b| {
        b.iter(|| MovementGraph::build(&collision, radius, &MovementParams::default()).unwrap())
    });
    let every_site = MovementParams {
        speckle_max_area: 0.0,
        ..MovementParams::default()
    };
    group.bench_function("movement_graph_every_site", |b| {
        b.iter(|| MovementGraph::build(&collision, radius, &every_site).unwrap())
    });
    group.bench_function("build", |b| {
        b.iter(|| methods::build(&world, &knowledge, Method::ActionGraph, &params).unwrap())
    });
    let graph = methods::build(&world, &knowledge, Method::ActionGraph, &params).unwrap();
    group.bench_function("plan", |b| b.iter(|| graph.plan(&knowledge)));
    group.finish();
}

criterion_group!(benches, depot);
criterion_main!(benches);
