//! Whole runs: a scenario's task executed by the runtime's executor in the closed loop — the
//! worker's plan, the follower on its movements, the simulated executive on its actions — with
//! the grid re-planner behind the `Stuck` hook. Shared by the tests and the report example.

use std::sync::Arc;

use controllers::math::Vec2;
use planner::knowledge::Knowledge;
use planner::world::World;
use runtime::poses;
use runtime::sim::scene::SimScene;

use super::closed_loop::{ClosedLoop, ClosedLoopConfig, FollowOutcome, StuckEvent};
use super::plan::{plan_movements, MovementSegment, PlanMovementsError};
use super::replan::GridReplanner;

/// Radius of the virtual obstacle the re-plan hook puts at a stuck subgoal, metres.
pub const STUCK_OBSTACLE_RADIUS: f64 = 0.3;

/// Grid cell of the re-planner, metres.
pub const REPLAN_CELL: f64 = 0.05;

/// A re-plan hook: on `Stuck`, remember a disc of [`STUCK_OBSTACLE_RADIUS`] at the subgoal and
/// every point of the latest scan (kept for later re-plans), then plan from the robot to the
/// goal on a grid of the world as it is now, with a 5 cm margin if the scene allows one and
/// with none otherwise.
pub fn grid_replan_hook(robot_radius: f64) -> impl FnMut(&StuckEvent<'_>) -> Option<Vec<Vec2>> {
    let mut stuck_at: Vec<Vec2> = Vec::new();
    let mut seen: Vec<Vec2> = Vec::new();
    move |event: &StuckEvent<'_>| {
        stuck_at.push(event.subgoal);
        seen.extend_from_slice(event.scan_points_map);
        [0.05, 0.0].into_iter().find_map(|margin| {
            let mut replanner = GridReplanner::new(event.world, robot_radius, margin, REPLAN_CELL);
            for &subgoal in &stuck_at {
                replanner.add_obstacle_disc(subgoal, STUCK_OBSTACLE_RADIUS);
            }
            replanner.add_observed_points(&seen);
            replanner.plan(event.pose.position, event.goal)
        })
    }
}

/// A finished plan run.
#[derive(Debug)]
pub struct PlanRun {
    /// The loop, with its record.
    pub closed_loop: ClosedLoop,
    /// The first plan's movement segments.
    pub segments: Vec<MovementSegment>,
    /// One outcome per movement step executed (a run stops at the first one that does not
    /// arrive).
    pub outcomes: Vec<FollowOutcome>,
    /// The first plan's last point.
    pub goal: Vec2,
}

impl PlanRun {
    /// True when the executor reported every step done.
    pub fn arrived(&self) -> bool {
        !self.outcomes.is_empty()
            && self
                .outcomes
                .iter()
                .all(|o| matches!(o, FollowOutcome::Arrived { .. }))
    }

    /// Time the last movement arrived, seconds.
    pub fn time_to_goal(&self) -> Option<f64> {
        match (self.arrived(), self.outcomes.last()) {
            (true, Some(FollowOutcome::Arrived { arrived_at })) => Some(*arrived_at),
            _ => None,
        }
    }
}

/// Executes `world`'s task (ASTRON, built-in knowledge) in `scene` from the scenario's
/// start pose: the runtime's worker plans, its executor follows the movements and sends the
/// actions to the simulated executive, which applies their effects; obstacles of `scene`
/// the scenario does not have stay unknown to every plan.
pub fn run_plan(
    world: &World,
    scene: SimScene,
    config: ClosedLoopConfig,
    max_time_per_segment: f64,
) -> Result<PlanRun, PlanMovementsError> {
    let segments = plan_movements(world)?;
    let start = poses::pose2(&world.robot.pose);
    let radius = config.executor.follower.robot_radius;
    let unknown = scene.obstacles.iter().filter(|o| !o.known).cloned().collect();
    let mut closed_loop = ClosedLoop::new(scene, start, config);
    let mut hook = grid_replan_hook(radius);
    let mut outcomes = Vec::new();
    closed_loop.execute_task(
        world,
        Arc::new(Knowledge::astron()),
        unknown,
        max_time_per_segment,
        &mut hook,
        &mut outcomes,
    );
    let goal = segments
        .last()
        .and_then(|s| s.path.last().copied())
        .unwrap_or(start.position);
    Ok(PlanRun {
        closed_loop,
        segments,
        outcomes,
        goal,
    })
}
