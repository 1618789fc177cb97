//! # quadwalk-core — the robot's brain
//!
//! One `no_std`, allocation-free, `f32` crate that turns steering commands into twelve servo
//! pulses. The Teensy firmware runs it on the robot; the viewer runs the very same code on the
//! desktop; the same inputs give the same joint commands, bit for bit, on both (every
//! transcendental function comes from `libm`).
//!
//! ## Data flow
//! [`Command`] (steering, gait, mode) → [`Body::tick`] → foot targets → [`leg`] IK → joint
//! angles → [`servo`] calibration → PCA9685 ticks, all in one [`TickOutput`]. Nothing
//! downstream reaches back up. The caller owns time: `tick` takes `dt`; there is no clock and
//! no global state.
//!
//! ## Concepts
//! - **config** — [`RobotConfig`]: geometry, masses, standing pose, gait parameters, servo
//!   calibrations; plain `const` data. [`RobotConfig::SEED`] is the seed robot.
//! - **leg** — [`LegId`], [`Joint`], closed-form [`inverse_kinematics`] with a typed
//!   [`IkError`], and [`forward_kinematics`] of every joint. Right legs are mirrored in one place.
//! - **gait** — [`Gait`] phase offsets, the ground's [`StepMotion`] during stance, and the seed's
//!   Bézier [`step_curve`].
//! - **steering** — [`Steering`] inputs with validation and slew, and the turning geometry
//!   ([`step_motion`]): every stance foot moves on its own arc about one turn centre.
//! - **stability** — [`center_of_mass`], [`SupportPolygon`] and its signed margin, and the
//!   helpers of the COM compensation.
//! - **servo** — [`ServoCalibration`] (joint angle → servo degrees → ticks, clamps reported) and
//!   timed moves with the seed's trapezoidal ramp ([`TimedMove`]).
//! - **body** — [`Body`]: the state machine, the gait clock, posture, COM compensation and
//!   odometry, one [`Body::tick`] at a time.
//! - **attitude** — [`Attitude`]: the body's roll and pitch from an IMU (a Mahony filter); the
//!   robot application runs it and hands its estimate to the tick.
//! - **balance** — [`Measurement`] (the measured attitude, an optional input of
//!   [`Body::tick_measured`]), [`BalanceParams`]; its parts `levelling` ([`Levelling`]: the
//!   body turned level on a slope), `fall` (the fall and upright tests) and `gravity` (the
//!   measured gravity, low-passed, the COM is projected along). The body runs them and the
//!   safe crouch.
//!
//! ## Units and frames
//! SI everywhere: metres, radians, seconds (servo degrees exist only in [`servo`]). Frames follow
//! ROS REP-103: the body frame has its origin at the centre of the rectangle of the four coax
//! axes, +x forward, +y left, +z up. The footprint frame lies on the ground under the body's
//! neutral position (see [`body`]). Joint angle 0 is the zero pose, every leg straight down.
#![no_std]
#![deny(missing_docs)]
// One audited `unsafe` block: the FPU's square root instruction (`fpu`).
#![deny(unsafe_code)]

pub mod attitude;
pub mod balance;
pub mod body;
pub mod config;
mod fpu;
pub mod gait;
pub mod leg;
pub mod planner;
pub mod servo;
pub mod stability;
pub mod steering;

pub use attitude::{Attitude, AttitudeGains, roll_pitch_yaw};
pub use balance::{BalanceParams, Levelling, Measurement};
pub use body::{
    Body, BodyState, Command, CommandError, FootState, MAX_DT_S, Mode, SHIFT_TIME_S, TickOutput,
};
pub use config::{
    ConfigError, ConfigField, GaitParams, GaitTiming, Geometry, LegGeometry, MassModel,
    MotionLimits, PostureLimits, RobotConfig, StandingPose, speed_from_s_per_60deg,
};
pub use gait::{Gait, StepMotion, step_curve};
pub use leg::{
    IkError, Joint, JointAngles, LegId, LegPoints, forward_kinematics, inverse_kinematics,
};
pub use servo::{
    CalibrationError, Clamp, Direction, JointCommand, Pca9685, ServoCalibration, ServoKind,
    TimedMove, trapezoid,
};
pub use stability::{SupportPolygon, center_of_mass};
pub use steering::{Input, Steering, SteeringError, step_motion};

/// The nalgebra types this crate's API uses.
pub use nalgebra::{Isometry3, UnitQuaternion, Vector2, Vector3};
