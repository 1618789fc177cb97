//! The unchanged robot application on the physics (`--physics`): it boots with the board's
//! outputs off (the servos limp), stands the simulated robot up, walks it over the link, and
//! the verdict follows what the physics measured.
#![allow(clippy::unwrap_used)]

mod common;

use common::{Client, SETTINGS, boot_stand, walk};
use quadwalk_core::BodyState;
use quadwalk_link::{Action, Report, Request};
use quadwalk_physics::PhysicsParams;
use quadwalk_virtual::{Options, PhysicsOptions, Transport, VirtualRobot};
use std::time::Duration;

/// The default robot's application on the physics of `params`, with or without the IMU.
fn on_physics(params: PhysicsParams, imu: bool) -> VirtualRobot {
    let files = quadwalk_model::Robot::default_robot();
    VirtualRobot::spawn(Options {
        robot: files.config,
        settings: SETTINGS,
        transport: Transport::Pty { link: None },
        physics: Some(PhysicsOptions {
            robot: files,
            params,
            imu,
        }),
        ..Options::default()
    })
    .unwrap()
}

#[test]
fn the_robot_application_stands_and_walks_the_simulated_robot() {
    let robot = on_physics(PhysicsParams::default(), true);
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
    // The planned walk's top speed is 0.013 m/s (the core README's "Planner").
    assert!(moved > 0.02, "the simulated robot walked {moved} m");
    assert!(walked.verdict.upright(), "{}", walked.verdict);
    assert!(
        walked.verdict.odometry_distance_m() > 0.03,
        "{}",
        walked.verdict
    );
}

/// The robot application standing on a 10° slope: with the simulated IMU handed in it levels
/// the body; without one it stands as the slope tilts it, and says it has no IMU.
#[test]
fn on_a_slope_the_robot_application_levels_the_body_from_the_imu() {
    let params = PhysicsParams::on_slope(10f32.to_radians(), 0.0);
    let mut tilts = Vec::new();
    for imu in [true, false] {
        let robot = on_physics(params, imu);
        let mut host = Client::connect(robot.endpoint());
        host.wait_ready();
        host.collect_for(Duration::from_millis(2000));
        let last = *host.telemetry().last().unwrap();
        let status = robot.stop().unwrap();
        assert_eq!(status.imu, last.imu_status);
        let physics = status.physics.unwrap();
        tilts.push(physics.state.tilt_rad().to_degrees());
        if imu {
            assert_eq!(last.imu_status, quadwalk_link::ImuStatus::Ok);
            assert!(last.imu.is_some() && last.tick.measurement.is_some());
            // Nose up on the slope: the levelling pitches the body forward.
            assert!(
                last.tick.levelling_rad.y > 0.1,
                "{:?}",
                last.tick.levelling_rad
            );
        } else {
            assert_eq!(last.imu_status, quadwalk_link::ImuStatus::Absent);
            assert!(last.tick.measurement.is_none());
            assert_eq!(last.tick.levelling_rad, quadwalk_core::Vector2::zeros());
        }
    }
    assert!(tilts[0] < 3.0, "levelled: {tilts:?}°");
    assert!(tilts[1] > 8.0, "open loop: {tilts:?}°");
}

/// Walked with the IMU on flat ground, then standing: the levelling leaves the attitude
/// estimate's walking error (about 1°, within its deadband) alone, so the robot stands in the
/// walking position again and takes a script's [`Action::ResetBody`] (which it refused after a
/// walk while the levelling held a correction of about 0.5°).
#[test]
fn after_a_walk_with_the_imu_the_robot_stands_level_and_takes_a_reset() {
    let robot = on_physics(PhysicsParams::default(), true);
    let mut host = Client::connect(robot.endpoint());
    host.wait_ready();
    for _ in 0..120 {
        host.send(Request::Command {
            command: walk(1.0, 0.3),
            at_step: None,
        });
        host.collect_for(Duration::from_millis(50));
    }
    // The walk ends its cycle (up to 3.65 s at the planned walk's top speed) and the COM
    // shift settles; then a second of standing still.
    let mut standing_since = None;
    for k in 0..400 {
        host.send(Request::Command {
            command: boot_stand(),
            at_step: None,
        });
        host.collect_for(Duration::from_millis(50));
        let standing = host.telemetry().last().unwrap().tick.state == BodyState::Standing;
        standing_since = standing.then(|| standing_since.unwrap_or(k));
        if standing_since.is_some_and(|s| k >= s + 20) {
            break;
        }
    }
    assert!(standing_since.is_some(), "never stood still");
    let last = *host.telemetry().last().unwrap();
    assert_eq!(last.tick.levelling_rad, quadwalk_core::Vector2::zeros());
    let seq = host.send(Request::Action(Action::ResetBody));
    let answer = host.answer(seq);
    let physics = robot.stop().unwrap().physics.unwrap();
    assert!(physics.verdict.upright(), "{}", physics.verdict);
    // It walked (the reset starts the odometry over: the walk's is the last report's).
    let walked = last.tick.world_from_body.translation.vector;
    assert!(walked.norm() > 0.03, "{walked:?}");
    assert!(matches!(answer, Report::Ack { .. }), "{answer:?}");
}
