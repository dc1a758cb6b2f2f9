//! The processes of the onboard stack besides the runtime itself: the supervisor of the
//! simulated demo, the base driver, the simulated world, and the recorder.

/// `astron base-driver`: watchdog, limits, simulated wheels.
pub mod base_driver;
/// `astron record`, `replay`, `export`.
pub mod recorder;
/// `astron sim-world`: the simulated world process.
pub mod sim_world;
/// `astron demo`: the supervisor of the simulated stack.
pub mod supervisor;
