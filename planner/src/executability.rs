//! The executability check (Table 2.8): replays a plan against the world, state by state, and
//! says whether every step can really be done.
//!
//! A movement step is executable when the robot disc sweeps every segment of its path without
//! touching an obstacle of the current state. An action step is executable when the robot may
//! use the action, the instance's conditions hold in the current state, the robot stands within
//! the action distance (plus [`POSITION_TOLERANCE`]) of the target, and nothing but the target
//! is on the line from the robot to it (unless an action model places the action, see
//! [`ActionKnowledge::needs_line_of_sight`](crate::knowledge::ActionKnowledge::needs_line_of_sight)). The action's effect then changes the state. The plan
//! must end at the goal position (or, when the robot's footprint cannot occupy it there, within
//! the task's goal tolerance of it) and in a state whose scene graph contains the goal scene.

use crate::action_graph::{goal_scene_holds, line_of_sight_exceptions, resolve_goal_facts};
use crate::geometry::{ObstacleKey, Point};
use crate::knowledge::Knowledge;
use crate::plan::{Plan, PlanStep};
use crate::world::{World, WorldState};

/// Slack on the action distance and the goal position, metres.
pub const POSITION_TOLERANCE: f64 = 0.05;
/// Slack on clearance: a sweep that comes this close to touching still passes, metres.
const CLEARANCE_TOLERANCE: f64 = 1e-6;

/// Why a plan cannot be executed.
#[derive(Debug, Clone, PartialEq)]
pub enum ExecutionFailure {
    /// A movement segment runs into an obstacle of the current state.
    Collision {
        /// Step index.
        step: usize,
        /// Segment start.
        from: Point,
        /// Segment end.
        to: Point,
        /// The obstacle hit.
        obstacle: ObstacleKey,
    },
    /// The robot may not, or cannot, execute the action.
    ActionUnavailable {
        /// Step index.
        step: usize,
    },
    /// The target or affected object does not meet the action's condition now.
    ConditionFails {
        /// Step index.
        step: usize,
    },
    /// The robot is too far from the target.
    TooFar {
        /// Step index.
        step: usize,
        /// Distance from the robot to the target centre, metres.
        distance: f64,
    },
    /// Something stands between the robot and the target.
    NoLineOfSight {
        /// Step index.
        step: usize,
    },
    /// A step starts somewhere else than where the previous one ended.
    Discontinuous {
        /// Step index.
        step: usize,
    },
    /// The plan does not end at the goal.
    GoalMissed,
}

impl ExecutionFailure {
    /// One line for people.
    pub fn describe(&self, world: &World) -> String {
        match self {
            ExecutionFailure::Collision {
                step,
                from,
                to,
                obstacle,
            } => format!(
                "step {step}: moving from ({:.2}, {:.2}) to ({:.2}, {:.2}) hits {}",
                from.x,
                from.y,
                to.x,
                to.y,
                world.obstacle_name(*obstacle)
            ),
            ExecutionFailure::ActionUnavailable { step } => {
                format!("step {step}: the robot cannot execute this action")
            }
            ExecutionFailure::ConditionFails { step } => {
                format!("step {step}: the action's condition does not hold in the world at that time")
            }
            ExecutionFailure::TooFar { step, distance } => {
                format!("step {step}: the robot is {distance:.2} m from the target, too far to act")
            }
            ExecutionFailure::NoLineOfSight { step } => {
                format!("step {step}: the target is not in line of sight")
            }
            ExecutionFailure::Discontinuous { step } => {
                format!("step {step}: starts away from where the previous step ended")
            }
            ExecutionFailure::GoalMissed => "the plan does not end at the goal".to_owned(),
        }
    }
}

/// Replays `plan` from the world's initial state; `Ok` with the final state when executable.
pub fn check_plan(world: &World, knowledge: &Knowledge, plan: &Plan) -> Result<WorldState, ExecutionFailure> {
    let radius = world.robot.radius();
    let mut state = world.initial_state();
    let mut position = world.robot.pose.position;
    for (step, plan_step) in plan.steps.iter().enumerate() {
        match plan_step {
            PlanStep::Movement { path, .. } => {
                let collision = world.collision_world(&state);
                if path
                    .first()
                    .is_some_and(|p| (p - position).norm() > POSITION_TOLERANCE)
                {
                    return Err(ExecutionFailure::Discontinuous { step });
                }
                for segment in path.windows(2) {
                    if let Some(obstacle) = collision.first_segment_blocker(
                        &segment[0],
                        &segment[1],
                        radius - CLEARANCE_TOLERANCE,
                        |_| false,
                    ) {
                        return Err(ExecutionFailure::Collision {
                            step,
                            from: segment[0],
                            to: segment[1],
                            obstacle,
                        });
                    }
                }
                if let Some(last) = path.last() {
                    position = *last;
                }
            }
            PlanStep::Action { instance, at, .. } => {
                if (at - position).norm() > POSITION_TOLERANCE {
                    return Err(ExecutionFailure::Discontinuous { step });
                }
                if !knowledge.robot_can(world, instance.action) {
                    return Err(ExecutionFailure::ActionUnavailable { step });
                }
                if !knowledge.applicable(world, &state, instance) {
                    return Err(ExecutionFailure::ConditionFails { step });
                }
                let action = &knowledge.actions[instance.action];
                let Some(target) = world.placed_pose(instance.target, &state).map(|p| p.position) else {
                    return Err(ExecutionFailure::ConditionFails { step });
                };
                let distance = (target - at).norm();
                if distance > action.reach(world, instance.target) + POSITION_TOLERANCE {
                    return Err(ExecutionFailure::TooFar { step, distance });
                }
                let collision = world.collision_world(&state);
                let ignored = line_of_sight_exceptions(&state, instance.target);
                if action.needs_line_of_sight()
                    && !collision.line_of_sight(at, &target, |k| ignored.contains(&k))
                {
                    return Err(ExecutionFailure::NoLineOfSight { step });
                }
                state = knowledge.apply(instance, &state).0;
            }
        }
    }
    if let Some(goal) = world.task.goal {
        let missed = (goal - position).norm();
        // A goal the footprint cannot occupy in the final state may be reached within the
        // task's goal tolerance (crate::action_graph::blocked_goal); a free goal must be reached.
        let moved_within_tolerance = missed <= world.task.goal_tolerance + POSITION_TOLERANCE
            && !world
                .collision_world(&state)
                .point_free(&goal, world.robot.radius());
        if missed > POSITION_TOLERANCE && !moved_within_tolerance {
            return Err(ExecutionFailure::GoalMissed);
        }
    }
    // A goal scene that names nothing known cannot hold.
    let scene_holds = resolve_goal_facts(world)
        .map(|facts| goal_scene_holds(&facts, world, &state))
        .unwrap_or(false);
    if !scene_holds {
        return Err(ExecutionFailure::GoalMissed);
    }
    Ok(state)
}
