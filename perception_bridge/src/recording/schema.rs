//! The layout of each topic's record, written down once and rendered twice: as the postcard
//! schema text of a recording's MCAP schema records, and as the JSON schema of an export.
//!
//! The shapes mirror the serde records in [`super::codec`] field by field; the tests decode
//! postcard bytes by walking a shape and check JSON output against the rendered schema, so a
//! record and its shape cannot drift apart unnoticed.

use serde_json::{json, Map, Value};

use super::topic::Topic;
use crate::wire::{
    JOINTS, MAX_MAP_CELLS, MAX_OBJECTS, MAX_PERSONS, MAX_PLAN_POINTS, MAX_RANGES, MAX_STATUS_PEOPLE,
    MAX_TASK_FACTS, MAX_TASK_PEOPLE, NAME_BYTES, TEXT_BYTES,
};

/// The shape of a value in an encoded record.
#[derive(Debug)]
enum Shape {
    /// Unsigned byte (postcard: one byte).
    U8,
    /// An occupancy cell: a signed byte, −1 (unknown) or 0–100 (postcard: one byte, two's
    /// complement).
    Cell,
    /// Unsigned 32-bit integer (postcard: varint).
    U32,
    /// Unsigned 64-bit integer (postcard: varint).
    U64,
    /// IEEE 754 single (postcard: 4 bytes little-endian).
    F32,
    /// IEEE 754 double (postcard: 8 bytes little-endian).
    F64,
    /// UTF-8 name of at most `NAME_BYTES` bytes (postcard: varint length + bytes).
    Name,
    /// UTF-8 text of at most `TEXT_BYTES` bytes (postcard: varint length + bytes).
    Text,
    /// Exactly `N` items (postcard: no count).
    Array(&'static Shape, usize),
    /// At most `N` items (postcard: varint count + items).
    Seq(&'static Shape, usize),
    /// Fields in order (postcard: concatenated, no names).
    Struct(&'static [(&'static str, Shape)]),
}

const HEADER: Shape = Shape::Struct(&[("stamp_ns", Shape::U64), ("seq", Shape::U64)]);

const JOINT: Shape = Shape::Struct(&[
    ("position_map", Shape::Array(&Shape::F32, 3)),
    ("confidence", Shape::F32),
]);

const PERSON: Shape = Shape::Struct(&[
    ("detection_id", Shape::U32),
    ("joints", Shape::Array(&JOINT, JOINTS)),
]);

static PERSONS: Shape = Shape::Struct(&[("header", HEADER), ("persons", Shape::Seq(&PERSON, MAX_PERSONS))]);

static SCAN: Shape = Shape::Struct(&[
    ("header", HEADER),
    ("angle_min", Shape::F32),
    ("angle_increment", Shape::F32),
    ("range_min", Shape::F32),
    ("range_max", Shape::F32),
    ("ranges", Shape::Seq(&Shape::F32, MAX_RANGES)),
]);

static POSE: Shape = Shape::Struct(&[
    ("header", HEADER),
    ("x", Shape::F64),
    ("y", Shape::F64),
    ("yaw", Shape::F64),
]);

const OBJECT: Shape = Shape::Struct(&[
    ("id", Shape::Name),
    ("label", Shape::Name),
    ("pose", Shape::Array(&Shape::F64, 3)),
    ("shape_kind", Shape::U8),
    ("relation", Shape::U8),
    ("dimensions", Shape::Array(&Shape::F64, 2)),
    ("relation_target", Shape::Name),
]);

static OBJECTS: Shape = Shape::Struct(&[
    ("header", HEADER),
    ("revision", Shape::U64),
    ("objects", Shape::Seq(&OBJECT, MAX_OBJECTS)),
]);

static CMD_VEL: Shape = Shape::Struct(&[("header", HEADER), ("vx", Shape::F64), ("wz", Shape::F64)]);

static ODOMETRY: Shape = Shape::Struct(&[
    ("header", HEADER),
    ("x", Shape::F64),
    ("y", Shape::F64),
    ("yaw", Shape::F64),
    ("vx", Shape::F64),
    ("wz", Shape::F64),
    ("applied_command_seq", Shape::U64),
    ("stale_stop", Shape::U8),
]);

static HRI_REQUEST: Shape = Shape::Struct(&[
    ("header", HEADER),
    ("request_id", Shape::U64),
    ("action", Shape::Name),
    ("target", Shape::Name),
    ("affected", Shape::Name),
    ("at", Shape::Array(&Shape::F64, 2)),
    ("destination", Shape::Name),
]);

static HRI_RESULT: Shape = Shape::Struct(&[
    ("header", HEADER),
    ("request_id", Shape::U64),
    ("outcome", Shape::U8),
]);

static GAZE: Shape = Shape::Struct(&[
    ("header", HEADER),
    ("pan", Shape::F64),
    ("point_map", Shape::Array(&Shape::F64, 2)),
]);

const LATENCY: Shape = Shape::Struct(&[
    ("p50_ns", Shape::U64),
    ("p99_ns", Shape::U64),
    ("max_ns", Shape::U64),
]);

static STATUS: Shape = Shape::Struct(&[
    ("header", HEADER),
    ("ticks", Shape::U64),
    ("overruns", Shape::U64),
    ("skipped_periods", Shape::U64),
    ("period", LATENCY),
    ("wake_latency", LATENCY),
    ("execution", LATENCY),
    ("rejected", Shape::Array(&Shape::U64, 6)),
    ("executor_state", Shape::U8),
    ("step_index", Shape::U32),
    ("step_label", Shape::Name),
    ("plans_received", Shape::U64),
    ("destination", Shape::Array(&Shape::F64, 2)),
    ("reliabilities", Shape::Seq(&Shape::F64, MAX_STATUS_PEOPLE)),
]);

const FACT: Shape = Shape::Struct(&[
    ("subject", Shape::Name),
    ("relation", Shape::Name),
    ("object", Shape::Name),
]);

static TASK_REQUEST: Shape = Shape::Struct(&[
    ("header", HEADER),
    ("id", Shape::U64),
    ("kind", Shape::U8),
    ("has_yaw", Shape::U8),
    ("has_position", Shape::U8),
    ("goal", Shape::Array(&Shape::F64, 3)),
    ("tolerance", Shape::F64),
    ("yaw_tolerance", Shape::F64),
    ("facts", Shape::Seq(&FACT, MAX_TASK_FACTS)),
    ("people", Shape::Seq(&Shape::Name, MAX_TASK_PEOPLE)),
    ("voice_importance", Shape::F64),
]);

static TASK_STATUS: Shape = Shape::Struct(&[
    ("header", HEADER),
    ("task_id", Shape::U64),
    ("state", Shape::U8),
    ("kind", Shape::U8),
    ("step_index", Shape::U32),
    ("step_label", Shape::Name),
    ("remaining_cost", Shape::F64),
    ("strategy", Shape::Text),
    ("reason", Shape::Text),
]);

static MAP: Shape = Shape::Struct(&[
    ("header", HEADER),
    ("resolution", Shape::F64),
    ("origin_x", Shape::F64),
    ("origin_y", Shape::F64),
    ("origin_yaw", Shape::F64),
    ("width", Shape::U32),
    ("height", Shape::U32),
    ("cells", Shape::Seq(&Shape::Cell, MAX_MAP_CELLS)),
]);

static PLAN: Shape = Shape::Struct(&[
    ("header", HEADER),
    ("task_id", Shape::U64),
    ("step_index", Shape::U32),
    (
        "points",
        Shape::Seq(&Shape::Array(&Shape::F64, 2), MAX_PLAN_POINTS),
    ),
]);

/// The layout of `topic`'s encoded message, from which both schema texts are rendered.
fn shape(topic: Topic) -> &'static Shape {
    match topic {
        Topic::Persons => &PERSONS,
        Topic::Scan => &SCAN,
        Topic::Pose => &POSE,
        Topic::Objects => &OBJECTS,
        Topic::CmdVel => &CMD_VEL,
        Topic::Odometry => &ODOMETRY,
        Topic::HriRequest => &HRI_REQUEST,
        Topic::HriResult => &HRI_RESULT,
        Topic::Gaze => &GAZE,
        Topic::Status => &STATUS,
        Topic::TaskRequest => &TASK_REQUEST,
        Topic::TaskStatus => &TASK_STATUS,
        Topic::Map => &MAP,
        Topic::Plan => &PLAN,
    }
}

/// The data of a recording's schema record: a readable description of the postcard layout.
pub(crate) fn postcard_schema(topic: Topic) -> String {
    let mut text = format!(
        "# {} as postcard 1.x (https://postcard.jamesmunns.com/wire-format)\n\
         # u8: 1 byte; i8: 1 byte, two's complement; u32, u64: varint; f32, f64: IEEE 754 little-endian;\n\
         # string: varint byte count + UTF-8 (at most {NAME_BYTES} bytes);\n\
         # [T; N]: N items, no count; seq<T, max N>: varint count + items;\n\
         # struct: the fields in this order, no names.\n",
        topic.type_name()
    );
    write_shape(&mut text, shape(topic), 0);
    text.push('\n');
    text
}

fn write_shape(text: &mut String, shape: &Shape, indent: usize) {
    match shape {
        Shape::U8 => text.push_str("u8"),
        Shape::Cell => text.push_str("i8"),
        Shape::U32 => text.push_str("u32"),
        Shape::U64 => text.push_str("u64"),
        Shape::F32 => text.push_str("f32"),
        Shape::F64 => text.push_str("f64"),
        Shape::Name | Shape::Text => text.push_str("string"),
        Shape::Array(item, count) => {
            text.push('[');
            write_shape(text, item, indent);
            text.push_str(&format!("; {count}]"));
        }
        Shape::Seq(item, max) => {
            text.push_str("seq<");
            write_shape(text, item, indent);
            text.push_str(&format!(", max {max}>"));
        }
        Shape::Struct(fields) => {
            text.push_str("struct {\n");
            for (name, field) in *fields {
                text.push_str(&"  ".repeat(indent + 1));
                text.push_str(name);
                text.push_str(": ");
                write_shape(text, field, indent + 1);
                text.push('\n');
            }
            text.push_str(&"  ".repeat(indent));
            text.push('}');
        }
    }
}

/// The JSON schema (draft 2020-12) of the topic's messages in an export.
pub(crate) fn json_schema(topic: Topic) -> Value {
    let mut schema = json_shape(shape(topic));
    schema["$schema"] = json!("https://json-schema.org/draft/2020-12/schema");
    schema["title"] = json!(topic.type_name());
    schema["description"] = json!(format!(
        "{} on {}; non-finite numbers are null",
        topic.type_name(),
        topic.name()
    ));
    schema
}

fn json_shape(shape: &Shape) -> Value {
    match shape {
        Shape::U8 => json!({ "type": "integer", "minimum": 0, "maximum": 255 }),
        Shape::Cell => json!({ "type": "integer", "minimum": -1, "maximum": 100 }),
        Shape::U32 => json!({ "type": "integer", "minimum": 0, "maximum": u32::MAX }),
        Shape::U64 => json!({ "type": "integer", "minimum": 0 }),
        Shape::F32 | Shape::F64 => json!({ "type": ["number", "null"] }),
        Shape::Name => json!({ "type": "string", "maxLength": NAME_BYTES }),
        Shape::Text => json!({ "type": "string", "maxLength": TEXT_BYTES }),
        Shape::Array(item, count) => json!({
            "type": "array", "items": json_shape(item), "minItems": count, "maxItems": count
        }),
        Shape::Seq(item, max) => json!({
            "type": "array", "items": json_shape(item), "maxItems": max
        }),
        Shape::Struct(fields) => {
            let properties: Map<String, Value> = fields
                .iter()
                .map(|(name, field)| ((*name).to_owned(), json_shape(field)))
                .collect();
            let required: Vec<&str> = fields.iter().map(|(name, _)| *name).collect();
            json!({
                "type": "object",
                "properties": properties,
                "required": required,
                "additionalProperties": false
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recording::codec::tests::samples;

    fn varint(bytes: &mut &[u8], max_bytes: usize) -> Option<u64> {
        let mut value = 0u64;
        for index in 0..max_bytes {
            let (&byte, rest) = bytes.split_first()?;
            *bytes = rest;
            value |= u64::from(byte & 0x7f) << (7 * index);
            if byte & 0x80 == 0 {
                return Some(value);
            }
        }
        None
    }

    fn take<'a>(bytes: &mut &'a [u8], count: usize) -> Option<&'a [u8]> {
        let (taken, rest) = bytes.split_at_checked(count)?;
        *bytes = rest;
        Some(taken)
    }

    /// Decodes postcard bytes by following `shape` alone, as a reader in another language
    /// would from the schema text.
    fn walk(shape: &Shape, bytes: &mut &[u8]) -> Option<()> {
        match shape {
            Shape::U8 => take(bytes, 1).map(drop),
            Shape::Cell => take(bytes, 1).and_then(|cell| {
                let cell = cell[0] as i8;
                (cell == -1 || (0..=100).contains(&cell)).then_some(())
            }),
            Shape::U32 => varint(bytes, 5).map(drop),
            Shape::U64 => varint(bytes, 10).map(drop),
            Shape::F32 => take(bytes, 4).map(drop),
            Shape::F64 => take(bytes, 8).map(drop),
            Shape::Name | Shape::Text => {
                let len = varint(bytes, 5)? as usize;
                let text = core::str::from_utf8(take(bytes, len)?).ok()?;
                let max = if matches!(shape, Shape::Name) {
                    NAME_BYTES
                } else {
                    TEXT_BYTES
                };
                (text.len() <= max).then_some(())
            }
            Shape::Array(item, count) => (0..*count).try_for_each(|_| walk(item, bytes)),
            Shape::Seq(item, max) => {
                let count = varint(bytes, 5)? as usize;
                (count <= *max).then_some(())?;
                (0..count).try_for_each(|_| walk(item, bytes))
            }
            Shape::Struct(fields) => fields.iter().try_for_each(|(_, field)| walk(field, bytes)),
        }
    }

    #[test]
    fn postcard_bytes_follow_the_schema_shape_exactly() {
        for payload in samples() {
            let mut encoded = Vec::new();
            payload.encode(&mut encoded).unwrap();
            let mut rest = &encoded[..];
            assert_eq!(walk(shape(payload.topic()), &mut rest), Some(()));
            assert!(rest.is_empty(), "{}: bytes left", payload.topic());
        }
    }

    /// The subset of JSON schema that `json_shape` writes.
    fn conforms(value: &Value, schema: &Value, path: &str) -> Result<(), String> {
        let fail = |what: &str| Err(format!("{path}: {what}"));
        let bound = |key| schema.get(key).and_then(Value::as_u64);
        match &schema["type"] {
            Value::Array(types) => {
                // ["number", "null"]
                assert_eq!(types, &[json!("number"), json!("null")]);
                if !(value.is_number() || value.is_null()) {
                    return fail("not a number or null");
                }
            }
            Value::String(kind) => match kind.as_str() {
                "integer" => {
                    let limit = |key| schema.get(key).and_then(Value::as_i64);
                    if let Some(number) = value.as_u64() {
                        if bound("maximum").is_some_and(|max| number > max) {
                            return fail("over the maximum");
                        }
                    } else if let Some(number) = value.as_i64() {
                        // Negative: only an occupancy cell's −1 (unknown) is.
                        if limit("minimum").is_none_or(|min| number < min) {
                            return fail("under the minimum");
                        }
                    } else {
                        return fail("not an integer");
                    }
                }
                "string" => {
                    let Some(text) = value.as_str() else {
                        return fail("not a string");
                    };
                    if bound("maxLength").is_some_and(|max| text.len() as u64 > max) {
                        return fail("too long");
                    }
                }
                "array" => {
                    let Some(items) = value.as_array() else {
                        return fail("not an array");
                    };
                    let len = items.len() as u64;
                    if bound("minItems").is_some_and(|min| len < min)
                        || bound("maxItems").is_some_and(|max| len > max)
                    {
                        return fail("wrong number of items");
                    }
                    for (index, item) in items.iter().enumerate() {
                        conforms(item, &schema["items"], &format!("{path}[{index}]"))?;
                    }
                }
                "object" => {
                    let Some(object) = value.as_object() else {
                        return fail("not an object");
                    };
                    let properties = schema["properties"].as_object().unwrap();
                    assert_eq!(schema["additionalProperties"], json!(false));
                    let keys: Vec<&String> = object.keys().collect();
                    let expected: Vec<&String> = properties.keys().collect();
                    if keys != expected {
                        return fail(&format!("fields {keys:?}, schema {expected:?}"));
                    }
                    for (key, field) in object {
                        conforms(field, &properties[key], &format!("{path}.{key}"))?;
                    }
                }
                other => panic!("schema type {other} not written by json_shape"),
            },
            other => panic!("bad schema type {other}"),
        }
        Ok(())
    }

    #[test]
    fn json_records_conform_to_their_json_schema() {
        for payload in samples() {
            let topic = payload.topic();
            let json: Value = serde_json::from_slice(&payload.to_json().unwrap()).unwrap();
            let schema = json_schema(topic);
            assert_eq!(schema["title"], json!(topic.type_name()));
            conforms(&json, &schema, topic.name()).unwrap();
        }
        // A scan range without a return (+∞) is null in JSON, which the schema allows.
        let scan = &samples()[1];
        let json: Value = serde_json::from_slice(&scan.to_json().unwrap()).unwrap();
        assert_eq!(json["ranges"][10], Value::Null);
    }

    #[test]
    fn postcard_schema_text_names_the_type_and_every_field() {
        let text = postcard_schema(Topic::Scan);
        assert!(text.starts_with("# astron.ScanFrame.v1 as postcard"));
        assert!(text.contains("  ranges: seq<f32, max 2048>\n"));
        assert!(text.contains("  header: struct {\n    stamp_ns: u64\n"));
    }
}
