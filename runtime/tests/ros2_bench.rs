//! The ROS 2 bridge measured (issue 15, "Measure"): its latency on loopback against the
//! harness's own Zenoh baseline from the same run, and 40 Hz scans + 20 Hz odometry + 5 Hz
//! people for as long as asked with nothing lost and the bridge's memory and CPU sampled.
//!
//! The ROS 2 side is `runtime/tests/ros2/harness.py bench` (eclipse-zenoh and rosbags' CDR):
//! 1 081-beam `LaserScan`s at 40 Hz, `Odometry` at 20 Hz and `astron_msgs/Persons` (2 persons,
//! the types registered in rosbags from this crate's `.msg` texts) at 5 Hz, each header
//! stamped with the wall clock right before `put`; a second session of the harness subscribes
//! the same keys through the same endpoint (its baseline: harness → bridge's Zenoh peer →
//! harness) and `cmd_vel` as `TwistStamped`.
//!
//! The astron side: `astron bridge`, `astron base-driver --ros2` with
//! `[ros] cmd_vel_stamped = true`, and this test in two roles:
//! - **a probe** polling iceoryx2 (`perception/scan`, `perception/persons`, `base/odom`) every
//!   ~50 µs. The bridge rebases a ROS stamp onto `CLOCK_MONOTONIC` keeping its age, so arrival
//!   − `header.stamp_ns` is the one-way latency from the harness's `put`. A sample seen at a
//!   poll arrived after the previous poll: both bounds are kept (`upper` = seen, the figure
//!   reported; `lower` = previous poll), so the probe's own granularity is visible, not hidden;
//! - **the runtime** (it holds `Role::Runtime`, the only publisher the base driver obeys):
//!   `CmdVel` at 20 Hz, freshly stamped. The base back-end sends a fresh command at once, as a
//!   `TwistStamped` carrying that stamp on the wall clock, and heartbeats stamped when sent;
//!   the harness keeps every `[stamp, receive]` pair and the fresh commands are picked out by
//!   their stamps (each sent stamp, as the wall clock read it, within 20 µs).
//!
//! Asserted: what is behaviour — every scan, odometry and persons message the harness sent was
//! received and forwarded by the bridge with nothing refused or dropped, and arrived on
//! iceoryx2 with consecutive sequence numbers; the fresh commands came through with their
//! stamps. Not asserted: any time (latencies, CPU and memory are printed as JSON).
//!
//! ```sh
//! cargo test --release -p runtime --test ros2_bench -- --ignored --nocapture
//! ASTRON_BRIDGE_BENCH_S=600 cargo test --release -p runtime --test ros2_bench -- --ignored --nocapture
//! ```
//! `ASTRON_BRIDGE_BENCH_S`: seconds of publishing (60); `ASTRON_BRIDGE_BENCH_OUT`: also write
//! the JSON summary to this file. Needs `.venv/bin/python` with eclipse-zenoh, rosbags and numpy
//! (as `ros2_bridge.rs`).

mod stack;

use std::collections::BTreeMap;
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use hdrhistogram::Histogram;
use perception_bridge::ros2::msg::{PERSONS_MSG_DEFINITION, PERSON_MSG_DEFINITION};
use perception_bridge::wire::{CmdVel, Header};
use runtime::platform::os;
use runtime::ros2::clock::Now;
use runtime::transport::{CmdVelTopic, IpcRoot, Odom, Persons, Ports, Role, Scan};
use serde_json::{json, Value};
use stack::{astron, spawn_logged, temp_dir, unique, wait_exit, wait_for_line, Process};

/// The interpreter of the interop venv (as in `ros2_bridge.rs`).
fn python() -> PathBuf {
    let python = Path::new(env!("CARGO_MANIFEST_DIR")).join("../.venv/bin/python");
    let ready = Command::new(&python)
        .args(["-c", "import zenoh, rosbags, numpy"])
        .status()
        .is_ok_and(|status| status.success());
    assert!(
        ready,
        "{} with eclipse-zenoh, rosbags and numpy is needed (`.ci/run` installs them: python3 -m venv .venv && .venv/bin/pip install -r runtime/tests/ros2/requirements.txt)",
        python.display()
    );
    python
}

/// A TCP port nobody listens on now.
fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// Seconds of publishing: `ASTRON_BRIDGE_BENCH_S`, else 60.
fn bench_seconds() -> f64 {
    match std::env::var("ASTRON_BRIDGE_BENCH_S") {
        Err(_) => 60.0,
        Ok(text) => match text.trim().parse::<f64>() {
            Ok(seconds) if seconds.is_finite() && (5.0..=86_400.0).contains(&seconds) => seconds,
            _ => panic!("ASTRON_BRIDGE_BENCH_S: expected seconds from 5 to 86400, found {text:?}"),
        },
    }
}

fn histogram() -> Histogram<u64> {
    Histogram::new_with_bounds(1, 600_000_000_000, 3).unwrap()
}

/// p50 / p99 / max of a histogram of nanoseconds, in milliseconds.
fn summary_ms(histogram: &Histogram<u64>) -> Value {
    let ms = |ns: u64| (ns as f64 / 1e3).round() / 1e3;
    json!({
        "count": histogram.len(),
        "p50_ms": ms(histogram.value_at_quantile(0.5)),
        "p99_ms": ms(histogram.value_at_quantile(0.99)),
        "max_ms": ms(histogram.max()),
    })
}

/// What the probe saw of one iceoryx2 topic.
struct Seen {
    received: u64,
    first_seq: Option<u64>,
    last_seq: u64,
    /// Sequence numbers skipped (a sample lost between the bridge and the probe).
    gaps: u64,
    /// A sequence number not above the previous one.
    out_of_order: u64,
    /// Seen at the poll − stamp.
    upper: Histogram<u64>,
    /// The previous poll − stamp: the sample arrived after it.
    lower: Histogram<u64>,
}

impl Seen {
    fn new() -> Self {
        Self {
            received: 0,
            first_seq: None,
            last_seq: 0,
            gaps: 0,
            out_of_order: 0,
            upper: histogram(),
            lower: histogram(),
        }
    }

    fn see(&mut self, header: &Header, previous_poll: u64, now: u64) {
        self.received += 1;
        match self.first_seq {
            None => self.first_seq = Some(header.seq),
            Some(_) if header.seq == self.last_seq + 1 => {}
            Some(_) if header.seq > self.last_seq => self.gaps += header.seq - self.last_seq - 1,
            Some(_) => self.out_of_order += 1,
        }
        self.last_seq = header.seq;
        self.upper
            .saturating_record(now.saturating_sub(header.stamp_ns).max(1));
        self.lower
            .saturating_record(previous_poll.saturating_sub(header.stamp_ns).max(1));
    }

    fn report(&self) -> Value {
        json!({
            "received": self.received,
            "first_seq": self.first_seq,
            "last_seq": self.last_seq,
            "seq_gaps": self.gaps,
            "out_of_order": self.out_of_order,
            "latency": summary_ms(&self.upper),
            "latency_lower_bound": summary_ms(&self.lower),
        })
    }
}

/// The probe's findings.
struct Probe {
    scan: Seen,
    persons: Seen,
    odom: Seen,
    /// Time between two polls.
    poll: Histogram<u64>,
}

/// Lets timer expiries come within 1 µs instead of Linux's default 50 µs slack, so the
/// probe's 50 µs sleeps are what they say (the kernel's wake-up latency remains).
#[allow(unsafe_code)]
fn tight_timer_slack() {
    let slack_ns: libc::c_ulong = 1_000;
    // SAFETY: PR_SET_TIMERSLACK takes one integer argument and changes only this thread's
    // timer slack; the other arguments are ignored.
    unsafe {
        libc::prctl(libc::PR_SET_TIMERSLACK, slack_ns, 0, 0, 0);
    }
}

/// Polls the robot's iceoryx2 topics until `stop`, then once more.
fn probe(robot: &str, ready: std::sync::mpsc::Sender<()>, stop: Arc<AtomicBool>) -> Probe {
    tight_timer_slack();
    let root = IpcRoot::resolve(None).unwrap();
    let ports = Ports::new(&root, robot, &format!("astron/{robot}/probe")).unwrap();
    // The recorder's buffers (1.25 s of each topic): a probe descheduled for a while on this
    // shared machine must not lose samples the bridge delivered.
    let scans = ports.recorder_subscriber::<Scan>().unwrap();
    let persons = ports.recorder_subscriber::<Persons>().unwrap();
    let odometry = ports.recorder_subscriber::<Odom>().unwrap();
    ready.send(()).unwrap();
    let mut found = Probe {
        scan: Seen::new(),
        persons: Seen::new(),
        odom: Seen::new(),
        poll: histogram(),
    };
    let mut previous = os::monotonic_ns();
    loop {
        let last = stop.load(Ordering::Relaxed);
        scans
            .drain(|frame| found.scan.see(&frame.header, previous, os::monotonic_ns()))
            .unwrap();
        persons
            .drain(|frame| found.persons.see(&frame.header, previous, os::monotonic_ns()))
            .unwrap();
        odometry
            .drain(|frame| found.odom.see(&frame.header, previous, os::monotonic_ns()))
            .unwrap();
        let now = os::monotonic_ns();
        found.poll.saturating_record((now - previous).max(1));
        previous = now;
        if last {
            return found;
        }
        std::thread::sleep(Duration::from_micros(50));
    }
}

/// Publishes `CmdVel` at 20 Hz for `seconds` as the robot's runtime; the wall-clock time of
/// each command's stamp.
fn commands(robot: &str, seconds: f64) -> Vec<u64> {
    let root = IpcRoot::resolve(None).unwrap();
    let ports = Ports::for_role(&root, robot, Role::Runtime).unwrap();
    let mut publisher = ports.publisher::<CmdVelTopic>().unwrap();
    let period_ns = 50_000_000;
    let until = os::monotonic_ns() + (seconds * 1e9) as u64;
    let mut next = os::monotonic_ns();
    let mut stamps = Vec::new();
    while next < until {
        os::sleep_until_ns(next);
        let stamp = os::monotonic_ns();
        publisher
            .publish(CmdVel {
                header: Header {
                    stamp_ns: stamp,
                    seq: 0,
                },
                vx: 0.2,
                wz: 0.1,
            })
            .unwrap();
        // As the base back-end rebases it (`clock::to_wall`): the same age on the wall clock.
        let now = Now::read();
        stamps.push(now.wall_ns - (now.monotonic_ns - stamp));
        next += period_ns;
    }
    stamps
}

/// `/proc/PID/status` VmRSS, kB.
fn rss_kb(pid: u32) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    status
        .lines()
        .find_map(|line| line.strip_prefix("VmRSS:"))
        .and_then(|rest| rest.split_whitespace().next())
        .and_then(|kb| kb.parse().ok())
        .unwrap_or_else(|| panic!("no VmRSS in /proc/{pid}/status"))
}

#[allow(unsafe_code)]
fn clock_ticks_per_second() -> f64 {
    // SAFETY: sysconf has no preconditions and reads a constant.
    let ticks = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    assert!(ticks > 0, "sysconf(_SC_CLK_TCK) = {ticks}");
    ticks as f64
}

/// utime + stime of `pid` from `/proc/PID/stat`, seconds.
fn cpu_s(pid: u32) -> f64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap();
    // Fields after the command name in parentheses (which may hold spaces): state is field 3,
    // utime 14 and stime 15.
    let rest = &stat[stat.rfind(')').unwrap() + 2..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks: u64 = fields[11].parse::<u64>().unwrap() + fields[12].parse::<u64>().unwrap();
    ticks as f64 / clock_ticks_per_second()
}

fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .unwrap_or_default()
        .trim()
        .to_string()
}

/// One process's resident memory every 10 s and its CPU over the run.
struct Usage {
    pid: u32,
    samples: Vec<(f64, u64)>,
    cpu_start: f64,
}

impl Usage {
    fn start(pid: u32) -> Self {
        Self {
            pid,
            samples: vec![(0.0, rss_kb(pid))],
            cpu_start: cpu_s(pid),
        }
    }

    fn sample(&mut self, t: f64) {
        self.samples.push((t, rss_kb(self.pid)));
    }

    fn report(&self, elapsed: f64) -> Value {
        let cpu = cpu_s(self.pid) - self.cpu_start;
        let mean = |from: f64, to: f64| {
            let picked: Vec<u64> = self
                .samples
                .iter()
                .filter(|(t, _)| (from..=to).contains(t))
                .map(|&(_, kb)| kb)
                .collect();
            picked.iter().sum::<u64>() as f64 / picked.len().max(1) as f64
        };
        // Least squares over every sample: kB per minute.
        let n = self.samples.len() as f64;
        let (st, sm) = self
            .samples
            .iter()
            .fold((0.0, 0.0), |(st, sm), &(t, kb)| (st + t, sm + kb as f64));
        let (mt, mm) = (st / n, sm / n);
        let (cov, var) = self.samples.iter().fold((0.0, 0.0), |(cov, var), &(t, kb)| {
            (cov + (t - mt) * (kb as f64 - mm), var + (t - mt) * (t - mt))
        });
        let slope = if var > 0.0 { cov / var * 60.0 } else { 0.0 };
        json!({
            "pid": self.pid,
            "cpu_s": (cpu * 100.0).round() / 100.0,
            "cpu_percent_of_a_core": (cpu / elapsed * 1000.0).round() / 10.0,
            "rss_kb_first_minute_mean": mean(0.0, 60.0).round(),
            "rss_kb_last_minute_mean": mean(elapsed - 60.0, elapsed + 1.0).round(),
            "rss_kb_slope_per_minute": (slope * 10.0).round() / 10.0,
            "rss_kb_samples": self.samples.iter().map(|&(t, kb)| json!([t.round(), kb])).collect::<Vec<_>>(),
        })
    }
}

/// Stops a process with SIGTERM (it prints its counts) and waits for it.
fn terminate(process: &mut Process) {
    let _ = Command::new("kill").arg(process.0.id().to_string()).status();
    wait_exit(process, Duration::from_secs(20));
}

/// The bridge's exit line by topic: `scan: 25 in, 25 forwarded[, 3 malformed…]` →
/// (in, forwarded, the rest).
fn bridge_counts(line: &str) -> BTreeMap<String, (u64, u64, String)> {
    let counts = line.split_once("stopping; ").map_or("", |(_, rest)| rest);
    counts
        .split("; ")
        .filter_map(|part| {
            let (topic, rest) = part.split_once(": ")?;
            let mut pieces = rest.splitn(3, ", ");
            let received = pieces.next()?.strip_suffix(" in")?.parse().ok()?;
            let forwarded = pieces.next()?.strip_suffix(" forwarded")?.parse().ok()?;
            let others = pieces.next().unwrap_or("").to_string();
            Some((topic.to_string(), (received, forwarded, others)))
        })
        .collect()
}

/// The number before `what` in `line` (`… 1200 odometry forwarded, 0 refused …`).
fn number_before(line: &str, what: &str) -> u64 {
    let end = line.find(what).unwrap_or_else(|| panic!("no {what:?} in {line}"));
    line[..end]
        .split(|c: char| !c.is_ascii_digit())
        .rfind(|piece| !piece.is_empty())
        .and_then(|digits| digits.parse().ok())
        .unwrap_or_else(|| panic!("no number before {what:?} in {line}"))
}

/// Fresh commands among the `[stamp, receive]` pairs the harness kept: each sent stamp's
/// nearest within `tolerance_ns`, each pair used once. Latencies of the matched, ns.
fn match_commands(sent: &[u64], received: &[(u64, u64)], tolerance_ns: u64) -> Vec<u64> {
    let mut by_stamp: Vec<(u64, u64)> = received.to_vec();
    by_stamp.sort_unstable();
    let mut used = vec![false; by_stamp.len()];
    let mut latencies = Vec::new();
    for &stamp in sent {
        let at = by_stamp.partition_point(|&(s, _)| s < stamp);
        let best = [at.checked_sub(1), Some(at)]
            .into_iter()
            .flatten()
            .filter(|&i| i < by_stamp.len() && !used[i])
            .min_by_key(|&i| by_stamp[i].0.abs_diff(stamp));
        if let Some(i) = best.filter(|&i| by_stamp[i].0.abs_diff(stamp) <= tolerance_ns) {
            used[i] = true;
            latencies.push(by_stamp[i].1.saturating_sub(by_stamp[i].0));
        }
    }
    latencies
}

fn ms(value: &Value) -> f64 {
    value.as_f64().unwrap_or(f64::NAN)
}

/// measured − baseline at p50 and p99 (differences of percentiles, not a percentile of
/// differences: the two were measured on different messages).
fn added(measured: &Value, baseline: &Value) -> Value {
    let round = |x: f64| (x * 1000.0).round() / 1000.0;
    json!({
        "p50_ms": round(ms(&measured["p50_ms"]) - ms(&baseline["p50_ms"])),
        "p99_ms": round(ms(&measured["p99_ms"]) - ms(&baseline["p99_ms"])),
    })
}

#[test]
#[ignore = "a benchmark of 60 s or more: cargo test --release -p runtime --test ros2_bench -- --ignored --nocapture"]
fn bridge_latency_and_throughput_against_the_harness_baseline() {
    let python = python();
    let seconds = bench_seconds();
    let robot = unique("bench");
    let port = free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let dir = temp_dir("ros2bench");
    let msgs = dir.join("msgs");
    std::fs::create_dir_all(&msgs).unwrap();
    std::fs::write(msgs.join("person.msg"), PERSON_MSG_DEFINITION).unwrap();
    std::fs::write(msgs.join("persons.msg"), PERSONS_MSG_DEFINITION).unwrap();
    let bridge_config = dir.join("bridge.toml");
    std::fs::write(
        &bridge_config,
        format!("robot = {robot:?}\n\n[ros]\ncmd_vel_stamped = true\n\n[zenoh]\nlisten = [{endpoint:?}]\n"),
    )
    .unwrap();
    let load_before = load_average();

    let mut command = astron();
    command.arg("bridge").arg("--config").arg(&bridge_config);
    let (mut bridge, bridge_lines) = spawn_logged(command);
    stack::wait_for_log(&bridge_lines, "bridge", "robot", Duration::from_secs(30));
    let mut command = astron();
    command
        .args(["base-driver", "--robot", &robot, "--ros2"])
        .arg(&bridge_config);
    let (mut base, base_lines) = spawn_logged(command);
    wait_for_line(&base_lines, "ROS 2 base on", Duration::from_secs(30));

    let stop = Arc::new(AtomicBool::new(false));
    let (ready, probe_ready) = std::sync::mpsc::channel();
    let probe_thread = {
        let (robot, stop) = (robot.clone(), stop.clone());
        std::thread::spawn(move || probe(&robot, ready, stop))
    };
    probe_ready.recv_timeout(Duration::from_secs(30)).unwrap();

    let out = dir.join("bench.json");
    let mut harness = Command::new(&python);
    harness
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/ros2/harness.py"))
        .args(["bench", "--connect", &endpoint])
        .args(["--duration", &seconds.to_string()])
        .args(["--people-hz", "5", "--persons", "2", "--cmd-vel-samples"])
        .arg("--people-msgs")
        .arg(&msgs)
        .arg("--out")
        .arg(&out);
    let (mut harness, harness_lines) = spawn_logged(harness);
    // Publishing starts right after this line.
    wait_for_line(&harness_lines, "harness: bench: ", Duration::from_secs(60));
    let started = Instant::now();
    let mut bridge_usage = Usage::start(bridge.0.id());
    let mut base_usage = Usage::start(base.0.id());
    // Commands while the harness publishes, ending before it stops listening.
    let command_thread = {
        let robot = robot.clone();
        std::thread::spawn(move || commands(&robot, seconds - 0.5))
    };
    let mut next: f64 = 10.0;
    loop {
        let t = started.elapsed().as_secs_f64();
        if t >= seconds {
            break;
        }
        std::thread::sleep(Duration::from_secs_f64((next.min(seconds) - t).max(0.0)));
        let t = started.elapsed().as_secs_f64();
        bridge_usage.sample(t);
        base_usage.sample(t);
        next += 10.0;
    }
    let elapsed = started.elapsed().as_secs_f64();
    let bridge_report = bridge_usage.report(elapsed);
    let base_report = base_usage.report(elapsed);
    let harness_status = wait_exit(&mut harness, Duration::from_secs(60));
    let sent_stamps = command_thread.join().unwrap();
    // The last samples in flight.
    std::thread::sleep(Duration::from_millis(500));
    stop.store(true, Ordering::Relaxed);
    let found = probe_thread.join().unwrap();
    terminate(&mut bridge);
    let bridge_line = stack::wait_for_log(&bridge_lines, "bridge", "stopping", Duration::from_secs(10));
    terminate(&mut base);
    let base_line = stack::wait_for_log(&base_lines, "base-driver", "stopping", Duration::from_secs(10));
    let load_after = load_average();

    let bench: Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    let sent = |stream: &str| bench[stream]["sent"].as_u64().unwrap();
    let counts = bridge_counts(&bridge_line);
    let received: Vec<(u64, u64)> = bench["cmd_vel"]["samples"]
        .as_array()
        .unwrap()
        .iter()
        .map(|pair| (pair[0].as_u64().unwrap(), pair[1].as_u64().unwrap()))
        .collect();
    let mut fresh = histogram();
    for latency in match_commands(&sent_stamps, &received, 20_000) {
        fresh.saturating_record(latency.max(1));
    }
    let scan_latency = summary_ms(&found.scan.upper);
    let people_latency = summary_ms(&found.persons.upper);
    let cmd_latency = summary_ms(&fresh);
    let scan_baseline = &bench["scan"]["baseline"]["latency"];
    let odom_baseline = &bench["odom"]["baseline"]["latency"];
    let people_baseline = &bench["people"]["baseline"]["latency"];
    let mut harness_cmd_vel = bench["cmd_vel"].clone();
    harness_cmd_vel.as_object_mut().unwrap().remove("samples");
    let summary = json!({
        "duration_s": (elapsed * 10.0).round() / 10.0,
        "load_average_before": load_before,
        "load_average_after": load_after,
        "harness_exit": harness_status.code(),
        "scan": {
            "sent": sent("scan"),
            "bytes": bench["scan"]["bytes"],
            "bridge": counts.get("scan"),
            "iceoryx2": found.scan.report(),
            "baseline": scan_baseline,
            "added_by_bridge": added(&scan_latency, scan_baseline),
        },
        "people": {
            "sent": sent("people"),
            "bytes": bench["people"]["bytes"],
            "bridge": counts.get("people"),
            "iceoryx2": found.persons.report(),
            "baseline": people_baseline,
            "added_by_bridge": added(&people_latency, people_baseline),
        },
        "odom": {
            "sent": sent("odom"),
            "bridge": counts.get("odom"),
            "base_driver_forwarded": number_before(&base_line, " odometry forwarded"),
            "iceoryx2_via_base_driver": found.odom.report(),
            "baseline": odom_baseline,
            "added_by_base_driver": added(&summary_ms(&found.odom.upper), odom_baseline),
        },
        "cmd_vel": {
            "published": sent_stamps.len(),
            "fresh_matched": fresh.len(),
            "twists_received": bench["cmd_vel"]["received"],
            "fresh_latency": cmd_latency,
            "harness_all_twists": harness_cmd_vel,
            "baseline_odom": odom_baseline,
            "added_by_base_driver": added(&cmd_latency, odom_baseline),
        },
        "probe_poll_interval": summary_ms(&found.poll),
        "bridge_process": bridge_report,
        "base_driver_process": base_report,
        "bridge_exit_line": bridge_line,
        "base_driver_exit_line": base_line,
    });
    let text = serde_json::to_string_pretty(&summary).unwrap();
    println!("ros2_bench summary:\n{text}");
    if let Ok(path) = std::env::var("ASTRON_BRIDGE_BENCH_OUT") {
        std::fs::write(&path, &text).unwrap();
    }

    // Behaviour: nothing lost or refused anywhere on the way in.
    for (stream, seen) in [("scan", &found.scan), ("people", &found.persons)] {
        let sent = sent(stream);
        assert!(sent > 0, "{stream}: the harness sent nothing: {text}");
        let (received, forwarded, others) = counts
            .get(stream)
            .unwrap_or_else(|| panic!("no {stream} in {bridge_line}"));
        assert_eq!(
            (*received, *forwarded, others.as_str()),
            (sent, sent, ""),
            "{stream}: the bridge's counts against {sent} sent: {bridge_line}"
        );
        assert_eq!(seen.received, sent, "{stream} on iceoryx2: {text}");
        assert_eq!(
            (seen.first_seq, seen.gaps, seen.out_of_order),
            (Some(1), 0, 0),
            "{stream} sequence numbers: {text}"
        );
    }
    let odom_sent = sent("odom");
    assert!(odom_sent > 0, "{text}");
    let (received, forwarded, others) = &counts["odom"];
    assert_eq!(
        (*received, *forwarded, others.as_str()),
        (odom_sent, odom_sent, ""),
        "{bridge_line}"
    );
    assert_eq!(found.odom.received, odom_sent, "{text}");
    assert_eq!((found.odom.gaps, found.odom.out_of_order), (0, 0), "{text}");
    assert_eq!(number_before(&base_line, " refused"), 0, "{base_line}");
    assert_eq!(
        number_before(&base_line, " command(s) rejected"),
        0,
        "{base_line}"
    );
    assert_eq!(
        number_before(&base_line, " from publishers other than the runtime"),
        0,
        "{base_line}"
    );
    // The fresh commands reached ROS with the runtime's stamps.
    assert!(
        !fresh.is_empty() && !sent_stamps.is_empty(),
        "no TwistStamped carried a command's stamp: {text}"
    );
}

#[test]
fn the_bridge_exit_line_and_command_matching_are_read_as_meant() {
    let line = "bridge: stopping; fleet_task: 0 in, 0 forwarded; odom: 12 in, 11 forwarded, 1 invalid; scan: 2400 in, 2400 forwarded";
    let counts = bridge_counts(line);
    assert_eq!(counts["scan"], (2400, 2400, String::new()));
    assert_eq!(counts["odom"], (12, 11, "1 invalid".to_string()));
    assert_eq!(counts["fleet_task"], (0, 0, String::new()));
    let base = "base-driver: stopping (40 twist(s) sent, 3 of them stale zeros; 1200 odometry forwarded, 0 refused; 0 command(s) rejected, 2 from publishers other than the runtime)";
    assert_eq!(number_before(base, " odometry forwarded"), 1200);
    assert_eq!(number_before(base, " refused"), 0);
    assert_eq!(number_before(base, " from publishers other than the runtime"), 2);
    // Two commands; a heartbeat 3 µs after the first and the fresh twist 1 µs off it; the
    // second command's twist never came.
    let sent = [1_000_000_000, 1_050_000_000];
    let received = [(1_000_003_000, 1_000_500_000), (999_999_000, 1_001_000_000)];
    assert_eq!(match_commands(&sent, &received, 20_000), vec![1_001_000]);
}
