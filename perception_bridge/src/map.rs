//! The `map` topic ⇄ the planner's occupancy grid: a [`MapFrame`] from a mapping process (or
//! the ROS 2 bridge's `nav_msgs/OccupancyGrid`) becomes the world's static map
//! ([`planner::world::World::set_static_map`]), and a grid becomes a frame to publish.

use planner::occupancy::{GridError, OccupancyGrid};

use crate::wire::{Header, MapFrame, WireError, MAX_MAP_CELLS, MAX_MAP_SIDE};

/// Why a map frame did not become a grid, or a grid a frame.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum MapFrameError {
    /// The frame failed [`MapFrame::validated`].
    #[error("{0}")]
    Wire(WireError),
    /// The cells do not make a planner grid (resolution or extent beyond the planner's limits).
    #[error("{0}")]
    Grid(GridError),
    /// The grid is larger than a frame holds ([`MAX_MAP_CELLS`], [`MAX_MAP_SIDE`]).
    #[error("a grid of {width} × {height} cells does not fit a map frame ({MAX_MAP_CELLS} cells, {MAX_MAP_SIDE} a side)")]
    TooLarge {
        /// Columns.
        width: usize,
        /// Rows.
        height: usize,
    },
}

/// The grid of a map frame, validated by the wire's checks and then the planner's limits.
pub fn grid_from_frame(frame: &MapFrame) -> Result<OccupancyGrid, MapFrameError> {
    let cells = frame.validated().map_err(MapFrameError::Wire)?;
    OccupancyGrid::from_cells(
        frame.width as usize,
        frame.height as usize,
        frame.resolution,
        [frame.origin_x, frame.origin_y, frame.origin_yaw],
        cells.to_vec(),
    )
    .map_err(MapFrameError::Grid)
}

/// Writes `grid` into `frame` (a loaned sample, so the 1 MiB of cells is never on the stack).
pub fn write_frame(grid: &OccupancyGrid, header: Header, frame: &mut MapFrame) -> Result<(), MapFrameError> {
    let (width, height) = (grid.width(), grid.height());
    if width * height > MAX_MAP_CELLS || width > MAX_MAP_SIDE as usize || height > MAX_MAP_SIDE as usize {
        return Err(MapFrameError::TooLarge { width, height });
    }
    let [x, y, yaw] = grid.origin();
    frame.header = header;
    frame.resolution = grid.resolution();
    (frame.origin_x, frame.origin_y, frame.origin_yaw) = (x, y, yaw);
    (frame.width, frame.height) = (width as u32, height as u32);
    frame.count = (width * height) as u32;
    frame.cells[..width * height].copy_from_slice(grid.cells());
    frame.cells[width * height..].fill(0);
    Ok(())
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;

    /// A map frame is 1 MiB: build and check it on a thread with room for it.
    fn on_big_stack(test: impl FnOnce() + Send + 'static) {
        std::thread::Builder::new()
            .stack_size(64 << 20)
            .spawn(test)
            .unwrap()
            .join()
            .unwrap();
    }

    fn depot() -> OccupancyGrid {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        planner::occupancy::load_map(&root.join("fixtures/maps/depot.yaml")).unwrap()
    }

    #[test]
    fn the_depot_map_goes_through_a_frame_unchanged() {
        on_big_stack(|| {
            let grid = depot();
            let mut frame = Box::new(MapFrame::default());
            write_frame(&grid, Header { stamp_ns: 5, seq: 1 }, &mut frame).unwrap();
            assert_eq!(frame.count, 604 * 307);
            assert_eq!(grid_from_frame(&frame).unwrap(), grid);
        });
    }

    #[test]
    fn bad_frames_are_refused_naming_the_field() {
        on_big_stack(|| {
            let mut frame = Box::new(MapFrame::default());
            let cells = vec![0i8; 12];
            let grid = OccupancyGrid::from_cells(4, 3, 0.05, [0.0, 0.0, 0.0], cells).unwrap();
            write_frame(&grid, Header::default(), &mut frame).unwrap();
            assert!(grid_from_frame(&frame).is_ok());
            let field = |frame: &MapFrame| match grid_from_frame(frame) {
                Err(MapFrameError::Wire(error)) => error.field(),
                other => panic!("{other:?}"),
            };
            let good = frame.clone();
            frame.resolution = f64::NAN;
            assert_eq!(field(&frame), "map.resolution");
            *frame = *good;
            frame.origin_yaw = f64::INFINITY;
            assert_eq!(field(&frame), "map.origin_yaw");
            *frame = *good;
            frame.count = 11;
            assert_eq!(field(&frame), "map.count", "width · height mismatch");
            *frame = *good;
            frame.count = MAX_MAP_CELLS as u32 + 1;
            assert_eq!(field(&frame), "map.count", "over the maximum");
            *frame = *good;
            frame.width = MAX_MAP_SIDE + 1;
            assert_eq!(field(&frame), "map.width");
            *frame = *good;
            frame.cells[3] = -2;
            assert_eq!(field(&frame), "map.cells");
            *frame = *good;
            frame.resolution = 5.0;
            assert!(matches!(
                grid_from_frame(&frame),
                Err(MapFrameError::Grid(GridError::Resolution(_)))
            ));
        });
    }
}
