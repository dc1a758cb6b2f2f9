//! Foxglove, and only here: astron's topics as Foxglove's well-known messages
//! ([`convert`]), written into an MCAP file beside the raw topics ([`export`]: `astron export
//! --foxglove`, `astron record --foxglove`) or served live over Foxglove's WebSocket protocol
//! ([`live`]: `astron run --foxglove`, `astron demo --foxglove`). The messages and their schemas are the Foxglove
//! SDK's own (the `foxglove` crate), so what Foxglove's 3D panel, plots and log panel read is
//! exactly what it expects; the layout in `fixtures/foxglove/astron.json` opens them.

pub mod convert;
pub mod export;
pub mod live;

pub use convert::{Converter, FoxChannel, FoxMessage, Outline};
pub use export::{export_foxglove, ClockSource, FoxSink, FoxgloveExportError, FoxgloveFile, FoxgloveSummary};
