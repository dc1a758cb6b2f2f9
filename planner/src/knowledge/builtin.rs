//! What is built in: the dissertation's two knowledge files, parsed by the same loader as any
//! user file.

use std::path::Path;

use super::model::Knowledge;
use super::parse::parse_knowledge;

/// The built-in ASTRON knowledge file.
pub const ASTRON_KNOWLEDGE: &str = include_str!("../../knowledge/astron.json");
/// The built-in WDAG knowledge file.
pub const WDAG_KNOWLEDGE: &str = include_str!("../../knowledge/wdag.json");

impl Knowledge {
    /// The dissertation's ASTRON knowledge (Tables 2.1, 2.2, 2.5; one change).
    pub fn astron() -> Self {
        parse_knowledge(ASTRON_KNOWLEDGE, Path::new("planner/knowledge/astron.json"))
            .unwrap_or_else(|error| panic!("the built-in ASTRON knowledge is valid: {error}"))
    }

    /// The dissertation's WDAG knowledge (Table 3.1, §3.5; any number of changes).
    pub fn wdag() -> Self {
        parse_knowledge(WDAG_KNOWLEDGE, Path::new("planner/knowledge/wdag.json"))
            .unwrap_or_else(|error| panic!("the built-in WDAG knowledge is valid: {error}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::knowledge::model::Positions;
    use crate::mpf::handover::DEFAULT_ACTION_POSITION_THRESHOLD;
    use crate::mpf::sensing::ImageCharacteristic;

    #[test]
    fn builtin_knowledge_files_parse() {
        let astron = Knowledge::astron();
        assert_eq!(
            astron
                .actions
                .iter()
                .map(|a| a.label.as_str())
                .collect::<Vec<_>>(),
            ["speech1", "speech2", "manipulation"]
        );
        assert_eq!(astron.max_changes, Some(1));
        let wdag = Knowledge::wdag();
        assert_eq!(
            wdag.actions.iter().map(|a| a.label.as_str()).collect::<Vec<_>>(),
            ["pick_up", "place", "push", "speech", "dont_disturb", "handover"]
        );
        assert_eq!(wdag.max_changes, None);
    }

    #[test]
    fn builtin_handover_takes_local_minima_of_the_default_model() {
        let wdag = Knowledge::wdag();
        let handover = wdag.actions.iter().find(|a| a.label == "handover").unwrap();
        assert_eq!(handover.positions, Positions::LocalMinima);
        let model = handover.action_model.as_ref().unwrap();
        assert_eq!(
            model.expression.text(),
            crate::mpf::handover::DEFAULT_HANDOVER_MODEL
        );
        assert_eq!(model.threshold, DEFAULT_ACTION_POSITION_THRESHOLD);
        assert_eq!(wdag.image_characteristic, ImageCharacteristic::BuiltIn);
    }
}
