//! A seeded, deterministic simulation compared with a committed snapshot.
//!
//! A fixed 20 s script of commands runs through `Body::tick` at 100 Hz from the boot pose
//! (`Body::at_home`). Every tick's joint pulses, states and the exact bits of every `f32` of its
//! `TickOutput` are hashed (FNV-1a); the hash and rows sampled once a second are compared with
//! `tests/data/snapshots/body_walk.txt`. Any change of the core's behaviour, however small, shows
//! here. To accept an intended change, re-bless:
//!
//! ```text
//! QUADWALK_BLESS=1 cargo test -p quadwalk-tests --test snapshot
//! ```
#![allow(
    clippy::expect_used,
    reason = "test helpers: a failed expect is a failed test"
)]

use quadwalk_core::{
    Body, BodyState, Command, Gait, Joint, LegId, Mode, RobotConfig, Steering, TickOutput,
};
use quadwalk_tests::body::yaw;
use quadwalk_tests::data_dir;
use quadwalk_tests::fingerprint::{Fnv1a, WriteOutput};
use std::fmt::Write as _;

const RATE_HZ: u32 = 100;
const DURATION_S: u32 = 20;
/// The tick that gets an invalid (NaN) command.
const INVALID_TICK: u32 = 600;

/// The command in force at time `t` (seconds) of the script.
fn script(t: f32) -> Command {
    let steer = |forward, left, turn| Steering {
        forward,
        left,
        turn,
        ..Steering::STAND
    };
    let (gait, mode, steering) = match t {
        // Boot: home → walking position (a timed move), then stand.
        t if t < 2.0 => (Gait::Walk, Mode::Walk, steer(0.0, 0.0, 0.0)),
        t if t < 5.0 => (Gait::Walk, Mode::Walk, steer(1.0, 0.0, 0.0)),
        t if t < 8.0 => (Gait::Walk, Mode::Walk, steer(0.5, 0.0, 0.5)),
        t if t < 10.0 => (Gait::Walk, Mode::Walk, steer(0.0, 1.0, 0.0)),
        t if t < 12.5 => (
            Gait::Trot,
            Mode::Walk,
            Steering {
                speed_mps: 0.3,
                ..steer(0.7, 0.0, -0.2)
            },
        ),
        t if t < 14.0 => (
            Gait::Trot,
            Mode::Stand,
            Steering {
                height: 0.5,
                roll: 0.3,
                pitch: -0.4,
                yaw: 0.2,
                shift_x: 0.3,
                ..Steering::STAND
            },
        ),
        t if t < 17.0 => (Gait::JackSparrow, Mode::Walk, steer(-1.0, 0.0, -0.3)),
        t if t < 18.5 => (Gait::Walk, Mode::Walk, steer(0.0, 0.0, 1.0)),
        t if t < 19.2 => (Gait::Walk, Mode::Stand, steer(0.0, 0.0, 0.0)),
        _ => (Gait::Walk, Mode::Home, steer(0.0, 0.0, 0.0)),
    };
    Command {
        steering,
        gait,
        mode,
    }
}

/// Runs the script, calling `visit(tick index, output)` for every tick.
fn run(mut visit: impl FnMut(u32, &TickOutput)) {
    let dt = 1.0 / RATE_HZ as f32;
    let mut body = Body::at_home(RobotConfig::SEED).expect("the seed robot is valid");
    for k in 0..RATE_HZ * DURATION_S {
        let mut command = script(k as f32 * dt);
        // One invalid command in the middle: the tick must report it and carry on.
        if k == INVALID_TICK {
            command.steering.forward = f32::NAN;
        }
        visit(k, &body.tick(dt, &command));
    }
}

/// Runs the script and renders the snapshot file's text.
fn render() -> String {
    let dt = 1.0 / RATE_HZ as f32;
    let ticks = RATE_HZ * DURATION_S;
    let mut hash = Fnv1a::default();
    let mut rows = String::new();
    run(|k, out| {
        hash.write_output(out);
        if (k + 1) % RATE_HZ == 0 || k == INVALID_TICK {
            let p = out.world_from_footprint.translation.vector * 1000.0;
            let _ = write!(
                rows,
                "{:6.2} {:<9} {:<13} {:.4} {:8.2} {:8.1} {:8.1} {:8.2} {:>5}",
                (k + 1) as f32 * dt,
                out.state.name(),
                out.gait.name(),
                out.phase,
                out.stability_margin_m * 1000.0,
                p.x,
                p.y,
                yaw(&out.world_from_footprint).to_degrees(),
                if out.error.is_some() { "error" } else { "ok" },
            );
            for leg in LegId::ALL {
                for joint in Joint::ALL {
                    let _ = write!(rows, " {:3}", out.joint(leg, joint).pulse_ticks);
                }
            }
            rows.push('\n');
        }
    });
    format!(
        "# Snapshot of tests/tests/snapshot.rs: RobotConfig::SEED from Body::at_home, a fixed {DURATION_S} s\n\
         # script of commands through Body::tick at {RATE_HZ} Hz. `hash` is FNV-1a (64 bit) over every tick's\n\
         # joint pulses, states and the bits of every f32 of its TickOutput; the rows sample the run.\n\
         # An intended change of the core's behaviour changes this file. Re-bless it with\n\
         #     QUADWALK_BLESS=1 cargo test -p quadwalk-tests --test snapshot\n\
         # review the rows' diff, and commit the file with the change that caused it.\n\
         ticks {ticks}\n\
         hash {:#018x}\n\
         #    t_s state     gait          phase margin_mm     x_mm     y_mm  yaw_deg input  pulses lf_coax lf_femur lf_tibia rf_* lr_* rr_*\n\
         {rows}",
        hash.finish()
    )
}

#[test]
fn body_walk_matches_the_committed_snapshot() {
    let path = data_dir().join("snapshots").join("body_walk.txt");
    let now = render();
    if std::env::var("QUADWALK_BLESS").as_deref() == Ok("1") {
        std::fs::create_dir_all(path.parent().expect("has a parent")).expect("mkdir snapshots");
        std::fs::write(&path, &now).expect("write the snapshot");
        eprintln!("blessed {}", path.display());
        return;
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e}; create it with QUADWALK_BLESS=1 cargo test -p quadwalk-tests --test snapshot",
            path.display()
        )
    });
    if committed != now {
        let diff: Vec<String> = committed
            .lines()
            .zip(now.lines())
            .filter(|(a, b)| a != b)
            .take(6)
            .map(|(a, b)| format!("- {a}\n+ {b}"))
            .collect();
        panic!(
            "the body's trajectory differs from {} (first differing lines below; {} vs {} lines).\n\
             If the change is intended, re-bless with \
             QUADWALK_BLESS=1 cargo test -p quadwalk-tests --test snapshot\n{}",
            path.display(),
            committed.lines().count(),
            now.lines().count(),
            diff.join("\n")
        );
    }
}

#[test]
fn the_snapshot_script_is_deterministic_and_covers_every_state_and_gait_it_names() {
    assert_eq!(render(), render());
    let mut states = Vec::new();
    let mut gaits = Vec::new();
    let mut errors = Vec::new();
    run(|k, out| {
        if !states.contains(&out.state) {
            states.push(out.state);
        }
        if out.state == BodyState::Walking && !gaits.contains(&out.gait) {
            gaits.push(out.gait);
        }
        if out.error.is_some() {
            errors.push(k);
        }
    });
    for state in [
        BodyState::Home,
        BodyState::Moving,
        BodyState::Standing,
        BodyState::Starting,
        BodyState::Walking,
        BodyState::Stopping,
    ] {
        assert!(states.contains(&state), "never {state:?}: {states:?}");
    }
    for gait in [Gait::Walk, Gait::Trot, Gait::JackSparrow] {
        assert!(gaits.contains(&gait), "never walked in {gait:?}: {gaits:?}");
    }
    assert_eq!(errors, [INVALID_TICK]);
}
