//! The levelling: the roll and pitch the body turns in the footprint frame, on top of the
//! posture inputs, so that it stands level on a slope.

use crate::balance::Measurement;
use nalgebra::Vector2;

/// The levelling correction: the roll and pitch (radians) the body turns in the footprint frame
/// on top of the posture inputs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Levelling {
    correction: Vector2<f32>,
}

/// A correction below this (radians) that is fading out is none: the body is upright again
/// and takes the exact path it takes without balance.
const FADED_RAD: f32 = 1e-4;

impl Levelling {
    /// No correction.
    pub const NONE: Levelling = Levelling {
        correction: Vector2::new(0.0, 0.0),
    };

    /// The correction, `(roll, pitch)` radians.
    pub fn correction(&self) -> Vector2<f32> {
        self.correction
    }

    /// One step of `dt` seconds. With a measurement, the correction integrates the error
    /// between the `wanted` and the measured attitude (`(roll, pitch)`, radians) beyond
    /// `deadband` at `gain` 1/s; where none would leave the error within the deadband, it
    /// fades toward none at the same rate, and otherwise only as far as the error stays
    /// within it. With no deadband it is a plain integrator. The correction is held
    /// within `±limit` less the posture input `wanted` (so input and correction together stay
    /// within the limits). Without a measurement it fades back to none at the same rate.
    ///
    /// The deadband is the attitude estimate's own error while walking: the filter's gravity
    /// leans about 1° with the gait's accelerations (on the physics), a tilt the levelling
    /// would otherwise build into the posture on flat ground and keep after the walk.
    pub fn update(
        &mut self,
        measured: Option<&Measurement>,
        wanted: Vector2<f32>,
        limit: Vector2<f32>,
        (gain, deadband): (f32, f32),
        dt: f32,
    ) {
        let k = crate::fpu::clamp(gain * dt, 0.0, 1.0);
        match measured {
            Some(m) => {
                let error = wanted - Vector2::new(m.roll_rad, m.pitch_rad);
                // The error falls as the correction grows (one for one): the corrections that
                // leave it within the deadband span `c + e ± deadband`. The correction moves
                // toward the one of them nearest none, at the gain.
                let axis = |c: f32, e: f32| {
                    let aim = crate::fpu::clamp(0.0, c + e - deadband, c + e + deadband);
                    let next = c + (aim - c) * k;
                    if aim == 0.0 && libm::fabsf(next) < FADED_RAD {
                        0.0
                    } else {
                        next
                    }
                };
                let c = Vector2::new(
                    axis(self.correction.x, error.x),
                    axis(self.correction.y, error.y),
                );
                let room = |limit: f32, input: f32| {
                    let lo = -limit - input;
                    let hi = limit - input;
                    (lo.min(0.0), hi.max(0.0))
                };
                let (rlo, rhi) = room(limit.x, wanted.x);
                let (plo, phi) = room(limit.y, wanted.y);
                self.correction = Vector2::new(
                    crate::fpu::clamp(c.x, rlo, rhi),
                    crate::fpu::clamp(c.y, plo, phi),
                );
            }
            None => {
                if self.correction == Vector2::zeros() {
                    return;
                }
                self.correction *= 1.0 - k;
                if libm::fabsf(self.correction.x) < FADED_RAD
                    && libm::fabsf(self.correction.y) < FADED_RAD
                {
                    self.correction = Vector2::zeros();
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levelling_converges_on_a_constant_slope_and_stays_within_the_limits() {
        // A 0.15 rad pitched ground: measured = ground + correction.
        let mut l = Levelling::NONE;
        let limit = Vector2::new(0.2, 0.2);
        for _ in 0..300 {
            let c = l.correction();
            let m = Measurement::still(0.05 + c.x, 0.15 + c.y);
            l.update(Some(&m), Vector2::zeros(), limit, (2.0, 0.0), 0.01);
        }
        assert!(
            (l.correction().x + 0.05).abs() < 1e-3,
            "{:?}",
            l.correction()
        );
        assert!(
            (l.correction().y + 0.15).abs() < 1e-3,
            "{:?}",
            l.correction()
        );
        // A slope beyond the limits: held at the limit.
        for _ in 0..300 {
            let c = l.correction();
            l.update(
                Some(&Measurement::still(0.0, 0.5 + c.y)),
                Vector2::zeros(),
                limit,
                (2.0, 0.0),
                0.01,
            );
        }
        assert!((l.correction().y + 0.2).abs() < 1e-6);
        // A posture input takes its share of the limit.
        for _ in 0..300 {
            let c = l.correction();
            l.update(
                Some(&Measurement::still(0.0, 0.5 + c.y)),
                Vector2::new(0.0, -0.1),
                limit,
                (2.0, 0.0),
                0.01,
            );
        }
        assert!((l.correction().y + 0.1).abs() < 1e-6);
    }

    #[test]
    fn without_a_measurement_the_correction_fades_to_exactly_none() {
        let mut l = Levelling::NONE;
        l.update(
            Some(&Measurement::still(0.1, -0.1)),
            Vector2::zeros(),
            Vector2::new(0.2, 0.2),
            (2.0, 0.0),
            0.05,
        );
        assert!(l.correction() != Vector2::zeros());
        for _ in 0..1000 {
            l.update(
                None,
                Vector2::zeros(),
                Vector2::new(0.2, 0.2),
                (2.0, 0.0),
                0.01,
            );
        }
        assert_eq!(l.correction(), Vector2::zeros());
    }

    /// One 10 ms step on ground tilted `(roll, pitch)`: the measurement is the ground's tilt
    /// plus the correction; limits ±0.2 rad, gain 2.
    fn step_on(l: &mut Levelling, (roll, pitch): (f32, f32), deadband: f32) {
        let c = l.correction();
        let m = Measurement::still(roll + c.x, pitch + c.y);
        let limit = Vector2::new(0.2, 0.2);
        l.update(Some(&m), Vector2::zeros(), limit, (2.0, deadband), 0.01);
    }

    #[test]
    fn an_error_within_the_deadband_is_left_alone_and_a_slope_is_levelled_to_its_edge() {
        let db = 0.026;
        // A correction built on a slope, then flat ground whose estimate leans 0.02 rad (less
        // than the deadband): the correction fades to exactly none and stays there.
        let mut l = Levelling::NONE;
        for _ in 0..300 {
            step_on(&mut l, (0.0, 0.15), db);
        }
        // Levelled to the deadband's edge, from above: no chatter across it.
        let edge = -0.15 + db;
        assert!(
            (l.correction().y - edge).abs() < 1e-3,
            "{:?}",
            l.correction()
        );
        let mut last = l.correction().y;
        for _ in 0..300 {
            step_on(&mut l, (0.0, 0.15), db);
            let y = l.correction().y;
            assert!(y <= last + 1e-6 && y >= -0.15 - db, "{y} after {last}");
            last = y;
        }
        let mut in_band = false;
        for _ in 0..1000 {
            step_on(&mut l, (0.0, 0.02), db);
            // Once in the band, the fading never takes the error out of it.
            let inside = (0.02 + l.correction().y).abs() <= db + 1e-6;
            assert!(inside || !in_band, "{:?}", l.correction());
            in_band |= inside;
        }
        assert_eq!(l.correction(), Vector2::zeros());
        // Within the band from the start: nothing is built at all.
        let mut l = Levelling::NONE;
        for _ in 0..100 {
            step_on(&mut l, (-0.02, 0.025), db);
        }
        assert_eq!(l.correction(), Vector2::zeros());
    }
}
