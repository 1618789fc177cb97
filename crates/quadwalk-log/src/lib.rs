//! # quadwalk-log — an MCAP record of every joint command
//!
//! The [`Recorder`] writes one [MCAP](https://mcap.dev) file per run; the [`LogReader`] reads it
//! back as the crate's own serde types, and [`LogReader::recover`] reads what a crash left.
//! Foxglove opens the files as they are: the 3D panel loads `/robot_description` and animates it
//! from `/tf`, and every other channel plots by field name.
//!
//! ## Channels
//! Every message is JSON (`message_encoding: "json"`) with a JSON-Schema document as its schema
//! (`encoding: "jsonschema"`, the files in `schemas/`); the serde types in this crate are those
//! schemas. Log time = publish time = the caller's simulated or robot time, in nanoseconds.
//!
//! | topic | schema | when | message |
//! |---|---|---|---|
//! | `/joint_commands` | `quadwalk.JointCommands` | every tick | [`JointCommandsMsg`] |
//! | `/body_state` | `quadwalk.BodyState` | every tick | [`BodyStateMsg`] |
//! | `/tf` | `foxglove.FrameTransforms` | every tick | [`FrameTransformsMsg`] |
//! | `/command` | `quadwalk.Command` | every command received | [`CommandMsg`] |
//! | `/robot_description` | `std_msgs/String` | once, first | [`RobotDescriptionMsg`] |
//!
//! A metadata record named `robot` holds `name`, `calibration` (the TOML text) and
//! `software_version`.
//!
//! ## Units and frames
//! As in the core: metres, radians, seconds, m/s; servo degrees and PCA9685 ticks only in
//! `/joint_commands`. Joint `position` is the commanded angle after the limits (0 = leg straight
//! down). Foot positions and the COM are in the body frame (`base_link`: REP-103, +x forward, +y
//! left, +z up); the support polygon and the compensation are in the footprint frame (on the
//! ground under the body's neutral position). `/tf` holds `world → base_link`
//! ([`quadwalk_core::TickOutput::world_from_body`]) and, per leg, `base_link → {leg}_coax_link →
//! {leg}_femur_link → {leg}_tibia_link → {leg}_foot` at the commanded angles
//! ([`quadwalk_core::leg::link_transforms`]), the URDF's chain.
//!
//! `/robot_description` is `{ "data": "<urdf>" }` with the schema name `std_msgs/String`:
//! Foxglove's 3D panel reads the `data` field of whatever arrives on that topic, and lists
//! `std_msgs/String` topics as URDF sources.
//!
//! ## Precision
//! `/joint_commands` is exact: every `f32` is written in its shortest round-trip form and reads
//! back bit for bit. `/body_state` and `/tf` are rounded to 1 µm and 1e-6 by the message
//! constructors ([`BodyStateMsg::from_tick`], [`FrameTransformsMsg::from_tick`]), so what the
//! reader returns equals what those constructors give.
//!
//! ## Crash safety
//! Chunks are zstd-compressed and closed (written and handed to the operating system) at least
//! once per second of recorded time, always between two ticks, so a crash loses at most the
//! last second (plus what the writer thread had not written yet: nothing unless the disk is
//! slower than the log); [`LogReader::recover`] reads every complete chunk.
//! [`Recorder::finish`] writes the summary; it is idempotent and also runs on drop.
//!
//! ## Cost
//! The calling thread writes each tick's three messages straight into a reused batch buffer:
//! the bytes serde_json writes for the message types, without building them, the constant text
//! (keys, names, link translations, the feet's rotation) prepared when the recorder is created,
//! nothing allocated per tick. A writer thread compresses and writes, so the control loop does
//! not wait for the disk. `cargo bench -p quadwalk-log --bench record` measures the CPU time
//! per tick of both threads, the file size per hour and the size of each channel.
//!
//! ## Example
//! ```no_run
//! use quadwalk_core::{Body, Command, RobotConfig};
//! use quadwalk_log::{LogReader, Recorder, RobotInfo};
//!
//! let robot = RobotInfo {
//!     name: "quadwalk",
//!     urdf: "<robot name=\"quadwalk\"/>",
//!     calibration: "",
//!     software_version: env!("CARGO_PKG_VERSION"),
//! };
//! let mut body = Body::new(RobotConfig::SEED).expect("valid config");
//! let mut rec = Recorder::create("run.mcap", &robot, &RobotConfig::SEED)?;
//! rec.record_command(0, &Command::STAND)?;
//! for tick in 1..=100u64 {
//!     rec.record_tick(tick * 10_000_000, &body.tick(0.01, &Command::STAND))?;
//! }
//! rec.finish()?;
//!
//! let log = LogReader::open("run.mcap")?; // LogReader::recover after a crash
//! for tick in log.ticks() {
//!     let tick = tick?;
//!     println!("{} ns: {:?}", tick.time_ns, tick.joint_commands.joints[0]);
//! }
//! # Ok::<(), quadwalk_log::LogError>(())
//! ```
#![deny(missing_docs)]
#![forbid(unsafe_code)]

mod encode;
mod error;
mod json;
mod messages;
mod reader;
mod recorder;
pub mod schemas;

pub use error::LogError;
pub use messages::{
    BODY_FRAME, BodyStateMsg, CommandMsg, FootMsg, FrameTransformMsg, FrameTransformsMsg,
    JointCommandsMsg, JointMsg, PoseMsg, QuaternionMsg, RobotDescriptionMsg, SteeringMsg,
    TRANSFORMS_PER_TICK, TimeMsg, Vector3Msg, WORLD_FRAME, mode_name,
};
pub use reader::{ChannelSummary, LogReader, Messages, RobotMeta, TickRecord, Ticks, Timed};
pub use recorder::{Recorder, RecorderOptions, RobotInfo};
