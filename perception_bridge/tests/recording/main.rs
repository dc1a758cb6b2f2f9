//! Recording files end to end (`perception_bridge::recording`), through the public API and the
//! `mcap` crate's own reader as the independent MCAP reader.
//!
//! Module map:
//! - `support`: a deterministic simulated robot stream of every topic, and writing helpers.
//! - `files`: round trips, the `mcap` crate reading our files, chunking by size and time,
//!   determinism, the fixture `fixtures/recordings/every_topic.mcap`, the JSON export.
//! - `crash`: a killed writer leaves a complete MCAP of its closed chunks (after every chunk,
//!   read strictly and by the `mcap` crate), metadata records, no recording overwritten.
//! - `damage`: truncation at many offsets (salvage returns exactly the
//!   complete chunks), every single-byte corruption, unknown schemas, topics and encodings.
//! - `fuzz`: proptest of the decoders and the reader on arbitrary and mutated input.

mod crash;
mod damage;
mod files;
mod fuzz;
mod support;
