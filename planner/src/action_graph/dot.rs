//! The action graph as Graphviz (`petgraph::dot`): one cluster per layer, labelled with the
//! changes that lead to it; nodes and action edges labelled with the knowledge's action labels.

use std::fmt;

use petgraph::dot::{Config, Dot};
use petgraph::graph::{DiGraph, NodeIndex};

use super::{ActionGraph, NodeKind};
use crate::knowledge::Knowledge;
use crate::world::World;

/// A node or edge of the drawn graph: its label and extra Graphviz attributes.
struct Drawn {
    label: String,
    attributes: &'static str,
}

impl fmt::Display for Drawn {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.label)
    }
}

impl ActionGraph {
    /// The graph in Graphviz's DOT language: a `digraph` with one `cluster_<layer>` subgraph per
    /// layer (label: `layer <index>: <changes>`, `prior` for layer 0); movement nodes as points,
    /// the start, the goal, action positions and action results (`<action> <target>`) and vacated
    /// places (`vacated <object>`) labelled; movement edges undirected, exits dashed, action
    /// edges bold and labelled `<action> <target>`. Node `i` is the `i`-th node counting through
    /// the layers in order.
    ///
    /// ```
    /// # use planner::action_graph::{ActionGraph, ActionGraphParams};
    /// # use planner::knowledge::Knowledge;
    /// # use planner::scenario::parse_scenario;
    /// let scenario = r#"{ "name": "room", "map": { "min": [0, 0], "max": [3, 2] }, "objects": [],
    ///   "robot": { "footprint": { "circle": 0.2 }, "subsystems": ["mobile_base"], "pose": [0.5, 1, 0] },
    ///   "task": { "goal": [2.5, 1] } }"#;
    /// let world = parse_scenario(scenario, "room.json".as_ref()).unwrap();
    /// let knowledge = Knowledge::astron();
    /// let graph = ActionGraph::build(&world, &knowledge, &ActionGraphParams::default()).unwrap();
    /// let dot = graph.to_dot(&world, &knowledge);
    /// assert!(dot.starts_with("digraph {") && dot.contains("subgraph cluster_0"));
    /// ```
    pub fn to_dot(&self, world: &World, knowledge: &Knowledge) -> String {
        let action_label = |instance: usize| {
            let instance = &self.instances[instance];
            format!(
                "{} {}",
                knowledge.actions[instance.action].label, world.objects[instance.target].id
            )
        };
        let mut graph: DiGraph<Drawn, Drawn> = DiGraph::with_capacity(self.node_count(), self.edge_count());
        let mut offsets = Vec::with_capacity(self.layers.len());
        for layer in &self.layers {
            offsets.push(graph.node_count());
            for kind in &layer.kinds {
                let (label, attributes) = match *kind {
                    NodeKind::Movement => (String::new(), "shape = point"),
                    NodeKind::Start => ("start".to_owned(), "shape = box"),
                    NodeKind::Goal => ("goal".to_owned(), "shape = doublecircle"),
                    NodeKind::GoalPlace => ("goal (moved)".to_owned(), "shape = doublecircle"),
                    NodeKind::ActionPosition(i) => (action_label(i), "shape = diamond"),
                    NodeKind::ActionResult(i) => (format!("after {}", action_label(i)), "shape = diamond"),
                    NodeKind::Vacated(object) => {
                        (format!("vacated {}", world.objects[object].id), "shape = circle")
                    }
                };
                graph.add_node(Drawn { label, attributes });
            }
        }
        let node = |layer: usize, node: usize| NodeIndex::new(offsets[layer] + node);
        for (index, layer) in self.layers.iter().enumerate() {
            for edge in &layer.edges {
                let drawn = Drawn {
                    label: String::new(),
                    attributes: "dir = none",
                };
                graph.add_edge(node(index, edge.from), node(index, edge.to), drawn);
            }
            for exit in &layer.exits {
                let drawn = Drawn {
                    label: String::new(),
                    attributes: "style = dashed",
                };
                graph.add_edge(node(index, exit.from), node(index, exit.to), drawn);
            }
        }
        for edge in &self.action_edges {
            let drawn = Drawn {
                label: action_label(edge.instance),
                attributes: "style = bold",
            };
            graph.add_edge(
                node(edge.from.layer, edge.from.node),
                node(edge.to.layer, edge.to.node),
                drawn,
            );
        }
        let content = Dot::with_attr_getters(
            &graph,
            &[Config::GraphContentOnly],
            &|_, edge| edge.weight().attributes.to_owned(),
            &|_, (_, drawn)| drawn.attributes.to_owned(),
        );
        let mut dot = format!("digraph {{\n{content}");
        for (index, layer) in self.layers.iter().enumerate() {
            let changes: Vec<String> = layer.changes.iter().map(|c| c.describe(world)).collect();
            let title = if index == 0 {
                "prior".to_owned()
            } else {
                changes.join(", ")
            };
            dot.push_str(&format!(
                "    subgraph cluster_{index} {{\n        label = \"layer {index}: {}\"\n       ",
                title.replace('"', "\\\"")
            ));
            for n in 0..layer.nodes.len() {
                dot.push_str(&format!(" {}", offsets[index] + n));
            }
            dot.push_str("\n    }\n");
        }
        dot.push_str("}\n");
        dot
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use crate::action_graph::{ActionGraph, ActionGraphParams};
    use crate::knowledge::Knowledge;
    use crate::scenario::parse_scenario;

    #[test]
    fn dot_has_every_node_edge_and_layer_once() {
        // The corridor of the action-graph tests: a chair in the only gap, an arm to move it.
        let text = r#"{ "name": "gap", "map": { "min": [0, 0], "max": [5, 3] },
  "walls": [ { "from": [2.5, 0], "to": [2.5, 1.1] }, { "from": [2.5, 1.9], "to": [2.5, 3] } ],
  "objects": [ { "id": "chair1", "label": "chair", "pose": [2.5, 1.5, 0], "shape": { "rect": [0.45, 0.45] } } ],
  "robot": { "footprint": { "circle": 0.2 }, "subsystems": ["mobile_base", "manipulator"], "pose": [0.6, 1.5, 0] },
  "task": { "goal": [4.4, 1.5] } }"#;
        let world = parse_scenario(text, Path::new("gap.json")).unwrap();
        let knowledge = Knowledge::astron();
        let graph = ActionGraph::build(&world, &knowledge, &ActionGraphParams::default()).unwrap();
        assert_eq!(graph.layers.len(), 2);
        let dot = graph.to_dot(&world, &knowledge);
        assert!(dot.starts_with("digraph {\n") && dot.ends_with("}\n"), "{dot}");
        assert_eq!(dot.matches('{').count(), dot.matches('}').count());
        let node_lines = dot
            .lines()
            .filter(|l| l.trim_start().split(' ').nth(1) == Some("[") && !l.contains("->"))
            .count();
        assert_eq!(node_lines, graph.node_count());
        assert_eq!(dot.matches(" -> ").count(), graph.edge_count());
        assert_eq!(dot.matches("subgraph cluster_").count(), graph.layers.len());
        assert!(dot.contains("label = \"layer 1: chair1 removed\""), "{dot}");
        assert_eq!(
            dot.matches("label = \"manipulation chair1\" style = bold")
                .count(),
            graph.action_edges.len()
        );
        // Every node is in exactly one cluster.
        let clustered: usize = dot
            .split("subgraph cluster_")
            .skip(1)
            .map(|cluster| cluster.lines().nth(2).unwrap().split_whitespace().count())
            .sum();
        assert_eq!(clustered, graph.node_count());
    }
}
