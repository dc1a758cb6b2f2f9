//! The ASTRON action graph (§2.3.4–§2.4): a prior layer (the movement graph plus the start, the
//! goal and the action positions), one posterior layer per world state that actions reach, and
//! directed action edges between them; Dijkstra over all layers gives one result per strategy.
//!
//! Layers are built breadth-first over world states, equal states reached by different actions
//! merged into one layer (ASTRON's knowledge allows one change, Algorithm 3). A posterior layer
//! starts as a copy of its parent layer (removing an obstacle never makes a free edge blocked),
//! gains a node where the removed object stood, and connects it by collision-free Delaunay
//! edges. An action edge joins an action position of the parent layer to the same node of the
//! posterior layer.
//!
//! Node connection rule for the start, the goal, action positions and vacated places: the
//! node is joined to each of its Delaunay neighbours among the layer's nodes that it reaches in a
//! collision-free straight line; when none is, to the nearest node that is (§2.4 names the
//! nearest reachable node; joining every visible Delaunay neighbour keeps that node and gives
//! shorter plans).
//!
//! The module's rooms: this file holds the graph's types; `build` makes the layers and action
//! edges (eagerly, or one at a time for the lazy search); `search` finds the plans (Dijkstra
//! over all layers, the lazy A*, and shortest routes within one layer); `positions` places the
//! action positions (eq. 2.3, §3.3.5, §4.7.3); `goal` resolves and checks the goal scene;
//! `goal_place` moves a goal position the footprint cannot occupy (goal tolerance). The
//! plans themselves, strategies and string pulling are [`crate::plan`]'s.

mod build;
mod dot;
mod goal;
mod goal_place;
mod positions;
mod search;
#[cfg(test)]
mod tests;

use crate::geometry::Point;
use crate::knowledge::{ActionInstance, Change};
use crate::movement::{Edge, MovementBuildError, MovementGraph, MovementParams};
use crate::world::{ObjectIndex, WorldState};

pub use goal::{goal_scene_holds, resolve_goal_facts, GoalCondition};
pub use goal_place::{
    blocked_goal, BlockedGoal, GoalReachedAt, BLOCKED_GOAL_SEARCH, DEFAULT_GOAL_TOLERANCE, GOAL_PLACE_MARGIN,
    GOAL_PLACE_STEP, MAX_GOAL_TOLERANCE,
};
pub use positions::line_of_sight_exceptions;
pub(crate) use positions::ActionPositionFinder;
pub(crate) use search::movement_route;

/// What a node of a layer stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NodeKind {
    /// A node of the movement graph.
    Movement,
    /// The robot's start.
    Start,
    /// The goal position.
    Goal,
    /// The nearest reachable place to a goal position the robot's footprint cannot occupy in
    /// this layer, within the task's goal tolerance (`goal_place`): the layer's goal instead.
    GoalPlace,
    /// A place from which an action instance (index into [`ActionGraph::instances`]) can be
    /// executed (eq. 2.3, §3.3.5). In a posterior layer made from this layer, the copy of this
    /// node is where that action's result begins.
    ActionPosition(usize),
    /// Where an action (index into [`ActionGraph::instances`]) from another layer than the one
    /// this layer was made from ends: an action-result node added when a second way into the
    /// same world state is found.
    ActionResult(usize),
    /// The place where a removed object stood.
    Vacated(ObjectIndex),
}

/// One layer: the places and moves of one world state.
#[derive(Debug, Clone, PartialEq)]
pub struct Layer {
    /// The world state of the layer.
    pub state: WorldState,
    /// The changes that lead from the prior world to this state, in order.
    pub changes: Vec<Change>,
    /// Node positions.
    pub nodes: Vec<Point>,
    /// What each node stands for.
    pub kinds: Vec<NodeKind>,
    /// Undirected movement edges (cost = length).
    pub edges: Vec<Edge>,
    /// Directed edges out of action-result nodes (`from` = the action-result node): the robot
    /// leaves the place where an action put it, but no other path passes through that place,
    /// so a layer's paths do not depend on which actions led into it.
    pub exits: Vec<Edge>,
    /// The goal position's node, when the task has a goal position: a
    /// [`NodeKind::GoalPlace`] node when the footprint cannot occupy the goal in this layer and
    /// a place within the goal tolerance can be reached.
    pub goal: Option<usize>,
    /// The nodes where the task is done in this layer (empty when the layer's world state
    /// does not contain the goal scene).
    pub goals: Vec<usize>,
    /// The layer this one was made from (`None` for the prior layer).
    pub parent: Option<usize>,
    /// Whether the layer's scene graph contains the task's goal scene (true without one).
    pub satisfies_goal: bool,
}

/// A node of the action graph: a layer and a node in it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct NodeRef {
    /// Layer index.
    pub layer: usize,
    /// Node index within the layer.
    pub node: usize,
}

/// A directed action edge between layers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActionEdge {
    /// The action position in the parent layer.
    pub from: NodeRef,
    /// The same place in the posterior layer.
    pub to: NodeRef,
    /// The action executed (index into [`ActionGraph::instances`]).
    pub instance: usize,
    /// The action's cost (eq. 2.4).
    pub cost: f64,
}

/// Errors of [`ActionGraph::build`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ActionGraphBuildError {
    /// The movement graph could not be built.
    #[error("movement graph: {0}")]
    Movement(#[from] MovementBuildError),
    /// More world states are reachable than the configured cap.
    #[error("more than {cap} world states are reachable; raise the cap (--max-states) or limit the actions")]
    TooManyStates {
        /// The cap.
        cap: usize,
    },
    /// The graph would grow past its work budget ([`ActionGraphParams::max_nodes`],
    /// [`ActionGraphParams::max_edges`]) before its world states run out.
    #[error(
        "over budget: the action graph would have more than {limit} {resource} ({states} world states built, \
         {foreseen} more reachable so far); raise --max-{resource} or --max-states, or limit the actions"
    )]
    OverBudget {
        /// What ran out: `nodes` or `edges`.
        resource: &'static str,
        /// The budget.
        limit: usize,
        /// The world states built when it ran out.
        states: usize,
        /// The world states known to be reachable but not built yet (eager build only).
        foreseen: usize,
    },
    /// The caller's cancellation check said stop ([`ActionGraph::build_cancellable`]).
    #[error("cancelled after {states} world states")]
    Cancelled {
        /// The world states built until then.
        states: usize,
    },
    /// A goal-scene fact names a relation that does not exist.
    #[error("goal_scene[{index}]: unknown relation `{relation}` (known: beside, around, in, on, held, free, holds)")]
    UnknownGoalRelation {
        /// Index of the fact.
        index: usize,
        /// The relation named.
        relation: String,
    },
    /// A goal-scene fact names something that is neither an object id, a label, the robot nor a
    /// subsystem.
    #[error("goal_scene[{index}]: `{name}` names no object id, label, robot or subsystem of the scenario")]
    UnknownGoalName {
        /// Index of the fact.
        index: usize,
        /// The name.
        name: String,
    },
}

/// Default of [`ActionGraphParams::max_nodes`], about 0.6 GB of graph: far above every bundled
/// scenario (`wdag-exp1`, 64 world states, has 5 312 nodes) and above a café of 200 chairs
/// with the ASTRON knowledge (201 layers, 465 471 nodes); the same café with the WDAG knowledge
/// is refused after three layers (BENCHMARKS.md, "Work budget").
pub const DEFAULT_MAX_NODES: usize = 1_000_000;
/// Default of [`ActionGraphParams::max_edges`] (`wdag-exp1` has 21 244 edges, the 200-chair
/// café with the ASTRON knowledge 1 066 875).
pub const DEFAULT_MAX_EDGES: usize = 2_500_000;

/// Default of [`ActionGraphParams::strategy_window`], metres: a near-tie in the graph, within
/// which the shorter drive decides (on generated cafés the drive differs by up to 0.2 m there).
pub const DEFAULT_STRATEGY_WINDOW: f64 = 0.1;

/// Parameters of the action graph.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActionGraphParams {
    /// Movement graph parameters.
    pub movement: MovementParams,
    /// Most world states (layers) to build before giving up with
    /// [`ActionGraphBuildError::TooManyStates`]: never a hang or an out-of-memory.
    pub max_states: usize,
    /// Work budget: most nodes over all layers ([`ActionGraphBuildError::OverBudget`]). A
    /// layer costs about as many nodes as the prior layer has, so large worlds reach this long
    /// before [`max_states`](Self::max_states): memory and build time grow with the nodes, not
    /// the states. Checked before each layer is made (with the prior layer's node count as
    /// the estimate) and as nodes are added; deterministic, no clock.
    pub max_nodes: usize,
    /// Work budget: most movement, exit and action edges over all layers, checked like
    /// [`max_nodes`](Self::max_nodes).
    pub max_edges: usize,
    /// Build layers only as the search reaches them ([`ActionGraph::plan_lazy`]).
    pub lazy: bool,
    /// Which strategies compete for the best plan, metres: those whose action-graph cost is at
    /// most this much above the cheapest ([`crate::plan::candidate_bound`]). Among them the
    /// best is the one cheapest as driven, after string pulling
    /// ([`crate::methods::MethodGraph::plan`]): string pulling can make a strategy that is a
    /// little dearer in the graph the cheaper one to drive. The lazy search keeps searching
    /// until it has found every candidate, so eager and lazy construction choose the same plan;
    /// a wider window costs the lazy search more layers (the default stays below the built-in
    /// actions' cost of 0.3, so no world state with one more action than the optimum's joins
    /// for the window alone). Negative or NaN counts as 0.
    pub strategy_window: f64,
}

impl Default for ActionGraphParams {
    fn default() -> Self {
        Self {
            movement: MovementParams::default(),
            max_states: 4096,
            max_nodes: DEFAULT_MAX_NODES,
            max_edges: DEFAULT_MAX_EDGES,
            lazy: false,
            strategy_window: DEFAULT_STRATEGY_WINDOW,
        }
    }
}

/// The multi-layer action graph of one world, robot and knowledge.
#[derive(Debug, Clone, PartialEq)]
pub struct ActionGraph {
    /// Layer 0 is the prior layer.
    pub layers: Vec<Layer>,
    /// Action edges, in creation order.
    pub action_edges: Vec<ActionEdge>,
    /// Every action instance that has action positions, in creation order.
    pub instances: Vec<ActionInstance>,
    /// The start node (in the prior layer).
    pub start: NodeRef,
    /// Robot disc radius used for every clearance check.
    pub radius: f64,
    /// Clearance beyond `radius` that the plans' paths keep where the space allows it
    /// ([`MovementParams::clearance_margin`]), metres.
    pub clearance_margin: f64,
}

impl Layer {
    /// A layer of `state` holding only the movement graph's nodes and edges.
    pub(crate) fn from_movement(state: WorldState, movement: &MovementGraph) -> Self {
        Self {
            state,
            changes: Vec::new(),
            kinds: vec![NodeKind::Movement; movement.nodes.len()],
            nodes: movement.nodes.clone(),
            edges: movement.edges.clone(),
            exits: Vec::new(),
            goal: None,
            goals: Vec::new(),
            parent: None,
            satisfies_goal: true,
        }
    }

    /// Appends a node; returns its index.
    pub(crate) fn push_node(&mut self, position: Point, kind: NodeKind) -> usize {
        self.nodes.push(position);
        self.kinds.push(kind);
        self.nodes.len() - 1
    }
}

impl ActionGraph {
    /// Total node count over all layers.
    pub fn node_count(&self) -> usize {
        self.layers.iter().map(|l| l.nodes.len()).sum()
    }

    /// Total edge count over all layers, action edges included.
    pub fn edge_count(&self) -> usize {
        self.layers
            .iter()
            .map(|l| l.edges.len() + l.exits.len())
            .sum::<usize>()
            + self.action_edges.len()
    }
}
