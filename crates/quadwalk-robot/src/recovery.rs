//! Freeing an I2C bus whose SDA line a device holds low (a servo board that lost a clock
//! mid-byte, e.g. across a brown-out): up to nine clock pulses on SCL until the device lets
//! SDA go, then a STOP (I2C specification UM10204 §3.1.16, "bus clear").
//!
//! Generic over embedded-hal pins so the sequence is tested on the host; the firmware calls it
//! with the two LPI2C pads switched to GPIO (`firmware/src/i2c.rs`).

use embedded_hal::delay::DelayNs;
use embedded_hal::digital::{InputPin, OutputPin};

/// Clock pulses at most: a device mid-byte needs at most eight to finish it and one for the
/// acknowledge.
pub const CLOCKS: u8 = 9;

/// Half a clock period, microseconds (a 100 kHz clock: any device follows it).
pub const HALF_PERIOD_US: u32 = 5;

/// What [`clear_bus`] found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Recovery {
    /// SDA was low before the clocks: the bus was stuck.
    pub was_stuck: bool,
    /// Clock pulses sent.
    pub clocks: u8,
    /// SDA is high after the STOP: the bus is free.
    pub freed: bool,
}

/// Clocks SCL until SDA is released (at most [`CLOCKS`] pulses), then sends a STOP (SDA pulled
/// low while SCL is low, SCL released, then SDA released: SDA rises while SCL is high). `scl` and `sda` are open-drain: `set_high` releases the
/// line, `set_low` pulls it down. Pin errors end the recovery early and are returned.
pub fn clear_bus<E>(
    scl: &mut impl OutputPin<Error = E>,
    sda: &mut (impl OutputPin<Error = E> + InputPin<Error = E>),
    delay: &mut impl DelayNs,
) -> Result<Recovery, E> {
    sda.set_high()?;
    scl.set_high()?;
    delay.delay_us(HALF_PERIOD_US);
    let was_stuck = sda.is_low()?;
    let mut clocks = 0;
    while clocks < CLOCKS && sda.is_low()? {
        scl.set_low()?;
        delay.delay_us(HALF_PERIOD_US);
        scl.set_high()?;
        delay.delay_us(HALF_PERIOD_US);
        clocks += 1;
    }
    // STOP: SDA goes low while SCL is low, then SCL high, then SDA high.
    scl.set_low()?;
    delay.delay_us(HALF_PERIOD_US);
    sda.set_low()?;
    delay.delay_us(HALF_PERIOD_US);
    scl.set_high()?;
    delay.delay_us(HALF_PERIOD_US);
    sda.set_high()?;
    delay.delay_us(HALF_PERIOD_US);
    let freed = sda.is_high()?;
    Ok(Recovery {
        was_stuck,
        clocks,
        freed,
    })
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use embedded_hal_mock::eh1::delay::NoopDelay;
    use embedded_hal_mock::eh1::digital::{Mock, State, Transaction as T};
    use std::vec::Vec;

    fn stop() -> Vec<T> {
        std::vec![T::set(State::Low), T::set(State::High)]
    }

    /// SCL's transactions for `clocks` pulses: released, the pulses, the STOP's low-high.
    fn scl_for(clocks: u8) -> Vec<T> {
        let mut t = std::vec![T::set(State::High)];
        for _ in 0..clocks {
            t.extend(stop());
        }
        t.extend(stop());
        t
    }

    /// Runs [`clear_bus`] on mocks expecting `clocks` pulses on SCL and these SDA reads: the
    /// first (before the clocks), one before each pulse and the one that ends them, and
    /// `last` after the STOP.
    fn recover(clocks: u8, reads: &[State], last: State) -> Recovery {
        let mut sda_t = std::vec![T::set(State::High)];
        sda_t.extend(reads.iter().map(|s| T::get(*s)));
        sda_t.extend(stop());
        sda_t.push(T::get(last));
        let (mut scl, mut sda) = (Mock::new(&scl_for(clocks)), Mock::new(&sda_t));
        let r = clear_bus(&mut scl, &mut sda, &mut NoopDelay).unwrap();
        scl.done();
        sda.done();
        r
    }

    #[test]
    fn a_device_holding_sda_gets_clocks_until_it_lets_go_then_a_stop() {
        // Stuck, still low before each of 3 pulses, then released.
        let reads = [State::Low; 4].into_iter().chain([State::High]);
        let reads: Vec<State> = reads.collect();
        assert_eq!(
            recover(3, &reads, State::High),
            Recovery {
                was_stuck: true,
                clocks: 3,
                freed: true
            }
        );
    }

    #[test]
    fn a_free_bus_gets_only_a_stop_and_a_dead_one_nine_clocks() {
        let r = recover(0, &[State::High, State::High], State::High);
        assert_eq!((r.was_stuck, r.clocks, r.freed), (false, 0, true));
        // Low before the clocks and before each of the nine: no read after the ninth.
        let reads = [State::Low; 1 + CLOCKS as usize];
        let r = recover(CLOCKS, &reads, State::Low);
        assert_eq!((r.was_stuck, r.clocks, r.freed), (true, 9, false));
    }
}
