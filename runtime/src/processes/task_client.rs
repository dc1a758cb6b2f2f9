//! `astron task`: a client of the runtime's `task/request` and `task/status` (an operator, a
//! fleet manager, the demo's supervisor).
//!
//! The client subscribes to `task/status` before it sends, so it sees its task's `accepted`
//! or `rejected`; it then waits, if asked, for the task's final state. A runtime that does not
//! answer within [`ANSWER_TIMEOUT`] is an error: a request is never taken silently.

use std::time::{Duration, Instant};

use perception_bridge::wire::{task_kind, task_state, FactWire, TaskRequest, TaskStatus, WireName};

use crate::platform::os;
use crate::transport::{
    IpcError, IpcRoot, Notifier, Ports, Publisher, Subscriber, TaskRequests, TaskStatusTopic,
    TASK_REQUEST_READY,
};

/// How long the client waits for the runtime's first answer (`accepted` or `rejected`).
pub const ANSWER_TIMEOUT: Duration = Duration::from_secs(3);

/// How often the client looks for statuses.
const POLL: Duration = Duration::from_millis(1);

/// Why a task could not be sent or followed.
#[derive(Debug, thiserror::Error)]
pub enum TaskClientError {
    /// iceoryx2 failed.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// No runtime answered.
    #[error("no runtime answered on astron/{robot}/task/request within {} s (is `astron run` running with robot {robot:?} and the same --ipc-root?)", .waited.as_secs_f64())]
    NoAnswer {
        /// The robot name.
        robot: String,
        /// How long the client waited.
        waited: Duration,
    },
    /// A name does not fit a wire name.
    #[error("{0:?}: names are at most 32 bytes of UTF-8 without NUL")]
    Name(String),
    /// A fact is not `subject relation object`.
    #[error("{0:?}: a fact is three words, `subject relation object` (for example \"bottle1 on table2\")")]
    Fact(String),
    /// The Zenoh link to a remote robot failed.
    #[error("{0}")]
    Remote(String),
    /// Too many facts or people.
    #[error("at most {max} {what} per task")]
    TooMany {
        /// What.
        what: &'static str,
        /// The capacity.
        max: usize,
    },
}

fn wire_name(text: &str) -> Result<WireName, TaskClientError> {
    WireName::new(text).ok_or_else(|| TaskClientError::Name(text.to_string()))
}

/// A request to go to `(x, y)`, optionally to face `yaw`, within `tolerance` metres.
pub fn goto(x: f64, y: f64, yaw: Option<f64>, tolerance: f64, yaw_tolerance: f64) -> TaskRequest {
    TaskRequest {
        kind: task_kind::GOTO,
        has_yaw: u8::from(yaw.is_some()),
        goal: [x, y, yaw.unwrap_or(0.0)],
        tolerance,
        yaw_tolerance,
        ..TaskRequest::default()
    }
}

/// A request to reach the goal scene `facts` (each `subject relation object`).
pub fn scene<S: AsRef<str>>(facts: &[S]) -> Result<TaskRequest, TaskClientError> {
    let mut request = TaskRequest {
        kind: task_kind::SCENE,
        ..TaskRequest::default()
    };
    if facts.len() > request.facts.len() {
        return Err(TaskClientError::TooMany {
            what: "facts",
            max: request.facts.len(),
        });
    }
    for (slot, fact) in request.facts.iter_mut().zip(facts) {
        let words: Vec<&str> = fact.as_ref().split_whitespace().collect();
        let [subject, relation, object] = words[..] else {
            return Err(TaskClientError::Fact(fact.as_ref().to_string()));
        };
        *slot = FactWire {
            subject: wire_name(subject)?,
            relation: wire_name(relation)?,
            object: wire_name(object)?,
        };
    }
    request.fact_count = facts.len() as u8;
    Ok(request)
}

/// A request to approach `people` with voice importance `voice` (Table 4.2).
pub fn approach<S: AsRef<str>>(people: &[S], voice: f64) -> Result<TaskRequest, TaskClientError> {
    let mut request = TaskRequest {
        kind: task_kind::APPROACH,
        voice_importance: voice,
        ..TaskRequest::default()
    };
    if people.len() > request.people.len() {
        return Err(TaskClientError::TooMany {
            what: "people",
            max: request.people.len(),
        });
    }
    for (slot, person) in request.people.iter_mut().zip(people) {
        *slot = wire_name(person.as_ref())?;
    }
    request.people_count = people.len() as u8;
    Ok(request)
}

/// A request to cancel the running task.
pub fn cancel() -> TaskRequest {
    TaskRequest {
        kind: task_kind::CANCEL,
        ..TaskRequest::default()
    }
}

/// One status line, as `astron task` prints it.
pub fn describe(status: &TaskStatus) -> String {
    let state = task_state::name(status.state);
    if status.state == task_state::IDLE {
        return "idle: no task".to_string();
    }
    let mut line = format!(
        "task {} ({}) {state}",
        status.task_id,
        task_kind::name(status.kind)
    );
    let reason = status.reason.validated("reason").unwrap_or_default();
    if status.state == task_state::ACTIVE {
        let label = status.step_label.validated("step").unwrap_or_default();
        if !label.is_empty() {
            line.push_str(&format!(": step {} {label}", status.step_index));
        }
        if status.remaining_cost >= 0.0 {
            line.push_str(&format!(", remaining cost {:.2}", status.remaining_cost));
        }
        let strategy = status.strategy.validated("strategy").unwrap_or_default();
        if !strategy.is_empty() {
            line.push_str(&format!(", strategy: {strategy}"));
        }
    } else if !reason.is_empty() {
        line.push_str(&format!(": {reason}"));
    }
    line
}

/// How a client reaches the runtime: iceoryx2 on the robot, Zenoh from another machine
/// (`crate::ros2::fleet`).
pub trait TaskLink {
    /// Sends one request.
    fn send(&mut self, request: &TaskRequest) -> Result<(), TaskClientError>;
    /// The statuses that arrived since the last call.
    fn drain(&mut self, visit: &mut dyn FnMut(&TaskStatus)) -> Result<(), TaskClientError>;
}

/// The robot's own task topics.
struct IpcLink {
    requests: Publisher<TaskRequests>,
    ready: Notifier,
    statuses: Subscriber<TaskStatusTopic>,
    _ports: Ports,
}

impl TaskLink for IpcLink {
    fn send(&mut self, request: &TaskRequest) -> Result<(), TaskClientError> {
        self.requests.publish(*request)?;
        // Wakes the runtime's task desk at once.
        self.ready.notify()?;
        Ok(())
    }

    fn drain(&mut self, visit: &mut dyn FnMut(&TaskStatus)) -> Result<(), TaskClientError> {
        self.statuses.drain(&mut |status: &TaskStatus| visit(status))?;
        Ok(())
    }
}

/// A client of one robot's task topics.
pub struct TaskClient {
    robot: String,
    link: Box<dyn TaskLink>,
}

impl TaskClient {
    /// A client under `root` for `robot`.
    pub fn new(root: &IpcRoot, robot: &str) -> Result<Self, TaskClientError> {
        let node = format!("astron/{robot}/task-client-{}", std::process::id());
        let ports = Ports::new(root, robot, &node)?;
        let link = IpcLink {
            requests: ports.publisher()?,
            ready: ports.notifier(TASK_REQUEST_READY)?,
            statuses: ports.subscriber()?,
            _ports: ports,
        };
        Ok(Self::with_link(robot, Box::new(link)))
    }

    /// A client for `robot` over another link.
    pub fn with_link(robot: &str, link: Box<dyn TaskLink>) -> Self {
        Self {
            robot: robot.to_string(),
            link,
        }
    }

    /// Sends `request` with a fresh id (the monotonic clock's nanoseconds: unique on this
    /// machine) and returns the id.
    pub fn send(&mut self, mut request: TaskRequest) -> Result<u64, TaskClientError> {
        request.id = os::monotonic_ns().max(1);
        request.header.stamp_ns = os::monotonic_ns();
        self.link.send(&request)?;
        Ok(request.id)
    }

    /// Statuses of task `id` until `done(status)` says stop (returned), a termination signal
    /// (`None`), or no status of it for `timeout` (an error); `visit` sees each.
    pub fn follow(
        &mut self,
        id: Option<u64>,
        timeout: Duration,
        mut visit: impl FnMut(&TaskStatus),
        mut done: impl FnMut(&TaskStatus) -> bool,
    ) -> Result<Option<TaskStatus>, TaskClientError> {
        let mut last_heard = Instant::now();
        loop {
            let mut finished = None;
            self.link.drain(&mut |status: &TaskStatus| {
                if finished.is_some() || status.validate().is_err() {
                    return;
                }
                if id.is_none_or(|id| status.task_id == id) {
                    last_heard = Instant::now();
                    visit(status);
                    if done(status) {
                        finished = Some(*status);
                    }
                }
            })?;
            if finished.is_some() {
                return Ok(finished);
            }
            if os::termination_requested() {
                return Ok(None);
            }
            if last_heard.elapsed() > timeout {
                return Err(TaskClientError::NoAnswer {
                    robot: self.robot.clone(),
                    waited: timeout,
                });
            }
            std::thread::sleep(POLL);
        }
    }

    /// Sends `request` and waits for its answer: the `accepted` (or final) status, and with
    /// `wait` the final one. `visit` sees every status of the task.
    pub fn run(
        &mut self,
        request: TaskRequest,
        wait: bool,
        visit: impl FnMut(&TaskStatus),
    ) -> Result<Option<TaskStatus>, TaskClientError> {
        let id = self.send(request)?;
        // After the first answer, a running task reports at least once a second, so the same
        // timeout notices a runtime that died meanwhile.
        self.follow(Some(id), ANSWER_TIMEOUT, visit, |status| {
            task_state::is_final(status.state) || (!wait && status.state == task_state::ACCEPTED)
        })
    }

    /// The statuses of task `id` that arrived since the last call, without waiting; returns
    /// the final one, if it came. `visit` sees each.
    pub fn poll(
        &mut self,
        id: u64,
        mut visit: impl FnMut(&TaskStatus),
    ) -> Result<Option<TaskStatus>, TaskClientError> {
        let mut finished = None;
        self.link.drain(&mut |status: &TaskStatus| {
            if status.validate().is_ok() && status.task_id == id && finished.is_none() {
                visit(status);
                if task_state::is_final(status.state) {
                    finished = Some(*status);
                }
            }
        })?;
        Ok(finished)
    }

    /// The latest status the runtime publishes (it refreshes once a second).
    pub fn latest(&mut self) -> Result<TaskStatus, TaskClientError> {
        self.follow(None, ANSWER_TIMEOUT, |_| {}, |_| true)?
            .ok_or(TaskClientError::NoAnswer {
                robot: self.robot.clone(),
                waited: ANSWER_TIMEOUT,
            })
    }
}
