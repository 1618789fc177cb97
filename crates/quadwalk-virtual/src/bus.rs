//! The simulated servo bus: a PCA9685 that only remembers what it was told.

use quadwalk_core::JointCommand;
use quadwalk_robot::ServoBus;

/// Channels on a PCA9685.
pub const CHANNELS: usize = 16;

/// What the simulated board holds: what a PCA9685 would be putting out.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BusState {
    /// The PRE_SCALE value of the last attach; `None` before the first.
    pub prescale: Option<u8>,
    /// The outputs are on (OE low on the real board).
    pub outputs_enabled: bool,
    /// The last pulse written to each channel, PCA9685 ticks (0 for a channel never written).
    pub pulses: [u16; CHANNELS],
    /// Bursts written since power-up.
    pub writes: u64,
}

impl BusState {
    /// The pulse on `channel`, if the board has that channel.
    pub fn pulse(&self, channel: u8) -> Option<u16> {
        self.pulses.get(usize::from(channel)).copied()
    }
}

/// A [`ServoBus`] with no hardware behind it: it records the pulses and the output enable and
/// never fails.
#[derive(Clone, Debug, Default)]
pub struct SimBus {
    state: BusState,
}

impl SimBus {
    /// A board never attached, outputs off.
    pub fn new() -> SimBus {
        SimBus::default()
    }

    /// What the board holds now.
    pub fn state(&self) -> &BusState {
        &self.state
    }
}

impl ServoBus for SimBus {
    type Error = core::convert::Infallible;

    fn attach(&mut self, prescale: u8) -> Result<(), Self::Error> {
        self.state.prescale = Some(prescale);
        self.state.outputs_enabled = false;
        Ok(())
    }

    fn write_pulses(&mut self, joints: &[[JointCommand; 3]; 4]) -> Result<(), Self::Error> {
        for joint in joints.iter().flatten() {
            if let Some(slot) = self.state.pulses.get_mut(usize::from(joint.channel)) {
                *slot = joint.pulse_ticks;
            }
        }
        self.state.writes += 1;
        Ok(())
    }

    fn enable_outputs(&mut self) -> Result<(), Self::Error> {
        self.state.outputs_enabled = true;
        Ok(())
    }

    fn disable_outputs(&mut self) -> Result<(), Self::Error> {
        self.state.outputs_enabled = false;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
    }
}
