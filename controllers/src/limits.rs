//! Velocity commands and the hard velocity and acceleration limits applied to them.

use crate::time::Stamp;

/// A body-frame velocity command for a differential-drive base (the `base/cmd_vel` payload's
/// numbers): forward speed and turn rate.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VelocityCommand {
    /// Forward speed, m/s (x of the robot frame).
    pub vx: f64,
    /// Turn rate, rad/s (counter-clockwise positive).
    pub wz: f64,
}

impl VelocityCommand {
    /// Standing still.
    pub const ZERO: VelocityCommand = VelocityCommand { vx: 0.0, wz: 0.0 };

    /// A command from its components.
    pub const fn new(vx: f64, wz: f64) -> Self {
        Self { vx, wz }
    }

    /// True when both components are finite.
    pub fn is_finite(&self) -> bool {
        self.vx.is_finite() && self.wz.is_finite()
    }
}

/// Hard limits of the base. The follower never drives backwards: `max_vx` bounds forward
/// speed and the lower bound is 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VelocityLimits {
    /// Largest forward speed, m/s.
    pub max_vx: f64,
    /// Largest turn rate magnitude, rad/s.
    pub max_wz: f64,
    /// Largest change of forward speed per second, m/s².
    pub max_ax: f64,
    /// Largest change of turn rate per second, rad/s².
    pub max_aw: f64,
    /// Longest time step the acceleration limit is applied over, seconds: the control period.
    /// After a longer gap (a stale input, a paused loop) and on the first call the command ramps
    /// as if one period had passed, instead of jumping; a loop running slower than this only
    /// accelerates more gently.
    pub max_dt: f64,
}

impl Default for VelocityLimits {
    /// A service robot in a café: 0.5 m/s, 1.2 rad/s, 1 m/s², 3 rad/s², a 20 Hz loop.
    fn default() -> Self {
        Self {
            max_vx: 0.5,
            max_wz: 1.2,
            max_ax: 1.0,
            max_aw: 3.0,
            max_dt: 0.05,
        }
    }
}

impl VelocityLimits {
    /// True when `command` is within the velocity limits (forward only), with a tolerance for
    /// rounding.
    pub fn admits(&self, command: VelocityCommand) -> bool {
        const TOLERANCE: f64 = 1e-9;
        command.is_finite()
            && command.vx >= -TOLERANCE
            && command.vx <= self.max_vx + TOLERANCE
            && command.wz.abs() <= self.max_wz + TOLERANCE
    }
}

/// Applies [`VelocityLimits`]: clamps the velocities and limits the change from the base's
/// current velocity to the acceleration limits over the time since the previous call.
///
/// The time step comes from the stamps, never from a configured rate: a repeated or
/// backwards stamp gives a step of 0 (no change allowed), a gap longer than `max_dt` counts as
/// `max_dt`. Non-finite wishes are replaced by a stop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VelocityLimiter {
    limits: VelocityLimits,
    previous: Option<Stamp>,
}

impl VelocityLimiter {
    /// A limiter that has not been called yet.
    pub fn new(limits: VelocityLimits) -> Self {
        Self {
            limits,
            previous: None,
        }
    }

    /// The limits applied.
    pub fn limits(&self) -> &VelocityLimits {
        &self.limits
    }

    /// Forgets the previous stamp; the next call ramps from `current` over `max_dt`.
    pub fn reset(&mut self) {
        self.previous = None;
    }

    /// The command closest to `wanted` that the limits allow, given the base's `current`
    /// velocity (the last command sent, or odometry) at time `now`.
    pub fn limit(
        &mut self,
        wanted: VelocityCommand,
        current: VelocityCommand,
        now: Stamp,
    ) -> VelocityCommand {
        let limits = &self.limits;
        let dt = match self.previous {
            Some(previous) => now.seconds_since(previous).min(limits.max_dt),
            None => limits.max_dt,
        };
        self.previous = Some(self.previous.map_or(now, |previous| previous.max(now)));
        let wanted = if wanted.is_finite() {
            wanted
        } else {
            VelocityCommand::ZERO
        };
        let current = if current.is_finite() {
            VelocityCommand::new(
                current.vx.clamp(0.0, limits.max_vx),
                current.wz.clamp(-limits.max_wz, limits.max_wz),
            )
        } else {
            VelocityCommand::ZERO
        };
        let vx = wanted.vx.clamp(0.0, limits.max_vx);
        let wz = wanted.wz.clamp(-limits.max_wz, limits.max_wz);
        let dv = limits.max_ax * dt;
        let dw = limits.max_aw * dt;
        VelocityCommand {
            vx: vx
                .clamp(current.vx - dv, current.vx + dv)
                .clamp(0.0, limits.max_vx),
            wz: wz
                .clamp(current.wz - dw, current.wz + dw)
                .clamp(-limits.max_wz, limits.max_wz),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn acceleration_is_limited_by_stamp_difference() {
        let mut limiter = VelocityLimiter::new(VelocityLimits::default());
        let t0 = Stamp::from_secs_f64(10.0);
        // First call: one period (max_dt, 50 ms): at most 0.05 m/s and 0.15 rad/s.
        let first = limiter.limit(VelocityCommand::new(5.0, -5.0), VelocityCommand::ZERO, t0);
        assert!((first.vx - 0.05).abs() < 1e-12 && (first.wz + 0.15).abs() < 1e-12);
        // 30 ms later: +0.03 m/s and -0.09 rad/s.
        let t1 = Stamp::from_secs_f64(10.03);
        let second = limiter.limit(VelocityCommand::new(5.0, -5.0), first, t1);
        assert!((second.vx - 0.08).abs() < 1e-9);
        assert!((second.wz + 0.24).abs() < 1e-9);
        // After a 2 s gap: still one period's worth.
        let t2 = Stamp::from_secs_f64(12.03);
        let third = limiter.limit(VelocityCommand::new(5.0, -5.0), second, t2);
        assert!((third.vx - 0.13).abs() < 1e-9);
        // The same stamp again: no time passed, no change allowed.
        let same = limiter.limit(VelocityCommand::ZERO, second, t1);
        assert_eq!(same, second);
        // A stamp from the past is treated like the same stamp.
        let back = limiter.limit(VelocityCommand::ZERO, second, t0);
        assert_eq!(back, second);
    }

    #[test]
    fn non_finite_wishes_become_a_ramped_stop() {
        let mut limiter = VelocityLimiter::new(VelocityLimits::default());
        let current = VelocityCommand::new(0.5, 1.0);
        let out = limiter.limit(
            VelocityCommand::new(f64::NAN, 0.0),
            current,
            Stamp::from_secs_f64(1.0),
        );
        assert!(out.is_finite());
        assert!((out.vx - 0.45).abs() < 1e-12);
        assert!((out.wz - 0.85).abs() < 1e-12);
        assert!(VelocityLimits::default().admits(out));
        assert!(!VelocityLimits::default().admits(VelocityCommand::new(-0.1, 0.0)));
    }
}
