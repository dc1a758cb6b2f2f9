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
