//! The PCA9685 16-channel PWM board as a [`ServoBus`], on embedded-hal 1.0 [`I2c`] and an
//! optional output-enable [`OutputPin`].
//!
//! # Register writes
//! All writes go to the 7-bit address given at construction (default [`DEFAULT_ADDRESS`],
//! 0x40), each a single I2C write transaction of a register byte followed by data:
//!
//! | step | bytes after the address | meaning |
//! | --- | --- | --- |
//! | attach | `00 10` | MODE1: SLEEP (oscillator off; PRE_SCALE is writable only asleep) |
//! | | `FE pp` | PRE_SCALE = [`quadwalk_core::Pca9685::prescale`] (`65` = 101 for 60 Hz) |
//! | | `00 20` | MODE1: wake, auto-increment (AI) on |
//! | | `01 04` | MODE2: totem-pole outputs, update on STOP, outputs 0 while OE is high |
//! | enable | `00 A0` | MODE1: RESTART (≥ 500 µs after waking) + AI |
//! | | OE pin low | outputs on |
//! | tick | `06+4·lo …` | one auto-increment burst of LEDn_ON_L, ON_H, OFF_L, OFF_H |
//! | disable | OE pin high | outputs off at once (no I2C needed) |
//! | | `FD 10` | ALL_LED_OFF_H: full off on all 16 channels |
//! | | `00 30` | MODE1: SLEEP + AI |
//!
//! # The burst
//! One write covers the **contiguous channel range from the lowest to the highest configured
//! channel** (channels 0–11 on the seed robot: registers 0x06–0x35, 1 + 48 bytes). Each channel
//! gets ON = 0 and OFF = its pulse in ticks, little-endian (`00 00 lo hi`); a channel inside the
//! range that no joint uses gets full off (`00 00 00 10`). Channels outside the range are never
//! touched. With MODE2's OCH = 0 every output changes at the STOP, so the twelve servos update
//! together.
//!
//! # Why not the `pwm-pca9685` crate
//! Its single burst (`set_all_on_off`) always writes all 16 channels (65 bytes, 30 % more bus
//! time, and it overwrites channels the robot does not own); it switches auto-increment on with
//! an extra MODE1 write before the first burst; and its `restart` blocks on a delay inside the
//! driver, where the robot spreads attach and restart over two control ticks. The eight
//! register writes above are all this board needs.

use crate::bus::{ClassifyError, ServoBus};
use embedded_hal::digital::OutputPin;
use embedded_hal::i2c::I2c;
use quadwalk_core::JointCommand;

/// The PCA9685's address with all address pins low.
pub const DEFAULT_ADDRESS: u8 = 0x40;

/// PCA9685 register addresses and bits (datasheet §7.3).
pub mod reg {
    /// Mode register 1.
    pub const MODE1: u8 = 0x00;
    /// Mode register 2.
    pub const MODE2: u8 = 0x01;
    /// LED0_ON_L, the first of the 4 registers of channel 0; channel n's start at 0x06 + 4n.
    pub const LED0_ON_L: u8 = 0x06;
    /// ALL_LED_OFF_H: writes every channel's LEDn_OFF_H.
    pub const ALL_LED_OFF_H: u8 = 0xFD;
    /// The PWM frequency prescaler.
    pub const PRE_SCALE: u8 = 0xFE;

    /// MODE1: restart the PWM channels after sleep.
    pub const MODE1_RESTART: u8 = 0x80;
    /// MODE1: register auto-increment.
    pub const MODE1_AI: u8 = 0x20;
    /// MODE1: low-power mode, oscillator off.
    pub const MODE1_SLEEP: u8 = 0x10;
    /// MODE2: totem-pole outputs (otherwise open drain).
    pub const MODE2_OUTDRV: u8 = 0x04;
    /// LEDn_OFF_H: full off (bit 4).
    pub const FULL_OFF: u8 = 0x10;
}

/// Channels on the chip.
const CHANNELS: usize = 16;
/// Largest burst: the register byte and 4 bytes for each of the 16 channels.
const BURST_MAX: usize = 1 + 4 * CHANNELS;

/// An output-enable "pin" for boards whose OE line is not wired (tied low): setting it does
/// nothing, so the safe state relies on MODE1 SLEEP and full-off alone.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NoOutputEnable;

impl embedded_hal::digital::ErrorType for NoOutputEnable {
    type Error = core::convert::Infallible;
}

impl OutputPin for NoOutputEnable {
    fn set_low(&mut self) -> Result<(), Self::Error> {
        Ok(())
    }
    fn set_high(&mut self) -> Result<(), Self::Error> {
        Ok(())
    }
}

/// A failure of the PCA9685 bus.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pca9685Error<I, P> {
    /// An I2C transaction failed.
    I2c(I),
    /// Driving the output-enable pin failed.
    OutputEnable(P),
}

impl<I: ClassifyError, P> ClassifyError for Pca9685Error<I, P> {
    fn bus_error(&self) -> quadwalk_link::BusError {
        match self {
            Pca9685Error::I2c(e) => e.bus_error(),
            Pca9685Error::OutputEnable(_) => quadwalk_link::BusError::OutputEnable,
        }
    }
}

impl<I: core::fmt::Debug, P: core::fmt::Debug> core::fmt::Display for Pca9685Error<I, P> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Pca9685Error::I2c(e) => write!(f, "PCA9685 I2C error: {e:?}"),
            Pca9685Error::OutputEnable(e) => write!(f, "PCA9685 OE pin error: {e:?}"),
        }
    }
}

/// A PCA9685 on an I2C bus, with its active-low output-enable (OE) line on `oe`.
#[derive(Debug)]
pub struct Pca9685Bus<I, P> {
    i2c: I,
    oe: P,
    address: u8,
}

impl<I: I2c, P: OutputPin> Pca9685Bus<I, P> {
    /// The board at [`DEFAULT_ADDRESS`]. Drive `oe` high before handing it over (the firmware
    /// does so at boot) so the outputs stay off until the robot enables them.
    pub fn new(i2c: I, oe: P) -> Self {
        Self::with_address(i2c, oe, DEFAULT_ADDRESS)
    }

    /// The board at a 7-bit `address` (0x40–0x7F, set by its address pins).
    pub fn with_address(i2c: I, oe: P, address: u8) -> Self {
        Pca9685Bus { i2c, oe, address }
    }

    /// The I2C bus and the OE pin back.
    pub fn release(self) -> (I, P) {
        (self.i2c, self.oe)
    }

    fn write_register(
        &mut self,
        register: u8,
        value: u8,
    ) -> Result<(), Pca9685Error<I::Error, P::Error>> {
        self.i2c
            .write(self.address, &[register, value])
            .map_err(Pca9685Error::I2c)
    }
}

/// The burst for `joints`: the bytes to write (register byte first), and their count.
pub fn burst(joints: &[[JointCommand; 3]; 4]) -> ([u8; BURST_MAX], usize) {
    let mut out = [0u8; BURST_MAX];
    let channels = joints
        .iter()
        .flatten()
        .map(|j| usize::from(j.channel))
        .filter(|c| *c < CHANNELS);
    let (Some(lo), Some(hi)) = (channels.clone().min(), channels.max()) else {
        return (out, 0);
    };
    let count = hi - lo + 1;
    let Some((register, data)) = out.split_first_mut() else {
        return (out, 0);
    };
    // LED0_ON_L + 4·lo: lo < 16, so this stays below 0x46 and fits in u8.
    *register = reg::LED0_ON_L.wrapping_add((4 * lo) as u8);
    for slot in data.chunks_exact_mut(4).take(count) {
        slot.copy_from_slice(&[0, 0, 0, reg::FULL_OFF]);
    }
    for joint in joints.iter().flatten() {
        let channel = usize::from(joint.channel);
        let Some(slot) = channel
            .checked_sub(lo)
            .and_then(|i| data.chunks_exact_mut(4).nth(i))
        else {
            continue;
        };
        let [off_l, off_h] = joint.pulse_ticks.min(4095).to_le_bytes();
        slot.copy_from_slice(&[0, 0, off_l, off_h]);
    }
    (out, 1 + 4 * count)
}

impl<I: I2c, P: OutputPin> ServoBus for Pca9685Bus<I, P>
where
    I::Error: ClassifyError,
{
    type Error = Pca9685Error<I::Error, P::Error>;

    fn attach(&mut self, prescale: u8) -> Result<(), Self::Error> {
        self.oe.set_high().map_err(Pca9685Error::OutputEnable)?;
        self.write_register(reg::MODE1, reg::MODE1_SLEEP)?;
        self.write_register(reg::PRE_SCALE, prescale.max(3))?;
        self.write_register(reg::MODE1, reg::MODE1_AI)?;
        self.write_register(reg::MODE2, reg::MODE2_OUTDRV)
    }

    fn write_pulses(&mut self, joints: &[[JointCommand; 3]; 4]) -> Result<(), Self::Error> {
        let (bytes, len) = burst(joints);
        match bytes.get(..len) {
            Some(b) if len > 0 => self.i2c.write(self.address, b).map_err(Pca9685Error::I2c),
            _ => Ok(()),
        }
    }

    fn enable_outputs(&mut self) -> Result<(), Self::Error> {
        self.write_register(reg::MODE1, reg::MODE1_RESTART | reg::MODE1_AI)?;
        self.oe.set_low().map_err(Pca9685Error::OutputEnable)
    }

    fn disable_outputs(&mut self) -> Result<(), Self::Error> {
        let oe = self.oe.set_high().map_err(Pca9685Error::OutputEnable);
        let off = self.write_register(reg::ALL_LED_OFF_H, reg::FULL_OFF);
        let sleep = self.write_register(reg::MODE1, reg::MODE1_SLEEP | reg::MODE1_AI);
        oe.and(off).and(sleep)
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use embedded_hal::i2c::ErrorKind;
    use embedded_hal_mock::eh1::digital::{Mock as PinMock, State, Transaction as Pin};
    use embedded_hal_mock::eh1::i2c::{Mock as I2cMock, Transaction as I2cT};
    use quadwalk_core::{Body, RobotConfig};
    use std::vec;
    use std::vec::Vec;

    fn joints_with(pulse: impl Fn(usize) -> (u8, u16)) -> [[JointCommand; 3]; 4] {
        let mut joints = [[JointCommand::default(); 3]; 4];
        for (i, j) in joints.iter_mut().flatten().enumerate() {
            (j.channel, j.pulse_ticks) = pulse(i);
        }
        joints
    }

    /// The 4 bytes of a channel: ON = 0, OFF = ticks, little-endian.
    fn channel_bytes(ticks: u16) -> [u8; 4] {
        let [l, h] = ticks.to_le_bytes();
        [0, 0, l, h]
    }

    #[test]
    fn attach_and_enable_write_the_start_up_registers_in_order() {
        let prescale = RobotConfig::SEED.pca9685.prescale();
        assert_eq!(prescale, 101);
        let mut i2c = I2cMock::new(&[
            I2cT::write(0x40, vec![0x00, 0x10]),
            I2cT::write(0x40, vec![0xFE, 101]),
            I2cT::write(0x40, vec![0x00, 0x20]),
            I2cT::write(0x40, vec![0x01, 0x04]),
            I2cT::write(0x40, vec![0x00, 0xA0]),
        ]);
        let mut oe = PinMock::new(&[Pin::set(State::High), Pin::set(State::Low)]);
        let mut bus = Pca9685Bus::new(i2c.clone(), oe.clone());
        bus.attach(prescale).unwrap();
        bus.enable_outputs().unwrap();
        i2c.done();
        oe.done();
    }

    #[test]
    fn one_burst_covers_the_configured_channels_little_endian_with_on_zero() {
        let body = Body::new(RobotConfig::SEED).unwrap();
        let mut body = body;
        let out = body.tick(0.01, &quadwalk_core::Command::STAND);
        let mut expected = vec![0x06];
        for j in out.joints.iter().flatten() {
            expected.extend_from_slice(&channel_bytes(j.pulse_ticks));
        }
        assert_eq!(expected.len(), 49);
        let mut i2c = I2cMock::new(&[I2cT::write(0x40, expected)]);
        let mut oe = PinMock::new(&[]);
        let mut bus = Pca9685Bus::new(i2c.clone(), oe.clone());
        bus.write_pulses(&out.joints).unwrap();
        i2c.done();
        oe.done();
    }

    #[test]
    fn the_burst_starts_at_the_lowest_channel_and_fills_gaps_with_full_off() {
        // Channels 3..=15 without channel 9 (joints on 3..=8 and 10..=15).
        let joints = joints_with(|i| {
            let c = if i < 6 { 3 + i } else { 4 + i };
            (c as u8, 100 + i as u16)
        });
        let (bytes, len) = burst(&joints);
        assert_eq!(len, 1 + 4 * 13);
        assert_eq!(bytes[0], 0x06 + 4 * 3);
        let mut expected: Vec<u8> = vec![0x12];
        for c in 3..=15u16 {
            if c == 9 {
                expected.extend_from_slice(&[0, 0, 0, 0x10]);
            } else {
                let i = if c < 9 { c - 3 } else { c - 4 };
                expected.extend_from_slice(&channel_bytes(100 + i));
            }
        }
        assert_eq!(&bytes[..len], &expected[..]);
    }

    #[test]
    fn pulses_are_clamped_to_12_bits_and_bad_channels_skipped() {
        let joints = joints_with(|i| if i == 0 { (0, u16::MAX) } else { (200, 5) });
        let (bytes, len) = burst(&joints);
        assert_eq!(&bytes[..len], &[0x06, 0, 0, 0xFF, 0x0F]);
        let none = joints_with(|_| (16, 300));
        assert_eq!(burst(&none).1, 0);
        // Nothing to write: no transaction at all.
        let mut i2c = I2cMock::new(&[]);
        let mut bus = Pca9685Bus::new(i2c.clone(), NoOutputEnable);
        bus.write_pulses(&none).unwrap();
        i2c.done();
    }

    #[test]
    fn the_safe_state_tries_every_means_and_reports_the_first_failure() {
        let mut i2c = I2cMock::new(&[
            I2cT::write(0x40, vec![0xFD, 0x10]).with_error(ErrorKind::Other),
            I2cT::write(0x40, vec![0x00, 0x30]),
        ]);
        let mut oe = PinMock::new(&[Pin::set(State::High)]);
        let mut bus = Pca9685Bus::new(i2c.clone(), oe.clone());
        assert_eq!(
            bus.disable_outputs(),
            Err(Pca9685Error::I2c(ErrorKind::Other))
        );
        i2c.done();
        oe.done();
    }

    #[test]
    fn another_address_is_used_for_every_write() {
        let mut i2c = I2cMock::new(&[
            I2cT::write(0x41, vec![0xFD, 0x10]),
            I2cT::write(0x41, vec![0x00, 0x30]),
        ]);
        let mut bus = Pca9685Bus::with_address(i2c.clone(), NoOutputEnable, 0x41);
        bus.disable_outputs().unwrap();
        let (mut i2c_back, _) = bus.release();
        i2c_back.done();
        let _ = &mut i2c;
    }
}
