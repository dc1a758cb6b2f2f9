//! Scene graphs (§3.3.3) and precondition matching (§3.3.4).
//!
//! A scene graph has the present objects, the robot and its subsystems as nodes, and labelled
//! relations as directed edges:
//! - `on` (bottle → table), `in` (person → chair, pushed chair → table): from placements;
//! - `held` (manipulator → object), `free` (a manipulator holding nothing has a self-loop),
//!   `holds` (person → object handed over);
//! - `beside` (outlines 0–1.0 m apart) and `around` (1.0–2.0 m), classified from the larger
//!   footprint to the smaller (by area; equal areas: from the lower object index).
//!
//! A [`Pattern`] matches when the scene graph *contains* the pattern's edges between the matched
//! nodes, whatever other relations they have (not node-induced; DESIGN.md §7: petgraph's VF2
//! would demand the induced subgraph). Negative conditions (`absent`) and centre-distance ranges
//! refine a match. The matcher is a small backtracking search over pattern nodes in declaration
//! order with candidates in scene order, so matches come out in a deterministic order.

use std::collections::BTreeSet;

use crate::geometry::{Obstacle, ObstacleKey, Point};
use crate::world::{ObjectIndex, Placement, Subsystem, World, WorldState};

/// Outline distance up to which two objects are `beside` each other, metres (§3.3.3).
pub const BESIDE_MAX: f64 = 1.0;
/// Outline distance up to which two objects are `around` each other, metres (§3.3.3).
pub const AROUND_MAX: f64 = 2.0;

/// A node of a scene graph.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum SceneNode {
    /// A scene object.
    Object(ObjectIndex),
    /// The robot.
    Robot,
    /// One of the robot's subsystems.
    Subsystem(Subsystem),
}

/// A relation between two scene nodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Relation {
    /// Outlines 0–1.0 m apart.
    Beside,
    /// Outlines 1.0–2.0 m apart.
    Around,
    /// Inside, or seated on.
    In,
    /// Standing on.
    On,
    /// Held by the robot's manipulator (manipulator → object).
    Held,
    /// The manipulator holds nothing (self-loop).
    Free,
    /// Held by a person (person → object).
    Holds,
}

impl Relation {
    /// Every relation.
    pub const ALL: [Relation; 7] = [
        Relation::Beside,
        Relation::Around,
        Relation::In,
        Relation::On,
        Relation::Held,
        Relation::Free,
        Relation::Holds,
    ];

    /// The name used in files.
    pub fn name(self) -> &'static str {
        match self {
            Relation::Beside => "beside",
            Relation::Around => "around",
            Relation::In => "in",
            Relation::On => "on",
            Relation::Held => "held",
            Relation::Free => "free",
            Relation::Holds => "holds",
        }
    }

    /// The relation with this name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|r| r.name() == name)
    }
}

/// The scene graph of one world state.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SceneGraph {
    /// Nodes: present objects in index order, then the robot, then its subsystems.
    pub nodes: Vec<SceneNode>,
    /// Edges `(from, relation, to)`.
    pub edges: BTreeSet<(SceneNode, Relation, SceneNode)>,
}

impl SceneGraph {
    /// The scene graph of `world` in `state`.
    pub fn new(world: &World, state: &WorldState) -> Self {
        let mut nodes: Vec<SceneNode> = (0..world.objects.len())
            .filter(|&i| state.present(i))
            .map(SceneNode::Object)
            .collect();
        nodes.push(SceneNode::Robot);
        nodes.extend(world.robot.subsystems.iter().map(|&s| SceneNode::Subsystem(s)));
        let mut edges = BTreeSet::new();
        let manipulator = SceneNode::Subsystem(Subsystem::Manipulator);
        let has_manipulator = world.robot.subsystems.contains(&Subsystem::Manipulator);
        for (i, placement) in state.placements.iter().enumerate() {
            let object = SceneNode::Object(i);
            match *placement {
                Placement::On(support) => {
                    edges.insert((object, Relation::On, SceneNode::Object(support)));
                }
                Placement::In(container) => {
                    edges.insert((object, Relation::In, SceneNode::Object(container)));
                }
                Placement::HeldByRobot if has_manipulator => {
                    edges.insert((manipulator, Relation::Held, object));
                }
                Placement::HeldBy(person) => {
                    edges.insert((SceneNode::Object(person), Relation::Holds, object));
                }
                _ => {}
            }
        }
        if has_manipulator && state.held().is_none() {
            edges.insert((manipulator, Relation::Free, manipulator));
        }
        // Spatial relations between placed objects.
        let placed: Vec<(ObjectIndex, Point, Option<Obstacle>, f64)> = (0..world.objects.len())
            .filter_map(|i| {
                let pose = world.placed_pose(i, state)?;
                let shape = world.objects[i].shape;
                let obstacle = shape.map(|shape| Obstacle::new(ObstacleKey::Object(i), shape, pose));
                let area = shape.map_or(0.0, |s| match s {
                    crate::geometry::Shape::Circle { radius } => std::f64::consts::PI * radius * radius,
                    crate::geometry::Shape::Rect { length, width } => length * width,
                });
                Some((i, pose.position, obstacle, area))
            })
            .collect();
        for (a, (index_a, point_a, obstacle_a, area_a)) in placed.iter().enumerate() {
            for (index_b, point_b, obstacle_b, area_b) in &placed[a + 1..] {
                let reach = obstacle_a.map_or(0.0, |o| o.shape.circumradius())
                    + obstacle_b.map_or(0.0, |o| o.shape.circumradius())
                    + AROUND_MAX;
                if (point_b - point_a).norm() > reach {
                    continue;
                }
                let distance = match (obstacle_a, obstacle_b) {
                    (Some(a), Some(b)) => a.distance_to_obstacle(b),
                    (Some(a), None) => a.distance_to_point(point_b),
                    (None, Some(b)) => b.distance_to_point(point_a),
                    (None, None) => (point_b - point_a).norm(),
                };
                let relation = if distance <= BESIDE_MAX {
                    Relation::Beside
                } else if distance <= AROUND_MAX {
                    Relation::Around
                } else {
                    continue;
                };
                let (larger, smaller) = if area_b > area_a {
                    (*index_b, *index_a)
                } else {
                    (*index_a, *index_b)
                };
                edges.insert((SceneNode::Object(larger), relation, SceneNode::Object(smaller)));
            }
        }
        Self { nodes, edges }
    }

    /// True when the edge exists.
    pub fn has(&self, from: SceneNode, relation: Relation, to: SceneNode) -> bool {
        self.edges.contains(&(from, relation, to))
    }
}

/// What a pattern node may match.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum NodeSelector {
    /// Any present object with this label.
    Label(String),
    /// The robot.
    Robot,
    /// The robot's subsystem.
    Subsystem(Subsystem),
}

impl NodeSelector {
    /// The selector a file's word names: `robot`, a subsystem name, or an object label.
    pub fn from_word(word: &str) -> Self {
        if word == "robot" {
            NodeSelector::Robot
        } else if let Some(subsystem) = Subsystem::from_name(word) {
            NodeSelector::Subsystem(subsystem)
        } else {
            NodeSelector::Label(word.to_owned())
        }
    }

    fn accepts(&self, world: &World, node: SceneNode) -> bool {
        match (self, node) {
            (NodeSelector::Label(label), SceneNode::Object(i)) => world.objects[i].label == *label,
            (NodeSelector::Robot, SceneNode::Robot) => true,
            (NodeSelector::Subsystem(s), SceneNode::Subsystem(t)) => *s == t,
            _ => false,
        }
    }
}

/// One end of a negative condition: a pattern variable, any node a selector accepts, or any
/// node at all.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum AbsentEnd {
    /// The node matched by pattern variable `n`.
    Variable(usize),
    /// Any node the selector accepts.
    Any(NodeSelector),
    /// Any node.
    Anything,
}

/// A precondition pattern: nodes, edges that must exist, edges that must not, and centre
/// distance ranges.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Pattern {
    /// Variables in declaration order: name and selector.
    pub nodes: Vec<(String, NodeSelector)>,
    /// Edges between variables that must exist.
    pub edges: Vec<(usize, Relation, usize)>,
    /// Edges that must not exist.
    pub absent: Vec<(AbsentEnd, Relation, AbsentEnd)>,
    /// Centre-to-centre distance ranges between two object variables, metres.
    pub distances: Vec<(usize, usize, f64, f64)>,
}

impl Pattern {
    /// Index of the variable with this name.
    pub fn variable(&self, name: &str) -> Option<usize> {
        self.nodes.iter().position(|(n, _)| n == name)
    }

    /// Every match in `graph`: one scene node per variable, injective, in a deterministic order.
    pub fn matches(&self, world: &World, state: &WorldState, graph: &SceneGraph) -> Vec<Vec<SceneNode>> {
        let mut found = Vec::new();
        let mut binding = Vec::with_capacity(self.nodes.len());
        self.extend(world, state, graph, &mut binding, &mut found);
        found
    }

    fn extend(
        &self,
        world: &World,
        state: &WorldState,
        graph: &SceneGraph,
        binding: &mut Vec<SceneNode>,
        found: &mut Vec<Vec<SceneNode>>,
    ) {
        let next = binding.len();
        if next == self.nodes.len() {
            if self.complete_match_holds(world, state, graph, binding) {
                found.push(binding.clone());
            }
            return;
        }
        let selector = &self.nodes[next].1;
        for &candidate in &graph.nodes {
            if !selector.accepts(world, candidate) || binding.contains(&candidate) {
                continue;
            }
            binding.push(candidate);
            // Edges whose both ends are bound must already exist.
            let consistent = self
                .edges
                .iter()
                .filter(|(a, _, b)| *a <= next && *b <= next && (*a == next || *b == next))
                .all(|&(a, relation, b)| graph.has(binding[a], relation, binding[b]));
            if consistent {
                self.extend(world, state, graph, binding, found);
            }
            binding.pop();
        }
    }

    fn complete_match_holds(
        &self,
        world: &World,
        state: &WorldState,
        graph: &SceneGraph,
        binding: &[SceneNode],
    ) -> bool {
        let distances_hold = self.distances.iter().all(|&(a, b, min, max)| {
            let (SceneNode::Object(a), SceneNode::Object(b)) = (binding[a], binding[b]) else {
                return false;
            };
            match (world.placed_pose(a, state), world.placed_pose(b, state)) {
                (Some(pa), Some(pb)) => {
                    let distance = (pb.position - pa.position).norm();
                    distance >= min && distance <= max
                }
                _ => false,
            }
        });
        if !distances_hold {
            return false;
        }
        let end_accepts = |end: &AbsentEnd, node: SceneNode| match end {
            AbsentEnd::Variable(v) => binding[*v] == node,
            AbsentEnd::Any(selector) => selector.accepts(world, node),
            AbsentEnd::Anything => true,
        };
        self.absent.iter().all(|(from, relation, to)| {
            !graph
                .edges
                .iter()
                .any(|&(a, r, b)| r == *relation && end_accepts(from, a) && end_accepts(to, b))
        })
    }
}
