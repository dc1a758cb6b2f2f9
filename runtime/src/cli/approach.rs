//! `astron approach SCENARIO [--knowledge K] [--json] [--svg OUT]`: the multimodal potential field of a
//! scenario's approach task, offline (every person recognised with the task's assumed
//! reliability): destination, path, cost and the expected reliability per person at the
//! destination; optionally an SVG heat map of the field.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Context as _;
use planner::mpf::approach::{offline_people, ApproachError, ApproachParams, ApproachPlan, ApproachPlanner};
use planner::mpf::astar::PathSearchError;
use planner::mpf::sensing::SensingModel;
use planner::world::World;
use serde::Serialize;

use super::Outcome;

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
    let knowledge = super::resolve_knowledge(&world, args.knowledge.as_deref())?;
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
        let svg = runtime::draw::field::render(&world, &planner, &people, &plan, approach.voice_importance);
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
