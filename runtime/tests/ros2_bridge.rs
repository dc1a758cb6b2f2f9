//! The ROS 2 bridge against an independent ROS 2 side (issue 15): `runtime/tests/ros2/harness.py`,
//! written with `eclipse-zenoh` and `rosbags`' CDR (nobody here wrote either), plays a ROS 2
//! robot: it simulates the base and a laser, publishes `LaserScan`, `Odometry` and amcl's
//! `PoseWithCovarianceStamped`, sends an RViz-style `goal_pose`, and drives on the `Twist`s it
//! receives. astron runs as on a robot: `astron run`, `astron bridge` and
//! `astron base-driver --ros2`, with no astron simulator in the sensor path.
//!
//! The harness runs with `.venv/bin/python` at the workspace root, with eclipse-zenoh, rosbags
//! and numpy (`runtime/tests/ros2/requirements.txt`); `.ci/run` makes it, and so do these
//! tests when it is missing. Alone:
//! `cargo test -p runtime --test ros2_bridge`.

mod stack;

use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use stack::{astron, fixture, spawn_logged, temp_dir, unique, wait_exit, wait_for_line, Process};

/// The interpreter of the interop venv, with the harness's packages.
fn python() -> PathBuf {
    let requirements = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/ros2/requirements.txt");
    stack::venv_python("zenoh, rosbags, numpy", &["-r", requirements.to_str().unwrap()])
}

fn harness_script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/ros2/harness.py")
}

/// A TCP port nobody listens on now.
fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// The robot's side: the runtime idle (tasks come from ROS), the bridge listening on `port`
/// with the scenario's objects as the semantic map, and the ROS base back-end.
struct Robot {
    _runtime: Process,
    runtime_lines: std::sync::mpsc::Receiver<String>,
    bridge: Process,
    bridge_lines: std::sync::mpsc::Receiver<String>,
    base: Process,
    base_lines: std::sync::mpsc::Receiver<String>,
    dir: PathBuf,
}

fn robot_side(robot: &str, scenario: &Path, port: u16, extra_bridge: &str) -> Robot {
    robot_side_via(robot, scenario, port, extra_bridge, None)
}

/// [`robot_side`], the bridge also connecting to a router on `router`.
fn robot_side_via(robot: &str, scenario: &Path, port: u16, extra_bridge: &str, router: Option<u16>) -> Robot {
    let connect = router.map_or(String::new(), |router| {
        format!("connect = [\"tcp/127.0.0.1:{router}\"]\n")
    });
    let dir = temp_dir("ros2");
    let config = stack::idle_runtime_config(&dir, robot, scenario);
    let bridge_config = dir.join("bridge.toml");
    std::fs::write(
        &bridge_config,
        format!(
            "robot = {robot:?}\n{extra_bridge}\n[zenoh]\nlisten = [\"tcp/127.0.0.1:{port}\"]\n{connect}\n[semantic_map]\nscenario = {:?}\n",
            scenario.display().to_string()
        ),
    )
    .unwrap();
    let (runtime, runtime_lines) = stack::runtime(&config, Some(&dir.join("execution.json")));
    let mut command = astron();
    command.arg("bridge").arg("--config").arg(&bridge_config);
    let (bridge, bridge_lines) = spawn_logged(command);
    stack::wait_for_log(&bridge_lines, "bridge", "robot", Duration::from_secs(30));
    let mut command = astron();
    command
        .args(["base-driver", "--robot", robot, "--ros2"])
        .arg(&bridge_config);
    let (base, base_lines) = spawn_logged(command);
    wait_for_line(&base_lines, "ROS 2 base on", Duration::from_secs(30));
    Robot {
        _runtime: runtime,
        runtime_lines,
        bridge,
        bridge_lines,
        base,
        base_lines,
        dir,
    }
}

/// Stops a process with SIGTERM (it prints its counts) and waits for it.
fn terminate(process: &mut Process) {
    let _ = Command::new("kill").arg(process.0.id().to_string()).status();
    wait_exit(process, Duration::from_secs(20));
}

fn summary(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

#[test]
fn a_ros2_robot_reaches_an_rviz_goal_in_closed_loop_through_the_bridge() {
    let python = python();
    let robot = unique("ros2");
    let scenario = fixture("controllers-open-room.json");
    let port = free_port();
    let mut side = robot_side(&robot, &scenario, port, "");
    wait_for_line(
        &side.runtime_lines,
        "waiting for tasks on task/request",
        Duration::from_secs(60),
    );
    let summary_path = side.dir.join("harness.json");
    let mut harness = Command::new(&python);
    harness
        .arg(harness_script())
        .arg("drive")
        .args(["--connect", &format!("tcp/127.0.0.1:{port}")])
        .arg("--scenario")
        .arg(&scenario)
        .args(["--timeout", "90"])
        .arg("--summary")
        .arg(&summary_path);
    let (mut harness, _lines) = spawn_logged(harness);
    let status = wait_exit(&mut harness, Duration::from_secs(120));
    let result = summary(&summary_path);
    assert!(status.success(), "the harness says: {result}");
    assert_eq!(result["arrived"], true, "{result}");
    assert!(
        result["distance_to_goal_m"].as_f64().unwrap() <= 0.3 + 1e-9,
        "{result}"
    );
    assert_eq!(result["collisions"]["count"], 0, "{result}");
    assert!(result["cmd_vel"]["nonzero"].as_u64().unwrap() > 20, "{result}");
    // The base back-end's heartbeat: the robot never drove on a command older than 0.5 s.
    assert_eq!(result["stale_motion_s"].as_f64().unwrap(), 0.0, "{result}");
    assert_eq!(result["decode_failures"], serde_json::json!({}), "{result}");
    // The plan reached ROS as a nav_msgs/Path in the map frame ending at the goal.
    assert!(result["plan"]["nonempty"].as_u64().unwrap() >= 1, "{result}");
    assert_eq!(result["plan"]["last_nonempty_frame_id"], "map", "{result}");
    assert!(
        result["plan"]["last_nonempty_end_to_goal_m"].as_f64().unwrap() <= 0.3 + 1e-9,
        "{result}"
    );
    // Once the task is done, the plan is empty (nothing left to follow).
    assert_eq!(result["plan"]["last_points"], 0, "{result}");
    // The runtime took the goal as a task and reported it done.
    wait_for_line(&side.runtime_lines, "task done", Duration::from_secs(10));
    // A runtime in service stays up after its task and reports once a second, not every tick.
    let until = std::time::Instant::now() + Duration::from_secs(2);
    let mut reports = 0;
    while let Some(left) = until.checked_duration_since(std::time::Instant::now()) {
        if let Ok(line) = side.runtime_lines.recv_timeout(left) {
            reports += usize::from(line.contains(" ticks "));
        }
    }
    // (Every tick would be 40; once a second, with the ended task's own report, 3 or 4.)
    assert!(reports <= 5, "{reports} status lines in 2 s after the task ended");
    terminate(&mut side.bridge);
    let line = stack::wait_for_log(&side.bridge_lines, "bridge", "stopping", Duration::from_secs(10));
    assert!(line.contains("goal: 1 in, 1 forwarded"), "{line}");
    terminate(&mut side.base);
    stack::wait_for_log(
        &side.base_lines,
        "base-driver",
        "stopping",
        Duration::from_secs(10),
    );
}

/// The counts of `topic` in the bridge's exit line (`scan: 25 in, 10 forwarded, 15 malformed`).
fn counts_of<'a>(line: &'a str, topic: &str) -> &'a str {
    let start = line
        .find(&format!("{topic}: "))
        .unwrap_or_else(|| panic!("no {topic} in {line}"));
    let rest = &line[start..];
    rest.split("; ").next().unwrap()
}

#[test]
fn bad_ros2_input_is_refused_and_counted_by_topic_and_the_robot_still_drives() {
    let python = python();
    let robot = unique("ros2bad");
    let scenario = fixture("controllers-open-room.json");
    let port = free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let mut side = robot_side(&robot, &scenario, port, "");
    wait_for_line(
        &side.runtime_lines,
        "waiting for tasks on task/request",
        Duration::from_secs(60),
    );
    let mut inject = Command::new(&python);
    inject
        .arg(harness_script())
        .args(["inject", "--connect", &endpoint]);
    for kind in [
        "malformed-scan",
        "garbage-scan",
        "huge-scan",
        "type-mismatch",
        "nan-pose",
        "nan-odom",
        "nan-goal",
        "bad-grid",
    ] {
        inject.args(["--kind", kind]);
    }
    inject.args(["--count", "5", "--hz", "50", "--settle", "0.5"]);
    let (mut inject, _lines) = spawn_logged(inject);
    assert!(wait_exit(&mut inject, Duration::from_secs(60)).success());
    // The bridge, the base back-end and the runtime are still there, and the robot drives.
    let summary_path = side.dir.join("harness.json");
    let mut drive = Command::new(&python);
    drive
        .arg(harness_script())
        .args(["drive", "--connect", &endpoint, "--timeout", "90"])
        .arg("--scenario")
        .arg(&scenario)
        .arg("--summary")
        .arg(&summary_path);
    let (mut drive, _lines) = spawn_logged(drive);
    let status = wait_exit(&mut drive, Duration::from_secs(120));
    let result = summary(&summary_path);
    assert!(status.success(), "{result}");
    terminate(&mut side.bridge);
    let line = stack::wait_for_log(&side.bridge_lines, "bridge", "stopping", Duration::from_secs(10));
    // Cut short, noise and a Twist on the scan key do not decode; 100 000 ranges do, and are
    // refused as too many.
    let scan = counts_of(&line, "scan");
    assert!(scan.contains(", 15 malformed"), "{line}");
    assert!(scan.contains(", 5 invalid"), "{line}");
    for topic in ["pose", "odom", "goal", "map"] {
        assert!(counts_of(&line, topic).contains(", 5 invalid"), "{topic}: {line}");
    }
    // The ROS base back-end refused the NaN odometry too, and forwarded the rest.
    terminate(&mut side.base);
    let line = stack::wait_for_log(
        &side.base_lines,
        "base-driver",
        "stopping",
        Duration::from_secs(10),
    );
    assert!(line.contains("5 refused"), "{line}");
}

/// `astron sim-world` and the simulated base for `robot`, the runtime idle, and a bridge that
/// only carries astron's task topics and status (the sensors are the simulator's).
#[test]
fn a_task_sent_over_zenoh_from_another_machine_is_done_and_followed() {
    let robot = unique("fleet");
    let scenario = fixture("controllers-open-room.json");
    let port = free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let dir = temp_dir("fleet");
    let config = stack::idle_runtime_config(&dir, &robot, &scenario);
    let bridge_config = dir.join("bridge.toml");
    std::fs::write(
        &bridge_config,
        format!(
            "robot = {robot:?}\n\n[zenoh]\nlisten = [{endpoint:?}]\n\n[topics]\ngoal = \"\"\nmap = \"\"\n\n\
             [directions]\nscan = \"off\"\nodom = \"off\"\npose = \"off\"\npeople = \"off\"\ncmd_vel = \"off\"\n"
        ),
    )
    .unwrap();
    let (_world, _world_lines) = stack::sim_world(&scenario, &robot, &[]);
    let _base = stack::sim_base_driver(&scenario, &robot);
    let (_runtime, runtime_lines) = stack::runtime(&config, None);
    wait_for_line(
        &runtime_lines,
        "waiting for tasks on task/request",
        Duration::from_secs(60),
    );
    let mut command = astron();
    command.arg("bridge").arg("--config").arg(&bridge_config);
    let (_bridge, bridge_lines) = spawn_logged(command);
    stack::wait_for_log(&bridge_lines, "bridge", "robot", Duration::from_secs(30));
    // No iceoryx2 root shared with the robot: a root of its own, as on another machine.
    let elsewhere = dir.join("other-machine");
    std::fs::create_dir_all(&elsewhere).unwrap();
    let output = astron()
        .args(["task", "--zenoh", &endpoint, "--robot", &robot, "--wait"])
        .arg("--ipc-root")
        .arg(&elsewhere)
        .args(["goto", "6.5", "2.5"])
        .output()
        .unwrap();
    let printed = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "{printed}\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(printed.contains("(goto) accepted"), "{printed}");
    assert!(printed.lines().last().unwrap().contains("succeeded"), "{printed}");
    // The runtime's status too.
    let output = astron()
        .args(["task", "--zenoh", &endpoint, "--robot", &robot, "status"])
        .output()
        .unwrap();
    let printed = String::from_utf8_lossy(&output.stdout);
    assert!(output.status.success(), "{printed}");
    // A robot nobody bridges is an error that names it, not a silent wait.
    let output = astron()
        .args([
            "task", "--zenoh", &endpoint, "--robot", "nobody", "goto", "1", "1",
        ])
        .output()
        .unwrap();
    assert!(!output.status.success());
    let error = String::from_utf8_lossy(&output.stderr);
    assert!(error.contains("no bridge of robot \"nobody\""), "{error}");
}

#[test]
fn in_rmw_zenoh_style_the_bridge_is_in_the_ros_graph_and_checks_types_on_keys() {
    let python = python();
    let robot = unique("rmw");
    let scenario = fixture("controllers-open-room.json");
    let port = free_port();
    let mut side = robot_side(&robot, &scenario, port, "[ros]\nstyle = \"rmw_zenoh\"\n");
    wait_for_line(
        &side.runtime_lines,
        "waiting for tasks on task/request",
        Duration::from_secs(60),
    );
    let out = side.dir.join("probe.json");
    let status = Command::new(&python)
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/ros2/rmw_zenoh_probe.py"))
        .args(["--connect", &format!("tcp/127.0.0.1:{port}")])
        .arg("--out")
        .arg(&out)
        .status()
        .unwrap();
    let probe = summary(&out);
    assert!(status.success(), "{probe}");
    let tokens: Vec<&str> = probe["tokens"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_str().unwrap())
        .collect();
    let has = |needle: &str| tokens.iter().any(|token| token.contains(needle));
    // The bridge's node and the ROS base back-end's, each with its endpoints (rmw_zenoh's
    // liveliness_utils.cpp: node NN, publisher MP, subscription MS, names with / as %).
    assert!(has("/NN/%/%/astron_bridge"), "{tokens:?}");
    assert!(has("/NN/%/%/astron_bridge_base"), "{tokens:?}");
    let scan_hash = probe["scan_key"]
        .as_str()
        .unwrap()
        .rsplit('/')
        .next()
        .unwrap()
        .to_string();
    assert!(
        has(&format!(
            "/MS/%/%/astron_bridge/%scan/sensor_msgs::msg::dds_::LaserScan_/{scan_hash}/2::,5:,:,:,,"
        )),
        "{tokens:?}"
    );
    assert!(
        has("/MP/%/%/astron_bridge_base/%cmd_vel/geometry_msgs::msg::dds_::Twist_/RIHS01_"),
        "{tokens:?}"
    );
    assert!(
        has("/MP/%/%/astron_bridge/%astron%status/std_msgs::msg::dds_::String_/RIHS01_"),
        "{tokens:?}"
    );
    // Samples on rmw_zenoh's data key, each with an attachment zenoh-ext decodes: a sequence
    // number counting up from 1, a source time, a 16-byte GID.
    let samples = probe["status_samples"].as_array().unwrap();
    assert!(!samples.is_empty(), "{probe}");
    let mut previous = 0;
    for sample in samples {
        assert_eq!(sample["key"], probe["status_key"], "{sample}");
        let attachment = &sample["attachment"];
        let sequence = attachment["sequence"]
            .as_i64()
            .unwrap_or_else(|| panic!("{attachment}"));
        assert!(sequence > previous, "{samples:?}");
        previous = sequence;
        assert!(attachment["source_ns"].as_i64().unwrap() > 1_700_000_000_000_000_000);
        assert_eq!(attachment["gid"].as_str().unwrap().len(), 32);
    }
    // The scan on its own type's key went in; the one on a Twist key was refused as such.
    terminate(&mut side.bridge);
    let line = stack::wait_for_log(&side.bridge_lines, "bridge", "stopping", Duration::from_secs(10));
    assert!(
        counts_of(&line, "scan").starts_with("scan: 2 in, 1 forwarded, 1 of another type"),
        "{line}"
    );
}

#[test]
fn the_demo_with_ros2_lets_ros_tools_watch_the_simulated_robot_and_still_exits_0() {
    let python = python();
    let port = free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let dir = temp_dir("demoros2");
    let mut demo = astron();
    demo.args(["demo", "--no-record", "--ros2", &endpoint])
        .arg("--out")
        .arg(dir.join("out"))
        .arg(fixture("controllers-open-room.json"));
    let (mut demo, _lines) = spawn_logged(demo);
    let out = dir.join("watch.json");
    let status = Command::new(&python)
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/ros2/watch.py"))
        .args(["--connect", &endpoint, "--duration", "8"])
        .arg("--out")
        .arg(&out)
        .args([
            "scan=sensor_msgs/msg/LaserScan",
            "odom=nav_msgs/msg/Odometry",
            "cmd_vel=geometry_msgs/msg/Twist",
            "plan=nav_msgs/msg/Path",
            "astron/task_status=std_msgs/msg/String",
        ])
        .status()
        .unwrap();
    assert!(status.success());
    let seen = summary(&out);
    for key in ["scan", "odom", "cmd_vel", "plan"] {
        let entry = &seen[key];
        assert!(entry["decoded"].as_u64().unwrap() > 0, "{key}: {seen}");
        assert_eq!(entry["decoded"], entry["received"], "{key}: {seen}");
    }
    assert_eq!(seen["scan"]["last"]["frame_id"], "laser", "{seen}");
    assert_eq!(seen["odom"]["last"]["frame_id"], "odom", "{seen}");
    assert_eq!(seen["plan"]["last"]["frame_id"], "map", "{seen}");
    assert!(wait_exit(&mut demo, Duration::from_secs(120)).success());
}

/// `router.py` listening on `port`, its stderr on a channel.
fn router(python: &Path, port: u16) -> (Process, std::sync::mpsc::Receiver<String>) {
    let mut command = Command::new(python);
    command
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/ros2/router.py"))
        .args(["--listen", &format!("tcp/127.0.0.1:{port}")]);
    let (process, lines) = spawn_logged(command);
    wait_for_line(&lines, "router: listening", Duration::from_secs(30));
    (process, lines)
}

#[test]
fn the_bridge_rides_out_its_router_going_away_and_the_robot_stops_meanwhile() {
    let python = python();
    let robot = unique("router");
    let scenario = fixture("controllers-open-room.json");
    let router_port = free_port();
    let (mut zenoh_router, _router_lines) = router(&python, router_port);
    // The ROS side reaches astron only through the router, as through rmw_zenohd.
    let bridge_port = free_port();
    let mut side = robot_side_via(&robot, &scenario, bridge_port, "", Some(router_port));
    wait_for_line(
        &side.runtime_lines,
        "waiting for tasks on task/request",
        Duration::from_secs(60),
    );
    let summary_path = side.dir.join("harness.json");
    let mut drive = Command::new(&python);
    drive
        .arg(harness_script())
        .args([
            "drive",
            "--connect",
            &format!("tcp/127.0.0.1:{router_port}"),
            "--timeout",
            "120",
        ])
        .args(["--connect-timeout", "60"])
        .arg("--scenario")
        .arg(&scenario)
        .arg("--summary")
        .arg(&summary_path);
    let (mut drive, drive_lines) = spawn_logged(drive);
    wait_for_line(&side.runtime_lines, "step 0: movement", Duration::from_secs(60));
    // What the runtime commands, as the base back-end receives it.
    let commands = std::sync::Arc::new(std::sync::Mutex::new(Vec::<(std::time::Instant, f64, f64)>::new()));
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let probe = {
        let (commands, stop, robot) = (commands.clone(), stop.clone(), robot.clone());
        std::thread::spawn(move || {
            let root = runtime::transport::IpcRoot::resolve(None).unwrap();
            let node = format!("astron/{robot}/cmd-probe");
            let ports = runtime::transport::Ports::new(&root, &robot, &node).unwrap();
            let subscriber = ports.subscriber::<runtime::transport::CmdVelTopic>().unwrap();
            while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                subscriber
                    .drain(&mut |c: &perception_bridge::wire::CmdVel| {
                        commands
                            .lock()
                            .unwrap()
                            .push((std::time::Instant::now(), c.vx, c.wz))
                    })
                    .unwrap();
                std::thread::sleep(Duration::from_millis(5));
            }
        })
    };
    std::thread::sleep(Duration::from_secs(2));
    // The router goes away for 3 s: no scans reach the runtime, which stops the robot.
    terminate(&mut zenoh_router);
    let gone = std::time::Instant::now();
    wait_for_line(&side.runtime_lines, "silent", Duration::from_secs(5));
    std::thread::sleep(Duration::from_secs(2));
    let back = std::time::Instant::now();
    let (_zenoh_router, _lines) = router(&python, router_port);
    {
        // From one scan timeout (0.5 s) and a tick after the link went, every command is zero.
        let commands = commands.lock().unwrap();
        let during: Vec<_> = commands
            .iter()
            .filter(|(at, _, _)| *at > gone + Duration::from_millis(700) && *at < back)
            .collect();
        assert!(
            during.len() > 20,
            "{} commands while the router was gone",
            during.len()
        );
        assert!(
            during.iter().all(|(_, vx, wz)| *vx == 0.0 && *wz == 0.0),
            "the runtime kept driving without perception: {during:?}"
        );
        let before: Vec<_> = commands.iter().filter(|(at, _, _)| *at < gone).collect();
        assert!(before.iter().any(|(_, vx, _)| *vx > 0.1), "it was driving before");
    }
    let status = wait_exit(&mut drive, Duration::from_secs(150));
    let result = summary(&summary_path);
    assert!(status.success(), "{result}");
    assert_eq!(result["arrived"], true, "{result}");
    drop(drive_lines);
    // Neither the bridge nor the base back-end restarted: they reconnected on their own.
    assert!(side.bridge.0.try_wait().unwrap().is_none(), "the bridge exited");
    assert!(
        side.base.0.try_wait().unwrap().is_none(),
        "the base back-end exited"
    );
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    probe.join().unwrap();
}

#[test]
fn a_ros_base_that_holds_its_last_command_stops_when_the_runtime_dies() {
    let python = python();
    let robot = unique("ros2kill");
    let scenario = fixture("controllers-open-room.json");
    let port = free_port();
    let mut side = robot_side(&robot, &scenario, port, "");
    wait_for_line(
        &side.runtime_lines,
        "waiting for tasks on task/request",
        Duration::from_secs(60),
    );
    let summary_path = side.dir.join("harness.json");
    let mut drive = Command::new(&python);
    drive
        .arg(harness_script())
        .args([
            "drive",
            "--connect",
            &format!("tcp/127.0.0.1:{port}"),
            "--timeout",
            "12",
        ])
        .arg("--scenario")
        .arg(&scenario)
        .arg("--summary")
        .arg(&summary_path);
    let (mut drive, drive_lines) = spawn_logged(drive);
    wait_for_line(&side.runtime_lines, "step 0: movement", Duration::from_secs(60));
    wait_for_line(&drive_lines, "v=0.50", Duration::from_secs(20));
    // SIGKILL: nothing of the runtime says goodbye; only the base back-end's watchdog acts.
    side._runtime.0.kill().unwrap();
    wait_for_line(
        &side.base_lines,
        "commands stale, sending zero velocity",
        Duration::from_secs(2),
    );
    // The harness's base holds its last command forever: only the zeros stop it, and they keep
    // coming (the harness prints its speed every 2 s until its timeout).
    let mut last = String::new();
    while let Ok(line) = drive_lines.recv_timeout(Duration::from_secs(20)) {
        if line.contains(" v=") {
            last = line;
        }
    }
    wait_exit(&mut drive, Duration::from_secs(30));
    assert!(last.contains("v=0.00 w=0.00"), "{last}");
    terminate(&mut side.base);
    let line = stack::wait_for_log(
        &side.base_lines,
        "base-driver",
        "stopping",
        Duration::from_secs(10),
    );
    let zeros: u64 = line
        .split(" of them stale zeros")
        .next()
        .and_then(|head| head.rsplit(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("{line}"));
    assert!(zeros >= 40, "{line}");
}
