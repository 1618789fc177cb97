//! A recorded run read back: values, counts, `/tf` and `/tf_static`, old logs, errors.
// The helpers below are test code too: a failing unwrap is a failing test.
#![allow(clippy::unwrap_used)]

mod common;

use common::{PERIOD_NS, Step, record, robot, run, write_with_message};
use foxglove::messages::FrameTransform;
use quadwalk_core::RobotConfig;
use quadwalk_core::leg::link_names;
use quadwalk_log::{
    FrameTransforms, LOG_VERSION, LogError, LogReader, Recorder, RecorderOptions,
    STATIC_TRANSFORMS, TRANSFORMS_PER_TICK, TickMessages, channels, proto, quantize,
};
use std::collections::BTreeMap;

const SECONDS: f32 = 6.0;

fn recorded() -> (tempfile::TempDir, std::path::PathBuf, Vec<Step>) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let steps = run(SECONDS);
    record(&path, &steps, RecorderOptions::default());
    (dir, path, steps)
}

#[test]
fn a_recorded_run_reads_back_exactly() {
    let (_dir, path, steps) = recorded();
    let log = LogReader::open(&path).unwrap();
    assert!(log.is_complete());

    let ticks: Vec<_> = log.ticks().collect::<Result<_, _>>().unwrap();
    assert_eq!(ticks.len(), steps.len());
    let mut expected = TickMessages::new(&RobotConfig::SEED.geometry);
    for (read, step) in ticks.iter().zip(&steps) {
        assert_eq!(read.time_ns, step.time_ns);
        expected.update(step.time_ns, &step.out);
        assert_eq!(read.joint_commands, expected.joint_commands);
        assert_eq!(read.body_state, expected.body_state);
        // Every value is the core's, bit for bit.
        for (joint, cmd) in read
            .joint_commands
            .joints
            .iter()
            .zip(step.out.joints.iter().flatten())
        {
            assert_eq!(joint.position.to_bits(), cmd.angle_rad.to_bits());
            assert_eq!(joint.servo_degrees.to_bits(), cmd.servo_deg.to_bits());
            assert_eq!(joint.pulse, u32::from(cmd.pulse_ticks));
            assert_eq!(joint.channel, u32::from(cmd.channel));
            assert_eq!(
                joint.clamp().as_str_name() != "CLAMP_NONE",
                cmd.clamp.is_clamped()
            );
        }
        // The body state to 2^-20 (0.95 µm).
        let margin = read.body_state.stability_margin;
        assert_eq!(margin, quantize(step.out.stability_margin_m));
        assert!((margin - step.out.stability_margin_m).abs() <= 0.5 / 1_048_576.0);
    }
    // The run walks, turns, trots and stands.
    let states: std::collections::BTreeSet<_> =
        ticks.iter().map(|t| t.body_state.state.clone()).collect();
    assert!(
        states.contains("walking") && states.contains("standing"),
        "{states:?}"
    );

    let commands: Vec<_> = log.commands().collect::<Result<_, _>>().unwrap();
    let sent: Vec<_> = steps
        .iter()
        .filter_map(|s| s.command.map(|c| (s.time_ns, c)))
        .collect();
    assert_eq!(commands.len(), sent.len());
    for (read, (time_ns, command)) in commands.iter().zip(&sent) {
        assert_eq!(read.time_ns, *time_ns);
        assert_eq!(read.message, proto::Command::from(command));
        assert_eq!(quadwalk_core::Command::from(&read.message), *command);
    }

    let events: Vec<_> = log.events().collect::<Result<_, _>>().unwrap();
    assert_eq!(events.len(), 1);
    let event = &events[0];
    assert_eq!(event.time_ns, common::EVENT_TICK * PERIOD_NS);
    assert_eq!(
        (event.message.message.as_str(), event.message.name.as_str()),
        (common::EVENT, "test")
    );
    assert_eq!(event.message.level(), quadwalk_log::EventLevel::Warning);
    assert_eq!(
        event.message.timestamp.unwrap().total_nanos(),
        event.time_ns
    );

    let meta = log.robot();
    assert_eq!(meta.as_info(), robot());
    assert_eq!(meta.log_version, LOG_VERSION);
}

#[test]
fn message_counts_per_channel() {
    let (_dir, path, steps) = recorded();
    let log = LogReader::open(&path).unwrap();
    let counts: BTreeMap<_, _> = log
        .channels()
        .iter()
        .map(|c| (c.topic.as_str(), (c.schema_name.as_str(), c.message_count)))
        .collect();
    let n = steps.len() as u64;
    let commands = steps.iter().filter(|s| s.command.is_some()).count() as u64;
    assert_eq!(
        counts,
        BTreeMap::from([
            ("/body_state", ("quadwalk.BodyState", n)),
            ("/command", ("quadwalk.Command", commands)),
            ("/events", ("foxglove.Log", 1)),
            // A run without an IMU: the channel is there, empty.
            ("/imu", ("quadwalk.ImuSample", 0)),
            ("/joint_commands", ("quadwalk.JointCommands", n)),
            ("/robot_description", ("std_msgs/msg/String", 1)),
            ("/tf", ("foxglove.FrameTransforms", n)),
            ("/tf_static", ("foxglove.FrameTransforms", 1)),
        ])
    );
    for c in log.channels() {
        let expected = if c.topic == "/robot_description" {
            "cdr"
        } else {
            "protobuf"
        };
        assert_eq!(c.message_encoding, expected, "{}", c.topic);
    }
}

fn frames(tf: &FrameTransforms) -> Vec<(String, String)> {
    tf.transforms
        .iter()
        .map(|t| (t.parent_frame_id.clone(), t.child_frame_id.clone()))
        .collect()
}

#[test]
fn tf_holds_the_moving_links_and_tf_static_the_feet() {
    let (_dir, path, steps) = recorded();
    let log = LogReader::open(&path).unwrap();

    let mut moving = vec![("world".to_string(), "base_link".to_string())];
    let mut fixed = Vec::new();
    for leg in quadwalk_core::LegId::ALL {
        let [coax, femur, tibia, foot] = link_names(leg);
        for (parent, child) in [("base_link", coax), (coax, femur), (femur, tibia)] {
            moving.push((parent.to_string(), child.to_string()));
        }
        fixed.push((tibia.to_string(), foot.to_string()));
    }
    assert_eq!(
        (moving.len(), fixed.len()),
        (TRANSFORMS_PER_TICK, STATIC_TRANSFORMS)
    );

    let mut n = 0;
    for (msg, step) in log.transforms().zip(&steps) {
        let msg = msg.unwrap();
        assert_eq!(frames(&msg.message), moving);
        for t in &msg.message.transforms {
            assert_eq!(t.timestamp.unwrap().total_nanos(), step.time_ns);
        }
        n += 1;
    }
    assert_eq!(n, steps.len());

    let statics: Vec<_> = log
        .messages::<FrameTransforms>(channels::TF_STATIC)
        .collect::<Result<_, _>>()
        .unwrap();
    assert_eq!(statics.len(), 1);
    assert_eq!(frames(&statics[0].message), fixed);
    assert_eq!(statics[0].time_ns, steps[0].time_ns);
}

type Pose = nalgebra::Isometry3<f64>;

fn pose(t: &FrameTransform) -> Pose {
    use nalgebra::{Quaternion, Translation3, UnitQuaternion};
    let (p, r) = (t.translation.unwrap(), t.rotation.unwrap());
    Pose::from_parts(
        Translation3::new(p.x, p.y, p.z),
        UnitQuaternion::from_quaternion(Quaternion::new(r.w, r.x, r.y, r.z)),
    )
}

#[test]
fn tf_chain_puts_every_foot_where_the_core_does() {
    let (_dir, path, steps) = recorded();
    let log = LogReader::open(&path).unwrap();
    let statics = log
        .messages::<FrameTransforms>(channels::TF_STATIC)
        .next()
        .unwrap()
        .unwrap()
        .message;
    for (msg, step) in log.transforms().zip(&steps).step_by(37) {
        let tf = msg.unwrap().message.transforms;
        let world_from_body = pose(&tf[0]);
        for leg in quadwalk_core::LegId::ALL {
            let i = 1 + 3 * leg.index();
            let chain = pose(&tf[i])
                * pose(&tf[i + 1])
                * pose(&tf[i + 2])
                * pose(&statics.transforms[leg.index()]);
            let foot = (world_from_body * chain).translation.vector.cast::<f32>();
            let expected = step
                .out
                .world_from_body
                .transform_point(&step.out.legs[leg.index()].foot.into());
            let d = foot - expected.coords;
            assert!(d.norm() < 1e-5, "{leg:?}: {foot} vs {expected}");
        }
    }
}

/// `tests/data/walk-v1.mcap`: 1.5 s of walking and trotting recorded by the viewer of log
/// version 1 (JSON), `--headless --script` of a short script; it must replay for good.
const V1_LOG: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/walk-v1.mcap");

#[test]
fn a_version_1_log_still_reads() {
    let log = LogReader::open(V1_LOG).unwrap();
    assert_eq!(log.robot().log_version, 1);
    assert_eq!(log.robot().name, "quadwalk");
    assert!(log.robot().urdf.contains("<robot"));
    let ticks: Vec<_> = log.ticks().collect::<Result<_, _>>().unwrap();
    assert_eq!(ticks.len(), 150);
    for (i, t) in ticks.iter().enumerate() {
        assert_eq!(t.joint_commands.tick, i as u64 + 1);
        assert_eq!(t.time_ns, (i as u64 + 1) * PERIOD_NS);
        assert_eq!(t.joint_commands.joints.len(), 12);
        assert_eq!(t.body_state.feet.len(), 4);
        assert!(t.body_state.pose.is_some());
    }
    assert_eq!(ticks[0].joint_commands.joints[0].name, "lf_coax");
    assert!(ticks.iter().any(|t| t.body_state.state == "walking"));
    let commands: Vec<_> = log.commands().collect::<Result<_, _>>().unwrap();
    let gaits: Vec<_> = commands.iter().map(|c| c.message.gait.as_str()).collect();
    assert_eq!(gaits, ["walk", "trot"]);
    let trot = commands[1].message.steering.unwrap();
    assert_eq!((trot.forward, trot.turn, trot.speed), (1.0, 0.5, 0.3));
    assert_eq!(commands[1].time_ns, 101 * PERIOD_NS);
    // Version 1 sent the feet in every /tf: 17 transforms.
    let tf = log.transforms().next().unwrap().unwrap().message;
    assert_eq!(tf.transforms.len(), 17);
    assert!(log.channel("/tf_static").is_none());
    assert_eq!(log.events().count(), 0);
}

/// A run on a robot with an IMU: `/body_state` holds the attitude estimate each tick ran on
/// (absent where it had none) and the levelling, `/imu` the samples and the status changes,
/// all as recorded.
#[test]
fn the_attitude_the_levelling_and_the_imu_read_back() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("balanced.mcap");
    let steps = common::run_balanced(3.0);
    record(&path, &steps, RecorderOptions::default());
    let log = LogReader::open(&path).unwrap();

    let ticks: Vec<_> = log.ticks().collect::<Result<_, _>>().unwrap();
    assert_eq!(ticks.len(), steps.len());
    let mut expected = TickMessages::new(&RobotConfig::SEED.geometry);
    let (mut measured, mut levelled) = (0, 0);
    for (read, step) in ticks.iter().zip(&steps) {
        expected.update(step.time_ns, &step.out);
        assert_eq!(read.body_state, expected.body_state);
        let body = &read.body_state;
        match (body.attitude, step.out.measurement) {
            (Some(a), Some(m)) => {
                assert_eq!(
                    (a.roll, a.pitch, a.roll_rate, a.pitch_rate),
                    (
                        quantize(m.roll_rad),
                        quantize(m.pitch_rad),
                        quantize(m.roll_rate_rps),
                        quantize(m.pitch_rate_rps)
                    )
                );
                assert!((a.roll - m.roll_rad).abs() <= 0.5 / 1_048_576.0);
                measured += 1;
            }
            (None, None) => {}
            other => panic!("tick {}: {other:?}", step.out.tick),
        }
        let levelling = body.levelling.unwrap();
        let correction = step.out.levelling_rad;
        assert_eq!(
            (levelling.x, levelling.y),
            (quantize(correction.x), quantize(correction.y))
        );
        if levelling.x != 0.0 {
            levelled += 1;
        }
    }
    // Ticks with and without a measurement, and the body levelling itself.
    assert!(measured > 100 && measured < steps.len(), "{measured}");
    assert!(levelled > 100, "{levelled}");

    let imu: Vec<_> = log.imu().collect::<Result<_, _>>().unwrap();
    let written: Vec<_> = steps
        .iter()
        .filter_map(|s| s.imu.map(|imu| (s.time_ns, s.out.tick, imu)))
        .collect();
    assert_eq!(imu.len(), written.len());
    assert_eq!(
        log.channel(channels::IMU.topic).unwrap().message_count,
        written.len() as u64
    );
    let v = |v: Option<proto::Vector3f>| v.map(|v| [v.x, v.y, v.z]);
    for (read, (time_ns, tick, step)) in imu.iter().zip(&written) {
        let m = &read.message;
        assert_eq!((read.time_ns, m.tick), (*time_ns, *tick));
        // Exact, not rounded.
        assert_eq!(v(m.angular_velocity), step.gyro_rad_s);
        assert_eq!(v(m.linear_acceleration), step.accel_m_s2);
        assert_eq!(
            (m.status.as_str(), m.error.as_str()),
            (step.status, step.error)
        );
    }
    // The status changes: absent once at the start, lost once, ok with every sample.
    let statuses: Vec<_> = imu
        .iter()
        .filter(|m| m.message.angular_velocity.is_none())
        .map(|m| {
            (
                m.message.tick,
                m.message.status.as_str(),
                m.message.error.as_str(),
            )
        })
        .collect();
    assert_eq!(
        statuses,
        [(1, "absent", ""), (204, "lost", common::IMU_ERROR)]
    );
    assert!(
        imu.iter()
            .filter(|m| m.message.angular_velocity.is_some())
            .all(|m| m.message.status == "ok" && m.message.error.is_empty())
    );
}

/// `tests/data/walk-v3.mcap`: 2 s of walking recorded by the recorder of log version 3 (the
/// seed robot's URDF and calibration, the fixtures' run and event). It must read for good:
/// no `/imu` channel, no attitude nor levelling in its body states.
const V3_LOG: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/walk-v3.mcap");

#[test]
fn a_version_3_log_still_reads() {
    let log = LogReader::open(V3_LOG).unwrap();
    assert_eq!(log.robot().log_version, 3);
    assert_eq!(log.robot().name, "quadwalk");
    assert!(log.robot().urdf.contains("<robot"));
    assert!(log.channel(channels::IMU.topic).is_none());
    assert_eq!(log.imu().count(), 0);
    let ticks: Vec<_> = log.ticks().collect::<Result<_, _>>().unwrap();
    assert_eq!(ticks.len(), 200);
    for (i, t) in ticks.iter().enumerate() {
        assert_eq!(t.joint_commands.tick, i as u64 + 1);
        assert_eq!(t.time_ns, (i as u64 + 1) * PERIOD_NS);
        assert_eq!(t.joint_commands.joints.len(), 12);
        assert_eq!(t.body_state.feet.len(), 4);
        assert!(t.body_state.pose.is_some() && t.body_state.compensation.is_some());
        assert_eq!(
            (t.body_state.attitude, t.body_state.levelling),
            (None, None)
        );
    }
    assert!(ticks.iter().any(|t| t.body_state.state == "walking"));
    let commands: Vec<_> = log.commands().collect::<Result<_, _>>().unwrap();
    assert_eq!(commands.len(), 2);
    assert_eq!(commands[1].time_ns, 151 * PERIOD_NS);
    assert_eq!(commands[1].message.steering.unwrap().turn, 0.5);
    let events: Vec<_> = log.events().collect::<Result<_, _>>().unwrap();
    assert_eq!(events.len(), 1);
    assert_eq!(events[0].message.message, common::EVENT);
    assert_eq!(log.transforms().count(), 200);
    assert_eq!(
        log.messages::<FrameTransforms>(channels::TF_STATIC)
            .next()
            .unwrap()
            .unwrap()
            .message
            .transforms
            .len(),
        STATIC_TRANSFORMS
    );
}

#[test]
fn a_log_of_a_later_version_names_its_version() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("future.mcap");
    common::write_log(&path, LOG_VERSION + 1, &[]);
    let err = LogReader::open(&path).unwrap_err();
    assert!(matches!(err, LogError::NotQuadwalk { .. }), "{err}");
    let text = err.to_string();
    assert!(
        text.contains(&format!("version {}", LOG_VERSION + 1))
            && text.contains(&format!("versions 1 to {LOG_VERSION}")),
        "{text}"
    );
}

#[test]
fn a_log_without_its_end_is_truncated_and_recoverable() {
    let (_dir, path, steps) = recorded();
    let bytes = std::fs::read(&path).unwrap();
    let cut = path.with_extension("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();

    let err = LogReader::open(&cut).unwrap_err();
    assert!(matches!(err, LogError::Truncated { .. }), "{err}");
    assert!(err.to_string().contains("recover"), "{err}");

    let log = LogReader::recover(&cut).unwrap();
    assert!(!log.is_complete());
    let ticks: Vec<_> = log.ticks().collect::<Result<_, _>>().unwrap();
    assert!(!ticks.is_empty() && ticks.len() < steps.len());
    for (i, tick) in ticks.iter().enumerate() {
        assert_eq!(tick.joint_commands.tick, i as u64 + 1);
    }
    assert_eq!(
        log.channel("/tf").unwrap().message_count,
        ticks.len() as u64
    );
    assert_eq!(log.robot().urdf, common::URDF);

    // A finished log recovers whole.
    let whole = LogReader::recover(&path).unwrap();
    assert!(whole.is_complete());
    assert_eq!(whole.ticks().count(), steps.len());
}

#[test]
fn foreign_files_are_not_quadwalk_logs() {
    let dir = tempfile::tempdir().unwrap();
    let text = dir.path().join("notes.mcap");
    std::fs::write(&text, "just text").unwrap();
    let err = LogReader::open(&text).unwrap_err();
    assert!(matches!(err, LogError::NotQuadwalk { .. }), "{err}");

    // A valid MCAP file with other channels.
    let other = dir.path().join("other.mcap");
    {
        let mut w = mcap::Writer::new(std::fs::File::create(&other).unwrap()).unwrap();
        let ch = w
            .add_channel(0, "/chatter", "json", &BTreeMap::new())
            .unwrap();
        let header = mcap::records::MessageHeader {
            channel_id: ch,
            sequence: 0,
            log_time: 1,
            publish_time: 1,
        };
        w.write_to_known_channel(&header, b"{}").unwrap();
        w.finish().unwrap();
    }
    let err = LogReader::open(&other).unwrap_err();
    assert!(matches!(err, LogError::NotQuadwalk { .. }), "{err}");
    assert!(
        err.to_string().starts_with(&other.display().to_string()),
        "{err}"
    );

    let missing = dir.path().join("missing.mcap");
    let err = LogReader::open(&missing).unwrap_err();
    assert!(matches!(err, LogError::Io { .. }), "{err}");
    assert!(err.to_string().contains("missing.mcap"), "{err}");
}

#[test]
fn a_message_off_its_schema_is_a_schema_error() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.mcap");
    // Field 2 (the joints) as a varint, where the schema has a message.
    write_with_message(&path, &[0x08, 0x01, 0x10, 0x05]);
    let log = LogReader::open(&path).unwrap();
    let err = log.ticks().next().unwrap().unwrap_err();
    assert!(matches!(err, LogError::Schema { .. }), "{err}");
    let text = err.to_string();
    assert!(
        text.contains("/joint_commands") && text.contains("wire type"),
        "{text}"
    );
    assert!(!text.contains('\n'), "{text}");
}

#[test]
fn finish_is_idempotent_and_drop_finishes() {
    let dir = tempfile::tempdir().unwrap();
    let steps = run(0.5);

    let path = dir.path().join("finished.mcap");
    let mut rec = Recorder::create(&path, &robot(), &RobotConfig::SEED).unwrap();
    rec.record_tick(steps[0].time_ns, &steps[0].out).unwrap();
    rec.finish().unwrap();
    rec.finish().unwrap();
    assert!(rec.is_finished());
    let err = rec
        .record_tick(steps[1].time_ns, &steps[1].out)
        .unwrap_err();
    assert!(matches!(err, LogError::Finished { .. }), "{err}");
    drop(rec);
    assert_eq!(LogReader::open(&path).unwrap().ticks().count(), 1);

    let dropped = dir.path().join("dropped.mcap");
    {
        let mut rec = Recorder::create(&dropped, &robot(), &RobotConfig::SEED).unwrap();
        for step in &steps {
            rec.record_tick(step.time_ns, &step.out).unwrap();
        }
    }
    let log = LogReader::open(&dropped).unwrap();
    assert!(log.is_complete());
    assert_eq!(log.ticks().count(), steps.len());

    // Nothing recorded: the robot is still described.
    let empty = dir.path().join("empty.mcap");
    Recorder::create(&empty, &robot(), &RobotConfig::SEED)
        .unwrap()
        .finish()
        .unwrap();
    let log = LogReader::open(&empty).unwrap();
    assert_eq!(log.robot().urdf, common::URDF);
    assert_eq!(log.ticks().count(), 0);
}

#[test]
fn chunks_close_every_second_of_recorded_time() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("flush.mcap");
    let steps = run(3.5);
    let mut rec = Recorder::create(&path, &robot(), &RobotConfig::SEED).unwrap();
    for step in &steps {
        rec.record_tick(step.time_ns, &step.out).unwrap();
    }
    // Ticks 1..=100 span the first second; tick 101 closes their chunk, and so on. The writer
    // thread reports each closed chunk once it is written.
    let start = std::time::Instant::now();
    while rec.last_flushed_tick() != Some(300) {
        assert!(
            start.elapsed().as_secs() < 20,
            "{:?}",
            rec.last_flushed_tick()
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    // The file on disk now holds exactly the flushed ticks.
    let copy = dir.path().join("copy.mcap");
    std::fs::copy(&path, &copy).unwrap();
    assert_eq!(LogReader::recover(&copy).unwrap().ticks().count(), 300);
    rec.finish().unwrap();
    assert_eq!(rec.last_flushed_tick(), Some(350));

    // Every chunk holds one second of ticks: 1–100, 101–200, 201–300, 301–350.
    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let mut spans: Vec<_> = summary
        .chunk_indexes
        .iter()
        .map(|c| {
            (
                c.message_start_time / PERIOD_NS,
                c.message_end_time / PERIOD_NS,
            )
        })
        .collect();
    spans.sort();
    assert_eq!(spans, [(1, 100), (101, 200), (201, 300), (301, 350)]);
}

/// The physics channels exist only when asked for; what is recorded on them reads back.
#[test]
fn physics_messages_need_the_physics_channels_and_read_back() {
    use quadwalk_log::proto::{PhysicsState, Verdict};
    let dir = tempfile::tempdir().unwrap();
    let plain = dir.path().join("plain.mcap");
    let mut rec = Recorder::create(&plain, &robot(), &RobotConfig::SEED).unwrap();
    let state = PhysicsState {
        tick: 1,
        support_margin: 0.05,
        ..PhysicsState::default()
    };
    assert!(matches!(
        rec.record_physics(10, &state),
        Err(LogError::NoPhysics { .. })
    ));
    rec.finish().unwrap();
    assert!(
        LogReader::open(&plain)
            .unwrap()
            .channel(quadwalk_log::channels::PHYSICS_STATE.topic)
            .is_none()
    );

    let path = dir.path().join("physics.mcap");
    let options = RecorderOptions {
        physics: true,
        ..RecorderOptions::default()
    };
    let mut rec =
        Recorder::create_with_options(&path, &robot(), &RobotConfig::SEED, options).unwrap();
    rec.record_physics(10, &state).unwrap();
    let verdict = Verdict {
        fallen: true,
        fall_reason: "tipped".into(),
        ..Verdict::default()
    };
    rec.record_verdict(20, &verdict).unwrap();
    rec.finish().unwrap();
    let log = LogReader::open(&path).unwrap();
    let states: Vec<_> = log
        .messages::<PhysicsState>(quadwalk_log::channels::PHYSICS_STATE)
        .map(Result::unwrap)
        .collect();
    assert_eq!(states.len(), 1);
    assert_eq!((states[0].time_ns, &states[0].message), (10, &state));
    let verdicts: Vec<_> = log
        .messages::<Verdict>(quadwalk_log::channels::PHYSICS_VERDICT)
        .map(Result::unwrap)
        .collect();
    assert_eq!(verdicts[0].message, verdict);
}
