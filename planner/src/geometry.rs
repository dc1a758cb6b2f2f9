//! Planar geometry: the math aliases the rest of the crate uses, object shapes, and the collision
//! world that answers clearance queries for a circular robot footprint.
//!
//! This module is the one boundary to parry2d-f64 (glam vectors) and spade (its own point type);
//! everything else in the crate speaks nalgebra through [`Point`] and [`Vector`].

use parry2d_f64::math::{Pose as ParryPose, Vector as ParryVector};
use parry2d_f64::query;
use parry2d_f64::query::PointQuery;
use parry2d_f64::shape::{Ball, Cuboid, Segment};

/// A point in the map frame, metres.
pub type Point = nalgebra::Point2<f64>;
/// A displacement in the map frame, metres.
pub type Vector = nalgebra::Vector2<f64>;

/// Pose in the map frame: position and yaw (REP-103, yaw counter-clockwise from x).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Position, metres.
    pub position: Point,
    /// Heading, radians.
    pub yaw: f64,
}

impl Pose {
    /// A pose from `x`, `y`, `yaw`.
    pub fn new(x: f64, y: f64, yaw: f64) -> Self {
        Self {
            position: Point::new(x, y),
            yaw,
        }
    }
}

/// The 2-D outline of an object, centred on its pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// A disc of the given radius.
    Circle {
        /// Radius, metres.
        radius: f64,
    },
    /// A rectangle `length` along the object's x axis and `width` across it.
    Rect {
        /// Extent along the object's x axis, metres.
        length: f64,
        /// Extent along the object's y axis, metres.
        width: f64,
    },
}

impl Shape {
    /// Radius of the smallest disc centred on the pose that contains the shape.
    pub fn circumradius(&self) -> f64 {
        match *self {
            Shape::Circle { radius } => radius,
            Shape::Rect { length, width } => 0.5 * length.hypot(width),
        }
    }

    /// Points on the outline of the shape placed at `pose`, no further apart than `spacing`.
    /// Corners of rectangles are always included, so the sampled outline never cuts a corner.
    pub fn sample_outline(&self, pose: &Pose, spacing: f64, out: &mut Vec<Point>) {
        match *self {
            Shape::Circle { radius } => {
                let circumference = std::f64::consts::TAU * radius;
                let count = ((circumference / spacing).ceil() as usize).max(8);
                for i in 0..count {
                    let angle = std::f64::consts::TAU * i as f64 / count as f64;
                    out.push(pose.position + Vector::new(angle.cos(), angle.sin()) * radius);
                }
            }
            Shape::Rect { length, width } => {
                let (sin, cos) = pose.yaw.sin_cos();
                let corners_object = [
                    (0.5 * length, 0.5 * width),
                    (-0.5 * length, 0.5 * width),
                    (-0.5 * length, -0.5 * width),
                    (0.5 * length, -0.5 * width),
                ];
                let corners_map: Vec<Point> = corners_object
                    .iter()
                    .map(|&(x, y)| pose.position + Vector::new(cos * x - sin * y, sin * x + cos * y))
                    .collect();
                for i in 0..4 {
                    let from = corners_map[i];
                    let to = corners_map[(i + 1) % 4];
                    sample_segment(from, to, spacing, false, out);
                }
            }
        }
    }
}

/// Points from `from` towards `to` no further apart than `spacing`; `to` itself only when
/// `include_end`.
pub fn sample_segment(from: Point, to: Point, spacing: f64, include_end: bool, out: &mut Vec<Point>) {
    let length = (to - from).norm();
    let count = ((length / spacing).ceil() as usize).max(1);
    let last = if include_end { count } else { count - 1 };
    for i in 0..=last {
        out.push(from + (to - from) * (i as f64 / count as f64));
    }
}

/// Axis-aligned bounding box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// Lower corner.
    pub min: Point,
    /// Upper corner.
    pub max: Point,
}

impl Aabb {
    /// The box around a shape at a pose.
    pub fn of_shape(shape: &Shape, pose: &Pose) -> Self {
        let half = match *shape {
            Shape::Circle { radius } => Vector::new(radius, radius),
            Shape::Rect { length, width } => {
                let (sin, cos) = pose.yaw.sin_cos();
                Vector::new(
                    0.5 * (length * cos.abs() + width * sin.abs()),
                    0.5 * (length * sin.abs() + width * cos.abs()),
                )
            }
        };
        Self {
            min: pose.position - half,
            max: pose.position + half,
        }
    }

    /// The box around a segment.
    pub fn of_segment(from: Point, to: Point) -> Self {
        Self {
            min: Point::new(from.x.min(to.x), from.y.min(to.y)),
            max: Point::new(from.x.max(to.x), from.y.max(to.y)),
        }
    }

    /// True when the boxes, each grown by `margin` on every side, overlap.
    pub fn overlaps_within(&self, other: &Aabb, margin: f64) -> bool {
        self.min.x - margin <= other.max.x
            && other.min.x - margin <= self.max.x
            && self.min.y - margin <= other.max.y
            && other.min.y - margin <= self.max.y
    }

    /// True when `point` lies inside the box grown by `margin`.
    pub fn contains_within(&self, point: &Point, margin: f64) -> bool {
        point.x >= self.min.x - margin
            && point.x <= self.max.x + margin
            && point.y >= self.min.y - margin
            && point.y <= self.max.y + margin
    }
}

/// One obstacle of a [`CollisionWorld`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Obstacle {
    /// What the obstacle stands for; the world's caller gives the meaning (object or wall index).
    pub key: ObstacleKey,
    /// Outline.
    pub shape: Shape,
    /// Placement in the map frame.
    pub pose: Pose,
    /// Bounding box of the outline.
    pub aabb: Aabb,
}

/// Which part of the scene an obstacle comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum ObstacleKey {
    /// The map rectangle's border.
    Border,
    /// One side of the map rectangle's border (0 bottom, 1 right, 2 top, 3 left); the sides
    /// are separate obstacles to the generalized Voronoi diagram, so an empty room has one.
    BorderSide(u8),
    /// A wall segment of the scenario, by index.
    Wall(usize),
    /// A scene object, by index into the world's objects.
    Object(usize),
}

impl Obstacle {
    /// An obstacle from a shape at a pose.
    pub fn new(key: ObstacleKey, shape: Shape, pose: Pose) -> Self {
        Self {
            key,
            shape,
            pose,
            aabb: Aabb::of_shape(&shape, &pose),
        }
    }

    fn parry_pose(&self) -> ParryPose {
        ParryPose::new(
            ParryVector::new(self.pose.position.x, self.pose.position.y),
            self.pose.yaw,
        )
    }

    /// Distance from `point` to the obstacle's outline; 0 inside it.
    pub fn distance_to_point(&self, point: &Point) -> f64 {
        let pose = self.parry_pose();
        let point = ParryVector::new(point.x, point.y);
        match self.shape {
            Shape::Circle { radius } => Ball::new(radius).distance_to_point(&pose, point, true),
            Shape::Rect { length, width } => {
                Cuboid::new(ParryVector::new(0.5 * length, 0.5 * width)).distance_to_point(&pose, point, true)
            }
        }
    }

    /// Distance between the outlines of two obstacles; 0 when they touch or overlap.
    pub fn distance_to_obstacle(&self, other: &Obstacle) -> f64 {
        let parry_shape = |shape: &Shape| -> Box<dyn parry2d_f64::shape::Shape> {
            match *shape {
                Shape::Circle { radius } => Box::new(Ball::new(radius)),
                Shape::Rect { length, width } => {
                    Box::new(Cuboid::new(ParryVector::new(0.5 * length, 0.5 * width)))
                }
            }
        };
        let (a, b) = (parry_shape(&self.shape), parry_shape(&other.shape));
        query::distance(&self.parry_pose(), a.as_ref(), &other.parry_pose(), b.as_ref())
            .map(|d| d.distance)
            .unwrap_or(0.0)
    }

    /// Distance from the segment `from`–`to` to the obstacle; 0 when they touch or overlap.
    pub fn distance_to_segment(&self, from: &Point, to: &Point) -> f64 {
        if (to - from).norm_squared() < 1e-18 {
            return self.distance_to_point(from);
        }
        let segment = Segment::new(ParryVector::new(from.x, from.y), ParryVector::new(to.x, to.y));
        let identity = ParryPose::IDENTITY;
        let pose = self.parry_pose();
        let result = match self.shape {
            Shape::Circle { radius } => query::distance(&identity, &segment, &pose, &Ball::new(radius)),
            Shape::Rect { length, width } => query::distance(
                &identity,
                &segment,
                &pose,
                &Cuboid::new(ParryVector::new(0.5 * length, 0.5 * width)),
            ),
        };
        // Segment–ball and segment–cuboid are supported by parry's default dispatcher; the
        // fallback keeps the answer conservative should that ever change.
        result.map(|d| d.distance).unwrap_or(0.0)
    }
}

/// The static obstacles of one world state plus the map rectangle, answering clearance queries.
///
/// Degenerate input has a defined answer: a point outside the map has clearance 0; a zero-length
/// segment is treated as a point.
#[derive(Debug, Clone)]
pub struct CollisionWorld {
    /// Map rectangle; its border is a wall.
    pub map: Aabb,
    /// Obstacles other than the border.
    pub obstacles: Vec<Obstacle>,
}

impl CollisionWorld {
    /// A world from the map rectangle and its obstacles.
    pub fn new(map: Aabb, obstacles: Vec<Obstacle>) -> Self {
        Self { map, obstacles }
    }

    /// Distance from `point` to the map border (0 outside the map).
    pub fn border_clearance(&self, point: &Point) -> f64 {
        let dx = (point.x - self.map.min.x).min(self.map.max.x - point.x);
        let dy = (point.y - self.map.min.y).min(self.map.max.y - point.y);
        dx.min(dy).max(0.0)
    }

    /// Distance from `point` to the nearest obstacle or the border, capped at `cap`.
    pub fn clearance(&self, point: &Point, cap: f64) -> f64 {
        let mut best = self.border_clearance(point).min(cap);
        for obstacle in &self.obstacles {
            if !obstacle.aabb.contains_within(point, best) {
                continue;
            }
            best = best.min(obstacle.distance_to_point(point));
        }
        best
    }

    /// True when a disc of `radius` at `point` touches nothing.
    pub fn point_free(&self, point: &Point, radius: f64) -> bool {
        self.clearance(point, radius + 1.0) >= radius
    }

    /// True when a disc of `radius` swept along `from`–`to` touches nothing.
    pub fn segment_free(&self, from: &Point, to: &Point, radius: f64) -> bool {
        self.first_segment_blocker(from, to, radius, |_| false).is_none()
    }

    /// The first obstacle (in world order) that a disc of `radius` swept along `from`–`to`
    /// touches, skipping obstacles for which `ignore` is true; `Some(ObstacleKey::Border)` when
    /// the sweep leaves the map.
    pub fn first_segment_blocker(
        &self,
        from: &Point,
        to: &Point,
        radius: f64,
        ignore: impl Fn(ObstacleKey) -> bool,
    ) -> Option<ObstacleKey> {
        // The map is convex: both end discs inside means the whole sweep is inside.
        if self.border_clearance(from) < radius || self.border_clearance(to) < radius {
            return Some(ObstacleKey::Border);
        }
        let aabb = Aabb::of_segment(*from, *to);
        self.obstacles
            .iter()
            .filter(|o| !ignore(o.key) && o.aabb.overlaps_within(&aabb, radius))
            .find(|o| o.distance_to_segment(from, to) < radius)
            .map(|o| o.key)
    }

    /// True when the straight line `from`–`to` (zero width) crosses no obstacle except those for
    /// which `ignore` is true.
    pub fn line_of_sight(&self, from: &Point, to: &Point, ignore: impl Fn(ObstacleKey) -> bool) -> bool {
        let aabb = Aabb::of_segment(*from, *to);
        self.obstacles
            .iter()
            .filter(|o| !ignore(o.key) && o.aabb.overlaps_within(&aabb, 0.0))
            .all(|o| o.distance_to_segment(from, to) > 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn room() -> CollisionWorld {
        CollisionWorld::new(
            Aabb {
                min: Point::new(0.0, 0.0),
                max: Point::new(4.0, 4.0),
            },
            vec![Obstacle::new(
                ObstacleKey::Object(0),
                Shape::Rect {
                    length: 1.0,
                    width: 1.0,
                },
                Pose::new(2.0, 2.0, 0.0),
            )],
        )
    }

    #[test]
    fn clearance_measures_to_nearest_outline() {
        let world = room();
        assert!((world.clearance(&Point::new(1.0, 2.0), 10.0) - 0.5).abs() < 1e-9);
        assert!((world.clearance(&Point::new(0.2, 0.3), 10.0) - 0.2).abs() < 1e-9);
        assert_eq!(world.clearance(&Point::new(2.0, 2.0), 10.0), 0.0);
        assert_eq!(world.clearance(&Point::new(-1.0, 2.0), 10.0), 0.0);
    }

    #[test]
    fn segment_through_obstacle_is_blocked() {
        let world = room();
        assert!(!world.segment_free(&Point::new(0.5, 2.0), &Point::new(3.5, 2.0), 0.2));
        assert!(world.segment_free(&Point::new(0.5, 0.5), &Point::new(3.5, 0.5), 0.2));
        // Passing 0.25 m from the box: a 0.2 m disc fits, a 0.3 m one does not.
        assert!(world.segment_free(&Point::new(0.5, 2.75), &Point::new(3.5, 2.75), 0.2));
        assert!(!world.segment_free(&Point::new(0.5, 2.75), &Point::new(3.5, 2.75), 0.3));
    }

    #[test]
    fn rotated_rect_outline_samples_lie_on_outline() {
        let shape = Shape::Rect {
            length: 1.2,
            width: 0.8,
        };
        let pose = Pose::new(1.0, -2.0, 0.7);
        let obstacle = Obstacle::new(ObstacleKey::Object(0), shape, pose);
        let mut samples = Vec::new();
        shape.sample_outline(&pose, 0.05, &mut samples);
        assert!(samples.len() >= 80);
        for sample in &samples {
            assert!(obstacle.distance_to_point(sample) < 1e-9);
            assert!(obstacle.aabb.contains_within(sample, 1e-9));
        }
    }
}
