//! Tasks while the robot runs: requests from `task/request` checked and started, and what
//! became of each on `task/status` (DESIGN.md §3).
//!
//! - A request is checked in the tick it arrives: the wire check (non-finite numbers, unknown
//!   codes, empty names), then against the world as perceived now — every object it names
//!   exists (an approach names persons), a goal lies inside the map — and against the inputs:
//!   a task cannot start while scan, pose or odometry are silent. A request that fails is
//!   `rejected` with the reason and counted; the running task is not touched.
//! - A good request is `accepted` and starts at once: it **preempts** the running task (that
//!   one ends `preempted`), the base is commanded to stand, a running HRI action is cancelled
//!   on `hri/request`, and the worker plans for the new task. A `cancel` ends the running task
//!   `cancelled` the same way.
//! - The first plan of a task decides whether it can be done: no strategy reaching the goal
//!   `rejects` it ("no strategy reaches the goal"). Later plans that reach nothing leave the
//!   task to the progress check ([`crate::onboard::progress`]), which `fails` it.
//! - `active` reports the step, its label, the remaining cost and the strategy; `succeeded`
//!   and `failed` follow the executor. Every change is published at once, and the current
//!   state once a second (`idle` when there is no task).
//! - At most [`MAX_REQUESTS_PER_TICK`] requests are taken per tick; the rest of a flood is
//!   rejected unread ("request flood") and counted, so a flood costs the loop a bounded time.
//!
//! The scenario's own task, when the config starts it (`task.from_scenario`), is task 0.
//!
//! On the robot a request does not wait for the next control tick to be answered: the
//! [`desk`] thread takes it from `task/request` as it arrives (1 ms polling), checks it the
//! same way against its own view of the semantic map and publishes `accepted` or `rejected`,
//! and hands the accepted ones to the loop, which starts them at its next tick (and says
//! `rejected` after all should the world have changed in between). In replay the loop checks
//! and answers itself, deterministically.

use perception_bridge::convert::world_with_objects;
use perception_bridge::wire::{
    silent_input, task_kind, task_state, Header, ObjectWire, TaskRequest, TaskStatus, WireName, WireText,
    MAX_TASK_PEOPLE,
};
use planner::action_graph::resolve_goal_facts;
use planner::geometry::Point;
use planner::world::{ApproachTask, GoalFact, Task, World};

/// The task desk: answers requests as they arrive, on the robot.
pub mod desk;

/// Most task requests taken in one tick; more in the same tick are rejected as a flood.
pub const MAX_REQUESTS_PER_TICK: usize = 4;

/// Most rejected flood requests answered by id in one tick (the rest are only counted).
const MAX_FLOOD_ANSWERS: usize = 32;

/// Requests counted by outcome, for the run report and the log.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct TaskCounts {
    /// Requests received.
    pub received: u64,
    /// Accepted (started, or a cancel carried out).
    pub accepted: u64,
    /// Rejected for any reason.
    pub rejected: u64,
    /// Of the rejected: malformed on the wire (non-finite numbers, unknown codes).
    pub malformed: u64,
    /// Of the rejected: beyond [`MAX_REQUESTS_PER_TICK`] in one tick.
    pub flooded: u64,
    /// Tasks preempted by a newer one.
    pub preempted: u64,
    /// Tasks cancelled.
    pub cancelled: u64,
    /// Tasks that succeeded.
    pub succeeded: u64,
    /// Tasks that failed.
    pub failed: u64,
    /// Of the accepted: taken between two ticks, as soon as the task desk accepted them.
    pub between_ticks: u64,
}

/// The task being run.
#[derive(Debug, Clone, Copy)]
struct Current {
    id: u64,
    kind: u8,
    /// Plans answering requests from this id on are this task's.
    first_plan_id: u64,
    /// True once its first plan arrived.
    planned: bool,
}

/// The last published status, to publish on change only.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Published {
    task_id: u64,
    state: u8,
    step_index: u32,
    step_label: WireName,
}

/// What the executor reports about the current task, for its `active` status.
#[derive(Debug, Clone, Copy, Default)]
pub struct Progress<'a> {
    /// The current step's index and label.
    pub step: Option<(usize, &'a str)>,
    /// The cost of what remains.
    pub remaining_cost: Option<f64>,
    /// The strategy (`chair2 removed`).
    pub strategy: Option<&'a str>,
}

/// What the loop must do with a request that was taken.
#[derive(Debug, Clone)]
pub enum Decision {
    /// Start this task, preempting the running one: the world with the task set.
    Start(Box<World>),
    /// Cancel the running task.
    Cancel,
}

/// The tasks of a run. See the [module documentation](self).
#[derive(Debug, Default)]
pub struct Tasks {
    current: Option<Current>,
    published: Option<Published>,
    next_refresh_ns: u64,
    /// The statuses to publish at the end of this tick.
    outbox: heapless::Vec<TaskStatus, 48>,
    /// Requests counted by outcome.
    pub counts: TaskCounts,
}

/// Why a request was refused (the `reason` of its `rejected` status).
pub type Rejection = String;

impl Tasks {
    /// No task yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// The running task's id, if one runs.
    pub fn current_id(&self) -> Option<u64> {
        self.current.map(|current| current.id)
    }

    /// Takes the requests of this tick from `requests` (already drained, at most
    /// [`MAX_REQUESTS_PER_TICK`]; `answered`: the [`desk`] has published their `accepted`
    /// already, so only a different verdict is published here) and the ids of those beyond
    /// (`flooded`, `flood_total` of them in all). Returns the last good one and its decision:
    /// only the newest task of a tick starts; older good ones of the same tick are preempted
    /// at once.
    pub fn take(
        &mut self,
        now_ns: u64,
        requests: &[TaskRequest],
        flooded: &[u64],
        flood_total: u64,
        check: &RequestCheck<'_>,
        answered: bool,
    ) -> Option<(TaskRequest, Decision)> {
        self.counts.received += requests.len() as u64 + flood_total;
        self.counts.rejected += flood_total;
        self.counts.flooded += flood_total;
        for &id in flooded.iter().take(MAX_FLOOD_ANSWERS) {
            self.push(status(
                now_ns,
                id,
                0,
                task_state::REJECTED,
                &format!("request flood: at most {MAX_REQUESTS_PER_TICK} task requests per control tick"),
            ));
        }
        let mut decision: Option<(TaskRequest, Decision)> = None;
        for request in requests {
            match check.check(request) {
                Err(reason) => {
                    self.counts.rejected += 1;
                    if request.validate().is_err() {
                        self.counts.malformed += 1;
                    }
                    self.push(status(
                        now_ns,
                        request.id,
                        request.kind,
                        task_state::REJECTED,
                        &reason,
                    ));
                }
                Ok(next) => {
                    if let Some((older, Decision::Start(_))) = &decision {
                        // Two tasks in one tick: the older one never runs.
                        self.counts.preempted += 1;
                        self.push(status(
                            now_ns,
                            older.id,
                            older.kind,
                            task_state::PREEMPTED,
                            "a newer task",
                        ));
                    }
                    self.counts.accepted += 1;
                    if !answered {
                        self.push(status(now_ns, request.id, request.kind, task_state::ACCEPTED, ""));
                    }
                    decision = Some((*request, next));
                }
            }
        }
        decision
    }

    /// A task starts (after [`Tasks::take`] or the scenario's at start-up): the running one, if
    /// any, is preempted. `first_plan_id` is the id of the first plan request made for it.
    pub fn start(&mut self, now_ns: u64, id: u64, kind: u8, first_plan_id: u64) {
        self.end_current(now_ns, task_state::PREEMPTED, "a newer task");
        self.current = Some(Current {
            id,
            kind,
            first_plan_id,
            planned: kind == task_kind::APPROACH,
        });
        self.published = None;
    }

    /// A cancel request `id` was carried out: the running task ends `cancelled`, the request
    /// itself `succeeded` (or `rejected` when nothing ran).
    pub fn cancel(&mut self, now_ns: u64, id: u64) {
        if self.current.is_some() {
            self.end_current(now_ns, task_state::CANCELLED, "cancelled");
            self.push(status(now_ns, id, task_kind::CANCEL, task_state::SUCCEEDED, ""));
        } else {
            self.counts.accepted -= 1;
            self.counts.rejected += 1;
            self.push(status(
                now_ns,
                id,
                task_kind::CANCEL,
                task_state::REJECTED,
                "no task is running",
            ));
        }
    }

    /// A plan answering request `plan_id` arrived. Returns true when it was the running task's
    /// first plan and reached nothing: the task is then rejected (the loop stops it).
    pub fn on_plan(&mut self, now_ns: u64, plan_id: u64, reachable: bool, why: &str) -> bool {
        let Some(current) = self.current.as_mut() else {
            return false;
        };
        if current.planned || plan_id < current.first_plan_id {
            return false;
        }
        current.planned = true;
        if reachable {
            return false;
        }
        self.counts.accepted -= 1;
        self.counts.rejected += 1;
        self.end_current(now_ns, task_state::REJECTED, why);
        true
    }

    /// The running task succeeded.
    pub fn succeeded(&mut self, now_ns: u64) {
        if self.current.is_some() {
            self.counts.succeeded += 1;
        }
        self.end_current(now_ns, task_state::SUCCEEDED, "");
    }

    /// The running task failed for `reason`.
    pub fn failed(&mut self, now_ns: u64, reason: &str) {
        if self.current.is_some() {
            self.counts.failed += 1;
        }
        self.end_current(now_ns, task_state::FAILED, reason);
    }

    fn end_current(&mut self, now_ns: u64, state: u8, reason: &str) {
        if let Some(current) = self.current.take() {
            match state {
                task_state::PREEMPTED => self.counts.preempted += 1,
                task_state::CANCELLED => self.counts.cancelled += 1,
                _ => {}
            }
            self.push(status(now_ns, current.id, current.kind, state, reason));
            self.published = None;
        }
    }

    /// The running task's `active` status when it changed (a new step) or a second passed, and
    /// `idle` once a second without a task; then hands every status of the tick to `publish`.
    pub fn flush<E>(
        &mut self,
        now_ns: u64,
        progress: Progress<'_>,
        mut publish: impl FnMut(TaskStatus) -> Result<(), E>,
    ) -> Result<(), E> {
        let mut now = match self.current {
            Some(current) => {
                let mut active = status(now_ns, current.id, current.kind, task_state::ACTIVE, "");
                if let Some((index, label)) = progress.step {
                    active.step_index = index as u32;
                    active.step_label = WireName::new(label).unwrap_or(WireName::EMPTY);
                }
                active.remaining_cost = progress.remaining_cost.filter(|c| c.is_finite()).unwrap_or(-1.0);
                active.strategy = WireText::new(progress.strategy.unwrap_or(""));
                active
            }
            None => status(now_ns, 0, 0, task_state::IDLE, ""),
        };
        let key = Published {
            task_id: now.task_id,
            state: now.state,
            step_index: now.step_index,
            step_label: now.step_label,
        };
        // A running task's status goes out on every change and once a second; `idle` (after
        // a final state, or before any task) once a second.
        let due = now_ns >= self.next_refresh_ns;
        let publish_now = match self.current {
            Some(_) => due || self.published != Some(key),
            None => due,
        };
        if publish_now {
            now.header.stamp_ns = now_ns;
            self.push(now);
            self.published = Some(key);
            self.next_refresh_ns = now_ns + 1_000_000_000;
        }
        for status in self.outbox.iter() {
            publish(*status)?;
        }
        self.outbox.clear();
        Ok(())
    }

    fn push(&mut self, status: TaskStatus) {
        // 48 statuses a tick: four requests, the flood answers, the ends; never more.
        let _ = self.outbox.push(status);
    }
}

fn status(now_ns: u64, task_id: u64, kind: u8, state: u8, reason: &str) -> TaskStatus {
    TaskStatus {
        header: Header {
            stamp_ns: now_ns,
            seq: 0,
        },
        task_id,
        state,
        kind,
        remaining_cost: -1.0,
        reason: WireText::new(reason),
        ..TaskStatus::default()
    }
}

/// What a request is checked against: the scenario, the semantic map as perceived now, and
/// the inputs that are silent.
#[derive(Debug, Clone, Copy)]
pub struct RequestCheck<'a> {
    /// The scenario (map, walls, robot).
    pub template: &'a World,
    /// The semantic map now, if one arrived.
    pub objects: Option<&'a [ObjectWire]>,
    /// The silent inputs, named (`scan`, `pose`, `odometry`), if any.
    pub silent: Option<&'a str>,
}

impl RequestCheck<'_> {
    /// The decision for `request`, or why it is refused.
    pub fn check(&self, request: &TaskRequest) -> Result<Decision, Rejection> {
        request
            .validate()
            .map_err(|error| format!("malformed request: {error}"))?;
        if request.kind == task_kind::CANCEL {
            return Ok(Decision::Cancel);
        }
        if let Some(silent) = self.silent {
            return Err(format!("inputs silent: {silent}"));
        }
        let mut world = match self.objects {
            Some(objects) => world_with_objects(self.template, objects)
                .map_err(|error| format!("the semantic map does not fit the scenario: {error}"))?,
            None => self.template.clone(),
        };
        world.task = planner_task(request, &world)?;
        Ok(Decision::Start(Box::new(world)))
    }
}

/// The planner's task for `request` in `world`: names resolved, the goal inside the map.
pub fn planner_task(request: &TaskRequest, world: &World) -> Result<Task, Rejection> {
    let mut task = Task::default();
    match request.kind {
        task_kind::GOTO => {
            task.goal = Some(inside_map(request, world)?);
            task.goal_tolerance = request.tolerance;
        }
        task_kind::SCENE => {
            if request.has_position == 1 {
                task.goal = Some(inside_map(request, world)?);
                task.goal_tolerance = request.tolerance;
            }
            let count = usize::from(request.fact_count);
            for fact in &request.facts[..count] {
                let name = |name: &WireName| name.validated("task.facts").unwrap_or_default().to_string();
                task.goal_scene.push(GoalFact {
                    subject: name(&fact.subject),
                    relation: name(&fact.relation),
                    object: name(&fact.object),
                });
            }
            let mut probe = world.clone();
            probe.task = task.clone();
            resolve_goal_facts(&probe).map_err(|error| format!("goal scene: {error}"))?;
        }
        task_kind::APPROACH => {
            let count = usize::from(request.people_count).min(MAX_TASK_PEOPLE);
            let mut people = Vec::with_capacity(count);
            for person in &request.people[..count] {
                let id = person.validated("task.people").unwrap_or_default();
                let index = world
                    .objects
                    .iter()
                    .position(|object| object.id == id)
                    .ok_or_else(|| format!("unknown object {id}"))?;
                if world.objects[index].label != "person" {
                    return Err(format!("{id} is a {}, not a person", world.objects[index].label));
                }
                people.push(index);
            }
            task.approach = Some(ApproachTask {
                people,
                voice_importance: request.voice_importance,
                // Assumed until perception says otherwise (the scenario default, DESIGN.md §4).
                reliability: planner::scenario::DEFAULT_RELIABILITY,
            });
        }
        _ => return Err(format!("kind {} is not a task", request.kind)),
    }
    Ok(task)
}

/// The request's goal position, if it lies inside the map.
fn inside_map(request: &TaskRequest, world: &World) -> Result<Point, Rejection> {
    let goal = Point::new(request.goal[0], request.goal[1]);
    let map = &world.map;
    if goal.x < map.min.x || goal.x > map.max.x || goal.y < map.min.y || goal.y > map.max.y {
        return Err(format!(
            "goal ({:.2}, {:.2}) outside the map ({:.2}, {:.2})–({:.2}, {:.2})",
            goal.x, goal.y, map.min.x, map.min.y, map.max.x, map.max.y
        ));
    }
    Ok(goal)
}

/// The request that asks for the scenario `world`'s task (the demo sends it), with `id` 0
/// (the sender numbers it). `None` when the scenario has no task, or names more facts or
/// people than a request holds.
pub fn request_for(world: &World) -> Option<TaskRequest> {
    let task = &world.task;
    let name = |text: &str| WireName::new(text);
    let mut request = TaskRequest {
        tolerance: task.goal_tolerance,
        ..TaskRequest::default()
    };
    if let Some(goal) = task.goal {
        request.goal = [goal.x, goal.y, 0.0];
    }
    if let Some(approach) = &task.approach {
        request.kind = task_kind::APPROACH;
        request.voice_importance = approach.voice_importance;
        if approach.people.len() > request.people.len() {
            return None;
        }
        for (slot, &person) in request.people.iter_mut().zip(&approach.people) {
            *slot = name(&world.objects[person].id)?;
        }
        request.people_count = approach.people.len() as u8;
    } else if !task.goal_scene.is_empty() {
        request.kind = task_kind::SCENE;
        request.has_position = u8::from(task.goal.is_some());
        if task.goal_scene.len() > request.facts.len() {
            return None;
        }
        for (slot, fact) in request.facts.iter_mut().zip(&task.goal_scene) {
            *slot = perception_bridge::wire::FactWire {
                subject: name(&fact.subject)?,
                relation: name(&fact.relation)?,
                object: name(&fact.object)?,
            };
        }
        request.fact_count = task.goal_scene.len() as u8;
    } else if task.goal.is_some() {
        request.kind = task_kind::GOTO;
    } else {
        return None;
    }
    Some(request)
}

/// The kind of the scenario's task, as a request would name it.
pub fn scenario_kind(task: &Task) -> u8 {
    if task.approach.is_some() {
        task_kind::APPROACH
    } else if task.goal_scene.is_empty() {
        task_kind::GOTO
    } else {
        task_kind::SCENE
    }
}

/// Appends the names of the `silent` inputs (`scan, pose`) to `text`.
pub fn silent_names(silent: u8, text: &mut String) {
    for (bit, name) in [
        (silent_input::SCAN, "scan"),
        (silent_input::POSE, "pose"),
        (silent_input::ODOM, "odometry"),
    ] {
        if silent & bit != 0 {
            if !text.is_empty() {
                text.push_str(", ");
            }
            text.push_str(name);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use perception_bridge::wire::FactWire;
    use planner::scenario::parse_scenario;

    fn cafe() -> World {
        let text = r#"{ "name": "t", "map": { "min": [0.0, 0.0], "max": [6.0, 4.0] },
            "objects": [
              { "id": "table1", "label": "table", "pose": [3.0, 2.0, 0.0], "shape": { "rect": [1.2, 0.8] } },
              { "id": "person1", "label": "person", "pose": [1.0, 3.0, 0.0], "shape": { "circle": 0.25 } },
              { "id": "bottle1", "label": "bottle", "on": "table1" } ],
            "robot": { "footprint": { "circle": 0.22 }, "subsystems": ["mobile_base", "manipulator"],
                       "pose": [0.5, 0.5, 0.0] },
            "knowledge": "wdag",
            "task": { "goal": [5.0, 3.0] } }"#;
        parse_scenario(text, std::path::Path::new("t.json")).unwrap()
    }

    fn goto(id: u64, x: f64, y: f64) -> TaskRequest {
        TaskRequest {
            id,
            kind: task_kind::GOTO,
            goal: [x, y, 0.0],
            tolerance: 0.3,
            ..TaskRequest::default()
        }
    }

    fn check(world: &World) -> RequestCheck<'_> {
        RequestCheck {
            template: world,
            objects: None,
            silent: None,
        }
    }

    fn reasons(tasks: &mut Tasks) -> Vec<(u64, &'static str, String)> {
        let mut out = Vec::new();
        tasks
            .flush::<()>(1, Progress::default(), |status| {
                out.push((
                    status.task_id,
                    task_state::name(status.state),
                    status.reason.validated("r").unwrap().to_string(),
                ));
                Ok(())
            })
            .unwrap();
        out
    }

    #[test]
    fn bad_requests_are_rejected_with_their_reason_and_counted() {
        let world = cafe();
        let mut tasks = Tasks::new();
        let mut nan = goto(1, f64::NAN, 1.0);
        nan.goal[0] = f64::NAN;
        let outside = goto(2, 9.0, 1.0);
        let mut unknown = TaskRequest {
            id: 3,
            kind: task_kind::APPROACH,
            people_count: 1,
            voice_importance: 0.5,
            ..TaskRequest::default()
        };
        unknown.people[0] = WireName::new("person9").unwrap();
        let mut table = unknown;
        table.id = 4;
        table.people[0] = WireName::new("table1").unwrap();
        let mut scene = TaskRequest {
            id: 5,
            kind: task_kind::SCENE,
            fact_count: 1,
            ..TaskRequest::default()
        };
        scene.facts[0] = FactWire {
            subject: WireName::new("bottle1").unwrap(),
            relation: WireName::new("under").unwrap(),
            object: WireName::new("table1").unwrap(),
        };
        let decision = tasks.take(
            1,
            &[nan, outside, unknown, table, scene][..4],
            &[],
            0,
            &check(&world),
            false,
        );
        assert!(decision.is_none());
        let decision = tasks.take(1, &[scene], &[], 0, &check(&world), false);
        assert!(decision.is_none());
        let got = reasons(&mut tasks);
        assert_eq!(got.len(), 6, "{got:?}"); // five rejections and idle
        assert!(
            got[0].2.contains("malformed") && got[0].2.contains("task.goal"),
            "{got:?}"
        );
        assert!(got[1].2.contains("outside the map"), "{got:?}");
        assert!(got[2].2.contains("unknown object person9"), "{got:?}");
        assert!(got[3].2.contains("not a person"), "{got:?}");
        assert!(
            got[4].2.contains("goal scene") && got[4].2.contains("under"),
            "{got:?}"
        );
        assert!(got[..5].iter().all(|(_, state, _)| *state == "rejected"));
        assert_eq!(got[5].1, "idle");
        assert_eq!(tasks.counts.rejected, 5);
        assert_eq!(tasks.counts.malformed, 1);
    }

    #[test]
    fn the_scenario_task_as_a_request_plans_the_same_task() {
        let world = cafe();
        for task in [
            Task {
                goal: Some(Point::new(5.0, 3.0)),
                ..Task::default()
            },
            Task {
                goal: Some(Point::new(5.0, 3.0)),
                goal_scene: vec![GoalFact {
                    subject: "bottle1".into(),
                    relation: "on".into(),
                    object: "table1".into(),
                }],
                ..Task::default()
            },
            Task {
                approach: Some(ApproachTask {
                    people: vec![1],
                    voice_importance: 0.9,
                    reliability: planner::scenario::DEFAULT_RELIABILITY,
                }),
                ..Task::default()
            },
        ] {
            let mut scenario = world.clone();
            scenario.task = task.clone();
            let mut request = request_for(&scenario).unwrap();
            request.id = 1;
            assert_eq!(planner_task(&request, &world).unwrap(), task);
        }
    }

    #[test]
    fn silent_inputs_reject_a_task_but_not_a_cancel() {
        let world = cafe();
        let silent = RequestCheck {
            silent: Some("scan"),
            ..check(&world)
        };
        assert_eq!(
            silent.check(&goto(1, 2.0, 1.0)).unwrap_err(),
            "inputs silent: scan"
        );
        let cancel = TaskRequest {
            id: 2,
            kind: task_kind::CANCEL,
            ..TaskRequest::default()
        };
        assert!(matches!(silent.check(&cancel), Ok(Decision::Cancel)));
    }

    #[test]
    fn a_new_task_preempts_the_running_one_and_the_first_plan_can_reject_it() {
        let world = cafe();
        let mut tasks = Tasks::new();
        let Some((_, Decision::Start(started))) =
            tasks.take(1, &[goto(7, 5.0, 3.0)], &[], 0, &check(&world), false)
        else {
            panic!("accepted");
        };
        assert_eq!(started.task.goal, Some(Point::new(5.0, 3.0)));
        tasks.start(1, 7, task_kind::GOTO, 10);
        assert!(
            !tasks.on_plan(2, 9, false, "older"),
            "a plan for an older request"
        );
        assert!(!tasks.on_plan(2, 10, true, ""));
        assert!(tasks
            .take(3, &[goto(8, 4.0, 3.0)], &[], 0, &check(&world), false)
            .is_some());
        tasks.start(3, 8, task_kind::GOTO, 11);
        assert!(tasks.on_plan(4, 11, false, "no strategy reaches the goal"));
        let got = reasons(&mut tasks);
        let states: Vec<_> = got.iter().map(|(id, state, _)| (*id, *state)).collect();
        assert_eq!(
            states,
            [
                (7, "accepted"),
                (8, "accepted"),
                (7, "preempted"),
                (8, "rejected"),
                (0, "idle")
            ]
        );
        assert_eq!(got[3].2, "no strategy reaches the goal");
        assert_eq!(tasks.counts.preempted, 1);
        assert_eq!(tasks.counts.rejected, 1);
    }

    #[test]
    fn a_flood_is_answered_and_counted_and_status_goes_out_on_change_and_each_second() {
        let world = cafe();
        let mut tasks = Tasks::new();
        let flooded: Vec<u64> = (100..200).collect();
        tasks.take(1, &[goto(1, 5.0, 3.0)], &flooded, 100, &check(&world), false);
        tasks.start(1, 1, task_kind::GOTO, 1);
        let mut count = 0;
        tasks
            .flush::<()>(1, Progress::default(), |_| {
                count += 1;
                Ok(())
            })
            .unwrap();
        // 32 flood answers, accepted, active.
        assert_eq!(count, MAX_FLOOD_ANSWERS + 2);
        assert_eq!(tasks.counts.flooded, 100);
        assert_eq!(tasks.counts.received, 101);
        let mut published = Vec::new();
        for (now, step) in [(2, 0), (3, 0), (4, 1), (1_000_000_005, 1)] {
            let progress = Progress {
                step: Some((step, "movement")),
                remaining_cost: Some(3.5),
                strategy: Some("no changes"),
            };
            tasks
                .flush::<()>(now, progress, |status| {
                    published.push((now, status.step_index));
                    Ok(())
                })
                .unwrap();
        }
        assert_eq!(published, [(2, 0), (4, 1), (1_000_000_005, 1)]);
    }
}
