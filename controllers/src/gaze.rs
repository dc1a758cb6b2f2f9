//! Gaze control: where to look (the gaze point of eq. 4.13) and a proportional pan controller
//! with pan limits and a rate limit.

use crate::math::{wrap_angle, Vec2};
use crate::time::Stamp;

/// Reliability below which a person counts as reliability `MIN_GAZE_RELIABILITY` in
/// [`gaze_point`]: eq. 4.13 weighs each person by `1 / rᵢ`, which is unbounded at `rᵢ = 0`.
pub const MIN_GAZE_RELIABILITY: f64 = 1e-3;

/// A person to look at: where, and how reliably they are recognised.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GazeTarget {
    /// Position (any frame; the gaze point comes out in the same frame), metres.
    pub point: Vec2,
    /// Recognition reliability rᵢ in [0, 1].
    pub reliability: f64,
}

/// The gaze point of eq. 4.13: `Σ (pᵢ / rᵢ) / Σ (1 / rᵢ)`, the positions weighted by the inverse
/// of their recognition reliability, so the camera turns towards the people it knows least.
///
/// Degenerate input has a defined answer: a reliability at or below [`MIN_GAZE_RELIABILITY`]
/// (including 0 and negative values) counts as that minimum, so an unrecognised person
/// dominates without dividing by zero; targets with a non-finite position or reliability are
/// skipped; `None` when no target is left.
///
/// ```
/// use controllers::gaze::{gaze_point, GazeTarget};
/// use controllers::math::Vec2;
///
/// let people = [
///     GazeTarget { point: Vec2::new(2.0, 0.0), reliability: 0.9 },
///     GazeTarget { point: Vec2::new(0.0, 2.0), reliability: 0.1 },
/// ];
/// let gaze = gaze_point(&people).unwrap();
/// assert!(gaze.y > 1.5); // mostly towards the poorly recognised person
/// ```
pub fn gaze_point(targets: &[GazeTarget]) -> Option<Vec2> {
    let mut weighted = Vec2::ZERO;
    let mut total = 0.0;
    for target in targets {
        if !target.point.is_finite() || !target.reliability.is_finite() {
            continue;
        }
        let weight = 1.0 / target.reliability.max(MIN_GAZE_RELIABILITY);
        weighted += target.point * weight;
        total += weight;
    }
    (total > 0.0).then(|| weighted * (1.0 / total))
}

/// Parameters of the [`GazeController`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GazeParams {
    /// Pan rate per radian of pan error, 1/s.
    pub gain: f64,
    /// Smallest pan angle (rightmost), radians, robot frame.
    pub min_pan: f64,
    /// Largest pan angle (leftmost), radians.
    pub max_pan: f64,
    /// Largest pan rate, rad/s.
    pub max_rate: f64,
    /// Longest time step integrated at once, seconds (as [`crate::limits::VelocityLimits::max_dt`]).
    pub max_dt: f64,
}

impl Default for GazeParams {
    /// ±2 rad pan (a typical RGB-D head), gain 3/s, 1.5 rad/s.
    fn default() -> Self {
        Self {
            gain: 3.0,
            min_pan: -2.0,
            max_pan: 2.0,
            max_rate: 1.5,
            max_dt: 0.05,
        }
    }
}

/// The pan command for the head driver (`camera/gaze`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GazeCommand {
    /// Pan angle to move to, radians, robot frame; always within the pan limits.
    pub pan: f64,
    /// Pan rate of this step, rad/s; always within the rate limit.
    pub rate: f64,
    /// True when the wanted pan lies outside the limits and was clamped.
    pub saturated: bool,
}

/// Proportional pan control: each step the pan moves towards the direction of the gaze point
/// by `gain · error · dt`, at most `max_rate · dt`, and stays within `[min_pan, max_pan]`.
/// Without a gaze point the pan holds. The pan state is the controller's own command (the head
/// driver follows it); `dt` comes from the stamps as in [`crate::limits::VelocityLimiter`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GazeController {
    params: GazeParams,
    pan: f64,
    previous: Option<Stamp>,
}

impl GazeController {
    /// A controller looking straight ahead (pan 0, clamped into the limits).
    pub fn new(params: GazeParams) -> Self {
        Self {
            params,
            pan: 0.0f64.clamp(params.min_pan, params.max_pan.max(params.min_pan)),
            previous: None,
        }
    }

    /// The current pan command, radians.
    pub fn pan(&self) -> f64 {
        self.pan
    }

    /// One step at `now` towards `gaze_point_robot` (robot frame; `None` holds the pan).
    pub fn step(&mut self, now: Stamp, gaze_point_robot: Option<Vec2>) -> GazeCommand {
        let params = self.params;
        let dt = match self.previous {
            Some(previous) => now.seconds_since(previous).min(params.max_dt),
            None => 0.0,
        };
        self.previous = Some(self.previous.map_or(now, |previous| previous.max(now)));
        let (min_pan, max_pan) = (params.min_pan, params.max_pan.max(params.min_pan));
        let target = gaze_point_robot.filter(|p| p.is_finite() && p.norm_squared() > 0.0);
        let Some(target) = target else {
            return GazeCommand {
                pan: self.pan,
                rate: 0.0,
                saturated: false,
            };
        };
        let wanted = target.angle();
        let clamped = wanted.clamp(min_pan, max_pan);
        // The pan axis does not wrap: the error is a plain difference within the limits.
        let error = clamped - self.pan;
        let rate = (params.gain * error).clamp(-params.max_rate, params.max_rate);
        let mut pan = self.pan + rate * dt;
        // Never overshoot the wanted pan within one step.
        if (pan - clamped) * (self.pan - clamped) < 0.0 {
            pan = clamped;
        }
        let pan = pan.clamp(min_pan, max_pan);
        let actual_rate = if dt > 0.0 { (pan - self.pan) / dt } else { 0.0 };
        self.pan = pan;
        GazeCommand {
            pan,
            rate: actual_rate,
            saturated: wrap_angle(wanted - clamped).abs() > 1e-12,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaze_point_weights_by_inverse_reliability() {
        let targets = [
            GazeTarget {
                point: Vec2::new(0.0, 0.0),
                reliability: 0.5,
            },
            GazeTarget {
                point: Vec2::new(3.0, 0.0),
                reliability: 0.25,
            },
        ];
        // Weights 2 and 4: (0·2 + 3·4) / 6 = 2.
        let gaze = gaze_point(&targets).unwrap();
        assert!((gaze.x - 2.0).abs() < 1e-12 && gaze.y.abs() < 1e-12);
    }

    #[test]
    fn gaze_point_guards_zero_and_bad_reliabilities() {
        assert_eq!(gaze_point(&[]), None);
        let targets = [
            GazeTarget {
                point: Vec2::new(1.0, 0.0),
                reliability: 0.0,
            },
            GazeTarget {
                point: Vec2::new(0.0, 1.0),
                reliability: -2.0,
            },
            GazeTarget {
                point: Vec2::new(5.0, 5.0),
                reliability: f64::NAN,
            },
            GazeTarget {
                point: Vec2::new(f64::INFINITY, 0.0),
                reliability: 0.5,
            },
        ];
        // The two non-positive reliabilities count equally; the bad targets are skipped.
        let gaze = gaze_point(&targets).unwrap();
        assert!((gaze.x - 0.5).abs() < 1e-12 && (gaze.y - 0.5).abs() < 1e-12);
        assert_eq!(
            gaze_point(&[GazeTarget {
                point: Vec2::new(1.0, 1.0),
                reliability: f64::INFINITY
            }]),
            None
        );
    }

    #[test]
    fn pan_moves_proportionally_within_rate_and_limits() {
        let params = GazeParams::default();
        let mut gaze = GazeController::new(params);
        let mut now = 0.0;
        let first = gaze.step(Stamp::from_secs_f64(now), Some(Vec2::new(1.0, 1.0)));
        assert_eq!(first.pan, 0.0); // no time has passed yet
        let mut previous = 0.0;
        let target = core::f64::consts::FRAC_PI_4;
        for _ in 0..100 {
            now += 0.05;
            let command = gaze.step(Stamp::from_secs_f64(now), Some(Vec2::new(1.0, 1.0)));
            assert!(command.rate.abs() <= params.max_rate + 1e-9);
            assert!(command.pan >= previous - 1e-12 && command.pan <= target + 1e-12);
            previous = command.pan;
        }
        assert!((previous - target).abs() < 1e-6);
        // Far behind to the left: clamped at the limit, saturated.
        let mut last = gaze.step(Stamp::from_secs_f64(now), Some(Vec2::new(-1.0, 0.01)));
        for _ in 0..100 {
            now += 0.05;
            last = gaze.step(Stamp::from_secs_f64(now), Some(Vec2::new(-1.0, 0.01)));
            assert!(last.pan <= params.max_pan);
        }
        assert!(last.saturated);
        assert!((last.pan - params.max_pan).abs() < 1e-4);
        // No target: hold.
        now += 0.05;
        let held = gaze.step(Stamp::from_secs_f64(now), None);
        assert_eq!(held.pan, last.pan);
        assert_eq!(held.rate, 0.0);
    }
}
