//! A recorded run read back: values, counts, `/tf` against Foxglove's schema, errors.
// The helpers below are test code too: a failing unwrap is a failing test.
#![allow(clippy::unwrap_used)]

mod common;

use common::{PERIOD_NS, Step, record, robot, run, write_with_message};
use quadwalk_core::RobotConfig;
use quadwalk_core::leg::link_names;
use quadwalk_log::schemas;
use quadwalk_log::{
    BodyStateMsg, CommandMsg, JointCommandsMsg, LogError, LogReader, Recorder, RecorderOptions,
    TRANSFORMS_PER_TICK,
};
use serde_json::Value;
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
    for (read, step) in ticks.iter().zip(&steps) {
        assert_eq!(read.time_ns, step.time_ns);
        // Every f32 survives JSON exactly (shortest round-trip formatting).
        assert_eq!(read.joint_commands, JointCommandsMsg::from_tick(&step.out));
        assert_eq!(read.body_state, BodyStateMsg::from_tick(&step.out));
        for (joint, cmd) in read
            .joint_commands
            .joints
            .iter()
            .zip(step.out.joints.iter().flatten())
        {
            assert_eq!(joint.position.to_bits(), cmd.angle_rad.to_bits());
            assert_eq!(joint.pulse, cmd.pulse_ticks);
        }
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
        .filter_map(|s| s.command.map(|c| (s.time_ns, CommandMsg::from(&c))))
        .collect();
    assert_eq!(commands.len(), sent.len());
    for (read, (time_ns, msg)) in commands.iter().zip(&sent) {
        assert_eq!(read.time_ns, *time_ns);
        assert_eq!(&read.message, msg);
    }

    let meta = log.robot();
    assert_eq!(meta.as_info(), robot());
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
            ("/joint_commands", ("quadwalk.JointCommands", n)),
            ("/robot_description", ("std_msgs/String", 1)),
            ("/tf", ("foxglove.FrameTransforms", n)),
        ])
    );
    assert!(log.channels().iter().all(|c| c.message_encoding == "json"));
}

/// Checks that `value` has exactly the properties `schema` defines, recursively.
fn check_fields(schema: &Value, value: &Value, at: &str) {
    match schema["type"].as_str() {
        Some("object") => {
            let props = schema["properties"].as_object().unwrap();
            let obj = value
                .as_object()
                .unwrap_or_else(|| panic!("{at}: not an object"));
            let want: Vec<_> = props.keys().collect();
            let have: Vec<_> = obj.keys().collect();
            let (mut want_sorted, mut have_sorted) = (want.clone(), have.clone());
            want_sorted.sort();
            have_sorted.sort();
            assert_eq!(have_sorted, want_sorted, "{at}");
            for (key, sub) in props {
                check_fields(sub, &obj[key], &format!("{at}.{key}"));
            }
        }
        Some("array") => {
            for (i, item) in value.as_array().unwrap().iter().enumerate() {
                check_fields(&schema["items"], item, &format!("{at}[{i}]"));
            }
        }
        Some("number") => assert!(value.is_f64() || value.is_i64() || value.is_u64(), "{at}"),
        Some("integer") => assert!(value.is_u64(), "{at}: {value}"),
        Some("string") => assert!(value.is_string(), "{at}"),
        other => panic!("{at}: unexpected schema type {other:?}"),
    }
}

#[test]
fn tf_carries_exactly_foxglove_frame_transforms() {
    let (_dir, path, steps) = recorded();
    let log = LogReader::open(&path).unwrap();
    let schema: Value = serde_json::from_str(schemas::TF.schema).unwrap();
    assert_eq!(schema["title"], "foxglove.FrameTransforms");

    let mut expected_frames = vec![("world".to_string(), "base_link".to_string())];
    for leg in quadwalk_core::LegId::ALL {
        let mut parent = "base_link";
        for child in link_names(leg) {
            expected_frames.push((parent.to_string(), child.to_string()));
            parent = child;
        }
    }

    let mut n = 0;
    for (msg, step) in log.messages::<Value>(schemas::TF).zip(&steps) {
        let msg = msg.unwrap();
        check_fields(&schema, &msg.message, "tf");
        let transforms = msg.message["transforms"].as_array().unwrap();
        assert_eq!(transforms.len(), TRANSFORMS_PER_TICK);
        let frames: Vec<_> = transforms
            .iter()
            .map(|t| {
                (
                    t["parent_frame_id"].as_str().unwrap().to_string(),
                    t["child_frame_id"].as_str().unwrap().to_string(),
                )
            })
            .collect();
        assert_eq!(frames, expected_frames);
        let stamp = &transforms[0]["timestamp"];
        assert_eq!(
            stamp["sec"].as_u64().unwrap() * 1_000_000_000 + stamp["nsec"].as_u64().unwrap(),
            step.time_ns
        );
        n += 1;
    }
    assert_eq!(n, steps.len());
}

#[test]
fn tf_chain_puts_every_foot_where_the_core_does() {
    let (_dir, path, steps) = recorded();
    let log = LogReader::open(&path).unwrap();
    use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
    let pose = |t: &quadwalk_log::FrameTransformMsg| {
        let r = &t.rotation;
        Isometry3::from_parts(
            Translation3::new(t.translation.x, t.translation.y, t.translation.z),
            UnitQuaternion::from_quaternion(Quaternion::new(r.w, r.x, r.y, r.z)),
        )
    };
    for (msg, step) in log.transforms().zip(&steps).step_by(37) {
        let tf = msg.unwrap().message.transforms;
        let world_from_body = pose(&tf[0]);
        for leg in quadwalk_core::LegId::ALL {
            let i = 1 + 4 * leg.index();
            let chain = pose(&tf[i]) * pose(&tf[i + 1]) * pose(&tf[i + 2]) * pose(&tf[i + 3]);
            let foot = (world_from_body * chain).transform_point(&Point3::origin());
            let expected = step
                .out
                .world_from_body
                .transform_point(&step.out.legs[leg.index()].foot.into());
            let d: Vector3<f32> = foot - expected;
            assert!(d.norm() < 1e-5, "{leg:?}: {foot} vs {expected}");
        }
    }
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
    write_with_message(&path, br#"{"tick": 1, "joints": [{"name": "lf_coax"}]}"#);
    let log = LogReader::open(&path).unwrap();
    let err = log.ticks().next().unwrap().unwrap_err();
    assert!(matches!(err, LogError::Schema { .. }), "{err}");
    let text = err.to_string();
    assert!(
        text.contains("/joint_commands") && text.contains("missing field"),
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
