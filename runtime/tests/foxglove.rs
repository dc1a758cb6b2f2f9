//! The Foxglove live view as a viewer meets it: `astron demo --foxglove` runs the simulated café
//! while a WebSocket client written from the protocol's spec (Python `websockets`,
//! runtime/tests/foxglove/live_client.py) subscribes to the live scan, transforms, scene, log
//! and the raw `runtime/status`, and decodes what it receives with Foxglove's own published
//! schemas (`foxglove-schemas-protobuf`). The export's tests are in recorder.rs.
//!
//! The Python is `.venv/bin/python` at the workspace root (`.ci/run` makes it). Time limits are
//! generous deadlines for a loaded machine, not performance claims.

mod stack;

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use stack::{astron, spawn_logged, temp_dir, wait_for_line};

#[test]
fn a_viewer_subscribed_to_a_running_demo_receives_decodable_scans_scenes_and_status() {
    let python = stack::venv_python(
        "websockets, foxglove_schemas_protobuf",
        &["websockets==15.0.1", "foxglove-schemas-protobuf==0.4.0"],
    );
    let dir = temp_dir("foxlive");
    let mut demo = astron();
    demo.args(["demo", "--no-record", "--foxglove", "127.0.0.1:0"])
        .arg("--out")
        .arg(dir.join("out"));
    let (mut demo, lines) = spawn_logged(demo);
    let line = wait_for_line(&lines, "Foxglove live view on ws://", Duration::from_secs(120));
    let url = line[line.find("ws://").unwrap()..]
        .split_whitespace()
        .next()
        .unwrap()
        .to_string();
    let output = Command::new(&python)
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/foxglove/live_client.py"))
        .args([&url, "6", "/scan", "/tf", "/scene", "/log", "runtime/status"])
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "the viewer failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    let seen: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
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
