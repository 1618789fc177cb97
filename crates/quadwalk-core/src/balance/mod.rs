//! Balance: what the body does with a measured attitude.
//!
//! The robot application turns IMU samples into an attitude estimate ([`crate::Attitude`]) and
//! hands it to [`crate::Body::tick_measured`] as a [`Measurement`]. With it the body
//!
//! - **levels itself**: an integral controller turns the body in the footprint frame (the plane
//!   of its feet) until the measured roll and pitch equal the commanded ones (the posture
//!   inputs), within the posture limits ([`crate::PostureLimits`]). On a slope the feet stay on
//!   the slope and the body turns level above them ([`Levelling`]);
//! - **projects its COM along the measured gravity** onto the plane of its feet, so the COM
//!   compensation and the stability margin it reports are the ones the ground sees, not the
//!   ones of a robot on flat ground;
//! - **detects a fall**: a measured tilt beyond [`BalanceParams::fall_tilt_rad`] (now, or
//!   [`BalanceParams::fall_lookahead_s`] ahead at the measured rates) stops it, moves every
//!   servo to the safe crouch and reports [`crate::BodyState::Fallen`]. It stays there until it
//!   has been upright for [`BalanceParams::upright_time_s`] and no motion is commanded.
//!
//! Without a measurement none of this runs and the body behaves exactly as it did before the
//! balance existed; a levelling correction left from an IMU that stopped fades back to none at
//! the levelling gain's rate.

mod fall;
mod gravity;
mod levelling;

pub(crate) use fall::FallTest;
pub(crate) use gravity::Gravity;
pub use levelling::Levelling;

use crate::attitude::AttitudeGains;
use nalgebra::Vector3;

/// The attitude the robot measured this tick: its estimate of the body's (`base_link`'s) roll
/// and pitch relative to gravity, REP-103 (roll about x, positive left side up; pitch about y,
/// positive nose down), and their rates.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Measurement {
    /// Roll, radians.
    pub roll_rad: f32,
    /// Pitch, radians.
    pub pitch_rad: f32,
    /// Roll rate, rad/s (the gyroscope's x; the Euler rate for small angles).
    pub roll_rate_rps: f32,
    /// Pitch rate, rad/s (the gyroscope's y; the Euler rate for small angles).
    pub pitch_rate_rps: f32,
}

impl Measurement {
    /// All four values are finite.
    pub fn is_finite(&self) -> bool {
        self.roll_rad.is_finite()
            && self.pitch_rad.is_finite()
            && self.roll_rate_rps.is_finite()
            && self.pitch_rate_rps.is_finite()
    }

    /// Gravity's direction ("down", unit) on the body's axes.
    pub fn down_in_body(&self) -> Vector3<f32> {
        Measured::new(*self).down_in_body()
    }
}

/// A measurement with the sines and cosines of its angles, computed once a tick: the tilt tests
/// compare cosines (no arc cosine on the control path) and gravity's direction reuses them.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Measured {
    pub(crate) m: Measurement,
    sin_roll: f32,
    cos_roll: f32,
    sin_pitch: f32,
    cos_pitch: f32,
}

impl Measured {
    pub(crate) fn new(m: Measurement) -> Measured {
        let (sin_roll, cos_roll) = libm::sincosf(m.roll_rad);
        let (sin_pitch, cos_pitch) = libm::sincosf(m.pitch_rad);
        Measured {
            m,
            sin_roll,
            cos_roll,
            sin_pitch,
            cos_pitch,
        }
    }

    /// The cosine of the tilt: `cos roll · cos pitch`.
    pub(crate) fn cos_tilt(&self) -> f32 {
        self.cos_roll * self.cos_pitch
    }

    /// The cosine of the tilt `lookahead_s` ahead at the measured rates; 1 (no tilt) without
    /// computing it when neither angle then exceeds `within_rad`, as a caller does that knows
    /// the tilt it tests for cannot be reached within it (`cos² within_rad` is above its
    /// cosine: `cos a · cos b ≥ cos² max(|a|, |b|)`).
    pub(crate) fn cos_tilt_ahead(&self, lookahead_s: f32, within_rad: f32) -> f32 {
        let m = &self.m;
        // Beyond a right angle the cosine grows again: a look-ahead that far is as over as it
        // gets.
        let half_pi = core::f32::consts::FRAC_PI_2;
        let ahead = |angle: f32, rate: f32| {
            crate::fpu::clamp(angle + rate * lookahead_s, -half_pi, half_pi)
        };
        let roll = ahead(m.roll_rad, m.roll_rate_rps);
        let pitch = ahead(m.pitch_rad, m.pitch_rate_rps);
        if libm::fabsf(roll) <= within_rad && libm::fabsf(pitch) <= within_rad {
            return 1.0;
        }
        libm::cosf(roll) * libm::cosf(pitch)
    }

    /// The tilt grows: the rates turn the body further from upright.
    pub(crate) fn tilting_over(&self) -> bool {
        let m = &self.m;
        m.roll_rad * m.roll_rate_rps + m.pitch_rad * m.pitch_rate_rps > 0.0
    }

    /// [`Measurement::down_in_body`] from the stored sines and cosines.
    pub(crate) fn down_in_body(&self) -> Vector3<f32> {
        Vector3::new(
            self.sin_pitch,
            -self.cos_pitch * self.sin_roll,
            -self.cos_pitch * self.cos_roll,
        )
    }
}

/// The balance's gains and limits (the robot file's `[balance]` table).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BalanceParams {
    /// Level the body when a measurement is given (default true).
    pub levelling: bool,
    /// The levelling's integral gain, 1/s: the correction turns at this many radians per second
    /// per radian of attitude error. Default 2: a slope is levelled in about 0.5 s (time
    /// constant), slow beside the servos (about 0.1 s) so the loop stays stable, quick beside a
    /// walk up a hill.
    pub level_gain_per_s: f32,
    /// The levelling leaves a measured attitude error within this alone, radians (default
    /// 0.026, 1.5°): the attitude estimate's error while walking ([`Levelling::update`]). On
    /// flat ground the body walks in the default posture; a slope is levelled to within this.
    pub level_deadband_rad: f32,
    /// The time constant the COM's projection follows the measured gravity with, seconds
    /// (default 0.5): the ground's slope counts, the gait's rocking does not (projecting along
    /// the rocking made the COM compensation rock the body harder, on the physics).
    pub gravity_filter_s: f32,
    /// A measured tilt beyond this is a fall, radians. Default 0.40 (23°, the figure of the
    /// physics' fall rule, which it applies to roll and pitch each): beyond what the posture
    /// limits can level, short of what the feet can hold.
    pub fall_tilt_rad: f32,
    /// Beyond half the fall tilt, the fall test also looks this far ahead at the measured
    /// rates, seconds (default 0.1): a robot toppling fast is caught before it gets there.
    /// (Nearer upright the gyroscope's spikes at footfalls, 3 rad/s on the physics, would
    /// make falls of a walk.)
    pub fall_lookahead_s: f32,
    /// After a fall, the robot is upright again below this tilt, radians (default 0.17, 10°).
    pub upright_tilt_rad: f32,
    /// How long it must stay upright before it may stand up again, seconds (default 1).
    pub upright_time_s: f32,
    /// The safe crouch's body height above the feet, metres (default 0.09): low, legs folded,
    /// feet at their neutral points.
    pub crouch_height_m: f32,
    /// The attitude filter's gains (the robot application runs the filter).
    pub attitude: AttitudeGains,
}

impl BalanceParams {
    /// The defaults above.
    pub const DEFAULT: BalanceParams = BalanceParams {
        levelling: true,
        level_gain_per_s: 2.0,
        level_deadband_rad: 0.026,
        gravity_filter_s: 0.5,
        fall_tilt_rad: 0.40,
        fall_lookahead_s: 0.1,
        upright_tilt_rad: 0.17,
        upright_time_s: 1.0,
        crouch_height_m: 0.09,
        attitude: AttitudeGains::DEFAULT,
    };

    /// True when every value is in range (finite; gains and limits positive; the levelling's
    /// deadband not negative and under 45°; the upright tilt below the fall tilt; the filter's
    /// gains not negative).
    pub fn is_valid(&self) -> bool {
        let positive = |v: f32| v.is_finite() && v > 0.0;
        let a = &self.attitude;
        positive(self.level_gain_per_s)
            && self.level_deadband_rad.is_finite()
            && self.level_deadband_rad >= 0.0
            && self.level_deadband_rad < core::f32::consts::FRAC_PI_4
            && positive(self.gravity_filter_s)
            && positive(self.fall_tilt_rad)
            && self.fall_tilt_rad < core::f32::consts::FRAC_PI_2
            && self.fall_lookahead_s.is_finite()
            && self.fall_lookahead_s >= 0.0
            && positive(self.upright_tilt_rad)
            && self.upright_tilt_rad < self.fall_tilt_rad
            && self.upright_time_s.is_finite()
            && self.upright_time_s >= 0.0
            && positive(self.crouch_height_m)
            && a.kp.is_finite()
            && a.kp >= 0.0
            && a.ki.is_finite()
            && a.ki >= 0.0
            && positive(a.accel_gate)
            && positive(a.gravity_m_s2)
    }
}

impl Default for BalanceParams {
    fn default() -> Self {
        BalanceParams::DEFAULT
    }
}

#[cfg(test)]
impl Measurement {
    /// A still measurement of `roll_rad` and `pitch_rad` (the tests').
    pub(crate) fn still(roll_rad: f32, pitch_rad: f32) -> Measurement {
        Measurement {
            roll_rad,
            pitch_rad,
            ..Measurement::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tilt_and_down_agree_with_the_angles() {
        let m = Measurement::still(0.3, 0.0);
        assert!((Measured::new(m).cos_tilt() - libm::cosf(0.3)).abs() < 1e-6);
        let d = m.down_in_body();
        // Rolled left side up: down leans toward the body's −y... and the body's z.
        assert!((d.norm() - 1.0).abs() < 1e-6);
        assert!((d.y + libm::sinf(0.3)).abs() < 1e-6 && d.x.abs() < 1e-7);
        let p = Measurement::still(0.0, 0.2);
        // Nose down: down has a forward component.
        assert!((p.down_in_body().x - libm::sinf(0.2)).abs() < 1e-6);
        let ahead = Measurement {
            roll_rate_rps: 1.0,
            ..Measurement::still(0.1, 0.0)
        };
        let cos_ahead = Measured::new(ahead).cos_tilt_ahead(0.1, 0.0);
        assert!((cos_ahead - libm::cosf(0.2)).abs() < 1e-6);
        // Within `within_rad` ahead, no cosine is computed: upright.
        assert_eq!(Measured::new(ahead).cos_tilt_ahead(0.1, 0.25), 1.0);
    }

    #[test]
    fn the_defaults_are_valid_and_bad_values_are_not() {
        assert!(BalanceParams::DEFAULT.is_valid());
        let bad = [
            BalanceParams {
                level_gain_per_s: 0.0,
                ..BalanceParams::DEFAULT
            },
            BalanceParams {
                upright_tilt_rad: 0.5,
                ..BalanceParams::DEFAULT
            },
            BalanceParams {
                level_deadband_rad: -0.01,
                ..BalanceParams::DEFAULT
            },
            BalanceParams {
                fall_lookahead_s: f32::NAN,
                ..BalanceParams::DEFAULT
            },
            BalanceParams {
                crouch_height_m: -0.1,
                ..BalanceParams::DEFAULT
            },
        ];
        for b in bad {
            assert!(!b.is_valid(), "{b:?}");
        }
    }
}
