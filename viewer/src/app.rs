//! The window: winit's `ApplicationHandler`, a wgpu surface, egui for the HUD. Live runs tick the
//! body at the fixed control rate from keyboard, sliders and gamepad, and log every tick; a
//! replay plays a log back with pause, seek and speed.

use crate::render::batch::Batches;
use crate::render::camera::OrbitCamera;
use crate::render::gpu::{FrameRenderer, Gpu, HUD_REFRESH_HZ, HudDraw, HudFrame, Viewport};
use crate::ui::hud::{self, HudInfo, HudMode, RobotPanel};
use crate::ui::input::{Action, Controls, key_from_winit};
use crate::logio::LogSession;
use crate::sources::robot::{Calibration, RobotSession};
use crate::sources::replay::Player;
use crate::ui::scene::{self, BodyView, SceneOptions, Trails, color};
use crate::sources::sim::Sim;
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

/// Where the ticks come from.
#[allow(clippy::large_enum_variant)] // one per process
pub enum Source {
    /// The body, steered live.
    Live {
        /// The control loop.
        sim: Sim,
        /// Keys, sliders, gamepad.
        controls: Controls,
        /// The log.
        log: LogSession,
    },
    /// A robot over the link (`--serial`), steered live.
    Robot {
        /// The link and what the robot reported.
        session: RobotSession,
        /// Keys, sliders, gamepad.
        controls: Controls,
        /// The log of the robot's ticks.
        log: LogSession,
        /// The calibration panel's state.
        calibration: Calibration,
        /// Where the calibration panel saves (`--robot DIR`'s calibration.toml).
        save_to: Option<std::path::PathBuf>,
        /// The robot's URDF (saved calibrations are checked against it).
        urdf: String,
    },
    /// A recorded log.
    Replay {
        /// The player.
        player: Player,
        /// The log's file name.
        name: String,
        /// Its control rate, Hz.
        rate_hz: u32,
    },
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

struct App {
    source: Source,
    options: WindowOptions,
    gfx: Option<Gfx>,
    error: Option<String>,
    camera: OrbitCamera,
    trails: Trails,
    history: History,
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
    /// When the HUD was last redrawn, and the 3D viewport it left.
    hud_drawn: Option<(Instant, Viewport)>,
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
) -> Result<(), String> {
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
        .map_err(|e| format!("cannot write the HUD's widgets to {}: {e}", path.display()))
}

/// Runs the window until Esc, close or Ctrl-C. Returns the benchmark report, if one was asked.
pub fn run(source: Source, options: WindowOptions) -> Result<Option<String>, String> {
    let event_loop = EventLoop::new().map_err(|e| format!("cannot open a window: {e}"))?;
    event_loop.set_control_flow(ControlFlow::Poll);
    let mut app = App {
        source,
        options,
        gfx: None,
        error: None,
        camera: OrbitCamera::default(),
        trails: Trails::new(400),
        history: History::new(10.0),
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
        hud_dirty: true,
        widgets_to: std::env::var_os(WIDGETS_ENV).map(std::path::PathBuf::from),
    };
    app.hud_visible = !app.options.no_hud;
    if let Source::Live { log, .. } | Source::Robot { log, .. } = &mut app.source {
        // Logging is on from the start unless --no-log.
        if log.autostart() {
            log.start()?;
        }
    }
    event_loop
        .run_app(&mut app)
        .map_err(|e| format!("window event loop failed: {e}"))?;
    if let Source::Robot { session, .. } = &mut app.source {
        // Leave the robot standing rather than walking until its watchdog bites.
        session.stand();
        std::thread::sleep(Duration::from_millis(50));
    }
    if let Source::Live { log, .. } | Source::Robot { log, .. } = &mut app.source {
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
    fn init(&mut self, event_loop: &ActiveEventLoop) -> Result<(), String> {
        let title = match &self.source {
            Source::Live { .. } => "quadwalk-viewer".to_owned(),
            Source::Robot { session, .. } => {
                format!("quadwalk-viewer: robot on {}", session.port())
            }
            Source::Replay { name, .. } => format!("quadwalk-viewer: replay {name}"),
        };
        let [w, h] = self.options.size;
        let attrs = Window::default_attributes()
            .with_title(title)
            .with_inner_size(winit::dpi::PhysicalSize::new(w, h));
        let window = Arc::new(
            event_loop
                .create_window(attrs)
                .map_err(|e| format!("cannot create the window: {e}"))?,
        );
        let instance = wgpu::Instance::new(
            wgpu::InstanceDescriptor::new_with_display_handle(Box::new(
                event_loop.owned_display_handle(),
            ))
            .with_env(),
        );
        let surface = instance
            .create_surface(Arc::clone(&window))
            .map_err(|e| format!("cannot create the window's surface: {e}"))?;
        let gpu = Gpu::new(instance, Some(&surface))?;
        let caps = surface.get_capabilities(&gpu.adapter);
        let format = pick_format(&caps).ok_or("the window's surface supports no format")?;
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

    fn fail(&mut self, event_loop: &ActiveEventLoop, e: String) {
        self.error.get_or_insert(e);
        event_loop.exit();
    }

    fn key(&mut self, event_loop: &ActiveEventLoop, code: winit::keyboard::KeyCode, pressed: bool) {
        let Some(key) = key_from_winit(code) else {
            return;
        };
        match &mut self.source {
            Source::Live { controls, log, .. } | Source::Robot { controls, log, .. } => {
                match controls.key(key, pressed) {
                    Some(Action::Quit) => event_loop.exit(),
                    Some(Action::ToggleHud) => self.hud_visible = !self.hud_visible,
                    Some(Action::ToggleLog) => {
                        if let Err(e) = log.toggle() {
                            self.error = Some(e);
                            event_loop.exit();
                        }
                    }
                    None => {}
                }
            }
            Source::Replay { player, .. } => {
                if !pressed {
                    return;
                }
                if key == crate::ui::input::Key::Escape {
                    event_loop.exit();
                } else if key == crate::ui::input::Key::Tab {
                    self.hud_visible = !self.hud_visible;
                } else {
                    player.key(key);
                }
            }
        }
    }

    #[cfg(feature = "gamepad")]
    fn poll_gamepad(&mut self) {
        use gilrs::{Axis, Button, EventType};
        let Some(g) = self.gamepad.as_mut() else {
            return;
        };
        let (Source::Live { controls, .. } | Source::Robot { controls, .. }) = &mut self.source
        else {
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
    fn advance(&mut self, dt: f64) -> Result<TickOutput, String> {
        #[cfg(feature = "gamepad")]
        self.poll_gamepad();
        match &mut self.source {
            Source::Live { sim, controls, log } => {
                controls.update(dt as f32);
                let command = controls.command();
                let rate = f64::from(sim.rate_hz());
                let mut failure = None;
                let trails = &mut self.trails;
                let history = &mut self.history;
                sim.advance(dt, &command, |out| {
                    let time_ns = out.tick.saturating_mul(1_000_000_000) / rate as u64;
                    if let Err(e) = log.record(time_ns, &command, out) {
                        failure.get_or_insert(e);
                    }
                    trails.push(&BodyView::from(out));
                    history.push(out.tick as f64 / rate, out);
                });
                match failure {
                    Some(e) => Err(e),
                    None => Ok(*sim.last()),
                }
            }
            Source::Robot {
                session,
                controls,
                log,
                calibration,
                save_to,
                urdf,
            } => {
                controls.update(dt as f32);
                let command = controls.command();
                serve_calibration(session, calibration, save_to.as_deref(), urdf);
                let mut failure = None;
                let trails = &mut self.trails;
                let history = &mut self.history;
                session.update(Instant::now(), &command, |t, acked| {
                    let time_ns = t.time_us.saturating_mul(1_000);
                    if let Err(e) = log.record(time_ns, acked, &t.tick) {
                        failure.get_or_insert(e);
                    }
                    trails.push(&BodyView::from(&t.tick));
                    history.push(t.time_us as f64 / 1e6, &t.tick);
                });
                match failure {
                    Some(e) => Err(e),
                    None => Ok(*session.last()),
                }
            }
            Source::Replay { player, .. } => {
                let step = player.advance(dt);
                if step.reset {
                    self.trails.clear();
                    self.history.clear();
                }
                for frame in &player.frames()[step.frames] {
                    self.trails.push(&BodyView::from(&frame.out));
                    self.history.push(frame.time_s, &frame.out);
                }
                Ok(player.current().out)
            }
        }
    }

    fn redraw(&mut self, event_loop: &ActiveEventLoop) -> Result<(), String> {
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

        // Keep the body in view: the camera's target follows it on the ground.
        let p = out.world_from_body.translation.vector;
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
                return Err("the window's surface failed validation".to_owned());
            }
        };
        let (time_s, rate_hz, source_name, log_status, toggle_possible) = match &self.source {
            Source::Live { sim, log, .. } => (
                sim.time_s(),
                sim.rate_hz(),
                "live".to_owned(),
                log.status().to_owned(),
                true,
            ),
            Source::Robot { session, log, .. } => (
                session.telemetry().map_or(0.0, |t| t.time_us as f64 / 1e6),
                session.telemetry().map_or(0, |t| {
                    u32::try_from(t.step.saturating_mul(1_000_000) / t.time_us.max(1)).unwrap_or(0)
                }),
                format!("robot {}", session.port()),
                log.status().to_owned(),
                true,
            ),
            Source::Replay {
                player,
                name,
                rate_hz,
            } => (
                player.time_s(),
                *rate_hz,
                format!("replay {name}"),
                format!(
                    "{:.1} / {:.1} s x{:.2}{}",
                    player.time_s(),
                    player.duration_s(),
                    player.speed,
                    if player.paused { " paused" } else { "" }
                ),
                false,
            ),
        };
        let info = HudInfo {
            out: &out,
            time_s,
            rate_hz,
            fps: self.fps,
            log: &log_status,
            source: &source_name,
            gpu: &self.gpu_name,
            history: &self.history,
        };
        let full_viewport = [0.0, 0.0, gfx.config.width as f32, gfx.config.height as f32];
        let due = self.hud_dirty
            || self
                .hud_drawn
                .is_none_or(|(t, _)| now.duration_since(t).as_secs_f64() >= 1.0 / HUD_REFRESH_HZ);
        let cached = match self.hud_drawn {
            Some((_, v)) if self.hud_visible && !due => Some(v),
            _ => None,
        };
        let (viewport, mut hud_frame) = if let Some(v) = cached {
            (v, None)
        } else if self.hud_visible {
            // egui-winit gathers every event since the last HUD pass: none is lost between
            // passes. The keyboard belongs to the robot (see `hud::pointer_input`).
            let raw = hud::pointer_input(gfx.egui.take_egui_input(&gfx.window));
            self.hud_dirty = false;
            let ctx = gfx.egui.egui_ctx().clone();
            let mut mode = match &mut self.source {
                Source::Live { controls, .. } => HudMode::Live(controls),
                Source::Replay { player, .. } => HudMode::Replay(player),
                Source::Robot {
                    session,
                    controls,
                    calibration,
                    save_to,
                    ..
                } => HudMode::Robot(
                    controls,
                    RobotPanel {
                        port: session.port().to_string(),
                        health: session.health.summary(),
                        phase: session.phase().map(|p| p.name()),
                        events: session.events().map(str::to_owned).collect(),
                        calibration,
                        save_to: save_to.as_ref().map(|p| p.display().to_string()),
                    },
                ),
            };
            let (result, mut full) = hud::run(&ctx, raw, &info, &mut mode);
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
                && toggle_possible
                && let Source::Live { log, .. } | Source::Robot { log, .. } = &mut self.source
            {
                log.toggle()?;
            }
            let viewport = result.scene_rect.map(|v| v * ppp);
            self.hud_drawn = Some((now, viewport));
            (viewport, Some(hud_frame))
        } else {
            // Hidden: what egui gathered is of no use.
            drop(gfx.egui.take_egui_input(&gfx.window));
            (full_viewport, None)
        };

        scene::build(
            &BodyView::from(&out),
            &self.trails,
            &SceneOptions::default(),
            &mut self.batches,
        );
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
            match (hud_frame.as_mut(), cached) {
                (Some(f), _) => HudDraw::Fresh(f),
                (None, Some(_)) => HudDraw::Cached,
                (None, None) => HudDraw::None,
            },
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

/// Sends the calibration panel's servo moves, and handles its save and done buttons.
fn serve_calibration(
    session: &mut RobotSession,
    calibration: &mut Calibration,
    save_to: Option<&std::path::Path>,
    urdf: &str,
) {
    if let Some(request) = calibration.move_to_send() {
        session.send(request);
    }
    if std::mem::take(&mut calibration.save_requested) {
        calibration.status = match save_to {
            Some(path) => match calibration.save(path, urdf) {
                Ok(_) => format!("saved {}", path.display()),
                Err(e) => e,
            },
            None => {
                "start the viewer with --robot DIR to save into DIR/calibration.toml".to_owned()
            }
        };
    }
    if std::mem::take(&mut calibration.leave_requested) {
        session.send(quadwalk_link::Request::Action(quadwalk_link::Action::Arm));
        calibration.moving = false;
        calibration.reset_sent();
        calibration.status = "re-arming: the robot boots back to its walking position".to_owned();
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
            && self
                .cursor
                .zip(self.hud_drawn)
                .is_some_and(|((x, y), (_, [vx, vy, vw, vh]))| {
                    let (x, y) = (x as f32, y as f32);
                    x < vx || y < vy || x >= vx + vw || y >= vy + vh
                });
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
                if let Source::Live { controls, .. } | Source::Robot { controls, .. } =
                    &mut self.source
                {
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
