//! Plans and strategies: what planning over an action graph (or a comparison method) returns,
//! the rule that picks the best strategy, and string pulling, which turns a plan's graph path
//! into what a robot would drive.

use crate::action_graph::GoalReachedAt;
use crate::geometry::{CollisionWorld, Point};
use crate::knowledge::{ActionInstance, Change, Knowledge};
use crate::world::World;

/// Cost differences below this are ties, metres.
const COST_EPSILON: f64 = 1e-9;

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

impl Plan {
    /// Where the robot stands when the plan is done: the end of its last step (`None` for a
    /// plan without steps, which ends where the robot is).
    pub fn end(&self) -> Option<Point> {
        self.steps.last().map(|step| match step {
            PlanStep::Movement { path, .. } => path[path.len() - 1],
            PlanStep::Action { at, .. } => *at,
        })
    }

    /// Where the plan ends when that is not the task's goal position (the goal was moved to the
    /// nearest reachable place within the goal tolerance, [`crate::action_graph::blocked_goal`]),
    /// with the distance to the goal; `None` when it ends at the goal or the task has none.
    pub fn goal_reached_at(&self, world: &World) -> Option<GoalReachedAt> {
        let goal = world.task.goal?;
        let at = self.end().unwrap_or(world.robot.pose.position);
        let distance = (at - goal).norm();
        (distance > GOAL_REACHED_EPSILON).then_some(GoalReachedAt { at, distance })
    }
}

/// An end this close to the goal is the goal, metres.
const GOAL_REACHED_EPSILON: f64 = 1e-6;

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

/// The largest action-graph cost of a strategy that competes for the best plan when the
/// cheapest costs `optimum` and the window is `window` metres
/// ([`ActionGraphParams::strategy_window`](crate::action_graph::ActionGraphParams::strategy_window)):
/// `optimum + window`, and ties within [`COST_EPSILON`] of it. Eager and lazy construction both
/// use this one rule.
pub fn candidate_bound(optimum: f64, window: f64) -> f64 {
    let window = if window > 0.0 { window } else { 0.0 };
    optimum + window + COST_EPSILON
}

/// The best strategy as driven: among the candidates (action-graph cost `graph_costs[i]` within
/// [`candidate_bound`] of the cheapest), the lowest cost (`strategies[i].cost`, the driven
/// one), then the fewest changes, then the lowest `order` (a rule that does not depend on the
/// order in which the graph was built, such as the world state).
pub fn best_candidate(
    strategies: &[Strategy],
    graph_costs: &[Option<f64>],
    window: f64,
    order: impl Fn(&Strategy, &Strategy) -> std::cmp::Ordering,
) -> Option<usize> {
    let optimum = graph_costs.iter().flatten().copied().reduce(f64::min)?;
    let bound = candidate_bound(optimum, window);
    strategies
        .iter()
        .enumerate()
        .filter(|(i, _)| graph_costs.get(*i).copied().flatten().is_some_and(|c| c <= bound))
        .filter_map(|(i, s)| s.cost.map(|c| (i, c, s)))
        .min_by(|a, b| {
            if (a.1 - b.1).abs() > COST_EPSILON {
                a.1.total_cmp(&b.1)
            } else {
                a.2.changes
                    .len()
                    .cmp(&b.2.changes.len())
                    .then_with(|| order(a.2, b.2))
                    .then(a.0.cmp(&b.0))
            }
        })
        .map(|(i, _, _)| i)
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
                let collision = model.collision_world(&state);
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
