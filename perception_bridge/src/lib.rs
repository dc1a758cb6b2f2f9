//! Wire types that cross process boundaries (iceoryx2 payloads), person tracking with
//! recognition reliability, and recording / replay files.
//!
//! Every type that crosses a process boundary lives here so every process agrees on its name:
//! [`wire`] holds the iceoryx2 payloads of every topic (DESIGN.md §3), fixed-size and
//! `#[repr(C)]`, each read only through a `validated()` that rejects non-finite and
//! out-of-range numbers; [`convert`] turns them into planner types and back; [`ros2`] holds
//! the ROS 2 messages (CDR) that the ROS 2 bridge exchanges and their conversions to the wire
//! types.
//!
//! [`tracking`] turns per-frame body-joint observations into tracked people with a recognition
//! reliability (eq. 4.1, 4.2) for the multimodal potential field:
//!
//! ```
//! use perception_bridge::tracking::{Joint, PersonObservation, PersonTracker, TrackerParams, JOINT_COUNT};
//! use planner::geometry::{Point, Pose, Shape};
//!
//! let joint = Joint { position_map: [2.0, 1.0, 1.0], confidence: 0.9 };
//! let observation = PersonObservation { stamp_ns: 0, joints: [joint; JOINT_COUNT] };
//! let table = (Shape::Rect { length: 1.2, width: 0.6 }, Pose::new(2.0, 1.8, 0.0));
//! let mut tracker = PersonTracker::new(TrackerParams::default(), &[table]);
//! let id = tracker.observe(&observation, &Point::new(0.0, 1.0)).unwrap();
//! let track = tracker.track(id).unwrap();
//! assert!((track.held_reliability - 0.9 / (1.0 + 0.285 * 4.0)).abs() < 1e-12);
//! // 0.5 s later, unseen: r = sqrt(r0² − 0.8 · 0.5) (eq. 4.2), or 0 and dropped.
//! assert!(track.reliability_at(500_000_000) < track.held_reliability);
//! ```

/// Conversions between wire types and planner types.
pub mod convert;
/// The `map` topic's frames ⇄ the planner's occupancy grid.
pub mod map;
/// Iceoryx2 payloads of every topic.
pub mod wire;

/// ROS 2 messages in CDR and their conversion to and from the wire types (the ROS 2 bridge,
/// bag replay).
pub mod ros2;

/// Person tracking: recognition reliability, position filter, orientation, decay.
pub mod tracking;

/// Recording files: every topic to and from MCAP (postcard payloads), checked reading with
/// salvage of damaged files, JSON export.
pub mod recording;
