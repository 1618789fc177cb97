//! The balance on the physics: the core levels the body on slopes, and a fall stops it in the
//! safe crouch. The IMU feedback is the simulated MPU-6050 through the core's attitude filter
//! ([`Trial::set_feedback`]). Short runs for the test command; the whole table (pushes of every
//! size, the steeper slope, longer walks):
//! `cargo run --release -p quadwalk-physics --example balance`.
#![allow(clippy::unwrap_used)]

use quadwalk_core::{BodyState, Command, Gait, Joint, LegId, inverse_kinematics};
use quadwalk_model::Robot;
use quadwalk_physics::{PhysicsParams, Trial, walking};
use std::f32::consts::FRAC_PI_2;

fn trial(params: PhysicsParams, feedback: bool) -> Trial {
    Trial::settled(&Robot::default_robot(), params, feedback).unwrap()
}

fn slope(deg: f32, direction_rad: f32) -> PhysicsParams {
    PhysicsParams::on_slope(deg.to_radians(), direction_rad)
}

/// Walking up, down and across a 10° slope for 6 s: from 3 s on, the true body's mean
/// attitude (the gait's rocking averaged out) is within 3° of level with the feedback, and
/// follows the slope without it; neither falls.
#[test]
fn levelling_holds_the_body_level_walking_up_down_and_across_a_10_degree_slope() {
    let forward = walking(Gait::Walk, [1.0, 0.0, 0.0], 0.2);
    for (name, deg, direction) in [
        ("up", 10.0, 0.0),
        ("down", -10.0, 0.0),
        ("across", 10.0, FRAC_PI_2),
    ] {
        let mut attitude = [0.0; 2];
        for (i, feedback) in [false, true].into_iter().enumerate() {
            let (verdict, tilt) =
                trial(slope(deg, direction), feedback).run_measuring_tilt(&forward, 6.0, 3.0);
            eprintln!("{name} feedback {feedback}: {tilt:?}; {verdict}");
            assert!(verdict.upright(), "{name} feedback {feedback}: {verdict}");
            attitude[i] = tilt.mean_attitude_tilt_rad.to_degrees();
        }
        assert!(attitude[1] < 3.0, "{name}: levelled to {:.2}°", attitude[1]);
        assert!(attitude[0] > 7.0, "{name}: open loop {:.2}°", attitude[0]);
    }
}

/// A robot that walks down a 10° slope from its first tick never stands still for the filter to
/// align on: it aligns on the mean of its first 2 s of readings (`ALIGN_MOVING_S`), and from
/// 1.5 s after that the body is held level. (The IMU is handed in from 0.5 s on, as the
/// viewer's `--physics` does: the simulation starts the robot level, and it first tips onto the
/// slope.)
#[test]
fn walking_from_the_first_tick_the_filter_aligns_and_the_body_levels() {
    let mut t = Trial::new(
        &Robot::default_robot(),
        slope(-10.0, 0.0),
        100,
        quadwalk_physics::FallRule::default(),
    )
    .unwrap();
    let forward = walking(Gait::Walk, [1.0, 0.0, 0.0], 0.2);
    t.run(&forward, 0.5, false);
    t.set_feedback(true);
    let (verdict, tilt) = t.run_measuring_tilt(&forward, 6.5, 3.5);
    assert!(verdict.upright(), "{verdict}");
    assert!(t.last().measurement.is_some());
    let levelled = tilt.mean_attitude_tilt_rad.to_degrees();
    assert!(levelled < 3.0, "levelled to {levelled:.2}°; {tilt:?}");
}

/// Standing on the slope (from 3 s on) the body is held level to within the levelling's
/// deadband (1.5°) and half a degree more on average, a degree more at worst: the walk's
/// rocking, several degrees even on flat ground, aside.
#[test]
fn standing_on_a_10_degree_slope_the_body_is_level() {
    let deadband = Robot::default_robot().config.balance.level_deadband_rad;
    let (verdict, tilt) =
        trial(slope(10.0, 0.0), true).run_measuring_tilt(&Command::STAND, 6.0, 3.0);
    assert!(verdict.upright(), "{verdict}");
    assert!(
        tilt.mean_attitude_tilt_rad < deadband + 0.5f32.to_radians(),
        "{tilt:?}"
    );
    assert!(tilt.max_rad < deadband + 1f32.to_radians(), "{tilt:?}");
}

/// A 1 N·s push sideways while standing: the robot recovers with and without the feedback
/// (the balance does not step to catch a push; it levels, slowly).
#[test]
fn a_moderate_push_standing_is_recovered_with_and_without_feedback() {
    for feedback in [false, true] {
        let mut t = trial(PhysicsParams::default(), feedback);
        t.run(&Command::STAND, 1.0, true);
        t.rig_mut().physics_mut().push([0.0, 1.0, 0.0]);
        let v = t.run(&Command::STAND, 2.0, true);
        assert!(v.upright(), "feedback {feedback}: {v}");
        assert_ne!(t.last().state, BodyState::Fallen);
        assert!(
            t.state().tilt_rad().to_degrees() < 2.0,
            "feedback {feedback}"
        );
    }
}

/// A 2 N·s push topples the standing robot: the core reports the fall within 0.3 s of the
/// push, moves every servo to the safe crouch and, though walking is commanded, takes no
/// further step.
#[test]
fn a_fall_is_reported_within_0_3_s_and_the_robot_crouches_and_stops() {
    let robot = Robot::default_robot();
    let mut t = trial(PhysicsParams::default(), true);
    t.run(&Command::STAND, 1.0, true);
    t.rig_mut().physics_mut().push([0.0, 2.0, 0.0]);
    let walk = walking(Gait::Walk, [1.0, 0.0, 0.0], 0.2);
    let mut fallen_after = None;
    for k in 1..=30 {
        if t.tick(&walk).state == BodyState::Fallen {
            fallen_after = Some(k);
            break;
        }
    }
    let ticks = fallen_after.expect("no fall within 0.3 s of the push");
    eprintln!("fall reported {} ms after the push", ticks * 10);
    // Two seconds more of the walk command: the crouch, held, and no step.
    let mut held = Vec::new();
    for _ in 0..200 {
        let out = *t.tick(&walk);
        assert_eq!(out.state, BodyState::Fallen);
        held.push(out.joints);
    }
    assert!(
        held[100..].windows(2).all(|w| w[0] == w[1]),
        "the servos still move"
    );
    let config = robot.config;
    let crouch = &held[199];
    for leg in LegId::ALL {
        let n = config.neutral_foot(leg);
        let foot = quadwalk_core::Vector3::new(n.x, n.y, -config.balance.crouch_height_m);
        let angles = inverse_kinematics(&config.geometry, leg, &foot).unwrap();
        for joint in Joint::ALL {
            let servo = config.servo(leg, joint);
            let want = servo.command(angles.get(joint)).pulse_ticks;
            let got = crouch[leg.index()][joint.index()].pulse_ticks;
            assert!(
                want.abs_diff(got) <= 1,
                "{leg:?} {joint:?}: {got} ticks, crouch {want}"
            );
        }
    }
}

/// Walking from flat ground onto a 40° slope: the fall is reported within 0.3 s of the true body
/// passing the 23° fall tilt (or before), and the walk stops there. (The planned walk climbs a
/// 25° slope, levelled by the posture's 11.5° and tilted by the rest: `balance falls`.)
#[test]
fn walking_onto_a_40_degree_slope_is_a_fall() {
    let params = PhysicsParams {
        terrain: quadwalk_physics::Terrain {
            feature: quadwalk_physics::Feature::Slope {
                angle_rad: 40f32.to_radians(),
            },
            direction_rad: 0.0,
            start_m: 0.2,
        },
        ..PhysicsParams::default()
    };
    let mut t = trial(params, true);
    let walk = walking(Gait::Walk, [1.0, 0.0, 0.0], 0.2);
    let limit = Robot::default_robot().config.balance.fall_tilt_rad;
    let (mut past_limit, mut fallen) = (None, None);
    for k in 0..4000u32 {
        let out = *t.tick(&walk);
        if past_limit.is_none() && t.state().tilt_rad() > limit {
            past_limit = Some(k);
        }
        if out.state == BodyState::Fallen {
            fallen = Some(k);
            break;
        }
    }
    let fallen = fallen.expect("no fall reported walking onto 40°");
    eprintln!("true tilt past {limit} rad at tick {past_limit:?}, fall reported at tick {fallen}");
    if let Some(past) = past_limit {
        assert!(
            fallen <= past + 30,
            "reported {} ms late",
            (fallen - past) * 10
        );
    }
    // No further step: the state holds for a second of the walk command.
    for _ in 0..100 {
        assert_eq!(t.tick(&walk).state, BodyState::Fallen);
    }
}
