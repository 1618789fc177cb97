//! The robot application on a simulated clock: as fast as the host computes, with bus faults,
//! link faults and a hardware watchdog, every control step checked.
//!
//! [`Sim`] runs `quadwalk_robot::Robot` on a [`SimBus`] whose transfers take simulated time
//! ([`crate::faults`]). Control step `k` after a boot is due at `boot + k · period`; a step
//! starts at its due time or when the previous one ended, and lasts as long as its bus
//! transfers. A step that lasts longer than [`WATCHDOG_TIMEOUT_US`] resets the processor, as
//! the firmware's RTWDOG does: a new robot on the same board (OE high), reset reason
//! [`ResetReason::Watchdog`], disarmed until the host arms it.
//!
//! The host side is in the same thread: [`Sim::send`] queues a request's frame (with a
//! leading delimiter, so earlier noise never spoils it), [`Sim::send_bytes`] queues raw
//! bytes (noise, half frames); the robot receives them at its next step, as the firmware's
//! control task takes the USB bytes. Everything the robot sends is decoded
//! ([`Sim::events`], [`Sim::last_telemetry`], acks and rejections counted).
//!
//! Every step checks ([`Checks`]): no pulse outside its servo's calibrated limits, the outputs
//! off in every safe phase, no step late ([`quadwalk_robot::Robot::overruns`]), the fault state
//! no later than [`quadwalk_robot::Settings::fault_after`] steps into a bus failure, the boot
//! event after every reset, and a walking robot standing within its watchdog time of the
//! host's last frame.

use crate::bus::SimBus;
use crate::faults::FaultPlan;
use crate::imu::SimImu;
use quadwalk_core::{BodyState, Mode, RobotConfig};
use quadwalk_link::{
    Action, Decoder, Event, HostMessage, MAX_FRAME, Phase, Report, Request, ResetReason, Telemetry,
    encode,
};
use quadwalk_robot::{Instant, Robot, RobotError, Settings, Transmit};

/// The firmware's hardware watchdog timeout (RTWDOG, see `firmware/README.md`), microseconds:
/// five control periods at 100 Hz.
pub const WATCHDOG_TIMEOUT_US: u64 = 50_000;

/// What the firmware's transmit queue holds, bytes (`firmware/src/serial.rs`): frames beyond
/// it in one control step are dropped (and counted by the robot).
pub const TX_PER_STEP: usize = 8 * 1024;

/// Invariant violations and what was seen, over a whole run.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Checks {
    /// Control steps run (over every boot).
    pub steps: u64,
    /// Simulated time, microseconds.
    pub time_us: u64,
    /// Pulses written outside their servo's calibrated limits.
    pub out_of_limit: u64,
    /// Steps that came late (the robots' overrun counters, summed over resets) after a step
    /// bounded by the bus's timeouts: none may.
    pub overruns: u64,
    /// Steps that came late after a hang shorter than the hardware watchdog held the step
    /// before: the expected answer to such a stall (counted by the robot, not a violation).
    pub hang_overruns: u64,
    /// Steps in a safe phase with the outputs on.
    pub unsafe_outputs: u64,
    /// Steps still not in the fault state `fault_after` steps into a bus failure.
    pub late_faults: u64,
    /// Fault events without a failing bus in the steps before.
    pub spurious_faults: u64,
    /// Steps walking longer than the watchdog time after the host's last intact frame.
    pub late_stops: u64,
    /// Processor resets by the simulated hardware watchdog.
    pub resets: u64,
    /// Resets whose boot event did not say `Watchdog` at step 1.
    pub missing_boot_events: u64,
    /// Fault events.
    pub faults: u64,
    /// Link watchdog events (walking stopped for a silent host).
    pub watchdog_stops: u64,
    /// Longest control step without a hang, microseconds: the bound the retries and the
    /// transfer timeouts give (it must stay under the control period).
    pub longest_step_us: u64,
    /// Fall events (the body measured a fall; with the simulated IMU, [`Sim::with_imu`]).
    pub falls: u64,
    /// Falls the body got up from, into its walking position.
    pub stand_ups: u64,
    /// Steps a fallen robot took before it was upright and commanded again (see
    /// [`FallWatch`]).
    pub fallen_steps: u64,
}

impl Checks {
    /// Every invariant, with its violations: what [`Checks::clean`] wants all zero.
    pub fn violations(&self) -> [Violation; 8] {
        let v = |name, column, count| Violation {
            name,
            column,
            count,
        };
        [
            v("out-of-limit pulses", "limit", self.out_of_limit),
            v("overruns", "overrun", self.overruns),
            v(
                "steps with outputs on while safe",
                "unsafe",
                self.unsafe_outputs,
            ),
            v("late faults", "late-fault", self.late_faults),
            v("spurious faults", "spurious", self.spurious_faults),
            v("late stops", "late-stop", self.late_stops),
            v("missing boot events", "boot", self.missing_boot_events),
            v("steps taken while fallen", "fallen", self.fallen_steps),
        ]
    }

    /// The names of the invariants violated since `before` (an earlier copy of these checks).
    pub fn violated_since(&self, before: &Checks) -> Vec<&'static str> {
        self.violations()
            .into_iter()
            .zip(before.violations())
            .filter(|(now, then)| now.count > then.count)
            .map(|(now, _)| now.name)
            .collect()
    }

    /// True when no invariant was violated.
    pub fn clean(&self) -> bool {
        self.violations().iter().all(|v| v.count == 0)
    }
}

/// One invariant of [`Checks`] and how often it was violated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Violation {
    /// Its name in a report line.
    pub name: &'static str,
    /// Its column's heading in the long soak's table.
    pub column: &'static str,
    /// Violations.
    pub count: u64,
}

/// The last control step: when it ran, how long its bus transfers took, what they met.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StepInfo {
    /// When it started, simulated microseconds since power-on.
    pub start_us: u64,
    /// How long its bus transfers took, microseconds.
    pub spent_us: u64,
    /// The robot's own step number (from 1 after each boot).
    pub robot_step: u64,
    /// A transfer failed (an injected error).
    pub failed: bool,
    /// A transfer was held up by a hang.
    pub hung: bool,
    /// The hardware watchdog reset the processor during it.
    pub reset: bool,
}

/// Where a fall stands, for the check that a fallen robot takes no step until it is upright
/// and commanded again. A control step *is a step* when the body's state is `Starting`,
/// `Walking` or `Stopping` (the gait runs) or any foot is out of stance (in swing).
///
/// - From the step whose body state is `Fallen`, the robot is [`FallWatch::Down`]: no step.
/// - It may leave `Fallen` toward its walking position only once the body has truly been
///   upright (the simulated IMU's attitude within the balance's upright tilt) for the balance's
///   upright time, less two control periods (the robot counts its own steps); leaving it
///   sooner is a violation too. Sent home (`Mode::Home`), it may leave at once.
/// - Up again ([`FallWatch::Stood`]) it still takes no step until a command other than the one
///   it held when it got up takes effect; then the fall is over.
///
/// A boot (the host's `Arm`, a reset) starts a new body: the fall is over.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum FallWatch {
    /// No fall, or it is over.
    #[default]
    Up,
    /// The body is `Fallen`.
    Down,
    /// The body left `Fallen` while holding this command: no step until another takes effect.
    Stood(quadwalk_core::Command),
}

/// The host end of the simulated link: decodes every frame the robot sends.
#[derive(Default)]
struct Host {
    decoder: Decoder<Report>,
    events: Vec<(u64, Event)>,
    last_telemetry: Option<Telemetry>,
    acks: u64,
    rejections: u64,
    pongs: u64,
    undecodable: u64,
    /// Bytes sent to the host in the current step.
    step_bytes: usize,
}

impl Transmit for Host {
    fn send(&mut self, frame: &[u8]) -> bool {
        if self.step_bytes + frame.len() > TX_PER_STEP {
            return false;
        }
        self.step_bytes += frame.len();
        for &byte in frame {
            match self.decoder.push(byte) {
                None => {}
                Some(Ok(report)) => match report {
                    Report::Ack { .. } => self.acks += 1,
                    Report::Rejected { .. } => self.rejections += 1,
                    Report::Pong { .. } => self.pongs += 1,
                    Report::Event { step, event } => self.events.push((step, event)),
                    Report::Telemetry(t) => self.last_telemetry = Some(t),
                },
                Some(Err(_)) => self.undecodable += 1,
            }
        }
        true
    }
}

/// The robot application on a simulated clock (see the module docs).
pub struct Sim {
    robot: Robot<SimBus>,
    config: RobotConfig,
    settings: Settings,
    period_us: u64,
    /// Simulated time now (the end of the last step), microseconds.
    now_us: u64,
    /// When the current robot booted (its time 0), simulated microseconds.
    boot_us: u64,
    /// Steps since the current robot booted.
    boot_steps: u64,
    inbox: Vec<u8>,
    host: Host,
    seq: u32,
    /// Simulated time of the last intact frame handed to the robot.
    last_frame_us: u64,
    last_frame_pending: bool,
    /// Consecutive steps whose bus calls met an injected failure while the robot used the bus.
    failing_steps: u32,
    checks: Checks,
    events_checked: usize,
    /// After a reset: the index the next boot event must have in the host's events.
    pending_boot: Option<usize>,
    /// A bus transfer failed in the last step.
    failed_now: bool,
    /// A hang held up the last step.
    hung_now: bool,
    /// The current robot's overruns at the last check.
    seen_overruns: u32,
    last_step: StepInfo,
    /// The board's IMU ([`Sim::with_imu`]).
    imu: Option<SimImu>,
    fall: FallWatch,
    /// Since when the body has been truly upright (the IMU's attitude), simulated microseconds.
    upright_since_us: Option<u64>,
}

impl Sim {
    /// A robot of `config` with `settings`, powered on at time 0, injecting the faults of
    /// `plan` (simulated time).
    pub fn new(
        config: RobotConfig,
        settings: Settings,
        plan: FaultPlan,
    ) -> Result<Sim, RobotError> {
        let mut bus = SimBus::with_limits(&config);
        *bus.plan_mut() = plan;
        let robot = Robot::new(bus, config, settings)?.with_reset_reason(ResetReason::PowerOn);
        Ok(Sim {
            robot,
            config,
            settings,
            period_us: settings.period_us(),
            now_us: 0,
            boot_us: 0,
            boot_steps: 0,
            inbox: Vec::new(),
            host: Host::default(),
            seq: 0,
            last_frame_us: 0,
            last_frame_pending: false,
            failing_steps: 0,
            checks: Checks::default(),
            events_checked: 0,
            pending_boot: None,
            failed_now: false,
            hung_now: false,
            seen_overruns: 0,
            last_step: StepInfo::default(),
            imu: None,
            fall: FallWatch::Up,
            upright_since_us: Some(0),
        })
    }

    /// The robot with an IMU on its board: before every step the board hands the robot
    /// application the IMU's reading ([`SimImu::reading`], through `Robot::measure`), as the
    /// firmware does; [`Sim::imu_mut`] schedules its faults and the body's tilts.
    pub fn with_imu(mut self, imu: SimImu) -> Sim {
        self.imu = Some(imu);
        self
    }

    /// The robot now.
    pub fn robot(&self) -> &Robot<SimBus> {
        &self.robot
    }

    /// The faults still to come.
    pub fn plan_mut(&mut self) -> &mut FaultPlan {
        self.robot.bus_mut().plan_mut()
    }

    /// Simulated time, microseconds since power-on.
    pub fn now_us(&self) -> u64 {
        self.now_us
    }

    /// The board's IMU, if it has one.
    pub fn imu(&self) -> Option<&SimImu> {
        self.imu.as_ref()
    }

    /// The board's IMU, if it has one (to schedule its events).
    pub fn imu_mut(&mut self) -> Option<&mut SimImu> {
        self.imu.as_mut()
    }

    /// Where the fall check stands.
    pub fn fall_watch(&self) -> FallWatch {
        self.fall
    }

    /// The last control step ([`Sim::step`]).
    pub fn last_step(&self) -> &StepInfo {
        &self.last_step
    }

    /// What the checks found so far.
    pub fn checks(&self) -> &Checks {
        &self.checks
    }

    /// Every event the robot sent, with its step (steps count from 1 after each reset).
    pub fn events(&self) -> &[(u64, Event)] {
        &self.host.events
    }

    /// The last telemetry the host decoded.
    pub fn last_telemetry(&self) -> Option<&Telemetry> {
        self.host.last_telemetry.as_ref()
    }

    /// Acks, rejections and pongs the host received, and frames it could not decode.
    pub fn answers(&self) -> (u64, u64, u64, u64) {
        (
            self.host.acks,
            self.host.rejections,
            self.host.pongs,
            self.host.undecodable,
        )
    }

    /// Queues `request` for the robot's next step; its sequence number.
    pub fn send(&mut self, request: Request) -> u32 {
        self.queue(request, None)
    }

    /// Queues a delimiter and `request`'s frame, whole (its time is noted: the watchdog check)
    /// or `cut` after that many bytes (at most all but its delimiter); its sequence number.
    fn queue(&mut self, request: Request, cut: Option<usize>) -> u32 {
        self.seq = self.seq.wrapping_add(1);
        let mut buf = [0u8; MAX_FRAME];
        let message = HostMessage {
            seq: self.seq,
            request,
        };
        if let Ok(frame) = encode(&message, &mut buf) {
            let keep = cut.map_or(frame.len(), |n| n.min(frame.len().saturating_sub(1)));
            self.inbox.push(0);
            self.inbox.extend(frame.iter().take(keep));
            self.last_frame_pending |= cut.is_none();
        }
        self.seq
    }

    /// Queues raw bytes (noise, part of a frame) for the robot's next step.
    pub fn send_bytes(&mut self, bytes: &[u8]) {
        self.inbox.extend_from_slice(bytes);
    }

    /// Queues the first `keep` bytes of `request`'s frame only (never the whole frame): the
    /// link dropped mid-frame.
    pub fn send_truncated(&mut self, request: Request, keep: usize) {
        self.queue(request, Some(keep));
    }

    /// One control step: the queued bytes, the step, the hardware watchdog, the checks.
    pub fn step(&mut self) {
        let due = self.boot_us.saturating_add(
            self.boot_steps
                .saturating_add(1)
                .saturating_mul(self.period_us),
        );
        let start = due.max(self.now_us);
        let now = Instant::from_micros(start - self.boot_us);
        self.robot.bus_mut().set_now(start);
        self.host.step_bytes = 0;
        // The step's bus time is its requests' and its step's: a request (`Disarm`, `Arm` out
        // of calibration) uses the bus too, so the transfers count from before them.
        let failed_before = self.robot.bus().state().failed_transfers;
        let hung_before = self.robot.bus().state().hung_transfers;
        let hung_last = self.hung_now;
        if let Some(imu) = self.imu.as_mut() {
            if let Some(reading) = imu.reading(start) {
                self.robot.measure(reading);
            }
            let upright = imu.attitude(start).tilt_rad() < self.config.balance.upright_tilt_rad;
            self.upright_since_us = match self.upright_since_us {
                Some(since) if upright => Some(since),
                _ => upright.then_some(start),
            };
        }
        let inbox = std::mem::take(&mut self.inbox);
        self.robot.receive(now, &inbox, &mut self.host);
        if self.last_frame_pending {
            self.last_frame_us = start;
            self.last_frame_pending = false;
        }
        let using_bus = !matches!(self.robot.phase(), Phase::Fault(_) | Phase::Disarmed);
        self.robot.step(now, &mut self.host);
        self.boot_steps += 1;
        self.checks.steps += 1;
        let spent = self.robot.bus_mut().take_spent_us();
        self.failed_now = self.robot.bus().state().failed_transfers > failed_before;
        self.hung_now = self.robot.bus().state().hung_transfers > hung_before;
        if !self.hung_now {
            self.checks.longest_step_us = self.checks.longest_step_us.max(spent);
        }
        let overruns = self.robot.overruns();
        if overruns > self.seen_overruns {
            let late = u64::from(overruns - self.seen_overruns);
            if hung_last {
                self.checks.hang_overruns += late;
            } else {
                self.checks.overruns += late;
            }
        }
        self.seen_overruns = overruns;
        // A step wholly inside a window that fails transfers: every call failed.
        let plan = self.robot.bus().plan();
        let failing_at = |t: u64| plan.active(t).is_some_and(|w| w.kind.error().is_some());
        let wholly = failing_at(start) && failing_at(start + spent.saturating_sub(1));
        self.failing_steps = if wholly && using_bus {
            self.failing_steps + 1
        } else {
            0
        };
        self.last_step = StepInfo {
            start_us: start,
            spent_us: spent,
            robot_step: self.robot.steps(),
            failed: self.failed_now,
            hung: self.hung_now,
            reset: spent > WATCHDOG_TIMEOUT_US,
        };
        if spent > WATCHDOG_TIMEOUT_US {
            // The RTWDOG fires during the stalled step.
            self.now_us = start + WATCHDOG_TIMEOUT_US;
            self.reset();
        } else {
            self.now_us = start + spent;
        }
        self.check();
        self.check_fall(start);
        self.robot.bus_mut().plan_mut().retire(self.now_us);
        if let Some(imu) = self.imu.as_mut() {
            imu.retire(self.now_us);
        }
        self.checks.time_us = self.now_us;
    }

    /// Steps `n` times.
    pub fn run(&mut self, n: u64) {
        for _ in 0..n {
            self.step();
        }
    }

    /// Arms the robot when it is in a safe state; the sequence number when it asked.
    pub fn arm_if_safe(&mut self) -> Option<u32> {
        matches!(self.robot.phase(), Phase::Fault(_) | Phase::Disarmed)
            .then(|| self.send(Request::Action(Action::Arm)))
    }

    fn reset(&mut self) {
        self.checks.resets += 1;
        self.seen_overruns = 0;
        let placeholder = Robot::new(SimBus::new(), self.config, self.settings);
        let Ok(placeholder) = placeholder else { return };
        let mut bus = std::mem::replace(&mut self.robot, placeholder).into_bus();
        bus.processor_reset();
        if let Ok(robot) = Robot::new(bus, self.config, self.settings) {
            self.robot = robot.with_reset_reason(ResetReason::Watchdog);
        }
        self.boot_us = self.now_us;
        self.boot_steps = 0;
        self.failing_steps = 0;
        // The bytes in flight are lost with the processor's queues.
        self.inbox.clear();
        // The next step must send the boot event: checked then.
        self.pending_boot = Some(self.host.events.len());
    }

    fn check(&mut self) {
        let robot = &self.robot;
        let phase = robot.phase();
        let state = *robot.bus().state();
        self.checks.out_of_limit = state.out_of_limit;
        if phase.is_safe() && state.outputs_enabled {
            self.checks.unsafe_outputs += 1;
        }
        let fault_after = u32::from(self.settings.fault_after);
        if matches!(phase, Phase::Fault(_) | Phase::Disarmed) {
            // Safe: a later Arm starts a new count.
            self.failing_steps = 0;
        } else if self.failing_steps >= fault_after {
            self.checks.late_faults += 1;
        }
        let walking = phase == Phase::Ready && robot.command().mode == Mode::Walk;
        let silent = self.now_us.saturating_sub(self.last_frame_us);
        let allowed = u64::from(self.settings.watchdog_ms) * 1_000 + 2 * self.period_us;
        if walking && silent > allowed {
            self.checks.late_stops += 1;
        }
        if self.boot_steps > 0
            && let Some(boot) = self.pending_boot.take()
            && self.host.events.get(boot) != Some(&(1, Event::Boot(ResetReason::Watchdog)))
        {
            self.checks.missing_boot_events += 1;
        }
        for (_, event) in self.host.events.iter().skip(self.events_checked) {
            match event {
                Event::Fault(_) => {
                    self.checks.faults += 1;
                    if !self.failed_now {
                        self.checks.spurious_faults += 1;
                    }
                }
                Event::Watchdog => self.checks.watchdog_stops += 1,
                Event::Fall => self.checks.falls += 1,
                _ => {}
            }
        }
        self.events_checked = self.host.events.len();
    }

    /// The fall check ([`FallWatch`]) after the step that started at `start`.
    fn check_fall(&mut self, start: u64) {
        let tick = self.robot.last_tick();
        let stepping = matches!(
            tick.state,
            BodyState::Starting | BodyState::Walking | BodyState::Stopping
        ) || tick.feet.iter().any(|f| !f.stance);
        let command = *self.robot.command();
        let booting = matches!(
            self.robot.phase(),
            Phase::Detached | Phase::Attached | Phase::Homing
        );
        self.fall = match self.fall {
            _ if booting => FallWatch::Up,
            FallWatch::Up | FallWatch::Stood(_) if tick.state == BodyState::Fallen => {
                FallWatch::Down
            }
            FallWatch::Down if tick.state != BodyState::Fallen => {
                let upright_us = self
                    .upright_since_us
                    .map_or(0, |since| start.saturating_sub(since));
                let wait_s = self.config.balance.upright_time_s;
                let wait_us = (f64::from(wait_s) * 1e6) as u64;
                let early = upright_us + 2 * self.period_us < wait_us;
                if command.mode != Mode::Home {
                    self.checks.stand_ups += 1;
                    if early {
                        self.checks.fallen_steps += 1;
                    }
                }
                FallWatch::Stood(command)
            }
            FallWatch::Stood(held) if command != held => FallWatch::Up,
            watch => watch,
        };
        if self.fall != FallWatch::Up && stepping {
            self.checks.fallen_steps += 1;
        }
    }
}
