//! `astron record OUT`, `astron replay IN [--speed X | --max]` and `astron export IN OUT`.

use std::path::PathBuf;

use runtime::processes::recorder::{self, RecordOptions, TopicReplayOptions};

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
    /// The iceoryx2 root.
    #[command(flatten)]
    pub ipc: super::IpcArgs,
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
}

/// Records every topic until SIGINT / SIGTERM or `--duration`.
pub fn record(args: &RecordArgs) -> anyhow::Result<()> {
    recorder::record(
        &RecordOptions {
            output: args.output.clone(),
            robot: args.robot.clone(),
            duration: args.duration,
        },
        &args.ipc.open()?,
    )?;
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

/// Exports a recording as JSON-encoded MCAP.
pub fn export(args: &ExportArgs) -> anyhow::Result<()> {
    recorder::export(&args.input, &args.output, args.salvage)?;
    Ok(())
}
