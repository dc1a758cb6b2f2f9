//! The safety layer the runtime applies after whatever produced a command: a stop when a scan
//! point enters the footprint plus a stop margin in the direction of travel, and a stop when the
//! scan or the pose is too old.
//!
//! Both are separate from the follower so the runtime applies them to every command (follower,
//! teleoperation, an action's own motion) in the same way.

use core::fmt;

use crate::limits::VelocityCommand;
use crate::scan::{LaserScan, ScanError};
use crate::time::Stamp;

/// Parameters of the [`SafetyStop`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetyStopParams {
    /// Radius of the robot's (circular) footprint, metres.
    pub robot_radius: f64,
    /// Length the footprint is swept ahead when moving, at standstill, metres.
    pub stop_margin: f64,
    /// Deceleration the base is assumed to brake with, m/s²: the sweep grows by the braking
    /// distance `vx² / (2 · braking_decel)`, so a faster robot stops earlier.
    pub braking_decel: f64,
}

impl Default for SafetyStopParams {
    /// A 0.22 m footprint, 0.10 m margin, 1 m/s² braking.
    fn default() -> Self {
        Self {
            robot_radius: 0.22,
            stop_margin: 0.10,
            braking_decel: 1.0,
        }
    }
}

/// Why a command was replaced by a stop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StopReason {
    /// A scan point lies in the footprint swept ahead by the stop distance.
    ObstacleInStopZone {
        /// Index of the first such beam.
        beam: usize,
        /// Its range, metres.
        range: f64,
    },
    /// The scan's header is unusable.
    InvalidScan(ScanError),
    /// An input is older than its limit.
    Stale(StaleInput),
    /// The command itself is not finite.
    NonFiniteCommand,
}

impl fmt::Display for StopReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StopReason::ObstacleInStopZone { beam, range } => {
                write!(f, "obstacle in the stop zone (beam {beam}, {range:.3} m)")
            }
            StopReason::InvalidScan(error) => write!(f, "invalid scan: {error}"),
            StopReason::Stale(stale) => write!(f, "{stale}"),
            StopReason::NonFiniteCommand => f.write_str("command is not finite"),
        }
    }
}

/// Replaces a command by a stop when it would drive the footprint into a scan point.
///
/// The stop zone is the robot's disc swept along its forward axis by
/// `stop_margin + vx² / (2 · braking_decel)`, ahead of the disc's centre only: a point beside or
/// behind the centre moves away as the robot drives forward. So an obstacle alongside the robot
/// (a wall it passes at a few centimetres, the sides of a passage) does not stop it, while one
/// ahead inside the stopping distance does. Ranges are read as their neighbours corroborate
/// them ([`LaserScan::corroborated_range`]): in a passage 2 cm wider than the robot on each side
/// the laser's noise (σ ≈ 1 cm) put single beams of its sides inside the footprint in almost
/// every scan. The zone's radius is the footprint's, never more: a wider zone would stop the
/// robot in the narrowest passages the planner plans through (2 cm per side). Turning in place never moves a circular footprint, so a command with
/// `vx = 0` passes whatever the scan shows. The stop is immediate (no deceleration ramp): the
/// base's own braking is the physical limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetyStop {
    params: SafetyStopParams,
}

impl SafetyStop {
    /// A stop with these parameters.
    pub fn new(params: SafetyStopParams) -> Self {
        Self { params }
    }

    /// The parameters.
    pub fn params(&self) -> &SafetyStopParams {
        &self.params
    }

    /// Length of the sweep ahead of the footprint's centre for forward speed `vx`, metres.
    pub fn stop_distance(&self, vx: f64) -> f64 {
        let decel = self.params.braking_decel.max(1e-6);
        self.params.stop_margin + vx.max(0.0).powi(2) / (2.0 * decel)
    }

    /// `Ok(())` when `command` may be sent given `scan`; the reason to stop otherwise.
    pub fn check(&self, scan: &LaserScan<'_>, command: VelocityCommand) -> Result<(), StopReason> {
        if !command.is_finite() {
            return Err(StopReason::NonFiniteCommand);
        }
        if command.vx <= 0.0 {
            return Ok(());
        }
        scan.validate().map_err(StopReason::InvalidScan)?;
        let radius = self.params.robot_radius;
        let length = self.stop_distance(command.vx);
        let radius_squared = radius * radius;
        let mut hit: Option<(usize, f64)> = None;
        scan.for_each_corroborated_point(length + radius, |beam, range, point| {
            // Driving forward only moves the footprint away from a point beside or behind its
            // centre: a wall alongside, noise and all, must not stop the robot in a passage.
            if hit.is_some() || point.x <= 0.0 {
                return;
            }
            // Distance from the point to the segment from the centre to `length` ahead.
            let along = point.x.min(length);
            let dx = point.x - along;
            if dx * dx + point.y * point.y < radius_squared {
                hit = Some((beam, range));
            }
        });
        match hit {
            Some((beam, range)) => Err(StopReason::ObstacleInStopZone { beam, range }),
            None => Ok(()),
        }
    }

    /// `command`, or a stop and its reason.
    pub fn apply(
        &self,
        scan: &LaserScan<'_>,
        command: VelocityCommand,
    ) -> (VelocityCommand, Option<StopReason>) {
        match self.check(scan, command) {
            Ok(()) => (command, None),
            Err(reason) => (VelocityCommand::ZERO, Some(reason)),
        }
    }
}

/// Which input is too old, and how old it is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StaleInput {
    /// The newest scan is older than `max_scan_age`.
    Scan {
        /// Its age, seconds.
        age: f64,
    },
    /// The newest pose is older than `max_pose_age`.
    Pose {
        /// Its age, seconds.
        age: f64,
    },
}

impl fmt::Display for StaleInput {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StaleInput::Scan { age } => write!(f, "scan is {age:.3} s old"),
            StaleInput::Pose { age } => write!(f, "pose is {age:.3} s old"),
        }
    }
}

/// Age limits of the inputs the control loop acts on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InputFreshness {
    /// Oldest scan acted on, seconds.
    pub max_scan_age: f64,
    /// Oldest pose acted on, seconds.
    pub max_pose_age: f64,
}

impl Default for InputFreshness {
    /// 0.25 s for both: two to three periods of a 10 Hz sensor.
    fn default() -> Self {
        Self {
            max_scan_age: 0.25,
            max_pose_age: 0.25,
        }
    }
}

impl InputFreshness {
    /// `Ok(())` when both inputs are young enough at `now`; the scan is checked first. A stamp
    /// later than `now` has age 0.
    pub fn check(&self, now: Stamp, scan_stamp: Stamp, pose_stamp: Stamp) -> Result<(), StaleInput> {
        let scan_age = now.seconds_since(scan_stamp);
        if scan_age > self.max_scan_age {
            return Err(StaleInput::Scan { age: scan_age });
        }
        let pose_age = now.seconds_since(pose_stamp);
        if pose_age > self.max_pose_age {
            return Err(StaleInput::Pose { age: pose_age });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 360-beam scan over the full circle with every beam at 10 m except beams `beam - 1` to
    /// `beam + 1` at `range`: an obstacle three beams wide, as wide as the corroborated ranges
    /// need to see it.
    fn scan_with(ranges: &mut [f32; 360], beam: usize, range: f32) -> LaserScan<'_> {
        ranges.fill(10.0);
        ranges[beam - 1..=beam + 1].fill(range);
        LaserScan {
            angle_min: -core::f64::consts::PI,
            angle_increment: core::f64::consts::TAU / 360.0,
            range_min: 0.02,
            range_max: 20.0,
            ranges,
        }
    }

    const AHEAD: usize = 180;
    const LEFT: usize = 270;

    #[test]
    fn point_ahead_within_stop_distance_stops_forward_motion() {
        let stop = SafetyStop::new(SafetyStopParams::default());
        let mut ranges = [0.0; 360];
        // 0.30 m ahead: inside 0.22 + 0.10 at standstill speed.
        let scan = scan_with(&mut ranges, AHEAD, 0.30);
        let err = stop.check(&scan, VelocityCommand::new(0.05, 0.0)).unwrap_err();
        assert!(matches!(err, StopReason::ObstacleInStopZone { beam, .. } if beam.abs_diff(AHEAD) <= 1));
        // Turning in place is allowed.
        assert_eq!(stop.check(&scan, VelocityCommand::new(0.0, 1.0)), Ok(()));
    }

    #[test]
    fn stop_distance_grows_with_speed() {
        let stop = SafetyStop::new(SafetyStopParams::default());
        let mut ranges = [0.0; 360];
        // 0.40 m ahead: clear when creeping (0.10 + 0.22), inside the sweep at 0.5 m/s (0.10 + 0.125 + 0.22).
        let scan = scan_with(&mut ranges, AHEAD, 0.40);
        assert_eq!(stop.check(&scan, VelocityCommand::new(0.05, 0.0)), Ok(()));
        assert!(stop.check(&scan, VelocityCommand::new(0.5, 0.0)).is_err());
    }

    #[test]
    fn wall_alongside_does_not_stop() {
        let stop = SafetyStop::new(SafetyStopParams::default());
        let mut ranges = [0.0; 360];
        // 0.24 m to the left: outside the 0.22 m footprint, beside the sweep.
        let scan = scan_with(&mut ranges, LEFT, 0.24);
        assert_eq!(stop.check(&scan, VelocityCommand::new(0.5, 0.0)), Ok(()));
        let (command, reason) = stop.apply(&scan, VelocityCommand::new(0.5, 0.3));
        assert_eq!((command, reason), (VelocityCommand::new(0.5, 0.3), None));
    }

    #[test]
    fn point_beside_or_behind_the_centre_does_not_stop_forward_motion() {
        let stop = SafetyStop::new(SafetyStopParams::default());
        let mut ranges = [0.0; 360];
        // Inside the footprint, 0.20 m to the left and a little behind (a passage's side read short by the noise):
        // driving forward moves away from it.
        let scan = scan_with(&mut ranges, LEFT + 2, 0.20);
        assert_eq!(stop.check(&scan, VelocityCommand::new(0.3, 0.0)), Ok(()));
        // Behind and to the left.
        let scan = scan_with(&mut ranges, LEFT + 30, 0.20);
        assert_eq!(stop.check(&scan, VelocityCommand::new(0.3, 0.0)), Ok(()));
        // Ahead and to the left, inside the footprint's sweep: a stop.
        let scan = scan_with(&mut ranges, LEFT - 30, 0.20);
        assert!(stop.check(&scan, VelocityCommand::new(0.3, 0.0)).is_err());
    }

    #[test]
    fn one_short_beam_is_noise_three_are_an_obstacle() {
        let stop = SafetyStop::new(SafetyStopParams::default());
        let mut ranges = [10.0f32; 360];
        fn scan(ranges: &[f32; 360]) -> LaserScan<'_> {
            LaserScan {
                angle_min: -core::f64::consts::PI,
                angle_increment: core::f64::consts::TAU / 360.0,
                range_min: 0.02,
                range_max: 20.0,
                ranges,
            }
        }
        let forward = VelocityCommand::new(0.2, 0.0);
        // Two beams straight ahead read 0.25 m: fewer than three of five, not an obstacle.
        ranges[AHEAD] = 0.25;
        ranges[AHEAD + 2] = 0.25;
        assert_eq!(stop.check(&scan(&ranges), forward), Ok(()));
        // A third one between them: something is there.
        ranges[AHEAD + 1] = 0.25;
        assert!(stop.check(&scan(&ranges), forward).is_err());
    }

    #[test]
    fn invalid_scan_or_command_stops() {
        let stop = SafetyStop::new(SafetyStopParams::default());
        let mut ranges = [0.0; 360];
        let mut scan = scan_with(&mut ranges, AHEAD, 5.0);
        assert_eq!(
            stop.check(&scan, VelocityCommand::new(f64::NAN, 0.0)),
            Err(StopReason::NonFiniteCommand)
        );
        scan.angle_min = f64::INFINITY;
        assert_eq!(
            stop.apply(&scan, VelocityCommand::new(0.2, 0.0)),
            (
                VelocityCommand::ZERO,
                Some(StopReason::InvalidScan(ScanError::NonFiniteAngles))
            )
        );
    }

    #[test]
    fn stale_scan_or_pose_is_reported() {
        let freshness = InputFreshness::default();
        let now = Stamp::from_secs_f64(5.0);
        let fresh = Stamp::from_secs_f64(4.9);
        let old = Stamp::from_secs_f64(4.5);
        assert_eq!(freshness.check(now, fresh, fresh), Ok(()));
        assert!(
            matches!(freshness.check(now, old, fresh), Err(StaleInput::Scan { age }) if (age - 0.5).abs() < 1e-9)
        );
        assert!(matches!(
            freshness.check(now, fresh, old),
            Err(StaleInput::Pose { .. })
        ));
        // From the future: age 0.
        assert_eq!(freshness.check(now, Stamp::from_secs_f64(6.0), fresh), Ok(()));
    }

    /// A 1 081-beam 270° laser at `mount` (its pose in the base frame) looking at a wall across
    /// the base frame at `x = wall` (only beams that hit it within 10 m; the rest read ∞).
    fn wall_scan(mount: crate::math::Pose2, wall: f64, ranges: &mut [f32; 1081]) -> LaserScan<'_> {
        let span = 270f64.to_radians();
        let (angle_min, step) = (-0.5 * span, span / 1080.0);
        for (i, range) in ranges.iter_mut().enumerate() {
            let direction = mount.yaw + angle_min + i as f64 * step;
            let dx = direction.cos();
            let t = (wall - mount.position.x) / dx;
            *range = if dx > 1e-9 && t <= 10.0 {
                t as f32
            } else {
                f32::INFINITY
            };
        }
        LaserScan {
            angle_min,
            angle_increment: step,
            range_min: 0.02,
            range_max: 10.0,
            ranges,
        }
    }

    /// The farthest wall (1 mm steps) at which forward motion at `vx` is stopped, with the scan
    /// of a laser at `mount`, re-projected into the base frame when `reproject`.
    fn stop_wall_distance(mount: crate::math::Pose2, vx: f64, reproject: bool) -> f64 {
        let stop = SafetyStop::new(SafetyStopParams::default());
        let mut ranges = [0.0f32; 1081];
        let mut base = [0.0f32; 1081];
        let mut farthest = 0.0;
        for mm in 250..1200 {
            let wall = mm as f64 * 1e-3;
            let scan = wall_scan(mount, wall, &mut ranges);
            let stopped = if reproject {
                let (scan, _) = scan.reproject_into(mount, &mut base);
                stop.check(&scan, VelocityCommand::new(vx, 0.0)).is_err()
            } else {
                stop.check(&scan, VelocityCommand::new(vx, 0.0)).is_err()
            };
            if stopped {
                farthest = wall;
            }
        }
        farthest
    }

    #[test]
    fn mounted_laser_stops_at_the_centred_lasers_distance() {
        use crate::math::Pose2;
        let centred = stop_wall_distance(Pose2::new(0.0, 0.0, 0.0), 0.4, false);
        // 0.22 m + 0.10 m + 0.4² / 2 m = 0.40 m.
        assert!((centred - 0.40).abs() < 0.003, "{centred}");
        for mount in [
            Pose2::new(0.2, 0.0, 0.0),
            Pose2::new(0.2, 0.05, 0.4),
            Pose2::new(0.15, -0.1, -0.6),
        ] {
            let mounted = stop_wall_distance(mount, 0.4, true);
            assert!(
                (mounted - centred).abs() < 0.003,
                "{mount:?}: {mounted} vs {centred}"
            );
            // Ignoring the mounting stops 0.1–0.2 m off (a forward laser sees the wall nearer):
            // the test sees the transform.
            let ignored = stop_wall_distance(mount, 0.4, false);
            assert!(
                (ignored - centred).abs() > 0.1,
                "{mount:?}: ignored {ignored} vs {centred}"
            );
        }
    }
}
