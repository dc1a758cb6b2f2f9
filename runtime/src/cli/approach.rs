//! `astron approach SCENARIO [--knowledge K] [--json] [--svg OUT]`: the multimodal potential field of a
//! scenario's approach task, offline (every person recognised with the task's assumed
//! reliability): destination, path, cost and the expected reliability per person at the
//! destination; optionally an SVG heat map of the field.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Context as _;
use planner::geometry::{Point, Shape};
use planner::mpf::approach::{offline_people, ApproachError, ApproachParams, ApproachPlan, ApproachPlanner};
use planner::mpf::astar::PathSearchError;
use planner::mpf::field::PersonEstimate;
use planner::mpf::sensing::SensingModel;
use planner::world::World;
use serde::Serialize;

use crate::Outcome;

/// Arguments of `astron approach`.
#[derive(Debug, clap::Args)]
pub struct ApproachArgs {
    /// Scenario file with an `approach` task (JSON, DESIGN.md §4).
    scenario: PathBuf,
    /// Print the JSON report instead of text.
    #[arg(long)]
    json: bool,
    /// Knowledge: `astron`, `wdag`, or a knowledge file; overrides the scenario's choice. Its
    /// `image_characteristic`, when it has one, replaces the built-in r^I.
    #[arg(long, value_name = "K")]
    knowledge: Option<String>,
    /// Also draw the field as a heat map with the people, the destination and the path.
    #[arg(long, value_name = "OUT")]
    svg: Option<PathBuf>,
}

/// Report values are rounded to 1e-4, as `astron plan --json` does.
fn round(value: f64) -> f64 {
    (value * 1e4).round() / 1e4
}

/// The JSON report (DESIGN.md §5).
#[derive(Debug, Serialize)]
struct ApproachReport {
    destination: [f64; 2],
    path: Vec<[f64; 2]>,
    cost: f64,
    people: Vec<PersonReport>,
}

#[derive(Debug, Serialize)]
struct PersonReport {
    id: String,
    expected_reliability: f64,
}

/// Runs the command.
pub fn run(args: &ApproachArgs) -> anyhow::Result<Outcome> {
    let world = planner::scenario::load_scenario(&args.scenario)?;
    let approach = world.task.approach.as_ref().with_context(|| {
        format!(
            "{}: task.approach: the scenario has no people to approach",
            args.scenario.display()
        )
    })?;
    let state = world.initial_state();
    let knowledge = crate::resolve_knowledge(&world, args.knowledge.as_deref())?;
    let sensing = SensingModel {
        image: knowledge.image_characteristic,
    };
    let mut planner = ApproachPlanner::for_world(&world, &state, ApproachParams::default(), sensing.clone())
        .with_context(|| format!("{}: laying the planning grid", args.scenario.display()))?;
    let people = offline_people(&world, &state);
    let plan = match planner.plan(&people, approach.voice_importance, world.robot.pose.position) {
        Ok(plan) => plan,
        Err(ApproachError::Path(PathSearchError::Unreachable)) => {
            eprintln!(
                "astron: {}: no free path reaches the destination",
                args.scenario.display()
            );
            return Ok(Outcome::Unreachable);
        }
        Err(error) => return Err(error).with_context(|| args.scenario.display().to_string()),
    };
    let report = ApproachReport {
        destination: [round(plan.destination.x), round(plan.destination.y)],
        path: planner.path().iter().map(|p| [round(p.x), round(p.y)]).collect(),
        cost: round(plan.cost),
        people: approach
            .people
            .iter()
            .zip(&people)
            .map(|(&index, person)| PersonReport {
                id: world.objects[index].id.clone(),
                expected_reliability: round(sensing.expected_reliability(
                    &person.pose_map_person,
                    &plan.destination,
                    approach.voice_importance,
                )),
            })
            .collect(),
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", to_text(&world, approach.voice_importance, &plan, &report));
    }
    if let Some(out) = &args.svg {
        let svg = render(&world, &planner, &people, &plan, approach.voice_importance);
        if let Some(parent) = out.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(parent).with_context(|| format!("creating {}", parent.display()))?;
        }
        std::fs::write(out, svg).with_context(|| format!("writing {}", out.display()))?;
    }
    Ok(Outcome::Reached)
}

fn to_text(world: &World, voice_importance: f64, plan: &ApproachPlan, report: &ApproachReport) -> String {
    let mut text = String::new();
    let _ = writeln!(
        text,
        "scenario {}: approach, voice importance {voice_importance}",
        world.name
    );
    let _ = writeln!(
        text,
        "destination ({:.2}, {:.2}), field {:.3}",
        plan.destination.x, plan.destination.y, plan.destination_potential
    );
    let _ = writeln!(
        text,
        "path: {} points, cost {:.3}, {} cells expanded",
        report.path.len(),
        plan.cost,
        plan.expanded
    );
    for person in &report.people {
        let _ = writeln!(
            text,
            "  {}: expected reliability {:.2}",
            person.id, person.expected_reliability
        );
    }
    text
}

/// Pixels per metre.
const SCALE: f64 = 80.0;
/// Margin around the map, pixels.
const MARGIN: f64 = 20.0;
/// Colour levels of the heat map.
const LEVELS: usize = 24;

/// The heat map: the field (blue = attractive, red = repulsive, dark = blocked), obstacles,
/// people with their facing direction, the robot, the path and the destination.
fn render(
    world: &World,
    planner: &ApproachPlanner,
    people: &[PersonEstimate],
    plan: &ApproachPlan,
    voice_importance: f64,
) -> String {
    let field = planner.field();
    let grid = field.grid();
    let (min, max) = (world.map.min, world.map.max);
    let x = |v: f64| MARGIN + (v - min.x) * SCALE;
    let y = |v: f64| MARGIN + (max.y - v) * SCALE;
    let width = 2.0 * MARGIN + (max.x - min.x) * SCALE;
    let height = 2.0 * MARGIN + (max.y - min.y) * SCALE + 44.0;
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
        let element = match shape {
            Shape::Circle { radius } => format!(
                r#"<circle cx="{:.1}" cy="{:.1}" r="{:.1}" {style}/>"#,
                x(pose.position.x),
                y(pose.position.y),
                radius * SCALE
            ),
            Shape::Rect { length, width } => format!(
                r#"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" transform="rotate({:.2} {:.1} {:.1})" {style}/>"#,
                x(pose.position.x) - 0.5 * length * SCALE,
                y(pose.position.y) - 0.5 * width * SCALE,
                length * SCALE,
                width * SCALE,
                -pose.yaw.to_degrees(),
                x(pose.position.x),
                y(pose.position.y)
            ),
        };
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

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}
