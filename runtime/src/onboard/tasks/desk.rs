//! The task desk: a thread of the runtime process that answers `task/request` as requests
//! arrive, so an operator hears `accepted` or `rejected` within milliseconds rather than at
//! the next control tick (50 ms at 20 Hz).
//!
//! It waits on the [`TASK_REQUEST_READY`] event (which `astron task` notifies after
//! publishing), at most [`WAIT`] (a publisher that does not notify is heard then), and drains
//! `task/request` with its own iceoryx2 node (ports are not `Send`);
//! keeps the latest semantic map from its own `perception/objects` subscriber, reads the
//! loop's silent inputs from an atomic, checks each request with [`RequestCheck`] and publishes
//! the verdict on `task/status`. Accepted requests go to the loop over a bounded crossbeam
//! channel ([`DESK_QUEUE`]); when it is full the desk rejects the request as a flood. The desk
//! never blocks the loop: between two ticks the loop waits on the channel as well as on its
//! deadline ([`DeskHandle::wait_accepted`]), so an accepted task is taken, and a preempted one
//! stopped, at once rather than at the next tick. A new static map (the `map` topic) comes
//! from the loop ([`DeskHandle::set_static_map`]) for the checks of later requests.

use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use crossbeam_channel::{bounded, Receiver, Sender, TrySendError};
use perception_bridge::wire::{
    silent_input, task_kind, task_state, Header, ObjectsFrame, TaskRequest, TaskStatus, WireText,
};
use planner::occupancy::OccupancyGrid;
use planner::world::World;

use super::{RequestCheck, TaskCounts, MAX_REQUESTS_PER_TICK};
use crate::transport::{
    IpcError, IpcRoot, Listener, Objects, Ports, TaskRequests, TaskStatusTopic, TASK_REQUEST_READY,
};

/// Why the desk could not start.
#[derive(Debug, thiserror::Error)]
pub enum DeskError {
    /// Its iceoryx2 node or ports.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// Its thread.
    #[error("starting the task desk thread")]
    Thread(#[source] std::io::Error),
}

/// Accepted requests waiting for the loop: a few ticks' worth.
pub const DESK_QUEUE: usize = 4 * MAX_REQUESTS_PER_TICK;

/// The longest the desk sleeps between two looks at `task/request` when nobody notifies: a
/// request without the event is answered within this, like one loop period.
pub const WAIT: Duration = Duration::from_millis(50);

/// The loop's end of the desk.
pub struct DeskHandle {
    accepted: Receiver<TaskRequest>,
    /// A request [`DeskHandle::wait_accepted`] took off the channel, handed out first.
    held: Option<TaskRequest>,
    /// A new static map for the desk's checks (the `map` topic), latest wins.
    maps: Sender<Arc<OccupancyGrid>>,
    stale_maps: Receiver<Arc<OccupancyGrid>>,
    silent: Arc<AtomicU8>,
    stop: Arc<AtomicBool>,
    counts: Arc<Mutex<TaskCounts>>,
    thread: Option<JoinHandle<()>>,
}

impl DeskHandle {
    /// Starts the desk for `robot` under `root`, checking against the scenario `template`.
    /// Fails when its node or ports cannot be made (reported before the loop starts).
    pub fn spawn(root: &IpcRoot, robot: &str, template: World) -> Result<Self, DeskError> {
        let (to_loop, accepted) = bounded(DESK_QUEUE);
        let silent = Arc::new(AtomicU8::new(0));
        let stop = Arc::new(AtomicBool::new(false));
        let (ready, started) = bounded(1);
        let (root, robot) = (root.clone(), robot.to_string());
        let (silent_seen, stopped) = (silent.clone(), stop.clone());
        let counts = Arc::new(Mutex::new(TaskCounts::default()));
        let desk_counts = counts.clone();
        let (maps, map_inbox) = bounded::<Arc<OccupancyGrid>>(1);
        let stale_maps = map_inbox.clone();
        // The process's span, so that this thread's lines say whose they are.
        let span = tracing::Span::current();
        let thread = std::thread::Builder::new()
            .name("astron-tasks".to_string())
            .spawn(move || {
                let _span = span.entered();
                let _ = crate::platform::os::set_normal_scheduling();
                match Desk::new(&root, &robot, template, to_loop, desk_counts) {
                    Ok(mut desk) => {
                        let _ = ready.send(Ok(()));
                        while !stopped.load(Ordering::Relaxed) {
                            if let Ok(grid) = map_inbox.try_recv() {
                                desk.template.set_static_map(grid);
                            }
                            if let Err(error) = desk.wait_and_answer(silent_seen.load(Ordering::Relaxed)) {
                                tracing::warn!("task desk: {error}");
                                std::thread::sleep(WAIT);
                            }
                        }
                    }
                    Err(error) => {
                        let _ = ready.send(Err(error));
                    }
                }
            })
            .map_err(DeskError::Thread)?;
        match started.recv() {
            Ok(Ok(())) => Ok(Self {
                accepted,
                held: None,
                maps,
                stale_maps,
                silent,
                stop,
                counts,
                thread: Some(thread),
            }),
            Ok(Err(error)) => Err(error.into()),
            // The thread ended before it said: it panicked.
            Err(_) => Err(DeskError::Thread(std::io::Error::other("the task desk ended"))),
        }
    }

    /// The inputs silent now ([`silent_input`] bits), for the desk's checks.
    pub fn set_silent(&self, silent: u8) {
        self.silent.store(silent, Ordering::Relaxed);
    }

    /// Checks requests against `grid` as the static map from now on (the `map` topic: a goal
    /// outside the old map may be inside the new one). Never blocks.
    pub fn set_static_map(&self, grid: Arc<OccupancyGrid>) {
        let mut grid = Some(grid);
        while let Some(value) = grid.take() {
            if let Err(TrySendError::Full(value)) = self.maps.try_send(value) {
                let _ = self.stale_maps.try_recv();
                grid = Some(value);
            }
        }
    }

    /// The requests the desk refused, by reason (its accepted ones the loop counts).
    pub fn counts(&self) -> TaskCounts {
        self.counts.lock().map(|counts| *counts).unwrap_or_default()
    }

    /// Waits up to `timeout` for an accepted request; true when one is waiting (it stays
    /// waiting for [`DeskHandle::drain`]). Allocates nothing.
    pub fn wait_accepted(&mut self, timeout: Duration) -> bool {
        if self.held.is_none() {
            self.held = self.accepted.recv_timeout(timeout).ok();
        }
        self.held.is_some()
    }

    /// Accepted requests not yet taken, oldest first; never blocks.
    pub fn drain(&mut self, visit: &mut dyn FnMut(&TaskRequest)) -> usize {
        let mut count = 0;
        if let Some(request) = self.held.take() {
            visit(&request);
            count += 1;
        }
        while let Ok(request) = self.accepted.try_recv() {
            visit(&request);
            count += 1;
        }
        count
    }
}

impl Drop for DeskHandle {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

struct Desk {
    template: World,
    requests: crate::transport::Subscriber<TaskRequests>,
    ready: Listener,
    objects: crate::transport::Subscriber<Objects>,
    statuses: crate::transport::Publisher<TaskStatusTopic>,
    latest_objects: Box<ObjectsFrame>,
    have_objects: bool,
    to_loop: Sender<TaskRequest>,
    counts: Arc<Mutex<TaskCounts>>,
    _ports: Ports,
}

impl Desk {
    fn new(
        root: &IpcRoot,
        robot: &str,
        template: World,
        to_loop: Sender<TaskRequest>,
        counts: Arc<Mutex<TaskCounts>>,
    ) -> Result<Self, IpcError> {
        let ports = Ports::new(root, robot, &format!("astron/{robot}/runtime-tasks"))?;
        Ok(Self {
            template,
            // A flood is answered request by request: the subscriber holds a quarter second of
            // 1 000 a second (`transport::recorded_rate_hz`), five times the 50 ms between two
            // looks when the publisher does not notify.
            requests: ports.recorder_subscriber()?,
            ready: ports.listener(TASK_REQUEST_READY)?,
            objects: ports.subscriber()?,
            statuses: ports.publisher()?,
            latest_objects: Box::default(),
            have_objects: false,
            to_loop,
            counts,
            _ports: ports,
        })
    }

    fn wait_and_answer(&mut self, silent: u8) -> Result<(), IpcError> {
        self.ready.wait(WAIT)?;
        let (latest, have) = (&mut self.latest_objects, &mut self.have_objects);
        self.objects.drain(&mut |frame: &ObjectsFrame| {
            if frame.validated().is_ok() {
                **latest = *frame;
                *have = true;
            }
        })?;
        let mut arrived: Vec<TaskRequest> = Vec::new();
        self.requests
            .drain(&mut |request: &TaskRequest| arrived.push(*request))?;
        if arrived.is_empty() {
            return Ok(());
        }
        let mut silent_names = String::new();
        super::silent_names(
            silent & (silent_input::SCAN | silent_input::POSE),
            &mut silent_names,
        );
        let objects = self
            .have_objects
            .then(|| self.latest_objects.validated().ok())
            .flatten();
        let check = RequestCheck {
            template: &self.template,
            objects,
            silent: (!silent_names.is_empty()).then_some(silent_names.as_str()),
        };
        for request in arrived {
            let now = crate::platform::os::monotonic_ns();
            let verdict = match check.check(&request) {
                Err(reason) => Err(reason),
                Ok(_) => match self.to_loop.try_send(request) {
                    Ok(()) => Ok(()),
                    Err(TrySendError::Full(_)) => Err(format!(
                        "request flood: more than {DESK_QUEUE} task requests wait for the control loop"
                    )),
                    // The loop has ended; nothing will run it.
                    Err(TrySendError::Disconnected(_)) => Err("the runtime is stopping".to_string()),
                },
            };
            let (state, reason) = match &verdict {
                Ok(()) => (task_state::ACCEPTED, String::new()),
                Err(reason) => {
                    if let Ok(mut counts) = self.counts.lock() {
                        counts.received += 1;
                        counts.rejected += 1;
                        counts.malformed += u64::from(request.validate().is_err());
                        counts.flooded += u64::from(reason.starts_with("request flood"));
                    }
                    (task_state::REJECTED, reason.clone())
                }
            };
            self.statuses.publish(TaskStatus {
                header: Header {
                    stamp_ns: now,
                    seq: 0,
                },
                task_id: request.id,
                state,
                kind: if request.kind <= task_kind::CANCEL {
                    request.kind
                } else {
                    0
                },
                remaining_cost: -1.0,
                reason: WireText::new(&reason),
                ..TaskStatus::default()
            })?;
        }
        Ok(())
    }
}
