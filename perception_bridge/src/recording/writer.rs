//! The recording writer: wire frames in, an MCAP file out, flushed chunk by chunk, a complete
//! MCAP file after every closed chunk.

use core::fmt;
use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::{self, BufWriter, Seek, Write};
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata};
use mcap::WriteOptions;

use super::codec::{EncodeError, Payload, WireMessage};
use super::encoding::{LIBRARY, POSTCARD, PROFILE};
use super::schema::postcard_schema;
use super::seal::SealedOutput;
use super::topic::Topic;
use crate::wire::Header;

/// Continuation files [`RecordingWriter::create_unused`] tries before it gives up.
pub const MAX_CONTINUATIONS: u32 = 9_999;

/// When the writer closes a chunk. A closed chunk is written out, followed by a seal that makes
/// the file a complete MCAP (`seal`), and flushed, so it survives the recorder being killed; an
/// open one does not.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WriterOptions {
    /// Close the chunk once its messages take this many bytes.
    pub chunk_bytes: u64,
    /// Close the chunk once it has been open this long, in receive time (nanoseconds).
    pub chunk_interval_ns: u64,
}

impl Default for WriterOptions {
    /// 1 MiB or 1 s, whichever comes first.
    fn default() -> Self {
        Self {
            chunk_bytes: 1 << 20,
            chunk_interval_ns: 1_000_000_000,
        }
    }
}

/// Why a frame or the file could not be written.
#[derive(Debug)]
pub enum WriteError {
    /// The frame fails validation; nothing was written and the writer can go on.
    Encode {
        /// The frame's topic.
        topic: Topic,
        /// Why.
        error: EncodeError,
    },
    /// A receive time earlier than the previous one; nothing was written and the writer can go
    /// on. Messages must arrive in receive-time order so that readers get them in log-time
    /// order.
    ReceiveTimeWentBack {
        /// The frame's topic.
        topic: Topic,
        /// The previous receive time, nanoseconds.
        previous_ns: u64,
        /// The rejected receive time, nanoseconds.
        receive_ns: u64,
    },
    /// Writing the file failed; the file is readable up to its last closed chunk.
    Io(io::Error),
    /// The file to create exists, and this writer never overwrites one (see
    /// [`RecordingWriter::create_new`]).
    Exists(PathBuf),
    /// `OUT`, `OUT.1`, … up to [`MAX_CONTINUATIONS`] all exist.
    NoFreeName(PathBuf),
    /// The MCAP writer failed; the file is readable up to its last closed chunk.
    Mcap(mcap::McapError),
}

impl fmt::Display for WriteError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            WriteError::Encode { topic, error } => write!(f, "{topic}: {error}"),
            WriteError::ReceiveTimeWentBack {
                topic,
                previous_ns,
                receive_ns,
            } => write!(
                f,
                "{topic}: receive time {receive_ns} ns is before the previous one, {previous_ns} ns"
            ),
            WriteError::Io(error) => write!(f, "writing the recording: {error}"),
            WriteError::Exists(path) => {
                write!(f, "{} exists; a recording is never overwritten", path.display())
            }
            WriteError::NoFreeName(path) => write!(
                f,
                "{} and its continuations up to number {MAX_CONTINUATIONS} all exist",
                path.display()
            ),
            WriteError::Mcap(error) => write!(f, "writing the recording: {error}"),
        }
    }
}

impl std::error::Error for WriteError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            WriteError::Encode { error, .. } => Some(error),
            WriteError::Io(error) => Some(error),
            WriteError::Mcap(error) => Some(error),
            WriteError::ReceiveTimeWentBack { .. } | WriteError::Exists(_) | WriteError::NoFreeName(_) => {
                None
            }
        }
    }
}

impl From<io::Error> for WriteError {
    fn from(error: io::Error) -> Self {
        WriteError::Io(error)
    }
}

impl From<mcap::McapError> for WriteError {
    fn from(error: mcap::McapError) -> Self {
        WriteError::Mcap(error)
    }
}

/// What a writer has written so far.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct WriterStats {
    /// Messages written (in closed and open chunks).
    pub messages: u64,
    /// Chunks closed and flushed.
    pub chunks: u64,
    /// Encoded payload bytes written.
    pub payload_bytes: u64,
}

/// The chunk being filled.
#[derive(Debug, Clone, Copy)]
struct OpenChunk {
    first_receive_ns: u64,
    bytes: u64,
}

/// Writes a recording: one MCAP channel per topic, postcard messages, log time = receive time,
/// publish time = the frame's stamp.
///
/// Memory is bounded by two copies of one chunk (the MCAP writer buffers the open chunk, and the
/// output holds the closed one until it is written with its seal) plus one chunk index per
/// closed chunk. The same frames with the same receive times give the same bytes, whatever the
/// machine. After every closed chunk the file is a complete MCAP without a summary (a data end
/// record and a footer follow the chunk); [`RecordingWriter::finish`] writes the summary over
/// that ending.
///
/// ```
/// use std::io::Cursor;
/// use perception_bridge::recording::{RecordingWriter, WriterOptions};
/// use perception_bridge::wire::{CmdVel, Header};
///
/// let mut writer = RecordingWriter::new(Cursor::new(Vec::new()), WriterOptions::default())?;
/// let command = CmdVel { header: Header { stamp_ns: 1_000, seq: 1 }, vx: 0.2, wz: 0.0 };
/// writer.write(&command, 1_500)?; // received 500 ns after its stamp
/// let bytes = writer.finish()?.into_inner();
/// assert!(bytes.starts_with(b"\x89MCAP0\r\n"));
/// # Ok::<(), perception_bridge::recording::WriteError>(())
/// ```
pub struct RecordingWriter<W: Write + Seek> {
    mcap: mcap::Writer<SealedOutput<W>>,
    options: WriterOptions,
    /// MCAP channel id of each topic, once its first message was written.
    channels: [Option<u16>; Topic::COUNT],
    scratch: Vec<u8>,
    chunk: Option<OpenChunk>,
    last_receive_ns: Option<u64>,
    stats: WriterStats,
}

impl RecordingWriter<BufWriter<File>> {
    /// Creates the file at `path`, **truncating** one that exists, and writes the MCAP header.
    /// For outputs that are remade on purpose (replayed commands); a recorder uses
    /// [`RecordingWriter::create_new`] or [`RecordingWriter::create_unused`].
    pub fn create(path: &Path, options: WriterOptions) -> Result<Self, WriteError> {
        let file = File::create(path)?;
        Self::new(BufWriter::with_capacity(1 << 16, file), options)
    }

    /// Creates the file at `path` and writes the MCAP header; [`WriteError::Exists`] if there
    /// is a file there already (checked and created in one step, `O_EXCL`).
    pub fn create_new(path: &Path, options: WriterOptions) -> Result<Self, WriteError> {
        let file = match OpenOptions::new().write(true).create_new(true).open(path) {
            Ok(file) => file,
            Err(error) if error.kind() == io::ErrorKind::AlreadyExists => {
                return Err(WriteError::Exists(path.to_owned()))
            }
            Err(error) => return Err(WriteError::Io(error)),
        };
        Self::new(BufWriter::with_capacity(1 << 16, file), options)
    }

    /// Creates `path`, or, if it exists, the first of its continuations
    /// ([`continuation_path`]: `run.mcap` → `run.1.mcap`, `run.2.mcap`, …) that does not;
    /// returns the writer and the file it writes. Nothing is ever overwritten: a recorder
    /// restarted with the same output goes on in a new file.
    pub fn create_unused(path: &Path, options: WriterOptions) -> Result<(Self, PathBuf), WriteError> {
        for number in 0..=MAX_CONTINUATIONS {
            let candidate = continuation_path(path, number);
            match Self::create_new(&candidate, options) {
                Ok(writer) => return Ok((writer, candidate)),
                Err(WriteError::Exists(_)) => {}
                Err(error) => return Err(error),
            }
        }
        Err(WriteError::NoFreeName(path.to_owned()))
    }
}

/// The `number`th continuation of `path`: the number goes before the extension
/// (`run.mcap`, 2 → `run.2.mcap`; `run` → `run.2`); 0 is `path` itself.
///
/// ```
/// use std::path::Path;
/// use perception_bridge::recording::continuation_path;
///
/// assert_eq!(continuation_path(Path::new("out/run.mcap"), 0), Path::new("out/run.mcap"));
/// assert_eq!(continuation_path(Path::new("out/run.mcap"), 1), Path::new("out/run.1.mcap"));
/// assert_eq!(continuation_path(Path::new("out/run"), 2), Path::new("out/run.2"));
/// ```
pub fn continuation_path(path: &Path, number: u32) -> PathBuf {
    if number == 0 {
        return path.to_owned();
    }
    let stem = path.file_stem().unwrap_or_default().to_string_lossy();
    let name = match path.extension() {
        Some(extension) => format!("{stem}.{number}.{}", extension.to_string_lossy()),
        None => format!("{stem}.{number}"),
    };
    path.with_file_name(name)
}

impl<W: Write + Seek> RecordingWriter<W> {
    /// A writer on `output`, which should be empty; writes the MCAP header.
    pub fn new(output: W, options: WriterOptions) -> Result<Self, WriteError> {
        let mcap_options = WriteOptions::new()
            .profile(PROFILE)
            .library(LIBRARY)
            .compression(None)
            // Chunks close when this writer says so (`flush`), never mid-way by the MCAP
            // writer's own size rule, so every closed chunk is also flushed (and sealed).
            .chunk_size(None)
            // Buffer the open chunk and write it whole: a killed recorder leaves no
            // half-patched chunk header, and the output only ever writes at its end.
            .disable_seeking(true);
        let mut mcap = mcap_options.create(SealedOutput::new(output))?;
        // Sealed at once: a recorder killed before its first chunk leaves an empty, valid file.
        mcap.flush()?;
        Ok(Self {
            mcap,
            options,
            channels: [None; Topic::COUNT],
            scratch: Vec::with_capacity(16 << 10),
            chunk: None,
            last_receive_ns: None,
            stats: WriterStats::default(),
        })
    }

    /// Writes one frame received at `receive_ns` (monotonic nanoseconds, the same clock for
    /// every call). Closes the chunk first if it has been open for
    /// [`WriterOptions::chunk_interval_ns`], and after the frame if it has grown to
    /// [`WriterOptions::chunk_bytes`].
    pub fn write<M: WireMessage>(&mut self, frame: &M, receive_ns: u64) -> Result<(), WriteError> {
        self.check_receive_time(M::TOPIC, receive_ns)?;
        self.scratch.clear();
        frame
            .encode(&mut self.scratch)
            .map_err(|error| WriteError::Encode {
                topic: M::TOPIC,
                error,
            })?;
        self.write_encoded(M::TOPIC, frame.header(), receive_ns)
    }

    /// [`RecordingWriter::write`] for a frame of any topic.
    pub fn write_payload(&mut self, payload: &Payload, receive_ns: u64) -> Result<(), WriteError> {
        let topic = payload.topic();
        self.check_receive_time(topic, receive_ns)?;
        self.scratch.clear();
        payload
            .encode(&mut self.scratch)
            .map_err(|error| WriteError::Encode { topic, error })?;
        self.write_encoded(topic, payload.header(), receive_ns)
    }

    /// Closes the open chunk if it has been open for [`WriterOptions::chunk_interval_ns`] at
    /// `now_ns` (the receive clock). A recorder calls this when no frame arrived for a while,
    /// so a quiet period does not leave data in an open chunk.
    pub fn flush_if_due(&mut self, now_ns: u64) -> Result<(), WriteError> {
        if let Some(chunk) = self.chunk {
            if now_ns.saturating_sub(chunk.first_receive_ns) >= self.options.chunk_interval_ns {
                self.flush()?;
            }
        }
        Ok(())
    }

    /// Writes a metadata record `name` with `entries` (MCAP metadata: string keys and values)
    /// after the chunks so far; closes the open chunk first. Readers find it in the data
    /// section and, once the writer finishes, through the summary's metadata index.
    pub fn write_metadata(
        &mut self,
        name: &str,
        entries: BTreeMap<String, String>,
    ) -> Result<(), WriteError> {
        if self.chunk.take().is_some() {
            self.stats.chunks += 1;
        }
        self.mcap.write_metadata(&Metadata {
            name: name.to_owned(),
            metadata: entries,
        })?;
        self.mcap.flush()?;
        Ok(())
    }

    /// Closes the open chunk (if any) and flushes the output.
    pub fn flush(&mut self) -> Result<(), WriteError> {
        self.mcap.flush()?;
        if self.chunk.take().is_some() {
            self.stats.chunks += 1;
        }
        Ok(())
    }

    /// What was written so far.
    pub fn stats(&self) -> WriterStats {
        self.stats
    }

    /// Closes the last chunk, writes the summary (schemas, channels, statistics, chunk
    /// indexes) and the footer, flushes, and hands the output back.
    pub fn finish(mut self) -> Result<W, WriteError> {
        if self.chunk.is_some() {
            self.stats.chunks += 1;
        }
        self.mcap.finish()?;
        let mut output = self.mcap.into_inner().into_inner()?;
        output.flush()?;
        Ok(output)
    }

    fn check_receive_time(&self, topic: Topic, receive_ns: u64) -> Result<(), WriteError> {
        match self.last_receive_ns {
            Some(previous_ns) if receive_ns < previous_ns => Err(WriteError::ReceiveTimeWentBack {
                topic,
                previous_ns,
                receive_ns,
            }),
            _ => Ok(()),
        }
    }

    /// Writes `self.scratch` as the message.
    fn write_encoded(&mut self, topic: Topic, header: Header, receive_ns: u64) -> Result<(), WriteError> {
        self.flush_if_due(receive_ns)?;
        let channel_id = self.channel(topic)?;
        self.mcap.write_to_known_channel(
            &MessageHeader {
                channel_id,
                // MCAP's sequence is 32 bits; the full sequence number is in the payload.
                sequence: header.seq as u32,
                log_time: receive_ns,
                publish_time: header.stamp_ns,
            },
            &self.scratch,
        )?;
        self.last_receive_ns = Some(receive_ns);
        self.stats.messages += 1;
        self.stats.payload_bytes += self.scratch.len() as u64;
        // Opcode, record length, channel id, sequence, log time, publish time.
        let record_bytes = 1 + 8 + 2 + 4 + 8 + 8 + self.scratch.len() as u64;
        let chunk = self.chunk.get_or_insert(OpenChunk {
            first_receive_ns: receive_ns,
            bytes: 0,
        });
        chunk.bytes += record_bytes;
        if chunk.bytes >= self.options.chunk_bytes {
            self.flush()?;
        }
        Ok(())
    }

    /// The channel of `topic`, adding its schema and channel on first use.
    fn channel(&mut self, topic: Topic) -> Result<u16, WriteError> {
        if let Some(id) = self.channels[topic.index()] {
            return Ok(id);
        }
        let schema = postcard_schema(topic);
        let schema_id = self
            .mcap
            .add_schema(topic.type_name(), POSTCARD, schema.as_bytes())?;
        let id = self.mcap.add_channel(
            schema_id,
            topic.name(),
            POSTCARD,
            &std::collections::BTreeMap::new(),
        )?;
        self.channels[topic.index()] = Some(id);
        Ok(id)
    }
}
