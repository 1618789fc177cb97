//! Offscreen frames: the scene (and optionally the HUD) rendered into a texture and read back,
//! for `--screenshot`, `--bench-frames` and the GPU tests. No window, no display server.

use crate::Error;
use crate::render::batch::Batches;
use crate::render::camera::OrbitCamera;
use crate::render::gpu::{
    FrameRenderer, Gpu, GpuError, HudCache, HudFrame, OFFSCREEN_FORMAT, Offscreen,
};
use crate::ui::hud::{self, HudInfo};
use crate::ui::scene::{self, BodyView, SceneOptions, Trails, color};
use quadwalk_core::{TickOutput, Vector3};

/// The camera a still uses: the default orbit, aimed at the body.
pub fn camera_for(out: &TickOutput) -> OrbitCamera {
    let p = out.world_from_body.translation.vector;
    OrbitCamera {
        target: Vector3::new(p.x, p.y, 0.09),
        ..OrbitCamera::default()
    }
}

/// Renders offscreen frames of one size.
pub struct StillRenderer {
    gpu: Gpu,
    frame: FrameRenderer,
    target: Offscreen,
    egui: egui::Context,
    batches: Batches,
    frames: u64,
    hud_cpu_ms: f64,
    hud_cache: HudCache,
}

impl StillRenderer {
    /// A headless GPU and a `width` × `height` target.
    pub fn new(width: u32, height: u32) -> Result<StillRenderer, GpuError> {
        let gpu = Gpu::headless()?;
        let target = Offscreen::new(&gpu, width, height)?;
        let frame = FrameRenderer::new(&gpu, OFFSCREEN_FORMAT);
        Ok(StillRenderer {
            gpu,
            frame,
            target,
            egui: egui::Context::default(),
            batches: Batches::default(),
            frames: 0,
            hud_cpu_ms: 0.0,
            hud_cache: HudCache::default(),
        })
    }

    /// The GPU, for reports.
    pub fn gpu(&self) -> &Gpu {
        &self.gpu
    }

    /// Width and height, pixels.
    pub fn size(&self) -> [u32; 2] {
        self.target.size()
    }

    /// Renders one frame of `out` seen by `camera`, with the HUD when `hud` is given (the 3D
    /// view then fills the rectangle the HUD leaves). Returns the 3D viewport `[x, y, w, h]`.
    pub fn render(
        &mut self,
        out: &TickOutput,
        trails: &Trails,
        camera: &OrbitCamera,
        hud: Option<&HudInfo<'_>>,
    ) -> [f32; 4] {
        self.render_with(out, trails, camera, hud, true)
    }

    /// [`StillRenderer::render`], reusing the HUD as last rendered unless `refresh_hud` (the
    /// window's policy: the HUD is redrawn at a lower rate than the scene).
    pub fn render_with(
        &mut self,
        out: &TickOutput,
        trails: &Trails,
        camera: &OrbitCamera,
        hud: Option<&HudInfo<'_>>,
        refresh_hud: bool,
    ) -> [f32; 4] {
        let [w, h] = self.target.size();
        let view = BodyView::from(out);
        scene::build(&view, trails, &SceneOptions::default(), &mut self.batches);
        self.frames += 1;
        let mut viewport = [0.0, 0.0, w as f32, h as f32];
        let hud_started = std::time::Instant::now();
        let reuse = self.hud_cache.reusable(hud.is_some(), refresh_hud);
        let hud = if reuse.is_some() { None } else { hud };
        let mut hud_frame = hud.map(|info| {
            let time = self.frames as f64 / 60.0;
            let (result, full) = hud::run(
                &self.egui,
                hud::offscreen_input(w, h, time),
                info,
                &mut |_: &mut egui::Ui| {},
            );
            viewport = result.scene_rect;
            HudFrame {
                primitives: self.egui.tessellate(full.shapes, full.pixels_per_point),
                textures: full.textures_delta,
                pixels_per_point: full.pixels_per_point,
            }
        });
        self.hud_cpu_ms = hud_started.elapsed().as_secs_f64() * 1e3;
        if hud_frame.is_some() {
            self.hud_cache.rendered(viewport);
        }
        if let Some(v) = reuse {
            viewport = v;
        }
        let draw = HudCache::draw(hud_frame.as_mut(), reuse);
        self.frame.render(
            &self.gpu,
            self.target.view(),
            [w, h],
            color::BACKGROUND,
            &self.batches,
            camera,
            viewport,
            draw,
        );
        viewport
    }

    /// CPU time of the last frame's HUD (egui layout and tessellation), milliseconds.
    pub fn hud_cpu_ms(&self) -> f64 {
        self.hud_cpu_ms
    }

    /// Reads the last frame back.
    pub fn read(&self) -> Result<image::RgbaImage, GpuError> {
        self.target.read(&self.gpu)
    }
}

/// Writes `image` as PNG at `path`.
pub fn save_png(image: &image::RgbaImage, path: &std::path::Path) -> Result<(), Error> {
    image
        .save_with_format(path, image::ImageFormat::Png)
        .map_err(|source| Error::Png {
            path: path.to_owned(),
            source,
        })
}

/// Renders a still of `out` to a PNG (with the HUD unless `hud` is `None`).
pub fn screenshot(
    path: &std::path::Path,
    size: [u32; 2],
    out: &TickOutput,
    trails: &Trails,
    hud: Option<&HudInfo<'_>>,
) -> Result<(), Error> {
    let mut r = StillRenderer::new(size[0], size[1])?;
    let camera = camera_for(out);
    // egui needs a pass or two to settle its layout: render twice, keep the last.
    for _ in 0..2 {
        r.render(out, trails, &camera, hud);
    }
    save_png(&r.read()?, path)
}
