//! A borrowed view of a planar laser scan in the robot frame.

use core::fmt;

use crate::math::Vec2;

/// A planar laser scan, borrowed: beam `i` points at `angle_min + i · angle_increment` radians
/// in the robot frame (x forward, y left) and measured `ranges[i]` metres from the robot's
/// centre. A laser mounted off-centre is converted by its driver (or the runtime) before the
/// controllers see it.
///
/// Beams whose range is not finite or lies outside `[range_min, range_max]` carry no obstacle
/// (REP-117's ±∞ and NaN readings, and readings the sensor itself calls invalid); they are
/// counted, not used.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaserScan<'a> {
    /// Angle of the first beam, radians.
    pub angle_min: f64,
    /// Angle between consecutive beams, radians (negative for a clockwise scan).
    pub angle_increment: f64,
    /// Shortest valid range, metres.
    pub range_min: f64,
    /// Longest valid range, metres.
    pub range_max: f64,
    /// One range per beam, metres.
    pub ranges: &'a [f32],
}

/// Why a scan's geometry is unusable. Individual bad ranges are never an error (they are
/// skipped and counted); only the header is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ScanError {
    /// `angle_min` or `angle_increment` is not finite.
    NonFiniteAngles,
    /// `range_min` or `range_max` is not finite, negative, or `range_min > range_max`.
    InvalidRangeLimits,
    /// The beams span more than one turn, so beams would overlap.
    SpanOverOneTurn,
}

impl fmt::Display for ScanError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ScanError::NonFiniteAngles => f.write_str("scan angles are not finite"),
            ScanError::InvalidRangeLimits => f.write_str("scan range limits are invalid"),
            ScanError::SpanOverOneTurn => f.write_str("scan spans more than one turn"),
        }
    }
}

impl core::error::Error for ScanError {}

impl LaserScan<'_> {
    /// Checks the header (angles and range limits).
    pub fn validate(&self) -> Result<(), ScanError> {
        if !self.angle_min.is_finite() || !self.angle_increment.is_finite() {
            return Err(ScanError::NonFiniteAngles);
        }
        if !self.range_min.is_finite()
            || !self.range_max.is_finite()
            || self.range_min < 0.0
            || self.range_min > self.range_max
        {
            return Err(ScanError::InvalidRangeLimits);
        }
        let span = self.angle_increment.abs() * self.ranges.len().saturating_sub(1) as f64;
        if span > core::f64::consts::TAU + 1e-9 {
            return Err(ScanError::SpanOverOneTurn);
        }
        Ok(())
    }

    /// True when beam range `range` is a measurement.
    pub fn is_valid_range(&self, range: f32) -> bool {
        let range = f64::from(range);
        range.is_finite() && range >= self.range_min && range <= self.range_max
    }

    /// Calls `visit(beam index, range, point_robot)` for every valid beam whose range is at
    /// most `max_range`, in beam order, and returns how many beams were invalid.
    ///
    /// Beam directions are advanced by rotating the previous one (one complex multiplication
    /// per beam instead of a sine and a cosine); over 1 081 beams the accumulated rounding is
    /// below 1e-12 rad.
    pub fn for_each_point(&self, max_range: f64, mut visit: impl FnMut(usize, f64, Vec2)) -> usize {
        let (step_sin, step_cos) = self.angle_increment.sin_cos();
        let mut direction = Vec2::from_angle(self.angle_min);
        let mut invalid = 0;
        for (index, &range) in self.ranges.iter().enumerate() {
            if !self.is_valid_range(range) {
                invalid += 1;
            } else {
                let range = f64::from(range);
                if range <= max_range {
                    visit(index, range, direction * range);
                }
            }
            direction = direction.rotated_by(step_sin, step_cos);
        }
        invalid
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scan(ranges: &[f32]) -> LaserScan<'_> {
        LaserScan {
            angle_min: -core::f64::consts::FRAC_PI_2,
            angle_increment: core::f64::consts::FRAC_PI_2,
            range_min: 0.05,
            range_max: 10.0,
            ranges,
        }
    }

    #[test]
    fn points_lie_along_their_beams_and_bad_ranges_are_counted() {
        let ranges = [1.0, f32::INFINITY, 2.0, f32::NAN, 0.01];
        let mut seen = [(0usize, Vec2::ZERO); 5];
        let mut count = 0;
        // Four beams a quarter turn apart, then one at 3π/2.
        let invalid = scan(&ranges).for_each_point(5.0, |index, _, point| {
            seen[count] = (index, point);
            count += 1;
        });
        assert_eq!(invalid, 3);
        assert_eq!(count, 2);
        assert_eq!(seen[0].0, 0);
        assert!(seen[0].1.distance(Vec2::new(0.0, -1.0)) < 1e-12);
        assert_eq!(seen[1].0, 2);
        assert!(seen[1].1.distance(Vec2::new(0.0, 2.0)) < 1e-12);
    }

    #[test]
    fn malformed_headers_are_rejected() {
        let ranges = [1.0; 4];
        assert_eq!(scan(&ranges).validate(), Ok(()));
        let mut bad = scan(&ranges);
        bad.angle_increment = f64::NAN;
        assert_eq!(bad.validate(), Err(ScanError::NonFiniteAngles));
        let mut bad = scan(&ranges);
        bad.range_min = 11.0;
        assert_eq!(bad.validate(), Err(ScanError::InvalidRangeLimits));
        let mut bad = scan(&ranges);
        bad.angle_increment = 3.0;
        assert_eq!(bad.validate(), Err(ScanError::SpanOverOneTurn));
    }
}
