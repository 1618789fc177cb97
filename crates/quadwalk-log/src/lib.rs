//! # quadwalk-log — an MCAP record of every joint command
//!
//! The [`Recorder`] writes one [MCAP](https://mcap.dev) file per run; the [`LogReader`] reads it
//! back as the log's protobuf messages, and [`LogReader::recover`] reads what a crash left.
//! Foxglove, Rerun and the Python `mcap` package open the files as they are: every channel is
//! protobuf with a `FileDescriptorSet` schema, Foxglove's own `foxglove.FrameTransforms` for
//! `/tf` and `/tf_static`, quadwalk's `.proto` files (in `proto/quadwalk/`, the contract,
//! [`LOG_VERSION`]) for the rest; but the URDF, which is ROS 2's `std_msgs/msg/String`, the one
//! form both Foxglove and Rerun draw.
//!
//! ## Channels
//! Log time = publish time = the caller's simulated or robot time, in nanoseconds.
//!
//! | topic | schema | when | message |
//! |---|---|---|---|
//! | `/joint_commands` | `quadwalk.JointCommands` | every tick | [`proto::JointCommands`] |
//! | `/body_state` | `quadwalk.BodyState` | every tick | [`proto::BodyState`] |
//! | `/tf` | `foxglove.FrameTransforms` | every tick | `world → base_link` and the 12 moving links |
//! | `/tf_static` | `foxglove.FrameTransforms` | once, first | the 4 feet, fixed to their tibias |
//! | `/command` | `quadwalk.Command` | every command received | [`proto::Command`] |
//! | `/events` | `foxglove.Log` | every event ([`Recorder::record_event`]) | a reset, a lost link, a fault |
//! | `/robot_description` | `std_msgs/msg/String` (ROS 2, CDR) | once, first | [`RobotDescription`] |
//! | `/imu` | `quadwalk.ImuSample` | every IMU sample, every change of the IMU's status ([`Recorder::record_imu`]) | [`proto::ImuSample`] |
//!
//! Runs on the physics add `/physics/state` and `/physics/verdict` ([`RecorderOptions::physics`]).
//!
//! A metadata record named `robot` holds `name`, `calibration` (the TOML text),
//! `software_version` and `log_version`.
//!
//! ## Units and frames
//! As in the core: metres, radians, seconds, m/s; servo degrees and PCA9685 ticks only in
//! `/joint_commands`. Joint `position` is the commanded angle after the limits (0 = leg straight
//! down). Foot positions and the COM are in the body frame (`base_link`: REP-103, +x forward, +y
//! left, +z up); the support polygon and the compensation are in the footprint frame (on the
//! ground under the body's neutral position). `/tf` holds `world → base_link`
//! ([`quadwalk_core::TickOutput::world_from_body`]) and, per leg, `base_link → {leg}_coax_link →
//! {leg}_femur_link → {leg}_tibia_link` at the commanded angles; `/tf_static` holds
//! `{leg}_tibia_link → {leg}_foot` ([`quadwalk_core::leg::link_transforms`], the URDF's chain).
//!
//! ## Precision
//! `/joint_commands` is exact: every value is the core's `f32`, bit for bit. `/body_state` and
//! `/tf` are rounded to multiples of 2⁻²⁰ ([`quantize`]: 0.95 µm, 0.95e-6), far below anything
//! the robot can do, which zstd compresses better (`double`s in Foxglove's messages are these
//! `f32`s exactly).
//!
//! ## Old logs
//! Logs of version 1 (JSON, before [`LOG_VERSION`] 2) read into the same messages, and so do
//! those of versions 2 and 3 (no `/imu`; no `attitude` nor `levelling` in `/body_state`); a log
//! of a later version is refused with a message that names its version.
//!
//! ## Crash safety
//! Chunks are zstd-compressed and closed (written and handed to the operating system) at least
//! once per second of recorded time, always between two ticks, so a crash loses at most the
//! last second (plus what the writer thread had not written yet: nothing unless the disk is
//! slower than the log); [`LogReader::recover`] reads every complete chunk.
//! [`Recorder::finish`] writes the summary; it is idempotent and also runs on drop.
//!
//! ## Cost
//! The calling thread fills each tick's messages in place ([`TickMessages`], nothing allocated
//! per tick) and encodes them with prost into a reused batch buffer; a writer thread compresses
//! and writes, so the control loop does not wait for the disk. `cargo bench -p quadwalk-log
//! --bench record` measures the CPU time per message, the file size per hour and the size of
//! each channel.
//!
//! ## Live
//! With the feature `live`, `live::LiveServer` serves the same channels over Foxglove's
//! WebSocket protocol while a run goes on.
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

pub mod channels;
mod encode;
mod error;
#[cfg(feature = "live")]
pub mod live;
pub mod proto;
mod reader;
mod recorder;
pub mod robot_description;
mod v1;

pub use channels::LOG_VERSION;
pub use encode::{
    BODY_FRAME, EventLevel, ImuRecord, STATIC_TRANSFORMS, TRANSFORMS_PER_TICK, TickMessages,
    WORLD_FRAME, event, mode_name, quantize, timestamp,
};
pub use error::LogError;
pub use foxglove::messages::FrameTransforms;
pub use reader::{
    ChannelSummary, LogMessage, LogReader, Messages, RobotMeta, TickRecord, Ticks, Timed,
};
pub use recorder::{Recorder, RecorderOptions, RobotInfo};
pub use robot_description::RobotDescription;
