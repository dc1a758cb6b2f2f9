//! Planning methods behind `astron plan --method`: the action graph and the comparison methods
//! of Table 2.8.
//!
//! - `action-graph`: [`ActionGraph`] over all layers.
//! - `prior-only`: one layer in which every object that is both the target and the affected
//!   object of an applicable action (a standing person asked to let the robot through, a chair
//!   the robot moves) is passable, at that action's cost. A plan crossing such an object asks or
//!   acts where its path first touches the object. Actions on one object that change another
//!   (speech2) cannot be expressed in one layer and are missing.
//! - `posterior-only`: one layer in which every object some applicable action would change is
//!   already gone; the actions that would remove them are missing, so its plans are cheap and,
//!   where they pass a removed object, not executable.

use crate::action_graph::{ActionGraph, ActionGraphBuildError, ActionGraphParams};
use crate::geometry::{Obstacle, ObstacleKey, Point};
use crate::knowledge::{ActionInstance, Change, Knowledge};
use crate::plan::{best_candidate, shorten_plan, Plan, PlanStep, PlanningResult, Strategy};
use crate::world::{ObjectIndex, World};

/// A planning method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Method {
    /// The multi-layer action graph (the default).
    ActionGraph,
    /// One layer, interactable objects passable at their action's cost.
    PriorOnly,
    /// One layer, objects actions would clear already gone, no actions.
    PosteriorOnly,
    /// Fewest actions first, each checked on the motion of its state (§3.5.2).
    Tamp,
    /// Navigation among movable obstacles: clear what lies on the relaxed shortest path (§3.5.2).
    Namo,
}

impl Method {
    /// Every method, in CLI order.
    pub const ALL: [Method; 5] = [
        Method::ActionGraph,
        Method::PriorOnly,
        Method::PosteriorOnly,
        Method::Tamp,
        Method::Namo,
    ];

    /// The CLI and JSON name.
    pub fn name(self) -> &'static str {
        match self {
            Method::ActionGraph => "action-graph",
            Method::PriorOnly => "prior-only",
            Method::PosteriorOnly => "posterior-only",
            Method::Tamp => "tamp",
            Method::Namo => "namo",
        }
    }

    /// The method with this CLI name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.name() == name)
    }
}

/// A graph built by one method, ready to plan on.
#[derive(Debug, Clone, PartialEq)]
pub struct MethodGraph {
    /// The method.
    pub method: Method,
    /// The graph; one layer for the comparison methods.
    pub graph: ActionGraph,
    /// The world the method plans in: the scenario's, or for posterior-only the one with the
    /// clearable objects gone. Plans are shortened against it.
    pub model: World,
    /// Prior-only: the actions that make each edge of the single layer passable, with the
    /// parameter along the edge (from its lower-index node) where the robot first touches the
    /// object. Empty for the other methods.
    crossings: Vec<Vec<Crossing>>,
    /// Tamp and namo: the plan their search found (`None` inside when none), made while
    /// building; `graph` is then the prior layer alone, for drawing.
    sequential: Option<Option<Plan>>,
    /// Lazy action graph: the result its search found while building.
    lazy: Option<PlanningResult>,
    /// [`ActionGraphParams::strategy_window`] of the build: which strategies compete as driven.
    strategy_window: f64,
}

#[derive(Debug, Clone, PartialEq)]
struct Crossing {
    instance: ActionInstance,
    object: ObjectIndex,
    cost: f64,
}

/// Builds the graph of `method`.
pub fn build(
    world: &World,
    knowledge: &Knowledge,
    method: Method,
    params: &ActionGraphParams,
) -> Result<MethodGraph, ActionGraphBuildError> {
    build_cancellable(world, knowledge, method, params, &|| false)
}

/// [`build`] that asks `cancelled` before each layer of an action graph
/// ([`ActionGraph::build_cancellable`]): how a caller with a clock imposes a deadline.
pub fn build_cancellable(
    world: &World,
    knowledge: &Knowledge,
    method: Method,
    params: &ActionGraphParams,
    cancelled: &dyn Fn() -> bool,
) -> Result<MethodGraph, ActionGraphBuildError> {
    let build = |world: &World, knowledge: &Knowledge| {
        ActionGraph::build_cancellable(world, knowledge, params, cancelled)
    };
    match method {
        Method::ActionGraph if params.lazy => {
            let (graph, result) = ActionGraph::plan_lazy_cancellable(world, knowledge, params, cancelled)?;
            Ok(MethodGraph {
                method,
                graph,
                model: world.clone(),
                crossings: Vec::new(),
                sequential: None,
                lazy: Some(result),
                strategy_window: params.strategy_window,
            })
        }
        Method::ActionGraph => Ok(MethodGraph {
            method,
            graph: build(world, knowledge)?,
            model: world.clone(),
            crossings: Vec::new(),
            sequential: None,
            lazy: None,
            strategy_window: params.strategy_window,
        }),
        Method::Tamp | Method::Namo => {
            let plan = if method == Method::Tamp {
                crate::sequential::tamp(world, knowledge, &params.movement)?
            } else {
                crate::sequential::namo(world, knowledge, &params.movement, params.max_states)?
            };
            Ok(MethodGraph {
                method,
                graph: build(world, &no_actions(knowledge))?,
                model: world.clone(),
                crossings: Vec::new(),
                sequential: Some(plan),
                lazy: None,
                strategy_window: params.strategy_window,
            })
        }
        Method::PosteriorOnly => {
            let initial = world.initial_state();
            let cleared: Vec<ObjectIndex> = knowledge
                .instances(world, &initial)
                .iter()
                .map(|i| i.affected)
                .collect();
            let relaxed = without_objects(world, &cleared);
            Ok(MethodGraph {
                method,
                graph: build(&relaxed, &no_actions(knowledge))?,
                model: relaxed,
                crossings: Vec::new(),
                sequential: None,
                lazy: None,
                strategy_window: params.strategy_window,
            })
        }
        Method::PriorOnly => {
            let initial = world.initial_state();
            // The cheapest self-affecting action per object; knowledge order breaks ties.
            let mut interactable: Vec<(ObjectIndex, ActionInstance)> = Vec::new();
            for instance in knowledge.instances(world, &initial) {
                if instance.affected != instance.target {
                    continue;
                }
                let cost = knowledge.actions[instance.action].cost;
                match interactable.iter_mut().find(|(o, _)| *o == instance.target) {
                    Some((_, known)) if knowledge.actions[known.action].cost > cost => *known = instance,
                    Some(_) => {}
                    None => interactable.push((instance.target, instance)),
                }
            }
            let objects: Vec<ObjectIndex> = interactable.iter().map(|(o, _)| *o).collect();
            let relaxed = without_objects(world, &objects);
            let mut graph = build(&relaxed, &no_actions(knowledge))?;
            let radius = graph.radius;
            let obstacles: Vec<(Obstacle, ActionInstance)> = interactable
                .iter()
                .filter_map(|(object, instance)| {
                    let (object, instance) = (*object, instance.clone());
                    let o = &world.objects[object];
                    Some((
                        Obstacle::new(ObstacleKey::Object(object), o.shape?, o.pose),
                        instance,
                    ))
                })
                .collect();
            let layer = &mut graph.layers[0];
            let mut crossings = Vec::with_capacity(layer.edges.len());
            for edge in &mut layer.edges {
                let (from, to) = (layer.nodes[edge.from], layer.nodes[edge.to]);
                let mut crossed = Vec::new();
                for (obstacle, instance) in &obstacles {
                    if obstacle.distance_to_segment(&from, &to) < radius {
                        let cost = knowledge.actions[instance.action].cost;
                        edge.cost += cost;
                        crossed.push(Crossing {
                            instance: instance.clone(),
                            object: instance.target,
                            cost,
                        });
                    }
                }
                crossings.push(crossed);
            }
            Ok(MethodGraph {
                method,
                graph,
                model: world.clone(),
                crossings,
                sequential: None,
                lazy: None,
                strategy_window: params.strategy_window,
            })
        }
    }
}

impl MethodGraph {
    /// Plans on the graph: one result per strategy, each plan shortened
    /// ([`shorten_plan`]) and costed as driven. The best is the strategy cheapest to drive
    /// among those within [`ActionGraphParams::strategy_window`] of the graph's optimum
    /// ([`best_candidate`]; remaining ties: fewer changes, then the lower world state, so eager
    /// and lazy construction, which number layers differently, agree).
    pub fn plan(&self, knowledge: &Knowledge) -> PlanningResult {
        if let Some(found) = &self.sequential {
            let plan = found
                .as_ref()
                .map(|plan| shorten_plan(&self.model, knowledge, plan, self.graph.clearance_margin));
            let strategy = Strategy {
                layer: 0,
                changes: plan
                    .as_ref()
                    .map(|p| plan_changes(&self.model, knowledge, p))
                    .unwrap_or_default(),
                cost: plan.as_ref().map(|p| p.cost),
                plan,
            };
            let best = strategy.cost.is_some().then_some(0);
            return PlanningResult {
                strategies: vec![strategy],
                best,
            };
        }
        let mut result = match &self.lazy {
            Some(found) => found.clone(),
            None => self.graph.plan(),
        };
        let graph_costs: Vec<Option<f64>> = result.strategies.iter().map(|s| s.cost).collect();
        for strategy in &mut result.strategies {
            if let Some(mut plan) = strategy.plan.take() {
                if self.method == Method::PriorOnly {
                    plan = self.insert_crossing_actions(&self.model, plan);
                }
                // The changes of the plan found, in its order (a layer reached in several ways
                // keeps the changes of whichever way made it first).
                strategy.changes = plan_changes(&self.model, knowledge, &plan);
                let plan = shorten_plan(&self.model, knowledge, &plan, self.graph.clearance_margin);
                strategy.cost = Some(plan.cost);
                strategy.plan = Some(plan);
            }
        }
        // Eager and lazy construction number layers differently; the world state does not.
        let layers = &self.graph.layers;
        result.best = best_candidate(&result.strategies, &graph_costs, self.strategy_window, |a, b| {
            layers[a.layer].state.cmp(&layers[b.layer].state)
        });
        result
    }

    /// Prior-only: splits each movement where it first touches a passable object and inserts
    /// that object's action there.
    fn insert_crossing_actions(&self, world: &World, plan: Plan) -> Plan {
        let radius = self.graph.radius;
        let layer = &self.graph.layers[0];
        let mut done: Vec<ObjectIndex> = Vec::new();
        let mut steps = Vec::new();
        for step in plan.steps {
            let PlanStep::Movement { path, .. } = step else {
                steps.push(step);
                continue;
            };
            let mut current = vec![path[0]];
            for segment in path.windows(2) {
                let (from, to) = (segment[0], segment[1]);
                let edge = layer.edges.iter().position(|e| {
                    let (a, b) = (layer.nodes[e.from], layer.nodes[e.to]);
                    (a == from && b == to) || (a == to && b == from)
                });
                let mut hits: Vec<(f64, Crossing)> = edge
                    .map(|e| self.crossings[e].as_slice())
                    .unwrap_or(&[])
                    .iter()
                    .filter(|c| !done.contains(&c.object))
                    .map(|c| {
                        let object = &world.objects[c.object];
                        let obstacle = object
                            .shape
                            .map(|shape| Obstacle::new(ObstacleKey::Object(c.object), shape, object.pose));
                        let t = obstacle.map_or(0.0, |o| entry_parameter(&o, &from, &to, radius));
                        (t, c.clone())
                    })
                    .collect();
                hits.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.object.cmp(&b.1.object)));
                for (t, crossing) in hits {
                    let at = from + (to - from) * t;
                    if (at - *current.last().unwrap_or(&at)).norm() > 1e-12 {
                        current.push(at);
                    }
                    if current.len() > 1 {
                        steps.push(movement(std::mem::take(&mut current)));
                    }
                    current = vec![at];
                    done.push(crossing.object);
                    steps.push(PlanStep::Action {
                        instance: crossing.instance.clone(),
                        at,
                        cost: crossing.cost,
                    });
                }
                current.push(to);
            }
            if current.len() > 1 {
                steps.push(movement(current));
            }
        }
        let cost = steps.iter().map(PlanStep::cost).sum();
        Plan { steps, cost }
    }
}

/// The changes a plan's actions make, in order, replayed from the world's initial state.
pub fn plan_changes(world: &World, knowledge: &Knowledge, plan: &Plan) -> Vec<Change> {
    let mut state = world.initial_state();
    let mut changes = Vec::new();
    for step in &plan.steps {
        if let PlanStep::Action { instance, .. } = step {
            let (next, made) = knowledge.apply(instance, &state);
            state = next;
            changes.extend(made);
        }
    }
    changes
}

fn movement(path: Vec<Point>) -> PlanStep {
    let cost = path.windows(2).map(|s| (s[1] - s[0]).norm()).sum();
    PlanStep::Movement { path, cost }
}

/// The first parameter t in [0, 1] where a disc of `radius` at `from + t (to − from)` touches
/// the (convex) obstacle, or the parameter of closest approach if it never does. The distance
/// along a line to a convex set is convex, so a ternary search finds the closest approach and a
/// bisection before it the entry.
fn entry_parameter(obstacle: &Obstacle, from: &Point, to: &Point, radius: f64) -> f64 {
    let at = |t: f64| obstacle.distance_to_point(&(from + (to - from) * t));
    if at(0.0) < radius {
        return 0.0;
    }
    let (mut low, mut high) = (0.0, 1.0);
    for _ in 0..60 {
        let a = low + (high - low) / 3.0;
        let b = high - (high - low) / 3.0;
        if at(a) <= at(b) {
            high = b;
        } else {
            low = a;
        }
    }
    let closest = 0.5 * (low + high);
    if at(closest) >= radius {
        return closest;
    }
    let (mut outside, mut inside) = (0.0, closest);
    for _ in 0..60 {
        let middle = 0.5 * (outside + inside);
        if at(middle) < radius {
            inside = middle;
        } else {
            outside = middle;
        }
    }
    outside
}

fn without_objects(world: &World, objects: &[ObjectIndex]) -> World {
    let mut relaxed = world.clone();
    for &object in objects {
        relaxed.objects[object].shape = None;
    }
    relaxed
}

fn no_actions(knowledge: &Knowledge) -> Knowledge {
    Knowledge {
        max_changes: Some(0),
        ..knowledge.clone()
    }
}
