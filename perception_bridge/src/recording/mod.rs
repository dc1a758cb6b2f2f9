//! Recording files: every topic of DESIGN.md §3 written to and read from MCAP (DESIGN.md §4).
//!
//! This part holds the payload layer: the registry of topics ([`Topic`]: channel topic name,
//! versioned schema name) and the compact postcard encoding of every wire type
//! ([`WireMessage`]): only the used entries of the fixed arrays, no padding, validated on the
//! way in and on the way out. Decoding never panics.
//!
//! ```
//! use perception_bridge::recording::{Payload, Topic, WireMessage};
//! use perception_bridge::wire::{Header, PoseFrame};
//!
//! let pose = PoseFrame { header: Header { stamp_ns: 100, seq: 1 }, x: 1.0, y: 2.0, yaw: 0.5 };
//! let mut bytes = Vec::new();
//! pose.encode(&mut bytes)?;
//! assert_eq!(bytes.len(), 2 + 3 * 8); // two one-byte varints, three doubles
//! assert_eq!(Topic::Pose.decode(&bytes)?, Payload::Pose(pose));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod codec;
mod schema;
mod topic;

pub use codec::{DecodeError, EncodeError, Payload, WireMessage};
pub use topic::Topic;

/// The postcard schema text (a recording's schema data) of `topic`.
pub fn postcard_schema(topic: Topic) -> String {
    schema::postcard_schema(topic)
}

/// The JSON schema (an export's schema data) of `topic`.
pub fn json_schema(topic: Topic) -> serde_json::Value {
    schema::json_schema(topic)
}
