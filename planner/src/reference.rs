//! An independent reference planner: the shortest collision-free path for a disc robot, used to
//! judge the length of the movement graph's paths (benchmark goal: our length / true length ≤ 1.10).
//!
//! It shares nothing with [`crate::movement`] except the exact clearance queries of
//! [`CollisionWorld`]; the independence is in the graph construction:
//! 1. every obstacle is inflated by the robot radius (Minkowski sum with a disc: a rectangle
//!    becomes a rounded rectangle, a circle a bigger circle) and the inflated outline is replaced
//!    by a convex polygon that *contains* it: tangents to the arcs at evenly spaced angles, so the
//!    vertices sit at `arc_radius / cos(θ/2)`. An arc also gets a tangent at the bearing of the
//!    start or the goal when that point might lie in the sliver between arc and polygon, so
//!    both lie outside every polygon;
//! 2. the candidate vertices are the polygon vertices where the robot disc fits;
//! 3. A* with the Euclidean heuristic runs from start to goal over the visibility graph of the
//!    candidates, built lazily: an edge is tested (exact [`CollisionWorld::segment_free`]) only
//!    when its end is expanded and the edge would improve the other end. Before that test, an
//!    edge between two polygon vertices is dropped unless its line is tangent to the polygon at
//!    both ends: a shortest path bends only around an obstacle (the reduced visibility graph).
//!    This makes a café of 700 vertices take milliseconds instead of a tenth of a second.
//!
//! # Accuracy
//!
//! Every returned segment is collision-free ([`CollisionWorld::segment_free`] with the exact
//! radius), so the length is an *upper bound* on the true shortest length. The pruning is exact
//! for the polygonal domain (the shrunk map minus the polygon interiors), and each polygon lies
//! between the shape inflated by `r` and the shape inflated by `r' = r / cos(θ/2)`; the length of
//! a shortest path grows with the inflation at the rate of its total turning angle. The excess
//! over the true length is therefore about `r·(1/cos(θ/2) − 1)` per radian wrapped around a
//! rectangle corner, with `θ = π / (2 · corner_vertices)`: 1.45 mm per radian for `r = 0.3` m at
//! the default 8 vertices per quarter arc, at most about 2.3 mm per fully wrapped corner. For a
//! circle of radius `c` it is `(c + r)·(1/cos(π/n) − 1)` per radian with `n` circle vertices
//! (1.2 mm for `c + r = 0.55` m at the default 48). The bound shrinks as the resolution grows,
//! and the result converges to the true length.
//!
//! One case falls outside that bound: a gap that is wider than the robot by less than about
//! twice the polygon excess (a few millimetres at the default resolution) is closed by the
//! polygons although the robot fits. Vertices near another obstacle are exempt from the pruning
//! so that such a gap is still used where the vertices allow it; where they do not, the result
//! is a longer path (still collision-free) or `None`. A finer resolution opens the gap.
//!
//! The map border needs no vertices: the map rectangle shrunk by the radius is convex, and a
//! shortest path never bends around its corners.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use crate::geometry::{CollisionWorld, Obstacle, Point, Shape, Vector};

/// Resolution of the polygons that replace the inflated obstacle outlines; the default is 8
/// vertices per quarter corner arc and 48 around a circle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReferenceParams {
    /// Vertices on each quarter arc of a rectangle's rounded corner; at least 1 (fewer is raised
    /// to 1, which gives the rectangle grown by the radius with square corners).
    pub corner_vertices: usize,
    /// Vertices around an inflated circle; at least 3 (fewer is raised to 3).
    pub circle_vertices: usize,
}

impl Default for ReferenceParams {
    fn default() -> Self {
        Self {
            corner_vertices: 8,
            circle_vertices: 48,
        }
    }
}

/// A collision-free path and its length.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferencePath {
    /// Waypoints in the map frame: the start, the polygon vertices the path bends at, the goal
    /// (a single point when start and goal coincide).
    pub points: Vec<Point>,
    /// Sum of the segment lengths, metres.
    pub length: f64,
}

/// How far, metres, each polygon is pushed out beyond the inflated outline, so that its edges
/// pass the exact clearance test despite rounding (which is about 1e-15 m at room scale).
const CLEARANCE_MARGIN: f64 = 1e-9;

/// Shortest collision-free path for a disc of `radius` from `start` to `goal`, by a visibility
/// graph over the obstacles inflated by the radius, at the default resolution.
///
/// Every segment of the result satisfies [`CollisionWorld::segment_free`] for `radius`; the length
/// is an upper bound on the true shortest length, within the bound of the module docs.
/// `None` when the start or the goal is not free, when no path exists, or when the input is
/// degenerate (a non-finite point, a radius that is not a positive finite number).
///
/// ```
/// use planner::geometry::{Aabb, CollisionWorld, Point};
/// use planner::reference::shortest_path;
/// let room = CollisionWorld::new(
///     Aabb { min: Point::new(0.0, 0.0), max: Point::new(3.0, 2.0) },
///     Vec::new(),
/// );
/// let path = shortest_path(&room, Point::new(0.5, 1.0), Point::new(2.5, 1.0), 0.2).unwrap();
/// assert_eq!(path.length, 2.0);
/// ```
pub fn shortest_path(
    world: &CollisionWorld,
    start: Point,
    goal: Point,
    radius: f64,
) -> Option<ReferencePath> {
    shortest_path_with(world, start, goal, radius, &ReferenceParams::default())
}

/// [`shortest_path`] at the resolution of `params`.
pub fn shortest_path_with(
    world: &CollisionWorld,
    start: Point,
    goal: Point,
    radius: f64,
    params: &ReferenceParams,
) -> Option<ReferencePath> {
    let finite = |p: &Point| p.x.is_finite() && p.y.is_finite();
    if !(radius.is_finite() && radius > 0.0 && finite(&start) && finite(&goal)) {
        return None;
    }
    if !world.point_free(&start, radius) || !world.point_free(&goal, radius) {
        return None;
    }
    if start == goal {
        return Some(ReferencePath {
            points: vec![start],
            length: 0.0,
        });
    }
    let nodes = candidate_nodes(world, start, goal, radius, params);
    a_star(world, radius, &nodes, EdgeFilter::Tangent)
}

/// The clearance a [`shortest_path_keeping`] result keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KeptClearance {
    /// The whole path keeps `radius + margin`.
    Margin,
    /// The start or the goal is closer than `radius + margin` to an obstacle: the result is the
    /// radius-only [`shortest_path`].
    EndWithinMargin,
    /// No path keeps the margin along the radius-only path's route (none at all, or only a
    /// detour through other gaps, see [`shortest_path_keeping`]): the result is the radius-only
    /// [`shortest_path`].
    RouteTooNarrow,
}

/// Extra length, metres, beyond `margin` × the turning allowance that a margin path may have and
/// still count as the radius path's route; absorbs the polygon resolution.
const SAME_ROUTE_SLACK: f64 = 0.01;

/// The reference for a planner that keeps a clearance `margin` beyond the robot radius where the
/// space allows it (the movement graph's [`crate::movement::MovementParams::clearance_margin`]):
/// the shortest path for a disc of `radius + margin` when it follows the route of the radius-only
/// [`shortest_path`], otherwise that radius-only path, with which of the two it is.
///
/// "Follows the route" is judged by length: inflating the obstacles along one route by `margin`
/// lengthens the shortest path by about `margin` × its total turning angle. A margin path longer
/// than the radius path by more than twice that (plus 1 cm) goes another way, round a passage the
/// robot fits through without the margin; the planner keeps the radius-only route there (centre
/// line of the passage), so that detour is no reference for it.
///
/// This is the simple variant of "the margin where it fits": a route that could keep the margin
/// everywhere except in one narrow passage, or whose start or goal is within the margin of an
/// obstacle, falls back to the radius only over its whole length, so for such pairs the reference
/// is shorter than the true "margin where it fits" optimum and the ratio against it errs towards
/// the planner looking worse. A margin that is not a non-negative finite number is treated as 0
/// (the result is then always the radius-only path, as [`KeptClearance::RouteTooNarrow`]).
/// `None` exactly when [`shortest_path`] gives `None`.
///
/// ```
/// use planner::geometry::{Aabb, CollisionWorld, Point};
/// use planner::reference::{shortest_path_keeping, KeptClearance};
/// let room = CollisionWorld::new(
///     Aabb { min: Point::new(0.0, 0.0), max: Point::new(3.0, 2.0) },
///     Vec::new(),
/// );
/// let (path, kept) =
///     shortest_path_keeping(&room, Point::new(0.5, 1.0), Point::new(2.5, 1.0), 0.2, 0.03).unwrap();
/// assert_eq!((path.length, kept), (2.0, KeptClearance::Margin));
/// ```
pub fn shortest_path_keeping(
    world: &CollisionWorld,
    start: Point,
    goal: Point,
    radius: f64,
    margin: f64,
) -> Option<(ReferencePath, KeptClearance)> {
    let tight = shortest_path(world, start, goal, radius)?;
    let margin = if margin.is_finite() { margin.max(0.0) } else { 0.0 };
    if margin == 0.0 {
        return Some((tight, KeptClearance::RouteTooNarrow));
    }
    let inflated = radius + margin;
    if !world.point_free(&start, inflated) || !world.point_free(&goal, inflated) {
        return Some((tight, KeptClearance::EndWithinMargin));
    }
    match shortest_path(world, start, goal, inflated) {
        Some(path) if path.length <= tight.length + 2.0 * margin * turning(&tight) + SAME_ROUTE_SLACK => {
            Some((path, KeptClearance::Margin))
        }
        _ => Some((tight, KeptClearance::RouteTooNarrow)),
    }
}

/// Total turning angle of a path, radians: the sum of the absolute heading changes at its bends.
fn turning(path: &ReferencePath) -> f64 {
    path.points
        .windows(3)
        .map(|w| {
            let (a, b) = (w[1] - w[0], w[2] - w[1]);
            a.perp(&b).atan2(a.dot(&b)).abs()
        })
        .sum()
}

/// The start (node 0), the goal (node 1) and the free vertices of the inflated polygons.
///
/// A vertex within [`pinch_reach`] of another obstacle's inflated outline is *pinched*: it may sit
/// at or in a gap that the polygons close although the inflated shapes leave it open by a hair,
/// where a path bends at it around the other obstacle, not tangent to its own polygon. Pinched
/// vertices are exempt from the tangency pruning (they get no polygon neighbours), so a path
/// through such a gap is still found where the vertices allow it.
fn candidate_nodes(
    world: &CollisionWorld,
    start: Point,
    goal: Point,
    radius: f64,
    params: &ReferenceParams,
) -> Vec<Node> {
    let finite = |p: &Point| p.x.is_finite() && p.y.is_finite();
    let mut nodes = vec![
        Node {
            position: start,
            polygon_neighbours: None,
        },
        Node {
            position: goal,
            polygon_neighbours: None,
        },
    ];
    let inflation = radius + CLEARANCE_MARGIN;
    let pinch_distances: Vec<f64> = world
        .obstacles
        .iter()
        .map(|obstacle| radius + pinch_reach(&obstacle.shape, inflation, params))
        .collect();
    let mut polygon = Vec::new();
    for (owner, obstacle) in world.obstacles.iter().enumerate() {
        polygon.clear();
        inflated_polygon(obstacle, inflation, params, &[start, goal], &mut polygon);
        let count = polygon.len();
        for (index, vertex) in polygon.iter().enumerate() {
            if !(finite(vertex) && world.point_free(vertex, radius)) {
                continue;
            }
            let pinched = world.obstacles.iter().enumerate().any(|(other, obstacle)| {
                let pinch_distance = pinch_distances[other];
                other != owner
                    && obstacle.aabb.contains_within(vertex, pinch_distance)
                    && obstacle.distance_to_point(vertex) < pinch_distance
            });
            nodes.push(Node {
                position: *vertex,
                polygon_neighbours: (!pinched)
                    .then(|| (polygon[(index + count - 1) % count], polygon[(index + 1) % count])),
            });
        }
    }
    nodes
}

/// Which edges the search tests for visibility.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum EdgeFilter {
    /// Only edges tangent to the polygons at both ends (the reduced visibility graph).
    Tangent,
    /// Every edge; the tests compare it with [`EdgeFilter::Tangent`].
    #[cfg(test)]
    All,
}

/// A vertex of the search: the start, the goal, or a polygon vertex with its two neighbours on
/// the polygon (for the tangency test; `None` for the start, the goal and pinched vertices).
#[derive(Debug, Clone, Copy)]
struct Node {
    position: Point,
    polygon_neighbours: Option<(Point, Point)>,
}

impl Node {
    /// False when the line through `other` and this node crosses this node's polygon, i.e. the
    /// polygon's neighbours lie strictly on opposite sides of it: no shortest path uses the edge.
    fn is_tangent_towards(&self, other: &Point) -> bool {
        let Some((previous, next)) = self.polygon_neighbours else {
            return true;
        };
        let direction = self.position - other;
        let side = |neighbour: Point| {
            let offset = neighbour - self.position;
            let scale = direction.norm() * offset.norm();
            if scale == 0.0 {
                0.0
            } else {
                direction.perp(&offset) / scale
            }
        };
        // A sine below the tolerance counts as collinear: keeping an edge too many is harmless.
        const COLLINEAR_SINE: f64 = 1e-9;
        let (previous_side, next_side) = (side(previous), side(next));
        !((previous_side > COLLINEAR_SINE && next_side < -COLLINEAR_SINE)
            || (previous_side < -COLLINEAR_SINE && next_side > COLLINEAR_SINE))
    }
}

/// How far beyond its inflated outline an obstacle pinches other polygons' vertices: twice its
/// polygon's excess (two slivers together can close a gap) plus half its longest arc edge (a path
/// bends at the last vertex before such a gap). Shrinks as the resolution grows; the randomized
/// comparison with the unpruned search in the tests found no shortfall with it at the default
/// resolution.
fn pinch_reach(shape: &Shape, inflation: f64, params: &ReferenceParams) -> f64 {
    let (arc_radius, half_step) = match *shape {
        Shape::Circle { radius } => (
            radius + inflation,
            std::f64::consts::PI / params.circle_vertices.max(3) as f64,
        ),
        Shape::Rect { .. } => (
            inflation,
            std::f64::consts::FRAC_PI_4 / params.corner_vertices.max(1) as f64,
        ),
    };
    let excess = arc_radius * (1.0 / half_step.cos() - 1.0);
    let edge = 2.0 * arc_radius * half_step.tan();
    2.0 * excess + 0.5 * edge
}

/// Appends the vertices, counter-clockwise, of a convex polygon that contains `obstacle`
/// inflated by `inflation`, with its edges tangent to the inflated outline.
///
/// Each arc of the inflated outline gets tangent lines at evenly spaced angles, plus one at the
/// bearing of every point of `attached` the polygon might contain: a start or goal closer to the
/// obstacle than the polygon reaches would otherwise sit in the sliver between arc and polygon,
/// where the tangency pruning does not hold and the path could only leave it one way.
fn inflated_polygon(
    obstacle: &Obstacle,
    inflation: f64,
    params: &ReferenceParams,
    attached: &[Point],
    out: &mut Vec<Point>,
) {
    let (sin, cos) = obstacle.pose.yaw.sin_cos();
    let to_map = |x: f64, y: f64| obstacle.pose.position + Vector::new(cos * x - sin * y, sin * x + cos * y);
    let attached_object: Vec<Vector> = attached
        .iter()
        .map(|point| {
            let offset = point - obstacle.pose.position;
            Vector::new(cos * offset.x + sin * offset.y, -sin * offset.x + cos * offset.y)
        })
        .collect();
    let mut tangent_angles = Vec::new();
    match obstacle.shape {
        Shape::Circle { radius } => {
            let count = params.circle_vertices.max(3);
            let step = std::f64::consts::TAU / count as f64;
            let arc_radius = radius + inflation;
            tangent_angles.extend((0..count).map(|i| step * i as f64));
            for offset in &attached_object {
                if offset.norm() <= arc_radius / (0.5 * step).cos() {
                    tangent_angles.push(offset.y.atan2(offset.x).rem_euclid(std::f64::consts::TAU));
                }
            }
            sort_and_merge(&mut tangent_angles);
            tangent_angles.push(tangent_angles[0] + std::f64::consts::TAU);
            push_arc_vertices(Vector::zeros(), arc_radius, &tangent_angles, |v| {
                out.push(to_map(v.x, v.y))
            });
        }
        Shape::Rect { length, width } => {
            let quarter = std::f64::consts::FRAC_PI_2;
            let per_corner = params.corner_vertices.max(1);
            let step = quarter / per_corner as f64;
            let (half_x, half_y) = (0.5 * length, 0.5 * width);
            // Corner i carries the arc from angle i·π/2 to (i+1)·π/2; its first and last tangents
            // are the flat sides, so consecutive corners join along a side.
            let corners = [
                Vector::new(half_x, half_y),
                Vector::new(-half_x, half_y),
                Vector::new(-half_x, -half_y),
                Vector::new(half_x, -half_y),
            ];
            for (i, corner) in corners.iter().enumerate() {
                let first = quarter * i as f64;
                tangent_angles.clear();
                tangent_angles.extend((0..=per_corner).map(|j| first + step * j as f64));
                for offset in attached_object.iter().map(|point| point - corner) {
                    let angle = offset.y.atan2(offset.x).rem_euclid(std::f64::consts::TAU);
                    if offset.norm() <= inflation / (0.5 * step).cos()
                        && angle > first
                        && angle < first + quarter
                    {
                        tangent_angles.push(angle);
                    }
                }
                sort_and_merge(&mut tangent_angles);
                push_arc_vertices(*corner, inflation, &tangent_angles, |v| {
                    out.push(to_map(v.x, v.y))
                });
            }
        }
    }
}

/// Sorts angles and drops any within a nanoradian of its predecessor (two tangents that close
/// meet too far out to be a useful vertex, and add nothing).
fn sort_and_merge(angles: &mut Vec<f64>) {
    angles.sort_by(f64::total_cmp);
    angles.dedup_by(|later, earlier| *later - *earlier < 1e-9);
}

/// The intersections of consecutive tangents, at the ascending `tangent_angles`, of the circle of
/// `arc_radius` around `centre`: halfway between them at `arc_radius / cos(half the gap)`.
fn push_arc_vertices(centre: Vector, arc_radius: f64, tangent_angles: &[f64], mut push: impl FnMut(Vector)) {
    for pair in tangent_angles.windows(2) {
        let (middle, half_gap) = (0.5 * (pair[0] + pair[1]), 0.5 * (pair[1] - pair[0]));
        let distance = arc_radius / half_gap.cos();
        push(centre + Vector::new(middle.cos(), middle.sin()) * distance);
    }
}

/// A* from node 0 (start) to node 1 (goal), testing visibility lazily.
fn a_star(world: &CollisionWorld, radius: f64, nodes: &[Node], filter: EdgeFilter) -> Option<ReferencePath> {
    const START: usize = 0;
    const GOAL: usize = 1;
    let goal = nodes[GOAL].position;
    let heuristic = |index: usize| (goal - nodes[index].position).norm();
    let mut cost = vec![f64::INFINITY; nodes.len()];
    let mut parent = vec![usize::MAX; nodes.len()];
    let mut settled = vec![false; nodes.len()];
    let mut open = BinaryHeap::new();
    cost[START] = 0.0;
    open.push(OpenEntry {
        estimate: heuristic(START),
        node: START,
    });
    while let Some(OpenEntry { node, .. }) = open.pop() {
        if settled[node] {
            continue;
        }
        settled[node] = true;
        if node == GOAL {
            let mut points = vec![goal];
            let mut current = GOAL;
            while current != START {
                current = parent[current];
                points.push(nodes[current].position);
            }
            points.reverse();
            return Some(ReferencePath {
                points,
                length: cost[GOAL],
            });
        }
        let from = &nodes[node];
        for (index, to) in nodes.iter().enumerate() {
            if settled[index] {
                continue;
            }
            let candidate = cost[node] + (to.position - from.position).norm();
            // Cheap filters first; the exact sweep test is the expensive part.
            // Edges at the start or the goal are never pruned: those two points need no tangency,
            // and the vertex end only needs it when the point lies outside the polygon, which the
            // attached tangents guarantee except within the clearance margin.
            let tangent = filter != EdgeFilter::Tangent
                || node <= GOAL
                || index <= GOAL
                || (from.is_tangent_towards(&to.position) && to.is_tangent_towards(&from.position));
            if candidate >= cost[index]
                || !tangent
                || !world.segment_free(&from.position, &to.position, radius)
            {
                continue;
            }
            cost[index] = candidate;
            parent[index] = node;
            open.push(OpenEntry {
                estimate: candidate + heuristic(index),
                node: index,
            });
        }
    }
    None
}

/// An entry of the A* open list, ordered so that the smallest estimate pops first (ties: the
/// lower node index, for determinism).
#[derive(Debug, Clone, Copy)]
struct OpenEntry {
    estimate: f64,
    node: usize,
}

impl PartialEq for OpenEntry {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}

impl Eq for OpenEntry {}

impl PartialOrd for OpenEntry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for OpenEntry {
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .estimate
            .total_cmp(&self.estimate)
            .then_with(|| other.node.cmp(&self.node))
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;
    use crate::geometry::{Aabb, ObstacleKey, Pose};

    const ROBOT_RADIUS: f64 = 0.2;

    fn room(width: f64, height: f64, obstacles: Vec<Obstacle>) -> CollisionWorld {
        CollisionWorld::new(
            Aabb {
                min: Point::new(0.0, 0.0),
                max: Point::new(width, height),
            },
            obstacles,
        )
    }

    fn rect(index: usize, x: f64, y: f64, yaw: f64, length: f64, width: f64) -> Obstacle {
        Obstacle::new(
            ObstacleKey::Object(index),
            Shape::Rect { length, width },
            Pose::new(x, y, yaw),
        )
    }

    fn circle(index: usize, x: f64, y: f64, radius: f64) -> Obstacle {
        Obstacle::new(
            ObstacleKey::Object(index),
            Shape::Circle { radius },
            Pose::new(x, y, 0.0),
        )
    }

    fn assert_path_valid(
        world: &CollisionWorld,
        path: &ReferencePath,
        start: Point,
        goal: Point,
        radius: f64,
    ) {
        assert_eq!(path.points.first(), Some(&start));
        assert_eq!(path.points.last(), Some(&goal));
        let mut length = 0.0;
        for pair in path.points.windows(2) {
            assert!(
                world.segment_free(&pair[0], &pair[1], radius),
                "segment {:?} – {:?} collides",
                pair[0],
                pair[1]
            );
            length += (pair[1] - pair[0]).norm();
        }
        assert!((length - path.length).abs() < 1e-9);
    }

    /// A 5 × 4 m room with tables, a rotated cabinet and people.
    fn furnished_room() -> CollisionWorld {
        room(
            5.0,
            4.0,
            vec![
                rect(0, 1.5, 2.0, 0.0, 0.8, 1.6),
                rect(1, 3.2, 1.2, 0.6, 1.0, 0.5),
                circle(2, 3.0, 3.0, 0.25),
                circle(3, 4.2, 2.4, 0.3),
                rect(4, 2.4, 0.4, 0.0, 0.6, 0.6),
            ],
        )
    }

    #[test]
    fn empty_room_path_is_the_straight_line() {
        let world = room(4.0, 3.0, Vec::new());
        let (start, goal) = (Point::new(0.5, 0.5), Point::new(3.5, 2.5));
        let path = shortest_path(&world, start, goal, ROBOT_RADIUS).unwrap();
        assert_eq!(path.points, vec![start, goal]);
        assert_eq!(path.length, (goal - start).norm());
    }

    #[test]
    fn single_box_path_matches_tangent_construction() {
        // A 1 m square centred at (2, 2); start and goal symmetric on either side. The shortest
        // path runs tangent to the rounded corner at (1.5, 2.5), along the inflated top side and
        // around the corner at (2.5, 2.5) down to the goal (or the mirror image below).
        let world = room(4.0, 4.0, vec![rect(0, 2.0, 2.0, 0.0, 1.0, 1.0)]);
        let (start, goal) = (Point::new(0.5, 2.0), Point::new(3.5, 2.0));
        let corner = Point::new(1.5, 2.5);
        let to_start = start - corner;
        let distance = to_start.norm();
        let tangent_length = (distance * distance - ROBOT_RADIUS * ROBOT_RADIUS).sqrt();
        // Angle of the tangent point seen from the corner, then the arc from it up to the top.
        let tangent_angle =
            to_start.y.atan2(to_start.x).rem_euclid(std::f64::consts::TAU) - (ROBOT_RADIUS / distance).acos();
        let arc = tangent_angle - std::f64::consts::FRAC_PI_2;
        let expected = 2.0 * (tangent_length + ROBOT_RADIUS * arc) + 1.0;

        let path = shortest_path(&world, start, goal, ROBOT_RADIUS).unwrap();
        assert_path_valid(&world, &path, start, goal, ROBOT_RADIUS);
        assert!(path.length >= expected - 1e-9, "{} < {expected}", path.length);
        assert!(path.length - expected < 0.01, "{} vs {expected}", path.length);
    }

    #[test]
    fn wall_across_the_room_gives_none() {
        let world = room(4.0, 3.0, vec![rect(0, 2.0, 1.5, 0.0, 0.1, 3.0)]);
        assert_eq!(
            shortest_path(&world, Point::new(0.5, 1.5), Point::new(3.5, 1.5), ROBOT_RADIUS),
            None
        );
    }

    #[test]
    fn gap_narrower_than_robot_gives_none() {
        // A wall leaving a 0.3 m gap to the border: too narrow for a 0.4 m wide robot.
        let world = room(4.0, 3.0, vec![rect(0, 2.0, 1.35, 0.0, 0.1, 2.7)]);
        assert_eq!(
            shortest_path(&world, Point::new(0.5, 1.5), Point::new(3.5, 1.5), ROBOT_RADIUS),
            None
        );
        let narrow_robot = 0.14;
        assert!(shortest_path(&world, Point::new(0.5, 1.5), Point::new(3.5, 1.5), narrow_robot).is_some());
    }

    #[test]
    fn start_or_goal_in_collision_gives_none() {
        let world = furnished_room();
        let free = Point::new(0.4, 0.4);
        let inside_table = Point::new(1.5, 2.0);
        let touching_border = Point::new(0.1, 2.0);
        assert_eq!(shortest_path(&world, inside_table, free, ROBOT_RADIUS), None);
        assert_eq!(shortest_path(&world, free, inside_table, ROBOT_RADIUS), None);
        assert_eq!(shortest_path(&world, free, touching_border, ROBOT_RADIUS), None);
    }

    #[test]
    fn degenerate_input_gives_none() {
        let world = furnished_room();
        let (start, goal) = (Point::new(0.4, 0.4), Point::new(4.5, 3.5));
        assert_eq!(shortest_path(&world, start, goal, 0.0), None);
        assert_eq!(shortest_path(&world, start, goal, f64::NAN), None);
        assert_eq!(
            shortest_path(&world, Point::new(f64::NAN, 1.0), goal, ROBOT_RADIUS),
            None
        );
    }

    #[test]
    fn furnished_room_path_segments_are_free() {
        let world = furnished_room();
        let (start, goal) = (Point::new(0.4, 0.4), Point::new(4.5, 3.5));
        let path = shortest_path(&world, start, goal, ROBOT_RADIUS).unwrap();
        assert!(path.points.len() > 2, "the direct line is blocked");
        assert_path_valid(&world, &path, start, goal, ROBOT_RADIUS);
    }

    #[test]
    fn margin_reference_keeps_the_margin_where_it_connects() {
        let world = furnished_room();
        let (start, goal) = (Point::new(0.4, 0.4), Point::new(4.5, 3.5));
        let margin = 0.03;
        let (path, kept) = shortest_path_keeping(&world, start, goal, ROBOT_RADIUS, margin).unwrap();
        assert_eq!(kept, KeptClearance::Margin);
        assert_path_valid(&world, &path, start, goal, ROBOT_RADIUS + margin);
        let tight = shortest_path(&world, start, goal, ROBOT_RADIUS).unwrap();
        assert!(path.length >= tight.length - 1e-9);
    }

    #[test]
    fn margin_reference_falls_back_to_the_radius_in_a_tight_gap() {
        // A 0.42 m gap to the border: the 0.4 m robot fits, not with 3 cm on either side.
        let world = room(4.0, 3.0, vec![rect(0, 2.0, 1.29, 0.0, 0.1, 2.58)]);
        let (start, goal) = (Point::new(0.5, 1.5), Point::new(3.5, 1.5));
        let (path, kept) = shortest_path_keeping(&world, start, goal, ROBOT_RADIUS, 0.03).unwrap();
        assert_eq!(kept, KeptClearance::RouteTooNarrow);
        assert_eq!(Some(path), shortest_path(&world, start, goal, ROBOT_RADIUS));
        // A start within the margin of the border falls back too.
        let open = room(4.0, 3.0, Vec::new());
        let near_border = Point::new(0.21, 1.5);
        let (_, kept) = shortest_path_keeping(&open, near_border, goal, ROBOT_RADIUS, 0.03).unwrap();
        assert_eq!(kept, KeptClearance::EndWithinMargin);
        assert_eq!(
            shortest_path_keeping(&open, near_border, goal, ROBOT_RADIUS, f64::NAN)
                .unwrap()
                .1,
            KeptClearance::RouteTooNarrow
        );
    }

    #[test]
    fn margin_reference_falls_back_rather_than_detour_round_a_tight_gap() {
        // A wall with a 0.42 m gap at the bottom and a wide one at the top: with the margin only
        // the top gap is open, a detour of about 2 m.
        let world = room(4.0, 4.0, vec![rect(0, 2.0, 1.71, 0.0, 0.1, 2.58)]);
        let (start, goal) = (Point::new(1.0, 0.5), Point::new(3.0, 0.5));
        let wide = shortest_path(&world, start, goal, ROBOT_RADIUS + 0.03).unwrap();
        let tight = shortest_path(&world, start, goal, ROBOT_RADIUS).unwrap();
        assert!(
            wide.length > tight.length + 1.0,
            "{} vs {}",
            wide.length,
            tight.length
        );
        let (path, kept) = shortest_path_keeping(&world, start, goal, ROBOT_RADIUS, 0.03).unwrap();
        assert_eq!((path, kept), (tight, KeptClearance::RouteTooNarrow));
    }

    #[test]
    fn finer_resolution_agrees_within_a_centimetre() {
        let world = furnished_room();
        let finer = ReferenceParams {
            corner_vertices: 4 * ReferenceParams::default().corner_vertices,
            circle_vertices: 4 * ReferenceParams::default().circle_vertices,
        };
        for (start, goal) in [
            (Point::new(0.4, 0.4), Point::new(4.5, 3.5)),
            (Point::new(0.4, 3.6), Point::new(4.6, 0.4)),
            (Point::new(2.5, 2.0), Point::new(0.4, 2.0)),
        ] {
            let coarse = shortest_path(&world, start, goal, ROBOT_RADIUS).unwrap();
            let fine = shortest_path_with(&world, start, goal, ROBOT_RADIUS, &finer).unwrap();
            assert_path_valid(&world, &fine, start, goal, ROBOT_RADIUS);
            assert!(
                (coarse.length - fine.length).abs() < 0.01,
                "{} vs {}",
                coarse.length,
                fine.length
            );
        }
    }

    #[test]
    fn goal_between_disc_and_its_polygon_is_reached_along_the_arc() {
        // Robot radius 0.3 m around a 0.2 m disc: the inflated circle has radius 0.5 m. The goal is
        // 0.1 mm outside it at a quarter step past a tangent of the default 48-gon, inside the
        // polygon. It can only be reached along the arc from the start's side; without a tangent
        // at its bearing, the segments from the polygon vertices on that side cut the disc and
        // the path would go round the long way.
        let robot_radius = 0.3;
        let centre = Point::new(2.5, 2.0);
        let world = room(5.0, 4.0, vec![circle(0, centre.x, centre.y, 0.2)]);
        let inflated = 0.5;
        let (start_bearing, start_distance) = (200f64.to_radians(), 1.5);
        let (goal_bearing, goal_distance) = (0.25 * std::f64::consts::TAU / 48.0, inflated + 1e-4);
        let start = centre + Vector::new(start_bearing.cos(), start_bearing.sin()) * start_distance;
        let goal = centre + Vector::new(goal_bearing.cos(), goal_bearing.sin()) * goal_distance;
        // Tangent from the start, the arc counter-clockwise below the disc, tangent to the goal.
        let tangent = |distance: f64| (distance * distance - inflated * inflated).sqrt();
        let arc = (goal_bearing + std::f64::consts::TAU - start_bearing)
            - (inflated / start_distance).acos()
            - (inflated / goal_distance).acos();
        let expected = tangent(start_distance) + inflated * arc + tangent(goal_distance);

        let path = shortest_path(&world, start, goal, robot_radius).unwrap();
        assert_path_valid(&world, &path, start, goal, robot_radius);
        assert!(path.length >= expected - 1e-9, "{} < {expected}", path.length);
        assert!(path.length - expected < 0.005, "{} vs {expected}", path.length);
    }

    #[test]
    fn start_equal_to_goal_is_a_single_point() {
        let world = furnished_room();
        let point = Point::new(0.4, 0.4);
        let path = shortest_path(&world, point, point, ROBOT_RADIUS).unwrap();
        assert_eq!(path.points, vec![point]);
        assert_eq!(path.length, 0.0);
    }

    fn random_box() -> impl Strategy<Value = (f64, f64, f64, f64, f64)> {
        (0.5..4.5f64, 0.5..3.5f64, -3.2..3.2f64, 0.1..1.5f64, 0.1..1.0f64)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(128))]

        #[test]
        fn random_boxes_path_is_free_and_no_shorter_than_straight_line(
            boxes in proptest::collection::vec(random_box(), 0..8),
            start in (0.2..4.8f64, 0.2..3.8f64),
            goal in (0.2..4.8f64, 0.2..3.8f64),
        ) {
            let obstacles = boxes
                .iter()
                .enumerate()
                .map(|(i, &(x, y, yaw, length, width))| rect(i, x, y, yaw, length, width))
                .collect();
            let world = room(5.0, 4.0, obstacles);
            let (start, goal) = (Point::new(start.0, start.1), Point::new(goal.0, goal.1));
            let path = shortest_path(&world, start, goal, ROBOT_RADIUS);
            let endpoints_free = world.point_free(&start, ROBOT_RADIUS) && world.point_free(&goal, ROBOT_RADIUS);
            if !endpoints_free {
                prop_assert!(path.is_none());
            }
            if let Some(path) = path {
                prop_assert!(path.length >= (goal - start).norm() - 1e-9);
                prop_assert_eq!(path.points.first(), Some(&start));
                prop_assert_eq!(path.points.last(), Some(&goal));
                for pair in path.points.windows(2) {
                    prop_assert!(world.segment_free(&pair[0], &pair[1], ROBOT_RADIUS));
                }
            }
        }

        /// The reduced visibility graph is exact for the polygonal domain (the shrunk map minus
        /// the polygon interiors): whenever the unpruned search's path stays in that domain, the
        /// pruned search finds the same length. A path that squeezes through a gap the polygons
        /// close may be shorter than the pruned one; the pruned one is never shorter.
        #[test]
        fn tangent_pruning_is_exact_in_the_polygonal_domain(
            boxes in proptest::collection::vec(random_box(), 1..6),
            discs in proptest::collection::vec((0.5..4.5f64, 0.5..3.5f64, 0.05..0.5f64), 0..3),
            start in (0.2..4.8f64, 0.2..3.8f64),
            goal in (0.2..4.8f64, 0.2..3.8f64),
        ) {
            let world = mixed_world(&boxes, &discs);
            let (start, goal) = (Point::new(start.0, start.1), Point::new(goal.0, goal.1));
            prop_assume!(world.point_free(&start, ROBOT_RADIUS) && world.point_free(&goal, ROBOT_RADIUS));
            check_pruning_exact(&world, start, goal)?;
        }

        /// As above with the start and the goal just outside an inflated obstacle, where they
        /// fall between the outline and its polygon unless the polygon gets a tangent there.
        #[test]
        fn tangent_pruning_is_exact_next_to_obstacles(
            boxes in proptest::collection::vec(random_box(), 1..6),
            discs in proptest::collection::vec((0.5..4.5f64, 0.5..3.5f64, 0.05..0.5f64), 1..3),
            start_bearing in -3.2..3.2f64,
            goal_bearing in -3.2..3.2f64,
            start_gap in 0.0..0.005f64,
            goal_gap in 0.0..0.005f64,
        ) {
            let world = mixed_world(&boxes, &discs);
            let last = world.obstacles.len() - 1;
            let start = point_near(&world.obstacles[0], start_bearing, ROBOT_RADIUS + start_gap);
            let goal = point_near(&world.obstacles[last], goal_bearing, ROBOT_RADIUS + goal_gap);
            prop_assume!(world.point_free(&start, ROBOT_RADIUS) && world.point_free(&goal, ROBOT_RADIUS));
            check_pruning_exact(&world, start, goal)?;
        }
    }

    /// Boxes `(x, y, yaw, length, width)` and discs `(x, y, radius)` in a 5 × 4 m room.
    fn mixed_world(boxes: &[(f64, f64, f64, f64, f64)], discs: &[(f64, f64, f64)]) -> CollisionWorld {
        let mut obstacles: Vec<Obstacle> = boxes
            .iter()
            .enumerate()
            .map(|(i, &(x, y, yaw, length, width))| rect(i, x, y, yaw, length, width))
            .collect();
        obstacles.extend(
            discs
                .iter()
                .enumerate()
                .map(|(i, &(x, y, r))| circle(100 + i, x, y, r)),
        );
        room(5.0, 4.0, obstacles)
    }

    /// The point at `distance` from `obstacle` on the ray from its centre at `bearing`.
    fn point_near(obstacle: &Obstacle, bearing: f64, distance: f64) -> Point {
        let direction = Vector::new(bearing.cos(), bearing.sin());
        let (mut inside, mut outside) = (0.0, obstacle.shape.circumradius() + distance + 1.0);
        for _ in 0..100 {
            let middle = 0.5 * (inside + outside);
            if obstacle.distance_to_point(&(obstacle.pose.position + direction * middle)) < distance {
                inside = middle;
            } else {
                outside = middle;
            }
        }
        obstacle.pose.position + direction * outside
    }

    /// The pruned search against the unpruned one on coarse polygons (which make gaps the
    /// polygons close, and so the inexact case, common).
    fn check_pruning_exact(world: &CollisionWorld, start: Point, goal: Point) -> Result<(), TestCaseError> {
        let coarse = ReferenceParams {
            corner_vertices: 3,
            circle_vertices: 16,
        };
        let nodes = candidate_nodes(world, start, goal, ROBOT_RADIUS, &coarse);
        let pruned = a_star(world, ROBOT_RADIUS, &nodes, EdgeFilter::Tangent);
        let Some(full) = a_star(world, ROBOT_RADIUS, &nodes, EdgeFilter::All) else {
            prop_assert!(pruned.is_none());
            return Ok(());
        };
        let polygons = polygons_of(world, start, goal, ROBOT_RADIUS, &coarse);
        for point in [start, goal] {
            prop_assert!(
                polygons
                    .iter()
                    .all(|polygon| !enters_interior(point, point, polygon)),
                "{:?} lies inside a polygon",
                point
            );
        }
        let in_domain = full.points.windows(2).all(|pair| {
            polygons
                .iter()
                .all(|polygon| !enters_interior(pair[0], pair[1], polygon))
        });
        match pruned {
            Some(pruned) if in_domain => {
                prop_assert!(
                    (pruned.length - full.length).abs() < 1e-6,
                    "{} vs {}",
                    pruned.length,
                    full.length
                )
            }
            Some(pruned) => prop_assert!(pruned.length >= full.length - 1e-9),
            None => prop_assert!(!in_domain, "the pruned search lost a path in the domain"),
        }
        Ok(())
    }

    fn polygons_of(
        world: &CollisionWorld,
        start: Point,
        goal: Point,
        radius: f64,
        params: &ReferenceParams,
    ) -> Vec<Vec<Point>> {
        world
            .obstacles
            .iter()
            .map(|obstacle| {
                let mut polygon = Vec::new();
                inflated_polygon(
                    obstacle,
                    radius + CLEARANCE_MARGIN,
                    params,
                    &[start, goal],
                    &mut polygon,
                );
                polygon
            })
            .collect()
    }

    /// True when the segment `from`–`to` (or the point, when they are equal) passes deeper than
    /// 0.1 µm into the interior of the counter-clockwise convex `polygon` (clipping the segment
    /// against each edge's half-plane).
    fn enters_interior(from: Point, to: Point, polygon: &[Point]) -> bool {
        const DEPTH: f64 = 1e-7;
        let (mut enter, mut leave) = (0.0f64, 1.0f64);
        for (i, corner) in polygon.iter().enumerate() {
            let edge = polygon[(i + 1) % polygon.len()] - corner;
            if edge.norm() < 1e-12 {
                continue;
            }
            let inward = Vector::new(-edge.y, edge.x).normalize();
            let (depth_at_from, rate) = (inward.dot(&(from - corner)) - DEPTH, inward.dot(&(to - from)));
            if rate == 0.0 {
                if depth_at_from <= 0.0 {
                    return false;
                }
            } else if rate > 0.0 {
                enter = enter.max(-depth_at_from / rate);
            } else {
                leave = leave.min(-depth_at_from / rate);
            }
        }
        enter < leave
    }
}
