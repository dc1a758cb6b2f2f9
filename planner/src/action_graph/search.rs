//! Searching the action graph: Dijkstra over all layers (one strategy per layer), the lazy A*
//! that builds layers as it reaches them, and shortest routes within one layer.

use std::cmp::Ordering;
use std::collections::{BTreeMap, BinaryHeap};

use super::build::{connect_new_nodes, Builder};
use super::{ActionGraph, ActionGraphBuildError, ActionGraphParams, Layer, NodeKind, NodeRef};
use crate::geometry::{CollisionWorld, Point};
use crate::knowledge::Knowledge;
use crate::movement::MovementGraph;
use crate::plan::{best_strategy, Plan, PlanStep, PlanningResult, Strategy};
use crate::world::{World, WorldState};

impl ActionGraph {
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
        let mut search = LazySearch::new(&builder, world.task.goal);
        let found = search.run(&mut builder)?;
        let graph = builder.finish();
        let strategies: Vec<Strategy> = found
            .map(|(goal, cost)| Strategy {
                layer: goal.layer,
                changes: graph.layers[goal.layer].changes.clone(),
                cost: Some(cost),
                plan: Some(graph.plan_from_hops(&search.hops_to(goal))),
            })
            .into_iter()
            .collect();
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

/// The state of [`ActionGraph::plan_lazy`]'s A*: per layer, grown as layers and nodes appear.
struct LazySearch {
    /// The positional goal the heuristic measures to, if the task has one.
    goal_position: Option<Point>,
    heap: BinaryHeap<LazyQueued>,
    distance: Vec<Vec<f64>>,
    previous: Vec<Vec<Option<(NodeRef, Link)>>>,
    adjacency: Vec<Vec<Vec<(usize, f64)>>>,
    pending: Vec<BTreeMap<usize, usize>>,
    exits_seen: Vec<usize>,
}

impl LazySearch {
    /// A search from the builder's start.
    fn new(builder: &Builder<'_>, goal_position: Option<Point>) -> Self {
        let mut search = Self {
            goal_position,
            heap: BinaryHeap::new(),
            distance: Vec::new(),
            previous: Vec::new(),
            adjacency: Vec::new(),
            pending: Vec::new(),
            exits_seen: Vec::new(),
        };
        search.sync(builder);
        let start = builder.graph().start;
        search.distance[0][start.node] = 0.0;
        search.heap.push(LazyQueued {
            estimate: search.heuristic(&builder.graph().layers[0].nodes[start.node]),
            cost: 0.0,
            node: start,
        });
        search
    }

    /// The straight-line distance to the positional goal (zero for a goal scene alone).
    fn heuristic(&self, point: &Point) -> f64 {
        self.goal_position.map_or(0.0, |goal| (goal - point).norm())
    }

    /// Pops nodes until a goal: the goal node and its cost, `None` when none is reachable.
    fn run(&mut self, builder: &mut Builder<'_>) -> Result<Option<(NodeRef, f64)>, ActionGraphBuildError> {
        while let Some(LazyQueued { cost, node, .. }) = self.heap.pop() {
            if cost > self.distance[node.layer][node.node] {
                continue;
            }
            if is_goal(builder.graph(), node) {
                return Ok(Some((node, cost)));
            }
            let relaxations = self.expand(builder, node, cost)?;
            for (next, candidate, link) in relaxations {
                self.relax(builder.graph(), node, next, candidate, link);
            }
        }
        Ok(None)
    }

    /// The moves out of `node` and, at a pending action position, its action (the action's
    /// layer is built now): each with the cost of reaching its end through `node`.
    fn expand(
        &mut self,
        builder: &mut Builder<'_>,
        node: NodeRef,
        cost: f64,
    ) -> Result<Vec<(NodeRef, f64, Link)>, ActionGraphBuildError> {
        let mut relaxations: Vec<(NodeRef, f64, Link)> = self.adjacency[node.layer][node.node]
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
        if let Some(instance) = self.pending[node.layer].remove(&node.node) {
            let to = builder.resolve(node.layer, node.node, instance)?;
            self.sync(builder);
            let edge = builder.graph().action_edges.len() - 1;
            relaxations.push((
                to,
                cost + builder.graph().action_edges[edge].cost,
                Link::Action(edge),
            ));
        }
        Ok(relaxations)
    }

    /// Records `candidate` as the cost of `next`, reached from `node`, when it is lower.
    fn relax(&mut self, graph: &ActionGraph, node: NodeRef, next: NodeRef, candidate: f64, link: Link) {
        if candidate < self.distance[next.layer][next.node] {
            self.distance[next.layer][next.node] = candidate;
            self.previous[next.layer][next.node] = Some((node, link));
            let point = graph.layers[next.layer].nodes[next.node];
            self.heap.push(LazyQueued {
                estimate: candidate + self.heuristic(&point),
                cost: candidate,
                node: next,
            });
        }
    }

    /// The hops `(from, to, link)` from the start to `goal`.
    fn hops_to(&self, goal: NodeRef) -> Vec<(NodeRef, NodeRef, Link)> {
        let mut hops = Vec::new();
        let mut current = goal;
        while let Some((previous, link)) = self.previous[current.layer][current.node] {
            hops.push((previous, current, link));
            current = previous;
        }
        hops.reverse();
        hops
    }

    /// Takes in the layers, nodes and exits the builder made since the last call.
    fn sync(&mut self, builder: &Builder<'_>) {
        for (index, layer) in builder.graph().layers.iter().enumerate() {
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
                    .push(builder.pending(index).iter().copied().collect());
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

/// Whether the lazy search is done at `node`: the goal position of a layer whose state contains
/// the goal scene; without a goal position, the start of the prior layer or an action-result
/// node (where an action made the goal scene true).
fn is_goal(graph: &ActionGraph, node: NodeRef) -> bool {
    let layer = &graph.layers[node.layer];
    layer.satisfies_goal
        && match layer.goal {
            Some(goal) => node.node == goal,
            None if node.layer == 0 => node.node == graph.start.node,
            None => matches!(layer.kinds[node.node], NodeKind::ActionResult(_)),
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

/// The shortest route from `from` to `to` over `movement` in `collision`, as points: both ends
/// are joined to the graph as the action graph joins its start and goal (visible Delaunay
/// neighbours, else the nearest visible node); `None` when no path connects them.
pub(crate) fn movement_route(
    movement: &MovementGraph,
    collision: &CollisionWorld,
    radius: f64,
    from: Point,
    to: Point,
) -> Option<Vec<Point>> {
    let mut layer = Layer::from_movement(
        WorldState {
            placements: Vec::new(),
        },
        movement,
    );
    let first_new = layer.nodes.len();
    let source = layer.push_node(from, NodeKind::Start);
    let target = layer.push_node(to, NodeKind::Goal);
    connect_new_nodes(collision, &mut layer, first_new, radius, None);
    let nodes = layer_shortest_path(&layer, source, target)?;
    Some(nodes.iter().map(|&n| layer.nodes[n]).collect())
}

/// The shortest path over one layer's undirected edges and exits, node indices from `source`
/// to `target`.
fn layer_shortest_path(layer: &Layer, source: usize, target: usize) -> Option<Vec<usize>> {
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
