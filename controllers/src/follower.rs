//! The fuzzy-potential path follower (FPM, §2.5.2, §4.6.4) for a differential-drive base.
//!
//! Each step, in the robot frame:
//!
//! 1. **Subgoal** (§4.6.4): the farthest point of the path within `subgoal_radius` (0.9 m) of
//!    the robot, searched forward from the previous subgoal over the contiguous stretch of path
//!    inside that circle, so the subgoal never moves backwards and a path that bends back close
//!    to itself (around a table) is not short-cut, and at most `subgoal_arc_limit` (1.2 m) of
//!    path ahead of the robot's projection onto the path, so a path that turns round the end of
//!    a thin wall inside the circle does not put the subgoal behind the wall. When the robot has
//!    left the circle around
//!    its subgoal (an avoidance detour) the subgoal catches up with the first point ahead, within
//!    `subgoal_search_length` of path, that is inside the circle again.
//! 2. **Goal membership** over the [`HEADING_COUNT`] candidate headings and the exact subgoal
//!    direction: a triangle peaked at the subgoal direction
//!    ([`goal_membership`](crate::membership::goal_membership)).
//! 3. **Obstacle membership** per heading from its free distances over the scan points and any
//!    known obstacle points ([`FreeDistances`], [`obstacle_membership`]), for two discs: the
//!    footprint (`robot_radius + hard_margin`) and the footprint plus margin
//!    (`robot_radius + obstacle_margin`). Each free distance maps to a ramp, 0 when the heading
//!    runs into something within `stop_distance`, 1 when it is free as far as the robot needs to
//!    go (to the subgoal, at most `clear_distance`); the membership is
//!    `ramp(hard) · (soft_floor + (1 − soft_floor) · ramp(soft))`. The closer the obstacle, the
//!    lower the membership; a heading the footprint cannot take is refused, one that only
//!    violates the margin is kept at `soft_floor` (0.3), so the robot keeps its margin where it
//!    can and creeps through the narrowest passages the planner plans (`FollowerParams::for_passages`). Within
//!    `margin_fade_distance` of the goal the margin shrinks to 0, so a goal closer than the margin
//!    to an obstacle (an action position beside a table) can still be reached.
//! 4. **Combination** by minimum; the heading with the highest membership wins. Ties go to the
//!    exact subgoal direction, then to the candidate nearest the subgoal direction, then to the
//!    lower index. Candidates within `HEADING_STEP` (5°) of the heading chosen in the previous
//!    step, taken in the map frame so that it stays put while the robot turns towards it, get a
//!    `heading_hysteresis` bonus in this choice (not in the speed), so the robot does not dither
//!    between two nearly equal ways round an obstacle.
//! 5. **Command**: turn rate `turn_gain · heading error`; forward speed
//!    `max_vx · membership · (1 − |error| / rotate_in_place_error)` (so 0, rotation in place, for a
//!    large heading error), at most what stops the robot within the free distance straight ahead
//!    (`sqrt(2 · braking_decel · (free − stop_distance))`) and within the remaining path length
//!    (the same braking profile and `approach_gain · remaining`), then the hard velocity and
//!    acceleration limits ([`VelocityLimiter`]).
//!
//! **Arrival**: once the subgoal is the path's end and the robot is within `position_tolerance`
//! of it (and, with a goal heading, within `heading_tolerance` of it, turning in place), the
//! follower reports [`FollowerStatus::Arrived`] and commands a stop. It only starts again when
//! pushed farther than `position_tolerance_exit` (or turned farther than
//! `heading_tolerance_exit`): the gap between the two tolerances is the hysteresis that makes
//! the robot stop once instead of hunting around the goal.
//!
//! **Narrow passages**: where no heading keeps the margin (best membership below
//! `tracking_membership`, 0.35, or below `tracking_clear_path_membership`, 0.55, when the
//! footprint can drive straight to the pursuit point), the follower tracks the planned path by
//! pure pursuit instead: the point `tracking_lookahead` (0.2 m) of path ahead of the robot's
//! projection, but not past the next vertex until the projection is within
//! `tracking_vertex_capture` (3 cm) of it, so it drives into a bend and turns there instead of
//! cutting it; at `tracking_speed_fraction` of the top speed, braking to keep
//! `tracking_stop_distance` (4 cm) straight ahead. A planned passage two centimetres wider than
//! the robot on each side is driven this way.
//!
//! **Local minimum**: when the path progress (subgoal arc length minus the distance to it) has
//! not grown by `progress_epsilon` for `stuck_time`, or when no heading has `min_membership` for
//! `blocked_time`, the follower reports [`FollowerStatus::Stuck`] with the subgoal, commands a
//! stop, and stays stuck until a new path is set (the planner adds an obstacle potential at the
//! subgoal and re-plans, §4.6.4).

use core::fmt;

use crate::limits::{VelocityCommand, VelocityLimiter, VelocityLimits};
use crate::math::{wrap_angle, Pose2, Vec2};
use crate::membership::{
    heading_angle, obstacle_membership, obstacle_ramp, BeamDirections, FreeDistances, HeadingSet,
    EXTRA_HEADINGS, FORWARD_HEADING, HEADING_COUNT, HEADING_STEP,
};
use crate::scan::{LaserScan, ScanError};
use crate::time::Stamp;

/// Where the first of the two nearer path points lies between the robot's projection onto the
/// path and the subgoal, as a fraction of that stretch's length. The second is the
/// pure-pursuit point of path tracking (`tracking_lookahead` ahead, stopping at the next
/// vertex), so its free distance also tells whether the path ahead is drivable.
pub const NEAR_POINT_FRACTIONS: [f64; 1] = [0.5];

/// Goal membership of the headings to the nearer path points: well below the subgoal's 1, so
/// they only win when every other heading is poor (a heading that avoids an obstacle keeps a
/// goal membership above 0.6 up to 70° off the subgoal direction). They are a fallback for
/// passages the straight line to the subgoal cannot enter, not a shorter look-ahead.
pub const NEAR_POINT_PREFERENCE: [f64; 2] = [0.6, 0.5];

/// Largest scan whose beam directions the follower keeps between steps (a 360° scan at 0.25°);
/// larger scans work, computing their directions every step.
pub const CACHED_BEAMS: usize = 1441;

/// Index of the pursuit point among the extra headings.
const PURSUIT_TARGET: usize = 2;

/// Parameters of the [`FuzzyPotentialFollower`]. The defaults are for a 0.22 m service robot in
/// a café at 0.5 m/s; each field says what it trades.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FollowerParams {
    /// Radius of the circular footprint, metres.
    pub robot_radius: f64,
    /// Added to the footprint for the **hard** disc, metres: headings on which this disc runs
    /// into something within `stop_distance` are refused. The planner's paths keep a margin
    /// only where there is room for it and may pass obstacles a centimetre or two beyond the
    /// footprint radius (exp3's 0.48 m gap for a 0.44 m robot), so the default is 0: the
    /// footprint itself.
    pub hard_margin: f64,
    /// Added to the footprint for the **soft** disc, metres: headings on which this disc runs
    /// into something keep only `soft_floor` of their obstacle membership, so the robot keeps
    /// this clearance wherever it can and still passes narrower gaps, slowly.
    pub obstacle_margin: f64,
    /// Obstacle membership a heading keeps when only the soft disc is blocked on it.
    pub soft_floor: f64,
    /// Within this remaining path length of the goal the soft margin shrinks linearly to 0,
    /// metres: the planner may put a goal (an action position) closer than the margin to an
    /// obstacle, and a margin the goal itself violates would keep the robot circling it.
    pub margin_fade_distance: f64,
    /// Subgoal look-ahead radius, metres (0.9 m, §4.6.4).
    pub subgoal_radius: f64,
    /// Path length ahead of the subgoal searched for a point to catch up with after a detour,
    /// metres.
    pub subgoal_search_length: f64,
    /// Longest stretch of path between the robot's projection onto the path and the subgoal,
    /// metres: where the path bends round a thin obstacle within the subgoal circle, the
    /// subgoal stops short of the bend's far side.
    pub subgoal_arc_limit: f64,
    /// Free distance at which a heading has full obstacle membership regardless of how far the
    /// subgoal is, metres; also the horizon beyond which obstacles are ignored.
    pub clear_distance: f64,
    /// Free distance at and below which a heading has obstacle membership 0, metres.
    pub stop_distance: f64,
    /// Below this best membership no heading is acceptable.
    pub min_membership: f64,
    /// Selection bonus of candidates near the heading chosen in the previous step.
    pub heading_hysteresis: f64,
    /// Turn rate per radian of heading error, 1/s.
    pub turn_gain: f64,
    /// Heading error at which forward speed reaches 0 (rotation in place), radians.
    pub rotate_in_place_error: f64,
    /// Deceleration planned with for the speed bounds, m/s²; below `limits.max_ax`, so the
    /// robot can always brake within the free distance it sees.
    pub braking_decel: f64,
    /// Speed per metre of remaining path near the goal, 1/s.
    pub approach_gain: f64,
    /// Distance to the path's end at which the robot has arrived, metres.
    pub position_tolerance: f64,
    /// Distance from the path's end beyond which an arrived robot starts again, metres.
    pub position_tolerance_exit: f64,
    /// Heading error at which an arrived robot is aligned with a goal heading, radians.
    pub heading_tolerance: f64,
    /// Heading error beyond which an aligned robot turns again, radians.
    pub heading_tolerance_exit: f64,
    /// Progress that counts as progress, metres.
    pub progress_epsilon: f64,
    /// Time without progress before the follower reports stuck, seconds. Longer than turning
    /// round in place (π / `max_wz` plus ramps).
    pub stuck_time: f64,
    /// Time without an acceptable heading before the follower reports stuck, seconds.
    pub blocked_time: f64,
    /// Best membership below which the follower tracks the path instead (narrow passages).
    pub tracking_membership: f64,
    /// Best membership below which the follower tracks the path when the footprint can drive
    /// straight to the pursuit point: in a passage the planner found, where the margin cannot
    /// be kept, the escape headings that keep it (goal membership about 0.5) would otherwise
    /// win and turn the robot about.
    pub tracking_clear_path_membership: f64,
    /// Pure-pursuit look-ahead along the path while tracking, metres.
    pub tracking_lookahead: f64,
    /// Speed while tracking, as a fraction of `limits.max_vx`.
    pub tracking_speed_fraction: f64,
    /// While tracking, the pursuit point stops at the next vertex of the path until the robot's
    /// projection is this close to it, metres: the robot drives into a bend and turns there
    /// instead of cutting it (in a gap two centimetres wider than the robot, a cut corner is a
    /// collision the hard disc refuses, and the robot stalls).
    pub tracking_vertex_capture: f64,
    /// Free distance straight ahead kept in reserve by the braking bound while tracking a path
    /// the footprint can drive to the pursuit point, metres (`stop_distance` otherwise): at the
    /// creep speed the robot brakes within 2 cm, and the full reserve would stop it in every
    /// gap that is only a little wider than itself.
    pub tracking_stop_distance: f64,
    /// Largest growth of the hard and soft discs when neighbouring beams are merged into one
    /// point, metres ([`FreeDistances::with_merge_tolerance`]): merging saves work on near
    /// obstacles, and the growth makes the footprint look larger, so it stays a small part of
    /// the narrowest passage's side clearance ([`for_passages`](Self::for_passages)).
    pub merge_tolerance: f64,
    /// Hard velocity and acceleration limits.
    pub limits: VelocityLimits,
}

/// Part of a passage's side clearance the merging of beams may take
/// ([`FollowerParams::merge_tolerance`]).
pub const MERGE_SHARE_OF_PASSAGE_CLEARANCE: f64 = 0.15;

impl FollowerParams {
    /// The defaults for a robot of `robot_radius` that is to drive every passage at least
    /// `2 · (robot_radius + passage_clearance)` wide, the narrowest the planner plans through
    /// (the planner's `movement::PASSAGE_CLEARANCE`).
    ///
    /// In such a passage the follower has `passage_clearance` on either side for tracking
    /// error, range noise and its own conservatism. Its hard disc is the footprint itself
    /// (`hard_margin` 0: any margin would be taken from that allowance) and the merging of
    /// beams grows it by at most [`MERGE_SHARE_OF_PASSAGE_CLEARANCE`] of the clearance (3 mm
    /// at 2 cm). The soft margin keeps its 10 cm: where a passage cannot give it, the follower
    /// tracks the planned path instead (module docs, "Narrow passages").
    pub fn for_passages(robot_radius: f64, passage_clearance: f64) -> Self {
        let passage_clearance = if passage_clearance > 0.0 {
            passage_clearance
        } else {
            0.0
        };
        Self {
            robot_radius,
            hard_margin: 0.0,
            merge_tolerance: MERGE_SHARE_OF_PASSAGE_CLEARANCE * passage_clearance,
            ..Self::default()
        }
    }
}

impl Default for FollowerParams {
    fn default() -> Self {
        Self {
            robot_radius: 0.22,
            hard_margin: 0.0,
            obstacle_margin: 0.10,
            soft_floor: 0.3,
            margin_fade_distance: 0.6,
            subgoal_radius: 0.9,
            subgoal_search_length: 2.0,
            subgoal_arc_limit: 1.2,
            clear_distance: 1.0,
            stop_distance: 0.12,
            min_membership: 0.1,
            heading_hysteresis: 0.1,
            turn_gain: 2.0,
            rotate_in_place_error: 1.0,
            braking_decel: 0.5,
            approach_gain: 1.0,
            position_tolerance: 0.10,
            position_tolerance_exit: 0.25,
            heading_tolerance: 0.10,
            heading_tolerance_exit: 0.30,
            progress_epsilon: 0.10,
            stuck_time: 5.0,
            blocked_time: 0.5,
            tracking_membership: 0.35,
            tracking_clear_path_membership: 0.55,
            tracking_lookahead: 0.2,
            tracking_speed_fraction: 0.3,
            tracking_vertex_capture: 0.03,
            tracking_stop_distance: 0.04,
            merge_tolerance: crate::membership::MERGE_TOLERANCE,
            limits: VelocityLimits::default(),
        }
    }
}

/// Why the follower is stuck.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StuckCause {
    /// No path progress for `stuck_time`.
    NoProgress,
    /// No heading with `min_membership` for `blocked_time`.
    NoFreeHeading,
}

/// What the follower is doing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FollowerStatus {
    /// Driving along the path (or turning to it).
    Following,
    /// At the path's end within tolerance; the command is a stop.
    Arrived,
    /// In a local minimum; the command is a stop until a new path is set.
    Stuck {
        /// The subgoal when the follower got stuck, map frame: where the planner puts an
        /// obstacle potential before re-planning.
        subgoal: Vec2,
        /// Why.
        cause: StuckCause,
    },
}

/// One step's inputs. Everything is borrowed; nothing is kept after the step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FollowerInput<'a> {
    /// Time of the step.
    pub now: Stamp,
    /// The robot's pose in the map frame.
    pub pose_map_robot: Pose2,
    /// The base's current velocity (the last command sent, or odometry): acceleration limits
    /// apply relative to it, so a safety stop applied after the follower is respected.
    pub velocity: VelocityCommand,
    /// The laser scan, robot frame.
    pub scan: LaserScan<'a>,
    /// Further obstacle points known from elsewhere (the map behind the robot, tracked
    /// people), map frame.
    pub known_obstacles_map: &'a [Vec2],
}

/// One step's result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FollowerOutput {
    /// The command, within the limits.
    pub command: VelocityCommand,
    /// The follower's status after the step.
    pub status: FollowerStatus,
    /// The subgoal, map frame.
    pub subgoal_map: Vec2,
    /// The heading chosen, robot frame, radians.
    pub heading: f64,
    /// Combined membership of the chosen heading.
    pub membership: f64,
    /// Free distance straight ahead, metres (capped at `clear_distance`).
    pub free_ahead: f64,
    /// Scan beams without a valid range this step.
    pub invalid_beams: usize,
}

/// Why a path was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SetPathError {
    /// The path has no point.
    Empty,
    /// A point is not finite.
    NonFinitePoint {
        /// Its index.
        index: usize,
    },
    /// The goal heading is not finite.
    NonFiniteGoalHeading,
}

impl fmt::Display for SetPathError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SetPathError::Empty => f.write_str("path is empty"),
            SetPathError::NonFinitePoint { index } => write!(f, "path point {index} is not finite"),
            SetPathError::NonFiniteGoalHeading => f.write_str("goal heading is not finite"),
        }
    }
}

impl core::error::Error for SetPathError {}

/// Why a step could not run; the caller stops the base (the safety layer does so too).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FollowerStepError {
    /// No path was set.
    NoPath,
    /// The pose is not finite.
    NonFinitePose,
    /// The scan's header is unusable.
    InvalidScan(ScanError),
}

impl fmt::Display for FollowerStepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FollowerStepError::NoPath => f.write_str("no path to follow"),
            FollowerStepError::NonFinitePose => f.write_str("pose is not finite"),
            FollowerStepError::InvalidScan(error) => write!(f, "invalid scan: {error}"),
        }
    }
}

impl core::error::Error for FollowerStepError {}

/// A position along the path: segment `segment` (from point `segment` to `segment + 1`) at
/// parameter `t` in [0, 1]; `arc` is the arc length from the path's start.
#[derive(Debug, Clone, Copy, PartialEq)]
struct PathPosition {
    segment: usize,
    t: f64,
    arc: f64,
}

impl PathPosition {
    const START: PathPosition = PathPosition {
        segment: 0,
        t: 0.0,
        arc: 0.0,
    };
}

/// Where the path is, seen from the robot, in one step (phase 1 of [`FuzzyPotentialFollower::step`]).
#[derive(Debug, Clone, Copy)]
struct StepTargets {
    /// The subgoal, map frame.
    subgoal_map: Vec2,
    /// Distance from the robot to the subgoal, metres.
    subgoal_distance: f64,
    /// Direction of the subgoal, robot frame, radians.
    subgoal_angle: f64,
    /// The way left: to the subgoal, then along the path to its end, metres.
    remaining: f64,
    /// The exact path-point headings' targets, robot frame: the subgoal, the nearer points at
    /// [`NEAR_POINT_FRACTIONS`], the pursuit point ([`PURSUIT_TARGET`]).
    targets_robot: [Vec2; EXTRA_HEADINGS],
}

/// The fuzzy choice among the headings (phase 4).
#[derive(Debug, Clone, Copy)]
struct HeadingChoice {
    /// Robot frame, radians.
    heading: f64,
    /// Combined membership.
    membership: f64,
    /// Membership plus hysteresis bonus: what the choice maximised.
    score: f64,
}

/// Where to steer after the tracking decision (phase 5).
#[derive(Debug, Clone, Copy)]
struct Steering {
    /// Robot frame, radians: the chosen heading, or the pursuit point's while tracking.
    heading: f64,
    /// The membership the forward speed scales with.
    speed_membership: f64,
    /// The footprint can drive straight to the pursuit point.
    path_clear: bool,
}

/// The fuzzy-potential path follower. See the [module documentation](self) for the method.
///
/// [`set_path`](Self::set_path) copies the path (and may allocate, once per plan);
/// [`step`](Self::step) never allocates.
#[derive(Debug, Clone)]
pub struct FuzzyPotentialFollower {
    params: FollowerParams,
    headings: HeadingSet,
    /// Beam directions of the last scan's geometry.
    beam_directions: BeamDirections,
    limiter: VelocityLimiter,
    path: Vec<Vec2>,
    /// Arc length from the start to each point.
    arc_lengths: Vec<f64>,
    goal_heading: Option<f64>,
    subgoal: PathPosition,
    /// The path point nearest the robot, searched forward only.
    projection: PathPosition,
    arrived: bool,
    aligned: bool,
    stuck: Option<FollowerStatus>,
    best_progress: f64,
    best_progress_stamp: Option<Stamp>,
    blocked_since: Option<Stamp>,
    /// The heading chosen in the previous step, map frame, radians.
    previous_heading_map: Option<f64>,
    /// Tracking the path in a narrow passage instead of choosing a fuzzy heading.
    tracking: bool,
}

impl FuzzyPotentialFollower {
    /// A follower with no path.
    pub fn new(params: FollowerParams) -> Self {
        Self {
            params,
            headings: HeadingSet::new(),
            beam_directions: BeamDirections::with_capacity(CACHED_BEAMS),
            limiter: VelocityLimiter::new(params.limits),
            path: Vec::new(),
            arc_lengths: Vec::new(),
            goal_heading: None,
            subgoal: PathPosition::START,
            projection: PathPosition::START,
            arrived: false,
            aligned: false,
            stuck: None,
            best_progress: f64::NEG_INFINITY,
            best_progress_stamp: None,
            blocked_since: None,
            previous_heading_map: None,
            tracking: false,
        }
    }

    /// The parameters.
    pub fn params(&self) -> &FollowerParams {
        &self.params
    }

    /// The path being followed, map frame.
    pub fn path(&self) -> &[Vec2] {
        &self.path
    }

    /// Starts following `path_map` (first point where the robot is, map frame), optionally
    /// turning to `goal_heading` at its end. Clears arrival, stuck state and progress. Reuses the
    /// previous path's storage, so it allocates only when the new path is longer.
    pub fn set_path(&mut self, path_map: &[Vec2], goal_heading: Option<f64>) -> Result<(), SetPathError> {
        if path_map.is_empty() {
            return Err(SetPathError::Empty);
        }
        if let Some(index) = path_map.iter().position(|p| !p.is_finite()) {
            return Err(SetPathError::NonFinitePoint { index });
        }
        if goal_heading.is_some_and(|heading| !heading.is_finite()) {
            return Err(SetPathError::NonFiniteGoalHeading);
        }
        self.path.clear();
        self.path.extend_from_slice(path_map);
        self.arc_lengths.clear();
        let mut arc = 0.0;
        self.arc_lengths.push(0.0);
        for pair in path_map.windows(2) {
            arc += pair[0].distance(pair[1]);
            self.arc_lengths.push(arc);
        }
        self.goal_heading = goal_heading;
        self.subgoal = PathPosition::START;
        self.projection = PathPosition::START;
        self.arrived = false;
        self.aligned = false;
        self.stuck = None;
        self.best_progress = f64::NEG_INFINITY;
        self.best_progress_stamp = None;
        self.blocked_since = None;
        self.previous_heading_map = None;
        self.tracking = false;
        Ok(())
    }

    /// The segment the robot's projection onto the path lies on (from point `k` to `k + 1`),
    /// searched forward only, so a path that passes near itself is not cut short: the path
    /// still ahead is the robot's position, then the points after `k`.
    pub fn projection_segment(&self) -> usize {
        self.projection.segment
    }

    /// Total length of the path, metres.
    pub fn path_length(&self) -> f64 {
        self.arc_lengths.last().copied().unwrap_or(0.0)
    }

    fn point_at(&self, position: PathPosition) -> Vec2 {
        let from = self.path[position.segment];
        match self.path.get(position.segment + 1) {
            Some(&to) => from + (to - from) * position.t,
            None => from,
        }
    }

    fn segment_count(&self) -> usize {
        self.path.len().saturating_sub(1)
    }

    fn position(&self, segment: usize, t: f64) -> PathPosition {
        let length = self
            .arc_lengths
            .get(segment + 1)
            .map_or(0.0, |end| end - self.arc_lengths[segment]);
        PathPosition {
            segment,
            t,
            arc: self.arc_lengths[segment] + t * length,
        }
    }

    fn at_end(&self, position: PathPosition) -> bool {
        self.segment_count() == 0 || (position.segment + 1 == self.segment_count() && position.t >= 1.0)
    }

    /// Moves the projection (the nearest path point) forward, never beyond the subgoal.
    fn advance_projection(&mut self, robot_map: Vec2) {
        let mut best = self.projection;
        let mut best_distance = self.point_at(best).distance(robot_map);
        let last = self.subgoal.segment.min(self.segment_count().saturating_sub(1));
        for segment in self.projection.segment..=last {
            if segment >= self.segment_count() {
                break;
            }
            let (from, to) = (self.path[segment], self.path[segment + 1]);
            let direction = to - from;
            let length_squared = direction.norm_squared();
            let mut t = if length_squared < 1e-18 {
                0.0
            } else {
                ((robot_map - from).dot(direction) / length_squared).clamp(0.0, 1.0)
            };
            if segment == self.projection.segment {
                t = t.max(self.projection.t);
            }
            if segment == self.subgoal.segment {
                t = t.min(self.subgoal.t);
            }
            let candidate = self.position(segment, t);
            let distance = self.point_at(candidate).distance(robot_map);
            if distance < best_distance && candidate.arc >= self.projection.arc {
                best = candidate;
                best_distance = distance;
            }
        }
        self.projection = best;
    }

    /// The path position at arc length `arc` (clamped to the path), searching forward from
    /// `from`.
    fn position_at_arc(&self, from: PathPosition, arc: f64) -> PathPosition {
        let mut segment = from.segment;
        while segment + 1 < self.segment_count() && self.arc_lengths[segment + 1] < arc {
            segment += 1;
        }
        if self.segment_count() == 0 {
            return PathPosition::START;
        }
        let length = self.arc_lengths[segment + 1] - self.arc_lengths[segment];
        let t = if length > 1e-12 {
            ((arc - self.arc_lengths[segment]) / length).clamp(0.0, 1.0)
        } else {
            1.0
        };
        self.position(segment, t)
    }

    /// Moves the subgoal forward (only) for a robot at `robot_map`.
    fn advance_subgoal(&mut self, robot_map: Vec2) {
        let radius = self.params.subgoal_radius;
        let radius_squared = radius * radius;
        if self.point_at(self.subgoal).distance(robot_map) > radius {
            // Catch up after a detour: the first point ahead, within the search length, that
            // is inside the circle again.
            let limit = self.subgoal.arc + self.params.subgoal_search_length;
            let mut found = None;
            let mut t_from = self.subgoal.t;
            for segment in self.subgoal.segment..self.segment_count() {
                if self.arc_lengths[segment] > limit {
                    break;
                }
                let (from, to) = (self.path[segment], self.path[segment + 1]);
                if let Some((entry, _)) = circle_interval(from, to, robot_map, radius_squared) {
                    let t = entry.max(t_from);
                    if t <= 1.0 && (from + (to - from) * t).distance(robot_map) <= radius + 1e-9 {
                        let candidate = self.position(segment, t);
                        if candidate.arc <= limit {
                            found = Some(candidate);
                        }
                        break;
                    }
                }
                t_from = 0.0;
            }
            match found {
                Some(position) => self.subgoal = position,
                None => return,
            }
        }
        // Walk forward over the contiguous stretch inside the circle.
        loop {
            let segment = self.subgoal.segment;
            if segment >= self.segment_count() {
                return;
            }
            let (from, to) = (self.path[segment], self.path[segment + 1]);
            let exit = match circle_interval(from, to, robot_map, radius_squared) {
                Some((_, exit)) => exit,
                // A zero-length segment: pass over it.
                None if (to - from).norm_squared() < 1e-18 => 1.0,
                None => return,
            };
            if exit >= 1.0 {
                self.subgoal = self.position(segment, 1.0);
                if segment + 1 < self.segment_count() {
                    self.subgoal = self.position(segment + 1, 0.0);
                    continue;
                }
                return;
            }
            if exit > self.subgoal.t {
                self.subgoal = self.position(segment, exit);
            }
            return;
        }
    }

    /// One control step: the command for the robot at `input.pose_map_robot`.
    ///
    /// The phases, in order (see the [module documentation](self)): where the path is
    /// ([`locate_targets`](Self::locate_targets)), how far each heading is free
    /// ([`free_distances`](Self::free_distances)), arrival, the fuzzy heading choice, path
    /// tracking in narrow passages, local-minimum detection, the wanted command, the limits.
    pub fn step(&mut self, input: &FollowerInput<'_>) -> Result<FollowerOutput, FollowerStepError> {
        if self.path.is_empty() {
            return Err(FollowerStepError::NoPath);
        }
        if !input.pose_map_robot.is_finite() {
            return Err(FollowerStepError::NonFinitePose);
        }
        input.scan.validate().map_err(FollowerStepError::InvalidScan)?;
        let pose = input.pose_map_robot;

        let targets = self.locate_targets(pose);
        let (free, invalid_beams) = self.free_distances(input, &targets);
        let free_ahead = free.hard[FORWARD_HEADING];
        let heading_error_at_goal = self.update_arrival(&targets, pose.yaw);
        let choice = self.choose_heading(&free, &targets, pose.yaw);
        let steering = self.steer(&free, &targets, choice);
        self.previous_heading_map = Some(steering.heading + pose.yaw);
        self.detect_local_minimum(input.now, &targets, choice.membership);
        let (wanted, status) = self.wanted_command(
            &targets,
            choice.membership,
            steering,
            heading_error_at_goal,
            free_ahead,
        );
        let command = self.limiter.limit(wanted, input.velocity, input.now);
        Ok(FollowerOutput {
            command,
            status,
            subgoal_map: targets.subgoal_map,
            heading: steering.heading,
            membership: choice.membership,
            free_ahead,
            invalid_beams,
        })
    }

    /// Phase 1, subgoal and targets: moves the subgoal and the projection for the robot at
    /// `pose` and returns the subgoal and the exact path-point headings in the robot frame.
    fn locate_targets(&mut self, pose: Pose2) -> StepTargets {
        let robot_map = pose.position;
        self.advance_subgoal(robot_map);
        self.advance_projection(robot_map);
        // At most `subgoal_arc_limit` of path ahead of the robot's projection: a path that bends
        // round the end of a thin wall stays inside the 0.9 m circle and would otherwise put the
        // subgoal behind the wall.
        let limit = self.projection.arc + self.params.subgoal_arc_limit;
        if self.subgoal.arc > limit {
            self.subgoal = self.position_at_arc(self.projection, limit);
        }
        let subgoal_map = self.point_at(self.subgoal);
        let subgoal_robot = pose.to_local(subgoal_map);
        let subgoal_distance = subgoal_robot.norm();
        let remaining = (self.path_length() - self.subgoal.arc).max(0.0) + subgoal_distance;

        // The subgoal and two path points between the robot's projection and the subgoal, at
        // NEAR_POINT_FRACTIONS of the way and the pursuit point: when the straight line to the
        // subgoal clips a corner (a gap barely wider than the robot, entered off-centre), a
        // nearer point on the path still leads into it.
        let mut targets_robot = [subgoal_robot; EXTRA_HEADINGS];
        for (target, fraction) in targets_robot.iter_mut().skip(1).zip(NEAR_POINT_FRACTIONS) {
            let arc = self.projection.arc + fraction * (self.subgoal.arc - self.projection.arc);
            *target = pose.to_local(self.point_at(self.position_at_arc(self.projection, arc)));
        }
        let pursuit_arc = self.tracking_target_arc().min(self.subgoal.arc);
        targets_robot[PURSUIT_TARGET] =
            pose.to_local(self.point_at(self.position_at_arc(self.projection, pursuit_arc)));
        StepTargets {
            subgoal_map,
            subgoal_distance,
            subgoal_angle: subgoal_robot.angle(),
            remaining,
            targets_robot,
        }
    }

    /// Phase 2, free distances: of every candidate heading and of the exact path-point
    /// headings, over the scan and the known obstacle points; and the count of invalid beams.
    fn free_distances(&mut self, input: &FollowerInput<'_>, targets: &StepTargets) -> (FreeDistances, usize) {
        let params = &self.params;
        let pose = input.pose_map_robot;
        let directions = targets.targets_robot.map(|target| {
            if target.norm_squared() > 1e-18 {
                target * (1.0 / target.norm())
            } else {
                Vec2::new(1.0, 0.0)
            }
        });
        let fade = (targets.remaining / params.margin_fade_distance.max(1e-6)).min(1.0);
        let mut free = FreeDistances::new(
            params.robot_radius + params.hard_margin,
            params.robot_radius + params.hard_margin.max(params.obstacle_margin * fade),
            params.clear_distance,
            directions,
        )
        .with_merge_tolerance(params.merge_tolerance);
        let cached = self.beam_directions.update(&input.scan);
        let invalid_beams = free.add_scan_cached(
            &self.headings,
            cached.then_some(&self.beam_directions),
            &input.scan,
        );
        for &point_map in input.known_obstacles_map {
            free.add_point_robot(&self.headings, pose.to_local(point_map));
        }
        (free, invalid_beams)
    }

    /// Phase 3, arrival with hysteresis: latches `arrived` and `aligned`; returns the heading
    /// error to the goal heading, if the path has one.
    fn update_arrival(&mut self, targets: &StepTargets, yaw: f64) -> Option<f64> {
        let params = &self.params;
        let at_end = self.at_end(self.subgoal);
        let goal_distance = if at_end {
            targets.subgoal_distance
        } else {
            f64::INFINITY
        };
        if self.arrived {
            if goal_distance > params.position_tolerance_exit {
                self.arrived = false;
                self.aligned = false;
                self.best_progress_stamp = None;
            }
        } else if goal_distance <= params.position_tolerance {
            self.arrived = true;
            self.aligned = false;
        }
        let heading_error_at_goal = self.goal_heading.map(|heading| wrap_angle(heading - yaw));
        if self.arrived {
            match heading_error_at_goal {
                None => self.aligned = true,
                Some(error) if self.aligned && error.abs() > params.heading_tolerance_exit => {
                    self.aligned = false
                }
                Some(error) if !self.aligned && error.abs() <= params.heading_tolerance => {
                    self.aligned = true
                }
                Some(_) => {}
            }
        }
        heading_error_at_goal
    }

    /// Phase 4, the fuzzy combination: goal and obstacle memberships by minimum, the best score
    /// (membership plus hysteresis bonus) wins; the exact path points first, then the bins.
    fn choose_heading(&self, free: &FreeDistances, targets: &StepTargets, yaw: f64) -> HeadingChoice {
        let best = self.choose_path_point(free, targets, yaw);
        self.choose_bin(free, targets, yaw, best)
    }

    /// The exact path points: the subgoal (goal membership 1), then the nearer points (goal
    /// membership NEAR_POINT_PREFERENCE[k]), each needing to be free as far as it is.
    fn choose_path_point(&self, free: &FreeDistances, targets: &StepTargets, yaw: f64) -> HeadingChoice {
        let params = &self.params;
        let soft_floor = params.soft_floor.clamp(0.0, 1.0);
        let obstacle_of = |hard: f64, soft: f64, needed: f64| {
            let needed = needed.min(params.clear_distance);
            obstacle_membership(hard, params.stop_distance, needed)
                * (soft_floor + (1.0 - soft_floor) * obstacle_membership(soft, params.stop_distance, needed))
        };
        let mut best = HeadingChoice {
            heading: targets.subgoal_angle,
            membership: f64::NEG_INFINITY,
            score: f64::NEG_INFINITY,
        };
        for k in 0..EXTRA_HEADINGS {
            let preference = if k == 0 { 1.0 } else { NEAR_POINT_PREFERENCE[k - 1] };
            let angle = targets.targets_robot[k].angle();
            let needed = targets.targets_robot[k].norm();
            let membership = preference.min(obstacle_of(free.extra_hard[k], free.extra_soft[k], needed));
            let score = membership + self.hysteresis_bonus(angle + yaw);
            if score > best.score {
                best = HeadingChoice {
                    heading: angle,
                    membership,
                    score,
                };
            }
        }
        best
    }

    /// The candidate bins, against the `best` of the path points: the same memberships as
    /// `obstacle_membership` and `goal_membership`, with the ramp's divisor, the subgoal
    /// offset's wrap and the hysteresis reference taken out of the loop (72 bins a step).
    fn choose_bin(
        &self,
        free: &FreeDistances,
        targets: &StepTargets,
        yaw: f64,
        mut best: HeadingChoice,
    ) -> HeadingChoice {
        let params = &self.params;
        let soft_floor = params.soft_floor.clamp(0.0, 1.0);
        let (ramp_lower, ramp_scale) = obstacle_ramp(
            params.stop_distance,
            targets.subgoal_distance.min(params.clear_distance),
        );
        let ramp = |free: f64| ((free - ramp_lower) * ramp_scale).clamp(0.0, 1.0);
        let previous_robot = self.previous_heading_map.map(|previous| previous - yaw);
        let bonus_reach = HEADING_STEP + 1e-9;
        let mut best_index = None;
        let mut best_offset = 0.0;
        for index in 0..HEADING_COUNT {
            let angle = heading_angle(index);
            let offset = wrap_angle(angle - targets.subgoal_angle).abs();
            let goal = (1.0 - offset * core::f64::consts::FRAC_1_PI).clamp(0.0, 1.0);
            let obstacle =
                ramp(free.hard[index]) * (soft_floor + (1.0 - soft_floor) * ramp(free.soft[index]));
            let membership = goal.min(obstacle);
            let bonus = match previous_robot {
                Some(previous) if wrap_angle(angle - previous).abs() <= bonus_reach => {
                    params.heading_hysteresis
                }
                _ => 0.0,
            };
            let score = membership + bonus;
            let better =
                score > best.score || (score == best.score && best_index.is_some() && offset < best_offset);
            if better {
                best = HeadingChoice {
                    heading: angle,
                    membership,
                    score,
                };
                best_index = Some(index);
                best_offset = offset;
            }
        }
        best
    }

    /// Phase 5, tracking mode: switches path tracking on or off by the chosen membership and
    /// returns where to steer and the membership the speed scales with.
    ///
    /// Narrow passages: where no heading keeps the margin (every membership at or below
    /// `tracking_membership`, or `tracking_clear_path_membership` when the footprint can drive
    /// straight to the pursuit point), the planned path itself is the best guide, and the fuzzy
    /// choice of a straight line to a point 0.9 m ahead cuts the corners that lead into a gap
    /// barely wider than the robot. There the follower tracks the path by pure pursuit with a
    /// short look-ahead (`tracking_lookahead` of path beyond the robot's projection, not past
    /// the next bend until it is there) at a creep, the braking bound on the free distance
    /// straight ahead still applying. It leaves the mode when the best membership is 0.1 above
    /// the threshold.
    fn steer(&mut self, free: &FreeDistances, targets: &StepTargets, choice: HeadingChoice) -> Steering {
        let params = &self.params;
        let pursuit_robot = targets.targets_robot[PURSUIT_TARGET];
        let pursuit_distance = pursuit_robot.norm();
        let path_clear =
            free.extra_hard[PURSUIT_TARGET] >= pursuit_distance.min(params.clear_distance) - 1e-6;
        let threshold = if path_clear {
            params
                .tracking_membership
                .max(params.tracking_clear_path_membership)
        } else {
            params.tracking_membership
        };
        if choice.membership < threshold {
            self.tracking = true;
        } else if choice.membership > threshold + 0.1 {
            self.tracking = false;
        }
        if self.tracking && !self.arrived && pursuit_robot.norm_squared() > 1e-12 {
            Steering {
                heading: pursuit_robot.angle(),
                speed_membership: self.params.tracking_speed_fraction,
                path_clear,
            }
        } else {
            Steering {
                heading: choice.heading,
                speed_membership: choice.membership,
                path_clear,
            }
        }
    }

    /// Phase 6, local-minimum detection (not while arrived): no path progress for
    /// `stuck_time`, or no heading with `min_membership` for `blocked_time`, latches `stuck`.
    fn detect_local_minimum(&mut self, now: Stamp, targets: &StepTargets, membership: f64) {
        let params = &self.params;
        let progress = self.subgoal.arc - targets.subgoal_distance;
        if self.arrived {
            self.blocked_since = None;
        } else if self.stuck.is_none() {
            match self.best_progress_stamp {
                Some(stamp) if progress <= self.best_progress + params.progress_epsilon => {
                    if now.seconds_since(stamp) >= params.stuck_time {
                        self.stuck = Some(FollowerStatus::Stuck {
                            subgoal: targets.subgoal_map,
                            cause: StuckCause::NoProgress,
                        });
                    }
                }
                _ => {
                    self.best_progress = progress;
                    self.best_progress_stamp = Some(now);
                }
            }
            if membership < params.min_membership {
                let since = *self.blocked_since.get_or_insert(now);
                if self.stuck.is_none() && now.seconds_since(since) >= params.blocked_time {
                    self.stuck = Some(FollowerStatus::Stuck {
                        subgoal: targets.subgoal_map,
                        cause: StuckCause::NoFreeHeading,
                    });
                }
            } else {
                self.blocked_since = None;
            }
        }
    }

    /// Phase 7, the wanted command before the limits, and the status: a stop when stuck or
    /// arrived (turning to the goal heading first), else turn towards the steered heading and
    /// drive at the speed the membership, the alignment and the braking bounds allow.
    fn wanted_command(
        &self,
        targets: &StepTargets,
        membership: f64,
        steering: Steering,
        heading_error_at_goal: Option<f64>,
        free_ahead: f64,
    ) -> (VelocityCommand, FollowerStatus) {
        let params = &self.params;
        if let Some(stuck) = self.stuck {
            (VelocityCommand::ZERO, stuck)
        } else if self.arrived {
            match heading_error_at_goal {
                Some(error) if !self.aligned => (
                    VelocityCommand::new(0.0, params.turn_gain * error),
                    FollowerStatus::Following,
                ),
                _ => (VelocityCommand::ZERO, FollowerStatus::Arrived),
            }
        } else if membership < params.min_membership {
            (VelocityCommand::ZERO, FollowerStatus::Following)
        } else {
            let remaining = targets.remaining;
            let error = steering.heading;
            let alignment = (1.0 - error.abs() / params.rotate_in_place_error.max(1e-6)).max(0.0);
            let braking = 2.0 * params.braking_decel.max(0.0);
            // The free distance kept in reserve; near the goal no more than the obstacle ramp
            // keeps for the remaining way (see `obstacle_ramp`), or a goal a few centimetres
            // from a table is never reached.
            let reserve = if self.tracking && steering.path_clear {
                params.tracking_stop_distance
            } else {
                params.stop_distance
            };
            let reserve = reserve.min(obstacle_ramp(params.stop_distance, remaining).0);
            let vx = (params.limits.max_vx * steering.speed_membership * alignment)
                .min((braking * (free_ahead - reserve).max(0.0)).sqrt())
                .min((braking * remaining).sqrt())
                .min(params.approach_gain * remaining);
            (
                VelocityCommand::new(vx, params.turn_gain * error),
                FollowerStatus::Following,
            )
        }
    }

    /// Arc length of the pursuit point while tracking: `tracking_lookahead` beyond the
    /// projection, but not beyond the next vertex of the path unless the projection is within
    /// `tracking_vertex_capture` of it (then not beyond the one after).
    fn tracking_target_arc(&self) -> f64 {
        let params = &self.params;
        let wanted = self.projection.arc + params.tracking_lookahead;
        let vertex_after = |segment: usize| self.arc_lengths.get(segment + 1).copied().unwrap_or(wanted);
        let next = vertex_after(self.projection.segment);
        if next - self.projection.arc > params.tracking_vertex_capture {
            wanted.min(next)
        } else {
            wanted.min(vertex_after(self.projection.segment + 1))
        }
    }

    /// Selection bonus for a candidate at `heading_map` (map frame): within one heading step of
    /// the previous choice.
    fn hysteresis_bonus(&self, heading_map: f64) -> f64 {
        match self.previous_heading_map {
            Some(previous) if wrap_angle(heading_map - previous).abs() <= HEADING_STEP + 1e-9 => {
                self.params.heading_hysteresis
            }
            _ => 0.0,
        }
    }
}

/// The parameter interval `[entry, exit]` along the line `from + t · (to − from)` inside the
/// circle of squared radius `radius_squared` around `centre`; `None` for a zero-length segment
/// or a line that misses the circle.
fn circle_interval(from: Vec2, to: Vec2, centre: Vec2, radius_squared: f64) -> Option<(f64, f64)> {
    let direction = to - from;
    let a = direction.norm_squared();
    if a < 1e-18 {
        return None;
    }
    let offset = from - centre;
    let b = 2.0 * direction.dot(offset);
    let c = offset.norm_squared() - radius_squared;
    let discriminant = b * b - 4.0 * a * c;
    if discriminant < 0.0 {
        return None;
    }
    let root = discriminant.sqrt();
    Some(((-b - root) / (2.0 * a), (-b + root) / (2.0 * a)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::PI;

    /// A full-circle scan, one beam per degree, every range `far` except where `near` says.
    struct ScanBuffer {
        ranges: [f32; 360],
    }

    impl ScanBuffer {
        fn open(far: f32) -> Self {
            Self { ranges: [far; 360] }
        }

        /// Beams `degrees` (robot frame, -180..180) at `range`.
        fn set(&mut self, degrees: core::ops::RangeInclusive<i32>, range: f32) -> &mut Self {
            for degree in degrees {
                self.ranges[(degree + 180).rem_euclid(360) as usize] = range;
            }
            self
        }

        fn scan(&self) -> LaserScan<'_> {
            LaserScan {
                angle_min: -PI,
                angle_increment: PI / 180.0,
                range_min: 0.05,
                range_max: 30.0,
                ranges: &self.ranges,
            }
        }
    }

    fn input<'a>(now: f64, pose: Pose2, velocity: VelocityCommand, scan: LaserScan<'a>) -> FollowerInput<'a> {
        FollowerInput {
            now: Stamp::from_secs_f64(now),
            pose_map_robot: pose,
            velocity,
            scan,
            known_obstacles_map: &[],
        }
    }

    fn straight_path() -> [Vec2; 2] {
        [Vec2::new(0.0, 0.0), Vec2::new(5.0, 0.0)]
    }

    /// A follower with the default parameters on `path`.
    fn follower_on(path: &[Vec2], goal_heading: Option<f64>) -> FuzzyPotentialFollower {
        let mut follower = FuzzyPotentialFollower::new(FollowerParams::default());
        follower.set_path(path, goal_heading).unwrap();
        follower
    }

    /// The first step of a new follower on `path` at `pose`, in an open room.
    fn first_step_on(path: &[Vec2], pose: Pose2) -> FollowerOutput {
        step_at(&mut follower_on(path, None), 0.0, pose, &ScanBuffer::open(20.0))
    }

    /// One step at `pose` at `now` seconds, the base standing still.
    fn step_at(
        follower: &mut FuzzyPotentialFollower,
        now: f64,
        pose: Pose2,
        scan: &ScanBuffer,
    ) -> FollowerOutput {
        follower
            .step(&input(now, pose, VelocityCommand::ZERO, scan.scan()))
            .unwrap()
    }

    #[test]
    fn subgoal_is_farthest_path_point_within_radius() {
        let out = first_step_on(&straight_path(), Pose2::new(0.0, 0.3, 0.0));
        // 0.9 m circle around (0, 0.3) meets the x axis at sqrt(0.81 − 0.09).
        assert!((out.subgoal_map.x - 0.72f64.sqrt()).abs() < 1e-9);
        assert!(out.subgoal_map.y.abs() < 1e-12);
    }

    #[test]
    fn subgoal_never_moves_backwards() {
        let mut follower = follower_on(&straight_path(), None);
        let scan = ScanBuffer::open(20.0);
        let ahead = step_at(&mut follower, 0.0, Pose2::new(2.0, 0.0, 0.0), &scan);
        assert!(ahead.subgoal_map.x > 2.8);
        // Robot pushed back to the start: the subgoal stays where it was.
        let back = step_at(&mut follower, 0.1, Pose2::new(0.0, 0.0, 0.0), &scan);
        assert_eq!(back.subgoal_map, ahead.subgoal_map);
    }

    #[test]
    fn subgoal_does_not_short_cut_a_path_that_bends_back() {
        // Out along y = 0, round a 0.6 m wide obstacle, back along y = 0.6.
        let path = [
            Vec2::new(0.0, 0.0),
            Vec2::new(2.0, 0.0),
            Vec2::new(2.0, 0.6),
            Vec2::new(0.0, 0.6),
        ];
        let out = first_step_on(&path, Pose2::new(0.3, 0.0, 0.0));
        // The return leg passes within 0.9 m, but the subgoal stays on the first leg.
        assert!((out.subgoal_map.x - 1.2).abs() < 1e-9 && out.subgoal_map.y.abs() < 1e-12);
    }

    #[test]
    fn subgoal_catches_up_after_a_detour() {
        let mut follower = follower_on(&straight_path(), None);
        let scan = ScanBuffer::open(20.0);
        step_at(&mut follower, 0.0, Pose2::new(0.0, 0.0, 0.0), &scan);
        // The robot went round something and is now beside x = 2.2, 1 m off the path.
        let out = step_at(&mut follower, 0.1, Pose2::new(2.2, 0.5, 0.0), &scan);
        assert!((out.subgoal_map.x - (2.2 + 0.56f64.sqrt())).abs() < 1e-9);
    }

    #[test]
    fn obstacle_on_the_path_turns_the_heading_away() {
        let mut follower = follower_on(&straight_path(), None);
        let mut scan = ScanBuffer::open(20.0);
        let free_out = step_at(&mut follower, 0.0, Pose2::new(0.0, 0.0, 0.0), &scan);
        assert!(free_out.heading.abs() < 1e-12);
        assert_eq!(free_out.membership, 1.0);
        // A post 0.6 m ahead, 10° wide.
        scan.set(-5..=5, 0.6);
        let mut follower = follower_on(&straight_path(), None);
        let out = step_at(&mut follower, 0.0, Pose2::new(0.0, 0.0, 0.0), &scan);
        assert!(out.heading.abs() > 0.3, "heading {}", out.heading);
        assert!(out.membership < 1.0);
        assert!(out.free_ahead < 0.6);
    }

    #[test]
    fn known_obstacle_points_repel_like_scan_points() {
        let mut follower = follower_on(&straight_path(), None);
        let scan = ScanBuffer::open(20.0);
        let known = [Vec2::new(0.6, 0.0)];
        let mut step_input = input(0.0, Pose2::new(0.0, 0.0, 0.0), VelocityCommand::ZERO, scan.scan());
        step_input.known_obstacles_map = &known;
        let out = follower.step(&step_input).unwrap();
        assert!(out.heading.abs() > 0.3);
        assert!(out.free_ahead < 0.4);
    }

    #[test]
    fn large_heading_error_turns_in_place() {
        // Facing +y while the path runs along +x: turn clockwise, no forward motion.
        let out = first_step_on(&straight_path(), Pose2::new(0.0, 0.0, PI / 2.0));
        assert_eq!(out.command.vx, 0.0);
        assert!(out.command.wz < 0.0);
        assert_eq!(out.status, FollowerStatus::Following);
    }

    #[test]
    fn speed_ramps_within_acceleration_limit() {
        let params = FollowerParams::default();
        let mut follower = FuzzyPotentialFollower::new(params);
        follower.set_path(&straight_path(), None).unwrap();
        let scan = ScanBuffer::open(20.0);
        let mut velocity = VelocityCommand::ZERO;
        for k in 0..40 {
            let out = follower
                .step(&input(
                    k as f64 * 0.05,
                    Pose2::new(0.0, 0.0, 0.0),
                    velocity,
                    scan.scan(),
                ))
                .unwrap();
            assert!(out.command.vx - velocity.vx <= params.limits.max_ax * params.limits.max_dt + 1e-12);
            if k > 0 {
                assert!(out.command.vx - velocity.vx <= params.limits.max_ax * 0.05 + 1e-12);
            }
            assert!(params.limits.admits(out.command));
            velocity = out.command;
        }
        assert!((velocity.vx - params.limits.max_vx).abs() < 1e-9);
    }

    #[test]
    fn arrival_latches_with_hysteresis_and_aligns_goal_heading() {
        let mut follower = follower_on(&[Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0)], Some(PI / 2.0));
        let scan = ScanBuffer::open(20.0);
        // 8 cm short of the end, facing +x: arrived in position, turning to +y.
        let turning = step_at(&mut follower, 0.0, Pose2::new(0.92, 0.0, 0.0), &scan);
        assert_eq!(turning.status, FollowerStatus::Following);
        assert_eq!(turning.command.vx, 0.0);
        assert!(turning.command.wz > 0.0);
        // Aligned: arrived.
        let arrived = step_at(&mut follower, 0.1, Pose2::new(0.92, 0.0, PI / 2.0 - 0.05), &scan);
        assert_eq!(arrived.status, FollowerStatus::Arrived);
        assert_eq!(arrived.command, VelocityCommand::ZERO);
        // Pushed 0.2 m away and turned by 0.2 rad: still inside both exit tolerances.
        let nudged = step_at(&mut follower, 0.2, Pose2::new(0.8, 0.0, PI / 2.0 - 0.2), &scan);
        assert_eq!(nudged.status, FollowerStatus::Arrived);
        // Pushed 0.3 m: follows again.
        let pushed = step_at(&mut follower, 0.3, Pose2::new(0.7, 0.0, 0.0), &scan);
        assert_eq!(pushed.status, FollowerStatus::Following);
        assert!(pushed.command.vx > 0.0);
    }

    #[test]
    fn enclosed_robot_reports_no_free_heading() {
        let mut follower = follower_on(&straight_path(), None);
        let mut scan = ScanBuffer::open(20.0);
        scan.set(-180..=179, 0.3);
        let pose = Pose2::new(0.0, 0.0, 0.0);
        let first = step_at(&mut follower, 0.0, pose, &scan);
        assert_eq!(first.status, FollowerStatus::Following);
        assert_eq!(first.command, VelocityCommand::ZERO);
        let later = step_at(&mut follower, 0.6, pose, &scan);
        assert!(matches!(
            later.status,
            FollowerStatus::Stuck {
                cause: StuckCause::NoFreeHeading,
                ..
            }
        ));
    }

    #[test]
    fn no_progress_reports_stuck_with_subgoal_until_new_path() {
        let params = FollowerParams::default();
        let mut follower = FuzzyPotentialFollower::new(params);
        follower.set_path(&straight_path(), None).unwrap();
        let scan = ScanBuffer::open(20.0);
        let pose = Pose2::new(1.0, 0.0, 0.0);
        let mut last = None;
        // The robot does not move, whatever is commanded (a wheel is blocked).
        for k in 0..=110 {
            let out = step_at(&mut follower, k as f64 * 0.05, pose, &scan);
            if k as f64 * 0.05 < params.stuck_time - 1e-9 {
                assert_eq!(out.status, FollowerStatus::Following, "step {k}");
            }
            last = Some(out);
        }
        let last = last.unwrap();
        match last.status {
            FollowerStatus::Stuck { subgoal, cause } => {
                assert_eq!(cause, StuckCause::NoProgress);
                assert!((subgoal.x - 1.9).abs() < 1e-9);
            }
            other => panic!("expected stuck, got {other:?}"),
        }
        assert_eq!(last.command, VelocityCommand::ZERO);
        // A new path clears it.
        follower
            .set_path(&[Vec2::new(1.0, 0.0), Vec2::new(1.0, 3.0)], None)
            .unwrap();
        let out = step_at(&mut follower, 6.0, pose, &scan);
        assert_eq!(out.status, FollowerStatus::Following);
    }

    #[test]
    fn bad_inputs_are_typed_errors() {
        let mut follower = FuzzyPotentialFollower::new(FollowerParams::default());
        let scan = ScanBuffer::open(20.0);
        let pose = Pose2::new(0.0, 0.0, 0.0);
        assert_eq!(
            follower.step(&input(0.0, pose, VelocityCommand::ZERO, scan.scan())),
            Err(FollowerStepError::NoPath)
        );
        assert_eq!(follower.set_path(&[], None), Err(SetPathError::Empty));
        assert_eq!(
            follower.set_path(&[Vec2::ZERO, Vec2::new(f64::NAN, 0.0)], None),
            Err(SetPathError::NonFinitePoint { index: 1 })
        );
        assert_eq!(
            follower.set_path(&[Vec2::ZERO], Some(f64::INFINITY)),
            Err(SetPathError::NonFiniteGoalHeading)
        );
        follower.set_path(&straight_path(), None).unwrap();
        assert_eq!(
            follower.step(&input(
                0.0,
                Pose2::new(f64::NAN, 0.0, 0.0),
                VelocityCommand::ZERO,
                scan.scan()
            )),
            Err(FollowerStepError::NonFinitePose)
        );
        let mut bad = scan.scan();
        bad.range_max = -1.0;
        assert_eq!(
            follower.step(&input(0.0, pose, VelocityCommand::ZERO, bad)),
            Err(FollowerStepError::InvalidScan(ScanError::InvalidRangeLimits))
        );
    }

    #[test]
    fn subgoal_stays_within_arc_limit_round_a_thin_obstacle() {
        // Up 0.6 m, across 0.2 m, down 0.8 m: round the end of a thin wall, all inside 0.9 m.
        let path = [
            Vec2::new(0.0, 0.0),
            Vec2::new(0.0, 0.6),
            Vec2::new(0.2, 0.6),
            Vec2::new(0.2, -0.2),
        ];
        let out = first_step_on(&path, Pose2::new(0.0, 0.0, PI / 2.0));
        // 1.2 m of path from the robot's projection (the start): on the way down, at y = 0.2,
        // not at the far end behind the wall.
        assert!(
            out.subgoal_map.distance(Vec2::new(0.2, 0.2)) < 1e-9,
            "{:?}",
            out.subgoal_map
        );
    }

    #[test]
    fn narrow_corridor_switches_to_path_tracking() {
        // Walls 0.26 m either side of the path: no heading keeps the 10 cm margin.
        let mut scan = ScanBuffer::open(20.0);
        for degree in -180..180i32 {
            let angle = f64::from(degree).to_radians();
            if angle.sin().abs() > 0.05 {
                let range = (0.26 / angle.sin().abs()).min(20.0);
                scan.set(degree..=degree, range as f32);
            }
        }
        let mut follower = follower_on(&straight_path(), None);
        // 3 cm left of the path, facing along it.
        let pose = Pose2::new(1.0, 0.03, 0.0);
        let mut velocity = VelocityCommand::ZERO;
        let mut out = None;
        for k in 0..10 {
            let step = follower
                .step(&input(k as f64 * 0.05, pose, velocity, scan.scan()))
                .unwrap();
            velocity = step.command;
            out = Some(step);
        }
        let out = out.unwrap();
        assert!(out.membership < FollowerParams::default().tracking_membership);
        // Pure pursuit of the path point 0.2 m ahead of the projection (the fuzzy choice would
        // aim at the subgoal 0.9 m ahead, atan2(-0.03, 0.9)), and a creep.
        assert!((out.heading - (-0.03f64).atan2(0.2)).abs() < 1e-9, "{out:?}");
        assert!(out.command.vx > 0.0);
        assert!(out.command.vx <= 0.3 * FollowerParams::default().limits.max_vx + 1e-9);
    }

    #[test]
    fn pursuit_point_waits_at_a_bend_until_the_robot_is_there() {
        let path = [Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), Vec2::new(1.0, 1.0)];
        let mut follower = follower_on(&path, None);
        let scan = ScanBuffer::open(20.0);
        let mut at = |x: f64, now: f64| {
            step_at(&mut follower, now, Pose2::new(x, 0.0, 0.0), &scan);
            follower.tracking_target_arc()
        };
        // 15 cm before the bend: the look-ahead (20 cm) stops at the vertex, no corner cut.
        assert!((at(0.85, 0.0) - 1.0).abs() < 1e-9);
        // Within the 3 cm capture of the vertex: 20 cm on, along the next leg.
        assert!((at(0.98, 0.1) - 1.18).abs() < 1e-9);
    }

    #[test]
    fn goal_a_few_centimetres_from_a_wall_is_reached() {
        // The goal at x = 0.5, a wall across the path at x = 0.735: the footprint at the goal
        // keeps 1.5 cm. Driven straight, with the scan moving as the robot does.
        let mut follower = follower_on(&[Vec2::new(0.0, 0.0), Vec2::new(0.5, 0.0)], None);
        let (mut x, mut velocity) = (0.0, VelocityCommand::ZERO);
        let mut status = FollowerStatus::Following;
        for k in 0..200 {
            let mut scan = ScanBuffer::open(20.0);
            for degree in -60..=60i32 {
                let angle = f64::from(degree).to_radians();
                scan.set(degree..=degree, ((0.735 - x) / angle.cos()) as f32);
            }
            let out = follower
                .step(&input(
                    k as f64 * 0.05,
                    Pose2::new(x, 0.0, 0.0),
                    velocity,
                    scan.scan(),
                ))
                .unwrap();
            velocity = out.command;
            x += velocity.vx * 0.05;
            assert!(0.735 - x > 0.22, "touched the wall at x = {x}");
            status = out.status;
        }
        assert_eq!(status, FollowerStatus::Arrived, "stopped at x = {x}");
    }

    #[test]
    fn single_point_path_is_a_goal() {
        let out = first_step_on(&[Vec2::new(0.5, 0.0)], Pose2::new(0.0, 0.0, 0.0));
        assert_eq!(out.subgoal_map, Vec2::new(0.5, 0.0));
        assert!(out.command.vx > 0.0);
    }
}
