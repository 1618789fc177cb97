//! The core's walk on the physics, judged: what the crate README's "Verdicts" section claims,
//! asserted. The runs are those of `cargo run --release -p quadwalk-physics --example verdicts`
//! (same robot, parameters, commands and durations), which prints the whole table.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use quadwalk_core::{Command, Gait};
use quadwalk_model::Robot;
use quadwalk_physics::{
    DIRECTIONS, FallReason, Feature, PhysicsParams, Terrain, Trial, Verdict, walking as walk,
};

fn judge(robot: &Robot, params: PhysicsParams, command: &Command, seconds: f64) -> Verdict {
    Trial::judge(robot, params, command, seconds).unwrap()
}

fn forward() -> Command {
    walk(Gait::Walk, [1.0, 0.0, 0.0], 0.2)
}

/// Every steering direction, 30 s on flat ground with COM compensation: the robot never falls.
/// Where it goes is not where the core believes (the README's table and its causes): it is
/// asserted coarsely, as the README states it.
#[test]
fn every_direction_walks_30_s_without_falling() {
    let robot = Robot::default_robot();
    let verdicts: Vec<(&str, Verdict)> = std::thread::scope(|s| {
        let runs: Vec<_> = DIRECTIONS
            .iter()
            .map(|(name, d)| {
                let robot = &robot;
                s.spawn(move || {
                    let v = judge(
                        robot,
                        PhysicsParams::default(),
                        &walk(Gait::Walk, *d, 0.2),
                        30.0,
                    );
                    (*name, v)
                })
            })
            .collect();
        runs.into_iter().map(|r| r.join().unwrap()).collect()
    });
    for (name, v) in &verdicts {
        eprintln!("{name:<10} {v}");
        assert!(v.upright(), "{name}: {v}");
        assert!((v.duration_s - 30.0).abs() < 0.02, "{name}: {v}");
    }
    let by = |n: &str| verdicts.iter().find(|(name, _)| *name == n).unwrap().1;
    // Forward and back get somewhere along the odometry; sideways the robot gets nowhere.
    assert!(
        by("forward").distance_ratio().unwrap() > 0.5,
        "{}",
        by("forward")
    );
    assert!(by("back").distance_ratio().unwrap() > 0.5, "{}", by("back"));
    for side in ["left", "right"] {
        assert!(
            by(side).distance_ratio().unwrap().abs() < 0.25,
            "{}",
            by(side)
        );
    }
    // Turning, it turns at least half as much as the core believes.
    for turn in ["turning", "in place"] {
        assert!(by(turn).heading_ratio().unwrap() > 0.5, "{}", by(turn));
    }
}

/// The seed's unfinished COM compensation, at stance 0.75 and 0.8: nobody falls, and the worst
/// tilt with compensation is *not* half of that without: it is larger (the compensation's shift
/// kicks the body, see the README).
#[test]
fn com_compensation_does_not_halve_the_tilt_it_raises_it() {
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
        assert!(
            on.worst_tilt_rad > 2.0 * off.worst_tilt_rad,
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
            start_m: 0.3,
        },
        ..PhysicsParams::default()
    }
}

/// A 10° slope 0.3 m ahead, walked up and down for 15 s: the robot stays up on both, tilted by
/// the slope. A 15 mm step up tips it over once its hind legs have climbed; a step down it takes.
#[test]
fn slopes_of_10_degrees_are_walked_a_15_mm_step_up_is_not() {
    let robot = Robot::default_robot();
    let slope = 10f32.to_radians();
    let cases = [
        Feature::Slope { angle_rad: slope },
        Feature::Slope { angle_rad: -slope },
        Feature::Step { height_m: 0.015 },
        Feature::Step { height_m: -0.015 },
    ];
    let verdicts: Vec<Verdict> = std::thread::scope(|s| {
        let runs: Vec<_> = cases
            .iter()
            .map(|f| {
                let robot = &robot;
                s.spawn(move || judge(robot, on(*f), &forward(), 15.0))
            })
            .collect();
        runs.into_iter().map(|r| r.join().unwrap()).collect()
    });
    for (f, v) in cases.iter().zip(&verdicts) {
        eprintln!("{f:?}: {v}");
    }
    let [up, down, step_up, step_down] = [verdicts[0], verdicts[1], verdicts[2], verdicts[3]];
    for v in [up, down] {
        assert!(v.upright(), "{v}");
        // On the slope the body leans with it.
        assert!(v.mean_tilt_rad > 0.5 * slope, "{v}");
        assert!(v.distance_m() > 1.0, "{v}");
    }
    assert!(
        matches!(step_up.fell, Some((_, FallReason::Tipped))),
        "{step_up}"
    );
    assert!(step_down.upright(), "{step_down}");
}
