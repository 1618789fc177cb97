//! Where the ticks come from. A [`Source`] is everything the window needs of a mode: it
//! advances with wall time, hands every tick it produced to a [`TickSink`] (the trails and the
//! plots), says what to draw and what the HUD's status shows, draws its own part of the HUD's
//! panel, maps the keys, and may be steered and logged.
//!
//! - [`sim`]: the core's kinematic simulation at the fixed control rate ([`sim::SimSource`]);
//!   [`sim::Sim`] is its clock, shared with headless script runs.
//! - [`replay`]: a recorded log on a clock that pauses, seeks and runs at any speed.
//! - [`robot`]: a robot over the link ([`link`]): the command goes out, the robot's own ticks
//!   come back; also scripts played on a robot and the calibration panel.
//!
//! - [`physics`]: the core steering the physics simulation ([`physics::PhysicsSource`]): the
//!   true robot drawn over the commanded one, pushed and reset by keys.
//!
//! Adding a source is a module here, implementing [`Source`], and one line in `cli`, which
//! builds it; the window, the HUD and the renderer stay as they are.

pub mod link;
pub mod physics;
pub mod replay;
pub mod robot;
pub mod sim;

use crate::logio::LogSession;
use crate::ui::input::{Action, Controls, KEY_HELP, Key};
use quadwalk_core::TickOutput;

/// What a standing `body` looks like before its first tick, for the picture: a copy ticked by
/// a valid time step (a zero one would be reported as an error the HUD shows), which leaves a
/// standing body as it stands, with the tick count still 0.
pub fn before_first_tick(body: &quadwalk_core::Body) -> TickOutput {
    let mut out = body
        .clone()
        .tick(quadwalk_core::MAX_DT_S, &quadwalk_core::Command::STAND);
    out.tick = 0;
    out
}

/// Takes the ticks a source produced, in order.
pub trait TickSink {
    /// One tick, at `time_s` of the source's clock.
    fn tick(&mut self, time_s: f64, out: &TickOutput);
    /// The source's clock jumped (a replay seeked): what was gathered is stale.
    fn reset(&mut self);
}

/// What the HUD's status shows of a source.
#[derive(Clone, Debug, PartialEq)]
pub struct Status {
    /// What the source is ("live", "robot /dev/ttyACM0", "replay walk.mcap").
    pub name: String,
    /// The source's clock, seconds.
    pub time_s: f64,
    /// Its control rate, Hz.
    pub rate_hz: u32,
    /// The log's status line (or, in a replay, the player's).
    pub log: String,
    /// The operator's mode ("walk", "stand", "home"), when the source is steered.
    pub mode: Option<String>,
}

/// What a steered source holds beside its ticks: the operator's controls and the log of what
/// they did.
pub struct Steered {
    /// Keys, sliders, gamepad.
    pub controls: Controls,
    /// The log.
    pub log: LogSession,
}

impl Steered {
    /// Fresh controls, logging to `log`.
    pub fn new(log: LogSession) -> Steered {
        Steered {
            controls: Controls::default(),
            log,
        }
    }
}

/// A mode of the window: where its ticks come from.
pub trait Source {
    /// The window's title.
    fn title(&self) -> String;

    /// Advances by `dt_s` seconds of wall time, handing every tick produced to `sink`.
    fn advance(&mut self, dt_s: f64, sink: &mut dyn TickSink) -> Result<(), crate::Error>;

    /// The tick to draw now.
    fn current(&self) -> &TickOutput;

    /// What the HUD's status shows.
    fn status(&self) -> Status;

    /// Draws the source's part of the HUD's panel (sliders, player, link, calibration).
    fn panel(&mut self, ui: &mut egui::Ui);

    /// The operator's controls and the log, when the source is steered (the kinematic
    /// simulation, a robot): the keys then steer, the gamepad moves the controls, a window that
    /// loses focus releases their keys, and L starts and stops the log.
    fn steered(&mut self) -> Option<&mut Steered> {
        None
    }

    /// The keys of this mode and what they do, for the HUD's help.
    fn keys(&self) -> &'static [(&'static str, &'static str)] {
        KEY_HELP
    }

    /// A key went down (`pressed`) or up; returns what the window must do, if anything.
    fn key(&mut self, key: Key, pressed: bool) -> Option<Action> {
        self.steered().and_then(|s| s.controls.key(key, pressed))
    }

    /// The operator's controls, when the source is steered.
    fn controls(&mut self) -> Option<&mut Controls> {
        self.steered().map(|s| &mut s.controls)
    }

    /// The source's log, when it records one.
    fn log(&mut self) -> Option<&mut LogSession> {
        self.steered().map(|s| &mut s.log)
    }

    /// The window closes (a robot is left standing).
    fn close(&mut self) {}

    /// The robot as a physics simulation has it, when the source has one: the window draws it
    /// over the commanded robot (then a ghost) and follows it.
    fn physical(&self) -> Option<&crate::ui::scene::TrueBody> {
        None
    }
}
