//! `astron map publish PATH.yaml`: a mapping process's stand-in. It reads a nav2 `map_server`
//! map with the planner's loader, and publishes it on `astron/<robot>/map` as a
//! [`MapFrame`] again and again at `--rate`: the topic keeps one map in its history, but only
//! while its publisher lives, so a runtime that starts later still gets it.

use std::path::{Path, PathBuf};
use std::time::Duration;

use perception_bridge::map::{write_frame, MapFrameError};
use perception_bridge::wire::{Header, MapFrame};
use planner::occupancy::{load_map, MapError};

use crate::platform::os;
use crate::transport::{service_name, IpcError, IpcRoot, MapTopic, Ports, Topic as _};

/// Why the map was not published.
#[derive(Debug, thiserror::Error)]
pub enum MapPublishError {
    /// The map file or its image was refused (the error names the file and line).
    #[error(transparent)]
    Load(Box<MapError>),
    /// The grid does not fit a map frame.
    #[error("{}: {source}", path.display())]
    Frame {
        /// The map file.
        path: PathBuf,
        /// Why.
        source: MapFrameError,
    },
    /// iceoryx2 failed.
    #[error(transparent)]
    Ipc(#[from] IpcError),
}

/// What `astron map publish` does.
#[derive(Debug, Clone)]
pub struct MapPublishOptions {
    /// The nav2 map YAML.
    pub path: PathBuf,
    /// The robot name (topic prefix).
    pub robot: String,
    /// Publications a second.
    pub rate_hz: f64,
    /// Stop after this many publications (default: until SIGINT / SIGTERM).
    pub count: Option<u64>,
}

/// The frame of the map file at `path`, on the heap (a frame is 1 MiB).
pub fn frame_of(path: &Path) -> Result<Box<MapFrame>, MapPublishError> {
    let grid = load_map(path).map_err(|error| MapPublishError::Load(Box::new(error)))?;
    let mut frame = MapFrame::new_boxed();
    write_frame(&grid, Header::default(), &mut frame).map_err(|source| MapPublishError::Frame {
        path: path.to_owned(),
        source,
    })?;
    Ok(frame)
}

/// Publishes the map of `options` until SIGINT / SIGTERM or `count` publications; returns
/// how many were sent.
pub fn publish(options: &MapPublishOptions, root: &IpcRoot) -> Result<u64, MapPublishError> {
    let _span = tracing::info_span!("map", robot = %options.robot).entered();
    let mut frame = frame_of(&options.path)?;
    os::install_termination_handler();
    let ports = Ports::new(
        root,
        &options.robot,
        &format!("astron/{}/map-publisher-{}", options.robot, std::process::id()),
    )?;
    let mut publisher = ports.publisher::<MapTopic>()?;
    tracing::info!(
        "publishing {} ({} × {} cells at {} m) on {} at {} Hz",
        options.path.display(),
        frame.width,
        frame.height,
        frame.resolution,
        service_name(&options.robot, MapTopic::NAME),
        options.rate_hz
    );
    let period = Duration::from_secs_f64(1.0 / options.rate_hz);
    let mut sent = 0;
    while !os::termination_requested() && options.count.is_none_or(|count| sent < count) {
        // The map's stamp is when it was sent; the same map each time, numbered anew.
        frame.header.stamp_ns = os::monotonic_ns();
        publisher.publish_from(&frame)?;
        sent += 1;
        if options.count.is_some_and(|count| sent >= count) {
            break;
        }
        // Short sleeps, so SIGTERM ends the publisher promptly at low rates.
        let until = os::monotonic_ns() + period.as_nanos() as u64;
        while !os::termination_requested() && os::monotonic_ns() < until {
            std::thread::sleep(Duration::from_millis(10).min(period));
        }
    }
    tracing::info!("{sent} publication(s)");
    Ok(sent)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn workspace(path: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path)
    }

    #[test]
    fn a_nav2_map_becomes_the_frame_the_planner_reads_back() {
        let path = workspace("fixtures/maps/depot.yaml");
        let frame = frame_of(&path).unwrap();
        let grid = perception_bridge::map::grid_from_frame(&frame).unwrap();
        assert_eq!(grid, load_map(&path).unwrap());
    }

    #[test]
    fn a_missing_map_file_is_named() {
        let path = workspace("fixtures/maps/no-such-map.yaml");
        let error = frame_of(&path).unwrap_err().to_string();
        assert!(error.contains("no-such-map.yaml"), "{error}");
    }
}
