//! Round trips through the link: every message variant encoded and decoded, frames fed in
//! pieces, back to back and after garbage, the largest telemetry frame against `MAX_FRAME`, a
//! foreign protocol version, an over-long run and the encoder's buffer check.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "tests: a failed unwrap is a failed test"
)]

mod common;

use common::*;
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;
use quadwalk_core::{Command, CommandError, Gait, Input, Mode, SteeringError, TickOutput};
use quadwalk_link::fuzzing::frame_packet;
use quadwalk_link::{
    BusError, BusOp, DecodeError, Decoder, EncodeError, Fault, HostMessage, ImuError, ImuSample,
    ImuStatus, MAX_FRAME, MAX_PACKET, Phase, Report, Request, ResetReason, Telemetry, VERSION,
    decode, encode,
};
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::fmt::Debug;
use std::sync::OnceLock;

/// The walk's outputs, computed once for the whole file.
fn ticks() -> &'static [TickOutput] {
    static TICKS: OnceLock<Vec<TickOutput>> = OnceLock::new();
    TICKS.get_or_init(walk_ticks)
}

/// Encodes `message`, decodes the frame with a fresh decoder and with [`decode`], and checks
/// both give it back: equal, and of the same encoding (bit for bit).
fn round_trip<M: Serialize + DeserializeOwned + PartialEq + Debug>(message: &M) {
    let frame = frame_of(message);
    assert!(
        frame.len() <= MAX_FRAME,
        "{} bytes: {message:?}",
        frame.len()
    );
    assert_eq!(frame.last(), Some(&0));
    assert!(
        !frame[..frame.len() - 1].contains(&0),
        "a zero inside the frame"
    );
    let decoded = decode_all::<M>(&frame);
    assert_eq!(decoded.len(), 1, "{message:?}");
    let decoded = decoded.into_iter().next().unwrap().unwrap();
    assert_eq!(&decoded, message);
    assert_eq!(frame_of(&decoded), frame, "{message:?}");
    assert_eq!(&decode::<M>(&frame[..frame.len() - 1]).unwrap(), message);
}

#[test]
fn every_host_message_round_trips() {
    let messages = all_host_messages();
    let requests = || messages.iter().map(|m| &m.request);
    assert_covers("Request", requests(), REQUESTS, request_kind);
    assert_covers(
        "Action",
        requests().filter_map(|r| match r {
            Request::Action(a) => Some(*a),
            _ => None,
        }),
        ACTIONS,
        action_kind,
    );
    let commands: Vec<(Command, Option<u64>)> = requests()
        .filter_map(|r| match r {
            Request::Command { command, at_step } => Some((*command, *at_step)),
            _ => None,
        })
        .collect();
    assert_covers("Gait", commands.iter().map(|c| c.0.gait), GAITS, gait_kind);
    assert_covers("Mode", commands.iter().map(|c| c.0.mode), MODES, mode_kind);
    assert!(
        commands
            .iter()
            .any(|c| c.0 == Command::STAND && c.1.is_some())
    );
    assert!(commands.iter().any(|c| c.1.is_none()));
    for message in &messages {
        round_trip(message);
    }
}

#[test]
fn every_report_round_trips() {
    let reports = all_reports(ticks());
    assert_covers("Report", &reports, REPORTS, report_kind);
    let rejections: Vec<_> = reports
        .iter()
        .filter_map(|r| match r {
            Report::Rejected { reason, .. } => Some(*reason),
            _ => None,
        })
        .collect();
    assert_covers(
        "Rejection",
        rejections.iter().copied(),
        REJECTIONS,
        rejection_kind,
    );
    let command_errors: Vec<CommandError> = rejections
        .iter()
        .filter_map(|r| match r {
            quadwalk_link::Rejection::Command(e) => Some(*e),
            _ => None,
        })
        .collect();
    assert_covers(
        "CommandError",
        command_errors.iter().copied(),
        COMMAND_ERRORS,
        command_error_kind,
    );
    assert_covers(
        "SteeringError",
        command_errors.iter().filter_map(|e| match e {
            CommandError::Steering(s) => Some(*s),
            _ => None,
        }),
        STEERING_ERRORS,
        steering_error_kind,
    );
    let events: Vec<_> = reports
        .iter()
        .filter_map(|r| match r {
            Report::Event { event, .. } => Some(*event),
            _ => None,
        })
        .collect();
    assert_covers("Event", events.iter().copied(), EVENTS, event_kind);
    let (mut faults, mut boots) = (Vec::new(), Vec::new());
    for event in &events {
        match *event {
            quadwalk_link::Event::Fault(f) => faults.push(f),
            quadwalk_link::Event::Boot(r) => boots.push(r),
            _ => {}
        }
    }
    assert_covers("Event::Fault", faults.iter().copied(), FAULTS, fault_kind);
    let causes = faults.iter().map(|f| f.cause);
    assert_covers("Fault::cause", causes, BUS_ERRORS, bus_error_kind);
    assert_covers("Event::Boot", boots, RESET_REASONS, reset_reason_kind);
    let telemetry: Vec<&Telemetry> = reports
        .iter()
        .filter_map(|r| match r {
            Report::Telemetry(t) => Some(t),
            _ => None,
        })
        .collect();
    assert_covers(
        "Phase",
        telemetry.iter().map(|t| t.phase),
        PHASES,
        phase_kind,
    );
    assert_covers(
        "Phase::Fault",
        telemetry.iter().filter_map(|t| match t.phase {
            Phase::Fault(f) => Some(f),
            _ => None,
        }),
        FAULTS,
        fault_kind,
    );
    assert_covers(
        "Telemetry::mode",
        telemetry.iter().map(|t| t.mode),
        MODES,
        mode_kind,
    );
    assert_covers(
        "TickOutput::state",
        telemetry.iter().map(|t| t.tick.state),
        BODY_STATES,
        body_state_kind,
    );
    assert_covers(
        "TickOutput::gait",
        telemetry.iter().map(|t| t.tick.gait),
        GAITS,
        gait_kind,
    );
    assert_covers(
        "TickOutput::error",
        telemetry.iter().filter_map(|t| t.tick.error),
        COMMAND_ERRORS,
        command_error_kind,
    );
    assert!(telemetry.iter().any(|t| t.tick.error.is_none()));
    assert!(telemetry.iter().any(|t| t.tick.support.points().len() == 4));
    assert!(telemetry.iter().any(|t| t.tick.support.points().len() == 3));
    for report in &reports {
        round_trip(report);
    }
}

#[test]
fn a_tick_error_survives_the_link() {
    let errored: Vec<&TickOutput> = ticks().iter().filter(|t| t.error.is_some()).collect();
    let errors: Vec<CommandError> = errored.iter().filter_map(|t| t.error).collect();
    assert_eq!(
        errors,
        [
            CommandError::Steering(SteeringError::NotFinite(Input::Forward)),
            CommandError::TimeStep,
            CommandError::Gait,
        ]
    );
    for tick in errored {
        let report = telemetry(tick.tick, Phase::Ready, Mode::Walk, *tick);
        let frame = frame_of(&report);
        let Ok(Report::Telemetry(t)) = decode::<Report>(&frame) else {
            panic!("telemetry did not decode");
        };
        assert_eq!(t.tick.error, tick.error);
        assert_eq!(t.tick, *tick);
    }
}

/// Several messages of both kinds, and their frames back to back in one buffer.
fn stream<M: Serialize>(messages: &[M]) -> Vec<u8> {
    messages.iter().flat_map(frame_of).collect()
}

#[test]
fn frames_back_to_back_decode_in_order() {
    let reports = all_reports(&ticks()[..200]);
    let bytes = stream(&reports);
    let decoded: Vec<Report> = decode_all::<Report>(&bytes)
        .into_iter()
        .map(Result::unwrap)
        .collect();
    assert_eq!(decoded, reports);

    // Extra delimiters between frames (a sender flushing the receiver) change nothing.
    let messages = all_host_messages();
    let mut bytes = vec![0, 0];
    for frame in messages.iter().map(frame_of) {
        bytes.extend(frame);
        bytes.push(0);
    }
    let decoded: Vec<HostMessage> = decode_all::<HostMessage>(&bytes)
        .into_iter()
        .map(Result::unwrap)
        .collect();
    assert_eq!(decoded, messages);
}

#[test]
fn empty_frames_are_skipped() {
    let mut decoder = Decoder::<HostMessage>::new();
    for _ in 0..10 {
        assert_eq!(decoder.push(0), None);
    }
    assert_eq!(decoder.pending(), 0);
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 256,
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource("proptest-regressions"))),
        ..ProptestConfig::default()
    })]

    /// Frames fed in pieces of random sizes — a byte at a time up to several frames at once —
    /// decode to the same messages, in order, and the decoder holds exactly the unfinished
    /// frame's bytes between feeds.
    #[test]
    fn frames_split_across_feeds_in_random_chunks(
        picks in prop::collection::vec(any::<prop::sample::Index>(), 1..12),
        chunks in prop::collection::vec(prop_oneof![4 => 1usize..16, 2 => 16usize..400, 1 => 400usize..3000], 1..64),
    ) {
        let reports = all_reports(&ticks()[..40]);
        let sent: Vec<Report> = picks.iter().map(|i| *i.get(&reports)).collect();
        let bytes = stream(&sent);
        let mut decoder = Decoder::<Report>::new();
        let mut got = Vec::new();
        let (mut at, mut chunk) = (0, chunks.iter().cycle());
        while at < bytes.len() {
            let end = (at + chunk.next().unwrap()).min(bytes.len());
            decoder.feed(&bytes[at..end], |m| got.push(m.unwrap()));
            let since_delimiter = bytes[..end].iter().rev().take_while(|&&b| b != 0).count();
            prop_assert_eq!(decoder.pending(), since_delimiter);
            at = end;
        }
        prop_assert_eq!(got, sent);
    }
}

#[test]
fn the_decoder_recovers_after_garbage() {
    let ping = HostMessage {
        seq: 9,
        request: Request::Ping { host_time_us: 77 },
    };
    let command = HostMessage {
        seq: 10,
        request: Request::Command {
            command: Command::STAND,
            at_step: Some(5),
        },
    };
    let frame = frame_of(&ping);

    // Garbage without a zero merges with the next frame: that one frame is lost, the next
    // decodes.
    let mut bytes: Vec<u8> = (1..=200u8).collect();
    bytes.extend(&frame);
    bytes.extend(frame_of(&command));
    let got = decode_all::<HostMessage>(&bytes);
    assert_eq!(got.len(), 2);
    assert!(got[0].is_err(), "{:?}", got[0]);
    assert_eq!(got[1], Ok(command));

    // Garbage ending in a delimiter is one rejected frame; the frame after it decodes.
    let mut bytes = vec![0x42, 0x13, 0x37, 0xff, 0x01, 0x00];
    bytes.extend(&frame);
    assert_eq!(decode_all::<HostMessage>(&bytes)[1..], [Ok(ping)]);

    // Starting mid-frame (a receiver opening the port while a frame is under way) loses the
    // partial frame only.
    let mut bytes = frame[frame.len() / 2..].to_vec();
    bytes.extend(&frame);
    bytes.extend(&frame);
    let got = decode_all::<HostMessage>(&bytes);
    assert_eq!(got.len(), 3);
    assert!(got[0].is_err());
    assert_eq!(got[1..], [Ok(ping), Ok(ping)]);

    // A frame cut short by a delimiter (a dropped stretch of bytes) is rejected, not
    // misread; the next one decodes.
    let mut bytes = frame[..frame.len() / 2].to_vec();
    bytes.push(0);
    bytes.extend(frame_of(&command));
    let got = decode_all::<HostMessage>(&bytes);
    assert_eq!(got.len(), 2);
    assert!(got[0].is_err());
    assert_eq!(got[1], Ok(command));

    // A report frame sent to a host-message decoder is rejected as a message, not misread.
    let got = decode_all::<HostMessage>(&frame_of(&telemetry(
        1,
        Phase::Ready,
        Mode::Walk,
        ticks()[0],
    )));
    assert_eq!(got, [Err(DecodeError::Message)]);
}

/// Telemetry with the largest encoding each integer can have: the most bytes any telemetry
/// takes (floats have a fixed width; integers are varints), whatever the tick.
fn widest(tick: TickOutput) -> Report {
    Report::Telemetry(Telemetry {
        step: u64::MAX,
        time_us: u64::MAX,
        phase: Phase::Fault(Fault {
            op: BusOp::Disable,
            cause: BusError::Other,
        }),
        mode: Mode::Home,
        rejected_frames: u32::MAX,
        overruns: u32::MAX,
        reset: ResetReason::Unknown,
        bus: counters(u32::MAX),
        imu: Some(ImuSample {
            gyro_rad_s: [1.0; 3],
            accel_m_s2: [2.0; 3],
        }),
        imu_status: ImuStatus::Lost(ImuError::Bus(BusError::Other)),
        tick: TickOutput {
            tick: u64::MAX,
            gait: Gait::Custom([0.0, 0.25, 0.5, 0.75]),
            error: Some(CommandError::Steering(SteeringError::OutOfRange(
                Input::Slew,
            ))),
            measurement: Some(quadwalk_core::Measurement::default()),
            ..tick
        },
    })
}

#[test]
fn the_largest_telemetry_frame_fits_with_margin() {
    let mut largest = 0;
    for tick in ticks() {
        let real = frame_of(&telemetry(tick.tick, Phase::Ready, Mode::Walk, *tick));
        largest = largest.max(real.len());
    }
    // The longest possible telemetry packet, and its frame if COBS adds the most it can.
    let mut packet = [0u8; MAX_PACKET];
    let packet_len = 1
        + postcard::to_slice(&widest(ticks()[0]), &mut packet)
            .unwrap()
            .len()
        + 4;
    let worst_frame = cobs::max_encoding_length(packet_len) + 1;
    let widest_real = ticks()
        .iter()
        .map(|t| frame_of(&widest(*t)).len())
        .max()
        .unwrap();
    println!(
        "largest real telemetry frame: {largest} bytes; with the widest integers: \
         {widest_real}; worst case: packet {packet_len} bytes, frame {worst_frame} bytes; \
         MAX_FRAME {MAX_FRAME}: margin {} bytes ({:.0} %) over the real frame, {} over the \
         worst case",
        MAX_FRAME - largest,
        100.0 * (MAX_FRAME - largest) as f64 / MAX_FRAME as f64,
        MAX_FRAME - worst_frame
    );
    assert!(largest <= widest_real && widest_real <= worst_frame);
    assert!(packet_len <= MAX_PACKET);
    assert!(worst_frame <= MAX_FRAME);
    // As `MAX_PACKET`'s docs in frame.rs say.
    assert_eq!(
        packet_len, 824,
        "the longest telemetry packet changed: update MAX_PACKET's docs"
    );
}

#[test]
fn another_protocol_version_is_rejected_as_such() {
    let message = HostMessage {
        seq: 3,
        request: Request::Ping { host_time_us: 42 },
    };
    let mut body = [0u8; MAX_PACKET];
    let body = postcard::to_slice(&message, &mut body).unwrap();
    let mut buf = [0u8; MAX_FRAME];
    // This version's packet, built by hand, is what `encode` makes.
    let ours = frame_packet(VERSION, body, &mut buf).unwrap().to_vec();
    assert_eq!(ours, frame_of(&message));
    assert_eq!(decode_all::<HostMessage>(&ours), [Ok(message)]);
    for version in [0, VERSION.wrapping_add(1), 0x7f, 0xff] {
        let theirs = frame_packet(version, body, &mut buf).unwrap();
        assert_eq!(
            decode_all::<HostMessage>(theirs),
            [Err(DecodeError::Version(version))]
        );
        assert_eq!(decode::<Report>(theirs), Err(DecodeError::Version(version)));
        assert!(
            DecodeError::Version(version)
                .to_string()
                .contains(&version.to_string())
        );
    }
    // The CRC covers the version byte: changing it in a frame of ours is a CRC error.
    let mut tampered = ours.clone();
    assert_eq!(tampered[1], VERSION); // COBS code byte, then the version.
    tampered[1] = VERSION + 1;
    assert_eq!(
        decode_all::<HostMessage>(&tampered),
        [Err(DecodeError::Crc)]
    );
}

#[test]
fn an_over_long_run_is_too_long_once_then_the_next_frame_decodes() {
    let ping = HostMessage {
        seq: 1,
        request: Request::Ping { host_time_us: 2 },
    };
    for run in [MAX_FRAME + 1, MAX_FRAME + 2, 3 * MAX_FRAME, 100_000] {
        let mut bytes = vec![0x5a; run];
        bytes.push(0);
        bytes.extend(frame_of(&ping));
        // Fed at once, and in pieces of 7 bytes.
        assert_eq!(
            decode_all::<HostMessage>(&bytes),
            [Err(DecodeError::TooLong), Ok(ping)],
            "{run}"
        );
        let mut decoder = Decoder::<HostMessage>::new();
        let mut got = Vec::new();
        for piece in bytes.chunks(7) {
            decoder.feed(piece, |m| got.push(m));
        }
        assert_eq!(got, [Err(DecodeError::TooLong), Ok(ping)], "{run}");
    }
    // MAX_FRAME bytes are not too long (just not a frame of ours).
    let mut bytes = vec![0x5a; MAX_FRAME];
    bytes.push(0);
    assert_eq!(decode_all::<HostMessage>(&bytes), [Err(DecodeError::Cobs)]);
    assert_eq!(
        decode::<HostMessage>(&bytes[..MAX_FRAME]),
        Err(DecodeError::Cobs)
    );
    assert_eq!(
        decode::<HostMessage>(&vec![0x5a; MAX_FRAME + 1]),
        Err(DecodeError::TooLong)
    );
}

#[test]
fn decode_takes_one_frame_with_or_without_its_delimiter() {
    let ping = HostMessage {
        seq: 1,
        request: Request::Ping { host_time_us: 2 },
    };
    let frame = frame_of(&ping);
    assert_eq!(decode::<HostMessage>(&frame), Ok(ping));
    assert_eq!(decode::<HostMessage>(&frame[..frame.len() - 1]), Ok(ping));
    // Two frames, or a frame and more bytes, are not one frame.
    let two = [frame.clone(), frame.clone()].concat();
    assert_eq!(decode::<HostMessage>(&two), Err(DecodeError::Cobs));
    let mut more = frame.clone();
    more.extend([0x17, 0x01]);
    assert_eq!(decode::<HostMessage>(&more), Err(DecodeError::Cobs));
    assert_eq!(decode::<HostMessage>(&[]), Err(DecodeError::TooShort));
    assert_eq!(decode::<HostMessage>(&[0]), Err(DecodeError::TooShort));
    assert_eq!(
        decode::<HostMessage>(&[0x03, 0x01, 0x02]),
        Err(DecodeError::TooShort)
    );
}

#[test]
fn encode_checks_the_output_buffer() {
    let report = telemetry(1, Phase::Ready, Mode::Walk, ticks()[300]);
    let frame = frame_of(&report);
    for short in [0, 1, frame.len() / 2, frame.len() - 2, frame.len() - 1] {
        let mut buf = vec![0u8; short];
        assert_eq!(
            encode(&report, &mut buf),
            Err(EncodeError::TooLong),
            "{short}"
        );
    }
    let mut buf = vec![0u8; frame.len()];
    assert_eq!(encode(&report, &mut buf).unwrap(), frame);
}

#[test]
fn errors_explain_themselves() {
    for e in [
        DecodeError::TooLong,
        DecodeError::Cobs,
        DecodeError::TooShort,
        DecodeError::Crc,
        DecodeError::Version(7),
        DecodeError::Message,
    ] {
        assert!(!e.to_string().is_empty());
    }
    assert!(
        DecodeError::TooLong
            .to_string()
            .contains(&MAX_FRAME.to_string())
    );
    assert!(!EncodeError::TooLong.to_string().is_empty());
}
