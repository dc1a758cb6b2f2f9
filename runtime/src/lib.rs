//! The astron runtime as a library: what the `astron` binary and the integration tests share.
//!
//! For now this is the closed-loop simulator ([`sim`]) that drives the controllers crate's
//! follower and safety layer against a simulated laser and base in the scenario's world.
//! The binary (`src/main.rs`) keeps its own CLI modules.

/// Runtime configuration files.
pub mod config;
/// SVG drawings of plans and runs.
pub mod draw;
/// `astron run`: the control loop, its executor, the action-graph worker, loop statistics.
pub mod onboard;
/// Monotonic clock, absolute-deadline sleep, real-time scheduling, signals; the loop's clocks.
pub mod platform;
/// The processes around the runtime: supervisor, base driver, simulated world, recorder.
pub mod processes;
/// `astron run --replay` and `astron bench latency`: the runtime against a recording.
pub mod replay;
/// Closed-loop simulation: unicycle base, ray-cast laser, unknown obstacles, re-planning.
pub mod sim;
/// iceoryx2 topics, nodes and ports.
pub mod transport;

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
