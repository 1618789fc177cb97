//! The robot application: boot sequence, command handling, watchdog and the control step.

use crate::bus::{OSCILLATOR_START_US, ServoBus};
use crate::protocol::{self, Line, LineBuffer, ParseError, Request};
use crate::time::Instant;
use core::fmt::Write;
use quadwalk_core::{
    Body, BodyState, Command, CommandError, ConfigError, JointCommand, Mode, RobotConfig,
};

/// The robot application's own settings (the robot's geometry and servos are its
/// [`RobotConfig`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Settings {
    /// Control steps per second; each step advances the body by `1 / control_rate_hz` seconds.
    /// 20..=1000 (the core accepts time steps up to 50 ms).
    pub control_rate_hz: u32,
    /// Stop walking and stand when no valid command arrived for this long, milliseconds.
    pub watchdog_ms: u32,
    /// How long the servos hold the home pulses at boot before the timed move to the walking
    /// position (they have no position feedback: this is the time to get there), milliseconds.
    pub home_hold_ms: u32,
    /// Control steps between telemetry lines at boot; 0: none (the `t` command changes it).
    pub telemetry_every: u32,
}

impl Settings {
    /// 100 Hz control, 250 ms watchdog, 1 s at home, telemetry at 10 Hz.
    pub const DEFAULT: Settings = Settings {
        control_rate_hz: 100,
        watchdog_ms: 250,
        home_hold_ms: 1_000,
        telemetry_every: 10,
    };

    /// The control step's period, microseconds.
    pub const fn period_us(&self) -> u64 {
        if self.control_rate_hz == 0 {
            0
        } else {
            1_000_000 / self.control_rate_hz as u64
        }
    }

    /// Checks the settings.
    pub fn validate(&self) -> Result<(), SettingsError> {
        if !(20..=1_000).contains(&self.control_rate_hz) {
            return Err(SettingsError::ControlRate);
        }
        if self.watchdog_ms == 0 {
            return Err(SettingsError::Watchdog);
        }
        Ok(())
    }
}

impl Default for Settings {
    fn default() -> Self {
        Settings::DEFAULT
    }
}

/// What is wrong with [`Settings`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SettingsError {
    /// `control_rate_hz` is not in 20..=1000.
    ControlRate,
    /// `watchdog_ms` is zero.
    Watchdog,
}

/// Why [`Robot::new`] failed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RobotError {
    /// The robot configuration is invalid.
    Config(ConfigError),
    /// The application settings are invalid.
    Settings(SettingsError),
}

impl core::fmt::Display for RobotError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            RobotError::Config(e) => write!(f, "robot config: {e}"),
            RobotError::Settings(e) => write!(f, "settings: {e:?}"),
        }
    }
}

/// Which bus operation failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fault {
    /// [`ServoBus::attach`].
    Attach,
    /// [`ServoBus::write_pulses`].
    Write,
    /// [`ServoBus::enable_outputs`].
    Enable,
}

impl Fault {
    /// The fault's name on the wire.
    pub const fn name(self) -> &'static str {
        match self {
            Fault::Attach => "attach",
            Fault::Write => "write",
            Fault::Enable => "enable",
        }
    }
}

/// Where the robot is in its life (the seed's boot, §1.1: attach → home → walking position →
/// commands).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Outputs off; the next step attaches the servos.
    Detached,
    /// The board is configured and its oscillator started at `since`; outputs still off.
    Attached {
        /// When the board was attached.
        since: Instant,
    },
    /// Outputs on at the home pulses since `since`, for [`Settings::home_hold_ms`].
    Homing {
        /// When the outputs were enabled.
        since: Instant,
    },
    /// The timed move from home to the walking position.
    ToWalkingPosition,
    /// In the walking position, accepting commands.
    Ready,
    /// Safe state after a bus fault, until `r`.
    Fault(Fault),
    /// Safe state on request (`x`), until `r`.
    Disarmed,
}

impl Phase {
    /// The phase's name on the wire.
    pub const fn name(self) -> &'static str {
        match self {
            Phase::Detached => "detached",
            Phase::Attached { .. } => "attached",
            Phase::Homing { .. } => "homing",
            Phase::ToWalkingPosition => "to-walking-position",
            Phase::Ready => "ready",
            Phase::Fault(_) => "fault",
            Phase::Disarmed => "disarmed",
        }
    }

    /// True in the safe state (outputs disabled).
    pub const fn is_safe(self) -> bool {
        matches!(
            self,
            Phase::Detached | Phase::Attached { .. } | Phase::Fault(_) | Phase::Disarmed
        )
    }
}

/// Something the robot reports unasked, as an `e <event>` line.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Event {
    /// The board is configured (outputs still off).
    Attached,
    /// Outputs on, servos driven to their home degrees.
    Home,
    /// The walking position is reached: commands are accepted from now on.
    Ready,
    /// No command for [`Settings::watchdog_ms`]: walking stopped, the robot stands.
    Watchdog,
    /// A bus operation failed: outputs disabled.
    Fault(Fault),
    /// Disarmed on request: outputs disabled.
    Disarmed,
}

impl core::fmt::Display for Event {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Event::Attached => f.write_str("attached"),
            Event::Home => f.write_str("home"),
            Event::Ready => f.write_str("ready"),
            Event::Watchdog => f.write_str("watchdog"),
            Event::Fault(fault) => write!(f, "fault {}", fault.name()),
            Event::Disarmed => f.write_str("disarmed"),
        }
    }
}

/// Why a valid line was refused.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rejection {
    /// The line did not parse.
    Parse(ParseError),
    /// The command is out of the robot's limits.
    Command(CommandError),
    /// Motion commands wait until the robot is [`Phase::Ready`].
    NotReady,
    /// `r` only re-arms from a safe state after a fault or `x`.
    NotSafe,
}

impl core::fmt::Display for Rejection {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Rejection::Parse(e) => e.fmt(f),
            Rejection::Command(e) => e.fmt(f),
            Rejection::NotReady => f.write_str("not ready"),
            Rejection::NotSafe => f.write_str("not in a fault or disarmed"),
        }
    }
}

/// The robot application on a servo bus `B`: call [`Robot::receive`] with the bytes from the
/// serial port and [`Robot::step`] at the control rate, both with the current time.
///
/// Everything it has to say (replies, events, telemetry) it writes as text lines to the
/// `out` writer each call is given; write errors (a full buffer) drop the rest of a line.
pub struct Robot<B: ServoBus> {
    bus: B,
    settings: Settings,
    body: Body,
    phase: Phase,
    command: Command,
    last_command: Instant,
    last_step: Option<Instant>,
    line: LineBuffer,
    telemetry_every: u32,
    steps: u64,
    overruns: u32,
    faults: u32,
    joints: [[JointCommand; 3]; 4],
    state: BodyState,
    margin_m: f32,
    last_error: Option<B::Error>,
}

/// The command the robot holds while it boots: home, then stand.
const fn boot_command(mode: Mode) -> Command {
    Command {
        mode,
        ..Command::STAND
    }
}

impl<B: ServoBus> Robot<B> {
    /// A robot on `bus`, servos detached and outputs off; the first [`Robot::step`] attaches.
    pub fn new(bus: B, config: RobotConfig, settings: Settings) -> Result<Self, RobotError> {
        settings.validate().map_err(RobotError::Settings)?;
        let body = Body::at_home(config).map_err(RobotError::Config)?;
        Ok(Robot {
            bus,
            settings,
            state: body.state(),
            body,
            phase: Phase::Detached,
            command: boot_command(Mode::Home),
            last_command: Instant::ZERO,
            last_step: None,
            line: LineBuffer::new(),
            telemetry_every: settings.telemetry_every,
            steps: 0,
            overruns: 0,
            faults: 0,
            joints: [[JointCommand::default(); 3]; 4],
            margin_m: 0.0,
            last_error: None,
        })
    }

    /// The current phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// The command the body runs on.
    pub fn command(&self) -> &Command {
        &self.command
    }

    /// The body (the motion core's state).
    pub fn body(&self) -> &Body {
        &self.body
    }

    /// The settings.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// The bus.
    pub fn bus(&self) -> &B {
        &self.bus
    }

    /// The bus, mutably (e.g. to swap a mock's expectations in tests).
    pub fn bus_mut(&mut self) -> &mut B {
        &mut self.bus
    }

    /// The last pulses sent, `[leg][joint]`.
    pub fn joints(&self) -> &[[JointCommand; 3]; 4] {
        &self.joints
    }

    /// The error of the last fault, if any.
    pub fn last_error(&self) -> Option<&B::Error> {
        self.last_error.as_ref()
    }

    /// Steps that came more than 1.5 periods after the previous one.
    pub fn overruns(&self) -> u32 {
        self.overruns
    }

    /// Control steps run so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Feeds bytes from the serial port; every complete line is handled at `now` and answered
    /// on `out`.
    pub fn receive(&mut self, now: Instant, bytes: &[u8], out: &mut impl Write) {
        for &byte in bytes {
            let result = match self.line.push(byte) {
                None => continue,
                Some(Line::TooLong) => Err(Rejection::Parse(ParseError::TooLong)),
                Some(Line::Complete(line)) => match protocol::parse(line) {
                    Ok(Some(request)) => Ok(request),
                    Ok(None) => continue,
                    Err(e) => Err(Rejection::Parse(e)),
                },
            };
            match result {
                Ok(request) => self.handle(now, request, out),
                Err(rejection) => {
                    let _ = writeln!(out, "err {rejection}");
                }
            }
        }
    }

    /// Handles one request at `now` and writes its reply to `out`.
    pub fn handle(&mut self, now: Instant, request: Request, out: &mut impl Write) {
        match self.apply(now, request) {
            Ok(()) => {
                let _ = match request {
                    Request::Ping => writeln!(out, "ok pong"),
                    Request::Status => self.write_status(out),
                    _ => writeln!(out, "ok"),
                };
                self.last_command = now;
            }
            Err(rejection) => {
                let _ = writeln!(out, "err {rejection}");
            }
        }
    }

    fn apply(&mut self, _now: Instant, request: Request) -> Result<(), Rejection> {
        let mut next = self.command;
        match request {
            Request::Ping | Request::Status => return Ok(()),
            Request::Telemetry { every } => {
                self.telemetry_every = every;
                return Ok(());
            }
            Request::Disarm => {
                self.enter_safe_state(Phase::Disarmed);
                return Ok(());
            }
            Request::Arm => {
                if !matches!(self.phase, Phase::Fault(_) | Phase::Disarmed) {
                    return Err(Rejection::NotSafe);
                }
                let config = *self.body.config();
                self.body = Body::at_home(config).map_err(|_| Rejection::NotSafe)?;
                self.command = boot_command(Mode::Home);
                self.phase = Phase::Detached;
                return Ok(());
            }
            Request::Walk {
                forward,
                left,
                turn,
                speed_mps,
            } => {
                next.mode = Mode::Walk;
                next.steering.forward = forward;
                next.steering.left = left;
                next.steering.turn = turn;
                if let Some(speed) = speed_mps {
                    next.steering.speed_mps = speed;
                }
            }
            Request::Stand => {
                next.mode = Mode::Stand;
                next.steering.forward = 0.0;
                next.steering.left = 0.0;
                next.steering.turn = 0.0;
            }
            Request::Home => next.mode = Mode::Home,
            Request::Gait(gait) => next.gait = gait,
            Request::Posture {
                height,
                roll,
                pitch,
                yaw,
            } => {
                next.steering.height = height;
                next.steering.roll = roll;
                next.steering.pitch = pitch;
                next.steering.yaw = yaw;
            }
        }
        if self.phase != Phase::Ready {
            return Err(Rejection::NotReady);
        }
        next.validate(self.body.config())
            .map_err(Rejection::Command)?;
        self.command = next;
        Ok(())
    }

    fn write_status(&self, out: &mut impl Write) -> core::fmt::Result {
        writeln!(
            out,
            "ok phase={} state={} mode={} gait={} tick={} faults={} overruns={}",
            self.phase.name(),
            self.state.name(),
            mode_name(self.command.mode),
            self.command.gait.name(),
            self.steps,
            self.faults,
            self.overruns,
        )
    }

    /// One control step at `now`: boot progress, the watchdog, one [`Body::tick`] and one burst
    /// of pulses. Events and telemetry go to `out`; the event is also returned.
    pub fn step(&mut self, now: Instant, out: &mut impl Write) -> Option<Event> {
        let period_us = self.settings.period_us();
        if let Some(last) = self.last_step
            && now.micros_since(last) > period_us + period_us / 2
        {
            self.overruns = self.overruns.saturating_add(1);
        }
        self.last_step = Some(now);
        self.steps = self.steps.wrapping_add(1);
        let event = self.advance(now);
        if let Some(event) = event {
            let _ = writeln!(out, "e {event}");
        }
        if self.telemetry_every > 0 && self.steps.is_multiple_of(u64::from(self.telemetry_every)) {
            let _ = self.write_telemetry(out);
        }
        event
    }

    fn advance(&mut self, now: Instant) -> Option<Event> {
        match self.phase {
            Phase::Detached => {
                let prescale = self.body.config().pca9685.prescale();
                match self.bus.attach(prescale) {
                    Ok(()) => {
                        self.phase = Phase::Attached { since: now };
                        Some(Event::Attached)
                    }
                    Err(e) => Some(self.fault(Fault::Attach, e)),
                }
            }
            Phase::Attached { since } => {
                if now.micros_since(since) < OSCILLATOR_START_US {
                    return None;
                }
                // The first pulses are the home pulses, written before the outputs go on.
                if let Err(fault) = self.tick_and_write() {
                    return Some(fault);
                }
                match self.bus.enable_outputs() {
                    Ok(()) => {
                        self.phase = Phase::Homing { since: now };
                        Some(Event::Home)
                    }
                    Err(e) => Some(self.fault(Fault::Enable, e)),
                }
            }
            Phase::Homing { since } => {
                let hold_us = u64::from(self.settings.home_hold_ms) * 1_000;
                if now.micros_since(since) >= hold_us {
                    self.command = boot_command(Mode::Stand);
                    self.phase = Phase::ToWalkingPosition;
                }
                self.tick_and_write().err()
            }
            Phase::ToWalkingPosition => {
                if let Err(fault) = self.tick_and_write() {
                    return Some(fault);
                }
                if self.state == BodyState::Standing {
                    self.phase = Phase::Ready;
                    self.last_command = now;
                    return Some(Event::Ready);
                }
                None
            }
            Phase::Ready => {
                let mut event = None;
                let silent_us = now.micros_since(self.last_command);
                if self.command.mode == Mode::Walk
                    && silent_us >= u64::from(self.settings.watchdog_ms) * 1_000
                {
                    self.command.mode = Mode::Stand;
                    self.command.steering.forward = 0.0;
                    self.command.steering.left = 0.0;
                    self.command.steering.turn = 0.0;
                    event = Some(Event::Watchdog);
                }
                match self.tick_and_write() {
                    Ok(()) => event,
                    Err(fault) => Some(fault),
                }
            }
            Phase::Fault(_) | Phase::Disarmed => None,
        }
    }

    /// Ticks the body on the held command and writes its pulses; on a bus error enters the
    /// safe state and returns the fault event.
    fn tick_and_write(&mut self) -> Result<(), Event> {
        let dt = 1.0 / self.settings.control_rate_hz as f32;
        let out = self.body.tick(dt, &self.command);
        self.joints = out.joints;
        self.state = out.state;
        self.margin_m = out.stability_margin_m;
        match self.bus.write_pulses(&out.joints) {
            Ok(()) => Ok(()),
            Err(e) => Err(self.fault(Fault::Write, e)),
        }
    }

    fn fault(&mut self, fault: Fault, error: B::Error) -> Event {
        self.faults = self.faults.saturating_add(1);
        self.last_error = Some(error);
        self.enter_safe_state(Phase::Fault(fault));
        Event::Fault(fault)
    }

    /// Disables the outputs (best effort: a second failure changes nothing) and enters `phase`.
    fn enter_safe_state(&mut self, phase: Phase) {
        let _ = self.bus.disable_outputs();
        self.phase = phase;
    }

    /// Writes one telemetry line: `t <tick> <phase> <state> <gait> <margin_mm> <pulse × 12>`.
    pub fn write_telemetry(&self, out: &mut impl Write) -> core::fmt::Result {
        let margin_mm = if self.margin_m.is_finite() {
            (self.margin_m * 1_000.0).clamp(-9_999.0, 9_999.0) as i32
        } else {
            0
        };
        write!(
            out,
            "t {} {} {} {} {}",
            self.steps,
            self.phase.name(),
            self.state.name(),
            self.command.gait.name(),
            margin_mm
        )?;
        for joint in self.joints.iter().flatten() {
            write!(out, " {}", joint.pulse_ticks)?;
        }
        writeln!(out)
    }
}

fn mode_name(mode: Mode) -> &'static str {
    match mode {
        Mode::Walk => "walk",
        Mode::Stand => "stand",
        Mode::Home => "home",
    }
}
