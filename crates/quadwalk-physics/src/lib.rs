//! # quadwalk-physics — the robot as a rigid-body simulation
//!
//! A [`Physics`] is the robot of a [`quadwalk_model::Robot`] (its URDF's links, inertias, joint
//! frames and limits and `<collision>` shapes; its calibration's servos) as a rapier3d
//! multibody standing on a ground with friction. It sits where the servo bus is (design §8):
//! it receives the PCA9685 pulse of each channel ([`Physics::set_pulses`]), reads each back
//! into a joint angle through the robot's calibration, and moves the joint with a hobby-servo
//! model (the robot files' [`quadwalk_model::ServoModel`]: stall torque, no-load speed,
//! deadband, reflected inertia). Each physics step
//! ([`Physics::step`], 1 kHz by default, independent of the control rate) measures the
//! [`MeasuredState`]: the body's true pose and velocity, each foot's contact, the joint
//! angles and torques.
//!
//! Deterministic: the same robot, parameters and pulses give the same states bit for bit on
//! the same machine (single-threaded rapier, fixed step).
//!
//! Units SI, frames REP-103 (x forward, y left, z up); the world's origin is on the ground
//! below the body's starting position.
#![deny(missing_docs)]
#![forbid(unsafe_code)]

mod imu;
mod physics;
mod servo;
mod terrain;
mod trial;
mod verdict;

pub use imu::{ImuParams, ImuReading};
pub use physics::{
    CHANNELS, FootContact, JointState, MeasuredState, Physics, PhysicsError, PhysicsParams,
    stand_pulses,
};
pub use servo::{angle_from_pulse, rad_per_us};
pub use terrain::{Feature, RoughPatch, Terrain, TerrainError};
pub use trial::{DIRECTIONS, Rig, TiltStats, Trial, pulses_of, walking};
pub use verdict::{ContactStats, FallReason, FallRule, Judge, Track, Verdict};
