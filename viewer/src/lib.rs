//! # quadwalk-viewer — the motion core on the desktop
//!
//! A window that runs the very same `quadwalk-core` as the firmware, at the same fixed control
//! rate, steered from the keyboard, the HUD's sliders or a gamepad; headless script runs; log
//! replay. Every run is recorded to MCAP through `quadwalk-log`.
//!
//! ## Data flow
//! keys / sliders / gamepad → [`input::Controls`] → `Command` → [`sim::Sim`] (fixed-rate
//! accumulator, `Body::tick`) → `TickOutput` → {[`logio`] (MCAP), [`scene`] → [`batch::Batches`]
//! → [`render`] (wgpu), [`hud`] (egui)}. A replay swaps the first two for [`replay::Player`] over
//! ticks rebuilt from a log ([`logio::load_replay`]). Live mode (`--serial PORT`) swaps them for
//! [`remote::RobotSession`]: the command goes to the robot over [`link`], and the robot's own
//! ticks come back as telemetry.
//!
//! ## Layers
//! - **pure** (unit-tested without a GPU): [`script`] (TOML scripts, one-line errors with line
//!   numbers), [`input`] (keys → command), [`sim`], [`scene`] (body state → line and point
//!   batches in world coordinates), [`camera`], [`telemetry`], [`replay`], [`hud`] (egui only).
//! - **GPU**: [`render`] draws line and point batches and knows nothing of robots; [`gpu`] sets
//!   up devices, composes the 3D view and the HUD, reads offscreen targets back; [`still`]
//!   renders offscreen frames.
//! - **shells**: [`app`] (winit window), [`headless`] (scripts, offscreen benchmark), [`cli`].
//!
//! ## Units and frames
//! SI units; the world frame is REP-103 (+x forward, +y left, +z up, z = 0 on the ground),
//! `TickOutput::world_from_body` places the body in it. Colours are sRGB in `[0, 1]`, sizes on
//! screen in pixels.
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod app;
pub mod batch;
pub mod camera;
pub mod cli;
pub mod gpu;
pub mod headless;
pub mod hud;
pub mod input;
pub mod link;
pub mod logio;
pub mod remote;
pub mod render;
pub mod replay;
pub mod scene;
pub mod script;
pub mod sim;
pub mod still;
pub mod telemetry;
