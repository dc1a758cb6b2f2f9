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
use super::reader::{ReadError, ReadMode, RecordingReader};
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
    let file = File::create(output)?;
    let mut writer = WriteOptions::new()
        .profile(PROFILE)
        .library(LIBRARY)
        .compression(None)
        .create(BufWriter::with_capacity(1 << 16, file))?;
    let mut channels: [Option<u16>; Topic::COUNT] = [None; Topic::COUNT];
    let mut messages = 0;
    for message in reader.by_ref() {
        let message = message.map_err(ExportError::Read)?;
        let topic = message.topic;
        let channel_id = match channels[topic.index()] {
            Some(id) => id,
            None => {
                let schema = json_schema(topic).to_string();
                let schema_id = writer.add_schema(topic.type_name(), JSON_SCHEMA, schema.as_bytes())?;
                let id = writer.add_channel(schema_id, topic.name(), JSON, &BTreeMap::new())?;
                channels[topic.index()] = Some(id);
                id
            }
        };
        let json = message
            .payload
            .to_json()
            .map_err(|error| ExportError::Write(WriteError::Encode { topic, error }))?;
        writer.write_to_known_channel(
            &MessageHeader {
                channel_id,
                sequence: message.sequence,
                log_time: message.log_time_ns,
                publish_time: message.publish_time_ns,
            },
            &json,
        )?;
        messages += 1;
    }
    writer.finish()?;
    writer.into_inner().flush()?;
    Ok(ExportSummary {
        messages,
        damage: reader.take_damage(),
    })
}
