//! The simulated world's physics, for the simulated processes (`astron sim-world`, the base
//! driver's `--sim` wheels) and the tests: no production code imports it.
//!
//! - [`scene`]: what the sensors see (known and unknown obstacles, appearing and moving), ray
//!   casting and clearance;
//! - [`laser`]: beams, range limits, seeded Gaussian range noise;
//! - [`noise`]: the seeded random numbers behind it;
//! - [`step_aside`]: where a person asked to let the robot through goes;
//! - [`kinematics`]: exact unicycle integration over the step `dt`.
//!
//! Deterministic: the same world, time, pose and seed give the same ranges bit for bit (no
//! clock is read; time is an argument).
//!
//! The closed-loop rig that drives the runtime's executor against this world is test support
//! (`runtime/tests/support/`), not part of the product.

/// Unicycle kinematics.
pub mod kinematics;
/// The simulated laser.
pub mod laser;
/// Seeded noise.
pub mod noise;
/// The simulated scene: obstacles, ray casting, clearance.
pub mod scene;
/// A person stepping aside to a free place.
pub mod step_aside;
