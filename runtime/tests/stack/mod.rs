//! Helpers of the tests that run `astron` processes (`processes.rs`, `tasks.rs`,
//! `isolation.rs`, `recorder.rs`, `chaos.rs`): the binary,
//! fixtures, unique robot names and folders, children killed when a test ends, and their log
//! lines on a channel.

// Each test binary uses a different part.
#![allow(dead_code)]

use std::io::{BufRead as _, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{channel, Receiver};
use std::time::{Duration, Instant};

/// The `astron` binary of this build.
pub fn astron() -> Command {
    Command::new(env!("CARGO_BIN_EXE_astron"))
}

/// `fixtures/scenarios/NAME`.
pub fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../fixtures/scenarios")
        .join(name)
}

/// A name no other test (nor another run of this one) uses: robot names, folders.
pub fn unique(tag: &str) -> String {
    format!(
        "t{tag}{}x{}",
        std::process::id(),
        runtime::platform::os::monotonic_ns() % 1_000_000_007
    )
}

/// A fresh folder under the temporary directory.
pub fn temp_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("astron-{}", unique(tag)));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A child that is killed when the test ends, whatever happens.
pub struct Process(pub Child);

impl Drop for Process {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Starts `command` with its stderr read line by line into a channel (and echoed).
pub fn spawn_logged(command: Command) -> (Process, Receiver<String>) {
    spawn_lines(command, false)
}

/// Starts `command` with one of its streams (stderr, or stdout with `stdout`) read line by
/// line into a channel (and echoed).
pub fn spawn_lines(mut command: Command, stdout: bool) -> (Process, Receiver<String>) {
    command.stdin(Stdio::null());
    if stdout {
        command.stdout(Stdio::piped()).stderr(Stdio::inherit());
    } else {
        command.stderr(Stdio::piped()).stdout(Stdio::null());
    }
    let mut child = command.spawn().unwrap();
    let stream: Box<dyn std::io::Read + Send> = if stdout {
        Box::new(child.stdout.take().unwrap())
    } else {
        Box::new(child.stderr.take().unwrap())
    };
    let (lines, received) = channel();
    std::thread::spawn(move || {
        // Reads to the end even when nobody listens any more, so the child never blocks
        // on a full pipe.
        for line in BufReader::new(stream).lines().map_while(Result::ok) {
            eprintln!("{line}");
            let _ = lines.send(line);
        }
    });
    (Process(child), received)
}

/// Waits for a line containing `needle`; returns it.
pub fn wait_for_line(lines: &Receiver<String>, needle: &str, timeout: Duration) -> String {
    let until = Instant::now() + timeout;
    while let Some(left) = until.checked_duration_since(Instant::now()) {
        match lines.recv_timeout(left) {
            Ok(line) if line.contains(needle) => return line,
            Ok(_) => {}
            Err(_) => break,
        }
    }
    panic!("no line with {needle:?} within {timeout:?}");
}

/// The message of a log line written by process `role`: the text after the process's span
/// (`role{robot=…}: `), whatever the line starts with (a timestamp and level, or a journald
/// priority); `None` for another process's line or a line that is not a log line.
pub fn log_message<'a>(line: &'a str, role: &str) -> Option<&'a str> {
    let at = line.find(&format!("{role}{{"))?;
    let after = &line[at + role.len()..];
    let close = after.find("}: ")?;
    Some(&after[close + 3..])
}

/// Waits for a log line of process `role` whose message starts with `text`; returns the line.
pub fn wait_for_log(lines: &Receiver<String>, role: &str, text: &str, timeout: Duration) -> String {
    let until = Instant::now() + timeout;
    while let Some(left) = until.checked_duration_since(Instant::now()) {
        match lines.recv_timeout(left) {
            Ok(line) if log_message(&line, role).is_some_and(|message| message.starts_with(text)) => {
                return line
            }
            Ok(_) => {}
            Err(_) => break,
        }
    }
    panic!("no {role} log line starting {text:?} within {timeout:?}");
}

/// Waits for `process` to exit; its status.
pub fn wait_exit(process: &mut Process, timeout: Duration) -> std::process::ExitStatus {
    let until = Instant::now() + timeout;
    loop {
        if let Some(status) = process.0.try_wait().unwrap() {
            return status;
        }
        assert!(Instant::now() < until, "process did not exit within {timeout:?}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// `astron sim-world SCENARIO --robot ROBOT ARGUMENTS…`, its stderr lines on a channel.
pub fn sim_world(scenario: &Path, robot: &str, arguments: &[&str]) -> (Process, Receiver<String>) {
    let mut command = astron();
    command
        .arg("sim-world")
        .arg(scenario)
        .args(["--robot", robot])
        .args(arguments);
    spawn_logged(command)
}

/// `astron base-driver --sim` for `robot`, starting at `scenario`'s robot pose (its log
/// dropped).
pub fn sim_base_driver(scenario: &Path, robot: &str) -> Process {
    let pose = planner::scenario::load_scenario(scenario).unwrap().robot.pose;
    Process(
        astron()
            .args(["base-driver", "--sim", "--robot", robot])
            .arg(format!(
                "--initial-pose={},{},{}",
                pose.position.x, pose.position.y, pose.yaw
            ))
            .stdin(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    )
}

/// `.venv/bin/python` at the workspace root with the Python `modules` importable, made (or
/// completed with `pip install ARGS`) when missing, as `.ci/run` does, so that
/// `cargo test --workspace` on a fresh machine runs the interop tests too (PyPI must be
/// reachable). One test at a time makes it.
pub fn venv_python(modules: &str, pip_args: &[&str]) -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let python = root.join(".venv/bin/python");
    let ready = || {
        Command::new(&python)
            .args(["-c", &format!("import {modules}")])
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|status| status.success())
    };
    static MAKING: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _making = MAKING.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    if !ready() {
        let made = (python.exists()
            || Command::new("python3")
                .args(["-m", "venv", ".venv"])
                .current_dir(&root)
                .status()
                .is_ok_and(|status| status.success()))
            && Command::new(root.join(".venv/bin/pip"))
                .args(["install", "--quiet", "--disable-pip-version-check"])
                .args(pip_args)
                .current_dir(&root)
                .status()
                .is_ok_and(|status| status.success());
        assert!(
            made && ready(),
            "{} with {modules} is missing and could not be made: run .ci/run, or in {}: \
             python3 -m venv .venv && .venv/bin/pip install {}",
            python.display(),
            root.display(),
            pip_args.join(" ")
        );
    }
    python
}

/// `DIR/runtime.toml` for `robot` on `scenario`, the runtime idle until a task comes on
/// `task/request` (`[task] from_scenario = false`, as on a robot waiting for work).
pub fn idle_runtime_config(dir: &Path, robot: &str, scenario: &Path) -> PathBuf {
    let config = dir.join("runtime.toml");
    std::fs::write(
        &config,
        format!(
            "robot = {robot:?}\nscenario = {:?}\n\n[task]\nfrom_scenario = false\n",
            scenario.display().to_string()
        ),
    )
    .unwrap();
    config
}

/// `astron run --config CONFIG [--report REPORT]`, its stderr lines on a channel.
pub fn runtime(config: &Path, report: Option<&Path>) -> (Process, Receiver<String>) {
    let mut command = astron();
    command.arg("run").arg("--config").arg(config);
    if let Some(report) = report {
        command.arg("--report").arg(report);
    }
    spawn_logged(command)
}
