//! The Foxglove live view as a viewer meets it: `astron demo --foxglove` runs the simulated café
//! while a WebSocket client written from the protocol's spec (Python `websockets`,
//! runtime/tests/foxglove/live_client.py) subscribes to the live scan, transforms, scene, log
//! and the raw `runtime/status`, and decodes what it receives with Foxglove's own published
//! schemas (`foxglove-schemas-protobuf`); an approach task's potential field arrives on
//! `/field`. The export's tests are in recorder.rs.
//!
//! The Python is `.venv/bin/python` at the workspace root (`.ci/run` makes it). Time limits are
//! generous deadlines for a loaded machine, not performance claims.

mod stack;

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use stack::{astron, spawn_logged, temp_dir, wait_for_line};

/// The workspace's Python with `websockets` and Foxglove's schemas ([`stack::venv_python`]).
fn python() -> std::path::PathBuf {
    stack::venv_python(
        "websockets, foxglove_schemas_protobuf",
        &["websockets==15.0.1", "foxglove-schemas-protobuf==0.4.0"],
    )
}

/// The `ws://` address a process's "Foxglove live view … on ws://HOST:PORT" line names.
fn live_url(lines: &std::sync::mpsc::Receiver<String>, needle: &str) -> String {
    let line = wait_for_line(lines, needle, Duration::from_secs(120));
    line[line.find("ws://").unwrap()..]
        .split_whitespace()
        .next()
        .unwrap()
        .to_string()
}

/// What `live_client.py` decoded at `url` in `seconds`, subscribed to `topics`.
fn watch(python: &Path, url: &str, seconds: &str, topics: &[&str]) -> serde_json::Value {
    let output = Command::new(python)
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/foxglove/live_client.py"))
        .args([url, seconds])
        .args(topics)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "the viewer failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).unwrap()
}

#[test]
fn a_viewer_subscribed_to_a_running_demo_receives_decodable_scans_scenes_and_status() {
    let python = python();
    let dir = temp_dir("foxlive");
    let mut demo = astron();
    demo.args(["demo", "--no-record", "--foxglove", "127.0.0.1:0"])
        .arg("--out")
        .arg(dir.join("out"));
    let (mut demo, lines) = spawn_logged(demo);
    let url = live_url(&lines, "Foxglove live view on ws://");
    let seen = watch(
        &python,
        &url,
        "6",
        &["/scan", "/tf", "/scene", "/log", "runtime/status"],
    );
    assert_eq!(seen["server"], "astron", "{seen}");
    let topics = &seen["topics"];
    assert_eq!(topics["/scan"]["schema"], "foxglove.LaserScan", "{seen}");
    assert_eq!(topics["/scan"]["frame_id"], "laser", "{seen}");
    assert!(topics["/scan"]["ranges"].as_u64().unwrap() > 0, "{seen}");
    // At most the view's 10 Hz (and some slack for a late poll) over the 6 s watched.
    assert!(topics["/scan"]["count"].as_u64().unwrap() <= 70, "{seen}");
    let pairs = topics["/tf"]["pairs"].as_array().unwrap();
    assert!(pairs.iter().any(|p| p == "map->base_link"), "{seen}");
    let entities = topics["/scene"]["entity_ids"].as_array().unwrap();
    assert!(entities.iter().any(|e| e == "outline"), "{seen}");
    assert!(
        entities
            .iter()
            .any(|e| e.as_str().unwrap().starts_with("object/")),
        "{seen}"
    );
    assert!(topics["runtime/status"]["ticks"].as_u64().unwrap() > 0, "{seen}");
    // The runtime's own log lines, its 1 Hz status line among them, as `foxglove.Log`.
    let logs = topics["/log"]["messages"].as_array().unwrap();
    assert!(
        logs.iter().any(|m| m.as_str().unwrap().contains("| rejected ")),
        "{seen}"
    );
    // Wall-clock log times (after 2020), not monotonic ones.
    assert!(
        topics["/scan"]["log_time_min"].as_u64().unwrap() > 1_577_836_800_000_000_000,
        "{seen}"
    );
    // The view changes nothing for the run: the demo still finishes its task.
    let status = stack::wait_exit(&mut demo, Duration::from_secs(240));
    assert!(status.success(), "the demo with a live view failed: {status:?}");
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn an_approach_task_shows_its_potential_field_live() {
    let python = python();
    let dir = temp_dir("foxfield");
    let mut demo = astron();
    demo.args(["demo", "--no-record", "--foxglove", "127.0.0.1:0"])
        .arg("--out")
        .arg(dir.join("out"))
        .arg(stack::fixture("mpf-3.1.json"));
    let (mut demo, lines) = spawn_logged(demo);
    let url = live_url(&lines, "Foxglove live view on ws://");
    let seen = watch(&python, &url, "10", &["/field"]);
    let field = &seen["topics"]["/field"];
    assert_eq!(field["schema"], "foxglove.Grid", "{seen}");
    assert_eq!(field["fields"], serde_json::json!(["potential"]), "{seen}");
    // mpf-3.1's 6 × 5 m room at the field's 5 cm: 120 × 100 cells, people and furniture
    // blocked (NaN), the rest finite.
    assert_eq!(field["columns"], 120, "{seen}");
    assert_eq!(field["rows"], 100, "{seen}");
    let finite = field["finite_cells"].as_u64().unwrap();
    assert!(finite > 0 && finite < 120 * 100, "{seen}");
    let status = stack::wait_exit(&mut demo, Duration::from_secs(240));
    assert!(
        status.success(),
        "the approach demo with a live view failed: {status:?}"
    );
    std::fs::remove_dir_all(dir).ok();
}

/// What it costs to record and to watch a robot: frames published from this process at a real
/// robot's rates (1 081-beam scans at 40 Hz, pose at 40 Hz, 3 people at 5 Hz, the semantic map
/// at 10 Hz with a chair moving so every scene update is new, status at 20 Hz, a plan at 1 Hz)
/// for 30 s per case, back to back: the recorder alone, the recorder writing a Foxglove file
/// beside its recording, the live view with no viewer, the live view with a viewer subscribed
/// to every channel. Each process reports its own CPU time in its exit line.
///
/// `cargo test --release -p runtime --test foxglove -- --ignored --nocapture foxglove_cost`
#[test]
#[ignore = "a 2-minute measurement; BENCHMARKS.md"]
fn foxglove_cost_at_robot_rates() {
    use perception_bridge::wire::{
        relation_kind, shape_kind, ObjectWire, ObjectsFrame, PersonsFrame, PlanPath, PoseFrame,
        RuntimeStatus, ScanFrame, WireName,
    };
    use runtime::platform::os;
    use runtime::transport::{IpcRoot, Objects, Persons, PlanTopic, Ports, Pose, Scan, Status};
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::Arc;

    let seconds = 30.0;
    let python = python();
    let robot = stack::unique("foxcost");
    let dir = temp_dir("foxcost");
    let stop = Arc::new(AtomicBool::new(false));
    let publisher = {
        let robot = robot.clone();
        let stop = stop.clone();
        std::thread::spawn(move || {
            let ports = Ports::new(&IpcRoot::resolve(None).unwrap(), &robot, "cost-publisher").unwrap();
            let mut scans = ports.publisher::<Scan>().unwrap();
            let mut poses = ports.publisher::<Pose>().unwrap();
            let mut persons = ports.publisher::<Persons>().unwrap();
            let mut objects = ports.publisher::<Objects>().unwrap();
            let mut status = ports.publisher::<Status>().unwrap();
            let mut plans = ports.publisher::<PlanTopic>().unwrap();
            let mut scan = Box::new(ScanFrame {
                angle_min: -2.35,
                angle_increment: 4.7 / 1080.0,
                range_min: 0.05,
                range_max: 20.0,
                count: 1081,
                ..ScanFrame::default()
            });
            let mut people = Box::<PersonsFrame>::default();
            people.count = 3;
            for (i, person) in people.persons.iter_mut().take(3).enumerate() {
                for joint in &mut person.joints {
                    joint.position_map = [2.0 + i as f32, 1.0, 1.0];
                    joint.confidence = 0.9;
                }
            }
            let mut map = Box::<ObjectsFrame>::default();
            map.count = 12;
            for (i, object) in map.objects.iter_mut().take(12).enumerate() {
                *object = ObjectWire {
                    id: WireName::new(&format!("object{i}")).unwrap(),
                    label: WireName::new(if i % 2 == 0 { "table" } else { "chair" }).unwrap(),
                    pose: [i as f64, 2.0, 0.0],
                    shape_kind: shape_kind::RECT,
                    relation: relation_kind::NONE,
                    dimensions: [0.5, 0.5],
                    ..ObjectWire::default()
                };
            }
            let mut plan = Box::new(PlanPath {
                count: 200,
                ..PlanPath::default()
            });
            for (i, point) in plan.points.iter_mut().take(200).enumerate() {
                *point = [i as f64 * 0.05, 1.0];
            }
            let period_ns = 25_000_000; // 40 Hz
            let mut next = os::monotonic_ns();
            let mut tick = 0_u64;
            while !stop.load(Ordering::Relaxed) {
                next += period_ns;
                os::sleep_until_ns(next);
                let now = os::monotonic_ns();
                for (i, range) in scan.ranges.iter_mut().take(1081).enumerate() {
                    *range = 3.0 + ((i as u64 + tick) % 50) as f32 * 0.01;
                }
                scan.header.stamp_ns = now;
                scans.publish_from(&scan).unwrap();
                let pose = PoseFrame {
                    x: 1.0 + (tick as f64 * 0.01).sin(),
                    y: 1.0,
                    yaw: 0.1,
                    ..PoseFrame::default()
                };
                poses
                    .publish(PoseFrame {
                        header: perception_bridge::wire::Header {
                            stamp_ns: now,
                            seq: 0,
                        },
                        ..pose
                    })
                    .unwrap();
                if tick.is_multiple_of(8) {
                    people.header.stamp_ns = now;
                    persons.publish_from(&people).unwrap();
                }
                if tick.is_multiple_of(4) {
                    map.objects[1].pose[0] = 1.0 + (tick % 40) as f64 * 0.05;
                    map.revision += 1;
                    map.header.stamp_ns = now;
                    objects.publish_from(&map).unwrap();
                }
                if tick.is_multiple_of(2) {
                    let report = RuntimeStatus {
                        header: perception_bridge::wire::Header {
                            stamp_ns: now,
                            seq: 0,
                        },
                        ticks: tick,
                        ..RuntimeStatus::default()
                    };
                    status.publish_from(&report).unwrap();
                }
                if tick.is_multiple_of(40) {
                    plan.header.stamp_ns = now;
                    plans.publish_from(&plan).unwrap();
                }
                tick += 1;
            }
        })
    };
    std::thread::sleep(Duration::from_millis(500));
    let duration = seconds.to_string();
    let cpu_of = |lines: &[String], span: &str| -> String {
        lines
            .iter()
            .rev()
            .find(|line| line.contains(span) && line.contains("% of a core"))
            .cloned()
            .unwrap_or_else(|| format!("no cpu line in {lines:?}"))
    };
    let finish = |mut process: stack::Process, lines: std::sync::mpsc::Receiver<String>| -> Vec<String> {
        let status = stack::wait_exit(&mut process, Duration::from_secs(120));
        assert!(status.success());
        lines.try_iter().collect()
    };
    let mut report = Vec::new();
    for (case, foxglove) in [("recorder", false), ("recorder + --foxglove", true)] {
        let mut command = astron();
        command
            .arg("record")
            .arg(dir.join(format!("{}.mcap", report.len())))
            .args(["--robot", &robot, "--duration", &duration, "--overwrite"]);
        if foxglove {
            command.arg("--foxglove").arg(dir.join("fox.mcap"));
        }
        let (process, lines) = spawn_logged(command);
        let lines = finish(process, lines);
        report.push(format!("{case}: {}", cpu_of(&lines, "record")));
    }
    for (case, viewer) in [
        ("live view, no viewer", false),
        ("live view, a viewer on every channel", true),
    ] {
        let mut command = astron();
        command.args([
            "view",
            "--robot",
            &robot,
            "--foxglove",
            "127.0.0.1:0",
            "--duration",
            &duration,
        ]);
        let (process, lines) = spawn_logged(command);
        let url = live_url(&lines, "live view of");
        if viewer {
            let seen = watch(
                &python,
                &url,
                &(seconds - 3.0).to_string(),
                &[
                    "/scan",
                    "/tf",
                    "/pose",
                    "/scene",
                    "/log",
                    "runtime/status",
                    "perception/scan",
                    "perception/persons",
                    "perception/objects",
                    "localization/pose",
                ],
            );
            let counts: Vec<String> = seen["topics"]
                .as_object()
                .unwrap()
                .iter()
                .map(|(topic, entry)| format!("{topic} {}", entry["count"]))
                .collect();
            report.push(format!("  the viewer received: {}", counts.join(", ")));
        }
        let lines = finish(process, lines);
        report.push(format!("{case}: {}", cpu_of(&lines, "view")));
    }
    stop.store(true, Ordering::Relaxed);
    publisher.join().unwrap();
    for line in &report {
        println!("{line}");
    }
    std::fs::remove_dir_all(dir).ok();
}
