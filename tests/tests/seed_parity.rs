//! Seed parity: quadwalk's IK and step curve against the reference data of the seed's Python
//! simulator (`tests/data/seed/`), converted from the seed's millimetres, degrees and leg frame.

use quadwalk_core::{
    Body, Command, Gait, IkError, JointAngles, StepMotion, Vector2, Vector3, inverse_kinematics,
    step_curve,
};
use quadwalk_tests::body::swing_height;
use quadwalk_tests::seed::{self, IkPoint};
use quadwalk_tests::{Joint, LegId, RobotConfig, Steering};

/// Servo degrees must match the seed's to this many degrees.
const DEGREE_TOLERANCE: f64 = 1e-3;
/// Step-curve positions must match the seed's to this many metres (0.01 mm).
const STEP_TOLERANCE_M: f64 = 1e-5;

/// Solves IK for a seed grid point on `leg` (the target converted into `leg`'s side and end of
/// the body) and checks that `leg`'s own servo calibration gives the seed's raw degrees.
fn check_ik(leg: LegId, point: &IkPoint) -> JointAngles {
    let config = RobotConfig::SEED;
    let target = seed::ik_target_in_body(&config.geometry, leg, point.target_mm());
    let angles = inverse_kinematics(&config.geometry, leg, &target)
        .unwrap_or_else(|e| panic!("{leg:?} {:?}: IK failed: {e}", point.target_mm()));
    for joint in Joint::ALL {
        let ours = config
            .servo(leg, joint)
            .degrees_from_angle(angles.get(joint));
        let theirs = point.degrees(joint);
        assert!(
            (f64::from(ours) - theirs).abs() <= DEGREE_TOLERANCE,
            "{leg:?} {joint:?} at {:?} mm: quadwalk {ours} deg, seed {theirs} deg",
            point.target_mm()
        );
    }
    angles
}

#[test]
fn seed_robot_table_matches_seed_original_config() {
    let robot = seed::load_ik().robot;
    let c = RobotConfig::SEED_ORIGINAL;
    let mm = |m: f32| f64::from(m) * 1000.0;
    let close = |a: f64, b: f64| (a - b).abs() < 1e-3;
    assert!(close(mm(c.geometry.leg.coax_m), robot.coax_size));
    assert!(close(mm(c.geometry.leg.femur_m), robot.femur_size));
    assert!(close(mm(c.geometry.leg.tibia_m), robot.tibia_size));
    assert!(close(mm(c.geometry.body_length_m), robot.body_length));
    assert!(close(mm(c.geometry.body_width_m), robot.body_width));
    assert!(close(mm(c.gait.stride_m), robot.step_size));
    assert!(close(
        f64::from(c.gait.stance_fraction),
        robot.stance_fraction
    ));
    assert!(close(
        mm(c.gait.swing_height_front_m),
        robot.swing_height_front
    ));
    assert!(close(
        mm(c.gait.swing_height_rear_m),
        robot.swing_height_rear
    ));
    assert!(close(mm(c.stand.front_x_m), robot.walk_front_x));
    assert!(close(mm(c.stand.rear_x_m), robot.walk_rear_x));
    assert!(close(mm(c.stand.height_m), robot.walk_front_y));
    assert!(close(mm(c.stand.height_m), robot.walk_rear_y));
    assert!(close(mm(c.mass.body_com_m[0]), robot.com_x_offset));
    assert!(close(mm(c.gait.max_turn_radius_m), robot.max_turn_radius));
    // The seed's leg weight (grams) is the sum of quadwalk's three segment masses.
    let leg_g = 1000.0 * f64::from(c.mass.coax_kg + c.mass.femur_kg + c.mass.tibia_kg);
    assert!(close(leg_g, robot.com_weight), "{leg_g} g");
    assert!(!c.gait.com_compensation);
}

#[test]
fn seed_leg_frame_origin_is_the_lf_femur_axis_of_the_zero_pose() {
    let g = RobotConfig::SEED.geometry;
    let origin = seed::femur_axis_in_body(&g, LegId::LeftFront);
    assert!(
        (origin - Vector3::new(0.141, 0.109, 0.0)).norm() < 1e-7,
        "{origin:?}"
    );
    let rr = seed::femur_axis_in_body(&g, LegId::RightRear);
    assert!(
        (rr - Vector3::new(-0.141, -0.109, 0.0)).norm() < 1e-7,
        "{rr:?}"
    );
}

#[test]
fn left_front_ik_matches_seed_servo_degrees_on_every_reachable_grid_point() {
    let file = seed::load_ik();
    // The grid is x −80..80, y 120..220, z −40..40 in 20 mm steps: 9·6·5 points.
    assert_eq!(file.results.len() + file.unreachable.len(), 9 * 6 * 5);
    for point in &file.results {
        check_ik(LegId::LeftFront, point);
    }
}

#[test]
fn left_front_ik_rejects_the_grid_points_the_seed_crashed_on() {
    let file = seed::load_ik();
    assert_eq!(file.unreachable.len(), 4);
    let g = RobotConfig::SEED.geometry;
    for point in &file.unreachable {
        let target = seed::ik_target_in_body(&g, LegId::LeftFront, point.target_mm());
        let result = inverse_kinematics(&g, LegId::LeftFront, &target);
        assert!(
            matches!(result, Err(IkError::OutOfReach | IkError::InsideCoax)),
            "{:?} mm (seed: {}): {result:?}",
            point.target_mm(),
            point.error
        );
    }
}

#[test]
fn right_front_ik_mirrors_left_front_and_gives_the_seed_servo_degrees() {
    let file = seed::load_ik();
    let g = RobotConfig::SEED.geometry;
    for point in &file.results {
        let left = check_ik(LegId::LeftFront, point);
        let right = check_ik(LegId::RightFront, point);
        // The mirrored target is literally (x, −y, z) of the left one.
        let lt = seed::ik_target_in_body(&g, LegId::LeftFront, point.target_mm());
        let rt = seed::ik_target_in_body(&g, LegId::RightFront, point.target_mm());
        assert_eq!(rt, Vector3::new(lt.x, -lt.y, lt.z));
        let at = point.target_mm();
        assert!(
            (right.coax + left.coax).abs() < 1e-6,
            "{at:?}: {left:?} vs {right:?}"
        );
        assert!(
            (right.femur - left.femur).abs() < 1e-6,
            "{at:?}: {left:?} vs {right:?}"
        );
        assert!(
            (right.tibia - left.tibia).abs() < 1e-6,
            "{at:?}: {left:?} vs {right:?}"
        );
    }
}

#[test]
fn rear_legs_ik_equals_front_legs_at_the_rear_offset() {
    let file = seed::load_ik();
    for point in &file.results {
        for (front, rear) in [
            (LegId::LeftFront, LegId::LeftRear),
            (LegId::RightFront, LegId::RightRear),
        ] {
            let f = check_ik(front, point);
            let r = check_ik(rear, point);
            for joint in Joint::ALL {
                assert!(
                    (f.get(joint) - r.get(joint)).abs() < 1e-5,
                    "{rear:?} {joint:?} at {:?}: {f:?} vs {r:?}",
                    point.target_mm()
                );
            }
        }
    }
}

/// Checks one seed step-curve sample of one case against `quadwalk_core::step_curve`.
fn check_step_curve(config: &RobotConfig, case: &seed::StepCase, leg: LegId, s: &seed::StepSample) {
    let motion = StepMotion {
        translation_m: Vector2::new(0.04 * case.x as f32, 0.04 * case.z as f32),
        rotation_rad: 0.0,
    };
    let ours = step_curve(
        s.percentage as f32,
        config.gait.stance_fraction,
        &motion,
        &Vector2::zeros(),
        swing_height(config, leg),
    )
    .cast::<f64>();
    let theirs = seed::step_delta_in_body(s.delta);
    assert!(
        (ours - theirs).norm() <= STEP_TOLERANCE_M,
        "case ({}, {}) {leg:?} at {}: quadwalk {ours:?}, seed {theirs:?}",
        case.x,
        case.z,
        s.percentage
    );
}

#[test]
fn straight_walk_step_curve_matches_seed_within_a_hundredth_of_a_millimetre() {
    let file = seed::load_step_curve();
    let config = RobotConfig::SEED_ORIGINAL;
    assert_eq!(
        f64::from(config.gait.stance_fraction),
        file.robot.stance_fraction
    );
    assert_eq!(file.cases.len(), 3);
    let mut checked = 0;
    for case in &file.cases {
        assert_eq!(case.legs.len(), 4);
        for (leg, sample) in case.samples() {
            check_step_curve(&config, case, leg, sample);
            checked += 1;
        }
    }
    // 3 cases × 4 legs × 51 samples (percentage 1.0 is phase 0 of the next cycle).
    assert_eq!(checked, 3 * 4 * 51);
}

#[test]
fn steady_straight_walk_of_the_body_follows_the_step_curve() {
    let config = RobotConfig::SEED_ORIGINAL;
    let mut body = Body::new(config).unwrap();
    let command = Command {
        steering: Steering {
            forward: 1.0,
            speed_mps: 0.2,
            slew_per_s: 1000.0,
            ..Steering::STAND
        },
        gait: Gait::Walk,
        ..Command::STAND
    };
    let motion = StepMotion {
        translation_m: Vector2::new(0.5 * config.gait.stride_m, 0.0),
        rotation_rad: 0.0,
    };
    let dt = 0.005;
    // Three cycles of 0.4 s to settle, then one cycle checked tick by tick.
    for _ in 0..240 {
        body.tick(dt, &command);
    }
    let mut worst = 0.0f32;
    for _ in 0..80 {
        let out = body.tick(dt, &command);
        assert_eq!(out.state, quadwalk_core::BodyState::Walking);
        for leg in LegId::ALL {
            let foot = &out.feet[leg.index()];
            let n = config.neutral_foot(leg);
            let expected = step_curve(
                foot.phase,
                config.gait.stance_fraction,
                &motion,
                &Vector2::zeros(),
                swing_height(&config, leg),
            );
            let got = foot.target_in_footprint_m - Vector3::new(n.x, n.y, 0.0);
            let error = (got - expected).norm();
            worst = worst.max(error);
            assert!(
                error < 1e-5,
                "tick {} {leg:?} phase {}: body {got:?}, step curve {expected:?}",
                out.tick,
                foot.phase
            );
        }
    }
    assert!(worst.is_finite());
}
