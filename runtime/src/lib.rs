//! The astron runtime as a library: what the `astron` binary and the integration tests share.
//!
//! For now this is the closed-loop simulator ([`sim`]) that drives the controllers crate's
//! follower and safety layer against a simulated laser and base in the scenario's world.
//! The binary (`src/main.rs`) keeps its own CLI modules.

/// `astron base-driver`: watchdog, limits, simulated wheels.
pub mod base_driver;
/// `astron bench latency`: the loop against a recording, histograms against budgets.
pub mod bench;
/// The loop's clock: monotonic, virtual (deterministic replay) or paced (real-time replay).
pub mod clock;
/// Runtime configuration files.
pub mod config;
/// The plan executor of the control loop.
pub mod executor;
/// iceoryx2 topics, nodes and ports.
pub mod ipc;
/// Loop statistics: histograms, overruns.
pub mod loop_stats;
/// `astron run`: the control loop.
pub mod onboard;
/// Monotonic clock, absolute-deadline sleep, real-time scheduling, signals.
pub mod os;
/// `astron record`, `replay`, `export`.
pub mod recorder;
/// `astron run --replay`: the runtime against a recording.
pub mod replay_mode;
/// Closed-loop simulation: unicycle base, ray-cast laser, unknown obstacles, re-planning.
pub mod sim;
/// `astron sim-world`: the simulated world process.
pub mod simulator;
/// `astron demo`: the supervisor of the simulated stack.
pub mod supervisor;
/// SVG drawings of plans and runs.
pub mod svg;
/// The action-graph worker thread.
pub mod worker;

/// Fixtures shared by the unit tests of several modules.
#[cfg(test)]
pub(crate) mod test_support {
    /// The café of ASTRON experiment 2 (`fixtures/scenarios/astron-exp2.json`).
    pub fn exp2() -> planner::world::World {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../fixtures/scenarios/astron-exp2.json"
        );
        planner::scenario::load_scenario(std::path::Path::new(path)).unwrap()
    }
}
