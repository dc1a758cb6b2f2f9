//! Whole runs: a scenario's best plan followed segment by segment in the closed loop, with the
//! grid re-planner behind the `Stuck` hook. Shared by the tests and the report example.

use controllers::math::{Pose2, Vec2};
use planner::world::World;

use super::closed_loop::{ClosedLoop, ClosedLoopConfig, FollowOutcome, StuckEvent};
use super::plan::{plan_movements, MovementSegment, PlanMovementsError};
use super::replan::GridReplanner;
use super::world::{to_pose2, SimWorld};

/// Radius of the virtual obstacle the re-plan hook puts at a stuck subgoal, metres.
pub const STUCK_OBSTACLE_RADIUS: f64 = 0.3;

/// Grid cell of the re-planner, metres.
pub const REPLAN_CELL: f64 = 0.05;

/// A re-plan hook: on `Stuck`, block a disc of [`STUCK_OBSTACLE_RADIUS`] at the subgoal and the
/// cells around every point of the latest scan (both kept for later re-plans), then plan from
/// the robot to the goal on the grid, with a 5 cm margin if the scene allows one and with none
/// otherwise.
pub fn grid_replan_hook(
    world: &SimWorld,
    robot_radius: f64,
) -> impl FnMut(&StuckEvent<'_>) -> Option<Vec<Vec2>> {
    let mut with_margin = GridReplanner::new(world, robot_radius, 0.05, REPLAN_CELL);
    let mut without_margin = GridReplanner::new(world, robot_radius, 0.0, REPLAN_CELL);
    move |event: &StuckEvent<'_>| {
        for replanner in [&mut with_margin, &mut without_margin] {
            replanner.add_obstacle_disc(event.subgoal, STUCK_OBSTACLE_RADIUS);
            replanner.add_observed_points(event.scan_points_map);
        }
        with_margin
            .plan(event.pose.position, event.goal)
            .or_else(|| without_margin.plan(event.pose.position, event.goal))
    }
}

/// A finished plan run.
#[derive(Debug, Clone)]
pub struct PlanRun {
    /// The loop, with its record.
    pub closed_loop: ClosedLoop,
    /// The plan's movement segments.
    pub segments: Vec<MovementSegment>,
    /// One outcome per segment followed (a run stops at the first segment that does not
    /// arrive).
    pub outcomes: Vec<FollowOutcome>,
    /// The last segment's end.
    pub goal: Vec2,
}

impl PlanRun {
    /// True when every segment arrived.
    pub fn arrived(&self) -> bool {
        self.outcomes.len() == self.segments.len()
            && self
                .outcomes
                .iter()
                .all(|o| matches!(o, FollowOutcome::Arrived { .. }))
    }

    /// Time the last segment first reported arrival, seconds.
    pub fn time_to_goal(&self) -> Option<f64> {
        match (self.arrived(), self.outcomes.last()) {
            (true, Some(FollowOutcome::Arrived { arrived_at })) => Some(*arrived_at),
            _ => None,
        }
    }
}

/// Plans `world` (ASTRON, built-in knowledge, the movement graph's default clearance margin,
/// so the paths keep 3 cm beyond the footprint where the café allows it) and follows every
/// movement segment in `sim_world` from the scenario's start pose, removing the objects the
/// plan's actions cleared before each segment (actions themselves take no time here).
pub fn run_plan(
    world: &World,
    sim_world: SimWorld,
    config: ClosedLoopConfig,
    max_time_per_segment: f64,
) -> Result<PlanRun, PlanMovementsError> {
    let segments = plan_movements(world)?;
    let start: Pose2 = to_pose2(&world.robot.pose);
    let radius = config.follower.robot_radius;
    let mut closed_loop = ClosedLoop::new(sim_world, start, config);
    let mut outcomes = Vec::new();
    for segment in &segments {
        for name in &segment.cleared {
            closed_loop.world_mut().remove(name);
        }
        let mut hook = grid_replan_hook(closed_loop.world(), radius);
        let outcome = closed_loop
            .follow(&segment.path, None, max_time_per_segment, &mut hook)
            .map_err(|_| PlanMovementsError::NoPlan)?;
        outcomes.push(outcome);
        if !matches!(outcome, FollowOutcome::Arrived { .. }) {
            break;
        }
    }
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
