//! The soak: the robot application for a long simulated time on [`Sim`], with a random host
//! (commands, pings, floods at 1 kHz, silences, line noise, frames cut mid-way, arming after
//! faults) and random servo-bus faults (NACK, timeout, stuck bus, hangs past the hardware
//! watchdog), every step checked ([`crate::Checks`]). The same seed gives the same run.

use crate::faults::{FaultKind, FaultPlan, FaultWindow};
use crate::sim::{Checks, Sim};
use quadwalk_core::{Command, Gait, Mode, RobotConfig};
use quadwalk_link::{Action, Phase, Request};
use quadwalk_robot::{RobotError, Settings};
use std::fmt;
use std::time::{Duration, Instant as WallClock};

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

/// What a soak did and found.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct SoakReport {
    /// The seed.
    pub seed: u64,
    /// Every check over the run.
    pub checks: Checks,
    /// Bus fault windows injected, by kind ([`FaultKind::ALL`]'s order).
    pub bus_faults: [u64; 4],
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
    /// Wall time the run took.
    pub wall: Duration,
}

impl SoakReport {
    /// True when every check passed.
    pub fn clean(&self) -> bool {
        self.checks.clean()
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
        writeln!(
            f,
            "link: {} requests, {} noise bursts or cut frames, {} floods at 1 kHz, {} silences ({} link-watchdog stops), {} arms",
            self.requests, self.noise, self.floods, self.silences, c.watchdog_stops, self.arms
        )?;
        writeln!(
            f,
            "checks: {} out-of-limit pulses, {} overruns ({} more after hangs shorter than the watchdog), {} steps with outputs on while safe, {} late faults, {} spurious faults, {} late stops, {} missing boot events; longest step without a hang {} us",
            c.out_of_limit,
            c.overruns,
            c.hang_overruns,
            c.unsafe_outputs,
            c.late_faults,
            c.spurious_faults,
            c.late_stops,
            c.missing_boot_events,
            c.longest_step_us
        )?;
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

/// Runs the soak for `seconds` of simulated time with `seed`.
pub fn soak(
    config: RobotConfig,
    settings: Settings,
    seconds: u64,
    seed: u64,
) -> Result<SoakReport, RobotError> {
    let started = WallClock::now();
    let mut rng = Rng::new(seed);
    let mut sim = Sim::new(config, settings, FaultPlan::none())?;
    let mut report = SoakReport {
        seed,
        ..SoakReport::default()
    };
    let end_us = seconds.saturating_mul(1_000_000);
    let period_us = settings.period_us().max(1);
    let mut behaviour = Behaviour::Normal;
    let mut behaviour_until = 0;
    let mut next_fault_us = rng.between(3_000_000, 10_000_000);
    let mut safe_since: Option<u64> = None;
    let mut arm_after = 0;
    while sim.now_us() < end_us {
        let now = sim.now_us();
        if now >= next_fault_us {
            let start = now + rng.below(period_us);
            let window = random_window(&mut rng, start);
            report.bus_faults[FaultKind::ALL
                .iter()
                .position(|k| *k == window.kind)
                .unwrap_or(0)] += 1;
            next_fault_us = window.end_us() + rng.between(2_000_000, 20_000_000);
            sim.plan_mut().push(window);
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
        sim.step();
    }
    report.checks = sim.checks().clone();
    report.rejected_frames = sim.robot().rejected_frames();
    report.wall = started.elapsed();
    Ok(report)
}
