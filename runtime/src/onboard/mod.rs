//! `astron run --config C`: the onboard runtime.
//!
//! One fixed-rate control loop (this thread) and one action-graph worker thread
//! ([`crate::onboard::worker`]). Each control tick:
//!
//! 1. sleeps to the next absolute deadline on the monotonic clock (optionally spinning the
//!    last `spin_us`), and records period, wake latency, overruns and skipped periods;
//! 2. drains the subscribers, newest value wins; a frame with a non-finite or out-of-range
//!    number is rejected, counted per topic, and the last good value kept;
//! 3. on a planning tick (10 Hz): advances the person tracker (reliability decay, eq. 4.2),
//!    publishes the gaze target (eq. 4.13), and compares the semantic map with the one last
//!    planned in: an object that appeared, vanished or moved beyond `replan.object_moved`
//!    sends a new world snapshot to the worker;
//!    For an `approach` task (§4.6) the planning tick instead updates the multimodal potential
//!    field from the tracked people, takes its minimum as the destination and plans the grid
//!    A* path to it, which the executor follows;
//! 4. runs the executor ([`crate::onboard::executor`]) and publishes `base/cmd_vel`;
//! 5. once a second: `runtime/status` and one log line with the loop's histograms.
//!
//! The loop never waits for the worker, never allocates per tick after warm-up (a plan's
//! adoption allocates once), and stops the robot when its pose or scan goes stale. A base
//! driver that stops publishing odometry is reported; the base itself stops on its own
//! watchdog when the runtime dies.
//!
//! The tick is [`ControlLoop`], driven through four interfaces so that the robot and a replay
//! run the same code: a [`Clock`] (time and waiting), [`LoopInputs`], [`LoopOutputs`] and a
//! [`PlanService`]. On the robot they are the monotonic clock, the iceoryx2 subscribers and
//! publishers and the worker thread; `astron run --replay IN.mcap` swaps them for a recording
//! ([`crate::replay`]).

/// The plan executor of the control loop.
pub mod executor;
/// Loop statistics: histograms, overruns.
pub mod loop_stats;
/// The action-graph worker thread.
pub mod worker;

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::Context as _;
use controllers::gaze::{gaze_point, GazeTarget};
use controllers::limits::VelocityLimits;
use controllers::math::{Pose2, Vec2};
use controllers::safety::InputFreshness;
use controllers::scan::LaserScan;
use perception_bridge::convert::person_observation;
use perception_bridge::tracking::{
    ObservationError, PersonObservation, PersonTracker, TrackId, TrackerParams, MAX_TRACKS,
};
use perception_bridge::wire::{
    executor_state, CmdVel, Gaze, Header, HriRequest, HriResult, ObjectWire, ObjectsFrame, Odometry,
    PersonsFrame, PoseFrame, RuntimeStatus, ScanFrame, WireName, MAX_STATUS_PEOPLE,
};
use planner::knowledge::{load_knowledge, Knowledge};
use planner::mpf::approach::{ApproachParams, ApproachPlanner, DestinationKind};
use planner::mpf::field::PersonEstimate;
use planner::mpf::sensing::SensingModel;
use planner::world::{KnowledgeChoice, World};
use serde::Serialize;

use crate::config::RuntimeConfig;
use crate::onboard::executor::{Executor, ExecutorEvent, ExecutorParams, ExecutorState, TickInput};
use crate::onboard::loop_stats::{summary, LoopStats};
use crate::onboard::worker::{PlanRequest, PlanService, ReplanReason, WorkerHandle};
use crate::platform::clock::{Clock, MonotonicClock};
use crate::platform::os;
use crate::transport::{
    CmdVelTopic, GazeTopic, HriRequests, HriResults, IpcError, Objects, Odom, Persons, Ports, Pose,
    Publisher, Scan, Stamped, Status, Subscriber,
};

/// Command-line options of `astron run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// Runtime configuration (TOML, DESIGN.md §4).
    #[arg(long)]
    pub config: PathBuf,
    /// Write what was executed (steps, outcomes, times) as JSON to this file on exit.
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
    /// Replay mode: take the inputs from this recording instead of the topics, and open no
    /// iceoryx2 port ([`crate::replay`]).
    #[arg(long, value_name = "IN.mcap")]
    pub replay: Option<PathBuf>,
    /// Replay mode: write the commands produced (`base/cmd_vel`, `hri/request`, `camera/gaze`)
    /// to this MCAP file.
    #[arg(long, value_name = "OUT.mcap", requires = "replay")]
    pub out_commands: Option<PathBuf>,
    /// Replay mode: `virtual` steps a virtual clock tick by tick without sleeping and plans
    /// in the loop thread (deterministic: the same recording gives the same commands, bit for
    /// bit); `realtime` runs the loop at wall-clock speed with the worker thread, as on the
    /// robot (for latency measurements).
    #[arg(long, value_enum, default_value_t = ReplayPace::Virtual, requires = "replay")]
    pub pace: ReplayPace,
    /// Replay mode: replay the valid prefix of a damaged recording instead of refusing it.
    #[arg(long, requires = "replay")]
    pub salvage: bool,
}

/// How a replay advances time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ReplayPace {
    /// A virtual clock, one control period per tick, no sleeping; planning in the loop thread.
    Virtual,
    /// The recording's time base at wall-clock speed; planning in the worker thread.
    Realtime,
}

/// The knowledge a scenario asks for.
pub fn knowledge_of(world: &World) -> anyhow::Result<Knowledge> {
    Ok(match &world.knowledge {
        KnowledgeChoice::Astron => Knowledge::astron(),
        KnowledgeChoice::Wdag => Knowledge::wdag(),
        KnowledgeChoice::File(path) => load_knowledge(path)?,
    })
}

/// One executed step, for the run report.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ExecutedStep {
    /// Seconds since the loop started.
    pub time: f64,
    /// `movement` or the action's label.
    pub label: String,
    /// The action's target (actions only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub target: Option<String>,
    /// `succeeded`, `failed`, `timed out`, `arrived`.
    pub outcome: String,
}

/// What a run did, written with `--report`.
#[derive(Debug, Clone, Serialize, Default)]
pub struct RunReport {
    /// True when the task was done.
    pub done: bool,
    /// Steps in execution order.
    pub steps: Vec<ExecutedStep>,
    /// Plans received from the worker, with their planning time in milliseconds.
    pub plans: Vec<f64>,
    /// Fallbacks to another strategy after a failure.
    pub fallbacks: u64,
    /// Rejected frames per topic: persons, scan, pose, objects, odom, hri.
    pub rejected: [u64; 6],
    /// Loop statistics at the end.
    pub loop_stats: String,
    /// Times the base driver went missing (no odometry within `timeouts.odom`).
    pub base_driver_losses: u64,
    /// The robot's last pose, map frame: x, y, yaw.
    pub final_pose: Option<[f64; 3]>,
    /// Recognition reliability of each tracked person at the end.
    pub reliabilities: Vec<f64>,
    /// Potential-field planning ticks (approach tasks): p50 / p99 / max, microseconds.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub field_tick_us: Option<[f64; 3]>,
}

const REJECT_PERSONS: usize = 0;
const REJECT_SCAN: usize = 1;
const REJECT_POSE: usize = 2;
const REJECT_OBJECTS: usize = 3;
const REJECT_ODOM: usize = 4;
const REJECT_HRI: usize = 5;

/// True when `new` differs from `old` by an object that appeared, vanished or moved farther
/// than `threshold` metres. Does not allocate.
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
                    || object.shape_kind != before.shape_kind
            }
        })
}

/// Where a tick's inputs come from: the iceoryx2 subscribers on the robot ([`TopicInputs`]),
/// or a recording in replay ([`crate::replay::RecordedInputs`]). Each `drain_*` visits
/// every frame waiting on its topic, oldest first, and returns how many there were.
pub trait LoopInputs {
    /// Makes the frames that arrived by `now_ns` available. False when no frame will ever come
    /// again (the end of a recording), which ends the loop; live topics always say true.
    fn advance_to(&mut self, now_ns: u64) -> anyhow::Result<bool>;
    /// `localization/pose`.
    fn drain_pose(&mut self, visit: &mut dyn FnMut(&PoseFrame)) -> Result<usize, IpcError>;
    /// `perception/scan`.
    fn drain_scan(&mut self, visit: &mut dyn FnMut(&ScanFrame)) -> Result<usize, IpcError>;
    /// `perception/persons`.
    fn drain_persons(&mut self, visit: &mut dyn FnMut(&PersonsFrame)) -> Result<usize, IpcError>;
    /// `perception/objects`.
    fn drain_objects(&mut self, visit: &mut dyn FnMut(&ObjectsFrame)) -> Result<usize, IpcError>;
    /// `base/odom`.
    fn drain_odom(&mut self, visit: &mut dyn FnMut(&Odometry)) -> Result<usize, IpcError>;
    /// `hri/result`.
    fn drain_hri_results(&mut self, visit: &mut dyn FnMut(&HriResult)) -> Result<usize, IpcError>;
}

/// Where a tick's outputs go: the iceoryx2 publishers ([`TopicOutputs`]) or a recording
/// ([`crate::replay::RecordedOutputs`]).
pub trait LoopOutputs {
    /// `base/cmd_vel`.
    fn cmd_vel(&mut self, command: CmdVel) -> anyhow::Result<()>;
    /// `camera/gaze`.
    fn gaze(&mut self, gaze: Gaze) -> anyhow::Result<()>;
    /// `hri/request`.
    fn hri_request(&mut self, request: HriRequest) -> anyhow::Result<()>;
    /// `runtime/status`.
    fn status(&mut self, status: RuntimeStatus) -> anyhow::Result<()>;
}

/// The runtime's subscribers.
pub struct TopicInputs {
    pose: Subscriber<Pose>,
    scan: Subscriber<Scan>,
    persons: Subscriber<Persons>,
    objects: Subscriber<Objects>,
    odom: Subscriber<Odom>,
    results: Subscriber<HriResults>,
}

impl TopicInputs {
    /// Subscribes to every input topic on `ports`.
    pub fn new(ports: &Ports) -> Result<Self, IpcError> {
        Ok(Self {
            pose: ports.subscriber()?,
            scan: ports.subscriber()?,
            persons: ports.subscriber()?,
            objects: ports.subscriber()?,
            odom: ports.subscriber()?,
            results: ports.subscriber()?,
        })
    }
}

impl LoopInputs for TopicInputs {
    fn advance_to(&mut self, _now_ns: u64) -> anyhow::Result<bool> {
        Ok(true)
    }
    fn drain_pose(&mut self, visit: &mut dyn FnMut(&PoseFrame)) -> Result<usize, IpcError> {
        self.pose.drain(visit)
    }
    fn drain_scan(&mut self, visit: &mut dyn FnMut(&ScanFrame)) -> Result<usize, IpcError> {
        self.scan.drain(visit)
    }
    fn drain_persons(&mut self, visit: &mut dyn FnMut(&PersonsFrame)) -> Result<usize, IpcError> {
        self.persons.drain(visit)
    }
    fn drain_objects(&mut self, visit: &mut dyn FnMut(&ObjectsFrame)) -> Result<usize, IpcError> {
        self.objects.drain(visit)
    }
    fn drain_odom(&mut self, visit: &mut dyn FnMut(&Odometry)) -> Result<usize, IpcError> {
        self.odom.drain(visit)
    }
    fn drain_hri_results(&mut self, visit: &mut dyn FnMut(&HriResult)) -> Result<usize, IpcError> {
        self.results.drain(visit)
    }
}

/// The runtime's publishers.
pub struct TopicOutputs {
    cmd: Publisher<CmdVelTopic>,
    gaze: Publisher<GazeTopic>,
    status: Publisher<Status>,
    requests: Publisher<HriRequests>,
}

impl TopicOutputs {
    /// Publishers of every output topic on `ports`.
    pub fn new(ports: &Ports) -> Result<Self, IpcError> {
        Ok(Self {
            cmd: ports.publisher()?,
            gaze: ports.publisher()?,
            status: ports.publisher()?,
            requests: ports.publisher()?,
        })
    }
}

impl LoopOutputs for TopicOutputs {
    fn cmd_vel(&mut self, command: CmdVel) -> anyhow::Result<()> {
        self.cmd.publish(command)?;
        Ok(())
    }
    fn gaze(&mut self, gaze: Gaze) -> anyhow::Result<()> {
        self.gaze.publish(gaze)?;
        Ok(())
    }
    fn hri_request(&mut self, request: HriRequest) -> anyhow::Result<()> {
        self.requests.publish(request)?;
        Ok(())
    }
    fn status(&mut self, status: RuntimeStatus) -> anyhow::Result<()> {
        self.status.publish(status)?;
        Ok(())
    }
}

/// Loads the config, the scenario and its knowledge.
pub fn load(config_path: &Path) -> anyhow::Result<(RuntimeConfig, World, Arc<Knowledge>)> {
    let config = RuntimeConfig::load(config_path)?;
    let template = planner::scenario::load_scenario(&config.scenario)
        .with_context(|| format!("{}: scenario", config_path.display()))?;
    let knowledge = Arc::new(knowledge_of(&template)?);
    Ok((config, template, knowledge))
}

/// Asks for locked memory and SCHED_FIFO as the config says; warns and carries on without.
pub fn apply_realtime_settings(config: &RuntimeConfig) {
    if config.control.lock_memory {
        if let Err(error) = os::lock_memory() {
            eprintln!("runtime: warning: memory not locked ({error}); running without (raise RLIMIT_MEMLOCK or grant CAP_IPC_LOCK)");
        }
    }
    if config.control.realtime_priority > 0 {
        if let Err(error) = os::set_realtime_priority(config.control.realtime_priority) {
            eprintln!(
                "runtime: warning: SCHED_FIFO {} not granted ({error}); running as {} (raise RLIMIT_RTPRIO or grant CAP_SYS_NICE)",
                config.control.realtime_priority,
                os::scheduling_policy()
            );
        }
    }
}

/// Runs the onboard runtime until the task is done (with `exit_when_done`) or SIGINT /
/// SIGTERM; returns whether the task was done. With `--replay`, runs it against a recording
/// instead ([`crate::replay`]).
pub fn run(args: &RunArgs) -> anyhow::Result<bool> {
    if let Some(recording) = &args.replay {
        return crate::replay::run(args, recording);
    }
    let (config, template, knowledge) = load(&args.config)?;
    os::install_termination_handler();
    apply_realtime_settings(&config);

    let ports = Ports::new(&config.robot, "astron-runtime")?;
    if ports.dead_nodes_cleaned() > 0 {
        eprintln!(
            "runtime: removed the resources of {} dead node(s)",
            ports.dead_nodes_cleaned()
        );
    }
    let mut inputs = TopicInputs::new(&ports)?;
    let mut outputs = TopicOutputs::new(&ports)?;
    let mut worker = WorkerHandle::spawn(template.clone(), knowledge.clone())?;
    let mut clock = MonotonicClock;
    let mut control = ControlLoop::new(&config, &template, knowledge, clock.now_ns());
    control.run(&mut clock, &mut inputs, &mut outputs, &mut worker)?;
    control.finish(args.report.as_deref())
}

/// The control loop's state from tick to tick: the latest good value of every input, the
/// tracker, the executor, the statistics. [`ControlLoop::run`] drives it with any clock,
/// inputs, outputs and planner, so the robot and a replay run the same tick code.
pub struct ControlLoop {
    config: RuntimeConfig,
    template: World,
    executor: Executor,
    tracker: PersonTracker,
    // Latest good value of each input, and the raw slots the subscribers copy into.
    pose_raw: PoseFrame,
    scan_raw: Box<ScanFrame>,
    objects_raw: Box<ObjectsFrame>,
    odom_raw: Odometry,
    pose_good: Option<(Pose2, u64)>,
    scan_good: Box<ScanFrame>,
    scan_good_valid: bool,
    objects_good: Box<ObjectsFrame>,
    objects_planned: Box<ObjectsFrame>,
    have_objects: bool,
    odom_stamp: Option<u64>,
    base_present: bool,
    rejected: [u64; 6],
    observations: [PersonObservation; MAX_TRACKS],
    observation_results: [Option<Result<TrackId, ObservationError>>; MAX_TRACKS],
    gaze_targets: [GazeTarget; MAX_TRACKS],
    report: RunReport,
    stats: LoopStats,
    next_request_id: u64,
    requested_first: bool,
    period_ns: u64,
    planning_every: u64,
    start: u64,
    next_status: u64,
    done: bool,
    pending_result: Option<HriResult>,
    /// Approach tasks (§4.6): the potential-field planner and the task's voice importance.
    approach: Option<(ApproachPlanner, f64)>,
    estimates: [PersonEstimate; MAX_TRACKS],
    field_ticks: hdrhistogram::Histogram<u64>,
    approach_failures: u64,
}

impl ControlLoop {
    /// A loop for `config` and the scenario `template`, starting at `start_ns` on its clock.
    pub fn new(config: &RuntimeConfig, template: &World, knowledge: Arc<Knowledge>, start_ns: u64) -> Self {
        let limits = VelocityLimits {
            max_vx: config.limits.max_vx,
            max_wz: config.limits.max_wz,
            max_dt: 1.0 / config.control.rate_hz,
            ..VelocityLimits::default()
        };
        let mut params = ExecutorParams::for_robot(template.robot.radius(), limits);
        params.freshness = InputFreshness {
            max_scan_age: config.timeouts.scan,
            max_pose_age: config.timeouts.pose,
        };
        params.hri_timeout = config.timeouts.hri;
        let mut executor = Executor::new(knowledge, params);
        executor.set_next_request_id(start_ns);
        // Approach tasks: no action graph; the potential field plans the path each planning
        // tick from the people as recognised now. A field that cannot be made is reported and
        // the task is not started.
        let approach = template.task.approach.as_ref().and_then(|task| {
            match ApproachPlanner::for_world(
                template,
                &template.initial_state(),
                ApproachParams::default(),
                SensingModel::default(),
            ) {
                Ok(planner) => {
                    executor.start_approach(template);
                    Some((planner, task.voice_importance))
                }
                Err(error) => {
                    eprintln!("runtime: approach planner: {error}");
                    None
                }
            }
        });
        let tables: Vec<_> = template
            .objects
            .iter()
            .filter(|o| o.label == "table")
            .filter_map(|o| o.shape.map(|shape| (shape, o.pose)))
            .collect();
        let tracker = PersonTracker::new(TrackerParams::default(), &tables);
        let period_ns = (1e9 / config.control.rate_hz) as u64;
        let planning_every = (config.control.rate_hz / config.control.planning_rate_hz)
            .round()
            .max(1.0) as u64;
        eprintln!(
            "runtime: {} at {} Hz (planning {} Hz), robot {:?}",
            template.name, config.control.rate_hz, config.control.planning_rate_hz, config.robot
        );
        Self {
            config: config.clone(),
            template: template.clone(),
            executor,
            tracker,
            pose_raw: PoseFrame::default(),
            scan_raw: Box::new(ScanFrame::default()),
            objects_raw: Box::new(ObjectsFrame::default()),
            odom_raw: Odometry::default(),
            pose_good: None,
            scan_good: Box::new(ScanFrame::default()),
            scan_good_valid: false,
            objects_good: Box::new(ObjectsFrame::default()),
            objects_planned: Box::new(ObjectsFrame::default()),
            have_objects: false,
            odom_stamp: None,
            base_present: false,
            rejected: [0u64; 6],
            observations: [PersonObservation {
                stamp_ns: 0,
                joints: [Default::default(); perception_bridge::tracking::JOINT_COUNT],
            }; MAX_TRACKS],
            observation_results: [None; MAX_TRACKS],
            gaze_targets: [GazeTarget {
                point: Vec2::ZERO,
                reliability: 0.0,
            }; MAX_TRACKS],
            report: RunReport::default(),
            stats: LoopStats::new(),
            next_request_id: 1,
            requested_first: false,
            period_ns,
            planning_every,
            start: start_ns,
            next_status: start_ns,
            done: false,
            pending_result: None,
            approach,
            estimates: [PersonEstimate {
                pose_map_person: planner::geometry::Pose::new(0.0, 0.0, 0.0),
                reliability: 0.0,
            }; MAX_TRACKS],
            field_ticks: hdrhistogram::Histogram::new_with_bounds(1, 10_000_000_000, 3)
                .unwrap_or_else(|_| hdrhistogram::Histogram::new(3).unwrap()),
            approach_failures: 0,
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
    ) -> anyhow::Result<()> {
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
        result.and(stop)
    }

    fn run_ticks(
        &mut self,
        clock: &mut impl Clock,
        inputs: &mut impl LoopInputs,
        outputs: &mut impl LoopOutputs,
        planner: &mut impl PlanService,
    ) -> anyhow::Result<()> {
        let period_ns = self.period_ns;
        let spin_ns = self.config.control.spin_us * 1000;
        let mut deadline = self.start;
        let mut previous_wake: Option<u64> = None;
        while !os::termination_requested() {
            deadline += period_ns;
            clock.wait_until_ns(deadline, spin_ns);
            let wake = clock.now_ns();
            // The tick's own cost, on the wall clock whatever clock the loop runs on.
            let work_started = os::monotonic_ns();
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

            // 5. Status, once a second.
            if wake >= self.next_status || self.done {
                self.next_status = wake + os::NANOS_PER_SEC;
                // Best effort: a status report that cannot be sent must not end the loop.
                if let Err(error) = self.publish_status(wake, outputs) {
                    eprintln!("runtime: status not published: {error:#}");
                }
            }
            if self.done && self.config.exit_when_done {
                break;
            }
        }
        Ok(())
    }

    /// Steps 2–4 of a tick at `wake`: inputs, planning tick, executor, command. Returns whether
    /// it was a planning tick.
    fn tick(
        &mut self,
        wake: u64,
        inputs: &mut impl LoopInputs,
        outputs: &mut impl LoopOutputs,
        planner: &mut impl PlanService,
    ) -> anyhow::Result<bool> {
        // 2. Inputs.
        // Every frame is checked (a bad one is counted even when a newer good one follows);
        // of the good ones the newest stamp wins, whichever publisher sent it.
        if take_newest(
            |visit| inputs.drain_pose(visit),
            &mut self.pose_raw,
            |p| p.validated().is_ok(),
            &mut self.rejected[REJECT_POSE],
            wake,
        )? {
            if let Ok((x, y, yaw)) = self.pose_raw.validated() {
                self.pose_good = Some((Pose2::new(x, y, yaw), self.pose_raw.header.stamp_ns));
            }
        }
        if take_newest(
            |visit| inputs.drain_scan(visit),
            &mut *self.scan_raw,
            // A blind laser (too few returns) would read as free space: refused and counted.
            |s| s.usable().is_ok(),
            &mut self.rejected[REJECT_SCAN],
            wake,
        )? {
            *self.scan_good = *self.scan_raw;
            self.scan_good_valid = true;
        }
        if take_newest(
            |visit| inputs.drain_objects(visit),
            &mut *self.objects_raw,
            |o| o.validated().is_ok(),
            &mut self.rejected[REJECT_OBJECTS],
            wake,
        )? {
            *self.objects_good = *self.objects_raw;
            self.have_objects = true;
        }
        let previous_odom_seq = self.odom_raw.header.seq;
        if take_newest(
            |visit| inputs.drain_odom(visit),
            &mut self.odom_raw,
            |o| o.validated().is_ok(),
            &mut self.rejected[REJECT_ODOM],
            wake,
        )? {
            // A new publisher numbers from 1 again: the driver was restarted, however quickly
            // (faster than the odometry timeout, which then never trips).
            if self.odom_raw.header.seq < previous_odom_seq {
                eprintln!("runtime: base driver restarted (odometry sequence reset)");
                self.report.base_driver_losses += 1;
            }
            self.odom_stamp = Some(wake);
        }
        let viewpoint = self
            .pose_good
            .map_or(self.template.robot.pose.position, |(pose, _)| {
                planner::geometry::Point::new(pose.position.x, pose.position.y)
            });
        let (observations, observation_results, tracker, rejected) = (
            &mut self.observations,
            &mut self.observation_results,
            &mut self.tracker,
            &mut self.rejected,
        );
        inputs.drain_persons(&mut |frame: &PersonsFrame| match frame.validated() {
            Ok(_) if frame.header.stamp_ns > wake + FUTURE_STAMP_TOLERANCE_NS => {
                rejected[REJECT_PERSONS] += 1
            }
            Ok(persons) => {
                let count = persons.len().min(MAX_TRACKS);
                for (slot, person) in observations.iter_mut().zip(persons) {
                    *slot = person_observation(person, frame.header.stamp_ns);
                }
                tracker.observe_frame(
                    &observations[..count],
                    &viewpoint,
                    &mut observation_results[..count],
                );
            }
            Err(_) => rejected[REJECT_PERSONS] += 1,
        })?;
        let (pending_result, rejected) = (&mut self.pending_result, &mut self.rejected);
        // Only the result of the request awaited now: a late one for a request that already
        // timed out must not overwrite it in the same tick.
        let awaited = self.executor.awaited_request_id();
        inputs.drain_hri_results(&mut |result: &HriResult| match result.validate() {
            Ok(()) if Some(result.request_id) == awaited => *pending_result = Some(*result),
            Ok(()) => {}
            Err(_) => rejected[REJECT_HRI] += 1,
        })?;

        let odom_fresh = self
            .odom_stamp
            .is_some_and(|stamp| wake - stamp <= (self.config.timeouts.odom * 1e9) as u64);
        if odom_fresh != self.base_present {
            if odom_fresh {
                eprintln!("runtime: base driver present");
            } else {
                eprintln!(
                    "runtime: base driver missing: no odometry for {} s",
                    self.config.timeouts.odom
                );
                self.report.base_driver_losses += 1;
            }
            self.base_present = odom_fresh;
        }

        // 3. Planning tick.
        let planning_tick = self.stats.ticks.is_multiple_of(self.planning_every);
        if planning_tick {
            self.tracker.advance(wake);
            let mut count = 0;
            for track in self.tracker.tracks() {
                if count < self.gaze_targets.len() {
                    self.gaze_targets[count] = GazeTarget {
                        point: Vec2::new(track.position_map.x, track.position_map.y),
                        reliability: track.reliability_at(wake),
                    };
                    count += 1;
                }
            }
            if let (Some(point), Some((pose, _))) = (gaze_point(&self.gaze_targets[..count]), self.pose_good)
            {
                let local = pose.to_local(point);
                outputs.gaze(Gaze {
                    header: Header {
                        stamp_ns: wake,
                        seq: 0,
                    },
                    pan: local.y.atan2(local.x),
                    point_map: [point.x, point.y],
                })?;
            }
            if let (Some((field, voice_importance)), Some((pose, _))) =
                (self.approach.as_mut(), self.pose_good)
            {
                let started = os::monotonic_ns();
                let count = self.tracker.estimates(wake, &mut self.estimates);
                let robot = planner::geometry::Point::new(pose.position.x, pose.position.y);
                match field.plan(&self.estimates[..count], *voice_importance, robot) {
                    Ok(plan) => {
                        let recognised = plan.kind == DestinationKind::FieldMinimum;
                        self.executor.update_approach(field.path(), recognised);
                    }
                    Err(_) => self.approach_failures += 1,
                }
                self.field_ticks
                    .saturating_record((os::monotonic_ns() - started).max(1));
            } else if let (true, Some((pose, _))) = (self.have_objects, self.pose_good) {
                let changed = !self.requested_first
                    || world_changed(
                        self.objects_planned.validated().unwrap_or(&[]),
                        self.objects_good.validated().unwrap_or(&[]),
                        self.config.replan.object_moved,
                    );
                if changed {
                    let reason = if self.requested_first {
                        ReplanReason::WorldChanged
                    } else {
                        ReplanReason::Start
                    };
                    planner.request(PlanRequest {
                        id: self.next_request_id,
                        reason,
                        objects: *self.objects_good,
                        pose_map_robot: [pose.position.x, pose.position.y, pose.yaw],
                        excluded: self.executor.failed_labels(),
                    });
                    self.next_request_id += 1;
                    *self.objects_planned = *self.objects_good;
                    self.requested_first = true;
                }
            }
        }

        // 4. Executor.
        if let Some(response) = planner.poll() {
            self.report.plans.push(response.planning_ms);
            let cost = response
                .result
                .as_ref()
                .ok()
                .and_then(|r| r.best_plan())
                .map(|p| p.cost);
            eprintln!(
                "runtime: plan {} ({:?}) in {:.1} ms, best cost {}",
                response.id,
                response.reason,
                response.planning_ms,
                cost.map_or("none".to_string(), |c| format!("{c:.2}"))
            );
            self.executor.adopt(response);
        }
        let (pose, pose_stamp) = self.pose_good.unwrap_or((Pose2::new(0.0, 0.0, 0.0), 0));
        let ranges: &[f32] = if self.scan_good_valid {
            &self.scan_good.ranges[..self.scan_good.count as usize]
        } else {
            &[]
        };
        let scan = LaserScan {
            angle_min: f64::from(self.scan_good.angle_min),
            angle_increment: f64::from(self.scan_good.angle_increment),
            range_min: f64::from(self.scan_good.range_min),
            range_max: f64::from(self.scan_good.range_max),
            ranges,
        };
        let output = self.executor.tick(&TickInput {
            now_ns: wake,
            pose_map_robot: pose,
            pose_stamp_ns: pose_stamp,
            scan,
            scan_stamp_ns: if self.scan_good_valid {
                self.scan_good.header.stamp_ns
            } else {
                0
            },
            hri_result: self.pending_result.take(),
        });
        outputs.cmd_vel(CmdVel {
            header: Header {
                stamp_ns: wake,
                seq: 0,
            },
            vx: output.command.vx,
            wz: output.command.wz,
        })?;
        if let Some(request) = output.request {
            outputs.hri_request(request)?;
        }
        if output.replan {
            if let Some((pose, _)) = self.pose_good {
                self.executor.ignore_responses_before(self.next_request_id);
                planner.request(PlanRequest {
                    id: self.next_request_id,
                    reason: ReplanReason::ExecutorFailure,
                    objects: *self.objects_good,
                    pose_map_robot: [pose.position.x, pose.position.y, pose.yaw],
                    excluded: self.executor.failed_labels(),
                });
                self.next_request_id += 1;
            }
        }
        let time = (wake - self.start) as f64 * 1e-9;
        for event in output.events() {
            log_event(event, &self.executor, time, &mut self.report);
            self.done |= *event == ExecutorEvent::Done;
        }
        Ok(planning_tick)
    }

    /// `runtime/status` and one log line.
    fn publish_status(&mut self, wake: u64, outputs: &mut impl LoopOutputs) -> anyhow::Result<()> {
        let stats = &self.stats;
        let executor = &self.executor;
        let mut status = RuntimeStatus {
            header: Header {
                stamp_ns: wake,
                seq: 0,
            },
            ticks: stats.ticks,
            overruns: stats.overruns,
            skipped_periods: stats.skipped_periods,
            period: summary(&stats.period),
            wake_latency: summary(&stats.wake_latency),
            execution: summary(&stats.execution),
            rejected: self.rejected,
            executor_state: match executor.state() {
                ExecutorState::WaitingForPlan => executor_state::WAITING_FOR_PLAN,
                ExecutorState::Executing => executor_state::EXECUTING,
                ExecutorState::Done => executor_state::DONE,
                ExecutorState::Unreachable => executor_state::UNREACHABLE,
            },
            plans_received: self.report.plans.len() as u64,
            destination: executor.destination().unwrap_or([f64::NAN; 2]).map(|v| {
                if v.is_finite() {
                    v
                } else {
                    0.0
                }
            }),
            ..RuntimeStatus::default()
        };
        if let Some((index, label)) = executor.current_step() {
            status.step_index = index as u32;
            status.step_label = WireName::new(label).unwrap_or(WireName::EMPTY);
        }
        for (slot, track) in status.reliabilities.iter_mut().zip(self.tracker.tracks()) {
            *slot = track.reliability_at(wake);
            status.people += 1;
        }
        status.people = status.people.min(MAX_STATUS_PEOPLE as u32);
        outputs.status(status)?;
        let time = (wake - self.start) as f64 * 1e-9;
        let mut stderr = std::io::stderr().lock();
        let _ = write!(
            stderr,
            "runtime: t={time:.1}s {stats} | rejected {:?}",
            self.rejected
        );
        if self.approach.is_some() {
            let field = summary(&self.field_ticks);
            let _ = write!(
                stderr,
                " | field+A* {:.0}/{:.0}/{:.0} µs, {} failed",
                field.p50_ns as f64 * 1e-3,
                field.p99_ns as f64 * 1e-3,
                field.max_ns as f64 * 1e-3,
                self.approach_failures
            );
            for track in self.tracker.tracks() {
                let _ = write!(stderr, " r={:.2}", track.reliability_at(wake));
            }
        }
        let _ = writeln!(stderr);
        Ok(())
    }

    /// Ends the run: logs the statistics, writes the report to `report_path` if given, and
    /// returns whether the task was done.
    pub fn finish(mut self, report_path: Option<&Path>) -> anyhow::Result<bool> {
        self.report.done = self.done;
        self.report.rejected = self.rejected;
        self.report.final_pose = self
            .pose_good
            .map(|(pose, _)| [pose.position.x, pose.position.y, pose.yaw]);
        let end = self.pose_good.map_or(0, |(_, stamp)| stamp);
        self.report.reliabilities = self
            .tracker
            .tracks()
            .map(|track| track.reliability_at(end))
            .collect();
        if self.approach.is_some() {
            let field = summary(&self.field_ticks);
            self.report.field_tick_us =
                Some([field.p50_ns, field.p99_ns, field.max_ns].map(|ns| ns as f64 * 1e-3));
        }
        self.report.loop_stats = self.stats.log_line();
        eprintln!("runtime: stopping; {}", self.report.loop_stats);
        if let Some(path) = report_path {
            std::fs::write(path, serde_json::to_string_pretty(&self.report)?)
                .with_context(|| format!("writing {}", path.display()))?;
        }
        Ok(self.done)
    }
}

/// How far in the future a frame's stamp may lie and still be taken (clock reads in two
/// processes of one machine are a few µs apart; 50 ms is generous).
pub const FUTURE_STAMP_TOLERANCE_NS: u64 = 50_000_000;

/// Drains a topic through `drain`, counting frames `valid` refuses in `rejected`, and copies
/// the good frame with the newest stamp into `slot` if it is not older than what `slot` holds.
/// Returns whether `slot` changed. Does not allocate.
fn take_newest<P: Stamped>(
    drain: impl FnOnce(&mut dyn FnMut(&P)) -> Result<usize, IpcError>,
    slot: &mut P,
    valid: impl Fn(&P) -> bool,
    rejected: &mut u64,
    now_ns: u64,
) -> Result<bool, IpcError> {
    let mut changed = false;
    drain(&mut |frame| {
        // A stamp from the future (another machine's clock, a recording replayed with its
        // own stamps) would count as fresh until this clock catches up: rejected.
        if !valid(frame) || frame.header().stamp_ns > now_ns + FUTURE_STAMP_TOLERANCE_NS {
            *rejected += 1;
        } else if frame.header().stamp_ns >= slot.header().stamp_ns {
            *slot = *frame;
            changed = true;
        }
    })?;
    Ok(changed)
}

fn log_event(event: &ExecutorEvent, executor: &Executor, time: f64, report: &mut RunReport) {
    let name = |n: &WireName| n.validated("name").unwrap_or("?").to_string();
    match event {
        ExecutorEvent::StepStarted { index } => {
            if let Some((_, label)) = executor.current_step() {
                eprintln!("runtime: t={time:.1}s step {index}: {label}");
            }
        }
        ExecutorEvent::Arrived { index } => {
            eprintln!("runtime: t={time:.1}s step {index}: movement arrived");
            report.steps.push(ExecutedStep {
                time,
                label: "movement".to_string(),
                target: None,
                outcome: "arrived".to_string(),
            });
        }
        ExecutorEvent::ActionSucceeded { label, target } => {
            eprintln!(
                "runtime: t={time:.1}s {} on {} succeeded",
                name(label),
                name(target)
            );
            report.steps.push(ExecutedStep {
                time,
                label: name(label),
                target: Some(name(target)),
                outcome: "succeeded".to_string(),
            });
        }
        ExecutorEvent::ActionFailed {
            label,
            target,
            fell_back,
            timed_out,
        } => {
            eprintln!(
                "runtime: t={time:.1}s {} on {} {}; {}",
                name(label),
                name(target),
                if *timed_out { "timed out" } else { "failed" },
                if *fell_back {
                    "falling back to the next-best strategy while re-planning"
                } else {
                    "holding still while re-planning"
                }
            );
            if *fell_back {
                report.fallbacks += 1;
            }
            report.steps.push(ExecutedStep {
                time,
                label: name(label),
                target: Some(name(target)),
                outcome: if *timed_out { "timed out" } else { "failed" }.to_string(),
            });
        }
        ExecutorEvent::Stuck => {
            let end = executor.destination().unwrap_or([f64::NAN; 2]);
            eprintln!(
                "runtime: t={time:.1}s follower stuck short of ({:.2}, {:.2}); re-planning",
                end[0], end[1]
            );
        }
        ExecutorEvent::Done => eprintln!("runtime: t={time:.1}s task done"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose_at(stamp_ns: u64, x: f64) -> PoseFrame {
        PoseFrame {
            header: Header { stamp_ns, seq: 0 },
            x,
            ..PoseFrame::default()
        }
    }

    #[test]
    fn frames_from_the_future_and_bad_ones_are_counted_and_the_newest_good_one_wins() {
        let now = 10_000_000_000;
        let frames = [
            pose_at(now - 20_000_000, 1.0),
            pose_at(now + 3_600_000_000_000, 2.0), // a recording's clock, an hour ahead
            pose_at(now - 10_000_000, 3.0),
            PoseFrame {
                y: f64::NAN,
                ..pose_at(now - 5_000_000, 4.0)
            },
        ];
        let mut slot = PoseFrame::default();
        let mut rejected = 0;
        let changed = take_newest(
            |visit| {
                frames.iter().for_each(visit);
                Ok(frames.len())
            },
            &mut slot,
            |p| p.validated().is_ok(),
            &mut rejected,
            now,
        )
        .unwrap();
        assert!(changed);
        assert_eq!((slot.x, rejected), (3.0, 2));
    }
}
