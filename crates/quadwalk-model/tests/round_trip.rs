//! The default robot is the seed robot with a realistic mass budget, and files ↔
//! configuration round-trip exactly.
// Test helpers panic on purpose: a failed unwrap is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::load;
use proptest::prelude::*;
use quadwalk_core::{Direction, Joint, LegId, MassModel, RobotConfig, ServoKind};
use quadwalk_model::{
    DEFAULT_CALIBRATION, DEFAULT_URDF, Robot, joint_limits_rad, to_calibration_toml, to_urdf,
};

/// The seed's configuration with the motion planned for its servos ([`RobotConfig::PLANNED`])
/// and the mass budget of the model's README: the body 630 g (frame, battery, electronics, the
/// four coax servos), per leg coax 80 g (with the femur servo), femur 90 g (with the tibia
/// servo), tibia 20 g; 1.39 kg in all.
fn seed_with_the_mass_budget() -> RobotConfig {
    let mut config = RobotConfig::PLANNED;
    config.mass = MassModel {
        body_kg: 0.63,
        coax_kg: 0.08,
        femur_kg: 0.09,
        tibia_kg: 0.02,
        ..config.mass
    };
    config
}

#[test]
fn the_default_robot_is_the_seed_with_the_mass_budget() {
    let robot = Robot::try_default_robot().unwrap();
    let seed = seed_with_the_mass_budget();
    assert_eq!(robot.name, "quadwalk");
    assert_eq!(robot.config.geometry, RobotConfig::SEED.geometry);
    // One inertial per segment, at its midpoint, as the core's COM model has it.
    assert_eq!(robot.config.mass, seed.mass);
    assert!((robot.config.mass.total_kg() - 1.39).abs() < 1e-6);
    assert_eq!(robot.config.servos, seed.servos);
    assert_eq!(robot.config.pca9685, seed.pca9685);
    assert_eq!(robot.config, seed);
    assert_eq!(format!("{:?}", robot.config), format!("{seed:?}"));
    assert_eq!(Robot::default_robot(), robot);
    assert_eq!(robot.urdf, DEFAULT_URDF);
    assert_eq!(robot.calibration, DEFAULT_CALIBRATION);
}

#[test]
fn the_shipped_urdf_limits_match_the_calibration() {
    let robot = Robot::default_robot();
    assert_eq!(robot.limit_mismatches(), vec![]);
    let mut config = robot.config;
    config.servos[2][2].min_deg = 85.0;
    let toml = to_calibration_toml(&config);
    let changed = load(DEFAULT_URDF, &toml).unwrap();
    let mismatches = changed.limit_mismatches();
    assert_eq!(mismatches.len(), 1);
    assert_eq!(
        (mismatches[0].leg, mismatches[0].joint),
        (LegId::LeftRear, Joint::Tibia)
    );
    assert!(mismatches[0].to_string().contains("lr_tibia"));
}

#[test]
fn urdf_to_config_to_urdf_to_config() {
    let first = Robot::default_robot();
    let urdf = to_urdf(&first.config, &first.name).unwrap();
    let second = load(&urdf, DEFAULT_CALIBRATION).unwrap();
    assert_eq!(second.config, first.config);
    assert_eq!(second.name, first.name);
    assert_eq!(second.limit_mismatches(), vec![]);
    // Writing is deterministic: the regenerated URDF regenerates itself.
    assert_eq!(second.to_urdf().unwrap(), urdf);
}

#[test]
fn the_servo_models_are_the_calibrations_and_default_to_the_class_figures() {
    let robot = Robot::default_robot();
    assert_eq!(robot.servo_models, quadwalk_model::ServoModels::default());
    let m = robot.servo_models.servo_35kg;
    assert!((m.stall_torque_nm - 35.0 * quadwalk_model::KG_CM_NM).abs() < 1e-6);
    assert!((m.no_load_speed_rad_s - 8.055).abs() < 1e-3);
    // A key given overrides the class figure, in datasheet units; the rest stay.
    let toml = DEFAULT_CALIBRATION.replace(
        "stall_torque_kg_cm = 21.5       # torque at zero speed, at 6.8 V",
        "stall_torque_kg_cm = 25.0",
    );
    let changed = load(DEFAULT_URDF, &toml).unwrap();
    let m = changed.servo_models.servo_20kg;
    assert!((m.stall_torque_nm - 25.0 * quadwalk_model::KG_CM_NM).abs() < 1e-6);
    assert_eq!(
        m.no_load_speed_rad_s,
        quadwalk_model::ServoModel::SERVO_20KG.no_load_speed_rad_s
    );
    // Without the tables: the class figures.
    let start = DEFAULT_CALIBRATION
        .find("# How each servo type behaves")
        .unwrap();
    let without = load(DEFAULT_URDF, &DEFAULT_CALIBRATION[..start]).unwrap();
    assert_eq!(without.servo_models, quadwalk_model::ServoModels::default());
}

#[test]
fn the_generated_calibration_reads_back() {
    let seed = seed_with_the_mass_budget();
    let robot = load(DEFAULT_URDF, &to_calibration_toml(&seed)).unwrap();
    assert_eq!(robot.config, seed);
}

#[test]
fn optional_sections_default_to_the_seed() {
    let start = DEFAULT_CALIBRATION
        .find("# ---- optional sections")
        .unwrap();
    let toml = DEFAULT_CALIBRATION[..start].replace("servo_move_speed_dps = 120.0", "");
    assert!(!toml.contains("[gait]"));
    let robot = load(DEFAULT_URDF, &toml).unwrap();
    assert_eq!(robot.config, seed_with_the_mass_budget());
    // A partial section overrides only what it names.
    let toml = format!("{toml}\n[gait]\nstance_fraction = 0.75\ncom_compensation = false\n");
    let robot = load(DEFAULT_URDF, &toml).unwrap();
    let mut original = RobotConfig::SEED_ORIGINAL;
    original.mass = seed_with_the_mass_budget().mass;
    original.gait.timing = quadwalk_core::GaitTiming::Servo;
    assert_eq!(robot.config, original);
}

#[test]
fn urdf_limits_and_efforts_come_from_the_calibration() {
    let robot = urdf_rs::read_from_string(DEFAULT_URDF).unwrap();
    let seed = RobotConfig::SEED;
    for leg in LegId::ALL {
        for joint in Joint::ALL {
            let servo = seed.servo(leg, joint);
            let j = robot
                .joints
                .iter()
                .find(|j| j.name == leg.joint_name(joint))
                .unwrap();
            let [lo, hi] = joint_limits_rad(servo);
            assert!((j.limit.lower - f64::from(lo)).abs() < 1e-7);
            assert!((j.limit.upper - f64::from(hi)).abs() < 1e-7);
            assert!(j.limit.lower < j.limit.upper);
            // The servo models' figures: the datasheet stall torque and no-load speed.
            let model = match servo.kind {
                ServoKind::Servo20Kg => quadwalk_model::ServoModel::SERVO_20KG,
                ServoKind::Servo35Kg => quadwalk_model::ServoModel::SERVO_35KG,
            };
            assert!((j.limit.effort - f64::from(model.stall_torque_nm)).abs() < 1e-6);
            assert!((j.limit.velocity - f64::from(model.no_load_speed_rad_s)).abs() < 1e-6);
            // The joint's limits map back onto the servo's degree limits.
            let ends = [servo.degrees_from_angle(lo), servo.degrees_from_angle(hi)];
            let expected = match servo.direction {
                Direction::Positive => [servo.min_deg, servo.max_deg],
                Direction::Negative => [servo.max_deg, servo.min_deg],
            };
            assert!((ends[0] - expected[0]).abs() < 1e-3 && (ends[1] - expected[1]).abs() < 1e-3);
        }
    }
}

#[test]
fn inertia_tensors_are_physical() {
    let robot = urdf_rs::read_from_string(DEFAULT_URDF).unwrap();
    for link in &robot.links {
        let i = &link.inertial.inertia;
        let m = link.inertial.mass.value;
        if m == 0.0 {
            continue;
        }
        let (a, b, c) = (i.ixx, i.iyy, i.izz);
        assert!(a > 0.0 && b > 0.0 && c > 0.0, "{}", link.name);
        assert!(a + b >= c && b + c >= a && a + c >= b, "{}", link.name);
        assert!(
            a < 0.01 && b < 0.01 && c < 0.01,
            "{}: small robot",
            link.name
        );
    }
}

/// A valid configuration near the seed's, with every number changed.
fn config() -> impl Strategy<Value = RobotConfig> {
    let geometry = (
        0.1f32..0.5,
        0.03f32..0.2,
        0.02f32..0.1,
        0.05f32..0.2,
        0.05f32..0.2,
    );
    let mass = (
        0.0f32..1.0,
        -0.05f32..0.05,
        -0.01f32..0.01,
        0.0f32..0.1,
        0.0f32..0.1,
        0.0f32..0.1,
    );
    let servo = (
        20.0f32..250.0,
        0.0f32..60.0,
        0.0f32..60.0,
        0.0f32..270.0,
        -5.0f32..5.0,
        any::<bool>(),
        any::<bool>(),
    );
    let servos = proptest::collection::vec(servo, 12);
    let rest = (
        0.3f32..0.9,
        0.5f32..0.95,
        1.0f32..400.0,
        30.0f32..400.0,
        0u8..4,
        any::<bool>(),
    );
    (geometry, mass, servos, rest).prop_map(|(g, m, servos, r)| {
        let mut c = common::with_geometry_and_mass(g, m.0, [m.1, m.2, -m.2], (m.3, m.4, m.5));
        c.stand.height_m = r.0 * (g.3 + g.4);
        c.gait.stance_fraction = r.1;
        c.servo_move_speed_dps = r.2;
        c.pca9685.frequency_hz = r.3;
        c.gait.com_compensation = r.5;
        // The crouch below the standing height (and, mostly, within reach).
        c.balance.crouch_height_m = 0.75 * c.stand.height_m;
        c.balance.level_gain_per_s = r.2 / 100.0;
        c.balance.level_deadband_rad = r.2 / 10_000.0;
        for (i, (zero, below, above, home, offset, reverse, negative)) in
            servos.into_iter().enumerate()
        {
            let s = &mut c.servos[i / 3][i % 3];
            s.channel = ((i as u8) + r.4) % 16;
            s.zero_deg = zero;
            s.min_deg = (zero - below).max(0.0);
            s.max_deg = (zero + above).min(270.0);
            s.home_deg = home;
            s.offset_deg = offset;
            s.reverse = reverse;
            s.direction = if negative {
                Direction::Negative
            } else {
                Direction::Positive
            };
        }
        c
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn any_config_round_trips_through_both_files(c in config()) {
        prop_assume!(c.validate().is_ok());
        let urdf = to_urdf(&c, "random").unwrap();
        let toml = to_calibration_toml(&c);
        let robot = load(&urdf, &toml).unwrap();
        prop_assert_eq!(robot.config, c);
        prop_assert_eq!(format!("{:?}", robot.config), format!("{c:?}"));
        prop_assert_eq!(robot.limit_mismatches(), vec![]);
        prop_assert_eq!(robot.name, "random");
    }
}

#[test]
fn the_shipped_collisions_are_the_exported_ones() {
    let robot = Robot::default_robot();
    let shipped = robot.physical().unwrap();
    let exported =
        quadwalk_model::PhysicalModel::from_urdf(&robot.to_urdf().unwrap(), "x").unwrap();
    assert_eq!(shipped.links.len(), 17);
    for link in &shipped.links {
        assert_eq!(link.collisions.len(), 1, "{}", link.name);
        let other = exported.link(&link.name).unwrap();
        assert_eq!(link.collisions, other.collisions, "{}", link.name);
        assert_eq!(link.inertial, other.inertial, "{}", link.name);
    }
    // The foot sphere rests on the foot point.
    let foot = shipped.link("lf_foot").unwrap();
    let quadwalk_model::CollisionShape::Sphere { radius_m } = foot.collisions[0].shape else {
        panic!("the foot is a sphere");
    };
    assert_eq!(foot.collisions[0].xyz_m, [0.0, 0.0, radius_m]);
    let knee = shipped.joint("lf_tibia").unwrap();
    assert!(knee.revolute && knee.effort_nm > 3.0);
}
