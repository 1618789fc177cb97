//! The renderer: wgpu devices, line and point batches, the orbit camera, offscreen targets and
//! the composition of the 3D view with an egui layer. It knows world coordinates, a camera and
//! pixels, and nothing of robots: what to draw comes in as [`batch::Batches`] built by
//! `ui::scene`. (As rerun's `re_renderer`: nothing here depends on the rest of the viewer.)

pub mod batch;
pub mod camera;
pub mod gpu;
pub mod lines;
