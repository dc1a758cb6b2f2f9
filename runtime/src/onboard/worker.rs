//! The action-graph worker thread: builds the action graph of the latest world snapshot and
//! plans every strategy, off the control loop.
//!
//! Both directions are bounded crossbeam channels of capacity 1 with **latest wins**: a new
//! request replaces one the worker has not started yet (the sender pops the stale one), and
//! the loop only ever `try_recv`s, so it never blocks on the worker. A request is moved, not
//! allocated: the semantic map travels as the fixed-size wire frame and the worker turns it
//! into a planner world itself.
//!
//! The loop talks to either through [`PlanService`]: the thread ([`WorkerHandle`]) on the robot,
//! or [`InlinePlanner`] in deterministic replay, which plans synchronously inside
//! [`PlanService::request`], so the answer is ready at the next [`PlanService::poll`] whatever
//! the machine's speed — the same request in the same tick gives the same plan in the same tick.

use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Instant;

use crossbeam_channel::{bounded, Receiver, Sender, TrySendError};
use perception_bridge::convert::{world_with_objects, ConvertError};
use perception_bridge::wire::{ObjectsFrame, TaskRequest, WireError, WireName};
use planner::action_graph::{ActionGraphBuildError, ActionGraphParams};
use planner::geometry::Pose;
use planner::knowledge::Knowledge;
use planner::methods::{self, Method};
use planner::occupancy::OccupancyGrid;
use planner::plan::PlanningResult;
use planner::world::World;

/// Why a plan is wanted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReplanReason {
    /// The first plan of a run.
    Start,
    /// An object appeared, vanished or moved.
    WorldChanged,
    /// An action failed or timed out, or the follower got stuck.
    ExecutorFailure,
    /// A new static map came on the `map` topic ([`crate::onboard::map_update`]).
    MapChanged,
}

/// Most action labels a request can exclude.
pub const MAX_EXCLUDED: usize = 8;

/// One planning request: the world as perceived and where the robot is.
#[derive(Debug, Clone, Copy)]
pub struct PlanRequest {
    /// Increasing per request.
    pub id: u64,
    /// Why.
    pub reason: ReplanReason,
    /// The semantic map.
    pub objects: ObjectsFrame,
    /// The robot's pose, map frame.
    pub pose_map_robot: Pose,
    /// Action labels not to plan with (they failed in this run).
    pub excluded: [WireName; MAX_EXCLUDED],
    /// The task as it arrived on `task/request`; `None`: the scenario's own task.
    pub task: Option<TaskRequest>,
}

/// Why a request gave no plan. The executor holds still on any of them; the kinds say
/// whether the input (the semantic map) or the planner was at fault.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanFailure {
    /// The semantic map frame is malformed.
    #[error("semantic map: {0}")]
    Objects(WireError),
    /// The semantic map does not fit the scenario (unknown relation target, duplicate id).
    #[error("semantic map: {0}")]
    World(ConvertError),
    /// The action graph could not be built (no movement graph, too many world states, an
    /// unknown goal fact).
    #[error(transparent)]
    Build(ActionGraphBuildError),
    /// The planner panicked; planning goes on with the next request.
    #[error("the planner panicked")]
    Panicked,
    /// The task no longer fits the world as perceived (an object it names vanished).
    #[error("task: {0}")]
    Task(String),
}

/// A finished plan.
#[derive(Debug, Clone)]
pub struct PlanResponse {
    /// The request's id.
    pub id: u64,
    /// The request's reason.
    pub reason: ReplanReason,
    /// The world planned in.
    pub world: World,
    /// Every strategy, or why planning failed.
    pub result: Result<PlanningResult, PlanFailure>,
    /// Time to convert, build and plan, milliseconds.
    pub planning_ms: f64,
}

/// The loop's end of the worker.
#[derive(Debug)]
pub struct WorkerHandle {
    requests: Sender<PlanRequest>,
    stale_requests: Receiver<PlanRequest>,
    maps: Sender<Arc<OccupancyGrid>>,
    stale_maps: Receiver<Arc<OccupancyGrid>>,
    responses: Receiver<PlanResponse>,
    thread: Option<JoinHandle<()>>,
}

impl WorkerHandle {
    /// Starts the worker for the scenario `template` (map, walls, robot, task) and knowledge.
    pub fn spawn(mut template: World, knowledge: Arc<Knowledge>) -> std::io::Result<Self> {
        let (requests, inbox) = bounded::<PlanRequest>(1);
        // The newest static map, taken before each request: the loop sends a map before the
        // re-plan it asks for, so that request is planned on it.
        let (maps, map_inbox) = bounded::<Arc<OccupancyGrid>>(1);
        let stale_maps = map_inbox.clone();
        let (outbox, responses) = bounded::<PlanResponse>(1);
        let stale_requests = inbox.clone();
        let stale_responses = responses.clone();
        // The process's span, so that this thread's lines say whose they are.
        let span = tracing::Span::current();
        let thread = std::thread::Builder::new()
            .name("astron-worker".to_string())
            .spawn(move || {
                let _span = span.entered();
                // Started by the loop thread, the worker would inherit its SCHED_FIFO priority
                // and plan for tens of milliseconds at it; it runs as a normal thread instead,
                // so the loop preempts it.
                let _ = crate::platform::os::set_normal_scheduling();
                while let Ok(request) = inbox.recv() {
                    while let Ok(grid) = map_inbox.try_recv() {
                        template.set_static_map(grid);
                    }
                    // A planner panic must not silently end planning for the rest of the run:
                    // it becomes a failed plan the executor reports.
                    let response = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                        plan(&template, &knowledge, &request)
                    }))
                    .unwrap_or_else(|_| PlanResponse {
                        id: request.id,
                        reason: request.reason,
                        world: template.clone(),
                        result: Err(PlanFailure::Panicked),
                        planning_ms: 0.0,
                    });
                    // Latest wins: drop an answer the loop has not taken yet.
                    let mut response = Some(response);
                    while let Some(value) = response.take() {
                        match outbox.try_send(value) {
                            Ok(()) => {}
                            Err(TrySendError::Full(value)) => {
                                let _ = stale_responses.try_recv();
                                response = Some(value);
                            }
                            Err(TrySendError::Disconnected(_)) => return,
                        }
                    }
                }
            })?;
        Ok(Self {
            requests,
            stale_requests,
            maps,
            stale_maps,
            responses,
            thread: Some(thread),
        })
    }

    /// Hands `request` to the worker, replacing one it has not started. Never blocks.
    pub fn request(&self, request: PlanRequest) {
        let mut request = Some(request);
        while let Some(value) = request.take() {
            if let Err(TrySendError::Full(value)) = self.requests.try_send(value) {
                let _ = self.stale_requests.try_recv();
                request = Some(value);
            }
        }
    }

    /// A finished plan, if one is ready. Never blocks.
    pub fn poll(&self) -> Option<PlanResponse> {
        self.responses.try_recv().ok()
    }

    /// Replaces the static map of every request from the next one on; a map the worker has not
    /// taken yet is replaced. Never blocks.
    pub fn set_static_map(&self, grid: Arc<OccupancyGrid>) {
        let mut grid = Some(grid);
        while let Some(value) = grid.take() {
            if let Err(TrySendError::Full(value)) = self.maps.try_send(value) {
                let _ = self.stale_maps.try_recv();
                grid = Some(value);
            }
        }
    }
}

/// Where the control loop sends planning requests and picks up plans.
pub trait PlanService {
    /// Hands `request` over, replacing one not yet started.
    fn request(&mut self, request: PlanRequest);
    /// A finished plan, if one is ready.
    fn poll(&mut self) -> Option<PlanResponse>;
    /// Plans every later request on `grid` as the static map (the `map` topic); moves the
    /// `Arc`, copies no cells.
    fn set_static_map(&mut self, grid: Arc<OccupancyGrid>);
}

impl PlanService for WorkerHandle {
    fn request(&mut self, request: PlanRequest) {
        WorkerHandle::request(self, request);
    }

    fn poll(&mut self) -> Option<PlanResponse> {
        WorkerHandle::poll(self)
    }

    fn set_static_map(&mut self, grid: Arc<OccupancyGrid>) {
        WorkerHandle::set_static_map(self, grid);
    }
}

/// Plans in the caller's thread, at the request: the deterministic stand-in for the worker
/// thread in replay. A request blocks the loop for the planning time (tens of milliseconds),
/// which a replay on a virtual clock does not notice.
#[derive(Debug)]
pub struct InlinePlanner {
    template: World,
    knowledge: Arc<Knowledge>,
    answer: Option<PlanResponse>,
}

impl InlinePlanner {
    /// A planner for the scenario `template` and knowledge.
    pub fn new(template: World, knowledge: Arc<Knowledge>) -> Self {
        Self {
            template,
            knowledge,
            answer: None,
        }
    }
}

impl PlanService for InlinePlanner {
    fn request(&mut self, request: PlanRequest) {
        // Latest wins, as with the thread: an answer not yet taken is replaced.
        self.answer = Some(plan(&self.template, &self.knowledge, &request));
    }

    fn poll(&mut self) -> Option<PlanResponse> {
        self.answer.take()
    }

    fn set_static_map(&mut self, grid: Arc<OccupancyGrid>) {
        self.template.set_static_map(grid);
    }
}

impl Drop for WorkerHandle {
    fn drop(&mut self) {
        // Closing the request channel ends the worker's loop.
        let (closed, _) = bounded(1);
        self.requests = closed;
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// The worker's planning time budget: a build still running after this is given up ("over
/// budget") and the executor treats the goal as unreachable for now (it re-plans every 2 s
/// and its progress check ends the task). Far beyond any bundled fixture's build (≤ 0.1 s),
/// so replays stay deterministic.
pub const PLANNING_BUDGET: std::time::Duration = std::time::Duration::from_secs(10);

/// Builds and plans `request` in the world `template` with its objects replaced.
pub fn plan(template: &World, knowledge: &Knowledge, request: &PlanRequest) -> PlanResponse {
    let started = Instant::now();
    let mut world = template.clone();
    let result = match request.objects.validated() {
        Err(error) => Err(PlanFailure::Objects(error)),
        Ok(objects) => match world_with_objects(template, objects) {
            Err(error) => Err(PlanFailure::World(error)),
            Ok(perceived) => 'planned: {
                world = perceived;
                world.robot.pose = request.pose_map_robot;
                if let Some(task) = &request.task {
                    match crate::onboard::tasks::planner_task(task, &world) {
                        Ok(task) => world.task = task,
                        Err(reason) => break 'planned Err(PlanFailure::Task(reason)),
                    }
                }
                let excluded: Vec<&str> = request
                    .excluded
                    .iter()
                    .filter_map(|name| name.validated("excluded").ok())
                    .filter(|name| !name.is_empty())
                    .collect();
                if !excluded.is_empty() {
                    let allowed = knowledge
                        .actions
                        .iter()
                        .map(|action| action.label.clone())
                        .filter(|label| world.robot.may_use(label) && !excluded.contains(&label.as_str()))
                        .collect();
                    world.robot.actions = Some(allowed);
                }
                // The planner is pure; the deadline is ours. Over it, or over the planner's
                // own node and edge budget, the answer is an `OverBudget` failure.
                let over_time = || started.elapsed() > PLANNING_BUDGET;
                methods::build_cancellable(
                    &world,
                    knowledge,
                    Method::ActionGraph,
                    &ActionGraphParams::default(),
                    &over_time,
                )
                .map(|graph| graph.plan(knowledge))
                .map_err(PlanFailure::Build)
            }
        },
    };
    PlanResponse {
        id: request.id,
        reason: request.reason,
        world,
        result,
        planning_ms: started.elapsed().as_secs_f64() * 1e3,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::exp2;
    use perception_bridge::convert::objects_frame;
    use perception_bridge::wire::Header;

    fn request(world: &World, id: u64) -> PlanRequest {
        PlanRequest {
            id,
            reason: ReplanReason::Start,
            objects: objects_frame(world, &world.initial_state(), Header::default(), 1).unwrap(),
            pose_map_robot: world.robot.pose,
            excluded: [WireName::EMPTY; MAX_EXCLUDED],
            task: None,
        }
    }

    #[test]
    fn the_worker_plans_what_the_cli_plans_and_the_latest_request_wins() {
        let world = exp2();
        let knowledge = Arc::new(Knowledge::astron());
        let worker = WorkerHandle::spawn(world.clone(), knowledge.clone()).unwrap();
        for id in 1..=5 {
            worker.request(request(&world, id));
        }
        let response = loop {
            if let Some(response) = worker.poll() {
                if response.id == 5 {
                    break response;
                }
            }
            std::thread::yield_now();
        };
        let direct = methods::build(
            &world,
            &knowledge,
            Method::ActionGraph,
            &ActionGraphParams::default(),
        )
        .unwrap()
        .plan(&knowledge);
        let result = response.result.unwrap();
        assert_eq!(result.best, direct.best);
        assert_eq!(result.best_plan().unwrap().cost, direct.best_plan().unwrap().cost);
    }

    #[test]
    fn an_excluded_label_is_not_planned_with() {
        let world = exp2();
        let knowledge = Knowledge::astron();
        let mut first = request(&world, 1);
        let best = plan(&world, &knowledge, &first).result.unwrap();
        let used: Vec<String> = best
            .best_plan()
            .unwrap()
            .steps
            .iter()
            .filter_map(|step| match step {
                planner::plan::PlanStep::Action { instance, .. } => {
                    Some(knowledge.actions[instance.action].label.clone())
                }
                _ => None,
            })
            .collect();
        assert!(!used.is_empty(), "exp2's best plan uses an action");
        first.excluded[0] = WireName::new(&used[0]).unwrap();
        let fallback = plan(&world, &knowledge, &first).result.unwrap();
        let plan = fallback.best_plan().expect("exp2 has a second strategy");
        assert!(plan.steps.iter().all(|step| match step {
            planner::plan::PlanStep::Action { instance, .. } =>
                knowledge.actions[instance.action].label != used[0],
            _ => true,
        }));
    }
}
