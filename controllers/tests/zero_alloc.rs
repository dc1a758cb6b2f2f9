//! Proves that the control path does not allocate: a counting global allocator wraps the
//! system allocator, and 2 000 ticks of follower, safety stop, freshness check, limiter and gaze
//! (on a café scan and on a worst-case cluttered scan, through following, avoiding, arriving and
//! getting stuck) must not allocate once.
//!
//! This is its own test binary with `harness = false`, so the global allocator counts only this
//! program's single thread and affects no other test.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use controllers::follower::{FollowerInput, FollowerParams, FollowerStatus, FuzzyPotentialFollower};
use controllers::gaze::{gaze_point, GazeController, GazeParams, GazeTarget};
use controllers::limits::{VelocityCommand, VelocityLimiter, VelocityLimits};
use controllers::math::{Pose2, Vec2};
use controllers::safety::{InputFreshness, SafetyStop, SafetyStopParams};
use controllers::scan::LaserScan;
use controllers::time::Stamp;

#[path = "../benches/support/cafe_scan.rs"]
mod cafe_scan;

struct CountingAllocator;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards every call to the system allocator unchanged; only counts.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

fn main() {
    let cafe = cafe_scan::cafe_ranges();
    let cluttered = cafe_scan::cluttered_ranges();
    let path = [Vec2::new(1.5, 2.0), Vec2::new(2.4, 2.0), Vec2::new(3.0, 3.0)];
    let known = [Vec2::new(2.0, 2.6), Vec2::new(0.5, 0.5)];
    let people = [
        GazeTarget {
            point: Vec2::new(2.0, 1.0),
            reliability: 0.4,
        },
        GazeTarget {
            point: Vec2::new(3.0, -1.0),
            reliability: 0.0,
        },
    ];

    let mut follower = FuzzyPotentialFollower::new(FollowerParams::default());
    follower.set_path(&path, Some(0.5)).unwrap();
    let stop = SafetyStop::new(SafetyStopParams::default());
    let freshness = InputFreshness::default();
    let mut limiter = VelocityLimiter::new(VelocityLimits::default());
    let mut gaze = GazeController::new(GazeParams::default());
    let mut velocity = VelocityCommand::ZERO;
    let mut statuses = [0usize; 3];

    let before = ALLOCATIONS.load(Ordering::Relaxed);
    for tick in 0..2_000u64 {
        let now = Stamp::from_nanos(tick * 50_000_000);
        let ranges = if tick % 3 == 0 { &cluttered } else { &cafe };
        let scan = LaserScan {
            angle_min: cafe_scan::ANGLE_MIN,
            angle_increment: cafe_scan::ANGLE_INCREMENT,
            range_min: 0.05,
            range_max: 30.0,
            ranges,
        };
        // Walk the robot along the path and finally park it at the end.
        let along = (tick as f64 * 0.002).min(1.0);
        let pose = Pose2::new(1.5 + 1.5 * along, 2.0 + along, 0.5 * along);
        let fresh = freshness.check(now, now, now).is_ok();
        let output = follower
            .step(&FollowerInput {
                now,
                pose_map_robot: pose,
                velocity,
                scan,
                known_obstacles_map: &known,
            })
            .unwrap();
        statuses[match output.status {
            FollowerStatus::Following => 0,
            FollowerStatus::Arrived => 1,
            FollowerStatus::Stuck { .. } => 2,
        }] += 1;
        let (command, _) = stop.apply(&scan, output.command);
        let command = if fresh { command } else { VelocityCommand::ZERO };
        velocity = limiter.limit(command, velocity, now);
        let target = gaze_point(&people).map(|p| pose.to_local(p));
        std::hint::black_box(gaze.step(now, target));
    }
    let allocations = ALLOCATIONS.load(Ordering::Relaxed) - before;

    // The loop must have exercised more than plain following.
    assert!(statuses[0] > 0, "never followed: {statuses:?}");
    assert!(
        statuses[1] + statuses[2] > 0,
        "never arrived or got stuck: {statuses:?}"
    );
    assert_eq!(
        allocations, 0,
        "the control path allocated {allocations} times in 2000 ticks"
    );
    println!("zero_alloc: 2000 ticks, 0 allocations, statuses (following, arrived, stuck) = {statuses:?}");
    println!("zero_alloc: 1 passed, 0 failed");
}
