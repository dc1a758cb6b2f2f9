//! `astron sim-world SCENARIO`: the simulated world as its own process — what the robot's
//! sensors and its HRI and manipulation executives would be on the real robot.
//!
//! - **Laser** (`perception/scan`, 20 Hz): ray cast (`planner::geometry`, [`crate::sim::laser`]) from
//!   the pose the base driver publishes, against the world in its current state.
//! - **Persons** (`perception/persons`, 5 Hz): every person within camera range, 25 joints
//!   whose confidences follow the image-sensing characteristic at the robot's camera pose
//!   ([`planner::mpf::sensing`], eq. 4.3 in DESIGN.md §7's sound form) with seeded noise.
//! - **Semantic map** (`perception/objects`): on every change, and once a second for late
//!   subscribers.
//! - **HRI and manipulation executive** (`hri/request` → `hri/result`): a request naming an
//!   action the knowledge allows in the current state succeeds after `action_delay` seconds
//!   and its effect is applied to the world (a bottle handed over is held by the person, a
//!   chair is pushed in); anything else is rejected. A person asked to let the robot through
//!   steps aside to a free place clear of the robot's way ([`crate::sim::step_aside`]) and
//!   stands there, free, rather than vanish (with no such place within 2 m, they leave:
//!   removed). `--fail-action L` makes every action labelled `L` fail, to exercise the
//!   runtime's fallback. A `cancel` request ([`CANCEL_ACTION`]) for an action still under way
//!   stops it: it never takes effect, and its result is `cancelled`.
//!
//! The world's truth is a planner world whose initial state is the current one: after each
//! action the state is written into it through the semantic map's own conversion
//! ([`objects_frame`], [`world_with_objects`], lossless), so the published map, the laser's
//! obstacles and the next action's preconditions all see the same world.

use std::path::PathBuf;

use controllers::math::Pose2;
use perception_bridge::convert::{objects_frame, world_with_objects};
use perception_bridge::wire::{
    outcome, Header, HriRequest, HriResult, JointWire, ObjectsFrame, PersonsFrame, ScanFrame, CANCEL_ACTION,
    JOINTS, MAX_PERSONS, MAX_RANGES,
};
use planner::geometry::{Point, Pose};
use planner::knowledge::Knowledge;
use planner::mpf::sensing::SensingModel;
use planner::world::{Placement, World, WorldState};

use super::ProcessError;
use crate::onboard::LoadError;
use crate::platform::os;
use crate::poses;
use crate::sim::laser::{Laser, LaserConfig, RangeNoise};
use crate::sim::noise::XorShift64Star;
use crate::sim::scene::SimScene;
use crate::sim::step_aside::step_aside_place;
use crate::transport::{HriRequests, HriResults, IpcRoot, Objects, Persons, Ports, Role, Scan};

/// How the simulated world runs (`astron sim-world`'s options).
#[derive(Debug, Clone, PartialEq)]
pub struct SimWorldOptions {
    /// Scenario file (JSON, DESIGN.md §4).
    pub scenario: PathBuf,
    /// Topic prefix.
    pub robot: String,
    /// Seconds an action takes.
    pub action_delay: f64,
    /// Every action with one of these labels fails.
    pub fail_actions: Vec<String>,
    /// Seed of the sensor noise.
    pub seed: u64,
    /// Laser rate, Hz.
    pub scan_hz: f64,
    /// Person recognition rate, Hz (Table 4.3: 5 Hz).
    pub persons_hz: f64,
    /// The laser's pose in the base frame (`frames.laser_mount` of the runtime config): the
    /// rays start there.
    pub laser_mount: controllers::math::Pose2,
    /// The camera's pose in the base frame (`frames.camera_mount`): people are recognised as
    /// seen from there.
    pub camera_mount: controllers::math::Pose2,
}

/// Farthest a person is recognised, metres.
const CAMERA_RANGE: f64 = 6.0;
/// Height of each BODY_25 joint above the floor for a seated person, metres (head 1.2 m,
/// hips 0.5 m, feet on the floor).
const JOINT_HEIGHTS: [f32; JOINTS] = [
    1.20, 1.05, 1.05, 0.85, 0.70, 1.05, 0.85, 0.70, 0.50, 0.50, 0.45, 0.05, 0.50, 0.45, 0.05, 1.23, 1.23,
    1.20, 1.20, 0.02, 0.02, 0.02, 0.02, 0.02, 0.02,
];

/// Seed offset of the generator behind the step-aside places, so that they do not shift the
/// sensor noise's sequence.
const STEP_ASIDE_SEED: u64 = 0x57e9_a51d_e000_0001;

/// The world and what happens to it: the world now, pending actions.
#[derive(Debug, Clone)]
pub struct WorldSimulator {
    knowledge: Knowledge,
    /// `current.initial_state()`.
    state: WorldState,
    /// The scenario with the objects where they are now: its initial state is the current one.
    current: World,
    sim: SimScene,
    revision: u64,
    sensing: SensingModel,
    rng: XorShift64Star,
    step_aside: XorShift64Star,
    fail_actions: Vec<String>,
}

impl WorldSimulator {
    /// The scenario's world in its initial state.
    pub fn new(scenario: World, knowledge: Knowledge, seed: u64, fail_actions: Vec<String>) -> Self {
        Self {
            state: scenario.initial_state(),
            sim: SimScene::from_world(&scenario),
            current: scenario,
            knowledge,
            revision: 1,
            sensing: SensingModel::default(),
            rng: XorShift64Star::new(seed),
            step_aside: XorShift64Star::new(seed ^ STEP_ASIDE_SEED),
            fail_actions,
        }
    }

    /// The semantic map now.
    pub fn objects(&self, stamp_ns: u64) -> ObjectsFrame {
        objects_frame(
            &self.current,
            &self.state,
            Header { stamp_ns, seq: 0 },
            self.revision,
        )
        .unwrap_or_default()
    }

    /// The scenario with the objects where they are now (as the semantic map says); its
    /// initial state is the current one.
    pub fn current(&self) -> &World {
        &self.current
    }

    /// The world as the sensors see it now.
    pub fn scene(&self) -> &SimScene {
        &self.sim
    }

    /// The world state now.
    pub fn state(&self) -> &WorldState {
        &self.state
    }

    /// Carries out `request` at once: the outcome, and whether the world changed.
    pub fn execute(&mut self, request: &HriRequest) -> u8 {
        if request.validate().is_err() {
            return outcome::REJECTED;
        }
        let name = |n: &perception_bridge::wire::WireName| n.validated("name").unwrap_or("").to_string();
        let (label, target, affected, destination) = (
            name(&request.action),
            name(&request.target),
            name(&request.affected),
            name(&request.destination),
        );
        let world = &self.current;
        let instances = self.knowledge.instances(world, &self.state);
        // The instance the request names; its effect is computed once, for the match on the
        // destination and for the new state.
        let matching = instances
            .iter()
            .filter(|instance| {
                self.knowledge.actions[instance.action].label == label
                    && world.objects[instance.target].id == target
                    && world.objects[instance.affected].id == affected
            })
            .map(|instance| self.knowledge.apply(instance, &self.state))
            .find(|(_, changes)| {
                destination.is_empty()
                    || changes.iter().any(|change| {
                        change
                            .placement
                            .related_object()
                            .is_some_and(|object| world.objects[object].id == destination)
                    })
            });
        let Some((next, changes)) = matching else {
            return outcome::REJECTED;
        };
        if self.fail_actions.contains(&label) {
            return outcome::FAILED;
        }
        // People told to let the robot through step aside (where to, from where it asks).
        let at = Point::new(request.at[0], request.at[1]);
        let stepped: Vec<(usize, Pose)> = changes
            .iter()
            .filter(|change| {
                change.placement == Placement::Removed && world.objects[change.object].label == "person"
            })
            .filter_map(|change| {
                step_aside_place(world, &self.state, change.object, at, &mut self.step_aside)
                    .map(|place| (change.object, place))
            })
            .collect();
        let Ok(frame) = objects_frame(world, &next, Header::default(), self.revision + 1) else {
            return outcome::FAILED;
        };
        let Ok(mut rebased) = world_with_objects(world, frame.validated().unwrap_or(&[])) else {
            return outcome::FAILED;
        };
        for (object, place) in stepped {
            let person = &mut rebased.objects[object];
            person.pose = place;
            person.removed = false;
            person.seated_on = None;
            person.inside = None;
        }
        self.state = rebased.initial_state();
        self.current = rebased;
        self.sim = SimScene::from_world(&self.current);
        self.revision += 1;
        outcome::SUCCEEDED
    }

    /// The persons the camera at `pose_map_camera` recognises, with noisy confidences.
    pub fn persons(&mut self, stamp_ns: u64, pose_map_camera: Pose2) -> PersonsFrame {
        let mut frame = PersonsFrame {
            header: Header { stamp_ns, seq: 0 },
            ..PersonsFrame::default()
        };
        let camera = poses::point(pose_map_camera.position);
        let mut count = 0;
        for (index, object) in self.current.objects.iter().enumerate() {
            if object.label != "person" || count == MAX_PERSONS {
                continue;
            }
            let distance = (object.pose.position - camera).norm();
            if distance > CAMERA_RANGE {
                continue;
            }
            let person = Pose::new(object.pose.position.x, object.pose.position.y, object.pose.yaw);
            let quality = self.sensing.image_at(&person, &camera).clamp(0.0, 1.0);
            let entry = &mut frame.persons[count];
            entry.detection_id = index as u32;
            for (joint, (wire, height)) in entry.joints.iter_mut().zip(JOINT_HEIGHTS).enumerate() {
                let noise = 0.05 * self.rng.next_gaussian();
                // Legs are mostly hidden under the table: a third of the confidence.
                let visibility = if (9..=14).contains(&joint) || joint >= 19 {
                    0.33
                } else {
                    1.0
                };
                *wire = JointWire {
                    position_map: [
                        (object.pose.position.x + 0.02 * self.rng.next_gaussian()) as f32,
                        (object.pose.position.y + 0.02 * self.rng.next_gaussian()) as f32,
                        height,
                    ],
                    confidence: ((quality * visibility) * (1.0 + noise)).clamp(0.0, 1.0) as f32,
                };
            }
            count += 1;
        }
        frame.count = count as u32;
        frame
    }
}

/// Runs the simulated world until SIGINT / SIGTERM; refused while another live simulated world
/// serves the same robot under `ipc`.
pub fn run(args: &SimWorldOptions, ipc: &IpcRoot) -> Result<(), ProcessError> {
    let _span = tracing::info_span!("sim-world", robot = %args.robot).entered();
    let scenario = planner::scenario::load_scenario(&args.scenario).map_err(LoadError::from)?;
    let knowledge = crate::onboard::knowledge_of(&scenario).map_err(LoadError::from)?;
    os::install_termination_handler();
    let ports = Ports::for_role(ipc, &args.robot, Role::SimWorld)?;
    let mut scan_out = ports.publisher::<Scan>()?;
    let mut persons_out = ports.publisher::<Persons>()?;
    let mut objects_out = ports.publisher::<Objects>()?;
    let mut results_out = ports.publisher::<HriResults>()?;
    let requests = ports.subscriber::<HriRequests>()?;
    let poses = ports.subscriber::<crate::transport::Pose>()?;

    let mut world = WorldSimulator::new(scenario.clone(), knowledge, args.seed, args.fail_actions.clone());
    let mut laser = Laser::new(LaserConfig {
        noise: Some(RangeNoise {
            sigma: 0.01,
            seed: args.seed,
        }),
        mount: args.laser_mount,
        ..LaserConfig::hokuyo_1081()
    });
    let start = os::monotonic_ns();
    let robot = scenario.robot.pose;
    let mut pose_frame = poses::frame(poses::pose2(&robot), 0);
    let tick_ns = 10_000_000; // 100 Hz scheduler; each output keeps its own rate
    let scan_period = (1e9 / args.scan_hz) as u64;
    let persons_period = (1e9 / args.persons_hz) as u64;
    let (mut next_scan, mut next_persons, mut next_objects) = (start, start, start);
    let mut pending: Vec<(u64, HriRequest)> = Vec::new();
    let mut scan = ScanFrame::default();
    let mut deadline = start;
    tracing::info!("{} ready", scenario.name);
    while !os::termination_requested() {
        deadline += tick_ns;
        os::sleep_until_ns(deadline);
        let now = os::monotonic_ns();
        poses.latest(&mut pose_frame)?;
        let Ok(pose) = poses::from_frame(&pose_frame) else {
            continue;
        };
        let mut cancelled: Vec<HriRequest> = Vec::new();
        requests.drain(|request| {
            if request.action.validated("action") == Ok(CANCEL_ACTION) {
                // The runtime stopped this action (its task was preempted or cancelled): it
                // never takes effect, and its result says so.
                if let Some(index) = pending
                    .iter()
                    .position(|(_, p)| p.request_id == request.request_id)
                {
                    cancelled.push(pending.remove(index).1);
                }
            } else {
                pending.push((now + (args.action_delay * 1e9) as u64, *request));
            }
        })?;
        for request in cancelled {
            tracing::info!(
                "{} on {} → cancelled",
                request.action.validated("action").unwrap_or("?"),
                request.target.validated("target").unwrap_or("?"),
            );
            results_out.publish(HriResult {
                header: Header {
                    stamp_ns: now,
                    seq: 0,
                },
                request_id: request.request_id,
                outcome: outcome::CANCELLED,
                reserved: [0; 7],
            })?;
        }
        let mut changed = false;
        while let Some(index) = pending.iter().position(|(due, _)| *due <= now) {
            let (_, request) = pending.remove(index);
            let result = world.execute(&request);
            let action = request.action.validated("action").unwrap_or("?");
            tracing::info!(
                "{action} on {} → {}",
                request.target.validated("target").unwrap_or("?"),
                match result {
                    outcome::SUCCEEDED => "done",
                    outcome::FAILED => "failed",
                    _ => "rejected",
                }
            );
            changed |= result == outcome::SUCCEEDED;
            results_out.publish(HriResult {
                header: Header {
                    stamp_ns: now,
                    seq: 0,
                },
                request_id: request.request_id,
                outcome: result,
                reserved: [0; 7],
            })?;
        }
        if changed || now >= next_objects {
            objects_out.publish(world.objects(now))?;
            next_objects = now + 1_000_000_000;
        }
        if now >= next_scan {
            laser.measure(world.scene(), (now - start) as f64 * 1e-9, pose);
            let config = laser.config();
            let ranges = laser.ranges();
            let count = ranges.len().min(MAX_RANGES);
            scan.header = Header {
                stamp_ns: now,
                seq: 0,
            };
            scan.angle_min = config.angle_min as f32;
            scan.angle_increment = config.angle_increment as f32;
            scan.range_min = config.range_min as f32;
            scan.range_max = config.range_max as f32;
            scan.count = count as u32;
            scan.ranges[..count].copy_from_slice(&ranges[..count]);
            scan_out.publish(scan)?;
            next_scan += scan_period;
        }
        if now >= next_persons {
            let camera = crate::onboard::perception::camera_pose(pose, args.camera_mount);
            persons_out.publish(world.persons(now, camera))?;
            next_persons += persons_period;
        }
    }
    tracing::info!("stopping");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::exp2;
    use perception_bridge::wire::WireName;

    fn request(label: &str, target: &str) -> HriRequest {
        HriRequest {
            action: WireName::new(label).unwrap(),
            target: WireName::new(target).unwrap(),
            affected: WireName::new(target).unwrap(),
            ..HriRequest::default()
        }
    }

    #[test]
    fn an_allowed_action_changes_the_world_and_an_unknown_one_is_rejected() {
        let scenario = exp2();
        let knowledge = Knowledge::astron();
        let mut world = WorldSimulator::new(scenario.clone(), knowledge.clone(), 1, Vec::new());
        let instance = knowledge.instances(&scenario, &scenario.initial_state())[0].clone();
        let label = knowledge.actions[instance.action].label.clone();
        let target = scenario.objects[instance.target].id.clone();
        let before = world.objects(0).count;
        assert_eq!(world.execute(&request("teleport", &target)), outcome::REJECTED);
        assert_eq!(world.execute(&request(&label, &target)), outcome::SUCCEEDED);
        assert_ne!(world.current(), &scenario);
        assert!(world.objects(0).revision > 1);
        assert!(world.objects(0).count <= before);
    }

    #[test]
    fn a_configured_failure_leaves_the_world_unchanged() {
        let scenario = exp2();
        let knowledge = Knowledge::astron();
        let instance = knowledge.instances(&scenario, &scenario.initial_state())[0].clone();
        let label = knowledge.actions[instance.action].label.clone();
        let target = scenario.objects[instance.target].id.clone();
        let mut world = WorldSimulator::new(scenario.clone(), knowledge, 1, vec![label.clone()]);
        assert_eq!(world.execute(&request(&label, &target)), outcome::FAILED);
        assert_eq!(world.state(), &scenario.initial_state());
    }

    /// exp2's person1 stands in the gap between table2 and table3; asked from the south to let
    /// the robot through (speech1), they step aside to a free place off the robot's way north,
    /// the same place for the same seed, and stay in the map, the laser's world and the
    /// semantic map there.
    #[test]
    fn a_person_asked_to_let_the_robot_through_steps_aside_to_a_free_place() {
        use crate::sim::step_aside::{CORRIDOR_BEYOND, STEP_CLEARANCE, STEP_DISTANCES};
        use perception_bridge::wire::relation_kind;
        use planner::geometry::{CollisionWorld, Point};
        let scenario = exp2();
        let knowledge = Knowledge::astron();
        let person = scenario.object_index("person1").unwrap();
        let instance = knowledge
            .instances(&scenario, &scenario.initial_state())
            .into_iter()
            .find(|i| i.target == person && knowledge.actions[i.action].label == "speech1")
            .expect("exp2 may ask person1 to let the robot through");
        let before = scenario.objects[person].pose.position;
        let at = Point::new(before.x, before.y - 0.6);
        let mut ask = request("speech1", "person1");
        ask.affected = WireName::new(&scenario.objects[instance.affected].id).unwrap();
        ask.at = [at.x, at.y];
        let place = |seed: u64| {
            let mut world = WorldSimulator::new(scenario.clone(), knowledge.clone(), seed, Vec::new());
            assert_eq!(world.execute(&ask), outcome::SUCCEEDED);
            world
        };
        let world = place(7);
        let moved = &world.current().objects[person];
        assert!(!moved.removed, "the person did not vanish");
        assert_eq!(world.state().placements[person], Placement::Free);
        let after = moved.pose.position;
        let distance = (after - before).norm();
        assert!(
            (STEP_DISTANCES[0] - 1e-9..=STEP_DISTANCES[5] + 1e-9).contains(&distance),
            "stepped {distance} m"
        );
        // Clear of every obstacle and of the robot's way (from where it asked, on through).
        let radius = 0.25;
        let others = CollisionWorld::new(
            scenario.map,
            world
                .current()
                .obstacles(world.state(), |object| object == person),
        );
        assert!(others.point_free(&after, radius + STEP_CLEARANCE));
        let end = before + (before - at) / (before - at).norm() * CORRIDOR_BEYOND;
        let along = (end - at).normalize();
        let t = (after - at).dot(&along).clamp(0.0, (end - at).norm());
        let off_way = (after - (at + along * t)).norm();
        assert!(
            off_way >= scenario.robot.radius() + radius + STEP_CLEARANCE,
            "{off_way} m off the way"
        );
        // Seen where they stand: semantic map and laser.
        let frame = world.objects(0);
        let wire = &frame.validated().unwrap()[person];
        assert_eq!(wire.relation, relation_kind::NONE);
        assert_eq!([wire.pose[0], wire.pose[1]], [after.x, after.y]);
        let obstacle = world
            .scene()
            .obstacles
            .iter()
            .find(|o| o.name == "person1")
            .unwrap();
        assert_eq!(obstacle.pose.position.x, after.x);
        // Deterministic under the seed.
        assert_eq!(place(7).current().objects[person].pose, moved.pose);
    }

    #[test]
    fn persons_facing_the_camera_at_about_a_metre_are_seen_best() {
        let scenario = exp2();
        let mut world = WorldSimulator::new(scenario.clone(), Knowledge::astron(), 1, Vec::new());
        let person = scenario.objects.iter().find(|o| o.label == "person").unwrap();
        let front = Pose2::new(
            person.pose.position.x + 1.1 * person.pose.yaw.cos(),
            person.pose.position.y + 1.1 * person.pose.yaw.sin(),
            0.0,
        );
        let far = Pose2::new(
            person.pose.position.x + 4.0 * person.pose.yaw.cos(),
            person.pose.position.y + 4.0 * person.pose.yaw.sin(),
            0.0,
        );
        let mean = |frame: &PersonsFrame| {
            let p = &frame.persons[0];
            p.joints.iter().map(|j| f64::from(j.confidence)).sum::<f64>() / JOINTS as f64
        };
        let near_frame = world.persons(0, front);
        let far_frame = world.persons(0, far);
        assert!(near_frame.validated().is_ok());
        assert!(mean(&near_frame) > mean(&far_frame));
    }
}
