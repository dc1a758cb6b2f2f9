//! The simulated planar laser: ray casting in the [`SimScene`], optional seeded range noise.

use controllers::math::Pose2;
use controllers::scan::LaserScan;

use super::noise::XorShift64Star;
use super::scene::SimScene;

/// Gaussian range noise with a fixed seed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RangeNoise {
    /// Standard deviation, metres.
    pub sigma: f64,
    /// Seed of the generator; the same seed gives the same noise, bit for bit.
    pub seed: u64,
}

/// Geometry, mounting and noise of the simulated laser.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaserConfig {
    /// Number of beams.
    pub beams: usize,
    /// First beam angle, robot frame, radians.
    pub angle_min: f64,
    /// Angle between beams, radians.
    pub angle_increment: f64,
    /// Shortest valid range, metres.
    pub range_min: f64,
    /// Longest range, metres; nothing within it reads as `range_max`.
    pub range_max: f64,
    /// Optional range noise.
    pub noise: Option<RangeNoise>,
    /// The laser's pose in the base frame (REP-105 `base_link → laser`; the config's
    /// `frames.laser_mount`): rays start there, beam angles are the laser's own.
    pub mount: Pose2,
}

impl LaserConfig {
    /// A 270° laser with 1 081 beams (0.25° apart, as a Hokuyo UTM-30LX), 10 m range.
    pub fn hokuyo_1081() -> Self {
        Self::fan(1081)
    }

    /// A 270° laser with `beams` beams, 10 m range, no noise.
    pub fn fan(beams: usize) -> Self {
        let span = 270f64.to_radians();
        Self {
            beams,
            angle_min: -0.5 * span,
            angle_increment: span / (beams.max(2) - 1) as f64,
            range_min: 0.05,
            range_max: 10.0,
            noise: None,
            mount: Pose2::new(0.0, 0.0, 0.0),
        }
    }
}

/// A laser: its configuration, the noise generator and the scan buffers.
#[derive(Debug, Clone)]
pub struct Laser {
    config: LaserConfig,
    rng: Option<XorShift64Star>,
    true_ranges: Vec<f64>,
    ranges: Vec<f32>,
}

impl Laser {
    /// A laser with `config`.
    pub fn new(config: LaserConfig) -> Self {
        Self {
            config,
            rng: config.noise.map(|noise| XorShift64Star::new(noise.seed)),
            true_ranges: vec![0.0; config.beams],
            ranges: vec![0.0; config.beams],
        }
    }

    /// The configuration.
    pub fn config(&self) -> &LaserConfig {
        &self.config
    }

    /// Measures with the base at `pose` (map frame) at `time`, from the mounted laser: true
    /// ranges plus noise, clamped into the valid range.
    pub fn measure(&mut self, world: &SimScene, time: f64, pose: Pose2) {
        let config = self.config;
        let pose_map_laser = Pose2 {
            position: pose.to_parent(config.mount.position),
            yaw: pose.yaw + config.mount.yaw,
        };
        world.cast_scan(
            time,
            pose_map_laser,
            config.angle_min,
            config.angle_increment,
            config.range_max,
            &mut self.true_ranges,
        );
        for (measured, &truth) in self.ranges.iter_mut().zip(&self.true_ranges) {
            let noisy = match (&mut self.rng, config.noise) {
                (Some(rng), Some(noise)) => truth + noise.sigma * rng.next_gaussian(),
                _ => truth,
            };
            *measured = noisy.clamp(config.range_min, config.range_max) as f32;
        }
    }

    /// The last measurement as the controllers' scan view.
    pub fn scan(&self) -> LaserScan<'_> {
        LaserScan {
            angle_min: self.config.angle_min,
            angle_increment: self.config.angle_increment,
            range_min: self.config.range_min,
            range_max: self.config.range_max,
            ranges: &self.ranges,
        }
    }

    /// The last measurement's ranges.
    pub fn ranges(&self) -> &[f32] {
        &self.ranges
    }
}

#[cfg(test)]
mod tests {
    use controllers::limits::VelocityCommand;
    use controllers::safety::{SafetyStop, SafetyStopParams};

    use super::*;
    use crate::sim::scene::tests::{disc, room_with};

    /// The first distance (1 mm steps, driving at +x) at which a post 0.4 m wide ahead stops the
    /// base, with the laser at `mount`, its scan moved into the base frame when `reproject`.
    fn stop_distance(mount: Pose2, reproject: bool) -> f64 {
        let stop = SafetyStop::new(SafetyStopParams::default());
        let world = room_with(vec![disc("post", 3.0, 2.0, 0.2)]);
        let mut laser = Laser::new(LaserConfig {
            mount,
            ..LaserConfig::fan(1081)
        });
        let mut base = vec![0.0f32; 1081];
        for mm in 0..2000 {
            let x = 1.5 + mm as f64 * 1e-3;
            laser.measure(&world, 0.0, Pose2::new(x, 2.0, 0.0));
            let scan = laser.scan();
            let stopped = if reproject {
                let (moved, _) = scan.reproject_into(mount, &mut base);
                stop.check(&moved, VelocityCommand::new(0.3, 0.0)).is_err()
            } else {
                stop.check(&scan, VelocityCommand::new(0.3, 0.0)).is_err()
            };
            if stopped {
                // Distance from the base centre to the post's surface.
                return 3.0 - 0.2 - x;
            }
        }
        f64::NAN
    }

    #[test]
    fn mounted_sim_laser_stops_the_base_where_the_centred_one_does() {
        let centred = stop_distance(Pose2::new(0.0, 0.0, 0.0), false);
        // 0.22 m + 0.10 m + 0.3² / 2 m = 0.365 m.
        assert!((centred - 0.365).abs() < 0.003, "{centred}");
        for mount in [
            Pose2::new(0.2, 0.0, 0.0),
            Pose2::new(0.2, 0.0, 0.3),
            Pose2::new(0.1, 0.08, -0.4),
        ] {
            let mounted = stop_distance(mount, true);
            assert!(
                (mounted - centred).abs() < 0.003,
                "{mount:?}: {mounted} vs {centred}"
            );
            // Taken as centred, the mounted scan stops elsewhere: the rays start at the mount.
            let ignored = stop_distance(mount, false);
            assert!((ignored - centred).abs() > 0.05, "{mount:?}: ignored {ignored}");
        }
    }
}
