//! Passages a given width wide, approached straight or at an angle: the worlds of the
//! narrow-passage runs (`closed_loop.rs`'s `narrow_passages`, `examples/passage_report`).
//!
//! Two kinds, both in a 6 m × 5 m room with the passage's centre at (3.0, 2.5) and its axis
//! along x:
//! - [`PassageKind::Door`]: a door in a 0.1 m wall across the room at x = 3 (a thin passage);
//! - [`PassageKind::Objects`]: the gap between two 0.6 m deep cabinets that reach to within
//!   0.25 m of the room's border (too little for the robot), so the gap is the only way (a
//!   0.6 m long passage).
//!
//! The robot starts 1.8 m before the passage's centre, `approach` away from its axis, facing
//! the passage; the goal is 1.5 m behind it on the axis, so an approach at an angle turns in
//! or just before the passage.

use std::sync::Arc;

use controllers::math::Vec2;
use planner::action_graph::ActionGraphParams;
use planner::knowledge::Knowledge;
use planner::methods::{self, Method};
use planner::plan::PlanStep;
use planner::scenario::{parse_scenario, ScenarioError};
use planner::world::World;
use runtime::poses;
use runtime::sim::scene::SimScene;

use super::closed_loop::{no_replan, ClosedLoop, ClosedLoopConfig, FollowOutcome, RunMetrics};

/// Centre of the passage, map frame.
pub const PASSAGE_CENTRE: [f64; 2] = [3.0, 2.5];

/// Which passage.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PassageKind {
    /// A door in a 0.1 m thick wall.
    Door,
    /// A 0.6 m deep gap between two cabinets.
    Objects,
}

impl PassageKind {
    /// Both kinds.
    pub const ALL: [PassageKind; 2] = [PassageKind::Door, PassageKind::Objects];

    /// A short name for tables.
    pub fn name(self) -> &'static str {
        match self {
            PassageKind::Door => "door in a wall",
            PassageKind::Objects => "gap between objects",
        }
    }
}

/// The scenario of a passage `width` metres wide (free space between the obstacles), approached
/// `approach` radians off its axis, for a disc robot of `radius`.
pub fn passage_world(
    kind: PassageKind,
    width: f64,
    approach: f64,
    radius: f64,
) -> Result<World, ScenarioError> {
    let [cx, cy] = PASSAGE_CENTRE;
    let (low, high) = (cy - 0.5 * width, cy + 0.5 * width);
    let (walls, objects) = match kind {
        PassageKind::Door => {
            // A wall's rectangle reaches half its thickness (0.05 m) beyond its ends.
            let walls = format!(
                r#"[ {{ "from": [{cx}, 0.0], "to": [{cx}, {}] }}, {{ "from": [{cx}, {}], "to": [{cx}, 5.0] }} ]"#,
                low - 0.05,
                high + 0.05
            );
            (walls, "[]".to_owned())
        }
        PassageKind::Objects => {
            let length = 2.5 - 0.25 - 0.5 * width;
            let objects = format!(
                r#"[ {{ "id": "cabinet_south", "label": "cabinet", "pose": [{cx}, {}, 0.0], "shape": {{ "rect": [0.6, {length}] }} }},
                    {{ "id": "cabinet_north", "label": "cabinet", "pose": [{cx}, {}, 0.0], "shape": {{ "rect": [0.6, {length}] }} }} ]"#,
                low - 0.5 * length,
                high + 0.5 * length
            );
            ("[]".to_owned(), objects)
        }
    };
    let start = Vec2::new(cx - 1.8 * approach.cos(), cy - 1.8 * approach.sin());
    let goal = Vec2::new(cx + 1.5, cy);
    let text = format!(
        r#"{{ "name": "passage", "map": {{ "min": [0.0, 0.0], "max": [6.0, 5.0] }},
             "walls": {walls}, "objects": {objects},
             "robot": {{ "footprint": {{ "circle": {radius} }}, "subsystems": ["mobile_base"],
                        "pose": [{}, {}, {approach}], "holding": null }},
             "task": {{ "goal": [{}, {}] }} }}"#,
        start.x, start.y, goal.x, goal.y
    );
    parse_scenario(&text, "passage.json".as_ref())
}

/// How a passage run ended, and what it saw.
#[derive(Debug, Clone, PartialEq)]
pub struct PassageRun {
    /// How the run ended.
    pub outcome: FollowOutcome,
    /// Smallest clearance between the footprint and anything over the run, metres.
    pub min_clearance: f64,
    /// Ticks whose command the safety stop replaced.
    pub stopped_ticks: usize,
    /// Simulated time at the end, seconds.
    pub time: f64,
}

impl PassageRun {
    /// True when the executor finished the task and the footprint never touched anything.
    pub fn driven(&self) -> bool {
        matches!(self.outcome, FollowOutcome::Arrived { .. }) && self.min_clearance > 0.0
    }
}

/// Plans `world`'s task with the runtime's worker and executes it with the runtime's executor
/// (`config`), without a re-plan hook: a `Stuck` ends the run, as it would put the live robot
/// into re-planning the same path.
pub fn drive_passage(world: &World, config: ClosedLoopConfig, max_time: f64) -> PassageRun {
    let start = poses::pose2(&world.robot.pose);
    let mut closed_loop = ClosedLoop::new(SimScene::from_world(world), start, config);
    let mut outcomes = Vec::new();
    closed_loop.execute_task(
        world,
        Arc::new(Knowledge::astron()),
        Vec::new(),
        max_time,
        &mut no_replan,
        &mut outcomes,
    );
    finish(
        &closed_loop,
        outcomes.last().copied().unwrap_or(FollowOutcome::Timeout),
    )
}

/// The movements of `world`'s best plan with `passage_clearance` instead of the planner's
/// default (0: every passage the robot fits through), joined into one path; `None` when there
/// is none.
pub fn planned_path(world: &World, passage_clearance: f64) -> Option<Vec<Vec2>> {
    let knowledge = Knowledge::astron();
    let mut params = ActionGraphParams::default();
    params.movement.passage_clearance = passage_clearance;
    let graph = methods::build(world, &knowledge, Method::ActionGraph, &params).ok()?;
    let result = graph.plan(&knowledge);
    let path = result
        .best_plan()?
        .steps
        .iter()
        .filter_map(|step| match step {
            PlanStep::Movement { path, .. } => Some(path.iter().copied().map(poses::vec2)),
            PlanStep::Action { .. } => None,
        })
        .flatten()
        .collect();
    Some(path)
}

/// As [`drive_passage`], the path planned with `passage_clearance` ([`planned_path`]), to
/// measure what the executor drives whatever clearance the planner asks for; `None` when that
/// planner finds no path. The loop, with its record, comes back too.
pub fn drive_planned_with(
    world: &World,
    passage_clearance: f64,
    config: ClosedLoopConfig,
    max_time: f64,
) -> Option<(PassageRun, ClosedLoop)> {
    let path = planned_path(world, passage_clearance)?;
    let start = poses::pose2(&world.robot.pose);
    let mut closed_loop = ClosedLoop::new(SimScene::from_world(world), start, config);
    let outcome = closed_loop.follow(world, &path, max_time, &mut no_replan);
    Some((finish(&closed_loop, outcome), closed_loop))
}

fn finish(closed_loop: &ClosedLoop, outcome: FollowOutcome) -> PassageRun {
    let metrics = RunMetrics::of(closed_loop.samples());
    PassageRun {
        outcome,
        min_clearance: metrics.min_clearance,
        stopped_ticks: metrics.stopped_ticks,
        time: closed_loop.time(),
    }
}
