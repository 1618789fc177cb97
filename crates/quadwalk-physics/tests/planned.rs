//! The planner's walk ([`GaitTiming::Servo`]) on the physics, judged: what the crate README's
//! "The planned walk" section claims, asserted with its bounds. The runs are those of
//! `cargo run --release -p quadwalk-physics --example verdicts planned` (10 s here, 30 s there).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use quadwalk_core::{Gait, GaitTiming};
use quadwalk_model::Robot;
use quadwalk_physics::{DIRECTIONS, PhysicsParams, Trial, Verdict, walking as walk};

/// Every steering direction of the walk gait, 10 s on flat ground, COM compensation on: upright,
/// the true displacement within 15 % of the odometry's and within 10° of its direction, the
/// heading change within 15 % of the odometry's (within 10° of it where it turns less than
/// 0.1 rad), and the
/// stance feet on the ground in at least 85 % of their samples.
#[test]
fn the_planned_walk_goes_where_it_is_steered() {
    let mut robot = Robot::default_robot();
    robot.config.gait.timing = GaitTiming::Servo;
    let verdicts: Vec<(&str, Verdict)> = std::thread::scope(|s| {
        let runs: Vec<_> = DIRECTIONS
            .iter()
            .map(|(name, d)| {
                let robot = &robot;
                s.spawn(move || {
                    let command = walk(Gait::Walk, *d, 0.2);
                    let v = Trial::judge(robot, PhysicsParams::default(), &command, 10.0);
                    (*name, v.unwrap())
                })
            })
            .collect();
        runs.into_iter().map(|r| r.join().unwrap()).collect()
    });
    for (name, v) in &verdicts {
        eprintln!("{name:<10} {v}");
        assert!(v.upright(), "{name}: {v}");
        if v.odometry_distance_m() > 0.05 {
            let ratio = v.distance_ratio().unwrap();
            assert!((ratio - 1.0).abs() <= 0.15, "{name}: {v}");
            assert!(
                v.veer_rad().unwrap().abs() <= 10f32.to_radians(),
                "{name}: {v}"
            );
        }
        // Where the odometry turns by 0.1 rad or more (the verdict's own threshold for a ratio).
        match v.heading_ratio() {
            Some(ratio) => assert!((ratio - 1.0).abs() <= 0.15, "{name}: {v}"),
            None => assert!(
                (v.heading_rad - v.odometry_heading_rad).abs() <= 10f32.to_radians(),
                "{name}: {v}"
            ),
        }
        assert!(v.contact.unwrap().stance_on >= 0.85, "{name}: {v}");
    }
}
