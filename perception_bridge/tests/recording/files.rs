//! Intact files: round trips, other readers, chunking, determinism, fixture, export.

use std::collections::BTreeSet;
use std::io::Cursor;
use std::path::PathBuf;

use perception_bridge::recording::{
    export_json, json_schema, postcard_schema, ReadError, ReadMode, RecordingReader, RecordingWriter, Topic,
    WriterOptions, JSON, JSON_SCHEMA, POSTCARD,
};
use perception_bridge::wire::{CmdVel, Header};

use crate::support::{robot_stream, small_chunks, temp_path, write, Received};

fn read_all(bytes: &[u8]) -> Vec<perception_bridge::recording::RecordedMessage> {
    let mut reader = RecordingReader::from_bytes(bytes, ReadMode::Strict);
    let messages = reader.by_ref().collect::<Result<Vec<_>, _>>().unwrap();
    assert!(reader.is_complete());
    messages
}

fn assert_same(messages: &[perception_bridge::recording::RecordedMessage], frames: &[Received]) {
    assert_eq!(messages.len(), frames.len());
    for (message, (payload, receive_ns)) in messages.iter().zip(frames) {
        assert_eq!(message.topic, payload.topic());
        assert_eq!(&message.payload, payload);
        assert_eq!(message.log_time_ns, *receive_ns);
        assert_eq!(message.publish_time_ns, payload.header().stamp_ns);
        assert_eq!(message.sequence, payload.header().seq as u32);
    }
}

#[test]
fn every_topic_round_trips_in_receive_order() {
    let frames = robot_stream(3.0, 720);
    let topics: BTreeSet<Topic> = frames.iter().map(|(payload, _)| payload.topic()).collect();
    assert_eq!(topics.len(), Topic::COUNT, "the stream has every topic");
    let bytes = write(&frames, small_chunks());
    assert_same(&read_all(&bytes), &frames);
}

#[test]
fn the_mcap_crate_reads_our_files() {
    let frames = robot_stream(2.0, 360);
    let bytes = write(&frames, small_chunks());
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert!(summary.chunk_indexes.len() > 5);
    assert_eq!(summary.channels.len(), Topic::COUNT);
    let stats = summary.stats.unwrap();
    assert_eq!(stats.message_count, frames.len() as u64);
    let mut count = 0;
    for (message, (payload, receive_ns)) in mcap::MessageStream::new(&bytes).unwrap().zip(&frames) {
        let message = message.unwrap();
        let topic = payload.topic();
        assert_eq!(message.channel.topic, topic.name());
        assert_eq!(message.channel.message_encoding, POSTCARD);
        let schema = message.channel.schema.as_ref().unwrap();
        assert_eq!(schema.name, topic.type_name());
        assert_eq!(schema.encoding, POSTCARD);
        assert_eq!(&schema.data[..], postcard_schema(topic).as_bytes());
        assert_eq!(message.log_time, *receive_ns);
        assert_eq!(message.publish_time, payload.header().stamp_ns);
        let mut encoded = Vec::new();
        payload.encode(&mut encoded).unwrap();
        assert_eq!(&message.data[..], &encoded[..]);
        count += 1;
    }
    assert_eq!(count, frames.len());
}

#[test]
fn chunks_close_by_size_and_by_receive_time() {
    let frames = robot_stream(4.0, 360);
    let chunk_count = |options| {
        let bytes = write(&frames, options);
        mcap::Summary::read(&bytes).unwrap().unwrap().chunk_indexes.len()
    };
    // 1 MiB is more than 4 s of this stream: one chunk per second of receive time.
    assert_eq!(chunk_count(WriterOptions::default()), 4);
    let bytes = write(
        &frames,
        WriterOptions {
            chunk_bytes: 16 << 10,
            chunk_interval_ns: u64::MAX,
        },
    );
    let chunks = mcap::Summary::read(&bytes).unwrap().unwrap().chunk_indexes;
    assert!(chunks.len() > 10);
    // Every chunk but the last closes at the first message that takes it to 16 KiB (a
    // 360-beam scan is under 1.5 KiB; a schema and channel record under 1 KiB).
    for chunk in &chunks[1..chunks.len() - 1] {
        assert!((16 << 10..20 << 10).contains(&chunk.uncompressed_size));
    }

    // A quiet period: flush_if_due closes the chunk without a new frame.
    let mut writer = RecordingWriter::new(Cursor::new(Vec::new()), WriterOptions::default()).unwrap();
    let command = CmdVel {
        header: Header { stamp_ns: 10, seq: 1 },
        vx: 0.1,
        wz: 0.0,
    };
    writer.write(&command, 20).unwrap();
    writer.flush_if_due(999_999_999).unwrap();
    assert_eq!(writer.stats().chunks, 0);
    writer.flush_if_due(1_000_000_020).unwrap();
    assert_eq!(writer.stats().chunks, 1);
}

#[test]
fn receive_time_going_back_or_invalid_frames_are_refused_and_the_writer_goes_on() {
    let mut writer = RecordingWriter::new(Cursor::new(Vec::new()), WriterOptions::default()).unwrap();
    let command = |vx| CmdVel {
        header: Header { stamp_ns: 10, seq: 1 },
        vx,
        wz: 0.0,
    };
    writer.write(&command(0.1), 100).unwrap();
    let error = writer.write(&command(0.1), 99).unwrap_err();
    assert!(error.to_string().contains("before the previous one"), "{error}");
    let error = writer.write(&command(f64::INFINITY), 100).unwrap_err();
    assert_eq!(
        error.to_string(),
        "base/cmd_vel: invalid frame: cmd_vel.vx: not a finite number"
    );
    writer.write(&command(0.2), 100).unwrap();
    assert_eq!(writer.stats().messages, 2);
    let bytes = writer.finish().unwrap().into_inner();
    assert_eq!(read_all(&bytes).len(), 2);
}

#[test]
fn the_same_frames_give_byte_identical_files() {
    let frames = robot_stream(2.0, 720);
    let first = write(&frames, small_chunks());
    let second = write(&frames, small_chunks());
    assert_eq!(first, second);
    // Through a file as well (BufWriter<File>, the recorder's path).
    let path = temp_path("determinism.mcap");
    let mut writer = RecordingWriter::create(&path, small_chunks()).unwrap();
    for (payload, receive_ns) in &frames {
        writer.write_payload(payload, *receive_ns).unwrap();
    }
    writer.finish().unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), first);
    std::fs::remove_file(path).unwrap();
}

fn fixture_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../fixtures/recordings/every_topic.mcap")
}

/// The frames of the fixture: half a second of every topic, 180-beam scans.
fn fixture_frames() -> Vec<Received> {
    robot_stream(0.5, 180)
}

/// Reading a recording written by an earlier build: `fixtures/recordings/every_topic.mcap`
/// must decode to the frames it was made from, and each payload must still encode to the
/// bytes in the file. If the encoding changes on purpose, bump the type names' versions and
/// regenerate with `cargo test -p perception_bridge --test recording -- --ignored`.
#[test]
fn the_fixture_recording_reads_back_and_payload_bytes_are_stable() {
    let bytes = std::fs::read(fixture_path()).unwrap();
    let frames = fixture_frames();
    assert_same(&read_all(&bytes), &frames);
    for (message, (payload, _)) in mcap::MessageStream::new(&bytes).unwrap().zip(&frames) {
        let mut encoded = Vec::new();
        payload.encode(&mut encoded).unwrap();
        assert_eq!(&message.unwrap().data[..], &encoded[..]);
    }
}

#[test]
#[ignore = "writes fixtures/recordings/every_topic.mcap"]
fn regenerate_fixture_recording() {
    std::fs::write(fixture_path(), write(&fixture_frames(), WriterOptions::default())).unwrap();
}

#[test]
fn export_writes_json_messages_with_json_schemas() {
    let frames = robot_stream(1.0, 90);
    let input = temp_path("export-in.mcap");
    let output = temp_path("export-out.mcap");
    std::fs::write(&input, write(&frames, small_chunks())).unwrap();
    let summary = export_json(&input, &output).unwrap();
    assert_eq!(summary.messages, frames.len() as u64);
    let exported = std::fs::read(&output).unwrap();
    let mut count = 0;
    for (message, (payload, receive_ns)) in mcap::MessageStream::new(&exported).unwrap().zip(&frames) {
        let message = message.unwrap();
        let topic = payload.topic();
        assert_eq!(message.channel.topic, topic.name());
        assert_eq!(message.channel.message_encoding, JSON);
        let schema = message.channel.schema.as_ref().unwrap();
        assert_eq!(schema.name, topic.type_name());
        assert_eq!(schema.encoding, JSON_SCHEMA);
        let schema: serde_json::Value = serde_json::from_slice(&schema.data).unwrap();
        assert_eq!(schema, json_schema(topic));
        assert_eq!(message.log_time, *receive_ns);
        assert_eq!(message.publish_time, payload.header().stamp_ns);
        assert_eq!(&message.data[..], &payload.to_json().unwrap()[..]);
        let json: serde_json::Value = serde_json::from_slice(&message.data).unwrap();
        assert_eq!(json["header"]["seq"], payload.header().seq);
        count += 1;
    }
    assert_eq!(count, frames.len());
    // An export is not a recording: the reader names the encoding it cannot read.
    let error = RecordingReader::open(&output, ReadMode::Strict)
        .unwrap()
        .find_map(Result::err)
        .unwrap();
    assert!(
        matches!(&error, ReadError::UnsupportedEncoding { encoding, .. } if encoding == JSON),
        "{error}"
    );
    std::fs::remove_file(input).unwrap();
    std::fs::remove_file(output).unwrap();
}
