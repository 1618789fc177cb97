//! Servo-bus fault injection: what the simulated bus does wrong, and when.
//!
//! A [`FaultWindow`] makes every transfer of the simulated PCA9685 misbehave from `start` for
//! `duration` (robot time); a [`FaultPlan`] holds any number of them. On the command line a
//! window is `KIND@START+DURATION`, times in seconds (`nack@5+1.5`: no acknowledge from 5 s to
//! 6.5 s after the start).

use quadwalk_link::BusError;
use std::fmt;
use std::str::FromStr;

/// A transfer bounded by the driver (the firmware's LPI2C pin-low timeout) takes at most this
/// long before it reports [`BusError::Timeout`], microseconds.
pub const TRANSFER_TIMEOUT_US: u64 = 1_000;
/// How long SDA must be low before the driver calls the bus stuck, microseconds.
pub const PIN_LOW_TIMEOUT_US: u64 = 500;
/// The bus recovery after a stuck bus: nine clocks at 100 kHz and a STOP, microseconds.
pub const RECOVERY_US: u64 = 100;

/// What the bus does wrong.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FaultKind {
    /// The board does not acknowledge its address (unplugged, unpowered): every transfer fails
    /// at once with [`BusError::Nack`].
    Nack,
    /// The board stretches the clock: every transfer fails after [`TRANSFER_TIMEOUT_US`] with
    /// [`BusError::Timeout`].
    Timeout,
    /// The board holds SDA low: every transfer fails after [`PIN_LOW_TIMEOUT_US`], the driver
    /// clocks the bus free ([`RECOVERY_US`]) and reports [`BusError::StuckBus`].
    Stuck,
    /// A transfer blocks until the window ends, then completes: a stall no driver bound
    /// catches (the hardware watchdog's case).
    Hang,
}

impl FaultKind {
    /// Every kind.
    pub const ALL: [FaultKind; 4] = [
        FaultKind::Nack,
        FaultKind::Timeout,
        FaultKind::Stuck,
        FaultKind::Hang,
    ];

    /// The kind's name on the command line.
    pub const fn name(self) -> &'static str {
        match self {
            FaultKind::Nack => "nack",
            FaultKind::Timeout => "timeout",
            FaultKind::Stuck => "stuck",
            FaultKind::Hang => "hang",
        }
    }

    /// The error a transfer reports under this fault (none for a hang: it completes late).
    pub const fn error(self) -> Option<BusError> {
        match self {
            FaultKind::Nack => Some(BusError::Nack),
            FaultKind::Timeout => Some(BusError::Timeout),
            FaultKind::Stuck => Some(BusError::StuckBus),
            FaultKind::Hang => None,
        }
    }

    /// How long one failing transfer of `bytes` bytes takes under this fault, microseconds
    /// (for a hang: until the window ends, `left_us`).
    pub fn cost_us(self, bytes: usize, left_us: u64) -> u64 {
        match self {
            // The address byte, then the NACK.
            FaultKind::Nack => transfer_us(1),
            FaultKind::Timeout => TRANSFER_TIMEOUT_US,
            FaultKind::Stuck => PIN_LOW_TIMEOUT_US + RECOVERY_US,
            FaultKind::Hang => left_us.max(transfer_us(bytes)),
        }
    }
}

/// One I2C write of `bytes` data bytes (register byte included) at 1 MHz: start, address,
/// nine clocks a byte, stop, microseconds.
pub fn transfer_us(bytes: usize) -> u64 {
    let bytes = u64::try_from(bytes).unwrap_or(u64::MAX);
    12 + 9 * bytes.saturating_add(1)
}

impl fmt::Display for FaultKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A fault from `start_us` for `duration_us`, robot time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FaultWindow {
    /// What goes wrong.
    pub kind: FaultKind,
    /// When it starts, microseconds since the robot started.
    pub start_us: u64,
    /// How long it lasts, microseconds.
    pub duration_us: u64,
}

impl FaultWindow {
    /// When it ends, microseconds since the robot started.
    pub fn end_us(&self) -> u64 {
        self.start_us.saturating_add(self.duration_us)
    }

    /// True at `now_us`.
    pub fn is_active(&self, now_us: u64) -> bool {
        (self.start_us..self.end_us()).contains(&now_us)
    }
}

/// Why a fault window did not parse.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum FaultWindowError {
    /// Not `KIND@START+DURATION`.
    #[error("'{0}' is not KIND@START+DURATION (e.g. nack@5+1.5)")]
    Form(String),
    /// An unknown kind.
    #[error("'{0}' is not a fault (nack, timeout, stuck or hang)")]
    Kind(String),
    /// A time that is not a non-negative number of seconds.
    #[error("'{0}' is not a time in seconds")]
    Time(String),
}

fn seconds(text: &str) -> Result<u64, FaultWindowError> {
    let error = || FaultWindowError::Time(text.to_owned());
    let s: f64 = text.parse().map_err(|_| error())?;
    if !(s.is_finite() && (0.0..=1.0e6).contains(&s)) {
        return Err(error());
    }
    // In range: at most 1e12 µs.
    Ok((s * 1e6).round() as u64)
}

impl FromStr for FaultWindow {
    type Err = FaultWindowError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let form = || FaultWindowError::Form(text.to_owned());
        let (kind, times) = text.split_once('@').ok_or_else(form)?;
        let (start, duration) = times.split_once('+').ok_or_else(form)?;
        let kind = FaultKind::ALL
            .into_iter()
            .find(|k| k.name() == kind)
            .ok_or_else(|| FaultWindowError::Kind(kind.to_owned()))?;
        Ok(FaultWindow {
            kind,
            start_us: seconds(start)?,
            duration_us: seconds(duration)?,
        })
    }
}

/// The faults of one run.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct FaultPlan {
    windows: Vec<FaultWindow>,
}

impl FaultPlan {
    /// No faults.
    pub fn none() -> FaultPlan {
        FaultPlan::default()
    }

    /// These faults.
    pub fn new(windows: Vec<FaultWindow>) -> FaultPlan {
        FaultPlan { windows }
    }

    /// The windows.
    pub fn windows(&self) -> &[FaultWindow] {
        &self.windows
    }

    /// Adds a window.
    pub fn push(&mut self, window: FaultWindow) {
        self.windows.push(window);
    }

    /// The fault at `now_us` (the first window listed, where they overlap).
    pub fn active(&self, now_us: u64) -> Option<&FaultWindow> {
        self.windows.iter().find(|w| w.is_active(now_us))
    }

    /// Forgets the windows that ended before `now_us` (a long run's plan stays short).
    pub fn retire(&mut self, now_us: u64) {
        self.windows.retain(|w| w.end_us() > now_us);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_parse_as_kind_at_start_plus_duration_in_seconds() {
        let w: FaultWindow = "nack@5+1.5".parse().unwrap();
        assert_eq!(
            w,
            FaultWindow {
                kind: FaultKind::Nack,
                start_us: 5_000_000,
                duration_us: 1_500_000
            }
        );
        assert!(w.is_active(5_000_000) && w.is_active(6_499_999) && !w.is_active(6_500_000));
        for (text, error) in [
            ("nack", FaultWindowError::Form("nack".into())),
            ("nack@5", FaultWindowError::Form("nack@5".into())),
            ("drop@1+1", FaultWindowError::Kind("drop".into())),
            ("hang@x+1", FaultWindowError::Time("x".into())),
            ("hang@1+-2", FaultWindowError::Time("-2".into())),
            ("hang@1+inf", FaultWindowError::Time("inf".into())),
        ] {
            assert_eq!(text.parse::<FaultWindow>(), Err(error), "{text}");
        }
    }

    #[test]
    fn a_plan_answers_the_first_active_window_and_forgets_ended_ones() {
        let mut plan = FaultPlan::new(vec![
            "timeout@1+1".parse().unwrap(),
            "hang@1.5+1".parse().unwrap(),
        ]);
        assert_eq!(plan.active(500_000), None);
        assert_eq!(plan.active(1_600_000).unwrap().kind, FaultKind::Timeout);
        assert_eq!(plan.active(2_100_000).unwrap().kind, FaultKind::Hang);
        plan.retire(2_000_000);
        assert_eq!(plan.windows().len(), 1);
    }
}
