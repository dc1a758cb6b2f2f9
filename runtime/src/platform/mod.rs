//! What the runtime needs from Linux: the monotonic clock, absolute-deadline sleep, real-time
//! scheduling, locked memory and termination signals ([`os`]), and the loop's clock, real or
//! virtual ([`clock`]).

/// The loop's clock: monotonic, virtual (deterministic replay) or paced (real-time replay).
pub mod clock;
/// Monotonic clock, absolute-deadline sleep, real-time scheduling, signals.
pub mod os;
