//! i.MX RT1062 facts the firmware uses, here so the host tests check them: the reset
//! controller's status bits, the RTWDOG's timeout value and the LPI2C pin-low timeout.
//! Register layouts: *i.MX RT1060 Reference Manual* rev. 3, chapters SRC (SRSR), RTWDOG and
//! LPI2C (MCFGR1, MCFGR3).

use quadwalk_link::{BusError, ResetReason};

/// `SRC_SRSR` bits (write 1 to clear; they accumulate until cleared).
pub mod srsr {
    /// Power-on reset (`ipp_reset_b`).
    pub const POWER_ON: u32 = 1 << 0;
    /// Cortex-M7 lockup or software reset request (`lockup_sysresetreq`).
    pub const LOCKUP_SYSRESETREQ: u32 = 1 << 1;
    /// Central security unit (`csu_reset_b`).
    pub const CSU: u32 = 1 << 2;
    /// The reset pin (`ipp_user_reset_b`).
    pub const USER: u32 = 1 << 3;
    /// WDOG1 or WDOG2 timeout (`wdog_rst_b`).
    pub const WDOG: u32 = 1 << 4;
    /// JTAG reset (`jtag_rst_b`).
    pub const JTAG: u32 = 1 << 5;
    /// JTAG software reset (`jtag_sw_rst`).
    pub const JTAG_SW: u32 = 1 << 6;
    /// RTWDOG (WDOG3) timeout (`wdog3_rst_b`).
    pub const WDOG3: u32 = 1 << 7;
    /// Temperature sensor (`tempsense_rst_b`).
    pub const TEMPSENSE: u32 = 1 << 8;
    /// Every bit, to clear them all.
    pub const ALL: u32 = 0x1FF;
}

/// Why the chip reset, from `SRC_SRSR`. Several bits may be set (they accumulate until
/// cleared); the failures come first: a watchdog, then a lockup, overheating, the debugger,
/// the reset pin, power-on.
pub const fn reset_reason(srsr_bits: u32) -> ResetReason {
    if srsr_bits & (srsr::WDOG3 | srsr::WDOG) != 0 {
        ResetReason::Watchdog
    } else if srsr_bits & srsr::LOCKUP_SYSRESETREQ != 0 {
        ResetReason::Lockup
    } else if srsr_bits & srsr::TEMPSENSE != 0 {
        ResetReason::Overheat
    } else if srsr_bits & (srsr::JTAG | srsr::JTAG_SW) != 0 {
        ResetReason::Debugger
    } else if srsr_bits & srsr::USER != 0 {
        ResetReason::Pin
    } else if srsr_bits & srsr::POWER_ON != 0 {
        ResetReason::PowerOn
    } else {
        ResetReason::Unknown
    }
}

/// The RTWDOG's low-power oscillator clock (`CS[CLK] = 01`, LPO_CLK), hertz.
pub const RTWDOG_LPO_HZ: u32 = 32_768;

/// The RTWDOG `TOVAL` for `timeout_ms` on a `clock_hz` clock without the 256 prescaler:
/// rounded up, 1..=0xFFFF.
pub const fn rtwdog_toval(timeout_ms: u32, clock_hz: u32) -> u16 {
    let ticks = (timeout_ms as u64 * clock_hz as u64).div_ceil(1_000);
    if ticks == 0 {
        1
    } else if ticks > 0xFFFF {
        0xFFFF
    } else {
        ticks as u16
    }
}

/// The RTWDOG timeout `toval` gives on a `clock_hz` clock, microseconds.
pub const fn rtwdog_timeout_us(toval: u16, clock_hz: u32) -> u64 {
    if clock_hz == 0 {
        return u64::MAX;
    }
    toval as u64 * 1_000_000 / clock_hz as u64
}

/// The LPI2C `MCFGR3[PINLOW]` value for a pin-low timeout of at least `timeout_us`: the flag
/// sets when SCL or SDA stays low for `PINLOW · 256` cycles of the functional clock
/// (`clock_hz`) divided by `2^prescale` (`MCFGR1[PRESCALE]`). Rounded up, 1..=0xFFF.
pub const fn lpi2c_pin_low(timeout_us: u32, clock_hz: u32, prescale: u32) -> u32 {
    let divider = 1u64 << (if prescale > 7 { 7 } else { prescale });
    let cycles = (timeout_us as u64 * clock_hz as u64).div_ceil(1_000_000);
    let value = cycles.div_ceil(256 * divider);
    if value == 0 {
        1
    } else if value > 0xFFF {
        0xFFF
    } else {
        value as u32
    }
}

/// LPI2C `MSR` error flags, by bit: NACK detected (10), arbitration lost (11), FIFO error (12),
/// bus busy (25). (The pin-low timeout, bit 13, is [`MSR_PIN_LOW`], looked at first.)
pub const MSR_ERRORS: [(u32, BusError); 4] = [
    (10, BusError::Nack),
    (11, BusError::ArbitrationLoss),
    (12, BusError::Bus),
    (25, BusError::Bus),
];

/// The `MSR` pin-low timeout flag's bit.
pub const MSR_PIN_LOW: u32 = 13;

/// The [`BusError`] of a failed LPI2C transfer from its `MSR` bits; `sda_low` is what the SDA
/// pad reads after the failure. The pin-low timeout comes first (the other flags may follow
/// from it): a stuck bus when SDA is still low, else a timeout (SCL held); then the flags in
/// [`MSR_ERRORS`]' order.
pub fn lpi2c_error(msr_bits: u32, sda_low: bool) -> BusError {
    let set = |bit: u32| msr_bits & (1 << bit) != 0;
    if set(MSR_PIN_LOW) {
        return if sda_low {
            BusError::StuckBus
        } else {
            BusError::Timeout
        };
    }
    MSR_ERRORS
        .iter()
        .find(|(bit, _)| set(*bit))
        .map_or(BusError::Other, |(_, error)| *error)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reset_reason_puts_failures_first() {
        assert_eq!(reset_reason(srsr::POWER_ON), ResetReason::PowerOn);
        assert_eq!(
            reset_reason(srsr::POWER_ON | srsr::WDOG3),
            ResetReason::Watchdog
        );
        assert_eq!(reset_reason(srsr::WDOG), ResetReason::Watchdog);
        assert_eq!(
            reset_reason(srsr::USER | srsr::LOCKUP_SYSRESETREQ),
            ResetReason::Lockup
        );
        assert_eq!(
            reset_reason(srsr::TEMPSENSE | srsr::USER),
            ResetReason::Overheat
        );
        assert_eq!(reset_reason(srsr::JTAG_SW), ResetReason::Debugger);
        assert_eq!(reset_reason(srsr::USER), ResetReason::Pin);
        assert_eq!(reset_reason(srsr::CSU), ResetReason::Unknown);
        assert_eq!(reset_reason(0), ResetReason::Unknown);
    }

    #[test]
    fn lpi2c_flags_classify_with_the_pin_low_timeout_first() {
        // The bits as imxrt-hal's ControllerStatus names them.
        let (nack, arbitration, fifo, pin_low, busy) =
            (1 << 10, 1 << 11, 1 << 12, 1 << 13, 1 << 25);
        assert_eq!(lpi2c_error(pin_low | nack, true), BusError::StuckBus);
        assert_eq!(lpi2c_error(pin_low | arbitration, false), BusError::Timeout);
        assert_eq!(lpi2c_error(nack | busy, false), BusError::Nack);
        assert_eq!(lpi2c_error(arbitration, true), BusError::ArbitrationLoss);
        assert_eq!(lpi2c_error(fifo, false), BusError::Bus);
        assert_eq!(lpi2c_error(busy, false), BusError::Bus);
        assert_eq!(lpi2c_error(0, false), BusError::Other);
    }

    #[test]
    fn the_watchdog_timeout_is_50_ms_on_the_lpo_clock() {
        let toval = rtwdog_toval(50, RTWDOG_LPO_HZ);
        assert_eq!(toval, 1_639);
        let us = rtwdog_timeout_us(toval, RTWDOG_LPO_HZ);
        assert!((50_000..50_100).contains(&us), "{us}");
        assert_eq!(rtwdog_toval(0, RTWDOG_LPO_HZ), 1);
        assert_eq!(rtwdog_toval(10_000, RTWDOG_LPO_HZ), 0xFFFF);
    }

    #[test]
    fn the_pin_low_timeout_is_at_least_what_is_asked() {
        // 8 MHz, no prescaler: 500 µs = 4000 cycles → 16 × 256.
        assert_eq!(lpi2c_pin_low(500, 8_000_000, 0), 16);
        assert_eq!(lpi2c_pin_low(500, 8_000_000, 1), 8);
        for prescale in 0..8 {
            let v = lpi2c_pin_low(500, 8_000_000, prescale);
            let us = u64::from(v) * 256 * (1 << prescale) * 1_000_000 / 8_000_000;
            assert!(us >= 500, "{prescale}: {us}");
        }
        assert_eq!(lpi2c_pin_low(1_000_000, 8_000_000, 0), 0xFFF);
        assert_eq!(lpi2c_pin_low(0, 8_000_000, 0), 1);
    }
}
