//! Building and planning on small corridors and rooms: layers, strategies, goal scenes.

use std::path::Path;

use super::*;
use crate::executability::check_plan;
use crate::geometry::Point;
use crate::knowledge::Knowledge;
use crate::plan::{PlanStep, PlanningResult, Strategy};
use crate::scenario::parse_scenario;
use crate::world::World;

/// A 6 × 3 m room split at x = 2 (and, with `second`, at x = 4) by walls with a 0.8 m gap
/// at y = 1.5, each gap blocked by a chair; the robot starts left, the goal is right.
fn corridor(subsystems: &str, extra_robot: &str, second: bool, seated: bool) -> World {
    let second_wall = if second {
        r#", { "from": [4.0, 0.0], "to": [4.0, 1.1] }, { "from": [4.0, 1.9], "to": [4.0, 3.0] }"#
    } else {
        ""
    };
    let second_chair = if second {
        r#", { "id": "chair2", "label": "chair", "pose": [4.0, 1.5, 0.0], "shape": { "rect": [0.45, 0.45] } }"#
    } else {
        ""
    };
    let person = if seated {
        r#", { "id": "person1", "label": "person", "pose": [2.0, 1.5, 0.0], "shape": { "circle": 0.2 }, "seated_on": "chair1" }"#
    } else {
        ""
    };
    let text = format!(
        r#"{{ "name": "corridor", "map": {{ "min": [0.0, 0.0], "max": [6.0, 3.0] }},
  "walls": [ {{ "from": [2.0, 0.0], "to": [2.0, 1.1] }}, {{ "from": [2.0, 1.9], "to": [2.0, 3.0] }}{second_wall} ],
  "objects": [ {{ "id": "chair1", "label": "chair", "pose": [2.0, 1.5, 0.0], "shape": {{ "rect": [0.45, 0.45] }} }}{second_chair}{person} ],
  "robot": {{ "footprint": {{ "circle": 0.2 }}, "subsystems": [{subsystems}], "pose": [0.6, 1.5, 0.0]{extra_robot} }},
  "task": {{ "goal": [5.4, 1.5] }} }}"#
    );
    parse_scenario(&text, Path::new("corridor.json")).unwrap()
}

fn plan(world: &World, knowledge: &Knowledge) -> (ActionGraph, PlanningResult) {
    let graph = ActionGraph::build(world, knowledge, &ActionGraphParams::default()).unwrap();
    let result = graph.plan();
    (graph, result)
}

#[test]
fn chair_in_the_only_gap_needs_manipulation() {
    let world = corridor(r#""mobile_base", "manipulator""#, "", false, false);
    let knowledge = Knowledge::astron();
    let (graph, result) = plan(&world, &knowledge);
    assert_eq!(graph.layers.len(), 2);
    assert_eq!(result.strategies[0].cost, None, "the chair blocks the gap");
    let cost = result.strategies[1].cost.expect("moving the chair opens the gap");
    assert_eq!(result.best, Some(1));
    let plan = result.best_plan().unwrap();
    let labels: Vec<&str> = plan
        .steps
        .iter()
        .map(|s| match s {
            PlanStep::Movement { .. } => "movement",
            PlanStep::Action { instance, .. } => knowledge.actions[instance.action].label.as_str(),
        })
        .collect();
    assert_eq!(labels, ["movement", "manipulation", "movement"]);
    let PlanStep::Action {
        at,
        cost: action_cost,
        ..
    } = plan.steps[1]
    else {
        unreachable!()
    };
    assert!(
        ((at - Point::new(2.0, 1.5)).norm() - 1.0).abs() < 1e-9,
        "eq. 2.3: d_m = 1.0 m from the chair"
    );
    assert_eq!(action_cost, 0.3);
    assert!((plan.cost - cost).abs() < 1e-9);
    assert!(
        cost >= (5.4 - 0.6) + 0.3 - 1e-9,
        "no plan is shorter than the straight line plus the action"
    );
    assert!(check_plan(&world, &knowledge, plan).is_ok());
}

#[test]
fn seated_person_makes_chair_afford_nothing() {
    let world = corridor(r#""mobile_base", "speaker", "manipulator""#, "", false, true);
    let (graph, result) = plan(&world, &Knowledge::astron());
    assert_eq!(
        graph.layers.len(),
        1,
        "neither the seated person nor the occupied chair affords an action"
    );
    assert_eq!(result.best, None);
}

#[test]
fn robot_actions_list_disables_afforded_action() {
    let world = corridor(
        r#""mobile_base", "manipulator""#,
        r#", "actions": ["movement"]"#,
        false,
        false,
    );
    let (graph, _) = plan(&world, &Knowledge::astron());
    assert_eq!(graph.layers.len(), 1);
}

#[test]
fn holding_something_disables_manipulation() {
    let mut world = corridor(r#""mobile_base", "manipulator""#, "", false, false);
    world.robot.holding = Some(0);
    let (graph, _) = plan(&world, &Knowledge::astron());
    assert_eq!(graph.layers.len(), 1);
}

#[test]
fn two_changes_in_series_merge_equal_states() {
    let world = corridor(r#""mobile_base", "manipulator""#, "", true, false);
    let mut knowledge = Knowledge::astron();
    let (graph, result) = plan(&world, &knowledge);
    assert_eq!(graph.layers.len(), 3, "one change at most: prior, chair1, chair2");
    assert_eq!(result.best, None);

    knowledge.max_changes = Some(2);
    let (graph, result) = plan(&world, &knowledge);
    // {}, {chair1}, {chair2}, {chair1, chair2}: the last reached in both orders, one layer.
    assert_eq!(graph.layers.len(), 4);
    let both: Vec<&Strategy> = result
        .strategies
        .iter()
        .filter(|s| s.changes.len() == 2)
        .collect();
    assert_eq!(both.len(), 1);
    assert!(both[0].cost.is_some());
    assert_eq!(result.strategies.iter().filter(|s| s.cost.is_some()).count(), 1);
    let best = &result.strategies[result.best.unwrap()];
    assert_eq!(
        best.changes.iter().map(|c| c.object).collect::<Vec<_>>(),
        [0, 1],
        "chair1 first, then chair2"
    );
    assert!(check_plan(&world, &knowledge, best.plan.as_ref().unwrap()).is_ok());
}

#[test]
fn state_cap_gives_clear_error_not_hang() {
    let world = crate::synthetic::wdag_cafe(12, 1);
    let params = ActionGraphParams {
        max_states: 80,
        ..ActionGraphParams::default()
    };
    let error = ActionGraph::build(&world, &Knowledge::wdag(), &params).unwrap_err();
    assert_eq!(error, ActionGraphBuildError::TooManyStates { cap: 80 });
    assert!(error.to_string().contains("--max-states"), "{error}");
    // The lazy search reaches the goal well inside the same cap.
    let (graph, result) = ActionGraph::plan_lazy(&world, &Knowledge::wdag(), &params).unwrap();
    assert!(graph.layers.len() <= 80);
    assert!(result.best.is_some());
}

#[test]
fn goal_scene_with_unknown_relation_or_name_fails() {
    let mut world = corridor(r#""mobile_base", "manipulator""#, "", false, false);
    world.task.goal_scene = vec![crate::world::GoalFact {
        subject: "chair1".to_owned(),
        relation: "under".to_owned(),
        object: "table".to_owned(),
    }];
    let error = ActionGraph::build(&world, &Knowledge::wdag(), &ActionGraphParams::default()).unwrap_err();
    assert_eq!(
        error,
        ActionGraphBuildError::UnknownGoalRelation {
            index: 0,
            relation: "under".to_owned()
        }
    );
    world.task.goal_scene[0].relation = "in".to_owned();
    world.task.goal_scene[0].object = "sofa".to_owned();
    let error = ActionGraph::build(&world, &Knowledge::wdag(), &ActionGraphParams::default()).unwrap_err();
    assert_eq!(
        error,
        ActionGraphBuildError::UnknownGoalName {
            index: 0,
            name: "sofa".to_owned()
        }
    );
}

#[test]
fn goal_scene_alone_ends_where_the_action_made_it_true() {
    // Push the chair under a table: the goal is the scene, not a place.
    let text = r#"{ "name": "tuck", "map": { "min": [0.0, 0.0], "max": [5.0, 4.0] },
  "objects": [ { "id": "table1", "label": "table", "pose": [2.5, 2.0, 0.0], "shape": { "rect": [0.8, 0.8] } },
               { "id": "chair1", "label": "chair", "pose": [2.5, 1.4, 0.0], "shape": { "rect": [0.45, 0.45] } } ],
  "robot": { "footprint": { "circle": 0.2 }, "subsystems": ["mobile_base", "manipulator"], "pose": [0.6, 0.6, 0.0] },
  "task": { "goal_scene": [["chair1", "in", "table1"]] } }"#;
    let world = parse_scenario(text, Path::new("tuck.json")).unwrap();
    let knowledge = Knowledge::wdag();
    let graph = ActionGraph::build(&world, &knowledge, &ActionGraphParams::default()).unwrap();
    let result = graph.plan();
    assert_eq!(
        result.strategies.len(),
        1,
        "only the state with the chair tucked is a goal"
    );
    let plan = result.best_plan().unwrap();
    let last = plan.steps.last().unwrap();
    assert!(
        matches!(last, PlanStep::Action { instance, .. } if knowledge.actions[instance.action].label == "push")
    );
    assert!(check_plan(&world, &knowledge, plan).is_ok());
}

mod lazy_against_eager {
    //! `--lazy` chooses the plan the eager build chooses (the best as driven among the
    //! candidates of [`ActionGraphParams::strategy_window`]), on generated cafés with chairs,
    //! seated and standing people, and free pushable chairs, with both built-in knowledges.

    use super::*;
    use crate::methods::{self, Method};
    use crate::synthetic::{cafe, wdag_cafe, CafeSpec};

    /// The best plan's cost as driven, eager and lazy; `None` when the eager build reaches the
    /// state cap (the comparison needs every layer).
    fn eager_and_lazy(world: &World, knowledge: &Knowledge) -> Option<(Option<f64>, Option<f64>)> {
        let eager_params = ActionGraphParams::default();
        let eager = match methods::build(world, knowledge, Method::ActionGraph, &eager_params) {
            Err(ActionGraphBuildError::TooManyStates { .. }) => return None,
            other => other.unwrap(),
        };
        let lazy_params = ActionGraphParams {
            lazy: true,
            ..eager_params
        };
        let lazy = methods::build(world, knowledge, Method::ActionGraph, &lazy_params).unwrap();
        assert!(lazy.graph.layers.len() <= eager.graph.layers.len());
        let cost = |graph: &methods::MethodGraph| graph.plan(knowledge).best_plan().map(|p| p.cost);
        Some((cost(&eager), cost(&lazy)))
    }

    fn assert_same_cost(
        costs: Option<(Option<f64>, Option<f64>)>,
    ) -> Result<(), proptest::test_runner::TestCaseError> {
        let Some((eager, lazy)) = costs else {
            return Ok(());
        };
        match (eager, lazy) {
            (Some(e), Some(l)) => proptest::prop_assert!((e - l).abs() <= 1e-9, "eager {e} lazy {l}"),
            (e, l) => proptest::prop_assert_eq!(e, l),
        }
        Ok(())
    }

    /// Eight tables, seed 16: the strategy cheapest to drive is 6 cm dearer in the graph than the
    /// graph's optimum and drives 15 cm shorter; a search that stops at its first goal misses it.
    #[test]
    fn lazy_construction_finds_the_strategy_cheaper_to_drive_works() {
        let world = cafe(&CafeSpec {
            tables: 8,
            seed: 16,
            interactive: true,
        });
        let knowledge = Knowledge::astron();
        let (eager, lazy) = eager_and_lazy(&world, &knowledge).unwrap();
        let (eager, lazy) = (eager.unwrap(), lazy.unwrap());
        assert!((eager - lazy).abs() <= 1e-9, "eager {eager} lazy {lazy}");
        // The case matters: the plan chosen as driven is not the graph's optimum.
        let built = methods::build(
            &world,
            &knowledge,
            Method::ActionGraph,
            &ActionGraphParams::default(),
        )
        .unwrap();
        let driven = built.plan(&knowledge);
        let in_graph = built.graph.plan();
        let state = |result: &PlanningResult| {
            &built.graph.layers[result.strategies[result.best.unwrap()].layer].state
        };
        assert_ne!(state(&driven), state(&in_graph));
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]

        #[test]
        fn lazy_construction_chooses_the_eager_plan_on_cafes_works(
            tables in 1usize..=10,
            seed in 1u64..10_000,
            wdag in proptest::bool::ANY,
        ) {
            // The WDAG's world states grow exponentially with the objects: small cafés only.
            let tables = if wdag { tables.min(3) } else { tables };
            let world = cafe(&CafeSpec { tables, seed, interactive: true });
            let knowledge = if wdag { Knowledge::wdag() } else { Knowledge::astron() };
            assert_same_cost(eager_and_lazy(&world, &knowledge))?;
        }

        #[test]
        fn lazy_construction_chooses_the_eager_plan_with_free_chairs_works(
            movable in 1usize..=7,
            seed in 1u64..10_000,
            wdag in proptest::bool::ANY,
        ) {
            let world = wdag_cafe(movable, seed);
            let knowledge = if wdag { Knowledge::wdag() } else { Knowledge::astron() };
            assert_same_cost(eager_and_lazy(&world, &knowledge))?;
        }
    }
}

mod budget {
    //! The work budget (nodes, edges) and the cancellation check stop a build early, with a
    //! typed error, before the memory is spent; the defaults change no plan.

    use std::cell::Cell;

    use super::*;
    use crate::synthetic::wdag_cafe;

    #[test]
    fn eager_build_foresees_multiplying_states_and_stops_early_fails() {
        // 40 free chairs: 2^40 world states. The prior layer alone foresees 40 successors.
        let world = wdag_cafe(40, 1);
        let prior = ActionGraph::build(
            &world,
            &Knowledge::wdag(),
            &ActionGraphParams {
                max_states: 1,
                ..ActionGraphParams::default()
            },
        );
        assert_eq!(
            prior.unwrap_err(),
            ActionGraphBuildError::TooManyStates { cap: 1 }
        );
        let params = ActionGraphParams {
            max_nodes: 50_000,
            ..ActionGraphParams::default()
        };
        let error = ActionGraph::build(&world, &Knowledge::wdag(), &params).unwrap_err();
        let ActionGraphBuildError::OverBudget {
            resource,
            limit,
            states,
            foreseen,
        } = error
        else {
            panic!("{error}");
        };
        assert_eq!((resource, limit), ("nodes", 50_000));
        assert!(
            states <= 3 && foreseen >= 40,
            "{states} built, {foreseen} foreseen"
        );
        let message = error.to_string();
        assert!(
            message.starts_with("over budget: the action graph would have more than 50000 nodes"),
            "{message}"
        );
        assert!(message.contains("--max-nodes"), "{message}");
    }

    #[test]
    fn lazy_search_stops_at_the_node_and_edge_budget_fails() {
        let world = wdag_cafe(12, 1);
        let knowledge = Knowledge::wdag();
        let unbounded = ActionGraph::plan_lazy(&world, &knowledge, &ActionGraphParams::default())
            .unwrap()
            .0;
        for (max_nodes, max_edges, resource) in [
            (unbounded.node_count() / 2, usize::MAX, "nodes"),
            (usize::MAX, unbounded.edge_count() / 2, "edges"),
        ] {
            let params = ActionGraphParams {
                max_nodes,
                max_edges,
                ..ActionGraphParams::default()
            };
            let error = ActionGraph::plan_lazy(&world, &knowledge, &params).unwrap_err();
            assert!(
                matches!(error, ActionGraphBuildError::OverBudget { resource: r, .. } if r == resource),
                "{error}"
            );
        }
    }

    #[test]
    fn cancellation_check_stops_before_the_next_layer_fails() {
        let world = wdag_cafe(8, 1);
        let asked = Cell::new(0usize);
        let cancelled = || {
            asked.set(asked.get() + 1);
            asked.get() > 5
        };
        let error = ActionGraph::build_cancellable(
            &world,
            &Knowledge::wdag(),
            &ActionGraphParams::default(),
            &cancelled,
        )
        .unwrap_err();
        assert_eq!(error, ActionGraphBuildError::Cancelled { states: 5 });
        let error = ActionGraph::plan_lazy_cancellable(
            &world,
            &Knowledge::wdag(),
            &ActionGraphParams::default(),
            &|| true,
        )
        .unwrap_err();
        assert_eq!(error, ActionGraphBuildError::Cancelled { states: 0 });
    }
}
