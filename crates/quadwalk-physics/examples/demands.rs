//! What the core's walk asks of the servos, against what they can do: the fastest commanded
//! joint speed per joint type (from one tick's angle to the next), and the fastest shift of
//! the COM compensation, for each gait at 0.1 and 0.3 m/s forward (10 s, the first 2 s left
//! out), with the servo's no-load speed beside it.
//!
//! `cargo run --release -p quadwalk-physics --example demands`
#![allow(clippy::print_stdout)]

use quadwalk_core::{Body, Gait, Joint};
use std::process::ExitCode;

fn main() -> ExitCode {
    let robot = quadwalk_model::Robot::default_robot();
    let servos = robot.servo_models;
    let dt = 0.01f32;
    println!(
        "servo no-load speed: 20 kg·cm {:.1} rad/s (coax, femur), 35 kg·cm {:.1} rad/s (tibia)",
        servos.servo_20kg.no_load_speed_rad_s, servos.servo_35kg.no_load_speed_rad_s
    );
    println!("gait          speed  coax  femur  tibia (rad/s)  compensation shift (m/s)");
    for gait in Gait::NAMED {
        for speed_mps in [0.1, 0.3] {
            let Ok(mut body) = Body::new(robot.config) else {
                eprintln!("demands: the default robot's configuration is invalid");
                return ExitCode::from(2);
            };
            let command = quadwalk_physics::walking(gait, [1.0, 0.0, 0.0], speed_mps);
            let mut last = body.tick(dt, &command);
            let mut worst = [0.0f32; 3];
            let mut worst_shift = 0.0f32;
            for tick in 1..1000 {
                let out = body.tick(dt, &command);
                if tick >= 200 {
                    for (now, before) in out.joints.iter().zip(&last.joints) {
                        for j in Joint::ALL {
                            let speed =
                                (now[j.index()].angle_rad - before[j.index()].angle_rad).abs() / dt;
                            worst[j.index()] = worst[j.index()].max(speed);
                        }
                    }
                    worst_shift =
                        worst_shift.max((out.compensation_m - last.compensation_m).norm() / dt);
                }
                last = out;
            }
            println!(
                "{:<12} {speed_mps:>5.1} {:>5.1} {:>6.1} {:>6.1}          {:>5.2}",
                format!("{gait:?}"),
                worst[0],
                worst[1],
                worst[2],
                worst_shift
            );
        }
    }
    ExitCode::SUCCESS
}
