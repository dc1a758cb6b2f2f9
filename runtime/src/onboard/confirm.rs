//! Effect confirmation: the perceived world, not the executive's word, says an action worked
//! and a goal scene is reached.
//!
//! - When a plan is installed, [`expected_effects`] replays its action steps through the
//!   knowledge, state after state, and keeps for each action the placements it should change,
//!   in wire terms (object id, [`relation_kind`] code, related id) with the placement before.
//! - After an action's `hri/result` says it succeeded, the executor holds still until the
//!   semantic map (`perception/objects`) shows every expected placement
//!   ([`ExpectedEffects::check`]): [`Confirmation::Confirmed`] ends the step;
//!   [`Confirmation::Contradicted`] (an object in a third placement) and no confirmation
//!   within the timeout are a failed action, which re-plans. An object still in its placement
//!   from before is not a contradiction yet: the map may lag the result.
//! - At the end of a plan whose task has a goal scene, [`goal_shown`] checks every fact against
//!   the perceived world; the task is done only when perception shows them all.
//!
//! "Removed" (a person who let the robot through, a chair taken away) is confirmed by an
//! object that is gone from the map, marked removed, or free at least [`MOVED_AWAY`] from where
//! it stood: a person steps aside rather than vanish.
//!
//! [`ExpectedEffects::check`] does not allocate (names are compared as wire names); the
//! expectations are made once per plan, and [`goal_shown`] converts the map into a planner
//! world, so the executor calls it only when the map's revision changed.

use perception_bridge::convert::{placement_relation, world_with_objects};
use perception_bridge::wire::{relation_kind, ObjectWire, WireName};
use planner::action_graph::{goal_scene_holds, resolve_goal_facts};
use planner::knowledge::Knowledge;
use planner::plan::PlanStep;
use planner::world::{Placement, World};

/// Most placements one action changes that are checked (the built-in actions change one or
/// two); further ones are not checked.
pub const MAX_EFFECTS: usize = 4;

/// An object expected "removed" that stands free at least this far from where it stood has
/// moved out of the way, metres.
pub const MOVED_AWAY: f64 = 0.3;

/// How long the semantic map may take to show an action's effect, seconds: the simulated
/// world publishes it with the result; a mapping process on the robot takes longer.
pub const CONFIRM_TIMEOUT_S: f64 = 5.0;

/// One placement an action should make, in wire terms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExpectedPlacement {
    /// The object's id.
    pub object: WireName,
    /// Its [`relation_kind`] after the action.
    pub relation: u8,
    /// The related object after the action (empty when the relation names none).
    pub target: WireName,
    /// Its relation before the action.
    pub relation_before: u8,
    /// The related object before the action.
    pub target_before: WireName,
    /// Its position before the action, map frame.
    pub position_before: [f64; 2],
}

/// What the semantic map says about an action's expected effects.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Confirmation {
    /// Every expected placement is shown.
    Confirmed,
    /// Not yet: some object is still as it was, or not seen.
    Pending,
    /// An object is in a placement that is neither the one before nor the expected one.
    Contradicted {
        /// The object.
        object: WireName,
    },
}

/// The placements one action step should make.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ExpectedEffects {
    placements: heapless::Vec<ExpectedPlacement, MAX_EFFECTS>,
}

impl ExpectedEffects {
    /// The expected placements.
    pub fn placements(&self) -> &[ExpectedPlacement] {
        &self.placements
    }

    /// Checks the semantic map `objects` against every expected placement. Does not allocate.
    pub fn check(&self, objects: &[ObjectWire]) -> Confirmation {
        let mut all = true;
        for expected in &self.placements {
            match check_one(expected, objects) {
                Confirmation::Confirmed => {}
                Confirmation::Pending => all = false,
                contradicted => return contradicted,
            }
        }
        if all {
            Confirmation::Confirmed
        } else {
            Confirmation::Pending
        }
    }
}

fn check_one(expected: &ExpectedPlacement, objects: &[ObjectWire]) -> Confirmation {
    let Some(seen) = objects.iter().find(|o| o.id == expected.object) else {
        // Gone from the map: removed, as expected or not yet known.
        return if expected.relation == relation_kind::REMOVED {
            Confirmation::Confirmed
        } else {
            Confirmation::Pending
        };
    };
    let moved =
        (seen.pose[0] - expected.position_before[0]).hypot(seen.pose[1] - expected.position_before[1]);
    let as_before =
        seen.relation == expected.relation_before && seen.relation_target == expected.target_before;
    if seen.relation == expected.relation && seen.relation_target == expected.target {
        return Confirmation::Confirmed;
    }
    if expected.relation == relation_kind::REMOVED
        && seen.relation == relation_kind::NONE
        && moved >= MOVED_AWAY
    {
        // Stepped aside: free, somewhere else.
        return Confirmation::Confirmed;
    }
    if as_before && (expected.relation != relation_kind::REMOVED || moved < MOVED_AWAY) {
        return Confirmation::Pending;
    }
    Confirmation::Contradicted {
        object: expected.object,
    }
}

/// The expected effects of each step of `steps` (`None` for movements), planned in `world`
/// from its initial state: each action is applied to the state the previous ones left.
pub fn expected_effects(
    knowledge: &Knowledge,
    world: &World,
    steps: &[PlanStep],
) -> Vec<Option<ExpectedEffects>> {
    let name = |index: usize| WireName::new(&world.objects[index].id).unwrap_or(WireName::EMPTY);
    let target_name = |target: Option<usize>| target.map_or(WireName::EMPTY, name);
    let mut state = world.initial_state();
    steps
        .iter()
        .map(|step| {
            let PlanStep::Action { instance, .. } = step else {
                return None;
            };
            let (next, changes) = knowledge.apply(instance, &state);
            let mut effects = ExpectedEffects::default();
            for change in changes {
                let before = state.placements[change.object];
                let (relation_before, target_before) = placement_relation(world, change.object, before);
                let (relation, target) = placement_relation(world, change.object, change.placement);
                let position_before = match before {
                    Placement::Removed => world.objects[change.object].pose.position,
                    _ => {
                        world
                            .placed_pose(change.object, &state)
                            .unwrap_or(world.objects[change.object].pose)
                            .position
                    }
                };
                // Beyond MAX_EFFECTS, the rest are not checked (see there).
                let _ = effects.placements.push(ExpectedPlacement {
                    object: name(change.object),
                    relation,
                    target: target_name(target),
                    relation_before,
                    target_before: target_name(target_before),
                    position_before: [position_before.x, position_before.y],
                });
            }
            state = next;
            Some(effects)
        })
        .collect()
}

/// True when the perceived world — `template` (the world planned in: map, robot, task) with
/// the semantic map `objects` — shows every fact of the task's goal scene. A map that does not
/// convert, or a fact that names nothing in it, shows nothing. Allocates (a planner world).
pub fn goal_shown(template: &World, objects: &[ObjectWire]) -> bool {
    let Ok(world) = world_with_objects(template, objects) else {
        return false;
    };
    let Ok(facts) = resolve_goal_facts(&world) else {
        return false;
    };
    goal_scene_holds(&facts, &world, &world.initial_state())
}

#[cfg(test)]
mod tests {
    use super::*;
    use perception_bridge::convert::objects_frame;
    use perception_bridge::wire::Header;
    use planner::action_graph::ActionGraphParams;
    use planner::methods::{self, Method};
    use planner::world::WorldState;

    fn mpf46() -> World {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../fixtures/scenarios/mpf-4.6.json");
        planner::scenario::load_scenario(std::path::Path::new(path)).unwrap()
    }

    fn best_steps(world: &World, knowledge: &Knowledge) -> Vec<PlanStep> {
        methods::build(
            world,
            knowledge,
            Method::ActionGraph,
            &ActionGraphParams::default(),
        )
        .unwrap()
        .plan(knowledge)
        .best_plan()
        .unwrap()
        .steps
        .clone()
    }

    fn frame(world: &World, state: &WorldState) -> Vec<ObjectWire> {
        objects_frame(world, state, Header::default(), 1)
            .unwrap()
            .validated()
            .unwrap()
            .to_vec()
    }

    #[test]
    fn each_action_is_confirmed_by_the_state_it_leads_to_and_pending_before() {
        let world = mpf46();
        let knowledge = Knowledge::wdag();
        let steps = best_steps(&world, &knowledge);
        let effects = expected_effects(&knowledge, &world, &steps);
        let mut state = world.initial_state();
        let mut actions = 0;
        for (step, effects) in steps.iter().zip(&effects) {
            let (PlanStep::Action { instance, .. }, Some(effects)) = (step, effects) else {
                assert!(effects.is_none());
                continue;
            };
            actions += 1;
            assert!(!effects.placements().is_empty());
            assert_eq!(effects.check(&frame(&world, &state)), Confirmation::Pending);
            let (next, _) = knowledge.apply(instance, &state);
            assert_eq!(effects.check(&frame(&world, &next)), Confirmation::Confirmed);
            state = next;
        }
        assert!(actions >= 2, "mpf-4.6 hands over two bottles");
        assert!(goal_shown(&world, &frame(&world, &state)));
        assert!(!goal_shown(&world, &frame(&world, &world.initial_state())));
    }

    #[test]
    fn a_third_placement_contradicts_and_a_person_who_stepped_aside_is_out_of_the_way() {
        let world = mpf46();
        let knowledge = Knowledge::wdag();
        let steps = best_steps(&world, &knowledge);
        let effects = expected_effects(&knowledge, &world, &steps);
        let first = effects.iter().flatten().next().unwrap();
        let expected = first.placements()[0];
        let mut objects = frame(&world, &world.initial_state());
        let index = objects.iter().position(|o| o.id == expected.object).unwrap();
        objects[index].relation = relation_kind::ON;
        objects[index].relation_target = WireName::new("counter").unwrap();
        assert_eq!(
            first.check(&objects),
            Confirmation::Contradicted {
                object: expected.object
            }
        );

        let removal = ExpectedPlacement {
            relation: relation_kind::REMOVED,
            target: WireName::EMPTY,
            relation_before: objects[index].relation,
            target_before: objects[index].relation_target,
            position_before: [objects[index].pose[0], objects[index].pose[1]],
            ..expected
        };
        let mut removed = ExpectedEffects::default();
        removed.placements.push(removal).unwrap();
        assert_eq!(removed.check(&objects), Confirmation::Pending, "still there");
        objects[index].relation = relation_kind::NONE;
        objects[index].relation_target = WireName::EMPTY;
        objects[index].pose[0] += 2.0 * MOVED_AWAY;
        assert_eq!(removed.check(&objects), Confirmation::Confirmed, "stepped aside");
        objects.remove(index);
        assert_eq!(removed.check(&objects), Confirmation::Confirmed, "gone");
    }
}
