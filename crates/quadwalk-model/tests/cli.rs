//! The `quadwalk-model` binary, and `check_urdf` (urdfdom) on the shipped and exported URDF.
//!
//! The `check_urdf` test is `#[ignore]`d in plain `cargo test` (it needs `apt-get install
//! liburdfdom-tools`); `cargo xtask test` installs the tool and runs it with `--ignored`, where
//! a missing tool fails the test.
// Test helpers panic on purpose: a failed unwrap is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_quadwalk-model");

fn robot_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("robot")
}

fn run(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().unwrap()
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

fn stdout(output: &Output) -> String {
    String::from_utf8_lossy(&output.stdout).into_owned()
}

/// Exit code 2 and a single line on stderr containing `needle`, no panic.
fn check_failure(args: &[&str], needle: &str) {
    let out = run(args);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "{args:?}: not one line: {err}"
    );
    assert!(err.contains(needle), "{args:?}: {err:?} lacks {needle:?}");
    assert!(
        !err.contains("panicked") && !err.contains("RUST_BACKTRACE"),
        "{err}"
    );
}

#[test]
fn check_prints_a_summary() {
    let dir = robot_dir();
    for args in [
        vec!["check"],
        vec!["check", "--robot", dir.to_str().unwrap()],
    ] {
        let out = run(&args);
        assert!(out.status.success(), "{}", stderr(&out));
        let text = stdout(&out);
        assert!(text.starts_with("robot: quadwalk"), "{text}");
        assert!(text.contains("282.0 mm long x 78.0 mm wide"), "{text}");
        assert!(text.contains("femur 106.5, tibia 136.0 mm"), "{text}");
        assert!(text.contains("1390 g total"), "{text}");
        assert!(text.contains("rr_tibia"), "{text}");
        assert!(!text.contains("warning"), "{text}");
        assert!(text.ends_with("ok\n"), "{text}");
    }
}

#[test]
fn bad_flags_and_files_are_one_line_and_exit_code_2() {
    check_failure(&["chek"], "unrecognized subcommand");
    check_failure(&["check", "--bogus"], "unexpected argument '--bogus'");
    check_failure(&["export-urdf"], "--out");
    check_failure(&[], "error");
    check_failure(
        &["check", "--robot", "/nonexistent/robot"],
        "/nonexistent/robot/quadwalk.urdf",
    );
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(
        robot_dir().join("quadwalk.urdf"),
        dir.path().join("quadwalk.urdf"),
    )
    .unwrap();
    let toml = std::fs::read_to_string(robot_dir().join("calibration.toml")).unwrap();
    std::fs::write(
        dir.path().join("calibration.toml"),
        toml.replace("[pca9685]", "[pca9685]\nspeed = 1"),
    )
    .unwrap();
    let d = dir.path().to_str().unwrap();
    check_failure(&["check", "--robot", d], "calibration.toml:");
    check_failure(
        &["export-urdf", "--out", "/nonexistent/dir/x.urdf"],
        "/nonexistent/dir/x.urdf",
    );
}

#[test]
fn help_is_not_an_error() {
    let out = run(&["--help"]);
    assert!(out.status.success());
    assert!(stdout(&out).contains("export-urdf"));
}

/// Exports the default robot's URDF into `dir`.
fn export(dir: &Path) -> PathBuf {
    let file = dir.join("exported.urdf");
    let robot = robot_dir();
    let out = run(&[
        "export-urdf",
        "--robot",
        robot.to_str().unwrap(),
        "--out",
        file.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    file
}

#[test]
fn export_writes_a_loadable_urdf() {
    let dir = tempfile::tempdir().unwrap();
    let file = export(dir.path());
    std::fs::copy(
        robot_dir().join("calibration.toml"),
        dir.path().join("calibration.toml"),
    )
    .unwrap();
    std::fs::rename(&file, dir.path().join("quadwalk.urdf")).unwrap();
    let robot = quadwalk_model::Robot::load(dir.path()).unwrap();
    assert_eq!(robot.config, quadwalk_model::Robot::default_robot().config);
    let out = run(&["export-urdf", "--out", "-"]);
    assert!(out.status.success());
    assert!(stdout(&out).contains("<robot name=\"quadwalk\">"));
}

fn check_urdf(file: &Path) {
    let out = Command::new("check_urdf")
        .arg(file)
        .output()
        .unwrap_or_else(|e| {
            panic!("check_urdf cannot run ({e}): apt-get install liburdfdom-tools")
        });
    let text = format!("{}{}", stdout(&out), stderr(&out));
    assert!(
        out.status.success(),
        "check_urdf {}: {text}",
        file.display()
    );
    assert!(text.contains("Successfully Parsed XML"), "{text}");
    assert!(
        text.contains("root Link: base_link has 4 child(ren)"),
        "{text}"
    );
    for leg in ["lf", "rf", "lr", "rr"] {
        assert!(text.contains(&format!("{leg}_foot")), "{text}");
    }
}

#[test]
#[ignore = "needs check_urdf (apt liburdfdom-tools): `cargo xtask test` runs it"]
fn check_urdf_accepts_the_shipped_and_exported_urdf() {
    check_urdf(&robot_dir().join("quadwalk.urdf"));
    let dir = tempfile::tempdir().unwrap();
    check_urdf(&export(dir.path()));
}
