//! `astron run --config C`: the onboard runtime.
//!
//! One fixed-rate control loop (this thread) and one action-graph worker thread
//! ([`crate::worker`]). Each control tick:
//!
//! 1. sleeps to the next absolute deadline on the monotonic clock (optionally spinning the
//!    last `spin_us`), and records period, wake latency, overruns and skipped periods;
//! 2. drains the subscribers, newest value wins; a frame with a non-finite or out-of-range
//!    number is rejected, counted per topic, and the last good value kept;
//! 3. on a planning tick (10 Hz): advances the person tracker (reliability decay, eq. 4.2),
//!    publishes the gaze target (eq. 4.13), and compares the semantic map with the one last
//!    planned in: an object that appeared, vanished or moved beyond `replan.object_moved`
//!    sends a new world snapshot to the worker;
//!    For an `approach` task (§4.6) the planning tick instead updates the multimodal potential
//!    field from the tracked people, takes its minimum as the destination and plans the grid
//!    A* path to it, which the executor follows;
//! 4. runs the executor ([`crate::executor`]) and publishes `base/cmd_vel`;
//! 5. once a second: `runtime/status` and one log line with the loop's histograms.
//!
//! The loop never waits for the worker, never allocates per tick after warm-up (a plan's
//! adoption allocates once), and stops the robot when its pose or scan goes stale. A base
//! driver that stops publishing odometry is reported; the base itself stops on its own
//! watchdog when the runtime dies.

use std::io::Write as _;
use std::path::PathBuf;
use std::sync::Arc;

use anyhow::Context as _;
use controllers::gaze::{gaze_point, GazeTarget};
use controllers::limits::VelocityLimits;
use controllers::math::{Pose2, Vec2};
use controllers::safety::InputFreshness;
use controllers::scan::LaserScan;
use perception_bridge::convert::person_observation;
use perception_bridge::tracking::{PersonObservation, PersonTracker, TrackerParams, MAX_TRACKS};
use perception_bridge::wire::{
    executor_state, CmdVel, Gaze, Header, HriResult, ObjectWire, ObjectsFrame, Odometry, PersonsFrame,
    PoseFrame, RuntimeStatus, ScanFrame, WireName, MAX_STATUS_PEOPLE,
};
use planner::knowledge::{load_knowledge, Knowledge};
use planner::mpf::approach::{ApproachParams, ApproachPlanner, DestinationKind};
use planner::mpf::field::PersonEstimate;
use planner::mpf::sensing::SensingModel;
use planner::world::{KnowledgeChoice, World};
use serde::Serialize;

use crate::config::RuntimeConfig;
use crate::executor::{Executor, ExecutorEvent, ExecutorParams, ExecutorState, TickInput};
use crate::ipc::{
    CmdVelTopic, GazeTopic, HriRequests, HriResults, Objects, Odom, Persons, Ports, Pose, Scan, Status,
};
use crate::loop_stats::{summary, LoopStats};
use crate::os;
use crate::worker::{PlanRequest, ReplanReason, WorkerHandle};

/// Command-line options of `astron run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// Runtime configuration (TOML, DESIGN.md §4).
    #[arg(long)]
    pub config: PathBuf,
    /// Write what was executed (steps, outcomes, times) as JSON to this file on exit.
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
}

/// The knowledge a scenario asks for.
pub fn knowledge_of(world: &World) -> anyhow::Result<Knowledge> {
    Ok(match &world.knowledge {
        KnowledgeChoice::Astron => Knowledge::astron(),
        KnowledgeChoice::Wdag => Knowledge::wdag(),
        KnowledgeChoice::File(path) => load_knowledge(path)?,
    })
}

/// One executed step, for the run report.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ExecutedStep {
    /// Seconds since the loop started.
    pub time: f64,
    /// `movement` or the action's label.
    pub label: String,
    /// The action's target (actions only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub target: Option<String>,
    /// `succeeded`, `failed`, `timed out`, `arrived`.
    pub outcome: String,
}

/// What a run did, written with `--report`.
#[derive(Debug, Clone, Serialize, Default)]
pub struct RunReport {
    /// True when the task was done.
    pub done: bool,
    /// Steps in execution order.
    pub steps: Vec<ExecutedStep>,
    /// Plans received from the worker, with their planning time in milliseconds.
    pub plans: Vec<f64>,
    /// Fallbacks to another strategy after a failure.
    pub fallbacks: u64,
    /// Rejected frames per topic: persons, scan, pose, objects, odom, hri.
    pub rejected: [u64; 6],
    /// Loop statistics at the end.
    pub loop_stats: String,
    /// Times the base driver went missing (no odometry within `timeouts.odom`).
    pub base_driver_losses: u64,
    /// The robot's last pose, map frame: x, y, yaw.
    pub final_pose: Option<[f64; 3]>,
    /// Recognition reliability of each tracked person at the end.
    pub reliabilities: Vec<f64>,
    /// Potential-field planning ticks (approach tasks): p50 / p99 / max, microseconds.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub field_tick_us: Option<[f64; 3]>,
}

const REJECT_PERSONS: usize = 0;
const REJECT_SCAN: usize = 1;
const REJECT_POSE: usize = 2;
const REJECT_OBJECTS: usize = 3;
const REJECT_ODOM: usize = 4;
const REJECT_HRI: usize = 5;

/// True when `new` differs from `old` by an object that appeared, vanished or moved farther
/// than `threshold` metres. Does not allocate.
pub fn world_changed(old: &[ObjectWire], new: &[ObjectWire], threshold: f64) -> bool {
    if old.len() != new.len() {
        return true;
    }
    new.iter()
        .any(|object| match old.iter().find(|o| o.id == object.id) {
            None => true,
            Some(before) => {
                let (dx, dy) = (object.pose[0] - before.pose[0], object.pose[1] - before.pose[1]);
                dx.hypot(dy) > threshold
                    || object.relation != before.relation
                    || object.shape_kind != before.shape_kind
            }
        })
}

/// Runs the onboard runtime until the task is done (with `exit_when_done`) or SIGINT /
/// SIGTERM; returns whether the task was done.
pub fn run(args: &RunArgs) -> anyhow::Result<bool> {
    let config = RuntimeConfig::load(&args.config)?;
    let template = planner::scenario::load_scenario(&config.scenario)
        .with_context(|| format!("{}: scenario", args.config.display()))?;
    let knowledge = Arc::new(knowledge_of(&template)?);
    os::install_termination_handler();

    if config.control.lock_memory {
        if let Err(error) = os::lock_memory() {
            eprintln!("runtime: warning: memory not locked ({error}); running without (raise RLIMIT_MEMLOCK or grant CAP_IPC_LOCK)");
        }
    }
    if config.control.realtime_priority > 0 {
        if let Err(error) = os::set_realtime_priority(config.control.realtime_priority) {
            eprintln!(
                "runtime: warning: SCHED_FIFO {} not granted ({error}); running as {} (raise RLIMIT_RTPRIO or grant CAP_SYS_NICE)",
                config.control.realtime_priority,
                os::scheduling_policy()
            );
        }
    }

    let ports = Ports::new(&config.robot, "astron-runtime")?;
    if ports.dead_nodes_cleaned() > 0 {
        eprintln!(
            "runtime: removed the resources of {} dead node(s)",
            ports.dead_nodes_cleaned()
        );
    }
    let pose_in = ports.subscriber::<Pose>()?;
    let scan_in = ports.subscriber::<Scan>()?;
    let persons_in = ports.subscriber::<Persons>()?;
    let objects_in = ports.subscriber::<Objects>()?;
    let odom_in = ports.subscriber::<Odom>()?;
    let results_in = ports.subscriber::<HriResults>()?;
    let mut cmd_out = ports.publisher::<CmdVelTopic>()?;
    let mut gaze_out = ports.publisher::<GazeTopic>()?;
    let mut status_out = ports.publisher::<Status>()?;
    let mut requests_out = ports.publisher::<HriRequests>()?;

    let worker = WorkerHandle::spawn(template.clone(), knowledge.clone())?;
    let limits = VelocityLimits {
        max_vx: config.limits.max_vx,
        max_wz: config.limits.max_wz,
        max_dt: 1.0 / config.control.rate_hz,
        ..VelocityLimits::default()
    };
    let mut params = ExecutorParams::for_robot(template.robot.radius(), limits);
    params.freshness = InputFreshness {
        max_scan_age: config.timeouts.scan,
        max_pose_age: config.timeouts.pose,
    };
    params.hri_timeout = config.timeouts.hri;
    let mut executor = Executor::new(knowledge.clone(), params);
    let tables: Vec<_> = template
        .objects
        .iter()
        .filter(|o| o.label == "table")
        .filter_map(|o| o.shape.map(|shape| (shape, o.pose)))
        .collect();
    let mut tracker = PersonTracker::new(TrackerParams::default(), &tables);
    // Approach tasks (§4.6): no action graph; the potential field plans the path each planning
    // tick from the people as recognised now.
    let mut approach = match &template.task.approach {
        Some(task) => {
            let planner = ApproachPlanner::for_world(
                &template,
                &template.initial_state(),
                ApproachParams::default(),
                SensingModel::default(),
            )
            .map_err(|error| anyhow::anyhow!("{}: approach planner: {error}", config.scenario.display()))?;
            executor.start_approach(&template);
            Some((planner, task.voice_importance))
        }
        None => None,
    };
    let mut estimates = [PersonEstimate {
        pose_map_person: planner::geometry::Pose::new(0.0, 0.0, 0.0),
        reliability: 0.0,
    }; MAX_TRACKS];
    let mut planning_ticks = hdrhistogram::Histogram::<u64>::new_with_bounds(1, 10_000_000_000, 3)?;

    // Latest good value of each input, and the raw slots the subscribers copy into.
    let (mut pose_raw, mut scan_raw, mut objects_raw, mut odom_raw) = (
        PoseFrame::default(),
        Box::new(ScanFrame::default()),
        Box::new(ObjectsFrame::default()),
        Odometry::default(),
    );
    let mut pose_good: Option<(Pose2, u64)> = None;
    let mut scan_good = Box::new(ScanFrame::default());
    let mut scan_good_valid = false;
    let mut objects_good = Box::new(ObjectsFrame::default());
    let mut objects_planned = Box::new(ObjectsFrame::default());
    let mut have_objects = false;
    let mut odom_stamp: Option<u64> = None;
    let mut base_present = false;
    let mut rejected = [0u64; 6];
    let mut observations = [PersonObservation {
        stamp_ns: 0,
        joints: [Default::default(); perception_bridge::tracking::JOINT_COUNT],
    }; MAX_TRACKS];
    let mut observation_results = [None; MAX_TRACKS];
    let mut gaze_targets = [GazeTarget {
        point: Vec2::ZERO,
        reliability: 0.0,
    }; MAX_TRACKS];

    let mut report = RunReport::default();
    let mut stats = LoopStats::new();
    let mut next_request_id = 1u64;
    let mut requested_first = false;
    let period_ns = (1e9 / config.control.rate_hz) as u64;
    let planning_every = (config.control.rate_hz / config.control.planning_rate_hz)
        .round()
        .max(1.0) as u64;
    let spin_ns = config.control.spin_us * 1000;
    let start = os::monotonic_ns();
    let mut deadline = start;
    let mut previous_wake: Option<u64> = None;
    let mut next_status = start;
    let mut done = false;
    let mut pending_result: Option<HriResult> = None;
    let mut approach_failures = 0u64;
    eprintln!(
        "runtime: {} at {} Hz (planning {} Hz), robot {:?}",
        template.name, config.control.rate_hz, config.control.planning_rate_hz, config.robot
    );

    while !os::termination_requested() {
        deadline += period_ns;
        os::wait_until_ns(deadline, spin_ns);
        let wake = os::monotonic_ns();
        let wake_latency = wake.saturating_sub(deadline);
        if wake_latency >= period_ns {
            // Missed whole periods: skip them, stay on the period grid.
            let skipped = wake_latency / period_ns;
            stats.skipped_periods += skipped;
            deadline += skipped * period_ns;
        }

        // 2. Inputs.
        // Every frame is checked (a bad one is counted even when a newer good one follows);
        // of the good ones the newest stamp wins, whichever publisher sent it.
        if take_newest(
            &pose_in,
            &mut pose_raw,
            |p| p.validated().is_ok(),
            &mut rejected[REJECT_POSE],
        )? {
            if let Ok((x, y, yaw)) = pose_raw.validated() {
                pose_good = Some((Pose2::new(x, y, yaw), pose_raw.header.stamp_ns));
            }
        }
        if take_newest(
            &scan_in,
            &mut scan_raw,
            |s| s.validated().is_ok(),
            &mut rejected[REJECT_SCAN],
        )? {
            *scan_good = *scan_raw;
            scan_good_valid = true;
        }
        if take_newest(
            &objects_in,
            &mut objects_raw,
            |o| o.validated().is_ok(),
            &mut rejected[REJECT_OBJECTS],
        )? {
            *objects_good = *objects_raw;
            have_objects = true;
        }
        let previous_odom_seq = odom_raw.header.seq;
        if take_newest(
            &odom_in,
            &mut odom_raw,
            |o| o.validated().is_ok(),
            &mut rejected[REJECT_ODOM],
        )? {
            // A new publisher numbers from 1 again: the driver was restarted, however quickly
            // (faster than the odometry timeout, which then never trips).
            if odom_raw.header.seq < previous_odom_seq {
                eprintln!("runtime: base driver restarted (odometry sequence reset)");
                report.base_driver_losses += 1;
            }
            odom_stamp = Some(wake);
        }
        let viewpoint = pose_good.map_or(template.robot.pose.position, |(pose, _)| {
            planner::geometry::Point::new(pose.position.x, pose.position.y)
        });
        persons_in.drain(|frame: &PersonsFrame| match frame.validated() {
            Ok(persons) => {
                let count = persons.len().min(MAX_TRACKS);
                for (slot, person) in observations.iter_mut().zip(persons) {
                    *slot = person_observation(person, frame.header.stamp_ns);
                }
                tracker.observe_frame(
                    &observations[..count],
                    &viewpoint,
                    &mut observation_results[..count],
                );
            }
            Err(_) => rejected[REJECT_PERSONS] += 1,
        })?;
        results_in.drain(|result: &HriResult| match result.validate() {
            Ok(()) => pending_result = Some(*result),
            Err(_) => rejected[REJECT_HRI] += 1,
        })?;

        let odom_fresh = odom_stamp.is_some_and(|stamp| wake - stamp <= (config.timeouts.odom * 1e9) as u64);
        if odom_fresh != base_present {
            if odom_fresh {
                eprintln!("runtime: base driver present");
            } else {
                eprintln!(
                    "runtime: base driver missing: no odometry for {} s",
                    config.timeouts.odom
                );
                report.base_driver_losses += 1;
            }
            base_present = odom_fresh;
        }

        // 3. Planning tick.
        let planning_tick = stats.ticks.is_multiple_of(planning_every);
        if planning_tick {
            tracker.advance(wake);
            let mut count = 0;
            for track in tracker.tracks() {
                if count < gaze_targets.len() {
                    gaze_targets[count] = GazeTarget {
                        point: Vec2::new(track.position_map.x, track.position_map.y),
                        reliability: track.reliability_at(wake),
                    };
                    count += 1;
                }
            }
            if let (Some(point), Some((pose, _))) = (gaze_point(&gaze_targets[..count]), pose_good) {
                let local = pose.to_local(point);
                gaze_out.publish(Gaze {
                    header: Header {
                        stamp_ns: wake,
                        seq: 0,
                    },
                    pan: local.y.atan2(local.x),
                    point_map: [point.x, point.y],
                })?;
            }
            if let (Some((planner, voice_importance)), Some((pose, _))) = (approach.as_mut(), pose_good) {
                let started = os::monotonic_ns();
                let count = tracker.estimates(wake, &mut estimates);
                let robot = planner::geometry::Point::new(pose.position.x, pose.position.y);
                match planner.plan(&estimates[..count], *voice_importance, robot) {
                    Ok(plan) => {
                        let recognised = plan.kind == DestinationKind::FieldMinimum;
                        executor.update_approach(planner.path(), recognised);
                    }
                    Err(_) => approach_failures += 1,
                }
                planning_ticks.saturating_record((os::monotonic_ns() - started).max(1));
            } else if let (true, Some((pose, _))) = (have_objects, pose_good) {
                let changed = !requested_first
                    || world_changed(
                        objects_planned.validated().unwrap_or(&[]),
                        objects_good.validated().unwrap_or(&[]),
                        config.replan.object_moved,
                    );
                if changed {
                    let reason = if requested_first {
                        ReplanReason::WorldChanged
                    } else {
                        ReplanReason::Start
                    };
                    worker.request(PlanRequest {
                        id: next_request_id,
                        reason,
                        objects: *objects_good,
                        pose_map_robot: [pose.position.x, pose.position.y, pose.yaw],
                        excluded: executor.failed_labels(),
                    });
                    next_request_id += 1;
                    *objects_planned = *objects_good;
                    requested_first = true;
                }
            }
        }

        // 4. Executor.
        if let Some(response) = worker.poll() {
            report.plans.push(response.planning_ms);
            let cost = response
                .result
                .as_ref()
                .ok()
                .and_then(|r| r.best_plan())
                .map(|p| p.cost);
            eprintln!(
                "runtime: plan {} ({:?}) in {:.1} ms, best cost {}",
                response.id,
                response.reason,
                response.planning_ms,
                cost.map_or("none".to_string(), |c| format!("{c:.2}"))
            );
            executor.adopt(response);
        }
        let (pose, pose_stamp) = pose_good.unwrap_or((Pose2::new(0.0, 0.0, 0.0), 0));
        let ranges: &[f32] = if scan_good_valid {
            &scan_good.ranges[..scan_good.count as usize]
        } else {
            &[]
        };
        let scan = LaserScan {
            angle_min: f64::from(scan_good.angle_min),
            angle_increment: f64::from(scan_good.angle_increment),
            range_min: f64::from(scan_good.range_min),
            range_max: f64::from(scan_good.range_max),
            ranges,
        };
        let output = executor.tick(&TickInput {
            now_ns: wake,
            pose_map_robot: pose,
            pose_stamp_ns: pose_stamp,
            scan,
            scan_stamp_ns: if scan_good_valid {
                scan_good.header.stamp_ns
            } else {
                0
            },
            hri_result: pending_result.take(),
        });
        cmd_out.publish(CmdVel {
            header: Header {
                stamp_ns: wake,
                seq: 0,
            },
            vx: output.command.vx,
            wz: output.command.wz,
        })?;
        if let Some(request) = output.request {
            requests_out.publish(request)?;
        }
        if output.replan {
            if let Some((pose, _)) = pose_good {
                executor.ignore_responses_before(next_request_id);
                worker.request(PlanRequest {
                    id: next_request_id,
                    reason: ReplanReason::ExecutorFailure,
                    objects: *objects_good,
                    pose_map_robot: [pose.position.x, pose.position.y, pose.yaw],
                    excluded: executor.failed_labels(),
                });
                next_request_id += 1;
            }
        }
        let time = (wake - start) as f64 * 1e-9;
        for event in output.events() {
            log_event(event, &executor, time, &mut report);
            done |= *event == ExecutorEvent::Done;
        }

        let finished = os::monotonic_ns();
        let overrun = finished > deadline + period_ns;
        stats.record_tick(
            previous_wake.map(|previous| wake - previous),
            wake_latency,
            finished - wake,
            overrun,
            planning_tick,
        );
        previous_wake = Some(wake);

        // 5. Status, once a second.
        if wake >= next_status || done {
            next_status = wake + os::NANOS_PER_SEC;
            let mut status = RuntimeStatus {
                header: Header {
                    stamp_ns: wake,
                    seq: 0,
                },
                ticks: stats.ticks,
                overruns: stats.overruns,
                skipped_periods: stats.skipped_periods,
                period: summary(&stats.period),
                wake_latency: summary(&stats.wake_latency),
                execution: summary(&stats.execution),
                rejected,
                executor_state: match executor.state() {
                    ExecutorState::WaitingForPlan => executor_state::WAITING_FOR_PLAN,
                    ExecutorState::Executing => executor_state::EXECUTING,
                    ExecutorState::Done => executor_state::DONE,
                    ExecutorState::Unreachable => executor_state::UNREACHABLE,
                },
                plans_received: report.plans.len() as u64,
                destination: executor.destination().unwrap_or([f64::NAN; 2]).map(|v| {
                    if v.is_finite() {
                        v
                    } else {
                        0.0
                    }
                }),
                ..RuntimeStatus::default()
            };
            if let Some((index, label)) = executor.current_step() {
                status.step_index = index as u32;
                status.step_label = WireName::new(label).unwrap_or(WireName::EMPTY);
            }
            for (slot, track) in status.reliabilities.iter_mut().zip(tracker.tracks()) {
                *slot = track.reliability_at(wake);
                status.people += 1;
            }
            status.people = status.people.min(MAX_STATUS_PEOPLE as u32);
            status_out.publish(status)?;
            let mut stderr = std::io::stderr().lock();
            let _ = write!(stderr, "runtime: t={time:.1}s {stats} | rejected {rejected:?}");
            if approach.is_some() {
                let planning = summary(&planning_ticks);
                let _ = write!(
                    stderr,
                    " | field+A* {:.0}/{:.0}/{:.0} µs, {} failed",
                    planning.p50_ns as f64 * 1e-3,
                    planning.p99_ns as f64 * 1e-3,
                    planning.max_ns as f64 * 1e-3,
                    approach_failures
                );
                for track in tracker.tracks() {
                    let _ = write!(stderr, " r={:.2}", track.reliability_at(wake));
                }
            }
            let _ = writeln!(stderr);
        }
        if done && config.exit_when_done {
            break;
        }
    }

    // Leave the base standing.
    cmd_out.publish(CmdVel {
        header: Header {
            stamp_ns: os::monotonic_ns(),
            seq: 0,
        },
        vx: 0.0,
        wz: 0.0,
    })?;
    report.done = done;
    report.rejected = rejected;
    report.final_pose = pose_good.map(|(pose, _)| [pose.position.x, pose.position.y, pose.yaw]);
    let end = os::monotonic_ns();
    report.reliabilities = tracker.tracks().map(|track| track.reliability_at(end)).collect();
    if approach.is_some() {
        let planning = summary(&planning_ticks);
        report.field_tick_us =
            Some([planning.p50_ns, planning.p99_ns, planning.max_ns].map(|ns| ns as f64 * 1e-3));
    }
    report.loop_stats = stats.log_line();
    eprintln!("runtime: stopping; {}", report.loop_stats);
    if let Some(path) = &args.report {
        std::fs::write(path, serde_json::to_string_pretty(&report)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(done)
}

/// Drains `subscriber`, counting frames `valid` refuses in `rejected`, and copies the good
/// frame with the newest stamp into `slot` if it is not older than what `slot` holds. Returns
/// whether `slot` changed. Does not allocate.
fn take_newest<T: crate::ipc::Topic>(
    subscriber: &crate::ipc::Subscriber<T>,
    slot: &mut T::Payload,
    valid: impl Fn(&T::Payload) -> bool,
    rejected: &mut u64,
) -> Result<bool, crate::ipc::IpcError> {
    use crate::ipc::Stamped as _;
    let mut changed = false;
    subscriber.drain(|frame| {
        if !valid(frame) {
            *rejected += 1;
        } else if frame.header().stamp_ns >= slot.header().stamp_ns {
            *slot = *frame;
            changed = true;
        }
    })?;
    Ok(changed)
}

fn log_event(event: &ExecutorEvent, executor: &Executor, time: f64, report: &mut RunReport) {
    let name = |n: &WireName| n.validated("name").unwrap_or("?").to_string();
    match event {
        ExecutorEvent::StepStarted { index } => {
            if let Some((_, label)) = executor.current_step() {
                eprintln!("runtime: t={time:.1}s step {index}: {label}");
            }
        }
        ExecutorEvent::Arrived { index } => {
            eprintln!("runtime: t={time:.1}s step {index}: movement arrived");
            report.steps.push(ExecutedStep {
                time,
                label: "movement".to_string(),
                target: None,
                outcome: "arrived".to_string(),
            });
        }
        ExecutorEvent::ActionSucceeded { label, target } => {
            eprintln!(
                "runtime: t={time:.1}s {} on {} succeeded",
                name(label),
                name(target)
            );
            report.steps.push(ExecutedStep {
                time,
                label: name(label),
                target: Some(name(target)),
                outcome: "succeeded".to_string(),
            });
        }
        ExecutorEvent::ActionFailed {
            label,
            target,
            fell_back,
            timed_out,
        } => {
            eprintln!(
                "runtime: t={time:.1}s {} on {} {}; {}",
                name(label),
                name(target),
                if *timed_out { "timed out" } else { "failed" },
                if *fell_back {
                    "falling back to the next-best strategy while re-planning"
                } else {
                    "holding still while re-planning"
                }
            );
            if *fell_back {
                report.fallbacks += 1;
            }
            report.steps.push(ExecutedStep {
                time,
                label: name(label),
                target: Some(name(target)),
                outcome: if *timed_out { "timed out" } else { "failed" }.to_string(),
            });
        }
        ExecutorEvent::Stuck => {
            let end = executor.destination().unwrap_or([f64::NAN; 2]);
            eprintln!(
                "runtime: t={time:.1}s follower stuck short of ({:.2}, {:.2}); re-planning",
                end[0], end[1]
            );
        }
        ExecutorEvent::Done => eprintln!("runtime: t={time:.1}s task done"),
    }
}
