//! Scenario files (DESIGN.md §4): strict parsing and validation into a [`World`].
//!
//! Parsing is strict: every object of the file rejects unknown fields, fixed-size arrays reject
//! any other length, and a shape names exactly one of `rect` or `circle`. Validation then checks
//! what the types cannot: finite numbers, positive sizes, unique ids, references that resolve,
//! goal-scene facts whose relation and names are known, a robot and a goal inside the map, a goal
//! outside every obstacle, and a robot footprint that starts clear of every obstacle.
//!
//! Every size is bounded ([`crate::limits`]): the file's bytes, the map's coordinates, sides and
//! area, the counts of walls, objects and goal facts, each size, and the total length of
//! outlines the movement graph samples.
//!
//! Every error names the file, the 1-based line and column of the offending value and its field
//! path (`objects[2].pose`), so a person can fix the file without reading this code. Syntax and
//! schema errors carry the position where serde_json noticed the problem (the closing quote of an
//! unknown key, the closing brace of an object that misses a field). serde keeps no spans, so
//! errors found after parsing are placed by a small scanner over the (by then known valid) JSON
//! text at the start of the offending value, or of its nearest enclosing value present in the
//! file. Columns count characters, not bytes.
//!
//! This file reads and parses; `error.rs` holds the error types, `schema.rs` the serde types,
//! `check.rs` the validation. Where a value is in the text comes from [`crate::json_span`],
//! shared with the knowledge files. Children import only their siblings, never this file, so no
//! two files import each other.

use std::path::Path;

use serde::de::IgnoredAny;

use crate::input_file::read_limited;
use crate::json_span::{offset_of_serde_position, position_of_offset, FieldPath};
use crate::limits::MAX_SCENARIO_BYTES;
use crate::world::World;

mod check;
mod error;
mod schema;
#[cfg(test)]
mod tests;

pub use error::{ScenarioError, ScenarioErrorKind};
pub use schema::DEFAULT_RELIABILITY;

use check::Checker;
use schema::ScenarioFile;

/// Reads and validates the scenario file at `path`: a regular file of at most
/// [`MAX_SCENARIO_BYTES`] ([`read_limited`]: a FIFO or a device is refused unopened).
///
/// A knowledge file the scenario names is resolved relative to the scenario's folder.
pub fn load_scenario(path: &Path) -> Result<World, ScenarioError> {
    let bytes = read_limited(path, MAX_SCENARIO_BYTES).map_err(|error| ScenarioError {
        file: path.to_path_buf(),
        line: 0,
        column: 0,
        field: String::new(),
        kind: ScenarioErrorKind::File(error),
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
