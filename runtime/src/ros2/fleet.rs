//! `astron task --zenoh ENDPOINT …`: the task client from another machine (a fleet manager, an
//! operator's laptop), through the robot's bridge. Requests and statuses are astron's own
//! `task/request` and `task/status` under `astron/<robot>/…`, postcard-encoded as in
//! recordings; the bridge republishes them on the robot's iceoryx2 topics.

use std::time::{Duration, Instant};

use perception_bridge::recording::Payload;
use perception_bridge::recording::Topic as RecordedTopic;
use perception_bridge::wire::{TaskRequest, TaskStatus};
use zenoh::Wait as _;

use crate::processes::task_client::{TaskClientError, TaskLink};
use crate::ros2::bridge::fleet_key;
use crate::ros2::config::{ZenohConfig, ZenohMode};
use crate::ros2::link::{InCounts, Inbox};
use crate::ros2::session;

/// How long the client waits for the robot's bridge to be reachable.
pub const CONNECT_TIMEOUT: Duration = Duration::from_secs(5);

/// A task link over Zenoh.
pub struct ZenohLink {
    requests: zenoh::pubsub::Publisher<'static>,
    inbox: Inbox<()>,
    _statuses: zenoh::pubsub::Subscriber<()>,
    session: zenoh::Session,
    buffer: Vec<u8>,
}

fn remote(what: &str, error: impl std::fmt::Display) -> TaskClientError {
    TaskClientError::Remote(format!("{what}: {error}"))
}

impl ZenohLink {
    /// Connects to `endpoint` (a client session: it talks only through what it connects to)
    /// and waits until the robot's bridge listens for requests.
    pub fn connect(endpoint: &str, robot: &str) -> Result<Self, TaskClientError> {
        let config = ZenohConfig {
            mode: ZenohMode::Client,
            listen: Vec::new(),
            connect: vec![endpoint.to_string()],
            ..ZenohConfig::default()
        };
        let session = session::open(&config).map_err(|e| remote("zenoh", e))?;
        let inbox = Inbox::new(64);
        let statuses = inbox
            .subscribe(
                &session,
                fleet_key(robot, RecordedTopic::TaskStatus),
                (),
                std::sync::Arc::new(InCounts::default()),
                |_| true,
            )
            .map_err(|e| remote("zenoh", e))?;
        let key = fleet_key(robot, RecordedTopic::TaskRequest);
        let requests = session
            .declare_publisher(key.clone())
            .wait()
            .map_err(|e| remote("zenoh publisher", e))?;
        let started = Instant::now();
        loop {
            let matched = requests
                .matching_status()
                .wait()
                .map_err(|e| remote("zenoh matching", e))?
                .matching();
            if matched {
                break;
            }
            if started.elapsed() > CONNECT_TIMEOUT {
                return Err(TaskClientError::Remote(format!(
                    "no bridge of robot {robot:?} listens on {key} through {endpoint} (is `astron bridge` running there with [fleet] enabled, and the endpoint reachable?)"
                )));
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        Ok(Self {
            requests,
            inbox,
            _statuses: statuses,
            session,
            buffer: Vec::with_capacity(1024),
        })
    }
}

impl TaskLink for ZenohLink {
    fn send(&mut self, request: &TaskRequest) -> Result<(), TaskClientError> {
        self.buffer.clear();
        Payload::TaskRequest(Box::new(*request))
            .encode(&mut self.buffer)
            .map_err(|e| remote("task request", e))?;
        self.requests
            .put(self.buffer.clone())
            .wait()
            .map_err(|e| remote("zenoh put", e))
    }

    fn drain(&mut self, visit: &mut dyn FnMut(&TaskStatus)) -> Result<(), TaskClientError> {
        while let Ok(arrival) = self.inbox.receiver.try_recv() {
            if let Ok(Payload::TaskStatus(status)) =
                Payload::decode(RecordedTopic::TaskStatus, &arrival.payload.to_bytes())
            {
                visit(&status);
            }
        }
        Ok(())
    }
}

impl Drop for ZenohLink {
    fn drop(&mut self) {
        let _ = self.session.close().wait();
    }
}
