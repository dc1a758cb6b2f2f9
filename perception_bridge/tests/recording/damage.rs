//! Damaged and foreign files: truncation, corruption, unknown schemas.

use std::collections::BTreeMap;
use std::io::Cursor;

use perception_bridge::recording::{
    CrcSection, ReadError, ReadMode, RecordedMessage, RecordingReader, Topic, WriterOptions, POSTCARD,
};

use crate::support::{robot_stream, small_chunks, write};

/// All messages (strict) or the salvaged prefix and the damage.
fn read(bytes: &[u8], mode: ReadMode) -> (Result<Vec<RecordedMessage>, ReadError>, Option<ReadError>) {
    let mut reader = RecordingReader::from_bytes(bytes, mode);
    let messages = reader.by_ref().collect::<Result<Vec<_>, _>>();
    (messages, reader.take_damage())
}

#[test]
fn truncated_files_salvage_exactly_their_complete_chunks() {
    let frames = robot_stream(1.0, 360);
    let bytes = write(&frames, small_chunks());
    let all = read(&bytes, ReadMode::Strict).0.unwrap();
    // The oracle: the mcap crate's chunk index, each chunk's end and message count.
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let mut chunk_ends = Vec::new();
    let mut messages_before = 0;
    for index in &summary.chunk_indexes {
        messages_before += summary.stream_chunk(&bytes, index).unwrap().count();
        chunk_ends.push((index.chunk_start_offset + index.chunk_length, messages_before));
    }
    assert!(chunk_ends.len() > 5);
    let expected = |cut: u64| {
        chunk_ends
            .iter()
            .filter(|(end, _)| *end <= cut)
            .map(|(_, count)| *count)
            .next_back()
            .unwrap_or(0)
    };
    // Around every chunk boundary, through the summary, and 400 offsets spread evenly.
    let len = bytes.len() as u64;
    let mut cuts: Vec<u64> = (0..len).step_by((len / 400) as usize).collect();
    for (end, _) in &chunk_ends {
        cuts.extend(end.saturating_sub(12)..(end + 12).min(len));
    }
    cuts.extend(len - 300..len);
    for cut in cuts {
        let cut_bytes = &bytes[..cut as usize];
        let (salvaged, damage) = read(cut_bytes, ReadMode::Salvage);
        let salvaged = salvaged.unwrap();
        let expected = if chunk_ends.last().is_some_and(|(end, _)| *end <= cut) {
            all.len()
        } else {
            expected(cut)
        };
        assert_eq!(salvaged.len(), expected, "cut at {cut}");
        assert_eq!(salvaged[..], all[..expected], "cut at {cut}");
        let damage = damage.unwrap();
        assert!(damage.offset().unwrap() <= cut, "cut at {cut}: {damage}");

        let error = read(cut_bytes, ReadMode::Strict).0.unwrap_err();
        assert!(error.is_damage(), "cut at {cut}: {error}");
        assert_eq!(error.offset(), damage.offset());
    }
}

#[test]
fn every_single_byte_corruption_is_detected() {
    let frames = robot_stream(0.25, 16);
    let bytes = write(
        &frames,
        WriterOptions {
            chunk_bytes: 2 << 10,
            ..WriterOptions::default()
        },
    );
    let all = read(&bytes, ReadMode::Strict).0.unwrap();
    let len = bytes.len();
    let mut chunk_crc_errors = 0;
    for offset in 0..len {
        let mut corrupted = bytes.clone();
        corrupted[offset] ^= 0x5a;
        let error = read(&corrupted, ReadMode::Strict)
            .0
            .expect_err(&format!("byte {offset}: corruption not detected"));
        assert!(error.offset().is_some(), "byte {offset}: {error}");
        if matches!(
            error,
            ReadError::CrcMismatch {
                section: CrcSection::Chunk,
                ..
            }
        ) {
            chunk_crc_errors += 1;
        }
        let (salvaged, _) = read(&corrupted, ReadMode::Salvage);
        if let Ok(salvaged) = salvaged {
            assert_eq!(salvaged[..], all[..salvaged.len()], "byte {offset}");
        }
    }
    assert!(chunk_crc_errors > len / 2, "most bytes are chunk content");
}

/// A file with one channel, written by the mcap crate as another tool would.
fn foreign_file(topic: &str, schema_name: &str, encoding: &str) -> Vec<u8> {
    let mut writer = mcap::Writer::new(Cursor::new(Vec::new())).unwrap();
    let schema = writer.add_schema(schema_name, POSTCARD, b"").unwrap();
    let channel = writer
        .add_channel(schema, topic, encoding, &BTreeMap::new())
        .unwrap();
    writer
        .write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: channel,
                sequence: 1,
                log_time: 1,
                publish_time: 1,
            },
            &[0; 26],
        )
        .unwrap();
    writer.finish().unwrap();
    writer.into_inner().into_inner()
}

#[test]
fn an_unknown_schema_version_topic_or_encoding_is_an_error_naming_it() {
    for mode in [ReadMode::Strict, ReadMode::Salvage] {
        let bytes = foreign_file("perception/scan", "astron.ScanFrame.v2", POSTCARD);
        let error = read(&bytes, mode).0.unwrap_err();
        assert!(
            matches!(&error, ReadError::UnknownSchema { topic: Topic::Scan, schema, .. } if schema == "astron.ScanFrame.v2")
        );
        assert!(!error.is_damage());
        let text = error.to_string();
        assert!(
            text.contains("`astron.ScanFrame.v2`") && text.contains("`astron.ScanFrame.v1`"),
            "{text}"
        );

        let bytes = foreign_file("perception/faces", "astron.FacesFrame.v1", POSTCARD);
        let error = read(&bytes, mode).0.unwrap_err();
        assert!(
            error
                .to_string()
                .contains("`perception/faces` is not a known topic"),
            "{error}"
        );

        let bytes = foreign_file("base/cmd_vel", "astron.CmdVel.v1", "cdr");
        let error = read(&bytes, mode).0.unwrap_err();
        assert!(error.to_string().contains("message encoding `cdr`"), "{error}");
    }
    // The right names with a payload that is not a command: a decode error at the message.
    let bytes = foreign_file("base/cmd_vel", "astron.CmdVel.v1", POSTCARD);
    let error = read(&bytes, ReadMode::Strict).0.unwrap_err();
    assert!(
        matches!(
            error,
            ReadError::Decode {
                topic: Topic::CmdVel,
                ..
            }
        ),
        "{error}"
    );
    // Printed by walking its causes (as `anyhow`'s `{:#}` does), the cause is said once.
    let ReadError::Decode { error: cause, .. } = &error else {
        unreachable!()
    };
    let mut printed = error.to_string();
    let mut source = std::error::Error::source(&error);
    while let Some(next) = source {
        printed += &format!(": {next}");
        source = next.source();
    }
    assert_eq!(printed.matches(&cause.to_string()).count(), 1, "{printed}");
}

#[test]
fn not_an_mcap_file_is_bad_magic_at_byte_zero() {
    let (strict, _) = read(b"{\"json\": true}", ReadMode::Strict);
    assert!(matches!(strict, Err(ReadError::BadMagic { offset: 0 })));
    let (salvaged, damage) = read(b"", ReadMode::Salvage);
    assert_eq!(salvaged.unwrap().len(), 0);
    assert!(matches!(damage, Some(ReadError::BadMagic { offset: 0 })));
}
