//! Fall detection: a measured tilt beyond the fall limit, now or a look-ahead away, and the
//! upright test a fallen body stands up again on.

use crate::balance::{BalanceParams, Measured};

/// The fall and upright tests of [`BalanceParams`], their cosines computed once: the tests
/// compare cosines (no arc cosine on the control path).
#[derive(Clone, Copy, Debug)]
pub(crate) struct FallTest {
    /// The cosine of the fall tilt.
    cos_fall_tilt: f32,
    /// The cosine of half the fall tilt: the look-ahead applies beyond it.
    cos_half_fall_tilt: f32,
    /// Roll and pitch both within this cannot make a fall's tilt: `acos √cos_fall_tilt`.
    fall_free_rad: f32,
    /// How far ahead the look-ahead looks, seconds.
    lookahead_s: f32,
    /// The cosine of the upright tilt.
    cos_upright_tilt: f32,
}

impl FallTest {
    /// The tests of `balance`.
    pub(crate) fn new(balance: &BalanceParams) -> FallTest {
        let cos_fall_tilt = libm::cosf(balance.fall_tilt_rad);
        FallTest {
            cos_fall_tilt,
            cos_half_fall_tilt: libm::cosf(0.5 * balance.fall_tilt_rad),
            fall_free_rad: libm::acosf(crate::fpu::sqrtf(cos_fall_tilt)),
            lookahead_s: balance.fall_lookahead_s,
            cos_upright_tilt: libm::cosf(balance.upright_tilt_rad),
        }
    }

    /// A measured tilt beyond the fall limit: now, or a look-ahead away once beyond half of it
    /// and still tilting over (the rates' spikes at footfalls do not count near upright, nor a
    /// quick recovery).
    pub(crate) fn is_fall(&self, m: &Measured) -> bool {
        let cos_tilt = m.cos_tilt();
        cos_tilt < self.cos_fall_tilt
            || (cos_tilt < self.cos_half_fall_tilt
                && m.tilting_over()
                && m.cos_tilt_ahead(self.lookahead_s, self.fall_free_rad) < self.cos_fall_tilt)
    }

    /// Upright: a measured tilt below the upright tilt.
    pub(crate) fn is_upright(&self, m: &Measured) -> bool {
        m.cos_tilt() > self.cos_upright_tilt
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::balance::Measurement;

    fn measured(roll_rad: f32, roll_rate_rps: f32) -> Measured {
        Measured::new(Measurement {
            roll_rate_rps,
            ..Measurement::still(roll_rad, 0.0)
        })
    }

    #[test]
    fn a_tilt_beyond_the_limit_now_or_ahead_is_a_fall_and_a_recovery_is_not() {
        // The defaults: a fall beyond 0.4 rad, 0.1 s ahead beyond 0.2 rad, upright below 0.17.
        let test = FallTest::new(&BalanceParams::DEFAULT);
        assert!(test.is_fall(&measured(0.41, 0.0)));
        assert!(!test.is_fall(&measured(0.39, 0.0)));
        // 0.3 rad, going over at 2 rad/s: 0.5 rad a look-ahead away.
        assert!(test.is_fall(&measured(0.3, 2.0)));
        // The same rate back toward upright, or a footfall's spike near upright: no fall.
        assert!(!test.is_fall(&measured(0.3, -2.0)));
        assert!(!test.is_fall(&measured(0.1, 3.0)));
        assert!(test.is_upright(&measured(-0.16, 0.0)));
        assert!(!test.is_upright(&measured(0.18, 0.0)));
    }
}
