//! The decoder against corruption, over a million random frames in all (the fuzz target in
//! `fuzz/` runs the same checks, `quadwalk_link::fuzzing`, unguided by proptest):
//!
//! - arbitrary bytes, as a received stream and as the body of a packet with a correct CRC:
//!   nothing panics, the decoder and `decode` agree, and whatever decodes is a message the
//!   sender could have sent (it encodes again and round-trips bit for bit);
//! - valid frames of random messages, mutated (bit flips, byte replacements, insertions,
//!   deletions, truncation, a duplicated stretch, two frames spliced): every frame is rejected
//!   or decodes to exactly an original message — never to another one — and a valid frame
//!   after the damage decodes;
//! - message bodies mutated and framed with a correct CRC (a sender with a broken serializer),
//!   now and then with another version byte: rejected as `DecodeError::Message` (or
//!   `Version`), or a message that round-trips.
//!
//! Each test prints how many frames were rejected by which `DecodeError` (`cargo test --test
//! corrupt -- --nocapture`). The cases run from a fixed seed, so a run is reproducible; set
//! `PROPTEST_RNG_SEED` for another one. Failures are saved to `corrupt.proptest-regressions`.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "tests: a failed unwrap is a failed test"
)]

mod common;

use common::*;
use proptest::prelude::*;
use proptest::sample::{Index, select};
use proptest::test_runner::{
    Config, FileFailurePersistence, RngAlgorithm, RngSeed, TestCaseError, TestError, TestRunner,
};
use quadwalk_core::{Command, Joint, LegId, TickOutput};
use quadwalk_link::fuzzing::{Tally, check_input, check_stream, frame_packet};
use quadwalk_link::{HostMessage, MAX_FRAME, MAX_PACKET, Report, Request, Telemetry, VERSION};
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::cell::RefCell;
use std::fmt::Debug;
use std::sync::OnceLock;

/// Cases of each test; 1,000,000 in all.
const ARBITRARY_CASES: u32 = 300_000;
const MUTATED_CASES: u32 = 200_000; // per message type
const BODY_CASES: u32 = 150_000; // per message type

/// The seed of the cases when `PROPTEST_RNG_SEED` is not set.
const SEED: u64 = 0x9e37_79b9_7f4a_7c15;

fn config(cases: u32) -> Config {
    let mut config = Config {
        cases,
        source_file: Some(file!()),
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource(
            "proptest-regressions",
        ))),
        // The default, ChaCha, unoptimised in a test build, would take most of the time.
        rng_algorithm: RngAlgorithm::XorShift,
        ..Config::default()
    };
    if config.rng_seed == RngSeed::Random {
        config.rng_seed = RngSeed::Fixed(SEED);
    }
    config
}

/// Runs `test` on `cases` values of `strategy`, failing the Rust test on a failed case.
fn run<S: Strategy>(cases: u32, strategy: S, test: impl Fn(S::Value) -> Result<(), TestCaseError>)
where
    S::Value: Debug,
{
    let mut runner = TestRunner::new(config(cases));
    match runner.run(&strategy, test) {
        Ok(()) => {}
        Err(TestError::Fail(why, value)) => panic!("{why}\nminimal failing input: {value:#?}"),
        Err(e) => panic!("{e}"),
    }
}

// ---------------------------------------------------------------------------------------------
// Random messages
// ---------------------------------------------------------------------------------------------

/// Real outputs of a walking body (every 4th of the walk).
fn ticks() -> &'static [TickOutput] {
    static TICKS: OnceLock<Vec<TickOutput>> = OnceLock::new();
    TICKS.get_or_init(|| walk_ticks().into_iter().step_by(4).collect())
}

/// Any float, NaNs and infinities included.
fn any_f32() -> impl Strategy<Value = f32> {
    any::<u32>().prop_map(f32::from_bits)
}

/// Any command: each gait and mode, with two of the steering inputs any float.
fn any_command() -> impl Strategy<Value = Command> {
    (select(all_commands()), any_f32(), any_f32()).prop_map(|(mut c, a, b)| {
        c.steering.forward = a;
        c.steering.slew_per_s = b;
        c
    })
}

fn any_host_message() -> impl Strategy<Value = HostMessage> {
    let request = prop_oneof![
        any::<u64>().prop_map(|host_time_us| Request::Ping { host_time_us }),
        (any_command(), any::<Option<u64>>())
            .prop_map(|(command, at_step)| Request::Command { command, at_step }),
        select(ALL_ACTIONS.to_vec()).prop_map(Request::Action),
        any::<u16>().prop_map(|every| Request::Telemetry { every }),
        (
            select(LegId::ALL.to_vec()),
            select(Joint::ALL.to_vec()),
            any_f32()
        )
            .prop_map(|(leg, joint, servo_deg)| Request::ServoMove {
                leg,
                joint,
                servo_deg
            }),
    ];
    (any::<u32>(), request).prop_map(|(seq, request)| HostMessage { seq, request })
}

/// A real tick with its counter, gait phase, COM, margin and error replaced.
fn any_tick() -> impl Strategy<Value = TickOutput> {
    (
        any::<Index>(),
        any::<u64>(),
        (any_f32(), any_f32(), any_f32()),
        prop::option::of(select(all_command_errors())),
    )
        .prop_map(|(i, tick, (phase, com_x, margin), error)| TickOutput {
            tick,
            phase,
            com_m: quadwalk_core::Vector3::new(com_x, 0.0, -0.0),
            stability_margin_m: margin,
            error,
            ..*i.get(ticks())
        })
}

fn any_report() -> impl Strategy<Value = Report> {
    prop_oneof![
        1 => (any::<u32>(), any::<u64>()).prop_map(|(seq, step)| Report::Ack { seq, step }),
        1 => (any::<u32>(), select(all_rejections()))
            .prop_map(|(seq, reason)| Report::Rejected { seq, reason }),
        1 => (any::<u32>(), any::<u64>(), any::<u64>()).prop_map(
            |(seq, host_time_us, robot_time_us)| Report::Pong {
                seq,
                host_time_us,
                robot_time_us
            }
        ),
        1 => (any::<u64>(), select(all_events())).prop_map(|(step, event)| Report::Event { step, event }),
        // Telemetry is most of the traffic: most of the cases.
        4 => (
            (any::<u64>(), any::<u64>(), any::<u32>(), any::<u32>(), any::<u32>()),
            (select(all_phases()), select(ALL_RESET_REASONS.to_vec())),
            select(ALL_MODES.to_vec()),
            any_tick(),
        )
            .prop_map(
                |((step, time_us, rejected_frames, overruns, base), (phase, reset), mode, tick)| {
                    Report::Telemetry(Telemetry {
                        step,
                        time_us,
                        phase,
                        mode,
                        rejected_frames,
                        overruns,
                        reset,
                        bus: counters(base),
                        imu: imu_sample(step),
                        imu_status: all_imu_statuses()[(base % 5) as usize],
                        tick,
                    })
                },
            ),
    ]
}

// ---------------------------------------------------------------------------------------------
// Mutations
// ---------------------------------------------------------------------------------------------

/// One way of damaging a frame. Positions are [`Index`]es, scaled to the frame's length.
#[derive(Clone, Debug)]
enum Mutation<M> {
    /// Flip these bits (byte, bit).
    FlipBits(Vec<(Index, u8)>),
    /// Replace these bytes.
    Replace(Vec<(Index, u8)>),
    /// Insert bytes at a position.
    Insert(Index, Vec<u8>),
    /// Delete 1 to 16 bytes from a position.
    Delete(Index, usize),
    /// Cut the frame short.
    Truncate(Index),
    /// Repeat a stretch of 1 to 64 bytes in place.
    Duplicate(Index, usize),
    /// The start of this frame up to a position, then another message's frame from a position.
    Splice(Index, M, Index),
}

const MUTATION_KINDS: [&str; 7] = [
    "flip bits",
    "replace",
    "insert",
    "delete",
    "truncate",
    "duplicate",
    "splice",
];

impl<M: Serialize> Mutation<M> {
    fn kind(&self) -> usize {
        match self {
            Mutation::FlipBits(_) => 0,
            Mutation::Replace(_) => 1,
            Mutation::Insert(..) => 2,
            Mutation::Delete(..) => 3,
            Mutation::Truncate(_) => 4,
            Mutation::Duplicate(..) => 5,
            Mutation::Splice(..) => 6,
        }
    }

    /// The damaged bytes, and the other message a splice brings in (as `bytes_of` makes it).
    fn apply<'m>(
        &'m self,
        bytes: &[u8],
        bytes_of: impl Fn(&M) -> Vec<u8>,
    ) -> (Vec<u8>, Option<&'m M>) {
        let mut out = bytes.to_vec();
        let n = bytes.len();
        match self {
            Mutation::FlipBits(flips) => {
                for (at, bit) in flips {
                    out[at.index(n)] ^= 1 << (bit % 8);
                }
            }
            Mutation::Replace(bytes) => {
                for (at, byte) in bytes {
                    out[at.index(n)] = *byte;
                }
            }
            Mutation::Insert(at, bytes) => {
                let at = at.index(n + 1);
                out.splice(at..at, bytes.iter().copied());
            }
            Mutation::Delete(at, len) => {
                let at = at.index(n);
                out.drain(at..(at + len).min(n));
            }
            Mutation::Truncate(at) => out.truncate(at.index(n)),
            Mutation::Duplicate(at, len) => {
                let at = at.index(n);
                let stretch = bytes[at..(at + len).min(n)].to_vec();
                out.splice(at..at, stretch);
            }
            Mutation::Splice(cut, other, from) => {
                let theirs = bytes_of(other);
                out.truncate(cut.index(n + 1));
                out.extend(&theirs[from.index(theirs.len())..]);
                return (out, Some(other));
            }
        }
        (out, None)
    }
}

fn any_mutation<M: Clone + Debug + 'static>(
    message: impl Strategy<Value = M> + 'static,
) -> impl Strategy<Value = Mutation<M>> {
    let position = || any::<Index>();
    prop_oneof![
        3 => prop::collection::vec((position(), 0u8..8), 1..=8).prop_map(Mutation::FlipBits),
        2 => prop::collection::vec((position(), any::<u8>()), 1..=4).prop_map(Mutation::Replace),
        1 => (position(), prop::collection::vec(any::<u8>(), 1..=4))
            .prop_map(|(at, bytes)| Mutation::Insert(at, bytes)),
        1 => (position(), 1usize..=16).prop_map(|(at, len)| Mutation::Delete(at, len)),
        1 => position().prop_map(Mutation::Truncate),
        1 => (position(), 1usize..=64).prop_map(|(at, len)| Mutation::Duplicate(at, len)),
        1 => (position(), message, position())
            .prop_map(|(cut, other, from)| Mutation::Splice(cut, other, from)),
    ]
}

/// What the mutated-frame cases saw: the frames' outcomes (the valid frame after the damage
/// left out), and per mutation kind how many cases and how many let an original through.
#[derive(Default)]
struct Seen {
    tally: Tally,
    cases: [u64; MUTATION_KINDS.len()],
    intact: [u64; MUTATION_KINDS.len()],
}

/// Mutates `message`'s frame, follows it with a delimiter and the valid frame `after`, and
/// checks that every frame the damaged bytes make is rejected or decodes to `message` (or the
/// spliced-in message) exactly, and that `after` decodes.
fn check_mutated<M: Serialize + DeserializeOwned>(
    message: &M,
    mutation: &Mutation<M>,
    seen: &RefCell<Seen>,
    after: &[u8],
) -> Result<(), TestCaseError> {
    let original = frame_of(message);
    let (mut bytes, spliced) = mutation.apply(&original, frame_of);
    let allowed: Vec<Vec<u8>> = [Some(original), spliced.map(frame_of)]
        .into_iter()
        .flatten()
        .collect();
    bytes.push(0);
    bytes.extend(after);
    let mut got = Vec::new();
    let mut tally = check_stream::<M>(&bytes, |_, frame| got.push(frame.to_vec()))
        .map_err(|v| TestCaseError::fail(v.to_string()))?;
    let last = got.pop();
    prop_assert_eq!(last.as_deref(), Some(after), "the frame after the damage");
    tally.decoded -= 1;
    for frame in &got {
        prop_assert!(
            allowed.contains(frame),
            "decoded to another message: {}",
            hex(frame)
        );
    }
    let mut seen = seen.borrow_mut();
    seen.tally.add(&tally);
    seen.cases[mutation.kind()] += 1;
    seen.intact[mutation.kind()] += u64::from(!got.is_empty());
    Ok(())
}

/// [`check_mutated`] on [`MUTATED_CASES`] random messages, `after` following each.
fn mutated_frames<M, S>(name: &str, message: fn() -> S, after: &M)
where
    M: Serialize + DeserializeOwned + Clone + Debug + 'static,
    S: Strategy<Value = M> + 'static,
{
    let seen = RefCell::new(Seen::default());
    let after = frame_of(after);
    run(
        MUTATED_CASES,
        (message(), any_mutation(message())),
        |(m, mutation)| check_mutated(&m, &mutation, &seen, &after),
    );
    let seen = seen.into_inner();
    println!("{name}, {MUTATED_CASES} mutated frames: {}", seen.tally);
    for (i, kind) in MUTATION_KINDS.iter().enumerate() {
        println!(
            "  {kind:>9}: {:>6} cases, {:>6} with an original message decoded",
            seen.cases[i], seen.intact[i]
        );
        assert!(seen.cases[i] > 0, "no {kind} case");
    }
    // Corruption is caught by COBS and the CRC (or, for two long frames spliced, by the
    // length); nothing reaches the message decoding but a CRC collision (odds 2⁻³² a frame).
    assert!(seen.tally.crc > 0 && seen.tally.cobs > 0 && seen.tally.too_short > 0);
    assert_eq!(seen.tally.version + seen.tally.message, 0);
    // Flipped bits leave a frame intact only when every flip is undone by another.
    assert!(
        seen.intact[0] < seen.cases[0] / 100,
        "{} of {}",
        seen.intact[0],
        seen.cases[0]
    );
}

#[test]
fn mutated_host_message_frames_are_rejected_or_exact() {
    let after = HostMessage {
        seq: 0xdead_beef,
        request: Request::Telemetry { every: 3 },
    };
    mutated_frames("HostMessage", any_host_message, &after);
}

#[test]
fn mutated_report_frames_are_rejected_or_exact() {
    let after = Report::Ack {
        seq: 0xdead_beef,
        step: 42,
    };
    mutated_frames("Report", any_report, &after);
}

// ---------------------------------------------------------------------------------------------
// Arbitrary bytes
// ---------------------------------------------------------------------------------------------

#[test]
fn arbitrary_bytes_never_panic_and_never_mislead() {
    let seen = RefCell::new(Tally::default());
    let bytes = prop_oneof![
        3 => prop::collection::vec(any::<u8>(), 0..64),
        2 => prop::collection::vec(any::<u8>(), 64..1100),
        // Mostly delimiters and COBS code bytes: many short frames.
        1 => prop::collection::vec(prop_oneof![Just(0u8), Just(1u8), Just(2u8), any::<u8>()], 0..64),
    ];
    run(ARBITRARY_CASES, bytes, |bytes| {
        let tally = check_input(&bytes).map_err(|v| TestCaseError::fail(v.to_string()))?;
        seen.borrow_mut().add(&tally);
        Ok(())
    });
    let seen = seen.into_inner();
    println!(
        "{ARBITRARY_CASES} arbitrary byte strings, as streams and as packet bodies, to both decoders: {seen}"
    );
    assert!(seen.crc > 0 && seen.cobs > 0 && seen.too_short > 0 && seen.message > 0);
    assert!(seen.decoded > 0, "no arbitrary packet body decoded");
}

// ---------------------------------------------------------------------------------------------
// Mutated bodies with a correct CRC
// ---------------------------------------------------------------------------------------------

/// The postcard encoding of `message`: a packet's body.
fn body_of<M: Serialize>(message: &M) -> Vec<u8> {
    let mut body = [0u8; MAX_PACKET];
    postcard::to_slice(message, &mut body).unwrap().to_vec()
}

fn mutated_bodies<M, S>(name: &str, message: fn() -> S)
where
    M: Serialize + DeserializeOwned + Clone + Debug + 'static,
    S: Strategy<Value = M> + 'static,
{
    // The outcomes, and the cases whose body grew past a packet (two long bodies spliced).
    let seen = RefCell::new((Tally::default(), 0u64));
    // Mostly this version; now and then another one.
    let version = prop_oneof![15 => Just(VERSION), 1 => any::<u8>()];
    let cases = (message(), any_mutation(message()), version);
    run(BODY_CASES, cases, |(m, mutation, version)| {
        let (body, _) = mutation.apply(&body_of(&m), body_of);
        let mut buf = [0u8; MAX_FRAME];
        let Some(frame) = frame_packet(version, &body, &mut buf) else {
            prop_assert!(body.len() > MAX_PACKET - 5, "{} bytes", body.len());
            seen.borrow_mut().1 += 1;
            return Ok(());
        };
        let tally =
            check_stream::<M>(frame, |_, _| {}).map_err(|v| TestCaseError::fail(v.to_string()))?;
        prop_assert_eq!(tally.frames(), 1);
        if version == VERSION {
            prop_assert_eq!(tally.decoded + tally.message, 1);
        } else {
            prop_assert_eq!(tally.version, 1);
        }
        seen.borrow_mut().0.add(&tally);
        Ok(())
    });
    let (seen, too_long) = seen.into_inner();
    println!(
        "{name}, {BODY_CASES} mutated bodies with a correct CRC: {seen}; {too_long} longer \
         than a packet, not sent"
    );
    assert!(seen.decoded > 0 && seen.message > 0 && seen.version > 0);
}

#[test]
fn mutated_host_message_bodies_are_rejected_or_round_trip() {
    mutated_bodies("HostMessage", any_host_message);
}

#[test]
fn mutated_report_bodies_are_rejected_or_round_trip() {
    mutated_bodies("Report", any_report);
}
