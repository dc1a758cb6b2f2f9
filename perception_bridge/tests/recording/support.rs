//! A deterministic stream of every topic, as a recorder would receive it.

use std::io::Cursor;
use std::path::PathBuf;

use perception_bridge::recording::{Payload, RecordingWriter, WriterOptions};
use perception_bridge::wire::{
    outcome, shape_kind, task_kind, task_state, CmdVel, Gaze, Header, HriRequest, HriResult, MapFrame,
    ObjectWire, ObjectsFrame, Odometry, PersonsFrame, PlanPath, PoseFrame, RuntimeStatus, ScanFrame,
    TaskRequest, TaskStatus, WireName, WireText,
};

/// One received frame: the payload and its receive time.
pub type Received = (Payload, u64);

const SECOND: u64 = 1_000_000_000;

/// A small deterministic generator (the stream must be the same on every run).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0 >> 33
    }

    fn unit(&mut self) -> f64 {
        self.next() as f64 / (1u64 << 31) as f64
    }
}

fn name(text: &str) -> WireName {
    WireName::new(text).unwrap()
}

/// `seconds` of a robot: scans at 40 Hz with `beams` ranges, persons at 5 Hz, pose and
/// odometry at 20 Hz, commands and gaze at 10 Hz, objects every 2 s, status at 1 Hz, one HRI
/// request and result. Receive time = stamp + 0.2–2 ms; sorted by receive time.
pub fn robot_stream(seconds: f64, beams: usize) -> Vec<Received> {
    let mut random = Lcg(7);
    let mut frames: Vec<Received> = Vec::new();
    let end = (seconds * SECOND as f64) as u64;
    let start = 5 * SECOND;
    let push = |frames: &mut Vec<Received>, random: &mut Lcg, payload: Payload| {
        let stamp = payload.header().stamp_ns;
        frames.push((payload, stamp + 200_000 + random.next() % 1_800_000));
    };
    let mut every = |period_ns: u64, make: &mut dyn FnMut(Header, &mut Lcg) -> Payload| {
        let mut seq = 1;
        let mut stamp = start;
        while stamp < start + end {
            let payload = make(Header { stamp_ns: stamp, seq }, &mut random);
            push(&mut frames, &mut random, payload);
            seq += 1;
            stamp += period_ns;
        }
    };
    every(SECOND / 40, &mut |header, random| {
        let mut scan = ScanFrame {
            header,
            angle_min: -2.0,
            angle_increment: 4.0 / beams as f32,
            range_min: 0.05,
            range_max: 20.0,
            count: beams as u32,
            ..ScanFrame::default()
        };
        for range in &mut scan.ranges[..beams] {
            *range = if random.next() % 50 == 0 {
                f32::INFINITY
            } else {
                0.3 + 8.0 * random.unit() as f32
            };
        }
        Payload::Scan(Box::new(scan))
    });
    every(SECOND / 5, &mut |header, random| {
        let mut persons = PersonsFrame {
            header,
            count: 2,
            ..PersonsFrame::default()
        };
        for (index, person) in persons.persons[..2].iter_mut().enumerate() {
            person.detection_id = index as u32 + 1;
            for joint in &mut person.joints {
                joint.position_map = [
                    1.0 + random.unit() as f32,
                    3.0 + index as f32,
                    random.unit() as f32 + 0.5,
                ];
                joint.confidence = random.unit() as f32;
            }
        }
        Payload::Persons(Box::new(persons))
    });
    every(SECOND / 20, &mut |header, random| {
        Payload::Pose(PoseFrame {
            header,
            x: random.unit(),
            y: random.unit(),
            yaw: random.unit() - 0.5,
        })
    });
    every(SECOND / 20, &mut |header, random| {
        Payload::Odometry(Odometry {
            header,
            x: random.unit(),
            y: random.unit(),
            yaw: random.unit(),
            vx: 0.3,
            wz: 0.1,
            applied_command_seq: header.seq / 2,
            ..Odometry::default()
        })
    });
    every(SECOND / 10, &mut |header, random| {
        Payload::CmdVel(CmdVel {
            header,
            vx: 0.3 * random.unit(),
            wz: random.unit() - 0.5,
        })
    });
    every(SECOND / 10, &mut |header, random| {
        Payload::Gaze(Gaze {
            header,
            pan: random.unit() - 0.5,
            point_map: [1.0, 3.0],
        })
    });
    every(2 * SECOND, &mut |header, _| {
        let mut objects = ObjectsFrame {
            header,
            revision: header.seq,
            count: 2,
            ..ObjectsFrame::default()
        };
        objects.objects[0] = ObjectWire {
            id: name("table1"),
            label: name("table"),
            pose: [0.0, 3.0, 0.0],
            shape_kind: shape_kind::RECT,
            dimensions: [1.2, 0.8],
            ..ObjectWire::default()
        };
        objects.objects[1] = ObjectWire {
            id: name("chair1"),
            label: name("chair"),
            pose: [1.0, 3.0, 0.0],
            shape_kind: shape_kind::RECT,
            dimensions: [0.45, 0.45],
            ..ObjectWire::default()
        };
        Payload::Objects(Box::new(objects))
    });
    every(SECOND, &mut |header, random| {
        let mut status = RuntimeStatus {
            header,
            ticks: header.seq * 100,
            step_label: name("movement"),
            people: 2,
            destination: [2.0, 6.0],
            ..RuntimeStatus::default()
        };
        status.reliabilities[..2].copy_from_slice(&[random.unit(), random.unit()]);
        Payload::Status(Box::new(status))
    });
    let request_header = Header {
        stamp_ns: start + end / 3,
        seq: 1,
    };
    push(
        &mut frames,
        &mut random,
        Payload::HriRequest(HriRequest {
            header: request_header,
            request_id: 1,
            action: name("speech2"),
            target: name("person1"),
            affected: name("person1"),
            at: [0.9, 0.6],
            destination: WireName::EMPTY,
        }),
    );
    push(
        &mut frames,
        &mut random,
        Payload::HriResult(HriResult {
            header: Header {
                stamp_ns: start + end / 2,
                seq: 1,
            },
            request_id: 1,
            outcome: outcome::SUCCEEDED,
            ..HriResult::default()
        }),
    );
    push(
        &mut frames,
        &mut random,
        Payload::TaskRequest(Box::new(TaskRequest {
            header: Header {
                stamp_ns: start + end / 4,
                seq: 1,
            },
            id: 5,
            kind: task_kind::GOTO,
            goal: [2.0, 6.0, 0.0],
            tolerance: 0.3,
            ..TaskRequest::default()
        })),
    );
    push(
        &mut frames,
        &mut random,
        Payload::TaskStatus(Box::new(TaskStatus {
            header: Header {
                stamp_ns: start + end / 4 + 1_000_000,
                seq: 1,
            },
            task_id: 5,
            state: task_state::ACCEPTED,
            kind: task_kind::GOTO,
            remaining_cost: -1.0,
            strategy: WireText::EMPTY,
            ..TaskStatus::default()
        })),
    );
    // A mapping process's update: a 40 × 30 room at 5 cm, walled, with an unknown corner.
    let mut map = MapFrame::new_boxed();
    map.header = Header {
        stamp_ns: start + end / 5,
        seq: 1,
    };
    map.resolution = 0.05;
    (map.origin_x, map.origin_y) = (-1.0, -0.5);
    (map.width, map.height, map.count) = (40, 30, 1200);
    for row in 0..30 {
        for column in 0..40 {
            map.cells[row * 40 + column] = if row == 0 || row == 29 || column == 0 || column == 39 {
                100
            } else if row > 24 && column > 34 {
                -1
            } else {
                0
            };
        }
    }
    push(&mut frames, &mut random, Payload::Map(map));
    // The runtime's plan for task 5: from the robot along the room to the goal.
    let mut plan = PlanPath {
        header: Header {
            stamp_ns: start + end / 4 + 2_000_000,
            seq: 1,
        },
        task_id: 5,
        step_index: 0,
        count: 4,
        ..PlanPath::default()
    };
    plan.points[..4].copy_from_slice(&[[0.1, 0.2], [0.8, 1.5], [1.6, 4.0], [2.0, 6.0]]);
    push(&mut frames, &mut random, Payload::Plan(Box::new(plan)));
    // Stable: frames received at the same time keep the order they were made in.
    frames.sort_by_key(|(_, receive_ns)| *receive_ns);
    frames
}

/// The recording of `frames`, finished.
pub fn write(frames: &[Received], options: WriterOptions) -> Vec<u8> {
    let mut writer = RecordingWriter::new(Cursor::new(Vec::new()), options).unwrap();
    for (payload, receive_ns) in frames {
        writer.write_payload(payload, *receive_ns).unwrap();
    }
    writer.finish().unwrap().into_inner()
}

/// Small chunks, so a short stream has many.
pub fn small_chunks() -> WriterOptions {
    WriterOptions {
        chunk_bytes: 8 << 10,
        ..WriterOptions::default()
    }
}

/// A fresh path in the temporary directory.
pub fn temp_path(name: &str) -> PathBuf {
    let path = std::env::temp_dir().join(format!("astron-recording-{}-{name}", std::process::id()));
    let _ = std::fs::remove_file(&path);
    path
}
