//! Simulation fixtures (`fixtures/sim/*.json`): a scenario plus what the planner does not
//! know — obstacles that are not in the map, people who step in, inputs that go stale, sensor
//! noise.
//!
//! ```json
//! { "scenario": "../scenarios/controllers-open-room.json",
//!   "obstacles": [ { "id": "person", "shape": { "circle": 0.25 }, "pose": [3.0, 1.0, 0.0],
//!                    "appears_at": 0.0, "vanishes_at": null,
//!                    "velocity": [0.0, 1.0], "moving": [2.0, 3.5] } ],
//!   "stale": [ { "input": "scan", "from": 2.0, "until": 3.0 } ],
//!   "noise": { "range_sigma": 0.01, "seed": 7 } }
//! ```
//!
//! `scenario` is relative to the fixture file. Every field but `scenario` is optional; unknown
//! fields are errors.

use std::path::{Path, PathBuf};

use controllers::math::{Pose2, Vec2};
use planner::geometry::Shape;
use planner::scenario::{load_scenario, ScenarioError};
use planner::world::World;
use serde::Deserialize;

use runtime::sim::laser::RangeNoise;
use runtime::sim::scene::{Motion, SimObstacle, SimScene};

use super::closed_loop::{StaleInputKind, StaleWindow};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FixtureFile {
    scenario: PathBuf,
    #[serde(default)]
    obstacles: Vec<ObstacleFile>,
    #[serde(default)]
    stale: Vec<StaleFile>,
    #[serde(default)]
    noise: Option<NoiseFile>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ObstacleFile {
    id: String,
    shape: ShapeFile,
    pose: [f64; 3],
    #[serde(default)]
    appears_at: Option<f64>,
    #[serde(default)]
    vanishes_at: Option<f64>,
    #[serde(default)]
    velocity: Option<[f64; 2]>,
    #[serde(default)]
    moving: Option<[f64; 2]>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
enum ShapeFile {
    Circle(f64),
    Rect([f64; 2]),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct StaleFile {
    input: StaleInputFile,
    from: f64,
    until: f64,
}

#[derive(Debug, Deserialize)]
#[serde(rename_all = "snake_case")]
enum StaleInputFile {
    Scan,
    Pose,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct NoiseFile {
    range_sigma: f64,
    seed: u64,
}

/// A loaded simulation fixture.
#[derive(Debug, Clone, PartialEq)]
pub struct SimFixture {
    /// The scenario, as the planner sees it.
    pub world: World,
    /// The simulated world: the scenario's obstacles plus the unknown ones.
    pub scene: SimScene,
    /// Stale-input windows.
    pub stale: Vec<StaleWindow>,
    /// Range noise.
    pub noise: Option<RangeNoise>,
}

/// Why a simulation fixture was rejected.
#[derive(Debug, thiserror::Error)]
pub enum SimFixtureError {
    /// The fixture file could not be read.
    #[error("{file}: cannot read the file: {source}")]
    Io {
        /// The file.
        file: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The fixture is not valid JSON of the documented shape (serde_json names line and column).
    #[error("{file}: {source}")]
    Parse {
        /// The file.
        file: PathBuf,
        /// The parse error.
        source: serde_json::Error,
    },
    /// A value is out of range (a negative size, a window that ends before it starts).
    #[error("{file}: {field}: {message}")]
    Invalid {
        /// The file.
        file: PathBuf,
        /// The field, as a path into the document.
        field: String,
        /// What is wrong.
        message: &'static str,
    },
    /// The scenario it names was rejected.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
}

/// Loads a simulation fixture and the scenario it names.
pub fn load_sim_fixture(path: &Path) -> Result<SimFixture, SimFixtureError> {
    let text = std::fs::read_to_string(path).map_err(|source| SimFixtureError::Io {
        file: path.to_owned(),
        source,
    })?;
    let file: FixtureFile = serde_json::from_str(&text).map_err(|source| SimFixtureError::Parse {
        file: path.to_owned(),
        source,
    })?;
    let invalid = |field: String, message| SimFixtureError::Invalid {
        file: path.to_owned(),
        field,
        message,
    };
    let scenario_path = path.parent().unwrap_or(Path::new(".")).join(&file.scenario);
    let world = load_scenario(&scenario_path)?;
    let mut scene = SimScene::from_world(&world);
    for (index, obstacle) in file.obstacles.into_iter().enumerate() {
        let shape = match obstacle.shape {
            ShapeFile::Circle(radius) if radius > 0.0 && radius.is_finite() => Shape::Circle { radius },
            ShapeFile::Rect([length, width])
                if length > 0.0 && width > 0.0 && (length + width).is_finite() =>
            {
                Shape::Rect { length, width }
            }
            _ => {
                return Err(invalid(
                    format!("obstacles[{index}].shape"),
                    "sizes must be positive",
                ))
            }
        };
        let [x, y, yaw] = obstacle.pose;
        if !(x.is_finite() && y.is_finite() && yaw.is_finite()) {
            return Err(invalid(format!("obstacles[{index}].pose"), "must be finite"));
        }
        let [moving_from, moving_until] = obstacle.moving.unwrap_or([0.0, 0.0]);
        if moving_until < moving_from {
            return Err(invalid(
                format!("obstacles[{index}].moving"),
                "ends before it starts",
            ));
        }
        let [vx, vy] = obstacle.velocity.unwrap_or([0.0, 0.0]);
        scene.obstacles.push(SimObstacle {
            name: obstacle.id,
            shape,
            pose: Pose2::new(x, y, yaw),
            known: false,
            motion: Motion {
                appears_at: obstacle.appears_at.unwrap_or(f64::NEG_INFINITY),
                vanishes_at: obstacle.vanishes_at.unwrap_or(f64::INFINITY),
                velocity: Vec2::new(vx, vy),
                moving_from,
                moving_until,
            },
        });
    }
    let mut stale = Vec::new();
    for (index, window) in file.stale.into_iter().enumerate() {
        // A NaN bound is as wrong as a reversed window.
        if window.until.is_nan() || window.from.is_nan() || window.until < window.from {
            return Err(invalid(format!("stale[{index}]"), "ends before it starts"));
        }
        stale.push(StaleWindow {
            input: match window.input {
                StaleInputFile::Scan => StaleInputKind::Scan,
                StaleInputFile::Pose => StaleInputKind::Pose,
            },
            from: window.from,
            until: window.until,
        });
    }
    let noise = match file.noise {
        Some(noise) if !noise.range_sigma.is_finite() || noise.range_sigma < 0.0 => {
            return Err(invalid(
                "noise.range_sigma".to_owned(),
                "must be finite and non-negative",
            ))
        }
        Some(noise) => Some(RangeNoise {
            sigma: noise.range_sigma,
            seed: noise.seed,
        }),
        None => None,
    };
    Ok(SimFixture {
        world,
        scene,
        stale,
        noise,
    })
}
