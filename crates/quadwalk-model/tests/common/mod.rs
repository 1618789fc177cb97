//! Shared helpers of the integration tests.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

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
