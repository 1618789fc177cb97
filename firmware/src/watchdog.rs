//! The hardware watchdog (RTWDOG, the i.MX RT1062's WDOG3) and the reset reason (SRC_SRSR).
//!
//! The RTWDOG runs on the 32.768 kHz low-power oscillator with a [`TIMEOUT_MS`] timeout; the
//! control task feeds it after every completed step ([`Watchdog::feed`]), so a step that stalls
//! (a bus transfer no timeout bounds, a loop, an interrupt storm starving the task) resets the
//! processor within `TIMEOUT_MS`. The configuration is written once with `CS[UPDATE] = 0`:
//! nothing can change or disable it until the next reset. It keeps counting in WAIT mode
//! (the idle loop's `wfi`) and stops while a debugger halts the core.
//!
//! The register access is `unsafe` (as in `i2c.rs`, the only other such module): teensy4-bsp
//! takes every peripheral instance and drops the RTWDOG's and the SRC's unused, so this module
//! acquires those two once, at init, and nothing else touches them.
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

/// The running RTWDOG.
pub struct Watchdog {
    rtwdog: ral::rtwdog::RTWDOG,
    armed: bool,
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
        Watchdog { rtwdog, armed }
    }

    /// True when the chip confirmed the configuration (`CS[RCS]`). False when an earlier
    /// configuration had locked it (the boot ROM leaves it updatable; see the README).
    pub fn is_armed(&self) -> bool {
        self.armed
    }

    /// Restarts the count: the control task calls it after each completed step.
    pub fn feed(&mut self) {
        ral::write_reg!(ral::rtwdog, self.rtwdog, CNT, REFRESH);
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
