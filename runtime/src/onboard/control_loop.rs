//! [`ControlLoop`]: the tick, its stages in order, and the fixed-rate loop around it.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use controllers::limits::VelocityLimits;
use controllers::math::Pose2;
use controllers::safety::{InputFreshness, StopReason};
use perception_bridge::wire::{silent_input, CmdVel, Header, HriResult, TaskRequest};
use planner::knowledge::Knowledge;
use planner::world::World;

use super::executor::{Executor, ExecutorEvent, ExecutorParams, TickInput};
use super::inputs::{counts_by_name, BaseDriverChange, InputError, InputSlots, InputTopic, LoopInputs};
use super::loop_stats::{summary, LoopStats};
use super::map_update::MapUpdates;
use super::outputs::{LoopOutputs, OutputError};
use super::perception::Perception;
use super::plan_output::PlanOutput;
use super::planning::Planning;
use super::progress::ProgressParams;
use super::report::{log_event, RunReport};
use super::status;
use super::tasks::{self, silent_names, Decision, Progress, RequestCheck, Tasks, MAX_REQUESTS_PER_TICK};
use super::worker::PlanService;
use crate::config::RuntimeConfig;
use crate::platform::clock::Clock;
use crate::platform::os;
use crate::poses;
use crate::transport::IpcError;

/// Why the loop stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum LoopError {
    /// An input could not be read.
    #[error(transparent)]
    Input(#[from] InputError),
    /// A command could not be sent.
    #[error(transparent)]
    Output(#[from] OutputError),
}

/// Why the run report could not be written.
#[derive(Debug, thiserror::Error)]
#[error("writing {}", path.display())]
pub struct ReportError {
    /// The file.
    pub path: PathBuf,
    /// Why.
    pub source: std::io::Error,
}

/// The control loop's state from tick to tick: the latest good value of every input, the
/// tracker, the planning stage, the executor, the statistics. [`ControlLoop::run`] drives it
/// with any clock, inputs, outputs and planner, so the robot and a replay run the same tick
/// code.
pub struct ControlLoop {
    config: RuntimeConfig,
    template: World,
    inputs: InputSlots,
    perception: Perception,
    planning: Planning,
    executor: Executor,
    report: RunReport,
    stats: LoopStats,
    period_ns: u64,
    planning_every: u64,
    start: u64,
    next_status: u64,
    done: bool,
    /// The task failed (the progress check); the run ends like a done one, exit 2.
    failed: bool,
    /// The status of the ended task went out (once, at once; then at 1 Hz as usual).
    ended_status_sent: bool,
    tasks: Tasks,
    /// This tick's task requests (at most [`MAX_REQUESTS_PER_TICK`]), the ids of the flood
    /// beyond them, and the flood's size.
    task_requests: heapless::Vec<TaskRequest, MAX_REQUESTS_PER_TICK>,
    flooded: heapless::Vec<u64, 32>,
    flood_total: u64,
    /// The silent inputs ([`silent_input`] bits), as last reported.
    silent: u8,
    /// This tick's task requests were answered already (the task desk).
    requests_answered: bool,
    /// When this tick's work began, on the monotonic clock (the frame age's second half).
    tick_started_ns: u64,
    /// Static-map updates from `map`.
    maps: MapUpdates,
    /// `runtime/plan`, preallocated.
    plan: PlanOutput,
    /// The executor's age limits, to count which input was stale when it stopped for one.
    freshness: InputFreshness,
}

impl ControlLoop {
    /// Copies the approach task's field into `tap` for a viewer ([`super::field_tap`]).
    pub fn set_field_tap(&mut self, tap: super::field_tap::FieldTap) {
        self.planning.set_field_tap(tap);
    }

    /// A loop for `config` and the scenario `template`, starting at `start_ns` on its clock.
    pub fn new(config: &RuntimeConfig, template: &World, knowledge: Arc<Knowledge>, start_ns: u64) -> Self {
        let limits = VelocityLimits {
            max_vx: config.limits.max_vx,
            max_wz: config.limits.max_wz,
            max_dt: 1.0 / config.control.rate_hz,
            ..VelocityLimits::default()
        };
        let mut params = ExecutorParams::for_robot(template.robot.radius(), limits);
        let freshness = InputFreshness {
            max_scan_age: config.timeouts.scan,
            max_pose_age: config.timeouts.pose,
        };
        params.freshness = freshness;
        params.hri_timeout = config.timeouts.hri;
        params.progress = ProgressParams {
            progress_timeout: config.task.progress_timeout,
            max_replans: config.task.max_replans,
            task_timeout: config.task.timeout,
        };
        let mut executor = Executor::new(knowledge, params);
        executor.set_next_request_id(start_ns);
        let mut planning = Planning::new(config.replan.object_moved);
        let mut tasks = Tasks::new();
        if config.task.from_scenario && !template.task.is_empty() {
            // The scenario's task is task 0. Approach tasks have no action graph: the potential
            // field plans the path each planning tick from the people as recognised now.
            let first_plan = planning.next_request_id();
            if planning.start(template, None, &mut executor) {
                tasks.start(start_ns, 0, tasks::scenario_kind(&template.task), first_plan);
            }
        } else {
            let _ = executor.reset(start_ns);
        }
        let period_ns = (1e9 / config.control.rate_hz) as u64;
        let planning_every = (config.control.rate_hz / config.control.planning_rate_hz)
            .round()
            .max(1.0) as u64;
        tracing::info!(
            "{} at {} Hz (planning {} Hz), robot {:?}, {}",
            template.name,
            config.control.rate_hz,
            config.control.planning_rate_hz,
            config.robot,
            if tasks.current_id().is_some() {
                "the scenario's task"
            } else {
                "waiting for tasks on task/request"
            }
        );
        Self {
            config: config.clone(),
            template: template.clone(),
            inputs: InputSlots::with_laser_mount(config.frames.laser_mount_pose()),
            perception: Perception::with_camera(template, config.frames.camera_mount_pose()),
            planning,
            executor,
            report: RunReport::default(),
            stats: LoopStats::new(),
            period_ns,
            planning_every,
            start: start_ns,
            next_status: start_ns,
            done: false,
            failed: false,
            ended_status_sent: false,
            tasks,
            task_requests: heapless::Vec::new(),
            flooded: heapless::Vec::new(),
            flood_total: 0,
            silent: 0,
            requests_answered: false,
            tick_started_ns: 0,
            maps: MapUpdates::default(),
            plan: PlanOutput::new(),
            freshness,
        }
    }

    /// The id the next HRI request gets (a replay takes the recording's).
    pub fn set_next_request_id(&mut self, id: u64) {
        self.executor.set_next_request_id(id);
    }

    /// The loop statistics so far.
    pub fn stats(&self) -> &LoopStats {
        &self.stats
    }

    /// True once the task was done.
    pub fn done(&self) -> bool {
        self.done
    }

    /// Task requests counted by outcome.
    pub fn task_counts(&self) -> tasks::TaskCounts {
        self.tasks.counts
    }

    /// Adds the requests the task desk refused (they never reached the loop) to the counts.
    pub fn add_refused(&mut self, refused: tasks::TaskCounts) {
        let counts = &mut self.tasks.counts;
        counts.received += refused.received;
        counts.rejected += refused.rejected;
        counts.malformed += refused.malformed;
        counts.flooded += refused.flooded;
    }

    /// The run report so far (`done`, `rejected` and `loop_stats` are filled in by
    /// [`ControlLoop::finish`]).
    pub fn report(&self) -> &RunReport {
        &self.report
    }

    /// Ticks until the task is done (with `exit_when_done`), SIGINT / SIGTERM, or the end of
    /// the inputs; then commands a stop.
    pub fn run(
        &mut self,
        clock: &mut impl Clock,
        inputs: &mut impl LoopInputs,
        outputs: &mut impl LoopOutputs,
        planner: &mut impl PlanService,
    ) -> Result<(), LoopError> {
        let result = self.run_ticks(clock, inputs, outputs, planner);
        // Leave the base standing, on every way out, errors included.
        let stop = outputs.cmd_vel(CmdVel {
            header: Header {
                stamp_ns: clock.now_ns(),
                seq: 0,
            },
            vx: 0.0,
            wz: 0.0,
        });
        result.and(stop.map_err(LoopError::from))
    }

    fn run_ticks(
        &mut self,
        clock: &mut impl Clock,
        inputs: &mut impl LoopInputs,
        outputs: &mut impl LoopOutputs,
        planner: &mut impl PlanService,
    ) -> Result<(), LoopError> {
        let period_ns = self.period_ns;
        let spin_ns = self.config.control.spin_us * 1000;
        let mut deadline = self.start;
        let mut previous_wake: Option<u64> = None;
        while !os::termination_requested() {
            deadline += period_ns;
            if inputs.wait_for_task(clock, deadline, spin_ns) {
                // Accepted between ticks: taken now, so a preempted task stops now. Once a
                // period at most, so that a flood of good requests cannot busy the loop.
                self.take_tasks_between_ticks(clock.now_ns(), inputs, outputs)?;
                clock.wait_until_ns(deadline, spin_ns);
            }
            let wake = clock.now_ns();
            // The tick's own cost, on the wall clock whatever clock the loop runs on.
            let work_started = os::monotonic_ns();
            self.tick_started_ns = work_started;
            let wake_latency = wake.saturating_sub(deadline);
            if wake_latency >= period_ns {
                // Missed whole periods: skip them, stay on the period grid.
                let skipped = wake_latency / period_ns;
                self.stats.skipped_periods += skipped;
                deadline += skipped * period_ns;
            }
            if !inputs.advance_to(wake)? {
                break;
            }

            let planning_tick = self.tick(wake, inputs, outputs, planner)?;

            let execution = os::monotonic_ns() - work_started;
            let overrun = wake + execution > deadline + period_ns;
            self.stats.record_tick(
                previous_wake.map(|previous| wake - previous),
                wake_latency,
                execution,
                overrun,
                planning_tick,
            );
            previous_wake = Some(wake);

            // An ended task's status goes out at once, then once a second like any other: a
            // runtime in service stays up after its task and must not report every tick.
            let ended = self.done || self.failed;
            if wake >= self.next_status || (ended && !self.ended_status_sent) {
                self.next_status = wake + os::NANOS_PER_SEC;
                self.ended_status_sent = ended;
                // Best effort: a status report that cannot be sent must not end the loop.
                if let Err(error) = self.publish_status(wake, outputs) {
                    tracing::warn!("status not published: {error}");
                }
            }
            if (self.done || self.failed) && self.config.exit_when_done {
                break;
            }
        }
        Ok(())
    }

    /// One tick at `wake`: inputs, perception, planning (on a planning tick), execution.
    /// Returns whether it was a planning tick.
    fn tick(
        &mut self,
        wake: u64,
        inputs: &mut impl LoopInputs,
        outputs: &mut impl LoopOutputs,
        planner: &mut impl PlanService,
    ) -> Result<bool, LoopError> {
        let hri_result = self.take_inputs(wake, inputs)?;
        self.take_map(inputs, planner);
        self.observe_silence(wake);
        inputs.set_silent(self.silent);
        self.requests_answered = inputs.task_requests_answered();
        self.take_tasks(wake, outputs)?;
        let planning_tick = self.stats.ticks.is_multiple_of(self.planning_every);
        if planning_tick {
            let pose = self.inputs.pose.map(|(pose, _)| pose);
            if let Some(gaze) = self.perception.planning_tick(wake, pose) {
                outputs.gaze(gaze)?;
            }
            self.planning.tick(
                wake,
                &self.inputs,
                self.perception.tracker(),
                &mut self.executor,
                planner,
            );
        }
        self.execute(wake, hri_result, outputs, planner)?;
        let robot = self.inputs.pose.map(|(pose, _)| pose.position);
        if let Some(plan) = self
            .plan
            .due(wake, self.tasks.current_id(), &self.executor, robot)
        {
            outputs.plan(plan)?;
        }
        let progress = Progress {
            step: self.executor.current_step(),
            remaining_cost: self.executor.remaining_cost(),
            strategy: self.executor.strategy(),
        };
        self.tasks
            .flush(wake, progress, |status| outputs.task_status(status))?;
        Ok(planning_tick)
    }

    /// Between two ticks: the requests the task desk accepted, taken as at a tick; when one
    /// preempts or cancels the running task, the base is commanded to stop at once (the next
    /// tick commands zero too until a plan for the new task is adopted).
    fn take_tasks_between_ticks(
        &mut self,
        now: u64,
        inputs: &mut impl LoopInputs,
        outputs: &mut impl LoopOutputs,
    ) -> Result<(), LoopError> {
        self.requests_answered = inputs.task_requests_answered();
        self.drain_task_requests(inputs).map_err(InputError::from)?;
        if self.take_tasks(now, outputs)? {
            outputs.cmd_vel(CmdVel {
                header: Header {
                    stamp_ns: now,
                    seq: 0,
                },
                vx: 0.0,
                wz: 0.0,
            })?;
            self.tasks.counts.between_ticks += 1;
        }
        let progress = Progress {
            step: self.executor.current_step(),
            remaining_cost: self.executor.remaining_cost(),
            strategy: self.executor.strategy(),
        };
        self.tasks
            .flush(now, progress, |status| outputs.task_status(status))?;
        Ok(())
    }

    /// The inputs silent for `timeouts.silence` at `wake`: reported once when that changes,
    /// shown in `runtime/status`, and no task starts while any is.
    fn observe_silence(&mut self, wake: u64) {
        let limit = (self.config.timeouts.silence * 1e9) as u64;
        let silent_since = |stamp: Option<u64>| match stamp {
            Some(stamp) => wake.saturating_sub(stamp) > limit,
            None => wake.saturating_sub(self.start) > limit,
        };
        let (_, scan_stamp) = self.inputs.laser_scan();
        let mut silent = 0;
        if silent_since(self.inputs.scan_valid.then_some(scan_stamp)) {
            silent |= silent_input::SCAN;
        }
        if silent_since(self.inputs.pose.map(|(_, stamp)| stamp)) {
            silent |= silent_input::POSE;
        }
        if silent_since(self.inputs.odom_stamp()) {
            silent |= silent_input::ODOM;
        }
        if silent != self.silent {
            let mut text = String::new();
            silent_names(silent, &mut text);
            let mut back = String::new();
            silent_names(self.silent & !silent, &mut back);
            if !text.is_empty() {
                tracing::warn!(
                    "silent: {text} (nothing for {} s; no task starts)",
                    self.config.timeouts.silence
                );
            }
            if !back.is_empty() {
                tracing::info!("arriving again: {back}");
            }
            self.silent = silent;
        }
    }

    /// Stage 1 for tasks: this tick's requests checked; a good one preempts the running task
    /// (a running HRI action is cancelled) and starts, a cancel ends it.
    /// Returns whether the running task ended (preempted, cancelled) or a new one started.
    fn take_tasks(&mut self, wake: u64, outputs: &mut impl LoopOutputs) -> Result<bool, OutputError> {
        if self.task_requests.is_empty() && self.flood_total == 0 {
            return Ok(false);
        }
        let mut silent = String::new();
        silent_names(
            self.silent & (silent_input::SCAN | silent_input::POSE),
            &mut silent,
        );
        let objects = self
            .inputs
            .have_objects
            .then(|| self.inputs.objects.validated().ok())
            .flatten();
        let check = RequestCheck {
            template: &self.template,
            objects,
            silent: (!silent.is_empty()).then_some(silent.as_str()),
        };
        let requests = std::mem::take(&mut self.task_requests);
        let decision = self.tasks.take(
            wake,
            &requests,
            &self.flooded,
            self.flood_total,
            &check,
            self.requests_answered,
        );
        self.flooded.clear();
        self.flood_total = 0;
        let Some((request, decision)) = decision else {
            return Ok(false);
        };
        if let Some(cancel) = self.executor.reset(wake) {
            tracing::info!("cancelling the running action (request {})", cancel.request_id);
            outputs.hri_request(cancel)?;
        }
        self.planning.stop();
        self.done = false;
        self.failed = false;
        self.ended_status_sent = false;
        match decision {
            Decision::Cancel => {
                tracing::info!("task {:?} cancelled", self.tasks.current_id());
                self.tasks.cancel(wake, request.id);
            }
            Decision::Start(world) => {
                let first_plan = self.planning.next_request_id();
                if self.planning.start(&world, Some(request), &mut self.executor) {
                    let heading = (request.kind == perception_bridge::wire::task_kind::GOTO
                        && request.has_yaw == 1)
                        .then_some((request.goal[2], request.yaw_tolerance));
                    self.executor.set_final_heading(heading);
                    tracing::info!(
                        "task {} ({}) started",
                        request.id,
                        perception_bridge::wire::task_kind::name(request.kind)
                    );
                    self.tasks.start(wake, request.id, request.kind, first_plan);
                } else {
                    self.tasks.start(wake, request.id, request.kind, first_plan);
                    self.tasks.failed(wake, "the approach field could not be made");
                }
            }
        }
        Ok(true)
    }

    /// Stage 1 for the static map ([`super::map_update`]): a new grid, converted off the loop,
    /// replaces the template's and the worker's (an `Arc` moved, no cells copied), and the
    /// running task re-plans on it.
    fn take_map(&mut self, inputs: &mut impl LoopInputs, planner: &mut impl PlanService) {
        let Some(update) = self.maps.take(|| inputs.take_map()) else {
            return;
        };
        self.template.set_static_map(update.grid.clone());
        planner.set_static_map(update.grid.clone());
        inputs.set_static_map(&update.grid);
        if let Some(plan_id) = self
            .planning
            .request_after_map(&self.inputs, &mut self.executor, planner)
        {
            self.maps.awaiting_plan(plan_id, &update);
        }
    }

    /// Ends the running task after its first plan reached nothing: the robot stands.
    fn reject_running(&mut self, wake: u64, outputs: &mut impl LoopOutputs) -> Result<(), OutputError> {
        if let Some(cancel) = self.executor.reset(wake) {
            outputs.hri_request(cancel)?;
        }
        self.planning.stop();
        Ok(())
    }

    /// Stages 1–2: every input drained and checked, person frames into the tracker, the base
    /// driver's presence. Returns the result of the HRI request awaited, if it came.
    fn take_inputs(
        &mut self,
        wake: u64,
        inputs: &mut impl LoopInputs,
    ) -> Result<Option<HriResult>, InputError> {
        if let Some(change) = self.inputs.drain_state(inputs, wake)? {
            self.on_base_driver(change);
        }
        let viewpoint = self
            .inputs
            .pose
            .map_or(self.template.robot.pose.position, |(pose, _)| {
                // People are seen from the camera, where it sits on the base.
                let camera = super::perception::camera_pose(pose, self.config.frames.camera_mount_pose());
                poses::point(camera.position)
            });
        self.perception.drain_persons(
            inputs,
            wake,
            viewpoint,
            &mut self.inputs.rejected[InputTopic::Persons as usize],
            &mut self.inputs.future_stamped[InputTopic::Persons as usize],
        )?;
        let hri_result = self
            .inputs
            .drain_hri_result(inputs, self.executor.awaited_request_id())?;
        self.drain_task_requests(inputs)?;
        let odom_timeout_ns = (self.config.timeouts.odom * 1e9) as u64;
        if let Some(change) = self.inputs.base_presence(wake, odom_timeout_ns) {
            self.on_base_driver(change);
        }
        Ok(hri_result)
    }

    /// The waiting task requests into this tick's list; beyond [`MAX_REQUESTS_PER_TICK`] they
    /// are a flood.
    fn drain_task_requests(&mut self, inputs: &mut impl LoopInputs) -> Result<(), IpcError> {
        let (requests, flooded, flood_total) =
            (&mut self.task_requests, &mut self.flooded, &mut self.flood_total);
        inputs.drain_task_requests(&mut |request: &TaskRequest| {
            if let Err(request) = requests.push(*request) {
                *flood_total += 1;
                let _ = flooded.push(request.id);
            }
        })?;
        Ok(())
    }

    fn on_base_driver(&mut self, change: BaseDriverChange) {
        match change {
            BaseDriverChange::Present => tracing::info!("base driver present"),
            BaseDriverChange::Missing => {
                tracing::warn!(
                    "base driver missing: no odometry for {} s",
                    self.config.timeouts.odom
                );
                self.report.base_driver_losses += 1;
            }
            BaseDriverChange::Restarted => {
                tracing::warn!("base driver restarted (odometry sequence reset)");
                self.report.base_driver_losses += 1;
            }
        }
    }

    /// Stage 4: a finished plan adopted, one executor step, the command and any HRI request
    /// published, a re-plan asked for after a failure, the events logged.
    fn execute(
        &mut self,
        wake: u64,
        hri_result: Option<HriResult>,
        outputs: &mut impl LoopOutputs,
        planner: &mut impl PlanService,
    ) -> Result<(), OutputError> {
        if let Some(response) = planner.poll() {
            self.report.plans.push(response.planning_ms);
            let cost = response
                .result
                .as_ref()
                .ok()
                .and_then(|r| r.best_plan())
                .map(|p| p.cost);
            let best = match (&response.result, cost) {
                (Err(failure), _) => format!("failed: {failure}"),
                (Ok(_), Some(cost)) => format!("best cost {cost:.2}"),
                (Ok(_), None) => "best cost none".to_string(),
            };
            tracing::info!(
                "plan {} ({:?}) in {:.1} ms, {best}",
                response.id,
                response.reason,
                response.planning_ms,
            );
            let why = match &response.result {
                Err(failure) => failure.to_string(),
                Ok(_) => "no strategy reaches the goal".to_string(),
            };
            if self.tasks.on_plan(wake, response.id, cost.is_some(), &why) {
                tracing::warn!("task rejected: {why}");
                self.reject_running(wake, outputs)?;
            } else if cost.is_none() && self.maps.asked_for(response.id) {
                // The new map leaves no way to the goal (a wall across it, the goal or the
                // robot inside an obstacle beyond the goal tolerance): the task ends, saying so.
                let reason = format!("after the map update: {why}");
                tracing::warn!("task failed {reason}");
                self.failed = true;
                self.tasks.failed(wake, &reason);
                self.reject_running(wake, outputs)?;
            } else {
                let id = response.id;
                if self.executor.adopt(response) {
                    self.maps.plan_adopted(id, wake);
                }
            }
        }
        if self.inputs.have_objects {
            // The semantic map confirms actions' effects and the goal scene.
            self.executor.perceive(&self.inputs.objects);
        }
        let (pose, pose_stamp) = self.inputs.pose.unwrap_or((Pose2::new(0.0, 0.0, 0.0), 0));
        let (scan, scan_stamp) = self.inputs.laser_scan();
        let output = self.executor.tick(&TickInput {
            now_ns: wake,
            pose_map_robot: pose,
            pose_stamp_ns: pose_stamp,
            scan,
            scan_stamp_ns: scan_stamp,
            hri_result,
        });
        if matches!(output.stop, Some(StopReason::Stale(_))) {
            // The executor wanted to drive and could not: which inputs were too old.
            self.inputs.count_stale(wake, &self.freshness);
        }
        outputs.cmd_vel(CmdVel {
            header: Header {
                stamp_ns: wake,
                seq: 0,
            },
            vx: output.command.vx,
            wz: output.command.wz,
        })?;
        // Every tick, at trace level only (`RUST_LOG=runtime=trace`): what was commanded and
        // why a stop, if one. Off, it costs a relaxed load of the callsite's interest.
        tracing::trace!(
            vx = output.command.vx,
            wz = output.command.wz,
            stop = ?output.stop,
            "command"
        );
        if self.inputs.scan_valid {
            // The scan's age at the tick, in the clock's time base, plus the tick's work up to
            // this publish on the monotonic clock: right on the robot and in a replay alike.
            let worked = os::monotonic_ns().saturating_sub(self.tick_started_ns);
            self.stats
                .record_frame_age(wake.saturating_sub(scan_stamp) + worked);
        }
        if let Some(cancel) = output.cancel {
            outputs.hri_request(cancel)?;
        }
        if let Some(request) = output.request {
            outputs.hri_request(request)?;
        }
        if output.replan {
            self.planning
                .request_after_failure(&self.inputs, &mut self.executor, planner);
        }
        let time = (wake - self.start) as f64 * 1e-9;
        let position = self
            .inputs
            .pose
            .map(|(pose, _)| [pose.position.x, pose.position.y]);
        for event in output.events() {
            log_event(event, &self.executor, time, position, &mut self.report);
            match event {
                ExecutorEvent::Done => {
                    self.done = true;
                    self.tasks.succeeded(wake);
                    self.planning.stop();
                }
                ExecutorEvent::Failed(failure) => {
                    self.failed = true;
                    self.tasks.failed(wake, failure.reason());
                    self.planning.stop();
                }
                _ => {}
            }
        }
        Ok(())
    }

    /// `runtime/status` and one log line.
    fn publish_status(&mut self, wake: u64, outputs: &mut impl LoopOutputs) -> Result<(), OutputError> {
        let tracker = self.perception.tracker();
        let mut frame = status::runtime_status(
            wake,
            &self.stats,
            &self.inputs.rejected,
            &self.executor,
            self.report.plans.len() as u64,
            tracker,
            self.silent,
        );
        frame.frames = self.config.frames.wire_names();
        outputs.status(frame)?;
        status::log_line(
            (wake - self.start) as f64 * 1e-9,
            wake,
            &self.stats,
            &self.inputs,
            self.planning.approach(),
            tracker,
        );
        Ok(())
    }

    /// Ends the run: logs the statistics, writes the report to `report_path` if given, and
    /// returns whether the task was done.
    pub fn finish(mut self, report_path: Option<&Path>) -> Result<bool, ReportError> {
        self.report.done = self.done;
        self.report.rejected = self.inputs.rejected;
        self.report.final_pose = self.inputs.pose.map(|(pose, _)| poses::array(pose));
        let end = self.inputs.pose.map_or(0, |(_, stamp)| stamp);
        self.report.reliabilities = self
            .perception
            .tracker()
            .tracks()
            .map(|track| track.reliability_at(end))
            .collect();
        if let Some(task) = self.planning.approach() {
            let field = summary(&task.field_ticks);
            self.report.field_tick_us =
                Some([field.p50_ns, field.p99_ns, field.max_ns].map(|ns| ns as f64 * 1e-3));
        }
        self.report.loop_stats = self.stats.numbers();
        self.report.loop_stats_line = self.stats.log_line();
        self.report.rejected_by_topic = super::inputs::InputTopic::NAMES
            .into_iter()
            .zip(self.inputs.rejected)
            .collect();
        self.report.stale_by_topic = Some(counts_by_name(&InputTopic::AGE_LIMITED, &self.inputs.stale));
        self.report.future_stamped_by_topic = Some(counts_by_name(
            &InputTopic::STAMP_CHECKED,
            &self.inputs.future_stamped,
        ));
        self.report.log_lines_dropped = Some(crate::platform::logging::dropped_lines());
        self.report.tasks = self.tasks.counts;
        self.report.map = self.maps.counts.clone();
        tracing::info!("stopping; {}", self.report.loop_stats_line);
        if let Some(path) = report_path {
            // A report of numbers and strings always serialises.
            let text = serde_json::to_string_pretty(&self.report).unwrap_or_default();
            std::fs::write(path, text).map_err(|source| ReportError {
                path: path.to_owned(),
                source,
            })?;
        }
        Ok(self.done)
    }
}
