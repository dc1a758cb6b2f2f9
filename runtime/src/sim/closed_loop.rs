//! The closed loop: simulated sensors → freshness check → follower → safety stop → unicycle
//! base, at a fixed step, recording every tick.
//!
//! Each tick at time `t`: the laser measures at the true pose (unless the scan is made stale by
//! a [`StaleWindow`], in which case the previous scan and its stamp are kept), the pose input is
//! the true pose (likewise); [`InputFreshness`] stops the robot when an input is too old;
//! otherwise the follower steps with the last command sent as the base's velocity, and the
//! [`SafetyStop`] may replace its command by a stop. The command drives the base for `dt`
//! ([`integrate`]), and the clearance at the new pose is recorded. A `Stuck` report calls the
//! re-plan hook; its path, if any, is followed from there.

use controllers::follower::{
    FollowerInput, FollowerOutput, FollowerParams, FollowerStatus, FuzzyPotentialFollower, SetPathError,
    StuckCause,
};
use controllers::limits::VelocityCommand;
use controllers::math::{Pose2, Vec2};
use controllers::safety::{InputFreshness, SafetyStop, SafetyStopParams, StopReason};
use controllers::time::Stamp;

use super::kinematics::integrate;
use super::laser::{Laser, LaserConfig};
use super::world::SimWorld;

/// Which input a [`StaleWindow`] freezes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StaleInputKind {
    /// The laser scan.
    Scan,
    /// The localisation pose.
    Pose,
}

/// An input that stops arriving from `from` until `until` (seconds): its last value and stamp
/// are held, as the runtime's latest-value-wins subscriber would hold them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaleWindow {
    /// Which input.
    pub input: StaleInputKind,
    /// Start, seconds.
    pub from: f64,
    /// End, seconds.
    pub until: f64,
}

/// Everything a closed-loop run is configured with.
#[derive(Debug, Clone, PartialEq)]
pub struct ClosedLoopConfig {
    /// Control and integration step, seconds.
    pub dt: f64,
    /// The laser.
    pub laser: LaserConfig,
    /// The follower.
    pub follower: FollowerParams,
    /// The safety stop.
    pub safety: SafetyStopParams,
    /// Input age limits.
    pub freshness: InputFreshness,
    /// Inputs frozen for a while.
    pub stale: Vec<StaleWindow>,
    /// Most re-plans per [`ClosedLoop::follow`] call.
    pub max_replans: usize,
    /// Give the follower the known obstacles' outlines (sampled every 5 cm, within its
    /// horizon) as known obstacle points, as the runtime gives it the map: the laser sees 270°,
    /// and an obstacle just behind the robot otherwise appears and disappears as it turns.
    pub known_obstacles: bool,
}

impl ClosedLoopConfig {
    /// 20 Hz control, a 1 081-beam laser, default controllers for a robot of `robot_radius`.
    pub fn for_robot(robot_radius: f64) -> Self {
        Self {
            dt: 0.05,
            laser: LaserConfig::hokuyo_1081(),
            follower: FollowerParams {
                robot_radius,
                ..FollowerParams::default()
            },
            safety: SafetyStopParams {
                robot_radius,
                ..SafetyStopParams::default()
            },
            freshness: InputFreshness::default(),
            stale: Vec::new(),
            max_replans: 8,
            known_obstacles: true,
        }
    }
}

/// One recorded tick.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Time at the start of the tick, seconds.
    pub time: f64,
    /// True pose after the tick.
    pub pose: Pose2,
    /// Command sent to the base during the tick.
    pub command: VelocityCommand,
    /// The follower's output: its command before the safety stop, status, subgoal, heading and
    /// membership (`None`: it did not run this tick).
    pub follower: Option<FollowerOutput>,
    /// Why the command was replaced by a stop, if it was.
    pub stop: Option<StopReason>,
    /// Distance from the footprint to the nearest obstacle or border after the tick, metres
    /// (negative: overlapping).
    pub clearance: f64,
    /// Name of that obstacle (`None`: the map border).
    pub nearest: Option<String>,
    /// Index into [`ClosedLoop::paths`] of the path being followed.
    pub path: usize,
    /// Distance from the robot's centre to that path, metres.
    pub tracking_error: f64,
}

/// A `Stuck` report handed to the re-plan hook.
#[derive(Debug, Clone, Copy)]
pub struct StuckEvent<'a> {
    /// Time, seconds.
    pub time: f64,
    /// The robot's pose.
    pub pose: Pose2,
    /// The subgoal the follower got stuck at.
    pub subgoal: Vec2,
    /// Why.
    pub cause: StuckCause,
    /// The end of the path being followed.
    pub goal: Vec2,
    /// The latest scan's points, map frame.
    pub scan_points_map: &'a [Vec2],
}

/// How a [`ClosedLoop::follow`] call ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FollowOutcome {
    /// Arrived and standing still.
    Arrived {
        /// Time of the tick the follower first reported `Arrived`, seconds.
        arrived_at: f64,
    },
    /// Stuck, and the hook gave no path (or the re-plan budget is spent).
    Stuck {
        /// The subgoal.
        subgoal: Vec2,
        /// Why.
        cause: StuckCause,
    },
    /// The time limit passed first.
    Timeout,
}

/// A re-plan hook that never re-plans.
pub fn no_replan(_: &StuckEvent<'_>) -> Option<Vec<Vec2>> {
    None
}

/// The simulated robot in its world, with its controllers and the record of the run.
#[derive(Debug, Clone)]
pub struct ClosedLoop {
    world: SimWorld,
    config: ClosedLoopConfig,
    laser: Laser,
    follower: FuzzyPotentialFollower,
    safety: SafetyStop,
    pose: Pose2,
    tick: u64,
    sent: VelocityCommand,
    held_pose: Pose2,
    pose_stamp: f64,
    scan_stamp: f64,
    scan_pose: Pose2,
    has_scan: bool,
    samples: Vec<Sample>,
    paths: Vec<Vec<Vec2>>,
    stuck_events: Vec<(f64, Vec2, StuckCause)>,
    known_outline: Vec<Vec2>,
    known_nearby: Vec<Vec2>,
}

impl ClosedLoop {
    /// A robot at `start` in `world`, at time 0.
    pub fn new(world: SimWorld, start: Pose2, config: ClosedLoopConfig) -> Self {
        Self {
            laser: Laser::new(config.laser),
            follower: FuzzyPotentialFollower::new(config.follower),
            safety: SafetyStop::new(config.safety),
            world,
            pose: start,
            tick: 0,
            sent: VelocityCommand::ZERO,
            held_pose: start,
            pose_stamp: 0.0,
            scan_stamp: 0.0,
            scan_pose: start,
            has_scan: false,
            samples: Vec::new(),
            paths: Vec::new(),
            stuck_events: Vec::new(),
            known_outline: Vec::new(),
            known_nearby: Vec::new(),
            config,
        }
    }

    /// The world (to remove an object an action cleared, or add one).
    pub fn world_mut(&mut self) -> &mut SimWorld {
        &mut self.world
    }

    /// The world.
    pub fn world(&self) -> &SimWorld {
        &self.world
    }

    /// The configuration.
    pub fn config(&self) -> &ClosedLoopConfig {
        &self.config
    }

    /// The robot's true pose.
    pub fn pose(&self) -> Pose2 {
        self.pose
    }

    /// Simulated time, seconds.
    pub fn time(&self) -> f64 {
        self.tick as f64 * self.config.dt
    }

    /// Every tick so far.
    pub fn samples(&self) -> &[Sample] {
        &self.samples
    }

    /// Every path followed so far, re-planned ones included.
    pub fn paths(&self) -> &[Vec<Vec2>] {
        &self.paths
    }

    /// Every `Stuck` report so far: time, subgoal, cause.
    pub fn stuck_events(&self) -> &[(f64, Vec2, StuckCause)] {
        &self.stuck_events
    }

    fn stale(&self, input: StaleInputKind, time: f64) -> bool {
        self.config
            .stale
            .iter()
            .any(|w| w.input == input && time >= w.from && time < w.until)
    }

    /// Follows `path` until arrival and standstill, a `Stuck` the hook does not resolve, or
    /// `max_time` seconds.
    pub fn follow(
        &mut self,
        path: &[Vec2],
        goal_heading: Option<f64>,
        max_time: f64,
        replan: &mut dyn FnMut(&StuckEvent<'_>) -> Option<Vec<Vec2>>,
    ) -> Result<FollowOutcome, SetPathError> {
        self.follower.set_path(path, goal_heading)?;
        self.paths.push(path.to_vec());
        // The world may have changed since the last call (an action cleared an object).
        self.known_outline = if self.config.known_obstacles {
            self.world.known_outline_points(self.time(), 0.05)
        } else {
            Vec::new()
        };
        let deadline = self.time() + max_time;
        let mut replans = 0;
        let mut arrived_at = None;
        while self.time() < deadline - 1e-9 {
            let time = self.time();
            let status = self.tick_once();
            match status {
                Some(FollowerStatus::Arrived) => {
                    let first = *arrived_at.get_or_insert(time);
                    if self.sent == VelocityCommand::ZERO {
                        return Ok(FollowOutcome::Arrived { arrived_at: first });
                    }
                }
                Some(FollowerStatus::Stuck { subgoal, cause }) => {
                    self.stuck_events.push((time, subgoal, cause));
                    let goal = *self.follower.path().last().unwrap_or(&subgoal);
                    let points = self.scan_points_map();
                    let event = StuckEvent {
                        time,
                        pose: self.pose,
                        subgoal,
                        cause,
                        goal,
                        scan_points_map: &points,
                    };
                    let new_path = if replans < self.config.max_replans {
                        replan(&event)
                    } else {
                        None
                    };
                    match new_path {
                        Some(new_path) => {
                            replans += 1;
                            self.follower.set_path(&new_path, goal_heading)?;
                            self.paths.push(new_path);
                        }
                        None => return Ok(FollowOutcome::Stuck { subgoal, cause }),
                    }
                }
                Some(FollowerStatus::Following) | None => arrived_at = None,
            }
        }
        Ok(FollowOutcome::Timeout)
    }

    /// Keeps the loop running on the current path for `duration` seconds, whatever the
    /// follower reports (to watch a robot that has arrived).
    pub fn hold(&mut self, duration: f64) {
        let deadline = self.time() + duration;
        while self.time() < deadline - 1e-9 {
            self.tick_once();
        }
    }

    /// The held scan's points in the map frame, seen from the pose it was taken at.
    fn scan_points_map(&self) -> Vec<Vec2> {
        let scan = self.laser.scan();
        let mut points = Vec::new();
        scan.for_each_point(scan.range_max - 1e-6, |_, _, point| {
            points.push(self.scan_pose.to_parent(point))
        });
        points
    }

    /// One tick; the follower's status, when it ran.
    fn tick_once(&mut self) -> Option<FollowerStatus> {
        let time = self.time();
        let dt = self.config.dt;
        if !self.has_scan || !self.stale(StaleInputKind::Scan, time) {
            self.laser.measure(&self.world, time, self.pose);
            self.scan_stamp = time;
            self.scan_pose = self.pose;
            self.has_scan = true;
        }
        if !self.stale(StaleInputKind::Pose, time) {
            self.held_pose = self.pose;
            self.pose_stamp = time;
        }
        let now = Stamp::from_secs_f64(time);
        let freshness = self.config.freshness.check(
            now,
            Stamp::from_secs_f64(self.scan_stamp),
            Stamp::from_secs_f64(self.pose_stamp),
        );
        let scan = self.laser.scan();
        let (command, follower, stop) = match freshness {
            Err(stale) => (VelocityCommand::ZERO, None, Some(StopReason::Stale(stale))),
            Ok(()) => {
                let reach = self.config.follower.clear_distance
                    + self.config.follower.robot_radius
                    + self.config.follower.obstacle_margin;
                let held = self.held_pose.position;
                self.known_nearby.clear();
                self.known_nearby
                    .extend(self.known_outline.iter().filter(|p| p.distance(held) <= reach));
                let input = FollowerInput {
                    now,
                    pose_map_robot: self.held_pose,
                    velocity: self.sent,
                    scan,
                    known_obstacles_map: &self.known_nearby,
                };
                match self.follower.step(&input) {
                    Ok(output) => {
                        let (command, stop) = self.safety.apply(&scan, output.command);
                        (command, Some(output), stop)
                    }
                    // The simulator feeds valid scans and poses and always sets a path first.
                    Err(_) => (VelocityCommand::ZERO, None, None),
                }
            }
        };
        self.pose = integrate(self.pose, command, dt);
        self.sent = command;
        self.tick += 1;
        let radius = self.config.follower.robot_radius;
        let (distance, nearest) = self.world.nearest_at(self.time(), self.pose.position);
        let nearest = nearest.map(str::to_owned);
        self.samples.push(Sample {
            time,
            pose: self.pose,
            command,
            follower,
            stop,
            clearance: distance - radius,
            nearest,
            path: self.paths.len().saturating_sub(1),
            tracking_error: polyline_distance(self.follower.path(), self.pose.position),
        });
        follower.map(|output| output.status)
    }
}

/// Distance from `point` to the polyline `path` (to its only point for a one-point path;
/// ∞ for an empty one).
pub fn polyline_distance(path: &[Vec2], point: Vec2) -> f64 {
    match path {
        [] => f64::INFINITY,
        [only] => only.distance(point),
        _ => path
            .windows(2)
            .map(|pair| {
                let (from, to) = (pair[0], pair[1]);
                let direction = to - from;
                let length_squared = direction.norm_squared();
                let t = if length_squared < 1e-18 {
                    0.0
                } else {
                    ((point - from).dot(direction) / length_squared).clamp(0.0, 1.0)
                };
                (from + direction * t).distance(point)
            })
            .fold(f64::INFINITY, f64::min),
    }
}

/// Figures of a run (or part of one) for the report.
#[derive(Debug, Clone, PartialEq)]
pub struct RunMetrics {
    /// Ticks summarised.
    pub ticks: usize,
    /// Mean distance from the path, metres.
    pub mean_tracking_error: f64,
    /// Largest distance from the path, metres.
    pub max_tracking_error: f64,
    /// Smallest clearance between footprint and any obstacle, metres.
    pub min_clearance: f64,
    /// What that was nearest to (`None`: the border).
    pub min_clearance_to: Option<String>,
    /// Ticks whose command a safety or freshness stop replaced.
    pub stopped_ticks: usize,
}

impl RunMetrics {
    /// Summarises `samples`.
    pub fn of(samples: &[Sample]) -> Self {
        let ticks = samples.len();
        let mean_tracking_error = if ticks == 0 {
            0.0
        } else {
            samples.iter().map(|s| s.tracking_error).sum::<f64>() / ticks as f64
        };
        let max_tracking_error = samples.iter().map(|s| s.tracking_error).fold(0.0, f64::max);
        let closest = samples.iter().min_by(|a, b| a.clearance.total_cmp(&b.clearance));
        Self {
            ticks,
            mean_tracking_error,
            max_tracking_error,
            min_clearance: closest.map_or(f64::INFINITY, |s| s.clearance),
            min_clearance_to: closest.and_then(|s| s.nearest.clone()),
            stopped_ticks: samples.iter().filter(|s| s.stop.is_some()).count(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polyline_distance_handles_degenerate_paths() {
        let path = [
            Vec2::new(0.0, 0.0),
            Vec2::new(2.0, 0.0),
            Vec2::new(2.0, 0.0),
            Vec2::new(2.0, 2.0),
        ];
        assert!((polyline_distance(&path, Vec2::new(1.0, 0.5)) - 0.5).abs() < 1e-12);
        assert!((polyline_distance(&path, Vec2::new(3.0, 1.0)) - 1.0).abs() < 1e-12);
        assert!((polyline_distance(&path, Vec2::new(-1.0, 0.0)) - 1.0).abs() < 1e-12);
        assert_eq!(
            polyline_distance(&[Vec2::new(1.0, 1.0)], Vec2::new(1.0, 2.0)),
            1.0
        );
        assert_eq!(polyline_distance(&[], Vec2::ZERO), f64::INFINITY);
    }
}
