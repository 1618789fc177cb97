//! The binary, headless, with no GPU: scripts run, logs hold one `/joint_commands` message per
//! tick, and bad input gives one line and exit code 2. Plain `cargo test`.
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests: a failed unwrap is a failed test

use quadwalk_log::proto::JointCommands;
use quadwalk_log::{LogReader, channels};
use std::path::Path;
use std::process::{Command, Output};

fn viewer(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_quadwalk-viewer"))
        .args(args)
        .output()
        .expect("the viewer runs")
}

/// Runs `--headless --script SCRIPT --mcap MCAP`, asserts it succeeded, returns its stdout.
fn run_headless(script: &str, mcap: &Path) -> String {
    run_headless_with(&[], script, mcap)
}

/// [`run_headless`] with more flags.
fn run_headless_with(flags: &[&str], script: &str, mcap: &Path) -> String {
    let mcap = mcap.display().to_string();
    let args = ["--headless", "--script", script, "--mcap", &mcap];
    let out = viewer(&[&args[..], flags].concat());
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path.display().to_string()
}

/// One line on stderr, exit code 2, no panic.
fn check_usage_error(out: &Output, expected: &str) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {stderr}");
    assert_eq!(stderr.lines().count(), 1, "not one line: {stderr:?}");
    assert!(stderr.contains(expected), "{stderr:?} lacks {expected:?}");
    assert!(!stderr.contains("panicked") && !stderr.contains("backtrace"));
}

const SCRIPT: &str = r#"
duration = 3.0
rate = 100
[[command]]
t = 0.0
gait = "walk"
steer = { speed = 0.2, forward = 1.0 }
[[command]]
t = 2.5
action = "stand"
"#;

#[test]
fn a_script_run_logs_one_joint_commands_message_per_tick() {
    let dir = tempfile::tempdir().unwrap();
    let script = write(dir.path(), "s.toml", SCRIPT);
    let mcap = dir.path().join("out.mcap");
    let stdout = run_headless(&script, &mcap);
    assert!(stdout.contains("ran 300 of 300 ticks"), "{stdout}");

    let log = LogReader::open(&mcap).unwrap();
    assert!(log.is_complete());
    let joints = log.channel("/joint_commands").unwrap();
    assert_eq!(joints.message_count, 300);
    assert_eq!(log.channel("/body_state").unwrap().message_count, 300);
    // Ticks 1..=300, each once, in order, with all twelve joints.
    let ticks: Vec<u64> = log
        .messages::<JointCommands>(channels::JOINT_COMMANDS)
        .map(|m| {
            let m = m.unwrap();
            assert_eq!(m.message.joints.len(), 12);
            m.message.tick
        })
        .collect();
    assert_eq!(ticks, (1..=300).collect::<Vec<_>>());
    // Two script entries, two commands; the body walked forward (at the planned walk's
    // 0.013 m/s, after the shift before the first step).
    assert_eq!(log.commands().count(), 2);
    let last = log.ticks().last().unwrap().unwrap();
    let position = last.body_state.pose.unwrap().position.unwrap();
    assert!(position.x > 0.015, "{position:?}");
    // Simulated time: tick k at k / rate seconds.
    assert_eq!(last.time_ns, 3_000_000_000);
}

#[test]
fn the_shipped_script_runs() {
    let dir = tempfile::tempdir().unwrap();
    let mcap = dir.path().join("walk.mcap");
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/walk.toml");
    run_headless(script, &mcap);
    let log = LogReader::open(&mcap).unwrap();
    assert_eq!(log.channel("/joint_commands").unwrap().message_count, 2000);
}

#[test]
fn a_bad_script_is_one_line_with_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let script = write(
        dir.path(),
        "bad.toml",
        "duration = 3.0\n[[command]]\nt = 0.0\nsteer = { forward = 2.0 }\n",
    );
    let mcap = dir.path().join("out.mcap").display().to_string();
    let out = viewer(&["--headless", "--script", &script, "--mcap", &mcap]);
    check_usage_error(
        &out,
        &format!("{script}:4: steer.forward is out of range [-1, 1]"),
    );
    let script = write(dir.path(), "unknown.toml", "duration = 3.0\nspeed = 1\n");
    let out = viewer(&["--headless", "--script", &script, "--mcap", &mcap]);
    check_usage_error(&out, &format!("{script}:2: unknown field `speed`"));
    let out = viewer(&[
        "--headless",
        "--script",
        "/nonexistent.toml",
        "--mcap",
        &mcap,
    ]);
    check_usage_error(&out, "/nonexistent.toml: cannot read script");
}

#[test]
fn bad_flags_and_files_are_one_line() {
    check_usage_error(&viewer(&["--bogus"]), "unexpected argument '--bogus'");
    check_usage_error(&viewer(&["--rate", "1"]), "--rate must be in");
    check_usage_error(
        &viewer(&["--replay", "/nonexistent.mcap"]),
        "no such log file",
    );
    check_usage_error(
        &viewer(&["--robot", "/nonexistent"]),
        "no such robot directory",
    );
    let dir = tempfile::tempdir().unwrap();
    let junk = write(dir.path(), "junk.mcap", "not a log");
    check_usage_error(&viewer(&["--replay", &junk]), "not a quadwalk log");
    let empty = dir.path().join("robot");
    std::fs::create_dir(&empty).unwrap();
    check_usage_error(
        &viewer(&["--robot", &empty.display().to_string()]),
        "quadwalk.urdf",
    );
}

#[test]
fn export_urdf_writes_the_robot() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("robot.urdf");
    let out = viewer(&["--export-urdf", &path.display().to_string()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let urdf = std::fs::read_to_string(&path).unwrap();
    assert!(urdf.contains("<robot") && urdf.contains("lf_coax"));
    // And the exported robot loads back as a custom robot directory.
    let robot_dir = dir.path().join("custom");
    std::fs::create_dir(&robot_dir).unwrap();
    std::fs::copy(&path, robot_dir.join("quadwalk.urdf")).unwrap();
    std::fs::write(
        robot_dir.join("calibration.toml"),
        quadwalk_model::DEFAULT_CALIBRATION,
    )
    .unwrap();
    let again = dir.path().join("again.urdf");
    let out = viewer(&[
        "--robot",
        &robot_dir.display().to_string(),
        "--export-urdf",
        &again.display().to_string(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

const PHYSICS_SCRIPT: &str = r#"
duration = 2.0
[[command]]
t = 1.0
steer = { speed = 0.2, forward = 1.0 }
[world]
rough = { height = 0.005, seed = 3, start = 0.05 }
"#;

/// `--physics`: every tick has its measured state, the verdict is printed and stored once, and
/// two runs write the same log, bit for bit.
#[test]
fn a_physics_run_logs_what_it_measured_and_its_verdict_the_same_every_time() {
    let dir = tempfile::tempdir().unwrap();
    let script = write(dir.path(), "p.toml", PHYSICS_SCRIPT);
    let run = |name: &str| {
        let mcap = dir.path().join(name);
        let stdout = run_headless_with(&["--physics"], &script, &mcap);
        (mcap, stdout)
    };
    let (a, stdout) = run("a.mcap");
    let (b, _) = run("b.mcap");
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    let printed = stdout
        .lines()
        .find_map(|l| l.strip_prefix("physics: "))
        .unwrap_or_else(|| panic!("no verdict: {stdout}"));
    assert!(printed.starts_with("upright for 2.0 s"), "{printed}");
    let log = LogReader::open(&a).unwrap();
    let ticks = log.ticks().count();
    assert_eq!(ticks, 200);
    let states: Vec<quadwalk_log::proto::PhysicsState> = log
        .messages(channels::PHYSICS_STATE)
        .map(|m| m.unwrap().message)
        .collect();
    assert_eq!(states.len(), ticks);
    for (k, s) in states.iter().enumerate() {
        assert_eq!(s.tick, k as u64 + 1);
        assert_eq!(s.joints.len(), 12);
        assert_eq!(s.feet.len(), 4);
    }
    // Standing for the first second, the IMU feels gravity and no rotation.
    let standing = &states[10..90];
    let mean = |f: &dyn Fn(&quadwalk_log::proto::Imu) -> f32| {
        standing.iter().map(|s| f(&s.imu.unwrap())).sum::<f32>() / standing.len() as f32
    };
    let az = mean(&|i| i.linear_acceleration.unwrap().z);
    let wx = mean(&|i| i.angular_velocity.unwrap().x);
    assert!((az - 9.81).abs() < 0.05, "{az}");
    assert!(wx.abs() < 0.01, "{wx}");
    let verdicts: Vec<quadwalk_log::proto::Verdict> = log
        .messages(channels::PHYSICS_VERDICT)
        .map(|m| m.unwrap().message)
        .collect();
    assert_eq!(verdicts.len(), 1);
    assert_eq!(verdicts[0].summary, printed);
    assert!(!verdicts[0].fallen);
}

/// A fall is a result (exit code 0) unless `--fail-on-fall` makes it a failure (exit code 1,
/// one line): walking off a 20 cm drop.
#[test]
fn a_fall_fails_the_run_only_with_fail_on_fall() {
    let dir = tempfile::tempdir().unwrap();
    let script = write(
        dir.path(),
        "cliff.toml",
        "duration = 8.0\n[[command]]\nt = 0.0\nsteer = { speed = 0.3, forward = 1.0 }\n\
         [world]\nstep = { height = -0.2, start = 0.15 }\n",
    );
    let mcap = dir.path().join("cliff.mcap").display().to_string();
    let args = [
        "--headless",
        "--physics",
        "--script",
        &script,
        "--mcap",
        &mcap,
    ];
    let out = viewer(&args);
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("physics: FALLEN at"));
    let out = viewer(&[&args[..], &["--fail-on-fall"]].concat());
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.contains("--fail-on-fall: the robot fell: FALLEN at"),
        "{stderr}"
    );
    // [world] without --physics: a usage error naming the table's line.
    let out = viewer(&["--headless", "--script", &script, "--mcap", &mcap]);
    check_usage_error(
        &out,
        &format!("{script}:5: [world] describes the ground of a physics run: add --physics"),
    );
}
