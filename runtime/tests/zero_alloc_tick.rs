//! The control tick's parts allocate nothing after warm-up: draining iceoryx2 samples,
//! validating frames, the executor's tick (follower, safety, freshness), the `runtime/plan`
//! frame (filled in place, published from its box) and the loop statistics. A counting global allocator counts every allocation of this test binary; the
//! test holds the only thread that does work while it counts.
//!
//! One exception, counted separately: iceoryx2 0.10 allocates one small block per loaned
//! sample (the sample's shared-state `Arc`, `ChunkMutSharedState::new`), so every publish
//! costs exactly one allocation inside the library. The test pins that figure, so a change
//! either way is noticed.

// A global allocator is an unsafe trait; this test binary is its only user.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use controllers::limits::VelocityLimits;
use controllers::math::Pose2;
use controllers::scan::LaserScan;
use perception_bridge::convert::objects_frame;
use perception_bridge::wire::{CmdVel, Header, PoseFrame, ScanFrame, WireName};
use planner::knowledge::Knowledge;
use runtime::onboard::executor::{Executor, ExecutorParams, TickInput};
use runtime::onboard::loop_stats::LoopStats;
use runtime::onboard::plan_output::PlanOutput;
use runtime::onboard::worker::{plan, PlanRequest, ReplanReason, MAX_EXCLUDED};
use runtime::transport::{CmdVelTopic, IpcRoot, PlanTopic, Ports, Pose, Scan};

struct CountingAllocator;

static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: forwards the caller's layout to the system allocator unchanged.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` was allocated by `alloc` above with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: as for `alloc` and `dealloc`.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn a_control_tick_allocates_nothing_after_warm_up() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../fixtures/scenarios/astron-exp2.json"
    );
    let world = planner::scenario::load_scenario(std::path::Path::new(path)).unwrap();
    let knowledge = Arc::new(Knowledge::astron());
    let start = world.robot.pose;
    let response = plan(
        &world,
        &knowledge,
        &PlanRequest {
            id: 1,
            reason: ReplanReason::Start,
            objects: objects_frame(&world, &world.initial_state(), Header::default(), 1).unwrap(),
            pose_map_robot: start,
            excluded: [WireName::EMPTY; MAX_EXCLUDED],
            task: None,
        },
    );
    let mut executor = Executor::new(
        knowledge.clone(),
        ExecutorParams::for_robot(world.robot.radius(), VelocityLimits::default()),
    );
    assert!(executor.adopt(response));

    let robot = format!("zeroalloc{}", std::process::id());
    let ports = Ports::new(&IpcRoot::resolve(None).unwrap(), &robot, "zero-alloc").unwrap();
    let mut scan_out = ports.publisher::<Scan>().unwrap();
    let scan_in = ports.subscriber::<Scan>().unwrap();
    let mut pose_out = ports.publisher::<Pose>().unwrap();
    let pose_in = ports.subscriber::<Pose>().unwrap();
    let mut cmd_out = ports.publisher::<CmdVelTopic>().unwrap();
    let mut plan_out = ports.publisher::<PlanTopic>().unwrap();
    let mut plan_output = PlanOutput::new();
    let (mut plans_published, mut paths_published) = (0u64, 0u64);
    let mut scan_frame = Box::new(ScanFrame {
        angle_min: -2.35,
        angle_increment: 4.7 / 1080.0,
        range_min: 0.05,
        range_max: 10.0,
        count: 1081,
        ..ScanFrame::default()
    });
    scan_frame.ranges[..1081].fill(3.0);
    let mut scan_slot = Box::new(ScanFrame::default());
    let mut pose_slot = PoseFrame::default();
    let mut stats = LoopStats::new();
    let mut pose = Pose2::new(start.position.x, start.position.y, start.yaw);

    let mut in_publish = 0u64;
    let mut publishes = 0u64;
    let counted = |in_publish: &mut u64, publishes: &mut u64, publish: &mut dyn FnMut()| {
        let before = ALLOCATIONS.load(Ordering::SeqCst);
        publish();
        *in_publish += ALLOCATIONS.load(Ordering::SeqCst) - before;
        *publishes += 1;
    };
    let mut tick = |k: u64, in_publish: &mut u64, publishes: &mut u64| {
        let now = 1_000_000_000 + k * 50_000_000;
        scan_frame.header.stamp_ns = now;
        counted(in_publish, publishes, &mut || {
            scan_out.publish(*scan_frame).unwrap();
        });
        let pose_now = pose;
        counted(in_publish, publishes, &mut || {
            pose_out
                .publish(PoseFrame {
                    header: Header {
                        stamp_ns: now,
                        seq: 0,
                    },
                    x: pose_now.position.x,
                    y: pose_now.position.y,
                    yaw: pose_now.yaw,
                })
                .unwrap();
        });
        scan_in.latest(&mut scan_slot).unwrap();
        pose_in.latest(&mut pose_slot).unwrap();
        let ranges = scan_slot.validated().unwrap();
        let (x, y, yaw) = pose_slot.validated().unwrap();
        let output = executor.tick(&TickInput {
            now_ns: now,
            pose_map_robot: Pose2::new(x, y, yaw),
            pose_stamp_ns: now,
            scan: LaserScan {
                angle_min: f64::from(scan_slot.angle_min),
                angle_increment: f64::from(scan_slot.angle_increment),
                range_min: f64::from(scan_slot.range_min),
                range_max: f64::from(scan_slot.range_max),
                ranges,
            },
            scan_stamp_ns: now,
            hri_result: None,
        });
        counted(in_publish, publishes, &mut || {
            cmd_out
                .publish(CmdVel {
                    header: Header {
                        stamp_ns: now,
                        seq: 0,
                    },
                    vx: output.command.vx,
                    wz: output.command.wz,
                })
                .unwrap();
        });
        if let Some(plan) = plan_output.due(now, Some(1), &executor, Some(pose.position)) {
            plans_published += 1;
            paths_published += u64::from(plan.count > 0);
            counted(in_publish, publishes, &mut || {
                plan_out.publish_from(plan).unwrap();
            });
        }
        stats.record(Some(50_000_000), 1_000, 100_000, false);
        pose = runtime::sim::kinematics::integrate(pose, output.command, 0.05);
        output.command.vx
    };

    for k in 0..10 {
        tick(k, &mut in_publish, &mut publishes);
    }
    (in_publish, publishes) = (0, 0);
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    let mut moved = 0.0;
    for k in 10..210 {
        moved += tick(k, &mut in_publish, &mut publishes);
    }
    let allocations = ALLOCATIONS.load(Ordering::SeqCst) - before;
    assert!(moved > 0.0, "the executor drove during the counted ticks");
    // 10 s of ticks: the plan at least once a second (and on each new step), with a path
    // while a movement runs (an action step's, which waits for its result here, is empty).
    assert!(plans_published >= 10, "{plans_published} plans published");
    assert!(paths_published >= 1, "{paths_published} paths published");
    assert_eq!(
        allocations - in_publish,
        0,
        "our allocations in 200 control ticks"
    );
    assert_eq!(
        in_publish, publishes,
        "iceoryx2 0.10: one allocation per loaned sample"
    );
    copying_the_approach_field_for_a_viewer_allocates_nothing();
}

/// Part of the test above (one test in this binary: the counter is process-wide): the loop's
/// side of the viewer's field copy (`onboard::field_tap`).
fn copying_the_approach_field_for_a_viewer_allocates_nothing() {
    use planner::mpf::approach::{ApproachParams, ApproachPlanner};
    use planner::mpf::sensing::SensingModel;
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../fixtures/scenarios/mpf-3.1.json");
    let world = planner::scenario::load_scenario(std::path::Path::new(path)).unwrap();
    let planner = ApproachPlanner::for_world(
        &world,
        &world.initial_state(),
        ApproachParams::default(),
        SensingModel::default(),
    )
    .unwrap();
    let (mut tap, feed) = runtime::onboard::field_tap::field_tap(640_000, 2.0);
    // Warm-up: the channels' first sends.
    tap.offer(0, planner.field());
    feed.give_back(feed.take().unwrap());
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    for k in 1..=100u64 {
        tap.offer(k * 600_000_000, planner.field());
        if k % 3 != 0 {
            // The viewer takes most copies and gives them back; the others wait in the channel.
            if let Some(snapshot) = feed.take() {
                feed.give_back(snapshot);
            }
        }
    }
    assert_eq!(
        ALLOCATIONS.load(Ordering::SeqCst) - before,
        0,
        "the loop's side of the tap allocated"
    );
}
