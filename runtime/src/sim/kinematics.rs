//! Unicycle kinematics of a differential-drive base.

use controllers::limits::VelocityCommand;
use controllers::math::{Pose2, Vec2};

/// The pose after driving `command` for `dt` seconds from `pose`, integrated exactly (a
/// straight line or a circular arc), so the result does not depend on how finely a run is
/// stepped. The base is ideal: it takes the commanded velocities at once (the controllers'
/// limiter already bounds acceleration; a safety stop is taken as immediate).
pub fn integrate(pose: Pose2, command: VelocityCommand, dt: f64) -> Pose2 {
    let dt = dt.max(0.0);
    let (vx, wz) = (command.vx, command.wz);
    let turn = wz * dt;
    let (sin0, cos0) = pose.yaw.sin_cos();
    let displacement = if turn.abs() < 1e-9 {
        Vec2::new(cos0, sin0) * (vx * dt)
    } else {
        let (sin1, cos1) = (pose.yaw + turn).sin_cos();
        let radius = vx / wz;
        Vec2::new(radius * (sin1 - sin0), radius * (cos0 - cos1))
    };
    Pose2 {
        position: pose.position + displacement,
        yaw: controllers::math::wrap_angle(pose.yaw + turn),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn straight_and_arc_motion_are_exact() {
        let start = Pose2::new(1.0, 2.0, PI / 2.0);
        let straight = integrate(start, VelocityCommand::new(0.5, 0.0), 2.0);
        assert!(straight.position.distance(Vec2::new(1.0, 3.0)) < 1e-12);
        // A quarter circle of radius 1 to the left, in one step or in a hundred.
        let command = VelocityCommand::new(PI / 2.0, PI / 2.0);
        let once = integrate(Pose2::new(0.0, 0.0, 0.0), command, 1.0);
        let mut stepped = Pose2::new(0.0, 0.0, 0.0);
        for _ in 0..100 {
            stepped = integrate(stepped, command, 0.01);
        }
        assert!(once.position.distance(Vec2::new(1.0, 1.0)) < 1e-12);
        assert!(stepped.position.distance(once.position) < 1e-9);
        assert!((once.yaw - PI / 2.0).abs() < 1e-12);
        // Turning in place does not move.
        let turned = integrate(start, VelocityCommand::new(0.0, 1.0), 0.5);
        assert_eq!(turned.position, start.position);
    }
}
