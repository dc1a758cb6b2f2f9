//! `astron base-driver --ros2 BRIDGE.toml`: the base driver with a ROS 2 base behind it.
//!
//! The same driver as `--sim` ([`crate::processes::base_driver::BaseDriver`]: its own velocity
//! and acceleration limits, commands only from the robot's runtime, the command watchdog), but
//! its wheels are a ROS 2 base's `cmd_vel`, over Zenoh:
//! - a fresh command from the runtime goes out at once (the runtime's latency is the robot's);
//! - every `1 / rates.cmd_vel` s the current command goes out again, so a base that times out
//!   its own commands keeps driving while astron's are fresh;
//! - when astron's commands are stale for `command_timeout` (0.5 s), it sends zero and keeps
//!   sending zero at that rate: a ROS base that holds its last command forever (many do) still
//!   stops, and stays stopped;
//! - the base's `nav_msgs/Odometry` comes back as `base/odom` (rebased stamps, the last applied
//!   command's sequence number and the watchdog's state added), so the runtime notices a dead
//!   base as it notices a dead driver.
//!
//! Zenoh reconnects by itself when its router or peer comes back. While it is gone, the base
//! gets nothing (it stops if it has a command timeout, and holds its last command if it has
//! none — which is why the watchdog's zeros are sent even while nothing is received: they
//! reach the base the moment the link is back), no odometry arrives, and the runtime stops the
//! robot on stale inputs.

use std::time::Duration;

use perception_bridge::ros2::convert;
use perception_bridge::ros2::msg::{
    Header as RosHeader, Odometry as RosOdometry, RosMessage, Twist, TwistStamped,
};
use perception_bridge::wire::CmdVel;

use crate::config::BaseDriverConfig;
use crate::platform::os;
use crate::processes::base_driver::{BaseDriver, CommandState};
use crate::ros2::bridge::BridgeError;
use crate::ros2::clock::{self, Now, Rebased};
use crate::ros2::config::BridgeConfig;
use crate::ros2::keys::{Keys, Qos, RosType};
use crate::ros2::link::{declare_token, InCounts, Inbox, RosPublisher};
use crate::ros2::session;
use crate::transport::{CmdVelTopic, IpcRoot, Odom, PairedPublisher, Ports, Role};

/// How often the driver looks for a new command between heartbeats.
const POLL: Duration = Duration::from_millis(1);

/// What the ROS base back-end did, for its exit line and tests.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct BaseReport {
    /// Twists sent.
    pub sent: u64,
    /// Of them, zeros sent because commands were stale.
    pub stale_zeros: u64,
    /// Odometry messages forwarded.
    pub odometry: u64,
    /// Odometry refused (malformed, another frame, non-finite, stamped ahead).
    pub odometry_refused: u64,
    /// Commands refused by the driver (non-finite, stamped ahead).
    pub commands_rejected: u64,
    /// Commands from publishers other than the runtime.
    pub commands_not_ours: u64,
}

/// Runs the back-end until SIGINT / SIGTERM.
pub fn run(
    driver_config: BaseDriverConfig,
    bridge: &BridgeConfig,
    ipc: &IpcRoot,
) -> Result<BaseReport, BridgeError> {
    driver_config.validate()?;
    let _span = tracing::info_span!("base-driver", robot = %driver_config.robot).entered();
    bridge.validate()?;
    if bridge.topics.cmd_vel.is_empty() {
        return Err(crate::config::InvalidValue::new(
            "topics.cmd_vel",
            "the ROS base back-end needs a cmd_vel topic".to_string(),
        )
        .into());
    }
    os::install_termination_handler();
    // The bridge listens; this process only connects: to the bridge (through which a client
    // such as zenoh-bridge-ros2dds or a test harness is reached) and to whatever the bridge
    // connects to (rmw_zenoh's router).
    let mut zenoh = bridge.zenoh.clone();
    zenoh.connect = bridge
        .zenoh
        .listen
        .iter()
        .chain(&bridge.zenoh.connect)
        .cloned()
        .collect();
    zenoh.listen.clear();
    let session = session::open(&zenoh)?;
    let mut ros = bridge.ros.clone();
    // Its own node in the ROS graph, beside the bridge's.
    ros.node = format!("{}_base", ros.node);
    let mut keys = Keys::new(&ros, session.zid().to_string());
    let _node_token = declare_token(&session, keys.node_token().as_deref())?;
    let twist_type = if bridge.ros.cmd_vel_stamped {
        RosType::of::<TwistStamped>()
    } else {
        RosType::of::<Twist>()
    };
    let mut cmd_vel = RosPublisher::declare(
        &session,
        &mut keys,
        &bridge.topics.cmd_vel,
        twist_type,
        Qos::DEFAULT,
        true,
    )?;
    let inbox = Inbox::<()>::new(64);
    let counts = std::sync::Arc::new(InCounts::default());
    let odom_type = RosType::of::<RosOdometry>();
    let _odom_subscription = if bridge.topics.odom.is_empty() {
        None
    } else {
        let checker = keys.clone();
        let subscription = inbox.subscribe(
            &session,
            keys.subscription_key(&bridge.topics.odom, odom_type),
            (),
            counts.clone(),
            move |key| checker.key_has_type(key, odom_type),
        )?;
        let entity = keys.entity(
            crate::ros2::keys::Direction::Subscribe,
            &bridge.topics.odom,
            odom_type,
            Qos::DEFAULT,
        );
        Some((subscription, declare_token(&session, entity.token.as_deref())?))
    };

    let ports = Ports::for_role(ipc, &driver_config.robot, Role::BaseDriver)?;
    let commands = ports.subscriber::<CmdVelTopic>()?;
    let mut odometry = ports.publisher::<Odom>()?;
    let mut runtime_only = PairedPublisher::new(Role::Runtime.node_name(&driver_config.robot));
    let heartbeat_ns = (1e9 / bridge.rates.cmd_vel) as u64;
    let mut driver = BaseDriver::new(driver_config);
    let mut report = BaseReport::default();
    let mut state = CommandState::NeverCommanded;
    let mut previous = os::monotonic_ns();
    let mut next_heartbeat = previous;
    tracing::info!(
        "ROS 2 base on {} ({}), odometry from {}",
        cmd_vel.key,
        twist_type.name,
        if bridge.topics.odom.is_empty() {
            "nowhere"
        } else {
            &bridge.topics.odom
        }
    );
    while !os::termination_requested() {
        let now = os::monotonic_ns();
        let mut fresh = None;
        commands.drain_paired(&mut runtime_only, |command: &CmdVel| {
            driver.receive(command, now);
            fresh = Some(command.header.stamp_ns);
        })?;
        for news in runtime_only.take_news() {
            tracing::info!("{news}");
        }
        if fresh.is_some() || now >= next_heartbeat {
            let next = driver.step(now, (now - previous) as f64 * 1e-9);
            previous = now;
            if next != state {
                match next {
                    CommandState::Stale => tracing::warn!("commands stale, sending zero velocity"),
                    CommandState::Commanded => tracing::info!("commands fresh, driving"),
                    CommandState::NeverCommanded => {}
                }
                state = next;
            }
            let velocity = driver.velocity();
            let twist = convert::cmd_vel_to_twist(&CmdVel {
                vx: velocity.vx,
                wz: velocity.wz,
                ..CmdVel::default()
            });
            let bytes = if bridge.ros.cmd_vel_stamped {
                // A fresh command carries the runtime's stamp (when it was computed); a
                // heartbeat or a watchdog zero is stamped when sent.
                TwistStamped {
                    header: RosHeader {
                        stamp: clock::to_wall(fresh.unwrap_or(now), Now::read()),
                        frame_id: bridge.frames.base.clone(),
                    },
                    twist,
                }
                .to_cdr()
            } else {
                twist.to_cdr()
            };
            // A congested or absent link drops the put; the next heartbeat sends again.
            if cmd_vel.put(&bytes).is_ok() {
                report.sent += 1;
                report.stale_zeros += u64::from(state == CommandState::Stale);
            }
            if now >= next_heartbeat {
                next_heartbeat = now + heartbeat_ns;
            }
        }
        while let Ok(arrival) = inbox.receiver.try_recv() {
            match odometry_frame(
                &arrival.payload.to_bytes(),
                arrival.received,
                bridge,
                &driver,
                now,
            ) {
                Ok(frame) => {
                    odometry.publish(frame)?;
                    report.odometry += 1;
                }
                Err(message) => {
                    if report.odometry_refused.is_multiple_of(100) {
                        tracing::warn!(
                            "refused odometry ({} so far): {message}",
                            report.odometry_refused + 1
                        );
                    }
                    report.odometry_refused += 1;
                }
            }
        }
        std::thread::sleep(POLL.min(Duration::from_nanos(
            next_heartbeat.saturating_sub(os::monotonic_ns()),
        )));
    }
    report.commands_rejected = driver.rejected();
    report.commands_not_ours = runtime_only.refused();
    tracing::info!(
        "stopping ({} twist(s) sent, {} of them stale zeros; {} odometry forwarded, {} refused; {} command(s) rejected, {} from publishers other than the runtime)",
        report.sent, report.stale_zeros, report.odometry, report.odometry_refused, report.commands_rejected, report.commands_not_ours
    );
    use zenoh::Wait as _;
    let _ = session.close().wait();
    Ok(report)
}

fn odometry_frame(
    bytes: &[u8],
    received: Now,
    bridge: &BridgeConfig,
    driver: &BaseDriver,
    now: u64,
) -> Result<perception_bridge::wire::Odometry, String> {
    let odom = RosOdometry::from_cdr(bytes).map_err(|e| format!("{}: {e}", RosOdometry::TYPE_NAME))?;
    convert::check_frame("odom", &bridge.frames.odom, &odom.header.frame_id).map_err(|e| e.to_string())?;
    convert::check_frame("odom.child_frame_id", &bridge.frames.base, &odom.child_frame_id)
        .map_err(|e| e.to_string())?;
    let stamp = match clock::to_monotonic(&odom.header.stamp, received) {
        Rebased::Past(stamp) | Rebased::Unstamped(stamp) => stamp,
        Rebased::Future => return Err("stamped ahead of this machine's clock".to_string()),
    };
    let mut frame = convert::odometry_to_wire(&odom, stamp).map_err(|e| e.to_string())?;
    let own = driver.odometry(now);
    frame.applied_command_seq = own.applied_command_seq;
    frame.stale_stop = own.stale_stop;
    Ok(frame)
}
