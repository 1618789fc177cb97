//! Shared fixtures: a scripted run of the seed robot, and recording it.
// Not every test file uses every fixture; and in fixtures, as in tests, a failing unwrap is a
// failing test (clippy only sees that inside `#[test]` functions).
#![allow(dead_code, clippy::unwrap_used)]

use quadwalk_core::{Body, Command, Gait, Mode, RobotConfig, Steering, TickOutput};
use quadwalk_log::{Recorder, RecorderOptions, RobotInfo};
use std::path::Path;

/// A stand-in URDF (enough for the tests; quadwalk-model has the real one).
pub const URDF: &str = r#"<?xml version="1.0"?>
<robot name="quadwalk-test"><link name="base_link"/></robot>
"#;

/// A calibration file's text.
pub const CALIBRATION: &str = "[lf_coax]\nchannel = 0\noffset_deg = 1.5\n";

pub fn robot() -> RobotInfo<'static> {
    RobotInfo {
        name: "quadwalk-test",
        urdf: URDF,
        calibration: CALIBRATION,
        software_version: "quadwalk-log tests",
    }
}

/// The control period, nanoseconds (100 Hz).
pub const PERIOD_NS: u64 = 10_000_000;

/// One step of a run: the time, the command received at that tick (if any) and the tick.
pub struct Step {
    pub time_ns: u64,
    pub command: Option<Command>,
    pub out: TickOutput,
}

/// The command schedule at second `t`: walk, walk while turning, trot, stand.
pub fn command_at(t: f32) -> Command {
    let steering = |forward: f32, turn: f32| Steering {
        forward,
        turn,
        speed_mps: 0.2,
        ..Steering::STAND
    };
    match t {
        t if t < 1.5 => Command {
            steering: steering(1.0, 0.0),
            gait: Gait::Walk,
            mode: Mode::Walk,
        },
        t if t < 3.0 => Command {
            steering: steering(0.6, 0.5),
            gait: Gait::Walk,
            mode: Mode::Walk,
        },
        t if t < 4.5 => Command {
            steering: steering(0.8, -0.3),
            gait: Gait::Trot,
            mode: Mode::Walk,
        },
        _ => Command {
            steering: steering(0.0, 0.0),
            gait: Gait::Trot,
            mode: Mode::Stand,
        },
    }
}

/// `seconds` of the scripted run at 100 Hz; a command is "received" whenever it changes.
pub fn run(seconds: f32) -> Vec<Step> {
    let mut body = Body::new(RobotConfig::SEED).unwrap();
    let ticks = (seconds * 100.0).round() as u64;
    let mut last: Option<Command> = None;
    (1..=ticks)
        .map(|i| {
            let t = (i - 1) as f32 * 0.01;
            let command = command_at(t);
            let received = (last != Some(command)).then_some(command);
            last = Some(command);
            let out = body.tick(0.01, &command);
            Step {
                time_ns: i * PERIOD_NS,
                command: received,
                out,
            }
        })
        .collect()
}

/// Records `steps` into `path` and finishes the file.
pub fn record(path: &Path, steps: &[Step], options: RecorderOptions) {
    let mut rec =
        Recorder::create_with_options(path, &robot(), &RobotConfig::SEED, options).unwrap();
    for step in steps {
        if let Some(command) = &step.command {
            rec.record_command(step.time_ns, command).unwrap();
        }
        rec.record_tick(step.time_ns, &step.out).unwrap();
    }
    rec.finish().unwrap();
}

/// Writes a file with quadwalk's channels and metadata whose `/joint_commands` message is `bad`.
pub fn write_with_message(path: &Path, bad: &[u8]) {
    let mut w = mcap::Writer::new(std::fs::File::create(path).unwrap()).unwrap();
    w.write_metadata(&mcap::records::Metadata {
        name: "robot".into(),
        metadata: std::collections::BTreeMap::from([("name".into(), "x".into())]),
    })
    .unwrap();
    let mut ids = std::collections::BTreeMap::new();
    for spec in quadwalk_log::schemas::CHANNELS {
        let schema = w
            .add_schema(spec.schema_name, "jsonschema", spec.schema.as_bytes())
            .unwrap();
        let id = w
            .add_channel(
                schema,
                spec.topic,
                "json",
                &std::collections::BTreeMap::new(),
            )
            .unwrap();
        ids.insert(spec.topic, id);
    }
    let header = mcap::records::MessageHeader {
        channel_id: ids["/joint_commands"],
        sequence: 0,
        log_time: PERIOD_NS,
        publish_time: PERIOD_NS,
    };
    w.write_to_known_channel(&header, bad).unwrap();
    w.finish().unwrap();
}
