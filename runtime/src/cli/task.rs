//! `astron task [--robot R] goto X Y [YAW] [--tolerance M] | scene FACT… | approach ID… [--voice W]
//! | cancel | status [--follow]`, with `--wait` to block until the task ends, and `--zenoh
//! ENDPOINT` to reach the robot from another machine through its `astron bridge`.
//!
//! Exit codes: 0 accepted (or, with `--wait`, succeeded); 2 rejected, failed, cancelled or
//! preempted; 1 bad input or no runtime answering.

use perception_bridge::wire::task_state;
use runtime::config::ranges;
use runtime::processes::task_client::{self, TaskClient};

use super::Outcome;

/// Command-line options of `astron task`.
#[derive(Debug, clap::Args)]
pub struct TaskArgs {
    /// Topic prefix of the runtime (its config's `robot`).
    #[arg(long, default_value = "robot", global = true)]
    pub robot: String,
    /// Reach the robot through its bridge over Zenoh (`tcp/HOST:7447`) instead of this
    /// machine's iceoryx2 topics.
    #[arg(long, global = true, value_name = "ENDPOINT")]
    pub zenoh: Option<String>,
    /// Block until the task ends; exit 0 only when it succeeded.
    #[arg(long, global = true)]
    pub wait: bool,
    /// The iceoryx2 root.
    #[command(flatten)]
    pub ipc: super::IpcArgs,
    /// What to ask.
    #[command(subcommand)]
    pub what: TaskCommand,
}

/// The kinds of request.
#[derive(Debug, clap::Subcommand)]
pub enum TaskCommand {
    /// Go to a position (map frame, metres), optionally facing YAW (radians).
    Goto {
        /// x, metres.
        #[arg(allow_hyphen_values = true, value_parser = super::within(ranges::COORDINATE_M))]
        x: f64,
        /// y, metres.
        #[arg(allow_hyphen_values = true, value_parser = super::within(ranges::COORDINATE_M))]
        y: f64,
        /// Heading to end with, radians.
        #[arg(allow_hyphen_values = true, value_parser = super::within(ranges::YAW_RAD))]
        yaw: Option<f64>,
        /// How far from the position the robot may stop, metres.
        #[arg(long, default_value_t = 0.3, value_parser = super::within(ranges::GOAL_TOLERANCE_M))]
        tolerance: f64,
        /// How far from YAW it may end, radians.
        #[arg(long, default_value_t = 0.2, value_parser = super::within(ranges::YAW_TOLERANCE_RAD))]
        yaw_tolerance: f64,
    },
    /// Reach a goal scene: facts "subject relation object" (ids or labels), e.g. "bottle1 on table2".
    Scene {
        /// The facts.
        #[arg(required = true)]
        facts: Vec<String>,
    },
    /// Approach people (§4.6) by id.
    Approach {
        /// The people's ids.
        #[arg(required = true)]
        people: Vec<String>,
        /// Voice importance w_S in [0, 1] (Table 4.2).
        #[arg(long, default_value_t = 0.5, value_parser = super::within(ranges::UNIT))]
        voice: f64,
    },
    /// Cancel the running task.
    Cancel,
    /// Print the runtime's task status (with --follow: every status until Ctrl-C).
    Status {
        /// Keep printing.
        #[arg(long)]
        follow: bool,
    },
}

/// Sends the request and prints its statuses.
pub fn run(args: &TaskArgs) -> anyhow::Result<Outcome> {
    runtime::platform::os::install_termination_handler();
    let mut client = match &args.zenoh {
        Some(endpoint) => TaskClient::with_link(
            &args.robot,
            Box::new(runtime::ros2::fleet::ZenohLink::connect(endpoint, &args.robot)?),
        ),
        None => TaskClient::new(&args.ipc.open()?, &args.robot)?,
    };
    let request = match &args.what {
        TaskCommand::Goto {
            x,
            y,
            yaw,
            tolerance,
            yaw_tolerance,
        } => task_client::goto(*x, *y, *yaw, *tolerance, *yaw_tolerance),
        TaskCommand::Scene { facts } => task_client::scene(facts)?,
        TaskCommand::Approach { people, voice } => task_client::approach(people, *voice)?,
        TaskCommand::Cancel => task_client::cancel(),
        TaskCommand::Status { follow } => {
            if *follow {
                client.follow(
                    None,
                    // A runtime reports once a second; three silent seconds mean it is gone.
                    task_client::ANSWER_TIMEOUT,
                    |status| println!("{}", task_client::describe(status)),
                    |_| false,
                )?;
            } else {
                println!("{}", task_client::describe(&client.latest()?));
            }
            return Ok(Outcome::Reached);
        }
    };
    let last = client.run(request, args.wait, |status| {
        println!("{}", task_client::describe(status))
    })?;
    Ok(match last.map(|status| status.state) {
        Some(task_state::SUCCEEDED) => Outcome::Reached,
        Some(task_state::ACCEPTED) if !args.wait => Outcome::Reached,
        // Interrupted while waiting: the task runs on.
        None => Outcome::Reached,
        Some(_) => Outcome::Unreachable,
    })
}
