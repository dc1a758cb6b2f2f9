//! Why a scenario file was rejected, and where: `FILE:LINE:COLUMN: FIELD: message`.

use std::fmt;
use std::path::PathBuf;

use crate::input_file::InputFileError;
use crate::json_span::write_positioned;
use crate::scene::Relation;
use crate::world::{ObjectIndex, Subsystem};

/// Why a scenario file was rejected; the variant says what a caller can do about it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScenarioErrorKind {
    /// The file could not be read: missing, not a regular file, or larger than
    /// [`MAX_SCENARIO_BYTES`](crate::limits::MAX_SCENARIO_BYTES).
    #[error(transparent)]
    File(#[from] InputFileError),
    /// The occupancy-grid map file or its image is unreadable or wrong (the message names the
    /// map file, its line, and what is wrong).
    #[error("{0}")]
    Map(Box<crate::occupancy::MapError>),
    /// serde_json could not read its input (not raised for text already in memory).
    #[error("cannot read the file: {0}")]
    Io(String),
    /// The text is not well-formed JSON (serde_json's message).
    #[error("malformed JSON: {0}")]
    Syntax(String),
    /// Well-formed JSON that does not fit the format: an unknown or missing field, a wrong type,
    /// an array of the wrong length (serde's message).
    #[error("{0}")]
    Schema(String),
    /// A number too large to be represented as a finite `f64`.
    #[error("number is not finite")]
    NotFinite,
    /// A string or list that must not be empty is.
    #[error("must not be empty")]
    Empty,
    /// Two objects share an id.
    #[error("object id `{id}` is already used by objects[{first}]")]
    DuplicateId {
        /// The repeated id.
        id: String,
        /// Index of the first object with that id.
        first: ObjectIndex,
    },
    /// A reference names no object of the scenario.
    #[error("no object has id `{id}`")]
    UnknownReference {
        /// The id referred to.
        id: String,
    },
    /// An object rests on itself, directly or through a chain of `on` or `seated_on`.
    #[error("the reference to `{id}` leads back to this object")]
    ReferenceCycle {
        /// The id referred to.
        id: String,
    },
    /// An object has no pose and stands on no other object to take one from.
    #[error("object has no pose and is not placed `on` another object")]
    MissingPose,
    /// A length, width, radius or thickness is zero or negative.
    #[error("size {value} must be positive")]
    NonPositiveSize {
        /// The size given.
        value: f64,
    },
    /// The map's `min` corner is not below its `max` corner on both axes.
    #[error(
        "map min ({:.2}, {:.2}) must lie below max ({:.2}, {:.2}) on both axes",
        .min[0], .min[1], .max[0], .max[1]
    )]
    EmptyMap {
        /// Lower corner as given.
        min: [f64; 2],
        /// Upper corner as given.
        max: [f64; 2],
    },
    /// A wall whose two ends coincide.
    #[error("wall has zero length")]
    ZeroLengthWall,
    /// A position lies outside the map rectangle.
    #[error("{what} ({:.2}, {:.2}) lies outside the map", .point[0], .point[1])]
    OutsideMap {
        /// What the position is (`goal`, `robot position`, `object position`, `wall end`).
        what: &'static str,
        /// The position, map frame.
        point: [f64; 2],
    },
    /// The goal position lies inside an obstacle.
    #[error("goal ({:.2}, {:.2}) lies inside {obstacle}", .point[0], .point[1])]
    InsideObstacle {
        /// The goal, map frame.
        point: [f64; 2],
        /// The obstacle: an object id, `wall N` (index into `walls`).
        obstacle: String,
    },
    /// The robot's footprint disc at its start pose overlaps an obstacle or leaves the map.
    #[error("the robot's footprint (a disc of radius {radius} m) at its start overlaps {obstacle}")]
    FootprintCollides {
        /// Radius of the footprint disc, metres.
        radius: f64,
        /// The obstacle: an object id, `wall N` (index into `walls`) or `the map border`.
        obstacle: String,
    },
    /// A robot subsystem name that is not one of [`Subsystem::ALL`].
    #[error("unknown subsystem `{name}`; expected one of {}", subsystem_names())]
    UnknownSubsystem {
        /// The name given.
        name: String,
    },
    /// A value outside its allowed closed interval.
    #[error("{value} lies outside [{min}, {max}]")]
    OutOfRange {
        /// The value given.
        value: f64,
        /// Smallest allowed value.
        min: f64,
        /// Largest allowed value.
        max: f64,
    },
    /// A goal-scene fact names a relation that does not exist.
    #[error("unknown relation `{relation}` (known: {})", relation_names())]
    UnknownGoalRelation {
        /// The relation named.
        relation: String,
    },
    /// A goal-scene fact names something that is neither an object id, a label, the robot nor one
    /// of the robot's subsystems.
    #[error("`{name}` names no object id, label, robot or subsystem of the scenario")]
    UnknownGoalName {
        /// The name given.
        name: String,
    },
    /// A list has more entries than its limit ([`crate::limits`]); placed at the first entry
    /// past it.
    #[error("more than {max} {what} (planner::limits::{constant})")]
    TooMany {
        /// What is counted (`objects`, `walls`, `goal-scene facts`).
        what: &'static str,
        /// The limit.
        max: usize,
        /// The limit's name in [`crate::limits`].
        constant: &'static str,
    },
    /// The map rectangle is larger than [`MAX_MAP_SIDE`](crate::limits::MAX_MAP_SIDE) on a side
    /// or [`MAX_MAP_AREA`](crate::limits::MAX_MAP_AREA) in area.
    #[error(
        "the map is {width} m × {height} m; at most {} m a side and {} m² in all",
        crate::limits::MAX_MAP_SIDE,
        crate::limits::MAX_MAP_AREA
    )]
    MapTooLarge {
        /// Extent along x, metres.
        width: f64,
        /// Extent along y, metres.
        height: f64,
    },
    /// The outlines of the map, the walls and the objects up to this one are longer than
    /// [`MAX_OUTLINE_LENGTH`](crate::limits::MAX_OUTLINE_LENGTH) together.
    #[error(
        "the outlines of the map, the walls and the objects so far are {total:.1} m long, more than {} m",
        crate::limits::MAX_OUTLINE_LENGTH
    )]
    OutlinesTooLong {
        /// The total length with this outline, metres.
        total: f64,
    },
    /// The task names neither a goal, a goal scene nor people to approach.
    #[error("the task needs at least one of `goal`, `goal_scene` or `approach`")]
    EmptyTask,
}

/// The subsystem names a scenario may use, for messages.
fn subsystem_names() -> String {
    Subsystem::ALL.map(Subsystem::name).join(", ")
}

/// The relation names a goal scene may use, for messages.
fn relation_names() -> String {
    Relation::ALL.map(Relation::name).join(", ")
}

/// A rejected scenario file: where, which field, and why.
///
/// `Display` prints `FILE:LINE:COLUMN: FIELD: message` (without `FIELD: ` for the document root,
/// and without `LINE:COLUMN` when the file could not be read).
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioError {
    /// The scenario file.
    pub file: PathBuf,
    /// 1-based line of the offending value; 0 when the file could not be read.
    pub line: usize,
    /// 1-based column (in characters) of the offending value; 0 when the file could not be read.
    pub column: usize,
    /// JSON path of the offending value, like `objects[2].pose`; empty for the document root.
    pub field: String,
    /// What is wrong.
    pub kind: ScenarioErrorKind,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write_positioned(f, &self.file, self.line, self.column, &self.field, &self.kind)
    }
}

impl std::error::Error for ScenarioError {}
