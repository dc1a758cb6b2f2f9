//! The onboard stack as real processes over real iceoryx2: the demo end to end, and the
//! faults a deployed robot must survive.
//!
//! Module map:
//! - `demo_*`: `astron demo` on the bundled café (fixtures/scenarios/astron-exp2.json), and
//!   serving (mpf-4.6: two bottles handed to two seated people) and tidying (wdag-exp2-2: two
//!   bottles onto one table) to the end, judged by the last semantic map recorded;
//! - `installed_*`: the binary copied out of the build tree into an empty folder, as `cargo
//!   install` leaves it: the demo and the latency bench on their bundled files;
//! - `killed_*`, `restart_*`, `stalled_*`: SIGKILL of the base driver and of the runtime,
//!   stale shared memory after a crash, a base driver frozen by SIGSTOP;
//! - `silent_*`, `nan_*`, `a_blind_laser_*`: perception that stops, frames with non-finite
//!   numbers, a laser whose beams all read "no return".
//!
//! Each test uses its own robot name, so its topics (`astron/<robot>/…`) meet no other test's.
//! Time limits here are generous deadlines for a loaded CI machine, not performance claims;
//! the base-stop test judges the stop by the stamps the processes publish.

mod stack;

use std::path::Path;
use std::process::Command;
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

use stack::{astron, fixture, spawn_logged, temp_dir, unique, wait_exit, wait_for_line, Process};

use perception_bridge::wire::{CmdVel, Odometry, PoseFrame, RuntimeStatus, ScanFrame};
use runtime::transport::{CmdVelTopic, IpcRoot, Odom, Ports, Pose, Scan, Status};

/// The IPC root the spawned processes use by default (this user's), so the test's own nodes
/// meet them.
fn ipc_root() -> IpcRoot {
    IpcRoot::resolve(None).unwrap()
}

/// `astron demo SCENARIO --out OUT ARGS…`, its stderr read line by line.
fn spawn_demo(scenario: &Path, out: &Path, arguments: &[&str]) -> (Process, Receiver<String>) {
    let mut command = astron();
    command
        .arg("demo")
        .arg(scenario)
        .arg("--out")
        .arg(out)
        .args(arguments);
    spawn_logged(command)
}

/// Sends `signal` (`"-9"`, `"-STOP"`, `"-CONT"`) to process `pid`.
fn signal(pid: u32, signal: &str) {
    let status = Command::new("kill")
        .args([signal, &pid.to_string()])
        .status()
        .unwrap();
    assert!(status.success(), "kill {signal} {pid}");
}

/// Waits for `astron demo` to exit successfully and returns its `execution.json`, which must
/// report the task done.
fn finish_demo(demo: &mut Process, out: &Path) -> serde_json::Value {
    let status = wait_exit(demo, Duration::from_secs(240));
    assert!(status.success(), "demo failed: {status}");
    let report = read_report(out);
    assert_eq!(report["done"], true);
    report
}

fn pid_in(line: &str) -> u32 {
    let start = line.find("pid ").unwrap() + 4;
    line[start..].trim_end_matches(')').parse().unwrap()
}

/// The best plan's action labels and targets, from `astron plan --json`.
fn planned_actions(scenario: &Path) -> Vec<(String, String)> {
    let output = astron().arg("plan").arg(scenario).arg("--json").output().unwrap();
    assert!(output.status.success());
    let report: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    report["best"]["actions"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|a| a["label"] != "movement")
        .map(|a| {
            (
                a["label"].as_str().unwrap().to_string(),
                a["target"].as_str().unwrap().to_string(),
            )
        })
        .collect()
}

fn executed_actions(report: &serde_json::Value) -> Vec<(String, String)> {
    report["steps"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| s["label"] != "movement" && s["outcome"] == "succeeded")
        .map(|s| {
            (
                s["label"].as_str().unwrap().to_string(),
                s["target"].as_str().unwrap().to_string(),
            )
        })
        .collect()
}

fn read_report(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("execution.json")).unwrap()).unwrap()
}

#[test]
fn demo_reaches_the_goal_and_executes_the_planned_actions() {
    let scenario = fixture("astron-exp2.json");
    let out = temp_dir("demo");
    let (mut demo, _lines) = spawn_demo(&scenario, &out, &[]);
    let report = finish_demo(&mut demo, &out);
    let planned = planned_actions(&scenario);
    assert!(!planned.is_empty(), "the café task needs an action (speech2)");
    assert_eq!(executed_actions(&report), planned);
    let svg = std::fs::read_to_string(out.join("run.svg")).unwrap();
    assert!(svg.contains("<polyline") && svg.contains("speech2"));
}

/// The world the last `perception/objects` frame of a demo's recording shows (the scenario's
/// map, robot and task with those objects), and whether it has every goal-scene fact.
fn final_perceived_world(out: &Path, scenario: &Path) -> (planner::world::World, bool) {
    use perception_bridge::recording::{Payload, ReadMode, RecordingReader};
    let reader = RecordingReader::open(&out.join("run.mcap"), ReadMode::Strict).unwrap();
    let last = reader
        .filter_map(|message| match message.unwrap().payload {
            Payload::Objects(frame) => Some(frame),
            _ => None,
        })
        .last()
        .expect("the semantic map was recorded");
    let template = planner::scenario::load_scenario(scenario).unwrap();
    let world = perception_bridge::convert::world_with_objects(&template, last.validated().unwrap()).unwrap();
    let facts = planner::action_graph::resolve_goal_facts(&world).unwrap();
    let holds = planner::action_graph::goal_scene_holds(&facts, &world, &world.initial_state());
    (world, holds)
}

#[test]
fn demo_serves_both_people_of_mpf_4_6_and_the_map_shows_each_holding_a_bottle() {
    let scenario = fixture("mpf-4.6.json");
    let out = temp_dir("serve");
    let (mut demo, _lines) = spawn_demo(&scenario, &out, &[]);
    let report = finish_demo(&mut demo, &out);
    let handovers: Vec<String> = executed_actions(&report)
        .into_iter()
        .filter(|(label, _)| label == "handover")
        .map(|(_, target)| target)
        .collect();
    assert_eq!(handovers.len(), 2, "{handovers:?}");
    let (world, holds) = final_perceived_world(&out, &scenario);
    assert!(holds, "the last semantic map shows the goal scene");
    let state = world.initial_state();
    for person in ["person1", "person2"] {
        let person = world.object_index(person).unwrap();
        assert!(
            state
                .placements
                .contains(&planner::world::Placement::HeldBy(person)),
            "{} holds a bottle",
            world.objects[person].id
        );
    }
}

#[test]
fn demo_tidies_both_bottles_of_wdag_exp2_2_onto_table4() {
    let scenario = fixture("wdag-exp2-2.json");
    let out = temp_dir("tidy");
    let (mut demo, _lines) = spawn_demo(&scenario, &out, &[]);
    let report = finish_demo(&mut demo, &out);
    let places = executed_actions(&report)
        .into_iter()
        .filter(|(label, target)| label == "place" && target == "table4")
        .count();
    assert_eq!(places, 2);
    let (world, holds) = final_perceived_world(&out, &scenario);
    assert!(holds, "the last semantic map shows the goal scene");
    let table4 = world.object_index("table4").unwrap();
    let state = world.initial_state();
    for bottle in ["bottle1", "bottle2"] {
        assert_eq!(
            state.placements[world.object_index(bottle).unwrap()],
            planner::world::Placement::On(table4),
            "{bottle}"
        );
    }
}

/// `astron` on its own, in an empty folder with no source tree: `cargo install --path
/// runtime` leaves exactly this (another profile aside).
#[test]
fn installed_binary_runs_the_bundled_demo_and_latency_bench_in_an_empty_folder() {
    let folder = temp_dir("installed");
    let binary = folder.join("bin/astron");
    std::fs::create_dir_all(binary.parent().unwrap()).unwrap();
    std::fs::copy(env!("CARGO_BIN_EXE_astron"), &binary).unwrap();
    let work = folder.join("work");
    std::fs::create_dir_all(&work).unwrap();

    let mut command = Command::new(&binary);
    command
        .args(["demo", "--out", "out", "--robot"])
        .arg(unique("installed"))
        .current_dir(&work);
    let (mut demo, _lines) = spawn_logged(command);
    let report = finish_demo(&mut demo, &work.join("out"));
    assert!(
        !executed_actions(&report).is_empty(),
        "the café task uses speech2"
    );
    let scenario = std::fs::read_to_string(work.join("out/scenario.json")).unwrap();
    assert_eq!(
        scenario,
        std::fs::read_to_string(fixture("astron-exp2.json")).unwrap()
    );

    // The bench finds its config, recording and budgets in the binary. Whether this machine
    // meets the budget is not the question here (exit 2 is a missed budget, 1 an error).
    let bench = Command::new(&binary)
        .args(["bench", "latency", "--profile", "ci"])
        .current_dir(&work)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&bench.stdout);
    assert!(
        matches!(bench.status.code(), Some(0 | 2)),
        "{}",
        String::from_utf8_lossy(&bench.stderr)
    );
    assert!(text.contains("budget ci:") && text.contains("ticks"), "{text}");
    let _ = std::fs::remove_dir_all(&folder);
}

#[test]
fn demo_falls_back_to_another_strategy_when_an_action_fails() {
    let scenario = fixture("astron-exp2.json");
    let out = temp_dir("fallback");
    let planned = planned_actions(&scenario);
    let failing = planned[0].0.clone();
    let (mut demo, lines) = spawn_demo(&scenario, &out, &["--fail-action", &failing]);
    wait_for_line(
        &lines,
        "falling back to the next-best strategy",
        Duration::from_secs(120),
    );
    // The fallback strategy's own action runs next, without waiting for the re-plan.
    let next = wait_for_line(&lines, " succeeded", Duration::from_secs(120));
    assert!(!next.contains(&failing), "{next}");
    let report = finish_demo(&mut demo, &out);
    assert_eq!(report["fallbacks"], 1);
    let succeeded = executed_actions(&report);
    assert!(
        !succeeded.is_empty() && succeeded.iter().all(|(label, _)| *label != failing),
        "{succeeded:?}"
    );
    // The fallback asks the person in the gap to let the robot through: they step aside and
    // stay in the map, free, rather than vanish.
    let asked: Vec<&String> = succeeded
        .iter()
        .filter(|(label, _)| label == "speech1")
        .map(|(_, target)| target)
        .collect();
    assert_eq!(asked.len(), 1, "{succeeded:?}");
    let (world, _) = final_perceived_world(&out, &scenario);
    let person = world.object_index(asked[0]).unwrap();
    let before = planner::scenario::load_scenario(&scenario).unwrap().objects[person]
        .pose
        .position;
    assert_eq!(
        world.initial_state().placements[person],
        planner::world::Placement::Free
    );
    let stepped = (world.objects[person].pose.position - before).norm();
    assert!(
        (0.7 - 1e-9..=2.0 + 1e-9).contains(&stepped),
        "{} stepped {stepped} m",
        asked[0]
    );
}

#[test]
fn demo_approaches_a_person_where_the_field_puts_it_and_recognises_them() {
    // mpf-1.1: one customer seated at a table, taking an order. The robot starts 3 m away,
    // too far to recognise them (eq. 4.1's depth factor), goes to the free place nearest the
    // table (§4.6.1), recognises them, and stops at the potential field's minimum (§4.6.2).
    // The laser 0.2 m forward and the camera 0.12 m forward, as on a real base (REP-105).
    let scenario = fixture("mpf-1.1.json");
    let out = temp_dir("approach");
    let mounts = ["--laser-mount", "0.2,0,0", "--camera-mount", "0.12,0,0"];
    let (mut demo, _lines) = spawn_demo(&scenario, &out, &mounts);
    let report = finish_demo(&mut demo, &out);
    // The recording says where the sensors were.
    use perception_bridge::recording::{ReadMode, RecordingReader};
    let mut reader = RecordingReader::open(&out.join("run.mcap"), ReadMode::Strict).unwrap();
    for message in reader.by_ref() {
        message.unwrap();
    }
    let recording = reader
        .metadata()
        .iter()
        .find(|record| record.name == "astron.recording")
        .unwrap();
    assert_eq!(recording.entries["mount.laser"], "base_link 0.2 0 0");
    assert_eq!(recording.entries["mount.camera"], "base_link 0.12 0 0");
    let reliabilities = report["reliabilities"].as_array().unwrap();
    assert_eq!(reliabilities.len(), 1, "the customer is tracked at the end");
    let world = planner::scenario::load_scenario(&scenario).unwrap();
    let person = world
        .objects
        .iter()
        .find(|o| o.label == "person")
        .unwrap()
        .pose
        .position;
    let pose = report["final_pose"].as_array().unwrap();
    let (x, y) = (pose[0].as_f64().unwrap(), pose[1].as_f64().unwrap());
    let start = world.robot.pose.position;
    let distance = (x - person.x).hypot(y - person.y);
    assert!(
        distance < (start - person).norm() && distance < 2.0,
        "the robot ended {distance:.2} m from the person"
    );
    assert!(report["field_tick_us"].is_array());
}

#[test]
fn killed_base_driver_is_reported_restarted_and_the_robot_resumes() {
    let out = temp_dir("killbase");
    let (mut demo, lines) = spawn_demo(&fixture("astron-exp2.json"), &out, &[]);
    let started = stack::wait_for_log(&lines, "demo", "base-driver started", Duration::from_secs(60));
    wait_for_line(&lines, "step 0: movement", Duration::from_secs(120));
    std::thread::sleep(Duration::from_millis(1500));
    signal(pid_in(&started), "-9");
    stack::wait_for_log(
        &lines,
        "demo",
        "base-driver exited (signal 9); restarting",
        Duration::from_secs(30),
    );
    // The runtime notices either way: odometry missing for longer than its timeout, or (after
    // a restart faster than that) the odometry sequence starting again.
    let noticed = stack::wait_for_log(&lines, "runtime", "base driver ", Duration::from_secs(30));
    assert!(
        noticed.contains("restarted") || noticed.contains("missing"),
        "{noticed}"
    );
    let report = finish_demo(&mut demo, &out);
    assert!(report["base_driver_losses"].as_u64().unwrap() >= 1);
}

/// A base driver frozen for 3 s (SIGSTOP) while the robot drives: the simulated base stands
/// after its motor controller's timeout instead of jumping the whole stall at the last speed
/// (it jumped 1.40 m, into a person), and the task is still done.
#[test]
fn stalled_base_driver_stops_the_base_and_the_task_is_still_done() {
    let out = temp_dir("stallbase");
    let (mut demo, lines) = spawn_demo(&fixture("astron-exp2.json"), &out, &[]);
    let started = stack::wait_for_log(&lines, "demo", "base-driver started", Duration::from_secs(60));
    wait_for_line(&lines, "step 0: movement", Duration::from_secs(120));
    std::thread::sleep(Duration::from_millis(1500));
    let base = pid_in(&started);
    signal(base, "-STOP");
    std::thread::sleep(Duration::from_secs(3));
    signal(base, "-CONT");
    let stalled = stack::wait_for_log(&lines, "base-driver", "stalled for", Duration::from_secs(30));
    assert!(stalled.contains("the base stood"), "{stalled}");
    finish_demo(&mut demo, &out);
    // No pose jumps: consecutive recorded poses at most 0.6 m/s × (their stamps' gap or one
    // 20 ms base period) + the motor timeout's drift apart.
    let reader = perception_bridge::recording::RecordingReader::open(
        &out.join("run.mcap"),
        perception_bridge::recording::ReadMode::Strict,
    )
    .unwrap();
    let mut previous: Option<PoseFrame> = None;
    let mut largest_step: f64 = 0.0;
    for message in reader {
        let perception_bridge::recording::Payload::Pose(pose) = message.unwrap().payload else {
            continue;
        };
        if let Some(before) = previous {
            let step = (pose.x - before.x).hypot(pose.y - before.y);
            let dt = pose.header.stamp_ns.saturating_sub(before.header.stamp_ns) as f64 * 1e-9;
            largest_step = largest_step.max(step - 0.6 * dt.min(0.02));
        }
        previous = Some(pose);
    }
    assert!(previous.is_some(), "no poses recorded");
    assert!(
        largest_step <= 0.6 * 0.1 + 1e-6,
        "a pose jumped {largest_step} m beyond one period's drive"
    );
}

/// A demo whose task is not done in time exits 2 ("task not done"), not 1 ("bad input").
#[test]
fn demo_timeout_exits_2() {
    let out = temp_dir("demotimeout");
    let (mut demo, lines) = spawn_demo(&fixture("astron-exp2.json"), &out, &["--timeout", "2"]);
    let status = wait_exit(&mut demo, Duration::from_secs(60));
    assert_eq!(status.code(), Some(2), "{status}");
    wait_for_line(&lines, "not done within 2 s", Duration::from_secs(5));
}

/// sim-world, base-driver and runtime started by hand on `robot`, config in `dir`.
fn start_stack(robot: &str, dir: &Path) -> (Process, Process, (Process, Receiver<String>)) {
    let scenario = fixture("astron-exp2.json");
    let config = dir.join("runtime.toml");
    std::fs::write(
        &config,
        format!(
            "robot = {robot:?}\nscenario = {:?}\n\n[frames]\nbase = \"base_footprint\"\nlaser = \"scan_front\"\n",
            scenario.display().to_string()
        ),
    )
    .unwrap();
    // sim-world's log is not needed here (its pipe is still read to the end).
    let (world, _world_lines) = stack::sim_world(&scenario, robot, &[]);
    let base = stack::sim_base_driver(&scenario, robot);
    let runtime = stack::runtime(&config, None);
    (world, base, runtime)
}

/// Waits until the base reports driving; returns the odometry then.
fn wait_until_driving(odom: &runtime::transport::Subscriber<Odom>, timeout: Duration) -> Odometry {
    let until = Instant::now() + timeout;
    let mut latest = Odometry::default();
    while Instant::now() < until {
        odom.latest(&mut latest).unwrap();
        if latest.vx > 0.05 {
            return latest;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    panic!("the base never drove");
}

#[test]
fn killed_runtime_lets_the_base_stop_within_the_command_timeout() {
    let robot = unique("killrt");
    let dir = temp_dir("killrt");
    let ports = Ports::new(&ipc_root(), &robot, "test-observer").unwrap();
    let odom = ports.subscriber::<Odom>().unwrap();
    let commands = ports.subscriber::<CmdVelTopic>().unwrap();
    let (_world, _base, (mut runtime, _lines)) = start_stack(&robot, &dir);
    wait_until_driving(&odom, Duration::from_secs(120));
    let mut last_command = CmdVel::default();
    commands.latest(&mut last_command).unwrap();
    signal(runtime.0.id(), "-9");
    runtime.0.wait().unwrap();
    commands.latest(&mut last_command).unwrap();
    let until = Instant::now() + Duration::from_secs(10);
    let stopped = loop {
        let mut samples = Vec::new();
        odom.drain(|o| samples.push(*o)).unwrap();
        if let Some(first) = samples.iter().find(|o| o.stale_stop == 1) {
            break *first;
        }
        assert!(Instant::now() < until, "the base kept driving without commands");
        std::thread::sleep(Duration::from_millis(10));
    };
    assert_eq!((stopped.vx, stopped.wz), (0.0, 0.0));
    // Judged by the processes' own stamps (one monotonic clock): the last command, the first
    // stopped odometry. 0.5 s timeout + one 20 ms base period, plus scheduling slack.
    let delay = (stopped.header.stamp_ns - last_command.header.stamp_ns) as f64 * 1e-9;
    assert!(
        delay <= 0.5 + 0.02 + 0.15,
        "the base stopped {delay:.3} s after the last command"
    );
}

#[test]
fn restart_after_a_crash_cleans_the_stale_resources_and_works() {
    let robot = unique("restart");
    let base = || {
        spawn_logged({
            let mut command = astron();
            command.args(["base-driver", "--sim", "--robot", &robot]);
            command
        })
    };
    // Each SIGKILLed driver leaves a node, a publisher on `base/odom` and one on
    // `localization/pose` in shared memory. More crashes than a topic has publisher slots
    // (4): without the clean-up at start-up the last start would fail.
    for _ in 0..5 {
        let (crashed, lines) = base();
        wait_for_line(&lines, "simulated base ready", Duration::from_secs(30));
        signal(crashed.0.id(), "-9");
        drop(crashed);
    }
    let (_second, lines) = base();
    wait_for_line(&lines, "simulated base ready", Duration::from_secs(30));
    let ports = Ports::new(&ipc_root(), &robot, "test-observer").unwrap();
    let poses = ports.subscriber::<Pose>().unwrap();
    let mut pose = PoseFrame::default();
    let until = Instant::now() + Duration::from_secs(10);
    while poses.latest(&mut pose).unwrap() == 0 {
        assert!(Instant::now() < until, "the restarted driver publishes nothing");
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn silent_perception_stops_the_robot_and_it_resumes_when_frames_return() {
    let robot = unique("silent");
    let dir = temp_dir("silent");
    let ports = Ports::new(&ipc_root(), &robot, "test-observer").unwrap();
    let odom = ports.subscriber::<Odom>().unwrap();
    let (world, _base, (_runtime, _lines)) = start_stack(&robot, &dir);
    wait_until_driving(&odom, Duration::from_secs(120));
    // Freeze the simulated sensors: no scans, persons or objects any more.
    let pid = world.0.id();
    signal(pid, "-STOP");
    let until = Instant::now() + Duration::from_secs(10);
    let mut latest = Odometry::default();
    loop {
        odom.latest(&mut latest).unwrap();
        if latest.vx == 0.0 && latest.wz == 0.0 {
            break;
        }
        assert!(Instant::now() < until, "the robot kept driving blind");
        std::thread::sleep(Duration::from_millis(10));
    }
    assert_eq!(latest.stale_stop, 0, "the runtime itself commanded the stop");
    signal(pid, "-CONT");
    wait_until_driving(&odom, Duration::from_secs(30));
}

#[test]
fn a_blind_laser_is_refused_and_the_robot_stops() {
    let robot = unique("blind");
    let dir = temp_dir("blind");
    let ports = Ports::new(&ipc_root(), &robot, "test-blind-laser").unwrap();
    let odom = ports.subscriber::<Odom>().unwrap();
    let status_in = ports.subscriber::<Status>().unwrap();
    let mut scans_out = ports.publisher::<Scan>().unwrap();
    let (world, _base, (_runtime, _lines)) = start_stack(&robot, &dir);
    wait_until_driving(&odom, Duration::from_secs(120));
    // The simulated laser falls silent, and in its place a laser whose beams all read "no
    // return", fresh at 20 Hz: well-formed frames that would read as an empty world.
    let pid = world.0.id();
    signal(pid, "-STOP");
    let mut blind = Box::new(ScanFrame {
        angle_min: -2.356,
        angle_increment: 0.004_363,
        range_min: 0.05,
        range_max: 10.0,
        count: 1081,
        ..ScanFrame::default()
    });
    blind.ranges[..1081].fill(f32::INFINITY);
    let until = Instant::now() + Duration::from_secs(10);
    let mut latest = Odometry::default();
    let mut status = RuntimeStatus::default();
    loop {
        blind.header.stamp_ns = runtime::platform::os::monotonic_ns();
        scans_out.publish(*blind).unwrap();
        odom.latest(&mut latest).unwrap();
        status_in.latest(&mut status).unwrap();
        // Index 1 counts refused scans (persons, scan, pose, objects, odom, hri).
        if latest.vx == 0.0 && latest.wz == 0.0 && status.rejected[1] >= 5 {
            break;
        }
        assert!(
            Instant::now() < until,
            "blind scans: robot {latest:?}, refused scans {}",
            status.rejected[1]
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    assert_eq!(latest.stale_stop, 0, "the runtime itself commanded the stop");
    signal(pid, "-CONT");
    wait_until_driving(&odom, Duration::from_secs(30));
}

#[test]
fn nan_frames_are_rejected_and_counted_and_the_loop_keeps_running() {
    let robot = unique("nan");
    let dir = temp_dir("nan");
    let ports = Ports::new(&ipc_root(), &robot, "test-injector").unwrap();
    let status_in = ports.subscriber::<Status>().unwrap();
    let mut poses_out = ports.publisher::<Pose>().unwrap();
    let (_world, _base, (_runtime, lines)) = start_stack(&robot, &dir);
    wait_for_line(&lines, "step 0: movement", Duration::from_secs(120));
    for _ in 0..40 {
        poses_out
            .publish(PoseFrame {
                header: perception_bridge::wire::Header {
                    stamp_ns: runtime::platform::os::monotonic_ns(),
                    seq: 0,
                },
                x: f64::NAN,
                y: 1.0,
                yaw: 0.0,
            })
            .unwrap();
        std::thread::sleep(Duration::from_millis(25));
    }
    let until = Instant::now() + Duration::from_secs(10);
    let mut status = RuntimeStatus::default();
    let mut first_ticks = None;
    loop {
        status_in.latest(&mut status).unwrap();
        if status.ticks > 0 {
            let first = *first_ticks.get_or_insert(status.ticks);
            if status.rejected[2] > 0 && status.ticks > first {
                break;
            }
        }
        assert!(
            Instant::now() < until,
            "no status with counted rejections: {status:?}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    // Not every NaN frame is seen (the newest pose of a tick wins), but some are, and counted.
    assert!(status.rejected[2] >= 1 && status.rejected[2] <= 40);
    // The status names the frames, as the config gives them.
    let frames = status.frames;
    let names = [frames.map, frames.odom, frames.base, frames.laser, frames.camera]
        .map(|name| name.validated("frames").unwrap().to_string());
    assert_eq!(names, ["map", "odom", "base_footprint", "scan_front", "camera"]);
}
