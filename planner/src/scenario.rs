//! Scenario files (DESIGN.md §4): strict parsing and validation into a [`World`].
//!
//! Parsing is strict: every object of the file rejects unknown fields, fixed-size arrays reject
//! any other length, and a shape names exactly one of `rect` or `circle`. Validation then checks
//! what the types cannot: finite numbers, positive sizes, unique ids, references that resolve, a
//! robot and a goal inside the map, a goal outside every obstacle, and a robot footprint that
//! starts clear of every obstacle.
//!
//! Every error names the file, the 1-based line and column of the offending value and its field
//! path (`objects[2].pose`), so a person can fix the file without reading this code. Syntax and
//! schema errors carry the position where serde_json noticed the problem (the closing quote of an
//! unknown key, the closing brace of an object that misses a field). serde keeps no spans, so
//! errors found after parsing are placed by a small scanner over the (by then known valid) JSON
//! text at the start of the offending value, or of its nearest enclosing value present in the
//! file. Columns count characters, not bytes.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt;
use std::marker::PhantomData;
use std::path::{Path, PathBuf};

use serde::de::{self, IgnoredAny, SeqAccess, Visitor};
use serde::{Deserialize, Deserializer};

use crate::geometry::{Aabb, ObstacleKey, Point, Pose, Shape};
use crate::world::{
    ApproachTask, GoalFact, KnowledgeChoice, Object, ObjectIndex, Robot, Subsystem, Task, Wall, World,
    DEFAULT_WALL_THICKNESS,
};

/// Recognition reliability assumed for every person when a scenario's `approach` gives none.
pub const DEFAULT_RELIABILITY: f64 = 0.8;

/// Why a scenario file was rejected; the variant says what a caller can do about it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScenarioErrorKind {
    /// The file could not be read.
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
    /// The task names neither a goal, a goal scene nor people to approach.
    #[error("the task needs at least one of `goal`, `goal_scene` or `approach`")]
    EmptyTask,
}

/// The subsystem names a scenario may use, for messages.
fn subsystem_names() -> String {
    Subsystem::ALL.map(Subsystem::name).join(", ")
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

/// `FILE:LINE:COLUMN: FIELD: message`, as every file format of the crate reports errors; the
/// position is left out when the file could not be read (line 0), the field when the error
/// concerns the whole document.
pub(crate) fn write_positioned(
    f: &mut fmt::Formatter<'_>,
    file: &Path,
    line: usize,
    column: usize,
    field: &str,
    message: &dyn fmt::Display,
) -> fmt::Result {
    write!(f, "{}:", file.display())?;
    if line > 0 {
        write!(f, "{line}:{column}:")?;
    }
    if !field.is_empty() {
        write!(f, " {field}:")?;
    }
    write!(f, " {message}")
}

impl std::error::Error for ScenarioError {}

/// Reads and validates the scenario file at `path`.
///
/// A knowledge file the scenario names is resolved relative to the scenario's folder.
pub fn load_scenario(path: &Path) -> Result<World, ScenarioError> {
    let bytes = std::fs::read(path).map_err(|error| ScenarioError {
        file: path.to_path_buf(),
        line: 0,
        column: 0,
        field: String::new(),
        kind: ScenarioErrorKind::Io(error.to_string()),
    })?;
    let text = String::from_utf8(bytes).map_err(|error| {
        let valid = &error.as_bytes()[..error.utf8_error().valid_up_to()];
        // The valid prefix is UTF-8 by definition, so this never falls back.
        let valid = std::str::from_utf8(valid).unwrap_or_default();
        let (line, column) = position_of_offset(valid, valid.len());
        ScenarioError {
            file: path.to_path_buf(),
            line,
            column,
            field: String::new(),
            kind: ScenarioErrorKind::Syntax("the file is not valid UTF-8".to_owned()),
        }
    })?;
    parse_scenario(&text, path)
}

/// Parses and validates scenario text. `origin` is the file the text came from: errors name it,
/// and a knowledge file path is resolved relative to its folder.
///
/// ```
/// use planner::scenario::parse_scenario;
///
/// let text = r#"{
///   "name": "corridor",
///   "map": { "min": [0.0, 0.0], "max": [6.0, 2.0] },
///   "objects": [ { "id": "table1", "label": "table", "pose": [3.0, 1.0, 0.0], "shape": { "rect": [1.2, 0.8] } } ],
///   "robot": { "footprint": { "circle": 0.22 }, "subsystems": ["mobile_base"], "pose": [0.5, 1.0, 0.0] },
///   "task": { "goal": [5.5, 1.0] }
/// }"#;
/// let world = parse_scenario(text, "corridor.json".as_ref()).unwrap();
/// assert_eq!(world.objects[0].id, "table1");
///
/// let error = parse_scenario(&text.replace("[5.5, 1.0]", "[3.0, 1.0]"), "corridor.json".as_ref())
///     .unwrap_err();
/// assert_eq!(error.to_string(), "corridor.json:6:21: task.goal: goal (3.00, 1.00) lies inside table1");
/// ```
pub fn parse_scenario(text: &str, origin: &Path) -> Result<World, ScenarioError> {
    let file = deserialize(text, origin)?;
    Checker { text, origin }.world(&file)
}

// ---------------------------------------------------------------------------------------------
// The file format, mirroring DESIGN.md §4.

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ScenarioFile {
    name: String,
    map: MapFile,
    #[serde(default)]
    walls: Vec<WallFile>,
    #[serde(default)]
    objects: Vec<ObjectFile>,
    robot: RobotFile,
    task: TaskFile,
    knowledge: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct MapFile {
    min: Fixed<f64, 2>,
    max: Fixed<f64, 2>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct WallFile {
    from: Fixed<f64, 2>,
    to: Fixed<f64, 2>,
    #[serde(default = "default_wall_thickness")]
    thickness: f64,
}

fn default_wall_thickness() -> f64 {
    DEFAULT_WALL_THICKNESS
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ObjectFile {
    id: String,
    label: String,
    pose: Option<Fixed<f64, 3>>,
    shape: Option<ShapeFile>,
    seated_on: Option<String>,
    on: Option<String>,
}

/// `{"rect": [length, width]}` or `{"circle": radius}`. Read as a struct with two optional
/// fields so that a shape naming both kinds gets a schema error rather than serde_json's
/// misleading syntax error for a second key in an externally tagged enum.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ShapeFile {
    rect: Option<Fixed<f64, 2>>,
    circle: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RobotFile {
    footprint: ShapeFile,
    subsystems: Vec<String>,
    actions: Option<Vec<String>>,
    pose: Fixed<f64, 3>,
    holding: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TaskFile {
    goal: Option<Fixed<f64, 2>>,
    goal_scene: Option<Vec<Fixed<String, 3>>>,
    approach: Option<ApproachFile>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ApproachFile {
    people: Vec<String>,
    voice_importance: f64,
    #[serde(default = "default_reliability")]
    reliability: f64,
}

fn default_reliability() -> f64 {
    DEFAULT_RELIABILITY
}

/// A JSON array of exactly `N` elements. serde's own `[T; N]` reports extra elements as a
/// syntax error ("trailing characters"); this one reports any wrong length as a schema error.
#[derive(Debug)]
struct Fixed<T, const N: usize>([T; N]);

impl<'de, T: Deserialize<'de>, const N: usize> Deserialize<'de> for Fixed<T, N> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_seq(FixedVisitor::<T, N>(PhantomData))
    }
}

struct FixedVisitor<T, const N: usize>(PhantomData<T>);

impl<'de, T: Deserialize<'de>, const N: usize> Visitor<'de> for FixedVisitor<T, N> {
    type Value = Fixed<T, N>;

    fn expecting(&self, formatter: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(formatter, "an array of {N} elements")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        let mut items = Vec::with_capacity(N);
        while items.len() < N {
            match seq.next_element()? {
                Some(item) => items.push(item),
                None => return Err(de::Error::invalid_length(items.len(), &self)),
            }
        }
        let mut extra = 0;
        while seq.next_element::<IgnoredAny>()?.is_some() {
            extra += 1;
        }
        if extra > 0 {
            return Err(de::Error::invalid_length(N + extra, &self));
        }
        items
            .try_into()
            .map(Fixed)
            .map_err(|items: Vec<T>| de::Error::invalid_length(items.len(), &self))
    }
}

// ---------------------------------------------------------------------------------------------
// Field paths and the span locator.

/// One step of a field path: a key of a JSON object or an index into a JSON array.
#[derive(Debug, Clone, PartialEq, Eq)]
enum PathSegment {
    Key(String),
    Index(usize),
}

/// A JSON path from the document root, printed like `objects[2].pose`.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
struct FieldPath(Vec<PathSegment>);

impl FieldPath {
    fn key(&self, key: &str) -> Self {
        let mut segments = self.0.clone();
        segments.push(PathSegment::Key(key.to_owned()));
        Self(segments)
    }

    fn index(&self, index: usize) -> Self {
        let mut segments = self.0.clone();
        segments.push(PathSegment::Index(index));
        Self(segments)
    }

    /// The path serde_path_to_error tracked, up to the first segment it could not name.
    fn from_serde(path: &serde_path_to_error::Path) -> Self {
        let segments = path
            .iter()
            .map_while(|segment| match segment {
                serde_path_to_error::Segment::Seq { index } => Some(PathSegment::Index(*index)),
                serde_path_to_error::Segment::Map { key } => Some(PathSegment::Key(key.clone())),
                // An externally tagged variant is a key in JSON.
                serde_path_to_error::Segment::Enum { variant } => Some(PathSegment::Key(variant.clone())),
                serde_path_to_error::Segment::Unknown => None,
            })
            .collect();
        Self(segments)
    }
}

impl fmt::Display for FieldPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, segment) in self.0.iter().enumerate() {
            match segment {
                PathSegment::Key(key) if i == 0 => write!(f, "{key}")?,
                PathSegment::Key(key) => write!(f, ".{key}")?,
                PathSegment::Index(index) => write!(f, "[{index}]")?,
            }
        }
        Ok(())
    }
}

/// The printed form (`actions[0].label`) of a path serde_path_to_error tracked; shared with the
/// knowledge loader so both formats name fields alike.
pub(crate) fn serde_field(path: &serde_path_to_error::Path) -> String {
    FieldPath::from_serde(path).to_string()
}

/// serde_json's (line, byte column) as a 1-based (line, character column), as every error of
/// the crate's file formats reports it.
pub(crate) fn serde_position(text: &str, line: usize, column: usize) -> (usize, usize) {
    position_of_offset(text, offset_of_serde_position(text, line, column))
}

/// 1-based line and column (in characters) of the byte `offset` of `text`.
fn position_of_offset(text: &str, offset: usize) -> (usize, usize) {
    let before = &text.as_bytes()[..offset.min(text.len())];
    let line_start = before.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    let line = 1 + before.iter().filter(|&&b| b == b'\n').count();
    // Count characters by their first byte, so an offset inside a character still counts it.
    let column = 1 + before[line_start..]
        .iter()
        .filter(|&&b| (b & 0xC0) != 0x80)
        .count();
    (line, column)
}

/// Byte offset of the byte serde_json points at: it reports the 1-based line and the 1-based
/// byte column of the last byte it read (column 0 when it read none on that line).
fn offset_of_serde_position(text: &str, line: usize, column: usize) -> usize {
    let line_start = if line <= 1 {
        0
    } else {
        text.match_indices('\n')
            .nth(line - 2)
            .map_or(text.len(), |(i, _)| i + 1)
    };
    (line_start + column.saturating_sub(1)).min(text.len())
}

/// Position of the value at `path` in the JSON `text`, or `None` when the path is absent or the
/// text is not shaped as the path expects. Meant for text that already parsed; it never panics.
fn locate(text: &str, path: &[PathSegment]) -> Option<(usize, usize)> {
    let mut scanner = Scanner {
        bytes: text.as_bytes(),
        offset: 0,
    };
    scanner.skip_whitespace();
    scanner.peek()?;
    for segment in path {
        match segment {
            PathSegment::Key(key) => scanner.enter_member(key)?,
            PathSegment::Index(index) => scanner.enter_element(*index)?,
        }
    }
    Some(position_of_offset(text, scanner.offset))
}

/// Position of the value at a printed path such as `actions[0].subsystems[1]` (the form
/// serde_path_to_error prints), or of its nearest present ancestor. Other file formats of the
/// crate (knowledge files) use it for their validation errors.
pub(crate) fn locate_field(text: &str, field: &str) -> Option<(usize, usize)> {
    let mut path = Vec::new();
    for part in field.split('.').filter(|p| !p.is_empty()) {
        let (key, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if !key.is_empty() {
            path.push(PathSegment::Key(key.to_owned()));
        }
        while let Some(close) = rest.find(']') {
            path.push(PathSegment::Index(rest[1..close].parse().ok()?));
            rest = &rest[close + 1..];
        }
    }
    Some(locate_nearest(text, &path))
}

/// Position of the value at `path`, or of its nearest ancestor that is present; (1, 1) when
/// not even the root is.
fn locate_nearest(text: &str, path: &[PathSegment]) -> (usize, usize) {
    (0..=path.len())
        .rev()
        .find_map(|length| locate(text, &path[..length]))
        .unwrap_or((1, 1))
}

/// A cursor over JSON text that steps into members and elements and skips whole values.
struct Scanner<'a> {
    bytes: &'a [u8],
    offset: usize,
}

impl Scanner<'_> {
    fn peek(&self) -> Option<u8> {
        self.bytes.get(self.offset).copied()
    }

    fn skip_whitespace(&mut self) {
        while matches!(self.peek(), Some(b' ' | b'\t' | b'\n' | b'\r')) {
            self.offset += 1;
        }
    }

    /// Consumes `byte` (after whitespace) or fails.
    fn expect(&mut self, byte: u8) -> Option<()> {
        self.skip_whitespace();
        (self.peek()? == byte).then(|| self.offset += 1)
    }

    /// With the cursor on an object, moves it to the value of member `key`.
    fn enter_member(&mut self, key: &str) -> Option<()> {
        self.expect(b'{')?;
        self.skip_whitespace();
        if self.peek()? == b'}' {
            return None;
        }
        loop {
            self.skip_whitespace();
            let name = self.read_string()?;
            self.expect(b':')?;
            self.skip_whitespace();
            if name == key {
                return Some(());
            }
            self.skip_value()?;
            self.skip_whitespace();
            match self.peek()? {
                b',' => self.offset += 1,
                _ => return None,
            }
        }
    }

    /// With the cursor on an array, moves it to element `index`.
    fn enter_element(&mut self, index: usize) -> Option<()> {
        self.expect(b'[')?;
        self.skip_whitespace();
        if self.peek()? == b']' {
            return None;
        }
        for _ in 0..index {
            self.skip_value()?;
            self.expect(b',')?;
        }
        self.skip_whitespace();
        Some(())
    }

    /// Skips the value under the cursor: a string, an object or array with everything nested in
    /// it, or a number or literal.
    fn skip_value(&mut self) -> Option<()> {
        self.skip_whitespace();
        match self.peek()? {
            b'"' => self.skip_string(),
            b'{' | b'[' => {
                let mut depth = 0usize;
                loop {
                    match self.peek()? {
                        b'"' => self.skip_string()?,
                        b'{' | b'[' => {
                            depth += 1;
                            self.offset += 1;
                        }
                        b'}' | b']' => {
                            depth -= 1;
                            self.offset += 1;
                            if depth == 0 {
                                return Some(());
                            }
                        }
                        _ => self.offset += 1,
                    }
                }
            }
            _ => {
                let start = self.offset;
                while self
                    .peek()
                    .is_some_and(|b| !matches!(b, b',' | b'}' | b']' | b' ' | b'\t' | b'\n' | b'\r'))
                {
                    self.offset += 1;
                }
                (self.offset > start).then_some(())
            }
        }
    }

    /// Skips a string, cursor on its opening quote. Bytes of multi-byte characters never equal
    /// `"` or `\`, so a byte scan is exact.
    fn skip_string(&mut self) -> Option<()> {
        self.expect(b'"')?;
        loop {
            match self.peek()? {
                b'\\' => self.offset += 2,
                b'"' => {
                    self.offset += 1;
                    return Some(());
                }
                _ => self.offset += 1,
            }
        }
    }

    /// Reads and unescapes a string, cursor on its opening quote.
    fn read_string(&mut self) -> Option<String> {
        let start = self.offset + 1;
        self.skip_string()?;
        let raw = std::str::from_utf8(self.bytes.get(start..self.offset - 1)?).ok()?;
        if !raw.contains('\\') {
            return Some(raw.to_owned());
        }
        let mut decoded = String::with_capacity(raw.len());
        let mut chars = raw.chars();
        let mut utf16 = Vec::new();
        while let Some(c) = chars.next() {
            if c != '\\' {
                decoded.push(c);
                continue;
            }
            let escaped = chars.next()?;
            if escaped != 'u' {
                utf16.clear();
            }
            match escaped {
                '"' => decoded.push('"'),
                '\\' => decoded.push('\\'),
                '/' => decoded.push('/'),
                'b' => decoded.push('\u{8}'),
                'f' => decoded.push('\u{c}'),
                'n' => decoded.push('\n'),
                'r' => decoded.push('\r'),
                't' => decoded.push('\t'),
                'u' => {
                    let hex: String = chars.by_ref().take(4).collect();
                    let unit = u16::from_str_radix(&hex, 16).ok()?;
                    utf16.push(unit);
                    // A high surrogate waits for its low half.
                    if !(0xD800..0xDC00).contains(&unit) {
                        decoded.extend(
                            char::decode_utf16(utf16.drain(..))
                                .map(|c| c.unwrap_or(char::REPLACEMENT_CHARACTER)),
                        );
                    }
                }
                _ => return None,
            }
        }
        Some(decoded)
    }
}

// ---------------------------------------------------------------------------------------------
// Parsing.

fn deserialize(text: &str, origin: &Path) -> Result<ScenarioFile, ScenarioError> {
    let mut deserializer = serde_json::Deserializer::from_str(text);
    let file: ScenarioFile = serde_path_to_error::deserialize(&mut deserializer)
        .map_err(|error| serde_error(text, origin, FieldPath::from_serde(error.path()), error.inner()))?;
    deserializer
        .end()
        .map_err(|error| serde_error(text, origin, FieldPath::default(), &error))?;
    Ok(file)
}

fn serde_error(text: &str, origin: &Path, field: FieldPath, error: &serde_json::Error) -> ScenarioError {
    let offset = offset_of_serde_position(text, error.line(), error.column());
    let mut position = position_of_offset(text, offset);
    let message = error.to_string();
    let suffix = format!(" at line {} column {}", error.line(), error.column());
    let message = message.strip_suffix(&suffix).unwrap_or(&message).to_owned();
    let kind = match error.classify() {
        serde_json::error::Category::Data => ScenarioErrorKind::Schema(message),
        serde_json::error::Category::Io => ScenarioErrorKind::Io(message),
        serde_json::error::Category::Syntax | serde_json::error::Category::Eof => {
            if let Some(start) = infinite_number_at(text, offset) {
                position = position_of_offset(text, start);
                ScenarioErrorKind::NotFinite
            } else if serde_json::from_str::<IgnoredAny>(text).is_ok() {
                // serde_json reports some shape mismatches of well-formed text as syntax.
                ScenarioErrorKind::Schema(message)
            } else {
                ScenarioErrorKind::Syntax(message)
            }
        }
    };
    ScenarioError {
        file: origin.to_path_buf(),
        line: position.0,
        column: position.1,
        field: field.to_string(),
        kind,
    }
}

/// Start offset of the number literal around byte `offset` when it overflows `f64`: serde_json
/// rejects such numbers ("number out of range") before any visitor sees them.
fn infinite_number_at(text: &str, offset: usize) -> Option<usize> {
    let bytes = text.as_bytes();
    let is_number_byte = |b: &u8| b.is_ascii_digit() || matches!(b, b'+' | b'-' | b'.' | b'e' | b'E');
    if !bytes.get(offset).is_some_and(is_number_byte) {
        return None;
    }
    let start = bytes[..offset]
        .iter()
        .rposition(|b| !is_number_byte(b))
        .map_or(0, |i| i + 1);
    let end = bytes[offset..]
        .iter()
        .position(|b| !is_number_byte(b))
        .map_or(bytes.len(), |i| offset + i);
    let value: f64 = text.get(start..end)?.parse().ok()?;
    (!value.is_finite()).then_some(start)
}

// ---------------------------------------------------------------------------------------------
// Validation.

/// Checks a parsed file and builds the world; every error is placed in `text`.
struct Checker<'a> {
    text: &'a str,
    origin: &'a Path,
}

impl Checker<'_> {
    fn error(&self, field: &FieldPath, kind: ScenarioErrorKind) -> ScenarioError {
        let (line, column) = locate_nearest(self.text, &field.0);
        ScenarioError {
            file: self.origin.to_path_buf(),
            line,
            column,
            field: field.to_string(),
            kind,
        }
    }

    fn world(&self, file: &ScenarioFile) -> Result<World, ScenarioError> {
        let root = FieldPath::default();
        let map = self.map(&file.map, &root.key("map"))?;
        let walls = file
            .walls
            .iter()
            .enumerate()
            .map(|(i, wall)| self.wall(wall, &map, &root.key("walls").index(i)))
            .collect::<Result<Vec<_>, _>>()?;
        let objects = self.objects(&file.objects, &map, &root.key("objects"))?;
        let ids: BTreeMap<&str, ObjectIndex> = objects
            .iter()
            .enumerate()
            .map(|(i, object)| (object.id.as_str(), i))
            .collect();
        let robot = self.robot(&file.robot, &map, &ids, &root.key("robot"))?;
        let task = self.task(&file.task, &map, &ids, &root.key("task"))?;
        let knowledge = self.knowledge(file.knowledge.as_deref(), &root.key("knowledge"))?;
        let world = World {
            name: file.name.clone(),
            map,
            walls,
            objects,
            robot,
            task,
            knowledge,
        };
        self.goal_clear(&world, &root.key("task").key("goal"))?;
        self.footprint_clear(&world, &root.key("robot").key("pose"))?;
        Ok(world)
    }

    fn finite(&self, values: &[f64], field: &FieldPath) -> Result<(), ScenarioError> {
        match values.iter().position(|value| !value.is_finite()) {
            Some(i) => Err(self.error(&field.index(i), ScenarioErrorKind::NotFinite)),
            None => Ok(()),
        }
    }

    fn point(&self, values: &Fixed<f64, 2>, field: &FieldPath) -> Result<Point, ScenarioError> {
        self.finite(&values.0, field)?;
        Ok(Point::new(values.0[0], values.0[1]))
    }

    fn pose(&self, values: &Fixed<f64, 3>, field: &FieldPath) -> Result<Pose, ScenarioError> {
        self.finite(&values.0, field)?;
        Ok(Pose::new(values.0[0], values.0[1], values.0[2]))
    }

    fn positive(&self, value: f64, field: &FieldPath) -> Result<f64, ScenarioError> {
        if !value.is_finite() {
            return Err(self.error(field, ScenarioErrorKind::NotFinite));
        }
        if value <= 0.0 {
            return Err(self.error(field, ScenarioErrorKind::NonPositiveSize { value }));
        }
        Ok(value)
    }

    fn in_unit_interval(&self, value: f64, field: &FieldPath) -> Result<f64, ScenarioError> {
        if !value.is_finite() {
            return Err(self.error(field, ScenarioErrorKind::NotFinite));
        }
        if !(0.0..=1.0).contains(&value) {
            let kind = ScenarioErrorKind::OutOfRange {
                value,
                min: 0.0,
                max: 1.0,
            };
            return Err(self.error(field, kind));
        }
        Ok(value)
    }

    fn not_empty<'s>(&self, value: &'s str, field: &FieldPath) -> Result<&'s str, ScenarioError> {
        if value.is_empty() {
            return Err(self.error(field, ScenarioErrorKind::Empty));
        }
        Ok(value)
    }

    fn inside_map(
        &self,
        map: &Aabb,
        point: &Point,
        what: &'static str,
        field: &FieldPath,
    ) -> Result<(), ScenarioError> {
        if !map.contains_within(point, 0.0) {
            let kind = ScenarioErrorKind::OutsideMap {
                what,
                point: [point.x, point.y],
            };
            return Err(self.error(field, kind));
        }
        Ok(())
    }

    fn reference(
        &self,
        id: &str,
        ids: &BTreeMap<&str, ObjectIndex>,
        field: &FieldPath,
    ) -> Result<ObjectIndex, ScenarioError> {
        ids.get(id)
            .copied()
            .ok_or_else(|| self.error(field, ScenarioErrorKind::UnknownReference { id: id.to_owned() }))
    }

    fn map(&self, file: &MapFile, field: &FieldPath) -> Result<Aabb, ScenarioError> {
        let min = self.point(&file.min, &field.key("min"))?;
        let max = self.point(&file.max, &field.key("max"))?;
        if !(min.x < max.x && min.y < max.y) {
            let kind = ScenarioErrorKind::EmptyMap {
                min: file.min.0,
                max: file.max.0,
            };
            return Err(self.error(&field.key("max"), kind));
        }
        Ok(Aabb { min, max })
    }

    fn wall(&self, file: &WallFile, map: &Aabb, field: &FieldPath) -> Result<Wall, ScenarioError> {
        let from = self.point(&file.from, &field.key("from"))?;
        let to = self.point(&file.to, &field.key("to"))?;
        self.inside_map(map, &from, "wall end", &field.key("from"))?;
        self.inside_map(map, &to, "wall end", &field.key("to"))?;
        if (to - from).norm() <= 0.0 {
            return Err(self.error(&field.key("to"), ScenarioErrorKind::ZeroLengthWall));
        }
        let thickness = self.positive(file.thickness, &field.key("thickness"))?;
        Ok(Wall { from, to, thickness })
    }

    fn shape(&self, file: &ShapeFile, field: &FieldPath) -> Result<Shape, ScenarioError> {
        match (&file.rect, file.circle) {
            (Some(rect), None) => {
                let rect_field = field.key("rect");
                self.finite(&rect.0, &rect_field)?;
                Ok(Shape::Rect {
                    length: self.positive(rect.0[0], &rect_field.index(0))?,
                    width: self.positive(rect.0[1], &rect_field.index(1))?,
                })
            }
            (None, Some(radius)) => Ok(Shape::Circle {
                radius: self.positive(radius, &field.key("circle"))?,
            }),
            _ => Err(self.error(
                field,
                ScenarioErrorKind::Schema(
                    "a shape is either {\"rect\": [length, width]} or {\"circle\": radius}".to_owned(),
                ),
            )),
        }
    }

    fn objects(
        &self,
        files: &[ObjectFile],
        map: &Aabb,
        field: &FieldPath,
    ) -> Result<Vec<Object>, ScenarioError> {
        let mut ids: BTreeMap<&str, ObjectIndex> = BTreeMap::new();
        for (i, file) in files.iter().enumerate() {
            let object_field = field.index(i);
            let id = self.not_empty(&file.id, &object_field.key("id"))?;
            self.not_empty(&file.label, &object_field.key("label"))?;
            if let Some(&first) = ids.get(id) {
                let kind = ScenarioErrorKind::DuplicateId {
                    id: id.to_owned(),
                    first,
                };
                return Err(self.error(&object_field.key("id"), kind));
            }
            ids.insert(id, i);
        }

        let mut poses = Vec::with_capacity(files.len());
        let mut shapes = Vec::with_capacity(files.len());
        let mut seated_on = Vec::with_capacity(files.len());
        let mut on = Vec::with_capacity(files.len());
        for (i, file) in files.iter().enumerate() {
            let object_field = field.index(i);
            let pose = match &file.pose {
                Some(values) => {
                    let pose_field = object_field.key("pose");
                    let pose = self.pose(values, &pose_field)?;
                    self.inside_map(map, &pose.position, "object position", &pose_field)?;
                    Some(pose)
                }
                None if file.on.is_none() => {
                    return Err(self.error(&object_field, ScenarioErrorKind::MissingPose));
                }
                None => None,
            };
            let shape = match &file.shape {
                Some(shape) => Some(self.shape(shape, &object_field.key("shape"))?),
                None => None,
            };
            let chair = match &file.seated_on {
                Some(id) => {
                    let seated_field = object_field.key("seated_on");
                    let chair = self.reference(id, &ids, &seated_field)?;
                    if chair == i {
                        let kind = ScenarioErrorKind::ReferenceCycle { id: id.clone() };
                        return Err(self.error(&seated_field, kind));
                    }
                    Some(chair)
                }
                None => None,
            };
            let support = match &file.on {
                Some(id) => Some(self.reference(id, &ids, &object_field.key("on"))?),
                None => None,
            };
            poses.push(pose);
            shapes.push(shape);
            seated_on.push(chair);
            on.push(support);
        }

        // An `on` chain longer than the object count has come round to an object twice.
        for (i, file) in files.iter().enumerate() {
            let mut current = i;
            for _ in 0..files.len() {
                match on[current] {
                    Some(support) if support == i => {
                        let id = file.on.clone().unwrap_or_default();
                        let kind = ScenarioErrorKind::ReferenceCycle { id };
                        return Err(self.error(&field.index(i).key("on"), kind));
                    }
                    Some(support) => current = support,
                    None => break,
                }
            }
        }

        let mut objects = Vec::with_capacity(files.len());
        for (i, file) in files.iter().enumerate() {
            // Without cycles, every chain ends at an object with a pose (objects without one
            // stand `on` another, as checked above).
            let mut current = i;
            let pose = loop {
                match (poses[current], on[current]) {
                    (Some(pose), _) => break pose,
                    (None, Some(support)) => current = support,
                    (None, None) => {
                        return Err(self.error(&field.index(current), ScenarioErrorKind::MissingPose))
                    }
                }
            };
            objects.push(Object {
                id: file.id.clone(),
                label: file.label.clone(),
                pose,
                shape: shapes[i],
                seated_on: seated_on[i],
                on: on[i],
            });
        }
        Ok(objects)
    }

    fn robot(
        &self,
        file: &RobotFile,
        map: &Aabb,
        ids: &BTreeMap<&str, ObjectIndex>,
        field: &FieldPath,
    ) -> Result<Robot, ScenarioError> {
        let footprint = self.shape(&file.footprint, &field.key("footprint"))?;
        let mut subsystems = BTreeSet::new();
        for (i, name) in file.subsystems.iter().enumerate() {
            let subsystem = Subsystem::from_name(name).ok_or_else(|| {
                let kind = ScenarioErrorKind::UnknownSubsystem { name: name.clone() };
                self.error(&field.key("subsystems").index(i), kind)
            })?;
            subsystems.insert(subsystem);
        }
        let actions = match &file.actions {
            Some(labels) => {
                let mut actions = BTreeSet::new();
                for (i, label) in labels.iter().enumerate() {
                    actions.insert(self.not_empty(label, &field.key("actions").index(i))?.to_owned());
                }
                Some(actions)
            }
            None => None,
        };
        let pose_field = field.key("pose");
        let pose = self.pose(&file.pose, &pose_field)?;
        self.inside_map(map, &pose.position, "robot position", &pose_field)?;
        let holding = match &file.holding {
            Some(id) => Some(self.reference(id, ids, &field.key("holding"))?),
            None => None,
        };
        Ok(Robot {
            footprint,
            subsystems,
            actions,
            pose,
            holding,
        })
    }

    fn task(
        &self,
        file: &TaskFile,
        map: &Aabb,
        ids: &BTreeMap<&str, ObjectIndex>,
        field: &FieldPath,
    ) -> Result<Task, ScenarioError> {
        let goal = match &file.goal {
            Some(values) => {
                let goal_field = field.key("goal");
                let goal = self.point(values, &goal_field)?;
                self.inside_map(map, &goal, "goal", &goal_field)?;
                Some(goal)
            }
            None => None,
        };
        let mut goal_scene = Vec::new();
        for (i, fact) in file.goal_scene.iter().flatten().enumerate() {
            let fact_field = field.key("goal_scene").index(i);
            for (j, part) in fact.0.iter().enumerate() {
                self.not_empty(part, &fact_field.index(j))?;
            }
            let [subject, relation, object] = fact.0.clone();
            goal_scene.push(GoalFact {
                subject,
                relation,
                object,
            });
        }
        let approach = match &file.approach {
            Some(approach) => Some(self.approach(approach, ids, &field.key("approach"))?),
            None => None,
        };
        if goal.is_none() && goal_scene.is_empty() && approach.is_none() {
            return Err(self.error(field, ScenarioErrorKind::EmptyTask));
        }
        Ok(Task {
            goal,
            goal_scene,
            approach,
        })
    }

    fn approach(
        &self,
        file: &ApproachFile,
        ids: &BTreeMap<&str, ObjectIndex>,
        field: &FieldPath,
    ) -> Result<ApproachTask, ScenarioError> {
        let people_field = field.key("people");
        if file.people.is_empty() {
            return Err(self.error(&people_field, ScenarioErrorKind::Empty));
        }
        let people = file
            .people
            .iter()
            .enumerate()
            .map(|(i, id)| self.reference(id, ids, &people_field.index(i)))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(ApproachTask {
            people,
            voice_importance: self.in_unit_interval(file.voice_importance, &field.key("voice_importance"))?,
            reliability: self.in_unit_interval(file.reliability, &field.key("reliability"))?,
        })
    }

    fn knowledge(
        &self,
        knowledge: Option<&str>,
        field: &FieldPath,
    ) -> Result<KnowledgeChoice, ScenarioError> {
        Ok(match knowledge {
            None | Some("astron") => KnowledgeChoice::Astron,
            Some("wdag") => KnowledgeChoice::Wdag,
            Some(path) => {
                self.not_empty(path, field)?;
                let folder = self.origin.parent().unwrap_or(Path::new(""));
                KnowledgeChoice::File(folder.join(path))
            }
        })
    }

    /// The goal must not lie inside a wall or an object's shape (an object the robot holds
    /// travels with it and is no obstacle).
    fn goal_clear(&self, world: &World, field: &FieldPath) -> Result<(), ScenarioError> {
        let Some(goal) = world.task.goal else {
            return Ok(());
        };
        let held = world.robot.holding;
        let obstacles = world.obstacles(&world.initial_state(), |i| Some(i) == held);
        match obstacles.iter().find(|o| o.distance_to_point(&goal) <= 0.0) {
            Some(obstacle) => {
                let kind = ScenarioErrorKind::InsideObstacle {
                    point: [goal.x, goal.y],
                    obstacle: world.obstacle_name(obstacle.key),
                };
                Err(self.error(field, kind))
            }
            None => Ok(()),
        }
    }

    /// The robot's footprint disc at its start must stay inside the map and off every obstacle
    /// except the object it holds. Touching counts as clear, as in
    /// [`CollisionWorld::point_free`](crate::geometry::CollisionWorld::point_free).
    fn footprint_clear(&self, world: &World, field: &FieldPath) -> Result<(), ScenarioError> {
        let radius = world.robot.radius();
        let position = world.robot.pose.position;
        let held = world.robot.holding;
        let collision_world = crate::geometry::CollisionWorld::new(
            world.map,
            world.obstacles(&world.initial_state(), |i| Some(i) == held),
        );
        let blocker = if collision_world.border_clearance(&position) < radius {
            Some(ObstacleKey::Border)
        } else {
            collision_world
                .obstacles
                .iter()
                .find(|o| o.distance_to_point(&position) < radius)
                .map(|o| o.key)
        };
        match blocker {
            Some(key) => {
                let kind = ScenarioErrorKind::FootprintCollides {
                    radius,
                    obstacle: world.obstacle_name(key),
                };
                Err(self.error(field, kind))
            }
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The example of DESIGN.md §4, verbatim.
    const CAFE: &str = r#"{
  "name": "cafe-env3",
  "map": { "min": [-3.0, -1.0], "max": [3.0, 7.0] },
  "walls": [ { "from": [0.0, 2.0], "to": [1.5, 2.0] } ],
  "objects": [
    { "id": "table1",  "label": "table",  "pose": [0.0, 3.0, 0.0], "shape": { "rect": [1.2, 0.8] } },
    { "id": "chair1",  "label": "chair",  "pose": [1.0, 3.0, 0.0], "shape": { "rect": [0.45, 0.45] } },
    { "id": "person1", "label": "person", "pose": [1.0, 3.0, 3.14], "shape": { "circle": 0.25 }, "seated_on": "chair1" },
    { "id": "bottle1", "label": "bottle", "on": "table1" }
  ],
  "robot": { "footprint": { "circle": 0.22 }, "subsystems": ["mobile_base", "speaker", "manipulator"],
             "pose": [0.5, 0.0, 1.57], "holding": null },
  "task": { "goal": [2.0, 6.0] }
}"#;

    const ORIGIN: &str = "fixtures/scenarios/cafe.json";

    fn parse(text: &str) -> Result<World, ScenarioError> {
        parse_scenario(text, Path::new(ORIGIN))
    }

    /// The cafe scenario with one replacement, which must apply exactly once.
    fn cafe_with(from: &str, to: &str) -> String {
        assert_eq!(
            CAFE.matches(from).count(),
            1,
            "`{from}` must occur once in the example"
        );
        CAFE.replace(from, to)
    }

    fn parse_error(text: &str) -> ScenarioError {
        match parse(text) {
            Ok(_) => panic!("the scenario should have been rejected"),
            Err(error) => error,
        }
    }

    fn assert_at(error: &ScenarioError, line: usize, column: usize, field: &str) {
        assert_eq!(
            (error.line, error.column, error.field.as_str()),
            (line, column, field),
            "{error}"
        );
        assert_eq!(error.file, Path::new(ORIGIN));
    }

    fn key(key: &str) -> PathSegment {
        PathSegment::Key(key.to_owned())
    }

    fn index(index: usize) -> PathSegment {
        PathSegment::Index(index)
    }

    #[test]
    #[allow(clippy::approx_constant)] // 3.14 is the example file's yaw, not an attempt at π.
    fn design_example_loads_with_counts_and_poses_works() {
        let world = parse(CAFE).unwrap();
        assert_eq!(world.name, "cafe-env3");
        assert_eq!(world.map.min, Point::new(-3.0, -1.0));
        assert_eq!(world.map.max, Point::new(3.0, 7.0));
        assert_eq!(world.walls.len(), 1);
        assert_eq!(world.walls[0].thickness, DEFAULT_WALL_THICKNESS);
        assert_eq!(world.objects.len(), 4);
        assert_eq!(world.objects[0].pose, Pose::new(0.0, 3.0, 0.0));
        assert_eq!(
            world.objects[0].shape,
            Some(Shape::Rect {
                length: 1.2,
                width: 0.8
            })
        );
        assert_eq!(world.objects[2].pose, Pose::new(1.0, 3.0, 3.14));
        assert_eq!(world.objects[2].shape, Some(Shape::Circle { radius: 0.25 }));
        assert_eq!(world.objects[2].seated_on, Some(1));
        assert_eq!(world.robot.subsystems.len(), 3);
        assert!(world.robot.subsystems.contains(&Subsystem::Manipulator));
        assert_eq!(world.robot.actions, None);
        assert_eq!(world.robot.pose, Pose::new(0.5, 0.0, 1.57));
        assert_eq!(world.robot.holding, None);
        assert_eq!(world.task.goal, Some(Point::new(2.0, 6.0)));
        assert!(world.task.goal_scene.is_empty());
        assert_eq!(world.task.approach, None);
        assert_eq!(world.knowledge, KnowledgeChoice::Astron);
    }

    #[test]
    fn bottle_on_table_without_pose_takes_table_pose_works() {
        let world = parse(CAFE).unwrap();
        let bottle = &world.objects[3];
        assert_eq!(bottle.on, Some(0));
        assert_eq!(bottle.pose, world.objects[0].pose);
        assert_eq!(bottle.shape, None);
    }

    #[test]
    fn optional_fields_parse_into_world_works() {
        let text = cafe_with(
            r#""task": { "goal": [2.0, 6.0] }"#,
            r#""task": { "goal_scene": [["bottle1", "on", "chair1"]],
            "approach": { "people": ["person1"], "voice_importance": 0.9 } },
  "knowledge": "../knowledge/cafe.json""#,
        );
        let text = text.replace(
            r#""holding": null"#,
            r#""holding": "bottle1", "actions": ["movement"]"#,
        );
        let world = parse(&text).unwrap();
        assert_eq!(world.robot.holding, Some(3));
        assert_eq!(world.robot.actions, Some(BTreeSet::from(["movement".to_owned()])));
        assert!(world.robot.may_use("movement") && !world.robot.may_use("speech1"));
        assert_eq!(world.task.goal, None);
        assert_eq!(
            world.task.goal_scene,
            vec![GoalFact {
                subject: "bottle1".to_owned(),
                relation: "on".to_owned(),
                object: "chair1".to_owned(),
            }]
        );
        let approach = world.task.approach.unwrap();
        assert_eq!(approach.people, vec![2]);
        assert_eq!(approach.voice_importance, 0.9);
        assert_eq!(approach.reliability, DEFAULT_RELIABILITY);
        assert_eq!(
            world.knowledge,
            KnowledgeChoice::File(PathBuf::from("fixtures/scenarios/../knowledge/cafe.json"))
        );
    }

    #[test]
    fn built_in_knowledge_names_parse_works() {
        let text = cafe_with(
            r#""name": "cafe-env3","#,
            r#""name": "cafe-env3", "knowledge": "wdag","#,
        );
        assert_eq!(parse(&text).unwrap().knowledge, KnowledgeChoice::Wdag);
        let text = cafe_with(
            r#""name": "cafe-env3","#,
            r#""name": "cafe-env3", "knowledge": "astron","#,
        );
        assert_eq!(parse(&text).unwrap().knowledge, KnowledgeChoice::Astron);
    }

    #[test]
    fn malformed_json_reports_line_and_column_fails() {
        // The comma after the wall list is missing; serde_json notices at the next key.
        let error = parse_error(&cafe_with(r#""to": [1.5, 2.0] } ],"#, r#""to": [1.5, 2.0] } ]"#));
        assert!(matches!(&error.kind, ScenarioErrorKind::Syntax(m) if m == "expected `,` or `}`"));
        assert_eq!((error.line, error.column), (5, 3));
        assert_eq!(
            error.to_string(),
            "fixtures/scenarios/cafe.json:5:3: malformed JSON: expected `,` or `}`"
        );
    }

    #[test]
    fn truncated_file_reports_end_fails() {
        let error = parse_error("{\n  \"name\": \"x\",\n  ");
        assert!(matches!(&error.kind, ScenarioErrorKind::Syntax(m) if m.starts_with("EOF")));
        assert_eq!((error.line, error.column), (3, 2));
    }

    #[test]
    fn trailing_text_after_document_fails() {
        let error = parse_error(&format!("{CAFE}\nx"));
        assert!(matches!(&error.kind, ScenarioErrorKind::Syntax(m) if m == "trailing characters"));
        assert_at(&error, 15, 1, "");
    }

    #[test]
    fn unknown_top_level_field_names_field_and_position_fails() {
        let error = parse_error(&cafe_with(
            r#""name": "cafe-env3","#,
            r#""name": "cafe-env3", "colour": 1,"#,
        ));
        assert!(
            matches!(&error.kind, ScenarioErrorKind::Schema(m) if m.starts_with("unknown field `colour`"))
        );
        // serde_json points at the closing quote of the key.
        assert_at(&error, 2, 31, "colour");
    }

    #[test]
    fn unknown_nested_field_names_field_and_position_fails() {
        let error = parse_error(&cafe_with(
            r#""label": "bottle", "on""#,
            r#""label": "bottle", "colour": "green", "on""#,
        ));
        assert!(
            matches!(&error.kind, ScenarioErrorKind::Schema(m) if m.starts_with("unknown field `colour`"))
        );
        assert_at(&error, 9, 50, "objects[3].colour");

        let error = parse_error(&cafe_with(r#"{ "circle": 0.22 }"#, r#"{ "square": 0.22 }"#));
        assert!(
            matches!(&error.kind, ScenarioErrorKind::Schema(m) if m.starts_with("unknown field `square`"))
        );
        assert_at(&error, 11, 36, "robot.footprint.square");
    }

    #[test]
    fn missing_field_names_enclosing_object_fails() {
        let error = parse_error(&cafe_with(r#""label": "bottle", "#, ""));
        assert!(matches!(&error.kind, ScenarioErrorKind::Schema(m) if m == "missing field `label`"));
        // serde_json notices at the closing brace of the object.
        assert_at(&error, 9, 39, "objects[3]");
    }

    #[test]
    fn wrong_type_names_field_fails() {
        let error = parse_error(&cafe_with("[0.5, 0.0, 1.57]", r#"[0.5, "0.0", 1.57]"#));
        assert!(matches!(&error.kind, ScenarioErrorKind::Schema(m) if m.starts_with("invalid type: string")));
        assert_at(&error, 12, 32, "robot.pose[1]");
    }

    #[test]
    fn pose_with_wrong_length_fails() {
        let error = parse_error(&cafe_with("[0.5, 0.0, 1.57]", "[0.5, 0.0, 1.57, 2.0]"));
        assert_eq!(
            error.kind,
            ScenarioErrorKind::Schema("invalid length 4, expected an array of 3 elements".to_owned())
        );
        assert_at(&error, 12, 42, "robot.pose");

        let error = parse_error(&cafe_with("[0.5, 0.0, 1.57]", "[0.5, 0.0]"));
        assert_eq!(
            error.kind,
            ScenarioErrorKind::Schema("invalid length 2, expected an array of 3 elements".to_owned())
        );
        assert_at(&error, 12, 31, "robot.pose");
    }

    #[test]
    fn shape_with_two_kinds_fails() {
        let error = parse_error(&cafe_with(
            r#"{ "circle": 0.22 }"#,
            r#"{ "circle": 0.22, "rect": [1, 1] }"#,
        ));
        assert!(matches!(&error.kind, ScenarioErrorKind::Schema(m) if m.starts_with("a shape is either")));
        assert_at(&error, 11, 27, "robot.footprint");
    }

    #[test]
    fn huge_exponent_is_not_finite_fails() {
        let error = parse_error(&cafe_with("[0.0, 3.0, 0.0]", "[0.0, 3e999, 0.0]"));
        assert_eq!(error.kind, ScenarioErrorKind::NotFinite);
        assert_at(&error, 6, 57, "objects[0].pose[1]");
    }

    #[test]
    fn duplicate_id_names_second_object_fails() {
        let error = parse_error(&cafe_with(r#""id": "chair1""#, r#""id": "table1""#));
        assert_eq!(
            error.kind,
            ScenarioErrorKind::DuplicateId {
                id: "table1".to_owned(),
                first: 0
            }
        );
        assert_at(&error, 7, 13, "objects[1].id");
    }

    #[test]
    fn unknown_reference_names_field_fails() {
        let error = parse_error(&cafe_with(r#""seated_on": "chair1""#, r#""seated_on": "chair9""#));
        assert_eq!(
            error.kind,
            ScenarioErrorKind::UnknownReference {
                id: "chair9".to_owned()
            }
        );
        assert_at(&error, 8, 111, "objects[2].seated_on");

        let error = parse_error(&cafe_with(r#""holding": null"#, r#""holding": "cup1""#));
        assert_eq!(
            error.kind,
            ScenarioErrorKind::UnknownReference {
                id: "cup1".to_owned()
            }
        );
        assert_at(&error, 12, 51, "robot.holding");

        let error = parse_error(&cafe_with(
            r#""goal": [2.0, 6.0]"#,
            r#""approach": { "people": ["person1", "person2"], "voice_importance": 0.1 }"#,
        ));
        assert_eq!(
            error.kind,
            ScenarioErrorKind::UnknownReference {
                id: "person2".to_owned()
            }
        );
        assert_at(&error, 13, 49, "task.approach.people[1]");
    }

    #[test]
    fn object_on_itself_is_a_cycle_fails() {
        let error = parse_error(&cafe_with(r#""on": "table1""#, r#""on": "bottle1""#));
        assert_eq!(
            error.kind,
            ScenarioErrorKind::ReferenceCycle {
                id: "bottle1".to_owned()
            }
        );
        assert_at(&error, 9, 49, "objects[3].on");
    }

    #[test]
    fn object_without_pose_fails() {
        let error = parse_error(&cafe_with(r#""pose": [1.0, 3.0, 0.0], "#, ""));
        assert_eq!(error.kind, ScenarioErrorKind::MissingPose);
        assert_at(&error, 7, 5, "objects[1]");
    }

    #[test]
    fn goal_inside_obstacle_names_obstacle_fails() {
        let error = parse_error(&cafe_with("[2.0, 6.0]", "[0.3, 3.1]"));
        assert_eq!(
            error.kind,
            ScenarioErrorKind::InsideObstacle {
                point: [0.3, 3.1],
                obstacle: "table1".to_owned()
            }
        );
        assert_at(&error, 13, 21, "task.goal");

        let error = parse_error(&cafe_with("[2.0, 6.0]", "[1.0, 2.0]"));
        assert_eq!(
            error.kind,
            ScenarioErrorKind::InsideObstacle {
                point: [1.0, 2.0],
                obstacle: "wall 0".to_owned()
            }
        );
    }

    #[test]
    fn goal_outside_map_fails() {
        let error = parse_error(&cafe_with("[2.0, 6.0]", "[9.0, 1.0]"));
        assert_eq!(
            error.kind,
            ScenarioErrorKind::OutsideMap {
                what: "goal",
                point: [9.0, 1.0]
            }
        );
        assert_eq!(
            error.to_string(),
            "fixtures/scenarios/cafe.json:13:21: task.goal: goal (9.00, 1.00) lies outside the map"
        );
    }

    #[test]
    fn robot_outside_map_fails() {
        let error = parse_error(&cafe_with("[0.5, 0.0, 1.57]", "[0.5, -2.0, 1.57]"));
        assert_eq!(
            error.kind,
            ScenarioErrorKind::OutsideMap {
                what: "robot position",
                point: [0.5, -2.0]
            }
        );
        assert_at(&error, 12, 22, "robot.pose");
    }

    #[test]
    fn unknown_subsystem_names_index_fails() {
        let error = parse_error(&cafe_with(r#""manipulator"]"#, r#""manipulator", "jetpack"]"#));
        assert_eq!(
            error.kind,
            ScenarioErrorKind::UnknownSubsystem {
                name: "jetpack".to_owned()
            }
        );
        assert_at(&error, 11, 103, "robot.subsystems[3]");
    }

    #[test]
    fn negative_size_names_dimension_fails() {
        let error = parse_error(&cafe_with("[1.2, 0.8]", "[1.2, -0.8]"));
        assert_eq!(error.kind, ScenarioErrorKind::NonPositiveSize { value: -0.8 });
        assert_at(&error, 6, 93, "objects[0].shape.rect[1]");

        let error = parse_error(&cafe_with(r#""circle": 0.22"#, r#""circle": 0"#));
        assert_eq!(error.kind, ScenarioErrorKind::NonPositiveSize { value: 0.0 });
        assert_at(&error, 11, 39, "robot.footprint.circle");

        let error = parse_error(&cafe_with(
            r#""to": [1.5, 2.0] }"#,
            r#""to": [1.5, 2.0], "thickness": -1 }"#,
        ));
        assert_eq!(error.kind, ScenarioErrorKind::NonPositiveSize { value: -1.0 });
        assert_at(&error, 4, 67, "walls[0].thickness");
    }

    #[test]
    fn zero_length_wall_fails() {
        let error = parse_error(&cafe_with("[1.5, 2.0]", "[0.0, 2.0]"));
        assert_eq!(error.kind, ScenarioErrorKind::ZeroLengthWall);
        assert_at(&error, 4, 42, "walls[0].to");
    }

    #[test]
    fn empty_map_fails() {
        let error = parse_error(&cafe_with("[3.0, 7.0]", "[3.0, -1.0]"));
        assert_eq!(
            error.kind,
            ScenarioErrorKind::EmptyMap {
                min: [-3.0, -1.0],
                max: [3.0, -1.0]
            }
        );
        assert_at(&error, 3, 40, "map.max");
    }

    #[test]
    fn footprint_overlapping_table_fails() {
        // 0.5 m from the table's edge at y = 2.6 would be clear; 0.1 m is not.
        let error = parse_error(&cafe_with("[0.5, 0.0, 1.57]", "[-0.5, 2.5, 1.57]"));
        assert_eq!(
            error.kind,
            ScenarioErrorKind::FootprintCollides {
                radius: 0.22,
                obstacle: "table1".to_owned()
            }
        );
        assert_at(&error, 12, 22, "robot.pose");
        assert_eq!(
            error.to_string(),
            "fixtures/scenarios/cafe.json:12:22: robot.pose: the robot's footprint (a disc of radius \
             0.22 m) at its start overlaps table1"
        );
        assert!(parse(&cafe_with("[0.5, 0.0, 1.57]", "[-0.5, 2.1, 1.57]")).is_ok());
    }

    #[test]
    fn footprint_leaving_map_fails() {
        let error = parse_error(&cafe_with("[0.5, 0.0, 1.57]", "[0.5, -0.9, 1.57]"));
        assert_eq!(
            error.kind,
            ScenarioErrorKind::FootprintCollides {
                radius: 0.22,
                obstacle: "the map border".to_owned()
            }
        );
        assert_at(&error, 12, 22, "robot.pose");
    }

    #[test]
    fn footprint_over_held_object_works() {
        // A bottle with a shape of its own, held by the robot and placed at the robot.
        let text = cafe_with(
            r#"{ "id": "bottle1", "label": "bottle", "on": "table1" }"#,
            r#"{ "id": "bottle1", "label": "bottle", "pose": [0.5, 0.0, 0.0], "shape": { "circle": 0.04 } }"#,
        );
        let text = text.replace(r#""holding": null"#, r#""holding": "bottle1""#);
        assert_eq!(parse(&text).unwrap().robot.holding, Some(3));
        let error = parse_error(&text.replace(r#""holding": "bottle1""#, r#""holding": null"#));
        assert_eq!(
            error.kind,
            ScenarioErrorKind::FootprintCollides {
                radius: 0.22,
                obstacle: "bottle1".to_owned()
            }
        );
    }

    #[test]
    fn voice_importance_outside_unit_interval_fails() {
        let error = parse_error(&cafe_with(
            r#""goal": [2.0, 6.0]"#,
            r#""approach": { "people": ["person1"], "voice_importance": 1.5 }"#,
        ));
        assert_eq!(
            error.kind,
            ScenarioErrorKind::OutOfRange {
                value: 1.5,
                min: 0.0,
                max: 1.0
            }
        );
        assert_at(&error, 13, 70, "task.approach.voice_importance");
    }

    #[test]
    fn empty_task_fails() {
        let error = parse_error(&cafe_with(r#"{ "goal": [2.0, 6.0] }"#, r#"{ "goal_scene": [] }"#));
        assert_eq!(error.kind, ScenarioErrorKind::EmptyTask);
        assert_at(&error, 13, 11, "task");
    }

    #[test]
    fn empty_id_fails() {
        let error = parse_error(&cafe_with(r#""id": "bottle1""#, r#""id": """#));
        assert_eq!(error.kind, ScenarioErrorKind::Empty);
        assert_at(&error, 9, 13, "objects[3].id");
    }

    #[test]
    fn unreadable_file_reports_no_position_fails() {
        let path = Path::new("fixtures/scenarios/does-not-exist.json");
        let error = load_scenario(path).unwrap_err();
        assert!(matches!(error.kind, ScenarioErrorKind::Io(_)));
        assert_eq!((error.line, error.column, error.field.as_str()), (0, 0, ""));
        assert!(error
            .to_string()
            .starts_with("fixtures/scenarios/does-not-exist.json: cannot read the file: "));
    }

    #[test]
    fn locate_finds_values_through_nesting_works() {
        let text = "{\n  \"a\": [1, [2, 3], {\"b\": [4, 5]}],\n  \"c\": true\n}";
        assert_eq!(locate(text, &[]), Some((1, 1)));
        assert_eq!(locate(text, &[key("a")]), Some((2, 8)));
        assert_eq!(locate(text, &[key("a"), index(0)]), Some((2, 9)));
        assert_eq!(locate(text, &[key("a"), index(1), index(1)]), Some((2, 16)));
        assert_eq!(
            locate(text, &[key("a"), index(2), key("b"), index(1)]),
            Some((2, 30))
        );
        assert_eq!(locate(text, &[key("c")]), Some((3, 8)));
    }

    #[test]
    fn locate_skips_strings_with_escapes_and_brackets_works() {
        let text = r#"{"s": "a \"}] [{\\", "t\"": 1, "u": "x", "n\u0061me": 2}"#;
        assert_eq!(locate(text, &[key("t\"")]), Some((1, 29)));
        assert_eq!(locate(text, &[key("u")]), Some((1, 37)));
        // Keys compare after unescaping, as serde sees them.
        assert_eq!(locate(text, &[key("name")]), Some((1, 55)));
    }

    #[test]
    fn locate_counts_columns_in_characters_works() {
        let text = "{\"é\": \"😀\", \"b\": 1}";
        assert_eq!(locate(text, &[key("b")]), Some((1, 17)));
        let text = "{\"\\ud83d\\ude00\": 7}";
        assert_eq!(locate(text, &[key("😀")]), Some((1, 18)));
    }

    #[test]
    fn locate_tolerates_whitespace_everywhere_works() {
        let text = " \r\n\t{ \"a\"\n :\n\t[ 1 ,\r\n 2 ] } ";
        assert_eq!(locate(text, &[]), Some((2, 2)));
        assert_eq!(locate(text, &[key("a"), index(1)]), Some((5, 2)));
    }

    #[test]
    fn locate_absent_paths_are_none_works() {
        let text = r#"{"a": [1, 2], "b": {}, "c": []}"#;
        assert_eq!(locate(text, &[key("x")]), None);
        assert_eq!(locate(text, &[key("a"), index(2)]), None);
        assert_eq!(locate(text, &[key("a"), key("x")]), None);
        assert_eq!(locate(text, &[key("b"), key("x")]), None);
        assert_eq!(locate(text, &[key("c"), index(0)]), None);
        assert_eq!(locate(text, &[key("a"), index(0), index(0)]), None);
        assert_eq!(locate("", &[]), None);
        assert_eq!(locate("{\"a\": [1, ", &[key("a"), index(5)]), None);
    }

    #[test]
    fn locate_nearest_falls_back_to_parent_works() {
        let text = "{\n  \"task\": { \"goal\": [1, 2] }\n}";
        assert_eq!(
            locate_nearest(text, &[key("task"), key("approach"), key("people")]),
            (2, 11)
        );
        assert_eq!(locate_nearest(text, &[key("robot")]), (1, 1));
        assert_eq!(locate_nearest("", &[key("robot")]), (1, 1));
    }

    /// Byte offset of a 1-based (line, character column) position.
    fn offset_of_position(text: &str, (line, column): (usize, usize)) -> usize {
        let line_start: usize = text.split_inclusive('\n').take(line - 1).map(str::len).sum();
        let within: usize = text[line_start..]
            .chars()
            .take(column - 1)
            .map(char::len_utf8)
            .sum();
        line_start + within
    }

    /// Every path into `value`, with the value found there.
    fn all_paths(
        value: &serde_json::Value,
        prefix: &mut Vec<PathSegment>,
        out: &mut Vec<(Vec<PathSegment>, serde_json::Value)>,
    ) {
        out.push((prefix.clone(), value.clone()));
        match value {
            serde_json::Value::Array(items) => {
                for (i, item) in items.iter().enumerate() {
                    prefix.push(PathSegment::Index(i));
                    all_paths(item, prefix, out);
                    prefix.pop();
                }
            }
            serde_json::Value::Object(members) => {
                for (name, member) in members {
                    prefix.push(PathSegment::Key(name.clone()));
                    all_paths(member, prefix, out);
                    prefix.pop();
                }
            }
            _ => {}
        }
    }

    /// Arbitrary JSON whose strings are full of quotes, escapes, brackets and multi-byte
    /// characters.
    fn json_value() -> impl proptest::strategy::Strategy<Value = serde_json::Value> {
        use proptest::prelude::*;
        let text = "[a-c\"\\\\/\n\t\u{e9}\u{1F600}{}\\[\\],: ]{0,6}";
        let leaf = prop_oneof![
            Just(serde_json::Value::Null),
            any::<bool>().prop_map(serde_json::Value::Bool),
            (-1.0e6..1.0e6f64).prop_map(|x| serde_json::json!(x)),
            any::<i32>().prop_map(|x| serde_json::json!(x)),
            text.prop_map(serde_json::Value::String),
        ];
        leaf.prop_recursive(4, 48, 6, move |inner| {
            prop_oneof![
                proptest::collection::vec(inner.clone(), 0..6).prop_map(serde_json::Value::Array),
                proptest::collection::btree_map(text, inner, 0..6)
                    .prop_map(|members| serde_json::Value::Object(members.into_iter().collect())),
            ]
        })
    }

    proptest::proptest! {
        #[test]
        fn locate_points_at_the_value_at_every_path_works(value in json_value(), pretty in proptest::bool::ANY) {
            let text = if pretty {
                serde_json::to_string_pretty(&value).unwrap()
            } else {
                serde_json::to_string(&value).unwrap()
            };
            // Compare with the text read back: serde_json's float printing does not round-trip.
            let value: serde_json::Value = serde_json::from_str(&text).unwrap();
            let mut paths = Vec::new();
            all_paths(&value, &mut Vec::new(), &mut paths);
            for (path, expected) in paths {
                let position = locate(&text, &path);
                proptest::prop_assert!(position.is_some(), "{:?} not found in {}", path, text);
                let offset = offset_of_position(&text, position.unwrap());
                let found = serde_json::Deserializer::from_str(&text[offset..])
                    .into_iter::<serde_json::Value>()
                    .next()
                    .map(Result::unwrap);
                proptest::prop_assert_eq!(found, Some(expected));
            }
        }
    }

    #[test]
    fn field_path_prints_like_json_path_works() {
        let path = FieldPath::default().key("objects").index(2).key("pose").index(0);
        assert_eq!(path.to_string(), "objects[2].pose[0]");
        assert_eq!(FieldPath::default().to_string(), "");
    }
}
