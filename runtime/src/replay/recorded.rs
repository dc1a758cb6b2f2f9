//! The recording as the loop's inputs and outputs: [`RecordedInputs`] releases a recording's
//! runtime inputs by log time, [`RecordedOutputs`] writes the commands the loop produces.

use std::collections::VecDeque;
use std::fs::File;
use std::io::{BufWriter, Read};
use std::path::Path;

use perception_bridge::recording::{
    Payload, ReadError, RecordedMessage, RecordingReader, RecordingWriter, WireMessage, WriteError,
    WriterOptions,
};
use perception_bridge::wire::{
    CmdVel, Gaze, HriRequest, HriResult, MapFrame, ObjectsFrame, Odometry, PersonsFrame, PlanPath, PoseFrame,
    RuntimeStatus, ScanFrame, TaskRequest, TaskStatus,
};

use super::ReplayError;
use crate::onboard::inputs::{is_runtime_input, InputError};
use crate::onboard::{LoopInputs, LoopOutputs, OutputError};
use crate::transport::{IpcError, Stamped};

/// A recording's runtime inputs, released to the loop by log time.
pub struct RecordedInputs<R: Read> {
    reader: RecordingReader<R>,
    /// The next runtime input, read but not yet due.
    next: Option<RecordedMessage>,
    /// Log time of the first runtime input.
    first_log_ns: Option<u64>,
    /// Log time of the last runtime input released.
    last_log_ns: u64,
    /// Inputs due after this loop time are not replayed.
    until_ns: Option<u64>,
    pose: VecDeque<PoseFrame>,
    scan: VecDeque<Box<ScanFrame>>,
    persons: VecDeque<Box<PersonsFrame>>,
    objects: VecDeque<Box<ObjectsFrame>>,
    odom: VecDeque<Odometry>,
    results: VecDeque<HriResult>,
    tasks: VecDeque<Box<TaskRequest>>,
    /// Map frames due, with the loop time they were released at.
    maps: VecDeque<(Box<MapFrame>, u64)>,
    map_intake: crate::onboard::map_update::MapIntake,
    released: u64,
}

impl<R: Read> RecordedInputs<R> {
    /// Reads up to the first runtime input of `reader`; `None` for a recording without any
    /// runtime input; fails on a damaged file (in strict mode).
    pub fn new(reader: RecordingReader<R>) -> Result<Option<Self>, ReadError> {
        let mut inputs = Self {
            reader,
            next: None,
            first_log_ns: None,
            last_log_ns: 0,
            until_ns: None,
            pose: VecDeque::new(),
            scan: VecDeque::new(),
            persons: VecDeque::new(),
            objects: VecDeque::new(),
            odom: VecDeque::new(),
            results: VecDeque::new(),
            tasks: VecDeque::new(),
            maps: VecDeque::new(),
            map_intake: Default::default(),
            released: 0,
        };
        inputs.read_next()?;
        let Some(first) = inputs.next.as_ref().map(|message| message.log_time_ns) else {
            return Ok(None);
        };
        inputs.first_log_ns = Some(first);
        Ok(Some(inputs))
    }

    /// Replays only the inputs logged in the first `seconds` of the recording.
    pub fn limit_to(&mut self, seconds: f64) {
        self.until_ns = Some(self.start_ns() + (seconds * 1e9) as u64);
    }

    /// Log time of the first runtime input: where the replay clock starts.
    pub fn start_ns(&self) -> u64 {
        self.first_log_ns.unwrap_or(0)
    }

    /// Log time of the last input released so far.
    pub fn last_log_ns(&self) -> u64 {
        self.last_log_ns
    }

    /// Frames released to the loop so far.
    pub fn released(&self) -> u64 {
        self.released
    }

    /// In salvage mode, the damage that ended the recording early.
    pub fn damage(&self) -> Option<String> {
        self.reader.damage().map(ToString::to_string)
    }

    fn read_next(&mut self) -> Result<(), ReadError> {
        self.next = None;
        for message in self.reader.by_ref() {
            let message = message?;
            if is_runtime_input(message.topic) {
                self.next = Some(message);
                break;
            }
        }
        Ok(())
    }

    fn queues_empty(&self) -> bool {
        self.pose.is_empty()
            && self.scan.is_empty()
            && self.persons.is_empty()
            && self.objects.is_empty()
            && self.odom.is_empty()
            && self.results.is_empty()
            && self.tasks.is_empty()
            && self.maps.is_empty()
    }
}

impl<R: Read> LoopInputs for RecordedInputs<R> {
    fn advance_to(&mut self, now_ns: u64) -> Result<bool, InputError> {
        let mut released_any = false;
        while let Some(message) = &self.next {
            if message.log_time_ns > now_ns || self.until_ns.is_some_and(|until| message.log_time_ns > until)
            {
                break;
            }
            let Some(message) = self.next.take() else {
                break;
            };
            self.last_log_ns = message.log_time_ns;
            self.released += 1;
            released_any = true;
            match message.payload {
                Payload::Pose(frame) => self.pose.push_back(frame),
                Payload::Scan(frame) => self.scan.push_back(frame),
                Payload::Persons(frame) => self.persons.push_back(frame),
                Payload::Objects(frame) => self.objects.push_back(frame),
                Payload::Odometry(frame) => self.odom.push_back(frame),
                Payload::HriResult(frame) => self.results.push_back(frame),
                Payload::TaskRequest(frame) => self.tasks.push_back(frame),
                Payload::Map(frame) => self.maps.push_back((frame, now_ns)),
                _ => {}
            }
            self.read_next().map_err(InputError::Recording)?;
        }
        let more_to_come = self
            .next
            .as_ref()
            .is_some_and(|message| self.until_ns.is_none_or(|until| message.log_time_ns <= until));
        // The tick after the last frames were released still runs, to take them.
        Ok(released_any || more_to_come || !self.queues_empty())
    }

    fn drain_pose(&mut self, visit: &mut dyn FnMut(&PoseFrame)) -> Result<usize, IpcError> {
        Ok(drain_queue(&mut self.pose, |frame| visit(frame)))
    }
    fn drain_scan(&mut self, visit: &mut dyn FnMut(&ScanFrame)) -> Result<usize, IpcError> {
        Ok(drain_queue(&mut self.scan, |frame| visit(frame)))
    }
    fn drain_persons(&mut self, visit: &mut dyn FnMut(&PersonsFrame)) -> Result<usize, IpcError> {
        Ok(drain_queue(&mut self.persons, |frame| visit(frame)))
    }
    fn drain_objects(&mut self, visit: &mut dyn FnMut(&ObjectsFrame)) -> Result<usize, IpcError> {
        Ok(drain_queue(&mut self.objects, |frame| visit(frame)))
    }
    fn drain_odom(&mut self, visit: &mut dyn FnMut(&Odometry)) -> Result<usize, IpcError> {
        Ok(drain_queue(&mut self.odom, |frame| visit(frame)))
    }
    fn drain_hri_results(&mut self, visit: &mut dyn FnMut(&HriResult)) -> Result<usize, IpcError> {
        Ok(drain_queue(&mut self.results, |frame| visit(frame)))
    }
    fn drain_task_requests(&mut self, visit: &mut dyn FnMut(&TaskRequest)) -> Result<usize, IpcError> {
        Ok(drain_queue(&mut self.tasks, |frame| visit(frame)))
    }
    fn take_map(&mut self) -> Option<crate::onboard::map_update::MapNews> {
        // Converted here, in the loop's thread: a replay on its virtual clock does not notice
        // the time, and the same recording gives the same plans in the same ticks.
        while let Some((frame, released_ns)) = self.maps.pop_front() {
            if let Some(news) = self.map_intake.take(&frame, released_ns) {
                return Some(news);
            }
        }
        None
    }
}

fn drain_queue<T>(queue: &mut VecDeque<T>, mut visit: impl FnMut(&T)) -> usize {
    let count = queue.len();
    for frame in queue.drain(..) {
        visit(&frame);
    }
    count
}

/// The loop's commands, written to an MCAP file (or counted only), numbered like a publisher
/// numbers them, with log time = stamp = loop time.
pub struct RecordedOutputs {
    writer: Option<RecordingWriter<BufWriter<File>>>,
    seq: [u64; 5],
    /// `base/cmd_vel` frames produced.
    pub commands: u64,
}

impl RecordedOutputs {
    /// Outputs written to `path`, or only counted when `None`.
    pub fn new(path: Option<&Path>) -> Result<Self, ReplayError> {
        let writer = path
            .map(|path| {
                RecordingWriter::create(path, WriterOptions::default()).map_err(|source| {
                    ReplayError::CreateCommands {
                        path: path.to_owned(),
                        source,
                    }
                })
            })
            .transpose()?;
        Ok(Self {
            writer,
            seq: [0; 5],
            commands: 0,
        })
    }

    /// Closes the file.
    pub fn finish(self) -> Result<(), WriteError> {
        if let Some(writer) = self.writer {
            writer.finish()?;
        }
        Ok(())
    }

    fn write<M: WireMessage + Stamped>(&mut self, index: usize, mut frame: M) -> Result<(), OutputError> {
        self.seq[index] += 1;
        frame.header_mut().seq = self.seq[index];
        if let Some(writer) = &mut self.writer {
            let stamp = Stamped::header(&frame).stamp_ns;
            writer.write(&frame, stamp).map_err(OutputError::Recording)?;
        }
        Ok(())
    }
}

impl LoopOutputs for RecordedOutputs {
    fn cmd_vel(&mut self, command: CmdVel) -> Result<(), OutputError> {
        self.commands += 1;
        self.write(0, command)
    }
    fn gaze(&mut self, gaze: Gaze) -> Result<(), OutputError> {
        self.write(1, gaze)
    }
    fn hri_request(&mut self, request: HriRequest) -> Result<(), OutputError> {
        self.write(2, request)
    }
    fn status(&mut self, _status: RuntimeStatus) -> Result<(), OutputError> {
        Ok(())
    }
    fn task_status(&mut self, status: TaskStatus) -> Result<(), OutputError> {
        self.write(3, status)
    }
    fn plan(&mut self, plan: &PlanPath) -> Result<(), OutputError> {
        // Paths and steps come from the (inline, deterministic) planner and the recorded
        // poses only: the same on every replay.
        self.write(4, *plan)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use perception_bridge::recording::ReadMode;
    use perception_bridge::wire::Header;
    use std::io::Cursor;

    #[test]
    fn inputs_are_released_by_log_time_and_outputs_of_the_recording_are_not() {
        let mut writer = RecordingWriter::new(Cursor::new(Vec::new()), WriterOptions::default()).unwrap();
        for (index, log) in [10u64, 20, 30].into_iter().enumerate() {
            let pose = PoseFrame {
                header: Header {
                    stamp_ns: log - 1,
                    seq: index as u64 + 1,
                },
                x: index as f64,
                ..PoseFrame::default()
            };
            writer.write(&pose, log).unwrap();
            writer.write(&CmdVel::default(), log).unwrap();
        }
        let bytes = writer.finish().unwrap().into_inner();
        let mut inputs = RecordedInputs::new(RecordingReader::from_bytes(&bytes, ReadMode::Strict))
            .unwrap()
            .unwrap();
        assert_eq!(inputs.start_ns(), 10);
        let mut seen = Vec::new();
        let mut take = |inputs: &mut RecordedInputs<&[u8]>, now| {
            let more = inputs.advance_to(now).unwrap();
            inputs.drain_pose(&mut |pose| seen.push((now, pose.x))).unwrap();
            more
        };
        assert!(take(&mut inputs, 15));
        assert!(take(&mut inputs, 30));
        // Nothing left to release: the loop ends.
        assert!(!take(&mut inputs, 45));
        assert_eq!(seen, [(15, 0.0), (30, 1.0), (30, 2.0)]);
        assert_eq!(inputs.released(), 3);
    }
}
