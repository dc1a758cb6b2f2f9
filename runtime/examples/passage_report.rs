//! The narrowest passage the runtime's executor drives through (BENCHMARKS.md, "Controllers:
//! narrow passages"): a door in a wall and a gap between two objects
//! (`runtime/tests/support/passage.rs`), approached straight and at 30° and 60°, without noise
//! and with the demo's laser noise (σ = 1 cm) over several seeds; the action graph's plan, the
//! runtime's executor (follower and safety stop) at 20 Hz, no re-plan hook.
//!
//! For each candidate passage clearance `c` the path is planned with `c` (the movement graph
//! then leads only through passages at least `2 · (r + c)` wide, and keeps `r + c` from their
//! sides) and every passage from the narrowest one planned, `2 · (r + c) + 1 mm`, up to 0.60 m
//! in 5 mm steps is driven.
//!
//! `cargo run --release -p runtime --example passage_report [-- --seeds N] [--clearance C]`
//! (`--trace door|objects WIDTH DEGREES SEED CLEARANCE` prints every tick of one run, seed 0
//! without noise.)

use anyhow::Context as _;
use runtime::sim::laser::RangeNoise;
use support::closed_loop::{ClosedLoopConfig, FollowOutcome};
use support::passage::{drive_planned_with, passage_world, PassageKind};

#[path = "../tests/support/mod.rs"]
mod support;

const RADIUS: f64 = 0.22;

fn main() -> anyhow::Result<()> {
    let mut seeds = 5u64;
    let mut clearances = vec![0.0, 0.01, 0.015, 0.019, 0.02, 0.025, 0.03];
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--seeds" => {
                seeds = args
                    .next()
                    .context("--seeds needs a number")?
                    .parse()
                    .context("--seeds needs a number")?
            }
            "--clearance" => {
                clearances = vec![args
                    .next()
                    .context("--clearance needs metres")?
                    .parse()
                    .context("--clearance needs metres")?]
            }
            "--trace" => {
                let mut value = || -> anyhow::Result<String> {
                    args.next()
                        .context("--trace door|objects WIDTH DEGREES SEED CLEARANCE")
                };
                let kind = match value()?.as_str() {
                    "door" => PassageKind::Door,
                    "objects" => PassageKind::Objects,
                    other => anyhow::bail!("--trace: `{other}` is neither door nor objects"),
                };
                let width: f64 = value()?.parse()?;
                let degrees: f64 = value()?.parse()?;
                let seed: u64 = value()?.parse()?;
                let clearance: f64 = value()?.parse()?;
                return trace(kind, width, degrees, seed, clearance);
            }
            other => anyhow::bail!("unknown argument {other}"),
        }
    }
    let noises: Vec<Option<RangeNoise>> = std::iter::once(None)
        .chain((1..=seeds).map(|seed| Some(RangeNoise { sigma: 0.01, seed })))
        .collect();
    println!("| passage clearance c | narrowest planned 2(r + c) + 1 mm | passage | approach | runs | driven | not driven (width: outcome) |");
    println!("|---|---|---|---|---|---|---|");
    for clearance in clearances {
        let narrowest = 2.0 * (RADIUS + clearance) + 0.001;
        // From the narrowest planned gap up to 0.60 m, where the live robot always passed.
        let widths: Vec<f64> = (0..)
            .map(|k| narrowest + 0.005 * k as f64)
            .take_while(|w| *w <= 0.6 + 1e-9)
            .collect();
        for kind in PassageKind::ALL {
            for approach_degrees in [0.0f64, 30.0, 60.0] {
                let (mut runs, mut driven, mut failures) = (0, 0, Vec::new());
                for &width in &widths {
                    let world = passage_world(kind, width, approach_degrees.to_radians(), RADIUS)?;
                    for noise in &noises {
                        let mut config = ClosedLoopConfig::for_robot(RADIUS);
                        config.laser.noise = *noise;
                        runs += 1;
                        match drive_planned_with(&world, clearance, config, 60.0).map(|(run, _)| run) {
                            Some(run) if run.driven() => driven += 1,
                            run => {
                                let seed = noise.map_or(0, |n| n.seed);
                                let outcome = run.map_or("no plan".to_owned(), |run| describe(&run));
                                failures.push(format!("{width:.3} m seed {seed}: {outcome}"));
                            }
                        }
                    }
                }
                println!(
                    "| {clearance:.3} m | {narrowest:.3} m | {} | {approach_degrees}° | {runs} | {driven} | {} |",
                    kind.name(),
                    if failures.is_empty() { "—".to_owned() } else { failures.join("; ") }
                );
            }
        }
    }
    Ok(())
}

/// Every tick of one run (seed 0: no noise), to see why it stopped.
/// Where and why a run did not get through.
fn describe(run: &support::passage::PassageRun) -> String {
    match run.outcome {
        FollowOutcome::Stuck { subgoal, cause } => {
            format!("{cause:?} at ({:.2}, {:.2})", subgoal.x, subgoal.y)
        }
        FollowOutcome::Arrived { .. } => format!("touched ({:.3} m)", run.min_clearance),
        other => format!("{other:?}"),
    }
}

/// Every tick of one run (seed 0: no noise), to see why it stopped.
fn trace(kind: PassageKind, width: f64, degrees: f64, seed: u64, clearance: f64) -> anyhow::Result<()> {
    let world = passage_world(kind, width, degrees.to_radians(), RADIUS)?;
    let mut config = ClosedLoopConfig::for_robot(RADIUS);
    config.laser.noise = (seed > 0).then_some(RangeNoise { sigma: 0.01, seed });
    let (run, closed_loop) = drive_planned_with(&world, clearance, config, 60.0).context("no plan")?;
    for path in closed_loop.paths() {
        println!("path {:?}", path.iter().map(|p| (p.x, p.y)).collect::<Vec<_>>());
    }
    for sample in closed_loop.samples() {
        let follower = sample.follower;
        println!(
            "{:6.2} pose ({:.3}, {:.3}, {:+.3}) command ({:.3}, {:+.3}) follower {:?} membership {:.3} \
             heading {:+.3} free ahead {:.3} stop {:?} clearance {:.3}",
            sample.time,
            sample.pose.position.x,
            sample.pose.position.y,
            sample.pose.yaw,
            sample.command.vx,
            sample.command.wz,
            follower.map(|f| (f.command.vx, f.command.wz)),
            follower.map_or(0.0, |f| f.membership),
            follower.map_or(0.0, |f| f.heading),
            follower.map_or(0.0, |f| f.free_ahead),
            sample.stop,
            sample.clearance
        );
    }
    println!("{run:?}");
    Ok(())
}
