#![allow(missing_docs)]
//! Criterion benchmarks of the planner: ASTRON action-graph build and planning time for every
//! bundled fixture, build time over generated cafés of 5, 20 and 80 tables, and the WDAG:
//! `wdag-exp1` eager build and plan, lazy planning over cafés with 4, 8 and 16 movable chairs.
//!
//! Run: `cargo bench -p planner --bench astron`. BENCHMARKS.md reports the figures and what
//! each is compared against.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use planner::action_graph::{ActionGraph, ActionGraphParams};
use planner::knowledge::Knowledge;
use planner::methods::{self, Method};
use planner::synthetic::{cafe, wdag_cafe, CafeSpec};

#[path = "../tests/support/astron_fixtures.rs"]
mod astron_fixtures;

use astron_fixtures::{fixture, FIXTURES};

fn fixtures(c: &mut Criterion) {
    let knowledge = Knowledge::astron();
    let params = ActionGraphParams::default();
    let mut build = c.benchmark_group("build");
    for name in FIXTURES {
        let world = fixture(name);
        build.bench_function(name, |b| {
            b.iter(|| methods::build(&world, &knowledge, Method::ActionGraph, &params).unwrap())
        });
    }
    build.finish();
    let mut plan = c.benchmark_group("plan");
    for name in FIXTURES {
        let world = fixture(name);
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

fn wdag(c: &mut Criterion) {
    let knowledge = Knowledge::wdag();
    let params = ActionGraphParams::default();
    let world = fixture("wdag-exp1");
    let mut group = c.benchmark_group("wdag");
    group.sample_size(20);
    group.bench_function("exp1_build", |b| {
        b.iter(|| ActionGraph::build(&world, &knowledge, &params).unwrap())
    });
    let graph = ActionGraph::build(&world, &knowledge, &params).unwrap();
    group.bench_function("exp1_plan", |b| b.iter(|| graph.plan()));
    for movable in [4usize, 8, 16] {
        let world = wdag_cafe(movable, 1);
        group.bench_with_input(BenchmarkId::new("lazy", movable), &world, |b, world| {
            b.iter(|| ActionGraph::plan_lazy(world, &knowledge, &params).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, fixtures, scaling, wdag);
criterion_main!(benches);
