//! `runtime/plan`: the path the executor follows now, for viewers (Foxglove scenes) and the
//! ROS 2 bridge (`nav_msgs/Path`).
//!
//! After each tick's execution [`PlanOutput::due`] compares what the executor follows with
//! what it last published: the task, the step and the executor's path revision
//! ([`Executor::path_revision`]: a new plan from the worker, a plan after a map update, a
//! fallback strategy, a movement step started, an approach's new potential-field path). A
//! change is published in that tick; otherwise the same path goes out once a second
//! ([`PLAN_REPEAT_NS`]), so a late subscriber (the topic keeps no history) sees it within a
//! second, and the first point follows the robot. The frame runs from the robot's position
//! along the rest of the path to the step's destination; it is empty (`count` 0) with no task,
//! when the current step is an action, and once the task is done or failed.
//!
//! The frame (8 KiB) is made once and filled in place, and [`thin_polyline`] allocates
//! nothing, so publishing it keeps the tick allocation-free (`tests/zero_alloc_tick.rs`).

use controllers::math::Vec2;
use perception_bridge::wire::{Header, PlanPath};

use super::executor::{Executor, PathPoints};

#[cfg(doc)]
use perception_bridge::wire::thin_polyline;

/// The same path is published again after this long, nanoseconds (1 Hz).
pub const PLAN_REPEAT_NS: u64 = 1_000_000_000;

/// A path longer than [`perception_bridge::wire::MAX_PLAN_POINTS`] is thinned to within this
/// of itself, metres: one cell of the 5 cm grids the grid A* and the occupancy maps use.
pub const PLAN_THINNING_TOLERANCE: f64 = 0.05;

/// What a published frame showed: a change of any of these publishes at once.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Shown {
    task_id: Option<u64>,
    step_index: Option<usize>,
    revision: u64,
}

/// The `runtime/plan` frame and when it is due. See the [module documentation](self).
#[derive(Debug)]
pub struct PlanOutput {
    frame: Box<PlanPath>,
    shown: Option<Shown>,
    next_ns: u64,
}

impl Default for PlanOutput {
    fn default() -> Self {
        Self::new()
    }
}

impl PlanOutput {
    /// Nothing published yet: the first call is due.
    pub fn new() -> Self {
        Self {
            frame: Box::default(),
            shown: None,
            next_ns: 0,
        }
    }

    /// The frame to publish at `now_ns`, when the followed path changed or a second passed;
    /// `task_id` the running task's, `robot` the robot's position (map frame) if known.
    /// Does not allocate.
    pub fn due(
        &mut self,
        now_ns: u64,
        task_id: Option<u64>,
        executor: &Executor,
        robot: Option<Vec2>,
    ) -> Option<&PlanPath> {
        let followed = task_id.and(executor.followed_path());
        let shown = Shown {
            task_id,
            step_index: followed.map(|path| path.step_index),
            revision: executor.path_revision(),
        };
        if self.shown == Some(shown) && now_ns < self.next_ns {
            return None;
        }
        self.shown = Some(shown);
        self.next_ns = now_ns.saturating_add(PLAN_REPEAT_NS);
        let frame = &mut *self.frame;
        frame.header = Header {
            stamp_ns: now_ns,
            seq: 0,
        };
        frame.task_id = task_id.unwrap_or(0);
        frame.step_index = followed.map_or(0, |path| path.step_index as u32);
        frame.count = 0;
        match followed.map(|path| path.points) {
            None => {}
            Some(PathPoints::Following { path, segment }) => {
                // The robot, then what lies beyond its segment; without a pose, the segment's
                // start instead.
                let rest = path.get(segment + 1..).unwrap_or(&[]);
                let first = robot.or_else(|| path.get(segment).copied());
                let offset = usize::from(first.is_some());
                let point = |index: usize| match (index, first) {
                    (0, Some(first)) => [first.x, first.y],
                    _ => {
                        let p = rest[index - offset];
                        [p.x, p.y]
                    }
                };
                frame.set_points(rest.len() + offset, point, PLAN_THINNING_TOLERANCE);
            }
            Some(PathPoints::Planned(path)) => {
                frame.set_points(
                    path.len(),
                    |index| [path[index].x, path[index].y],
                    PLAN_THINNING_TOLERANCE,
                );
            }
        }
        Some(&*self.frame)
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use controllers::limits::VelocityLimits;
    use planner::geometry::Point;
    use planner::knowledge::Knowledge;

    use super::*;
    use crate::onboard::executor::ExecutorParams;

    const MS: u64 = 1_000_000;

    fn approach_executor() -> Executor {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../fixtures/scenarios/mpf-4.6.json");
        let world = planner::scenario::load_scenario(std::path::Path::new(path)).unwrap();
        let mut executor = Executor::new(
            Arc::new(Knowledge::wdag()),
            ExecutorParams::for_robot(world.robot.radius(), VelocityLimits::default()),
        );
        executor.start_approach(&world);
        executor
    }

    fn points(plan: Option<&PlanPath>) -> Option<Vec<[f64; 2]>> {
        plan.map(|plan| plan.validated().unwrap().to_vec())
    }

    #[test]
    fn a_new_path_goes_out_at_once_the_same_one_once_a_second_and_an_ended_task_empties_it() {
        let mut executor = approach_executor();
        let mut output = PlanOutput::new();
        let robot = Some(Vec2::new(0.1, 0.05));
        // No destination yet: an empty path, then nothing new within the second.
        assert_eq!(points(output.due(0, Some(7), &executor, robot)), Some(vec![]));
        assert_eq!(points(output.due(50 * MS, Some(7), &executor, robot)), None);

        let path = [Point::new(0.0, 0.0), Point::new(1.0, 0.0), Point::new(2.0, 1.0)];
        executor.update_approach(&path, true, 100 * MS);
        let plan = output.due(100 * MS, Some(7), &executor, robot).copied().unwrap();
        assert_eq!(
            (plan.task_id, plan.step_index, plan.header.stamp_ns),
            (7, 0, 100 * MS)
        );
        // From the robot, then the path after the segment it is on.
        assert_eq!(plan.validated().unwrap(), &[[0.1, 0.05], [1.0, 0.0], [2.0, 1.0]]);

        // A destination that moved less than APPROACH_DESTINATION_MOVED is the same path.
        let nudged = [Point::new(0.0, 0.0), Point::new(1.0, 0.0), Point::new(2.05, 1.0)];
        executor.update_approach(&nudged, true, 150 * MS);
        assert_eq!(points(output.due(150 * MS, Some(7), &executor, robot)), None);
        // A second later the same path again, from where the robot is now.
        let robot = Some(Vec2::new(0.5, 0.0));
        assert_eq!(
            points(output.due(1_100 * MS, Some(7), &executor, robot)),
            Some(vec![[0.5, 0.0], [1.0, 0.0], [2.0, 1.0]])
        );
        // A re-planned approach (the destination moved a metre) goes out in its tick.
        let moved = [Point::new(0.5, 0.0), Point::new(1.5, 1.5), Point::new(2.0, 2.0)];
        executor.update_approach(&moved, true, 1_200 * MS);
        assert_eq!(
            points(output.due(1_200 * MS, Some(7), &executor, robot)),
            Some(vec![[0.5, 0.0], [1.5, 1.5], [2.0, 2.0]])
        );
        // The task ended (cancelled): an empty path at once.
        let _ = executor.reset(1_250 * MS);
        let plan = output.due(1_250 * MS, None, &executor, robot).copied().unwrap();
        assert_eq!((plan.task_id, plan.count), (0, 0));
    }
}
