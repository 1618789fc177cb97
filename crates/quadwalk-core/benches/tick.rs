//! Speed of the control path: one full `Body::tick` (the seed's timing, `tick/walk` and
//! `tick/trot`, and the planner's, `tick/planned/walk` and `tick/planned/trot`, in the same
//! run) and one leg IK.
//!
//! Run with `cargo bench -p quadwalk-core` (or `cargo xtask bench`). For scale, the seed's Python
//! takes 87 µs per `PositionUpdate` and 2 µs per `IKSolver` call on the development machine.

use criterion::{Criterion, criterion_group, criterion_main};
use quadwalk_core::{
    Body, Command, Gait, LegId, RobotConfig, Steering, Vector3, inverse_kinematics,
};
use std::hint::black_box;

fn walking_body(config: RobotConfig, gait: Gait) -> (Body, Command) {
    let mut body = match Body::new(config) {
        Ok(body) => body,
        Err(e) => panic!("seed config rejected: {e}"),
    };
    let command = Command {
        steering: Steering {
            forward: 0.8,
            left: 0.2,
            turn: 0.3,
            ..Steering::STAND
        },
        gait,
        ..Command::STAND
    };
    for _ in 0..200 {
        body.tick(0.01, &command);
    }
    (body, command)
}

fn tick(c: &mut Criterion) {
    for (timing, config) in [("", RobotConfig::SEED), ("planned/", RobotConfig::PLANNED)] {
        for gait in [Gait::Walk, Gait::Trot] {
            let (mut body, command) = walking_body(config, gait);
            c.bench_function(&format!("tick/{timing}{}", gait.name()), |b| {
                b.iter(|| black_box(body.tick(black_box(0.01), black_box(&command))))
            });
        }
    }
}

fn leg_ik(c: &mut Criterion) {
    let geometry = RobotConfig::SEED.geometry;
    let target = Vector3::new(0.16, 0.12, -0.17);
    c.bench_function("leg_ik", |b| {
        b.iter(|| {
            black_box(inverse_kinematics(
                &geometry,
                black_box(LegId::LeftFront),
                black_box(&target),
            ))
        })
    });
}

criterion_group!(benches, tick, leg_ik);
criterion_main!(benches);
