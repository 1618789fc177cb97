//! Input mapping: keys, HUD sliders and gamepad axes → one [`Command`]. Pure: no window, no
//! clock; the caller passes key events and elapsed time.
//!
//! | keys          | input                                                     |
//! |---------------|-----------------------------------------------------------|
//! | W / S         | forward / back (held: ±1, released: 0)                    |
//! | A / D         | left / right (held)                                       |
//! | Q / E         | turn left / right (held)                                  |
//! | R / F         | height up / down (held: changes at [`POSTURE_RATE_PER_S`]) |
//! | ↑ / ↓         | pitch nose down / up (held, integrating)                  |
//! | ← / →         | roll left / right (held, integrating)                     |
//! | Z / C         | yaw left / right (held, integrating)                      |
//! | 1–6           | gait ([`Gait::NAMED`] order)                              |
//! | Space         | stop and stand (posture kept)                             |
//! | H             | home (servos to their home degrees; the posture levels)   |
//! | L             | start / stop the log                                      |
//! | Esc           | quit                                                      |
//!
//! Motion keys are momentary; posture keys integrate and the posture stays when they are
//! released (the HUD sliders show and set the same values). Space and H forget the keys held
//! at that moment, so a key still down after a stop does not start the robot again: only a new
//! press does. H also levels the posture (the robot goes home, and the sliders show what it
//! will do when it walks again). The core slews every input, so a key press never jerks the
//! robot.

use quadwalk_core::{Command, Gait, Mode, Steering};

/// How fast a held posture key moves its input, per second (full range in 1 s).
pub const POSTURE_RATE_PER_S: f32 = 1.0;

/// Gamepad stick dead zone.
pub const DEAD_ZONE: f32 = 0.15;

/// The keys the viewer listens to, independent of the window library.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Key {
    /// W: forward.
    W,
    /// S: back.
    S,
    /// A: left.
    A,
    /// D: right.
    D,
    /// Q: turn left.
    Q,
    /// E: turn right.
    E,
    /// R: raise the body.
    R,
    /// F: lower the body.
    F,
    /// Up arrow: pitch nose down.
    Up,
    /// Down arrow: pitch nose up.
    Down,
    /// Left arrow: roll left.
    Left,
    /// Right arrow: roll right.
    Right,
    /// Z: yaw left.
    Z,
    /// C: yaw right.
    C,
    /// 1–6: select a gait (the index into [`Gait::NAMED`], 0-based).
    Gait(u8),
    /// Space: stand.
    Space,
    /// H: home.
    H,
    /// L: log on/off.
    L,
    /// Escape: quit.
    Escape,
    /// Tab: show / hide the HUD.
    Tab,
    /// P: push the robot (on the physics).
    P,
    /// Backspace: reset the robot (on the physics).
    Backspace,
}

impl Key {
    const HELD: [Key; 14] = [
        Key::W,
        Key::S,
        Key::A,
        Key::D,
        Key::Q,
        Key::E,
        Key::R,
        Key::F,
        Key::Up,
        Key::Down,
        Key::Left,
        Key::Right,
        Key::Z,
        Key::C,
    ];

    fn bit(self) -> u32 {
        Key::HELD
            .iter()
            .position(|k| *k == self)
            .map_or(0, |i| 1 << i)
    }
}

/// The key of a winit key code, if the viewer uses it.
pub fn key_from_winit(code: winit::keyboard::KeyCode) -> Option<Key> {
    use winit::keyboard::KeyCode as K;
    Some(match code {
        K::KeyW => Key::W,
        K::KeyS => Key::S,
        K::KeyA => Key::A,
        K::KeyD => Key::D,
        K::KeyQ => Key::Q,
        K::KeyE => Key::E,
        K::KeyR => Key::R,
        K::KeyF => Key::F,
        K::ArrowUp => Key::Up,
        K::ArrowDown => Key::Down,
        K::ArrowLeft => Key::Left,
        K::ArrowRight => Key::Right,
        K::KeyZ => Key::Z,
        K::KeyC => Key::C,
        K::Digit1 | K::Numpad1 => Key::Gait(0),
        K::Digit2 | K::Numpad2 => Key::Gait(1),
        K::Digit3 | K::Numpad3 => Key::Gait(2),
        K::Digit4 | K::Numpad4 => Key::Gait(3),
        K::Digit5 | K::Numpad5 => Key::Gait(4),
        K::Digit6 | K::Numpad6 => Key::Gait(5),
        K::Space => Key::Space,
        K::KeyH => Key::H,
        K::KeyL => Key::L,
        K::Escape => Key::Escape,
        K::Tab => Key::Tab,
        K::KeyP => Key::P,
        K::Backspace => Key::Backspace,
        _ => return None,
    })
}

/// What a key asks of the application beyond the command.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Action {
    /// Start or stop the log.
    ToggleLog,
    /// Quit.
    Quit,
    /// Show or hide the HUD.
    ToggleHud,
    /// The source started over (a reset robot): the trails and plots are stale.
    Restart,
}

/// The key help shown in the HUD and the README.
pub const KEY_HELP: &[(&str, &str)] = &[
    ("W / S", "forward / back"),
    ("A / D", "left / right"),
    ("Q / E", "turn left / right"),
    ("R / F", "height up / down"),
    ("Up / Down", "pitch"),
    ("Left / Right", "roll"),
    ("Z / C", "yaw"),
    ("1-6", "walk trot pace canter jack-sparrow bound"),
    ("Space", "stop, stand"),
    ("H", "home, level posture"),
    ("L", "start / stop log"),
    ("Esc", "quit"),
    ("Tab", "hide / show the HUD"),
    ("mouse", "drag: orbit, right drag: pan, wheel: zoom"),
];

/// The operator's controls: held keys, the steering they and the sliders set, gait and mode.
#[derive(Clone, Debug, PartialEq)]
pub struct Controls {
    held: u32,
    /// The steering targets (what the sliders show).
    pub steering: Steering,
    /// The selected gait.
    pub gait: Gait,
    /// The selected mode.
    pub mode: Mode,
}

impl Default for Controls {
    fn default() -> Self {
        Controls {
            held: 0,
            steering: Steering::STAND,
            gait: Gait::Walk,
            mode: Mode::Walk,
        }
    }
}

fn axis(positive: bool, negative: bool) -> f32 {
    f32::from(u8::from(positive)) - f32::from(u8::from(negative))
}

impl Controls {
    /// True while `key` is held.
    pub fn is_held(&self, key: Key) -> bool {
        self.held & key.bit() != 0
    }

    /// A key went down (`pressed`) or up. Returns what the application must do, if anything.
    pub fn key(&mut self, key: Key, pressed: bool) -> Option<Action> {
        let bit = key.bit();
        if bit != 0 {
            if pressed {
                self.held |= bit;
            } else {
                self.held &= !bit;
            }
        }
        match key {
            Key::W | Key::S | Key::A | Key::D | Key::Q | Key::E => {
                let s = &mut self.steering;
                s.forward = axis(self.held & Key::W.bit() != 0, self.held & Key::S.bit() != 0);
                s.left = axis(self.held & Key::A.bit() != 0, self.held & Key::D.bit() != 0);
                s.turn = axis(self.held & Key::Q.bit() != 0, self.held & Key::E.bit() != 0);
                if pressed {
                    self.mode = Mode::Walk;
                }
                None
            }
            Key::Gait(i) if pressed => {
                if let Some(g) = Gait::NAMED.get(usize::from(i)) {
                    self.gait = *g;
                    self.mode = Mode::Walk;
                }
                None
            }
            Key::Space if pressed => {
                self.release_all();
                self.mode = Mode::Stand;
                None
            }
            Key::H if pressed => {
                self.release_all();
                self.level_posture();
                self.mode = Mode::Home;
                None
            }
            Key::L if pressed => Some(Action::ToggleLog),
            Key::Escape if pressed => Some(Action::Quit),
            Key::Tab if pressed => Some(Action::ToggleHud),
            _ => None,
        }
    }

    /// Releases every held key (the window lost focus, or Space or H stopped the robot): no
    /// key stays stuck down, and motion stops.
    pub fn release_all(&mut self) {
        self.held = 0;
        self.stop_motion();
    }

    /// Height, roll, pitch, yaw and shift back to neutral; speed, ramp and slew stay.
    fn level_posture(&mut self) {
        let s = &mut self.steering;
        for v in [
            &mut s.height,
            &mut s.roll,
            &mut s.pitch,
            &mut s.yaw,
            &mut s.shift_x,
            &mut s.shift_y,
        ] {
            *v = 0.0;
        }
    }

    fn stop_motion(&mut self) {
        self.steering.forward = 0.0;
        self.steering.left = 0.0;
        self.steering.turn = 0.0;
    }

    /// Advances the integrating posture keys by `dt_s` seconds.
    pub fn update(&mut self, dt_s: f32) {
        let step = POSTURE_RATE_PER_S * dt_s.max(0.0);
        let h = self.held;
        let held = |k: Key| h & k.bit() != 0;
        let s = &mut self.steering;
        let nudge = |v: &mut f32, up: Key, down: Key| {
            *v = (*v + step * axis(held(up), held(down))).clamp(-1.0, 1.0);
        };
        nudge(&mut s.height, Key::R, Key::F);
        nudge(&mut s.pitch, Key::Up, Key::Down);
        nudge(&mut s.roll, Key::Left, Key::Right);
        nudge(&mut s.yaw, Key::Z, Key::C);
    }

    /// Gamepad sticks and triggers (each in `[-1, 1]`, y up positive): left stick walks,
    /// right stick turns (x) and pitches (y), triggers raise and lower the body.
    pub fn gamepad_axes(&mut self, left_x: f32, left_y: f32, right_x: f32, right_y: f32) {
        let dz = |v: f32| {
            if v.abs() < DEAD_ZONE || !v.is_finite() {
                0.0
            } else {
                v.clamp(-1.0, 1.0)
            }
        };
        let s = &mut self.steering;
        s.forward = dz(left_y);
        s.left = dz(-left_x);
        s.turn = dz(-right_x);
        s.pitch = dz(-right_y);
        if s.forward != 0.0 || s.left != 0.0 || s.turn != 0.0 {
            self.mode = Mode::Walk;
        }
    }

    /// The command to pass to the core this tick.
    pub fn command(&self) -> Command {
        Command {
            steering: self.steering,
            gait: self.gait,
            mode: self.mode,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn press(c: &mut Controls, k: Key) -> Option<Action> {
        c.key(k, true)
    }

    #[test]
    fn motion_keys_are_momentary() {
        let mut c = Controls::default();
        press(&mut c, Key::W);
        assert_eq!(c.command().steering.forward, 1.0);
        press(&mut c, Key::S);
        assert_eq!(c.command().steering.forward, 0.0, "both held cancel");
        c.key(Key::W, false);
        assert_eq!(c.command().steering.forward, -1.0);
        c.key(Key::S, false);
        assert_eq!(c.command().steering.forward, 0.0);
        press(&mut c, Key::A);
        assert_eq!(c.command().steering.left, 1.0);
        press(&mut c, Key::E);
        assert_eq!(c.command().steering.turn, -1.0);
        c.key(Key::E, false);
        press(&mut c, Key::Q);
        assert_eq!(c.command().steering.turn, 1.0);
        assert!(c.is_held(Key::Q) && !c.is_held(Key::E));
    }

    #[test]
    fn posture_keys_integrate_and_stay() {
        let mut c = Controls::default();
        press(&mut c, Key::R);
        c.update(0.25);
        assert!((c.steering.height - 0.25).abs() < 1e-6);
        c.key(Key::R, false);
        c.update(1.0);
        assert!((c.steering.height - 0.25).abs() < 1e-6);
        press(&mut c, Key::F);
        c.update(5.0);
        assert_eq!(c.steering.height, -1.0, "clamped");
        for (key, read) in [
            (Key::Up, (|s: &Steering| s.pitch) as fn(&Steering) -> f32),
            (Key::Left, |s: &Steering| s.roll),
            (Key::Z, |s: &Steering| s.yaw),
        ] {
            let mut c = Controls::default();
            press(&mut c, key);
            c.update(0.5);
            assert!((read(&c.steering) - 0.5).abs() < 1e-6, "{key:?}");
        }
        for (key, read) in [
            (Key::Down, (|s: &Steering| s.pitch) as fn(&Steering) -> f32),
            (Key::Right, |s: &Steering| s.roll),
            (Key::C, |s: &Steering| s.yaw),
        ] {
            let mut c = Controls::default();
            press(&mut c, key);
            c.update(0.5);
            assert!((read(&c.steering) + 0.5).abs() < 1e-6, "{key:?}");
        }
    }

    #[test]
    fn number_keys_pick_gaits_in_named_order() {
        let mut c = Controls::default();
        for (i, gait) in Gait::NAMED.iter().enumerate() {
            press(&mut c, Key::Gait(i as u8));
            assert_eq!(c.command().gait, *gait);
        }
        press(&mut c, Key::Gait(9));
        assert_eq!(c.command().gait, Gait::Bound, "out of range keeps the gait");
    }

    #[test]
    fn space_stands_and_h_homes_and_motion_walks_again() {
        let mut c = Controls::default();
        press(&mut c, Key::W);
        press(&mut c, Key::Space);
        assert_eq!(c.command().mode, Mode::Stand);
        assert_eq!(c.command().steering.forward, 0.0);
        press(&mut c, Key::H);
        assert_eq!(c.command().mode, Mode::Home);
        press(&mut c, Key::D);
        assert_eq!(c.command().mode, Mode::Walk);
        assert_eq!(c.command().steering.left, -1.0);
    }

    #[test]
    fn a_key_held_through_a_stop_does_not_start_the_robot_again() {
        for stop in [Key::Space, Key::H] {
            let mut c = Controls::default();
            press(&mut c, Key::W);
            press(&mut c, Key::R);
            c.update(0.5);
            press(&mut c, stop);
            assert_eq!(c.command().steering.forward, 0.0, "{stop:?}");
            // W is still down; turning now must not bring forward back.
            press(&mut c, Key::Q);
            assert_eq!(c.command().steering.forward, 0.0, "{stop:?}");
            assert_eq!(c.command().steering.turn, 1.0, "{stop:?}");
            c.key(Key::Q, false);
            c.key(Key::W, false);
            c.update(0.5);
            let height = c.command().steering.height;
            assert!(!c.is_held(Key::R), "{stop:?}");
            if stop == Key::H {
                assert_eq!(height, 0.0, "home levels the posture");
            } else {
                assert!(
                    (height - 0.5).abs() < 1e-6,
                    "stand keeps the posture: {height}"
                );
            }
        }
    }

    #[test]
    fn home_levels_the_posture_and_keeps_the_speed() {
        let mut c = Controls::default();
        c.steering.speed_mps = 0.2;
        for k in [Key::R, Key::Up, Key::Left, Key::Z] {
            press(&mut c, k);
        }
        c.update(0.3);
        press(&mut c, Key::H);
        assert_eq!(
            c.steering,
            Steering {
                speed_mps: 0.2,
                ..Steering::STAND
            }
        );
        // The next walk starts from the level posture the sliders show.
        press(&mut c, Key::W);
        c.update(0.1);
        let s = c.command().steering;
        assert_eq!((s.height, s.pitch, s.roll, s.yaw), (0.0, 0.0, 0.0, 0.0));
        assert_eq!(c.command().mode, Mode::Walk);
    }

    #[test]
    fn log_and_quit_are_actions() {
        let mut c = Controls::default();
        assert_eq!(press(&mut c, Key::L), Some(Action::ToggleLog));
        assert_eq!(c.key(Key::L, false), None);
        assert_eq!(press(&mut c, Key::Escape), Some(Action::Quit));
        assert_eq!(press(&mut c, Key::Tab), Some(Action::ToggleHud));
        assert_eq!(press(&mut c, Key::W), None);
    }

    #[test]
    fn the_command_is_always_valid() {
        let mut c = Controls::default();
        for k in Key::HELD {
            press(&mut c, k);
        }
        c.update(100.0);
        assert_eq!(
            c.command().validate(&quadwalk_core::RobotConfig::SEED),
            Ok(())
        );
    }

    #[test]
    fn gamepad_sticks_have_a_dead_zone() {
        let mut c = Controls::default();
        c.gamepad_axes(0.1, 0.9, -0.5, 0.05);
        assert_eq!(c.steering.forward, 0.9);
        assert_eq!(c.steering.left, 0.0);
        assert_eq!(c.steering.turn, 0.5);
        assert_eq!(c.steering.pitch, 0.0);
        c.gamepad_axes(f32::NAN, 2.0, 0.0, 0.0);
        assert_eq!(c.steering.forward, 1.0);
        assert_eq!(c.steering.left, 0.0);
    }

    #[test]
    fn winit_codes_map_to_keys() {
        use winit::keyboard::KeyCode as K;
        assert_eq!(key_from_winit(K::KeyW), Some(Key::W));
        assert_eq!(key_from_winit(K::Digit6), Some(Key::Gait(5)));
        assert_eq!(key_from_winit(K::ArrowLeft), Some(Key::Left));
        assert_eq!(key_from_winit(K::KeyX), None);
    }
}
