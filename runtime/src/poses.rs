//! One pose vocabulary for the runtime: the conversions between the three crates' pose and
//! point types, in one place.
//!
//! | crate | pose | point | why it has its own |
//! |---|---|---|---|
//! | planner | [`Pose`] | [`Point`] (nalgebra) | geometry and graphs, parry at its boundary |
//! | controllers | [`Pose2`] | [`Vec2`] | depends on no crate; `step()` is plain arithmetic |
//! | perception_bridge (wire) | [`PoseFrame`] | `[f64; 2]` | `#[repr(C)]` payloads, no nalgebra fields |
//!
//! All three are the map frame (REP-103: x forward, y left, yaw counter-clockwise) unless a
//! name says otherwise. Every conversion is exact (the same `f64`s move), so a value that
//! crosses back and forth is unchanged bit for bit.

use controllers::math::{Pose2, Vec2};
use perception_bridge::wire::{Header, PoseFrame, WireError};
use planner::geometry::{Point, Pose};

/// A planner point as a controllers vector.
pub fn vec2(point: Point) -> Vec2 {
    Vec2::new(point.x, point.y)
}

/// A controllers vector as a planner point.
pub fn point(vector: Vec2) -> Point {
    Point::new(vector.x, vector.y)
}

/// A planner pose as a controllers pose.
pub fn pose2(pose: &Pose) -> Pose2 {
    Pose2 {
        position: vec2(pose.position),
        yaw: pose.yaw,
    }
}

/// A controllers pose as a planner pose.
pub fn planner_pose(pose: Pose2) -> Pose {
    Pose {
        position: point(pose.position),
        yaw: pose.yaw,
    }
}

/// The pose a `localization/pose` frame carries, when its numbers are valid.
pub fn from_frame(frame: &PoseFrame) -> Result<Pose2, WireError> {
    let (x, y, yaw) = frame.validated()?;
    Ok(Pose2::new(x, y, yaw))
}

/// A `localization/pose` frame of `pose` stamped `stamp_ns` (the publisher numbers it).
pub fn frame(pose: Pose2, stamp_ns: u64) -> PoseFrame {
    PoseFrame {
        header: Header { stamp_ns, seq: 0 },
        x: pose.position.x,
        y: pose.position.y,
        yaw: pose.yaw,
    }
}

/// `[x, y, yaw]`, as configuration files and reports write a pose.
pub fn array(pose: Pose2) -> [f64; 3] {
    [pose.position.x, pose.position.y, pose.yaw]
}

/// A pose written `[x, y, yaw]`.
pub fn from_array([x, y, yaw]: [f64; 3]) -> Pose2 {
    Pose2::new(x, y, yaw)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conversions_round_trip_bit_for_bit() {
        let pose = Pose2::new(0.1 + 0.2, -1e-300, std::f64::consts::PI - 1e-12);
        assert_eq!(pose2(&planner_pose(pose)), pose);
        assert_eq!(from_array(array(pose)), pose);
        assert_eq!(from_frame(&frame(pose, 7)).unwrap(), pose);
        let bad = PoseFrame {
            x: f64::NAN,
            ..frame(pose, 7)
        };
        assert!(from_frame(&bad).is_err());
    }
}
