//! Parsing and validation of scenario files: the DESIGN.md §4 example, and one test per kind
//! of error with the line, column and field it names.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use crate::geometry::{Point, Pose, Shape};
use crate::world::{GoalFact, KnowledgeChoice, Subsystem, World, DEFAULT_WALL_THICKNESS};

use super::*;

/// The example of DESIGN.md §4, verbatim.
const CAFE: &str = r#"{
  "name": "cafe-env3",
  "map": { "min": [-3.0, -1.0], "max": [3.0, 7.0] },
  "walls": [ { "from": [0.0, 2.0], "to": [1.5, 2.0] } ],
  "objects": [
    { "id": "table1",  "label": "table",  "pose": [0.0, 3.0, 0.0], "shape": { "rect": [1.2, 0.8] } },
    { "id": "chair1",  "label": "chair",  "pose": [1.0, 3.0, 0.0], "shape": { "rect": [0.45, 0.45] } },
    { "id": "person1", "label": "person", "pose": [1.0, 3.0, 3.14], "shape": { "circle": 0.25 }, "seated_on": "chair1" },
    { "id": "bottle1", "label": "bottle", "on": "table1" }
  ],
  "robot": { "footprint": { "circle": 0.22 }, "subsystems": ["mobile_base", "speaker", "manipulator"],
             "pose": [0.5, 0.0, 1.57], "holding": null },
  "task": { "goal": [2.0, 6.0] }
}"#;

const ORIGIN: &str = "fixtures/scenarios/cafe.json";

fn parse(text: &str) -> Result<World, ScenarioError> {
    parse_scenario(text, Path::new(ORIGIN))
}

/// The cafe scenario with one replacement, which must apply exactly once.
fn cafe_with(from: &str, to: &str) -> String {
    assert_eq!(
        CAFE.matches(from).count(),
        1,
        "`{from}` must occur once in the example"
    );
    CAFE.replace(from, to)
}

fn parse_error(text: &str) -> ScenarioError {
    match parse(text) {
        Ok(_) => panic!("the scenario should have been rejected"),
        Err(error) => error,
    }
}

fn assert_at(error: &ScenarioError, line: usize, column: usize, field: &str) {
    assert_eq!(
        (error.line, error.column, error.field.as_str()),
        (line, column, field),
        "{error}"
    );
    assert_eq!(error.file, Path::new(ORIGIN));
}

#[test]
#[allow(clippy::approx_constant)] // 3.14 is the example file's yaw, not an attempt at π.
fn design_example_loads_with_counts_and_poses_works() {
    let world = parse(CAFE).unwrap();
    assert_eq!(world.name, "cafe-env3");
    assert_eq!(world.map.min, Point::new(-3.0, -1.0));
    assert_eq!(world.map.max, Point::new(3.0, 7.0));
    assert_eq!(world.walls.len(), 1);
    assert_eq!(world.walls[0].thickness, DEFAULT_WALL_THICKNESS);
    assert_eq!(world.objects.len(), 4);
    assert_eq!(world.objects[0].pose, Pose::new(0.0, 3.0, 0.0));
    assert_eq!(
        world.objects[0].shape,
        Some(Shape::Rect {
            length: 1.2,
            width: 0.8
        })
    );
    assert_eq!(world.objects[2].pose, Pose::new(1.0, 3.0, 3.14));
    assert_eq!(world.objects[2].shape, Some(Shape::Circle { radius: 0.25 }));
    assert_eq!(world.objects[2].seated_on, Some(1));
    assert_eq!(world.robot.subsystems.len(), 3);
    assert!(world.robot.subsystems.contains(&Subsystem::Manipulator));
    assert_eq!(world.robot.actions, None);
    assert_eq!(world.robot.pose, Pose::new(0.5, 0.0, 1.57));
    assert_eq!(world.robot.holding, None);
    assert_eq!(world.task.goal, Some(Point::new(2.0, 6.0)));
    assert!(world.task.goal_scene.is_empty());
    assert_eq!(world.task.approach, None);
    assert_eq!(world.knowledge, KnowledgeChoice::Astron);
}

#[test]
fn bottle_on_table_without_pose_takes_table_pose_works() {
    let world = parse(CAFE).unwrap();
    let bottle = &world.objects[3];
    assert_eq!(bottle.on, Some(0));
    assert_eq!(bottle.pose, world.objects[0].pose);
    assert_eq!(bottle.shape, None);
}

#[test]
fn optional_fields_parse_into_world_works() {
    let text = cafe_with(
        r#""task": { "goal": [2.0, 6.0] }"#,
        r#""task": { "goal_scene": [["bottle1", "on", "chair1"]],
            "approach": { "people": ["person1"], "voice_importance": 0.9 } },
  "knowledge": "../knowledge/cafe.json""#,
    );
    let text = text.replace(
        r#""holding": null"#,
        r#""holding": "bottle1", "actions": ["movement"]"#,
    );
    let world = parse(&text).unwrap();
    assert_eq!(world.robot.holding, Some(3));
    assert_eq!(world.robot.actions, Some(BTreeSet::from(["movement".to_owned()])));
    assert!(world.robot.may_use("movement") && !world.robot.may_use("speech1"));
    assert_eq!(world.task.goal, None);
    assert_eq!(
        world.task.goal_scene,
        vec![GoalFact {
            subject: "bottle1".to_owned(),
            relation: "on".to_owned(),
            object: "chair1".to_owned(),
        }]
    );
    let approach = world.task.approach.unwrap();
    assert_eq!(approach.people, vec![2]);
    assert_eq!(approach.voice_importance, 0.9);
    assert_eq!(approach.reliability, DEFAULT_RELIABILITY);
    assert_eq!(
        world.knowledge,
        KnowledgeChoice::File(PathBuf::from("fixtures/scenarios/../knowledge/cafe.json"))
    );
}

#[test]
fn built_in_knowledge_names_parse_works() {
    let text = cafe_with(
        r#""name": "cafe-env3","#,
        r#""name": "cafe-env3", "knowledge": "wdag","#,
    );
    assert_eq!(parse(&text).unwrap().knowledge, KnowledgeChoice::Wdag);
    let text = cafe_with(
        r#""name": "cafe-env3","#,
        r#""name": "cafe-env3", "knowledge": "astron","#,
    );
    assert_eq!(parse(&text).unwrap().knowledge, KnowledgeChoice::Astron);
}

#[test]
fn malformed_json_reports_line_and_column_fails() {
    // The comma after the wall list is missing; serde_json notices at the next key.
    let error = parse_error(&cafe_with(r#""to": [1.5, 2.0] } ],"#, r#""to": [1.5, 2.0] } ]"#));
    assert!(matches!(&error.kind, ScenarioErrorKind::Syntax(m) if m == "expected `,` or `}`"));
    assert_eq!((error.line, error.column), (5, 3));
    assert_eq!(
        error.to_string(),
        "fixtures/scenarios/cafe.json:5:3: malformed JSON: expected `,` or `}`"
    );
}

#[test]
fn truncated_file_reports_end_fails() {
    let error = parse_error("{\n  \"name\": \"x\",\n  ");
    assert!(matches!(&error.kind, ScenarioErrorKind::Syntax(m) if m.starts_with("EOF")));
    assert_eq!((error.line, error.column), (3, 2));
}

#[test]
fn trailing_text_after_document_fails() {
    let error = parse_error(&format!("{CAFE}\nx"));
    assert!(matches!(&error.kind, ScenarioErrorKind::Syntax(m) if m == "trailing characters"));
    assert_at(&error, 15, 1, "");
}

#[test]
fn unknown_top_level_field_names_field_and_position_fails() {
    let error = parse_error(&cafe_with(
        r#""name": "cafe-env3","#,
        r#""name": "cafe-env3", "colour": 1,"#,
    ));
    assert!(matches!(&error.kind, ScenarioErrorKind::Schema(m) if m.starts_with("unknown field `colour`")));
    // serde_json points at the closing quote of the key.
    assert_at(&error, 2, 31, "colour");
}

#[test]
fn unknown_nested_field_names_field_and_position_fails() {
    let error = parse_error(&cafe_with(
        r#""label": "bottle", "on""#,
        r#""label": "bottle", "colour": "green", "on""#,
    ));
    assert!(matches!(&error.kind, ScenarioErrorKind::Schema(m) if m.starts_with("unknown field `colour`")));
    assert_at(&error, 9, 50, "objects[3].colour");

    let error = parse_error(&cafe_with(r#"{ "circle": 0.22 }"#, r#"{ "square": 0.22 }"#));
    assert!(matches!(&error.kind, ScenarioErrorKind::Schema(m) if m.starts_with("unknown field `square`")));
    assert_at(&error, 11, 36, "robot.footprint.square");
}

#[test]
fn missing_field_names_enclosing_object_fails() {
    let error = parse_error(&cafe_with(r#""label": "bottle", "#, ""));
    assert!(matches!(&error.kind, ScenarioErrorKind::Schema(m) if m == "missing field `label`"));
    // serde_json notices at the closing brace of the object.
    assert_at(&error, 9, 39, "objects[3]");
}

#[test]
fn wrong_type_names_field_fails() {
    let error = parse_error(&cafe_with("[0.5, 0.0, 1.57]", r#"[0.5, "0.0", 1.57]"#));
    assert!(matches!(&error.kind, ScenarioErrorKind::Schema(m) if m.starts_with("invalid type: string")));
    assert_at(&error, 12, 32, "robot.pose[1]");
}

#[test]
fn pose_with_wrong_length_fails() {
    let error = parse_error(&cafe_with("[0.5, 0.0, 1.57]", "[0.5, 0.0, 1.57, 2.0]"));
    assert_eq!(
        error.kind,
        ScenarioErrorKind::Schema("invalid length 4, expected an array of 3 elements".to_owned())
    );
    assert_at(&error, 12, 42, "robot.pose");

    let error = parse_error(&cafe_with("[0.5, 0.0, 1.57]", "[0.5, 0.0]"));
    assert_eq!(
        error.kind,
        ScenarioErrorKind::Schema("invalid length 2, expected an array of 3 elements".to_owned())
    );
    assert_at(&error, 12, 31, "robot.pose");
}

#[test]
fn shape_with_two_kinds_fails() {
    let error = parse_error(&cafe_with(
        r#"{ "circle": 0.22 }"#,
        r#"{ "circle": 0.22, "rect": [1, 1] }"#,
    ));
    assert!(matches!(&error.kind, ScenarioErrorKind::Schema(m) if m.starts_with("a shape is either")));
    assert_at(&error, 11, 27, "robot.footprint");
}

#[test]
fn huge_exponent_is_not_finite_fails() {
    let error = parse_error(&cafe_with("[0.0, 3.0, 0.0]", "[0.0, 3e999, 0.0]"));
    assert_eq!(error.kind, ScenarioErrorKind::NotFinite);
    assert_at(&error, 6, 57, "objects[0].pose[1]");
}

#[test]
fn duplicate_id_names_second_object_fails() {
    let error = parse_error(&cafe_with(r#""id": "chair1""#, r#""id": "table1""#));
    assert_eq!(
        error.kind,
        ScenarioErrorKind::DuplicateId {
            id: "table1".to_owned(),
            first: 0
        }
    );
    assert_at(&error, 7, 13, "objects[1].id");
}

#[test]
fn unknown_reference_names_field_fails() {
    let error = parse_error(&cafe_with(r#""seated_on": "chair1""#, r#""seated_on": "chair9""#));
    assert_eq!(
        error.kind,
        ScenarioErrorKind::UnknownReference {
            id: "chair9".to_owned()
        }
    );
    assert_at(&error, 8, 111, "objects[2].seated_on");

    let error = parse_error(&cafe_with(r#""holding": null"#, r#""holding": "cup1""#));
    assert_eq!(
        error.kind,
        ScenarioErrorKind::UnknownReference {
            id: "cup1".to_owned()
        }
    );
    assert_at(&error, 12, 51, "robot.holding");

    let error = parse_error(&cafe_with(
        r#""goal": [2.0, 6.0]"#,
        r#""approach": { "people": ["person1", "person2"], "voice_importance": 0.1 }"#,
    ));
    assert_eq!(
        error.kind,
        ScenarioErrorKind::UnknownReference {
            id: "person2".to_owned()
        }
    );
    assert_at(&error, 13, 49, "task.approach.people[1]");
}

#[test]
fn object_on_itself_is_a_cycle_fails() {
    let error = parse_error(&cafe_with(r#""on": "table1""#, r#""on": "bottle1""#));
    assert_eq!(
        error.kind,
        ScenarioErrorKind::ReferenceCycle {
            id: "bottle1".to_owned()
        }
    );
    assert_at(&error, 9, 49, "objects[3].on");
}

#[test]
fn object_without_pose_fails() {
    let error = parse_error(&cafe_with(r#""pose": [1.0, 3.0, 0.0], "#, ""));
    assert_eq!(error.kind, ScenarioErrorKind::MissingPose);
    assert_at(&error, 7, 5, "objects[1]");
}

#[test]
fn goal_inside_obstacle_names_obstacle_fails() {
    let error = parse_error(&cafe_with("[2.0, 6.0]", "[0.3, 3.1]"));
    assert_eq!(
        error.kind,
        ScenarioErrorKind::InsideObstacle {
            point: [0.3, 3.1],
            obstacle: "table1".to_owned()
        }
    );
    assert_at(&error, 13, 21, "task.goal");

    let error = parse_error(&cafe_with("[2.0, 6.0]", "[1.0, 2.0]"));
    assert_eq!(
        error.kind,
        ScenarioErrorKind::InsideObstacle {
            point: [1.0, 2.0],
            obstacle: "wall 0".to_owned()
        }
    );
}

#[test]
fn goal_outside_map_fails() {
    let error = parse_error(&cafe_with("[2.0, 6.0]", "[9.0, 1.0]"));
    assert_eq!(
        error.kind,
        ScenarioErrorKind::OutsideMap {
            what: "goal",
            point: [9.0, 1.0]
        }
    );
    assert_eq!(
        error.to_string(),
        "fixtures/scenarios/cafe.json:13:21: task.goal: goal (9.00, 1.00) lies outside the map"
    );
}

#[test]
fn robot_outside_map_fails() {
    let error = parse_error(&cafe_with("[0.5, 0.0, 1.57]", "[0.5, -2.0, 1.57]"));
    assert_eq!(
        error.kind,
        ScenarioErrorKind::OutsideMap {
            what: "robot position",
            point: [0.5, -2.0]
        }
    );
    assert_at(&error, 12, 22, "robot.pose");
}

#[test]
fn unknown_subsystem_names_index_fails() {
    let error = parse_error(&cafe_with(r#""manipulator"]"#, r#""manipulator", "jetpack"]"#));
    assert_eq!(
        error.kind,
        ScenarioErrorKind::UnknownSubsystem {
            name: "jetpack".to_owned()
        }
    );
    assert_at(&error, 11, 103, "robot.subsystems[3]");
}

#[test]
fn negative_size_names_dimension_fails() {
    let error = parse_error(&cafe_with("[1.2, 0.8]", "[1.2, -0.8]"));
    assert_eq!(error.kind, ScenarioErrorKind::NonPositiveSize { value: -0.8 });
    assert_at(&error, 6, 93, "objects[0].shape.rect[1]");

    let error = parse_error(&cafe_with(r#""circle": 0.22"#, r#""circle": 0"#));
    assert_eq!(error.kind, ScenarioErrorKind::NonPositiveSize { value: 0.0 });
    assert_at(&error, 11, 39, "robot.footprint.circle");

    let error = parse_error(&cafe_with(
        r#""to": [1.5, 2.0] }"#,
        r#""to": [1.5, 2.0], "thickness": -1 }"#,
    ));
    assert_eq!(error.kind, ScenarioErrorKind::NonPositiveSize { value: -1.0 });
    assert_at(&error, 4, 67, "walls[0].thickness");
}

#[test]
fn zero_length_wall_fails() {
    let error = parse_error(&cafe_with("[1.5, 2.0]", "[0.0, 2.0]"));
    assert_eq!(error.kind, ScenarioErrorKind::ZeroLengthWall);
    assert_at(&error, 4, 42, "walls[0].to");
}

#[test]
fn empty_map_fails() {
    let error = parse_error(&cafe_with("[3.0, 7.0]", "[3.0, -1.0]"));
    assert_eq!(
        error.kind,
        ScenarioErrorKind::EmptyMap {
            min: [-3.0, -1.0],
            max: [3.0, -1.0]
        }
    );
    assert_at(&error, 3, 40, "map.max");
}

#[test]
fn footprint_overlapping_table_fails() {
    // 0.5 m from the table's edge at y = 2.6 would be clear; 0.1 m is not.
    let error = parse_error(&cafe_with("[0.5, 0.0, 1.57]", "[-0.5, 2.5, 1.57]"));
    assert_eq!(
        error.kind,
        ScenarioErrorKind::FootprintCollides {
            radius: 0.22,
            obstacle: "table1".to_owned()
        }
    );
    assert_at(&error, 12, 22, "robot.pose");
    assert_eq!(
        error.to_string(),
        "fixtures/scenarios/cafe.json:12:22: robot.pose: the robot's footprint (a disc of radius \
             0.22 m) at its start overlaps table1"
    );
    assert!(parse(&cafe_with("[0.5, 0.0, 1.57]", "[-0.5, 2.1, 1.57]")).is_ok());
}

#[test]
fn footprint_leaving_map_fails() {
    let error = parse_error(&cafe_with("[0.5, 0.0, 1.57]", "[0.5, -0.9, 1.57]"));
    assert_eq!(
        error.kind,
        ScenarioErrorKind::FootprintCollides {
            radius: 0.22,
            obstacle: "the map border".to_owned()
        }
    );
    assert_at(&error, 12, 22, "robot.pose");
}

#[test]
fn footprint_over_held_object_works() {
    // A bottle with a shape of its own, held by the robot and placed at the robot.
    let text = cafe_with(
        r#"{ "id": "bottle1", "label": "bottle", "on": "table1" }"#,
        r#"{ "id": "bottle1", "label": "bottle", "pose": [0.5, 0.0, 0.0], "shape": { "circle": 0.04 } }"#,
    );
    let text = text.replace(r#""holding": null"#, r#""holding": "bottle1""#);
    assert_eq!(parse(&text).unwrap().robot.holding, Some(3));
    let error = parse_error(&text.replace(r#""holding": "bottle1""#, r#""holding": null"#));
    assert_eq!(
        error.kind,
        ScenarioErrorKind::FootprintCollides {
            radius: 0.22,
            obstacle: "bottle1".to_owned()
        }
    );
}

#[test]
fn voice_importance_outside_unit_interval_fails() {
    let error = parse_error(&cafe_with(
        r#""goal": [2.0, 6.0]"#,
        r#""approach": { "people": ["person1"], "voice_importance": 1.5 }"#,
    ));
    assert_eq!(
        error.kind,
        ScenarioErrorKind::OutOfRange {
            value: 1.5,
            min: 0.0,
            max: 1.0
        }
    );
    assert_at(&error, 13, 70, "task.approach.voice_importance");
}

#[test]
fn empty_task_fails() {
    let error = parse_error(&cafe_with(r#"{ "goal": [2.0, 6.0] }"#, r#"{ "goal_scene": [] }"#));
    assert_eq!(error.kind, ScenarioErrorKind::EmptyTask);
    assert_at(&error, 13, 11, "task");
}

#[test]
fn empty_id_fails() {
    let error = parse_error(&cafe_with(r#""id": "bottle1""#, r#""id": """#));
    assert_eq!(error.kind, ScenarioErrorKind::Empty);
    assert_at(&error, 9, 13, "objects[3].id");
}

#[test]
fn unreadable_file_reports_no_position_fails() {
    let path = Path::new("fixtures/scenarios/does-not-exist.json");
    let error = load_scenario(path).unwrap_err();
    assert!(
        matches!(
            error.kind,
            ScenarioErrorKind::File(crate::input_file::InputFileError::Io { .. })
        ),
        "{error}"
    );
    assert_eq!((error.line, error.column, error.field.as_str()), (0, 0, ""));
    assert!(error
        .to_string()
        .starts_with("fixtures/scenarios/does-not-exist.json: cannot read the file: "));
}

#[test]
fn unknown_goal_scene_name_names_word_fails() {
    // `sofa` is neither an id nor a label of the café; the object end of the first fact.
    let error = parse_error(&cafe_with(
        r#""goal": [2.0, 6.0]"#,
        r#""goal_scene": [["bottle1", "on", "table1"], ["chair1", "in", "sofa"]]"#,
    ));
    assert_eq!(
        error.kind,
        ScenarioErrorKind::UnknownGoalName {
            name: "sofa".to_owned()
        }
    );
    assert_at(&error, 13, 74, "task.goal_scene[1][2]");
    assert_eq!(
        error.to_string(),
        "fixtures/scenarios/cafe.json:13:74: task.goal_scene[1][2]: \
         `sofa` names no object id, label, robot or subsystem of the scenario"
    );

    // A subsystem the robot lacks is unknown too; the subject end.
    let error = parse_error(&cafe_with(
        r#""goal": [2.0, 6.0]"#,
        r#""goal_scene": [["camera", "held", "bottle"]]"#,
    ));
    assert_eq!(
        error.kind,
        ScenarioErrorKind::UnknownGoalName {
            name: "camera".to_owned()
        }
    );
    assert_at(&error, 13, 29, "task.goal_scene[0][0]");
}

#[test]
fn unknown_goal_scene_relation_names_word_fails() {
    let error = parse_error(&cafe_with(
        r#""goal": [2.0, 6.0]"#,
        r#""goal_scene": [["chair1", "under", "table"]]"#,
    ));
    assert_eq!(
        error.kind,
        ScenarioErrorKind::UnknownGoalRelation {
            relation: "under".to_owned()
        }
    );
    assert_at(&error, 13, 39, "task.goal_scene[0][1]");
    assert!(error
        .to_string()
        .ends_with("unknown relation `under` (known: beside, around, in, on, held, free, holds)"));
}

#[test]
fn goal_scene_by_id_label_robot_and_subsystem_works() {
    let world = parse(&cafe_with(
        r#""goal": [2.0, 6.0]"#,
        r#""goal_scene": [["bottle1", "on", "table"], ["manipulator", "free", "manipulator"], ["robot", "beside", "chair1"]]"#,
    ))
    .unwrap();
    assert_eq!(world.task.goal_scene.len(), 3);
}

mod limits {
    //! One test per limit of `crate::limits` that a scenario can exceed, each naming the field.

    use std::process::Command;
    use std::sync::mpsc;
    use std::time::Duration;

    use super::*;
    use crate::input_file::{FileKind, InputFileError};
    use crate::limits::{
        MAX_COORDINATE, MAX_GOAL_FACTS, MAX_MAP_SIDE, MAX_OBJECTS, MAX_SCENARIO_BYTES, MAX_SIZE, MAX_WALLS,
        MIN_SIZE,
    };

    /// A fresh folder under the system's temporary folder, removed on drop.
    struct Folder(PathBuf);

    impl Folder {
        fn new(name: &str) -> Self {
            let path = std::env::temp_dir().join(format!("planner-scenario-{name}-{}", std::process::id()));
            let _ = std::fs::remove_dir_all(&path);
            std::fs::create_dir_all(&path).unwrap();
            Self(path)
        }
    }

    impl Drop for Folder {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    fn file_error(path: &Path) -> InputFileError {
        match load_scenario(path) {
            Err(ScenarioError {
                kind: ScenarioErrorKind::File(error),
                line: 0,
                column: 0,
                ..
            }) => error,
            other => panic!("expected a file error without position, got {other:?}"),
        }
    }

    #[test]
    fn file_over_the_byte_limit_is_refused_unparsed_fails() {
        let folder = Folder::new("large");
        let path = folder.0.join("large.json");
        // Valid JSON padded with spaces past the limit: refused by size, not parsed.
        let mut text = CAFE.to_owned();
        text.push_str(&" ".repeat(MAX_SCENARIO_BYTES as usize + 1 - CAFE.len()));
        std::fs::write(&path, &text).unwrap();
        assert_eq!(
            file_error(&path),
            InputFileError::TooLarge {
                size: MAX_SCENARIO_BYTES + 1,
                max: MAX_SCENARIO_BYTES
            }
        );
        // One byte less is read and parsed.
        text.pop();
        std::fs::write(&path, &text).unwrap();
        assert_eq!(load_scenario(&path).unwrap().name, "cafe-env3");
    }

    #[test]
    fn directory_and_device_are_refused_fails() {
        let folder = Folder::new("directory");
        assert_eq!(
            file_error(&folder.0),
            InputFileError::NotRegularFile(FileKind::Directory)
        );
        #[cfg(unix)]
        assert_eq!(
            file_error(Path::new("/dev/zero")),
            InputFileError::NotRegularFile(FileKind::CharacterDevice)
        );
    }

    /// A FIFO without a writer: the loader answers at once. It runs on a thread so that a
    /// regression fails here instead of hanging the suite.
    #[cfg(unix)]
    #[test]
    fn fifo_is_refused_promptly_fails() {
        let folder = Folder::new("fifo");
        let path = folder.0.join("scenario.json");
        assert!(Command::new("mkfifo").arg(&path).status().unwrap().success());
        let (sender, receiver) = mpsc::channel();
        std::thread::spawn(move || sender.send(load_scenario(&path).map(|world| world.name)).unwrap());
        let result = receiver
            .recv_timeout(Duration::from_secs(30))
            .expect("load_scenario blocked on a FIFO");
        let error = result.unwrap_err();
        assert_eq!(
            error.kind,
            ScenarioErrorKind::File(InputFileError::NotRegularFile(FileKind::Fifo))
        );
        assert!(
            error.to_string().ends_with(
                "scenario.json: cannot read the file: it is a FIFO (named pipe), not a regular file"
            ),
            "{error}"
        );
    }

    #[test]
    fn map_far_from_the_origin_fails() {
        let error = parse_error(&cafe_with(r#""min": [-3.0, -1.0]"#, r#""min": [-3.0, -1e6]"#));
        assert_eq!(
            error.kind,
            ScenarioErrorKind::OutOfRange {
                value: -1e6,
                min: -MAX_COORDINATE,
                max: MAX_COORDINATE
            }
        );
        assert_at(&error, 3, 26, "map.min[1]");
    }

    #[test]
    fn map_too_long_or_too_large_fails() {
        // The issue's 6 m × 2·10⁹ m map is far from the origin; a long thin one within reach.
        let error = parse_error(&cafe_with(r#""max": [3.0, 7.0]"#, r#""max": [3.0, 1500.0]"#));
        assert_eq!(
            error.kind,
            ScenarioErrorKind::MapTooLarge {
                width: 6.0,
                height: 1501.0
            }
        );
        assert_at(&error, 3, 40, "map.max");
        assert_eq!(
            error.to_string(),
            "fixtures/scenarios/cafe.json:3:40: map.max: the map is 6 m × 1501 m; at most 1000 m a side and 40000 m² in all"
        );
        const { assert!(1501.0 > MAX_MAP_SIDE) };
        // 300 m × 300 m: each side allowed, the area not.
        let error = parse_error(&cafe_with(r#""max": [3.0, 7.0]"#, r#""max": [297.0, 299.0]"#));
        assert!(
            matches!(error.kind, ScenarioErrorKind::MapTooLarge { .. }),
            "{error}"
        );
        assert!(parse(&cafe_with(r#""max": [3.0, 7.0]"#, r#""max": [190.0, 190.0]"#)).is_ok());
    }

    #[test]
    fn pillar_larger_than_any_map_fails() {
        let error = parse_error(&cafe_with(r#""rect": [1.2, 0.8]"#, r#""circle": 4.3e9"#));
        assert_eq!(
            error.kind,
            ScenarioErrorKind::OutOfRange {
                value: 4.3e9,
                min: MIN_SIZE,
                max: MAX_SIZE
            }
        );
        assert_at(&error, 6, 89, "objects[0].shape.circle");
        assert!(
            error
                .to_string()
                .ends_with("4300000000 lies outside [0.001, 1000]"),
            "{error}"
        );
    }

    #[test]
    fn size_below_the_resolution_fails() {
        let error = parse_error(&cafe_with("[0.45, 0.45]", "[0.45, 0.0001]"));
        assert_eq!(
            error.kind,
            ScenarioErrorKind::OutOfRange {
                value: 0.0001,
                min: MIN_SIZE,
                max: MAX_SIZE
            }
        );
        assert_eq!(error.field, "objects[1].shape.rect[1]");
    }

    /// The café with `objects` (JSON array members) in place of its objects.
    fn cafe_with_objects(objects: &str) -> String {
        let start = CAFE.find("  \"objects\": [").unwrap();
        let end = CAFE.find("  \"robot\"").unwrap();
        format!(
            "{}  \"objects\": [\n{objects}\n  ],\n{}",
            &CAFE[..start],
            &CAFE[end..]
        )
    }

    fn small_objects(count: usize) -> String {
        (0..count)
            .map(|i| {
                format!(
                    r#"    {{ "id": "box{i}", "label": "box", "pose": [{:.2}, 6.9, 0.0], "shape": {{ "circle": 0.001 }} }}"#,
                    -2.9 + 0.002 * i as f64
                )
            })
            .collect::<Vec<_>>()
            .join(",\n")
    }

    #[test]
    fn more_objects_than_the_limit_fails() {
        let error = parse_error(&cafe_with_objects(&small_objects(MAX_OBJECTS + 1)));
        assert_eq!(
            error.kind,
            ScenarioErrorKind::TooMany {
                what: "objects",
                max: MAX_OBJECTS,
                constant: "MAX_OBJECTS"
            }
        );
        assert_at(&error, 6 + MAX_OBJECTS, 5, "objects[2000]");
        assert!(error
            .to_string()
            .ends_with("more than 2000 objects (planner::limits::MAX_OBJECTS)"));
        assert_eq!(
            parse(&cafe_with_objects(&small_objects(MAX_OBJECTS)))
                .unwrap()
                .objects
                .len(),
            MAX_OBJECTS
        );
    }

    #[test]
    fn more_walls_than_the_limit_fails() {
        let walls = (0..=MAX_WALLS)
            .map(|_| r#"{ "from": [-2.0, 5.0], "to": [-1.0, 5.0] }"#)
            .collect::<Vec<_>>()
            .join(", ");
        let error = parse_error(&cafe_with(
            r#"[ { "from": [0.0, 2.0], "to": [1.5, 2.0] } ]"#,
            &format!("[ {walls} ]"),
        ));
        assert!(
            matches!(
                error.kind,
                ScenarioErrorKind::TooMany {
                    what: "walls",
                    max: MAX_WALLS,
                    ..
                }
            ),
            "{error}"
        );
        assert_eq!(error.field, "walls[2000]");
    }

    #[test]
    fn outlines_longer_than_the_limit_fail() {
        // A 190 m × 190 m room (760 m of border) with discs of 190 m radius, 1194 m of outline
        // each: the 17th passes 20 000 m.
        let discs = (0..17)
            .map(|i| {
                format!(
                    r#"    {{ "id": "disc{i}", "label": "disc", "pose": [100.0, 100.0, 0.0], "shape": {{ "circle": 190.0 }} }}"#
                )
            })
            .collect::<Vec<_>>()
            .join(",\n");
        let text = cafe_with_objects(&discs).replace(r#""max": [3.0, 7.0]"#, r#""max": [187.0, 189.0]"#);
        let error = parse_error(&text);
        let ScenarioErrorKind::OutlinesTooLong { total } = error.kind else {
            panic!("{error}");
        };
        assert!(total > 20_000.0 && total < 20_000.0 + 1194.0 + 1.0, "{total}");
        assert_eq!(error.field, "objects[16].shape");
        assert!(error.to_string().contains("more than 20000 m"), "{error}");
    }

    #[test]
    fn more_goal_facts_than_the_limit_fails() {
        let facts = (0..=MAX_GOAL_FACTS)
            .map(|_| r#"["bottle1", "on", "table1"]"#)
            .collect::<Vec<_>>()
            .join(", ");
        let error = parse_error(&cafe_with(
            r#""goal": [2.0, 6.0]"#,
            &format!(r#""goal_scene": [{facts}]"#),
        ));
        assert!(
            matches!(
                error.kind,
                ScenarioErrorKind::TooMany {
                    what: "goal-scene facts",
                    ..
                }
            ),
            "{error}"
        );
        assert_eq!(error.field, "task.goal_scene[64]");
    }
}

#[test]
fn goal_tolerance_defaults_and_parses_works() {
    assert_eq!(
        parse(CAFE).unwrap().task.goal_tolerance,
        crate::action_graph::DEFAULT_GOAL_TOLERANCE
    );
    let text = cafe_with(
        r#""goal": [2.0, 6.0]"#,
        r#""goal": [2.0, 6.0], "goal_tolerance": 0.5"#,
    );
    assert_eq!(parse(&text).unwrap().task.goal_tolerance, 0.5);
    let text = cafe_with(
        r#""goal": [2.0, 6.0]"#,
        r#""goal": [2.0, 6.0], "goal_tolerance": 0"#,
    );
    assert_eq!(parse(&text).unwrap().task.goal_tolerance, 0.0);
}

#[test]
fn goal_tolerance_out_of_range_names_field_fails() {
    for value in ["-0.1", "2.5", "1e308"] {
        let text = cafe_with(
            r#""goal": [2.0, 6.0]"#,
            &format!(r#""goal": [2.0, 6.0], "goal_tolerance": {value}"#),
        );
        let error = parse_error(&text);
        assert_eq!(error.field, "task.goal_tolerance", "{value}: {error}");
        assert!(
            error.to_string().contains("lies outside [0, 2]"),
            "{value}: {error}"
        );
    }
}
