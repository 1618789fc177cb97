//! What this firmware runs: the robot, the application settings, the I2C speeds and the IMU's
//! address and mounting.

use quadwalk_core::RobotConfig;
use quadwalk_robot::Settings;
use quadwalk_robot::imu::{self, Mounting};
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

/// The IMU's I2C speed on its own bus (LPI2C3, pins 16/17): 400 kHz, the MPU-6050's fastest
/// (a 14-byte read takes about 0.4 ms of each control step).
pub const IMU_I2C_SPEED: Lpi2cClockSpeed = Lpi2cClockSpeed::KHz400;

/// The IMU's 7-bit address: 0x68 with its AD0 pin low (GY-521 and most breakouts pull it
/// down); [`imu::ADDRESS_AD0_HIGH`] (0x69) with AD0 tied to 3.3 V.
pub const IMU_ADDRESS: u8 = imu::ADDRESS_AD0_LOW;

/// How the IMU board sits on the body (body axes REP-103: x forward, y left, z up).
///
/// [`Mounting::IDENTITY`]: the board flat and level, component side up, the X arrow printed on
/// it pointing forward (to the robot's front legs) and the Y arrow to the robot's left. Mounted
/// otherwise, name for each body axis the chip axis that points along it:
/// `Mounting::new(x, y, z)` with [`imu::ChipAxis`] values, e.g. X arrow to the right and Y
/// arrow forward is `Mounting::new(ChipAxis::PlusY, ChipAxis::MinusX, ChipAxis::PlusZ)`
/// (= [`Mounting::YAW_MINUS_90`]); `new` refuses a map that is not a rotation (a wrong sign),
/// so wrap it in `match … { Ok(m) => m, Err(_) => panic!(…) }`: the build fails, not the robot.
/// Check it on the bench with the telemetry's `imu` sample: level and still, the accelerometer
/// reads about `[0, 0, +9.8]` m/s² (the axis pointing up reads +g); nose lifted, x grows
/// positive; left side lifted, y grows positive; turned left (counter-clockwise seen from
/// above), the gyro's z is positive.
pub const IMU_MOUNTING: Mounting = Mounting::IDENTITY;
