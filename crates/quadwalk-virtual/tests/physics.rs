//! The unchanged robot application on the physics (`--physics`): it boots with the board's
//! outputs off (the servos limp), stands the simulated robot up, walks it over the link, and
//! the verdict follows what the physics measured.
#![allow(clippy::unwrap_used)]

mod common;

use common::{Client, SETTINGS, walk};
use quadwalk_link::Request;
use quadwalk_physics::PhysicsParams;
use quadwalk_virtual::{Options, PhysicsOptions, Transport, VirtualRobot};
use std::time::Duration;

#[test]
fn the_robot_application_stands_and_walks_the_simulated_robot() {
    let files = quadwalk_model::Robot::default_robot();
    let robot = VirtualRobot::spawn(Options {
        robot: files.config,
        settings: SETTINGS,
        transport: Transport::Pty { link: None },
        physics: Some(PhysicsOptions {
            robot: files.clone(),
            params: PhysicsParams::default(),
        }),
        ..Options::default()
    })
    .unwrap();
    let mut host = Client::connect(robot.endpoint());
    host.wait_ready();
    // Ready: the robot stands on its four feet at about the core's height.
    host.collect_for(Duration::from_millis(500));
    let standing = robot.status().physics.unwrap();
    let s = standing.state;
    assert!(s.outputs_enabled);
    assert!(s.feet.iter().all(|f| f.on), "{:?}", s.feet);
    assert!(s.body_up()[2] > 0.99, "{:?}", s.orientation_xyzw);
    assert!((s.position_m[2] - 0.17).abs() < 0.02, "{:?}", s.position_m);
    // Walk forward for 3 s, feeding the watchdog.
    for _ in 0..60 {
        host.send(Request::Command {
            command: walk(1.0, 0.0),
            at_step: None,
        });
        host.collect_for(Duration::from_millis(50));
    }
    let walked = robot.stop().unwrap().physics.unwrap();
    let moved = walked.state.position_m[0] - s.position_m[0];
    assert!(moved > 0.1, "the simulated robot walked {moved} m");
    assert!(walked.verdict.upright(), "{}", walked.verdict);
    assert!(
        walked.verdict.odometry_distance_m() > 0.1,
        "{}",
        walked.verdict
    );
}
