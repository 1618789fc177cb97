//! # quadwalk-config — the robot's configuration as a `const`
//!
//! The firmware cannot parse URDF or TOML, so this crate's build script does it on the host:
//! it reads the robot directory (`crates/quadwalk-model/robot/` by default, or the directory
//! in the environment variable `QUADWALK_ROBOT_DIR`, absolute or relative to this crate),
//! validates it with `quadwalk-model` exactly as the viewer does, and writes the resulting
//! [`quadwalk_core::RobotConfig`] as Rust source. The result is [`ROBOT`], bit for bit the
//! configuration `quadwalk_model::Robot::load` gives for the same files.
//!
//! Editing `quadwalk.urdf` or `calibration.toml` rebuilds this crate; an invalid file fails
//! the build with the loader's one-line error (`FILE:LINE: message`).
//!
//! `no_std`, no heap, nothing but `quadwalk-core` at run time.
#![no_std]
#![deny(missing_docs)]
#![forbid(unsafe_code)]

include!(concat!(env!("OUT_DIR"), "/robot.rs"));
