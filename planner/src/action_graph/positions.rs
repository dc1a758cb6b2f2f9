//! Action positions: where the robot can stand to execute an action instance (eq. 2.3,
//! §3.3.5, §4.7.3, §4.8.2).

use std::collections::BTreeMap;

use super::{Layer, NodeKind};
use crate::geometry::{CollisionWorld, ObstacleKey, Point, Pose, Vector};
use crate::knowledge::{ActionInstance, ActionKnowledge, Knowledge, Positions};
use crate::movement::NodeTriangulation;
use crate::mpf::handover::{ActionPositionField, ActionPositionParams};
use crate::world::{ObjectIndex, Placement, World, WorldState};

/// Action positions closer than this to one already made for the same action are dropped, metres.
const ACTION_POSITION_MERGE: f64 = 0.01;

/// Adds the action positions of every instance applicable in the layer's state (instances
/// appended to `instances`); returns each new node with its instance's index.
///
/// - [`Positions::TowardsNodes`] (ASTRON, eq. 2.3): the target's reachable nodes are its
///   Delaunay neighbours among the layer's movement nodes; towards each reachable node p_n the
///   action position is p_a = p_o + d_a · (p_n − p_o) / |p_n − p_o|.
/// - [`Positions::Circle`] (WDAG, §3.3.5): N_pa points on the circle of the action's reach
///   around the target, the first pointing away from the target's support (a bottle on a table:
///   away from the table's centre) or along the target's heading.
/// - [`Positions::LocalMinima`] (§4.7.3) and [`Positions::SingleMinimum`] (§4.8.2): the local
///   minima of the action model's field (model around the target plus the layer's obstacle
///   potential, [`crate::mpf::handover::action_positions`]) below the model's threshold, deepest first; or
///   only the deepest one where the robot fits.
///
/// A position is kept when the robot fits there and, for the geometric kinds, nothing but the
/// target (and what it stands on or in) lies on the line to the target; an action model's field
/// already says where its action works. Positions closer than 1 cm to one already made for the
/// same instance are dropped.
pub(super) fn add_action_positions(
    world: &World,
    knowledge: &Knowledge,
    collision: &CollisionWorld,
    layer: &mut Layer,
    radius: f64,
    instances: &mut Vec<ActionInstance>,
) -> Vec<(usize, usize)> {
    let state = layer.state.clone();
    let movement_nodes: Vec<Point> = layer
        .nodes
        .iter()
        .zip(&layer.kinds)
        .filter(|(_, kind)| matches!(kind, NodeKind::Movement | NodeKind::Vacated(_)))
        .map(|(p, _)| *p)
        .collect();
    let mut finder = ActionPositionFinder::new(&movement_nodes);
    let mut result = Vec::new();
    for instance in knowledge.instances(world, &state) {
        let positions = finder.positions(world, knowledge, collision, radius, &state, &instance);
        if positions.is_empty() {
            continue;
        }
        instances.push(instance);
        let id = instances.len() - 1;
        for position in positions {
            let node = layer.push_node(position, NodeKind::ActionPosition(id));
            result.push((node, id));
        }
    }
    result
}

/// Computes action positions of instances in one world state; caches the triangulation of the
/// movement nodes, each target's reachable nodes and the state's obstacle potential for action
/// models.
pub(crate) struct ActionPositionFinder<'a> {
    movement_nodes: &'a [Point],
    triangulation: Option<NodeTriangulation>,
    reachable_by_target: BTreeMap<ObjectIndex, Vec<Point>>,
    action_field: Option<ActionPositionField>,
}

impl<'a> ActionPositionFinder<'a> {
    pub(crate) fn new(movement_nodes: &'a [Point]) -> Self {
        Self {
            movement_nodes,
            triangulation: None,
            reachable_by_target: BTreeMap::new(),
            action_field: None,
        }
    }

    /// The action positions of `instance` in `state` (see [`add_action_positions`]): the
    /// candidates its kind of positions gives, then those the robot can use.
    pub(crate) fn positions(
        &mut self,
        world: &World,
        knowledge: &Knowledge,
        collision: &CollisionWorld,
        radius: f64,
        state: &WorldState,
        instance: &ActionInstance,
    ) -> Vec<Point> {
        let action = &knowledge.actions[instance.action];
        let Some(target_pose) = world.placed_pose(instance.target, state) else {
            return Vec::new();
        };
        let reach = action.reach(world, instance.target);
        let candidates: Vec<Point> = match action.positions {
            Positions::TowardsNodes => self.towards_nodes(instance.target, &target_pose, reach),
            Positions::Circle(count) => on_circle(world, state, instance.target, &target_pose, reach, count),
            Positions::SingleMinimum | Positions::LocalMinima => {
                let Some(model) = &action.action_model else {
                    return Vec::new(); // the knowledge loader refuses minima without a model
                };
                let threshold = match action.positions {
                    Positions::SingleMinimum => f64::INFINITY,
                    _ => model.threshold,
                };
                let Some(field) = self.action_field(collision, radius) else {
                    return Vec::new();
                };
                field
                    .positions(&target_pose, &model.expression, threshold)
                    // The arm's reach still bounds where the action can be done (the executability
                    // check's action distance).
                    .map(|minima| {
                        minima
                            .into_iter()
                            .map(|m| m.position)
                            .filter(|p| (p - target_pose.position).norm() <= reach)
                            .collect()
                    })
                    .unwrap_or_default()
            }
        };
        usable_positions(
            collision,
            radius,
            state,
            instance,
            action,
            &target_pose.position,
            candidates,
        )
    }

    /// [`Positions::TowardsNodes`] (eq. 2.3): towards each movement node that neighbours the
    /// target in the Delaunay triangulation, the point `reach` from the target.
    fn towards_nodes(&mut self, target_object: ObjectIndex, target_pose: &Pose, reach: f64) -> Vec<Point> {
        let target = target_pose.position;
        let (movement_nodes, triangulation) = (self.movement_nodes, &mut self.triangulation);
        let reachable = self.reachable_by_target.entry(target_object).or_insert_with(|| {
            triangulation
                .get_or_insert_with(|| NodeTriangulation::new(movement_nodes))
                .neighbours_if_inserted(&target)
                .into_iter()
                .filter(|&n| n < movement_nodes.len())
                .map(|n| movement_nodes[n])
                .collect()
        });
        reachable
            .iter()
            .filter_map(|node| {
                let direction = node - target;
                let length = direction.norm();
                (length > 1e-9).then(|| target + direction * (reach / length))
                // eq. 2.3
            })
            .collect()
    }

    /// The state's action-position field for action models, made on first use; `None` when the
    /// map is too large for one.
    fn action_field(&mut self, collision: &CollisionWorld, radius: f64) -> Option<&mut ActionPositionField> {
        match &mut self.action_field {
            Some(field) => Some(field),
            empty => ActionPositionField::new(
                &collision.map,
                &collision.obstacles,
                radius,
                &ActionPositionParams::default(),
            )
            .ok()
            .map(|field| empty.insert(field.with_occupancy(collision.grid.as_deref(), radius))),
        }
    }
}

/// [`Positions::Circle`] (§3.3.5): `count` points on the circle of `reach` around the target, the
/// first pointing away from the target's support or along the target's heading.
fn on_circle(
    world: &World,
    state: &WorldState,
    target_object: ObjectIndex,
    target_pose: &Pose,
    reach: f64,
    count: usize,
) -> Vec<Point> {
    let target = target_pose.position;
    let support = match state.placements[target_object] {
        Placement::On(support) | Placement::In(support) => world.placed_pose(support, state),
        _ => None,
    };
    let away = support.map(|s| target - s.position).filter(|d| d.norm() > 1e-6);
    let first = away.map_or(target_pose.yaw, |d| d.y.atan2(d.x));
    (0..count)
        .map(|k| {
            let angle = first + std::f64::consts::TAU * k as f64 / count as f64;
            target + Vector::new(angle.cos(), angle.sin()) * reach
        })
        .collect()
}

/// The candidates the robot fits at (and, for the geometric kinds, sees the target from), in
/// order, without near-duplicates; at most one for [`Positions::SingleMinimum`].
fn usable_positions(
    collision: &CollisionWorld,
    radius: f64,
    state: &WorldState,
    instance: &ActionInstance,
    action: &ActionKnowledge,
    target: &Point,
    candidates: Vec<Point>,
) -> Vec<Point> {
    // An action model says where its action works, so its positions need only fit the robot
    // (`needs_line_of_sight`). §4.8.2's single minimum is the deepest minimum the robot fits
    // at, so later ones are tried only when deeper ones fail.
    let most = match action.positions {
        Positions::SingleMinimum => 1,
        _ => usize::MAX,
    };
    let needs_sight = action.needs_line_of_sight();
    let sight_ignores = line_of_sight_exceptions(state, instance.target);
    let mut made: Vec<Point> = Vec::new();
    for position in candidates {
        if made.len() == most {
            break;
        }
        if made.iter().any(|p| (p - position).norm() < ACTION_POSITION_MERGE) {
            continue;
        }
        if collision.point_free(&position, radius)
            && (!needs_sight || collision.line_of_sight(&position, target, |k| sight_ignores.contains(&k)))
        {
            made.push(position);
        }
    }
    made
}

/// What may stand between the robot and the target it acts on: the target and what it is on or
/// in (a bottle on a table is picked up across the table).
pub fn line_of_sight_exceptions(state: &WorldState, target: ObjectIndex) -> Vec<ObstacleKey> {
    let mut keys = vec![ObstacleKey::Object(target)];
    if let Placement::On(support) | Placement::In(support) = state.placements[target] {
        keys.push(ObstacleKey::Object(support));
    }
    keys
}
