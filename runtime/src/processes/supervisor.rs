//! `astron demo [SCENARIO] [--out DIR]`: the whole stack in simulation, each part its own
//! process, under a supervisor.
//!
//! The supervisor
//! - holds the robot's `demo` role and refuses to start while any role its children take
//!   (runtime, base driver, simulated world, recorder) is held by a live process: two stacks
//!   under one robot name would drive one base and mix their recordings;
//! - removes stale iceoryx2 resources of dead nodes before anything starts (its own node does
//!   so when created), so a demo after a crash starts clean;
//! - passes its IPC root to every child (`--ipc-root`), so they all meet under it;
//! - writes the runtime's config (`DIR/runtime.toml`) and starts `astron sim-world`,
//!   `astron base-driver --sim`, `astron run` and `astron record DIR/run.mcap --overwrite` as
//!   child processes of its own executable (a restarted recorder goes on in `DIR/run.1.mcap`,
//!   …, without `--overwrite`);
//! - reaps its children (`try_wait` every 50 ms — an unreaped child stays a zombie and its
//!   iceoryx2 node never shows as dead), restarts one that crashed (the base driver from the
//!   last pose it published, as a real base stays where it stopped), up to
//!   [`MAX_RESTARTS`] times each;
//! - stops every child on exit, on Ctrl-C or SIGTERM (SIGTERM, then SIGKILL after 2 s); a
//!   child also gets SIGTERM when the supervisor itself dies (`PR_SET_PDEATHSIG`);
//! - gives the runtime the scenario's task through `task/request`, as an operator would with
//!   `astron task` (the runtime itself starts idle), and follows it on `task/status`; sends it
//!   again when nothing is heard of it for [`task_client::ANSWER_TIMEOUT`] (the runtime was not
//!   listening yet, or crashed and was restarted idle);
//! - follows the robot's pose and the semantic map, and at the end writes `DIR/run.svg`: the
//!   map, the objects as the robot last perceived them against the start, the executed
//!   trajectory and where each step ended;
//! - exits 0 when the task succeeded, 2 when it ended otherwise (rejected, failed: the
//!   runtime's progress check) or the demo's timeout passed.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use planner::scenario::ScenarioError;

use crate::bundled;
use crate::onboard::tasks;
use crate::platform::os;
use crate::poses;
use crate::processes::task_client::{self, TaskClient, TaskClientError};
use crate::transport::{roles, IpcError, IpcRoot, Ports, Pose, Role};

/// The exit code of `astron run` (and of `astron` generally) for a task not done.
pub const TASK_NOT_DONE: i32 = 2;

/// Restarts allowed per child before the demo gives up.
pub const MAX_RESTARTS: u32 = 5;

/// How the demo runs (`astron demo`'s options).
#[derive(Debug, Clone, PartialEq)]
pub struct DemoOptions {
    /// Scenario (`None`: the bundled café, [`bundled::CAFE_SCENARIO`], written to
    /// `out/scenario.json`).
    pub scenario: Option<PathBuf>,
    /// Output folder for `run.mcap`, `run.svg`, `execution.json`, `runtime.toml`.
    pub out: PathBuf,
    /// Topic prefix (`None`: `demo-<pid>`, so demos and tests do not meet).
    pub robot: Option<String>,
    /// Give up after this many seconds.
    pub timeout: f64,
    /// Every action with one of these labels fails in the simulated world.
    pub fail_actions: Vec<String>,
    /// Seconds the simulated executive takes per action.
    pub action_delay: f64,
    /// Simulated laser rate, Hz.
    pub scan_hz: f64,
    /// Simulated person recognition rate, Hz.
    pub persons_hz: f64,
    /// The laser's pose on the base, `[x, y, yaw]` (the config's `frames.laser_mount`; the
    /// simulated laser's).
    pub laser_mount: [f64; 3],
    /// The camera's pose on the base (`frames.camera_mount`; the simulated camera's).
    pub camera_mount: [f64; 3],
    /// Start the recorder (`run.mcap`).
    pub record: bool,
    /// Start the ROS 2 bridge listening on this Zenoh endpoint, mirroring the simulated
    /// robot's scan, odometry, pose, commands and plan to ROS 2 (zenoh-bridge-ros2dds keys).
    pub ros2: Option<String>,
    /// Serve a Foxglove live view on this address from the runtime's process
    /// ([`crate::foxglove::live`]).
    pub foxglove: Option<std::net::SocketAddr>,
}

/// Why the demo did not run to its end.
#[derive(Debug, thiserror::Error)]
pub enum DemoError {
    /// The scenario file does not exist.
    #[error("{}: scenario not found", path.display())]
    ScenarioNotFound {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The scenario was refused.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// A file or folder of the output could not be written.
    #[error("writing {}", path.display())]
    Output {
        /// The file or folder.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The executable could not be found to start the children.
    #[error("finding the astron executable")]
    Executable(#[source] std::io::Error),
    /// iceoryx2 failed.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// A child process could not be started.
    #[error("starting {name}")]
    Start {
        /// The child.
        name: &'static str,
        /// Why.
        source: std::io::Error,
    },
    /// A child crashed more often than [`MAX_RESTARTS`] allows.
    #[error("{name} crashed {times} times")]
    Crashed {
        /// The child.
        name: &'static str,
        /// How often.
        times: u32,
    },
    /// SIGINT or SIGTERM.
    #[error("interrupted")]
    Interrupted,
    /// The scenario has no task a request can carry.
    #[error("{}: task: the demo needs a task (a goal, a goal scene of at most 8 facts, or at most 8 people to approach)", .0.display())]
    NoTask(PathBuf),
    /// The task could not be sent or followed.
    #[error(transparent)]
    Task(#[from] TaskClientError),
}

fn output_error(path: &Path) -> impl FnOnce(std::io::Error) -> DemoError + '_ {
    move |source| DemoError::Output {
        path: path.to_owned(),
        source,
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
    /// Starts the child under the IPC root `ipc` (explicitly: a child must not work it out
    /// again from an environment that might differ).
    fn start(&mut self, executable: &Path, ipc: &Path) -> Result<(), DemoError> {
        let mut command = Command::new(executable);
        command
            .args(&self.arguments)
            .arg("--ipc-root")
            .arg(ipc)
            .stdin(Stdio::null());
        os::terminate_with_parent(&mut command);
        let child = command.spawn().map_err(|source| DemoError::Start {
            name: self.name,
            source,
        })?;
        tracing::info!("{} started (pid {})", self.name, child.id());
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

/// Runs the demo under the IPC root `ipc`; returns whether the task was done.
pub fn run(args: &DemoOptions, ipc: &IpcRoot) -> Result<bool, DemoError> {
    std::fs::create_dir_all(&args.out).map_err(output_error(&args.out))?;
    let out = args.out.canonicalize().map_err(output_error(&args.out))?;
    let scenario_path = match &args.scenario {
        Some(path) => path.clone(),
        None => {
            // Written out, so the children and a reader of the output folder see what ran.
            let path = out.join("scenario.json");
            std::fs::write(&path, bundled::CAFE_SCENARIO).map_err(output_error(&path))?;
            path
        }
    };
    let scenario_path = scenario_path
        .canonicalize()
        .map_err(|source| DemoError::ScenarioNotFound {
            path: scenario_path.clone(),
            source,
        })?;
    let world = planner::scenario::load_scenario(&scenario_path)?;
    let request = tasks::request_for(&world).ok_or_else(|| DemoError::NoTask(scenario_path.clone()))?;
    let robot = args
        .robot
        .clone()
        .unwrap_or_else(|| format!("demo-{}", std::process::id()));
    let _span = tracing::info_span!("demo", robot = %robot).entered();
    os::install_termination_handler();
    let ports = Ports::for_role(ipc, &robot, Role::Demo)?;
    // A child refused its role would only crash and be restarted until the demo gives up.
    let mut child_roles = vec![Role::SimWorld, Role::BaseDriver, Role::Runtime];
    if args.record {
        child_roles.push(Role::Recorder);
    }
    if args.ros2.is_some() {
        child_roles.push(Role::Bridge);
    }
    for role in child_roles {
        roles::probe(ipc, &robot, role)?;
    }
    if ports.dead_nodes_cleaned() > 0 {
        tracing::info!(
            "removed the resources of {} dead node(s)",
            ports.dead_nodes_cleaned()
        );
    }
    let poses = ports.subscriber::<Pose>()?;
    let objects = ports.subscriber::<crate::transport::Objects>()?;

    let config_path = out.join("runtime.toml");
    std::fs::write(
        &config_path,
        format!(
            "# Written by `astron demo`: the task comes on task/request.\nrobot = {robot:?}\n\
             scenario = {:?}\n\n[task]\nfrom_scenario = false\n\n\
             [frames]\nlaser_mount = {:?}\ncamera_mount = {:?}\n",
            scenario_path.display().to_string(),
            args.laser_mount,
            args.camera_mount,
        ),
    )
    .map_err(output_error(&config_path))?;
    let report_path = out.join("execution.json");
    let _ = std::fs::remove_file(&report_path);
    let executable = std::env::current_exe().map_err(DemoError::Executable)?;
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
        format!("--laser-mount={}", mount_flag(args.laser_mount)),
        format!("--camera-mount={}", mount_flag(args.camera_mount)),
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
                // The recording's metadata names the config's frames and mountings.
                "--config".to_string(),
                config_path.display().to_string(),
                // The demo owns its output folder; a restarted recorder must not truncate what
                // its predecessor wrote, so the restart below drops this and goes on in
                // run.1.mcap, run.2.mcap, ….
                "--overwrite".to_string(),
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
    if !args.record {
        children.retain(|child| child.name != "recorder");
    }
    if let Some(addr) = args.foxglove {
        // The view runs in the runtime's process, where the approach field is (`/field`).
        if let Some(runtime) = children.iter_mut().find(|child| child.name == "runtime") {
            runtime
                .arguments
                .extend(["--foxglove".to_string(), addr.to_string()]);
        }
    }
    if let Some(endpoint) = &args.ros2 {
        let bridge_path = out.join("bridge.toml");
        std::fs::write(&bridge_path, demo_bridge_config(&robot, endpoint))
            .map_err(output_error(&bridge_path))?;
        children.push(Supervised {
            name: "bridge",
            arguments: vec![
                "bridge".to_string(),
                "--config".to_string(),
                bridge_path.display().to_string(),
            ],
            child: None,
            restarts: 0,
        });
    }
    for child in &mut children {
        child.start(&executable, ipc.path())?;
    }

    let mut client = TaskClient::new(ipc, &robot)?;
    // The task as sent: its id, and when anything was last heard of it.
    let mut sent: Option<(u64, Instant)> = None;
    let mut last_state = None;
    let started = Instant::now();
    let mut trajectory: Vec<[f64; 2]> = vec![[start.position.x, start.position.y]];
    let mut last_pose = poses::frame(poses::pose2(&start), 0);
    // The semantic map's latest frame, for run.svg's end state.
    let mut latest_objects = Box::<perception_bridge::wire::ObjectsFrame>::default();
    let mut perceived: Option<Box<perception_bridge::wire::ObjectsFrame>> = None;
    let mut done = false;
    let outcome: Result<(), DemoError> = loop {
        std::thread::sleep(Duration::from_millis(50));
        let drained = poses.drain(|pose| {
            if pose.validated().is_ok() {
                last_pose = *pose;
                let [x, y] = *trajectory.last().unwrap_or(&[f64::NAN, f64::NAN]);
                if (pose.x - x).hypot(pose.y - y) > 0.01 {
                    trajectory.push([pose.x, pose.y]);
                }
            }
        });
        if let Err(error) = drained {
            break Err(error.into());
        }
        match objects.latest(&mut latest_objects) {
            Ok(0) => {}
            Ok(_) if latest_objects.validated().is_ok() => perceived = Some(latest_objects.clone()),
            Ok(_) => {}
            Err(error) => break Err(error.into()),
        }
        if os::termination_requested() {
            break Err(DemoError::Interrupted);
        }
        if started.elapsed().as_secs_f64() > args.timeout {
            // Not done in time is an outcome (exit 2), like a task that failed.
            tracing::warn!("the task was not done within {} s", args.timeout);
            break Ok(());
        }
        // Until the runtime answers, the request goes again every half second (a runtime not
        // yet subscribed never sees it); after that, silence means the runtime is gone.
        let patience = if last_state.is_none() {
            Duration::from_millis(500)
        } else {
            task_client::ANSWER_TIMEOUT
        };
        match sent {
            Some((id, heard)) if heard.elapsed() <= patience => {
                let mut latest = heard;
                let finished = client.poll(id, |status| {
                    latest = Instant::now();
                    if last_state != Some(status.state) {
                        last_state = Some(status.state);
                        tracing::info!("{}", task_client::describe(status));
                    }
                });
                match finished {
                    Err(error) => break Err(error.into()),
                    Ok(Some(status)) => {
                        done = status.state == perception_bridge::wire::task_state::SUCCEEDED;
                        break Ok(());
                    }
                    Ok(None) => sent = Some((id, latest)),
                }
            }
            _ => {
                if sent.is_some() && last_state.is_some() {
                    tracing::warn!("nothing heard of the task; sending it again");
                }
                last_state = None;
                match client.send(request) {
                    Ok(id) => sent = Some((id, Instant::now())),
                    Err(error) => break Err(error.into()),
                }
            }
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
            // The runtime does not exit on its own (no `exit_when_done`): any exit is a crash.
            tracing::warn!("{} exited ({}); restarting", child.name, describe(status));
            if child.restarts == MAX_RESTARTS {
                failure = Some(DemoError::Crashed {
                    name: child.name,
                    times: MAX_RESTARTS + 1,
                });
                break;
            }
            child.restarts += 1;
            if child.name == "base-driver" {
                child.arguments = base_arguments([last_pose.x, last_pose.y, last_pose.yaw]);
            }
            if child.name == "recorder" {
                child.arguments.retain(|argument| argument != "--overwrite");
            }
            if let Err(error) = child.start(&executable, ipc.path()) {
                failure = Some(error);
                break;
            }
        }
        if let Some(error) = failure {
            break Err(error);
        }
    };
    for child in children.iter_mut().rev() {
        child.stop();
    }
    let executed = std::fs::read_to_string(&report_path).unwrap_or_default();
    // The world as the robot last perceived it: removed, moved and held objects drawn so.
    let end = perceived.and_then(|frame| {
        perception_bridge::convert::world_with_objects(&world, &frame.objects[..frame.count as usize]).ok()
    });
    let svg = crate::draw::run::render(&world, end.as_ref(), &trajectory, &executed);
    let svg_path = out.join("run.svg");
    std::fs::write(&svg_path, svg).map_err(output_error(&svg_path))?;
    let recording = if !args.record {
        String::new()
    } else {
        format!("{}, ", out.join("run.mcap").display())
    };
    tracing::info!(
        "wrote {}, {recording}and {}",
        out.join("run.svg").display(),
        report_path.display()
    );
    outcome?;
    Ok(done)
}

/// `X,Y,YAW` for a mounting flag of `astron sim-world`.
/// The bridge of `astron demo --ros2 ENDPOINT`: astron's topics go out to ROS 2 (a simulated
/// robot is watched, not driven, from ROS); goals and maps still come in. Listening beyond
/// loopback is what the flag asked for, so it is allowed.
pub fn demo_bridge_config(robot: &str, endpoint: &str) -> String {
    let expose = !crate::ros2::config::is_loopback_endpoint(endpoint);
    format!(
        "# Written by `astron demo --ros2`: the simulated robot, watched from ROS 2.\n\
         robot = {robot:?}\n\n[zenoh]\nlisten = [{endpoint:?}]\nexpose = {expose}\n\n\
         [directions]\nscan = \"out\"\nodom = \"out\"\npose = \"out\"\npeople = \"out\"\ncmd_vel = \"out\"\n"
    )
}

fn mount_flag([x, y, yaw]: [f64; 3]) -> String {
    format!("{x},{y},{yaw}")
}
