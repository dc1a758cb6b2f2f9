//! IPC transport latency between two processes over iceoryx2: a publisher process sends a
//! `localization/pose` sample stamped with `CLOCK_MONOTONIC` and notifies an iceoryx2 event; the
//! subscriber process blocks on the event's listener (it is woken, not polled at its next tick),
//! receives, and records now − stamp. Then the frame's age as a 20 Hz loop sees 40 Hz scans.
//!
//! `cargo run --release -p runtime --example ipc_latency [SAMPLES]`

use std::time::Duration;

use hdrhistogram::Histogram;
use iceoryx2::prelude::*;
use perception_bridge::wire::{Header, PoseFrame, ScanFrame};
use runtime::platform::os;
use runtime::transport::{IpcRoot, Ports, Pose, Scan};

fn event_service(ports: &Ports) -> iceoryx2::service::port_factory::event::PortFactory<ipc::Service> {
    let name: ServiceName = format!("astron/{}/bench/pose_ready", ports.robot())
        .as_str()
        .try_into()
        .unwrap();
    ports
        .node()
        .service_builder(&name)
        .event()
        .open_or_create()
        .unwrap()
}

fn publisher(robot: &str, samples: u64) {
    let ports = Ports::new(&IpcRoot::resolve(None).unwrap(), robot, "bench-publisher").unwrap();
    let mut poses = ports.publisher::<Pose>().unwrap();
    let notifier = event_service(&ports).notifier_builder().create().unwrap();
    // Wait for the subscriber to connect (it says so by publishing on the scan topic).
    let ready = ports.subscriber::<Scan>().unwrap();
    let mut slot = ScanFrame::default();
    while ready.latest(&mut slot).unwrap() == 0 {
        std::thread::sleep(Duration::from_millis(1));
    }
    for _ in 0..samples {
        poses
            .publish(PoseFrame {
                header: Header {
                    stamp_ns: os::monotonic_ns(),
                    seq: 0,
                },
                x: 1.0,
                y: 2.0,
                yaw: 0.5,
            })
            .unwrap();
        notifier.notify().unwrap();
        // 1 kHz, so each sample is a separate wake-up.
        std::thread::sleep(Duration::from_millis(1));
    }
}

fn print(name: &str, histogram: &Histogram<u64>) {
    println!(
        "{name}: n {} p50 {:.2} µs p99 {:.2} µs max {:.2} µs",
        histogram.len(),
        histogram.value_at_quantile(0.5) as f64 * 1e-3,
        histogram.value_at_quantile(0.99) as f64 * 1e-3,
        histogram.max() as f64 * 1e-3
    );
}

fn main() {
    let arguments: Vec<String> = std::env::args().collect();
    if arguments.get(1).map(String::as_str) == Some("--publisher") {
        publisher(&arguments[2], arguments[3].parse().unwrap());
        return;
    }
    let samples: u64 = arguments.get(1).map_or(10_000, |s| s.parse().unwrap());
    let robot = format!("bench{}", std::process::id());
    let ports = Ports::new(&IpcRoot::resolve(None).unwrap(), &robot, "bench-subscriber").unwrap();
    let poses = ports.subscriber::<Pose>().unwrap();
    let listener = event_service(&ports).listener_builder().create().unwrap();
    let mut ready = ports.publisher::<Scan>().unwrap();
    let mut child = std::process::Command::new(std::env::current_exe().unwrap())
        .args(["--publisher", &robot, &samples.to_string()])
        .spawn()
        .unwrap();
    let mut transport = Histogram::<u64>::new_with_bounds(1, 1_000_000_000, 3).unwrap();
    let mut received = 0;
    while received < samples {
        ready.publish(ScanFrame::default()).unwrap();
        let mut woken = false;
        listener
            .timed_wait(|_| woken = true, Duration::from_millis(100))
            .unwrap();
        if !woken {
            continue;
        }
        received += poses
            .drain(|frame| {
                let now = os::monotonic_ns();
                transport.saturating_record(now.saturating_sub(frame.header.stamp_ns).max(1));
            })
            .unwrap() as u64;
    }
    child.wait().unwrap();
    print("transport, event-woken subscriber (one way)", &transport);

    // Frame age at use: 40 Hz scans published by a thread, a 20 Hz loop takes the newest.
    let robot_age = format!("age{}", std::process::id());
    let age_ports = Ports::new(&IpcRoot::resolve(None).unwrap(), &robot_age, "bench-loop").unwrap();
    let scans = age_ports.subscriber::<Scan>().unwrap();
    let sender_robot = robot_age.clone();
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let stop_sender = stop.clone();
    let sender = std::thread::spawn(move || {
        let ports = Ports::new(&IpcRoot::resolve(None).unwrap(), &sender_robot, "bench-laser").unwrap();
        let mut out = ports.publisher::<Scan>().unwrap();
        let mut deadline = os::monotonic_ns();
        while !stop_sender.load(std::sync::atomic::Ordering::Relaxed) {
            deadline += 25_000_000;
            os::sleep_until_ns(deadline);
            let mut scan = ScanFrame::default();
            scan.header.stamp_ns = os::monotonic_ns();
            out.publish(scan).unwrap();
        }
    });
    let mut age = Histogram::<u64>::new_with_bounds(1, 1_000_000_000, 3).unwrap();
    let mut slot = Box::new(ScanFrame::default());
    let mut deadline = os::monotonic_ns() + 100_000_000;
    for _ in 0..400 {
        deadline += 50_000_000;
        os::sleep_until_ns(deadline);
        if scans.latest(&mut slot).unwrap() > 0 {
            age.saturating_record(os::monotonic_ns().saturating_sub(slot.header.stamp_ns).max(1));
        }
    }
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    sender.join().unwrap();
    print("frame age when a 20 Hz loop uses a 40 Hz scan", &age);
}
