//! Stage 1 of a tick: the inputs. [`LoopInputs`] is where frames come from (the iceoryx2
//! subscribers on the robot, [`TopicInputs`]; a recording in replay,
//! [`crate::replay::RecordedInputs`]); [`InputSlots`] holds the latest good value of every
//! input between ticks.
//!
//! Every frame is checked: one with a non-finite or out-of-range number, or stamped in the
//! future, is rejected and counted per topic, and the last good value is kept. Of the good
//! ones the newest stamp wins, whichever publisher sent it. Nothing here allocates.
//!
//! Three named counts per topic say why an input could not be used:
//! - **rejected**: every refused frame (bad numbers, a blind scan, a future stamp);
//! - **future-stamped**, a part of rejected: a frame whose stamp lies more than
//!   [`FUTURE_STAMP_TOLERANCE_NS`] ahead of the loop's clock (another machine's clock, a
//!   recording replayed with its own stamps). It is refused, never taken as the newest: it
//!   would count as fresh until this clock caught up, and would hide every honest frame
//!   stamped before it;
//! - **stale** (scan and pose, the inputs with an age limit): ticks on which the executor
//!   needed the input to drive and stopped the base because the newest good one was older than
//!   its limit (`timeouts.scan`, `timeouts.pose`; [`controllers::safety::InputFreshness`]).

use controllers::math::Pose2;
use controllers::safety::InputFreshness;
use controllers::scan::LaserScan;
use controllers::time::Stamp;
use perception_bridge::recording::{ReadError, Topic as RecordedTopic};
use perception_bridge::wire::{
    HriResult, ObjectsFrame, Odometry, PersonsFrame, PoseFrame, ScanFrame, TaskRequest,
};

use crate::platform::clock::Clock;
use crate::poses;
use crate::transport::{
    HriResults, IpcError, Objects, Odom, Persons, Ports, Pose, Scan, Stamped, Subscriber, TaskRequests,
};

/// The runtime's input topics, in the order of the rejected-frame counters (`runtime/status`,
/// the run report): persons, scan, pose, objects, odometry, HRI results.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputTopic {
    /// `perception/persons`.
    Persons,
    /// `perception/scan`.
    Scan,
    /// `localization/pose`.
    Pose,
    /// `perception/objects`.
    Objects,
    /// `base/odom`.
    Odom,
    /// `hri/result`.
    Hri,
}

impl InputTopic {
    /// How many there are: the length of the rejected-frame counters.
    pub const COUNT: usize = 6;
    /// The short names of the counters, in their order (log lines, `execution.json`).
    pub const NAMES: [&'static str; Self::COUNT] = ["persons", "scan", "pose", "objects", "odom", "hri"];
    /// The topics whose frames are checked against the loop's clock (HRI results are matched
    /// by request id, not by stamp).
    pub const STAMP_CHECKED: [InputTopic; 5] = [
        InputTopic::Persons,
        InputTopic::Scan,
        InputTopic::Pose,
        InputTopic::Objects,
        InputTopic::Odom,
    ];
    /// The topics with an age limit ([`controllers::safety::InputFreshness`]).
    pub const AGE_LIMITED: [InputTopic; 2] = [InputTopic::Scan, InputTopic::Pose];

    /// The topic's short name.
    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }
}

/// The counts of `topics` by name, in that order (`execution.json`).
pub fn counts_by_name(
    topics: &[InputTopic],
    counts: &[u64; InputTopic::COUNT],
) -> std::collections::BTreeMap<&'static str, u64> {
    topics
        .iter()
        .map(|&topic| (topic.name(), counts[topic as usize]))
        .collect()
}

/// The counts of some topics by name, for log lines: `scan 0 pose 3`. Allocation-free like
/// [`NamedCounts`].
#[derive(Debug, Clone, Copy)]
pub struct NamedSubset<'a>(pub &'a [InputTopic], pub &'a [u64; InputTopic::COUNT]);

impl std::fmt::Display for NamedSubset<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (index, &topic) in self.0.iter().enumerate() {
            if index > 0 {
                f.write_str(" ")?;
            }
            write!(f, "{} {}", topic.name(), self.1[topic as usize])?;
        }
        Ok(())
    }
}

/// The rejected-frame counters by topic name, for log lines: `persons 0 scan 2 …`. Writes
/// straight to the formatter, so the loop's log line allocates nothing.
#[derive(Debug, Clone, Copy)]
pub struct NamedCounts<'a>(pub &'a [u64; InputTopic::COUNT]);

impl std::fmt::Display for NamedCounts<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (index, (name, count)) in InputTopic::NAMES.iter().zip(self.0).enumerate() {
            if index > 0 {
                f.write_str(" ")?;
            }
            write!(f, "{name} {count}")?;
        }
        Ok(())
    }
}

/// How far in the future a frame's stamp may lie and still be taken (clock reads in two
/// processes of one machine are a few µs apart; 50 ms is generous).
pub const FUTURE_STAMP_TOLERANCE_NS: u64 = 50_000_000;

/// True when a frame stamped `stamp_ns` lies too far ahead of the loop's clock at `now_ns`.
pub fn is_future_stamped(stamp_ns: u64, now_ns: u64) -> bool {
    stamp_ns > now_ns.saturating_add(FUTURE_STAMP_TOLERANCE_NS)
}

/// True for the topics the runtime consumes.
pub fn is_runtime_input(topic: RecordedTopic) -> bool {
    matches!(
        topic,
        RecordedTopic::Persons
            | RecordedTopic::Scan
            | RecordedTopic::Pose
            | RecordedTopic::Objects
            | RecordedTopic::Odometry
            | RecordedTopic::HriResult
            | RecordedTopic::TaskRequest
            | RecordedTopic::Map
    )
}

/// Why the inputs could not be read.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    /// An iceoryx2 subscriber failed.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The recording being replayed is damaged.
    #[error("reading the recording")]
    Recording(#[source] ReadError),
}

/// Where a tick's inputs come from: the iceoryx2 subscribers on the robot ([`TopicInputs`]),
/// or a recording in replay ([`crate::replay::RecordedInputs`]). Each `drain_*` visits
/// every frame waiting on its topic, oldest first, and returns how many there were.
pub trait LoopInputs {
    /// Makes the frames that arrived by `now_ns` available. False when no frame will ever come
    /// again (the end of a recording), which ends the loop; live topics always say true.
    fn advance_to(&mut self, now_ns: u64) -> Result<bool, InputError>;
    /// `localization/pose`.
    fn drain_pose(&mut self, visit: &mut dyn FnMut(&PoseFrame)) -> Result<usize, IpcError>;
    /// `perception/scan`.
    fn drain_scan(&mut self, visit: &mut dyn FnMut(&ScanFrame)) -> Result<usize, IpcError>;
    /// `perception/persons`.
    fn drain_persons(&mut self, visit: &mut dyn FnMut(&PersonsFrame)) -> Result<usize, IpcError>;
    /// `perception/objects`.
    fn drain_objects(&mut self, visit: &mut dyn FnMut(&ObjectsFrame)) -> Result<usize, IpcError>;
    /// `base/odom`.
    fn drain_odom(&mut self, visit: &mut dyn FnMut(&Odometry)) -> Result<usize, IpcError>;
    /// `hri/result`.
    fn drain_hri_results(&mut self, visit: &mut dyn FnMut(&HriResult)) -> Result<usize, IpcError>;
    /// `task/request` (none by default: a rig without tasks).
    fn drain_task_requests(&mut self, _visit: &mut dyn FnMut(&TaskRequest)) -> Result<usize, IpcError> {
        Ok(0)
    }
    /// True when the requests [`LoopInputs::drain_task_requests`] hands out were answered
    /// (`accepted`) already, by the [task desk](crate::onboard::tasks::desk).
    fn task_requests_answered(&self) -> bool {
        false
    }
    /// The inputs silent now ([`perception_bridge::wire::silent_input`] bits), for a task desk.
    fn set_silent(&mut self, _silent: u8) {}
    /// Waits on `clock` until `deadline_ns` (spinning the last `spin_ns`), or returns true
    /// early when a task request is waiting that the loop takes before its next tick: one the
    /// [task desk](crate::onboard::tasks::desk) accepted, so that a preempted task's base stops
    /// at once rather than up to a period later. Without a desk (a replay, a rig) it waits the
    /// whole way and requests are taken at the tick, as recorded.
    fn wait_for_task(&mut self, clock: &mut dyn Clock, deadline_ns: u64, spin_ns: u64) -> bool {
        clock.wait_until_ns(deadline_ns, spin_ns);
        false
    }
    /// What became of the next `map` frame, converted off the loop
    /// ([`crate::onboard::map_update`]); `None` when there is no news (by default: a rig
    /// without map updates).
    fn take_map(&mut self) -> Option<crate::onboard::map_update::MapNews> {
        None
    }
    /// The static map is now `grid`, for a task desk's checks (nothing by default).
    fn set_static_map(&mut self, _grid: &std::sync::Arc<planner::occupancy::OccupancyGrid>) {}
}

/// Where `task/request` comes from on the robot.
enum TaskSource {
    /// The topic itself: the loop answers at its tick.
    Topic(Subscriber<TaskRequests>),
    /// The task desk thread, which has answered already (boxed: it holds a request).
    Desk(Box<crate::onboard::tasks::desk::DeskHandle>),
}

/// The runtime's subscribers.
pub struct TopicInputs {
    pose: Subscriber<Pose>,
    scan: Subscriber<Scan>,
    persons: Subscriber<Persons>,
    objects: Subscriber<Objects>,
    odom: Subscriber<Odom>,
    results: Subscriber<HriResults>,
    tasks: TaskSource,
    maps: Option<crate::onboard::map_update::MapReceiver>,
}

impl TopicInputs {
    /// Subscribes to every input topic on `ports`.
    pub fn new(ports: &Ports) -> Result<Self, IpcError> {
        Ok(Self {
            pose: ports.subscriber()?,
            scan: ports.subscriber()?,
            persons: ports.subscriber()?,
            objects: ports.subscriber()?,
            odom: ports.subscriber()?,
            results: ports.subscriber()?,
            tasks: TaskSource::Topic(ports.subscriber()?),
            maps: None,
        })
    }

    /// Takes static-map updates from `receiver` (the `map` topic, converted on its thread).
    pub fn with_map_receiver(mut self, receiver: crate::onboard::map_update::MapReceiver) -> Self {
        self.maps = Some(receiver);
        self
    }

    /// Takes task requests from `desk` instead of the topic (answered as they arrive).
    pub fn with_desk(mut self, desk: crate::onboard::tasks::desk::DeskHandle) -> Self {
        self.tasks = TaskSource::Desk(Box::new(desk));
        self
    }

    /// The requests the task desk refused, if one answers.
    pub fn desk_counts(&self) -> Option<crate::onboard::tasks::TaskCounts> {
        match &self.tasks {
            TaskSource::Desk(desk) => Some(desk.counts()),
            TaskSource::Topic(_) => None,
        }
    }
}

impl LoopInputs for TopicInputs {
    fn advance_to(&mut self, _now_ns: u64) -> Result<bool, InputError> {
        Ok(true)
    }
    fn drain_pose(&mut self, visit: &mut dyn FnMut(&PoseFrame)) -> Result<usize, IpcError> {
        self.pose.drain(visit)
    }
    fn drain_scan(&mut self, visit: &mut dyn FnMut(&ScanFrame)) -> Result<usize, IpcError> {
        self.scan.drain(visit)
    }
    fn drain_persons(&mut self, visit: &mut dyn FnMut(&PersonsFrame)) -> Result<usize, IpcError> {
        self.persons.drain(visit)
    }
    fn drain_objects(&mut self, visit: &mut dyn FnMut(&ObjectsFrame)) -> Result<usize, IpcError> {
        self.objects.drain(visit)
    }
    fn drain_odom(&mut self, visit: &mut dyn FnMut(&Odometry)) -> Result<usize, IpcError> {
        self.odom.drain(visit)
    }
    fn drain_hri_results(&mut self, visit: &mut dyn FnMut(&HriResult)) -> Result<usize, IpcError> {
        self.results.drain(visit)
    }
    fn drain_task_requests(&mut self, visit: &mut dyn FnMut(&TaskRequest)) -> Result<usize, IpcError> {
        match &mut self.tasks {
            TaskSource::Topic(subscriber) => subscriber.drain(visit),
            TaskSource::Desk(desk) => Ok(desk.drain(visit)),
        }
    }
    fn task_requests_answered(&self) -> bool {
        matches!(self.tasks, TaskSource::Desk(_))
    }
    fn set_silent(&mut self, silent: u8) {
        if let TaskSource::Desk(desk) = &self.tasks {
            desk.set_silent(silent);
        }
    }
    fn wait_for_task(&mut self, clock: &mut dyn Clock, deadline_ns: u64, spin_ns: u64) -> bool {
        if let TaskSource::Desk(desk) = &mut self.tasks {
            // The channel's wait ends at the spin's start; the clock's own wait (and spin) keeps
            // the deadline's precision.
            let wait_ns = deadline_ns.saturating_sub(spin_ns).saturating_sub(clock.now_ns());
            if wait_ns > 0 && desk.wait_accepted(std::time::Duration::from_nanos(wait_ns)) {
                return true;
            }
        }
        clock.wait_until_ns(deadline_ns, spin_ns);
        false
    }
    fn take_map(&mut self) -> Option<crate::onboard::map_update::MapNews> {
        self.maps.as_ref()?.try_take()
    }
    fn set_static_map(&mut self, grid: &std::sync::Arc<planner::occupancy::OccupancyGrid>) {
        if let TaskSource::Desk(desk) = &self.tasks {
            desk.set_static_map(grid.clone());
        }
    }
}

/// What changed about the base driver in a tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BaseDriverChange {
    /// Odometry arrives (again).
    Present,
    /// No odometry for the odometry timeout.
    Missing,
    /// The odometry's sequence started again from 1: the driver was restarted, however
    /// quickly (faster than the odometry timeout, which then never trips).
    Restarted,
}

/// The latest good value of every input, and the raw slots the subscribers copy into.
pub struct InputSlots {
    pose_raw: PoseFrame,
    scan_raw: Box<ScanFrame>,
    objects_raw: Box<ObjectsFrame>,
    odom_raw: Odometry,
    /// The latest good pose, map frame, and its stamp.
    pub pose: Option<(Pose2, u64)>,
    /// The latest good scan (meaningful once `scan_valid`), in the base frame: moved there
    /// from the laser frame when the laser is mounted off the base centre
    /// ([`InputSlots::set_laser_mount`]).
    pub scan: Box<ScanFrame>,
    /// The laser's pose in the base frame (REP-105 `base_link → laser`); `None` when centred.
    laser_mount: Option<Pose2>,
    /// True once a good scan arrived.
    pub scan_valid: bool,
    /// The latest good semantic map (meaningful once `have_objects`).
    pub objects: Box<ObjectsFrame>,
    /// True once a good semantic map arrived.
    pub have_objects: bool,
    /// Loop time of the last good odometry.
    odom_stamp: Option<u64>,
    base_present: bool,
    /// Rejected frames per topic, indexed by [`InputTopic`].
    pub rejected: [u64; InputTopic::COUNT],
    /// Of those, the frames stamped too far in the future ([`FUTURE_STAMP_TOLERANCE_NS`]).
    pub future_stamped: [u64; InputTopic::COUNT],
    /// Ticks on which the executor stopped the base because the input was too old
    /// ([`InputSlots::count_stale`]); scan and pose only.
    pub stale: [u64; InputTopic::COUNT],
}

impl Default for InputSlots {
    fn default() -> Self {
        Self::new()
    }
}

impl InputSlots {
    /// Empty slots: nothing received yet.
    pub fn new() -> Self {
        Self {
            pose_raw: PoseFrame::default(),
            scan_raw: Box::new(ScanFrame::default()),
            objects_raw: Box::new(ObjectsFrame::default()),
            odom_raw: Odometry::default(),
            pose: None,
            scan: Box::new(ScanFrame::default()),
            laser_mount: None,
            scan_valid: false,
            objects: Box::new(ObjectsFrame::default()),
            have_objects: false,
            odom_stamp: None,
            base_present: false,
            rejected: [0; InputTopic::COUNT],
            future_stamped: [0; InputTopic::COUNT],
            stale: [0; InputTopic::COUNT],
        }
    }

    /// Empty slots for a laser mounted at `mount` on the base ([`InputSlots::set_laser_mount`]).
    pub fn with_laser_mount(mount: Pose2) -> Self {
        let mut slots = Self::new();
        slots.set_laser_mount(mount);
        slots
    }

    /// Where the laser is mounted on the base (`frames.laser_mount` of the config): every scan
    /// taken from now on is moved from the laser frame into the base frame before the
    /// follower and the safety stop see it. The identity mounting moves nothing.
    pub fn set_laser_mount(&mut self, mount: Pose2) {
        self.laser_mount = (mount != Pose2::default()).then_some(mount);
    }

    /// Re-projects the raw scan into the base frame ([`LaserScan::reproject_into`]); no
    /// allocation, the slot's own buffer is written.
    fn move_scan_to_base(&mut self, mount: Pose2) {
        let raw = &*self.scan_raw;
        let view = LaserScan {
            angle_min: f64::from(raw.angle_min),
            angle_increment: f64::from(raw.angle_increment),
            range_min: f64::from(raw.range_min),
            range_max: f64::from(raw.range_max),
            ranges: &raw.ranges[..raw.count as usize],
        };
        let (moved, _dropped) = view.reproject_into(mount, &mut self.scan.ranges);
        self.scan.range_min = moved.range_min as f32;
        self.scan.range_max = moved.range_max as f32;
    }

    /// Drains pose, scan, semantic map and odometry at loop time `wake`. Returns
    /// [`BaseDriverChange::Restarted`] when the odometry says the driver was restarted.
    pub fn drain_state(
        &mut self,
        inputs: &mut impl LoopInputs,
        wake: u64,
    ) -> Result<Option<BaseDriverChange>, IpcError> {
        if take_newest(
            |visit| inputs.drain_pose(visit),
            &mut self.pose_raw,
            |p| p.validated().is_ok(),
            &mut self.rejected[InputTopic::Pose as usize],
            &mut self.future_stamped[InputTopic::Pose as usize],
            wake,
        )? {
            if let Ok(pose) = poses::from_frame(&self.pose_raw) {
                self.pose = Some((pose, self.pose_raw.header.stamp_ns));
            }
        }
        if take_newest(
            |visit| inputs.drain_scan(visit),
            &mut *self.scan_raw,
            // A blind laser (too few returns) would read as free space: refused and counted.
            |s| s.usable().is_ok(),
            &mut self.rejected[InputTopic::Scan as usize],
            &mut self.future_stamped[InputTopic::Scan as usize],
            wake,
        )? {
            *self.scan = *self.scan_raw;
            if let Some(mount) = self.laser_mount {
                self.move_scan_to_base(mount);
            }
            self.scan_valid = true;
        }
        if take_newest(
            |visit| inputs.drain_objects(visit),
            &mut *self.objects_raw,
            |o| o.validated().is_ok(),
            &mut self.rejected[InputTopic::Objects as usize],
            &mut self.future_stamped[InputTopic::Objects as usize],
            wake,
        )? {
            *self.objects = *self.objects_raw;
            self.have_objects = true;
        }
        let previous_odom_seq = self.odom_raw.header.seq;
        let mut change = None;
        if take_newest(
            |visit| inputs.drain_odom(visit),
            &mut self.odom_raw,
            |o| o.validated().is_ok(),
            &mut self.rejected[InputTopic::Odom as usize],
            &mut self.future_stamped[InputTopic::Odom as usize],
            wake,
        )? {
            // A new publisher numbers from 1 again.
            if self.odom_raw.header.seq < previous_odom_seq {
                change = Some(BaseDriverChange::Restarted);
            }
            self.odom_stamp = Some(wake);
        }
        Ok(change)
    }

    /// Drains `hri/result`, keeping only the result of the request `awaited` (a late one for a
    /// request that already timed out must not overwrite it in the same tick).
    pub fn drain_hri_result(
        &mut self,
        inputs: &mut impl LoopInputs,
        awaited: Option<u64>,
    ) -> Result<Option<HriResult>, IpcError> {
        let mut pending = None;
        let rejected = &mut self.rejected[InputTopic::Hri as usize];
        inputs.drain_hri_results(&mut |result: &HriResult| match result.validate() {
            Ok(()) if Some(result.request_id) == awaited => pending = Some(*result),
            Ok(()) => {}
            Err(_) => *rejected += 1,
        })?;
        Ok(pending)
    }

    /// Whether the base driver appeared or went missing at `wake` (odometry within
    /// `odom_timeout_ns`), when that changed.
    pub fn base_presence(&mut self, wake: u64, odom_timeout_ns: u64) -> Option<BaseDriverChange> {
        let odom_fresh = self
            .odom_stamp
            .is_some_and(|stamp| wake - stamp <= odom_timeout_ns);
        if odom_fresh == self.base_present {
            return None;
        }
        self.base_present = odom_fresh;
        Some(if odom_fresh {
            BaseDriverChange::Present
        } else {
            BaseDriverChange::Missing
        })
    }

    /// Counts the age-limited inputs (scan, pose) older than `freshness` allows at `now_ns`:
    /// called on a tick on which the executor stopped the base for a stale input, so each input
    /// too old then is counted, not only the first one the check names.
    pub fn count_stale(&mut self, now_ns: u64, freshness: &InputFreshness) {
        let now = Stamp::from_nanos(now_ns);
        let (_, scan_stamp) = self.laser_scan();
        let pose_stamp = self.pose.map_or(0, |(_, stamp)| stamp);
        if now.seconds_since(Stamp::from_nanos(scan_stamp)) > freshness.max_scan_age {
            self.stale[InputTopic::Scan as usize] += 1;
        }
        if now.seconds_since(Stamp::from_nanos(pose_stamp)) > freshness.max_pose_age {
            self.stale[InputTopic::Pose as usize] += 1;
        }
    }

    /// Loop time of the last good odometry, if any came.
    pub fn odom_stamp(&self) -> Option<u64> {
        self.odom_stamp
    }

    /// The latest good scan (no beams before the first one) and its stamp (0 before it).
    pub fn laser_scan(&self) -> (LaserScan<'_>, u64) {
        let ranges: &[f32] = if self.scan_valid {
            &self.scan.ranges[..self.scan.count as usize]
        } else {
            &[]
        };
        let scan = LaserScan {
            angle_min: f64::from(self.scan.angle_min),
            angle_increment: f64::from(self.scan.angle_increment),
            range_min: f64::from(self.scan.range_min),
            range_max: f64::from(self.scan.range_max),
            ranges,
        };
        let stamp = if self.scan_valid {
            self.scan.header.stamp_ns
        } else {
            0
        };
        (scan, stamp)
    }
}

/// Drains a topic through `drain`, counting frames `valid` refuses in `rejected`, and copies
/// the good frame with the newest stamp into `slot` if it is not older than what `slot` holds.
/// A frame stamped more than [`FUTURE_STAMP_TOLERANCE_NS`] after `now_ns` is rejected too and
/// also counted in `future_stamped`. Returns whether `slot` changed. Does not allocate.
pub fn take_newest<P: Stamped>(
    drain: impl FnOnce(&mut dyn FnMut(&P)) -> Result<usize, IpcError>,
    slot: &mut P,
    valid: impl Fn(&P) -> bool,
    rejected: &mut u64,
    future_stamped: &mut u64,
    now_ns: u64,
) -> Result<bool, IpcError> {
    let mut changed = false;
    drain(&mut |frame| {
        if !valid(frame) {
            *rejected += 1;
        } else if is_future_stamped(frame.header().stamp_ns, now_ns) {
            // It would count as fresh until this clock catches up, and hide every honest
            // frame stamped before it: refused.
            *rejected += 1;
            *future_stamped += 1;
        } else if frame.header().stamp_ns >= slot.header().stamp_ns {
            *slot = *frame;
            changed = true;
        }
    })?;
    Ok(changed)
}

#[cfg(test)]
mod tests {
    #[test]
    fn rejected_counts_are_named_by_topic() {
        let counts = [0, 2, 0, 0, 1, 0];
        assert_eq!(
            NamedCounts(&counts).to_string(),
            "persons 0 scan 2 pose 0 objects 0 odom 1 hri 0"
        );
    }

    use super::*;
    use perception_bridge::wire::Header;

    fn pose_at(stamp_ns: u64, x: f64) -> PoseFrame {
        PoseFrame {
            header: Header { stamp_ns, seq: 0 },
            x,
            ..PoseFrame::default()
        }
    }

    #[test]
    fn frames_from_the_future_and_bad_ones_are_counted_and_the_newest_good_one_wins() {
        let now = 10_000_000_000;
        let frames = [
            pose_at(now - 20_000_000, 1.0),
            pose_at(now + 3_600_000_000_000, 2.0), // a recording's clock, an hour ahead
            pose_at(now - 10_000_000, 3.0),
            PoseFrame {
                y: f64::NAN,
                ..pose_at(now - 5_000_000, 4.0)
            },
        ];
        let mut slot = PoseFrame::default();
        let (mut rejected, mut future_stamped) = (0, 0);
        let changed = take_newest(
            |visit| {
                frames.iter().for_each(visit);
                Ok(frames.len())
            },
            &mut slot,
            |p| p.validated().is_ok(),
            &mut rejected,
            &mut future_stamped,
            now,
        )
        .unwrap();
        assert!(changed);
        // The hour-ahead frame is refused (not the newest, though its stamp is) and counted
        // as future-stamped; the NaN one only as rejected.
        assert_eq!((slot.x, rejected, future_stamped), (3.0, 2, 1));
    }

    #[test]
    fn a_stamp_within_the_tolerance_is_taken_and_beyond_it_counted_as_future_stamped() {
        let now = 10_000_000_000;
        let mut slots = InputSlots::new();
        let mut inputs = Poses(vec![pose_at(now + FUTURE_STAMP_TOLERANCE_NS, 1.0)]);
        slots.drain_state(&mut inputs, now).unwrap();
        assert_eq!(slots.pose.map(|(pose, _)| pose.position.x), Some(1.0));
        let mut inputs = Poses(vec![pose_at(now + FUTURE_STAMP_TOLERANCE_NS + 1, 2.0)]);
        slots.drain_state(&mut inputs, now).unwrap();
        assert_eq!(slots.pose.map(|(pose, _)| pose.position.x), Some(1.0));
        let pose = InputTopic::Pose as usize;
        assert_eq!((slots.rejected[pose], slots.future_stamped[pose]), (1, 1));
        assert_eq!(slots.future_stamped.iter().sum::<u64>(), 1);
    }

    #[test]
    fn stale_inputs_are_counted_by_topic_each_that_is_too_old() {
        let freshness = InputFreshness {
            max_scan_age: 0.25,
            max_pose_age: 0.5,
        };
        let mut slots = InputSlots::new();
        let now = 10_000_000_000;
        // No scan ever, a pose 0.3 s old: the scan is stale, the pose is not (yet).
        slots.pose = Some((Pose2::new(0.0, 0.0, 0.0), now - 300_000_000));
        slots.count_stale(now, &freshness);
        // 0.3 s later both are.
        slots.count_stale(now + 300_000_000, &freshness);
        let count = |topic: InputTopic| slots.stale[topic as usize];
        assert_eq!((count(InputTopic::Scan), count(InputTopic::Pose)), (2, 1));
        assert_eq!(
            counts_by_name(&InputTopic::AGE_LIMITED, &slots.stale),
            [("pose", 1), ("scan", 2)].into_iter().collect()
        );
        assert_eq!(
            NamedSubset(&InputTopic::AGE_LIMITED, &slots.stale).to_string(),
            "scan 2 pose 1"
        );
    }

    /// Inputs with some poses waiting and nothing else.
    struct Poses(Vec<PoseFrame>);

    impl LoopInputs for Poses {
        fn advance_to(&mut self, _: u64) -> Result<bool, InputError> {
            Ok(true)
        }
        fn drain_pose(&mut self, visit: &mut dyn FnMut(&PoseFrame)) -> Result<usize, IpcError> {
            let frames = std::mem::take(&mut self.0);
            frames.iter().for_each(visit);
            Ok(frames.len())
        }
        fn drain_scan(&mut self, _: &mut dyn FnMut(&ScanFrame)) -> Result<usize, IpcError> {
            Ok(0)
        }
        fn drain_persons(&mut self, _: &mut dyn FnMut(&PersonsFrame)) -> Result<usize, IpcError> {
            Ok(0)
        }
        fn drain_objects(&mut self, _: &mut dyn FnMut(&ObjectsFrame)) -> Result<usize, IpcError> {
            Ok(0)
        }
        fn drain_odom(&mut self, _: &mut dyn FnMut(&Odometry)) -> Result<usize, IpcError> {
            Ok(0)
        }
        fn drain_hri_results(&mut self, _: &mut dyn FnMut(&HriResult)) -> Result<usize, IpcError> {
            Ok(0)
        }
    }

    /// Inputs with one scan waiting and nothing else.
    struct OneScan(Option<Box<ScanFrame>>);

    impl LoopInputs for OneScan {
        fn advance_to(&mut self, _: u64) -> Result<bool, InputError> {
            Ok(true)
        }
        fn drain_pose(&mut self, _: &mut dyn FnMut(&PoseFrame)) -> Result<usize, IpcError> {
            Ok(0)
        }
        fn drain_scan(&mut self, visit: &mut dyn FnMut(&ScanFrame)) -> Result<usize, IpcError> {
            Ok(self.0.take().map_or(0, |frame| {
                visit(&frame);
                1
            }))
        }
        fn drain_persons(&mut self, _: &mut dyn FnMut(&PersonsFrame)) -> Result<usize, IpcError> {
            Ok(0)
        }
        fn drain_objects(&mut self, _: &mut dyn FnMut(&ObjectsFrame)) -> Result<usize, IpcError> {
            Ok(0)
        }
        fn drain_odom(&mut self, _: &mut dyn FnMut(&Odometry)) -> Result<usize, IpcError> {
            Ok(0)
        }
        fn drain_hri_results(&mut self, _: &mut dyn FnMut(&HriResult)) -> Result<usize, IpcError> {
            Ok(0)
        }
    }

    #[test]
    fn a_mounted_lasers_scan_reaches_the_controllers_in_the_base_frame() {
        // A full-turn laser 0.2 m forward of the base centre, a wall across at base x = 1.0.
        let beams = 720usize;
        let mut frame = Box::new(ScanFrame::default());
        frame.header = Header {
            stamp_ns: 1_000,
            seq: 1,
        };
        frame.angle_min = -std::f32::consts::PI;
        frame.angle_increment = std::f32::consts::TAU / beams as f32;
        frame.range_min = 0.05;
        frame.range_max = 10.0;
        frame.count = beams as u32;
        for i in 0..beams {
            let angle = f64::from(frame.angle_min) + i as f64 * f64::from(frame.angle_increment);
            let t = 0.8 / angle.cos();
            frame.ranges[i] = if angle.cos() > 1e-6 && t <= 10.0 {
                t as f32
            } else {
                f32::INFINITY
            };
        }
        let ahead = beams / 2;
        for mount in [None, Some(Pose2::new(0.2, 0.0, 0.0))] {
            let mut slots = InputSlots::new();
            if let Some(mount) = mount {
                slots.set_laser_mount(mount);
            }
            slots
                .drain_state(&mut OneScan(Some(frame.clone())), 2_000)
                .unwrap();
            let (scan, stamp) = slots.laser_scan();
            assert_eq!(stamp, 1_000);
            let expected = if mount.is_some() { 1.0 } else { 0.8 };
            assert!(
                (f64::from(scan.ranges[ahead]) - expected).abs() < 1e-4,
                "{mount:?}: {}",
                scan.ranges[ahead]
            );
        }
    }
}
