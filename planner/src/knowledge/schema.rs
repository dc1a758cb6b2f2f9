//! The knowledge file's schema (`fixtures/knowledge/README.md`) as serde types; what the
//! types cannot express is checked in [`super::parse`].

use std::collections::BTreeMap;

use serde::Deserialize;

/// Object labels every knowledge file may use; a file adds its own with `"labels"`.
pub const KNOWN_LABELS: [&str; 5] = ["person", "chair", "table", "bottle", "wall"];

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct KnowledgeFile {
    #[serde(default)]
    pub(super) max_changes: Option<usize>,
    #[serde(default)]
    pub(super) labels: Vec<String>,
    #[serde(default)]
    pub(super) image_characteristic: Option<String>,
    pub(super) actions: Vec<ActionFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ActionFile {
    pub(super) label: String,
    #[serde(default)]
    pub(super) description: String,
    #[serde(default)]
    pub(super) subsystems: Vec<String>,
    pub(super) pattern: PatternFile,
    #[serde(default)]
    pub(super) target: Option<String>,
    #[serde(default)]
    pub(super) effects: Vec<EffectFile>,
    #[serde(default)]
    pub(super) distance: f64,
    #[serde(default)]
    pub(super) measured_from: Option<String>,
    #[serde(default)]
    pub(super) positions: Option<PositionsFile>,
    #[serde(default)]
    pub(super) cost: f64,
    #[serde(default)]
    pub(super) action_model: Option<ActionModelFile>,
    #[serde(default)]
    pub(super) blocks: Option<BlocksFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct PatternFile {
    pub(super) nodes: BTreeMap<String, String>,
    #[serde(default)]
    pub(super) edges: Vec<[String; 3]>,
    #[serde(default)]
    pub(super) absent: Vec<[String; 3]>,
    #[serde(default)]
    pub(super) distances: Vec<DistanceFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct DistanceFile {
    pub(super) between: [String; 2],
    pub(super) within: [f64; 2],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub(super) enum EffectFile {
    Remove(String),
    Pick(String),
    Place([String; 2]),
    Tuck([String; 2]),
    Give([String; 2]),
}

#[derive(Deserialize)]
#[serde(untagged)]
pub(super) enum PositionsFile {
    Named(String),
    Circle { circle: usize },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ActionModelFile {
    pub(super) expression: String,
    #[serde(default)]
    pub(super) threshold: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct BlocksFile {
    #[serde(default)]
    pub(super) except: Vec<String>,
}
