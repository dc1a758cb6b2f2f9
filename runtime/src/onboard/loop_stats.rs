//! Statistics of a fixed-rate loop: period, wake latency and execution time as histograms
//! (hdrhistogram: p50 / p99 / max, never a mean alone), overruns and skipped periods.
//!
//! Recording does not allocate: the histograms are sized once for 1 µs to 10 s at three
//! significant digits.

use hdrhistogram::Histogram;
use perception_bridge::wire::LatencySummary;

/// The histograms and counters of one loop.
#[derive(Debug, Clone)]
pub struct LoopStats {
    /// Time between consecutive wake-ups.
    pub period: Histogram<u64>,
    /// How late each wake-up was after its deadline.
    pub wake_latency: Histogram<u64>,
    /// From wake-up to the command published, every tick.
    pub execution: Histogram<u64>,
    /// The same, planning ticks only (tracker, field, A*, re-plan checks).
    pub execution_planning: Histogram<u64>,
    /// The same, control-only ticks.
    pub execution_control: Histogram<u64>,
    /// Ticks.
    pub ticks: u64,
    /// Ticks whose work ended after the next deadline.
    pub overruns: u64,
    /// Deadlines skipped after an overrun (the loop resumes on the period grid, it does not
    /// run the missed ticks back to back).
    pub skipped_periods: u64,
    /// End to end: the age of the newest scan a command was computed from when that command
    /// was published (the scan's stamp → `cmd_vel` sent), every tick with a scan.
    pub frame_age: Histogram<u64>,
}

/// [`LoopStats`] as numbers (`execution.json` `loop_stats`): counts, and p50 / p99 / max of
/// each histogram in microseconds.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct LoopStatsNumbers {
    /// Ticks run.
    pub ticks: u64,
    /// Ticks whose work ended after the next deadline.
    pub overruns: u64,
    /// Deadlines skipped after an overrun.
    pub skipped_periods: u64,
    /// Time between wake-ups.
    pub period_us: [f64; 3],
    /// How late each wake-up was.
    pub wake_latency_us: [f64; 3],
    /// Wake-up to command published, every tick.
    pub execution_us: [f64; 3],
    /// The same, control-only ticks.
    pub execution_control_us: [f64; 3],
    /// The same, planning ticks.
    pub execution_planning_us: [f64; 3],
    /// The scan's age when the command computed from it was published.
    pub frame_age_us: [f64; 3],
}

/// An empty latency histogram: 1 ns to 10 s at three significant digits; recording into it
/// never allocates.
pub fn latency_histogram() -> Histogram<u64> {
    Histogram::new_with_bounds(1, 10_000_000_000, 3).unwrap_or_else(|_| Histogram::new(3).unwrap())
}

/// p50 / p99 / max of `histogram`, nanoseconds.
pub fn summary(histogram: &Histogram<u64>) -> LatencySummary {
    if histogram.is_empty() {
        return LatencySummary::default();
    }
    LatencySummary {
        p50_ns: histogram.value_at_quantile(0.50),
        p99_ns: histogram.value_at_quantile(0.99),
        max_ns: histogram.max(),
    }
}

impl Default for LoopStats {
    fn default() -> Self {
        Self::new()
    }
}

impl LoopStats {
    /// Empty statistics.
    pub fn new() -> Self {
        Self {
            period: latency_histogram(),
            wake_latency: latency_histogram(),
            execution: latency_histogram(),
            execution_planning: latency_histogram(),
            execution_control: latency_histogram(),
            ticks: 0,
            overruns: 0,
            skipped_periods: 0,
            frame_age: latency_histogram(),
        }
    }

    /// Records one tick.
    pub fn record(&mut self, period_ns: Option<u64>, wake_latency_ns: u64, execution_ns: u64, overrun: bool) {
        self.record_tick(period_ns, wake_latency_ns, execution_ns, overrun, false);
    }

    /// Records one tick, a planning tick or a control-only one.
    pub fn record_tick(
        &mut self,
        period_ns: Option<u64>,
        wake_latency_ns: u64,
        execution_ns: u64,
        overrun: bool,
        planning: bool,
    ) {
        if let Some(period) = period_ns {
            self.period.saturating_record(period.max(1));
        }
        self.wake_latency.saturating_record(wake_latency_ns.max(1));
        self.execution.saturating_record(execution_ns.max(1));
        if planning {
            self.execution_planning.saturating_record(execution_ns.max(1));
        } else {
            self.execution_control.saturating_record(execution_ns.max(1));
        }
        self.ticks += 1;
        self.overruns += u64::from(overrun);
    }

    /// Records the age of the scan behind a published command.
    pub fn record_frame_age(&mut self, age_ns: u64) {
        self.frame_age.saturating_record(age_ns.max(1));
    }

    /// One log line: `ticks`, overruns, and p50/p99/max of each histogram in microseconds.
    pub fn log_line(&self) -> String {
        self.to_string()
    }

    /// The statistics as numbers, for the run report.
    pub fn numbers(&self) -> LoopStatsNumbers {
        let us = |histogram: &Histogram<u64>| {
            let s = summary(histogram);
            [s.p50_ns, s.p99_ns, s.max_ns].map(|ns| ns as f64 * 1e-3)
        };
        LoopStatsNumbers {
            ticks: self.ticks,
            overruns: self.overruns,
            skipped_periods: self.skipped_periods,
            period_us: us(&self.period),
            wake_latency_us: us(&self.wake_latency),
            execution_us: us(&self.execution),
            execution_control_us: us(&self.execution_control),
            execution_planning_us: us(&self.execution_planning),
            frame_age_us: us(&self.frame_age),
        }
    }
}

impl std::fmt::Display for LoopStats {
    /// Writes straight to the formatter (no intermediate strings), so the loop can log a
    /// line without allocating.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let us = |f: &mut std::fmt::Formatter<'_>, s: LatencySummary| {
            write!(
                f,
                "{:.0}/{:.0}/{:.0}",
                s.p50_ns as f64 * 1e-3,
                s.p99_ns as f64 * 1e-3,
                s.max_ns as f64 * 1e-3
            )
        };
        write!(
            f,
            "ticks {} overruns {} skipped {} | period ",
            self.ticks, self.overruns, self.skipped_periods
        )?;
        us(f, summary(&self.period))?;
        f.write_str(" | wake ")?;
        us(f, summary(&self.wake_latency))?;
        f.write_str(" | exec control ")?;
        us(f, summary(&self.execution_control))?;
        f.write_str(" planning ")?;
        us(f, summary(&self.execution_planning))?;
        f.write_str(" | scan age at cmd ")?;
        us(f, summary(&self.frame_age))?;
        f.write_str(" µs p50/p99/max")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summaries_report_percentiles_and_the_maximum_not_a_mean() {
        let mut stats = LoopStats::new();
        for i in 0..1000u64 {
            stats.record(Some(50_000_000), 100_000 + i, 200_000, false);
        }
        stats.record(Some(50_000_000), 5_000_000, 200_000, true);
        let wake = summary(&stats.wake_latency);
        assert!(wake.p50_ns > 400_000 / 4 && wake.p50_ns < 700_000);
        assert!(
            wake.max_ns >= 4_990_000,
            "the one stall shows in the max: {wake:?}"
        );
        assert!(wake.p99_ns < 1_200_000, "one stall in 1001 does not move the p99");
        assert_eq!((stats.ticks, stats.overruns), (1001, 1));
        // The run report's numbers are the same summaries, in microseconds.
        let numbers = stats.numbers();
        assert_eq!((numbers.ticks, numbers.overruns), (1001, 1));
        assert_eq!(numbers.wake_latency_us[2], wake.max_ns as f64 * 1e-3);
        assert_eq!(numbers.period_us[0], summary(&stats.period).p50_ns as f64 * 1e-3);
        let json = serde_json::to_value(numbers).unwrap();
        assert!(json["execution_control_us"][1].is_number(), "{json}");
    }
}
