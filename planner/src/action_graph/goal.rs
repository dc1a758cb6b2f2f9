//! The task's goal scene (§3.4.1): facts resolved against the world's names, checked against a
//! world state's scene graph.

use super::ActionGraphBuildError;
use crate::scene::{NodeSelector, Relation, SceneGraph, SceneNode};
use crate::world::{ObjectIndex, World, WorldState};

/// A goal-scene fact with its names resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct GoalCondition {
    subject: GoalName,
    relation: Relation,
    object: GoalName,
}

#[derive(Debug, Clone, PartialEq)]
enum GoalName {
    Id(ObjectIndex),
    Selector(NodeSelector),
}

impl GoalName {
    fn accepts(&self, world: &World, node: SceneNode) -> bool {
        match (self, node) {
            (GoalName::Id(i), SceneNode::Object(j)) => *i == j,
            (GoalName::Id(_), _) => false,
            (GoalName::Selector(NodeSelector::Label(label)), SceneNode::Object(j)) => {
                world.objects[j].label == *label
            }
            (GoalName::Selector(NodeSelector::Robot), SceneNode::Robot) => true,
            (GoalName::Selector(NodeSelector::Subsystem(s)), SceneNode::Subsystem(t)) => *s == t,
            _ => false,
        }
    }
}

impl GoalCondition {
    /// True when the scene graph of `state` has the fact.
    pub fn holds(&self, world: &World, state: &WorldState) -> bool {
        SceneGraph::new(world, state).edges.iter().any(|&(a, r, b)| {
            r == self.relation && self.subject.accepts(world, a) && self.object.accepts(world, b)
        })
    }
}

/// The task's goal scene with names resolved: ids first, then labels, `robot` and subsystems.
pub fn resolve_goal_facts(world: &World) -> Result<Vec<GoalCondition>, ActionGraphBuildError> {
    let resolve = |index: usize, name: &str| -> Result<GoalName, ActionGraphBuildError> {
        if let Some(object) = world.object_index(name) {
            return Ok(GoalName::Id(object));
        }
        let selector = NodeSelector::from_word(name);
        let known = match &selector {
            NodeSelector::Label(label) => world.objects.iter().any(|o| o.label == *label),
            NodeSelector::Robot => true,
            NodeSelector::Subsystem(s) => world.robot.subsystems.contains(s),
        };
        if known {
            Ok(GoalName::Selector(selector))
        } else {
            Err(ActionGraphBuildError::UnknownGoalName {
                index,
                name: name.to_owned(),
            })
        }
    };
    world
        .task
        .goal_scene
        .iter()
        .enumerate()
        .map(|(index, fact)| {
            let relation = Relation::from_name(&fact.relation).ok_or_else(|| {
                ActionGraphBuildError::UnknownGoalRelation {
                    index,
                    relation: fact.relation.clone(),
                }
            })?;
            Ok(GoalCondition {
                subject: resolve(index, &fact.subject)?,
                relation,
                object: resolve(index, &fact.object)?,
            })
        })
        .collect()
}

/// True when every fact of the goal scene holds in `state` (true for no facts).
pub fn goal_scene_holds(facts: &[GoalCondition], world: &World, state: &WorldState) -> bool {
    facts.iter().all(|fact| fact.holds(world, state))
}
