//! iceoryx2 wiring: the topics of DESIGN.md §3 as types, one node per thread, and ports that
//! every process opens with the same quality of service (iceoryx2 refuses to open a service
//! whose settings differ from its creator's).
//!
//! - [`Topic`]: a topic's name and wire type, checked at compile time;
//! - [`Ports`]: one iceoryx2 node (ports are not `Send`, so each thread makes its own) that
//!   removes the stale resources of dead nodes when it starts, so a restart after a crash
//!   works;
//! - [`Publisher`] numbers its payloads (`header.seq`); [`Subscriber::latest`] drains the
//!   queue and keeps the newest sample (latest value wins, DESIGN.md §2).

use core::fmt;
use core::marker::PhantomData;

use iceoryx2::node::NodeCreationFailure;
use iceoryx2::port::publisher::{Publisher as IoxPublisher, PublisherCreateError};
use iceoryx2::port::subscriber::{Subscriber as IoxSubscriber, SubscriberCreateError};
use iceoryx2::prelude::*;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenOrCreateError;
use perception_bridge::recording::Topic as RecordedTopic;
use perception_bridge::wire::{
    CmdVel, Gaze, Header, HriRequest, HriResult, ObjectsFrame, Odometry, PersonsFrame, PoseFrame,
    RuntimeStatus, ScanFrame,
};

/// A payload that starts with a [`Header`].
pub trait Stamped: Copy + fmt::Debug + ZeroCopySend + 'static {
    /// The header.
    fn header(&self) -> &Header;
    /// The header, to fill in.
    fn header_mut(&mut self) -> &mut Header;
}

macro_rules! stamped {
    ($($payload:ty),*) => {$(
        impl Stamped for $payload {
            fn header(&self) -> &Header {
                &self.header
            }
            fn header_mut(&mut self) -> &mut Header {
                &mut self.header
            }
        }
    )*};
}
stamped!(
    PersonsFrame,
    ScanFrame,
    PoseFrame,
    ObjectsFrame,
    CmdVel,
    Odometry,
    HriRequest,
    HriResult,
    Gaze,
    RuntimeStatus
);

/// A topic: its name below `astron/<robot>/` and its wire type.
pub trait Topic {
    /// The payload.
    type Payload: Stamped;
    /// Name below the robot's prefix (`perception/scan`).
    const NAME: &'static str;
    /// The topic in recordings.
    const RECORDED: RecordedTopic;
}

macro_rules! topics {
    ($($(#[$doc:meta])* $topic:ident = $recorded:ident => $payload:ty;)*) => {$(
        $(#[$doc])*
        #[derive(Debug, Clone, Copy)]
        pub struct $topic;
        impl Topic for $topic {
            type Payload = $payload;
            const NAME: &'static str = RecordedTopic::$recorded.name();
            const RECORDED: RecordedTopic = RecordedTopic::$recorded;
        }
    )*};
}

// The names come from the recording's topic registry, so a topic is spelled in one place.
topics! {
    /// Recognised persons with their joints.
    Persons = Persons => PersonsFrame;
    /// Planar laser scans.
    Scan = Scan => ScanFrame;
    /// The robot's pose in the map.
    Pose = Pose => PoseFrame;
    /// The semantic map.
    Objects = Objects => ObjectsFrame;
    /// Velocity commands to the base.
    CmdVelTopic = CmdVel => CmdVel;
    /// Odometry from the base.
    Odom = Odometry => Odometry;
    /// Requests to the HRI and manipulation executives.
    HriRequests = HriRequest => HriRequest;
    /// Their outcomes.
    HriResults = HriResult => HriResult;
    /// Camera pan target.
    GazeTopic = Gaze => Gaze;
    /// Loop statistics and executor state.
    Status = Status => RuntimeStatus;
}

/// Quality of service of every topic; the same in every process.
const MAX_PUBLISHERS: usize = 4;
const MAX_SUBSCRIBERS: usize = 8;
const MAX_NODES: usize = 24;
/// Samples a subscriber holds between two drains; the newest wins, so more would only be
/// drained and dropped. The recorder's subscribers hold more ([`recorder_buffer_of`]).
const SUBSCRIBER_BUFFER: usize = 8;

/// The stall the recorder rides out without losing a frame (a recorder descheduled, swapped
/// out, stopped with SIGSTOP, blocked on a slow disk), in milliseconds, at each topic's
/// [`recorded_rate_hz`].
pub const RECORDER_STALL_MS: u32 = 1_000;

/// The highest rate of `topic` the recorder's buffers are sized for, Hz: DESIGN.md §3 and the
/// default configs (scan up to 40 Hz; pose and odometry at the base driver's 50 Hz; cmd_vel and
/// gaze at the 20 Hz control rate; status up to 10 Hz; persons 5 Hz); topics sent on change or
/// on demand are taken as 5 Hz.
pub const fn recorded_rate_hz(topic: RecordedTopic) -> u32 {
    match topic {
        RecordedTopic::Scan => 40,
        RecordedTopic::Pose | RecordedTopic::Odometry => 50,
        RecordedTopic::CmdVel | RecordedTopic::Gaze => 20,
        RecordedTopic::Status => 10,
        RecordedTopic::Persons
        | RecordedTopic::Objects
        | RecordedTopic::HriRequest
        | RecordedTopic::HriResult => 5,
    }
}

/// Samples the recorder's subscriber of `topic` holds: [`RECORDER_STALL_MS`] at
/// [`recorded_rate_hz`] plus a quarter (a publisher's jitter, the recorder's 2 ms poll), plus
/// one, and never fewer than any subscriber's 8: scan 51, pose and odometry 64, cmd_vel and
/// gaze 26, status 14, the others 8. It is the service's largest subscriber buffer too, and
/// iceoryx2 sizes every publisher's shared memory for 8 subscribers of that size: about
/// 3.5 MiB for a scan publisher (8 KiB samples), well under 100 KiB for pose, odometry,
/// commands and gaze.
pub const fn recorder_buffer_of(topic: RecordedTopic) -> usize {
    let samples = (recorded_rate_hz(topic) * RECORDER_STALL_MS * 5 / 4).div_ceil(1_000) as usize + 1;
    if samples > SUBSCRIBER_BUFFER {
        samples
    } else {
        SUBSCRIBER_BUFFER
    }
}
/// The semantic map is sent on change only: a late subscriber gets the last one. No other
/// topic keeps history — a restarted executive must not receive the last `hri/request` again,
/// nor a restarted base driver an old `cmd_vel`.
fn history_of(topic: RecordedTopic) -> usize {
    usize::from(topic == RecordedTopic::Objects)
}

/// What failed while setting up or using iceoryx2. Setup failures carry iceoryx2's own error
/// kind, so a caller can tell a full service (too many nodes or ports: retry later, or raise
/// the limits) from settings that differ (processes of different builds share a robot name).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum IpcError {
    /// The node name is not a valid iceoryx2 name.
    NodeName(String),
    /// The node could not be created.
    Node(NodeCreationFailure),
    /// A service name was not valid.
    ServiceName(String),
    /// The service could not be opened or created (settings differ, too many nodes).
    Service {
        /// The service.
        service: String,
        /// iceoryx2's reason.
        reason: PublishSubscribeOpenOrCreateError,
    },
    /// A publisher could not be created (too many publishers).
    Publisher {
        /// The service.
        service: String,
        /// iceoryx2's reason.
        reason: PublisherCreateError,
    },
    /// A subscriber could not be created (too many subscribers).
    Subscriber {
        /// The service.
        service: String,
        /// iceoryx2's reason.
        reason: SubscriberCreateError,
    },
    /// A sample could not be loaned or sent.
    Send(&'static str),
    /// Receiving failed.
    Receive(&'static str),
}

impl fmt::Display for IpcError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            IpcError::NodeName(name) => write!(f, "{name:?} is not a valid iceoryx2 node name"),
            IpcError::Node(reason) => write!(f, "creating the iceoryx2 node: {reason:?}"),
            IpcError::ServiceName(name) => write!(f, "{name:?} is not a valid iceoryx2 service name"),
            IpcError::Service { service, reason } => write!(f, "opening service {service}: {reason:?}"),
            IpcError::Publisher { service, reason } => {
                write!(f, "creating a port on {service}: {reason:?}")
            }
            IpcError::Subscriber { service, reason } => {
                write!(f, "creating a port on {service}: {reason:?}")
            }
            IpcError::Send(topic) => write!(f, "sending on {topic} failed"),
            IpcError::Receive(topic) => write!(f, "receiving on {topic} failed"),
        }
    }
}

impl std::error::Error for IpcError {}

/// `astron/<robot>/<topic>`.
pub fn service_name(robot: &str, topic: &str) -> String {
    format!("astron/{robot}/{topic}")
}

/// One iceoryx2 node and the robot prefix its ports use.
pub struct Ports {
    node: Node<ipc::Service>,
    robot: String,
    dead_nodes_cleaned: u64,
}

impl fmt::Debug for Ports {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Ports")
            .field("robot", &self.robot)
            .finish_non_exhaustive()
    }
}

impl Ports {
    /// A node named `name` for the robot `robot`; first removes what dead nodes left in shared
    /// memory (a process killed with SIGKILL cannot clean up after itself).
    ///
    /// Signal handling stays with the process ([`crate::platform::os::install_termination_handler`]).
    pub fn new(robot: &str, name: &str) -> Result<Self, IpcError> {
        let node_name: NodeName = name
            .try_into()
            .map_err(|_| IpcError::NodeName(name.to_string()))?;
        // iceoryx2 removes dead nodes' resources when a node is created; count them first so
        // the process can say that it did.
        let mut dead = 0u64;
        let _ = Node::<ipc::Service>::list(Config::global_config(), |state| {
            dead += u64::from(matches!(state, NodeState::Dead(_)));
            CallbackProgression::Continue
        });
        let node = NodeBuilder::new()
            .name(&node_name)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(IpcError::Node)?;
        // And again explicitly, should the global config have that switched off.
        let cleanup = node.try_cleanup_dead_nodes();
        Ok(Self {
            node,
            robot: robot.to_string(),
            dead_nodes_cleaned: dead.max(cleanup.cleanups),
        })
    }

    /// Dead nodes whose resources this node removed when it started.
    pub fn dead_nodes_cleaned(&self) -> u64 {
        self.dead_nodes_cleaned
    }

    /// The iceoryx2 node, for ports this module does not wrap (events in the benchmarks).
    pub fn node(&self) -> &Node<ipc::Service> {
        &self.node
    }

    /// The robot prefix.
    pub fn robot(&self) -> &str {
        &self.robot
    }

    fn service<T: Topic>(
        &self,
    ) -> Result<
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T::Payload, ()>,
        IpcError,
    > {
        let service = service_name(&self.robot, T::NAME);
        let name: ServiceName = service
            .as_str()
            .try_into()
            .map_err(|_| IpcError::ServiceName(service.clone()))?;
        self.node
            .service_builder(&name)
            .publish_subscribe::<T::Payload>()
            .max_publishers(MAX_PUBLISHERS)
            .max_subscribers(MAX_SUBSCRIBERS)
            .max_nodes(MAX_NODES)
            .history_size(history_of(T::RECORDED))
            .subscriber_max_buffer_size(recorder_buffer_of(T::RECORDED))
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(|reason| IpcError::Service { service, reason })
    }

    /// A publisher on topic `T`.
    pub fn publisher<T: Topic>(&self) -> Result<Publisher<T>, IpcError> {
        let port = self
            .service::<T>()?
            .publisher_builder()
            .create()
            .map_err(|reason| IpcError::Publisher {
                service: service_name(&self.robot, T::NAME),
                reason,
            })?;
        Ok(Publisher {
            port,
            seq: 0,
            topic: PhantomData,
        })
    }

    /// A subscriber on topic `T` that holds 8 samples between drains (older ones are dropped).
    pub fn subscriber<T: Topic>(&self) -> Result<Subscriber<T>, IpcError> {
        self.subscriber_holding::<T>(SUBSCRIBER_BUFFER)
    }

    /// The recorder's subscriber on topic `T`: it holds [`recorder_buffer_of`] samples, so a
    /// stall of [`RECORDER_STALL_MS`] loses nothing.
    pub fn recorder_subscriber<T: Topic>(&self) -> Result<Subscriber<T>, IpcError> {
        self.subscriber_holding::<T>(recorder_buffer_of(T::RECORDED))
    }

    fn subscriber_holding<T: Topic>(&self, buffer: usize) -> Result<Subscriber<T>, IpcError> {
        let port = self
            .service::<T>()?
            .subscriber_builder()
            .buffer_size(buffer)
            .create()
            .map_err(|reason| IpcError::Subscriber {
                service: service_name(&self.robot, T::NAME),
                reason,
            })?;
        Ok(Subscriber {
            port,
            topic: PhantomData,
        })
    }
}

/// A publisher that numbers what it sends.
pub struct Publisher<T: Topic> {
    port: IoxPublisher<ipc::Service, T::Payload, ()>,
    seq: u64,
    topic: PhantomData<T>,
}

impl<T: Topic> Publisher<T> {
    /// Sends `payload` with the next sequence number (the stamp is the caller's); returns the
    /// sequence number used. Does not allocate.
    pub fn publish(&mut self, mut payload: T::Payload) -> Result<u64, IpcError> {
        self.seq += 1;
        payload.header_mut().seq = self.seq;
        let sample = self.port.loan_uninit().map_err(|_| IpcError::Send(T::NAME))?;
        sample
            .write_payload(payload)
            .send()
            .map_err(|_| IpcError::Send(T::NAME))?;
        Ok(self.seq)
    }

    /// Sends `payload` exactly as given, header included (replay keeps recorded numbers).
    pub fn publish_verbatim(&mut self, payload: T::Payload) -> Result<(), IpcError> {
        let sample = self.port.loan_uninit().map_err(|_| IpcError::Send(T::NAME))?;
        sample
            .write_payload(payload)
            .send()
            .map_err(|_| IpcError::Send(T::NAME))?;
        Ok(())
    }
}

/// A subscriber.
pub struct Subscriber<T: Topic> {
    port: IoxSubscriber<ipc::Service, T::Payload, ()>,
    topic: PhantomData<T>,
}

impl<T: Topic> Subscriber<T> {
    /// Drains the queue; copies the newest sample into `slot` and returns how many samples
    /// were waiting (0: `slot` unchanged). Does not allocate.
    pub fn latest(&self, slot: &mut T::Payload) -> Result<usize, IpcError> {
        let mut received = 0;
        while let Some(sample) = self.port.receive().map_err(|_| IpcError::Receive(T::NAME))? {
            *slot = *sample;
            received += 1;
        }
        Ok(received)
    }

    /// Calls `visit` on every waiting sample, in order, reading it in place in shared memory.
    pub fn drain(&self, mut visit: impl FnMut(&T::Payload)) -> Result<usize, IpcError> {
        self.drain_with_publisher(|_, payload| visit(payload))
    }

    /// [`Subscriber::drain`], with the id of each sample's publisher (unique among the
    /// publishers alive at once; a restarted process has a new one), so that a receiver can
    /// follow each publisher's sequence numbers.
    pub fn drain_with_publisher(&self, mut visit: impl FnMut(u128, &T::Payload)) -> Result<usize, IpcError> {
        let mut received = 0;
        while let Some(sample) = self.port.receive().map_err(|_| IpcError::Receive(T::NAME))? {
            visit(sample.header().publisher_id().value(), &sample);
            received += 1;
        }
        Ok(received)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unique_robot(tag: &str) -> String {
        format!(
            "test-{tag}-{}-{}",
            std::process::id(),
            crate::platform::os::monotonic_ns()
        )
    }

    #[test]
    fn a_published_pose_arrives_numbered_and_the_newest_wins() {
        let robot = unique_robot("ipc");
        let ports = Ports::new(&robot, "ipc-test").unwrap();
        let mut publisher = ports.publisher::<Pose>().unwrap();
        let subscriber = ports.subscriber::<Pose>().unwrap();
        for x in [1.0, 2.0, 3.0] {
            publisher
                .publish(PoseFrame {
                    x,
                    ..PoseFrame::default()
                })
                .unwrap();
        }
        let mut slot = PoseFrame::default();
        assert_eq!(subscriber.latest(&mut slot).unwrap(), 3);
        assert_eq!((slot.x, slot.header.seq), (3.0, 3));
        assert_eq!(subscriber.latest(&mut slot).unwrap(), 0);
        assert_eq!(slot.x, 3.0);
    }

    #[test]
    fn recorder_buffers_hold_the_documented_stall_at_each_topics_rate() {
        // The numbers the docs (here and in processes::recorder) state.
        let buffers = RecordedTopic::ALL.map(recorder_buffer_of);
        assert_eq!(buffers, [8, 51, 64, 8, 26, 64, 8, 8, 26, 14]);
        for topic in RecordedTopic::ALL {
            let frames_in_a_stall =
                (recorded_rate_hz(topic) * RECORDER_STALL_MS).div_ceil(1_000) as usize + 1;
            assert!(recorder_buffer_of(topic) >= frames_in_a_stall, "{topic}");
        }
    }

    #[test]
    fn the_recorders_subscriber_keeps_its_buffer_of_scans_where_others_keep_eight() {
        let robot = unique_robot("buffers");
        let ports = Ports::new(&robot, "buffer-test").unwrap();
        let recorder = ports.recorder_subscriber::<Scan>().unwrap();
        let runtime = ports.subscriber::<Scan>().unwrap();
        let mut publisher = ports.publisher::<Scan>().unwrap();
        let buffer = recorder_buffer_of(RecordedTopic::Scan) as u64;
        let published = buffer + 5;
        for _ in 0..published {
            publisher.publish(ScanFrame::default()).unwrap();
        }
        let mut recorded = Vec::new();
        recorder
            .drain_with_publisher(|_, scan| recorded.push(scan.header.seq))
            .unwrap();
        // Full: the oldest were dropped, the newest `buffer` kept in order.
        assert_eq!(recorded, (published - buffer + 1..=published).collect::<Vec<_>>());
        let mut slot = ScanFrame::default();
        assert_eq!(runtime.latest(&mut slot).unwrap(), SUBSCRIBER_BUFFER);
        assert_eq!(slot.header.seq, published);
    }

    #[test]
    fn a_second_node_in_another_thread_sees_the_same_topic() {
        let robot = unique_robot("threads");
        let ports = Ports::new(&robot, "main").unwrap();
        let subscriber = ports.subscriber::<CmdVelTopic>().unwrap();
        let robot_clone = robot.clone();
        let (sent, wait_for_sent) = std::sync::mpsc::channel();
        let (read, wait_for_read) = std::sync::mpsc::channel::<()>();
        let peer = std::thread::spawn(move || {
            let ports = Ports::new(&robot_clone, "other").unwrap();
            let mut publisher = ports.publisher::<CmdVelTopic>().unwrap();
            publisher
                .publish(CmdVel {
                    vx: 0.25,
                    ..CmdVel::default()
                })
                .unwrap();
            sent.send(()).unwrap();
            wait_for_read.recv().unwrap();
        });
        wait_for_sent.recv().unwrap();
        let mut slot = CmdVel::default();
        assert_eq!(subscriber.latest(&mut slot).unwrap(), 1);
        read.send(()).unwrap();
        peer.join().unwrap();
        assert_eq!(slot.vx, 0.25);
    }
}
