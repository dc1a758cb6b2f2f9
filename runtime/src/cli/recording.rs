//! `astron record OUT`, `astron replay IN [--speed X | --max]`, `astron export IN OUT` and
//! `astron recover IN OUT`.

use std::path::PathBuf;

use perception_bridge::recording::ReadMode;
use runtime::config::ranges;
use runtime::foxglove::{export_foxglove, ClockSource, FoxChannel, Outline};
use runtime::processes::recorder::{self, RecordOptions, TopicReplayOptions, WALL_MINUS_MONOTONIC};

/// Command-line options of `astron record`.
#[derive(Debug, clap::Args)]
pub struct RecordArgs {
    /// Output file (MCAP). Never overwritten: if it exists, the recording goes to the first of
    /// OUT.1.mcap, OUT.2.mcap, … that does not (the number before the extension).
    pub output: PathBuf,
    /// Topic prefix.
    #[arg(long, default_value = "robot")]
    pub robot: String,
    /// Stop after this many seconds (default: until SIGINT / SIGTERM).
    #[arg(long, value_parser = super::within(ranges::RECORD_DURATION_S))]
    pub duration: Option<f64>,
    /// Truncate OUT if it exists instead of continuing in a new file.
    #[arg(long)]
    pub overwrite: bool,
    /// The runtime config whose `[frames]` (frame names, sensor mountings) the recording's
    /// metadata names; without it, the REP-105 defaults (a centred laser).
    #[arg(long, value_name = "C")]
    pub config: Option<PathBuf>,
    /// Also write FOX (MCAP) as it records: Foxglove's well-known messages and the raw topics
    /// as JSON, log times on the wall clock, as `astron export --foxglove` writes them.
    #[arg(long, value_name = "FOX")]
    pub foxglove: Option<PathBuf>,
    /// The iceoryx2 root.
    #[command(flatten)]
    pub ipc: super::IpcArgs,
}

/// Command-line options of `astron recover`.
#[derive(Debug, clap::Args)]
pub struct RecoverArgs {
    /// A recording whose recorder did not finish (killed, crashed, cut off).
    pub input: PathBuf,
    /// The finished recording to write (summary, indexes); must not exist.
    pub output: PathBuf,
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
    #[arg(long, default_value_t = 1.0, conflicts_with = "max", value_parser = super::within(ranges::REPLAY_SPEED))]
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
    /// Publish even into topics that live processes already publish (by default the replay
    /// refuses, naming them: replayed frames would mix with a running stack's). The base
    /// driver still ignores replayed commands; it obeys only its runtime.
    #[arg(long)]
    pub force: bool,
    /// The iceoryx2 root.
    #[command(flatten)]
    pub ipc: super::IpcArgs,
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
    /// Write Foxglove's well-known messages (`/scan`, `/tf`, `/pose`, `/scene`, `/map`,
    /// `/log`, protobuf) beside the raw topics, every log time on the wall clock; open the
    /// file in Foxglove with the layout `fixtures/foxglove/astron.json`.
    #[arg(long)]
    pub foxglove: bool,
    /// With `--foxglove`: draw this scenario's walls and map border in the scene.
    #[arg(long, requires = "foxglove")]
    pub scenario: Option<PathBuf>,
}

/// Records every topic until SIGINT / SIGTERM or `--duration`.
pub fn record(args: &RecordArgs) -> anyhow::Result<()> {
    let frames = match &args.config {
        Some(path) => runtime::config::RuntimeConfig::load(path)?.frames,
        None => runtime::config::FramesConfig::default(),
    };
    recorder::record(
        &RecordOptions {
            output: args.output.clone(),
            robot: args.robot.clone(),
            duration: args.duration,
            overwrite: args.overwrite,
            frames,
            foxglove: args.foxglove.clone(),
        },
        &args.ipc.open()?,
    )?;
    Ok(())
}

/// Rewrites an unfinished recording into a finished one.
pub fn recover(args: &RecoverArgs) -> anyhow::Result<()> {
    let summary = recorder::recover(&args.input, &args.output)?;
    let input = args.input.display();
    match (&summary.damage, summary.input_was_finished) {
        (Some(damage), _) => eprintln!("recover: {input}: intact up to {damage}"),
        (None, true) => eprintln!("recover: {input} was finished already; copied"),
        (None, false) => eprintln!("recover: {input} ends after its last chunk, without a summary"),
    }
    eprintln!(
        "recover: {} message(s) and {} metadata record(s) → {}",
        summary.messages,
        summary.metadata,
        args.output.display()
    );
    Ok(())
}

/// Replays a recording into the topics.
pub fn replay(args: &ReplayArgs) -> anyhow::Result<()> {
    recorder::replay(
        &TopicReplayOptions {
            input: args.input.clone(),
            robot: args.robot.clone(),
            speed: (!args.max).then_some(args.speed),
            salvage: args.salvage,
            all_topics: args.all_topics,
            keep_stamps: args.keep_stamps,
            force: args.force,
        },
        &args.ipc.open()?,
    )?;
    Ok(())
}

/// Exports a recording as JSON-encoded MCAP, or for Foxglove.
pub fn export(args: &ExportArgs) -> anyhow::Result<()> {
    if !args.foxglove {
        recorder::export(&args.input, &args.output, args.salvage)?;
        return Ok(());
    }
    let outline = match &args.scenario {
        Some(path) => Outline::of_world(&planner::scenario::load_scenario(path)?),
        None => Outline::default(),
    };
    let mode = if args.salvage {
        ReadMode::Salvage
    } else {
        ReadMode::Strict
    };
    let summary = export_foxglove(&args.input, &args.output, mode, outline)?;
    if let Some(damage) = &summary.damage {
        eprintln!(
            "export: {}: valid prefix only, damage at {damage}",
            args.input.display()
        );
    }
    if summary.clock == ClockSource::FileModified {
        eprintln!(
            "export: {} has no {WALL_MINUS_MONOTONIC} (recorded before the recorder wrote it): its \
             modification time is taken as the time of its last message",
            args.input.display()
        );
    }
    let channels: Vec<String> = FoxChannel::ALL
        .iter()
        .zip(summary.written)
        .filter(|(_, n)| *n > 0)
        .map(|(channel, n)| format!("{} {n}", channel.topic()))
        .collect();
    eprintln!(
        "export: {} recorded message(s), Foxglove: {}; {} frame(s) refused → {}",
        summary.recorded,
        channels.join(", "),
        summary.refused,
        args.output.display()
    );
    Ok(())
}
