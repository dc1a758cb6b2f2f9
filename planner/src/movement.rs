//! The movement graph (§2.3.2): places the robot can be and straight moves between them, taken
//! from a generalized Voronoi diagram of the obstacles.
//!
//! Construction:
//! 1. every obstacle outline (and the map border) is sampled as points no further apart than
//!    [`MovementParams::sample_spacing`], each point tagged with its obstacle; an occupancy
//!    grid gives its boundary cells instead, without those that cannot be the nearest site of
//!    a place the robot fits ([`OccupancyGrid::boundary_points`]), each shifted by a fixed
//!    fraction of a micrometre so that lattice points are never co-circular;
//! 2. the Delaunay triangulation of the samples (spade) gives the Voronoi diagram as its dual; a
//!    Voronoi edge is kept when its dual Delaunay edge joins samples of two *different* obstacles,
//!    which leaves the generalized Voronoi diagram: the curves equidistant from two obstacles;
//! 3. Voronoi vertices (circumcentres) where the robot disc does not fit, and edges it cannot
//!    sweep, are removed (exact parry2d-f64 clearance against the obstacle shapes, not the
//!    samples);
//! 4. chains of degree-2 nodes are merged greedily while the merged straight edge keeps the
//!    clearance margin, or, where it cannot, replaces only nodes within 5 mm of it;
//! 5. Delaunay edges between the remaining nodes are added as shortcuts where they keep the
//!    clearance margin, and, where they are merely collision-free, only to join parts of the
//!    graph that would otherwise stay apart or be joined by a long detour only.
//!
//! **Passage clearance** ([`MovementParams::passage_clearance`], default [`PASSAGE_CLEARANCE`]):
//! the graph is built for a disc of `radius + passage_clearance`, so a passage is in it only if
//! it is at least `2 · (radius + passage_clearance)` wide: the narrowest gap the follower drives
//! through reliably (DESIGN.md §7, "plan only what the follower can drive"). The runtime derives
//! the follower's and the safety stop's parameters from the same constant.
//!
//! **Clearance margin** ([`MovementParams::clearance_margin`]): the diagram itself needs only
//! the passage clearance, so every passage the robot drives through stays in the graph, and in
//! a passage narrower than the robot plus twice the margin the diagram's edge is its centre
//! line, the most clearance there is. Everything that pulls paths towards obstacles (tangent
//! nodes, merged chains, shortcuts, and the string pulling of a plan) keeps `radius + margin`
//! (at least the passage clearance) where the space allows it. So the margin changes where paths
//! run and how long they are, never which places are reachable.
//!
//! Edge cost is Euclidean length. The result depends only on the input order of obstacles and
//! spade's deterministic triangulation: same input, same graph.

use std::collections::{BTreeSet, HashMap};

use petgraph::graph::{NodeIndex, UnGraph};
use petgraph::visit::EdgeRef as _;
use spade::{DelaunayTriangulation, HasPosition, Triangulation};

use crate::geometry::{sample_segment, CollisionWorld, ObstacleKey, Point, Shape, Vector};
use crate::occupancy::OccupancyGrid;

/// Side clearance beyond the robot radius that a passage must give for the movement graph to
/// lead through it, metres: a passage is planned only if it is at least
/// `2 · (radius + PASSAGE_CLEARANCE)` wide (0.478 m for a 0.22 m robot).
///
/// The value is what the runtime's executor drives reliably, measured in the closed-loop rig
/// (`cargo run --release -p runtime --example passage_report`, BENCHMARKS.md "Controllers:
/// narrow passages"): a door in a wall and a gap between two cabinets, approached straight and
/// at 30° and 60°, without noise and with the demo's laser noise (σ = 1 cm) over five seeds,
/// planned with this clearance, were driven in every run from `2 · (r + c) + 1 mm` to 0.60 m
/// with c = 0.019 and 0.020 m; with 0.015 m the 0.471 m and 0.491 m passages stopped the robot
/// (range noise on sides 1.5 cm away, and paths that may run 1.5 cm from one side). 0.019
/// rather than 0.020 m keeps exp3's aisles, exactly 2 cm per side for its 0.44 m robots,
/// plannable beyond rounding. The executor's follower takes its passage parameters from this
/// value too (`runtime::onboard::executor::ExecutorParams::for_robot`). It is below the
/// default clearance margin, so the string pulling of a plan, which keeps the margin, keeps it
/// too.
pub const PASSAGE_CLEARANCE: f64 = 0.019;

/// Parameters of the movement graph construction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MovementParams {
    /// Side clearance beyond the robot radius a passage must give, metres: the graph is built
    /// for a disc of `radius + passage_clearance` (see [`PASSAGE_CLEARANCE`], the default).
    /// Negative values count as 0.
    pub passage_clearance: f64,
    /// Largest distance between two outline samples, metres. Smaller is closer to the exact
    /// generalized Voronoi diagram and slower.
    pub sample_spacing: f64,
    /// Voronoi vertices closer than this are one node, metres (regular sampling produces many
    /// co-circular samples and so zero-length Voronoi edges).
    pub merge_distance: f64,
    /// Extra clearance of tangent nodes beyond the robot radius, metres (at least the passage
    /// clearance); `None` leaves them out.
    ///
    /// The generalized Voronoi diagram keeps the largest clearance, so its paths bend far from
    /// the obstacles they pass. Tangent nodes stand just outside each obstacle inflated by the
    /// robot radius (rectangle corners offset diagonally; eight around a circle, on the octagon
    /// that contains the inflated circle), where a shortest path bends; the Delaunay shortcuts
    /// of step 5 join them to the diagram.
    pub tangent_margin: Option<f64>,
    /// Clearance the paths keep beyond the robot radius where the space allows it, metres (see
    /// the [module documentation](self)); 0 gives paths that may touch the robot's inflated
    /// obstacles. The default, 0.03 m, is what the cafés' aisles and the lazy WDAG search
    /// afford: every detour the margin adds leaves more world states with a bound below the
    /// optimum. On 16 generated chairs the lazy search builds 162 layers without a margin and
    /// 190 with 0.03 m; with 0.10 m (the follower's soft margin) 12 chairs already took 232
    /// instead of 46 (BENCHMARKS.md, "WDAG: eager versus lazy").
    pub clearance_margin: f64,
    /// Occupied components of an occupancy grid up to this area, square metres, are speckle:
    /// obstacles for every clearance query, but no sites of the Voronoi diagram, with tangent
    /// nodes around them instead (see [`crate::occupancy`]). The default, 0.03 m² (12 cells at
    /// 5 cm), takes the depot map's SLAM noise, 104 components of 1–12 cells, and keeps its
    /// smallest pillar, 36 cells; 0 makes every component a site (BENCHMARKS.md, "Occupancy
    /// grids").
    pub speckle_max_area: f64,
}

impl Default for MovementParams {
    fn default() -> Self {
        Self {
            passage_clearance: PASSAGE_CLEARANCE,
            sample_spacing: 0.05,
            merge_distance: 0.005,
            tangent_margin: Some(0.02),
            clearance_margin: 0.03,
            speckle_max_area: 0.03,
        }
    }
}

/// An undirected edge between two nodes, with its cost (length, metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Edge {
    /// Lower node index.
    pub from: usize,
    /// Higher node index.
    pub to: usize,
    /// Length, metres.
    pub cost: f64,
}

/// Places and collision-free straight moves between them for a disc robot.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MovementGraph {
    /// Node positions in the map frame.
    pub nodes: Vec<Point>,
    /// Undirected edges, each once, sorted by `(from, to)`.
    pub edges: Vec<Edge>,
}

/// Errors of [`MovementGraph::build`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum MovementBuildError {
    /// A sample was not a finite point (the world has a non-finite number).
    #[error("an obstacle outline has a non-finite coordinate")]
    NonFiniteSample,
    /// The sample spacing is not a positive number.
    #[error("the sample spacing must be positive")]
    InvalidSpacing,
}

#[derive(Debug, Clone, Copy)]
struct Sample {
    position: spade::Point2<f64>,
    owner: ObstacleKey,
}

impl HasPosition for Sample {
    type Scalar = f64;
    fn position(&self) -> spade::Point2<f64> {
        self.position
    }
}

#[derive(Debug, Clone, Copy)]
struct NodeSite {
    position: spade::Point2<f64>,
}

impl HasPosition for NodeSite {
    type Scalar = f64;
    fn position(&self) -> spade::Point2<f64> {
        self.position
    }
}

/// Converts to spade's point type (the crate's one other boundary besides parry).
pub(crate) fn to_spade(point: &Point) -> spade::Point2<f64> {
    spade::Point2::new(point.x, point.y)
}

/// Delaunay neighbour pairs `(i, j)`, `i < j`, of the given points (indices into `points`).
/// Points closer than a micrometre to an earlier one are merged into it by spade, so their
/// index never appears.
pub(crate) fn delaunay_pairs(points: &[Point]) -> Vec<(usize, usize)> {
    let mut triangulation: DelaunayTriangulation<NodeSite> = DelaunayTriangulation::new();
    let mut vertex_to_point = Vec::with_capacity(points.len());
    for (index, point) in points.iter().enumerate() {
        if !(point.x.is_finite() && point.y.is_finite()) {
            continue;
        }
        if let Ok(handle) = triangulation.insert(NodeSite {
            position: to_spade(point),
        }) {
            if handle.index() == vertex_to_point.len() {
                vertex_to_point.push(index);
            }
        }
    }
    let mut pairs: Vec<(usize, usize)> = triangulation
        .undirected_edges()
        .map(|edge| {
            let [a, b] = edge.vertices();
            let (a, b) = (vertex_to_point[a.fix().index()], vertex_to_point[b.fix().index()]);
            (a.min(b), a.max(b))
        })
        .collect();
    pairs.sort_unstable();
    pairs.dedup();
    pairs
}

#[derive(Debug, Clone, Copy)]
struct IndexedSite {
    position: spade::Point2<f64>,
    index: usize,
}

impl HasPosition for IndexedSite {
    type Scalar = f64;
    fn position(&self) -> spade::Point2<f64> {
        self.position
    }
}

/// A Delaunay triangulation of a layer's nodes that answers "which nodes neighbour this point",
/// built once and extended or cloned rather than rebuilt for every new node.
#[derive(Debug, Clone)]
pub(crate) struct NodeTriangulation {
    triangulation: DelaunayTriangulation<IndexedSite>,
}

impl NodeTriangulation {
    /// The triangulation of `points`, vertex data = index into `points`. A point equal to an
    /// earlier one is left out (the earlier one answers for both).
    pub(crate) fn new(points: &[Point]) -> Self {
        let mut triangulation = Self {
            triangulation: DelaunayTriangulation::new(),
        };
        for (index, point) in points.iter().enumerate() {
            triangulation.insert(point, index);
        }
        triangulation
    }

    /// Adds a point with its index unless a vertex already stands there or it is not finite.
    pub(crate) fn insert(&mut self, point: &Point, index: usize) {
        if !(point.x.is_finite() && point.y.is_finite()) {
            return;
        }
        let position = to_spade(point);
        if self.triangulation.locate_vertex(position).is_none() {
            let _ = self.triangulation.insert(IndexedSite { position, index });
        }
    }

    /// Indices of the Delaunay neighbours of the vertex at `point`, ascending.
    pub(crate) fn neighbours_at(&self, point: &Point) -> Vec<usize> {
        if !(point.x.is_finite() && point.y.is_finite()) {
            return Vec::new();
        }
        let Some(vertex) = self.triangulation.locate_vertex(to_spade(point)) else {
            return Vec::new();
        };
        let mut neighbours: Vec<usize> = vertex.out_edges().map(|edge| edge.to().data().index).collect();
        neighbours.sort_unstable();
        neighbours.dedup();
        neighbours
    }

    /// The Delaunay neighbours `point` would have if it were inserted; the triangulation is left
    /// as it was.
    pub(crate) fn neighbours_if_inserted(&mut self, point: &Point) -> Vec<usize> {
        if !(point.x.is_finite() && point.y.is_finite()) {
            return Vec::new();
        }
        let position = to_spade(point);
        if self.triangulation.locate_vertex(position).is_some() {
            return self.neighbours_at(point);
        }
        let _ = self.triangulation.insert(IndexedSite {
            position,
            index: usize::MAX,
        });
        let neighbours = self.neighbours_at(point);
        let _ = self.triangulation.locate_and_remove(position);
        neighbours
    }
}

impl MovementGraph {
    /// Builds the movement graph of `world` for a disc robot of `radius`: every node and edge
    /// keeps `radius + params.passage_clearance` from every obstacle.
    ///
    /// ```
    /// use planner::geometry::{Aabb, CollisionWorld, Point};
    /// use planner::movement::{MovementGraph, MovementParams};
    /// let room = CollisionWorld::new(
    ///     Aabb { min: Point::new(0.0, 0.0), max: Point::new(3.0, 2.0) },
    ///     Vec::new(),
    /// );
    /// let graph = MovementGraph::build(&room, 0.2, &MovementParams::default()).unwrap();
    /// assert!(!graph.nodes.is_empty());
    /// ```
    pub fn build(
        world: &CollisionWorld,
        radius: f64,
        params: &MovementParams,
    ) -> Result<Self, MovementBuildError> {
        if params.sample_spacing.is_nan() || params.sample_spacing <= 0.0 {
            return Err(MovementBuildError::InvalidSpacing);
        }
        // The graph is the one of a disc `passage_clearance` larger than the robot; the margin
        // still shapes paths to `radius + clearance_margin` where that is more.
        let passage = params.passage_clearance.max(0.0);
        let radius = radius + passage;
        let samples = sample_world(world, radius, params);
        if samples
            .iter()
            .any(|s| !(s.position.x.is_finite() && s.position.y.is_finite()))
        {
            return Err(MovementBuildError::NonFiniteSample);
        }
        let clearance = (params.clearance_margin - passage).max(0.0);
        let (nodes, edges) = voronoi_skeleton(world, radius, params, samples);
        let (mut nodes, mut edges) = merge_chains(world, radius, clearance, &nodes, &edges);
        if let Some(margin) = params.tangent_margin {
            // Offsets from the robot radius as before, but never inside the larger disc.
            let margin = (margin.max(0.0) - passage).max(0.0);
            add_tangent_nodes(world, radius, margin, clearance, &mut nodes);
            add_speckle_tangent_nodes(world, radius, margin, clearance, params, &mut nodes);
        }
        add_shortcuts(world, radius, clearance, &nodes, &mut edges);
        let mut graph = MovementGraph {
            edges: edges
                .into_iter()
                .map(|(from, to)| Edge {
                    from,
                    to,
                    cost: (nodes[to] - nodes[from]).norm(),
                })
                .collect(),
            nodes,
        };
        graph.edges.sort_by_key(|e| (e.from, e.to));
        Ok(graph)
    }

    /// Neighbour lists, `(neighbour, cost)` per node, in edge order.
    pub fn adjacency(&self) -> Vec<Vec<(usize, f64)>> {
        let mut adjacency = vec![Vec::new(); self.nodes.len()];
        for edge in &self.edges {
            adjacency[edge.from].push((edge.to, edge.cost));
            adjacency[edge.to].push((edge.from, edge.cost));
        }
        adjacency
    }
}

/// Occupied components of at most this many cells are speckle (see
/// [`MovementParams::speckle_max_area`]).
pub fn speckle_max_cells(grid: &OccupancyGrid, params: &MovementParams) -> usize {
    let cell_area = grid.resolution() * grid.resolution();
    (params.speckle_max_area.max(0.0) / cell_area + 1e-9).floor() as usize
}

/// Step 1 (the outline samples, tagged with their obstacle) for a disc of `radius`.
fn sample_world(world: &CollisionWorld, radius: f64, params: &MovementParams) -> Vec<Sample> {
    let spacing = params.sample_spacing;
    let mut points = Vec::new();
    let mut samples = Vec::new();
    let corners = world.map.corners();
    // A grid's boundary samples mark its edge where free cells reach it; the map rectangle is
    // then only its bounding box, whose border would add samples beside the grid's own.
    let border = if world.grid.is_some() {
        &[][..]
    } else {
        &corners[..]
    };
    for (side, from) in border.iter().enumerate() {
        sample_segment(*from, corners[(side + 1) % 4], spacing, false, &mut points);
        samples.extend(points.drain(..).map(|p| Sample {
            position: to_spade(&p),
            owner: ObstacleKey::BorderSide(side as u8),
        }));
    }
    for obstacle in &world.obstacles {
        obstacle
            .shape
            .sample_outline(&obstacle.pose, spacing, &mut points);
        samples.extend(points.drain(..).map(|p| Sample {
            position: to_spade(&p),
            owner: obstacle.key,
        }));
    }
    if let Some(grid) = &world.grid {
        // The centres of the boundary cells, one cell apart: the grid's own sampling, without
        // the sites of free space where the disc fits nowhere (they cannot change the diagram
        // where it does: `OccupancyGrid::boundary_points`).
        let boundary = grid.boundary_points(speckle_max_cells(grid, params), radius);
        let jitter = LATTICE_JITTER * grid.resolution();
        samples.extend(boundary.iter().map(|p| {
            let (dx, dy) = lattice_jitter(p);
            Sample {
                position: spade::Point2::new(p.x + jitter * dx, p.y + jitter * dy),
                owner: ObstacleKey::Grid,
            }
        }));
    }
    samples
}

/// Largest shift of a grid boundary sample off its cell centre, in cells (±5·10⁻⁶: 0.25 µm at
/// 5 cm cells).
///
/// Cell centres lie on a lattice, so nearly every four neighbouring samples are exactly
/// co-circular. Spade's in-circle predicate (Shewchuk's adaptive one, from the `robust` crate)
/// answers such a tie only after its exact-arithmetic stages: on the depot map that was about
/// 40 % of the movement graph's instructions (callgrind). A fixed pseudo-random shift far
/// below every length the graph cares about (the 5 mm node merge distance, the 1.6 mm sweep
/// accuracy) breaks the ties, so the fast floating-point stage decides. Only the diagram's
/// sites move: every node and edge is still checked against the grid's own clearance, so the
/// shift cannot put the robot nearer an obstacle.
const LATTICE_JITTER: f64 = 5e-6;

/// The shift of the boundary sample at `point`, each coordinate in −1..1 (splitmix64 of the
/// point's coordinates): the same for every build, and a site keeps its shift whichever other
/// sites are left out.
fn lattice_jitter(point: &Point) -> (f64, f64) {
    let mut state = point.x.to_bits() ^ point.y.to_bits().rotate_left(32);
    let mut next = || {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        // The upper 53 bits as a fraction in 0..1, mapped to −1..1.
        (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    (next(), next())
}

/// Steps 2–3: the generalized Voronoi diagram, restricted to where the robot fits.
fn voronoi_skeleton(
    world: &CollisionWorld,
    radius: f64,
    params: &MovementParams,
    samples: Vec<Sample>,
) -> (Vec<Point>, BTreeSet<(usize, usize)>) {
    // Canonical input order: the diagram, and so the plan, must not depend on the order of the
    // objects in the scenario (ties among co-circular samples are otherwise broken by it).
    let mut samples = samples;
    samples.sort_by(|a, b| {
        a.position
            .x
            .total_cmp(&b.position.x)
            .then(a.position.y.total_cmp(&b.position.y))
            .then(a.owner.cmp(&b.owner))
    });
    // Bulk loading only fails on non-finite input, which `build` has ruled out.
    let triangulation: DelaunayTriangulation<Sample> =
        DelaunayTriangulation::bulk_load(samples).unwrap_or_default();
    let face_count = triangulation.num_all_faces();
    // Per face: the node it became, `None` if the robot does not fit there; filled lazily.
    let mut face_node: Vec<Option<Option<usize>>> = vec![None; face_count];
    let mut nodes: Vec<Point> = Vec::new();
    let mut node_by_cell: HashMap<(i64, i64), usize> = HashMap::new();
    let mut edges = BTreeSet::new();

    let mut node_of_face =
        |face: spade::handles::FaceHandle<'_, spade::handles::InnerTag, Sample, (), (), ()>,
         nodes: &mut Vec<Point>| {
            let index = face.fix().index();
            if let Some(known) = face_node[index] {
                return known;
            }
            let (centre, circumradius_squared) = face.circumcircle();
            let centre = Point::new(centre.x, centre.y);
            // The circumradius is the distance to the nearest samples: a cheap lower bound test
            // before the exact query against the shapes.
            let fits = circumradius_squared.sqrt() + params.sample_spacing >= radius
                && world.border_clearance(&centre) >= radius
                && world.point_free(&centre, radius);
            let result = fits.then(|| {
                let cell = (
                    (centre.x / params.merge_distance).round() as i64,
                    (centre.y / params.merge_distance).round() as i64,
                );
                *node_by_cell.entry(cell).or_insert_with(|| {
                    nodes.push(centre);
                    nodes.len() - 1
                })
            });
            face_node[index] = Some(result);
            result
        };

    for edge in triangulation.undirected_edges() {
        let [a, b] = edge.vertices();
        // The grid's boundary is one obstacle of many shapes: its medial axis is the part of the
        // diagram between samples at least a robot radius apart (a corridor's two walls, the two
        // sides of a corner the robot fits in); neighbours along one wall are closer and only give
        // the spikes towards every convex corner and every bump of the boundary.
        let same_owner = a.data().owner == b.data().owner;
        let grid_pair = a.data().owner == ObstacleKey::Grid && {
            let (pa, pb) = (a.data().position, b.data().position);
            (pa.x - pb.x).hypot(pa.y - pb.y) >= radius
        };
        if same_owner && !grid_pair {
            continue;
        }
        let directed = edge.as_directed();
        let (Some(left), Some(right)) = (directed.face().as_inner(), directed.rev().face().as_inner()) else {
            continue;
        };
        let (Some(from), Some(to)) = (node_of_face(left, &mut nodes), node_of_face(right, &mut nodes)) else {
            continue;
        };
        if from == to {
            continue;
        }
        let key = (from.min(to), from.max(to));
        if edges.contains(&key) {
            continue;
        }
        if world.segment_free(&nodes[from], &nodes[to], radius) {
            edges.insert(key);
        }
    }
    (nodes, edges)
}

/// How far a node of a chain may lie from the straight edge that replaces it where that edge
/// cannot keep the clearance margin, metres.
const MERGE_DEVIATION: f64 = 0.005;

/// Step 4: replaces chains of degree-2 nodes by as few straight edges as the greedy walk along
/// the chain finds. A merged edge keeps `radius + clearance`; where it cannot (a narrow
/// passage), it only replaces nodes within [`MERGE_DEVIATION`] of it and must be free for the
/// robot: in a passage the graph keeps the diagram's centre line, curve and all, instead of a
/// chord that cuts towards one side. Returns the kept nodes (re-indexed) and edges.
fn merge_chains(
    world: &CollisionWorld,
    radius: f64,
    clearance: f64,
    nodes: &[Point],
    edges: &BTreeSet<(usize, usize)>,
) -> (Vec<Point>, BTreeSet<(usize, usize)>) {
    let mut adjacency = vec![Vec::new(); nodes.len()];
    for &(a, b) in edges {
        adjacency[a].push(b);
        adjacency[b].push(a);
    }
    let is_junction = |n: usize| adjacency[n].len() != 2;
    let mut visited_edges: BTreeSet<(usize, usize)> = BTreeSet::new();
    let mut merged: BTreeSet<(usize, usize)> = BTreeSet::new();

    let walk = |start: usize,
                first: usize,
                merged: &mut BTreeSet<(usize, usize)>,
                visited: &mut BTreeSet<(usize, usize)>| {
        let mut chain = vec![start];
        let (mut previous, mut current) = (start, first);
        loop {
            visited.insert((previous.min(current), previous.max(current)));
            chain.push(current);
            if is_junction(current) || current == start {
                break;
            }
            let next = if adjacency[current][0] == previous {
                adjacency[current][1]
            } else {
                adjacency[current][0]
            };
            previous = current;
            current = next;
        }
        let wanted = radius + clearance;
        let straight_enough = |from: usize, to: usize| {
            let (start, end) = (nodes[chain[from]], nodes[chain[to]]);
            (from + 1..to).all(|k| point_segment_distance(&nodes[chain[k]], &start, &end) <= MERGE_DEVIATION)
        };
        let mut anchor = 0;
        while anchor + 1 < chain.len() {
            let mut reach = anchor + 1;
            while reach + 1 < chain.len() {
                let (from, to) = (&nodes[chain[anchor]], &nodes[chain[reach + 1]]);
                let mergeable = world.segment_free(from, to, wanted)
                    || (straight_enough(anchor, reach + 1) && world.segment_free(from, to, radius));
                if !mergeable {
                    break;
                }
                reach += 1;
            }
            let (a, b) = (chain[anchor], chain[reach]);
            if a != b {
                merged.insert((a.min(b), a.max(b)));
            }
            anchor = reach;
        }
    };

    for node in 0..nodes.len() {
        if !is_junction(node) {
            continue;
        }
        for &neighbour in &adjacency[node] {
            if !visited_edges.contains(&(node.min(neighbour), node.max(neighbour))) {
                walk(node, neighbour, &mut merged, &mut visited_edges);
            }
        }
    }
    // What is left are cycles made only of degree-2 nodes: start each at its lowest node.
    for node in 0..nodes.len() {
        for &neighbour in &adjacency[node] {
            if !visited_edges.contains(&(node.min(neighbour), node.max(neighbour))) {
                walk(node, neighbour, &mut merged, &mut visited_edges);
            }
        }
    }

    let mut new_index = vec![usize::MAX; nodes.len()];
    let mut kept = Vec::new();
    for &(a, b) in &merged {
        for n in [a, b] {
            if new_index[n] == usize::MAX {
                new_index[n] = usize::MAX - 1;
            }
        }
    }
    for (n, slot) in new_index.iter_mut().enumerate() {
        if *slot == usize::MAX - 1 {
            *slot = kept.len();
            kept.push(nodes[n]);
        }
    }
    let edges = merged
        .into_iter()
        .map(|(a, b)| {
            let (a, b) = (new_index[a], new_index[b]);
            (a.min(b), a.max(b))
        })
        .collect();
    (kept, edges)
}

/// Distance from `point` to the segment `from`–`to`.
fn point_segment_distance(point: &Point, from: &Point, to: &Point) -> f64 {
    let direction = to - from;
    let length_squared = direction.norm_squared();
    let t = if length_squared < 1e-18 {
        0.0
    } else {
        ((point - from).dot(&direction) / length_squared).clamp(0.0, 1.0)
    };
    (from + direction * t - point).norm()
}

/// Step 4b: tangent nodes outside every obstacle (see [`MovementParams::tangent_margin`]): at
/// `radius + clearance` where a disc of that radius fits there, else at `radius + margin` where
/// the robot disc fits. A candidate on top of an earlier one (two obstacles a robot's width
/// apart share it) is left out: the triangulation would drop it and leave it without edges.
fn add_tangent_nodes(
    world: &CollisionWorld,
    radius: f64,
    margin: f64,
    clearance: f64,
    nodes: &mut Vec<Point>,
) {
    let offsets = [radius + margin.max(clearance), radius + margin];
    let first_tangent = nodes.len();
    let push = |nodes: &mut Vec<Point>, point: Point| {
        if nodes[first_tangent..]
            .iter()
            .all(|n| (n - point).norm_squared() > 1e-12)
        {
            nodes.push(point);
        }
    };
    for obstacle in &world.obstacles {
        let centre = obstacle.pose.position;
        let (sin, cos) = obstacle.pose.yaw.sin_cos();
        let rotate = |x: f64, y: f64| centre + Vector::new(cos * x - sin * y, sin * x + cos * y);
        let corner = |offset: f64, k: usize| match obstacle.shape {
            Shape::Rect { length, width } => {
                let (sx, sy) = [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)][k];
                rotate(sx * (0.5 * length + offset), sy * (0.5 * width + offset))
            }
            Shape::Circle { radius: circle } => {
                // The octagon around the inflated circle: its edges stay outside the circle.
                let reach = (circle + offset) / (std::f64::consts::PI / 8.0).cos();
                let angle = std::f64::consts::FRAC_PI_4 * k as f64;
                centre + Vector::new(angle.cos(), angle.sin()) * reach
            }
        };
        let count = match obstacle.shape {
            Shape::Rect { .. } => 4,
            Shape::Circle { .. } => 8,
        };
        for k in 0..count {
            let far = corner(offsets[0], k);
            if world.point_free(&far, offsets[0]) {
                push(nodes, far);
            } else {
                let near = corner(offsets[1], k);
                if world.point_free(&near, radius) {
                    push(nodes, near);
                }
            }
        }
    }
}

/// Step 4b for the speckle of an occupancy grid: tangent nodes at the four corners of each
/// speckle component's cell box, offset diagonally as a rectangle's are.
fn add_speckle_tangent_nodes(
    world: &CollisionWorld,
    radius: f64,
    margin: f64,
    clearance: f64,
    params: &MovementParams,
    nodes: &mut Vec<Point>,
) {
    let Some(grid) = &world.grid else {
        return;
    };
    let offsets = [radius + margin.max(clearance), radius + margin];
    let res = grid.resolution();
    let diagonal = std::f64::consts::FRAC_1_SQRT_2;
    for component in grid.speckle(speckle_max_cells(grid, params)) {
        let (low_x, low_y) = (component.min.0 as f64 * res, component.min.1 as f64 * res);
        let (high_x, high_y) = (
            (component.max.0 + 1) as f64 * res,
            (component.max.1 + 1) as f64 * res,
        );
        for (corner_x, corner_y, sx, sy) in [
            (high_x, high_y, 1.0, 1.0),
            (low_x, high_y, -1.0, 1.0),
            (low_x, low_y, -1.0, -1.0),
            (high_x, low_y, 1.0, -1.0),
        ] {
            // Diagonally out from the corner, at the offset from the corner itself: the disc
            // there touches no cell of the box.
            let at = |offset: f64| {
                grid.to_map(
                    corner_x + sx * offset * diagonal,
                    corner_y + sy * offset * diagonal,
                )
            };
            let far = at(offsets[0]);
            if world.point_free(&far, offsets[0]) {
                nodes.push(far);
            } else {
                let near = at(offsets[1]);
                if world.point_free(&near, radius) {
                    nodes.push(near);
                }
            }
        }
    }
}

/// How much longer than a collision-free shortcut the way round it that keeps the margin may
/// be before the shortcut is added anyway: `NARROW_DETOUR_FACTOR × length + NARROW_DETOUR_SLACK`.
const NARROW_DETOUR_FACTOR: f64 = 1.25;
/// See [`NARROW_DETOUR_FACTOR`], metres.
const NARROW_DETOUR_SLACK: f64 = 0.25;

/// Step 5: Delaunay edges between nodes as shortcuts where a disc of `radius + clearance` can
/// sweep them; then, shortest first, those the robot disc can sweep whose endpoints the graph
/// does not join yet, or joins only by a detour longer than `NARROW_DETOUR_FACTOR × length +
/// NARROW_DETOUR_SLACK`: the margin never disconnects what the robot can drive between, and
/// never sends it far round to avoid a passage it fits through.
fn add_shortcuts(
    world: &CollisionWorld,
    radius: f64,
    clearance: f64,
    nodes: &[Point],
    edges: &mut BTreeSet<(usize, usize)>,
) {
    let mut narrow = Vec::new();
    for (a, b) in delaunay_pairs(nodes) {
        if edges.contains(&(a, b)) {
            continue;
        }
        if world.segment_free(&nodes[a], &nodes[b], radius + clearance) {
            edges.insert((a, b));
        } else if clearance > 0.0 {
            narrow.push((a, b));
        } else if world.segment_free(&nodes[a], &nodes[b], radius) {
            edges.insert((a, b));
        }
    }
    if narrow.is_empty() {
        return;
    }
    let mut graph: UnGraph<(), f64> = UnGraph::with_capacity(nodes.len(), edges.len() + narrow.len());
    for _ in nodes {
        graph.add_node(());
    }
    let link = |graph: &mut UnGraph<(), f64>, a: usize, b: usize| {
        graph.add_edge(NodeIndex::new(a), NodeIndex::new(b), (nodes[b] - nodes[a]).norm());
    };
    for &(a, b) in edges.iter() {
        link(&mut graph, a, b);
    }
    let length = |&(a, b): &(usize, usize)| (nodes[b] - nodes[a]).norm();
    narrow.sort_by(|x, y| length(x).total_cmp(&length(y)).then(x.cmp(y)));
    let mut search = BoundedSearch::new(nodes.len());
    for (a, b) in narrow {
        let limit = NARROW_DETOUR_FACTOR * length(&(a, b)) + NARROW_DETOUR_SLACK;
        if !search.within(&graph, a, b, limit) && world.segment_free(&nodes[a], &nodes[b], radius) {
            link(&mut graph, a, b);
            edges.insert((a, b));
        }
    }
}

/// Dijkstra from one node over a petgraph graph that gives up beyond a distance, reusing its
/// buffers across queries.
///
/// Hand-written because petgraph's searches cannot stop at a distance bound and allocate their
/// maps on every query: with `petgraph::algo::dijkstra` (stopping at the goal) the action-graph
/// build took 4.72 / 4.20 / 4.81 ms on astron-exp2 / exp3-robot1 / exp3-robot3 against 4.29 /
/// 3.60 / 4.29 ms with this search (+10 to +17 %; `algo::astar` with the straight-line bound:
/// +6 to +9 %), `cargo bench -p planner --bench astron -- '^build/'` back to back on a quiet
/// machine (BENCHMARKS.md). The shortcut candidates are many, and most are answered within a few
/// nodes of the start.
struct BoundedSearch {
    distance: Vec<f64>,
    touched: Vec<usize>,
    heap: std::collections::BinaryHeap<(std::cmp::Reverse<OrderedLength>, usize)>,
}

/// A finite path length ordered by `total_cmp`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct OrderedLength(f64);

impl Eq for OrderedLength {}

impl PartialOrd for OrderedLength {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for OrderedLength {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}

impl BoundedSearch {
    fn new(count: usize) -> Self {
        Self {
            distance: vec![f64::INFINITY; count],
            touched: Vec::new(),
            heap: std::collections::BinaryHeap::new(),
        }
    }

    /// True when `to` is at most `limit` from `from` over `graph` (edge weights are lengths).
    fn within(&mut self, graph: &UnGraph<(), f64>, from: usize, to: usize, limit: f64) -> bool {
        for &node in &self.touched {
            self.distance[node] = f64::INFINITY;
        }
        self.touched.clear();
        self.heap.clear();
        self.distance[from] = 0.0;
        self.touched.push(from);
        self.heap.push((std::cmp::Reverse(OrderedLength(0.0)), from));
        while let Some((std::cmp::Reverse(OrderedLength(distance)), node)) = self.heap.pop() {
            if node == to {
                return true;
            }
            if distance > self.distance[node] {
                continue;
            }
            for edge in graph.edges(NodeIndex::new(node)) {
                let next = if edge.source().index() == node {
                    edge.target().index()
                } else {
                    edge.source().index()
                };
                let candidate = distance + *edge.weight();
                if candidate <= limit && candidate < self.distance[next] {
                    if self.distance[next].is_infinite() {
                        self.touched.push(next);
                    }
                    self.distance[next] = candidate;
                    self.heap
                        .push((std::cmp::Reverse(OrderedLength(candidate)), next));
                }
            }
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{Aabb, Obstacle, Pose, Shape};

    fn room_with_table() -> CollisionWorld {
        CollisionWorld::new(
            Aabb {
                min: Point::new(0.0, 0.0),
                max: Point::new(4.0, 3.0),
            },
            vec![Obstacle::new(
                ObstacleKey::Object(0),
                Shape::Rect {
                    length: 1.2,
                    width: 0.8,
                },
                Pose::new(2.0, 1.5, 0.3),
            )],
        )
    }

    fn components(graph: &MovementGraph) -> usize {
        let mut undirected: UnGraph<(), ()> = UnGraph::with_capacity(graph.nodes.len(), graph.edges.len());
        for _ in &graph.nodes {
            undirected.add_node(());
        }
        for edge in &graph.edges {
            undirected.add_edge(NodeIndex::new(edge.from), NodeIndex::new(edge.to), ());
        }
        petgraph::algo::connected_components(&undirected)
    }

    #[test]
    fn graph_around_table_is_connected_and_collision_free() {
        let world = room_with_table();
        let graph = MovementGraph::build(&world, 0.22, &MovementParams::default()).unwrap();
        assert!(graph.nodes.len() >= 4, "{} nodes", graph.nodes.len());
        assert_eq!(components(&graph), 1);
        for node in &graph.nodes {
            assert!(world.point_free(node, 0.22));
        }
        for edge in &graph.edges {
            assert!(world.segment_free(&graph.nodes[edge.from], &graph.nodes[edge.to], 0.22));
        }
        // The table is surrounded: some node on each side of it.
        assert!(graph.nodes.iter().any(|p| p.x < 1.3));
        assert!(graph.nodes.iter().any(|p| p.x > 2.7));
        assert!(graph.nodes.iter().any(|p| p.y < 0.9));
        assert!(graph.nodes.iter().any(|p| p.y > 2.1));
    }

    #[test]
    fn gap_narrower_than_robot_has_no_edge_through_it() {
        // Two tables leave a 0.3 m gap; a 0.22 m robot (0.44 m wide) cannot pass it.
        let world = CollisionWorld::new(
            Aabb {
                min: Point::new(0.0, 0.0),
                max: Point::new(4.0, 2.0),
            },
            vec![
                Obstacle::new(
                    ObstacleKey::Object(0),
                    Shape::Rect {
                        length: 0.1,
                        width: 0.85,
                    },
                    Pose::new(2.0, 0.425, 0.0),
                ),
                Obstacle::new(
                    ObstacleKey::Object(1),
                    Shape::Rect {
                        length: 0.1,
                        width: 0.85,
                    },
                    Pose::new(2.0, 1.575, 0.0),
                ),
            ],
        );
        let graph = MovementGraph::build(&world, 0.22, &MovementParams::default()).unwrap();
        assert_eq!(components(&graph), 2);
        let wide = MovementGraph::build(&world, 0.1, &MovementParams::default()).unwrap();
        assert_eq!(components(&wide), 1);
    }

    #[test]
    fn clearance_margin_keeps_a_gap_the_robot_just_fits_connected() {
        // A 0.48 m gap for a 0.44 m robot: no room for the margin, still one component, and
        // every node in the gap on its centre line.
        let post = |y: f64, key: usize| {
            Obstacle::new(
                ObstacleKey::Object(key),
                Shape::Rect {
                    length: 0.1,
                    width: 0.76,
                },
                Pose::new(2.0, y, 0.0),
            )
        };
        let world = CollisionWorld::new(
            Aabb {
                min: Point::new(0.0, 0.0),
                max: Point::new(4.0, 2.0),
            },
            vec![post(0.38, 0), post(1.62, 1)],
        );
        let params = MovementParams::default();
        assert!(params.clearance_margin > 0.0);
        let graph = MovementGraph::build(&world, 0.22, &params).unwrap();
        assert_eq!(components(&graph), 1);
        for node in graph.nodes.iter().filter(|n| (n.x - 2.0).abs() < 0.05) {
            assert!(
                (node.y - 1.0).abs() < 0.01,
                "{node:?} is off the gap's centre line"
            );
        }
    }

    /// A wall across a 4 m × 2 m room at x = 2 with a gap of `width` centred at y = 1.
    fn wall_with_gap(width: f64) -> CollisionWorld {
        let half = 0.5 - 0.25 * width;
        let post = |y: f64, key: usize| {
            Obstacle::new(
                ObstacleKey::Object(key),
                Shape::Rect {
                    length: 0.1,
                    width: 2.0 * half,
                },
                Pose::new(2.0, y, 0.0),
            )
        };
        CollisionWorld::new(
            Aabb {
                min: Point::new(0.0, 0.0),
                max: Point::new(4.0, 2.0),
            },
            vec![post(half, 0), post(2.0 - half, 1)],
        )
    }

    #[test]
    fn a_passage_narrower_than_the_passage_clearance_allows_is_not_in_the_graph() {
        let params = MovementParams::default();
        let (radius, clearance) = (0.22, params.passage_clearance);
        assert_eq!(clearance, PASSAGE_CLEARANCE);
        let narrowest = 2.0 * (radius + clearance);
        // 1 mm wider than the narrowest: through, keeping `radius + clearance` everywhere.
        let world = wall_with_gap(narrowest + 0.001);
        let graph = MovementGraph::build(&world, radius, &params).unwrap();
        assert_eq!(components(&graph), 1);
        for edge in &graph.edges {
            let (a, b) = (graph.nodes[edge.from], graph.nodes[edge.to]);
            assert!(world.segment_free(&a, &b, radius + clearance), "{a:?}–{b:?}");
        }
        // 1 mm narrower: the robot fits, but the follower is not asked to drive it.
        let world = wall_with_gap(narrowest - 0.001);
        assert_eq!(
            components(&MovementGraph::build(&world, radius, &params).unwrap()),
            2
        );
        let fits_only = MovementParams {
            passage_clearance: 0.0,
            ..params
        };
        assert_eq!(
            components(&MovementGraph::build(&world, radius, &fits_only).unwrap()),
            1
        );
    }

    #[test]
    fn clearance_margin_does_not_send_the_robot_round_a_gap_it_fits_through() {
        // A wall across the room at x = 3 with a gap at y = 1.5 a centimetre wider than the
        // passage clearance asks (too narrow for the margin) and a wide way round its top end,
        // more than a metre longer. (In a door of exactly `2 · (radius + passage_clearance)`
        // the 5 cm outline samples put the Voronoi vertices up to about 5 mm off the centre
        // line, where the larger disc does not fit: the planner accepts doors from a few
        // millimetres wider on.)
        let half = 0.22 + PASSAGE_CLEARANCE + 0.005;
        let wall = |y_from: f64, y_to: f64, key: usize| {
            Obstacle::new(
                ObstacleKey::Object(key),
                Shape::Rect {
                    length: 0.1,
                    width: y_to - y_from,
                },
                Pose::new(3.0, 0.5 * (y_from + y_to), 0.0),
            )
        };
        let world = CollisionWorld::new(
            Aabb {
                min: Point::new(0.0, 0.0),
                max: Point::new(6.0, 3.0),
            },
            vec![wall(0.0, 1.5 - half, 0), wall(1.5 + half, 2.3, 1)],
        );
        let graph = MovementGraph::build(&world, 0.22, &MovementParams::default()).unwrap();
        let nearest = |target: Point| {
            (0..graph.nodes.len())
                .min_by(|&a, &b| {
                    (graph.nodes[a] - target)
                        .norm()
                        .total_cmp(&(graph.nodes[b] - target).norm())
                })
                .unwrap()
        };
        let (from, to) = (nearest(Point::new(2.2, 1.5)), nearest(Point::new(3.8, 1.5)));
        let adjacency = graph.adjacency();
        let mut distance = vec![f64::INFINITY; graph.nodes.len()];
        let mut open = vec![from];
        distance[from] = 0.0;
        // Bellman-Ford style relaxation: the graph is small.
        while let Some(node) = open.pop() {
            for &(next, cost) in &adjacency[node] {
                if distance[node] + cost < distance[next] - 1e-12 {
                    distance[next] = distance[node] + cost;
                    open.push(next);
                }
            }
        }
        let direct = (graph.nodes[to] - graph.nodes[from]).norm();
        assert!(
            distance[to] < direct + 0.5,
            "{} through the graph for {direct} straight: sent round the wall",
            distance[to]
        );
    }

    #[test]
    fn clearance_margin_moves_tangent_nodes_out_where_there_is_room() {
        let world = room_with_table();
        let near = MovementGraph::build(
            &world,
            0.22,
            &MovementParams {
                clearance_margin: 0.0,
                ..MovementParams::default()
            },
        )
        .unwrap();
        let far = MovementGraph::build(&world, 0.22, &MovementParams::default()).unwrap();
        let table = &world.obstacles[0];
        let closest = |graph: &MovementGraph| {
            graph
                .nodes
                .iter()
                .map(|n| table.distance_to_point(n))
                .fold(f64::INFINITY, f64::min)
        };
        // Tangent nodes stand diagonally off the corners, √2 times their offset away.
        let far_offset = (0.22 + MovementParams::default().clearance_margin) * std::f64::consts::SQRT_2;
        assert!(closest(&near) < far_offset - 0.01);
        assert!(closest(&far) >= far_offset - 1e-9);
    }

    #[test]
    fn building_twice_gives_the_same_graph() {
        let world = room_with_table();
        let first = MovementGraph::build(&world, 0.22, &MovementParams::default()).unwrap();
        let second = MovementGraph::build(&world, 0.22, &MovementParams::default()).unwrap();
        assert_eq!(first, second);
    }

    fn obstacle_strategy() -> impl proptest::strategy::Strategy<Value = Obstacle> {
        use proptest::prelude::*;
        (
            0.3f64..5.7,
            0.3f64..3.7,
            0.05f64..0.6,
            0.05f64..0.6,
            -3.2f64..3.2,
            any::<bool>(),
        )
            .prop_map(|(x, y, a, b, yaw, round)| {
                let shape = if round {
                    Shape::Circle { radius: 0.5 * a }
                } else {
                    Shape::Rect {
                        length: 2.0 * a,
                        width: 2.0 * b,
                    }
                };
                Obstacle::new(ObstacleKey::Object(0), shape, Pose::new(x, y, yaw))
            })
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(48))]

        #[test]
        fn movement_edges_and_nodes_are_collision_free(
            obstacles in proptest::collection::vec(obstacle_strategy(), 0..12),
            radius in 0.1f64..0.3,
        ) {
            let obstacles: Vec<Obstacle> = obstacles
                .into_iter()
                .enumerate()
                .map(|(i, o)| Obstacle::new(ObstacleKey::Object(i), o.shape, o.pose))
                .collect();
            let world = CollisionWorld::new(
                Aabb { min: Point::new(0.0, 0.0), max: Point::new(6.0, 4.0) },
                obstacles,
            );
            let graph = MovementGraph::build(&world, radius, &MovementParams::default()).unwrap();
            for node in &graph.nodes {
                proptest::prop_assert!(world.point_free(node, radius), "node {node:?} collides");
            }
            for edge in &graph.edges {
                let (a, b) = (graph.nodes[edge.from], graph.nodes[edge.to]);
                proptest::prop_assert!(world.segment_free(&a, &b, radius), "edge {a:?}-{b:?} collides");
                proptest::prop_assert!(edge.from < edge.to);
                proptest::prop_assert!((edge.cost - (b - a).norm()).abs() < 1e-12);
            }
            // The margin changes where paths run, never what is connected.
            let no_margin = MovementParams { clearance_margin: 0.0, ..MovementParams::default() };
            let without = MovementGraph::build(&world, radius, &no_margin).unwrap();
            proptest::prop_assert_eq!(components(&graph), components(&without));
        }

        #[test]
        fn empty_room_graph_is_connected(
            width in 1.0f64..12.0,
            height in 1.0f64..12.0,
            radius in 0.1f64..0.4,
        ) {
            let world = CollisionWorld::new(
                Aabb { min: Point::new(-1.0, 2.0), max: Point::new(-1.0 + width, 2.0 + height) },
                Vec::new(),
            );
            let graph = MovementGraph::build(&world, radius, &MovementParams::default()).unwrap();
            proptest::prop_assert!(!graph.nodes.is_empty());
            proptest::prop_assert_eq!(components(&graph), 1);
        }
    }
}
