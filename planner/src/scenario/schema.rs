//! The scenario file's schema (DESIGN.md §4) as serde types: strict, every object rejects
//! unknown fields, fixed-size arrays reject any other length, a shape names `rect` or `circle`.
//! What the types cannot express is checked in [`super::check`].

use std::fmt;
use std::marker::PhantomData;

use serde::de::{self, IgnoredAny, SeqAccess, Visitor};
use serde::{Deserialize, Deserializer};

use crate::world::DEFAULT_WALL_THICKNESS;

/// Recognition reliability assumed for every person when a scenario's `approach` gives none.
pub const DEFAULT_RELIABILITY: f64 = 0.8;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ScenarioFile {
    pub(super) name: String,
    pub(super) map: MapFile,
    #[serde(default)]
    pub(super) walls: Vec<WallFile>,
    #[serde(default)]
    pub(super) objects: Vec<ObjectFile>,
    pub(super) robot: RobotFile,
    /// Optional: `astron run` takes tasks from `task/request` (DESIGN.md §4).
    pub(super) task: Option<TaskFile>,
    pub(super) knowledge: Option<String>,
}

/// Either the rectangle `{"min": [x, y], "max": [x, y]}` or `{"occupancy": "PATH.yaml"}` (a nav2
/// map file relative to the scenario); which one is checked in [`super::check`].
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct MapFile {
    pub(super) min: Option<Fixed<f64, 2>>,
    pub(super) max: Option<Fixed<f64, 2>>,
    pub(super) occupancy: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct WallFile {
    pub(super) from: Fixed<f64, 2>,
    pub(super) to: Fixed<f64, 2>,
    #[serde(default = "default_wall_thickness")]
    pub(super) thickness: f64,
}

fn default_wall_thickness() -> f64 {
    DEFAULT_WALL_THICKNESS
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ObjectFile {
    pub(super) id: String,
    pub(super) label: String,
    pub(super) pose: Option<Fixed<f64, 3>>,
    pub(super) shape: Option<ShapeFile>,
    pub(super) seated_on: Option<String>,
    pub(super) on: Option<String>,
}

/// `{"rect": [length, width]}` or `{"circle": radius}`. Read as a struct with two optional
/// fields so that a shape naming both kinds gets a schema error rather than serde_json's
/// misleading syntax error for a second key in an externally tagged enum.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ShapeFile {
    pub(super) rect: Option<Fixed<f64, 2>>,
    pub(super) circle: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RobotFile {
    pub(super) footprint: ShapeFile,
    pub(super) subsystems: Vec<String>,
    pub(super) actions: Option<Vec<String>>,
    pub(super) pose: Fixed<f64, 3>,
    pub(super) holding: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct TaskFile {
    pub(super) goal: Option<Fixed<f64, 2>>,
    pub(super) goal_tolerance: Option<f64>,
    pub(super) goal_scene: Option<Vec<Fixed<String, 3>>>,
    pub(super) approach: Option<ApproachFile>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ApproachFile {
    pub(super) people: Vec<String>,
    pub(super) voice_importance: f64,
    #[serde(default = "default_reliability")]
    pub(super) reliability: f64,
}

fn default_reliability() -> f64 {
    DEFAULT_RELIABILITY
}

/// A JSON array of exactly `N` elements. serde's own `[T; N]` reports extra elements as a
/// syntax error ("trailing characters"); this one reports any wrong length as a schema error.
#[derive(Debug)]
pub(super) struct Fixed<T, const N: usize>(pub(super) [T; N]);

impl<'de, T: Deserialize<'de>, const N: usize> Deserialize<'de> for Fixed<T, N> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_seq(FixedVisitor::<T, N>(PhantomData))
    }
}

struct FixedVisitor<T, const N: usize>(PhantomData<T>);

impl<'de, T: Deserialize<'de>, const N: usize> Visitor<'de> for FixedVisitor<T, N> {
    type Value = Fixed<T, N>;

    fn expecting(&self, formatter: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(formatter, "an array of {N} elements")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        let mut items = Vec::with_capacity(N);
        while items.len() < N {
            match seq.next_element()? {
                Some(item) => items.push(item),
                None => return Err(de::Error::invalid_length(items.len(), &self)),
            }
        }
        let mut extra = 0;
        while seq.next_element::<IgnoredAny>()?.is_some() {
            extra += 1;
        }
        if extra > 0 {
            return Err(de::Error::invalid_length(N + extra, &self));
        }
        items
            .try_into()
            .map(Fixed)
            .map_err(|items: Vec<T>| de::Error::invalid_length(items.len(), &self))
    }
}
