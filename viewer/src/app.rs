//! The window: winit's `ApplicationHandler`, a wgpu surface, egui for the HUD, over one
//! [`Source`] of ticks (the kinematic simulation steered live, a replay, a robot). The window
//! owns the camera, the trails and plots, the HUD's redraw policy and the keys every mode
//! shares (Esc, Tab, L); the source owns everything else.

use crate::Error;
use crate::render::batch::Batches;
use crate::render::camera::OrbitCamera;
use crate::render::gpu::{FrameRenderer, Gpu, HUD_REFRESH_HZ, HudCache, HudFrame};
use crate::sources::{Source, TickSink};
use crate::ui::hud::{self, HudInfo};
use crate::ui::input::{Action, key_from_winit};
use crate::ui::scene::{self, BodyView, SceneOptions, Trails, color};
use crate::ui::telemetry::History;
use quadwalk_core::TickOutput;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::PhysicalKey;
use winit::window::{Window, WindowId};

/// The window.
#[derive(Debug, thiserror::Error)]
pub enum WindowError {
    /// No display, or the event loop failed.
    #[error("cannot open a window: {0}")]
    EventLoop(#[from] winit::error::EventLoopError),
    /// The window could not be created.
    #[error("cannot create the window: {0}")]
    Create(#[from] winit::error::OsError),
    /// Its surface could not be created.
    #[error("cannot create the window's surface: {0}")]
    Surface(#[from] wgpu::CreateSurfaceError),
    /// The surface supports no colour format.
    #[error("the window's surface supports no format")]
    NoFormat,
    /// The surface failed validation.
    #[error("the window's surface failed validation")]
    Validation,
}

/// Window options.
pub struct WindowOptions {
    /// Initial size, pixels.
    pub size: [u32; 2],
    /// Print frame-time statistics after this many frames, then quit.
    pub bench_frames: Option<u32>,
    /// Quit after this much wall time (tests and screenshots).
    pub exit_after: Option<Duration>,
    /// Set by Ctrl-C.
    pub stop: &'static AtomicBool,
    /// Start with the HUD hidden (Tab shows it).
    pub no_hud: bool,
}

struct Gfx {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    gpu: Gpu,
    frame: FrameRenderer,
    egui: egui_winit::State,
}

/// What the window keeps of the ticks it was handed: the feet's trails and the plots.
struct Seen {
    trails: Trails,
    history: History,
}

impl TickSink for Seen {
    fn tick(&mut self, time_s: f64, out: &TickOutput) {
        self.trails.push(&BodyView::from(out));
        self.history.push(time_s, out);
    }

    fn reset(&mut self) {
        self.trails.clear();
        self.history.clear();
    }
}

struct App {
    source: Box<dyn Source>,
    options: WindowOptions,
    gfx: Option<Gfx>,
    error: Option<Error>,
    camera: OrbitCamera,
    seen: Seen,
    batches: Batches,
    last_frame: Option<Instant>,
    started: Instant,
    fps: f32,
    frame_ms: Vec<f64>,
    cursor: Option<(f64, f64)>,
    dragging: Option<MouseButton>,
    gpu_name: String,
    #[cfg(feature = "gamepad")]
    gamepad: Option<gilrs::Gilrs>,
    report: Option<String>,
    hud_visible: bool,
    /// When the HUD was last redrawn (its refresh is due [`HUD_REFRESH_HZ`] after).
    hud_drawn: Option<Instant>,
    /// The HUD as last rendered.
    hud_cache: HudCache,
    /// An input event asks for a HUD redraw.
    hud_dirty: bool,
    /// `QUADWALK_HUD_WIDGETS`: where each HUD pass writes its widgets (tests click by name).
    widgets_to: Option<std::path::PathBuf>,
}

/// The environment variable naming a file where every HUD pass writes the HUD's widgets, one
/// per line: `role x0 y0 x1 y1 name`, in window pixels, from egui's accessibility tree. It lets
/// a test (or a screen-reader-less user) find a button by its name and click it.
pub const WIDGETS_ENV: &str = "QUADWALK_HUD_WIDGETS";

/// Writes the widgets of one HUD pass to `path` (whole: a reader never sees half a pass).
fn write_widgets(
    path: &std::path::Path,
    tree: &egui::accesskit::TreeUpdate,
    pixels_per_point: f32,
) -> Result<(), Error> {
    use std::fmt::Write as _;
    let mut text = String::new();
    let ppp = f64::from(pixels_per_point);
    for (_, node) in &tree.nodes {
        let number = node.numeric_value().map(|v| format!("{v}"));
        let name = node.label().or(node.value()).or(number.as_deref());
        let (Some(name), Some(b)) = (name, node.bounds()) else {
            continue;
        };
        let _ = writeln!(
            text,
            "{:?} {:.0} {:.0} {:.0} {:.0} {}",
            node.role(),
            b.x0 * ppp,
            b.y0 * ppp,
            b.x1 * ppp,
            b.y1 * ppp,
            name.replace('\n', " ")
        );
    }
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, text)
        .and_then(|()| std::fs::rename(&tmp, path))
        .map_err(|source| Error::File {
            path: path.to_owned(),
            action: "write the HUD's widgets",
            source,
        })
}

/// Runs the window until Esc, close or Ctrl-C. Returns the benchmark report, if one was asked.
pub fn run(source: Box<dyn Source>, options: WindowOptions) -> Result<Option<String>, Error> {
    let event_loop = EventLoop::new().map_err(WindowError::from)?;
    event_loop.set_control_flow(ControlFlow::Poll);
    let mut app = App {
        source,
        options,
        gfx: None,
        error: None,
        camera: OrbitCamera::default(),
        seen: Seen {
            trails: Trails::new(400),
            history: History::new(10.0),
        },
        batches: Batches::default(),
        last_frame: None,
        started: Instant::now(),
        fps: 0.0,
        frame_ms: Vec::new(),
        cursor: None,
        dragging: None,
        gpu_name: String::new(),
        #[cfg(feature = "gamepad")]
        gamepad: match gilrs::Gilrs::new() {
            Ok(g) => Some(g),
            Err(e) => {
                eprintln!("quadwalk-viewer: no gamepad input ({e})");
                None
            }
        },
        report: None,
        hud_visible: true,
        hud_drawn: None,
        hud_cache: HudCache::default(),
        hud_dirty: true,
        widgets_to: std::env::var_os(WIDGETS_ENV).map(std::path::PathBuf::from),
    };
    app.hud_visible = !app.options.no_hud;
    // Logging is on from the start unless --no-log.
    if let Some(log) = app.source.log()
        && log.autostart()
    {
        log.start()?;
    }
    event_loop.run_app(&mut app).map_err(WindowError::from)?;
    app.source.close();
    if let Some(log) = app.source.log() {
        log.stop()?;
    }
    match app.error {
        Some(e) => Err(e),
        None => Ok(app.report),
    }
}

fn pick_format(caps: &wgpu::SurfaceCapabilities) -> Option<wgpu::TextureFormat> {
    caps.formats
        .iter()
        .copied()
        .find(|f| !f.is_srgb())
        .or_else(|| caps.formats.first().copied())
}

impl App {
    fn init(&mut self, event_loop: &ActiveEventLoop) -> Result<(), Error> {
        let title = self.source.title();
        let [w, h] = self.options.size;
        let attrs = Window::default_attributes()
            .with_title(title)
            .with_inner_size(winit::dpi::PhysicalSize::new(w, h));
        let window = Arc::new(event_loop.create_window(attrs).map_err(WindowError::from)?);
        let instance = wgpu::Instance::new(
            wgpu::InstanceDescriptor::new_with_display_handle(Box::new(
                event_loop.owned_display_handle(),
            ))
            .with_env(),
        );
        let surface = instance
            .create_surface(Arc::clone(&window))
            .map_err(WindowError::from)?;
        let gpu = Gpu::new(instance, Some(&surface))?;
        let caps = surface.get_capabilities(&gpu.adapter);
        let format = pick_format(&caps).ok_or(WindowError::NoFormat)?;
        let size = window.inner_size();
        let present_mode = if self.options.bench_frames.is_some() {
            wgpu::PresentMode::AutoNoVsync
        } else {
            wgpu::PresentMode::AutoVsync
        };
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            format,
            width: size.width.max(1),
            height: size.height.max(1),
            present_mode,
            desired_maximum_frame_latency: 2,
            alpha_mode: caps
                .alpha_modes
                .first()
                .copied()
                .unwrap_or(wgpu::CompositeAlphaMode::Auto),
            view_formats: vec![],
            color_space: wgpu::SurfaceColorSpace::Auto,
        };
        surface.configure(&gpu.device, &config);
        let frame = FrameRenderer::new(&gpu, format);
        let ctx = egui::Context::default();
        let max_side = gpu.device.limits().max_texture_dimension_2d as usize;
        let egui = egui_winit::State::new(
            ctx,
            egui::ViewportId::ROOT,
            &window,
            Some(window.scale_factor() as f32),
            None,
            Some(max_side),
        );
        if self.widgets_to.is_some() {
            egui.egui_ctx().enable_accesskit();
        }
        self.gpu_name = gpu.describe();
        self.gfx = Some(Gfx {
            window,
            surface,
            config,
            gpu,
            frame,
            egui,
        });
        Ok(())
    }

    fn fail(&mut self, event_loop: &ActiveEventLoop, e: Error) {
        self.error.get_or_insert(e);
        event_loop.exit();
    }

    fn key(&mut self, event_loop: &ActiveEventLoop, code: winit::keyboard::KeyCode, pressed: bool) {
        let Some(key) = key_from_winit(code) else {
            return;
        };
        match self.source.key(key, pressed) {
            Some(Action::Quit) => event_loop.exit(),
            Some(Action::ToggleHud) => self.hud_visible = !self.hud_visible,
            Some(Action::Restart) => self.seen.reset(),
            Some(Action::ToggleLog) => {
                if let Some(Err(e)) = self.source.log().map(|log| log.toggle()) {
                    self.fail(event_loop, e);
                }
            }
            None => {}
        }
    }

    #[cfg(feature = "gamepad")]
    fn poll_gamepad(&mut self) {
        use gilrs::{Axis, Button, EventType};
        let Some(g) = self.gamepad.as_mut() else {
            return;
        };
        let Some(controls) = self.source.controls() else {
            while g.next_event().is_some() {}
            return;
        };
        while let Some(ev) = g.next_event() {
            if let EventType::ButtonPressed(b, _) = ev.event {
                let key = match b {
                    Button::South => Some(crate::ui::input::Key::Space),
                    Button::East => Some(crate::ui::input::Key::H),
                    Button::North => Some(crate::ui::input::Key::L),
                    _ => None,
                };
                if let Some(k) = key {
                    let _ = controls.key(k, true);
                }
            }
        }
        if let Some((_, pad)) = g.gamepads().next() {
            let v = |a: Axis| pad.axis_data(a).map_or(0.0, |d| d.value());
            controls.gamepad_axes(
                v(Axis::LeftStickX),
                v(Axis::LeftStickY),
                v(Axis::RightStickX),
                v(Axis::RightStickY),
            );
        }
    }

    /// Advances the source by `dt` of wall time; returns the tick to show.
    fn advance(&mut self, dt: f64) -> Result<TickOutput, Error> {
        #[cfg(feature = "gamepad")]
        self.poll_gamepad();
        self.source.advance(dt, &mut self.seen)?;
        Ok(*self.source.current())
    }

    fn redraw(&mut self, event_loop: &ActiveEventLoop) -> Result<(), Error> {
        let now = Instant::now();
        let dt = self
            .last_frame
            .map_or(0.0, |t| now.duration_since(t).as_secs_f64());
        self.last_frame = Some(now);
        if dt > 0.0 {
            let inst = 1.0 / dt as f32;
            self.fps = if self.fps == 0.0 {
                inst
            } else {
                self.fps * 0.9 + inst * 0.1
            };
            self.frame_ms.push(dt * 1e3);
        }
        let out = self.advance(dt)?;

        // Keep the body in view: the camera's target follows it on the ground (the true one on
        // the physics).
        let p = self
            .source
            .physical()
            .map_or(out.world_from_body, |t| t.world_from_body)
            .translation
            .vector;
        let follow = (dt as f32 * 3.0).min(1.0);
        self.camera.target.x += (p.x - self.camera.target.x) * follow;
        self.camera.target.y += (p.y - self.camera.target.y) * follow;

        let Some(gfx) = self.gfx.as_mut() else {
            return Ok(());
        };
        let texture = match gfx.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t)
            | wgpu::CurrentSurfaceTexture::Suboptimal(t) => t,
            wgpu::CurrentSurfaceTexture::Timeout | wgpu::CurrentSurfaceTexture::Occluded => {
                return Ok(());
            }
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                gfx.surface.configure(&gfx.gpu.device, &gfx.config);
                return Ok(());
            }
            wgpu::CurrentSurfaceTexture::Validation => {
                return Err(WindowError::Validation.into());
            }
        };
        let status = self.source.status();
        let loggable = self.source.log().is_some();
        let info = HudInfo {
            out: &out,
            time_s: status.time_s,
            rate_hz: status.rate_hz,
            fps: self.fps,
            log: &status.log,
            source: &status.name,
            gpu: &self.gpu_name,
            history: &self.seen.history,
            mode: status.mode.as_deref(),
            loggable,
            keys: self.source.keys(),
        };
        let full_viewport = [0.0, 0.0, gfx.config.width as f32, gfx.config.height as f32];
        let due = self.hud_dirty
            || self
                .hud_drawn
                .is_none_or(|t| now.duration_since(t).as_secs_f64() >= 1.0 / HUD_REFRESH_HZ);
        let cached = self.hud_cache.reusable(self.hud_visible, due);
        let (viewport, mut hud_frame) = if let Some(v) = cached {
            (v, None)
        } else if self.hud_visible {
            // egui-winit gathers every event since the last HUD pass: none is lost between
            // passes. The keyboard belongs to the robot (see `hud::pointer_input`).
            let raw = hud::pointer_input(gfx.egui.take_egui_input(&gfx.window));
            self.hud_dirty = false;
            let ctx = gfx.egui.egui_ctx().clone();
            let source = &mut self.source;
            let (result, mut full) = hud::run(&ctx, raw, &info, &mut |ui| source.panel(ui));
            let ppp = full.pixels_per_point;
            if let (Some(path), Some(tree)) = (
                self.widgets_to.as_deref(),
                full.platform_output.accesskit_update.take(),
            ) {
                write_widgets(path, &tree, ppp)?;
            }
            // egui asks for another pass at once after a click or during an animation.
            self.hud_dirty |= full
                .viewport_output
                .get(&egui::ViewportId::ROOT)
                .is_some_and(|v| v.repaint_delay.is_zero());
            gfx.egui
                .handle_platform_output(&gfx.window, full.platform_output);
            let hud_frame = HudFrame {
                primitives: ctx.tessellate(full.shapes, ppp),
                textures: full.textures_delta,
                pixels_per_point: ppp,
            };
            if result.toggle_log
                && let Some(log) = self.source.log()
            {
                log.toggle()?;
            }
            let viewport = result.scene_rect.map(|v| v * ppp);
            self.hud_drawn = Some(now);
            self.hud_cache.rendered(viewport);
            (viewport, Some(hud_frame))
        } else {
            // Hidden: what egui gathered is of no use.
            drop(gfx.egui.take_egui_input(&gfx.window));
            (full_viewport, None)
        };

        let physical = self.source.physical();
        scene::build(
            &BodyView::from(&out),
            &self.seen.trails,
            &SceneOptions {
                ghost: physical.is_some(),
                ..SceneOptions::default()
            },
            &mut self.batches,
        );
        if let Some(body) = physical {
            scene::true_body(body, &mut self.batches);
        }
        let view = texture
            .texture
            .create_view(&wgpu::TextureViewDescriptor::default());
        gfx.frame.render(
            &gfx.gpu,
            &view,
            [gfx.config.width, gfx.config.height],
            color::BACKGROUND,
            &self.batches,
            &self.camera,
            viewport,
            HudCache::draw(hud_frame.as_mut(), cached),
        );
        gfx.window.pre_present_notify();
        gfx.gpu.queue.present(texture);

        if let Some(n) = self.options.bench_frames {
            // The first frames compile shaders and fill caches: skip 10.
            let skip = 10;
            if self.frame_ms.len() >= n as usize + skip {
                let mut samples = self.frame_ms[skip..].to_vec();
                let med = crate::headless::median(&mut samples);
                self.report = Some(format!(
                    "windowed {}x{}: {} frames, median frame time {med:.2} ms = {:.1} fps on {}",
                    gfx.config.width,
                    gfx.config.height,
                    samples.len(),
                    1e3 / med.max(1e-9),
                    self.gpu_name
                ));
                event_loop.exit();
            }
        }
        Ok(())
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.gfx.is_none()
            && let Err(e) = self.init(event_loop)
        {
            self.fail(event_loop, e);
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let Some(gfx) = self.gfx.as_mut() else {
            return;
        };
        if let WindowEvent::CursorMoved { position, .. } = &event {
            let to = (position.x, position.y);
            if let (Some((x, y)), Some(button)) = (self.cursor.replace(to), self.dragging) {
                let (dx, dy) = ((to.0 - x) as f32, (to.1 - y) as f32);
                match button {
                    MouseButton::Left => self.camera.orbit(dx, dy),
                    MouseButton::Right | MouseButton::Middle => self.camera.pan(dx, dy),
                    _ => {}
                }
            }
        }
        // egui sees every event (it keeps them until the next HUD pass); the keys also always
        // reach the controls below, whatever egui has focused.
        let _ = gfx.egui.on_window_event(&gfx.window, &event);
        let ctx = gfx.egui.egui_ctx();
        // Over the HUD: outside the 3D view it leaves, or over one of egui's popups.
        let outside_scene = self.hud_visible
            && self.cursor.zip(self.hud_cache.viewport()).is_some_and(
                |((x, y), [vx, vy, vw, vh])| {
                    let (x, y) = (x as f32, y as f32);
                    x < vx || y < vy || x >= vx + vw || y >= vy + vh
                },
            );
        let over_hud = outside_scene || ctx.is_pointer_over_egui() || ctx.egui_is_using_pointer();
        // Redraw the HUD at once when the event may change it (the scene alone does not);
        // not on key repeats: X repeats a held key many times a second.
        self.hud_dirty |= match &event {
            WindowEvent::KeyboardInput { event: k, .. } => !k.repeat,
            WindowEvent::CursorMoved { .. }
            | WindowEvent::MouseInput { .. }
            | WindowEvent::MouseWheel { .. } => over_hud,
            WindowEvent::CursorLeft { .. } | WindowEvent::Resized(_) | WindowEvent::Focused(_) => {
                true
            }
            _ => false,
        };
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => {
                gfx.config.width = size.width.max(1);
                gfx.config.height = size.height.max(1);
                gfx.surface.configure(&gfx.gpu.device, &gfx.config);
            }
            WindowEvent::Focused(false) => {
                if let Some(controls) = self.source.controls() {
                    controls.release_all();
                }
            }
            WindowEvent::KeyboardInput { event, .. } => {
                if event.repeat {
                    return;
                }
                if let PhysicalKey::Code(code) = event.physical_key {
                    self.key(event_loop, code, event.state == ElementState::Pressed);
                }
            }
            WindowEvent::MouseInput { state, button, .. } => {
                self.dragging = match state {
                    ElementState::Pressed if !over_hud => Some(button),
                    _ => None,
                };
            }
            WindowEvent::MouseWheel { delta, .. } if !over_hud => {
                let steps = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
                };
                self.camera.zoom(steps);
            }
            WindowEvent::RedrawRequested => {
                if let Err(e) = self.redraw(event_loop) {
                    self.fail(event_loop, e);
                }
            }
            _ => {}
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        let expired = self
            .options
            .exit_after
            .is_some_and(|d| self.started.elapsed() >= d);
        if self.options.stop.load(Ordering::Relaxed) || expired {
            event_loop.exit();
            return;
        }
        if let Some(gfx) = &self.gfx {
            gfx.window.request_redraw();
        }
    }
}
