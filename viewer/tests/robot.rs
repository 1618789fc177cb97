//! Live mode against the virtual robot (`quadwalk-virtual`: the robot application on a
//! simulated servo bus, in real time): a script played on the robot over its pseudo-terminal
//! gives the same log as the host run of the script, even with an earlier host's frames still
//! in the port; the link reconnects after the robot goes away; a window's log across a robot
//! reboot never goes back in time; a port that is not there, or a script the robot cannot
//! run, fails at once with exit code 2; SIGTERM finishes the log. Plain `cargo test`: no GPU,
//! no display, no hardware.
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests: a failed unwrap is a failed test

use quadwalk_link::{Phase, Report, Request};
use quadwalk_log::LogReader;
use quadwalk_viewer::logio::{LogRobot, LogSession};
use quadwalk_viewer::sources::link::{LinkEvent, Port, RobotLink};
use quadwalk_viewer::sources::robot::RobotSession;
use quadwalk_virtual::{Options, Transport, VirtualRobot};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

const SCRIPT: &str = include_str!("data/robot-walk.toml");

const VIEWER: &str = env!("CARGO_BIN_EXE_quadwalk-viewer");

fn viewer(args: &[&str]) -> String {
    let out = Command::new(VIEWER)
        .args(args)
        .output()
        .expect("the viewer runs");
    assert!(
        out.status.success(),
        "quadwalk-viewer {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn run_script(script: &Path, mcap: &Path, serial: Option<&str>) -> String {
    viewer(
        &script_args(script, mcap, serial)
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>(),
    )
}

fn script_args(script: &Path, mcap: &Path, serial: Option<&str>) -> Vec<String> {
    let mut args = vec![
        "--headless".to_owned(),
        "--script".to_owned(),
        script.display().to_string(),
        "--mcap".to_owned(),
        mcap.display().to_string(),
    ];
    if let Some(port) = serial {
        args.extend(["--serial".to_owned(), port.to_owned()]);
    }
    args
}

/// Writes `text` as the script `name` in `dir`.
fn write_script(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// The test script with `[settings]` equal to the default robot's: such a script runs on it.
fn script_with_the_robots_settings() -> String {
    let gait = quadwalk_model::Robot::default_robot().config.gait;
    SCRIPT.replacen(
        "[[command]]",
        &format!(
            "[settings]\nstride_m = {}\ncom_compensation = {}\n[[command]]",
            gait.stride_m, gait.com_compensation
        ),
        1,
    )
}

#[test]
fn a_script_on_the_virtual_robot_logs_what_the_host_run_logs() {
    let dir = tempfile::tempdir().unwrap();
    let script = write_script(dir.path(), "walk.toml", &script_with_the_robots_settings());
    let host = dir.path().join("host.mcap");
    let on_robot = dir.path().join("robot.mcap");
    run_script(&script, &host, None);

    let robot = VirtualRobot::spawn(Options {
        transport: Transport::Pty { link: None },
        ..Options::default()
    })
    .unwrap();
    let port = robot.endpoint().port_name();
    // An earlier host walked the robot, asked for telemetry and left: the robot stood again
    // (away from where it started) and went on writing telemetry into the pseudo-terminal,
    // and the next host finds those old frames first (steps long past).
    {
        let mut earlier = RobotLink::connect(Port::parse(&port));
        wait_for(&mut earlier, "ready telemetry", ready_telemetry);
        earlier.send(Request::Telemetry { every: 1 });
        for _ in 0..20 {
            earlier.send(Request::Command {
                command: quadwalk_core::Command::walk(1.0, 0.3),
                at_step: None,
            });
            std::thread::sleep(Duration::from_millis(50));
        }
    }
    std::thread::sleep(Duration::from_millis(1500));
    let before = robot.status().tick.world_from_body.translation.vector;
    assert!(
        before.xy().norm() > 0.02,
        "the earlier host walked it: {before:?}"
    );
    let said = run_script(&script, &on_robot, Some(&port));
    assert!(said.contains("ran 400 ticks"), "{said}");
    assert!(said.contains(", 0 telemetry steps lost;"), "{said}");
    let status = robot.stop().unwrap();
    assert_eq!(status.rejected_frames, 0);

    let (a, b) = (
        LogReader::open(&host).unwrap(),
        LogReader::open(&on_robot).unwrap(),
    );
    let ticks_a: Vec<_> = a.ticks().map(Result::unwrap).collect();
    let ticks_b: Vec<_> = b.ticks().map(Result::unwrap).collect();
    // The log starts at the script's first tick.
    assert_eq!(ticks_b[0].joint_commands.tick, 1);
    assert_eq!(ticks_b[0].time_ns, 10_000_000);
    assert_eq!(ticks_a.len(), 400);
    assert_eq!(ticks_b.len(), 400);
    for (i, (x, y)) in ticks_a.iter().zip(&ticks_b).enumerate() {
        assert_eq!(x, y, "tick {i} differs");
    }
    let commands_a: Vec<_> = a.commands().map(Result::unwrap).collect();
    let commands_b: Vec<_> = b.commands().map(Result::unwrap).collect();
    assert_eq!(commands_a.len(), 4);
    assert_eq!(commands_a, commands_b);
    let tf_a: Vec<_> = a.transforms().map(Result::unwrap).collect();
    let tf_b: Vec<_> = b.transforms().map(Result::unwrap).collect();
    assert_eq!(tf_a.len(), 400);
    assert_eq!(tf_a, tf_b);
    // The robot walked: the logs are not trivially equal.
    let moved = ticks_b
        .last()
        .unwrap()
        .body_state
        .pose
        .unwrap()
        .position
        .unwrap();
    assert!(moved.x > 0.02, "the body moved {moved:?}");
}

/// The robot application on the physics (`quadwalk-virtual --physics`), played the script over
/// the link, commands what the direct run on the physics (`--headless --physics`) commands,
/// message for message: the physics under it changes nothing the core sends (the core runs
/// open loop), and both simulated robots walk the script upright. What the physics measured is
/// not on the link; the two physical robots differ by the virtual robot's boot (limp, then
/// standing up, then standing until the host came).
#[test]
fn a_script_on_the_virtual_robot_on_the_physics_commands_what_the_direct_physics_run_does() {
    let dir = tempfile::tempdir().unwrap();
    let script = write_script(dir.path(), "walk.toml", &script_with_the_robots_settings());
    let direct = dir.path().join("direct.mcap");
    let on_robot = dir.path().join("robot.mcap");
    let mut args = script_args(&script, &direct, None);
    // Open loop, both: with the IMU each run's balance answers its own robot's attitude, and
    // the two robots got up differently (the virtual one boots limp and stands up).
    args.extend(["--physics".to_owned(), "--no-imu".to_owned()]);
    let said = viewer(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(said.contains("physics: upright for 4.0 s"), "{said}");

    let files = quadwalk_model::Robot::default_robot();
    let robot = VirtualRobot::spawn(Options {
        transport: Transport::Pty { link: None },
        physics: Some(quadwalk_virtual::PhysicsOptions {
            robot: files,
            params: quadwalk_physics::PhysicsParams::default(),
            imu: false,
        }),
        ..Options::default()
    })
    .unwrap();
    let said = run_script(&script, &on_robot, Some(&robot.endpoint().port_name()));
    assert!(said.contains("ran 400 ticks"), "{said}");
    let status = robot.stop().unwrap();
    let physics = status.physics.unwrap();
    assert!(physics.verdict.upright(), "{}", physics.verdict);

    let (a, b) = (
        LogReader::open(&direct).unwrap(),
        LogReader::open(&on_robot).unwrap(),
    );
    let ticks_a: Vec<_> = a.ticks().map(Result::unwrap).collect();
    let ticks_b: Vec<_> = b.ticks().map(Result::unwrap).collect();
    assert_eq!(ticks_a.len(), 400);
    assert_eq!(ticks_a, ticks_b);
    let commands_a: Vec<_> = a.commands().map(Result::unwrap).collect();
    let commands_b: Vec<_> = b.commands().map(Result::unwrap).collect();
    assert_eq!(commands_a, commands_b);
    // Only the direct run has the physics channels.
    assert_eq!(
        a.messages::<Vec<u8>>(quadwalk_log::channels::PHYSICS_STATE)
            .count(),
        400
    );
    assert!(
        b.channel(quadwalk_log::channels::PHYSICS_STATE.topic)
            .is_none()
    );
}

/// Waits for the first event `wanted` accepts.
fn wait_for(link: &mut RobotLink, what: &str, wanted: impl Fn(&LinkEvent) -> bool) {
    let until = Instant::now() + Duration::from_secs(20);
    while Instant::now() < until {
        if link
            .wait(Duration::from_millis(100))
            .is_some_and(|e| wanted(&e))
        {
            return;
        }
    }
    panic!("no {what} within 20 s");
}

fn ready_telemetry(e: &LinkEvent) -> bool {
    matches!(e, LinkEvent::Report(Report::Telemetry(t)) if t.phase == Phase::Ready)
}

#[test]
fn the_link_reconnects_when_the_robot_comes_back() {
    let tcp = |addr| Options {
        transport: Transport::Tcp(addr),
        ..Options::default()
    };
    let robot = VirtualRobot::spawn(tcp("127.0.0.1:0".parse().unwrap())).unwrap();
    let quadwalk_virtual::Endpoint::Tcp(addr) = robot.endpoint().clone() else {
        panic!("a TCP endpoint");
    };
    let mut link = RobotLink::connect(Port::parse(&format!("tcp:{addr}")));
    wait_for(&mut link, "connection", |e| *e == LinkEvent::Connected);
    wait_for(&mut link, "ready telemetry", ready_telemetry);
    // Unplug: the robot goes away, the link says so and keeps trying.
    robot.stop().unwrap();
    wait_for(&mut link, "disconnect", |e| {
        matches!(e, LinkEvent::Disconnected(_))
    });
    // Plug back in (a new robot on the same port): telemetry resumes on the same link.
    let robot = VirtualRobot::spawn(tcp(addr)).unwrap();
    wait_for(&mut link, "reconnection", |e| *e == LinkEvent::Connected);
    wait_for(
        &mut link,
        "ready telemetry after reconnecting",
        ready_telemetry,
    );
    robot.stop().unwrap();
}

#[test]
fn calibration_moves_one_servo_on_the_robot_and_saves_what_was_found() {
    use quadwalk_core::{Joint, LegId};
    use quadwalk_viewer::sources::robot::calibration::{Calibration, Field};
    let robot = VirtualRobot::spawn(Options::default()).unwrap();
    let mut link = RobotLink::connect(Port::parse(&robot.endpoint().port_name()));
    wait_for(&mut link, "ready telemetry", ready_telemetry);

    // The panel: pick the left rear femur, move it to 150°, then 161.5°.
    let mut calibration = Calibration::default();
    (calibration.leg, calibration.joint) = (LegId::LeftRear, Joint::Femur);
    assert_eq!(
        calibration.move_to_send(),
        None,
        "nothing moves until asked"
    );
    calibration.moving = true;
    let servo =
        quadwalk_core::RobotConfig::SEED.servos[LegId::LeftRear.index()][Joint::Femur.index()];
    for deg in [150.0, 161.5] {
        calibration.servo_deg = deg;
        let request = calibration.move_to_send().expect("a move");
        assert_eq!(calibration.move_to_send(), None, "sent once");
        link.send(request);
        wait_for(&mut link, "the moved servo in the telemetry", |e| {
            matches!(e, LinkEvent::Report(Report::Telemetry(t))
                if t.phase == Phase::Calibrating
                    && t.tick.joint(LegId::LeftRear, Joint::Femur).pulse_ticks == servo.ticks(deg))
        });
    }
    calibration.set(Field::Zero);
    calibration.servo_deg = 20.0;
    calibration.set(Field::Min);
    robot.stop().unwrap();

    // Saved into a copy of the robot's files: only those two numbers change.
    let dir = tempfile::tempdir().unwrap();
    let toml = dir.path().join(quadwalk_model::CALIBRATION_FILE);
    std::fs::write(&toml, quadwalk_model::DEFAULT_CALIBRATION).unwrap();
    std::fs::write(
        dir.path().join(quadwalk_model::URDF_FILE),
        quadwalk_model::DEFAULT_URDF,
    )
    .unwrap();
    calibration
        .save(&toml, quadwalk_model::DEFAULT_URDF)
        .unwrap();
    let saved = quadwalk_model::Robot::load(dir.path()).unwrap();
    let femur = saved.config.servos[LegId::LeftRear.index()][Joint::Femur.index()];
    assert_eq!((femur.zero_deg, femur.min_deg), (161.5, 20.0));
    assert_eq!(femur.max_deg, servo.max_deg);
    assert_eq!(femur.home_deg, servo.home_deg);
}

fn tcp_robot(addr: std::net::SocketAddr) -> VirtualRobot {
    VirtualRobot::spawn(Options {
        transport: Transport::Tcp(addr),
        ..Options::default()
    })
    .unwrap()
}

/// Runs the window's robot loop (`RobotSession::update_logged`, as the robot source does:
/// every telemetry frame into the log at the robot's time, the events before the next tick)
/// until `ticks` telemetry frames came after the first one `begins` accepts.
fn log_like_the_window(
    session: &mut RobotSession,
    log: &mut LogSession,
    ticks: usize,
    begins: impl Fn(&quadwalk_link::Telemetry) -> bool,
) {
    let until = Instant::now() + Duration::from_secs(20);
    let mut seen = 0;
    while seen < ticks {
        assert!(
            Instant::now() < until,
            "{seen} of {ticks} ticks within 20 s"
        );
        session
            .update_logged(Instant::now(), &quadwalk_core::Command::STAND, log, |t| {
                if seen > 0 || begins(t) {
                    seen += 1;
                }
            })
            .unwrap();
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn a_window_log_across_a_robot_reboot_never_goes_back_in_time() {
    let robot = tcp_robot("127.0.0.1:0".parse().unwrap());
    let quadwalk_virtual::Endpoint::Tcp(addr) = robot.endpoint().clone() else {
        panic!("a TCP endpoint");
    };
    let default = quadwalk_model::Robot::default_robot();
    let dir = tempfile::tempdir().unwrap();
    let mut log = LogSession::new(
        LogRobot {
            name: default.name.clone(),
            urdf: default.urdf.clone(),
            calibration: default.calibration.clone(),
        },
        default.config,
        dir.path().to_owned(),
        Some(dir.path().join("first.mcap")),
    );
    log.start().unwrap();
    let mut session =
        RobotSession::connect(Port::parse(&format!("tcp:{addr}")), &default.config).unwrap();
    // A second of the robot's life, then it reboots (a new robot on the port: its clock and
    // steps start again from zero) while the window keeps logging.
    log_like_the_window(&mut session, &mut log, 100, |_| true);
    let before = session.telemetry().unwrap().time_us;
    robot.stop().unwrap();
    let robot = tcp_robot(addr);
    log_like_the_window(&mut session, &mut log, 50, |t| t.time_us < before);
    log.stop().unwrap();
    robot.stop().unwrap();

    let mut files: Vec<PathBuf> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort_by_key(|p| p != &dir.path().join("first.mcap"));
    assert_eq!(files.len(), 2, "one log per robot session: {files:?}");
    let times: Vec<Vec<u64>> = files
        .iter()
        .map(|f| {
            let reader = LogReader::open(f).unwrap();
            assert!(reader.is_complete(), "{}", f.display());
            reader.ticks().map(|t| t.unwrap().time_ns).collect()
        })
        .collect();
    for (file, t) in files.iter().zip(&times) {
        assert!(
            t.windows(2).all(|w| w[0] < w[1]),
            "{}: the time goes back",
            file.display()
        );
    }
    assert!(times[0].len() >= 100 && times[1].len() >= 50);
    assert!(
        times[1][0] < times[0][times[0].len() - 1],
        "the second log begins at the rebooted robot's clock"
    );

    // /events tells the story, each event at the time of the tick after it: the first file
    // has the connection, the second the lost link and the connection to the new robot (which
    // booted before the viewer could hear it).
    let events: Vec<Vec<(u64, String)>> = files
        .iter()
        .map(|f| {
            let reader = LogReader::open(f).unwrap();
            reader
                .events()
                .map(|e| {
                    let e = e.unwrap();
                    let text = format!("{}: {}", e.message.name, e.message.message);
                    (e.time_ns, text)
                })
                .collect()
        })
        .collect();
    assert!(
        events[0]
            .iter()
            .any(|(_, e)| e.starts_with("link: connected to tcp:")),
        "{events:?}"
    );
    let texts: Vec<&str> = events[1].iter().map(|(_, e)| e.as_str()).collect();
    assert!(
        texts.len() == 2
            && texts[0].starts_with("link: disconnected")
            && texts[1].starts_with("link: connected to tcp:"),
        "{events:?}"
    );
    for (file, (t, e)) in events
        .iter()
        .enumerate()
        .flat_map(|(i, es)| es.iter().map(move |e| (i, e)))
    {
        assert!(times[file].contains(t), "{e} at {t} ns is no tick's time");
    }
}

fn fails_with_usage(args: &[String], expected: &str) {
    let out: Output = Command::new(VIEWER).args(args).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
    assert_eq!(stderr.lines().count(), 1, "{args:?}: {stderr}");
    assert!(stderr.contains(expected), "{args:?}: {stderr}");
}

#[test]
fn a_port_that_is_not_there_fails_at_once_with_exit_code_2() {
    let dir = tempfile::tempdir().unwrap();
    let script = write_script(dir.path(), "walk.toml", SCRIPT);
    let mcap = dir.path().join("out.mcap");
    let nowhere = dir.path().join("ttyNONE").display().to_string();
    let expected = format!("--serial {nowhere}: no such port");
    // A scripted run, and the window (which fails before it opens: no display needed).
    fails_with_usage(&script_args(&script, &mcap, Some(&nowhere)), &expected);
    fails_with_usage(&["--serial".to_owned(), nowhere.clone()], &expected);
    assert!(!mcap.exists(), "no log without a robot");
}

#[test]
fn a_script_whose_settings_differ_from_the_robots_is_refused_with_exit_code_2() {
    let robot = VirtualRobot::spawn(Options::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let with_settings = SCRIPT.replacen(
        "[[command]]",
        "[settings]\nstance_fraction = 0.9\n[[command]]",
        1,
    );
    let script = write_script(dir.path(), "walk.toml", &with_settings);
    let robots = quadwalk_model::Robot::default_robot()
        .config
        .gait
        .stance_fraction;
    let line = SCRIPT.lines().position(|l| l == "[[command]]").unwrap() + 2;
    fails_with_usage(
        &script_args(
            &script,
            &dir.path().join("out.mcap"),
            Some(&robot.endpoint().port_name()),
        ),
        &format!(
            "walk.toml:{line}: settings.stance_fraction = 0.9 differs from the robot's {robots}: a script's [settings] cannot be sent to a robot"
        ),
    );
    robot.stop().unwrap();
}

#[test]
fn sigterm_finishes_the_log_of_a_script_on_the_robot() {
    let robot = VirtualRobot::spawn(Options::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let long = SCRIPT.replacen("duration = 4.0", "duration = 600.0", 1);
    let script = write_script(dir.path(), "long.toml", &long);
    let mcap = dir.path().join("robot.mcap");
    let child = Command::new(VIEWER)
        .args(script_args(
            &script,
            &mcap,
            Some(&robot.endpoint().port_name()),
        ))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Logging: the recorder flushes a chunk every second of recorded time.
    let until = Instant::now() + Duration::from_secs(30);
    while std::fs::metadata(&mcap).map_or(0, |m| m.len()) < 20_000 {
        assert!(Instant::now() < until, "no log written within 30 s");
        std::thread::sleep(Duration::from_millis(50));
    }
    let killed = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let out = child.wait_with_output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let reader = LogReader::open(&mcap).unwrap();
    assert!(reader.is_complete(), "the log has its summary and footer");
    let ticks: Vec<u64> = reader
        .ticks()
        .map(|t| t.unwrap().joint_commands.tick)
        .collect();
    assert!(ticks.len() >= 100, "{} ticks", ticks.len());
    assert!(ticks.iter().copied().eq(1..=ticks.len() as u64));
    robot.stop().unwrap();
}
