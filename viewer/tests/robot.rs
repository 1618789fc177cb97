//! Live mode against the virtual robot (`quadwalk-virtual`: the robot application on a
//! simulated servo bus, in real time): a script played on the robot over its pseudo-terminal
//! gives the same log as the host run of the script, and the link reconnects after the robot
//! goes away. Plain `cargo test`: no GPU, no display, no hardware.
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests: a failed unwrap is a failed test

use quadwalk_link::{Phase, Report};
use quadwalk_log::LogReader;
use quadwalk_viewer::link::{LinkEvent, Port, RobotLink};
use quadwalk_virtual::{Options, Transport, VirtualRobot};
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

const SCRIPT: &str = include_str!("data/robot-walk.toml");

fn viewer(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_quadwalk-viewer"))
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
    viewer(&args.iter().map(String::as_str).collect::<Vec<_>>())
}

#[test]
fn a_script_on_the_virtual_robot_logs_what_the_host_run_logs() {
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("walk.toml");
    std::fs::write(&script, SCRIPT).unwrap();
    let host = dir.path().join("host.mcap");
    let on_robot = dir.path().join("robot.mcap");
    run_script(&script, &host, None);

    let robot = VirtualRobot::spawn(Options {
        transport: Transport::Pty { link: None },
        ..Options::default()
    })
    .unwrap();
    let port = robot.endpoint().port_name();
    let said = run_script(&script, &on_robot, Some(&port));
    assert!(said.contains("ran 400 ticks"), "{said}");
    let status = robot.stop().unwrap();
    assert_eq!(status.rejected_frames, 0);

    let (a, b) = (
        LogReader::open(&host).unwrap(),
        LogReader::open(&on_robot).unwrap(),
    );
    let ticks_a: Vec<_> = a.ticks().map(Result::unwrap).collect();
    let ticks_b: Vec<_> = b.ticks().map(Result::unwrap).collect();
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
    let moved = ticks_b.last().unwrap().body_state.pose.position;
    assert!(moved[0] > 0.2, "the body moved {moved:?}");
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
    use quadwalk_viewer::remote::{Calibration, Field};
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
