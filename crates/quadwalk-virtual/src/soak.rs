//! The soak: the robot application for a long simulated time on [`Sim`], with a random host
//! (commands, pings, floods at 1 kHz, silences, line noise, frames cut mid-way, arming after
//! faults), random servo-bus faults (NACK, timeout, stuck bus, hangs past the hardware
//! watchdog) and random IMU events (readings that stop, fail on the IMU's bus, are refused,
//! noisy or stuck; the body tipped over past the fall limit and set upright again), every step
//! checked ([`crate::Checks`]). The same seed gives the same run.
//!
//! Every failed check is reported with its step, its simulated time and what was injected
//! around it ([`FailedCheck`]), and [`soak_traced`] hands every step to a tracer: the program's
//! `--from STEP` replays a run and prints the steps from there ([`StepRecord`]'s lines).
//! [`soak_seeds`] runs many seeds on all cores, for the long soak before a release.

use crate::faults::{FaultKind, FaultPlan, FaultWindow};
use crate::imu::{ImuEvent, ImuEventKind, SimImu};
use crate::sim::{Checks, Sim, StepInfo};
use quadwalk_core::{BodyState, Command, Gait, Mode, RobotConfig};
use quadwalk_link::{Action, BusError, Phase, Request};
use quadwalk_robot::{RobotError, Settings};
use std::fmt;
use std::time::{Duration, Instant as WallClock};

/// How far around a failed check (before it) the report lists the injected bus faults and IMU
/// events, microseconds.
pub const NEAR_US: u64 = 2_000_000;

/// How many failed checks a report keeps in detail (the rest are counted).
pub const MAX_FAILURES: usize = 16;

/// How many steps before a failed check its replay line starts (`--from`).
pub const REPLAY_LEAD_STEPS: u64 = 100;

/// The IMU's noise and events come from their own stream of the seed, so the host and the bus
/// faults of a seed are the same with or without them.
const IMU_STREAM: u64 = 0x1A2B_3C4D_5E6F_7081;

/// A small seeded generator (xorshift64*): the same run for the same seed.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    /// A generator from `seed` (any value; 0 is replaced).
    pub fn new(seed: u64) -> Rng {
        Rng(seed.max(1).wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    /// Uniform in `0..n` (0 when `n` is 0).
    pub fn below(&mut self, n: u64) -> u64 {
        self.next_u64().checked_rem(n).unwrap_or(0)
    }
    /// Uniform in `lo..=hi`.
    pub fn between(&mut self, lo: u64, hi: u64) -> u64 {
        lo + self.below(hi.saturating_sub(lo) + 1)
    }
    /// Uniform in `[-1, 1]`.
    pub fn signed_unit(&mut self) -> f32 {
        (self.below(2001) as f32 - 1000.0) / 1000.0
    }
    /// True with probability `1 / n`.
    pub fn one_in(&mut self, n: u64) -> bool {
        self.below(n) == 0
    }
    /// `n` random bytes.
    pub fn bytes(&mut self, n: usize) -> Vec<u8> {
        (0..n).map(|_| self.next_u64() as u8).collect()
    }
}

/// What the random host does for a while.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Behaviour {
    /// A command every few steps, pings.
    Normal,
    /// Ten commands every step (1 kHz at 100 Hz).
    Flood,
    /// Nothing at all.
    Silent,
    /// Commands between bursts of garbage and frames cut mid-way.
    Noisy,
}

impl Behaviour {
    /// Its name in a report.
    const fn name(self) -> &'static str {
        match self {
            Behaviour::Normal => "normal",
            Behaviour::Flood => "flood",
            Behaviour::Silent => "silent",
            Behaviour::Noisy => "noisy",
        }
    }
}

/// How a soak runs: its length, its seed, and whether the IMU is on the board.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SoakOptions {
    /// Simulated time, seconds.
    pub seconds: u64,
    /// The seed: the same seed, the same run.
    pub seed: u64,
}

/// A failed check, with what was going on: enough to replay it from its report alone.
#[derive(Clone, Debug, PartialEq)]
pub struct FailedCheck {
    /// The step over the whole run, from 1 (`--from` takes it).
    pub step: u64,
    /// When the step started, simulated microseconds since power-on.
    pub time_us: u64,
    /// The checks it failed ([`Checks::violations`]' names).
    pub checks: Vec<&'static str>,
    /// The step, its timing and bus outcome.
    pub info: StepInfo,
    /// The robot's phase after it.
    pub phase: Phase,
    /// The body's state after it.
    pub body: BodyState,
    /// The command's mode after it.
    pub mode: Mode,
    /// What the host was doing.
    pub host: &'static str,
    /// The bus fault windows active at the step or ended within [`NEAR_US`] before it.
    pub bus_faults: Vec<FaultWindow>,
    /// The IMU events active at the step or ended within [`NEAR_US`] before it.
    pub imu_events: Vec<ImuEvent>,
}

/// `h:mm:ss.mmm` of simulated microseconds.
fn clock(us: u64) -> String {
    let ms = us / 1_000;
    format!(
        "{}:{:02}:{:02}.{:03}",
        ms / 3_600_000,
        ms / 60_000 % 60,
        ms / 1_000 % 60,
        ms % 1_000
    )
}

/// Where `[start, end)` lies from `now`: active, or how long ago it ended (or when it starts).
fn relation(start_us: u64, end_us: u64, now_us: u64) -> String {
    if (start_us..end_us).contains(&now_us) {
        "active".into()
    } else if end_us <= now_us {
        format!("ended {:.6} s before", (now_us - end_us) as f64 / 1e6)
    } else {
        format!("starts {:.6} s after", (start_us - now_us) as f64 / 1e6)
    }
}

/// The bus windows and IMU events, with where each lies from `now_us`; `none` for none.
fn injected(bus: &[FaultWindow], imu: &[ImuEvent], now_us: u64) -> String {
    let mut parts: Vec<String> = bus
        .iter()
        .map(|w| {
            format!(
                "{}@{:.6}+{:.6} ({})",
                w.kind,
                w.start_us as f64 / 1e6,
                w.duration_us as f64 / 1e6,
                relation(w.start_us, w.end_us(), now_us)
            )
        })
        .collect();
    parts.extend(
        imu.iter()
            .map(|e| format!("{e} ({})", relation(e.start_us, e.end_us(), now_us))),
    );
    if parts.is_empty() {
        "none".into()
    } else {
        parts.join(", ")
    }
}

impl fmt::Display for FailedCheck {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "step {} at {:.6} s ({}): {}; robot step {}, {} us on the bus{}{}, phase {}, body {:?}, mode {:?}, host {}; injected: {}",
            self.step,
            self.time_us as f64 / 1e6,
            clock(self.time_us),
            self.checks.join(", "),
            self.info.robot_step,
            self.info.spent_us,
            if self.info.hung { ", hung" } else { "" },
            if self.info.reset { ", reset" } else { "" },
            self.phase.name(),
            self.body,
            self.mode,
            self.host,
            injected(&self.bus_faults, &self.imu_events, self.time_us)
        )
    }
}

/// What a soak did and found.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SoakReport {
    /// The seed.
    pub seed: u64,
    /// The simulated time asked for, seconds.
    pub seconds: u64,
    /// Every check over the run.
    pub checks: Checks,
    /// Bus fault windows injected, by kind ([`FaultKind::ALL`]'s order).
    pub bus_faults: [u64; 4],
    /// IMU events injected, by kind ([`ImuEventKind::NAMES`]' order).
    pub imu_events: [u64; 6],
    /// Requests the host sent whole.
    pub requests: u64,
    /// Garbage bursts and frames cut mid-way.
    pub noise: u64,
    /// Floods (a second of ten commands a step) and silences.
    pub floods: u64,
    /// Silences (no frame for 0.1–2 s).
    pub silences: u64,
    /// Frames the robot rejected (the last robot's count).
    pub rejected_frames: u32,
    /// Arms the host sent after a fault, disarm or reset.
    pub arms: u64,
    /// The first [`MAX_FAILURES`] steps that failed a check, in detail.
    pub failures: Vec<FailedCheck>,
    /// Steps that failed a check beyond those.
    pub failures_left_off: u64,
    /// Wall time the run took.
    pub wall: Duration,
}

impl SoakReport {
    /// True when every check passed.
    pub fn clean(&self) -> bool {
        self.checks.clean()
    }

    /// The command that replays the run from `step`, reporting every step from there.
    pub fn replay(&self, step: u64) -> String {
        format!(
            "cargo run --release -p quadwalk-virtual -- --soak {} --seed {} --from {}",
            self.seconds,
            self.seed,
            step.saturating_sub(REPLAY_LEAD_STEPS).max(1)
        )
    }
}

impl fmt::Display for SoakReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let c = &self.checks;
        let hours = c.time_us as f64 / 3.6e9;
        writeln!(
            f,
            "soak (seed {}): {:.3} simulated hours, {} control steps in {:.1} s of wall time ({:.0}x real time)",
            self.seed,
            hours,
            c.steps,
            self.wall.as_secs_f64(),
            c.time_us as f64 / 1e6 / self.wall.as_secs_f64().max(1e-9)
        )?;
        let [nack, timeout, stuck, hang] = self.bus_faults;
        writeln!(
            f,
            "bus faults injected: {nack} nack, {timeout} timeout, {stuck} stuck bus, {hang} hang; answered: {} fault states, {} watchdog resets (each booted disarmed with its boot event)",
            c.faults, c.resets
        )?;
        let imu: Vec<String> = self
            .imu_events
            .iter()
            .zip(ImuEventKind::NAMES)
            .map(|(n, name)| format!("{n} {name}"))
            .collect();
        writeln!(
            f,
            "imu events injected: {}; answered: {} falls, {} stand-ups",
            imu.join(", "),
            c.falls,
            c.stand_ups
        )?;
        writeln!(
            f,
            "link: {} requests, {} noise bursts or cut frames, {} floods at 1 kHz, {} silences ({} link-watchdog stops), {} arms",
            self.requests, self.noise, self.floods, self.silences, c.watchdog_stops, self.arms
        )?;
        writeln!(
            f,
            "checks: {} out-of-limit pulses, {} overruns ({} more after hangs shorter than the watchdog), {} steps with outputs on while safe, {} late faults, {} spurious faults, {} late stops, {} missing boot events, {} steps taken while fallen; longest step without a hang {} us",
            c.out_of_limit,
            c.overruns,
            c.hang_overruns,
            c.unsafe_outputs,
            c.late_faults,
            c.spurious_faults,
            c.late_stops,
            c.missing_boot_events,
            c.fallen_steps,
            c.longest_step_us
        )?;
        for failure in &self.failures {
            writeln!(f, "failed: {failure}")?;
            writeln!(f, "  replay: {}", self.replay(failure.step))?;
        }
        if self.failures_left_off > 0 {
            writeln!(
                f,
                "failed: {} more steps (not listed)",
                self.failures_left_off
            )?;
        }
        f.write_str(if self.clean() { "PASS" } else { "FAIL" })
    }
}

/// A random valid-looking command (the robot checks it; some may be refused).
fn random_command(rng: &mut Rng) -> Command {
    let gaits = Gait::NAMED;
    let gait = gaits
        .get(rng.below(gaits.len() as u64) as usize)
        .copied()
        .unwrap_or(Gait::Walk);
    match rng.below(10) {
        0 => Command {
            mode: Mode::Stand,
            ..Command::STAND
        },
        1 => Command {
            mode: Mode::Home,
            ..Command::STAND
        },
        _ => Command {
            gait,
            ..Command::walk(rng.signed_unit(), rng.signed_unit())
        },
    }
}

/// A random bus fault window starting at `start_us`.
fn random_window(rng: &mut Rng, start_us: u64) -> FaultWindow {
    let kind = match rng.below(10) {
        0..=2 => FaultKind::Nack,
        3..=4 => FaultKind::Timeout,
        5..=7 => FaultKind::Stuck,
        _ => FaultKind::Hang,
    };
    let duration_us = match kind {
        // Past the hardware watchdog: the stall it exists for.
        FaultKind::Hang => rng.between(60_000, 600_000),
        // From a blip the retries ride through to a board gone for seconds.
        _ => [3_000, 15_000, 25_000, 60_000, 300_000, 2_000_000, 5_000_000]
            .get(rng.below(7) as usize)
            .copied()
            .unwrap_or(25_000),
    };
    FaultWindow {
        kind,
        start_us,
        duration_us,
    }
}

/// A random IMU event starting at `start_us`: a tilt past the fall limit three times in ten,
/// otherwise one of the IMU's own faults, from a few steps (ridden through) to seconds.
fn random_imu_event(rng: &mut Rng, start_us: u64) -> ImuEvent {
    let outage = |rng: &mut Rng| {
        [10_000, 20_000, 40_000, 100_000, 1_000_000, 5_000_000]
            .get(rng.below(6) as usize)
            .copied()
            .unwrap_or(100_000)
    };
    let (kind, duration_us) = match rng.below(20) {
        0..=2 => (ImuEventKind::Silent, outage(rng)),
        3..=5 => {
            let error = [BusError::Nack, BusError::Timeout, BusError::StuckBus]
                .get(rng.below(3) as usize)
                .copied()
                .unwrap_or(BusError::Nack);
            (ImuEventKind::Bus(error), outage(rng))
        }
        6..=7 => (ImuEventKind::Implausible, outage(rng)),
        8..=10 => (ImuEventKind::Noisy, rng.between(1_000_000, 10_000_000)),
        11..=13 => (ImuEventKind::Stuck, rng.between(1_000_000, 10_000_000)),
        _ => {
            // 0.5–1.2 rad (the fall limit is 0.40) toward any side.
            let angle = rng.between(500, 1_200) as f32 / 1_000.0;
            let heading = rng.signed_unit() * std::f32::consts::PI;
            let kind = ImuEventKind::Tilt {
                roll_rad: angle * heading.cos(),
                pitch_rad: angle * heading.sin(),
            };
            (kind, rng.between(500_000, 5_000_000))
        }
    };
    ImuEvent {
        kind,
        start_us,
        duration_us,
    }
}

/// One control step of the soak, as [`soak_traced`] hands it to its tracer; its `Display` is
/// the line `--from` prints.
#[derive(Clone, Debug)]
pub struct StepRecord<'a> {
    /// The step's number over the whole run, from 1 (what `--from` takes).
    pub step: u64,
    /// The step's timing and bus outcome.
    pub info: StepInfo,
    /// The robot's phase after it.
    pub phase: Phase,
    /// The body's state after it.
    pub body: BodyState,
    /// The command the body runs on.
    pub command: Command,
    /// What the host was doing.
    pub host: &'static str,
    /// Requests the host sent whole before it (over the run).
    pub requests: u64,
    /// Requests it sent whole for this step.
    pub sent: u64,
    /// The bus fault windows active at its start or ended within [`NEAR_US`] before.
    pub bus_faults: &'a [FaultWindow],
    /// The IMU events active at its start or ended within [`NEAR_US`] before.
    pub imu_events: &'a [ImuEvent],
    /// The invariants it violated.
    pub violated: &'a [&'static str],
    /// The checks after it.
    pub checks: &'a Checks,
}

impl fmt::Display for StepRecord<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let i = &self.info;
        write!(
            f,
            "step {} t {:.6} s ({}) robot step {}: bus {} us{}{}{}, phase {}, body {:?}, mode {:?} ({:+.2} fwd, {:+.2} left, {:+.2} turn), host {} sent {}; injected: {}",
            self.step,
            i.start_us as f64 / 1e6,
            clock(i.start_us),
            i.robot_step,
            i.spent_us,
            if i.failed { ", failed" } else { "" },
            if i.hung { ", hung" } else { "" },
            if i.reset { ", reset" } else { "" },
            self.phase.name(),
            self.body,
            self.command.mode,
            self.command.steering.forward,
            self.command.steering.left,
            self.command.steering.turn,
            self.host,
            self.sent,
            injected(self.bus_faults, self.imu_events, i.start_us)
        )?;
        if !self.violated.is_empty() {
            write!(f, "; FAILED: {}", self.violated.join(", "))?;
        }
        Ok(())
    }
}

/// Runs the soak for `seconds` of simulated time with `seed`.
pub fn soak(
    config: RobotConfig,
    settings: Settings,
    seconds: u64,
    seed: u64,
) -> Result<SoakReport, RobotError> {
    soak_traced(config, settings, SoakOptions { seconds, seed }, &mut |_| {})
}

/// Keeps the windows that are active at `now_us` or ended within [`NEAR_US`] before it.
fn prune<T>(recent: &mut Vec<T>, now_us: u64, end_us: impl Fn(&T) -> u64) {
    recent.retain(|w| end_us(w).saturating_add(NEAR_US) > now_us);
}

/// [`soak`], handing every step to `trace` (after the step, with what was injected around it).
pub fn soak_traced(
    config: RobotConfig,
    settings: Settings,
    options: SoakOptions,
    trace: &mut dyn FnMut(&StepRecord<'_>),
) -> Result<SoakReport, RobotError> {
    let SoakOptions { seconds, seed } = options;
    let started = WallClock::now();
    let mut rng = Rng::new(seed);
    let mut imu_rng = Rng::new(seed ^ IMU_STREAM);
    let imu = SimImu::new(imu_rng.next_u64());
    let mut sim = Sim::new(config, settings, FaultPlan::none())?.with_imu(imu);
    let mut report = SoakReport {
        seed,
        seconds,
        ..SoakReport::default()
    };
    let end_us = seconds.saturating_mul(1_000_000);
    let period_us = settings.period_us().max(1);
    let mut behaviour = Behaviour::Normal;
    let mut behaviour_until = 0;
    let mut next_fault_us = rng.between(3_000_000, 10_000_000);
    let mut next_imu_us = imu_rng.between(3_000_000, 30_000_000);
    let mut recent_bus: Vec<FaultWindow> = Vec::new();
    let mut recent_imu: Vec<ImuEvent> = Vec::new();
    let mut safe_since: Option<u64> = None;
    let mut arm_after = 0;
    // After a fall, half the time the host waits it out: only `Stand` commands until the body
    // stands again (or 10 s passed), so the robot gets up by itself; otherwise it goes on
    // commanding (a fallen body sent home goes home).
    let mut patient_until: Option<u64> = None;
    let mut was_fallen = false;
    while sim.now_us() < end_us {
        let now = sim.now_us();
        let requests_before = report.requests;
        if now >= next_fault_us {
            let start = now + rng.below(period_us);
            let window = random_window(&mut rng, start);
            report.bus_faults[FaultKind::ALL
                .iter()
                .position(|k| *k == window.kind)
                .unwrap_or(0)] += 1;
            next_fault_us = window.end_us() + rng.between(2_000_000, 20_000_000);
            sim.plan_mut().push(window);
            recent_bus.push(window);
        }
        if now >= next_imu_us
            && let Some(imu) = sim.imu_mut()
        {
            let event = random_imu_event(&mut imu_rng, now);
            if let Some(n) = report.imu_events.get_mut(event.kind.index()) {
                *n += 1;
            }
            next_imu_us = event.end_us() + imu_rng.between(3_000_000, 30_000_000);
            imu.push(event);
            recent_imu.push(event);
        }
        if now >= behaviour_until {
            behaviour = match rng.below(10) {
                0 => Behaviour::Flood,
                1 => Behaviour::Silent,
                2 | 3 => Behaviour::Noisy,
                _ => Behaviour::Normal,
            };
            let length = match behaviour {
                Behaviour::Flood => 1_000_000,
                Behaviour::Silent => rng.between(100_000, 2_000_000),
                _ => rng.between(1_000_000, 10_000_000),
            };
            match behaviour {
                Behaviour::Flood => report.floods += 1,
                Behaviour::Silent => report.silences += 1,
                _ => {}
            }
            behaviour_until = now + length;
        }
        let body = sim.last_telemetry().map(|t| t.tick.state);
        let fallen = body == Some(BodyState::Fallen);
        if fallen && !was_fallen && patient_until.is_none() && imu_rng.one_in(2) {
            patient_until = Some(now + 10_000_000);
        }
        was_fallen = fallen;
        if body == Some(BodyState::Standing) || patient_until.is_some_and(|t| now >= t) {
            patient_until = None;
        }
        let phase = sim.last_telemetry().map(|t| t.phase);
        let safe = matches!(phase, Some(Phase::Fault(_) | Phase::Disarmed));
        match (safe, safe_since) {
            (true, None) => {
                safe_since = Some(now);
                arm_after = rng.between(100_000, 1_500_000);
            }
            (false, Some(_)) => safe_since = None,
            _ => {}
        }
        if behaviour != Behaviour::Silent {
            if let Some(since) = safe_since
                && now.saturating_sub(since) >= arm_after
            {
                sim.send(Request::Action(Action::Arm));
                report.arms += 1;
                report.requests += 1;
                safe_since = None;
            }
            let commands = match behaviour {
                Behaviour::Flood => 10,
                _ => u64::from(rng.one_in(4)),
            };
            for _ in 0..commands {
                let command = random_command(&mut rng);
                let command = if patient_until.is_some() {
                    Command::STAND
                } else {
                    command
                };
                let at_step = rng.one_in(8).then(|| rng.below(400));
                sim.send(Request::Command { command, at_step });
                report.requests += 1;
            }
            if rng.one_in(20) {
                sim.send(Request::Ping { host_time_us: now });
                report.requests += 1;
            }
            if rng.one_in(30_000) {
                sim.send(Request::Action(Action::Disarm));
                report.requests += 1;
            }
            if behaviour == Behaviour::Noisy && rng.one_in(10) {
                if rng.one_in(2) {
                    let n = rng.between(1, 64) as usize;
                    let garbage = rng.bytes(n);
                    sim.send_bytes(&garbage);
                } else {
                    let command = random_command(&mut rng);
                    let keep = rng.between(1, 40) as usize;
                    sim.send_truncated(
                        Request::Command {
                            command,
                            at_step: None,
                        },
                        keep,
                    );
                }
                report.noise += 1;
            }
        }
        let before = sim.checks().clone();
        sim.step();
        let info = *sim.last_step();
        prune(&mut recent_bus, info.start_us, FaultWindow::end_us);
        prune(&mut recent_imu, info.start_us, ImuEvent::end_us);
        let violated = sim.checks().violated_since(&before);
        let record = StepRecord {
            step: sim.checks().steps,
            info,
            phase: sim.robot().phase(),
            body: sim.robot().last_tick().state,
            command: *sim.robot().command(),
            host: behaviour.name(),
            requests: report.requests,
            sent: report.requests - requests_before,
            bus_faults: &recent_bus,
            imu_events: &recent_imu,
            violated: &violated,
            checks: sim.checks(),
        };
        if !violated.is_empty() {
            if report.failures.len() < MAX_FAILURES {
                report.failures.push(FailedCheck {
                    step: record.step,
                    time_us: info.start_us,
                    checks: violated.clone(),
                    info,
                    phase: record.phase,
                    body: record.body,
                    mode: record.command.mode,
                    host: record.host,
                    bus_faults: recent_bus.clone(),
                    imu_events: recent_imu.clone(),
                });
            } else {
                report.failures_left_off += 1;
            }
        }
        trace(&record);
    }
    report.checks = sim.checks().clone();
    report.rejected_frames = sim.robot().rejected_frames();
    report.wall = started.elapsed();
    Ok(report)
}

/// The soaks of many seeds ([`soak_seeds`]): one report per seed, in seed order.
#[derive(Clone, Debug, Default)]
pub struct SeedTable {
    /// Simulated time per seed, seconds.
    pub seconds: u64,
    /// Each seed's report.
    pub reports: Vec<SoakReport>,
    /// Wall time for all of them.
    pub wall: Duration,
    /// The threads they ran on.
    pub threads: usize,
}

impl SeedTable {
    /// True when every seed passed every check.
    pub fn clean(&self) -> bool {
        self.reports.iter().all(SoakReport::clean)
    }

    /// Every check summed over the seeds (the longest step: the longest of any).
    pub fn total(&self) -> Checks {
        let mut t = Checks::default();
        for c in self.reports.iter().map(|r| &r.checks) {
            t.steps += c.steps;
            t.time_us += c.time_us;
            t.out_of_limit += c.out_of_limit;
            t.overruns += c.overruns;
            t.hang_overruns += c.hang_overruns;
            t.unsafe_outputs += c.unsafe_outputs;
            t.late_faults += c.late_faults;
            t.spurious_faults += c.spurious_faults;
            t.late_stops += c.late_stops;
            t.resets += c.resets;
            t.missing_boot_events += c.missing_boot_events;
            t.faults += c.faults;
            t.watchdog_stops += c.watchdog_stops;
            t.longest_step_us = t.longest_step_us.max(c.longest_step_us);
            t.falls += c.falls;
            t.stand_ups += c.stand_ups;
            t.fallen_steps += c.fallen_steps;
        }
        t
    }
}

/// One row of the table: a label, then the counts (resets, faults, falls, stand-ups, every
/// violation), the longest step and the verdict.
fn row(f: &mut fmt::Formatter<'_>, label: &str, c: &Checks) -> fmt::Result {
    write!(
        f,
        "{label:>7} {:>9} {:>6} {:>6} {:>6} {:>6}",
        c.steps, c.resets, c.faults, c.falls, c.stand_ups
    )?;
    for v in c.violations() {
        write!(f, " {:>w$}", v.count, w = v.column.len())?;
    }
    writeln!(
        f,
        " {:>8} {}",
        c.longest_step_us,
        if c.clean() { "PASS" } else { "FAIL" }
    )
}

impl fmt::Display for SeedTable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let total = self.total();
        writeln!(
            f,
            "long soak: {} seeds x {:.3} simulated hours ({:.1} simulated hours, {} control steps) in {:.1} s of wall time on {} threads",
            self.reports.len(),
            self.seconds as f64 / 3600.0,
            total.time_us as f64 / 3.6e9,
            total.steps,
            self.wall.as_secs_f64(),
            self.threads
        )?;
        write!(
            f,
            "{:>7} {:>9} {:>6} {:>6} {:>6} {:>6}",
            "seed", "steps", "resets", "faults", "falls", "stood"
        )?;
        for v in total.violations() {
            write!(f, " {}", v.column)?;
        }
        writeln!(f, " {:>8} verdict", "max-us")?;
        for r in &self.reports {
            row(f, &r.seed.to_string(), &r.checks)?;
        }
        row(f, "all", &total)?;
        for r in self.reports.iter().filter(|r| !r.clean()) {
            for failure in &r.failures {
                writeln!(f, "seed {} failed: {failure}", r.seed)?;
                writeln!(f, "  replay: {}", r.replay(failure.step))?;
            }
        }
        let failed = self.reports.iter().filter(|r| !r.clean()).count();
        if failed == 0 {
            f.write_str("PASS")
        } else {
            write!(f, "FAIL ({failed} of {} seeds)", self.reports.len())
        }
    }
}

/// The soak for every seed of `seeds`, `seconds` each, on all cores (rayon), with a progress
/// bar on stderr when `progress` (shown only on a terminal): the long soak before a release.
pub fn soak_seeds(
    config: RobotConfig,
    settings: Settings,
    seconds: u64,
    seeds: std::ops::RangeInclusive<u64>,
    progress: bool,
) -> Result<SeedTable, RobotError> {
    use rayon::prelude::*;
    let started = WallClock::now();
    let count = seeds.end().saturating_sub(*seeds.start()).saturating_add(1);
    let bar = if progress {
        indicatif::ProgressBar::new(count.saturating_mul(seconds))
    } else {
        indicatif::ProgressBar::hidden()
    };
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{elapsed_precise} [{bar:40}] {pos}/{len} simulated s, {msg} (eta {eta})",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    let failed = std::sync::atomic::AtomicU64::new(0);
    let reports: Result<Vec<SoakReport>, RobotError> = seeds
        .into_par_iter()
        .map(|seed| {
            let mut counted = 0;
            let report = soak_traced(config, settings, SoakOptions { seconds, seed }, &mut |r| {
                let t = r.info.start_us / 1_000_000;
                if t > counted && t <= seconds {
                    bar.inc(t - counted);
                    counted = t;
                }
            })?;
            bar.inc(seconds.saturating_sub(counted));
            if !report.clean() {
                let n = failed.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                bar.set_message(format!("{n} seeds failed"));
            }
            Ok(report)
        })
        .collect();
    bar.finish_and_clear();
    Ok(SeedTable {
        seconds,
        reports: reports?,
        wall: started.elapsed(),
        threads: rayon::current_num_threads(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Seed 303's failure as the report named it before the fix: the line carries the step, the
    /// time, the robot's view and the hang around it, and the replay starts 100 steps earlier.
    #[test]
    fn a_failed_check_names_its_step_time_and_the_faults_around_it() {
        let hang = FaultWindow {
            kind: FaultKind::Hang,
            start_us: 11_963_853_958,
            duration_us: 387_307,
        };
        let failure = FailedCheck {
            step: 1_191_107,
            time_us: 11_964_220_000,
            checks: vec!["missing boot events"],
            info: StepInfo {
                start_us: 11_964_220_000,
                spent_us: 21_304,
                robot_step: 1,
                ..StepInfo::default()
            },
            phase: Phase::Disarmed,
            body: BodyState::Home,
            mode: Mode::Home,
            host: "normal",
            bus_faults: vec![hang],
            imu_events: Vec::new(),
        };
        assert_eq!(
            failure.to_string(),
            "step 1191107 at 11964.220000 s (3:19:24.220): missing boot events; robot step 1, 21304 us on the bus, phase disarmed, body Home, mode Home, host normal; injected: hang@11963.853958+0.387307 (active)"
        );
        let report = SoakReport {
            seed: 303,
            seconds: 28_800,
            ..SoakReport::default()
        };
        assert_eq!(
            report.replay(failure.step),
            "cargo run --release -p quadwalk-virtual -- --soak 28800 --seed 303 --from 1191007"
        );
        assert!(
            injected(&[hang], &[], 11_964_241_265).contains("(ended 0.000000 s before)"),
            "{}",
            injected(&[hang], &[], 11_964_241_265)
        );
    }
}
