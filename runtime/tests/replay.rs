//! The runtime against recordings: deterministic replay and the latency budgets.
//!
//! Module map:
//! - `deterministic_*`: `astron run --replay` (virtual pace) twice on the café fixture
//!   (fixtures/recordings/cafe-demo.mcap, config fixtures/config/cafe-demo.toml); the command
//!   files must be equal byte for byte;
//! - `fixture_*`: the replayed run against what the recorded run did — the same actions in
//!   the same order with the same request numbers in the same ticks, the task done within a
//!   tick of the recorded run, and at least three quarters of the commands bit-identical to
//!   the recorded ones, the rest close (open loop: fixtures/recordings/README.md says what
//!   can and cannot match);
//! - `damaged_*`: a truncated recording: the error names the byte offset, `--salvage` replays
//!   the valid prefix;
//! - `latency_*`: the loop at real-time pace against the fixture's frames, its histograms held
//!   to the loose budgets of fixtures/config/latency-budgets.toml (`[ci]`).
//!
//! In-process replays open no iceoryx2 port, so these tests meet no other test's topics.

use std::path::{Path, PathBuf};
use std::process::Command;

use perception_bridge::recording::{Payload, ReadMode, RecordingReader};
use perception_bridge::wire::{executor_state, CmdVel, HriRequest, PoseFrame};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn fixture_recording() -> PathBuf {
    root().join("fixtures/recordings/cafe-demo.mcap")
}

fn fixture_config() -> PathBuf {
    root().join("fixtures/config/cafe-demo.toml")
}

fn temp_path(tag: &str) -> PathBuf {
    std::env::temp_dir().join(format!(
        "astron-replay-{tag}-{}-{}.mcap",
        std::process::id(),
        runtime::platform::os::monotonic_ns()
    ))
}

fn payloads(path: &Path) -> Vec<(u64, Payload)> {
    RecordingReader::open(path, ReadMode::Strict)
        .unwrap()
        .map(|message| message.map(|m| (m.log_time_ns, m.payload)).unwrap())
        .collect()
}

fn commands(messages: &[(u64, Payload)]) -> Vec<CmdVel> {
    messages
        .iter()
        .filter_map(|(_, payload)| match payload {
            Payload::CmdVel(command) => Some(*command),
            _ => None,
        })
        .collect()
}

fn requests(messages: &[(u64, Payload)]) -> Vec<HriRequest> {
    messages
        .iter()
        .filter_map(|(_, payload)| match payload {
            Payload::HriRequest(request) => Some(*request),
            _ => None,
        })
        .collect()
}

/// `astron run --replay` of the fixture in virtual pace; the commands file and the report.
fn replay_cli(tag: &str) -> (Vec<u8>, serde_json::Value) {
    let out = temp_path(tag);
    let report = out.with_extension("json");
    let output = Command::new(env!("CARGO_BIN_EXE_astron"))
        .arg("run")
        .arg("--config")
        .arg(fixture_config())
        .arg("--replay")
        .arg(fixture_recording())
        .arg("--out-commands")
        .arg(&out)
        .arg("--report")
        .arg(&report)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let bytes = std::fs::read(&out).unwrap();
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let _ = std::fs::remove_file(&out);
    let _ = std::fs::remove_file(out.with_extension("json"));
    (bytes, report)
}

mod deterministic {
    use super::*;

    #[test]
    fn deterministic_replays_of_one_recording_give_byte_identical_commands() {
        let (first, first_report) = replay_cli("a");
        let (second, second_report) = replay_cli("b");
        assert_eq!(first_report["done"], true);
        assert!(first.len() > 1000, "a real command stream: {} bytes", first.len());
        assert!(first == second, "the two command files differ");
        assert_eq!(first_report["steps"], second_report["steps"]);
        // The scan behind each command: the recording's laser runs at 20 Hz, so its age at a
        // tick is under one laser period (50 ms); the tick's own work adds well under that.
        let age = &first_report["loop_stats"]["frame_age_us"];
        let (p50, max) = (age[0].as_f64().unwrap(), age[2].as_f64().unwrap());
        assert!(p50 > 0.0 && max < 100_000.0, "scan age at cmd_vel {age}");

        let path = temp_path("read");
        std::fs::write(&path, &first).unwrap();
        let messages = payloads(&path);
        let _ = std::fs::remove_file(&path);
        let commands = commands(&messages);
        assert!(commands.len() > 300, "{} commands", commands.len());
        assert!(commands.iter().any(|c| c.vx > 0.1), "the replayed runtime drives");
        // `runtime/plan` once a second at least over the recording's 17 s, and on each change:
        // a path while the robot moves, an empty one during the action and at the end.
        let plans: Vec<_> = messages
            .iter()
            .filter_map(|(_, payload)| match payload {
                Payload::Plan(plan) => Some(plan.count),
                _ => None,
            })
            .collect();
        assert!(plans.len() >= 17, "{} plan frames", plans.len());
        assert!(
            plans.iter().filter(|&&count| count >= 2).count() >= 10,
            "{plans:?}"
        );
        assert_eq!(plans.last(), Some(&0), "{plans:?}");
        // One command per control period of the virtual clock, numbered from 1.
        for (index, pair) in commands.windows(2).enumerate() {
            assert_eq!(pair[0].header.seq, index as u64 + 1);
            assert!(pair[1].header.stamp_ns - pair[0].header.stamp_ns <= 50_000_000);
        }
    }
}

mod fixture {
    use super::*;
    use runtime::onboard::load;
    use runtime::replay::{replay, RecordingSource, ReplayOptions, ReplayPace};

    /// The recorded command of the tick nearest in time to `stamp_ns`.
    fn nearest(recorded: &[CmdVel], stamp_ns: u64) -> CmdVel {
        let index = recorded.partition_point(|c| c.header.stamp_ns < stamp_ns);
        [index.saturating_sub(1), index.min(recorded.len() - 1)]
            .into_iter()
            .map(|i| recorded[i])
            .min_by_key(|c| c.header.stamp_ns.abs_diff(stamp_ns))
            .unwrap()
    }

    fn quantile(sorted: &[f64], q: f64) -> f64 {
        sorted[((sorted.len() - 1) as f64 * q).round() as usize]
    }

    #[test]
    fn fixture_replay_executes_the_recorded_actions_reaches_the_goal_and_mostly_repeats_the_commands() {
        let recorded = payloads(&fixture_recording());
        let out = temp_path("fixture");
        let (config, template, knowledge) = load(&fixture_config()).unwrap();
        let replayed = replay(
            &config,
            &template,
            knowledge,
            RecordingSource::File(&fixture_recording()),
            ReplayOptions {
                pace: ReplayPace::Virtual,
                mode: ReadMode::Strict,
                out_commands: Some(&out),
                duration_s: None,
            },
        )
        .unwrap();
        let produced = payloads(&out);
        let _ = std::fs::remove_file(&out);
        let report = replayed.control.report();
        let period_ns = 50_000_000u64;
        let (recorded_commands, produced_commands) = (commands(&recorded), commands(&produced));
        let recorded_start = recorded_commands[0].header.stamp_ns - period_ns;

        // The same actions, in the same order, with the same request numbers (so the recorded
        // results answer the replayed requests), each asked for in the tick the recorded run
        // asked in, from where it asked.
        let (recorded_requests, produced_requests) = (requests(&recorded), requests(&produced));
        assert!(!recorded_requests.is_empty(), "the café task has an action");
        assert_eq!(recorded_requests.len(), produced_requests.len());
        for (was, now) in recorded_requests.iter().zip(&produced_requests) {
            assert_eq!(
                (was.request_id, was.action, was.target, was.affected),
                (now.request_id, now.action, now.target, now.affected)
            );
            assert!(was.header.stamp_ns.abs_diff(now.header.stamp_ns) < period_ns / 2);
            assert!((was.at[0] - now.at[0]).hypot(was.at[1] - now.at[1]) < 0.05);
        }
        let succeeded: Vec<_> = report
            .steps
            .iter()
            .filter(|s| s.label != "movement")
            .map(|s| (s.label.as_str(), s.outcome.as_str()))
            .collect();
        assert_eq!(succeeded.len(), recorded_requests.len());
        assert!(
            succeeded.iter().all(|(_, outcome)| *outcome == "succeeded"),
            "{succeeded:?}"
        );

        // The goal: the replayed executor judges the recorded poses to arrive at the plan's end
        // and declares the task done within a tick of when the recorded run did.
        assert!(replayed.control.done());
        assert_eq!(report.steps.last().unwrap().outcome, "arrived");
        let recorded_done_ns = recorded
            .iter()
            .find_map(|(_, p)| match p {
                Payload::Status(s) if s.executor_state == executor_state::DONE => Some(s.header.stamp_ns),
                _ => None,
            })
            .expect("the fixture is a finished run");
        let replayed_done_ns = recorded_start + (report.steps.last().unwrap().time * 1e9).round() as u64;
        assert!(
            recorded_done_ns.abs_diff(replayed_done_ns) <= period_ns + period_ns / 2,
            "done at {replayed_done_ns}, recorded {recorded_done_ns}"
        );
        let goal = template.task.goal.unwrap();
        let last_pose: PoseFrame = recorded
            .iter()
            .rev()
            .find_map(|(_, p)| match p {
                Payload::Pose(pose) => Some(*pose),
                _ => None,
            })
            .unwrap();
        assert!((last_pose.x - goal.x).hypot(last_pose.y - goal.y) < 0.3);

        // Commands, against the recorded command of the same tick (the replay's ticks fall on
        // the recorded loop's period grid). Open loop and not the same wake-up instants, so not
        // all can match: see fixtures/recordings/README.md.
        assert!(produced_commands.len().abs_diff(recorded_commands.len()) <= 2);
        let pairs: Vec<(CmdVel, CmdVel)> = produced_commands
            .iter()
            .map(|c| (*c, nearest(&recorded_commands, c.header.stamp_ns)))
            .collect();
        let identical = pairs.iter().filter(|(c, r)| c.vx == r.vx && c.wz == r.wz).count();
        let mut dvx: Vec<f64> = pairs.iter().map(|(c, r)| (c.vx - r.vx).abs()).collect();
        let mut dwz: Vec<f64> = pairs.iter().map(|(c, r)| (c.wz - r.wz).abs()).collect();
        dvx.sort_by(f64::total_cmp);
        dwz.sort_by(f64::total_cmp);
        eprintln!(
            "{} commands, {identical} bit-identical to the recorded ones; |Δvx| p99 {:.4} max {:.4} m/s, |Δwz| p99 {:.4} max {:.4} rad/s",
            pairs.len(),
            quantile(&dvx, 0.99),
            quantile(&dvx, 1.0),
            quantile(&dwz, 0.99),
            quantile(&dwz, 1.0),
        );
        assert!(
            identical * 4 >= pairs.len() * 3,
            "{identical} of {} identical",
            pairs.len()
        );
        assert!(quantile(&dvx, 0.99) <= 0.1 && quantile(&dwz, 0.99) <= 0.3);
    }
}

mod latency {
    use super::*;
    use runtime::replay::latency::{check, measure, report, BudgetProfile, LatencyBudgets, RuntimeSource};
    use runtime::replay::RecordingSource;

    #[test]
    fn latency_of_the_loop_against_the_fixture_stays_within_the_ci_budgets() {
        let budgets = LatencyBudgets::load(&root().join("fixtures/config/latency-budgets.toml")).unwrap();
        let budget = budgets.profile(BudgetProfile::Ci);
        let (config, recording) = (fixture_config(), fixture_recording());
        let run = measure(
            RuntimeSource::File(&config),
            RecordingSource::File(&recording),
            budget,
            None,
        )
        .unwrap();
        let misses = check(&run.stats, budget);
        eprint!("{}", report(&run, BudgetProfile::Ci, budget, &misses));
        // A loop that ran at all: one tick per period of the replayed time.
        assert!(run.stats.ticks as f64 >= budget.duration_s * 20.0 * 0.9);
        assert!(misses.is_empty(), "{misses:?}");
    }
}

mod damaged {
    use super::*;

    fn run_replay(recording: &Path, salvage: bool) -> std::process::Output {
        let mut command = Command::new(env!("CARGO_BIN_EXE_astron"));
        command
            .arg("run")
            .arg("--config")
            .arg(fixture_config())
            .arg("--replay")
            .arg(recording);
        if salvage {
            command.arg("--salvage");
        }
        command.output().unwrap()
    }

    #[test]
    fn damaged_recording_fails_with_the_byte_offset_and_salvage_replays_the_valid_prefix() {
        let bytes = std::fs::read(fixture_recording()).unwrap();
        let cut = temp_path("cut");
        std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();

        let strict = run_replay(&cut, false);
        let message = String::from_utf8_lossy(&strict.stderr);
        assert_eq!(strict.status.code(), Some(1), "{message}");
        assert!(
            message.contains("byte ") && message.contains("truncated"),
            "{message}"
        );
        assert!(!message.contains("panicked"), "{message}");

        // Half the run: the task is not done (exit 2), but the valid prefix was replayed.
        let salvaged = run_replay(&cut, true);
        let message = String::from_utf8_lossy(&salvaged.stderr);
        let _ = std::fs::remove_file(&cut);
        assert_eq!(salvaged.status.code(), Some(2), "{message}");
        assert!(message.contains("stopped at damage"), "{message}");
        assert!(message.contains("step 0: movement"), "{message}");
    }
}
