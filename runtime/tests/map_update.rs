//! The `map` topic at run time, through real processes: the runtime drives the tb3 sandbox
//! (an occupancy-grid scenario), a malformed map frame arrives and is refused and counted while
//! the task goes on, then `astron map publish` sends a map with a wall across the route the
//! robot follows; the runtime re-plans on it and still reaches the goal.
//!
//! Time limits are generous deadlines for a loaded CI machine, not performance claims.

mod stack;

use std::path::Path;
use std::process::Stdio;
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

use perception_bridge::wire::{Header, MapFrame};
use planner::occupancy::{load_map, OccupancyGrid, UNKNOWN};
use runtime::transport::{IpcRoot, MapTopic, Ports};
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

#[test]
fn a_map_published_mid_task_is_planned_on_and_a_malformed_one_is_counted_and_ignored() {
    let robot = unique("map");
    let dir = temp_dir("map");
    let scenario = fixture("grid-tb3-sandbox.json");
    let world = planner::scenario::load_scenario(&scenario).unwrap();
    // A wall across the middle of the sandbox, x ∈ [−0.1, 0.1] above y = 0.25: the robot's way
    // from (−2, −0.5) to (2, 0.5) crosses it (the plan on the new map costs more than the
    // first: the first route is gone), and the way left is between the lower pillars.
    let grid = load_map(&fixture("../maps/tb3_sandbox.yaml")).unwrap();
    write_nav2_map(&grid, &dir, "walled", |x, y| x.abs() <= 0.1 && y >= 0.25);

    let config = dir.join("runtime.toml");
    std::fs::write(
        &config,
        format!(
            "robot = {robot:?}\nscenario = {:?}\nexit_when_done = true\n",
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
    let first = lines_until(&lines, "step 0: movement", Duration::from_secs(120));
    let cost_of = |line: &str| -> f64 { line.split("best cost ").nth(1).unwrap().trim().parse().unwrap() };
    let first_cost = cost_of(
        first
            .iter()
            .find(|line| line.contains("(Start)"))
            .expect("the first plan's line"),
    );

    // A malformed frame: 10 × 10 cells but 99 of them.
    let root = IpcRoot::resolve(None).unwrap();
    let ports = Ports::new(&root, &robot, "map-test").unwrap();
    let mut publisher = ports.publisher::<MapTopic>().unwrap();
    let mut malformed = MapFrame::new_boxed();
    malformed.header = Header {
        stamp_ns: runtime::platform::os::monotonic_ns(),
        seq: 0,
    };
    malformed.resolution = 0.05;
    (malformed.width, malformed.height, malformed.count) = (10, 10, 99);
    publisher.publish_from(&malformed).unwrap();
    let refused = wait_for_line(
        &lines,
        "refused, keeping the last good map",
        Duration::from_secs(10),
    );
    assert!(refused.contains("map.count"), "{refused}");
    drop((publisher, ports));

    let (_mapper, _mapper_lines) = spawn_lines(
        {
            let mut command = astron();
            command
                .args(["map", "publish"])
                .arg(dir.join("walled.yaml"))
                .args(["--robot", &robot, "--rate", "2"]);
            command
        },
        false,
    );
    let adopted = lines_until(&lines, "after the map arrived", Duration::from_secs(60));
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
        .filter(|line| line.contains("runtime: plan "))
        .count();
    assert_eq!(plans_before_map, 0, "{adopted:#?}");

    let status = wait_exit(&mut runtime, Duration::from_secs(180));
    assert!(status.success(), "the task was not done: {status}");
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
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
