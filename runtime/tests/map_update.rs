//! The `map` topic at run time, through real processes: the runtime drives the tb3 sandbox
//! (an occupancy-grid scenario), a malformed map frame arrives and is refused and counted while
//! the task goes on, then `astron map publish` sends a map with a wall across the route the
//! robot follows; the runtime re-plans on it and still reaches the goal. Meanwhile this process
//! listens to `runtime/plan`: the path starts where the robot is, ends at the goal, and after
//! the re-plan goes round the wall.
//!
//! Time limits are generous deadlines for a loaded CI machine, not performance claims.

mod stack;

use std::path::Path;
use std::process::Stdio;
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use perception_bridge::wire::{Header, MapFrame, PlanPath, PoseFrame};
use planner::occupancy::{load_map, OccupancyGrid, UNKNOWN};
use runtime::transport::{IpcRoot, MapTopic, PlanTopic, Ports, Pose};
use stack::{astron, fixture, spawn_lines, temp_dir, unique, wait_exit, wait_for_line, Process};

/// Writes `grid` as a nav2 trinary map (`NAME.yaml` and `NAME.pgm` in `dir`), with the cells
/// whose centre `blocked` holds made occupied.
fn write_nav2_map(grid: &OccupancyGrid, dir: &Path, name: &str, blocked: impl Fn(f64, f64) -> bool) {
    let (width, height) = (grid.width(), grid.height());
    let [origin_x, origin_y, origin_yaw] = grid.origin();
    assert_eq!(origin_yaw, 0.0, "the test map is not rotated");
    let resolution = grid.resolution();
    let mut image = format!("P5\n{width} {height}\n255\n").into_bytes();
    // PGM rows go from the top; grid rows from the bottom.
    for image_row in 0..height {
        let row = height - 1 - image_row;
        for column in 0..width {
            let x = origin_x + (column as f64 + 0.5) * resolution;
            let y = origin_y + (row as f64 + 0.5) * resolution;
            let value = grid.cells()[row * width + column];
            image.push(if blocked(x, y) || value >= 50 {
                0
            } else if value == UNKNOWN {
                205
            } else {
                254
            });
        }
    }
    std::fs::write(dir.join(format!("{name}.pgm")), image).unwrap();
    std::fs::write(
        dir.join(format!("{name}.yaml")),
        format!(
            "image: {name}.pgm\nresolution: {resolution}\norigin: [{origin_x}, {origin_y}, 0.0]\n\
             negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
        ),
    )
    .unwrap();
}

/// The first line with `needle` within `timeout`, and every line before it.
fn lines_until(lines: &Receiver<String>, needle: &str, timeout: Duration) -> Vec<String> {
    let until = Instant::now() + timeout;
    let mut seen = Vec::new();
    while let Some(left) = until.checked_duration_since(Instant::now()) {
        match lines.recv_timeout(left) {
            Ok(line) => {
                let found = line.contains(needle);
                seen.push(line);
                if found {
                    return seen;
                }
            }
            Err(_) => break,
        }
    }
    panic!("no line with {needle:?} within {timeout:?}; saw {seen:#?}");
}

/// The tb3 sandbox stack on `robot`: simulated world, base driver, and the runtime with the
/// scenario's task (exit when done), its report in `dir`.
struct Stack {
    _world: Process,
    _base: Process,
    runtime: Process,
    lines: Receiver<String>,
    report: std::path::PathBuf,
}

fn sandbox_stack(robot: &str, dir: &Path) -> Stack {
    let scenario = fixture("grid-tb3-sandbox.json");
    let config = dir.join("runtime.toml");
    std::fs::write(
        &config,
        format!(
            "robot = {robot:?}\nscenario = {:?}\nexit_when_done = true\n",
            scenario.display().to_string()
        ),
    )
    .unwrap();
    let (_world, _world_lines) = stack::sim_world(&scenario, robot, &[]);
    let _base = stack::sim_base_driver(&scenario, robot);
    let report = dir.join("execution.json");
    let (runtime, lines) = stack::runtime(&config, Some(&report));
    Stack {
        _world,
        _base,
        runtime,
        lines,
        report,
    }
}

/// Publishes `frame` on `robot`'s `map` topic from this process.
fn publish_frame(robot: &str, frame: &MapFrame) {
    let root = IpcRoot::resolve(None).unwrap();
    let ports = Ports::new(&root, robot, "map-test").unwrap();
    let mut publisher = ports.publisher::<MapTopic>().unwrap();
    publisher.publish_from(frame).unwrap();
    // The runtime's receiver looks every 5 ms; the sample lives as long as the publisher.
    std::thread::sleep(Duration::from_millis(200));
}

/// `astron map publish DIR/NAME.yaml` for `robot`, twice a second.
fn map_publisher(robot: &str, dir: &Path, name: &str) -> Process {
    let (process, _lines) = spawn_lines(
        {
            let mut command = astron();
            command
                .args(["map", "publish"])
                .arg(dir.join(format!("{name}.yaml")))
                .args(["--robot", robot, "--rate", "2"]);
            command
        },
        false,
    );
    process
}

/// A `runtime/plan` frame as received: when, the frame, and the robot's newest pose then.
struct ReceivedPlan {
    at: Instant,
    plan: Box<PlanPath>,
    robot: [f64; 2],
}

/// Listens to `robot`'s `runtime/plan` (with `localization/pose` for where the robot is) on its
/// own thread until `stop`; every frame, in order.
fn listen_to_plans(robot: &str, stop: Arc<AtomicBool>) -> std::thread::JoinHandle<Vec<ReceivedPlan>> {
    let robot = robot.to_string();
    std::thread::spawn(move || {
        let root = IpcRoot::resolve(None).unwrap();
        let ports = Ports::new(&root, &robot, "plan-listener").unwrap();
        let plans = ports.subscriber::<PlanTopic>().unwrap();
        let poses = ports.subscriber::<Pose>().unwrap();
        let mut pose = PoseFrame::default();
        let mut received = Vec::new();
        while !stop.load(Ordering::SeqCst) {
            poses.latest(&mut pose).unwrap();
            plans
                .drain(|plan| {
                    received.push(ReceivedPlan {
                        at: Instant::now(),
                        plan: Box::new(*plan),
                        robot: [pose.x, pose.y],
                    })
                })
                .unwrap();
            std::thread::sleep(Duration::from_millis(5));
        }
        received
    })
}

/// True when the polyline `points` passes through the wall of the walled map (sampled every
/// centimetre).
fn crosses_wall(points: &[[f64; 2]], wall: impl Fn(f64, f64) -> bool) -> bool {
    points.windows(2).any(|w| {
        let steps = ((w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]) / 0.01)
            .ceil()
            .max(1.0) as usize;
        (0..=steps).any(|s| {
            let t = s as f64 / steps as f64;
            wall(
                w[0][0] + t * (w[1][0] - w[0][0]),
                w[0][1] + t * (w[1][1] - w[0][1]),
            )
        })
    })
}

/// The cost in a `runtime: plan N (REASON) in T ms, best cost C` line.
fn cost_of(line: &str) -> f64 {
    line.split("best cost ").nth(1).unwrap().trim().parse().unwrap()
}

/// The run report the runtime wrote when it stopped.
fn report_of(stack: &Stack) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(&stack.report).unwrap()).unwrap()
}

#[test]
fn a_map_published_mid_task_is_planned_on_and_a_malformed_one_is_counted_and_ignored() {
    let robot = unique("map");
    let dir = temp_dir("map");
    // A wall across the middle of the sandbox, x ∈ [−0.1, 0.1] above y = 0.25: the robot's way
    // from (−2, −0.5) to (2, 0.5) crosses it (the plan on the new map costs more than the
    // first: the first route is gone), and the way left is between the lower pillars.
    let grid = load_map(&fixture("../maps/tb3_sandbox.yaml")).unwrap();
    let wall = |x: f64, y: f64| x.abs() <= 0.1 && y >= 0.25;
    write_nav2_map(&grid, &dir, "walled", wall);
    let stop = Arc::new(AtomicBool::new(false));
    let listener = listen_to_plans(&robot, stop.clone());
    let mut stack = sandbox_stack(&robot, &dir);
    let first = lines_until(&stack.lines, "step 0: movement", Duration::from_secs(120));
    let first_cost = cost_of(
        first
            .iter()
            .find(|line| line.contains("(Start)"))
            .expect("the first plan's line"),
    );

    // A malformed frame: 10 × 10 cells but 99 of them.
    let mut malformed = MapFrame::new_boxed();
    malformed.header = Header {
        stamp_ns: runtime::platform::os::monotonic_ns(),
        seq: 0,
    };
    malformed.resolution = 0.05;
    (malformed.width, malformed.height, malformed.count) = (10, 10, 99);
    publish_frame(&robot, &malformed);
    let refused = wait_for_line(
        &stack.lines,
        "refused, keeping the last good map",
        Duration::from_secs(10),
    );
    assert!(refused.contains("map.count"), "{refused}");

    let map_sent = Instant::now();
    let _mapper = map_publisher(&robot, &dir, "walled");
    let adopted = lines_until(&stack.lines, "after the map arrived", Duration::from_secs(60));
    let replanned = Instant::now();
    assert!(
        adopted
            .iter()
            .any(|line| line.contains("map 1 adopted: 384 × 384 cells")),
        "{adopted:#?}"
    );
    let replan = adopted
        .iter()
        .find(|line| line.contains("(MapChanged)"))
        .expect("a re-plan on the new map");
    // An added wall can only lengthen the way: a dearer plan means the first route is closed.
    assert!(cost_of(replan) > first_cost + 0.05, "{replan} after {first_cost}");
    // Nothing re-planned between the refused frame and the good map.
    let plans_before_map = adopted
        .iter()
        .take_while(|line| !line.contains("adopted: 384"))
        .filter(|line| stack::log_message(line, "runtime").is_some_and(|m| m.starts_with("plan ")))
        .count();
    assert_eq!(plans_before_map, 0, "{adopted:#?}");

    let status = wait_exit(&mut stack.runtime, Duration::from_secs(180));
    assert!(status.success(), "the task was not done: {status}");
    stop.store(true, Ordering::SeqCst);
    let plans = listener.join().unwrap();
    let paths: Vec<&ReceivedPlan> = plans.iter().filter(|p| p.plan.count > 0).collect();
    assert!(
        paths.len() >= 3,
        "{} of {} plan frames have a path",
        paths.len(),
        plans.len()
    );
    for received in &paths {
        let plan = &received.plan;
        let points = plan.validated().unwrap();
        // The scenario's own task (0), one movement; from the robot to the goal (2, 0.5),
        // within the goal tolerance 0.3 m.
        assert_eq!((plan.task_id, plan.step_index), (0, 0));
        let (first, last) = (points[0], points[points.len() - 1]);
        let from_robot = (first[0] - received.robot[0]).hypot(first[1] - received.robot[1]);
        assert!(
            from_robot < 0.2,
            "starts {from_robot} m from the robot: {first:?}"
        );
        assert!(
            (last[0] - 2.0).hypot(last[1] - 0.5) <= 0.3 + 1e-9,
            "ends at {last:?}"
        );
    }
    let before: Vec<_> = paths.iter().filter(|p| p.at < map_sent).collect();
    let after: Vec<_> = paths.iter().filter(|p| p.at > replanned).collect();
    assert!(
        !before.is_empty() && !after.is_empty(),
        "{} before, {} after",
        before.len(),
        after.len()
    );
    // The first route crossed where the wall now stands; the re-planned one goes round it.
    let first_route = before[before.len() - 1].plan.validated().unwrap();
    assert!(crosses_wall(first_route, wall), "{first_route:?}");
    for received in &after {
        let route = received.plan.validated().unwrap();
        assert!(!crosses_wall(route, wall), "{route:?}");
    }
    // Done: the last frame has no path.
    assert_eq!(plans.last().map(|p| p.plan.count), Some(0));
    let report = report_of(&stack);
    assert_eq!(report["done"], true);
    let map = &report["map"];
    assert_eq!(map["refused"], 1, "{map}");
    // The publisher repeats its map twice a second; the repeats are not new maps.
    assert_eq!(map["adopted"], 1, "{map}");
    assert_eq!(map["to_plan_ms"].as_array().unwrap().len(), 1, "{map}");
    let final_pose = report["final_pose"].as_array().unwrap();
    let (x, y) = (final_pose[0].as_f64().unwrap(), final_pose[1].as_f64().unwrap());
    assert!((x - 2.0).hypot(y - 0.5) < 0.4, "ended at ({x}, {y})");
}

#[test]
fn a_map_that_walls_the_goal_in_ends_the_task_failed_with_the_reason() {
    let robot = unique("mapgoal");
    let dir = temp_dir("mapgoal");
    // A closed box of 0.1 m walls round the goal (2, 0.5), 0.8 m a side: no way in, and no free
    // place within the 0.3 m tolerance that joins the robot's part of the map.
    let grid = load_map(&fixture("../maps/tb3_sandbox.yaml")).unwrap();
    write_nav2_map(&grid, &dir, "boxed", |x, y| {
        let (dx, dy) = ((x - 2.0).abs(), (y - 0.5).abs());
        dx.max(dy) <= 0.4 && dx.max(dy) >= 0.3
    });
    let mut stack = sandbox_stack(&robot, &dir);
    wait_for_line(&stack.lines, "step 0: movement", Duration::from_secs(120));
    let _mapper = map_publisher(&robot, &dir, "boxed");
    let failed = wait_for_line(
        &stack.lines,
        "task failed after the map update",
        Duration::from_secs(60),
    );
    assert!(failed.contains("no strategy reaches the goal"), "{failed}");
    let status = wait_exit(&mut stack.runtime, Duration::from_secs(60));
    assert_eq!(status.code(), Some(2), "a failed task exits 2");
    let report = report_of(&stack);
    assert_eq!(report["done"], false);
    assert_eq!(report["map"]["adopted"], 1);
    assert_eq!(report["tasks"]["failed"], 1, "{}", report["tasks"]);
}

/// p50 / p99 / max of `values`, as the BENCHMARKS.md rows give them.
fn quantiles(values: &mut [f64]) -> (f64, f64, f64) {
    values.sort_by(f64::total_cmp);
    let at = |q: f64| values[((values.len() - 1) as f64 * q).round() as usize];
    (at(0.5), at(0.99), values[values.len() - 1])
}

/// The depot stack (`grid-depot.json`: 604 × 307 cells) driving its 29 m task for `seconds`,
/// with a new map every second when `maps`, the two depot variants alternating; stopped with
/// SIGTERM so the runtime writes its report. Returns the runtime's log and its report.
fn depot_run(maps: bool, seconds: u64) -> (Vec<String>, serde_json::Value) {
    let robot = unique("mapbench");
    let dir = temp_dir("mapbench");
    let grid = load_map(&fixture("../maps/depot.yaml")).unwrap();
    write_nav2_map(&grid, &dir, "depot", |_, _| false);
    // A 0.5 m box in the hall, off the robot's way round the racks: a new map, a new plan.
    write_nav2_map(&grid, &dir, "depot-box", |x, y| {
        (x - 15.0).abs() < 0.25 && (y - 12.0).abs() < 0.25
    });
    let frames = ["depot", "depot-box"]
        .map(|name| runtime::processes::map_publisher::frame_of(&dir.join(format!("{name}.yaml"))).unwrap());
    let scenario = fixture("grid-depot.json");
    let world = planner::scenario::load_scenario(&scenario).unwrap();
    let config = dir.join("runtime.toml");
    std::fs::write(
        &config,
        format!(
            "robot = {robot:?}\nscenario = {:?}\n",
            scenario.display().to_string()
        ),
    )
    .unwrap();
    let (_world, _world_lines) = spawn_lines(
        {
            let mut command = astron();
            command.arg("sim-world").arg(&scenario).args(["--robot", &robot]);
            command
        },
        false,
    );
    let pose = world.robot.pose;
    let _base = Process(
        astron()
            .args(["base-driver", "--sim", "--robot", &robot])
            .arg(format!(
                "--initial-pose={},{},{}",
                pose.position.x, pose.position.y, pose.yaw
            ))
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let report = dir.join("execution.json");
    let (mut runtime, lines) = spawn_lines(
        {
            let mut command = astron();
            command
                .arg("run")
                .arg("--config")
                .arg(&config)
                .arg("--report")
                .arg(&report);
            command
        },
        false,
    );
    let mut log = lines_until(&lines, "step 0: movement", Duration::from_secs(120));
    let root = IpcRoot::resolve(None).unwrap();
    let ports = Ports::new(&root, &robot, "map-bench").unwrap();
    let mut publisher = ports.publisher::<MapTopic>().unwrap();
    let until = Instant::now() + Duration::from_secs(seconds);
    let mut index = 0;
    while Instant::now() < until {
        if maps {
            let mut frame = frames[index % 2].clone();
            frame.header.stamp_ns = runtime::platform::os::monotonic_ns();
            publisher.publish_from(&frame).unwrap();
            index += 1;
        }
        std::thread::sleep(Duration::from_secs(1));
        log.extend(lines.try_iter());
    }
    let pid = runtime.0.id().to_string();
    assert!(std::process::Command::new("kill")
        .args(["-TERM", &pid])
        .status()
        .unwrap()
        .success());
    wait_exit(&mut runtime, Duration::from_secs(30));
    log.extend(lines.try_iter());
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    (log, report)
}

/// The loop's control-tick histogram in the runtime's last line: p50 / p99 / max, µs.
fn control_ticks(log: &[String]) -> String {
    let last = log
        .iter()
        .rev()
        .find(|line| stack::log_message(line, "runtime").is_some_and(|m| m.starts_with("stopping")))
        .unwrap();
    last.split("exec control ")
        .nth(1)
        .unwrap()
        .split(" planning")
        .next()
        .unwrap()
        .to_string()
}

#[test]
#[ignore = "a measurement for BENCHMARKS.md, ~1 min: ASTRON_MAP_UPDATES=N (default 20)"]
fn map_update_to_plan_and_loop_ticks_measured() {
    let updates: u64 = std::env::var("ASTRON_MAP_UPDATES").map_or(20, |n| n.parse().unwrap());
    let (log, report) = depot_run(true, updates);
    let mut to_plan: Vec<f64> = report["map"]["to_plan_ms"]
        .as_array()
        .unwrap()
        .iter()
        .map(|ms| ms.as_f64().unwrap())
        .collect();
    let mut convert: Vec<f64> = log
        .iter()
        .filter_map(|line| {
            line.split(" cells at ")
                .nth(1)?
                .split(" (")
                .nth(1)?
                .split(" ms")
                .next()?
                .parse()
                .ok()
        })
        .collect();
    let mut planning: Vec<f64> = log
        .iter()
        .filter_map(|line| {
            line.split("(MapChanged) in ")
                .nth(1)?
                .split(" ms")
                .next()?
                .parse()
                .ok()
        })
        .collect();
    assert!(!to_plan.is_empty(), "{:?}", report["map"]);
    let (baseline_log, _) = depot_run(false, updates);
    println!("map frames: {}", report["map"]);
    for (name, values) in [
        ("frame received → plan adopted", &mut to_plan),
        ("frame validated and converted (map thread)", &mut convert),
        ("re-plan on the new map (worker)", &mut planning),
    ] {
        let (p50, p99, max) = quantiles(values);
        println!(
            "{name}: n {} p50 {p50:.1} ms p99 {p99:.1} ms max {max:.1} ms",
            values.len()
        );
    }
    println!(
        "control ticks with map updates: {} µs p50/p99/max",
        control_ticks(&log)
    );
    println!(
        "control ticks without: {} µs p50/p99/max",
        control_ticks(&baseline_log)
    );
}
