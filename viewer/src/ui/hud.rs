//! The egui HUD: a left panel (gait, state, steering, the seed's six sliders, joint angles and
//! clamps, stability margin, fps, log, key help) and a bottom panel with live plots of the last
//! seconds of joint angles and stability margin. Each source adds its own part to the panel
//! (the sliders, a replay's player, a robot's link and calibration): the HUD is handed a closure
//! that draws it, and knows nothing of the sources.
//!
//! Pure egui: it runs on any [`egui::Context`], windowed or offscreen, and returns the rectangle
//! left for the 3D view.

use crate::ui::input::Controls;
use crate::ui::telemetry::History;
use egui::{Color32, RichText};
use egui_plot::{Line, Plot, PlotPoints};
use quadwalk_core::{Joint, LegId, TickOutput};

/// Width of the left panel, points.
pub const PANEL_WIDTH: f32 = 300.0;
/// Height of the plot panel, points.
pub const PLOT_HEIGHT: f32 = 170.0;

/// What the HUD shows.
pub struct HudInfo<'a> {
    /// The tick on screen.
    pub out: &'a TickOutput,
    /// Simulated time, seconds.
    pub time_s: f64,
    /// Control rate, Hz.
    pub rate_hz: u32,
    /// Frames per second of the window.
    pub fps: f32,
    /// Log status line.
    pub log: &'a str,
    /// Where the ticks come from ("live", "replay FILE", "script FILE").
    pub source: &'a str,
    /// The GPU in use.
    pub gpu: &'a str,
    /// The plot's history.
    pub history: &'a History,
    /// The operator's mode ("walk", "stand", "home") when the source is steered.
    pub mode: Option<&'a str>,
    /// The log can be started and stopped (the button shows).
    pub loggable: bool,
    /// The keys and what they do.
    pub keys: &'a [(&'a str, &'a str)],
}

impl<'a> HudInfo<'a> {
    /// What an offscreen frame's HUD shows (a screenshot, a benchmark): `out` at `time_s` of a
    /// run of `source` at `rate_hz`, its plots from `history` and its `log` line; nothing to
    /// steer or log, no frame rate, the live keys' help.
    pub fn offscreen(
        out: &'a TickOutput,
        history: &'a History,
        (time_s, rate_hz): (f64, u32),
        source: &'a str,
        log: &'a str,
    ) -> HudInfo<'a> {
        HudInfo {
            out,
            time_s,
            rate_hz,
            fps: 0.0,
            log,
            source,
            gpu: "offscreen",
            history,
            mode: None,
            loggable: false,
            keys: crate::ui::input::KEY_HELP,
        }
    }
}

/// The source's part of the panel, drawn between the status and the joint angles.
pub type Panel<'a> = dyn FnMut(&mut egui::Ui) + 'a;

/// What the HUD returns.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HudResult {
    /// The area left for the 3D view, in points: x, y, width, height.
    pub scene_rect: [f32; 4],
    /// The log button was clicked.
    pub toggle_log: bool,
}

const CLAMP_RED: Color32 = Color32::from_rgb(255, 80, 80);

fn leg_color32(leg: LegId) -> Color32 {
    let c = crate::ui::scene::leg_color(leg);
    Color32::from_rgb(
        (c[0] * 255.0) as u8,
        (c[1] * 255.0) as u8,
        (c[2] * 255.0) as u8,
    )
}

/// Lays out the HUD in `ui` (the root ui of a pass).
pub fn show(ui: &mut egui::Ui, info: &HudInfo<'_>, panel: &mut Panel<'_>) -> HudResult {
    let mut toggle_log = false;
    let frame = egui::Frame::side_top_panel(ui.style())
        .fill(Color32::from_rgba_unmultiplied(18, 20, 24, 235));
    egui::Panel::left("hud")
        .resizable(false)
        .exact_size(PANEL_WIDTH)
        .frame(frame)
        .show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| {
                toggle_log = status(ui, info);
                ui.separator();
                panel(ui);
                ui.separator();
                joints(ui, info.out);
                ui.separator();
                egui::CollapsingHeader::new("keys")
                    .default_open(true)
                    .show(ui, |ui| help(ui, info.keys));
            });
        });
    egui::Panel::bottom("plots")
        .resizable(false)
        .exact_size(PLOT_HEIGHT)
        .frame(frame)
        .show(ui, |ui| plots(ui, info.history));
    let rect = ui.available_rect_before_wrap();
    HudResult {
        scene_rect: [rect.min.x, rect.min.y, rect.width(), rect.height()],
        toggle_log,
    }
}

fn status(ui: &mut egui::Ui, info: &HudInfo<'_>) -> bool {
    let out = info.out;
    ui.heading("quadwalk");
    wrapped_row(ui, "source", info.source);
    egui::Grid::new("status").num_columns(2).show(ui, |ui| {
        let row = |ui: &mut egui::Ui, k: &str, v: String| {
            ui.label(k);
            ui.monospace(v);
            ui.end_row();
        };
        row(ui, "gait", out.gait.name().to_owned());
        ui.label("state");
        let state = RichText::new(out.state.name()).monospace();
        ui.label(if out.state == quadwalk_core::BodyState::Fallen {
            state.color(CLAMP_RED)
        } else {
            state
        });
        ui.end_row();
        if let Some(mode) = info.mode {
            row(ui, "mode", mode.to_owned());
        }
        row(
            ui,
            "time",
            format!("{:.2} s  (tick {})", info.time_s, out.tick),
        );
        row(ui, "rate", format!("{} Hz", info.rate_hz));
        let margin_mm = out.stability_margin_m * 1000.0;
        ui.label("margin");
        let text = RichText::new(if margin_mm.abs() < 1e6 {
            format!("{margin_mm:+.1} mm")
        } else {
            "no support".to_owned()
        })
        .monospace();
        ui.label(if margin_mm < 0.0 {
            text.color(CLAMP_RED)
        } else {
            text.color(Color32::LIGHT_GREEN)
        });
        ui.end_row();
        row(
            ui,
            "speed",
            format!(
                "{:.3} m/s  {:+.2} rad/s{}",
                out.ground_speed_mps,
                out.yaw_rate_rps,
                if out.speed_limited {
                    "  (limited: the servos' top speed)"
                } else {
                    ""
                }
            ),
        );
        let p = out.world_from_body.translation.vector;
        row(ui, "position", format!("{:+.3} {:+.3} m", p.x, p.y));
        // The balance: the attitude the core measured and how it levels the body; without a
        // measurement it runs open loop.
        row(
            ui,
            "attitude",
            match &out.measurement {
                Some(m) => format!(
                    "roll {:+.1}° pitch {:+.1}°",
                    m.roll_rad.to_degrees(),
                    m.pitch_rad.to_degrees()
                ),
                None => "no estimate: open loop".to_owned(),
            },
        );
        if out.measurement.is_some() {
            row(
                ui,
                "levelling",
                format!(
                    "roll {:+.1}° pitch {:+.1}°",
                    out.levelling_rad.x.to_degrees(),
                    out.levelling_rad.y.to_degrees()
                ),
            );
        }
        row(ui, "fps", format!("{:.0}", info.fps));
    });
    // Long values (paths, the GPU's name) wrap below their key rather than widen the panel.
    for (key, value) in [("gpu", info.gpu), ("log", info.log)] {
        wrapped_row(ui, key, value);
    }
    let mut toggle = false;
    if info.loggable && ui.button("start / stop log (L)").clicked() {
        toggle = true;
    }
    let s = &out.steering;
    ui.add(
        egui::Label::new(
            RichText::new(format!(
                "steering  fwd {:+.2} left {:+.2} turn {:+.2}\n          height {:+.2} roll {:+.2} pitch {:+.2} yaw {:+.2}\n          speed {:.2} m/s",
                s.forward, s.left, s.turn, s.height, s.roll, s.pitch, s.yaw, s.speed_mps
            ))
            .monospace()
            .small(),
        )
        .wrap(),
    );
    if let Some(e) = &out.error {
        ui.add(egui::Label::new(RichText::new(format!("rejected: {e}")).color(CLAMP_RED)).wrap());
    }
    toggle
}

/// Width of the key column of the HUD's key–value rows, points.
const KEY_WIDTH: f32 = 47.0;

/// A key and a value that wraps within the panel (paths, names, long help).
fn wrapped_row(ui: &mut egui::Ui, key: &str, value: &str) {
    wrapped_row_with(
        ui,
        KEY_WIDTH,
        RichText::new(key),
        RichText::new(value).monospace(),
    );
}

fn wrapped_row_with(ui: &mut egui::Ui, key_width: f32, key: RichText, value: RichText) {
    ui.horizontal_top(|ui| {
        ui.allocate_ui_with_layout(
            egui::vec2(key_width, 0.0),
            egui::Layout::left_to_right(egui::Align::Min),
            |ui| {
                ui.set_min_width(key_width);
                ui.label(key);
            },
        );
        ui.add(egui::Label::new(value).wrap());
    });
}

/// A label that wraps within the panel.
pub fn wrapped(ui: &mut egui::Ui, text: RichText) -> egui::Response {
    ui.add(egui::Label::new(text).wrap())
}

/// The seed's six sliders, in `Steering::from_seed` order, plus the speed (up to the robot's
/// `max_speed_mps`): a steered source's part of the panel.
pub fn sliders(ui: &mut egui::Ui, controls: &mut Controls, max_speed_mps: f32) {
    ui.label(RichText::new("steering (the seed's sliders)").strong());
    let s = &mut controls.steering;
    let mut changed = false;
    for (name, value) in [
        ("roll", &mut s.roll),
        ("turn", &mut s.turn),
        ("pitch", &mut s.pitch),
        ("forward", &mut s.forward),
        ("height", &mut s.height),
        ("left", &mut s.left),
    ] {
        changed |= ui
            .add(
                egui::Slider::new(value, -1.0..=1.0)
                    .text(name)
                    .fixed_decimals(2),
            )
            .changed();
    }
    changed |= ui
        .add(
            egui::Slider::new(&mut s.speed_mps, 0.0..=max_speed_mps)
                .text("speed m/s")
                .fixed_decimals(2),
        )
        .changed();
    if changed && s.wants_motion() {
        controls.mode = quadwalk_core::Mode::Walk;
    }
}

fn joints(ui: &mut egui::Ui, out: &TickOutput) {
    ui.label(RichText::new("joints (deg, red = clamped)").strong());
    egui::Grid::new("joints").num_columns(4).show(ui, |ui| {
        ui.label("");
        for j in ["coax", "femur", "tibia"] {
            ui.label(j);
        }
        ui.end_row();
        for leg in LegId::ALL {
            ui.colored_label(leg_color32(leg), leg.short_name());
            for joint in Joint::ALL {
                let cmd = out.joint(leg, joint);
                let text =
                    RichText::new(format!("{:+7.1}", cmd.angle_rad.to_degrees())).monospace();
                if cmd.clamp.is_clamped() {
                    ui.label(text.color(CLAMP_RED))
                        .on_hover_text(format!("clamped {:?}", cmd.clamp));
                } else {
                    ui.label(text);
                }
            }
            ui.end_row();
        }
    });
}

fn help(ui: &mut egui::Ui, keys: &[(&str, &str)]) {
    for (k, v) in keys {
        wrapped_row_with(ui, 96.0, RichText::new(*k).monospace(), RichText::new(*v));
    }
}

/// Most points per plotted line (the history is decimated to it: tessellating thousands of
/// points per line each frame would cost more than the whole 3D view).
pub const MAX_PLOT_POINTS: usize = 200;

fn plots(ui: &mut egui::Ui, history: &History) {
    let step = history.samples().len().div_ceil(MAX_PLOT_POINTS).max(1);
    let width = ui.available_width();
    let height = ui.available_height();
    // Names a plot for screen readers (and the window tests, which find it by name).
    let name = |response: &egui::Response, name: &'static str| {
        response.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Figure, true, name));
    };
    ui.horizontal(|ui| {
        let joints = Plot::new("joint angles")
            .width(width * 0.52)
            .height(height)
            .allow_drag(false)
            .allow_zoom(false)
            .allow_scroll(false)
            .y_axis_label("joint deg")
            .show(ui, |plot| {
                for leg in LegId::ALL {
                    for joint in Joint::ALL {
                        let k = leg.index() * 3 + joint.index();
                        let points: PlotPoints<'_> = history
                            .samples()
                            .step_by(step)
                            .map(|s| [s.t_s, f64::from(s.angles_deg[k])])
                            .collect();
                        plot.line(
                            Line::new(leg.joint_name(joint), points)
                                .color(joint_color32(leg, joint))
                                .width(1.2),
                        );
                    }
                }
            });
        name(&joints.response, "joint angles plot");
        legend(ui);
        let margin = Plot::new("margin")
            .width(ui.available_width())
            .height(height)
            .allow_drag(false)
            .allow_zoom(false)
            .allow_scroll(false)
            .include_y(0.0)
            .y_axis_label("margin mm")
            .show(ui, |plot| {
                let points: PlotPoints<'_> = history
                    .samples()
                    .step_by(step)
                    .filter(|s| s.margin_mm.is_finite())
                    .map(|s| [s.t_s, f64::from(s.margin_mm)])
                    .collect();
                plot.line(
                    Line::new("stability margin", points)
                        .color(Color32::LIGHT_GREEN)
                        .width(1.5),
                );
            });
        name(&margin.response, "stability margin plot");
    });
}

/// A joint's line colour: its leg's colour, darker from coax to tibia.
fn joint_color32(leg: LegId, joint: Joint) -> Color32 {
    leg_color32(leg).gamma_multiply([1.0, 0.75, 0.5][joint.index()])
}

/// The joint plot's legend, beside the plot rather than over its lines: every joint's name in
/// its line's colour, a row per leg.
fn legend(ui: &mut egui::Ui) {
    ui.vertical(|ui| {
        ui.add_space(4.0);
        egui::Grid::new("joint legend")
            .num_columns(3)
            .spacing([6.0, 2.0])
            .show(ui, |ui| {
                for leg in LegId::ALL {
                    for joint in Joint::ALL {
                        ui.label(
                            RichText::new(leg.joint_name(joint))
                                .monospace()
                                .small()
                                .color(joint_color32(leg, joint)),
                        );
                    }
                    ui.end_row();
                }
            });
    });
}

/// Runs the HUD for one frame on `ctx` with `input`; returns the HUD's result and the
/// tessellated frame.
pub fn run(
    ctx: &egui::Context,
    input: egui::RawInput,
    info: &HudInfo<'_>,
    panel: &mut Panel<'_>,
) -> (HudResult, egui::FullOutput) {
    let mut result = HudResult {
        scene_rect: [0.0; 4],
        toggle_log: false,
    };
    let output = ctx.run_ui(input, |ui| {
        result = show(ui, info, panel);
    });
    (result, output)
}

/// The window's input for a HUD pass, less the keyboard. The HUD has no text field, and the
/// keys belong to the robot: Space must stop it whatever has focus, so egui never sees a key —
/// Tab cannot move its focus, Space or Enter cannot press a focused button, arrows cannot move
/// a focused slider, and Esc is never spent on clearing a focus.
pub fn pointer_input(mut input: egui::RawInput) -> egui::RawInput {
    input.events.retain(|e| {
        !matches!(
            e,
            egui::Event::Key { .. }
                | egui::Event::Text(_)
                | egui::Event::Copy
                | egui::Event::Cut
                | egui::Event::Paste(_)
                | egui::Event::Ime(_)
        )
    });
    input
}

/// Raw input for an offscreen frame of `width` × `height` pixels at 1 pixel per point.
pub fn offscreen_input(width: u32, height: u32, time_s: f64) -> egui::RawInput {
    egui::RawInput {
        screen_rect: Some(egui::Rect::from_min_size(
            egui::Pos2::ZERO,
            egui::vec2(width as f32, height as f32),
        )),
        time: Some(time_s),
        focused: true,
        ..Default::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use quadwalk_core::{Body, Command, RobotConfig};

    #[test]
    fn the_hud_never_sees_a_key() {
        let key = |key| egui::Event::Key {
            key,
            physical_key: None,
            pressed: true,
            repeat: false,
            modifiers: egui::Modifiers::NONE,
        };
        let mut input = offscreen_input(640, 480, 0.0);
        input.events = vec![
            key(egui::Key::Tab),
            egui::Event::PointerMoved(egui::pos2(10.0, 10.0)),
            key(egui::Key::Space),
            egui::Event::Text(" ".to_owned()),
            egui::Event::PointerButton {
                pos: egui::pos2(10.0, 10.0),
                button: egui::PointerButton::Primary,
                pressed: true,
                modifiers: egui::Modifiers::NONE,
            },
        ];
        let events = pointer_input(input).events;
        assert_eq!(events.len(), 2, "{events:?}");
        assert!(matches!(events[0], egui::Event::PointerMoved(_)));
        assert!(matches!(events[1], egui::Event::PointerButton { .. }));
    }

    #[test]
    fn the_hud_leaves_the_scene_its_rectangle_and_draws_without_a_gpu() {
        let mut body = Body::new(RobotConfig::SEED).unwrap();
        let out = body.tick(0.01, &Command::STAND);
        let mut history = History::new(5.0);
        history.push(0.01, &out);
        let info = HudInfo::offscreen(&out, &history, (0.01, 100), "test", "off");
        let ctx = egui::Context::default();
        let mut controls = Controls::default();
        let mut last = None;
        // egui lays out over two passes; run a few frames.
        for frame in 0..3 {
            let (r, full) = run(
                &ctx,
                offscreen_input(1280, 720, f64::from(frame) / 60.0),
                &info,
                &mut |ui: &mut egui::Ui| sliders(ui, &mut controls, 0.4),
            );
            let mut full = full;
            full.textures_delta.clear();
            let prims = ctx.tessellate(full.shapes, full.pixels_per_point);
            assert!(!prims.is_empty());
            last = Some(r);
        }
        let r = last.unwrap();
        assert!((r.scene_rect[0] - PANEL_WIDTH).abs() < 20.0, "{r:?}");
        assert!(r.scene_rect[3] < 720.0 - PLOT_HEIGHT + 1.0, "{r:?}");
        assert!(!r.toggle_log);
    }
}
