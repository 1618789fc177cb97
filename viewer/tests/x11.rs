//! The window under Xvfb, driven by synthetic key presses (xdotool). Opt-in:
//! `cargo test -p quadwalk-viewer --test x11 -- --ignored` (`#[ignore]`d in plain `cargo test`; needs `Xvfb`, `xdotool` and
//! Mesa's Vulkan driver: Debian `xvfb xdotool mesa-vulkan-drivers`). The test starts its own
//! Xvfb on the first free display from `:99` (`QUADWALK_X11_DISPLAY` picks another start).
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests: a failed unwrap is a failed test

use quadwalk_log::{LogReader, TickRecord};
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

/// What a live-mode window test runs on: a virtual robot, an X display, a folder.
struct Live {
    robot: quadwalk_virtual::VirtualRobot,
    /// The robot's port, for `--serial`.
    port: String,
    display: String,
    dir: tempfile::TempDir,
    _xvfb: Reaper,
}

fn live() -> Live {
    let robot =
        quadwalk_virtual::VirtualRobot::spawn(quadwalk_virtual::Options::default()).unwrap();
    let port = robot.endpoint().port_name();
    let (xvfb, display) = start_xvfb();
    Live {
        robot,
        port,
        display,
        dir: tempfile::tempdir().unwrap(),
        _xvfb: xvfb,
    }
}

/// The viewer's window under Xvfb, driven by xdotool.
struct Window {
    viewer: Reaper,
    id: String,
    display: String,
    /// Where the HUD writes its widgets (`QUADWALK_HUD_WIDGETS`).
    widgets: std::path::PathBuf,
    /// Width and height, pixels.
    size: [u32; 2],
}

/// One widget of the HUD: its role, its rectangle in window pixels and its name.
#[derive(Debug, Clone)]
struct Widget {
    role: String,
    rect: [f32; 4],
    name: String,
}

impl Widget {
    fn center(&self) -> (i32, i32) {
        let [x0, y0, x1, y1] = self.rect;
        (((x0 + x1) / 2.0) as i32, ((y0 + y1) / 2.0) as i32)
    }
}

impl Window {
    /// Starts the window with `args` (`size` pixels, logging to `log`), waits for it, focuses
    /// it and lets it draw a few frames.
    fn open(display: &str, args: &[&str], log: &std::path::Path, size: [u32; 2]) -> Window {
        let widgets = log.with_extension("widgets");
        let viewer = Command::new(env!("CARGO_BIN_EXE_quadwalk-viewer"))
            .arg("--log")
            .arg(log)
            .args(["--exit-after", "60"])
            .args([
                "--width",
                &size[0].to_string(),
                "--height",
                &size[1].to_string(),
            ])
            .args(args)
            .env("DISPLAY", display)
            .env("QUADWALK_HUD_WIDGETS", &widgets)
            .env_remove("WAYLAND_DISPLAY")
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut viewer = Reaper(viewer);
        let t0 = Instant::now();
        let id = loop {
            let id = xdotool(display, &["search", "--name", "quadwalk-viewer"]);
            if let Some(first) = id.lines().next().filter(|l| !l.is_empty()) {
                break first.to_owned();
            }
            if let Ok(Some(status)) = viewer.0.try_wait() {
                panic!("the viewer exited early: {status}: {}", stderr(&mut viewer));
            }
            assert!(t0.elapsed() < Duration::from_secs(30), "no window");
            std::thread::sleep(Duration::from_millis(200));
        };
        xdotool(display, &["windowfocus", "--sync", &id]);
        std::thread::sleep(Duration::from_secs(2));
        Window {
            viewer,
            id,
            display: display.to_owned(),
            widgets,
            size,
        }
    }

    fn xdotool(&self, args: &[&str]) -> String {
        xdotool(&self.display, args)
    }

    /// Presses and releases `key` (an X keysym name: "w", "space", "Tab", "Escape").
    fn key(&self, key: &str) {
        self.xdotool(&["key", "--window", &self.id, key]);
    }

    fn key_down(&self, key: &str) {
        self.xdotool(&["keydown", "--window", &self.id, key]);
    }

    fn key_up(&self, key: &str) {
        self.xdotool(&["keyup", "--window", &self.id, key]);
    }

    /// The HUD's widgets as last drawn.
    fn widgets(&self) -> Vec<Widget> {
        let text = std::fs::read_to_string(&self.widgets).unwrap_or_default();
        text.lines()
            .filter_map(|line| {
                let mut parts = line.splitn(6, ' ');
                let role = parts.next()?.to_owned();
                let mut rect = [0.0; 4];
                for v in &mut rect {
                    *v = parts.next()?.parse().ok()?;
                }
                let name = parts.next().unwrap_or("").to_owned();
                Some(Widget { role, rect, name })
            })
            .collect()
    }

    /// Waits (up to 10 s) for a widget named `name` to stand still (the HUD animates a panel
    /// that opens) and returns it.
    fn widget(&self, name: &str) -> Widget {
        let t0 = Instant::now();
        let find = || self.widgets().into_iter().find(|w| w.name == name);
        loop {
            if let Some(w) = find() {
                std::thread::sleep(Duration::from_millis(300));
                if find().is_some_and(|again| again.rect == w.rect) {
                    return w;
                }
                continue;
            }
            assert!(
                t0.elapsed() < Duration::from_secs(10),
                "no widget {name:?} among {:?}",
                self.widgets()
                    .iter()
                    .map(|w| w.name.as_str())
                    .collect::<Vec<_>>()
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// Moves the pointer to `(x, y)`, waits until the HUD has drawn at least twice (so the
    /// click comes with no motion around it), then presses the left button and releases it
    /// after `hold`: none is a click as `xdotool click` makes it, press and release together
    /// (which does not move an egui slider: a hand's click on a slider's track lasts a fifth
    /// of a second). Through XTEST, not `--window`: winit reads the pointer through XInput2,
    /// which ignores the core events that `xdotool --window` sends.
    fn click_at(&self, (x, y): (i32, i32), hold: Duration) {
        let (x, y) = (x.to_string(), y.to_string());
        self.xdotool(&["mousemove", "--window", &self.id, &x, &y]);
        std::thread::sleep(Duration::from_millis(400));
        self.hud_passes(2);
        self.xdotool(&["mousedown", "1"]);
        std::thread::sleep(hold);
        self.xdotool(&["mouseup", "1"]);
        std::thread::sleep(Duration::from_millis(400));
        self.hud_passes(2);
    }

    /// Waits until the HUD has drawn `n` more times (each pass rewrites its widgets file), at
    /// most 3 s: a loaded machine draws slower than the fixed pauses above assume.
    fn hud_passes(&self, n: usize) {
        let stamp = || {
            std::fs::metadata(&self.widgets)
                .and_then(|m| m.modified())
                .ok()
        };
        let t0 = Instant::now();
        let (mut last, mut seen) = (stamp(), 0);
        while seen < n && t0.elapsed() < Duration::from_secs(3) {
            std::thread::sleep(Duration::from_millis(10));
            let now = stamp();
            if now != last {
                seen += 1;
                last = now;
            }
        }
    }

    /// Clicks the middle of the widget named `name`, first scrolling the HUD's panel (mouse
    /// wheel) until it is in the window.
    fn click(&self, name: &str) {
        self.click_at(self.reveal(name).center(), Duration::ZERO);
    }

    /// The widget named `name`, once the HUD's panel has scrolled it into the window.
    fn reveal(&self, name: &str) -> Widget {
        for _ in 0..40 {
            let w = self.widget(name);
            if w.rect[3] < self.size[1] as f32 - 4.0 {
                return w;
            }
            self.xdotool(&["mousemove", "--window", &self.id, "150", "300"]);
            self.xdotool(&["click", "5"]);
            std::thread::sleep(Duration::from_millis(250));
        }
        panic!("{name:?} stays below the window");
    }

    /// Quits with one Esc; returns the log.
    fn quit(mut self, log: &std::path::Path) -> LogReader {
        self.key("Escape");
        let t0 = Instant::now();
        let status = loop {
            if let Some(s) = self.viewer.0.try_wait().unwrap() {
                break s;
            }
            assert!(t0.elapsed() < Duration::from_secs(20), "Esc did not quit");
            std::thread::sleep(Duration::from_millis(100));
        };
        assert!(
            status.success(),
            "viewer failed: {}",
            stderr(&mut self.viewer)
        );
        LogReader::open(log).expect("the window's log is finished")
    }
}

fn stderr(viewer: &mut Reaper) -> String {
    let mut text = String::new();
    if let Some(mut e) = viewer.0.stderr.take() {
        use std::io::Read;
        let _ = e.read_to_string(&mut text);
    }
    text
}

/// Starts the window with `args` and `--log LOG`, holds W for four seconds, quits with Esc;
/// returns the window's log.
fn hold_w_then_quit(display: &str, args: &[&str], log: &std::path::Path) -> LogReader {
    let window = Window::open(display, args, log, [1024, 640]);
    window.key_down("w");
    std::thread::sleep(Duration::from_secs(4));
    window.key_up("w");
    std::thread::sleep(Duration::from_millis(500));
    window.quit(log)
}

/// The log starts standing, W steered forward, the body walked forward, one tick per control
/// step in order.
fn check_walked_forward(log: &LogReader) {
    let forward: Vec<f32> = log
        .commands()
        .map(|c| c.unwrap().message.steering.unwrap_or_default().forward)
        .collect();
    assert!(
        forward.first() == Some(&0.0),
        "starts standing: {forward:?}"
    );
    assert!(forward.contains(&1.0), "W steered forward: {forward:?}");
    let ticks: Vec<_> = log.ticks().map(|t| t.unwrap()).collect();
    assert!(ticks.len() > 300, "{} ticks", ticks.len());
    let x = |t: &TickRecord| t.body_state.pose.unwrap().position.unwrap().x;
    let x0 = x(&ticks[0]);
    let x1 = x(&ticks[ticks.len() - 1]);
    // The planned walk's top speed is 0.013 m/s (the core README's "Planner").
    assert!(x1 - x0 > 0.01, "the body moved forward: {x0} -> {x1}");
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
fn on_the_physics_keys_walk_and_push_the_true_robot_and_the_log_holds_what_it_did() {
    let (_xvfb, display) = start_xvfb();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("physics.mcap");
    let window = Window::open(&display, &["--physics"], &path, [1024, 640]);
    window.key_down("w");
    std::thread::sleep(Duration::from_secs(4));
    window.key_up("w");
    std::thread::sleep(Duration::from_millis(500));
    window.key("p");
    std::thread::sleep(Duration::from_millis(1000));
    let log = window.quit(&path);
    check_walked_forward(&log);
    let states: Vec<quadwalk_log::proto::PhysicsState> = log
        .messages(quadwalk_log::channels::PHYSICS_STATE)
        .map(|m| m.unwrap().message)
        .collect();
    assert_eq!(states.len(), log.ticks().count(), "one state a tick");
    let position = |s: &quadwalk_log::proto::PhysicsState| s.pose.unwrap().position.unwrap();
    let (first, last) = (position(&states[0]), position(&states[states.len() - 1]));
    assert!(
        last.x - first.x > 0.01,
        "the true body walked: {first:?} -> {last:?}"
    );
    // P: the body was pushed to its left (+y) at 0.36 m/s or so.
    let fastest_left = states
        .iter()
        .map(|s| s.linear_velocity.unwrap().y)
        .fold(f32::MIN, f32::max);
    assert!(fastest_left > 0.15, "pushed: {fastest_left} m/s");
    // The verdict, once, as the window closed.
    let verdicts: Vec<quadwalk_log::proto::Verdict> = log
        .messages(quadwalk_log::channels::PHYSICS_VERDICT)
        .map(|m| m.unwrap().message)
        .collect();
    assert_eq!(verdicts.len(), 1);
    assert!(
        verdicts[0].summary.contains("odometry"),
        "{:?}",
        verdicts[0]
    );
}

#[test]
#[ignore = "needs Xvfb, xdotool and a Vulkan driver: `cargo xtask test` runs it"]
fn keys_steer_the_virtual_robot_and_the_log_shows_what_the_robot_did() {
    let live = live();
    let log = hold_w_then_quit(
        &live.display,
        &["--serial", &live.port],
        &live.dir.path().join("robot.mcap"),
    );
    check_walked_forward(&log);
    // The robot walked (its own odometry, which the log holds) and stood again after Esc
    // (the window sends a stand command as it closes; the last steps take up to a cycle of the
    // planned walk, 3.7 s).
    std::thread::sleep(Duration::from_millis(4000));
    let status = live.robot.stop().unwrap();
    assert_eq!(status.rejected_frames, 0);
    assert_eq!(status.tick.state, quadwalk_core::BodyState::Standing);
    let x = status.tick.world_from_body.translation.vector.x;
    assert!(x > 0.01, "the robot moved {x} m");
}

#[test]
#[ignore = "needs Xvfb, xdotool and a Vulkan driver: `cargo xtask test` runs it"]
fn tab_never_takes_the_keyboard_from_the_robot() {
    let (_xvfb, display) = start_xvfb();
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("tab.mcap");
    let window = Window::open(&display, &[], &log, [1024, 640]);
    // Tab hides and shows the HUD; egui would move its focus to the log button.
    window.key("Tab");
    std::thread::sleep(Duration::from_millis(300));
    window.key("Tab");
    std::thread::sleep(Duration::from_millis(300));
    window.key_down("w");
    std::thread::sleep(Duration::from_millis(1500));
    window.key("2");
    std::thread::sleep(Duration::from_millis(1500));
    window.key("space");
    std::thread::sleep(Duration::from_millis(1500));
    window.key_up("w");
    // One Esc quits (none is spent on a focus).
    let log = window.quit(&log);

    let commands: Vec<_> = log.commands().map(|c| c.unwrap()).collect();
    let walked = commands
        .iter()
        .find(|c| c.message.steering.unwrap_or_default().forward == 1.0)
        .expect("W reached the robot after Tab");
    let trotted = commands
        .iter()
        .find(|c| c.message.gait == "trot" && c.message.steering.unwrap_or_default().forward == 1.0)
        .expect("the gait key reached the robot after Tab");
    let stood = commands
        .iter()
        .find(|c| c.message.mode == "stand")
        .expect("Space stopped the robot");
    assert!(walked.time_ns <= trotted.time_ns && trotted.time_ns < stood.time_ns);
    assert_eq!(stood.message.steering.unwrap_or_default().forward, 0.0);
    // Space did not toggle the log: it runs on to the end.
    let last = log.ticks().last().unwrap().unwrap();
    let end_s = last.joint_commands.tick as f64 / 100.0;
    let stood_s = stood.time_ns as f64 / 1e9;
    assert!(
        end_s > stood_s + 1.0,
        "the log stopped at {end_s} s, Space at {stood_s} s"
    );
}

#[test]
#[ignore = "needs Xvfb, xdotool and a Vulkan driver: `cargo xtask test` runs it"]
fn clicks_without_pointer_motion_calibrate_a_servo_and_save_it() {
    use quadwalk_core::{Joint, LegId};
    let live = live();
    let files = live.dir.path().join("robot");
    std::fs::create_dir(&files).unwrap();
    let toml = files.join(quadwalk_model::CALIBRATION_FILE);
    std::fs::write(&toml, quadwalk_model::DEFAULT_CALIBRATION).unwrap();
    std::fs::write(
        files.join(quadwalk_model::URDF_FILE),
        quadwalk_model::DEFAULT_URDF,
    )
    .unwrap();
    let log = live.dir.path().join("calibrate.mcap");
    let robot_dir = files.display().to_string();
    let window = Window::open(
        &live.display,
        &["--serial", &live.port, "--robot", &robot_dir],
        &log,
        [1280, 720],
    );
    window.click("calibrate servos");
    // A click on the slider's track sets its value there (a quarter of the way: ~67°).
    let label = window.reveal("servo °");
    let slider = window
        .widgets()
        .into_iter()
        .find(|w| w.role == "Slider" && w.rect[1] < label.rect[3] && label.rect[1] < w.rect[3])
        .expect("the servo slider beside its label");
    let [x0, y0, x1, y1] = slider.rect;
    window.click_at(
        ((x0 + (x1 - x0) * 0.25) as i32, ((y0 + y1) / 2.0) as i32),
        Duration::from_millis(200),
    );
    window.click("move this servo");
    window.click("= home");
    window.click("save");
    let t0 = Instant::now();
    while std::fs::read_to_string(&toml).unwrap() == quadwalk_model::DEFAULT_CALIBRATION {
        assert!(t0.elapsed() < Duration::from_secs(5), "save wrote nothing");
        std::thread::sleep(Duration::from_millis(100));
    }
    let _ = window.quit(&log);
    let status = live.robot.stop().unwrap();

    let saved = quadwalk_model::Robot::load(&files).unwrap();
    let before = quadwalk_core::RobotConfig::SEED.servos[LegId::LeftFront.index()];
    let after = saved.config.servos[LegId::LeftFront.index()];
    let home = after[Joint::Coax.index()].home_deg;
    assert!(
        (40.0..100.0).contains(&home),
        "the slider's value was saved as home: {home}"
    );
    // Only that number changed.
    let mut expected = before;
    expected[Joint::Coax.index()].home_deg = home;
    assert_eq!(after, expected);
    // The servo moved there on the robot ("move this servo" reached it).
    assert_eq!(status.rejected_frames, 0);
}

#[test]
#[ignore = "needs Xvfb, xdotool and a Vulkan driver: `cargo xtask test` runs it"]
fn the_hud_is_readable_at_1280x720() {
    let live = live();
    let log = live.dir.path().join("hud.mcap");
    let window = Window::open(&live.display, &["--serial", &live.port], &log, [1280, 720]);
    window.key_down("w");
    std::thread::sleep(Duration::from_secs(2));
    window.key_up("w");
    std::thread::sleep(Duration::from_millis(500));
    let widgets = window.widgets();
    if let Ok(path) = std::env::var("QUADWALK_X11_SCREENSHOT") {
        window.xdotool(&["mousemove", "--window", &window.id, "1270", "10"]);
        let _ = Command::new("import")
            .args(["-window", "root", &path])
            .env("DISPLAY", &window.display)
            .status();
    }
    let _ = window.quit(&log);
    live.robot.stop().unwrap();

    let names: Vec<&str> = widgets.iter().map(|w| w.name.as_str()).collect();
    // The left panel is PANEL_WIDTH points wide (1 pixel per point under Xvfb): nothing in it
    // runs past its edge, where it would be cut off. (It scrolls: rows below the window are
    // not cut, only further down.) Nothing at all runs past the window's right edge.
    let panel_right = quadwalk_viewer::ui::hud::PANEL_WIDTH;
    for w in &widgets {
        let [x0, y0, x1, _] = w.rect;
        assert!(
            x0 >= 0.0 && y0 >= 0.0 && x1 <= 1280.0,
            "off the window: {w:?}"
        );
        if x0 < panel_right {
            assert!(x1 <= panel_right, "cut off at the panel's edge: {w:?}");
        }
    }
    // Everything the HUD promises is there.
    for wanted in [
        "steps lost",
        "walk trot pace canter jack-sparrow bound",
        "drag: orbit, right drag: pan, wheel: zoom",
    ] {
        assert!(
            names.iter().any(|n| n.contains(wanted)),
            "no {wanted:?} in {names:?}"
        );
    }
    let gpu = widgets
        .iter()
        .find(|w| w.name == "gpu")
        .expect("the gpu row");
    assert!(
        widgets
            .iter()
            .any(|w| w.rect[1] >= gpu.rect[1] - 1.0 && w.rect[0] > gpu.rect[2] && w.name.len() > 3),
        "the GPU's name beside its key: {names:?}"
    );
    // The legend names all twelve joints and hides no data: it is beside the plots.
    let plots: Vec<&Widget> = widgets.iter().filter(|w| w.role == "Figure").collect();
    assert_eq!(plots.len(), 2, "{widgets:?}");
    for leg in quadwalk_core::LegId::ALL {
        for joint in quadwalk_core::Joint::ALL {
            let name = leg.joint_name(joint);
            let entry = widgets
                .iter()
                .find(|w| w.name == name)
                .unwrap_or_else(|| panic!("no legend entry {name}: {names:?}"));
            let [x0, y0, x1, y1] = entry.rect;
            assert!(y1 <= 720.0, "legend entry below the window: {entry:?}");
            for plot in &plots {
                let [px0, py0, px1, py1] = plot.rect;
                let overlap = x0 < px1 && px0 < x1 && y0 < py1 && py0 < y1;
                assert!(!overlap, "{entry:?} covers {plot:?}");
            }
        }
    }
}
