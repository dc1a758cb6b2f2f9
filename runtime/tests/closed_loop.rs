//! Closed-loop tests of the runtime's executor in the simulator (`support::closed_loop`): the
//! executor's freshness check, fuzzy-potential follower, safety stop and action handling
//! driving a unicycle base with a ray-cast laser (`runtime::sim`), on the bundled cafés and the
//! simulation fixtures.
//!
//! Module map:
//! - `cafes`: the best ASTRON plan's movement segments on `fixtures/scenarios/astron-*.json`;
//! - `property`: random obstacle fields and random paths (proptest);
//! - `u_trap`: `fixtures/sim/u-trap.json`, `Stuck` and the re-plan hook;
//! - `goal_approach`: `fixtures/scenarios/controllers-open-room.json`, one stop, no oscillation;
//! - `stale_inputs`: `fixtures/sim/stale-inputs.json`;
//! - `person_steps_in`: `fixtures/sim/person-steps-in.json`; with a laser mounted 0.2 m forward
//!   (and one yawed) the safety stop fires at the centred laser's distance to the person;
//! - `determinism`: the same seed gives the same record bit for bit;
//! - `fixture_format`: a malformed simulation fixture names the file and the field;
//! - `executor_in_the_loop`: the safety stop the rig relies on is the executor's own;
//! - `narrow_passages`: `fixtures/scenarios/passage-{door,objects}.json`, the narrowest passage
//!   the planner accepts (`2 · (r + PASSAGE_CLEARANCE) + 1 mm`) driven with laser noise, one a
//!   millimetre narrower than it is not planned through.
//!
//! Every run is a few hundred to a few thousand 50 ms ticks; no assertion reads a clock.

use std::path::{Path, PathBuf};

mod support;

use controllers::follower::FollowerStatus;
use controllers::limits::VelocityLimits;
use controllers::safety::StopReason;
use runtime::sim::scene::SimScene;
use support::closed_loop::{ClosedLoop, ClosedLoopConfig, FollowOutcome, Sample};
use support::fixture::{load_sim_fixture, SimFixture};
use support::run::{run_plan, PlanRun};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn scenario(name: &str) -> planner::world::World {
    planner::scenario::load_scenario(&root().join("fixtures/scenarios").join(format!("{name}.json"))).unwrap()
}

fn sim_fixture(name: &str) -> SimFixture {
    load_sim_fixture(&root().join("fixtures/sim").join(format!("{name}.json"))).unwrap()
}

fn config_for(world: &planner::world::World) -> ClosedLoopConfig {
    ClosedLoopConfig::for_robot(world.robot.radius())
}

/// The task of `fixtures/sim/<name>.json` executed in its world, `max_time` seconds a step.
fn run_fixture(name: &str, max_time: f64) -> (SimFixture, PlanRun) {
    let fixture = sim_fixture(name);
    let config = config_for(&fixture.world);
    let run = run_plan(&fixture.world, fixture.scene.clone(), config, max_time).unwrap();
    (fixture, run)
}

/// Every sent command within the velocity limits, and every change of it within the
/// acceleration limits except where a stop replaced the follower's command.
fn assert_commands_within_limits(samples: &[Sample], limits: &VelocityLimits, dt: f64) {
    let mut previous = controllers::limits::VelocityCommand::ZERO;
    for sample in samples {
        let command = sample.command;
        assert!(
            limits.admits(command),
            "t = {:.2}: {command:?} outside the limits",
            sample.time
        );
        if sample.stop.is_none() {
            let changes = [
                ("vx", previous.vx, command.vx, limits.max_ax),
                ("wz", previous.wz, command.wz, limits.max_aw),
            ];
            for (axis, before, now, acceleration) in changes {
                assert!(
                    (now - before).abs() <= acceleration * dt + 1e-9,
                    "t = {:.2}: {axis} jumped from {before} to {now}",
                    sample.time
                );
            }
        }
        previous = command;
    }
}

fn assert_never_touches(samples: &[Sample]) {
    for sample in samples {
        assert!(
            sample.clearance > 0.0,
            "t = {:.2}: footprint {:.3} m into {:?}",
            sample.time,
            -sample.clearance,
            sample.nearest
        );
    }
}

fn min_clearance(samples: &[Sample]) -> f64 {
    samples.iter().map(|s| s.clearance).fold(f64::INFINITY, f64::min)
}

mod cafes {
    use super::*;

    const ALL: [&str; 5] = [
        "astron-exp2",
        "astron-exp3-robot1",
        "astron-exp3-robot2",
        "astron-exp3-robot3",
        "astron-exp3-robot4",
    ];

    fn run(name: &str) -> PlanRun {
        let world = scenario(name);
        run_plan(&world, SimScene::from_world(&world), config_for(&world), 60.0).unwrap()
    }

    /// Every café's best plan is driven to its end: within tolerance of every segment's end,
    /// the footprint never touching anything (clearance above zero at every tick, the 0.48 m
    /// gap of exp3 included), commands within the limits, close to the path.
    #[test]
    fn cafe_plans_are_followed_to_the_goal_without_touching_anything() {
        for name in ALL {
            let run = run(name);
            assert!(run.arrived(), "{name}: {:?}", run.outcomes);
            let samples = run.closed_loop.samples();
            assert_never_touches(samples);
            let config = run.closed_loop.config();
            assert_commands_within_limits(samples, &config.executor.follower.limits, config.dt);
            // Within the follower's position tolerance of every segment's end.
            let goal_error = run.closed_loop.pose().position.distance(run.goal);
            assert!(
                goal_error <= config.executor.follower.position_tolerance + 0.01,
                "{name}: {goal_error}"
            );
            // Close to the planned path throughout.
            let metrics = support::closed_loop::RunMetrics::of(samples);
            assert!(metrics.max_tracking_error < 0.25, "{name}: {metrics:?}");
            assert!(metrics.mean_tracking_error < 0.08, "{name}: {metrics:?}");
        }
    }

    #[test]
    fn robot1_drives_the_gap_one_robot_width_wide() {
        let world = scenario("astron-exp3-robot1");
        let run = run("astron-exp3-robot1");
        // The robot has a mobile base only: one movement, nothing cleared, through the 0.48 m
        // gap between table3 and the east border.
        assert_eq!(world.robot.subsystems.len(), 1);
        assert_eq!(run.segments.len(), 1);
        assert!(run.segments[0].cleared.is_empty());
        assert!(run.arrived(), "{:?}", run.outcomes);
        let samples = run.closed_loop.samples();
        let in_gap = samples
            .iter()
            .filter(|s| s.pose.position.x > 4.6 && (3.6..4.4).contains(&s.pose.position.y))
            .count();
        assert!(
            in_gap > 20,
            "the robot did not pass the gap ({in_gap} ticks in it)"
        );
        assert_never_touches(samples);
        assert!(min_clearance(samples) < 0.03, "the gap leaves 2 cm per side");
    }

    #[test]
    fn robot2_goes_round_the_wall_end_without_cutting_it() {
        let run = run("astron-exp3-robot2");
        assert!(run.arrived(), "{:?}", run.outcomes);
        let samples = run.closed_loop.samples();
        assert_never_touches(samples);
        // It passed west of the wall's upper end (x = 2.3, y 6.8–7.2) over the top.
        assert!(samples
            .iter()
            .any(|s| s.pose.position.y > 7.2 + 0.22 && (2.2..2.4).contains(&s.pose.position.x)));
    }
}

mod property {
    use super::*;
    use controllers::math::{Pose2, Vec2};
    use planner::geometry::Shape;
    use proptest::prelude::*;
    use runtime::sim::laser::LaserConfig;
    use runtime::sim::scene::{Motion, SimObstacle};
    use support::closed_loop::no_replan;

    /// The 6 m × 6 m room as the executor knows it: its border and nothing else.
    fn empty_room() -> planner::world::World {
        planner::scenario::parse_scenario(
            r#"{ "name": "room", "map": { "min": [0, 0], "max": [6, 6] }, "objects": [],
                 "robot": { "footprint": { "circle": 0.22 }, "subsystems": ["mobile_base"], "pose": [0.6, 0.6, 0] },
                 "task": { "goal": [5.4, 5.4] } }"#,
            "room.json".as_ref(),
        )
        .unwrap()
    }

    fn obstacle() -> impl Strategy<Value = (f64, f64, f64, f64, f64, bool)> {
        (
            0.3f64..5.7,
            0.3f64..5.7,
            0.1f64..0.5,
            0.1f64..0.6,
            0.0f64..3.2,
            any::<bool>(),
        )
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

        /// Unknown obstacles anywhere (on the path too), a random path: the robot never
        /// touches anything and every command is finite and within the limits.
        #[test]
        fn random_obstacle_fields_never_collide(
            obstacles in prop::collection::vec(obstacle(), 1..9),
            waypoints in prop::collection::vec((0.5f64..5.5, 0.5f64..5.5), 1..4),
            start_yaw in -3.1f64..3.1,
        ) {
            let start = Vec2::new(0.6, 0.6);
            let obstacles: Vec<SimObstacle> = obstacles
                .into_iter()
                .enumerate()
                .map(|(i, (x, y, a, b, yaw, round))| SimObstacle {
                    name: format!("o{i}"),
                    shape: if round { Shape::Circle { radius: a } } else { Shape::Rect { length: 2.0 * a, width: b } },
                    pose: Pose2::new(x, y, yaw),
                    known: false,
                    motion: Motion::STATIC,
                })
                .collect();
            let world = SimScene { map_min: Vec2::new(0.0, 0.0), map_max: Vec2::new(6.0, 6.0), obstacles, grid: None };
            // The robot must start clear of everything.
            prop_assume!(world.nearest_at(0.0, start).0 > 0.22 + 0.05);
            let mut path = vec![start];
            path.extend(waypoints.iter().map(|&(x, y)| Vec2::new(x, y)));
            let mut config = ClosedLoopConfig::for_robot(0.22);
            config.laser = LaserConfig::fan(541);
            let limits = config.executor.follower.limits;
            let dt = config.dt;
            let mut closed_loop = ClosedLoop::new(world, Pose2 { position: start, yaw: start_yaw }, config);
            let outcome = closed_loop.follow(&empty_room(), &path, 25.0, &mut no_replan);
            let samples = closed_loop.samples();
            for sample in samples {
                prop_assert!(sample.clearance > 0.0, "t = {:.2}: into {:?} ({outcome:?})", sample.time, sample.nearest);
                prop_assert!(sample.pose.is_finite());
            }
            assert_commands_within_limits(samples, &limits, dt);
        }
    }
}

mod u_trap {
    use super::*;
    use controllers::follower::StuckCause;

    #[test]
    fn u_trap_reports_stuck_and_the_replan_hook_gets_out() {
        let (_, run) = run_fixture("u-trap", 120.0);
        let events = run.closed_loop.stuck_events();
        assert!(!events.is_empty(), "the U should trap the follower");
        // The first report comes from inside the U, with the subgoal near its bottom.
        let (_, subgoal, cause) = events[0];
        assert!(matches!(
            cause,
            StuckCause::NoProgress | StuckCause::NoFreeHeading
        ));
        assert!(
            (3.3..5.2).contains(&subgoal.x) && (1.7..3.3).contains(&subgoal.y),
            "{subgoal:?}"
        );
        // Each report was answered with a new path, and the last one reached the goal.
        assert_eq!(run.closed_loop.paths().len(), 1 + events.len());
        assert!(run.arrived(), "{:?}", run.outcomes);
        assert!(run.closed_loop.pose().position.distance(run.goal) <= 0.11);
        assert_never_touches(run.closed_loop.samples());
    }

    #[test]
    fn without_a_replan_hook_the_trap_ends_the_run_stuck() {
        let fixture = sim_fixture("u-trap");
        let world = &fixture.world;
        let segments = support::plan::plan_movements(world).unwrap();
        let start = runtime::poses::pose2(&world.robot.pose);
        let mut closed_loop = ClosedLoop::new(fixture.scene.clone(), start, config_for(world));
        let outcome = closed_loop.follow(
            world,
            &segments[0].path,
            60.0,
            &mut support::closed_loop::no_replan,
        );
        assert!(matches!(outcome, FollowOutcome::Stuck { .. }), "{outcome:?}");
        // Stuck means standing still.
        assert_eq!(closed_loop.samples().last().unwrap().command.vx, 0.0);
        assert_never_touches(closed_loop.samples());
    }

    /// The U-trap's first movement followed with a re-planner that hands back the same path
    /// each time, with `progress` as the executor's progress check.
    fn trap_with_the_same_path(
        progress: runtime::onboard::progress::ProgressParams,
    ) -> (ClosedLoop, FollowOutcome) {
        let fixture = sim_fixture("u-trap");
        let world = &fixture.world;
        let segments = support::plan::plan_movements(world).unwrap();
        let start = runtime::poses::pose2(&world.robot.pose);
        let mut config = config_for(world);
        config.max_replans = 1000;
        config.executor.progress = progress;
        let mut closed_loop = ClosedLoop::new(fixture.scene.clone(), start, config);
        let path = segments[0].path.clone();
        let mut same_path = |_: &support::closed_loop::StuckEvent<'_>| Some(path.clone());
        let outcome = closed_loop.follow(world, &segments[0].path, 600.0, &mut same_path);
        (closed_loop, outcome)
    }

    /// A re-planner that hands back the same path each time (as the live runtime did at a
    /// door it could not pass): the executor's progress check ends the task with a reason
    /// after `max_replans` re-plans without progress, instead of looping until a timeout.
    #[test]
    fn re_planning_the_same_path_fails_the_task_with_a_reason() {
        use runtime::onboard::executor::ExecutorState;
        use runtime::onboard::progress::{ProgressParams, TaskFailure};

        // The count decides, not the time without progress (its own test below).
        let progress = ProgressParams {
            progress_timeout: 3000.0,
            task_timeout: 3000.0,
            ..ProgressParams::default()
        };
        let max_replans = progress.max_replans as usize;
        let (closed_loop, outcome) = trap_with_the_same_path(progress);
        assert_eq!(
            outcome,
            FollowOutcome::Failed(TaskFailure::ReplannedWithoutProgress),
            "after {} re-plans",
            closed_loop.replans()
        );
        assert_eq!(closed_loop.replans(), max_replans + 1);
        assert_eq!(
            closed_loop.executor().state(),
            ExecutorState::Failed(TaskFailure::ReplannedWithoutProgress)
        );
        assert_eq!(closed_loop.samples().last().unwrap().command.vx, 0.0);
        assert_never_touches(closed_loop.samples());
    }

    /// The same, judged by time: no progress for `progress_timeout` fails the task first
    /// when the follower takes long to call itself stuck.
    #[test]
    fn standing_in_the_trap_fails_the_task_after_the_progress_timeout() {
        use runtime::onboard::progress::{ProgressParams, TaskFailure};

        let (closed_loop, outcome) = trap_with_the_same_path(ProgressParams {
            max_replans: 100,
            progress_timeout: 20.0,
            ..ProgressParams::default()
        });
        assert_eq!(outcome, FollowOutcome::Failed(TaskFailure::NoProgress));
        // Failed within the timeout plus a tick of the last progress (well before 600 s).
        assert!(closed_loop.time() < 120.0, "failed at {} s", closed_loop.time());
    }
}

mod goal_approach {
    use super::*;
    use controllers::math::Vec2;

    /// Sign changes of a sequence, ignoring values within `dead_band` of zero.
    fn sign_changes(values: impl Iterator<Item = f64>, dead_band: f64) -> usize {
        let mut changes = 0;
        let mut last_sign = 0.0;
        for value in values {
            if value.abs() <= dead_band {
                continue;
            }
            let sign = value.signum();
            if last_sign != 0.0 && sign != last_sign {
                changes += 1;
            }
            last_sign = sign;
        }
        changes
    }

    #[test]
    fn goal_approach_stops_once_without_oscillation() {
        let world = scenario("controllers-open-room");
        let start = runtime::poses::pose2(&world.robot.pose);
        let goal = Vec2::new(7.0, 2.7);
        let path = [start.position, Vec2::new(4.0, 2.5), goal];
        let config = config_for(&world);
        let tolerance = config.executor.follower.position_tolerance;
        let mut closed_loop = ClosedLoop::new(SimScene::from_world(&world), start, config);
        let outcome = closed_loop.follow(&world, &path, 40.0, &mut support::closed_loop::no_replan);
        assert!(matches!(outcome, FollowOutcome::Arrived { .. }), "{outcome:?}");
        // Stay 3 s at the goal: nothing moves again. The executor holds the task done and the
        // base still; the follower, whenever it still runs, says it has arrived.
        let arrived_ticks = closed_loop.samples().len();
        closed_loop.hold(3.0);
        let samples = closed_loop.samples();
        for sample in &samples[arrived_ticks..] {
            assert_eq!(sample.command, controllers::limits::VelocityCommand::ZERO);
            assert!(sample
                .follower
                .is_none_or(|follower| follower.status == FollowerStatus::Arrived));
        }
        assert_eq!(
            closed_loop.executor().state(),
            runtime::onboard::executor::ExecutorState::Done
        );
        assert!(closed_loop.pose().position.distance(goal) <= tolerance + 1e-9);
        // Within 1 m of the goal: vx goes to zero once and stays there; no sign change of vx
        // (never backwards) and at most one of wz.
        let near: Vec<&Sample> = samples
            .iter()
            .filter(|s| s.pose.position.distance(goal) < 1.0)
            .collect();
        assert!(near.len() > 10);
        let first_stop = near.iter().position(|s| s.command.vx == 0.0).unwrap();
        assert!(
            near[first_stop..].iter().all(|s| s.command.vx == 0.0),
            "the robot started again"
        );
        assert!(near.iter().all(|s| s.command.vx >= 0.0));
        assert!(sign_changes(near.iter().map(|s| s.command.wz), 1e-3) <= 1);
        // Exactly one Arrived episode: once arrived, never Following again.
        let statuses: Vec<FollowerStatus> = samples
            .iter()
            .filter_map(|s| s.follower.map(|f| f.status))
            .collect();
        let first_arrival = statuses
            .iter()
            .position(|s| *s == FollowerStatus::Arrived)
            .unwrap();
        assert!(statuses[first_arrival..]
            .iter()
            .all(|s| *s == FollowerStatus::Arrived));
    }
}

mod stale_inputs {
    use super::*;
    use controllers::safety::StaleInput;
    use support::closed_loop::StaleInputKind;

    #[test]
    fn stale_scan_or_pose_stops_the_robot() {
        let fixture = sim_fixture("stale-inputs");
        let mut config = config_for(&fixture.world);
        config.stale = fixture.stale.clone();
        let max_age = config.executor.freshness.max_scan_age;
        assert_eq!(config.executor.freshness.max_pose_age, max_age);
        let run = run_plan(&fixture.world, fixture.scene.clone(), config, 60.0).unwrap();
        let samples = run.closed_loop.samples();
        for window in &fixture.stale {
            // Once the frozen input is older than the limit (one tick of slack for the
            // sampling), every command is a stop naming that input.
            let stopped: Vec<&Sample> = samples
                .iter()
                .filter(|s| s.time > window.from + max_age + 0.05 + 1e-9 && s.time < window.until - 1e-9)
                .collect();
            assert!(!stopped.is_empty());
            for sample in stopped {
                assert_eq!(
                    sample.command,
                    controllers::limits::VelocityCommand::ZERO,
                    "t = {}",
                    sample.time
                );
                match (window.input, sample.stop) {
                    (StaleInputKind::Scan, Some(StopReason::Stale(StaleInput::Scan { .. })))
                    | (StaleInputKind::Pose, Some(StopReason::Stale(StaleInput::Pose { .. }))) => {}
                    other => panic!("t = {}: {other:?}", sample.time),
                }
            }
            // The robot was moving when the input froze.
            let before = samples.iter().rev().find(|s| s.time < window.from).unwrap();
            assert!(before.command.vx > 0.1, "{before:?}");
        }
        // Fresh again, it carries on to the goal.
        assert!(run.arrived(), "{:?}", run.outcomes);
        assert_never_touches(samples);
    }
}

mod person_steps_in {
    use super::*;

    /// Distance from the footprint to the person when the safety stop first fires.
    fn first_stop_distance(mount: controllers::math::Pose2) -> f64 {
        let fixture = sim_fixture("person-steps-in");
        let mut config = config_for(&fixture.world);
        config.laser.mount = mount;
        let run = run_plan(&fixture.world, fixture.scene.clone(), config, 60.0).unwrap();
        let person = fixture
            .scene
            .obstacles
            .iter()
            .find(|o| o.name == "person")
            .unwrap()
            .clone();
        let samples = run.closed_loop.samples();
        assert_never_touches(samples);
        let stop = samples
            .iter()
            .find(|s| matches!(s.stop, Some(StopReason::ObstacleInStopZone { .. })))
            .expect("the safety stop fires");
        person.distance_at(stop.time, stop.pose.position) - 0.22
    }

    #[test]
    fn mounted_laser_stops_at_the_centred_lasers_distance() {
        use controllers::math::Pose2;
        let centred = first_stop_distance(Pose2::default());
        for mount in [Pose2::new(0.2, 0.0, 0.0), Pose2::new(0.15, 0.05, 0.3)] {
            let mounted = first_stop_distance(mount);
            // Seen from 0.2 m further forward, an untransformed scan stops 0.2 m early.
            assert!(
                (mounted - centred).abs() < 0.03,
                "{mount:?}: {mounted} vs {centred}"
            );
        }
    }

    #[test]
    fn person_stepping_into_the_path_stops_the_robot() {
        let (fixture, run) = run_fixture("person-steps-in", 60.0);
        let person = fixture
            .scene
            .obstacles
            .iter()
            .find(|o| o.name == "person")
            .unwrap()
            .clone();
        let samples = run.closed_loop.samples();
        // While the person walks in, the robot comes to a standstill in front of them.
        let walking = (person.motion.moving_from, person.motion.moving_until + 1.0);
        let stopped = samples.iter().find(|s| {
            s.time > walking.0 && s.time < walking.1 && s.command.vx == 0.0 && {
                let offset = person.pose_at(s.time).position - s.pose.position;
                let ahead = offset.dot(controllers::math::Vec2::from_angle(s.pose.yaw));
                ahead > 0.0 && offset.norm() < 1.0
            }
        });
        assert!(
            stopped.is_some(),
            "the robot never stopped in front of the person"
        );
        // The person came closer than the stopping distance: the safety stop fired.
        assert!(samples
            .iter()
            .any(|s| matches!(s.stop, Some(StopReason::ObstacleInStopZone { .. }))));
        // It never touches them (nor anything else), and goes round to the goal.
        assert_never_touches(samples);
        let to_person = samples
            .iter()
            .map(|s| person.distance_at(s.time, s.pose.position) - 0.22)
            .fold(f64::INFINITY, f64::min);
        assert!(to_person > 0.0, "{to_person}");
        assert!(min_clearance(samples) > 0.0);
        assert!(run.arrived(), "{:?}", run.outcomes);
    }
}

mod determinism {
    use super::*;
    use runtime::sim::laser::RangeNoise;

    fn noisy_run(seed: u64) -> Vec<Sample> {
        let world = scenario("astron-exp3-robot3");
        let mut config = config_for(&world);
        config.laser.noise = Some(RangeNoise { sigma: 0.01, seed });
        let run = run_plan(&world, SimScene::from_world(&world), config, 60.0).unwrap();
        run.closed_loop.samples().to_vec()
    }

    #[test]
    fn same_seed_gives_the_same_run_bit_for_bit() {
        let first = noisy_run(3);
        let second = noisy_run(3);
        assert_eq!(first.len(), second.len());
        for (a, b) in first.iter().zip(&second) {
            assert_eq!(a.pose.position.x.to_bits(), b.pose.position.x.to_bits());
            assert_eq!(a.pose.position.y.to_bits(), b.pose.position.y.to_bits());
            assert_eq!(a.pose.yaw.to_bits(), b.pose.yaw.to_bits());
            assert_eq!(a, b);
        }
        // Another seed is another run.
        let other = noisy_run(4);
        assert!(first.len() != other.len() || first.iter().zip(&other).any(|(a, b)| a.pose != b.pose));
    }
}

mod fixture_format {
    use super::*;
    use support::fixture::SimFixtureError;

    #[test]
    fn unknown_field_in_a_sim_fixture_names_file_and_field() {
        let dir = std::env::temp_dir().join(format!("astron-sim-fixture-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("bad.json");
        let scenario_path = root().join("fixtures/scenarios/controllers-open-room.json");
        std::fs::write(
            &file,
            format!(
                r#"{{ "scenario": {:?}, "obstacles": [], "speed": 2 }}"#,
                scenario_path.display().to_string()
            ),
        )
        .unwrap();
        let error = load_sim_fixture(&file).unwrap_err();
        assert!(matches!(error, SimFixtureError::Parse { .. }), "{error:?}");
        let message = error.to_string();
        assert!(
            message.contains("bad.json") && message.contains("speed"),
            "{message}"
        );
        std::fs::write(
            &file,
            format!(
                r#"{{ "scenario": {:?}, "stale": [ {{ "input": "scan", "from": 3.0, "until": 1.0 }} ] }}"#,
                scenario_path.display().to_string()
            ),
        )
        .unwrap();
        let error = load_sim_fixture(&file).unwrap_err();
        assert!(error.to_string().contains("stale[0]"), "{error}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

mod executor_in_the_loop {
    use super::*;

    /// The rig ticks the runtime's `Executor`, not a copy of its chain: where a person steps
    /// into the path, the follower still asks to drive and the executor's safety stop turns
    /// that into a stop. Were the safety stop bypassed, no tick would show both.
    #[test]
    fn the_executors_safety_stop_overrides_the_follower() {
        let (_, run) = run_fixture("person-steps-in", 60.0);
        let overridden = run.closed_loop.samples().iter().find(|s| {
            matches!(s.stop, Some(StopReason::ObstacleInStopZone { .. }))
                && s.command == controllers::limits::VelocityCommand::ZERO
                && s.follower.is_some_and(|follower| follower.command.vx > 0.0)
        });
        assert!(
            overridden.is_some(),
            "no tick where the safety stop replaced a driving command"
        );
    }
}

mod narrow_passages {
    use super::*;
    use planner::movement::PASSAGE_CLEARANCE;
    use runtime::sim::laser::RangeNoise;
    use support::passage::{drive_passage, passage_world, PassageKind};

    /// The narrowest passage the planner plans through, plus a millimetre.
    fn narrowest_planned(radius: f64) -> f64 {
        2.0 * (radius + PASSAGE_CLEARANCE) + 0.001
    }

    /// The free width between the two obstacles of a passage fixture, read off its geometry.
    fn passage_width(world: &planner::world::World) -> f64 {
        let collision = world.collision_world(&world.initial_state());
        let [x, y] = support::passage::PASSAGE_CENTRE;
        let centre = planner::geometry::Point::new(x, y);
        // Both sides are equally far from the centre: twice the clearance there.
        2.0 * collision
            .obstacles
            .iter()
            .map(|obstacle| obstacle.distance_to_point(&centre))
            .fold(f64::INFINITY, f64::min)
    }

    /// The fixtures are the narrowest passage the planner accepts, approached at 60°: the
    /// worker plans through each, and the runtime's executor (follower and safety stop as
    /// `astron run` builds them) drives it to the goal without touching anything, with the
    /// demo's laser noise, over three seeds and without a re-plan hook. With the follower's
    /// and safety stop's parameters before the passage clearance (single beams read at face
    /// value, a 1 cm merge growth, the sides beside the robot in the stop zone) the robot
    /// stopped in 0.48–0.50 m passages and reported `NoProgress`.
    #[test]
    fn the_narrowest_passage_the_planner_accepts_is_driven_to_the_goal() {
        for name in ["passage-door", "passage-objects"] {
            let world = scenario(name);
            let radius = world.robot.radius();
            assert!(
                (passage_width(&world) - narrowest_planned(radius)).abs() < 1e-6,
                "{name} is {} m wide, the narrowest planned passage {} m: regenerate it",
                passage_width(&world),
                narrowest_planned(radius)
            );
            for seed in 1..=3 {
                let mut config = config_for(&world);
                config.laser.noise = Some(RangeNoise { sigma: 0.01, seed });
                let run = drive_passage(&world, config, 60.0);
                assert!(
                    matches!(run.outcome, FollowOutcome::Arrived { .. }),
                    "{name}, seed {seed}: {run:?}"
                );
                assert!(run.min_clearance > 0.0, "{name}, seed {seed}: {run:?}");
            }
        }
    }

    /// A millimetre narrower than the passage clearance allows, the robot would still fit, but
    /// the planner does not lead through (the passage is the only way: unreachable), as the
    /// runtime's worker plans it.
    #[test]
    fn a_passage_a_millimetre_narrower_is_not_planned_through() {
        let radius = 0.22;
        for kind in PassageKind::ALL {
            for approach in [0.0f64, 60.0] {
                let narrower = narrowest_planned(radius) - 0.002;
                let world = passage_world(kind, narrower, approach.to_radians(), radius).unwrap();
                assert!(narrower > 2.0 * radius);
                let run = drive_passage(&world, config_for(&world), 10.0);
                assert_eq!(run.outcome, FollowOutcome::Unreachable, "{kind:?} at {approach}°");
                let planned = passage_world(kind, narrower + 0.002, approach.to_radians(), radius).unwrap();
                let run = drive_passage(&planned, config_for(&planned), 60.0);
                assert!(
                    matches!(run.outcome, FollowOutcome::Arrived { .. }),
                    "{kind:?} at {approach}°, {:.3} m: {run:?}",
                    narrower + 0.002
                );
            }
        }
    }
}
