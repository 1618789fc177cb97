//! The servo output the robot drives: twelve pulses at once, and a safe state.

use quadwalk_core::JointCommand;
use quadwalk_link::BusError;

/// An error a [`ServoBus`] reports, classified for the robot's counters and its fault event.
pub trait ClassifyError {
    /// What kind of bus failure this is.
    fn bus_error(&self) -> BusError;
}

/// embedded-hal's portable I2C error kinds: no acknowledge, arbitration loss, bus error; a
/// driver that knows timeouts and a stuck bus reports its own error type.
impl ClassifyError for embedded_hal::i2c::ErrorKind {
    fn bus_error(&self) -> BusError {
        use embedded_hal::i2c::ErrorKind;
        match self {
            ErrorKind::NoAcknowledge(_) => BusError::Nack,
            ErrorKind::ArbitrationLoss => BusError::ArbitrationLoss,
            ErrorKind::Bus => BusError::Bus,
            _ => BusError::Other,
        }
    }
}

/// A bus that cannot fail.
impl ClassifyError for core::convert::Infallible {
    fn bus_error(&self) -> BusError {
        match *self {}
    }
}

/// Where the twelve servo pulses go: a PWM board ([`crate::Pca9685Bus`]) on the robot, a
/// recorder or a mock on the host.
///
/// The robot calls these in a fixed order (see [`crate::Robot`]):
/// [`attach`](ServoBus::attach) once per boot or re-arm, then one
/// [`write_pulses`](ServoBus::write_pulses) before [`enable_outputs`](ServoBus::enable_outputs)
/// (so the first pulses the servos see are the home pulses), then one `write_pulses` per
/// control tick, and [`disable_outputs`](ServoBus::disable_outputs) on any fault or on request.
///
/// Every call must return in bounded time (the robot retries a failed call within the same
/// control step, [`crate::Settings::bus_retries`]): a transfer that cannot finish reports
/// [`BusError::Timeout`], one that finds SDA held low frees the bus (nine clocks and a STOP)
/// and reports [`BusError::StuckBus`].
pub trait ServoBus {
    /// What went wrong on the bus.
    type Error: ClassifyError;

    /// Configures the board for a PWM period given by the PCA9685 `prescale` value, with the
    /// outputs still disabled. The robot waits at least [`OSCILLATOR_START_US`] before the
    /// next call.
    fn attach(&mut self, prescale: u8) -> Result<(), Self::Error>;

    /// Writes every joint's pulse in one transfer. `joints` is `[leg][joint]`, each carrying
    /// its PCA9685 channel and pulse in ticks of 4096 per PWM period.
    fn write_pulses(&mut self, joints: &[[JointCommand; 3]; 4]) -> Result<(), Self::Error>;

    /// Leaves the safe state: the servos receive the last written pulses.
    fn enable_outputs(&mut self) -> Result<(), Self::Error>;

    /// Enters the safe state: no servo receives a pulse (the servos go limp). Must try every
    /// means it has even when one fails, and report the first failure.
    fn disable_outputs(&mut self) -> Result<(), Self::Error>;
}

/// How long the PCA9685's oscillator needs after waking before the PWM restart, microseconds
/// (datasheet §7.3.1.1: 500 µs).
pub const OSCILLATOR_START_US: u64 = 500;
