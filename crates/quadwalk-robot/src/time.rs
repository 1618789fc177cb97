//! Time as the caller hands it over: the robot never reads a clock.

/// A point in time, in microseconds since an arbitrary epoch (the firmware's is boot).
///
/// The robot only ever compares instants; it never reads a clock. The firmware passes its
/// hardware timer's count, tests pass whatever they like.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Instant {
    micros: u64,
}

impl Instant {
    /// The epoch.
    pub const ZERO: Instant = Instant { micros: 0 };

    /// An instant `micros` microseconds after the epoch.
    pub const fn from_micros(micros: u64) -> Instant {
        Instant { micros }
    }

    /// An instant `millis` milliseconds after the epoch (saturating).
    pub const fn from_millis(millis: u64) -> Instant {
        Instant {
            micros: millis.saturating_mul(1_000),
        }
    }

    /// Microseconds since the epoch.
    pub const fn micros(self) -> u64 {
        self.micros
    }

    /// Microseconds from `earlier` to `self`; zero when `earlier` is later (time never runs
    /// backwards for the robot).
    pub const fn micros_since(self, earlier: Instant) -> u64 {
        self.micros.saturating_sub(earlier.micros)
    }

    /// This instant plus `micros` microseconds (saturating).
    pub const fn plus_micros(self, micros: u64) -> Instant {
        Instant {
            micros: self.micros.saturating_add(micros),
        }
    }

    /// This instant plus `millis` milliseconds (saturating).
    pub const fn plus_millis(self, millis: u64) -> Instant {
        self.plus_micros(millis.saturating_mul(1_000))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn differences_saturate_instead_of_wrapping() {
        let a = Instant::from_millis(10);
        let b = a.plus_micros(250);
        assert_eq!(b.micros(), 10_250);
        assert_eq!(b.micros_since(a), 250);
        assert_eq!(a.micros_since(b), 0);
        assert_eq!(
            Instant::from_micros(u64::MAX).plus_millis(1).micros(),
            u64::MAX
        );
        assert_eq!(Instant::from_millis(u64::MAX).micros(), u64::MAX);
    }
}
