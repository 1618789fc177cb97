//! The simulated robot: standing, determinism, the servo's step response and torque limit.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use quadwalk_core::{Joint, LegId};
use quadwalk_model::Robot;
use quadwalk_model::ServoModel;
use quadwalk_physics::{MeasuredState, Physics, PhysicsParams, stand_pulses};

fn standing() -> Physics {
    Physics::new(&Robot::default_robot(), PhysicsParams::default()).unwrap()
}

fn dist(a: [f32; 3], b: [f32; 3]) -> f32 {
    a.iter()
        .zip(&b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f32>()
        .sqrt()
}

/// Settles for 1 s, then holds the stand pulses for `window_s`: returns the drift of the body
/// over the window and the last state.
fn stand(window_s: f64) -> (f32, MeasuredState) {
    let mut p = standing();
    p.advance(1.0);
    let start = *p.state();
    let mut worst_up = 1.0f32;
    let mut steps = 0;
    while p.state().time_s < 1.0 + window_s - 1e-9 {
        p.advance(0.01);
        steps += 1;
        worst_up = worst_up.min(p.state().body_up()[2]);
        if steps % 100 == 0 {
            assert!(p.state().feet.iter().all(|f| f.on), "{:?}", p.state().feet);
        }
    }
    assert!(worst_up > 0.99, "tilted: up.z {worst_up}");
    (dist(start.position_m, p.state().position_m), *p.state())
}

#[test]
fn standing_carries_the_weight_upright() {
    let (_, s) = stand(2.0);
    // The feet carry the robot's weight: every link's mass in the URDF.
    let physical = Robot::default_robot().physical().unwrap();
    let mass: f64 = physical.links.iter().map(|l| l.inertial.mass_kg).sum();
    let weight = mass as f32 * PhysicsParams::default().gravity_m_s2;
    let total: f32 = s.feet.iter().map(|f| f.normal_force_n).sum();
    assert!(
        (total - weight).abs() < 0.05 * weight,
        "{total} N vs {weight} N"
    );
    // Standing on the feet at about the core's height (foot sphere on the foot point).
    let h = s.position_m[2];
    assert!((h - 0.17).abs() < 0.01, "height {h}");
}

/// No contact creep: held at the stand pulses for a minute (after a second to settle), the
/// body moves less than 5 mm. At rapier's default of one internal PGS iteration it crept 12 mm
/// in 5 s; see `PhysicsParams::pgs_iterations`.
#[test]
fn standing_60_s_drifts_less_than_5_mm() {
    let (drift, _) = stand(60.0);
    assert!(drift < 0.005, "drift {drift} m");
}

#[test]
fn two_runs_are_identical() {
    let run = || {
        let mut p = standing();
        let mut pulses = *p.pulses();
        let mut states = Vec::new();
        for i in 0..100 {
            if i == 20 {
                pulses[1] += 15;
                pulses[4] -= 15;
                p.set_pulses(&pulses);
            }
            p.advance(0.01);
            states.push(*p.state());
        }
        states
    };
    let (a, b) = (run(), run());
    for (x, y) in a.iter().zip(&b) {
        // Bit for bit, NaN-safe.
        assert_eq!(format!("{x:?}"), format!("{y:?}"));
    }
}

#[test]
fn a_step_moves_no_faster_than_the_no_load_speed() {
    // Without gravity, the coax of the left front leg (20 kg·cm) swings through the air.
    let robot = Robot::default_robot();
    let params = PhysicsParams {
        gravity_m_s2: 0.0,
        ..PhysicsParams::default()
    };
    let mut p = Physics::new(&robot, params).unwrap();
    let servo = robot.config.servo(LegId::LeftFront, Joint::Coax);
    let mut pulses = stand_pulses(&robot).unwrap();
    // 30 degrees of horn: lift the left front leg outward.
    let ticks_per_deg = f32::from(servo.pulse_max - servo.pulse_min) / servo.range_deg;
    pulses[usize::from(servo.channel)] -= (30.0 * ticks_per_deg) as u16;
    p.set_pulses(&pulses);
    let limit = ServoModel::SERVO_20KG.no_load_speed_rad_s;
    let mut fastest = 0.0f32;
    for _ in 0..500 {
        p.step();
        let j = p.state().joints[0][0];
        fastest = fastest.max(j.speed_rad_s.abs());
        assert!(j.torque_nm.abs() <= ServoModel::SERVO_20KG.stall_torque_nm + 1e-4);
    }
    let j = p.state().joints[0][0];
    assert!(fastest <= limit * 1.01, "{fastest} rad/s > {limit}");
    assert!(fastest > 0.5 * limit, "the step never sped up: {fastest}");
    assert!(
        (j.angle_rad - j.target_rad).abs() < 2f32.to_radians(),
        "{j:?}"
    );
}

#[test]
fn a_load_beyond_stall_is_not_held() {
    // Forty times gravity: the legs' servos cannot hold the body up.
    let params = PhysicsParams {
        gravity_m_s2: 40.0 * 9.806_65,
        ..PhysicsParams::default()
    };
    let mut p = Physics::new(&Robot::default_robot(), params).unwrap();
    let h0 = p.state().position_m[2];
    let mut saturated = false;
    for _ in 0..300 {
        p.step();
        for leg in p.state().joints {
            for j in leg {
                let stall = ServoModel::SERVO_35KG.stall_torque_nm;
                assert!(j.torque_nm.abs() <= stall + 1e-4);
                saturated |= j.torque_nm.abs() >= ServoModel::SERVO_20KG.stall_torque_nm - 1e-3;
            }
        }
    }
    assert!(saturated);
    let h = p.state().position_m[2];
    assert!(h < h0 - 0.02, "held: {h0} -> {h}");
    // And at 1 g it stands (standing_holds_still).
}

#[test]
fn standing_the_imu_reads_gravity_and_no_rotation_and_the_com_is_inside_the_feet() {
    let mut p = standing();
    p.advance(1.0);
    let (mut accel, mut gyro) = ([0.0f32; 3], [0.0f32; 3]);
    let n = 1000;
    for _ in 0..n {
        p.step();
        for i in 0..3 {
            accel[i] += p.state().imu.accel_m_s2[i] / n as f32;
            gyro[i] += p.state().imu.gyro_rad_s[i] / n as f32;
        }
    }
    let g = PhysicsParams::default().gravity_m_s2;
    assert!(dist(accel, [0.0, 0.0, g]) < 0.05, "{accel:?}");
    assert!(gyro.iter().all(|w| w.abs() < 0.005), "{gyro:?}");
    // The noise is there: two samples differ.
    let a = p.state().imu;
    p.step();
    assert_ne!(a, p.state().imu);
    // The true COM over the feet, as the core's COM model says (within 1 cm).
    let s = p.state();
    let robot = Robot::default_robot();
    let core =
        quadwalk_physics::Trial::new(&robot, PhysicsParams::default(), 100, Default::default())
            .unwrap()
            .last()
            .stability_margin_m;
    assert!(s.support_margin_m > 0.05, "{}", s.support_margin_m);
    assert!(
        (s.support_margin_m - core).abs() < 0.01,
        "{} vs core {core}",
        s.support_margin_m
    );
    assert!(
        s.feet
            .iter()
            .all(|f| (f.normal[2] - 1.0).abs() < 1e-3 && f.point_m[2].abs() < 2e-3)
    );
}

#[test]
fn with_the_outputs_off_the_servos_go_limp_and_the_body_falls() {
    let mut p = standing();
    p.advance(0.5);
    let h = p.state().position_m[2];
    p.set_outputs_enabled(false);
    p.advance(1.0);
    assert!(!p.state().outputs_enabled);
    let low = p.state().position_m[2];
    assert!(low < 0.5 * h, "{low} of {h}");
    // Back on: the servos lift it again.
    p.set_outputs_enabled(true);
    p.advance(2.0);
    assert!(
        p.state().position_m[2] > 0.9 * h,
        "{}",
        p.state().position_m[2]
    );
}

#[test]
fn the_robot_stands_across_a_step_and_a_steep_slope_is_refused() {
    use quadwalk_physics::{Feature, Terrain};
    // The rear feet on the ground, the front ones on a 15 mm step.
    let step = Terrain {
        feature: Feature::Step { height_m: 0.015 },
        direction_rad: 0.0,
        start_m: 0.0,
    };
    let mut p = Physics::new(
        &Robot::default_robot(),
        PhysicsParams {
            terrain: step,
            ..PhysicsParams::default()
        },
    )
    .unwrap();
    p.advance(1.0);
    let s = p.state();
    let front: Vec<f32> = s.feet.iter().map(|f| f.point_m[2]).collect();
    assert!(s.feet.iter().all(|f| f.on), "{:?}", s.feet);
    assert!(
        front.iter().filter(|z| (**z - 0.015).abs() < 3e-3).count() == 2,
        "{front:?}"
    );
    assert_eq!(p.ground_height(0.1, 0.0), 0.015);
    assert!(matches!(
        Physics::new(
            &Robot::default_robot(),
            PhysicsParams {
                terrain: Terrain {
                    feature: Feature::Slope { angle_rad: 1.2 },
                    ..step
                },
                ..PhysicsParams::default()
            },
        ),
        Err(quadwalk_physics::PhysicsError::Terrain(_))
    ));
}

#[test]
fn a_push_moves_the_body_by_its_impulse() {
    let mut p = standing();
    p.advance(0.5);
    let before = p.state().linear_velocity_m_s;
    let physical = Robot::default_robot().physical().unwrap();
    let mass: f64 = physical.links.iter().map(|l| l.inertial.mass_kg).sum();
    // Sideways, 0.2 N·s: the whole robot starts at about 0.2 / m m/s (the body first; the
    // feet hold on by friction, so a little less shows at the body's origin a step later).
    p.push([0.0, 0.2, 0.0]);
    p.step();
    let dv = p.state().linear_velocity_m_s[1] - before[1];
    let expected = 0.2 / mass as f32;
    assert!(
        dv > 0.3 * expected && dv < 3.0 * expected,
        "{dv} vs {expected}"
    );
    // Once only: the body moves to the left and comes to rest again.
    let y0 = p.state().position_m[1];
    p.advance(1.0);
    assert!(p.state().position_m[1] > y0, "{:?}", p.state().position_m);
    assert!(p.state().linear_velocity_m_s[1].abs() < 0.05);
    // The legs: every joint point below the body's top and above the ground.
    for j in p.state().joint_points_m.iter().flatten() {
        assert!(j[2] > 0.0 && j[2] < 0.25, "{j:?}");
    }
}

/// The robot starts on the ground under its feet, whatever the terrain: a 5 cm step under its
/// front feet raises it, it is not thrown out of the step.
#[test]
fn the_robot_starts_on_the_terrain_under_its_feet() {
    use quadwalk_physics::{Feature, Terrain};
    let params = PhysicsParams {
        terrain: Terrain {
            feature: Feature::Step { height_m: 0.05 },
            direction_rad: 0.0,
            start_m: 0.0,
        },
        ..PhysicsParams::default()
    };
    let mut p = Physics::new(&Robot::default_robot(), params).unwrap();
    let lowest_foot = |p: &Physics| {
        p.state()
            .feet
            .iter()
            .map(|f| f.point_m[2] - p.ground_height(f.point_m[0], f.point_m[1]))
            .fold(f32::MAX, f32::min)
    };
    assert!(lowest_foot(&p).abs() < 1e-3, "{}", lowest_foot(&p));
    p.advance(0.05);
    assert!(
        p.state().linear_velocity_m_s[2].abs() < 0.5,
        "{:?}",
        p.state().linear_velocity_m_s
    );
    p.advance(1.0);
    assert!(p.state().body_up()[2] > 0.95);
    assert!(
        lowest_foot(&p) > -3e-3,
        "a foot inside the ground: {}",
        lowest_foot(&p)
    );
}
