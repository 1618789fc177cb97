//! The hobby servo: a PCA9685 pulse read back into a joint angle through the robot's
//! calibration, and the servo's position controller and motor.

use quadwalk_core::{Pca9685, ServoCalibration};

/// The joint angle a servo goes to for a PCA9685 pulse of `ticks`: the inverse of
/// [`ServoCalibration::command`] (pulse → servo degrees → minus the offset → joint angle).
///
/// A horn cannot turn beyond its travel: pulses outside `[pulse_min, pulse_max]` go to the
/// nearest end of `[0, range_deg]`. The 12-bit quantisation is in `ticks` itself.
pub fn angle_from_pulse(servo: &ServoCalibration, ticks: u16) -> f32 {
    let (lo, hi) = (f32::from(servo.pulse_min), f32::from(servo.pulse_max));
    let t = f32::from(ticks);
    let fraction = if servo.reverse {
        (t - lo) / (hi - lo)
    } else {
        (hi - t) / (hi - lo)
    };
    let horn_deg = fraction.clamp(0.0, 1.0) * servo.range_deg;
    servo.angle_from_degrees(horn_deg - servo.offset_deg)
}

/// Radians of horn travel per microsecond of pulse width for this servo on this board.
pub fn rad_per_us(servo: &ServoCalibration, pca: &Pca9685) -> f32 {
    let span_us = pca.ticks_to_us(servo.pulse_max - servo.pulse_min);
    if span_us > 0.0 {
        servo.range_deg.to_radians() / span_us
    } else {
        0.0
    }
}

/// One servo type's behaviour.
///
/// The motor is a DC motor behind the gearbox: at duty `u` in `[−1, 1]` it gives
/// `τ = τ_stall·u − (τ_stall/ω₀)·ω`, limited to `±τ_stall` — the stall torque at zero speed and
/// the no-load speed `ω₀` at zero torque. The controller drives `u` in proportion to the angle
/// error beyond the deadband, reaching full duty at `full_duty_error_rad`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ServoParams {
    /// Torque at zero speed and full duty, N·m.
    pub stall_torque_nm: f32,
    /// Speed at zero torque and full duty, rad/s.
    pub no_load_speed_rad_s: f32,
    /// Pulse-width deadband: errors smaller than this (as a pulse width) are not corrected, µs.
    pub deadband_us: f32,
    /// The angle error (beyond the deadband) at which the controller reaches full duty, rad.
    pub full_duty_error_rad: f32,
    /// The motor's rotor inertia reflected through the gearbox onto the joint (rotor inertia ×
    /// gear ratio²), kg·m²: what makes a geared servo slow to accelerate, far above its horn's
    /// load on this robot's light links.
    pub armature_kg_m2: f32,
}

/// The reflected rotor inertia of both servo classes, kg·m²: an **estimate** (no datasheet
/// gives it): a 130-size brushed motor's rotor, about 0.3 g·cm² (3·10⁻⁸ kg·m²), behind a gear
/// ratio of about 275 (the no-load speed of such a motor, about 1800 rad/s, over the servo's
/// 6.5 rad/s): 3·10⁻⁸ × 275² ≈ 2.3·10⁻³ kg·m².
pub const ARMATURE_KG_M2: f32 = 2.3e-3;

/// 1 kg·cm in N·m (kgf·cm: 9.80665 N × 0.01 m).
pub const KG_CM_NM: f32 = 0.098_066_5;

impl ServoParams {
    /// A 20 kg·cm, 270° servo (DS3218 class): 21.5 kg·cm stall at 6.8 V (≈ 2.11 N·m),
    /// 0.16 s/60° no load (≈ 6.54 rad/s), 3 µs deadband; full duty 3° off target (an
    /// estimate: datasheets do not give the proportional band).
    pub const SERVO_20KG: ServoParams = ServoParams {
        stall_torque_nm: 21.5 * KG_CM_NM,
        no_load_speed_rad_s: core::f32::consts::FRAC_PI_3 / 0.16,
        deadband_us: 3.0,
        full_duty_error_rad: 3.0 * core::f32::consts::PI / 180.0,
        armature_kg_m2: ARMATURE_KG_M2,
    };

    /// A 35 kg·cm, 270° servo (DS3235 class): 35 kg·cm stall at 6.8 V (≈ 3.43 N·m),
    /// 0.13 s/60° no load (≈ 8.06 rad/s), 3 µs deadband; full duty 3° off target (estimate).
    pub const SERVO_35KG: ServoParams = ServoParams {
        stall_torque_nm: 35.0 * KG_CM_NM,
        no_load_speed_rad_s: core::f32::consts::FRAC_PI_3 / 0.13,
        deadband_us: 3.0,
        full_duty_error_rad: 3.0 * core::f32::consts::PI / 180.0,
        armature_kg_m2: ARMATURE_KG_M2,
    };

    /// Checks that every value is finite and positive (the deadband may be zero).
    pub fn is_valid(&self) -> bool {
        let positive = [
            self.stall_torque_nm,
            self.no_load_speed_rad_s,
            self.full_duty_error_rad,
        ];
        positive.iter().all(|v| v.is_finite() && *v > 0.0)
            && self.deadband_us.is_finite()
            && self.deadband_us >= 0.0
            && self.armature_kg_m2.is_finite()
            && self.armature_kg_m2 >= 0.0
    }

    /// The motor's back-EMF damping `τ_stall/ω₀`, N·m·s/rad.
    pub fn damping_nm_s(&self) -> f32 {
        self.stall_torque_nm / self.no_load_speed_rad_s
    }

    /// The duty for an angle error `target − angle` with a deadband of `deadband_rad`:
    /// zero inside the deadband, then proportional, saturating at ±1.
    pub fn duty(&self, error_rad: f32, deadband_rad: f32) -> f32 {
        let beyond = if error_rad > deadband_rad {
            error_rad - deadband_rad
        } else if error_rad < -deadband_rad {
            error_rad + deadband_rad
        } else {
            0.0
        };
        (beyond / self.full_duty_error_rad).clamp(-1.0, 1.0)
    }

    /// The motor's torque at duty `u` and joint speed `speed_rad_s`, N·m.
    pub fn torque(&self, u: f32, speed_rad_s: f32) -> f32 {
        let t = self.stall_torque_nm * u - self.damping_nm_s() * speed_rad_s;
        t.clamp(-self.stall_torque_nm, self.stall_torque_nm)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use quadwalk_core::{Joint, LegId, RobotConfig};

    #[test]
    fn pulse_to_angle_inverts_the_cores_mapping() {
        let config = RobotConfig::SEED;
        for leg in LegId::ALL {
            for joint in Joint::ALL {
                let servo = config.servo(leg, joint);
                let [lo, hi] = [
                    servo.angle_from_degrees(servo.min_deg),
                    servo.angle_from_degrees(servo.max_deg),
                ];
                let (lo, hi) = (lo.min(hi), lo.max(hi));
                // Half a tick of pulse, in joint radians.
                let half_tick = 0.5 * servo.range_deg.to_radians()
                    / f32::from(servo.pulse_max - servo.pulse_min);
                for i in 0..=200 {
                    let angle = lo + (hi - lo) * i as f32 / 200.0;
                    let command = servo.command(angle);
                    let back = angle_from_pulse(servo, command.pulse_ticks);
                    assert!(
                        (back - command.angle_rad).abs() <= half_tick + 1e-5,
                        "{leg:?} {joint:?}: {angle} -> {} ticks -> {back}",
                        command.pulse_ticks
                    );
                }
            }
        }
    }

    #[test]
    fn the_motor_has_its_stall_torque_and_no_load_speed() {
        let s = ServoParams::SERVO_20KG;
        assert!((s.stall_torque_nm - 2.108).abs() < 1e-3);
        assert!((s.no_load_speed_rad_s - 6.545).abs() < 1e-3);
        assert_eq!(s.torque(1.0, 0.0), s.stall_torque_nm);
        assert!(s.torque(1.0, s.no_load_speed_rad_s).abs() < 1e-5);
        assert_eq!(s.torque(-1.0, 10.0), -s.stall_torque_nm);
        assert_eq!(s.duty(0.001, 0.002), 0.0);
        assert_eq!(s.duty(1.0, 0.002), 1.0);
        assert!(s.duty(-0.003, 0.002) < 0.0);
        assert!(ServoParams::SERVO_35KG.is_valid());
    }
}
