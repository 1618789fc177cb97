//! The simulated IMU: an accelerometer and a gyroscope at `base_link`'s origin, axes
//! `base_link`'s, sampled every physics step, with white noise and a constant bias.

use crate::terrain::{splitmix64, unit};

/// The IMU's errors. Defaults: an MPU-6050 class part, calibrated (no bias), its noise density
/// (accelerometer 400 µg/√Hz, gyroscope 0.005 °/s/√Hz, datasheet §6.1–6.2) over the 260 Hz
/// bandwidth of its widest low-pass setting.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuParams {
    /// Standard deviation of each accelerometer sample, per axis, m/s² (default 0.063).
    pub accel_noise_m_s2: f32,
    /// Standard deviation of each gyroscope sample, per axis, rad/s (default 0.0014).
    pub gyro_noise_rad_s: f32,
    /// Constant accelerometer bias, body axes, m/s² (default 0; the part's zero-g offset
    /// uncalibrated is up to ±0.8 m/s²).
    pub accel_bias_m_s2: [f32; 3],
    /// Constant gyroscope bias, body axes, rad/s (default 0; uncalibrated up to ±0.35 rad/s).
    pub gyro_bias_rad_s: [f32; 3],
    /// The noise's seed (the same seed, the same noise).
    pub seed: u64,
}

impl Default for ImuParams {
    fn default() -> Self {
        ImuParams {
            accel_noise_m_s2: 400e-6 * 9.806_65 * 16.124_516,
            gyro_noise_rad_s: 0.005 * core::f32::consts::PI / 180.0 * 16.124_516,
            accel_bias_m_s2: [0.0; 3],
            gyro_bias_rad_s: [0.0; 3],
            seed: 0,
        }
    }
}

impl ImuParams {
    /// A perfect IMU: no noise, no bias.
    pub const IDEAL: ImuParams = ImuParams {
        accel_noise_m_s2: 0.0,
        gyro_noise_rad_s: 0.0,
        accel_bias_m_s2: [0.0; 3],
        gyro_bias_rad_s: [0.0; 3],
        seed: 0,
    };

    pub(crate) fn is_valid(&self) -> bool {
        let finite = |v: &[f32]| v.iter().all(|x| x.is_finite());
        self.accel_noise_m_s2 >= 0.0
            && self.gyro_noise_rad_s >= 0.0
            && finite(&[self.accel_noise_m_s2, self.gyro_noise_rad_s])
            && finite(&self.accel_bias_m_s2)
            && finite(&self.gyro_bias_rad_s)
    }
}

/// One IMU sample, body axes (REP-103: x forward, y left, z up).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ImuReading {
    /// Specific force (acceleration minus gravity), m/s²: `[0, 0, +g]` at rest and level.
    pub accel_m_s2: [f32; 3],
    /// Angular velocity, rad/s.
    pub gyro_rad_s: [f32; 3],
}

/// The noise generator: splitmix64 counter, Box–Muller.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Imu {
    params: ImuParams,
    counter: u64,
}

impl Imu {
    pub(crate) fn new(params: ImuParams) -> Imu {
        Imu {
            params,
            counter: params.seed,
        }
    }

    /// A standard normal sample.
    fn gaussian(&mut self) -> f32 {
        self.counter = self.counter.wrapping_add(1);
        let a = splitmix64(self.counter);
        let u1 = (unit(a) + 0.5 / (1u64 << 24) as f32).min(1.0);
        let u2 = unit(a << 24);
        (-2.0 * u1.ln()).sqrt() * (core::f32::consts::TAU * u2).cos()
    }

    /// The reading for a body whose specific force and angular velocity, in its own axes, are
    /// `accel` and `gyro`.
    pub(crate) fn read(&mut self, accel: [f32; 3], gyro: [f32; 3]) -> ImuReading {
        let p = self.params;
        let mut out = ImuReading::default();
        for ((o, a), b) in out.accel_m_s2.iter_mut().zip(accel).zip(p.accel_bias_m_s2) {
            *o = a + b + p.accel_noise_m_s2 * self.gaussian();
        }
        for ((o, w), b) in out.gyro_rad_s.iter_mut().zip(gyro).zip(p.gyro_bias_rad_s) {
            *o = w + b + p.gyro_noise_rad_s * self.gaussian();
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_noise_has_the_configured_spread_and_no_mean() {
        let mut imu = Imu::new(ImuParams {
            accel_noise_m_s2: 0.5,
            ..ImuParams::IDEAL
        });
        let n = 20_000;
        let samples: Vec<f32> = (0..n)
            .map(|_| imu.read([0.0; 3], [0.0; 3]).accel_m_s2[0])
            .collect();
        let mean = samples.iter().sum::<f32>() / n as f32;
        let sd = (samples.iter().map(|x| (x - mean) * (x - mean)).sum::<f32>() / n as f32).sqrt();
        assert!(mean.abs() < 0.02, "{mean}");
        assert!((sd - 0.5).abs() < 0.02, "{sd}");
    }

    #[test]
    fn the_defaults_are_the_datasheet_figures() {
        let p = ImuParams::default();
        assert!((p.accel_noise_m_s2 - 0.063).abs() < 0.001);
        assert!((p.gyro_noise_rad_s - 0.0014).abs() < 0.0001);
        assert!(p.is_valid());
    }

    #[test]
    fn biases_add_and_an_ideal_imu_reads_the_truth() {
        let mut imu = Imu::new(ImuParams {
            gyro_bias_rad_s: [0.0, 0.1, 0.0],
            ..ImuParams::IDEAL
        });
        let r = imu.read([0.0, 0.0, 9.8], [0.2, 0.0, 0.0]);
        assert_eq!(r.accel_m_s2, [0.0, 0.0, 9.8]);
        assert_eq!(r.gyro_rad_s, [0.2, 0.1, 0.0]);
    }
}
