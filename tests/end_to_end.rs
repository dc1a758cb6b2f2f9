//! Workspace-level end-to-end tests: the bundled fixtures planned through the public planner
//! API, checked against the outcomes of the dissertation's experiments.
//!
//! Module map:
//! - `astron_exp2`: Table 2.8's comparison on `fixtures/scenarios/astron-exp2.json`.
//! - `astron_exp3`: one café, four robots (Tables 2.10, 2.11), `astron-exp3-robot{1..4}.json`.
//! - `invariance`: the plan does not depend on the order of objects in the file.
//! - `wdag_exp1`: the world-state-dependent action graph of `wdag-exp1.json` (§3.5.1).
//! - `wdag_exp2`: the WDAG against tamp and namo on `wdag-exp2-1.json` (navigation among
//!   movable obstacles) and `wdag-exp2-2.json` (tidying) (§3.5.2).
//! - `lazy`: lazy construction returns the eager optimum on every fixture, building fewer layers.
//!
//! The tests match the dissertation's *pattern* (which strategies exist, which reach the goal,
//! which is cheapest, which plans are executable), not its digits: the fixtures' coordinates are
//! our own.

use std::path::{Path, PathBuf};

use planner::action_graph::ActionGraphParams;
use planner::executability::check_plan;
use planner::knowledge::Knowledge;
use planner::methods::{self, Method};
use planner::plan::{PlanStep, PlanningResult};
use planner::scenario::load_scenario;
use planner::world::World;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures/scenarios")
        .join(format!("{name}.json"))
}

struct Planned {
    world: World,
    knowledge: Knowledge,
    result: PlanningResult,
}

impl Planned {
    fn new(name: &str, method: Method) -> Self {
        let world = load_scenario(&fixture(name)).unwrap();
        let knowledge = Knowledge::astron();
        let graph = methods::build(&world, &knowledge, method, &ActionGraphParams::default()).unwrap();
        let result = graph.plan(&knowledge);
        Self {
            world,
            knowledge,
            result,
        }
    }

    /// `(changes, cost)` per strategy, changes as `"<id> <effect>"` joined by `, `.
    fn strategies(&self) -> Vec<(String, Option<f64>)> {
        self.result
            .strategies
            .iter()
            .map(|s| {
                let changes: Vec<String> = s.changes.iter().map(|c| c.describe(&self.world)).collect();
                (changes.join(", "), s.cost)
            })
            .collect()
    }

    fn cost_of(&self, changes: &str) -> Option<f64> {
        let strategies = self.strategies();
        let found = strategies.iter().find(|(c, _)| c == changes);
        found
            .unwrap_or_else(|| panic!("no strategy `{changes}` in {strategies:?}"))
            .1
    }

    fn best_changes(&self) -> String {
        let best = self.result.best.expect("a strategy reaches the goal");
        self.strategies()[best].0.clone()
    }

    fn best_actions(&self) -> Vec<String> {
        self.result
            .best_plan()
            .unwrap()
            .steps
            .iter()
            .map(|step| match step {
                PlanStep::Movement { .. } => "movement".to_owned(),
                PlanStep::Action { instance, .. } => format!(
                    "{} {}",
                    self.knowledge.actions[instance.action].label, self.world.objects[instance.target].id
                ),
            })
            .collect()
    }

    fn best_is_executable(&self) -> bool {
        check_plan(&self.world, &self.knowledge, self.result.best_plan().unwrap()).is_ok()
    }
}

mod astron_exp2 {
    use super::*;

    #[test]
    fn speech2_detour_is_cheapest_executable_plan() {
        let planned = Planned::new("astron-exp2", Method::ActionGraph);
        let strategies = planned.strategies();
        assert_eq!(strategies.len(), 4, "{strategies:?}");
        assert_eq!(planned.cost_of(""), None, "movement only must not reach the goal");
        assert_eq!(
            planned.cost_of("person2 removed"),
            None,
            "asking the bystander to step aside opens nothing"
        );
        let let_through = planned
            .cost_of("person1 removed")
            .expect("letting through reaches the goal");
        let remove_chair = planned
            .cost_of("chair1 removed")
            .expect("removing the chair reaches the goal");
        assert!(
            remove_chair < 0.8 * let_through,
            "the chair detour ({remove_chair:.2}) must be clearly cheaper than letting through ({let_through:.2})"
        );
        assert_eq!(planned.best_changes(), "chair1 removed");
        // Approach the person first, ask, then pass where the chair stood.
        assert_eq!(
            planned.best_actions(),
            ["movement", "speech2 person2", "movement"]
        );
        assert!(planned.best_is_executable());
    }

    #[test]
    fn prior_only_finds_let_through_plan() {
        let planned = Planned::new("astron-exp2", Method::PriorOnly);
        assert_eq!(planned.best_changes(), "person1 removed");
        assert!(planned.best_actions().contains(&"speech1 person1".to_owned()));
        assert!(planned.best_is_executable());
    }

    #[test]
    fn posterior_only_plan_is_cheaper_but_not_executable() {
        let action_graph = Planned::new("astron-exp2", Method::ActionGraph);
        let posterior = Planned::new("astron-exp2", Method::PosteriorOnly);
        let best = action_graph.result.best_plan().unwrap().cost;
        let cheap = posterior.result.best_plan().unwrap().cost;
        assert!(
            cheap < best,
            "posterior-only {cheap:.2} vs action graph {best:.2}"
        );
        assert_eq!(posterior.best_actions(), ["movement"]);
        assert!(!posterior.best_is_executable());
    }
}

mod astron_exp3 {
    use super::*;

    #[test]
    fn mobile_base_only_has_one_strategy() {
        let planned = Planned::new("astron-exp3-robot1", Method::ActionGraph);
        let strategies = planned.strategies();
        assert_eq!(strategies.len(), 1, "{strategies:?}");
        assert!(planned.cost_of("").is_some());
        assert!(planned.best_is_executable());
    }

    #[test]
    fn speaker_adds_let_through_which_is_cheapest() {
        let planned = Planned::new("astron-exp3-robot2", Method::ActionGraph);
        assert_eq!(planned.strategies().len(), 2);
        let movement = planned.cost_of("").unwrap();
        let speech1 = planned.cost_of("person1 removed").unwrap();
        assert!(speech1 < movement);
        assert_eq!(planned.best_changes(), "person1 removed");
        assert_eq!(
            planned.best_actions(),
            ["movement", "speech1 person1", "movement"]
        );
        assert!(planned.best_is_executable());
    }

    #[test]
    fn manipulator_adds_four_chair_strategies_and_moving_one_is_cheapest() {
        let planned = Planned::new("astron-exp3-robot3", Method::ActionGraph);
        let strategies = planned.strategies();
        assert_eq!(strategies.len(), 6, "{strategies:?}");
        assert!(
            strategies.iter().all(|(_, cost)| cost.is_some()),
            "all six reach the goal: {strategies:?}"
        );
        for chair in ["chair1", "chair2", "chair3", "chair4"] {
            planned.cost_of(&format!("{chair} removed"));
        }
        assert_eq!(planned.best_changes(), "chair1 removed");
        assert_eq!(
            planned.best_actions(),
            ["movement", "manipulation chair1", "movement"]
        );
        assert!(planned.best_is_executable());
    }

    #[test]
    fn busy_manipulator_with_speech2_has_two_unreachable_and_speech2_cheapest() {
        let planned = Planned::new("astron-exp3-robot4", Method::ActionGraph);
        let strategies = planned.strategies();
        assert_eq!(strategies.len(), 4, "{strategies:?}");
        assert_eq!(
            strategies.iter().filter(|(_, cost)| cost.is_none()).count(),
            2,
            "{strategies:?}"
        );
        assert_eq!(planned.cost_of(""), None);
        let speech1 = planned.cost_of("person1 removed").unwrap();
        let speech2 = planned.cost_of("chair1 removed").unwrap();
        assert!(speech2 < speech1);
        assert_eq!(
            planned.best_actions(),
            ["movement", "speech2 person1", "movement"]
        );
        assert!(planned.best_is_executable());
    }

    #[test]
    fn every_best_plan_of_the_fixtures_is_executable_and_costs_add_up() {
        for name in [
            "astron-exp2",
            "astron-exp3-robot1",
            "astron-exp3-robot2",
            "astron-exp3-robot3",
            "astron-exp3-robot4",
        ] {
            let planned = Planned::new(name, Method::ActionGraph);
            for strategy in &planned.result.strategies {
                let Some(plan) = &strategy.plan else { continue };
                assert!(
                    check_plan(&planned.world, &planned.knowledge, plan).is_ok(),
                    "{name}: {strategy:?}"
                );
                let sum: f64 = plan.steps.iter().map(PlanStep::cost).sum();
                assert!((sum - strategy.cost.unwrap()).abs() < 1e-9);
            }
        }
    }
}

mod invariance {
    use super::*;
    use planner::scenario::parse_scenario;
    use proptest::prelude::*;

    fn best_and_costs(world: &World) -> (f64, Vec<Option<f64>>) {
        let knowledge = Knowledge::astron();
        let graph = methods::build(
            world,
            &knowledge,
            Method::ActionGraph,
            &ActionGraphParams::default(),
        )
        .unwrap();
        let result = graph.plan(&knowledge);
        let mut costs: Vec<Option<f64>> = result.strategies.iter().map(|s| s.cost).collect();
        costs.sort_by(|a, b| a.unwrap_or(f64::INFINITY).total_cmp(&b.unwrap_or(f64::INFINITY)));
        (result.best_plan().unwrap().cost, costs)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(12))]

        #[test]
        fn shuffling_objects_does_not_change_plan_cost(seed in any::<u64>()) {
            let path = fixture("astron-exp3-robot3");
            let text = std::fs::read_to_string(&path).unwrap();
            let original = parse_scenario(&text, &path).unwrap();
            let mut json: serde_json::Value = serde_json::from_str(&text).unwrap();
            let objects = json["objects"].as_array_mut().unwrap();
            // Fisher–Yates with a small deterministic generator seeded by proptest.
            let mut state = seed | 1;
            for i in (1..objects.len()).rev() {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                objects.swap(i, (state % (i as u64 + 1)) as usize);
            }
            let shuffled = parse_scenario(&json.to_string(), &path).unwrap();
            let (best, costs) = best_and_costs(&original);
            let (shuffled_best, shuffled_costs) = best_and_costs(&shuffled);
            prop_assert!((best - shuffled_best).abs() < 1e-9, "{best} vs {shuffled_best}");
            prop_assert_eq!(costs.len(), shuffled_costs.len());
            for (a, b) in costs.iter().zip(&shuffled_costs) {
                prop_assert_eq!(a.is_some(), b.is_some());
                prop_assert!((a.unwrap_or(0.0) - b.unwrap_or(0.0)).abs() < 1e-9, "{a:?} vs {b:?}");
            }
        }
    }
}

mod wdag_exp1 {
    use std::collections::{BTreeSet, VecDeque};

    use super::*;
    use planner::action_graph::{ActionGraph, NodeKind};
    use planner::world::{Placement, WorldState};

    fn world_and_knowledge() -> (World, Knowledge) {
        (load_scenario(&fixture("wdag-exp1")).unwrap(), Knowledge::wdag())
    }

    fn labels(world: &World, knowledge: &Knowledge, state: &WorldState) -> BTreeSet<String> {
        knowledge
            .instances(world, state)
            .iter()
            .map(|i| knowledge.actions[i.action].label.clone())
            .collect()
    }

    #[test]
    fn world_state_count_equals_brute_force_enumeration() {
        let (world, knowledge) = world_and_knowledge();
        let graph = ActionGraph::build(&world, &knowledge, &ActionGraphParams::default()).unwrap();
        // Symbolic breadth-first search: every state the applicable actions reach, no geometry.
        let mut seen = BTreeSet::from([world.initial_state()]);
        let mut queue = VecDeque::from([world.initial_state()]);
        while let Some(state) = queue.pop_front() {
            for instance in knowledge.instances(&world, &state) {
                let (next, _) = knowledge.apply(&instance, &state);
                if seen.insert(next.clone()) {
                    queue.push_back(next);
                }
            }
        }
        assert_eq!(
            seen.len(),
            64,
            "two bottles over two tables and the hand, two chairs, one bystander"
        );
        assert_eq!(graph.layers.len(), seen.len());
        let built: BTreeSet<WorldState> = graph.layers.iter().map(|l| l.state.clone()).collect();
        assert_eq!(built, seen);
    }

    #[test]
    fn holding_bottle_allows_place_and_speech_but_not_push() {
        let (world, knowledge) = world_and_knowledge();
        let initial = world.initial_state();
        assert_eq!(
            labels(&world, &knowledge, &initial),
            BTreeSet::from(["place".to_owned(), "speech".to_owned()])
        );
        let place = knowledge
            .instances(&world, &initial)
            .into_iter()
            .find(|i| knowledge.actions[i.action].label == "place")
            .unwrap();
        let (placed, _) = knowledge.apply(&place, &initial);
        let after_place = labels(&world, &knowledge, &placed);
        assert!(after_place.contains("push"), "{after_place:?}");
        assert!(after_place.contains("pick_up"), "{after_place:?}");
        assert!(
            !after_place.contains("place"),
            "nothing left in the hand: {after_place:?}"
        );
        // The seated customer's chair is never pushed (don't disturb).
        let chair3 = world.object_index("chair3").unwrap();
        assert!(knowledge
            .instances(&world, &placed)
            .iter()
            .all(|i| i.target != chair3));
    }

    #[test]
    fn pushed_chair_place_becomes_passable() {
        let (world, knowledge) = world_and_knowledge();
        let graph = ActionGraph::build(&world, &knowledge, &ActionGraphParams::default()).unwrap();
        let chair1 = world.object_index("chair1").unwrap();
        let table1 = world.object_index("table1").unwrap();
        let layer = graph
            .layers
            .iter()
            .find(|l| l.state.placements[chair1] == Placement::In(table1))
            .expect("a layer with chair1 pushed under table1");
        let vacated = layer
            .kinds
            .iter()
            .position(|k| *k == NodeKind::Vacated(chair1))
            .expect("a node where chair1 stood");
        let place = layer.nodes[vacated];
        let chair = world.objects[chair1].pose.position;
        assert!((place - chair).norm() <= world.objects[chair1].shape.unwrap().circumradius());
        assert!(layer.edges.iter().any(|e| e.from == vacated || e.to == vacated));
        // The robot now stands where the chair stood; before the push it could not.
        let radius = world.robot.radius();
        assert!(world.collision_world(&layer.state).point_free(&place, radius));
        assert!(!world
            .collision_world(&world.initial_state())
            .point_free(&place, radius));
    }

    #[test]
    fn every_strategy_plan_replays() {
        let (world, knowledge) = world_and_knowledge();
        let graph = methods::build(
            &world,
            &knowledge,
            Method::ActionGraph,
            &ActionGraphParams::default(),
        )
        .unwrap();
        let result = graph.plan(&knowledge);
        assert_eq!(result.strategies.len(), 64);
        for strategy in &result.strategies {
            if let Some(plan) = &strategy.plan {
                let end =
                    check_plan(&world, &knowledge, plan).unwrap_or_else(|e| panic!("{}", e.describe(&world)));
                assert_eq!(
                    end, graph.graph.layers[strategy.layer].state,
                    "the replay ends in the strategy's state"
                );
            }
        }
    }
}

mod wdag_exp2 {
    use super::*;

    /// The best plan of a method: cost and the actions as `"<label> <affected id>"`.
    fn run(name: &str, method: Method) -> (f64, Vec<String>) {
        let world = load_scenario(&fixture(name)).unwrap();
        let knowledge = Knowledge::wdag();
        let graph = methods::build(&world, &knowledge, method, &ActionGraphParams::default()).unwrap();
        let result = graph.plan(&knowledge);
        let plan = result
            .best_plan()
            .unwrap_or_else(|| panic!("{name}: {} finds a plan", method.name()));
        check_plan(&world, &knowledge, plan)
            .unwrap_or_else(|e| panic!("{name}: {} plan replays: {}", method.name(), e.describe(&world)));
        let actions = plan
            .steps
            .iter()
            .filter_map(|step| match step {
                PlanStep::Action { instance, .. } => Some(format!(
                    "{} {}",
                    knowledge.actions[instance.action].label, world.objects[instance.affected].id
                )),
                PlanStep::Movement { .. } => None,
            })
            .collect();
        (plan.cost, actions)
    }

    #[test]
    fn navigation_among_movable_obstacles_wdag_beats_namo_beats_tamp() {
        let (tamp, tamp_actions) = run("wdag-exp2-1", Method::Tamp);
        let (namo, namo_actions) = run("wdag-exp2-1", Method::Namo);
        let (wdag, wdag_actions) = run("wdag-exp2-1", Method::ActionGraph);
        assert!(
            tamp > namo && namo > wdag,
            "tamp {tamp:.2} > namo {namo:.2} > wdag {wdag:.2}"
        );
        assert!(
            tamp_actions.is_empty(),
            "tamp avoids everything: {tamp_actions:?}"
        );
        // namo: the bottle on the nearest table, the chair on the shortest route, the bottle again.
        assert_eq!(namo_actions, ["place bottle1", "push chair1", "pick_up bottle1"]);
        // The WDAG: another table and another chair that make the whole sequence shorter.
        assert_eq!(wdag_actions, ["place bottle1", "push chair2", "pick_up bottle1"]);
        let world = load_scenario(&fixture("wdag-exp2-1")).unwrap();
        let knowledge = Knowledge::wdag();
        let table_of = |method: Method| {
            let graph = methods::build(&world, &knowledge, method, &ActionGraphParams::default()).unwrap();
            let result = graph.plan(&knowledge);
            result
                .best_plan()
                .unwrap()
                .steps
                .iter()
                .find_map(|step| match step {
                    PlanStep::Action { instance, .. }
                        if knowledge.actions[instance.action].label == "place" =>
                    {
                        Some(world.objects[instance.target].id.clone())
                    }
                    _ => None,
                })
                .unwrap()
        };
        assert_ne!(table_of(Method::Namo), table_of(Method::ActionGraph));
    }

    #[test]
    fn tidying_wdag_carries_second_bottle_first_and_is_cheapest() {
        let (tamp, tamp_actions) = run("wdag-exp2-2", Method::Tamp);
        let (namo, namo_actions) = run("wdag-exp2-2", Method::Namo);
        let (wdag, wdag_actions) = run("wdag-exp2-2", Method::ActionGraph);
        assert!(
            wdag < namo && namo < tamp,
            "wdag {wdag:.2} < namo {namo:.2} < tamp {tamp:.2}"
        );
        // tamp: the fewest actions, so the long way round with the bottle in hand.
        assert_eq!(
            tamp_actions,
            ["place bottle1", "pick_up bottle2", "place bottle2"]
        );
        // namo frees its hand at the nearest table to push the chair, then carries bottle1 on.
        assert_eq!(
            namo_actions[..3],
            ["place bottle1", "push chair1", "pick_up bottle1"]
        );
        // tamp and namo deliver the held bottle1 to table 4 before they fetch bottle2 ...
        for (name, actions) in [("tamp", &tamp_actions), ("namo", &namo_actions)] {
            let deliver_bottle1 = actions.iter().rposition(|a| a == "place bottle1").unwrap();
            let fetch_bottle2 = actions.iter().position(|a| a == "pick_up bottle2").unwrap();
            assert!(deliver_bottle1 < fetch_bottle2, "{name}: {actions:?}");
        }
        // ... the WDAG sets bottle1 down beside bottle2, pushes the chair, and carries bottle2
        // first: it stands nearer the chair.
        assert_eq!(
            wdag_actions,
            [
                "place bottle1",
                "push chair1",
                "pick_up bottle2",
                "place bottle2",
                "pick_up bottle1",
                "place bottle1"
            ]
        );
    }
}

mod lazy {
    use super::*;
    use planner::action_graph::ActionGraph;
    use planner::world::KnowledgeChoice;

    #[test]
    fn lazy_construction_finds_eager_optimum_with_fewer_layers() {
        let mut fewer = 0;
        for name in [
            "astron-exp2",
            "astron-exp3-robot1",
            "astron-exp3-robot2",
            "astron-exp3-robot3",
            "astron-exp3-robot4",
            "wdag-exp1",
            "wdag-exp2-1",
            "wdag-exp2-2",
        ] {
            let world = load_scenario(&fixture(name)).unwrap();
            let knowledge = match world.knowledge {
                KnowledgeChoice::Wdag => Knowledge::wdag(),
                _ => Knowledge::astron(),
            };
            let params = ActionGraphParams::default();
            let eager = ActionGraph::build(&world, &knowledge, &params).unwrap();
            let eager_best = eager.plan().best_plan().map(|p| p.cost);
            let (lazy, result) = ActionGraph::plan_lazy(&world, &knowledge, &params).unwrap();
            let lazy_best = result.best_plan().map(|p| p.cost);
            match (eager_best, lazy_best) {
                (Some(e), Some(l)) => assert!((e - l).abs() < 1e-9, "{name}: eager {e} lazy {l}"),
                (e, l) => assert_eq!(e, l, "{name}"),
            }
            assert!(lazy.layers.len() <= eager.layers.len(), "{name}");
            fewer += usize::from(lazy.layers.len() < eager.layers.len());
            let plan = result.best_plan().unwrap();
            assert!(check_plan(&world, &knowledge, plan).is_ok(), "{name}");
        }
        assert!(
            fewer >= 3,
            "lazy construction builds fewer layers on most fixtures ({fewer})"
        );
    }
}
