//! Building the layers and action edges: the prior layer from the movement graph, one posterior
//! layer per world state that actions reach, and the joining of new nodes to a layer.

use std::collections::{BTreeMap, BTreeSet, VecDeque};

use super::goal::{goal_scene_holds, resolve_goal_facts, GoalCondition};
use super::goal_place::settle_goal;
use super::positions::add_action_positions;
use super::{ActionEdge, ActionGraph, ActionGraphBuildError, ActionGraphParams, Layer, NodeKind, NodeRef};
use crate::geometry::{Aabb, CollisionWorld, Obstacle, ObstacleKey, Point, Pose, Vector};
use crate::knowledge::{Change, Knowledge};
use crate::movement::{Edge, MovementGraph, NodeTriangulation};
use crate::world::{ObjectIndex, World, WorldState};

/// Points on the ring around a vacated place.
const VACATED_RING_POINTS: usize = 8;
/// Clearance of the ring around a vacated place beyond the robot radius, metres.
const VACATED_RING_MARGIN: f64 = 0.02;
/// How many nearest nodes a vacated place is tried against, besides its Delaunay neighbours.
const VACATED_NEAREST: usize = 12;

impl ActionGraph {
    /// Builds the action graph for the world's robot and task with `knowledge`: breadth-first
    /// over the world states the robot's actions reach (Algorithm 4; with the ASTRON knowledge
    /// at most one change, Algorithm 3), equal states merged into one layer.
    pub fn build(
        world: &World,
        knowledge: &Knowledge,
        params: &ActionGraphParams,
    ) -> Result<Self, ActionGraphBuildError> {
        Self::build_cancellable(world, knowledge, params, &|| false)
    }

    /// [`ActionGraph::build`] that asks `cancelled` before each world state's layer and stops
    /// with [`ActionGraphBuildError::Cancelled`] when it says so. The planner stays pure: a
    /// caller with a clock (the runtime's worker) imposes a deadline through it, for example
    /// `&|| Instant::now() > deadline`. The prior layer's movement graph is built before the
    /// first check.
    pub fn build_cancellable(
        world: &World,
        knowledge: &Knowledge,
        params: &ActionGraphParams,
        cancelled: &dyn Fn() -> bool,
    ) -> Result<Self, ActionGraphBuildError> {
        let mut builder = Builder::new(world, knowledge, params, cancelled)?;
        builder.foresee_states()?;
        let mut frontier = VecDeque::from([0usize]);
        while let Some(layer) = frontier.pop_front() {
            let pending = builder.take_pending(layer);
            for (node, instance) in pending {
                let before = builder.graph.layers.len();
                builder.resolve(layer, node, instance)?;
                frontier.extend(before..builder.graph.layers.len());
            }
        }
        Ok(builder.finish())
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
/// construction, and lazy construction finds each layer's cost as eager construction does.
pub(super) struct Builder<'a> {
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
    /// Nodes and edges over all layers so far, for the work budget.
    nodes_built: usize,
    edges_built: usize,
    /// Asked before each new layer ([`ActionGraph::build_cancellable`]).
    cancelled: &'a dyn Fn() -> bool,
    /// Eager build only: world states the pending actions of built layers lead to, not built
    /// yet. Each will get a layer of at least the prior layer's nodes, so the budget can be
    /// refused long before the memory is spent ([`Builder::foresee_states`]).
    foreseen: Option<BTreeSet<WorldState>>,
}

impl<'a> Builder<'a> {
    pub(super) fn new(
        world: &'a World,
        knowledge: &'a Knowledge,
        params: &'a ActionGraphParams,
        cancelled: &'a dyn Fn() -> bool,
    ) -> Result<Self, ActionGraphBuildError> {
        let radius = world.robot.radius();
        let goal_facts = resolve_goal_facts(world)?;
        let initial = world.initial_state();
        let (base, start, base_triangulation) = prior_layer(world, &initial, radius, params)?;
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
            nodes_built: 0,
            edges_built: 0,
            cancelled,
            foreseen: None,
        };
        builder.layer_for(initial, Vec::new(), None)?;
        Ok(builder)
    }

    /// The action graph built so far (goal nodes set only by [`Builder::finish`]).
    pub(super) fn graph(&self) -> &ActionGraph {
        &self.graph
    }

    /// Per layer: the action positions not yet turned into action edges, `(node, instance)`.
    pub(super) fn pending(&self, layer: usize) -> &[(usize, usize)] {
        &self.pending[layer]
    }

    /// Takes a layer's pending action positions (the eager build resolves them all at once).
    fn take_pending(&mut self, layer: usize) -> Vec<(usize, usize)> {
        std::mem::take(&mut self.pending[layer])
    }

    /// Sets every layer's goal nodes and hands over the graph.
    pub(super) fn finish(mut self) -> ActionGraph {
        self.set_goals();
        self.graph
    }

    /// The layer of `state`, made if it does not exist yet: the prior layer's copy, updated for
    /// the objects the state changed, with its action positions, all new nodes joined.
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
        if (self.cancelled)() {
            return Err(ActionGraphBuildError::Cancelled {
                states: self.graph.layers.len(),
            });
        }
        // Every layer starts as a copy of the prior one: refuse it before paying for it.
        self.within_budget(self.base.nodes.len(), self.base.edges.len())?;
        let (world, radius) = (self.world, self.radius);
        let collision = world.collision_world(&state);
        let mut layer = self.base.clone();
        layer.state = state.clone();
        layer.parent = parent;
        layer.satisfies_goal = goal_scene_holds(&self.goal_facts, world, &state);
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
        let mut triangulation = connect_new_nodes(
            &collision,
            &mut layer,
            first_new,
            radius,
            Some(&self.base_triangulation),
        );
        let start = self.graph.start.node;
        settle_goal(
            &collision,
            &mut layer,
            &mut triangulation,
            start,
            radius,
            world.task.goal_tolerance,
        );
        let positions = connected_positions(&layer, positions);
        let index = self.add_layer(state, layer, positions, triangulation, collision);
        self.foresee_from(index)?;
        Ok(index)
    }

    /// Stores a finished layer with its bookkeeping; returns its index.
    fn add_layer(
        &mut self,
        state: WorldState,
        layer: Layer,
        positions: Vec<(usize, usize)>,
        triangulation: NodeTriangulation,
        collision: CollisionWorld,
    ) -> usize {
        let index = self.graph.layers.len();
        if let Some(foreseen) = &mut self.foreseen {
            foreseen.remove(&state);
        }
        self.nodes_built += layer.nodes.len();
        self.edges_built += layer.edges.len();
        self.settled.push(layer.nodes.len());
        self.pending.push(positions);
        self.graph.layers.push(layer);
        self.layer_of_state.insert(state, index);
        self.triangulations.insert(index, triangulation);
        self.collisions.push(collision);
        index
    }

    /// Turns the action position `node` of `layer` into an action edge to an action-result node
    /// of the layer of the state the action leads to.
    pub(super) fn resolve(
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
        // The action-result node, its exits (a handful) and the action edge.
        self.within_budget(1, 1)?;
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
        let node = layer.push_node(position, NodeKind::ActionResult(instance_id));
        let collision = &self.collisions[layer_index];
        let mut targets: Vec<usize> = triangulation
            .neighbours_if_inserted(&position)
            .into_iter()
            .filter(|&n| n < settled && collision.segment_free(&position, &layer.nodes[n], self.radius))
            .collect();
        if targets.is_empty() {
            targets.extend(nearest_visible(
                collision,
                &layer.nodes,
                0..settled,
                position,
                self.radius,
            ));
        }
        self.nodes_built += 1;
        self.edges_built += targets.len() + 1;
        for to in targets {
            let cost = (layer.nodes[to] - position).norm();
            layer.exits.push(Edge { from: node, to, cost });
        }
        node
    }

    /// Eager build: from now on, every new layer's pending actions are applied to find the
    /// world states they lead to, and the build stops as soon as the layers built and foreseen
    /// would pass [`ActionGraphParams::max_states`] or, at the prior layer's node count each,
    /// [`ActionGraphParams::max_nodes`]. A knowledge whose states multiply is refused after a
    /// few layers instead of after the memory is spent. (The lazy search builds only what it
    /// reaches, so it has nothing to foresee.)
    fn foresee_states(&mut self) -> Result<(), ActionGraphBuildError> {
        self.foreseen = Some(BTreeSet::new());
        for layer in 0..self.graph.layers.len() {
            self.foresee_from(layer)?;
        }
        Ok(())
    }

    /// Adds the states `layer`'s pending actions lead to and checks the foreseen totals.
    fn foresee_from(&mut self, layer: usize) -> Result<(), ActionGraphBuildError> {
        let Some(foreseen) = &mut self.foreseen else {
            return Ok(());
        };
        let instances: BTreeSet<usize> = self.pending[layer].iter().map(|&(_, i)| i).collect();
        let state = &self.graph.layers[layer].state;
        for instance in instances {
            let (next, _) = self.knowledge.apply(&self.graph.instances[instance], state);
            if !self.layer_of_state.contains_key(&next) {
                foreseen.insert(next);
            }
        }
        let states = self.graph.layers.len() + foreseen.len();
        if states > self.params.max_states {
            return Err(ActionGraphBuildError::TooManyStates {
                cap: self.params.max_states,
            });
        }
        let nodes = foreseen.len().saturating_mul(self.base.nodes.len());
        self.within_budget(nodes, 0)
    }

    /// [`ActionGraphBuildError::OverBudget`] when `nodes` and `edges` more would pass the
    /// work budget.
    fn within_budget(&self, nodes: usize, edges: usize) -> Result<(), ActionGraphBuildError> {
        let over = |built: usize, more: usize, limit: usize| built.saturating_add(more) > limit;
        let resource = if over(self.nodes_built, nodes, self.params.max_nodes) {
            ("nodes", self.params.max_nodes)
        } else if over(self.edges_built, edges, self.params.max_edges) {
            ("edges", self.params.max_edges)
        } else {
            return Ok(());
        };
        Err(ActionGraphBuildError::OverBudget {
            resource: resource.0,
            limit: resource.1,
            states: self.graph.layers.len(),
            foreseen: self.foreseen.as_ref().map_or(0, BTreeSet::len),
        })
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

/// The layer every layer starts from: the movement graph of the prior world plus the start and
/// the goal position, joined; with the start's node and the triangulation of its nodes.
fn prior_layer(
    world: &World,
    initial: &WorldState,
    radius: f64,
    params: &ActionGraphParams,
) -> Result<(Layer, usize, NodeTriangulation), ActionGraphBuildError> {
    let prior_world = world.collision_world(initial);
    let movement = MovementGraph::build(&prior_world, radius, &params.movement)?;
    let mut base = Layer::from_movement(initial.clone(), &movement);
    let movement_count = base.nodes.len();
    let start = base.push_node(world.robot.pose.position, NodeKind::Start);
    if let Some(goal) = world.task.goal {
        base.goal = Some(base.push_node(goal, NodeKind::Goal));
    }
    let triangulation = connect_new_nodes(&prior_world, &mut base, movement_count, radius, None);
    Ok((base, start, triangulation))
}

/// The action positions `(node, instance)` the layer could connect; the others are dropped
/// (§3.3.5).
fn connected_positions(layer: &Layer, positions: Vec<(usize, usize)>) -> Vec<(usize, usize)> {
    let connected: BTreeSet<usize> = layer.edges.iter().flat_map(|e| [e.from, e.to]).collect();
    positions
        .into_iter()
        .filter(|(n, _)| connected.contains(n))
        .collect()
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
            add_vacated_nodes(world, collision, layer, radius, object, &before);
        }
        if let (Some(after), Some(shape)) = (after, world.objects[object].shape) {
            let obstacle = Obstacle::new(ObstacleKey::Object(object), shape, after);
            drop_blocked_edges(layer, &obstacle, radius);
        }
    }
}

/// Vacated nodes for an object that stood at `before`: the free place nearest to where it stood,
/// and a ring just outside it.
fn add_vacated_nodes(
    world: &World,
    collision: &CollisionWorld,
    layer: &mut Layer,
    radius: f64,
    object: ObjectIndex,
    before: &Pose,
) {
    let reach = world.objects[object].shape.map_or(0.0, |s| s.circumradius());
    if let Some(place) = nearest_free_point(collision, before.position, radius, reach) {
        layer.push_node(place, NodeKind::Vacated(object));
    }
    // A ring just outside where the object stood: the places on either side of the gap it
    // blocked, which the prior movement graph had no reason to have.
    let ring = reach + radius + VACATED_RING_MARGIN;
    for k in 0..VACATED_RING_POINTS {
        let angle = before.yaw + std::f64::consts::TAU * k as f64 / VACATED_RING_POINTS as f64;
        let point = before.position + Vector::new(angle.cos(), angle.sin()) * ring;
        if collision.point_free(&point, radius) {
            layer.push_node(point, NodeKind::Vacated(object));
        }
    }
}

/// Removes the layer's edges that a disc of `radius` cannot sweep past `obstacle`.
fn drop_blocked_edges(layer: &mut Layer, obstacle: &Obstacle, radius: f64) {
    let nodes = &layer.nodes;
    layer.edges.retain(|edge| {
        let (a, b) = (nodes[edge.from], nodes[edge.to]);
        !obstacle.aabb.overlaps_within(&Aabb::of_segment(a, b), radius)
            || obstacle.distance_to_segment(&a, &b) >= radius
    });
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

/// Joins every node from `first_new` on to the layer: its visible Delaunay neighbours, or else
/// the nearest visible node. `base`, when given, is the triangulation of the nodes before
/// `first_new` (shared by sibling layers, so it is not rebuilt for each).
pub(super) fn connect_new_nodes(
    collision: &CollisionWorld,
    layer: &mut Layer,
    first_new: usize,
    radius: f64,
    base: Option<&NodeTriangulation>,
) -> NodeTriangulation {
    let mut triangulation = match base {
        Some(base) => base.clone(),
        None => NodeTriangulation::new(&layer.nodes[..first_new]),
    };
    for index in first_new..layer.nodes.len() {
        triangulation.insert(&layer.nodes[index], index);
    }
    let pairs = candidate_pairs(layer, first_new, &triangulation);
    // Every candidate pair has a new node, and new nodes have no edges yet: no pair can be a
    // duplicate of an existing edge.
    let mut connected = vec![false; layer.nodes.len()];
    let mut added: Vec<(usize, usize)> = Vec::new();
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
        let others = (0..layer.nodes.len()).filter(|&n| n != new);
        if let Some(nearest) = nearest_visible(collision, &layer.nodes, others, layer.nodes[new], radius) {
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

/// The pairs `(low, high)` that may join a new node to the layer, sorted and without repeats:
/// its Delaunay neighbours and, for a vacated place, its [`VACATED_NEAREST`] nearest nodes.
fn candidate_pairs(
    layer: &Layer,
    first_new: usize,
    triangulation: &NodeTriangulation,
) -> Vec<(usize, usize)> {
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
    pairs
}

/// The node among `candidates` nearest to `from` (lowest index on ties) that a disc of `radius`
/// reaches from `from` in a collision-free straight line.
fn nearest_visible(
    collision: &CollisionWorld,
    nodes: &[Point],
    candidates: impl Iterator<Item = usize>,
    from: Point,
    radius: f64,
) -> Option<usize> {
    let mut by_distance: Vec<(f64, usize)> = candidates.map(|n| ((nodes[n] - from).norm(), n)).collect();
    by_distance.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    by_distance
        .iter()
        .find(|(_, n)| collision.segment_free(&from, &nodes[*n], radius))
        .map(|(_, n)| *n)
}
