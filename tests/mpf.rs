//! Workspace-level tests of the multimodal potential field on the bundled fixtures.
//!
//! Module map:
//! - `table_4_2`: scenarios 1.1–3.2 (`fixtures/scenarios/mpf-{1,2,3}.{1,2}.json`): one, two and
//!   three people seated at a table; taking orders (w_S 0.9) puts the destination as close to
//!   all of them as the obstacles allow, serving drinks (w_S 0.1) in front of them at about
//!   1.1 m; each destination gives the higher expected reliability for its own task.
//! - `time_series`: scenarios 4.1 and 4.2 (`mpf-4.1.json`, `mpf-4.2.json`) run at 10 Hz through
//!   the person tracker with synthetic body-joint observations at 5 Hz: a person sits down (the
//!   destination moves to include them) or leaves (their track decays by eq. 4.2, is dropped,
//!   and the destination moves away).
//! - `path_search`: the grid A* returns the cost of an independent Dijkstra on random grids
//!   (property test), with either heuristic (octile distance, goal-ring bound).
//! - `table_4_6`: §4.8.2 (`mpf-4.6.json`): handing bottles to two seated people, one bottle held
//!   and one on the counter, planned by the WDAG with the handover's positions chosen three ways
//!   (four circle points, the action-model field's single minimum, its local minima below
//!   −0.8); the expected reliability at the chosen handover positions and the plan costs follow
//!   Table 4.6's order.
//!
//! The tests check the dissertation's *pattern* (where the destination is relative to the
//! people and obstacles), not its digits: the fixtures' coordinates are our own.

use std::path::{Path, PathBuf};

use planner::geometry::{Point, Pose};
use planner::mpf::approach::{offline_people, ApproachParams, ApproachPlan, ApproachPlanner};
use planner::mpf::field::{signed_distance, PersonEstimate};
use planner::mpf::sensing::{angle_from_front, SensingModel};
use planner::scenario::load_scenario;
use planner::world::World;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures/scenarios")
        .join(format!("{name}.json"))
}

/// Distance from `point` to the nearest obstacle footprint (walls, objects, border), robot
/// radius subtracted: how much room is left between the robot disc and the nearest obstacle.
fn clearance(world: &World, point: &Point) -> f64 {
    let state = world.initial_state();
    let border = (point.x - world.map.min.x)
        .min(world.map.max.x - point.x)
        .min(point.y - world.map.min.y)
        .min(world.map.max.y - point.y);
    world
        .obstacles(&state, |_| false)
        .iter()
        .map(|o| signed_distance(&o.shape, &o.pose, point))
        .fold(border, f64::min)
        - world.robot.radius()
}

struct Planned {
    world: World,
    planner: ApproachPlanner,
    people: Vec<PersonEstimate>,
    plan: ApproachPlan,
}

fn plan(name: &str) -> Planned {
    let world = load_scenario(&fixture(name)).unwrap();
    let state = world.initial_state();
    let mut planner =
        ApproachPlanner::for_world(&world, &state, ApproachParams::default(), SensingModel::default())
            .unwrap();
    let people = offline_people(&world, &state);
    let voice_importance = world.task.approach.as_ref().unwrap().voice_importance;
    let plan = planner
        .plan(&people, voice_importance, world.robot.pose.position)
        .unwrap();
    Planned {
        world,
        planner,
        people,
        plan,
    }
}

fn mean_expected_reliability(people: &[PersonEstimate], point: &Point, voice_importance: f64) -> f64 {
    let sensing = SensingModel::default();
    people
        .iter()
        .map(|p| sensing.expected_reliability(&p.pose_map_person, point, voice_importance))
        .sum::<f64>()
        / people.len() as f64
}

mod table_4_2 {
    use super::*;

    const SCENARIOS: [usize; 3] = [1, 2, 3];

    fn farthest_person(people: &[PersonEstimate], point: &Point) -> f64 {
        people
            .iter()
            .map(|p| (p.pose_map_person.position - point).norm())
            .fold(0.0, f64::max)
    }

    #[test]
    fn taking_orders_goes_as_close_to_everybody_as_obstacles_allow() {
        for n in SCENARIOS {
            let planned = plan(&format!("mpf-{n}.1"));
            let destination = planned.plan.destination;
            // The best any free place can do for the farthest person…
            let field = planned.planner.field();
            let grid = field.grid();
            let best = (0..grid.len())
                .filter(|&cell| !field.blocked()[cell])
                .map(|cell| farthest_person(&planned.people, &grid.centre(cell)))
                .fold(f64::INFINITY, f64::min);
            // …and the destination is within 0.25 m of it, hugging the obstacles.
            let farthest = farthest_person(&planned.people, &destination);
            assert!(
                farthest <= best + 0.25,
                "{n}.1: farthest {farthest:.2}, best free {best:.2}"
            );
            let room = clearance(&planned.world, &destination);
            assert!((0.0..0.2).contains(&room), "{n}.1: clearance {room:.3}");
        }
    }

    #[test]
    fn serving_drinks_stands_in_front_at_about_1_1_m() {
        for n in SCENARIOS {
            let planned = plan(&format!("mpf-{n}.2"));
            let destination = planned.plan.destination;
            for person in &planned.people {
                let offset = destination - person.pose_map_person.position;
                let angle = angle_from_front(person.pose_map_person.yaw, offset.x, offset.y);
                let distance = offset.norm();
                assert!(
                    angle.abs() < 35f64.to_radians(),
                    "{n}.2: {:.0}° off front",
                    angle.to_degrees()
                );
                assert!((0.95..1.45).contains(&distance), "{n}.2: {distance:.2} m");
            }
            if n == 1 {
                let distance = (destination - planned.people[0].pose_map_person.position).norm();
                assert!((distance - 1.1).abs() < 0.12, "1.2: {distance:.2} m");
            }
        }
    }

    #[test]
    fn each_destination_gives_its_task_the_higher_expected_reliability() {
        for n in SCENARIOS {
            let orders = plan(&format!("mpf-{n}.1"));
            let drinks = plan(&format!("mpf-{n}.2"));
            let (at_orders, at_drinks) = (orders.plan.destination, drinks.plan.destination);
            let people = &orders.people;
            // Taking orders (w_S 0.9) expects more at its own destination than at the other…
            assert!(
                mean_expected_reliability(people, &at_orders, 0.9)
                    > mean_expected_reliability(people, &at_drinks, 0.9) + 0.05
            );
            // …and so does serving drinks (w_S 0.1).
            assert!(
                mean_expected_reliability(people, &at_drinks, 0.1)
                    > mean_expected_reliability(people, &at_orders, 0.1) + 0.2
            );
            // Serving drinks sees everybody well; taking orders hears everybody within 1 m.
            assert!(mean_expected_reliability(people, &at_drinks, 0.1) > 0.7, "{n}.2");
            for person in people {
                assert!(
                    (person.pose_map_person.position - at_orders).norm() < 1.0,
                    "{n}.1"
                );
            }
        }
    }

    #[test]
    fn path_starts_at_the_robot_and_ends_at_the_destination() {
        for n in SCENARIOS {
            for k in [1, 2] {
                let planned = plan(&format!("mpf-{n}.{k}"));
                let path = planned.planner.path();
                assert_eq!(path[0], planned.world.robot.pose.position);
                assert_eq!(*path.last().unwrap(), planned.plan.destination);
                let length: f64 = path.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
                assert!(
                    planned.plan.cost >= length - 1e-6,
                    "the step cost never undercuts the length"
                );
                for &cell in planned.planner.path_cells() {
                    assert!(
                        !planned.planner.field().blocked()[cell as usize]
                            || cell == planned.planner.path_cells()[0]
                    );
                }
            }
        }
    }
}

mod time_series {
    use super::*;
    use perception_bridge::tracking::{
        decayed_reliability, Joint, PersonObservation, PersonTracker, TrackerParams, JOINT_COUNT,
        JOINT_WEIGHTS, LEFT_SHOULDER, RIGHT_SHOULDER,
    };
    use planner::geometry::Vector;

    const TICK_NS: u64 = 100_000_000;
    /// Robot speed along the path, m/s.
    const SPEED: f64 = 0.5;

    /// Where a person is at time `t` (seconds): `None` when out of view.
    type Script = Box<dyn Fn(f64) -> Option<(Point, f64, bool)>>;

    /// Deterministic jitter in [−amplitude, amplitude].
    fn jitter(seed: u64, amplitude: f64) -> f64 {
        let mut x = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0xD1B5_4A32_D192_ED03;
        x ^= x >> 29;
        x = x.wrapping_mul(0xBF58_476D_1CE4_E5B9);
        x ^= x >> 32;
        amplitude * ((x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0)
    }

    /// BODY_25 joints of a person at `position` facing `yaw`; a table hides a seated person's legs.
    fn observation(position: Point, yaw: f64, seated: bool, stamp_ns: u64, seed: u64) -> PersonObservation {
        let mut joints = [Joint::default(); JOINT_COUNT];
        for (i, joint) in joints.iter_mut().enumerate() {
            let legs = JOINT_WEIGHTS[i] < 1.0;
            joint.confidence = if legs && seated { 0.2 } else { 0.9 };
            let noise = |axis: u64| jitter(seed * 101 + i as u64 * 7 + axis, 0.02);
            joint.position_map = [position.x + noise(0), position.y + noise(1), 1.0];
        }
        let left = Vector::new(-yaw.sin(), yaw.cos()) * 0.2;
        for (index, side) in [(LEFT_SHOULDER, left), (RIGHT_SHOULDER, -left)] {
            joints[index].position_map = [position.x + side.x, position.y + side.y, 1.3];
        }
        PersonObservation { stamp_ns, joints }
    }

    fn advance_along(path: &[Point], from: Point, distance: f64) -> Point {
        let mut position = from;
        let mut left = distance;
        for target in path.iter().skip(1) {
            let step = target - position;
            let length = step.norm();
            if length >= left {
                return position + step * (left / length.max(1e-12));
            }
            position = *target;
            left -= length;
        }
        position
    }

    struct Run {
        destinations: Vec<Point>,
        tracks: Vec<usize>,
        /// Per tick, the reliability of the track nearest `watch` (None when no track is there).
        watched: Vec<Option<f64>>,
    }

    fn run(world: &World, scripts: &[Script], watch: Point, seconds: f64) -> Run {
        let state = world.initial_state();
        let mut planner =
            ApproachPlanner::for_world(world, &state, ApproachParams::default(), SensingModel::default())
                .unwrap();
        let tables: Vec<_> = (0..world.objects.len())
            .filter(|&i| world.objects[i].label == "table")
            .map(|i| {
                (
                    world.objects[i].shape.unwrap(),
                    world.placed_pose(i, &state).unwrap(),
                )
            })
            .collect();
        let mut tracker = PersonTracker::new(TrackerParams::default(), &tables);
        let voice_importance = world.task.approach.as_ref().unwrap().voice_importance;
        let mut robot = world.robot.pose.position;
        let mut estimates = [PersonEstimate {
            pose_map_person: Pose::new(0.0, 0.0, 0.0),
            reliability: 0.0,
        }; 16];
        let mut observations = Vec::new();
        let mut results = [None; 16];
        let mut out = Run {
            destinations: Vec::new(),
            tracks: Vec::new(),
            watched: Vec::new(),
        };
        let ticks = (seconds * 10.0).round() as u64;
        for tick in 0..=ticks {
            let stamp = tick * TICK_NS;
            let t = tick as f64 * 0.1;
            tracker.advance(stamp);
            if tick % 2 == 0 {
                observations.clear();
                for (k, script) in scripts.iter().enumerate() {
                    if let Some((position, yaw, seated)) = script(t) {
                        observations.push(observation(position, yaw, seated, stamp, tick * 10 + k as u64));
                    }
                }
                tracker.observe_frame(&observations, &robot, &mut results);
                assert_eq!(tracker.rejected().total(), 0);
            }
            let count = tracker.estimates(stamp, &mut estimates);
            let plan = planner
                .plan(&estimates[..count], voice_importance, robot)
                .unwrap();
            out.destinations.push(plan.destination);
            out.tracks.push(count);
            out.watched.push(
                estimates[..count]
                    .iter()
                    .find(|e| (e.pose_map_person.position - watch).norm() < 0.3)
                    .map(|e| e.reliability),
            );
            robot = advance_along(planner.path(), robot, SPEED * 0.1);
        }
        out
    }

    fn seat(world: &World, id: &str) -> Point {
        world.objects[world.object_index(id).unwrap()].pose.position
    }

    fn seated(position: Point) -> Script {
        Box::new(move |_| Some((position, std::f64::consts::FRAC_PI_2, true)))
    }

    #[test]
    fn destination_moves_to_include_a_person_who_sits_down() {
        let world = load_scenario(&fixture("mpf-4.1")).unwrap();
        let (first, second, third) = (
            seat(&world, "person1"),
            seat(&world, "person2"),
            seat(&world, "person3"),
        );
        // person3 comes into view at 2 s from the east and sits down at 3 s.
        let entrance = Point::new(5.6, 1.0);
        let arriving: Script = Box::new(move |t| {
            if t < 2.0 {
                None
            } else if t < 3.0 {
                let position = entrance + (third - entrance) * (t - 2.0);
                let heading = third - entrance;
                Some((position, heading.y.atan2(heading.x), false))
            } else {
                Some((third, std::f64::consts::FRAC_PI_2, true))
            }
        });
        let run = run(&world, &[seated(first), seated(second), arriving], third, 8.0);
        // Counts on observation ticks (5 Hz): between frames, eq. 4.2 drops a track whose
        // reliability is below √(0.8 · 0.1) ≈ 0.28 before the next frame comes.
        assert_eq!(run.tracks[18], 2, "two people before the arrival");
        assert_eq!(run.tracks[50], 3, "three after");
        let before = run.destinations[18];
        let after = *run.destinations.last().unwrap();
        // In front of the two across the table, then in front of all three.
        assert!(
            (before.x - 0.5 * (first.x + second.x)).abs() < 0.1,
            "before: {before:?}"
        );
        assert!(
            (after.x - (first.x + second.x + third.x) / 3.0).abs() < 0.1,
            "after: {after:?}"
        );
        let (to_third_before, to_third_after) = ((before - third).norm(), (after - third).norm());
        assert!(
            to_third_after < to_third_before - 0.1,
            "the destination moves towards the new person: {to_third_before:.2} → {to_third_after:.2}"
        );
        for person in [first, second, third] {
            assert!((after - person).norm() < 1.45, "near all three at the end");
        }
    }

    #[test]
    fn leavers_track_decays_is_dropped_and_the_destination_moves_away() {
        let world = load_scenario(&fixture("mpf-4.2")).unwrap();
        let (first, second, third) = (
            seat(&world, "person1"),
            seat(&world, "person2"),
            seat(&world, "person3"),
        );
        // person3 leaves the view at 3 s (stands up and walks away out of the camera's sight).
        let leaving: Script =
            Box::new(move |t| (t < 3.0).then_some((third, std::f64::consts::FRAC_PI_2, true)));
        let run = run(&world, &[seated(first), seated(second), leaving], third, 8.0);
        assert_eq!(run.tracks[28], 3);
        // The last observation of person3 was at tick 28 (2.8 s); from then on the held
        // reliability only decays, as sqrt(r₀² − 0.8 t), until the track is dropped.
        let last_seen = 28;
        let dropped_at = (last_seen..run.watched.len())
            .find(|&tick| run.watched[tick].is_none())
            .expect("the leaver's track is dropped");
        let held = run.watched[last_seen].unwrap();
        let mut previous = held;
        for tick in last_seen + 1..dropped_at {
            let reliability = run.watched[tick].unwrap();
            assert!(reliability < previous, "decays monotonically");
            previous = reliability;
            assert!(reliability <= decayed_reliability(1.0, 0.0));
        }
        // A held reliability r ≤ 1 lasts at most r²/0.8 ≤ 1.25 s.
        let lifetime = (dropped_at - last_seen) as f64 * 0.1;
        assert!(
            lifetime <= held * held / 0.8 + 0.1 + 1e-9,
            "dropped after {lifetime:.1} s"
        );
        assert!(run.tracks[dropped_at..].iter().all(|&n| n == 2));
        let before = run.destinations[28];
        let after = *run.destinations.last().unwrap();
        // In front of all three across the table, then in front of the two who stayed.
        assert!(
            (before.x - (first.x + second.x + third.x) / 3.0).abs() < 0.1,
            "before: {before:?}"
        );
        assert!(
            (after.x - 0.5 * (first.x + second.x)).abs() < 0.1,
            "after: {after:?}"
        );
        assert!(
            (after - third).norm() > (before - third).norm() + 0.1,
            "the destination moves away from the empty seat"
        );
        for person in [first, second] {
            assert!((after - person).norm() < 1.45, "near the two who stayed");
        }
    }
}

mod path_search {
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;

    use planner::geometry::Aabb;
    use planner::mpf::astar::{Heuristic, PathSearch, PathSearchError, StepCost};
    use planner::mpf::grid::Grid;
    use proptest::prelude::*;

    use super::*;

    /// Plain Dijkstra on the same moves and step cost, written from the definition.
    fn dijkstra(
        grid: &Grid,
        potential: &[f64],
        blocked: &[bool],
        cost: StepCost,
        start: usize,
        goal: usize,
    ) -> Option<f64> {
        let enterable = |c: i64, r: i64| {
            c > 0
                && r > 0
                && c < grid.columns as i64 - 1
                && r < grid.rows as i64 - 1
                && !blocked[grid.index(c as usize, r as usize)]
        };
        let mut best = vec![f64::INFINITY; grid.len()];
        let mut queue = BinaryHeap::new();
        best[start] = 0.0;
        queue.push(Reverse((0u64, start)));
        while let Some(Reverse((bits, cell))) = queue.pop() {
            let reached = f64::from_bits(bits);
            if reached > best[cell] {
                continue;
            }
            if cell == goal {
                return Some(reached);
            }
            let (column, row) = grid.column_row(cell);
            let (column, row) = (column as i64, row as i64);
            for (dc, dr) in [
                (1, 0),
                (-1, 0),
                (0, 1),
                (0, -1),
                (1, 1),
                (-1, 1),
                (1, -1),
                (-1, -1),
            ] {
                let (c, r) = (column + dc, row + dr);
                if !enterable(c, r) {
                    continue;
                }
                if dc != 0 && dr != 0 && !(enterable(column + dc, row) && enterable(column, row + dr)) {
                    continue;
                }
                let length = if dc != 0 && dr != 0 {
                    std::f64::consts::SQRT_2
                } else {
                    1.0
                } * grid.resolution;
                let next = grid.index(c as usize, r as usize);
                let total = reached + cost.step(length, potential[next]);
                if total < best[next] {
                    best[next] = total;
                    queue.push(Reverse((total.to_bits(), next)));
                }
            }
        }
        None
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]
        #[test]
        fn astar_cost_equals_an_independent_dijkstra(
            columns in 4usize..24,
            rows in 4usize..24,
            seed in any::<u64>(),
            blocked_share in 0.0f64..0.45,
            weight in 0.0f64..4.0,
            disc in (0.0f64..2.4, 0.0f64..2.4, 0.1f64..0.8),
        ) {
            let map = Aabb { min: Point::new(0.0, 0.0), max: Point::new(columns as f64 * 0.1, rows as f64 * 0.1) };
            let grid = Grid::covering(&map, 0.1).unwrap();
            let mut state = seed | 1;
            let mut next = || { state ^= state << 13; state ^= state >> 7; state ^= state << 17; (state >> 11) as f64 / (1u64 << 53) as f64 };
            let centre = Point::new(disc.0, disc.1);
            let mut potential = Vec::with_capacity(grid.len());
            let mut blocked = Vec::with_capacity(grid.len());
            for cell in 0..grid.len() {
                let inside = (grid.centre(cell) - centre).norm() < disc.2;
                // Below 0 only inside the disc: a well the ring bound must see.
                potential.push(if inside { -next() } else { next() });
                blocked.push(next() < blocked_share);
            }
            let interior: Vec<usize> = (0..grid.len()).filter(|&c| !grid.is_frame(c)).collect();
            let start = interior[(next() * interior.len() as f64) as usize % interior.len()];
            let goal = interior[(next() * interior.len() as f64) as usize % interior.len()];
            blocked[goal] = false;
            let minimum = (0..grid.len()).filter(|&c| !blocked[c]).map(|c| potential[c]).fold(f64::INFINITY, f64::min);
            let cost = StepCost { weight, minimum };
            let reference = dijkstra(&grid, &potential, &blocked, cost, start, goal);
            for heuristic in [Heuristic::Octile, Heuristic::GoalRings] {
                let mut search = PathSearch::new(grid.len());
                let found = search.search_with(&grid, &potential, &blocked, cost, start, goal, heuristic);
                let Some(expected) = reference else {
                    prop_assert_eq!(found, Err(PathSearchError::Unreachable));
                    continue;
                };
                let found = found.unwrap();
                prop_assert!((found - expected).abs() < 1e-9, "A* {:?} {} vs {}", heuristic, found, expected);
                // The path is a chain of moves whose costs add up to the reported cost.
                let path = search.path();
                prop_assert_eq!(path[0] as usize, start);
                prop_assert_eq!(*path.last().unwrap() as usize, goal);
                let mut total = 0.0;
                for pair in path.windows(2) {
                    let (a, b) = (grid.column_row(pair[0] as usize), grid.column_row(pair[1] as usize));
                    prop_assert!(a.0.abs_diff(b.0) <= 1 && a.1.abs_diff(b.1) <= 1 && a != b);
                    prop_assert!(!blocked[pair[1] as usize]);
                    let diagonal = a.0 != b.0 && a.1 != b.1;
                    if diagonal {
                        prop_assert!(!blocked[grid.index(b.0, a.1)] && !blocked[grid.index(a.0, b.1)]);
                    }
                    let length = if diagonal { std::f64::consts::SQRT_2 } else { 1.0 } * grid.resolution;
                    total += cost.step(length, potential[pair[1] as usize]);
                }
                prop_assert!((total - found).abs() < 1e-9, "steps add to {}, reported {}", total, found);
            }
        }
    }
}

mod table_4_6 {
    use planner::action_graph::ActionGraphParams;
    use planner::executability::check_plan;
    use planner::knowledge::{Knowledge, Positions};
    use planner::methods::{self, Method};
    use planner::mpf::handover::{action_positions, ActionPositionParams};
    use planner::plan::{Plan, PlanStep};

    use super::*;

    struct Handovers {
        plan: Plan,
        /// Per handover step: the person, where the robot stood, r^I there.
        steps: Vec<(usize, Point, f64)>,
    }

    impl Handovers {
        fn mean_reliability(&self) -> f64 {
            self.steps.iter().map(|s| s.2).sum::<f64>() / self.steps.len() as f64
        }
    }

    fn wdag_with(positions: Positions) -> Knowledge {
        let mut knowledge = Knowledge::wdag();
        let handover = knowledge
            .actions
            .iter_mut()
            .find(|a| a.label == "handover")
            .unwrap();
        handover.positions = positions;
        knowledge
    }

    /// Plans the fixture with the handover's positions chosen by `positions`; the expected
    /// reliability of a handover is the image characteristic r^I (eq. 4.3 as documented in
    /// `mpf::sensing`) at the robot's position: handing over needs the camera to see the
    /// person's posture.
    fn plan_with(world: &World, positions: Positions) -> Handovers {
        let knowledge = wdag_with(positions);
        // As `astron plan` does: the action graph's optimum, its movements string-pulled.
        let graph = methods::build(
            world,
            &knowledge,
            Method::ActionGraph,
            &ActionGraphParams::default(),
        )
        .unwrap();
        let plan = graph
            .plan(&knowledge)
            .best_plan()
            .cloned()
            .expect("a plan reaches the goal scene");
        check_plan(world, &knowledge, &plan).expect("the plan replays against the world");
        let state = world.initial_state();
        let sensing = SensingModel::default();
        let steps = plan
            .steps
            .iter()
            .filter_map(|step| match step {
                PlanStep::Action { instance, at, .. }
                    if knowledge.actions[instance.action].label == "handover" =>
                {
                    let person = world.placed_pose(instance.target, &state).unwrap();
                    Some((instance.target, *at, sensing.image_at(&person, at)))
                }
                _ => None,
            })
            .collect();
        Handovers { plan, steps }
    }

    #[test]
    fn local_minima_sit_between_circle_points_and_the_single_minimum() {
        let world = load_scenario(&fixture("mpf-4.6")).unwrap();
        let circle = plan_with(&world, Positions::Circle(4));
        let single = plan_with(&world, Positions::SingleMinimum);
        let local = plan_with(&world, Positions::LocalMinima);
        let summary = |name: &str, h: &Handovers| {
            format!(
                "{name}: reliability {:.3}, cost {:.2}",
                h.mean_reliability(),
                h.plan.cost
            )
        };
        let report = [
            summary("circle", &circle),
            summary("single", &single),
            summary("local", &local),
        ]
        .join("; ");
        for handovers in [&circle, &single, &local] {
            assert_eq!(handovers.steps.len(), 2, "two people served: {report}");
        }
        eprintln!("{report}");
        // Table 4.6's order: circle points see the people worst, the single minimum best, the
        // local minima in between…
        assert!(circle.mean_reliability() < local.mean_reliability(), "{report}");
        assert!(local.mean_reliability() < single.mean_reliability(), "{report}");
        // …and the single minimum costs most, the local minima close to the circle points.
        assert!(circle.plan.cost < local.plan.cost, "{report}");
        assert!(local.plan.cost < single.plan.cost, "{report}");
        assert!(
            local.plan.cost - circle.plan.cost < single.plan.cost - local.plan.cost,
            "{report}"
        );
    }

    #[test]
    fn field_positions_are_the_action_models_minima() {
        let world = load_scenario(&fixture("mpf-4.6")).unwrap();
        let knowledge = Knowledge::wdag();
        let handover = knowledge.actions.iter().find(|a| a.label == "handover").unwrap();
        let model = handover.action_model.as_ref().unwrap();
        let state = world.initial_state();
        let collision = world.collision_world(&state);
        let minima = |person: usize, threshold: f64| {
            let pose = world.placed_pose(person, &state).unwrap();
            action_positions(
                &world.map,
                &collision.obstacles,
                world.robot.radius(),
                &pose,
                &model.expression,
                threshold,
                &ActionPositionParams::default(),
            )
            .unwrap()
        };
        // The handovers stand where the robot holds no other bottle than the one it hands
        // over, so nothing it places changes the field: the positions are the initial state's.
        for (person, at, _) in plan_with(&world, Positions::SingleMinimum).steps {
            assert_eq!(at, minima(person, f64::INFINITY)[0].position);
        }
        for (person, at, _) in plan_with(&world, Positions::LocalMinima).steps {
            let below = minima(person, model.threshold);
            assert!(below.len() >= 2, "{below:?}");
            assert!(below.iter().any(|m| m.position == at), "{at:?} in {below:?}");
            assert_ne!(at, below[0].position, "the cheaper, shallower minimum");
        }
    }
}
