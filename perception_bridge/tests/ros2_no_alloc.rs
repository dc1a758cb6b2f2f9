//! The ROS 2 bridge's per-message work allocates nothing once its buffers have grown: encoding
//! into a reused [`CdrWriter`], decoding into reused messages ([`RosMessage::read_cdr_into`]),
//! converting into reused wire payloads, and back. A counting global allocator counts every
//! allocation of this test binary; its one test holds the only thread that does work while it
//! counts.

// A global allocator is an unsafe trait; this test binary is its only user.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, Ordering};

use perception_bridge::ros2::cdr::CdrWriter;
use perception_bridge::ros2::convert::{
    occupancy_grid_to_wire, odometry_to_wire, persons_to_wire, quaternion_of_yaw, scan_from_wire_into,
    scan_to_wire,
};
use perception_bridge::ros2::msg::{
    Header, LaserScan, MapMetaData, OccupancyGrid, Odometry, Person, Persons, Pose, RosMessage, TFMessage,
    Time, TransformStamped,
};
use perception_bridge::wire::{MapFrame, PersonsFrame, ScanFrame};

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

fn header(frame_id: &str) -> Header {
    Header {
        stamp: Time {
            sec: 1_700_000_000,
            nanosec: 5,
        },
        frame_id: frame_id.into(),
    }
}

#[test]
fn encoding_decoding_and_converting_allocate_nothing_after_warm_up() {
    // A 1 081-beam scan (270° at 0.25°), as the benchmark uses.
    let increment = 0.25f32.to_radians();
    let scan = LaserScan {
        header: header("laser"),
        angle_min: -135f32.to_radians(),
        angle_max: -135f32.to_radians() + 1080.0 * increment,
        angle_increment: increment,
        range_min: 0.05,
        range_max: 30.0,
        ranges: (0..1081).map(|i| 1.0 + (i % 100) as f32 * 0.01).collect(),
        intensities: vec![10.0; 1081],
        ..LaserScan::default()
    };
    let odometry = Odometry {
        header: header("odom"),
        child_frame_id: "base_link".into(),
        ..Odometry::default()
    };
    let grid = OccupancyGrid {
        header: header("map"),
        info: MapMetaData {
            resolution: 0.05,
            width: 200,
            height: 100,
            origin: Pose {
                orientation: quaternion_of_yaw(0.1),
                ..Pose::default()
            },
            ..MapMetaData::default()
        },
        data: vec![0; 200 * 100],
    };
    let persons = Persons {
        header: header("map"),
        persons: vec![
            Person {
                id: "3".into(),
                confidence: [0.5; 25],
                ..Person::default()
            };
            4
        ],
    };
    let tf = TFMessage {
        transforms: vec![
            TransformStamped {
                header: header("odom"),
                child_frame_id: "base_link".into(),
                ..TransformStamped::default()
            };
            3
        ],
    };

    let mut writer = CdrWriter::new();
    let mut received_scan = LaserScan::default();
    let mut received_odometry = Odometry::default();
    let mut received_grid = OccupancyGrid::default();
    let mut received_persons = Persons::default();
    let mut received_tf = TFMessage::default();
    let mut scan_frame = ScanFrame::default();
    let mut map_frame = MapFrame::new_boxed();
    let mut persons_frame = PersonsFrame::default();
    let mut outgoing_scan = LaserScan::default();

    let mut step = |stamp_ns: u64| {
        received_scan.read_cdr_into(scan.encode_cdr(&mut writer)).unwrap();
        scan_to_wire(&received_scan, stamp_ns, &mut scan_frame).unwrap();
        scan_from_wire_into(
            &scan_frame,
            Time::from_nanos(stamp_ns),
            "laser",
            &mut outgoing_scan,
        );
        outgoing_scan.encode_cdr(&mut writer);

        received_odometry
            .read_cdr_into(odometry.encode_cdr(&mut writer))
            .unwrap();
        odometry_to_wire(&received_odometry, stamp_ns).unwrap();

        received_grid.read_cdr_into(grid.encode_cdr(&mut writer)).unwrap();
        occupancy_grid_to_wire(&received_grid, stamp_ns, &mut map_frame).unwrap();

        received_persons
            .read_cdr_into(persons.encode_cdr(&mut writer))
            .unwrap();
        persons_to_wire(&received_persons, stamp_ns, &mut persons_frame).unwrap();

        received_tf.read_cdr_into(tf.encode_cdr(&mut writer)).unwrap();
    };

    step(1); // warm-up: the writer and the received messages grow to their sizes
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    for stamp_ns in 2..102 {
        step(stamp_ns);
    }
    let allocations = ALLOCATIONS.load(Ordering::SeqCst) - before;
    assert_eq!(allocations, 0, "allocations in 100 steady-state rounds");

    // The counter counts: a fresh decode allocates (its vectors and strings).
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    let fresh = LaserScan::from_cdr(scan.encode_cdr(&mut writer)).unwrap();
    assert!(ALLOCATIONS.load(Ordering::SeqCst) > before);
    assert_eq!(fresh, scan);
    assert_eq!(received_persons, persons);
    assert_eq!(received_tf, tf);
}
