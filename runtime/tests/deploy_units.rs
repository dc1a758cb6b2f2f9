//! The systemd units in deploy/: hardened, and valid.
//!
//! Module map:
//! - `units_*`: `systemd-analyze security --offline=true` rates each unit's exposure at most
//!   3.0 (the figure README.md's deploy section records); `systemd-analyze verify` accepts
//!   both, run on copies whose `ExecStart=` names the binary just built (the units name
//!   `/usr/local/bin/astron`, which a build machine need not have; nothing else differs);
//! - `units_agree_*`: both units name the same runtime directory (the stack's iceoryx2 root)
//!   and user, which the stack needs to meet.
//!
//! Without `systemd-analyze` (a machine without systemd) the checks say so and pass: they
//! judge files, not this machine.

use std::path::{Path, PathBuf};
use std::process::Command;

const UNITS: [&str; 2] = ["astron-runtime.service", "astron-base-driver.service"];
const MAX_EXPOSURE: f64 = 3.0;

fn unit(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy").join(name)
}

fn systemd_analyze_available() -> bool {
    let found = Command::new("systemd-analyze")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !found {
        eprintln!("systemd-analyze is not installed: unit checks skipped");
    }
    found
}

/// The overall exposure from `systemd-analyze security`'s last line ("→ Overall exposure level
/// for astron-runtime.service: 0.4 SAFE 😀").
fn exposure(report: &str) -> Option<f64> {
    let line = report
        .lines()
        .rev()
        .find(|line| line.contains("Overall exposure level"))?;
    let (_, figure) = line.rsplit_once(": ")?;
    figure.split_whitespace().next()?.parse().ok()
}

#[test]
fn units_are_rated_at_most_three_by_systemd_analyze_security() {
    if !systemd_analyze_available() {
        return;
    }
    for name in UNITS {
        let output = Command::new("systemd-analyze")
            .args(["security", "--offline=true", "--no-pager"])
            .arg(unit(name))
            .output()
            .unwrap();
        let report = String::from_utf8_lossy(&output.stdout);
        let figure = exposure(&report).unwrap_or_else(|| panic!("{name}: no exposure in {report}"));
        eprintln!("{name}: exposure {figure}");
        assert!(
            figure <= MAX_EXPOSURE,
            "{name}: exposure {figure} > {MAX_EXPOSURE}\n{report}"
        );
    }
}

#[test]
fn units_pass_systemd_analyze_verify() {
    if !systemd_analyze_available() {
        return;
    }
    let dir = std::env::temp_dir().join(format!("astron-units-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut copies = Vec::new();
    for name in UNITS {
        let text = std::fs::read_to_string(unit(name)).unwrap();
        assert!(text.contains("/usr/local/bin/astron "), "{name}");
        let copy = dir.join(name);
        std::fs::write(
            &copy,
            text.replace(
                "/usr/local/bin/astron ",
                &format!("{} ", env!("CARGO_BIN_EXE_astron")),
            ),
        )
        .unwrap();
        copies.push(copy);
    }
    let output = Command::new("systemd-analyze")
        .arg("verify")
        .args(&copies)
        .output()
        .unwrap();
    let messages = format!(
        "{}{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    let _ = std::fs::remove_dir_all(&dir);
    assert!(output.status.success(), "{messages}");
    // Complaints about other units of this machine are not ours; any about ours are.
    assert!(!messages.contains("astron-"), "{messages}");
}

#[test]
fn units_agree_on_the_user_and_the_runtime_directory() {
    let settings = |name: &str, key: &str| -> Vec<String> {
        std::fs::read_to_string(unit(name))
            .unwrap()
            .lines()
            .filter_map(|line| line.strip_prefix(&format!("{key}=")).map(str::to_string))
            .collect()
    };
    for key in [
        "User",
        "Group",
        "RuntimeDirectory",
        "RuntimeDirectoryMode",
        "RuntimeDirectoryPreserve",
        "UMask",
        "RemoveIPC",
    ] {
        let runtime = settings(UNITS[0], key);
        assert!(!runtime.is_empty(), "{key} missing");
        assert_eq!(runtime, settings(UNITS[1], key), "{key}");
    }
    assert_eq!(settings(UNITS[0], "RuntimeDirectoryPreserve"), ["yes"]);
}

#[test]
fn exposure_is_read_from_the_last_line() {
    let report = "✗ UMask= Files created by service are world-readable by default 0.1\n\n→ Overall exposure level for x.service: 9.2 UNSAFE 😨\n";
    assert_eq!(exposure(report), Some(9.2));
    assert_eq!(exposure("nothing"), None);
}
