//! Headless scripts: a TOML list of timed commands (docs/design.md §7.1), parsed and validated up front.
//!
//! ```toml
//! duration = 30.0            # seconds of simulated time
//! rate = 100                 # control ticks per second (optional: --rate, default 100)
//! [settings]                 # optional overrides of the robot's gait parameters
//! stance_fraction = 0.75
//! com_compensation = false
//! [[command]]
//! t = 0.0
//! gait = "walk"
//! steer = { speed = 0.2, forward = 1.0 }
//! [[command]]
//! t = 20.0
//! action = "stand"           # "stand", "home" or "walk" (the default)
//! [world]                    # optional, for --physics runs only
//! friction = 0.8             # ground friction coefficient
//! slope = { angle = 0.1745, start = 0.3, direction = 0.0 }   # or step = { height = 0.015 },
//!                            # or rough = { height = 0.01, seed = 1, cell = 0.05, length = 2, width = 1 }
//! ```
//!
//! Each `[[command]]` changes the running command at time `t`: `gait` switches the gait, `steer`
//! replaces the whole steering (inputs it leaves out take [`Steering::STAND`]'s values) and
//! `action` sets the mode (`walk` unless given). What an entry leaves out stays as it was.
//!
//! Every problem is reported as one [`ScriptError`], `FILE:LINE: message`, with the line taken
//! from the TOML span of the offending key or value. Unknown keys are errors.

use quadwalk_core::{
    Command, ConfigError, ConfigField, Gait, GaitParams, Input, MAX_DT_S, Mode, RobotConfig,
    Steering, SteeringError,
};
use serde::Deserialize;
use std::fmt;
use toml::Spanned;

/// The longest script accepted, seconds of simulated time (a day).
pub const MAX_DURATION_S: f64 = 86_400.0;

/// The highest control rate accepted, Hz.
pub const MAX_RATE_HZ: u32 = 10_000;

/// The lowest control rate accepted, Hz: the core accepts time steps up to [`MAX_DT_S`].
pub fn min_rate_hz() -> u32 {
    (1.0 / MAX_DT_S).ceil() as u32
}

/// A parsed, validated script.
#[derive(Clone, Debug, PartialEq)]
pub struct Script {
    /// The file name as given (errors name it).
    pub file: String,
    /// Simulated time to run, seconds.
    pub duration_s: f64,
    /// Control rate from the script, when it gives one.
    pub rate_hz: Option<u32>,
    /// The line of `rate`, when the script gives one.
    pub rate_line: Option<usize>,
    /// The robot's configuration with the script's `[settings]` applied.
    pub config: RobotConfig,
    /// The `[settings]` keys the script gives, in the file's order.
    pub settings: Vec<Setting>,
    /// The timed commands, in time order, each the full command from its time on.
    pub commands: Vec<TimedCommand>,
    /// The script's `[world]`, for runs on the physics.
    pub world: Option<World>,
}

/// A script's `[world]`: the ground of a run on the physics. Lengths in metres, angles in
/// radians; `start` is the feature's distance ahead of the robot's start along `direction`
/// (radians from the world's x axis, the robot's forward at the start): both default to 0.3 m
/// and 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct World {
    /// The ground's friction coefficient, when the script sets it.
    pub friction: Option<f32>,
    /// The terrain (flat when the table names none).
    pub terrain: quadwalk_physics::Terrain,
    /// The table's line.
    pub line: usize,
}

/// One key of a script's `[settings]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Setting {
    /// The key.
    pub key: SettingKey,
    /// Its value.
    pub value: SettingValue,
    /// Its line.
    pub line: usize,
}

/// The command in force from `t_s` on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimedCommand {
    /// Start time, seconds.
    pub t_s: f64,
    /// The full command.
    pub command: Command,
}

impl Script {
    /// The first `[settings]` key whose value is not `base`'s, as a one-line error
    /// (`FILE:LINE: settings.KEY = V differs from the robot's W`); `None` when every key the
    /// script sets has the robot's value (such a script runs on the robot as it is).
    pub fn settings_differing_from(&self, base: &RobotConfig) -> Option<String> {
        self.settings.iter().find_map(|s| {
            let robot = s.key.get(&base.gait);
            (robot != s.value).then(|| {
                format!(
                    "{}:{}: settings.{} = {} differs from the robot's {robot}",
                    self.file,
                    s.line,
                    s.key.name(),
                    s.value
                )
            })
        })
    }

    /// Number of control ticks at `rate_hz`.
    pub fn ticks(&self, rate_hz: u32) -> u64 {
        (self.duration_s * f64::from(rate_hz)).round() as u64
    }

    /// The command in force at time `t_s` (standing before the first entry).
    pub fn command_at(&self, t_s: f64) -> Command {
        // A tick at `t` sees every entry whose time it has reached (with a little slack for
        // `i / rate` rounding).
        self.commands
            .iter()
            .take_while(|c| c.t_s <= t_s + 1e-9)
            .last()
            .map_or(Command::STAND, |c| c.command)
    }
}

/// A problem in a script: which file, which line, what.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ScriptError {
    /// The file name as given.
    pub file: String,
    /// 1-based line number.
    pub line: usize,
    /// What is wrong, one line.
    pub message: String,
}

impl fmt::Display for ScriptError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}: {}", self.file, self.line, self.message)
    }
}

impl std::error::Error for ScriptError {}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScript {
    duration: Spanned<f64>,
    rate: Option<Spanned<i64>>,
    settings: Option<Spanned<RawSettings>>,
    #[serde(default)]
    command: Vec<Spanned<RawCommand>>,
    world: Option<Spanned<RawWorld>>,
}

/// A terrain feature's start line (defaults: 0.3 m ahead, direction 0).
const DEFAULT_FEATURE_START_M: f32 = 0.3;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawWorld {
    friction: Option<Spanned<f32>>,
    slope: Option<Spanned<RawSlope>>,
    step: Option<Spanned<RawStep>>,
    rough: Option<Spanned<RawRough>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSlope {
    angle: f32,
    start: Option<f32>,
    direction: Option<f32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStep {
    height: f32,
    start: Option<f32>,
    direction: Option<f32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRough {
    height: f32,
    seed: Option<u64>,
    cell: Option<f32>,
    length: Option<f32>,
    width: Option<f32>,
    start: Option<f32>,
    direction: Option<f32>,
}

impl RawWorld {
    /// The world, or the offset and message of its first problem.
    fn world(&self) -> Result<(Option<f32>, quadwalk_physics::Terrain), (usize, String)> {
        use quadwalk_physics::{Feature, Terrain};
        let mut features = Vec::new();
        let place = |start: Option<f32>, direction: Option<f32>, feature| Terrain {
            feature,
            direction_rad: direction.unwrap_or(0.0),
            start_m: start.unwrap_or(DEFAULT_FEATURE_START_M),
        };
        if let Some(s) = &self.slope {
            let r = s.get_ref();
            let feature = Feature::Slope { angle_rad: r.angle };
            features.push((
                s.span().start,
                "slope",
                place(r.start, r.direction, feature),
            ));
        }
        if let Some(s) = &self.step {
            let r = s.get_ref();
            let feature = Feature::Step { height_m: r.height };
            features.push((s.span().start, "step", place(r.start, r.direction, feature)));
        }
        if let Some(s) = &self.rough {
            let r = s.get_ref();
            let feature = Feature::Rough(quadwalk_physics::RoughPatch {
                seed: r.seed.unwrap_or(0),
                height_m: r.height,
                cell_m: r.cell.unwrap_or(0.05),
                length_m: r.length.unwrap_or(2.0),
                width_m: r.width.unwrap_or(1.0),
            });
            features.push((
                s.span().start,
                "rough",
                place(r.start, r.direction, feature),
            ));
        }
        features.sort_by_key(|(at, _, _)| *at);
        if let [_, (at, name, _), ..] = features.as_slice() {
            return Err((
                *at,
                format!("world.{name}: a world has one of slope, step, rough"),
            ));
        }
        let terrain = match features.first() {
            None => Terrain::FLAT,
            Some((at, name, terrain)) => {
                terrain
                    .validate()
                    .map_err(|e| (*at, format!("world.{name}: {e}")))?;
                *terrain
            }
        };
        let friction = match &self.friction {
            None => None,
            Some(f) => {
                let v = *f.get_ref();
                if !(v.is_finite() && (0.0..=2.0).contains(&v)) {
                    return Err((
                        f.span().start,
                        format!("world.friction must be in [0, 2], not {v}"),
                    ));
                }
                Some(v)
            }
        };
        Ok((friction, terrain))
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSettings {
    stance_fraction: Option<Spanned<f32>>,
    com_compensation: Option<Spanned<bool>>,
    stride_m: Option<Spanned<f32>>,
    swing_height_front_m: Option<Spanned<f32>>,
    swing_height_rear_m: Option<Spanned<f32>>,
    max_turn_radius_m: Option<Spanned<f32>>,
    min_turn_radius_m: Option<Spanned<f32>>,
    max_speed_mps: Option<Spanned<f32>>,
    stability_margin_m: Option<Spanned<f32>>,
}

impl RawSettings {
    /// The keys the script gives, with their values and where they are, in the file's order.
    fn given(&self) -> Vec<(SettingKey, SettingValue, usize)> {
        let number = |key, v: &Option<Spanned<f32>>| {
            v.as_ref()
                .map(|v| (key, SettingValue::Number(*v.get_ref()), v.span().start))
        };
        let mut given: Vec<_> = [
            number(SettingKey::StanceFraction, &self.stance_fraction),
            self.com_compensation.as_ref().map(|v| {
                (
                    SettingKey::ComCompensation,
                    SettingValue::Flag(*v.get_ref()),
                    v.span().start,
                )
            }),
            number(SettingKey::Stride, &self.stride_m),
            number(SettingKey::SwingHeightFront, &self.swing_height_front_m),
            number(SettingKey::SwingHeightRear, &self.swing_height_rear_m),
            number(SettingKey::MaxTurnRadius, &self.max_turn_radius_m),
            number(SettingKey::MinTurnRadius, &self.min_turn_radius_m),
            number(SettingKey::MaxSpeed, &self.max_speed_mps),
            number(SettingKey::StabilityMargin, &self.stability_margin_m),
        ]
        .into_iter()
        .flatten()
        .collect();
        given.sort_by_key(|(_, _, at)| *at);
        given
    }
}

/// A key of a script's `[settings]`: one of the robot's gait parameters.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SettingKey {
    /// `stance_fraction`
    StanceFraction,
    /// `com_compensation`
    ComCompensation,
    /// `stride_m`
    Stride,
    /// `swing_height_front_m`
    SwingHeightFront,
    /// `swing_height_rear_m`
    SwingHeightRear,
    /// `max_turn_radius_m`
    MaxTurnRadius,
    /// `min_turn_radius_m`
    MinTurnRadius,
    /// `max_speed_mps`
    MaxSpeed,
    /// `stability_margin_m`
    StabilityMargin,
}

/// The value of a `[settings]` key.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SettingValue {
    /// A number (metres, m/s or a fraction).
    Number(f32),
    /// `com_compensation`.
    Flag(bool),
}

impl fmt::Display for SettingValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SettingValue::Number(v) => write!(f, "{v}"),
            SettingValue::Flag(v) => write!(f, "{v}"),
        }
    }
}

impl SettingKey {
    /// The key as a script writes it.
    pub fn name(self) -> &'static str {
        match self {
            SettingKey::StanceFraction => "stance_fraction",
            SettingKey::ComCompensation => "com_compensation",
            SettingKey::Stride => "stride_m",
            SettingKey::SwingHeightFront => "swing_height_front_m",
            SettingKey::SwingHeightRear => "swing_height_rear_m",
            SettingKey::MaxTurnRadius => "max_turn_radius_m",
            SettingKey::MinTurnRadius => "min_turn_radius_m",
            SettingKey::MaxSpeed => "max_speed_mps",
            SettingKey::StabilityMargin => "stability_margin_m",
        }
    }

    fn number(self, gait: &mut GaitParams) -> Option<&mut f32> {
        Some(match self {
            SettingKey::StanceFraction => &mut gait.stance_fraction,
            SettingKey::ComCompensation => return None,
            SettingKey::Stride => &mut gait.stride_m,
            SettingKey::SwingHeightFront => &mut gait.swing_height_front_m,
            SettingKey::SwingHeightRear => &mut gait.swing_height_rear_m,
            SettingKey::MaxTurnRadius => &mut gait.max_turn_radius_m,
            SettingKey::MinTurnRadius => &mut gait.min_turn_radius_m,
            SettingKey::MaxSpeed => &mut gait.max_speed_mps,
            SettingKey::StabilityMargin => &mut gait.stability_margin_m,
        })
    }

    /// The key's value in `gait`.
    pub fn get(self, gait: &GaitParams) -> SettingValue {
        let mut gait = *gait;
        match self.number(&mut gait) {
            Some(v) => SettingValue::Number(*v),
            None => SettingValue::Flag(gait.com_compensation),
        }
    }

    fn set(self, gait: &mut GaitParams, value: SettingValue) {
        match (self.number(gait), value) {
            (Some(slot), SettingValue::Number(v)) => *slot = v,
            (None, SettingValue::Flag(v)) => gait.com_compensation = v,
            // The raw settings pair every key with its own type.
            _ => {}
        }
    }

    /// What the key must be, in the script's words, given the other settings in `gait`.
    fn rule(self, gait: &GaitParams) -> String {
        match self {
            SettingKey::StanceFraction => "must be in [0.5, 1)".to_owned(),
            SettingKey::Stride | SettingKey::MaxSpeed | SettingKey::MinTurnRadius => {
                "must be positive".to_owned()
            }
            SettingKey::SwingHeightFront
            | SettingKey::SwingHeightRear
            | SettingKey::StabilityMargin => "must be at least 0".to_owned(),
            SettingKey::MaxTurnRadius => format!(
                "must be greater than min_turn_radius_m ({})",
                gait.min_turn_radius_m
            ),
            SettingKey::ComCompensation => "must be true or false".to_owned(),
        }
    }
}

/// The `[settings]` key a configuration error of the gait is about, given what the script set.
fn setting_at_fault(
    error: ConfigError,
    given: &[(SettingKey, SettingValue, usize)],
    gait: &GaitParams,
) -> Option<SettingKey> {
    let is_given = |key| given.iter().any(|(k, _, _)| *k == key);
    Some(match error {
        ConfigError::OutOfRange(ConfigField::StanceFraction) => SettingKey::StanceFraction,
        ConfigError::NotPositive(ConfigField::Stride) => SettingKey::Stride,
        ConfigError::NotPositive(ConfigField::MaxSpeed) => SettingKey::MaxSpeed,
        ConfigError::NotPositive(ConfigField::TurnRadius) => SettingKey::MinTurnRadius,
        ConfigError::OutOfRange(ConfigField::TurnRadius) => {
            if is_given(SettingKey::MaxTurnRadius) || !is_given(SettingKey::MinTurnRadius) {
                SettingKey::MaxTurnRadius
            } else {
                SettingKey::MinTurnRadius
            }
        }
        ConfigError::OutOfRange(ConfigField::SwingHeight) => {
            let front = gait.swing_height_front_m;
            if front.is_finite() && front >= 0.0 {
                SettingKey::SwingHeightRear
            } else {
                SettingKey::SwingHeightFront
            }
        }
        ConfigError::OutOfRange(ConfigField::StabilityMargin) => SettingKey::StabilityMargin,
        _ => return None,
    })
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCommand {
    t: Spanned<f64>,
    gait: Option<Spanned<String>>,
    steer: Option<Spanned<RawSteer>>,
    action: Option<Spanned<String>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSteer {
    forward: Option<f32>,
    left: Option<f32>,
    turn: Option<f32>,
    height: Option<f32>,
    roll: Option<f32>,
    pitch: Option<f32>,
    yaw: Option<f32>,
    shift_x: Option<f32>,
    shift_y: Option<f32>,
    speed: Option<f32>,
    ramp: Option<f32>,
    slew: Option<f32>,
}

impl RawSteer {
    fn steering(&self) -> Steering {
        let d = Steering::STAND;
        Steering {
            forward: self.forward.unwrap_or(d.forward),
            left: self.left.unwrap_or(d.left),
            turn: self.turn.unwrap_or(d.turn),
            height: self.height.unwrap_or(d.height),
            roll: self.roll.unwrap_or(d.roll),
            pitch: self.pitch.unwrap_or(d.pitch),
            yaw: self.yaw.unwrap_or(d.yaw),
            shift_x: self.shift_x.unwrap_or(d.shift_x),
            shift_y: self.shift_y.unwrap_or(d.shift_y),
            speed_mps: self.speed.unwrap_or(d.speed_mps),
            ramp: self.ramp.unwrap_or(d.ramp),
            slew_per_s: self.slew.unwrap_or(d.slew_per_s),
        }
    }
}

/// The script key of a steering input.
pub fn steer_key(input: Input) -> &'static str {
    match input {
        Input::Forward => "forward",
        Input::Left => "left",
        Input::Turn => "turn",
        Input::Height => "height",
        Input::Roll => "roll",
        Input::Pitch => "pitch",
        Input::Yaw => "yaw",
        Input::ShiftX => "shift_x",
        Input::ShiftY => "shift_y",
        Input::Speed => "speed",
        Input::Ramp => "ramp",
        Input::Slew => "slew",
    }
}

/// A steering error in the script's words, e.g. `steer.turn is out of range [-1, 1]`.
pub fn describe_steering_error(error: SteeringError, max_speed_mps: f32) -> String {
    match error {
        SteeringError::NotFinite(input) => format!("steer.{} is not finite", steer_key(input)),
        SteeringError::OutOfRange(input) => {
            let range = match input {
                Input::Speed => format!("[0, {max_speed_mps}] m/s"),
                Input::Ramp => "[0, 1]".to_owned(),
                Input::Slew => "(0, inf) per second".to_owned(),
                _ => "[-1, 1]".to_owned(),
            };
            format!("steer.{} is out of range {range}", steer_key(input))
        }
    }
}

/// The 1-based line of byte offset `offset` in `text`.
fn line_of(text: &str, offset: usize) -> usize {
    let end = offset.min(text.len());
    text.as_bytes()[..end]
        .iter()
        .filter(|b| **b == b'\n')
        .count()
        + 1
}

/// Parses and validates a script. `file` names it in errors; `base` is the robot the script
/// runs on (its `[settings]` are applied to a copy).
pub fn parse(text: &str, file: &str, base: &RobotConfig) -> Result<Script, ScriptError> {
    let err = |offset: usize, message: String| ScriptError {
        file: file.to_owned(),
        line: line_of(text, offset),
        message,
    };
    let raw: RawScript = toml::from_str(text).map_err(|e| {
        let offset = e.span().map_or(0, |s| s.start);
        // toml's messages are one line; keep only that line in any case.
        let message = e.message().lines().next().unwrap_or("invalid TOML").trim();
        err(offset, message.to_owned())
    })?;

    let duration_s = *raw.duration.get_ref();
    if !(duration_s.is_finite() && duration_s > 0.0 && duration_s <= MAX_DURATION_S) {
        return Err(err(
            raw.duration.span().start,
            format!("duration must be in (0, {MAX_DURATION_S}] seconds, not {duration_s}"),
        ));
    }
    let rate_hz = match &raw.rate {
        None => None,
        Some(rate) => {
            let value = *rate.get_ref();
            let lo = i64::from(min_rate_hz());
            if !(lo..=i64::from(MAX_RATE_HZ)).contains(&value) {
                return Err(err(
                    rate.span().start,
                    format!("rate must be an integer in [{lo}, {MAX_RATE_HZ}] Hz, not {value}"),
                ));
            }
            u32::try_from(value).ok()
        }
    };

    let mut config = *base;
    let mut settings = Vec::new();
    if let Some(table) = &raw.settings {
        let given = table.get_ref().given();
        for &(key, value, _) in &given {
            key.set(&mut config.gait, value);
        }
        if let Err(e) = config.validate() {
            let fault = setting_at_fault(e, &given, &config.gait);
            return Err(match fault {
                Some(key) => {
                    let at = given
                        .iter()
                        .find(|(k, _, _)| *k == key)
                        .map_or(table.span().start, |(_, _, at)| *at);
                    err(
                        at,
                        format!(
                            "settings.{} {}, not {}",
                            key.name(),
                            key.rule(&config.gait),
                            key.get(&config.gait)
                        ),
                    )
                }
                None => err(table.span().start, format!("settings: {e}")),
            });
        }
        settings = given
            .into_iter()
            .map(|(key, value, at)| Setting {
                key,
                value,
                line: line_of(text, at),
            })
            .collect();
    }

    let mut commands = Vec::with_capacity(raw.command.len());
    let mut current = Command::STAND;
    let mut last_t = 0.0f64;
    for entry in &raw.command {
        let c = entry.get_ref();
        let t = *c.t.get_ref();
        let t_at = c.t.span().start;
        if !(t.is_finite() && t >= 0.0 && t <= duration_s) {
            return Err(err(
                t_at,
                format!("t = {t} is outside the script's [0, {duration_s}] seconds"),
            ));
        }
        if t < last_t {
            return Err(err(
                t_at,
                format!("t = {t} is earlier than the command before it (t = {last_t})"),
            ));
        }
        last_t = t;
        if c.gait.is_none() && c.steer.is_none() && c.action.is_none() {
            return Err(err(
                entry.span().start,
                "command has none of gait, steer, action".to_owned(),
            ));
        }
        if let Some(gait) = &c.gait {
            current.gait = Gait::from_name(gait.get_ref()).ok_or_else(|| {
                let names: Vec<&str> = Gait::NAMED.iter().map(|g| g.name()).collect();
                err(
                    gait.span().start,
                    format!(
                        "unknown gait \"{}\", expected one of {}",
                        gait.get_ref(),
                        names.join(", ")
                    ),
                )
            })?;
        }
        if let Some(steer) = &c.steer {
            let steering = steer.get_ref().steering();
            steering.validate(config.gait.max_speed_mps).map_err(|e| {
                err(
                    steer.span().start,
                    describe_steering_error(e, config.gait.max_speed_mps),
                )
            })?;
            current.steering = steering;
        }
        current.mode = match &c.action {
            None => Mode::Walk,
            Some(action) => match action.get_ref().as_str() {
                "walk" => Mode::Walk,
                "stand" => Mode::Stand,
                "home" => Mode::Home,
                other => {
                    return Err(err(
                        action.span().start,
                        format!("unknown action \"{other}\", expected walk, stand or home"),
                    ));
                }
            },
        };
        commands.push(TimedCommand {
            t_s: t,
            command: current,
        });
    }
    let world = match &raw.world {
        None => None,
        Some(w) => {
            let (friction, terrain) = w.get_ref().world().map_err(|(at, m)| err(at, m))?;
            Some(World {
                friction,
                terrain,
                line: line_of(text, w.span().start),
            })
        }
    };
    Ok(Script {
        file: file.to_owned(),
        duration_s,
        rate_hz,
        rate_line: raw.rate.as_ref().map(|r| line_of(text, r.span().start)),
        config,
        settings,
        commands,
        world,
    })
}

/// Reads and parses a script file; I/O errors name the file too (line 1 unless... there is none).
pub fn load(path: &std::path::Path, base: &RobotConfig) -> Result<Script, crate::Error> {
    let text = std::fs::read_to_string(path).map_err(|source| crate::Error::ScriptFile {
        path: path.to_owned(),
        source,
    })?;
    Ok(parse(&text, &path.display().to_string(), base)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    const BASE: RobotConfig = RobotConfig::SEED;

    fn ok(text: &str) -> Script {
        match parse(text, "s.toml", &BASE) {
            Ok(s) => s,
            Err(e) => panic!("unexpected error: {e}"),
        }
    }

    /// Every error path goes through here: the whole one-line message is checked.
    fn check_err(text: &str, expected: &str) {
        match parse(text, "s.toml", &BASE) {
            Ok(_) => panic!("expected an error: {expected}"),
            Err(e) => {
                let got = e.to_string();
                assert!(!got.contains('\n'), "not one line: {got:?}");
                assert_eq!(got, expected);
            }
        }
    }

    const DESIGN_EXAMPLE: &str = r#"
duration = 30.0            # seconds of simulated time
rate = 100                 # control ticks per second
[settings]                 # optional overrides of the robot's gait parameters
stance_fraction = 0.75     # the seed's value
com_compensation = false
[[command]]
t = 0.0
gait = "walk"
steer = { speed = 0.2, forward = 1.0 }
[[command]]
t = 10.0
steer = { speed = 0.2, forward = 0.5, turn = 0.5 }
[[command]]
t = 20.0
action = "stand"           # or "home"
"#;

    #[test]
    fn the_design_example_parses() {
        let s = ok(DESIGN_EXAMPLE);
        assert_eq!(s.duration_s, 30.0);
        assert_eq!(s.rate_hz, Some(100));
        assert_eq!(s.ticks(100), 3000);
        assert_eq!(s.config.gait.stance_fraction, 0.75);
        assert!(!s.config.gait.com_compensation);
        assert_eq!(s.commands.len(), 3);
        let first = s.command_at(0.0);
        assert_eq!(first.gait, Gait::Walk);
        assert_eq!(first.steering.forward, 1.0);
        assert_eq!(first.mode, Mode::Walk);
        let second = s.command_at(15.0);
        assert_eq!(second.steering.turn, 0.5);
        let third = s.command_at(25.0);
        assert_eq!(third.mode, Mode::Stand);
        // The stand keeps the steering it had.
        assert_eq!(third.steering.turn, 0.5);
    }

    #[test]
    fn before_the_first_command_the_robot_stands() {
        let s = ok("duration = 2.0\n[[command]]\nt = 1.0\ngait = \"trot\"\n");
        assert_eq!(s.command_at(0.5), Command::STAND);
        assert_eq!(s.command_at(1.0).gait, Gait::Trot);
        assert_eq!(s.rate_hz, None);
    }

    #[test]
    fn the_shipped_example_parses() {
        let text = include_str!("../scripts/walk.toml");
        let s = ok(text);
        assert!(s.commands.len() >= 3);
    }

    #[test]
    fn toml_syntax_errors_give_the_line() {
        check_err(
            "duration = 1.0\nrate = = 3\n",
            "s.toml:2: extra `=`, expected nothing",
        );
    }

    #[test]
    fn missing_duration_is_named() {
        check_err("rate = 100\n", "s.toml:1: missing field `duration`");
    }

    #[test]
    fn unknown_keys_are_rejected_everywhere() {
        check_err(
            "duration = 1.0\nspeed = 3\n",
            "s.toml:2: unknown field `speed`, expected one of `duration`, `rate`, `settings`, `command`, `world`",
        );
        check_err(
            "duration = 1.0\n[settings]\nstance = 0.8\n",
            "s.toml:3: unknown field `stance`, expected one of `stance_fraction`, `com_compensation`, `stride_m`, `swing_height_front_m`, `swing_height_rear_m`, `max_turn_radius_m`, `min_turn_radius_m`, `max_speed_mps`, `stability_margin_m`",
        );
        check_err(
            "duration = 1.0\n[[command]]\nt = 0.0\nwhen = 1\n",
            "s.toml:4: unknown field `when`, expected one of `t`, `gait`, `steer`, `action`",
        );
        check_err(
            "duration = 1.0\n[[command]]\nt = 0.0\nsteer = { fwd = 1.0 }\n",
            "s.toml:4: unknown field `fwd`, expected one of `forward`, `left`, `turn`, `height`, `roll`, `pitch`, `yaw`, `shift_x`, `shift_y`, `speed`, `ramp`, `slew`",
        );
    }

    #[test]
    fn wrong_types_are_named() {
        check_err(
            "duration = \"long\"\n",
            "s.toml:1: invalid type: string \"long\", expected f64",
        );
        check_err(
            "duration = 1.0\nrate = 100.5\n",
            "s.toml:2: invalid type: floating point `100.5`, expected i64",
        );
    }

    #[test]
    fn duration_and_rate_are_bounded() {
        check_err(
            "duration = -1.0\n",
            "s.toml:1: duration must be in (0, 86400] seconds, not -1",
        );
        check_err(
            "duration = 1.0\nrate = 5\n",
            "s.toml:2: rate must be an integer in [20, 10000] Hz, not 5",
        );
    }

    #[test]
    fn command_times_are_checked() {
        check_err(
            "duration = 1.0\n[[command]]\nt = 2.0\naction = \"stand\"\n",
            "s.toml:3: t = 2 is outside the script's [0, 1] seconds",
        );
        check_err(
            "duration = 9.0\n[[command]]\nt = 2.0\naction = \"stand\"\n[[command]]\nt = 1.0\naction = \"walk\"\n",
            "s.toml:6: t = 1 is earlier than the command before it (t = 2)",
        );
        check_err(
            "duration = 1.0\n[[command]]\naction = \"stand\"\n",
            "s.toml:2: missing field `t`",
        );
    }

    #[test]
    fn empty_commands_are_rejected() {
        check_err(
            "duration = 1.0\n[[command]]\nt = 0.5\n",
            "s.toml:2: command has none of gait, steer, action",
        );
    }

    #[test]
    fn unknown_gaits_and_actions_are_named() {
        check_err(
            "duration = 1.0\n[[command]]\nt = 0.0\ngait = \"gallop\"\n",
            "s.toml:4: unknown gait \"gallop\", expected one of walk, trot, pace, canter, jack-sparrow, bound",
        );
        check_err(
            "duration = 1.0\n[[command]]\nt = 0.0\naction = \"sit\"\n",
            "s.toml:4: unknown action \"sit\", expected walk, stand or home",
        );
    }

    #[test]
    fn steering_is_validated_by_the_core() {
        check_err(
            "duration = 1.0\n[[command]]\nt = 0.0\nsteer = { turn = 1.5 }\n",
            "s.toml:4: steer.turn is out of range [-1, 1]",
        );
        check_err(
            "duration = 1.0\n[[command]]\nt = 0.0\nsteer = { speed = 3.0 }\n",
            "s.toml:4: steer.speed is out of range [0, 0.4] m/s",
        );
        check_err(
            "duration = 1.0\n[[command]]\nt = 0.0\nsteer = { slew = 0.0 }\n",
            "s.toml:4: steer.slew is out of range (0, inf) per second",
        );
        check_err(
            "duration = 1.0\n[[command]]\nt = 0.0\nsteer = { ramp = nan }\n",
            "s.toml:4: steer.ramp is not finite",
        );
    }

    #[test]
    fn settings_errors_name_the_key_and_its_range_as_the_script_writes_them() {
        check_err(
            "duration = 1.0\n\n[settings]\nstance_fraction = 1.2\n",
            "s.toml:4: settings.stance_fraction must be in [0.5, 1), not 1.2",
        );
        check_err(
            "duration = 1.0\n[settings]\nstride_m = 0.0\n",
            "s.toml:3: settings.stride_m must be positive, not 0",
        );
        check_err(
            "duration = 1.0\n[settings]\ncom_compensation = true\nswing_height_rear_m = -0.01\n",
            "s.toml:4: settings.swing_height_rear_m must be at least 0, not -0.01",
        );
        check_err(
            "duration = 1.0\n[settings]\nmin_turn_radius_m = 0.1\nmax_turn_radius_m = 0.05\n",
            "s.toml:4: settings.max_turn_radius_m must be greater than min_turn_radius_m (0.1), not 0.05",
        );
        check_err(
            "duration = 1.0\n[settings]\nstability_margin_m = nan\n",
            "s.toml:3: settings.stability_margin_m must be at least 0, not NaN",
        );
    }

    #[test]
    fn settings_equal_to_the_robots_are_no_difference() {
        let same = format!(
            "duration = 1.0\nrate = 50\n[settings]\nstance_fraction = {}\ncom_compensation = {}\n",
            BASE.gait.stance_fraction, BASE.gait.com_compensation
        );
        let s = ok(&same);
        assert_eq!(s.config, BASE);
        assert_eq!(s.settings.len(), 2);
        assert_eq!(s.rate_line, Some(2));
        assert_eq!(s.settings_differing_from(&BASE), None);
        let other = ok("duration = 1.0\n[settings]\nstride_m = 0.05\ncom_compensation = false\n");
        assert_eq!(
            other.settings_differing_from(&BASE).as_deref(),
            Some(format!(
                "s.toml:3: settings.stride_m = 0.05 differs from the robot's {}",
                BASE.gait.stride_m
            ))
            .as_deref()
        );
    }

    #[test]
    fn settings_raise_the_speed_limit_for_later_steering() {
        let s = ok(
            "duration = 1.0\n[settings]\nmax_speed_mps = 0.6\n[[command]]\nt = 0.0\nsteer = { speed = 0.5, forward = 1.0 }\n",
        );
        assert_eq!(s.command_at(0.0).steering.speed_mps, 0.5);
    }

    #[test]
    fn line_numbers_count_newlines() {
        assert_eq!(line_of("a\nb\nc", 0), 1);
        assert_eq!(line_of("a\nb\nc", 2), 2);
        assert_eq!(line_of("a\nb\nc", 99), 3);
    }

    #[test]
    fn a_world_table_sets_the_terrain_and_friction() {
        use quadwalk_physics::{Feature, Terrain};
        let s = ok("duration = 5.0\n[world]\nfriction = 0.5\nslope = { angle = 0.1745 }\n");
        let w = s.world.unwrap();
        assert_eq!(w.friction, Some(0.5));
        assert_eq!(w.line, 2);
        assert_eq!(
            w.terrain,
            Terrain {
                feature: Feature::Slope { angle_rad: 0.1745 },
                direction_rad: 0.0,
                start_m: 0.3
            }
        );
        let s = ok("duration = 5.0\n[world]\nrough = { height = 0.01, seed = 4, start = 1.0 }\n");
        assert!(matches!(
            s.world.unwrap().terrain.feature,
            Feature::Rough(quadwalk_physics::RoughPatch { seed: 4, .. })
        ));
        assert_eq!(ok("duration = 5.0\n").world, None);
    }

    #[test]
    fn a_bad_world_names_its_line() {
        check_err(
            "duration = 5.0\n[world]\nslope = { angle = 0.1 }\nstep = { height = 0.01 }\n",
            "s.toml:4: world.step: a world has one of slope, step, rough",
        );
        check_err(
            "duration = 5.0\n[world]\nstep = { height = 0.5 }\n",
            "s.toml:3: world.step: a step's height must be within ±0.2 m",
        );
        check_err(
            "duration = 5.0\n[world]\nfriction = -1\n",
            "s.toml:3: world.friction must be in [0, 2], not -1",
        );
        check_err(
            "duration = 5.0\n[world]\nslope = { angel = 0.1 }\n",
            "s.toml:3: unknown field `angel`, expected one of `angle`, `start`, `direction`",
        );
    }
}
