//! `astron record` and `astron recover` as real processes over real iceoryx2, with this test
//! process publishing: what a recorder must survive on a robot.
//!
//! Module map:
//! - `a_restarted_recorder_*`: SIGKILL, then the same command again: the first file is left as
//!   it was (and is complete), the restart goes on in `run.1.mcap`; `--overwrite` truncates;
//! - `a_gap_*`: a publisher that sends seq 1, 2, 5: 2 lost, in the status line, the final line
//!   and the file's metadata;
//! - `a_stall_*`: SIGSTOP shorter than the documented stall (nothing lost) and longer (the
//!   loss counted exactly);
//! - `a_killed_recorder_*`: the file a `kill -9` leaves, read by the Python `mcap` package, and
//!   `astron recover` making it a finished, indexed one (also from a file cut inside a chunk);
//! - `the_recorder_records_every_topic_*`: one frame on each of the 14 topics, all recorded,
//!   and the Python reader sees 14 channels in the file and in its `astron export`.
//!
//! The Python reader is `.venv/bin/python` at the workspace root with `mcap` installed;
//! `.ci/run` makes it (`python3 -m venv .venv && .venv/bin/pip install mcap==1.6.0`). Without
//! it the interop test fails and says how to make it.
//!
//! Each test uses its own robot name, so its topics meet no other test's. Time limits are
//! generous deadlines for a loaded machine, not performance claims.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

use perception_bridge::recording::{
    Payload, ReadMode, RecordedMessage, RecordedMetadata, RecordingReader, Topic as RecordedTopic,
};
mod stack;

use perception_bridge::wire::{Header, PoseFrame, ScanFrame};
use runtime::platform::os;
use runtime::transport::{recorder_buffer_of, Ports, Pose, Publisher, Scan, RECORDER_STALL_MS};
use stack::{temp_dir, unique, Process};

impl Process {
    fn signal(&self, signal: libc::c_int) {
        let pid = libc::pid_t::try_from(self.0.id()).unwrap();
        // SAFETY: kill(2) on our own child's pid; no memory is involved.
        #[allow(unsafe_code)]
        let result = unsafe { libc::kill(pid, signal) };
        assert_eq!(result, 0, "kill({pid}, {signal})");
    }

    fn wait_exit(&mut self, timeout: Duration) -> std::process::ExitStatus {
        let until = Instant::now() + timeout;
        loop {
            if let Some(status) = self.0.try_wait().unwrap() {
                return status;
            }
            assert!(Instant::now() < until, "process did not exit within {timeout:?}");
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

/// `astron record OUT --robot ROBOT ARGS…`, started and listening (its "writing" line seen),
/// with its stderr lines in a channel.
fn start_recorder(out: &Path, robot: &str, arguments: &[&str]) -> (Process, Receiver<String>, String) {
    let mut command = stack::astron();
    command
        .arg("record")
        .arg(out)
        .args(["--robot", robot])
        .args(arguments);
    let (process, received) = stack::spawn_logged(command);
    let mut before = String::new();
    let writing = loop {
        let line = received
            .recv_timeout(Duration::from_secs(20))
            .expect("the recorder starts");
        if stack::log_message(&line, "record").is_some_and(|m| m.starts_with("writing")) {
            break line;
        }
        before.push_str(&line);
        before.push('\n');
    };
    (process, received, before + &writing)
}

/// Stops the recorder with SIGTERM; its stderr lines from here on, the last one its summary.
fn stop_recorder(mut recorder: Process, lines: &Receiver<String>) -> Vec<String> {
    recorder.signal(libc::SIGTERM);
    assert!(recorder.wait_exit(Duration::from_secs(20)).success());
    let rest: Vec<String> = lines.iter().collect();
    assert!(
        rest.last().is_some_and(|line| line.contains("message(s) in")),
        "no summary line in {rest:?}"
    );
    rest
}

/// Every message and metadata record of `path`, read strictly (complete and intact, or a
/// panic), and whether the file has a summary.
fn read(path: &Path) -> (Vec<RecordedMessage>, Vec<RecordedMetadata>, bool) {
    let mut reader = RecordingReader::open(path, ReadMode::Strict).unwrap();
    let messages = reader
        .by_ref()
        .collect::<Result<Vec<_>, _>>()
        .unwrap_or_else(|error| panic!("{}: {error}", path.display()));
    assert!(reader.is_complete());
    (messages, reader.metadata().to_vec(), reader.has_summary())
}

fn metadata<'a>(records: &'a [RecordedMetadata], name: &str) -> &'a RecordedMetadata {
    records
        .iter()
        .find(|record| record.name == name)
        .unwrap_or_else(|| panic!("no {name} metadata in {records:?}"))
}

fn sequences(messages: &[RecordedMessage], topic: RecordedTopic) -> Vec<u64> {
    messages
        .iter()
        .filter(|message| message.topic == topic)
        .map(|message| match &message.payload {
            Payload::Pose(frame) => frame.header.seq,
            Payload::Scan(frame) => frame.header.seq,
            other => panic!("unexpected {other:?}"),
        })
        .collect()
}

fn pose(x: f64) -> PoseFrame {
    PoseFrame {
        header: Header {
            stamp_ns: os::monotonic_ns(),
            seq: 0,
        },
        x,
        y: 0.0,
        yaw: 0.0,
    }
}

fn scan() -> Box<ScanFrame> {
    let mut scan = Box::new(ScanFrame {
        angle_min: -1.5,
        angle_increment: 0.01,
        range_min: 0.05,
        range_max: 10.0,
        count: 300,
        ..ScanFrame::default()
    });
    scan.ranges[..300].fill(2.5);
    scan
}

/// Publishes poses at `rate_hz` for `seconds`, paced by absolute deadlines; the last seq.
fn publish_poses(publisher: &mut Publisher<Pose>, rate_hz: f64, seconds: f64) -> u64 {
    let period_ns = (1e9 / rate_hz) as u64;
    let start = os::monotonic_ns();
    let mut last = 0;
    for tick in 0..(seconds * rate_hz) as u64 {
        os::sleep_until_ns(start + tick * period_ns);
        last = publisher.publish(pose(tick as f64 * 0.01)).unwrap();
    }
    last
}

#[test]
fn a_restarted_recorder_continues_in_a_new_file_and_never_truncates() {
    let dir = temp_dir("restart");
    let robot = unique("restart");
    let out = dir.join("run.mcap");
    let ports = Ports::new(
        &runtime::transport::IpcRoot::resolve(None).unwrap(),
        &robot,
        "test-publisher",
    )
    .unwrap();

    let (first, _lines, _) = start_recorder(&out, &robot, &[]);
    let mut publisher = ports.publisher::<Pose>().unwrap();
    let published = publish_poses(&mut publisher, 50.0, 2.0);
    // A chunk closes a second after it opened: wait until the last one has.
    std::thread::sleep(Duration::from_millis(1_300));
    first.signal(libc::SIGKILL);
    drop(first);
    let killed_bytes = std::fs::read(&out).unwrap();
    let (messages, records, has_summary) = read(&out);
    assert!(!has_summary, "killed: a seal, no summary");
    let recorded = sequences(&messages, RecordedTopic::Pose);
    assert_eq!(recorded.last(), Some(&published), "every pose up to the kill");
    assert_eq!(metadata(&records, "astron.recording").entries["robot"], robot);

    // The same command again, as a supervisor restarts it.
    let (second, lines, started) = start_recorder(&out, &robot, &[]);
    let continued = dir.join("run.1.mcap");
    assert!(
        started.contains(&format!("continuing in {}", continued.display())),
        "{started}"
    );
    let published_again = publish_poses(&mut publisher, 50.0, 0.5);
    std::thread::sleep(Duration::from_millis(100));
    stop_recorder(second, &lines);
    assert_eq!(std::fs::read(&out).unwrap(), killed_bytes, "run.mcap untouched");
    let (messages, records, has_summary) = read(&continued);
    assert!(has_summary);
    assert_eq!(
        sequences(&messages, RecordedTopic::Pose).last(),
        Some(&published_again)
    );
    assert_eq!(
        metadata(&records, "astron.recording").entries["continues"],
        "run.mcap"
    );

    // Only on request: --overwrite truncates.
    let (third, lines, started) = start_recorder(&out, &robot, &["--overwrite"]);
    assert!(!started.contains("continuing"), "{started}");
    stop_recorder(third, &lines);
    let (messages, _, has_summary) = read(&out);
    assert!(messages.is_empty() && has_summary);
    assert!(!dir.join("run.2.mcap").exists());
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn a_gap_in_a_publishers_numbers_is_counted_as_lost() {
    let dir = temp_dir("gap");
    let robot = unique("gap");
    let out = dir.join("gap.mcap");
    let ports = Ports::new(
        &runtime::transport::IpcRoot::resolve(None).unwrap(),
        &robot,
        "test-publisher",
    )
    .unwrap();
    let (recorder, lines, _) = start_recorder(&out, &robot, &[]);
    let mut publisher = ports.publisher::<Pose>().unwrap();
    for seq in [1, 2, 5] {
        let mut frame = pose(seq as f64);
        frame.header.seq = seq;
        publisher.publish_verbatim(frame).unwrap();
        std::thread::sleep(Duration::from_millis(20));
    }
    // The status line, while the recorder runs.
    let until = Instant::now() + Duration::from_secs(10);
    let status = loop {
        let line = lines
            .recv_timeout(until.saturating_duration_since(Instant::now()))
            .expect("a loss report");
        if line.contains("lost") {
            break line;
        }
    };
    assert!(
        status.contains("2 message(s) lost (localization/pose 2;"),
        "{status}"
    );
    let rest = stop_recorder(recorder, &lines);
    let summary = rest.last().unwrap();
    assert!(
        summary.contains("3 message(s) in") && summary.contains("2 lost (localization/pose 2)"),
        "{summary}"
    );
    assert!(
        !summary.contains("0 refused") && !summary.contains("nothing lost"),
        "{summary}"
    );
    let (messages, records, _) = read(&out);
    assert_eq!(sequences(&messages, RecordedTopic::Pose), [1, 2, 5]);
    let counts = &metadata(&records, "astron.recorder").entries;
    assert_eq!(counts["lost"], "2");
    assert_eq!(counts["lost.localization/pose"], "2");
    assert_eq!(counts["refused"], "0");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn a_stall_shorter_than_documented_loses_nothing_and_a_longer_one_is_counted_exactly() {
    let dir = temp_dir("stall");
    let robot = unique("stall");
    let out = dir.join("stall.mcap");
    let ports = Ports::new(
        &runtime::transport::IpcRoot::resolve(None).unwrap(),
        &robot,
        "test-publisher",
    )
    .unwrap();
    let (recorder, lines, _) = start_recorder(&out, &robot, &[]);
    let mut publisher = ports.publisher::<Scan>().unwrap();
    let frame = scan();

    // 40 Hz, the scan rate the buffers are sized for. Half the documented stall, then two and
    // a half times it.
    let rate_hz = 40.0;
    let short_stall = f64::from(RECORDER_STALL_MS) * 1e-3 / 2.0;
    let long_stall = f64::from(RECORDER_STALL_MS) * 1e-3 * 2.5;
    let phases = [
        (1.0, None),
        (short_stall, Some(libc::SIGSTOP)),
        (1.0, Some(libc::SIGCONT)),
        (long_stall, Some(libc::SIGSTOP)),
        (1.0, Some(libc::SIGCONT)),
    ];
    let period_ns = (1e9 / rate_hz) as u64;
    let start = os::monotonic_ns();
    let mut tick = 0u64;
    let mut windows = Vec::new();
    for (seconds, signal) in phases {
        if let Some(signal) = signal {
            recorder.signal(signal);
        }
        let first = tick + 1;
        for _ in 0..(seconds * rate_hz).round() as u64 {
            os::sleep_until_ns(start + tick * period_ns);
            tick = publisher.publish(*frame).unwrap();
        }
        windows.push(first..=tick);
    }
    std::thread::sleep(Duration::from_millis(200));
    let rest = stop_recorder(recorder, &lines);

    let (messages, records, _) = read(&out);
    let recorded = sequences(&messages, RecordedTopic::Scan);
    let first = *recorded.first().unwrap();
    assert_eq!(recorded.last(), Some(&tick), "nothing lost at the end");
    let recorded: BTreeSet<u64> = recorded.into_iter().collect();
    let missing: Vec<u64> = (first..=tick).filter(|seq| !recorded.contains(seq)).collect();
    // The short stall: every scan published while the recorder stood still is in the file.
    assert!(
        windows[1].clone().all(|seq| recorded.contains(&seq)),
        "lost in the short stall"
    );
    // The long one: the buffer's worth kept, the rest lost, all of them during the stall.
    let stalled = windows[3].clone().count() as u64;
    let buffer = recorder_buffer_of(RecordedTopic::Scan) as u64;
    assert!(
        missing.len() as u64 >= stalled - buffer,
        "{} of {stalled} lost",
        missing.len()
    );
    // All lost while the recorder stood still (give or take the one scan that may have been
    // waiting for its next poll when SIGSTOP arrived).
    let long = windows[3].start() - 1..=*windows[3].end();
    assert!(
        missing.iter().all(|seq| long.contains(seq)),
        "lost outside the long stall {long:?}: {missing:?}"
    );
    // Counted exactly: the final line and the metadata say what the file is missing.
    let summary = rest.last().unwrap();
    let lost = missing.len();
    assert!(
        summary.contains(&format!("{lost} lost (perception/scan {lost})")),
        "{lost} missing; {summary}"
    );
    assert_eq!(
        metadata(&records, "astron.recorder").entries["lost.perception/scan"],
        lost.to_string()
    );
    std::fs::remove_dir_all(dir).unwrap();
}

/// The workspace's Python with the `mcap` package ([`stack::venv_python`]).
fn python() -> PathBuf {
    stack::venv_python("mcap", &["mcap==1.6.0"])
}

/// What the Python `mcap` package reads in `path` (runtime/tests/interop/check_mcap.py).
fn python_reads(python: &Path, path: &Path) -> serde_json::Value {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/interop/check_mcap.py");
    let output = Command::new(python).arg(script).arg(path).output().unwrap();
    assert!(
        output.status.success(),
        "Python's mcap could not read {}:\n{}",
        path.display(),
        String::from_utf8_lossy(&output.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(report["readers_agree"], true, "{report}");
    assert_eq!(report["messages"], report["linear_messages"], "{report}");
    report
}

fn recover(input: &Path, output: &Path) -> String {
    let result = Command::new(env!("CARGO_BIN_EXE_astron"))
        .arg("recover")
        .arg(input)
        .arg(output)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&result.stderr).into_owned();
    assert!(result.status.success(), "{stderr}");
    stderr
}

#[test]
fn a_killed_recorder_leaves_a_file_pythons_mcap_reads_and_recover_makes_it_indexed() {
    let python = python();
    let dir = temp_dir("interop");
    let robot = unique("interop");
    let out = dir.join("run.mcap");
    let ports = Ports::new(
        &runtime::transport::IpcRoot::resolve(None).unwrap(),
        &robot,
        "test-publisher",
    )
    .unwrap();
    let (recorder, _lines, _) = start_recorder(&out, &robot, &[]);
    let mut poses = ports.publisher::<Pose>().unwrap();
    let mut scans = ports.publisher::<Scan>().unwrap();
    let frame = scan();
    let start = os::monotonic_ns();
    for tick in 0..100u64 {
        // 2.5 s: pose at 40 Hz, scans at 20 Hz, then kill -9 in the middle of a chunk.
        os::sleep_until_ns(start + tick * 25_000_000);
        poses.publish(pose(tick as f64)).unwrap();
        if tick % 2 == 0 {
            scans.publish(*frame).unwrap();
        }
    }
    recorder.signal(libc::SIGKILL);
    drop(recorder);

    // Ours, strictly: complete, no summary, the closed chunks' messages (a second or more).
    let (messages, _, has_summary) = read(&out);
    assert!(!has_summary);
    assert!(messages.len() >= 60, "{} messages", messages.len());
    // Theirs: the footer found, no summary, the same messages front to back.
    let report = python_reads(&python, &out);
    assert_eq!(report["summary"], false, "{report}");
    assert_eq!(report["messages"], messages.len(), "{report}");
    assert_eq!(
        report["metadata"],
        serde_json::json!(["astron.recording"]),
        "{report}"
    );

    // Recovered: a finished file with chunk indexes, which the indexed reader uses.
    let recovered = dir.join("recovered.mcap");
    let said = recover(&out, &recovered);
    assert!(said.contains("without a summary"), "{said}");
    let (recovered_messages, records, has_summary) = read(&recovered);
    assert!(has_summary);
    assert_eq!(recovered_messages.len(), messages.len());
    for (ours, original) in recovered_messages.iter().zip(&messages) {
        assert_eq!(
            (
                ours.topic,
                ours.log_time_ns,
                ours.publish_time_ns,
                ours.sequence,
                &ours.payload
            ),
            (
                original.topic,
                original.log_time_ns,
                original.publish_time_ns,
                original.sequence,
                &original.payload
            )
        );
    }
    assert!(metadata(&records, "astron.recover").entries["input_ended"].starts_with("sealed"));
    let report = python_reads(&python, &recovered);
    assert_eq!(report["summary"], true, "{report}");
    assert!(report["chunk_indexes"].as_u64().unwrap() >= 1, "{report}");
    assert_eq!(report["statistics_messages"], messages.len(), "{report}");
    assert_eq!(
        report["metadata"],
        serde_json::json!(["astron.recording", "astron.recover"]),
        "{report}"
    );

    // A kill inside the write of a chunk cuts the file short in that chunk (here: at its last
    // message): recover keeps the chunks before it.
    let bytes = std::fs::read(&out).unwrap();
    let cut = dir.join("cut.mcap");
    let cut_at = usize::try_from(messages.last().unwrap().offset).unwrap();
    std::fs::write(&cut, &bytes[..cut_at]).unwrap();
    let recovered_cut = dir.join("recovered-cut.mcap");
    let said = recover(&cut, &recovered_cut);
    assert!(said.contains("intact up to byte"), "{said}");
    let (cut_messages, _, _) = read(&recovered_cut);
    assert!(!cut_messages.is_empty() && cut_messages.len() < messages.len());
    let report = python_reads(&python, &recovered_cut);
    assert_eq!(report["statistics_messages"], cut_messages.len(), "{report}");
    // Never over an existing file.
    let refused = Command::new(env!("CARGO_BIN_EXE_astron"))
        .arg("recover")
        .arg(&out)
        .arg(&recovered)
        .output()
        .unwrap();
    assert!(!refused.status.success());
    assert!(String::from_utf8_lossy(&refused.stderr).contains("never overwritten"));
    std::fs::remove_dir_all(dir).unwrap();
}

/// One frame of `T` from this process, stamped now; the publisher, to keep (its samples
/// go with it).
fn publish_one<T: runtime::transport::Topic + 'static>(
    ports: &Ports,
    frame: &T::Payload,
) -> Box<dyn std::any::Any> {
    let mut frame = *frame;
    runtime::transport::Stamped::header_mut(&mut frame).stamp_ns = os::monotonic_ns();
    let mut publisher = ports.publisher::<T>().unwrap();
    publisher.publish_from(&frame).unwrap();
    Box::new(publisher)
}

#[test]
fn the_recorder_records_every_topic_and_pythons_mcap_sees_each_channel_in_the_file_and_its_export() {
    use perception_bridge::wire::{
        task_kind, CmdVel, Gaze, HriRequest, HriResult, MapFrame, ObjectsFrame, Odometry, PersonsFrame,
        PlanPath, RuntimeStatus, TaskRequest, TaskStatus,
    };
    use runtime::transport::{
        CmdVelTopic, GazeTopic, HriRequests, HriResults, MapTopic, Objects, Odom, Persons, PlanTopic, Status,
        TaskRequests, TaskStatusTopic,
    };
    let python = python();
    let dir = temp_dir("everytopic");
    let robot = unique("everytopic");
    let out = dir.join("run.mcap");
    let ports = Ports::new(
        &runtime::transport::IpcRoot::resolve(None).unwrap(),
        &robot,
        "test-publisher",
    )
    .unwrap();
    let result = HriResult {
        request_id: 1,
        outcome: perception_bridge::wire::outcome::SUCCEEDED,
        ..HriResult::default()
    };
    let goto = TaskRequest {
        id: 3,
        kind: task_kind::GOTO,
        goal: [1.0, 2.0, 0.0],
        tolerance: 0.3,
        ..TaskRequest::default()
    };
    let mut map = MapFrame::new_boxed();
    map.resolution = 0.05;
    (map.width, map.height, map.count) = (2, 2, 4);
    let mut plan = PlanPath {
        task_id: 3,
        count: 2,
        ..PlanPath::default()
    };
    plan.points[1] = [1.0, 2.0];
    let started_wall = os::wall_ns();
    let live_foxglove = dir.join("live-foxglove.mcap");
    let (recorder, lines, _) = start_recorder(&out, &robot, &["--foxglove", live_foxglove.to_str().unwrap()]);
    let publishers = vec![
        publish_one::<Persons>(&ports, &PersonsFrame::default()),
        publish_one::<Scan>(&ports, &scan()),
        publish_one::<Pose>(&ports, &pose(1.0)),
        publish_one::<Objects>(&ports, &ObjectsFrame::default()),
        publish_one::<CmdVelTopic>(&ports, &CmdVel::default()),
        publish_one::<Odom>(&ports, &Odometry::default()),
        publish_one::<HriRequests>(&ports, &HriRequest::default()),
        publish_one::<HriResults>(&ports, &result),
        publish_one::<GazeTopic>(&ports, &Gaze::default()),
        publish_one::<Status>(&ports, &RuntimeStatus::default()),
        publish_one::<TaskRequests>(&ports, &goto),
        publish_one::<TaskStatusTopic>(&ports, &TaskStatus::default()),
        publish_one::<MapTopic>(&ports, &map),
        publish_one::<PlanTopic>(&ports, &plan),
    ];
    // The recorder polls every 2 ms; the samples stay while their publishers live.
    std::thread::sleep(Duration::from_millis(300));
    let summary = stop_recorder(recorder, &lines);
    let stopped_wall = os::wall_ns();
    drop(publishers);

    let (messages, _, _) = read(&out);
    let topics: BTreeSet<RecordedTopic> = messages.iter().map(|message| message.topic).collect();
    assert_eq!(topics.len(), RecordedTopic::COUNT, "{topics:?}; {summary:?}");
    assert_eq!(RecordedTopic::COUNT, 14);
    let recorded_plan = messages
        .iter()
        .find_map(|message| match &message.payload {
            Payload::Plan(frame) => Some(frame.validated().unwrap().to_vec()),
            _ => None,
        })
        .unwrap();
    assert_eq!(recorded_plan, [[0.0, 0.0], [1.0, 2.0]]);
    // An independent reader sees one channel per topic, in the recording and in its export.
    let export = dir.join("export.mcap");
    let exported = Command::new(env!("CARGO_BIN_EXE_astron"))
        .arg("export")
        .arg(&out)
        .arg(&export)
        .output()
        .unwrap();
    assert!(
        exported.status.success(),
        "{}",
        String::from_utf8_lossy(&exported.stderr)
    );
    for file in [&out, &export] {
        let report = python_reads(&python, file);
        let channels = report["topics"].as_object().unwrap();
        assert_eq!(channels.len(), 14, "{report}");
        assert!(channels.contains_key("runtime/plan"), "{report}");
    }

    // For Foxglove: every `foxglove.*` message decodes with Foxglove's own published schemas,
    // beside the 14 raw channels, and every log time is on the wall clock of the recording.
    // The file `record --foxglove` wrote as it recorded holds the same channels.
    let foxglove = dir.join("foxglove.mcap");
    let recorded = foxglove_reads(&live_foxglove);
    let report = foxglove_reads(&export_foxglove(&out, &foxglove, &[]));
    let channels = report["channels"].as_object().unwrap();
    let counts = |report: &serde_json::Value| -> Vec<(String, u64)> {
        let channels = report["channels"].as_object().unwrap();
        channels
            .iter()
            .map(|(topic, entry)| (topic.clone(), entry["count"].as_u64().unwrap()))
            .collect()
    };
    assert_eq!(
        counts(&recorded),
        counts(&report),
        "recorded {recorded}\nexported {report}"
    );
    for (topic, schema) in [
        ("/scan", "foxglove.LaserScan"),
        ("/tf", "foxglove.FrameTransforms"),
        ("/pose", "foxglove.PoseInFrame"),
        ("/scene", "foxglove.SceneUpdate"),
        ("/map", "foxglove.Grid"),
        ("/log", "foxglove.Log"),
    ] {
        assert_eq!(channels[topic]["schema"], schema, "{report}");
    }
    assert_eq!(channels.len(), 14 + 6, "{report}");
    assert_eq!(channels["/scan"]["ranges_max_len"], 300, "{report}");
    assert_eq!(
        channels["/scan"]["frame_ids"],
        serde_json::json!(["laser"]),
        "{report}"
    );
    assert_eq!(channels["/map"]["size"], serde_json::json!([2, 2]), "{report}");
    assert_eq!(
        channels["/scene"]["last_entities"]["plan"]["lines"], 1,
        "{report}"
    );
    let wall = |topic: &str, key: &str| channels[topic][key].as_u64().unwrap();
    for topic in channels.keys() {
        assert!(
            wall(topic, "log_time_min") >= started_wall && wall(topic, "log_time_max") <= stopped_wall,
            "{topic} is not between the wall-clock start {started_wall} and end {stopped_wall}: {report}"
        );
    }
    std::fs::remove_dir_all(dir).unwrap();
}

/// `astron export --foxglove IN OUT ARGS…`; its stderr.
fn export_foxglove(input: &Path, output: &Path, arguments: &[&str]) -> PathBuf {
    let exported = Command::new(env!("CARGO_BIN_EXE_astron"))
        .args(["export", "--foxglove"])
        .arg(input)
        .arg(output)
        .args(arguments)
        .output()
        .unwrap();
    assert!(
        exported.status.success(),
        "{}",
        String::from_utf8_lossy(&exported.stderr)
    );
    output.to_owned()
}

/// What `runtime/tests/foxglove/read_export.py` reads in a Foxglove export: the Python `mcap`
/// package and Foxglove's published protobuf schemas (`foxglove-schemas-protobuf`).
fn foxglove_reads(path: &Path) -> serde_json::Value {
    let python = stack::venv_python(
        "mcap, foxglove_schemas_protobuf",
        &["mcap==1.6.0", "foxglove-schemas-protobuf==0.4.0"],
    );
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/foxglove/read_export.py");
    let output = Command::new(python).arg(script).arg(path).output().unwrap();
    assert!(
        output.status.success(),
        "Foxglove's schemas could not read {}:\n{}",
        path.display(),
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).unwrap()
}

#[test]
fn the_cafe_demo_for_foxglove_shows_the_world_as_it_ended_and_the_runs_events() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let dir = temp_dir("foxcafe");
    let out = export_foxglove(
        &root.join("fixtures/recordings/cafe-demo.mcap"),
        &dir.join("cafe.mcap"),
        &[
            "--scenario",
            root.join("fixtures/scenarios/astron-exp2.json").to_str().unwrap(),
        ],
    );
    let report = foxglove_reads(&out);
    let channels = &report["channels"];
    // One LaserScan per recorded scan, at the same (wall-clock) log times.
    assert_eq!(
        channels["/scan"]["count"], channels["perception/scan"]["count"],
        "{report}"
    );
    assert_eq!(
        channels["/scan"]["log_time_min"], channels["perception/scan"]["log_time_min"],
        "{report}"
    );
    // The recording predates the clock metadata: its modification time dates it, never 1970.
    let year_2020_ns = 1_577_836_800_000_000_000_u64;
    assert!(
        channels["/scan"]["log_time_min"].as_u64().unwrap() > year_2020_ns,
        "{report}"
    );
    let pairs = &channels["/tf"]["pairs"];
    for pair in ["map->base_link", "base_link->laser", "base_link->camera"] {
        assert!(
            pairs.as_array().unwrap().iter().any(|p| p == pair),
            "{pair}: {report}"
        );
    }
    let last = channels["/scene"]["last_entities"].as_object().unwrap();
    assert!(last.contains_key("outline"), "{report}");
    // The scenario's strategies as `astron plan` finds them, the best one's action where the
    // robot stands for it, and the world as it ended: the chair that strategy clears is
    // faint, where it stood.
    let strategies = last["strategies"]["texts"].as_array().unwrap();
    assert!(
        strategies.iter().any(|t| t == "chair1 removed (best)"),
        "{report}"
    );
    assert_eq!(
        last["actions"]["texts"],
        serde_json::json!(["speech2 person2"]),
        "{report}"
    );
    assert_eq!(
        last["object/chair1"]["texts"],
        serde_json::json!(["chair1 (removed)"]),
        "{report}"
    );
    assert!(
        last["object/chair1"]["alpha"][0].as_f64().unwrap() < 0.5,
        "{report}"
    );
    assert_eq!(last["object/chair2"]["alpha"][0], 1.0, "{report}");
    let logs: Vec<&str> = channels["/log"]["messages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m.as_str().unwrap())
        .collect();
    assert!(logs.iter().any(|m| m.starts_with("hri request")), "{logs:?}");
    assert!(logs.iter().any(|m| m.contains("succeeded")), "{logs:?}");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn a_restarted_recorder_never_truncates_its_foxglove_file_and_refuses_the_recording_as_one() {
    let dir = temp_dir("foxrestart");
    let robot = unique("foxrestart");
    let out = dir.join("run.mcap");
    let fox = dir.join("fox.mcap");
    let fox_arg = fox.to_str().unwrap();
    let (recorder, lines, _) = start_recorder(&out, &robot, &["--foxglove", fox_arg]);
    stop_recorder(recorder, &lines);
    let first = std::fs::read(&fox).unwrap();
    // The same command again (a restart): the recording goes on in run.1.mcap, the Foxglove
    // file in fox.1.mcap, and the first of each is left as it was.
    let (recorder, lines, _) = start_recorder(&out, &robot, &["--foxglove", fox_arg]);
    stop_recorder(recorder, &lines);
    assert_eq!(std::fs::read(&fox).unwrap(), first, "fox.mcap was rewritten");
    assert!(dir.join("fox.1.mcap").exists());
    assert!(dir.join("run.1.mcap").exists());
    // The recording's own file as the Foxglove file is bad input, before anything is written.
    let refused = Command::new(env!("CARGO_BIN_EXE_astron"))
        .arg("record")
        .arg(&out)
        .args(["--robot", &robot, "--foxglove"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(refused.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(stderr.contains("that is the recording's own file"), "{stderr}");
    std::fs::remove_dir_all(dir).unwrap();
}
