//! ROS 2 topics as Zenoh keys, in the two conventions a ROS 2 system on Zenoh uses.
//!
//! **`zenoh-bridge-ros2dds`** (`KeyStyle::Ros2dds`): the ROS topic `/scan` is the key `scan`;
//! a namespace prefixes it (`tb3/scan`). The key carries no type: both sides must agree on it,
//! and a payload of another type fails to decode (and is counted).
//!
//! **rmw_zenoh** (`KeyStyle::RmwZenoh`), as its source has it (`liveliness_utils.cpp`,
//! `TopicInfo`; the design document lags behind the code):
//! - data: `<domain>/<topic without the leading slash>/<DDS type name>/<type hash>`, for
//!   example `0/scan/sensor_msgs::msg::dds_::LaserScan_/RIHS01_64c1…`;
//! - each sample carries an attachment: the publisher's sequence number (i64), its source
//!   timestamp (i64, ns since the Unix epoch) and its 16-byte GID, in zenoh-ext's serialisation
//!   (little-endian integers; the GID as an array: its length as a varint, 16, then the bytes);
//! - liveliness tokens make the entities visible to `ros2 node list` / `ros2 topic list`:
//!   `@ros2_lv/<domain>/<zid>/<node id>/<node id>/NN/<enclave>/<namespace>/<node>` for the node
//!   and `@ros2_lv/<domain>/<zid>/<node id>/<entity id>/MP|MS/<enclave>/<namespace>/<node>/<topic>/<type>/<hash>/<qos>`
//!   for each publisher and subscription, names with `/` replaced by `%`, and `%` for an empty
//!   enclave or the root namespace;
//! - the QoS field is rmw_zenoh's `qos_to_keyexpr`: `reliability:durability:history,depth:
//!   deadline s,ns:lifespan s,ns:liveliness,lease s,lease ns`, each value left empty when it is
//!   the default profile's (reliable, volatile, keep last 10, infinite durations).
//!
//! What could not be checked here without a ROS 2 installation (README, "Connecting a ROS 2
//! robot"): the attachment layout follows the 2025–2026 sources (rmw_zenoh's Jazzy and Kilted
//! releases and ZettaScale's ros-z); earlier rmw_zenoh builds prefixed each field with its name.
//! rmw_zenoh derives GIDs from a hash of the entity; ours come from a hash of the liveliness
//! key, equally unique and stable, so only `ros2 topic info -v` would show a difference.

use std::hash::{Hash as _, Hasher as _};

use crate::ros2::config::{KeyStyle, RosConfig};

/// A ROS message type as the keys name it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RosType {
    /// `sensor_msgs/msg/LaserScan`.
    pub name: &'static str,
    /// `sensor_msgs::msg::dds_::LaserScan_`.
    pub dds_name: &'static str,
    /// `RIHS01_…` (REP-2011).
    pub hash: &'static str,
}

impl RosType {
    /// The type of a message of perception_bridge's ROS 2 set.
    pub fn of<M: perception_bridge::ros2::msg::RosMessage>() -> Self {
        Self {
            name: M::TYPE_NAME,
            dds_name: M::DDS_TYPE_NAME,
            hash: M::TYPE_HASH,
        }
    }
}

/// Whether an entity publishes or subscribes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// A publisher (`MP`).
    Publish,
    /// A subscription (`MS`).
    Subscribe,
}

/// QoS of a ROS endpoint, as far as the liveliness token tells it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    /// Best effort (sensor data) rather than reliable.
    pub best_effort: bool,
    /// Transient local (latched, as a map) rather than volatile.
    pub transient_local: bool,
    /// Keep-last depth.
    pub depth: u32,
}

impl Qos {
    /// rmw's default profile: reliable, volatile, keep last 10.
    pub const DEFAULT: Qos = Qos {
        best_effort: false,
        transient_local: false,
        depth: 10,
    };
    /// rmw's sensor-data profile: best effort, keep last 5.
    pub const SENSOR_DATA: Qos = Qos {
        best_effort: true,
        transient_local: false,
        depth: 5,
    };
    /// A latched map: reliable, transient local, keep last 1.
    pub const MAP: Qos = Qos {
        best_effort: false,
        transient_local: true,
        depth: 1,
    };

    /// rmw_zenoh's `qos_to_keyexpr`: defaults left empty; `rmw_qos_reliability_policy_e`
    /// values (reliable 1, best effort 2), durability (transient local 1, volatile 2),
    /// history keep-last (1) left empty as the default kind.
    pub fn keyexpr(&self) -> String {
        let reliability = if self.best_effort { "2" } else { "" };
        let durability = if self.transient_local { "1" } else { "" };
        let depth = if self.depth == Self::DEFAULT.depth {
            String::new()
        } else {
            self.depth.to_string()
        };
        format!("{reliability}:{durability}:,{depth}:,:,:,,")
    }
}

/// The fully qualified ROS name of `topic` under `namespace` (the namespace prefixes every
/// topic, absolute or not, as zenoh-bridge-ros2dds's `namespace` and a launch file's group do):
/// `/tb3` + `/scan` → `/tb3/scan`.
pub fn qualified(namespace: &str, topic: &str) -> String {
    let namespace = namespace.trim_matches('/');
    let topic = topic.trim_matches('/');
    if namespace.is_empty() {
        format!("/{topic}")
    } else {
        format!("/{namespace}/{topic}")
    }
}

/// `/` → `%` (rmw_zenoh's mangling of names inside one key chunk).
pub fn mangle(name: &str) -> String {
    name.replace('/', "%")
}

/// Makes the keys, liveliness tokens and attachments of one bridge.
#[derive(Debug, Clone)]
pub struct Keys {
    style: KeyStyle,
    namespace: String,
    domain: u32,
    node: String,
    zid: String,
    next_entity: u64,
}

/// The node's own entity id in liveliness tokens.
const NODE_ID: u64 = 0;

impl Keys {
    /// The keys of the session `zid` (Zenoh's id as it prints, lower-case hex).
    pub fn new(ros: &RosConfig, zid: String) -> Self {
        Self {
            style: ros.style,
            namespace: ros.namespace.clone(),
            domain: ros.domain,
            node: ros.node.clone(),
            zid,
            next_entity: NODE_ID + 1,
        }
    }

    /// The key style.
    pub fn style(&self) -> KeyStyle {
        self.style
    }

    /// The data key of `topic` of type `ty`.
    pub fn data_key(&self, topic: &str, ty: RosType) -> String {
        let name = qualified(&self.namespace, topic);
        let bare = name.trim_start_matches('/');
        match self.style {
            KeyStyle::Ros2dds => bare.to_string(),
            KeyStyle::RmwZenoh => format!("{}/{bare}/{}/{}", self.domain, ty.dds_name, ty.hash),
        }
    }

    /// The key a subscription listens on: the data key, but with rmw_zenoh any type, so a
    /// publisher of another type is seen and counted rather than silently missed.
    pub fn subscription_key(&self, topic: &str, ty: RosType) -> String {
        match self.style {
            KeyStyle::Ros2dds => self.data_key(topic, ty),
            KeyStyle::RmwZenoh => {
                let name = qualified(&self.namespace, topic);
                format!("{}/{}/*/*", self.domain, name.trim_start_matches('/'))
            }
        }
    }

    /// Whether a sample's key names type `ty` (always, for the bridge-ros2dds style).
    pub fn key_has_type(&self, key: &str, ty: RosType) -> bool {
        match self.style {
            KeyStyle::Ros2dds => true,
            KeyStyle::RmwZenoh => {
                let mut chunks = key.rsplit('/');
                let hash = chunks.next();
                let name = chunks.next();
                hash == Some(ty.hash) && name == Some(ty.dds_name)
            }
        }
    }

    fn namespace_chunk(&self) -> String {
        let namespace = self.namespace.trim_matches('/');
        if namespace.is_empty() {
            "%".to_string()
        } else {
            mangle(&format!("/{namespace}"))
        }
    }

    /// The node's liveliness token (rmw_zenoh only).
    pub fn node_token(&self) -> Option<String> {
        (self.style == KeyStyle::RmwZenoh).then(|| {
            format!(
                "@ros2_lv/{}/{}/{NODE_ID}/{NODE_ID}/NN/%/{}/{}",
                self.domain,
                self.zid,
                self.namespace_chunk(),
                self.node
            )
        })
    }

    /// A new entity's liveliness token (rmw_zenoh only) and its GID.
    pub fn entity(&mut self, direction: Direction, topic: &str, ty: RosType, qos: Qos) -> Entity {
        let id = self.next_entity;
        self.next_entity += 1;
        let token = (self.style == KeyStyle::RmwZenoh).then(|| {
            let kind = match direction {
                Direction::Publish => "MP",
                Direction::Subscribe => "MS",
            };
            format!(
                "@ros2_lv/{}/{}/{NODE_ID}/{id}/{kind}/%/{}/{}/{}/{}/{}/{}",
                self.domain,
                self.zid,
                self.namespace_chunk(),
                self.node,
                mangle(&qualified(&self.namespace, topic)),
                ty.dds_name,
                ty.hash,
                qos.keyexpr()
            )
        });
        let gid = gid_of(token.as_deref().unwrap_or(topic), &self.zid, id);
        Entity { token, gid }
    }
}

/// One publisher's or subscription's graph identity.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Entity {
    /// Its liveliness token (rmw_zenoh style only).
    pub token: Option<String>,
    /// Its GID.
    pub gid: [u8; 16],
}

fn gid_of(key: &str, zid: &str, id: u64) -> [u8; 16] {
    let mut gid = [0; 16];
    for (half, seed) in gid
        .chunks_exact_mut(8)
        .zip([0x6173_7472_6f6e_u64, 0x726f_7332_u64])
    {
        let mut hasher = std::hash::DefaultHasher::new();
        (seed, key, zid, id).hash(&mut hasher);
        half.copy_from_slice(&hasher.finish().to_le_bytes());
    }
    gid
}

/// rmw_zenoh's attachment of one sample: sequence number, source time (ns since the Unix
/// epoch), GID.
pub fn attachment(sequence: i64, source_ns: i64, gid: &[u8; 16]) -> [u8; 33] {
    let mut bytes = [0; 33];
    bytes[..8].copy_from_slice(&sequence.to_le_bytes());
    bytes[8..16].copy_from_slice(&source_ns.to_le_bytes());
    bytes[16] = 16; // zenoh-ext writes an array's length first, as a varint
    bytes[17..].copy_from_slice(gid);
    bytes
}

#[cfg(test)]
mod tests {
    use super::*;

    const LASER: RosType = RosType {
        name: "sensor_msgs/msg/LaserScan",
        dds_name: "sensor_msgs::msg::dds_::LaserScan_",
        hash: "RIHS01_64c191398013af96509d518dac71d5164f9382553fce5c1f8cca5be7924bd828",
    };

    fn ros(style: KeyStyle, namespace: &str) -> RosConfig {
        RosConfig {
            style,
            namespace: namespace.to_string(),
            ..RosConfig::default()
        }
    }

    #[test]
    fn bridge_ros2dds_keys_are_the_topic_under_the_namespace() {
        let keys = Keys::new(&ros(KeyStyle::Ros2dds, ""), "1f".into());
        assert_eq!(keys.data_key("/scan", LASER), "scan");
        let keys = Keys::new(&ros(KeyStyle::Ros2dds, "/tb3"), "1f".into());
        assert_eq!(keys.data_key("/scan", LASER), "tb3/scan");
        assert_eq!(keys.node_token(), None);
    }

    #[test]
    fn rmw_zenoh_keys_tokens_and_qos_follow_its_source() {
        let mut keys = Keys::new(&ros(KeyStyle::RmwZenoh, ""), "8d2a".into());
        assert_eq!(
            keys.data_key("/scan", LASER),
            format!("0/scan/sensor_msgs::msg::dds_::LaserScan_/{}", LASER.hash)
        );
        assert_eq!(keys.subscription_key("/scan", LASER), "0/scan/*/*");
        assert!(keys.key_has_type(&keys.data_key("/scan", LASER), LASER));
        assert!(!keys.key_has_type("0/scan/nav_msgs::msg::dds_::Odometry_/RIHS01_3c", LASER));
        assert_eq!(
            keys.node_token().unwrap(),
            "@ros2_lv/0/8d2a/0/0/NN/%/%/astron_bridge"
        );
        let subscription = keys.entity(Direction::Subscribe, "/scan", LASER, Qos::SENSOR_DATA);
        assert_eq!(
            subscription.token.unwrap(),
            format!("@ros2_lv/0/8d2a/0/1/MS/%/%/astron_bridge/%scan/sensor_msgs::msg::dds_::LaserScan_/{}/2::,5:,:,:,,", LASER.hash)
        );
        // The default profile is all empty fields, as rmw_zenoh writes it.
        assert_eq!(Qos::DEFAULT.keyexpr(), "::,:,:,:,,");
        assert_eq!(Qos::MAP.keyexpr(), ":1:,1:,:,:,,");
        let namespaced = Keys::new(&ros(KeyStyle::RmwZenoh, "/tb3"), "8d2a".into());
        assert_eq!(
            namespaced.node_token().unwrap(),
            "@ros2_lv/0/8d2a/0/0/NN/%/%tb3/astron_bridge"
        );
    }

    #[test]
    fn entities_get_distinct_gids_and_the_attachment_is_33_bytes() {
        let mut keys = Keys::new(&ros(KeyStyle::RmwZenoh, ""), "8d2a".into());
        let a = keys.entity(Direction::Publish, "/cmd_vel", LASER, Qos::DEFAULT);
        let b = keys.entity(Direction::Publish, "/plan", LASER, Qos::DEFAULT);
        assert_ne!(a.gid, b.gid);
        let bytes = attachment(7, 1_700_000_000_000_000_000, &a.gid);
        assert_eq!(i64::from_le_bytes(bytes[..8].try_into().unwrap()), 7);
        assert_eq!(bytes[16], 16);
        assert_eq!(&bytes[17..], &a.gid);
    }
}
