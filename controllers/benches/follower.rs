//! `FuzzyPotentialFollower::step` with a 1 081-beam scan (BENCHMARKS.md, "Controllers").
//!
//! - `follower_step/cafe`: a café scan, most beams within 1–4 m (the common case);
//! - `follower_step/cluttered`: every beam 0.3–0.4 m away (each point touches ~70 headings, the
//!   worst case of the per-point heading walk);
//! - `safety_stop/cafe`: the footprint sweep check on the café scan at 0.5 m/s.
//!
//! Criterion reports a mean-based estimate; the p99 the issue asks for comes from
//! `cargo run --release -p controllers --example step_latency`.

// criterion_group! generates an undocumented public function.
#![allow(missing_docs)]

use std::hint::black_box;

use controllers::follower::{FollowerInput, FollowerParams, FuzzyPotentialFollower};
use controllers::limits::VelocityCommand;
use controllers::math::{Pose2, Vec2};
use controllers::safety::{SafetyStop, SafetyStopParams};
use controllers::scan::LaserScan;
use controllers::time::Stamp;
use criterion::{criterion_group, criterion_main, Criterion};

#[path = "support/cafe_scan.rs"]
mod cafe_scan;

fn scan(ranges: &[f32]) -> LaserScan<'_> {
    LaserScan {
        angle_min: cafe_scan::ANGLE_MIN,
        angle_increment: cafe_scan::ANGLE_INCREMENT,
        range_min: 0.05,
        range_max: 30.0,
        ranges,
    }
}

fn follower_step(c: &mut Criterion) {
    let path = [
        Vec2::new(1.5, 2.0),
        Vec2::new(2.4, 2.0),
        Vec2::new(3.0, 3.0),
        Vec2::new(5.5, 4.5),
    ];
    let mut group = c.benchmark_group("follower_step");
    for (name, ranges) in [
        ("cafe", cafe_scan::cafe_ranges()),
        ("cluttered", cafe_scan::cluttered_ranges()),
    ] {
        let mut follower = FuzzyPotentialFollower::new(FollowerParams::default());
        follower.set_path(&path, None).unwrap();
        let mut tick: u64 = 0;
        group.bench_function(name, |b| {
            b.iter(|| {
                tick += 1;
                let input = FollowerInput {
                    now: Stamp::from_nanos(tick * 50_000_000),
                    pose_map_robot: Pose2::new(1.5, 2.0, 0.0),
                    velocity: VelocityCommand::new(0.3, 0.0),
                    scan: scan(black_box(&ranges)),
                    known_obstacles_map: &[],
                };
                black_box(follower.step(black_box(&input)).unwrap())
            })
        });
    }
    group.finish();
}

fn safety_stop(c: &mut Criterion) {
    let ranges = cafe_scan::cafe_ranges();
    let stop = SafetyStop::new(SafetyStopParams::default());
    c.bench_function("safety_stop/cafe", |b| {
        b.iter(|| black_box(stop.check(&scan(black_box(&ranges)), VelocityCommand::new(0.5, 0.2))))
    });
}

criterion_group!(benches, follower_step, safety_stop);
criterion_main!(benches);
