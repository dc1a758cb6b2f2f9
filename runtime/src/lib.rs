//! The astron runtime as a library: what the `astron` binary and the integration tests share.
//!
//! For now this is the closed-loop simulator ([`sim`]) that drives the controllers crate's
//! follower and safety layer against a simulated laser and base in the scenario's world.
//! The binary (`src/main.rs`) keeps its own CLI modules.

/// Closed-loop simulation: unicycle base, ray-cast laser, unknown obstacles, re-planning.
pub mod sim;
