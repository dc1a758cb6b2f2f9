//! Fuzzing with proptest: no input makes a decoder or the reader panic. Each test prints how
//! many inputs it tried (`--nocapture`). The runs are seeded, so a failure reproduces.

use proptest::collection::vec;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

use perception_bridge::recording::{
    Payload, ReadMode, RecordedMessage, RecordingReader, Topic, WireMessage, WriterOptions,
};
use perception_bridge::wire::{Header, ScanFrame, MAX_RANGES};

use crate::support::{robot_stream, write};

fn runner(cases: u32) -> TestRunner {
    TestRunner::new_with_rng(
        Config {
            cases,
            failure_persistence: None,
            ..Config::default()
        },
        TestRng::deterministic_rng(RngAlgorithm::ChaCha),
    )
}

/// A mutation: overwrite bytes, insert bytes, then cut the end off.
#[derive(Debug, Clone)]
struct Mutation {
    overwrites: Vec<(usize, u8)>,
    inserts: Vec<(usize, u8)>,
    cut: Option<usize>,
}

fn mutation(max_edits: usize) -> impl Strategy<Value = Mutation> {
    (
        vec((any::<usize>(), any::<u8>()), 0..=max_edits),
        vec((any::<usize>(), any::<u8>()), 0..=max_edits / 2),
        proptest::option::weighted(0.3, any::<usize>()),
    )
        .prop_map(|(overwrites, inserts, cut)| Mutation {
            overwrites,
            inserts,
            cut,
        })
}

fn mutate(bytes: &[u8], mutation: &Mutation) -> Vec<u8> {
    let mut bytes = bytes.to_vec();
    for &(at, value) in &mutation.overwrites {
        if !bytes.is_empty() {
            let at = at % bytes.len();
            bytes[at] = value;
        }
    }
    for &(at, value) in &mutation.inserts {
        let at = at % (bytes.len() + 1);
        bytes.insert(at, value);
    }
    if let Some(cut) = mutation.cut {
        bytes.truncate(cut % (bytes.len() + 1));
    }
    bytes
}

/// One encoded frame of every topic.
fn encodings() -> Vec<(Topic, Vec<u8>)> {
    let mut seen = Vec::new();
    for (payload, _) in robot_stream(3.0, 64) {
        if seen.iter().all(|(topic, _)| *topic != payload.topic()) {
            let mut bytes = Vec::new();
            payload.encode(&mut bytes).unwrap();
            seen.push((payload.topic(), bytes));
        }
    }
    assert_eq!(seen.len(), Topic::COUNT);
    seen
}

/// A decoded frame must be valid: it encodes again, to bytes that decode to it.
fn check_decoded(topic: Topic, payload: &Payload) {
    assert_eq!(payload.topic(), topic);
    let mut again = Vec::new();
    payload.encode(&mut again).unwrap();
    assert_eq!(&Payload::decode(topic, &again).unwrap(), payload);
}

/// Decodes `bytes` as every topic; whatever decodes must be valid ([`check_decoded`]).
fn decode_as_every_topic(bytes: &[u8]) {
    for topic in Topic::ALL {
        if let Ok(payload) = Payload::decode(topic, bytes) {
            check_decoded(topic, &payload);
        }
    }
}

#[test]
fn decoders_never_panic_on_arbitrary_bytes() {
    let cases = 4_000;
    runner(cases)
        .run(&vec(any::<u8>(), 0..600), |bytes| {
            decode_as_every_topic(&bytes);
            Ok(())
        })
        .unwrap();
    eprintln!(
        "decoders_never_panic_on_arbitrary_bytes: {cases} inputs x {} topics",
        Topic::COUNT
    );
}

#[test]
fn decoders_never_panic_on_mutated_encodings() {
    let encodings = encodings();
    let cases = 3_000;
    runner(cases)
        .run(&(0..Topic::COUNT, mutation(6)), |(index, mutation)| {
            let bytes = mutate(&encodings[index].1, &mutation);
            // Decode as every topic, not only its own: a wrong channel must not panic either.
            decode_as_every_topic(&bytes);
            Ok(())
        })
        .unwrap();
    eprintln!(
        "decoders_never_panic_on_mutated_encodings: {cases} inputs x {} topics",
        Topic::COUNT
    );
}

#[test]
fn random_valid_scans_round_trip() {
    let cases = 500;
    let range = prop_oneof![9 => 0.0f32..100.0, 1 => Just(f32::INFINITY)];
    runner(cases)
        .run(
            &(any::<u64>(), any::<u64>(), vec(range, 0..=MAX_RANGES)),
            |(stamp_ns, seq, ranges)| {
                let mut scan = ScanFrame {
                    header: Header { stamp_ns, seq },
                    angle_min: -1.5,
                    angle_increment: 0.001,
                    range_min: 0.0,
                    range_max: 30.0,
                    count: ranges.len() as u32,
                    ..ScanFrame::default()
                };
                scan.ranges[..ranges.len()].copy_from_slice(&ranges);
                let mut bytes = Vec::new();
                scan.encode(&mut bytes).unwrap();
                prop_assert_eq!(ScanFrame::decode(&bytes).unwrap(), scan);
                Ok(())
            },
        )
        .unwrap();
    eprintln!("random_valid_scans_round_trip: {cases} inputs");
}

#[test]
fn the_reader_never_panics_on_mutated_files_and_salvages_only_intact_messages() {
    let frames = robot_stream(0.2, 16);
    let bytes = write(
        &frames,
        WriterOptions {
            chunk_bytes: 1 << 10,
            ..WriterOptions::default()
        },
    );
    let all: Vec<RecordedMessage> = RecordingReader::from_bytes(&bytes, ReadMode::Strict)
        .collect::<Result<_, _>>()
        .unwrap();
    let cases = 2_000;
    runner(cases)
        .run(&mutation(4), |mutation| {
            let mutated = mutate(&bytes, &mutation);
            let _ = RecordingReader::from_bytes(&mutated, ReadMode::Strict).count();
            // Through `Read` with no known length as well.
            let _ = RecordingReader::new(&mutated[..], ReadMode::Strict).count();
            let salvaged: Result<Vec<RecordedMessage>, _> =
                RecordingReader::from_bytes(&mutated, ReadMode::Salvage).collect();
            if let Ok(salvaged) = salvaged {
                // Inserted bytes shift offsets; the frames themselves must be the recorded ones.
                for (message, original) in salvaged.iter().zip(&all) {
                    prop_assert_eq!(&message.payload, &original.payload);
                    prop_assert_eq!(message.log_time_ns, original.log_time_ns);
                }
            }
            Ok(())
        })
        .unwrap();
    eprintln!(
        "the_reader_never_panics_on_mutated_files: {cases} files of {} bytes, each read 3 ways",
        bytes.len()
    );
}
