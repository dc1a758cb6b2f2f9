//! Process logs never block the control loop: `astron run` with its stderr a pipe that nobody
//! reads, and `RUST_LOG=trace` (a line every tick) so that the pipe (64 KiB) and then the
//! log writer's queue fill within seconds, keeps its rate. With a blocking writer the loop
//! thread would stop in `write(2)` once the pipe is full, and `runtime/status` would stop.

mod stack;

use std::process::Stdio;
use std::time::{Duration, Instant};

use perception_bridge::wire::RuntimeStatus;
use runtime::transport::{IpcRoot, Ports, Status};
use stack::{astron, fixture, temp_dir, unique, wait_exit, Process};

/// The loop's rate here: high, so that a line every tick fills the pipe quickly.
const RATE_HZ: f64 = 200.0;

/// Loop time the rate is measured over, after the log writer has certainly been dropping.
const WINDOW_S: f64 = 6.0;

/// Waits for a status frame newer than `after` (seconds of loop time past `after`'s stamp,
/// `min_gap_s`); panics when none comes for 15 s, which is what a blocked loop looks like.
fn next_status(
    status_in: &runtime::transport::Subscriber<Status>,
    after: &RuntimeStatus,
    min_gap_s: f64,
) -> RuntimeStatus {
    let mut last_news = Instant::now();
    let mut status = RuntimeStatus::default();
    let mut seen = after.header.stamp_ns;
    loop {
        status_in.latest(&mut status).unwrap();
        if status.header.stamp_ns > seen {
            seen = status.header.stamp_ns;
            last_news = Instant::now();
            if (status.header.stamp_ns - after.header.stamp_ns) as f64 * 1e-9 >= min_gap_s {
                return status;
            }
        }
        assert!(
            last_news.elapsed() < Duration::from_secs(15),
            "no runtime/status for 15 s: the loop is blocked (last {after:?})"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_full_stderr_pipe_drops_log_lines_and_the_loop_keeps_its_rate() {
    let robot = unique("fullerr");
    let dir = temp_dir("fullerr");
    let config = dir.join("runtime.toml");
    std::fs::write(
        &config,
        format!(
            "robot = {robot:?}\nscenario = {:?}\n\n[control]\nrate_hz = {RATE_HZ}\n",
            fixture("astron-exp2.json").display().to_string()
        ),
    )
    .unwrap();
    let report = dir.join("execution.json");
    let ports = Ports::new(&IpcRoot::resolve(None).unwrap(), &robot, "test-status").unwrap();
    let status_in = ports.subscriber::<Status>().unwrap();
    let mut child = astron()
        .args(["run", "--config"])
        .arg(&config)
        .arg("--report")
        .arg(&report)
        .env("RUST_LOG", "trace")
        .env_remove("JOURNAL_STREAM")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Held open and never read: the pipe fills and stays full.
    let _stderr = child.stderr.take().unwrap();
    let mut runtime = Process(child);

    // At 200 lines a second of ~130 bytes, the pipe is full after about 2.5 s and the writer's
    // queue (1024 lines) 5 s later; from 10 s of loop time on, lines are being dropped.
    let first = next_status(&status_in, &RuntimeStatus::default(), 0.0);
    let start = next_status(&status_in, &first, 10.0);
    let end = next_status(&status_in, &start, WINDOW_S);

    let elapsed_s = (end.header.stamp_ns - start.header.stamp_ns) as f64 * 1e-9;
    let ticks = end.ticks - start.ticks;
    let expected = elapsed_s * RATE_HZ;
    // Generous: a shared, loaded machine may miss some periods, but a writer that blocked
    // would stop the loop for good.
    assert!(
        ticks as f64 >= 0.8 * expected,
        "{ticks} ticks in {elapsed_s:.2} s of loop time, {expected:.0} expected"
    );
    let skipped = end.skipped_periods - start.skipped_periods;
    assert!(
        (skipped as f64) <= 0.05 * expected,
        "{skipped} periods skipped in {elapsed_s:.2} s"
    );

    let terminated = std::process::Command::new("kill")
        .arg(runtime.0.id().to_string())
        .status()
        .unwrap();
    assert!(terminated.success());
    let status = wait_exit(&mut runtime, Duration::from_secs(30));
    assert!(status.code().is_some(), "the runtime ended by a signal: {status}");
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    // The pipe was full and the queue too: lines were dropped, and counted.
    let dropped = report["log_lines_dropped"].as_u64().unwrap();
    assert!(
        dropped > 0,
        "no log line dropped: was the pipe ever full? {report:#}"
    );
    // The new counts are in the report by name.
    assert!(report["stale_by_topic"]["scan"].is_u64(), "{report:#}");
    assert!(report["future_stamped_by_topic"]["pose"].is_u64(), "{report:#}");
}

#[test]
fn a_rust_log_that_does_not_parse_is_bad_input_naming_it() {
    let output = astron()
        .args(["plan", "fixtures/scenarios/astron-exp2.json"])
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
        .env("RUST_LOG", "runtime=loud")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.starts_with("astron: RUST_LOG=\"runtime=loud\": "),
        "{stderr}"
    );
    assert!(output.stdout.is_empty(), "nothing ran");
    // A good one changes nothing of the command's output.
    let output = astron()
        .args(["plan", "fixtures/scenarios/astron-exp2.json"])
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
        .env("RUST_LOG", "info,runtime=debug")
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(0));
    assert!(
        output.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
}
