//! Planar geometry: the math aliases the rest of the crate uses, object shapes, and the collision
//! world that answers clearance queries for a circular robot footprint.
//!
//! This module is the workspace's one boundary to parry2d-f64 (glam vectors): the planner's
//! clearance, segment and line-of-sight queries, and the simulator's distance and ray queries
//! ([`Shape::distance_at`](crate::geometry::Shape::distance_at),
//! [`Shape::cast_ray_at`](crate::geometry::Shape::cast_ray_at)) all go through it. Everything
//! else speaks nalgebra through [`Point`](crate::geometry::Point) and
//! [`Vector`](crate::geometry::Vector). Outline sampling
//! ([`sample_outline`](crate::geometry::Shape::sample_outline),
//! [`sample_segment`](crate::geometry::sample_segment),
//! [`sample_border`](crate::geometry::sample_border)) gives the points the movement graph's Voronoi diagram
//! and the follower's known obstacles are made from.

use parry2d_f64::math::{Pose as ParryPose, Vector as ParryVector};
use parry2d_f64::query;
use parry2d_f64::query::{PointQuery, Ray, RayCast};
use parry2d_f64::shape::{Ball, Cuboid, Segment};

use crate::occupancy::OccupancyGrid;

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
    /// Length of the outline, metres: what [`Shape::sample_outline`] samples.
    pub fn perimeter(&self) -> f64 {
        match *self {
            Shape::Circle { radius } => std::f64::consts::TAU * radius,
            Shape::Rect { length, width } => 2.0 * (length + width),
        }
    }

    /// Radius of the smallest disc centred on the pose that contains the shape.
    pub fn circumradius(&self) -> f64 {
        match *self {
            Shape::Circle { radius } => radius,
            Shape::Rect { length, width } => 0.5 * length.hypot(width),
        }
    }

    /// Distance from `point` to the outline of the shape placed at `pose`; 0 inside.
    ///
    /// ```
    /// use planner::geometry::{Point, Pose, Shape};
    /// let table = Shape::Rect { length: 1.0, width: 0.5 };
    /// assert_eq!(table.distance_at(&Pose::new(0.0, 0.0, 0.0), &Point::new(0.1, 0.1)), 0.0);
    /// ```
    pub fn distance_at(&self, pose: &Pose, point: &Point) -> f64 {
        let pose = parry_pose(pose);
        let point = ParryVector::new(point.x, point.y);
        match *self {
            Shape::Circle { radius } => Ball::new(radius).distance_to_point(&pose, point, true),
            Shape::Rect { length, width } => {
                Cuboid::new(ParryVector::new(0.5 * length, 0.5 * width)).distance_to_point(&pose, point, true)
            }
        }
    }

    /// Distance along the ray from `origin` in the unit `direction` to the outline of the shape
    /// placed at `pose`, up to `max_range`: `None` when the ray misses within that range, 0 when
    /// `origin` is inside the shape.
    ///
    /// ```
    /// use planner::geometry::{Point, Pose, Shape, Vector};
    /// let post = Shape::Circle { radius: 0.5 };
    /// let pose = Pose::new(3.0, 0.0, 0.0);
    /// let hit = post.cast_ray_at(&pose, &Point::new(0.0, 0.0), &Vector::new(1.0, 0.0), 10.0);
    /// assert_eq!(hit, Some(2.5));
    /// ```
    pub fn cast_ray_at(
        &self,
        pose: &Pose,
        origin: &Point,
        direction: &Vector,
        max_range: f64,
    ) -> Option<f64> {
        let pose = parry_pose(pose);
        let ray = Ray::new(
            ParryVector::new(origin.x, origin.y),
            ParryVector::new(direction.x, direction.y),
        );
        match *self {
            Shape::Circle { radius } => Ball::new(radius).cast_ray(&pose, &ray, max_range, true),
            Shape::Rect { length, width } => Cuboid::new(ParryVector::new(0.5 * length, 0.5 * width))
                .cast_ray(&pose, &ray, max_range, true),
        }
    }

    /// Points on the outline of the shape placed at `pose`, no further apart than `spacing`.
    /// Corners of rectangles are always included, so the sampled outline never cuts a corner.
    ///
    /// A circle gives `max(8, ⌈τ·r / spacing⌉)` points from angle 0 counter-clockwise; a
    /// rectangle its corners (+x, +y), (−x, +y), (−x, −y), (+x, −y) in the object's frame, each
    /// edge sampled from its start by [`sample_segment`] without its end.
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

/// Points on the border of the map rectangle `map`, no further apart than `spacing`: its
/// corners `min`, (max.x, min.y), `max`, (min.x, max.y) in that order, each side sampled from
/// its start by [`sample_segment`] without its end.
pub fn sample_border(map: &Aabb, spacing: f64, out: &mut Vec<Point>) {
    let corners = map.corners();
    for side in 0..4 {
        sample_segment(corners[side], corners[(side + 1) % 4], spacing, false, out);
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

    /// The corners counter-clockwise from `min`: `min`, (max.x, min.y), `max`, (min.x, max.y).
    pub fn corners(&self) -> [Point; 4] {
        [
            self.min,
            Point::new(self.max.x, self.min.y),
            self.max,
            Point::new(self.min.x, self.max.y),
        ]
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
    /// The occupancy grid's blocked cells (the static map of a grid scenario).
    Grid,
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
        parry_pose(&self.pose)
    }

    /// Distance from `point` to the obstacle's outline; 0 inside it.
    pub fn distance_to_point(&self, point: &Point) -> f64 {
        self.shape.distance_at(&self.pose, point)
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

/// A pose in parry's terms.
fn parry_pose(pose: &Pose) -> ParryPose {
    ParryPose::new(ParryVector::new(pose.position.x, pose.position.y), pose.yaw)
}

/// The static obstacles of one world state plus the map rectangle, answering clearance queries.
///
/// Degenerate input has a defined answer: a point outside the map has clearance 0; a zero-length
/// segment is treated as a point.
///
/// With an occupancy grid ([`CollisionWorld::with_grid`]) every query also keeps clear of the
/// grid's blocked cells (unknown ones included) and of the space outside it, through the grid's
/// distance transform ([`crate::occupancy`]); the map rectangle is then the grid's bounding box.
#[derive(Debug, Clone)]
pub struct CollisionWorld {
    /// Map rectangle; its border is a wall.
    pub map: Aabb,
    /// Obstacles other than the border.
    pub obstacles: Vec<Obstacle>,
    /// The static occupancy grid, if the map is one.
    pub grid: Option<std::sync::Arc<OccupancyGrid>>,
}

impl CollisionWorld {
    /// A world from the map rectangle and its obstacles.
    pub fn new(map: Aabb, obstacles: Vec<Obstacle>) -> Self {
        Self {
            map,
            obstacles,
            grid: None,
        }
    }

    /// The same world on top of an occupancy grid (`None`: unchanged).
    pub fn with_grid(mut self, grid: Option<std::sync::Arc<OccupancyGrid>>) -> Self {
        self.grid = grid;
        self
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
        if let Some(grid) = &self.grid {
            best = best.min(grid.clearance(point));
        }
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
        let object = self
            .obstacles
            .iter()
            .filter(|o| !ignore(o.key) && o.aabb.overlaps_within(&aabb, radius))
            .find(|o| o.distance_to_segment(from, to) < radius)
            .map(|o| o.key);
        // The static map comes after the objects: a blocking object is the one to report (an
        // action may move it), the grid is never ignored.
        object.or_else(|| {
            let grid = self.grid.as_ref()?;
            (!grid.segment_free(from, to, radius)).then_some(ObstacleKey::Grid)
        })
    }

    /// True when the straight line `from`–`to` (zero width) crosses no obstacle except those for
    /// which `ignore` is true.
    pub fn line_of_sight(&self, from: &Point, to: &Point, ignore: impl Fn(ObstacleKey) -> bool) -> bool {
        let aabb = Aabb::of_segment(*from, *to);
        self.obstacles
            .iter()
            .filter(|o| !ignore(o.key) && o.aabb.overlaps_within(&aabb, 0.0))
            .all(|o| o.distance_to_segment(from, to) > 0.0)
            && self
                .grid
                .as_ref()
                .is_none_or(|grid| ignore(ObstacleKey::Grid) || grid.segment_free(from, to, 0.0))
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
    fn ray_into_circle_hits_its_near_side() {
        let post = Shape::Circle { radius: 0.5 };
        let pose = Pose::new(3.0, 1.0, 0.4);
        let origin = Point::new(0.0, 1.0);
        assert_eq!(
            post.cast_ray_at(&pose, &origin, &Vector::new(1.0, 0.0), 10.0),
            Some(2.5)
        );
        assert_eq!(
            post.cast_ray_at(&pose, &origin, &Vector::new(1.0, 0.0), 2.0),
            None,
            "beyond range"
        );
        assert_eq!(
            post.cast_ray_at(&pose, &origin, &Vector::new(0.0, 1.0), 10.0),
            None,
            "misses"
        );
        let inside = Point::new(3.1, 1.0);
        assert_eq!(
            post.cast_ray_at(&pose, &inside, &Vector::new(1.0, 0.0), 10.0),
            Some(0.0)
        );
    }

    #[test]
    fn ray_into_rotated_rect_hits_its_corner_side() {
        // A 1 × 1 box turned 45°: its corner points at the origin, √½ from its centre.
        let rect = Shape::Rect {
            length: 1.0,
            width: 1.0,
        };
        let pose = Pose::new(2.0, 0.0, std::f64::consts::FRAC_PI_4);
        let hit = rect
            .cast_ray_at(&pose, &Point::new(0.0, 0.0), &Vector::new(1.0, 0.0), 10.0)
            .unwrap();
        assert!(
            (hit - (2.0 - std::f64::consts::FRAC_1_SQRT_2)).abs() < 1e-12,
            "{hit}"
        );
    }

    #[test]
    fn distance_is_zero_inside_and_to_the_outline_outside() {
        let rect = Shape::Rect {
            length: 1.2,
            width: 0.8,
        };
        let pose = Pose::new(1.0, 2.0, 0.0);
        assert_eq!(rect.distance_at(&pose, &Point::new(1.3, 2.1)), 0.0);
        assert!((rect.distance_at(&pose, &Point::new(2.0, 2.0)) - 0.4).abs() < 1e-12);
        let disc = Shape::Circle { radius: 0.25 };
        assert!((disc.distance_at(&pose, &Point::new(1.0, 3.0)) - 0.75).abs() < 1e-12);
        let obstacle = Obstacle::new(ObstacleKey::Object(0), rect, pose);
        let point = Point::new(0.1, 2.9);
        assert_eq!(
            obstacle.distance_to_point(&point),
            rect.distance_at(&pose, &point)
        );
    }

    #[test]
    fn outline_point_counts_follow_the_spacing_rule() {
        let mut points = Vec::new();
        // τ · 0.5 / 0.1 = 31.4… → 32 points; a small circle still has 8.
        Shape::Circle { radius: 0.5 }.sample_outline(&Pose::new(0.0, 0.0, 0.0), 0.1, &mut points);
        assert_eq!(points.len(), 32);
        assert_eq!(points[0], Point::new(0.5, 0.0), "from angle 0");
        points.clear();
        Shape::Circle { radius: 0.01 }.sample_outline(&Pose::new(0.0, 0.0, 0.0), 0.1, &mut points);
        assert_eq!(points.len(), 8);
        points.clear();
        // Edges 1.0 and 0.45 at 0.1 m: 10 + 5 + 10 + 5 points, first the (+x, +y) corner.
        let rect = Shape::Rect {
            length: 1.0,
            width: 0.45,
        };
        rect.sample_outline(&Pose::new(2.0, 1.0, 0.0), 0.1, &mut points);
        assert_eq!(points.len(), 30);
        assert_eq!(points[0], Point::new(2.5, 1.225));
        assert_eq!(points[10], Point::new(1.5, 1.225));
        points.clear();
        let map = Aabb {
            min: Point::new(0.0, 0.0),
            max: Point::new(2.0, 1.0),
        };
        sample_border(&map, 0.5, &mut points);
        assert_eq!(points.len(), 4 + 2 + 4 + 2);
        assert_eq!(
            [points[0], points[4], points[6], points[10]],
            map.corners(),
            "corners min, (max.x, min.y), max, (min.x, max.y)"
        );
        points.clear();
        sample_segment(
            Point::new(0.0, 0.0),
            Point::new(0.0, 0.0),
            0.1,
            false,
            &mut points,
        );
        assert_eq!(
            points,
            [Point::new(0.0, 0.0)],
            "a zero-length segment is its start"
        );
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
