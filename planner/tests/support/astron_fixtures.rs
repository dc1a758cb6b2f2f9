//! The bundled ASTRON fixtures that the `astron` bench and the `astron_report` example measure.

use std::path::Path;

use planner::scenario::load_scenario;
use planner::world::World;

/// The ASTRON fixtures of BENCHMARKS.md, in table order.
pub const FIXTURES: [&str; 5] = [
    "astron-exp2",
    "astron-exp3-robot1",
    "astron-exp3-robot2",
    "astron-exp3-robot3",
    "astron-exp3-robot4",
];

/// `fixtures/scenarios/<name>.json`, loaded.
pub fn fixture(name: &str) -> World {
    load_scenario(&Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../fixtures/scenarios/{name}.json")))
        .unwrap()
}
