//! URDF ↔ the core's geometry and mass model.
//!
//! Reading checks that the URDF is exactly quadwalk's kinematic tree (names from
//! [`quadwalk_core::leg`]), then takes the lengths from the joint origins and the masses from the
//! links' inertials. Writing builds the same tree from a [`RobotConfig`] with urdf-rs.

use crate::error::{ErrorKind, ModelError};
use crate::lines::{line_of_xml_element, one_line};
use quadwalk_core::leg::link_names;
use quadwalk_core::{
    Geometry, Joint, LegGeometry, LegId, MassModel, RobotConfig, ServoCalibration, ServoKind,
};
use urdf_rs::{
    Axis, Collision, Color, Geometry as Shape, Inertia, Inertial, JointLimit, JointType, Link,
    LinkName, Mass, Material, Pose, Vec3, Vec4, Visual,
};

/// Lengths of the four legs must agree within this, metres.
pub const GEOMETRY_TOLERANCE_M: f64 = 1e-6;
/// Masses of the four legs must agree within this, kilograms.
pub const MASS_TOLERANCE_KG: f64 = 1e-6;
/// Joint axes and origin rotations must match within this.
const AXIS_TOLERANCE: f64 = 1e-9;

/// Joint torque limit written for a servo type, N·m: the class's datasheet stall torque
/// ([`crate::ServoModel::SERVO_20KG`], [`crate::ServoModel::SERVO_35KG`]; 21.5 kg·cm ≈ 2.11
/// N·m, 35 kg·cm ≈ 3.43 N·m). The joint's speed limit is its servo's no-load speed, the
/// configuration's (`RobotConfig::limits`, from the robot files' servo models).
pub fn servo_effort_nm(kind: ServoKind) -> f64 {
    let model = match kind {
        ServoKind::Servo20Kg => crate::ServoModel::SERVO_20KG,
        ServoKind::Servo35Kg => crate::ServoModel::SERVO_35KG,
    };
    wide(model.stall_torque_nm)
}

/// The name of the fixed joint between a leg's tibia and its foot, e.g. `lf_foot_joint`.
pub fn foot_joint_name(leg: LegId) -> &'static str {
    const NAMES: [&str; 4] = [
        "lf_foot_joint",
        "rf_foot_joint",
        "lr_foot_joint",
        "rr_foot_joint",
    ];
    NAMES[leg.index()]
}

/// The name of the body link.
pub const BASE_LINK: &str = "base_link";

/// A joint's limits `[lower, upper]` in radians from its servo's calibration:
/// the joint angles of `min_deg` and `max_deg`, ordered (a negative direction swaps them).
pub fn joint_limits_rad(servo: &ServoCalibration) -> [f32; 2] {
    let a = servo.angle_from_degrees(servo.min_deg);
    let b = servo.angle_from_degrees(servo.max_deg);
    if a <= b { [a, b] } else { [b, a] }
}

/// What a URDF says about the robot.
#[derive(Clone, Debug)]
pub(crate) struct UrdfRobot {
    pub name: String,
    pub geometry: Geometry,
    pub mass: MassModel,
    /// `[lower, upper]` of each revolute joint, `[leg][joint]`.
    pub limits_rad: [[[f64; 2]; 3]; 4],
}

/// The lengths one leg's joint origins give.
#[derive(Clone, Copy)]
struct LegLengths {
    half_length: f64,
    half_width: f64,
    coax: f64,
    femur: f64,
    tibia: f64,
}

struct Reader<'a> {
    text: &'a str,
    file: &'a str,
}

impl Reader<'_> {
    fn joint_error(&self, joint: &str, kind: ErrorKind) -> ModelError {
        ModelError::new(
            self.file,
            line_of_xml_element(self.text, "joint", joint),
            kind,
        )
    }

    fn link_error(&self, link: &str, kind: ErrorKind) -> ModelError {
        ModelError::new(
            self.file,
            line_of_xml_element(self.text, "link", link),
            kind,
        )
    }
}

/// The joints of one leg from the body outward with their parent, child, type and axis.
fn leg_chain(leg: LegId) -> [(&'static str, &'static str, &'static str, Option<[f64; 3]>); 4] {
    let links = link_names(leg);
    [
        (
            leg.joint_name(Joint::Coax),
            BASE_LINK,
            links[0],
            Some([1.0, 0.0, 0.0]),
        ),
        (
            leg.joint_name(Joint::Femur),
            links[0],
            links[1],
            Some([0.0, 1.0, 0.0]),
        ),
        (
            leg.joint_name(Joint::Tibia),
            links[1],
            links[2],
            Some([0.0, 1.0, 0.0]),
        ),
        (foot_joint_name(leg), links[2], links[3], None),
    ]
}

fn type_name(t: &JointType) -> &'static str {
    match t {
        JointType::Revolute => "revolute",
        JointType::Continuous => "continuous",
        JointType::Prismatic => "prismatic",
        JointType::Fixed => "fixed",
        JointType::Floating => "floating",
        JointType::Planar => "planar",
        JointType::Spherical => "spherical",
    }
}

fn near(a: f64, b: f64, tolerance: f64) -> bool {
    (a - b).abs() <= tolerance
}

fn near3(a: &[f64; 3], b: &[f64; 3], tolerance: f64) -> bool {
    a.iter().zip(b).all(|(x, y)| near(*x, *y, tolerance))
}

/// The 1-based line in an urdf-rs parse error (RustyXML says `Line: N, Column: M`).
fn xml_error_line(message: &str) -> Option<usize> {
    let rest = &message[message.find("Line: ")? + "Line: ".len()..];
    let digits: String = rest.chars().take_while(char::is_ascii_digit).collect();
    digits.parse().ok()
}

/// Reads a URDF text with urdf-rs; an XML error names `file` and, where urdf-rs says, the line.
pub(crate) fn read(text: &str, file: &str) -> Result<urdf_rs::Robot, ModelError> {
    urdf_rs::read_from_string(text).map_err(|e| {
        let message = one_line(&e.to_string());
        ModelError::new(file, xml_error_line(&message), ErrorKind::Xml { message })
    })
}

/// Parses and checks a URDF against quadwalk's kinematic model.
pub(crate) fn parse(text: &str, file: &str) -> Result<UrdfRobot, ModelError> {
    let r = Reader { text, file };
    let robot = read(text, file)?;

    // Names: every link and joint once, nothing missing, nothing extra.
    let mut expected_links = vec![BASE_LINK];
    let mut expected_joints = Vec::new();
    for leg in LegId::ALL {
        expected_links.extend(link_names(leg));
        expected_joints.extend(leg_chain(leg).map(|j| j.0));
    }
    let mut seen = std::collections::BTreeSet::new();
    for link in &robot.links {
        if !seen.insert(link.name.as_str()) {
            return Err(r.link_error(&link.name, ErrorKind::Duplicate(link.name.clone())));
        }
        if !expected_links.contains(&link.name.as_str()) {
            return Err(r.link_error(&link.name, ErrorKind::ExtraLink(link.name.clone())));
        }
    }
    seen.clear();
    for joint in &robot.joints {
        if !seen.insert(joint.name.as_str()) {
            return Err(r.joint_error(&joint.name, ErrorKind::Duplicate(joint.name.clone())));
        }
        if !expected_joints.contains(&joint.name.as_str()) {
            return Err(r.joint_error(&joint.name, ErrorKind::ExtraJoint(joint.name.clone())));
        }
    }
    let link = |name: &str| -> Result<&Link, ModelError> {
        robot
            .links
            .iter()
            .find(|l| l.name == name)
            .ok_or_else(|| ModelError::new(file, None, ErrorKind::MissingLink(name.to_owned())))
    };
    let joint =
        |name: &str| -> Result<&urdf_rs::Joint, ModelError> {
            robot.joints.iter().find(|j| j.name == name).ok_or_else(|| {
                ModelError::new(file, None, ErrorKind::MissingJoint(name.to_owned()))
            })
        };
    for name in &expected_links {
        link(name)?;
    }

    // Structure, axes and origins of every leg.
    let mut lengths = Vec::with_capacity(4);
    let mut limits_rad = [[[0.0; 2]; 3]; 4];
    for leg in LegId::ALL {
        let mut origins = [[0.0f64; 3]; 4];
        for (i, (name, parent, child, axis)) in leg_chain(leg).into_iter().enumerate() {
            let j = joint(name)?;
            let structure = |what, expected: &str, found: &str| {
                r.joint_error(
                    name,
                    ErrorKind::WrongStructure {
                        joint: name.to_owned(),
                        what,
                        expected: expected.to_owned(),
                        found: found.to_owned(),
                    },
                )
            };
            let expected_type = if axis.is_some() { "revolute" } else { "fixed" };
            if type_name(&j.joint_type) != expected_type {
                return Err(structure("type", expected_type, type_name(&j.joint_type)));
            }
            if j.parent.link != parent {
                return Err(structure("parent", parent, &j.parent.link));
            }
            if j.child.link != child {
                return Err(structure("child", child, &j.child.link));
            }
            if let Some(axis) = axis {
                if !near3(&j.axis.xyz.0, &axis, AXIS_TOLERANCE) {
                    return Err(r.joint_error(
                        name,
                        ErrorKind::WrongAxis {
                            joint: name.to_owned(),
                            expected: axis,
                            found: j.axis.xyz.0,
                        },
                    ));
                }
                let [lower, upper] = [j.limit.lower, j.limit.upper];
                if !(lower.is_finite() && upper.is_finite() && lower <= upper) {
                    return Err(r.joint_error(
                        name,
                        ErrorKind::InvertedLimits {
                            joint: name.to_owned(),
                            lower,
                            upper,
                        },
                    ));
                }
                limits_rad[leg.index()][i] = [lower, upper];
            }
            if !near3(&j.origin.rpy.0, &[0.0; 3], AXIS_TOLERANCE) {
                return Err(r.joint_error(
                    name,
                    ErrorKind::RotatedOrigin {
                        joint: name.to_owned(),
                        found: j.origin.rpy.0,
                    },
                ));
            }
            if let Some(bad) = j.origin.xyz.0.iter().find(|v| !v.is_finite()) {
                return Err(r.joint_error(
                    name,
                    ErrorKind::BadLength {
                        joint: name.to_owned(),
                        quantity: "origin",
                        value: *bad,
                    },
                ));
            }
            origins[i] = j.origin.xyz.0;
        }
        lengths.push(leg_lengths(&r, leg, &origins)?);
    }

    // All four legs alike.
    let reference = lengths[0];
    for leg in LegId::ALL {
        let l = lengths[leg.index()];
        let chain = leg_chain(leg);
        for (value, reference, joint, quantity) in [
            (
                l.half_length,
                reference.half_length,
                chain[0].0,
                "half body length",
            ),
            (
                l.half_width,
                reference.half_width,
                chain[0].0,
                "half body width",
            ),
            (l.coax, reference.coax, chain[1].0, "coax length"),
            (l.femur, reference.femur, chain[2].0, "femur length"),
            (l.tibia, reference.tibia, chain[3].0, "tibia length"),
        ] {
            if !near(value, reference, GEOMETRY_TOLERANCE_M) {
                return Err(r.joint_error(
                    joint,
                    ErrorKind::LegsDisagree {
                        name: joint.to_owned(),
                        quantity,
                        value,
                        reference,
                    },
                ));
            }
        }
    }
    let geometry = Geometry {
        body_length_m: (2.0 * reference.half_length) as f32,
        body_width_m: (2.0 * reference.half_width) as f32,
        leg: LegGeometry {
            coax_m: reference.coax as f32,
            femur_m: reference.femur as f32,
            tibia_m: reference.tibia as f32,
        },
    };

    // Masses: the body at its COM, each segment at its midpoint, none in the feet.
    let base = link(BASE_LINK)?;
    let body_kg = checked_mass(&r, base)?;
    let mut segment_kg = [[0.0f64; 3]; 4];
    for leg in LegId::ALL {
        let l = lengths[leg.index()];
        let names = link_names(leg);
        let midpoints = [
            [0.0, leg.side() as f64 * 0.5 * l.coax, 0.0],
            [0.0, 0.0, -0.5 * l.femur],
            [0.0, 0.0, -0.5 * l.tibia],
        ];
        for (i, midpoint) in midpoints.iter().enumerate() {
            let segment = link(names[i])?;
            let mass = checked_mass(&r, segment)?;
            let origin = segment.inertial.origin.xyz.0;
            if mass > 0.0 && !near3(&origin, midpoint, GEOMETRY_TOLERANCE_M) {
                return Err(r.link_error(
                    names[i],
                    ErrorKind::InertialOffCentre {
                        link: names[i].to_owned(),
                        expected: *midpoint,
                        found: origin,
                    },
                ));
            }
            let reference = segment_kg[0][i];
            if leg.index() > 0 && !near(mass, reference, MASS_TOLERANCE_KG) {
                return Err(r.link_error(
                    names[i],
                    ErrorKind::LegsDisagree {
                        name: names[i].to_owned(),
                        quantity: "mass (kg)",
                        value: mass,
                        reference,
                    },
                ));
            }
            segment_kg[leg.index()][i] = mass;
        }
        let foot = link(names[3])?;
        let mass = checked_mass(&r, foot)?;
        if mass != 0.0 {
            return Err(r.link_error(
                names[3],
                ErrorKind::FootMass {
                    link: names[3].to_owned(),
                    mass,
                },
            ));
        }
    }
    let com = base.inertial.origin.xyz.0;
    let mass = MassModel {
        body_kg: body_kg as f32,
        body_com_m: [com[0] as f32, com[1] as f32, com[2] as f32],
        coax_kg: segment_kg[0][0] as f32,
        femur_kg: segment_kg[0][1] as f32,
        tibia_kg: segment_kg[0][2] as f32,
    };
    Ok(UrdfRobot {
        name: robot.name,
        geometry,
        mass,
        limits_rad,
    })
}

fn checked_mass(r: &Reader<'_>, link: &Link) -> Result<f64, ModelError> {
    let mass = link.inertial.mass.value;
    let origin_ok = link.inertial.origin.xyz.0.iter().all(|v| v.is_finite());
    if !(mass.is_finite() && mass >= 0.0 && origin_ok) {
        return Err(r.link_error(
            &link.name,
            ErrorKind::BadMass {
                link: link.name.clone(),
                mass,
            },
        ));
    }
    Ok(mass)
}

/// The lengths one leg's four joint origins give, each signed toward where the leg must be.
fn leg_lengths(
    r: &Reader<'_>,
    leg: LegId,
    origins: &[[f64; 3]; 4],
) -> Result<LegLengths, ModelError> {
    let chain = leg_chain(leg);
    let side = f64::from(leg.side());
    let front = if leg.is_front() { 1.0 } else { -1.0 };
    let [coax, femur, tibia, foot] = origins;
    let misplaced = |i: usize, expected| {
        r.joint_error(
            chain[i].0,
            ErrorKind::MisplacedOrigin {
                joint: chain[i].0.to_owned(),
                expected,
                found: origins[i],
            },
        )
    };
    let positive = |i: usize, quantity, value: f64| {
        if value > 0.0 {
            Ok(value)
        } else {
            Err(r.joint_error(
                chain[i].0,
                ErrorKind::BadLength {
                    joint: chain[i].0.to_owned(),
                    quantity,
                    value,
                },
            ))
        }
    };
    let zero = |v: f64| near(v, 0.0, GEOMETRY_TOLERANCE_M);
    if !zero(coax[2]) {
        return Err(misplaced(0, "(±body_length/2, ±body_width/2, 0)"));
    }
    if !(zero(femur[0]) && zero(femur[2])) {
        return Err(misplaced(1, "(0, ±coax_length, 0), outward"));
    }
    if !(zero(tibia[0]) && zero(tibia[1])) {
        return Err(misplaced(2, "(0, 0, -femur_length)"));
    }
    if !(zero(foot[0]) && zero(foot[1])) {
        return Err(misplaced(3, "(0, 0, -tibia_length)"));
    }
    Ok(LegLengths {
        half_length: positive(
            0,
            "half body length (x toward the leg's end)",
            front * coax[0],
        )?,
        half_width: positive(
            0,
            "half body width (y toward the leg's side)",
            side * coax[1],
        )?,
        coax: positive(1, "coax length (y outward)", side * femur[1])?,
        femur: positive(2, "femur length (-z)", -tibia[2])?,
        tibia: positive(3, "tibia length (-z)", -foot[2])?,
    })
}

// ---------------------------------------------------------------------------------------------
// Writing

/// An f32 as the f64 of its shortest decimal form, so the URDF reads `0.141`, not
/// `0.14100000262260437`, and reads back to the same f32.
pub(crate) fn wide(v: f32) -> f64 {
    format!("{v}").parse().unwrap_or(f64::from(v))
}

/// Rounds to four significant digits (inertia tensors are estimates; keep the file readable).
fn sig4(v: f64) -> f64 {
    format!("{v:.3e}").parse().unwrap_or(v)
}

/// Rounds a visual's dimension to 0.1 mm.
fn tenth_mm(v: f64) -> f64 {
    format!("{v:.4}").parse().unwrap_or(v)
}

/// What urdf-rs writes for a massless link's inertial and a fixed joint's axis and limit, which
/// URDF lets one leave out: removed from the output to keep it readable.
const MASSLESS_INERTIAL: &str = "    <inertial>
      <origin xyz=\"0 0 0\" rpy=\"0 0 0\"/>
      <mass value=\"0\"/>
      <inertia ixx=\"0\" ixy=\"0\" ixz=\"0\" iyy=\"0\" iyz=\"0\" izz=\"0\"/>
    </inertial>
";
const FIXED_AXIS_AND_LIMIT: &str = "    <axis xyz=\"1 0 0\"/>
    <limit lower=\"0\" upper=\"0\" effort=\"0\" velocity=\"0\"/>
";

const BODY_HEIGHT_M: f64 = 0.035;
const BODY_MARGIN_M: f64 = 0.03;
const COAX_RADIUS_M: f64 = 0.014;
const FEMUR_RADIUS_M: f64 = 0.012;
const TIBIA_RADIUS_M: f64 = 0.008;
const JOINT_RADIUS_M: f64 = 0.018;
const KNEE_RADIUS_M: f64 = 0.015;
/// The foot's sphere (visual and collision). Its collision sphere sits on the foot point (its
/// centre one radius above it), so that with the tibia upright the ground touches the foot point,
/// as the core's kinematics assume.
const FOOT_RADIUS_M: f64 = 0.012;

fn pose(xyz: [f64; 3], rpy: [f64; 3]) -> Pose {
    Pose {
        xyz: Vec3(xyz),
        rpy: Vec3(rpy),
    }
}

fn material(name: &str) -> Material {
    let rgba = match name {
        "body" => [0.30, 0.32, 0.36, 1.0],
        "coax" => [0.95, 0.55, 0.10, 1.0],
        "femur" => [0.20, 0.45, 0.85, 1.0],
        "tibia" => [0.85, 0.85, 0.85, 1.0],
        "foot" => [0.05, 0.05, 0.05, 1.0],
        _ => [0.15, 0.15, 0.15, 1.0],
    };
    Material {
        name: name.to_owned(),
        color: Some(Color { rgba: Vec4(rgba) }),
        texture: None,
    }
}

fn visual(name: &str, origin: Pose, geometry: Shape, material_name: &str) -> Visual {
    Visual {
        name: Some(name.to_owned()),
        origin,
        geometry,
        material: Some(material(material_name)),
    }
}

/// A solid box's inertia about its centre.
fn box_inertia(mass: f64, [x, y, z]: [f64; 3]) -> Inertia {
    Inertia {
        ixx: sig4(mass * (y * y + z * z) / 12.0),
        iyy: sig4(mass * (x * x + z * z) / 12.0),
        izz: sig4(mass * (x * x + y * y) / 12.0),
        ixy: 0.0,
        ixz: 0.0,
        iyz: 0.0,
    }
}

/// A solid cylinder's inertia about its centre, its axis along `axis` (0 = x, 1 = y, 2 = z).
fn cylinder_inertia(mass: f64, radius: f64, length: f64, axis: usize) -> Inertia {
    let along = sig4(mass * radius * radius / 2.0);
    let across = sig4(mass * (3.0 * radius * radius + length * length) / 12.0);
    let d = |i| if i == axis { along } else { across };
    Inertia {
        ixx: d(0),
        iyy: d(1),
        izz: d(2),
        ixy: 0.0,
        ixz: 0.0,
        iyz: 0.0,
    }
}

fn inertial(mass: f64, origin: [f64; 3], inertia: Inertia) -> Inertial {
    Inertial {
        origin: pose(origin, [0.0; 3]),
        mass: Mass { value: mass },
        inertia,
    }
}

fn link(name: &str, inertial: Inertial, visual: Vec<Visual>, collision: Vec<Collision>) -> Link {
    Link {
        name: name.to_owned(),
        inertial,
        visual,
        collision,
    }
}

fn collision(name: &str, origin: Pose, geometry: Shape) -> Collision {
    Collision {
        name: Some(name.to_owned()),
        origin,
        geometry,
    }
}

fn joint(
    name: &str,
    joint_type: JointType,
    origin: [f64; 3],
    (parent, child): (&str, &str),
    axis: [f64; 3],
    limit: JointLimit,
) -> urdf_rs::Joint {
    urdf_rs::Joint {
        name: name.to_owned(),
        joint_type,
        origin: pose(origin, [0.0; 3]),
        parent: LinkName {
            link: parent.to_owned(),
        },
        child: LinkName {
            link: child.to_owned(),
        },
        axis: Axis { xyz: Vec3(axis) },
        limit,
        calibration: None,
        dynamics: None,
        mimic: None,
        safety_controller: None,
    }
}

/// The URDF of a robot configuration: quadwalk's links and joints, limits from the servo
/// calibration, inertials that reproduce the core's centre-of-mass model, simple visuals, and
/// collision shapes for a physics simulation: the body's box, a cylinder along each segment
/// (the tibia's ends at the foot sphere's centre) and the foot's sphere resting on the foot point.
pub fn to_urdf(config: &RobotConfig, name: &str) -> Result<String, ModelError> {
    let g = &config.geometry;
    let l = &g.leg;
    let m = &config.mass;
    let (coax, femur, tibia) = (wide(l.coax_m), wide(l.femur_m), wide(l.tibia_m));
    let body_size = [
        tenth_mm(wide(g.body_length_m) + BODY_MARGIN_M),
        tenth_mm(wide(g.body_width_m) + BODY_MARGIN_M),
        BODY_HEIGHT_M,
    ];
    let body_kg = wide(m.body_kg);
    let mut links = vec![link(
        BASE_LINK,
        inertial(
            body_kg,
            m.body_com_m.map(wide),
            box_inertia(body_kg, body_size),
        ),
        vec![visual(
            "body",
            pose([0.0; 3], [0.0; 3]),
            Shape::Box {
                size: Vec3(body_size),
            },
            "body",
        )],
        vec![collision(
            "body",
            pose([0.0; 3], [0.0; 3]),
            Shape::Box {
                size: Vec3(body_size),
            },
        )],
    )];
    let mut joints = Vec::new();
    let half_pi = std::f64::consts::FRAC_PI_2;
    for leg in LegId::ALL {
        let names = link_names(leg);
        let side = f64::from(leg.side());
        let sphere = |radius| Shape::Sphere { radius };
        let (coax_kg, femur_kg, tibia_kg) = (wide(m.coax_kg), wide(m.femur_kg), wide(m.tibia_kg));
        // The tibia's collision cylinder runs from the knee to the foot sphere's centre.
        let shank = tenth_mm(tibia - FOOT_RADIUS_M);
        links.push(link(
            names[0],
            inertial(
                coax_kg,
                [0.0, side * wide(0.5 * l.coax_m), 0.0],
                cylinder_inertia(coax_kg, COAX_RADIUS_M, coax, 1),
            ),
            vec![
                visual(
                    "coax_servo",
                    pose([0.0; 3], [0.0; 3]),
                    sphere(JOINT_RADIUS_M),
                    "joint",
                ),
                visual(
                    "coax",
                    pose([0.0, side * wide(0.5 * l.coax_m), 0.0], [half_pi, 0.0, 0.0]),
                    Shape::Cylinder {
                        radius: COAX_RADIUS_M,
                        length: coax,
                    },
                    "coax",
                ),
            ],
            vec![collision(
                "coax",
                pose([0.0, side * wide(0.5 * l.coax_m), 0.0], [half_pi, 0.0, 0.0]),
                Shape::Cylinder {
                    radius: COAX_RADIUS_M,
                    length: coax,
                },
            )],
        ));
        links.push(link(
            names[1],
            inertial(
                femur_kg,
                [0.0, 0.0, -wide(0.5 * l.femur_m)],
                cylinder_inertia(femur_kg, FEMUR_RADIUS_M, femur, 2),
            ),
            vec![
                visual(
                    "hip",
                    pose([0.0; 3], [0.0; 3]),
                    sphere(JOINT_RADIUS_M),
                    "joint",
                ),
                visual(
                    "femur",
                    pose([0.0, 0.0, -wide(0.5 * l.femur_m)], [0.0; 3]),
                    Shape::Cylinder {
                        radius: FEMUR_RADIUS_M,
                        length: femur,
                    },
                    "femur",
                ),
            ],
            vec![collision(
                "femur",
                pose([0.0, 0.0, -wide(0.5 * l.femur_m)], [0.0; 3]),
                Shape::Cylinder {
                    radius: FEMUR_RADIUS_M,
                    length: femur,
                },
            )],
        ));
        links.push(link(
            names[2],
            inertial(
                tibia_kg,
                [0.0, 0.0, -wide(0.5 * l.tibia_m)],
                cylinder_inertia(tibia_kg, TIBIA_RADIUS_M, tibia, 2),
            ),
            vec![
                visual(
                    "knee",
                    pose([0.0; 3], [0.0; 3]),
                    sphere(KNEE_RADIUS_M),
                    "joint",
                ),
                visual(
                    "tibia",
                    pose([0.0, 0.0, -wide(0.5 * l.tibia_m)], [0.0; 3]),
                    Shape::Cylinder {
                        radius: TIBIA_RADIUS_M,
                        length: tibia,
                    },
                    "tibia",
                ),
            ],
            vec![collision(
                "tibia",
                pose([0.0, 0.0, -tenth_mm(0.5 * shank)], [0.0; 3]),
                Shape::Cylinder {
                    radius: TIBIA_RADIUS_M,
                    length: shank,
                },
            )],
        ));
        links.push(link(
            names[3],
            Inertial::default(),
            vec![visual(
                "foot",
                pose([0.0; 3], [0.0; 3]),
                sphere(FOOT_RADIUS_M),
                "foot",
            )],
            vec![collision(
                "foot",
                pose([0.0, 0.0, FOOT_RADIUS_M], [0.0; 3]),
                Shape::Sphere {
                    radius: FOOT_RADIUS_M,
                },
            )],
        ));

        let coax_origin = leg.coax_in_body(g);
        let chain = leg_chain(leg);
        let limit = |joint: Joint| {
            let servo = config.servo(leg, joint);
            let [lower, upper] = joint_limits_rad(servo);
            JointLimit {
                lower: wide(lower),
                upper: wide(upper),
                effort: servo_effort_nm(servo.kind),
                velocity: wide(config.limits.no_load_rad_s(servo.kind)),
                ..JointLimit::default()
            }
        };
        let origins = [
            [wide(coax_origin.x), wide(coax_origin.y), 0.0],
            [0.0, side * coax, 0.0],
            [0.0, 0.0, -femur],
            [0.0, 0.0, -tibia],
        ];
        for (i, (joint_name, parent, child, axis)) in chain.into_iter().enumerate() {
            let (joint_type, axis, limit) = match (axis, Joint::ALL.get(i)) {
                (Some(axis), Some(j)) => (JointType::Revolute, axis, limit(*j)),
                _ => (JointType::Fixed, [1.0, 0.0, 0.0], JointLimit::default()),
            };
            joints.push(joint(
                joint_name,
                joint_type,
                origins[i],
                (parent, child),
                axis,
                limit,
            ));
        }
    }
    let robot = urdf_rs::Robot {
        name: name.to_owned(),
        version: None,
        links,
        joints,
        materials: Vec::new(),
    };
    let body = urdf_rs::write_to_string(&robot).map_err(|e| {
        ModelError::new(
            "<generated URDF>",
            None,
            ErrorKind::WriteUrdf {
                message: one_line(&e.to_string()),
            },
        )
    })?;
    let body = body
        .replace(MASSLESS_INERTIAL, "")
        .replace(FIXED_AXIS_AND_LIMIT, "");
    Ok(format!(
        "<?xml version=\"1.0\"?>\n<!-- Generated by quadwalk-model from the robot configuration \
         (REP-103 frames: x forward, y left, z up; SI units). -->\n{body}\n"
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wide_keeps_the_short_decimal() {
        assert_eq!(wide(0.141), 0.141);
        assert_eq!(wide(0.1065) as f32, 0.1065f32);
        assert_eq!(wide(-0.02), -0.02);
    }

    #[test]
    fn limits_follow_the_direction() {
        let seed = RobotConfig::SEED;
        let [lo, hi] = joint_limits_rad(seed.servo(LegId::LeftFront, Joint::Tibia));
        assert!((lo + std::f32::consts::PI).abs() < 1e-6);
        assert!((hi - 10f32.to_radians()).abs() < 1e-6);
        let [lo, hi] = joint_limits_rad(seed.servo(LegId::RightFront, Joint::Coax));
        assert!((lo + 35f32.to_radians()).abs() < 1e-6 && (hi - 85f32.to_radians()).abs() < 1e-6);
    }

    #[test]
    fn xml_lines_are_found_in_parser_messages() {
        assert_eq!(
            xml_error_line("Parse error; Line: 12, Column: 3, Reason: x"),
            Some(12)
        );
        assert_eq!(xml_error_line("no line"), None);
    }
}
