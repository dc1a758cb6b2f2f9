//! `astron run --config C`: the onboard runtime.
//!
//! One fixed-rate control loop (this thread) and one action-graph worker thread
//! ([`crate::onboard::worker`]). Each control tick:
//!
//! 1. sleeps to the next absolute deadline on the monotonic clock (optionally spinning the
//!    last `spin_us`), and records period, wake latency, overruns and skipped periods; a task
//!    the task desk accepts meanwhile is taken at once (a preempted task's base is stopped
//!    then, not at the tick);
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
//! 5. `runtime/plan` when the path the executor follows changed, and once a second; once a
//!    second also `runtime/status` and one log line with the loop's histograms.
//!
//! The loop never waits for the worker, never allocates per tick after warm-up (a plan's
//! adoption allocates once), and stops the robot when its pose or scan goes stale. A base
//! driver that stops publishing odometry is reported; the base itself stops on its own
//! watchdog when the runtime dies.
//!
//! The tick is [`ControlLoop`], driven through four interfaces so that the robot and a replay
//! run the same code: a [`Clock`](crate::platform::clock::Clock) (time and waiting),
//! [`LoopInputs`], [`LoopOutputs`] and a [`PlanService`]. On the robot they are the monotonic
//! clock, the iceoryx2 subscribers and publishers and the worker thread; `astron run --replay
//! IN.mcap` swaps them for a recording ([`crate::replay`]).
//!
//! Module map, in the order of a tick:
//!
//! | module | stage |
//! |---|---|
//! | [`control_loop`] | the fixed-rate loop and the tick: a handful of stage calls |
//! | [`inputs`] | 1 every input drained, checked and counted; the latest good values |
//! | [`perception`] | 2 person tracking, reliability decay, gaze |
//! | [`planning`] | 3 the approach field and path, or a world snapshot to the worker |
//! | [`worker`] | the action-graph worker thread (or inline planning in replay) |
//! | [`executor`] | 4 the plan's steps: follower, safety stop, actions, fallback |
//! | [`confirm`] | 4 an action's effect and the goal scene, as the semantic map shows them |
//! | [`progress`] | 4 the progress check that fails a task which stopped getting closer |
//! | [`tasks`] | 1, 5 task requests checked and started or refused; `task/status` |
//! | [`map_update`] | 1 a new static map from `map` (converted on its own thread), the re-plan on it |
//! | [`outputs`] | 5 commands, gaze, requests, status, plan out |
//! | [`plan_output`] | 5 `runtime/plan`: the followed path on change and at 1 Hz |
//! | [`status`], [`report`], [`loop_stats`] | `runtime/status`, the run report, the histograms |

/// Effect confirmation: the semantic map shows an action's effect and the goal scene.
pub mod confirm;
/// The fixed-rate loop and its tick.
pub mod control_loop;
/// The plan executor of the control loop.
pub mod executor;
/// A copy of the approach task's field for a viewer, without allocating or waiting.
pub mod field_tap;
/// Stage 1: input topics, checking, latest good values.
pub mod inputs;
/// Loop statistics: histograms, overruns.
pub mod loop_stats;
/// The `map` topic: static-map updates converted off the loop, and the re-plan on them.
pub mod map_update;
/// Stage 5: output topics.
pub mod outputs;
/// Stage 2: person tracking and gaze.
pub mod perception;
/// Stage 5: `runtime/plan`, the path the executor follows.
pub mod plan_output;
/// Stage 3: what to plan, at the planning rate.
pub mod planning;
/// The task's progress check: no progress, repeated re-plans, task timeout.
pub mod progress;
/// The run report and the executor's log lines.
pub mod report;
/// `runtime/status` and the loop's log line.
pub mod status;
/// Tasks while the robot runs: `task/request` in, `task/status` out.
pub mod tasks;
/// The action-graph worker thread.
pub mod worker;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use planner::knowledge::{load_knowledge, Knowledge, KnowledgeError};
use planner::scenario::ScenarioError;
use planner::world::{KnowledgeChoice, World};

pub use control_loop::{ControlLoop, LoopError, ReportError};
pub use inputs::{InputError, LoopInputs, TopicInputs};
pub use outputs::{LoopOutputs, OutputError, TopicOutputs};
pub use worker::PlanService;

use crate::config::{ConfigError, RuntimeConfig};
use crate::platform::clock::{Clock, MonotonicClock};
use crate::platform::os;
use crate::transport::{IpcError, IpcRoot, Ports, Role};
use worker::WorkerHandle;

/// Why the config, its scenario or the scenario's knowledge was refused. (The planner's
/// errors are boxed: they carry the file, the position and the field.)
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The runtime config.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The scenario a runtime config names.
    #[error("{}: scenario", config.display())]
    ConfigScenario {
        /// The runtime config.
        config: PathBuf,
        /// Why the scenario was refused.
        source: Box<ScenarioError>,
    },
    /// A scenario.
    #[error(transparent)]
    Scenario(Box<ScenarioError>),
    /// The knowledge file a scenario names.
    #[error(transparent)]
    Knowledge(Box<KnowledgeError>),
}

impl From<ScenarioError> for LoadError {
    fn from(error: ScenarioError) -> Self {
        LoadError::Scenario(Box::new(error))
    }
}

impl From<KnowledgeError> for LoadError {
    fn from(error: KnowledgeError) -> Self {
        LoadError::Knowledge(Box::new(error))
    }
}

/// Why `astron run` stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The config, scenario or knowledge was refused.
    #[error(transparent)]
    Load(#[from] LoadError),
    /// iceoryx2 could not be set up.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The worker thread could not be started.
    #[error("starting the action-graph worker")]
    Worker(#[source] std::io::Error),
    /// The task desk could not be started.
    #[error(transparent)]
    Desk(#[from] tasks::desk::DeskError),
    /// The map receiver could not be started.
    #[error(transparent)]
    MapReceiver(#[from] map_update::MapReceiverError),
    /// The loop stopped on an input or output error.
    #[error(transparent)]
    Loop(#[from] LoopError),
    /// The report could not be written.
    #[error(transparent)]
    Report(#[from] ReportError),
}

/// The knowledge a scenario asks for.
pub fn knowledge_of(world: &World) -> Result<Knowledge, KnowledgeError> {
    Ok(match &world.knowledge {
        KnowledgeChoice::Astron => Knowledge::astron(),
        KnowledgeChoice::Wdag => Knowledge::wdag(),
        KnowledgeChoice::File(path) => load_knowledge(path)?,
    })
}

/// Loads the config, the scenario and its knowledge.
pub fn load(config_path: &Path) -> Result<(RuntimeConfig, World, Arc<Knowledge>), LoadError> {
    let config = RuntimeConfig::load(config_path)?;
    let template =
        planner::scenario::load_scenario(&config.scenario).map_err(|source| LoadError::ConfigScenario {
            config: config_path.to_owned(),
            source: Box::new(source),
        })?;
    let knowledge = Arc::new(knowledge_of(&template)?);
    Ok((config, template, knowledge))
}

/// Asks for locked memory and SCHED_FIFO as the config says; warns and carries on without.
pub fn apply_realtime_settings(config: &RuntimeConfig) {
    if config.control.lock_memory {
        if let Err(error) = os::lock_memory() {
            tracing::warn!(
                "memory not locked ({error}); running without (raise RLIMIT_MEMLOCK or grant CAP_IPC_LOCK)"
            );
        }
    }
    if config.control.realtime_priority > 0 {
        if let Err(error) = os::set_realtime_priority(config.control.realtime_priority) {
            tracing::warn!(
                "SCHED_FIFO {} not granted ({error}); running as {} (raise RLIMIT_RTPRIO or grant CAP_SYS_NICE)",
                config.control.realtime_priority,
                os::scheduling_policy()
            );
        }
    }
}

/// Pins the calling (loop) thread to `control.cpu`, if the config asks; warns and runs
/// unpinned when the CPU is not there (outside the cpuset, or no such CPU).
pub fn pin_loop_thread(config: &RuntimeConfig) {
    if let Some(cpu) = config.control.cpu {
        match os::pin_to_cpu(cpu) {
            Ok(()) => tracing::info!("loop thread pinned to CPU {cpu}"),
            Err(error) => tracing::warn!(
                "loop thread not pinned to CPU {cpu} ({error}); allowed: {:?}",
                os::allowed_cpus()
            ),
        }
    }
}

/// Runs the onboard runtime of `config_path` on the robot's topics until the task is done
/// (with `exit_when_done`) or SIGINT / SIGTERM; writes the run report to `report_path` if
/// given; returns whether the task was done. Refused while another live runtime serves the
/// same robot under `ipc` ([`Role::Runtime`]).
pub fn run(config_path: &Path, report_path: Option<&Path>, ipc: &IpcRoot) -> Result<bool, RunError> {
    run_with(config_path, report_path, ipc, None)
}

/// [`run`], with the approach task's field copied into `field_tap` for a viewer.
pub fn run_with(
    config_path: &Path,
    report_path: Option<&Path>,
    ipc: &IpcRoot,
    field_tap: Option<field_tap::FieldTap>,
) -> Result<bool, RunError> {
    let (config, template, knowledge) = load(config_path)?;
    // Every line of this process (its threads too) says which process of which stack wrote it.
    let _span = tracing::info_span!("runtime", robot = %config.robot).entered();
    os::install_termination_handler();
    apply_realtime_settings(&config);

    let ports = Ports::for_role(ipc, &config.robot, Role::Runtime)?;
    if ports.dead_nodes_cleaned() > 0 {
        tracing::info!(
            "removed the resources of {} dead node(s)",
            ports.dead_nodes_cleaned()
        );
    }
    let desk = tasks::desk::DeskHandle::spawn(ipc, &config.robot, template.clone())?;
    let maps = map_update::MapReceiver::spawn(ipc, &config.robot)?;
    let mut inputs = TopicInputs::new(&ports)?.with_desk(desk).with_map_receiver(maps);
    let mut outputs = TopicOutputs::new(&ports)?;
    let mut worker = WorkerHandle::spawn(template.clone(), knowledge.clone()).map_err(RunError::Worker)?;
    // Pinned last, after the helper threads started, so that they do not inherit the pin.
    pin_loop_thread(&config);
    let mut clock = MonotonicClock;
    let mut control = ControlLoop::new(&config, &template, knowledge, clock.now_ns());
    if let Some(tap) = field_tap {
        control.set_field_tap(tap);
    }
    control.run(&mut clock, &mut inputs, &mut outputs, &mut worker)?;
    if let Some(refused) = inputs.desk_counts() {
        control.add_refused(refused);
    }
    Ok(control.finish(report_path)?)
}
