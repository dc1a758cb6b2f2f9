//! Person tracking with recognition reliability (eq. 4.1, 4.2).
//!
//! Input is one person's 25 body joints in OpenPose's BODY_25 order, each a 3-D position in the
//! map frame with a confidence in [0, 1]
//! ([`PersonObservation`](crate::tracking::PersonObservation); the iceoryx2 wire types convert
//! into it). From it:
//!
//! - **reliability** (eq. 4.1): the weighted mean of the joint confidences, upper-body joints
//!   weighted higher ([`JOINT_WEIGHTS`](crate::tracking::JOINT_WEIGHTS)), times the
//!   depth-accuracy factor 1 / (1 + 0.285 d²), d the horizontal distance from the camera to the
//!   person;
//! - **position**: the confidence-weighted mean of the detected joints, filtered by a Kalman
//!   filter with a static motion model (the person is assumed to stay; the process noise lets a
//!   walking person be followed);
//! - **orientation**: towards the nearest point of the nearest table's outline within reach (a
//!   seated or standing customer faces their table), otherwise perpendicular to the shoulder
//!   line, otherwise unchanged.
//!
//! Between observations the held reliability decays, dr/dt = −0.4 / r, so
//! r(t) = sqrt(r₀² − 0.8 t) (eq. 4.2); a new observation replaces the held reliability only if it
//! is higher than the decayed value, and a track whose reliability reaches 0 is dropped.
//!
//! Bad input — non-finite numbers, confidences outside [0, 1], a person with no detected joint —
//! is rejected with an [`ObservationError`](crate::tracking::ObservationError) and counted
//! ([`RejectionCounts`](crate::tracking::RejectionCounts)), never a panic.
//! The tracker has a fixed capacity and does not allocate.

use planner::geometry::{Point, Pose, Shape, Vector};
use planner::mpf::field::PersonEstimate;

/// Joints per person (OpenPose BODY_25).
pub const JOINT_COUNT: usize = 25;

/// Weight of each BODY_25 joint in the reliability's mean.
///
/// Head, neck, shoulders, elbows and wrists (0–7, 15–18) weigh 2: they carry what the robot
/// needs to recognise (face, gestures, the hand that takes a glass) and are the joints a table
/// does not hide. Hips (8, 9, 12) weigh 1. Knees, ankles and feet (10, 11, 13, 14, 19–24) weigh
/// 0.5: under a table they are usually occluded, which should not make a seated person look
/// unrecognised.
pub const JOINT_WEIGHTS: [f64; JOINT_COUNT] = [
    2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0,
    2.0, // nose, neck, R shoulder/elbow/wrist, L shoulder/elbow/wrist
    1.0, 1.0, 0.5, 0.5, 1.0, 0.5, 0.5, // mid hip, R hip/knee/ankle, L hip/knee/ankle
    2.0, 2.0, 2.0, 2.0, // R eye, L eye, R ear, L ear
    0.5, 0.5, 0.5, 0.5, 0.5, 0.5, // L big toe/small toe/heel, R big toe/small toe/heel
];

/// BODY_25 index of the right shoulder.
pub const RIGHT_SHOULDER: usize = 2;
/// BODY_25 index of the left shoulder.
pub const LEFT_SHOULDER: usize = 5;

/// Coefficient of d² in the depth-accuracy factor, 1/m² (eq. 4.1).
pub const DEPTH_ACCURACY_COEFFICIENT: f64 = 0.285;
/// Decay constant C_r of dr/dt = −C_r / r, 1/s (eq. 4.2): r² falls by 2·C_r = 0.8 per second.
pub const RELIABILITY_DECAY: f64 = 0.4;
/// Most tracks the tracker holds.
pub const MAX_TRACKS: usize = 16;

/// One body joint: position in the map frame (metres; z up) and detection confidence.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Joint {
    /// x, y, z in the map frame, metres.
    pub position_map: [f64; 3],
    /// Detection confidence in [0, 1]; 0 = not detected.
    pub confidence: f64,
}

/// One person as perceived in one camera frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PersonObservation {
    /// Monotonic stamp of the frame, nanoseconds.
    pub stamp_ns: u64,
    /// The 25 joints in BODY_25 order.
    pub joints: [Joint; JOINT_COUNT],
}

/// Why an observation was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum ObservationError {
    /// A joint position or confidence, or the viewpoint, is not finite.
    #[error("an observation holds a non-finite number")]
    NonFinite,
    /// A joint confidence is outside [0, 1].
    #[error("a joint confidence is outside [0, 1]")]
    ConfidenceOutOfRange,
    /// No joint has a confidence above 0.
    #[error("the person has no detected joint")]
    NoJoints,
    /// Every track is taken.
    #[error("all {MAX_TRACKS} tracks are taken")]
    TrackCapacity,
}

/// How many observations were rejected, by reason.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RejectionCounts {
    /// [`ObservationError::NonFinite`].
    pub non_finite: u64,
    /// [`ObservationError::ConfidenceOutOfRange`].
    pub confidence_out_of_range: u64,
    /// [`ObservationError::NoJoints`].
    pub no_joints: u64,
    /// [`ObservationError::TrackCapacity`].
    pub track_capacity: u64,
}

impl RejectionCounts {
    /// The total.
    pub fn total(&self) -> u64 {
        self.non_finite + self.confidence_out_of_range + self.no_joints + self.track_capacity
    }

    fn count(&mut self, error: ObservationError) {
        match error {
            ObservationError::NonFinite => self.non_finite += 1,
            ObservationError::ConfidenceOutOfRange => self.confidence_out_of_range += 1,
            ObservationError::NoJoints => self.no_joints += 1,
            ObservationError::TrackCapacity => self.track_capacity += 1,
        }
    }
}

/// What one observation says about a person.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// Recognition reliability (eq. 4.1).
    pub reliability: f64,
    /// Confidence-weighted mean of the detected joints, map frame (x, y).
    pub position_map: Point,
    /// Facing direction from the shoulder line, when both shoulders were detected.
    pub shoulder_yaw: Option<f64>,
}

/// The reliability, position and shoulder direction of one observation seen from
/// `viewpoint_map` (the camera's position, map frame); rejects bad input.
pub fn measure(
    observation: &PersonObservation,
    viewpoint_map: &Point,
) -> Result<Measurement, ObservationError> {
    if !(viewpoint_map.x.is_finite() && viewpoint_map.y.is_finite()) {
        return Err(ObservationError::NonFinite);
    }
    let mut weighted_confidence = 0.0;
    let mut total_weight = 0.0;
    let (mut sum_x, mut sum_y, mut sum_confidence) = (0.0, 0.0, 0.0);
    for (joint, weight) in observation.joints.iter().zip(JOINT_WEIGHTS) {
        let finite = joint.confidence.is_finite() && joint.position_map.iter().all(|v| v.is_finite());
        if !finite {
            return Err(ObservationError::NonFinite);
        }
        if !(0.0..=1.0).contains(&joint.confidence) {
            return Err(ObservationError::ConfidenceOutOfRange);
        }
        weighted_confidence += weight * joint.confidence;
        total_weight += weight;
        sum_x += joint.confidence * joint.position_map[0];
        sum_y += joint.confidence * joint.position_map[1];
        sum_confidence += joint.confidence;
    }
    if sum_confidence <= 0.0 {
        return Err(ObservationError::NoJoints);
    }
    let position_map = Point::new(sum_x / sum_confidence, sum_y / sum_confidence);
    let depth = (position_map - viewpoint_map).norm_squared();
    let reliability = (weighted_confidence / total_weight) / (1.0 + DEPTH_ACCURACY_COEFFICIENT * depth);
    let (right, left) = (
        observation.joints[RIGHT_SHOULDER],
        observation.joints[LEFT_SHOULDER],
    );
    let shoulder_yaw = (right.confidence > 0.0 && left.confidence > 0.0).then(|| {
        // Facing direction: the right-to-left shoulder vector turned a quarter turn clockwise.
        let (dx, dy) = (
            left.position_map[0] - right.position_map[0],
            left.position_map[1] - right.position_map[1],
        );
        (-dx).atan2(dy)
    });
    Ok(Measurement {
        reliability,
        position_map,
        shoulder_yaw: shoulder_yaw.filter(|yaw| yaw.is_finite()),
    })
}

/// The held reliability `r0` after `elapsed` seconds of decay (eq. 4.2): sqrt(r₀² − 0.8 t),
/// 0 once that is not positive.
pub fn decayed_reliability(r0: f64, elapsed: f64) -> f64 {
    (r0 * r0 - 2.0 * RELIABILITY_DECAY * elapsed.max(0.0))
        .max(0.0)
        .sqrt()
}

/// Identity of a track, unique over the tracker's life.
pub type TrackId = u32;

/// One tracked person.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Track {
    /// Identity.
    pub id: TrackId,
    /// Filtered position, map frame.
    pub position_map: Point,
    /// Variance of the position estimate per axis, m².
    pub variance: f64,
    /// Facing direction, radians.
    pub yaw: f64,
    /// The reliability held since `held_stamp_ns`.
    pub held_reliability: f64,
    /// When the held reliability was observed.
    pub held_stamp_ns: u64,
    /// The last observation's stamp (the filter's time).
    pub last_stamp_ns: u64,
}

impl Track {
    /// The reliability at `stamp_ns`, decayed from the held one (eq. 4.2).
    pub fn reliability_at(&self, stamp_ns: u64) -> f64 {
        decayed_reliability(
            self.held_reliability,
            seconds_between(self.held_stamp_ns, stamp_ns),
        )
    }

    /// The track as the potential field sees it at `stamp_ns`.
    pub fn estimate_at(&self, stamp_ns: u64) -> PersonEstimate {
        PersonEstimate {
            pose_map_person: Pose {
                position: self.position_map,
                yaw: self.yaw,
            },
            reliability: self.reliability_at(stamp_ns),
        }
    }
}

/// The point of the outline of `shape` at `pose` nearest to `point` (outside the shape); the
/// shape's centre when `point` is inside.
pub fn nearest_outline_point(shape: &Shape, pose: &Pose, point: &Point) -> Point {
    let offset = point - pose.position;
    match *shape {
        Shape::Circle { radius } => {
            let distance = offset.norm();
            if distance <= radius || distance == 0.0 {
                pose.position
            } else {
                pose.position + offset * (radius / distance)
            }
        }
        Shape::Rect { length, width } => {
            let (sin, cos) = pose.yaw.sin_cos();
            let local = (cos * offset.x + sin * offset.y, -sin * offset.x + cos * offset.y);
            let (half_x, half_y) = (0.5 * length, 0.5 * width);
            if local.0.abs() <= half_x && local.1.abs() <= half_y {
                return pose.position;
            }
            let (x, y) = (local.0.clamp(-half_x, half_x), local.1.clamp(-half_y, half_y));
            pose.position + Vector::new(cos * x - sin * y, sin * x + cos * y)
        }
    }
}

fn seconds_between(earlier_ns: u64, later_ns: u64) -> f64 {
    later_ns.saturating_sub(earlier_ns) as f64 * 1e-9
}

/// Tracker parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackerParams {
    /// An observation joins the nearest track within this distance, metres.
    pub gate: f64,
    /// Standard deviation of a fully reliable position measurement, metres; a measurement of
    /// reliability r counts with variance σ² / r.
    pub measurement_sigma: f64,
    /// Growth of the position variance per second (the static model's process noise), m²/s.
    pub process_noise: f64,
    /// A person faces the nearest table whose outline is within this distance, metres.
    pub table_reach: f64,
}

impl Default for TrackerParams {
    fn default() -> Self {
        Self {
            gate: 0.8,
            measurement_sigma: 0.05,
            process_noise: 0.01,
            table_reach: 1.0,
        }
    }
}

/// Most tables the tracker knows.
pub const MAX_TABLES: usize = 64;

/// The tracker: up to [`MAX_TRACKS`] people, in slots; ordered output by slot.
#[derive(Debug, Clone)]
pub struct PersonTracker {
    params: TrackerParams,
    /// The tables' outlines, in the order given (the first of equally near tables wins).
    tables: heapless::Vec<(Shape, Pose), MAX_TABLES>,
    /// Slots, not a list: a new track takes the first free slot, and the slot order is the
    /// order of [`tracks`](Self::tracks) and [`estimates`](Self::estimates) and the
    /// association's tie-break. A list that appends at its end and closes the gap a dropped
    /// track leaves would change both.
    tracks: [Option<Track>; MAX_TRACKS],
    next_id: TrackId,
    rejected: RejectionCounts,
}

impl PersonTracker {
    /// A tracker that knows the tables' outlines `tables` (the first [`MAX_TABLES`]).
    pub fn new(params: TrackerParams, tables: &[(Shape, Pose)]) -> Self {
        let mut known = heapless::Vec::new();
        // At most the capacity, so `extend` cannot overflow.
        known.extend(tables.iter().copied().take(MAX_TABLES));
        Self {
            params,
            tables: known,
            tracks: [None; MAX_TRACKS],
            next_id: 0,
            rejected: RejectionCounts::default(),
        }
    }

    /// The rejected observations so far.
    pub fn rejected(&self) -> RejectionCounts {
        self.rejected
    }

    /// The live tracks, by slot.
    pub fn tracks(&self) -> impl Iterator<Item = &Track> {
        self.tracks.iter().flatten()
    }

    /// The track with this id.
    pub fn track(&self, id: TrackId) -> Option<&Track> {
        self.tracks().find(|track| track.id == id)
    }

    /// Drops the tracks whose reliability has decayed to 0 by `stamp_ns`; returns how many.
    pub fn advance(&mut self, stamp_ns: u64) -> usize {
        let mut dropped = 0;
        for slot in &mut self.tracks {
            if slot.is_some_and(|track| track.reliability_at(stamp_ns) <= 0.0) {
                *slot = None;
                dropped += 1;
            }
        }
        dropped
    }

    /// Writes the live tracks as the field sees them at `stamp_ns` into `out`, by slot; returns
    /// how many were written (at most `out.len()`).
    pub fn estimates(&self, stamp_ns: u64, out: &mut [PersonEstimate]) -> usize {
        let mut count = 0;
        for (track, slot) in self.tracks().zip(out.iter_mut()) {
            *slot = track.estimate_at(stamp_ns);
            count += 1;
        }
        count
    }

    /// Takes one camera frame: `observations` seen from `viewpoint_map`. Each valid observation
    /// joins a distinct track (nearest pairs first, within the gate) or starts a new one;
    /// invalid ones are counted. Writes one result per observation into `results` (as many as
    /// fit).
    pub fn observe_frame(
        &mut self,
        observations: &[PersonObservation],
        viewpoint_map: &Point,
        results: &mut [Option<Result<TrackId, ObservationError>>],
    ) {
        const MAX_FRAME: usize = MAX_TRACKS;
        // Indexed by the observation's place in the frame, as `results` is: arrays, not lists.
        let mut measurements: [Option<(u64, Measurement)>; MAX_FRAME] = [None; MAX_FRAME];
        let mut outcome: [Option<Result<TrackId, ObservationError>>; MAX_FRAME] = [None; MAX_FRAME];
        let count = observations.len().min(MAX_FRAME);
        for (i, observation) in observations.iter().enumerate() {
            match measure(observation, viewpoint_map) {
                Ok(measurement) if i < MAX_FRAME => {
                    measurements[i] = Some((observation.stamp_ns, measurement))
                }
                Ok(_) => self.rejected.count(ObservationError::TrackCapacity),
                Err(error) => {
                    self.rejected.count(error);
                    if i < MAX_FRAME {
                        outcome[i] = Some(Err(error));
                    }
                }
            }
        }
        // Greedy association: repeatedly the closest (observation, track) pair within the gate;
        // ties go to the lower observation, then the lower slot.
        let mut track_taken = [false; MAX_TRACKS];
        loop {
            let mut best: Option<(f64, usize, usize)> = None;
            for (i, measured) in measurements[..count].iter().enumerate() {
                let Some((_, measurement)) = measured else {
                    continue;
                };
                if outcome[i].is_some() {
                    continue;
                }
                for (slot, track) in self.tracks.iter().enumerate() {
                    let Some(track) = track else { continue };
                    if track_taken[slot] {
                        continue;
                    }
                    let distance = (track.position_map - measurement.position_map).norm();
                    if distance <= self.params.gate && best.is_none_or(|(d, _, _)| distance < d) {
                        best = Some((distance, i, slot));
                    }
                }
            }
            let Some((_, i, slot)) = best else { break };
            track_taken[slot] = true;
            let (stamp_ns, measurement) = measurements[i].expect("paired observations are valid");
            outcome[i] = Some(Ok(self.update_track(slot, stamp_ns, &measurement)));
        }
        for i in 0..count {
            if outcome[i].is_some() {
                continue;
            }
            let Some((stamp_ns, measurement)) = measurements[i] else {
                continue;
            };
            let result = self.start_track(stamp_ns, &measurement);
            if let Err(error) = result {
                self.rejected.count(error);
            }
            outcome[i] = Some(result);
        }
        for (result, value) in results.iter_mut().zip(outcome) {
            *result = value;
        }
    }

    /// One observation alone (a frame with one person).
    pub fn observe(
        &mut self,
        observation: &PersonObservation,
        viewpoint_map: &Point,
    ) -> Result<TrackId, ObservationError> {
        let mut result = [None];
        self.observe_frame(std::slice::from_ref(observation), viewpoint_map, &mut result);
        result[0].unwrap_or(Err(ObservationError::TrackCapacity))
    }

    fn facing(&self, position: &Point, shoulder_yaw: Option<f64>, previous: f64) -> f64 {
        let nearest = self
            .tables
            .iter()
            .map(|(shape, pose)| nearest_outline_point(shape, pose, position))
            .map(|point| (point, (point - position).norm()))
            .filter(|(_, distance)| *distance <= self.params.table_reach)
            .fold(None, |best: Option<(Point, f64)>, candidate| match best {
                Some(best) if best.1 <= candidate.1 => Some(best),
                _ => Some(candidate),
            });
        match (nearest, shoulder_yaw) {
            (Some((point, distance)), _) if distance > 1e-9 => {
                (point.y - position.y).atan2(point.x - position.x)
            }
            (_, Some(yaw)) => yaw,
            _ => previous,
        }
    }

    fn start_track(&mut self, stamp_ns: u64, measurement: &Measurement) -> Result<TrackId, ObservationError> {
        let slot = self
            .tracks
            .iter()
            .position(Option::is_none)
            .ok_or(ObservationError::TrackCapacity)?;
        let id = self.next_id;
        self.next_id = self.next_id.wrapping_add(1);
        let variance = self.measurement_variance(measurement.reliability);
        self.tracks[slot] = Some(Track {
            id,
            position_map: measurement.position_map,
            variance,
            yaw: self.facing(&measurement.position_map, measurement.shoulder_yaw, 0.0),
            held_reliability: measurement.reliability,
            held_stamp_ns: stamp_ns,
            last_stamp_ns: stamp_ns,
        });
        Ok(id)
    }

    fn measurement_variance(&self, reliability: f64) -> f64 {
        self.params.measurement_sigma * self.params.measurement_sigma / reliability.max(0.05)
    }

    fn update_track(&mut self, slot: usize, stamp_ns: u64, measurement: &Measurement) -> TrackId {
        let noise = self.measurement_variance(measurement.reliability);
        let mut track = self.tracks[slot].expect("updated slots hold a track");
        // Static model: predict = same position, variance grows; update = scalar Kalman gain.
        let elapsed = seconds_between(track.last_stamp_ns, stamp_ns);
        let predicted = track.variance + self.params.process_noise * elapsed;
        let gain = predicted / (predicted + noise);
        track.position_map += (measurement.position_map - track.position_map) * gain;
        track.variance = (1.0 - gain) * predicted;
        track.last_stamp_ns = track.last_stamp_ns.max(stamp_ns);
        track.yaw = self.facing(&track.position_map, measurement.shoulder_yaw, track.yaw);
        // eq. 4.2: only a more reliable observation replaces the held reliability.
        if measurement.reliability > track.reliability_at(stamp_ns) {
            track.held_reliability = measurement.reliability;
            track.held_stamp_ns = stamp_ns;
        }
        self.tracks[slot] = Some(track);
        track.id
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SECOND: u64 = 1_000_000_000;

    /// A person at (x, y) facing +x, every joint at `confidence` (legs at `legs`).
    fn person(x: f64, y: f64, confidence: f64, legs: f64, stamp_ns: u64) -> PersonObservation {
        let mut joints = [Joint::default(); JOINT_COUNT];
        for (i, joint) in joints.iter_mut().enumerate() {
            let lower = JOINT_WEIGHTS[i] < 1.0;
            joint.confidence = if lower { legs } else { confidence };
            joint.position_map = [x, y, 1.0];
        }
        // Facing +x: the right shoulder at −y, the left at +y.
        joints[RIGHT_SHOULDER].position_map = [x, y - 0.2, 1.4];
        joints[LEFT_SHOULDER].position_map = [x, y + 0.2, 1.4];
        PersonObservation { stamp_ns, joints }
    }

    /// A tracker without tables that has seen `observation` from the origin, and its track.
    fn tracking_one(observation: &PersonObservation) -> (PersonTracker, TrackId) {
        let mut tracker = PersonTracker::new(TrackerParams::default(), &[]);
        let id = tracker.observe(observation, &Point::origin()).unwrap();
        (tracker, id)
    }

    #[test]
    fn reliability_is_weighted_confidence_times_depth_factor() {
        let viewpoint = Point::new(0.0, 0.0);
        let measured = measure(&person(2.0, 0.0, 0.8, 0.8, 0), &viewpoint).unwrap();
        assert!((measured.reliability - 0.8 / (1.0 + 0.285 * 4.0)).abs() < 1e-12);
        assert!((measured.position_map - Point::new(2.0, 0.0)).norm() < 1e-12);
        let yaw = measured.shoulder_yaw.unwrap();
        assert!(yaw.abs() < 1e-12, "facing +x: {yaw}");
    }

    #[test]
    fn hidden_legs_cost_less_than_hidden_arms() {
        let viewpoint = Point::new(0.0, 0.0);
        let legs_hidden = measure(&person(1.0, 0.0, 0.9, 0.0, 0), &viewpoint)
            .unwrap()
            .reliability;
        let mut arms_hidden = person(1.0, 0.0, 0.9, 0.9, 0);
        for joint in [3, 4, 6, 7, 15, 16, 17, 18] {
            arms_hidden.joints[joint].confidence = 0.0;
        }
        let arms_hidden = measure(&arms_hidden, &viewpoint).unwrap().reliability;
        assert!(legs_hidden > arms_hidden);
    }

    #[test]
    fn bad_input_is_rejected_and_counted() {
        let mut tracker = PersonTracker::new(TrackerParams::default(), &[]);
        let viewpoint = Point::new(0.0, 0.0);
        let mut nan = person(1.0, 0.0, 0.9, 0.9, 0);
        nan.joints[4].position_map[1] = f64::NAN;
        let mut high = person(1.0, 0.0, 0.9, 0.9, 0);
        high.joints[0].confidence = 1.2;
        let mut negative = high;
        negative.joints[0].confidence = -0.1;
        let nobody = person(1.0, 0.0, 0.0, 0.0, 0);
        for (observation, error) in [
            (nan, ObservationError::NonFinite),
            (high, ObservationError::ConfidenceOutOfRange),
            (negative, ObservationError::ConfidenceOutOfRange),
            (nobody, ObservationError::NoJoints),
        ] {
            assert_eq!(tracker.observe(&observation, &viewpoint), Err(error));
        }
        let good = person(1.0, 0.0, 0.9, 0.9, 0);
        assert_eq!(
            tracker.observe(&good, &Point::new(f64::INFINITY, 0.0)),
            Err(ObservationError::NonFinite)
        );
        let counts = tracker.rejected();
        assert_eq!(
            counts,
            RejectionCounts {
                non_finite: 2,
                confidence_out_of_range: 2,
                no_joints: 1,
                track_capacity: 0
            }
        );
        assert_eq!(tracker.tracks().count(), 0);
    }

    #[test]
    fn held_reliability_decays_as_sqrt_and_track_is_dropped_at_zero() {
        let (mut tracker, id) = tracking_one(&person(1.0, 0.0, 0.9, 0.9, 0));
        let r0 = tracker.track(id).unwrap().held_reliability;
        for tenths in 0..5 {
            let t = tenths as f64 * 0.1;
            let expected = (r0 * r0 - 0.8 * t).max(0.0).sqrt();
            let stamp = tenths * SECOND / 10;
            assert!((tracker.track(id).unwrap().reliability_at(stamp) - expected).abs() < 1e-12);
        }
        let lifetime = r0 * r0 / 0.8;
        assert_eq!(tracker.advance((0.9 * lifetime * 1e9) as u64), 0);
        assert_eq!(tracker.advance((1.01 * lifetime * 1e9) as u64), 1);
        assert!(tracker.track(id).is_none());
    }

    #[test]
    fn only_a_more_reliable_observation_replaces_the_held_one() {
        let (mut tracker, id) = tracking_one(&person(1.0, 0.0, 0.9, 0.9, 0));
        let first = tracker.track(id).unwrap().held_reliability;
        // A weaker view 0.1 s later: held reliability keeps decaying from the first.
        tracker
            .observe(&person(1.02, 0.0, 0.3, 0.3, SECOND / 10), &Point::origin())
            .unwrap();
        let track = tracker.track(id).unwrap();
        assert_eq!((track.held_reliability, track.held_stamp_ns), (first, 0));
        assert!(
            track.position_map.x > 1.0,
            "the position still follows the observation"
        );
        // A stronger one replaces it.
        tracker
            .observe(&person(1.0, 0.0, 1.0, 1.0, SECOND / 5), &Point::origin())
            .unwrap();
        let track = tracker.track(id).unwrap();
        assert!(track.held_reliability > first);
        assert_eq!(track.held_stamp_ns, SECOND / 5);
    }

    #[test]
    fn kalman_filter_settles_on_a_static_person() {
        let (mut tracker, first) = tracking_one(&person(2.0, 1.0, 0.9, 0.9, 0));
        let single = tracker.track(first).unwrap().variance;
        let mut id = first;
        for k in 1..50u64 {
            let wobble = if k % 2 == 0 { 0.04 } else { -0.04 };
            id = tracker
                .observe(
                    &person(2.0 + wobble, 1.0, 0.9, 0.9, k * SECOND / 5),
                    &Point::origin(),
                )
                .unwrap();
        }
        let track = tracker.track(id).unwrap();
        assert_eq!(tracker.tracks().count(), 1);
        assert!((track.position_map - Point::new(2.0, 1.0)).norm() < 0.03);
        assert_eq!(id, first);
        assert!(track.variance < 0.5 * single);
    }

    #[test]
    fn person_faces_the_nearest_table_else_their_shoulders() {
        let table = Shape::Rect {
            length: 1.6,
            width: 0.5,
        };
        let tables = [
            (table, Pose::new(2.0, 2.0, 0.0)),
            (table, Pose::new(5.0, 5.0, 0.0)),
        ];
        let mut tracker = PersonTracker::new(TrackerParams::default(), &tables);
        // Seated off the table's middle: faces the table's edge, not its centre.
        let seated = tracker
            .observe(&person(1.5, 1.4, 0.9, 0.9, 0), &Point::origin())
            .unwrap();
        let yaw = tracker.track(seated).unwrap().yaw;
        assert!(
            (yaw - std::f64::consts::FRAC_PI_2).abs() < 1e-9,
            "towards the table: {yaw}"
        );
        let standing = tracker
            .observe(&person(8.0, 1.0, 0.9, 0.9, 0), &Point::origin())
            .unwrap();
        assert!(
            tracker.track(standing).unwrap().yaw.abs() < 1e-9,
            "from the shoulders"
        );
    }

    #[test]
    fn two_people_in_one_frame_keep_their_own_tracks() {
        let mut tracker = PersonTracker::new(TrackerParams::default(), &[]);
        let mut results = [None; 2];
        let frame = [person(1.0, 0.0, 0.9, 0.9, 0), person(1.6, 0.0, 0.9, 0.9, 0)];
        tracker.observe_frame(&frame, &Point::origin(), &mut results);
        let (a, b) = (results[0].unwrap().unwrap(), results[1].unwrap().unwrap());
        assert_ne!(a, b);
        let next = [
            person(1.55, 0.0, 0.9, 0.9, SECOND / 5),
            person(1.05, 0.0, 0.9, 0.9, SECOND / 5),
        ];
        tracker.observe_frame(&next, &Point::origin(), &mut results);
        assert_eq!(
            (results[0].unwrap().unwrap(), results[1].unwrap().unwrap()),
            (b, a)
        );
        let mut estimates = [PersonEstimate {
            pose_map_person: Pose::new(0.0, 0.0, 0.0),
            reliability: 0.0,
        }; 4];
        assert_eq!(tracker.estimates(SECOND / 5, &mut estimates), 2);
    }

    #[test]
    fn a_full_tracker_rejects_new_people() {
        let mut tracker = PersonTracker::new(TrackerParams::default(), &[]);
        for i in 0..MAX_TRACKS {
            tracker
                .observe(&person(i as f64 * 2.0, 0.0, 0.9, 0.9, 0), &Point::origin())
                .unwrap();
        }
        let extra = person(100.0, 0.0, 0.9, 0.9, 0);
        assert_eq!(
            tracker.observe(&extra, &Point::origin()),
            Err(ObservationError::TrackCapacity)
        );
        assert_eq!(tracker.rejected().track_capacity, 1);
    }
}
