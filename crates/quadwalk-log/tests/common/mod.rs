//! Shared fixtures: a scripted run of the seed robot, and recording it.
// Not every test file uses every fixture; and in fixtures, as in tests, a failing unwrap is a
// failing test (clippy only sees that inside `#[test]` functions).
#![allow(dead_code, clippy::unwrap_used)]

use quadwalk_core::{Body, Command, Gait, Measurement, Mode, RobotConfig, Steering, TickOutput};
use quadwalk_log::{EventLevel, Recorder, RecorderOptions, RobotInfo};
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

/// One step of a run: the time, the command received at that tick (if any), the tick, and
/// the `/imu` message of the tick (if any).
pub struct Step {
    pub time_ns: u64,
    pub command: Option<Command>,
    pub out: TickOutput,
    pub imu: Option<ImuStep>,
}

/// What [`record`] records on `/imu` after a tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuStep {
    pub gyro_rad_s: Option<[f32; 3]>,
    pub accel_m_s2: Option<[f32; 3]>,
    pub status: &'static str,
    pub error: &'static str,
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
    scripted(seconds, |_, body, command| (body.tick(0.01, command), None))
}

/// `seconds` of the script at 100 Hz, each tick's output and `/imu` message from
/// `tick(t, body, command)`; a command is "received" whenever it changes.
fn scripted(
    seconds: f32,
    mut tick: impl FnMut(f32, &mut Body, &Command) -> (TickOutput, Option<ImuStep>),
) -> Vec<Step> {
    let mut body = Body::new(RobotConfig::SEED).unwrap();
    let ticks = (seconds * 100.0).round() as u64;
    let mut last: Option<Command> = None;
    (1..=ticks)
        .map(|i| {
            let t = (i - 1) as f32 * 0.01;
            let command = command_at(t);
            let received = (last != Some(command)).then_some(command);
            last = Some(command);
            let (out, imu) = tick(t, &mut body, &command);
            Step {
                time_ns: i * PERIOD_NS,
                command: received,
                out,
                imu,
            }
        })
        .collect()
}

/// The IMU's error while [`run_balanced`] has it lost.
pub const IMU_ERROR: &str = "IMU bus: timeout";

/// `seconds` of the scripted run at 100 Hz on a robot with an IMU, the body ticked on the
/// measured attitude (a robot on a slope, rolled 0.1 rad and pitched -0.05 rad, rocking) with
/// `/imu` messages as a robot's log has them: the IMU `absent` for the first 0.3 s (one
/// message), then a sample every tick but three missed ones at 2.0 s (no message) and, from
/// 2.03 s to 2.5 s, lost (one message; the body open loop).
pub fn run_balanced(seconds: f32) -> Vec<Step> {
    let mut last_status: Option<(&str, &str)> = None;
    scripted(seconds, |t, body, command| {
        let (status, error, sampled) = match t {
            t if t < 0.295 => ("absent", "", false),
            t if (1.995..2.025).contains(&t) => ("ok", "", false),
            t if (2.025..2.495).contains(&t) => ("lost", IMU_ERROR, false),
            _ => ("ok", "", true),
        };
        let rate = 0.2 * (6.0 * t).cos();
        let measurement = Measurement {
            roll_rad: 0.1 + 0.01 * (6.0 * t).sin(),
            pitch_rad: -0.05,
            roll_rate_rps: 0.06 * (6.0 * t).cos(),
            pitch_rate_rps: 0.0,
        };
        let measured = (status == "ok").then_some(&measurement);
        let out = body.tick_measured(0.01, command, measured);
        let imu = if sampled {
            Some(ImuStep {
                gyro_rad_s: Some([rate, 0.0, 0.01]),
                accel_m_s2: Some([-0.49, 0.98, 9.75]),
                status,
                error,
            })
        } else if last_status != Some((status, error)) {
            Some(ImuStep {
                gyro_rad_s: None,
                accel_m_s2: None,
                status,
                error,
            })
        } else {
            None
        };
        last_status = Some((status, error));
        (out, imu)
    })
}

/// The real robot's URDF, `crates/quadwalk-model/robot/quadwalk.urdf`.
pub fn real_urdf() -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../quadwalk-model/robot/quadwalk.urdf");
    match std::fs::read_to_string(&path) {
        Ok(text) => text,
        Err(e) => panic!("cannot read {}: {e}", path.display()),
    }
}

/// Records `steps` into `path` and finishes the file.
pub fn record(path: &Path, steps: &[Step], options: RecorderOptions) {
    record_robot(path, &robot(), steps, options);
}

/// Records `steps` of `robot` (its URDF and so on) into `path` and finishes the file.
pub fn record_robot(path: &Path, robot: &RobotInfo, steps: &[Step], options: RecorderOptions) {
    let mut rec = Recorder::create_with_options(path, robot, &RobotConfig::SEED, options).unwrap();
    for step in steps {
        if let Some(command) = &step.command {
            rec.record_command(step.time_ns, command).unwrap();
        }
        rec.record_tick(step.time_ns, &step.out).unwrap();
        if let Some(imu) = &step.imu {
            let record = quadwalk_log::ImuRecord {
                tick: step.out.tick,
                gyro_rad_s: imu.gyro_rad_s,
                accel_m_s2: imu.accel_m_s2,
                status: imu.status,
                error: imu.error,
            };
            rec.record_imu(step.time_ns, &record).unwrap();
        }
        if step.out.tick == EVENT_TICK {
            rec.record_event(step.time_ns, EventLevel::Warning, "test", EVENT)
                .unwrap();
        }
    }
    rec.finish().unwrap();
}

/// The event [`record`] records after this tick.
pub const EVENT_TICK: u64 = 42;
/// Its text.
pub const EVENT: &str = "the robot reset: watchdog";

/// Writes a file with quadwalk's channels of `log_version` (those of this version but `/imu`
/// before version 4) and metadata whose only message is `/joint_commands`' `message` (none if
/// empty).
pub fn write_log(path: &Path, log_version: u32, message: &[u8]) {
    let mut w = mcap::Writer::new(std::fs::File::create(path).unwrap()).unwrap();
    w.write_metadata(&mcap::records::Metadata {
        name: "robot".into(),
        metadata: std::collections::BTreeMap::from([
            ("name".into(), "x".into()),
            ("log_version".into(), log_version.to_string()),
        ]),
    })
    .unwrap();
    let mut ids = std::collections::BTreeMap::new();
    for spec in quadwalk_log::channels::CHANNELS {
        if log_version < 4 && spec == quadwalk_log::channels::IMU {
            continue;
        }
        let schema = w
            .add_schema(
                spec.schema_name,
                spec.schema_encoding(),
                &spec.schema_data(),
            )
            .unwrap();
        let id = w
            .add_channel(
                schema,
                spec.topic,
                spec.message_encoding(),
                &std::collections::BTreeMap::new(),
            )
            .unwrap();
        ids.insert(spec.topic, id);
    }
    if !message.is_empty() {
        let header = mcap::records::MessageHeader {
            channel_id: ids["/joint_commands"],
            sequence: 0,
            log_time: PERIOD_NS,
            publish_time: PERIOD_NS,
        };
        w.write_to_known_channel(&header, message).unwrap();
    }
    w.finish().unwrap();
}

/// Writes a log of this version whose `/joint_commands` message is `bad`.
pub fn write_with_message(path: &Path, bad: &[u8]) {
    write_log(path, quadwalk_log::LOG_VERSION, bad);
}
