//! The crate's own planar math: a 2-D vector, a planar pose, angle wrapping.
//!
//! The controllers need a handful of operations only; owning them keeps the crate free of
//! dependencies and every type `Copy`.

use core::ops::{Add, AddAssign, Mul, Neg, Sub};

/// A point or displacement in the plane, metres. The frame is in the variable's name
/// (`subgoal_robot`, `point_map`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Vec2 {
    /// x (forward in the robot frame), metres.
    pub x: f64,
    /// y (left in the robot frame), metres.
    pub y: f64,
}

impl Vec2 {
    /// The origin.
    pub const ZERO: Vec2 = Vec2 { x: 0.0, y: 0.0 };

    /// A vector from its components.
    pub const fn new(x: f64, y: f64) -> Self {
        Self { x, y }
    }

    /// The unit vector at `angle` radians from the x axis.
    pub fn from_angle(angle: f64) -> Self {
        let (sin, cos) = angle.sin_cos();
        Self { x: cos, y: sin }
    }

    /// Dot product.
    pub fn dot(self, other: Vec2) -> f64 {
        self.x * other.x + self.y * other.y
    }

    /// z component of the cross product (positive when `other` is counter-clockwise of `self`).
    pub fn cross(self, other: Vec2) -> f64 {
        self.x * other.y - self.y * other.x
    }

    /// Squared length.
    pub fn norm_squared(self) -> f64 {
        self.dot(self)
    }

    /// Length. (A plain square root: `hypot`'s overflow safety is not needed for metres and
    /// costs several times as much in the per-beam loop.)
    pub fn norm(self) -> f64 {
        self.norm_squared().sqrt()
    }

    /// Angle from the x axis, radians in [-π, π]; 0 for the zero vector.
    pub fn angle(self) -> f64 {
        self.y.atan2(self.x)
    }

    /// Distance to `other`.
    pub fn distance(self, other: Vec2) -> f64 {
        (self - other).norm()
    }

    /// True when both components are finite.
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite()
    }

    /// The vector rotated counter-clockwise by the angle whose sine and cosine are given.
    pub fn rotated_by(self, sin: f64, cos: f64) -> Self {
        Self {
            x: cos * self.x - sin * self.y,
            y: sin * self.x + cos * self.y,
        }
    }
}

impl Add for Vec2 {
    type Output = Vec2;
    fn add(self, other: Vec2) -> Vec2 {
        Vec2::new(self.x + other.x, self.y + other.y)
    }
}

impl AddAssign for Vec2 {
    fn add_assign(&mut self, other: Vec2) {
        self.x += other.x;
        self.y += other.y;
    }
}

impl Sub for Vec2 {
    type Output = Vec2;
    fn sub(self, other: Vec2) -> Vec2 {
        Vec2::new(self.x - other.x, self.y - other.y)
    }
}

impl Mul<f64> for Vec2 {
    type Output = Vec2;
    fn mul(self, factor: f64) -> Vec2 {
        Vec2::new(self.x * factor, self.y * factor)
    }
}

impl Neg for Vec2 {
    type Output = Vec2;
    fn neg(self) -> Vec2 {
        Vec2::new(-self.x, -self.y)
    }
}

/// A planar pose: the robot's position and heading in the map frame (REP-103: x forward, y
/// left, yaw counter-clockwise).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose2 {
    /// Position, metres.
    pub position: Vec2,
    /// Heading, radians.
    pub yaw: f64,
}

impl Pose2 {
    /// A pose from `x`, `y`, `yaw`.
    pub const fn new(x: f64, y: f64, yaw: f64) -> Self {
        Self {
            position: Vec2::new(x, y),
            yaw,
        }
    }

    /// True when position and yaw are finite.
    pub fn is_finite(&self) -> bool {
        self.position.is_finite() && self.yaw.is_finite()
    }

    /// A map-frame point expressed in this pose's frame (`pose_map_robot.to_local(point_map)` is
    /// `point_robot`).
    pub fn to_local(&self, point: Vec2) -> Vec2 {
        let (sin, cos) = self.yaw.sin_cos();
        (point - self.position).rotated_by(-sin, cos)
    }

    /// A point of this pose's frame expressed in the parent frame (the inverse of
    /// [`Pose2::to_local`]).
    pub fn to_parent(&self, point: Vec2) -> Vec2 {
        let (sin, cos) = self.yaw.sin_cos();
        self.position + point.rotated_by(sin, cos)
    }
}

/// `angle` wrapped into [-π, π). Non-finite input gives NaN, which callers reject first.
///
/// Angles within one turn of the interval (every difference of two wrapped angles) take a
/// branch and one addition; only others pay for the remainder, a software `fmod` that cost the
/// follower's step a tenth of its time when every angle went through it.
pub fn wrap_angle(angle: f64) -> f64 {
    use core::f64::consts::{PI, TAU};
    if (-PI..PI).contains(&angle) {
        return angle;
    }
    if (PI..3.0 * PI).contains(&angle) {
        let wrapped = angle - TAU;
        if (-PI..PI).contains(&wrapped) {
            return wrapped;
        }
    } else if (-3.0 * PI..-PI).contains(&angle) {
        let wrapped = angle + TAU;
        if (-PI..PI).contains(&wrapped) {
            return wrapped;
        }
    }
    let wrapped = (angle + PI).rem_euclid(TAU) - PI;
    // rem_euclid can round up to exactly TAU for angles just below -π.
    if wrapped >= PI {
        wrapped - TAU
    } else {
        wrapped
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::PI;

    #[test]
    fn wrap_angle_stays_in_half_open_range() {
        for angle in [0.0, PI, -PI, 3.0 * PI, -3.0 * PI, 7.5, -7.5, 1e-300, -1e-17 - PI] {
            let wrapped = wrap_angle(angle);
            assert!((-PI..PI).contains(&wrapped), "{angle} -> {wrapped}");
            assert!(((wrapped - angle) / (2.0 * PI)).fract().abs() < 1e-9 || (wrapped - angle).abs() < 1e-9);
        }
        assert_eq!(wrap_angle(PI), -PI);
        assert!((wrap_angle(0.25) - 0.25).abs() < 1e-15);
    }

    #[test]
    fn wrap_angle_fast_path_agrees_with_the_remainder() {
        use core::f64::consts::TAU;
        let by_remainder = |angle: f64| {
            let wrapped = (angle + PI).rem_euclid(TAU) - PI;
            if wrapped >= PI {
                wrapped - TAU
            } else {
                wrapped
            }
        };
        for k in -4000..=4000 {
            let angle = f64::from(k) * 0.0025 + 0.000_13;
            let (fast, slow) = (wrap_angle(angle), by_remainder(angle));
            assert!((-PI..PI).contains(&fast), "{angle} -> {fast}");
            assert!((fast - slow).abs() < 1e-12, "{angle}: {fast} vs {slow}");
        }
    }

    #[test]
    fn local_and_parent_frames_are_inverse() {
        let pose_map_robot = Pose2::new(1.0, -2.0, 0.7);
        let point_map = Vec2::new(3.0, 0.5);
        let point_robot = pose_map_robot.to_local(point_map);
        let back = pose_map_robot.to_parent(point_robot);
        assert!(back.distance(point_map) < 1e-12);
        // A point straight ahead of a robot facing +y.
        let facing_up = Pose2::new(0.0, 0.0, PI / 2.0);
        let ahead = facing_up.to_local(Vec2::new(0.0, 2.0));
        assert!((ahead.x - 2.0).abs() < 1e-12 && ahead.y.abs() < 1e-12);
    }
}
