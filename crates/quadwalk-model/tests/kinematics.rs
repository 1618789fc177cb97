//! The URDF and the core agree: an independent walk of the URDF's joint chain (origins and axes
//! parsed by urdf-rs, transforms composed here with nalgebra in f64) puts every joint and foot
//! where the core's forward kinematics does, and the URDF's inertials give the core's COM.
// Test helpers panic on purpose: a failed unwrap is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use proptest::prelude::*;
use quadwalk_core::leg::link_names;
use quadwalk_core::{JointAngles, LegId, RobotConfig, center_of_mass, forward_kinematics};
use quadwalk_model::{DEFAULT_URDF, Robot, to_urdf};
use std::collections::HashMap;
use std::sync::LazyLock;

static SHIPPED: LazyLock<urdf_rs::Robot> =
    LazyLock::new(|| urdf_rs::read_from_string(DEFAULT_URDF).unwrap());
static EXPORTED: LazyLock<urdf_rs::Robot> = LazyLock::new(|| {
    let robot = Robot::default_robot();
    urdf_rs::read_from_string(&to_urdf(&robot.config, &robot.name).unwrap()).unwrap()
});

/// Every link's pose in `base_link` for the given joint angles (radians by joint name).
fn link_poses(
    robot: &urdf_rs::Robot,
    angles: &HashMap<String, f64>,
) -> HashMap<String, Isometry3<f64>> {
    let mut poses = HashMap::from([("base_link".to_owned(), Isometry3::identity())]);
    // Joints may come in any order: repeat until every child is placed.
    while poses.len() < robot.links.len() {
        let before = poses.len();
        for joint in &robot.joints {
            let Some(parent) = poses.get(&joint.parent.link).copied() else {
                continue;
            };
            let [x, y, z] = joint.origin.xyz.0;
            let [r, p, w] = joint.origin.rpy.0;
            let origin = Isometry3::from_parts(
                Translation3::new(x, y, z),
                UnitQuaternion::from_euler_angles(r, p, w),
            );
            let motion = match joint.joint_type {
                urdf_rs::JointType::Revolute => {
                    let axis = Unit::new_normalize(Vector3::from(joint.axis.xyz.0));
                    UnitQuaternion::from_axis_angle(&axis, angles[&joint.name])
                }
                _ => UnitQuaternion::identity(),
            };
            poses.insert(joint.child.link.clone(), parent * origin * motion);
        }
        assert!(
            poses.len() > before,
            "the URDF is not a tree rooted at base_link"
        );
    }
    poses
}

fn angle_map(angles: &[JointAngles; 4]) -> HashMap<String, f64> {
    let mut map = HashMap::new();
    for leg in LegId::ALL {
        let a = angles[leg.index()];
        for (joint, value) in quadwalk_core::Joint::ALL
            .iter()
            .zip([a.coax, a.femur, a.tibia])
        {
            map.insert(leg.joint_name(*joint).to_owned(), f64::from(value));
        }
    }
    map
}

/// The default robot's URDF against the default robot's configuration (its geometry is the
/// seed's, its masses the mass budget of the model's README).
fn check_chain(robot: &urdf_rs::Robot, angles: &[JointAngles; 4]) {
    check_chain_of(&Robot::default_robot().config, robot, angles);
}

fn check_chain_of(config: &RobotConfig, robot: &urdf_rs::Robot, angles: &[JointAngles; 4]) {
    let poses = link_poses(robot, &angle_map(angles));
    let mut legs = Vec::new();
    for leg in LegId::ALL {
        let fk = forward_kinematics(&config.geometry, leg, &angles[leg.index()]);
        let names = link_names(leg);
        for (name, point) in names.iter().zip([fk.coax, fk.femur, fk.tibia, fk.foot]) {
            let urdf_point = poses[*name].translation.vector;
            let core = point.map(f64::from);
            assert!(
                (urdf_point - core).norm() < 1e-6,
                "{name}: URDF {urdf_point:?} vs core {core:?} at {angles:?}"
            );
        }
        legs.push(fk);
    }
    // The URDF's mass distribution is the core's COM model.
    let mut sum = Vector3::zeros();
    let mut total = 0.0;
    for link in &robot.links {
        let m = link.inertial.mass.value;
        let [x, y, z] = link.inertial.origin.xyz.0;
        let com = poses[&link.name] * Point3::new(x, y, z);
        sum += com.coords * m;
        total += m;
    }
    let urdf_com = sum / total;
    let legs = [legs[0], legs[1], legs[2], legs[3]];
    let core_com = center_of_mass(&config.mass, &legs).map(f64::from);
    assert!(
        (urdf_com - core_com).norm() < 1e-6,
        "COM {urdf_com:?} vs {core_com:?}"
    );
    assert!((total - f64::from(config.mass.total_kg())).abs() < 1e-6);
}

fn leg_angles() -> impl Strategy<Value = JointAngles> {
    (-3.2f32..3.2, -3.2f32..3.2, -3.2f32..3.2).prop_map(|(coax, femur, tibia)| JointAngles {
        coax,
        femur,
        tibia,
    })
}

#[test]
fn zero_pose_agrees() {
    check_chain(&SHIPPED, &[JointAngles::default(); 4]);
    check_chain(&EXPORTED, &[JointAngles::default(); 4]);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1000))]

    #[test]
    fn the_shipped_urdf_agrees_with_the_core(a in leg_angles(), b in leg_angles(), c in leg_angles(), d in leg_angles()) {
        check_chain(&SHIPPED, &[a, b, c, d]);
    }

    #[test]
    fn the_exported_urdf_agrees_with_the_core(a in leg_angles(), b in leg_angles(), c in leg_angles(), d in leg_angles()) {
        check_chain(&EXPORTED, &[a, b, c, d]);
    }

}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(100))]

    #[test]
    fn any_geometry_exports_a_urdf_that_agrees_with_the_core(
        g in (0.1f32..0.5, 0.03f32..0.2, 0.02f32..0.1, 0.05f32..0.2, 0.05f32..0.2),
        m in (0.0f32..1.0, -0.05f32..0.05, 0.0f32..0.1, 0.0f32..0.1, 0.0f32..0.1),
        a in leg_angles(), b in leg_angles(), c in leg_angles(), d in leg_angles(),
    ) {
        let config =
            common::with_geometry_and_mass(g, m.0, [m.1, -m.1, 0.5 * m.1], (m.2, m.3, m.4));
        let urdf = urdf_rs::read_from_string(&to_urdf(&config, "random").unwrap()).unwrap();
        check_chain_of(&config, &urdf, &[a, b, c, d]);
    }
}
