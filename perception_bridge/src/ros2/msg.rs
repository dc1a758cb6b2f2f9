//! ROS 2 message types as plain structs, named and laid out as their `.msg` files (Jazzy), with
//! their CDR encoding.
//!
//! Every struct implements [`CdrStruct`] (its fields in declaration order, see [`super::cdr`]);
//! the top-level ones also implement [`RosMessage`], which adds the names and the type hash a
//! key or a bag needs. Fields keep ROS's names and units (seconds and nanoseconds, metres,
//! radians, quaternions); converting them to astron's is [`super::convert`]'s job.
//!
//! [`CdrStruct::decode_into`] reads into an existing value and reuses its strings' and
//! vectors' capacity, so a bridge that keeps one message per topic decodes a stream of them
//! without allocating once the buffers have grown to the largest message.

use super::cdr::{CdrError, CdrReader, CdrWriter};

/// A struct with a CDR encoding: a message or a message's nested type.
pub trait CdrStruct: Default {
    /// The fewest bytes an encoding can take (strings empty, sequences empty, no padding):
    /// what a sequence of these is checked against before anything is reserved
    /// ([`CdrReader::seq_len`]).
    const MIN_CDR_BYTES: usize;

    /// Appends the fields, in order.
    fn encode(&self, w: &mut CdrWriter);

    /// Reads the fields into `self`, reusing its buffers. After an error `self` holds a mix of
    /// old and new values.
    fn decode_into(&mut self, r: &mut CdrReader<'_>) -> Result<(), CdrError>;

    /// Reads a new value.
    fn decode(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        let mut value = Self::default();
        value.decode_into(r)?;
        Ok(value)
    }
}

/// A top-level ROS 2 message: what is published on a topic.
///
/// ```
/// use perception_bridge::ros2::msg::{Header, RosMessage, StringMsg, Time};
///
/// let message = StringMsg { data: "hello".into() };
/// let bytes = message.to_cdr();
/// assert_eq!(bytes, [0, 1, 0, 0, 6, 0, 0, 0, b'h', b'e', b'l', b'l', b'o', 0]);
/// assert_eq!(StringMsg::from_cdr(&bytes).unwrap(), message);
/// assert_eq!(StringMsg::TYPE_NAME, "std_msgs/msg/String");
/// ```
pub trait RosMessage: Sized {
    /// The ROS 2 type name: `sensor_msgs/msg/LaserScan`.
    const TYPE_NAME: &'static str;
    /// The DDS type name, as rmw_zenoh puts it in keys: `sensor_msgs::msg::dds_::LaserScan_`.
    const DDS_TYPE_NAME: &'static str;
    /// The REP-2011 type hash of the Jazzy definition: `RIHS01_` and 64 hex digits.
    const TYPE_HASH: &'static str;

    /// Appends the message's fields (not the encapsulation header) to `w`.
    fn write(&self, w: &mut CdrWriter);

    /// Reads the message's fields.
    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError>;

    /// Reads the message's fields into `self`, reusing its buffers (see
    /// [`CdrStruct::decode_into`]).
    fn read_into(&mut self, r: &mut CdrReader<'_>) -> Result<(), CdrError> {
        *self = Self::read(r)?;
        Ok(())
    }

    /// The whole payload: header and fields.
    fn to_cdr(&self) -> Vec<u8> {
        let mut writer = CdrWriter::new();
        self.write(&mut writer);
        writer.finish()
    }

    /// The payload in `writer`'s buffer, which is reset first: no allocation once the buffer
    /// has grown.
    fn encode_cdr<'w>(&self, writer: &'w mut CdrWriter) -> &'w [u8] {
        writer.reset();
        self.write(writer);
        writer.as_bytes()
    }

    /// A message from a whole payload (header checked; up to
    /// [`MAX_TRAILING_PADDING`](super::cdr::MAX_TRAILING_PADDING) bytes of padding after it).
    fn from_cdr(bytes: &[u8]) -> Result<Self, CdrError> {
        let mut reader = CdrReader::new(bytes)?;
        let message = Self::read(&mut reader)?;
        reader.finish()?;
        Ok(message)
    }

    /// As [`RosMessage::from_cdr`], into `self`, reusing its buffers.
    fn read_cdr_into(&mut self, bytes: &[u8]) -> Result<(), CdrError> {
        let mut reader = CdrReader::new(bytes)?;
        self.read_into(&mut reader)?;
        reader.finish()
    }
}

/// Implements [`RosMessage`] through the type's [`CdrStruct`].
macro_rules! ros_message {
    ($type:ty, $name:literal, $dds:literal, $hash:literal) => {
        impl RosMessage for $type {
            const TYPE_NAME: &'static str = $name;
            const DDS_TYPE_NAME: &'static str = $dds;
            const TYPE_HASH: &'static str = $hash;

            fn write(&self, w: &mut CdrWriter) {
                self.encode(w);
            }

            fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
                Self::decode(r)
            }

            fn read_into(&mut self, r: &mut CdrReader<'_>) -> Result<(), CdrError> {
                self.decode_into(r)
            }
        }
    };
}

/// Reads a sequence of structs into `out`, reusing its elements.
fn decode_seq_into<T: CdrStruct>(
    r: &mut CdrReader<'_>,
    field: &'static str,
    out: &mut Vec<T>,
) -> Result<(), CdrError> {
    let len = r.seq_len(field, T::MIN_CDR_BYTES)?;
    out.truncate(len);
    out.resize_with(len, T::default);
    for item in out.iter_mut() {
        item.decode_into(r)?;
    }
    Ok(())
}

fn encode_seq<T: CdrStruct>(w: &mut CdrWriter, items: &[T]) {
    w.seq_len(items.len());
    for item in items {
        item.encode(w);
    }
}

// ---------------------------------------------------------------------------------------------
// builtin_interfaces, std_msgs

/// `builtin_interfaces/msg/Time`: seconds and nanoseconds since an epoch (the wall clock's
/// for header stamps, unless the system runs on simulated time).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Time {
    /// Whole seconds.
    pub sec: i32,
    /// Nanoseconds within the second, `< 1_000_000_000` when well-formed.
    pub nanosec: u32,
}

impl Time {
    /// The time `nanos` nanoseconds after the epoch. Seconds past `i32::MAX` (the year 2038
    /// of the Unix epoch) saturate there: ROS 2's `Time` cannot say more.
    pub fn from_nanos(nanos: u64) -> Self {
        let sec = nanos / 1_000_000_000;
        match i32::try_from(sec) {
            Ok(sec) => Self {
                sec,
                nanosec: (nanos % 1_000_000_000) as u32,
            },
            Err(_) => Self {
                sec: i32::MAX,
                nanosec: 999_999_999,
            },
        }
    }

    /// Nanoseconds after the epoch; `None` before it (negative seconds) or when `nanosec` is
    /// not below one second.
    pub fn to_nanos(&self) -> Option<u64> {
        let sec = u64::try_from(self.sec).ok()?;
        if self.nanosec >= 1_000_000_000 {
            return None;
        }
        Some(sec * 1_000_000_000 + u64::from(self.nanosec))
    }
}

impl CdrStruct for Time {
    const MIN_CDR_BYTES: usize = 8;

    fn encode(&self, w: &mut CdrWriter) {
        w.i32(self.sec);
        w.u32(self.nanosec);
    }

    fn decode_into(&mut self, r: &mut CdrReader<'_>) -> Result<(), CdrError> {
        self.sec = r.i32("Time.sec")?;
        self.nanosec = r.u32("Time.nanosec")?;
        Ok(())
    }
}

/// `std_msgs/msg/Header`: stamp and coordinate frame of the data.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Header {
    /// When the data was measured.
    pub stamp: Time,
    /// The frame the data is in (`laser`, `map`, `odom`).
    pub frame_id: String,
}

impl CdrStruct for Header {
    const MIN_CDR_BYTES: usize = Time::MIN_CDR_BYTES + 5;

    fn encode(&self, w: &mut CdrWriter) {
        self.stamp.encode(w);
        w.string(&self.frame_id);
    }

    fn decode_into(&mut self, r: &mut CdrReader<'_>) -> Result<(), CdrError> {
        self.stamp.decode_into(r)?;
        r.string_into("Header.frame_id", &mut self.frame_id)
    }
}

/// `std_msgs/msg/String` (named so as not to hide Rust's `String`).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct StringMsg {
    /// The text.
    pub data: String,
}

impl CdrStruct for StringMsg {
    const MIN_CDR_BYTES: usize = 5;

    fn encode(&self, w: &mut CdrWriter) {
        w.string(&self.data);
    }

    fn decode_into(&mut self, r: &mut CdrReader<'_>) -> Result<(), CdrError> {
        r.string_into("String.data", &mut self.data)
    }
}

ros_message!(
    StringMsg,
    "std_msgs/msg/String",
    "std_msgs::msg::dds_::String_",
    "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"
);

// ---------------------------------------------------------------------------------------------
// geometry_msgs

/// Three `f64` fields `x, y, z`, one struct per ROS type.
macro_rules! xyz_struct {
    ($(#[$doc:meta])* $type:ident, $x:literal, $y:literal, $z:literal) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, PartialEq, Default)]
        pub struct $type {
            /// x.
            pub x: f64,
            /// y.
            pub y: f64,
            /// z.
            pub z: f64,
        }

        impl CdrStruct for $type {
            const MIN_CDR_BYTES: usize = 24;

            fn encode(&self, w: &mut CdrWriter) {
                w.f64(self.x);
                w.f64(self.y);
                w.f64(self.z);
            }

            fn decode_into(&mut self, r: &mut CdrReader<'_>) -> Result<(), CdrError> {
                self.x = r.f64($x)?;
                self.y = r.f64($y)?;
                self.z = r.f64($z)?;
                Ok(())
            }
        }
    };
}

xyz_struct!(
    /// `geometry_msgs/msg/Vector3`: a free vector (velocities: m/s, rad/s).
    Vector3,
    "Vector3.x",
    "Vector3.y",
    "Vector3.z"
);
xyz_struct!(
    /// `geometry_msgs/msg/Point`: a position, metres.
    Point,
    "Point.x",
    "Point.y",
    "Point.z"
);

/// `geometry_msgs/msg/Quaternion`: an orientation, `w` the scalar part. The default is the
/// identity (`w = 1`), as the `.msg` file's default values say.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w, the scalar part.
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Self {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

impl CdrStruct for Quaternion {
    const MIN_CDR_BYTES: usize = 32;

    fn encode(&self, w: &mut CdrWriter) {
        w.f64(self.x);
        w.f64(self.y);
        w.f64(self.z);
        w.f64(self.w);
    }

    fn decode_into(&mut self, r: &mut CdrReader<'_>) -> Result<(), CdrError> {
        self.x = r.f64("Quaternion.x")?;
        self.y = r.f64("Quaternion.y")?;
        self.z = r.f64("Quaternion.z")?;
        self.w = r.f64("Quaternion.w")?;
        Ok(())
    }
}

/// `geometry_msgs/msg/Pose`: position and orientation.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose {
    /// Position, metres.
    pub position: Point,
    /// Orientation.
    pub orientation: Quaternion,
}

impl CdrStruct for Pose {
    const MIN_CDR_BYTES: usize = Point::MIN_CDR_BYTES + Quaternion::MIN_CDR_BYTES;

    fn encode(&self, w: &mut CdrWriter) {
        self.position.encode(w);
        self.orientation.encode(w);
    }

    fn decode_into(&mut self, r: &mut CdrReader<'_>) -> Result<(), CdrError> {
        self.position.decode_into(r)?;
        self.orientation.decode_into(r)
    }
}

/// Entries of a 6 × 6 covariance matrix (row-major; x, y, z, rotation about x, y, z).
pub const COVARIANCE_LEN: usize = 36;

/// `geometry_msgs/msg/PoseWithCovariance`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseWithCovariance {
    /// The pose.
    pub pose: Pose,
    /// Row-major 6 × 6 covariance of (x, y, z, roll, pitch, yaw).
    pub covariance: [f64; COVARIANCE_LEN],
}

impl Default for PoseWithCovariance {
    fn default() -> Self {
        Self {
            pose: Pose::default(),
            covariance: [0.0; COVARIANCE_LEN],
        }
    }
}

impl CdrStruct for PoseWithCovariance {
    const MIN_CDR_BYTES: usize = Pose::MIN_CDR_BYTES + COVARIANCE_LEN * 8;

    fn encode(&self, w: &mut CdrWriter) {
        self.pose.encode(w);
        w.f64_array(&self.covariance);
    }

    fn decode_into(&mut self, r: &mut CdrReader<'_>) -> Result<(), CdrError> {
        self.pose.decode_into(r)?;
        r.f64_array("PoseWithCovariance.covariance", &mut self.covariance)
    }
}

/// `geometry_msgs/msg/Twist`: linear (m/s) and angular (rad/s) velocity, in the child frame
/// (body frame for `cmd_vel`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Twist {
    /// Linear velocity, m/s.
    pub linear: Vector3,
    /// Angular velocity, rad/s.
    pub angular: Vector3,
}

impl CdrStruct for Twist {
    const MIN_CDR_BYTES: usize = 2 * Vector3::MIN_CDR_BYTES;

    fn encode(&self, w: &mut CdrWriter) {
        self.linear.encode(w);
        self.angular.encode(w);
    }

    fn decode_into(&mut self, r: &mut CdrReader<'_>) -> Result<(), CdrError> {
        self.linear.decode_into(r)?;
        self.angular.decode_into(r)
    }
}

ros_message!(
    Twist,
    "geometry_msgs/msg/Twist",
    "geometry_msgs::msg::dds_::Twist_",
    "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a"
);

/// `geometry_msgs/msg/TwistWithCovariance`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwistWithCovariance {
    /// The twist.
    pub twist: Twist,
    /// Row-major 6 × 6 covariance of (vx, vy, vz, wx, wy, wz).
    pub covariance: [f64; COVARIANCE_LEN],
}

impl Default for TwistWithCovariance {
    fn default() -> Self {
        Self {
            twist: Twist::default(),
            covariance: [0.0; COVARIANCE_LEN],
        }
    }
}

impl CdrStruct for TwistWithCovariance {
    const MIN_CDR_BYTES: usize = Twist::MIN_CDR_BYTES + COVARIANCE_LEN * 8;

    fn encode(&self, w: &mut CdrWriter) {
        self.twist.encode(w);
        w.f64_array(&self.covariance);
    }

    fn decode_into(&mut self, r: &mut CdrReader<'_>) -> Result<(), CdrError> {
        self.twist.decode_into(r)?;
        r.f64_array("TwistWithCovariance.covariance", &mut self.covariance)
    }
}

/// `geometry_msgs/msg/PoseStamped` (RViz's "2D Goal Pose" on `goal_pose`, a path's poses).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PoseStamped {
    /// Stamp and frame.
    pub header: Header,
    /// The pose.
    pub pose: Pose,
}

impl CdrStruct for PoseStamped {
    const MIN_CDR_BYTES: usize = Header::MIN_CDR_BYTES + Pose::MIN_CDR_BYTES;

    fn encode(&self, w: &mut CdrWriter) {
        self.header.encode(w);
        self.pose.encode(w);
    }

    fn decode_into(&mut self, r: &mut CdrReader<'_>) -> Result<(), CdrError> {
        self.header.decode_into(r)?;
        self.pose.decode_into(r)
    }
}

ros_message!(
    PoseStamped,
    "geometry_msgs/msg/PoseStamped",
    "geometry_msgs::msg::dds_::PoseStamped_",
    "RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8"
);

/// `geometry_msgs/msg/PoseWithCovarianceStamped` (amcl's `amcl_pose`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PoseWithCovarianceStamped {
    /// Stamp and frame.
    pub header: Header,
    /// The pose and its covariance.
    pub pose: PoseWithCovariance,
}

impl CdrStruct for PoseWithCovarianceStamped {
    const MIN_CDR_BYTES: usize = Header::MIN_CDR_BYTES + PoseWithCovariance::MIN_CDR_BYTES;

    fn encode(&self, w: &mut CdrWriter) {
        self.header.encode(w);
        self.pose.encode(w);
    }

    fn decode_into(&mut self, r: &mut CdrReader<'_>) -> Result<(), CdrError> {
        self.header.decode_into(r)?;
        self.pose.decode_into(r)
    }
}

ros_message!(
    PoseWithCovarianceStamped,
    "geometry_msgs/msg/PoseWithCovarianceStamped",
    "geometry_msgs::msg::dds_::PoseWithCovarianceStamped_",
    "RIHS01_26432f9803e43727d3c8f668d1fdb3c630f548af631e2f4e31382371bfea3b6e"
);

/// `geometry_msgs/msg/TwistStamped` (`cmd_vel` of bases that want a stamp, Jazzy's
/// `use_stamped_vel`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TwistStamped {
    /// Stamp and frame.
    pub header: Header,
    /// The twist.
    pub twist: Twist,
}

impl CdrStruct for TwistStamped {
    const MIN_CDR_BYTES: usize = Header::MIN_CDR_BYTES + Twist::MIN_CDR_BYTES;

    fn encode(&self, w: &mut CdrWriter) {
        self.header.encode(w);
        self.twist.encode(w);
    }

    fn decode_into(&mut self, r: &mut CdrReader<'_>) -> Result<(), CdrError> {
        self.header.decode_into(r)?;
        self.twist.decode_into(r)
    }
}

ros_message!(
    TwistStamped,
    "geometry_msgs/msg/TwistStamped",
    "geometry_msgs::msg::dds_::TwistStamped_",
    "RIHS01_5f0fcd4f81d5d06ad9b4c4c63e3ea51b82d6ae4d0558f1d475229b1121db6f64"
);

/// `geometry_msgs/msg/Transform`: the child frame's pose in the parent frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Transform {
    /// Translation, metres.
    pub translation: Vector3,
    /// Rotation.
    pub rotation: Quaternion,
}

impl CdrStruct for Transform {
    const MIN_CDR_BYTES: usize = Vector3::MIN_CDR_BYTES + Quaternion::MIN_CDR_BYTES;

    fn encode(&self, w: &mut CdrWriter) {
        self.translation.encode(w);
        self.rotation.encode(w);
    }

    fn decode_into(&mut self, r: &mut CdrReader<'_>) -> Result<(), CdrError> {
        self.translation.decode_into(r)?;
        self.rotation.decode_into(r)
    }
}

/// `geometry_msgs/msg/TransformStamped`: `header.frame_id` (parent) → `child_frame_id`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TransformStamped {
    /// Stamp and parent frame.
    pub header: Header,
    /// The child frame.
    pub child_frame_id: String,
    /// The child's pose in the parent.
    pub transform: Transform,
}

impl CdrStruct for TransformStamped {
    const MIN_CDR_BYTES: usize = Header::MIN_CDR_BYTES + 5 + Transform::MIN_CDR_BYTES;

    fn encode(&self, w: &mut CdrWriter) {
        self.header.encode(w);
        w.string(&self.child_frame_id);
        self.transform.encode(w);
    }

    fn decode_into(&mut self, r: &mut CdrReader<'_>) -> Result<(), CdrError> {
        self.header.decode_into(r)?;
        r.string_into("TransformStamped.child_frame_id", &mut self.child_frame_id)?;
        self.transform.decode_into(r)
    }
}

/// `tf2_msgs/msg/TFMessage`: what `/tf` and `/tf_static` carry.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TFMessage {
    /// The transforms.
    pub transforms: Vec<TransformStamped>,
}

impl CdrStruct for TFMessage {
    const MIN_CDR_BYTES: usize = 4;

    fn encode(&self, w: &mut CdrWriter) {
        encode_seq(w, &self.transforms);
    }

    fn decode_into(&mut self, r: &mut CdrReader<'_>) -> Result<(), CdrError> {
        decode_seq_into(r, "TFMessage.transforms", &mut self.transforms)
    }
}

ros_message!(
    TFMessage,
    "tf2_msgs/msg/TFMessage",
    "tf2_msgs::msg::dds_::TFMessage_",
    "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"
);

// ---------------------------------------------------------------------------------------------
// sensor_msgs, nav_msgs

/// `sensor_msgs/msg/LaserScan`: one planar scan in `header.frame_id`; beam `i` at
/// `angle_min + i · angle_increment` radians (counter-clockwise, z up), ranges in metres with
/// REP-117's +∞ (no return), −∞ (too close) and NaN (no measurement).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LaserScan {
    /// Stamp of the first beam, and the laser's frame.
    pub header: Header,
    /// Angle of the first beam, radians.
    pub angle_min: f32,
    /// Angle of the last beam, radians.
    pub angle_max: f32,
    /// Angle between beams, radians (negative for a clockwise scan).
    pub angle_increment: f32,
    /// Time between beams, seconds.
    pub time_increment: f32,
    /// Time between scans, seconds.
    pub scan_time: f32,
    /// Shortest valid range, metres.
    pub range_min: f32,
    /// Longest valid range, metres.
    pub range_max: f32,
    /// Ranges, metres.
    pub ranges: Vec<f32>,
    /// Intensities, device units; empty when the device gives none.
    pub intensities: Vec<f32>,
}

impl CdrStruct for LaserScan {
    const MIN_CDR_BYTES: usize = Header::MIN_CDR_BYTES + 7 * 4 + 2 * 4;

    fn encode(&self, w: &mut CdrWriter) {
        self.header.encode(w);
        w.f32(self.angle_min);
        w.f32(self.angle_max);
        w.f32(self.angle_increment);
        w.f32(self.time_increment);
        w.f32(self.scan_time);
        w.f32(self.range_min);
        w.f32(self.range_max);
        w.f32_seq(&self.ranges);
        w.f32_seq(&self.intensities);
    }

    fn decode_into(&mut self, r: &mut CdrReader<'_>) -> Result<(), CdrError> {
        self.header.decode_into(r)?;
        self.angle_min = r.f32("LaserScan.angle_min")?;
        self.angle_max = r.f32("LaserScan.angle_max")?;
        self.angle_increment = r.f32("LaserScan.angle_increment")?;
        self.time_increment = r.f32("LaserScan.time_increment")?;
        self.scan_time = r.f32("LaserScan.scan_time")?;
        self.range_min = r.f32("LaserScan.range_min")?;
        self.range_max = r.f32("LaserScan.range_max")?;
        r.f32_seq_into("LaserScan.ranges", &mut self.ranges)?;
        r.f32_seq_into("LaserScan.intensities", &mut self.intensities)
    }
}

ros_message!(
    LaserScan,
    "sensor_msgs/msg/LaserScan",
    "sensor_msgs::msg::dds_::LaserScan_",
    "RIHS01_64c191398013af96509d518dac71d5164f9382553fce5c1f8cca5be7924bd828"
);

/// `nav_msgs/msg/Odometry`: the pose in `header.frame_id` (`odom`), the twist in
/// `child_frame_id` (`base_link`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Odometry {
    /// Stamp and the pose's frame.
    pub header: Header,
    /// The twist's frame (the body).
    pub child_frame_id: String,
    /// Pose in `header.frame_id`.
    pub pose: PoseWithCovariance,
    /// Velocity in `child_frame_id`.
    pub twist: TwistWithCovariance,
}

impl CdrStruct for Odometry {
    const MIN_CDR_BYTES: usize =
        Header::MIN_CDR_BYTES + 5 + PoseWithCovariance::MIN_CDR_BYTES + TwistWithCovariance::MIN_CDR_BYTES;

    fn encode(&self, w: &mut CdrWriter) {
        self.header.encode(w);
        w.string(&self.child_frame_id);
        self.pose.encode(w);
        self.twist.encode(w);
    }

    fn decode_into(&mut self, r: &mut CdrReader<'_>) -> Result<(), CdrError> {
        self.header.decode_into(r)?;
        r.string_into("Odometry.child_frame_id", &mut self.child_frame_id)?;
        self.pose.decode_into(r)?;
        self.twist.decode_into(r)
    }
}

ros_message!(
    Odometry,
    "nav_msgs/msg/Odometry",
    "nav_msgs::msg::dds_::Odometry_",
    "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0"
);

/// `nav_msgs/msg/MapMetaData`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MapMetaData {
    /// When the map was loaded.
    pub map_load_time: Time,
    /// Side of a cell, metres.
    pub resolution: f32,
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// Pose of cell (0, 0)'s corner in the map frame; columns along its x axis.
    pub origin: Pose,
}

impl CdrStruct for MapMetaData {
    const MIN_CDR_BYTES: usize = Time::MIN_CDR_BYTES + 12 + Pose::MIN_CDR_BYTES;

    fn encode(&self, w: &mut CdrWriter) {
        self.map_load_time.encode(w);
        w.f32(self.resolution);
        w.u32(self.width);
        w.u32(self.height);
        self.origin.encode(w);
    }

    fn decode_into(&mut self, r: &mut CdrReader<'_>) -> Result<(), CdrError> {
        self.map_load_time.decode_into(r)?;
        self.resolution = r.f32("MapMetaData.resolution")?;
        self.width = r.u32("MapMetaData.width")?;
        self.height = r.u32("MapMetaData.height")?;
        self.origin.decode_into(r)
    }
}

/// `nav_msgs/msg/OccupancyGrid`: cells row-major from (0, 0), −1 unknown, 0–100 occupancy
/// probability in percent.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct OccupancyGrid {
    /// Stamp and the map frame.
    pub header: Header,
    /// Size, resolution, origin.
    pub info: MapMetaData,
    /// `width · height` cells.
    pub data: Vec<i8>,
}

impl CdrStruct for OccupancyGrid {
    const MIN_CDR_BYTES: usize = Header::MIN_CDR_BYTES + MapMetaData::MIN_CDR_BYTES + 4;

    fn encode(&self, w: &mut CdrWriter) {
        self.header.encode(w);
        self.info.encode(w);
        w.i8_seq(&self.data);
    }

    fn decode_into(&mut self, r: &mut CdrReader<'_>) -> Result<(), CdrError> {
        self.header.decode_into(r)?;
        self.info.decode_into(r)?;
        r.i8_seq_into("OccupancyGrid.data", &mut self.data)
    }
}

ros_message!(
    OccupancyGrid,
    "nav_msgs/msg/OccupancyGrid",
    "nav_msgs::msg::dds_::OccupancyGrid_",
    "RIHS01_8d348150c12913a31ee0ec170fbf25089e4745d17035792a1ba94d6f0bc0cfc7"
);

/// `nav_msgs/msg/Path`: poses to follow, in `header.frame_id`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Path {
    /// Stamp and frame.
    pub header: Header,
    /// The poses, first to last.
    pub poses: Vec<PoseStamped>,
}

impl CdrStruct for Path {
    const MIN_CDR_BYTES: usize = Header::MIN_CDR_BYTES + 4;

    fn encode(&self, w: &mut CdrWriter) {
        self.header.encode(w);
        encode_seq(w, &self.poses);
    }

    fn decode_into(&mut self, r: &mut CdrReader<'_>) -> Result<(), CdrError> {
        self.header.decode_into(r)?;
        decode_seq_into(r, "Path.poses", &mut self.poses)
    }
}

ros_message!(
    Path,
    "nav_msgs/msg/Path",
    "nav_msgs::msg::dds_::Path_",
    "RIHS01_1957a5bb3cee5da65c4e52e52b65a93df227efce4c20f8458b36e73066ca334b"
);

// ---------------------------------------------------------------------------------------------
// astron_msgs

/// Body joints of an [`astron_msgs/msg/Person`](Person) (BODY_25).
pub const PERSON_JOINTS: usize = crate::wire::JOINTS;

/// `astron_msgs/msg/Person`'s `.msg` text.
pub const PERSON_MSG_DEFINITION: &str = "\
# One person seen by astron's perception (perception_bridge::wire::PersonWire).
# The recogniser's id for the person in this frame, not a track id.
string id
# x, y, z of the 25 body joints in BODY_25 order, metres, in the header's frame (map).
float64[75] joints
# Detection confidence of each joint in [0, 1]; 0 for a joint not detected.
float32[25] confidence
";

/// `astron_msgs/msg/Persons`'s `.msg` text.
pub const PERSONS_MSG_DEFINITION: &str = "\
# The persons of one camera frame (perception_bridge::wire::PersonsFrame).
std_msgs/Header header
astron_msgs/Person[] persons
";

/// The REP-2011 hash of [`PERSON_MSG_DEFINITION`] (computed by rosbags 0.11.9 after
/// registering the text; checked by `tests/ros2_interop.rs`).
pub const PERSON_TYPE_HASH: &str = "RIHS01_77aa8d4c3021f90d15572f948fd6a5ed2ccb0379b9866f6056031c08b7fc2287";

/// `astron_msgs/msg/Person`: one person, as `perception/persons` carries it (see
/// [`PERSON_MSG_DEFINITION`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Person {
    /// The recogniser's id for the person (decimal for ids from astron's wire).
    pub id: String,
    /// x, y, z of each joint in BODY_25 order, metres, in the header's frame.
    pub joints: [f64; 3 * PERSON_JOINTS],
    /// Each joint's confidence in [0, 1]; 0 for a joint not detected.
    pub confidence: [f32; PERSON_JOINTS],
}

impl Default for Person {
    fn default() -> Self {
        Self {
            id: String::new(),
            joints: [0.0; 3 * PERSON_JOINTS],
            confidence: [0.0; PERSON_JOINTS],
        }
    }
}

impl CdrStruct for Person {
    const MIN_CDR_BYTES: usize = 5 + 3 * PERSON_JOINTS * 8 + PERSON_JOINTS * 4;

    fn encode(&self, w: &mut CdrWriter) {
        w.string(&self.id);
        w.f64_array(&self.joints);
        w.f32_array(&self.confidence);
    }

    fn decode_into(&mut self, r: &mut CdrReader<'_>) -> Result<(), CdrError> {
        r.string_into("Person.id", &mut self.id)?;
        r.f64_array("Person.joints", &mut self.joints)?;
        r.f32_array("Person.confidence", &mut self.confidence)
    }
}

/// `astron_msgs/msg/Persons`: the persons of one camera frame (see
/// [`PERSONS_MSG_DEFINITION`]).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Persons {
    /// Stamp of the camera frame, and the joints' frame.
    pub header: Header,
    /// The persons.
    pub persons: Vec<Person>,
}

impl CdrStruct for Persons {
    const MIN_CDR_BYTES: usize = Header::MIN_CDR_BYTES + 4;

    fn encode(&self, w: &mut CdrWriter) {
        self.header.encode(w);
        encode_seq(w, &self.persons);
    }

    fn decode_into(&mut self, r: &mut CdrReader<'_>) -> Result<(), CdrError> {
        self.header.decode_into(r)?;
        decode_seq_into(r, "Persons.persons", &mut self.persons)
    }
}

ros_message!(
    Persons,
    "astron_msgs/msg/Persons",
    "astron_msgs::msg::dds_::Persons_",
    "RIHS01_c063c9507a4356c7acf9610357dda1fc64727e6b26fb8865fe41eedc89b028f4"
);

#[cfg(test)]
mod tests {
    use super::*;

    fn header(frame_id: &str) -> Header {
        Header {
            stamp: Time {
                sec: 1_700_000_123,
                nanosec: 456_789,
            },
            frame_id: frame_id.into(),
        }
    }

    fn pose(seed: f64) -> Pose {
        Pose {
            position: Point {
                x: seed,
                y: seed + 0.25,
                z: -seed,
            },
            orientation: Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.6,
                w: 0.8,
            },
        }
    }

    fn covariance(seed: f64) -> [f64; COVARIANCE_LEN] {
        core::array::from_fn(|i| seed + i as f64 * 0.01)
    }

    pub(super) fn laser_scan() -> LaserScan {
        LaserScan {
            header: header("laser"),
            angle_min: -1.5,
            angle_max: 1.5,
            angle_increment: 1.0,
            time_increment: 1e-4,
            scan_time: 0.025,
            range_min: 0.05,
            range_max: 30.0,
            ranges: vec![1.0, f32::INFINITY, 2.5, f32::NEG_INFINITY],
            intensities: vec![100.0, 0.0, 7.5, 1.0],
        }
    }

    fn round_trip<T: RosMessage + PartialEq + core::fmt::Debug>(message: T) -> Vec<u8> {
        let bytes = message.to_cdr();
        assert_eq!(&bytes[..4], &[0, 1, 0, 0]);
        assert_eq!(T::from_cdr(&bytes).unwrap(), message, "{}", T::TYPE_NAME);
        // Into a value that held something else, reusing its buffers.
        let mut reused = T::from_cdr(&bytes).unwrap();
        reused.read_cdr_into(&bytes).unwrap();
        assert_eq!(reused, message);
        // Writer reuse gives the same bytes.
        let mut writer = CdrWriter::new();
        StringMsg {
            data: "x".repeat(100),
        }
        .encode_cdr(&mut writer);
        assert_eq!(message.encode_cdr(&mut writer), &bytes[..]);
        // Up to 3 bytes of padding are fine; 4 are another type.
        let mut padded = bytes.clone();
        padded.extend_from_slice(&[0, 0, 0]);
        assert_eq!(T::from_cdr(&padded).unwrap(), message);
        padded.push(0);
        assert!(matches!(
            T::from_cdr(&padded),
            Err(CdrError::TrailingBytes { count: 4, .. })
        ));
        bytes
    }

    #[test]
    fn every_message_round_trips() {
        round_trip(laser_scan());
        round_trip(LaserScan::default());
        round_trip(Odometry {
            header: header("odom"),
            child_frame_id: "base_link".into(),
            pose: PoseWithCovariance {
                pose: pose(1.0),
                covariance: covariance(0.5),
            },
            twist: TwistWithCovariance {
                twist: Twist {
                    linear: Vector3 {
                        x: 0.3,
                        y: 0.0,
                        z: 0.0,
                    },
                    angular: Vector3 {
                        x: 0.0,
                        y: 0.0,
                        z: -0.2,
                    },
                },
                covariance: covariance(2.0),
            },
        });
        round_trip(PoseStamped {
            header: header("map"),
            pose: pose(3.0),
        });
        round_trip(PoseWithCovarianceStamped {
            header: header("map"),
            pose: PoseWithCovariance {
                pose: pose(-2.0),
                covariance: covariance(0.1),
            },
        });
        round_trip(Twist {
            linear: Vector3 {
                x: 0.5,
                y: 0.1,
                z: 0.0,
            },
            angular: Vector3 {
                x: 0.0,
                y: 0.0,
                z: 1.0,
            },
        });
        round_trip(TwistStamped {
            header: header("base_link"),
            twist: Twist::default(),
        });
        round_trip(Path {
            header: header("map"),
            poses: vec![
                PoseStamped {
                    header: header("m"),
                    pose: pose(1.0),
                },
                PoseStamped {
                    header: header("map2"),
                    pose: pose(2.0),
                },
            ],
        });
        round_trip(Path::default());
        round_trip(OccupancyGrid {
            header: header("map"),
            info: MapMetaData {
                map_load_time: Time { sec: 5, nanosec: 6 },
                resolution: 0.05,
                width: 3,
                height: 2,
                origin: pose(-10.0),
            },
            data: vec![-1, 0, 100, 50, 0, -1],
        });
        round_trip(TFMessage {
            transforms: vec![TransformStamped {
                header: header("odom"),
                child_frame_id: "base_link".into(),
                transform: Transform {
                    translation: Vector3 {
                        x: 1.0,
                        y: 2.0,
                        z: 0.0,
                    },
                    rotation: Quaternion::default(),
                },
            }],
        });
        round_trip(StringMsg {
            data: "héllo".into()
        });
        let mut person = Person {
            id: "7".into(),
            ..Person::default()
        };
        person.joints[4] = 1.25;
        person.confidence[24] = 0.5;
        round_trip(Persons {
            header: header("map"),
            persons: vec![person.clone(), Person::default()],
        });
    }

    #[test]
    fn laser_scan_layout_is_the_one_rosbags_writes() {
        // stamp 0..8, frame_id "laser" (len 6) 8..18, pad to 20, 7 floats 20..48, ranges count at
        // 48, 4 ranges 52..68, intensities count 68, 4 intensities 72..88.
        let bytes = laser_scan().to_cdr();
        assert_eq!(bytes.len(), 4 + 88);
        assert_eq!(&bytes[4 + 8..4 + 12], &6u32.to_le_bytes());
        assert_eq!(&bytes[4 + 18..4 + 20], &[0, 0]);
        assert_eq!(&bytes[4 + 20..4 + 24], &(-1.5f32).to_le_bytes());
        assert_eq!(&bytes[4 + 48..4 + 52], &4u32.to_le_bytes());
        assert_eq!(&bytes[4 + 56..4 + 60], &f32::INFINITY.to_le_bytes());
    }

    #[test]
    fn a_truncated_laser_scan_is_an_error_at_every_length() {
        let bytes = laser_scan().to_cdr();
        for len in 0..bytes.len() {
            let result = LaserScan::from_cdr(&bytes[..len]);
            assert!(result.is_err(), "{len} of {} bytes decoded", bytes.len());
        }
        assert!(LaserScan::from_cdr(&bytes).is_ok());
    }

    #[test]
    fn a_truncated_odometry_path_and_persons_are_errors_at_every_length() {
        let odometry = Odometry {
            header: header("odom"),
            child_frame_id: "base".into(),
            ..Odometry::default()
        }
        .to_cdr();
        for len in 0..odometry.len() {
            assert!(Odometry::from_cdr(&odometry[..len]).is_err(), "{len}");
        }
        let path = Path {
            header: header("map"),
            poses: vec![PoseStamped::default(); 2],
        }
        .to_cdr();
        for len in 0..path.len() {
            assert!(Path::from_cdr(&path[..len]).is_err(), "{len}");
        }
        let persons = Persons {
            header: header("map"),
            persons: vec![Person::default()],
        }
        .to_cdr();
        for len in 0..persons.len() {
            assert!(Persons::from_cdr(&persons[..len]).is_err(), "{len}");
        }
    }

    #[test]
    fn a_huge_sequence_count_is_refused_without_allocating() {
        let mut bytes = laser_scan().to_cdr();
        bytes[4 + 48..4 + 52].copy_from_slice(&u32::MAX.to_le_bytes());
        assert_eq!(
            LaserScan::from_cdr(&bytes),
            Err(CdrError::SequenceTooLong {
                field: "LaserScan.ranges",
                len: u32::MAX,
                remaining: 36
            })
        );
        // A sequence of structs checks against the structs' smallest size: 1000 poses in 100
        // bytes cannot be, so no Vec of 1000 is made.
        let mut path = Path {
            header: header("map"),
            poses: vec![PoseStamped::default()],
        }
        .to_cdr();
        let count_at = 4 + 8 + 4 + 4; // stamp, frame_id "map" (4 + 4)
        assert_eq!(&path[count_at..count_at + 4], &1u32.to_le_bytes());
        path[count_at..count_at + 4].copy_from_slice(&1000u32.to_le_bytes());
        assert!(matches!(
            Path::from_cdr(&path),
            Err(CdrError::SequenceTooLong {
                field: "Path.poses",
                len: 1000,
                ..
            })
        ));
    }

    /// Decodes `bytes` as every message type: none may panic, whatever the bytes.
    fn decode_as_everything(bytes: &[u8]) {
        let _ = LaserScan::from_cdr(bytes);
        let _ = Odometry::from_cdr(bytes);
        let _ = PoseStamped::from_cdr(bytes);
        let _ = PoseWithCovarianceStamped::from_cdr(bytes);
        let _ = Twist::from_cdr(bytes);
        let _ = TwistStamped::from_cdr(bytes);
        let _ = Path::from_cdr(bytes);
        let _ = OccupancyGrid::from_cdr(bytes);
        let _ = TFMessage::from_cdr(bytes);
        let _ = StringMsg::from_cdr(bytes);
        let _ = Persons::from_cdr(bytes);
    }

    proptest::proptest! {
        #[test]
        fn random_payloads_are_errors_or_messages_never_panics(
            big_endian in proptest::bool::ANY,
            body in proptest::collection::vec(proptest::num::u8::ANY, 0..600),
        ) {
            let mut bytes = vec![0, u8::from(!big_endian), 0, 0];
            bytes.extend_from_slice(&body);
            decode_as_everything(&bytes);
        }

        #[test]
        fn damaged_payloads_are_errors_or_messages_never_panics(
            flips in proptest::collection::vec((0usize..2000, proptest::num::u8::ANY), 1..8),
            cut in 0usize..2000,
        ) {
            let path = Path {
                header: header("map"),
                poses: vec![PoseStamped { header: header("m"), pose: pose(1.0) }; 3],
            };
            for good in [laser_scan().to_cdr(), path.to_cdr()] {
                let mut bytes = good.clone();
                for &(at, value) in &flips {
                    let at = 4 + at % (bytes.len() - 4);
                    bytes[at] = value;
                }
                bytes.truncate(cut.max(4).min(bytes.len()));
                decode_as_everything(&bytes);
            }
        }
    }

    #[test]
    fn min_cdr_bytes_are_never_more_than_an_encoding() {
        // The check against a lying count must not refuse a true one.
        fn check<T: CdrStruct>(value: T) {
            let mut writer = CdrWriter::new();
            value.encode(&mut writer);
            assert!(T::MIN_CDR_BYTES <= writer.as_bytes().len() - 4);
        }
        check(PoseStamped::default());
        check(TransformStamped::default());
        check(Person::default());
        check(Header::default());
        check(LaserScan::default());
        check(Odometry::default());
    }

    #[test]
    fn time_converts_nanoseconds_and_refuses_what_it_cannot_say() {
        let time = Time::from_nanos(1_700_000_000_123_456_789);
        assert_eq!(
            time,
            Time {
                sec: 1_700_000_000,
                nanosec: 123_456_789
            }
        );
        assert_eq!(time.to_nanos(), Some(1_700_000_000_123_456_789));
        assert_eq!(Time { sec: -1, nanosec: 0 }.to_nanos(), None);
        assert_eq!(
            Time {
                sec: 0,
                nanosec: 1_000_000_000
            }
            .to_nanos(),
            None
        );
        assert_eq!(Time::from_nanos(u64::MAX).sec, i32::MAX);
    }

    #[test]
    fn hashes_and_names_are_well_formed() {
        for (name, dds, hash) in [
            (
                LaserScan::TYPE_NAME,
                LaserScan::DDS_TYPE_NAME,
                LaserScan::TYPE_HASH,
            ),
            (Persons::TYPE_NAME, Persons::DDS_TYPE_NAME, Persons::TYPE_HASH),
            (
                TFMessage::TYPE_NAME,
                TFMessage::DDS_TYPE_NAME,
                TFMessage::TYPE_HASH,
            ),
        ] {
            let (package, rest) = name.split_once("/msg/").unwrap();
            assert_eq!(dds, format!("{package}::msg::dds_::{rest}_"));
            assert_eq!(hash.len(), 7 + 64);
            assert!(hash.starts_with("RIHS01_"));
        }
    }
}
