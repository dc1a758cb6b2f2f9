//! Stage 3 of a tick, at the planning rate (10 Hz, Table 4.3): what to plan.
//!
//! - An **action-graph task**: the semantic map is compared with the one last planned in; an
//!   object that appeared, vanished or moved beyond `replan.object_moved` sends a new world
//!   snapshot to the worker ([`PlanService`]). After an executor failure the loop asks for a
//!   plan without the failed actions ([`Planning::request_after_failure`]).
//! - An **approach task** (§4.6): the multimodal potential field is updated from the tracked
//!   people, its minimum becomes the destination and the grid A* path to it goes to the
//!   executor, every planning tick, in the loop thread (it does not allocate).

use perception_bridge::tracking::{PersonTracker, MAX_TRACKS};
use perception_bridge::wire::{ObjectWire, ObjectsFrame, TaskRequest, WireName};
use planner::mpf::approach::{ApproachParams, ApproachPlanner, DestinationKind};
use planner::mpf::field::PersonEstimate;
use planner::mpf::sensing::SensingModel;
use planner::world::World;

use super::executor::Executor;
use super::inputs::InputSlots;
use super::loop_stats::latency_histogram;
use super::worker::{PlanRequest, PlanService, ReplanReason, MAX_EXCLUDED};
use crate::platform::os;
use crate::poses;

/// True when `new` differs from `old` by an object that appeared, vanished, moved farther
/// than `threshold` metres or changed its relation (a bottle handed from the robot to a
/// person, from one table to another). Does not allocate.
pub fn world_changed(old: &[ObjectWire], new: &[ObjectWire], threshold: f64) -> bool {
    if old.len() != new.len() {
        return true;
    }
    new.iter()
        .any(|object| match old.iter().find(|o| o.id == object.id) {
            None => true,
            Some(before) => {
                let (dx, dy) = (object.pose[0] - before.pose[0], object.pose[1] - before.pose[1]);
                dx.hypot(dy) > threshold
                    || object.relation != before.relation
                    || object.relation_target != before.relation_target
                    || object.shape_kind != before.shape_kind
            }
        })
}

/// An approach task's planner (§4.6) and its figures.
pub struct ApproachTask {
    /// The potential field, its minimum and the path search.
    pub planner: ApproachPlanner,
    /// The task's voice importance w_S (Table 4.2).
    pub voice_importance: f64,
    estimates: [PersonEstimate; MAX_TRACKS],
    /// Time of each field update and path search, nanoseconds.
    pub field_ticks: hdrhistogram::Histogram<u64>,
    /// Planning ticks whose field or path could not be made.
    pub failures: u64,
}

/// What the planning stage keeps from tick to tick.
pub struct Planning {
    /// True while a task runs (planning ticks do nothing without one).
    active: bool,
    /// The running task as requested; `None` for the scenario's own task.
    task: Option<TaskRequest>,
    approach: Option<ApproachTask>,
    objects_planned: Box<ObjectsFrame>,
    requested_first: bool,
    next_request_id: u64,
    object_moved: f64,
    /// A viewer's copy of the approach field ([`super::field_tap`]).
    field_tap: Option<super::field_tap::FieldTap>,
}

impl Planning {
    /// No task yet: planning ticks do nothing until [`Planning::start`].
    pub fn new(object_moved: f64) -> Self {
        Self {
            active: false,
            task: None,
            approach: None,
            objects_planned: Box::new(ObjectsFrame::default()),
            requested_first: false,
            next_request_id: 1,
            object_moved,
            field_tap: None,
        }
    }

    /// Copies the approach field into `tap` after each update (at the tap's rate).
    pub fn set_field_tap(&mut self, tap: super::field_tap::FieldTap) {
        self.field_tap = Some(tap);
    }

    /// Starts planning for the task of `world` (`request`: as it arrived on `task/request`;
    /// `None`: the scenario's own task). An approach task starts the executor in approach mode
    /// (a field that cannot be made is reported, and the task is not started: false); any
    /// other waits for its first plan from the worker, asked for at the next planning tick.
    /// Plans for older requests are ignored from now on.
    pub fn start(&mut self, world: &World, request: Option<TaskRequest>, executor: &mut Executor) -> bool {
        self.stop();
        self.approach = None;
        executor.ignore_responses_before(self.next_request_id);
        if let Some(task) = world.task.approach.as_ref() {
            match ApproachPlanner::for_world(
                world,
                &world.initial_state(),
                ApproachParams::default(),
                SensingModel::default(),
            ) {
                Ok(planner) => {
                    executor.start_approach(world);
                    self.approach = Some(ApproachTask {
                        planner,
                        voice_importance: task.voice_importance,
                        estimates: [PersonEstimate {
                            pose_map_person: planner::geometry::Pose::new(0.0, 0.0, 0.0),
                            reliability: 0.0,
                        }; MAX_TRACKS],
                        field_ticks: latency_histogram(),
                        failures: 0,
                    });
                }
                Err(error) => {
                    tracing::warn!("approach planner: {error}");
                    return false;
                }
            }
        } else {
            executor.start_task();
        }
        self.active = true;
        self.task = request;
        true
    }

    /// Stops planning: no task runs.
    pub fn stop(&mut self) {
        self.active = false;
        self.task = None;
        // The approach task's figures stay for the report until the next task starts.
        self.requested_first = false;
    }

    /// The id the next plan request gets.
    pub fn next_request_id(&self) -> u64 {
        self.next_request_id
    }

    /// The approach task, if the task is one.
    pub fn approach(&self) -> Option<&ApproachTask> {
        self.approach.as_ref()
    }

    /// The planning tick at `wake`: re-plans the approach path, or asks the worker for a plan
    /// when the world changed (or for the first one).
    pub fn tick(
        &mut self,
        wake: u64,
        inputs: &InputSlots,
        tracker: &PersonTracker,
        executor: &mut Executor,
        planner: &mut impl PlanService,
    ) {
        let Some((pose, _)) = inputs.pose else {
            return;
        };
        if !self.active {
            return;
        }
        if let Some(task) = self.approach.as_mut() {
            let started = os::monotonic_ns();
            let count = tracker.estimates(wake, &mut task.estimates);
            match task.planner.plan(
                &task.estimates[..count],
                task.voice_importance,
                poses::point(pose.position),
            ) {
                Ok(plan) => {
                    let recognised = plan.kind == DestinationKind::FieldMinimum;
                    executor.update_approach(task.planner.path(), recognised, wake);
                    if let Some(tap) = self.field_tap.as_mut() {
                        tap.offer(wake, task.planner.field());
                    }
                }
                Err(_) => task.failures += 1,
            }
            task.field_ticks
                .saturating_record((os::monotonic_ns() - started).max(1));
        } else if inputs.have_objects {
            let changed = !self.requested_first
                || world_changed(
                    self.objects_planned.validated().unwrap_or(&[]),
                    inputs.objects.validated().unwrap_or(&[]),
                    self.object_moved,
                );
            if changed {
                let reason = if self.requested_first {
                    ReplanReason::WorldChanged
                } else {
                    ReplanReason::Start
                };
                self.request(planner, reason, inputs, executor.failed_labels());
                *self.objects_planned = *inputs.objects;
                self.requested_first = true;
            }
        }
    }

    /// After an action failed or the follower got stuck: a plan without the failed actions;
    /// the executor ignores answers to older requests.
    pub fn request_after_failure(
        &mut self,
        inputs: &InputSlots,
        executor: &mut Executor,
        planner: &mut impl PlanService,
    ) {
        if inputs.pose.is_some() && self.active && self.approach.is_none() {
            executor.ignore_responses_before(self.next_request_id);
            self.request(
                planner,
                ReplanReason::ExecutorFailure,
                inputs,
                executor.failed_labels(),
            );
        }
    }

    /// After a new static map: a plan on it (the worker has the map already), the answers to
    /// older requests ignored. Returns the request's id; `None` when no task plans on the
    /// action graph (no task, an approach task, no pose yet).
    pub fn request_after_map(
        &mut self,
        inputs: &InputSlots,
        executor: &mut Executor,
        planner: &mut impl PlanService,
    ) -> Option<u64> {
        if inputs.pose.is_none() || !self.active || self.approach.is_some() || !self.requested_first {
            return None;
        }
        let id = self.next_request_id;
        executor.ignore_responses_before(id);
        self.request(
            planner,
            ReplanReason::MapChanged,
            inputs,
            executor.failed_labels(),
        );
        Some(id)
    }

    fn request(
        &mut self,
        planner: &mut impl PlanService,
        reason: ReplanReason,
        inputs: &InputSlots,
        excluded: [WireName; MAX_EXCLUDED],
    ) {
        let Some((pose, _)) = inputs.pose else {
            return;
        };
        planner.request(PlanRequest {
            id: self.next_request_id,
            reason,
            objects: *inputs.objects,
            pose_map_robot: poses::planner_pose(pose),
            excluded,
            task: self.task,
        });
        self.next_request_id += 1;
    }
}
