//! # quadwalk-model — the robot described once
//!
//! A quadwalk robot is two files in one directory (the default one is `robot/` in this crate):
//!
//! - **`quadwalk.urdf`** — the body: links, joints, lengths and masses, in ROS's URDF, so that
//!   Foxglove and RViz can draw it and the logs carry it as `/robot_description`.
//! - **`calibration.toml`** — the servos: for each joint its PCA9685 channel, servo type and
//!   the degrees found by calibrating (home, offset, zero, limits), plus optional standing pose,
//!   gait and posture settings.
//!
//! [`Robot::load`] reads both and builds the core's [`RobotConfig`] from them, checking every
//! assumption the core makes; [`Robot::default_robot`] is the default robot embedded at compile
//! time, so the viewer needs no files; [`to_urdf`] writes a configuration back out as URDF;
//! [`edit_calibration`] writes calibration results back into the file, keeping its comments;
//! [`codegen::rust_source`] turns a configuration into Rust source for the firmware's `const`
//! configuration (the `quadwalk-config` crate does that at build time).
//!
//! ## The kinematic tree
//! Exactly the core's (see `quadwalk_core::leg::link_transforms`): `base_link`, and per leg
//! (`lf`, `rf`, `lr`, `rr`) the links `{leg}_coax_link`, `{leg}_femur_link`, `{leg}_tibia_link`,
//! `{leg}_foot`, joined by the revolute joints `{leg}_coax` (origin at the coax axis point,
//! axis `1 0 0`), `{leg}_femur` (origin `0 ±coax 0`, outward, axis `0 1 0`), `{leg}_tibia`
//! (origin `0 0 -femur`, axis `0 1 0`) and the fixed `{leg}_foot_joint` (origin `0 0 -tibia`).
//! No joint origin is rotated; joint angle 0 is the zero pose, every leg straight down. Any
//! other link or joint, a wrong axis or a leg that differs from the others is an error: the
//! core could not represent it.
//!
//! ## Where each number comes from
//! - Geometry: body length = 2·|x| and body width = 2·|y| of the coax origins, the segment
//!   lengths from the femur, tibia and foot origins; all four legs must agree within
//!   [`GEOMETRY_TOLERANCE_M`].
//! - Masses: `base_link`'s inertial is the body (mass at its inertial origin, the body's COM);
//!   each segment link's mass sits at the middle of its segment, as the core's COM model
//!   assumes; feet have none.
//! - Everything else from the calibration file. The URDF's joint limits are derived from the
//!   calibration ([`joint_limits_rad`]); [`Robot::limit_mismatches`] tells when they are stale.
//!
//! ## Errors
//! Every failure is a [`ModelError`] naming the file and, where known, the line, on one line
//! (`robot/calibration.toml:57: servo `lf_tibia`: zero lies outside the limits`).
//!
//! ## Units and frames
//! SI units (metres, kilograms, radians) in the URDF and the API; servo degrees and PCA9685 ticks
//! in the calibration file, as on the servo tester. Frames follow ROS REP-103: x forward, y left,
//! z up, origin at the centre of the four coax axes.
#![deny(missing_docs)]
#![forbid(unsafe_code)]

mod calibration;
pub mod cli;
pub mod codegen;
mod edit;
mod error;
mod lines;
mod physical;
mod robot;
mod servo_model;
mod urdf;

pub use calibration::to_calibration_toml;
pub use edit::{ServoEdit, edit_calibration};
pub use error::{ErrorKind, ModelError};
pub use physical::{
    Collision, CollisionShape, InertialProps, JointProps, LinkProps, PhysicalModel,
};
pub use robot::{
    CALIBRATION_FILE, DEFAULT_CALIBRATION, DEFAULT_URDF, LIMIT_TOLERANCE_RAD, LimitMismatch, Robot,
    URDF_FILE,
};
pub use servo_model::{ARMATURE_KG_M2, KG_CM_NM, ServoModel, ServoModels};
pub use urdf::{
    BASE_LINK, GEOMETRY_TOLERANCE_M, MASS_TOLERANCE_KG, foot_joint_name, joint_limits_rad,
    servo_effort_nm, to_urdf,
};

/// The core's configuration type, re-exported for convenience.
pub use quadwalk_core::RobotConfig;
