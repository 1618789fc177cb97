//! # quadwalk-viewer — the motion core on the desktop
//!
//! A window that runs the very same `quadwalk-core` as the firmware, at the same fixed control
//! rate, steered from the keyboard, the HUD's sliders or a gamepad; headless script runs; log
//! replay. Every run is recorded to MCAP through `quadwalk-log`.
//!
//! ## Data flow
//! keys / sliders / gamepad → [`ui::input::Controls`] → `Command` → a source: the kinematic
//! simulation [`sources::sim::Sim`] (fixed-rate accumulator, `Body::tick`), a log's ticks in
//! [`sources::replay::Player`], or a robot over the link, [`sources::robot::RobotSession`]
//! (the command goes to the robot, its own ticks come back as telemetry) → `TickOutput` →
//! {[`logio`] (MCAP), [`ui::scene`] → [`render::batch::Batches`] → [`render`] (wgpu),
//! [`ui::hud`] (egui)}.
//!
//! ## Layers
//! Dependencies point down this list and never up:
//! - **shells**: [`app`] (winit window), [`headless`] (scripts, offscreen benchmark), [`cli`].
//! - [`sources`]: where ticks come from; [`script`] (TOML scripts, one-line errors with line
//!   numbers) and [`logio`] (the log sessions) beside them.
//! - [`ui`]: the HUD, input mapping, the scene adapter, stills.
//! - [`render`]: wgpu; knows nothing of robots.
//!
//! ## Units and frames
//! SI units; the world frame is REP-103 (+x forward, +y left, +z up, z = 0 on the ground),
//! `TickOutput::world_from_body` places the body in it. Colours are sRGB in `[0, 1]`, sizes on
//! screen in pixels.
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod app;
pub mod cli;
mod error;
pub mod headless;
pub mod logio;
pub mod render;
pub mod script;
pub mod sources;
pub mod ui;

pub use error::{Error, RobotError};
