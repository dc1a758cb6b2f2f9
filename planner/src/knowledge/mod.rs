//! Prior knowledge of actions: subsystem-level affordances, precondition patterns over the scene
//! graph, effects, action distances and positions, and costs.
//!
//! Two built-in knowledge sets, each kept as a readable JSON file beside this crate and parsed by
//! the same loader as any user file:
//! - [`Knowledge::astron`] (`planner/knowledge/astron.json`): ASTRON, Tables 2.1, 2.2 and 2.5 of
//!   the dissertation: speech1, speech2 and manipulation, each removing an object, at most one
//!   change per plan (Algorithm 3);
//! - [`Knowledge::wdag`] (`planner/knowledge/wdag.json`): the WDAG, Table 3.1 and §3.5: pick up,
//!   place, push, speech, don't disturb and handover, any number of changes.
//!
//! The file format is documented in `fixtures/knowledge/README.md`.
//!
//! `model.rs` is what the planner uses (re-exported here); `schema.rs` is the file's serde
//! types; `parse.rs` turns a file into the model and names the field of every error;
//! `builtin.rs` holds the two built-in files. Children import only their siblings, never this
//! file, so no two files import each other.

mod builtin;
mod model;
mod parse;
mod schema;

pub use builtin::{ASTRON_KNOWLEDGE, WDAG_KNOWLEDGE};
pub use model::{
    ActionInstance, ActionKnowledge, ActionModel, Change, EffectOp, Knowledge, MeasuredFrom, Positions,
};
pub use parse::{load_knowledge, parse_knowledge, KnowledgeError, KnowledgeErrorKind};
pub use schema::KNOWN_LABELS;
