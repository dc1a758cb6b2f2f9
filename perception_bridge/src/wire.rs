//! Wire types: the payloads of every topic of DESIGN.md §3, as they lie in iceoryx2 shared
//! memory.
//!
//! Every type is `#[repr(C)]`, [`ZeroCopySend`] and of fixed size: no pointers, no heap, no
//! nalgebra or heapless fields, so a subscriber in another process reads the publisher's bytes
//! in place. Variable-length content is a fixed array plus a count. Each type carries a
//! versioned `type_name` (`astron.<Type>.v<N>`); iceoryx2 refuses to connect ports whose type
//! names or layouts differ, so a process built from another version fails at start-up, not
//! with garbage.
//!
//! Every payload starts with a [`Header`]: a monotonic stamp in nanoseconds and a per-publisher
//! sequence number. The `validated()` functions are the only way to read a payload's numbers:
//! they reject non-finite or out-of-range values with a [`WireError`] naming the field, so the
//! receiver counts the frame as rejected and keeps its last good value.
//!
//! ```
//! use perception_bridge::wire::{CmdVel, Header, WireError};
//!
//! let good = CmdVel { header: Header { stamp_ns: 1, seq: 1 }, vx: 0.3, wz: 0.0 };
//! assert!(good.validated().is_ok());
//! let bad = CmdVel { vx: f64::NAN, ..good };
//! assert_eq!(bad.validated().unwrap_err(), WireError::NonFinite { field: "cmd_vel.vx" });
//! ```

use core::fmt;

use iceoryx2::prelude::ZeroCopySend;

/// Most persons in one frame.
pub const MAX_PERSONS: usize = 16;
/// Body joints per person (BODY_25 order).
pub const JOINTS: usize = 25;
/// Most ranges in one laser scan.
pub const MAX_RANGES: usize = 2048;
/// A laser scan is rejected as blind when fewer than this percentage of its beams return (a
/// range in `[range_min, range_max)`). A blocked window, a failed sensor or a driver fault reads
/// as no return or as ranges below `range_min`, and the planner and the safety stop would take
/// either as free space. In a room nearly every beam returns; in an open hall with a 10 m laser,
/// most do.
pub const MIN_SCAN_RETURN_PERCENT: usize = 5;
/// Most semantic map objects in one frame.
pub const MAX_OBJECTS: usize = 64;
/// Bytes of a fixed-capacity name (object ids, labels), UTF-8, NUL-padded.
pub const NAME_BYTES: usize = 32;
/// Most reliabilities reported in one status frame.
pub const MAX_STATUS_PEOPLE: usize = 8;

/// Why a payload was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WireError {
    /// A number is NaN or infinite.
    NonFinite {
        /// The field.
        field: &'static str,
    },
    /// A number lies outside its allowed range.
    OutOfRange {
        /// The field.
        field: &'static str,
    },
    /// A count exceeds the payload's capacity.
    Capacity {
        /// The field.
        field: &'static str,
    },
    /// A name is not valid UTF-8 or is not NUL-padded.
    BadName {
        /// The field.
        field: &'static str,
    },
    /// An enumeration code is unknown.
    UnknownCode {
        /// The field.
        field: &'static str,
    },
    /// Too few beams of a laser scan return (see [`MIN_SCAN_RETURN_PERCENT`] and
    /// [`ScanFrame::usable`]).
    Blind {
        /// The field.
        field: &'static str,
    },
}

impl WireError {
    /// The offending field.
    pub fn field(self) -> &'static str {
        match self {
            WireError::NonFinite { field }
            | WireError::OutOfRange { field }
            | WireError::Capacity { field }
            | WireError::BadName { field }
            | WireError::UnknownCode { field }
            | WireError::Blind { field } => field,
        }
    }
}

impl fmt::Display for WireError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            WireError::NonFinite { field } => write!(f, "{field}: not a finite number"),
            WireError::OutOfRange { field } => write!(f, "{field}: out of range"),
            WireError::Capacity { field } => write!(f, "{field}: count exceeds the capacity"),
            WireError::BadName { field } => write!(f, "{field}: not a NUL-padded UTF-8 name"),
            WireError::UnknownCode { field } => write!(f, "{field}: unknown code"),
            WireError::Blind { field } => write!(
                f,
                "{field}: fewer than {MIN_SCAN_RETURN_PERCENT} % of the beams return (a blind laser)"
            ),
        }
    }
}

impl std::error::Error for WireError {}

fn finite64(value: f64, field: &'static str) -> Result<f64, WireError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(WireError::NonFinite { field })
    }
}

fn finite32(value: f32, field: &'static str) -> Result<f32, WireError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(WireError::NonFinite { field })
    }
}

fn count(value: u32, capacity: usize, field: &'static str) -> Result<usize, WireError> {
    let value = value as usize;
    if value <= capacity {
        Ok(value)
    } else {
        Err(WireError::Capacity { field })
    }
}

/// Most cells of a [`MapFrame`]: 1024 × 1024 (51.2 m a side at 5 cm; the depot map has
/// 604 × 307). The frame is 1 MiB of cells in shared memory, published with history 1.
pub const MAX_MAP_CELLS: usize = 1024 * 1024;
/// Longest side of a [`MapFrame`], cells.
pub const MAX_MAP_SIDE: u32 = 4096;

/// `map`: an occupancy grid that replaces the static map (`nav_msgs/OccupancyGrid`): cells
/// row-major from the bottom row, −1 unknown, 0 (free) to 100 (occupied); cell `(0, 0)`'s
/// lower-left corner at the origin pose, columns along its x axis.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("astron.MapFrame.v1")]
pub struct MapFrame {
    /// Stamp of the map.
    pub header: Header,
    /// Side of a cell, metres, within `planner::limits::MIN_GRID_RESOLUTION`–`MAX_GRID_RESOLUTION`.
    pub resolution: f64,
    /// Origin pose in the map frame: x, metres.
    pub origin_x: f64,
    /// Origin y, metres.
    pub origin_y: f64,
    /// Origin yaw, radians.
    pub origin_yaw: f64,
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// Cells used: `width · height`, at most [`MAX_MAP_CELLS`].
    pub count: u32,
    /// Cell values.
    pub cells: [i8; MAX_MAP_CELLS],
}

impl Default for MapFrame {
    fn default() -> Self {
        Self {
            header: Header::default(),
            resolution: 0.0,
            origin_x: 0.0,
            origin_y: 0.0,
            origin_yaw: 0.0,
            width: 0,
            height: 0,
            count: 0,
            cells: [0; MAX_MAP_CELLS],
        }
    }
}

impl MapFrame {
    /// An empty frame (as [`MapFrame::default`]) made on the heap: the 1 MiB of cells never
    /// passes through the stack, which a debug build or a thread with a small stack (a test
    /// thread's 2 MiB) would not survive.
    #[allow(unsafe_code)]
    pub fn new_boxed() -> Box<MapFrame> {
        let layout = std::alloc::Layout::new::<MapFrame>();
        // SAFETY: the layout is `MapFrame`'s (not zero-sized); a null pointer goes to the
        // allocation-error handler. Every field of `MapFrame` (and of `Header`) is an integer,
        // a float or an array of integers, for which all-zero bytes are a valid value (what
        // `Default` gives), and memory from the global allocator with `MapFrame`'s layout is
        // what `Box::from_raw` takes over.
        unsafe {
            let frame = std::alloc::alloc_zeroed(layout).cast::<MapFrame>();
            if frame.is_null() {
                std::alloc::handle_alloc_error(layout);
            }
            Box::from_raw(frame)
        }
    }

    /// The used cells, after checking: finite resolution and origin, a positive resolution, no
    /// side over [`MAX_MAP_SIDE`], `count = width · height` within [`MAX_MAP_CELLS`], and every
    /// value −1 or 0–100. The planner checks the rest when the cells become its grid
    /// (`planner::occupancy::OccupancyGrid::from_cells`: resolution and extent limits).
    pub fn validated(&self) -> Result<&[i8], WireError> {
        let resolution = finite64(self.resolution, "map.resolution")?;
        if resolution <= 0.0 {
            return Err(WireError::OutOfRange {
                field: "map.resolution",
            });
        }
        finite64(self.origin_x, "map.origin_x")?;
        finite64(self.origin_y, "map.origin_y")?;
        finite64(self.origin_yaw, "map.origin_yaw")?;
        if self.width == 0 || self.width > MAX_MAP_SIDE {
            return Err(WireError::OutOfRange { field: "map.width" });
        }
        if self.height == 0 || self.height > MAX_MAP_SIDE {
            return Err(WireError::OutOfRange { field: "map.height" });
        }
        let count = count(self.count, MAX_MAP_CELLS, "map.count")?;
        if count as u64 != u64::from(self.width) * u64::from(self.height) {
            return Err(WireError::OutOfRange { field: "map.count" });
        }
        let cells = &self.cells[..count];
        if cells.iter().any(|&v| !(v == -1 || (0..=100).contains(&v))) {
            return Err(WireError::OutOfRange { field: "map.cells" });
        }
        Ok(cells)
    }
}

/// Most points of a [`PlanPath`]: a grid A* path at 5 cm cells is 25 m long at 512 points;
/// a longer one is thinned to fit ([`thin_polyline`]).
pub const MAX_PLAN_POINTS: usize = 512;

/// `runtime/plan`: the path the executor follows now (`nav_msgs/Path`'s content), map frame,
/// metres: from the robot's position along the path to the current step's destination.
/// Published when that path changes (a new plan, a new step, a re-plan of an approach or after
/// a map update) and once a second otherwise; `count` 0 when there is no task or the current
/// step is not a movement.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("astron.PlanPath.v1")]
pub struct PlanPath {
    /// Stamp of the tick that published it.
    pub header: Header,
    /// The task's id as `task/status` names it (0: no task, or the scenario's own task 0).
    pub task_id: u64,
    /// Index of the plan's current step (0 in an approach task, which has one movement).
    pub step_index: u32,
    /// Points used, at most [`MAX_PLAN_POINTS`].
    pub count: u32,
    /// The path's points, `[x, y]`, map frame, metres.
    pub points: [[f64; 2]; MAX_PLAN_POINTS],
}

impl Default for PlanPath {
    fn default() -> Self {
        Self {
            header: Header::default(),
            task_id: 0,
            step_index: 0,
            count: 0,
            points: [[0.0; 2]; MAX_PLAN_POINTS],
        }
    }
}

impl PlanPath {
    /// The used points, after checking: `count` within [`MAX_PLAN_POINTS`], every coordinate
    /// finite.
    pub fn validated(&self) -> Result<&[[f64; 2]], WireError> {
        let count = count(self.count, MAX_PLAN_POINTS, "plan.count")?;
        let points = &self.points[..count];
        if points.iter().flatten().any(|value| !value.is_finite()) {
            return Err(WireError::NonFinite { field: "plan.points" });
        }
        Ok(points)
    }

    /// Fills in the polyline of `len` points, `point(i)` the i-th, thinned to fit
    /// ([`thin_polyline`] with `tolerance`). Does not allocate.
    pub fn set_points(&mut self, len: usize, point: impl Fn(usize) -> [f64; 2], tolerance: f64) {
        self.count = thin_polyline(len, point, tolerance, &mut self.points) as u32;
    }
}

/// Most original points one thinned segment may stand for: bounds the work of
/// [`thin_polyline`] to `len · THIN_WINDOW` distance checks per pass.
const THIN_WINDOW: usize = 64;

/// Writes the polyline of `len` points (`point(i)` the i-th) into `out` and returns how many
/// points it wrote. A polyline that fits is copied as it is. A longer one is thinned, keeping
/// its first and last point and only original points: greedily, each kept point is followed by
/// the farthest later one (at most [`THIN_WINDOW`] ahead) such that every point between lies
/// within `tolerance` of the segment joining them. The thinned polyline then lies within
/// `tolerance` of the original and the original within `tolerance` of it (each original point
/// projects continuously onto its segment). When that does not fit, the tolerance is doubled
/// and the thinning repeated, up to 8 times; beyond that (more than `out.len() · 64` points)
/// the points are taken at even index steps. Does not allocate; `tolerance` ≤ 0 or not finite
/// is taken as 1 mm.
pub fn thin_polyline(
    len: usize,
    point: impl Fn(usize) -> [f64; 2],
    tolerance: f64,
    out: &mut [[f64; 2]],
) -> usize {
    let capacity = out.len();
    if len <= capacity {
        for (index, slot) in out.iter_mut().take(len).enumerate() {
            *slot = point(index);
        }
        return len;
    }
    if capacity < 2 {
        if let Some(slot) = out.first_mut() {
            *slot = point(len - 1);
        }
        return capacity;
    }
    let mut tolerance = if tolerance.is_finite() && tolerance > 0.0 {
        tolerance
    } else {
        1e-3
    };
    for _ in 0..8 {
        if let Some(written) = thin_once(len, &point, tolerance, out) {
            return written;
        }
        tolerance *= 2.0;
    }
    // Even index steps from the first point to the last.
    let last = len - 1;
    for (slot_index, slot) in out.iter_mut().enumerate() {
        *slot = point(slot_index * last / (capacity - 1));
    }
    capacity
}

/// One greedy pass of [`thin_polyline`]; `None` when the result does not fit in `out`.
fn thin_once(
    len: usize,
    point: &impl Fn(usize) -> [f64; 2],
    tolerance: f64,
    out: &mut [[f64; 2]],
) -> Option<usize> {
    let last = len - 1;
    out[0] = point(0);
    let mut written = 1;
    let mut anchor = 0;
    while anchor < last {
        let from = point(anchor);
        let mut end = anchor + 1;
        let mut candidate = anchor + 2;
        while candidate <= last.min(anchor + THIN_WINDOW) {
            let to = point(candidate);
            if (anchor + 1..candidate).all(|i| segment_distance(point(i), from, to) <= tolerance) {
                end = candidate;
                candidate += 1;
            } else {
                break;
            }
        }
        if written == out.len() {
            return None;
        }
        out[written] = point(end);
        written += 1;
        anchor = end;
    }
    Some(written)
}

/// Distance from `p` to the segment `a`–`b`.
fn segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let length2 = dx * dx + dy * dy;
    let t = if length2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / length2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
}

/// Stamp and sequence number, first in every payload.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[type_name("astron.Header.v1")]
pub struct Header {
    /// Monotonic time of the measurement or command, nanoseconds (`CLOCK_MONOTONIC` on the
    /// robot; the replayed clock in replay).
    pub stamp_ns: u64,
    /// Per-publisher sequence number, starting at 1.
    pub seq: u64,
}

/// A fixed-capacity UTF-8 name, NUL-padded.
#[repr(C)]
#[derive(Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[type_name("astron.WireName.v1")]
pub struct WireName {
    /// The bytes; unused ones are 0.
    pub bytes: [u8; NAME_BYTES],
}

impl Default for WireName {
    fn default() -> Self {
        Self::EMPTY
    }
}

impl WireName {
    /// The empty name.
    pub const EMPTY: WireName = WireName {
        bytes: [0; NAME_BYTES],
    };

    /// `name` as a wire name; `None` when it is longer than [`NAME_BYTES`] or contains NUL.
    pub fn new(name: &str) -> Option<Self> {
        if name.len() > NAME_BYTES || name.as_bytes().contains(&0) {
            return None;
        }
        let mut bytes = [0; NAME_BYTES];
        bytes[..name.len()].copy_from_slice(name.as_bytes());
        Some(Self { bytes })
    }

    /// The name, checked: UTF-8 followed only by NUL padding.
    pub fn validated(&self, field: &'static str) -> Result<&str, WireError> {
        let len = self.bytes.iter().position(|&b| b == 0).unwrap_or(NAME_BYTES);
        if self.bytes[len..].iter().any(|&b| b != 0) {
            return Err(WireError::BadName { field });
        }
        core::str::from_utf8(&self.bytes[..len]).map_err(|_| WireError::BadName { field })
    }
}

impl fmt::Debug for WireName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.validated("name") {
            Ok(name) => write!(f, "{name:?}"),
            Err(_) => write!(f, "{:?}", self.bytes),
        }
    }
}

/// One body joint: 3-D position in the map frame and detection confidence.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("astron.JointWire.v1")]
pub struct JointWire {
    /// Position, map frame, metres.
    pub position_map: [f32; 3],
    /// Confidence in [0, 1]; 0 for a joint not detected.
    pub confidence: f32,
}

/// One recognised person.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("astron.PersonWire.v1")]
pub struct PersonWire {
    /// The recogniser's id for the person (not a track id).
    pub detection_id: u32,
    /// Joints in BODY_25 order.
    pub joints: [JointWire; JOINTS],
}

impl Default for PersonWire {
    fn default() -> Self {
        Self {
            detection_id: 0,
            joints: [JointWire::default(); JOINTS],
        }
    }
}

/// `perception/persons`: the persons of one camera frame.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("astron.PersonsFrame.v1")]
pub struct PersonsFrame {
    /// Stamp of the camera frame.
    pub header: Header,
    /// Persons used in `persons`.
    pub count: u32,
    /// The persons; entries past `count` are ignored.
    pub persons: [PersonWire; MAX_PERSONS],
}

impl Default for PersonsFrame {
    fn default() -> Self {
        Self {
            header: Header::default(),
            count: 0,
            persons: [PersonWire::default(); MAX_PERSONS],
        }
    }
}

impl PersonsFrame {
    /// The used persons, after checking every number: positions finite, confidences in
    /// [0, 1], the count within capacity.
    pub fn validated(&self) -> Result<&[PersonWire], WireError> {
        let count = count(self.count, MAX_PERSONS, "persons.count")?;
        let persons = &self.persons[..count];
        for person in persons {
            for joint in &person.joints {
                for &coordinate in &joint.position_map {
                    finite32(coordinate, "persons.joints.position_map")?;
                }
                let confidence = finite32(joint.confidence, "persons.joints.confidence")?;
                if !(0.0..=1.0).contains(&confidence) {
                    return Err(WireError::OutOfRange {
                        field: "persons.joints.confidence",
                    });
                }
            }
        }
        Ok(persons)
    }
}

/// `perception/scan`: one planar laser scan, robot frame (REP-103), ranges in metres.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("astron.ScanFrame.v1")]
pub struct ScanFrame {
    /// Stamp of the scan.
    pub header: Header,
    /// Angle of the first beam, radians.
    pub angle_min: f32,
    /// Angle between beams, radians, > 0.
    pub angle_increment: f32,
    /// Shortest valid range, metres.
    pub range_min: f32,
    /// Longest valid range, metres.
    pub range_max: f32,
    /// Beams used in `ranges`.
    pub count: u32,
    /// Ranges; a beam with no return reads `range_max` or more, or +∞.
    pub ranges: [f32; MAX_RANGES],
}

impl Default for ScanFrame {
    fn default() -> Self {
        Self {
            header: Header::default(),
            angle_min: 0.0,
            angle_increment: 0.0,
            range_min: 0.0,
            range_max: 0.0,
            count: 0,
            ranges: [0.0; MAX_RANGES],
        }
    }
}

impl ScanFrame {
    /// The used ranges, after checking the geometry: finite angles and limits, a positive
    /// increment, `0 ≤ range_min < range_max`. Ranges may be +∞ (no return) but not NaN or
    /// negative. A frame that passes can be recorded; whether the robot may use it is
    /// [`ScanFrame::usable`].
    pub fn validated(&self) -> Result<&[f32], WireError> {
        self.checked().map(|(ranges, _)| ranges)
    }

    /// [`ScanFrame::validated`]'s ranges, when at least [`MIN_SCAN_RETURN_PERCENT`] % of them
    /// return: what the control loop accepts. A blind scan is still a well-formed frame, so it
    /// is recorded and replayed like any other and refused (and counted) where it would be used.
    pub fn usable(&self) -> Result<&[f32], WireError> {
        let (ranges, returns) = self.checked()?;
        if returns * 100 < ranges.len() * MIN_SCAN_RETURN_PERCENT {
            return Err(WireError::Blind { field: "scan.ranges" });
        }
        Ok(ranges)
    }

    /// The checks of [`ScanFrame::validated`], and in the same pass the number of beams that
    /// return (a range in `[range_min, range_max)`).
    fn checked(&self) -> Result<(&[f32], usize), WireError> {
        finite32(self.angle_min, "scan.angle_min")?;
        let increment = finite32(self.angle_increment, "scan.angle_increment")?;
        if increment <= 0.0 {
            return Err(WireError::OutOfRange {
                field: "scan.angle_increment",
            });
        }
        let range_min = finite32(self.range_min, "scan.range_min")?;
        let range_max = finite32(self.range_max, "scan.range_max")?;
        if range_min < 0.0 || range_max <= range_min {
            return Err(WireError::OutOfRange {
                field: "scan.range_max",
            });
        }
        let count = count(self.count, MAX_RANGES, "scan.count")?;
        if count == 0 {
            // A laser that sees nothing must not read as a free world.
            return Err(WireError::OutOfRange { field: "scan.count" });
        }
        let ranges = &self.ranges[..count];
        let mut returns = 0;
        for &range in ranges {
            if range.is_nan() || range == f32::NEG_INFINITY {
                return Err(WireError::NonFinite { field: "scan.ranges" });
            }
            if range < 0.0 {
                return Err(WireError::OutOfRange { field: "scan.ranges" });
            }
            returns += usize::from(range >= range_min && range < range_max);
        }
        Ok((ranges, returns))
    }
}

/// `localization/pose`: the robot's pose in the map frame.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("astron.PoseFrame.v1")]
pub struct PoseFrame {
    /// Stamp of the estimate.
    pub header: Header,
    /// Position, metres.
    pub x: f64,
    /// Position, metres.
    pub y: f64,
    /// Heading, radians, counter-clockwise from the map's x axis.
    pub yaw: f64,
}

impl PoseFrame {
    /// `(x, y, yaw)` when all are finite.
    pub fn validated(&self) -> Result<(f64, f64, f64), WireError> {
        Ok((
            finite64(self.x, "pose.x")?,
            finite64(self.y, "pose.y")?,
            finite64(self.yaw, "pose.yaw")?,
        ))
    }
}

/// Shape codes of [`ObjectWire::shape_kind`].
pub mod shape_kind {
    /// No footprint of its own (a bottle on a table).
    pub const NONE: u8 = 0;
    /// `dimensions[0]` is the radius.
    pub const CIRCLE: u8 = 1;
    /// `dimensions` are length (along the object's x) and width.
    pub const RECT: u8 = 2;
}

/// Relation codes of [`ObjectWire::relation`].
pub mod relation_kind {
    /// Free: on and in nothing.
    pub const NONE: u8 = 0;
    /// A person seated on the chair `relation_target`.
    pub const SEATED_ON: u8 = 1;
    /// An object on the table `relation_target`.
    pub const ON: u8 = 2;
    /// Held by the person `relation_target`.
    pub const HELD_BY: u8 = 3;
    /// Held by the robot.
    pub const HELD_BY_ROBOT: u8 = 4;
    /// In the object `relation_target` other than a person's chair (a chair pushed under its
    /// table); the pose is where it stands in there.
    pub const IN: u8 = 5;
    /// Known but out of the way (a person who left, a chair taken away): no obstacle, in no
    /// relation; the pose is where it was last seen.
    pub const REMOVED: u8 = 6;
    /// The largest code.
    pub const MAX: u8 = REMOVED;
}

/// One semantic map object.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("astron.ObjectWire.v1")]
pub struct ObjectWire {
    /// Unique id (`chair2`).
    pub id: WireName,
    /// Semantic label (`chair`).
    pub label: WireName,
    /// Pose, map frame: x, y metres, yaw radians.
    pub pose: [f64; 3],
    /// One of [`shape_kind`].
    pub shape_kind: u8,
    /// One of [`relation_kind`].
    pub relation: u8,
    /// Padding, always 0.
    pub reserved: [u8; 6],
    /// Shape dimensions, metres, see [`shape_kind`].
    pub dimensions: [f64; 2],
    /// The related object's id, for relations that name one.
    pub relation_target: WireName,
}

impl ObjectWire {
    /// Checks names, codes and numbers (pose finite, dimensions finite and positive).
    pub fn validate(&self) -> Result<(), WireError> {
        self.id.validated("objects.id")?;
        self.label.validated("objects.label")?;
        self.relation_target.validated("objects.relation_target")?;
        for &value in &self.pose {
            finite64(value, "objects.pose")?;
        }
        let dimensions = match self.shape_kind {
            shape_kind::NONE => 0,
            shape_kind::CIRCLE => 1,
            shape_kind::RECT => 2,
            _ => {
                return Err(WireError::UnknownCode {
                    field: "objects.shape_kind",
                })
            }
        };
        for &value in &self.dimensions[..dimensions] {
            if finite64(value, "objects.dimensions")? <= 0.0 {
                return Err(WireError::OutOfRange {
                    field: "objects.dimensions",
                });
            }
        }
        if self.relation > relation_kind::MAX {
            return Err(WireError::UnknownCode {
                field: "objects.relation",
            });
        }
        Ok(())
    }
}

/// `perception/objects`: the whole semantic map, sent on change (and periodically, so a
/// late subscriber gets it).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("astron.ObjectsFrame.v1")]
pub struct ObjectsFrame {
    /// Stamp of the map version.
    pub header: Header,
    /// Increases whenever an object appeared, vanished or moved.
    pub revision: u64,
    /// Objects used in `objects`.
    pub count: u32,
    /// Padding, always 0.
    pub reserved: u32,
    /// The objects; entries past `count` are ignored.
    pub objects: [ObjectWire; MAX_OBJECTS],
}

impl Default for ObjectsFrame {
    fn default() -> Self {
        Self {
            header: Header::default(),
            revision: 0,
            count: 0,
            reserved: 0,
            objects: [ObjectWire::default(); MAX_OBJECTS],
        }
    }
}

impl ObjectsFrame {
    /// The used objects, each validated.
    pub fn validated(&self) -> Result<&[ObjectWire], WireError> {
        let count = count(self.count, MAX_OBJECTS, "objects.count")?;
        let objects = &self.objects[..count];
        for object in objects {
            object.validate()?;
        }
        Ok(objects)
    }
}

/// `base/cmd_vel`: a velocity command in the body frame.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("astron.CmdVel.v1")]
pub struct CmdVel {
    /// Stamp of the command.
    pub header: Header,
    /// Forward speed, m/s.
    pub vx: f64,
    /// Turn rate, rad/s, counter-clockwise.
    pub wz: f64,
}

impl CmdVel {
    /// `(vx, wz)` when both are finite.
    pub fn validated(&self) -> Result<(f64, f64), WireError> {
        Ok((finite64(self.vx, "cmd_vel.vx")?, finite64(self.wz, "cmd_vel.wz")?))
    }
}

/// `base/odom`: odometry of the base.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("astron.Odometry.v1")]
pub struct Odometry {
    /// Stamp of the measurement.
    pub header: Header,
    /// Integrated position, odometry frame, metres.
    pub x: f64,
    /// Integrated position, odometry frame, metres.
    pub y: f64,
    /// Integrated heading, radians.
    pub yaw: f64,
    /// Measured forward speed, m/s.
    pub vx: f64,
    /// Measured turn rate, rad/s.
    pub wz: f64,
    /// Sequence number of the last command applied (0: none yet).
    pub applied_command_seq: u64,
    /// 1 when the base is stopped because commands went stale.
    pub stale_stop: u8,
    /// Padding, always 0.
    pub reserved: [u8; 7],
}

impl Odometry {
    /// `(x, y, yaw, vx, wz)` when all are finite.
    pub fn validated(&self) -> Result<[f64; 5], WireError> {
        Ok([
            finite64(self.x, "odom.x")?,
            finite64(self.y, "odom.y")?,
            finite64(self.yaw, "odom.yaw")?,
            finite64(self.vx, "odom.vx")?,
            finite64(self.wz, "odom.wz")?,
        ])
    }
}

/// `hri/request`: ask an HRI or manipulation executive to carry out one action.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("astron.HriRequest.v1")]
pub struct HriRequest {
    /// Stamp of the request.
    pub header: Header,
    /// Unique per runtime run; the result echoes it.
    pub request_id: u64,
    /// The knowledge's action label (`speech2`, `push`).
    pub action: WireName,
    /// The object the action is applied to.
    pub target: WireName,
    /// The object the action changes (may equal `target`).
    pub affected: WireName,
    /// Where the robot stands, map frame.
    pub at: [f64; 2],
    /// For `place`: the support (table) id; else empty.
    pub destination: WireName,
}

impl HriRequest {
    /// Checks names and numbers.
    pub fn validate(&self) -> Result<(), WireError> {
        self.action.validated("hri_request.action")?;
        self.target.validated("hri_request.target")?;
        self.affected.validated("hri_request.affected")?;
        self.destination.validated("hri_request.destination")?;
        finite64(self.at[0], "hri_request.at")?;
        finite64(self.at[1], "hri_request.at")?;
        Ok(())
    }
}

/// Outcome codes of [`HriResult::outcome`].
pub mod outcome {
    /// The action was carried out; its effect holds.
    pub const SUCCEEDED: u8 = 1;
    /// The action failed; the world is as before.
    pub const FAILED: u8 = 2;
    /// The executive refused the request (unknown action or object).
    pub const REJECTED: u8 = 3;
    /// The runtime cancelled the request ([`CANCEL_ACTION`](super::CANCEL_ACTION)) and the
    /// executive stopped it; the world is as the executive left it (a cancelled push may have
    /// moved the chair part of the way).
    pub const CANCELLED: u8 = 4;
}

/// The action label of a cancellation on `hri/request`: the request whose `request_id` it
/// carries is to be stopped now (the runtime sends it when a task is preempted or cancelled
/// while an action runs, or the action timed out). The executive answers the cancelled
/// request with [`outcome::CANCELLED`], or not at all when it had already finished it.
pub const CANCEL_ACTION: &str = "cancel";

/// `hri/result`: the outcome of one request.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("astron.HriResult.v1")]
pub struct HriResult {
    /// Stamp of the outcome.
    pub header: Header,
    /// The request's id.
    pub request_id: u64,
    /// One of [`outcome`].
    pub outcome: u8,
    /// Padding, always 0.
    pub reserved: [u8; 7],
}

impl HriResult {
    /// Checks the outcome code.
    pub fn validate(&self) -> Result<(), WireError> {
        if (outcome::SUCCEEDED..=outcome::CANCELLED).contains(&self.outcome) {
            Ok(())
        } else {
            Err(WireError::UnknownCode {
                field: "hri_result.outcome",
            })
        }
    }
}

/// `camera/gaze`: pan target for the RGB-D camera.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("astron.Gaze.v1")]
pub struct Gaze {
    /// Stamp of the target.
    pub header: Header,
    /// Pan angle relative to the base, radians.
    pub pan: f64,
    /// The gaze point, map frame (eq. 4.13).
    pub point_map: [f64; 2],
}

/// Executor state codes of [`RuntimeStatus::executor_state`].
pub mod executor_state {
    /// No plan yet.
    pub const WAITING_FOR_PLAN: u8 = 0;
    /// Executing a plan.
    pub const EXECUTING: u8 = 1;
    /// The task is done.
    pub const DONE: u8 = 2;
    /// Stopped: inputs stale or no plan reaches the goal.
    pub const STOPPED: u8 = 3;
    /// No strategy reaches the goal (re-planning).
    pub const UNREACHABLE: u8 = 4;
    /// The task failed; [`RuntimeStatus::failure`] says why.
    pub const FAILED: u8 = 5;
    /// No task: the robot stands and waits for one on `task/request`.
    pub const IDLE: u8 = 6;
}

/// Bits of [`RuntimeStatus::silent`]: the inputs that have not arrived for their silence
/// timeout (`timeouts.silence` of the runtime config).
pub mod silent_input {
    /// `perception/scan`.
    pub const SCAN: u8 = 1;
    /// `localization/pose`.
    pub const POSE: u8 = 2;
    /// `base/odom`.
    pub const ODOM: u8 = 4;
}

/// Why a task failed ([`RuntimeStatus::failure`]).
pub mod task_failure {
    /// The task has not failed.
    pub const NONE: u8 = 0;
    /// No progress for the progress timeout.
    pub const NO_PROGRESS: u8 = 1;
    /// Re-planned too often without progress in between.
    pub const REPLANNED_WITHOUT_PROGRESS: u8 = 2;
    /// No strategy reached the goal for the progress timeout.
    pub const UNREACHABLE: u8 = 3;
    /// The task ran longer than its timeout.
    pub const TASK_TIMEOUT: u8 = 4;
}

/// Latency summary of one histogram, nanoseconds.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[type_name("astron.LatencySummary.v1")]
pub struct LatencySummary {
    /// Median.
    pub p50_ns: u64,
    /// 99th percentile.
    pub p99_ns: u64,
    /// Maximum.
    pub max_ns: u64,
}

/// The runtime's coordinate frame names (REP-105), as its config's `[frames]` gives them.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[type_name("astron.FrameNames.v1")]
pub struct FrameNames {
    /// The fixed world frame of poses and objects (`map`).
    pub map: WireName,
    /// The odometry frame (`odom`).
    pub odom: WireName,
    /// The robot's base frame (`base_link`).
    pub base: WireName,
    /// The laser's frame.
    pub laser: WireName,
    /// The camera's frame.
    pub camera: WireName,
}

/// `runtime/status`: loop statistics and what the executor is doing.
///
/// v2 added [`RuntimeStatus::frames`] and [`RuntimeStatus::frame_age`]. Its recorded form is
/// still v1's: a recording holds the frame names once, in its metadata (`frame.*`), not in
/// every status, and the frame age follows from the recorded stamps.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("astron.RuntimeStatus.v2")]
pub struct RuntimeStatus {
    /// Stamp of the report.
    pub header: Header,
    /// Control ticks run.
    pub ticks: u64,
    /// Ticks that ended after the next deadline.
    pub overruns: u64,
    /// Periods skipped entirely after an overrun.
    pub skipped_periods: u64,
    /// Actual period between wake-ups.
    pub period: LatencySummary,
    /// How late the loop woke after its deadline.
    pub wake_latency: LatencySummary,
    /// From wake-up to `cmd_vel` published.
    pub execution: LatencySummary,
    /// Frames rejected for bad numbers, per topic: persons, scan, pose, objects, odom, hri.
    pub rejected: [u64; 6],
    /// One of [`executor_state`].
    pub executor_state: u8,
    /// One of [`task_failure`] (what was padding before: old recordings read as `NONE`).
    pub failure: u8,
    /// The silent inputs, bits of [`silent_input`] (padding before: old recordings read 0).
    pub silent: u8,
    /// Padding, always 0.
    pub reserved: [u8; 1],
    /// Index of the current step of the plan.
    pub step_index: u32,
    /// Label of the current step (`movement`, `speech2`).
    pub step_label: WireName,
    /// Plans received from the worker.
    pub plans_received: u64,
    /// Current movement destination, map frame.
    pub destination: [f64; 2],
    /// People in `reliabilities`.
    pub people: u32,
    /// Padding, always 0.
    pub reserved2: u32,
    /// Recognition reliability of each tracked person now.
    pub reliabilities: [f64; MAX_STATUS_PEOPLE],
    /// The frame names the runtime's poses, scans and commands are in (empty in a replayed
    /// status: see the recording's metadata).
    pub frames: FrameNames,
    /// End to end: the age of the newest scan behind each `cmd_vel` when it was published
    /// (0 in a replayed status).
    pub frame_age: LatencySummary,
}

/// Most goal-scene facts in one task request.
pub const MAX_TASK_FACTS: usize = 8;
/// Most people in one approach task request.
pub const MAX_TASK_PEOPLE: usize = 8;
/// Bytes of a fixed-capacity text (a task's reason or strategy), UTF-8, NUL-padded.
pub const TEXT_BYTES: usize = 128;

/// A fixed-capacity UTF-8 text, NUL-padded: a short human-readable sentence.
#[repr(C)]
#[derive(Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[type_name("astron.WireText.v1")]
pub struct WireText {
    /// The bytes; unused ones are 0.
    pub bytes: [u8; TEXT_BYTES],
}

impl Default for WireText {
    fn default() -> Self {
        Self::EMPTY
    }
}

impl WireText {
    /// The empty text.
    pub const EMPTY: WireText = WireText {
        bytes: [0; TEXT_BYTES],
    };

    /// `text`, cut at a character boundary to fit [`TEXT_BYTES`] (NUL characters become
    /// spaces).
    pub fn new(text: &str) -> Self {
        let mut end = text.len().min(TEXT_BYTES);
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        let mut bytes = [0; TEXT_BYTES];
        for (slot, byte) in bytes.iter_mut().zip(text[..end].bytes()) {
            *slot = if byte == 0 { b' ' } else { byte };
        }
        Self { bytes }
    }

    /// The text, checked: UTF-8 followed only by NUL padding.
    pub fn validated(&self, field: &'static str) -> Result<&str, WireError> {
        let len = self.bytes.iter().position(|&b| b == 0).unwrap_or(TEXT_BYTES);
        if self.bytes[len..].iter().any(|&b| b != 0) {
            return Err(WireError::BadName { field });
        }
        core::str::from_utf8(&self.bytes[..len]).map_err(|_| WireError::BadName { field })
    }
}

impl fmt::Debug for WireText {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.validated("text") {
            Ok(text) => write!(f, "{text:?}"),
            Err(_) => write!(f, "{:?}", &self.bytes[..]),
        }
    }
}

/// Kinds of [`TaskRequest::kind`].
pub mod task_kind {
    /// Go to a pose: [`TaskRequest::goal`], tolerances.
    pub const GOTO: u8 = 1;
    /// Reach a goal scene: [`TaskRequest::facts`].
    pub const SCENE: u8 = 2;
    /// Approach people (§4.6): [`TaskRequest::people`], [`TaskRequest::voice_importance`].
    pub const APPROACH: u8 = 3;
    /// Cancel the running task.
    pub const CANCEL: u8 = 4;

    /// The kind's name, as `astron task` spells it.
    pub fn name(kind: u8) -> &'static str {
        match kind {
            GOTO => "goto",
            SCENE => "scene",
            APPROACH => "approach",
            CANCEL => "cancel",
            _ => "unknown",
        }
    }
}

/// One goal-scene fact of a task: `subject relation object` (ids or labels, as a scenario's
/// `goal_scene`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[type_name("astron.FactWire.v1")]
pub struct FactWire {
    /// Object id or label.
    pub subject: WireName,
    /// Relation (`on`, `holds`).
    pub relation: WireName,
    /// Object id or label.
    pub object: WireName,
}

/// `task/request`: a task for the runtime, or the cancellation of the running one. A new
/// task preempts the running one.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("astron.TaskRequest.v1")]
pub struct TaskRequest {
    /// Stamp of the request.
    pub header: Header,
    /// The sender's id of the task, not 0; every status names it.
    pub id: u64,
    /// One of [`task_kind`].
    pub kind: u8,
    /// 1 when `goal[2]` (the yaw) is to be reached, else 0.
    pub has_yaw: u8,
    /// Facts used in `facts`.
    pub fact_count: u8,
    /// People used in `people`.
    pub people_count: u8,
    /// `scene`: 1 when the robot is also to end at `goal` (x, y), as a scenario's task with
    /// both `goal` and `goal_scene`; else 0.
    pub has_position: u8,
    /// Padding, always 0.
    pub reserved: [u8; 3],
    /// `goto` (and `scene` with `has_position`): x, y, yaw, map frame.
    pub goal: [f64; 3],
    /// `goto`: how far from `goal` the robot may stop, metres (≥ 0).
    pub tolerance: f64,
    /// `goto`: how far from the yaw it may end, radians (≥ 0).
    pub yaw_tolerance: f64,
    /// `scene`: the facts that must hold.
    pub facts: [FactWire; MAX_TASK_FACTS],
    /// `approach`: the people, by id.
    pub people: [WireName; MAX_TASK_PEOPLE],
    /// `approach`: voice importance w_S in [0, 1] (Table 4.2).
    pub voice_importance: f64,
}

/// Largest goal tolerance a task may ask for, metres (the planner's `MAX_GOAL_TOLERANCE`):
/// beyond it "reached" says little.
pub const MAX_TASK_TOLERANCE: f64 = 2.0;

impl TaskRequest {
    /// Checks the id, the kind and the numbers and names the kind uses.
    pub fn validate(&self) -> Result<(), WireError> {
        if self.id == 0 {
            return Err(WireError::OutOfRange { field: "task.id" });
        }
        match self.kind {
            task_kind::GOTO => {
                for value in self.goal {
                    finite64(value, "task.goal")?;
                }
                for (value, max, field) in [
                    (self.tolerance, MAX_TASK_TOLERANCE, "task.tolerance"),
                    (self.yaw_tolerance, core::f64::consts::PI, "task.yaw_tolerance"),
                ] {
                    finite64(value, field)?;
                    if !(0.0..=max).contains(&value) {
                        return Err(WireError::OutOfRange { field });
                    }
                }
                if self.has_yaw > 1 {
                    return Err(WireError::UnknownCode {
                        field: "task.has_yaw",
                    });
                }
            }
            task_kind::SCENE => {
                if self.has_position > 1 {
                    return Err(WireError::UnknownCode {
                        field: "task.has_position",
                    });
                }
                for value in self.goal {
                    finite64(value, "task.goal")?;
                }
                finite64(self.tolerance, "task.tolerance")?;
                if !(0.0..=MAX_TASK_TOLERANCE).contains(&self.tolerance) {
                    return Err(WireError::OutOfRange {
                        field: "task.tolerance",
                    });
                }
                let count = count(u32::from(self.fact_count), MAX_TASK_FACTS, "task.fact_count")?;
                if count == 0 {
                    return Err(WireError::OutOfRange {
                        field: "task.fact_count",
                    });
                }
                for fact in &self.facts[..count] {
                    for (name, field) in [
                        (&fact.subject, "task.facts.subject"),
                        (&fact.relation, "task.facts.relation"),
                        (&fact.object, "task.facts.object"),
                    ] {
                        if name.validated(field)?.is_empty() {
                            return Err(WireError::BadName { field });
                        }
                    }
                }
            }
            task_kind::APPROACH => {
                let count = count(u32::from(self.people_count), MAX_TASK_PEOPLE, "task.people_count")?;
                if count == 0 {
                    return Err(WireError::OutOfRange {
                        field: "task.people_count",
                    });
                }
                for person in &self.people[..count] {
                    if person.validated("task.people")?.is_empty() {
                        return Err(WireError::BadName { field: "task.people" });
                    }
                }
                finite64(self.voice_importance, "task.voice_importance")?;
                if !(0.0..=1.0).contains(&self.voice_importance) {
                    return Err(WireError::OutOfRange {
                        field: "task.voice_importance",
                    });
                }
            }
            task_kind::CANCEL => {}
            _ => return Err(WireError::UnknownCode { field: "task.kind" }),
        }
        Ok(())
    }
}

/// States of [`TaskStatus::state`].
pub mod task_state {
    /// No task: the robot stands and waits (the status then names no task, `task_id` 0).
    pub const IDLE: u8 = 0;
    /// The request is well-formed and its names are known; it starts at the next tick.
    pub const ACCEPTED: u8 = 1;
    /// Refused: [`TaskStatus::reason`] says why (malformed, unknown object, goal outside the
    /// map, no strategy reaches it, inputs silent). Final.
    pub const REJECTED: u8 = 2;
    /// Running: the step, its label, the remaining cost, the strategy.
    pub const ACTIVE: u8 = 3;
    /// Done. Final.
    pub const SUCCEEDED: u8 = 4;
    /// Given up: [`TaskStatus::reason`] says why. Final.
    pub const FAILED: u8 = 5;
    /// Ended by a cancel request. Final.
    pub const CANCELLED: u8 = 6;
    /// Replaced by a newer task. Final.
    pub const PREEMPTED: u8 = 7;

    /// The state's name, as `astron task` prints it.
    pub fn name(state: u8) -> &'static str {
        match state {
            IDLE => "idle",
            ACCEPTED => "accepted",
            REJECTED => "rejected",
            ACTIVE => "active",
            SUCCEEDED => "succeeded",
            FAILED => "failed",
            CANCELLED => "cancelled",
            PREEMPTED => "preempted",
            _ => "unknown",
        }
    }

    /// True for a state a task never leaves.
    pub fn is_final(state: u8) -> bool {
        matches!(state, REJECTED | SUCCEEDED | FAILED | CANCELLED | PREEMPTED)
    }
}

/// `task/status`: what became of a task, on every change and once a second.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("astron.TaskStatus.v1")]
pub struct TaskStatus {
    /// Stamp of the report.
    pub header: Header,
    /// The task's id (0 with [`task_state::IDLE`]).
    pub task_id: u64,
    /// One of [`task_state`].
    pub state: u8,
    /// The task's [`task_kind`].
    pub kind: u8,
    /// Padding, always 0.
    pub reserved: [u8; 2],
    /// Index of the current step of the plan (`active`).
    pub step_index: u32,
    /// Label of the current step (`movement`, `speech2`).
    pub step_label: WireName,
    /// Cost of the plan's steps not yet done; -1 when unknown (no plan yet).
    pub remaining_cost: f64,
    /// The strategy being executed: its environment changes (`chair2 removed`), or
    /// `no changes`.
    pub strategy: WireText,
    /// Why it was rejected or failed; empty otherwise.
    pub reason: WireText,
}

impl TaskStatus {
    /// Checks the state, the kind and the texts.
    pub fn validate(&self) -> Result<(), WireError> {
        if self.state > task_state::PREEMPTED {
            return Err(WireError::UnknownCode {
                field: "task_status.state",
            });
        }
        if self.kind > task_kind::CANCEL {
            return Err(WireError::UnknownCode {
                field: "task_status.kind",
            });
        }
        self.step_label.validated("task_status.step_label")?;
        self.strategy.validated("task_status.strategy")?;
        self.reason.validated("task_status.reason")?;
        if !self.remaining_cost.is_finite() {
            return Err(WireError::NonFinite {
                field: "task_status.remaining_cost",
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A grid A* path: a spiral through 5 cm cells, one cell a step (8-connected), longer
    /// than a plan holds.
    fn grid_spiral() -> Vec<[f64; 2]> {
        let cell = 0.05;
        let mut cells: Vec<[f64; 2]> = Vec::new();
        for k in 0..200_000 {
            let theta = k as f64 * 6.0 * std::f64::consts::PI / 200_000.0;
            let r = 1.0 + 0.1 * theta;
            let p = [
                (r * theta.cos() / cell).round() * cell,
                (r * theta.sin() / cell).round() * cell,
            ];
            if cells.last() != Some(&p) {
                cells.push(p);
            }
        }
        cells
    }

    fn polyline_distance(p: [f64; 2], line: &[[f64; 2]]) -> f64 {
        line.windows(2)
            .map(|w| segment_distance(p, w[0], w[1]))
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn a_long_path_is_thinned_to_fit_within_one_grid_cell_keeping_its_ends() {
        let path = grid_spiral();
        assert!(path.len() > MAX_PLAN_POINTS, "{} points", path.len());
        let mut plan = PlanPath::default();
        plan.set_points(path.len(), |i| path[i], 0.05);
        let thinned = plan.validated().unwrap();
        assert!(thinned.len() < MAX_PLAN_POINTS);
        assert_eq!(thinned[0], path[0]);
        assert_eq!(thinned[thinned.len() - 1], path[path.len() - 1]);
        // Both ways within one cell: every original point near the thinned polyline, and
        // every point along the thinned polyline (sampled every centimetre) near the original.
        for &p in &path {
            assert!(polyline_distance(p, thinned) <= 0.05 + 1e-9, "{p:?}");
        }
        for w in thinned.windows(2) {
            let steps = ((w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]) / 0.01).ceil() as usize;
            for s in 0..=steps {
                let t = s as f64 / steps.max(1) as f64;
                let p = [
                    w[0][0] + t * (w[1][0] - w[0][0]),
                    w[0][1] + t * (w[1][1] - w[0][1]),
                ];
                assert!(polyline_distance(p, &path) <= 0.05 + 1e-9, "{p:?}");
            }
        }
        // A millimetre's tolerance keeps the staircase's corners: more points than fit.
        let mut room = vec![[0.0; 2]; 4 * path.len()];
        let short = path.len() - 1;
        let tight = thin_polyline(short, |i| path[i], 0.001, &mut room[..short - 1]);
        assert!(tight > MAX_PLAN_POINTS, "{tight} points");
    }

    #[test]
    fn a_path_that_fits_is_copied_and_a_huge_one_still_keeps_its_ends() {
        let short: Vec<[f64; 2]> = (0..10).map(|i| [i as f64, (i * i) as f64]).collect();
        let mut plan = PlanPath::default();
        plan.set_points(short.len(), |i| short[i], 0.05);
        assert_eq!(plan.validated().unwrap(), &short[..]);
        // A zigzag of 100 000 points, 1 m wide: no tolerance up to 12.8 cm thins it enough.
        let len = 100_000;
        let zigzag = |i: usize| [i as f64 * 0.01, (i % 2) as f64];
        plan.set_points(len, zigzag, 0.05);
        let points = plan.validated().unwrap();
        assert_eq!(points.len(), MAX_PLAN_POINTS);
        assert_eq!(points[0], zigzag(0));
        assert_eq!(points[MAX_PLAN_POINTS - 1], zigzag(len - 1));
    }

    #[test]
    fn a_plan_with_too_many_points_or_a_nan_is_rejected() {
        let mut plan = PlanPath {
            count: 2,
            ..PlanPath::default()
        };
        plan.points[1] = [1.0, 2.0];
        assert_eq!(plan.validated().unwrap(), &[[0.0, 0.0], [1.0, 2.0]]);
        plan.points[1][1] = f64::NAN;
        assert_eq!(
            plan.validated(),
            Err(WireError::NonFinite { field: "plan.points" })
        );
        plan.count = MAX_PLAN_POINTS as u32 + 1;
        assert_eq!(plan.validated(), Err(WireError::Capacity { field: "plan.count" }));
    }

    #[test]
    fn wire_name_round_trips_and_rejects_overlong_and_garbage() {
        let name = WireName::new("chair2").unwrap();
        assert_eq!(name.validated("id").unwrap(), "chair2");
        assert!(WireName::new(&"x".repeat(NAME_BYTES + 1)).is_none());
        let mut bytes = [0u8; NAME_BYTES];
        bytes[0] = b'a';
        bytes[2] = b'b'; // text after the NUL padding
        assert_eq!(
            WireName { bytes }.validated("id"),
            Err(WireError::BadName { field: "id" })
        );
        bytes = [0xff; NAME_BYTES];
        assert!(WireName { bytes }.validated("id").is_err());
    }

    #[test]
    fn persons_with_nan_or_bad_confidence_or_overfull_count_are_rejected() {
        let mut frame = PersonsFrame {
            count: 1,
            ..PersonsFrame::default()
        };
        frame.persons[0].joints[3].confidence = 0.7;
        assert_eq!(frame.validated().unwrap().len(), 1);
        frame.persons[0].joints[3].position_map[1] = f32::NAN;
        assert_eq!(
            frame.validated(),
            Err(WireError::NonFinite {
                field: "persons.joints.position_map"
            })
        );
        frame.persons[0].joints[3].position_map[1] = 0.0;
        frame.persons[0].joints[4].confidence = 1.5;
        assert_eq!(
            frame.validated().unwrap_err().field(),
            "persons.joints.confidence"
        );
        frame.persons[0].joints[4].confidence = 0.5;
        frame.count = MAX_PERSONS as u32 + 1;
        assert_eq!(
            frame.validated().unwrap_err(),
            WireError::Capacity {
                field: "persons.count"
            }
        );
    }

    #[test]
    fn scan_allows_infinite_ranges_but_not_nan_or_bad_geometry() {
        let mut scan = ScanFrame {
            angle_min: -1.0,
            angle_increment: 0.01,
            range_min: 0.05,
            range_max: 10.0,
            count: 3,
            ..ScanFrame::default()
        };
        scan.ranges[..3].copy_from_slice(&[1.0, f32::INFINITY, 3.0]);
        assert_eq!(scan.validated().unwrap().len(), 3);
        scan.ranges[1] = f32::NAN;
        assert_eq!(scan.validated().unwrap_err().field(), "scan.ranges");
        scan.ranges[1] = 2.0;
        scan.angle_increment = 0.0;
        assert_eq!(scan.validated().unwrap_err().field(), "scan.angle_increment");
        scan.angle_increment = 0.01;
        scan.count = 0;
        assert_eq!(
            scan.validated().unwrap_err().field(),
            "scan.count",
            "a scan of no beams is no free world"
        );
        scan.count = MAX_RANGES as u32 + 1;
        assert_eq!(scan.validated().unwrap_err().field(), "scan.count");
    }

    #[test]
    fn blind_scans_are_rejected() {
        let mut scan = ScanFrame {
            angle_min: -2.0,
            angle_increment: 0.004,
            range_min: 0.05,
            range_max: 10.0,
            count: 1000,
            ..ScanFrame::default()
        };
        let blind = Err(WireError::Blind { field: "scan.ranges" });
        // No return at all, read as +∞, as range_max, or as a driver's 0.
        for no_return in [f32::INFINITY, 10.0, 0.0] {
            scan.ranges[..1000].fill(no_return);
            assert_eq!(scan.usable(), blind, "all beams {no_return}");
            // Well-formed all the same: it can be recorded.
            assert_eq!(scan.validated().unwrap().len(), 1000);
        }
        // 49 of 1000 beams return: blind; 50 (5 %): a scan.
        scan.ranges[..1000].fill(f32::INFINITY);
        scan.ranges[..49].fill(3.0);
        assert_eq!(scan.usable(), blind);
        scan.ranges[49] = 0.05;
        assert_eq!(scan.usable().unwrap().len(), 1000);
        scan.ranges[0] = f32::NAN;
        assert_eq!(scan.usable().unwrap_err().field(), "scan.ranges");
        let message = WireError::Blind { field: "scan.ranges" }.to_string();
        assert!(
            message.contains("scan.ranges") && message.contains("5 %"),
            "{message}"
        );
    }

    #[test]
    fn task_requests_check_what_their_kind_uses() {
        let mut goto = TaskRequest {
            id: 7,
            kind: task_kind::GOTO,
            goal: [1.0, 2.0, 0.0],
            tolerance: 0.3,
            ..TaskRequest::default()
        };
        assert!(goto.validate().is_ok());
        goto.goal[1] = f64::NAN;
        assert_eq!(goto.validate().unwrap_err().field(), "task.goal");
        goto.goal[1] = 2.0;
        goto.tolerance = -0.1;
        assert_eq!(goto.validate().unwrap_err().field(), "task.tolerance");
        goto.tolerance = 0.3;
        goto.id = 0;
        assert_eq!(goto.validate().unwrap_err().field(), "task.id");

        let mut scene = TaskRequest {
            id: 8,
            kind: task_kind::SCENE,
            fact_count: 1,
            ..TaskRequest::default()
        };
        assert_eq!(
            scene.validate().unwrap_err().field(),
            "task.facts.subject",
            "empty names"
        );
        scene.facts[0] = FactWire {
            subject: WireName::new("bottle1").unwrap(),
            relation: WireName::new("on").unwrap(),
            object: WireName::new("table2").unwrap(),
        };
        assert!(scene.validate().is_ok());
        scene.fact_count = MAX_TASK_FACTS as u8 + 1;
        assert_eq!(scene.validate().unwrap_err().field(), "task.fact_count");

        let mut approach = TaskRequest {
            id: 9,
            kind: task_kind::APPROACH,
            people_count: 1,
            voice_importance: 1.5,
            ..TaskRequest::default()
        };
        approach.people[0] = WireName::new("person1").unwrap();
        assert_eq!(approach.validate().unwrap_err().field(), "task.voice_importance");
        approach.voice_importance = 0.5;
        assert!(approach.validate().is_ok());
        approach.kind = 42;
        assert_eq!(approach.validate().unwrap_err().field(), "task.kind");
    }

    #[test]
    fn wire_text_cuts_at_a_character_boundary_and_statuses_check_codes() {
        let long = "é".repeat(TEXT_BYTES);
        let text = WireText::new(&long);
        let read = text.validated("reason").unwrap();
        assert!(read.len() <= TEXT_BYTES && read.chars().all(|c| c == 'é'));
        assert_eq!(
            WireText::new("no strategy").validated("r").unwrap(),
            "no strategy"
        );
        let mut status = TaskStatus {
            task_id: 3,
            state: task_state::FAILED,
            kind: task_kind::GOTO,
            reason: WireText::new("no progress for 30 s"),
            ..TaskStatus::default()
        };
        assert!(status.validate().is_ok());
        status.state = 99;
        assert_eq!(status.validate().unwrap_err().field(), "task_status.state");
        status.state = task_state::ACTIVE;
        status.remaining_cost = f64::INFINITY;
        assert!(status.validate().is_err());
    }

    #[test]
    fn objects_check_codes_dimensions_and_names() {
        let mut object = ObjectWire {
            id: WireName::new("chair1").unwrap(),
            label: WireName::new("chair").unwrap(),
            pose: [1.0, 2.0, 0.0],
            shape_kind: shape_kind::RECT,
            dimensions: [0.45, 0.45],
            ..ObjectWire::default()
        };
        assert!(object.validate().is_ok());
        object.dimensions[1] = -0.1;
        assert_eq!(object.validate().unwrap_err().field(), "objects.dimensions");
        object.dimensions[1] = 0.45;
        object.shape_kind = 9;
        assert_eq!(object.validate().unwrap_err().field(), "objects.shape_kind");
        object.shape_kind = shape_kind::CIRCLE;
        object.pose[2] = f64::INFINITY;
        assert_eq!(object.validate().unwrap_err().field(), "objects.pose");
    }

    #[test]
    fn pose_odometry_and_commands_reject_non_finite_numbers() {
        let pose = PoseFrame {
            yaw: f64::NAN,
            ..PoseFrame::default()
        };
        assert_eq!(pose.validated().unwrap_err().field(), "pose.yaw");
        let odometry = Odometry {
            wz: f64::NEG_INFINITY,
            ..Odometry::default()
        };
        assert_eq!(odometry.validated().unwrap_err().field(), "odom.wz");
        let result = HriResult {
            outcome: 0,
            ..HriResult::default()
        };
        assert!(result.validate().is_err());
    }
}
