//! ROS 2 stamps are wall-clock time (`builtin_interfaces/Time`, seconds since the Unix epoch);
//! astron's are `CLOCK_MONOTONIC`. The bridge rebases each stamp at the moment it handles the
//! message: a stamp `age` before the wall clock's now is `age` before the monotonic now. The
//! age is what both clocks agree on; a wall clock stepped by NTP between the sender's stamp and
//! our reading shows up as a wrong age, never as a frame from 1970.

use perception_bridge::ros2::msg::Time;

use crate::platform::os;

pub use crate::platform::os::wall_ns;

/// Both clocks, read back to back.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Now {
    /// `CLOCK_MONOTONIC`, ns.
    pub monotonic_ns: u64,
    /// Wall clock, ns since the epoch.
    pub wall_ns: u64,
}

impl Now {
    /// Reads both clocks.
    pub fn read() -> Self {
        Self {
            monotonic_ns: os::monotonic_ns(),
            wall_ns: wall_ns(),
        }
    }
}

/// A rebased stamp, and how it stood against the wall clock.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rebased {
    /// Stamped in the past (or now): the monotonic stamp.
    Past(u64),
    /// Stamped ahead of our wall clock by more than [`FUTURE_SLACK_NS`]: a sender whose clock
    /// is off. The frame is refused and counted (it would never go stale).
    Future,
    /// A zero stamp (a driver that does not stamp): taken as received now.
    Unstamped(u64),
}

/// How far ahead of our wall clock a stamp may be (two machines' clocks, NTP-synchronised).
pub const FUTURE_SLACK_NS: u64 = 50_000_000;

/// The monotonic stamp of a wall-clock `stamp` at `now`.
pub fn to_monotonic(stamp: &Time, now: Now) -> Rebased {
    match stamp.to_nanos() {
        None | Some(0) => Rebased::Unstamped(now.monotonic_ns),
        Some(wall) if wall > now.wall_ns + FUTURE_SLACK_NS => Rebased::Future,
        Some(wall) => Rebased::Past(now.monotonic_ns.saturating_sub(now.wall_ns.saturating_sub(wall))),
    }
}

/// The wall-clock time of a monotonic stamp at `now`.
pub fn to_wall(stamp_ns: u64, now: Now) -> Time {
    let age = now.monotonic_ns.saturating_sub(stamp_ns);
    Time::from_nanos(now.wall_ns.saturating_sub(age))
}

#[cfg(test)]
mod tests {
    use super::*;

    const NOW: Now = Now {
        monotonic_ns: 5_000_000_000,
        wall_ns: 1_700_000_000_000_000_000,
    };

    #[test]
    fn a_stamp_keeps_its_age_across_the_clocks() {
        let stamp = Time::from_nanos(NOW.wall_ns - 30_000_000);
        assert_eq!(
            to_monotonic(&stamp, NOW),
            Rebased::Past(NOW.monotonic_ns - 30_000_000)
        );
        let back = to_wall(NOW.monotonic_ns - 30_000_000, NOW);
        assert_eq!(back.to_nanos(), Some(NOW.wall_ns - 30_000_000));
    }

    #[test]
    fn future_and_unstamped_stamps_are_told_apart() {
        assert_eq!(
            to_monotonic(&Time::from_nanos(NOW.wall_ns + 1_000_000_000), NOW),
            Rebased::Future
        );
        assert_eq!(
            to_monotonic(&Time::default(), NOW),
            Rebased::Unstamped(NOW.monotonic_ns)
        );
        // Slightly ahead (clock skew within the slack): taken as now.
        assert_eq!(
            to_monotonic(&Time::from_nanos(NOW.wall_ns + 1_000), NOW),
            Rebased::Past(NOW.monotonic_ns)
        );
    }
}
