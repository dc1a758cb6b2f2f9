//! astron's planner: the world model, scenario and knowledge formats, the movement graph, the
//! ASTRON multi-layer action graph, and the comparison methods.
#![forbid(unsafe_code)]

pub mod geometry;
/// Scenario files: strict parsing and validation into a [`world::World`].
pub mod scenario;
pub mod world;
