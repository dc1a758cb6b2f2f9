//! Integration tests of the `astron` command line (DESIGN.md §5), run as a child process from the
//! workspace root so that messages name the fixture paths as given.
//!
//! Module map:
//! - `plan_json`: the `plan --json` contract on every bundled fixture, and the comparison methods.
//! - `plan_text_and_svg`: the human-readable report, the `--svg` drawing and the `--dot` graph.
//! - `invalid_input`: every fixture under `fixtures/scenarios/invalid/`, a missing file, a FIFO, a
//!   device and a directory: exit 1, nothing on stdout, the message names the file, the position
//!   and the field.
//! - `unreachable`: `fixtures/scenarios/astron-unreachable.json`: exit 2 and `best: null`.
//! - `goal_tolerance`: `goal-beside-table.json` (the goal moved, `goal_reached_at`) and
//!   `goal-beyond-tolerance.json` (exit 2, the message says how far the free place is).
//! - `knowledge`: `--knowledge` with the documented file, a bad file, `wdag`, and a scenario that
//!   names its knowledge file relative to itself.
//! - `config_ranges`: every number of the runtime's and the base driver's TOML files and every
//!   numeric flag, fed values outside its documented range (proptest): exit 1 naming the field,
//!   never a panic.
//! - `help`: `--help` on the binary and on `plan`.
//! - `wdag`: `--method tamp/namo`, `--lazy`, `--max-states` and the work budget on the WDAG
//!   fixtures and a generated café of 200 free chairs.
//! - `approach`: `astron approach` on the Table 4.2 fixtures (its own module map).
//!
//! Exit codes (runtime/src/main.rs): 0 success, 1 bad input, 2 no strategy reaches the goal.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

/// Bundled scenarios whose goal some strategy reaches.
const REACHABLE_FIXTURES: [&str; 6] = [
    "astron-exp2",
    "astron-exp3-robot1",
    "astron-exp3-robot2",
    "astron-exp3-robot3",
    "astron-exp3-robot4",
    "goal-beside-table",
];

/// Report values are rounded to 1e-4; a sum of a few of them may be off by that much each.
const SUM_TOLERANCE: f64 = 1e-3;

/// What one run of the binary left behind.
#[derive(Debug)]
struct Run {
    /// Exit code; `None` when killed by a signal.
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

fn workspace_root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("the runtime crate lives in the workspace")
}

fn scenario_path(name: &str) -> String {
    format!("fixtures/scenarios/{name}.json")
}

/// Runs `astron ARGS` in the workspace root.
fn astron(args: &[&str]) -> Run {
    let output = Command::new(env!("CARGO_BIN_EXE_astron"))
        .args(args)
        .current_dir(workspace_root())
        .output()
        .expect("the astron binary runs");
    Run {
        code: output.status.code(),
        stdout: String::from_utf8(output.stdout).expect("stdout is UTF-8"),
        stderr: String::from_utf8(output.stderr).expect("stderr is UTF-8"),
    }
}

/// The single JSON value on stdout; fails when there is none, more than one, or trailing text.
fn single_json_object(run: &Run) -> Value {
    let values: Vec<Value> = serde_json::Deserializer::from_str(&run.stdout)
        .into_iter::<Value>()
        .collect::<Result<_, _>>()
        .unwrap_or_else(|error| panic!("stdout is not JSON ({error}):\n{}", run.stdout));
    assert_eq!(
        values.len(),
        1,
        "expected one JSON value on stdout:\n{}",
        run.stdout
    );
    let value = values.into_iter().next().unwrap();
    assert!(value.is_object(), "the report is not an object: {value}");
    value
}

/// `astron plan SCENARIO --json EXTRA…`, expecting `code`.
fn plan_json(scenario: &str, extra: &[&str], code: i32) -> Value {
    let mut args = vec!["plan", scenario, "--json"];
    args.extend_from_slice(extra);
    let run = astron(&args);
    assert_eq!(run.code, Some(code), "astron {args:?}\nstderr: {}", run.stderr);
    single_json_object(&run)
}

fn scenario_json(name: &str) -> Value {
    let text = std::fs::read_to_string(workspace_root().join(scenario_path(name))).unwrap();
    serde_json::from_str(&text).unwrap()
}

fn field<'a>(object: &'a Value, name: &str) -> &'a Value {
    object
        .get(name)
        .unwrap_or_else(|| panic!("field `{name}` missing in {object}"))
}

fn number(object: &Value, name: &str) -> f64 {
    field(object, name)
        .as_f64()
        .unwrap_or_else(|| panic!("field `{name}` is not a number in {object}"))
}

fn string<'a>(object: &'a Value, name: &str) -> &'a str {
    field(object, name)
        .as_str()
        .unwrap_or_else(|| panic!("field `{name}` is not a string in {object}"))
}

fn array<'a>(object: &'a Value, name: &str) -> &'a [Value] {
    field(object, name)
        .as_array()
        .unwrap_or_else(|| panic!("field `{name}` is not an array in {object}"))
}

/// A `[x, y]` field.
fn point(object: &Value, name: &str) -> [f64; 2] {
    let items = array(object, name);
    assert_eq!(items.len(), 2, "`{name}` is not [x, y] in {object}");
    let coordinate = |value: &Value| {
        value
            .as_f64()
            .unwrap_or_else(|| panic!("`{name}` holds a non-number in {object}"))
    };
    [coordinate(&items[0]), coordinate(&items[1])]
}

fn assert_near(actual: [f64; 2], expected: [f64; 2], what: &str) {
    let distance = (actual[0] - expected[0]).hypot(actual[1] - expected[1]);
    assert!(distance < SUM_TOLERANCE, "{what}: {actual:?} is not {expected:?}");
}

/// The object ids of a scenario file.
fn object_ids(scenario: &Value) -> Vec<String> {
    array(scenario, "objects")
        .iter()
        .map(|object| string(object, "id").to_owned())
        .collect()
}

/// Checks a `plan --json` report against DESIGN.md §5 and the scenario it came from, and that the
/// best plan is the cheapest strategy's, drives from the robot's start to the goal, and adds up.
fn assert_report_follows_contract(report: &Value, scenario: &Value) {
    assert_eq!(string(report, "scenario"), string(scenario, "name"));
    string(report, "method");
    for name in ["layers", "nodes", "edges"] {
        assert!(
            field(report, name).is_u64(),
            "`{name}` is not an integer in {report}"
        );
    }
    for name in ["build_ms", "plan_ms"] {
        assert!(number(report, name) >= 0.0, "`{name}` is negative in {report}");
    }

    let ids = object_ids(scenario);
    let strategies = array(report, "strategies");
    assert!(!strategies.is_empty(), "no strategies in {report}");
    for strategy in strategies {
        for change in array(strategy, "changes") {
            let change = change
                .as_str()
                .unwrap_or_else(|| panic!("a change is not a string: {change}"));
            let (id, effect) = change
                .split_once(' ')
                .unwrap_or_else(|| panic!("change `{change}` is not `<id> <effect>`"));
            assert!(
                ids.iter().any(|known| known == id),
                "change `{change}` names no object"
            );
            assert_eq!(effect, "removed", "change `{change}`");
        }
        let reachable = field(strategy, "reachable")
            .as_bool()
            .unwrap_or_else(|| panic!("`reachable` is not a bool in {strategy}"));
        let cost = field(strategy, "cost");
        if reachable {
            assert!(
                cost.as_f64().is_some_and(|c| c >= 0.0),
                "reachable without a cost: {strategy}"
            );
        } else {
            assert!(cost.is_null(), "unreachable with a cost: {strategy}");
        }
    }

    let cheapest = strategies
        .iter()
        .filter_map(|strategy| field(strategy, "cost").as_f64())
        .fold(f64::INFINITY, f64::min);
    let best = field(report, "best");
    assert!(
        best.is_object(),
        "a reachable scenario has no best plan: {report}"
    );
    let best_cost = number(best, "cost");
    assert!(
        (best_cost - cheapest).abs() < 1e-9,
        "best cost {best_cost} is not the cheapest strategy's {cheapest}"
    );
    assert!(
        field(best, "executable").is_boolean(),
        "`executable` is not a bool in {best}"
    );

    let robot_pose = array(field(scenario, "robot"), "pose");
    let mut position = [robot_pose[0].as_f64().unwrap(), robot_pose[1].as_f64().unwrap()];
    let mut total = 0.0;
    let actions = array(best, "actions");
    assert!(!actions.is_empty(), "the best plan has no actions: {best}");
    for (i, action) in actions.iter().enumerate() {
        let cost = number(action, "cost");
        assert!(cost >= 0.0, "negative cost in {action}");
        total += cost;
        if string(action, "label") == "movement" {
            assert_near(point(action, "from"), position, &format!("actions[{i}].from"));
            position = point(action, "to");
        } else {
            for name in ["target", "affected"] {
                let id = string(action, name);
                assert!(
                    ids.iter().any(|known| known == id),
                    "actions[{i}].{name} `{id}` names no object"
                );
            }
            assert_near(point(action, "at"), position, &format!("actions[{i}].at"));
        }
    }
    assert!(
        (total - best_cost).abs() < SUM_TOLERANCE,
        "action costs add up to {total}, not {best_cost}"
    );
    let goal = point(field(scenario, "task"), "goal");
    match best.get("goal_reached_at") {
        // Optional field: the robot does not fit at the goal and stops within the tolerance.
        Some(moved) => {
            let at = point(moved, "at");
            assert_near(position, at, "the plan's end");
            let distance = number(moved, "distance");
            let tolerance = field(scenario, "task")
                .get("goal_tolerance")
                .map_or(0.3, |t| t.as_f64().unwrap());
            assert!(distance > 0.0 && distance <= tolerance, "{moved}");
            let measured = ((at[0] - goal[0]).powi(2) + (at[1] - goal[1]).powi(2)).sqrt();
            assert!((measured - distance).abs() < 1e-3, "{moved}");
        }
        None => assert_near(position, goal, "the plan's end"),
    }
}

/// The report without its timings, which differ from run to run.
fn without_timings(mut report: Value) -> Value {
    let object = report.as_object_mut().unwrap();
    object.remove("build_ms");
    object.remove("plan_ms");
    report
}

/// A fresh, empty folder under the system's temporary folder, removed on drop.
struct TempFolder(PathBuf);

impl TempFolder {
    fn new(name: &str) -> Self {
        let path = std::env::temp_dir().join(format!("astron-cli-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&path);
        std::fs::create_dir_all(&path).unwrap();
        Self(path)
    }
}

impl Drop for TempFolder {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Checks that `text` is one SVG element with properly nested tags: every start tag is closed by
/// an end tag of the same name or closes itself.
fn assert_well_formed_svg(text: &str) {
    assert!(
        text.starts_with("<svg"),
        "does not start with <svg: {:?}",
        &text[..text.len().min(80)]
    );
    assert!(text.trim_end().ends_with("</svg>"), "does not end with </svg>");
    let mut open: Vec<&str> = Vec::new();
    let mut rest = text;
    while let Some(start) = rest.find('<') {
        let end = rest[start..].find('>').expect("a tag is not closed") + start;
        let tag = &rest[start + 1..end];
        rest = &rest[end + 1..];
        if tag.starts_with('?') || tag.starts_with('!') {
            continue;
        }
        let name_of = |tag: &str| -> String {
            tag.split(|c: char| c.is_whitespace() || c == '/')
                .next()
                .unwrap_or("")
                .to_owned()
        };
        if let Some(closing) = tag.strip_prefix('/') {
            let name = name_of(closing);
            assert_eq!(
                open.pop().map(name_of),
                Some(name.clone()),
                "unbalanced </{name}>"
            );
        } else if !tag.ends_with('/') {
            open.push(tag);
        }
        if open.is_empty() {
            assert!(
                rest.trim().is_empty(),
                "text after the root element: {:?}",
                rest.trim()
            );
        }
    }
    assert!(open.is_empty(), "unclosed elements: {open:?}");
}

mod plan_json {
    use super::*;

    #[test]
    fn every_fixture_prints_contract_report_works() {
        for name in REACHABLE_FIXTURES {
            let report = plan_json(&scenario_path(name), &[], 0);
            assert_eq!(string(&report, "method"), "action-graph", "{name}");
            assert_report_follows_contract(&report, &scenario_json(name));
        }
    }

    #[test]
    fn comparison_methods_print_contract_report_works() {
        for name in REACHABLE_FIXTURES {
            for method in ["prior-only", "posterior-only"] {
                let report = plan_json(&scenario_path(name), &["--method", method], 0);
                assert_eq!(string(&report, "method"), method, "{name}");
                assert_report_follows_contract(&report, &scenario_json(name));
            }
        }
    }

    #[test]
    fn prior_only_plan_is_executable_works() {
        let report = plan_json(&scenario_path("astron-exp2"), &["--method", "prior-only"], 0);
        assert_eq!(string(&report, "method"), "prior-only");
        assert_eq!(field(field(&report, "best"), "executable"), &Value::Bool(true));
    }

    #[test]
    fn posterior_only_plan_is_not_executable_works() {
        let report = plan_json(&scenario_path("astron-exp2"), &["--method", "posterior-only"], 0);
        assert_eq!(string(&report, "method"), "posterior-only");
        let best = field(&report, "best");
        assert_eq!(field(best, "executable"), &Value::Bool(false));
        // Optional field: why the replay failed.
        if let Some(failure) = best.get("failure") {
            assert!(failure.as_str().is_some_and(|f| !f.is_empty()), "{best}");
        }
    }

    #[test]
    fn action_graph_is_the_default_method_works() {
        let default = plan_json(&scenario_path("astron-exp2"), &[], 0);
        let explicit = plan_json(&scenario_path("astron-exp2"), &["--method", "action-graph"], 0);
        assert_eq!(without_timings(default), without_timings(explicit));
    }

    #[test]
    fn exp2_best_plan_asks_person_to_remove_chair_works() {
        let report = plan_json(&scenario_path("astron-exp2"), &[], 0);
        let best = field(&report, "best");
        assert_eq!(field(best, "executable"), &Value::Bool(true));
        let speech: Vec<&Value> = array(best, "actions")
            .iter()
            .filter(|action| string(action, "label") != "movement")
            .collect();
        assert_eq!(speech.len(), 1, "{best}");
        assert_eq!(string(speech[0], "label"), "speech2");
        assert_eq!(string(speech[0], "affected"), "chair1");
    }

    #[test]
    fn report_is_deterministic_apart_from_timings_works() {
        let first = plan_json(&scenario_path("astron-exp3-robot3"), &[], 0);
        let second = plan_json(&scenario_path("astron-exp3-robot3"), &[], 0);
        assert_eq!(without_timings(first), without_timings(second));
    }
}

mod plan_text_and_svg {
    use super::*;

    #[test]
    fn text_report_lists_strategies_and_best_actions_works() {
        for name in REACHABLE_FIXTURES {
            let report = plan_json(&scenario_path(name), &[], 0);
            let run = astron(&["plan", &scenario_path(name)]);
            assert_eq!(run.code, Some(0), "{name}: {}", run.stderr);
            assert!(run.stderr.is_empty(), "{name}: {}", run.stderr);
            let text = &run.stdout;
            assert!(text.contains("strategies"), "{name}:\n{text}");
            assert!(text.contains("best plan"), "{name}:\n{text}");
            for strategy in array(&report, "strategies") {
                let changes: Vec<&str> = array(strategy, "changes")
                    .iter()
                    .map(|c| c.as_str().unwrap())
                    .collect();
                let shown = if changes.is_empty() {
                    "movement only".to_owned()
                } else {
                    changes.join(", ")
                };
                assert!(
                    text.contains(&shown),
                    "{name}: strategy `{shown}` missing:\n{text}"
                );
            }
            for action in array(field(&report, "best"), "actions") {
                let label = string(action, "label");
                assert!(text.contains(label), "{name}: action `{label}` missing:\n{text}");
            }
        }
    }

    #[test]
    fn svg_option_writes_well_formed_svg_works() {
        let folder = TempFolder::new("svg");
        // A folder that does not exist yet: the CLI creates it.
        let out = folder.0.join("drawings/astron-exp2.svg");
        let run = astron(&[
            "plan",
            &scenario_path("astron-exp2"),
            "--svg",
            out.to_str().unwrap(),
        ]);
        assert_eq!(run.code, Some(0), "{}", run.stderr);
        assert!(
            run.stdout.contains("strategies"),
            "the text report is still printed"
        );
        let svg = std::fs::read_to_string(&out).unwrap();
        assert_well_formed_svg(&svg);
        assert!(svg.contains("<polyline"), "no polyline in the drawing");
    }

    #[test]
    fn svg_of_an_occupancy_grid_scenario_draws_its_cells_works() {
        let folder = TempFolder::new("svg-grid");
        let out = folder.0.join("tb3.svg");
        let run = astron(&[
            "plan",
            &scenario_path("grid-tb3-sandbox"),
            "--svg",
            out.to_str().unwrap(),
        ]);
        assert_eq!(run.code, Some(0), "{}", run.stderr);
        let svg = std::fs::read_to_string(&out).unwrap();
        assert_well_formed_svg(&svg);
        for class in ["map-occupied", "map-unknown"] {
            let start = svg
                .find(&format!(r#"<g class="{class}""#))
                .unwrap_or_else(|| panic!("no {class} group"));
            let group = &svg[start..start + svg[start..].find("</g>").unwrap()];
            assert!(group.matches("<rect").count() > 100, "{class}: too few cell runs");
        }
        let rectangle = folder.0.join("exp2.svg");
        let run = astron(&[
            "plan",
            &scenario_path("astron-exp2"),
            "--svg",
            rectangle.to_str().unwrap(),
        ]);
        assert_eq!(run.code, Some(0), "{}", run.stderr);
        assert!(
            !std::fs::read_to_string(&rectangle)
                .unwrap()
                .contains("map-occupied"),
            "a rectangle map has no grid"
        );
    }

    #[test]
    fn svg_option_with_json_keeps_stdout_one_object_works() {
        let folder = TempFolder::new("svg-json");
        let out = folder.0.join("plan.svg");
        let run = astron(&[
            "plan",
            &scenario_path("astron-exp3-robot3"),
            "--json",
            "--svg",
            out.to_str().unwrap(),
        ]);
        assert_eq!(run.code, Some(0), "{}", run.stderr);
        single_json_object(&run);
        assert_well_formed_svg(&std::fs::read_to_string(&out).unwrap());
    }

    /// `--dot`: the whole action graph as Graphviz, one cluster per layer, every node and edge
    /// of the JSON report's counts once.
    #[test]
    fn dot_option_writes_every_layer_node_and_edge_works() {
        let folder = TempFolder::new("dot");
        let out = folder.0.join("graphs/astron-exp2.dot");
        let run = astron(&[
            "plan",
            &scenario_path("astron-exp2"),
            "--json",
            "--dot",
            out.to_str().unwrap(),
        ]);
        assert_eq!(run.code, Some(0), "{}", run.stderr);
        let report = single_json_object(&run);
        let dot = std::fs::read_to_string(&out).unwrap();
        assert!(dot.starts_with("digraph {") && dot.trim_end().ends_with('}'));
        let count = |key: &str| field(&report, key).as_u64().unwrap() as usize;
        let clusters = dot.matches("subgraph cluster_").count();
        let edges = dot.lines().filter(|line| line.contains(" -> ")).count();
        let nodes = dot
            .lines()
            .filter(|line| line.contains("[ label = ") && !line.contains(" -> "))
            .count();
        assert_eq!(clusters, count("layers"));
        assert_eq!(nodes, count("nodes"));
        assert_eq!(edges, count("edges"));
        // The speech2 detour of the café is an action edge between two layers.
        assert!(dot.contains("speech2 person2"), "{dot}");
    }

    #[test]
    fn svg_checker_rejects_unbalanced_tags_fails() {
        let result = std::panic::catch_unwind(|| assert_well_formed_svg("<svg><g></svg>"));
        assert!(result.is_err());
        let result = std::panic::catch_unwind(|| assert_well_formed_svg("<svg></svg><svg></svg>"));
        assert!(result.is_err());
        assert_well_formed_svg("<svg a=\"1\"><g><polyline points=\"0,0 1,1\"/></g><text>x</text></svg>\n");
    }
}

mod invalid_input {
    use super::*;

    /// One malformed scenario: the fixture, and what its message must say.
    struct InvalidCase {
        file: &'static str,
        line: usize,
        column: usize,
        /// The field path; `None` for errors about the document as a whole.
        field: Option<&'static str>,
        /// A fragment of the reason.
        reason: &'static str,
    }

    const CASES: [InvalidCase; 15] = [
        InvalidCase {
            file: "unknown-field",
            // The closing quote of the unknown key.
            line: 6,
            column: 48,
            field: Some("objects[1].colour"),
            reason: "unknown field `colour`",
        },
        InvalidCase {
            file: "malformed",
            // The key after the missing comma.
            line: 9,
            column: 3,
            field: None,
            reason: "malformed JSON",
        },
        InvalidCase {
            file: "missing-field",
            // The closing brace of the object that lacks the field.
            line: 9,
            column: 1,
            field: None,
            reason: "missing field `robot`",
        },
        InvalidCase {
            file: "goal-inside-obstacle",
            line: 9,
            column: 21,
            field: Some("task.goal"),
            reason: "lies inside table1",
        },
        InvalidCase {
            file: "goal-tolerance-too-large",
            line: 8,
            column: 51,
            field: Some("task.goal_tolerance"),
            reason: "25 lies outside [0, 2]",
        },
        InvalidCase {
            file: "goal-outside-map",
            line: 9,
            column: 21,
            field: Some("task.goal"),
            reason: "lies outside the map",
        },
        InvalidCase {
            file: "unknown-subsystem",
            line: 8,
            column: 77,
            field: Some("robot.subsystems[1]"),
            reason: "unknown subsystem `jetpack`",
        },
        InvalidCase {
            file: "duplicate-id",
            line: 6,
            column: 13,
            field: Some("objects[1].id"),
            reason: "`table1` is already used by objects[0]",
        },
        InvalidCase {
            file: "unknown-reference",
            line: 8,
            column: 125,
            field: Some("robot.holding"),
            reason: "no object has id `bottle9`",
        },
        InvalidCase {
            file: "unknown-goal-name",
            line: 9,
            column: 45,
            field: Some("task.goal_scene[0][2]"),
            reason: "`sofa` names no object id, label, robot or subsystem",
        },
        InvalidCase {
            file: "map-missing-image",
            // The map's `occupancy` path; the reason names the map file (and its line).
            line: 3,
            column: 25,
            field: Some("map.occupancy"),
            reason: "nowhere.pgm: cannot read the file",
        },
        InvalidCase {
            file: "map-truncated-image",
            // The map's `occupancy` path; the reason names the map file (and its line).
            line: 3,
            column: 25,
            field: Some("map.occupancy"),
            reason: "truncated.pgm: truncated image: 1600 pixel bytes expected, 100 found",
        },
        InvalidCase {
            file: "map-image-too-large",
            // The map's `occupancy` path; the reason names the map file (and its line).
            line: 3,
            column: 25,
            field: Some("map.occupancy"),
            reason: "too-large.pgm: image of 9000 × 9000 pixels is larger than the limit",
        },
        InvalidCase {
            file: "map-negative-resolution",
            // The map's `occupancy` path; the reason names the map file (and its line).
            line: 3,
            column: 25,
            field: Some("map.occupancy"),
            reason: "negative-resolution.yaml:2: `resolution`: -0.05 must be positive",
        },
        InvalidCase {
            file: "map-bad-thresholds",
            // The map's `occupancy` path; the reason names the map file (and its line).
            line: 3,
            column: 25,
            field: Some("map.occupancy"),
            reason: "bad-thresholds.yaml:5: thresholds must satisfy 0 ≤ free_thresh < occupied_thresh ≤ 1",
        },
    ];

    #[test]
    fn every_invalid_fixture_is_covered_works() {
        let folder = workspace_root().join("fixtures/scenarios/invalid");
        let mut files: Vec<String> = std::fs::read_dir(folder)
            .unwrap()
            .map(|entry| entry.unwrap().file_name().into_string().unwrap())
            .collect();
        files.sort();
        let mut covered: Vec<String> = CASES.iter().map(|case| format!("{}.json", case.file)).collect();
        covered.sort();
        assert_eq!(files, covered);
    }

    #[test]
    fn malformed_scenario_names_file_position_and_field_fails() {
        for case in &CASES {
            let path = scenario_path(&format!("invalid/{}", case.file));
            for json in [false, true] {
                let mut args = vec!["plan", path.as_str()];
                if json {
                    args.push("--json");
                }
                let run = astron(&args);
                assert_eq!(run.code, Some(1), "{path}: {run:?}");
                assert!(
                    run.stdout.is_empty(),
                    "{path}: stdout is not empty:\n{}",
                    run.stdout
                );
                let message = run.stderr.trim_end();
                let mut expected = format!("astron: {path}:{}:{}:", case.line, case.column);
                if let Some(field) = case.field {
                    expected = format!("{expected} {field}:");
                }
                assert!(
                    message.starts_with(&expected),
                    "{path}: `{message}` does not start `{expected}`"
                );
                assert!(
                    message.contains(case.reason),
                    "{path}: `{message}` lacks `{}`",
                    case.reason
                );
                assert_eq!(
                    message.lines().count(),
                    1,
                    "{path}: one line expected:\n{message}"
                );
            }
        }
    }

    #[test]
    fn goal_outside_map_message_is_exact_fails() {
        let path = scenario_path("invalid/goal-outside-map");
        let run = astron(&["plan", &path]);
        assert_eq!(run.code, Some(1));
        assert_eq!(
            run.stderr,
            format!("astron: {path}:9:21: task.goal: goal (5.00, 1.50) lies outside the map\n")
        );
    }

    #[test]
    fn missing_scenario_file_names_file_fails() {
        let path = "fixtures/scenarios/does-not-exist.json";
        let run = astron(&["plan", path, "--json"]);
        assert_eq!(run.code, Some(1), "{run:?}");
        assert!(run.stdout.is_empty(), "{}", run.stdout);
        assert!(
            run.stderr
                .starts_with(&format!("astron: {path}: cannot read the file")),
            "{}",
            run.stderr
        );
    }

    /// `astron ARGS`, killed (and the test failed) when it has not ended after a generous
    /// `limit`: for inputs that would block a careless reader forever.
    fn astron_ending_within(args: &[&str], limit: std::time::Duration) -> Run {
        let mut child = Command::new(env!("CARGO_BIN_EXE_astron"))
            .args(args)
            .current_dir(workspace_root())
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .expect("the astron binary runs");
        let started = std::time::Instant::now();
        while child.try_wait().unwrap().is_none() {
            if started.elapsed() > limit {
                child.kill().unwrap();
                child.wait().unwrap();
                panic!("astron {args:?} did not end within {limit:?}");
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        let output = child.wait_with_output().unwrap();
        Run {
            code: output.status.code(),
            stdout: String::from_utf8(output.stdout).unwrap(),
            stderr: String::from_utf8(output.stderr).unwrap(),
        }
    }

    #[test]
    fn fifo_device_and_directory_scenarios_are_refused_fails() {
        let folder = TempFolder::new("fifo");
        let fifo = folder.0.join("scenario.json");
        assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
        let fifo = fifo.to_str().unwrap().to_owned();
        let knowledge_fifo = format!("{}/knowledge.json", folder.0.display());
        assert!(Command::new("mkfifo")
            .arg(&knowledge_fifo)
            .status()
            .unwrap()
            .success());
        let cases = [
            (vec!["plan", fifo.as_str()], format!("astron: {fifo}: cannot read the file: it is a FIFO (named pipe), not a regular file")),
            (vec!["plan", "/dev/zero", "--json"], "astron: /dev/zero: cannot read the file: it is a character device, not a regular file".to_owned()),
            (vec!["plan", "fixtures/scenarios"], "astron: fixtures/scenarios: cannot read the file: it is a directory, not a regular file".to_owned()),
            (
                vec!["plan", "fixtures/scenarios/astron-exp2.json", "--knowledge", knowledge_fifo.as_str()],
                format!("astron: {knowledge_fifo}: cannot read the file: it is a FIFO (named pipe), not a regular file"),
            ),
        ];
        for (args, expected) in cases {
            let run = astron_ending_within(&args, std::time::Duration::from_secs(60));
            assert_eq!(run.code, Some(1), "{args:?}: {run:?}");
            assert!(run.stdout.is_empty(), "{args:?}: {}", run.stdout);
            assert_eq!(run.stderr.trim_end(), expected, "{args:?}");
        }
    }

    #[test]
    fn unknown_method_is_rejected_fails() {
        let run = astron(&["plan", &scenario_path("astron-exp2"), "--method", "teleport"]);
        assert_eq!(
            run.code,
            Some(1),
            "usage errors are bad input, not \"unreachable\""
        );
        assert!(run.stdout.is_empty(), "{}", run.stdout);
        assert!(run.stderr.contains("teleport"), "{}", run.stderr);
        assert!(
            run.stderr.contains("prior-only"),
            "the message lists the methods: {}",
            run.stderr
        );
    }
}

mod unreachable {
    use super::*;

    const UNREACHABLE: &str = "fixtures/scenarios/astron-unreachable.json";

    fn assert_nothing_reaches_goal(report: &Value) {
        assert!(field(report, "best").is_null(), "{report}");
        let strategies = array(report, "strategies");
        assert!(!strategies.is_empty(), "{report}");
        for strategy in strategies {
            assert_eq!(field(strategy, "reachable"), &Value::Bool(false), "{strategy}");
            assert!(field(strategy, "cost").is_null(), "{strategy}");
            assert!(field(strategy, "changes").is_array(), "{strategy}");
        }
    }

    #[test]
    fn split_room_has_no_best_plan_exits_2_works() {
        let report = plan_json(UNREACHABLE, &[], 2);
        assert_eq!(string(&report, "scenario"), "astron-unreachable");
        assert_nothing_reaches_goal(&report);
    }

    #[test]
    fn split_room_is_unreachable_by_every_method_works() {
        for method in ["action-graph", "prior-only", "posterior-only"] {
            let report = plan_json(UNREACHABLE, &["--method", method], 2);
            assert_eq!(string(&report, "method"), method);
            assert_nothing_reaches_goal(&report);
        }
    }

    #[test]
    fn split_room_text_report_says_unreachable_works() {
        let run = astron(&["plan", UNREACHABLE]);
        assert_eq!(run.code, Some(2), "{}", run.stderr);
        assert!(run.stdout.contains("unreachable"), "{}", run.stdout);
        assert!(
            run.stdout.contains("no strategy reaches the goal"),
            "{}",
            run.stdout
        );
    }

    #[test]
    fn split_room_still_draws_svg_works() {
        let folder = TempFolder::new("unreachable-svg");
        let out = folder.0.join("unreachable.svg");
        let run = astron(&["plan", UNREACHABLE, "--svg", out.to_str().unwrap()]);
        assert_eq!(run.code, Some(2), "{}", run.stderr);
        assert_well_formed_svg(&std::fs::read_to_string(&out).unwrap());
    }
}

mod goal_tolerance {
    use super::*;

    #[test]
    fn goal_beside_table_is_reached_within_tolerance_works() {
        let report = plan_json(&scenario_path("goal-beside-table"), &[], 0);
        let best = field(&report, "best");
        assert_eq!(field(best, "executable"), &Value::Bool(true), "{best}");
        let moved = field(best, "goal_reached_at");
        // The table's side is at y = 2.4; the disc (0.22 m + 0.01 m margin) fits from y = 2.63.
        assert_near(point(moved, "at"), [3.0, 2.63], "goal_reached_at.at");
        assert!((number(moved, "distance") - 0.08).abs() < 1e-3, "{moved}");
        let text = astron(&["plan", &scenario_path("goal-beside-table")]);
        assert!(text.stdout.contains("0.08 m from it"), "{}", text.stdout);
    }

    #[test]
    fn goal_beyond_tolerance_says_how_far_the_free_place_is_works() {
        let scenario = scenario_path("goal-beyond-tolerance");
        let run = astron(&["plan", &scenario, "--json"]);
        assert_eq!(run.code, Some(2), "{}", run.stderr);
        assert!(field(&single_json_object(&run), "best").is_null());
        assert!(
            run.stderr
                .contains("is 0.18 m away, beyond the goal tolerance of 0.10 m"),
            "{}",
            run.stderr
        );
        assert!(
            run.stderr.contains("goal-beyond-tolerance.json"),
            "{}",
            run.stderr
        );
    }

    #[test]
    fn free_goal_has_no_goal_reached_at_works() {
        for name in REACHABLE_FIXTURES.iter().filter(|n| **n != "goal-beside-table") {
            let report = plan_json(&scenario_path(name), &[], 0);
            assert!(field(&report, "best").get("goal_reached_at").is_none(), "{name}");
        }
    }
}

mod knowledge {
    use super::*;

    const ASTRON_FILE: &str = "planner/knowledge/astron.json";
    const BAD_FILE: &str = "fixtures/knowledge/invalid/unknown-subsystem.json";

    #[test]
    fn documented_file_plans_like_builtin_works() {
        for name in REACHABLE_FIXTURES {
            let builtin = plan_json(&scenario_path(name), &[], 0);
            let named = plan_json(&scenario_path(name), &["--knowledge", "astron"], 0);
            let file = plan_json(&scenario_path(name), &["--knowledge", ASTRON_FILE], 0);
            assert_eq!(
                field(&file, "strategies"),
                field(&builtin, "strategies"),
                "{name}"
            );
            assert_eq!(without_timings(file), without_timings(builtin.clone()), "{name}");
            assert_eq!(without_timings(named), without_timings(builtin), "{name}");
        }
    }

    #[test]
    fn bad_knowledge_file_names_file_position_and_field_fails() {
        let run = astron(&[
            "plan",
            &scenario_path("astron-exp2"),
            "--json",
            "--knowledge",
            BAD_FILE,
        ]);
        assert_eq!(run.code, Some(1), "{run:?}");
        assert!(run.stdout.is_empty(), "{}", run.stdout);
        assert_eq!(
            run.stderr,
            format!("astron: {BAD_FILE}:17:33: actions[1].subsystems[1]: unknown subsystem `flipper`\n")
        );
    }

    #[test]
    fn missing_knowledge_file_names_file_fails() {
        let path = "fixtures/knowledge/does-not-exist.json";
        let run = astron(&["plan", &scenario_path("astron-exp2"), "--knowledge", path]);
        assert_eq!(run.code, Some(1), "{run:?}");
        assert!(run.stdout.is_empty(), "{}", run.stdout);
        assert!(run.stderr.contains(path), "{}", run.stderr);
        assert!(run.stderr.contains("cannot read the file"), "{}", run.stderr);
    }

    /// The most changes any strategy of a report makes.
    fn most_changes(report: &Value) -> usize {
        field(report, "strategies")
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s["changes"].as_array().unwrap().len())
            .max()
            .unwrap()
    }

    #[test]
    fn wdag_knowledge_on_astron_scene_asks_to_let_through_works() {
        let report = plan_json(&scenario_path("astron-exp2"), &["--knowledge", "wdag"], 0);
        // The robot has a speaker only: WDAG's speech may ask both standing people, in any
        // order, so one strategy asks both.
        assert_eq!(most_changes(&report), 2, "{report}");
        let best = field(&report, "best");
        let labels: Vec<&str> = best["actions"]
            .as_array()
            .unwrap()
            .iter()
            .map(|a| a["label"].as_str().unwrap())
            .collect();
        assert!(labels.contains(&"speech"), "{labels:?}");
        assert_eq!(best["executable"], Value::Bool(true));
    }

    /// Writes a copy of astron-exp2 into `folder` that names `knowledge` (relative to itself).
    fn scenario_naming_knowledge(folder: &Path, knowledge: &str) -> PathBuf {
        let mut scenario = scenario_json("astron-exp2");
        scenario
            .as_object_mut()
            .unwrap()
            .insert("knowledge".to_owned(), Value::String(knowledge.to_owned()));
        let path = folder.join("scenario.json");
        std::fs::write(&path, serde_json::to_string_pretty(&scenario).unwrap()).unwrap();
        path
    }

    #[test]
    fn scenario_knowledge_path_is_relative_to_scenario_works() {
        let folder = TempFolder::new("relative-knowledge");
        std::fs::create_dir_all(folder.0.join("knowledge")).unwrap();
        std::fs::copy(
            workspace_root().join(ASTRON_FILE),
            folder.0.join("knowledge/astron.json"),
        )
        .unwrap();
        let scenario = scenario_naming_knowledge(&folder.0, "knowledge/astron.json");
        let from_file = plan_json(scenario.to_str().unwrap(), &[], 0);
        let builtin = plan_json(&scenario_path("astron-exp2"), &[], 0);
        assert_eq!(field(&from_file, "strategies"), field(&builtin, "strategies"));
        assert_eq!(field(&from_file, "best"), field(&builtin, "best"));
    }

    #[test]
    fn command_line_knowledge_overrides_scenario_choice_works() {
        let folder = TempFolder::new("override-knowledge");
        let scenario = scenario_naming_knowledge(&folder.0, "wdag");
        let scenario_choice = plan_json(scenario.to_str().unwrap(), &[], 0);
        assert_eq!(
            most_changes(&scenario_choice),
            2,
            "the scenario's `wdag` is used without --knowledge"
        );
        let overridden = plan_json(scenario.to_str().unwrap(), &["--knowledge", "astron"], 0);
        assert_eq!(
            most_changes(&overridden),
            1,
            "--knowledge astron allows one change"
        );
    }

    #[test]
    fn scenario_naming_bad_knowledge_file_names_resolved_file_fails() {
        let folder = TempFolder::new("bad-relative-knowledge");
        std::fs::copy(workspace_root().join(BAD_FILE), folder.0.join("bad.json")).unwrap();
        let scenario = scenario_naming_knowledge(&folder.0, "bad.json");
        let run = astron(&["plan", scenario.to_str().unwrap()]);
        assert_eq!(run.code, Some(1), "{run:?}");
        let expected = format!(
            "{}:17:33: actions[1].subsystems[1]",
            folder.0.join("bad.json").display()
        );
        assert!(
            run.stderr.contains(&expected),
            "`{}` lacks `{expected}`",
            run.stderr
        );
    }
}

mod config_ranges {
    use super::*;
    use proptest::prelude::*;
    use runtime::config::{ranges, Range};

    /// Where a value goes: a TOML file of `astron run` or `astron base-driver`, or a flag.
    #[derive(Debug, Clone, Copy)]
    enum Place {
        /// `[section] key = value` in the runtime config.
        RuntimeFile(&'static str, &'static str),
        /// `key = value` in the base driver's config.
        BaseDriverFile(&'static str),
        /// `astron <subcommand…> --flag value`.
        Flag(&'static [&'static str], &'static str),
    }

    /// Every number with a range, where it is written, and its range.
    const FIELDS: &[(Place, Range)] = &[
        (Place::RuntimeFile("control", "rate_hz"), ranges::CONTROL_RATE_HZ),
        (
            Place::RuntimeFile("control", "planning_rate_hz"),
            ranges::PLANNING_RATE_HZ,
        ),
        (
            Place::RuntimeFile("timeouts", "pose"),
            ranges::PERCEPTION_TIMEOUT_S,
        ),
        (
            Place::RuntimeFile("timeouts", "scan"),
            ranges::PERCEPTION_TIMEOUT_S,
        ),
        (
            Place::RuntimeFile("timeouts", "odom"),
            ranges::PERCEPTION_TIMEOUT_S,
        ),
        (Place::RuntimeFile("timeouts", "hri"), ranges::HRI_TIMEOUT_S),
        (
            Place::RuntimeFile("replan", "object_moved"),
            ranges::OBJECT_MOVED_M,
        ),
        (Place::RuntimeFile("limits", "max_vx"), ranges::MAX_VX),
        (Place::RuntimeFile("limits", "max_wz"), ranges::MAX_WZ),
        (
            Place::RuntimeFile("task", "progress_timeout"),
            ranges::PROGRESS_TIMEOUT_S,
        ),
        (Place::RuntimeFile("task", "timeout"), ranges::TASK_TIMEOUT_S),
        (Place::BaseDriverFile("rate_hz"), ranges::BASE_RATE_HZ),
        (
            Place::BaseDriverFile("command_timeout"),
            ranges::COMMAND_TIMEOUT_S,
        ),
        (Place::BaseDriverFile("max_vx"), ranges::MAX_VX),
        (Place::BaseDriverFile("max_wz"), ranges::MAX_WZ),
        (Place::BaseDriverFile("max_ax"), ranges::MAX_AX),
        (Place::BaseDriverFile("max_aw"), ranges::MAX_AW),
        (Place::BaseDriverFile("initial_pose"), ranges::COORDINATE_M),
        (
            Place::Flag(&["base-driver", "--sim"], "--command-timeout"),
            ranges::COMMAND_TIMEOUT_S,
        ),
        (
            Place::Flag(&["base-driver", "--sim"], "--initial-pose"),
            ranges::COORDINATE_M,
        ),
        (Place::Flag(&["demo"], "--timeout"), ranges::DEMO_TIMEOUT_S),
        (Place::Flag(&["demo"], "--action-delay"), ranges::ACTION_DELAY_S),
        (Place::Flag(&["demo"], "--scan-hz"), ranges::SCAN_HZ),
        (Place::Flag(&["demo"], "--persons-hz"), ranges::PERSONS_HZ),
        (
            Place::Flag(&["sim-world", "fixtures/scenarios/astron-exp2.json"], "--scan-hz"),
            ranges::SCAN_HZ,
        ),
        (
            Place::Flag(&["record", "/nonexistent/run.mcap"], "--duration"),
            ranges::RECORD_DURATION_S,
        ),
        (
            Place::Flag(&["replay", "fixtures/recordings/cafe-demo.mcap"], "--speed"),
            ranges::REPLAY_SPEED,
        ),
    ];

    /// TOML's spelling of a float (`nan`, `inf`, and always a decimal point or an exponent).
    fn toml_float(value: f64) -> String {
        if value.is_nan() {
            "nan".to_string()
        } else if value.is_infinite() {
            if value > 0.0 { "inf" } else { "-inf" }.to_string()
        } else {
            format!("{value:e}")
        }
    }

    /// A value outside `range`: not finite, or below its minimum or above its maximum by a
    /// factor from just over one to 1e300 (or by an absolute step when the bound is zero).
    fn outside(range: Range) -> impl Strategy<Value = f64> {
        let beyond = |bound: f64, sign: f64, exponent: f64| {
            let step = 10f64.powf(exponent);
            bound + sign * (bound.abs() * step).max(step)
        };
        prop_oneof![
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(f64::NEG_INFINITY),
            (-6.0..300.0f64).prop_map(move |e| beyond(range.min, -1.0, e)),
            (-6.0..300.0f64).prop_map(move |e| beyond(range.max, 1.0, e)),
        ]
        .prop_filter("outside the range", move |v| !(range.min..=range.max).contains(v))
    }

    fn run_with(place: Place, value: f64, folder: &Path) -> (Run, &'static str) {
        match place {
            Place::RuntimeFile(section, key) => {
                // A low control rate needs a planning rate below it to be valid.
                let planning = if key == "rate_hz" {
                    "planning_rate_hz = 0.5\n"
                } else {
                    ""
                };
                let text = format!(
                    "scenario = \"missing.json\"\n[{section}]\n{planning}{key} = {}\n",
                    toml_float(value)
                );
                let path = folder.join("runtime.toml");
                std::fs::write(&path, text).unwrap();
                (astron(&["run", "--config", path.to_str().unwrap()]), key)
            }
            Place::BaseDriverFile(key) => {
                let value = if key == "initial_pose" {
                    format!("[{}, 0.0, 0.0]", toml_float(value))
                } else {
                    toml_float(value)
                };
                let path = folder.join("base-driver.toml");
                std::fs::write(&path, format!("{key} = {value}\n")).unwrap();
                (
                    astron(&["base-driver", "--sim", "--config", path.to_str().unwrap()]),
                    key,
                )
            }
            Place::Flag(command, flag) => {
                let value = if flag == "--initial-pose" {
                    format!("0,{value},0")
                } else {
                    format!("{value}")
                };
                // `--flag=value`, so that a negative value is not read as a flag.
                let argument = format!("{flag}={value}");
                let mut args = command.to_vec();
                args.push(&argument);
                (astron(&args), flag)
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

        #[test]
        fn every_out_of_range_number_exits_1_naming_its_field_fails(
            (index, value) in (0..FIELDS.len()).prop_flat_map(|i| (Just(i), outside(FIELDS[i].1))),
        ) {
            let (place, _) = FIELDS[index];
            let folder = TempFolder::new(&format!("ranges-{index}"));
            let (run, field) = run_with(place, value, &folder.0);
            prop_assert_eq!(run.code, Some(1), "{:?} = {}: {}", place, value, run.stderr);
            prop_assert!(run.stderr.contains(field), "{:?} = {}: {}", place, value, run.stderr);
            prop_assert!(!run.stderr.contains("panicked"), "{}", run.stderr);
        }
    }

    /// A FIFO as the config or a device as the recording is refused at once, naming the
    /// file, instead of blocking every command or reading until memory runs out.
    #[test]
    fn a_fifo_config_and_a_device_recording_are_refused_fails() {
        let folder = TempFolder::new("fifo");
        let fifo = folder.0.join("runtime.toml");
        let made = Command::new("mkfifo").arg(&fifo).status().unwrap();
        assert!(made.success());
        let run = astron(&["run", "--config", fifo.to_str().unwrap()]);
        assert_eq!(run.code, Some(1), "{}", run.stderr);
        assert!(
            run.stderr.contains("runtime.toml") && run.stderr.contains("FIFO"),
            "{}",
            run.stderr
        );
        let out = folder.0.join("out.mcap");
        let run = astron(&["export", "/dev/zero", out.to_str().unwrap()]);
        assert_eq!(run.code, Some(1), "{}", run.stderr);
        assert!(run.stderr.contains("not a regular file"), "{}", run.stderr);
    }

    /// The ends of every range pass: the run goes on to the next check (the missing scenario).
    #[test]
    fn the_ends_of_every_runtime_range_are_accepted_works() {
        let folder = TempFolder::new("ranges-ends");
        for (place, range) in FIELDS {
            let Place::RuntimeFile(..) = place else { continue };
            for value in [range.min, range.max] {
                // planning_rate_hz's maximum is above the default control rate.
                let value = match place {
                    Place::RuntimeFile("control", "planning_rate_hz") => value.min(20.0),
                    _ => value,
                };
                let (run, _) = run_with(*place, value, &folder.0);
                assert_eq!(run.code, Some(1), "{place:?} = {value}: {}", run.stderr);
                assert!(
                    run.stderr.contains("missing.json"),
                    "{place:?} = {value}: {}",
                    run.stderr
                );
            }
        }
    }
}

mod help {
    use super::*;

    #[test]
    fn help_lists_plan_works() {
        let run = astron(&["--help"]);
        assert_eq!(run.code, Some(0), "{run:?}");
        assert!(run.stdout.contains("plan"), "{}", run.stdout);
    }

    #[test]
    fn plan_help_lists_options_and_methods_works() {
        let run = astron(&["plan", "--help"]);
        assert_eq!(run.code, Some(0), "{run:?}");
        for option in [
            "--knowledge",
            "--method",
            "--json",
            "--svg",
            "prior-only",
            "posterior-only",
        ] {
            assert!(run.stdout.contains(option), "`{option}` missing:\n{}", run.stdout);
        }
    }
}

mod wdag {
    use super::*;

    #[test]
    fn comparison_methods_report_their_name_and_an_executable_plan_works() {
        for method in ["tamp", "namo", "action-graph"] {
            let report = plan_json(&scenario_path("wdag-exp2-1"), &["--method", method], 0);
            assert_eq!(field(&report, "method"), &Value::String(method.to_owned()));
            assert_eq!(
                field(&report, "best")["executable"],
                Value::Bool(true),
                "{method}"
            );
        }
    }

    /// `--lazy` reports the plan the eager build reports, from fewer layers, with the
    /// strategies it found: those within the strategy window of the optimum.
    #[test]
    fn lazy_reports_the_eager_plan_from_fewer_layers_works() {
        for name in
            REACHABLE_FIXTURES
                .iter()
                .copied()
                .chain(["wdag-exp1", "wdag-exp2-1", "wdag-exp2-2", "mpf-4.6"])
        {
            let eager = plan_json(&scenario_path(name), &[], 0);
            let lazy = plan_json(&scenario_path(name), &["--lazy"], 0);
            assert_eq!(
                field(&lazy, "best")["cost"],
                field(&eager, "best")["cost"],
                "{name}"
            );
            assert_eq!(
                field(&lazy, "best")["actions"],
                field(&eager, "best")["actions"],
                "{name}"
            );
            assert!(
                field(&lazy, "layers").as_u64() <= field(&eager, "layers").as_u64(),
                "{name}"
            );
            let found = array(&lazy, "strategies").len();
            assert!((1..=array(&eager, "strategies").len()).contains(&found), "{name}");
        }
        let eager = plan_json(&scenario_path("wdag-exp1"), &[], 0);
        let lazy = plan_json(&scenario_path("wdag-exp1"), &["--lazy"], 0);
        assert!(field(&lazy, "layers").as_u64() < field(&eager, "layers").as_u64());
    }

    /// `fixtures/scenarios/cafe-200-chairs-wdag.json` (`planner::synthetic::wdag_cafe(200, 1)`):
    /// 2^200 world states. The default work budget refuses it after a few layers, exit 1.
    #[test]
    fn two_hundred_free_chairs_are_over_budget_fails() {
        let path = scenario_path("cafe-200-chairs-wdag");
        let run = astron(&["plan", &path, "--json"]);
        assert_eq!(run.code, Some(1), "{run:?}");
        assert!(run.stdout.is_empty(), "{}", run.stdout);
        let expected = format!(
            "astron: {path}: building the action graph: over budget: the action graph would have more than 1000000 nodes"
        );
        assert!(run.stderr.starts_with(&expected), "{}", run.stderr);
        assert!(
            run.stderr
                .contains("raise --max-nodes or --max-states, or limit the actions"),
            "{}",
            run.stderr
        );
        // A smaller edge budget names edges instead.
        let run = astron(&["plan", &path, "--max-edges", "1000"]);
        assert_eq!(run.code, Some(1), "{run:?}");
        assert!(run.stderr.contains("more than 1000 edges"), "{}", run.stderr);
    }

    #[test]
    fn state_cap_exceeded_names_the_cap_fails() {
        let run = astron(&["plan", &scenario_path("wdag-exp1"), "--max-states", "10"]);
        assert_eq!(run.code, Some(1), "{run:?}");
        assert!(run.stderr.contains("more than 10 world states"), "{}", run.stderr);
    }
}

mod approach {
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

    use super::{astron, Value};

    /// The Table 4.2 fixtures.
    const FIXTURES: [&str; 6] = ["mpf-1.1", "mpf-1.2", "mpf-2.1", "mpf-2.2", "mpf-3.1", "mpf-3.2"];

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
}

/// `astron bench latency --json --cpu 0`: one JSON object with the loop's statistics as
/// numbers, the loop thread pinned, and an exit code that agrees with `met`.
#[test]
fn bench_latency_prints_json_and_pins_the_loop_thread() {
    let budgets = std::env::temp_dir().join(format!("astron-budgets-{}.toml", std::process::id()));
    let ci = std::fs::read_to_string(workspace_root().join("fixtures/config/latency-budgets.toml"))
        .unwrap()
        .replace("duration_s = 8.0", "duration_s = 2.0");
    std::fs::write(&budgets, ci).unwrap();
    let run = astron(&[
        "bench",
        "latency",
        "--profile",
        "ci",
        "--budgets",
        budgets.to_str().unwrap(),
        "--cpu",
        "0",
        "--json",
    ]);
    let _ = std::fs::remove_file(&budgets);
    let report = single_json_object(&run);
    assert_eq!(
        report["environment"]["loop_cpus"],
        serde_json::json!([0]),
        "{}",
        run.stderr
    );
    assert!(number(&report["loop_stats"], "ticks") >= 30.0, "{report}");
    assert!(report["loop_stats"]["frame_age_us"][1].is_number());
    assert_eq!(report["profile"], "ci");
    let met = report["met"].as_bool().unwrap();
    assert_eq!(run.code == Some(0), met, "exit {:?}, {report}", run.code);
}
