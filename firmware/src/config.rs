//! What this firmware runs: the robot, the application settings and the I2C speed.

use quadwalk_core::RobotConfig;
use quadwalk_robot::Settings;
use teensy4_bsp::board::Lpi2cClockSpeed;

/// The robot's geometry, gait and servo calibration, generated at build time from
/// `crates/quadwalk-model/robot/` (or `$QUADWALK_ROBOT_DIR`) by `quadwalk-config`: the same two
/// files the viewer loads, so the robot and the simulator cannot disagree.
pub const ROBOT: RobotConfig = quadwalk_config::ROBOT;

/// The application settings: control rate (100 Hz), watchdog (250 ms), home hold, telemetry.
pub const SETTINGS: Settings = Settings::DEFAULT;

/// The PCA9685's I2C speed: 1 MHz (Fm+), or 400 kHz with the `i2c-400khz` feature.
pub const I2C_SPEED: Lpi2cClockSpeed = if cfg!(feature = "i2c-400khz") {
    Lpi2cClockSpeed::KHz400
} else {
    Lpi2cClockSpeed::MHz1
};
