//! `astron export`: a recording rewritten as JSON-encoded MCAP, with a JSON schema per
//! channel, for general viewers.

use core::fmt;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use mcap::records::MessageHeader;
use mcap::WriteOptions;

use super::encoding::{JSON, JSON_SCHEMA, LIBRARY, PROFILE};
use super::reader::{ReadError, ReadMode, RecordedMessage, RecordingReader};
use super::schema::json_schema;
use super::topic::Topic;
use super::writer::WriteError;

/// Why an export failed.
#[derive(Debug)]
pub enum ExportError {
    /// Reading the recording failed.
    Read(ReadError),
    /// Writing the export failed.
    Write(WriteError),
}

impl fmt::Display for ExportError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ExportError::Read(error) => write!(f, "{error}"),
            ExportError::Write(error) => write!(f, "{error}"),
        }
    }
}

impl std::error::Error for ExportError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ExportError::Read(error) => Some(error),
            ExportError::Write(error) => Some(error),
        }
    }
}

impl From<mcap::McapError> for ExportError {
    fn from(error: mcap::McapError) -> Self {
        ExportError::Write(WriteError::Mcap(error))
    }
}

impl From<std::io::Error> for ExportError {
    fn from(error: std::io::Error) -> Self {
        ExportError::Write(WriteError::Io(error))
    }
}

/// What an export wrote.
#[derive(Debug)]
pub struct ExportSummary {
    /// Messages written.
    pub messages: u64,
    /// In [`ReadMode::Salvage`], the damage at which reading the recording stopped.
    pub damage: Option<ReadError>,
}

/// An export file being written: an MCAP file of any channels, uncompressed (nothing is built
/// from C), with astron's profile and library in its header. The JSON export and the runtime's
/// Foxglove export both write through it, so MCAP stays in this one room.
pub struct ExportWriter {
    writer: mcap::Writer<BufWriter<File>>,
    /// Schema ids by schema name: channels of one type share their schema record.
    schemas: BTreeMap<String, u16>,
}

impl ExportWriter {
    /// Creates (or truncates) `output`.
    pub fn create(output: &Path) -> Result<Self, ExportError> {
        let file = File::create(output)?;
        let writer = WriteOptions::new()
            .profile(PROFILE)
            .library(LIBRARY)
            .compression(None)
            .create(BufWriter::with_capacity(1 << 16, file))?;
        Ok(Self {
            writer,
            schemas: BTreeMap::new(),
        })
    }

    /// Adds a channel `topic` whose messages are `message_encoding` and whose schema is
    /// `schema` (name, encoding, data; one schema record per name); returns its id.
    pub fn add_channel(
        &mut self,
        topic: &str,
        schema: ExportSchema<'_>,
        message_encoding: &str,
    ) -> Result<u16, ExportError> {
        let schema_id = match self.schemas.get(schema.name) {
            Some(&id) => id,
            None => {
                let id = self
                    .writer
                    .add_schema(schema.name, schema.encoding, schema.data)?;
                self.schemas.insert(schema.name.to_string(), id);
                id
            }
        };
        Ok(self
            .writer
            .add_channel(schema_id, topic, message_encoding, &BTreeMap::new())?)
    }

    /// Writes one message on `channel` (an id from [`ExportWriter::add_channel`]).
    pub fn write(&mut self, channel: u16, time: ExportTime, data: &[u8]) -> Result<(), ExportError> {
        self.writer.write_to_known_channel(
            &MessageHeader {
                channel_id: channel,
                sequence: time.sequence,
                log_time: time.log_time_ns,
                publish_time: time.publish_time_ns,
            },
            data,
        )?;
        Ok(())
    }

    /// Writes a metadata record.
    pub fn write_metadata(
        &mut self,
        name: &str,
        entries: BTreeMap<String, String>,
    ) -> Result<(), ExportError> {
        self.writer.write_metadata(&mcap::records::Metadata {
            name: name.to_string(),
            metadata: entries,
        })?;
        Ok(())
    }

    /// Writes the summary and flushes the file.
    pub fn finish(mut self) -> Result<(), ExportError> {
        self.writer.finish()?;
        self.writer.into_inner().flush()?;
        Ok(())
    }
}

/// A channel's schema in an export: its name, encoding (`jsonschema`, `protobuf`) and data.
#[derive(Debug, Clone, Copy)]
pub struct ExportSchema<'a> {
    /// Schema name (`astron.ScanFrame.v1`, `foxglove.LaserScan`).
    pub name: &'a str,
    /// Schema encoding.
    pub encoding: &'a str,
    /// Schema data in that encoding.
    pub data: &'a [u8],
}

/// The MCAP times and sequence of one exported message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ExportTime {
    /// Log time, ns.
    pub log_time_ns: u64,
    /// Publish time, ns.
    pub publish_time_ns: u64,
    /// Sequence number.
    pub sequence: u32,
}

/// The recording's topics as JSON channels of an [`ExportWriter`], added on first use.
#[derive(Debug, Default)]
pub struct JsonChannels {
    channels: [Option<u16>; Topic::COUNT],
}

impl JsonChannels {
    /// Writes `message` as JSON on its topic's channel (`topic.name()`, schema the wire type
    /// name, encoding `jsonschema`) at `time`.
    pub fn write(
        &mut self,
        writer: &mut ExportWriter,
        message: &RecordedMessage,
        time: ExportTime,
    ) -> Result<(), ExportError> {
        let topic = message.topic;
        let channel = match self.channels[topic.index()] {
            Some(id) => id,
            None => {
                let schema = json_schema(topic).to_string();
                let id = writer.add_channel(
                    topic.name(),
                    ExportSchema {
                        name: topic.type_name(),
                        encoding: JSON_SCHEMA,
                        data: schema.as_bytes(),
                    },
                    JSON,
                )?;
                self.channels[topic.index()] = Some(id);
                id
            }
        };
        let json = message
            .payload
            .to_json()
            .map_err(|error| ExportError::Write(WriteError::Encode { topic, error }))?;
        writer.write(channel, time, &json)
    }
}

/// The recorded times of `message`, as they are.
pub fn recorded_time(message: &RecordedMessage) -> ExportTime {
    ExportTime {
        log_time_ns: message.log_time_ns,
        publish_time_ns: message.publish_time_ns,
        sequence: message.sequence,
    }
}

/// Writes the recording `input` to `output` as JSON-encoded MCAP: the same channels, log
/// times, publish times and sequence numbers; message encoding `json`, schema encoding
/// `jsonschema`, schema name the wire type name. A damaged recording is an error.
pub fn export_json(input: &Path, output: &Path) -> Result<ExportSummary, ExportError> {
    export_json_with(input, output, ReadMode::Strict)
}

/// [`export_json`], reading the recording in `mode` ([`ReadMode::Salvage`] exports the valid
/// prefix of a damaged recording).
pub fn export_json_with(input: &Path, output: &Path, mode: ReadMode) -> Result<ExportSummary, ExportError> {
    let mut reader = RecordingReader::open(input, mode).map_err(ExportError::Read)?;
    let mut writer = ExportWriter::create(output)?;
    let mut channels = JsonChannels::default();
    let mut messages = 0;
    for message in reader.by_ref() {
        let message = message.map_err(ExportError::Read)?;
        channels.write(&mut writer, &message, recorded_time(&message))?;
        messages += 1;
    }
    writer.finish()?;
    Ok(ExportSummary {
        messages,
        damage: reader.take_damage(),
    })
}
