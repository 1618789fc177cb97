//! The `quadwalk-virtual` program: one line and exit code 2 for bad flags; the port line on
//! start; a clean exit on Ctrl-C (SIGINT) and on SIGTERM, its symlink removed; on the physics,
//! the report every 5 s and the verdict.
// The fixtures are test code too: a failing unwrap is a failing test.
#![allow(clippy::unwrap_used)]

mod common;

use common::Client;
use nix::sys::signal::{Signal, kill};
use nix::unistd::Pid;
use quadwalk_link::{Report, Request};
use std::ffi::OsStr;
use std::io::{BufRead, BufReader};
use std::process::{Child, ChildStdout, Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_quadwalk-virtual");

#[test]
fn bad_flags_print_one_line_naming_the_flag_and_exit_2() {
    for (args, flag) in [
        (&["--rate", "10"][..], "--rate"),
        (&["--frobnicate"][..], "--frobnicate"),
        (&["--tcp", "nowhere"][..], "--tcp"),
        (&["--robot", "/no/such/robot"][..], "--robot"),
    ] {
        let out = Command::new(BIN).args(args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let stderr = String::from_utf8(out.stderr).unwrap();
        assert_eq!(stderr.lines().count(), 1, "{args:?}: {stderr}");
        assert!(stderr.contains(flag), "{args:?}: {stderr}");
        assert!(out.stdout.is_empty());
    }
}

#[test]
fn it_prints_its_port_serves_it_and_exits_cleanly_on_ctrl_c() {
    serve_then_stop_with(Signal::SIGINT);
}

#[test]
fn sigterm_stops_it_as_cleanly_as_ctrl_c() {
    serve_then_stop_with(Signal::SIGTERM);
}

/// The program started with `args`, its stdout read line by line.
fn spawn(args: &[&OsStr]) -> (Child, BufReader<ChildStdout>) {
    let mut child = Command::new(BIN)
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stdout = BufReader::new(child.stdout.take().unwrap());
    (child, stdout)
}

/// Starts the program with a `--link` symlink, pings it there, sends `signal`: it must exit
/// with 0 and remove the symlink.
fn serve_then_stop_with(signal: Signal) {
    let dir = tempfile::tempdir().unwrap();
    let link = dir.path().join("robot");
    let (mut child, mut stdout) = spawn(&["--link".as_ref(), link.as_os_str()]);
    let mut line = String::new();
    stdout.read_line(&mut line).unwrap();
    let device = line
        .strip_prefix("virtual robot: serial port ")
        .and_then(|rest| rest.split(' ').next())
        .unwrap_or_else(|| panic!("unexpected first line {line:?}"))
        .trim()
        .to_owned();
    assert!(device.starts_with("/dev/pts/"), "{line}");
    assert_eq!(
        std::fs::read_link(&link).unwrap().display().to_string(),
        device
    );

    let mut host = Client::open(&device);
    let seq = host.send(Request::Ping { host_time_us: 99 });
    assert!(matches!(
        host.answer(seq),
        Report::Pong {
            host_time_us: 99,
            ..
        }
    ));

    kill(Pid::from_raw(child.id() as i32), signal).unwrap();
    let deadline = Instant::now() + Duration::from_secs(10);
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        assert!(Instant::now() < deadline, "still running after {signal}");
        std::thread::sleep(Duration::from_millis(20));
    };
    assert_eq!(status.code(), Some(0), "after {signal}");
    assert!(
        std::fs::symlink_metadata(&link).is_err(),
        "the symlink is removed after {signal}"
    );
}

/// `--soak --from STEP --steps N`: the replay prints those steps' lines, then the report.
#[test]
fn the_soak_replays_from_a_step_one_line_a_step() {
    let out = Command::new(BIN)
        .args([
            "--soak", "2", "--seed", "303", "--from", "50", "--steps", "3",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let stdout = String::from_utf8(out.stdout).unwrap();
    let steps: Vec<&str> = stdout.lines().filter(|l| l.starts_with("step ")).collect();
    assert_eq!(steps.len(), 3, "{stdout}");
    for (line, n) in steps.iter().zip(50..) {
        assert!(line.starts_with(&format!("step {n} t ")), "{line}");
        assert!(
            line.contains(" robot step ") && line.contains("injected: "),
            "{line}"
        );
    }
    assert!(stdout.contains("soak (seed 303)"), "{stdout}");
    assert_eq!(stdout.lines().last(), Some("PASS"));
}

/// `--soak-seeds`: one row per seed, the totals, the verdict.
#[test]
fn the_long_soak_prints_a_row_per_seed_and_the_verdict() {
    let out = Command::new(BIN)
        .args(["--soak", "2", "--soak-seeds", "4..=6"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let stdout = String::from_utf8(out.stdout).unwrap();
    assert!(
        stdout.starts_with("long soak: 3 seeds x 0.001 simulated hours"),
        "{stdout}"
    );
    let rows: Vec<&str> = stdout
        .lines()
        .filter(|l| l.trim_start().starts_with(['4', '5', '6', 'a']))
        .collect();
    assert_eq!(rows.len(), 4, "{stdout}");
    assert!(rows.iter().all(|r| r.ends_with("PASS")), "{stdout}");
    assert_eq!(stdout.lines().last(), Some("PASS"));
}

/// `--physics --slope 10`: the line every 5 s shows the robot application's view beside the
/// physics' (state, IMU status, attitude estimate, levelling), and Ctrl-C prints the verdict.
#[test]
fn on_the_physics_it_reports_the_robots_view_every_5_s_and_the_verdict_on_ctrl_c() {
    let (mut child, mut stdout) = spawn(&["--physics".as_ref(), "--slope".as_ref(), "10".as_ref()]);
    let mut lines = Vec::new();
    let report = loop {
        let mut line = String::new();
        assert!(stdout.read_line(&mut line).unwrap() > 0, "ended: {lines:?}");
        if line.starts_with("physics: t ") {
            break line;
        }
        lines.push(line);
    };
    kill(Pid::from_raw(child.id() as i32), Signal::SIGINT).unwrap();
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut stdout, &mut rest).unwrap();
    assert_eq!(child.wait().unwrap().code(), Some(0));
    assert!(
        report.contains("robot Standing, IMU ok: attitude roll"),
        "{report}"
    );
    // Levelled on the slope: the levelling pitches the body down by about the slope.
    let pitch: f32 = report
        .rsplit_once("pitch ")
        .and_then(|(_, p)| p.trim().strip_suffix('°'))
        .and_then(|p| p.parse().ok())
        .unwrap_or_else(|| panic!("no levelling pitch in {report}"));
    assert!((8.0..12.0).contains(&pitch), "{report}");
    assert!(rest.starts_with("physics: upright for "), "{rest}");
}
