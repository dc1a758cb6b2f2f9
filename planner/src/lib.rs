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
//! Voronoi diagram), [`action_graph::ActionGraph`] (the layers and action edges), planned into a
//! [`plan::PlanningResult`] (one [`plan::Strategy`] per layer, the best [`plan::Plan`]), and
//! [`methods::Method`] (the action graph and the comparison methods of Table 2.8).
//!
//! How the modules stack (each uses only those above it):
//!
//! - foundations: [`geometry`] (math aliases, shapes, the collision world and every parry2d-f64
//!   query), [`world`] (the world model and world states), [`scene`] (scene graphs),
//!   [`knowledge`] (actions and their effects);
//! - files: [`scenario`] (scenario files into a [`world::World`]; knowledge files are
//!   [`knowledge::load_knowledge`]), both read by [`input_file::read_limited`] and bounded by
//!   [`limits`];
//! - graphs and searches: [`movement`], [`action_graph`] (build, search, action positions, goal
//!   scene, Graphviz), [`plan`] (plans, the best-strategy rule, string pulling), [`mpf`] (the
//!   multimodal potential field and its grid A*);
//! - methods and checks: [`sequential`] (`tamp`, `namo`), [`methods`] (`--method`),
//!   [`executability`] (replaying a plan).
//!
//! The graph structures use petgraph where its algorithms fit: the action graph's Dijkstra
//! ([`action_graph::ActionGraph::plan`]), the movement graph's detour check and Graphviz output
//! ([`action_graph::ActionGraph::to_dot`]); the lazy search, which builds layers while it
//! searches, and the MPF grid A* are hand-written.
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
//! - pure: no threads, clocks, or files except the explicit `load_*` functions (and the
//!   [`input_file::read_limited`] they share);
//! - bounded: every loaded file's size, extent and counts have a named limit ([`limits`]), so
//!   no input of a few bytes makes the planner allocate without bound;
//! - deterministic: the same input gives the same output bit for bit; no hash-map iteration
//!   order reaches a result, ties are broken by index (documented where they occur), and the
//!   movement graph does not depend on the order of objects in the scenario;
//! - degenerate geometry has a defined answer (a point outside the map has clearance 0, a
//!   zero-length segment is a point), never NaN or a panic;
//! - one boundary to parry2d-f64: only [`geometry`] names it, for the planner and for the
//!   runtime's simulator alike;
//! - test rigs stay out of the product: `reference` (an oracle) and `synthetic`
//!   (generated cafés) exist only with the `testing` feature, which the crate's own benches,
//!   examples and tests turn on.
#![forbid(unsafe_code)]

/// The multi-layer ASTRON action graph: build, search, action positions, goal scene (§2.3.4–§2.4, §3.3–§3.4).
pub mod action_graph;
/// Replaying a plan against the world, state by state (Table 2.8).
pub mod executability;
/// Math aliases, shapes, outline sampling, the collision world and every parry2d-f64 query.
pub mod geometry;
/// Reading an input file with a size limit, refusing FIFOs, devices and directories unopened.
pub mod input_file;
/// Where a value sits in JSON text: field paths, lines and columns for file-format errors.
mod json_span;
/// Prior knowledge of actions (Tables 2.1, 2.2, 2.5) and action instances.
pub mod knowledge;
/// The size limits of every file the planner loads: bytes, map extent, counts, sizes.
pub mod limits;
/// `--method`: the action graph and the comparison methods (Table 2.8).
pub mod methods;
/// The movement graph from a generalized Voronoi diagram (§2.3.2).
pub mod movement;
/// The multimodal potential field: approaching people, grid A*, action positions (chapter 4).
pub mod mpf;
/// Occupancy-grid maps: nav2 map files, distance transform, clearance and sweeps.
pub mod occupancy;
/// Plans, strategies, the best-strategy rule and string pulling (what planning returns).
pub mod plan;
/// Test rig (feature `testing`): an independent reference planner, true shortest paths for
/// judging the movement graph's paths.
#[cfg(any(test, feature = "testing"))]
pub mod reference;
/// Scenario files: strict parsing and validation into a [`world::World`].
pub mod scenario;
/// Scene graphs (§3.3.3) and precondition pattern matching (§3.3.4).
pub mod scene;
/// The sequential comparison methods `tamp` and `namo` (§3.5.2).
pub mod sequential;
/// Test rig (feature `testing`): generated cafés for scaling benchmarks and property tests.
#[cfg(any(test, feature = "testing"))]
pub mod synthetic;
/// The world model: map, walls, objects, robot, task, and world states.
pub mod world;
