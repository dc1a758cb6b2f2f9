//! The knowledge model the planner uses: actions with their subsystems, precondition pattern,
//! target, effects, distance, positions and cost, and how an action instance changes a world
//! state.

use std::collections::BTreeSet;

use crate::mpf::expression::Expression;
use crate::mpf::sensing::ImageCharacteristic;
use crate::scene::{Pattern, SceneGraph, SceneNode};
use crate::world::{ObjectIndex, Placement, Subsystem, World, WorldState};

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
