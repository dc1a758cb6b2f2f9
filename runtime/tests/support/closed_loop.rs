//! The closed-loop rig: the runtime's own [`Executor`] (freshness check → follower → safety
//! stop → fallback, exactly as `astron run` ticks it) driving a simulated unicycle base in a
//! simulated world, at a fixed step, recording every tick.
//!
//! Each tick at time `t`: the laser measures at the true pose (unless a [`StaleWindow`] freezes
//! the scan, in which case the previous scan and its stamp are kept, as the runtime's
//! latest-value-wins subscriber would hold them); the pose input is the true pose (likewise).
//! The executor ticks with both, their stamps, and the HRI result of its last request; its
//! command drives the base for `dt` ([`integrate`]), and the clearance at the new pose is
//! recorded.
//!
//! Around the executor the rig plays the rest of the runtime and the robot:
//! - plans come from the runtime's worker function ([`worker::plan`], the action graph of the
//!   world as perceived) or, to follow a given path, a plan of one movement step;
//! - an HRI request is carried out by the simulated world's executive ([`WorldSimulator`]):
//!   its effect changes the world the laser sees, the result is delivered the next tick, and
//!   the world is planned again from where the robot stands (as the runtime re-plans when the
//!   semantic map changes);
//! - a `Stuck` report goes to the re-plan hook; its path replaces the stuck movement step
//!   (the plan's remaining steps follow it).
//!
//! Deterministic: no clock is read; time is the tick count times `dt`.

use std::sync::Arc;

use controllers::follower::{FollowerOutput, StuckCause};
use controllers::limits::{VelocityCommand, VelocityLimits};
use controllers::math::{Pose2, Vec2};
use controllers::safety::StopReason;
use perception_bridge::wire::{Header, HriRequest, HriResult, WireName};
use planner::knowledge::Knowledge;
use planner::plan::{Plan, PlanStep, PlanningResult, Strategy};
use planner::world::World;
use runtime::onboard::executor::{Executor, ExecutorEvent, ExecutorParams, ExecutorState, TickInput};
use runtime::onboard::progress::TaskFailure;
use runtime::onboard::worker::{self, PlanRequest, PlanResponse, ReplanReason, MAX_EXCLUDED};
use runtime::poses;
use runtime::processes::sim_world::WorldSimulator;
use runtime::sim::kinematics::integrate;
use runtime::sim::laser::{Laser, LaserConfig};
use runtime::sim::scene::{SimObstacle, SimScene};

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
    /// The executor: follower, safety stop, input age limits, HRI timeout.
    pub executor: ExecutorParams,
    /// Inputs frozen for a while.
    pub stale: Vec<StaleWindow>,
    /// Most re-plans per movement step.
    pub max_replans: usize,
}

impl ClosedLoopConfig {
    /// 20 Hz control, a 1 081-beam laser, the runtime's executor defaults for a robot of
    /// `robot_radius`.
    pub fn for_robot(robot_radius: f64) -> Self {
        let dt = 0.05;
        let limits = VelocityLimits {
            max_dt: dt,
            ..VelocityLimits::default()
        };
        Self {
            dt,
            laser: LaserConfig::hokuyo_1081(),
            executor: ExecutorParams::for_robot(robot_radius, limits),
            stale: Vec::new(),
            max_replans: 8,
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
    /// The world as it is now (objects an action moved are where they went).
    pub world: &'a SimScene,
}

/// How a movement step (or a run) ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FollowOutcome {
    /// Arrived: the executor reported the movement step done.
    Arrived {
        /// Time of the tick the executor reported the arrival, seconds.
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
    /// The executor has no plan that reaches the goal.
    Unreachable,
    /// The executor's progress check failed the task.
    Failed(TaskFailure),
}

/// A re-plan hook that never re-plans.
pub fn no_replan(_: &StuckEvent<'_>) -> Option<Vec<Vec2>> {
    None
}

/// The action executive of a run with actions, and the obstacles the planner does not know.
#[derive(Debug, Clone)]
struct Surroundings {
    simulated: WorldSimulator,
    unknown: Vec<SimObstacle>,
    knowledge: Arc<Knowledge>,
}

/// The simulated robot in its world, with the runtime's executor and the record of the run.
#[derive(Debug)]
pub struct ClosedLoop {
    world: SimScene,
    config: ClosedLoopConfig,
    laser: Laser,
    executor: Executor,
    /// The world of the plan the executor follows, and its steps.
    plan_world: Option<World>,
    steps: Vec<PlanStep>,
    next_plan_id: u64,
    surroundings: Option<Surroundings>,
    pending_result: Option<HriResult>,
    pose: Pose2,
    tick: u64,
    held_pose: Pose2,
    pose_stamp_ns: u64,
    scan_stamp_ns: u64,
    scan_pose: Pose2,
    /// The scan moved into the base frame, for a mounted laser.
    base_ranges: Vec<f32>,
    has_scan: bool,
    samples: Vec<Sample>,
    paths: Vec<Vec<Vec2>>,
    stuck_events: Vec<(f64, Vec2, StuckCause)>,
    replans: usize,
}

/// Loop time of tick 0, nanoseconds: a stamp of 0 means "never received" to the executor.
const START_NS: u64 = 1_000_000_000;

/// What happened in one tick that the caller acts on.
#[derive(Debug, Clone, Copy, PartialEq)]
enum TickEvent {
    /// A movement step arrived.
    Arrived,
    /// The follower got stuck on the current movement step.
    Stuck { subgoal: Vec2, cause: StuckCause },
    /// An action ended; true when it succeeded.
    ActionEnded(bool),
    /// Every step is done.
    Done,
    /// The executor's progress check failed the task.
    Failed(TaskFailure),
}

impl ClosedLoop {
    /// A robot at `start` in `world`, at time 0, with the runtime's executor and no plan.
    pub fn new(world: SimScene, start: Pose2, config: ClosedLoopConfig) -> Self {
        Self {
            laser: Laser::new(config.laser),
            executor: Executor::new(Arc::new(Knowledge::astron()), config.executor),
            plan_world: None,
            steps: Vec::new(),
            next_plan_id: 1,
            surroundings: None,
            pending_result: None,
            world,
            pose: start,
            tick: 0,
            held_pose: start,
            pose_stamp_ns: 0,
            scan_stamp_ns: 0,
            scan_pose: start,
            base_ranges: Vec::new(),
            has_scan: false,
            samples: Vec::new(),
            paths: Vec::new(),
            stuck_events: Vec::new(),
            replans: 0,
            config,
        }
    }

    /// The world.
    pub fn world(&self) -> &SimScene {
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

    /// The executor.
    pub fn executor(&self) -> &Executor {
        &self.executor
    }

    /// Simulated time, seconds.
    pub fn time(&self) -> f64 {
        self.tick as f64 * self.config.dt
    }

    fn now_ns(&self) -> u64 {
        START_NS + self.tick * (self.config.dt * 1e9).round() as u64
    }

    /// Every tick so far.
    pub fn samples(&self) -> &[Sample] {
        &self.samples
    }

    /// Every path followed so far, re-planned ones included.
    pub fn paths(&self) -> &[Vec<Vec2>] {
        &self.paths
    }

    /// Paths the re-plan hook gave for `Stuck` reports so far.
    pub fn replans(&self) -> usize {
        self.replans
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

    /// Hands the executor `steps` in `world`, as the worker hands it a plan.
    fn adopt(&mut self, world: World, steps: Vec<PlanStep>) {
        let cost = steps.iter().map(PlanStep::cost).sum();
        let plan = Plan {
            steps: steps.clone(),
            cost,
        };
        let result = PlanningResult {
            strategies: vec![Strategy {
                layer: 0,
                changes: Vec::new(),
                cost: Some(cost),
                plan: Some(plan),
            }],
            best: Some(0),
        };
        self.adopt_response(PlanResponse {
            id: self.next_plan_id,
            reason: ReplanReason::Start,
            world,
            result: Ok(result),
            planning_ms: 0.0,
        });
    }

    fn adopt_response(&mut self, response: PlanResponse) {
        self.next_plan_id = response.id + 1;
        self.steps = response
            .result
            .as_ref()
            .ok()
            .and_then(|result| result.best_plan())
            .map_or_else(Vec::new, |plan| plan.steps.clone());
        self.plan_world = Some(response.world.clone());
        self.executor.adopt(response);
    }

    /// Plans the world as the executive has it now from where the robot stands, with the
    /// runtime's worker function, and hands the plan to the executor.
    fn plan_world_now(&mut self, reason: ReplanReason) {
        let Some(surroundings) = &self.surroundings else {
            return;
        };
        let template = surroundings.simulated.current().clone();
        let request = PlanRequest {
            id: self.next_plan_id,
            reason,
            objects: surroundings.simulated.objects(self.now_ns()),
            pose_map_robot: poses::planner_pose(self.pose),
            excluded: [WireName::EMPTY; MAX_EXCLUDED],
            task: None,
        };
        let response = worker::plan(&template, &surroundings.knowledge, &request);
        self.adopt_response(response);
    }

    /// The movement step being followed and its path, when the current step is one.
    fn current_movement(&self) -> Option<(usize, Vec<Vec2>)> {
        let (index, _) = self.executor.current_step()?;
        match self.steps.get(index)? {
            PlanStep::Movement { path, .. } => Some((index, path.iter().copied().map(poses::vec2).collect())),
            PlanStep::Action { .. } => None,
        }
    }

    /// Replaces movement step `index` of the current plan by `path`, keeping the steps after it.
    fn replace_movement(&mut self, index: usize, path: Vec<Vec2>) {
        let Some(world) = self.plan_world.clone() else {
            return;
        };
        let points: Vec<_> = path.iter().copied().map(poses::point).collect();
        let cost = points.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
        let mut steps = vec![PlanStep::Movement { path: points, cost }];
        steps.extend_from_slice(&self.steps[index + 1..]);
        self.adopt(world, steps);
    }

    /// Follows `path` in `world` (the map the executor knows: its outline becomes the
    /// follower's known obstacles) until the executor reports it done, a `Stuck` the hook does
    /// not resolve, or `max_time` seconds.
    pub fn follow(
        &mut self,
        world: &World,
        path: &[Vec2],
        max_time: f64,
        replan: &mut dyn FnMut(&StuckEvent<'_>) -> Option<Vec<Vec2>>,
    ) -> FollowOutcome {
        let points: Vec<_> = path.iter().copied().map(poses::point).collect();
        let cost = points.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
        self.adopt(world.clone(), vec![PlanStep::Movement { path: points, cost }]);
        self.run(max_time, replan, &mut Vec::new())
    }

    /// Plans `world` with the runtime's worker (the action graph, `knowledge`) and executes the
    /// plan: movements through the follower, actions through the simulated executive, which
    /// changes the world; re-planned after each action from where the robot stands. `unknown`
    /// obstacles are in the world the laser sees but not in any plan. One outcome per movement
    /// step in `outcomes`; the run ends at the first one that does not arrive.
    pub fn execute_task(
        &mut self,
        world: &World,
        knowledge: Arc<Knowledge>,
        unknown: Vec<SimObstacle>,
        max_time_per_step: f64,
        replan: &mut dyn FnMut(&StuckEvent<'_>) -> Option<Vec<Vec2>>,
        outcomes: &mut Vec<FollowOutcome>,
    ) {
        self.executor = Executor::new(knowledge.clone(), self.config.executor);
        let simulated = WorldSimulator::new(world.clone(), (*knowledge).clone(), 1, Vec::new());
        self.surroundings = Some(Surroundings {
            simulated,
            unknown,
            knowledge,
        });
        self.refresh_world();
        self.plan_world_now(ReplanReason::Start);
        let last = self.run(max_time_per_step, replan, outcomes);
        outcomes.push(last);
    }

    /// The world the laser sees: the executive's objects as they stand now, and the unknown
    /// obstacles.
    fn refresh_world(&mut self) {
        if let Some(surroundings) = &self.surroundings {
            let mut world = surroundings.simulated.scene().clone();
            world.obstacles.extend(surroundings.unknown.iter().cloned());
            self.world = world;
        }
    }

    /// Ticks until every step is done, a `Stuck` the hook does not resolve, or `max_time`
    /// seconds without a movement step arriving. Arrivals before the end go to `arrivals`.
    fn run(
        &mut self,
        max_time: f64,
        replan: &mut dyn FnMut(&StuckEvent<'_>) -> Option<Vec<Vec2>>,
        arrivals: &mut Vec<FollowOutcome>,
    ) -> FollowOutcome {
        let mut deadline = self.time() + max_time;
        let mut replans = 0;
        let mut last_arrival = None;
        while self.time() < deadline - 1e-9 {
            if self.executor.state() == ExecutorState::Unreachable {
                return FollowOutcome::Unreachable;
            }
            let time = self.time();
            let Some(event) = self.tick_once() else {
                continue;
            };
            match event {
                TickEvent::Arrived => {
                    if let Some(previous) = last_arrival.replace(time) {
                        arrivals.push(FollowOutcome::Arrived { arrived_at: previous });
                    }
                    replans = 0;
                    deadline = self.time() + max_time;
                }
                TickEvent::Done => {
                    return FollowOutcome::Arrived {
                        arrived_at: last_arrival.unwrap_or(time),
                    }
                }
                TickEvent::Failed(failure) => return FollowOutcome::Failed(failure),
                TickEvent::ActionEnded(succeeded) => {
                    if succeeded {
                        // The semantic map changed: plan again from here, as the runtime does.
                        self.plan_world_now(ReplanReason::WorldChanged);
                    }
                }
                TickEvent::Stuck { subgoal, cause } => {
                    self.stuck_events.push((time, subgoal, cause));
                    let Some((index, path)) = self.current_movement() else {
                        return FollowOutcome::Stuck { subgoal, cause };
                    };
                    let goal = *path.last().unwrap_or(&subgoal);
                    let points = self.scan_points_map();
                    let event = StuckEvent {
                        time,
                        pose: self.pose,
                        subgoal,
                        cause,
                        goal,
                        scan_points_map: &points,
                        world: &self.world,
                    };
                    let new_path = if replans < self.config.max_replans {
                        replan(&event)
                    } else {
                        None
                    };
                    match new_path {
                        Some(new_path) => {
                            replans += 1;
                            self.replans += 1;
                            self.replace_movement(index, new_path);
                        }
                        None => return FollowOutcome::Stuck { subgoal, cause },
                    }
                }
            }
        }
        FollowOutcome::Timeout
    }

    /// Keeps the loop running for `duration` seconds, whatever the executor reports (to watch
    /// a robot that has arrived).
    pub fn hold(&mut self, duration: f64) {
        let deadline = self.time() + duration;
        while self.time() < deadline - 1e-9 {
            self.tick_once();
        }
    }

    /// The held scan's points in the map frame, seen from the pose it was taken at.
    fn scan_points_map(&self) -> Vec<Vec2> {
        let scan = self.laser.scan();
        let mount = self.config.laser.mount;
        let mut points = Vec::new();
        scan.for_each_point(scan.range_max - 1e-6, |_, _, point| {
            points.push(self.scan_pose.to_parent(mount.to_parent(point)))
        });
        points
    }

    /// Carries out an HRI request in the simulated world; its result is delivered next tick.
    fn carry_out(&mut self, request: &HriRequest) {
        let Some(surroundings) = self.surroundings.as_mut() else {
            return;
        };
        let outcome = surroundings.simulated.execute(request);
        self.refresh_world();
        self.pending_result = Some(HriResult {
            header: Header {
                stamp_ns: self.now_ns(),
                seq: 0,
            },
            request_id: request.request_id,
            outcome,
            reserved: [0; 7],
        });
    }

    /// One tick; what the caller acts on, if anything happened.
    fn tick_once(&mut self) -> Option<TickEvent> {
        let time = self.time();
        let now_ns = self.now_ns();
        let dt = self.config.dt;
        if !self.has_scan || !self.stale(StaleInputKind::Scan, time) {
            self.laser.measure(&self.world, time, self.pose);
            self.scan_stamp_ns = now_ns;
            self.scan_pose = self.pose;
            self.has_scan = true;
        }
        if !self.stale(StaleInputKind::Pose, time) {
            self.held_pose = self.pose;
            self.pose_stamp_ns = now_ns;
        }
        // A mounted laser's scan reaches the executor in the base frame, as the runtime's
        // input slots move it (`LaserScan::reproject_into`).
        let mount = self.config.laser.mount;
        let scan = if mount == Pose2::default() {
            self.laser.scan()
        } else {
            self.base_ranges.resize(self.laser.ranges().len(), 0.0);
            self.laser.scan().reproject_into(mount, &mut self.base_ranges).0
        };
        let output = self.executor.tick(&TickInput {
            now_ns,
            pose_map_robot: self.held_pose,
            pose_stamp_ns: self.pose_stamp_ns,
            scan,
            scan_stamp_ns: self.scan_stamp_ns,
            hri_result: self.pending_result.take(),
        });
        let command = output.command;
        self.pose = integrate(self.pose, command, dt);
        self.tick += 1;
        if let Some(request) = output.request {
            self.carry_out(&request);
        }
        let mut event = None;
        for happened in output.events() {
            match *happened {
                ExecutorEvent::StepStarted { .. } => {
                    if let Some((_, path)) = self.current_movement() {
                        self.paths.push(path);
                    }
                }
                ExecutorEvent::Arrived { .. } => event = Some(TickEvent::Arrived),
                ExecutorEvent::Stuck => {
                    let stuck = output.follower.and_then(|f| match f.status {
                        controllers::follower::FollowerStatus::Stuck { subgoal, cause } => {
                            Some(TickEvent::Stuck { subgoal, cause })
                        }
                        _ => None,
                    });
                    event = Some(stuck.unwrap_or(TickEvent::Stuck {
                        subgoal: self.pose.position,
                        cause: StuckCause::NoProgress,
                    }));
                }
                ExecutorEvent::ActionSucceeded { .. } => event = Some(TickEvent::ActionEnded(true)),
                ExecutorEvent::ActionFailed { .. } => event = Some(TickEvent::ActionEnded(false)),
                ExecutorEvent::Done => event = Some(TickEvent::Done),
                ExecutorEvent::GoalNotShown => {}
                ExecutorEvent::Failed(failure) => event = Some(TickEvent::Failed(failure)),
            }
        }
        let radius = self.config.executor.follower.robot_radius;
        let (distance, nearest) = self.world.nearest_at(self.time(), self.pose.position);
        let nearest = nearest.map(str::to_owned);
        let path = self.paths.len().saturating_sub(1);
        let tracking_error = self.paths.last().map_or(f64::INFINITY, |followed| {
            polyline_distance(followed, self.pose.position)
        });
        self.samples.push(Sample {
            time,
            pose: self.pose,
            command,
            follower: output.follower,
            stop: output.stop,
            clearance: distance - radius,
            nearest,
            path,
            tracking_error,
        });
        event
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
    /// Summarises `samples` (the tracking error over the ticks that follow a path).
    pub fn of(samples: &[Sample]) -> Self {
        let ticks = samples.len();
        let following: Vec<f64> = samples
            .iter()
            .map(|s| s.tracking_error)
            .filter(|e| e.is_finite())
            .collect();
        let mean_tracking_error = if following.is_empty() {
            0.0
        } else {
            following.iter().sum::<f64>() / following.len() as f64
        };
        let max_tracking_error = following.iter().copied().fold(0.0, f64::max);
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
