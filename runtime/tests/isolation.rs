//! One robot, one stack, and an iceoryx2 state that is ours: the refusals, as real processes.
//!
//! Module map:
//! - `second_*`: a second runtime, base driver or recorder for a robot that already has one is
//!   refused (exit 1, naming the robot and the live holder's pid and node); so is a demo whose
//!   children's roles are taken;
//! - `replay_*`: `astron replay` into topics a live sensor process publishes is refused unless
//!   `--force`; even forced, the base driver ignores the replayed `cmd_vel`
//!   (fixtures/recordings/every_topic.mcap);
//! - `base_driver_*`: the base driver obeys only the runtime's `cmd_vel` publisher;
//! - `root_*`, `working_directory_*`, `non_owner_*`: the IPC root: squatted, loose or foreign
//!   roots and foreign shared memory are refused with what to do; a `config/iceoryx2.toml` in
//!   the working directory (fixtures/ipc/) changes nothing; the demo's children meet under the
//!   root it was given.
//!
//! Each test uses its own robot name; tests that need a root of their own make one in the
//! temp folder. Time limits are generous deadlines for a loaded CI machine.

use std::os::unix::fs::PermissionsExt as _;
use std::os::unix::process::CommandExt as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod stack;

use perception_bridge::wire::{CmdVel, Header, Odometry, PoseFrame, RuntimeStatus};
use runtime::platform::os;
use runtime::transport::{roles, CmdVelTopic, IpcError, IpcRoot, Odom, Ports, Pose, Role, Status};
use stack::{astron, spawn_logged, temp_dir, unique, wait_for_line, Process};

fn workspace(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path)
}

/// The root the spawned processes use by default (this user's).
fn default_root() -> IpcRoot {
    IpcRoot::resolve(None).unwrap()
}

/// Removes what this test's own root left in `/dev/shm` under any user's prefix for it
/// (`astron<uid>_<hash>_`): iceoryx2 keeps its node counter there for good.
fn remove_shared_memory_of(prefix: &str) {
    let tail = &prefix[prefix.find('_').unwrap()..];
    for entry in std::fs::read_dir("/dev/shm").unwrap().flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.starts_with("astron") && name.contains(tail) {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// Runs `command` to its end (within a minute); its exit code and stderr.
fn run_to_end(command: &mut Command) -> (Option<i32>, String) {
    let mut child = Process(
        command
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    let until = Instant::now() + Duration::from_secs(60);
    let status = loop {
        if let Some(status) = child.0.try_wait().unwrap() {
            break status;
        }
        assert!(Instant::now() < until, "{command:?} did not end within a minute");
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut stderr = String::new();
    std::io::Read::read_to_string(child.0.stderr.as_mut().unwrap(), &mut stderr).unwrap();
    eprintln!("{stderr}");
    (status.code(), stderr)
}

/// Waits until a live process holds `role` for `robot` under `root`.
fn wait_for_role(root: &IpcRoot, robot: &str, role: Role) {
    let until = Instant::now() + Duration::from_secs(60);
    while roles::probe(root, robot, role).is_ok() {
        assert!(Instant::now() < until, "nobody took the {role} of {robot}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn runtime_config(robot: &str, dir: &Path) -> PathBuf {
    let config = dir.join("runtime.toml");
    std::fs::write(
        &config,
        format!(
            "robot = {robot:?}\nscenario = {:?}\n",
            workspace("fixtures/scenarios/astron-exp2.json")
                .display()
                .to_string()
        ),
    )
    .unwrap();
    config
}

fn base_driver(robot: &str) -> Command {
    let mut command = astron();
    command.args(["base-driver", "--sim", "--robot", robot]);
    command
}

/// The refusal names the robot, the role and the first process's pid and node.
fn assert_refused_for(stderr: &str, robot: &str, role: Role, holder: u32) {
    let expected = format!(
        "robot {robot:?} already has a live {role}: pid {holder} (astron, node astron/{robot}/{role})"
    );
    assert!(stderr.contains(&expected), "expected {expected:?} in {stderr:?}");
}

#[test]
fn second_runtime_for_a_robot_is_refused_naming_the_first() {
    let robot = unique("rt");
    let dir = temp_dir("rt");
    let config = runtime_config(&robot, &dir);
    let (mut first, _lines) = spawn_logged({
        let mut command = astron();
        command.arg("run").arg("--config").arg(&config);
        command
    });
    wait_for_role(&default_root(), &robot, Role::Runtime);
    let (code, stderr) = run_to_end(astron().arg("run").arg("--config").arg(&config));
    assert_eq!(code, Some(1));
    assert_refused_for(&stderr, &robot, Role::Runtime, first.0.id());
    assert!(
        first.0.try_wait().unwrap().is_none(),
        "the first runtime keeps running"
    );
}

#[test]
fn second_base_driver_for_a_robot_is_refused_and_another_robot_is_not() {
    let robot = unique("base");
    let (first, lines) = spawn_logged(base_driver(&robot));
    wait_for_line(&lines, "simulated base ready", Duration::from_secs(60));
    let (code, stderr) = run_to_end(&mut base_driver(&robot));
    assert_eq!(code, Some(1));
    assert_refused_for(&stderr, &robot, Role::BaseDriver, first.0.id());
    // Another robot's driver starts beside it.
    let (_other, other_lines) = spawn_logged(base_driver(&unique("base2")));
    wait_for_line(&other_lines, "simulated base ready", Duration::from_secs(60));
}

#[test]
fn second_recorder_for_a_robot_is_refused() {
    let robot = unique("rec");
    let dir = temp_dir("rec");
    let (first, lines) = spawn_logged({
        let mut command = astron();
        command
            .arg("record")
            .arg(dir.join("first.mcap"))
            .args(["--robot", &robot]);
        command
    });
    stack::wait_for_log(&lines, "record", "writing", Duration::from_secs(60));
    let (code, stderr) = run_to_end(astron().arg("record").arg(dir.join("second.mcap")).args([
        "--robot",
        &robot,
        "--duration",
        "1",
    ]));
    assert_eq!(code, Some(1));
    assert_refused_for(&stderr, &robot, Role::Recorder, first.0.id());
    assert!(
        !dir.join("second.mcap").exists(),
        "the refused recorder wrote nothing"
    );
}

#[test]
fn second_stack_demo_is_refused_when_a_child_role_is_taken() {
    let robot = unique("demo");
    // This test process holds the robot's runtime role, as a running stack's runtime would.
    let _runtime = Ports::for_role(&default_root(), &robot, Role::Runtime).unwrap();
    let out = temp_dir("demo");
    let (code, stderr) = run_to_end(
        astron()
            .arg("demo")
            .arg("--out")
            .arg(&out)
            .args(["--robot", &robot]),
    );
    assert_eq!(code, Some(1));
    assert!(
        stderr.contains(&format!(
            "robot {robot:?} already has a live runtime: pid {}",
            std::process::id()
        )),
        "{stderr}"
    );
    assert!(
        !stderr
            .lines()
            .any(|line| stack::log_message(line, "demo").is_some_and(|m| m.starts_with("runtime started"))),
        "no child was started: {stderr}"
    );
}

#[test]
fn replay_into_a_live_sensor_topic_is_refused_unless_forced() {
    let robot = unique("replay");
    // A sensor process: the base driver publishes odometry and the pose.
    let (_base, lines) = spawn_logged(base_driver(&robot));
    wait_for_line(&lines, "simulated base ready", Duration::from_secs(60));
    let recording = workspace("fixtures/recordings/every_topic.mcap");
    let replay = || {
        let mut command = astron();
        command
            .arg("replay")
            .arg(&recording)
            .args(["--robot", &robot, "--max"]);
        command
    };
    let (code, stderr) = run_to_end(&mut replay());
    assert_eq!(code, Some(1));
    for topic in ["localization/pose", "base/odom"] {
        assert!(
            stderr.contains(&format!(
                "astron/{robot}/{topic} is published by node astron/{robot}/base-driver (pid "
            )),
            "{topic}: {stderr}"
        );
    }
    assert!(stderr.contains("--force"), "{stderr}");
    let (code, stderr) = run_to_end(replay().arg("--force"));
    assert_eq!(code, Some(0), "{stderr}");
    assert!(
        stderr
            .lines()
            .any(|line| stack::log_message(line, "replay").is_some()),
        "{stderr}"
    );
}

#[test]
fn replay_forced_with_every_topic_does_not_drive_the_base() {
    let robot = unique("force");
    let observer = Ports::new(&default_root(), &robot, "test-observer").unwrap();
    let odometry = observer.subscriber::<Odom>().unwrap();
    let (_base, lines) = spawn_logged(base_driver(&robot));
    wait_for_line(&lines, "simulated base ready", Duration::from_secs(60));
    // At recorded speed, with stamps moved onto this clock: fresh commands for half a second.
    let (code, stderr) = run_to_end(
        astron()
            .arg("replay")
            .arg(workspace("fixtures/recordings/every_topic.mcap"))
            .args(["--robot", &robot, "--all-topics", "--force"]),
    );
    assert_eq!(code, Some(0), "{stderr}");
    // The newest odometry (the subscriber keeps the last few): an obeyed command would show
    // as its sequence number, however the base has moved since.
    let mut samples = Vec::new();
    odometry.drain(|o| samples.push(*o)).unwrap();
    assert!(!samples.is_empty());
    assert!(
        samples
            .iter()
            .all(|o| o.vx == 0.0 && o.wz == 0.0 && o.applied_command_seq == 0),
        "the base took replayed commands: {:?}",
        samples.last()
    );
    wait_for_line(
        &lines,
        &format!("ignoring commands from node astron/{robot}/replay"),
        Duration::from_secs(10),
    );
}

/// Publishes a fresh forward command every 20 ms for `seconds`; returns the newest odometry.
fn command_for(
    publisher: &mut runtime::transport::Publisher<CmdVelTopic>,
    odometry: &runtime::transport::Subscriber<Odom>,
    seconds: f64,
) -> Odometry {
    let until = Instant::now() + Duration::from_secs_f64(seconds);
    let mut latest = Odometry::default();
    while Instant::now() < until {
        publisher
            .publish(CmdVel {
                header: Header {
                    stamp_ns: os::monotonic_ns(),
                    seq: 0,
                },
                vx: 0.3,
                wz: 0.0,
            })
            .unwrap();
        odometry.latest(&mut latest).unwrap();
        std::thread::sleep(Duration::from_millis(20));
    }
    latest
}

#[test]
fn base_driver_obeys_only_the_runtime_s_commands() {
    let root = default_root();
    let robot = unique("obey");
    let (_base, lines) = spawn_logged(base_driver(&robot));
    wait_for_line(&lines, "simulated base ready", Duration::from_secs(60));
    let tool = Ports::new(&root, &robot, "test-tool").unwrap();
    let odometry = tool.subscriber::<Odom>().unwrap();
    let mut foreign = tool.publisher::<CmdVelTopic>().unwrap();
    let still = command_for(&mut foreign, &odometry, 1.0);
    assert_eq!((still.vx, still.applied_command_seq), (0.0, 0));
    wait_for_line(
        &lines,
        "ignoring commands from node test-tool",
        Duration::from_secs(10),
    );
    // The runtime (this process, holding the role) drives it.
    let runtime = Ports::for_role(&root, &robot, Role::Runtime).unwrap();
    let mut own = runtime.publisher::<CmdVelTopic>().unwrap();
    let driving = command_for(&mut own, &odometry, 1.0);
    assert!(driving.vx > 0.1, "{driving:?}");
    wait_for_line(
        &lines,
        &format!(
            "taking commands from node astron/{robot}/runtime (pid {}",
            std::process::id()
        ),
        Duration::from_secs(10),
    );
}

#[test]
fn root_squatted_loose_or_foreign_is_refused_with_what_to_do() {
    let dir = temp_dir("squat");
    let loose = dir.join("loose");
    std::fs::create_dir(&loose).unwrap();
    std::fs::set_permissions(&loose, std::fs::Permissions::from_mode(0o777)).unwrap();
    let (code, stderr) = run_to_end(base_driver(&unique("loose")).arg("--ipc-root").arg(&loose));
    assert_eq!(code, Some(1));
    assert!(
        stderr.contains(&format!(
            "iceoryx2 root {} is writable by group or others (mode 0777)",
            loose.display()
        )),
        "{stderr}"
    );
    // Another user's folder (as root: one handed to `nobody`; otherwise `/usr`).
    let (foreign, owner) = if os::effective_uid() == 0 {
        let foreign = dir.join("foreign");
        std::fs::create_dir(&foreign).unwrap();
        std::os::unix::fs::chown(&foreign, Some(65534), Some(65534)).unwrap();
        (foreign, 65534)
    } else {
        (PathBuf::from("/usr"), 0)
    };
    let (code, stderr) = run_to_end(base_driver(&unique("foreign")).arg("--ipc-root").arg(&foreign));
    assert_eq!(code, Some(1));
    assert!(
        stderr.contains(&format!(
            "iceoryx2 root {} belongs to uid {owner}",
            foreign.display()
        )),
        "{stderr}"
    );
}

#[test]
fn root_with_foreign_shared_memory_is_refused() {
    if os::effective_uid() != 0 {
        eprintln!("skipped: only root can make a file owned by another user");
        return;
    }
    let dir = temp_dir("shm").join("root");
    let prefix = IpcRoot::open(&dir).unwrap().shared_memory_prefix().to_string();
    let squatter = PathBuf::from(format!("/dev/shm/{prefix}planted"));
    std::fs::write(&squatter, "").unwrap();
    std::os::unix::fs::chown(&squatter, Some(65534), Some(65534)).unwrap();
    let (code, stderr) = run_to_end(base_driver(&unique("shm")).arg("--ipc-root").arg(&dir));
    let _ = std::fs::remove_file(&squatter);
    assert_eq!(code, Some(1));
    assert!(
        stderr.contains(&format!(
            "shared memory {} carries this stack's prefix but belongs to uid 65534",
            squatter.display()
        )),
        "{stderr}"
    );
}

#[test]
fn non_owner_learns_which_folder_belongs_to_whom() {
    if os::effective_uid() != 0 {
        eprintln!("skipped: only root can start a process as another user");
        return;
    }
    // A root that `nobody` owns, into which root's own processes made the nodes folder (as
    // `sudo astron …` would): iceoryx2 itself says only "InternalError".
    let dir = temp_dir("owner");
    std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o755)).unwrap();
    let root = dir.join("root");
    let prefix = IpcRoot::open(&root).unwrap().shared_memory_prefix().to_string();
    Ports::new(&IpcRoot::open(&root).unwrap(), &unique("owner"), "root-made").unwrap();
    std::os::unix::fs::chown(&root, Some(65534), Some(65534)).unwrap();
    let (code, stderr) = run_to_end(
        base_driver(&unique("owner"))
            .arg("--ipc-root")
            .arg(&root)
            .uid(65534)
            .gid(65534),
    );
    remove_shared_memory_of(&prefix);
    assert_eq!(code, Some(1));
    assert!(
        stderr.contains(&format!("creating the iceoryx2 node under {}", root.display()))
            && stderr.contains("belongs to uid 0")
            && stderr.contains("this process runs as uid 65534"),
        "{stderr}"
    );
}

#[test]
fn working_directory_iceoryx2_config_changes_nothing() {
    let root = default_root();
    for fixture in ["iceoryx2-garbage.toml", "iceoryx2-elsewhere.toml"] {
        let work = temp_dir("cwd");
        std::fs::create_dir(work.join("config")).unwrap();
        std::fs::copy(
            workspace("fixtures/ipc").join(fixture),
            work.join("config/iceoryx2.toml"),
        )
        .unwrap();
        let robot = unique("cwd");
        let observer = Ports::new(&root, &robot, "test-observer").unwrap();
        let poses = observer.subscriber::<Pose>().unwrap();
        let (_base, lines) = spawn_logged({
            let mut command = base_driver(&robot);
            command.current_dir(&work);
            command
        });
        wait_for_line(&lines, "simulated base ready", Duration::from_secs(60));
        let until = Instant::now() + Duration::from_secs(10);
        let mut pose = PoseFrame::default();
        while poses.latest(&mut pose).unwrap() == 0 {
            assert!(
                Instant::now() < until,
                "{fixture}: the driver is not under the default root"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
        // The valid config's root and prefix were never used.
        assert!(!Path::new("/tmp/astron-test-config-trap").exists(), "{fixture}");
        assert!(
            !std::fs::read_dir("/dev/shm")
                .unwrap()
                .flatten()
                .any(|entry| entry.file_name().to_string_lossy().starts_with("astrontrap_")),
            "{fixture}"
        );
    }
}

#[test]
fn root_given_to_the_demo_is_where_all_its_children_meet() {
    let dir = temp_dir("demoroot");
    let root_path = dir.join("ipc");
    let robot = unique("dr");
    let out = dir.join("out");
    let (demo, lines) = spawn_logged({
        let mut command = astron();
        command
            .arg("demo")
            .arg("--out")
            .arg(&out)
            .args(["--robot", &robot])
            .arg("--ipc-root")
            .arg(&root_path);
        command
    });
    stack::wait_for_log(&lines, "demo", "runtime started", Duration::from_secs(60));
    let root = IpcRoot::open(&root_path).unwrap();
    for role in [
        Role::Demo,
        Role::SimWorld,
        Role::BaseDriver,
        Role::Runtime,
        Role::Recorder,
    ] {
        wait_for_role(&root, &robot, role);
    }
    // The runtime publishes its status under the given root, and nothing of this robot lives
    // under the default one.
    let observer = Ports::new(&root, &robot, "test-observer").unwrap();
    let status = observer.subscriber::<Status>().unwrap();
    let mut latest = RuntimeStatus::default();
    let until = Instant::now() + Duration::from_secs(30);
    while status.latest(&mut latest).unwrap() == 0 {
        assert!(
            Instant::now() < until,
            "no runtime status under {}",
            root_path.display()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    for role in [Role::Runtime, Role::BaseDriver] {
        assert!(
            roles::probe(&default_root(), &robot, role).is_ok(),
            "a child took its role under the default root"
        );
    }
    let error = Ports::for_role(&root, &robot, Role::BaseDriver).unwrap_err();
    assert!(matches!(error, IpcError::RoleTaken(_)), "{error}");
    // The demo's children get SIGTERM when it dies; once they are gone, tidy up.
    drop((demo, observer, status));
    for role in [Role::SimWorld, Role::BaseDriver, Role::Runtime, Role::Recorder] {
        let until = Instant::now() + Duration::from_secs(10);
        while roles::probe(&root, &robot, role).is_err() && Instant::now() < until {
            std::thread::sleep(Duration::from_millis(20));
        }
    }
    remove_shared_memory_of(root.shared_memory_prefix());
}

#[test]
fn base_driver_pairs_with_the_runtime_restarted_after_a_crash() {
    let robot = unique("repair");
    let dir = temp_dir("repair");
    let config = runtime_config(&robot, &dir);
    let (_base, lines) = spawn_logged(base_driver(&robot));
    wait_for_line(&lines, "simulated base ready", Duration::from_secs(60));
    let runtime = || {
        spawn_logged({
            let mut command = astron();
            command.arg("run").arg("--config").arg(&config);
            command
        })
    };
    let (mut first, _first_lines) = runtime();
    let pid = first.0.id();
    wait_for_line(
        &lines,
        &format!("taking commands from node astron/{robot}/runtime (pid {pid}"),
        Duration::from_secs(60),
    );
    first.0.kill().unwrap();
    first.0.wait().unwrap();
    let (second, _second_lines) = runtime();
    wait_for_line(
        &lines,
        &format!(
            "taking commands from node astron/{robot}/runtime (pid {}",
            second.0.id()
        ),
        Duration::from_secs(60),
    );
}
