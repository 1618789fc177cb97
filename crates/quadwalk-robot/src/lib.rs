//! # quadwalk-robot — the robot application
//!
//! The application the Teensy firmware runs, on any [`ServoBus`]: the real PCA9685 over
//! embedded-hal I2C ([`Pca9685Bus`]), or a mock on the host. `no_std`, allocation-free and
//! panic-free; it never reads a clock: the caller passes the time ([`Instant`]) to every call.
//!
//! ## Boot (seed §1.1)
//! [`Robot::new`] starts [`Phase::Detached`] with the outputs off. Then, one [`Robot::step`] at a
//! time:
//! 1. **attach** — [`ServoBus::attach`] configures the board (PCA9685: MODE1 sleep → PRE_SCALE
//!    from [`quadwalk_core::Pca9685::prescale`] → wake with auto-increment → MODE2 totem-pole);
//! 2. **home** — at least 500 µs later the home pulses ([`quadwalk_core::Body::at_home`]) are
//!    written, then [`ServoBus::enable_outputs`] (PCA9685: MODE1 restart, OE low); the servos
//!    hold home for [`Settings::home_hold_ms`];
//! 3. **walking position** — the body's timed move from home to the walking position;
//! 4. **ready** — commands are accepted ([`Event::Ready`]).
//!
//! ## The control step
//! [`Robot::step`], called at [`Settings::control_rate_hz`] (default 100 Hz), runs one
//! [`quadwalk_core::Body::tick`] with `dt = 1 / rate` on the held [`quadwalk_core::Command`] and
//! writes all twelve pulses in one [`ServoBus::write_pulses`] (one auto-increment I2C burst on
//! the PCA9685; see [`pca9685`]). The fixed `dt` keeps the robot bit-for-bit equal to the viewer
//! at the same rate; late steps are counted ([`Robot::overruns`]), not stretched.
//!
//! ## Commands and the watchdog
//! [`Robot::receive`] takes the serial port's bytes and answers each line; the text protocol is
//! in [`protocol`]. A command changes the held command only once it parsed and passed
//! [`quadwalk_core::Command::validate`]; a rejected one changes nothing. While walking, when no
//! valid command arrived for [`Settings::watchdog_ms`] (default 250 ms) the robot stops and
//! stands ([`quadwalk_core::Mode::Stand`]) and reports [`Event::Watchdog`].
//!
//! ## Safe state
//! Any bus error enters [`Phase::Fault`]: [`ServoBus::disable_outputs`] (PCA9685: OE high, all
//! channels full off, MODE1 sleep), [`Event::Fault`]; the robot stays there until the `r`
//! command re-runs the boot. The firmware's panic handler drives the OE pin high itself.
//!
//! ## Units
//! Time in microseconds ([`Instant`]) and milliseconds (settings); pulses in PCA9685 ticks
//! (4096 per PWM period); everything else as in `quadwalk-core` (SI units).
#![no_std]
#![deny(missing_docs)]
#![forbid(unsafe_code)]

mod bus;
pub mod pca9685;
pub mod protocol;
mod robot;
mod time;

pub use bus::{OSCILLATOR_START_US, ServoBus};
pub use pca9685::{DEFAULT_ADDRESS, NoOutputEnable, Pca9685Bus, Pca9685Error};
pub use protocol::{LineBuffer, ParseError, Request};
pub use robot::{Event, Fault, Phase, Rejection, Robot, RobotError, Settings, SettingsError};
pub use time::Instant;
