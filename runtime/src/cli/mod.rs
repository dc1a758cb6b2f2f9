//! The subcommands of the `astron` binary: each parses its options, calls the library and
//! prints. Only here and in `main` are errors `anyhow` (DESIGN.md §5: they name the file, the
//! position and the field).

use std::path::{Path, PathBuf};

use anyhow::Context as _;
use planner::knowledge::{load_knowledge, Knowledge};
use planner::world::{KnowledgeChoice, World};
use runtime::config::{ranges, Range};
use runtime::transport::IpcRoot;

/// `astron approach`: the multimodal potential field of an approach task.
pub mod approach;
/// `astron base-driver`.
pub mod base_driver;
/// `astron bench latency`.
pub mod bench;
/// `astron bridge`.
pub mod bridge;
/// `astron demo`.
pub mod demo;
/// `astron map publish`.
pub mod map;
/// `astron plan`.
pub mod plan;
/// `astron plan`'s report: JSON (DESIGN.md §5) and text.
pub mod plan_report;
/// `astron record`, `replay`, `export`, `recover`.
pub mod recording;
/// `astron run`, live or against a recording.
pub mod run;
/// `astron sim-world`.
pub mod sim_world;
/// `astron task`.
pub mod task;
/// `astron view`.
pub mod view;

/// A clap value parser for a number within `range` ([`runtime::config::ranges`]): an
/// out-of-range flag is a usage error (exit 1) that names the flag and the range.
pub fn within(range: Range) -> impl Fn(&str) -> Result<f64, String> + Clone + Send + Sync + 'static {
    move |text| {
        let value: f64 = text
            .trim()
            .parse()
            .map_err(|error| format!("{text:?}: {error}"))?;
        if value.is_finite() && (range.min..=range.max).contains(&value) {
            Ok(value)
        } else {
            Err(range.explain(value))
        }
    }
}

/// A sensor's mounting on the base from a `X,Y,YAW` flag, checked against the config's
/// ranges for `frames.*_mount` (x, y within [`ranges::MOUNT_OFFSET_M`], yaw within
/// [`ranges::MOUNT_YAW_RAD`]).
pub fn mount(values: &[f64], flag: &'static str) -> anyhow::Result<[f64; 3]> {
    let [x, y, yaw] =
        <[f64; 3]>::try_from(values).map_err(|_| anyhow::anyhow!("{flag}: expected X,Y,YAW"))?;
    for (value, range) in [
        (x, ranges::MOUNT_OFFSET_M),
        (y, ranges::MOUNT_OFFSET_M),
        (yaw, ranges::MOUNT_YAW_RAD),
    ] {
        range
            .check(value, flag)
            .map_err(|invalid| anyhow::anyhow!("{invalid}"))?;
    }
    Ok([x, y, yaw])
}

/// Where the stack's iceoryx2 state lives: an option of every subcommand that opens iceoryx2.
#[derive(Debug, Clone, clap::Args)]
pub struct IpcArgs {
    /// The stack's iceoryx2 root folder; every process of one stack must name the same
    /// (default: systemd's $RUNTIME_DIRECTORY, else /tmp/astron-<uid>). Created with mode 0700
    /// when missing; refused when it belongs to another user or others can write it.
    #[arg(long, value_name = "DIR")]
    pub ipc_root: Option<PathBuf>,
}

impl IpcArgs {
    /// The root, checked.
    pub fn open(&self) -> anyhow::Result<IpcRoot> {
        Ok(IpcRoot::resolve(self.ipc_root.as_deref())?)
    }
}

/// What a command ended with, for the exit code.
pub enum Outcome {
    /// Done: a plan was found, a run's task done (exit 0).
    Reached,
    /// No strategy reaches the goal, or a run ended without its task done (exit 2).
    Unreachable,
}

impl Outcome {
    /// A process that ends without its task done exits 2, like a plan that reaches nothing.
    pub fn done_or_unreachable(done: bool) -> Self {
        if done {
            Outcome::Reached
        } else {
            Outcome::Unreachable
        }
    }
}

/// The knowledge `--knowledge` names (`astron`, `wdag` or a file), else the scenario's.
pub fn resolve_knowledge(world: &World, argument: Option<&str>) -> anyhow::Result<Knowledge> {
    let choice = match argument {
        None => world.knowledge.clone(),
        Some("astron") => KnowledgeChoice::Astron,
        Some("wdag") => KnowledgeChoice::Wdag,
        Some(path) => KnowledgeChoice::File(PathBuf::from(path)),
    };
    match choice {
        KnowledgeChoice::Astron => Ok(Knowledge::astron()),
        KnowledgeChoice::Wdag => Ok(Knowledge::wdag()),
        KnowledgeChoice::File(path) => Ok(load_knowledge(&path)?),
    }
}

/// Writes `contents` to `path`, making its folder.
pub fn write_file(path: &Path, contents: &str) -> anyhow::Result<()> {
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).with_context(|| format!("creating {}", parent.display()))?;
    }
    std::fs::write(path, contents).with_context(|| format!("writing {}", path.display()))
}
