//! `astron record`, `astron replay` and `astron export`: the processes around the recording
//! files of [`perception_bridge::recording`].
//!
//! - **record** subscribes to every topic of DESIGN.md §3 and writes each sample with its
//!   receive time (log time) and its stamp (publish time); chunks are flushed every second
//!   or MiB, so a recorder killed mid-run leaves a file readable up to its last chunk.
//! - **replay** publishes a recording back into the same topics, at the recorded timing
//!   scaled by `--speed`, or with `--max` as fast as it can. By default only what the runtime
//!   consumes is replayed (persons, scan, pose, objects, odometry, HRI results), so the
//!   runtime under test produces its own commands; `--all-topics` replays everything. A topic
//!   that a live process already publishes (a running stack) is refused unless `--force`.
//!   `--max` is not lock-step: it does not wait for a consumer, so a subscriber that polls at
//!   its own rate sees at most its buffer (8 samples per topic) of what was published since
//!   its last poll, the oldest dropped. Lock-step replay through the runtime is
//!   `astron run --replay IN.mcap` ([`crate::replay`]): the runtime reads the file itself
//!   and takes every frame in the tick its log time falls in, so nothing is dropped and no
//!   handshake over the topics is needed.
//! - **export** writes a JSON-encoded MCAP with JSON schemas for general viewers.

use std::path::{Path, PathBuf};
use std::time::Duration;

use perception_bridge::recording::{
    export_json_with, ExportError, Payload, ReadError, ReadMode, RecordingReader, RecordingWriter,
    WireMessage, WriteError, WriterOptions,
};

use crate::onboard::inputs::is_runtime_input;
use crate::platform::os;
use crate::transport::{
    CmdVelTopic, GazeTopic, HriRequests, HriResults, IpcError, IpcRoot, Objects, Odom, Persons, Ports, Pose,
    Publisher, Role, Scan, Status, Subscriber, Topic, TopicInUse,
};

/// What `astron record` records.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordOptions {
    /// Output file (MCAP).
    pub output: PathBuf,
    /// Topic prefix.
    pub robot: String,
    /// Stop after this many seconds (`None`: until SIGINT / SIGTERM).
    pub duration: Option<f64>,
}

/// How `astron replay` publishes a recording.
#[derive(Debug, Clone, PartialEq)]
pub struct TopicReplayOptions {
    /// Recording (MCAP).
    pub input: PathBuf,
    /// Topic prefix to publish into.
    pub robot: String,
    /// Time scale (2: twice as fast); `None`: as fast as possible, no pacing.
    pub speed: Option<f64>,
    /// Replay the valid prefix of a damaged file instead of refusing it.
    pub salvage: bool,
    /// Replay the runtime's own outputs too (commands, gaze, status, HRI requests).
    pub all_topics: bool,
    /// Publish the recorded stamps unchanged instead of moving them onto this machine's clock.
    pub keep_stamps: bool,
    /// Publish even into topics that live processes already publish.
    pub force: bool,
}

/// Why recording, replaying or exporting stopped.
#[derive(Debug, thiserror::Error)]
pub enum RecorderError {
    /// iceoryx2 failed.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The output file could not be created.
    #[error("creating {}", path.display())]
    Create {
        /// The file.
        path: PathBuf,
        /// Why.
        source: WriteError,
    },
    /// Writing the output failed (disk full, I/O error).
    #[error("writing the recording")]
    Write(#[from] WriteError),
    /// The recording could not be opened.
    #[error("{}: opening the recording", path.display())]
    Open {
        /// The file.
        path: PathBuf,
        /// Why.
        source: ReadError,
    },
    /// The recording is damaged.
    #[error("{}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Where and how.
        source: ReadError,
    },
    /// Topics the replay would publish already have live publishers (a running stack).
    #[error("refusing to replay into a live stack: {}; stop those processes, replay under another --robot, or pass --force", list(.0))]
    TopicsInUse(Vec<TopicInUse>),
    /// The replay speed is not a positive number.
    #[error("--speed must be a positive number, not {0}")]
    BadSpeed(f64),
    /// The export failed.
    #[error("exporting {} to {}", input.display(), output.display())]
    Export {
        /// The recording.
        input: PathBuf,
        /// The output.
        output: PathBuf,
        /// Why.
        source: ExportError,
    },
}

fn list(topics: &[TopicInUse]) -> String {
    topics
        .iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("; ")
}

fn read_mode(salvage: bool) -> ReadMode {
    if salvage {
        ReadMode::Salvage
    } else {
        ReadMode::Strict
    }
}

fn record_from<T: Topic>(
    subscriber: &Subscriber<T>,
    writer: &mut RecordingWriter<std::io::BufWriter<std::fs::File>>,
    refused: &mut u64,
) -> Result<(), RecorderError>
where
    T::Payload: WireMessage,
{
    let mut failure = None;
    subscriber.drain(|sample| match writer.write(sample, os::monotonic_ns()) {
        Ok(()) => {}
        // A frame with bad numbers or a clock step is left out and counted; the file is intact.
        Err(WriteError::Encode { .. } | WriteError::ReceiveTimeWentBack { .. }) => *refused += 1,
        Err(error) => failure = Some(error),
    })?;
    match failure {
        Some(error) => Err(RecorderError::Write(error)),
        None => Ok(()),
    }
}

/// Records every topic until SIGINT / SIGTERM or `--duration`; refused while another live
/// recorder records the same robot under `ipc`.
pub fn record(args: &RecordOptions, ipc: &IpcRoot) -> Result<(), RecorderError> {
    os::install_termination_handler();
    let ports = Ports::for_role(ipc, &args.robot, Role::Recorder)?;
    let persons = ports.subscriber::<Persons>()?;
    let scan = ports.subscriber::<Scan>()?;
    let pose = ports.subscriber::<Pose>()?;
    let objects = ports.subscriber::<Objects>()?;
    let commands = ports.subscriber::<CmdVelTopic>()?;
    let odom = ports.subscriber::<Odom>()?;
    let requests = ports.subscriber::<HriRequests>()?;
    let results = ports.subscriber::<HriResults>()?;
    let gaze = ports.subscriber::<GazeTopic>()?;
    let status = ports.subscriber::<Status>()?;
    let mut writer = RecordingWriter::create(&args.output, WriterOptions::default()).map_err(|source| {
        RecorderError::Create {
            path: args.output.clone(),
            source,
        }
    })?;
    let start = os::monotonic_ns();
    let until = args.duration.map(|seconds| start + (seconds * 1e9) as u64);
    let mut refused = 0;
    eprintln!("record: writing {}", args.output.display());
    while !os::termination_requested() && until.is_none_or(|until| os::monotonic_ns() < until) {
        // 2 ms polling: receive times within 2 ms, at a small CPU share (BENCHMARKS.md).
        std::thread::sleep(Duration::from_millis(2));
        record_from(&persons, &mut writer, &mut refused)?;
        record_from(&scan, &mut writer, &mut refused)?;
        record_from(&pose, &mut writer, &mut refused)?;
        record_from(&objects, &mut writer, &mut refused)?;
        record_from(&commands, &mut writer, &mut refused)?;
        record_from(&odom, &mut writer, &mut refused)?;
        record_from(&requests, &mut writer, &mut refused)?;
        record_from(&results, &mut writer, &mut refused)?;
        record_from(&gaze, &mut writer, &mut refused)?;
        record_from(&status, &mut writer, &mut refused)?;
        writer.flush_if_due(os::monotonic_ns())?;
    }
    let stats = writer.stats();
    writer.finish()?;
    let seconds = (os::monotonic_ns() - start) as f64 * 1e-9;
    let cpu_seconds = os::process_cpu_ns() as f64 * 1e-9;
    eprintln!(
        "record: {} message(s) in {} chunk(s), {} refused, {}; cpu {:.2} s in {:.1} s ({:.1} % of a core)",
        stats.messages,
        stats.chunks,
        refused,
        args.output.display(),
        cpu_seconds,
        seconds,
        100.0 * cpu_seconds / seconds.max(1e-9)
    );
    Ok(())
}

/// One publisher per topic.
struct ReplayPorts {
    persons: Publisher<Persons>,
    scan: Publisher<Scan>,
    pose: Publisher<Pose>,
    objects: Publisher<Objects>,
    commands: Publisher<CmdVelTopic>,
    odom: Publisher<Odom>,
    requests: Publisher<HriRequests>,
    results: Publisher<HriResults>,
    gaze: Publisher<GazeTopic>,
    status: Publisher<Status>,
}

impl ReplayPorts {
    fn new(ports: &Ports) -> Result<Self, IpcError> {
        Ok(Self {
            persons: ports.publisher()?,
            scan: ports.publisher()?,
            pose: ports.publisher()?,
            objects: ports.publisher()?,
            commands: ports.publisher()?,
            odom: ports.publisher()?,
            requests: ports.publisher()?,
            results: ports.publisher()?,
            gaze: ports.publisher()?,
            status: ports.publisher()?,
        })
    }

    /// Publishes `payload` with its recorded header.
    fn publish(&mut self, payload: &Payload) -> Result<(), IpcError> {
        match payload {
            Payload::Persons(frame) => self.persons.publish_verbatim(**frame)?,
            Payload::Scan(frame) => self.scan.publish_verbatim(**frame)?,
            Payload::Pose(frame) => self.pose.publish_verbatim(*frame)?,
            Payload::Objects(frame) => self.objects.publish_verbatim(**frame)?,
            Payload::CmdVel(frame) => self.commands.publish_verbatim(*frame)?,
            Payload::Odometry(frame) => self.odom.publish_verbatim(*frame)?,
            Payload::HriRequest(frame) => self.requests.publish_verbatim(*frame)?,
            Payload::HriResult(frame) => self.results.publish_verbatim(*frame)?,
            Payload::Gaze(frame) => self.gaze.publish_verbatim(*frame)?,
            Payload::Status(frame) => self.status.publish_verbatim(**frame)?,
        }
        Ok(())
    }
}

/// The payload's stamp, to rebase.
fn payload_stamp(payload: &mut Payload) -> &mut u64 {
    match payload {
        Payload::Persons(frame) => &mut frame.header.stamp_ns,
        Payload::Scan(frame) => &mut frame.header.stamp_ns,
        Payload::Pose(frame) => &mut frame.header.stamp_ns,
        Payload::Objects(frame) => &mut frame.header.stamp_ns,
        Payload::CmdVel(frame) => &mut frame.header.stamp_ns,
        Payload::Odometry(frame) => &mut frame.header.stamp_ns,
        Payload::HriRequest(frame) => &mut frame.header.stamp_ns,
        Payload::HriResult(frame) => &mut frame.header.stamp_ns,
        Payload::Gaze(frame) => &mut frame.header.stamp_ns,
        Payload::Status(frame) => &mut frame.header.stamp_ns,
    }
}

/// The topics a replay would publish (`all_topics`: every one, else the runtime's inputs) that
/// live publishers already feed.
fn topics_in_use(ports: &Ports, all_topics: bool) -> Result<Vec<TopicInUse>, IpcError> {
    fn check<T: Topic>(ports: &Ports, all_topics: bool, found: &mut Vec<TopicInUse>) -> Result<(), IpcError> {
        if all_topics || is_runtime_input(T::RECORDED) {
            found.extend(ports.topic_in_use::<T>()?);
        }
        Ok(())
    }
    let mut found = Vec::new();
    check::<Persons>(ports, all_topics, &mut found)?;
    check::<Scan>(ports, all_topics, &mut found)?;
    check::<Pose>(ports, all_topics, &mut found)?;
    check::<Objects>(ports, all_topics, &mut found)?;
    check::<CmdVelTopic>(ports, all_topics, &mut found)?;
    check::<Odom>(ports, all_topics, &mut found)?;
    check::<HriRequests>(ports, all_topics, &mut found)?;
    check::<HriResults>(ports, all_topics, &mut found)?;
    check::<GazeTopic>(ports, all_topics, &mut found)?;
    check::<Status>(ports, all_topics, &mut found)?;
    Ok(found)
}

/// Replays a recording into the topics under `ipc`. Refused, unless `force`, when a topic it
/// would publish already has a live publisher: a sensor process, a base driver or a runtime,
/// whose frames the replayed ones would mix with. (Even forced, the base driver ignores
/// replayed `cmd_vel`: it obeys only its runtime.)
pub fn replay(args: &TopicReplayOptions, ipc: &IpcRoot) -> Result<(), RecorderError> {
    if let Some(speed) = args.speed.filter(|speed| !(speed.is_finite() && *speed > 0.0)) {
        return Err(RecorderError::BadSpeed(speed));
    }
    os::install_termination_handler();
    let reader = RecordingReader::open(&args.input, read_mode(args.salvage)).map_err(|source| {
        RecorderError::Open {
            path: args.input.clone(),
            source,
        }
    })?;
    let ports = Ports::new(ipc, &args.robot, &format!("astron/{}/replay", args.robot))?;
    // Before its own publishers exist, or it would find itself.
    if !args.force {
        let in_use = topics_in_use(&ports, args.all_topics)?;
        if !in_use.is_empty() {
            return Err(RecorderError::TopicsInUse(in_use));
        }
    }
    let mut publishers = ReplayPorts::new(&ports)?;
    let mut reader = reader;
    let start = os::monotonic_ns();
    let mut first_log: Option<u64> = None;
    let mut last_log = 0u64;
    let mut published = 0u64;
    for message in reader.by_ref() {
        if os::termination_requested() {
            break;
        }
        let message = message.map_err(|source| RecorderError::Read {
            path: args.input.clone(),
            source,
        })?;
        if !args.all_topics && !is_runtime_input(message.topic) {
            continue;
        }
        let first = *first_log.get_or_insert(message.log_time_ns);
        last_log = message.log_time_ns;
        if let Some(speed) = args.speed {
            let offset = ((message.log_time_ns - first) as f64 / speed) as u64;
            os::sleep_until_ns(start + offset);
        }
        let mut payload = message.payload;
        if !args.keep_stamps {
            let stamp = payload_stamp(&mut payload);
            *stamp = (*stamp).saturating_sub(first).saturating_add(start);
        }
        publishers.publish(&payload)?;
        published += 1;
    }
    if let Some(damage) = reader.damage() {
        eprintln!("replay: {}: stopped at damage: {damage}", args.input.display());
    }
    let seconds = (os::monotonic_ns() - start) as f64 * 1e-9;
    let recorded = last_log.saturating_sub(first_log.unwrap_or(last_log)) as f64 * 1e-9;
    eprintln!(
        "replay: {published} message(s), {recorded:.2} s of recording in {:.1} ms ({:.0}× real time)",
        seconds * 1e3,
        recorded / seconds.max(1e-9)
    );
    Ok(())
}

/// Exports the recording `input` as JSON-encoded MCAP to `output` (with `salvage`, the valid
/// prefix of a damaged file).
pub fn export(input: &Path, output: &Path, salvage: bool) -> Result<(), RecorderError> {
    let summary =
        export_json_with(input, output, read_mode(salvage)).map_err(|source| RecorderError::Export {
            input: input.to_owned(),
            output: output.to_owned(),
            source,
        })?;
    if let Some(damage) = summary.damage {
        eprintln!(
            "export: {}: valid prefix only, damage at {damage}",
            input.display()
        );
    }
    eprintln!("export: {} message(s) → {}", summary.messages, output.display());
    Ok(())
}
