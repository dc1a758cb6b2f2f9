#![allow(missing_docs)]
//! Criterion benchmarks of the ASTRON planner: action-graph build and planning time for every
//! bundled fixture, and build time over generated cafés of 5, 20 and 80 tables.
//!
//! Run: `cargo bench -p planner --bench astron`. BENCHMARKS.md reports the figures and what
//! each is compared against.

use std::path::Path;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use planner::action_graph::ActionGraphParams;
use planner::knowledge::Knowledge;
use planner::methods::{self, Method};
use planner::scenario::load_scenario;
use planner::synthetic::{cafe, CafeSpec};

const FIXTURES: [&str; 5] = [
    "astron-exp2",
    "astron-exp3-robot1",
    "astron-exp3-robot2",
    "astron-exp3-robot3",
    "astron-exp3-robot4",
];

fn fixtures(c: &mut Criterion) {
    let knowledge = Knowledge::astron();
    let params = ActionGraphParams::default();
    let mut build = c.benchmark_group("build");
    for name in FIXTURES {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../fixtures/scenarios/{name}.json"));
        let world = load_scenario(&path).unwrap();
        build.bench_function(name, |b| {
            b.iter(|| methods::build(&world, &knowledge, Method::ActionGraph, &params).unwrap())
        });
    }
    build.finish();
    let mut plan = c.benchmark_group("plan");
    for name in FIXTURES {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../fixtures/scenarios/{name}.json"));
        let world = load_scenario(&path).unwrap();
        let graph = methods::build(&world, &knowledge, Method::ActionGraph, &params).unwrap();
        plan.bench_function(name, |b| b.iter(|| graph.plan(&knowledge)));
    }
    plan.finish();
}

fn scaling(c: &mut Criterion) {
    let knowledge = Knowledge::astron();
    let params = ActionGraphParams::default();
    let mut group = c.benchmark_group("scaling_build");
    group.sample_size(10);
    for tables in [5usize, 20, 80] {
        let world = cafe(&CafeSpec {
            tables,
            seed: 1,
            interactive: true,
        });
        group.bench_with_input(BenchmarkId::from_parameter(tables), &world, |b, world| {
            b.iter(|| methods::build(world, &knowledge, Method::ActionGraph, &params).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, fixtures, scaling);
criterion_main!(benches);
