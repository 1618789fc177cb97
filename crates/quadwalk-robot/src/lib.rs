//! # quadwalk-robot — the robot application
//!
//! The application the Teensy firmware runs, on any [`ServoBus`]: the real PCA9685 over
//! embedded-hal I2C ([`Pca9685Bus`]), or a mock on the host (and the virtual robot,
//! `quadwalk-virtual`). `no_std`, allocation-free and panic-free; it never reads a clock: the
//! caller passes the time ([`Instant`]) to every call.
//!
//! ## Boot (seed §1.1)
//! [`Robot::new`] starts [`Phase::Detached`] with the outputs off; step 1 sends
//! [`Event::Boot`] with the reset reason, as the robot's first report (frames handled before
//! step 1 are answered after it). Then, one [`Robot::step`] at a time:
//! 1. **attach** — [`ServoBus::attach`] configures the board (PCA9685: MODE1 sleep → PRE_SCALE
//!    from [`quadwalk_core::Pca9685::prescale`] → wake with auto-increment → MODE2 totem-pole);
//!    [`Event::Attached`];
//! 2. **home** — at least 500 µs later the home pulses ([`quadwalk_core::Body::at_home`]) are
//!    written, then [`ServoBus::enable_outputs`] (PCA9685: MODE1 restart, OE low); the servos
//!    hold home for [`Settings::home_hold_ms`]; [`Event::Home`];
//! 3. **walking position** — the body's timed move from home to the walking position;
//! 4. **ready** — commands are accepted ([`Event::Ready`]).
//!
//! ## The control step
//! [`Robot::step`], called at [`Settings::control_rate_hz`] (default 100 Hz), applies the
//! scheduled commands due at this step, runs one [`quadwalk_core::Body::tick`] with
//! `dt = 1 / rate` on the held [`quadwalk_core::Command`] and writes all twelve pulses in one
//! [`ServoBus::write_pulses`] (one auto-increment I2C burst on the PCA9685; see [`pca9685`]).
//! The fixed `dt` keeps the robot bit-for-bit equal to a host simulation at the same rate; late
//! steps are counted ([`Robot::overruns`]), not stretched. Steps are numbered from 1.
//!
//! ## The link
//! Host and robot speak [`quadwalk_link`]: [`Robot::receive`] feeds the serial port's bytes, in
//! pieces of any size, to a [`quadwalk_link::Decoder`]; everything the robot says goes out as
//! frames through [`Transmit`] (all or nothing; refused frames are counted,
//! [`Robot::dropped_frames`]). Each decoded [`quadwalk_link::HostMessage`] is answered with its
//! `seq`:
//!
//! | request | answer |
//! | --- | --- |
//! | `Ping { host_time_us }` | `Pong { host_time_us, robot_time_us }` (the robot's `now`) |
//! | `Command { command, at_step: None }` | `Ack { step }`: the next control step runs it |
//! | `Command { command, at_step: Some(n) }` | `Ack { step: max(n, next step) }`; held (at most [`quadwalk_link::SCHEDULE_LEN`]) and applied just before step `n` |
//! | `Action(Disarm)` | `Ack`; outputs off now, [`Event::Disarmed`] |
//! | `Action(Arm)` | `Ack`; from a fault, disarmed or calibration: the boot again |
//! | `Action(ResetBody)` | `Ack { step }`; while ready and standing as a fresh body stands: the motion core starts over (world pose at the origin, tick 0) at that step |
//! | `Telemetry { every }` | `Ack`; telemetry every `every` steps (0: none) |
//! | `ServoMove { leg, joint, servo_deg }` | `Ack`; calibration (below) |
//!
//! A refused request is answered `Rejected { reason }` and changes nothing: commands and servo
//! moves wait for [`Phase::Ready`] ([`Rejection::NotReady`]); a command must pass
//! [`quadwalk_core::Command::validate`] ([`Rejection::Command`]); a full schedule is
//! [`Rejection::ScheduleFull`]; `Arm` outside a safe state or calibration is
//! [`Rejection::NotSafe`]; `ResetBody` while not standing as a fresh body stands is
//! [`Rejection::NotStanding`]. Of commands for the same step the last to arrive wins.
//!
//! Unasked, the robot sends [`quadwalk_link::Report::Event`]s and, every
//! [`Settings::telemetry_every`] steps (default: every step), a [`quadwalk_link::Telemetry`]
//! with the step, the time, the phase, the mode, the count of rejected frames and overruns,
//! the reason the processor last reset, the servo bus's counters ([`BusCounters`]) and the
//! step's whole [`quadwalk_core::TickOutput`]. Before the first tick (detached, attached)
//! the telemetry shows the home pose the boot will send first, with `tick` 0.
//!
//! ## The watchdog
//! Every frame that decodes feeds the watchdog, whatever its answer; frames that do not decode
//! are counted ([`Robot::rejected_frames`], reported in the telemetry) and feed nothing. While
//! the held command walks, [`Settings::watchdog_ms`] (default 250 ms) without a valid frame
//! stop the robot: it stands ([`quadwalk_core::Mode::Stand`], no motion inputs), the
//! scheduled commands are dropped, and it reports [`Event::Watchdog`].
//!
//! ## Calibration
//! `ServoMove` is accepted when the robot is ready and its body stands (state `Standing` or
//! `Home`), or already calibrating, for servo degrees that are finite and within
//! `0..=range_deg` of that servo ([`Rejection::ServoRange`] else). The robot enters
//! [`Phase::Calibrating`] ([`Event::Calibrating`], once): the body stops ticking and every step
//! writes the held pulses — every servo where it was, each moved one at
//! [`quadwalk_core::ServoCalibration::ticks`] of its degrees (calibrated limits and offset do not
//! apply: they are what is being found). The telemetry's joints are the held ones. `Arm` turns
//! the outputs off and runs the boot again.
//!
//! ## Servo-bus faults and the safe state
//! Every [`ServoBus`] call returns in bounded time (the firmware bounds each LPI2C transfer;
//! see its README) with an error its type classifies ([`ClassifyError`] →
//! [`BusError`]: `Nack`, `ArbitrationLoss`, `Timeout`, `StuckBus` — SDA held low, the bus freed
//! with nine clocks and a STOP before the error is reported —, `Bus`, `OutputEnable`,
//! `Other`). No error is dropped: each failed transfer is counted under its error
//! ([`BusCounters`], in every telemetry) and kept ([`Robot::last_error`]).
//!
//! - A failed call is tried again at once, up to [`Settings::bus_retries`] times (default 2:
//!   three transfers, all within the control step).
//! - A call that still fails makes a **failed step** (`failed_steps`): a write skips this
//!   step's pulses (the PCA9685 keeps putting out the last ones; the body has ticked), a boot
//!   call (attach, home pulses, enable) is tried again at the next step. A step whose bus
//!   calls all succeed ends the run (steps are counted, not calls).
//! - The [`Settings::fault_after`]-th failed step in a row (default 3: 30 ms at 100 Hz)
//!   enters [`Phase::Fault`] with a [`Fault`] `{ op, cause }` (the operation, its last error)
//!   and sends [`Event::Fault`]: [`ServoBus::disable_outputs`] (PCA9685: OE high, all channels
//!   full off, MODE1 sleep). When the board does not answer that either, the OE pin is high
//!   anyway (where wired) and every later step tries the registers again until the board
//!   answers ([`Robot::outputs_off_pending`]).
//! - `Arm` leaves the fault: the boot runs again from attach (a board still gone faults again
//!   after `fault_after` steps). [`Action::Disarm`](quadwalk_link::Action::Disarm) enters the
//!   same safe state on request.
//!
//! The firmware's panic handler drives the OE pin high itself; its hardware watchdog resets
//! the processor when a control step stalls, and the next boot reports why
//! ([`Robot::with_reset_reason`], [`Event::Boot`] at step 1, [`ResetReason`] in every
//! telemetry). After a reset that answered a failure ([`ResetReason::is_failure`]: the
//! watchdog, a lockup, overheating) the robot starts [`Phase::Disarmed`] — its first step puts
//! the board to sleep — and boots only on `Arm`.
//!
//! ## The IMU
//! [`Mpu6050`] ([`imu`]) reads an MPU-6050-class IMU over embedded-hal I2C as an
//! [`ImuSample`] in SI units on the body's axes (a [`Mounting`] maps the chip's axes onto
//! them); [`Mpu6050::poll`] is the firmware's once-per-step call, which sets the part up at
//! boot and again once a second while it is absent. The firmware hands each step's result,
//! sample or [`ImuError`], to the robot before the step.
//!
//! [`recovery`] is the I2C bus clear (nine clocks and a STOP) and [`rt1062`] the chip's reset
//! and timeout arithmetic, both for the firmware and tested here.
//!
//! ## Units
//! Time in microseconds ([`Instant`]) and milliseconds (settings); pulses in PCA9685 ticks
//! (4096 per PWM period); everything else as in `quadwalk-core` (SI units).
#![no_std]
#![deny(missing_docs)]
#![forbid(unsafe_code)]

mod bus;
pub mod imu;
pub mod pca9685;
pub mod recovery;
mod robot;
pub mod rt1062;
mod time;

pub use bus::{ClassifyError, OSCILLATOR_START_US, ServoBus};
pub use imu::{ChipAxis, Mounting, MountingError, Mpu6050, Part};
pub use pca9685::{DEFAULT_ADDRESS, NoOutputEnable, Pca9685Bus, Pca9685Error};
/// The link's types the robot's API uses.
pub use quadwalk_link::{
    BusCounters, BusError, BusOp, Event, Fault, ImuError, ImuSample, Phase, Rejection, ResetReason,
};
pub use robot::{IMU_LOST_AFTER, Robot, RobotError, Settings, SettingsError, Transmit};
pub use time::Instant;
