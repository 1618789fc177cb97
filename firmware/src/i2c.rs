//! The PCA9685's I2C bus with every transfer bounded in time and every failure classified.
//!
//! [`BoundedI2c`] wraps teensy4-bsp's LPI2C1 driver:
//! - **Time bound**: the LPI2C's pin-low timeout (`MCFGR3[PINLOW]`) is set to
//!   [`PIN_LOW_TIMEOUT_US`]: a clock stretched or a line held low longer ends the transfer with
//!   the pin-low flag, so no transfer waits longer than its bytes' time plus that timeout
//!   (under 1.1 ms for the 49-byte burst at 1 MHz, 1.8 ms at 400 kHz). The driver's other
//!   waits end on the bus-idle timeout the HAL configures. Anything else the RTWDOG catches.
//! - **Classification** ([`I2cFault`]): NACK, arbitration loss, a FIFO or bus error, and the
//!   pin-low timeout — `StuckBus` when SDA was low (the bus is then cleared: the two pads
//!   switched to GPIO, [`quadwalk_robot::recovery::clear_bus`], and back), `Timeout` when only
//!   SCL was.
//! - After any failure the controller's FIFOs and flags are cleared, so the robot's retry
//!   starts clean.
#![allow(
    unsafe_code,
    reason = "the LPI2C1 MCFGR3 register and the I2C pads' mux and GPIO"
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

/// LPI2C1 with bounded transfers (see the module docs).
pub struct BoundedI2c {
    lpi2c: Lpi2c,
    /// Bus clears run (each after a stuck-bus timeout).
    pub recoveries: u32,
}

impl BoundedI2c {
    /// Takes the configured LPI2C1 (pins 19/18) and sets its pin-low timeout.
    pub fn new(mut lpi2c: Lpi2c) -> BoundedI2c {
        lpi2c.disabled(|_| {
            // SAFETY: LPI2C1 is the driver's, disabled inside this closure: MCFGR3 may only be
            // written then; only this register is touched.
            let regs = unsafe { ral::lpi2c::LPI2C1::instance() };
            let prescale = ral::read_reg!(ral::lpi2c, regs, MCFGR1, PRESCALE);
            let pin_low =
                rt1062::lpi2c_pin_low(PIN_LOW_TIMEOUT_US, board::LPI2C_FREQUENCY, prescale);
            ral::write_reg!(ral::lpi2c, regs, MCFGR3, PINLOW: pin_low);
        });
        BoundedI2c {
            lpi2c,
            recoveries: 0,
        }
    }

    /// After a failure: frees a stuck bus, clears the FIFOs and the flags.
    fn fail(&mut self, status: ControllerStatus) -> I2cFault {
        let sda_low = Pad::SDA.is_low_now();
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
        let (mut scl, mut sda) = (Pad::SCL.as_gpio(), Pad::SDA.as_gpio());
        // Pad access cannot fail (Infallible).
        let _freed = recovery::clear_bus(&mut scl, &mut sda, &mut SpinDelay);
        Pad::SCL.as_lpi2c();
        Pad::SDA.as_lpi2c();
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

/// One of the two I2C pads: Teensy pin 19 (GPIO_AD_B1_00, SCL) or 18 (GPIO_AD_B1_01, SDA),
/// LPI2C1 in mux mode ALT3, GPIO1/GPIO6 bit 16/17 in ALT5.
#[derive(Clone, Copy)]
struct Pad {
    bit: u32,
}

/// Mux modes (IOMUXC SW_MUX_CTL_PAD): ALT3 = LPI2C1 with the input path on (SION), ALT5 = GPIO
/// with it on.
const MUX_LPI2C: u32 = 0x3 | 0x10;
const MUX_GPIO: u32 = 0x5 | 0x10;

impl Pad {
    const SCL: Pad = Pad { bit: 16 };
    const SDA: Pad = Pad { bit: 17 };

    fn set_mux(self, mode: u32) {
        // SAFETY: only the two I2C pads' mux registers, while the LPI2C is disabled.
        let iomuxc = unsafe { ral::iomuxc::IOMUXC::instance() };
        if self.bit == 16 {
            ral::write_reg!(ral::iomuxc, iomuxc, SW_MUX_CTL_PAD_GPIO_AD_B1_00, mode);
        } else {
            ral::write_reg!(ral::iomuxc, iomuxc, SW_MUX_CTL_PAD_GPIO_AD_B1_01, mode);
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
        // read-modify-written with interrupts of the control task's priority and below
        // excluded: nothing else uses GPIO1/6 bits 16-17).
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
        self.set_mux(MUX_LPI2C);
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
