#![allow(missing_docs)]
//! 10 000 planning ticks of the multimodal potential field with changing reliabilities, timed
//! one by one into an HDR histogram: p50, p99, max per scene and input pattern.
//!
//! Run: `cargo run --release -p planner --example mpf_ticks [TICKS]`. BENCHMARKS.md reports the
//! output. Patterns:
//! - `reliabilities`: every tick new reliabilities for all 8 people (poses fixed);
//! - `tracker`: as the tracker delivers them, new reliabilities every tick and new poses (a
//!   millimetre of Kalman-filter drift) every other tick (5 Hz perception, 10 Hz planning), so
//!   half the ticks recompute every person's stencil.

#[path = "../tests/support/mpf_scene.rs"]
mod mpf_scene;

use std::time::Instant;

use hdrhistogram::Histogram;
use planner::geometry::Vector;

fn main() {
    let ticks: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(10_000);
    println!("| scene | cells | pattern | ticks | p50 | p99 | max | mean expanded |");
    println!("|---|---|---|---|---|---|---|---|");
    for (label, tables) in [("café, 16 tables", 16), ("café, 80 tables", 80)] {
        for pattern in ["reliabilities", "tracker"] {
            let mut scene = mpf_scene::cafe_scene(tables, 8);
            let cells = scene.planner.field().grid().len();
            let mut people = scene.people.clone();
            let mut histogram = Histogram::<u64>::new_with_bounds(1, 10_000_000, 3).unwrap();
            let mut expanded = 0usize;
            // Warm-up: the first tick fills every stencil.
            scene.planner.plan(&people, 0.9, scene.robot).unwrap();
            for tick in 0..ticks {
                mpf_scene::vary_reliabilities(&mut people, tick);
                if pattern == "tracker" && tick % 2 == 0 {
                    let shift = if tick % 4 == 0 { 0.001 } else { -0.001 };
                    for person in people.iter_mut() {
                        person.pose_map_person.position += Vector::new(shift, 0.0);
                    }
                }
                let started = Instant::now();
                let plan = scene.planner.plan(&people, 0.9, scene.robot).unwrap();
                let micros = started.elapsed().as_micros() as u64;
                histogram.record(micros.max(1)).unwrap();
                expanded += plan.expanded;
            }
            let ms = |q: f64| histogram.value_at_quantile(q) as f64 / 1000.0;
            println!(
                "| {label} | {cells} | {pattern} | {ticks} | {:.2} ms | {:.2} ms | {:.2} ms | {} |",
                ms(0.5),
                ms(0.99),
                histogram.max() as f64 / 1000.0,
                expanded / ticks
            );
        }
    }
}
