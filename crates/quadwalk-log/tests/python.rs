//! The log read back by an independent implementation: the PyPI `mcap` package, with every
//! message validated against its channel's schema by `jsonschema` (tests/check_log.py).
//!
//! `#[ignore]`d in plain `cargo test`; `cargo xtask test` makes a venv with both packages and runs
//! it with `--ignored` and `QUADWALK_PYTHON` set. By hand:
//! `python3 -m venv /tmp/qwvenv && /tmp/qwvenv/bin/pip install mcap jsonschema` and
//! `QUADWALK_PYTHON=/tmp/qwvenv/bin/python cargo test -p quadwalk-log --test python -- --ignored`.

mod common;

use common::{record, run, write_with_message};
use quadwalk_log::RecorderOptions;
use std::path::Path;
use std::process::{Command, Output};

fn check_log(python: &Path, log: &Path) -> Output {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/check_log.py");
    match Command::new(python).arg(script).arg(log).output() {
        Ok(out) => out,
        Err(e) => panic!("cannot run {}: {e}", python.display()),
    }
}

#[test]
#[ignore = "needs a Python with mcap + jsonschema in QUADWALK_PYTHON: `cargo xtask test` runs it"]
fn python_mcap_reads_the_log() {
    let python = std::env::var_os("QUADWALK_PYTHON")
        .map(std::path::PathBuf::from)
        .expect("QUADWALK_PYTHON must name a Python with the mcap and jsonschema packages");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let steps = run(6.0);
    record(&path, &steps, RecorderOptions::default());
    let out = check_log(&python, &path);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stdout}\n{stderr}");
    println!("{stdout}");
    let n = steps.len();
    let commands = steps.iter().filter(|s| s.command.is_some()).count();
    for line in [
        format!("/body_state\tquadwalk.BodyState\t{n}"),
        format!("/command\tquadwalk.Command\t{commands}"),
        format!("/joint_commands\tquadwalk.JointCommands\t{n}"),
        "/robot_description\tstd_msgs/String\t1".to_string(),
        format!("/tf\tfoxglove.FrameTransforms\t{n}"),
    ] {
        assert!(
            stdout.lines().any(|l| l == line),
            "no `{line}` in:\n{stdout}"
        );
    }

    // And it does fail on a message off its schema.
    let bad = dir.path().join("bad.mcap");
    write_with_message(&bad, br#"{"tick": 1, "joints": []}"#);
    let out = check_log(&python, &bad);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("/joint_commands message"), "{stderr}");
}
