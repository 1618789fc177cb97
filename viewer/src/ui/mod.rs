//! What the operator sees and does: the egui HUD, the keyboard and gamepad mapping, the scene
//! (the robot's state turned into line and point batches for `render`), the HUD's plot history
//! and offscreen stills. Pure where it can be (everything but `still` runs without a GPU).

pub mod hud;
pub mod input;
pub mod scene;
pub mod still;
pub mod telemetry;
