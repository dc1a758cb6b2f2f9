//! The task's progress check: a task that stops getting closer to its goal fails with a reason
//! instead of looping.
//!
//! A robot that stops at a door it cannot pass re-plans, gets the same path, stops at the door
//! again, forever. Three limits end such a task, each with its own [`TaskFailure`]:
//!
//! - **no progress** for `progress_timeout` seconds: the remaining path length of the current
//!   movement did not shrink by [`PROGRESS_DISTANCE`], no step ended and no action answered;
//! - **re-planned `max_replans` times without progress** in between (the follower got stuck,
//!   the worker re-planned, the robot got stuck again);
//! - **the task timeout**: the whole task took longer than `task_timeout` seconds.
//!
//! Waiting for an action's result is progress (the HRI timeout bounds that wait). Pure: the
//! time is an argument, nothing allocates.

/// A task's remaining path length must shrink by this much to count as progress, metres:
/// more than the follower's jitter around a subgoal, less than it drives in a second.
pub const PROGRESS_DISTANCE: f64 = 0.10;

/// Limits of the progress check ([`crate::config::TaskConfig`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProgressParams {
    /// A task without progress for this long fails, seconds.
    pub progress_timeout: f64,
    /// A task that re-planned this many times without progress in between fails.
    pub max_replans: u32,
    /// A task running longer than this fails, seconds.
    pub task_timeout: f64,
}

impl Default for ProgressParams {
    fn default() -> Self {
        Self {
            progress_timeout: 30.0,
            max_replans: 5,
            task_timeout: 600.0,
        }
    }
}

/// Why a task failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TaskFailure {
    /// No progress for `progress_timeout`.
    NoProgress,
    /// `max_replans` re-plans without progress in between.
    ReplannedWithoutProgress,
    /// No strategy reached the goal for `progress_timeout` (re-planned meanwhile).
    Unreachable,
    /// The task ran longer than `task_timeout`.
    TaskTimeout,
}

impl TaskFailure {
    /// A short reason for logs and status.
    pub fn reason(self) -> &'static str {
        match self {
            TaskFailure::NoProgress => "no progress",
            TaskFailure::ReplannedWithoutProgress => "re-planned without progress",
            TaskFailure::Unreachable => "no strategy reaches the goal",
            TaskFailure::TaskTimeout => "task timeout",
        }
    }
}

/// The progress of one task. See the [module documentation](self).
#[derive(Debug, Clone)]
pub struct ProgressMonitor {
    params: ProgressParams,
    started_ns: Option<u64>,
    last_progress_ns: u64,
    best_remaining: f64,
    replans_without_progress: u32,
}

impl ProgressMonitor {
    /// A monitor of a task not started yet.
    pub fn new(params: ProgressParams) -> Self {
        Self {
            params,
            started_ns: None,
            last_progress_ns: 0,
            best_remaining: f64::INFINITY,
            replans_without_progress: 0,
        }
    }

    /// The task starts at `now_ns` (once; later calls do nothing).
    pub fn start(&mut self, now_ns: u64) {
        if self.started_ns.is_none() {
            self.started_ns = Some(now_ns);
            self.last_progress_ns = now_ns;
        }
    }

    /// A step ended, an action answered, or the robot waits for one: progress at `now_ns`.
    /// The next movement's remaining length is measured afresh.
    pub fn progressed(&mut self, now_ns: u64) {
        self.last_progress_ns = now_ns;
        self.best_remaining = f64::INFINITY;
        self.replans_without_progress = 0;
    }

    /// The current movement has `remaining` metres left at `now_ns`; progress when that is
    /// [`PROGRESS_DISTANCE`] less than the least seen so far. A new path (a re-plan) is
    /// measured from its first value, which is not itself progress.
    pub fn observe(&mut self, now_ns: u64, remaining: f64) {
        if !remaining.is_finite() {
            return;
        }
        if self.best_remaining.is_infinite() {
            self.best_remaining = remaining;
        } else if remaining <= self.best_remaining - PROGRESS_DISTANCE {
            self.best_remaining = remaining;
            self.last_progress_ns = now_ns;
            self.replans_without_progress = 0;
        }
    }

    /// The path is about to be replaced by a re-plan (the follower got stuck, or nothing
    /// reached the goal): counted, and the new path measured afresh.
    pub fn replanned(&mut self) {
        self.replans_without_progress = self.replans_without_progress.saturating_add(1);
        self.best_remaining = f64::INFINITY;
    }

    /// The failure at `now_ns`, if a limit is reached; `unreachable` says that no strategy
    /// reaches the goal now (the failure then says so).
    pub fn check(&self, now_ns: u64, unreachable: bool) -> Option<TaskFailure> {
        let started = self.started_ns?;
        let seconds = |since: u64| now_ns.saturating_sub(since) as f64 * 1e-9;
        if seconds(started) > self.params.task_timeout {
            Some(TaskFailure::TaskTimeout)
        } else if seconds(self.last_progress_ns) > self.params.progress_timeout {
            Some(if unreachable {
                TaskFailure::Unreachable
            } else {
                TaskFailure::NoProgress
            })
        } else if self.replans_without_progress > self.params.max_replans {
            Some(TaskFailure::ReplannedWithoutProgress)
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: u64 = 1_000_000_000;

    fn monitor() -> ProgressMonitor {
        let mut monitor = ProgressMonitor::new(ProgressParams {
            progress_timeout: 10.0,
            max_replans: 3,
            task_timeout: 100.0,
        });
        monitor.start(0);
        monitor
    }

    #[test]
    fn getting_closer_is_progress_and_standing_still_fails_after_the_timeout() {
        let mut monitor = monitor();
        for second in 0..=9 {
            monitor.observe(second * S, 20.0 - second as f64);
        }
        // 9 s: last progress at 9 s; standing still at 11 m left until 19 s.
        monitor.observe(19 * S, 11.0);
        assert_eq!(monitor.check(19 * S, false), None);
        monitor.observe(19 * S + S / 2, 11.0);
        assert_eq!(
            monitor.check(19 * S + S / 2, false),
            Some(TaskFailure::NoProgress)
        );
    }

    #[test]
    fn jitter_below_the_progress_distance_is_not_progress() {
        let mut monitor = monitor();
        for tick in 0..=220u64 {
            let jitter = if tick % 2 == 0 {
                0.0
            } else {
                PROGRESS_DISTANCE * 0.9
            };
            monitor.observe(tick * S / 20, 5.0 - jitter);
        }
        assert_eq!(monitor.check(11 * S, false), Some(TaskFailure::NoProgress));
    }

    #[test]
    fn re_planning_the_same_path_fails_after_max_replans() {
        let mut monitor = monitor();
        for attempt in 0..4u64 {
            // Drive 0.05 m towards the door, stop, re-plan: the same place again.
            monitor.observe(attempt * S, 3.0);
            monitor.observe(attempt * S + S / 2, 2.95);
            assert_eq!(monitor.check(attempt * S + S / 2, false), None);
            monitor.replanned();
        }
        assert_eq!(
            monitor.check(4 * S, false),
            Some(TaskFailure::ReplannedWithoutProgress)
        );
    }

    #[test]
    fn progress_between_re_plans_resets_their_count() {
        let mut monitor = monitor();
        for attempt in 0..10u64 {
            monitor.observe(attempt * S, 30.0 - 2.0 * attempt as f64);
            monitor.observe(attempt * S + S / 2, 29.0 - 2.0 * attempt as f64);
            monitor.replanned();
        }
        assert_eq!(monitor.check(10 * S, false), None);
    }

    #[test]
    fn unreachable_and_task_timeout_are_their_own_reasons() {
        let mut monitor = monitor();
        assert_eq!(monitor.check(11 * S, true), Some(TaskFailure::Unreachable));
        monitor.progressed(11 * S);
        for second in 12..=100 {
            monitor.progressed(second * S);
        }
        assert_eq!(monitor.check(101 * S, false), Some(TaskFailure::TaskTimeout));
    }

    #[test]
    fn nothing_fails_before_the_task_starts() {
        let monitor = ProgressMonitor::new(ProgressParams::default());
        assert_eq!(monitor.check(u64::MAX, true), None);
    }
}
