//! The physics' verdicts on the default robot: every steering direction, COM compensation on
//! and off, every gait at two speeds, terrain (each open loop and with the IMU in the loop),
//! and the sensitivity to mass and servo (open loop).
//!
//! `cargo run --release -p quadwalk-physics --example verdicts [directions|trot|seed|compensation|gaits|terrain|sweep]…`
//! (all sections when none is named). Each line is one run's verdict.
#![allow(clippy::print_stdout)]

use quadwalk_core::{Command, Gait, GaitTiming, RobotConfig};
use quadwalk_model::Robot;
use quadwalk_physics::{
    DIRECTIONS, Feature, PhysicsParams, Terrain, Trial, Verdict, walking as walk,
};
use std::process::ExitCode;

fn judge(
    robot: &Robot,
    params: PhysicsParams,
    command: &Command,
    seconds: f64,
) -> Result<Verdict, String> {
    Trial::judge(robot, params, command, seconds).map_err(|e| e.to_string())
}

fn with_gait(robot: &Robot, stance: f32, compensation: bool) -> Robot {
    let mut r = robot.clone();
    let mut config: RobotConfig = r.config;
    config.gait.stance_fraction = stance;
    config.gait.com_compensation = compensation;
    r.config = config;
    r
}

/// The robot with the seed's masses (`None`) or the budget's scaled by `scale`.
fn with_mass(robot: &Robot, scale: Option<f32>) -> Result<Robot, String> {
    let mut config = robot.config;
    config.mass = match scale {
        None => RobotConfig::SEED.mass,
        Some(k) => quadwalk_core::MassModel {
            body_kg: k * config.mass.body_kg,
            coax_kg: k * config.mass.coax_kg,
            femur_kg: k * config.mass.femur_kg,
            tibia_kg: k * config.mass.tibia_kg,
            ..config.mass
        },
    };
    let urdf = quadwalk_model::to_urdf(&config, &robot.name).map_err(|e| e.to_string())?;
    Robot::from_strs(&urdf, "scaled.urdf", &robot.calibration, "calibration.toml")
        .map_err(|e| e.to_string())
}

/// Where the terrain's feature begins ahead of the body's origin, m: 6 cm ahead of the front
/// feet, which the planned walk reaches after about 4 s.
const TERRAIN_START_M: f32 = 0.2;

fn line(name: &str, v: &Verdict) {
    println!("{name:<28} {v}");
}

/// One run of a table: its name, robot, world, command and length.
struct Case<'a> {
    name: String,
    robot: &'a Robot,
    params: PhysicsParams,
    command: Command,
    seconds: f64,
}

impl<'a> Case<'a> {
    fn new(
        name: impl Into<String>,
        robot: &'a Robot,
        params: PhysicsParams,
        command: Command,
        seconds: f64,
    ) -> Case<'a> {
        Case {
            name: name.into(),
            robot,
            params,
            command,
            seconds,
        }
    }
}

/// Every steering direction of `gait` at 0.2 m/s, 30 s on `params`.
fn directions(robot: &Robot, gait: Gait, params: PhysicsParams) -> Vec<Case<'_>> {
    DIRECTIONS
        .iter()
        .map(|(name, d)| Case::new(*name, robot, params, walk(gait, *d, 0.2), 30.0))
        .collect()
}

/// Every case of a table open loop, then with the IMU ([`Trial::judge_with_imu`]: 0.7 s
/// standing first; a line follows where the balance reported a fall), each run on a thread of
/// its own (they are independent).
fn table(cases: &[Case<'_>]) -> Result<(), String> {
    type Run = Result<(Verdict, bool), String>;
    let runs: Vec<Run> = std::thread::scope(|s| {
        let handles: Vec<_> = [false, true]
            .into_iter()
            .flat_map(|imu| cases.iter().map(move |c| (imu, c)))
            .map(|(imu, c)| {
                s.spawn(move || -> Run {
                    if imu {
                        Trial::judge_with_imu(c.robot, c.params, &c.command, c.seconds)
                            .map_err(|e| e.to_string())
                    } else {
                        Ok((judge(c.robot, c.params, &c.command, c.seconds)?, false))
                    }
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|_| Err("a run panicked".into())))
            .collect()
    });
    for (i, run) in runs.into_iter().enumerate() {
        let (v, reported_fall) = run?;
        let case = &cases[i % cases.len()];
        if i < cases.len() {
            line(&case.name, &v);
        } else {
            line(&format!("{}, IMU", case.name), &v);
            if reported_fall {
                println!("{:<28} the balance reported a fall", "");
            }
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    let robot = Robot::default_robot();
    let sections: Vec<String> = std::env::args().skip(1).collect();
    let wants = |s: &str| sections.is_empty() || sections.iter().any(|a| a == s);
    let p = PhysicsParams::default();
    let run = || -> Result<(), String> {
        if wants("directions") {
            println!(
                "## directions: walk gait, 0.2 m/s, COM compensation on, 30 s flat; IMU off, then on"
            );
            table(&directions(&robot, Gait::Walk, p))?;
        }
        if wants("trot") {
            println!("## directions: trot, 0.2 m/s, 30 s flat; IMU off, then on");
            table(&directions(&robot, Gait::Trot, p))?;
        }
        if wants("seed") {
            println!(
                "## directions under the seed's timing: walk gait, 0.2 m/s, 30 s flat; IMU off, then on"
            );
            let mut seed = robot.clone();
            seed.config.gait.timing = GaitTiming::Seed;
            table(&directions(&seed, Gait::Walk, p))?;
        }
        if wants("compensation") {
            println!("## COM compensation: walk gait forward 0.2 m/s, 10 s; IMU off, then on");
            let robots: Vec<(String, Robot)> = [0.75, 0.8]
                .into_iter()
                .flat_map(|stance| [false, true].map(move |comp| (stance, comp)))
                .map(|(stance, comp)| {
                    let on_off = if comp { "on" } else { "off" };
                    (
                        format!("stance {stance} compensation {on_off}"),
                        with_gait(&robot, stance, comp),
                    )
                })
                .collect();
            let forward = walk(Gait::Walk, [1.0, 0.0, 0.0], 0.2);
            let cases: Vec<Case<'_>> = robots
                .iter()
                .map(|(name, r)| Case::new(name.clone(), r, p, forward, 10.0))
                .collect();
            table(&cases)?;
        }
        if wants("gaits") {
            println!("## gaits forward, 6 s; IMU off, then on");
            let cases: Vec<Case<'_>> = Gait::NAMED
                .into_iter()
                .flat_map(|gait| [0.1, 0.3].map(move |speed| (gait, speed)))
                .map(|(gait, speed)| {
                    let command = walk(gait, [1.0, 0.0, 0.0], speed);
                    Case::new(format!("{gait:?} {speed} m/s"), &robot, p, command, 6.0)
                })
                .collect();
            table(&cases)?;
        }
        if wants("terrain") {
            println!(
                "## terrain: walk gait forward 0.2 m/s, 30 s, feature 0.2 m ahead; IMU off, then on"
            );
            let ten = 10f32.to_radians();
            let slope = |angle_rad: f32| Feature::Slope { angle_rad };
            let features = [
                ("slope +10°", slope(ten), 0.0),
                ("slope -10°", slope(-ten), 0.0),
                // Rising 45° to the left of the walk: up and across it at once (a slope that
                // rises straight across the walk is never walked onto from flat ground).
                ("slope 10° at 45°", slope(ten), std::f32::consts::FRAC_PI_4),
                ("step +15 mm", Feature::Step { height_m: 0.015 }, 0.0),
                ("step -15 mm", Feature::Step { height_m: -0.015 }, 0.0),
                (
                    "rough 10 mm",
                    Feature::Rough(quadwalk_physics::RoughPatch {
                        seed: 1,
                        height_m: 0.01,
                        cell_m: 0.05,
                        length_m: 2.0,
                        width_m: 1.0,
                    }),
                    0.0,
                ),
            ];
            let forward = walk(Gait::Walk, [1.0, 0.0, 0.0], 0.2);
            let cases: Vec<Case<'_>> = features
                .into_iter()
                .map(|(name, feature, direction_rad)| {
                    let params = PhysicsParams {
                        terrain: Terrain {
                            feature,
                            direction_rad,
                            start_m: TERRAIN_START_M,
                        },
                        ..p
                    };
                    Case::new(name, &robot, params, forward, 30.0)
                })
                .collect();
            table(&cases)?;
        }
        if wants("sweep") {
            println!("## sensitivity: walk gait forward 0.2 m/s, 20 s, open loop");
            let forward = walk(Gait::Walk, [1.0, 0.0, 0.0], 0.2);
            for (name, scale) in [
                ("the seed's masses (0.64 kg)", None),
                ("mass budget x1.4 (1.95 kg)", Some(1.4f32)),
            ] {
                let r = with_mass(&robot, scale)?;
                line(name, &judge(&r, p, &forward, 20.0)?);
            }
            type Knob = fn(&mut quadwalk_model::ServoModel, f32);
            let knobs: [(&str, &[f32], Knob); 4] = [
                ("reflected inertia", &[0.0, 0.5, 2.0], |m, k| {
                    m.armature_kg_m2 *= k
                }),
                ("full-duty error", &[0.5, 2.0], |m, k| {
                    m.full_duty_error_rad *= k
                }),
                ("stall torque", &[0.5, 1.0, 2.0], |m, k| {
                    m.stall_torque_nm *= k
                }),
                ("no-load speed", &[0.5, 2.0], |m, k| {
                    m.no_load_speed_rad_s *= k
                }),
            ];
            for (name, scales, knob) in knobs {
                for &scale in scales {
                    let mut r = robot.clone();
                    for m in r.servo_models.each_mut() {
                        knob(m, scale);
                    }
                    line(&format!("{name} x{scale}"), &judge(&r, p, &forward, 20.0)?);
                }
            }
            for mu in [0.4f32, 1.2] {
                let q = PhysicsParams {
                    ground_friction: mu,
                    ..p
                };
                line(
                    &format!("friction {mu}"),
                    &judge(&robot, q, &forward, 20.0)?,
                );
            }
        }
        Ok(())
    };
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("verdicts: {e}");
            ExitCode::from(2)
        }
    }
}
