//! ROS 2 messages ⇄ astron's wire types, with units and frames converted.
//!
//! ROS → wire takes the stamp from the caller in monotonic nanoseconds: the bridge rebases
//! header stamps onto the robot's monotonic clock, this module never reads a clock. Every
//! conversion checks what the wire type cannot hold or would misread (a count over its
//! capacity, a non-finite number, a length that disagrees with a size) and then runs the wire
//! type's own `validated()`, so what it hands over passes the receiver's checks. Sequence
//! numbers are left 0: the publisher numbers its payloads.
//!
//! Wire → ROS takes the stamp as a builtin [`Time`] (wall clock, or the bag's time) and the
//! frame names from the caller.
//!
//! What is dropped on the way in, on purpose: `z`, roll and pitch of planar poses; the
//! covariances; `twist.linear.y` and the other axes of a planar base's velocity; a scan's
//! `time_increment`, `scan_time` and intensities. Frames are not converted here: the caller
//! checks `header.frame_id` against its configuration with [`check_frame`] (a scan in the
//! laser's frame is moved to the body by the runtime's configured mounting).

use core::f64::consts::PI;

use crate::wire::{
    self, CmdVel, Header as WireHeader, MapFrame, PersonsFrame, PoseFrame, ScanFrame, WireError, JOINTS,
    MAX_MAP_CELLS, MAX_PERSONS, MAX_RANGES,
};

use super::msg::{
    Header, LaserScan, MapMetaData, OccupancyGrid, Odometry, Path, Person, Persons, Point, Pose, PoseStamped,
    PoseWithCovariance, PoseWithCovarianceStamped, Quaternion, Time, Twist, TwistWithCovariance, Vector3,
    COVARIANCE_LEN,
};

/// Why a ROS message did not become a wire payload.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConvertError {
    /// `header.frame_id` is not the configured frame.
    #[error("{topic}: frame {got:?}, expected {expected:?}")]
    Frame {
        /// The topic (its configured role: `scan`, `odom`).
        topic: &'static str,
        /// The configured frame.
        expected: String,
        /// The message's frame.
        got: String,
    },
    /// More elements than the wire payload holds.
    #[error("{field}: {len} elements, at most {max} fit")]
    TooMany {
        /// The field.
        field: &'static str,
        /// Elements in the message.
        len: usize,
        /// The wire's capacity.
        max: usize,
    },
    /// A number that must be finite is not.
    #[error("{field}: not a finite number")]
    NonFinite {
        /// The field.
        field: &'static str,
    },
    /// A number outside what it can mean (a zero quaternion, a zero angle increment, a
    /// confidence over 1).
    #[error("{field}: out of range")]
    OutOfRange {
        /// The field.
        field: &'static str,
    },
    /// Two fields disagree: a grid's data length and `width · height`, a scan's `angle_max`
    /// and its first angle, increment and beam count.
    #[error("{field}: {got} where {expected} follows from the other fields")]
    Mismatch {
        /// The field that disagrees.
        field: &'static str,
        /// What the other fields imply.
        expected: f64,
        /// What the message says.
        got: f64,
    },
    /// The converted payload fails the wire type's own check.
    #[error("{0}")]
    Wire(#[from] WireError),
}

/// Accepts `got` when it names the frame `expected` names, with or without a leading slash
/// (`/laser` is `laser`: tf2 strips the slash, ROS 1 drivers still send it).
pub fn check_frame(topic: &'static str, expected: &str, got: &str) -> Result<(), ConvertError> {
    if expected.strip_prefix('/').unwrap_or(expected) == got.strip_prefix('/').unwrap_or(got) {
        Ok(())
    } else {
        Err(ConvertError::Frame {
            topic,
            expected: expected.to_owned(),
            got: got.to_owned(),
        })
    }
}

/// Quaternions shorter than this are refused: their direction is noise.
const MIN_QUATERNION_NORM: f64 = 1e-9;

/// The yaw (rotation about z, counter-clockwise, in `(−π, π]`) of an orientation, after
/// normalising it. A quaternion that is not finite or has (near) zero length means no
/// orientation and is refused.
///
/// ```
/// use perception_bridge::ros2::convert::{quaternion_of_yaw, yaw_of};
///
/// let yaw = yaw_of(&quaternion_of_yaw(2.0)).unwrap();
/// assert!((yaw - 2.0).abs() < 1e-12);
/// ```
pub fn yaw_of(q: &Quaternion) -> Result<f64, ConvertError> {
    let field = "orientation";
    if ![q.x, q.y, q.z, q.w].iter().all(|v| v.is_finite()) {
        return Err(ConvertError::NonFinite { field });
    }
    let norm = (q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w).sqrt();
    if !norm.is_finite() || norm < MIN_QUATERNION_NORM {
        return Err(ConvertError::OutOfRange { field });
    }
    let (x, y, z, w) = (q.x / norm, q.y / norm, q.z / norm, q.w / norm);
    // The z-y-x (yaw-pitch-roll) Euler yaw, as tf2's getYaw.
    let yaw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
    Ok(if yaw <= -PI { yaw + 2.0 * PI } else { yaw })
}

/// The orientation of a heading `yaw` about z.
pub fn quaternion_of_yaw(yaw: f64) -> Quaternion {
    let half = 0.5 * yaw;
    Quaternion {
        x: 0.0,
        y: 0.0,
        z: half.sin(),
        w: half.cos(),
    }
}

fn finite(value: f64, field: &'static str) -> Result<f64, ConvertError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(ConvertError::NonFinite { field })
    }
}

/// A ROS range in astron's convention, where a beam with no usable return reads `+∞` or a
/// value below `range_min`. REP-117: `NaN` (no measurement: the beam was not taken or is
/// invalid) carries nothing, so `+∞`; `+∞` (no return within range) stays; `−∞` (an object
/// too close to measure) and negative values become 0, a reading below `range_min`, which is
/// how drivers without REP-117 report "too close" and which the controllers skip like a ROS
/// consumer does. Not `+∞`: that would read "too close" as "free".
fn wire_range(range: f32) -> f32 {
    if range.is_nan() {
        f32::INFINITY
    } else if range < 0.0 {
        0.0
    } else {
        range
    }
}

/// A `LaserScan` into `out` (8 KiB: filled in place, never copied), beams in
/// counter-clockwise order: a clockwise scan (negative increment) is reversed so that its
/// first wire beam is its last ROS beam. Ranges follow astron's convention (see the module
/// docs of [`super`]): NaN → +∞, −∞ and negative → 0 (below `range_min`).
///
/// Refused: more than [`MAX_RANGES`] beams ([`ConvertError::TooMany`]), non-finite angles, a
/// zero increment, an `angle_max` more than half an increment away from
/// `angle_min + (n − 1) · angle_increment` ([`ConvertError::Mismatch`]), and whatever
/// [`ScanFrame::validated`] refuses (no beams, bad range limits). On an error `out` holds a
/// partial scan.
pub fn scan_to_wire(scan: &LaserScan, stamp_ns: u64, out: &mut ScanFrame) -> Result<(), ConvertError> {
    let beams = scan.ranges.len();
    if beams > MAX_RANGES {
        return Err(ConvertError::TooMany {
            field: "LaserScan.ranges",
            len: beams,
            max: MAX_RANGES,
        });
    }
    let angle_min = finite(f64::from(scan.angle_min), "LaserScan.angle_min")?;
    let angle_max = finite(f64::from(scan.angle_max), "LaserScan.angle_max")?;
    let increment = finite(f64::from(scan.angle_increment), "LaserScan.angle_increment")?;
    if increment == 0.0 {
        return Err(ConvertError::OutOfRange {
            field: "LaserScan.angle_increment",
        });
    }
    let last_angle = angle_min + beams.saturating_sub(1) as f64 * increment;
    if (angle_max - last_angle).abs() > 0.5 * increment.abs() {
        return Err(ConvertError::Mismatch {
            field: "LaserScan.angle_max",
            expected: last_angle,
            got: angle_max,
        });
    }
    out.header = WireHeader { stamp_ns, seq: 0 };
    out.range_min = scan.range_min;
    out.range_max = scan.range_max;
    out.count = beams as u32;
    let ranges = &mut out.ranges[..beams];
    if increment > 0.0 {
        out.angle_min = scan.angle_min;
        out.angle_increment = scan.angle_increment;
        for (slot, &range) in ranges.iter_mut().zip(&scan.ranges) {
            *slot = wire_range(range);
        }
    } else {
        out.angle_min = last_angle as f32;
        out.angle_increment = -scan.angle_increment;
        for (slot, &range) in ranges.iter_mut().zip(scan.ranges.iter().rev()) {
            *slot = wire_range(range);
        }
    }
    out.validated()?;
    Ok(())
}

/// The planar part of a pose: `(x, y, yaw)`, checked.
fn planar(
    pose: &Pose,
    field_x: &'static str,
    field_y: &'static str,
) -> Result<(f64, f64, f64), ConvertError> {
    Ok((
        finite(pose.position.x, field_x)?,
        finite(pose.position.y, field_y)?,
        yaw_of(&pose.orientation)?,
    ))
}

/// A pose (map frame, amcl's `amcl_pose.pose.pose` or a goal) as a `localization/pose` frame:
/// x, y and the yaw of the normalised orientation; z, roll and pitch are dropped.
pub fn pose_to_wire(pose: &Pose, stamp_ns: u64) -> Result<PoseFrame, ConvertError> {
    let (x, y, yaw) = planar(pose, "Pose.position.x", "Pose.position.y")?;
    let frame = PoseFrame {
        header: WireHeader { stamp_ns, seq: 0 },
        x,
        y,
        yaw,
    };
    frame.validated()?;
    Ok(frame)
}

/// Odometry as `base/odom`: x, y, yaw of the pose (odometry frame), `vx = twist.linear.x`,
/// `wz = twist.angular.z` (body frame). A planar base's other velocity axes are dropped;
/// `applied_command_seq` and `stale_stop` are 0 (a ROS base does not report them).
pub fn odometry_to_wire(odom: &Odometry, stamp_ns: u64) -> Result<wire::Odometry, ConvertError> {
    let (x, y, yaw) = planar(
        &odom.pose.pose,
        "Odometry.pose.pose.position.x",
        "Odometry.pose.pose.position.y",
    )?;
    let twist = &odom.twist.twist;
    let frame = wire::Odometry {
        header: WireHeader { stamp_ns, seq: 0 },
        x,
        y,
        yaw,
        vx: finite(twist.linear.x, "Odometry.twist.twist.linear.x")?,
        wz: finite(twist.angular.z, "Odometry.twist.twist.angular.z")?,
        ..wire::Odometry::default()
    };
    frame.validated()?;
    Ok(frame)
}

/// An occupancy grid into `out` (1 MiB: keep it in a `Box`, [`MapFrame::new_boxed`]). Cells
/// keep their values and order (both are row-major from cell (0, 0), −1 unknown, 0–100);
/// the origin's yaw comes from its quaternion. Cells past `width · height` are left as they
/// were (the frame's `count` says where its cells end).
///
/// Refused: a data length other than `width · height` ([`ConvertError::Mismatch`]), more
/// cells than [`MAX_MAP_CELLS`] ([`ConvertError::TooMany`]), a non-finite origin, and
/// whatever [`MapFrame::validated`] refuses (resolution, sides, cell values).
pub fn occupancy_grid_to_wire(
    grid: &OccupancyGrid,
    stamp_ns: u64,
    out: &mut MapFrame,
) -> Result<(), ConvertError> {
    let info = &grid.info;
    let cells = u64::from(info.width) * u64::from(info.height);
    if grid.data.len() as u64 != cells {
        return Err(ConvertError::Mismatch {
            field: "OccupancyGrid.data",
            expected: cells as f64,
            got: grid.data.len() as f64,
        });
    }
    if grid.data.len() > MAX_MAP_CELLS {
        return Err(ConvertError::TooMany {
            field: "OccupancyGrid.data",
            len: grid.data.len(),
            max: MAX_MAP_CELLS,
        });
    }
    let (origin_x, origin_y, origin_yaw) = planar(
        &info.origin,
        "OccupancyGrid.info.origin.position.x",
        "OccupancyGrid.info.origin.position.y",
    )?;
    out.header = WireHeader { stamp_ns, seq: 0 };
    out.resolution = f64::from(info.resolution);
    out.origin_x = origin_x;
    out.origin_y = origin_y;
    out.origin_yaw = origin_yaw;
    out.width = info.width;
    out.height = info.height;
    out.count = grid.data.len() as u32;
    out.cells[..grid.data.len()].copy_from_slice(&grid.data);
    out.validated()?;
    Ok(())
}

/// The wire's detection id for a person's `id`: the number when it is a decimal `u32` (what
/// [`persons_from_wire`] writes), else the 32-bit FNV-1a hash of its bytes, so a recogniser's
/// string id (ROS4HRI's `a1b2c`) stays the same number from frame to frame. The tracker
/// associates people by position, not by this id.
pub fn detection_id(id: &str) -> u32 {
    if let Ok(number) = id.parse::<u32>() {
        if !id.starts_with('+') {
            return number;
        }
    }
    id.bytes().fold(0x811c_9dc5u32, |hash, byte| {
        (hash ^ u32::from(byte)).wrapping_mul(0x0100_0193)
    })
}

/// `astron_msgs/Persons` into `out`: each person's id ([`detection_id`]), joints (metres,
/// the header's frame, which must be the map: the caller checks it) and confidences. A joint
/// with confidence 0 is not detected and its position means nothing: a non-finite one
/// becomes 0 there rather than refusing the frame. Refused: more than [`MAX_PERSONS`]
/// persons, a non-finite position of a detected joint (or one beyond `f32`), and whatever
/// [`PersonsFrame::validated`] refuses (a confidence outside [0, 1]).
pub fn persons_to_wire(p: &Persons, stamp_ns: u64, out: &mut PersonsFrame) -> Result<(), ConvertError> {
    if p.persons.len() > MAX_PERSONS {
        return Err(ConvertError::TooMany {
            field: "Persons.persons",
            len: p.persons.len(),
            max: MAX_PERSONS,
        });
    }
    out.header = WireHeader { stamp_ns, seq: 0 };
    out.count = p.persons.len() as u32;
    for (slot, person) in out.persons.iter_mut().zip(&p.persons) {
        slot.detection_id = detection_id(&person.id);
        for (index, joint) in slot.joints.iter_mut().enumerate() {
            let confidence = person.confidence[index];
            if !confidence.is_finite() {
                return Err(ConvertError::NonFinite {
                    field: "Person.confidence",
                });
            }
            let position = &person.joints[3 * index..3 * index + 3];
            let position = [position[0] as f32, position[1] as f32, position[2] as f32];
            joint.confidence = confidence;
            joint.position_map = if position.iter().all(|v| v.is_finite()) {
                position
            } else if confidence == 0.0 {
                [0.0; 3]
            } else {
                return Err(ConvertError::NonFinite {
                    field: "Person.joints",
                });
            };
        }
    }
    out.validated()?;
    Ok(())
}

fn header(stamp: Time, frame_id: &str) -> Header {
    Header {
        stamp,
        frame_id: frame_id.to_owned(),
    }
}

/// A `base/cmd_vel` command as a body-frame `Twist`: `linear.x = vx`, `angular.z = wz`.
pub fn cmd_vel_to_twist(cmd: &CmdVel) -> Twist {
    Twist {
        linear: Vector3 {
            x: cmd.vx,
            y: 0.0,
            z: 0.0,
        },
        angular: Vector3 {
            x: 0.0,
            y: 0.0,
            z: cmd.wz,
        },
    }
}

/// A body-frame `Twist` as a `base/cmd_vel` command (`vx = linear.x`, `wz = angular.z`; the
/// other axes dropped), for replaying a bag's `cmd_vel`.
pub fn twist_to_cmd_vel(twist: &Twist, stamp_ns: u64) -> Result<CmdVel, ConvertError> {
    Ok(CmdVel {
        header: WireHeader { stamp_ns, seq: 0 },
        vx: finite(twist.linear.x, "Twist.linear.x")?,
        wz: finite(twist.angular.z, "Twist.angular.z")?,
    })
}

/// Segments shorter than this have no direction of their own.
const MIN_SEGMENT: f64 = 1e-9;

/// The plan's points `[x, y]` (in `frame_id`, metres) as a `nav_msgs/Path`, every pose
/// stamped `stamp`. Each pose faces along its segment to the next point; the last keeps the
/// previous one's heading, and a point repeated in place faces the next segment that has a
/// direction (all yaw 0 when none has).
///
/// ```
/// use perception_bridge::ros2::convert::{path_message, yaw_of};
/// use perception_bridge::ros2::msg::Time;
///
/// let path = path_message("map", Time::default(), &[[0.0, 0.0], [0.0, 1.0], [1.0, 1.0]]);
/// let yaws: Vec<f64> = path.poses.iter().map(|p| yaw_of(&p.pose.orientation).unwrap()).collect();
/// assert!((yaws[0] - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
/// assert!(yaws[1].abs() < 1e-12 && yaws[2].abs() < 1e-12);
/// ```
pub fn path_message(frame_id: &str, stamp: Time, points: &[[f64; 2]]) -> Path {
    let mut yaws = vec![None; points.len()];
    let mut ahead = None;
    for index in (0..points.len().saturating_sub(1)).rev() {
        let (from, to) = (points[index], points[index + 1]);
        let (dx, dy) = (to[0] - from[0], to[1] - from[1]);
        if dx.hypot(dy) >= MIN_SEGMENT {
            ahead = Some(dy.atan2(dx));
        }
        yaws[index] = ahead;
    }
    let mut previous = 0.0;
    let poses = points
        .iter()
        .zip(yaws)
        .map(|(point, yaw)| {
            previous = yaw.unwrap_or(previous);
            PoseStamped {
                header: header(stamp, frame_id),
                pose: Pose {
                    position: Point {
                        x: point[0],
                        y: point[1],
                        z: 0.0,
                    },
                    orientation: quaternion_of_yaw(previous),
                },
            }
        })
        .collect();
    Path {
        header: header(stamp, frame_id),
        poses,
    }
}

/// A wire pose as a ROS pose: z 0, the orientation of its yaw.
pub fn pose_from_wire(pose: &PoseFrame) -> Pose {
    Pose {
        position: Point {
            x: pose.x,
            y: pose.y,
            z: 0.0,
        },
        orientation: quaternion_of_yaw(pose.yaw),
    }
}

/// A wire pose as a `PoseStamped` in `frame_id`.
pub fn pose_stamped_from_wire(pose: &PoseFrame, stamp: Time, frame_id: &str) -> PoseStamped {
    PoseStamped {
        header: header(stamp, frame_id),
        pose: pose_from_wire(pose),
    }
}

/// A wire pose as a `PoseWithCovarianceStamped` (what amcl publishes) with a zero
/// covariance: the wire carries none.
pub fn pose_with_covariance_from_wire(
    pose: &PoseFrame,
    stamp: Time,
    frame_id: &str,
) -> PoseWithCovarianceStamped {
    PoseWithCovarianceStamped {
        header: header(stamp, frame_id),
        pose: PoseWithCovariance {
            pose: pose_from_wire(pose),
            covariance: [0.0; COVARIANCE_LEN],
        },
    }
}

/// `base/odom` as `nav_msgs/Odometry`: the pose in `frame_id` (odometry frame), the twist in
/// `child_frame_id` (body), covariances zero (the wire carries none).
pub fn odometry_from_wire(
    odom: &wire::Odometry,
    stamp: Time,
    frame_id: &str,
    child_frame_id: &str,
) -> Odometry {
    Odometry {
        header: header(stamp, frame_id),
        child_frame_id: child_frame_id.to_owned(),
        pose: PoseWithCovariance {
            pose: Pose {
                position: Point {
                    x: odom.x,
                    y: odom.y,
                    z: 0.0,
                },
                orientation: quaternion_of_yaw(odom.yaw),
            },
            covariance: [0.0; COVARIANCE_LEN],
        },
        twist: TwistWithCovariance {
            twist: cmd_vel_to_twist(&CmdVel {
                header: odom.header,
                vx: odom.vx,
                wz: odom.wz,
            }),
            covariance: [0.0; COVARIANCE_LEN],
        },
    }
}

/// A wire scan as a `LaserScan` in `frame_id`, into `out` reusing its buffers: `angle_max`
/// from the beam count, no intensities, `time_increment` and `scan_time` 0 (the wire does
/// not carry them). The used ranges only (at most [`MAX_RANGES`] even when `count` says
/// more).
pub fn scan_from_wire_into(frame: &ScanFrame, stamp: Time, frame_id: &str, out: &mut LaserScan) {
    let count = (frame.count as usize).min(MAX_RANGES);
    out.header.stamp = stamp;
    out.header.frame_id.clear();
    out.header.frame_id.push_str(frame_id);
    out.angle_min = frame.angle_min;
    out.angle_max = (f64::from(frame.angle_min)
        + count.saturating_sub(1) as f64 * f64::from(frame.angle_increment)) as f32;
    out.angle_increment = frame.angle_increment;
    out.time_increment = 0.0;
    out.scan_time = 0.0;
    out.range_min = frame.range_min;
    out.range_max = frame.range_max;
    out.ranges.clear();
    out.ranges.extend_from_slice(&frame.ranges[..count]);
    out.intensities.clear();
}

/// As [`scan_from_wire_into`], into a new message.
pub fn scan_from_wire(frame: &ScanFrame, stamp: Time, frame_id: &str) -> LaserScan {
    let mut scan = LaserScan::default();
    scan_from_wire_into(frame, stamp, frame_id, &mut scan);
    scan
}

/// A map frame as `nav_msgs/OccupancyGrid` in `frame_id`, after [`MapFrame::validated`];
/// `map_load_time` is `stamp`.
pub fn occupancy_grid_from_wire(
    map: &MapFrame,
    stamp: Time,
    frame_id: &str,
) -> Result<OccupancyGrid, ConvertError> {
    let cells = map.validated()?;
    Ok(OccupancyGrid {
        header: header(stamp, frame_id),
        info: MapMetaData {
            map_load_time: stamp,
            resolution: map.resolution as f32,
            width: map.width,
            height: map.height,
            origin: pose_from_wire(&PoseFrame {
                header: map.header,
                x: map.origin_x,
                y: map.origin_y,
                yaw: map.origin_yaw,
            }),
        },
        data: cells.to_vec(),
    })
}

/// `perception/persons` as `astron_msgs/Persons` in `frame_id` (the map): ids in decimal,
/// joints and confidences as they are. The used persons only (at most [`MAX_PERSONS`]).
pub fn persons_from_wire(frame: &PersonsFrame, stamp: Time, frame_id: &str) -> Persons {
    let count = (frame.count as usize).min(MAX_PERSONS);
    let persons = frame.persons[..count]
        .iter()
        .map(|person| {
            let mut message = Person {
                id: person.detection_id.to_string(),
                ..Person::default()
            };
            for (index, joint) in person.joints.iter().enumerate().take(JOINTS) {
                for axis in 0..3 {
                    message.joints[3 * index + axis] = f64::from(joint.position_map[axis]);
                }
                message.confidence[index] = joint.confidence;
            }
            message
        })
        .collect();
    Persons {
        header: header(stamp, frame_id),
        persons,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros2::msg::PERSON_JOINTS;

    fn scan(beams: usize) -> LaserScan {
        let increment = 0.01f32;
        LaserScan {
            header: header(Time::default(), "laser"),
            angle_min: -1.0,
            angle_max: -1.0 + (beams - 1) as f32 * increment,
            angle_increment: increment,
            range_min: 0.05,
            range_max: 10.0,
            ranges: (0..beams).map(|i| 1.0 + i as f32 * 0.001).collect(),
            ..LaserScan::default()
        }
    }

    #[test]
    fn a_scan_converts_in_place_with_rep_117_ranges_in_our_convention() {
        let mut ros = scan(6);
        ros.ranges[1] = f32::NAN;
        ros.ranges[2] = f32::NEG_INFINITY;
        ros.ranges[3] = f32::INFINITY;
        ros.ranges[4] = -0.5;
        ros.ranges[5] = 0.01; // below range_min: kept, the wire and the controllers skip it
        let mut out = ScanFrame::default();
        scan_to_wire(&ros, 42, &mut out).unwrap();
        assert_eq!(out.header.stamp_ns, 42);
        assert_eq!(out.count, 6);
        assert_eq!((out.angle_min, out.angle_increment), (-1.0, 0.01));
        assert_eq!(
            out.validated().unwrap(),
            &[ros.ranges[0], f32::INFINITY, 0.0, f32::INFINITY, 0.0, 0.01]
        );
        // Back: the same geometry and ranges.
        let back = scan_from_wire(&out, Time { sec: 1, nanosec: 2 }, "laser");
        assert!((back.angle_max - ros.angle_max).abs() < 1e-6);
        assert_eq!(back.ranges, out.validated().unwrap());
        assert_eq!(back.header.frame_id, "laser");
    }

    #[test]
    fn a_clockwise_scan_is_reversed_into_counter_clockwise_beams() {
        let ros = LaserScan {
            angle_min: 1.0,
            angle_max: 0.98,
            angle_increment: -0.01,
            range_min: 0.1,
            range_max: 5.0,
            ranges: vec![1.0, 2.0, 3.0],
            ..LaserScan::default()
        };
        let mut out = ScanFrame::default();
        scan_to_wire(&ros, 0, &mut out).unwrap();
        assert!((out.angle_min - 0.98).abs() < 1e-6);
        assert_eq!(out.angle_increment, 0.01);
        assert_eq!(out.validated().unwrap(), &[3.0, 2.0, 1.0]);
    }

    #[test]
    fn a_scan_of_100_000_ranges_is_too_many() {
        let ros = scan(100_000);
        let mut out = ScanFrame::default();
        assert_eq!(
            scan_to_wire(&ros, 0, &mut out),
            Err(ConvertError::TooMany {
                field: "LaserScan.ranges",
                len: 100_000,
                max: MAX_RANGES
            })
        );
        assert!(scan_to_wire(&scan(MAX_RANGES), 0, &mut out).is_ok());
        assert!(scan_to_wire(&scan(MAX_RANGES + 1), 0, &mut out).is_err());
    }

    #[test]
    fn scan_angles_must_agree_and_the_wire_check_runs() {
        let mut out = ScanFrame::default();
        let mut ros = scan(100);
        ros.angle_max += 0.004; // within half an increment
        assert!(scan_to_wire(&ros, 0, &mut out).is_ok());
        ros.angle_max += 0.002;
        let error = scan_to_wire(&ros, 0, &mut out).unwrap_err();
        assert!(
            matches!(error, ConvertError::Mismatch { field: "LaserScan.angle_max", expected, .. }
                if (expected - (-1.0 + 99.0 * 0.01)).abs() < 1e-6),
            "{error:?}"
        );
        let mut ros = scan(10);
        ros.angle_increment = 0.0;
        assert_eq!(
            scan_to_wire(&ros, 0, &mut out),
            Err(ConvertError::OutOfRange {
                field: "LaserScan.angle_increment"
            })
        );
        ros.angle_increment = f32::NAN;
        assert_eq!(
            scan_to_wire(&ros, 0, &mut out),
            Err(ConvertError::NonFinite {
                field: "LaserScan.angle_increment"
            })
        );
        let mut ros = scan(10);
        ros.range_max = 0.01; // below range_min: the wire refuses it
        assert_eq!(
            scan_to_wire(&ros, 0, &mut out),
            Err(ConvertError::Wire(WireError::OutOfRange {
                field: "scan.range_max"
            }))
        );
        let empty = LaserScan {
            angle_increment: 0.01,
            range_max: 1.0,
            ..LaserScan::default()
        };
        assert_eq!(
            scan_to_wire(&empty, 0, &mut out),
            Err(ConvertError::Wire(WireError::OutOfRange { field: "scan.count" }))
        );
    }

    #[test]
    fn yaw_of_normalises_and_refuses_zero_and_nan_quaternions() {
        for yaw in [-3.0, -1.0, 0.0, 0.5, 3.1, PI] {
            let q = quaternion_of_yaw(yaw);
            let scaled = Quaternion {
                x: q.x * 3.0,
                y: q.y * 3.0,
                z: q.z * 3.0,
                w: q.w * 3.0,
            };
            assert!((yaw_of(&scaled).unwrap() - yaw).abs() < 1e-12, "{yaw}");
        }
        // −q is the same orientation.
        let q = quaternion_of_yaw(1.0);
        let negated = Quaternion {
            z: -q.z,
            w: -q.w,
            ..q
        };
        assert!((yaw_of(&negated).unwrap() - 1.0).abs() < 1e-12);
        let zero = Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 0.0,
        };
        assert_eq!(
            yaw_of(&zero),
            Err(ConvertError::OutOfRange { field: "orientation" })
        );
        let nan = Quaternion { z: f64::NAN, ..q };
        assert_eq!(
            yaw_of(&nan),
            Err(ConvertError::NonFinite { field: "orientation" })
        );
        let huge = Quaternion {
            z: f64::MAX,
            w: f64::MAX,
            ..q
        };
        assert!(
            yaw_of(&huge).is_err(),
            "a norm that overflows is refused, not NaN"
        );
    }

    #[test]
    fn nan_poses_are_refused_and_good_ones_keep_x_y_yaw() {
        let mut pose = Pose {
            position: Point {
                x: 1.0,
                y: -2.0,
                z: 5.0,
            },
            orientation: quaternion_of_yaw(0.7),
        };
        let frame = pose_to_wire(&pose, 9).unwrap();
        assert_eq!((frame.x, frame.y, frame.header.stamp_ns), (1.0, -2.0, 9));
        assert!((frame.yaw - 0.7).abs() < 1e-12);
        assert_eq!(pose_from_wire(&frame).position.z, 0.0);
        pose.position.y = f64::NAN;
        assert_eq!(
            pose_to_wire(&pose, 0),
            Err(ConvertError::NonFinite {
                field: "Pose.position.y"
            })
        );
        pose.position.y = 0.0;
        pose.orientation = Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 0.0,
        };
        assert!(matches!(
            pose_to_wire(&pose, 0),
            Err(ConvertError::OutOfRange { .. })
        ));
    }

    #[test]
    fn odometry_takes_the_planar_pose_and_body_velocities() {
        let wire_odom = wire::Odometry {
            x: 1.0,
            y: 2.0,
            yaw: -0.5,
            vx: 0.3,
            wz: 0.1,
            ..wire::Odometry::default()
        };
        let ros = odometry_from_wire(&wire_odom, Time::default(), "odom", "base_link");
        assert_eq!(ros.child_frame_id, "base_link");
        let back = odometry_to_wire(&ros, 5).unwrap();
        assert_eq!((back.x, back.y, back.vx, back.wz), (1.0, 2.0, 0.3, 0.1));
        assert!((back.yaw + 0.5).abs() < 1e-12);
        let mut bad = ros.clone();
        bad.twist.twist.angular.z = f64::INFINITY;
        assert_eq!(
            odometry_to_wire(&bad, 0),
            Err(ConvertError::NonFinite {
                field: "Odometry.twist.twist.angular.z"
            })
        );
    }

    fn grid(width: u32, height: u32) -> OccupancyGrid {
        OccupancyGrid {
            header: header(Time::default(), "map"),
            info: MapMetaData {
                resolution: 0.05,
                width,
                height,
                origin: Pose {
                    position: Point {
                        x: -1.0,
                        y: -2.0,
                        z: 0.0,
                    },
                    orientation: quaternion_of_yaw(0.25),
                },
                ..MapMetaData::default()
            },
            data: (0..width * height)
                .map(|i| [-1, 0, 100, 37][i as usize % 4])
                .collect(),
        }
    }

    #[test]
    fn an_occupancy_grid_converts_into_a_boxed_frame_and_back() {
        let ros = grid(5, 3);
        let mut out = MapFrame::new_boxed();
        occupancy_grid_to_wire(&ros, 8, &mut out).unwrap();
        assert_eq!(out.validated().unwrap(), &ros.data[..]);
        assert_eq!((out.width, out.height, out.origin_x), (5, 3, -1.0));
        assert!((out.origin_yaw - 0.25).abs() < 1e-12);
        let back = occupancy_grid_from_wire(&out, Time::default(), "map").unwrap();
        assert_eq!(back.data, ros.data);
        assert_eq!(back.info.resolution, 0.05);
    }

    #[test]
    fn a_grid_whose_data_does_not_match_its_size_is_refused() {
        let mut out = MapFrame::new_boxed();
        let mut ros = grid(5, 3);
        ros.data.pop();
        assert_eq!(
            occupancy_grid_to_wire(&ros, 0, &mut out),
            Err(ConvertError::Mismatch {
                field: "OccupancyGrid.data",
                expected: 15.0,
                got: 14.0
            })
        );
        // Sides whose product overflows u32 are compared in u64.
        ros.info.width = u32::MAX;
        ros.info.height = u32::MAX;
        assert!(matches!(
            occupancy_grid_to_wire(&ros, 0, &mut out),
            Err(ConvertError::Mismatch { .. })
        ));
        let big = grid(1025, 1024);
        assert_eq!(
            occupancy_grid_to_wire(&big, 0, &mut out),
            Err(ConvertError::TooMany {
                field: "OccupancyGrid.data",
                len: 1025 * 1024,
                max: MAX_MAP_CELLS
            })
        );
        let mut bad_cell = grid(2, 2);
        bad_cell.data[3] = 101;
        assert_eq!(
            occupancy_grid_to_wire(&bad_cell, 0, &mut out),
            Err(ConvertError::Wire(WireError::OutOfRange { field: "map.cells" }))
        );
        let mut bad_origin = grid(2, 2);
        bad_origin.info.origin.orientation.w = f64::NAN;
        assert!(occupancy_grid_to_wire(&bad_origin, 0, &mut out).is_err());
    }

    fn persons_frame() -> PersonsFrame {
        let mut frame = PersonsFrame {
            count: 2,
            ..PersonsFrame::default()
        };
        for (p, person) in frame.persons[..2].iter_mut().enumerate() {
            person.detection_id = 10 + p as u32;
            for (j, joint) in person.joints.iter_mut().enumerate() {
                joint.position_map = [p as f32, j as f32 * 0.1, 1.5];
                joint.confidence = (j % 5) as f32 * 0.25;
            }
        }
        frame
    }

    #[test]
    fn persons_round_trip_through_the_ros_message() {
        let frame = persons_frame();
        let ros = persons_from_wire(&frame, Time { sec: 3, nanosec: 0 }, "map");
        assert_eq!(ros.persons.len(), 2);
        assert_eq!(ros.persons[1].id, "11");
        assert_eq!(ros.persons[1].joints[3 * 24 + 1], f64::from(24.0f32 * 0.1));
        let mut back = PersonsFrame::default();
        persons_to_wire(&ros, 77, &mut back).unwrap();
        assert_eq!(back.header.stamp_ns, 77);
        assert_eq!(back.validated().unwrap(), frame.validated().unwrap());
    }

    #[test]
    fn persons_refuse_too_many_nan_joints_and_bad_confidences() {
        let mut out = PersonsFrame::default();
        let mut ros = persons_from_wire(&persons_frame(), Time::default(), "map");
        // An undetected joint's NaN position is no measurement; a detected one's is an error.
        ros.persons[0].confidence[3] = 0.0;
        ros.persons[0].joints[9] = f64::NAN;
        persons_to_wire(&ros, 0, &mut out).unwrap();
        assert_eq!(out.persons[0].joints[3].position_map, [0.0; 3]);
        ros.persons[0].confidence[3] = 0.5;
        assert_eq!(
            persons_to_wire(&ros, 0, &mut out),
            Err(ConvertError::NonFinite {
                field: "Person.joints"
            })
        );
        ros.persons[0].joints[9] = 1e300; // beyond f32
        assert!(persons_to_wire(&ros, 0, &mut out).is_err());
        ros.persons[0].joints[9] = 1.0;
        ros.persons[0].confidence[3] = 1.5;
        assert_eq!(
            persons_to_wire(&ros, 0, &mut out),
            Err(ConvertError::Wire(WireError::OutOfRange {
                field: "persons.joints.confidence"
            }))
        );
        ros.persons[0].confidence[3] = f32::NAN;
        assert!(persons_to_wire(&ros, 0, &mut out).is_err());
        ros.persons[0].confidence[3] = 0.5;
        ros.persons = vec![Person::default(); MAX_PERSONS + 1];
        assert_eq!(
            persons_to_wire(&ros, 0, &mut out),
            Err(ConvertError::TooMany {
                field: "Persons.persons",
                len: MAX_PERSONS + 1,
                max: MAX_PERSONS
            })
        );
        assert_eq!(PERSON_JOINTS, JOINTS);
    }

    #[test]
    fn detection_ids_keep_numbers_and_hash_names_stably() {
        assert_eq!(detection_id("0"), 0);
        assert_eq!(detection_id("4294967295"), u32::MAX);
        assert_eq!(detection_id("a1b2c"), detection_id("a1b2c"));
        assert_ne!(detection_id("a1b2c"), detection_id("a1b2d"));
        // FNV-1a's published value for "a".
        assert_eq!(detection_id("a"), 0xe40c_292c);
        assert_ne!(detection_id("+7"), 7);
    }

    #[test]
    fn frames_match_with_or_without_a_leading_slash() {
        assert!(check_frame("scan", "laser", "laser").is_ok());
        assert!(check_frame("scan", "laser", "/laser").is_ok());
        assert!(check_frame("scan", "/laser", "laser").is_ok());
        let error = check_frame("scan", "laser", "base_link").unwrap_err();
        assert_eq!(
            error,
            ConvertError::Frame {
                topic: "scan",
                expected: "laser".into(),
                got: "base_link".into()
            }
        );
        assert!(error.to_string().contains("base_link"));
        assert!(check_frame("scan", "laser", "//laser").is_err());
    }

    #[test]
    fn commands_become_twists_and_back() {
        let command = CmdVel {
            vx: 0.4,
            wz: -0.3,
            ..CmdVel::default()
        };
        let twist = cmd_vel_to_twist(&command);
        assert_eq!(
            (twist.linear.x, twist.angular.z, twist.linear.y),
            (0.4, -0.3, 0.0)
        );
        let back = twist_to_cmd_vel(&twist, 3).unwrap();
        assert_eq!((back.vx, back.wz, back.header.stamp_ns), (0.4, -0.3, 3));
        let bad = Twist {
            linear: Vector3 {
                x: f64::NAN,
                ..twist.linear
            },
            ..twist
        };
        assert!(twist_to_cmd_vel(&bad, 0).is_err());
    }

    #[test]
    fn path_poses_face_along_the_path_and_repeated_points_keep_a_heading() {
        let stamp = Time { sec: 4, nanosec: 5 };
        let points = [[0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [1.0, 1.0]];
        let path = path_message("map", stamp, &points);
        assert_eq!(path.header.frame_id, "map");
        assert_eq!(path.poses.len(), 5);
        let yaws: Vec<f64> = path
            .poses
            .iter()
            .map(|pose| yaw_of(&pose.pose.orientation).unwrap())
            .collect();
        let expected = [0.0, 0.0, PI / 2.0, PI / 2.0, PI / 2.0];
        for (yaw, expected) in yaws.iter().zip(expected) {
            assert!((yaw - expected).abs() < 1e-12, "{yaws:?}");
        }
        assert!(path.poses.iter().all(|pose| pose.header.stamp == stamp));
        assert_eq!(path.poses[2].pose.position.x, 1.0);
        // A path that turns back faces backwards on its second segment.
        let back = path_message("map", stamp, &[[0.0, 0.0], [1.0, 0.0], [0.0, 0.0]]);
        assert!((yaw_of(&back.poses[1].pose.orientation).unwrap() - PI).abs() < 1e-12);
        assert!(path_message("map", stamp, &[]).poses.is_empty());
        assert_eq!(
            path_message("map", stamp, &[[2.0, 3.0]]).poses[0]
                .pose
                .orientation,
            quaternion_of_yaw(0.0)
        );
    }
}
