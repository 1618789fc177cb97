//! The fixed-rate control loop: simulated time advances in steps of exactly `1 / rate` seconds,
//! however fast or slow frames come (an accumulator of elapsed time steps [`Body::tick`]).

use quadwalk_core::{Body, Command, RobotConfig, TickOutput};

/// The most simulated time one [`Sim::advance`] catches up; beyond it time is dropped (a stalled
/// window must not make the robot sprint afterwards).
pub const MAX_CATCH_UP_S: f64 = 0.25;

/// The body and its clock.
#[derive(Clone, Debug)]
pub struct Sim {
    body: Body,
    rate_hz: u32,
    dt_s: f32,
    accumulator_s: f64,
    last: TickOutput,
}

impl Sim {
    /// A standing body ticking at `rate_hz`.
    pub fn new(config: RobotConfig, rate_hz: u32) -> Result<Sim, String> {
        let min = crate::script::min_rate_hz();
        if !(min..=crate::script::MAX_RATE_HZ).contains(&rate_hz) {
            return Err(format!(
                "rate must be in [{min}, {}] Hz, not {rate_hz}",
                crate::script::MAX_RATE_HZ
            ));
        }
        let body = Body::new(config).map_err(|e| format!("robot configuration: {e}"))?;
        // What the body looks like before its first tick (a zero-time tick on a copy, so the
        // real body's tick count starts at 1 with the first real tick).
        let last = body.clone().tick(0.0, &Command::STAND);
        Ok(Sim {
            body,
            rate_hz,
            dt_s: 1.0 / rate_hz as f32,
            accumulator_s: 0.0,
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
        self.last.tick as f64 / f64::from(self.rate_hz)
    }

    /// Simulated time of tick `tick`, nanoseconds (the log's clock).
    pub fn tick_time_ns(&self, tick: u64) -> u64 {
        tick.saturating_mul(1_000_000_000) / u64::from(self.rate_hz)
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
        if elapsed_s.is_finite() && elapsed_s > 0.0 {
            self.accumulator_s = (self.accumulator_s + elapsed_s).min(MAX_CATCH_UP_S);
        }
        let dt = 1.0 / f64::from(self.rate_hz);
        let mut n = 0;
        while self.accumulator_s + 1e-12 >= dt {
            self.accumulator_s -= dt;
            let out = *self.step(command);
            on_tick(&out);
            n += 1;
        }
        n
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
