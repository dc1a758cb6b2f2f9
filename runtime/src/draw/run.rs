//! `astron demo`'s `run.svg`: the map, the objects at the start, the executed trajectory and
//! the executed steps.

use std::fmt::Write as _;

use planner::geometry::{Point, Shape};
use planner::world::World;

use super::{escape, object_fill, occupancy, shape_element, walls, Canvas};

/// The map, the objects at the start, the executed trajectory and the executed steps.
pub fn render(world: &World, trajectory: &[[f64; 2]], execution_json: &str) -> String {
    let canvas = Canvas::of(world);
    let (width, height) = (canvas.width(), canvas.height());
    let mut svg = String::new();
    let _ = writeln!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{:.0}" viewBox="0 0 {width:.0} {:.0}" font-family="sans-serif" font-size="14">"#,
        height + 24.0,
        height + 24.0
    );
    let _ = writeln!(svg, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let map = Shape::Rect {
        length: world.map.max.x - world.map.min.x,
        width: world.map.max.y - world.map.min.y,
    };
    let centre = Point::new(
        0.5 * (world.map.min.x + world.map.max.x),
        0.5 * (world.map.min.y + world.map.max.y),
    );
    let _ = writeln!(
        svg,
        "{}",
        shape_element(
            &canvas,
            &map,
            centre,
            0.0,
            r##"fill="#fafafa" stroke="#222" stroke-width="3""##
        )
    );
    svg.push_str(&occupancy(&canvas, world));
    svg.push_str(&walls(&canvas, world, r##"fill="#555""##));
    for (index, object) in world.objects.iter().enumerate() {
        if let Some(object_shape) = &object.shape {
            let style = format!(r##"fill="{}" stroke="#444""##, object_fill(world, index));
            let _ = writeln!(
                svg,
                "{}",
                shape_element(
                    &canvas,
                    object_shape,
                    object.pose.position,
                    object.pose.yaw,
                    &style
                )
            );
        }
    }
    if let Some(goal) = world.task.goal {
        let _ = writeln!(
            svg,
            r##"<circle cx="{:.1}" cy="{:.1}" r="8" fill="none" stroke="#1a9850" stroke-width="3"/>"##,
            canvas.x(goal.x),
            canvas.y(goal.y)
        );
    }
    let points: Vec<Point> = trajectory.iter().map(|p| Point::new(p[0], p[1])).collect();
    let _ = writeln!(
        svg,
        r##"<polyline points="{}" fill="none" stroke="#d73027" stroke-width="3"/>"##,
        canvas.polyline(&points)
    );
    let steps: Vec<String> = serde_json::from_str::<serde_json::Value>(execution_json)
        .ok()
        .and_then(|report| report.get("steps").cloned())
        .and_then(|steps| steps.as_array().cloned())
        .unwrap_or_default()
        .iter()
        .filter_map(|step| {
            let label = step.get("label")?.as_str()?;
            let outcome = step.get("outcome")?.as_str()?;
            let target = step.get("target").and_then(|t| t.as_str()).unwrap_or("");
            Some(format!("{label} {target} {outcome}").trim().replace("  ", " "))
        })
        .collect();
    let _ = writeln!(
        svg,
        r#"<text x="6" y="{:.0}">{} · executed: {}</text>"#,
        height + 18.0,
        escape(&world.name),
        escape(&steps.join(" → "))
    );
    svg.push_str("</svg>\n");
    svg
}
