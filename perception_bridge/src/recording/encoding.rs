//! What a recording or an export says about itself: the message and schema encodings of its
//! channels and the MCAP header's profile and library. A leaf: the writer, the reader and the
//! export name these; `recording` re-exports them.

/// Message and schema encoding of a recording.
pub const POSTCARD: &str = "postcard";
/// Message encoding of an export.
pub const JSON: &str = "json";
/// Schema encoding of an export.
pub const JSON_SCHEMA: &str = "jsonschema";
/// MCAP header profile of recordings and exports.
pub const PROFILE: &str = "astron";
/// MCAP header library of recordings and exports. Without a version number, so a rebuild
/// writes the same bytes; the schema names carry the format versions.
pub const LIBRARY: &str = "astron perception_bridge";
