//! The files an installed `astron` needs without a source tree, compiled into the binary:
//! the café scenario `astron demo` runs by default, and the runtime config, recording and
//! latency budgets `astron bench latency` measures with. Each is the fixture of the same name
//! under `fixtures/`, byte for byte (a test holds them equal), so the source tree and the
//! installed binary run the same thing.
//!
//! The built-in knowledge (`astron`, `wdag`) is compiled into the planner the same way.

use std::path::Path;
use std::sync::Arc;

use planner::knowledge::Knowledge;
use planner::scenario::{parse_scenario, ScenarioError};
use planner::world::World;

use crate::config::RuntimeConfig;
use crate::onboard::{knowledge_of, LoadError};

/// `fixtures/scenarios/astron-exp2.json`: the café of ASTRON experiment 2.
pub const CAFE_SCENARIO: &str = include_str!("../../fixtures/scenarios/astron-exp2.json");

/// Where [`CAFE_SCENARIO`] lives in the source tree, for error messages.
pub const CAFE_SCENARIO_NAME: &str = "fixtures/scenarios/astron-exp2.json";

/// `fixtures/config/cafe-demo.toml`: the runtime config of the café demo and its recording.
pub const CAFE_CONFIG: &str = include_str!("../../fixtures/config/cafe-demo.toml");

/// Where [`CAFE_CONFIG`] lives in the source tree, for error messages.
pub const CAFE_CONFIG_NAME: &str = "fixtures/config/cafe-demo.toml";

/// `fixtures/recordings/cafe-demo.mcap`: a recorded café demo (every topic, 1.9 MB).
pub const CAFE_RECORDING: &[u8] = include_bytes!("../../fixtures/recordings/cafe-demo.mcap");

/// Where [`CAFE_RECORDING`] lives in the source tree, for error messages.
pub const CAFE_RECORDING_NAME: &str = "fixtures/recordings/cafe-demo.mcap";

/// `fixtures/config/latency-budgets.toml`: the `ci` and `strict` budgets of `astron bench
/// latency`.
pub const LATENCY_BUDGETS: &str = include_str!("../../fixtures/config/latency-budgets.toml");

/// Where [`LATENCY_BUDGETS`] lives in the source tree, for error messages.
pub const LATENCY_BUDGETS_NAME: &str = "fixtures/config/latency-budgets.toml";

/// The bundled café as `astron run` would load it: the config (errors name
/// [`CAFE_CONFIG_NAME`]), the scenario it names ([`CAFE_SCENARIO`]) and its knowledge.
pub fn cafe_runtime() -> Result<(RuntimeConfig, World, Arc<Knowledge>), LoadError> {
    let config = RuntimeConfig::parse(CAFE_CONFIG, Path::new(CAFE_CONFIG_NAME))?;
    let template = cafe_scenario()?;
    let knowledge = Arc::new(knowledge_of(&template)?);
    Ok((config, template, knowledge))
}

/// The bundled café scenario, parsed (errors name [`CAFE_SCENARIO_NAME`]).
pub fn cafe_scenario() -> Result<World, ScenarioError> {
    parse_scenario(CAFE_SCENARIO, Path::new(CAFE_SCENARIO_NAME))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fixture(name: &str) -> Vec<u8> {
        std::fs::read(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("..")
                .join(name),
        )
        .unwrap()
    }

    #[test]
    fn the_bundled_cafe_loads_as_its_files_do() {
        let (config, world, _) = cafe_runtime().unwrap();
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let (file_config, file_world, _) = crate::onboard::load(&root.join(CAFE_CONFIG_NAME)).unwrap();
        assert_eq!(world, file_world);
        assert_eq!(config.robot, file_config.robot);
        assert_eq!(config.control, file_config.control);
    }

    #[test]
    fn the_bundled_files_are_the_fixtures() {
        assert_eq!(CAFE_SCENARIO.as_bytes(), fixture(CAFE_SCENARIO_NAME));
        assert_eq!(CAFE_CONFIG.as_bytes(), fixture(CAFE_CONFIG_NAME));
        assert_eq!(CAFE_RECORDING, fixture(CAFE_RECORDING_NAME));
        assert_eq!(LATENCY_BUDGETS.as_bytes(), fixture(LATENCY_BUDGETS_NAME));
    }
}
