//! The balance's figures on the physics: slopes walked with and without the IMU feedback,
//! pushes while standing and walking, and provoked falls (the balance issue's table).
//!
//! `cargo run --release -p quadwalk-physics --example balance [slopes|pushes|falls]…` (all
//! sections when none is named). Each line is one run.
#![allow(clippy::print_stdout)]

use quadwalk_core::{BodyState, Command, Gait};
use quadwalk_model::Robot;
use quadwalk_physics::{Feature, PhysicsParams, Terrain, Trial, walking};
use std::f32::consts::FRAC_PI_2;
use std::process::ExitCode;

/// The robot on a `deg`-degree slope that rises along `direction_rad`, already on it.
fn on_slope(deg: f32, direction_rad: f32) -> PhysicsParams {
    PhysicsParams::on_slope(deg.to_radians(), direction_rad)
}

fn trial(robot: &Robot, params: PhysicsParams, feedback: bool) -> Result<Trial, String> {
    Trial::settled(robot, params, feedback).map_err(|e| e.to_string())
}

fn slopes(robot: &Robot) -> Result<(), String> {
    println!(
        "# 10° slope (15° where named), walk gait 0.2 m/s for 10 s; from 3 s on: the true body's mean attitude (the"
    );
    println!("# gait's rocking averaged out) and its tilt, rocking included");
    for (name, deg, direction, forward) in [
        ("up", 10.0, 0.0, 1.0),
        ("down", -10.0, 0.0, 1.0),
        ("across", 10.0, FRAC_PI_2, 1.0),
        ("standing", 10.0, 0.0, 0.0),
        ("up 15°", 15.0, 0.0, 1.0),
        ("down 15°", -15.0, 0.0, 1.0),
        ("across 15°", 15.0, FRAC_PI_2, 1.0),
        ("flat", 0.0, 0.0, 1.0),
    ] {
        for feedback in [false, true] {
            let params = if deg == 0.0 {
                PhysicsParams::default()
            } else {
                on_slope(deg, direction)
            };
            let mut t = trial(robot, params, feedback)?;
            let (v, tilt) =
                t.run_measuring_tilt(&walking(Gait::Walk, [forward, 0.0, 0.0], 0.2), 10.0, 3.0);
            println!(
                "{name:10} feedback {:3}  attitude {:5.2}° (roll {:5.2}° pitch {:5.2}°)  tilt mean {:5.2}°  p95 {:5.2}°  max {:5.2}°  fell {:?}  moved ({:+.2}, {:+.2}) m",
                if feedback { "on" } else { "off" },
                tilt.mean_attitude_tilt_rad.to_degrees(),
                tilt.mean_attitude_rad[0].to_degrees(),
                tilt.mean_attitude_rad[1].to_degrees(),
                tilt.mean_rad.to_degrees(),
                tilt.p95_rad.to_degrees(),
                tilt.max_rad.to_degrees(),
                v.fell.map(|(t, r)| format!("{t:.2} s {r:?}")),
                v.displacement_m[0],
                v.displacement_m[1],
            );
        }
    }
    Ok(())
}

/// After 2 s of `command`, a push of `impulse` N·s sideways; 3 s more.
fn pushed(
    robot: &Robot,
    command: &Command,
    impulse: f32,
    feedback: bool,
) -> Result<String, String> {
    let mut t = trial(robot, PhysicsParams::default(), feedback)?;
    t.run(command, 2.0, true);
    let pushed_at = t.verdict().duration_s;
    t.rig_mut().physics_mut().push([0.0, impulse, 0.0]);
    let mut fallen_at = None;
    for k in 0..300 {
        t.tick(command);
        if fallen_at.is_none() && t.last().state == BodyState::Fallen {
            fallen_at = Some(k as f32 * 0.01);
        }
    }
    let v = t.verdict();
    Ok(format!(
        "worst tilt {:5.1}°  physics fell {:?}  core fall event {:?}",
        v.worst_tilt_rad.to_degrees(),
        v.fell.map(|(t, r)| format!("{:.2} s {r:?}", t - pushed_at)),
        fallen_at.map(|t| format!("{t:.2} s after the push")),
    ))
}

fn pushes(robot: &Robot) -> Result<(), String> {
    println!("# a sideways push after 2 s (N·s), 3 s more; times from the push");
    for impulse in [0.5, 1.0, 2.0] {
        for (name, command) in [
            ("standing", Command::STAND),
            ("walking", walking(Gait::Walk, [1.0, 0.0, 0.0], 0.2)),
        ] {
            for feedback in [false, true] {
                println!(
                    "{impulse:3.1} N·s {name:8} feedback {:3}  {}",
                    if feedback { "on" } else { "off" },
                    pushed(robot, &command, impulse, feedback)?
                );
            }
        }
    }
    Ok(())
}

fn falls(robot: &Robot) -> Result<(), String> {
    println!("# provoked falls with feedback on");
    println!(
        "large push, standing: {}",
        pushed(robot, &Command::STAND, 4.0, true)?
    );
    println!("# walking from flat ground onto a 25° and a 40° slope (0.2 m ahead), 30 s");
    for deg in [25.0f32, 40.0] {
        for feedback in [false, true] {
            let params = PhysicsParams {
                terrain: Terrain {
                    feature: Feature::Slope {
                        angle_rad: deg.to_radians(),
                    },
                    direction_rad: 0.0,
                    start_m: 0.2,
                },
                ..PhysicsParams::default()
            };
            let mut t = trial(robot, params, feedback)?;
            let walk = walking(Gait::Walk, [1.0, 0.0, 0.0], 0.2);
            let mut fallen_at = None;
            let mut at_fall = t.state().position_m;
            for k in 1..=3000 {
                if t.tick(&walk).state == BodyState::Fallen && fallen_at.is_none() {
                    fallen_at = Some(k as f32 * 0.01);
                    at_fall = t.state().position_m;
                }
            }
            let end = t.state().position_m;
            let moved_after = if fallen_at.is_some() {
                ((end[0] - at_fall[0]).powi(2) + (end[1] - at_fall[1]).powi(2)).sqrt()
            } else {
                0.0
            };
            println!(
                "{deg}° ahead, feedback {:3}: core state {:?}, fall event at {:?} s, moved {:.2} m after it; {}",
                if feedback { "on" } else { "off" },
                t.last().state,
                fallen_at,
                moved_after,
                t.verdict(),
            );
        }
    }
    Ok(())
}

type Section = fn(&Robot) -> Result<(), String>;

const SECTIONS: [(&str, Section); 3] = [("slopes", slopes), ("pushes", pushes), ("falls", falls)];

fn main() -> ExitCode {
    let robot = Robot::default_robot();
    let args: Vec<String> = std::env::args().skip(1).collect();
    if let Some(bad) = args.iter().find(|a| !SECTIONS.iter().any(|(n, _)| n == a)) {
        eprintln!("balance: unknown section {bad:?} (slopes, pushes, falls)");
        return ExitCode::from(2);
    }
    for (name, section) in SECTIONS {
        if !(args.is_empty() || args.iter().any(|a| a == name)) {
            continue;
        }
        if let Err(e) = section(&robot) {
            eprintln!("balance: {e}");
            return ExitCode::FAILURE;
        }
    }
    ExitCode::SUCCESS
}
