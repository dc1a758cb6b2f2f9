//! Wake latency of the runtime's fixed-rate loop clock (`os::wait_until_ns`): absolute-deadline
//! `clock_nanosleep` on CLOCK_MONOTONIC, optionally spinning the last `spin` microseconds.
//!
//! `cargo run --release -p runtime --example loop_latency -- [CYCLES] [RATE_HZ] [SPIN_US] [--load] [--fifo]`
//!
//! `--fifo` puts the loop under SCHED_FIFO 50 with locked memory, as the runtime's config can.
//!
//! `--load` starts two child processes that keep both cores busy. Prints p50 / p99 / max of
//! the wake latency, the overruns (a wake-up later than one period), the scheduling policy and
//! the CPU share of the loop thread.

use hdrhistogram::Histogram;
use runtime::platform::os;

fn main() {
    let arguments: Vec<String> = std::env::args().collect();
    if arguments.get(1).map(String::as_str) == Some("--burn") {
        let mut x = 0u64;
        loop {
            x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
        }
    }
    let load = arguments.iter().any(|a| a == "--load");
    let numbers: Vec<f64> = arguments[1..].iter().filter_map(|a| a.parse().ok()).collect();
    let cycles = numbers.first().copied().unwrap_or(10_000.0) as u64;
    let rate = numbers.get(1).copied().unwrap_or(1000.0);
    let spin_us = numbers.get(2).copied().unwrap_or(0.0) as u64;
    let mut burners = Vec::new();
    if load {
        for _ in 0..2 {
            burners.push(
                std::process::Command::new(std::env::current_exe().unwrap())
                    .arg("--burn")
                    .spawn()
                    .unwrap(),
            );
        }
        std::thread::sleep(std::time::Duration::from_millis(200));
    }
    // After the load is started: children inherit the scheduling policy, and two SCHED_FIFO
    // burners would starve the machine.
    if arguments.iter().any(|a| a == "--fifo") {
        // As `control.realtime_priority = 50` and `control.lock_memory = true` in the runtime.
        if let Err(error) = os::set_realtime_priority(50) {
            eprintln!("SCHED_FIFO not granted: {error}");
        }
        if let Err(error) = os::lock_memory() {
            eprintln!("memory not locked: {error}");
        }
    }
    let period = (1e9 / rate) as u64;
    let mut wake = Histogram::<u64>::new_with_bounds(1, 10_000_000_000, 3).unwrap();
    let mut overruns = 0;
    let cpu_start = thread_cpu_ns();
    let start = os::monotonic_ns();
    let mut deadline = start;
    for _ in 0..cycles {
        deadline += period;
        os::wait_until_ns(deadline, spin_us * 1000);
        let late = os::monotonic_ns().saturating_sub(deadline);
        overruns += u64::from(late >= period);
        wake.saturating_record(late.max(1));
    }
    let wall = os::monotonic_ns() - start;
    let cpu = thread_cpu_ns() - cpu_start;
    for mut burner in burners {
        let _ = burner.kill();
        let _ = burner.wait();
    }
    println!(
        "{cycles} cycles at {rate} Hz, spin {spin_us} µs, {}, {}: wake p50 {:.1} µs p99 {:.1} µs max {:.1} µs, overruns {overruns}, loop thread CPU {:.2} % of a core",
        if load { "both cores loaded" } else { "idle" },
        os::scheduling_policy(),
        wake.value_at_quantile(0.5) as f64 * 1e-3,
        wake.value_at_quantile(0.99) as f64 * 1e-3,
        wake.max() as f64 * 1e-3,
        100.0 * cpu as f64 / wall as f64,
    );
}

fn thread_cpu_ns() -> u64 {
    // The loop runs on the main thread; process CPU time is the same here (no other thread).
    os::process_cpu_ns()
}
