//! The processes of the onboard stack besides the runtime itself: the supervisor of the
//! simulated demo, the base driver, the simulated world, the recorder, the task client and the
//! map publisher.

/// `astron base-driver`: watchdog, limits, simulated wheels.
pub mod base_driver;
/// `astron map publish`: a nav2 map sent on the `map` topic.
pub mod map_publisher;
/// `astron record`, `replay`, `export`, `recover`.
pub mod recorder;
/// `astron sim-world`: the simulated world process.
pub mod sim_world;
/// `astron demo`: the supervisor of the simulated stack.
pub mod supervisor;
/// `astron task`: sends tasks to a running runtime and follows them.
pub mod task_client;

use crate::onboard::LoadError;
use crate::transport::IpcError;

/// Why the base driver or the simulated world stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum ProcessError {
    /// The scenario or its knowledge was refused.
    #[error(transparent)]
    Load(#[from] LoadError),
    /// A configuration value the process cannot run with.
    #[error("configuration: {0}")]
    Config(#[from] crate::config::InvalidValue),
    /// iceoryx2 failed.
    #[error(transparent)]
    Ipc(#[from] IpcError),
}
