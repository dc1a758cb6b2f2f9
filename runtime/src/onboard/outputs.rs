//! The last stage of a tick: where its outputs go — the iceoryx2 publishers on the robot
//! ([`TopicOutputs`]), a recording in replay ([`crate::replay::RecordedOutputs`]).

use perception_bridge::recording::WriteError;
use perception_bridge::wire::{CmdVel, Gaze, HriRequest, PlanPath, RuntimeStatus, TaskStatus};

use crate::transport::{
    CmdVelTopic, GazeTopic, HriRequests, IpcError, PlanTopic, Ports, Publisher, Status, TaskStatusTopic,
};

/// Why an output could not be sent.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// An iceoryx2 publisher failed.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The replay's command recording could not be written.
    #[error("writing the commands")]
    Recording(#[source] WriteError),
}

/// Where a tick's outputs go: the iceoryx2 publishers ([`TopicOutputs`]) or a recording
/// ([`crate::replay::RecordedOutputs`]).
pub trait LoopOutputs {
    /// `base/cmd_vel`.
    fn cmd_vel(&mut self, command: CmdVel) -> Result<(), OutputError>;
    /// `camera/gaze`.
    fn gaze(&mut self, gaze: Gaze) -> Result<(), OutputError>;
    /// `hri/request`.
    fn hri_request(&mut self, request: HriRequest) -> Result<(), OutputError>;
    /// `runtime/status`.
    fn status(&mut self, status: RuntimeStatus) -> Result<(), OutputError>;
    /// `task/status` (dropped by default: a rig without tasks).
    fn task_status(&mut self, _status: TaskStatus) -> Result<(), OutputError> {
        Ok(())
    }
    /// `runtime/plan`, by reference: 8 KiB that the loop keeps preallocated (dropped by
    /// default: a rig without a path viewer).
    fn plan(&mut self, _plan: &PlanPath) -> Result<(), OutputError> {
        Ok(())
    }
}

/// The runtime's publishers.
pub struct TopicOutputs {
    cmd: Publisher<CmdVelTopic>,
    gaze: Publisher<GazeTopic>,
    status: Publisher<Status>,
    requests: Publisher<HriRequests>,
    tasks: Publisher<TaskStatusTopic>,
    plan: Publisher<PlanTopic>,
}

impl TopicOutputs {
    /// Publishers of every output topic on `ports`.
    pub fn new(ports: &Ports) -> Result<Self, IpcError> {
        Ok(Self {
            cmd: ports.publisher()?,
            gaze: ports.publisher()?,
            status: ports.publisher()?,
            requests: ports.publisher()?,
            tasks: ports.publisher()?,
            plan: ports.publisher()?,
        })
    }
}

impl LoopOutputs for TopicOutputs {
    fn cmd_vel(&mut self, command: CmdVel) -> Result<(), OutputError> {
        self.cmd.publish(command)?;
        Ok(())
    }
    fn gaze(&mut self, gaze: Gaze) -> Result<(), OutputError> {
        self.gaze.publish(gaze)?;
        Ok(())
    }
    fn hri_request(&mut self, request: HriRequest) -> Result<(), OutputError> {
        self.requests.publish(request)?;
        Ok(())
    }
    fn status(&mut self, status: RuntimeStatus) -> Result<(), OutputError> {
        self.status.publish(status)?;
        Ok(())
    }
    fn task_status(&mut self, status: TaskStatus) -> Result<(), OutputError> {
        self.tasks.publish(status)?;
        Ok(())
    }
    fn plan(&mut self, plan: &PlanPath) -> Result<(), OutputError> {
        // Copied into the loaned sample, not moved through the stack.
        self.plan.publish_from(plan)?;
        Ok(())
    }
}
