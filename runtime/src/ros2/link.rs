//! The two halves every Zenoh-facing process of astron shares: ROS publishers that stamp
//! rmw_zenoh's attachment and hold their liveliness tokens, and an inbox that zenoh's callback
//! threads fill without ever blocking on the process's own thread.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use crossbeam_channel::{Receiver, Sender, TrySendError};
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher as ZPublisher, Subscriber as ZSubscriber};
use zenoh::qos::{CongestionControl, Priority};
use zenoh::Wait as _;

use crate::ros2::clock::{self, Now};
use crate::ros2::config::KeyStyle;
use crate::ros2::keys::{attachment, Direction, Entity, Keys, Qos, RosType};

/// A Zenoh call failed.
#[derive(Debug, thiserror::Error)]
#[error("zenoh: {what} {key}: {message}")]
pub struct ZenohError {
    /// What was declared or sent.
    pub what: &'static str,
    /// On which key.
    pub key: String,
    /// Zenoh's message.
    pub message: String,
}

impl ZenohError {
    /// Wraps Zenoh's error.
    pub fn new(what: &'static str, key: &str, error: impl std::fmt::Display) -> Self {
        Self {
            what,
            key: key.to_string(),
            message: error.to_string(),
        }
    }
}

/// A ROS topic published over Zenoh.
pub struct RosPublisher {
    publisher: ZPublisher<'static>,
    entity: Entity,
    style: KeyStyle,
    sequence: i64,
    _token: Option<LivelinessToken>,
    /// The key, for messages.
    pub key: String,
}

impl RosPublisher {
    /// Declares the publisher of `topic` (and its liveliness token in rmw_zenoh style).
    /// Commands go express (not batched) and at real-time priority; the rest as data.
    pub fn declare(
        session: &zenoh::Session,
        keys: &mut Keys,
        topic: &str,
        ty: RosType,
        qos: Qos,
        urgent: bool,
    ) -> Result<Self, ZenohError> {
        let key = keys.data_key(topic, ty);
        let entity = keys.entity(Direction::Publish, topic, ty, qos);
        let publisher = session
            .declare_publisher(key.clone())
            .congestion_control(CongestionControl::Drop)
            .priority(if urgent {
                Priority::RealTime
            } else {
                Priority::Data
            })
            .express(urgent)
            .wait()
            .map_err(|e| ZenohError::new("publisher", &key, e))?;
        let token = declare_token(session, entity.token.as_deref())?;
        Ok(Self {
            publisher,
            style: keys.style(),
            entity,
            sequence: 0,
            _token: token,
            key,
        })
    }

    /// Sends one CDR payload.
    pub fn put(&mut self, cdr: &[u8]) -> Result<(), ZenohError> {
        self.sequence += 1;
        let put = self.publisher.put(cdr.to_vec());
        let result = match self.style {
            KeyStyle::Ros2dds => put.wait(),
            KeyStyle::RmwZenoh => {
                let source_ns = clock::wall_ns() as i64;
                put.attachment(attachment(self.sequence, source_ns, &self.entity.gid).to_vec())
                    .wait()
            }
        };
        result.map_err(|e| ZenohError::new("put", &self.key, e))
    }
}

/// A liveliness token, when the style has one.
pub fn declare_token(
    session: &zenoh::Session,
    token: Option<&str>,
) -> Result<Option<LivelinessToken>, ZenohError> {
    token
        .map(|key| {
            session
                .liveliness()
                .declare_token(key.to_string())
                .wait()
                .map_err(|e| ZenohError::new("liveliness token", key, e))
        })
        .transpose()
}

/// Counts of one inbound topic, shared between Zenoh's callback threads and the process.
#[derive(Debug, Default)]
pub struct InCounts {
    /// Samples that arrived.
    pub received: AtomicU64,
    /// On a key of another type (rmw_zenoh style).
    pub wrong_type: AtomicU64,
    /// Dropped because the process had not taken the previous ones (its inbox was full).
    pub backlog: AtomicU64,
}

/// One sample taken off Zenoh.
pub struct Arrival<T> {
    /// Which topic.
    pub topic: T,
    /// The payload (shared with Zenoh's buffer, not copied).
    pub payload: zenoh::bytes::ZBytes,
    /// When it was taken off the network.
    pub received: Now,
}

/// Where Zenoh's callbacks leave samples for the process's own thread: bounded, so a flood
/// costs dropped (counted) samples, never memory, and the callback never waits.
pub struct Inbox<T> {
    sender: Sender<Arrival<T>>,
    /// The receiving end.
    pub receiver: Receiver<Arrival<T>>,
}

impl<T: Copy + Send + Sync + 'static> Inbox<T> {
    /// An inbox of `capacity` samples.
    pub fn new(capacity: usize) -> Self {
        let (sender, receiver) = crossbeam_channel::bounded(capacity);
        Self { sender, receiver }
    }

    /// Subscribes `key`; samples whose key fails `accept_key` count as `wrong_type`.
    pub fn subscribe(
        &self,
        session: &zenoh::Session,
        key: String,
        topic: T,
        counts: Arc<InCounts>,
        accept_key: impl Fn(&str) -> bool + Send + Sync + 'static,
    ) -> Result<ZSubscriber<()>, ZenohError> {
        let sender = self.sender.clone();
        session
            .declare_subscriber(key.clone())
            .callback(move |sample| {
                counts.received.fetch_add(1, Ordering::Relaxed);
                if !accept_key(sample.key_expr().as_str()) {
                    counts.wrong_type.fetch_add(1, Ordering::Relaxed);
                    return;
                }
                let arrival = Arrival {
                    topic,
                    payload: sample.payload().clone(),
                    received: Now::read(),
                };
                if let Err(TrySendError::Full(_)) = sender.try_send(arrival) {
                    counts.backlog.fetch_add(1, Ordering::Relaxed);
                }
            })
            .wait()
            .map_err(|e| ZenohError::new("subscriber", &key, e))
    }
}
