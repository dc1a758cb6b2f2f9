//! `astron record`, `astron replay` and `astron export`: the processes around the recording
//! files of [`perception_bridge::recording`].
//!
//! - **record** subscribes to every topic of DESIGN.md §3 and writes each sample with its
//!   receive time (log time) and its stamp (publish time); chunks are flushed every second
//!   or MiB, so a recorder killed mid-run leaves a file readable up to its last chunk.
//! - **replay** publishes a recording back into the same topics, at the recorded timing
//!   scaled by `--speed`, or with `--max` as fast as it can. By default only what the runtime
//!   consumes is replayed (persons, scan, pose, objects, odometry, HRI results), so the
//!   runtime under test produces its own commands; `--all-topics` replays everything.
//!   `--max` is not lock-step: it does not wait for a consumer, so a subscriber that polls at
//!   its own rate sees at most its buffer (8 samples per topic) of what was published since
//!   its last poll, the oldest dropped. Lock-step replay through the runtime is
//!   `astron run --replay IN.mcap` ([`crate::replay`]): the runtime reads the file itself
//!   and takes every frame in the tick its log time falls in, so nothing is dropped and no
//!   handshake over the topics is needed.
//! - **export** writes a JSON-encoded MCAP with JSON schemas for general viewers.

use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context as _;
use perception_bridge::recording::{
    export_json_with, Payload, ReadMode, RecordingReader, RecordingWriter, Topic as RecordedTopic,
    WireMessage, WriteError, WriterOptions,
};

use crate::platform::os;
use crate::transport::{
    CmdVelTopic, GazeTopic, HriRequests, HriResults, Objects, Odom, Persons, Ports, Pose, Publisher, Scan,
    Status, Subscriber, Topic,
};

/// Command-line options of `astron record`.
#[derive(Debug, clap::Args)]
pub struct RecordArgs {
    /// Output file (MCAP).
    pub output: PathBuf,
    /// Topic prefix.
    #[arg(long, default_value = "robot")]
    pub robot: String,
    /// Stop after this many seconds (default: until SIGINT / SIGTERM).
    #[arg(long)]
    pub duration: Option<f64>,
}

/// Command-line options of `astron replay`.
#[derive(Debug, clap::Args)]
pub struct ReplayArgs {
    /// Recording (MCAP).
    pub input: PathBuf,
    /// Topic prefix to publish into.
    #[arg(long, default_value = "robot")]
    pub robot: String,
    /// Time scale: 2 replays twice as fast.
    #[arg(long, default_value_t = 1.0, conflicts_with = "max")]
    pub speed: f64,
    /// As fast as possible, no pacing and no lock-step (for lock-step replay through the
    /// runtime, use `astron run --replay`).
    #[arg(long)]
    pub max: bool,
    /// Replay the valid prefix of a damaged file instead of refusing it.
    #[arg(long)]
    pub salvage: bool,
    /// Replay the runtime's own outputs too (commands, gaze, status, HRI requests).
    #[arg(long)]
    pub all_topics: bool,
    /// Publish the recorded stamps unchanged. By default stamps are moved onto this machine's
    /// clock (`now at start + (stamp − first log time)`): recorded stamps come from the
    /// recording machine's monotonic clock and would read as fresh, or as from the future.
    #[arg(long)]
    pub keep_stamps: bool,
}

/// Command-line options of `astron export`.
#[derive(Debug, clap::Args)]
pub struct ExportArgs {
    /// Recording (MCAP, postcard payloads).
    pub input: PathBuf,
    /// Output (MCAP, JSON payloads and JSON schemas).
    pub output: PathBuf,
    /// Export the valid prefix of a damaged file.
    #[arg(long)]
    pub salvage: bool,
}

fn record_from<T: Topic>(
    subscriber: &Subscriber<T>,
    writer: &mut RecordingWriter<std::io::BufWriter<std::fs::File>>,
    refused: &mut u64,
) -> anyhow::Result<()>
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
        Some(error) => Err(error).context("writing the recording"),
        None => Ok(()),
    }
}

/// Records every topic until SIGINT / SIGTERM or `--duration`.
pub fn record(args: &RecordArgs) -> anyhow::Result<()> {
    os::install_termination_handler();
    let ports = Ports::new(&args.robot, "astron-record")?;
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
    let mut writer = RecordingWriter::create(&args.output, WriterOptions::default())
        .with_context(|| format!("creating {}", args.output.display()))?;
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
    fn new(ports: &Ports) -> anyhow::Result<Self> {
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
    fn publish(&mut self, payload: &Payload) -> anyhow::Result<()> {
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

/// True for the topics the runtime consumes.
pub fn is_runtime_input(topic: RecordedTopic) -> bool {
    matches!(
        topic,
        RecordedTopic::Persons
            | RecordedTopic::Scan
            | RecordedTopic::Pose
            | RecordedTopic::Objects
            | RecordedTopic::Odometry
            | RecordedTopic::HriResult
    )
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

/// Replays a recording into the topics.
pub fn replay(args: &ReplayArgs) -> anyhow::Result<()> {
    if !(args.speed.is_finite() && args.speed > 0.0) {
        anyhow::bail!("--speed must be a positive number, not {}", args.speed);
    }
    os::install_termination_handler();
    let mode = if args.salvage {
        ReadMode::Salvage
    } else {
        ReadMode::Strict
    };
    let reader = RecordingReader::open(&args.input, mode)
        .with_context(|| format!("{}: opening the recording", args.input.display()))?;
    let ports = Ports::new(&args.robot, "astron-replay")?;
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
        let message = message.with_context(|| format!("{}", args.input.display()))?;
        if !args.all_topics && !is_runtime_input(message.topic) {
            continue;
        }
        let first = *first_log.get_or_insert(message.log_time_ns);
        last_log = message.log_time_ns;
        if !args.max {
            let offset = ((message.log_time_ns - first) as f64 / args.speed) as u64;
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

/// Exports a recording as JSON-encoded MCAP.
pub fn export(args: &ExportArgs) -> anyhow::Result<()> {
    let mode = if args.salvage {
        ReadMode::Salvage
    } else {
        ReadMode::Strict
    };
    let summary = export_json_with(&args.input, &args.output, mode)
        .with_context(|| format!("exporting {} to {}", args.input.display(), args.output.display()))?;
    if let Some(damage) = summary.damage {
        eprintln!(
            "export: {}: valid prefix only, damage at {damage}",
            args.input.display()
        );
    }
    eprintln!(
        "export: {} message(s) → {}",
        summary.messages,
        args.output.display()
    );
    Ok(())
}
