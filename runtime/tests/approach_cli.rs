//! Integration tests of `astron approach` (DESIGN.md §5), run as a child process from the
//! workspace root on the Table 4.2 fixtures (`fixtures/scenarios/mpf-*.json`).
//!
//! Module map:
//! - `json`: the `--json` contract (exactly `destination`, `path`, `cost`, `people`), the path
//!   from the robot to the destination, one entry per person to approach.
//! - `text_and_svg`: the human-readable report and the `--svg` heat map.
//! - `errors`: a scenario without an approach task and a missing file: exit 1, nothing on stdout,
//!   the message names the file and the field.
//! - `knowledge`: `--knowledge fixtures/knowledge/image-peak-2m.json` replaces the image
//!   characteristic by the file's expression (peak 2 m in front), and the serving-drinks
//!   destination moves out to it.

use std::path::Path;
use std::process::Command;

use serde_json::Value;

/// The Table 4.2 fixtures.
const FIXTURES: [&str; 6] = ["mpf-1.1", "mpf-1.2", "mpf-2.1", "mpf-2.2", "mpf-3.1", "mpf-3.2"];

struct Run {
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

fn workspace_root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("the runtime crate lives in the workspace")
}

fn astron(args: &[&str]) -> Run {
    let output = Command::new(env!("CARGO_BIN_EXE_astron"))
        .args(args)
        .current_dir(workspace_root())
        .output()
        .expect("the astron binary runs");
    Run {
        code: output.status.code(),
        stdout: String::from_utf8(output.stdout).unwrap(),
        stderr: String::from_utf8(output.stderr).unwrap(),
    }
}

fn scenario(name: &str) -> String {
    format!("fixtures/scenarios/{name}.json")
}

fn point(value: &Value) -> [f64; 2] {
    let pair = value.as_array().expect("a point is an array");
    assert_eq!(pair.len(), 2);
    [pair[0].as_f64().unwrap(), pair[1].as_f64().unwrap()]
}

mod json {
    use super::*;

    #[test]
    fn json_report_has_exactly_the_design_fields() {
        for name in FIXTURES {
            let run = astron(&["approach", &scenario(name), "--json"]);
            assert_eq!(run.code, Some(0), "{name}: {}", run.stderr);
            let report: Value = serde_json::from_str(&run.stdout).unwrap();
            let mut keys: Vec<&str> = report.as_object().unwrap().keys().map(String::as_str).collect();
            keys.sort_unstable();
            assert_eq!(keys, ["cost", "destination", "path", "people"], "{name}");
            let path = report["path"].as_array().unwrap();
            assert!(path.len() >= 2, "{name}");
            assert_eq!(
                point(&path[0]),
                [1.0, 4.3],
                "{name}: the path starts at the robot"
            );
            assert_eq!(
                point(path.last().unwrap()),
                point(&report["destination"]),
                "{name}"
            );
            let length: f64 = path
                .windows(2)
                .map(|w| {
                    let (a, b) = (point(&w[0]), point(&w[1]));
                    (b[0] - a[0]).hypot(b[1] - a[1])
                })
                .sum();
            assert!(report["cost"].as_f64().unwrap() >= length - 1e-3, "{name}");
        }
    }

    #[test]
    fn json_lists_every_person_with_an_expected_reliability() {
        for (name, count) in [("mpf-1.1", 1), ("mpf-2.2", 2), ("mpf-3.1", 3)] {
            let run = astron(&["approach", &scenario(name), "--json"]);
            let report: Value = serde_json::from_str(&run.stdout).unwrap();
            let people = report["people"].as_array().unwrap();
            assert_eq!(people.len(), count, "{name}");
            for (i, person) in people.iter().enumerate() {
                assert_eq!(person["id"], format!("person{}", i + 1));
                let reliability = person["expected_reliability"].as_f64().unwrap();
                assert!((0.0..=1.0).contains(&reliability), "{name}: {reliability}");
            }
        }
    }

    #[test]
    fn serving_drinks_expects_more_than_taking_orders() {
        let reliability = |name: &str| {
            let run = astron(&["approach", &scenario(name), "--json"]);
            let report: Value = serde_json::from_str(&run.stdout).unwrap();
            report["people"][0]["expected_reliability"].as_f64().unwrap()
        };
        // Seen from 1.1 m in front (w_S 0.1) against heard from half a metre (w_S 0.9).
        assert!(reliability("mpf-1.2") > 0.8);
        assert!(reliability("mpf-1.1") < reliability("mpf-1.2"));
    }
}

mod text_and_svg {
    use super::*;

    #[test]
    fn text_report_names_destination_and_people() {
        let run = astron(&["approach", &scenario("mpf-3.2")]);
        assert_eq!(run.code, Some(0), "{}", run.stderr);
        assert!(run
            .stdout
            .contains("scenario mpf-3.2: approach, voice importance 0.1"));
        assert!(run.stdout.contains("destination ("));
        for id in ["person1", "person2", "person3"] {
            assert!(
                run.stdout.contains(&format!("  {id}: expected reliability")),
                "{}",
                run.stdout
            );
        }
    }

    #[test]
    fn svg_draws_the_field_people_destination_and_path() {
        let folder = std::env::temp_dir().join(format!("astron-approach-svg-{}", std::process::id()));
        let out = folder.join("field.svg");
        let run = astron(&["approach", &scenario("mpf-2.1"), "--svg", out.to_str().unwrap()]);
        assert_eq!(run.code, Some(0), "{}", run.stderr);
        let svg = std::fs::read_to_string(&out).unwrap();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        assert!(
            svg.matches("<rect").count() > 100,
            "the heat map is drawn cell by cell"
        );
        assert!(svg.contains("<polyline"), "the path");
        assert!(svg.contains(">person1<") && svg.contains(">person2<"));
        assert!(svg.contains("destination ("));
        std::fs::remove_dir_all(folder).unwrap();
    }
}

mod errors {
    use super::*;

    #[test]
    fn scenario_without_approach_task_names_the_field() {
        let run = astron(&["approach", &scenario("astron-exp2"), "--json"]);
        assert_eq!(run.code, Some(1));
        assert!(run.stdout.is_empty());
        assert!(
            run.stderr.contains(
                "fixtures/scenarios/astron-exp2.json: task.approach: the scenario has no people to approach"
            ),
            "{}",
            run.stderr
        );
    }

    #[test]
    fn missing_file_fails_with_its_name() {
        let run = astron(&["approach", "fixtures/scenarios/does-not-exist.json"]);
        assert_eq!(run.code, Some(1));
        assert!(run.stdout.is_empty());
        assert!(
            run.stderr.contains("fixtures/scenarios/does-not-exist.json"),
            "{}",
            run.stderr
        );
    }

    #[test]
    fn help_describes_the_command() {
        let run = astron(&["approach", "--help"]);
        assert_eq!(run.code, Some(0));
        assert!(run.stdout.contains("--json") && run.stdout.contains("--svg"));
    }
}

mod knowledge {
    use super::*;

    fn distance_to_person(args: &[&str]) -> f64 {
        let run = astron(args);
        assert_eq!(run.code, Some(0), "{}", run.stderr);
        let report: Value = serde_json::from_str(&run.stdout).unwrap();
        let [x, y] = point(&report["destination"]);
        // person1 of mpf-1.2 sits at (3.0, 1.95).
        (x - 3.0).hypot(y - 1.95)
    }

    #[test]
    fn image_characteristic_from_knowledge_file_moves_the_destination() {
        let built_in = distance_to_person(&["approach", &scenario("mpf-1.2"), "--json"]);
        let replaced = distance_to_person(&[
            "approach",
            &scenario("mpf-1.2"),
            "--json",
            "--knowledge",
            "fixtures/knowledge/image-peak-2m.json",
        ]);
        assert!(built_in < 1.45, "built-in r^I peaks at 1.1 m: {built_in:.2}");
        assert!(
            (replaced - 2.0).abs() < 0.2,
            "the file's r^I peaks at 2 m: {replaced:.2}"
        );
    }
}
