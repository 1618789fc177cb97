//! The fixed-rate control loop: simulated time advances in steps of exactly `1 / rate` seconds,
//! however fast or slow frames come (an accumulator of elapsed time steps [`Body::tick`]).
//! [`SimSource`] is the window's live mode on it: the body steered by keys, sliders and gamepad,
//! every tick logged.

use crate::logio::LogSession;
use crate::sources::{Source, Status, Steered, TickSink};
use crate::ui::hud;
use quadwalk_core::{Body, Command, RobotConfig, TickOutput};

/// The most simulated time one [`Sim::advance`] catches up; beyond it time is dropped (a stalled
/// window must not make the robot sprint afterwards).
pub const MAX_CATCH_UP_S: f64 = 0.25;

/// The simulated time of tick `tick` at `rate_hz`, nanoseconds: tick `k` at `k / rate` (the
/// log's clock of every host run).
pub fn tick_time_ns(tick: u64, rate_hz: u32) -> u64 {
    tick.saturating_mul(1_000_000_000) / u64::from(rate_hz.max(1))
}

/// The simulated time of tick `tick` at `rate_hz`, seconds.
pub fn tick_time_s(tick: u64, rate_hz: u32) -> f64 {
    tick as f64 / f64::from(rate_hz.max(1))
}

/// Wall time turned into control ticks at a fixed rate: elapsed time accumulates (at most
/// [`MAX_CATCH_UP_S`] of it) and every whole period of it is one tick due.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clock {
    rate_hz: u32,
    accumulator_s: f64,
}

impl Clock {
    /// A clock at `rate_hz`, nothing accumulated.
    pub fn new(rate_hz: u32) -> Clock {
        Clock {
            rate_hz: rate_hz.max(1),
            accumulator_s: 0.0,
        }
    }

    /// Adds `elapsed_s` of wall time; returns the ticks now due (and takes them off).
    pub fn due(&mut self, elapsed_s: f64) -> u32 {
        if elapsed_s.is_finite() && elapsed_s > 0.0 {
            self.accumulator_s = (self.accumulator_s + elapsed_s).min(MAX_CATCH_UP_S);
        }
        let dt = 1.0 / f64::from(self.rate_hz);
        let mut n = 0;
        while self.accumulator_s + 1e-12 >= dt {
            self.accumulator_s -= dt;
            n += 1;
        }
        n
    }
}

/// A control rate the core accepts, or the error naming the range.
pub fn check_rate(rate_hz: u32) -> Result<(), crate::Error> {
    let (min, max) = (crate::script::min_rate_hz(), crate::script::MAX_RATE_HZ);
    if (min..=max).contains(&rate_hz) {
        Ok(())
    } else {
        Err(crate::Error::Rate { rate_hz, min, max })
    }
}

/// The body and its clock.
#[derive(Clone, Debug)]
pub struct Sim {
    body: Body,
    rate_hz: u32,
    dt_s: f32,
    clock: Clock,
    last: TickOutput,
}

impl Sim {
    /// A standing body ticking at `rate_hz`.
    pub fn new(config: RobotConfig, rate_hz: u32) -> Result<Sim, crate::Error> {
        check_rate(rate_hz)?;
        let body = Body::new(config).map_err(crate::Error::Config)?;
        // The real body's tick count starts at 1 with the first real tick.
        let last = crate::sources::before_first_tick(&body);
        Ok(Sim {
            body,
            rate_hz,
            dt_s: 1.0 / rate_hz as f32,
            clock: Clock::new(rate_hz),
            last,
        })
    }

    /// The control rate, Hz.
    pub fn rate_hz(&self) -> u32 {
        self.rate_hz
    }

    /// The control period, seconds.
    pub fn dt_s(&self) -> f32 {
        self.dt_s
    }

    /// The latest tick's output.
    pub fn last(&self) -> &TickOutput {
        &self.last
    }

    /// The robot configuration.
    pub fn config(&self) -> &RobotConfig {
        self.body.config()
    }

    /// Simulated time of the latest tick, seconds.
    pub fn time_s(&self) -> f64 {
        tick_time_s(self.last.tick, self.rate_hz)
    }

    /// Simulated time of tick `tick`, nanoseconds (the log's clock).
    pub fn tick_time_ns(&self, tick: u64) -> u64 {
        tick_time_ns(tick, self.rate_hz)
    }

    /// Runs exactly one control tick.
    pub fn step(&mut self, command: &Command) -> &TickOutput {
        self.last = self.body.tick(self.dt_s, command);
        &self.last
    }

    /// Adds `elapsed_s` of wall time and runs every tick now due, calling `on_tick` after each.
    /// Returns the number of ticks run.
    pub fn advance(
        &mut self,
        elapsed_s: f64,
        command: &Command,
        mut on_tick: impl FnMut(&TickOutput),
    ) -> u32 {
        let n = self.clock.due(elapsed_s);
        for _ in 0..n {
            let out = *self.step(command);
            on_tick(&out);
        }
        n
    }
}

/// The window's live mode: the core's body, steered, at the fixed control rate, logged.
pub struct SimSource {
    sim: Sim,
    steered: Steered,
}

impl SimSource {
    /// Steers `sim`, logging to `log`.
    pub fn new(sim: Sim, log: LogSession) -> SimSource {
        SimSource {
            sim,
            steered: Steered::new(log),
        }
    }
}

impl Source for SimSource {
    fn title(&self) -> String {
        "quadwalk-viewer".to_owned()
    }

    fn advance(&mut self, dt_s: f64, sink: &mut dyn TickSink) -> Result<(), crate::Error> {
        self.steered.controls.update(dt_s as f32);
        let command = self.steered.controls.command();
        let rate_hz = self.sim.rate_hz();
        let log = &mut self.steered.log;
        let mut failure = None;
        self.sim.advance(dt_s, &command, |out| {
            if let Err(e) = log.record(tick_time_ns(out.tick, rate_hz), &command, out) {
                failure.get_or_insert(e);
            }
            sink.tick(tick_time_s(out.tick, rate_hz), out);
        });
        failure.map_or(Ok(()), Err)
    }

    fn current(&self) -> &TickOutput {
        self.sim.last()
    }

    fn status(&self) -> Status {
        Status {
            name: "live".to_owned(),
            time_s: self.sim.time_s(),
            rate_hz: self.sim.rate_hz(),
            log: self.steered.log.status().to_owned(),
            mode: Some(quadwalk_log::mode_name(self.steered.controls.mode).to_owned()),
        }
    }

    fn panel(&mut self, ui: &mut egui::Ui) {
        let max_speed_mps = self.sim.config().gait.max_speed_mps;
        hud::sliders(ui, &mut self.steered.controls, max_speed_mps);
    }

    fn steered(&mut self) -> Option<&mut Steered> {
        Some(&mut self.steered)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_follow_simulated_time_not_frames() {
        let mut sim = Sim::new(RobotConfig::SEED, 100).unwrap();
        let mut ticks = 0;
        // One second of frames at 60 Hz.
        for _ in 0..60 {
            ticks += sim.advance(1.0 / 60.0, &Command::STAND, |_| {});
        }
        assert!((99..=100).contains(&ticks), "{ticks}");
        // And at 250 Hz.
        let mut sim = Sim::new(RobotConfig::SEED, 100).unwrap();
        let mut n = 0;
        for _ in 0..250 {
            n += sim.advance(1.0 / 250.0, &Command::STAND, |_| {});
        }
        assert!((99..=100).contains(&n), "{n}");
        assert_eq!(sim.last().tick, u64::from(n));
    }

    #[test]
    fn a_stall_does_not_make_the_robot_sprint() {
        let mut sim = Sim::new(RobotConfig::SEED, 100).unwrap();
        let n = sim.advance(10.0, &Command::STAND, |_| {});
        assert_eq!(n, 25);
    }

    #[test]
    fn before_its_first_tick_the_body_stands_with_no_error() {
        let sim = Sim::new(RobotConfig::SEED, 100).unwrap();
        assert_eq!(sim.last().error, None);
        assert_eq!(sim.last().tick, 0);
        assert_eq!(sim.last().state, quadwalk_core::BodyState::Standing);
    }

    #[test]
    fn rates_outside_the_core_limits_are_refused() {
        assert!(Sim::new(RobotConfig::SEED, 10).is_err());
        assert!(Sim::new(RobotConfig::SEED, 20).is_ok());
        assert!(Sim::new(RobotConfig::SEED, 10_001).is_err());
    }

    #[test]
    fn the_log_clock_is_in_simulated_nanoseconds() {
        let sim = Sim::new(RobotConfig::SEED, 100).unwrap();
        assert_eq!(sim.tick_time_ns(1), 10_000_000);
        assert_eq!(sim.tick_time_ns(100), 1_000_000_000);
    }
}
