//! Servo calibration (joint angle → servo degrees → PCA9685 ticks) and timed servo moves.
//!
//! This is the seed's `MyAsyncServo` (seed §1.1, §2.15), with every calibration field used:
//!
//! 1. servo degrees = `zero_deg` + direction · joint angle in degrees;
//! 2. clamped to `[min_deg, max_deg]` — the clamp is reported, never silent;
//! 3. plus `offset_deg` (the correction), clamped to `[0, range_deg]`;
//! 4. ticks = `pulse_max − (pulse_max − pulse_min)·deg/range`, or
//!    `pulse_min + (pulse_max − pulse_min)·deg/range` when `reverse` is set.
//!
//! Servo degrees exist only here; everything above this module speaks radians.

/// The type of hobby servo on a joint (the seed's `SERVO_20KG`, `SERVO_35KG`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ServoKind {
    /// 20 kg·cm, 270° servo (coax and femur on the seed robot).
    Servo20Kg,
    /// 35 kg·cm, 270° servo (tibia on the seed robot).
    Servo35Kg,
}

impl ServoKind {
    /// The class's datasheet no-load time for 60°, seconds: 0.16 s (DS3218, 6.8 V) and
    /// 0.13 s (DS3235 class, 6.8 V). The robot files' `[servo_model.*]` may say otherwise.
    pub const fn no_load_s_per_60deg(self) -> f32 {
        match self {
            ServoKind::Servo20Kg => 0.16,
            ServoKind::Servo35Kg => 0.13,
        }
    }
}

/// How the joint angle's positive sense maps onto the servo's degree scale.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Direction {
    /// Servo degrees grow with the joint angle.
    Positive,
    /// Servo degrees shrink as the joint angle grows.
    Negative,
}

impl Direction {
    /// +1.0 or −1.0.
    pub const fn sign(self) -> f32 {
        match self {
            Direction::Positive => 1.0,
            Direction::Negative => -1.0,
        }
    }
}

/// The PCA9685 PWM board's timing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pca9685 {
    /// PWM frequency, Hz (seed: 60).
    pub frequency_hz: f32,
    /// The board's oscillator, Hz (nominally 25 MHz).
    pub oscillator_hz: f32,
}

impl Pca9685 {
    /// The PRE_SCALE register value for the configured frequency (datasheet §7.3.5), clamped to
    /// the chip's range 3..=255.
    pub fn prescale(&self) -> u8 {
        let value = libm::roundf(self.oscillator_hz / (4096.0 * self.frequency_hz)) - 1.0;
        value.clamp(3.0, 255.0) as u8
    }

    /// The frequency the chip really runs at with [`Pca9685::prescale`].
    pub fn actual_frequency_hz(&self) -> f32 {
        self.oscillator_hz / (4096.0 * (f32::from(self.prescale()) + 1.0))
    }

    /// The pulse width of `ticks` (of 4096 per period), microseconds.
    pub fn ticks_to_us(&self, ticks: u16) -> f32 {
        f32::from(ticks) * 1.0e6 / (4096.0 * self.actual_frequency_hz())
    }
}

/// Calibration of one servo (the seed's `Attach(type, home, offset, zero)` + `SetLimits`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ServoCalibration {
    /// PCA9685 output channel, 0..16.
    pub channel: u8,
    /// Servo type.
    pub kind: ServoKind,
    /// Servo degrees of the home position (used only at boot and by the home action).
    pub home_deg: f32,
    /// Correction added after the limits.
    pub offset_deg: f32,
    /// Servo degrees at joint angle 0 (the zero pose).
    pub zero_deg: f32,
    /// Lowest allowed servo degrees.
    pub min_deg: f32,
    /// Highest allowed servo degrees.
    pub max_deg: f32,
    /// Flip the pulse scale (the seed reverses the right legs).
    pub reverse: bool,
    /// Joint angle sense → servo degree sense.
    pub direction: Direction,
    /// The servo's full travel, degrees (270 for the seed's servos).
    pub range_deg: f32,
    /// Ticks (of 4096) at 0 servo degrees when not reversed… at `range_deg` when reversed.
    pub pulse_min: u16,
    /// Ticks at `range_deg`… at 0 when reversed.
    pub pulse_max: u16,
}

/// Whether a joint command was clamped to the servo's limits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Clamp {
    /// Within limits.
    #[default]
    None,
    /// Clamped to `min_deg`.
    Low,
    /// Clamped to `max_deg`.
    High,
}

impl Clamp {
    /// True when the command was clamped.
    pub fn is_clamped(self) -> bool {
        self != Clamp::None
    }
}

/// What one servo is told: the result of [`ServoCalibration::command`].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct JointCommand {
    /// PCA9685 output channel.
    pub channel: u8,
    /// The joint angle actually commanded (after the limits), radians.
    pub angle_rad: f32,
    /// Servo degrees sent (after limits and offset).
    pub servo_deg: f32,
    /// PCA9685 ticks of the pulse.
    pub pulse_ticks: u16,
    /// The clamp applied, if any.
    pub clamp: Clamp,
}

/// What is wrong with a [`ServoCalibration`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CalibrationError {
    /// A value is NaN or infinite.
    NotFinite,
    /// `range_deg` is not positive.
    BadRange,
    /// `min_deg > max_deg`, or a limit lies outside `[0, range_deg]`.
    InvertedLimits,
    /// `zero_deg` lies outside the limits.
    ZeroOutsideLimits,
    /// `home_deg` lies outside `[0, range_deg]`.
    HomeOutsideRange,
    /// `pulse_min ≥ pulse_max` or `pulse_max > 4095`.
    BadPulseRange,
    /// The channel is not 0..16.
    BadChannel,
}

impl core::fmt::Display for CalibrationError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            CalibrationError::NotFinite => "a value is not finite",
            CalibrationError::BadRange => "range must be positive",
            CalibrationError::InvertedLimits => "limits are inverted or outside the range",
            CalibrationError::ZeroOutsideLimits => "zero lies outside the limits",
            CalibrationError::HomeOutsideRange => "home lies outside the servo's range",
            CalibrationError::BadPulseRange => "pulse range must satisfy min < max <= 4095",
            CalibrationError::BadChannel => "channel must be 0..=15",
        })
    }
}

impl ServoCalibration {
    /// Checks the calibration for consistency.
    pub fn validate(&self) -> Result<(), CalibrationError> {
        let values = [
            self.home_deg,
            self.offset_deg,
            self.zero_deg,
            self.min_deg,
            self.max_deg,
            self.range_deg,
        ];
        if !values.iter().all(|v| v.is_finite()) {
            return Err(CalibrationError::NotFinite);
        }
        if self.range_deg <= 0.0 {
            return Err(CalibrationError::BadRange);
        }
        if self.min_deg > self.max_deg || self.min_deg < 0.0 || self.max_deg > self.range_deg {
            return Err(CalibrationError::InvertedLimits);
        }
        if !(self.min_deg..=self.max_deg).contains(&self.zero_deg) {
            return Err(CalibrationError::ZeroOutsideLimits);
        }
        if !(0.0..=self.range_deg).contains(&self.home_deg) {
            return Err(CalibrationError::HomeOutsideRange);
        }
        if self.pulse_min >= self.pulse_max || self.pulse_max > 4095 {
            return Err(CalibrationError::BadPulseRange);
        }
        if self.channel > 15 {
            return Err(CalibrationError::BadChannel);
        }
        Ok(())
    }

    /// Servo degrees (before limits and offset) for a joint angle.
    pub fn degrees_from_angle(&self, angle_rad: f32) -> f32 {
        self.zero_deg + self.direction.sign() * angle_rad.to_degrees()
    }

    /// The joint angle for servo degrees (before offset): the inverse of
    /// [`ServoCalibration::degrees_from_angle`].
    pub fn angle_from_degrees(&self, servo_deg: f32) -> f32 {
        (self.direction.sign() * (servo_deg - self.zero_deg)).to_radians()
    }

    /// The full command for a joint angle: limits, offset and pulse.
    #[inline]
    pub fn command(&self, angle_rad: f32) -> JointCommand {
        let (limited, clamp) = self.limit(self.degrees_from_angle(angle_rad));
        // Within the limits the commanded angle is the asked one, exactly.
        let angle = if clamp == Clamp::None && angle_rad.is_finite() {
            angle_rad
        } else {
            self.angle_from_degrees(limited)
        };
        self.output(limited, clamp, angle)
    }

    /// The full command for servo degrees (before limits and offset), as timed moves use.
    pub fn command_degrees(&self, servo_deg: f32) -> JointCommand {
        let (limited, clamp) = self.limit(servo_deg);
        self.output(limited, clamp, self.angle_from_degrees(limited))
    }

    /// Servo degrees clamped to the limits, and the clamp applied.
    fn limit(&self, servo_deg: f32) -> (f32, Clamp) {
        // NaN never reaches here from the body; treat it as the zero pose all the same.
        let requested = if servo_deg.is_finite() {
            servo_deg
        } else {
            self.zero_deg
        };
        if requested < self.min_deg {
            (self.min_deg, Clamp::Low)
        } else if requested > self.max_deg {
            (self.max_deg, Clamp::High)
        } else {
            (requested, Clamp::None)
        }
    }

    /// The command for limited servo degrees: offset, range and pulse.
    fn output(&self, limited: f32, clamp: Clamp, angle_rad: f32) -> JointCommand {
        let sent = crate::fpu::clamp(limited + self.offset_deg, 0.0, self.range_deg);
        JointCommand {
            channel: self.channel,
            angle_rad,
            servo_deg: sent,
            pulse_ticks: self.ticks(sent),
            clamp,
        }
    }

    /// PCA9685 ticks for servo degrees in `[0, range_deg]`.
    pub fn ticks(&self, servo_deg: f32) -> u16 {
        let (lo, hi) = (f32::from(self.pulse_min), f32::from(self.pulse_max));
        let fraction = (servo_deg / self.range_deg).clamp(0.0, 1.0);
        let ticks = if self.reverse {
            lo + (hi - lo) * fraction
        } else {
            hi - (hi - lo) * fraction
        };
        // Round half up; ticks are never negative, and the clamp makes the cast exact.
        (ticks.clamp(0.0, 4095.0) + 0.5) as u16
    }

    /// Servo degrees of the middle of the travel (the seed's `go_center`).
    pub fn center_deg(&self) -> f32 {
        0.5 * self.range_deg
    }
}

/// Largest ramp fraction of a timed move (the seed clips its ramp input to 0.4).
pub const MAX_RAMP: f32 = 0.4;

/// Progress 0..=1 of a timed move with a trapezoidal velocity profile at normalised time `tau`.
///
/// `ramp` (clipped to `[0, MAX_RAMP]`) is the fraction of the move spent accelerating, and again
/// decelerating; between them the speed is constant. The result is continuous, monotone, 0 at
/// `tau ≤ 0` and exactly 1 at `tau ≥ 1`.
pub fn trapezoid(tau: f32, ramp: f32) -> f32 {
    let r = if ramp.is_finite() {
        ramp.clamp(0.0, MAX_RAMP)
    } else {
        0.0
    };
    let t = if tau.is_finite() {
        tau.clamp(0.0, 1.0)
    } else {
        1.0
    };
    if r <= 0.0 {
        return t;
    }
    let v = 1.0 / (1.0 - r); // peak speed, so the area under the trapezoid is 1
    if t < r {
        v * t * t / (2.0 * r)
    } else if t <= 1.0 - r {
        v * (t - 0.5 * r)
    } else {
        let u = 1.0 - t;
        1.0 - v * u * u / (2.0 * r)
    }
}

/// A timed move of all twelve servos from one pose to another, in servo degrees (the seed's
/// asynchronous servo), advanced every control tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimedMove {
    /// Servo degrees (before offset) at the start, `[leg][joint]`.
    pub from_deg: [[f32; 3]; 4],
    /// Servo degrees (before offset) at the end.
    pub to_deg: [[f32; 3]; 4],
    /// Length of the move, seconds.
    pub duration_s: f32,
    /// Ramp fraction of the trapezoid.
    pub ramp: f32,
    /// Time since the start, seconds.
    pub elapsed_s: f32,
}

impl TimedMove {
    /// A move whose duration lets the servo that travels farthest do so at `speed_dps`.
    pub fn new(from_deg: [[f32; 3]; 4], to_deg: [[f32; 3]; 4], speed_dps: f32, ramp: f32) -> Self {
        let mut largest = 0.0f32;
        for (a, b) in from_deg.iter().flatten().zip(to_deg.iter().flatten()) {
            largest = largest.max((b - a).abs());
        }
        // The trapezoid's peak speed is 1/(1 − ramp) times the mean speed.
        let r = ramp.clamp(0.0, MAX_RAMP);
        let duration_s = (largest / speed_dps.max(1e-3) / (1.0 - r)).max(0.05);
        TimedMove {
            from_deg,
            to_deg,
            duration_s,
            ramp,
            elapsed_s: 0.0,
        }
    }

    /// Advances the move by `dt` seconds.
    pub fn advance(&mut self, dt: f32) {
        self.elapsed_s = (self.elapsed_s + dt).min(self.duration_s);
    }

    /// True once the move has arrived.
    pub fn is_done(&self) -> bool {
        self.elapsed_s >= self.duration_s
    }

    /// The servo degrees of every servo now.
    pub fn now_deg(&self) -> [[f32; 3]; 4] {
        let s = trapezoid(self.elapsed_s / self.duration_s, self.ramp);
        let mut out = self.to_deg;
        for (o, (a, b)) in out.iter_mut().flatten().zip(
            self.from_deg
                .iter()
                .flatten()
                .zip(self.to_deg.iter().flatten()),
        ) {
            *o = a + (b - a) * s;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::RobotConfig;
    use crate::leg::{Joint, LegId};

    fn tibia(leg: LegId) -> ServoCalibration {
        *RobotConfig::SEED.servo(leg, Joint::Tibia)
    }

    #[test]
    fn zero_angle_is_zero_degrees_and_pulses_follow_the_seed_formula() {
        let s = tibia(LegId::LeftFront);
        let out = s.command(0.0);
        assert_eq!(out.servo_deg, 90.0);
        assert_eq!(out.clamp, Clamp::None);
        // 590 − 450·90/270 = 440.
        assert_eq!(out.pulse_ticks, 440);
        // Reversed on the right: 140 + 450·90/270 = 290.
        assert_eq!(tibia(LegId::RightFront).command(0.0).pulse_ticks, 290);
    }

    #[test]
    fn clamps_are_reported_and_the_commanded_angle_follows_the_clamp() {
        let s = tibia(LegId::LeftFront);
        // Tibia direction is negative: a positive angle lowers the degrees, below min 80.
        let out = s.command(0.5);
        assert_eq!(out.clamp, Clamp::Low);
        assert_eq!(out.servo_deg, 80.0);
        assert!((out.angle_rad - 10f32.to_radians()).abs() < 1e-6);
        let high = s.command(-4.0);
        assert_eq!(high.clamp, Clamp::High);
        assert_eq!(high.servo_deg, 270.0);
    }

    #[test]
    fn offset_is_applied_after_the_limits() {
        let mut s = tibia(LegId::LeftFront);
        s.offset_deg = 5.0;
        let out = s.command(0.0);
        assert_eq!(out.servo_deg, 95.0);
        assert_eq!(out.angle_rad, 0.0);
        s.offset_deg = 10.0;
        assert_eq!(s.command(-4.0).servo_deg, 270.0);
    }

    #[test]
    fn angle_and_degrees_are_inverse() {
        for leg in LegId::ALL {
            for joint in Joint::ALL {
                let s = RobotConfig::SEED.servo(leg, joint);
                for a in [-0.7f32, -0.1, 0.0, 0.3, 1.1] {
                    let back = s.angle_from_degrees(s.degrees_from_angle(a));
                    assert!((back - a).abs() < 1e-5);
                }
            }
        }
    }

    #[test]
    fn prescale_matches_the_datasheet() {
        let p = RobotConfig::SEED.pca9685;
        // round(25e6 / (4096·60)) − 1 = 101.
        assert_eq!(p.prescale(), 101);
        assert!((p.actual_frequency_hz() - 59.84).abs() < 0.01);
    }

    #[test]
    fn trapezoid_is_continuous_monotone_and_arrives() {
        for ramp in [0.0, 0.16, 0.4, 0.9] {
            let mut prev = 0.0;
            for i in 0..=1000 {
                let s = trapezoid(i as f32 / 1000.0, ramp);
                assert!(s >= prev - 1e-6, "not monotone at {i} ramp {ramp}");
                assert!(s - prev < 0.004, "jump at {i} ramp {ramp}");
                prev = s;
            }
            assert_eq!(trapezoid(1.0, ramp), 1.0);
            assert_eq!(trapezoid(0.0, ramp), 0.0);
        }
    }

    #[test]
    fn timed_move_arrives_on_time() {
        let from = [[100.0; 3]; 4];
        let mut to = from;
        to[2][1] = 160.0;
        let mut m = TimedMove::new(from, to, 120.0, 0.2);
        assert!((m.duration_s - 0.5 / 0.8).abs() < 1e-6);
        let mut t = 0.0;
        while !m.is_done() {
            m.advance(0.01);
            t += 0.01;
            assert!(t < 1.0);
        }
        assert_eq!(m.now_deg(), to);
    }
}
