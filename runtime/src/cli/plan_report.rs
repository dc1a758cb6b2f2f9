//! The `astron plan --json` report (DESIGN.md §5, a contract: fields are only ever added, as
//! optional ones) and its human-readable form.

use std::fmt::Write as _;

use planner::executability::ExecutionFailure;
use planner::geometry::Point;
use planner::knowledge::Knowledge;
use planner::plan::{PlanStep, PlanningResult};
use planner::world::World;
use serde::Serialize;

/// The whole report.
#[derive(Debug, Clone, Serialize)]
pub struct PlanReport {
    /// Scenario name.
    pub scenario: String,
    /// Method name.
    pub method: String,
    /// Layer count.
    pub layers: usize,
    /// Nodes over all layers.
    pub nodes: usize,
    /// Edges over all layers, action edges included.
    pub edges: usize,
    /// Graph build time, milliseconds.
    pub build_ms: f64,
    /// Dijkstra and plan extraction time, milliseconds.
    pub plan_ms: f64,
    /// One per strategy.
    pub strategies: Vec<StrategyReport>,
    /// The cheapest reachable strategy's plan; `null` when none reaches the goal.
    pub best: Option<BestReport>,
}

/// One strategy.
#[derive(Debug, Clone, Serialize)]
pub struct StrategyReport {
    /// `"<id> <effect>"` per change, in order.
    pub changes: Vec<String>,
    /// Whether the goal is reachable.
    pub reachable: bool,
    /// Cost; `null` when unreachable.
    pub cost: Option<f64>,
}

/// The best plan.
#[derive(Debug, Clone, Serialize)]
pub struct BestReport {
    /// Total cost.
    pub cost: f64,
    /// Whether replaying the plan against the world, state by state, succeeds.
    pub executable: bool,
    /// Why it does not (optional field, only when not executable).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub failure: Option<String>,
    /// Where the plan ends when the robot's footprint cannot occupy the goal position and it
    /// was moved to the nearest reachable place within the task's goal tolerance (optional
    /// field, only when moved).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub goal_reached_at: Option<GoalReachedAtReport>,
    /// Steps in order.
    pub actions: Vec<ActionReport>,
}

/// `goal_reached_at`: the place and its distance to the goal, metres.
#[derive(Debug, Clone, Serialize)]
pub struct GoalReachedAtReport {
    /// Where the robot stands at the end.
    pub at: [f64; 2],
    /// Distance from `at` to the goal position, metres.
    pub distance: f64,
}

/// One step of the best plan.
#[derive(Debug, Clone, Serialize)]
#[serde(untagged)]
pub enum ActionReport {
    /// A movement.
    Movement {
        /// Always `movement`.
        label: String,
        /// Start.
        from: [f64; 2],
        /// End.
        to: [f64; 2],
        /// Length, metres.
        cost: f64,
        /// The polyline driven (optional field added to the contract).
        path: Vec<[f64; 2]>,
    },
    /// An action.
    Action {
        /// The knowledge's label.
        label: String,
        /// Object acted on.
        target: String,
        /// Object changed.
        affected: String,
        /// Where the robot stands.
        at: [f64; 2],
        /// The action's cost.
        cost: f64,
    },
}

fn rounded(value: f64) -> f64 {
    (value * 1e4).round() / 1e4
}

fn point(p: &Point) -> [f64; 2] {
    [rounded(p.x), rounded(p.y)]
}

impl PlanReport {
    /// Builds the report from a planning result.
    pub fn new(
        world: &World,
        knowledge: &Knowledge,
        method: &str,
        counts: (usize, usize, usize),
        times_ms: (f64, f64),
        result: &PlanningResult,
        execution: Option<&Result<(), ExecutionFailure>>,
    ) -> Self {
        let strategies = result
            .strategies
            .iter()
            .map(|s| StrategyReport {
                changes: s.changes.iter().map(|c| c.describe(world)).collect(),
                reachable: s.cost.is_some(),
                cost: s.cost.map(rounded),
            })
            .collect();
        let best = result.best_plan().map(|plan| {
            let failure = execution
                .and_then(|e| e.as_ref().err())
                .map(|f| f.describe(world));
            BestReport {
                cost: rounded(plan.cost),
                executable: failure.is_none(),
                failure,
                goal_reached_at: plan.goal_reached_at(world).map(|moved| GoalReachedAtReport {
                    at: point(&moved.at),
                    distance: rounded(moved.distance),
                }),
                actions: plan
                    .steps
                    .iter()
                    .map(|step| match step {
                        PlanStep::Movement { path, cost } => ActionReport::Movement {
                            label: "movement".to_owned(),
                            from: point(&path[0]),
                            to: point(&path[path.len() - 1]),
                            cost: rounded(*cost),
                            path: path.iter().map(point).collect(),
                        },
                        PlanStep::Action { instance, at, cost } => ActionReport::Action {
                            label: knowledge.actions[instance.action].label.clone(),
                            target: world.objects[instance.target].id.clone(),
                            affected: world.objects[instance.affected].id.clone(),
                            at: point(at),
                            cost: rounded(*cost),
                        },
                    })
                    .collect(),
            }
        });
        Self {
            scenario: world.name.clone(),
            method: method.to_owned(),
            layers: counts.0,
            nodes: counts.1,
            edges: counts.2,
            build_ms: (times_ms.0 * 1e3).round() / 1e3,
            plan_ms: (times_ms.1 * 1e3).round() / 1e3,
            strategies,
            best,
        }
    }

    /// The human-readable form, after the dissertation's Fig. 2.7: every strategy, then every
    /// node and action of the best plan.
    pub fn to_text(&self, knowledge: &Knowledge) -> String {
        let mut out = String::new();
        let _ = writeln!(out, "scenario {} · method {}", self.scenario, self.method);
        let _ = writeln!(
            out,
            "action graph: {} layers, {} nodes, {} edges · build {:.2} ms, plan {:.2} ms",
            self.layers, self.nodes, self.edges, self.build_ms, self.plan_ms
        );
        let _ = writeln!(out, "\nstrategies");
        let best_cost = self.best.as_ref().map(|b| b.cost);
        for (i, strategy) in self.strategies.iter().enumerate() {
            let name = if strategy.changes.is_empty() {
                "movement only".to_owned()
            } else {
                strategy.changes.join(", ")
            };
            let cost = strategy
                .cost
                .map_or("unreachable".to_owned(), |c| format!("{c:.2}"));
            let marker = if strategy.cost.is_some() && strategy.cost == best_cost {
                "  ← best"
            } else {
                ""
            };
            let _ = writeln!(out, "  {:>2}  {name:<36} {cost:>11}{marker}", i + 1);
        }
        match &self.best {
            None => {
                let _ = writeln!(out, "\nno strategy reaches the goal");
            }
            Some(best) => {
                let verdict = if best.executable {
                    "executable".to_owned()
                } else {
                    "NOT executable".to_owned()
                };
                let _ = writeln!(out, "\nbest plan: cost {:.2}, {verdict}", best.cost);
                if let Some(failure) = &best.failure {
                    let _ = writeln!(out, "  why: {failure}");
                }
                if let Some(moved) = &best.goal_reached_at {
                    let _ = writeln!(
                        out,
                        "  the robot does not fit at the goal: it stops at ({:.2}, {:.2}), {:.2} m from it",
                        moved.at[0], moved.at[1], moved.distance
                    );
                }
                for (i, action) in best.actions.iter().enumerate() {
                    match action {
                        ActionReport::Movement { path, cost, .. } => {
                            let _ =
                                writeln!(out, "  {:>2}  movement  {} nodes, {cost:.2} m", i + 1, path.len());
                            for chunk in path.chunks(6) {
                                let line: Vec<String> = chunk
                                    .iter()
                                    .map(|p| format!("({:.2}, {:.2})", p[0], p[1]))
                                    .collect();
                                let _ = writeln!(out, "        {}", line.join(" → "));
                            }
                        }
                        ActionReport::Action {
                            label,
                            target,
                            affected,
                            at,
                            cost,
                        } => {
                            let description = knowledge
                                .actions
                                .iter()
                                .find(|a| &a.label == label)
                                .map(|a| a.description.as_str())
                                .unwrap_or("");
                            let object = if target == affected {
                                target.clone()
                            } else {
                                format!("{target} (changes {affected})")
                            };
                            let _ = writeln!(
                                out,
                                "  {:>2}  {label:<9} \"{description}\" to {object} at ({:.2}, {:.2}), {cost:.2}",
                                i + 1,
                                at[0],
                                at[1]
                            );
                        }
                    }
                }
            }
        }
        out
    }
}
