//! The hobby servo: a PCA9685 pulse read back into a joint angle through the robot's
//! calibration (the servo's position controller and motor are the robot files'
//! [`quadwalk_model::ServoModel`]).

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
}
