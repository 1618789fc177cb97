extern crate std;
use std::println;

use super::*;
use quadwalk_core::RobotConfig;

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

fn host_run() -> (Summary, [bool; 6], [bool; 7]) {
    let mut body = Body::new(RobotConfig::SEED).unwrap();
    let mut states = [false; 6];
    let mut gaits = [false; 7];
    let summary = run(&mut body, DEFAULT_RATE_HZ, |_, out| {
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
    assert!(states.iter().all(|v| *v), "states visited: {states:?}");
    // walk, trot, jack-sparrow, bound, custom
    for g in [0, 1, 4, 5, 6] {
        assert!(gaits[g], "gait {g} never ran: {gaits:?}");
    }
    // 31.0 s .. 32.5 s is invalid: 150 ticks at 100 Hz.
    assert_eq!(s.rejected, 150);
    // The host hash, for the record (`--nocapture` shows it; harness/run.sh compares it with
    // the M7's). It is not pinned here: a deliberate change to the core changes it.
    println!("host summary:\n{s}");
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
