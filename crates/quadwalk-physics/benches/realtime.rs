//! Physics speed as a real-time factor: simulated seconds per wall-clock second.
//! `cargo bench -p quadwalk-physics --bench realtime`; the time per iteration is for one
//! simulated second (1000 steps at the default 1 kHz), so the real-time factor is 1 s divided
//! by it. `stand_1s`: the robot holding its stand pulses, under several solver settings;
//! `walk_1s`: the core walking the physics ([`Trial`], the `--headless --physics` run) beside
//! the core alone (the kinematic headless run), in the same process.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use quadwalk_core::{Body, Command, Steering};
use quadwalk_model::Robot;
use quadwalk_physics::{FallRule, Physics, PhysicsParams, Trial};
use std::hint::black_box;
use std::time::Duration;

fn standing(c: &mut Criterion) {
    let robot = Robot::default_robot();
    let mut group = c.benchmark_group("stand_1s");
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(5));
    for (name, params) in [
        ("default", PhysicsParams::default()),
        (
            "rapier_default_1_pgs_iteration",
            PhysicsParams {
                pgs_iterations: 1,
                ..PhysicsParams::default()
            },
        ),
        (
            "12_iterations",
            PhysicsParams {
                solver_iterations: 12,
                ..PhysicsParams::default()
            },
        ),
        (
            "500_hz",
            PhysicsParams {
                rate_hz: 500.0,
                ..PhysicsParams::default()
            },
        ),
        (
            "coulomb_friction",
            PhysicsParams {
                coulomb_friction: true,
                ..PhysicsParams::default()
            },
        ),
        (
            "sleeping_allowed",
            PhysicsParams {
                allow_sleep: true,
                ..PhysicsParams::default()
            },
        ),
    ] {
        let mut p = Physics::new(&robot, params).unwrap();
        p.advance(1.0);
        group.bench_function(name, |b| {
            b.iter(|| {
                // A 100 Hz control loop holding the stand pulses: one simulated second.
                for _ in 0..100 {
                    let pulses = *p.pulses();
                    p.set_pulses(black_box(&pulses));
                    p.advance(0.01);
                }
                black_box(p.state().position_m)
            })
        });
    }
    group.finish();
}

fn walking(c: &mut Criterion) {
    let robot = Robot::default_robot();
    let command = Command {
        steering: Steering {
            forward: 1.0,
            ..Steering::STAND
        },
        ..Command::STAND
    };
    let mut group = c.benchmark_group("walk_1s");
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(5));
    let mut trial = Trial::new(&robot, PhysicsParams::default(), 100, FallRule::default()).unwrap();
    trial.run(&command, 1.0, false);
    group.bench_function("physics", |b| {
        b.iter(|| {
            for _ in 0..100 {
                trial.tick(black_box(&command));
            }
            black_box(trial.state().position_m)
        })
    });
    let mut body = Body::new(robot.config).unwrap();
    group.bench_function("kinematic", |b| {
        b.iter(|| {
            for _ in 0..100 {
                black_box(body.tick(0.01, black_box(&command)));
            }
        })
    });
    group.finish();
}

criterion_group!(benches, standing, walking);
criterion_main!(benches);
