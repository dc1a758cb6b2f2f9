//! Recording files: every topic of DESIGN.md §3 written to and read from MCAP (DESIGN.md §4).
//!
//! A recording has one MCAP channel per topic ([`Topic::name`], `perception/scan`), whose
//! schema is named by the wire type's versioned type name ([`Topic::type_name`],
//! `astron.ScanFrame.v1`, schema encoding `postcard`, schema data a text description of the
//! layout). Messages are postcard-encoded ([`WireMessage`]): only the used entries of the fixed
//! arrays, no padding. Log time is when the recorder received the frame, publish time is the
//! frame's stamp. `fixtures/recordings/README.md` describes the layout for other tools.
//!
//! - [`RecordingWriter`] writes frames as they arrive, closing and flushing a chunk every
//!   1 MiB or 1 s of receive time. After each closed chunk the file ends with a data end record
//!   and a footer (a *seal*, overwritten by the next chunk), so a recorder killed mid-run leaves
//!   a complete MCAP of every closed chunk that any MCAP reader reads. It never overwrites a
//!   recording unless asked to ([`RecordingWriter::create_unused`] goes on in `run.1.mcap`).
//!   Memory is bounded by two copies of a chunk.
//! - [`SequenceGaps`] counts the frames lost between a publisher and the recorder from the
//!   sequence numbers in their headers.
//! - [`RecordingReader`] hands the messages back in log-time order, decoded and validated. A
//!   damaged file (cut off, a CRC mismatch, a malformed record) is an error naming the byte
//!   offset ([`ReadMode::Strict`]) or the end of the valid prefix ([`ReadMode::Salvage`]); a
//!   schema this build does not know is an error naming it.
//! - [`export_json`] rewrites a recording as JSON-encoded MCAP with JSON schemas.
//!
//! Invariants: a recording holds only frames that pass their wire type's validation (the
//! writer refuses others, the reader checks again); the same frames with the same receive
//! times give byte-identical files; no input makes the reader or a decoder panic.
//!
//! ```
//! use std::io::Cursor;
//! use perception_bridge::recording::{Payload, ReadMode, RecordingReader, RecordingWriter, Topic, WriterOptions};
//! use perception_bridge::wire::{Header, PoseFrame};
//!
//! let mut writer = RecordingWriter::new(Cursor::new(Vec::new()), WriterOptions::default())?;
//! for seq in 1..=3 {
//!     let pose = PoseFrame { header: Header { stamp_ns: seq * 100_000_000, seq }, x: 1.0, y: 2.0, yaw: 0.5 };
//!     writer.write(&pose, seq * 100_000_000 + 2_000_000)?;
//! }
//! let bytes = writer.finish()?.into_inner();
//!
//! for message in RecordingReader::from_bytes(&bytes, ReadMode::Strict) {
//!     let message = message?;
//!     assert_eq!(message.topic, Topic::Pose);
//!     let Payload::Pose(pose) = message.payload else { unreachable!() };
//!     assert_eq!(message.publish_time_ns, pose.header.stamp_ns);
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod codec;
mod encoding;
mod export;
mod gaps;
mod reader;
mod schema;
mod seal;
mod topic;
mod writer;

pub use codec::{DecodeError, EncodeError, Payload, WireMessage};
pub use encoding::{JSON, JSON_SCHEMA, LIBRARY, POSTCARD, PROFILE};
pub use export::{
    export_json, export_json_with, recorded_time, ExportError, ExportSchema, ExportSummary, ExportTime,
    ExportWriter, JsonChannels,
};
pub use gaps::{SequenceGaps, SequenceStep, MAX_PUBLISHERS_PER_TOPIC};
pub use reader::{CrcSection, ReadError, ReadMode, RecordedMessage, RecordedMetadata, RecordingReader};
pub use topic::Topic;
pub use writer::{
    continuation_path, RecordingWriter, WriteError, WriterOptions, WriterStats, MAX_CONTINUATIONS,
};

/// The postcard schema text (a recording's schema data) of `topic`.
pub fn postcard_schema(topic: Topic) -> String {
    schema::postcard_schema(topic)
}

/// The JSON schema (an export's schema data) of `topic`.
pub fn json_schema(topic: Topic) -> serde_json::Value {
    schema::json_schema(topic)
}
