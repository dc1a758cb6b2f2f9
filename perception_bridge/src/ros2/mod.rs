//! ROS 2 messages in CDR and their conversion to astron's wire types: what the ROS 2 bridge
//! (issue 15) sends and receives over Zenoh, and what a ROS 2 bag replay reads. No transport
//! here: bytes in, bytes out.
//!
//! - [`cdr`]: [`CdrWriter`](cdr::CdrWriter) and [`CdrReader`](cdr::CdrReader) for classic CDR
//!   (XCDR1) with the 4-byte encapsulation header, as ROS 2 sends it: `00 01 00 00`
//!   (little-endian) out; little- or big-endian in. Each primitive is aligned to its own size
//!   (8 for 64-bit ones) counted from the byte after the header; strings are a `u32` length
//!   that counts the NUL, the bytes and the NUL; sequences a `u32` count and the elements;
//!   fixed arrays (a covariance's 36) just the elements. The layout is checked byte for byte
//!   against rosbags' serializer (`tests/ros2_interop.rs`).
//! - [`msg`]: the messages as plain structs with ROS's field names, each with its type name,
//!   DDS type name (what rmw_zenoh puts in keys) and REP-2011 type hash (Jazzy):
//!
//!   | package | messages ([`RosMessage`](msg::RosMessage) in bold) |
//!   |---|---|
//!   | builtin_interfaces | `Time` |
//!   | std_msgs | `Header`, **`String`** ([`StringMsg`](msg::StringMsg)) |
//!   | geometry_msgs | `Vector3`, `Point`, `Quaternion`, `Pose`, `PoseWithCovariance`, **`Twist`**, `TwistWithCovariance`, **`PoseStamped`**, **`PoseWithCovarianceStamped`**, **`TwistStamped`**, `Transform`, `TransformStamped` |
//!   | sensor_msgs | **`LaserScan`** |
//!   | nav_msgs | **`Odometry`**, `MapMetaData`, **`OccupancyGrid`**, **`Path`** |
//!   | tf2_msgs | **`TFMessage`** |
//!   | astron_msgs | `Person`, **`Persons`** (below) |
//!
//! - [`convert`]: ROS ⇄ wire. ROS → wire takes the stamp from the caller (monotonic
//!   nanoseconds; the bridge rebases header stamps), converts in place where the wire type is
//!   large ([`ScanFrame`](crate::wire::ScanFrame) 8 KiB, [`MapFrame`](crate::wire::MapFrame)
//!   1 MiB), checks and ends with the wire type's `validated()`; a message that would not
//!   pass is a typed [`ConvertError`](convert::ConvertError) naming the field.
//!
//! # Units and frames
//!
//! Both sides use SI units and REP-103 axes (x forward, y left, z up, angles counter-clockwise),
//! so numbers move unchanged; only representations change:
//!
//! - orientations: ROS quaternions ⇄ astron yaw ([`convert::yaw_of`] normalises and refuses a
//!   zero or non-finite quaternion; roll and pitch are dropped);
//! - velocities: `Twist.linear.x` ⇄ `vx`, `Twist.angular.z` ⇄ `wz`, body frame;
//! - laser ranges, REP-117 → astron: `NaN` (no measurement) → `+∞` (no return), `+∞` stays,
//!   `−∞` (too close) and negative values → 0, a reading below `range_min` that the wire's
//!   blind-scan check and the controllers skip (never `+∞`, which would read "too close" as
//!   "free"); a clockwise scan (negative increment) is reversed into counter-clockwise beams;
//! - stamps: `builtin_interfaces/Time` is wall-clock (or the bag's) time, astron's stamps are
//!   monotonic: the caller converts ([`msg::Time::from_nanos`], [`msg::Time::to_nanos`]);
//! - frames: `header.frame_id` is compared with the configured frame name by
//!   [`convert::check_frame`] (`/laser` equals `laser`); nothing is transformed here.
//!
//! # People: `astron_msgs/msg/Persons`
//!
//! ROS4HRI (REP-155) publishes a body's 3-D joints only as TF frames (`body_<id>/…`), one
//! transform per joint, with no confidences and a skeleton model of its own; astron's
//! `perception/persons` is one frame of BODY_25 joints in the map frame with a confidence per
//! joint. That does not map faithfully, so the bridge speaks an astron message that mirrors
//! [`PersonsFrame`](crate::wire::PersonsFrame) field for field. Its definitions (also
//! [`msg::PERSONS_MSG_DEFINITION`] and [`msg::PERSON_MSG_DEFINITION`], hashes
//! [`msg::PERSON_TYPE_HASH`] and `Persons::TYPE_HASH`, computed by rosbags):
//!
//! ```text
//! # astron_msgs/msg/Persons
//! std_msgs/Header header          # stamp of the camera frame; frame_id: the map frame
//! astron_msgs/Person[] persons    # more than 16 are refused
//!
//! # astron_msgs/msg/Person
//! string id                       # the recogniser's id (decimal from astron; any string in)
//! float64[75] joints              # x, y, z of the 25 BODY_25 joints, metres, header frame
//! float32[25] confidence          # per joint, [0, 1]; 0: not detected
//! ```
//!
//! To use it from ROS 2, put the two `.msg` texts in a package `astron_msgs` (or register them
//! with rosbags: `get_types_from_msg(text, 'astron_msgs/msg/Person')`).
//!
//! ```
//! use perception_bridge::ros2::convert::scan_to_wire;
//! use perception_bridge::ros2::msg::{LaserScan, RosMessage};
//! use perception_bridge::wire::ScanFrame;
//!
//! let scan = LaserScan {
//!     angle_min: -0.5,
//!     angle_max: 0.5,
//!     angle_increment: 0.5,
//!     range_min: 0.1,
//!     range_max: 10.0,
//!     ranges: vec![1.0, f32::NAN, 2.0],
//!     ..LaserScan::default()
//! };
//! let bytes = scan.to_cdr();
//! let received = LaserScan::from_cdr(&bytes).unwrap();
//! let mut frame = ScanFrame::default();
//! scan_to_wire(&received, 1_000, &mut frame).unwrap();
//! assert_eq!(frame.validated().unwrap(), &[1.0, f32::INFINITY, 2.0]);
//! ```

/// Classic CDR (XCDR1) writer and reader.
pub mod cdr;
/// ROS 2 ⇄ wire conversions.
pub mod convert;
/// ROS 2 message structs and their encoding.
pub mod msg;
