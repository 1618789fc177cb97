//! The robot application: boot sequence, the link's requests, the watchdog and the control step.

use crate::bus::{ClassifyError, OSCILLATOR_START_US, ServoBus};
use crate::time::Instant;
use quadwalk_core::{
    Attitude, Body, BodyState, Command, ConfigError, JointCommand, Measurement, Mode, RobotConfig,
    TickOutput,
};
use quadwalk_link::{
    Action, BusCounters, BusError, BusOp, Decoder, Event, Fault, HostMessage, ImuError, ImuSample,
    ImuStatus, MAX_FRAME, Phase, Rejection, Report, Request, ResetReason, SCHEDULE_LEN, Telemetry,
    encode,
};

/// Consecutive control steps without a sample (a failed read, or none handed in) after which a
/// working IMU counts as lost: until then the body keeps the last estimate.
pub const IMU_LOST_AFTER: u8 = 3;

/// The IMU as the robot application sees it: the reading handed in for the next step, the
/// attitude filter, the status.
#[derive(Clone, Debug)]
struct Sensing {
    filter: Attitude,
    status: ImuStatus,
    /// The reading [`Robot::measure`] handed in for the next step.
    pending: Option<Result<ImuSample, ImuError>>,
    /// The last step's sample, for telemetry.
    sample: Option<ImuSample>,
    /// Consecutive steps without a sample while [`ImuStatus::Ok`].
    misses: u8,
    /// The estimate the body gets; `None` unless the IMU is working.
    estimate: Option<Measurement>,
}

impl Sensing {
    fn new(config: &RobotConfig) -> Sensing {
        Sensing {
            filter: Attitude::new(config.balance.attitude),
            status: ImuStatus::Absent,
            pending: None,
            sample: None,
            misses: 0,
            estimate: None,
        }
    }

    /// Takes the step's reading into the filter over `dt_s` (and the steps it missed since the
    /// last sample); the event when the IMU's status changed (found, or lost).
    fn step(&mut self, dt_s: f32) -> Option<Event> {
        let reading = self.pending.take();
        self.sample = None;
        match reading {
            Some(Ok(sample)) => {
                let finite = |v: [f32; 3]| v.iter().all(|x| x.is_finite());
                if !(finite(sample.gyro_rad_s) && finite(sample.accel_m_s2)) {
                    return self.miss(ImuError::Implausible);
                }
                self.sample = Some(sample);
                // The first samples (or the first after a loss, the filter fresh) align it.
                let since_s = dt_s * f32::from(self.misses.saturating_add(1));
                self.misses = 0;
                let estimate = self
                    .filter
                    .fuse(sample.gyro_rad_s, sample.accel_m_s2, since_s)?;
                let found = self.status != ImuStatus::Ok;
                self.status = ImuStatus::Ok;
                self.estimate = Some(estimate);
                found.then_some(Event::ImuOk)
            }
            Some(Err(error)) => self.miss(error),
            None if self.status == ImuStatus::Ok => self.miss(ImuError::NotFound),
            None => None,
        }
    }

    fn miss(&mut self, error: ImuError) -> Option<Event> {
        match self.status {
            ImuStatus::Ok => {
                self.misses = self.misses.saturating_add(1);
                if self.misses < IMU_LOST_AFTER {
                    return None;
                }
            }
            // Nothing at the address, and never was: no IMU is fitted (the telemetry says
            // absent; nothing was lost).
            ImuStatus::Absent if error == ImuError::NotFound => return None,
            ImuStatus::Absent => {}
            ImuStatus::Lost(_) => {
                self.status = ImuStatus::Lost(error);
                return None;
            }
        }
        self.status = ImuStatus::Lost(error);
        self.estimate = None;
        self.misses = 0;
        // Found again, it starts afresh from the accelerometer.
        self.filter.restart();
        Some(Event::ImuLost(error))
    }
}

/// Where the robot's frames go: the serial port's transmit queue on the robot, a recorder on
/// the host.
pub trait Transmit {
    /// Queues one whole frame (delimiter included). All or nothing: when the frame does not fit
    /// it is dropped whole and `false` returned (the robot counts it,
    /// [`Robot::dropped_frames`]); never half a frame on the wire.
    fn send(&mut self, frame: &[u8]) -> bool;
}

/// The robot application's own settings (the robot's geometry and servos are its
/// [`RobotConfig`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Settings {
    /// Control steps per second; each step advances the body by `1 / control_rate_hz` seconds.
    /// 20..=1000 (the core accepts time steps up to 50 ms).
    pub control_rate_hz: u32,
    /// Stop walking and stand when no valid frame arrived for this long, milliseconds.
    pub watchdog_ms: u32,
    /// How long the servos hold the home pulses at boot before the timed move to the walking
    /// position (they have no position feedback: this is the time to get there), milliseconds.
    pub home_hold_ms: u32,
    /// Control steps between [`Report::Telemetry`] frames at power-up; 0: none
    /// ([`Request::Telemetry`] changes it).
    pub telemetry_every: u16,
    /// How many times a failed servo-bus call is tried again within its control step (so up to
    /// `1 + bus_retries` transfers per call). Each transfer is bounded by the bus itself
    /// ([`ServoBus`]); the firmware's bound times this count must fit in the control period.
    pub bus_retries: u8,
    /// Consecutive control steps whose bus call still failed after its retries before the
    /// robot enters [`Phase::Fault`]; 1..=255. Until then a failed write only skips that step's
    /// pulses (the board keeps putting out the last ones) and a failed boot call is tried
    /// again at the next step.
    pub fault_after: u8,
}

impl Settings {
    /// 100 Hz control, 250 ms watchdog, 1 s at home, telemetry every control step (the host
    /// logs every joint command), 2 retries per bus call, the fault state after 3 failed steps
    /// in a row (30 ms at 100 Hz).
    pub const DEFAULT: Settings = Settings {
        control_rate_hz: 100,
        watchdog_ms: 250,
        home_hold_ms: 1_000,
        telemetry_every: 1,
        bus_retries: 2,
        fault_after: 3,
    };

    /// The control step's period, microseconds (rounded down).
    pub const fn period_us(&self) -> u64 {
        if self.control_rate_hz == 0 {
            0
        } else {
            1_000_000 / self.control_rate_hz as u64
        }
    }

    /// The body's time step, seconds: `1 / control_rate_hz`.
    pub fn dt_s(&self) -> f32 {
        1.0 / self.control_rate_hz as f32
    }

    /// Checks the settings.
    pub fn validate(&self) -> Result<(), SettingsError> {
        if !(20..=1_000).contains(&self.control_rate_hz) {
            return Err(SettingsError::ControlRate);
        }
        if self.watchdog_ms == 0 {
            return Err(SettingsError::Watchdog);
        }
        if self.fault_after == 0 {
            return Err(SettingsError::FaultAfter);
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
    /// `fault_after` is zero.
    FaultAfter,
}

impl core::fmt::Display for SettingsError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            SettingsError::ControlRate => "control rate must be in 20..=1000 Hz",
            SettingsError::Watchdog => "watchdog time must be positive",
            SettingsError::FaultAfter => "the fault state needs at least one failed step",
        })
    }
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
            RobotError::Settings(e) => write!(f, "settings: {e}"),
        }
    }
}

/// Where the robot is, with the times the boot waits on; [`Robot::phase`] is its wire form.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum State {
    Detached,
    /// The board was attached (its oscillator started) at `since`.
    Attached {
        since: Instant,
    },
    /// The outputs went on at `since`.
    Homing {
        since: Instant,
    },
    ToWalkingPosition,
    Ready,
    Calibrating,
    Fault(Fault),
    Disarmed,
}

impl State {
    const fn phase(self) -> Phase {
        match self {
            State::Detached => Phase::Detached,
            State::Attached { .. } => Phase::Attached,
            State::Homing { .. } => Phase::Homing,
            State::ToWalkingPosition => Phase::ToWalkingPosition,
            State::Ready => Phase::Ready,
            State::Calibrating => Phase::Calibrating,
            State::Fault(fault) => Phase::Fault(fault),
            State::Disarmed => Phase::Disarmed,
        }
    }
}

/// A command waiting for its control step.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Scheduled {
    step: u64,
    /// Arrival order, so commands for one step apply in the order they came.
    order: u32,
    command: Command,
}

/// The robot application on a servo bus `B`: call [`Robot::receive`] with the bytes from the
/// serial port and [`Robot::step`] at the control rate, both with the current time.
///
/// Everything it has to say (answers, events, telemetry) it sends as
/// [`quadwalk_link`] frames to the [`Transmit`] each call is given.
pub struct Robot<B: ServoBus> {
    bus: B,
    settings: Settings,
    body: Body,
    state: State,
    command: Command,
    schedule: [Option<Scheduled>; SCHEDULE_LEN],
    arrivals: u32,
    decoder: Decoder<HostMessage>,
    frame: [u8; MAX_FRAME],
    last_frame: Instant,
    last_step: Option<Instant>,
    telemetry_every: u16,
    steps: u64,
    overruns: u32,
    rejected_frames: u32,
    dropped_frames: u32,
    last_tick: TickOutput,
    last_error: Option<B::Error>,
    bus_counters: BusCounters,
    /// Consecutive control steps whose bus call failed after its retries.
    failing_steps: u8,
    /// The safe state was entered but the board's registers were not yet written (it did not
    /// answer); every step in the safe state tries again.
    outputs_off_pending: bool,
    reset: ResetReason,
    /// [`Event::Boot`] went out: the first thing a new robot says, before any answer.
    announced: bool,
    sensing: Sensing,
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
        // What telemetry shows before the first step ticked the body: the home pose it will
        // send first, with `tick` 0 (the body has not ticked).
        let mut last_tick = body
            .clone()
            .tick(settings.dt_s(), &boot_command(Mode::Home));
        last_tick.tick = 0;
        Ok(Robot {
            bus,
            settings,
            body,
            state: State::Detached,
            command: boot_command(Mode::Home),
            schedule: [None; SCHEDULE_LEN],
            arrivals: 0,
            decoder: Decoder::new(),
            frame: [0; MAX_FRAME],
            last_frame: Instant::ZERO,
            last_step: None,
            telemetry_every: settings.telemetry_every,
            steps: 0,
            overruns: 0,
            rejected_frames: 0,
            dropped_frames: 0,
            last_tick,
            last_error: None,
            bus_counters: BusCounters::default(),
            failing_steps: 0,
            outputs_off_pending: false,
            reset: ResetReason::Unknown,
            announced: false,
            sensing: Sensing::new(&config),
        })
    }

    /// The robot with the reason its processor started (the firmware reads the reset
    /// controller; [`ResetReason::Unknown`] by default): [`Event::Boot`] reports it at step 1,
    /// and every telemetry carries it. After a reset that answered a failure
    /// ([`ResetReason::is_failure`]: the hardware watchdog, a lockup, overheating) the robot does not boot
    /// by itself: it starts [`Phase::Disarmed`], its first step puts the board to sleep, and
    /// it waits for [`Action::Arm`].
    pub fn with_reset_reason(mut self, reason: ResetReason) -> Self {
        self.reset = reason;
        if reason.is_failure() && self.steps == 0 {
            self.state = State::Disarmed;
            self.outputs_off_pending = true;
        }
        self
    }

    /// The bus back (the robot is gone: a processor reset).
    pub fn into_bus(self) -> B {
        self.bus
    }

    /// Why the processor started.
    pub fn reset_reason(&self) -> ResetReason {
        self.reset
    }

    /// The servo bus's counters since power-up.
    pub fn bus_counters(&self) -> &BusCounters {
        &self.bus_counters
    }

    /// True while the safe state waits for the board to answer so its outputs can be switched
    /// off (the OE pin, where wired, is high already).
    pub fn outputs_off_pending(&self) -> bool {
        self.outputs_off_pending
    }

    /// The current phase.
    pub fn phase(&self) -> Phase {
        self.state.phase()
    }

    /// What the robot knows of its IMU.
    pub fn imu_status(&self) -> ImuStatus {
        self.sensing.status
    }

    /// The attitude estimate the body runs on, while the IMU works.
    pub fn attitude(&self) -> Option<&Measurement> {
        self.sensing.estimate.as_ref()
    }

    /// Hands in the IMU's reading for the next [`Robot::step`] (the board layer reads its IMU
    /// each control step and calls this right before the step). The step runs it through the
    /// attitude filter and hands the estimate to [`Body::tick_measured`]. Without a reading
    /// (never called) the robot runs open loop; a failed reading is counted, and after
    /// [`IMU_LOST_AFTER`] steps in a row without a sample the IMU is lost
    /// ([`Event::ImuLost`], open loop) until a sample comes again ([`Event::ImuOk`]).
    pub fn measure(&mut self, reading: Result<ImuSample, ImuError>) {
        self.sensing.pending = Some(reading);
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

    /// The last pulses sent, `[leg][joint]` (in calibration, the held ones).
    pub fn joints(&self) -> &[[JointCommand; 3]; 4] {
        &self.last_tick.joints
    }

    /// The last control step's output, as the telemetry reports it: the body's last
    /// [`TickOutput`], with the held joints in calibration.
    pub fn last_tick(&self) -> &TickOutput {
        &self.last_tick
    }

    /// The error of the last fault, if any.
    pub fn last_error(&self) -> Option<&B::Error> {
        self.last_error.as_ref()
    }

    /// Steps that came more than 1.5 periods after the previous one.
    pub fn overruns(&self) -> u32 {
        self.overruns
    }

    /// Entries into [`Phase::Fault`] since power-up.
    pub fn faults(&self) -> u32 {
        self.bus_counters.faults
    }

    /// Frames received that did not decode (corrupt, truncated, foreign or malformed).
    pub fn rejected_frames(&self) -> u32 {
        self.rejected_frames
    }

    /// Frames to the host that [`Transmit::send`] refused (a full queue).
    pub fn dropped_frames(&self) -> u32 {
        self.dropped_frames
    }

    /// Control steps between telemetry frames (0: none).
    pub fn telemetry_every(&self) -> u16 {
        self.telemetry_every
    }

    /// Control steps run so far; the next [`Robot::step`] runs step `steps() + 1`.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Commands waiting for their control step.
    pub fn scheduled(&self) -> usize {
        self.schedule.iter().flatten().count()
    }

    /// Feeds bytes from the serial port, in pieces of any size; every frame they complete is
    /// handled at `now` and answered on `out`. Frames that do not decode are counted
    /// ([`Robot::rejected_frames`]) and change nothing, not even the watchdog.
    pub fn receive(&mut self, now: Instant, bytes: &[u8], out: &mut impl Transmit) {
        for &byte in bytes {
            match self.decoder.push(byte) {
                None => {}
                Some(Ok(message)) => self.handle(now, message, out),
                Some(Err(_)) => self.rejected_frames = self.rejected_frames.saturating_add(1),
            }
        }
    }

    /// Handles one decoded message at `now` and answers it on `out`. It feeds the watchdog,
    /// whatever the answer. A frame that arrives before step 1 is answered after the boot
    /// event: [`Event::Boot`] is always a new robot's first report.
    pub fn handle(&mut self, now: Instant, message: HostMessage, out: &mut impl Transmit) {
        self.announce(out);
        self.last_frame = now;
        let seq = message.seq;
        let next = self.steps.wrapping_add(1);
        let answer = match message.request {
            Request::Ping { host_time_us } => Report::Pong {
                seq,
                host_time_us,
                robot_time_us: now.micros(),
            },
            request => match self.apply(request, next, out) {
                Ok(step) => Report::Ack { seq, step },
                Err(reason) => Report::Rejected { seq, reason },
            },
        };
        self.send(&answer, out);
    }

    /// Carries out one request; the control step it takes effect at, or why not (and then
    /// nothing changed).
    fn apply(
        &mut self,
        request: Request,
        next: u64,
        out: &mut impl Transmit,
    ) -> Result<u64, Rejection> {
        match request {
            Request::Ping { .. } => Ok(next),
            Request::Telemetry { every } => {
                self.telemetry_every = every;
                Ok(next)
            }
            Request::Action(Action::Disarm) => {
                self.enter_safe_state(State::Disarmed);
                self.send_event(next, Event::Disarmed, out);
                Ok(next)
            }
            Request::Action(Action::Arm) => {
                match self.state {
                    State::Fault(_) | State::Disarmed => {}
                    // Outputs off first: the boot attaches, writes home, then enables. When the
                    // board does not answer, the attach (which drives OE high and puts the
                    // board to sleep) does it; the error is counted either way.
                    State::Calibrating => {
                        if self.bus_call(BusOp::Disable, B::disable_outputs).is_err() {
                            self.outputs_off_pending = true;
                        }
                    }
                    _ => return Err(Rejection::NotSafe),
                }
                let config = *self.body.config();
                self.body = Body::at_home(config).map_err(|_| Rejection::NotSafe)?;
                self.command = boot_command(Mode::Home);
                self.clear_schedule();
                self.failing_steps = 0;
                self.state = State::Detached;
                Ok(next)
            }
            Request::Action(Action::ResetBody) => {
                if self.state != State::Ready {
                    return Err(Rejection::NotReady);
                }
                let fresh = Body::new(*self.body.config()).map_err(|_| Rejection::NotReady)?;
                if self.body.state() != BodyState::Standing
                    || !stands_where(&self.last_tick, &fresh, self.settings.dt_s())
                {
                    return Err(Rejection::NotStanding);
                }
                self.body = fresh;
                self.command = boot_command(Mode::Stand);
                self.clear_schedule();
                Ok(next)
            }
            Request::Command { command, at_step } => {
                if self.state != State::Ready {
                    return Err(Rejection::NotReady);
                }
                command
                    .validate(self.body.config())
                    .map_err(Rejection::Command)?;
                let step = at_step.map_or(next, |s| s.max(next));
                if step == next {
                    // Commands scheduled for the next step came earlier: this one wins.
                    for slot in &mut self.schedule {
                        if slot.is_some_and(|s| s.step == next) {
                            *slot = None;
                        }
                    }
                    self.command = command;
                } else {
                    let slot = self
                        .schedule
                        .iter_mut()
                        .find(|slot| slot.is_none())
                        .ok_or(Rejection::ScheduleFull)?;
                    *slot = Some(Scheduled {
                        step,
                        order: self.arrivals,
                        command,
                    });
                    self.arrivals = self.arrivals.wrapping_add(1);
                }
                Ok(step)
            }
            Request::ServoMove {
                leg,
                joint,
                servo_deg,
            } => {
                let standing = matches!(self.body.state(), BodyState::Standing | BodyState::Home);
                let entering = match self.state {
                    State::Calibrating => false,
                    State::Ready if standing => true,
                    _ => return Err(Rejection::NotReady),
                };
                let servo = self.body.config().servo(leg, joint);
                if !(servo_deg.is_finite() && (0.0..=servo.range_deg).contains(&servo_deg)) {
                    return Err(Rejection::ServoRange);
                }
                let held = servo_move(servo, servo_deg);
                if let Some(slot) = self
                    .last_tick
                    .joints
                    .get_mut(leg.index())
                    .and_then(|leg| leg.get_mut(joint.index()))
                {
                    *slot = held;
                }
                if entering {
                    self.clear_schedule();
                    self.state = State::Calibrating;
                    self.send_event(next, Event::Calibrating, out);
                }
                Ok(next)
            }
        }
    }

    /// One control step at `now`: scheduled commands due, boot progress, the watchdog, one
    /// [`Body::tick`] and one burst of pulses. Events and telemetry go to `out`; the event is
    /// also returned.
    pub fn step(&mut self, now: Instant, out: &mut impl Transmit) -> Option<Event> {
        let period_us = self.settings.period_us();
        if let Some(last) = self.last_step
            && now.micros_since(last) > period_us + period_us / 2
        {
            self.overruns = self.overruns.saturating_add(1);
        }
        self.last_step = Some(now);
        self.steps = self.steps.wrapping_add(1);
        self.announce(out);
        if self.state == State::Ready {
            self.apply_schedule(self.steps);
        }
        if let Some(event) = self.sensing.step(self.settings.dt_s()) {
            self.send_event(self.steps, event, out);
        }
        let was_fallen = self.last_tick.state == BodyState::Fallen;
        let run = self.failing_steps;
        let event = self.advance(now);
        // A step whose bus work all went through ends a run of failed steps: the run counts
        // steps, not calls (a board that takes the pulses but never its enable still faults).
        if self.failing_steps == run {
            self.failing_steps = 0;
        }
        if let Some(event) = event {
            self.send_event(self.steps, event, out);
        }
        let fell = !was_fallen && self.last_tick.state == BodyState::Fallen;
        if fell {
            self.send_event(self.steps, Event::Fall, out);
        }
        if self.telemetry_every > 0 && self.steps.is_multiple_of(u64::from(self.telemetry_every)) {
            let telemetry = Report::Telemetry(self.telemetry(now));
            self.send(&telemetry, out);
        }
        event.or(fell.then_some(Event::Fall))
    }

    /// Sends [`Event::Boot`] (step 1) unless it went out already: a new robot's first report,
    /// whether its first call is a step or a frame it answers (bytes that arrived before
    /// step 1, such as a host's `Arm` or `Disarm` meant for the processor before its reset).
    fn announce(&mut self, out: &mut impl Transmit) {
        if !self.announced {
            self.announced = true;
            self.send_event(1, Event::Boot(self.reset), out);
        }
    }

    /// The telemetry of the last step, at `now`.
    pub fn telemetry(&self, now: Instant) -> Telemetry {
        Telemetry {
            step: self.steps,
            time_us: now.micros(),
            phase: self.phase(),
            mode: self.command.mode,
            rejected_frames: self.rejected_frames,
            overruns: self.overruns,
            reset: self.reset,
            bus: self.bus_counters,
            imu: self.sensing.sample,
            imu_status: self.sensing.status,
            tick: self.last_tick,
        }
    }

    /// Applies the scheduled commands due at `step`, in step and then arrival order.
    fn apply_schedule(&mut self, step: u64) {
        loop {
            let mut due: Option<(usize, Scheduled)> = None;
            for (i, slot) in self.schedule.iter().enumerate() {
                if let Some(s) = slot
                    && s.step <= step
                    && due.is_none_or(|(_, d)| (s.step, s.order) < (d.step, d.order))
                {
                    due = Some((i, *s));
                }
            }
            let Some((i, s)) = due else { return };
            if let Some(slot) = self.schedule.get_mut(i) {
                *slot = None;
            }
            self.command = s.command;
        }
    }

    fn clear_schedule(&mut self) {
        self.schedule = [None; SCHEDULE_LEN];
    }

    fn advance(&mut self, now: Instant) -> Option<Event> {
        match self.state {
            State::Detached => {
                let prescale = self.body.config().pca9685.prescale();
                if let Err(event) = self.step_call(BusOp::Attach, |bus| bus.attach(prescale)) {
                    return event;
                }
                // Asleep with OE high: the outputs are off.
                self.outputs_off_pending = false;
                self.state = State::Attached { since: now };
                Some(Event::Attached)
            }
            State::Attached { since } => {
                if now.micros_since(since) < OSCILLATOR_START_US {
                    return None;
                }
                // The first pulses are the home pulses, written before the outputs go on; the
                // body ticks once, so a failed write is tried again with the home pulses.
                let home = self.body.clone().tick(self.settings.dt_s(), &self.command);
                if let Err(event) =
                    self.step_call(BusOp::Write, |bus| bus.write_pulses(&home.joints))
                {
                    return event;
                }
                if let Err(event) = self.step_call(BusOp::Enable, B::enable_outputs) {
                    return event;
                }
                self.last_tick = self.body.tick(self.settings.dt_s(), &self.command);
                self.state = State::Homing { since: now };
                Some(Event::Home)
            }
            State::Homing { since } => {
                let hold_us = u64::from(self.settings.home_hold_ms) * 1_000;
                if now.micros_since(since) >= hold_us {
                    self.command = boot_command(Mode::Stand);
                    self.state = State::ToWalkingPosition;
                }
                self.tick_and_write().err().flatten()
            }
            State::ToWalkingPosition => {
                if let Err(event) = self.tick_and_write() {
                    return event;
                }
                if self.last_tick.state == BodyState::Standing {
                    self.state = State::Ready;
                    self.last_frame = now;
                    return Some(Event::Ready);
                }
                None
            }
            State::Ready => {
                let mut event = None;
                let silent_us = now.micros_since(self.last_frame);
                if self.command.mode == Mode::Walk
                    && silent_us >= u64::from(self.settings.watchdog_ms) * 1_000
                {
                    self.command.mode = Mode::Stand;
                    self.command.steering.forward = 0.0;
                    self.command.steering.left = 0.0;
                    self.command.steering.turn = 0.0;
                    // Stop now rather than slewing down first: the last steps then take at
                    // most one gait cycle (the feet still move continuously; only the ground
                    // speed drops at once, as a stop should).
                    self.command.steering.slew_per_s = self.settings.control_rate_hz as f32;
                    // The host that scheduled them is gone.
                    self.clear_schedule();
                    event = Some(Event::Watchdog);
                }
                match self.tick_and_write() {
                    // A fault outranks the watchdog's stop.
                    Err(Some(fault)) => Some(fault),
                    _ => event,
                }
            }
            State::Calibrating => {
                let held = self.last_tick.joints;
                self.step_call(BusOp::Write, |bus| bus.write_pulses(&held))
                    .err()
                    .flatten()
            }
            State::Fault(_) | State::Disarmed => {
                // The board did not answer when the outputs went off: try again every step
                // until it does.
                if self.outputs_off_pending
                    && self.bus_call(BusOp::Disable, B::disable_outputs).is_ok()
                {
                    self.outputs_off_pending = false;
                }
                None
            }
        }
    }

    /// Ticks the body on the held command and writes its pulses (see [`Robot::step_call`]).
    fn tick_and_write(&mut self) -> Result<(), Option<Event>> {
        self.last_tick = self.body.tick_measured(
            self.settings.dt_s(),
            &self.command,
            self.sensing.estimate.as_ref(),
        );
        let joints = self.last_tick.joints;
        self.step_call(BusOp::Write, |bus| bus.write_pulses(&joints))
    }

    /// One bus call, tried again up to [`Settings::bus_retries`] times; every failed transfer
    /// is counted under its error. The last error when every try failed.
    fn bus_call<T>(
        &mut self,
        op: BusOp,
        mut call: impl FnMut(&mut B) -> Result<T, B::Error>,
    ) -> Result<T, (BusOp, BusError)> {
        let mut tries: u8 = 0;
        loop {
            match call(&mut self.bus) {
                Ok(value) => return Ok(value),
                Err(error) => {
                    let cause = error.bus_error();
                    self.bus_counters.count(cause);
                    self.last_error = Some(error);
                    if tries >= self.settings.bus_retries {
                        return Err((op, cause));
                    }
                    tries = tries.saturating_add(1);
                    self.bus_counters.retries = self.bus_counters.retries.saturating_add(1);
                }
            }
        }
    }

    /// The control step's bus call ([`Robot::bus_call`]): a failure after the retries is a
    /// failed step, and the [`Settings::fault_after`]-th in a row enters the fault state
    /// (`Err(Some(event))`); before that `Err(None)`: this step does nothing more on the bus.
    /// ([`Robot::step`] ends the run after a step with no failed call.)
    fn step_call<T>(
        &mut self,
        op: BusOp,
        call: impl FnMut(&mut B) -> Result<T, B::Error>,
    ) -> Result<T, Option<Event>> {
        match self.bus_call(op, call) {
            Ok(value) => Ok(value),
            Err((op, cause)) => {
                self.bus_counters.failed_steps = self.bus_counters.failed_steps.saturating_add(1);
                self.failing_steps = self.failing_steps.saturating_add(1);
                if self.failing_steps < self.settings.fault_after {
                    return Err(None);
                }
                self.failing_steps = 0;
                Err(Some(self.fault(Fault { op, cause })))
            }
        }
    }

    fn fault(&mut self, fault: Fault) -> Event {
        self.bus_counters.faults = self.bus_counters.faults.saturating_add(1);
        self.enter_safe_state(State::Fault(fault));
        Event::Fault(fault)
    }

    /// Disables the outputs and enters `state`. When the board does not answer (after the
    /// retries) the failure is counted and every later step in the safe state tries again
    /// ([`Robot::outputs_off_pending`]); the OE pin went high regardless where it is wired.
    fn enter_safe_state(&mut self, state: State) {
        self.outputs_off_pending = self.bus_call(BusOp::Disable, B::disable_outputs).is_err();
        self.clear_schedule();
        self.state = state;
    }

    fn send_event(&mut self, step: u64, event: Event, out: &mut impl Transmit) {
        self.send(&Report::Event { step, event }, out);
    }

    /// Frames `report` and sends it; a refused or unencodable frame is counted.
    fn send(&mut self, report: &Report, out: &mut impl Transmit) {
        let sent = match encode(report, &mut self.frame) {
            Ok(frame) => out.send(frame),
            Err(_) => false,
        };
        if !sent {
            self.dropped_frames = self.dropped_frames.saturating_add(1);
        }
    }
}

/// How far a joint may be from where a fresh body stands for [`Action::ResetBody`], radians
/// (one degree: the servos do not visibly move).
const RESET_TOLERANCE_RAD: f32 = core::f32::consts::PI / 180.0;

/// True when every joint of `tick` is within [`RESET_TOLERANCE_RAD`] of where `fresh`, a body
/// as [`Body::new`] makes it, stands.
fn stands_where(tick: &TickOutput, fresh: &Body, dt_s: f32) -> bool {
    let standing = fresh.clone().tick(dt_s, &Command::STAND);
    tick.joints
        .iter()
        .flatten()
        .zip(standing.joints.iter().flatten())
        .all(|(a, b)| {
            let d = a.angle_rad - b.angle_rad;
            d <= RESET_TOLERANCE_RAD && -d <= RESET_TOLERANCE_RAD
        })
}

/// The command that puts `servo` at `servo_deg` on its own scale, calibrated limits and offset
/// bypassed: the pulse is [`quadwalk_core::ServoCalibration::ticks`] of those degrees; the
/// angle is the joint angle those degrees mean with the current calibration (offset taken
/// off, as for any command).
fn servo_move(servo: &quadwalk_core::ServoCalibration, servo_deg: f32) -> JointCommand {
    JointCommand {
        channel: servo.channel,
        angle_rad: servo.angle_from_degrees(servo_deg - servo.offset_deg),
        servo_deg,
        pulse_ticks: servo.ticks(servo_deg),
        clamp: quadwalk_core::Clamp::None,
    }
}
