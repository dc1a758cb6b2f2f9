//! Searching the action graph: Dijkstra over all layers (one strategy per layer), the lazy A*
//! that builds layers as it reaches them, and shortest routes within one layer.

use std::cmp::Ordering;
use std::collections::{BTreeMap, BTreeSet, BinaryHeap};

use petgraph::graph::{DiGraph, EdgeIndex, NodeIndex};
use petgraph::visit::EdgeRef;
use petgraph::Direction;

use super::build::{connect_new_nodes, Builder};
use super::{ActionGraph, ActionGraphBuildError, ActionGraphParams, Layer, NodeKind, NodeRef};
use crate::geometry::{CollisionWorld, Point};
use crate::knowledge::Knowledge;
use crate::movement::MovementGraph;
use crate::plan::{best_strategy, candidate_bound, Plan, PlanStep, PlanningResult, Strategy};
use crate::world::{World, WorldState};

impl ActionGraph {
    /// Lazy construction (beyond the dissertation, whose §5.2.2 names construction cost as
    /// the open problem): an A* search over (layer, node) that builds a layer only when the
    /// search first takes an action into its world state, with the straight-line distance to a
    /// positional goal as heuristic (zero for a goal scene alone). Layers are made exactly as
    /// [`ActionGraph::build`] makes them (see the builder in `action_graph/build.rs`), so each
    /// layer's cost is the same as there.
    ///
    /// The search does not stop at the first goal: string pulling can make a strategy that is a
    /// little dearer in the graph the cheaper one to drive, and the best plan is chosen as driven
    /// among every strategy within [`ActionGraphParams::strategy_window`] of the optimum. So it
    /// goes on until the next node's estimate passes [`candidate_bound`] of the first goal's
    /// cost, and returns one strategy per goal layer found, cheapest first: every candidate that
    /// the eager build would have (the heuristic is consistent, so each layer's first goal popped
    /// is at its optimal cost). Returns the partial graph too. Hand-written rather than
    /// petgraph's A*: it builds layers while it searches, and petgraph's algorithms search a
    /// graph that stays as it is.
    pub fn plan_lazy(
        world: &World,
        knowledge: &Knowledge,
        params: &ActionGraphParams,
    ) -> Result<(ActionGraph, PlanningResult), ActionGraphBuildError> {
        Self::plan_lazy_cancellable(world, knowledge, params, &|| false)
    }

    /// [`ActionGraph::plan_lazy`] with a cancellation check before each new layer, as in
    /// [`ActionGraph::build_cancellable`].
    pub fn plan_lazy_cancellable(
        world: &World,
        knowledge: &Knowledge,
        params: &ActionGraphParams,
        cancelled: &dyn Fn() -> bool,
    ) -> Result<(ActionGraph, PlanningResult), ActionGraphBuildError> {
        let mut builder = Builder::new(world, knowledge, params, cancelled)?;
        let mut search = LazySearch::new(
            &builder,
            world.task.goal,
            if super::goal_place::goal_may_move(world) {
                world.task.goal_tolerance
            } else {
                0.0
            },
        );
        let found = search.run(&mut builder, params.strategy_window)?;
        let graph = builder.finish();
        let strategies: Vec<Strategy> = found
            .into_iter()
            .map(|(goal, cost)| Strategy {
                layer: goal.layer,
                changes: graph.layers[goal.layer].changes.clone(),
                cost: Some(cost),
                plan: Some(graph.plan_from_hops(&search.hops_to(goal))),
            })
            .collect();
        let best = best_strategy(&strategies);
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

    /// Dijkstra from the start over all layers (petgraph's, on all layers as one `DiGraph`):
    /// one result per layer (strategy) whose world state contains the goal scene.
    pub fn plan(&self) -> PlanningResult {
        let graph = self.search_graph();
        let start = NodeIndex::new(self.global_index(self.start));
        let distance = distances(&graph, start, None, |hop| hop.cost);
        let strategies: Vec<Strategy> = (0..self.layers.len())
            .filter(|&layer| self.layers[layer].satisfies_goal)
            .map(|layer| self.strategy(layer, &graph, &distance, start))
            .collect();
        let best = best_strategy(&strategies);
        PlanningResult { strategies, best }
    }

    /// The strategy of `layer`: its goal is the cheapest of the layer's goal nodes (lowest index
    /// on ties), its plan the shortest path there.
    fn strategy(&self, layer: usize, graph: &SearchGraph, distance: &[f64], start: NodeIndex) -> Strategy {
        let offset = self.global_index(NodeRef { layer, node: 0 });
        let goal = self.layers[layer]
            .goals
            .iter()
            .map(|&g| offset + g)
            .filter(|&g| distance[g].is_finite())
            .min_by(|&a, &b| distance[a].total_cmp(&distance[b]).then(a.cmp(&b)));
        let plan = goal.map(|goal| {
            let hops: Vec<(NodeRef, NodeRef, Link)> =
                shortest_path_edges(graph, distance, start, NodeIndex::new(goal), |hop| hop.cost)
                    .into_iter()
                    .map(|edge| {
                        let (from, to) = graph.edge_endpoints(edge).unwrap_or((start, start));
                        (graph[from], graph[to], graph[edge].link)
                    })
                    .collect();
            self.plan_from_hops(&hops)
        });
        Strategy {
            layer,
            changes: self.layers[layer].changes.clone(),
            cost: goal.map(|g| distance[g]),
            plan,
        }
    }

    /// Index of `node` in [`ActionGraph::search_graph`]: the layers' nodes one after another.
    fn global_index(&self, node: NodeRef) -> usize {
        self.layers[..node.layer]
            .iter()
            .map(|l| l.nodes.len())
            .sum::<usize>()
            + node.node
    }

    /// All layers as one directed graph: node `i` is the `i`-th node counting through the layers
    /// in order (weight: which layer and node), each movement edge both ways, each exit and
    /// action edge one way.
    pub(super) fn search_graph(&self) -> SearchGraph {
        let mut graph = SearchGraph::with_capacity(self.node_count(), 2 * self.edge_count());
        let mut offsets = Vec::with_capacity(self.layers.len());
        for (layer_index, layer) in self.layers.iter().enumerate() {
            offsets.push(graph.node_count());
            for node in 0..layer.nodes.len() {
                graph.add_node(NodeRef {
                    layer: layer_index,
                    node,
                });
            }
        }
        // Edges in the order the hand-written search's adjacency lists had them: per layer its
        // movement edges (both ways), then its exits; then the action edges.
        for (layer, offset) in self.layers.iter().zip(&offsets) {
            add_layer_edges(&mut graph, layer, *offset, |cost| Hop {
                cost,
                link: Link::Move,
            });
        }
        for (index, edge) in self.action_edges.iter().enumerate() {
            graph.add_edge(
                NodeIndex::new(offsets[edge.from.layer] + edge.from.node),
                NodeIndex::new(offsets[edge.to.layer] + edge.to.node),
                Hop {
                    cost: edge.cost,
                    link: Link::Action(index),
                },
            );
        }
        graph
    }
}

/// The action graph as one petgraph (see [`ActionGraph::search_graph`]).
pub(super) type SearchGraph = DiGraph<NodeRef, Hop>;

/// An edge of the [`SearchGraph`]: a move within a layer or an action edge.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Hop {
    /// Length of the move or the action's cost.
    pub(super) cost: f64,
    /// What the edge is.
    pub(super) link: Link,
}

/// Adds `layer`'s movement edges (both ways) and exits to `graph`, its node `n` being graph node
/// `offset + n`.
fn add_layer_edges<N, E>(graph: &mut DiGraph<N, E>, layer: &Layer, offset: usize, weight: impl Fn(f64) -> E) {
    let index = |node: usize| NodeIndex::new(offset + node);
    for edge in &layer.edges {
        graph.add_edge(index(edge.from), index(edge.to), weight(edge.cost));
        graph.add_edge(index(edge.to), index(edge.from), weight(edge.cost));
    }
    for exit in &layer.exits {
        graph.add_edge(index(exit.from), index(exit.to), weight(exit.cost));
    }
}

/// Shortest distances from `source` by petgraph's Dijkstra, indexed by node (∞ where
/// unreachable); with a `goal`, the search stops there and only distances up to the goal's are
/// final. The scores are looked up node by node, so no hash-map order reaches a result.
fn distances<N, E>(
    graph: &DiGraph<N, E>,
    source: NodeIndex,
    goal: Option<NodeIndex>,
    cost: impl Fn(&E) -> f64,
) -> Vec<f64> {
    let scores = petgraph::algo::dijkstra(graph, source, goal, |edge| cost(edge.weight()));
    graph
        .node_indices()
        .map(|node| scores.get(&node).copied().unwrap_or(f64::INFINITY))
        .collect()
}

/// The edges of a shortest path from `source` to `target` over `distance` (from [`distances`]),
/// in path order; empty when `target` is `source` or unreachable.
///
/// petgraph's Dijkstra gives distances only, so the path is walked back from the target. Tie
/// rule: the edge into a node comes from the in-neighbour that reaches it at its distance and is
/// lowest by (distance, node index), then by edge index: the neighbour the hand-written Dijkstra
/// this replaced settled first (equal costs popped the lower node first), so the plans are the
/// same. With zero-cost edges the walk can meet a node twice; it then backs up and takes the next
/// neighbour in that order, so it always ends at the source.
fn shortest_path_edges<N, E>(
    graph: &DiGraph<N, E>,
    distance: &[f64],
    source: NodeIndex,
    target: NodeIndex,
    cost: impl Fn(&E) -> f64,
) -> Vec<EdgeIndex> {
    if !distance[target.index()].is_finite() {
        return Vec::new();
    }
    let reaching = |node: NodeIndex| {
        let mut edges: Vec<(f64, usize, EdgeIndex, NodeIndex)> = graph
            .edges_directed(node, Direction::Incoming)
            .filter(|edge| distance[edge.source().index()] + cost(edge.weight()) == distance[node.index()])
            .map(|edge| {
                (
                    distance[edge.source().index()],
                    edge.source().index(),
                    edge.id(),
                    edge.source(),
                )
            })
            .collect();
        edges.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
        edges
    };
    let mut on_path = vec![false; graph.node_count()];
    on_path[target.index()] = true;
    // Each frame: a node, its reaching edges, and the next one to try.
    let mut stack = vec![(target, reaching(target), 0usize)];
    let mut path = Vec::new();
    while let Some((node, edges, next)) = stack.last_mut() {
        if *node == source {
            break;
        }
        let Some(&(_, _, edge, from)) = edges[*next..].iter().find(|e| !on_path[e.3.index()]) else {
            on_path[node.index()] = false;
            stack.pop();
            path.pop();
            continue;
        };
        *next = edges.iter().position(|e| e.2 == edge).unwrap_or(edges.len()) + 1;
        on_path[from.index()] = true;
        path.push(edge);
        let reaching_from = reaching(from);
        stack.push((from, reaching_from, 0));
    }
    path.reverse();
    path
}

/// The state of [`ActionGraph::plan_lazy`]'s A*: per layer, grown as layers and nodes appear.
struct LazySearch {
    /// The positional goal the heuristic measures to, if the task has one.
    goal_position: Option<Point>,
    /// The task's goal tolerance, metres (clamped to `[0, MAX_GOAL_TOLERANCE]`), where some
    /// layer may move the goal (`goal_place::goal_may_move`), else 0.
    goal_tolerance: f64,
    heap: BinaryHeap<LazyQueued>,
    distance: Vec<Vec<f64>>,
    previous: Vec<Vec<Option<(NodeRef, Link)>>>,
    adjacency: Vec<Vec<Vec<(usize, f64)>>>,
    pending: Vec<BTreeMap<usize, usize>>,
    exits_seen: Vec<usize>,
}

impl LazySearch {
    /// A search from the builder's start.
    fn new(builder: &Builder<'_>, goal_position: Option<Point>, goal_tolerance: f64) -> Self {
        let goal_tolerance = if goal_tolerance.is_finite() {
            goal_tolerance.clamp(0.0, super::MAX_GOAL_TOLERANCE)
        } else {
            0.0
        };
        let mut search = Self {
            goal_position,
            goal_tolerance,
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

    /// The straight-line distance to the positional goal less the goal tolerance (a layer's goal
    /// node may be a place up to that far from the goal, `goal_place`), at least zero; zero for
    /// a goal scene alone. Still consistent: it changes by at most the length of any move.
    fn heuristic(&self, point: &Point) -> f64 {
        self.goal_position
            .map_or(0.0, |goal| ((goal - point).norm() - self.goal_tolerance).max(0.0))
    }

    /// Pops nodes until the next estimate passes [`candidate_bound`] of the first goal's cost:
    /// each goal layer's first goal node popped and its cost, in the order found (cheapest
    /// first); empty when no goal is reachable.
    fn run(
        &mut self,
        builder: &mut Builder<'_>,
        window: f64,
    ) -> Result<Vec<(NodeRef, f64)>, ActionGraphBuildError> {
        let mut found: Vec<(NodeRef, f64)> = Vec::new();
        let mut found_layers = BTreeSet::new();
        let mut bound = f64::INFINITY;
        while let Some(LazyQueued { estimate, cost, node }) = self.heap.pop() {
            // The heap pops estimates in order, so nothing left can reach a goal within the bound.
            if estimate > bound {
                break;
            }
            if cost > self.distance[node.layer][node.node] {
                continue;
            }
            if is_goal(builder.graph(), node) && found_layers.insert(node.layer) {
                if found.is_empty() {
                    bound = candidate_bound(cost, window);
                }
                found.push((node, cost));
            }
            // Goal nodes are expanded too: a path to another layer's goal may pass through them.
            let relaxations = self.expand(builder, node, cost)?;
            for (next, candidate, link) in relaxations {
                self.relax(builder.graph(), node, next, candidate, link);
            }
        }
        Ok(found)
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
/// to `target` (petgraph's Dijkstra, stopping at the target; ties as in
/// [`shortest_path_edges`]).
fn layer_shortest_path(layer: &Layer, source: usize, target: usize) -> Option<Vec<usize>> {
    let mut graph: DiGraph<(), f64> = DiGraph::with_capacity(layer.nodes.len(), 2 * layer.edges.len());
    for _ in 0..layer.nodes.len() {
        graph.add_node(());
    }
    add_layer_edges(&mut graph, layer, 0, |cost| cost);
    let (source, target) = (NodeIndex::new(source), NodeIndex::new(target));
    let distance = distances(&graph, source, Some(target), |&cost| cost);
    if !distance[target.index()].is_finite() {
        return None;
    }
    let mut nodes = vec![source.index()];
    for edge in shortest_path_edges(&graph, &distance, source, target, |&cost| cost) {
        nodes.push(graph.edge_endpoints(edge)?.1.index());
    }
    Some(nodes)
}

/// What an edge of the [`SearchGraph`] is: a move within a layer, or an action edge (index into
/// [`ActionGraph::action_edges`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Link {
    Move,
    Action(usize),
}
