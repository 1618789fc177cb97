//! The decoder's invariants as plain functions, shared by the property tests
//! (`tests/corrupt.rs`) and the fuzz target (`fuzz/fuzz_targets/decode.rs`) so that both
//! exercise the same checks. Not part of the crate's API: hidden from the docs, may change
//! without notice.
//!
//! The invariants, for any bytes whatsoever:
//! - nothing panics;
//! - the [`Decoder`] ends one frame per non-empty run of bytes before a delimiter, whatever the
//!   run, and holds the unterminated rest ([`Decoder::pending`]);
//! - [`decode`] of a run's bytes gives the same outcome as the [`Decoder`];
//! - a message that decodes encodes again, into a well-formed frame (at most [`MAX_FRAME`]
//!   bytes, one delimiter, at the end), and that frame decodes to a message of the very same
//!   encoding: a decoded message is one the sender could have sent, bit for bit.
//!
//! Messages are compared by their encoding, not `==`: a float may be a NaN, and the encoding
//! compares NaN payloads and the sign of zero too.

use crate::frame::{DecodeError, Decoder, MAX_FRAME, MAX_PACKET, VERSION, decode, encode};
use crate::message::{HostMessage, Report};
use serde::Serialize;
use serde::de::DeserializeOwned;

/// How the frames of a stream ended: decoded, or rejected with which [`DecodeError`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Tally {
    /// Frames decoded into a message.
    pub decoded: u64,
    /// [`DecodeError::TooLong`].
    pub too_long: u64,
    /// [`DecodeError::Cobs`].
    pub cobs: u64,
    /// [`DecodeError::TooShort`].
    pub too_short: u64,
    /// [`DecodeError::Crc`].
    pub crc: u64,
    /// [`DecodeError::Version`].
    pub version: u64,
    /// [`DecodeError::Message`].
    pub message: u64,
}

impl Tally {
    /// Counts one frame's outcome.
    pub fn count<M>(&mut self, outcome: &Result<M, DecodeError>) {
        let slot = match outcome {
            Ok(_) => &mut self.decoded,
            Err(DecodeError::TooLong) => &mut self.too_long,
            Err(DecodeError::Cobs) => &mut self.cobs,
            Err(DecodeError::TooShort) => &mut self.too_short,
            Err(DecodeError::Crc) => &mut self.crc,
            Err(DecodeError::Version(_)) => &mut self.version,
            Err(DecodeError::Message) => &mut self.message,
        };
        *slot += 1;
    }

    /// Adds another tally to this one.
    pub fn add(&mut self, other: &Tally) {
        self.decoded += other.decoded;
        self.too_long += other.too_long;
        self.cobs += other.cobs;
        self.too_short += other.too_short;
        self.crc += other.crc;
        self.version += other.version;
        self.message += other.message;
    }

    /// Frames rejected, for any reason.
    pub fn rejected(&self) -> u64 {
        self.too_long + self.cobs + self.too_short + self.crc + self.version + self.message
    }

    /// Frames ended, decoded or rejected.
    pub fn frames(&self) -> u64 {
        self.decoded + self.rejected()
    }
}

impl core::fmt::Display for Tally {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "{} frames: {} decoded, {} rejected (TooLong {}, Cobs {}, TooShort {}, Crc {}, \
             Version {}, Message {})",
            self.frames(),
            self.decoded,
            self.rejected(),
            self.too_long,
            self.cobs,
            self.too_short,
            self.crc,
            self.version,
            self.message
        )
    }
}

/// A broken invariant (see the module docs); `frame` counts the stream's delimiters before it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Violation {
    /// The decoder returned a frame at a byte that is not a delimiter, none at a delimiter that
    /// ends a non-empty run, or one at a delimiter that ends an empty run.
    Framing {
        /// The frame's index.
        frame: usize,
    },
    /// The decoder holds a different number of bytes than the unterminated rest.
    Pending {
        /// Bytes held.
        held: usize,
        /// Bytes expected (the rest, at most [`MAX_FRAME`]).
        expected: usize,
    },
    /// [`decode`] and the [`Decoder`] disagreed.
    Disagree {
        /// The frame's index.
        frame: usize,
    },
    /// A decoded message could not be encoded again.
    Reencode {
        /// The frame's index.
        frame: usize,
    },
    /// A decoded message, encoded again, is not a well-formed frame.
    Malformed {
        /// The frame's index.
        frame: usize,
    },
    /// A decoded message, encoded again, did not decode to a message of the same encoding.
    Roundtrip {
        /// The frame's index.
        frame: usize,
    },
}

impl core::fmt::Display for Violation {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Violation::Framing { frame } => write!(f, "frame {frame}: decoder framing"),
            Violation::Pending { held, expected } => {
                write!(f, "decoder holds {held} bytes, expected {expected}")
            }
            Violation::Disagree { frame } => {
                write!(f, "frame {frame}: decode and Decoder disagree")
            }
            Violation::Reencode { frame } => {
                write!(f, "frame {frame}: the decoded message does not encode")
            }
            Violation::Malformed { frame } => {
                write!(f, "frame {frame}: the re-encoded frame is malformed")
            }
            Violation::Roundtrip { frame } => {
                write!(
                    f,
                    "frame {frame}: the re-encoded message does not round-trip"
                )
            }
        }
    }
}

/// Whether two outcomes are the same: the same error, or messages of the same encoding.
fn same<M: Serialize>(a: &Result<M, DecodeError>, b: &Result<M, DecodeError>) -> bool {
    match (a, b) {
        (Err(a), Err(b)) => a == b,
        (Ok(a), Ok(b)) => {
            let (mut buf_a, mut buf_b) = ([0u8; MAX_FRAME], [0u8; MAX_FRAME]);
            match (encode(a, &mut buf_a), encode(b, &mut buf_b)) {
                (Ok(a), Ok(b)) => a == b,
                _ => false,
            }
        }
        _ => false,
    }
}

/// Feeds `bytes` to a fresh [`Decoder`] of `M` and checks the invariants of the module docs on
/// every frame it ends. `on_message` gets each decoded message with its canonical frame (what
/// [`encode`] makes of it, delimiter included), in stream order.
pub fn check_stream<M: Serialize + DeserializeOwned>(
    bytes: &[u8],
    mut on_message: impl FnMut(&M, &[u8]),
) -> Result<Tally, Violation> {
    let mut decoder = Decoder::<M>::new();
    let mut tally = Tally::default();
    let mut runs = bytes.split(|&b| b == 0).enumerate().peekable();
    while let Some((frame, run)) = runs.next() {
        for &byte in run {
            if decoder.push(byte).is_some() {
                return Err(Violation::Framing { frame });
            }
        }
        if runs.peek().is_none() {
            // The unterminated rest: held, up to the decoder's buffer.
            let expected = run.len().min(MAX_FRAME);
            if decoder.pending() != expected {
                return Err(Violation::Pending {
                    held: decoder.pending(),
                    expected,
                });
            }
            break;
        }
        let outcome = match (decoder.push(0), run.is_empty()) {
            (None, true) => continue,
            (Some(outcome), false) => outcome,
            _ => return Err(Violation::Framing { frame }),
        };
        if !same(&outcome, &decode::<M>(run)) {
            return Err(Violation::Disagree { frame });
        }
        tally.count(&outcome);
        if let Ok(message) = outcome {
            let mut buf = [0u8; MAX_FRAME];
            let canonical =
                encode(&message, &mut buf).map_err(|_| Violation::Reencode { frame })?;
            let (&last, inner) = canonical
                .split_last()
                .ok_or(Violation::Malformed { frame })?;
            if last != 0 || inner.contains(&0) || canonical.len() > MAX_FRAME {
                return Err(Violation::Malformed { frame });
            }
            let again = decode::<M>(inner);
            if !same(&Ok(message), &again) {
                return Err(Violation::Roundtrip { frame });
            }
            if let Ok(again) = again {
                on_message(&again, canonical);
            }
        }
    }
    Ok(tally)
}

/// Frames arbitrary `body` bytes as a packet of protocol `version` with a correct CRC — what a
/// sender with a broken serializer (or another protocol version) would send — into `out`;
/// returns the frame, delimiter included, or `None` when the packet would exceed
/// [`MAX_PACKET`] or the frame `out`.
pub fn frame_packet<'a>(version: u8, body: &[u8], out: &'a mut [u8]) -> Option<&'a [u8]> {
    let mut packet = [0u8; MAX_PACKET];
    let crc_at = 1 + body.len();
    let packet = packet.get_mut(..crc_at + 4)?;
    *packet.first_mut()? = version;
    packet.get_mut(1..crc_at)?.copy_from_slice(body);
    let crc = crc32fast::hash(packet.get(..crc_at)?);
    packet
        .get_mut(crc_at..)?
        .copy_from_slice(&crc.to_le_bytes());
    let len = cobs::try_encode(packet, out).ok()?;
    *out.get_mut(len)? = 0;
    out.get(..=len)
}

/// The fuzz target's whole check, on both message types ([`HostMessage`] and [`Report`]):
/// `data` as a received stream, and `data` as the body of a packet of this version with a
/// correct CRC (so that arbitrary bytes reach the message decoding, which the CRC otherwise
/// keeps them from). Returns the tally of all four streams.
pub fn check_input(data: &[u8]) -> Result<Tally, Violation> {
    let mut tally = check_stream::<HostMessage>(data, |_, _| {})?;
    tally.add(&check_stream::<Report>(data, |_, _| {})?);
    let mut buf = [0u8; MAX_FRAME];
    if let Some(frame) = frame_packet(VERSION, data, &mut buf) {
        tally.add(&check_stream::<HostMessage>(frame, |_, _| {})?);
        tally.add(&check_stream::<Report>(frame, |_, _| {})?);
    }
    Ok(tally)
}
