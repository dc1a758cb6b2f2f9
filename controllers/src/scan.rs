//! A borrowed view of a planar laser scan in the robot frame.

use core::fmt;

use crate::math::Vec2;

/// Beams whose median is a beam's [`LaserScan::corroborated_range`]: the beam and two on either
/// side.
pub const CORROBORATION_WINDOW: usize = 5;

/// A planar laser scan, borrowed: beam `i` points at `angle_min + i · angle_increment` radians
/// in the robot frame (x forward, y left) and measured `ranges[i]` metres from the robot's
/// centre. A laser mounted off-centre is converted first ([`LaserScan::reproject_into`], which
/// the runtime applies with the configured `base_link → laser` mounting, REP-105).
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

    /// The range of beam `index` as its neighbours corroborate it: the median of the
    /// [`CORROBORATION_WINDOW`] beams centred on it, an invalid range counting as nothing seen
    /// (+∞) and a beam missing beyond either end of the scan as the beam itself; +∞ when fewer
    /// than half of them see something.
    ///
    /// A range reads nearer than the truth only where at least three of five neighbouring
    /// beams agree, so the noise of single beams (σ ≈ 1 cm for a Hokuyo UTM-30LX) no longer
    /// makes the sides of a passage look a few centimetres nearer in every scan: with Gaussian
    /// noise the median of five falls 2σ short about as often as one beam falls 3.7σ short.
    /// What it gives up: an obstacle that fewer than three beams hit (narrower than two beam
    /// spacings, 4 mm at 0.5 m for 0.25° beams) is not seen.
    ///
    /// # Panics
    ///
    /// When `index` is not a beam of the scan.
    pub fn corroborated_range(&self, index: usize) -> f32 {
        const HALF: usize = CORROBORATION_WINDOW / 2;
        let value = |beam: usize| {
            let range = self.ranges[beam];
            if self.is_valid_range(range) {
                range
            } else {
                f32::INFINITY
            }
        };
        let own = value(index);
        let mut window = [own; CORROBORATION_WINDOW];
        for (slot, offset) in window.iter_mut().zip(0..CORROBORATION_WINDOW) {
            let beam = (index + offset).checked_sub(HALF);
            if let Some(beam) = beam.filter(|&beam| beam < self.ranges.len()) {
                *slot = value(beam);
            }
        }
        // Insertion sort of five: no allocation, a handful of comparisons.
        for i in 1..CORROBORATION_WINDOW {
            let mut j = i;
            while j > 0 && window[j - 1] > window[j] {
                window.swap(j - 1, j);
                j -= 1;
            }
        }
        window[HALF]
    }

    /// [`corroborated_range`](Self::corroborated_range) when it is at most `max_range`, else
    /// `None`; cheaper where most beams reach farther (the median is at most `max_range` exactly
    /// when at least three of the five beams are, which is counted first).
    ///
    /// # Panics
    ///
    /// When `index` is not a beam of the scan.
    #[inline]
    pub fn corroborated_range_within(&self, index: usize, max_range: f32) -> Option<f32> {
        const HALF: usize = CORROBORATION_WINDOW / 2;
        let from = index.saturating_sub(HALF);
        let to = (index + HALF).min(self.ranges.len() - 1);
        let own = self.ranges[index];
        // A missing neighbour stands for the beam itself.
        let missing = CORROBORATION_WINDOW - (to - from + 1);
        let near = |range: f32| usize::from(range <= max_range && self.is_valid_range(range));
        let count: usize =
            self.ranges[from..=to].iter().map(|&r| near(r)).sum::<usize>() + missing * near(own);
        if count * 2 > CORROBORATION_WINDOW {
            Some(self.corroborated_range(index))
        } else {
            None
        }
    }

    /// Calls `visit(beam index, corroborated range)` for every beam whose
    /// [`corroborated_range`](Self::corroborated_range) is at most `max_range`, in beam order.
    ///
    /// One pass with a sliding count of the beams within `max_range`: the median is at most
    /// `max_range` exactly when three of the five are, so the five are only sorted for beams
    /// where that holds (a few near ones in a café scan; computing every median cost 15 µs a
    /// 1 081-beam scan).
    pub fn for_each_corroborated(&self, max_range: f32, mut visit: impl FnMut(usize, f32)) {
        const HALF: usize = CORROBORATION_WINDOW / 2;
        let count = self.ranges.len();
        if count < CORROBORATION_WINDOW {
            for index in 0..count {
                if let Some(range) = self.corroborated_range_within(index, max_range) {
                    visit(index, range);
                }
            }
            return;
        }
        let near = |beam: usize| {
            let range = self.ranges[beam];
            u8::from(range <= max_range && self.is_valid_range(range))
        };
        for index in 0..HALF {
            if let Some(range) = self.corroborated_range_within(index, max_range) {
                visit(index, range);
            }
        }
        // Bits 0–4: beams index + 2 down to index − 2 are within `max_range`.
        let mut window: u8 = 0;
        for beam in 0..CORROBORATION_WINDOW - 1 {
            window = (window << 1) | near(beam);
        }
        for index in HALF..count - HALF {
            window = ((window << 1) | near(index + HALF)) & 0b1_1111;
            if window.count_ones() as usize * 2 > CORROBORATION_WINDOW {
                let range = self.corroborated_range(index);
                if range <= max_range {
                    visit(index, range);
                }
            }
        }
        for index in count - HALF..count {
            if let Some(range) = self.corroborated_range_within(index, max_range) {
                visit(index, range);
            }
        }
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

impl LaserScan<'_> {
    /// As [`for_each_point`](Self::for_each_point) with each beam's
    /// [`corroborated_range`](Self::corroborated_range); returns how many beams were invalid
    /// (by their own range).
    pub fn for_each_corroborated_point(
        &self,
        max_range: f64,
        mut visit: impl FnMut(usize, f64, Vec2),
    ) -> usize {
        let invalid = self
            .ranges
            .iter()
            .filter(|&&range| !self.is_valid_range(range))
            .count();
        self.for_each_corroborated(max_range as f32, |index, range| {
            let range = f64::from(range);
            if range <= max_range {
                let angle = self.angle_min + index as f64 * self.angle_increment;
                visit(index, range, Vec2::from_angle(angle) * range);
            }
        });
        invalid
    }
}

/// Consecutive beams whose points lie closer than this are one surface when a scan is
/// re-projected: the bins between them are filled, metres.
pub const REPROJECT_SURFACE_GAP: f64 = 0.10;

impl LaserScan<'_> {
    /// The scan as a laser at the base centre would have measured it: every valid beam's point
    /// is moved from the laser frame into the base frame by `mount` (the laser's pose in
    /// `base_link`: REP-105 `base_link → laser`), and each bin of the same angular layout
    /// (`angle_min`, `angle_increment`, beam count) keeps the nearest point that falls into it,
    /// written into `out` (at least as long as `self.ranges`; invalid bins read `+∞`). Two
    /// consecutive valid points nearer each other than [`REPROJECT_SURFACE_GAP`] are one
    /// surface, and the bins between them get the nearer range, so a surface seen from
    /// further away (a forward laser looking back) leaves no holes. Points outside the layout's
    /// span are dropped (returned as a count). Valid ranges of the result: `[0, range_max +
    /// offset]`. Allocation-free.
    pub fn reproject_into<'out>(
        &self,
        mount: crate::math::Pose2,
        out: &'out mut [f32],
    ) -> (LaserScan<'out>, usize) {
        let count = self.ranges.len().min(out.len());
        let out = &mut out[..count];
        out.fill(f32::INFINITY);
        let offset = mount.position.norm();
        let range_max = self.range_max + offset;
        let step = self.angle_increment;
        let bin_of = |point: Vec2| -> Option<usize> {
            if step == 0.0 || !point.is_finite() {
                return None;
            }
            let relative = crate::math::wrap_angle(point.angle() - self.angle_min);
            // A clockwise scan counts bins the other way; a full turn wraps.
            let mut index = (relative / step).round();
            if index < 0.0 {
                index += (core::f64::consts::TAU / step.abs()).round();
            }
            let index = index as usize;
            (index < count).then_some(index)
        };
        let mut dropped = 0;
        let mut previous: Option<(usize, Vec2)> = None;
        let (step_sin, step_cos) = self.angle_increment.sin_cos();
        let mut direction = Vec2::from_angle(self.angle_min);
        for &range in &self.ranges[..count] {
            let beam_direction = direction;
            direction = direction.rotated_by(step_sin, step_cos);
            if !self.is_valid_range(range) {
                previous = None;
                continue;
            }
            let point = mount.to_parent(beam_direction * f64::from(range));
            let Some(bin) = bin_of(point) else {
                dropped += 1;
                previous = None;
                continue;
            };
            let distance = point.norm() as f32;
            if distance < out[bin] {
                out[bin] = distance;
            }
            if let Some((last_bin, last_point)) = previous {
                if last_point.distance(point) < REPROJECT_SURFACE_GAP && last_bin.abs_diff(bin) > 1 {
                    let nearer = distance.min(last_point.norm() as f32);
                    let (low, high) = (last_bin.min(bin), last_bin.max(bin));
                    // The short way between the two bins (never across the whole scan).
                    if high - low < count / 2 {
                        for slot in &mut out[low + 1..high] {
                            if nearer < *slot {
                                *slot = nearer;
                            }
                        }
                    }
                }
            }
            previous = Some((bin, point));
        }
        (
            LaserScan {
                angle_min: self.angle_min,
                angle_increment: self.angle_increment,
                range_min: 0.0,
                range_max,
                ranges: out,
            },
            dropped,
        )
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
    fn corroborated_range_is_the_median_of_five_beams() {
        let ranges = [
            1.0,
            1.0,
            0.5,
            1.0,
            1.0,
            0.4,
            0.4,
            0.4,
            f32::NAN,
            f32::NAN,
            f32::NAN,
            2.0,
        ];
        let scan = scan(&ranges);
        // One short beam among its neighbours is noise.
        assert_eq!(scan.corroborated_range(2), 1.0);
        // Three of five agree: the nearer range holds, and reaches the neighbours too.
        assert_eq!(scan.corroborated_range(6), 0.4);
        assert_eq!(scan.corroborated_range(3), 1.0);
        assert_eq!(scan.corroborated_range(5), 0.4);
        // Invalid beams see nothing: three of five without a return is no return.
        assert_eq!(scan.corroborated_range(9), f32::INFINITY);
        // At the ends the beam stands in for the missing neighbours.
        assert_eq!(scan.corroborated_range(0), 1.0);
        assert_eq!(scan.corroborated_range(11), 2.0);
        let mut count = 0;
        let invalid = scan.for_each_corroborated_point(5.0, |_, _, _| count += 1);
        assert_eq!((invalid, count), (3, 9));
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

    #[test]
    fn reprojected_points_are_the_mounted_points_in_the_base_frame() {
        // Four beams of a laser 0.2 m forward, turned 90° left: its beam 1 (angle 0) points left.
        let mount = crate::math::Pose2::new(0.2, 0.0, core::f64::consts::FRAC_PI_2);
        let ranges = [1.0, 1.0, 1.0, f32::NAN];
        let scan = scan(&ranges);
        let mut out = [0.0f32; 4];
        let (base, dropped) = scan.reproject_into(mount, &mut out);
        // Beam 0 (−90° in the laser) points forward in the base: (1.2, 0) lands in bin 1
        // (angle 0); beam 1 (0°) at (0.2, 1) is at 78.7° → bin 2 (90°); beam 2 (90°) points
        // backwards: (−0.8, 0), angle 180°, outside the −90°…180° bins? bin 3 (180°).
        assert_eq!(dropped, 0);
        assert!((base.ranges[1] - 1.2).abs() < 1e-6, "{:?}", base.ranges);
        assert!(
            (base.ranges[2] - (0.04f32 + 1.0).sqrt()).abs() < 1e-6,
            "{:?}",
            base.ranges
        );
        assert!((base.ranges[3] - 0.8).abs() < 1e-6, "{:?}", base.ranges);
        assert_eq!(base.ranges[0], f32::INFINITY);
        assert!(base.validate().is_ok());
        // The identity mounting keeps every valid range.
        let (same, _) = scan.reproject_into(crate::math::Pose2::default(), &mut out);
        assert_eq!(&same.ranges[..3], &ranges[..3]);
    }
}
