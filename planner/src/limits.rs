//! The limits of every file the planner loads, each one named here so that a message, a test
//! and a reader agree on it.
//!
//! Without them a scenario of a few bytes could make the planner allocate without bound: a map
//! 2·10⁹ m tall, or one pillar of radius 4.3·10⁹ m, is sampled every 5 cm along its outline
//! (an 8 GiB allocation, then an abort); a 100 km map runs for minutes; 10 000 small objects
//! took 50–98 s and 3.9 GB. Each limit sits far above every bundled fixture and every room a
//! service robot plans in (a floor of a building), and far below what hurts: with all of them
//! at their maximum, the movement graph samples at most `MAX_OUTLINE_LENGTH / 0.05` = 400 000
//! outline points.
//!
//! What the limits do not bound is how many world states the knowledge lets the action graph
//! reach; that is [`crate::action_graph::ActionGraphParams`]'s budget, checked while building.

/// Largest scenario file, bytes (4 MiB: the largest bundled scenario has a few kilobytes, and
/// [`MAX_OBJECTS`] objects take well under 1 MiB).
pub const MAX_SCENARIO_BYTES: u64 = 4 << 20;

/// Largest knowledge file, bytes (1 MiB; the built-in WDAG knowledge has under 3 KiB).
pub const MAX_KNOWLEDGE_BYTES: u64 = 1 << 20;

/// Largest absolute value of a map corner's coordinate, metres. Far from the origin an `f64`
/// loses the precision the geometry needs (at 10¹⁵ m two points 5 cm apart are one number);
/// at 10⁵ m it still resolves 10⁻¹¹ m.
pub const MAX_COORDINATE: f64 = 1e5;

/// Longest side of the map rectangle, metres.
pub const MAX_MAP_SIDE: f64 = 1000.0;

/// Largest map area, square metres (200 m × 200 m, a large building floor). The potential
/// field and the action-position field lay a 5 cm grid over the whole map: 1.6·10⁷ cells here.
pub const MAX_MAP_AREA: f64 = 40_000.0;

/// Smallest size (rectangle side, circle radius, wall thickness, robot footprint), metres: the
/// finest detail the planner resolves. Smaller sizes would only be rounding noise beside the
/// 5 cm outline sampling and the 3 cm clearance margin.
pub const MIN_SIZE: f64 = 1e-3;

/// Largest size (rectangle side, circle radius, wall thickness, robot footprint), metres: no
/// object is larger than the largest map.
pub const MAX_SIZE: f64 = MAX_MAP_SIDE;

/// Most objects in a scenario.
pub const MAX_OBJECTS: usize = 2000;

/// Most walls in a scenario.
pub const MAX_WALLS: usize = 2000;

/// Most total length of outlines (the map border, every wall and every object with a shape),
/// metres. The movement graph samples outlines every 5 cm, so this bounds its input to 400 000
/// points (the 16-chair café has about 100 m).
pub const MAX_OUTLINE_LENGTH: f64 = 20_000.0;

/// Most facts in a task's goal scene (each is checked in every world state).
pub const MAX_GOAL_FACTS: usize = 64;

/// Most actions in a knowledge file (the built-in sets have 3 and 6).
pub const MAX_ACTIONS: usize = 64;

/// Most nodes of one precondition pattern. Matching is a backtracking search, exponential in
/// the pattern's size (the built-in patterns have at most 3 nodes).
pub const MAX_PATTERN_NODES: usize = 8;

/// Most action positions on a circle (`"positions": {"circle": N}`; §3.3.5 uses 4).
pub const MAX_ACTION_POSITIONS: usize = 64;

/// Largest appropriate distance of an action, metres (Table 3.1's are 0.4–1.0 m).
pub const MAX_ACTION_DISTANCE: f64 = 20.0;

/// Largest cost of an action, in metres of movement (eq. 2.4 uses 0.3); far above any path, yet
/// no sum of costs over a plan can overflow.
pub const MAX_ACTION_COST: f64 = 1e6;

/// Largest occupancy-grid map YAML file, bytes (nav2's has seven short lines).
pub const MAX_MAP_YAML_BYTES: u64 = 64 << 10;

/// Largest occupancy-grid image file (PGM or PNG), bytes: a [`MAX_GRID_CELLS`] grid as a
/// 16-bit PGM, with room for a header.
pub const MAX_MAP_IMAGE_BYTES: u64 = 2 * MAX_GRID_CELLS as u64 + (1 << 16);

/// Longest side of an occupancy grid, cells.
pub const MAX_GRID_SIDE: usize = 8192;

/// Most cells of an occupancy grid (2048², 102 × 102 m at 5 cm; the depot map has 185 428).
/// The grid keeps 9 bytes a cell (value, nearest blocked cell, component): 38 MB here.
pub const MAX_GRID_CELLS: usize = 2048 * 2048;

/// Finest occupancy-grid resolution, metres per cell.
pub const MIN_GRID_RESOLUTION: f64 = 1e-3;

/// Coarsest occupancy-grid resolution, metres per cell.
pub const MAX_GRID_RESOLUTION: f64 = 1.0;
