//! `astron map publish PATH.yaml [--robot R] [--rate HZ] [--count N]`: a nav2 map on the `map`
//! topic (`runtime::processes::map_publisher`).

use std::path::PathBuf;

use runtime::config::ranges;
use runtime::processes::map_publisher::{self, MapPublishOptions};

/// Command-line options of `astron map`.
#[derive(Debug, clap::Args)]
pub struct MapArgs {
    /// What to do.
    #[command(subcommand)]
    pub what: MapCommand,
}

/// The map subcommands.
#[derive(Debug, clap::Subcommand)]
pub enum MapCommand {
    /// Publish a nav2 map_server map (YAML and its PGM/PNG image) on astron/<robot>/map until
    /// Ctrl-C, repeating it so a runtime started later gets it too.
    Publish {
        /// The map's YAML file.
        path: PathBuf,
        /// Topic prefix of the runtime (its config's `robot`).
        #[arg(long, default_value = "robot")]
        robot: String,
        /// Publications a second.
        #[arg(long, default_value_t = 1.0, value_parser = super::within(ranges::MAP_RATE_HZ))]
        rate: f64,
        /// Stop after this many publications.
        #[arg(long)]
        count: Option<u64>,
        /// The iceoryx2 root.
        #[command(flatten)]
        ipc: super::IpcArgs,
    },
}

/// Publishes the map.
pub fn run(args: &MapArgs) -> anyhow::Result<()> {
    match &args.what {
        MapCommand::Publish {
            path,
            robot,
            rate,
            count,
            ipc,
        } => {
            let root = ipc.open()?;
            let options = MapPublishOptions {
                path: path.clone(),
                robot: robot.clone(),
                rate_hz: *rate,
                count: *count,
            };
            map_publisher::publish(&options, &root)?;
            Ok(())
        }
    }
}
