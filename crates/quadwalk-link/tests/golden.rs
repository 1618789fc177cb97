//! The wire format, pinned: the exact frames of a few fixed messages.
//!
//! **If a test here fails, the bytes on the wire changed.** The robot and the host then speak
//! different protocols: bump [`VERSION`] in `src/frame.rs` (so each side rejects the other's
//! frames as `DecodeError::Version` instead of misreading them) and update the expected bytes
//! here in the same change. A change to any message type in `src/message.rs`, or to the core
//! types they hold (`Command`, `Steering`, `Gait`, `TickOutput`, … in quadwalk-core), or an
//! upgrade of postcard, COBS or the CRC that changes their output, all count.
//!
//! The one exception is [`telemetry_of_a_walking_body`]: it pins the core's motion as well.
//! If it alone fails while the core's trajectory snapshot (`tests/data/snapshots/body_walk.txt`)
//! changed on purpose too, the format is unchanged: update its numbers, not `VERSION`.
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests: a failed unwrap is a failed test

mod common;

use common::{frame_of, hex};
use nalgebra::{Quaternion, Translation3};
use quadwalk_core::{
    Body, BodyState, Clamp, Command, CommandError, FootState, Gait, Input, Isometry3, JointCommand,
    LegPoints, Measurement, Mode, RobotConfig, Steering, SteeringError, SupportPolygon, TickOutput,
    UnitQuaternion, Vector2, Vector3,
};
use quadwalk_link::{
    BusCounters, BusError, BusOp, Event, Fault, HostMessage, ImuSample, ImuStatus, Phase,
    Rejection, Report, Request, ResetReason, Telemetry, VERSION, decode,
};
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::fmt::Debug;

/// Asserts that `message` encodes to `expected` (hex) and decodes back from it.
fn pinned<M: Serialize + DeserializeOwned + PartialEq + Debug>(message: &M, expected: &str) {
    let frame = frame_of(message);
    assert_eq!(
        hex(&frame),
        expected,
        "the wire format changed: bump VERSION in src/frame.rs (see this file's docs)"
    );
    assert_eq!(&decode::<M>(&frame).unwrap(), message);
}

/// Asserts that `message`'s frame is `len` bytes with CRC-32 `crc` (of the whole frame,
/// delimiter included), and decodes back.
fn pinned_crc<M: Serialize + DeserializeOwned + PartialEq + Debug>(
    message: &M,
    len: usize,
    crc: u32,
) {
    let frame = frame_of(message);
    assert_eq!(
        (frame.len(), crc32fast::hash(&frame)),
        (len, crc),
        "the wire format changed: bump VERSION in src/frame.rs (see this file's docs); the \
         frame is now {}",
        hex(&frame)
    );
    assert_eq!(&decode::<M>(&frame).unwrap(), message);
}

#[test]
fn the_version_is_5() {
    // Bumping VERSION changes every frame below: update them together.
    assert_eq!(VERSION, 5);
}

#[test]
fn ping() {
    let ping = HostMessage {
        seq: 1,
        request: Request::Ping {
            host_time_us: 1_000_000,
        },
    };
    // 03 COBS: the next zero is 3 bytes on | 04 VERSION | 01 seq 1 | (00) Request::Ping |
    // 08 COBS: no zero in the next 7 bytes | c0 84 3d host_time_us 1 000 000 (varint) |
    // 1b 4d 1b 81: the CRC-32 of 04 01 00 c0 84 3d | 00 delimiter.
    pinned(&ping, "03050108c0843dbe9e474a00");
}

#[test]
fn stand_at_a_step() {
    let stand = HostMessage {
        seq: 300,
        request: Request::Command {
            command: Command::STAND,
            at_step: Some(500),
        },
    };
    pinned(
        &stand,
        concat!(
            "0505ac0201010101010101010101010101010101010101010101010101010101",
            "010101010101010109cdcc4c3e0ad7233e01038040010801f403a7ec33b600",
        ),
    );
}

#[test]
fn a_custom_gait_now() {
    let custom = HostMessage {
        seq: 2,
        request: Request::Command {
            command: Command {
                steering: Steering {
                    forward: 0.5,
                    turn: -0.25,
                    ..Steering::STAND
                },
                gait: Gait::Custom([0.0, 0.5, 0.25, 0.75]),
                mode: Mode::Walk,
            },
            at_step: None,
        },
    };
    pinned(
        &custom,
        concat!(
            "040502010101023f01010101010380be01010101010101010101010101010101",
            "0101010101010109cdcc4c3e0ad7233e0104804006010101010101023f010380",
            "3e0103403f01050b63622c00",
        ),
    );
}

#[test]
fn ack() {
    pinned(
        &Report::Ack {
            seq: 300,
            step: 500,
        },
        "020509ac02f403c037ef0c00",
    );
}

#[test]
fn rejected_steering() {
    let rejected = Report::Rejected {
        seq: 4,
        reason: Rejection::Command(CommandError::Steering(SteeringError::OutOfRange(
            Input::Speed,
        ))),
    };
    pinned(&rejected, "0405010401070109590c4f9100");
}

#[test]
fn fault_event() {
    let event = Report::Event {
        step: 70_000,
        event: Event::Fault(Fault {
            op: BusOp::Write,
            cause: BusError::StuckBus,
        }),
    };
    pinned(&event, "0d0503f0a2040401030f41260b00");
}

#[test]
fn boot_event_after_a_watchdog_reset() {
    let event = Report::Event {
        step: 1,
        event: Event::Boot(ResetReason::Watchdog),
    };
    pinned(&event, "0a0503010701e51bf32500");
}

/// A tick whose every field holds its own value, exactly representable, so the frame shows
/// the layout of every field of `TickOutput`.
fn synthetic_tick() -> TickOutput {
    // 1/64 steps: exact in f32, and distinct for every field below.
    let mut next = 0.0f32;
    let mut v = || {
        next += 1.0 / 64.0;
        next
    };
    let mut v3 = || Vector3::new(v(), -v(), v());
    let joints = core::array::from_fn(|leg| {
        core::array::from_fn(|joint| JointCommand {
            channel: (3 * leg + joint) as u8,
            angle_rad: 0.125 * (3 * leg + joint) as f32 - 0.75,
            servo_deg: 90.0 + (3 * leg + joint) as f32,
            pulse_ticks: 300 + (3 * leg + joint) as u16,
            clamp: [Clamp::None, Clamp::Low, Clamp::High][joint],
        })
    });
    let legs = core::array::from_fn(|_| LegPoints {
        coax: v3(),
        femur: v3(),
        tibia: v3(),
        foot: v3(),
    });
    let feet = core::array::from_fn(|i| FootState {
        position_m: v3(),
        target_m: v3(),
        target_in_footprint_m: v3(),
        phase: 0.25 * i as f32,
        stance: i != 1,
        reachable: i != 2,
    });
    let pose = |x: f32| {
        Isometry3::from_parts(
            Translation3::new(x, -x, 0.5 * x),
            UnitQuaternion::new_unchecked(Quaternion::new(0.5, 0.5, -0.5, 0.5)),
        )
    };
    TickOutput {
        tick: 1234,
        state: BodyState::Walking,
        gait: Gait::Trot,
        phase: 0.375,
        steering: Steering {
            forward: 0.5,
            left: -0.5,
            ..Steering::STAND
        },
        joints,
        legs,
        feet,
        com_m: Vector3::new(0.001, -0.002, 0.003),
        com_ground_m: Vector2::new(0.004, -0.005),
        support: SupportPolygon::hull(&[
            Vector2::new(0.1, 0.1),
            Vector2::new(-0.1, 0.1),
            Vector2::new(0.1, -0.1),
        ]),
        stability_margin_m: 0.0125,
        compensation_m: Vector2::new(-0.0025, 0.0075),
        world_from_body: pose(1.5),
        world_from_footprint: pose(-2.5),
        ground_speed_mps: 0.0875,
        yaw_rate_rps: -0.0625,
        speed_limited: false,
        measurement: Some(Measurement {
            roll_rad: 0.0625,
            pitch_rad: -0.125,
            roll_rate_rps: 0.5,
            pitch_rate_rps: -1.0,
        }),
        levelling_rad: Vector2::new(-0.0625, 0.125),
        error: Some(CommandError::TimeStep),
    }
}

#[test]
fn synthetic_telemetry() {
    let telemetry = Report::Telemetry(Telemetry {
        step: 1234,
        time_us: 12_340_000,
        phase: Phase::Ready,
        mode: Mode::Walk,
        rejected_frames: 3,
        overruns: 1,
        reset: ResetReason::PowerOn,
        bus: BusCounters {
            nack: 1,
            arbitration_loss: 2,
            timeout: 3,
            stuck_bus: 4,
            other: 5,
            retries: 6,
            failed_steps: 7,
            faults: 200,
        },
        imu: Some(ImuSample {
            gyro_rad_s: [0.5, -0.25, 0.125],
            accel_m_s2: [0.0, 1.0, 9.75],
        }),
        imu_status: ImuStatus::Ok,
        tick: synthetic_tick(),
    });
    pinned_crc(&telemetry, 771, 0xbcf6_4987);
}

/// Telemetry of the seed robot after 1.5 s of trotting forward and turning (150 ticks of
/// 10 ms). Pins the core's motion too: see this file's docs.
#[test]
fn telemetry_of_a_walking_body() {
    let mut body = Body::new(RobotConfig::SEED).unwrap();
    let command = Command {
        steering: Steering {
            forward: 0.8,
            turn: 0.3,
            ..Steering::STAND
        },
        gait: Gait::Trot,
        mode: Mode::Walk,
    };
    let mut tick = body.tick(0.01, &command);
    for _ in 1..150 {
        tick = body.tick(0.01, &command);
    }
    assert_eq!(tick.state, BodyState::Walking);
    let telemetry = Report::Telemetry(Telemetry {
        step: 150,
        time_us: 1_500_000,
        phase: Phase::Ready,
        mode: Mode::Walk,
        rejected_frames: 0,
        overruns: 0,
        reset: ResetReason::PowerOn,
        bus: BusCounters::default(),
        imu: None,
        imu_status: ImuStatus::Absent,
        tick,
    });
    pinned_crc(&telemetry, 728, 0x66ae_3a54);
}
