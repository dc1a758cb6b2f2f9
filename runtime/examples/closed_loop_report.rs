//! Closed-loop figures per fixture (BENCHMARKS.md, "Controllers: closed loop"): each café's
//! task executed by the runtime's executor in the simulator (the worker's plan, the
//! fuzzy-potential follower behind the freshness check and the safety stop, the actions carried
//! out by the simulated executive), with a 1 081-beam laser at 20 Hz; and the simulation
//! fixtures under `fixtures/sim/`.
//!
//! `cargo run --release -p runtime --example closed_loop_report`

use std::path::Path;

use anyhow::Context as _;
use runtime::sim::laser::RangeNoise;
use runtime::sim::scene::SimScene;
use support::closed_loop::{ClosedLoopConfig, FollowOutcome, RunMetrics};
use support::fixture::load_sim_fixture;
use support::run::run_plan;

#[path = "../tests/support/mod.rs"]
mod support;

const CAFES: [&str; 5] = [
    "astron-exp2",
    "astron-exp3-robot1",
    "astron-exp3-robot2",
    "astron-exp3-robot3",
    "astron-exp3-robot4",
];

fn main() -> anyhow::Result<()> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    println!("| run | noise | segments | path length | time to goal | mean / max tracking error | min clearance (to) | stopped ticks | stuck → re-plans |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for name in CAFES {
        let path = root.join("fixtures/scenarios").join(format!("{name}.json"));
        let world = planner::scenario::load_scenario(&path).with_context(|| name.to_owned())?;
        for noise in [None, Some(RangeNoise { sigma: 0.01, seed: 1 })] {
            let mut config = ClosedLoopConfig::for_robot(world.robot.radius());
            config.laser.noise = noise;
            let run = run_plan(&world, SimScene::from_world(&world), config, 120.0)?;
            report(name, noise, &run);
        }
    }
    for name in ["u-trap", "person-steps-in", "stale-inputs"] {
        let path = root.join("fixtures/sim").join(format!("{name}.json"));
        let fixture = load_sim_fixture(&path)?;
        let mut config = ClosedLoopConfig::for_robot(fixture.world.robot.radius());
        config.laser.noise = fixture.noise;
        config.stale = fixture.stale.clone();
        let run = run_plan(&fixture.world, fixture.scene.clone(), config, 120.0)?;
        report(&format!("sim/{name}"), fixture.noise, &run);
    }
    Ok(())
}

fn report(name: &str, noise: Option<RangeNoise>, run: &support::run::PlanRun) {
    let metrics = RunMetrics::of(run.closed_loop.samples());
    let length: f64 = run
        .segments
        .iter()
        .map(|s| s.path.windows(2).map(|p| p[0].distance(p[1])).sum::<f64>())
        .sum();
    let time = match (run.time_to_goal(), run.outcomes.last()) {
        (Some(time), _) => format!("{time:.2} s"),
        (None, Some(FollowOutcome::Stuck { subgoal, cause })) => {
            format!("stuck at ({:.2}, {:.2}), {cause:?}", subgoal.x, subgoal.y)
        }
        (None, other) => format!("not reached ({other:?})"),
    };
    let noise = noise.map_or("—".to_owned(), |n| format!("σ {} cm", n.sigma * 100.0));
    println!(
        "| {name} | {noise} | {} | {length:.2} m | {time} | {:.3} / {:.3} m | {:.3} m ({}) | {} | {} → {} |",
        run.segments.len(),
        metrics.mean_tracking_error,
        metrics.max_tracking_error,
        metrics.min_clearance,
        metrics.min_clearance_to.as_deref().unwrap_or("border"),
        metrics.stopped_ticks,
        run.closed_loop.stuck_events().len(),
        run.closed_loop.replans(),
    );
}
