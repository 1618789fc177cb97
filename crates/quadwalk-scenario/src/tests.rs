extern crate std;
use std::println;

use super::*;
use quadwalk_core::{BodyState, RobotConfig};

#[test]
fn fnv1a64_matches_reference_vectors() {
    let hash = |s: &[u8]| {
        let mut h = Fnv1a64::new();
        h.write(s);
        h.finish()
    };
    assert_eq!(hash(b""), 0xcbf2_9ce4_8422_2325);
    assert_eq!(hash(b"a"), 0xaf63_dc4c_8601_ec8c);
    assert_eq!(hash(b"foobar"), 0x8594_4171_f739_67e8);
}

#[test]
fn the_table_is_ordered_and_only_the_marked_entries_are_invalid() {
    let cfg = RobotConfig::SEED;
    for pair in SCENARIO.windows(2) {
        assert!(pair[0].0 < pair[1].0, "{} !< {}", pair[0].0, pair[1].0);
    }
    assert_eq!(SCENARIO[0].0, 0.0);
    assert!(SCENARIO[SCENARIO.len() - 1].0 < DURATION_S as f32);
    for (t, c) in &SCENARIO {
        let invalid = (31.0..32.5).contains(t);
        assert_eq!(c.validate(&cfg).is_err(), invalid, "entry at {t} s");
    }
}

fn host_run() -> (Summary, [bool; 7], [bool; 7]) {
    host_run_with(false)
}

fn host_run_with(imu: bool) -> (Summary, [bool; 7], [bool; 7]) {
    let mut body = Body::new(RobotConfig::SEED).unwrap();
    let mut states = [false; 7];
    let mut gaits = [false; 7];
    let tick = |b: &mut Body, dt, c: &_, m: Option<&_>| b.tick_measured(dt, c, m);
    let summary = run_with(&mut body, DEFAULT_RATE_HZ, imu, tick, |_, out| {
        states[usize::from(out.state.kind())] = true;
        let g = Gait::NAMED.iter().position(|g| *g == out.gait).unwrap_or(6);
        gaits[g] = true;
        for j in out.joints.iter().flatten() {
            assert!(j.angle_rad.is_finite() && j.servo_deg.is_finite());
        }
        assert!(out.stability_margin_m.is_finite());
    })
    .unwrap();
    (summary, states, gaits)
}

#[test]
fn the_scenario_covers_every_state_and_the_asked_gaits_and_rejects_the_invalid_commands() {
    let (s, states, gaits) = host_run();
    assert_eq!(s.ticks, 6000);
    // Every state but Fallen, which needs a measurement.
    assert!(states[..6].iter().all(|v| *v), "states visited: {states:?}");
    assert!(!states[6]);
    // walk, trot, jack-sparrow, bound, custom
    for g in [0, 1, 4, 5, 6] {
        assert!(gaits[g], "gait {g} never ran: {gaits:?}");
    }
    // 31.0 s .. 32.5 s is invalid: 150 ticks at 100 Hz.
    assert_eq!(s.rejected, 150);
    // The host hash, for the record (`--nocapture` shows it; harness/run.sh compares it with
    // the M7's).
    println!("host summary:\n{s}");
}

#[test]
fn without_a_measurement_the_core_runs_exactly_as_before_the_balance() {
    // Pinned when the balance (Body::tick_measured) was added: the open-loop run's hashes
    // from the core just before it. A deliberate change of the open-loop core changes them;
    // update them then, and say so in the commit.
    let (s, _, _) = host_run();
    assert_eq!(s.stream_hash, 0xa17e_800b_7552_64f3, "{s}");
    assert_eq!(s.detail_hash, 0x3b37_3af3_c0f2_12c5, "{s}");
}

#[test]
fn the_imu_run_levels_falls_stands_up_again_and_hashes_the_same_twice() {
    let mut body = Body::new(RobotConfig::SEED).unwrap();
    let rate = DEFAULT_RATE_HZ;
    let mut fallen_at = None;
    let mut stood_up_at = None;
    let mut largest_level = 0.0f32;
    let mut faded = false;
    let mut last_state = None;
    let a = run_imu(&mut body, rate, |k, out| {
        let t = k as f32 / rate as f32;
        largest_level = largest_level.max(out.levelling_rad.norm());
        if (14.5..15.0).contains(&t) && out.levelling_rad.norm() < 0.02 {
            faded = true;
        }
        if out.state == BodyState::Fallen && fallen_at.is_none() {
            fallen_at = Some(t);
        }
        if last_state == Some(BodyState::Fallen) && out.state != BodyState::Fallen {
            stood_up_at = Some(t);
        }
        last_state = Some(out.state);
        assert!(out.stability_margin_m.is_finite());
    })
    .unwrap();
    assert!(a.imu && a.ticks == 6000);
    // The levelling reached its limits (the scripted slope does not answer it) and faded out
    // while the IMU was lost.
    assert!(largest_level > 0.15, "{largest_level}");
    assert!(faded);
    // The fall is caught on the way over (the look-ahead), before 0.4 rad is reached at 42.2 s.
    let fallen_at = fallen_at.expect("no fall detected");
    assert!((42.0..42.2).contains(&fallen_at), "fell at {fallen_at}");
    // Upright from 43 s, standing commanded from 44 s: up again then, not before.
    let stood_up_at = stood_up_at.expect("never stood up");
    assert!(
        (44.0..44.1).contains(&stood_up_at),
        "stood up at {stood_up_at}"
    );
    let (b, states, _) = host_run_with(true);
    assert_eq!(a, b);
    assert!(states.iter().all(|v| *v), "states visited: {states:?}");
    let (open_loop, _, _) = host_run();
    assert_ne!(a.stream_hash, open_loop.stream_hash);
    println!("host IMU summary:\n{a}");
}

#[test]
fn two_runs_hash_the_same_and_the_checkpoints_end_in_the_stream_hash() {
    let (a, _, _) = host_run();
    let (b, _, _) = host_run();
    assert_eq!(a, b);
    assert_eq!(a.checkpoints[CHECKPOINTS - 1], a.stream_hash);
    assert_ne!(a.checkpoints[0], a.checkpoints[1]);
}

#[test]
fn a_rate_too_low_for_the_core_is_refused() {
    let mut body = Body::new(RobotConfig::SEED).unwrap();
    assert_eq!(min_rate_hz(), 20);
    assert_eq!(run(&mut body, 0, |_, _| {}), Err(ScenarioError::Rate));
    assert_eq!(run(&mut body, 19, |_, _| {}), Err(ScenarioError::Rate));
    let s = run(&mut body, 20, |_, _| {}).unwrap();
    assert_eq!(s.ticks, 1200);
}

#[test]
fn the_imu_runs_readings_are_gravity_at_its_attitude_and_its_rates() {
    let rate = DEFAULT_RATE_HZ;
    for k in 0..ticks(rate) {
        match (imu_measurement(k, rate), imu_reading(k, rate)) {
            (None, None) => {}
            (Some(m), Some((gyro, accel))) => {
                assert_eq!(gyro, [m.roll_rate_rps, m.pitch_rate_rps, 0.0]);
                let g = libm::sqrtf(accel.iter().map(|a| a * a).sum());
                assert!((g - 9.806_65).abs() < 1e-4, "tick {k}: {accel:?}");
                // The accelerometer's roll and pitch are the measurement's.
                let roll = libm::atan2f(accel[1], accel[2]);
                let pitch = libm::atan2f(-accel[0], libm::hypotf(accel[1], accel[2]));
                assert!(
                    (roll - m.roll_rad).abs() < 1e-5 && (pitch - m.pitch_rad).abs() < 1e-5,
                    "tick {k}: {m:?} {accel:?}"
                );
            }
            (m, r) => panic!("tick {k}: {m:?} but {r:?}"),
        }
    }
}
