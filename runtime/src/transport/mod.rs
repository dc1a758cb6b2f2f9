//! iceoryx2 wiring: the topics of DESIGN.md §3 as types, one node per thread, and ports that
//! every process opens with the same quality of service (iceoryx2 refuses to open a service
//! whose settings differ from its creator's).
//!
//! - [`Topic`]: a topic's name and wire type, checked at compile time;
//! - [`Ports`]: one iceoryx2 node (ports are not `Send`, so each thread makes its own) that
//!   removes the stale resources of dead nodes when it starts, so a restart after a crash
//!   works;
//! - [`Publisher`] numbers its payloads (`header.seq`); [`Subscriber::latest`] drains the
//!   queue and keeps the newest sample (latest value wins, DESIGN.md §2);
//! - [`IpcRoot`] ([`root`]): the folder and shared-memory prefix of one stack, checked to be
//!   ours, and the explicit iceoryx2 config every node uses (no config file is read);
//! - [`Role`] ([`roles`]): one live process per role and robot ([`Ports::for_role`]);
//! - [`PairedPublisher`] ([`pairing`]): a subscriber that obeys one publisher only (the base
//!   driver takes `cmd_vel` from its runtime alone).

use core::fmt;
use core::marker::PhantomData;

use std::path::PathBuf;

use iceoryx2::identifiers::UniquePublisherId;
use iceoryx2::node::{NodeCreationFailure, NodeView as _};
use iceoryx2::port::publisher::{Publisher as IoxPublisher, PublisherCreateError};
use iceoryx2::port::subscriber::{Subscriber as IoxSubscriber, SubscriberCreateError};
use iceoryx2::prelude::*;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenOrCreateError;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubService;
use perception_bridge::recording::Topic as RecordedTopic;
use perception_bridge::wire::{
    CmdVel, Gaze, Header, HriRequest, HriResult, MapFrame, ObjectsFrame, Odometry, PersonsFrame, PlanPath,
    PoseFrame, RuntimeStatus, ScanFrame, TaskRequest, TaskStatus,
};

/// Accepting samples from one publisher only.
pub mod pairing;
/// One live process per role and robot.
pub mod roles;
/// The stack's iceoryx2 root: our folder, our prefix, our config.
pub mod root;

pub use pairing::{PairedPublisher, PairingNews};
pub use roles::{Role, RoleClaim, RoleHolder, RoleTaken};
pub use root::{IpcRoot, IpcRootError};

/// The publisher a sample came from (iceoryx2's sample header).
pub type PublisherId = UniquePublisherId;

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
    RuntimeStatus,
    TaskRequest,
    TaskStatus,
    MapFrame,
    PlanPath
);

type EventService = iceoryx2::service::port_factory::event::PortFactory<ipc::Service>;

/// The event that says a task request was published (`astron task` notifies it, the runtime's
/// task desk waits on it).
pub const TASK_REQUEST_READY: &str = "task/request_ready";

/// Wakes the listeners of an event.
pub struct Notifier {
    port: iceoryx2::port::notifier::Notifier<ipc::Service>,
    service: String,
}

impl Notifier {
    /// Wakes every listener.
    pub fn notify(&self) -> Result<(), IpcError> {
        self.port.notify().map(drop).map_err(|reason| IpcError::Event {
            service: self.service.clone(),
            reason: format!("{reason:?}"),
        })
    }
}

/// Waits for an event.
pub struct Listener {
    port: iceoryx2::port::listener::Listener<ipc::Service>,
    service: String,
}

impl Listener {
    /// Returns when the event was notified or `timeout` passed, whichever is first.
    pub fn wait(&self, timeout: std::time::Duration) -> Result<(), IpcError> {
        self.port
            .timed_wait(|_| {}, timeout)
            .map(drop)
            .map_err(|reason| IpcError::Event {
                service: self.service.clone(),
                reason: format!("{reason:?}"),
            })
    }
}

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
    /// Tasks for the runtime, and cancellations.
    TaskRequests = TaskRequest => TaskRequest;
    /// What became of each task.
    TaskStatusTopic = TaskStatus => TaskStatus;
    /// Occupancy-grid updates of the static map (history 1).
    MapTopic = Map => MapFrame;
    /// The path the executor follows now (on change and once a second).
    PlanTopic = Plan => PlanPath;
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
/// gaze at the 20 Hz control rate; status and plan up to 10 Hz; persons 5 Hz); topics sent on change or
/// on demand are taken as 5 Hz.
pub const fn recorded_rate_hz(topic: RecordedTopic) -> u32 {
    match topic {
        RecordedTopic::Scan => 40,
        RecordedTopic::Pose | RecordedTopic::Odometry => 50,
        RecordedTopic::CmdVel | RecordedTopic::Gaze => 20,
        // The plan goes out on change (at most once a tick in an approach's re-plans, which
        // come at the 10 Hz planning rate) and once a second: as status.
        RecordedTopic::Status | RecordedTopic::Plan => 10,
        // Task requests come on demand, but a flood must be answered, not dropped: the
        // runtime's task desk holds 1.25 s of 200 requests a second (a quarter second of the
        // 1 000 a second the flood test sends while the desk polls every millisecond).
        RecordedTopic::TaskRequest => 200,
        // A mapping process sends on change and repeats its map about once a second.
        RecordedTopic::Map => 1,
        RecordedTopic::Persons
        | RecordedTopic::TaskStatus
        | RecordedTopic::Objects
        | RecordedTopic::HriRequest
        | RecordedTopic::HriResult => 5,
    }
}

/// Samples the recorder's subscriber of `topic` holds: [`RECORDER_STALL_MS`] at
/// [`recorded_rate_hz`] plus a quarter (a publisher's jitter, the recorder's 2 ms poll), plus
/// one, and never fewer than any subscriber's 8: scan 51, pose and odometry 64, cmd_vel and
/// gaze 26, status and plan 14, task requests 251, the others 8. It is the service's largest
/// subscriber buffer too, and iceoryx2 sizes every publisher's shared memory for 8 subscribers
/// of that size: about
/// 3.5 MiB for a scan publisher (8 KiB samples), well under 100 KiB for pose, odometry,
/// commands and gaze.
pub const fn recorder_buffer_of(topic: RecordedTopic) -> usize {
    if matches!(topic, RecordedTopic::Map) {
        return MAP_BUFFER;
    }
    let samples = (recorded_rate_hz(topic) * RECORDER_STALL_MS * 5 / 4).div_ceil(1_000) as usize + 1;
    if samples > SUBSCRIBER_BUFFER {
        samples
    } else {
        SUBSCRIBER_BUFFER
    }
}
/// Samples a `map` subscriber holds: a map frame is 1 MiB (`MAX_MAP_CELLS`), and iceoryx2
/// gives each publisher a data segment of `max_subscribers · (buffer + borrowed) + history +
/// loaned` samples. With [`MAP_SUBSCRIBERS`] 4, a buffer of 2, two borrowed (a subscriber
/// holds the newest while it receives the next, [`Subscriber::visit_newest`]), history 1 and
/// one loaned sample that is 18 samples, 18 MiB of `/dev/shm` per map publisher (with the
/// other topics' 8 subscribers of 8 it would be 83 MiB). The newest map wins, so the runtime needs
/// one; the recorder, polling every 2 ms, holds two ([`RECORDER_STALL_MS`] at 1 Hz).
pub const MAP_BUFFER: usize = 2;
/// Most subscribers of `map`: the runtime, the recorder, a viewer and one more.
pub const MAP_SUBSCRIBERS: usize = 4;

/// The most samples any subscriber of `topic` may hold (the service's setting).
const fn max_buffer_of(topic: RecordedTopic) -> usize {
    recorder_buffer_of(topic)
}

/// The semantic map and the occupancy-grid map are sent on change only: a late subscriber
/// gets the last one. No other topic keeps history — a restarted executive must not receive
/// the last `hri/request` again, nor a restarted base driver an old `cmd_vel`.
fn history_of(topic: RecordedTopic) -> usize {
    usize::from(matches!(topic, RecordedTopic::Objects | RecordedTopic::Map))
}

/// What failed while setting up or using iceoryx2. Setup failures carry iceoryx2's own error
/// kind, so a caller can tell a full service (too many nodes or ports: retry later, or raise
/// the limits) from settings that differ (processes of different builds share a robot name),
/// and a role another live process holds (stop it, or use another robot name) from both.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum IpcError {
    /// The IPC root was refused (not ours, writable by others, squatted shared memory).
    Root(IpcRootError),
    /// The robot name cannot name files and nodes.
    RobotName(String),
    /// The node name is not a valid iceoryx2 node name.
    NodeName(String),
    /// The node could not be created.
    Node {
        /// The IPC root the node was created under.
        root: PathBuf,
        /// iceoryx2's reason.
        reason: NodeCreationFailure,
    },
    /// Another live process holds this role for this robot (boxed: errors travel through
    /// every port call's `Result`).
    RoleTaken(Box<RoleTaken>),
    /// A role's lock file could not be opened or locked.
    RoleLock {
        /// The lock file.
        path: PathBuf,
        /// The operating system's reason.
        reason: String,
    },
    /// A service name was not valid.
    ServiceName(String),
    /// The service could not be opened or created (settings differ, too many nodes).
    Service {
        /// The service.
        service: String,
        /// iceoryx2's reason.
        reason: PublishSubscribeOpenOrCreateError,
    },
    /// An event service, its notifier or listener failed (iceoryx2's reason, as text).
    Event {
        /// The service.
        service: String,
        /// iceoryx2's reason.
        reason: String,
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
            IpcError::Root(error) => write!(f, "{error}"),
            IpcError::RobotName(name) => write!(
                f,
                "robot name {name:?}: use 1 to 64 letters, digits, '.', '_' or '-', not starting with '.'"
            ),
            IpcError::NodeName(name) => write!(f, "{name:?} is not a valid iceoryx2 node name"),
            IpcError::Node { root, reason } => {
                write!(
                    f,
                    "creating the iceoryx2 node under {}: {reason:?}",
                    root.display()
                )?;
                if matches!(
                    reason,
                    NodeCreationFailure::InsufficientPermissions | NodeCreationFailure::InternalError
                ) {
                    write!(f, "; {}", describe_access(root))?;
                }
                Ok(())
            }
            IpcError::RoleTaken(taken) => {
                let RoleTaken {
                    robot,
                    role,
                    root,
                    holder,
                } = taken.as_ref();
                write!(
                    f,
                    "robot {robot:?} already has a live {role}: {holder}, under {}. One robot, one stack: \
                 stop that process first, or give this stack another robot name",
                    root.display()
                )
            }
            IpcError::RoleLock { path, reason } => {
                write!(f, "locking {}: {reason}", path.display())
            }
            IpcError::ServiceName(name) => write!(f, "{name:?} is not a valid iceoryx2 service name"),
            IpcError::Service { service, reason } => write!(f, "opening service {service}: {reason:?}"),
            IpcError::Event { service, reason } => write!(f, "event service {service}: {reason}"),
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

impl From<IpcRootError> for IpcError {
    fn from(error: IpcRootError) -> Self {
        IpcError::Root(error)
    }
}

/// Who owns `root` and its folders for nodes and services, against who we are: what a failed
/// node creation usually comes down to (iceoryx2 itself only says `InternalError`).
fn describe_access(root: &std::path::Path) -> String {
    use std::os::unix::fs::MetadataExt as _;
    let user = crate::platform::os::effective_uid();
    for folder in [root.to_owned(), root.join("nodes"), root.join("services")] {
        if let Ok(metadata) = std::fs::symlink_metadata(&folder) {
            if metadata.uid() != user || metadata.mode() & 0o200 == 0 {
                return format!(
                    "{} belongs to uid {} (mode {:04o}) and this process runs as uid {user}: run as its \
                     owner, or use a root of your own with --ipc-root DIR",
                    folder.display(),
                    metadata.uid(),
                    metadata.mode() & 0o7777
                );
            }
        }
    }
    format!(
        "{} and its nodes/ and services/ folders belong to this user (uid {user}); is /dev/shm full \
         or not writable?",
        root.display()
    )
}

/// `astron/<robot>/<topic>`.
pub fn service_name(robot: &str, topic: &str) -> String {
    format!("astron/{robot}/{topic}")
}

/// The process behind a port: its node's name, pid and executable.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PortOwner {
    /// The node's name.
    pub node: String,
    /// The node's process.
    pub pid: u32,
    /// The process's executable.
    pub executable: String,
}

impl fmt::Display for PortOwner {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "node {} (pid {}, {})", self.node, self.pid, self.executable)
    }
}

/// A topic that live publishers already feed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicInUse {
    /// The service, `astron/<robot>/<topic>`.
    pub service: String,
    /// Who publishes on it (`None`: a publisher whose node could not be identified).
    pub publishers: Vec<Option<PortOwner>>,
}

impl fmt::Display for TopicInUse {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} is published by ", self.service)?;
        for (index, owner) in self.publishers.iter().enumerate() {
            if index > 0 {
                f.write_str(", ")?;
            }
            match owner {
                Some(owner) => write!(f, "{owner}")?,
                None => f.write_str("an unidentified node")?,
            }
        }
        Ok(())
    }
}

type Service<T> = PubSubService<ipc::Service, <T as Topic>::Payload, ()>;

/// The live node of `node_id` among the nodes of `service`.
fn owner_of_node<T: Topic>(
    service: &Service<T>,
    node_id: &iceoryx2::identifiers::UniqueNodeId,
) -> Option<PortOwner> {
    let mut owner = None;
    let _ = service.nodes(|state| {
        if let NodeState::Alive(view) = &state {
            if view.id() == node_id {
                owner = view.details().as_ref().map(|details| PortOwner {
                    node: details.name().as_str().to_string(),
                    pid: details.process_id().value() as u32,
                    executable: details.executable().to_string(),
                });
                return CallbackProgression::Stop;
            }
        }
        CallbackProgression::Continue
    });
    owner
}

/// One iceoryx2 node and the robot prefix its ports use; for a role's process, the held role.
pub struct Ports {
    node: Node<ipc::Service>,
    robot: String,
    dead_nodes_cleaned: u64,
    claim: Option<RoleClaim>,
}

impl fmt::Debug for Ports {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Ports")
            .field("robot", &self.robot)
            .field("role", &self.claim.as_ref().map(RoleClaim::role))
            .finish_non_exhaustive()
    }
}

impl Ports {
    /// A node named `name` for the robot `robot` under `root`, holding no role (tools, tests,
    /// observers); first removes what dead nodes left in shared memory (a process killed with
    /// SIGKILL cannot clean up after itself).
    ///
    /// Signal handling stays with the process ([`crate::platform::os::install_termination_handler`]).
    pub fn new(root: &IpcRoot, robot: &str, name: &str) -> Result<Self, IpcError> {
        roles::check_robot_name(robot)?;
        let node_name: NodeName = name
            .try_into()
            .map_err(|_| IpcError::NodeName(name.to_string()))?;
        // iceoryx2 removes dead nodes' resources when a node is created; count them first so
        // the process can say that it did.
        let mut dead = 0u64;
        let _ = Node::<ipc::Service>::list(root.config(), |state| {
            dead += u64::from(matches!(state, NodeState::Dead(_)));
            CallbackProgression::Continue
        });
        let node = NodeBuilder::new()
            .name(&node_name)
            .config(root.config())
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|reason| IpcError::Node {
                root: root.path().to_owned(),
                reason,
            })?;
        root.tighten_shared_memory();
        // And again explicitly, should the config have that switched off.
        let cleanup = node.try_cleanup_dead_nodes();
        Ok(Self {
            node,
            robot: robot.to_string(),
            dead_nodes_cleaned: dead.max(cleanup.cleanups),
            claim: None,
        })
    }

    /// The ports of the process that holds `role` for `robot`: takes the role (refused with
    /// [`IpcError::RoleTaken`] while another live process holds it), then creates the node
    /// [`Role::node_name`]. The role is held until these ports are dropped or the process ends.
    pub fn for_role(root: &IpcRoot, robot: &str, role: Role) -> Result<Self, IpcError> {
        let claim = roles::claim(root, robot, role)?;
        let mut ports = Self::new(root, robot, &role.node_name(robot))?;
        ports.claim = Some(claim);
        Ok(ports)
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

    /// The event `name` below the robot's prefix (`task/request_ready`): a publisher that wants
    /// its subscriber woken at once notifies it after publishing.
    fn event(&self, name: &str) -> Result<EventService, IpcError> {
        let service = service_name(&self.robot, name);
        let service_name: ServiceName = service
            .as_str()
            .try_into()
            .map_err(|_| IpcError::ServiceName(service.clone()))?;
        self.node
            .service_builder(&service_name)
            .event()
            .open_or_create()
            .map_err(|reason| IpcError::Event {
                service,
                reason: format!("{reason:?}"),
            })
    }

    /// A notifier of the event `name` ([`Ports::listener`] wakes on it).
    pub fn notifier(&self, name: &str) -> Result<Notifier, IpcError> {
        let port = self
            .event(name)?
            .notifier_builder()
            .create()
            .map_err(|reason| IpcError::Event {
                service: service_name(&self.robot, name),
                reason: format!("{reason:?}"),
            })?;
        Ok(Notifier {
            port,
            service: service_name(&self.robot, name),
        })
    }

    /// A listener of the event `name`.
    pub fn listener(&self, name: &str) -> Result<Listener, IpcError> {
        let port = self
            .event(name)?
            .listener_builder()
            .create()
            .map_err(|reason| IpcError::Event {
                service: service_name(&self.robot, name),
                reason: format!("{reason:?}"),
            })?;
        Ok(Listener {
            port,
            service: service_name(&self.robot, name),
        })
    }

    fn service<T: Topic>(&self) -> Result<Service<T>, IpcError> {
        let service = service_name(&self.robot, T::NAME);
        let name: ServiceName = service
            .as_str()
            .try_into()
            .map_err(|_| IpcError::ServiceName(service.clone()))?;
        let subscribers = match T::RECORDED {
            // 1 MiB samples: every sample counted (see MAP_BUFFER).
            RecordedTopic::Map => MAP_SUBSCRIBERS,
            _ => MAX_SUBSCRIBERS,
        };
        self.node
            .service_builder(&name)
            .publish_subscribe::<T::Payload>()
            .max_publishers(MAX_PUBLISHERS)
            .max_subscribers(subscribers)
            .max_nodes(MAX_NODES)
            .history_size(history_of(T::RECORDED))
            .subscriber_max_buffer_size(max_buffer_of(T::RECORDED))
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(|reason| IpcError::Service { service, reason })
    }

    /// The live publishers on topic `T` (dead nodes' ports were removed when this node was
    /// created); `None` when there are none.
    pub fn topic_in_use<T: Topic>(&self) -> Result<Option<TopicInUse>, IpcError> {
        let service = self.service::<T>()?;
        let mut nodes = Vec::new();
        service.dynamic_config().list_publishers(|details| {
            nodes.push(details.node_id);
            CallbackProgression::Continue
        });
        if nodes.is_empty() {
            return Ok(None);
        }
        Ok(Some(TopicInUse {
            service: service_name(&self.robot, T::NAME),
            publishers: nodes
                .iter()
                .map(|node| owner_of_node::<T>(&service, node))
                .collect(),
        }))
    }

    /// A publisher on topic `T`.
    pub fn publisher<T: Topic>(&self) -> Result<Publisher<T>, IpcError> {
        let loaned = if T::RECORDED == RecordedTopic::Map { 1 } else { 2 };
        let port = self
            .service::<T>()?
            .publisher_builder()
            .max_loaned_samples(loaned)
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
        let service = self.service::<T>()?;
        let port = service
            .subscriber_builder()
            .buffer_size(buffer.min(max_buffer_of(T::RECORDED)))
            .create()
            .map_err(|reason| IpcError::Subscriber {
                service: service_name(&self.robot, T::NAME),
                reason,
            })?;
        Ok(Subscriber {
            port,
            service,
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

    /// Sends a copy of `payload` with the next sequence number, copied straight from `payload`
    /// into the loaned sample: for the 1 MiB map frame, which [`Publisher::publish`] would
    /// move through the stack. Returns the sequence number used.
    #[allow(unsafe_code)]
    pub fn publish_from(&mut self, payload: &T::Payload) -> Result<u64, IpcError> {
        self.seq += 1;
        let mut sample = self.port.loan_uninit().map_err(|_| IpcError::Send(T::NAME))?;
        let slot = sample.payload_mut().as_mut_ptr();
        // SAFETY: `slot` points to the loaned sample's payload, valid for writes of one
        // `T::Payload` and not overlapping `payload` (a caller's value, not shared memory we
        // loaned); the payload is `Copy` (plain data, `ZeroCopySend`), so a byte copy is a
        // valid value, and the header is then set through the initialised value.
        let sample = unsafe {
            core::ptr::copy_nonoverlapping(payload, slot, 1);
            (*slot).header_mut().seq = self.seq;
            sample.assume_init()
        };
        sample.send().map_err(|_| IpcError::Send(T::NAME))?;
        Ok(self.seq)
    }

    /// [`Publisher::publish_verbatim`] without moving `payload` through the stack (see
    /// [`Publisher::publish_from`]).
    #[allow(unsafe_code)]
    pub fn publish_verbatim_from(&mut self, payload: &T::Payload) -> Result<(), IpcError> {
        let mut sample = self.port.loan_uninit().map_err(|_| IpcError::Send(T::NAME))?;
        let slot = sample.payload_mut().as_mut_ptr();
        // SAFETY: as in `publish_from`.
        let sample = unsafe {
            core::ptr::copy_nonoverlapping(payload, slot, 1);
            sample.assume_init()
        };
        sample.send().map_err(|_| IpcError::Send(T::NAME))?;
        Ok(())
    }

    /// This publisher's id, as its samples' headers carry it.
    pub fn id(&self) -> PublisherId {
        self.port.id()
    }
}

/// A subscriber.
pub struct Subscriber<T: Topic> {
    port: IoxSubscriber<ipc::Service, T::Payload, ()>,
    service: Service<T>,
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

    /// Drains the queue and calls `visit` on the newest sample only, in place in shared memory
    /// (the map frame is never copied); returns how many samples were waiting.
    pub fn visit_newest(&self, visit: impl FnOnce(&T::Payload)) -> Result<usize, IpcError> {
        let mut newest = None;
        let mut received = 0;
        while let Some(sample) = self.port.receive().map_err(|_| IpcError::Receive(T::NAME))? {
            // The older sample goes back to the publisher here.
            newest = Some(sample);
            received += 1;
        }
        if let Some(sample) = newest {
            visit(&sample);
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

    /// Calls `visit` on every waiting sample from the publisher `gate` is paired with, and
    /// counts the others in `gate`; returns how many samples were waiting. Allocates only when
    /// a publisher not seen before shows up (to look up its node).
    pub fn drain_paired(
        &self,
        gate: &mut PairedPublisher,
        mut visit: impl FnMut(&T::Payload),
    ) -> Result<usize, IpcError> {
        let mut received = 0;
        while let Some(sample) = self.port.receive().map_err(|_| IpcError::Receive(T::NAME))? {
            let origin = sample.header().publisher_id();
            let accepted = gate.judge(origin, |id| self.publisher_owner(id), |id| self.is_connected(id));
            if accepted {
                visit(&sample);
            }
            received += 1;
        }
        Ok(received)
    }

    /// The live node behind publisher `id` of this topic, if it is still connected.
    fn publisher_owner(&self, id: PublisherId) -> Option<PortOwner> {
        let mut node = None;
        self.service.dynamic_config().list_publishers(|details| {
            if details.publisher_id == id {
                node = Some(details.node_id);
                return CallbackProgression::Stop;
            }
            CallbackProgression::Continue
        });
        owner_of_node::<T>(&self.service, &node?)
    }

    /// Whether publisher `id` is still connected to this topic and its node alive (a killed
    /// node's ports stay listed until the next node to start cleans them up).
    fn is_connected(&self, id: PublisherId) -> bool {
        self.publisher_owner(id).is_some()
    }
}

/// Something done with each topic's subscriber in turn ([`EveryTopic::visit`]): a generic
/// method, because the fourteen subscribers have fourteen payload types.
pub trait TopicVisitor {
    /// Called once per topic, in [`RecordedTopic::ALL`] order.
    fn visit<T: Topic>(&mut self, subscriber: &Subscriber<T>)
    where
        T::Payload: perception_bridge::recording::WireMessage + Copy;
}

/// A subscriber on every topic of DESIGN.md §3: what the recorder records and the Foxglove
/// live view shows.
pub struct EveryTopic {
    persons: Subscriber<Persons>,
    scan: Subscriber<Scan>,
    pose: Subscriber<Pose>,
    objects: Subscriber<Objects>,
    commands: Subscriber<CmdVelTopic>,
    odom: Subscriber<Odom>,
    requests: Subscriber<HriRequests>,
    results: Subscriber<HriResults>,
    gaze: Subscriber<GazeTopic>,
    status: Subscriber<Status>,
    task_requests: Subscriber<TaskRequests>,
    task_status: Subscriber<TaskStatusTopic>,
    map: Subscriber<MapTopic>,
    plan: Subscriber<PlanTopic>,
}

impl EveryTopic {
    /// Subscribers with the recorder's buffers ([`Ports::recorder_subscriber`]: a stall of
    /// [`RECORDER_STALL_MS`] loses nothing) when `recorder`, else the usual ones.
    pub fn new(ports: &Ports, recorder: bool) -> Result<Self, IpcError> {
        fn one<T: Topic>(ports: &Ports, recorder: bool) -> Result<Subscriber<T>, IpcError> {
            if recorder {
                ports.recorder_subscriber()
            } else {
                ports.subscriber()
            }
        }
        Ok(Self {
            persons: one(ports, recorder)?,
            scan: one(ports, recorder)?,
            pose: one(ports, recorder)?,
            objects: one(ports, recorder)?,
            commands: one(ports, recorder)?,
            odom: one(ports, recorder)?,
            requests: one(ports, recorder)?,
            results: one(ports, recorder)?,
            gaze: one(ports, recorder)?,
            status: one(ports, recorder)?,
            task_requests: one(ports, recorder)?,
            task_status: one(ports, recorder)?,
            map: one(ports, recorder)?,
            plan: one(ports, recorder)?,
        })
    }

    /// Calls `visitor` with each topic's subscriber, topic by topic.
    pub fn visit(&self, visitor: &mut impl TopicVisitor) {
        visitor.visit(&self.persons);
        visitor.visit(&self.scan);
        visitor.visit(&self.pose);
        visitor.visit(&self.objects);
        visitor.visit(&self.commands);
        visitor.visit(&self.odom);
        visitor.visit(&self.requests);
        visitor.visit(&self.results);
        visitor.visit(&self.gaze);
        visitor.visit(&self.status);
        visitor.visit(&self.task_requests);
        visitor.visit(&self.task_status);
        visitor.visit(&self.map);
        visitor.visit(&self.plan);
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

    fn root() -> IpcRoot {
        IpcRoot::resolve(None).unwrap()
    }

    #[test]
    fn a_published_pose_arrives_numbered_and_the_newest_wins() {
        let robot = unique_robot("ipc");
        let ports = Ports::new(&root(), &robot, "ipc-test").unwrap();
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
        assert_eq!(buffers, [8, 51, 64, 8, 26, 64, 8, 8, 26, 14, 251, 8, 2, 14]);
        for topic in RecordedTopic::ALL {
            let frames_in_a_stall =
                (recorded_rate_hz(topic) * RECORDER_STALL_MS).div_ceil(1_000) as usize + 1;
            assert!(recorder_buffer_of(topic) >= frames_in_a_stall, "{topic}");
        }
    }

    #[test]
    fn the_recorders_subscriber_keeps_its_buffer_of_scans_where_others_keep_eight() {
        let robot = unique_robot("buffers");
        let ports = Ports::new(&root(), &robot, "buffer-test").unwrap();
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
        let ports = Ports::new(&root(), &robot, "main").unwrap();
        let subscriber = ports.subscriber::<CmdVelTopic>().unwrap();
        let robot_clone = robot.clone();
        let (sent, wait_for_sent) = std::sync::mpsc::channel();
        let (read, wait_for_read) = std::sync::mpsc::channel::<()>();
        let peer = std::thread::spawn(move || {
            let ports = Ports::new(&root(), &robot_clone, "other").unwrap();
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

    #[test]
    fn a_paired_subscriber_takes_only_the_runtime_s_samples() {
        let root = root();
        let robot = unique_robot("paired");
        let driver = Ports::new(&root, &robot, "driver").unwrap();
        let commands = driver.subscriber::<CmdVelTopic>().unwrap();
        let tool = Ports::new(&root, &robot, "tool").unwrap();
        let mut foreign = tool.publisher::<CmdVelTopic>().unwrap();
        let runtime = Ports::for_role(&root, &robot, Role::Runtime).unwrap();
        let mut own = runtime.publisher::<CmdVelTopic>().unwrap();
        let command = |vx| CmdVel {
            vx,
            ..CmdVel::default()
        };
        foreign.publish(command(9.0)).unwrap();
        own.publish(command(0.1)).unwrap();
        foreign.publish(command(9.0)).unwrap();
        own.publish(command(0.2)).unwrap();
        let mut gate = PairedPublisher::new(Role::Runtime.node_name(&robot));
        let mut obeyed = Vec::new();
        assert_eq!(
            commands.drain_paired(&mut gate, |c| obeyed.push(c.vx)).unwrap(),
            4
        );
        assert_eq!(obeyed, [0.1, 0.2]);
        assert_eq!(gate.refused(), 2);
        let news: Vec<_> = gate.take_news().map(|news| news.to_string()).collect();
        assert_eq!(news.len(), 2, "{news:?}");
        assert!(news[0].contains("node tool"), "{news:?}");
        assert!(news[1].contains(&Role::Runtime.node_name(&robot)), "{news:?}");
        assert!(
            news[1].contains(&format!("pid {}", std::process::id())),
            "{news:?}"
        );
    }

    #[test]
    fn live_publishers_of_a_topic_are_named() {
        let root = root();
        let robot = unique_robot("inuse");
        let observer = Ports::new(&root, &robot, "observer").unwrap();
        assert_eq!(observer.topic_in_use::<Scan>().unwrap(), None);
        let sensor = Ports::for_role(&root, &robot, Role::SimWorld).unwrap();
        let publisher = sensor.publisher::<Scan>().unwrap();
        let in_use = observer.topic_in_use::<Scan>().unwrap().unwrap();
        assert_eq!(in_use.service, service_name(&robot, Scan::NAME));
        let owner = in_use.publishers[0].as_ref().unwrap();
        assert_eq!(owner.node, Role::SimWorld.node_name(&robot));
        assert_eq!(owner.pid, std::process::id());
        drop(publisher);
        assert_eq!(observer.topic_in_use::<Scan>().unwrap(), None);
    }

    #[test]
    fn a_node_leaves_no_shared_memory_that_others_may_touch() {
        use std::os::unix::fs::MetadataExt as _;
        let dir = std::env::temp_dir().join(format!("astron-shm-mode-{}", unique_robot("m")));
        let root = IpcRoot::open(&dir).unwrap();
        let ports = Ports::new(&root, "shm-mode", "probe").unwrap();
        let publisher = ports.publisher::<Pose>().unwrap();
        let ours: Vec<_> = std::fs::read_dir("/dev/shm")
            .unwrap()
            .flatten()
            .filter(|entry| {
                entry
                    .file_name()
                    .to_string_lossy()
                    .starts_with(root.shared_memory_prefix())
            })
            .map(|entry| (entry.file_name(), entry.metadata().unwrap().mode() & 0o777))
            .collect();
        assert!(ours.len() >= 2, "{ours:?}");
        assert!(ours.iter().all(|(_, mode)| mode & 0o077 == 0), "{ours:?}");
        drop((publisher, ports));
        // iceoryx2 keeps the node counter for good; this root is the test's own.
        for (name, _) in ours {
            let _ = std::fs::remove_file(std::path::Path::new("/dev/shm").join(name));
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_role_is_held_as_long_as_its_ports() {
        let root = root();
        let robot = unique_robot("role");
        let first = Ports::for_role(&root, &robot, Role::BaseDriver).unwrap();
        let error = Ports::for_role(&root, &robot, Role::BaseDriver).unwrap_err();
        let message = error.to_string();
        assert!(
            message.contains(&format!(
                "robot {robot:?} already has a live base-driver: pid {}",
                std::process::id()
            )) && message.contains(&format!("node astron/{robot}/base-driver")),
            "{message}"
        );
        drop(first);
        Ports::for_role(&root, &robot, Role::BaseDriver).unwrap();
    }
}
