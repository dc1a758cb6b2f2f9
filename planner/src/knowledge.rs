//! Prior knowledge of actions for ASTRON: subsystem-level affordances (Table 2.1), action
//! properties (Table 2.2) and their distances (Table 2.5), built in or loaded from JSON.
//!
//! The file format is documented in `fixtures/knowledge/README.md`.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::world::{ObjectIndex, Subsystem, World, WorldState};

/// Which objects an action condition accepts, by their state in the world.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObjectState {
    /// Any object with the label.
    Any,
    /// A person not seated on a chair.
    Standing,
    /// A person seated on a chair.
    Seated,
    /// A chair no present person sits on.
    Unoccupied,
}

/// A condition on an object: its label and state.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ObjectCondition {
    /// Required label.
    pub label: String,
    /// Required state.
    pub state: ObjectState,
}

impl ObjectCondition {
    /// True when object `index` of `world`, present in `state`, meets the condition.
    pub fn holds(&self, world: &World, index: ObjectIndex, state: &WorldState) -> bool {
        let object = &world.objects[index];
        if !state.present(index) || object.label != self.label || object.shape.is_none() {
            return false;
        }
        let seated = object.seated_on.is_some_and(|chair| state.present(chair));
        match self.state {
            ObjectState::Any => true,
            ObjectState::Standing => !seated,
            ObjectState::Seated => seated,
            ObjectState::Unoccupied => !world.chair_occupied(index, state),
        }
    }
}

/// Which object an action changes.
#[derive(Debug, Clone, PartialEq)]
pub enum Affected {
    /// The target itself (speech1: the person steps aside; manipulation: the chair is moved).
    Target,
    /// Another object near the target (speech2: the chair the asked person removes), with the
    /// range of centre-to-centre distances from the target, metres (Table 2.5: 0.5–2.0 m).
    Nearby {
        /// Condition on the affected object.
        condition: ObjectCondition,
        /// Smallest distance from the target, metres.
        min_distance: f64,
        /// Largest distance from the target, metres.
        max_distance: f64,
    },
}

/// What an action does to the affected object.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Effect {
    /// The object is no longer in the way.
    Removed,
}

impl Effect {
    /// The word used in `changes` (DESIGN.md §5).
    pub fn name(self) -> &'static str {
        match self {
            Effect::Removed => "removed",
        }
    }
}

/// One action of the prior knowledge.
#[derive(Debug, Clone, PartialEq)]
pub struct ActionKnowledge {
    /// Label (`speech1`, `speech2`, `manipulation`).
    pub label: String,
    /// What the robot says or does, for people reading a plan.
    pub description: String,
    /// Subsystems the action needs, all of them (Table 2.1).
    pub subsystems: BTreeSet<Subsystem>,
    /// True when the manipulator must hold nothing (a robot holding a bottle cannot move a chair).
    pub needs_free_manipulator: bool,
    /// The object the robot acts on.
    pub target: ObjectCondition,
    /// The object the action changes.
    pub affected: Affected,
    /// The change.
    pub effect: Effect,
    /// Action distance d_a from the target's centre to the robot, metres (Table 2.5).
    pub distance: f64,
    /// Cost in metres of movement (eq. 2.4: 0.3).
    pub cost: f64,
}

/// The prior knowledge of actions.
#[derive(Debug, Clone, PartialEq)]
pub struct Knowledge {
    /// Actions in file order; the order breaks ties.
    pub actions: Vec<ActionKnowledge>,
    /// Most environment changes in one plan (Algorithm 3: one).
    pub max_changes: usize,
}

/// One applicable action: which action, on which target, changing which object.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ActionInstance {
    /// Index into [`Knowledge::actions`].
    pub action: usize,
    /// Object acted on.
    pub target: ObjectIndex,
    /// Object changed.
    pub affected: ObjectIndex,
}

impl Knowledge {
    /// The dissertation's ASTRON knowledge: speech1 and speech2 by the speaker, manipulation by
    /// the manipulator (Tables 2.1, 2.2), d_s = 0.5 m, d_m = 1.0 m, speech2 range 0.5–2.0 m
    /// (Table 2.5), cost 0.3 each (eq. 2.4), one environment change.
    pub fn astron() -> Self {
        let person = |state| ObjectCondition {
            label: "person".to_owned(),
            state,
        };
        let chair = ObjectCondition {
            label: "chair".to_owned(),
            state: ObjectState::Unoccupied,
        };
        Self {
            actions: vec![
                ActionKnowledge {
                    label: "speech1".to_owned(),
                    description: "let me through".to_owned(),
                    subsystems: BTreeSet::from([Subsystem::Speaker]),
                    needs_free_manipulator: false,
                    target: person(ObjectState::Standing),
                    affected: Affected::Target,
                    effect: Effect::Removed,
                    distance: 0.5,
                    cost: 0.3,
                },
                ActionKnowledge {
                    label: "speech2".to_owned(),
                    description: "please remove the chair".to_owned(),
                    subsystems: BTreeSet::from([Subsystem::Speaker]),
                    needs_free_manipulator: false,
                    target: person(ObjectState::Standing),
                    affected: Affected::Nearby {
                        condition: chair.clone(),
                        min_distance: 0.5,
                        max_distance: 2.0,
                    },
                    effect: Effect::Removed,
                    distance: 0.5,
                    cost: 0.3,
                },
                ActionKnowledge {
                    label: "manipulation".to_owned(),
                    description: "move the chair out of the way".to_owned(),
                    subsystems: BTreeSet::from([Subsystem::Manipulator]),
                    needs_free_manipulator: true,
                    target: chair,
                    affected: Affected::Target,
                    effect: Effect::Removed,
                    distance: 1.0,
                    cost: 0.3,
                },
            ],
            max_changes: 1,
        }
    }

    /// True when the robot of `world` may execute the action: it has every subsystem, its
    /// configuration allows the label, and its manipulator is free if the action needs that.
    pub fn robot_can(&self, world: &World, action: usize) -> bool {
        let action = &self.actions[action];
        action.subsystems.is_subset(&world.robot.subsystems)
            && world.robot.may_use(&action.label)
            && !(action.needs_free_manipulator && world.robot.holding.is_some())
    }

    /// True when `instance` can be executed in `state` (robot, target and affected conditions).
    pub fn applicable(&self, world: &World, state: &WorldState, instance: &ActionInstance) -> bool {
        let action = &self.actions[instance.action];
        if !self.robot_can(world, instance.action) || !action.target.holds(world, instance.target, state) {
            return false;
        }
        match &action.affected {
            Affected::Target => instance.affected == instance.target,
            Affected::Nearby {
                condition,
                min_distance,
                max_distance,
            } => {
                let distance = (world.objects[instance.affected].pose.position
                    - world.objects[instance.target].pose.position)
                    .norm();
                instance.affected != instance.target
                    && condition.holds(world, instance.affected, state)
                    && distance >= *min_distance
                    && distance <= *max_distance
            }
        }
    }

    /// Every action instance applicable in `state`, ordered by action, target, affected.
    pub fn instances(&self, world: &World, state: &WorldState) -> Vec<ActionInstance> {
        let mut instances = Vec::new();
        for action in 0..self.actions.len() {
            if !self.robot_can(world, action) {
                continue;
            }
            for target in 0..world.objects.len() {
                let candidates: Vec<ObjectIndex> = match self.actions[action].affected {
                    Affected::Target => vec![target],
                    Affected::Nearby { .. } => (0..world.objects.len()).collect(),
                };
                for affected in candidates {
                    let instance = ActionInstance {
                        action,
                        target,
                        affected,
                    };
                    if self.applicable(world, state, &instance) {
                        instances.push(instance);
                    }
                }
            }
        }
        instances
    }
}

/// Errors of [`load_knowledge`], naming the file, the position and the field.
#[derive(Debug, Clone, PartialEq)]
pub struct KnowledgeError {
    /// The knowledge file.
    pub file: PathBuf,
    /// 1-based line (0 when the file could not be read).
    pub line: usize,
    /// 1-based column.
    pub column: usize,
    /// JSON path of the offending value.
    pub field: String,
    /// What is wrong.
    pub kind: KnowledgeErrorKind,
}

impl std::fmt::Display for KnowledgeError {
    /// `FILE:LINE:COLUMN: FIELD: message`; the position is left out when the file could not be
    /// read, the field when the error concerns the whole document.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:", self.file.display())?;
        if self.line > 0 {
            write!(f, "{}:{}:", self.line, self.column)?;
        }
        if !self.field.is_empty() {
            write!(f, " {}:", self.field)?;
        }
        write!(f, " {}", self.kind)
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
    /// An object state is not one of `any`, `standing`, `seated`, `unoccupied`.
    #[error("unknown object state `{0}`")]
    UnknownState(String),
    /// A distance, range or cost is not a finite non-negative number, or a range is reversed.
    #[error("{0}")]
    InvalidNumber(String),
    /// Two actions share a label.
    #[error("duplicate action label `{0}`")]
    DuplicateLabel(String),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct KnowledgeFile {
    #[serde(default = "one")]
    max_changes: usize,
    actions: Vec<ActionFile>,
}

fn one() -> usize {
    1
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ActionFile {
    label: String,
    #[serde(default)]
    description: String,
    subsystems: Vec<String>,
    #[serde(default)]
    needs_free_manipulator: bool,
    target: ConditionFile,
    #[serde(default)]
    affected: Option<AffectedFile>,
    #[serde(default = "removed")]
    effect: String,
    distance: f64,
    cost: f64,
}

fn removed() -> String {
    "removed".to_owned()
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ConditionFile {
    label: String,
    #[serde(default = "any")]
    state: String,
}

fn any() -> String {
    "any".to_owned()
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct AffectedFile {
    label: String,
    #[serde(default = "any")]
    state: String,
    within: [f64; 2],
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
    let error = |field: String, kind: KnowledgeErrorKind, position: Option<(usize, usize)>| {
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
        let field = crate::scenario::serde_field(e.path());
        let inner = e.into_inner();
        let kind = if inner.is_syntax() || inner.is_eof() {
            KnowledgeErrorKind::Syntax(strip_position(&inner.to_string()))
        } else {
            KnowledgeErrorKind::Schema(strip_position(&inner.to_string()))
        };
        error(
            field,
            kind,
            Some(crate::scenario::serde_position(
                text,
                inner.line(),
                inner.column(),
            )),
        )
    })?;
    deserializer.end().map_err(|e| {
        error(
            String::new(),
            KnowledgeErrorKind::Syntax(strip_position(&e.to_string())),
            Some(crate::scenario::serde_position(text, e.line(), e.column())),
        )
    })?;

    let locate = |field: &str| crate::scenario::locate_field(text, field);
    let mut actions = Vec::with_capacity(file.actions.len());
    let mut labels = BTreeSet::new();
    for (i, action) in file.actions.into_iter().enumerate() {
        let at = |name: &str| format!("actions[{i}].{name}");
        if !labels.insert(action.label.clone()) {
            let field = at("label");
            let position = locate(&field);
            return Err(error(
                field,
                KnowledgeErrorKind::DuplicateLabel(action.label),
                position,
            ));
        }
        let mut subsystems = BTreeSet::new();
        for (j, name) in action.subsystems.iter().enumerate() {
            let subsystem = Subsystem::from_name(name).ok_or_else(|| {
                let field = at(&format!("subsystems[{j}]"));
                let position = locate(&field);
                error(
                    field,
                    KnowledgeErrorKind::UnknownSubsystem(name.clone()),
                    position,
                )
            })?;
            subsystems.insert(subsystem);
        }
        let parse_state = |name: &str, field: String| {
            let state = match name {
                "any" => ObjectState::Any,
                "standing" => ObjectState::Standing,
                "seated" => ObjectState::Seated,
                "unoccupied" => ObjectState::Unoccupied,
                other => {
                    let position = locate(&field);
                    return Err(error(
                        field,
                        KnowledgeErrorKind::UnknownState(other.to_owned()),
                        position,
                    ));
                }
            };
            Ok(state)
        };
        let non_negative = |value: f64, field: String| {
            if value.is_finite() && value >= 0.0 {
                Ok(value)
            } else {
                let position = locate(&field);
                Err(error(
                    field,
                    KnowledgeErrorKind::InvalidNumber(format!("{value} is not a finite non-negative number")),
                    position,
                ))
            }
        };
        let target = ObjectCondition {
            label: action.target.label,
            state: parse_state(&action.target.state, at("target.state"))?,
        };
        let affected = match action.affected {
            None => Affected::Target,
            Some(affected) => {
                let [min_distance, max_distance] = affected.within;
                non_negative(min_distance, at("affected.within[0]"))?;
                non_negative(max_distance, at("affected.within[1]"))?;
                if min_distance > max_distance {
                    let field = at("affected.within");
                    let position = locate(&field);
                    return Err(error(
                        field,
                        KnowledgeErrorKind::InvalidNumber(format!(
                            "range {min_distance}–{max_distance} is reversed"
                        )),
                        position,
                    ));
                }
                Affected::Nearby {
                    condition: ObjectCondition {
                        label: affected.label,
                        state: parse_state(&affected.state, at("affected.state"))?,
                    },
                    min_distance,
                    max_distance,
                }
            }
        };
        let effect = match action.effect.as_str() {
            "removed" => Effect::Removed,
            other => {
                let field = at("effect");
                let position = locate(&field);
                return Err(error(
                    field,
                    KnowledgeErrorKind::Schema(format!("unknown effect `{other}`, expected `removed`")),
                    position,
                ));
            }
        };
        actions.push(ActionKnowledge {
            label: action.label,
            description: action.description,
            subsystems,
            needs_free_manipulator: action.needs_free_manipulator,
            target,
            affected,
            effect,
            distance: non_negative(action.distance, at("distance"))?,
            cost: non_negative(action.cost, at("cost"))?,
        });
    }
    Ok(Knowledge {
        actions,
        max_changes: file.max_changes,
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
    fn builtin_knowledge_round_trips_through_the_documented_file() {
        let path = Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../fixtures/knowledge/astron.json"
        ));
        let loaded = load_knowledge(path).unwrap();
        assert_eq!(loaded, Knowledge::astron());
    }

    #[test]
    fn unknown_subsystem_names_field_and_position_fails() {
        let text = r#"{ "actions": [
  { "label": "wave", "subsystems": ["flipper"], "target": { "label": "person" },
    "distance": 0.5, "cost": 0.3 } ] }"#;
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

    #[test]
    fn reversed_range_is_rejected() {
        let text = r#"{ "actions": [ { "label": "a", "subsystems": [], "target": { "label": "person" },
  "affected": { "label": "chair", "within": [2.0, 0.5] }, "distance": 0.5, "cost": 0.3 } ] }"#;
        let error = parse_knowledge(text, Path::new("k.json")).unwrap_err();
        assert_eq!(error.field, "actions[0].affected.within");
        assert!(matches!(error.kind, KnowledgeErrorKind::InvalidNumber(_)));
    }
}
