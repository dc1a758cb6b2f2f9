//! The `map` topic at run time: a mapping process replaces the static map, and the worker
//! re-plans on it.
//!
//! A map frame is up to 1 MiB of cells ([`perception_bridge::wire::MAX_MAP_CELLS`]), and
//! turning it into the planner's grid ([`grid_from_frame`]: validation, the distance transform)
//! takes about 20 ms on the depot map, so none of it happens in a tick:
//!
//! - on the robot, [`MapReceiver`] is a thread of the runtime with its own iceoryx2 node that
//!   reads the newest frame in place in shared memory, converts it, and hands the finished
//!   grid (an `Arc`) or the refusal to the loop over a bounded channel ([`MAP_QUEUE`], the
//!   oldest news dropped when full); in replay the recording's frames are converted inline
//!   ([`convert`]), so a replay stays deterministic;
//! - the loop ([`MapUpdates::take`], one `try_recv` a tick) counts and logs what came, and on
//!   a good grid swaps its scenario template's static map and the worker's
//!   ([`PlanService::set_static_map`](super::PlanService::set_static_map)) — moving an `Arc`,
//!   no copy of the cells — and asks for a re-plan ([`ReplanReason::MapChanged`]); the worker
//!   rebuilds the movement graph from the new grid off the loop, and the executor adopts the
//!   answer as it adopts any re-plan. A re-plan on a new map that reaches nothing ends the task
//!   as failed, with the planner's reason in `task/status`.
//!
//! A frame that fails validation (a zero or too large side, `count ≠ width · height`, a cell
//! value outside −1 and 0–100, a non-finite or out-of-range resolution or origin) is refused,
//! counted, logged once per run of refusals, and the last good map stays.
//!
//! [`ReplanReason::MapChanged`]: super::worker::ReplanReason::MapChanged

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use crossbeam_channel::{bounded, Receiver, Sender, TrySendError};
use perception_bridge::map::{grid_from_frame, MapFrameError};
use perception_bridge::wire::{Header, MapFrame};
use planner::occupancy::OccupancyGrid;
use serde::Serialize;

use crate::platform::os;
use crate::transport::{IpcError, IpcRoot, MapTopic, Ports, Subscriber};

/// A good map, converted: the grid the world's static map becomes.
#[derive(Debug, Clone)]
pub struct MapUpdate {
    /// The planner's grid, shared by the loop's template and the worker's.
    pub grid: Arc<OccupancyGrid>,
    /// The frame's header (stamp and the publisher's sequence number).
    pub header: Header,
    /// When the frame was taken off the topic (monotonic ns; in replay, the loop time).
    pub received_ns: u64,
    /// Time to validate and convert it, milliseconds.
    pub convert_ms: f64,
}

/// A frame that was refused, and why.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapRefusal {
    /// The frame's header.
    pub header: Header,
    /// The first check it failed.
    pub error: MapFrameError,
}

/// What became of one map frame.
pub type MapNews = Result<MapUpdate, MapRefusal>;

/// Validates and converts `frame` ([`grid_from_frame`]), timing it; `received_ns` is when it
/// was taken off the topic. Pure but for the timing; the caller chooses the thread.
pub fn convert(frame: &MapFrame, received_ns: u64) -> MapNews {
    let started = os::monotonic_ns();
    let header = frame.header;
    match grid_from_frame(frame) {
        Ok(grid) => Ok(MapUpdate {
            grid: Arc::new(grid),
            header,
            received_ns,
            convert_ms: (os::monotonic_ns() - started) as f64 * 1e-6,
        }),
        Err(error) => Err(MapRefusal { header, error }),
    }
}

/// The receiving side's memory of the last map it converted: a mapping process repeats its
/// map (so that late subscribers get it), and a repeat must not make the task re-plan every
/// second. Used by the receiver thread and by replay alike.
#[derive(Debug, Default)]
pub struct MapIntake {
    /// Resolution, origin and size of the last good frame, and its cells.
    last: Option<([f64; 4], [u32; 2], Vec<i8>)>,
    /// Frames equal to the last good one, dropped.
    pub repeats: u64,
}

impl MapIntake {
    /// What became of `frame` ([`convert`]), or `None` when it repeats the last good map
    /// (same resolution, origin, size and cells; its stamp and number may differ).
    pub fn take(&mut self, frame: &MapFrame, received_ns: u64) -> Option<MapNews> {
        let geometry = [frame.resolution, frame.origin_x, frame.origin_y, frame.origin_yaw];
        let size = [frame.width, frame.height];
        let used = &frame.cells[..(frame.count as usize).min(frame.cells.len())];
        if let Some((last_geometry, last_size, cells)) = &self.last {
            if *last_geometry == geometry && *last_size == size && cells.as_slice() == used {
                self.repeats += 1;
                return None;
            }
        }
        let news = convert(frame, received_ns);
        if news.is_ok() {
            self.last = Some((geometry, size, used.to_vec()));
        }
        Some(news)
    }
}

/// News the receiver thread holds for the loop: a few seconds of a mapping process's 1 Hz.
pub const MAP_QUEUE: usize = 4;

/// How often the receiver looks at the topic: a map adds at most this to its way to a plan.
pub const MAP_POLL: Duration = Duration::from_millis(5);

/// The loop's end of the map receiver thread.
pub struct MapReceiver {
    news: Receiver<MapNews>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl std::fmt::Debug for MapReceiver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MapReceiver").finish_non_exhaustive()
    }
}

/// Why the map receiver could not start.
#[derive(Debug, thiserror::Error)]
pub enum MapReceiverError {
    /// Its iceoryx2 node or subscriber.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// Its thread.
    #[error("starting the map receiver thread")]
    Thread(#[source] std::io::Error),
}

impl MapReceiver {
    /// Starts the receiver of `astron/<robot>/map` under `root`. Its subscriber exists when
    /// this returns, so the map a publisher keeps in its history (history 1) is received first.
    pub fn spawn(root: &IpcRoot, robot: &str) -> Result<Self, MapReceiverError> {
        let (to_loop, news) = bounded(MAP_QUEUE);
        let stale = news.clone();
        let stop = Arc::new(AtomicBool::new(false));
        let stopped = stop.clone();
        let (ready, started) = bounded(1);
        let (root, robot) = (root.clone(), robot.to_string());
        // The process's span, so that this thread's lines say whose they are.
        let span = tracing::Span::current();
        let thread = std::thread::Builder::new()
            .name("astron-map".to_string())
            .spawn(move || {
                let _span = span.entered();
                // Converting a map takes tens of milliseconds: never at the loop's priority.
                let _ = os::set_normal_scheduling();
                let subscriber = Ports::new(&root, &robot, &format!("astron/{robot}/runtime-map"))
                    .and_then(|ports| Ok((ports.subscriber::<MapTopic>()?, ports)));
                let (subscriber, _ports) = match subscriber {
                    Ok(subscriber) => {
                        let _ = ready.send(Ok(()));
                        subscriber
                    }
                    Err(error) => {
                        let _ = ready.send(Err(error));
                        return;
                    }
                };
                let mut intake = MapIntake::default();
                while !stopped.load(Ordering::Relaxed) {
                    if let Err(error) = receive(&subscriber, &mut intake, &to_loop, &stale) {
                        tracing::warn!("map receiver: {error}");
                    }
                    std::thread::sleep(MAP_POLL);
                }
            })
            .map_err(MapReceiverError::Thread)?;
        match started.recv() {
            Ok(Ok(())) => Ok(Self {
                news,
                stop,
                thread: Some(thread),
            }),
            Ok(Err(error)) => Err(error.into()),
            Err(_) => Err(MapReceiverError::Thread(std::io::Error::other(
                "the map receiver ended",
            ))),
        }
    }

    /// The next news, if any; never blocks.
    pub fn try_take(&self) -> Option<MapNews> {
        self.news.try_recv().ok()
    }
}

/// Converts the newest waiting frame, in place in shared memory, and queues what became of it
/// (older waiting frames are superseded: the newest map wins; a repeat of the last good map is
/// dropped).
fn receive(
    subscriber: &Subscriber<MapTopic>,
    intake: &mut MapIntake,
    to_loop: &Sender<MapNews>,
    stale: &Receiver<MapNews>,
) -> Result<(), IpcError> {
    let mut news = None;
    subscriber.visit_newest(|frame| news = intake.take(frame, os::monotonic_ns()))?;
    while let Some(value) = news.take() {
        if let Err(TrySendError::Full(value)) = to_loop.try_send(value) {
            let _ = stale.try_recv();
            news = Some(value);
        }
    }
    Ok(())
}

impl Drop for MapReceiver {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// Map frames by outcome, for the run report.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct MapCounts {
    /// Frames taken (superseded ones not counted).
    pub received: u64,
    /// Frames whose grid became the static map.
    pub adopted: u64,
    /// Frames refused (bad size, non-finite or out-of-range numbers, too large).
    pub refused: u64,
    /// For each adopted map that a task re-planned on: from the frame taken off the topic to
    /// the new plan adopted by the executor, milliseconds.
    pub to_plan_ms: Vec<f64>,
}

impl MapCounts {
    /// True when no map frame came (the report then leaves the section out).
    pub fn is_empty(&self) -> bool {
        self.received == 0
    }
}

/// The loop's side: counts, the once-per-run-of-refusals log line, and the re-plan a new map
/// asked for.
#[derive(Debug, Default)]
pub struct MapUpdates {
    /// Frames by outcome.
    pub counts: MapCounts,
    /// The last frame was refused (the next refusal is counted, not logged).
    refusing: bool,
    /// The plan request a new map asked for, with the map's sequence number and receive time.
    awaiting: Option<(u64, u64, u64)>,
}

impl MapUpdates {
    /// The newest good map among `news` (taken until it yields `None`), counting and logging
    /// every frame. Allocates nothing unless a line is logged.
    pub fn take(&mut self, mut news: impl FnMut() -> Option<MapNews>) -> Option<MapUpdate> {
        let mut newest = None;
        while let Some(item) = news() {
            self.counts.received += 1;
            match item {
                Ok(update) => {
                    self.counts.adopted += 1;
                    self.refusing = false;
                    tracing::info!(
                        "map {} adopted: {} × {} cells at {} m ({:.1} ms to convert)",
                        update.header.seq,
                        update.grid.width(),
                        update.grid.height(),
                        update.grid.resolution(),
                        update.convert_ms
                    );
                    newest = Some(update);
                }
                Err(refusal) => {
                    self.counts.refused += 1;
                    if !self.refusing {
                        tracing::warn!(
                            "map {} refused, keeping the last good map: {} (further refusals are counted, not logged)",
                            refusal.header.seq, refusal.error
                        );
                    }
                    self.refusing = true;
                }
            }
        }
        newest
    }

    /// The re-plan request `plan_id` was asked for the map `update`.
    pub fn awaiting_plan(&mut self, plan_id: u64, update: &MapUpdate) {
        self.awaiting = Some((plan_id, update.header.seq, update.received_ns));
    }

    /// The executor adopted the answer to `plan_id` at `now_ns` (same clock as the receive
    /// time): records the map's way to a plan when it was the one a map asked for.
    pub fn plan_adopted(&mut self, plan_id: u64, now_ns: u64) {
        if let Some((awaited, seq, received_ns)) = self.awaiting {
            if plan_id >= awaited {
                let ms = now_ns.saturating_sub(received_ns) as f64 * 1e-6;
                tracing::info!("map {seq}: new plan {plan_id} adopted {ms:.1} ms after the map arrived");
                self.counts.to_plan_ms.push(ms);
                self.awaiting = None;
            }
        }
    }

    /// True when `plan_id` answers the re-plan a new map asked for.
    pub fn asked_for(&self, plan_id: u64) -> bool {
        self.awaiting.is_some_and(|(awaited, _, _)| plan_id >= awaited)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use perception_bridge::wire::{WireError, MAX_MAP_CELLS, MAX_MAP_SIDE};

    /// A `width` × `height` frame, free but for an occupied border.
    fn room(width: u32, height: u32, seq: u64) -> Box<MapFrame> {
        let mut frame = MapFrame::new_boxed();
        frame.header = Header { stamp_ns: 1, seq };
        frame.resolution = 0.05;
        (frame.width, frame.height, frame.count) = (width, height, width * height);
        for row in 0..height {
            for column in 0..width {
                let border = row == 0 || column == 0 || row == height - 1 || column == width - 1;
                frame.cells[(row * width + column) as usize] = if border { 100 } else { 0 };
            }
        }
        frame
    }

    #[test]
    fn a_good_frame_becomes_a_grid_and_bad_ones_are_refused_naming_the_field() {
        let good = room(40, 30, 1);
        let update = convert(&good, 7).unwrap();
        assert_eq!((update.grid.width(), update.grid.height()), (40, 30));
        assert_eq!((update.received_ns, update.header.seq), (7, 1));
        assert!(update.grid.blocked_at(&planner::geometry::Point::new(0.01, 0.7)));
        assert!(!update.grid.blocked_at(&planner::geometry::Point::new(1.0, 0.7)));

        let field = |frame: &MapFrame| match convert(frame, 0) {
            Err(MapRefusal {
                error: MapFrameError::Wire(error),
                ..
            }) => error,
            other => panic!("{:?}", other.map(|update| update.header)),
        };
        let mut bad = good.clone();
        bad.width = 0;
        assert_eq!(field(&bad), WireError::OutOfRange { field: "map.width" });
        let mut bad = good.clone();
        bad.width = MAX_MAP_SIDE + 1;
        assert_eq!(field(&bad), WireError::OutOfRange { field: "map.width" });
        let mut bad = good.clone();
        bad.count = MAX_MAP_CELLS as u32 + 1;
        assert_eq!(field(&bad), WireError::Capacity { field: "map.count" });
        let mut bad = good.clone();
        bad.origin_y = f64::NAN;
        assert_eq!(
            field(&bad),
            WireError::NonFinite {
                field: "map.origin_y"
            }
        );
        let mut bad = good.clone();
        bad.resolution = f64::INFINITY;
        assert_eq!(
            field(&bad),
            WireError::NonFinite {
                field: "map.resolution"
            }
        );
        let mut bad = good.clone();
        bad.resolution = -0.05;
        assert_eq!(
            field(&bad),
            WireError::OutOfRange {
                field: "map.resolution"
            }
        );
        // Within the wire's limits but not the planner's: a 10 m cell.
        let mut bad = good.clone();
        bad.resolution = 10.0;
        assert!(matches!(
            convert(&bad, 0),
            Err(MapRefusal {
                error: MapFrameError::Grid(_),
                ..
            })
        ));
    }

    #[test]
    fn a_repeated_map_is_dropped_and_a_changed_one_is_not() {
        let mut intake = MapIntake::default();
        let first = room(20, 10, 1);
        assert!(intake.take(&first, 0).unwrap().is_ok());
        let mut repeat = first.clone();
        repeat.header = Header { stamp_ns: 9, seq: 2 };
        assert!(intake.take(&repeat, 0).is_none());
        assert_eq!(intake.repeats, 1);
        let mut changed = repeat.clone();
        changed.cells[25] = 100;
        assert!(intake.take(&changed, 0).unwrap().is_ok());
        let mut moved = changed.clone();
        moved.origin_x = 0.5;
        assert!(intake.take(&moved, 0).unwrap().is_ok());
        // A refused frame is not remembered: the same good map after it is still a repeat.
        let mut bad = moved.clone();
        bad.resolution = f64::NAN;
        assert!(intake.take(&bad, 0).unwrap().is_err());
        assert!(intake.take(&moved, 0).is_none());
    }

    #[test]
    fn the_loop_counts_every_frame_keeps_the_newest_good_one_and_logs_a_refusal_once() {
        let mut updates = MapUpdates::default();
        let good = |seq| convert(&room(20, 10, seq), 0);
        let mut bad_frame = room(20, 10, 2);
        bad_frame.count = 7;
        let bad = |seq| {
            let mut frame = bad_frame.clone();
            frame.header.seq = seq;
            convert(&frame, 0)
        };
        let mut queue = vec![good(1), bad(2), bad(3), good(4), bad(5)].into_iter();
        let newest = updates.take(|| queue.next()).unwrap();
        assert_eq!(newest.header.seq, 4);
        assert_eq!(
            (
                updates.counts.received,
                updates.counts.adopted,
                updates.counts.refused
            ),
            (5, 2, 3)
        );
        assert!(updates.refusing);
        let mut queue = vec![bad(6)].into_iter();
        assert!(updates.take(|| queue.next()).is_none(), "the last good map stays");
        assert_eq!(updates.counts.refused, 4);

        // The plan asked for a map: its time from the frame to the adopted plan.
        let update = good(7).unwrap();
        updates.awaiting_plan(12, &update);
        assert!(!updates.asked_for(11));
        updates.plan_adopted(11, 5_000_000);
        assert!(
            updates.counts.to_plan_ms.is_empty(),
            "an older plan is not the map's"
        );
        assert!(updates.asked_for(12));
        updates.plan_adopted(12, 30_000_000);
        assert_eq!(updates.counts.to_plan_ms, [30.0]);
        assert!(!updates.asked_for(12));
    }

    #[test]
    fn a_goal_outside_the_old_map_is_accepted_once_a_larger_map_came() {
        use crate::onboard::tasks::RequestCheck;
        use crate::processes::task_client::goto;
        let mut world = crate::test_support::exp2();
        let request = perception_bridge::wire::TaskRequest {
            id: 1,
            ..goto(12.0, 12.0, None, 0.3, 0.2)
        };
        let check = |world: &planner::world::World| {
            RequestCheck {
                template: world,
                objects: None,
                silent: None,
            }
            .check(&request)
            .map(drop)
        };
        let refused = check(&world).unwrap_err();
        assert!(refused.contains("outside the map"), "{refused}");
        // A mapping process's 20 m square room round the café, free inside.
        let mut frame = room(400, 400, 1);
        (frame.origin_x, frame.origin_y) = (-5.0, -5.0);
        let update = convert(&frame, 0).unwrap();
        world.set_static_map(update.grid.clone());
        check(&world).unwrap();
    }
}
