//! What a run did, for `astron run --report FILE` (`execution.json` in the demo): the executed
//! steps and their outcomes, the plans received, fallbacks, rejected frames, the final pose and
//! reliabilities; and the log line of each executor event.

use perception_bridge::wire::WireName;
use serde::Serialize;

use super::executor::{Executor, ExecutorEvent};

/// One executed step, for the run report.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ExecutedStep {
    /// Seconds since the loop started.
    pub time: f64,
    /// `movement` or the action's label.
    pub label: String,
    /// The action's target (actions only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub target: Option<String>,
    /// `succeeded`, `failed`, `timed out`, `arrived`.
    pub outcome: String,
    /// Where the robot stood when the step ended, map frame (none before the first pose).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub position: Option<[f64; 2]>,
}

/// What a run did, written with `--report`.
#[derive(Debug, Clone, Serialize, Default)]
pub struct RunReport {
    /// True when the task was done.
    pub done: bool,
    /// Steps in execution order.
    pub steps: Vec<ExecutedStep>,
    /// Plans received from the worker, with their planning time in milliseconds.
    pub plans: Vec<f64>,
    /// Fallbacks to another strategy after a failure.
    pub fallbacks: u64,
    /// Rejected frames per topic: persons, scan, pose, objects, odom, hri.
    pub rejected: [u64; 6],
    /// The same by topic name.
    pub rejected_by_topic: std::collections::BTreeMap<&'static str, u64>,
    /// Ticks on which the executor stopped the base because the input was older than its
    /// limit (`timeouts.scan`, `timeouts.pose`), by topic: scan, pose.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stale_by_topic: Option<std::collections::BTreeMap<&'static str, u64>>,
    /// Frames refused for a stamp more than 50 ms ahead of the loop's clock, by topic (a part
    /// of `rejected`): persons, scan, pose, objects, odom.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub future_stamped_by_topic: Option<std::collections::BTreeMap<&'static str, u64>>,
    /// Log lines the non-blocking writer dropped because stderr did not take them in time.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub log_lines_dropped: Option<u64>,
    /// Loop statistics at the end, as numbers.
    pub loop_stats: super::loop_stats::LoopStatsNumbers,
    /// The same as the log line shows them.
    pub loop_stats_line: String,
    /// Times the base driver went missing (no odometry within `timeouts.odom`).
    pub base_driver_losses: u64,
    /// The robot's last pose, map frame: x, y, yaw.
    pub final_pose: Option<[f64; 3]>,
    /// Recognition reliability of each tracked person at the end.
    pub reliabilities: Vec<f64>,
    /// Potential-field planning ticks (approach tasks): p50 / p99 / max, microseconds.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub field_tick_us: Option<[f64; 3]>,
    /// Why the task failed, when the progress check ended it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub failure: Option<String>,
    /// Task requests by outcome (`task/request`).
    pub tasks: crate::onboard::tasks::TaskCounts,
    /// Static-map updates by outcome (`map`), when any came.
    #[serde(skip_serializing_if = "crate::onboard::map_update::MapCounts::is_empty")]
    pub map: crate::onboard::map_update::MapCounts,
}

/// Logs `event` (at `time` seconds since the loop started, the robot at `position`) and adds
/// an executed step to `report` where it ends one.
pub fn log_event(
    event: &ExecutorEvent,
    executor: &Executor,
    time: f64,
    position: Option<[f64; 2]>,
    report: &mut RunReport,
) {
    let name = |n: &WireName| n.validated("name").unwrap_or("?").to_string();
    match event {
        ExecutorEvent::StepStarted { index } => {
            if let Some((_, label)) = executor.current_step() {
                tracing::info!("t={time:.1}s step {index}: {label}");
            }
        }
        ExecutorEvent::Arrived { index } => {
            tracing::info!("t={time:.1}s step {index}: movement arrived");
            report.steps.push(ExecutedStep {
                time,
                label: "movement".to_string(),
                target: None,
                outcome: "arrived".to_string(),
                position,
            });
        }
        ExecutorEvent::ActionSucceeded { label, target } => {
            tracing::info!("t={time:.1}s {} on {} succeeded", name(label), name(target));
            report.steps.push(ExecutedStep {
                time,
                label: name(label),
                target: Some(name(target)),
                outcome: "succeeded".to_string(),
                position,
            });
        }
        ExecutorEvent::ActionFailed {
            label,
            target,
            fell_back,
            timed_out,
        } => {
            tracing::warn!(
                "t={time:.1}s {} on {} {}; {}",
                name(label),
                name(target),
                if *timed_out { "timed out" } else { "failed" },
                if *fell_back {
                    "falling back to the next-best strategy while re-planning"
                } else {
                    "holding still while re-planning"
                }
            );
            if *fell_back {
                report.fallbacks += 1;
            }
            report.steps.push(ExecutedStep {
                time,
                label: name(label),
                target: Some(name(target)),
                outcome: if *timed_out { "timed out" } else { "failed" }.to_string(),
                position,
            });
        }
        ExecutorEvent::Failed(failure) => {
            tracing::warn!("t={time:.1}s task failed: {}", failure.reason());
            report.failure = Some(failure.reason().to_string());
        }
        ExecutorEvent::Stuck => {
            let end = executor.destination().unwrap_or([f64::NAN; 2]);
            tracing::warn!(
                "t={time:.1}s follower stuck short of ({:.2}, {:.2}); re-planning",
                end[0],
                end[1]
            );
        }
        ExecutorEvent::Done => tracing::info!("t={time:.1}s task done"),
        ExecutorEvent::GoalNotShown => {
            tracing::warn!(
                "t={time:.1}s plan done but the semantic map does not show the goal scene; re-planning"
            )
        }
    }
}
