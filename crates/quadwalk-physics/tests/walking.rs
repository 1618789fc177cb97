//! The core's walk on the physics, judged: what the crate README's "Verdicts" section claims,
//! asserted. The runs are those of `cargo run --release -p quadwalk-physics --example verdicts`
//! (same robot, parameters, commands and durations), which prints the whole table.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use quadwalk_core::{Command, Gait};
use quadwalk_model::Robot;
use quadwalk_physics::{
    DIRECTIONS, Feature, PhysicsParams, Terrain, Trial, Verdict, walking as walk,
};

fn judge(robot: &Robot, params: PhysicsParams, command: &Command, seconds: f64) -> Verdict {
    Trial::judge(robot, params, command, seconds).unwrap()
}

fn forward() -> Command {
    walk(Gait::Walk, [1.0, 0.0, 0.0], 0.2)
}

/// Every steering direction of the walk gait, 30 s on flat ground with COM compensation, the
/// motion planned for the servos, without the IMU and with it: upright, the true displacement
/// within 15 % of the odometry's and within 10° of its direction, the heading change within
/// 15 % of the odometry's (within 10° of it where it turns less than 0.1 rad), the stance feet
/// on the ground in at least 90 % of their samples and the worst tilt under 5°; with the IMU
/// the balance reports no fall (the README's table).
#[test]
fn every_direction_goes_where_it_is_steered_with_and_without_the_imu() {
    let robot = Robot::default_robot();
    let runs: Vec<(&str, bool, Verdict, bool)> = std::thread::scope(|s| {
        let runs: Vec<_> = [false, true]
            .into_iter()
            .flat_map(|imu| DIRECTIONS.iter().map(move |d| (imu, d)))
            .map(|(imu, (name, d))| {
                let robot = &robot;
                s.spawn(move || {
                    let command = walk(Gait::Walk, *d, 0.2);
                    let params = PhysicsParams::default();
                    let (v, reported_fall) = if imu {
                        Trial::judge_with_imu(robot, params, &command, 30.0).unwrap()
                    } else {
                        (judge(robot, params, &command, 30.0), false)
                    };
                    (*name, imu, v, reported_fall)
                })
            })
            .collect();
        runs.into_iter().map(|r| r.join().unwrap()).collect()
    });
    for (name, imu, v, reported_fall) in &runs {
        let name = format!("{name}, IMU {imu}");
        eprintln!("{name:<18} {v}");
        assert!(v.upright(), "{name}: {v}");
        assert!(!reported_fall, "{name}: a false fall; {v}");
        if v.odometry_distance_m() > 0.05 {
            let ratio = v.distance_ratio().unwrap();
            assert!((ratio - 1.0).abs() <= 0.15, "{name}: {v}");
            assert!(
                v.veer_rad().unwrap().abs() <= 10f32.to_radians(),
                "{name}: {v}"
            );
        }
        // Where the odometry turns by 0.1 rad or more (the verdict's threshold for a ratio).
        match v.heading_ratio() {
            Some(ratio) => assert!((ratio - 1.0).abs() <= 0.15, "{name}: {v}"),
            None => assert!(
                (v.heading_rad - v.odometry_heading_rad).abs() <= 10f32.to_radians(),
                "{name}: {v}"
            ),
        }
        assert!(v.contact.unwrap().stance_on >= 0.9, "{name}: {v}");
        // The first cycle too: its feet stand where the robot stood (the README).
        assert!(v.worst_tilt_rad < 5f32.to_radians(), "{name}: {v}");
    }
}

/// The COM compensation at stance 0.75 and 0.8 (10 s forward): with it the walk goes where the
/// odometry says (within 15 %), rocks less on average (mean tilt under 0.7 of that without) and
/// its worst tilt is at most half of the worst without; without it the walk covers under 60 %
/// of the odometry.
#[test]
fn com_compensation_keeps_the_walk_on_its_odometry() {
    let robot = Robot::default_robot();
    for stance in [0.75, 0.8] {
        let with = |on: bool| {
            let mut r = robot.clone();
            r.config.gait.stance_fraction = stance;
            r.config.gait.com_compensation = on;
            judge(&r, PhysicsParams::default(), &forward(), 10.0)
        };
        let (off, on) = (with(false), with(true));
        eprintln!("stance {stance}: off {off}\nstance {stance}: on  {on}");
        assert!(off.upright() && on.upright());
        assert!((on.distance_ratio().unwrap() - 1.0).abs() <= 0.15, "{on}");
        assert!(off.distance_ratio().unwrap() < 0.6, "{off}");
        assert!(on.mean_tilt_rad < 0.7 * off.mean_tilt_rad, "{on} vs {off}");
        assert!(
            on.worst_tilt_rad <= 0.5 * off.worst_tilt_rad,
            "{on} vs {off}"
        );
    }
}

/// Every gait at 0.1 and 0.3 m/s forward, 6 s: none falls.
#[test]
fn every_gait_stays_up_at_two_speeds() {
    let robot = Robot::default_robot();
    std::thread::scope(|s| {
        for gait in Gait::NAMED {
            let robot = &robot;
            s.spawn(move || {
                for speed in [0.1, 0.3] {
                    let command = walk(gait, [1.0, 0.0, 0.0], speed);
                    let v = judge(robot, PhysicsParams::default(), &command, 6.0);
                    eprintln!("{gait:?} {speed} m/s: {v}");
                    assert!(v.upright(), "{gait:?} {speed} m/s: {v}");
                }
            });
        }
    });
}

fn on(feature: Feature) -> PhysicsParams {
    PhysicsParams {
        terrain: Terrain {
            feature,
            direction_rad: 0.0,
            start_m: 0.2,
        },
        ..PhysicsParams::default()
    }
}

/// A 10° slope and a 15 mm step 0.2 m ahead, walked up and down for 30 s, without the IMU and
/// with it: the robot stays up on all four, tilted by the slope without the IMU; it climbs the
/// slope at 70 % of the odometry or more, goes down it within 30 %, and crosses both steps at
/// 80 % of the odometry or more; with the IMU the balance reports no fall.
#[test]
fn slopes_of_10_degrees_and_steps_of_15_mm_are_walked_with_and_without_the_imu() {
    let robot = Robot::default_robot();
    let slope = 10f32.to_radians();
    let cases = [
        Feature::Slope { angle_rad: slope },
        Feature::Slope { angle_rad: -slope },
        Feature::Step { height_m: 0.015 },
        Feature::Step { height_m: -0.015 },
    ];
    let runs: Vec<(Verdict, Option<bool>)> = std::thread::scope(|s| {
        let runs: Vec<_> = [false, true]
            .into_iter()
            .flat_map(|imu| cases.iter().map(move |f| (imu, *f)))
            .map(|(imu, f)| {
                let robot = &robot;
                s.spawn(move || {
                    if imu {
                        let (v, fell) =
                            Trial::judge_with_imu(robot, on(f), &forward(), 30.0).unwrap();
                        (v, Some(fell))
                    } else {
                        (judge(robot, on(f), &forward(), 30.0), None)
                    }
                })
            })
            .collect();
        runs.into_iter().map(|r| r.join().unwrap()).collect()
    });
    for (i, (v, reported_fall)) in runs.iter().enumerate() {
        let f = &cases[i % cases.len()];
        eprintln!("{f:?}, IMU {}: {v}", reported_fall.is_some());
        assert!(v.upright(), "{f:?}: {v}");
        assert_ne!(*reported_fall, Some(true), "{f:?}: a false fall; {v}");
        let ratio = v.distance_ratio().unwrap();
        match i % cases.len() {
            0 => assert!(ratio >= 0.7, "{f:?}: {v}"),
            1 => assert!((ratio - 1.0).abs() <= 0.3, "{f:?}: {v}"),
            _ => assert!(ratio >= 0.8, "{f:?}: {v}"),
        }
        if reported_fall.is_none() && i < 2 {
            // Open loop the body leans with the slope (after the first 5–6 s on the flat).
            assert!(v.mean_tilt_rad > 0.4 * slope, "{v}");
        }
    }
}
