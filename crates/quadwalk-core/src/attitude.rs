//! The body's attitude from an IMU: a Mahony complementary filter on the gyroscope's rates and
//! the accelerometer's gravity direction.
//!
//! Each update integrates the body rates (the gyroscope) into a unit quaternion and pulls the
//! estimate toward the accelerometer's "down" by a proportional and an integral term (the
//! integral learns a constant gyroscope bias). Where the specific force is far from gravity's
//! magnitude (a footfall's kick, a push) the accelerometer says little about "down", and its
//! correction is left out for that update. Yaw has no reference here (no magnetometer): it is
//! the gyroscope's alone and drifts.
//!
//! Frames REP-103: the IMU's axes are the body's (x forward, y left, z up); at rest and level
//! the accelerometer reads `[0, 0, +g]`. The robot application runs it at the control rate and
//! hands [`Attitude::measurement`] to [`crate::Body::tick_measured`].

use crate::balance::Measurement;
use crate::fpu::sqrtf;

/// The filter's gains and the accelerometer's gate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttitudeGains {
    /// Proportional gain on the accelerometer's error, rad/s per unit of error (the sine of
    /// the angle between measured and estimated down). Default 0.3: a time constant of about
    /// 3 s.
    pub kp: f32,
    /// Integral gain, rad/s² per unit of error (learns the gyroscope's bias). Default 0.05.
    pub ki: f32,
    /// The accelerometer corrects only while its reading's magnitude is within this fraction
    /// of `gravity_m_s2` (default 0.05: 9.3 … 10.3 m/s² on Earth).
    pub accel_gate: f32,
    /// Gravity's magnitude, m/s² (default 9.80665).
    pub gravity_m_s2: f32,
}

impl AttitudeGains {
    /// The defaults above.
    /// Chosen on the physics' walking robot with the simulated MPU-6050's noise, fed once a
    /// tick with its mean over the tick (`quadwalk-physics/tests/attitude.rs`): of kp 0.1 … 2
    /// and gates 0.05 … 0.3, kp 0.3 with a 5 % gate gave the smallest errors (0.5° roll, 0.2°
    /// pitch RMS); kp 1 with a 15 % gate, 1.0° and 1.6°.
    pub const DEFAULT: AttitudeGains = AttitudeGains {
        kp: 0.3,
        ki: 0.05,
        accel_gate: 0.05,
        gravity_m_s2: 9.806_65,
    };
}

impl Default for AttitudeGains {
    fn default() -> Self {
        AttitudeGains::DEFAULT
    }
}

/// The estimate: the body's orientation in a level frame whose yaw is where the filter
/// started.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Attitude {
    gains: AttitudeGains,
    /// `[w, x, y, z]`, unit.
    q: [f32; 4],
    /// The integral term, rad/s, body axes.
    integral: [f32; 3],
    /// Aligned on a reading ([`Attitude::align`]).
    aligned: bool,
    /// [`Attitude::fuse`]'s accelerometer readings so far toward its alignment, and how many.
    align_sum: [f32; 3],
    align_n: u8,
    /// The fallback of a robot that never stands still ([`ALIGN_MOVING_S`]): the body's
    /// rotation since the first reading (the gyroscope integrated, `[w, x, y, z]`), every
    /// reading so far turned into the first one's axes and summed, and the time they cover, s.
    moving_q: [f32; 4],
    moving_sum: [f32; 3],
    moving_s: f32,
}

/// Consecutive readings of a robot standing still that [`Attitude::fuse`] averages before it
/// aligns the filter (0.1 s at 100 Hz).
pub const ALIGN_SAMPLES: u8 = 10;

/// A reading is of a robot standing still when its rates are below this, rad/s, and its
/// specific force within the gate. A walking robot's accelerometer is no guide to "down": on
/// the physics, period means of 2 to 28 m/s², and those near 1 g off by up to 10°.
pub const STILL_RAD_S: f32 = 0.1;

/// A robot that has not stood still for [`ALIGN_SAMPLES`] readings in a row by this long after
/// the first reading, s, is aligned on the mean of every reading so far, each turned by the
/// gyroscope's integrated rotation into the axes the body had at the first: over whole strides
/// a walking body's acceleration averages out and the mean is gravity in those axes; the
/// rotation since then gives the attitude now (the gait's rocking included: aligned on the
/// plain mean, the estimate was off by the rocking, 5°, and the fall detection took it for a
/// fall).
pub const ALIGN_MOVING_S: f32 = 2.0;

fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// `q` turned further by the body rates `rate` (rad/s, body axes) over `dt_s`, normalised; `q`
/// itself when that is not finite.
fn integrate(q: [f32; 4], rate: [f32; 3], dt_s: f32) -> [f32; 4] {
    let [gx, gy, gz] = rate.map(|r| 0.5 * r * dt_s);
    let [w, x, y, z] = q;
    normalized([
        w - x * gx - y * gy - z * gz,
        x + w * gx + y * gz - z * gy,
        y + w * gy - x * gz + z * gx,
        z + w * gz + x * gy - y * gx,
    ])
    .unwrap_or(q)
}

/// The quaternion product `a b` (`[w, x, y, z]`): `b`'s rotation, then `a`'s.
fn multiply([aw, ax, ay, az]: [f32; 4], [bw, bx, by, bz]: [f32; 4]) -> [f32; 4] {
    [
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ]
}

/// `q` scaled to unit length; `None` when its length is zero or not finite.
fn normalized(q: [f32; 4]) -> Option<[f32; 4]> {
    let norm = sqrtf(q.iter().map(|c| c * c).sum());
    (norm.is_finite() && norm > 0.0).then(|| q.map(|c| c / norm))
}

/// `v` turned by the unit quaternion `q`: `q v q*`.
fn rotate([w, x, y, z]: [f32; 4], v: [f32; 3]) -> [f32; 3] {
    let u = [x, y, z];
    let t = cross(u, v).map(|c| 2.0 * c);
    let ut = cross(u, t);
    [
        v[0] + w * t[0] + ut[0],
        v[1] + w * t[1] + ut[1],
        v[2] + w * t[2] + ut[2],
    ]
}

fn finite3(v: [f32; 3]) -> bool {
    v[0].is_finite() && v[1].is_finite() && v[2].is_finite()
}

impl Attitude {
    /// Level, yaw 0.
    pub const fn new(gains: AttitudeGains) -> Attitude {
        Attitude {
            gains,
            q: [1.0, 0.0, 0.0, 0.0],
            integral: [0.0; 3],
            aligned: false,
            align_sum: [0.0; 3],
            align_n: 0,
            moving_q: [1.0, 0.0, 0.0, 0.0],
            moving_sum: [0.0; 3],
            moving_s: 0.0,
        }
    }

    /// Back to [`Attitude::new`] with the same gains: level, not aligned (an IMU found again
    /// starts afresh).
    pub fn restart(&mut self) {
        *self = Attitude::new(self.gains);
    }

    /// One IMU sample at the control rate, as the robot takes it: not finite, it is refused
    /// (`None`, the estimate as it was). The filter first aligns ([`Attitude::align`]) on the
    /// mean of [`ALIGN_SAMPLES`] readings in a row of a robot standing still ([`STILL_RAD_S`],
    /// the gate), answering `None` meanwhile (a robot powered on stands still while it homes);
    /// a robot that does not stand still so long (one walking from its first reading, or that
    /// lost its IMU while walking) is aligned on the mean of all its readings once they cover
    /// [`ALIGN_MOVING_S`] (open loop until then). Then each sample is one
    /// [`Attitude::update`] over `dt_s` and the estimate as the body takes it
    /// ([`Attitude::measurement`]).
    pub fn fuse(
        &mut self,
        gyro_rad_s: [f32; 3],
        accel_m_s2: [f32; 3],
        dt_s: f32,
    ) -> Option<Measurement> {
        if !(finite3(gyro_rad_s) && finite3(accel_m_s2)) {
            return None;
        }
        if !self.aligned {
            let [gx, gy, gz] = gyro_rad_s;
            let still = self.within_gate(accel_m_s2)
                && gx * gx + gy * gy + gz * gz < STILL_RAD_S * STILL_RAD_S;
            if still {
                for (s, a) in self.align_sum.iter_mut().zip(accel_m_s2) {
                    *s += a;
                }
                self.align_n = self.align_n.saturating_add(1);
            } else {
                self.align_sum = [0.0; 3];
                self.align_n = 0;
            }
            if dt_s.is_finite() && dt_s > 0.0 {
                // The first reading's axes are the frame; each later one turns it on by its
                // rates, as `update` does.
                if self.moving_s > 0.0 {
                    self.moving_q = integrate(self.moving_q, gyro_rad_s, dt_s);
                }
                self.moving_s += dt_s;
            }
            for (s, a) in self
                .moving_sum
                .iter_mut()
                .zip(rotate(self.moving_q, accel_m_s2))
            {
                *s += a;
            }
            if self.align_n >= ALIGN_SAMPLES {
                self.align(self.align_sum);
            } else if self.moving_s >= ALIGN_MOVING_S {
                self.align(self.moving_sum);
                if self.aligned {
                    self.q = normalized(multiply(self.q, self.moving_q)).unwrap_or(self.q);
                }
            }
            return self.aligned.then(|| self.measurement(gyro_rad_s));
        }
        self.update(gyro_rad_s, accel_m_s2, dt_s);
        Some(self.measurement(gyro_rad_s))
    }

    /// Starts from the accelerometer's `accel_m_s2` alone (roll and pitch from gravity's
    /// direction, yaw 0), as at power-on while the robot stands still. A reading that is not
    /// finite or is zero leaves the estimate as it was.
    pub fn align(&mut self, accel_m_s2: [f32; 3]) {
        let [ax, ay, az] = accel_m_s2;
        let n = sqrtf(ax * ax + ay * ay + az * az);
        if !(n.is_finite() && n > 0.0) {
            return;
        }
        let roll = libm::atan2f(ay, az);
        let pitch = libm::atan2f(-ax, sqrtf(ay * ay + az * az));
        let (sr, cr) = (libm::sinf(0.5 * roll), libm::cosf(0.5 * roll));
        let (sp, cp) = (libm::sinf(0.5 * pitch), libm::cosf(0.5 * pitch));
        self.q = [cr * cp, sr * cp, cr * sp, -sr * sp];
        self.integral = [0.0; 3];
        self.aligned = true;
    }

    /// One update over `dt_s` with the gyroscope's `gyro_rad_s` and the accelerometer's
    /// `accel_m_s2` (body axes). A non-finite input or time step leaves the estimate as it was;
    /// an accelerometer outside the gate (or zero) leaves only the gyroscope's integration.
    pub fn update(&mut self, gyro_rad_s: [f32; 3], accel_m_s2: [f32; 3], dt_s: f32) {
        if !(finite3(gyro_rad_s) && dt_s.is_finite() && dt_s > 0.0) {
            return;
        }
        let [w, x, y, z] = self.q;
        let mut rate = gyro_rad_s;
        let [ax, ay, az] = accel_m_s2;
        let n = sqrtf(ax * ax + ay * ay + az * az);
        if self.within_gate(accel_m_s2) {
            let measured = [ax / n, ay / n, az / n];
            // Up (the world's z) in the body's axes, from the estimate.
            let estimated = [
                2.0 * (x * z - w * y),
                2.0 * (w * x + y * z),
                w * w - x * x - y * y + z * z,
            ];
            let e = cross(measured, estimated);
            for ((r, i), e) in rate.iter_mut().zip(self.integral.iter_mut()).zip(e) {
                *i += self.gains.ki * e * dt_s;
                *r += self.gains.kp * e + *i;
            }
        }
        self.q = integrate(self.q, rate, dt_s);
    }

    /// A reading the accelerometer's correction takes: finite, its magnitude within the gate
    /// of gravity's.
    fn within_gate(&self, accel_m_s2: [f32; 3]) -> bool {
        let [ax, ay, az] = accel_m_s2;
        let n = sqrtf(ax * ax + ay * ay + az * az);
        let g = self.gains.gravity_m_s2;
        finite3(accel_m_s2) && n > 0.0 && libm::fabsf(n - g) <= self.gains.accel_gate * g
    }

    /// The orientation, `[w, x, y, z]`.
    pub fn quaternion(&self) -> [f32; 4] {
        self.q
    }

    /// Roll (about x) and pitch (about y), rad, ZYX convention.
    pub fn roll_pitch(&self) -> (f32, f32) {
        let [roll, pitch] = roll_pitch_of(self.q);
        (roll, pitch)
    }

    /// The integral term: the gyroscope bias learnt so far, negated, rad/s.
    pub fn bias_correction(&self) -> [f32; 3] {
        self.integral
    }

    /// The estimate as the body takes it: roll and pitch, and as their rates the gyroscope's
    /// `gyro_rad_s` about x and y with the learnt bias taken off.
    pub fn measurement(&self, gyro_rad_s: [f32; 3]) -> Measurement {
        let (roll_rad, pitch_rad) = self.roll_pitch();
        let [bx, by, _] = self.integral;
        Measurement {
            roll_rad,
            pitch_rad,
            roll_rate_rps: gyro_rad_s[0] + bx,
            pitch_rate_rps: gyro_rad_s[1] + by,
        }
    }
}

/// Roll (about x), pitch (about y) and yaw (about z) of a unit quaternion `[w, x, y, z]`, ZYX
/// convention (yaw applied last), rad.
pub fn roll_pitch_yaw(q: [f32; 4]) -> [f32; 3] {
    let [roll, pitch] = roll_pitch_of(q);
    let [w, x, y, z] = q;
    let yaw = libm::atan2f(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z));
    [roll, pitch, yaw]
}

/// [`roll_pitch_yaw`]'s roll and pitch without its yaw (the filter's every step needs no yaw:
/// one arc tangent fewer on the M7).
fn roll_pitch_of([w, x, y, z]: [f32; 4]) -> [f32; 2] {
    let roll = libm::atan2f(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y));
    let s = 2.0 * (w * y - z * x);
    let pitch = libm::asinf(crate::fpu::clamp(s, -1.0, 1.0));
    [roll, pitch]
}

#[cfg(test)]
mod tests {
    use super::*;

    const G: f32 = 9.806_65;

    /// Gravity as a body tilted by `roll` then `pitch` (ZYX) feels it.
    fn gravity(roll: f32, pitch: f32) -> [f32; 3] {
        [
            -G * libm::sinf(pitch),
            G * libm::sinf(roll) * libm::cosf(pitch),
            G * libm::cosf(roll) * libm::cosf(pitch),
        ]
    }

    #[test]
    fn angles_of_simple_rotations() {
        let (s, c) = (libm::sinf(0.25), libm::cosf(0.25));
        let [r, p, y] = roll_pitch_yaw([c, s, 0.0, 0.0]);
        assert!((r - 0.5).abs() < 1e-6 && p.abs() < 1e-6 && y.abs() < 1e-6);
        let [r, p, y] = roll_pitch_yaw([c, 0.0, 0.0, s]);
        assert!(r.abs() < 1e-6 && p.abs() < 1e-6 && (y - 0.5).abs() < 1e-6);
    }

    #[test]
    fn aligning_reads_roll_and_pitch_from_gravity() {
        let mut a = Attitude::new(AttitudeGains::DEFAULT);
        a.align(gravity(0.2, -0.1));
        let (roll, pitch) = a.roll_pitch();
        assert!(
            (roll - 0.2).abs() < 1e-5 && (pitch + 0.1).abs() < 1e-5,
            "{roll} {pitch}"
        );
        a.align([f32::NAN, 0.0, 1.0]);
        assert!((a.roll_pitch().0 - 0.2).abs() < 1e-5);
    }

    #[test]
    fn a_robot_that_never_stands_still_aligns_on_its_readings_over_2_s() {
        let mut a = Attitude::new(AttitudeGains::DEFAULT);
        let dt = 0.01;
        // A gait's rocking: roll 0.1 ± 0.08 rad at 2 Hz (the gyroscope reads its rate), pitch
        // −0.15, and a bounce of ±4 m/s² at 3 Hz along the body's z; never still.
        let w = 2.0 * core::f32::consts::TAU;
        let roll = |t: f32| 0.1 + 0.08 * libm::cosf(w * t);
        let mut aligned = None;
        for i in 0..300u16 {
            let t = f32::from(i) * dt;
            let mut accel = gravity(roll(t), -0.15);
            accel[2] += 4.0 * libm::sinf(1.5 * w * t);
            let gyro = [-0.08 * w * libm::sinf(w * t), 0.0, 0.0];
            if let Some(m) = a.fuse(gyro, accel, dt)
                && aligned.is_none()
            {
                aligned = Some((t, m.roll_rad, roll(t)));
            }
        }
        // Aligned once the readings covered ALIGN_MOVING_S (2 s: 200 of them), at the roll of
        // that moment (0.18 rad), not the readings' mean (0.1); the rocking tracked after it.
        let (t, estimated, truth) = aligned.unwrap_or((f32::NAN, 0.0, 0.0));
        assert!((t - 1.99).abs() < 0.011, "aligned at {t} s");
        assert!((estimated - truth).abs() < 0.01, "{estimated} {truth}");
        let (r, p) = a.roll_pitch();
        assert!(
            (r - roll(2.99)).abs() < 0.01 && (p + 0.15).abs() < 0.01,
            "{r} {p}"
        );
    }

    #[test]
    fn a_wrong_start_converges_to_the_accelerometers_tilt_and_learns_the_gyro_bias() {
        let mut a = Attitude::new(AttitudeGains::DEFAULT);
        let bias = [0.01, -0.02, 0.0];
        for _ in 0..60_000 {
            // 60 s at 1 kHz, still, tilted, the gyroscope biased.
            a.update(bias, gravity(0.15, 0.05), 0.001);
        }
        let (roll, pitch) = a.roll_pitch();
        assert!(
            (roll - 0.15).abs() < 2e-3 && (pitch - 0.05).abs() < 2e-3,
            "{roll} {pitch}"
        );
        let c = a.bias_correction();
        assert!(
            (c[0] + 0.01).abs() < 2e-3 && (c[1] - 0.02).abs() < 2e-3,
            "{c:?}"
        );
    }

    #[test]
    fn the_gyro_alone_integrates_a_rotation_and_kicks_are_gated_out() {
        let mut a = Attitude::new(AttitudeGains::DEFAULT);
        // 1 rad/s about x for 0.3 s, the accelerometer reading a kick of 3 g the whole time.
        for _ in 0..300 {
            a.update([1.0, 0.0, 0.0], [0.0, 0.0, 3.0 * G], 0.001);
        }
        let (roll, pitch) = a.roll_pitch();
        assert!(
            (roll - 0.3).abs() < 1e-3 && pitch.abs() < 1e-4,
            "{roll} {pitch}"
        );
        // Non-finite input changes nothing.
        let before = a;
        a.update([f32::NAN, 0.0, 0.0], gravity(0.0, 0.0), 0.001);
        a.update([0.0; 3], gravity(0.0, 0.0), -1.0);
        assert_eq!(a, before);
    }
}
