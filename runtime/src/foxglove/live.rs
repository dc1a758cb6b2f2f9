//! The live view: `astron run --foxglove [ADDR]` and `astron demo --foxglove [ADDR]` serve the
//! channels of [`super::convert`] and the raw astron topics (JSON) over the Foxglove WebSocket
//! protocol, with the Foxglove SDK's own server.
//!
//! It never touches the control loop. Its one thread subscribes to the robot's topics over
//! iceoryx2 like any observer (a subscriber of its own, whose buffer is the bounded queue: the
//! loop's publish never waits for it), converts what arrived every 20 ms, throttles each
//! channel to a viewer's rate ([`rate_of`], [`raw_rate_of`]), and hands the messages to the
//! server, whose per-client backlog is bounded too (the oldest messages are dropped for a
//! client that does not keep up). The server's tokio tasks run on this same thread, in a
//! current-thread runtime, so the view takes one thread and never more than it.
//!
//! Every frame goes through the converter (the scene is state: what was removed, where steps
//! ended); a message is encoded and sent only while a viewer is subscribed to its channel.

use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use foxglove::{ChannelBuilder, Context, PartialMetadata, RawChannel, Schema, WebSocketServer};
use perception_bridge::recording::{
    json_schema, Payload, Topic as RecordedTopic, WireMessage, JSON, JSON_SCHEMA,
};

use super::convert::{schema, Converter, FoxChannel, FoxMessage, Outline};
use crate::config::FramesConfig;
use crate::onboard::field_tap::FieldFeed;
use crate::processes::recorder::wall_minus_monotonic_ns;
use crate::transport::{EveryTopic, IpcError, IpcRoot, Ports, Subscriber, Topic, TopicVisitor};

/// Where the live view listens unless told: Foxglove's default port, on this machine only.
pub const DEFAULT_ADDR: &str = "127.0.0.1:8765";

/// How often the live view's thread takes what arrived.
const POLL: Duration = Duration::from_millis(20);

/// What the live view serves.
#[derive(Debug)]
pub struct LiveOptions {
    /// Listen address; port 0 picks a free one ([`LiveView::addr`] says which).
    pub addr: SocketAddr,
    /// The robot whose topics it shows.
    pub robot: String,
    /// The robot's frame names and mountings.
    pub frames: FramesConfig,
    /// The static outline drawn under the objects.
    pub outline: Outline,
    /// The approach field's copies from the loop, for `/field` (`astron run --foxglove`).
    pub field: Option<FieldFeed>,
}

/// Why the live view did not start.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    /// iceoryx2 failed.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The WebSocket server could not start (the address is taken, or not ours).
    #[error("the Foxglove live view could not listen on {addr}: {reason}")]
    Listen {
        /// The address.
        addr: SocketAddr,
        /// Why.
        reason: String,
    },
    /// The live view's thread could not be made.
    #[error("the Foxglove live view's thread: {0}")]
    Thread(std::io::Error),
}

/// What the live view did, when it stops.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LiveStats {
    /// Frames taken from the topics.
    pub received: u64,
    /// Messages handed to the server (raw and Foxglove channels).
    pub sent: u64,
    /// Messages left out by the per-channel rate limits.
    pub throttled: u64,
    /// Frames that failed validation and gave no Foxglove message.
    pub refused: u64,
}

/// A running live view; stops when [`LiveView::stop`] is called or it is dropped.
pub struct LiveView {
    addr: SocketAddr,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<LiveStats>>,
}

impl LiveView {
    /// Starts the view's thread and its server; returns once the server listens.
    pub fn start(options: LiveOptions, root: &IpcRoot) -> Result<Self, LiveError> {
        let stop = Arc::new(AtomicBool::new(false));
        let (ready_tx, ready_rx) = std::sync::mpsc::sync_channel(1);
        let root = root.clone();
        let thread_stop = stop.clone();
        let thread = std::thread::Builder::new()
            .name("foxglove-live".to_string())
            // A `map` frame (1 MiB) is copied by value on its way into its box.
            .stack_size(16 << 20)
            .spawn(move || serve(options, &root, &thread_stop, ready_tx))
            .map_err(LiveError::Thread)?;
        match ready_rx.recv() {
            Ok(Ok(addr)) => Ok(Self {
                addr,
                stop,
                thread: Some(thread),
            }),
            Ok(Err(error)) => {
                let _ = thread.join();
                Err(error)
            }
            Err(_) => Err(LiveError::Thread(std::io::Error::other(
                "the live view's thread ended before it listened",
            ))),
        }
    }

    /// Where it listens.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Stops the server and the thread; what the view did.
    pub fn stop(mut self) -> LiveStats {
        self.stop_thread()
    }

    fn stop_thread(&mut self) -> LiveStats {
        self.stop.store(true, Ordering::Relaxed);
        self.thread
            .take()
            .and_then(|thread| thread.join().ok())
            .unwrap_or_default()
    }
}

impl Drop for LiveView {
    fn drop(&mut self) {
        self.stop_thread();
    }
}

/// The most messages a second a channel sends a viewer: enough to watch, a fraction of what a
/// 40 Hz laser gives.
pub fn rate_of(channel: FoxChannel) -> Option<f64> {
    match channel {
        FoxChannel::Scan => Some(10.0),
        FoxChannel::Transforms | FoxChannel::Pose => Some(20.0),
        // The converter throttles the scene itself (10 Hz); maps and log lines are events.
        FoxChannel::Scene | FoxChannel::Map | FoxChannel::Log => None,
        // The loop's tap copies it at its own rate (2 Hz, `astron run --foxglove`).
        FoxChannel::Field => None,
    }
}

/// The most messages a second a raw astron topic sends a viewer as JSON; `Some(0.0)`: not at
/// all (a 1 MiB map as JSON; `/map` shows it).
pub fn raw_rate_of(topic: RecordedTopic) -> Option<f64> {
    match topic {
        RecordedTopic::Map => Some(0.0),
        RecordedTopic::Scan => Some(5.0),
        RecordedTopic::Status | RecordedTopic::CmdVel | RecordedTopic::Pose | RecordedTopic::Odometry => {
            Some(10.0)
        }
        _ => None,
    }
}

/// A channel of the server and its rate limit.
struct Served {
    channel: Arc<RawChannel>,
    min_gap_ns: u64,
    last_ns: Option<u64>,
}

impl Served {
    fn new(channel: Arc<RawChannel>, rate: Option<f64>) -> Self {
        let min_gap_ns = match rate {
            Some(rate) if rate > 0.0 => (1e9 / rate) as u64,
            Some(_) => u64::MAX,
            None => 0,
        };
        Self {
            channel,
            min_gap_ns,
            last_ns: None,
        }
    }

    /// Whether a message at `now_ns` may go out (a viewer listens and the rate allows it).
    fn due(&mut self, now_ns: u64, stats: &mut LiveStats) -> bool {
        if !self.channel.has_sinks() {
            return false;
        }
        if self.min_gap_ns == u64::MAX
            || self
                .last_ns
                .is_some_and(|last| now_ns.saturating_sub(last) < self.min_gap_ns)
        {
            stats.throttled += 1;
            return false;
        }
        self.last_ns = Some(now_ns);
        true
    }
}

/// Calls `visit` with every frame waiting on a topic, as a [`Payload`].
struct Take<'a, F: FnMut(RecordedTopic, u64, Payload)>(&'a mut F);

impl<F: FnMut(RecordedTopic, u64, Payload)> TopicVisitor for Take<'_, F> {
    fn visit<T: Topic>(&mut self, subscriber: &Subscriber<T>)
    where
        T::Payload: WireMessage + Copy,
    {
        // A receive error (a publisher gone mid-read) loses that frame only; the view goes on.
        let _ = subscriber.drain(|sample| {
            let stamp = WireMessage::header(sample).stamp_ns;
            (self.0)(T::RECORDED, stamp, (*sample).into_payload());
        });
    }
}

fn serve(
    options: LiveOptions,
    root: &IpcRoot,
    stop: &AtomicBool,
    ready: std::sync::mpsc::SyncSender<Result<SocketAddr, LiveError>>,
) -> LiveStats {
    let runtime = match tokio::runtime::Builder::new_current_thread().enable_all().build() {
        Ok(runtime) => runtime,
        Err(error) => {
            let _ = ready.send(Err(LiveError::Thread(error)));
            return LiveStats::default();
        }
    };
    let setup = || -> Result<_, LiveError> {
        let ports = Ports::new(
            root,
            &options.robot,
            &format!("foxglove-live-{}", std::process::id()),
        )?;
        let topics = EveryTopic::new(&ports, false)?;
        let context = Context::new();
        let server = runtime
            .block_on(
                WebSocketServer::new()
                    .name("astron")
                    .bind(options.addr.ip().to_string(), options.addr.port())
                    .context(&context)
                    .message_backlog_size(256)
                    .start(),
            )
            .map_err(|error| LiveError::Listen {
                addr: options.addr,
                reason: error.to_string(),
            })?;
        Ok((ports, topics, context, server))
    };
    let (ports, topics, context, server) = match setup() {
        Ok(parts) => parts,
        Err(error) => {
            let _ = ready.send(Err(error));
            return LiveStats::default();
        }
    };
    let addr = SocketAddr::new(options.addr.ip(), server.port());
    let _ = ready.send(Ok(addr));

    let channel = |topic: &str, schema: Schema, encoding: &str| {
        ChannelBuilder::new(topic)
            .context(&context)
            .schema(schema)
            .message_encoding(encoding)
            .build_raw()
    };
    let mut fox: Vec<Served> = Vec::new();
    for kind in FoxChannel::ALL {
        match channel(kind.topic(), schema(kind), "protobuf") {
            Ok(raw) => fox.push(Served::new(raw, rate_of(kind))),
            Err(_) => return LiveStats::default(),
        }
    }
    let mut raw: Vec<Served> = Vec::new();
    for topic in RecordedTopic::ALL {
        let schema = Schema::new(
            topic.type_name(),
            JSON_SCHEMA,
            json_schema(topic).to_string().into_bytes(),
        );
        match channel(topic.name(), schema, JSON) {
            Ok(channel) => raw.push(Served::new(channel, raw_rate_of(topic))),
            Err(_) => return LiveStats::default(),
        }
    }

    // The process's own log lines for `/log` (one tap a process: a second view gets none).
    let log_lines = crate::platform::logging::tap_log_lines(256);
    let mut converter = Converter::new(
        options.frames.clone(),
        wall_minus_monotonic_ns(),
        options.outline.clone(),
    );
    let mut stats = LiveStats::default();
    let mut out = Vec::new();
    let mut buf = Vec::new();
    runtime.block_on(async {
        while !stop.load(Ordering::Relaxed) {
            tokio::time::sleep(POLL).await;
            let now_ns = crate::platform::os::monotonic_ns();
            // Two clock reads: an NTP step while the view runs moves its timestamps with it.
            converter.set_offset_ns(wall_minus_monotonic_ns());
            let wall_ns = converter.wall_ns(now_ns);
            if let Some(lines) = &log_lines {
                for line in lines.try_iter() {
                    let served = &mut fox[FoxChannel::Log.index()];
                    if served.due(now_ns, &mut stats) {
                        buf.clear();
                        super::convert::log_line(&line).encode(&mut buf);
                        served
                            .channel
                            .log_with_meta(&buf, PartialMetadata::with_log_time(line.wall_ns));
                        stats.sent += 1;
                    }
                }
            }
            if let Some(feed) = &options.field {
                if let Some(snapshot) = feed.take() {
                    stats.received += 1;
                    let served = &mut fox[FoxChannel::Field.index()];
                    if served.due(now_ns, &mut stats) {
                        buf.clear();
                        converter.field(&snapshot).encode(&mut buf);
                        served
                            .channel
                            .log_with_meta(&buf, PartialMetadata::with_log_time(wall_ns));
                        stats.sent += 1;
                    }
                    feed.give_back(snapshot);
                }
            }
            topics.visit(&mut Take(&mut |topic, _stamp, payload| {
                stats.received += 1;
                let served = &mut raw[topic.index()];
                if served.due(now_ns, &mut stats) {
                    if let Ok(json) = payload.to_json() {
                        served
                            .channel
                            .log_with_meta(&json, PartialMetadata::with_log_time(wall_ns));
                        stats.sent += 1;
                    }
                }
                out.clear();
                converter.convert(&payload, now_ns, &mut out);
                for message in &out {
                    let served = &mut fox[message.channel().index()];
                    if served.due(now_ns, &mut stats) {
                        buf.clear();
                        FoxMessage::encode(message, &mut buf);
                        served
                            .channel
                            .log_with_meta(&buf, PartialMetadata::with_log_time(wall_ns));
                        stats.sent += 1;
                    }
                }
            }));
        }
    });
    stats.refused = converter.refused();
    runtime.block_on(server.stop().wait());
    drop(ports);
    stats
}
