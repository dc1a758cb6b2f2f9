//! `astron demo`'s `run.svg`: the map, the objects as the run left them, the executed
//! trajectory, where each step ended, and a caption of the executed steps.
//!
//! The objects are drawn from the world the robot perceived at the end (its semantic map),
//! against the scenario's start: an object that is gone (a person who stepped aside, a chair
//! removed) is drawn dashed and faint where it stood, one that moved is drawn at its new place
//! with a dashed ghost at the old one, one that is held is listed by its holder. Labels are
//! placed so that they do not overlap ([`Labels`]); a scale bar gives the metres.

use std::fmt::Write as _;

use planner::geometry::{Point, Shape};
use planner::world::{Placement, World};

use super::{escape, object_fill, occupancy, scale_bar, shape_element, walls, Canvas, Labels};

/// Font size of the caption and labels, pixels.
const FONT: f64 = 14.0;
/// Height of one caption line, pixels.
const LINE: f64 = 18.0;

/// Where an object ended, against where it started.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Fate {
    /// Where it started (or no end world is known).
    Stayed,
    /// Standing somewhere else now.
    Moved(planner::geometry::Pose),
    /// Gone from the map (removed, or not perceived at the end).
    Removed,
    /// Held by the robot or by the object named.
    Held(Option<usize>),
}

/// The run as a picture: `start` is the scenario, `end` the world perceived when the run
/// ended (`None`: the start is drawn), `trajectory` the robot's positions, `execution_json`
/// the run report (`execution.json`: its steps, with where each ended).
pub fn render(start: &World, end: Option<&World>, trajectory: &[[f64; 2]], execution_json: &str) -> String {
    let canvas = Canvas::of(start);
    let (width, height) = (canvas.width(), canvas.height());
    let steps = executed_steps(execution_json);
    let caption = caption_lines(start, &steps, width);
    let total_height = height + LINE * caption.len() as f64 + 8.0;
    let mut svg = String::new();
    let _ = writeln!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{total_height:.0}" viewBox="0 0 {width:.0} {total_height:.0}" font-family="sans-serif" font-size="{FONT}">"#,
    );
    let _ = writeln!(svg, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let map = Shape::Rect {
        length: start.map.max.x - start.map.min.x,
        width: start.map.max.y - start.map.min.y,
    };
    let centre = Point::new(
        0.5 * (start.map.min.x + start.map.max.x),
        0.5 * (start.map.min.y + start.map.max.y),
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
    svg.push_str(&occupancy(&canvas, start));
    svg.push_str(&walls(&canvas, start, r##"fill="#555""##));

    let mut labels = Labels::default();
    for (index, object) in start.objects.iter().enumerate() {
        let fate = end.map_or(Fate::Stayed, |end| fate_of(start, end, index));
        let id = escape(&object.id);
        let fill = object_fill(start, index);
        let mut label = object.id.clone();
        let mut at = object.pose.position;
        if let Some(shape) = &object.shape {
            let element = |pose: planner::geometry::Pose, style: &str| {
                shape_element(&canvas, shape, pose.position, pose.yaw, style)
            };
            match fate {
                Fate::Stayed => {
                    let style = format!(r##"class="object" data-id="{id}" fill="{fill}" stroke="#444""##);
                    let _ = writeln!(svg, "{}", element(object.pose, &style));
                }
                Fate::Moved(pose) => {
                    let ghost = format!(
                        r##"class="moved-from" data-id="{id}" fill="none" stroke="#888" stroke-dasharray="6 4""##
                    );
                    let _ = writeln!(svg, "{}", element(object.pose, &ghost));
                    let style = format!(r##"class="object" data-id="{id}" fill="{fill}" stroke="#444""##);
                    let _ = writeln!(svg, "{}", element(pose, &style));
                    at = pose.position;
                    label.push_str(" (moved)");
                }
                Fate::Removed => {
                    let style = format!(
                        r##"class="removed" data-id="{id}" fill="{fill}" fill-opacity="0.15" stroke="#888" stroke-dasharray="6 4""##
                    );
                    let _ = writeln!(svg, "{}", element(object.pose, &style));
                    label.push_str(" (removed)");
                }
                Fate::Held(holder) => {
                    let style = format!(
                        r##"class="held" data-id="{id}" fill="none" stroke="#888" stroke-dasharray="2 3""##
                    );
                    let _ = writeln!(svg, "{}", element(object.pose, &style));
                    let by = holder.map_or("the robot", |h| end.map_or("?", |end| &end.objects[h].id));
                    label.push_str(&format!(" (held by {by})"));
                }
            }
        } else if fate == Fate::Removed {
            label.push_str(" (removed)");
        }
        labels.place(&canvas, at, &label, "#333", &mut svg);
    }

    if let Some(goal) = start.task.goal {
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
    for (number, step) in steps.iter().enumerate() {
        let Some([x, y]) = step.position else {
            continue;
        };
        let point = Point::new(x, y);
        let _ = writeln!(
            svg,
            r##"<circle class="step" cx="{:.1}" cy="{:.1}" r="6" fill="#fee08b" stroke="#d73027" stroke-width="2"/>"##,
            canvas.x(point.x),
            canvas.y(point.y)
        );
        if step.label != "movement" {
            labels.place(
                &canvas,
                point,
                &format!("{} {}", number + 1, step.text),
                "#b2182b",
                &mut svg,
            );
        }
    }
    svg.push_str(&scale_bar(&canvas, height));
    for (line, text) in caption.iter().enumerate() {
        let _ = writeln!(
            svg,
            r#"<text class="caption" x="6" y="{:.0}">{}</text>"#,
            height + LINE * (line as f64 + 1.0),
            escape(text)
        );
    }
    svg.push_str("</svg>\n");
    svg
}

/// Where object `index` of `start` ended in `end` (matched by id).
fn fate_of(start: &World, end: &World, index: usize) -> Fate {
    let object = &start.objects[index];
    let Some(at_end) = end.objects.iter().position(|o| o.id == object.id) else {
        return Fate::Removed;
    };
    let state = end.initial_state();
    match state.placements[at_end] {
        Placement::Removed => return Fate::Removed,
        Placement::HeldByRobot => return Fate::Held(None),
        Placement::HeldBy(holder) => return Fate::Held(Some(holder)),
        _ => {}
    }
    let Some(pose) = end.placed_pose(at_end, &state) else {
        return Fate::Removed;
    };
    let moved = (pose.position - object.pose.position).norm() > 0.02
        || controllers::math::wrap_angle(pose.yaw - object.pose.yaw).abs() > 0.05;
    if moved {
        Fate::Moved(pose)
    } else {
        Fate::Stayed
    }
}

/// One executed step of the report.
struct Step {
    label: String,
    /// `label target outcome`.
    text: String,
    position: Option<[f64; 2]>,
}

fn executed_steps(execution_json: &str) -> Vec<Step> {
    serde_json::from_str::<serde_json::Value>(execution_json)
        .ok()
        .and_then(|report| report.get("steps").cloned())
        .and_then(|steps| steps.as_array().cloned())
        .unwrap_or_default()
        .iter()
        .filter_map(|step| {
            let label = step.get("label")?.as_str()?;
            let outcome = step.get("outcome")?.as_str()?;
            let target = step.get("target").and_then(|t| t.as_str()).unwrap_or("");
            let position = step.get("position").and_then(|p| {
                let p = p.as_array()?;
                Some([p.first()?.as_f64()?, p.get(1)?.as_f64()?])
            });
            Some(Step {
                label: label.to_string(),
                text: format!("{label} {target} {outcome}").trim().replace("  ", " "),
                position,
            })
        })
        .collect()
}

/// The caption, `name · executed: step → step …`, broken into lines that fit `width` pixels
/// (a character of the sans-serif font at [`FONT`] is at most about 0.6 of it wide).
fn caption_lines(world: &World, steps: &[Step], width: f64) -> Vec<String> {
    let most = (((width - 12.0) / (0.6 * FONT)) as usize).max(20);
    let mut words: Vec<String> = vec![format!("{} · executed:", world.name)];
    for (index, step) in steps.iter().enumerate() {
        let arrow = if index + 1 < steps.len() { " →" } else { "" };
        words.push(format!("{}{arrow}", step.text));
    }
    if steps.is_empty() {
        words.push("nothing".to_string());
    }
    let mut lines: Vec<String> = Vec::new();
    for word in words {
        match lines.last_mut() {
            Some(line) if line.chars().count() + 1 + word.chars().count() <= most => {
                line.push(' ');
                line.push_str(&word);
            }
            _ => lines.push(word),
        }
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;
    use perception_bridge::convert::{objects_frame, world_with_objects};

    fn cafe() -> World {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../fixtures/scenarios/astron-exp2.json"
        );
        planner::scenario::load_scenario(std::path::Path::new(path)).unwrap()
    }

    /// The element of `class` for object `id`, if drawn.
    fn element<'a>(svg: &'a str, class: &str, id: &str) -> Option<&'a str> {
        let needle = format!(r#"class="{class}" data-id="{id}""#);
        svg.lines().find(|line| line.contains(&needle))
    }

    #[test]
    fn a_removed_object_is_not_drawn_where_it_stood_except_as_a_dashed_ghost() {
        let start = cafe();
        let chair = start.objects.iter().position(|o| o.label == "chair").unwrap();
        let id = start.objects[chair].id.clone();
        let mut state = start.initial_state();
        state.placements[chair] = Placement::Removed;
        let frame = objects_frame(&start, &state, perception_bridge::wire::Header::default(), 0).unwrap();
        let end = world_with_objects(&start, &frame.objects[..frame.count as usize]).unwrap();

        let svg = render(&start, Some(&end), &[[0.0, 0.0]], "{}");
        assert!(
            element(&svg, "object", &id).is_none(),
            "the removed {id} is drawn solid"
        );
        let ghost = element(&svg, "removed", &id).expect("a ghost where it stood");
        assert!(ghost.contains("stroke-dasharray"));
        assert!(svg.contains(&format!("{id} (removed)")));
        // Drawn as it started without an end world.
        let before = render(&start, None, &[[0.0, 0.0]], "{}");
        assert!(element(&before, "object", &id).is_some());
    }

    #[test]
    fn a_moved_object_is_drawn_at_its_new_place_with_a_ghost_at_the_old() {
        let start = cafe();
        let chair = start.objects.iter().position(|o| o.label == "chair").unwrap();
        let id = start.objects[chair].id.clone();
        let mut end = start.clone();
        end.objects[chair].pose.position.x += 0.5;
        let svg = render(&start, Some(&end), &[], "{}");
        assert!(element(&svg, "moved-from", &id).is_some());
        // The same shape, drawn in two places.
        fn geometry(line: &str) -> &str {
            &line[..line.find(" class=").unwrap()]
        }
        let solid = element(&svg, "object", &id).unwrap();
        let ghost = element(&svg, "moved-from", &id).unwrap();
        assert_ne!(geometry(solid), geometry(ghost));
        assert!(svg.contains(&format!("{id} (moved)")));
    }

    #[test]
    fn the_caption_wraps_to_the_drawing_and_steps_are_marked_where_they_ended() {
        let start = cafe();
        let steps: Vec<String> = (0..12)
            .map(|i| format!(r#"{{"label": "speech2", "target": "person{i}", "outcome": "succeeded", "position": [1.0, 2.0]}}"#))
            .collect();
        let report = format!(r#"{{"steps": [{}]}}"#, steps.join(","));
        let svg = render(&start, None, &[], &report);
        let width = Canvas::of(&start).width();
        let captions: Vec<&str> = svg.lines().filter(|l| l.contains(r#"class="caption""#)).collect();
        assert!(
            captions.len() > 1,
            "twelve steps do not fit one line of {width:.0} px"
        );
        for line in &captions {
            let text = &line[line.find('>').unwrap() + 1..line.rfind("</text>").unwrap()];
            assert!(text.chars().count() as f64 * 0.6 * FONT <= width, "{text}");
        }
        assert_eq!(svg.matches(r#"class="step""#).count(), 12);
        assert!(svg.contains(r#"class="scale-bar""#));
    }
}
