//! Generates `$OUT_DIR/robot.rs` (`pub const ROBOT: quadwalk_core::RobotConfig`) from the robot
//! directory: `QUADWALK_ROBOT_DIR` when set (absolute, or relative to this crate's directory),
//! else `../quadwalk-model/robot`.

use quadwalk_model::{CALIBRATION_FILE, Robot, URDF_FILE, codegen};
use std::path::PathBuf;

fn main() {
    println!("cargo::rerun-if-env-changed=QUADWALK_ROBOT_DIR");
    println!("cargo::rerun-if-changed=build.rs");
    let dir = match std::env::var_os("QUADWALK_ROBOT_DIR") {
        Some(dir) => PathBuf::from(dir),
        None => PathBuf::from("../quadwalk-model/robot"),
    };
    for file in [URDF_FILE, CALIBRATION_FILE] {
        println!("cargo::rerun-if-changed={}", dir.join(file).display());
    }
    let robot = match Robot::load(&dir) {
        Ok(robot) => robot,
        Err(error) => {
            println!("cargo::error={error}");
            return;
        }
    };
    let Some(out_dir) = std::env::var_os("OUT_DIR") else {
        println!("cargo::error=OUT_DIR is not set (run this build script through cargo)");
        return;
    };
    let out = PathBuf::from(out_dir).join("robot.rs");
    let source = format!(
        "// Robot `{}` from {}.\n{}",
        robot.name.escape_default(),
        dir.display().to_string().escape_default(),
        codegen::rust_source(&robot.config)
    );
    if let Err(error) = std::fs::write(&out, source) {
        println!("cargo::error={}: {error}", out.display());
    }
}
