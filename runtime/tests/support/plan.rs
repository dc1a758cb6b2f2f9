//! The movement segments of a scenario's best plan, to describe a run (how many movements, what
//! the actions cleared, how long the planned path is).
//!
//! Uses only `methods::build(…, Method::ActionGraph, …)`, `plan(..).best_plan()` and
//! `PlanStep::Movement { path, .. }`. Which objects the plan's actions cleared before a segment
//! is read off the geometry, not the action instances: an object whose outline the segment's
//! path passes closer than the robot radius must have been removed (or moved) by an earlier
//! action for the plan to be executable, so the simulator takes it out of the world from that
//! segment on. Objects an action changed but the robot never passes stay in the world, which
//! only makes the run harder.

use controllers::math::Vec2;
use planner::action_graph::{ActionGraphBuildError, ActionGraphParams};
use planner::knowledge::Knowledge;
use planner::methods::{self, Method};
use planner::plan::PlanStep;
use planner::world::World;

use runtime::poses;
use runtime::sim::scene::SimScene;

/// One movement of a plan and the objects cleared before it (cumulative).
#[derive(Debug, Clone, PartialEq)]
pub struct MovementSegment {
    /// The polyline, map frame; the first point is where the robot stands.
    pub path: Vec<Vec2>,
    /// Names of the objects that no longer stand in the way from this segment on.
    pub cleared: Vec<String>,
}

/// Why a scenario gave no movements to follow.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PlanMovementsError {
    /// The planner could not build the action graph.
    #[error("planning failed: {0}")]
    Build(#[from] ActionGraphBuildError),
    /// No strategy reaches the goal.
    #[error("no strategy reaches the goal")]
    NoPlan,
}

/// The movement segments of the best ASTRON plan for `world` with the built-in knowledge.
pub fn plan_movements(world: &World) -> Result<Vec<MovementSegment>, PlanMovementsError> {
    let knowledge = Knowledge::astron();
    let graph = methods::build(
        world,
        &knowledge,
        Method::ActionGraph,
        &ActionGraphParams::default(),
    )?;
    let result = graph.plan(&knowledge);
    let plan = result.best_plan().ok_or(PlanMovementsError::NoPlan)?;
    let scene = SimScene::from_world(world);
    let radius = world.robot.radius();
    let mut cleared: Vec<String> = Vec::new();
    let mut segments = Vec::new();
    for step in &plan.steps {
        let PlanStep::Movement { path, .. } = step else {
            continue;
        };
        let path: Vec<Vec2> = path.iter().copied().map(poses::vec2).collect();
        for obstacle in &scene.obstacles {
            if !cleared.contains(&obstacle.name)
                && passes_through(&path, radius, |p| obstacle.distance_at(0.0, p))
            {
                cleared.push(obstacle.name.clone());
            }
        }
        segments.push(MovementSegment {
            path,
            cleared: cleared.clone(),
        });
    }
    Ok(segments)
}

/// True when the disc of `radius` swept along `path` (sampled every 2 cm) overlaps the outline
/// whose distance function is `distance`, by more than 5 mm (the planner's own clearance checks
/// are exact; this keeps a path that grazes an outline from counting as passing through it).
fn passes_through(path: &[Vec2], radius: f64, distance: impl Fn(Vec2) -> f64) -> bool {
    path.windows(2).any(|pair| {
        let samples = ((pair[1] - pair[0]).norm() / 0.02).ceil().max(1.0) as usize;
        (0..=samples)
            .any(|k| distance(pair[0] + (pair[1] - pair[0]) * (k as f64 / samples as f64)) < radius - 0.005)
    })
}
