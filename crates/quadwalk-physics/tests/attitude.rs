//! The core's attitude filter on the physics' simulated IMU (MPU-6050 class noise): its roll
//! and pitch against the true body's while the robot walks, fed once a control tick with the
//! IMU's mean over the tick.
#![allow(clippy::unwrap_used)]

use quadwalk_core::{Attitude, AttitudeGains, Gait};
use quadwalk_model::Robot;
use quadwalk_physics::{PhysicsParams, Trial, walking};

/// Root-mean-square roll and pitch errors, rad, over `seconds` of `command` after 2 s.
fn rms_error(params: PhysicsParams, forward: f32, seconds: f64) -> (f32, f32, f32) {
    let robot = Robot::default_robot();
    let mut trial = Trial::new(&robot, params, 100, Default::default()).unwrap();
    let mut att = Attitude::new(AttitudeGains::DEFAULT);
    att.align(trial.state().imu.accel_m_s2);
    let command = walking(Gait::Walk, [forward, 0.0, 0.0], 0.2);
    let (mut sum, mut n, mut worst) = ([0.0f64; 2], 0u32, 0.0f32);
    for tick in 0..((seconds + 2.0) * 100.0) as u32 {
        trial.tick(&command);
        let imu = trial.rig().imu_period_mean();
        att.update(imu.gyro_rad_s, imu.accel_m_s2, 0.01);
        if tick >= 200 {
            let [roll, pitch, _] = trial.state().roll_pitch_yaw();
            let (r, p) = att.roll_pitch();
            let e = [r - roll, p - pitch];
            for (s, e) in sum.iter_mut().zip(e) {
                *s += f64::from(e * e);
            }
            worst = worst.max(e[0].abs()).max(e[1].abs());
            n += 1;
        }
    }
    let rms = |s: f64| (s / f64::from(n)).sqrt() as f32;
    (rms(sum[0]), rms(sum[1]), worst)
}

/// Walking 20 s on flat ground with the IMU's noise: roll and pitch within 1° RMS (the balance
/// issue's goal for the filter).
#[test]
fn the_filter_follows_the_walking_body_within_a_degree_rms() {
    let (roll, pitch, worst) = rms_error(PhysicsParams::default(), 1.0, 20.0);
    eprintln!(
        "RMS error roll {:.2}° pitch {:.2}°, worst {:.2}°",
        roll.to_degrees(),
        pitch.to_degrees(),
        worst.to_degrees()
    );
    assert!(roll.to_degrees() < 1.0 && pitch.to_degrees() < 1.0);
}
