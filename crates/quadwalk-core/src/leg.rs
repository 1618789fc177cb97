//! One leg: names, closed-form inverse kinematics and forward kinematics.
//!
//! # Leg frame
//! IK and FK work in a leg frame whose origin is the leg's coax axis point and whose axes are the
//! body's, except that right legs are mirrored in y so that +y always points outward. The mirror
//! lives here, in [`to_leg_frame`]/[`from_leg_frame`] and the coax sign, and nowhere else.
//!
//! # Angles
//! Joint angle 0 is the zero pose (leg straight down), positive by the right-hand rule about the
//! joint's axis in the body frame: coax about +x, femur and tibia about +y. For a left leg a
//! positive coax swings the foot outward; for a right leg a negative one does. A positive femur
//! swings the leg backward; the knee points backward and the tibia angle is ≤ 0.

use crate::config::{Geometry, LegGeometry};
use nalgebra::Vector3;

/// One of the four legs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum LegId {
    /// Left front (LF).
    LeftFront,
    /// Right front (RF).
    RightFront,
    /// Left rear (LR).
    LeftRear,
    /// Right rear (RR).
    RightRear,
}

impl LegId {
    /// All legs in index order.
    pub const ALL: [LegId; 4] = [
        LegId::LeftFront,
        LegId::RightFront,
        LegId::LeftRear,
        LegId::RightRear,
    ];

    /// Index 0..4 in [`LegId::ALL`] order.
    pub const fn index(self) -> usize {
        match self {
            LegId::LeftFront => 0,
            LegId::RightFront => 1,
            LegId::LeftRear => 2,
            LegId::RightRear => 3,
        }
    }

    /// True for the right legs (RF, RR), which are mirror images of the left ones.
    pub const fn is_right(self) -> bool {
        matches!(self, LegId::RightFront | LegId::RightRear)
    }

    /// True for the front legs.
    pub const fn is_front(self) -> bool {
        matches!(self, LegId::LeftFront | LegId::RightFront)
    }

    /// The short name: `lf`, `rf`, `lr`, `rr`.
    pub const fn short_name(self) -> &'static str {
        match self {
            LegId::LeftFront => "lf",
            LegId::RightFront => "rf",
            LegId::LeftRear => "lr",
            LegId::RightRear => "rr",
        }
    }

    /// The name of one of this leg's joints as used in URDF and logs, e.g. `lf_coax`.
    pub const fn joint_name(self, joint: Joint) -> &'static str {
        const NAMES: [[&str; 3]; 4] = [
            ["lf_coax", "lf_femur", "lf_tibia"],
            ["rf_coax", "rf_femur", "rf_tibia"],
            ["lr_coax", "lr_femur", "lr_tibia"],
            ["rr_coax", "rr_femur", "rr_tibia"],
        ];
        NAMES[self.index()][joint.index()]
    }

    /// +1 for left legs, −1 for right legs: the sign of body y on this leg's side.
    pub const fn side(self) -> f32 {
        if self.is_right() { -1.0 } else { 1.0 }
    }

    /// The coax axis point of this leg in the body frame.
    pub fn coax_in_body(self, geometry: &Geometry) -> Vector3<f32> {
        let x = if self.is_front() { 0.5 } else { -0.5 } * geometry.body_length_m;
        Vector3::new(x, self.side() * 0.5 * geometry.body_width_m, 0.0)
    }
}

/// One of a leg's three joints.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Joint {
    /// Abduction, axis x.
    Coax,
    /// Hip pitch, axis y.
    Femur,
    /// Knee, axis y.
    Tibia,
}

impl Joint {
    /// All joints in index order, from the body outward.
    pub const ALL: [Joint; 3] = [Joint::Coax, Joint::Femur, Joint::Tibia];

    /// Index 0..3 in [`Joint::ALL`] order.
    pub const fn index(self) -> usize {
        match self {
            Joint::Coax => 0,
            Joint::Femur => 1,
            Joint::Tibia => 2,
        }
    }
}

/// The three joint angles of one leg, radians, in the body-frame convention of this module.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointAngles {
    /// Coax (abduction) angle about +x.
    pub coax: f32,
    /// Femur (hip pitch) angle about +y.
    pub femur: f32,
    /// Tibia (knee) angle about +y, relative to the femur.
    pub tibia: f32,
}

impl JointAngles {
    /// The angle of one joint.
    pub fn get(&self, joint: Joint) -> f32 {
        match joint {
            Joint::Coax => self.coax,
            Joint::Femur => self.femur,
            Joint::Tibia => self.tibia,
        }
    }

    /// Sets the angle of one joint.
    pub fn set(&mut self, joint: Joint, angle: f32) {
        match joint {
            Joint::Coax => self.coax = angle,
            Joint::Femur => self.femur = angle,
            Joint::Tibia => self.tibia = angle,
        }
    }

    /// Maps angles between a leg and its mirror image (only the coax changes sign).
    fn mirrored(self, leg: LegId) -> JointAngles {
        JointAngles {
            coax: leg.side() * self.coax,
            ..self
        }
    }
}

/// Positions of a leg's joints and foot in the body frame, for drawing and the COM estimate.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct LegPoints {
    /// The coax axis point (fixed to the body).
    pub coax: Vector3<f32>,
    /// The femur axis point.
    pub femur: Vector3<f32>,
    /// The tibia (knee) axis point.
    pub tibia: Vector3<f32>,
    /// The foot's contact point.
    pub foot: Vector3<f32>,
}

/// Why a foot target cannot be reached.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IkError {
    /// The target is not finite.
    NotFinite,
    /// The target lies closer to the coax axis than the coax link's length.
    InsideCoax,
    /// The target is farther from the femur axis than the straight leg, or closer than the
    /// folded leg.
    OutOfReach,
}

impl core::fmt::Display for IkError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            IkError::NotFinite => "foot target is not finite",
            IkError::InsideCoax => "foot target is inside the coax link's radius",
            IkError::OutOfReach => "foot target is out of the leg's reach",
        })
    }
}

/// Converts a point from the body frame to `leg`'s (mirrored) leg frame.
pub fn to_leg_frame(geometry: &Geometry, leg: LegId, p_in_body: &Vector3<f32>) -> Vector3<f32> {
    let p = p_in_body - leg.coax_in_body(geometry);
    Vector3::new(p.x, leg.side() * p.y, p.z)
}

/// Converts a point from `leg`'s (mirrored) leg frame to the body frame.
pub fn from_leg_frame(geometry: &Geometry, leg: LegId, p_in_leg: &Vector3<f32>) -> Vector3<f32> {
    Vector3::new(p_in_leg.x, leg.side() * p_in_leg.y, p_in_leg.z) + leg.coax_in_body(geometry)
}

/// The foot position of the zero pose (leg straight down) in the body frame.
pub fn zero_pose_foot(geometry: &Geometry, leg: LegId) -> Vector3<f32> {
    let l = &geometry.leg;
    from_leg_frame(
        geometry,
        leg,
        &Vector3::new(0.0, l.coax_m, -(l.femur_m + l.tibia_m)),
    )
}

/// Inverse kinematics: the joint angles that put `leg`'s foot at `foot_in_body`.
///
/// Closed form, after the seed's `IKSolver` (seed §2.16, figure 7), with the side handled by the
/// mirror and every domain error returned as [`IkError`] instead of a crash.
pub fn inverse_kinematics(
    geometry: &Geometry,
    leg: LegId,
    foot_in_body: &Vector3<f32>,
) -> Result<JointAngles, IkError> {
    solve(geometry, leg, foot_in_body).map(|(angles, _)| angles)
}

/// Sines and cosines `(sin, cos)` of a leg's joint angles, in the left-leg (mirrored) sense.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct JointTrig {
    coax: (f32, f32),
    femur: (f32, f32),
    tibia: (f32, f32),
}

impl JointTrig {
    fn of(left: &JointAngles) -> JointTrig {
        let sc = |a: f32| (libm::sinf(a), libm::cosf(a));
        JointTrig {
            coax: sc(left.coax),
            femur: sc(left.femur),
            tibia: sc(left.tibia),
        }
    }
}

/// IK with the sines and cosines of the solution, for [`points_from_trig`].
pub(crate) fn solve(
    geometry: &Geometry,
    leg: LegId,
    foot_in_body: &Vector3<f32>,
) -> Result<(JointAngles, JointTrig), IkError> {
    if !(foot_in_body.x.is_finite() && foot_in_body.y.is_finite() && foot_in_body.z.is_finite()) {
        return Err(IkError::NotFinite);
    }
    let p = to_leg_frame(geometry, leg, foot_in_body);
    solve_left(&geometry.leg, &p).map(|(a, trig)| (a.mirrored(leg), trig))
}

/// IK of a left leg in its leg frame.
fn solve_left(l: &LegGeometry, p: &Vector3<f32>) -> Result<(JointAngles, JointTrig), IkError> {
    let (l1, l2, l3) = (l.coax_m, l.femur_m, l.tibia_m);
    // Coax: the foot's distance from the coax axis in the y–z plane, and the tangent from the
    // femur axis (the seed's β, h, φ).
    let h2 = p.y * p.y + p.z * p.z;
    let d2 = h2 - l1 * l1;
    if d2 <= 0.0 {
        return Err(IkError::InsideCoax);
    }
    let d = crate::fpu::sqrtf(d2); // the seed's Yz: femur axis to foot, projected on the leg plane
    // The seed's α1 = β + φ − 90° with tan β = py/−pz and cos φ = l1/h, as one atan2 of the
    // angle-sum identities (h² cancels).
    let (coax_y, coax_x) = (p.z * l1 + p.y * d, p.y * l1 - p.z * d);
    let coax = libm::atan2f(coax_y, coax_x);
    // Femur and tibia: the triangle femur axis – knee – foot in the leg plane.
    let reach2 = p.x * p.x + d * d;
    let reach = crate::fpu::sqrtf(reach2);
    let cos_hip = (l2 * l2 - l3 * l3 + reach2) / (2.0 * l2 * reach);
    let cos_knee = (l2 * l2 + l3 * l3 - reach2) / (2.0 * l2 * l3);
    if !(-1.0..=1.0).contains(&cos_hip) || !(-1.0..=1.0).contains(&cos_knee) {
        return Err(IkError::OutOfReach);
    }
    let sin_knee = crate::fpu::sqrtf(1.0 - cos_knee * cos_knee);
    // Law of sines: sin(hip) / tibia = sin(knee) / reach.
    let sin_hip = l3 * sin_knee / reach;
    // The seed's ω − θ, with tan θ = px/d (the foot line's lean), as one atan2.
    let (femur_y, femur_x) = (sin_hip * d - cos_hip * p.x, cos_hip * d + sin_hip * p.x);
    let femur = libm::atan2f(femur_y, femur_x);
    // The seed's α3 − 180°: the interior knee angle turned by half a turn.
    let tibia = libm::atan2f(-sin_knee, -cos_knee);
    // The atan2 arguments already hold each angle's sine and cosine, scaled by h² (coax) and by
    // the reach (femur): forward kinematics of the solution needs no more trigonometry.
    let trig = JointTrig {
        coax: (coax_y / h2, coax_x / h2),
        femur: (femur_y / reach, femur_x / reach),
        tibia: (-sin_knee, -cos_knee),
    };
    Ok((JointAngles { coax, femur, tibia }, trig))
}

/// Forward kinematics: every joint point of `leg` in the body frame for the given angles.
pub fn forward_kinematics(geometry: &Geometry, leg: LegId, angles: &JointAngles) -> LegPoints {
    points_from_trig(geometry, leg, &JointTrig::of(&angles.mirrored(leg)))
}

/// Forward kinematics from the joint angles' sines and cosines (left-leg sense).
pub(crate) fn points_from_trig(geometry: &Geometry, leg: LegId, trig: &JointTrig) -> LegPoints {
    let l = &geometry.leg;
    let (s1, c1) = trig.coax;
    let (s2, c2) = trig.femur;
    let (s3, c3) = trig.tibia;
    // The tibia's pitch is femur + tibia: sine and cosine by the angle-sum identities.
    let (s23, c23) = (s2 * c3 + c2 * s3, c2 * c3 - s2 * s3);
    // Direction of a segment pitched by (s, c) about y, after the coax rotation about x:
    // R_x(coax) · R_y(pitch) · (0, 0, −1).
    let segment = |s: f32, c: f32| Vector3::new(-s, s1 * c, -c1 * c);
    let femur = Vector3::new(0.0, l.coax_m * c1, l.coax_m * s1);
    let tibia = femur + segment(s2, c2) * l.femur_m;
    let foot = tibia + segment(s23, c23) * l.tibia_m;
    LegPoints {
        coax: leg.coax_in_body(geometry),
        femur: from_leg_frame(geometry, leg, &femur),
        tibia: from_leg_frame(geometry, leg, &tibia),
        foot: from_leg_frame(geometry, leg, &foot),
    }
}

/// The names of one leg's links in URDF and `/tf`, from the body outward:
/// `{leg}_coax_link`, `{leg}_femur_link`, `{leg}_tibia_link`, `{leg}_foot`.
pub const fn link_names(leg: LegId) -> [&'static str; 4] {
    const NAMES: [[&str; 4]; 4] = [
        ["lf_coax_link", "lf_femur_link", "lf_tibia_link", "lf_foot"],
        ["rf_coax_link", "rf_femur_link", "rf_tibia_link", "rf_foot"],
        ["lr_coax_link", "lr_femur_link", "lr_tibia_link", "lr_foot"],
        ["rr_coax_link", "rr_femur_link", "rr_tibia_link", "rr_foot"],
    ];
    NAMES[leg.index()]
}

/// Each of `leg`'s links relative to its parent (`base_link`, then the previous link), the URDF
/// kinematic chain: the coax joint at the coax axis point rotating about x, the femur joint
/// `side·coax_m` outward rotating about y, the tibia joint `femur_m` below it rotating about y,
/// and the foot fixed `tibia_m` below the tibia joint. Right legs use the same axes; only the
/// outward offset changes sign. Composing them gives [`forward_kinematics`].
pub fn link_transforms(
    geometry: &Geometry,
    leg: LegId,
    angles: &JointAngles,
) -> [nalgebra::Isometry3<f32>; 4] {
    use nalgebra::{Isometry3, Translation3, UnitQuaternion};
    let l = &geometry.leg;
    let x = Vector3::x_axis();
    let y = Vector3::y_axis();
    let joint = |origin: Vector3<f32>, rotation: UnitQuaternion<f32>| {
        Isometry3::from_parts(Translation3::from(origin), rotation)
    };
    [
        joint(
            leg.coax_in_body(geometry),
            UnitQuaternion::from_axis_angle(&x, angles.coax),
        ),
        joint(
            Vector3::new(0.0, leg.side() * l.coax_m, 0.0),
            UnitQuaternion::from_axis_angle(&y, angles.femur),
        ),
        joint(
            Vector3::new(0.0, 0.0, -l.femur_m),
            UnitQuaternion::from_axis_angle(&y, angles.tibia),
        ),
        joint(
            Vector3::new(0.0, 0.0, -l.tibia_m),
            UnitQuaternion::identity(),
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::RobotConfig;

    const G: Geometry = RobotConfig::SEED.geometry;

    fn check_round_trip(leg: LegId, target: Vector3<f32>) {
        let angles = inverse_kinematics(&G, leg, &target).expect("reachable");
        let points = forward_kinematics(&G, leg, &angles);
        assert!(
            (points.foot - target).norm() < 1e-5,
            "{leg:?}: {target:?} -> {angles:?} -> {:?}",
            points.foot
        );
    }

    #[test]
    fn zero_pose_has_zero_angles() {
        for leg in LegId::ALL {
            let foot = zero_pose_foot(&G, leg);
            let a = inverse_kinematics(&G, leg, &(foot + Vector3::new(0.0, 0.0, 1e-4)))
                .expect("reachable");
            assert!(a.coax.abs() < 1e-3 && a.femur.abs() < 0.05 && a.tibia.abs() < 0.1);
            let p = forward_kinematics(&G, leg, &JointAngles::default());
            assert!((p.foot - foot).norm() < 1e-6);
        }
    }

    #[test]
    fn round_trips_on_every_leg() {
        for leg in LegId::ALL {
            let stand = zero_pose_foot(&G, leg) + Vector3::new(0.0, 0.0, 0.0725);
            for d in [
                Vector3::new(0.0, 0.0, 0.0),
                Vector3::new(0.04, 0.0, 0.0),
                Vector3::new(-0.04, 0.02 * leg.side(), 0.02),
                Vector3::new(0.02, -0.03, -0.03),
            ] {
                check_round_trip(leg, stand + d);
            }
        }
    }

    #[test]
    fn right_legs_mirror_left_legs() {
        let left = LegId::LeftFront;
        let right = LegId::RightFront;
        let target = zero_pose_foot(&G, left) + Vector3::new(0.03, 0.02, 0.08);
        let mirrored = Vector3::new(target.x, -target.y, target.z);
        let a = inverse_kinematics(&G, left, &target).expect("reachable");
        let b = inverse_kinematics(&G, right, &mirrored).expect("reachable");
        assert_eq!(a.coax, -b.coax);
        assert_eq!(a.femur, b.femur);
        assert_eq!(a.tibia, b.tibia);
    }

    #[test]
    fn outward_target_moves_coax_outward_on_both_sides() {
        for leg in [LegId::LeftRear, LegId::RightRear] {
            let out = zero_pose_foot(&G, leg) + Vector3::new(0.0, 0.03 * leg.side(), 0.07);
            let a = inverse_kinematics(&G, leg, &out).expect("reachable");
            assert!(a.coax * leg.side() > 0.0, "{leg:?} {a:?}");
        }
    }

    #[test]
    fn unreachable_targets_are_errors() {
        let leg = LegId::LeftFront;
        let coax = leg.coax_in_body(&G);
        assert_eq!(inverse_kinematics(&G, leg, &coax), Err(IkError::InsideCoax));
        let far = zero_pose_foot(&G, leg) - Vector3::new(0.0, 0.0, 0.01);
        assert_eq!(inverse_kinematics(&G, leg, &far), Err(IkError::OutOfReach));
        let nan = Vector3::new(f32::NAN, 0.0, 0.0);
        assert_eq!(inverse_kinematics(&G, leg, &nan), Err(IkError::NotFinite));
    }

    #[test]
    fn link_chain_equals_forward_kinematics() {
        for leg in LegId::ALL {
            let a = JointAngles {
                coax: 0.3,
                femur: -0.4,
                tibia: -1.1,
            };
            let fk = forward_kinematics(&G, leg, &a);
            let [c, f, t, foot] = link_transforms(&G, leg, &a);
            let origin = nalgebra::Point3::origin();
            let chain = [c, c * f, c * f * t, c * f * t * foot];
            for (pose, expected) in chain.iter().zip([fk.coax, fk.femur, fk.tibia, fk.foot]) {
                assert!((pose.transform_point(&origin).coords - expected).norm() < 1e-6);
            }
        }
    }

    #[test]
    fn kinematics_from_the_solution_equal_kinematics_from_the_angles() {
        for leg in LegId::ALL {
            let target = zero_pose_foot(&G, leg) + Vector3::new(0.03, -0.02, 0.08);
            let (angles, trig) = solve(&G, leg, &target).unwrap();
            let a = points_from_trig(&G, leg, &trig);
            let b = forward_kinematics(&G, leg, &angles);
            for (p, q) in [(a.femur, b.femur), (a.tibia, b.tibia), (a.foot, b.foot)] {
                assert!((p - q).norm() < 1e-6, "{leg:?}");
            }
            assert!((a.foot - target).norm() < 1e-6);
        }
    }

    #[test]
    fn names_follow_the_design() {
        assert_eq!(LegId::RightRear.joint_name(Joint::Tibia), "rr_tibia");
        assert_eq!(LegId::LeftFront.joint_name(Joint::Coax), "lf_coax");
    }
}
