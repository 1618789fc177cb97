//! How each servo type behaves, for the physics (`quadwalk-physics`): the optional
//! `[servo_model.20kg]` and `[servo_model.35kg]` tables of `calibration.toml`, in datasheet
//! units there (kg·cm, s/60°, µs, degrees) and SI here. A table or key left out takes the class
//! figures below ([`ServoModel::SERVO_20KG`], [`ServoModel::SERVO_35KG`]); the model's README
//! gives their sources.

use quadwalk_core::ServoKind;

/// One servo type's behaviour.
///
/// The motor is a DC motor behind the gearbox: at duty `u` in `[−1, 1]` it gives
/// `τ = τ_stall·u − (τ_stall/ω₀)·ω`, limited to `±τ_stall` — the stall torque at zero speed and
/// the no-load speed `ω₀` at zero torque. The controller drives `u` in proportion to the angle
/// error beyond the deadband, reaching full duty at `full_duty_error_rad`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ServoModel {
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

pub use quadwalk_core::speed_from_s_per_60deg;

impl ServoModel {
    /// A 20 kg·cm, 270° servo (DS3218 class): 21.5 kg·cm stall at 6.8 V (≈ 2.11 N·m),
    /// 0.16 s/60° no load (≈ 6.54 rad/s), 3 µs deadband; full duty 3° off target (an
    /// estimate: datasheets do not give the proportional band).
    pub const SERVO_20KG: ServoModel =
        ServoModel::hobby(21.5, ServoKind::Servo20Kg.no_load_s_per_60deg());

    /// A 35 kg·cm, 270° servo (DS3235 class): 35 kg·cm stall at 6.8 V (≈ 3.43 N·m),
    /// 0.13 s/60° no load (≈ 8.06 rad/s), 3 µs deadband; full duty 3° off target (estimate).
    pub const SERVO_35KG: ServoModel =
        ServoModel::hobby(35.0, ServoKind::Servo35Kg.no_load_s_per_60deg());

    /// A hobby servo of the datasheet's stall torque (kg·cm) and no-load time for 60°
    /// (seconds), with the classes' 3 µs deadband, full duty 3° off target and
    /// [`ARMATURE_KG_M2`].
    pub const fn hobby(stall_kg_cm: f32, no_load_s_per_60deg: f32) -> ServoModel {
        ServoModel {
            stall_torque_nm: stall_kg_cm * KG_CM_NM,
            no_load_speed_rad_s: speed_from_s_per_60deg(no_load_s_per_60deg),
            deadband_us: 3.0,
            full_duty_error_rad: 3.0f32.to_radians(),
            armature_kg_m2: ARMATURE_KG_M2,
        }
    }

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

/// The model of each servo type of a robot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ServoModels {
    /// `type = "20kg"` servos.
    pub servo_20kg: ServoModel,
    /// `type = "35kg"` servos.
    pub servo_35kg: ServoModel,
}

impl Default for ServoModels {
    /// The class figures of both types.
    fn default() -> Self {
        ServoModels {
            servo_20kg: ServoModel::SERVO_20KG,
            servo_35kg: ServoModel::SERVO_35KG,
        }
    }
}

impl ServoModels {
    /// The model of a servo type.
    pub fn of(&self, kind: ServoKind) -> &ServoModel {
        match kind {
            ServoKind::Servo20Kg => &self.servo_20kg,
            ServoKind::Servo35Kg => &self.servo_35kg,
        }
    }

    /// Both models, to change them alike.
    pub fn each_mut(&mut self) -> [&mut ServoModel; 2] {
        [&mut self.servo_20kg, &mut self.servo_35kg]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_motor_has_its_stall_torque_and_no_load_speed() {
        let s = ServoModel::SERVO_20KG;
        assert!((s.stall_torque_nm - 2.108).abs() < 1e-3);
        assert!((s.no_load_speed_rad_s - 6.545).abs() < 1e-3);
        assert_eq!(s.torque(1.0, 0.0), s.stall_torque_nm);
        assert!(s.torque(1.0, s.no_load_speed_rad_s).abs() < 1e-5);
        assert_eq!(s.torque(-1.0, 10.0), -s.stall_torque_nm);
        assert_eq!(s.duty(0.001, 0.002), 0.0);
        assert_eq!(s.duty(1.0, 0.002), 1.0);
        assert!(s.duty(-0.003, 0.002) < 0.0);
        assert!(ServoModel::SERVO_35KG.is_valid());
        assert_eq!(
            ServoModels::default().of(ServoKind::Servo35Kg),
            &ServoModel::SERVO_35KG
        );
    }
}
