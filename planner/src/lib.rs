//! astron's planner: the world model, scenario and knowledge formats, the movement graph, the
//! ASTRON multi-layer action graph, and the comparison methods.
#![forbid(unsafe_code)]

/// The multi-layer ASTRON action graph and Dijkstra over it (§2.3.4–§2.4).
pub mod action_graph;
/// Replaying a plan against the world, state by state (Table 2.8).
pub mod executability;
pub mod geometry;
/// Prior knowledge of actions (Tables 2.1, 2.2, 2.5) and action instances.
pub mod knowledge;
/// `--method`: the action graph and the comparison methods (Table 2.8).
pub mod methods;
/// The movement graph from a generalized Voronoi diagram (§2.3.2).
pub mod movement;
/// Scenario files: strict parsing and validation into a [`world::World`].
pub mod scenario;
/// Generated cafés for scaling benchmarks and property tests.
pub mod synthetic;
pub mod world;
