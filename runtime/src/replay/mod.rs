//! `astron run --config C --replay IN.mcap [--out-commands OUT.mcap] [--pace virtual|realtime]`:
//! the onboard runtime against a recording instead of live topics.
//!
//! The runtime reads the recording itself (no iceoryx2 port is opened, no `astron replay`
//! process is needed) and feeds its runtime inputs — `perception/persons`, `perception/scan`,
//! `localization/pose`, `perception/objects`, `base/odom`, `hri/result` — to the same
//! [`ControlLoop`] as on the robot: before each tick at loop time `now`, every frame whose
//! log time (when the recorder received it) is ≤ `now` is queued on its topic, in log-time
//! order, and the tick drains the queues as it drains subscribers.
//!
//! The loop's clock is in the time base of the recorded stamps (the original run's monotonic
//! clock), so freshness checks see the ages they saw live. It starts where the recorded
//! runtime's loop started — one period before the first recorded `base/cmd_vel` stamp — so
//! the replayed ticks fall on the recorded loop's period grid and each replayed command can be
//! held against the recorded command of the same tick; a recording without commands (sensors
//! only) starts the clock at its first input's log time. Frames logged before the start are
//! all handed to the first tick (the newest wins, as with a late subscriber).
//!
//! - **`--pace virtual`** (the default) is deterministic: a [`VirtualClock`] jumps from
//!   deadline to deadline without sleeping, and planning happens synchronously in the loop
//!   thread ([`InlinePlanner`]): a plan requested in a tick is adopted in that same tick,
//!   whatever the machine's speed. So the same recording and config give the same
//!   `base/cmd_vel` stream, bit for bit, on every run. The loop's histograms then show the
//!   ticks' real computing time (the tick that plans includes the planning).
//! - **`--pace realtime`** runs the recording's time base at wall-clock speed
//!   ([`PacedClock`]) with the worker thread, as deployed: the loop's wake latency, execution
//!   time and overruns are real, which is what the latency-budget tests and
//!   `astron bench latency` measure. Not deterministic (plans arrive when the worker is done).
//!
//! The commands produced — `base/cmd_vel`, `hri/request`, `camera/gaze`, stamped with loop
//! time — go to `--out-commands` as an MCAP recording with log time = stamp, with the loop's
//! other deterministic outputs, `task/status` and `runtime/plan` (the path followed, from the
//! recorded pose). `runtime/status` is not written: it carries wall-clock histograms, which
//! differ from run to run.
//!
//! The replay is open loop: the recorded poses are where the original run's base went, and
//! the replayed commands move nothing. Whatever the replayed executor decides, the robot is
//! where the recording says; the commands match the recorded ones where the two runs agree
//! on the plan and its timing (fixtures/recordings/README.md says how close they are).
//!
//! Because the runtime reads the file itself, `--pace virtual` is lock-step for free: a frame
//! is never dropped or merged because the consumer was slow, unlike `astron replay --max`,
//! which publishes as fast as it can into topics whose subscriber buffers (8 samples) overflow.

/// `astron bench latency`: the loop against a recording, histograms against budgets.
pub mod latency;
/// A recording as the loop's inputs and outputs.
pub mod recorded;

pub use recorded::{RecordedInputs, RecordedOutputs};

use std::fmt;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use perception_bridge::recording::{Payload, ReadError, ReadMode, RecordingReader, WriteError};
use planner::knowledge::Knowledge;
use planner::world::World;

use crate::config::RuntimeConfig;
use crate::onboard::worker::{InlinePlanner, WorkerHandle};
use crate::onboard::{self, ControlLoop, LoadError, LoopError, ReportError};
use crate::platform::clock::{PacedClock, VirtualClock};
use crate::platform::os;

/// How a replay advances time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReplayPace {
    /// A virtual clock, one control period per tick, no sleeping; planning in the loop thread.
    Virtual,
    /// The recording's time base at wall-clock speed; planning in the worker thread.
    Realtime,
}

/// A recording to replay: a file, or one in memory (the bundled café recording).
#[derive(Debug, Clone, Copy)]
pub enum RecordingSource<'a> {
    /// An MCAP file.
    File(&'a Path),
    /// MCAP bytes, and the name to give them in messages.
    Memory {
        /// Where the bytes came from.
        name: &'a str,
        /// The recording.
        bytes: &'a [u8],
    },
}

impl fmt::Display for RecordingSource<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RecordingSource::File(path) => write!(f, "{}", path.display()),
            RecordingSource::Memory { name, .. } => write!(f, "{name} (bundled)"),
        }
    }
}

/// Why a replay did not run to the end of its recording.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The config, scenario or knowledge was refused.
    #[error(transparent)]
    Load(#[from] LoadError),
    /// The recording could not be opened.
    #[error("{recording}: opening the recording")]
    Open {
        /// The recording.
        recording: String,
        /// Why.
        source: ReadError,
    },
    /// The recording is damaged (strict mode).
    #[error("{recording}")]
    Read {
        /// The recording.
        recording: String,
        /// Where and how.
        source: ReadError,
    },
    /// The recording holds no runtime input.
    #[error("{0}: the recording has no runtime input (persons, scan, pose, objects, odom, hri/result)")]
    NoInput(String),
    /// The commands file could not be created.
    #[error("creating {}", path.display())]
    CreateCommands {
        /// The file.
        path: PathBuf,
        /// Why.
        source: WriteError,
    },
    /// Writing the commands failed.
    #[error("writing the commands")]
    WriteCommands(#[source] WriteError),
    /// The loop stopped on an error.
    #[error("{recording}")]
    Loop {
        /// The recording.
        recording: String,
        /// Why.
        source: LoopError,
    },
    /// The worker thread could not be started.
    #[error("starting the action-graph worker")]
    Worker(#[source] std::io::Error),
    /// The report could not be written.
    #[error(transparent)]
    Report(#[from] ReportError),
}

/// How to replay.
#[derive(Debug, Clone, Copy)]
pub struct ReplayOptions<'a> {
    /// Virtual (deterministic) or real-time pacing.
    pub pace: ReplayPace,
    /// Strict, or salvage the valid prefix of a damaged file.
    pub mode: ReadMode,
    /// Where to write the commands produced.
    pub out_commands: Option<&'a Path>,
    /// Replay only the first this many seconds of the recording.
    pub duration_s: Option<f64>,
}

/// What a replay did.
pub struct Replayed {
    /// The loop after its last tick: statistics and report.
    pub control: ControlLoop,
    /// Input frames replayed.
    pub frames: u64,
    /// `base/cmd_vel` frames produced.
    pub commands: u64,
    /// Recording time covered: from the first to the last input replayed, nanoseconds.
    pub recording_ns: u64,
    /// Wall-clock time the replay took, nanoseconds.
    pub wall_ns: u64,
    /// Damage that ended a salvaged recording early.
    pub damage: Option<String>,
}

/// Replays `recording` through a control loop for `config` and the scenario `template`.
pub fn replay(
    config: &RuntimeConfig,
    template: &World,
    knowledge: Arc<Knowledge>,
    recording: RecordingSource<'_>,
    options: ReplayOptions<'_>,
) -> Result<Replayed, ReplayError> {
    match recording {
        RecordingSource::File(path) => replay_from(
            config,
            template,
            knowledge,
            &recording.to_string(),
            || RecordingReader::open(path, options.mode),
            options,
        ),
        RecordingSource::Memory { bytes, .. } => replay_from(
            config,
            template,
            knowledge,
            &recording.to_string(),
            || Ok(RecordingReader::from_bytes(bytes, options.mode)),
            options,
        ),
    }
}

/// [`replay`] of the recording `open` reads from its start (it is read three times: for the
/// first command, the first HRI request, and the inputs).
fn replay_from<R: Read>(
    config: &RuntimeConfig,
    template: &World,
    knowledge: Arc<Knowledge>,
    name: &str,
    open: impl Fn() -> Result<RecordingReader<R>, ReadError>,
    options: ReplayOptions<'_>,
) -> Result<Replayed, ReplayError> {
    let open = || {
        open().map_err(|source| ReplayError::Open {
            recording: name.to_owned(),
            source,
        })
    };
    let read_error = |source| ReplayError::Read {
        recording: name.to_owned(),
        source,
    };
    let mut inputs = RecordedInputs::new(open()?)
        .map_err(read_error)?
        .ok_or_else(|| ReplayError::NoInput(name.to_owned()))?;
    if let Some(seconds) = options.duration_s {
        inputs.limit_to(seconds);
    }
    let mut outputs = RecordedOutputs::new(options.out_commands)?;
    let started = os::monotonic_ns();
    let period_ns = (1e9 / config.control.rate_hz) as u64;
    let start = match recorded_loop_start(open()?, period_ns).map_err(read_error)? {
        Some(start) => start,
        None => inputs.start_ns(),
    };
    let first_request_id = recorded_first_request_id(open()?).map_err(read_error)?;
    let loop_error = |source| ReplayError::Loop {
        recording: name.to_owned(),
        source,
    };
    // The same loop either way; only the clock and where plans are made differ.
    let mut control = ControlLoop::new(config, template, knowledge.clone(), start);
    if let Some(id) = first_request_id {
        control.set_next_request_id(id);
    }
    match options.pace {
        ReplayPace::Virtual => control.run(
            &mut VirtualClock::starting_at(start),
            &mut inputs,
            &mut outputs,
            &mut InlinePlanner::new(template.clone(), knowledge),
        ),
        ReplayPace::Realtime => control.run(
            &mut PacedClock::starting_at(start),
            &mut inputs,
            &mut outputs,
            &mut WorkerHandle::spawn(template.clone(), knowledge).map_err(ReplayError::Worker)?,
        ),
    }
    .map_err(loop_error)?;
    let wall_ns = os::monotonic_ns() - started;
    let commands = outputs.commands;
    outputs.finish().map_err(ReplayError::WriteCommands)?;
    Ok(Replayed {
        control,
        frames: inputs.released(),
        commands,
        recording_ns: inputs.last_log_ns().saturating_sub(start),
        wall_ns,
        damage: inputs.damage(),
    })
}

/// The id of the recording's first HRI request: the replayed run numbers its requests from
/// it, so the recorded results answer them.
fn recorded_first_request_id<R: Read>(reader: RecordingReader<R>) -> Result<Option<u64>, ReadError> {
    for message in reader {
        if let Payload::HriRequest(request) = message?.payload {
            return Ok(Some(request.request_id));
        }
    }
    Ok(None)
}

/// Where the recorded runtime's loop started: one period before its first `base/cmd_vel`
/// stamp (the loop stamps a command with its wake time), if the recording has commands.
fn recorded_loop_start<R: Read>(
    reader: RecordingReader<R>,
    period_ns: u64,
) -> Result<Option<u64>, ReadError> {
    for message in reader {
        if let Payload::CmdVel(command) = message?.payload {
            return Ok(Some(command.header.stamp_ns.saturating_sub(period_ns)));
        }
    }
    Ok(None)
}

/// How `astron run --replay` runs.
#[derive(Debug, Clone, Copy)]
pub struct ReplayRun<'a> {
    /// Virtual (deterministic) or real-time pacing.
    pub pace: ReplayPace,
    /// Replay the valid prefix of a damaged recording instead of refusing it.
    pub salvage: bool,
    /// Where to write the commands produced.
    pub out_commands: Option<&'a Path>,
    /// Where to write the run report.
    pub report: Option<&'a Path>,
}

/// `astron run --config C --replay IN`: replays, logs how fast, writes the report; returns
/// whether the task was done.
pub fn run(config_path: &Path, recording: &Path, how: ReplayRun<'_>) -> Result<bool, ReplayError> {
    let (config, template, knowledge) = onboard::load(config_path)?;
    let _span = tracing::info_span!("runtime", robot = %config.robot).entered();
    os::install_termination_handler();
    if how.pace == ReplayPace::Realtime {
        onboard::apply_realtime_settings(&config);
    }
    let mode = if how.salvage {
        ReadMode::Salvage
    } else {
        ReadMode::Strict
    };
    let replayed = replay(
        &config,
        &template,
        knowledge,
        RecordingSource::File(recording),
        ReplayOptions {
            pace: how.pace,
            mode,
            out_commands: how.out_commands,
            duration_s: None,
        },
    )?;
    if let Some(damage) = &replayed.damage {
        tracing::warn!("{}: stopped at damage: {damage}", recording.display());
    }
    tracing::info!(
        "replayed {} frame(s), {:.2} s of recording in {:.3} s ({:.0}× real time), {} command(s)",
        replayed.frames,
        replayed.recording_ns as f64 * 1e-9,
        replayed.wall_ns as f64 * 1e-9,
        replayed.recording_ns as f64 / replayed.wall_ns.max(1) as f64,
        replayed.commands
    );
    Ok(replayed.control.finish(how.report)?)
}
