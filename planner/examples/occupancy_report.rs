#![allow(missing_docs)]
//! Prints the occupancy-grid figures of BENCHMARKS.md that criterion does not: movement-graph
//! sizes on the two real maps with the speckle rule, with every component a Voronoi site, and
//! with the rule but without speckle tangent nodes, plus the best plan's cost for each.
//!
//! Run: `cargo run --release -p planner --example occupancy_report`.
//!
//! Times are medians of 21 single runs (`Instant`), to set beside the sizes; the timings in
//! BENCHMARKS.md come from criterion (`cargo bench -p planner --bench occupancy`).

use std::path::Path;
use std::time::Instant;

use planner::action_graph::ActionGraphParams;
use planner::knowledge::Knowledge;
use planner::methods::{self, Method};
use planner::movement::{speckle_max_cells, MovementGraph, MovementParams};
use planner::scenario::load_scenario;

fn median_ms(mut run: impl FnMut()) -> f64 {
    let mut times: Vec<f64> = (0..21)
        .map(|_| {
            let start = Instant::now();
            run();
            start.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let knowledge = Knowledge::astron();
    let variants = [
        ("speckle rule (default)", MovementParams::default()),
        (
            "every component a site",
            MovementParams {
                speckle_max_area: 0.0,
                ..MovementParams::default()
            },
        ),
        (
            "speckle rule, no tangent nodes",
            MovementParams {
                tangent_margin: None,
                ..MovementParams::default()
            },
        ),
    ];
    println!("| scenario | variant | components | speckle | boundary samples | nodes | edges | movement graph ms | best cost m |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for name in ["grid-depot", "grid-tb3-sandbox"] {
        let world = load_scenario(&root.join(format!("fixtures/scenarios/{name}.json"))).unwrap();
        let grid = world.grid.clone().unwrap();
        let collision = world.collision_world(&world.initial_state());
        let radius = world.robot.radius();
        for (label, movement) in &variants {
            let cells = speckle_max_cells(&grid, movement);
            let graph = MovementGraph::build(&collision, radius, movement).unwrap();
            let ms = median_ms(|| {
                MovementGraph::build(&collision, radius, movement).unwrap();
            });
            let params = ActionGraphParams {
                movement: *movement,
                ..ActionGraphParams::default()
            };
            let cost = methods::build(&world, &knowledge, Method::ActionGraph, &params)
                .unwrap()
                .plan(&knowledge)
                .best_plan()
                .map(|p| p.cost);
            println!(
                "| {name} | {label} | {} | {} | {} | {} | {} | {ms:.2} | {} |",
                grid.components().len(),
                grid.speckle(cells).count(),
                grid.boundary_points(cells, radius + movement.passage_clearance)
                    .len(),
                graph.nodes.len(),
                graph.edges.len(),
                cost.map_or("unreachable".to_owned(), |c| format!("{c:.2}"))
            );
        }
    }
}
