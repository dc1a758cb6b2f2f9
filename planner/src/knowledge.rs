//! Prior knowledge of actions: subsystem-level affordances, precondition patterns over the scene
//! graph, effects, action distances and positions, and costs.
//!
//! Two built-in knowledge sets, each kept as a readable JSON file beside this crate and parsed by
//! the same loader as any user file:
//! - [`Knowledge::astron`] (`planner/knowledge/astron.json`): ASTRON, Tables 2.1, 2.2 and 2.5 of
//!   the dissertation: speech1, speech2 and manipulation, each removing an object, at most one
//!   change per plan (Algorithm 3);
//! - [`Knowledge::wdag`] (`planner/knowledge/wdag.json`): the WDAG, Table 3.1 and §3.5: pick up,
//!   place, push, speech, don't disturb and handover, any number of changes.
//!
//! The file format is documented in `fixtures/knowledge/README.md`.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::mpf::expression::{Expression, ExpressionError};
use crate::mpf::handover::DEFAULT_ACTION_POSITION_THRESHOLD;
use crate::mpf::sensing::ImageCharacteristic;
use crate::scene::{AbsentEnd, NodeSelector, Pattern, Relation, SceneGraph, SceneNode};
use crate::world::{ObjectIndex, Placement, Subsystem, World, WorldState};

/// The built-in ASTRON knowledge file.
pub const ASTRON_KNOWLEDGE: &str = include_str!("../knowledge/astron.json");
/// The built-in WDAG knowledge file.
pub const WDAG_KNOWLEDGE: &str = include_str!("../knowledge/wdag.json");

/// Object labels every knowledge file may use; a file adds its own with `"labels"`.
pub const KNOWN_LABELS: [&str; 5] = ["person", "chair", "table", "bottle", "wall"];

/// Where the robot stands to execute an action.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Positions {
    /// ASTRON (eq. 2.3): towards each movement node that neighbours the target in a Delaunay
    /// triangulation, at the action distance from the target's centre.
    TowardsNodes,
    /// WDAG (§3.3.5): this many points on a circle of the action distance around the target,
    /// the first in the target's heading.
    Circle(usize),
    /// §4.8.2's comparison: the deepest local minimum of the action model's field (model plus
    /// obstacle potential, [`crate::mpf::handover`]), whatever its depth. Needs an
    /// `action_model`.
    SingleMinimum,
    /// §4.7.3: every local minimum of the action model's field below the model's threshold
    /// (default −0.8, §4.8.2). Needs an `action_model`; the default when there is one.
    LocalMinima,
}

/// What the action distance is measured from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeasuredFrom {
    /// The target's centre (ASTRON, eq. 2.3).
    Centre,
    /// The target's outline, taken as its circumscribed disc (WDAG, Table 3.1: a robot cannot
    /// stand 0.5 m from the centre of a 0.8 m table it places a bottle on).
    Outline,
}

/// One change an action makes, on pattern variables.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EffectOp {
    /// The object is no longer in the way.
    Remove(usize),
    /// The robot picks the object up.
    Pick(usize),
    /// The robot puts the object it holds on the support.
    Place(usize, usize),
    /// The object goes into the container (a chair pushed under its table).
    Tuck(usize, usize),
    /// The robot hands the object it holds to the person.
    Give(usize, usize),
}

impl EffectOp {
    /// The variable whose object changes.
    pub fn changed(&self) -> usize {
        match *self {
            EffectOp::Remove(v)
            | EffectOp::Pick(v)
            | EffectOp::Place(v, _)
            | EffectOp::Tuck(v, _)
            | EffectOp::Give(v, _) => v,
        }
    }
}

/// An action model for potential-field action positions (§4.7.3): an expression in `d` (metres
/// from the target's centre) and `theta` (radians from its front), compiled once, and the
/// threshold below which a local minimum of model plus obstacle potential is an action
/// position ([`Positions::LocalMinima`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ActionModel {
    /// The compiled expression.
    pub expression: Expression,
    /// Threshold on the combined field (default
    /// [`DEFAULT_ACTION_POSITION_THRESHOLD`], −0.8, §4.8.2).
    pub threshold: f64,
}

/// One action of the prior knowledge.
#[derive(Debug, Clone, PartialEq)]
pub struct ActionKnowledge {
    /// Label (`speech1`, `pick_up`, …).
    pub label: String,
    /// What the robot says or does, for people reading a plan.
    pub description: String,
    /// Subsystems the action needs, all of them (Table 2.1).
    pub subsystems: BTreeSet<Subsystem>,
    /// The precondition.
    pub pattern: Pattern,
    /// The variable of the object the robot acts on.
    pub target: usize,
    /// The changes, in order.
    pub effects: Vec<EffectOp>,
    /// Appropriate distance d_a from the target's centre, metres (Tables 2.5, 3.1).
    pub distance: f64,
    /// What `distance` is measured from.
    pub measured_from: MeasuredFrom,
    /// Where the action positions are.
    pub positions: Positions,
    /// Cost in metres of movement (eq. 2.4: 0.3).
    pub cost: f64,
    /// Optional potential-field action model.
    pub action_model: Option<ActionModel>,
    /// For a blocking action (`don't disturb`): the labels of actions it does *not* remove from
    /// the objects it matches. `None` for ordinary actions.
    pub blocks_except: Option<BTreeSet<String>>,
}

/// The prior knowledge of actions.
#[derive(Debug, Clone, PartialEq)]
pub struct Knowledge {
    /// Actions in file order; the order breaks ties.
    pub actions: Vec<ActionKnowledge>,
    /// Most actions in one plan; `None` = no limit but the world-state cap.
    pub max_changes: Option<usize>,
    /// The camera's image characteristic r^I (eq. 4.3's documented replacement unless the file
    /// gives an expression in `d` and `theta`), for the potential-field approach.
    pub image_characteristic: ImageCharacteristic,
}

/// One applicable action: which action, with which scene nodes.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ActionInstance {
    /// Index into [`Knowledge::actions`].
    pub action: usize,
    /// One scene node per pattern variable.
    pub binding: Vec<SceneNode>,
    /// The object acted on.
    pub target: ObjectIndex,
    /// The object the first effect changes.
    pub affected: ObjectIndex,
}

/// One environment or robot change, as reported in `changes`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Change {
    /// The changed object.
    pub object: ObjectIndex,
    /// Its new placement.
    pub placement: Placement,
}

impl Change {
    /// `"<id> <effect>"` (DESIGN.md §5): `chair2 removed`, `bottle1 on table4`, `bottle1 held`,
    /// `chair2 in table1`, `bottle1 held by person4`.
    pub fn describe(&self, world: &World) -> String {
        let id = &world.objects[self.object].id;
        match self.placement {
            Placement::Removed => format!("{id} removed"),
            Placement::Free => format!("{id} free"),
            Placement::On(support) => format!("{id} on {}", world.objects[support].id),
            Placement::In(container) => format!("{id} in {}", world.objects[container].id),
            Placement::HeldByRobot => format!("{id} held"),
            Placement::HeldBy(person) => format!("{id} held by {}", world.objects[person].id),
        }
    }
}

impl ActionKnowledge {
    /// Whether the robot needs a clear line to the target to act: for geometric positions yes;
    /// an action model's field already says where its action works (a handover reaches over
    /// the corner of the person's table, §4.7.3).
    pub fn needs_line_of_sight(&self) -> bool {
        matches!(self.positions, Positions::TowardsNodes | Positions::Circle(_))
    }

    /// Distance from the target's centre at which the robot's centre stands.
    pub fn reach(&self, world: &World, target: ObjectIndex) -> f64 {
        match self.measured_from {
            MeasuredFrom::Centre => self.distance,
            MeasuredFrom::Outline => {
                self.distance + world.objects[target].shape.map_or(0.0, |s| s.circumradius())
            }
        }
    }
}

impl Knowledge {
    /// The dissertation's ASTRON knowledge (Tables 2.1, 2.2, 2.5; one change).
    pub fn astron() -> Self {
        parse_knowledge(ASTRON_KNOWLEDGE, Path::new("planner/knowledge/astron.json"))
            .unwrap_or_else(|error| panic!("the built-in ASTRON knowledge is valid: {error}"))
    }

    /// The dissertation's WDAG knowledge (Table 3.1, §3.5; any number of changes).
    pub fn wdag() -> Self {
        parse_knowledge(WDAG_KNOWLEDGE, Path::new("planner/knowledge/wdag.json"))
            .unwrap_or_else(|error| panic!("the built-in WDAG knowledge is valid: {error}"))
    }

    /// True when the robot of `world` may execute the action: it has every subsystem and its
    /// configuration allows the label.
    pub fn robot_can(&self, world: &World, action: usize) -> bool {
        let action = &self.actions[action];
        action.subsystems.is_subset(&world.robot.subsystems) && world.robot.may_use(&action.label)
    }

    /// True when `instance` is applicable in `state`.
    pub fn applicable(&self, world: &World, state: &WorldState, instance: &ActionInstance) -> bool {
        self.instances(world, state).contains(instance)
    }

    /// Every action instance applicable in `state`, ordered by action, then match order.
    ///
    /// Blocking actions (`don't disturb`) are matched first; an ordinary action whose target or
    /// changed object a blocking match covers is left out unless the blocking action excepts its
    /// label.
    pub fn instances(&self, world: &World, state: &WorldState) -> Vec<ActionInstance> {
        let graph = SceneGraph::new(world, state);
        let mut blocked: Vec<(ObjectIndex, &BTreeSet<String>)> = Vec::new();
        for action in &self.actions {
            let Some(except) = &action.blocks_except else {
                continue;
            };
            for binding in action.pattern.matches(world, state, &graph) {
                for node in binding {
                    if let SceneNode::Object(object) = node {
                        blocked.push((object, except));
                    }
                }
            }
        }
        let mut instances = Vec::new();
        for (index, action) in self.actions.iter().enumerate() {
            if action.blocks_except.is_some() || !self.robot_can(world, index) {
                continue;
            }
            for binding in action.pattern.matches(world, state, &graph) {
                let (SceneNode::Object(target), Some(SceneNode::Object(affected))) = (
                    binding[action.target],
                    action.effects.first().map(|e| binding[e.changed()]),
                ) else {
                    continue;
                };
                let is_blocked = |object: ObjectIndex| {
                    blocked
                        .iter()
                        .any(|(o, except)| *o == object && !except.contains(&action.label))
                };
                if is_blocked(target) || is_blocked(affected) {
                    continue;
                }
                instances.push(ActionInstance {
                    action: index,
                    binding,
                    target,
                    affected,
                });
            }
        }
        instances
    }

    /// The state after executing `instance` in `state`, and the changes it made.
    pub fn apply(&self, instance: &ActionInstance, state: &WorldState) -> (WorldState, Vec<Change>) {
        let mut next = state.clone();
        let mut changes = Vec::new();
        let object = |variable: usize| match instance.binding[variable] {
            SceneNode::Object(i) => Some(i),
            _ => None,
        };
        for effect in &self.actions[instance.action].effects {
            let change = match *effect {
                EffectOp::Remove(v) => object(v).map(|o| (o, Placement::Removed)),
                EffectOp::Pick(v) => object(v).map(|o| (o, Placement::HeldByRobot)),
                EffectOp::Place(v, support) => {
                    object(v).zip(object(support)).map(|(o, s)| (o, Placement::On(s)))
                }
                EffectOp::Tuck(v, container) => object(v)
                    .zip(object(container))
                    .map(|(o, c)| (o, Placement::In(c))),
                EffectOp::Give(v, person) => object(v)
                    .zip(object(person))
                    .map(|(o, p)| (o, Placement::HeldBy(p))),
            };
            if let Some((object, placement)) = change {
                next.placements[object] = placement;
                changes.push(Change { object, placement });
            }
        }
        (next, changes)
    }
}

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
        crate::json_span::write_positioned(f, &self.file, self.line, self.column, &self.field, &self.kind)
    }
}

impl std::error::Error for KnowledgeError {}

/// What is wrong with a knowledge file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KnowledgeErrorKind {
    /// The file could not be read.
    #[error("cannot read the file: {0}")]
    Io(String),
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

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct KnowledgeFile {
    #[serde(default)]
    max_changes: Option<usize>,
    #[serde(default)]
    labels: Vec<String>,
    #[serde(default)]
    image_characteristic: Option<String>,
    actions: Vec<ActionFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ActionFile {
    label: String,
    #[serde(default)]
    description: String,
    #[serde(default)]
    subsystems: Vec<String>,
    pattern: PatternFile,
    #[serde(default)]
    target: Option<String>,
    #[serde(default)]
    effects: Vec<EffectFile>,
    #[serde(default)]
    distance: f64,
    #[serde(default)]
    measured_from: Option<String>,
    #[serde(default)]
    positions: Option<PositionsFile>,
    #[serde(default)]
    cost: f64,
    #[serde(default)]
    action_model: Option<ActionModelFile>,
    #[serde(default)]
    blocks: Option<BlocksFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PatternFile {
    nodes: std::collections::BTreeMap<String, String>,
    #[serde(default)]
    edges: Vec<[String; 3]>,
    #[serde(default)]
    absent: Vec<[String; 3]>,
    #[serde(default)]
    distances: Vec<DistanceFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct DistanceFile {
    between: [String; 2],
    within: [f64; 2],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
enum EffectFile {
    Remove(String),
    Pick(String),
    Place([String; 2]),
    Tuck([String; 2]),
    Give([String; 2]),
}

#[derive(Deserialize)]
#[serde(untagged)]
enum PositionsFile {
    Named(String),
    Circle { circle: usize },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ActionModelFile {
    expression: String,
    #[serde(default)]
    threshold: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BlocksFile {
    #[serde(default)]
    except: Vec<String>,
}

/// Reads a knowledge file (format: `fixtures/knowledge/README.md`).
pub fn load_knowledge(path: &Path) -> Result<Knowledge, KnowledgeError> {
    let text = std::fs::read_to_string(path).map_err(|e| KnowledgeError {
        file: path.to_owned(),
        line: 0,
        column: 0,
        field: String::new(),
        kind: KnowledgeErrorKind::Io(e.to_string()),
    })?;
    parse_knowledge(&text, path)
}

/// Parses knowledge JSON; `origin` names the file in errors.
pub fn parse_knowledge(text: &str, origin: &Path) -> Result<Knowledge, KnowledgeError> {
    let error_at = |field: String, kind: KnowledgeErrorKind, position: Option<(usize, usize)>| {
        let (line, column) = position.unwrap_or((1, 1));
        KnowledgeError {
            file: origin.to_owned(),
            line,
            column,
            field,
            kind,
        }
    };
    let mut deserializer = serde_json::Deserializer::from_str(text);
    let file: KnowledgeFile = serde_path_to_error::deserialize(&mut deserializer).map_err(|e| {
        let field = crate::json_span::serde_field(e.path());
        let inner = e.into_inner();
        let kind = if inner.is_syntax() || inner.is_eof() {
            KnowledgeErrorKind::Syntax(strip_position(&inner.to_string()))
        } else {
            KnowledgeErrorKind::Schema(strip_position(&inner.to_string()))
        };
        error_at(
            field,
            kind,
            Some(crate::json_span::serde_position(
                text,
                inner.line(),
                inner.column(),
            )),
        )
    })?;
    deserializer.end().map_err(|e| {
        error_at(
            String::new(),
            KnowledgeErrorKind::Syntax(strip_position(&e.to_string())),
            Some(crate::json_span::serde_position(text, e.line(), e.column())),
        )
    })?;
    let error = |field: String, kind: KnowledgeErrorKind| {
        let position = crate::json_span::locate_field(text, &field);
        error_at(field, kind, position)
    };

    let labels: BTreeSet<String> = KNOWN_LABELS
        .iter()
        .map(|l| (*l).to_owned())
        .chain(file.labels)
        .collect();
    let mut actions = Vec::with_capacity(file.actions.len());
    let mut action_labels = BTreeSet::new();
    for (i, action) in file.actions.into_iter().enumerate() {
        let at = |name: &str| format!("actions[{i}].{name}");
        if !action_labels.insert(action.label.clone()) {
            return Err(error(
                at("label"),
                KnowledgeErrorKind::DuplicateLabel(action.label),
            ));
        }
        let mut subsystems = BTreeSet::new();
        for (j, name) in action.subsystems.iter().enumerate() {
            let subsystem = Subsystem::from_name(name).ok_or_else(|| {
                error(
                    at(&format!("subsystems[{j}]")),
                    KnowledgeErrorKind::UnknownSubsystem(name.clone()),
                )
            })?;
            subsystems.insert(subsystem);
        }

        // Pattern.
        let selector = |word: &str, field: String| {
            let selector = NodeSelector::from_word(word);
            match &selector {
                NodeSelector::Label(label) if !labels.contains(label) => {
                    Err(error(field, KnowledgeErrorKind::UnknownLabel(label.clone())))
                }
                _ => Ok(selector),
            }
        };
        let mut pattern_nodes = Vec::new();
        for (name, word) in &action.pattern.nodes {
            pattern_nodes.push((
                name.clone(),
                selector(word, at(&format!("pattern.nodes.{name}")))?,
            ));
        }
        let declared = Pattern {
            nodes: pattern_nodes,
            ..Pattern::default()
        };
        let variable = |name: &str, field: String| {
            declared
                .variable(name)
                .ok_or_else(|| error(field, KnowledgeErrorKind::UnknownVariable(name.to_owned())))
        };
        let relation = |name: &str, field: String| {
            Relation::from_name(name)
                .ok_or_else(|| error(field, KnowledgeErrorKind::UnknownRelation(name.to_owned())))
        };
        let mut edges = Vec::new();
        for (j, [from, rel, to]) in action.pattern.edges.iter().enumerate() {
            let field = |k: usize| at(&format!("pattern.edges[{j}][{k}]"));
            edges.push((
                variable(from, field(0))?,
                relation(rel, field(1))?,
                variable(to, field(2))?,
            ));
        }
        let mut absent = Vec::new();
        for (j, [from, rel, to]) in action.pattern.absent.iter().enumerate() {
            let field = |k: usize| at(&format!("pattern.absent[{j}][{k}]"));
            let end = |word: &str, field: String| -> Result<AbsentEnd, KnowledgeError> {
                if word == "*" {
                    Ok(AbsentEnd::Anything)
                } else if let Some(v) = declared.variable(word) {
                    Ok(AbsentEnd::Variable(v))
                } else {
                    Ok(AbsentEnd::Any(selector(word, field)?))
                }
            };
            absent.push((end(from, field(0))?, relation(rel, field(1))?, end(to, field(2))?));
        }
        let mut distances = Vec::new();
        for (j, constraint) in action.pattern.distances.iter().enumerate() {
            let field = |name: &str| at(&format!("pattern.distances[{j}].{name}"));
            let a = variable(&constraint.between[0], field("between[0]"))?;
            let b = variable(&constraint.between[1], field("between[1]"))?;
            let [min, max] = constraint.within;
            if !(min.is_finite() && max.is_finite() && min >= 0.0 && min <= max) {
                return Err(error(
                    field("within"),
                    KnowledgeErrorKind::InvalidNumber(format!(
                        "range {min}–{max} is not an ordered pair of non-negative numbers"
                    )),
                ));
            }
            distances.push((a, b, min, max));
        }
        let pattern = Pattern {
            nodes: declared.nodes.clone(),
            edges,
            absent,
            distances,
        };

        let blocks_except = action
            .blocks
            .map(|b| b.except.into_iter().collect::<BTreeSet<String>>());
        let is_object_variable = |v: usize| matches!(pattern.nodes[v].1, NodeSelector::Label(_));

        // Target and effects (a blocking action has neither).
        let target = match (&action.target, &blocks_except) {
            (Some(name), _) => {
                let v = variable(name, at("target"))?;
                if !is_object_variable(v) {
                    return Err(error(
                        at("target"),
                        KnowledgeErrorKind::ContradictoryEffect(format!(
                            "the target `{name}` must be an object, not the robot or a subsystem"
                        )),
                    ));
                }
                v
            }
            (None, Some(_)) => 0,
            (None, None) => {
                return Err(error(
                    at("target"),
                    KnowledgeErrorKind::Schema("missing field `target`".to_owned()),
                ));
            }
        };
        let mut effects = Vec::new();
        let mut changed = BTreeSet::new();
        for (j, effect) in action.effects.iter().enumerate() {
            let field = at(&format!("effects[{j}]"));
            let pair = |names: &[String; 2]| -> Result<(usize, usize), KnowledgeError> {
                Ok((
                    variable(&names[0], field.clone())?,
                    variable(&names[1], field.clone())?,
                ))
            };
            let op = match effect {
                EffectFile::Remove(v) => EffectOp::Remove(variable(v, field.clone())?),
                EffectFile::Pick(v) => EffectOp::Pick(variable(v, field.clone())?),
                EffectFile::Place(names) => pair(names).map(|(a, b)| EffectOp::Place(a, b))?,
                EffectFile::Tuck(names) => pair(names).map(|(a, b)| EffectOp::Tuck(a, b))?,
                EffectFile::Give(names) => pair(names).map(|(a, b)| EffectOp::Give(a, b))?,
            };
            let contradiction = |message: String| {
                Err(error(
                    field.clone(),
                    KnowledgeErrorKind::ContradictoryEffect(message),
                ))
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
            if let Some(&v) = object_variables.iter().find(|&&v| !is_object_variable(v)) {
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
        if blocks_except.is_none() && effects.is_empty() {
            return Err(error(
                at("effects"),
                KnowledgeErrorKind::ContradictoryEffect(
                    "an action other than a blocking one must change something".to_owned(),
                ),
            ));
        }
        let non_negative = |value: f64, field: String| {
            if value.is_finite() && value >= 0.0 {
                Ok(value)
            } else {
                Err(error(
                    field,
                    KnowledgeErrorKind::InvalidNumber(format!("{value} is not a finite non-negative number")),
                ))
            }
        };
        let positions = match action.positions {
            None if action.action_model.is_some() => Positions::LocalMinima,
            None => Positions::Circle(4),
            Some(PositionsFile::Named(name)) => match name.as_str() {
                "towards_nodes" => Positions::TowardsNodes,
                "single_minimum" | "local_minima" if action.action_model.is_none() => {
                    return Err(error(
                        at("positions"),
                        KnowledgeErrorKind::Schema(format!(
                            "positions `{name}` are minima of the action model's field; the action has no `action_model`"
                        )),
                    ));
                }
                "single_minimum" => Positions::SingleMinimum,
                "local_minima" => Positions::LocalMinima,
                _ => {
                    return Err(error(
                        at("positions"),
                        KnowledgeErrorKind::Schema(format!(
                            "unknown positions `{name}`, expected `towards_nodes`, `single_minimum`, `local_minima` or {{\"circle\": N}}"
                        )),
                    ));
                }
            },
            Some(PositionsFile::Circle { circle: 0 }) => {
                return Err(error(
                    at("positions.circle"),
                    KnowledgeErrorKind::InvalidNumber("at least one action position".to_owned()),
                ));
            }
            Some(PositionsFile::Circle { circle }) => Positions::Circle(circle),
        };
        let measured_from = match action.measured_from.as_deref() {
            None | Some("centre") => MeasuredFrom::Centre,
            Some("outline") => MeasuredFrom::Outline,
            Some(other) => {
                return Err(error(
                    at("measured_from"),
                    KnowledgeErrorKind::Schema(format!("unknown `{other}`, expected `centre` or `outline`")),
                ));
            }
        };
        let action_model = match action.action_model {
            None => None,
            Some(model) => {
                let threshold = model.threshold.unwrap_or(DEFAULT_ACTION_POSITION_THRESHOLD);
                if !threshold.is_finite() {
                    return Err(error(
                        at("action_model.threshold"),
                        KnowledgeErrorKind::InvalidNumber("not finite".to_owned()),
                    ));
                }
                let expression = Expression::parse(&model.expression)
                    .map_err(|e| error(at("action_model.expression"), e.into()))?;
                Some(ActionModel {
                    expression,
                    threshold,
                })
            }
        };
        actions.push(ActionKnowledge {
            label: action.label,
            description: action.description,
            subsystems,
            pattern,
            target,
            effects,
            distance: non_negative(action.distance, at("distance"))?,
            measured_from,
            positions,
            cost: non_negative(action.cost, at("cost"))?,
            action_model,
            blocks_except,
        });
    }
    let image_characteristic = match file.image_characteristic {
        None => ImageCharacteristic::BuiltIn,
        Some(text) => ImageCharacteristic::Expression(Box::new(
            Expression::parse(&text).map_err(|e| error("image_characteristic".to_owned(), e.into()))?,
        )),
    };
    Ok(Knowledge {
        actions,
        max_changes: file.max_changes,
        image_characteristic,
    })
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
    fn builtin_knowledge_files_parse() {
        let astron = Knowledge::astron();
        assert_eq!(
            astron
                .actions
                .iter()
                .map(|a| a.label.as_str())
                .collect::<Vec<_>>(),
            ["speech1", "speech2", "manipulation"]
        );
        assert_eq!(astron.max_changes, Some(1));
        let wdag = Knowledge::wdag();
        assert_eq!(
            wdag.actions.iter().map(|a| a.label.as_str()).collect::<Vec<_>>(),
            ["pick_up", "place", "push", "speech", "dont_disturb", "handover"]
        );
        assert_eq!(wdag.max_changes, None);
    }

    #[test]
    fn builtin_handover_takes_local_minima_of_the_default_model() {
        let wdag = Knowledge::wdag();
        let handover = wdag.actions.iter().find(|a| a.label == "handover").unwrap();
        assert_eq!(handover.positions, Positions::LocalMinima);
        let model = handover.action_model.as_ref().unwrap();
        assert_eq!(
            model.expression.text(),
            crate::mpf::handover::DEFAULT_HANDOVER_MODEL
        );
        assert_eq!(model.threshold, DEFAULT_ACTION_POSITION_THRESHOLD);
        assert_eq!(wdag.image_characteristic, ImageCharacteristic::BuiltIn);
    }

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

    #[test]
    fn unknown_label_in_pattern_fails() {
        let error = one_action(
            r#""pattern": { "nodes": { "c": "chiar" } }, "target": "c", "effects": [ { "remove": "c" } ]"#,
        )
        .unwrap_err();
        assert_eq!(error.kind, KnowledgeErrorKind::UnknownLabel("chiar".to_owned()));
        assert_eq!(error.field, "actions[0].pattern.nodes.c");
    }

    #[test]
    fn unknown_relation_fails() {
        let error = one_action(
            r#""pattern": { "nodes": { "c": "chair", "t": "table" }, "edges": [["c", "under", "t"]] }, "target": "c", "effects": [ { "remove": "c" } ]"#,
        )
        .unwrap_err();
        assert_eq!(
            error.kind,
            KnowledgeErrorKind::UnknownRelation("under".to_owned())
        );
        assert_eq!(error.field, "actions[0].pattern.edges[0][1]");
    }

    #[test]
    fn pattern_naming_nothing_fails() {
        let error = one_action(
            r#""pattern": { "nodes": { "c": "chair" } }, "target": "x", "effects": [ { "remove": "c" } ]"#,
        )
        .unwrap_err();
        assert_eq!(error.kind, KnowledgeErrorKind::UnknownVariable("x".to_owned()));
        assert_eq!(error.field, "actions[0].target");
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
}
