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

use std::cmp::Ordering;
use std::collections::{BTreeMap, BTreeSet, BinaryHeap};

use crate::geometry::Vector;
use crate::geometry::{CollisionWorld, Obstacle, ObstacleKey, Point};
pub use crate::knowledge::Change;
use crate::knowledge::{ActionInstance, Knowledge, Positions};
use crate::movement::{Edge, MovementBuildError, MovementGraph, MovementParams, NodeTriangulation};
use crate::mpf::handover::{ActionPositionField, ActionPositionParams};
use crate::scene::{NodeSelector, Relation, SceneGraph, SceneNode};
use crate::world::{ObjectIndex, Placement, World, WorldState};

/// Cost differences below this are ties, metres.
const COST_EPSILON: f64 = 1e-9;
/// Points on the ring around a vacated place.
const VACATED_RING_POINTS: usize = 8;
/// Clearance of the ring around a vacated place beyond the robot radius, metres.
const VACATED_RING_MARGIN: f64 = 0.02;
/// How many nearest nodes a vacated place is tried against, besides its Delaunay neighbours.
const VACATED_NEAREST: usize = 12;
/// Action positions closer than this to one already made for the same action are dropped, metres.
const ACTION_POSITION_MERGE: f64 = 0.01;

/// What a node of a layer stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NodeKind {
    /// A node of the movement graph.
    Movement,
    /// The robot's start.
    Start,
    /// The goal position.
    Goal,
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
    /// The goal position's node, when the task has a goal position.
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

/// Parameters of the action graph.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActionGraphParams {
    /// Movement graph parameters.
    pub movement: MovementParams,
    /// Most world states (layers) to build before giving up with
    /// [`ActionGraphBuildError::TooManyStates`]: never a hang or an out-of-memory.
    pub max_states: usize,
    /// Build layers only as the search reaches them ([`ActionGraph::plan_lazy`]).
    pub lazy: bool,
}

impl Default for ActionGraphParams {
    fn default() -> Self {
        Self {
            movement: MovementParams::default(),
            max_states: 4096,
            lazy: false,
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

/// One strategy's result: the cheapest way to the goal in one layer.
#[derive(Debug, Clone, PartialEq)]
pub struct Strategy {
    /// The layer.
    pub layer: usize,
    /// The changes the strategy makes, in order.
    pub changes: Vec<Change>,
    /// Cheapest cost to the goal, `None` when unreachable.
    pub cost: Option<f64>,
    /// The plan, when reachable.
    pub plan: Option<Plan>,
}

/// One step of a plan.
#[derive(Debug, Clone, PartialEq)]
pub enum PlanStep {
    /// Drive along a polyline.
    Movement {
        /// The polyline, first point = where the robot is.
        path: Vec<Point>,
        /// Its length, metres.
        cost: f64,
    },
    /// Execute an action.
    Action {
        /// The action instance.
        instance: ActionInstance,
        /// Where the robot stands.
        at: Point,
        /// The action's cost.
        cost: f64,
    },
}

impl PlanStep {
    /// The step's cost.
    pub fn cost(&self) -> f64 {
        match self {
            PlanStep::Movement { cost, .. } | PlanStep::Action { cost, .. } => *cost,
        }
    }
}

/// An ordered action sequence.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Plan {
    /// Steps in execution order.
    pub steps: Vec<PlanStep>,
    /// Sum of the steps' costs.
    pub cost: f64,
}

/// The result of planning over an action graph.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanningResult {
    /// One per layer, in layer order.
    pub strategies: Vec<Strategy>,
    /// Index into `strategies` of the cheapest reachable one: lowest cost, then fewest changes,
    /// then lowest layer index.
    pub best: Option<usize>,
}

impl PlanningResult {
    /// The best strategy's plan.
    pub fn best_plan(&self) -> Option<&Plan> {
        self.best.and_then(|i| self.strategies[i].plan.as_ref())
    }
}

impl ActionGraph {
    /// Builds the action graph for the world's robot and task with `knowledge`: breadth-first
    /// over the world states the robot's actions reach (Algorithm 4; with the ASTRON knowledge
    /// at most one change, Algorithm 3), equal states merged into one layer.
    pub fn build(
        world: &World,
        knowledge: &Knowledge,
        params: &ActionGraphParams,
    ) -> Result<Self, ActionGraphBuildError> {
        let mut builder = Builder::new(world, knowledge, params)?;
        let mut frontier = std::collections::VecDeque::from([0usize]);
        while let Some(layer) = frontier.pop_front() {
            let pending = std::mem::take(&mut builder.pending[layer]);
            for (node, instance) in pending {
                let before = builder.graph.layers.len();
                builder.resolve(layer, node, instance)?;
                frontier.extend(before..builder.graph.layers.len());
            }
        }
        builder.set_goals();
        Ok(builder.graph)
    }

    /// Lazy construction (beyond the dissertation, whose §5.2.2 names construction cost as
    /// the open problem): an A* search over (layer, node) that builds a layer only when the
    /// search first takes an action into its world state, with the straight-line distance to a
    /// positional goal as heuristic (zero for a goal scene alone). Layers are made exactly as
    /// [`ActionGraph::build`] makes them (see [`Builder`]), so the optimum is the same; the
    /// result has the one strategy found. Returns the partial graph too.
    pub fn plan_lazy(
        world: &World,
        knowledge: &Knowledge,
        params: &ActionGraphParams,
    ) -> Result<(ActionGraph, PlanningResult), ActionGraphBuildError> {
        let mut builder = Builder::new(world, knowledge, params)?;
        let goal_position = world.task.goal;
        let heuristic = |point: &Point| goal_position.map_or(0.0, |goal| (goal - point).norm());
        let mut search = LazySearch::default();
        search.sync(&builder);
        let start = builder.graph.start;
        search.distance[0][start.node] = 0.0;
        let mut heap = BinaryHeap::new();
        heap.push(LazyQueued {
            estimate: heuristic(&builder.graph.layers[0].nodes[start.node]),
            cost: 0.0,
            node: start,
        });
        let mut found = None;
        while let Some(LazyQueued { cost, node, .. }) = heap.pop() {
            if cost > search.distance[node.layer][node.node] {
                continue;
            }
            let layer = &builder.graph.layers[node.layer];
            let is_goal = layer.satisfies_goal
                && match layer.goal {
                    Some(goal) => node.node == goal,
                    None if node.layer == 0 => node.node == start.node,
                    None => matches!(layer.kinds[node.node], NodeKind::ActionResult(_)),
                };
            if is_goal {
                found = Some((node, cost));
                break;
            }
            let mut relaxations: Vec<(NodeRef, f64, Link)> = search.adjacency[node.layer][node.node]
                .iter()
                .map(|&(next, step)| {
                    (
                        NodeRef {
                            layer: node.layer,
                            node: next,
                        },
                        cost + step,
                        Link::Move,
                    )
                })
                .collect();
            if let Some(instance) = search.pending[node.layer].remove(&node.node) {
                let to = builder.resolve(node.layer, node.node, instance)?;
                search.sync(&builder);
                let edge = builder.graph.action_edges.len() - 1;
                relaxations.push((
                    to,
                    cost + builder.graph.action_edges[edge].cost,
                    Link::Action(edge),
                ));
            }
            for (next, candidate, link) in relaxations {
                if candidate < search.distance[next.layer][next.node] {
                    search.distance[next.layer][next.node] = candidate;
                    search.previous[next.layer][next.node] = Some((node, link));
                    let point = builder.graph.layers[next.layer].nodes[next.node];
                    heap.push(LazyQueued {
                        estimate: candidate + heuristic(&point),
                        cost: candidate,
                        node: next,
                    });
                }
            }
        }
        builder.set_goals();
        let graph = builder.graph;
        let strategies = match found {
            None => Vec::new(),
            Some((goal, cost)) => {
                let mut hops = Vec::new();
                let mut current = goal;
                while let Some((previous, link)) = search.previous[current.layer][current.node] {
                    hops.push((previous, current, link));
                    current = previous;
                }
                hops.reverse();
                let plan = graph.plan_from_hops(&hops);
                vec![Strategy {
                    layer: goal.layer,
                    changes: graph.layers[goal.layer].changes.clone(),
                    cost: Some(cost),
                    plan: Some(plan),
                }]
            }
        };
        let best = (!strategies.is_empty()).then_some(0);
        Ok((graph, PlanningResult { strategies, best }))
    }

    /// The plan along a chain of hops `(from, to, link)` from the start.
    fn plan_from_hops(&self, hops: &[(NodeRef, NodeRef, Link)]) -> Plan {
        let position = |r: NodeRef| self.layers[r.layer].nodes[r.node];
        let mut steps = Vec::new();
        let mut path = vec![position(self.start)];
        let mut length = 0.0;
        for &(from, to, link) in hops {
            match link {
                Link::Move => {
                    length += (position(to) - position(from)).norm();
                    path.push(position(to));
                }
                Link::Action(index) => {
                    let edge = &self.action_edges[index];
                    if path.len() > 1 {
                        steps.push(PlanStep::Movement {
                            path: std::mem::take(&mut path),
                            cost: length,
                        });
                    }
                    let at = position(from);
                    path = vec![at];
                    length = 0.0;
                    steps.push(PlanStep::Action {
                        instance: self.instances[edge.instance].clone(),
                        at,
                        cost: edge.cost,
                    });
                }
            }
        }
        if path.len() > 1 {
            steps.push(PlanStep::Movement { path, cost: length });
        }
        let cost = steps.iter().map(PlanStep::cost).sum();
        Plan { steps, cost }
    }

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

    /// Dijkstra from the start over all layers: one result per layer (strategy).
    pub fn plan(&self) -> PlanningResult {
        let offsets: Vec<usize> = self
            .layers
            .iter()
            .scan(0, |offset, layer| {
                let start = *offset;
                *offset += layer.nodes.len();
                Some(start)
            })
            .collect();
        let total = self.node_count();
        let id = |r: NodeRef| offsets[r.layer] + r.node;
        let mut adjacency: Vec<Vec<(usize, f64, Link)>> = vec![Vec::new(); total];
        for (layer_index, layer) in self.layers.iter().enumerate() {
            let offset = offsets[layer_index];
            for edge in &layer.edges {
                adjacency[offset + edge.from].push((offset + edge.to, edge.cost, Link::Move));
                adjacency[offset + edge.to].push((offset + edge.from, edge.cost, Link::Move));
            }
            for exit in &layer.exits {
                adjacency[offset + exit.from].push((offset + exit.to, exit.cost, Link::Move));
            }
        }
        for (index, edge) in self.action_edges.iter().enumerate() {
            adjacency[id(edge.from)].push((id(edge.to), edge.cost, Link::Action(index)));
        }
        let (distance, predecessor) = dijkstra(&adjacency, id(self.start));

        let locate = |global: usize| {
            let layer = offsets.partition_point(|&o| o <= global) - 1;
            NodeRef {
                layer,
                node: global - offsets[layer],
            }
        };
        // One strategy per layer whose world state contains the goal scene; its goal is the
        // cheapest of the layer's goal nodes (lowest index on ties).
        let strategies: Vec<Strategy> = self
            .layers
            .iter()
            .enumerate()
            .filter(|(_, layer)| layer.satisfies_goal)
            .map(|(layer_index, layer)| {
                let goal = layer
                    .goals
                    .iter()
                    .map(|&g| offsets[layer_index] + g)
                    .filter(|&g| distance[g].is_finite())
                    .min_by(|&a, &b| distance[a].total_cmp(&distance[b]).then(a.cmp(&b)));
                let cost = goal.map(|g| distance[g]);
                let plan = goal.map(|goal| self.extract_plan(goal, &predecessor, &locate));
                Strategy {
                    layer: layer_index,
                    changes: layer.changes.clone(),
                    cost,
                    plan,
                }
            })
            .collect();
        let best = best_strategy(&strategies);
        PlanningResult { strategies, best }
    }

    fn extract_plan(
        &self,
        goal: usize,
        predecessor: &[Option<(usize, Link)>],
        locate: &impl Fn(usize) -> NodeRef,
    ) -> Plan {
        let mut hops = Vec::new();
        let mut current = goal;
        while let Some((previous, link)) = predecessor[current] {
            hops.push((locate(previous), locate(current), link));
            current = previous;
        }
        hops.reverse();
        self.plan_from_hops(&hops)
    }
}

/// Builds layers and action edges, eagerly ([`ActionGraph::build`]) or as a search reaches them
/// ([`ActionGraph::plan_lazy`]).
///
/// Every layer is made the same way from its world state alone, whichever action reached it
/// first: the prior layer's movement graph, start and goal; minus the edges that objects moved
/// into new places block; plus a node where each object the state has moved or removed stood
/// (at the nearest free point); plus the layer's own action positions, joined by collision-free
/// Delaunay edges. Action-result nodes are added as actions reach the layer; they only have
/// edges out. So the paths within a layer, and the optimal cost, do not depend on the order of
/// construction, and lazy construction finds the same optimum as eager construction.
struct Builder<'a> {
    world: &'a World,
    knowledge: &'a Knowledge,
    params: &'a ActionGraphParams,
    radius: f64,
    goal_facts: Vec<GoalCondition>,
    initial: WorldState,
    base: Layer,
    base_triangulation: NodeTriangulation,
    graph: ActionGraph,
    layer_of_state: BTreeMap<WorldState, usize>,
    /// Per layer: the node count when it was made (nodes after it are action-result nodes).
    settled: Vec<usize>,
    /// Per layer: its action positions not yet turned into action edges.
    pending: Vec<Vec<(usize, usize)>>,
    /// Per layer: its collision world.
    collisions: Vec<CollisionWorld>,
    /// Per layer: the triangulation of its settled nodes.
    triangulations: BTreeMap<usize, NodeTriangulation>,
}

impl<'a> Builder<'a> {
    fn new(
        world: &'a World,
        knowledge: &'a Knowledge,
        params: &'a ActionGraphParams,
    ) -> Result<Self, ActionGraphBuildError> {
        let radius = world.robot.radius();
        let goal_facts = resolve_goal_facts(world)?;
        let initial = world.initial_state();
        let prior_world = collision_world(world, &initial);
        let movement = MovementGraph::build(&prior_world, radius, &params.movement)?;
        let mut base = Layer {
            state: initial.clone(),
            changes: Vec::new(),
            kinds: vec![NodeKind::Movement; movement.nodes.len()],
            nodes: movement.nodes.clone(),
            edges: movement.edges.clone(),
            exits: Vec::new(),
            goal: None,
            goals: Vec::new(),
            parent: None,
            satisfies_goal: true,
        };
        let movement_count = base.nodes.len();
        let start = push_node(&mut base, world.robot.pose.position, NodeKind::Start);
        if let Some(goal) = world.task.goal {
            base.goal = Some(push_node(&mut base, goal, NodeKind::Goal));
        }
        let base_triangulation = connect_new_nodes(&prior_world, &mut base, movement_count, radius, None);
        let mut builder = Self {
            world,
            knowledge,
            params,
            radius,
            goal_facts,
            initial: initial.clone(),
            base,
            base_triangulation,
            graph: ActionGraph {
                layers: Vec::new(),
                action_edges: Vec::new(),
                instances: Vec::new(),
                start: NodeRef {
                    layer: 0,
                    node: start,
                },
                radius,
                clearance_margin: params.movement.clearance_margin.max(0.0),
            },
            layer_of_state: BTreeMap::new(),
            settled: Vec::new(),
            collisions: Vec::new(),
            pending: Vec::new(),
            triangulations: BTreeMap::new(),
        };
        builder.layer_for(initial, Vec::new(), None)?;
        Ok(builder)
    }

    /// The layer of `state`, made if it does not exist yet.
    fn layer_for(
        &mut self,
        state: WorldState,
        changes: Vec<Change>,
        parent: Option<usize>,
    ) -> Result<usize, ActionGraphBuildError> {
        if let Some(&index) = self.layer_of_state.get(&state) {
            return Ok(index);
        }
        if self.graph.layers.len() >= self.params.max_states {
            return Err(ActionGraphBuildError::TooManyStates {
                cap: self.params.max_states,
            });
        }
        let (world, radius) = (self.world, self.radius);
        let collision = collision_world(world, &state);
        let mut layer = self.base.clone();
        layer.state = state.clone();
        layer.parent = parent;
        layer.satisfies_goal = self.goal_facts.iter().all(|f| f.holds(world, &state));
        let first_new = layer.nodes.len();
        update_for_changed_objects(world, &self.initial, &state, &collision, &mut layer, radius);
        let allows_more = self.knowledge.max_changes.is_none_or(|max| changes.len() < max);
        layer.changes = changes;
        let positions = if allows_more {
            add_action_positions(
                world,
                self.knowledge,
                &collision,
                &mut layer,
                radius,
                &mut self.graph.instances,
            )
        } else {
            Vec::new()
        };
        let triangulation = connect_new_nodes(
            &collision,
            &mut layer,
            first_new,
            radius,
            Some(&self.base_triangulation),
        );
        // An action position the layer could not connect is dropped (§3.3.5).
        let connected: BTreeSet<usize> = layer.edges.iter().flat_map(|e| [e.from, e.to]).collect();
        let positions: Vec<(usize, usize)> = positions
            .into_iter()
            .filter(|(n, _)| connected.contains(n))
            .collect();
        let index = self.graph.layers.len();
        self.settled.push(layer.nodes.len());
        self.pending.push(positions);
        self.graph.layers.push(layer);
        self.layer_of_state.insert(state, index);
        self.triangulations.insert(index, triangulation);
        self.collisions.push(collision);
        Ok(index)
    }

    /// Turns the action position `node` of `layer` into an action edge to an action-result node
    /// of the layer of the state the action leads to.
    fn resolve(
        &mut self,
        layer: usize,
        node: usize,
        instance_id: usize,
    ) -> Result<NodeRef, ActionGraphBuildError> {
        let instance = &self.graph.instances[instance_id];
        let (state, made) = self.knowledge.apply(instance, &self.graph.layers[layer].state);
        let changes: Vec<Change> = self.graph.layers[layer]
            .changes
            .iter()
            .copied()
            .chain(made)
            .collect();
        let target = self.layer_for(state, changes, Some(layer))?;
        let position = self.graph.layers[layer].nodes[node];
        let arrival = self.add_arrival(target, position, instance_id);
        let to = NodeRef {
            layer: target,
            node: arrival,
        };
        let cost = self.knowledge.actions[self.graph.instances[instance_id].action].cost;
        self.graph.action_edges.push(ActionEdge {
            from: NodeRef { layer, node },
            to,
            instance: instance_id,
            cost,
        });
        Ok(to)
    }

    /// An action-result node at `position`, with edges out to its visible Delaunay neighbours
    /// among the layer's settled nodes (or else to the nearest visible one).
    fn add_arrival(&mut self, layer_index: usize, position: Point, instance_id: usize) -> usize {
        let settled = self.settled[layer_index];
        let layer = &mut self.graph.layers[layer_index];
        let triangulation = self
            .triangulations
            .entry(layer_index)
            .or_insert_with(|| NodeTriangulation::new(&layer.nodes[..settled]));
        let node = push_node(layer, position, NodeKind::ActionResult(instance_id));
        let collision = &self.collisions[layer_index];
        let mut targets: Vec<usize> = triangulation
            .neighbours_if_inserted(&position)
            .into_iter()
            .filter(|&n| n < settled && collision.segment_free(&position, &layer.nodes[n], self.radius))
            .collect();
        if targets.is_empty() {
            let mut by_distance: Vec<(f64, usize)> = (0..settled)
                .map(|n| ((layer.nodes[n] - position).norm(), n))
                .collect();
            by_distance.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            targets.extend(
                by_distance
                    .iter()
                    .find(|(_, n)| collision.segment_free(&position, &layer.nodes[*n], self.radius))
                    .map(|(_, n)| *n),
            );
        }
        for to in targets {
            let cost = (layer.nodes[to] - position).norm();
            layer.exits.push(Edge { from: node, to, cost });
        }
        node
    }

    /// Goal nodes: the goal position where the task has one, else the action-result nodes where
    /// the goal scene became true (§3.4.1), or the start when it is true already.
    fn set_goals(&mut self) {
        let start = self.graph.start.node;
        for (index, layer) in self.graph.layers.iter_mut().enumerate() {
            layer.goals = if !layer.satisfies_goal {
                Vec::new()
            } else if let Some(goal) = layer.goal {
                vec![goal]
            } else if index == 0 {
                vec![start]
            } else {
                (0..layer.nodes.len())
                    .filter(|&n| matches!(layer.kinds[n], NodeKind::ActionResult(_)))
                    .collect()
            };
        }
    }
}

/// Per-layer search state of [`ActionGraph::plan_lazy`], grown as layers and nodes appear.
#[derive(Default)]
struct LazySearch {
    distance: Vec<Vec<f64>>,
    previous: Vec<Vec<Option<(NodeRef, Link)>>>,
    adjacency: Vec<Vec<Vec<(usize, f64)>>>,
    pending: Vec<BTreeMap<usize, usize>>,
    exits_seen: Vec<usize>,
}

impl LazySearch {
    /// Takes in the layers, nodes and exits the builder made since the last call.
    fn sync(&mut self, builder: &Builder<'_>) {
        for (index, layer) in builder.graph.layers.iter().enumerate() {
            if index == self.adjacency.len() {
                let mut adjacency = vec![Vec::new(); layer.nodes.len()];
                for edge in &layer.edges {
                    adjacency[edge.from].push((edge.to, edge.cost));
                    adjacency[edge.to].push((edge.from, edge.cost));
                }
                self.adjacency.push(adjacency);
                self.distance.push(vec![f64::INFINITY; layer.nodes.len()]);
                self.previous.push(vec![None; layer.nodes.len()]);
                self.pending
                    .push(builder.pending[index].iter().copied().collect());
                self.exits_seen.push(0);
            }
            let count = layer.nodes.len();
            self.adjacency[index].resize(count, Vec::new());
            self.distance[index].resize(count, f64::INFINITY);
            self.previous[index].resize(count, None);
            for exit in &layer.exits[self.exits_seen[index]..] {
                self.adjacency[index][exit.from].push((exit.to, exit.cost));
            }
            self.exits_seen[index] = layer.exits.len();
        }
    }
}

#[derive(PartialEq)]
struct LazyQueued {
    estimate: f64,
    cost: f64,
    node: NodeRef,
}

impl Eq for LazyQueued {}

impl Ord for LazyQueued {
    fn cmp(&self, other: &Self) -> Ordering {
        // Min-heap on the estimate; ties: larger cost first (deeper), then lower node.
        other
            .estimate
            .total_cmp(&self.estimate)
            .then_with(|| self.cost.total_cmp(&other.cost))
            .then_with(|| other.node.cmp(&self.node))
    }
}

impl PartialOrd for LazyQueued {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// The best strategy: lowest cost, then fewest changes, then lowest index.
pub fn best_strategy(strategies: &[Strategy]) -> Option<usize> {
    strategies
        .iter()
        .enumerate()
        .filter_map(|(i, s)| s.cost.map(|c| (i, c, s.changes.len())))
        .min_by(|a, b| {
            if (a.1 - b.1).abs() > COST_EPSILON {
                a.1.total_cmp(&b.1)
            } else {
                a.2.cmp(&b.2).then(a.0.cmp(&b.0))
            }
        })
        .map(|(i, _, _)| i)
}

/// The collision world of a state (what the robot carries is no obstacle: it has no placed pose).
pub fn collision_world(world: &World, state: &WorldState) -> CollisionWorld {
    world.collision_world(state)
}

/// Greedy string pulling: from each kept point, the farthest later point that a disc of
/// `radius + clearance` reaches in a collision-free straight line, else the next point. The
/// pulled path keeps the margin wherever the points' own path did and never comes closer to an
/// obstacle than that path: through a passage narrower than the margin allows it follows the
/// points (the movement graph's centre line there) instead of cutting towards a wall.
pub(crate) fn pull_string(
    collision: &CollisionWorld,
    radius: f64,
    clearance: f64,
    points: &[Point],
) -> Vec<Point> {
    let mut kept = vec![points[0]];
    let mut anchor = 0;
    while anchor + 1 < points.len() {
        let reach = (anchor + 1..points.len())
            .rev()
            .find(|&j| {
                j == anchor + 1 || collision.segment_free(&points[anchor], &points[j], radius + clearance)
            })
            .unwrap_or(anchor + 1);
        kept.push(points[reach]);
        anchor = reach;
    }
    kept
}

/// The shortest path over one layer's undirected edges and exits, node indices from `source`
/// to `target`.
pub(crate) fn layer_shortest_path(layer: &Layer, source: usize, target: usize) -> Option<Vec<usize>> {
    let mut adjacency: Vec<Vec<(usize, f64, Link)>> = vec![Vec::new(); layer.nodes.len()];
    for edge in &layer.edges {
        adjacency[edge.from].push((edge.to, edge.cost, Link::Move));
        adjacency[edge.to].push((edge.from, edge.cost, Link::Move));
    }
    for exit in &layer.exits {
        adjacency[exit.from].push((exit.to, exit.cost, Link::Move));
    }
    let (distance, predecessor) = dijkstra(&adjacency, source);
    if !distance[target].is_finite() {
        return None;
    }
    let mut nodes = vec![target];
    while let Some((previous, _)) = predecessor[*nodes.last()?] {
        nodes.push(previous);
    }
    nodes.reverse();
    Some(nodes)
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Link {
    Move,
    Action(usize),
}

#[derive(PartialEq)]
struct Queued {
    cost: f64,
    node: usize,
}

impl Eq for Queued {}

impl Ord for Queued {
    fn cmp(&self, other: &Self) -> Ordering {
        // Min-heap on cost; equal costs pop the lower node first, so ties are deterministic.
        other
            .cost
            .total_cmp(&self.cost)
            .then_with(|| other.node.cmp(&self.node))
    }
}

impl PartialOrd for Queued {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

type Predecessors = Vec<Option<(usize, Link)>>;

fn dijkstra(adjacency: &[Vec<(usize, f64, Link)>], source: usize) -> (Vec<f64>, Predecessors) {
    let mut distance = vec![f64::INFINITY; adjacency.len()];
    let mut predecessor = vec![None; adjacency.len()];
    let mut heap = BinaryHeap::new();
    distance[source] = 0.0;
    heap.push(Queued {
        cost: 0.0,
        node: source,
    });
    while let Some(Queued { cost, node }) = heap.pop() {
        if cost > distance[node] {
            continue;
        }
        for &(next, step, link) in &adjacency[node] {
            let candidate = cost + step;
            if candidate < distance[next] {
                distance[next] = candidate;
                predecessor[next] = Some((node, link));
                heap.push(Queued {
                    cost: candidate,
                    node: next,
                });
            }
        }
    }
    (distance, predecessor)
}

pub(crate) fn push_node(layer: &mut Layer, position: Point, kind: NodeKind) -> usize {
    layer.nodes.push(position);
    layer.kinds.push(kind);
    layer.nodes.len() - 1
}

/// Adds the action positions of every instance applicable in the layer's state (instances
/// appended to `instances`); returns each new node with its instance's index.
///
/// - [`Positions::TowardsNodes`] (ASTRON, eq. 2.3): the target's reachable nodes are its
///   Delaunay neighbours among the layer's movement nodes; towards each reachable node p_n the
///   action position is p_a = p_o + d_a · (p_n − p_o) / |p_n − p_o|.
/// - [`Positions::Circle`] (WDAG, §3.3.5): N_pa points on the circle of the action's reach
///   around the target, the first pointing away from the target's support (a bottle on a table:
///   away from the table's centre) or along the target's heading.
/// - [`Positions::LocalMinima`] (§4.7.3) and [`Positions::SingleMinimum`] (§4.8.2): the local
///   minima of the action model's field (model around the target plus the layer's obstacle
///   potential, [`crate::mpf::handover::action_positions`]) below the model's threshold, deepest first; or
///   only the deepest one where the robot fits.
///
/// A position is kept when the robot fits there and, for the geometric kinds, nothing but the
/// target (and what it stands on or in) lies on the line to the target; an action model's field
/// already says where its action works. Positions closer than 1 cm to one already made for the
/// same instance are dropped.
fn add_action_positions(
    world: &World,
    knowledge: &Knowledge,
    collision: &CollisionWorld,
    layer: &mut Layer,
    radius: f64,
    instances: &mut Vec<ActionInstance>,
) -> Vec<(usize, usize)> {
    let state = layer.state.clone();
    let movement_nodes: Vec<Point> = layer
        .nodes
        .iter()
        .zip(&layer.kinds)
        .filter(|(_, kind)| matches!(kind, NodeKind::Movement | NodeKind::Vacated(_)))
        .map(|(p, _)| *p)
        .collect();
    let mut finder = ActionPositionFinder::new(&movement_nodes);
    let mut result = Vec::new();
    for instance in knowledge.instances(world, &state) {
        let positions = finder.positions(world, knowledge, collision, radius, &state, &instance);
        if positions.is_empty() {
            continue;
        }
        instances.push(instance);
        let id = instances.len() - 1;
        for position in positions {
            let node = push_node(layer, position, NodeKind::ActionPosition(id));
            result.push((node, id));
        }
    }
    result
}

/// Computes action positions of instances in one world state; caches the triangulation of the
/// movement nodes, each target's reachable nodes and the state's obstacle potential for action
/// models.
pub(crate) struct ActionPositionFinder<'a> {
    movement_nodes: &'a [Point],
    triangulation: Option<NodeTriangulation>,
    reachable_by_target: BTreeMap<ObjectIndex, Vec<Point>>,
    action_field: Option<ActionPositionField>,
}

impl<'a> ActionPositionFinder<'a> {
    pub(crate) fn new(movement_nodes: &'a [Point]) -> Self {
        Self {
            movement_nodes,
            triangulation: None,
            reachable_by_target: BTreeMap::new(),
            action_field: None,
        }
    }

    /// The action positions of `instance` in `state` (see [`add_action_positions`]).
    pub(crate) fn positions(
        &mut self,
        world: &World,
        knowledge: &Knowledge,
        collision: &CollisionWorld,
        radius: f64,
        state: &WorldState,
        instance: &ActionInstance,
    ) -> Vec<Point> {
        let action = &knowledge.actions[instance.action];
        let Some(target_pose) = world.placed_pose(instance.target, state) else {
            return Vec::new();
        };
        let target = target_pose.position;
        let reach = action.reach(world, instance.target);
        let candidates: Vec<Point> = match action.positions {
            Positions::TowardsNodes => {
                let (movement_nodes, triangulation) = (self.movement_nodes, &mut self.triangulation);
                let reachable = self
                    .reachable_by_target
                    .entry(instance.target)
                    .or_insert_with(|| {
                        triangulation
                            .get_or_insert_with(|| NodeTriangulation::new(movement_nodes))
                            .neighbours_if_inserted(&target)
                            .into_iter()
                            .filter(|&n| n < movement_nodes.len())
                            .map(|n| movement_nodes[n])
                            .collect()
                    });
                reachable
                    .iter()
                    .filter_map(|node| {
                        let direction = node - target;
                        let length = direction.norm();
                        (length > 1e-9).then(|| target + direction * (reach / length))
                        // eq. 2.3
                    })
                    .collect()
            }
            Positions::Circle(count) => {
                let support = match state.placements[instance.target] {
                    Placement::On(support) | Placement::In(support) => world.placed_pose(support, state),
                    _ => None,
                };
                let away = support.map(|s| target - s.position).filter(|d| d.norm() > 1e-6);
                let first = away.map_or(target_pose.yaw, |d| d.y.atan2(d.x));
                (0..count)
                    .map(|k| {
                        let angle = first + std::f64::consts::TAU * k as f64 / count as f64;
                        target + Vector::new(angle.cos(), angle.sin()) * reach
                    })
                    .collect()
            }
            Positions::SingleMinimum | Positions::LocalMinima => {
                let Some(model) = &action.action_model else {
                    return Vec::new(); // the knowledge loader refuses minima without a model
                };
                let threshold = match action.positions {
                    Positions::SingleMinimum => f64::INFINITY,
                    _ => model.threshold,
                };
                let field = match &mut self.action_field {
                    Some(field) => field,
                    empty => match ActionPositionField::new(
                        &collision.map,
                        &collision.obstacles,
                        radius,
                        &ActionPositionParams::default(),
                    ) {
                        Ok(field) => empty.insert(field),
                        Err(_) => return Vec::new(),
                    },
                };
                field
                    .positions(&target_pose, &model.expression, threshold)
                    // The arm's reach still bounds where the action can be done (the executability
                    // check's action distance).
                    .map(|minima| {
                        minima
                            .into_iter()
                            .map(|m| m.position)
                            .filter(|p| (p - target).norm() <= reach)
                            .collect()
                    })
                    .unwrap_or_default()
            }
        };
        // An action model says where its action works, so its positions need only fit the robot
        // (`needs_line_of_sight`). §4.8.2's single minimum is the deepest minimum the robot fits
        // at, so later ones are tried only when deeper ones fail.
        let most = match action.positions {
            Positions::SingleMinimum => 1,
            _ => usize::MAX,
        };
        let needs_sight = action.needs_line_of_sight();
        let sight_ignores = line_of_sight_exceptions(state, instance.target);
        let mut made: Vec<Point> = Vec::new();
        for position in candidates {
            if made.len() == most {
                break;
            }
            if made.iter().any(|p| (p - position).norm() < ACTION_POSITION_MERGE) {
                continue;
            }
            if collision.point_free(&position, radius)
                && (!needs_sight
                    || collision.line_of_sight(&position, &target, |k| sight_ignores.contains(&k)))
            {
                made.push(position);
            }
        }
        made
    }
}

/// What may stand between the robot and the target it acts on: the target and what it is on or
/// in (a bottle on a table is picked up across the table).
pub fn line_of_sight_exceptions(state: &WorldState, target: ObjectIndex) -> Vec<ObstacleKey> {
    let mut keys = vec![ObstacleKey::Object(target)];
    if let Placement::On(support) | Placement::In(support) = state.placements[target] {
        keys.push(ObstacleKey::Object(support));
    }
    keys
}

/// For each object whose placement differs between `parent` and `state`: a vacated node where
/// it stood as an obstacle (when the robot fits there now), and the removal of inherited edges
/// its new footprint blocks.
fn update_for_changed_objects(
    world: &World,
    parent: &WorldState,
    state: &WorldState,
    collision: &CollisionWorld,
    layer: &mut Layer,
    radius: f64,
) {
    for object in state.differences(parent) {
        let before = world
            .placed_pose(object, parent)
            .filter(|_| world.is_obstacle(object, parent));
        let after = world
            .placed_pose(object, state)
            .filter(|_| world.is_obstacle(object, state));
        if let Some(before) = before {
            let reach = world.objects[object].shape.map_or(0.0, |s| s.circumradius());
            if let Some(place) = nearest_free_point(collision, before.position, radius, reach) {
                push_node(layer, place, NodeKind::Vacated(object));
            }
            // A ring just outside where the object stood: the places on either side of the gap it
            // blocked, which the prior movement graph had no reason to have.
            let ring = reach + radius + VACATED_RING_MARGIN;
            for k in 0..VACATED_RING_POINTS {
                let angle = before.yaw + std::f64::consts::TAU * k as f64 / VACATED_RING_POINTS as f64;
                let point = before.position + Vector::new(angle.cos(), angle.sin()) * ring;
                if collision.point_free(&point, radius) {
                    push_node(layer, point, NodeKind::Vacated(object));
                }
            }
        }
        if let (Some(after), Some(shape)) = (after, world.objects[object].shape) {
            let obstacle = Obstacle::new(ObstacleKey::Object(object), shape, after);
            let nodes = &layer.nodes;
            layer.edges.retain(|edge| {
                let (a, b) = (nodes[edge.from], nodes[edge.to]);
                !obstacle
                    .aabb
                    .overlaps_within(&crate::geometry::Aabb::of_segment(a, b), radius)
                    || obstacle.distance_to_segment(&a, &b) >= radius
            });
        }
    }
}

/// The free point nearest to `centre` within `reach`, searched on rings 5 cm apart (eight
/// points on the first ring, more further out, starting at angle 0): the place a vacated object
/// frees, even when its centre is too close to a neighbour for the robot (a chair beside its
/// table).
fn nearest_free_point(collision: &CollisionWorld, centre: Point, radius: f64, reach: f64) -> Option<Point> {
    const RING_STEP: f64 = 0.05;
    if collision.point_free(&centre, radius) {
        return Some(centre);
    }
    let rings = (reach / RING_STEP).ceil() as usize;
    for ring in 1..=rings {
        let distance = ring as f64 * RING_STEP;
        let count = 8 * ring;
        for k in 0..count {
            let angle = std::f64::consts::TAU * k as f64 / count as f64;
            let point = centre + Vector::new(angle.cos(), angle.sin()) * distance;
            if collision.point_free(&point, radius) {
                return Some(point);
            }
        }
    }
    None
}

/// A goal-scene fact with its names resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct GoalCondition {
    subject: GoalName,
    relation: Relation,
    object: GoalName,
}

#[derive(Debug, Clone, PartialEq)]
enum GoalName {
    Id(ObjectIndex),
    Selector(NodeSelector),
}

impl GoalName {
    fn accepts(&self, world: &World, node: SceneNode) -> bool {
        match (self, node) {
            (GoalName::Id(i), SceneNode::Object(j)) => *i == j,
            (GoalName::Id(_), _) => false,
            (GoalName::Selector(NodeSelector::Label(label)), SceneNode::Object(j)) => {
                world.objects[j].label == *label
            }
            (GoalName::Selector(NodeSelector::Robot), SceneNode::Robot) => true,
            (GoalName::Selector(NodeSelector::Subsystem(s)), SceneNode::Subsystem(t)) => *s == t,
            _ => false,
        }
    }
}

impl GoalCondition {
    /// True when the scene graph of `state` has the fact.
    pub fn holds(&self, world: &World, state: &WorldState) -> bool {
        SceneGraph::new(world, state).edges.iter().any(|&(a, r, b)| {
            r == self.relation && self.subject.accepts(world, a) && self.object.accepts(world, b)
        })
    }
}

/// The task's goal scene with names resolved: ids first, then labels, `robot` and subsystems.
pub fn resolve_goal_facts(world: &World) -> Result<Vec<GoalCondition>, ActionGraphBuildError> {
    let resolve = |index: usize, name: &str| -> Result<GoalName, ActionGraphBuildError> {
        if let Some(object) = world.object_index(name) {
            return Ok(GoalName::Id(object));
        }
        let selector = NodeSelector::from_word(name);
        let known = match &selector {
            NodeSelector::Label(label) => world.objects.iter().any(|o| o.label == *label),
            NodeSelector::Robot => true,
            NodeSelector::Subsystem(s) => world.robot.subsystems.contains(s),
        };
        if known {
            Ok(GoalName::Selector(selector))
        } else {
            Err(ActionGraphBuildError::UnknownGoalName {
                index,
                name: name.to_owned(),
            })
        }
    };
    world
        .task
        .goal_scene
        .iter()
        .enumerate()
        .map(|(index, fact)| {
            let relation = Relation::from_name(&fact.relation).ok_or_else(|| {
                ActionGraphBuildError::UnknownGoalRelation {
                    index,
                    relation: fact.relation.clone(),
                }
            })?;
            Ok(GoalCondition {
                subject: resolve(index, &fact.subject)?,
                relation,
                object: resolve(index, &fact.object)?,
            })
        })
        .collect()
}

/// Joins every node from `first_new` on to the layer: its visible Delaunay neighbours, or else
/// the nearest visible node. `base`, when given, is the triangulation of the nodes before
/// `first_new` (shared by sibling layers, so it is not rebuilt for each).
pub(crate) fn connect_new_nodes(
    collision: &CollisionWorld,
    layer: &mut Layer,
    first_new: usize,
    radius: f64,
    base: Option<&NodeTriangulation>,
) -> NodeTriangulation {
    // Every candidate pair has a new node, and new nodes have no edges yet: no pair can be a
    // duplicate of an existing edge.
    let mut added: Vec<(usize, usize)> = Vec::new();
    let mut connected = vec![false; layer.nodes.len()];
    let mut triangulation = match base {
        Some(base) => base.clone(),
        None => NodeTriangulation::new(&layer.nodes[..first_new]),
    };
    for index in first_new..layer.nodes.len() {
        triangulation.insert(&layer.nodes[index], index);
    }
    let mut pairs = Vec::new();
    for new in first_new..layer.nodes.len() {
        for neighbour in triangulation.neighbours_at(&layer.nodes[new]) {
            if neighbour != new && neighbour < layer.nodes.len() {
                pairs.push((new.min(neighbour), new.max(neighbour)));
            }
        }
        // A vacated place joins what it opens: the gap a chair blocked has nodes on both sides,
        // which need not be its Delaunay neighbours. Its nearest nodes are tried as well.
        if matches!(layer.kinds[new], NodeKind::Vacated(_)) {
            let mut by_distance: Vec<(f64, usize)> = (0..layer.nodes.len())
                .filter(|&n| n != new)
                .map(|n| ((layer.nodes[n] - layer.nodes[new]).norm_squared(), n))
                .collect();
            let nearest = VACATED_NEAREST.min(by_distance.len());
            if nearest > 0 && nearest < by_distance.len() {
                by_distance
                    .select_nth_unstable_by(nearest - 1, |a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            }
            for &(_, n) in &by_distance[..nearest] {
                pairs.push((new.min(n), new.max(n)));
            }
        }
    }
    pairs.sort_unstable();
    pairs.dedup();
    for (a, b) in pairs {
        if collision.segment_free(&layer.nodes[a], &layer.nodes[b], radius) {
            added.push((a, b));
            connected[a] = true;
            connected[b] = true;
        }
    }
    for new in first_new..layer.nodes.len() {
        if connected[new] {
            continue;
        }
        let mut candidates: Vec<(f64, usize)> = (0..layer.nodes.len())
            .filter(|&n| n != new)
            .map(|n| ((layer.nodes[n] - layer.nodes[new]).norm(), n))
            .collect();
        candidates.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        if let Some(&(_, nearest)) = candidates
            .iter()
            .find(|(_, n)| collision.segment_free(&layer.nodes[new], &layer.nodes[*n], radius))
        {
            added.push((new.min(nearest), new.max(nearest)));
        }
    }
    let nodes = &layer.nodes;
    layer.edges.extend(added.into_iter().map(|(from, to)| Edge {
        from,
        to,
        cost: (nodes[to] - nodes[from]).norm(),
    }));
    triangulation
}

/// Shortens every movement of `plan` by string pulling: from each kept point, jump to the
/// farthest later point of the same movement that the robot disc reaches in a collision-free
/// straight line keeping `clearance_margin` beyond its radius ([`pull_string`]), in the world
/// state of that movement (`model` with the changes of the plan's earlier actions). Consecutive
/// duplicate points are dropped; costs are recomputed.
///
/// The graph's Dijkstra optimum follows Voronoi nodes through the middle of corridors; the
/// shortened path keeps the same homotopy and the same actions but is what a robot would drive.
pub fn shorten_plan(model: &World, knowledge: &Knowledge, plan: &Plan, clearance_margin: f64) -> Plan {
    let radius = model.robot.radius();
    let mut state = model.initial_state();
    let mut steps = Vec::with_capacity(plan.steps.len());
    for step in &plan.steps {
        match step {
            PlanStep::Movement { path, .. } => {
                let collision = collision_world(model, &state);
                let mut points: Vec<Point> = Vec::with_capacity(path.len());
                for point in path {
                    if points.last().is_none_or(|last| (last - point).norm() > 1e-9) {
                        points.push(*point);
                    }
                }
                let shortened = pull_string(&collision, radius, clearance_margin, &points);
                if shortened.len() == 1 {
                    continue;
                }
                let cost = shortened.windows(2).map(|s| (s[1] - s[0]).norm()).sum();
                steps.push(PlanStep::Movement {
                    path: shortened,
                    cost,
                });
            }
            PlanStep::Action { instance, .. } => {
                state = knowledge.apply(instance, &state).0;
                steps.push(step.clone());
            }
        }
    }
    let cost = steps.iter().map(PlanStep::cost).sum();
    Plan { steps, cost }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;
    use crate::executability::check_plan;
    use crate::scenario::parse_scenario;

    /// A 6 × 3 m room split at x = 2 (and, with `second`, at x = 4) by walls with a 0.8 m gap
    /// at y = 1.5, each gap blocked by a chair; the robot starts left, the goal is right.
    fn corridor(subsystems: &str, extra_robot: &str, second: bool, seated: bool) -> World {
        let second_wall = if second {
            r#", { "from": [4.0, 0.0], "to": [4.0, 1.1] }, { "from": [4.0, 1.9], "to": [4.0, 3.0] }"#
        } else {
            ""
        };
        let second_chair = if second {
            r#", { "id": "chair2", "label": "chair", "pose": [4.0, 1.5, 0.0], "shape": { "rect": [0.45, 0.45] } }"#
        } else {
            ""
        };
        let person = if seated {
            r#", { "id": "person1", "label": "person", "pose": [2.0, 1.5, 0.0], "shape": { "circle": 0.2 }, "seated_on": "chair1" }"#
        } else {
            ""
        };
        let text = format!(
            r#"{{ "name": "corridor", "map": {{ "min": [0.0, 0.0], "max": [6.0, 3.0] }},
  "walls": [ {{ "from": [2.0, 0.0], "to": [2.0, 1.1] }}, {{ "from": [2.0, 1.9], "to": [2.0, 3.0] }}{second_wall} ],
  "objects": [ {{ "id": "chair1", "label": "chair", "pose": [2.0, 1.5, 0.0], "shape": {{ "rect": [0.45, 0.45] }} }}{second_chair}{person} ],
  "robot": {{ "footprint": {{ "circle": 0.2 }}, "subsystems": [{subsystems}], "pose": [0.6, 1.5, 0.0]{extra_robot} }},
  "task": {{ "goal": [5.4, 1.5] }} }}"#
        );
        parse_scenario(&text, Path::new("corridor.json")).unwrap()
    }

    fn plan(world: &World, knowledge: &Knowledge) -> (ActionGraph, PlanningResult) {
        let graph = ActionGraph::build(world, knowledge, &ActionGraphParams::default()).unwrap();
        let result = graph.plan();
        (graph, result)
    }

    #[test]
    fn chair_in_the_only_gap_needs_manipulation() {
        let world = corridor(r#""mobile_base", "manipulator""#, "", false, false);
        let knowledge = Knowledge::astron();
        let (graph, result) = plan(&world, &knowledge);
        assert_eq!(graph.layers.len(), 2);
        assert_eq!(result.strategies[0].cost, None, "the chair blocks the gap");
        let cost = result.strategies[1].cost.expect("moving the chair opens the gap");
        assert_eq!(result.best, Some(1));
        let plan = result.best_plan().unwrap();
        let labels: Vec<&str> = plan
            .steps
            .iter()
            .map(|s| match s {
                PlanStep::Movement { .. } => "movement",
                PlanStep::Action { instance, .. } => knowledge.actions[instance.action].label.as_str(),
            })
            .collect();
        assert_eq!(labels, ["movement", "manipulation", "movement"]);
        let PlanStep::Action {
            at,
            cost: action_cost,
            ..
        } = plan.steps[1]
        else {
            unreachable!()
        };
        assert!(
            ((at - Point::new(2.0, 1.5)).norm() - 1.0).abs() < 1e-9,
            "eq. 2.3: d_m = 1.0 m from the chair"
        );
        assert_eq!(action_cost, 0.3);
        assert!((plan.cost - cost).abs() < 1e-9);
        assert!(
            cost >= (5.4 - 0.6) + 0.3 - 1e-9,
            "no plan is shorter than the straight line plus the action"
        );
        assert!(check_plan(&world, &knowledge, plan).is_ok());
    }

    #[test]
    fn seated_person_makes_chair_afford_nothing() {
        let world = corridor(r#""mobile_base", "speaker", "manipulator""#, "", false, true);
        let (graph, result) = plan(&world, &Knowledge::astron());
        assert_eq!(
            graph.layers.len(),
            1,
            "neither the seated person nor the occupied chair affords an action"
        );
        assert_eq!(result.best, None);
    }

    #[test]
    fn robot_actions_list_disables_afforded_action() {
        let world = corridor(
            r#""mobile_base", "manipulator""#,
            r#", "actions": ["movement"]"#,
            false,
            false,
        );
        let (graph, _) = plan(&world, &Knowledge::astron());
        assert_eq!(graph.layers.len(), 1);
    }

    #[test]
    fn holding_something_disables_manipulation() {
        let mut world = corridor(r#""mobile_base", "manipulator""#, "", false, false);
        world.robot.holding = Some(0);
        let (graph, _) = plan(&world, &Knowledge::astron());
        assert_eq!(graph.layers.len(), 1);
    }

    #[test]
    fn two_changes_in_series_merge_equal_states() {
        let world = corridor(r#""mobile_base", "manipulator""#, "", true, false);
        let mut knowledge = Knowledge::astron();
        let (graph, result) = plan(&world, &knowledge);
        assert_eq!(graph.layers.len(), 3, "one change at most: prior, chair1, chair2");
        assert_eq!(result.best, None);

        knowledge.max_changes = Some(2);
        let (graph, result) = plan(&world, &knowledge);
        // {}, {chair1}, {chair2}, {chair1, chair2}: the last reached in both orders, one layer.
        assert_eq!(graph.layers.len(), 4);
        let both: Vec<&Strategy> = result
            .strategies
            .iter()
            .filter(|s| s.changes.len() == 2)
            .collect();
        assert_eq!(both.len(), 1);
        assert!(both[0].cost.is_some());
        assert_eq!(result.strategies.iter().filter(|s| s.cost.is_some()).count(), 1);
        let best = &result.strategies[result.best.unwrap()];
        assert_eq!(
            best.changes.iter().map(|c| c.object).collect::<Vec<_>>(),
            [0, 1],
            "chair1 first, then chair2"
        );
        assert!(check_plan(&world, &knowledge, best.plan.as_ref().unwrap()).is_ok());
    }

    #[test]
    fn state_cap_gives_clear_error_not_hang() {
        let world = crate::synthetic::wdag_cafe(12, 1);
        let params = ActionGraphParams {
            max_states: 80,
            ..ActionGraphParams::default()
        };
        let error = ActionGraph::build(&world, &Knowledge::wdag(), &params).unwrap_err();
        assert_eq!(error, ActionGraphBuildError::TooManyStates { cap: 80 });
        assert!(error.to_string().contains("--max-states"), "{error}");
        // The lazy search reaches the goal well inside the same cap.
        let (graph, result) = ActionGraph::plan_lazy(&world, &Knowledge::wdag(), &params).unwrap();
        assert!(graph.layers.len() <= 80);
        assert!(result.best.is_some());
    }

    #[test]
    fn goal_scene_with_unknown_relation_or_name_fails() {
        let mut world = corridor(r#""mobile_base", "manipulator""#, "", false, false);
        world.task.goal_scene = vec![crate::world::GoalFact {
            subject: "chair1".to_owned(),
            relation: "under".to_owned(),
            object: "table".to_owned(),
        }];
        let error =
            ActionGraph::build(&world, &Knowledge::wdag(), &ActionGraphParams::default()).unwrap_err();
        assert_eq!(
            error,
            ActionGraphBuildError::UnknownGoalRelation {
                index: 0,
                relation: "under".to_owned()
            }
        );
        world.task.goal_scene[0].relation = "in".to_owned();
        world.task.goal_scene[0].object = "sofa".to_owned();
        let error =
            ActionGraph::build(&world, &Knowledge::wdag(), &ActionGraphParams::default()).unwrap_err();
        assert_eq!(
            error,
            ActionGraphBuildError::UnknownGoalName {
                index: 0,
                name: "sofa".to_owned()
            }
        );
    }

    #[test]
    fn goal_scene_alone_ends_where_the_action_made_it_true() {
        // Push the chair under a table: the goal is the scene, not a place.
        let text = r#"{ "name": "tuck", "map": { "min": [0.0, 0.0], "max": [5.0, 4.0] },
  "objects": [ { "id": "table1", "label": "table", "pose": [2.5, 2.0, 0.0], "shape": { "rect": [0.8, 0.8] } },
               { "id": "chair1", "label": "chair", "pose": [2.5, 1.4, 0.0], "shape": { "rect": [0.45, 0.45] } } ],
  "robot": { "footprint": { "circle": 0.2 }, "subsystems": ["mobile_base", "manipulator"], "pose": [0.6, 0.6, 0.0] },
  "task": { "goal_scene": [["chair1", "in", "table1"]] } }"#;
        let world = parse_scenario(text, Path::new("tuck.json")).unwrap();
        let knowledge = Knowledge::wdag();
        let graph = ActionGraph::build(&world, &knowledge, &ActionGraphParams::default()).unwrap();
        let result = graph.plan();
        assert_eq!(
            result.strategies.len(),
            1,
            "only the state with the chair tucked is a goal"
        );
        let plan = result.best_plan().unwrap();
        let last = plan.steps.last().unwrap();
        assert!(
            matches!(last, PlanStep::Action { instance, .. } if knowledge.actions[instance.action].label == "push")
        );
        assert!(check_plan(&world, &knowledge, plan).is_ok());
    }
}
