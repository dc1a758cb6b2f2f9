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
use std::collections::{BTreeMap, BinaryHeap};

use crate::geometry::{CollisionWorld, ObstacleKey, Point};
use crate::knowledge::{ActionInstance, Effect, Knowledge};
use crate::movement::{Edge, MovementBuildError, MovementGraph, MovementParams, NodeTriangulation};
use crate::world::{ObjectIndex, World, WorldState};

/// Cost differences below this are ties, metres.
const COST_EPSILON: f64 = 1e-9;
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
    /// A place from which the action instance can be executed (eq. 2.3).
    ActionPosition(ActionInstance),
    /// The place where a removed object stood.
    Vacated(ObjectIndex),
}

/// One environment change made by an action.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Change {
    /// The changed object.
    pub object: ObjectIndex,
    /// What happened to it.
    pub effect: Effect,
}

impl Change {
    /// `"<id> <effect>"`, as in DESIGN.md §5.
    pub fn describe(&self, world: &World) -> String {
        format!("{} {}", world.objects[self.object].id, self.effect.name())
    }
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
    /// The goal node, when the task has a goal position.
    pub goal: Option<usize>,
    /// The layer this one was made from (`None` for the prior layer).
    pub parent: Option<usize>,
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
    /// The action executed.
    pub instance: ActionInstance,
    /// The action's cost (eq. 2.4).
    pub cost: f64,
}

/// Errors of [`ActionGraph::build`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum ActionGraphBuildError {
    /// The movement graph could not be built.
    #[error("movement graph: {0}")]
    Movement(#[from] MovementBuildError),
}

/// Parameters of the action graph.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ActionGraphParams {
    /// Movement graph parameters.
    pub movement: MovementParams,
}

/// The multi-layer action graph of one world, robot and knowledge.
#[derive(Debug, Clone, PartialEq)]
pub struct ActionGraph {
    /// Layer 0 is the prior layer.
    pub layers: Vec<Layer>,
    /// Action edges, in creation order.
    pub action_edges: Vec<ActionEdge>,
    /// The start node (in the prior layer).
    pub start: NodeRef,
    /// Robot disc radius used for every clearance check.
    pub radius: f64,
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
    /// Builds the action graph for the world's robot and task with `knowledge`.
    pub fn build(
        world: &World,
        knowledge: &Knowledge,
        params: &ActionGraphParams,
    ) -> Result<Self, ActionGraphBuildError> {
        let radius = world.robot.radius();
        let prior_state = WorldState::default();
        let prior_world = collision_world(world, &prior_state);
        let movement = MovementGraph::build(&prior_world, radius, &params.movement)?;

        let mut prior = Layer {
            state: prior_state.clone(),
            changes: Vec::new(),
            kinds: vec![NodeKind::Movement; movement.nodes.len()],
            nodes: movement.nodes.clone(),
            edges: movement.edges.clone(),
            goal: None,
            parent: None,
        };
        let movement_count = prior.nodes.len();
        let start = push_node(&mut prior, world.robot.pose.position, NodeKind::Start);
        if let Some(goal) = world.task.goal {
            prior.goal = Some(push_node(&mut prior, goal, NodeKind::Goal));
        }
        let mut graph = ActionGraph {
            layers: Vec::new(),
            action_edges: Vec::new(),
            start: NodeRef {
                layer: 0,
                node: start,
            },
            radius,
        };
        let pending = if knowledge.max_changes > 0 {
            add_action_positions_in(world, knowledge, &prior_world, &mut prior, radius, &prior_state)
        } else {
            Vec::new()
        };
        connect_new_nodes(&prior_world, &mut prior, movement_count, radius, None);
        graph.layers.push(prior);

        // Breadth-first over world states; `layer_of_state` merges duplicates.
        let mut layer_of_state: BTreeMap<WorldState, usize> = BTreeMap::from([(prior_state, 0)]);
        // Triangulations of parent layers, shared by their children.
        let mut parent_triangulations: BTreeMap<usize, NodeTriangulation> = BTreeMap::new();
        let mut frontier = std::collections::VecDeque::from([(0usize, pending)]);
        while let Some((parent_index, positions)) = frontier.pop_front() {
            for (node, instance) in positions {
                let mut state = graph.layers[parent_index].state.clone();
                state.removed.insert(instance.affected);
                let layer_index = match layer_of_state.get(&state) {
                    Some(&index) => index,
                    None => {
                        let parent = &graph.layers[parent_index];
                        let mut layer = Layer {
                            state: state.clone(),
                            changes: parent.changes.clone(),
                            nodes: parent.nodes.clone(),
                            kinds: parent.kinds.clone(),
                            edges: parent.edges.clone(),
                            goal: parent.goal,
                            parent: Some(parent_index),
                        };
                        layer.changes.push(Change {
                            object: instance.affected,
                            effect: knowledge.actions[instance.action].effect,
                        });
                        let layer_world = collision_world(world, &state);
                        let first_new = layer.nodes.len();
                        let affected = &world.objects[instance.affected];
                        if affected.shape.is_some() && layer_world.point_free(&affected.pose.position, radius)
                        {
                            push_node(
                                &mut layer,
                                affected.pose.position,
                                NodeKind::Vacated(instance.affected),
                            );
                        }
                        let mut layer_positions = Vec::new();
                        if layer.changes.len() < knowledge.max_changes {
                            layer_positions = add_action_positions_in(
                                world,
                                knowledge,
                                &layer_world,
                                &mut layer,
                                radius,
                                &state,
                            );
                        }
                        let base = parent_triangulations
                            .entry(parent_index)
                            .or_insert_with(|| NodeTriangulation::new(&graph.layers[parent_index].nodes));
                        connect_new_nodes(&layer_world, &mut layer, first_new, radius, Some(base));
                        let index = graph.layers.len();
                        graph.layers.push(layer);
                        layer_of_state.insert(state, index);
                        if !layer_positions.is_empty() {
                            frontier.push_back((index, layer_positions));
                        }
                        index
                    }
                };
                graph.action_edges.push(ActionEdge {
                    from: NodeRef {
                        layer: parent_index,
                        node,
                    },
                    to: NodeRef {
                        layer: layer_index,
                        node,
                    },
                    instance,
                    cost: knowledge.actions[instance.action].cost,
                });
            }
        }
        Ok(graph)
    }

    /// Total node count over all layers.
    pub fn node_count(&self) -> usize {
        self.layers.iter().map(|l| l.nodes.len()).sum()
    }

    /// Total edge count over all layers, action edges included.
    pub fn edge_count(&self) -> usize {
        self.layers.iter().map(|l| l.edges.len()).sum::<usize>() + self.action_edges.len()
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
        let strategies: Vec<Strategy> = self
            .layers
            .iter()
            .enumerate()
            .map(|(layer_index, layer)| {
                let goal = layer.goal.map(|g| offsets[layer_index] + g);
                let cost = goal.map(|g| distance[g]).filter(|d| d.is_finite());
                let plan = match (goal, cost) {
                    (Some(goal), Some(_)) => Some(self.extract_plan(goal, &predecessor, &locate)),
                    _ => None,
                };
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
            hops.push((previous, current, link));
            current = previous;
        }
        hops.reverse();
        let position = |global: usize| {
            let r = locate(global);
            self.layers[r.layer].nodes[r.node]
        };
        let mut steps = Vec::new();
        let mut path = vec![self.layers[self.start.layer].nodes[self.start.node]];
        let mut length = 0.0;
        for (from, to, link) in hops {
            match link {
                Link::Move => {
                    let point = position(to);
                    length += (point - position(from)).norm();
                    path.push(point);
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
                        instance: edge.instance,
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

/// The collision world of a state; the object the robot holds is carried, never an obstacle.
pub fn collision_world(world: &World, state: &WorldState) -> CollisionWorld {
    let held = world.robot.holding;
    CollisionWorld::new(world.map, world.obstacles(state, |i| Some(i) == held))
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

fn push_node(layer: &mut Layer, position: Point, kind: NodeKind) -> usize {
    layer.nodes.push(position);
    layer.kinds.push(kind);
    layer.nodes.len() - 1
}

/// Adds the action positions (eq. 2.3) of every instance applicable in `state` to `layer`;
/// returns each new node with its instance.
///
/// For a target at p_o, its reachable nodes are its Delaunay neighbours among the layer's
/// movement nodes; towards each reachable node p_n the action position is
/// p_a = p_o + d_a · (p_n − p_o) / |p_n − p_o|, kept when the robot fits at p_a and nothing but
/// the target lies on the line from p_a to the target.
fn add_action_positions_in(
    world: &World,
    knowledge: &Knowledge,
    collision: &CollisionWorld,
    layer: &mut Layer,
    radius: f64,
    state: &WorldState,
) -> Vec<(usize, ActionInstance)> {
    let movement_nodes: Vec<Point> = layer
        .nodes
        .iter()
        .zip(&layer.kinds)
        .filter(|(_, kind)| matches!(kind, NodeKind::Movement | NodeKind::Vacated(_)))
        .map(|(p, _)| *p)
        .collect();
    let mut triangulation = NodeTriangulation::new(&movement_nodes);
    let mut result = Vec::new();
    // Reachable nodes depend on the target only; several instances share a target.
    let mut reachable_by_target: BTreeMap<ObjectIndex, Vec<Point>> = BTreeMap::new();
    for instance in knowledge.instances(world, state) {
        let target = world.objects[instance.target].pose.position;
        let reachable = reachable_by_target.entry(instance.target).or_insert_with(|| {
            triangulation
                .neighbours_if_inserted(&target)
                .into_iter()
                .filter(|&n| n < movement_nodes.len())
                .map(|n| movement_nodes[n])
                .collect()
        });
        let distance = knowledge.actions[instance.action].distance;
        let mut made: Vec<Point> = Vec::new();
        for node in reachable.iter() {
            let direction = node - target;
            let length = direction.norm();
            if length < 1e-9 {
                continue;
            }
            let position = target + direction * (distance / length); // eq. 2.3
            if made.iter().any(|p| (p - position).norm() < ACTION_POSITION_MERGE) {
                continue;
            }
            let target_key = ObstacleKey::Object(instance.target);
            if collision.point_free(&position, radius)
                && collision.line_of_sight(&position, &target, |k| k == target_key)
            {
                made.push(position);
                let node = push_node(layer, position, NodeKind::ActionPosition(instance));
                result.push((node, instance));
            }
        }
    }
    result
}

/// Joins every node from `first_new` on to the layer: its visible Delaunay neighbours, or else
/// the nearest visible node. `base`, when given, is the triangulation of the nodes before
/// `first_new` (shared by sibling layers, so it is not rebuilt for each).
fn connect_new_nodes(
    collision: &CollisionWorld,
    layer: &mut Layer,
    first_new: usize,
    radius: f64,
    base: Option<&NodeTriangulation>,
) {
    let mut existing: std::collections::BTreeSet<(usize, usize)> =
        layer.edges.iter().map(|e| (e.from, e.to)).collect();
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
    }
    pairs.sort_unstable();
    pairs.dedup();
    for (a, b) in pairs {
        if existing.contains(&(a, b)) {
            continue;
        }
        if collision.segment_free(&layer.nodes[a], &layer.nodes[b], radius) {
            existing.insert((a, b));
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
            existing.insert((new.min(nearest), new.max(nearest)));
        }
    }
    layer.edges = existing
        .into_iter()
        .map(|(from, to)| Edge {
            from,
            to,
            cost: (layer.nodes[to] - layer.nodes[from]).norm(),
        })
        .collect();
}

/// Shortens every movement of `plan` by string pulling: from each kept point, jump to the
/// farthest later point of the same movement that the robot disc reaches in a collision-free
/// straight line, in the world state of that movement (`model` with the changes of the plan's
/// earlier actions). Consecutive duplicate points are dropped; costs are recomputed.
///
/// The graph's Dijkstra optimum follows Voronoi nodes through the middle of corridors; the
/// shortened path keeps the same homotopy and the same actions but is what a robot would drive.
pub fn shorten_plan(model: &World, knowledge: &Knowledge, plan: &Plan) -> Plan {
    let radius = model.robot.radius();
    let mut state = WorldState::default();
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
                let mut shortened = vec![points[0]];
                let mut anchor = 0;
                while anchor + 1 < points.len() {
                    let reach = (anchor + 1..points.len())
                        .rev()
                        .find(|&j| {
                            j == anchor + 1 || collision.segment_free(&points[anchor], &points[j], radius)
                        })
                        .unwrap_or(anchor + 1);
                    shortened.push(points[reach]);
                    anchor = reach;
                }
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
                match knowledge.actions[instance.action].effect {
                    Effect::Removed => {
                        state.removed.insert(instance.affected);
                    }
                }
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

        knowledge.max_changes = 2;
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
}
