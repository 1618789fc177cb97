//! The simulated servo bus: a PCA9685 that remembers what it was told, and fails as a
//! [`FaultPlan`] says.

use crate::faults::{FaultPlan, transfer_us};
use quadwalk_core::{JointCommand, RobotConfig};
use quadwalk_link::BusError;
use quadwalk_robot::{ClassifyError, ServoBus};

/// Channels on a PCA9685.
pub const CHANNELS: usize = 16;

/// What the simulated board holds: what a PCA9685 would be putting out.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BusState {
    /// The PRE_SCALE value of the last attach; `None` before the first.
    pub prescale: Option<u8>,
    /// The outputs are on: OE low (on the real board) and the board awake.
    pub outputs_enabled: bool,
    /// The board's registers say "off": all channels full off and MODE1 asleep (a safe state
    /// that reached the board, not only its OE pin).
    pub asleep: bool,
    /// The last pulse written to each channel, PCA9685 ticks (0 for a channel never written).
    pub pulses: [u16; CHANNELS],
    /// Bursts written since power-up.
    pub writes: u64,
    /// Pulses written outside their servo's calibrated limits (see [`SimBus::with_limits`]).
    pub out_of_limit: u64,
    /// Transfers that failed because of an injected fault.
    pub failed_transfers: u64,
    /// Transfers held up by an injected hang.
    pub hung_transfers: u64,
}

impl BusState {
    /// The pulse on `channel`, if the board has that channel.
    pub fn pulse(&self, channel: u8) -> Option<u16> {
        self.pulses.get(usize::from(channel)).copied()
    }
}

/// The simulated bus's error: the injected fault's [`BusError`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SimError(pub BusError);

impl ClassifyError for SimError {
    fn bus_error(&self) -> BusError {
        self.0
    }
}

/// A [`ServoBus`] with no hardware behind it: it records the pulses and the output enable,
/// fails as its [`FaultPlan`] says at the time it was told ([`SimBus::set_now`]), and adds up
/// how long its transfers took ([`SimBus::take_spent_us`]).
#[derive(Clone, Debug, Default)]
pub struct SimBus {
    state: BusState,
    plan: FaultPlan,
    now_us: u64,
    spent_us: u64,
    /// Allowed pulses by channel, inclusive.
    limits: Option<[(u16, u16); CHANNELS]>,
}

impl SimBus {
    /// A board never attached, outputs off, no faults.
    pub fn new() -> SimBus {
        SimBus::default()
    }

    /// A bus that also counts every pulse outside its servo's calibrated limits in `config`
    /// (the core clamps commands to them; calibration moves, which bypass them, count too).
    pub fn with_limits(config: &RobotConfig) -> SimBus {
        let mut limits = [(0, u16::MAX); CHANNELS];
        for servo in config.servos.iter().flatten() {
            if let Some(slot) = limits.get_mut(usize::from(servo.channel)) {
                let (a, b) = (servo.ticks(servo.min_deg), servo.ticks(servo.max_deg));
                *slot = (a.min(b), a.max(b));
            }
        }
        SimBus {
            limits: Some(limits),
            ..SimBus::default()
        }
    }

    /// What the board holds now.
    pub fn state(&self) -> &BusState {
        &self.state
    }

    /// The faults to inject.
    pub fn plan_mut(&mut self) -> &mut FaultPlan {
        &mut self.plan
    }

    /// The faults to inject.
    pub fn plan(&self) -> &FaultPlan {
        &self.plan
    }

    /// The robot's time now, microseconds: the faults active then apply to the next calls.
    pub fn set_now(&mut self, now_us: u64) {
        self.now_us = now_us;
    }

    /// How long the transfers since the last call took, microseconds (and start counting
    /// again).
    pub fn take_spent_us(&mut self) -> u64 {
        std::mem::take(&mut self.spent_us)
    }

    /// The processor reset (its hardware watchdog): the board keeps its registers, and the
    /// firmware's first act drives OE high, so the outputs are off.
    pub fn processor_reset(&mut self) {
        self.state.outputs_enabled = false;
    }

    /// One I2C transfer of `bytes` bytes at the current time: Ok when it reached the board.
    fn transfer(&mut self, bytes: usize) -> Result<(), SimError> {
        let now = self.now_us.saturating_add(self.spent_us);
        let active = self.plan.active(now).map(|w| (w.kind, w.end_us()));
        match active {
            None => {
                self.spent_us = self.spent_us.saturating_add(transfer_us(bytes));
                Ok(())
            }
            Some((kind, end_us)) => {
                let cost = kind.cost_us(bytes, end_us.saturating_sub(now));
                self.spent_us = self.spent_us.saturating_add(cost);
                match kind.error() {
                    Some(error) => {
                        self.state.failed_transfers += 1;
                        Err(SimError(error))
                    }
                    // A hang completes once it is over.
                    None => {
                        self.state.hung_transfers += 1;
                        Ok(())
                    }
                }
            }
        }
    }

    fn record(&mut self, joints: &[[JointCommand; 3]; 4]) {
        for joint in joints.iter().flatten() {
            let channel = usize::from(joint.channel);
            if let Some(slot) = self.state.pulses.get_mut(channel) {
                *slot = joint.pulse_ticks;
            }
            let allowed = self
                .limits
                .and_then(|l| l.get(channel).copied())
                .is_none_or(|(lo, hi)| (lo..=hi).contains(&joint.pulse_ticks));
            if !allowed {
                self.state.out_of_limit += 1;
            }
        }
        self.state.writes += 1;
    }
}

impl ServoBus for SimBus {
    type Error = SimError;

    fn attach(&mut self, prescale: u8) -> Result<(), Self::Error> {
        // OE high first (a GPIO: it cannot fail), then MODE1 sleep, PRE_SCALE, wake, MODE2.
        self.state.outputs_enabled = false;
        self.transfer(2)?;
        self.state.asleep = true;
        for _ in 0..3 {
            self.transfer(2)?;
        }
        self.state.prescale = Some(prescale);
        self.state.asleep = false;
        Ok(())
    }

    fn write_pulses(&mut self, joints: &[[JointCommand; 3]; 4]) -> Result<(), Self::Error> {
        // The register byte and four bytes a channel, channels 0..=11.
        self.transfer(1 + 4 * 12)?;
        self.record(joints);
        Ok(())
    }

    fn enable_outputs(&mut self) -> Result<(), Self::Error> {
        self.transfer(2)?;
        self.state.asleep = false;
        self.state.outputs_enabled = true;
        Ok(())
    }

    fn disable_outputs(&mut self) -> Result<(), Self::Error> {
        // Every means, the first failure reported: OE high, all full off, sleep.
        self.state.outputs_enabled = false;
        let off = self.transfer(2);
        let sleep = self.transfer(2);
        if off.is_ok() && sleep.is_ok() {
            self.state.asleep = true;
        }
        off.and(sleep)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::faults::{FaultKind, FaultWindow, TRANSFER_TIMEOUT_US};

    #[test]
    fn the_bus_records_pulses_by_channel_and_the_output_enable() {
        let mut bus = SimBus::new();
        assert_eq!(bus.state().prescale, None);
        bus.attach(101).unwrap();
        let mut joints = [[JointCommand::default(); 3]; 4];
        for (i, j) in joints.iter_mut().flatten().enumerate() {
            j.channel = (11 - i) as u8;
            j.pulse_ticks = 300 + i as u16;
        }
        bus.write_pulses(&joints).unwrap();
        assert!(!bus.state().outputs_enabled);
        bus.enable_outputs().unwrap();
        let state = *bus.state();
        assert_eq!(state.prescale, Some(101));
        assert!(state.outputs_enabled);
        assert_eq!(state.pulse(11), Some(300));
        assert_eq!(state.pulse(0), Some(311));
        assert_eq!(state.pulse(12), Some(0));
        assert_eq!(state.pulse(16), None);
        assert_eq!(state.writes, 1);
        bus.disable_outputs().unwrap();
        assert!(!bus.state().outputs_enabled);
        assert!(bus.state().asleep);
    }

    #[test]
    fn injected_faults_fail_transfers_at_their_cost_and_keep_the_board_as_it_was() {
        let mut bus = SimBus::new();
        bus.attach(101).unwrap();
        bus.enable_outputs().unwrap();
        bus.take_spent_us();
        bus.plan_mut().push(FaultWindow {
            kind: FaultKind::Timeout,
            start_us: 1_000,
            duration_us: 5_000,
        });
        let joints = [[JointCommand::default(); 3]; 4];
        bus.set_now(1_000);
        assert_eq!(bus.write_pulses(&joints), Err(SimError(BusError::Timeout)));
        assert_eq!(bus.take_spent_us(), TRANSFER_TIMEOUT_US);
        assert_eq!(bus.state().writes, 0);
        // The OE pin goes high although the board does not answer.
        assert_eq!(bus.disable_outputs(), Err(SimError(BusError::Timeout)));
        assert!(!bus.state().outputs_enabled && !bus.state().asleep);
        assert_eq!(bus.state().failed_transfers, 3);
        // After the window: everything goes through again.
        assert_eq!(bus.take_spent_us(), 2 * TRANSFER_TIMEOUT_US);
        bus.set_now(6_000);
        bus.write_pulses(&joints).unwrap();
        assert_eq!(bus.take_spent_us(), transfer_us(49));
    }

    #[test]
    fn a_hang_completes_when_its_window_ends() {
        let mut bus = SimBus::new();
        bus.plan_mut().push("hang@0.01+0.2".parse().unwrap());
        bus.set_now(10_000);
        bus.attach(101).unwrap();
        assert!(bus.take_spent_us() >= 200_000);
    }

    #[test]
    fn pulses_outside_the_calibrated_limits_are_counted() {
        let config = quadwalk_model::Robot::default_robot().config;
        let mut bus = SimBus::with_limits(&config);
        let servo = config.servos[0][0];
        let mut joints = [[JointCommand::default(); 3]; 4];
        for (j, s) in joints
            .iter_mut()
            .flatten()
            .zip(config.servos.iter().flatten())
        {
            j.channel = s.channel;
            j.pulse_ticks = s.ticks(s.home_deg);
        }
        bus.write_pulses(&joints).unwrap();
        assert_eq!(bus.state().out_of_limit, 0);
        joints[0][0].pulse_ticks = servo.ticks(servo.max_deg).max(servo.ticks(servo.min_deg)) + 2;
        bus.write_pulses(&joints).unwrap();
        assert_eq!(bus.state().out_of_limit, 1);
    }
}
