//! The subcommands that only the `astron` binary has: planning and approach reports.

/// `astron approach`: the multimodal potential field of an approach task.
pub mod approach;
/// `astron plan`'s report: JSON (DESIGN.md §5) and text.
pub mod plan_report;
