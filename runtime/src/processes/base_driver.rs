//! `astron base-driver`: the process between the runtime and the wheels.
//!
//! It takes `base/cmd_vel`, applies its own velocity and acceleration limits (it does not
//! trust its client), and stops the base when no fresh command has come for
//! `command_timeout` seconds — whatever else has failed, a runtime that crashed or hangs
//! cannot leave the robot driving. "Fresh" means both received recently and stamped recently
//! (stamps are `CLOCK_MONOTONIC`, shared by the processes of one machine), so a burst of old
//! commands replayed late does not move the base either. It takes commands only from the
//! robot's runtime (the publisher of node `astron/<robot>/runtime`, re-paired when a restarted
//! runtime replaces it); any other publisher's commands are ignored, counted and logged once.
//!
//! A watchdog inside this process cannot stop the motors while the process itself is stalled
//! (SIGSTOP, a page fault storm, a hung serial bus). A real base needs its motor controller's
//! own command timeout set to `motor_timeout` (default 0.1 s): the controller stops the
//! motors when the driver stops talking to it. The simulated base models that controller: a
//! step longer than `motor_timeout` drives on for `motor_timeout` and then stands, so a stall
//! is a stop, never a jump.
//!
//! With `--sim` the wheels are simulated: commands are integrated exactly (unicycle) into
//! odometry, and the integrated pose is published as `localization/pose` (a perfect
//! localization, which the simulator's laser and the runtime both use). This build has no
//! hardware back-end; without `--sim` the driver refuses to start.

use controllers::limits::{VelocityCommand, VelocityLimiter, VelocityLimits};
use controllers::math::Pose2;
use controllers::time::Stamp;
use perception_bridge::wire::{CmdVel, Header, Odometry};

use super::ProcessError;
use crate::config::BaseDriverConfig;
use crate::platform::os;
use crate::poses;
use crate::sim::kinematics::integrate;
use crate::transport::{CmdVelTopic, IpcError, IpcRoot, Odom, PairedPublisher, Ports, Pose, Publisher, Role};

/// Whether the base is moving on commands or held by the watchdog.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CommandState {
    /// No command received yet.
    NeverCommanded,
    /// Commands are fresh.
    Commanded,
    /// Commands went stale; the base is braking to a stop.
    Stale,
}

/// The driver's logic without ports: a watchdog, limits and (simulated) wheels.
#[derive(Debug, Clone)]
pub struct BaseDriver {
    config: BaseDriverConfig,
    limiter: VelocityLimiter,
    pose: Pose2,
    velocity: VelocityCommand,
    last_command: Option<(u64, CmdVel)>,
    state: CommandState,
    rejected: u64,
    stalls: u64,
}

impl BaseDriver {
    /// A driver at rest at `config.initial_pose`.
    pub fn new(config: BaseDriverConfig) -> Self {
        let limits = VelocityLimits {
            max_vx: config.max_vx,
            max_wz: config.max_wz,
            max_ax: config.max_ax,
            max_aw: config.max_aw,
            max_dt: 1.0 / config.rate_hz,
        };
        Self {
            limiter: VelocityLimiter::new(limits),
            pose: poses::from_array(config.initial_pose),
            velocity: VelocityCommand::ZERO,
            last_command: None,
            state: CommandState::NeverCommanded,
            rejected: 0,
            stalls: 0,
            config,
        }
    }

    /// Takes a command received at `now_ns`; a non-finite one is rejected and counted.
    pub fn receive(&mut self, command: &CmdVel, now_ns: u64) {
        // A stamp from the future (a replayed recording's clock) would pass the age check
        // until this clock caught up: refused like a non-finite one.
        let from_future = command.header.stamp_ns > now_ns + 50_000_000;
        if command.validated().is_ok() && !from_future {
            self.last_command = Some((now_ns, *command));
        } else {
            self.rejected += 1;
        }
    }

    /// Advances the base by `dt` seconds at `now_ns`; returns the state of the watchdog.
    pub fn step(&mut self, now_ns: u64, dt: f64) -> CommandState {
        let dt = if dt > self.config.motor_timeout {
            // The motor controller's own timeout stopped the base during the stall.
            self.pose = integrate(self.pose, self.velocity, self.config.motor_timeout);
            self.velocity = VelocityCommand::ZERO;
            self.stalls += 1;
            0.0
        } else {
            dt
        };
        let timeout_ns = (self.config.command_timeout * 1e9) as u64;
        let wanted = match self.last_command {
            Some((received_ns, command))
                if now_ns.saturating_sub(received_ns) <= timeout_ns
                    && now_ns.saturating_sub(command.header.stamp_ns) <= timeout_ns =>
            {
                self.state = CommandState::Commanded;
                VelocityCommand::new(command.vx, command.wz)
            }
            Some(_) => {
                self.state = CommandState::Stale;
                VelocityCommand::ZERO
            }
            None => VelocityCommand::ZERO,
        };
        let commanded = self
            .limiter
            .limit(wanted, self.velocity, Stamp::from_nanos(now_ns));
        // Stale: stop at once rather than ramp down; the watchdog's point is a bounded stop.
        self.velocity = if self.state == CommandState::Stale {
            VelocityCommand::ZERO
        } else {
            commanded
        };
        self.pose = integrate(self.pose, self.velocity, dt);
        self.state
    }

    /// The integrated pose.
    pub fn pose(&self) -> Pose2 {
        self.pose
    }

    /// The velocity the base drives.
    pub fn velocity(&self) -> VelocityCommand {
        self.velocity
    }

    /// Commands rejected for non-finite numbers.
    pub fn rejected(&self) -> u64 {
        self.rejected
    }

    /// Steps longer than `motor_timeout` (the process stalled), after which the base stood.
    pub fn stalls(&self) -> u64 {
        self.stalls
    }

    /// Odometry to publish.
    pub fn odometry(&self, now_ns: u64) -> Odometry {
        Odometry {
            header: Header {
                stamp_ns: now_ns,
                seq: 0,
            },
            x: self.pose.position.x,
            y: self.pose.position.y,
            yaw: self.pose.yaw,
            vx: self.velocity.vx,
            wz: self.velocity.wz,
            applied_command_seq: self.last_command.map_or(0, |(_, c)| c.header.seq),
            stale_stop: u8::from(self.state == CommandState::Stale),
            reserved: [0; 7],
        }
    }
}

/// Runs the driver process with the simulated wheels until SIGINT / SIGTERM. Refused while
/// another live base driver serves the same robot under `ipc`; obeys only the `cmd_vel` of the
/// robot's runtime ([`PairedPublisher`]: not a replay's, a tool's or a second stack's).
pub fn run(config: BaseDriverConfig, ipc: &IpcRoot) -> Result<(), ProcessError> {
    let _span = tracing::info_span!("base-driver", robot = %config.robot).entered();
    config.validate()?;
    os::install_termination_handler();
    let ports = Ports::for_role(ipc, &config.robot, Role::BaseDriver)?;
    if ports.dead_nodes_cleaned() > 0 {
        tracing::info!(
            "removed the resources of {} dead node(s)",
            ports.dead_nodes_cleaned()
        );
    }
    let commands = ports.subscriber::<CmdVelTopic>()?;
    let mut odometry = ports.publisher::<Odom>()?;
    let mut localization = ports.publisher::<Pose>()?;
    let period_ns = (1e9 / config.rate_hz) as u64;
    let mut runtime_only = PairedPublisher::new(Role::Runtime.node_name(&config.robot));
    let mut driver = BaseDriver::new(config);
    let mut state = CommandState::NeverCommanded;
    let mut deadline = os::monotonic_ns();
    let mut previous = deadline;
    tracing::info!("simulated base ready");
    while !os::termination_requested() {
        deadline += period_ns;
        os::sleep_until_ns(deadline);
        let now = os::monotonic_ns();
        if now > deadline + period_ns {
            // Fell behind (machine suspended, debugger): resume from now, do not catch up.
            deadline = now;
        }
        commands.drain_paired(&mut runtime_only, |command| driver.receive(command, now))?;
        for news in runtime_only.take_news() {
            tracing::info!("{news}");
        }
        let stalls = driver.stalls();
        let next = driver.step(now, (now - previous) as f64 * 1e-9);
        if driver.stalls() > stalls {
            tracing::warn!(
                "stalled for {:.2} s; the base stood after motor_timeout",
                (now - previous) as f64 * 1e-9
            );
        }
        previous = now;
        if next != state {
            match next {
                CommandState::Stale => tracing::warn!("commands stale, base stopped"),
                CommandState::Commanded => tracing::info!("commands fresh, driving"),
                CommandState::NeverCommanded => {}
            }
            state = next;
        }
        publish_state(&driver, now, &mut odometry, &mut localization)?;
    }
    tracing::info!(
        "stopping ({} command(s) rejected, {} from publishers other than the runtime, {} stall(s) longer than motor_timeout)",
        driver.rejected(),
        runtime_only.refused(),
        driver.stalls()
    );
    Ok(())
}

fn publish_state(
    driver: &BaseDriver,
    now: u64,
    odometry: &mut Publisher<Odom>,
    localization: &mut Publisher<Pose>,
) -> Result<(), IpcError> {
    odometry.publish(driver.odometry(now))?;
    let pose = driver.pose();
    localization.publish(poses::frame(pose, now))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn command(stamp_ns: u64, vx: f64) -> CmdVel {
        CmdVel {
            header: Header { stamp_ns, seq: 1 },
            vx,
            wz: 0.0,
        }
    }

    #[test]
    fn fresh_commands_drive_and_stale_ones_stop_the_base_within_the_timeout() {
        let mut driver = BaseDriver::new(BaseDriverConfig::default());
        let mut now = 1_000 * MS;
        for _ in 0..50 {
            driver.receive(&command(now, 0.4), now);
            now += 20 * MS;
            assert_eq!(driver.step(now, 0.02), CommandState::Commanded);
        }
        assert!((driver.velocity().vx - 0.4).abs() < 1e-9);
        // The client dies: no more commands. Within 0.5 s plus one period the base stands.
        let last = now;
        while now - last <= 520 * MS {
            now += 20 * MS;
            driver.step(now, 0.02);
        }
        assert_eq!(driver.velocity(), VelocityCommand::ZERO);
        assert_eq!(driver.odometry(now).stale_stop, 1);
    }

    #[test]
    fn old_stamped_and_non_finite_commands_do_not_move_the_base() {
        let mut driver = BaseDriver::new(BaseDriverConfig::default());
        let now = 10_000 * MS;
        driver.receive(&command(now - 2_000 * MS, 0.4), now); // stamped 2 s ago
        assert_eq!(driver.step(now + 20 * MS, 0.02), CommandState::Stale);
        driver.receive(&command(now, f64::NAN), now);
        assert_eq!(driver.rejected(), 1);
        // Stamped an hour ahead (a recording's clock): refused, it would never go stale.
        driver.receive(&command(now + 3_600_000 * MS, 0.4), now);
        assert_eq!(driver.rejected(), 2);
        assert_eq!(driver.step(now + 40 * MS, 0.02), CommandState::Stale);
        assert_eq!(driver.velocity(), VelocityCommand::ZERO);
    }

    #[test]
    fn a_stall_is_a_stop_not_a_jump() {
        let mut driver = BaseDriver::new(BaseDriverConfig::default());
        let mut now = 1_000 * MS;
        for _ in 0..50 {
            driver.receive(&command(now, 0.5), now);
            now += 20 * MS;
            driver.step(now, 0.02);
        }
        let before = driver.pose().position;
        // SIGSTOP for 3 s; the runtime kept publishing, its newest command is fresh.
        now += 3_000 * MS;
        driver.receive(&command(now, 0.5), now);
        driver.step(now, 3.0);
        let moved = driver.pose().position.distance(before);
        // At most motor_timeout at the last speed (0.05 m), not 3 s of it (1.5 m).
        assert!(moved <= 0.5 * 0.1 + 1e-9, "moved {moved} m");
        assert_eq!(driver.stalls(), 1);
        assert!(
            driver.velocity().vx <= 1.5 * 0.02 + 1e-9,
            "ramps up again from a stop"
        );
    }

    #[test]
    fn the_driver_applies_its_own_limits() {
        let mut driver = BaseDriver::new(BaseDriverConfig::default());
        let mut now = 0;
        for _ in 0..100 {
            now += 20 * MS;
            driver.receive(&command(now, 5.0), now);
            driver.step(now, 0.02);
        }
        assert!(driver.velocity().vx <= 0.6 + 1e-9);
    }
}
