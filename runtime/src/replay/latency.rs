//! `astron bench latency`: the control loop at real-time pace against a recording's frames,
//! its histograms held to a latency budget.
//!
//! The loop is the runtime's own ([`crate::onboard::ControlLoop`]) with the worker thread, fed
//! in process from the recording by log time on a [`crate::platform::clock::PacedClock`]
//! (`astron run --replay … --pace realtime`), so wake-up latency, execution time and overruns
//! are what the robot would see with these inputs on this machine. No iceoryx2 transport is in
//! the path (BENCHMARKS.md has the transport's own figures).
//!
//! Budgets come from a TOML file (fixtures/config/latency-budgets.toml) with two profiles:
//! `ci`, loose enough for a shared two-core machine (the latency-budget tests use it), and
//! `strict`, the goals of the onboard-runtime issue, which `astron bench latency` checks by
//! default. Each profile also says how to run: how many seconds of the recording, the spin
//! before each deadline, SCHED_FIFO priority, locked memory. Judged on p99, max and counts,
//! never a mean (DESIGN.md §7).

use std::path::Path;

use perception_bridge::recording::ReadMode;
use perception_bridge::wire::LatencySummary;
use serde::Deserialize;

use super::{replay, RecordingSource, ReplayError, ReplayOptions, ReplayPace};
use crate::bundled;
use crate::config::ConfigError;
use crate::onboard::loop_stats::{summary, LoopStats};
use crate::onboard::{self, LoadError};
use crate::platform::os;

/// Which budget of the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BudgetProfile {
    /// The goals of the onboard-runtime issue.
    Strict,
    /// Loose, for a shared CI machine.
    Ci,
}

impl BudgetProfile {
    /// Its name in the budgets file.
    pub fn name(self) -> &'static str {
        match self {
            BudgetProfile::Strict => "strict",
            BudgetProfile::Ci => "ci",
        }
    }
}

/// The runtime a latency run measures: a config file (its scenario and knowledge), or the
/// bundled café ([`crate::bundled`]).
#[derive(Debug, Clone, Copy)]
pub enum RuntimeSource<'a> {
    /// A runtime config file.
    File(&'a Path),
    /// The bundled café config and scenario.
    Bundled,
}

/// Why a latency run could not be made.
#[derive(Debug, thiserror::Error)]
pub enum LatencyError {
    /// The runtime config, scenario or knowledge was refused.
    #[error(transparent)]
    Load(#[from] LoadError),
    /// The budgets file was refused.
    #[error(transparent)]
    Budgets(#[from] ConfigError),
    /// A budget's run settings make the runtime config invalid.
    #[error("budget overrides: {0}")]
    Overrides(crate::config::InvalidValue),
    /// The replay failed.
    #[error(transparent)]
    Replay(#[from] ReplayError),
}

/// The budgets file: one budget per profile.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LatencyBudgets {
    /// Loose, for a shared CI machine.
    pub ci: LatencyBudget,
    /// The goals.
    pub strict: LatencyBudget,
}

/// How to run the loop and what it must meet. Times in microseconds.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LatencyBudget {
    /// Seconds of the recording to replay (from its start).
    pub duration_s: f64,
    /// Busy-wait before each deadline (overrides the runtime config).
    pub spin_us: u64,
    /// SCHED_FIFO priority to ask for; 0 = do not ask (overrides the runtime config).
    pub realtime_priority: i32,
    /// Lock memory (overrides the runtime config).
    pub lock_memory: bool,
    /// Wake-up latency after the deadline, 99th percentile.
    pub wake_latency_p99_us: f64,
    /// Wake-up latency, maximum.
    pub wake_latency_max_us: f64,
    /// Tick execution (wake-up to command published), 99th percentile.
    pub execution_p99_us: f64,
    /// Tick execution, maximum.
    pub execution_max_us: f64,
    /// Ticks whose work ended after the next deadline.
    pub max_overruns: u64,
    /// Deadlines skipped after an overrun.
    pub max_skipped_periods: u64,
}

impl LatencyBudgets {
    /// Reads `path`; unknown keys are errors naming their position.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        crate::config::load_toml(path)
    }

    /// The bundled budgets ([`bundled::LATENCY_BUDGETS`]).
    pub fn bundled() -> Result<Self, ConfigError> {
        crate::config::parse_toml(bundled::LATENCY_BUDGETS, Path::new(bundled::LATENCY_BUDGETS_NAME))
    }

    /// The budget of `profile`.
    pub fn profile(&self, profile: BudgetProfile) -> &LatencyBudget {
        match profile {
            BudgetProfile::Strict => &self.strict,
            BudgetProfile::Ci => &self.ci,
        }
    }
}

/// One measure over its budget.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct BudgetMiss {
    /// What was measured (`wake latency p99`).
    pub measure: &'static str,
    /// Measured.
    pub value: f64,
    /// Allowed.
    pub budget: f64,
}

impl std::fmt::Display for BudgetMiss {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} {} over its budget of {}",
            self.measure, self.value, self.budget
        )
    }
}

/// The measures of `stats` over `budget`; empty when every one is met.
pub fn check(stats: &LoopStats, budget: &LatencyBudget) -> Vec<BudgetMiss> {
    let us = |ns: u64| ns as f64 * 1e-3;
    let (wake, execution) = (summary(&stats.wake_latency), summary(&stats.execution));
    [
        (
            "wake latency p99 (µs)",
            us(wake.p99_ns),
            budget.wake_latency_p99_us,
        ),
        (
            "wake latency max (µs)",
            us(wake.max_ns),
            budget.wake_latency_max_us,
        ),
        (
            "execution p99 (µs)",
            us(execution.p99_ns),
            budget.execution_p99_us,
        ),
        (
            "execution max (µs)",
            us(execution.max_ns),
            budget.execution_max_us,
        ),
        ("overruns", stats.overruns as f64, budget.max_overruns as f64),
        (
            "skipped periods",
            stats.skipped_periods as f64,
            budget.max_skipped_periods as f64,
        ),
    ]
    .into_iter()
    .filter(|(_, value, budget)| value > budget)
    .map(|(measure, value, budget)| BudgetMiss {
        measure,
        value,
        budget,
    })
    .collect()
}

/// Where the loop ran.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Environment {
    /// Kernel release (`/proc/sys/kernel/osrelease`).
    pub kernel: String,
    /// The loop thread's scheduling policy.
    pub scheduling_policy: &'static str,
    /// Whether the process had locked memory (`VmLck` in `/proc/self/status`).
    pub memory_locked: bool,
    /// CPUs available to the process.
    pub cpus: usize,
    /// `/proc/loadavg` when the run ended.
    pub load_average: String,
    /// The CPUs the loop thread was allowed on (one when pinned).
    pub loop_cpus: Vec<usize>,
}

impl Environment {
    /// The environment of the calling thread now.
    pub fn now() -> Self {
        let read = |path: &str| std::fs::read_to_string(path).unwrap_or_default();
        let locked_kb = read("/proc/self/status")
            .lines()
            .find_map(|line| line.strip_prefix("VmLck:"))
            .and_then(|rest| {
                rest.split_whitespace()
                    .next()
                    .and_then(|kb| kb.parse::<u64>().ok())
            })
            .unwrap_or(0);
        Self {
            kernel: read("/proc/sys/kernel/osrelease").trim().to_string(),
            scheduling_policy: os::scheduling_policy(),
            memory_locked: locked_kb > 0,
            cpus: std::thread::available_parallelism().map_or(1, |n| n.get()),
            load_average: read("/proc/loadavg")
                .split_whitespace()
                .take(3)
                .collect::<Vec<_>>()
                .join(" "),
            loop_cpus: os::allowed_cpus(),
        }
    }
}

/// What a latency run measured.
#[derive(Debug, Clone)]
pub struct LatencyRun {
    /// The loop's histograms and counters.
    pub stats: LoopStats,
    /// Where it ran.
    pub environment: Environment,
    /// Seconds of recording replayed.
    pub recording_s: f64,
}

/// Runs the loop of `runtime` against `recording` at real-time pace, as `budget` says
/// (duration, spin, priority, locked memory), in the calling thread, pinned to `cpu` when
/// given (else as the config's `control.cpu` says).
pub fn measure(
    runtime: RuntimeSource<'_>,
    recording: RecordingSource<'_>,
    budget: &LatencyBudget,
    cpu: Option<usize>,
) -> Result<LatencyRun, LatencyError> {
    let (mut config, template, knowledge) = match runtime {
        RuntimeSource::File(path) => onboard::load(path)?,
        RuntimeSource::Bundled => bundled::cafe_runtime()?,
    };
    config.control.spin_us = budget.spin_us;
    config.control.realtime_priority = budget.realtime_priority;
    config.control.lock_memory = budget.lock_memory;
    if cpu.is_some() {
        config.control.cpu = cpu;
    }
    config.validate().map_err(LatencyError::Overrides)?;
    onboard::apply_realtime_settings(&config);
    onboard::pin_loop_thread(&config);
    let replayed = replay(
        &config,
        &template,
        knowledge,
        recording,
        ReplayOptions {
            pace: ReplayPace::Realtime,
            mode: ReadMode::Strict,
            out_commands: None,
            duration_s: Some(budget.duration_s),
        },
    )?;
    Ok(LatencyRun {
        stats: replayed.control.stats().clone(),
        environment: Environment::now(),
        recording_s: replayed.recording_ns as f64 * 1e-9,
    })
}

/// The report `astron bench latency --json` prints: the environment, the loop statistics as
/// numbers (µs), the budget's misses and whether it was met.
pub fn json_report(
    run: &LatencyRun,
    profile: BudgetProfile,
    budget: &LatencyBudget,
    misses: &[BudgetMiss],
) -> serde_json::Value {
    serde_json::json!({
        "environment": run.environment,
        "recording_s": run.recording_s,
        "spin_us": budget.spin_us,
        "profile": profile.name(),
        "loop_stats": run.stats.numbers(),
        "misses": misses,
        "met": misses.is_empty(),
    })
}

/// The report `astron bench latency` prints.
pub fn report(
    run: &LatencyRun,
    profile: BudgetProfile,
    budget: &LatencyBudget,
    misses: &[BudgetMiss],
) -> String {
    let environment = &run.environment;
    let us = |s: LatencySummary| {
        format!(
            "{:>9.1} {:>9.1} {:>9.1}",
            s.p50_ns as f64 * 1e-3,
            s.p99_ns as f64 * 1e-3,
            s.max_ns as f64 * 1e-3
        )
    };
    let stats = &run.stats;
    let mut text = format!(
        "environment: kernel {}, {} CPU(s), load average {}, loop thread {} on CPU(s) {:?}, memory {}\n\
         run: {:.1} s of recording at real-time pace, {} ticks, spin {} µs\n\
         {:<22} {:>9} {:>9} {:>9}   (µs)\n\
         {:<22} {}\n{:<22} {}\n{:<22} {}\n{:<22} {}\n\
         overruns {}, skipped periods {}\n",
        environment.kernel,
        environment.cpus,
        environment.load_average,
        environment.scheduling_policy,
        environment.loop_cpus,
        if environment.memory_locked {
            "locked"
        } else {
            "not locked"
        },
        run.recording_s,
        stats.ticks,
        budget.spin_us,
        "histogram",
        "p50",
        "p99",
        "max",
        "period",
        us(summary(&stats.period)),
        "wake latency",
        us(summary(&stats.wake_latency)),
        "execution",
        us(summary(&stats.execution)),
        "scan age at cmd_vel",
        us(summary(&stats.frame_age)),
        stats.overruns,
        stats.skipped_periods,
    );
    let profile = profile.name();
    if misses.is_empty() {
        text.push_str(&format!("budget {profile}: met\n"));
    } else {
        for miss in misses {
            text.push_str(&format!("budget {profile}: missed: {miss}\n"));
        }
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_budgets_file_parses_and_a_stall_misses_the_max() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures/config/latency-budgets.toml");
        let budgets = LatencyBudgets::load(&path).unwrap();
        assert!(budgets.ci.wake_latency_p99_us >= budgets.strict.wake_latency_p99_us);
        let mut stats = LoopStats::new();
        for _ in 0..100 {
            stats.record(Some(50_000_000), 10_000, 100_000, false);
        }
        assert!(check(&stats, &budgets.ci).is_empty());
        stats.record(Some(50_000_000), 10_000_000_000, 100_000, false);
        let misses = check(&stats, &budgets.ci);
        assert_eq!(misses.len(), 1, "{misses:?}");
        assert_eq!(misses[0].measure, "wake latency max (µs)");
    }
}
