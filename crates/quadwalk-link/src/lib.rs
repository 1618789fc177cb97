//! # quadwalk-link — the host↔robot link
//!
//! The messages the viewer (or any host) and the robot exchange over USB serial, and their
//! framing. `no_std`, allocation-free and panic-free; the firmware and the host use this very
//! crate, so the two ends cannot drift apart.
//!
//! - **Host → robot**: [`HostMessage`] — a sequence number and a [`Request`]: ping, the
//!   [`quadwalk_core::Command`] (steering, posture, gait and mode in one, optionally at an exact
//!   control step), arm/disarm and a body reset ([`Action`]), the telemetry rate, and
//!   single-servo calibration moves.
//! - **Robot → host**: [`Report`] — acknowledgements with the control step a request took
//!   effect at, rejections with the reason, pongs, events (ready, watchdog, faults …) and
//!   [`Telemetry`]: one control step's whole [`quadwalk_core::TickOutput`] (every joint
//!   command, the feet, COM, support polygon, margin and pose), bit for bit what the robot ran,
//!   with the reset reason and the servo bus's counters.
//! - **Framing** ([`frame`]): `COBS(version ‖ postcard(message) ‖ CRC-32) 0x00`. A [`Decoder`]
//!   takes bytes in pieces of any size and never accepts a corrupt frame: COBS makes the
//!   delimiter unambiguous, the CRC-32 catches corruption, the version byte catches a peer of
//!   another protocol version, and postcard must consume the packet exactly.
//!
//! ```
//! use quadwalk_core::Command;
//! use quadwalk_link::{Decoder, HostMessage, MAX_FRAME, Request, encode};
//!
//! let message = HostMessage {
//!     seq: 1,
//!     request: Request::Command { command: Command::STAND, at_step: None },
//! };
//! let mut buf = [0u8; MAX_FRAME];
//! let frame = encode(&message, &mut buf)?;
//! assert_eq!(frame.last(), Some(&0)); // the delimiter
//!
//! let mut decoder = Decoder::<HostMessage>::new();
//! decoder.feed(frame, |decoded| assert_eq!(decoded, Ok(message)));
//! # Ok::<(), quadwalk_link::EncodeError>(())
//! ```
#![no_std]
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod frame;
#[doc(hidden)]
pub mod fuzzing;
mod message;

pub use frame::{
    DecodeError, Decoder, EncodeError, MAX_FRAME, MAX_PACKET, VERSION, decode, encode,
};
pub use message::{
    Action, BusCounters, BusError, BusOp, Event, Fault, HostMessage, ImuError, ImuSample,
    ImuStatus, Phase, Rejection, Report, Request, ResetReason, SCHEDULE_LEN, Telemetry,
};
