//! Every validation error, on a malformed copy of the default robot: one line, naming the file
//! and (where it can be known) the line.
// Test helpers panic on purpose: a failed unwrap is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{TOML_NAME, URDF_NAME, check, line_of, load, replace_after, toml_error, urdf_error};
use quadwalk_core::CalibrationError;
use quadwalk_model::{DEFAULT_CALIBRATION as TOML, DEFAULT_URDF as URDF, ErrorKind, Robot};

fn joint(name: &str) -> String {
    format!("<joint name=\"{name}\"")
}

fn link(name: &str) -> String {
    format!("<link name=\"{name}\"")
}

/// Removes the element that starts at `start` and ends with the first `end` after it.
fn remove_element(text: &str, start: &str, end: &str) -> String {
    let a = text.find(start).unwrap();
    let b = a + text[a..].find(end).unwrap() + end.len();
    format!("{}{}", &text[..a], &text[b..])
}

// ---- URDF ------------------------------------------------------------------------------------

#[test]
fn malformed_xml_names_the_line() {
    let line = line_of(URDF, &link("rf_femur_link"), "<inertial>");
    let bad = replace_after(URDF, &link("rf_femur_link"), "<inertial>", "<inertial x=>");
    let e = urdf_error(&bad);
    assert!(matches!(e.kind(), ErrorKind::Xml { .. }), "{e}");
    check(&e, URDF_NAME, Some(line), "malformed URDF");
}

#[test]
fn not_a_urdf_is_malformed() {
    let e = urdf_error("<robot name=\"x\"><joint name=\"j\" type=\"revolute\"/></robot>");
    assert!(matches!(e.kind(), ErrorKind::Xml { .. }), "{e}");
    check(&e, URDF_NAME, None, "malformed URDF");
}

#[test]
fn missing_joint() {
    let bad = remove_element(URDF, &joint("rr_tibia"), "</joint>");
    let e = urdf_error(&bad);
    assert_eq!(e.kind(), &ErrorKind::MissingJoint("rr_tibia".into()));
    check(&e, URDF_NAME, None, "missing joint `rr_tibia`");
}

#[test]
fn extra_joint() {
    let extra = "  <joint name=\"camera_joint\" type=\"fixed\">\n    <parent link=\"base_link\"/>\n    \
                 <child link=\"lf_foot\"/>\n  </joint>\n";
    let bad = URDF.replace("</robot>", &format!("{extra}</robot>"));
    let line = line_of(&bad, "camera_joint", "camera_joint");
    let e = urdf_error(&bad);
    check(&e, URDF_NAME, Some(line), "unexpected joint `camera_joint`");
}

#[test]
fn missing_and_extra_link() {
    let bad = remove_element(URDF, &link("lr_foot"), "</link>");
    check(&urdf_error(&bad), URDF_NAME, None, "missing link `lr_foot`");
    let bad = URDF.replace("</robot>", "  <link name=\"camera\"/>\n</robot>");
    let line = line_of(&bad, "name=\"camera\"", "camera");
    check(
        &urdf_error(&bad),
        URDF_NAME,
        Some(line),
        "unexpected link `camera`",
    );
}

#[test]
fn duplicate_joint() {
    let a = URDF.find(&joint("lf_tibia")).unwrap();
    let b = a + URDF[a..].find("</joint>").unwrap() + "</joint>".len();
    let bad = URDF.replace("</robot>", &format!("{}\n</robot>", &URDF[a..b]));
    let line = line_of(URDF, &joint("lf_tibia"), "lf_tibia");
    check(
        &urdf_error(&bad),
        URDF_NAME,
        Some(line),
        "`lf_tibia` is defined twice",
    );
}

#[test]
fn wrong_structure() {
    let line = line_of(URDF, &joint("rf_femur"), "rf_femur");
    let bad = replace_after(URDF, &joint("rf_femur"), "revolute", "continuous");
    check(
        &urdf_error(&bad),
        URDF_NAME,
        Some(line),
        "type must be `revolute`, found `continuous`",
    );
    let bad = replace_after(URDF, &joint("rf_femur"), "rf_coax_link", "lf_coax_link");
    check(
        &urdf_error(&bad),
        URDF_NAME,
        Some(line),
        "parent must be `rf_coax_link`",
    );
}

#[test]
fn wrong_axis() {
    let line = line_of(URDF, &joint("lf_femur"), "lf_femur");
    let bad = replace_after(
        URDF,
        &joint("lf_femur"),
        "<axis xyz=\"0 1 0\"/>",
        "<axis xyz=\"1 0 0\"/>",
    );
    let e = urdf_error(&bad);
    assert!(matches!(e.kind(), ErrorKind::WrongAxis { .. }));
    check(
        &e,
        URDF_NAME,
        Some(line),
        "joint `lf_femur`: axis must be [0.0, 1.0, 0.0]",
    );
}

#[test]
fn rotated_origin() {
    let line = line_of(URDF, &joint("lr_coax"), "lr_coax");
    let bad = replace_after(URDF, &joint("lr_coax"), "rpy=\"0 0 0\"", "rpy=\"0 0 0.1\"");
    check(
        &urdf_error(&bad),
        URDF_NAME,
        Some(line),
        "origin rpy must be 0 0 0",
    );
}

#[test]
fn non_finite_length() {
    let line = line_of(URDF, &joint("rf_tibia"), "rf_tibia");
    let bad = replace_after(URDF, &joint("rf_tibia"), "0 0 -0.1065", "0 0 nan");
    let e = urdf_error(&bad);
    assert!(matches!(e.kind(), ErrorKind::BadLength { .. }), "{e}");
    check(&e, URDF_NAME, Some(line), "must be finite and positive");
}

#[test]
fn negative_length() {
    let line = line_of(URDF, &joint("lr_foot_joint"), "lr_foot_joint");
    let bad = replace_after(URDF, &joint("lr_foot_joint"), "0 0 -0.136", "0 0 0.136");
    let e = urdf_error(&bad);
    check(
        &e,
        URDF_NAME,
        Some(line),
        "tibia length (-z) -0.136 m must be finite and positive",
    );
    // A right leg's femur origin pointing inward is a negative coax length.
    let line = line_of(URDF, &joint("rr_femur"), "rr_femur");
    let bad = replace_after(URDF, &joint("rr_femur"), "0 -0.07 0", "0 0.07 0");
    check(
        &urdf_error(&bad),
        URDF_NAME,
        Some(line),
        "coax length (y outward) -0.07 m",
    );
}

#[test]
fn misplaced_origin() {
    let line = line_of(URDF, &joint("lf_tibia"), "lf_tibia");
    let bad = replace_after(URDF, &joint("lf_tibia"), "0 0 -0.1065", "0.01 0 -0.1065");
    check(
        &urdf_error(&bad),
        URDF_NAME,
        Some(line),
        "origin must be (0, 0, -femur_length)",
    );
}

#[test]
fn legs_must_agree() {
    let line = line_of(URDF, &joint("rr_tibia"), "rr_tibia");
    let bad = replace_after(URDF, &joint("rr_tibia"), "0 0 -0.1065", "0 0 -0.1");
    let e = urdf_error(&bad);
    check(
        &e,
        URDF_NAME,
        Some(line),
        "femur length 0.1 differs from the left front leg's 0.1065",
    );
    // Within the tolerance is fine.
    let ok = replace_after(URDF, &joint("rr_tibia"), "0 0 -0.1065", "0 0 -0.1065005");
    assert!(common::load(&ok, TOML).is_ok());
    let line = line_of(URDF, &joint("lr_coax"), "lr_coax");
    let bad = replace_after(URDF, &joint("lr_coax"), "-0.141 0.039 0", "-0.15 0.039 0");
    check(
        &urdf_error(&bad),
        URDF_NAME,
        Some(line),
        "half body length 0.15",
    );
}

#[test]
fn inverted_limits_in_the_urdf() {
    let line = line_of(URDF, &joint("lf_coax"), "lf_coax");
    let bad = replace_after(
        URDF,
        &joint("lf_coax"),
        "lower=\"-1.4835298\" upper=\"0.61086524\"",
        "lower=\"0.61086524\" upper=\"-1.4835298\"",
    );
    let e = urdf_error(&bad);
    assert!(matches!(e.kind(), ErrorKind::InvertedLimits { .. }), "{e}");
    check(
        &e,
        URDF_NAME,
        Some(line),
        "limits lower 0.61086524 > upper -1.4835298",
    );
}

#[test]
fn masses() {
    let line = line_of(URDF, &link("rf_tibia_link"), "rf_tibia_link");
    let bad = replace_after(
        URDF,
        &link("rf_tibia_link"),
        "<mass value=\"0.02\"/>",
        "<mass value=\"0.025\"/>",
    );
    check(
        &urdf_error(&bad),
        URDF_NAME,
        Some(line),
        "mass (kg) 0.025 differs",
    );
    let bad = replace_after(
        URDF,
        &link("rf_tibia_link"),
        "<mass value=\"0.02\"/>",
        "<mass value=\"-1\"/>",
    );
    check(
        &urdf_error(&bad),
        URDF_NAME,
        Some(line),
        "mass -1 kg must be finite and not negative",
    );
    let bad = replace_after(URDF, &link("rf_tibia_link"), "0 0 -0.068", "0 0 -0.1");
    check(
        &urdf_error(&bad),
        URDF_NAME,
        Some(line),
        "inertial origin must be [0.0, 0.0, -0.068]",
    );
    let line = line_of(URDF, &link("lf_foot"), "lf_foot");
    let foot = "<inertial><mass value=\"0.01\"/><inertia ixx=\"0\" ixy=\"0\" ixz=\"0\" iyy=\"0\" \
                iyz=\"0\" izz=\"0\"/></inertial>\n    <visual name=\"foot\">";
    let bad = replace_after(URDF, &link("lf_foot"), "<visual name=\"foot\">", foot);
    check(
        &urdf_error(&bad),
        URDF_NAME,
        Some(line),
        "not supported on a foot",
    );
}

// ---- calibration -------------------------------------------------------------------------------

#[test]
fn toml_syntax_error() {
    let line = line_of(TOML, "[servo.lr_femur]", "home");
    let bad = replace_after(TOML, "[servo.lr_femur]", "home = 100.0", "home = = 100.0");
    let e = toml_error(&bad);
    assert!(matches!(e.kind(), ErrorKind::Toml { .. }), "{e}");
    check(&e, TOML_NAME, Some(line), "");
}

#[test]
fn unknown_key() {
    let line = line_of(TOML, "[servo.lf_coax]", "offset");
    let bad = replace_after(TOML, "[servo.lf_coax]", "offset = 0.0", "offest = 0.0");
    check(
        &toml_error(&bad),
        TOML_NAME,
        Some(line),
        "unknown field `offest`",
    );
    let line = line_of(TOML, "[gait]", "stride_m");
    let bad = replace_after(TOML, "[gait]", "stride_m", "step_m");
    check(
        &toml_error(&bad),
        TOML_NAME,
        Some(line),
        "unknown field `step_m`",
    );
}

#[test]
fn a_servo_model_out_of_range_or_misspelt_names_its_line() {
    let line = line_of(TOML, "[servo_model.35kg]", "[servo_model.35kg]");
    let bad = replace_after(
        TOML,
        "[servo_model.35kg]",
        "no_load_s_per_60deg = 0.13",
        "no_load_s_per_60deg = -0.13",
    );
    check(
        &toml_error(&bad),
        TOML_NAME,
        Some(line),
        "servo_model.35kg: stall torque, no-load time, full-duty error must be positive",
    );
    let line = line_of(TOML, "[servo_model.20kg]", "deadband_us");
    let bad = replace_after(TOML, "[servo_model.20kg]", "deadband_us", "dead_band_us");
    check(
        &toml_error(&bad),
        TOML_NAME,
        Some(line),
        "unknown field `dead_band_us`",
    );
    let bad = TOML.replace("[servo_model.35kg]", "[servo_model.25kg]");
    check(
        &toml_error(&bad),
        TOML_NAME,
        Some(line_of(TOML, "[servo_model.35kg]", "[servo_model.35kg]")),
        "unknown field `25kg`",
    );
}

#[test]
fn wrong_type_and_missing_key() {
    let line = line_of(TOML, "[servo.rf_tibia]", "type");
    let bad = replace_after(TOML, "[servo.rf_tibia]", "\"35kg\"", "\"25kg\"");
    check(
        &toml_error(&bad),
        TOML_NAME,
        Some(line),
        "unknown variant `25kg`",
    );
    let bad = replace_after(TOML, "[servo.rf_tibia]", "zero = 90.0\n", "");
    let e = toml_error(&bad);
    check(&e, TOML_NAME, e.line(), "missing field `zero`");
    assert!(e.line().is_some());
}

#[test]
fn inverted_limits_in_the_calibration() {
    let line = line_of(TOML, "[servo.lf_tibia]", "min");
    let bad = replace_after(TOML, "[servo.lf_tibia]", "min = 80.0", "min = 200.0");
    let bad = replace_after(&bad, "[servo.lf_tibia]", "max = 270.0", "max = 100.0");
    let e = toml_error(&bad);
    assert_eq!(
        e.kind(),
        &ErrorKind::Servo {
            servo: "lf_tibia".into(),
            error: CalibrationError::InvertedLimits
        }
    );
    check(
        &e,
        TOML_NAME,
        Some(line),
        "servo `lf_tibia`: limits are inverted",
    );
}

#[test]
fn zero_outside_limits() {
    let line = line_of(TOML, "[servo.rr_coax]", "zero");
    let bad = replace_after(TOML, "[servo.rr_coax]", "zero = 135.0", "zero = 40");
    check(
        &toml_error(&bad),
        TOML_NAME,
        Some(line),
        "servo `rr_coax`: zero lies outside the limits",
    );
}

#[test]
fn other_servo_errors_point_at_their_key() {
    let line = line_of(TOML, "[servo.lr_coax]", "pulse_max");
    let bad = replace_after(
        TOML,
        "[servo.lr_coax]",
        "pulse_max = 590",
        "pulse_max = 5000",
    );
    check(&toml_error(&bad), TOML_NAME, Some(line), "pulse range");
    let line = line_of(TOML, "[servo.lr_coax]", "channel");
    let bad = replace_after(TOML, "[servo.lr_coax]", "channel = 6", "channel = 16");
    check(
        &toml_error(&bad),
        TOML_NAME,
        Some(line),
        "channel must be 0..=15",
    );
    let line = line_of(TOML, "[servo.lr_coax]", "home");
    let bad = replace_after(TOML, "[servo.lr_coax]", "home = 135.0", "home = inf");
    check(&toml_error(&bad), TOML_NAME, Some(line), "not finite");
}

#[test]
fn duplicate_channel() {
    let line = line_of(TOML, "[servo.rf_coax]", "channel");
    let bad = replace_after(TOML, "[servo.rf_coax]", "channel = 3", "channel = 0");
    let e = toml_error(&bad);
    assert_eq!(
        e.kind(),
        &ErrorKind::DuplicateChannel {
            servo: "rf_coax".into(),
            channel: 0,
            other: "lf_coax".into()
        }
    );
    check(
        &e,
        TOML_NAME,
        Some(line),
        "channel 0 is already used by `lf_coax`",
    );
}

#[test]
fn missing_and_unknown_servo() {
    let bad = TOML.replace("[servo.lr_tibia]", "[servo.lr_knee]");
    let line = line_of(TOML, "[servo.lr_tibia]", "lr_tibia");
    check(
        &toml_error(&bad),
        TOML_NAME,
        Some(line),
        "unknown servo `lr_knee`",
    );
    let bad = TOML.replace("[servo.lr_tibia]", "[unused]");
    let e = toml_error(&bad);
    assert!(matches!(e.kind(), ErrorKind::Toml { .. }), "{e}");
    let a = TOML.find("[servo.lr_tibia]").unwrap();
    let b = a + TOML[a..].find("pulse_max = 590\n").unwrap() + "pulse_max = 590\n".len();
    let bad = format!("{}{}", &TOML[..a], &TOML[b..]);
    check(
        &toml_error(&bad),
        TOML_NAME,
        None,
        "missing servo table [servo.lr_tibia]",
    );
}

#[test]
fn config_errors_point_at_their_key() {
    let line = line_of(TOML, "[gait]", "stance_fraction");
    let bad = replace_after(
        TOML,
        "[gait]",
        "stance_fraction = 0.8",
        "stance_fraction = 1.0",
    );
    let e = toml_error(&bad);
    assert!(matches!(e.kind(), ErrorKind::Config(_)), "{e}");
    check(&e, TOML_NAME, Some(line), "StanceFraction is out of range");
    let line = line_of(TOML, "[stand]", "height_m");
    let bad = replace_after(TOML, "[stand]", "height_m = 0.17", "height_m = 0.5");
    check(&toml_error(&bad), TOML_NAME, Some(line), "StandHeight");
}

#[test]
fn the_gait_timing_and_the_limits_are_named_with_their_line() {
    // (the table, the text the error's line holds, the value replaced, the message)
    let cases = [
        (
            "[gait]",
            "timing",
            ["timing = \"servo\"", "timing = \"fast\""],
            "gait.timing must be \"seed\" or \"servo\", not \"fast\"",
        ),
        (
            "\n[limits]",
            "[limits]",
            ["servo_speed_fraction = 0.7", "servo_speed_fraction = 1.5"],
            "Limits is out of range",
        ),
    ];
    for (table, at, [from, to], message) in cases {
        let bad = replace_after(TOML, table, from, to);
        check(
            &toml_error(&bad),
            TOML_NAME,
            Some(line_of(TOML, table, at)),
            message,
        );
    }
    assert_eq!(
        load(URDF, TOML).unwrap().config.gait.timing,
        quadwalk_core::GaitTiming::Servo
    );
    let seed = replace_after(TOML, "[gait]", "timing = \"servo\"", "timing = \"seed\"");
    let robot = load(URDF, &seed).unwrap();
    assert_eq!(robot.config.gait.timing, quadwalk_core::GaitTiming::Seed);
    assert_eq!(robot.config.limits, quadwalk_core::MotionLimits::DEFAULT);
}

#[test]
fn unreadable_files_name_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let e = Robot::load(dir.path()).unwrap_err();
    let path = dir.path().join("quadwalk.urdf").display().to_string();
    check(&e, &path, None, "");
    assert!(matches!(e.kind(), ErrorKind::Io { .. }));
}

#[test]
fn errors_from_a_directory_name_the_files() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("quadwalk.urdf"), URDF).unwrap();
    let bad = replace_after(TOML, "[servo.rr_coax]", "zero = 135.0", "zero = 40");
    std::fs::write(dir.path().join("calibration.toml"), bad).unwrap();
    let e = Robot::load(dir.path()).unwrap_err();
    let path = dir.path().join("calibration.toml").display().to_string();
    check(&e, &path, e.line(), "zero lies outside the limits");
    assert!(e.line().is_some());
}

#[test]
fn a_balance_out_of_range_names_its_table() {
    let line = line_of(TOML, "[balance]", "[balance]");
    for (from, to) in [
        // The upright tilt must stay below the fall tilt.
        ("upright_tilt_rad = 0.17", "upright_tilt_rad = 0.5"),
        // A crouch the legs cannot reach (femur and tibia differ by 30 mm).
        ("crouch_height_m = 0.09", "crouch_height_m = 0.02"),
        // A crouch above the standing height.
        ("crouch_height_m = 0.09", "crouch_height_m = 0.2"),
        ("level_gain_per_s = 2.0", "level_gain_per_s = 0.0"),
        ("level_deadband_rad = 0.026", "level_deadband_rad = -0.01"),
    ] {
        let bad = replace_after(TOML, "[balance]", from, to);
        check(
            &toml_error(&bad),
            TOML_NAME,
            Some(line),
            "Balance is out of range",
        );
    }
}
