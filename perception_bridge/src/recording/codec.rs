//! Compact encoding of the wire types: postcard (varint integers, little-endian floats) of a
//! record that keeps only the used `count` entries of each fixed array and leaves out the
//! padding.
//!
//! Each wire type has a private serde record with the same fields in the same order; the
//! record is what postcard (the recording) and serde_json (the export) see, and
//! [`super::schema`] describes it. Encoding validates first, so a recording holds only frames
//! that a receiver would accept; decoding rebuilds the fixed-size frame and validates again.
//! Decoding never panics: every length is checked against the capacity and every byte string
//! against the wire type's rules.

use core::fmt;
use std::borrow::Cow;

use serde::{Deserialize, Serialize};

use super::topic::Topic;
use crate::wire::{
    CmdVel, FactWire, Gaze, Header, HriRequest, HriResult, JointWire, LatencySummary, MapFrame, ObjectWire,
    ObjectsFrame, Odometry, PersonWire, PersonsFrame, PlanPath, PoseFrame, RuntimeStatus, ScanFrame,
    TaskRequest, TaskStatus, WireError, WireName, WireText, JOINTS, MAX_MAP_CELLS, MAX_OBJECTS, MAX_PERSONS,
    MAX_PLAN_POINTS, MAX_RANGES, MAX_STATUS_PEOPLE, MAX_TASK_FACTS, MAX_TASK_PEOPLE, TEXT_BYTES,
};

/// Why a frame could not be encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EncodeError {
    /// The frame fails its wire type's validation (a receiver would reject it too).
    Invalid(WireError),
    /// The serializer refused the record. Cannot happen for the wire types of this build; an
    /// error rather than a panic in case a future record type can.
    Serializer,
}

impl fmt::Display for EncodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EncodeError::Invalid(error) => write!(f, "invalid frame: {error}"),
            EncodeError::Serializer => f.write_str("the serializer refused the record"),
        }
    }
}

impl std::error::Error for EncodeError {}

/// Why bytes could not be decoded into a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DecodeError {
    /// The bytes are not a postcard encoding of the topic's record (too short, a bad varint,
    /// a string that is not UTF-8).
    Malformed,
    /// A complete record is followed by more bytes.
    TrailingBytes,
    /// The record decodes but the frame fails validation (a count over capacity, a name too
    /// long, a non-finite number, an unknown code).
    Invalid(WireError),
}

impl fmt::Display for DecodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DecodeError::Malformed => f.write_str("not a postcard encoding of the record"),
            DecodeError::TrailingBytes => f.write_str("bytes left after the record"),
            DecodeError::Invalid(error) => write!(f, "invalid frame: {error}"),
        }
    }
}

impl std::error::Error for DecodeError {}

impl From<WireError> for DecodeError {
    fn from(error: WireError) -> Self {
        DecodeError::Invalid(error)
    }
}

/// A wire type that a recording can hold: its topic and its compact encoding.
pub trait WireMessage: Sized {
    /// The topic this type is published on.
    const TOPIC: Topic;

    /// Stamp and sequence number.
    fn header(&self) -> Header;

    /// Appends the postcard encoding of the frame's used content to `buf`, after validating
    /// the frame. On error `buf` is left as it was.
    fn encode(&self, buf: &mut Vec<u8>) -> Result<(), EncodeError>;

    /// The frame encoded in `bytes` (all of them), validated. Never panics.
    fn decode(bytes: &[u8]) -> Result<Self, DecodeError>;

    /// The frame as a [`Payload`].
    fn into_payload(self) -> Payload;
}

/// A decoded frame of any topic. The large frames are boxed so the enum stays small.
#[derive(Debug, Clone, PartialEq)]
pub enum Payload {
    /// `perception/persons`.
    Persons(Box<PersonsFrame>),
    /// `perception/scan`.
    Scan(Box<ScanFrame>),
    /// `localization/pose`.
    Pose(PoseFrame),
    /// `perception/objects`.
    Objects(Box<ObjectsFrame>),
    /// `base/cmd_vel`.
    CmdVel(CmdVel),
    /// `base/odom`.
    Odometry(Odometry),
    /// `hri/request`.
    HriRequest(HriRequest),
    /// `hri/result`.
    HriResult(HriResult),
    /// `camera/gaze`.
    Gaze(Gaze),
    /// `runtime/status`.
    Status(Box<RuntimeStatus>),
    /// `task/request`.
    TaskRequest(Box<TaskRequest>),
    /// `task/status`.
    TaskStatus(Box<TaskStatus>),
    /// `map` (1 MiB of cells: made and kept on the heap, see [`MapFrame::new_boxed`]).
    Map(Box<MapFrame>),
    /// `runtime/plan`.
    Plan(Box<PlanPath>),
}

/// Calls `$body` with `$frame` bound to the payload's frame, whatever its type.
macro_rules! with_frame {
    ($payload:expr, $frame:ident => $body:expr) => {
        match $payload {
            Payload::Persons($frame) => $body,
            Payload::Scan($frame) => $body,
            Payload::Pose($frame) => $body,
            Payload::Objects($frame) => $body,
            Payload::CmdVel($frame) => $body,
            Payload::Odometry($frame) => $body,
            Payload::HriRequest($frame) => $body,
            Payload::HriResult($frame) => $body,
            Payload::Gaze($frame) => $body,
            Payload::Status($frame) => $body,
            Payload::TaskRequest($frame) => $body,
            Payload::TaskStatus($frame) => $body,
            Payload::Map($frame) => $body,
            Payload::Plan($frame) => $body,
        }
    };
}

impl Payload {
    /// Decodes one postcard message of `topic` (see [`WireMessage::decode`]).
    pub fn decode(topic: Topic, bytes: &[u8]) -> Result<Payload, DecodeError> {
        fn decode_as<T: WireMessage>(bytes: &[u8]) -> Result<Payload, DecodeError> {
            T::decode(bytes).map(T::into_payload)
        }
        match topic {
            Topic::Persons => decode_as::<PersonsFrame>(bytes),
            Topic::Scan => decode_as::<ScanFrame>(bytes),
            Topic::Pose => decode_as::<PoseFrame>(bytes),
            Topic::Objects => decode_as::<ObjectsFrame>(bytes),
            Topic::CmdVel => decode_as::<CmdVel>(bytes),
            Topic::Odometry => decode_as::<Odometry>(bytes),
            Topic::HriRequest => decode_as::<HriRequest>(bytes),
            Topic::HriResult => decode_as::<HriResult>(bytes),
            Topic::Gaze => decode_as::<Gaze>(bytes),
            Topic::Status => decode_as::<RuntimeStatus>(bytes),
            Topic::TaskRequest => decode_as::<TaskRequest>(bytes),
            Topic::TaskStatus => decode_as::<TaskStatus>(bytes),
            // Not through `MapFrame::decode`, which returns the frame by value.
            Topic::Map => decode_map(bytes).map(Payload::Map),
            Topic::Plan => decode_as::<PlanPath>(bytes),
        }
    }

    /// The topic of the frame.
    pub fn topic(&self) -> Topic {
        match self {
            Payload::Persons(_) => Topic::Persons,
            Payload::Scan(_) => Topic::Scan,
            Payload::Pose(_) => Topic::Pose,
            Payload::Objects(_) => Topic::Objects,
            Payload::CmdVel(_) => Topic::CmdVel,
            Payload::Odometry(_) => Topic::Odometry,
            Payload::HriRequest(_) => Topic::HriRequest,
            Payload::HriResult(_) => Topic::HriResult,
            Payload::Gaze(_) => Topic::Gaze,
            Payload::Status(_) => Topic::Status,
            Payload::TaskRequest(_) => Topic::TaskRequest,
            Payload::TaskStatus(_) => Topic::TaskStatus,
            Payload::Map(_) => Topic::Map,
            Payload::Plan(_) => Topic::Plan,
        }
    }

    /// Stamp and sequence number of the frame.
    pub fn header(&self) -> Header {
        with_frame!(self, frame => frame.header)
    }

    /// [`WireMessage::encode`] of the frame.
    pub fn encode(&self, buf: &mut Vec<u8>) -> Result<(), EncodeError> {
        with_frame!(self, frame => frame.encode(buf))
    }

    /// The frame's record as JSON (the export's message encoding). Non-finite numbers become
    /// `null`, as JSON has no infinities.
    pub fn to_json(&self) -> Result<Vec<u8>, EncodeError> {
        with_frame!(self, frame => frame.record_json())
    }
}

/// The serde record of a wire type.
trait HasRecord: Sized {
    type Record<'a>: Serialize + Deserialize<'a>
    where
        Self: 'a;

    fn to_record(&self) -> Result<Self::Record<'_>, EncodeError>;

    fn from_record(record: Self::Record<'_>) -> Result<Self, DecodeError>;

    fn record_json(&self) -> Result<Vec<u8>, EncodeError> {
        serde_json::to_vec(&self.to_record()?).map_err(|_| EncodeError::Serializer)
    }
}

/// Appends through [`Extend`] to a borrowed buffer (postcard's `to_extend` takes its sink by
/// value).
struct Append<'a>(&'a mut Vec<u8>);

impl Extend<u8> for Append<'_> {
    fn extend<I: IntoIterator<Item = u8>>(&mut self, bytes: I) {
        self.0.extend(bytes);
    }
}

fn encode_with<T: HasRecord>(frame: &T, buf: &mut Vec<u8>) -> Result<(), EncodeError> {
    let record = frame.to_record()?;
    let start = buf.len();
    if postcard::to_extend(&record, Append(&mut *buf)).is_err() {
        buf.truncate(start);
        return Err(EncodeError::Serializer);
    }
    Ok(())
}

fn decode_with<T: HasRecord>(bytes: &[u8]) -> Result<T, DecodeError> {
    let (record, rest) =
        postcard::take_from_bytes::<T::Record<'_>>(bytes).map_err(|_| DecodeError::Malformed)?;
    if !rest.is_empty() {
        return Err(DecodeError::TrailingBytes);
    }
    T::from_record(record)
}

macro_rules! wire_message {
    ($wire:ty, $topic:ident, $variant:ident, boxed) => {
        wire_message!(@impl $wire, $topic, |frame| Payload::$variant(Box::new(frame)));
    };
    ($wire:ty, $topic:ident, $variant:ident) => {
        wire_message!(@impl $wire, $topic, |frame| Payload::$variant(frame));
    };
    (@impl $wire:ty, $topic:ident, |$frame:ident| $payload:expr) => {
        impl WireMessage for $wire {
            const TOPIC: Topic = Topic::$topic;

            fn header(&self) -> Header {
                self.header
            }

            fn encode(&self, buf: &mut Vec<u8>) -> Result<(), EncodeError> {
                encode_with(self, buf)
            }

            fn decode(bytes: &[u8]) -> Result<Self, DecodeError> {
                decode_with(bytes)
            }

            fn into_payload(self) -> Payload {
                let $frame = self;
                $payload
            }
        }
    };
}

wire_message!(PersonsFrame, Persons, Persons, boxed);
wire_message!(ScanFrame, Scan, Scan, boxed);
wire_message!(PoseFrame, Pose, Pose);
wire_message!(ObjectsFrame, Objects, Objects, boxed);
wire_message!(CmdVel, CmdVel, CmdVel);
wire_message!(Odometry, Odometry, Odometry);
wire_message!(HriRequest, HriRequest, HriRequest);
wire_message!(HriResult, HriResult, HriResult);
wire_message!(Gaze, Gaze, Gaze);
wire_message!(RuntimeStatus, Status, Status, boxed);
wire_message!(TaskRequest, TaskRequest, TaskRequest, boxed);
wire_message!(TaskStatus, TaskStatus, TaskStatus, boxed);
wire_message!(MapFrame, Map, Map, boxed);
wire_message!(PlanPath, Plan, Plan, boxed);

/// A `map` message decoded straight into a frame on the heap ([`MapFrame::new_boxed`]).
pub fn decode_map(bytes: &[u8]) -> Result<Box<MapFrame>, DecodeError> {
    let (record, rest) =
        postcard::take_from_bytes::<MapRecord<'_>>(bytes).map_err(|_| DecodeError::Malformed)?;
    if !rest.is_empty() {
        return Err(DecodeError::TrailingBytes);
    }
    map_from_record(record)
}

fn map_from_record(record: MapRecord<'_>) -> Result<Box<MapFrame>, DecodeError> {
    within(record.cells.len(), MAX_MAP_CELLS, "map.count")?;
    let mut frame = MapFrame::new_boxed();
    frame.header = record.header.into();
    frame.resolution = record.resolution;
    (frame.origin_x, frame.origin_y, frame.origin_yaw) =
        (record.origin_x, record.origin_y, record.origin_yaw);
    (frame.width, frame.height) = (record.width, record.height);
    frame.count = record.cells.len() as u32;
    frame.cells[..record.cells.len()].copy_from_slice(&record.cells);
    frame.validated()?;
    Ok(frame)
}

// ---- records ------------------------------------------------------------------------------
// Field order is the encoding: keep it equal to the shapes in `schema.rs` (a test checks).

#[derive(Serialize, Deserialize)]
struct HeaderRecord {
    stamp_ns: u64,
    seq: u64,
}

impl From<Header> for HeaderRecord {
    fn from(header: Header) -> Self {
        Self {
            stamp_ns: header.stamp_ns,
            seq: header.seq,
        }
    }
}

impl From<HeaderRecord> for Header {
    fn from(record: HeaderRecord) -> Self {
        Self {
            stamp_ns: record.stamp_ns,
            seq: record.seq,
        }
    }
}

fn name_of<'a>(name: &'a WireName, field: &'static str) -> Result<Cow<'a, str>, EncodeError> {
    name.validated(field)
        .map(Cow::Borrowed)
        .map_err(EncodeError::Invalid)
}

fn wire_name(name: &str, field: &'static str) -> Result<WireName, DecodeError> {
    WireName::new(name).ok_or(DecodeError::Invalid(WireError::BadName { field }))
}

fn within(count: usize, capacity: usize, field: &'static str) -> Result<(), DecodeError> {
    if count <= capacity {
        Ok(())
    } else {
        Err(DecodeError::Invalid(WireError::Capacity { field }))
    }
}

#[derive(Serialize, Deserialize)]
struct JointRecord {
    position_map: [f32; 3],
    confidence: f32,
}

#[derive(Serialize, Deserialize)]
struct PersonRecord {
    detection_id: u32,
    joints: [JointRecord; JOINTS],
}

#[derive(Serialize, Deserialize)]
struct PersonsRecord {
    header: HeaderRecord,
    persons: Vec<PersonRecord>,
}

impl HasRecord for PersonsFrame {
    type Record<'a> = PersonsRecord;

    fn to_record(&self) -> Result<PersonsRecord, EncodeError> {
        let persons = self.validated().map_err(EncodeError::Invalid)?;
        Ok(PersonsRecord {
            header: self.header.into(),
            persons: persons
                .iter()
                .map(|person| PersonRecord {
                    detection_id: person.detection_id,
                    joints: person.joints.map(|joint| JointRecord {
                        position_map: joint.position_map,
                        confidence: joint.confidence,
                    }),
                })
                .collect(),
        })
    }

    fn from_record(record: PersonsRecord) -> Result<Self, DecodeError> {
        within(record.persons.len(), MAX_PERSONS, "persons.count")?;
        let mut frame = PersonsFrame {
            header: record.header.into(),
            count: record.persons.len() as u32,
            ..PersonsFrame::default()
        };
        for (slot, person) in frame.persons.iter_mut().zip(record.persons) {
            *slot = PersonWire {
                detection_id: person.detection_id,
                joints: person.joints.map(|joint| JointWire {
                    position_map: joint.position_map,
                    confidence: joint.confidence,
                }),
            };
        }
        frame.validated()?;
        Ok(frame)
    }
}

#[derive(Serialize, Deserialize)]
struct MapRecord<'a> {
    header: HeaderRecord,
    resolution: f64,
    origin_x: f64,
    origin_y: f64,
    origin_yaw: f64,
    width: u32,
    height: u32,
    cells: Cow<'a, [i8]>,
}

impl HasRecord for MapFrame {
    type Record<'a> = MapRecord<'a>;

    fn to_record(&self) -> Result<MapRecord<'_>, EncodeError> {
        let cells = self.validated().map_err(EncodeError::Invalid)?;
        Ok(MapRecord {
            header: self.header.into(),
            resolution: self.resolution,
            origin_x: self.origin_x,
            origin_y: self.origin_y,
            origin_yaw: self.origin_yaw,
            width: self.width,
            height: self.height,
            cells: Cow::Borrowed(cells),
        })
    }

    /// Returns the frame by value, 1 MiB through the stack: [`Payload::decode`] and
    /// [`decode_map`] keep it on the heap instead.
    fn from_record(record: MapRecord<'_>) -> Result<Self, DecodeError> {
        map_from_record(record).map(|frame| *frame)
    }
}

#[derive(Serialize, Deserialize)]
struct ScanRecord<'a> {
    header: HeaderRecord,
    angle_min: f32,
    angle_increment: f32,
    range_min: f32,
    range_max: f32,
    ranges: Cow<'a, [f32]>,
}

impl HasRecord for ScanFrame {
    type Record<'a> = ScanRecord<'a>;

    fn to_record(&self) -> Result<ScanRecord<'_>, EncodeError> {
        let ranges = self.validated().map_err(EncodeError::Invalid)?;
        Ok(ScanRecord {
            header: self.header.into(),
            angle_min: self.angle_min,
            angle_increment: self.angle_increment,
            range_min: self.range_min,
            range_max: self.range_max,
            ranges: Cow::Borrowed(ranges),
        })
    }

    fn from_record(record: ScanRecord<'_>) -> Result<Self, DecodeError> {
        within(record.ranges.len(), MAX_RANGES, "scan.count")?;
        let mut frame = ScanFrame {
            header: record.header.into(),
            angle_min: record.angle_min,
            angle_increment: record.angle_increment,
            range_min: record.range_min,
            range_max: record.range_max,
            count: record.ranges.len() as u32,
            ..ScanFrame::default()
        };
        frame.ranges[..record.ranges.len()].copy_from_slice(&record.ranges);
        frame.validated()?;
        Ok(frame)
    }
}

#[derive(Serialize, Deserialize)]
struct PoseRecord {
    header: HeaderRecord,
    x: f64,
    y: f64,
    yaw: f64,
}

impl HasRecord for PoseFrame {
    type Record<'a> = PoseRecord;

    fn to_record(&self) -> Result<PoseRecord, EncodeError> {
        let (x, y, yaw) = self.validated().map_err(EncodeError::Invalid)?;
        Ok(PoseRecord {
            header: self.header.into(),
            x,
            y,
            yaw,
        })
    }

    fn from_record(record: PoseRecord) -> Result<Self, DecodeError> {
        let frame = PoseFrame {
            header: record.header.into(),
            x: record.x,
            y: record.y,
            yaw: record.yaw,
        };
        frame.validated()?;
        Ok(frame)
    }
}

#[derive(Serialize, Deserialize)]
struct ObjectRecord<'a> {
    #[serde(borrow)]
    id: Cow<'a, str>,
    #[serde(borrow)]
    label: Cow<'a, str>,
    pose: [f64; 3],
    shape_kind: u8,
    relation: u8,
    dimensions: [f64; 2],
    #[serde(borrow)]
    relation_target: Cow<'a, str>,
}

#[derive(Serialize, Deserialize)]
struct ObjectsRecord<'a> {
    header: HeaderRecord,
    revision: u64,
    #[serde(borrow)]
    objects: Vec<ObjectRecord<'a>>,
}

impl HasRecord for ObjectsFrame {
    type Record<'a> = ObjectsRecord<'a>;

    fn to_record(&self) -> Result<ObjectsRecord<'_>, EncodeError> {
        let objects = self.validated().map_err(EncodeError::Invalid)?;
        let objects = objects
            .iter()
            .map(|object| {
                Ok(ObjectRecord {
                    id: name_of(&object.id, "objects.id")?,
                    label: name_of(&object.label, "objects.label")?,
                    pose: object.pose,
                    shape_kind: object.shape_kind,
                    relation: object.relation,
                    dimensions: object.dimensions,
                    relation_target: name_of(&object.relation_target, "objects.relation_target")?,
                })
            })
            .collect::<Result<_, EncodeError>>()?;
        Ok(ObjectsRecord {
            header: self.header.into(),
            revision: self.revision,
            objects,
        })
    }

    fn from_record(record: ObjectsRecord<'_>) -> Result<Self, DecodeError> {
        within(record.objects.len(), MAX_OBJECTS, "objects.count")?;
        let mut frame = ObjectsFrame {
            header: record.header.into(),
            revision: record.revision,
            count: record.objects.len() as u32,
            ..ObjectsFrame::default()
        };
        for (slot, object) in frame.objects.iter_mut().zip(record.objects) {
            *slot = ObjectWire {
                id: wire_name(&object.id, "objects.id")?,
                label: wire_name(&object.label, "objects.label")?,
                pose: object.pose,
                shape_kind: object.shape_kind,
                relation: object.relation,
                reserved: [0; 6],
                dimensions: object.dimensions,
                relation_target: wire_name(&object.relation_target, "objects.relation_target")?,
            };
        }
        frame.validated()?;
        Ok(frame)
    }
}

#[derive(Serialize, Deserialize)]
struct CmdVelRecord {
    header: HeaderRecord,
    vx: f64,
    wz: f64,
}

impl HasRecord for CmdVel {
    type Record<'a> = CmdVelRecord;

    fn to_record(&self) -> Result<CmdVelRecord, EncodeError> {
        let (vx, wz) = self.validated().map_err(EncodeError::Invalid)?;
        Ok(CmdVelRecord {
            header: self.header.into(),
            vx,
            wz,
        })
    }

    fn from_record(record: CmdVelRecord) -> Result<Self, DecodeError> {
        let frame = CmdVel {
            header: record.header.into(),
            vx: record.vx,
            wz: record.wz,
        };
        frame.validated()?;
        Ok(frame)
    }
}

#[derive(Serialize, Deserialize)]
struct OdometryRecord {
    header: HeaderRecord,
    x: f64,
    y: f64,
    yaw: f64,
    vx: f64,
    wz: f64,
    applied_command_seq: u64,
    stale_stop: u8,
}

impl HasRecord for Odometry {
    type Record<'a> = OdometryRecord;

    fn to_record(&self) -> Result<OdometryRecord, EncodeError> {
        let [x, y, yaw, vx, wz] = self.validated().map_err(EncodeError::Invalid)?;
        Ok(OdometryRecord {
            header: self.header.into(),
            x,
            y,
            yaw,
            vx,
            wz,
            applied_command_seq: self.applied_command_seq,
            stale_stop: self.stale_stop,
        })
    }

    fn from_record(record: OdometryRecord) -> Result<Self, DecodeError> {
        let frame = Odometry {
            header: record.header.into(),
            x: record.x,
            y: record.y,
            yaw: record.yaw,
            vx: record.vx,
            wz: record.wz,
            applied_command_seq: record.applied_command_seq,
            stale_stop: record.stale_stop,
            reserved: [0; 7],
        };
        frame.validated()?;
        Ok(frame)
    }
}

#[derive(Serialize, Deserialize)]
struct HriRequestRecord<'a> {
    header: HeaderRecord,
    request_id: u64,
    #[serde(borrow)]
    action: Cow<'a, str>,
    #[serde(borrow)]
    target: Cow<'a, str>,
    #[serde(borrow)]
    affected: Cow<'a, str>,
    at: [f64; 2],
    #[serde(borrow)]
    destination: Cow<'a, str>,
}

impl HasRecord for HriRequest {
    type Record<'a> = HriRequestRecord<'a>;

    fn to_record(&self) -> Result<HriRequestRecord<'_>, EncodeError> {
        self.validate().map_err(EncodeError::Invalid)?;
        Ok(HriRequestRecord {
            header: self.header.into(),
            request_id: self.request_id,
            action: name_of(&self.action, "hri_request.action")?,
            target: name_of(&self.target, "hri_request.target")?,
            affected: name_of(&self.affected, "hri_request.affected")?,
            at: self.at,
            destination: name_of(&self.destination, "hri_request.destination")?,
        })
    }

    fn from_record(record: HriRequestRecord<'_>) -> Result<Self, DecodeError> {
        let frame = HriRequest {
            header: record.header.into(),
            request_id: record.request_id,
            action: wire_name(&record.action, "hri_request.action")?,
            target: wire_name(&record.target, "hri_request.target")?,
            affected: wire_name(&record.affected, "hri_request.affected")?,
            at: record.at,
            destination: wire_name(&record.destination, "hri_request.destination")?,
        };
        frame.validate()?;
        Ok(frame)
    }
}

#[derive(Serialize, Deserialize)]
struct HriResultRecord {
    header: HeaderRecord,
    request_id: u64,
    outcome: u8,
}

impl HasRecord for HriResult {
    type Record<'a> = HriResultRecord;

    fn to_record(&self) -> Result<HriResultRecord, EncodeError> {
        self.validate().map_err(EncodeError::Invalid)?;
        Ok(HriResultRecord {
            header: self.header.into(),
            request_id: self.request_id,
            outcome: self.outcome,
        })
    }

    fn from_record(record: HriResultRecord) -> Result<Self, DecodeError> {
        let frame = HriResult {
            header: record.header.into(),
            request_id: record.request_id,
            outcome: record.outcome,
            reserved: [0; 7],
        };
        frame.validate()?;
        Ok(frame)
    }
}

#[derive(Serialize, Deserialize)]
struct GazeRecord {
    header: HeaderRecord,
    pan: f64,
    point_map: [f64; 2],
}

// `Gaze` has no validation of its own (DESIGN.md §3 leaves its numbers to the head driver), so
// neither does its record: a recording keeps what was published.
impl HasRecord for Gaze {
    type Record<'a> = GazeRecord;

    fn to_record(&self) -> Result<GazeRecord, EncodeError> {
        Ok(GazeRecord {
            header: self.header.into(),
            pan: self.pan,
            point_map: self.point_map,
        })
    }

    fn from_record(record: GazeRecord) -> Result<Self, DecodeError> {
        Ok(Gaze {
            header: record.header.into(),
            pan: record.pan,
            point_map: record.point_map,
        })
    }
}

fn text_of<'a>(text: &'a WireText, field: &'static str) -> Result<Cow<'a, str>, EncodeError> {
    text.validated(field)
        .map(Cow::Borrowed)
        .map_err(EncodeError::Invalid)
}

#[derive(Serialize, Deserialize)]
struct FactRecord<'a> {
    #[serde(borrow)]
    subject: Cow<'a, str>,
    #[serde(borrow)]
    relation: Cow<'a, str>,
    #[serde(borrow)]
    object: Cow<'a, str>,
}

#[derive(Serialize, Deserialize)]
struct TaskRequestRecord<'a> {
    header: HeaderRecord,
    id: u64,
    kind: u8,
    has_yaw: u8,
    has_position: u8,
    goal: [f64; 3],
    tolerance: f64,
    yaw_tolerance: f64,
    #[serde(borrow)]
    facts: Vec<FactRecord<'a>>,
    #[serde(borrow)]
    people: Vec<Cow<'a, str>>,
    voice_importance: f64,
}

// Only well-formed requests are recorded (a malformed one is refused by the runtime, which
// counts it; the recorder counts it as not encodable), so a replay refuses nothing new.
impl HasRecord for TaskRequest {
    type Record<'a> = TaskRequestRecord<'a>;

    fn to_record(&self) -> Result<TaskRequestRecord<'_>, EncodeError> {
        self.validate().map_err(EncodeError::Invalid)?;
        let facts = (self.fact_count as usize).min(MAX_TASK_FACTS);
        let people = (self.people_count as usize).min(MAX_TASK_PEOPLE);
        Ok(TaskRequestRecord {
            header: self.header.into(),
            id: self.id,
            kind: self.kind,
            has_yaw: self.has_yaw,
            has_position: self.has_position,
            goal: self.goal,
            tolerance: self.tolerance,
            yaw_tolerance: self.yaw_tolerance,
            facts: self.facts[..facts]
                .iter()
                .map(|fact| {
                    Ok(FactRecord {
                        subject: name_of(&fact.subject, "task.facts.subject")?,
                        relation: name_of(&fact.relation, "task.facts.relation")?,
                        object: name_of(&fact.object, "task.facts.object")?,
                    })
                })
                .collect::<Result<_, EncodeError>>()?,
            people: self.people[..people]
                .iter()
                .map(|person| name_of(person, "task.people"))
                .collect::<Result<_, EncodeError>>()?,
            voice_importance: self.voice_importance,
        })
    }

    fn from_record(record: TaskRequestRecord<'_>) -> Result<Self, DecodeError> {
        within(record.facts.len(), MAX_TASK_FACTS, "task.fact_count")?;
        within(record.people.len(), MAX_TASK_PEOPLE, "task.people_count")?;
        let mut frame = TaskRequest {
            header: record.header.into(),
            id: record.id,
            kind: record.kind,
            has_yaw: record.has_yaw,
            has_position: record.has_position,
            fact_count: record.facts.len() as u8,
            people_count: record.people.len() as u8,
            goal: record.goal,
            tolerance: record.tolerance,
            yaw_tolerance: record.yaw_tolerance,
            voice_importance: record.voice_importance,
            ..TaskRequest::default()
        };
        for (slot, fact) in frame.facts.iter_mut().zip(&record.facts) {
            *slot = FactWire {
                subject: wire_name(&fact.subject, "task.facts.subject")?,
                relation: wire_name(&fact.relation, "task.facts.relation")?,
                object: wire_name(&fact.object, "task.facts.object")?,
            };
        }
        for (slot, person) in frame.people.iter_mut().zip(&record.people) {
            *slot = wire_name(person, "task.people")?;
        }
        frame.validate()?;
        Ok(frame)
    }
}

#[derive(Serialize, Deserialize)]
struct TaskStatusRecord<'a> {
    header: HeaderRecord,
    task_id: u64,
    state: u8,
    kind: u8,
    step_index: u32,
    #[serde(borrow)]
    step_label: Cow<'a, str>,
    remaining_cost: f64,
    #[serde(borrow)]
    strategy: Cow<'a, str>,
    #[serde(borrow)]
    reason: Cow<'a, str>,
}

impl HasRecord for TaskStatus {
    type Record<'a> = TaskStatusRecord<'a>;

    fn to_record(&self) -> Result<TaskStatusRecord<'_>, EncodeError> {
        self.validate().map_err(EncodeError::Invalid)?;
        Ok(TaskStatusRecord {
            header: self.header.into(),
            task_id: self.task_id,
            state: self.state,
            kind: self.kind,
            step_index: self.step_index,
            step_label: name_of(&self.step_label, "task_status.step_label")?,
            remaining_cost: self.remaining_cost,
            strategy: text_of(&self.strategy, "task_status.strategy")?,
            reason: text_of(&self.reason, "task_status.reason")?,
        })
    }

    fn from_record(record: TaskStatusRecord<'_>) -> Result<Self, DecodeError> {
        let text = |value: &str, field| {
            if value.len() > TEXT_BYTES || value.contains('\0') {
                Err(DecodeError::Invalid(WireError::BadName { field }))
            } else {
                Ok(WireText::new(value))
            }
        };
        let frame = TaskStatus {
            header: record.header.into(),
            task_id: record.task_id,
            state: record.state,
            kind: record.kind,
            reserved: [0; 2],
            step_index: record.step_index,
            step_label: wire_name(&record.step_label, "task_status.step_label")?,
            remaining_cost: record.remaining_cost,
            strategy: text(&record.strategy, "task_status.strategy")?,
            reason: text(&record.reason, "task_status.reason")?,
        };
        frame.validate()?;
        Ok(frame)
    }
}

#[derive(Serialize, Deserialize)]
struct PlanRecord<'a> {
    header: HeaderRecord,
    task_id: u64,
    step_index: u32,
    points: Cow<'a, [[f64; 2]]>,
}

impl HasRecord for PlanPath {
    type Record<'a> = PlanRecord<'a>;

    fn to_record(&self) -> Result<PlanRecord<'_>, EncodeError> {
        let points = self.validated().map_err(EncodeError::Invalid)?;
        Ok(PlanRecord {
            header: self.header.into(),
            task_id: self.task_id,
            step_index: self.step_index,
            points: Cow::Borrowed(points),
        })
    }

    fn from_record(record: PlanRecord<'_>) -> Result<Self, DecodeError> {
        within(record.points.len(), MAX_PLAN_POINTS, "plan.count")?;
        let mut frame = PlanPath {
            header: record.header.into(),
            task_id: record.task_id,
            step_index: record.step_index,
            count: record.points.len() as u32,
            ..PlanPath::default()
        };
        frame.points[..record.points.len()].copy_from_slice(&record.points);
        frame.validated()?;
        Ok(frame)
    }
}

#[derive(Serialize, Deserialize)]
struct LatencyRecord {
    p50_ns: u64,
    p99_ns: u64,
    max_ns: u64,
}

impl From<LatencySummary> for LatencyRecord {
    fn from(summary: LatencySummary) -> Self {
        Self {
            p50_ns: summary.p50_ns,
            p99_ns: summary.p99_ns,
            max_ns: summary.max_ns,
        }
    }
}

impl From<LatencyRecord> for LatencySummary {
    fn from(record: LatencyRecord) -> Self {
        Self {
            p50_ns: record.p50_ns,
            p99_ns: record.p99_ns,
            max_ns: record.max_ns,
        }
    }
}

#[derive(Serialize, Deserialize)]
struct StatusRecord<'a> {
    header: HeaderRecord,
    ticks: u64,
    overruns: u64,
    skipped_periods: u64,
    period: LatencyRecord,
    wake_latency: LatencyRecord,
    execution: LatencyRecord,
    rejected: [u64; 6],
    executor_state: u8,
    step_index: u32,
    #[serde(borrow)]
    step_label: Cow<'a, str>,
    plans_received: u64,
    destination: [f64; 2],
    reliabilities: Cow<'a, [f64]>,
}

// `RuntimeStatus` has no `validate()`; its record checks only what the encoding needs (the
// people count within capacity, the label a name).
impl HasRecord for RuntimeStatus {
    type Record<'a> = StatusRecord<'a>;

    fn to_record(&self) -> Result<StatusRecord<'_>, EncodeError> {
        let people = self.people as usize;
        if people > MAX_STATUS_PEOPLE {
            return Err(EncodeError::Invalid(WireError::Capacity {
                field: "status.people",
            }));
        }
        Ok(StatusRecord {
            header: self.header.into(),
            ticks: self.ticks,
            overruns: self.overruns,
            skipped_periods: self.skipped_periods,
            period: self.period.into(),
            wake_latency: self.wake_latency.into(),
            execution: self.execution.into(),
            rejected: self.rejected,
            executor_state: self.executor_state,
            step_index: self.step_index,
            step_label: name_of(&self.step_label, "status.step_label")?,
            plans_received: self.plans_received,
            destination: self.destination,
            reliabilities: Cow::Borrowed(&self.reliabilities[..people]),
        })
    }

    fn from_record(record: StatusRecord<'_>) -> Result<Self, DecodeError> {
        let people = record.reliabilities.len();
        within(people, MAX_STATUS_PEOPLE, "status.people")?;
        let mut frame = RuntimeStatus {
            header: record.header.into(),
            ticks: record.ticks,
            overruns: record.overruns,
            skipped_periods: record.skipped_periods,
            period: record.period.into(),
            wake_latency: record.wake_latency.into(),
            execution: record.execution.into(),
            rejected: record.rejected,
            executor_state: record.executor_state,
            step_index: record.step_index,
            step_label: wire_name(&record.step_label, "status.step_label")?,
            plans_received: record.plans_received,
            destination: record.destination,
            people: people as u32,
            ..RuntimeStatus::default()
        };
        frame.reliabilities[..people].copy_from_slice(&record.reliabilities);
        Ok(frame)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::wire::{executor_state, outcome, relation_kind, shape_kind};

    fn header(seq: u64) -> Header {
        Header {
            stamp_ns: 1_000_000_000 + seq * 25_000_000,
            seq,
        }
    }

    fn name(text: &str) -> WireName {
        WireName::new(text).unwrap()
    }

    /// One frame of every topic, every field away from its default.
    pub(crate) fn samples() -> Vec<Payload> {
        let mut persons = PersonsFrame {
            header: header(1),
            count: 2,
            ..PersonsFrame::default()
        };
        for (index, person) in persons.persons[..2].iter_mut().enumerate() {
            person.detection_id = 7 + index as u32;
            for (joint_index, joint) in person.joints.iter_mut().enumerate() {
                joint.position_map = [1.0 + index as f32, 0.5 * joint_index as f32, 1.2];
                joint.confidence = (joint_index as f32 / JOINTS as f32).min(1.0);
            }
        }
        let mut scan = ScanFrame {
            header: header(2),
            angle_min: -2.0,
            angle_increment: 0.004,
            range_min: 0.05,
            range_max: 20.0,
            count: 1000,
            ..ScanFrame::default()
        };
        for (index, range) in scan.ranges[..1000].iter_mut().enumerate() {
            *range = 0.5 + index as f32 * 0.01;
        }
        scan.ranges[10] = f32::INFINITY;
        let mut objects = ObjectsFrame {
            header: header(3),
            revision: 4,
            count: 3,
            ..ObjectsFrame::default()
        };
        objects.objects[0] = ObjectWire {
            id: name("table1"),
            label: name("table"),
            pose: [0.0, 3.0, 0.1],
            shape_kind: shape_kind::RECT,
            dimensions: [1.2, 0.8],
            ..ObjectWire::default()
        };
        objects.objects[1] = ObjectWire {
            id: name("person1"),
            label: name("person"),
            pose: [1.0, 3.0, 3.0],
            shape_kind: shape_kind::CIRCLE,
            relation: relation_kind::SEATED_ON,
            dimensions: [0.25, 0.0],
            relation_target: name("chair1"),
            ..ObjectWire::default()
        };
        objects.objects[2] = ObjectWire {
            id: name("bottle1"),
            label: name("bottle"),
            relation: relation_kind::ON,
            relation_target: name("table1"),
            ..ObjectWire::default()
        };
        let mut status = RuntimeStatus {
            header: header(9),
            ticks: 1234,
            overruns: 2,
            skipped_periods: 1,
            period: LatencySummary {
                p50_ns: 10_000_000,
                p99_ns: 10_200_000,
                max_ns: 11_000_000,
            },
            wake_latency: LatencySummary {
                p50_ns: 50_000,
                p99_ns: 120_000,
                max_ns: 400_000,
            },
            execution: LatencySummary {
                p50_ns: 200_000,
                p99_ns: 300_000,
                max_ns: 900_000,
            },
            rejected: [1, 0, 2, 0, 0, 3],
            executor_state: executor_state::EXECUTING,
            step_index: 2,
            step_label: name("speech2"),
            plans_received: 3,
            destination: [2.0, 6.0],
            people: 2,
            ..RuntimeStatus::default()
        };
        status.reliabilities[..2].copy_from_slice(&[0.8, 0.41]);
        let mut scene = TaskRequest {
            header: header(10),
            id: 41,
            kind: crate::wire::task_kind::SCENE,
            fact_count: 2,
            ..TaskRequest::default()
        };
        scene.facts[0] = FactWire {
            subject: name("bottle1"),
            relation: name("on"),
            object: name("table4"),
        };
        scene.facts[1] = FactWire {
            subject: name("person4"),
            relation: name("holds"),
            object: name("bottle"),
        };
        let task_status = TaskStatus {
            header: header(12),
            task_id: 41,
            state: crate::wire::task_state::ACTIVE,
            kind: crate::wire::task_kind::SCENE,
            step_index: 1,
            step_label: name("pick_up"),
            remaining_cost: 4.25,
            strategy: WireText::new("bottle1 on table4"),
            ..TaskStatus::default()
        };
        let mut plan = PlanPath {
            header: header(15),
            task_id: 41,
            step_index: 2,
            count: 3,
            ..PlanPath::default()
        };
        plan.points[..3].copy_from_slice(&[[0.5, -1.25], [1.0, 0.0], [2.25, 3.5]]);
        vec![
            Payload::Persons(Box::new(persons)),
            Payload::Scan(Box::new(scan)),
            Payload::Pose(PoseFrame {
                header: header(3),
                x: 0.5,
                y: -1.25,
                yaw: 1.57,
            }),
            Payload::Objects(Box::new(objects)),
            Payload::CmdVel(CmdVel {
                header: header(4),
                vx: 0.3,
                wz: -0.2,
            }),
            Payload::Odometry(Odometry {
                header: header(5),
                x: 0.1,
                y: 0.2,
                yaw: 0.3,
                vx: 0.4,
                wz: 0.5,
                applied_command_seq: 4,
                stale_stop: 1,
                reserved: [0; 7],
            }),
            Payload::HriRequest(HriRequest {
                header: header(6),
                request_id: 17,
                action: name("place"),
                target: name("bottle1"),
                affected: name("bottle1"),
                at: [0.9, 0.6],
                destination: name("table4"),
            }),
            Payload::HriResult(HriResult {
                header: header(7),
                request_id: 17,
                outcome: outcome::FAILED,
                reserved: [0; 7],
            }),
            Payload::Gaze(Gaze {
                header: header(8),
                pan: -0.4,
                point_map: [1.0, 3.0],
            }),
            Payload::Status(Box::new(status)),
            Payload::TaskRequest(Box::new(scene)),
            Payload::TaskStatus(Box::new(task_status)),
            Payload::Map(small_map(header(14))),
            Payload::Plan(Box::new(plan)),
        ]
    }

    /// A 4 × 3 map: free, occupied, unknown and a grey cell.
    pub(crate) fn small_map(header: Header) -> Box<MapFrame> {
        let mut map = MapFrame::new_boxed();
        map.header = header;
        map.resolution = 0.05;
        (map.origin_x, map.origin_y, map.origin_yaw) = (-1.0, 2.5, 0.1);
        (map.width, map.height, map.count) = (4, 3, 12);
        map.cells[..12].copy_from_slice(&[0, 0, 100, 100, -1, 0, 0, 100, 0, 0, 65, 0]);
        map
    }

    #[test]
    fn a_map_frame_encodes_its_used_cells_only_and_bad_ones_are_refused() {
        let map = small_map(Header { stamp_ns: 1, seq: 1 });
        let mut bytes = Vec::new();
        map.encode(&mut bytes).unwrap();
        // Header (2), 4 doubles, width, height, a one-byte count, 12 cells.
        assert_eq!(bytes.len(), 2 + 32 + 1 + 1 + 1 + 12);
        assert_eq!(decode_map(&bytes).as_ref(), Ok(&map));
        // A cell value outside −1, 0–100 (the 12th cell is the last byte).
        let mut bad = bytes.clone();
        *bad.last_mut().unwrap() = 101;
        assert_eq!(
            decode_map(&bad),
            Err(DecodeError::Invalid(WireError::OutOfRange { field: "map.cells" }))
        );
        // Width 5 for 12 cells.
        let mut bad = bytes.clone();
        bad[2 + 32] = 5;
        assert_eq!(
            decode_map(&bad),
            Err(DecodeError::Invalid(WireError::OutOfRange { field: "map.count" }))
        );
        let mut nan = map.clone();
        nan.origin_x = f64::NAN;
        assert!(nan.encode(&mut Vec::new()).is_err());
    }

    #[test]
    fn a_plan_encodes_its_used_points_only_and_bad_ones_are_refused() {
        let Some(Payload::Plan(plan)) = samples().pop() else {
            panic!("the last sample is the plan");
        };
        let mut bytes = Vec::new();
        plan.encode(&mut bytes).unwrap();
        // The used points only: 3 of two doubles more than an empty path.
        let mut empty_bytes = Vec::new();
        PlanPath { count: 0, ..*plan }.encode(&mut empty_bytes).unwrap();
        assert_eq!(bytes.len(), empty_bytes.len() + 3 * 16);
        let prefix = empty_bytes.len() - 1;
        assert_eq!(PlanPath::decode(&bytes).as_ref(), Ok(&*plan));
        // The last coordinate made a NaN.
        let mut bad = bytes.clone();
        let end = bad.len();
        bad[end - 8..].copy_from_slice(&f64::NAN.to_le_bytes());
        assert_eq!(
            PlanPath::decode(&bad),
            Err(DecodeError::Invalid(WireError::NonFinite {
                field: "plan.points"
            }))
        );
        // A count over the capacity (513 as a varint) is refused before any point is read.
        let mut over = bytes[..prefix].to_vec();
        over.extend_from_slice(&[0x81, 0x04]);
        over.extend(std::iter::repeat_n(0u8, 513 * 16));
        assert_eq!(
            PlanPath::decode(&over),
            Err(DecodeError::Invalid(WireError::Capacity { field: "plan.count" }))
        );
        let mut nan = *plan;
        nan.points[0][0] = f64::INFINITY;
        assert!(nan.encode(&mut Vec::new()).is_err());
    }

    #[test]
    fn every_task_kind_round_trips_through_postcard() {
        let mut approach = TaskRequest {
            header: header(11),
            id: 42,
            kind: crate::wire::task_kind::APPROACH,
            people_count: 1,
            voice_importance: 0.9,
            ..TaskRequest::default()
        };
        approach.people[0] = name("person4");
        let goto = TaskRequest {
            header: header(13),
            id: 40,
            kind: crate::wire::task_kind::GOTO,
            has_yaw: 1,
            goal: [2.0, 6.0, 1.57],
            tolerance: 0.3,
            yaw_tolerance: 0.2,
            ..TaskRequest::default()
        };
        for request in [approach, goto] {
            let payload = Payload::TaskRequest(Box::new(request));
            let mut bytes = Vec::new();
            payload.encode(&mut bytes).unwrap();
            assert_eq!(Payload::decode(Topic::TaskRequest, &bytes), Ok(payload));
        }
        let bad = TaskRequest {
            goal: [f64::NAN, 0.0, 0.0],
            ..goto
        };
        assert!(Payload::TaskRequest(Box::new(bad))
            .encode(&mut Vec::new())
            .is_err());
    }

    #[test]
    fn every_topic_round_trips_through_postcard() {
        let samples = samples();
        assert_eq!(samples.len(), Topic::COUNT);
        for (payload, topic) in samples.iter().zip(Topic::ALL) {
            assert_eq!(payload.topic(), topic);
            let mut bytes = vec![0xAA]; // encode appends
            payload.encode(&mut bytes).unwrap();
            assert_eq!(
                Payload::decode(topic, &bytes[1..]).as_ref(),
                Ok(payload),
                "{topic}"
            );
        }
    }

    #[test]
    fn only_used_entries_are_encoded() {
        let scan = ScanFrame {
            angle_increment: 0.01,
            range_max: 10.0,
            count: 3,
            ..ScanFrame::default()
        };
        let mut bytes = Vec::new();
        scan.encode(&mut bytes).unwrap();
        // Header (2 one-byte varints), 4 floats, a one-byte count, 3 floats.
        assert_eq!(bytes.len(), 2 + 16 + 1 + 12);
        assert!(core::mem::size_of::<ScanFrame>() > 4 * MAX_RANGES);
    }

    #[test]
    fn invalid_frames_are_refused_and_leave_the_buffer_alone() {
        let command = CmdVel {
            vx: f64::NAN,
            ..CmdVel::default()
        };
        let mut bytes = vec![1, 2, 3];
        assert_eq!(
            command.encode(&mut bytes),
            Err(EncodeError::Invalid(WireError::NonFinite { field: "cmd_vel.vx" }))
        );
        assert_eq!(bytes, [1, 2, 3]);
        let status = RuntimeStatus {
            people: MAX_STATUS_PEOPLE as u32 + 1,
            ..RuntimeStatus::default()
        };
        assert!(status.encode(&mut bytes).is_err());
    }

    #[test]
    fn decoding_checks_length_capacity_and_validation() {
        let mut bytes = Vec::new();
        CmdVel::default().encode(&mut bytes).unwrap();
        assert_eq!(
            CmdVel::decode(&bytes[..bytes.len() - 1]),
            Err(DecodeError::Malformed)
        );
        bytes.push(0);
        assert_eq!(CmdVel::decode(&bytes), Err(DecodeError::TrailingBytes));

        // A NaN forward speed: header 0, 0, then vx = NaN, wz = 0.
        let mut nan = vec![0, 0];
        nan.extend_from_slice(&f64::NAN.to_le_bytes());
        nan.extend_from_slice(&0f64.to_le_bytes());
        assert_eq!(
            CmdVel::decode(&nan),
            Err(DecodeError::Invalid(WireError::NonFinite { field: "cmd_vel.vx" }))
        );

        // A scan that claims one range more than the capacity.
        let mut scan = vec![0, 0];
        for value in [0.0f32, 0.01, 0.0, 10.0] {
            scan.extend_from_slice(&value.to_le_bytes());
        }
        let count = MAX_RANGES as u32 + 1;
        scan.extend_from_slice(&[(count & 0x7f) as u8 | 0x80, (count >> 7) as u8]);
        scan.extend(std::iter::repeat_n(0u8, 4 * count as usize));
        assert_eq!(
            ScanFrame::decode(&scan),
            Err(DecodeError::Invalid(WireError::Capacity { field: "scan.count" }))
        );
    }

    #[test]
    fn names_longer_than_the_wire_capacity_are_refused() {
        let mut bytes = Vec::new();
        HriRequest::default().encode(&mut bytes).unwrap();
        // header (2), request id (1), then the action name: length 0 → make it 33 bytes.
        let mut long = bytes[..3].to_vec();
        long.push(33);
        long.extend(std::iter::repeat_n(b'a', 33));
        long.extend_from_slice(&bytes[4..]);
        assert_eq!(
            HriRequest::decode(&long),
            Err(DecodeError::Invalid(WireError::BadName {
                field: "hri_request.action"
            }))
        );
    }
}
