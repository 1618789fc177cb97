//! Shared helpers of the integration tests.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use quadwalk_core::RobotConfig;
use quadwalk_model::{DEFAULT_CALIBRATION, DEFAULT_URDF, ModelError, Robot};

pub const URDF_NAME: &str = "robot/quadwalk.urdf";
pub const TOML_NAME: &str = "robot/calibration.toml";

/// The 1-based line of the first `needle` after the first `anchor` in `text`.
pub fn line_of(text: &str, anchor: &str, needle: &str) -> usize {
    let start = text.find(anchor).unwrap_or_else(|| panic!("no {anchor:?}"));
    let at = start
        + text[start..]
            .find(needle)
            .unwrap_or_else(|| panic!("no {needle:?} after {anchor:?}"));
    text[..at].matches('\n').count() + 1
}

/// Replaces the first `from` after `anchor` by `to`.
pub fn replace_after(text: &str, anchor: &str, from: &str, to: &str) -> String {
    let start = text.find(anchor).unwrap_or_else(|| panic!("no {anchor:?}"));
    let at = start
        + text[start..]
            .find(from)
            .unwrap_or_else(|| panic!("no {from:?} after {anchor:?}"));
    format!("{}{to}{}", &text[..at], &text[at + from.len()..])
}

pub fn load(urdf: &str, toml: &str) -> Result<Robot, ModelError> {
    Robot::from_strs(urdf, URDF_NAME, toml, TOML_NAME)
}

pub fn urdf_error(urdf: &str) -> ModelError {
    load(urdf, DEFAULT_CALIBRATION).expect_err("the URDF must be rejected")
}

pub fn toml_error(toml: &str) -> ModelError {
    load(DEFAULT_URDF, toml).expect_err("the calibration must be rejected")
}

/// Checks an error: one line, `FILE:LINE: …` with the expected file and line, and the message
/// containing `needle`.
pub fn check(error: &ModelError, file: &str, line: Option<usize>, needle: &str) {
    let text = error.to_string();
    eprintln!("{text}");
    assert!(!text.contains('\n'), "not one line: {text}");
    assert_eq!(error.file(), file, "{text}");
    assert_eq!(error.line(), line, "{text}");
    let prefix = match line {
        Some(line) => format!("{file}:{line}: "),
        None => format!("{file}: "),
    };
    assert!(
        text.starts_with(&prefix),
        "{text:?} does not start with {prefix:?}"
    );
    assert!(
        text.contains(needle),
        "{text:?} does not mention {needle:?}"
    );
}

/// The seed robot with another geometry `(body length, body width, coax, femur, tibia)` and mass
/// model `(body, body COM, coax, femur, tibia)`, metres and kilograms (the body gets 10 g more
/// so it is never massless).
pub fn with_geometry_and_mass(
    g: (f32, f32, f32, f32, f32),
    body_kg: f32,
    body_com_m: [f32; 3],
    segments_kg: (f32, f32, f32),
) -> RobotConfig {
    let mut c = RobotConfig::SEED;
    c.geometry.body_length_m = g.0;
    c.geometry.body_width_m = g.1;
    c.geometry.leg.coax_m = g.2;
    c.geometry.leg.femur_m = g.3;
    c.geometry.leg.tibia_m = g.4;
    c.mass.body_kg = body_kg + 0.01;
    c.mass.body_com_m = body_com_m;
    (c.mass.coax_kg, c.mass.femur_kg, c.mass.tibia_kg) = segments_kg;
    c
}
