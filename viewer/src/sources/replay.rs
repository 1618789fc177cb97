//! The replay player: a log's ticks on a clock that can pause, seek and run at any speed. Pure:
//! the window passes wall time and keys.
//!
//! The clock is the log's own time, the time the run showed beside each tick (a host run's tick
//! `k` at `k / rate`, a robot's at its clock): a replay at time `t` shows the tick the window, a
//! headless run or the robot showed at `t`, not the one after it. [`ReplaySource`] is the
//! window's replay mode on it.

use crate::logio::ReplayFrame;
use crate::sources::{Source, Status, TickSink};
use crate::ui::input::{Action, Key};
use egui::RichText;
use quadwalk_core::TickOutput;
use std::ops::Range;

/// Slowest and fastest playback.
pub const SPEED_RANGE: (f64, f64) = (0.05, 8.0);

/// What one [`Player::advance`] moved over.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Step {
    /// The clock jumped (a seek, or backwards): trails and plots start over.
    pub reset: bool,
    /// The frames newly reached, in order (the last one is on screen).
    pub frames: Range<usize>,
}

/// Plays [`ReplayFrame`]s.
#[derive(Clone, Debug)]
pub struct Player {
    frames: Vec<ReplayFrame>,
    index: usize,
    time_s: f64,
    /// Playback speed (1 = real time).
    pub speed: f64,
    /// Paused.
    pub paused: bool,
    jumped: bool,
}

impl Player {
    /// A player at the first frame; `None` without frames.
    pub fn new(frames: Vec<ReplayFrame>) -> Option<Player> {
        if frames.is_empty() {
            return None;
        }
        let time_s = frames[0].time_s;
        Some(Player {
            frames,
            index: 0,
            time_s,
            speed: 1.0,
            paused: false,
            jumped: true,
        })
    }

    /// The frame on screen.
    pub fn current(&self) -> &ReplayFrame {
        &self.frames[self.index.min(self.frames.len() - 1)]
    }

    /// Every frame.
    pub fn frames(&self) -> &[ReplayFrame] {
        &self.frames
    }

    /// The playback clock, seconds.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// The log's first tick's time, seconds: where the clock starts and a restart goes.
    pub fn start_s(&self) -> f64 {
        self.frames.first().map_or(0.0, |f| f.time_s)
    }

    /// The log's end, seconds: its last tick's time (a host run's duration).
    pub fn duration_s(&self) -> f64 {
        self.frames.last().map_or(0.0, |f| f.time_s)
    }

    /// True at the last frame.
    pub fn at_end(&self) -> bool {
        self.index + 1 >= self.frames.len()
    }

    /// Moves the clock to `t_s`, clamped to the log (from its first tick's time to its last's).
    pub fn seek(&mut self, t_s: f64) {
        let t = if t_s.is_finite() { t_s } else { 0.0 };
        self.time_s = t.clamp(self.start_s(), self.duration_s());
        self.index = self.index_at(self.time_s);
        self.jumped = true;
    }

    fn index_at(&self, t_s: f64) -> usize {
        // The last frame at or before t.
        self.frames
            .partition_point(|f| f.time_s <= t_s + 1e-9)
            .saturating_sub(1)
    }

    /// Advances the clock by `wall_s` seconds of wall time times the speed.
    pub fn advance(&mut self, wall_s: f64) -> Step {
        let before = self.index;
        if !self.paused && wall_s.is_finite() && wall_s > 0.0 {
            self.time_s = (self.time_s + wall_s * self.speed).min(self.duration_s());
            self.index = self.index_at(self.time_s);
        }
        let reset = std::mem::take(&mut self.jumped);
        if reset {
            // Replay a second of history so trails and plots are not empty after a seek.
            let from = self.index_at(self.time_s - 1.0);
            return Step {
                reset,
                frames: from..self.index + 1,
            };
        }
        Step {
            reset,
            frames: before + 1..self.index + 1,
        }
    }

    /// A replay key: Space pauses, ←/→ seek by a second, ↑/↓ double or halve the speed, H
    /// restarts. Returns true when the key was used.
    pub fn key(&mut self, key: Key) -> bool {
        match key {
            Key::Space => self.paused = !self.paused,
            Key::Left => self.seek(self.time_s - 1.0),
            Key::Right => self.seek(self.time_s + 1.0),
            Key::Up => self.speed = (self.speed * 2.0).min(SPEED_RANGE.1),
            Key::Down => self.speed = (self.speed * 0.5).max(SPEED_RANGE.0),
            Key::H => self.seek(self.start_s()),
            _ => return false,
        }
        true
    }
}

/// The keys of a replay.
pub const KEY_HELP: &[(&str, &str)] = &[
    ("Space", "pause / play"),
    ("Left / Right", "seek -1 s / +1 s"),
    ("Up / Down", "speed x2 / x0.5"),
    ("H", "restart"),
    ("Esc", "quit"),
    ("Tab", "hide / show the HUD"),
    ("mouse", "drag: orbit, right drag: pan, wheel: zoom"),
];

/// The window's replay mode: a log played back.
pub struct ReplaySource {
    player: Player,
    name: String,
    rate_hz: u32,
}

impl ReplaySource {
    /// Plays `player`, the log `name` recorded at `rate_hz`.
    pub fn new(player: Player, name: String, rate_hz: u32) -> ReplaySource {
        ReplaySource {
            player,
            name,
            rate_hz,
        }
    }
}

impl Source for ReplaySource {
    fn title(&self) -> String {
        format!("quadwalk-viewer: replay {}", self.name)
    }

    fn advance(&mut self, dt_s: f64, sink: &mut dyn TickSink) -> Result<(), crate::Error> {
        let step = self.player.advance(dt_s);
        if step.reset {
            sink.reset();
        }
        for frame in &self.player.frames()[step.frames] {
            sink.tick(frame.time_s, &frame.out);
        }
        Ok(())
    }

    fn current(&self) -> &TickOutput {
        &self.player.current().out
    }

    fn status(&self) -> Status {
        let p = &self.player;
        Status {
            name: format!("replay {}", self.name),
            time_s: p.time_s(),
            rate_hz: self.rate_hz,
            log: format!(
                "{:.1} / {:.1} s x{:.2}{}",
                p.time_s(),
                p.duration_s(),
                p.speed,
                if p.paused { " paused" } else { "" }
            ),
            mode: None,
        }
    }

    fn panel(&mut self, ui: &mut egui::Ui) {
        controls(ui, &mut self.player);
    }

    fn keys(&self) -> &'static [(&'static str, &'static str)] {
        KEY_HELP
    }

    fn key(&mut self, key: Key, pressed: bool) -> Option<Action> {
        match key {
            _ if !pressed => None,
            Key::Escape => Some(Action::Quit),
            Key::Tab => Some(Action::ToggleHud),
            _ => {
                self.player.key(key);
                None
            }
        }
    }
}

/// The player's pause, seek and speed controls.
fn controls(ui: &mut egui::Ui, player: &mut Player) {
    ui.label(RichText::new("replay").strong());
    ui.horizontal(|ui| {
        if ui
            .button(if player.paused { "play" } else { "pause" })
            .clicked()
        {
            player.paused = !player.paused;
        }
        if ui.button("restart").clicked() {
            player.seek(player.start_s());
        }
    });
    // The log's own clock: a robot's log starts at the robot's time, not at 0.
    let mut t = player.time_s();
    let (start, end) = (player.start_s(), player.duration_s());
    if ui
        .add(
            egui::Slider::new(&mut t, start..=end)
                .text("time s")
                .fixed_decimals(2),
        )
        .changed()
    {
        player.seek(t);
    }
    ui.add(
        egui::Slider::new(&mut player.speed, SPEED_RANGE.0..=SPEED_RANGE.1)
            .logarithmic(true)
            .text("speed x")
            .fixed_decimals(2),
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use quadwalk_core::{Body, Command, RobotConfig};

    /// `n` ticks at 100 Hz as a host run logs them: tick `k` at `k / 100` s.
    fn frames(n: usize) -> Vec<ReplayFrame> {
        let mut body = Body::new(RobotConfig::SEED).unwrap();
        (0..n)
            .map(|_| {
                let out = body.tick(0.01, &Command::STAND);
                ReplayFrame {
                    time_s: out.tick as f64 / 100.0,
                    out,
                }
            })
            .collect()
    }

    #[test]
    fn plays_in_real_time_and_stops_at_the_end() {
        let mut p = Player::new(frames(201)).unwrap();
        let first = p.advance(0.0);
        assert!(first.reset);
        assert_eq!(first.frames, 0..1);
        let s = p.advance(0.5);
        assert!(!s.reset);
        assert_eq!(s.frames, 1..51);
        assert_eq!(p.current().out.tick, 51);
        p.advance(10.0);
        assert!(p.at_end());
        assert_eq!(p.time_s(), 2.01);
    }

    #[test]
    fn pause_speed_and_seek() {
        let mut p = Player::new(frames(201)).unwrap();
        p.advance(0.0);
        assert!(p.key(Key::Space));
        assert_eq!(p.advance(1.0).frames, 1..1, "paused");
        p.key(Key::Space);
        p.key(Key::Up);
        assert_eq!(p.speed, 2.0);
        p.advance(0.25);
        assert!((p.time_s() - 0.51).abs() < 1e-9);
        p.key(Key::Right);
        let s = p.advance(0.0);
        assert!(s.reset);
        assert!((p.current().time_s - 1.51).abs() < 1e-9);
        assert_eq!(p.current().out.tick, 151);
        assert_eq!(s.frames.end, 151);
        p.key(Key::H);
        p.advance(0.0);
        assert_eq!(p.time_s(), 0.01, "restart: the first tick");
        p.seek(f64::NAN);
        assert_eq!(p.time_s(), 0.01);
        p.seek(99.0);
        assert!(p.at_end());
        for _ in 0..20 {
            p.key(Key::Down);
        }
        assert_eq!(p.speed, SPEED_RANGE.0);
        assert!(!p.key(Key::W));
    }

    /// A headless script run's log, replayed: at every time the window and the headless run
    /// show (`Sim::time_s`, tick `k` at `k / rate`), the player shows the same tick.
    #[test]
    fn a_replayed_log_shows_each_tick_at_the_time_the_run_showed_it() {
        use crate::{headless, logio, script, sources::sim::Sim};
        let text = "duration = 0.5\nrate = 50\n[[command]]\nt = 0.0\n\
                    steer = { speed = 0.2, forward = 1.0 }\n";
        let script = script::parse(text, "s.toml", &RobotConfig::SEED).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let mcap = dir.path().join("run.mcap");
        let robot = logio::LogRobot {
            name: "seed".into(),
            urdf: String::new(),
            calibration: String::new(),
        };
        let stop = std::sync::atomic::AtomicBool::new(false);
        let summary = headless::run(&headless::HeadlessRun {
            script: &script,
            script_name: "s.toml".into(),
            rate_hz: 50,
            mcap: &mcap,
            robot: &robot,
            screenshot: None,
            no_hud: true,
            stop: &stop,
            physics: None,
        })
        .unwrap();
        assert_eq!(summary.ticks, 25);
        let replay = logio::load_replay(&mcap, &RobotConfig::SEED).unwrap();
        let mut player = Player::new(replay.frames).unwrap();

        // The run as the window shows it: each tick with the time beside it.
        let mut sim = Sim::new(RobotConfig::SEED, 50).unwrap();
        let mut shown = Vec::new();
        for i in 0..summary.ticks {
            let out = *sim.step(&script.command_at(i as f64 / 50.0));
            shown.push((sim.time_s(), out.tick));
        }
        assert_eq!(shown[0], (0.02, 1));
        assert_eq!(player.current().out.tick, 1, "it opens on the first tick");
        assert_eq!(player.time_s(), 0.02, "at the first tick's time");
        for &(t, tick) in &shown {
            player.seek(t);
            assert_eq!(player.current().out.tick, tick, "at {t} s");
            assert_eq!(player.time_s(), t);
        }
        assert_eq!(player.duration_s(), 0.5, "the script's duration");
        // Played from the start, a tick's period of wall time moves on by one tick.
        player.seek(0.0);
        assert_eq!(player.current().out.tick, 1);
        player.advance(0.0);
        player.advance(0.02);
        assert_eq!((player.time_s(), player.current().out.tick), shown[1]);
    }

    #[test]
    fn an_empty_log_has_no_player() {
        assert!(Player::new(Vec::new()).is_none());
    }
}
