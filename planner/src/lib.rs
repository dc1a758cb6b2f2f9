//! astron's planner: the world model, scenario and knowledge formats, the movement graph, the
//! ASTRON multi-layer action graph, and the comparison methods.
//!
//! The key decision: a plan is a shortest path in a graph with **one layer per world state**
//! the robot's own actions can reach. Layer 0 is the world as it is (the prior layer); an action
//! that removes an object leads, by a directed action edge, into the layer of the world without
//! it. One Dijkstra over all layers gives every strategy's cost at once, and the cheapest plan may
//! be a detour (approach a person first, ask them to move a chair, then pass where it stood) that
//! a shortest-path-then-fix planner never considers.
//!
//! Main types: [`world::World`] (a validated scenario), [`knowledge::Knowledge`] (what actions
//! exist and what they need), [`movement::MovementGraph`] (places and moves from a generalized
//! Voronoi diagram), [`action_graph::ActionGraph`] (the layers and action edges) with its
//! [`action_graph::PlanningResult`], and [`methods::Method`] (the action graph and the
//! comparison methods of Table 2.8).
//!
//! ```
//! use planner::action_graph::{ActionGraph, ActionGraphParams};
//! use planner::knowledge::Knowledge;
//! use planner::scenario::parse_scenario;
//!
//! // A room split by a wall whose only gap is blocked by a chair; the robot has an arm.
//! let scenario = r#"{ "name": "gap", "map": { "min": [0, 0], "max": [5, 3] },
//!   "walls": [ { "from": [2.5, 0], "to": [2.5, 1.1] }, { "from": [2.5, 1.9], "to": [2.5, 3] } ],
//!   "objects": [ { "id": "chair1", "label": "chair", "pose": [2.5, 1.5, 0], "shape": { "rect": [0.45, 0.45] } } ],
//!   "robot": { "footprint": { "circle": 0.2 }, "subsystems": ["mobile_base", "manipulator"], "pose": [0.6, 1.5, 0] },
//!   "task": { "goal": [4.4, 1.5] } }"#;
//! let world = parse_scenario(scenario, "gap.json".as_ref()).unwrap();
//! let graph = ActionGraph::build(&world, &Knowledge::astron(), &ActionGraphParams::default()).unwrap();
//! let result = graph.plan();
//! assert_eq!(result.strategies.len(), 2); // movement only, and "chair1 removed"
//! assert_eq!(result.strategies[0].cost, None); // the chair blocks the only gap
//! assert_eq!(result.best, Some(1));
//! ```
//!
//! Invariants:
//! - pure: no threads, clocks, or files except the explicit `load_*` functions;
//! - deterministic: the same input gives the same output bit for bit; no hash-map iteration
//!   order reaches a result, ties are broken by index (documented where they occur), and the
//!   movement graph does not depend on the order of objects in the scenario;
//! - degenerate geometry has a defined answer (a point outside the map has clearance 0, a
//!   zero-length segment is a point), never NaN or a panic.
#![forbid(unsafe_code)]

/// The multi-layer ASTRON action graph and Dijkstra over it (§2.3.4–§2.4).
pub mod action_graph;
/// Replaying a plan against the world, state by state (Table 2.8).
pub mod executability;
/// Math aliases, shapes, and the collision world (the one boundary to parry2d-f64).
pub mod geometry;
/// Where a value sits in JSON text: field paths, lines and columns for file-format errors.
mod json_span;
/// Prior knowledge of actions (Tables 2.1, 2.2, 2.5) and action instances.
pub mod knowledge;
/// `--method`: the action graph and the comparison methods (Table 2.8).
pub mod methods;
/// The movement graph from a generalized Voronoi diagram (§2.3.2).
pub mod movement;
/// The multimodal potential field: approaching people, grid A*, action positions (chapter 4).
pub mod mpf;
/// An independent reference planner: true shortest paths for judging the movement graph's paths.
pub mod reference;
/// Scenario files: strict parsing and validation into a [`world::World`].
pub mod scenario;
/// Scene graphs (§3.3.3) and precondition pattern matching (§3.3.4).
pub mod scene;
/// The sequential comparison methods `tamp` and `namo` (§3.5.2).
pub mod sequential;
/// Generated cafés for scaling benchmarks and property tests.
pub mod synthetic;
/// The world model: map, walls, objects, robot, task, and world states.
pub mod world;
