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
//! everything is near. The beams' directions come from a table kept while the scan's angles stay
//! the same ([`BeamDirections`]), so a step computes no sine or cosine per beam.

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
    let bins = (angle + PI) / HEADING_STEP;
    if bins.is_finite() {
        round_to_i64(bins).rem_euclid(HEADING_COUNT as i64) as usize
    } else {
        0
    }
}

/// `value.round() as i64` without the library call `round` is on x86-64's baseline (no
/// SSE4.1): halves away from zero, by truncation of the magnitude plus one half.
#[inline(always)]
fn round_to_i64(value: f64) -> i64 {
    if value >= 0.0 {
        (value + 0.5) as i64
    } else {
        -((0.5 - value) as i64)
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

/// The directions of a scan's beams and of the bisectors between neighbouring beams, kept from
/// one scan to the next while the scan's angles stay the same: index `2 · beam` is a beam,
/// `first + last` the bisector of the run `first..=last`. A sine and cosine per merged run cost
/// the follower's step a tenth of its time; a lookup costs nothing.
///
/// The storage is reserved once ([`with_capacity`](Self::with_capacity)); a scan with more
/// beams than that is not cached (and [`FreeDistances::add_scan_cached`] computes its
/// directions), so [`update`](Self::update) never allocates.
#[derive(Debug, Clone, PartialEq)]
pub struct BeamDirections {
    header: Option<(u64, u64, usize)>,
    half_steps: Vec<Vec2>,
}

impl BeamDirections {
    /// Room for scans of up to `beams` beams.
    pub fn with_capacity(beams: usize) -> Self {
        Self {
            header: None,
            half_steps: Vec::with_capacity(2 * beams),
        }
    }

    /// Makes the table match `scan`'s angles; false when the scan has more beams than the
    /// capacity (the table is then empty).
    pub fn update(&mut self, scan: &LaserScan<'_>) -> bool {
        let header = Self::header_of(scan);
        if self.header == Some(header) {
            return true;
        }
        self.half_steps.clear();
        self.header = None;
        let count = (2 * scan.ranges.len()).saturating_sub(1);
        if count > self.half_steps.capacity() {
            return false;
        }
        let half = 0.5 * scan.angle_increment;
        self.half_steps
            .extend((0..count).map(|k| Vec2::from_angle(scan.angle_min + k as f64 * half)));
        self.header = Some(header);
        true
    }

    /// True when the table holds `scan`'s directions.
    pub fn matches(&self, scan: &LaserScan<'_>) -> bool {
        self.header == Some(Self::header_of(scan))
    }

    fn header_of(scan: &LaserScan<'_>) -> (u64, u64, usize) {
        (
            scan.angle_min.to_bits(),
            scan.angle_increment.to_bits(),
            scan.ranges.len(),
        )
    }

    /// Direction of beam `twice_middle / 2` (a half index for a bisector), if cached.
    #[inline(always)]
    fn get(&self, twice_middle: usize) -> Option<Vec2> {
        self.half_steps.get(twice_middle).copied()
    }
}

/// Largest growth of the disc radius allowed when merging neighbouring beams by default, metres
/// (see [`FreeDistances::add_scan`] and [`FreeDistances::with_merge_tolerance`]). The growth
/// makes the hard disc look larger than the footprint, so it must stay a small part of the side
/// clearance of the narrowest passage the robot is to drive (2 cm, see
/// `FollowerParams::for_passages`); at 1 cm it stopped the robot in 0.50 m doors.
pub const MERGE_TOLERANCE: f64 = 0.003;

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
    merge_tolerance: f64,
}

/// One obstacle point against both discs.
#[derive(Clone, Copy)]
struct Contact {
    point: Vec2,
    hard: f64,
    hard_squared: f64,
    inside_hard: bool,
    soft: f64,
    soft_squared: f64,
    inside_soft: bool,
}

impl Contact {
    /// Shortens the free distances of one heading; false when headings farther from the
    /// point's direction are untouched too.
    #[inline(always)]
    fn touch(&self, direction: Vec2, free_hard: &mut f64, free_soft: &mut f64) -> bool {
        let forward = self.point.dot(direction);
        if forward <= 0.0 {
            return false;
        }
        let lateral = self.point.cross(direction);
        let lateral_squared = lateral * lateral;
        if !self.inside_soft && lateral_squared >= self.soft_squared {
            return false;
        }
        shorten(
            free_soft,
            forward,
            lateral_squared,
            self.soft,
            self.soft_squared,
            self.inside_soft,
        );
        shorten(
            free_hard,
            forward,
            lateral_squared,
            self.hard,
            self.hard_squared,
            self.inside_hard,
        );
        true
    }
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
            merge_tolerance: MERGE_TOLERANCE,
        }
    }

    /// The same with neighbouring beams merged while the discs grow by at most `tolerance`
    /// metres instead of [`MERGE_TOLERANCE`] (negative or NaN: no merging).
    pub fn with_merge_tolerance(mut self, tolerance: f64) -> Self {
        self.merge_tolerance = if tolerance >= 0.0 { tolerance } else { 0.0 };
        self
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
        let disc = Contact {
            point,
            hard,
            hard_squared,
            inside_hard,
            soft,
            soft_squared,
            inside_soft,
        };
        let touch = |direction: Vec2, free_hard: &mut f64, free_soft: &mut f64| {
            disc.touch(direction, free_hard, free_soft)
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

    /// Adds every beam of `scan` at its corroborated range
    /// ([`LaserScan::corroborated_range`]: a near range counts where neighbouring beams agree,
    /// not on one beam's noise); returns the number of beams whose own range is invalid.
    ///
    /// Neighbouring beams are merged, conservatively, before they touch the headings: a run of
    /// beams spanning `extent` radians whose nearest range is `r` becomes one point at range `r`
    /// on the run's bisector, with both discs grown by `r · extent / 2` (every beam of the run
    /// lies within that distance of a point at least as near on its own bearing, and a nearer
    /// point on the same bearing blocks at least what the farther one does). Runs grow while
    /// that growth stays within the merge tolerance ([`MERGE_TOLERANCE`] unless
    /// [`with_merge_tolerance`](Self::with_merge_tolerance) set another), so near points, which touch many headings
    /// each, are merged most. The free distances are never longer than those of the unmerged
    /// beams, and never shorter than those of discs grown by twice the tolerance.
    pub fn add_scan(&mut self, headings: &HeadingSet, scan: &LaserScan<'_>) -> usize {
        self.add_scan_cached(headings, None, scan)
    }

    /// As [`add_scan`](Self::add_scan), taking the beams' directions from `directions` when it
    /// holds this scan's geometry ([`BeamDirections::matches`]; otherwise they are computed).
    pub fn add_scan_cached(
        &mut self,
        headings: &HeadingSet,
        directions: Option<&BeamDirections>,
        scan: &LaserScan<'_>,
    ) -> usize {
        let directions = directions.filter(|table| table.matches(scan));
        let step = scan.angle_increment.abs();
        // Compared in f32: NaN fails both comparisons, ±∞ fails one. Rounding the limits to f32
        // moves them by less than a micrometre.
        let (range_min, range_max) = (scan.range_min as f32, scan.range_max as f32);
        // Invalid beams are counted in a pass of their own; the merging loop then only looks at
        // beams near enough to matter.
        let valid: usize = scan
            .ranges
            .iter()
            .map(|&range| usize::from(range >= range_min) & usize::from(range <= range_max))
            .sum();
        let invalid = scan.ranges.len() - valid;
        let near = (self.reach() as f32).min(range_max);
        // The open run: first and last beam, nearest range. A run's direction is looked up (or
        // computed) once, when it is added, instead of a rotation per beam.
        let mut open = false;
        let (mut first, mut last, mut nearest) = (0usize, 0usize, 0.0f64);
        scan.for_each_corroborated(near, |beam, range| {
            if range < range_min {
                return;
            }
            let range = f64::from(range);
            if open {
                let merged = nearest.min(range);
                if merged * (beam - first) as f64 * step * 0.5 <= self.merge_tolerance {
                    last = beam;
                    nearest = merged;
                    return;
                }
                self.add_run(headings, directions, scan, (first, last), nearest);
            }
            open = true;
            (first, last, nearest) = (beam, beam, range);
        });
        if open {
            self.add_run(headings, directions, scan, (first, last), nearest);
        }
        invalid
    }

    /// Adds the run of beams `first..=last` whose nearest range is `nearest` as one point on
    /// the run's bisector, both discs grown by half the run's chord at that range.
    fn add_run(
        &mut self,
        headings: &HeadingSet,
        directions: Option<&BeamDirections>,
        scan: &LaserScan<'_>,
        (first, last): (usize, usize),
        nearest: f64,
    ) {
        let middle = 0.5 * (first + last) as f64;
        let angle = scan.angle_min + middle * scan.angle_increment;
        let direction = directions
            .and_then(|table| table.get(first + last))
            .unwrap_or_else(|| Vec2::from_angle(angle));
        let bin = round_to_i64((angle + PI) / HEADING_STEP);
        let nearest_bin = bin.rem_euclid(HEADING_COUNT as i64) as usize;
        let growth = nearest * (last - first) as f64 * scan.angle_increment.abs() * 0.5;
        self.add_inflated_point(headings, direction * nearest, nearest_bin, growth);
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
/// acceptable, a heading that runs into something soon is not). When the robot needs to go
/// less than `stop_distance + 0.05` (a goal a few centimetres from a table), the ramp is the
/// 5 cm below `needed` instead (from 0 at most), so a heading free as far as the goal stays
/// fully acceptable: with the ramp starting at `stop_distance`, the way to a goal 13 cm off
/// looked blocked and the robot turned about beside it.
pub fn obstacle_membership(free: f64, stop_distance: f64, needed: f64) -> f64 {
    let (lower, scale) = obstacle_ramp(stop_distance, needed);
    ((free - lower) * scale).clamp(0.0, 1.0)
}

/// The ramp of [`obstacle_membership`]: its lower end and the reciprocal of its length.
pub fn obstacle_ramp(stop_distance: f64, needed: f64) -> (f64, f64) {
    const SHORTEST: f64 = 0.05;
    let lower = stop_distance.min((needed - SHORTEST).max(0.0));
    let upper = needed.max(lower + SHORTEST);
    (lower, 1.0 / (upper - lower))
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
        // The scan path reads each beam at its corroborated range (the median of five).
        let mut by_point = FreeDistances::new(0.22, 0.27, 1.5, extra);
        for beam in 0..ranges.len() {
            let range = scan.corroborated_range(beam);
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
    fn cached_beam_directions_give_the_same_free_distances() {
        let headings = HeadingSet::new();
        let ranges: Vec<f32> = (0..1081)
            .map(|beam| (0.6 + 0.5 * (beam as f64 * 0.021).sin()) as f32)
            .collect();
        let scan = LaserScan {
            angle_min: -0.75 * PI,
            angle_increment: 1.5 * PI / 1080.0,
            range_min: 0.05,
            range_max: 10.0,
            ranges: &ranges,
        };
        let extra = [Vec2::from_angle(0.1); EXTRA_HEADINGS];
        let mut table = BeamDirections::with_capacity(1081);
        assert!(table.update(&scan));
        let mut cached = FreeDistances::new(0.22, 0.32, 1.0, extra);
        cached.add_scan_cached(&headings, Some(&table), &scan);
        let mut computed = FreeDistances::new(0.22, 0.32, 1.0, extra);
        computed.add_scan(&headings, &scan);
        for index in 0..HEADING_COUNT {
            assert!((cached.hard[index] - computed.hard[index]).abs() < 1e-9);
            assert!((cached.soft[index] - computed.soft[index]).abs() < 1e-9);
        }
        // A table too small for the scan is not used.
        let mut small = BeamDirections::with_capacity(100);
        assert!(!small.update(&scan));
        let mut fallback = FreeDistances::new(0.22, 0.32, 1.0, extra);
        fallback.add_scan_cached(&headings, Some(&small), &scan);
        assert_eq!(fallback, computed);
    }

    #[test]
    fn rounding_matches_the_library() {
        for value in [-2.5, -1.5, -0.5, -0.49, 0.0, 0.49, 0.5, 1.5, 2.5, 71.6, -71.6] {
            assert_eq!(round_to_i64(value), value.round() as i64, "{value}");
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
        assert_eq!(obstacle_membership(0.0, 0.05, 0.0), 0.0);
        // A goal nearer than the stop distance: free as far as the goal is fully acceptable,
        // 5 cm short of it is not.
        assert_eq!(obstacle_membership(0.13, 0.12, 0.13), 1.0);
        assert_eq!(obstacle_membership(0.08, 0.12, 0.13), 0.0);
        assert!((obstacle_membership(0.105, 0.12, 0.13) - 0.5).abs() < 1e-9);
    }
}
