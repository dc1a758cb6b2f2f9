//! The sequential comparison methods of §3.5.2: a task-then-motion planner (`tamp`) and
//! navigation among movable obstacles (`namo`). Both decide actions one at a time and check each
//! against the motion of the moment; the action graph optimises content, order and place at once.
//!
//! - `tamp`: action sequences with the fewest actions first (breadth by length, every order);
//!   each action is checked on the movement graph of the world state it is executed in, the
//!   robot going to the nearest reachable action position; the first length with a feasible
//!   sequence wins, its cheapest sequence is the plan.
//! - `namo`: the fewest-action symbolic sequence that makes the goal scene true (none for a
//!   position goal), executed leg by leg; each leg takes the shortest path when movable objects
//!   are ignored, and clears the movable objects on it in path order. An object the robot cannot
//!   clear with its hand full is cleared after putting the held object on the nearest table;
//!   the robot then picks it up again.

use std::collections::{BTreeMap, BTreeSet, VecDeque};

use crate::action_graph::{
    goal_scene_holds, movement_route, resolve_goal_facts, ActionGraphBuildError, ActionPositionFinder,
    GoalCondition,
};
use crate::geometry::{CollisionWorld, Obstacle, ObstacleKey, Point};
use crate::knowledge::{ActionInstance, EffectOp, Knowledge};
use crate::movement::{MovementGraph, MovementParams};
use crate::plan::{pull_string, Plan, PlanStep};
use crate::world::{ObjectIndex, Placement, World, WorldState};

/// Most actions `tamp` tries in one sequence.
pub const TAMP_MAX_ACTIONS: usize = 6;

/// A driven polyline and its length.
type Route = (f64, Vec<Point>);

/// Motion queries per world state, with the movement graph of each state built once.
struct Motion<'a> {
    world: &'a World,
    radius: f64,
    params: MovementParams,
    graphs: BTreeMap<WorldState, (MovementGraph, CollisionWorld)>,
    paths: BTreeMap<(WorldState, [u64; 4]), Option<Route>>,
}

impl<'a> Motion<'a> {
    fn new(world: &'a World, params: MovementParams) -> Self {
        Self {
            world,
            radius: world.robot.radius(),
            params,
            graphs: BTreeMap::new(),
            paths: BTreeMap::new(),
        }
    }

    fn graph(
        &mut self,
        state: &WorldState,
    ) -> Result<&(MovementGraph, CollisionWorld), ActionGraphBuildError> {
        if !self.graphs.contains_key(state) {
            let collision = self.world.collision_world(state);
            let graph = MovementGraph::build(&collision, self.radius, &self.params)?;
            self.graphs.insert(state.clone(), (graph, collision));
        }
        Ok(&self.graphs[state])
    }

    /// Shortest collision-free movement in `state`, shortened by string pulling.
    fn path(
        &mut self,
        state: &WorldState,
        from: Point,
        to: Point,
    ) -> Result<Option<(f64, Vec<Point>)>, ActionGraphBuildError> {
        let key = (
            state.clone(),
            [from.x.to_bits(), from.y.to_bits(), to.x.to_bits(), to.y.to_bits()],
        );
        if let Some(known) = self.paths.get(&key) {
            return Ok(known.clone());
        }
        let radius = self.radius;
        let clearance = self.params.clearance_margin.max(0.0);
        let (graph, collision) = self.graph(state)?;
        let result = if (to - from).norm() < 1e-9 {
            Some((0.0, vec![from]))
        } else if collision.segment_free(&from, &to, radius) {
            Some(((to - from).norm(), vec![from, to]))
        } else {
            movement_route(graph, collision, radius, from, to).map(|points| {
                let points = pull_string(collision, radius, clearance, &points);
                (points.windows(2).map(|s| (s[1] - s[0]).norm()).sum(), points)
            })
        };
        self.paths.insert(key, result.clone());
        Ok(result)
    }

    /// Action positions of `instance` in `state`.
    fn positions(
        &mut self,
        knowledge: &Knowledge,
        state: &WorldState,
        instance: &ActionInstance,
    ) -> Result<Vec<Point>, ActionGraphBuildError> {
        let (world, radius) = (self.world, self.radius);
        let (graph, collision) = self.graph(state)?;
        let mut finder = ActionPositionFinder::new(&graph.nodes);
        Ok(finder.positions(world, knowledge, collision, radius, state, instance))
    }

    /// Goes from `from` to the nearest reachable action position of `instance`.
    fn approach(
        &mut self,
        knowledge: &Knowledge,
        state: &WorldState,
        from: Point,
        instance: &ActionInstance,
    ) -> Result<Option<(f64, Vec<Point>)>, ActionGraphBuildError> {
        let mut best: Option<(f64, Vec<Point>)> = None;
        for position in self.positions(knowledge, state, instance)? {
            if let Some((cost, path)) = self.path(state, from, position)? {
                if best.as_ref().is_none_or(|(c, _)| cost < *c) {
                    best = Some((cost, path));
                }
            }
        }
        Ok(best)
    }
}

/// A partial plan being extended.
#[derive(Clone)]
struct Progress {
    state: WorldState,
    position: Point,
    steps: Vec<PlanStep>,
    cost: f64,
}

impl Progress {
    fn start(world: &World) -> Self {
        Self {
            state: world.initial_state(),
            position: world.robot.pose.position,
            steps: Vec::new(),
            cost: 0.0,
        }
    }

    fn drive(&mut self, cost: f64, path: Vec<Point>) {
        if let Some(last) = path.last() {
            self.position = *last;
        }
        if path.len() > 1 {
            self.cost += cost;
            self.steps.push(PlanStep::Movement { path, cost });
        }
    }

    fn act(&mut self, knowledge: &Knowledge, instance: &ActionInstance) {
        let cost = knowledge.actions[instance.action].cost;
        self.steps.push(PlanStep::Action {
            instance: instance.clone(),
            at: self.position,
            cost,
        });
        self.cost += cost;
        self.state = knowledge.apply(instance, &self.state).0;
    }

    fn into_plan(self) -> Plan {
        Plan {
            steps: self.steps,
            cost: self.cost,
        }
    }
}

/// Finishes a plan at the goal position (if the task has one) when the goal scene holds.
fn finish(
    motion: &mut Motion<'_>,
    world: &World,
    facts: &[GoalCondition],
    mut progress: Progress,
) -> Result<Option<Plan>, ActionGraphBuildError> {
    if !goal_scene_holds(facts, world, &progress.state) {
        return Ok(None);
    }
    if let Some(goal) = world.task.goal {
        let Some((cost, path)) = motion.path(&progress.state.clone(), progress.position, goal)? else {
            return Ok(None);
        };
        progress.drive(cost, path);
    }
    Ok(Some(progress.into_plan()))
}

/// `--method tamp`: fewest actions first, each checked on the motion of its state.
pub fn tamp(
    world: &World,
    knowledge: &Knowledge,
    params: &MovementParams,
) -> Result<Option<Plan>, ActionGraphBuildError> {
    let facts = resolve_goal_facts(world)?;
    let mut motion = Motion::new(world, *params);
    let limit = knowledge
        .max_changes
        .unwrap_or(TAMP_MAX_ACTIONS)
        .min(TAMP_MAX_ACTIONS);
    for length in 0..=limit {
        let mut best: Option<Plan> = None;
        extend_tamp(
            &mut motion,
            world,
            knowledge,
            &facts,
            Progress::start(world),
            length,
            &mut best,
        )?;
        if best.is_some() {
            return Ok(best);
        }
    }
    Ok(None)
}

fn extend_tamp(
    motion: &mut Motion<'_>,
    world: &World,
    knowledge: &Knowledge,
    facts: &[GoalCondition],
    progress: Progress,
    remaining: usize,
    best: &mut Option<Plan>,
) -> Result<(), ActionGraphBuildError> {
    if remaining == 0 {
        if let Some(plan) = finish(motion, world, facts, progress)? {
            if best.as_ref().is_none_or(|b| plan.cost < b.cost) {
                *best = Some(plan);
            }
        }
        return Ok(());
    }
    for instance in knowledge.instances(world, &progress.state) {
        let Some((cost, path)) = motion.approach(knowledge, &progress.state, progress.position, &instance)?
        else {
            continue;
        };
        let mut next = progress.clone();
        next.drive(cost, path);
        next.act(knowledge, &instance);
        extend_tamp(motion, world, knowledge, facts, next, remaining - 1, best)?;
    }
    Ok(())
}

/// The fewest-action symbolic sequence (breadth-first, knowledge order) that makes the goal
/// scene true, ignoring geometry.
fn symbolic_sequence(
    world: &World,
    knowledge: &Knowledge,
    facts: &[GoalCondition],
    cap: usize,
) -> Option<Vec<ActionInstance>> {
    let initial = world.initial_state();
    let mut seen = BTreeSet::from([initial.clone()]);
    let mut queue = VecDeque::from([(initial, Vec::new())]);
    while let Some((state, sequence)) = queue.pop_front() {
        if goal_scene_holds(facts, world, &state) {
            return Some(sequence);
        }
        if seen.len() > cap {
            return None;
        }
        for instance in knowledge.instances(world, &state) {
            let (next, _) = knowledge.apply(&instance, &state);
            if seen.insert(next.clone()) {
                let mut longer = sequence.clone();
                longer.push(instance);
                queue.push_back((next, longer));
            }
        }
    }
    None
}

/// Instances that clear `object` (remove it or tuck it away) in `state`.
fn clearing_instances(
    world: &World,
    knowledge: &Knowledge,
    state: &WorldState,
    object: ObjectIndex,
) -> Vec<ActionInstance> {
    knowledge
        .instances(world, state)
        .into_iter()
        .filter(|i| {
            i.target == object
                && knowledge.actions[i.action].effects.iter().any(|e| {
                    matches!(e, EffectOp::Remove(_) | EffectOp::Tuck(..))
                        && i.binding[e.changed()] == crate::scene::SceneNode::Object(object)
                })
        })
        .collect()
}

/// The state with the held object put aside, so that hand-dependent actions show.
fn hand_free(state: &WorldState) -> WorldState {
    let mut free = state.clone();
    if let Some(held) = state.held() {
        free.placements[held] = Placement::Removed;
    }
    free
}

/// `--method namo`: navigation legs along the shortest path that ignores movable objects,
/// clearing those on it.
pub fn namo(
    world: &World,
    knowledge: &Knowledge,
    params: &MovementParams,
    max_states: usize,
) -> Result<Option<Plan>, ActionGraphBuildError> {
    let facts = resolve_goal_facts(world)?;
    let Some(sequence) = symbolic_sequence(world, knowledge, &facts, max_states) else {
        return Ok(None);
    };
    let mut motion = Motion::new(world, *params);
    let mut progress = Progress::start(world);
    for instance in sequence {
        let positions = motion.positions(knowledge, &progress.state, &instance)?;
        if !namo_leg(&mut motion, world, knowledge, &mut progress, &positions)? {
            return Ok(None);
        }
        // Clearing may have changed the state; the action must still apply.
        if !knowledge.applicable(world, &progress.state, &instance) {
            return Ok(None);
        }
        progress.act(knowledge, &instance);
    }
    if !goal_scene_holds(&facts, world, &progress.state) {
        return Ok(None);
    }
    if let Some(goal) = world.task.goal {
        if !namo_leg(&mut motion, world, knowledge, &mut progress, &[goal])? {
            return Ok(None);
        }
    }
    Ok(Some(progress.into_plan()))
}

/// One NAMO leg to the nearest of `targets` (by the relaxed path); true when the robot got there.
fn namo_leg(
    motion: &mut Motion<'_>,
    world: &World,
    knowledge: &Knowledge,
    progress: &mut Progress,
    targets: &[Point],
) -> Result<bool, ActionGraphBuildError> {
    // Movable: what some action can clear once the hand is free.
    let free = hand_free(&progress.state);
    let movable: Vec<ObjectIndex> = (0..world.objects.len())
        .filter(|&o| {
            world.is_obstacle(o, &progress.state)
                && !clearing_instances(world, knowledge, &free, o).is_empty()
        })
        .collect();
    let mut relaxed = progress.state.clone();
    for &o in &movable {
        relaxed.placements[o] = Placement::Removed;
    }
    let mut best: Option<(f64, Vec<Point>, Point)> = None;
    for &target in targets {
        if let Some((cost, path)) = motion.path(&relaxed, progress.position, target)? {
            if best.as_ref().is_none_or(|(c, _, _)| cost < *c) {
                best = Some((cost, path, target));
            }
        }
    }
    let Some((_, relaxed_path, target)) = best else {
        return Ok(false);
    };
    // The movable objects on that path, in path order.
    let radius = motion.radius;
    let mut blocking: Vec<(usize, ObjectIndex)> = Vec::new();
    for (segment, pair) in relaxed_path.windows(2).enumerate() {
        for &o in &movable {
            let Some(pose) = world.placed_pose(o, &progress.state) else {
                continue;
            };
            let Some(shape) = world.objects[o].shape else {
                continue;
            };
            let obstacle = Obstacle::new(ObstacleKey::Object(o), shape, pose);
            if obstacle.distance_to_segment(&pair[0], &pair[1]) < radius
                && !blocking.iter().any(|(_, b)| *b == o)
            {
                blocking.push((segment, o));
            }
        }
    }
    for (_, object) in blocking {
        if !world.is_obstacle(object, &progress.state) {
            continue;
        }
        let mut clear = clearing_instances(world, knowledge, &progress.state, object);
        let mut set_down: Option<ObjectIndex> = None;
        if clear.is_empty() {
            // Hand full: put the held object on the nearest table first.
            let Some(held) = progress.state.held() else {
                return Ok(false);
            };
            let places: Vec<ActionInstance> = knowledge
                .instances(world, &progress.state)
                .into_iter()
                .filter(|i| {
                    knowledge.actions[i.action]
                        .effects
                        .iter()
                        .any(|e| matches!(e, EffectOp::Place(..)))
                        && i.affected == held
                })
                .collect();
            let mut nearest: Option<(f64, Vec<Point>, ActionInstance)> = None;
            for place in places {
                if let Some((cost, path)) =
                    motion.approach(knowledge, &progress.state, progress.position, &place)?
                {
                    if nearest.as_ref().is_none_or(|(c, _, _)| cost < *c) {
                        nearest = Some((cost, path, place));
                    }
                }
            }
            let Some((cost, path, place)) = nearest else {
                return Ok(false);
            };
            progress.drive(cost, path);
            progress.act(knowledge, &place);
            set_down = Some(held);
            clear = clearing_instances(world, knowledge, &progress.state, object);
        }
        let mut done = false;
        for instance in clear {
            if let Some((cost, path)) =
                motion.approach(knowledge, &progress.state, progress.position, &instance)?
            {
                progress.drive(cost, path);
                progress.act(knowledge, &instance);
                done = true;
                break;
            }
        }
        if !done {
            return Ok(false);
        }
        if let Some(held) = set_down {
            let pick = knowledge.instances(world, &progress.state).into_iter().find(|i| {
                knowledge.actions[i.action]
                    .effects
                    .iter()
                    .any(|e| matches!(e, EffectOp::Pick(_)))
                    && i.affected == held
            });
            let Some(pick) = pick else { return Ok(false) };
            let Some((cost, path)) = motion.approach(knowledge, &progress.state, progress.position, &pick)?
            else {
                return Ok(false);
            };
            progress.drive(cost, path);
            progress.act(knowledge, &pick);
        }
    }
    let state = progress.state.clone();
    let Some((cost, path)) = motion.path(&state, progress.position, target)? else {
        return Ok(false);
    };
    progress.drive(cost, path);
    Ok(true)
}
