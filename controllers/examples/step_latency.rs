//! Latency distribution of `FuzzyPotentialFollower::step` with a 1 081-beam scan: times 100 000
//! steps one by one and prints p50, p99, p99.9 and max, and how many steps took over 20 µs.
//!
//! `cargo run --release -p controllers --example step_latency`
//!
//! Criterion's estimates are means; the budget (p99 ≤ 20 µs on one core) is a tail
//! figure, so it is measured here. Each step gets a slightly different pose so the work is not
//! a repetition of one input.

use std::hint::black_box;
use std::time::Instant;

use controllers::follower::{FollowerInput, FollowerParams, FuzzyPotentialFollower};
use controllers::limits::VelocityCommand;
use controllers::math::{Pose2, Vec2};
use controllers::scan::LaserScan;
use controllers::time::Stamp;

#[path = "../benches/support/cafe_scan.rs"]
mod cafe_scan;

const STEPS: usize = 100_000;
const BUDGET_NANOS: u64 = 20_000;

fn main() {
    let path = [
        Vec2::new(1.5, 2.0),
        Vec2::new(2.4, 2.0),
        Vec2::new(3.0, 3.0),
        Vec2::new(5.5, 4.5),
    ];
    println!("follower step, 1081-beam scan, {STEPS} steps timed one by one");
    println!("| scan | p50 | p99 | p99.9 | max | steps over 20 µs |");
    println!("|---|---|---|---|---|---|");
    for (name, ranges) in [
        ("cafe", cafe_scan::cafe_ranges()),
        ("cluttered", cafe_scan::cluttered_ranges()),
    ] {
        let mut follower = FuzzyPotentialFollower::new(FollowerParams::default());
        follower.set_path(&path, None).unwrap();
        let mut samples = Vec::with_capacity(STEPS);
        for step in 0..STEPS {
            let wobble = (step % 100) as f64 * 1e-4;
            let input = FollowerInput {
                now: Stamp::from_nanos(step as u64 * 50_000_000),
                pose_map_robot: Pose2::new(1.5 + wobble, 2.0, wobble),
                velocity: VelocityCommand::new(0.3, 0.0),
                scan: LaserScan {
                    angle_min: cafe_scan::ANGLE_MIN,
                    angle_increment: cafe_scan::ANGLE_INCREMENT,
                    range_min: 0.05,
                    range_max: 30.0,
                    ranges: black_box(&ranges),
                },
                known_obstacles_map: &[],
            };
            let start = Instant::now();
            let output = follower.step(black_box(&input));
            let elapsed = start.elapsed();
            black_box(output.unwrap());
            samples.push(elapsed.as_nanos() as u64);
        }
        samples.sort_unstable();
        let quantile = |q: f64| samples[((samples.len() - 1) as f64 * q).round() as usize] as f64 / 1000.0;
        let over = samples.iter().filter(|&&nanos| nanos > BUDGET_NANOS).count();
        println!(
            "| {name} | {:.2} µs | {:.2} µs | {:.2} µs | {:.2} µs | {over} |",
            quantile(0.5),
            quantile(0.99),
            quantile(0.999),
            *samples.last().unwrap() as f64 / 1000.0
        );
    }
}
