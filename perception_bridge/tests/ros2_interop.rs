//! `perception_bridge::ros2` against an implementation nobody here wrote: rosbags' CDR
//! serializers and its REP-2011 type hashes.
//!
//! Module map:
//! - `rosbags_payloads_*`: (a) rosbags serialises one message of each case with known field
//!   values; Rust decodes each and compares every field, and encodes the same message to the
//!   same bytes; a big-endian LaserScan is decoded too;
//! - `rust_payloads_*`: (b) Rust encodes the same messages; rosbags deserialises them and
//!   compares them field by field with the messages it builds itself, and re-serialises them to
//!   the same bytes; the JSON it prints is spot-checked here;
//! - `type_hashes_*`: (c) every `TYPE_HASH` (and `astron_msgs`' from the `.msg` texts this
//!   crate defines) is rosbags' `hash_rihs01`.
//!
//! The Python side is `tests/ros2_interop.py`, run once for all three with `.venv/bin/python`
//! at the workspace root, which needs `rosbags==0.11.9` (with numpy); `.ci/run` makes it
//! (`python3 -m venv .venv && .venv/bin/pip install rosbags==0.11.9`). Without it these tests
//! fail and say how to make it. The messages of `cases()` are the script's `cases()`: change
//! both together.

use std::collections::BTreeMap;
use std::path::{Path as FilePath, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;

use perception_bridge::ros2::msg::{
    Header, LaserScan, MapMetaData, OccupancyGrid, Odometry, Path, Person, Persons, Point, Pose, PoseStamped,
    PoseWithCovariance, PoseWithCovarianceStamped, Quaternion, RosMessage, StringMsg, TFMessage, Time,
    Transform, TransformStamped, Twist, TwistStamped, TwistWithCovariance, Vector3, PERSONS_MSG_DEFINITION,
    PERSON_MSG_DEFINITION, PERSON_TYPE_HASH,
};

const ROSBAGS: &str = "rosbags==0.11.9";

/// Decodes a payload and compares it with a known message: `Err` says what differs.
type DecodeAndCompare = Box<dyn Fn(&[u8]) -> Result<(), String> + Send + Sync>;

/// One message: its case name (a file name on both sides), type, bytes as Rust encodes them,
/// and a check of bytes someone else encoded.
struct Case {
    name: &'static str,
    type_name: &'static str,
    rust_bytes: Vec<u8>,
    decode_and_compare: DecodeAndCompare,
}

fn case<T>(name: &'static str, message: T) -> Case
where
    T: RosMessage + PartialEq + std::fmt::Debug + Send + Sync + 'static,
{
    let rust_bytes = message.to_cdr();
    Case {
        name,
        type_name: T::TYPE_NAME,
        rust_bytes,
        decode_and_compare: Box::new(move |bytes| match T::from_cdr(bytes) {
            Ok(decoded) if decoded == message => Ok(()),
            Ok(decoded) => Err(format!("decoded {decoded:#?}\nexpected {message:#?}")),
            Err(error) => Err(format!("not decoded: {error}")),
        }),
    }
}

fn header(sec: i32, nanosec: u32, frame_id: &str) -> Header {
    Header {
        stamp: Time { sec, nanosec },
        frame_id: frame_id.into(),
    }
}

fn point(x: f64, y: f64, z: f64) -> Point {
    Point { x, y, z }
}

fn vector(x: f64, y: f64, z: f64) -> Vector3 {
    Vector3 { x, y, z }
}

const TURNED: Quaternion = Quaternion {
    x: 0.0,
    y: 0.0,
    z: 0.6,
    w: 0.8,
};
const IDENTITY: Quaternion = Quaternion {
    x: 0.0,
    y: 0.0,
    z: 0.0,
    w: 1.0,
};

/// The messages of `ros2_interop.py`'s `cases()`, value for value.
fn cases() -> Vec<Case> {
    let pose_stamped = |nanosec, frame_id, position, orientation| PoseStamped {
        header: header(9, nanosec, frame_id),
        pose: Pose {
            position,
            orientation,
        },
    };
    vec![
        case(
            "LaserScan",
            LaserScan {
                header: header(1_700_000_000, 123_456_789, "laser"),
                angle_min: -1.5,
                angle_max: 1.5,
                angle_increment: 0.75,
                time_increment: 2f32.powi(-13),
                scan_time: 0.03125,
                range_min: 0.0625,
                range_max: 30.0,
                ranges: vec![1.0, f32::INFINITY, 2.5, f32::NEG_INFINITY, 0.5],
                intensities: vec![100.0, 0.0, 7.5, 1.0, 2.0],
            },
        ),
        case(
            "LaserScan_empty",
            LaserScan {
                header: header(0, 0, ""),
                ..LaserScan::default()
            },
        ),
        case(
            "Odometry",
            Odometry {
                header: header(12, 500, "odom"),
                child_frame_id: "base_link".into(),
                pose: PoseWithCovariance {
                    pose: Pose {
                        position: point(1.5, -2.25, 0.125),
                        orientation: TURNED,
                    },
                    covariance: std::array::from_fn(|i| i as f64 * 0.5),
                },
                twist: TwistWithCovariance {
                    twist: Twist {
                        linear: vector(0.375, 0.0, 0.0),
                        angular: vector(0.0, 0.0, -0.25),
                    },
                    covariance: std::array::from_fn(|i| 100.0 + i as f64),
                },
            },
        ),
        case(
            "PoseStamped",
            PoseStamped {
                header: header(3, 4, "map"),
                pose: Pose {
                    position: point(4.5, 5.5, 0.0),
                    orientation: Quaternion { z: -0.6, ..TURNED },
                },
            },
        ),
        case(
            "PoseWithCovarianceStamped",
            PoseWithCovarianceStamped {
                header: header(5, 6, "map"),
                pose: PoseWithCovariance {
                    pose: Pose {
                        position: point(-1.0, 2.0, 0.0),
                        orientation: IDENTITY,
                    },
                    covariance: std::array::from_fn(|i| i as f64 * 0.25),
                },
            },
        ),
        case(
            "Twist",
            Twist {
                linear: vector(0.5, 0.125, 0.0),
                angular: vector(0.0, 0.0, 1.25),
            },
        ),
        case(
            "TwistStamped",
            TwistStamped {
                header: header(7, 8, "base_link"),
                twist: Twist {
                    linear: vector(0.25, 0.0, 0.0),
                    angular: vector(0.0, 0.0, -0.5),
                },
            },
        ),
        case(
            "Path",
            Path {
                header: header(9, 10, "map"),
                poses: vec![
                    pose_stamped(10, "map", point(0.0, 0.0, 0.0), IDENTITY),
                    pose_stamped(11, "m", point(1.0, 0.5, 0.0), TURNED),
                    pose_stamped(12, "map_3", point(2.0, 1.5, 0.0), TURNED),
                ],
            },
        ),
        case(
            "Path_empty",
            Path {
                header: header(1, 2, "ma"),
                poses: Vec::new(),
            },
        ),
        case(
            "OccupancyGrid",
            OccupancyGrid {
                header: header(11, 12, "map"),
                info: MapMetaData {
                    map_load_time: Time { sec: 13, nanosec: 14 },
                    resolution: 0.0625,
                    width: 3,
                    height: 2,
                    origin: Pose {
                        position: point(-10.5, -4.25, 0.0),
                        orientation: TURNED,
                    },
                },
                data: vec![-1, 0, 100, 50, 0, -1],
            },
        ),
        case(
            "TFMessage",
            TFMessage {
                transforms: vec![
                    TransformStamped {
                        header: header(15, 16, "odom"),
                        child_frame_id: "base_link".into(),
                        transform: Transform {
                            translation: vector(1.0, 2.0, 0.0),
                            rotation: IDENTITY,
                        },
                    },
                    TransformStamped {
                        header: header(15, 17, "base_link"),
                        child_frame_id: "laser".into(),
                        transform: Transform {
                            translation: vector(0.25, 0.0, 0.5),
                            rotation: TURNED,
                        },
                    },
                ],
            },
        ),
        case(
            "String",
            StringMsg {
                data: "héllo wörld".into(),
            },
        ),
        case(
            "Persons",
            Persons {
                header: header(19, 20, "map"),
                persons: vec![
                    Person {
                        id: "7".into(),
                        joints: std::array::from_fn(|j| j as f64 * 0.5),
                        confidence: std::array::from_fn(|c| c as f32 * 0.03125),
                    },
                    Person {
                        id: "a1b2c".into(),
                        joints: std::array::from_fn(|j| -(j as f64)),
                        confidence: [1.0; 25],
                    },
                ],
            },
        ),
    ]
}

/// The workspace's Python with rosbags: `.venv` at the workspace root, made here when missing
/// (as `.ci/run` does), so that `cargo test --workspace` on a fresh machine runs these tests
/// too. As runtime/tests/recorder.rs does for the `mcap` package.
fn python() -> PathBuf {
    let root = FilePath::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let python = root.join(".venv/bin/python");
    let has_rosbags = || {
        Command::new(&python)
            .args([
                "-c",
                "import importlib.metadata as m, numpy, rosbags.serde; assert m.version('rosbags') == '0.11.9'",
            ])
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|status| status.success())
    };
    if !has_rosbags() {
        let made = (python.exists()
            || Command::new("python3")
                .args(["-m", "venv", ".venv"])
                .current_dir(&root)
                .status()
                .is_ok_and(|status| status.success()))
            && Command::new(root.join(".venv/bin/pip"))
                .args(["install", "--quiet", "--disable-pip-version-check", ROSBAGS])
                .current_dir(&root)
                .status()
                .is_ok_and(|status| status.success());
        assert!(
            made && has_rosbags(),
            "{} with {ROSBAGS} is missing and could not be made: run .ci/run, or in {}: \
             python3 -m venv .venv && .venv/bin/pip install {ROSBAGS}",
            python.display(),
            root.display()
        );
    }
    python
}

/// What one run of the script gave: its JSON report and the payloads rosbags wrote.
struct Interop {
    cases: Vec<Case>,
    report: serde_json::Value,
    /// Case name → rosbags' little-endian payload.
    rosbags: BTreeMap<String, Vec<u8>>,
    /// rosbags' big-endian LaserScan.
    rosbags_big_endian_scan: Vec<u8>,
}

/// Writes the Rust payloads and the `astron_msgs` definitions, runs the script once for all
/// tests, reads what it wrote and removes the folder.
fn interop() -> &'static Interop {
    static INTEROP: OnceLock<Interop> = OnceLock::new();
    INTEROP.get_or_init(|| {
        let python = python();
        let dir = std::env::temp_dir().join(format!("astron-ros2-interop-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("rust")).unwrap();
        std::fs::write(dir.join("person.msg"), PERSON_MSG_DEFINITION).unwrap();
        std::fs::write(dir.join("persons.msg"), PERSONS_MSG_DEFINITION).unwrap();
        let cases = cases();
        for case in &cases {
            std::fs::write(
                dir.join("rust").join(format!("{}.cdr", case.name)),
                &case.rust_bytes,
            )
            .unwrap();
        }
        let script = FilePath::new(env!("CARGO_MANIFEST_DIR")).join("tests/ros2_interop.py");
        let output = Command::new(python).arg(script).arg(&dir).output().unwrap();
        assert!(
            output.status.success(),
            "tests/ros2_interop.py failed:\n{}",
            String::from_utf8_lossy(&output.stderr)
        );
        let report: serde_json::Value = serde_json::from_slice(&output.stdout)
            .unwrap_or_else(|error| panic!("{error}: {}", String::from_utf8_lossy(&output.stdout)));
        let rosbags = cases
            .iter()
            .map(|case| {
                let path = dir.join("rosbags").join(format!("{}.cdr", case.name));
                let bytes =
                    std::fs::read(&path).unwrap_or_else(|error| panic!("{}: {error}", path.display()));
                (case.name.to_owned(), bytes)
            })
            .collect();
        let rosbags_big_endian_scan = std::fs::read(dir.join("rosbags_be/LaserScan.cdr")).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        Interop {
            cases,
            report,
            rosbags,
            rosbags_big_endian_scan,
        }
    })
}

#[test]
fn rosbags_payloads_decode_to_every_field_and_rust_encodes_the_same_bytes() {
    let interop = interop();
    let mut failures = Vec::new();
    for case in &interop.cases {
        let bytes = &interop.rosbags[case.name];
        if let Err(difference) = (case.decode_and_compare)(bytes) {
            failures.push(format!("{} ({}): {difference}", case.name, case.type_name));
        }
        if &case.rust_bytes != bytes {
            failures.push(format!(
                "{}: Rust encodes {:02x?}\nrosbags encodes {:02x?}",
                case.name, case.rust_bytes, bytes
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
    assert_eq!(interop.rosbags.len(), interop.cases.len());
}

#[test]
fn rosbags_big_endian_laser_scan_decodes_to_the_same_message() {
    let interop = interop();
    let bytes = &interop.rosbags_big_endian_scan;
    assert_eq!(&bytes[..2], &[0, 0], "rosbags wrote CDR_BE");
    let scan = LaserScan::from_cdr(bytes).unwrap();
    let little = LaserScan::from_cdr(&interop.rosbags["LaserScan"]).unwrap();
    assert_eq!(scan, little);
    assert_eq!(scan.ranges[1], f32::INFINITY);
}

#[test]
fn rust_payloads_are_read_by_rosbags_field_for_field() {
    let interop = interop();
    let decoded = &interop.report["decoded"];
    let mut failures = Vec::new();
    for case in &interop.cases {
        let result = &decoded[case.name];
        if result["equal"] != true {
            failures.push(format!("{}: {}", case.name, result["difference"]));
        }
        if result["same_bytes"] != true {
            failures.push(format!("{}: rosbags re-serialises to other bytes", case.name));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    assert_eq!(decoded.as_object().unwrap().len(), interop.cases.len());
    // What rosbags read, spot-checked here too, so the comparison above is not taken on trust.
    let scan = &decoded["LaserScan"]["message"];
    assert_eq!(scan["header"]["frame_id"], "laser");
    assert_eq!(scan["header"]["stamp"]["nanosec"], 123_456_789);
    assert_eq!(scan["ranges"], serde_json::json!([1.0, "inf", 2.5, "-inf", 0.5]));
    let odometry = &decoded["Odometry"]["message"];
    assert_eq!(odometry["child_frame_id"], "base_link");
    assert_eq!(odometry["pose"]["covariance"][35], 17.5);
    assert_eq!(odometry["twist"]["twist"]["angular"]["z"], -0.25);
    let grid = &decoded["OccupancyGrid"]["message"];
    assert_eq!(grid["data"], serde_json::json!([-1, 0, 100, 50, 0, -1]));
    assert_eq!(grid["info"]["origin"]["position"]["x"], -10.5);
    let path = &decoded["Path"]["message"];
    assert_eq!(path["poses"][2]["header"]["frame_id"], "map_3");
    assert_eq!(path["poses"][2]["pose"]["position"]["y"], 1.5);
    let persons = &decoded["Persons"]["message"];
    assert_eq!(persons["persons"][1]["id"], "a1b2c");
    assert_eq!(persons["persons"][0]["joints"][74], 37.0);
    assert_eq!(persons["persons"][0]["confidence"][24], 0.75);
    assert_eq!(decoded["String"]["message"]["data"], "héllo wörld");
}

#[test]
fn type_hashes_are_the_ones_rosbags_computes() {
    let hashes = &interop().report["hashes"];
    let ours = [
        (LaserScan::TYPE_NAME, LaserScan::TYPE_HASH),
        (Odometry::TYPE_NAME, Odometry::TYPE_HASH),
        (PoseStamped::TYPE_NAME, PoseStamped::TYPE_HASH),
        (
            PoseWithCovarianceStamped::TYPE_NAME,
            PoseWithCovarianceStamped::TYPE_HASH,
        ),
        (Twist::TYPE_NAME, Twist::TYPE_HASH),
        (TwistStamped::TYPE_NAME, TwistStamped::TYPE_HASH),
        (Path::TYPE_NAME, Path::TYPE_HASH),
        (OccupancyGrid::TYPE_NAME, OccupancyGrid::TYPE_HASH),
        (TFMessage::TYPE_NAME, TFMessage::TYPE_HASH),
        (StringMsg::TYPE_NAME, StringMsg::TYPE_HASH),
        (Persons::TYPE_NAME, Persons::TYPE_HASH),
        ("astron_msgs/msg/Person", PERSON_TYPE_HASH),
    ];
    let mut failures = Vec::new();
    for (type_name, hash) in ours {
        if hashes[type_name] != hash {
            failures.push(format!("{type_name}: ours {hash}, rosbags {}", hashes[type_name]));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
