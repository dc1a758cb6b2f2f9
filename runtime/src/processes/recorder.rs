//! `astron record`, `astron replay`, `astron export` and `astron recover`: the processes around
//! the recording files of [`perception_bridge::recording`].
//!
//! - **record** subscribes to every topic of DESIGN.md §3 and writes each sample with its
//!   receive time (log time) and its stamp (publish time).
//!   - *Never truncates*: if `OUT` exists (a restarted recorder, a second run into the same
//!     folder) it goes on in `OUT.1.mcap`, then `OUT.2.mcap`, … (the number before the
//!     extension), and says so; `--overwrite` truncates `OUT` instead.
//!   - *Survives a kill*: a chunk is closed every second or MiB and the file is then a
//!     complete MCAP (a seal after the chunk), so `kill -9` loses at most the last second and
//!     leaves a file every MCAP reader reads; `astron recover` adds the summary.
//!   - *Rides out a stall of [`RECORDER_STALL_MS`] (1 s)*: each subscriber holds
//!     [`recorder_buffer_of`] samples — a second at the topic's highest rate
//!     ([`recorded_rate_hz`]: scan 40 Hz → 51 samples, pose and odometry 50 Hz → 64, cmd_vel
//!     and gaze 20 Hz → 26, status and plan 10 Hz → 14, persons, objects and HRI 5 Hz → 8) plus a quarter —
//!     so a recorder that is descheduled, swapped out or SIGSTOPped for up to a second loses
//!     nothing. Beyond that iceoryx2 drops the oldest samples.
//!   - *Counts what it lost*: every publisher numbers its frames (`header.seq`), so a gap in a
//!     publisher's numbers is frames that never reached the recorder ([`SequenceGaps`]). Losses
//!     are reported on stderr as they happen (at most one line a second), in the final line
//!     (`… 411 lost (perception/scan 120, …)`; "nothing lost" only when nothing was) and in the
//!     file's `astron.recorder` metadata record. Frames that fail validation are refused and
//!     counted apart.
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
//! - **recover** rewrites a recording that did not finish (a killed recorder's sealed file, or
//!   one cut off inside a chunk) into a finished one with a summary and indexes: every message
//!   of every intact chunk, the metadata records, and an `astron.recover` record saying where
//!   the input ended.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

use perception_bridge::recording::{
    continuation_path, export_json_with, ExportError, Payload, ReadError, ReadMode, RecordedMessage,
    RecordingReader, RecordingWriter, SequenceGaps, SequenceStep, Topic as RecordedTopic, WireMessage,
    WriteError, WriterOptions, MAX_CONTINUATIONS,
};

use crate::foxglove::{FoxgloveFile, Outline};
use crate::onboard::inputs::is_runtime_input;
use crate::platform::os;
use crate::transport::{
    recorded_rate_hz, recorder_buffer_of, CmdVelTopic, EveryTopic, GazeTopic, HriRequests, HriResults,
    IpcError, IpcRoot, MapTopic, Objects, Odom, Persons, PlanTopic, Ports, Pose, Publisher, Role, Scan,
    Status, Subscriber, TaskRequests, TaskStatusTopic, Topic, TopicInUse, TopicVisitor, RECORDER_STALL_MS,
};

/// What `astron record` records.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordOptions {
    /// Output file (MCAP); if it exists, the first free continuation (`OUT.1.mcap`, …).
    pub output: PathBuf,
    /// Topic prefix.
    pub robot: String,
    /// Stop after this many seconds (`None`: until SIGINT / SIGTERM).
    pub duration: Option<f64>,
    /// Truncate `output` if it exists instead of continuing in a new file.
    pub overwrite: bool,
    /// The robot's frame names and sensor mountings, written into the recording's
    /// `astron.recording` metadata ([`frames_metadata`]): the scan channel holds laser-frame
    /// scans, and a reader needs the mounting to put them on the base.
    pub frames: crate::config::FramesConfig,
    /// Also write Foxglove's well-known messages (and the raw topics as JSON) into this file
    /// as they arrive, as `astron export --foxglove` would from the recording. If writing it
    /// fails, the recording goes on without it.
    pub foxglove: Option<PathBuf>,
}

/// The `astron.recording` metadata entries for `frames`: `frame.<role>` = name for map, odom,
/// base, laser and camera; `scan.frame_id` = the laser's name (what `perception/scan` is
/// measured in); `mount.laser` and `mount.camera` = `"<parent> <x> <y> <yaw>"`, the sensor's
/// pose in the base frame (REP-105).
pub fn frames_metadata(frames: &crate::config::FramesConfig) -> BTreeMap<String, String> {
    let mount = |[x, y, yaw]: [f64; 3]| format!("{} {x} {y} {yaw}", frames.base);
    BTreeMap::from([
        ("frame.map".to_string(), frames.map.clone()),
        ("frame.odom".to_string(), frames.odom.clone()),
        ("frame.base".to_string(), frames.base.clone()),
        ("frame.laser".to_string(), frames.laser.clone()),
        ("frame.camera".to_string(), frames.camera.clone()),
        ("scan.frame_id".to_string(), frames.laser.clone()),
        ("mount.laser".to_string(), mount(frames.laser_mount)),
        ("mount.camera".to_string(), mount(frames.camera_mount)),
    ])
}

/// The `astron.recording` metadata key of the wall clock's lead over the monotonic clock when
/// the recorder started, ns (an integer, possibly negative): what puts a recording's monotonic
/// log times on the calendar (`astron export --foxglove`).
pub const WALL_MINUS_MONOTONIC: &str = "clock.wall_minus_monotonic_ns";

/// Wall clock minus monotonic clock now, ns: the smaller of two back-to-back readings' gaps,
/// read twice so a preemption between the two clock reads does not skew it.
pub fn wall_minus_monotonic_ns() -> i128 {
    let once = || {
        let monotonic = os::monotonic_ns();
        let wall = os::wall_ns();
        i128::from(wall) - i128::from(monotonic)
    };
    once().min(once())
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

/// Why recording, replaying, exporting or recovering stopped.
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
    /// The recording duration is not a positive number of seconds.
    #[error("--duration must be a positive number of seconds, not {0}")]
    BadDuration(f64),
    /// `--foxglove` names the recording itself.
    #[error("--foxglove {}: that is the recording's own file", .0.display())]
    FoxgloveIsTheRecording(PathBuf),
    /// The Foxglove file beside the recording could not be created.
    #[error(transparent)]
    Foxglove(#[from] Box<crate::foxglove::FoxgloveExportError>),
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

/// Losses are reported on stderr at most this often.
const LOSS_REPORT_INTERVAL_NS: u64 = 1_000_000_000;

/// What the recorder counted, per topic ([`RecordedTopic::index`]).
#[derive(Debug, Default)]
struct Tally {
    gaps: SequenceGaps,
    refused: [u64; RecordedTopic::COUNT],
    /// Lost since the last loss report.
    unreported: [u64; RecordedTopic::COUNT],
    last_report_ns: u64,
}

impl Tally {
    fn lost(&self) -> u64 {
        self.gaps.total_lost()
    }

    fn refused(&self) -> u64 {
        self.refused.iter().sum()
    }

    /// `perception/scan 120, localization/pose 291` for the topics where `count` is not 0.
    fn by_topic(count: impl Fn(RecordedTopic) -> u64) -> String {
        let parts: Vec<String> = RecordedTopic::ALL
            .iter()
            .filter(|topic| count(**topic) > 0)
            .map(|topic| format!("{topic} {}", count(*topic)))
            .collect();
        parts.join(", ")
    }

    /// Prints the losses since the last report, if there are any and the last report is a
    /// second old.
    fn report_losses(&mut self, now_ns: u64) {
        let new: u64 = self.unreported.iter().sum();
        if new == 0 || now_ns.saturating_sub(self.last_report_ns) < LOSS_REPORT_INTERVAL_NS {
            return;
        }
        let unreported = self.unreported;
        tracing::warn!(
            "{new} message(s) lost ({}; sequence gaps: a stall longer than the buffers \
             hold, {RECORDER_STALL_MS} ms at the design rates); {} lost in all",
            Self::by_topic(|topic| unreported[topic.index()]),
            self.lost()
        );
        self.unreported = [0; RecordedTopic::COUNT];
        self.last_report_ns = now_ns;
    }

    /// The `astron.recorder` metadata record.
    fn metadata(&self, messages: u64, chunks: u64) -> BTreeMap<String, String> {
        let mut entries = BTreeMap::from([
            ("messages".to_string(), messages.to_string()),
            ("chunks".to_string(), chunks.to_string()),
            ("lost".to_string(), self.lost().to_string()),
            ("refused".to_string(), self.refused().to_string()),
            ("stall_ms".to_string(), RECORDER_STALL_MS.to_string()),
        ]);
        for topic in RecordedTopic::ALL {
            let lost = self.gaps.lost(topic);
            if lost > 0 {
                entries.insert(format!("lost.{topic}"), lost.to_string());
            }
            let refused = self.refused[topic.index()];
            if refused > 0 {
                entries.insert(format!("refused.{topic}"), refused.to_string());
            }
            let went_back = self.gaps.went_back(topic);
            if went_back > 0 {
                entries.insert(format!("sequence_went_back.{topic}"), went_back.to_string());
            }
            entries.insert(
                format!("buffer.{topic}"),
                format!(
                    "{} samples ({} Hz)",
                    recorder_buffer_of(topic),
                    recorded_rate_hz(topic)
                ),
            );
        }
        entries
    }

    /// "411 lost (perception/scan 120, …), 2 refused", or "nothing lost or refused": never a
    /// "0 refused" that reads as if nothing went missing.
    fn summary(&self) -> String {
        let lost = match self.lost() {
            0 => None,
            lost => Some(format!(
                "{lost} lost ({})",
                Self::by_topic(|topic| self.gaps.lost(topic))
            )),
        };
        let refused = match self.refused() {
            0 => None,
            refused => Some(format!(
                "{refused} refused ({})",
                Self::by_topic(|topic| self.refused[topic.index()])
            )),
        };
        match (lost, refused) {
            (None, None) => "nothing lost or refused".to_string(),
            (Some(lost), None) => lost,
            (None, Some(refused)) => format!("nothing lost, {refused}"),
            (Some(lost), Some(refused)) => format!("{lost}, {refused}"),
        }
    }
}

fn record_from<T: Topic, W: std::io::Write + std::io::Seek>(
    subscriber: &Subscriber<T>,
    writer: &mut RecordingWriter<W>,
    tally: &mut Tally,
    foxglove: &mut Option<FoxgloveFile>,
) -> Result<(), RecorderError>
where
    T::Payload: WireMessage,
{
    let mut failure = None;
    subscriber.drain_with_publisher(|publisher, sample| {
        if failure.is_some() {
            return;
        }
        let seq = WireMessage::header(sample).seq;
        if let SequenceStep::Gap { lost, .. } = tally.gaps.observe(T::RECORDED, publisher, seq) {
            tally.unreported[T::RECORDED.index()] += lost;
        }
        let receive_ns = os::monotonic_ns();
        match writer.write(sample, receive_ns) {
            Ok(()) => {
                if let Some(file) = foxglove.as_mut() {
                    let header = WireMessage::header(sample);
                    let message = RecordedMessage {
                        topic: T::RECORDED,
                        log_time_ns: receive_ns,
                        publish_time_ns: header.stamp_ns,
                        sequence: header.seq as u32,
                        offset: 0,
                        payload: (*sample).into_payload(),
                    };
                    if let Err(error) = file.write(&message) {
                        tracing::warn!("the Foxglove file failed ({error}); recording goes on without it");
                        *foxglove = None;
                    }
                }
            }
            // A frame with bad numbers or a clock step is left out and counted; the file is intact.
            Err(WriteError::Encode { .. } | WriteError::ReceiveTimeWentBack { .. }) => {
                tally.refused[T::RECORDED.index()] += 1;
            }
            Err(error) => failure = Some(error),
        }
    })?;
    match failure {
        Some(error) => Err(RecorderError::Write(error)),
        None => Ok(()),
    }
}

/// The recorder's subscriber of every topic ([`EveryTopic`] with the recorder's buffers).
struct RecordPorts(EveryTopic);

impl RecordPorts {
    fn new(ports: &Ports) -> Result<Self, IpcError> {
        Ok(Self(EveryTopic::new(ports, true)?))
    }

    /// Writes everything waiting on every topic (also into `foxglove`, if there is one); stops
    /// at the first error.
    fn drain<W: std::io::Write + std::io::Seek>(
        &self,
        writer: &mut RecordingWriter<W>,
        tally: &mut Tally,
        fox: &mut Option<FoxgloveFile>,
    ) -> Result<(), RecorderError> {
        struct Record<'a, W: std::io::Write + std::io::Seek> {
            writer: &'a mut RecordingWriter<W>,
            tally: &'a mut Tally,
            fox: &'a mut Option<FoxgloveFile>,
            result: Result<(), RecorderError>,
        }
        impl<W: std::io::Write + std::io::Seek> TopicVisitor for Record<'_, W> {
            fn visit<T: Topic>(&mut self, subscriber: &Subscriber<T>)
            where
                T::Payload: WireMessage + Copy,
            {
                if self.result.is_ok() {
                    self.result = record_from(subscriber, self.writer, self.tally, self.fox);
                }
            }
        }
        let mut record = Record {
            writer,
            tally,
            fox,
            result: Ok(()),
        };
        self.0.visit(&mut record);
        record.result
    }
}

/// Records every topic until SIGINT / SIGTERM or `--duration`; refused while another live
/// recorder records the same robot under `ipc`.
pub fn record(args: &RecordOptions, ipc: &IpcRoot) -> Result<(), RecorderError> {
    let _span = tracing::info_span!("record", robot = %args.robot).entered();
    if let Some(seconds) = args
        .duration
        .filter(|seconds| !(seconds.is_finite() && *seconds > 0.0))
    {
        return Err(RecorderError::BadDuration(seconds));
    }
    os::install_termination_handler();
    let ports = Ports::for_role(ipc, &args.robot, Role::Recorder)?;
    let subscribers = RecordPorts::new(&ports)?;
    let created = if args.overwrite {
        RecordingWriter::create(&args.output, WriterOptions::default())
            .map(|writer| (writer, args.output.clone()))
    } else {
        RecordingWriter::create_unused(&args.output, WriterOptions::default())
    };
    let (mut writer, output) = created.map_err(|source| RecorderError::Create {
        path: args.output.clone(),
        source,
    })?;
    let mut recording = frames_metadata(&args.frames);
    recording.insert("robot".to_string(), args.robot.clone());
    let offset_ns = wall_minus_monotonic_ns();
    recording.insert(WALL_MINUS_MONOTONIC.to_string(), offset_ns.to_string());
    // Like the recording, never truncated unless told: a restarted recorder goes on in FOX.1…
    let fox_path = match &args.foxglove {
        Some(path) if path == &args.output || path == &output => {
            return Err(RecorderError::FoxgloveIsTheRecording(path.clone()))
        }
        Some(path) if !args.overwrite => Some(
            (0..=MAX_CONTINUATIONS)
                .map(|n| continuation_path(path, n))
                .find(|candidate| !candidate.exists() && candidate != &output)
                .ok_or_else(|| RecorderError::Create {
                    path: path.clone(),
                    source: WriteError::NoFreeName(path.clone()),
                })?,
        ),
        other => other.clone(),
    };
    let mut foxglove = match &fox_path {
        Some(path) => Some(
            FoxgloveFile::create(
                path,
                args.frames.clone(),
                offset_ns,
                Outline::default(),
                "recorded",
            )
            .map_err(Box::new)?,
        ),
        None => None,
    };
    if output != args.output {
        // All the recorder knows is that OUT was taken (by its own predecessor, killed or
        // restarted, or by an earlier run into the same folder): it names OUT, not a guess at
        // which file came last.
        let requested = args.output.file_name().unwrap_or_default().to_string_lossy();
        recording.insert("continues".to_string(), requested.into_owned());
        tracing::info!(
            "{} exists; continuing in {} (never overwritten; --overwrite truncates)",
            args.output.display(),
            output.display()
        );
    }
    writer.write_metadata("astron.recording", recording)?;
    let start = os::monotonic_ns();
    let until = args.duration.map(|seconds| start + (seconds * 1e9) as u64);
    let mut tally = Tally::default();
    tracing::info!("writing {}", output.display());
    while !os::termination_requested() && until.is_none_or(|until| os::monotonic_ns() < until) {
        // 2 ms polling: receive times within 2 ms, at a small CPU share (BENCHMARKS.md).
        std::thread::sleep(Duration::from_millis(2));
        subscribers.drain(&mut writer, &mut tally, &mut foxglove)?;
        let now_ns = os::monotonic_ns();
        writer.flush_if_due(now_ns)?;
        tally.report_losses(now_ns);
    }
    // What arrived since the last poll; the final line below reports every loss.
    subscribers.drain(&mut writer, &mut tally, &mut foxglove)?;
    writer.flush()?;
    let stats = writer.stats();
    writer.write_metadata("astron.recorder", tally.metadata(stats.messages, stats.chunks))?;
    writer.finish()?;
    if let (Some(file), Some(path)) = (foxglove, &fox_path) {
        match file.finish() {
            Ok(written) => tracing::info!(
                "Foxglove: {} message(s) → {}",
                written.iter().sum::<u64>(),
                path.display()
            ),
            Err(error) => tracing::warn!("the Foxglove file failed: {error}"),
        }
    }
    let seconds = (os::monotonic_ns() - start) as f64 * 1e-9;
    let cpu_seconds = os::process_cpu_ns() as f64 * 1e-9;
    tracing::info!(
        "{} message(s) in {} chunk(s), {}, {}; cpu {:.2} s in {:.1} s ({:.1} % of a core)",
        stats.messages,
        stats.chunks,
        tally.summary(),
        output.display(),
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
    task_requests: Publisher<TaskRequests>,
    task_status: Publisher<TaskStatusTopic>,
    map: Publisher<MapTopic>,
    plan: Publisher<PlanTopic>,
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
            task_requests: ports.publisher()?,
            task_status: ports.publisher()?,
            map: ports.publisher()?,
            plan: ports.publisher()?,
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
            Payload::TaskRequest(frame) => self.task_requests.publish_verbatim(**frame)?,
            Payload::TaskStatus(frame) => self.task_status.publish_verbatim(**frame)?,
            Payload::Map(frame) => self.map.publish_verbatim_from(frame)?,
            Payload::Plan(frame) => self.plan.publish_verbatim_from(frame)?,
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
        Payload::TaskRequest(frame) => &mut frame.header.stamp_ns,
        Payload::TaskStatus(frame) => &mut frame.header.stamp_ns,
        Payload::Map(frame) => &mut frame.header.stamp_ns,
        Payload::Plan(frame) => &mut frame.header.stamp_ns,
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
    check::<TaskRequests>(ports, all_topics, &mut found)?;
    check::<TaskStatusTopic>(ports, all_topics, &mut found)?;
    check::<MapTopic>(ports, all_topics, &mut found)?;
    check::<PlanTopic>(ports, all_topics, &mut found)?;
    Ok(found)
}

/// Replays a recording into the topics under `ipc`. Refused, unless `force`, when a topic it
/// would publish already has a live publisher: a sensor process, a base driver or a runtime,
/// whose frames the replayed ones would mix with. (Even forced, the base driver ignores
/// replayed `cmd_vel`: it obeys only its runtime.)
pub fn replay(args: &TopicReplayOptions, ipc: &IpcRoot) -> Result<(), RecorderError> {
    let _span = tracing::info_span!("replay", robot = %args.robot).entered();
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
        tracing::warn!("{}: stopped at damage: {damage}", args.input.display());
    }
    let seconds = (os::monotonic_ns() - start) as f64 * 1e-9;
    let recorded = last_log.saturating_sub(first_log.unwrap_or(last_log)) as f64 * 1e-9;
    tracing::info!(
        "{published} message(s), {recorded:.2} s of recording in {:.1} ms ({:.0}× real time)",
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

/// What `astron recover` did.
#[derive(Debug)]
pub struct RecoverSummary {
    /// Messages copied.
    pub messages: u64,
    /// Metadata records copied.
    pub metadata: usize,
    /// Whether the input was a finished recording already (with its summary).
    pub input_was_finished: bool,
    /// Where the input's intact part ended, if it was damaged.
    pub damage: Option<ReadError>,
}

/// Rewrites the recording `input` into a finished one at `output` (which must not exist): every
/// message of its intact chunks with their times, its metadata records, and an
/// `astron.recover` record naming the input and where it ended.
pub fn recover(input: &Path, output: &Path) -> Result<RecoverSummary, RecorderError> {
    let mut reader =
        RecordingReader::open(input, ReadMode::Salvage).map_err(|source| RecorderError::Open {
            path: input.to_owned(),
            source,
        })?;
    let mut writer = RecordingWriter::create_new(output, WriterOptions::default()).map_err(|source| {
        RecorderError::Create {
            path: output.to_owned(),
            source,
        }
    })?;
    let mut copied_metadata = 0;
    let mut messages = 0u64;
    loop {
        let message = reader.next();
        // Metadata records come between chunks; copy each where it was, before what follows.
        for record in &reader.metadata()[copied_metadata..] {
            writer.write_metadata(&record.name, record.entries.clone())?;
        }
        copied_metadata = reader.metadata().len();
        let Some(message) = message else {
            break;
        };
        let message = message.map_err(|source| RecorderError::Read {
            path: input.to_owned(),
            source,
        })?;
        // The writer takes the publish time and sequence from the payload's header, as the
        // recorder did, and the log time is the recorded one.
        writer.write_payload(&message.payload, message.log_time_ns)?;
        messages += 1;
    }
    let input_was_finished = reader.is_complete() && reader.has_summary();
    let damage = reader.take_damage();
    let name = input
        .file_name()
        .unwrap_or_default()
        .to_string_lossy()
        .into_owned();
    let ended = match &damage {
        Some(damage) => format!("damaged: {damage}"),
        None if input_was_finished => "finished, with a summary".to_string(),
        None => "sealed after its last chunk, without a summary".to_string(),
    };
    writer.write_metadata(
        "astron.recover",
        BTreeMap::from([
            ("input".to_string(), name),
            ("input_ended".to_string(), ended),
            ("messages".to_string(), messages.to_string()),
        ]),
    )?;
    writer.finish()?;
    Ok(RecoverSummary {
        messages,
        metadata: copied_metadata,
        input_was_finished,
        damage,
    })
}

#[cfg(test)]
mod tests {

    #[test]
    fn recording_metadata_names_the_frames_and_the_laser_mounting() {
        let frames = crate::config::FramesConfig {
            laser: "front_laser".to_string(),
            laser_mount: [0.2, 0.0, 0.1],
            ..crate::config::FramesConfig::default()
        };
        let entries = frames_metadata(&frames);
        assert_eq!(entries["frame.base"], "base_link");
        assert_eq!(entries["scan.frame_id"], "front_laser");
        assert_eq!(entries["mount.laser"], "base_link 0.2 0 0.1");
        assert_eq!(entries["frame.map"], "map");
    }
    use super::*;

    #[test]
    fn the_summary_names_losses_and_never_reads_0_refused() {
        let mut tally = Tally::default();
        assert_eq!(tally.summary(), "nothing lost or refused");
        for seq in [1, 2, 5] {
            tally.gaps.observe(RecordedTopic::Scan, 1, seq);
        }
        assert_eq!(tally.summary(), "2 lost (perception/scan 2)");
        tally.refused[RecordedTopic::Pose.index()] = 3;
        assert_eq!(
            tally.summary(),
            "2 lost (perception/scan 2), 3 refused (localization/pose 3)"
        );
        let mut clean = Tally::default();
        clean.refused[RecordedTopic::Pose.index()] = 1;
        assert_eq!(clean.summary(), "nothing lost, 1 refused (localization/pose 1)");
        let entries = tally.metadata(10, 1);
        assert_eq!(entries["lost"], "2");
        assert_eq!(entries["lost.perception/scan"], "2");
        assert_eq!(entries["refused.localization/pose"], "3");
        assert_eq!(entries["buffer.perception/scan"], "51 samples (40 Hz)");
    }
}
