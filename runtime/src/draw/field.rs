//! `astron approach --svg`: the multimodal potential field as a heat map (blue attracts, red
//! repels, dark: no room for the robot), the obstacles, the people with their facing
//! direction, the robot, the path and the destination.

use std::fmt::Write as _;

use planner::geometry::Point;
use planner::mpf::approach::{ApproachPlan, ApproachPlanner};
use planner::mpf::field::PersonEstimate;
use planner::world::World;

use super::{escape, scale_bar, shape_element, Canvas, MARGIN};

/// Pixels per metre: a little smaller than a plan drawing's, the field has no legend column.
const SCALE: f64 = 80.0;
/// Colour levels of the heat map.
const LEVELS: usize = 24;

/// The heat map: the field (blue = attractive, red = repulsive, dark = blocked), obstacles,
/// people with their facing direction, the robot, the path and the destination.
pub fn render(
    world: &World,
    planner: &ApproachPlanner,
    people: &[PersonEstimate],
    plan: &ApproachPlan,
    voice_importance: f64,
) -> String {
    let field = planner.field();
    let grid = field.grid();
    let (min, max) = (world.map.min, world.map.max);
    let canvas = Canvas::with_scale(world, SCALE);
    let (x, y) = (|v: f64| canvas.x(v), |v: f64| canvas.y(v));
    let width = canvas.width();
    // Below the map: the colour scale (30 px), then two caption lines.
    let height = canvas.height() + 74.0;
    let mut svg = String::new();
    let _ = writeln!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" viewBox="0 0 {width:.0} {height:.0}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(svg, r##"<rect width="100%" height="100%" fill="#ffffff"/>"##);
    // Cells quantised to colour levels, equal neighbours in a row merged into one rectangle.
    let potential = field.potential();
    let blocked = field.blocked();
    let low = plan.destination_potential.min(-1e-6);
    let level = |cell: usize| -> i32 {
        if blocked[cell] {
            return i32::MAX;
        }
        let value = potential[cell];
        if value < 0.0 {
            -(((value / low).min(1.0) * LEVELS as f64).round() as i32)
        } else {
            (value.min(1.0) * LEVELS as f64).round() as i32
        }
    };
    let colour = |level: i32| -> String {
        if level == i32::MAX {
            return "#4a4a4a".to_owned();
        }
        let t = (level.unsigned_abs() as f64 / LEVELS as f64).min(1.0);
        let (r, g, b) = if level < 0 {
            (255.0 * (1.0 - 0.85 * t), 255.0 * (1.0 - 0.6 * t), 255.0)
        } else {
            (255.0, 255.0 * (1.0 - 0.7 * t), 255.0 * (1.0 - 0.7 * t))
        };
        format!("#{:02x}{:02x}{:02x}", r as u8, g as u8, b as u8)
    };
    let cell_pixels = grid.resolution * SCALE;
    for row in 0..grid.rows {
        let mut column = 0;
        while column < grid.columns {
            let current = level(grid.index(column, row));
            let mut end = column + 1;
            while end < grid.columns && level(grid.index(end, row)) == current {
                end += 1;
            }
            if current != 0 {
                let corner = grid.centre(grid.index(column, row));
                let _ = writeln!(
                    svg,
                    r#"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="{}"/>"#,
                    x(corner.x - 0.5 * grid.resolution),
                    y(corner.y + 0.5 * grid.resolution),
                    (end - column) as f64 * cell_pixels + 0.3,
                    cell_pixels + 0.3,
                    colour(current)
                );
            }
            column = end;
        }
    }
    let _ = writeln!(
        svg,
        r##"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="none" stroke="#000000" stroke-width="2"/>"##,
        x(min.x),
        y(max.y),
        (max.x - min.x) * SCALE,
        (max.y - min.y) * SCALE
    );
    for wall in &world.walls {
        let _ = writeln!(
            svg,
            r##"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="#000000" stroke-width="{:.1}"/>"##,
            x(wall.from.x),
            y(wall.from.y),
            x(wall.to.x),
            y(wall.to.y),
            wall.thickness * SCALE
        );
    }
    let state = world.initial_state();
    for (index, object) in world.objects.iter().enumerate() {
        let (Some(shape), Some(pose)) = (object.shape, world.placed_pose(index, &state)) else {
            continue;
        };
        let style = if object.label == "person" {
            r##"fill="none" stroke="#2a9d8f" stroke-width="2""##
        } else {
            r##"fill="none" stroke="#6b4f2a" stroke-width="1.5""##
        };
        let element = shape_element(&canvas, &shape, pose.position, pose.yaw, style);
        let _ = writeln!(svg, "{element}");
        if object.label == "chair" {
            continue; // a chair's label would sit under its person's
        }
        let _ = writeln!(
            svg,
            r#"<text x="{:.1}" y="{:.1}" font-size="10">{}</text>"#,
            x(pose.position.x) + 4.0,
            y(pose.position.y) - 4.0,
            escape(&object.id)
        );
    }
    for person in people {
        let position = person.pose_map_person.position;
        let tip = position
            + 0.4
                * planner::geometry::Vector::new(
                    person.pose_map_person.yaw.cos(),
                    person.pose_map_person.yaw.sin(),
                );
        let _ = writeln!(
            svg,
            r##"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="#2a9d8f" stroke-width="2.5"/>"##,
            x(position.x),
            y(position.y),
            x(tip.x),
            y(tip.y)
        );
    }
    let points: Vec<String> = planner
        .path()
        .iter()
        .map(|p| format!("{:.1},{:.1}", x(p.x), y(p.y)))
        .collect();
    let _ = writeln!(
        svg,
        r##"<polyline points="{}" fill="none" stroke="#111111" stroke-width="2.5" stroke-dasharray="6 3"/>"##,
        points.join(" ")
    );
    let robot: Point = world.robot.pose.position;
    let _ = writeln!(
        svg,
        r##"<circle cx="{:.1}" cy="{:.1}" r="{:.1}" fill="#ffd166" stroke="#111111"/>"##,
        x(robot.x),
        y(robot.y),
        world.robot.radius() * SCALE
    );
    let d = plan.destination;
    let _ = writeln!(
        svg,
        r##"<circle cx="{:.1}" cy="{:.1}" r="{:.1}" fill="none" stroke="#d62828" stroke-width="3"/>"##,
        x(d.x),
        y(d.y),
        world.robot.radius() * SCALE
    );
    svg.push_str(&scale_bar(&canvas, canvas.height()));
    // The colour scale: every level, from the strongest attraction (the destination's
    // potential) through 0 to a potential of 1 and more.
    let (left, top, bar_width) = (MARGIN, canvas.height() + 4.0, (width - 2.0 * MARGIN).min(360.0));
    let step = bar_width / (2 * LEVELS + 1) as f64;
    let _ = writeln!(svg, r#"<g class="colour-scale">"#);
    for (slot, level) in (-(LEVELS as i32)..=LEVELS as i32).enumerate() {
        let _ = writeln!(
            svg,
            r#"<rect x="{:.1}" y="{top:.1}" width="{:.1}" height="10" fill="{}"/>"#,
            left + slot as f64 * step,
            step + 0.3,
            colour(level)
        );
    }
    for (at, text) in [
        (0.0, format!("{low:.2}")),
        (0.5, "0".to_string()),
        (1.0, "≥ 1".to_string()),
    ] {
        let _ = writeln!(
            svg,
            r#"<text x="{:.1}" y="{:.1}" font-size="11" text-anchor="middle">{text}</text>"#,
            left + at * bar_width,
            top + 22.0
        );
    }
    let _ = writeln!(
        svg,
        r#"<text x="{:.1}" y="{:.1}" font-size="11">potential</text></g>"#,
        left + bar_width + 8.0,
        top + 9.0
    );
    let _ = writeln!(
        svg,
        r#"<text x="{MARGIN:.1}" y="{:.1}">{} · voice importance {voice_importance} · destination ({:.2}, {:.2}) · cost {:.2}</text>"#,
        height - 26.0,
        escape(&world.name),
        d.x,
        d.y,
        plan.cost
    );
    let _ = writeln!(
        svg,
        r#"<text x="{MARGIN:.1}" y="{:.1}">blue attracts · red repels · grey: no room for the robot · dashed: path</text>"#,
        height - 10.0
    );
    svg.push_str("</svg>\n");
    svg
}
