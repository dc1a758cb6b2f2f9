//! ROS 2 over Zenoh: the bridge process (`astron bridge`), the ROS 2 base back-end
//! (`astron base-driver --ros2`) and fleet access (`astron task --zenoh`).
//!
//! Zenoh lives in this room only: the control loop, the planner and the controllers never see
//! it, and the processes here talk to the runtime through iceoryx2 like every other process.
//! The messages themselves (CDR, and their conversion to astron's wire types) are
//! `perception_bridge::ros2`'s, shared with ROS 2 bag replay.

/// `astron base-driver --ros2`: the watchdog in front of a ROS 2 base.
pub mod base;
/// `astron bridge`: ROS 2 topics ↔ astron's iceoryx2 topics.
pub mod bridge;
/// Wall-clock stamps ↔ monotonic stamps.
pub mod clock;
/// The bridge's TOML file.
pub mod config;
/// `astron task --zenoh`: the task client from another machine.
pub mod fleet;
/// ROS 2 topic names as Zenoh keys (zenoh-bridge-ros2dds and rmw_zenoh conventions).
pub mod keys;
/// ROS publishers with rmw_zenoh's attachments, and the inbox Zenoh's callbacks fill.
pub mod link;
/// Opening a Zenoh session.
pub mod session;
