//! The hardware watchdog (RTWDOG, the i.MX RT1062's WDOG3) and the reset reason (SRC_SRSR).
//!
//! The RTWDOG runs on the 32.768 kHz low-power oscillator with a [`TIMEOUT_MS`] timeout; the
//! control task feeds it after every completed step ([`Watchdog::feed`]), so a step that stalls
//! (a bus transfer no timeout bounds, a loop, an interrupt storm starving the task) resets the
//! processor within `TIMEOUT_MS`. The configuration is written once with `CS[UPDATE] = 0`:
//! nothing can change or disable it until the next reset. It keeps counting in WAIT mode
//! (the idle loop's `wfi`) and stops while a debugger halts the core.
//!
//! imxrt-rt's start-up code disables the RTWDOG keeping its `CS[UPDATE]` bit as the reset or
//! the boot ROM left it. If that locked the configuration (the chip does not confirm ours:
//! `CS[RCS]` stays 0), the watchdog is WDOG1 instead: its shortest timeout, [`WDOG1_TIMEOUT_MS`]
//! (500 ms), enabled for good (its enable bit is write-once), fed the same way
//! ([`Watchdog::kind`] says which runs).
//!
//! The register access is `unsafe` (as in `i2c.rs`, the only other such module): teensy4-bsp
//! takes every peripheral instance and drops the RTWDOG's, WDOG1's and the SRC's unused, so this
//! module acquires those three once, at init, and nothing else touches them.
#![allow(
    unsafe_code,
    reason = "the RTWDOG and SRC registers; see the module docs"
)]

use quadwalk_link::ResetReason;
use quadwalk_robot::rt1062::{self, RTWDOG_LPO_HZ, srsr};
use teensy4_bsp::ral;

/// The watchdog timeout, milliseconds: five control periods at 100 Hz. A step's longest
/// bounded run (every bus call failing after its retries) is under 10 ms.
pub const TIMEOUT_MS: u32 = 50;

/// CNT: the unlock key (32-bit commands).
const UNLOCK: u32 = 0xD928_C520;
/// CNT: the refresh key (32-bit commands).
const REFRESH: u32 = 0xB480_A602;

/// CS bits (RM: RTWDOG CS).
const CS_WAIT: u32 = 1 << 1;
const CS_EN: u32 = 1 << 7;
const CS_CLK_LPO: u32 = 0b01 << 8;
const CS_RCS: u32 = 1 << 10;
const CS_ULK: u32 = 1 << 11;
const CS_CMD32EN: u32 = 1 << 13;
const CS_FLG: u32 = 1 << 14;

/// How long to wait for the unlock and the reconfiguration (each takes a few bus clocks).
const SPIN: u32 = 10_000;

/// WDOG1's timeout when the RTWDOG cannot be configured (`WCR[WT] = 0`: 0.5 s), milliseconds.
pub const WDOG1_TIMEOUT_MS: u32 = 500;

/// WDOG1 WCR: WT (timeout (WT + 1) · 0.5 s), WDA and SRS high (no WDOG_B pin, no software
/// reset), WDE (on, write-once), WDBG (paused under a debugger); WDW = 0: counting in WAIT mode.
const WDOG1_WCR: u16 =
    (((WDOG1_TIMEOUT_MS / 500 - 1) as u16) << 8) | (1 << 5) | (1 << 4) | (1 << 2) | (1 << 1);

/// Which hardware watchdog runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// The RTWDOG, [`TIMEOUT_MS`].
    Rtwdog,
    /// WDOG1, [`WDOG1_TIMEOUT_MS`]: the RTWDOG's configuration was locked.
    Wdog1,
}

/// The running watchdog.
pub struct Watchdog {
    rtwdog: ral::rtwdog::RTWDOG,
    wdog1: ral::wdog::WDOG1,
    kind: Kind,
}

impl Watchdog {
    /// Starts the RTWDOG with [`TIMEOUT_MS`]. Call once, at init.
    pub fn start() -> Watchdog {
        // SAFETY: the BSP dropped its RTWDOG instance; this is the only one (see the module
        // docs), created once at init.
        let rtwdog = unsafe { ral::rtwdog::RTWDOG::instance() };
        let toval = u32::from(rt1062::rtwdog_toval(TIMEOUT_MS, RTWDOG_LPO_HZ));
        let armed = cortex_m::interrupt::free(|_| {
            // Unlock, then the whole configuration within the unlock window (128 bus clocks).
            ral::write_reg!(ral::rtwdog, rtwdog, CNT, UNLOCK);
            let unlocked = spin_until(|| ral::read_reg!(ral::rtwdog, rtwdog, CS) & CS_ULK != 0);
            ral::write_reg!(ral::rtwdog, rtwdog, WIN, 0);
            ral::write_reg!(ral::rtwdog, rtwdog, TOVAL, toval);
            // No UPDATE: locked until the next reset. FLG written 1 clears an old timeout flag.
            ral::write_reg!(
                ral::rtwdog,
                rtwdog,
                CS,
                CS_EN | CS_CLK_LPO | CS_CMD32EN | CS_WAIT | CS_FLG
            );
            unlocked && spin_until(|| ral::read_reg!(ral::rtwdog, rtwdog, CS) & CS_RCS != 0)
        });
        // SAFETY: as for the RTWDOG: the BSP dropped its WDOG1 instance, this is the only one.
        let wdog1 = unsafe { ral::wdog::WDOG1::instance() };
        let kind = if armed {
            Kind::Rtwdog
        } else {
            ral::write_reg!(ral::wdog, wdog1, WCR, WDOG1_WCR);
            Kind::Wdog1
        };
        Watchdog {
            rtwdog,
            wdog1,
            kind,
        }
    }

    /// Which watchdog runs.
    pub fn kind(&self) -> Kind {
        self.kind
    }

    /// Restarts the count: the control task calls it after each completed step.
    pub fn feed(&mut self) {
        match self.kind {
            Kind::Rtwdog => ral::write_reg!(ral::rtwdog, self.rtwdog, CNT, REFRESH),
            Kind::Wdog1 => {
                ral::write_reg!(ral::wdog, self.wdog1, WSR, 0x5555);
                ral::write_reg!(ral::wdog, self.wdog1, WSR, 0xAAAA);
            }
        }
    }
}

fn spin_until(mut done: impl FnMut() -> bool) -> bool {
    (0..SPIN).any(|_| done())
}

/// Why the chip reset (SRC_SRSR), and the register cleared for the next boot. Call once, at
/// init, before the watchdog starts.
pub fn take_reset_reason() -> ResetReason {
    // SAFETY: the BSP dropped its SRC instance; this is the only access, once at init.
    let src = unsafe { ral::src::SRC::instance() };
    let bits = ral::read_reg!(ral::src, src, SRSR);
    ral::write_reg!(ral::src, src, SRSR, bits & srsr::ALL);
    rt1062::reset_reason(bits)
}
