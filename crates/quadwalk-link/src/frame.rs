//! Framing: `COBS(version ‖ postcard(message) ‖ CRC-32) 0x00`.
//!
//! A frame on the wire is the COBS encoding of one packet, followed by the delimiter `0x00`
//! (COBS leaves no zero byte inside a frame, so a receiver that lost its place resynchronises at
//! the next zero). The packet is:
//!
//! | bytes | content |
//! |---|---|
//! | 1 | [`VERSION`] |
//! | n | the message, [postcard](https://docs.rs/postcard)-encoded |
//! | 4 | CRC-32 (ISO-HDLC, the zlib/Ethernet one) of the bytes before it, little-endian |
//!
//! [`encode`] writes one frame into a caller's buffer; [`Decoder`] collects bytes into frames
//! and decodes them. Neither allocates nor panics: every malformed, truncated, oversized,
//! corrupted or foreign frame is a [`DecodeError`], and the decoder is ready for the next frame.

use serde::Serialize;
use serde::de::DeserializeOwned;

/// The protocol version, the first byte of every packet. A change of any message's layout (the
/// postcard encoding of [`crate::HostMessage`], [`crate::Report`] and every type they hold,
/// the core's included) must change it; `tests/golden.rs` holds the encoding of known messages
/// so such a change cannot slip through.
pub const VERSION: u8 = 5;

/// The longest packet (version, message and CRC, before COBS) either side sends or accepts,
/// bytes. The largest message, [`crate::Report::Telemetry`], takes at most 824 (every integer
/// at its widest, an IMU sample and a measurement; about 780 in practice).
pub const MAX_PACKET: usize = 1024;

/// The longest frame on the wire: [`MAX_PACKET`] after COBS, plus the delimiter, bytes.
pub const MAX_FRAME: usize = cobs::max_encoding_length(MAX_PACKET) + 1;

/// Bytes of the CRC at the end of a packet.
const CRC_LEN: usize = 4;

/// Why a message could not be framed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EncodeError {
    /// The message does not fit in [`MAX_PACKET`] bytes, or the output buffer is shorter than
    /// [`MAX_FRAME`].
    TooLong,
}

impl core::fmt::Display for EncodeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("message too long for one frame")
    }
}

/// Why a frame was rejected.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DecodeError {
    /// More than [`MAX_FRAME`] bytes came without a delimiter; they were dropped up to the next
    /// delimiter.
    TooLong,
    /// The bytes are not a COBS encoding.
    Cobs,
    /// The packet is shorter than a version byte and a CRC.
    TooShort,
    /// The CRC does not match: the frame was corrupted on the way.
    Crc,
    /// The packet is of another protocol version (the byte it carries).
    Version(u8),
    /// The CRC matches but the bytes are not a message of this version (or have bytes left
    /// over after it).
    Message,
}

impl core::fmt::Display for DecodeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            DecodeError::TooLong => write!(f, "frame longer than {MAX_FRAME} bytes"),
            DecodeError::Cobs => f.write_str("frame is not COBS-encoded"),
            DecodeError::TooShort => f.write_str("frame too short"),
            DecodeError::Crc => f.write_str("CRC mismatch"),
            DecodeError::Version(v) => {
                write!(f, "protocol version {v}, this side speaks {VERSION}")
            }
            DecodeError::Message => f.write_str("not a valid message"),
        }
    }
}

/// Encodes `message` as one frame (delimiter included) into `buf`, which must hold
/// [`MAX_FRAME`] bytes for any message; returns the frame.
pub fn encode<'a, M: Serialize>(message: &M, buf: &'a mut [u8]) -> Result<&'a [u8], EncodeError> {
    let mut packet = [0u8; MAX_PACKET];
    packet[0] = VERSION;
    let body_len = match packet.get_mut(1..MAX_PACKET - CRC_LEN) {
        Some(body) => postcard::to_slice(message, body)
            .map_err(|_| EncodeError::TooLong)?
            .len(),
        None => return Err(EncodeError::TooLong),
    };
    let crc_at = 1 + body_len;
    let crc = crc32fast::hash(packet.get(..crc_at).ok_or(EncodeError::TooLong)?);
    let packet = packet
        .get_mut(..crc_at + CRC_LEN)
        .ok_or(EncodeError::TooLong)?;
    if let Some(slot) = packet.get_mut(crc_at..) {
        slot.copy_from_slice(&crc.to_le_bytes());
    }
    let len = cobs::try_encode(packet, buf).map_err(|_| EncodeError::TooLong)?;
    *buf.get_mut(len).ok_or(EncodeError::TooLong)? = 0;
    buf.get(..=len).ok_or(EncodeError::TooLong)
}

/// Decodes one frame's bytes into a message. The frame's delimiter may end them (so
/// `decode(encode(..)?)` works); a zero byte anywhere else is [`DecodeError::Cobs`], never
/// the end of the frame with the rest ignored.
pub fn decode<M: DeserializeOwned>(frame: &[u8]) -> Result<M, DecodeError> {
    let frame = frame.strip_suffix(&[0]).unwrap_or(frame);
    if frame.contains(&0) {
        return Err(DecodeError::Cobs);
    }
    let mut packet = [0u8; MAX_FRAME];
    let buf = packet.get_mut(..frame.len()).ok_or(DecodeError::TooLong)?;
    buf.copy_from_slice(frame);
    decode_in_place(buf)
}

/// [`decode`] on a buffer it may overwrite.
fn decode_in_place<M: DeserializeOwned>(frame: &mut [u8]) -> Result<M, DecodeError> {
    if frame.is_empty() {
        return Err(DecodeError::TooShort);
    }
    let len = cobs::decode_in_place(frame).map_err(|_| DecodeError::Cobs)?;
    let packet = frame.get(..len).ok_or(DecodeError::Cobs)?;
    if packet.len() < 1 + CRC_LEN {
        return Err(DecodeError::TooShort);
    }
    let (checked, crc) = packet.split_at(packet.len() - CRC_LEN);
    let mut crc_bytes = [0u8; CRC_LEN];
    crc_bytes.copy_from_slice(crc);
    if crc32fast::hash(checked) != u32::from_le_bytes(crc_bytes) {
        return Err(DecodeError::Crc);
    }
    let (&version, body) = checked.split_first().ok_or(DecodeError::TooShort)?;
    if version != VERSION {
        return Err(DecodeError::Version(version));
    }
    match postcard::take_from_bytes::<M>(body) {
        Ok((message, [])) => Ok(message),
        _ => Err(DecodeError::Message),
    }
}

/// Collects received bytes into frames and decodes each, without allocation: feed it whatever
/// the port delivered, in pieces of any size.
///
/// ```
/// use quadwalk_link::{Decoder, HostMessage, MAX_FRAME, Request, encode};
///
/// let mut buf = [0u8; MAX_FRAME];
/// let ping = HostMessage { seq: 7, request: Request::Ping { host_time_us: 1_000 } };
/// let frame = encode(&ping, &mut buf).unwrap();
/// let mut decoder = Decoder::<HostMessage>::new();
/// let mut got = None;
/// decoder.feed(frame, |m| got = Some(m));
/// assert_eq!(got, Some(Ok(ping)));
/// ```
#[derive(Clone)]
pub struct Decoder<M> {
    buf: [u8; MAX_FRAME],
    len: usize,
    overflow: bool,
    message: core::marker::PhantomData<fn() -> M>,
}

impl<M: DeserializeOwned> Default for Decoder<M> {
    fn default() -> Self {
        Decoder::new()
    }
}

impl<M: DeserializeOwned> Decoder<M> {
    /// A decoder waiting for the first frame. Bytes before the first delimiter are taken as a
    /// frame too (and usually rejected): a receiver that starts mid-frame loses that one frame.
    pub const fn new() -> Decoder<M> {
        Decoder {
            buf: [0; MAX_FRAME],
            len: 0,
            overflow: false,
            message: core::marker::PhantomData,
        }
    }

    /// Adds one byte; at a delimiter returns the frame it ended, decoded or rejected. Empty
    /// frames (two delimiters in a row) are skipped silently: senders may use a delimiter to
    /// flush a receiver.
    pub fn push(&mut self, byte: u8) -> Option<Result<M, DecodeError>> {
        if byte != 0 {
            match self.buf.get_mut(self.len) {
                Some(slot) => {
                    *slot = byte;
                    self.len += 1;
                }
                None => self.overflow = true,
            }
            return None;
        }
        let len = core::mem::take(&mut self.len);
        if core::mem::take(&mut self.overflow) {
            return Some(Err(DecodeError::TooLong));
        }
        if len == 0 {
            return None;
        }
        Some(decode_in_place(self.buf.get_mut(..len)?))
    }

    /// Feeds `bytes`, calling `on_frame` with every frame they complete.
    pub fn feed(&mut self, bytes: &[u8], mut on_frame: impl FnMut(Result<M, DecodeError>)) {
        for &byte in bytes {
            if let Some(result) = self.push(byte) {
                on_frame(result);
            }
        }
    }

    /// Bytes of an unfinished frame held.
    pub fn pending(&self) -> usize {
        self.len
    }
}
