//! The recording reader: a streaming, checking MCAP reader for the files
//! [`super::RecordingWriter`] writes.
//!
//! It reads the file front to back, one record at a time, and checks as it goes: the magic, the
//! header first, every record's length against the bytes left, each chunk's CRC before any of
//! its messages is handed out, the data and summary section CRCs, the footer and the end magic.
//! Every error names the byte offset of the record at fault. Memory is bounded by the largest
//! record (one chunk).
//!
//! It is written here rather than taken from the `mcap` crate because replay needs what that
//! reader does not give: byte offsets in errors, and a salvage mode that stops cleanly at the
//! first damaged record of a file whose writer was killed. The tests check it against the
//! `mcap` crate's reader.

use core::fmt;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{self, BufReader, Read};
use std::path::Path;

use super::codec::{DecodeError, Payload};
use super::encoding::POSTCARD;
use super::topic::Topic;

/// MCAP's magic, at both ends of a file.
const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// Record opcodes (MCAP specification).
mod opcode {
    pub const HEADER: u8 = 0x01;
    pub const FOOTER: u8 = 0x02;
    pub const SCHEMA: u8 = 0x03;
    pub const CHANNEL: u8 = 0x04;
    pub const MESSAGE: u8 = 0x05;
    pub const CHUNK: u8 = 0x06;
    pub const METADATA: u8 = 0x0C;
    pub const DATA_END: u8 = 0x0F;

    /// True for the opcodes MCAP version 0 defines (header 0x01 to data end 0x0F) and the
    /// private range (0x80 and up), which a reader skips.
    pub fn is_defined(op: u8) -> bool {
        (HEADER..=DATA_END).contains(&op) || op >= 0x80
    }
}

/// Opcode and record length.
const RECORD_HEADER_BYTES: u64 = 9;

/// Longest record read from an input of unknown length (a corrupted length field must not
/// make the reader try to hold more than this).
const MAX_RECORD_BYTES: u64 = 1 << 32;

/// How the reader treats damage (a truncated file, a bad CRC, a malformed record).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReadMode {
    /// Damage is an error; a file is read only if it is complete and intact.
    Strict,
    /// Damage ends the messages quietly: the reader hands out every message before the first
    /// damaged record (whole chunks only; a chunk that fails its CRC or is cut off is dropped)
    /// and keeps the damage for [`RecordingReader::damage`]. Errors that are not damage (an
    /// unknown schema, a payload that does not decode) are still returned.
    Salvage,
}

/// A check that a CRC failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CrcSection {
    /// One chunk's records.
    Chunk,
    /// Everything before the data end record.
    Data,
    /// The summary section and the footer.
    Summary,
}

impl fmt::Display for CrcSection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            CrcSection::Chunk => "chunk",
            CrcSection::Data => "data section",
            CrcSection::Summary => "summary section",
        })
    }
}

/// Why a recording could not be read. `offset` is the byte offset in the file of the record
/// (or the magic) at fault.
#[derive(Debug)]
pub enum ReadError {
    /// Reading the input failed.
    Io(io::Error),
    /// The file does not start (or end) with the MCAP magic.
    BadMagic {
        /// Where the magic should be.
        offset: u64,
    },
    /// The file ends inside a record (damage).
    Truncated {
        /// Where the cut-off record starts.
        offset: u64,
    },
    /// The file ends between records, before the footer: its writer did not finish (damage).
    Unfinished {
        /// Where the file ends.
        offset: u64,
    },
    /// A record's content does not fit its length or breaks the MCAP rules (damage).
    Malformed {
        /// The record.
        offset: u64,
        /// What is wrong.
        what: &'static str,
    },
    /// A CRC does not match the bytes (damage).
    CrcMismatch {
        /// The record holding the CRC (the chunk, the data end record or the footer).
        offset: u64,
        /// What the CRC covers.
        section: CrcSection,
        /// CRC in the file.
        stored: u32,
        /// CRC of the bytes read.
        computed: u32,
    },
    /// A message names a channel the file has not defined (damage).
    UnknownChannel {
        /// The message record.
        offset: u64,
        /// The channel id.
        channel_id: u16,
    },
    /// A channel's topic is none of DESIGN.md §3.
    UnknownTopic {
        /// The channel record.
        offset: u64,
        /// The topic.
        topic: String,
    },
    /// A channel's schema is not the one this build reads for its topic (another wire type,
    /// or another version of it).
    UnknownSchema {
        /// The channel record.
        offset: u64,
        /// The topic.
        topic: Topic,
        /// The schema name in the file.
        schema: String,
    },
    /// A channel's message encoding is not postcard (a JSON export, say).
    UnsupportedEncoding {
        /// The channel record.
        offset: u64,
        /// The topic.
        topic: String,
        /// The message encoding in the file.
        encoding: String,
    },
    /// A chunk is compressed; recordings are written uncompressed.
    UnsupportedCompression {
        /// The chunk record.
        offset: u64,
        /// The compression in the file.
        compression: String,
    },
    /// A message's payload does not decode into its topic's wire type.
    Decode {
        /// The message record.
        offset: u64,
        /// The topic.
        topic: Topic,
        /// Why.
        error: DecodeError,
    },
    /// A message's log time is earlier than the previous message's.
    OutOfOrder {
        /// The message record.
        offset: u64,
        /// Its log time, nanoseconds.
        log_time_ns: u64,
        /// The previous message's log time, nanoseconds.
        previous_ns: u64,
    },
}

impl ReadError {
    /// Whether this is damage to the file (what [`ReadMode::Salvage`] stops at quietly), as
    /// opposed to an intact file this build cannot read or an I/O failure.
    pub fn is_damage(&self) -> bool {
        matches!(
            self,
            ReadError::BadMagic { .. }
                | ReadError::Truncated { .. }
                | ReadError::Unfinished { .. }
                | ReadError::Malformed { .. }
                | ReadError::CrcMismatch { .. }
                | ReadError::UnknownChannel { .. }
        )
    }

    /// The byte offset the error points at, if it points at one.
    pub fn offset(&self) -> Option<u64> {
        match self {
            ReadError::Io(_) => None,
            ReadError::BadMagic { offset }
            | ReadError::Truncated { offset }
            | ReadError::Unfinished { offset }
            | ReadError::Malformed { offset, .. }
            | ReadError::CrcMismatch { offset, .. }
            | ReadError::UnknownChannel { offset, .. }
            | ReadError::UnknownTopic { offset, .. }
            | ReadError::UnknownSchema { offset, .. }
            | ReadError::UnsupportedEncoding { offset, .. }
            | ReadError::UnsupportedCompression { offset, .. }
            | ReadError::Decode { offset, .. }
            | ReadError::OutOfOrder { offset, .. } => Some(*offset),
        }
    }
}

impl fmt::Display for ReadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ReadError::Io(error) => write!(f, "reading the recording: {error}"),
            ReadError::BadMagic { offset } => {
                write!(f, "byte {offset}: not an MCAP file (no MCAP magic)")
            }
            ReadError::Truncated { offset } => write!(
                f,
                "byte {offset}: the file ends inside this record (truncated)"
            ),
            ReadError::Unfinished { offset } => write!(
                f,
                "byte {offset}: the file ends without a footer (its writer did not finish)"
            ),
            ReadError::Malformed { offset, what } => write!(f, "byte {offset}: {what}"),
            ReadError::CrcMismatch {
                offset,
                section,
                stored,
                computed,
            } => write!(
                f,
                "byte {offset}: {section} CRC mismatch (stored {stored:08x}, computed {computed:08x})"
            ),
            ReadError::UnknownChannel { offset, channel_id } => {
                write!(f, "byte {offset}: message on undefined channel {channel_id}")
            }
            ReadError::UnknownTopic { offset, topic } => {
                write!(f, "byte {offset}: channel `{topic}` is not a known topic")
            }
            ReadError::UnknownSchema {
                offset,
                topic,
                schema,
            } => write!(
                f,
                "byte {offset}: channel `{topic}` has schema `{schema}`; this build reads `{}`",
                topic.type_name()
            ),
            ReadError::UnsupportedEncoding {
                offset,
                topic,
                encoding,
            } => write!(
                f,
                "byte {offset}: channel `{topic}` has message encoding `{encoding}`; recordings use `{POSTCARD}`"
            ),
            ReadError::UnsupportedCompression {
                offset,
                compression,
            } => write!(
                f,
                "byte {offset}: chunk compressed with `{compression}`; recordings are uncompressed"
            ),
            ReadError::Decode {
                offset,
                topic,
                error,
            } => write!(f, "byte {offset}: `{topic}` message: {error}"),
            ReadError::OutOfOrder {
                offset,
                log_time_ns,
                previous_ns,
            } => write!(
                f,
                "byte {offset}: log time {log_time_ns} ns is before the previous message's, {previous_ns} ns"
            ),
        }
    }
}

/// The message of each variant already holds its cause's (the I/O error, the decode error),
/// because most callers print an error with `{}`; a `source()` as well would make a printer
/// that walks the chain (anyhow's `{:#}`) say it twice.
impl std::error::Error for ReadError {}

/// One recorded message.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedMessage {
    /// Its topic.
    pub topic: Topic,
    /// MCAP log time: when the recorder received it, nanoseconds on the recorder's clock.
    pub log_time_ns: u64,
    /// MCAP publish time: the frame's stamp, nanoseconds.
    pub publish_time_ns: u64,
    /// MCAP sequence: the low 32 bits of the frame's sequence number.
    pub sequence: u32,
    /// Byte offset of the message record in the file.
    pub offset: u64,
    /// The decoded frame.
    pub payload: Payload,
}

/// One metadata record of a recording (MCAP metadata: a name and string pairs); the recorder
/// writes `astron.recording` when it starts and `astron.recorder` when it stops
/// (`fixtures/recordings/README.md`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordedMetadata {
    /// The record's name.
    pub name: String,
    /// Its entries.
    pub entries: BTreeMap<String, String>,
    /// Byte offset of the record in the file.
    pub offset: u64,
}

/// Where the reader is in the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stage {
    /// Nothing read yet.
    Start,
    /// In the data section.
    Data,
    /// The footer and end magic were read and checked.
    Complete,
    /// Stopped at an error or at damage.
    Stopped,
}

/// The records of the chunk being handed out.
#[derive(Debug, Default)]
struct Chunk {
    records: Vec<u8>,
    /// File offset of `records[0]`.
    offset: u64,
    /// Next record in `records`.
    position: usize,
}

/// Bounds-checked little-endian reads from a record body.
struct Fields<'a> {
    bytes: &'a [u8],
    position: usize,
}

impl<'a> Fields<'a> {
    fn new(bytes: &'a [u8]) -> Self {
        Self { bytes, position: 0 }
    }

    fn take(&mut self, count: usize) -> Option<&'a [u8]> {
        let end = self.position.checked_add(count)?;
        let taken = self.bytes.get(self.position..end)?;
        self.position = end;
        Some(taken)
    }

    fn u16(&mut self) -> Option<u16> {
        Some(u16::from_le_bytes(self.take(2)?.try_into().ok()?))
    }

    fn u32(&mut self) -> Option<u32> {
        Some(u32::from_le_bytes(self.take(4)?.try_into().ok()?))
    }

    fn u64(&mut self) -> Option<u64> {
        Some(u64::from_le_bytes(self.take(8)?.try_into().ok()?))
    }

    /// A `uint32` length and that many bytes.
    fn bytes32(&mut self) -> Option<&'a [u8]> {
        let len = self.u32()?;
        self.take(usize::try_from(len).ok()?)
    }

    fn string(&mut self) -> Option<&'a str> {
        core::str::from_utf8(self.bytes32()?).ok()
    }

    fn rest(&mut self) -> &'a [u8] {
        let rest = self.bytes.get(self.position..).unwrap_or_default();
        self.position = self.bytes.len();
        rest
    }
}

/// Reads a recording's messages in log-time order.
///
/// An iterator of `Result<RecordedMessage, ReadError>`; after the first error it ends. In
/// [`ReadMode::Salvage`] damage ends it without an error; [`RecordingReader::damage`] then says
/// where and what.
///
/// ```
/// use std::io::Cursor;
/// use perception_bridge::recording::{ReadMode, RecordingReader, RecordingWriter, WriterOptions};
/// use perception_bridge::wire::{CmdVel, Header};
///
/// let mut writer = RecordingWriter::new(Cursor::new(Vec::new()), WriterOptions::default())?;
/// let command = CmdVel { header: Header { stamp_ns: 1_000, seq: 1 }, vx: 0.2, wz: 0.0 };
/// writer.write(&command, 1_500)?;
/// let bytes = writer.finish()?.into_inner();
///
/// let messages: Vec<_> = RecordingReader::from_bytes(&bytes, ReadMode::Strict)
///     .collect::<Result<_, _>>()?;
/// assert_eq!(messages[0].log_time_ns, 1_500);
/// assert_eq!(messages[0].publish_time_ns, 1_000);
///
/// // Cut off before the footer: strict reading fails, naming the byte offset …
/// let cut = &bytes[..bytes.len() - 40];
/// let error = RecordingReader::from_bytes(cut, ReadMode::Strict).find_map(Result::err).unwrap();
/// assert!(error.is_damage() && error.offset().is_some());
/// // … salvage reading keeps the complete chunk.
/// let mut salvage = RecordingReader::from_bytes(cut, ReadMode::Salvage);
/// assert_eq!(salvage.by_ref().count(), 1);
/// assert!(salvage.damage().is_some());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct RecordingReader<R: Read> {
    input: R,
    mode: ReadMode,
    /// Bytes in the input, when known (a file): lets a bad record length fail at once.
    input_len: Option<u64>,
    /// Offset of the next byte of `input`.
    position: u64,
    stage: Stage,
    /// CRC of the data section so far, or of the summary section once past the data end.
    crc: crc32fast::Hasher,
    body: Vec<u8>,
    chunk: Chunk,
    /// Schema names by id.
    schemas: BTreeMap<u16, String>,
    /// Topics by channel id.
    channels: BTreeMap<u16, Topic>,
    last_log_time_ns: Option<u64>,
    summary_start: u64,
    damage: Option<ReadError>,
    metadata: Vec<RecordedMetadata>,
    /// Whether the footer points at a summary.
    has_summary: bool,
}

/// The largest recording [`RecordingReader::open`] opens, bytes (64 GiB: a day of the café
/// demo's topics is about 1 GiB).
pub const MAX_RECORDING_BYTES: u64 = 64 << 30;

impl RecordingReader<BufReader<File>> {
    /// Opens the recording at `path`: a regular file of at most [`MAX_RECORDING_BYTES`] (a
    /// FIFO, a device or a directory is refused at once instead of blocking or reading forever).
    pub fn open(path: &Path, mode: ReadMode) -> Result<Self, ReadError> {
        let file = planner::input_file::open_regular(path, MAX_RECORDING_BYTES).map_err(|error| {
            let kind = match &error {
                planner::input_file::InputFileError::Io { kind, .. } => *kind,
                _ => io::ErrorKind::InvalidInput,
            };
            ReadError::Io(io::Error::new(kind, error.to_string()))
        })?;
        let len = file.metadata().map_err(ReadError::Io)?.len();
        let mut reader = Self::new(BufReader::with_capacity(1 << 16, file), mode);
        reader.input_len = Some(len);
        Ok(reader)
    }
}

impl<'a> RecordingReader<&'a [u8]> {
    /// A reader of a recording in memory.
    pub fn from_bytes(bytes: &'a [u8], mode: ReadMode) -> Self {
        let mut reader = Self::new(bytes, mode);
        reader.input_len = Some(bytes.len() as u64);
        reader
    }
}

impl<R: Read> RecordingReader<R> {
    /// A reader of the recording `input` yields, from its first byte. Nothing is read until the
    /// first message is asked for.
    pub fn new(input: R, mode: ReadMode) -> Self {
        Self {
            input,
            mode,
            input_len: None,
            position: 0,
            stage: Stage::Start,
            crc: crc32fast::Hasher::new(),
            body: Vec::new(),
            chunk: Chunk::default(),
            schemas: BTreeMap::new(),
            channels: BTreeMap::new(),
            last_log_time_ns: None,
            summary_start: 0,
            damage: None,
            metadata: Vec::new(),
            has_summary: false,
        }
    }

    /// In [`ReadMode::Salvage`], the damage that ended the messages, if any.
    pub fn damage(&self) -> Option<&ReadError> {
        self.damage.as_ref()
    }

    /// [`RecordingReader::damage`], moved out.
    pub fn take_damage(&mut self) -> Option<ReadError> {
        self.damage.take()
    }

    /// The metadata records read so far, in file order (all of them once the messages are
    /// exhausted).
    pub fn metadata(&self) -> &[RecordedMetadata] {
        &self.metadata
    }

    /// Whether the file has a summary section: once [`RecordingReader::is_complete`], `false`
    /// means a file that ends with the seal a recorder leaves after each chunk (it was killed)
    /// rather than with the summary it writes when it stops.
    pub fn has_summary(&self) -> bool {
        self.has_summary
    }

    /// Whether the whole file was read and checked, footer and end magic included.
    pub fn is_complete(&self) -> bool {
        self.stage == Stage::Complete
    }

    /// The next message, `Ok(None)` at the end of the file.
    fn advance(&mut self) -> Result<Option<RecordedMessage>, ReadError> {
        if self.stage == Stage::Start {
            self.read_start()?;
        }
        loop {
            if let Some(message) = self.next_in_chunk()? {
                return Ok(Some(message));
            }
            let (op, offset) = self.read_record()?;
            match op {
                opcode::CHUNK => self.open_chunk(offset)?,
                opcode::METADATA => self.read_metadata(offset)?,
                opcode::SCHEMA | opcode::CHANNEL | opcode::MESSAGE => {
                    let body = std::mem::take(&mut self.body);
                    let message = self.inner_record(op, offset, &body);
                    self.body = body;
                    if let Some(message) = message? {
                        return Ok(Some(message));
                    }
                }
                opcode::DATA_END => {
                    self.read_summary_and_footer(offset)?;
                    return Ok(None);
                }
                opcode::HEADER => {
                    return Err(ReadError::Malformed {
                        offset,
                        what: "a second header record",
                    })
                }
                opcode::FOOTER => {
                    return Err(ReadError::Malformed {
                        offset,
                        what: "footer before the data end record",
                    })
                }
                // In salvage, a record of an opcode no MCAP version defines is a damaged opcode
                // byte: the record it hides (a chunk, perhaps with channel definitions) is
                // lost, and the messages after it are not a prefix of the recording any more.
                op if self.mode == ReadMode::Salvage && !opcode::is_defined(op) => {
                    return Err(ReadError::Malformed {
                        offset,
                        what: "a record of an undefined opcode",
                    })
                }
                // Message indexes, attachments, private records.
                _ => {}
            }
        }
    }

    /// The magic and the header record.
    fn read_start(&mut self) -> Result<(), ReadError> {
        let mut magic = [0u8; 8];
        let got = self.read_up_to(&mut magic)?;
        if got < magic.len() || &magic != MAGIC {
            return Err(ReadError::BadMagic { offset: 0 });
        }
        self.crc.update(&magic);
        self.stage = Stage::Data;
        match self.read_record()? {
            (opcode::HEADER, _) => Ok(()),
            (_, offset) => Err(ReadError::Malformed {
                offset,
                what: "the first record is not a header",
            }),
        }
    }

    /// Reads into `buf` until it is full or the input ends; the count read.
    fn read_up_to(&mut self, buf: &mut [u8]) -> Result<usize, ReadError> {
        let mut filled = 0;
        while filled < buf.len() {
            match self.input.read(&mut buf[filled..]) {
                Ok(0) => break,
                Ok(count) => filled += count,
                Err(error) if error.kind() == io::ErrorKind::Interrupted => {}
                Err(error) => return Err(ReadError::Io(error)),
            }
        }
        self.position += filled as u64;
        Ok(filled)
    }

    /// Reads one top-level record's opcode and length, and its body into `self.body`; the
    /// record header and offset. Adds nothing to the running CRC: callers decide.
    fn read_frame(&mut self) -> Result<([u8; RECORD_HEADER_BYTES as usize], u64), ReadError> {
        let offset = self.position;
        let mut head = [0u8; RECORD_HEADER_BYTES as usize];
        let got = self.read_up_to(&mut head)?;
        if got == 0 {
            return Err(ReadError::Unfinished { offset });
        }
        if got < head.len() {
            return Err(ReadError::Truncated { offset });
        }
        let len = u64::from_le_bytes(head[1..].try_into().unwrap_or_default());
        let left = self.input_len.map_or(MAX_RECORD_BYTES, |input_len| {
            input_len.saturating_sub(self.position)
        });
        if len > left {
            return Err(if self.input_len.is_some() {
                ReadError::Truncated { offset }
            } else {
                ReadError::Malformed {
                    offset,
                    what: "record length over the limit",
                }
            });
        }
        self.body.clear();
        let read = (&mut self.input)
            .take(len)
            .read_to_end(&mut self.body)
            .map_err(ReadError::Io)?;
        self.position += read as u64;
        if (read as u64) < len {
            return Err(ReadError::Truncated { offset });
        }
        Ok((head, offset))
    }

    /// Reads one data-section record into `self.body`: its opcode and offset. Adds its bytes
    /// to the data-section CRC, unless it is the data end record, which ends the section.
    fn read_record(&mut self) -> Result<(u8, u64), ReadError> {
        let (head, offset) = self.read_frame()?;
        if head[0] != opcode::DATA_END {
            self.crc.update(&head);
            self.crc.update(&self.body);
        }
        Ok((head[0], offset))
    }

    /// Checks the chunk record in `self.body` and makes its records the ones handed out next.
    fn open_chunk(&mut self, offset: u64) -> Result<(), ReadError> {
        let malformed = |what| ReadError::Malformed { offset, what };
        let mut fields = Fields::new(&self.body);
        let (Some(_start), Some(_end), Some(uncompressed_size), Some(uncompressed_crc)) =
            (fields.u64(), fields.u64(), fields.u64(), fields.u32())
        else {
            return Err(malformed("chunk header cut short"));
        };
        let compression = fields
            .string()
            .ok_or(malformed("chunk compression is not a string"))?;
        if !compression.is_empty() {
            return Err(ReadError::UnsupportedCompression {
                offset,
                compression: compression.to_owned(),
            });
        }
        let records = fields
            .u64()
            .and_then(|size| fields.take(usize::try_from(size).ok()?))
            .ok_or(malformed("chunk records longer than the chunk"))?;
        if records.len() as u64 != uncompressed_size {
            return Err(malformed("uncompressed chunk size differs from its records"));
        }
        if uncompressed_crc != 0 {
            let computed = crc32fast::hash(records);
            if computed != uncompressed_crc {
                return Err(ReadError::CrcMismatch {
                    offset,
                    section: CrcSection::Chunk,
                    stored: uncompressed_crc,
                    computed,
                });
            }
        }
        let records_start = fields.position - records.len();
        self.chunk.records.clear();
        self.chunk.records.extend_from_slice(records);
        self.chunk.offset = offset + RECORD_HEADER_BYTES + records_start as u64;
        self.chunk.position = 0;
        Ok(())
    }

    /// Keeps the metadata record in `self.body`.
    fn read_metadata(&mut self, offset: u64) -> Result<(), ReadError> {
        let malformed = |what| ReadError::Malformed { offset, what };
        let mut fields = Fields::new(&self.body);
        let (Some(name), Some(pairs)) = (fields.string(), fields.bytes32()) else {
            return Err(malformed("metadata record does not fit its length"));
        };
        let name = name.to_owned();
        let mut pairs = Fields::new(pairs);
        let mut entries = BTreeMap::new();
        while pairs.position < pairs.bytes.len() {
            let (Some(key), Some(value)) = (pairs.string(), pairs.string()) else {
                return Err(malformed("metadata entries do not fit their length"));
            };
            entries.insert(key.to_owned(), value.to_owned());
        }
        self.metadata.push(RecordedMetadata {
            name,
            entries,
            offset,
        });
        Ok(())
    }

    /// The next message of the open chunk, `None` when it has no more.
    fn next_in_chunk(&mut self) -> Result<Option<RecordedMessage>, ReadError> {
        let chunk = std::mem::take(&mut self.chunk);
        let mut position = chunk.position;
        let result = loop {
            let Some(rest) = chunk.records.get(position..).filter(|rest| !rest.is_empty()) else {
                break Ok(None);
            };
            let offset = chunk.offset + position as u64;
            let mut fields = Fields::new(rest);
            let (Some(op), Some(len)) = (fields.take(1), fields.u64()) else {
                break Err(ReadError::Malformed {
                    offset,
                    what: "record header cut short in chunk",
                });
            };
            let Some(body) = usize::try_from(len).ok().and_then(|len| fields.take(len)) else {
                break Err(ReadError::Malformed {
                    offset,
                    what: "record longer than its chunk",
                });
            };
            position += fields.position;
            match self.inner_record(op[0], offset, body) {
                Ok(Some(message)) => break Ok(Some(message)),
                Ok(None) => {}
                Err(error) => break Err(error),
            }
        };
        self.chunk = Chunk { position, ..chunk };
        result
    }

    /// A schema, channel or message record (in a chunk or not); the message, if it is one.
    fn inner_record(
        &mut self,
        op: u8,
        offset: u64,
        body: &[u8],
    ) -> Result<Option<RecordedMessage>, ReadError> {
        let mut fields = Fields::new(body);
        match op {
            opcode::SCHEMA => {
                let (Some(id), Some(name), Some(_encoding), Some(_data)) =
                    (fields.u16(), fields.string(), fields.string(), fields.bytes32())
                else {
                    return Err(ReadError::Malformed {
                        offset,
                        what: "schema record does not fit its length",
                    });
                };
                if id == 0 {
                    return Err(ReadError::Malformed {
                        offset,
                        what: "schema id 0",
                    });
                }
                self.schemas.insert(id, name.to_owned());
                Ok(None)
            }
            opcode::CHANNEL => {
                let (Some(id), Some(schema_id), Some(topic), Some(encoding), Some(_metadata)) = (
                    fields.u16(),
                    fields.u16(),
                    fields.string(),
                    fields.string(),
                    fields.bytes32(),
                ) else {
                    return Err(ReadError::Malformed {
                        offset,
                        what: "channel record does not fit its length",
                    });
                };
                let Some(known) = Topic::from_name(topic) else {
                    return Err(ReadError::UnknownTopic {
                        offset,
                        topic: topic.to_owned(),
                    });
                };
                let Some(schema) = self.schemas.get(&schema_id) else {
                    return Err(ReadError::UnknownSchema {
                        offset,
                        topic: known,
                        schema: String::new(),
                    });
                };
                if schema != known.type_name() {
                    return Err(ReadError::UnknownSchema {
                        offset,
                        topic: known,
                        schema: schema.clone(),
                    });
                }
                if encoding != POSTCARD {
                    return Err(ReadError::UnsupportedEncoding {
                        offset,
                        topic: topic.to_owned(),
                        encoding: encoding.to_owned(),
                    });
                }
                if let Some(previous) = self.channels.insert(id, known) {
                    if previous != known {
                        return Err(ReadError::Malformed {
                            offset,
                            what: "channel id redefined with another topic",
                        });
                    }
                }
                Ok(None)
            }
            opcode::MESSAGE => {
                let (Some(channel_id), Some(sequence), Some(log_time_ns), Some(publish_time_ns)) =
                    (fields.u16(), fields.u32(), fields.u64(), fields.u64())
                else {
                    return Err(ReadError::Malformed {
                        offset,
                        what: "message record header cut short",
                    });
                };
                let Some(&topic) = self.channels.get(&channel_id) else {
                    return Err(ReadError::UnknownChannel { offset, channel_id });
                };
                if let Some(previous_ns) = self.last_log_time_ns {
                    if log_time_ns < previous_ns {
                        return Err(ReadError::OutOfOrder {
                            offset,
                            log_time_ns,
                            previous_ns,
                        });
                    }
                }
                let payload = Payload::decode(topic, fields.rest()).map_err(|error| ReadError::Decode {
                    offset,
                    topic,
                    error,
                })?;
                self.last_log_time_ns = Some(log_time_ns);
                Ok(Some(RecordedMessage {
                    topic,
                    log_time_ns,
                    publish_time_ns,
                    sequence,
                    offset,
                    payload,
                }))
            }
            _ => Ok(None),
        }
    }

    /// From the data end record (in `self.body`, at `offset`) to the end magic.
    fn read_summary_and_footer(&mut self, offset: u64) -> Result<(), ReadError> {
        let stored = Fields::new(&self.body).u32().ok_or(ReadError::Malformed {
            offset,
            what: "data end record cut short",
        })?;
        let computed = std::mem::replace(&mut self.crc, crc32fast::Hasher::new()).finalize();
        if stored != 0 && stored != computed {
            return Err(ReadError::CrcMismatch {
                offset,
                section: CrcSection::Data,
                stored,
                computed,
            });
        }
        self.summary_start = self.position;
        // Summary records (schemas, channels, statistics, indexes) repeat what the data
        // section said; they are only framed and CRC-checked here.
        let (footer_offset, summary_start, summary_crc) = loop {
            let (head, offset) = self.read_frame()?;
            self.crc.update(&head);
            if head[0] != opcode::FOOTER {
                self.crc.update(&self.body);
                continue;
            }
            let mut fields = Fields::new(&self.body);
            let (Some(summary_start), Some(_summary_offset_start), Some(summary_crc)) =
                (fields.u64(), fields.u64(), fields.u32())
            else {
                return Err(ReadError::Malformed {
                    offset,
                    what: "footer cut short",
                });
            };
            self.crc.update(&self.body[..16]);
            break (offset, summary_start, summary_crc);
        };
        self.has_summary = summary_start != 0;
        if summary_start != 0 {
            if summary_start != self.summary_start {
                return Err(ReadError::Malformed {
                    offset: footer_offset,
                    what: "footer's summary start is not where the summary starts",
                });
            }
            let computed = std::mem::replace(&mut self.crc, crc32fast::Hasher::new()).finalize();
            if summary_crc != 0 && summary_crc != computed {
                return Err(ReadError::CrcMismatch {
                    offset: footer_offset,
                    section: CrcSection::Summary,
                    stored: summary_crc,
                    computed,
                });
            }
        }
        let magic_offset = self.position;
        let mut magic = [0u8; 8];
        let got = self.read_up_to(&mut magic)?;
        if got < magic.len() {
            return Err(ReadError::Truncated { offset: magic_offset });
        }
        if &magic != MAGIC {
            return Err(ReadError::BadMagic { offset: magic_offset });
        }
        let mut extra = [0u8; 1];
        if self.read_up_to(&mut extra)? != 0 {
            return Err(ReadError::Malformed {
                offset: magic_offset + 8,
                what: "bytes after the end magic",
            });
        }
        self.stage = Stage::Complete;
        Ok(())
    }
}

impl<R: Read> Iterator for RecordingReader<R> {
    type Item = Result<RecordedMessage, ReadError>;

    fn next(&mut self) -> Option<Self::Item> {
        if matches!(self.stage, Stage::Complete | Stage::Stopped) {
            return None;
        }
        match self.advance() {
            Ok(Some(message)) => Some(Ok(message)),
            Ok(None) => {
                self.stage = Stage::Complete;
                None
            }
            Err(error) => {
                self.stage = Stage::Stopped;
                if self.mode == ReadMode::Salvage && error.is_damage() {
                    self.damage = Some(error);
                    None
                } else {
                    Some(Err(error))
                }
            }
        }
    }
}
