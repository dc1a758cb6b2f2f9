//! The few operating-system calls the runtime needs that std does not offer: the monotonic
//! clock as nanoseconds (the stamp of every payload, comparable across processes on one
//! machine), an absolute-deadline sleep, real-time scheduling, locked memory, and a
//! termination flag set by SIGINT / SIGTERM.
//!
//! This is the runtime's one module with `unsafe`: each block is a plain libc call whose
//! arguments are valid by construction, with a `// SAFETY:` comment.
#![allow(unsafe_code)]

use std::sync::atomic::{AtomicBool, Ordering};

/// Nanoseconds per second.
pub const NANOS_PER_SEC: u64 = 1_000_000_000;

/// `CLOCK_MONOTONIC` now, nanoseconds. The same clock as `std::time::Instant` on Linux, and
/// shared by every process on the machine, so stamps from other processes compare directly.
pub fn monotonic_ns() -> u64 {
    let mut now = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `now` is a valid, writable timespec; CLOCK_MONOTONIC always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut now) };
    now.tv_sec as u64 * NANOS_PER_SEC + now.tv_nsec as u64
}

/// The wall clock (`CLOCK_REALTIME`), ns since the Unix epoch; 0 before 1970.
pub fn wall_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |since| since.as_nanos() as u64)
}

/// Sleeps until the monotonic clock reads `deadline_ns` (an absolute deadline, so periods do
/// not drift by the time the loop itself takes). Returns at once for a past deadline; resumes
/// after a signal.
pub fn sleep_until_ns(deadline_ns: u64) {
    let deadline = libc::timespec {
        tv_sec: (deadline_ns / NANOS_PER_SEC) as libc::time_t,
        tv_nsec: (deadline_ns % NANOS_PER_SEC) as libc::c_long,
    };
    loop {
        // SAFETY: `deadline` is a valid timespec with tv_nsec < 1e9; the remainder pointer may
        // be null with TIMER_ABSTIME.
        let result = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &deadline,
                std::ptr::null_mut(),
            )
        };
        if result != libc::EINTR || termination_requested() {
            return;
        }
    }
}

/// Sleeps until `spin_ns` before the deadline, then spins on the clock until it. Trades a
/// little CPU for wake-up jitter: a sleeping thread on a virtual machine wakes 100–400 µs late,
/// a spinning one within a clock read.
pub fn wait_until_ns(deadline_ns: u64, spin_ns: u64) {
    if spin_ns > 0 {
        sleep_until_ns(deadline_ns.saturating_sub(spin_ns));
        while monotonic_ns() < deadline_ns {
            std::hint::spin_loop();
        }
    } else {
        sleep_until_ns(deadline_ns);
    }
}

/// Why a real-time request was not granted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OsError {
    /// `errno` of the failed call.
    pub errno: i32,
}

impl std::fmt::Display for OsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", std::io::Error::from_raw_os_error(self.errno))
    }
}

fn last_error() -> OsError {
    OsError {
        errno: std::io::Error::last_os_error().raw_os_error().unwrap_or(0),
    }
}

/// Puts the calling thread under `SCHED_FIFO` with `priority` (1–99).
pub fn set_realtime_priority(priority: i32) -> Result<(), OsError> {
    let param = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: `param` is a valid sched_param; pthread_self() is the calling thread.
    let result = unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
    if result == 0 {
        Ok(())
    } else {
        Err(OsError { errno: result })
    }
}

/// Puts the calling thread under `SCHED_OTHER` (priority 0). A thread inherits the policy of
/// the thread that created it, so a helper started by a real-time loop thread calls this to
/// not compete with the loop at its priority. Lowering is always permitted.
pub fn set_normal_scheduling() -> Result<(), OsError> {
    let param = libc::sched_param { sched_priority: 0 };
    // SAFETY: `param` is a valid sched_param; pthread_self() is the calling thread.
    let result = unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_OTHER, &param) };
    if result == 0 {
        Ok(())
    } else {
        Err(OsError { errno: result })
    }
}

/// Pins the calling thread to CPU `cpu` (threads it starts afterwards inherit the pin; start
/// helpers first). Fails when the CPU does not exist or is outside the process's cpuset.
pub fn pin_to_cpu(cpu: usize) -> Result<(), OsError> {
    if cpu >= libc::CPU_SETSIZE as usize {
        return Err(OsError { errno: libc::EINVAL });
    }
    // SAFETY: an all-zero cpu_set_t is the empty set; CPU_SET writes inside it (cpu checked
    // above); sched_setaffinity(0, …) reads the set for the calling thread.
    let result = unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cpu, &mut set);
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set)
    };
    if result == 0 {
        Ok(())
    } else {
        Err(last_error())
    }
}

/// The CPUs the calling thread may run on.
pub fn allowed_cpus() -> Vec<usize> {
    // SAFETY: sched_getaffinity(0, …) fills the set for the calling thread; CPU_ISSET reads
    // inside it.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) != 0 {
            return Vec::new();
        }
        (0..libc::CPU_SETSIZE as usize)
            .filter(|&cpu| libc::CPU_ISSET(cpu, &set))
            .collect()
    }
}

/// The calling thread's scheduling policy, as a name.
pub fn scheduling_policy() -> &'static str {
    // SAFETY: sched_getscheduler(0) only reads the calling thread's policy.
    match unsafe { libc::sched_getscheduler(0) } {
        libc::SCHED_FIFO => "SCHED_FIFO",
        libc::SCHED_RR => "SCHED_RR",
        libc::SCHED_OTHER => "SCHED_OTHER",
        libc::SCHED_BATCH => "SCHED_BATCH",
        libc::SCHED_IDLE => "SCHED_IDLE",
        _ => "unknown",
    }
}

/// Locks all current and future pages of the process in memory, so the loop never waits for
/// a page fault on memory swapped out.
pub fn lock_memory() -> Result<(), OsError> {
    // SAFETY: mlockall takes flags only.
    if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } == 0 {
        Ok(())
    } else {
        Err(last_error())
    }
}

/// The effective user id: the owner iceoryx2's files get, and the one the IPC root must have.
pub fn effective_uid() -> u32 {
    // SAFETY: geteuid takes no arguments and cannot fail.
    unsafe { libc::geteuid() }
}

/// CPU time used by this process so far (user + system), nanoseconds.
pub fn process_cpu_ns() -> u64 {
    let mut now = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `now` is a valid, writable timespec.
    unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut now) };
    now.tv_sec as u64 * NANOS_PER_SEC + now.tv_nsec as u64
}

static TERMINATION_REQUESTED: AtomicBool = AtomicBool::new(false);

extern "C" fn on_termination_signal(_: libc::c_int) {
    // Only an atomic store: async-signal-safe.
    TERMINATION_REQUESTED.store(true, Ordering::SeqCst);
}

/// Installs SIGINT and SIGTERM handlers that set the termination flag, so every process can
/// stop its loop, zero its outputs and drop its iceoryx2 node cleanly.
pub fn install_termination_handler() {
    for signal in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: the handler only stores to an atomic; sigaction's struct is zeroed and
        // filled with a valid handler address and an empty mask.
        unsafe {
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = on_termination_signal as *const () as libc::sighandler_t;
            libc::sigemptyset(&mut action.sa_mask);
            libc::sigaction(signal, &action, std::ptr::null_mut());
        }
    }
}

/// True once SIGINT or SIGTERM arrived (after [`install_termination_handler`]).
pub fn termination_requested() -> bool {
    TERMINATION_REQUESTED.load(Ordering::SeqCst)
}

/// Sets the termination flag from inside the process (tests, a supervisor's own exit).
pub fn request_termination() {
    TERMINATION_REQUESTED.store(true, Ordering::SeqCst);
}

/// Sends SIGTERM to process `pid`.
pub fn terminate_process(pid: u32) {
    // SAFETY: kill takes a pid and a signal number; a stale pid only yields ESRCH.
    unsafe { libc::kill(pid as libc::pid_t, libc::SIGTERM) };
}

/// Makes the process `command` starts receive SIGTERM when the process that started it dies,
/// even by SIGKILL: a supervisor that is killed leaves no orphans driving the robot.
pub fn terminate_with_parent(command: &mut std::process::Command) {
    use std::os::unix::process::CommandExt as _;
    // SAFETY: runs in the child between fork and exec and only calls prctl, which is
    // async-signal-safe.
    unsafe {
        command.pre_exec(|| {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn absolute_sleep_never_wakes_early_and_the_clock_is_monotonic() {
        let start = monotonic_ns();
        let deadline = start + 2_000_000;
        sleep_until_ns(deadline);
        assert!(monotonic_ns() >= deadline);
        wait_until_ns(monotonic_ns() + 1_000_000, 500_000);
        assert!(monotonic_ns() > start);
        // A past deadline returns at once (no wait for a full period).
        sleep_until_ns(start);
    }

    #[test]
    fn a_thread_can_always_return_to_normal_scheduling() {
        std::thread::spawn(|| {
            // Whether or not real-time priority is granted here, lowering works.
            let _ = set_realtime_priority(10);
            assert_eq!(set_normal_scheduling(), Ok(()));
            assert_eq!(scheduling_policy(), "SCHED_OTHER");
        })
        .join()
        .unwrap();
    }
}
