//! The astron runtime: everything of the `astron` binary but its command line, in rooms by
//! role. Production code never imports [`sim`]; only the simulated processes and the tests do.
//!
//! | room | what is inside |
//! |---|---|
//! | [`platform`] | Linux: monotonic clock, absolute-deadline sleep, SCHED_FIFO, mlockall, signals; the loop's clocks (monotonic, virtual, paced); the process logs (tracing, RUST_LOG, journald) |
//! | [`transport`] | iceoryx2: the topics of DESIGN.md §3 as types, nodes, publishers, subscribers; the stack's own IPC root, one live process per role, the base driver's pairing with its runtime |
//! | [`config`] | the runtime's and the base driver's TOML files, typed and validated |
//! | [`onboard`] | `astron run`: the fixed-rate control loop in stages, the executor, the action-graph worker, loop statistics |
//! | [`replay`] | the runtime against a recording (`astron run --replay`), the latency bench |
//! | [`processes`] | the other processes: demo supervisor, base driver, simulated world, recorder |
//! | [`ros2`] | Zenoh, and only here: the ROS 2 bridge, the ROS 2 base back-end, fleet access |
//! | [`foxglove`] | the Foxglove SDK, and only here: astron's topics as Foxglove's well-known messages, the `--foxglove` export |
//! | [`sim`] | the simulated world's physics: obstacles and ray casting, laser, noise, kinematics |
//! | [`draw`] | SVG drawings of plans, potential fields and runs, on one canvas |
//! | [`poses`] | one pose vocabulary between planner, controllers and wire types |
//! | [`bundled`] | files compiled into the binary, so an installed `astron` needs no source tree |
//!
//! The binary's subcommands (`src/cli/`) parse options, call these, and print; only they and
//! `main` use `anyhow`. Every error a caller decides on here is a typed enum.

/// Files compiled into the binary: the café demo's scenario, config, recording and budgets.
pub mod bundled;
/// Runtime configuration files.
pub mod config;
/// SVG drawings of plans, potential fields and runs.
pub mod draw;
/// Foxglove's well-known messages from astron's topics; the Foxglove export.
pub mod foxglove;
/// `astron run`: the control loop, its executor, the action-graph worker, loop statistics.
pub mod onboard;
/// Monotonic clock, absolute-deadline sleep, real-time scheduling, signals; the loop's clocks.
pub mod platform;
/// One pose vocabulary: conversions between planner, controllers and wire poses.
pub mod poses;
/// The processes around the runtime: supervisor, base driver, simulated world, recorder.
pub mod processes;
/// `astron run --replay` and `astron bench latency`: the runtime against a recording.
pub mod replay;
/// ROS 2 over Zenoh: the bridge, the ROS 2 base back-end, fleet access.
pub mod ros2;
/// The simulated world's physics: obstacles, ray-cast laser, noise, unicycle kinematics.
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
