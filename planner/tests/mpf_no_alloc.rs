//! A planning tick of the multimodal potential field does not allocate after warm-up: a counting
//! global allocator counts the allocations this thread makes during 200 ticks with changing
//! reliabilities, moving people, a changing number of people and nobody recognised.
#![allow(unsafe_code)]

#[path = "support/mpf_scene.rs"]
mod mpf_scene;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

use planner::geometry::Vector;
use planner::mpf::astar::PathSearch;

struct CountingAllocator;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}

// SAFETY: every method forwards to the system allocator unchanged; the counter only reads a
// thread-local flag (const-initialised, so reading it never allocates) and bumps an atomic.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: the caller's contract for `alloc` is passed on unchanged.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `System.alloc` with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: the caller's contract for `realloc` is passed on unchanged.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn planning_tick_does_not_allocate_after_warm_up() {
    let mut scene = mpf_scene::cafe_scene(16, 8);
    let mut people = scene.people.clone();
    let voice_importance = 0.9;
    // Warm-up: the first tick fills every stencil once. It searches with the octile distance,
    // so the ring bound's buffers must have been reserved when the planner was made.
    let warm_up = scene
        .planner
        .plan(&people, voice_importance, scene.robot)
        .unwrap();
    let grid = scene.planner.field().grid();
    let robot = grid.cell_at(&scene.robot).unwrap();
    assert!(!PathSearch::chooses_rings(grid, robot, warm_up.destination_cell));

    COUNTING.with(|counting| counting.set(true));
    let (mut plans, mut with_rings) = (0, 0);
    for tick in 0..200 {
        mpf_scene::vary_reliabilities(&mut people, tick);
        if tick % 2 == 0 {
            // Every other tick the tracker's estimate of everybody moves a little.
            for person in people.iter_mut() {
                person.pose_map_person.position += Vector::new(0.001, -0.0005);
            }
        }
        let count = match tick % 50 {
            0..=39 => people.len(),
            40..=44 => 3,
            _ => 0,
        };
        if let Ok(plan) = scene
            .planner
            .plan(&people[..count], voice_importance, scene.robot)
        {
            plans += 1;
            let grid = scene.planner.field().grid();
            with_rings += usize::from(PathSearch::chooses_rings(grid, robot, plan.destination_cell));
        }
    }
    COUNTING.with(|counting| counting.set(false));

    assert_eq!(plans, 200);
    // Both heuristics ran: the goal-ring bound's buffers are reserved too.
    assert!(
        with_rings > 0 && with_rings < plans,
        "{with_rings} of {plans} ticks with the ring bound"
    );
    assert_eq!(ALLOCATIONS.load(Ordering::Relaxed), 0);
}
