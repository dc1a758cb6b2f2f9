//! The chaos test: the simulated stack runs a sequence of tasks while a seeded schedule kills,
//! freezes and restarts its processes and floods a topic with malformed frames.
//!
//! Each task is one `astron demo` (the supervisor restarts what dies): four of five go to a
//! random goal in the open room (`fixtures/scenarios/controllers-open-room.json`), every fifth
//! is the café of `astron-exp2.json` with its speech action. During each, one or two faults
//! from [`Fault`] hit at random moments after the robot starts moving. Asserted per task:
//!
//! - it ends **succeeded** (exit 0) or **failed with a reason** (exit 2 and the runtime's or the
//!   demo's line saying why); never a crash of the supervisor (exit 1) or a hang;
//! - **no collision**: every recorded pose keeps the footprint clear of the map border, the
//!   walls and the objects no action moves (tables; the open room's chair);
//! - **the base stops when commands stop**: wherever the recorded `cmd_vel` pauses for longer
//!   than the base driver's watchdog, every odometry stamped later than the last command plus
//!   0.5 s + one 20 ms base period reports zero velocity;
//! - **nothing is lost silently**: every file its recorder finished reports its losses (the
//!   `astron.recorder` metadata), and reports some wherever the recorded sequence numbers have
//!   a gap; a file a killed recorder left is still read (its complete chunks).
//!
//! The figures (tasks, faults by kind, outcomes) are printed at the end; BENCHMARKS.md has a
//! run of them. Run alone: `cargo test -p runtime --test chaos -- --nocapture`.

use std::collections::BTreeMap;
use std::io::{BufRead as _, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::mpsc::{channel, Receiver};
use std::time::{Duration, Instant};

mod stack;

use perception_bridge::recording::{Payload, ReadMode, RecordingReader, Topic};
use perception_bridge::wire::{Header, ScanFrame};
use planner::geometry::Point;
use planner::world::World;
use runtime::transport::{IpcRoot, Ports, Scan};
use stack::Process;

/// Tasks in the sequence (the issue asks for at least 20).
const TASKS: usize = 20;
/// Seed of the fault schedule.
const SEED: u64 = 0x5eed_c4a0_5000_0019;
/// The base driver's watchdog (deploy/base-driver.toml, the demo's default) and one period.
const COMMAND_TIMEOUT_S: f64 = 0.5;
const BASE_PERIOD_S: f64 = 0.02;

/// splitmix64: a small seeded generator, so the schedule is the same on every run.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in `low..high`.
    fn uniform(&mut self, low: f64, high: f64) -> f64 {
        low + (high - low) * (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }

    fn pick<T: Copy>(&mut self, items: &[T]) -> T {
        items[(self.next() % items.len() as u64) as usize]
    }
}

/// What the schedule does to the stack.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Fault {
    /// SIGKILL of one child; the supervisor restarts it.
    Kill(&'static str),
    /// SIGSTOP of one child for this many milliseconds, then SIGCONT.
    Freeze(&'static str, u64),
    /// 2 s of scan frames with non-finite ranges at 200 Hz, from a process of the test.
    FloodScan,
}

const CHILDREN: [&str; 4] = ["runtime", "base-driver", "sim-world", "recorder"];

impl Fault {
    fn draw(rng: &mut Rng) -> Fault {
        match rng.next() % 3 {
            0 => Fault::Kill(rng.pick(&CHILDREN)),
            1 => Fault::Freeze(rng.pick(&CHILDREN), rng.pick(&[300, 1000, 2500])),
            _ => Fault::FloodScan,
        }
    }

    fn kind(self) -> String {
        match self {
            Fault::Kill(name) => format!("kill -9 {name}"),
            Fault::Freeze(name, ms) => format!("SIGSTOP {name} {:.1} s", ms as f64 / 1000.0),
            Fault::FloodScan => "malformed scan flood".to_string(),
        }
    }
}

fn signal(pid: u32, signal: &str) {
    // The process may have just exited (its task done): not an error here.
    let _ = Command::new("kill").args([signal, &pid.to_string()]).status();
}

/// The demo's log so far, and the newest pid of each child.
#[derive(Default)]
struct Log {
    lines: Vec<String>,
    pids: BTreeMap<String, u32>,
}

impl Log {
    fn take(&mut self, received: &Receiver<String>) {
        while let Ok(line) = received.try_recv() {
            if let Some(rest) = stack::log_message(&line, "demo") {
                if let Some((name, pid)) = rest.split_once(" started (pid ") {
                    if let Ok(pid) = pid.trim_end_matches(')').parse() {
                        self.pids.insert(name.to_string(), pid);
                    }
                }
            }
            self.lines.push(line);
        }
    }

    fn has(&self, needle: &str) -> bool {
        self.lines.iter().any(|line| line.contains(needle))
    }

    fn line_with(&self, needle: &str) -> Option<&str> {
        self.lines
            .iter()
            .find(|line| line.contains(needle))
            .map(String::as_str)
    }
}

/// One task's scenario: the open room with a random goal, or the café.
fn write_scenario(task: usize, rng: &mut Rng, folder: &Path) -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures/scenarios");
    if task % 5 == 4 {
        return root.join("astron-exp2.json");
    }
    let text = std::fs::read_to_string(root.join("controllers-open-room.json")).unwrap();
    let mut scenario: serde_json::Value = serde_json::from_str(&text).unwrap();
    let goal = [rng.uniform(3.5, 5.5), rng.uniform(1.2, 3.8)];
    scenario["task"]["goal"] = serde_json::json!(goal);
    scenario["name"] = serde_json::json!(format!("chaos-{task}"));
    let path = folder.join("scenario.json");
    std::fs::write(&path, serde_json::to_string_pretty(&scenario).unwrap()).unwrap();
    path
}

/// Publishes scan frames with NaN ranges for 2 s as a second scan publisher.
fn flood_scan(robot: &str) {
    // The demo's iceoryx2 root is the default one, as here.
    let Ok(root) = IpcRoot::resolve(None) else {
        return;
    };
    let Ok(ports) = Ports::new(&root, robot, "chaos-flood") else {
        return;
    };
    let Ok(mut scans) = ports.publisher::<Scan>() else {
        return;
    };
    let until = Instant::now() + Duration::from_secs(2);
    while Instant::now() < until {
        let mut frame = Box::new(ScanFrame {
            header: Header {
                stamp_ns: runtime::platform::os::monotonic_ns(),
                seq: 0,
            },
            angle_min: -2.356,
            angle_increment: 0.004_363,
            range_min: 0.05,
            range_max: 10.0,
            count: 1081,
            ..ScanFrame::default()
        });
        frame.ranges[..1081].fill(f32::NAN);
        let _ = scans.publish(*frame);
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// The recorded messages of every file the recorder wrote into `folder` (a killed recorder
/// leaves a file without a footer; its complete chunks are read).
fn recordings(folder: &Path) -> Vec<Recorded> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(folder)
        .unwrap()
        .filter_map(Result::ok)
        .map(|entry| entry.path())
        .filter(|path| {
            let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
            name.starts_with("run") && name.ends_with(".mcap")
        })
        .collect();
    files.sort();
    files
        .into_iter()
        .map(|path| {
            let mut reader = RecordingReader::open(&path, ReadMode::Salvage).unwrap();
            let messages = reader.by_ref().collect::<Result<Vec<_>, _>>().unwrap();
            let lost = reader
                .metadata()
                .iter()
                .find(|record| record.name == "astron.recorder")
                .and_then(|record| record.entries.get("lost"))
                .map(|lost| lost.parse::<u64>().unwrap());
            Recorded { path, messages, lost }
        })
        .collect()
}

/// One file the recorder wrote.
struct Recorded {
    path: PathBuf,
    messages: Vec<perception_bridge::recording::RecordedMessage>,
    /// What the recorder reported lost (its final metadata; none when it was killed).
    lost: Option<u64>,
}

/// The footprint's clearance at each recorded pose against what no action moves.
fn min_clearance(world: &World, poses: &[[f64; 2]]) -> f64 {
    let movable =
        |label: &str| matches!(label, "person" | "bottle") || label == "chair" && world.name == "astron-exp2";
    let mut world = world.clone();
    world.objects.retain(|object| !movable(&object.label));
    let collisions = world.collision_world(&world.initial_state());
    let radius = world.robot.radius();
    poses
        .iter()
        .map(|[x, y]| collisions.clearance(&Point::new(*x, *y), 1.0) - radius)
        .fold(f64::INFINITY, f64::min)
}

/// Pauses of `cmd_vel` longer than the watchdog: (last command's stamp, next command's stamp).
fn command_pauses(messages: &[perception_bridge::recording::RecordedMessage]) -> Vec<(u64, u64)> {
    let stamps: Vec<u64> = messages
        .iter()
        .filter(|m| m.topic == Topic::CmdVel)
        .map(|m| m.publish_time_ns)
        .collect();
    stamps
        .windows(2)
        .filter(|w| w[1].saturating_sub(w[0]) as f64 * 1e-9 > COMMAND_TIMEOUT_S + BASE_PERIOD_S)
        .map(|w| (w[0], w[1]))
        .collect()
}

/// Messages recorded, and the sequence numbers missing between them. A topic may have several
/// publishers at once (the flood beside the simulated laser) and a restarted publisher counts
/// from 1 again: each message continues the stream whose last number is the largest below its
/// own within [`STREAM_JUMP`], or starts a stream.
fn sequence_account(messages: &[perception_bridge::recording::RecordedMessage]) -> (u64, u64) {
    let mut streams: BTreeMap<Topic, Vec<u32>> = BTreeMap::new();
    let mut missing = 0;
    for message in messages {
        let last = streams.entry(message.topic).or_default();
        let sequence = message.sequence;
        let continued = last
            .iter_mut()
            .filter(|previous| **previous < sequence && sequence - **previous <= STREAM_JUMP)
            .max_by_key(|previous| **previous);
        match continued {
            Some(previous) => {
                missing += u64::from(sequence - *previous - 1);
                *previous = sequence;
            }
            None => last.push(sequence),
        }
    }
    (messages.len() as u64, missing)
}

/// Largest forward jump of one publisher's sequence that is a gap, not another publisher: a
/// second of the fastest topic at ten times its rate.
const STREAM_JUMP: u32 = 400;

#[derive(Debug, Default)]
struct Figures {
    faults: BTreeMap<String, usize>,
    succeeded: usize,
    failed: BTreeMap<String, usize>,
    pauses_checked: usize,
    odometry_checked: usize,
    recorded: u64,
    missing: u64,
    reported_lost: u64,
    unfinished_files: usize,
    min_clearance: f64,
}

#[test]
fn the_stack_survives_a_seeded_fault_schedule_over_twenty_tasks() {
    let mut rng = Rng(SEED);
    let mut figures = Figures {
        min_clearance: f64::INFINITY,
        ..Figures::default()
    };
    let base = std::env::temp_dir().join(format!("astron-chaos-{}", std::process::id()));
    for task in 0..TASKS {
        let folder = base.join(format!("task-{task:02}"));
        std::fs::create_dir_all(&folder).unwrap();
        let scenario = write_scenario(task, &mut rng, &folder);
        let robot = format!("chaos{}t{task}", std::process::id());
        let faults: Vec<(f64, Fault)> = (0..1 + rng.next() % 2)
            .map(|_| (rng.uniform(0.3, 4.0), Fault::draw(&mut rng)))
            .collect();

        let mut command = Command::new(env!("CARGO_BIN_EXE_astron"));
        command
            .args(["demo", "--timeout", "120", "--robot", &robot, "--out"])
            .arg(folder.join("out"))
            .arg(&scenario)
            .stderr(Stdio::piped())
            .stdout(Stdio::null());
        let mut child = command.spawn().unwrap();
        let stderr = child.stderr.take().unwrap();
        let mut demo = Process(child);
        let (sender, received) = channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                if sender.send(line).is_err() {
                    break;
                }
            }
        });

        let mut log = Log::default();
        let deadline = Instant::now() + Duration::from_secs(200);
        let mut moving_since: Option<Instant> = None;
        let mut pending = faults.clone();
        let status = loop {
            log.take(&received);
            if moving_since.is_none() && log.has("step 0: movement") {
                moving_since = Some(Instant::now());
            }
            if let Some(since) = moving_since {
                let elapsed = since.elapsed().as_secs_f64();
                while let Some(&(at, fault)) = pending.first() {
                    if at > elapsed {
                        break;
                    }
                    pending.remove(0);
                    *figures.faults.entry(fault.kind()).or_default() += 1;
                    eprintln!("chaos: task {task}: {}", fault.kind());
                    match fault {
                        Fault::Kill(name) => {
                            if let Some(&pid) = log.pids.get(name) {
                                signal(pid, "-9");
                            }
                        }
                        Fault::Freeze(name, ms) => {
                            if let Some(&pid) = log.pids.get(name) {
                                signal(pid, "-STOP");
                                std::thread::sleep(Duration::from_millis(ms));
                                signal(pid, "-CONT");
                            }
                        }
                        Fault::FloodScan => flood_scan(&robot),
                    }
                }
            }
            if let Some(status) = demo.0.try_wait().unwrap() {
                break status;
            }
            assert!(
                Instant::now() < deadline,
                "task {task}: the demo hangs\n{}",
                log.lines.join("\n")
            );
            std::thread::sleep(Duration::from_millis(20));
        };
        std::thread::sleep(Duration::from_millis(100));
        log.take(&received);
        let transcript = || log.lines.join("\n");

        // Succeeded, or failed with a reason.
        match status.code() {
            Some(0) => figures.succeeded += 1,
            Some(2) => {
                let reason = log
                    .line_with("task failed: ")
                    .map(|line| line.split("task failed: ").nth(1).unwrap_or("").to_string())
                    .or_else(|| {
                        log.line_with("task rejected: ")
                            .map(|line| line.split("task rejected: ").nth(1).unwrap_or("").to_string())
                    })
                    .or_else(|| {
                        log.line_with("not done within")
                            .map(|_| "demo timeout".to_string())
                    })
                    .unwrap_or_else(|| panic!("task {task}: exit 2 without a reason\n{}", transcript()));
                *figures.failed.entry(reason).or_default() += 1;
            }
            other => panic!(
                "task {task}: demo exited {other:?} ({faults:?})\n{}",
                transcript()
            ),
        }

        // No collision, the base stops when commands stop, the recording accounts for itself.
        let world = planner::scenario::load_scenario(&scenario).unwrap();
        for Recorded { path, messages, lost } in recordings(&folder.join("out")) {
            let poses: Vec<[f64; 2]> = messages
                .iter()
                .filter_map(|m| match &m.payload {
                    Payload::Pose(pose) => Some([pose.x, pose.y]),
                    _ => None,
                })
                .collect();
            let clearance = min_clearance(&world, &poses);
            figures.min_clearance = figures.min_clearance.min(clearance);
            assert!(
                clearance > 0.0,
                "task {task}: {}: footprint {clearance} m into an obstacle",
                path.display()
            );

            for (last_command, next_command) in command_pauses(&messages) {
                figures.pauses_checked += 1;
                let stop_by = last_command + ((COMMAND_TIMEOUT_S + BASE_PERIOD_S) * 1e9) as u64;
                for message in &messages {
                    let Payload::Odometry(odometry) = &message.payload else {
                        continue;
                    };
                    let stamp = odometry.header.stamp_ns;
                    if stamp > stop_by && stamp < next_command {
                        figures.odometry_checked += 1;
                        assert!(
                            odometry.vx == 0.0 && odometry.wz == 0.0,
                            "task {task}: {}: base at {} m/s {:.3} s after the last command",
                            path.display(),
                            odometry.vx,
                            (stamp - last_command) as f64 * 1e-9
                        );
                    }
                }
            }

            // Nothing lost silently: a file its recorder finished reports its losses, and
            // reports some whenever the file shows a gap.
            let (recorded, missing) = sequence_account(&messages);
            figures.recorded += recorded;
            figures.missing += missing;
            if let Some(lost) = lost {
                figures.reported_lost += lost;
                assert!(
                    missing == 0 || lost > 0,
                    "task {task}: {}: {missing} frame(s) missing by sequence, none reported lost",
                    path.display()
                );
            } else {
                figures.unfinished_files += 1;
            }
        }
        let _ = std::fs::remove_dir_all(&folder);
    }
    let _ = std::fs::remove_dir_all(&base);

    eprintln!("chaos: {TASKS} tasks, seed {SEED:#x}");
    for (kind, count) in &figures.faults {
        eprintln!("chaos:   fault {kind}: {count}");
    }
    eprintln!("chaos:   succeeded {}", figures.succeeded);
    for (reason, count) in &figures.failed {
        eprintln!("chaos:   failed ({reason}): {count}");
    }
    eprintln!(
        "chaos:   command pauses checked {}, odometry frames in them {}; messages recorded {}, missing by sequence {}, reported lost by the recorder {} (files a killed recorder left: {}); least clearance {:.3} m",
        figures.pauses_checked,
        figures.odometry_checked,
        figures.recorded,
        figures.missing,
        figures.reported_lost,
        figures.unfinished_files,
        figures.min_clearance
    );
    let faults: usize = figures.faults.values().sum();
    assert!(faults >= TASKS, "{faults} faults over {TASKS} tasks");
    assert_eq!(figures.succeeded + figures.failed.values().sum::<usize>(), TASKS);
}
