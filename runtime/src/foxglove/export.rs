//! `astron export --foxglove IN OUT`: a recording as an MCAP file Foxglove opens with its own
//! panels: the well-known channels of [`super::convert`] beside the raw astron topics (JSON,
//! as `astron export` writes them), every log time on the wall clock.
//!
//! The wall clock comes from the recording's `astron.recording` metadata
//! (`clock.wall_minus_monotonic_ns`, which the recorder writes when it starts). A recording made
//! before the recorder wrote it has none; its last modification time is then taken as the time
//! of its last message, and the export says so.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use perception_bridge::recording::{
    ExportError, ExportSchema, ExportTime, ExportWriter, JsonChannels, ReadError, ReadMode, RecordedMessage,
    RecordedMetadata, RecordingReader,
};

use super::convert::{schema, Converter, FoxChannel, FoxMessage, Outline};
use crate::config::FramesConfig;
use crate::processes::recorder::WALL_MINUS_MONOTONIC;

/// Why a Foxglove export failed.
#[derive(Debug, thiserror::Error)]
pub enum FoxgloveExportError {
    /// Reading the recording failed.
    #[error("{}: {source}", path.display())]
    Read {
        /// The recording.
        path: PathBuf,
        /// Why.
        source: ReadError,
    },
    /// Writing the export failed.
    #[error("{}: {source}", path.display())]
    Write {
        /// The output.
        path: PathBuf,
        /// Why.
        source: ExportError,
    },
    /// The recording's `astron.recording` metadata has an entry that does not parse.
    #[error("{}: metadata astron.recording: {key} = {value:?}: {why}", path.display())]
    Metadata {
        /// The recording.
        path: PathBuf,
        /// The entry's key.
        key: String,
        /// Its value.
        value: String,
        /// What is wrong with it.
        why: &'static str,
    },
}

/// Where the export's wall clock came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ClockSource {
    /// The recorder's `clock.wall_minus_monotonic_ns`.
    Recorded,
    /// The file's modification time taken as its last message's time.
    FileModified,
}

/// What a Foxglove export wrote.
#[derive(Debug)]
pub struct FoxgloveSummary {
    /// Recorded messages read (each is also written as its raw JSON channel).
    pub recorded: u64,
    /// Foxglove messages written, per channel, in [`FoxChannel::ALL`] order.
    pub written: [u64; FoxChannel::ALL.len()],
    /// Recorded frames that failed validation and gave no Foxglove message.
    pub refused: u64,
    /// Wall clock minus monotonic clock, ns.
    pub offset_ns: i128,
    /// Where the offset came from.
    pub clock: ClockSource,
    /// In [`ReadMode::Salvage`], the damage at which reading stopped.
    pub damage: Option<ReadError>,
}

/// What a recording says about itself before its messages are converted.
struct Prelude {
    frames: FramesConfig,
    offset_ns: i128,
    clock: ClockSource,
}

/// Exports `input` to `output`; `outline` is drawn under the objects (a scenario's walls and
/// map border, or nothing).
pub fn export_foxglove(
    input: &Path,
    output: &Path,
    mode: ReadMode,
    outline: Outline,
) -> Result<FoxgloveSummary, FoxgloveExportError> {
    let read_error = |source| FoxgloveExportError::Read {
        path: input.to_owned(),
        source,
    };
    let write_error = |source| FoxgloveExportError::Write {
        path: output.to_owned(),
        source,
    };
    let prelude = prelude(input, mode)?;
    let mut reader = RecordingReader::open(input, mode).map_err(read_error)?;
    let clock = match prelude.clock {
        ClockSource::Recorded => "recorded",
        ClockSource::FileModified => "file modification time",
    };
    let mut file = FoxgloveFile::create(output, prelude.frames, prelude.offset_ns, outline, clock)?;
    for message in reader.by_ref() {
        let message = message.map_err(read_error)?;
        file.write(&message).map_err(write_error)?;
    }
    let recorded = file.recorded;
    let refused = file.converter.refused();
    let written = file.finish()?;
    Ok(FoxgloveSummary {
        recorded,
        written,
        refused,
        offset_ns: prelude.offset_ns,
        clock: prelude.clock,
        damage: reader.take_damage(),
    })
}

/// A Foxglove file being written from a run's messages as they come: by the export from a
/// recording, or by the recorder beside its recording (`astron record --foxglove`).
pub struct FoxgloveFile {
    path: PathBuf,
    writer: ExportWriter,
    converter: Converter,
    raw: JsonChannels,
    sink: FoxSink,
    out: Vec<FoxMessage>,
    recorded: u64,
    /// The last message's log time, monotonic ns.
    last_log_ns: u64,
}

impl FoxgloveFile {
    /// Creates (or truncates) `path` for a run of a robot with `frames` whose wall clock led
    /// its monotonic clock by `offset_ns`; `clock` says where that offset came from (kept in
    /// the file's `astron.export` metadata).
    pub fn create(
        path: &Path,
        frames: FramesConfig,
        offset_ns: i128,
        outline: Outline,
        clock: &str,
    ) -> Result<Self, FoxgloveExportError> {
        let write_error = |source| FoxgloveExportError::Write {
            path: path.to_owned(),
            source,
        };
        let mut writer = ExportWriter::create(path).map_err(write_error)?;
        writer
            .write_metadata(
                "astron.export",
                BTreeMap::from([
                    (WALL_MINUS_MONOTONIC.to_string(), offset_ns.to_string()),
                    ("clock.source".to_string(), clock.to_string()),
                ]),
            )
            .map_err(write_error)?;
        Ok(Self {
            path: path.to_owned(),
            writer,
            converter: Converter::new(frames, offset_ns, outline),
            raw: JsonChannels::default(),
            sink: FoxSink::default(),
            out: Vec::new(),
            recorded: 0,
            last_log_ns: 0,
        })
    }

    /// Writes `message` as its raw JSON channel and the Foxglove messages it implies, all at
    /// its log time on the wall clock.
    pub fn write(&mut self, message: &RecordedMessage) -> Result<(), ExportError> {
        let log_ns = self.converter.wall_ns(message.log_time_ns);
        let time = ExportTime {
            log_time_ns: log_ns,
            publish_time_ns: self.converter.wall_ns(message.publish_time_ns),
            sequence: message.sequence,
        };
        self.raw.write(&mut self.writer, message, time)?;
        self.recorded += 1;
        self.last_log_ns = self.last_log_ns.max(message.log_time_ns);
        self.out.clear();
        self.converter
            .convert(&message.payload, message.log_time_ns, &mut self.out);
        for fox in &self.out {
            self.sink.write(&mut self.writer, fox, log_ns)?;
        }
        Ok(())
    }

    /// Frames that failed validation and gave no Foxglove message.
    pub fn refused(&self) -> u64 {
        self.converter.refused()
    }

    /// Finishes the file (with the scene as it ended, if its last change is still due); the
    /// Foxglove messages written per channel.
    pub fn finish(mut self) -> Result<[u64; FoxChannel::ALL.len()], FoxgloveExportError> {
        let path = self.path.clone();
        let write_error = |source| FoxgloveExportError::Write { path, source };
        if let Some(scene) = self.converter.flush(self.last_log_ns) {
            let log_ns = self.converter.wall_ns(self.last_log_ns);
            self.sink
                .write(&mut self.writer, &scene, log_ns)
                .map_err(write_error.clone())?;
        }
        let written = self.sink.written();
        self.writer.finish().map_err(write_error)?;
        Ok(written)
    }
}

/// The Foxglove channels of an [`ExportWriter`], added on first use.
#[derive(Debug, Default)]
pub struct FoxSink {
    channels: [Option<u16>; FoxChannel::ALL.len()],
    sequence: [u32; FoxChannel::ALL.len()],
    written: [u64; FoxChannel::ALL.len()],
    buf: Vec<u8>,
}

impl FoxSink {
    /// Writes `message` at wall-clock `log_ns` (also its publish time).
    pub fn write(
        &mut self,
        writer: &mut ExportWriter,
        message: &FoxMessage,
        log_ns: u64,
    ) -> Result<(), ExportError> {
        let channel = message.channel();
        let i = channel.index();
        let id = match self.channels[i] {
            Some(id) => id,
            None => {
                let schema = schema(channel);
                let id = writer.add_channel(
                    channel.topic(),
                    ExportSchema {
                        name: &schema.name,
                        encoding: &schema.encoding,
                        data: &schema.data,
                    },
                    "protobuf",
                )?;
                self.channels[i] = Some(id);
                id
            }
        };
        self.buf.clear();
        message.encode(&mut self.buf);
        writer.write(
            id,
            ExportTime {
                log_time_ns: log_ns,
                publish_time_ns: log_ns,
                sequence: self.sequence[i],
            },
            &self.buf,
        )?;
        self.sequence[i] = self.sequence[i].wrapping_add(1);
        self.written[i] += 1;
        Ok(())
    }

    /// Messages written per channel, in [`FoxChannel::ALL`] order.
    pub fn written(&self) -> [u64; FoxChannel::ALL.len()] {
        self.written
    }
}

/// Reads the recording once for its metadata (frames, clock) and its last log time.
fn prelude(input: &Path, mode: ReadMode) -> Result<Prelude, FoxgloveExportError> {
    let read_error = |source| FoxgloveExportError::Read {
        path: input.to_owned(),
        source,
    };
    let mut reader = RecordingReader::open(input, mode).map_err(read_error)?;
    let mut last_log_ns = None;
    for message in reader.by_ref() {
        last_log_ns = Some(message.map_err(read_error)?.log_time_ns);
    }
    let recording = reader
        .metadata()
        .iter()
        .find(|record| record.name == "astron.recording");
    let frames = frames_of(input, recording)?;
    let recorded = recording.and_then(|record| record.entries.get(WALL_MINUS_MONOTONIC));
    let (offset_ns, clock) = match recorded {
        Some(value) => {
            let offset = value.parse::<i128>().map_err(|_| FoxgloveExportError::Metadata {
                path: input.to_owned(),
                key: WALL_MINUS_MONOTONIC.to_string(),
                value: value.clone(),
                why: "not an integer number of nanoseconds",
            })?;
            (offset, ClockSource::Recorded)
        }
        None => {
            let modified = std::fs::metadata(input)
                .and_then(|meta| meta.modified())
                .ok()
                .and_then(|time| time.duration_since(std::time::UNIX_EPOCH).ok())
                .map_or(0, |since| since.as_nanos() as i128);
            (
                modified - i128::from(last_log_ns.unwrap_or(0)),
                ClockSource::FileModified,
            )
        }
    };
    Ok(Prelude {
        frames,
        offset_ns,
        clock,
    })
}

/// The frame names and mountings the recorder wrote (`frame.*`, `mount.*`), defaults where
/// absent.
fn frames_of(
    input: &Path,
    recording: Option<&RecordedMetadata>,
) -> Result<FramesConfig, FoxgloveExportError> {
    let mut frames = FramesConfig::default();
    let Some(record) = recording else {
        return Ok(frames);
    };
    let entries = &record.entries;
    for (key, slot) in [
        ("frame.map", &mut frames.map),
        ("frame.odom", &mut frames.odom),
        ("frame.base", &mut frames.base),
        ("frame.laser", &mut frames.laser),
        ("frame.camera", &mut frames.camera),
    ] {
        if let Some(name) = entries.get(key) {
            slot.clone_from(name);
        }
    }
    for (key, slot) in [
        ("mount.laser", &mut frames.laser_mount),
        ("mount.camera", &mut frames.camera_mount),
    ] {
        let Some(value) = entries.get(key) else {
            continue;
        };
        // "<parent> <x> <y> <yaw>" (recorder::frames_metadata).
        let numbers: Option<Vec<f64>> = value
            .split_whitespace()
            .skip(1)
            .map(|n| n.parse().ok().filter(|v: &f64| v.is_finite()))
            .collect();
        match numbers.as_deref() {
            Some(&[x, y, yaw]) => *slot = [x, y, yaw],
            _ => {
                return Err(FoxgloveExportError::Metadata {
                    path: input.to_owned(),
                    key: key.to_string(),
                    value: value.clone(),
                    why: "expected \"<parent> <x> <y> <yaw>\" with finite numbers",
                })
            }
        }
    }
    Ok(frames)
}
