//! `astron plan --svg`: the map, the movement graph, the action positions, the edges each
//! posterior layer adds, every strategy's path and the chosen plan, with a legend.

use std::fmt::Write as _;

use planner::action_graph::{ActionGraph, NodeKind};
use planner::knowledge::Knowledge;
use planner::plan::{PlanStep, PlanningResult};
use planner::world::World;

use super::{
    escape, line_element, object_fill, occupancy, scale_bar, shape_element, shorten_label, walls, Canvas,
    MARGIN, SCALE,
};

/// Width of the legend column, pixels.
const LEGEND_WIDTH: f64 = 330.0;
/// Colours of strategies, in strategy order.
const PALETTE: [&str; 8] = [
    "#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22",
];

/// Draws the world, the graph's layers, every reachable strategy and the best plan.
pub fn render(
    world: &World,
    graph: &ActionGraph,
    result: &PlanningResult,
    knowledge: &Knowledge,
    title: &str,
) -> String {
    let canvas = Canvas::of(world);
    // Tall enough for the legend too: a WDAG scene can have dozens of strategies.
    let legend_height = 2.0 * MARGIN + 120.0 + 17.0 * result.strategies.len() as f64;
    let (width, height) = (canvas.width() + LEGEND_WIDTH, canvas.height().max(legend_height));
    let mut svg = String::new();
    let _ = writeln!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" viewBox="0 0 {width:.0} {height:.0}" font-family="sans-serif" font-size="11">"#
    );
    let _ = writeln!(svg, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        svg,
        r##"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="#fafafa" stroke="#222" stroke-width="3"/>"##,
        canvas.x(world.map.min.x),
        canvas.y(world.map.max.y),
        (world.map.max.x - world.map.min.x) * SCALE,
        (world.map.max.y - world.map.min.y) * SCALE
    );
    svg.push_str(&occupancy(&canvas, world));
    svg.push_str(&walls(&canvas, world, r##"fill="#333""##));
    for (index, object) in world.objects.iter().enumerate() {
        if let Some(shape) = object.shape {
            let style = format!(
                r##"fill="{}" fill-opacity="0.85" stroke="#444""##,
                object_fill(world, index)
            );
            let _ = writeln!(
                svg,
                "{}",
                shape_element(&canvas, &shape, object.pose.position, object.pose.yaw, &style)
            );
        }
        // Objects without a footprint (a bottle on a table) get a dot and a label below their
        // support's, so the two labels do not overlap.
        let label_offset = if object.shape.is_none() {
            let _ = writeln!(
                svg,
                r##"<circle cx="{:.1}" cy="{:.1}" r="4" fill="{}" stroke="#000"/>"##,
                canvas.x(object.pose.position.x),
                canvas.y(object.pose.position.y),
                object_fill(world, index)
            );
            16.0
        } else {
            4.0
        };
        let _ = writeln!(
            svg,
            r##"<text x="{:.1}" y="{:.1}" text-anchor="middle" fill="#111">{}</text>"##,
            canvas.x(object.pose.position.x),
            canvas.y(object.pose.position.y) + label_offset,
            escape(&object.id)
        );
    }

    // The prior layer's movement graph.
    if let Some(prior) = graph.layers.first() {
        let _ = writeln!(svg, r##"<g stroke="#b8b8b8" stroke-width="0.8">"##);
        for edge in &prior.edges {
            let (a, b) = (prior.nodes[edge.from], prior.nodes[edge.to]);
            let _ = writeln!(svg, "{}", line_element(&canvas, a, b));
        }
        let _ = writeln!(svg, "</g>");
        for (node, kind) in prior.nodes.iter().zip(&prior.kinds) {
            let (radius, fill) = match kind {
                NodeKind::Movement => (1.6, "#9a9a9a"),
                NodeKind::ActionPosition(_) => (3.0, "#6a0dad"),
                _ => continue,
            };
            let _ = writeln!(
                svg,
                r#"<circle cx="{:.1}" cy="{:.1}" r="{radius}" fill="{fill}"/>"#,
                canvas.x(node.x),
                canvas.y(node.y)
            );
        }
    }
    // What each posterior layer adds: the edges of the place its change vacated.
    for (layer_index, layer) in graph.layers.iter().enumerate().skip(1) {
        let colour = PALETTE[layer_index % PALETTE.len()];
        let _ = writeln!(
            svg,
            r#"<g stroke="{colour}" stroke-width="1" stroke-dasharray="3,2" opacity="0.7">"#
        );
        for edge in &layer.edges {
            let touches_vacated = [edge.from, edge.to]
                .iter()
                .any(|&n| matches!(layer.kinds[n], NodeKind::Vacated(_)));
            if touches_vacated {
                let (a, b) = (layer.nodes[edge.from], layer.nodes[edge.to]);
                let _ = writeln!(svg, "{}", line_element(&canvas, a, b));
            }
        }
        let _ = writeln!(svg, "</g>");
    }

    // Every reachable strategy, thin; the best, thick.
    for (index, strategy) in result.strategies.iter().enumerate() {
        let Some(plan) = &strategy.plan else { continue };
        let colour = PALETTE[strategy.layer % PALETTE.len()];
        let is_best = result.best == Some(index);
        let width = if is_best { 4.0 } else { 1.8 };
        let opacity = if is_best { 0.95 } else { 0.6 };
        // Targets are drawn where they stand when the action happens (a bottle placed earlier
        // in the plan is on its new table).
        let mut state = world.initial_state();
        for step in &plan.steps {
            match step {
                PlanStep::Movement { path, .. } => {
                    let _ = writeln!(
                        svg,
                        r#"<polyline points="{}" fill="none" stroke="{colour}" stroke-width="{width}" stroke-opacity="{opacity}" stroke-linejoin="round"/>"#,
                        canvas.polyline(path)
                    );
                }
                PlanStep::Action { instance, at, .. } if is_best => {
                    let target = world
                        .placed_pose(instance.target, &state)
                        .map_or(world.objects[instance.target].pose.position, |p| p.position);
                    state = knowledge.apply(instance, &state).0;
                    let _ = writeln!(
                        svg,
                        r#"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="{colour}" stroke-width="2" stroke-dasharray="2,2"/>"#,
                        canvas.x(at.x),
                        canvas.y(at.y),
                        canvas.x(target.x),
                        canvas.y(target.y)
                    );
                    let _ = writeln!(
                        svg,
                        r##"<rect x="{:.1}" y="{:.1}" width="10" height="10" fill="{colour}" stroke="#000"/><text x="{:.1}" y="{:.1}" font-weight="bold">{}</text>"##,
                        canvas.x(at.x) - 5.0,
                        canvas.y(at.y) - 5.0,
                        canvas.x(at.x) + 8.0,
                        canvas.y(at.y) - 8.0,
                        escape(&knowledge.actions[instance.action].label)
                    );
                }
                PlanStep::Action { .. } => {}
            }
        }
    }

    let start = world.robot.pose.position;
    let _ = writeln!(
        svg,
        r##"<circle cx="{:.1}" cy="{:.1}" r="{:.1}" fill="none" stroke="#008000" stroke-width="2.5"/><text x="{:.1}" y="{:.1}" fill="#008000">start</text>"##,
        canvas.x(start.x),
        canvas.y(start.y),
        world.robot.radius() * SCALE,
        canvas.x(start.x) + 8.0,
        canvas.y(start.y) + 4.0
    );
    if let Some(goal) = world.task.goal {
        let (gx, gy) = (canvas.x(goal.x), canvas.y(goal.y));
        let _ = writeln!(
            svg,
            r##"<path d="M{:.1},{:.1} L{:.1},{:.1} M{:.1},{:.1} L{:.1},{:.1}" stroke="#c00" stroke-width="3"/><text x="{:.1}" y="{:.1}" fill="#c00">goal</text>"##,
            gx - 7.0,
            gy - 7.0,
            gx + 7.0,
            gy + 7.0,
            gx - 7.0,
            gy + 7.0,
            gx + 7.0,
            gy - 7.0,
            gx + 9.0,
            gy + 4.0
        );
    }

    // Legend.
    let left = canvas.width() + 10.0;
    let mut y = MARGIN + 12.0;
    let _ = writeln!(
        svg,
        r#"<text x="{left:.1}" y="{y:.1}" font-size="13" font-weight="bold">{}</text>"#,
        escape(title)
    );
    y += 20.0;
    let _ = writeln!(
        svg,
        r#"<text x="{left:.1}" y="{y:.1}">{} layers · strategies:</text>"#,
        graph.layers.len()
    );
    for (index, strategy) in result.strategies.iter().enumerate() {
        y += 17.0;
        let colour = PALETTE[strategy.layer % PALETTE.len()];
        let name = if strategy.changes.is_empty() {
            "movement only".to_owned()
        } else {
            strategy
                .changes
                .iter()
                .map(|c| c.describe(world))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let cost = strategy
            .cost
            .map_or("unreachable".to_owned(), |c| format!("{c:.2}"));
        let best = if result.best == Some(index) { " (best)" } else { "" };
        let _ = writeln!(
            svg,
            r#"<rect x="{left:.1}" y="{:.1}" width="14" height="5" fill="{colour}"/><text x="{:.1}" y="{y:.1}">{}: {cost}{best}</text>"#,
            y - 6.0,
            left + 20.0,
            escape(&shorten_label(&name))
        );
    }
    y += 24.0;
    let _ = writeln!(
        svg,
        r##"<text x="{left:.1}" y="{y:.1}" fill="#666">grey: movement graph · purple dots: action positions</text>"##
    );
    y += 15.0;
    let _ = writeln!(
        svg,
        r##"<text x="{left:.1}" y="{y:.1}" fill="#666">dashed: edges of a vacated place (posterior layer)</text>"##
    );
    svg.push_str(&scale_bar(&canvas, canvas.height()));
    let _ = writeln!(svg, "</svg>");
    svg
}
