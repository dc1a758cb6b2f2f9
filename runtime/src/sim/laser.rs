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

/// Geometry and noise of the simulated laser, centred on the robot.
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

    /// Measures from `pose` at `time`: true ranges plus noise, clamped into the valid range.
    pub fn measure(&mut self, world: &SimScene, time: f64, pose: Pose2) {
        let config = self.config;
        world.cast_scan(
            time,
            pose,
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
