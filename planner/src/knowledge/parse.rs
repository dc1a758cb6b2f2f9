//! From a knowledge file to the [`Knowledge`] model: the schema phase (serde), then each
//! action's parts in turn, every error naming the file, the position and the field.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use crate::input_file::{read_limited, InputFileError};
use crate::json_span::{locate_field, serde_field, serde_position, write_positioned};
use crate::limits::{
    MAX_ACTIONS, MAX_ACTION_COST, MAX_ACTION_DISTANCE, MAX_ACTION_POSITIONS, MAX_KNOWLEDGE_BYTES,
    MAX_PATTERN_NODES,
};
use crate::mpf::expression::{Expression, ExpressionError};
use crate::mpf::handover::DEFAULT_ACTION_POSITION_THRESHOLD;
use crate::mpf::sensing::ImageCharacteristic;
use crate::scene::{AbsentEnd, NodeSelector, Pattern, Relation};
use crate::world::Subsystem;

use super::model::{ActionKnowledge, ActionModel, EffectOp, Knowledge, MeasuredFrom, Positions};
use super::schema::{
    ActionFile, ActionModelFile, EffectFile, KnowledgeFile, PatternFile, PositionsFile, KNOWN_LABELS,
};

/// Errors of [`load_knowledge`], naming the file, the position and the field.
#[derive(Debug, Clone, PartialEq)]
pub struct KnowledgeError {
    /// The knowledge file.
    pub file: PathBuf,
    /// 1-based line (0 when the file could not be read).
    pub line: usize,
    /// 1-based column, in characters.
    pub column: usize,
    /// JSON path of the offending value.
    pub field: String,
    /// What is wrong.
    pub kind: KnowledgeErrorKind,
}

impl std::fmt::Display for KnowledgeError {
    /// `FILE:LINE:COLUMN: FIELD: message`, like scenario errors.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write_positioned(f, &self.file, self.line, self.column, &self.field, &self.kind)
    }
}

impl std::error::Error for KnowledgeError {}

/// What is wrong with a knowledge file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KnowledgeErrorKind {
    /// The file could not be read: missing, not a regular file, or larger than
    /// [`MAX_KNOWLEDGE_BYTES`].
    #[error(transparent)]
    File(#[from] InputFileError),
    /// A list has more entries than its limit ([`crate::limits`]); placed at the first entry
    /// past it.
    #[error("more than {max} {what} (planner::limits::{constant})")]
    TooMany {
        /// What is counted (`actions`, `pattern nodes`).
        what: &'static str,
        /// The limit.
        max: usize,
        /// The limit's name in [`crate::limits`].
        constant: &'static str,
    },
    /// The text is not JSON.
    #[error("malformed JSON: {0}")]
    Syntax(String),
    /// A field is unknown, missing or of the wrong type.
    #[error("{0}")]
    Schema(String),
    /// A subsystem name is not one of DESIGN.md §4.
    #[error("unknown subsystem `{0}`")]
    UnknownSubsystem(String),
    /// A pattern node's label is neither built in nor declared in `labels`.
    #[error("unknown label `{0}` (known: person, chair, table, bottle, wall, robot, the subsystems, and the file's `labels`)")]
    UnknownLabel(String),
    /// A relation name is not one of §3.3.3's.
    #[error("unknown relation `{0}` (known: beside, around, in, on, held, free, holds)")]
    UnknownRelation(String),
    /// A pattern, target or effect names a variable the pattern does not declare.
    #[error("`{0}` names no variable of the pattern")]
    UnknownVariable(String),
    /// An effect contradicts itself or the pattern.
    #[error("{0}")]
    ContradictoryEffect(String),
    /// A distance, range or cost is not a finite non-negative number, or a range is reversed.
    #[error("{0}")]
    InvalidNumber(String),
    /// Two actions share a label.
    #[error("duplicate action label `{0}`")]
    DuplicateLabel(String),
    /// An expression in `d` and `theta` does not parse or names another variable.
    #[error(transparent)]
    Expression(#[from] ExpressionError),
}

/// Reads a knowledge file (format: `fixtures/knowledge/README.md`): a regular file of at most
/// [`MAX_KNOWLEDGE_BYTES`] ([`read_limited`]: a FIFO or a device is refused unopened).
pub fn load_knowledge(path: &Path) -> Result<Knowledge, KnowledgeError> {
    let unread = |kind| KnowledgeError {
        file: path.to_owned(),
        line: 0,
        column: 0,
        field: String::new(),
        kind,
    };
    let bytes = read_limited(path, MAX_KNOWLEDGE_BYTES).map_err(|e| unread(KnowledgeErrorKind::File(e)))?;
    let text = String::from_utf8(bytes).map_err(|_| {
        unread(KnowledgeErrorKind::Syntax(
            "the file is not valid UTF-8".to_owned(),
        ))
    })?;
    parse_knowledge(&text, path)
}

/// Parses knowledge JSON; `origin` names the file in errors.
///
/// The phases, in the order their errors are found: the schema (serde), then per action its
/// label, subsystems, pattern, target, effects, positions, distance reference, action model
/// and numbers, then the image characteristic.
pub fn parse_knowledge(text: &str, origin: &Path) -> Result<Knowledge, KnowledgeError> {
    let file = deserialize(text, origin)?;
    let labels: BTreeSet<String> = KNOWN_LABELS
        .iter()
        .map(|l| (*l).to_owned())
        .chain(file.labels)
        .collect();
    let parser = Parser { text, origin, labels };
    if file.actions.len() > MAX_ACTIONS {
        let kind = KnowledgeErrorKind::TooMany {
            what: "actions",
            max: MAX_ACTIONS,
            constant: "MAX_ACTIONS",
        };
        return Err(parser.error(format!("actions[{MAX_ACTIONS}]"), kind));
    }
    let mut actions = Vec::with_capacity(file.actions.len());
    let mut action_labels = BTreeSet::new();
    for (i, action) in file.actions.into_iter().enumerate() {
        if !action_labels.insert(action.label.clone()) {
            return Err(parser.error(at(i, "label"), KnowledgeErrorKind::DuplicateLabel(action.label)));
        }
        actions.push(parser.action(i, action)?);
    }
    let image_characteristic = parser.image_characteristic(file.image_characteristic)?;
    Ok(Knowledge {
        actions,
        max_changes: file.max_changes,
        image_characteristic,
    })
}

/// An error at `position` (1, 1 when unknown).
fn error_at(
    origin: &Path,
    field: String,
    kind: KnowledgeErrorKind,
    position: Option<(usize, usize)>,
) -> KnowledgeError {
    let (line, column) = position.unwrap_or((1, 1));
    KnowledgeError {
        file: origin.to_owned(),
        line,
        column,
        field,
        kind,
    }
}

/// The schema phase: serde's errors placed where serde_json noticed them.
fn deserialize(text: &str, origin: &Path) -> Result<KnowledgeFile, KnowledgeError> {
    let mut deserializer = serde_json::Deserializer::from_str(text);
    let file: KnowledgeFile = serde_path_to_error::deserialize(&mut deserializer).map_err(|e| {
        let field = serde_field(e.path());
        let inner = e.into_inner();
        let kind = if inner.is_syntax() || inner.is_eof() {
            KnowledgeErrorKind::Syntax(strip_position(&inner.to_string()))
        } else {
            KnowledgeErrorKind::Schema(strip_position(&inner.to_string()))
        };
        error_at(
            origin,
            field,
            kind,
            Some(serde_position(text, inner.line(), inner.column())),
        )
    })?;
    deserializer.end().map_err(|e| {
        error_at(
            origin,
            String::new(),
            KnowledgeErrorKind::Syntax(strip_position(&e.to_string())),
            Some(serde_position(text, e.line(), e.column())),
        )
    })?;
    Ok(file)
}

/// The printed field `name` of action `i`: `actions[2].pattern`.
fn at(i: usize, name: &str) -> String {
    format!("actions[{i}].{name}")
}

/// Checks the parts of a deserialized file and builds the model; every error is placed in
/// `text` at its field.
struct Parser<'a> {
    text: &'a str,
    origin: &'a Path,
    /// The labels a pattern may use: the built-in ones and the file's own.
    labels: BTreeSet<String>,
}

impl Parser<'_> {
    fn error(&self, field: String, kind: KnowledgeErrorKind) -> KnowledgeError {
        let position = locate_field(self.text, &field);
        error_at(self.origin, field, kind, position)
    }

    /// Action `i` of the file, its label already checked unique.
    fn action(&self, i: usize, action: ActionFile) -> Result<ActionKnowledge, KnowledgeError> {
        let subsystems = self.subsystems(i, &action.subsystems)?;
        let pattern = self.pattern(i, &action.pattern)?;
        let blocks_except = action
            .blocks
            .map(|b| b.except.into_iter().collect::<BTreeSet<String>>());
        // A blocking action has neither target nor effects.
        let blocking = blocks_except.is_some();
        let target = self.target(i, action.target.as_deref(), blocking, &pattern)?;
        let effects = self.effects(i, &action.effects, blocking, &pattern, &subsystems)?;
        let positions = self.positions(i, action.positions, action.action_model.is_some())?;
        let measured_from = self.measured_from(i, action.measured_from.as_deref())?;
        let action_model = self.action_model(i, action.action_model)?;
        Ok(ActionKnowledge {
            label: action.label,
            description: action.description,
            subsystems,
            pattern,
            target,
            effects,
            distance: self.bounded(action.distance, MAX_ACTION_DISTANCE, at(i, "distance"))?,
            measured_from,
            positions,
            cost: self.bounded(action.cost, MAX_ACTION_COST, at(i, "cost"))?,
            action_model,
            blocks_except,
        })
    }

    fn subsystems(&self, i: usize, names: &[String]) -> Result<BTreeSet<Subsystem>, KnowledgeError> {
        let mut subsystems = BTreeSet::new();
        for (j, name) in names.iter().enumerate() {
            let subsystem = Subsystem::from_name(name).ok_or_else(|| {
                self.error(
                    at(i, &format!("subsystems[{j}]")),
                    KnowledgeErrorKind::UnknownSubsystem(name.clone()),
                )
            })?;
            subsystems.insert(subsystem);
        }
        Ok(subsystems)
    }

    /// The precondition pattern: its nodes, then edges, absent edges and distance constraints
    /// over the nodes' variables.
    fn pattern(&self, i: usize, file: &PatternFile) -> Result<Pattern, KnowledgeError> {
        if file.nodes.len() > MAX_PATTERN_NODES {
            let kind = KnowledgeErrorKind::TooMany {
                what: "pattern nodes",
                max: MAX_PATTERN_NODES,
                constant: "MAX_PATTERN_NODES",
            };
            return Err(self.error(at(i, "pattern.nodes"), kind));
        }
        let mut pattern_nodes = Vec::new();
        for (name, word) in &file.nodes {
            pattern_nodes.push((
                name.clone(),
                self.selector(word, at(i, &format!("pattern.nodes.{name}")))?,
            ));
        }
        let declared = Pattern {
            nodes: pattern_nodes,
            ..Pattern::default()
        };
        let mut edges = Vec::new();
        for (j, [from, rel, to]) in file.edges.iter().enumerate() {
            let field = |k: usize| at(i, &format!("pattern.edges[{j}][{k}]"));
            edges.push((
                self.variable(&declared, from, field(0))?,
                self.relation(rel, field(1))?,
                self.variable(&declared, to, field(2))?,
            ));
        }
        let mut absent = Vec::new();
        for (j, [from, rel, to]) in file.absent.iter().enumerate() {
            let field = |k: usize| at(i, &format!("pattern.absent[{j}][{k}]"));
            let end = |word: &str, field: String| -> Result<AbsentEnd, KnowledgeError> {
                if word == "*" {
                    Ok(AbsentEnd::Anything)
                } else if let Some(v) = declared.variable(word) {
                    Ok(AbsentEnd::Variable(v))
                } else {
                    Ok(AbsentEnd::Any(self.selector(word, field)?))
                }
            };
            absent.push((
                end(from, field(0))?,
                self.relation(rel, field(1))?,
                end(to, field(2))?,
            ));
        }
        let mut distances = Vec::new();
        for (j, constraint) in file.distances.iter().enumerate() {
            let field = |name: &str| at(i, &format!("pattern.distances[{j}].{name}"));
            let a = self.variable(&declared, &constraint.between[0], field("between[0]"))?;
            let b = self.variable(&declared, &constraint.between[1], field("between[1]"))?;
            let [min, max] = constraint.within;
            if !(min.is_finite() && max.is_finite() && min >= 0.0 && min <= max) {
                return Err(self.error(
                    field("within"),
                    KnowledgeErrorKind::InvalidNumber(format!(
                        "range {min}–{max} is not an ordered pair of non-negative numbers"
                    )),
                ));
            }
            distances.push((a, b, min, max));
        }
        Ok(Pattern {
            nodes: declared.nodes,
            edges,
            absent,
            distances,
        })
    }

    /// A pattern node's selector; a label must be known.
    fn selector(&self, word: &str, field: String) -> Result<NodeSelector, KnowledgeError> {
        let selector = NodeSelector::from_word(word);
        match &selector {
            NodeSelector::Label(label) if !self.labels.contains(label) => {
                Err(self.error(field, KnowledgeErrorKind::UnknownLabel(label.clone())))
            }
            _ => Ok(selector),
        }
    }

    /// The index of the pattern variable `name`.
    fn variable(&self, pattern: &Pattern, name: &str, field: String) -> Result<usize, KnowledgeError> {
        pattern
            .variable(name)
            .ok_or_else(|| self.error(field, KnowledgeErrorKind::UnknownVariable(name.to_owned())))
    }

    fn relation(&self, name: &str, field: String) -> Result<Relation, KnowledgeError> {
        Relation::from_name(name)
            .ok_or_else(|| self.error(field, KnowledgeErrorKind::UnknownRelation(name.to_owned())))
    }

    /// The target variable: an object of the pattern; a blocking action without one gets 0.
    fn target(
        &self,
        i: usize,
        name: Option<&str>,
        blocking: bool,
        pattern: &Pattern,
    ) -> Result<usize, KnowledgeError> {
        match name {
            Some(name) => {
                let v = self.variable(pattern, name, at(i, "target"))?;
                if !is_object_variable(pattern, v) {
                    return Err(self.error(
                        at(i, "target"),
                        KnowledgeErrorKind::ContradictoryEffect(format!(
                            "the target `{name}` must be an object, not the robot or a subsystem"
                        )),
                    ));
                }
                Ok(v)
            }
            None if blocking => Ok(0),
            None => Err(self.error(
                at(i, "target"),
                KnowledgeErrorKind::Schema("missing field `target`".to_owned()),
            )),
        }
    }

    /// The effects: each on objects of the pattern, none changing an object twice, moving
    /// objects only with a manipulator; at least one unless the action is a blocking one.
    fn effects(
        &self,
        i: usize,
        files: &[EffectFile],
        blocking: bool,
        pattern: &Pattern,
        subsystems: &BTreeSet<Subsystem>,
    ) -> Result<Vec<EffectOp>, KnowledgeError> {
        let mut effects = Vec::new();
        let mut changed = BTreeSet::new();
        for (j, effect) in files.iter().enumerate() {
            let field = at(i, &format!("effects[{j}]"));
            let variable = |name: &String| self.variable(pattern, name, field.clone());
            let pair = |names: &[String; 2]| -> Result<(usize, usize), KnowledgeError> {
                Ok((variable(&names[0])?, variable(&names[1])?))
            };
            let op = match effect {
                EffectFile::Remove(v) => EffectOp::Remove(variable(v)?),
                EffectFile::Pick(v) => EffectOp::Pick(variable(v)?),
                EffectFile::Place(names) => pair(names).map(|(a, b)| EffectOp::Place(a, b))?,
                EffectFile::Tuck(names) => pair(names).map(|(a, b)| EffectOp::Tuck(a, b))?,
                EffectFile::Give(names) => pair(names).map(|(a, b)| EffectOp::Give(a, b))?,
            };
            let contradiction = |message: String| {
                Err(self.error(field.clone(), KnowledgeErrorKind::ContradictoryEffect(message)))
            };
            let object_variables = match op {
                EffectOp::Remove(a) | EffectOp::Pick(a) => vec![a],
                EffectOp::Place(a, b) | EffectOp::Tuck(a, b) | EffectOp::Give(a, b) => {
                    if a == b {
                        return contradiction(format!(
                            "`{}` cannot be put on, in or to itself",
                            pattern.nodes[a].0
                        ));
                    }
                    vec![a, b]
                }
            };
            if let Some(&v) = object_variables
                .iter()
                .find(|&&v| !is_object_variable(pattern, v))
            {
                return contradiction(format!(
                    "`{}` is not an object, so no effect can move it",
                    pattern.nodes[v].0
                ));
            }
            if !changed.insert(op.changed()) {
                return contradiction(format!("`{}` is changed twice", pattern.nodes[op.changed()].0));
            }
            if matches!(op, EffectOp::Pick(_) | EffectOp::Place(..) | EffectOp::Give(..))
                && !subsystems.contains(&Subsystem::Manipulator)
            {
                return contradiction(
                    "picking, placing and handing over need the `manipulator` subsystem".to_owned(),
                );
            }
            effects.push(op);
        }
        if !blocking && effects.is_empty() {
            return Err(self.error(
                at(i, "effects"),
                KnowledgeErrorKind::ContradictoryEffect(
                    "an action other than a blocking one must change something".to_owned(),
                ),
            ));
        }
        Ok(effects)
    }

    /// Where the robot stands: named, a circle of N, or by default local minima of the action
    /// model when there is one, else a circle of 4.
    fn positions(
        &self,
        i: usize,
        file: Option<PositionsFile>,
        has_action_model: bool,
    ) -> Result<Positions, KnowledgeError> {
        Ok(match file {
            None if has_action_model => Positions::LocalMinima,
            None => Positions::Circle(4),
            Some(PositionsFile::Named(name)) => match name.as_str() {
                "towards_nodes" => Positions::TowardsNodes,
                "single_minimum" | "local_minima" if !has_action_model => {
                    return Err(self.error(
                        at(i, "positions"),
                        KnowledgeErrorKind::Schema(format!(
                            "positions `{name}` are minima of the action model's field; the action has no `action_model`"
                        )),
                    ));
                }
                "single_minimum" => Positions::SingleMinimum,
                "local_minima" => Positions::LocalMinima,
                _ => {
                    return Err(self.error(
                        at(i, "positions"),
                        KnowledgeErrorKind::Schema(format!(
                            "unknown positions `{name}`, expected `towards_nodes`, `single_minimum`, `local_minima` or {{\"circle\": N}}"
                        )),
                    ));
                }
            },
            Some(PositionsFile::Circle { circle: 0 }) => {
                return Err(self.error(
                    at(i, "positions.circle"),
                    KnowledgeErrorKind::InvalidNumber("at least one action position".to_owned()),
                ));
            }
            Some(PositionsFile::Circle { circle }) if circle > MAX_ACTION_POSITIONS => {
                return Err(self.error(
                    at(i, "positions.circle"),
                    KnowledgeErrorKind::InvalidNumber(format!(
                        "{circle} action positions, more than {MAX_ACTION_POSITIONS} (planner::limits::MAX_ACTION_POSITIONS)"
                    )),
                ));
            }
            Some(PositionsFile::Circle { circle }) => Positions::Circle(circle),
        })
    }

    fn measured_from(&self, i: usize, name: Option<&str>) -> Result<MeasuredFrom, KnowledgeError> {
        match name {
            None | Some("centre") => Ok(MeasuredFrom::Centre),
            Some("outline") => Ok(MeasuredFrom::Outline),
            Some(other) => Err(self.error(
                at(i, "measured_from"),
                KnowledgeErrorKind::Schema(format!("unknown `{other}`, expected `centre` or `outline`")),
            )),
        }
    }

    /// The action model: its expression parsed, its threshold finite (default −0.8).
    fn action_model(
        &self,
        i: usize,
        file: Option<ActionModelFile>,
    ) -> Result<Option<ActionModel>, KnowledgeError> {
        let Some(model) = file else {
            return Ok(None);
        };
        let threshold = model.threshold.unwrap_or(DEFAULT_ACTION_POSITION_THRESHOLD);
        if !threshold.is_finite() {
            return Err(self.error(
                at(i, "action_model.threshold"),
                KnowledgeErrorKind::InvalidNumber("not finite".to_owned()),
            ));
        }
        let expression = Expression::parse(&model.expression)
            .map_err(|e| self.error(at(i, "action_model.expression"), e.into()))?;
        Ok(Some(ActionModel {
            expression,
            threshold,
        }))
    }

    /// A finite number in `[0, max]`.
    fn bounded(&self, value: f64, max: f64, field: String) -> Result<f64, KnowledgeError> {
        if !(value.is_finite() && value >= 0.0) {
            return Err(self.error(
                field,
                KnowledgeErrorKind::InvalidNumber(format!("{value} is not a finite non-negative number")),
            ));
        }
        if value > max {
            return Err(self.error(
                field,
                KnowledgeErrorKind::InvalidNumber(format!("{value} is more than the limit of {max}")),
            ));
        }
        Ok(value)
    }

    /// The built-in image characteristic, or the file's expression in `d` and `theta`.
    fn image_characteristic(&self, text: Option<String>) -> Result<ImageCharacteristic, KnowledgeError> {
        Ok(match text {
            None => ImageCharacteristic::BuiltIn,
            Some(text) => ImageCharacteristic::Expression(Box::new(
                Expression::parse(&text)
                    .map_err(|e| self.error("image_characteristic".to_owned(), e.into()))?,
            )),
        })
    }
}

/// True when pattern variable `v` selects an object (not the robot or a subsystem).
fn is_object_variable(pattern: &Pattern, v: usize) -> bool {
    matches!(pattern.nodes[v].1, NodeSelector::Label(_))
}

/// serde_json appends " at line L column C" to its messages; the error carries them already.
fn strip_position(message: &str) -> String {
    match message.rfind(" at line ") {
        Some(index) => message[..index].to_owned(),
        None => message.to_owned(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn action_model_positions_and_defaults_parse() {
        let body = |positions: &str| {
            format!(
                r#""pattern": {{ "nodes": {{ "p": "person", "b": "bottle" }} }}, "target": "p", "effects": [ {{ "give": ["b", "p"] }} ], "action_model": {{ "expression": "0 - exp(0 - (d - 1)^2)" }}{positions}"#
            )
        };
        let default = one_action(&body("")).unwrap();
        assert_eq!(default.actions[0].positions, Positions::LocalMinima);
        let model = default.actions[0].action_model.as_ref().unwrap();
        assert_eq!(model.threshold, DEFAULT_ACTION_POSITION_THRESHOLD);
        assert!((model.expression.evaluate(1.0, 0.0) + 1.0).abs() < 1e-12);
        let single = one_action(&body(r#", "positions": "single_minimum""#)).unwrap();
        assert_eq!(single.actions[0].positions, Positions::SingleMinimum);
        let circle = one_action(&body(r#", "positions": { "circle": 4 }"#)).unwrap();
        assert_eq!(circle.actions[0].positions, Positions::Circle(4));
    }

    #[test]
    fn minima_without_action_model_or_bad_expression_fails() {
        let error = one_action(
            r#""pattern": { "nodes": { "p": "person" } }, "target": "p", "effects": [ { "remove": "p" } ], "positions": "local_minima""#,
        )
        .unwrap_err();
        assert_eq!(error.field, "actions[0].positions");
        assert!(matches!(error.kind, KnowledgeErrorKind::Schema(_)), "{error}");
        let error = one_action(
            r#""pattern": { "nodes": { "p": "person" } }, "target": "p", "effects": [ { "remove": "p" } ], "action_model": { "expression": "d * x" }"#,
        )
        .unwrap_err();
        assert_eq!(error.field, "actions[0].action_model.expression");
        assert!(
            matches!(
                error.kind,
                KnowledgeErrorKind::Expression(ExpressionError::UnknownVariable { .. })
            ),
            "{error}"
        );
    }

    #[test]
    fn image_characteristic_expression_parses_or_names_its_field() {
        let text = r#"{ "image_characteristic": "exp(0 - (d - 1.1)^2) * (1 - 0.0036 * abs(theta) * 180 / PI)", "actions": [] }"#;
        let knowledge = parse_knowledge(text, Path::new("k.json")).unwrap();
        let ImageCharacteristic::Expression(expression) = &knowledge.image_characteristic else {
            panic!("an expression: {:?}", knowledge.image_characteristic);
        };
        assert!((expression.evaluate(1.1, 0.0) - 1.0).abs() < 1e-12);
        let error = parse_knowledge(
            r#"{ "image_characteristic": "d * (", "actions": [] }"#,
            Path::new("k.json"),
        )
        .unwrap_err();
        assert_eq!(error.field, "image_characteristic");
        assert!(matches!(error.kind, KnowledgeErrorKind::Expression(_)), "{error}");
    }

    #[test]
    fn unknown_subsystem_names_field_and_position_fails() {
        let text = r#"{ "actions": [
  { "label": "wave", "subsystems": ["flipper"], "pattern": { "nodes": { "p": "person" } }, "target": "p",
    "effects": [ { "remove": "p" } ], "distance": 0.5, "cost": 0.3 } ] }"#;
        let error = parse_knowledge(text, Path::new("k.json")).unwrap_err();
        assert_eq!(
            error.kind,
            KnowledgeErrorKind::UnknownSubsystem("flipper".to_owned())
        );
        assert_eq!(error.field, "actions[0].subsystems[0]");
        assert_eq!((error.line, error.column), (2, 37));
    }

    #[test]
    fn unknown_field_names_field_fails() {
        let text = "{ \"actions\": [], \"colour\": 3 }";
        let error = parse_knowledge(text, Path::new("k.json")).unwrap_err();
        assert!(
            matches!(error.kind, KnowledgeErrorKind::Schema(ref m) if m.contains("colour")),
            "{error}"
        );
        assert_eq!(error.line, 1);
    }

    fn one_action(body: &str) -> Result<Knowledge, KnowledgeError> {
        let text = format!(
            r#"{{ "actions": [ {{ "label": "a", "subsystems": ["manipulator"], {body}, "distance": 0.5, "cost": 0.3 }} ] }}"#
        );
        parse_knowledge(&text, Path::new("k.json"))
    }

    /// A one-action file with `body` is rejected with `kind` at `field`.
    fn assert_one_action_fails(body: &str, field: &str, kind: KnowledgeErrorKind) {
        let error = one_action(body).unwrap_err();
        assert_eq!(error.kind, kind);
        assert_eq!(error.field, field);
    }

    #[test]
    fn unknown_label_in_pattern_fails() {
        assert_one_action_fails(
            r#""pattern": { "nodes": { "c": "chiar" } }, "target": "c", "effects": [ { "remove": "c" } ]"#,
            "actions[0].pattern.nodes.c",
            KnowledgeErrorKind::UnknownLabel("chiar".to_owned()),
        );
    }

    #[test]
    fn unknown_relation_fails() {
        assert_one_action_fails(
            r#""pattern": { "nodes": { "c": "chair", "t": "table" }, "edges": [["c", "under", "t"]] }, "target": "c", "effects": [ { "remove": "c" } ]"#,
            "actions[0].pattern.edges[0][1]",
            KnowledgeErrorKind::UnknownRelation("under".to_owned()),
        );
    }

    #[test]
    fn pattern_naming_nothing_fails() {
        assert_one_action_fails(
            r#""pattern": { "nodes": { "c": "chair" } }, "target": "x", "effects": [ { "remove": "c" } ]"#,
            "actions[0].target",
            KnowledgeErrorKind::UnknownVariable("x".to_owned()),
        );
    }

    #[test]
    fn self_contradicting_effect_fails() {
        let twice = one_action(
            r#""pattern": { "nodes": { "c": "chair", "t": "table" } }, "target": "c", "effects": [ { "remove": "c" }, { "tuck": ["c", "t"] } ]"#,
        )
        .unwrap_err();
        assert!(
            matches!(twice.kind, KnowledgeErrorKind::ContradictoryEffect(ref m) if m.contains("twice")),
            "{twice}"
        );
        let itself =
            one_action(r#""pattern": { "nodes": { "b": "bottle" } }, "target": "b", "effects": [ { "place": ["b", "b"] } ]"#)
                .unwrap_err();
        assert!(
            matches!(itself.kind, KnowledgeErrorKind::ContradictoryEffect(_)),
            "{itself}"
        );
        let robot = one_action(r#""pattern": { "nodes": { "m": "manipulator" } }, "target": "m", "effects": [ { "remove": "m" } ]"#)
            .unwrap_err();
        assert!(
            matches!(robot.kind, KnowledgeErrorKind::ContradictoryEffect(_)),
            "{robot}"
        );
    }

    #[test]
    fn reversed_range_is_rejected() {
        let error = one_action(
            r#""pattern": { "nodes": { "p": "person", "c": "chair" }, "distances": [ { "between": ["p", "c"], "within": [2.0, 0.5] } ] }, "target": "p", "effects": [ { "remove": "c" } ]"#,
        )
        .unwrap_err();
        assert_eq!(error.field, "actions[0].pattern.distances[0].within");
        assert!(matches!(error.kind, KnowledgeErrorKind::InvalidNumber(_)));
    }

    #[test]
    fn more_actions_than_the_limit_fails() {
        let action = |i: usize| {
            format!(
                r#"{{ "label": "a{i}", "pattern": {{ "nodes": {{ "p": "person" }} }}, "target": "p", "effects": [ {{ "remove": "p" }} ] }}"#
            )
        };
        let text = |count: usize| {
            let actions: Vec<String> = (0..count).map(action).collect();
            format!("{{ \"actions\": [\n{}\n] }}", actions.join(",\n"))
        };
        assert!(parse_knowledge(&text(MAX_ACTIONS), Path::new("k.json")).is_ok());
        let error = parse_knowledge(&text(MAX_ACTIONS + 1), Path::new("k.json")).unwrap_err();
        assert_eq!(
            error.kind,
            KnowledgeErrorKind::TooMany {
                what: "actions",
                max: MAX_ACTIONS,
                constant: "MAX_ACTIONS"
            }
        );
        assert_eq!(error.field, "actions[64]");
        assert_eq!((error.line, error.column), (2 + MAX_ACTIONS, 1));
    }

    #[test]
    fn pattern_with_too_many_nodes_fails() {
        let nodes: Vec<String> = (0..=MAX_PATTERN_NODES)
            .map(|i| format!(r#""c{i}": "chair""#))
            .collect();
        let error = one_action(&format!(
            r#""pattern": {{ "nodes": {{ {} }} }}, "target": "c0", "effects": [ {{ "remove": "c0" }} ]"#,
            nodes.join(", ")
        ))
        .unwrap_err();
        assert!(
            matches!(
                error.kind,
                KnowledgeErrorKind::TooMany {
                    what: "pattern nodes",
                    max: 8,
                    ..
                }
            ),
            "{error}"
        );
        assert_eq!(error.field, "actions[0].pattern.nodes");
    }

    #[test]
    fn too_many_positions_or_too_large_numbers_fail() {
        let remove =
            r#""pattern": { "nodes": { "p": "person" } }, "target": "p", "effects": [ { "remove": "p" } ]"#;
        let error = one_action(&format!(r#"{remove}, "positions": {{ "circle": 1000000000 }}"#)).unwrap_err();
        assert_eq!(error.field, "actions[0].positions.circle");
        assert!(
            matches!(error.kind, KnowledgeErrorKind::InvalidNumber(ref m) if m.contains("MAX_ACTION_POSITIONS")),
            "{error}"
        );
        let circle = format!(r#"{remove}, "positions": {{ "circle": {MAX_ACTION_POSITIONS} }}"#);
        assert!(one_action(&circle).is_ok());

        let text = |distance: &str, cost: &str| {
            format!(
                r#"{{ "actions": [ {{ "label": "a", {remove}, "distance": {distance}, "cost": {cost} }} ] }}"#
            )
        };
        let error = parse_knowledge(&text("20.5", "0.3"), Path::new("k.json")).unwrap_err();
        assert_eq!(error.field, "actions[0].distance");
        assert_eq!(
            error.kind,
            KnowledgeErrorKind::InvalidNumber("20.5 is more than the limit of 20".to_owned())
        );
        let error = parse_knowledge(&text("0.5", "1e300"), Path::new("k.json")).unwrap_err();
        assert_eq!(error.field, "actions[0].cost");
        // A number past f64's range is refused by the JSON reader itself, with its position.
        let error = parse_knowledge(&text("0.5", "1e999"), Path::new("k.json")).unwrap_err();
        assert!(
            matches!(
                error.kind,
                KnowledgeErrorKind::Syntax(_) | KnowledgeErrorKind::Schema(_)
            ),
            "{error}"
        );
        assert!(error.line > 0 && error.column > 0);
    }

    #[test]
    fn knowledge_file_limits_and_fifo_fail() {
        use crate::input_file::{FileKind, InputFileError};
        use crate::limits::MAX_KNOWLEDGE_BYTES;

        let folder = std::env::temp_dir().join(format!("planner-knowledge-limits-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&folder);
        std::fs::create_dir_all(&folder).unwrap();
        let large = folder.join("large.json");
        let mut text = "{ \"actions\": [] }".to_owned();
        text.push_str(&" ".repeat(MAX_KNOWLEDGE_BYTES as usize + 1 - text.len()));
        std::fs::write(&large, &text).unwrap();
        let error = load_knowledge(&large).unwrap_err();
        assert_eq!(
            error.kind,
            KnowledgeErrorKind::File(InputFileError::TooLarge {
                size: MAX_KNOWLEDGE_BYTES + 1,
                max: MAX_KNOWLEDGE_BYTES
            })
        );
        assert_eq!((error.line, error.column), (0, 0));
        text.pop();
        std::fs::write(&large, &text).unwrap();
        assert!(load_knowledge(&large).is_ok());

        #[cfg(unix)]
        {
            let fifo = folder.join("fifo.json");
            assert!(std::process::Command::new("mkfifo")
                .arg(&fifo)
                .status()
                .unwrap()
                .success());
            let (sender, receiver) = std::sync::mpsc::channel();
            std::thread::spawn(move || sender.send(load_knowledge(&fifo).map(|_| ())).unwrap());
            let result = receiver
                .recv_timeout(std::time::Duration::from_secs(30))
                .expect("load_knowledge blocked on a FIFO");
            assert_eq!(
                result.unwrap_err().kind,
                KnowledgeErrorKind::File(InputFileError::NotRegularFile(FileKind::Fifo))
            );
            let error = load_knowledge(Path::new("/dev/zero")).unwrap_err();
            assert_eq!(
                error.kind,
                KnowledgeErrorKind::File(InputFileError::NotRegularFile(FileKind::CharacterDevice))
            );
        }
        let _ = std::fs::remove_dir_all(&folder);
    }
}
