//! `astron demo [SCENARIO] [--out DIR]`: the whole stack in simulation, each part its own
//! process, under a supervisor.
//!
//! The supervisor
//! - removes stale iceoryx2 resources of dead nodes before anything starts (its own node does
//!   so when created), so a demo after a crash starts clean;
//! - writes the runtime's config (`DIR/runtime.toml`) and starts `astron sim-world`,
//!   `astron base-driver --sim`, `astron run` and `astron record DIR/run.mcap` as child
//!   processes of its own executable;
//! - reaps its children (`try_wait` every 50 ms — an unreaped child stays a zombie and its
//!   iceoryx2 node never shows as dead), restarts one that crashed (the base driver from the
//!   last pose it published, as a real base stays where it stopped), up to
//!   [`MAX_RESTARTS`] times each;
//! - stops every child on exit, on Ctrl-C or SIGTERM (SIGTERM, then SIGKILL after 2 s); a
//!   child also gets SIGTERM when the supervisor itself dies (`PR_SET_PDEATHSIG`);
//! - follows the robot's pose, and at the end writes `DIR/run.svg`: the map, the objects at
//!   the start, the executed trajectory and where each action ran;
//! - exits 0 when the runtime reports the task done.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use anyhow::Context as _;
use perception_bridge::wire::PoseFrame;
use planner::geometry::{Point, Shape};
use planner::world::World;

use crate::draw::{escape, object_fill, shape_element, Canvas};
use crate::platform::os;
use crate::transport::{Ports, Pose};

/// Restarts allowed per child before the demo gives up.
pub const MAX_RESTARTS: u32 = 5;

/// Command-line options of `astron demo`.
#[derive(Debug, clap::Args)]
pub struct DemoArgs {
    /// Scenario (default: the bundled café, `fixtures/scenarios/astron-exp2.json`).
    pub scenario: Option<PathBuf>,
    /// Output folder for `run.mcap`, `run.svg`, `execution.json`, `runtime.toml`.
    #[arg(long, default_value = "astron-demo")]
    pub out: PathBuf,
    /// Topic prefix (default: `demo-<pid>`, so demos and tests do not meet).
    #[arg(long)]
    pub robot: Option<String>,
    /// Give up after this many seconds.
    #[arg(long, default_value_t = 180.0)]
    pub timeout: f64,
    /// Make every action with this label fail in the simulated world (repeatable).
    #[arg(long = "fail-action", value_name = "LABEL")]
    pub fail_actions: Vec<String>,
    /// Seconds the simulated executive takes per action.
    #[arg(long, default_value_t = 1.0)]
    pub action_delay: f64,
    /// Simulated laser rate, Hz.
    #[arg(long, default_value_t = 20.0)]
    pub scan_hz: f64,
    /// Simulated person recognition rate, Hz.
    #[arg(long, default_value_t = 5.0)]
    pub persons_hz: f64,
    /// Do not start the recorder (no `run.mcap`), to measure what recording costs.
    #[arg(long)]
    pub no_record: bool,
}

/// The bundled café scenario.
pub fn default_scenario() -> PathBuf {
    let relative = Path::new("fixtures/scenarios/astron-exp2.json");
    if relative.exists() {
        relative.to_path_buf()
    } else {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(relative)
    }
}

#[derive(Debug)]
struct Supervised {
    name: &'static str,
    arguments: Vec<String>,
    child: Option<Child>,
    restarts: u32,
}

impl Supervised {
    fn start(&mut self, executable: &Path) -> anyhow::Result<()> {
        let mut command = Command::new(executable);
        command.args(&self.arguments).stdin(Stdio::null());
        os::terminate_with_parent(&mut command);
        let child = command
            .spawn()
            .with_context(|| format!("starting {}", self.name))?;
        eprintln!("demo: {} started (pid {})", self.name, child.id());
        self.child = Some(child);
        Ok(())
    }

    fn stop(&mut self) {
        let Some(mut child) = self.child.take() else {
            return;
        };
        os::terminate_process(child.id());
        let until = Instant::now() + Duration::from_secs(2);
        while Instant::now() < until {
            if let Ok(Some(_)) = child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = child.kill();
        let _ = child.wait();
    }
}

fn describe(status: ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt as _;
    match (status.code(), status.signal()) {
        (Some(code), _) => format!("exit code {code}"),
        (None, Some(signal)) => format!("signal {signal}"),
        _ => "unknown status".to_string(),
    }
}

/// Runs the demo; returns whether the task was done.
pub fn run(args: &DemoArgs) -> anyhow::Result<bool> {
    let scenario_path = args.scenario.clone().unwrap_or_else(default_scenario);
    let scenario_path = scenario_path
        .canonicalize()
        .with_context(|| format!("{}: scenario not found", scenario_path.display()))?;
    let world = planner::scenario::load_scenario(&scenario_path)?;
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let out = args.out.canonicalize()?;
    let robot = args
        .robot
        .clone()
        .unwrap_or_else(|| format!("demo-{}", std::process::id()));
    os::install_termination_handler();
    let ports = Ports::new(&robot, "astron-demo")?;
    if ports.dead_nodes_cleaned() > 0 {
        eprintln!(
            "demo: removed the resources of {} dead node(s)",
            ports.dead_nodes_cleaned()
        );
    }
    let poses = ports.subscriber::<Pose>()?;

    let config_path = out.join("runtime.toml");
    std::fs::write(
        &config_path,
        format!(
            "# Written by `astron demo`.\nrobot = {robot:?}\nscenario = {:?}\nexit_when_done = true\n",
            scenario_path.display().to_string()
        ),
    )?;
    let report_path = out.join("execution.json");
    let _ = std::fs::remove_file(&report_path);
    let executable = std::env::current_exe()?;
    let start = world.robot.pose;
    let mut sim_arguments = vec![
        "sim-world".to_string(),
        scenario_path.display().to_string(),
        "--robot".to_string(),
        robot.clone(),
        "--action-delay".to_string(),
        args.action_delay.to_string(),
        "--scan-hz".to_string(),
        args.scan_hz.to_string(),
        "--persons-hz".to_string(),
        args.persons_hz.to_string(),
    ];
    for label in &args.fail_actions {
        sim_arguments.extend(["--fail-action".to_string(), label.clone()]);
    }
    let base_arguments = |pose: [f64; 3]| {
        vec![
            "base-driver".to_string(),
            "--sim".to_string(),
            "--robot".to_string(),
            robot.clone(),
            format!("--initial-pose={},{},{}", pose[0], pose[1], pose[2]),
        ]
    };
    let mut children = vec![
        // First to start and, stopped in reverse order, last to stop: it sees everything.
        Supervised {
            name: "recorder",
            arguments: vec![
                "record".to_string(),
                out.join("run.mcap").display().to_string(),
                "--robot".to_string(),
                robot.clone(),
            ],
            child: None,
            restarts: 0,
        },
        Supervised {
            name: "sim-world",
            arguments: sim_arguments,
            child: None,
            restarts: 0,
        },
        Supervised {
            name: "base-driver",
            arguments: base_arguments([start.position.x, start.position.y, start.yaw]),
            child: None,
            restarts: 0,
        },
        Supervised {
            name: "runtime",
            arguments: vec![
                "run".to_string(),
                "--config".to_string(),
                config_path.display().to_string(),
                "--report".to_string(),
                report_path.display().to_string(),
            ],
            child: None,
            restarts: 0,
        },
    ];
    if args.no_record {
        children.retain(|child| child.name != "recorder");
    }
    for child in &mut children {
        child.start(&executable)?;
    }

    let started = Instant::now();
    let mut trajectory: Vec<[f64; 2]> = vec![[start.position.x, start.position.y]];
    let mut last_pose = PoseFrame {
        x: start.position.x,
        y: start.position.y,
        yaw: start.yaw,
        ..PoseFrame::default()
    };
    let mut done = false;
    let outcome: anyhow::Result<()> = loop {
        std::thread::sleep(Duration::from_millis(50));
        poses.drain(|pose| {
            if pose.validated().is_ok() {
                last_pose = *pose;
                let [x, y] = *trajectory.last().unwrap_or(&[f64::NAN, f64::NAN]);
                if (pose.x - x).hypot(pose.y - y) > 0.01 {
                    trajectory.push([pose.x, pose.y]);
                }
            }
        })?;
        if os::termination_requested() {
            break Err(anyhow::anyhow!("interrupted"));
        }
        if started.elapsed().as_secs_f64() > args.timeout {
            break Err(anyhow::anyhow!("the task was not done within {} s", args.timeout));
        }
        let mut failure = None;
        for child in &mut children {
            let Some(process) = child.child.as_mut() else {
                continue;
            };
            let Ok(Some(status)) = process.try_wait() else {
                continue;
            };
            child.child = None;
            if child.name == "runtime" && status.success() {
                done = true;
                continue;
            }
            eprintln!("demo: {} exited ({}); restarting", child.name, describe(status));
            if child.restarts == MAX_RESTARTS {
                failure = Some(anyhow::anyhow!(
                    "{} crashed {} times",
                    child.name,
                    MAX_RESTARTS + 1
                ));
                break;
            }
            child.restarts += 1;
            if child.name == "base-driver" {
                child.arguments = base_arguments([last_pose.x, last_pose.y, last_pose.yaw]);
            }
            if let Err(error) = child.start(&executable) {
                failure = Some(error);
                break;
            }
        }
        if let Some(error) = failure {
            break Err(error);
        }
        if done {
            break Ok(());
        }
    };
    for child in children.iter_mut().rev() {
        child.stop();
    }
    let executed = std::fs::read_to_string(&report_path).unwrap_or_default();
    let svg = render_run(&world, &trajectory, &executed);
    std::fs::write(out.join("run.svg"), svg)?;
    let recording = if args.no_record {
        String::new()
    } else {
        format!("{}, ", out.join("run.mcap").display())
    };
    eprintln!(
        "demo: wrote {}, {recording}and {}",
        out.join("run.svg").display(),
        report_path.display()
    );
    outcome?;
    Ok(done)
}

/// The map, the objects at the start, the executed trajectory and the executed steps.
pub fn render_run(world: &World, trajectory: &[[f64; 2]], execution_json: &str) -> String {
    let canvas = Canvas::of(world);
    let (width, height) = (canvas.width(), canvas.height());
    let mut svg = String::new();
    let _ = writeln!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{:.0}" viewBox="0 0 {width:.0} {:.0}" font-family="sans-serif" font-size="14">"#,
        height + 24.0,
        height + 24.0
    );
    let _ = writeln!(svg, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let map = Shape::Rect {
        length: world.map.max.x - world.map.min.x,
        width: world.map.max.y - world.map.min.y,
    };
    let centre = Point::new(
        0.5 * (world.map.min.x + world.map.max.x),
        0.5 * (world.map.min.y + world.map.max.y),
    );
    let _ = writeln!(
        svg,
        "{}",
        shape_element(
            &canvas,
            &map,
            centre,
            0.0,
            r##"fill="#fafafa" stroke="#222" stroke-width="3""##
        )
    );
    for wall in &world.walls {
        let (wall_shape, pose) = wall.as_rect();
        let _ = writeln!(
            svg,
            "{}",
            shape_element(&canvas, &wall_shape, pose.position, pose.yaw, r##"fill="#555""##)
        );
    }
    for (index, object) in world.objects.iter().enumerate() {
        if let Some(object_shape) = &object.shape {
            let style = format!(r##"fill="{}" stroke="#444""##, object_fill(world, index));
            let _ = writeln!(
                svg,
                "{}",
                shape_element(
                    &canvas,
                    object_shape,
                    object.pose.position,
                    object.pose.yaw,
                    &style
                )
            );
        }
    }
    if let Some(goal) = world.task.goal {
        let _ = writeln!(
            svg,
            r##"<circle cx="{:.1}" cy="{:.1}" r="8" fill="none" stroke="#1a9850" stroke-width="3"/>"##,
            canvas.x(goal.x),
            canvas.y(goal.y)
        );
    }
    let points: Vec<Point> = trajectory.iter().map(|p| Point::new(p[0], p[1])).collect();
    let _ = writeln!(
        svg,
        r##"<polyline points="{}" fill="none" stroke="#d73027" stroke-width="3"/>"##,
        canvas.polyline(&points)
    );
    let steps: Vec<String> = serde_json::from_str::<serde_json::Value>(execution_json)
        .ok()
        .and_then(|report| report.get("steps").cloned())
        .and_then(|steps| steps.as_array().cloned())
        .unwrap_or_default()
        .iter()
        .filter_map(|step| {
            let label = step.get("label")?.as_str()?;
            let outcome = step.get("outcome")?.as_str()?;
            let target = step.get("target").and_then(|t| t.as_str()).unwrap_or("");
            Some(format!("{label} {target} {outcome}").trim().replace("  ", " "))
        })
        .collect();
    let _ = writeln!(
        svg,
        r#"<text x="6" y="{:.0}">{} · executed: {}</text>"#,
        height + 18.0,
        escape(&world.name),
        escape(&steps.join(" → "))
    );
    svg.push_str("</svg>\n");
    svg
}
