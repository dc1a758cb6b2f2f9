//! The fuzzy memberships of the fuzzy potential method over a fixed set of candidate headings.
//!
//! Headings are [`HEADING_COUNT`] directions in the robot frame, `θ_k = -π + k · 2π / N`
//! (so bin `N / 2` is straight ahead). For each heading the obstacle part needs one number: the
//! **free distance**, how far a disc of radius `ρ` (footprint radius plus margin) can travel
//! along the heading before it touches any obstacle point. A point `p` at lateral offset
//! `|p × u| < ρ` from the heading's line and ahead of the robot (`p · u > 0`) is touched after
//! `p · u − sqrt(ρ² − (p × u)²)`; a point already inside the disc blocks every heading that
//! approaches it (free distance 0) and none that leaves it.
//!
//! Each point only touches the headings within `asin(ρ / r)` of its own direction, so the scan
//! is processed point by point, walking outwards from the point's nearest bin until the lateral
//! offset reaches `ρ`; a 1 081-beam scan touches a few thousand (point, heading) pairs instead
//! of 78 000. Points farther than `horizon + ρ` cannot shorten a free distance below the horizon
//! and are skipped, and neighbouring beams are first merged conservatively (within
//! [`MERGE_TOLERANCE`], see [`FreeDistances::add_scan`]), which bounds the cost of a scan in which
//! everything is near.

use core::f64::consts::{PI, TAU};

use crate::math::Vec2;
use crate::scan::LaserScan;

/// Number of candidate headings: 5° apart. Fine enough to find a 0.6 m gap at 3 m (11°), coarse
/// enough that a scan costs a few microseconds. The exact subgoal direction is evaluated as an
/// extra candidate, so tracking a path is not quantised.
pub const HEADING_COUNT: usize = 72;

/// Angle between neighbouring candidate headings, radians.
pub const HEADING_STEP: f64 = TAU / HEADING_COUNT as f64;

/// Index of the candidate heading straight ahead.
pub const FORWARD_HEADING: usize = HEADING_COUNT / 2;

/// Angle of candidate heading `index` in the robot frame, radians.
pub fn heading_angle(index: usize) -> f64 {
    -PI + index as f64 * HEADING_STEP
}

/// Index of the candidate heading nearest to `angle` (any real angle; non-finite gives 0).
pub fn nearest_heading(angle: f64) -> usize {
    let bins = ((angle + PI) / HEADING_STEP).round();
    if bins.is_finite() {
        (bins as i64).rem_euclid(HEADING_COUNT as i64) as usize
    } else {
        0
    }
}

/// Unit vectors of the candidate headings, computed once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeadingSet {
    directions: [Vec2; HEADING_COUNT],
}

impl Default for HeadingSet {
    fn default() -> Self {
        Self::new()
    }
}

impl HeadingSet {
    /// The [`HEADING_COUNT`] unit vectors.
    pub fn new() -> Self {
        let mut directions = [Vec2::ZERO; HEADING_COUNT];
        for (index, direction) in directions.iter_mut().enumerate() {
            *direction = Vec2::from_angle(heading_angle(index));
        }
        Self { directions }
    }

    /// Unit vector of heading `index`.
    pub fn direction(&self, index: usize) -> Vec2 {
        self.directions[index]
    }
}

/// Largest growth of the disc radius allowed when merging neighbouring beams, metres (see
/// [`FreeDistances::add_scan`]).
pub const MERGE_TOLERANCE: f64 = 0.01;

/// A run of neighbouring beams merged into one point.
#[derive(Debug, Clone, Copy)]
struct BeamRun {
    first: usize,
    first_direction: Vec2,
    last: usize,
    last_direction: Vec2,
    nearest: f64,
}

impl BeamRun {
    fn new(beam: usize, direction: Vec2, range: f64) -> Self {
        Self {
            first: beam,
            first_direction: direction,
            last: beam,
            last_direction: direction,
            nearest: range,
        }
    }
}

/// Number of extra exact headings evaluated besides the candidate bins (the follower's
/// subgoal direction and the directions of two nearer path points).
pub const EXTRA_HEADINGS: usize = 3;

/// Free distances of every candidate heading and of [`EXTRA_HEADINGS`] extra exact headings
/// (the subgoal direction and nearer path points), for two discs: the **hard** one (the footprint, plus at most a few millimetres)
/// decides where the robot can go at all, the **soft** one (footprint plus margin) where it
/// prefers to go. All are capped at the horizon.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FreeDistances {
    /// Per candidate heading, hard disc, metres.
    pub hard: [f64; HEADING_COUNT],
    /// Per candidate heading, soft disc, metres.
    pub soft: [f64; HEADING_COUNT],
    /// Along the extra headings, hard disc, metres.
    pub extra_hard: [f64; EXTRA_HEADINGS],
    /// Along the extra headings, soft disc, metres.
    pub extra_soft: [f64; EXTRA_HEADINGS],
    extra_directions: [Vec2; EXTRA_HEADINGS],
    hard_radius: f64,
    soft_radius: f64,
    horizon: f64,
}

/// Shortens `free` to the contact distance of a disc of squared radius `radius_squared` moving
/// along a heading with a point `forward` ahead and `lateral_squared` aside (`inside`: the
/// point is within the disc already).
#[inline(always)]
fn shorten(
    free: &mut f64,
    forward: f64,
    lateral_squared: f64,
    radius: f64,
    radius_squared: f64,
    inside: bool,
) {
    if inside {
        *free = 0.0;
    } else if lateral_squared < radius_squared && forward - radius < *free {
        // Contact distance ≥ forward − radius: the square root only when it can win.
        let contact = forward - (radius_squared - lateral_squared).sqrt();
        if contact < *free {
            *free = contact.max(0.0);
        }
    }
}

impl FreeDistances {
    /// All headings free up to `horizon` for discs of `hard_radius` and `soft_radius` (raised
    /// to at least `hard_radius`); `extra_directions` are unit vectors in the robot frame.
    pub fn new(
        hard_radius: f64,
        soft_radius: f64,
        horizon: f64,
        extra_directions: [Vec2; EXTRA_HEADINGS],
    ) -> Self {
        let horizon = horizon.max(0.0);
        let hard_radius = hard_radius.max(0.0);
        Self {
            hard: [horizon; HEADING_COUNT],
            soft: [horizon; HEADING_COUNT],
            extra_hard: [horizon; EXTRA_HEADINGS],
            extra_soft: [horizon; EXTRA_HEADINGS],
            extra_directions,
            hard_radius,
            soft_radius: soft_radius.max(hard_radius),
            horizon,
        }
    }

    /// Range beyond which a point cannot shorten any free distance, metres.
    pub fn reach(&self) -> f64 {
        self.horizon + self.soft_radius
    }

    /// Adds one obstacle point (robot frame) whose direction is nearest to heading `nearest`.
    pub fn add_point(&mut self, headings: &HeadingSet, point: Vec2, nearest: usize) {
        self.add_inflated_point(headings, point, nearest, 0.0);
    }

    /// As [`add_point`](Self::add_point) with both discs grown by `growth`.
    fn add_inflated_point(&mut self, headings: &HeadingSet, point: Vec2, nearest: usize, growth: f64) {
        let hard = self.hard_radius + growth;
        let soft = self.soft_radius + growth;
        let (hard_squared, soft_squared) = (hard * hard, soft * soft);
        let distance_squared = point.norm_squared();
        let (inside_hard, inside_soft) = (distance_squared < hard_squared, distance_squared < soft_squared);
        // Touches one heading; false when headings farther from the point's direction are
        // untouched too.
        let touch = |direction: Vec2, free_hard: &mut f64, free_soft: &mut f64| -> bool {
            let forward = point.dot(direction);
            if forward <= 0.0 {
                return false;
            }
            let lateral = point.cross(direction);
            let lateral_squared = lateral * lateral;
            if !inside_soft && lateral_squared >= soft_squared {
                return false;
            }
            shorten(
                free_soft,
                forward,
                lateral_squared,
                soft,
                soft_squared,
                inside_soft,
            );
            shorten(
                free_hard,
                forward,
                lateral_squared,
                hard,
                hard_squared,
                inside_hard,
            );
            true
        };
        for extra in 0..EXTRA_HEADINGS {
            touch(
                self.extra_directions[extra],
                &mut self.extra_hard[extra],
                &mut self.extra_soft[extra],
            );
        }
        let (hard_free, soft_free) = (&mut self.hard, &mut self.soft);
        if !touch(
            headings.direction(nearest),
            &mut hard_free[nearest],
            &mut soft_free[nearest],
        ) {
            return;
        }
        let mut index = nearest;
        for _ in 0..HEADING_COUNT / 4 {
            index = if index + 1 == HEADING_COUNT { 0 } else { index + 1 };
            if !touch(
                headings.direction(index),
                &mut hard_free[index],
                &mut soft_free[index],
            ) {
                break;
            }
        }
        let mut index = nearest;
        for _ in 0..HEADING_COUNT / 4 {
            index = if index == 0 { HEADING_COUNT - 1 } else { index - 1 };
            if !touch(
                headings.direction(index),
                &mut hard_free[index],
                &mut soft_free[index],
            ) {
                break;
            }
        }
    }

    /// Adds every valid beam of `scan`; returns the number of invalid beams.
    ///
    /// Neighbouring beams are merged, conservatively, before they touch the headings: a run of
    /// beams spanning `extent` radians whose nearest range is `r` becomes one point at range `r`
    /// on the run's bisector, with both discs grown by `r · extent / 2` (every beam of the run
    /// lies within that distance of a point at least as near on its own bearing, and a nearer
    /// point on the same bearing blocks at least what the farther one does). Runs grow while
    /// that growth stays within [`MERGE_TOLERANCE`], so near points, which touch many headings
    /// each, are merged most. The free distances are never longer than those of the unmerged
    /// beams, and never shorter than those of discs grown by twice the tolerance.
    pub fn add_scan(&mut self, headings: &HeadingSet, scan: &LaserScan<'_>) -> usize {
        let step = scan.angle_increment.abs();
        let (step_sin, step_cos) = scan.angle_increment.sin_cos();
        let bins_per_beam = scan.angle_increment / HEADING_STEP;
        let first_bin = (scan.angle_min + PI) / HEADING_STEP;
        let reach = self.reach();
        // Compared in f32: NaN fails both comparisons, ±∞ fails one. Rounding the limits to f32
        // moves them by less than a micrometre.
        let (range_min, range_max) = (scan.range_min as f32, scan.range_max as f32);
        let reach_f32 = reach as f32;
        let mut direction = Vec2::from_angle(scan.angle_min);
        let mut invalid = 0;
        // The open run, kept in locals (no struct copied per beam).
        let mut open = false;
        let mut run = BeamRun::new(0, direction, 0.0);
        for (beam, &range) in scan.ranges.iter().enumerate() {
            if !(range >= range_min && range <= range_max) {
                invalid += 1;
            } else if range <= reach_f32 {
                let range = f64::from(range);
                if open {
                    let nearest = run.nearest.min(range);
                    let extent = (beam - run.first) as f64 * step;
                    if nearest * extent * 0.5 <= MERGE_TOLERANCE {
                        run.last = beam;
                        run.last_direction = direction;
                        run.nearest = nearest;
                    } else {
                        self.add_run(headings, &run, step, first_bin, bins_per_beam);
                        run = BeamRun::new(beam, direction, range);
                    }
                } else {
                    open = true;
                    run = BeamRun::new(beam, direction, range);
                }
            }
            direction = direction.rotated_by(step_sin, step_cos);
        }
        if open {
            self.add_run(headings, &run, step, first_bin, bins_per_beam);
        }
        invalid
    }

    fn add_run(
        &mut self,
        headings: &HeadingSet,
        run: &BeamRun,
        step: f64,
        first_bin: f64,
        bins_per_beam: f64,
    ) {
        let bisector = run.first_direction + run.last_direction;
        let length = bisector.norm();
        // Beams half a turn apart cannot be merged (the tolerance forbids it); guard anyway.
        let bisector = if length > 1e-9 {
            bisector * (1.0 / length)
        } else {
            run.first_direction
        };
        let middle = 0.5 * (run.first + run.last) as f64;
        let bin = (first_bin + middle * bins_per_beam).round() as i64;
        let nearest_bin = bin.rem_euclid(HEADING_COUNT as i64) as usize;
        let growth = run.nearest * (run.last - run.first) as f64 * step * 0.5;
        self.add_inflated_point(headings, bisector * run.nearest, nearest_bin, growth);
    }

    /// Adds a point given in the robot frame, finding its nearest heading itself.
    pub fn add_point_robot(&mut self, headings: &HeadingSet, point: Vec2) {
        if point.is_finite() && point.norm() <= self.reach() {
            self.add_point(headings, point, nearest_heading(point.angle()));
        }
    }
}

/// Goal membership of a heading `angle_error` radians away from the subgoal direction: a
/// triangle, 1 at the subgoal direction falling linearly to 0 straight away from it. Every
/// heading keeps a rank, so when the direct way is blocked the nearest free heading wins.
pub fn goal_membership(angle_error: f64) -> f64 {
    (1.0 - crate::math::wrap_angle(angle_error).abs() / PI).clamp(0.0, 1.0)
}

/// Obstacle membership of a heading with free distance `free`: 0 up to `stop_distance`, rising
/// linearly to 1 at `needed` (a heading free for as far as the robot needs to go is fully
/// acceptable, a heading that runs into something soon is not). `needed` is raised to at least
/// `stop_distance + 0.05` so the ramp never divides by zero.
pub fn obstacle_membership(free: f64, stop_distance: f64, needed: f64) -> f64 {
    let needed = needed.max(stop_distance + 0.05);
    ((free - stop_distance) / (needed - stop_distance)).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heading_bins_cover_the_circle() {
        assert_eq!(heading_angle(FORWARD_HEADING), 0.0);
        assert_eq!(nearest_heading(0.0), FORWARD_HEADING);
        assert_eq!(nearest_heading(PI), 0);
        assert_eq!(nearest_heading(-PI), 0);
        assert_eq!(nearest_heading(3.0 * HEADING_STEP + 0.01), FORWARD_HEADING + 3);
        assert_eq!(nearest_heading(f64::NAN), 0);
    }

    #[test]
    fn point_ahead_blocks_headings_within_its_angular_size() {
        let headings = HeadingSet::new();
        let mut free = FreeDistances::new(0.3, 0.3, 2.0, [Vec2::new(1.0, 0.0); EXTRA_HEADINGS]);
        free.add_point_robot(&headings, Vec2::new(1.0, 0.0));
        // Straight ahead: touched after 1.0 − 0.3.
        assert!((free.hard[FORWARD_HEADING] - 0.7).abs() < 1e-12);
        assert!((free.extra_hard[0] - 0.7).abs() < 1e-12);
        // asin(0.3) = 17.5°: bins at ±15° are shortened, ±20° are not.
        assert!(free.hard[FORWARD_HEADING + 3] < 2.0);
        assert!(free.hard[FORWARD_HEADING - 3] < 2.0);
        assert_eq!(free.hard[FORWARD_HEADING + 4], 2.0);
        assert_eq!(free.hard[FORWARD_HEADING - 4], 2.0);
        // Behind the robot: untouched.
        assert_eq!(free.hard[0], 2.0);
    }

    #[test]
    fn point_inside_disc_blocks_approaching_headings_only() {
        let headings = HeadingSet::new();
        let mut free = FreeDistances::new(
            0.3,
            0.3,
            2.0,
            [Vec2::new(0.0, 1.0), Vec2::new(0.0, -1.0), Vec2::new(1.0, 0.0)],
        );
        // 0.2 m to the left: inside the 0.3 m disc.
        free.add_point_robot(&headings, Vec2::new(0.0, 0.2));
        assert_eq!(free.extra_hard, [0.0, 2.0, 2.0]);
        let left = nearest_heading(PI / 2.0);
        assert_eq!(free.hard[left], 0.0);
        assert_eq!(free.hard[left + 17], 0.0);
        // Exactly sideways to the point and away from it: free.
        assert_eq!(free.hard[(left + 18) % HEADING_COUNT], 2.0);
        assert_eq!(free.hard[nearest_heading(-PI / 2.0)], 2.0);
    }

    #[test]
    fn scan_and_point_paths_agree() {
        let headings = HeadingSet::new();
        let ranges: [f32; 9] = [1.2, 0.8, 3.0, 0.5, 0.9, f32::INFINITY, 0.6, 1.5, 2.2];
        let scan = LaserScan {
            angle_min: -1.0,
            angle_increment: 0.25,
            range_min: 0.05,
            range_max: 10.0,
            ranges: &ranges,
        };
        let extra = [
            Vec2::from_angle(0.3),
            Vec2::from_angle(-0.4),
            Vec2::from_angle(1.0),
        ];
        let mut by_scan = FreeDistances::new(0.22, 0.27, 1.5, extra);
        assert_eq!(by_scan.add_scan(&headings, &scan), 1);
        let mut by_point = FreeDistances::new(0.22, 0.27, 1.5, extra);
        for (beam, &range) in ranges.iter().enumerate() {
            if range.is_finite() {
                let angle = -1.0 + 0.25 * beam as f64;
                by_point.add_point_robot(&headings, Vec2::from_angle(angle) * f64::from(range));
            }
        }
        for index in 0..HEADING_COUNT {
            assert!((by_scan.hard[index] - by_point.hard[index]).abs() < 1e-9);
            assert!((by_scan.soft[index] - by_point.soft[index]).abs() < 1e-9);
            assert!(by_scan.soft[index] <= by_scan.hard[index]);
        }
        for k in 0..EXTRA_HEADINGS {
            assert!((by_scan.extra_hard[k] - by_point.extra_hard[k]).abs() < 1e-9);
            assert!((by_scan.extra_soft[k] - by_point.extra_soft[k]).abs() < 1e-9);
        }
    }

    #[test]
    fn merged_beams_are_conservative_and_close() {
        let headings = HeadingSet::new();
        // 1 081 beams over 270°, a wavy wall 0.3–1.6 m away.
        let ranges: Vec<f32> = (0..1081)
            .map(|beam| (0.95 + 0.65 * (beam as f64 * 0.013).sin()) as f32)
            .collect();
        let angle_min = -0.75 * PI;
        let angle_increment = 1.5 * PI / 1080.0;
        let scan = LaserScan {
            angle_min,
            angle_increment,
            range_min: 0.05,
            range_max: 10.0,
            ranges: &ranges,
        };
        let extra = [Vec2::from_angle(-0.2); EXTRA_HEADINGS];
        let mut merged = FreeDistances::new(0.27, 0.27, 1.5, extra);
        merged.add_scan(&headings, &scan);
        // The representative point is within `growth` of the run's nearest beam, so merging
        // is bounded by the exact answer for a disc grown by twice the tolerance.
        let mut exact = FreeDistances::new(0.27, 0.27, 1.5, extra);
        let grown_radius = 0.27 + 2.0 * MERGE_TOLERANCE;
        let mut grown = FreeDistances::new(grown_radius, grown_radius, 1.5 - 2.0 * MERGE_TOLERANCE, extra);
        for (beam, &range) in ranges.iter().enumerate() {
            let angle = angle_min + angle_increment * beam as f64;
            let point = Vec2::from_angle(angle) * f64::from(range);
            exact.add_point_robot(&headings, point);
            grown.add_point_robot(&headings, point);
        }
        let mut shortened = 0;
        for index in 0..HEADING_COUNT {
            let (m, e, g) = (merged.hard[index], exact.hard[index], grown.hard[index]);
            assert!(m <= e + 1e-9, "heading {index}: merged {m} > exact {e}");
            assert!(
                m >= g - 1e-9,
                "heading {index}: merged {m} < grown-disc bound {g}"
            );
            if m < e - 1e-9 {
                shortened += 1;
            }
        }
        assert!(
            shortened > 0,
            "merging changed nothing: the test does not exercise it"
        );
        assert!(merged.extra_hard[0] <= exact.extra_hard[0] + 1e-9);
    }

    #[test]
    fn memberships_have_the_documented_shapes() {
        assert_eq!(goal_membership(0.0), 1.0);
        assert!((goal_membership(PI / 2.0) - 0.5).abs() < 1e-12);
        assert!((goal_membership(-PI / 2.0) - 0.5).abs() < 1e-12);
        assert!(goal_membership(PI) < 1e-12);
        assert!((goal_membership(2.0 * PI + 0.1) - goal_membership(0.1)).abs() < 1e-12);
        assert_eq!(obstacle_membership(0.01, 0.05, 1.0), 0.0);
        assert!((obstacle_membership(0.525, 0.05, 1.0) - 0.5).abs() < 1e-12);
        assert_eq!(obstacle_membership(3.0, 0.05, 1.0), 1.0);
        // A degenerate ramp still has a defined answer.
        assert_eq!(obstacle_membership(0.2, 0.05, 0.0), 1.0);
        assert_eq!(obstacle_membership(0.05, 0.05, 0.0), 0.0);
    }
}
