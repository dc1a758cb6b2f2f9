//! Goal tolerance: where the task's goal position is planned to when the robot's footprint
//! cannot stand exactly there (a goal beside a table).
//!
//! The dissertation plans to the graph node nearest the goal (§2.4, "nearest node"); every
//! navigation stack has a goal tolerance. Here the rule is per layer (world state): when the
//! footprint fits at the goal, the goal is the goal; when it does not, the layer's goal node is
//! the **nearest reachable place** within [`Task::goal_tolerance`](crate::world::Task::goal_tolerance):
//!
//! - *place*: a point where the robot disc keeps [`GOAL_PLACE_MARGIN`] from every obstacle,
//!   searched on rings around the goal [`GOAL_PLACE_STEP`] apart, points on a ring at most that
//!   far apart, starting at angle 0 (ties go to the first found, so the answer is
//!   deterministic), the first found then refined towards the goal along the outline that
//!   stopped it (pattern search to 0.1 mm); the reported distance is within one step of the
//!   true nearest, and usually within a millimetre;
//! - *reachable*: the place joins the layer by the action graph's node connection rule (its
//!   visible Delaunay neighbours, else one of its [`GOAL_PLACE_NEAREST`] nearest nodes in a
//!   collision-free straight line) to a node of the connected part of the layer that holds the
//!   robot's start. A free pocket behind a wall is not reachable.
//!
//! Each layer decides alone, so a strategy that removes the chair beside the goal may reach the
//! goal exactly while the prior layer reaches a place beside it. Beyond the tolerance the layer
//! stays unreachable; [`blocked_goal`] says how far the nearest free place is.

use super::{Layer, NodeKind};
use crate::geometry::{CollisionWorld, Point, Vector};
use crate::movement::{Edge, NodeTriangulation};
use crate::world::World;

/// Default goal tolerance, metres: the dissertation's nearest-node rule at the movement graph's
/// node spacing, and a usual navigation-stack goal tolerance.
pub const DEFAULT_GOAL_TOLERANCE: f64 = 0.3;
/// Largest goal tolerance a scenario or task may ask for, metres: beyond it a "goal" is a
/// region, which is a different task.
pub const MAX_GOAL_TOLERANCE: f64 = 2.0;
/// Ring spacing and the spacing of points on a ring of the place search, metres.
pub const GOAL_PLACE_STEP: f64 = 0.01;
/// Clearance a moved goal keeps beyond the robot radius, metres (a place that only touches an
/// obstacle is not one to drive to).
pub const GOAL_PLACE_MARGIN: f64 = 0.01;
/// How many nearest nodes a place is tried against when none of its Delaunay neighbours is
/// visible.
pub const GOAL_PLACE_NEAREST: usize = 12;
/// How far [`blocked_goal`] looks for the nearest free place, metres.
pub const BLOCKED_GOAL_SEARCH: f64 = 3.0;

/// Where the best plan ends when the goal was moved: the place and its distance to the goal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GoalReachedAt {
    /// Where the robot stands at the end.
    pub at: Point,
    /// Distance from `at` to the task's goal position, metres.
    pub distance: f64,
}

/// Why a goal position is not planned to: the footprint does not fit there and no place within
/// the tolerance does (or none is reachable).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlockedGoal {
    /// The task's goal position.
    pub goal: Point,
    /// The robot disc radius, metres.
    pub radius: f64,
    /// The task's goal tolerance, metres.
    pub tolerance: f64,
    /// The nearest place the robot fits (reachable or not), with its distance; `None` when
    /// there is none within [`BLOCKED_GOAL_SEARCH`].
    pub nearest_free: Option<GoalReachedAt>,
}

impl std::fmt::Display for BlockedGoal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "the robot (radius {:.2} m) does not fit at the goal ({:.2}, {:.2}); ",
            self.radius, self.goal.x, self.goal.y
        )?;
        match self.nearest_free {
            Some(near) if near.distance <= self.tolerance => write!(
                f,
                "the nearest free place, ({:.2}, {:.2}), is {:.2} m away, within the goal tolerance of {:.2} m, \
                 but not reachable from the start",
                near.at.x, near.at.y, near.distance, self.tolerance
            ),
            Some(near) => write!(
                f,
                "the nearest free place, ({:.2}, {:.2}), is {:.2} m away, beyond the goal tolerance of {:.2} m \
                 (task.goal_tolerance)",
                near.at.x, near.at.y, near.distance, self.tolerance
            ),
            None => write!(
                f,
                "no free place within {BLOCKED_GOAL_SEARCH:.1} m (goal tolerance {:.2} m)",
                self.tolerance
            ),
        }
    }
}

/// The goal position of the world's task when the robot's footprint cannot occupy it in the
/// prior world, with the nearest free place: what to tell a user whose goal no strategy
/// reaches. `None` when the task has no goal position or the footprint fits there.
pub fn blocked_goal(world: &World) -> Option<BlockedGoal> {
    let goal = world.task.goal?;
    let radius = world.robot.radius();
    let collision = world.collision_world(&world.initial_state());
    if collision.point_free(&goal, radius) {
        return None;
    }
    let nearest_free = ring_points(goal, BLOCKED_GOAL_SEARCH)
        .find(|(p, _)| collision.point_free(p, radius + GOAL_PLACE_MARGIN))
        .map(|(at, _)| {
            let at = refine_towards(&collision, at, goal, radius + GOAL_PLACE_MARGIN);
            GoalReachedAt {
                at,
                distance: (at - goal).norm(),
            }
        });
    Some(BlockedGoal {
        goal,
        radius,
        tolerance: world.task.goal_tolerance,
        nearest_free,
    })
}

/// A free point near `place` (a free point) that is nearer to `goal`, by pattern search: of the
/// eight points a step away, the free one nearest the goal is taken while it is nearer; else
/// the step halves, from half a ring step down to a tenth of a millimetre. It slides along the
/// outline that stopped the ring search, so the ring's quantization does not reach the answer.
fn refine_towards(collision: &CollisionWorld, place: Point, goal: Point, clearance: f64) -> Point {
    let mut best = place;
    let mut step = 0.5 * GOAL_PLACE_STEP;
    while step > 1e-4 {
        let nearest = (0..8)
            .map(|k| {
                let angle = std::f64::consts::FRAC_PI_4 * k as f64;
                best + Vector::new(angle.cos(), angle.sin()) * step
            })
            .filter(|p| (p - goal).norm() < (best - goal).norm() && collision.point_free(p, clearance))
            .min_by(|a, b| (a - goal).norm().total_cmp(&(b - goal).norm()));
        match nearest {
            Some(point) => best = point,
            None => step *= 0.5,
        }
    }
    best
}

/// Candidate places around `centre` out to `reach`, nearest ring first, with their distance.
fn ring_points(centre: Point, reach: f64) -> impl Iterator<Item = (Point, f64)> {
    let rings = if reach.is_finite() && reach > 0.0 {
        (reach / GOAL_PLACE_STEP + 1e-9).floor() as usize
    } else {
        0
    };
    (1..=rings).flat_map(move |ring| {
        let distance = ring as f64 * GOAL_PLACE_STEP;
        let count = ((std::f64::consts::TAU * distance / GOAL_PLACE_STEP).ceil() as usize).max(8);
        (0..count).map(move |k| {
            let angle = std::f64::consts::TAU * k as f64 / count as f64;
            (
                centre + Vector::new(angle.cos(), angle.sin()) * distance,
                distance,
            )
        })
    })
}

/// Joins the layer's goal node to the layer when the footprint fits at the goal in this layer
/// but the node has no edge (the goal was blocked in the prior world, and what blocked it is
/// gone); or, when the footprint does not fit, adds a [`NodeKind::GoalPlace`] node at the nearest
/// reachable place within `tolerance` and makes it the layer's goal. Nothing changes when the
/// goal node already has an edge, and nothing is added when no place qualifies (the layer stays
/// unreachable). `start` is the robot's start node; `triangulation` is the layer's, updated for
/// an added node.
pub(super) fn settle_goal(
    collision: &CollisionWorld,
    layer: &mut Layer,
    triangulation: &mut NodeTriangulation,
    start: usize,
    radius: f64,
    tolerance: f64,
) {
    let Some(goal_node) = layer.goal else {
        return;
    };
    let goal = layer.nodes[goal_node];
    if collision.point_free(&goal, radius) {
        if !layer
            .edges
            .iter()
            .any(|e| e.from == goal_node || e.to == goal_node)
        {
            let joins = joins_of(collision, layer, triangulation, goal_node, &goal, radius);
            add_edges(layer, goal_node, &joins);
        }
        return;
    }
    let tolerance = if tolerance.is_finite() {
        tolerance.clamp(0.0, MAX_GOAL_TOLERANCE)
    } else {
        0.0
    };
    let reachable = component_of(layer, start);
    let place = ring_points(goal, tolerance)
        .filter(|(p, _)| collision.point_free(p, radius + GOAL_PLACE_MARGIN))
        .find_map(|(p, _)| {
            let joins = joins_of(collision, layer, triangulation, usize::MAX, &p, radius);
            joins.iter().any(|&n| reachable[n]).then_some((p, joins))
        });
    if let Some((place, joins)) = place {
        let refined = refine_towards(collision, place, goal, radius + GOAL_PLACE_MARGIN);
        let refined_joins = joins_of(collision, layer, triangulation, usize::MAX, &refined, radius);
        let (place, joins) = if refined_joins.iter().any(|&n| reachable[n]) {
            (refined, refined_joins)
        } else {
            (place, joins)
        };
        let node = layer.push_node(place, NodeKind::GoalPlace);
        triangulation.insert(&place, node);
        add_edges(layer, node, &joins);
        layer.goal = Some(node);
    }
}

/// The nodes a node `node` at `point` would be joined to: its visible Delaunay neighbours, else
/// the nearest visible of its [`GOAL_PLACE_NEAREST`] nearest nodes (lowest index on ties).
fn joins_of(
    collision: &CollisionWorld,
    layer: &Layer,
    triangulation: &mut NodeTriangulation,
    node: usize,
    point: &Point,
    radius: f64,
) -> Vec<usize> {
    let neighbours = if node == usize::MAX {
        triangulation.neighbours_if_inserted(point)
    } else {
        triangulation.neighbours_at(point)
    };
    let visible: Vec<usize> = neighbours
        .into_iter()
        .filter(|&n| n != node && n < layer.nodes.len())
        .filter(|&n| collision.segment_free(point, &layer.nodes[n], radius))
        .collect();
    if !visible.is_empty() {
        return visible;
    }
    let mut by_distance: Vec<(f64, usize)> = (0..layer.nodes.len())
        .filter(|&n| n != node)
        .map(|n| ((layer.nodes[n] - point).norm_squared(), n))
        .collect();
    by_distance.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    by_distance
        .iter()
        .take(GOAL_PLACE_NEAREST)
        .find(|(_, n)| collision.segment_free(point, &layer.nodes[*n], radius))
        .map(|&(_, n)| vec![n])
        .unwrap_or_default()
}

fn add_edges(layer: &mut Layer, node: usize, joins: &[usize]) {
    for &other in joins {
        let cost = (layer.nodes[other] - layer.nodes[node]).norm();
        layer.edges.push(Edge {
            from: node.min(other),
            to: node.max(other),
            cost,
        });
    }
}

/// Per node: whether it is connected to `start` by the layer's movement edges.
fn component_of(layer: &Layer, start: usize) -> Vec<bool> {
    let mut adjacency = vec![Vec::new(); layer.nodes.len()];
    for edge in &layer.edges {
        adjacency[edge.from].push(edge.to);
        adjacency[edge.to].push(edge.from);
    }
    let mut reached = vec![false; layer.nodes.len()];
    let mut stack = vec![start];
    reached[start] = true;
    while let Some(node) = stack.pop() {
        for &next in &adjacency[node] {
            if !reached[next] {
                reached[next] = true;
                stack.push(next);
            }
        }
    }
    reached
}

/// Whether the lazy search's heuristic takes the goal tolerance off: when the footprint does
/// not fit at the goal in the prior world (removing obstacles, as the built-in ASTRON knowledge
/// does, may free the goal but never blocks it). Elsewhere the heuristic stays the exact
/// straight-line distance, so the lazy search builds what it built before goal tolerance
/// existed. The cost: where a `place` or `tuck` effect puts an object beside a goal that is free
/// in the prior world, that layer's moved goal lies up to the tolerance nearer than the
/// heuristic says, and the lazy search may find its plan up to the tolerance dearer than the
/// eager build does (never a plan that is not there).
pub(super) fn goal_may_move(world: &World) -> bool {
    world.task.goal.is_some_and(|goal| {
        !world
            .collision_world(&world.initial_state())
            .point_free(&goal, world.robot.radius())
    })
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;
    use crate::action_graph::{ActionGraph, ActionGraphParams};
    use crate::executability::check_plan;
    use crate::knowledge::Knowledge;
    use crate::methods::{self, Method};
    use crate::scenario::parse_scenario;

    /// A 6 × 4 m room with a 1.2 × 0.8 m table at (3, 2) (x 2.4–3.6, y 1.6–2.4), `extra`
    /// objects, a robot of radius 0.22 at (0.6, 0.6) with `subsystems`, and `task`.
    fn room(extra: &str, subsystems: &str, task: &str) -> World {
        room_with_walls("", extra, subsystems, task)
    }

    /// [`room`] with `walls` (the scenario's `walls` entries).
    fn room_with_walls(walls: &str, extra: &str, subsystems: &str, task: &str) -> World {
        let text = format!(
            r#"{{ "name": "room", "map": {{ "min": [0.0, 0.0], "max": [6.0, 4.0] }}, "walls": [ {walls} ],
  "objects": [ {{ "id": "table1", "label": "table", "pose": [3.0, 2.0, 0.0], "shape": {{ "rect": [1.2, 0.8] }} }}{extra} ],
  "robot": {{ "footprint": {{ "circle": 0.22 }}, "subsystems": [{subsystems}], "pose": [0.6, 0.6, 0.0] }},
  "task": {task} }}"#
        );
        parse_scenario(&text, Path::new("room.json")).unwrap()
    }

    fn plan(world: &World, knowledge: &Knowledge) -> (ActionGraph, crate::plan::PlanningResult) {
        let graph = ActionGraph::build(world, knowledge, &ActionGraphParams::default()).unwrap();
        let result = graph.plan();
        (graph, result)
    }

    #[test]
    fn goal_beside_table_is_reached_at_nearest_free_place() {
        // 0.15 m from the table's long side: the disc (0.22 m) does not fit.
        let world = room("", r#""mobile_base""#, r#"{ "goal": [3.0, 2.55] }"#);
        let knowledge = Knowledge::astron();
        let (graph, result) = plan(&world, &knowledge);
        let layer = &graph.layers[0];
        let goal = layer.goal.unwrap();
        assert_eq!(layer.kinds[goal], NodeKind::GoalPlace);
        let place = layer.nodes[goal];
        // The nearest place keeps 0.23 m from the side at y = 2.4: y = 2.63, 0.08 m away.
        let distance = (place - Point::new(3.0, 2.55)).norm();
        assert!(
            (0.08..=0.08 + GOAL_PLACE_STEP + 1e-9).contains(&distance),
            "{place:?} {distance}"
        );
        let plan = result.best_plan().expect("the moved goal is reached");
        let reached = plan.goal_reached_at(&world).expect("the goal was moved");
        assert!((reached.at - place).norm() < 1e-9);
        assert!((reached.distance - distance).abs() < 1e-9);
        check_plan(&world, &knowledge, plan).expect("a plan to the moved goal is executable");
        // The same plan lazily.
        let lazy = methods::build(
            &world,
            &knowledge,
            Method::ActionGraph,
            &ActionGraphParams {
                lazy: true,
                ..ActionGraphParams::default()
            },
        )
        .unwrap()
        .plan(&knowledge);
        assert_eq!(lazy.best_plan().unwrap().goal_reached_at(&world), Some(reached));
    }

    #[test]
    fn free_goal_is_not_moved() {
        let world = room("", r#""mobile_base""#, r#"{ "goal": [3.0, 2.7] }"#);
        let (graph, result) = plan(&world, &Knowledge::astron());
        let layer = &graph.layers[0];
        assert_eq!(layer.kinds[layer.goal.unwrap()], NodeKind::Goal);
        assert_eq!(result.best_plan().unwrap().goal_reached_at(&world), None);
        assert_eq!(blocked_goal(&world), None);
    }

    #[test]
    fn goal_beyond_tolerance_stays_unreachable_and_says_how_far() {
        let world = room(
            "",
            r#""mobile_base""#,
            r#"{ "goal": [3.0, 2.55], "goal_tolerance": 0.05 }"#,
        );
        let (graph, result) = plan(&world, &Knowledge::astron());
        assert_eq!(
            graph.layers[0].kinds[graph.layers[0].goal.unwrap()],
            NodeKind::Goal
        );
        assert_eq!(result.best, None);
        let blocked = blocked_goal(&world).expect("the goal is blocked");
        let near = blocked.nearest_free.unwrap();
        assert!(
            (0.08..=0.08 + GOAL_PLACE_STEP + 1e-9).contains(&near.distance),
            "{near:?}"
        );
        let message = blocked.to_string();
        assert!(
            message.contains("m away, beyond the goal tolerance of 0.05 m"),
            "{message}"
        );
        assert!(
            message.contains(&format!("{:.2} m away", near.distance)),
            "{message}"
        );
    }

    #[test]
    fn tolerance_zero_keeps_the_old_rule() {
        let world = room(
            "",
            r#""mobile_base""#,
            r#"{ "goal": [3.0, 2.55], "goal_tolerance": 0 }"#,
        );
        let (_, result) = plan(&world, &Knowledge::astron());
        assert_eq!(result.best, None);
    }

    #[test]
    fn free_pocket_behind_a_wall_is_not_reachable() {
        // A closed box of walls right of the goal (inside x 4.1–4.75, y 1.35–2.65): the disc
        // fits inside it 0.38 m from the goal, which stands 0.05 m left of the box's left wall
        // and 0.35 m right of the table, where the disc does not fit. The nearest reachable
        // place is beside the table's corner, about 0.58 m away.
        let walls = r#"{ "from": [4.05, 1.3], "to": [4.05, 2.7] }, { "from": [4.8, 1.3], "to": [4.8, 2.7] },
            { "from": [4.05, 2.7], "to": [4.8, 2.7] }, { "from": [4.05, 1.3], "to": [4.8, 1.3] }"#;
        let world = room_with_walls(
            walls,
            "",
            r#""mobile_base""#,
            r#"{ "goal": [3.95, 2.0], "goal_tolerance": 0.7 }"#,
        );
        let (graph, result) = plan(&world, &Knowledge::astron());
        let layer = &graph.layers[0];
        let node = layer.goal.unwrap();
        assert_eq!(layer.kinds[node], NodeKind::GoalPlace);
        let place = layer.nodes[node];
        assert!(place.x < 4.0, "the place must be outside the box: {place:?}");
        // Beside the table's corner (3.6, 2.4), 0.23 m from it: about 0.58 m from the goal,
        // farther than the pocket's 0.38 m.
        let distance = (place - Point::new(3.95, 2.0)).norm();
        assert!((0.5..=0.7).contains(&distance), "{place:?} {distance}");
        assert!(result.best.is_some());

        // With a tolerance that reaches only the pocket, nothing is reachable, and the message
        // says the free place is not reachable.
        let world = room_with_walls(
            walls,
            "",
            r#""mobile_base""#,
            r#"{ "goal": [3.95, 2.0], "goal_tolerance": 0.5 }"#,
        );
        let (_, result) = plan(&world, &Knowledge::astron());
        assert_eq!(result.best, None);
        let message = blocked_goal(&world).unwrap().to_string();
        assert!(
            message.contains("within the goal tolerance of 0.50 m, but not reachable"),
            "{message}"
        );
    }

    #[test]
    fn removing_the_chair_reaches_the_exact_goal() {
        // A chair 0.175 m right of the goal, the table 0.3 m left of it: with the chair the
        // disc fits only in a 15 mm strip beside the goal; without it, at the goal.
        let chair = r#", { "id": "chair1", "label": "chair", "pose": [4.3, 2.0, 0.0], "shape": { "rect": [0.45, 0.45] } }"#;
        let world = room(
            chair,
            r#""mobile_base", "manipulator""#,
            r#"{ "goal": [3.9, 2.0] }"#,
        );
        let (graph, result) = plan(&world, &Knowledge::astron());
        assert_eq!(graph.layers.len(), 2);
        let prior = &graph.layers[0];
        assert_eq!(prior.kinds[prior.goal.unwrap()], NodeKind::GoalPlace);
        let without_chair = &graph.layers[1];
        let goal = without_chair.goal.unwrap();
        assert_eq!(without_chair.kinds[goal], NodeKind::Goal);
        assert_eq!(without_chair.nodes[goal], Point::new(3.9, 2.0));
        assert!(result.strategies[0].cost.is_some());
        let exact = result.strategies[1]
            .plan
            .as_ref()
            .expect("the chair-removed layer reaches the goal");
        assert_eq!(exact.goal_reached_at(&world), None);
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(48))]

        /// Wherever the goal stands beside the table, the layer's goal is the goal itself when
        /// the disc fits there, and otherwise a place within the tolerance where the disc fits,
        /// which the plan reaches (executable), or no plan at all.
        #[test]
        fn moved_goal_is_within_tolerance_and_collision_free(
            x in 2.1f64..3.9,
            y in 1.3f64..2.7,
            tolerance in 0.0f64..0.5,
        ) {
            let goal = Point::new(x, y);
            let table = crate::geometry::Aabb { min: Point::new(2.4, 1.6), max: Point::new(3.6, 2.4) };
            proptest::prop_assume!(!table.contains_within(&goal, 0.0));
            let task = format!(r#"{{ "goal": [{x}, {y}], "goal_tolerance": {tolerance} }}"#);
            let world = room("", r#""mobile_base""#, &task);
            let knowledge = Knowledge::astron();
            let (graph, result) = plan(&world, &knowledge);
            let layer = &graph.layers[0];
            let node = layer.goal.unwrap();
            let collision = world.collision_world(&world.initial_state());
            let radius = world.robot.radius();
            if collision.point_free(&goal, radius) {
                proptest::prop_assert_eq!(layer.kinds[node], NodeKind::Goal);
                proptest::prop_assert!(result.best_plan().unwrap().goal_reached_at(&world).is_none());
            } else if layer.kinds[node] == NodeKind::GoalPlace {
                let place = layer.nodes[node];
                proptest::prop_assert!((place - goal).norm() <= tolerance + 1e-9);
                proptest::prop_assert!(collision.point_free(&place, radius));
                let plan = result.best_plan().unwrap();
                let reached = plan.goal_reached_at(&world).unwrap();
                proptest::prop_assert!(reached.distance <= tolerance + 1e-9);
                proptest::prop_assert!(check_plan(&world, &knowledge, plan).is_ok());
            } else {
                proptest::prop_assert!(result.best.is_none());
                // Nothing within the tolerance (the room is open: every free place is
                // reachable), so the nearest free place is beyond it, at most one step off.
                let near = blocked_goal(&world).unwrap().nearest_free.unwrap();
                proptest::prop_assert!(near.distance + GOAL_PLACE_STEP > tolerance, "{near:?}");
            }
        }
    }
}
