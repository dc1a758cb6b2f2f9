//! `runtime/status` and the loop's log line, once a second: loop statistics, the executor's
//! state and step, the destination, the tracked people's reliabilities.

use perception_bridge::tracking::PersonTracker;
use perception_bridge::wire::{
    executor_state, task_failure, Header, RuntimeStatus, WireName, MAX_STATUS_PEOPLE,
};

use super::executor::{Executor, ExecutorState};
use super::inputs::{InputSlots, InputTopic, NamedCounts, NamedSubset};
use super::loop_stats::{summary, LoopStats};
use super::planning::ApproachTask;
use super::progress::TaskFailure;

/// The status frame at `wake`.
pub fn runtime_status(
    wake: u64,
    stats: &LoopStats,
    rejected: &[u64; InputTopic::COUNT],
    executor: &Executor,
    plans_received: u64,
    tracker: &PersonTracker,
    silent: u8,
) -> RuntimeStatus {
    let mut status =
        RuntimeStatus {
            header: Header {
                stamp_ns: wake,
                seq: 0,
            },
            ticks: stats.ticks,
            overruns: stats.overruns,
            skipped_periods: stats.skipped_periods,
            period: summary(&stats.period),
            wake_latency: summary(&stats.wake_latency),
            execution: summary(&stats.execution),
            frame_age: summary(&stats.frame_age),
            rejected: *rejected,
            executor_state: match executor.state() {
                ExecutorState::Idle => executor_state::IDLE,
                ExecutorState::WaitingForPlan => executor_state::WAITING_FOR_PLAN,
                ExecutorState::Executing => executor_state::EXECUTING,
                ExecutorState::Done => executor_state::DONE,
                ExecutorState::Unreachable => executor_state::UNREACHABLE,
                ExecutorState::Failed(_) => executor_state::FAILED,
            },
            failure: match executor.state() {
                ExecutorState::Failed(failure) => match failure {
                    TaskFailure::NoProgress => task_failure::NO_PROGRESS,
                    TaskFailure::ReplannedWithoutProgress => task_failure::REPLANNED_WITHOUT_PROGRESS,
                    TaskFailure::Unreachable => task_failure::UNREACHABLE,
                    TaskFailure::TaskTimeout => task_failure::TASK_TIMEOUT,
                },
                _ => task_failure::NONE,
            },
            plans_received,
            silent,
            destination: executor.destination().unwrap_or([f64::NAN; 2]).map(|v| {
                if v.is_finite() {
                    v
                } else {
                    0.0
                }
            }),
            ..RuntimeStatus::default()
        };
    if let Some((index, label)) = executor.current_step() {
        status.step_index = index as u32;
        status.step_label = WireName::new(label).unwrap_or(WireName::EMPTY);
    }
    for (slot, track) in status.reliabilities.iter_mut().zip(tracker.tracks()) {
        *slot = track.reliability_at(wake);
        status.people += 1;
    }
    status.people = status.people.min(MAX_STATUS_PEOPLE as u32);
    status
}

/// One log line: time since the start, the loop's histograms, the rejected, stale and
/// future-stamped inputs by topic name, and for an approach task the field's timing and the
/// reliabilities. The totals and the log lines dropped are fields of the event too, for a
/// reader that filters on them (one field per topic and count would be 13 mostly-zero fields).
pub fn log_line(
    time: f64,
    wake: u64,
    stats: &LoopStats,
    inputs: &InputSlots,
    approach: Option<&ApproachTask>,
    tracker: &PersonTracker,
) {
    let line = StatusLine {
        time,
        wake,
        stats,
        inputs,
        approach,
        tracker,
    };
    tracing::info!(
        rejected = inputs.rejected.iter().sum::<u64>(),
        stale = inputs.stale.iter().sum::<u64>(),
        future_stamped = inputs.future_stamped.iter().sum::<u64>(),
        log_lines_dropped = crate::platform::logging::dropped_lines(),
        "{line}"
    );
}

/// The text of [`log_line`], written straight to the formatter (no intermediate strings).
struct StatusLine<'a> {
    time: f64,
    wake: u64,
    stats: &'a LoopStats,
    inputs: &'a InputSlots,
    approach: Option<&'a ApproachTask>,
    tracker: &'a PersonTracker,
}

impl std::fmt::Display for StatusLine<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "t={:.1}s {} | rejected {} | stale {} | future-stamped {}",
            self.time,
            self.stats,
            NamedCounts(&self.inputs.rejected),
            NamedSubset(&InputTopic::AGE_LIMITED, &self.inputs.stale),
            NamedSubset(&InputTopic::STAMP_CHECKED, &self.inputs.future_stamped),
        )?;
        if let Some(task) = self.approach {
            let field = summary(&task.field_ticks);
            write!(
                f,
                " | field+A* {:.0}/{:.0}/{:.0} µs, {} failed",
                field.p50_ns as f64 * 1e-3,
                field.p99_ns as f64 * 1e-3,
                field.max_ns as f64 * 1e-3,
                task.failures
            )?;
            for track in self.tracker.tracks() {
                write!(f, " r={:.2}", track.reliability_at(self.wake))?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use perception_bridge::tracking::TrackerParams;

    #[test]
    fn the_log_line_names_rejected_stale_and_future_stamped_inputs_by_topic() {
        let mut inputs = InputSlots::new();
        inputs.rejected[InputTopic::Scan as usize] = 3;
        inputs.future_stamped[InputTopic::Pose as usize] = 1;
        inputs.rejected[InputTopic::Pose as usize] = 1;
        inputs.stale[InputTopic::Scan as usize] = 7;
        let stats = LoopStats::new();
        let tracker = PersonTracker::new(TrackerParams::default(), &[]);
        let line = StatusLine {
            time: 1.0,
            wake: 0,
            stats: &stats,
            inputs: &inputs,
            approach: None,
            tracker: &tracker,
        }
        .to_string();
        assert!(
            line.ends_with(
                " | rejected persons 0 scan 3 pose 1 objects 0 odom 0 hri 0 | stale scan 7 pose 0 \
                 | future-stamped persons 0 scan 0 pose 1 objects 0 odom 0"
            ),
            "{line}"
        );
    }
}
