//! The I2C buses with every transfer bounded in time and every failure classified.
//!
//! [`BoundedI2c`] wraps a teensy4-bsp LPI2C driver, on one of the two [`Port`]s: LPI2C1 for the
//! PCA9685, LPI2C3 for the IMU (its own bus, so a slow or failing IMU never delays the servo
//! burst's bus):
//! - **Time bound**: the LPI2C's pin-low timeout (`MCFGR3[PINLOW]`) is set to
//!   [`PIN_LOW_TIMEOUT_US`]: a clock stretched or a line held low longer ends the transfer with
//!   the pin-low flag, so no transfer waits longer than its bytes' time plus that timeout
//!   (under 1.1 ms for the 49-byte burst at 1 MHz, 1.8 ms at 400 kHz; under 1 ms for the IMU's
//!   14-byte read at 400 kHz). The driver's other waits end on the bus-idle timeout the HAL
//!   configures. Anything else the RTWDOG catches.
//! - **Classification** ([`I2cFault`]): NACK, arbitration loss, a FIFO or bus error, and the
//!   pin-low timeout — `StuckBus` when SDA was low (the bus is then cleared: the two pads
//!   switched to GPIO, [`quadwalk_robot::recovery::clear_bus`], and back), `Timeout` when only
//!   SCL was.
//! - After any failure the controller's FIFOs and flags are cleared, so the robot's retry
//!   starts clean.
#![allow(
    unsafe_code,
    reason = "the LPI2C MCFGR3 register and the I2C pads' mux and GPIO"
)]

use embedded_hal::delay::DelayNs;
use embedded_hal::digital::{ErrorType, InputPin, OutputPin};
use embedded_hal::i2c::{self, Operation};
use quadwalk_link::BusError;
use quadwalk_robot::rt1062;
use quadwalk_robot::{ClassifyError, recovery};
use teensy4_bsp::board;
use teensy4_bsp::hal::lpi2c::{ControllerStatus, Lpi2c};
use teensy4_bsp::ral;

/// How long SCL or SDA may stay low before a transfer fails, microseconds.
pub const PIN_LOW_TIMEOUT_US: u32 = 500;

/// Why a transfer failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct I2cFault(pub BusError);

impl ClassifyError for I2cFault {
    fn bus_error(&self) -> BusError {
        self.0
    }
}

impl i2c::Error for I2cFault {
    fn kind(&self) -> i2c::ErrorKind {
        match self.0 {
            BusError::Nack => i2c::ErrorKind::NoAcknowledge(i2c::NoAcknowledgeSource::Unknown),
            BusError::ArbitrationLoss => i2c::ErrorKind::ArbitrationLoss,
            BusError::Bus | BusError::StuckBus => i2c::ErrorKind::Bus,
            _ => i2c::ErrorKind::Other,
        }
    }
}

/// Which LPI2C a [`BoundedI2c`] drives, and on which pads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Port {
    /// LPI2C1 on Teensy pins 19 (SCL) / 18 (SDA): the PCA9685.
    Lpi2c1,
    /// LPI2C3 on Teensy pins 16 (SCL) / 17 (SDA): the IMU.
    Lpi2c3,
}

impl Port {
    /// The controller's registers.
    fn registers(self) -> *const ral::lpi2c::RegisterBlock {
        match self {
            Port::Lpi2c1 => ral::lpi2c::LPI2C1,
            Port::Lpi2c3 => ral::lpi2c::LPI2C3,
        }
    }

    /// The SCL and SDA pads.
    const fn pads(self) -> (Pad, Pad) {
        match self {
            Port::Lpi2c1 => (Pad::P19_SCL1, Pad::P18_SDA1),
            Port::Lpi2c3 => (Pad::P16_SCL3, Pad::P17_SDA3),
        }
    }
}

/// An LPI2C with bounded transfers (see the module docs).
pub struct BoundedI2c {
    lpi2c: Lpi2c,
    port: Port,
    /// Bus clears run (each after a stuck-bus timeout).
    pub recoveries: u32,
}

impl BoundedI2c {
    /// Takes an LPI2C configured on `port`'s pins (teensy4-bsp's `board::lpi2c`) and sets its
    /// pin-low timeout.
    pub fn new(mut lpi2c: Lpi2c, port: Port) -> BoundedI2c {
        lpi2c.disabled(|_| {
            // SAFETY: the port's LPI2C is the driver's, disabled inside this closure: MCFGR3
            // may only be written then; only this register is touched.
            let regs = unsafe { &*port.registers() };
            let prescale = ral::read_reg!(ral::lpi2c, regs, MCFGR1, PRESCALE);
            let pin_low =
                rt1062::lpi2c_pin_low(PIN_LOW_TIMEOUT_US, board::LPI2C_FREQUENCY, prescale);
            ral::write_reg!(ral::lpi2c, regs, MCFGR3, PINLOW: pin_low);
        });
        BoundedI2c {
            lpi2c,
            port,
            recoveries: 0,
        }
    }

    /// After a failure: frees a stuck bus, clears the FIFOs and the flags.
    fn fail(&mut self, status: ControllerStatus) -> I2cFault {
        let (_, sda) = self.port.pads();
        let sda_low = sda.is_low_now();
        // The MSR bits (host-tested: quadwalk_robot::rt1062::lpi2c_error).
        let error = rt1062::lpi2c_error(status.bits(), sda_low);
        if status.contains(ControllerStatus::PIN_LOW_TIMEOUT) {
            self.recover();
        }
        self.lpi2c.clear_fifo();
        self.lpi2c.clear_controller_status(ControllerStatus::all());
        I2cFault(error)
    }

    /// The bus clear on the pads as GPIO, the controller off meanwhile.
    fn recover(&mut self) {
        self.recoveries = self.recoveries.saturating_add(1);
        self.lpi2c.set_controller_enable(false);
        let (scl, sda) = self.port.pads();
        let (mut scl, mut sda) = (scl.as_gpio(), sda.as_gpio());
        // Pad access cannot fail (Infallible).
        let _freed = recovery::clear_bus(&mut scl, &mut sda, &mut SpinDelay);
        scl.as_lpi2c();
        sda.as_lpi2c();
        self.lpi2c.set_controller_enable(true);
    }
}

impl i2c::ErrorType for BoundedI2c {
    type Error = I2cFault;
}

impl i2c::I2c for BoundedI2c {
    fn transaction(
        &mut self,
        address: u8,
        operations: &mut [Operation<'_>],
    ) -> Result<(), Self::Error> {
        i2c::I2c::transaction(&mut self.lpi2c, address, operations).map_err(|s| self.fail(s))
    }
}

/// A busy-wait delay on the 600 MHz core clock (the recovery's 5 µs half periods).
struct SpinDelay;

impl DelayNs for SpinDelay {
    fn delay_ns(&mut self, ns: u32) {
        cortex_m::asm::delay(ns.saturating_mul(3) / 5 + 1);
    }
}

/// One of the four I2C pads, all GPIO_AD_B1_nn, which is GPIO1/GPIO6 bit 16 + nn in mux mode
/// ALT5:
///
/// | Teensy pin | pad | signal | LPI2C mux mode | GPIO bit |
/// | --- | --- | --- | --- | --- |
/// | 19 | GPIO_AD_B1_00 | LPI2C1 SCL | ALT3 | 16 |
/// | 18 | GPIO_AD_B1_01 | LPI2C1 SDA | ALT3 | 17 |
/// | 16 | GPIO_AD_B1_07 | LPI2C3 SCL | ALT1 | 23 |
/// | 17 | GPIO_AD_B1_06 | LPI2C3 SDA | ALT1 | 22 |
///
/// The LPI2C input-select (daisy) registers that teensy4-bsp set stay as they are: they only
/// matter in the LPI2C mux mode, to which the pads return.
#[derive(Clone, Copy)]
struct Pad {
    /// GPIO1/GPIO6 bit, 16 + the pad's number.
    bit: u32,
    /// The pad's LPI2C mux mode, with the input path on (SION).
    lpi2c_mux: u32,
}

/// SION: the pad's input path on in any mux mode (the LPI2C reads the lines it drives).
const SION: u32 = 0x10;
/// Mux mode ALT5 = GPIO, input path on.
const MUX_GPIO: u32 = 0x5 | SION;

impl Pad {
    const P19_SCL1: Pad = Pad {
        bit: 16,
        lpi2c_mux: 0x3 | SION,
    };
    const P18_SDA1: Pad = Pad {
        bit: 17,
        lpi2c_mux: 0x3 | SION,
    };
    const P16_SCL3: Pad = Pad {
        bit: 23,
        lpi2c_mux: 0x1 | SION,
    };
    const P17_SDA3: Pad = Pad {
        bit: 22,
        lpi2c_mux: 0x1 | SION,
    };

    fn set_mux(self, mode: u32) {
        // SAFETY: only the I2C pads' mux registers, while their LPI2C is disabled.
        let iomuxc = unsafe { ral::iomuxc::IOMUXC::instance() };
        match self.bit {
            16 => ral::write_reg!(ral::iomuxc, iomuxc, SW_MUX_CTL_PAD_GPIO_AD_B1_00, mode),
            17 => ral::write_reg!(ral::iomuxc, iomuxc, SW_MUX_CTL_PAD_GPIO_AD_B1_01, mode),
            22 => ral::write_reg!(ral::iomuxc, iomuxc, SW_MUX_CTL_PAD_GPIO_AD_B1_06, mode),
            23 => ral::write_reg!(ral::iomuxc, iomuxc, SW_MUX_CTL_PAD_GPIO_AD_B1_07, mode),
            _ => {}
        }
    }

    /// GPIO6 drives the pad instead of GPIO1 when IOMUXC_GPR26's bit is set.
    fn gpio(self) -> &'static ral::gpio::RegisterBlock {
        // SAFETY: reads GPR26 only.
        let gpr = unsafe { ral::iomuxc_gpr::IOMUXC_GPR::instance() };
        let fast = ral::read_reg!(ral::iomuxc_gpr, gpr, GPR26) & (1 << self.bit) != 0;
        let block = if fast {
            ral::gpio::GPIO6
        } else {
            ral::gpio::GPIO1
        };
        // SAFETY: a fixed MMIO block; only this pad's bit is written (DR_CLEAR, and GDIR
        // read-modify-written from the control task only, which drives both buses: nothing
        // else uses GPIO1/6 bits 16, 17, 22 and 23).
        unsafe { &*block }
    }

    fn is_low_now(self) -> bool {
        let gpio = self.gpio();
        ral::read_reg!(ral::gpio, gpio, PSR) & (1 << self.bit) == 0
    }

    fn as_gpio(self) -> Self {
        let gpio = self.gpio();
        // Output latch low; released (input) until driven.
        ral::write_reg!(ral::gpio, gpio, DR_CLEAR, 1 << self.bit);
        ral::modify_reg!(ral::gpio, gpio, GDIR, |d| d & !(1 << self.bit));
        self.set_mux(MUX_GPIO);
        self
    }

    fn as_lpi2c(self) {
        let gpio = self.gpio();
        ral::modify_reg!(ral::gpio, gpio, GDIR, |d| d & !(1 << self.bit));
        self.set_mux(self.lpi2c_mux);
    }
}

impl ErrorType for Pad {
    type Error = core::convert::Infallible;
}

/// Open drain: low drives the line, high releases it (the pull-ups lift it).
impl OutputPin for Pad {
    fn set_low(&mut self) -> Result<(), Self::Error> {
        let gpio = self.gpio();
        ral::modify_reg!(ral::gpio, gpio, GDIR, |d| d | (1 << self.bit));
        Ok(())
    }
    fn set_high(&mut self) -> Result<(), Self::Error> {
        let gpio = self.gpio();
        ral::modify_reg!(ral::gpio, gpio, GDIR, |d| d & !(1 << self.bit));
        Ok(())
    }
}

impl InputPin for Pad {
    fn is_high(&mut self) -> Result<bool, Self::Error> {
        Ok(!self.is_low_now())
    }
    fn is_low(&mut self) -> Result<bool, Self::Error> {
        Ok(self.is_low_now())
    }
}
