//! Where the control loop takes its time from: the monotonic clock on the robot, or a
//! recording's time base in replay.
//!
//! The loop asks a [`Clock`] for "now" and to wait for the next deadline, and nothing else, so
//! the same tick code runs against
//! - [`MonotonicClock`]: `CLOCK_MONOTONIC` and an absolute-deadline sleep (`astron run`);
//! - [`VirtualClock`]: a clock that jumps to each deadline without waiting (deterministic
//!   replay: the loop steps through a recording as fast as it computes, and every run sees the
//!   same sequence of "now");
//! - [`PacedClock`]: the recording's time base moving at wall-clock speed (replay at real
//!   time, for latency measurements against recorded frames).
//!
//! All three read nanoseconds in the time base of the frames' stamps: recordings store
//! monotonic stamps of the machine they were made on, and a replay clock starts at the
//! recording's first log time.

use crate::platform::os;

/// The loop's time: "now" and "wait until".
pub trait Clock {
    /// Now, nanoseconds in the time base of the frames' stamps.
    fn now_ns(&self) -> u64;
    /// Returns once [`Clock::now_ns`] reads at least `deadline_ns`; with `spin_ns > 0` a real
    /// clock busy-waits the last `spin_ns` of the wait.
    fn wait_until_ns(&mut self, deadline_ns: u64, spin_ns: u64);
}

/// `CLOCK_MONOTONIC`: the robot's clock.
#[derive(Debug, Clone, Copy, Default)]
pub struct MonotonicClock;

impl Clock for MonotonicClock {
    fn now_ns(&self) -> u64 {
        os::monotonic_ns()
    }

    fn wait_until_ns(&mut self, deadline_ns: u64, spin_ns: u64) {
        os::wait_until_ns(deadline_ns, spin_ns);
    }
}

/// A clock that only moves when the loop waits: waiting for a deadline sets "now" to it at
/// once. Deterministic: the loop sees the deadlines and nothing in between.
#[derive(Debug, Clone, Copy)]
pub struct VirtualClock {
    now_ns: u64,
}

impl VirtualClock {
    /// A virtual clock reading `start_ns`.
    pub fn starting_at(start_ns: u64) -> Self {
        Self { now_ns: start_ns }
    }
}

impl Clock for VirtualClock {
    fn now_ns(&self) -> u64 {
        self.now_ns
    }

    fn wait_until_ns(&mut self, deadline_ns: u64, _spin_ns: u64) {
        self.now_ns = self.now_ns.max(deadline_ns);
    }
}

/// The monotonic clock shifted into another time base (a recording's): it reads `start_ns`
/// when made and then advances with the wall clock; waits really sleep.
#[derive(Debug, Clone, Copy)]
pub struct PacedClock {
    /// Added (two's complement) to the monotonic clock.
    offset_ns: u64,
}

impl PacedClock {
    /// A paced clock reading `start_ns` now.
    pub fn starting_at(start_ns: u64) -> Self {
        Self {
            offset_ns: start_ns.wrapping_sub(os::monotonic_ns()),
        }
    }
}

impl Clock for PacedClock {
    fn now_ns(&self) -> u64 {
        os::monotonic_ns().wrapping_add(self.offset_ns)
    }

    fn wait_until_ns(&mut self, deadline_ns: u64, spin_ns: u64) {
        os::wait_until_ns(deadline_ns.wrapping_sub(self.offset_ns), spin_ns);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_virtual_clock_jumps_to_each_deadline_and_never_goes_back() {
        let mut clock = VirtualClock::starting_at(1_000);
        clock.wait_until_ns(51_000, 0);
        assert_eq!(clock.now_ns(), 51_000);
        clock.wait_until_ns(20_000, 0);
        assert_eq!(clock.now_ns(), 51_000);
    }

    #[test]
    fn a_paced_clock_reads_its_start_and_waits_in_its_own_time_base() {
        // A time base far from the machine's uptime, in both directions.
        for start in [5_000_000_000_000_000u64, 1_000] {
            let mut clock = PacedClock::starting_at(start);
            let first = clock.now_ns();
            assert!(first >= start && first - start < 1_000_000_000);
            clock.wait_until_ns(first + 2_000_000, 0);
            assert!(clock.now_ns() >= first + 2_000_000);
        }
    }
}
