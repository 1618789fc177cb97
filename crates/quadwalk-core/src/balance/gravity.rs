//! Gravity's direction in the footprint frame, low-passed: the ground's slope, which the COM is
//! projected along, without the gait's rocking (projected along the rocking, the COM
//! compensation rocked the simulated robot harder, until it fell).

use nalgebra::Vector3;

/// Gravity's direction must point at least this far (its z in the footprint frame, the cosine
/// of the tilt: 78°) into the feet's plane for the COM to be projected along it.
const MIN_DOWN_Z: f32 = 0.2;

/// Gravity's filtered direction this close to straight down, without a measurement, is
/// straight down: the COM is projected as without the balance again.
const GRAVITY_FADED: f32 = 1e-4;

/// Straight down, footprint frame.
const DOWN: Vector3<f32> = Vector3::new(0.0, 0.0, -1.0);

/// Gravity's direction in the footprint frame, low-passed over
/// [`crate::BalanceParams::gravity_filter_s`]; none without a measurement (the open-loop
/// path).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Gravity {
    down: Option<Vector3<f32>>,
}

impl Gravity {
    /// No measured gravity: the COM is projected straight down.
    pub(crate) const NONE: Gravity = Gravity { down: None };

    /// One step of `dt` seconds: from straight down toward `measured` (gravity's measured
    /// direction in the footprint frame) over `filter_s`, back toward straight down without
    /// one (an IMU that stopped), and none once back there.
    pub(crate) fn update(&mut self, measured: Option<Vector3<f32>>, filter_s: f32, dt: f32) {
        if measured.is_none() && self.down.is_none() {
            return;
        }
        let k = crate::fpu::clamp(dt / filter_s, 0.0, 1.0);
        let g = self.down.unwrap_or(DOWN);
        let next = g + (measured.unwrap_or(DOWN) - g) * k;
        let back =
            measured.is_none() && (next - DOWN).norm_squared() < GRAVITY_FADED * GRAVITY_FADED;
        self.down = (!back).then_some(next);
    }

    /// The direction to project the COM along: none without a measurement, or while the body
    /// lies too far over for a projection onto its feet's plane to mean anything.
    pub(crate) fn projection(&self) -> Option<Vector3<f32>> {
        self.down.filter(|d| d.z < -MIN_DOWN_Z)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn it_follows_the_measured_slope_and_fades_back_to_none_without_it() {
        let slope = Vector3::new(0.1736, 0.0, -0.9848);
        let mut g = Gravity::NONE;
        g.update(None, 0.5, 0.01);
        assert_eq!(g, Gravity::NONE);
        for _ in 0..500 {
            g.update(Some(slope), 0.5, 0.01);
        }
        let down = g.projection().unwrap();
        assert!((down - slope).norm() < 1e-3, "{down:?}");
        // Lying on its side: no projection.
        let mut side = Gravity::NONE;
        side.update(Some(Vector3::new(0.0, -1.0, 0.0)), 0.5, 0.5);
        assert!(side.projection().is_none());
        // The IMU gone: back to straight down, then exactly none.
        for _ in 0..1000 {
            g.update(None, 0.5, 0.01);
        }
        assert_eq!(g, Gravity::NONE);
    }
}
