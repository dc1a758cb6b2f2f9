//! The executor: runs a plan's steps in order, one control tick at a time.
//!
//! - **Movement** steps go to the fuzzy-potential follower (controllers), behind the input
//!   freshness check and the safety stop; arrival ends the step once the robot stands (the
//!   follower brakes within the acceleration limit first), `Stuck` asks for a re-plan.
//! - **Actions** (speech, push, pick up, place, handover) become one `hri/request`; the step
//!   ends with the matching `hri/result`, or fails after the HRI timeout.
//! - **A failure** (an action failed or timed out) switches at once to the cheapest other
//!   strategy of the current action graph that uses no failed action — the per-strategy plans
//!   are already there — joined from where the robot stands by a straight, collision-free
//!   segment, and asks the worker for a fresh plan without the failed actions. The robot does
//!   not stand idle while the worker re-plans.
//! - **Approach tasks** (§4.6) have no action plan: each planning tick hands the executor the
//!   potential-field A* path to the field's minimum ([`Executor::update_approach`]); the task
//!   is done on arrival at a destination chosen with the people recognised.
//! - **Effects are confirmed by perception** ([`crate::onboard::confirm`]): after an action's
//!   success the robot holds still until the semantic map shows its effect; a map that
//!   contradicts it, or shows nothing within the timeout, fails the action. At the end of a plan
//!   a goal scene's task is done only when the map shows every fact; otherwise it re-plans.
//!   Without any semantic map ([`Executor::perceive`] never called) the result is taken as
//!   the effect and the plan's end as the goal.
//! - **New plans** replace the current one at once, except while an action is running (its
//!   result is awaited first) and except answers to requests older than the last failure.
//!
//! `tick` does not allocate after [`Executor::adopt`]: the follower reuses its path storage,
//! the known-obstacle buffer is preallocated, requests are fixed-size wire types. Adopting a
//! plan and falling back allocate (once per plan, in the loop thread, not per tick).

use std::sync::Arc;

use controllers::follower::{
    FollowerInput, FollowerOutput, FollowerParams, FollowerStatus, FuzzyPotentialFollower,
};
use controllers::limits::{VelocityCommand, VelocityLimiter, VelocityLimits};
use controllers::math::{Pose2, Vec2};
use controllers::safety::{InputFreshness, SafetyStop, SafetyStopParams, StopReason};
use controllers::scan::LaserScan;
use controllers::time::Stamp;
use perception_bridge::wire::{
    outcome, Header, HriRequest, HriResult, ObjectsFrame, WireName, CANCEL_ACTION,
};
use planner::geometry::Point;
use planner::knowledge::Knowledge;
use planner::plan::{PlanStep, PlanningResult};
use planner::world::World;

use crate::onboard::confirm::{self, Confirmation, ExpectedEffects};
use crate::onboard::progress::{ProgressMonitor, ProgressParams, TaskFailure};
use crate::onboard::worker::{PlanResponse, MAX_EXCLUDED};
use crate::poses;

/// What the executor is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExecutorState {
    /// No task: the robot stands ([`Executor::reset`]).
    Idle,
    /// No plan yet.
    WaitingForPlan,
    /// Executing.
    Executing,
    /// Every step done.
    Done,
    /// No strategy reaches the goal now; the executor asks for a new plan every
    /// [`UNREACHABLE_RETRY_S`] until the progress check gives up.
    Unreachable,
    /// The task failed (the progress check, [`crate::onboard::progress`]); final.
    Failed(TaskFailure),
}

/// While no strategy reaches the goal, a new plan is asked for this often, seconds: people
/// and chairs move, and a plan made a moment later may find a way.
pub const UNREACHABLE_RETRY_S: f64 = 2.0;

/// Something worth reporting that happened in a tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ExecutorEvent {
    /// Step `index` of the plan started.
    StepStarted {
        /// Its index.
        index: usize,
    },
    /// An action step ended well.
    ActionSucceeded {
        /// The action's label.
        label: WireName,
        /// Its target.
        target: WireName,
    },
    /// An action failed or timed out; the executor fell back to another strategy if one
    /// without failed actions exists, and a re-plan is needed.
    ActionFailed {
        /// The action's label.
        label: WireName,
        /// Its target.
        target: WireName,
        /// True when the executor switched to another strategy at once.
        fell_back: bool,
        /// True for a timeout rather than a reported failure.
        timed_out: bool,
    },
    /// A movement step arrived at its end.
    Arrived {
        /// Its index.
        index: usize,
    },
    /// The follower is stuck; a re-plan is needed.
    Stuck,
    /// Every step is done.
    Done,
    /// Every step is done but the semantic map does not show the goal scene within the
    /// confirmation timeout; a re-plan is needed.
    GoalNotShown,
    /// The task failed; the robot stands.
    Failed(TaskFailure),
}

/// One tick's inputs.
#[derive(Debug, Clone, Copy)]
pub struct TickInput<'a> {
    /// Now, monotonic nanoseconds.
    pub now_ns: u64,
    /// Latest pose, map frame, and its stamp.
    pub pose_map_robot: Pose2,
    /// Stamp of the pose.
    pub pose_stamp_ns: u64,
    /// Latest scan and its stamp.
    pub scan: LaserScan<'a>,
    /// Stamp of the scan.
    pub scan_stamp_ns: u64,
    /// An HRI result that arrived this tick.
    pub hri_result: Option<HriResult>,
}

/// One tick's outputs.
#[derive(Debug, Clone, PartialEq)]
pub struct TickOutput {
    /// Velocity command for the base.
    pub command: VelocityCommand,
    /// Why the command is a stop, when the safety layer made it one.
    pub stop: Option<StopReason>,
    /// The follower's step, when it ran this tick: its command before the safety stop, its
    /// status, subgoal, heading and membership.
    pub follower: Option<FollowerOutput>,
    /// A request to publish on `hri/request`.
    pub request: Option<HriRequest>,
    /// The cancellation of an action that timed out, to publish on `hri/request` before
    /// `request` (the executive must not go on with it while the robot does something else).
    pub cancel: Option<HriRequest>,
    /// What happened, in order.
    pub events: heapless::Vec<ExecutorEvent, MAX_EVENTS>,
    /// True when the worker should re-plan (after a failure or when stuck).
    pub replan: bool,
}

/// Most events one tick reports. A tick reports at most three (an action's result, the next
/// step started, and arrival or a failure); a fourth would be dropped, never block.
pub const MAX_EVENTS: usize = 4;

impl TickOutput {
    const IDLE: TickOutput = TickOutput {
        command: VelocityCommand::ZERO,
        stop: None,
        follower: None,
        request: None,
        cancel: None,
        events: heapless::Vec::new(),
        replan: false,
    };

    fn push(&mut self, event: ExecutorEvent) {
        // A tick has room for every event it can report (see MAX_EVENTS); the control path
        // never panics on a full list, the event would be the one left out.
        let _ = self.events.push(event);
    }

    /// The events, in order.
    pub fn events(&self) -> impl Iterator<Item = &ExecutorEvent> {
        self.events.iter()
    }
}

#[derive(Debug, Clone)]
struct ActivePlan {
    world: World,
    result: PlanningResult,
    /// The strategy being executed: its changes, described (`chair2 removed`).
    strategy: String,
    steps: Vec<PlanStep>,
    /// The request of each action step (made when the plan is installed, not in a tick).
    requests: Vec<Option<HriRequest>>,
    /// The expected effects of each action step, for the confirmation.
    effects: Vec<Option<ExpectedEffects>>,
    index: usize,
    started: bool,
}

/// The `hri/request` that cancels `request` ([`CANCEL_ACTION`], the same request id).
fn cancellation(request: &HriRequest, now_ns: u64) -> HriRequest {
    HriRequest {
        header: Header {
            stamp_ns: now_ns,
            seq: 0,
        },
        action: WireName::new(CANCEL_ACTION).unwrap_or(WireName::EMPTY),
        ..*request
    }
}

/// A strategy's changes as `astron plan` names them (`chair2 removed, bottle1 on table4`), or
/// `no changes`.
fn describe_changes(changes: &[planner::knowledge::Change], world: &World) -> String {
    if changes.is_empty() {
        return "no changes".to_string();
    }
    changes
        .iter()
        .map(|change| change.describe(world))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The `hri/request` of each action step of `steps` (id and stamp are filled in when sent).
fn action_requests(knowledge: &Knowledge, world: &World, steps: &[PlanStep]) -> Vec<Option<HriRequest>> {
    let name = |text: &str| WireName::new(text).unwrap_or(WireName::EMPTY);
    let mut state = world.initial_state();
    steps
        .iter()
        .map(|step| {
            let PlanStep::Action { instance, at, .. } = step else {
                return None;
            };
            // Each action in the state the previous ones leave.
            let (next, changes) = knowledge.apply(instance, &state);
            state = next;
            let destination = changes
                .iter()
                .find_map(|change| change.placement.related_object());
            Some(HriRequest {
                header: Header::default(),
                request_id: 0,
                action: name(&knowledge.actions[instance.action].label),
                target: name(&world.objects[instance.target].id),
                affected: name(&world.objects[instance.affected].id),
                at: [at.x, at.y],
                destination: destination.map_or(WireName::EMPTY, |o| name(&world.objects[o].id)),
            })
        })
        .collect()
}

#[derive(Debug, Clone, Copy)]
struct Awaiting {
    request: HriRequest,
    deadline_ns: u64,
}

/// The goal scene's check at the end of a plan: the map revision last checked and its answer,
/// and when to give up waiting for the map to show it.
#[derive(Debug, Clone, Copy, Default)]
struct GoalCheck {
    checked: Option<(u64, bool)>,
    deadline_ns: Option<u64>,
}

/// Executor parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExecutorParams {
    /// The follower.
    pub follower: FollowerParams,
    /// The safety stop.
    pub safety: SafetyStopParams,
    /// Input age limits.
    pub freshness: InputFreshness,
    /// HRI timeout, seconds.
    pub hri_timeout: f64,
    /// When a task that makes no progress fails.
    pub progress: ProgressParams,
    /// How long the semantic map may take to show an action's effect or the goal scene,
    /// seconds ([`confirm::CONFIRM_TIMEOUT_S`]).
    pub confirm_timeout: f64,
}

impl ExecutorParams {
    /// Defaults for a robot of `radius` with `limits`, driving every passage the planner plans
    /// through: the follower's passage parameters come from the planner's
    /// [`PASSAGE_CLEARANCE`](planner::movement::PASSAGE_CLEARANCE); the safety stop's zone is the
    /// footprint.
    pub fn for_robot(radius: f64, limits: VelocityLimits) -> Self {
        Self {
            follower: FollowerParams::for_passages(radius, planner::movement::PASSAGE_CLEARANCE),
            safety: SafetyStopParams {
                robot_radius: radius,
                ..SafetyStopParams::default()
            },
            freshness: InputFreshness::default(),
            hri_timeout: 10.0,
            progress: ProgressParams::default(),
            confirm_timeout: confirm::CONFIRM_TIMEOUT_S,
        }
        .with_limits(limits)
    }

    fn with_limits(mut self, limits: VelocityLimits) -> Self {
        self.follower.limits = limits;
        self
    }
}

/// How far short of an action position a stalled robot may stop and still act, metres: an
/// action position is where the action works best (eq. 2.3, §3.3.5), not the only place.
pub const ACTION_POSITION_TOLERANCE: f64 = 0.15;

/// Turn rate per radian of heading error when turning to a task's final heading, 1/s: the
/// limiter caps it at `max_wz`, and 2/s settles a 0.2 rad tolerance without overshoot at the
/// default 3 rad/s² (the rate falls faster than the limit lets it brake only below 0.05 rad).
pub const FINAL_TURN_GAIN: f64 = 2.0;

/// The tightest final-heading tolerance, radians: localization's yaw noise is about this, and
/// a tighter one would turn back and forth for ever.
pub const MIN_HEADING_TOLERANCE: f64 = 0.02;

/// A potential-field destination that moved less than this is the same destination, metres.
pub const APPROACH_DESTINATION_MOVED: f64 = 0.10;

#[derive(Debug, Clone, Copy)]
struct ApproachState {
    destination: Option<Vec2>,
    final_destination: bool,
}

/// Spacing of the map-outline points the follower takes as known obstacles, metres.
const OUTLINE_SPACING: f64 = 0.05;

/// The outline of `world`'s map border, walls and objects, as the follower's known obstacles:
/// the laser sees 270°, and an obstacle just behind the robot would otherwise appear and
/// disappear as it turns.
fn known_outline(world: &World) -> Vec<Vec2> {
    // The perceived world's objects where they stand (a removed one is no obstacle).
    world
        .outline_points(&world.initial_state(), OUTLINE_SPACING)
        .into_iter()
        .map(poses::vec2)
        .collect()
}

/// The length of `path` left from `position`: to the nearest vertex, then along the path.
/// Does not allocate.
fn remaining_length(path: &[Vec2], position: Vec2) -> f64 {
    let nearest =
        (0..path.len()).min_by(|&a, &b| path[a].distance(position).total_cmp(&path[b].distance(position)));
    let Some(nearest) = nearest else {
        return f64::INFINITY;
    };
    let along: f64 = path[nearest..].windows(2).map(|w| w[0].distance(w[1])).sum();
    path[nearest].distance(position) + along
}

/// The movement being followed ([`Executor::followed_path`]).
#[derive(Debug, Clone, Copy)]
pub struct FollowedPath<'a> {
    /// The plan's step (0 in an approach task).
    pub step_index: usize,
    /// Its points.
    pub points: PathPoints<'a>,
}

/// The points of a [`FollowedPath`], map frame.
#[derive(Debug, Clone, Copy)]
pub enum PathPoints<'a> {
    /// The follower's path and the segment of the robot's projection onto it: what is left is
    /// the robot's position, then the points after `segment`.
    Following {
        /// The path, from where the robot was when it was set.
        path: &'a [Vec2],
        /// The segment (`path[segment]` to `path[segment + 1]`) the robot is on.
        segment: usize,
    },
    /// A movement step not started yet: the plan's path, as planned.
    Planned(&'a [Point]),
}

/// Largest number of map-outline points handed to the follower per tick.
const MAX_KNOWN_POINTS: usize = 4096;

/// Runs plans. See the [module documentation](self).
#[derive(Debug)]
pub struct Executor {
    knowledge: Arc<Knowledge>,
    params: ExecutorParams,
    follower: FuzzyPotentialFollower,
    safety: SafetyStop,
    plan: Option<ActivePlan>,
    pending: Option<PlanResponse>,
    state: ExecutorState,
    awaiting: Option<Awaiting>,
    /// A succeeded action whose effect the semantic map has not shown yet.
    confirming: Option<Awaiting>,
    /// The latest semantic map ([`Executor::perceive`]); `None` until one arrives.
    perceived: Option<Box<ObjectsFrame>>,
    goal_check: GoalCheck,
    next_request_id: u64,
    /// Labels of the actions that failed in this run, at most [`MAX_EXCLUDED`].
    failed: heapless::Vec<WireName, MAX_EXCLUDED>,
    /// Plans answering requests older than this are ignored (they may use failed actions).
    min_response_id: u64,
    path: Vec<Vec2>,
    /// Counts the changes of what [`Executor::followed_path`] returns: a plan installed or
    /// fallen back to, a movement step's path handed to the follower, an approach's new path.
    path_revision: u64,
    approach: Option<ApproachState>,
    known_outline: Vec<Vec2>,
    /// The outline points near the robot handed to the follower this tick.
    known_nearby: Box<heapless::Vec<Vec2, MAX_KNOWN_POINTS>>,
    sent: VelocityCommand,
    progress: ProgressMonitor,
    next_retry_ns: u64,
    /// The time of the latest tick (plans are adopted between ticks).
    last_tick_ns: u64,
    /// The heading the task ends with, and its tolerance (a `goto` with a yaw).
    final_heading: Option<(f64, f64)>,
    /// Turns in place to the final heading within the velocity limits.
    turn: VelocityLimiter,
}

impl Executor {
    /// An executor with no plan.
    pub fn new(knowledge: Arc<Knowledge>, params: ExecutorParams) -> Self {
        Self {
            knowledge,
            follower: FuzzyPotentialFollower::new(params.follower),
            safety: SafetyStop::new(params.safety),
            params,
            plan: None,
            pending: None,
            state: ExecutorState::WaitingForPlan,
            awaiting: None,
            confirming: None,
            perceived: None,
            goal_check: GoalCheck::default(),
            next_request_id: 1,
            failed: heapless::Vec::new(),
            min_response_id: 0,
            path: Vec::with_capacity(1024),
            path_revision: 0,
            approach: None,
            known_outline: Vec::new(),
            known_nearby: Box::default(),
            sent: VelocityCommand::ZERO,
            progress: ProgressMonitor::new(params.progress),
            next_retry_ns: 0,
            last_tick_ns: 0,
            final_heading: None,
            turn: VelocityLimiter::new(params.follower.limits),
        }
    }

    /// The state.
    pub fn state(&self) -> ExecutorState {
        self.state
    }

    /// The latest semantic map, for confirming effects and the goal scene. Copies the frame
    /// only when its stamp or revision changed (the first one allocates its buffer).
    pub fn perceive(&mut self, frame: &ObjectsFrame) {
        match self.perceived.as_mut() {
            Some(held) if held.header == frame.header && held.revision == frame.revision => {}
            Some(held) => **held = *frame,
            None => self.perceived = Some(Box::new(*frame)),
        }
    }

    /// Ends whatever the executor was doing (a task preempted or cancelled): no plan, no
    /// approach, no awaited action, no failed labels, a fresh progress check; the robot is
    /// commanded to stand from the next tick. Returns the cancellation of the HRI action that
    /// was running, to publish on `hri/request` ([`CANCEL_ACTION`]), so an arm does not go on
    /// moving while the base leaves. Allocates nothing.
    pub fn reset(&mut self, now_ns: u64) -> Option<HriRequest> {
        let cancel = self
            .awaiting
            .take()
            .map(|awaiting| cancellation(&awaiting.request, now_ns));
        self.plan = None;
        self.pending = None;
        self.approach = None;
        self.confirming = None;
        self.goal_check = GoalCheck::default();
        self.failed.clear();
        self.progress = ProgressMonitor::new(self.params.progress);
        self.next_retry_ns = 0;
        self.final_heading = None;
        self.state = ExecutorState::Idle;
        cancel
    }

    /// The heading (map frame, radians) the task is to end with, within `tolerance`: after
    /// the plan's last step the robot turns in place to it. `None`: any heading.
    /// A tolerance below [`MIN_HEADING_TOLERANCE`] is taken as that.
    pub fn set_final_heading(&mut self, heading: Option<(f64, f64)>) {
        self.final_heading = heading.map(|(yaw, tolerance)| (yaw, tolerance.max(MIN_HEADING_TOLERANCE)));
        self.turn.reset();
    }

    /// Starts a new task that plans through the worker: waits for its first plan.
    pub fn start_task(&mut self) {
        self.state = ExecutorState::WaitingForPlan;
    }

    /// The cost of the plan's steps not yet done (the current one whole), if there is a plan.
    pub fn remaining_cost(&self) -> Option<f64> {
        let plan = self.plan.as_ref()?;
        Some(plan.steps.iter().skip(plan.index).map(PlanStep::cost).sum())
    }

    /// The strategy being executed (`chair2 removed`, `no changes`), if there is a plan.
    pub fn strategy(&self) -> Option<&str> {
        self.plan.as_ref().map(|plan| plan.strategy.as_str())
    }

    /// The id the next HRI request gets. The loop sets it from its start time, so ids are
    /// unique per run (a result the executive still holds for an earlier run's request never
    /// matches), and a replay sets it from the recording, so recorded results answer it.
    pub fn set_next_request_id(&mut self, id: u64) {
        self.next_request_id = id.max(1);
    }

    /// The id of the HRI request whose result is awaited.
    pub fn awaited_request_id(&self) -> Option<u64> {
        self.awaiting.map(|awaiting| awaiting.request.request_id)
    }

    /// Action labels that failed in this run (for the next planning request; the rest of
    /// the array is empty names).
    pub fn failed_labels(&self) -> [WireName; MAX_EXCLUDED] {
        let mut labels = [WireName::EMPTY; MAX_EXCLUDED];
        labels[..self.failed.len()].copy_from_slice(&self.failed);
        labels
    }

    /// Answers older than `id` are ignored.
    pub fn ignore_responses_before(&mut self, id: u64) {
        self.min_response_id = id;
    }

    /// The current step's index and label.
    pub fn current_step(&self) -> Option<(usize, &str)> {
        let plan = self.plan.as_ref()?;
        let step = plan.steps.get(plan.index)?;
        Some((plan.index, self.step_label(step)))
    }

    /// The current movement's destination, map frame.
    pub fn destination(&self) -> Option<[f64; 2]> {
        if let Some(approach) = &self.approach {
            return approach.destination.map(|d| [d.x, d.y]);
        }
        let plan = self.plan.as_ref()?;
        plan.steps[plan.index..].iter().find_map(|step| match step {
            PlanStep::Movement { path, .. } => path.last().map(|p| [p.x, p.y]),
            PlanStep::Action { at, .. } => Some([at.x, at.y]),
        })
    }

    /// The movement being followed now, for `runtime/plan`: in an approach task its path once
    /// the field has a destination (step 0); in a plan, the current step when it is a
    /// movement — the follower's copy with its progress once the step started, the plan's own
    /// path before (a step restarted after `Stuck`, inputs too old to start it). `None` when
    /// not executing or the current step is an action. Does not allocate.
    pub fn followed_path(&self) -> Option<FollowedPath<'_>> {
        if self.state != ExecutorState::Executing {
            return None;
        }
        if let Some(approach) = &self.approach {
            return approach.destination.is_some().then(|| FollowedPath {
                step_index: 0,
                points: PathPoints::Following {
                    path: &self.path,
                    segment: self.follower.projection_segment(),
                },
            });
        }
        let plan = self.plan.as_ref()?;
        let PlanStep::Movement { path, .. } = plan.steps.get(plan.index)? else {
            return None;
        };
        let points = if plan.started {
            PathPoints::Following {
                path: &self.path,
                segment: self.follower.projection_segment(),
            }
        } else {
            PathPoints::Planned(path)
        };
        Some(FollowedPath {
            step_index: plan.index,
            points,
        })
    }

    /// Changes whenever [`Executor::followed_path`] may return another path (see the field).
    pub fn path_revision(&self) -> u64 {
        self.path_revision
    }

    fn step_label<'a>(&'a self, step: &PlanStep) -> &'a str {
        match step {
            PlanStep::Movement { .. } => "movement",
            PlanStep::Action { instance, .. } => &self.knowledge.actions[instance.action].label,
        }
    }

    /// Takes a finished plan: adopted now, or after the running action's result. Returns true
    /// when adopted now.
    pub fn adopt(&mut self, response: PlanResponse) -> bool {
        if response.id < self.min_response_id {
            return false;
        }
        if self.awaiting.is_some() {
            self.pending = Some(response);
            return false;
        }
        self.install(response);
        true
    }

    fn install(&mut self, response: PlanResponse) {
        if matches!(self.state, ExecutorState::Failed(_) | ExecutorState::Idle) {
            return;
        }
        let Ok(result) = response.result else {
            self.state = ExecutorState::Unreachable;
            self.plan = None;
            return;
        };
        let Some(plan) = result.best_plan().cloned() else {
            self.state = ExecutorState::Unreachable;
            self.plan = None;
            return;
        };
        self.known_outline = known_outline(&response.world);
        let requests = action_requests(&self.knowledge, &response.world, &plan.steps);
        let strategy = result
            .best
            .map(|best| describe_changes(&result.strategies[best].changes, &response.world))
            .unwrap_or_default();
        let effects = confirm::expected_effects(&self.knowledge, &response.world, &plan.steps);
        self.confirming = None;
        self.goal_check = GoalCheck::default();
        self.plan = Some(ActivePlan {
            world: response.world,
            result,
            strategy,
            steps: plan.steps,
            requests,
            effects,
            index: 0,
            started: false,
        });
        self.path_revision += 1;
        self.state = ExecutorState::Executing;
    }

    /// One control tick.
    pub fn tick(&mut self, input: &TickInput<'_>) -> TickOutput {
        let mut output = TickOutput::IDLE;
        self.last_tick_ns = input.now_ns;
        if let Some(result) = input.hri_result {
            self.on_result(&result, input.pose_map_robot, &mut output);
        }
        if let Some(awaiting) = self.awaiting {
            if input.now_ns > awaiting.deadline_ns {
                output.cancel = Some(cancellation(&awaiting.request, input.now_ns));
                self.awaiting = None;
                self.fail(&awaiting.request, true, input.pose_map_robot, &mut output);
            }
        }
        self.check_confirmation(input, &mut output);
        if self.awaiting.is_none() {
            if let Some(response) = self.pending.take().filter(|r| r.id >= self.min_response_id) {
                self.install(response);
            }
        }
        if self.check_progress(input.now_ns, &mut output) {
            self.sent = VelocityCommand::ZERO;
            return output;
        }
        if self.state != ExecutorState::Executing {
            self.sent = VelocityCommand::ZERO;
            return output;
        }
        let now = Stamp::from_nanos(input.now_ns);
        if let Err(stale) = self.params.freshness.check(
            now,
            Stamp::from_nanos(input.scan_stamp_ns),
            Stamp::from_nanos(input.pose_stamp_ns),
        ) {
            output.stop = Some(StopReason::Stale(stale));
            self.sent = VelocityCommand::ZERO;
            return output;
        }
        if self.approach.is_some() {
            self.tick_approach(input, now, &mut output);
            self.sent = output.command;
            return output;
        }
        let Some(plan) = self.plan.as_mut() else {
            return output;
        };
        if self.confirming.is_some() {
            // Standing until the map shows the action's effect.
            self.sent = VelocityCommand::ZERO;
            return output;
        }
        if plan.index >= plan.steps.len() {
            if let Some((heading, tolerance)) = self.final_heading {
                let error = controllers::math::wrap_angle(heading - input.pose_map_robot.yaw);
                if error.abs() > tolerance || self.sent != VelocityCommand::ZERO {
                    // Turn in place (proportional, within the turn-rate and acceleration
                    // limits), and stand still before the task ends.
                    let wanted = if error.abs() > tolerance {
                        VelocityCommand::new(0.0, FINAL_TURN_GAIN * error)
                    } else {
                        VelocityCommand::ZERO
                    };
                    output.command = self.turn.limit(wanted, self.sent, now);
                    self.progress.progressed(input.now_ns);
                    self.sent = output.command;
                    return output;
                }
            }
            self.finish_plan(input.now_ns, &mut output);
            return output;
        }
        let first_tick = !plan.started;
        if first_tick {
            plan.started = true;
            output.push(ExecutorEvent::StepStarted { index: plan.index });
        }
        match &plan.steps[plan.index] {
            PlanStep::Movement { path, .. } => {
                if first_tick {
                    self.path.clear();
                    self.path.extend(path.iter().copied().map(poses::vec2));
                    self.path_revision += 1;
                    if self.follower.set_path(&self.path, None).is_err() {
                        // Never skip a movement: the next step may be an action that must run
                        // where this one ends. Hold still and ask for a new plan.
                        plan.started = false;
                        output.replan = true;
                        output.push(ExecutorEvent::Stuck);
                        self.progress.replanned();
                        self.sent = VelocityCommand::ZERO;
                        return output;
                    }
                }
                let Some(status) = self.drive(input, now, &mut output) else {
                    self.sent = output.command;
                    return output;
                };
                let Some(plan) = self.plan.as_mut() else {
                    return output;
                };
                match status {
                    // Arrived, but still braking: the step ends once the robot stands, so the
                    // next step (an action, or the end of the task, whose command is a stop)
                    // never starts at speed nor stops it faster than the acceleration limit.
                    FollowerStatus::Arrived if output.command != VelocityCommand::ZERO => {}
                    FollowerStatus::Arrived => {
                        output.push(ExecutorEvent::Arrived { index: plan.index });
                        plan.index += 1;
                        plan.started = false;
                        self.progress.progressed(input.now_ns);
                    }
                    FollowerStatus::Stuck { .. }
                        if plan
                            .steps
                            .get(plan.index + 1)
                            .is_some_and(|next| matches!(next, PlanStep::Action { .. }))
                            && self.path.last().is_some_and(|end| {
                                end.distance(input.pose_map_robot.position) <= ACTION_POSITION_TOLERANCE
                            }) =>
                    {
                        // Stalled just short of an action position (the safety stop keeps a
                        // margin the position itself may not have): the action works from here.
                        output.command = VelocityCommand::ZERO;
                        output.push(ExecutorEvent::Arrived { index: plan.index });
                        plan.index += 1;
                        plan.started = false;
                        self.progress.progressed(input.now_ns);
                    }
                    FollowerStatus::Stuck { .. } => {
                        output.push(ExecutorEvent::Stuck);
                        output.replan = true;
                        // Start the step again, so a repeated stuck is reported again.
                        plan.started = false;
                        self.progress.replanned();
                    }
                    FollowerStatus::Following => {
                        let remaining = remaining_length(&self.path, input.pose_map_robot.position);
                        self.progress.observe(input.now_ns, remaining);
                    }
                }
            }
            PlanStep::Action { .. } => {
                if first_tick {
                    if let Some(mut request) = plan.requests[plan.index] {
                        request.header = Header {
                            stamp_ns: input.now_ns,
                            seq: 0,
                        };
                        request.request_id = self.next_request_id;
                        self.next_request_id += 1;
                        self.awaiting = Some(Awaiting {
                            request,
                            deadline_ns: input.now_ns + (self.params.hri_timeout * 1e9) as u64,
                        });
                        output.request = Some(request);
                    }
                }
            }
        }
        self.sent = output.command;
        output
    }

    /// The progress check ([`crate::onboard::progress`]) at `now_ns`: true when the task has
    /// just failed or had failed before (the tick then only stands). While nothing reaches
    /// the goal, asks for a new plan every [`UNREACHABLE_RETRY_S`].
    fn check_progress(&mut self, now_ns: u64, output: &mut TickOutput) -> bool {
        match self.state {
            ExecutorState::Failed(_) => return true,
            ExecutorState::Done | ExecutorState::Idle => return false,
            _ => {}
        }
        if self.state != ExecutorState::WaitingForPlan {
            // The task starts with its first plan (or the news that nothing reaches the goal).
            self.progress.start(now_ns);
        }
        if self.awaiting.is_some() {
            // The HRI timeout bounds this wait.
            self.progress.progressed(now_ns);
        }
        let unreachable = self.state == ExecutorState::Unreachable;
        if let Some(failure) = self.progress.check(now_ns, unreachable) {
            self.state = ExecutorState::Failed(failure);
            self.plan = None;
            self.pending = None;
            self.approach = None;
            output.push(ExecutorEvent::Failed(failure));
            return true;
        }
        if unreachable && now_ns >= self.next_retry_ns {
            self.next_retry_ns = now_ns + (UNREACHABLE_RETRY_S * 1e9) as u64;
            output.replan = true;
        }
        false
    }

    /// One follower step along `self.path` behind the safety stop; the follower's status, or
    /// `None` when it could not run (the command is then a stop).
    fn drive(
        &mut self,
        input: &TickInput<'_>,
        now: Stamp,
        output: &mut TickOutput,
    ) -> Option<FollowerStatus> {
        let reach = self.params.follower.clear_distance
            + self.params.follower.robot_radius
            + self.params.follower.obstacle_margin;
        let position = input.pose_map_robot.position;
        self.known_nearby.clear();
        for point in self
            .known_outline
            .iter()
            .filter(|p| p.distance(position) <= reach)
        {
            // The nearest points of a dense map beyond the capacity are left out: the laser
            // still sees them.
            if self.known_nearby.push(*point).is_err() {
                break;
            }
        }
        let follower_input = FollowerInput {
            now,
            pose_map_robot: input.pose_map_robot,
            velocity: self.sent,
            scan: input.scan,
            known_obstacles_map: &self.known_nearby,
        };
        match self.follower.step(&follower_input) {
            Ok(step) => {
                let (command, stop) = self.safety.apply(&input.scan, step.command);
                output.command = command;
                output.stop = stop;
                output.follower = Some(step);
                Some(step.status)
            }
            Err(_) => {
                output.command = VelocityCommand::ZERO;
                None
            }
        }
    }

    /// Switches to approach mode (§4.6) for the map of `world`: no action plan; the path comes
    /// from the potential field each planning tick ([`Executor::update_approach`]).
    pub fn start_approach(&mut self, world: &World) {
        self.known_outline = known_outline(world);
        self.plan = None;
        self.approach = Some(ApproachState {
            destination: None,
            final_destination: false,
        });
        self.state = ExecutorState::Executing;
    }

    /// A new potential-field path (map frame, from the robot to the destination). The follower
    /// takes it when the destination moved more than [`APPROACH_DESTINATION_MOVED`], so small
    /// re-plans do not restart its progress and arrival; does not allocate once the path
    /// buffer has grown.
    ///
    /// `final_destination` is false while nobody is recognised (the destination is the free
    /// place nearest the target table, §4.6.1): arriving there is not the end of the task,
    /// the robot waits for the people to be recognised.
    pub fn update_approach(&mut self, path: &[Point], final_destination: bool, now_ns: u64) {
        let Some(approach) = self.approach.as_mut() else {
            return;
        };
        self.progress.start(now_ns);
        approach.final_destination = final_destination;
        let (Some(first), Some(last)) = (path.first(), path.last()) else {
            return;
        };
        let destination = poses::vec2(*last);
        if approach
            .destination
            .is_some_and(|previous| previous.distance(destination) <= APPROACH_DESTINATION_MOVED)
        {
            return;
        }
        approach.destination = Some(destination);
        self.path.clear();
        self.path.push(poses::vec2(*first));
        self.path.extend(path[1..].iter().copied().map(poses::vec2));
        let _ = self.follower.set_path(&self.path, None);
        self.path_revision += 1;
        if self.state == ExecutorState::Done {
            self.state = ExecutorState::Executing;
        }
    }

    fn tick_approach(&mut self, input: &TickInput<'_>, now: Stamp, output: &mut TickOutput) {
        if self.approach.is_some_and(|a| a.destination.is_none()) {
            return;
        }
        match self.drive(input, now, output) {
            // Done once the robot stands (see the movement steps in `tick`).
            Some(FollowerStatus::Arrived)
                if self.approach.is_some_and(|a| a.final_destination)
                    && output.command == VelocityCommand::ZERO =>
            {
                self.state = ExecutorState::Done;
                output.push(ExecutorEvent::Arrived { index: 0 });
                output.push(ExecutorEvent::Done);
            }
            Some(FollowerStatus::Stuck { .. }) => {
                output.push(ExecutorEvent::Stuck);
                self.progress.replanned();
                // The next potential-field path restarts the follower.
                if let Some(approach) = self.approach.as_mut() {
                    approach.destination = None;
                }
            }
            Some(FollowerStatus::Following) => {
                let remaining = remaining_length(&self.path, input.pose_map_robot.position);
                self.progress.observe(input.now_ns, remaining);
            }
            _ => {}
        }
    }

    fn on_result(&mut self, result: &HriResult, pose: Pose2, output: &mut TickOutput) {
        let Some(awaiting) = self.awaiting else {
            return;
        };
        if result.request_id != awaiting.request.request_id {
            return;
        }
        self.awaiting = None;
        if result.outcome == outcome::SUCCEEDED {
            // A plan parked during the action was made before its effect: the new semantic map
            // the effect brings asks for a fresh one.
            self.pending = None;
            if let Some(plan) = self.plan.as_mut() {
                let expects = plan.effects.get(plan.index).is_some_and(Option::is_some);
                if expects && self.perceived.is_some() {
                    // The step ends when the map shows the effect (`check_confirmation`).
                    self.confirming = Some(Awaiting {
                        request: awaiting.request,
                        deadline_ns: self.last_tick_ns + (self.params.confirm_timeout * 1e9) as u64,
                    });
                } else {
                    plan.index += 1;
                    plan.started = false;
                }
            }
            self.progress.progressed(self.last_tick_ns);
            output.push(ExecutorEvent::ActionSucceeded {
                label: awaiting.request.action,
                target: awaiting.request.target,
            });
        } else {
            self.fail(&awaiting.request, false, pose, output);
        }
    }

    /// A succeeded action's effect against the latest map: confirmed ends the step; a
    /// contradiction or the timeout fails the action (and re-plans).
    fn check_confirmation(&mut self, input: &TickInput<'_>, output: &mut TickOutput) {
        let Some(confirming) = self.confirming else {
            return;
        };
        let (Some(plan), Some(frame)) = (self.plan.as_mut(), self.perceived.as_deref()) else {
            self.confirming = None;
            return;
        };
        let objects = frame.validated().unwrap_or(&[]);
        let verdict = match plan.effects.get(plan.index) {
            Some(Some(effects)) => effects.check(objects),
            _ => Confirmation::Confirmed,
        };
        match verdict {
            Confirmation::Confirmed => {
                self.confirming = None;
                plan.index += 1;
                plan.started = false;
                self.progress.progressed(input.now_ns);
            }
            Confirmation::Pending if input.now_ns <= confirming.deadline_ns => {
                // The HRI timeout's sibling bounds this wait.
                self.progress.progressed(input.now_ns);
            }
            Confirmation::Pending => {
                self.confirming = None;
                self.fail(&confirming.request, true, input.pose_map_robot, output);
            }
            Confirmation::Contradicted { .. } => {
                self.confirming = None;
                self.fail(&confirming.request, false, input.pose_map_robot, output);
            }
        }
    }

    /// Every step of the plan is done: the task is, once the map shows its goal scene (checked
    /// again whenever the map's revision changes); not shown within the confirmation timeout,
    /// it re-plans from the world as perceived.
    fn finish_plan(&mut self, now_ns: u64, output: &mut TickOutput) {
        let Some(plan) = self.plan.as_ref() else {
            return;
        };
        let shown = match self.perceived.as_deref() {
            Some(frame) if !plan.world.task.goal_scene.is_empty() => match self.goal_check.checked {
                Some((revision, shown)) if revision == frame.revision => shown,
                _ => {
                    let shown = confirm::goal_shown(&plan.world, frame.validated().unwrap_or(&[]));
                    self.goal_check.checked = Some((frame.revision, shown));
                    shown
                }
            },
            _ => true,
        };
        if shown {
            self.state = ExecutorState::Done;
            output.push(ExecutorEvent::Done);
            return;
        }
        let deadline = *self
            .goal_check
            .deadline_ns
            .get_or_insert(now_ns + (self.params.confirm_timeout * 1e9) as u64);
        if now_ns > deadline {
            self.goal_check = GoalCheck::default();
            self.state = ExecutorState::WaitingForPlan;
            self.progress.replanned();
            output.replan = true;
            output.push(ExecutorEvent::GoalNotShown);
        }
    }

    fn fail(&mut self, request: &HriRequest, timed_out: bool, pose: Pose2, output: &mut TickOutput) {
        // A plan that waited for this action's result may use the failed action: dropped.
        self.pending = None;
        // Beyond MAX_EXCLUDED different failed labels the rest are not excluded: the worker
        // may plan with them again, and they fail again.
        if !self.failed.contains(&request.action) {
            let _ = self.failed.push(request.action);
        }
        let fell_back = self.fall_back(pose);
        output.push(ExecutorEvent::ActionFailed {
            label: request.action,
            target: request.target,
            fell_back,
            timed_out,
        });
        output.replan = true;
    }

    /// Switches to the cheapest strategy without failed actions, joined from `pose`.
    fn fall_back(&mut self, pose: Pose2) -> bool {
        let failed: Vec<&str> = self
            .failed
            .iter()
            .filter_map(|name| name.validated("failed").ok())
            .collect();
        let Some(plan) = self.plan.as_mut() else {
            return false;
        };
        let knowledge = &self.knowledge;
        let uses_failed = |steps: &[PlanStep]| {
            steps.iter().any(|step| match step {
                PlanStep::Action { instance, .. } => {
                    failed.contains(&knowledge.actions[instance.action].label.as_str())
                }
                PlanStep::Movement { .. } => false,
            })
        };
        let mut candidates: Vec<(f64, &[PlanStep])> = plan
            .result
            .strategies
            .iter()
            .filter_map(|strategy| strategy.plan.as_ref())
            .filter(|candidate| !uses_failed(&candidate.steps))
            .map(|candidate| (candidate.cost, candidate.steps.as_slice()))
            .collect();
        candidates.sort_by(|a, b| a.0.total_cmp(&b.0));
        let collisions = plan.world.collision_world(&plan.world.initial_state());
        let radius = plan.world.robot.radius();
        let here = poses::point(pose.position);
        for (_, steps) in candidates {
            let Some(PlanStep::Movement { path, .. }) = steps.first() else {
                continue;
            };
            // Join the strategy's first movement at its vertex nearest to the robot that a
            // straight segment reaches without collision.
            let mut order: Vec<usize> = (0..path.len()).collect();
            order.sort_by(|&a, &b| (path[a] - here).norm().total_cmp(&(path[b] - here).norm()));
            let Some(join) = order
                .into_iter()
                .find(|&k| collisions.segment_free(&here, &path[k], radius))
            else {
                continue;
            };
            let mut joined = vec![here];
            joined.extend_from_slice(&path[join..]);
            let cost = joined.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
            let mut new_steps = vec![PlanStep::Movement { path: joined, cost }];
            new_steps.extend_from_slice(&steps[1..]);
            plan.requests = action_requests(knowledge, &plan.world, &new_steps);
            plan.effects = confirm::expected_effects(knowledge, &plan.world, &new_steps);
            plan.steps = new_steps;
            plan.index = 0;
            plan.started = false;
            self.path_revision += 1;
            return true;
        }
        // Nothing to fall back to: hold still at the end of the plan until the re-plan.
        plan.index = plan.steps.len();
        plan.started = false;
        self.state = ExecutorState::WaitingForPlan;
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::onboard::worker::{self, PlanRequest, ReplanReason};
    use perception_bridge::convert::objects_frame;
    use perception_bridge::wire::{relation_kind, ObjectsFrame};
    use planner::world::{Placement, WorldState};

    const SECOND: u64 = 1_000_000_000;
    const RANGES: [f32; 8] = [5.0; 8];

    fn mpf46() -> World {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../fixtures/scenarios/mpf-4.6.json");
        planner::scenario::load_scenario(std::path::Path::new(path)).unwrap()
    }

    fn frame(world: &World, state: &WorldState, revision: u64) -> ObjectsFrame {
        objects_frame(world, state, Header::default(), revision).unwrap()
    }

    /// mpf-4.6's best plan from its first action on (the robot stands at it) to its
    /// `actions`-th action, adopted by an executor that has seen the initial semantic map.
    fn executor_at_first_action(actions: usize) -> (Executor, World) {
        let world = mpf46();
        let knowledge = Arc::new(Knowledge::wdag());
        let request = PlanRequest {
            id: 1,
            reason: ReplanReason::Start,
            objects: frame(&world, &world.initial_state(), 1),
            pose_map_robot: world.robot.pose,
            excluded: [WireName::EMPTY; MAX_EXCLUDED],
            task: None,
        };
        let mut response = worker::plan(&world, &knowledge, &request);
        let result = response.result.as_mut().unwrap();
        let plan = result.strategies[result.best.unwrap()].plan.as_mut().unwrap();
        let first = plan
            .steps
            .iter()
            .position(|s| matches!(s, PlanStep::Action { .. }))
            .unwrap();
        // Up to and with the `actions`-th action.
        let mut taken = 0;
        let end = plan.steps[first..]
            .iter()
            .position(|s| {
                taken += usize::from(matches!(s, PlanStep::Action { .. }));
                taken == actions
            })
            .map_or(plan.steps.len(), |k| first + k + 1);
        plan.steps = plan.steps[first..end].to_vec();
        let mut executor = Executor::new(
            knowledge,
            ExecutorParams::for_robot(world.robot.radius(), VelocityLimits::default()),
        );
        executor.perceive(&frame(&world, &world.initial_state(), 1));
        assert!(executor.adopt(response));
        (executor, world)
    }

    fn tick(executor: &mut Executor, now_ns: u64, result: Option<HriResult>) -> TickOutput {
        executor.tick(&TickInput {
            now_ns,
            pose_map_robot: Pose2::new(0.0, 0.0, 0.0),
            pose_stamp_ns: now_ns,
            scan: LaserScan {
                angle_min: -1.0,
                angle_increment: 0.25,
                range_min: 0.05,
                range_max: 10.0,
                ranges: &RANGES,
            },
            scan_stamp_ns: now_ns,
            hri_result: result,
        })
    }

    /// The first action requested and its success reported; returns the time after.
    fn succeed_first_action(executor: &mut Executor) -> u64 {
        let request = tick(executor, SECOND, None)
            .request
            .expect("the action is requested");
        let result = HriResult {
            header: Header::default(),
            request_id: request.request_id,
            outcome: outcome::SUCCEEDED,
            reserved: [0; 7],
        };
        let output = tick(executor, SECOND + 50_000_000, Some(result));
        assert!(output
            .events()
            .any(|e| matches!(e, ExecutorEvent::ActionSucceeded { .. })));
        SECOND + 50_000_000
    }

    /// The state after the first handover: bottle1 held by person1.
    fn handed_over(world: &World) -> WorldState {
        let mut state = world.initial_state();
        state.placements[world.object_index("bottle1").unwrap()] =
            Placement::HeldBy(world.object_index("person1").unwrap());
        state
    }

    #[test]
    fn an_action_step_ends_when_the_semantic_map_shows_its_effect() {
        let (mut executor, world) = executor_at_first_action(2);
        let mut now = succeed_first_action(&mut executor);
        for _ in 0..5 {
            now += 50_000_000;
            let output = tick(&mut executor, now, None);
            assert_eq!(output.command, VelocityCommand::ZERO);
            assert_eq!(
                executor.current_step().unwrap().0,
                0,
                "held until the map shows it"
            );
        }
        executor.perceive(&frame(&world, &handed_over(&world), 2));
        let output = tick(&mut executor, now + 50_000_000, None);
        assert!(output
            .events()
            .any(|e| *e == ExecutorEvent::StepStarted { index: 1 }));
    }

    #[test]
    fn a_contradicting_map_or_none_in_time_fails_the_action() {
        let (mut executor, world) = executor_at_first_action(2);
        let now = succeed_first_action(&mut executor);
        let mut contradicting = frame(&world, &world.initial_state(), 2);
        let bottle = world.object_index("bottle1").unwrap();
        contradicting.objects[bottle].relation = relation_kind::ON;
        contradicting.objects[bottle].relation_target = WireName::new("counter").unwrap();
        executor.perceive(&contradicting);
        let output = tick(&mut executor, now + 50_000_000, None);
        assert!(output.replan);
        assert!(output
            .events()
            .any(|e| matches!(e, ExecutorEvent::ActionFailed { timed_out: false, .. })));

        let (mut executor, _) = executor_at_first_action(2);
        let now = succeed_first_action(&mut executor);
        let late = now + (confirm::CONFIRM_TIMEOUT_S * 1e9) as u64 + 50_000_000;
        let output = tick(&mut executor, late, None);
        assert!(output
            .events()
            .any(|e| matches!(e, ExecutorEvent::ActionFailed { timed_out: true, .. })));
    }

    #[test]
    fn a_goal_scene_is_done_when_perception_shows_every_fact_and_re_plans_when_it_does_not() {
        // One handover of the two: the plan ends, the map does not show person2 holding one.
        let (mut executor, world) = executor_at_first_action(1);
        let mut now = succeed_first_action(&mut executor);
        executor.perceive(&frame(&world, &handed_over(&world), 2));
        for _ in 0..3 {
            now += 50_000_000;
            let output = tick(&mut executor, now, None);
            assert!(!output.events().any(|e| *e == ExecutorEvent::Done));
        }
        let late = now + (confirm::CONFIRM_TIMEOUT_S * 1e9) as u64 + 50_000_000;
        let output = tick(&mut executor, late, None);
        assert!(output.replan);
        assert!(output.events().any(|e| *e == ExecutorEvent::GoalNotShown));

        // Shown: done.
        let (mut executor, world) = executor_at_first_action(1);
        let now = succeed_first_action(&mut executor);
        let mut served = handed_over(&world);
        served.placements[world.object_index("bottle2").unwrap()] =
            Placement::HeldBy(world.object_index("person2").unwrap());
        executor.perceive(&frame(&world, &served, 2));
        let mut done = false;
        for k in 1..4 {
            done |= tick(&mut executor, now + k * 50_000_000, None)
                .events()
                .any(|e| *e == ExecutorEvent::Done);
        }
        assert!(done);
    }
}
