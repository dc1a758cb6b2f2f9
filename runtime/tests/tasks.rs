//! Tasks given while the stack runs, through the real `astron task` client: two in a row, a
//! preemption during an action (the action is cancelled in the simulated executive), a
//! cancellation midway, and requests that are refused with their reason while the running task
//! goes on.
//!
//! The stack is started by hand (sim-world, base-driver, `astron run` with
//! `task.from_scenario = false`), so the runtime starts idle, as on a robot waiting for work.
//! Time limits are generous deadlines for a loaded CI machine, not performance claims.

mod stack;

use std::path::PathBuf;
use std::process::Output;
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

use stack::{astron, fixture, spawn_lines, unique, wait_exit, wait_for_line, Process};

use perception_bridge::wire::PoseFrame;
use runtime::transport::{IpcRoot, Ports, Pose};

/// `astron task --robot ROBOT ARGS…`, run to its end.
fn task(robot: &str, arguments: &[&str]) -> Output {
    let output = astron()
        .args(["task", "--robot", robot])
        .args(arguments)
        .output()
        .unwrap();
    eprintln!(
        "astron task {arguments:?}: {}\n{}{}",
        output.status,
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    output
}

fn stdout(output: &Output) -> String {
    String::from_utf8_lossy(&output.stdout).into_owned()
}

/// `astron task … --wait` in the background, its status lines on a channel.
fn task_in_background(robot: &str, arguments: &[&str]) -> (Process, Receiver<String>) {
    let mut command = astron();
    command.args(["task", "--robot", robot]).args(arguments);
    spawn_lines(command, true)
}

struct Stack {
    _world: Process,
    world_lines: Receiver<String>,
    _base: Process,
    runtime: Process,
    runtime_lines: Receiver<String>,
    /// The runtime's `execution.json`, written when it stops.
    report: PathBuf,
}

/// The café stack on `robot`, the runtime idle (no task from the scenario); the simulated
/// executive takes `action_delay` seconds per action.
fn idle_stack(robot: &str, action_delay: f64) -> Stack {
    let scenario = fixture("astron-exp2.json");
    let dir = std::env::temp_dir().join(format!("astron-{}", unique("tasks")));
    std::fs::create_dir_all(&dir).unwrap();
    let config = stack::idle_runtime_config(&dir, robot, &scenario);
    let delay = action_delay.to_string();
    let (world, world_lines) = stack::sim_world(&scenario, robot, &["--action-delay", &delay]);
    let base = stack::sim_base_driver(&scenario, robot);
    let (runtime, runtime_lines) = stack::runtime(&config, Some(&dir.join("execution.json")));
    wait_for_line(
        &runtime_lines,
        "waiting for tasks on task/request",
        Duration::from_secs(60),
    );
    Stack {
        _world: world,
        world_lines,
        _base: base,
        runtime,
        runtime_lines,
        report: dir.join("execution.json"),
    }
}

#[test]
fn tasks_given_while_running_two_in_a_row_a_preemption_a_cancellation_and_refusals() {
    let robot = unique("tasks");
    let mut stack = idle_stack(&robot, 4.0);

    // Idle: nothing to do, and it says so.
    let status = task(&robot, &["status"]);
    assert!(status.status.success());
    assert!(stdout(&status).contains("idle"), "{}", stdout(&status));

    // Refused with the reason; exit 2.
    let outside = task(&robot, &["goto", "9", "9"]);
    assert_eq!(outside.status.code(), Some(2));
    assert!(stdout(&outside).contains("rejected: goal (9.00, 9.00) outside the map"));
    let table = task(&robot, &["approach", "table1"]);
    assert_eq!(table.status.code(), Some(2));
    assert!(stdout(&table).contains("table1 is a table, not a person"));
    let unknown = task(&robot, &["scene", "bottle9 on table2"]);
    assert_eq!(unknown.status.code(), Some(2));
    assert!(
        stdout(&unknown).contains("rejected: goal scene"),
        "{}",
        stdout(&unknown)
    );

    // Two tasks in a row, the second ending with a heading.
    for goal in [
        &["3.0", "2.2"][..],
        &["1.6", "1.5", "3.0", "--yaw-tolerance", "0.1"],
    ] {
        let mut arguments = vec!["goto"];
        arguments.extend_from_slice(goal);
        arguments.push("--wait");
        let reached = task(&robot, &arguments);
        assert!(reached.status.success(), "goto {goal:?}");
        let lines = stdout(&reached);
        assert!(
            lines.contains("accepted") && lines.contains("succeeded"),
            "{lines}"
        );
    }
    let ports = Ports::new(&IpcRoot::resolve(None).unwrap(), &robot, "test-pose").unwrap();
    let poses = ports.subscriber::<Pose>().unwrap();
    let mut pose = PoseFrame::default();
    std::thread::sleep(Duration::from_millis(200));
    poses.latest(&mut pose).unwrap();
    let heading_error = controllers::math::wrap_angle(pose.yaw - 3.0).abs();
    assert!(
        (pose.x - 1.6).hypot(pose.y - 1.5) <= 0.3 && heading_error <= 0.1 + 0.02,
        "ended at ({:.2}, {:.2}, {:.2})",
        pose.x,
        pose.y,
        pose.yaw
    );

    // Preempted during its action: the scenario's goal needs speech2 on person2, which the
    // executive takes 4 s for; a new task replaces it and the action is cancelled.
    let (mut first, first_lines) = task_in_background(&robot, &["goto", "1.1", "6.2", "--wait"]);
    wait_for_line(&first_lines, "accepted", Duration::from_secs(20));
    wait_for_line(&stack.runtime_lines, ": speech2", Duration::from_secs(90));
    let second = task(&robot, &["goto", "3.0", "1.2", "--wait"]);
    assert!(second.status.success(), "the preempting task succeeds");
    wait_for_line(&first_lines, "preempted", Duration::from_secs(5));
    assert_eq!(wait_exit(&mut first, Duration::from_secs(10)).code(), Some(2));
    wait_for_line(
        &stack.world_lines,
        "speech2 on person2 → cancelled",
        Duration::from_secs(5),
    );

    // Cancelled midway: while it drives.
    let (mut third, third_lines) = task_in_background(&robot, &["goto", "1.1", "6.2", "--wait"]);
    wait_for_line(&third_lines, "active", Duration::from_secs(20));
    std::thread::sleep(Duration::from_millis(500));
    let cancel = task(&robot, &["cancel"]);
    assert!(cancel.status.success(), "the cancel is accepted");
    wait_for_line(&third_lines, "cancelled", Duration::from_secs(5));
    assert_eq!(wait_exit(&mut third, Duration::from_secs(10)).code(), Some(2));
    // Nothing runs now: a second cancel is refused.
    let nothing = task(&robot, &["cancel", "--wait"]);
    assert_eq!(nothing.status.code(), Some(2));
    assert!(stdout(&nothing).contains("no task is running"));

    // The runtime is still there and idle.
    assert!(stack.runtime.0.try_wait().unwrap().is_none());
    let status = task(&robot, &["status"]);
    assert!(stdout(&status).contains("idle"), "{}", stdout(&status));
}

#[test]
fn a_task_client_without_a_runtime_says_so_and_exits_1() {
    let robot = unique("nobody");
    let output = task(&robot, &["goto", "1", "1"]);
    assert_eq!(output.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("no runtime answered") && stderr.contains(&robot),
        "{stderr}"
    );
    let malformed = task(&robot, &["goto", "nan", "1"]);
    assert_eq!(
        malformed.status.code(),
        Some(1),
        "bad input is refused before sending"
    );
}

/// The task round trip on the live stack, measured (BENCHMARKS.md "Tasks"): `task/request`
/// published → `accepted` received, and, for a request that preempts a driving robot,
/// published → the first zero `cmd_vel` received. Ignored in the suite (it takes minutes and
/// judges nothing); run with
/// `cargo test --release -p runtime --test tasks -- --ignored --nocapture round_trip`.
#[test]
#[ignore = "a measurement; prints its figures"]
fn round_trip_of_task_requests_and_preemption_measured() {
    use perception_bridge::wire::{task_state, CmdVel, TaskRequest, TaskStatus};
    use runtime::processes::task_client;
    use runtime::transport::{CmdVelTopic, TaskRequests, TaskStatusTopic};

    let robot = unique("rtt");
    let _stack = idle_stack(&robot, 1.0);
    let ports = Ports::new(&IpcRoot::resolve(None).unwrap(), &robot, "test-rtt").unwrap();
    let mut requests = ports.publisher::<TaskRequests>().unwrap();
    let ready = ports.notifier(runtime::transport::TASK_REQUEST_READY).unwrap();
    let statuses = ports.subscriber::<TaskStatusTopic>().unwrap();
    let commands = ports.subscriber::<CmdVelTopic>().unwrap();
    std::thread::sleep(Duration::from_millis(500));
    let now = runtime::platform::os::monotonic_ns;
    let count: usize = std::env::var("ASTRON_RTT_COUNT")
        .ok()
        .and_then(|text| text.parse().ok())
        .unwrap_or(100);
    let (mut accepted, mut stopped) = (Vec::new(), Vec::new());
    let goals = [[3.0, 2.6], [1.6, 1.5]];
    for index in 0..count {
        let goal = goals[index % 2];
        let request = TaskRequest {
            id: 1000 + index as u64,
            ..task_client::goto(goal[0], goal[1], None, 0.3, 0.2)
        };
        let _ = commands.drain(|_| {});
        let sent = now();
        requests.publish(request).unwrap();
        ready.notify().unwrap();
        let (mut got_accepted, mut got_stop) = (None, None);
        let until = Instant::now() + Duration::from_secs(5);
        while (got_accepted.is_none() || (index > 0 && got_stop.is_none())) && Instant::now() < until {
            statuses
                .drain(|status: &TaskStatus| {
                    if status.task_id == request.id && status.state == task_state::ACCEPTED {
                        got_accepted.get_or_insert(now() - sent);
                    }
                })
                .unwrap();
            commands
                .drain(|command: &CmdVel| {
                    if command.vx == 0.0 && command.wz == 0.0 {
                        got_stop.get_or_insert(now() - sent);
                    }
                })
                .unwrap();
            std::thread::sleep(Duration::from_micros(100));
        }
        accepted.push(got_accepted.expect("accepted within 5 s"));
        if index > 0 {
            stopped.push(got_stop.expect("a stop within 5 s"));
        }
        // Let it drive before the next request preempts it.
        let until = Instant::now() + Duration::from_secs(10);
        let mut driving = false;
        while !driving && Instant::now() < until {
            commands
                .drain(|command: &CmdVel| driving |= command.vx > 0.05)
                .unwrap();
            std::thread::sleep(Duration::from_millis(1));
        }
        assert!(driving, "the robot drives toward {goal:?}");
        // "Driving" was seen right after a control tick: a phase that walks through the
        // 50 ms period, so the next request arrives anywhere in it.
        std::thread::sleep(Duration::from_millis(400 + (index as u64 * 17) % 50));
    }
    let summary = |name: &str, values: &mut Vec<u64>| {
        values.sort_unstable();
        let at = |q: f64| values[((values.len() as f64 * q).ceil() as usize).clamp(1, values.len()) - 1];
        println!(
            "{name}: n {} p50 {:.2} ms p99 {:.2} ms max {:.2} ms",
            values.len(),
            at(0.5) as f64 * 1e-6,
            at(0.99) as f64 * 1e-6,
            values[values.len() - 1] as f64 * 1e-6
        );
    };
    summary("task/request → accepted", &mut accepted);
    summary("preempting task/request → cmd_vel stop", &mut stopped);
}

/// A flood of 1 000 requests in a second, all malformed (NaN), while a task runs: each is
/// refused with a reason and counted, and the running task is not disturbed. The flood does
/// not notify the desk's event (as a foreign publisher would not), so the desk takes it at its
/// 50 ms look, 50 requests at a time.
#[test]
fn a_request_flood_is_refused_and_counted_and_the_running_task_goes_on() {
    use perception_bridge::wire::{task_state, TaskRequest, TaskStatus};
    use runtime::processes::task_client;
    use runtime::transport::{TaskRequests, TaskStatusTopic};

    let robot = unique("flood");
    let mut stack = idle_stack(&robot, 1.0);
    let ports = Ports::new(&IpcRoot::resolve(None).unwrap(), &robot, "test-flood").unwrap();
    let mut requests = ports.publisher::<TaskRequests>().unwrap();
    let statuses = ports.subscriber::<TaskStatusTopic>().unwrap();
    let (mut running, running_lines) = task_in_background(&robot, &["goto", "1.6", "1.5", "--wait"]);
    wait_for_line(&running_lines, "active", Duration::from_secs(20));

    let mut refused = 0;
    let mut reasons = std::collections::BTreeSet::new();
    // The refusals of the flood's requests (ids from 10 000) that arrived, and their reasons.
    let take_refusals = |refused: &mut usize, reasons: &mut std::collections::BTreeSet<String>| {
        statuses
            .drain(|status: &TaskStatus| {
                if status.task_id >= 10_000 && status.state == task_state::REJECTED {
                    *refused += 1;
                    reasons.insert(status.reason.validated("reason").unwrap().to_string());
                }
            })
            .unwrap();
    };
    let started = Instant::now();
    for index in 0..1000u64 {
        let mut request = TaskRequest {
            id: 10_000 + index,
            ..task_client::goto(f64::NAN, 1.0, None, 0.3, 0.2)
        };
        request.goal[0] = f64::NAN;
        requests.publish(request).unwrap();
        take_refusals(&mut refused, &mut reasons);
        // 1 000 per second.
        let due = started + Duration::from_millis(index + 1);
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
    }
    let until = Instant::now() + Duration::from_secs(3);
    while refused < 1000 && Instant::now() < until {
        take_refusals(&mut refused, &mut reasons);
        std::thread::sleep(Duration::from_millis(5));
    }
    // A subscriber holds 8 samples between drains; the runtime answered every request, and
    // every answer this test saw is a refusal naming the field.
    assert!(refused > 0);
    assert!(
        reasons
            .iter()
            .all(|reason| reason.contains("malformed") && reason.contains("task.goal")),
        "{reasons:?}"
    );
    // The running task is not disturbed.
    wait_for_line(&running_lines, "succeeded", Duration::from_secs(60));
    assert!(wait_exit(&mut running, Duration::from_secs(5)).success());

    // Every refusal is counted (execution.json, written when the runtime stops).
    runtime::platform::os::terminate_process(stack.runtime.0.id());
    assert!(wait_exit(&mut stack.runtime, Duration::from_secs(10)).success());
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stack.report).unwrap()).unwrap();
    assert_eq!(report["tasks"]["malformed"], 1000, "{}", report["tasks"]);
    assert_eq!(report["tasks"]["rejected"], 1000);
    assert_eq!(report["tasks"]["succeeded"], 1);
    // The accepted task was taken as soon as the desk accepted it, between two ticks.
    assert_eq!(report["tasks"]["between_ticks"], 1, "{}", report["tasks"]);
}
