//! The window under Xvfb, driven by synthetic key presses (xdotool). Opt-in:
//! `cargo test -p quadwalk-viewer --test x11 -- --ignored` (`#[ignore]`d in plain `cargo test`; needs `Xvfb`, `xdotool` and
//! Mesa's Vulkan driver: Debian `xvfb xdotool mesa-vulkan-drivers`). The test starts its own
//! Xvfb on the first free display from `:99` (`QUADWALK_X11_DISPLAY` picks another start).
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests: a failed unwrap is a failed test

use quadwalk_log::LogReader;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Ends the child when dropped: SIGTERM first (so Xvfb removes its lock and socket), then kill.
struct Reaper(Child);

impl Drop for Reaper {
    fn drop(&mut self) {
        let _ = Command::new("kill")
            .args(["-TERM", &self.0.id().to_string()])
            .stderr(Stdio::null())
            .status();
        let t0 = Instant::now();
        while t0.elapsed() < Duration::from_secs(3) {
            if let Ok(Some(_)) = self.0.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn xdotool(display: &str, args: &[&str]) -> String {
    let out = Command::new("xdotool")
        .args(args)
        .env("DISPLAY", display)
        .output()
        .expect("xdotool runs (apt install xdotool)");
    String::from_utf8_lossy(&out.stdout).trim().to_owned()
}

fn start_xvfb() -> (Reaper, String) {
    // The first display from 99 (or QUADWALK_X11_DISPLAY) that no X server holds.
    let first: u32 = std::env::var("QUADWALK_X11_DISPLAY")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(99);
    let n = (first..first + 50)
        .find(|n| !std::path::Path::new(&format!("/tmp/.X{n}-lock")).exists())
        .expect("a free X display number");
    let display = format!(":{n}");
    let xvfb = Command::new("Xvfb")
        .args([
            display.as_str(),
            "-screen",
            "0",
            "1280x800x24",
            "-nolisten",
            "tcp",
            // Without it the server resets when its last client (the xdotool probe below)
            // leaves, and a window opened during the reset fails to connect.
            "-noreset",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("Xvfb starts (apt install xvfb)");
    let socket = format!("/tmp/.X11-unix/X{n}");
    let t0 = Instant::now();
    while !std::path::Path::new(&socket).exists()
        || xdotool(&display, &["getdisplaygeometry"]).is_empty()
    {
        assert!(t0.elapsed() < Duration::from_secs(10), "Xvfb did not start");
        std::thread::sleep(Duration::from_millis(100));
    }
    (Reaper(xvfb), display)
}

/// Starts the window with `args` and `--log LOG`, holds W for four seconds, quits with Esc;
/// returns the window's log.
fn hold_w_then_quit(display: &str, args: &[&str], log: &std::path::Path) -> LogReader {
    let viewer = Command::new(env!("CARGO_BIN_EXE_quadwalk-viewer"))
        .arg("--log")
        .arg(log)
        .args(["--exit-after", "60", "--width", "1024", "--height", "640"])
        .args(args)
        .env("DISPLAY", display)
        .env_remove("WAYLAND_DISPLAY")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut viewer = Reaper(viewer);

    // Wait for the window, focus it, let it draw a few frames.
    let t0 = Instant::now();
    let window = loop {
        let id = xdotool(display, &["search", "--name", "quadwalk-viewer"]);
        if let Some(first) = id.lines().next().filter(|l| !l.is_empty()) {
            break first.to_owned();
        }
        if let Ok(Some(status)) = viewer.0.try_wait() {
            let mut stderr = String::new();
            if let Some(mut e) = viewer.0.stderr.take() {
                use std::io::Read;
                let _ = e.read_to_string(&mut stderr);
            }
            panic!("the viewer exited early: {status}: {stderr}");
        }
        assert!(t0.elapsed() < Duration::from_secs(30), "no window");
        std::thread::sleep(Duration::from_millis(200));
    };
    xdotool(display, &["windowfocus", "--sync", &window]);
    std::thread::sleep(Duration::from_secs(2));

    // Hold W for four seconds, then quit with Esc.
    xdotool(display, &["keydown", "--window", &window, "w"]);
    std::thread::sleep(Duration::from_secs(4));
    xdotool(display, &["keyup", "--window", &window, "w"]);
    std::thread::sleep(Duration::from_millis(500));
    xdotool(display, &["key", "--window", &window, "Escape"]);

    let t0 = Instant::now();
    let status = loop {
        if let Some(s) = viewer.0.try_wait().unwrap() {
            break s;
        }
        assert!(t0.elapsed() < Duration::from_secs(20), "Esc did not quit");
        std::thread::sleep(Duration::from_millis(100));
    };
    let mut stderr = String::new();
    if let Some(mut e) = viewer.0.stderr.take() {
        use std::io::Read;
        let _ = e.read_to_string(&mut stderr);
    }
    assert!(status.success(), "viewer failed: {stderr}");
    LogReader::open(log).expect("the window's log is finished")
}

/// The log starts standing, W steered forward, the body walked forward, one tick per control
/// step in order.
fn check_walked_forward(log: &LogReader) {
    let forward: Vec<f32> = log
        .commands()
        .map(|c| c.unwrap().message.steering.forward)
        .collect();
    assert!(
        forward.first() == Some(&0.0),
        "starts standing: {forward:?}"
    );
    assert!(forward.contains(&1.0), "W steered forward: {forward:?}");
    let ticks: Vec<_> = log.ticks().map(|t| t.unwrap()).collect();
    assert!(ticks.len() > 300, "{} ticks", ticks.len());
    let x0 = ticks[0].body_state.pose.position[0];
    let x1 = ticks[ticks.len() - 1].body_state.pose.position[0];
    assert!(x1 - x0 > 0.05, "the body moved forward: {x0} -> {x1}");
    for pair in ticks.windows(2) {
        assert_eq!(pair[1].joint_commands.tick, pair[0].joint_commands.tick + 1);
    }
}

#[test]
#[ignore = "needs Xvfb, xdotool and a Vulkan driver: `cargo xtask test` runs it"]
fn keys_steer_the_window_and_the_log_shows_the_body_walking_forward() {
    let (_xvfb, display) = start_xvfb();
    let dir = tempfile::tempdir().unwrap();
    let log = hold_w_then_quit(&display, &[], &dir.path().join("window.mcap"));
    check_walked_forward(&log);
}

#[test]
#[ignore = "needs Xvfb, xdotool and a Vulkan driver: `cargo xtask test` runs it"]
fn keys_steer_the_virtual_robot_and_the_log_shows_what_the_robot_did() {
    let robot =
        quadwalk_virtual::VirtualRobot::spawn(quadwalk_virtual::Options::default()).unwrap();
    let port = robot.endpoint().port_name();
    let (_xvfb, display) = start_xvfb();
    let dir = tempfile::tempdir().unwrap();
    let log = hold_w_then_quit(
        &display,
        &["--serial", &port],
        &dir.path().join("robot.mcap"),
    );
    check_walked_forward(&log);
    // The robot walked (its own odometry, which the log holds) and stood again after Esc
    // (the window sends a stand command as it closes; the last steps take under a second).
    std::thread::sleep(Duration::from_millis(1500));
    let status = robot.stop().unwrap();
    assert_eq!(status.rejected_frames, 0);
    assert_eq!(status.tick.state, quadwalk_core::BodyState::Standing);
    let x = status.tick.world_from_body.translation.vector.x;
    assert!(x > 0.05, "the robot moved {x} m");
}
