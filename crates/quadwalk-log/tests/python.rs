//! The log read back by an independent implementation: the PyPI `mcap` package, with every
//! message decoded by Google's protobuf runtime from the schema its channel carries
//! (`mcap-protobuf-support`, tests/check_log.py).
//!
//! `#[ignore]`d in plain `cargo test`; `cargo xtask test` makes a venv with both packages and runs
//! it with `--ignored` and `QUADWALK_PYTHON` set. By hand:
//! `python3 -m venv /tmp/qwvenv && /tmp/qwvenv/bin/pip install mcap mcap-protobuf-support mcap-ros2-support` and
//! `QUADWALK_PYTHON=/tmp/qwvenv/bin/python cargo test -p quadwalk-log --test python -- --ignored`.

mod common;

use common::{record, run, write_with_message};
use quadwalk_log::RecorderOptions;
use std::path::Path;
use std::process::{Command, Output};

fn check_log(python: &Path, log: &Path) -> Output {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/check_log.py");
    match Command::new(python).arg(script).arg(log).output() {
        Ok(out) => out,
        Err(e) => panic!("cannot run {}: {e}", python.display()),
    }
}

#[test]
#[ignore = "needs a Python with mcap, mcap-protobuf-support and mcap-ros2-support in QUADWALK_PYTHON: `cargo xtask test` runs it"]
fn python_mcap_reads_the_log() {
    let python = std::env::var_os("QUADWALK_PYTHON")
        .map(std::path::PathBuf::from)
        .expect("QUADWALK_PYTHON must name a Python with the mcap, mcap-protobuf-support and mcap-ros2-support packages");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let steps = run(6.0);
    record(&path, &steps, RecorderOptions::default());
    let out = check_log(&python, &path);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stdout}\n{stderr}");
    println!("{stdout}");
    let n = steps.len();
    let commands = steps.iter().filter(|s| s.command.is_some()).count();
    for line in [
        format!("/body_state\tquadwalk.BodyState\t{n}"),
        format!("/command\tquadwalk.Command\t{commands}"),
        "/events\tfoxglove.Log\t1".to_string(),
        "/imu\tquadwalk.ImuSample\t0".to_string(),
        "attitude\t0".to_string(),
        format!("/joint_commands\tquadwalk.JointCommands\t{n}"),
        "/robot_description\tstd_msgs/msg/String\t1".to_string(),
        format!("/tf\tfoxglove.FrameTransforms\t{n}"),
        "/tf_static\tfoxglove.FrameTransforms\t1".to_string(),
    ] {
        assert!(
            stdout.lines().any(|l| l == line),
            "no `{line}` in:\n{stdout}"
        );
    }

    // Python reads the first tick's joints as Rust wrote them: the f32 exactly, the pulse.
    let first = &steps[0].out;
    for (leg, joint) in quadwalk_core::LegId::ALL
        .into_iter()
        .flat_map(|leg| quadwalk_core::Joint::ALL.map(|joint| (leg, joint)))
    {
        let cmd = first.joint(leg, joint);
        let line = format!(
            "joint\t{}\t{:#010x}\t{}",
            leg.joint_name(joint),
            cmd.angle_rad.to_bits(),
            cmd.pulse_ticks
        );
        assert!(
            stdout.lines().any(|l| l == line),
            "no `{line}` in:\n{stdout}"
        );
    }

    // And it does fail on a message off its schema: field 7, which JointCommands lacks.
    let bad = dir.path().join("bad.mcap");
    write_with_message(&bad, &[0x08, 0x01, 0x38, 0x05]);
    let out = check_log(&python, &bad);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("/joint_commands message") && stderr.contains("does not define"),
        "{stderr}"
    );
}

/// A log of a robot with an IMU: Python decodes `/imu` and the attitude in `/body_state` from
/// the schemas in the file, the sample's values as Rust wrote them.
#[test]
#[ignore = "needs a Python with mcap, mcap-protobuf-support and mcap-ros2-support in QUADWALK_PYTHON: `cargo xtask test` runs it"]
fn python_mcap_reads_the_imu_and_the_attitude() {
    let python = std::env::var_os("QUADWALK_PYTHON")
        .map(std::path::PathBuf::from)
        .expect("QUADWALK_PYTHON must name a Python with the mcap packages");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("imu.mcap");
    let steps = common::run_balanced(3.0);
    record(&path, &steps, RecorderOptions::default());
    let out = check_log(&python, &path);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stdout}\n{stderr}");
    let imu = steps.iter().filter(|s| s.imu.is_some()).count();
    let measured = steps.iter().filter(|s| s.out.measurement.is_some()).count();
    let (step, sample) = steps
        .iter()
        .find_map(|s| s.imu.filter(|i| i.gyro_rad_s.is_some()).map(|i| (s, i)))
        .unwrap();
    let bits: Vec<_> = [sample.gyro_rad_s.unwrap(), sample.accel_m_s2.unwrap()]
        .into_iter()
        .flatten()
        .map(|x| format!("{:#010x}", x.to_bits()))
        .collect();
    for line in [
        format!("/imu\tquadwalk.ImuSample\t{imu}"),
        format!("attitude\t{measured}"),
        format!("imu\t{}\tok\t{}", step.out.tick, bits.join("\t")),
    ] {
        assert!(
            stdout.lines().any(|l| l == line),
            "no `{line}` in:\n{stdout}"
        );
    }
}

/// `tests/data/walk-v3.mcap`, of log version 3, still passes: no `/imu` is asked of it.
#[test]
#[ignore = "needs a Python with mcap, mcap-protobuf-support and mcap-ros2-support in QUADWALK_PYTHON: `cargo xtask test` runs it"]
fn python_mcap_reads_a_version_3_log() {
    let python = std::env::var_os("QUADWALK_PYTHON")
        .map(std::path::PathBuf::from)
        .expect("QUADWALK_PYTHON must name a Python with the mcap packages");
    let log = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/walk-v3.mcap");
    let out = check_log(&python, &log);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stdout}\n{stderr}");
    assert!(
        stdout
            .lines()
            .any(|l| l == "/body_state\tquadwalk.BodyState\t200"),
        "{stdout}"
    );
    assert!(!stdout.contains("/imu"), "{stdout}");
}

/// A log of a run on the physics: Python decodes its `/physics/state` and `/physics/verdict`
/// from the schemas in the file too, and reads the verdict's summary as written.
#[test]
#[ignore = "needs a Python with mcap, mcap-protobuf-support and mcap-ros2-support in QUADWALK_PYTHON: `cargo xtask test` runs it"]
fn python_mcap_reads_the_physics_channels() {
    use quadwalk_log::proto::{FootContact, Imu, PhysicsState, Vector3f, Verdict};
    let python = std::env::var_os("QUADWALK_PYTHON")
        .map(std::path::PathBuf::from)
        .expect("QUADWALK_PYTHON must name a Python with the mcap packages");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("physics.mcap");
    let steps = run(1.0);
    let options = RecorderOptions {
        physics: true,
        ..RecorderOptions::default()
    };
    let mut rec = quadwalk_log::Recorder::create_with_options(
        &path,
        &common::robot(),
        &quadwalk_core::RobotConfig::SEED,
        options,
    )
    .unwrap();
    let v = |z| Some(Vector3f { x: 0.0, y: 0.0, z });
    for step in &steps {
        rec.record_tick(step.time_ns, &step.out).unwrap();
        let state = PhysicsState {
            tick: step.out.tick,
            time: step.time_ns as f64 * 1e-9,
            feet: vec![FootContact {
                leg: "lf".into(),
                contact: true,
                normal_force: 3.4,
                normal: v(1.0),
                ..FootContact::default()
            }],
            imu: Some(Imu {
                linear_acceleration: v(9.81),
                angular_velocity: v(0.0),
            }),
            ..PhysicsState::default()
        };
        rec.record_physics(step.time_ns, &state).unwrap();
    }
    let summary = "upright for 1.0 s".to_owned();
    let last = steps.last().unwrap().time_ns;
    rec.record_verdict(
        last,
        &Verdict {
            duration: 1.0,
            summary,
            ..Verdict::default()
        },
    )
    .unwrap();
    rec.finish().unwrap();
    let out = check_log(&python, &path);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stdout}\n{stderr}");
    let n = steps.len();
    for line in [
        format!("/physics/state\tquadwalk.PhysicsState\t{n}"),
        "/physics/verdict\tquadwalk.Verdict\t1".to_string(),
    ] {
        assert!(
            stdout.lines().any(|l| l == line),
            "no `{line}` in:\n{stdout}"
        );
    }
}
