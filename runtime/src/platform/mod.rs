//! What the runtime needs from Linux: the monotonic clock, absolute-deadline sleep, real-time
//! scheduling, locked memory and termination signals ([`os`]), and the loop's clock, real or
//! virtual ([`clock`]); the process logs ([`logging`]).

/// The loop's clock: monotonic, virtual (deterministic replay) or paced (real-time replay).
pub mod clock;
/// Process logs: `tracing` with `RUST_LOG`, journald priorities, a non-blocking lossy writer.
pub mod logging;
/// Monotonic clock, absolute-deadline sleep, real-time scheduling, signals.
pub mod os;
