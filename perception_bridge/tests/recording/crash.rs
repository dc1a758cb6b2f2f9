//! A writer killed at any moment: the file on disk is a complete MCAP of every closed chunk,
//! read strictly by our reader and by the `mcap` crate's; recordings are never overwritten.

use std::collections::BTreeMap;
use std::path::Path;

use perception_bridge::recording::{
    continuation_path, ReadMode, RecordedMessage, RecordingReader, RecordingWriter, WriteError, WriterOptions,
};

use crate::support::{robot_stream, small_chunks, temp_path};

/// Every message of the file at `path`, read strictly (a complete, intact file or a panic).
fn read_strict(path: &Path) -> Vec<RecordedMessage> {
    let bytes = std::fs::read(path).unwrap();
    let mut reader = RecordingReader::from_bytes(&bytes, ReadMode::Strict);
    let messages = reader.by_ref().collect::<Result<Vec<_>, _>>().unwrap();
    assert!(reader.is_complete());
    messages
}

#[test]
fn a_killed_writer_leaves_a_complete_file_of_its_closed_chunks() {
    let frames = robot_stream(3.5, 720);
    let path = temp_path("killed.mcap");
    let mut writer = RecordingWriter::create_new(&path, WriterOptions::default()).unwrap();
    let mut messages_in_closed_chunks = 0;
    for (index, (payload, receive_ns)) in frames.iter().enumerate() {
        let closed = writer.stats().chunks;
        writer.write_payload(payload, *receive_ns).unwrap();
        if writer.stats().chunks > closed {
            // Closed by time, before this frame (1 MiB is far more than a second here).
            messages_in_closed_chunks = index;
        }
    }
    assert_eq!(writer.stats().chunks, 3, "one chunk per second of receive time");
    // Killed: no finish, no drop, the open chunk never written.
    std::mem::forget(writer);

    let messages = read_strict(&path);
    assert_eq!(messages.len(), messages_in_closed_chunks);
    for (message, (payload, _)) in messages.iter().zip(&frames) {
        assert_eq!(&message.payload, payload);
    }
    assert!(messages.last().unwrap().log_time_ns >= frames[0].1 + 2_900_000_000);

    // The independent reader: the footer says "no summary", the messages read front to back.
    let bytes = std::fs::read(&path).unwrap();
    assert!(mcap::Summary::read(&bytes).unwrap().is_none());
    let theirs: Vec<_> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
    assert_eq!(theirs.len(), messages_in_closed_chunks);
    for (message, ours) in theirs.iter().zip(&messages) {
        assert_eq!(message.log_time, ours.log_time_ns);
        assert_eq!(message.channel.topic, ours.topic.name());
    }
    std::fs::remove_file(path).unwrap();
}

#[test]
fn after_every_closed_chunk_the_file_on_disk_is_a_complete_mcap() {
    let frames = robot_stream(1.5, 360);
    let path = temp_path("sealed.mcap");
    let mut writer = RecordingWriter::create_new(&path, small_chunks()).unwrap();
    // Before the first frame: an empty recording, but a valid one.
    assert!(read_strict(&path).is_empty());
    let mut checked = 0;
    for (index, (payload, receive_ns)) in frames.iter().enumerate() {
        let closed = writer.stats().chunks;
        writer.write_payload(payload, *receive_ns).unwrap();
        if writer.stats().chunks == closed {
            continue;
        }
        // Closed by size after this frame, or by time before it.
        let messages = read_strict(&path);
        assert!(
            messages.len() == index + 1 || messages.len() == index,
            "{} messages after frame {index}",
            messages.len()
        );
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(mcap::MessageStream::new(&bytes).unwrap().count(), messages.len());
        checked += 1;
    }
    assert!(checked > 10, "{checked} chunks");
    let before_finish = read_strict(&path).len();
    writer.finish().unwrap();
    // Finished: the summary replaced the seal, every frame is in, the index is whole.
    let messages = read_strict(&path);
    assert_eq!(messages.len(), frames.len());
    assert!(before_finish < frames.len());
    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert_eq!(summary.stats.unwrap().message_count, frames.len() as u64);
    std::fs::remove_file(path).unwrap();
}

#[test]
fn metadata_records_are_read_back_sealed_and_finished() {
    let frames = robot_stream(0.5, 90);
    let path = temp_path("metadata.mcap");
    let mut writer = RecordingWriter::create_new(&path, small_chunks()).unwrap();
    let entries = BTreeMap::from([
        ("continues".to_string(), "run.mcap".to_string()),
        ("robot".to_string(), "r1".to_string()),
    ]);
    writer
        .write_metadata("astron.recording", entries.clone())
        .unwrap();
    for (payload, receive_ns) in &frames {
        writer.write_payload(payload, *receive_ns).unwrap();
    }
    // Sealed, not finished: the metadata record is already in the file.
    let bytes = std::fs::read(&path).unwrap();
    let mut reader = RecordingReader::from_bytes(&bytes, ReadMode::Strict);
    assert!(reader.by_ref().all(|message| message.is_ok()));
    assert_eq!(reader.metadata().len(), 1);
    assert_eq!(reader.metadata()[0].name, "astron.recording");
    assert_eq!(reader.metadata()[0].entries, entries);

    writer
        .write_metadata(
            "astron.recorder",
            BTreeMap::from([("lost".to_string(), "0".to_string())]),
        )
        .unwrap();
    writer.finish().unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let mut reader = RecordingReader::from_bytes(&bytes, ReadMode::Strict);
    assert_eq!(reader.by_ref().filter(Result::is_ok).count(), frames.len());
    let names: Vec<_> = reader
        .metadata()
        .iter()
        .map(|record| record.name.as_str())
        .collect();
    assert_eq!(names, ["astron.recording", "astron.recorder"]);
    // The mcap crate finds both through the summary's metadata index.
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert_eq!(summary.metadata_indexes.len(), 2);
    let theirs = mcap::read::metadata(&bytes, &summary.metadata_indexes[1]).unwrap();
    assert_eq!(theirs.metadata["lost"], "0");
    std::fs::remove_file(path).unwrap();
}

#[test]
fn an_existing_recording_is_never_overwritten_and_continuations_are_numbered() {
    let path = temp_path("continued.mcap");
    let first = continuation_path(&path, 1);
    let second = continuation_path(&path, 2);
    for stale in [&first, &second] {
        let _ = std::fs::remove_file(stale);
    }
    let frames = robot_stream(0.2, 90);
    let mut writer = RecordingWriter::create_new(&path, WriterOptions::default()).unwrap();
    for (payload, receive_ns) in &frames {
        writer.write_payload(payload, *receive_ns).unwrap();
    }
    writer.finish().unwrap();
    let original = std::fs::read(&path).unwrap();

    let error = RecordingWriter::create_new(&path, WriterOptions::default())
        .err()
        .unwrap();
    assert!(
        matches!(&error, WriteError::Exists(existing) if existing == &path),
        "{error}"
    );
    assert!(error.to_string().contains("never overwritten"), "{error}");

    let (writer, written) = RecordingWriter::create_unused(&path, WriterOptions::default()).unwrap();
    assert_eq!(written, first);
    writer.finish().unwrap();
    let (writer, written) = RecordingWriter::create_unused(&path, WriterOptions::default()).unwrap();
    assert_eq!(written, second);
    writer.finish().unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), original);
    for file in [&path, &first, &second] {
        std::fs::remove_file(file).unwrap();
    }
}
