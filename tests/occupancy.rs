//! Occupancy-grid maps end to end: the two real nav2 maps of `fixtures/maps/` (depot and
//! tb3_sandbox) planned through the public planner API.
//!
//! Module map:
//! - `crossing`: `grid-depot.json` and `grid-tb3-sandbox.json` plan across their maps; costs
//!   lie between the straight line and a bounded detour; every driven segment keeps the robot
//!   disc clear of occupied and unknown cells.
//! - `demo`: `grid-depot-demo.json`, the depot with people and chairs on top: an executable plan
//!   clear of the grid and of the objects.
//! - `speckle`: the depot's movement graph with and without the speckle rule: speckle is no
//!   diagram site with it, yet stays an obstacle; every node and edge clear either way.
//! - `sites`: the depot's Voronoi sites for the robot's disc: the grey band outside the walls
//!   is left out, and every point where the disc fits keeps its nearest site.

use std::path::{Path, PathBuf};

use planner::action_graph::ActionGraphParams;
use planner::executability::check_plan;
use planner::knowledge::Knowledge;
use planner::methods::{self, Method};
use planner::movement::{MovementGraph, MovementParams};
use planner::plan::{PlanStep, PlanningResult};
use planner::scenario::load_scenario;
use planner::world::World;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures/scenarios")
        .join(format!("{name}.json"))
}

fn plan(name: &str) -> (World, Knowledge, PlanningResult) {
    let world = load_scenario(&fixture(name)).unwrap();
    let knowledge = Knowledge::astron();
    let graph = methods::build(
        &world,
        &knowledge,
        Method::ActionGraph,
        &ActionGraphParams::default(),
    )
    .unwrap();
    let result = graph.plan(&knowledge);
    (world, knowledge, result)
}

/// Every movement of the best plan, as its polyline.
fn driven(result: &PlanningResult) -> Vec<Vec<planner::geometry::Point>> {
    result
        .best_plan()
        .expect("a strategy reaches the goal")
        .steps
        .iter()
        .filter_map(|step| match step {
            PlanStep::Movement { path, .. } => Some(path.clone()),
            PlanStep::Action { .. } => None,
        })
        .collect()
}

/// The best plan's cost, its start and end, and that every segment keeps the robot disc off
/// the grid's blocked cells (and, through the collision world, off every object).
fn check_crossing(name: &str, longest_detour: f64) -> f64 {
    let (world, knowledge, result) = plan(name);
    let grid = world.grid.clone().expect("a grid scenario");
    let goal = world.task.goal.unwrap();
    let start = world.robot.pose.position;
    let plan = result.best_plan().expect("a strategy reaches the goal");
    let straight = (goal - start).norm();
    assert!(
        plan.cost >= straight - 1e-9 && plan.cost <= longest_detour * straight,
        "{name}: cost {} against a straight line of {straight}",
        plan.cost
    );
    let paths = driven(&result);
    assert_eq!(paths.first().unwrap().first(), Some(&start));
    assert_eq!(paths.last().unwrap().last(), Some(&goal));
    let radius = world.robot.radius();
    let collision = world.collision_world(&world.initial_state());
    for path in &paths {
        for pair in path.windows(2) {
            assert!(
                grid.segment_free(&pair[0], &pair[1], radius),
                "{name}: {:?} → {:?} touches a blocked cell",
                pair[0],
                pair[1]
            );
            assert!(collision.segment_free(&pair[0], &pair[1], radius));
        }
    }
    assert!(check_plan(&world, &knowledge, plan).is_ok(), "{name}: executable");
    plan.cost
}

mod crossing {
    use super::*;

    #[test]
    fn depot_plan_crosses_the_map_clear_of_occupied_cells() {
        let (world, _, _) = plan("grid-depot");
        let grid = world.grid.as_ref().unwrap();
        assert_eq!((grid.width(), grid.height()), (604, 307));
        let (start, goal) = (world.robot.pose.position, world.task.goal.unwrap());
        assert!(goal.x - start.x > 25.0, "from one end of the depot to the other");
        // Racks stand between start and goal: the straight line is blocked.
        assert!(!grid.segment_free(&start, &goal, world.robot.radius()));
        check_crossing("grid-depot", 1.2);
    }

    #[test]
    fn tb3_sandbox_plan_crosses_the_mapped_area_between_the_pillars() {
        let (world, _, _) = plan("grid-tb3-sandbox");
        let grid = world.grid.as_ref().unwrap();
        // The mapped area is a small island in unknown space: unknown cells block.
        let unknown = grid
            .cells()
            .iter()
            .filter(|&&v| v == planner::occupancy::UNKNOWN)
            .count();
        assert!(unknown > grid.cells().len() / 2, "{unknown} unknown cells");
        assert!(grid.blocked_at(&planner::geometry::Point::new(-8.0, -8.0)));
        check_crossing("grid-tb3-sandbox", 1.3);
    }
}

mod demo {
    use super::*;

    #[test]
    fn depot_with_people_and_chairs_plans_clear_of_grid_and_objects() {
        let (world, _, result) = plan("grid-depot-demo");
        assert!(world.objects.iter().any(|o| o.label == "person"));
        assert!(world.objects.iter().any(|o| o.label == "chair"));
        assert!(result.strategies.len() >= 2, "asking a person is a strategy");
        check_crossing("grid-depot-demo", 1.3);
    }
}

mod speckle {
    use super::*;

    #[test]
    fn speckle_is_no_diagram_site_yet_every_graph_stays_clear() {
        let world = load_scenario(&fixture("grid-depot")).unwrap();
        let grid = world.grid.clone().unwrap();
        let collision = world.collision_world(&world.initial_state());
        let radius = world.robot.radius();
        let defaults = MovementParams::default();
        let every_site = MovementParams {
            speckle_max_area: 0.0,
            ..defaults
        };
        // The depot's SLAM noise: components of 1–12 cells, none of them a site by default.
        let cells = planner::movement::speckle_max_cells(&grid, &defaults);
        assert_eq!(cells, 12);
        let speckle: Vec<_> = grid.speckle(cells).collect();
        assert!(speckle.len() > 100, "{} speckle components", speckle.len());
        assert!(grid.boundary_points(cells, 0.0).len() < grid.boundary_points(0, 0.0).len());
        let with = MovementGraph::build(&collision, radius, &defaults).unwrap();
        let without = MovementGraph::build(&collision, radius, &every_site).unwrap();
        // Node counts are BENCHMARKS.md's ("Occupancy grids"): chain merging absorbs most of the
        // diagram round a speckle; the rule's extra nodes are the tangent nodes round each.
        assert!(!with.nodes.is_empty() && !without.nodes.is_empty());
        // Speckle stays an obstacle: no node stands on one.
        for component in &speckle {
            let centre = grid.cell_centre(component.min.0, component.min.1);
            assert!(with.nodes.iter().all(|n| (n - centre).norm() >= radius));
        }
        for graph in [&with, &without] {
            for node in &graph.nodes {
                assert!(collision.point_free(node, radius));
            }
            for edge in &graph.edges {
                assert!(collision.segment_free(&graph.nodes[edge.from], &graph.nodes[edge.to], radius));
            }
        }
    }
}

mod sites {
    use super::*;

    #[test]
    fn depot_sites_beyond_the_walls_are_left_out_and_every_nearest_site_is_kept() {
        let world = load_scenario(&fixture("grid-depot")).unwrap();
        let grid = world.grid.clone().unwrap();
        let params = MovementParams::default();
        let cells = planner::movement::speckle_max_cells(&grid, &params);
        // The disc the movement graph is built for.
        let disc = world.robot.radius() + params.passage_clearance;
        let all = grid.boundary_points(cells, 0.0);
        let kept = grid.boundary_points(cells, disc);
        // BENCHMARKS.md ("Occupancy grids"): 6 947 sites, of which the band outside the walls
        // and the walls' outer side are about half.
        assert!(
            kept.len() * 10 < all.len() * 6,
            "{} of {} sites kept",
            kept.len(),
            all.len()
        );
        let (min, max) = grid.bounds();
        let beyond_edge = |sites: &[planner::geometry::Point]| {
            sites
                .iter()
                .filter(|p| !(p.x > min.x && p.y > min.y && p.x < max.x && p.y < max.y))
                .count()
        };
        // The grey band reaches the grid's edge all round; the disc fits in it nowhere, and
        // only where it widens (its corners, a bay at the top) are cells beyond the edge kept.
        let (beyond_all, beyond_kept) = (beyond_edge(&all), beyond_edge(&kept));
        assert!(
            beyond_all > 1_500 && beyond_kept * 10 < beyond_all,
            "{beyond_kept} of {beyond_all} cells beyond the edge kept"
        );
        let kept: std::collections::HashSet<(u64, u64)> =
            kept.iter().map(|p| (p.x.to_bits(), p.y.to_bits())).collect();
        // A lattice of points 0.17 m apart, off the cell lattice.
        let mut checked = 0;
        let step = 0.17;
        let mut y = min.y + 0.013;
        while y < max.y {
            let mut x = min.x + 0.029;
            while x < max.x {
                let point = planner::geometry::Point::new(x, y);
                x += step;
                if grid.clearance(&point) < disc {
                    continue;
                }
                checked += 1;
                let nearest = all
                    .iter()
                    .min_by(|a, b| {
                        (*a - point)
                            .norm_squared()
                            .total_cmp(&(*b - point).norm_squared())
                    })
                    .unwrap();
                assert!(
                    kept.contains(&(nearest.x.to_bits(), nearest.y.to_bits())),
                    "the nearest site {nearest:?} of {point:?} was left out"
                );
            }
            y += step;
        }
        assert!(checked > 5_000, "{checked} points where the disc fits");
    }
}
