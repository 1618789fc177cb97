//! The simulated IMU of [`crate::Sim`]: the body's true attitude (upright, or tipped over past
//! the fall limit and set upright again) and the board's reading of it each control step, with
//! the IMU's own faults. A [`ImuEvent`] changes the readings (or the attitude) from `start` for
//! `duration`, simulated time, as a [`crate::FaultWindow`] changes the servo bus.

use crate::soak::Rng;
use quadwalk_link::{BusError, ImuError, ImuSample};
use std::fmt;

/// Standard gravity, m/s²: what the accelerometer reads of a robot at rest.
pub const GRAVITY_M_S2: f32 = 9.806_65;

/// A [`ImuEventKind::Tilt`] tips the body over within this time, microseconds, and rights it
/// within the same time before its window ends.
pub const TIP_US: u64 = 200_000;

/// The noise on every reading: accelerometer, m/s², and gyroscope, rad/s (each axis uniform in
/// ±this).
const QUIET: (f32, f32) = (0.05, 0.005);
/// The noise on a reading in a [`ImuEventKind::Noisy`] window.
const NOISY: (f32, f32) = (1.0, 0.2);

/// What goes wrong with the IMU, or with the body it sits on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ImuEventKind {
    /// The readings stop: the board hands the robot application none.
    Silent,
    /// Every read fails on the IMU's own bus with this error.
    Bus(BusError),
    /// The part answers with readings the driver refuses ([`ImuError::Implausible`]).
    Implausible,
    /// The readings come with much more noise than usual.
    Noisy,
    /// The part's data registers stop updating: the sample of the window's first step, again
    /// and again.
    Stuck,
    /// Not the IMU: the body tips over to this roll and pitch, radians (past the fall limit),
    /// lies there and is set upright again when the window ends; the readings follow.
    Tilt {
        /// The roll it tips to.
        roll_rad: f32,
        /// The pitch it tips to.
        pitch_rad: f32,
    },
}

impl ImuEventKind {
    /// Its name in a report.
    pub const fn name(&self) -> &'static str {
        match self {
            ImuEventKind::Silent => "silent",
            ImuEventKind::Bus(_) => "bus",
            ImuEventKind::Implausible => "implausible",
            ImuEventKind::Noisy => "noisy",
            ImuEventKind::Stuck => "stuck",
            ImuEventKind::Tilt { .. } => "tilt",
        }
    }

    /// Every kind's name, in the order [`crate::soak::SoakReport::imu_events`] counts them.
    pub const NAMES: [&'static str; 6] = ["silent", "bus", "implausible", "noisy", "stuck", "tilt"];

    /// Its index in [`ImuEventKind::NAMES`].
    pub fn index(&self) -> usize {
        Self::NAMES
            .iter()
            .position(|n| *n == self.name())
            .unwrap_or(0)
    }
}

/// An IMU event from `start_us` for `duration_us`, simulated time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuEvent {
    /// What happens.
    pub kind: ImuEventKind,
    /// When it starts, microseconds since power-on.
    pub start_us: u64,
    /// How long it lasts, microseconds.
    pub duration_us: u64,
}

impl ImuEvent {
    /// The times it covers, microseconds since power-on.
    pub fn span(&self) -> std::ops::Range<u64> {
        self.start_us..self.start_us.saturating_add(self.duration_us)
    }

    /// When it ends (the span's end).
    pub fn end_us(&self) -> u64 {
        self.span().end
    }

    /// True at `now_us` (in its span).
    pub fn is_active(&self, now_us: u64) -> bool {
        self.span().contains(&now_us)
    }
}

impl fmt::Display for ImuEvent {
    /// `imu-KIND@START+DURATION`, seconds (as a bus fault window is written), with the tilt's
    /// angles or the bus error.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "imu-{}@{:.6}+{:.6}",
            self.kind.name(),
            self.start_us as f64 / 1e6,
            self.duration_us as f64 / 1e6
        )?;
        match self.kind {
            ImuEventKind::Bus(e) => write!(f, " ({e})"),
            ImuEventKind::Tilt {
                roll_rad,
                pitch_rad,
            } => write!(
                f,
                " (roll {:+.1}°, pitch {:+.1}°)",
                roll_rad.to_degrees(),
                pitch_rad.to_degrees()
            ),
            _ => Ok(()),
        }
    }
}

/// The body's true attitude: roll and pitch, radians, and their rates, rad/s.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Attitude {
    /// Roll, radians (REP-103: left side up).
    pub roll_rad: f32,
    /// Pitch, radians (nose down).
    pub pitch_rad: f32,
    /// Roll rate, rad/s.
    pub roll_rate_rps: f32,
    /// Pitch rate, rad/s.
    pub pitch_rate_rps: f32,
}

impl Attitude {
    /// The tilt from upright, radians.
    pub fn tilt_rad(&self) -> f32 {
        (self.roll_rad.cos() * self.pitch_rad.cos())
            .clamp(-1.0, 1.0)
            .acos()
    }

    /// What an IMU at rest in this attitude reads, without noise: the specific force of gravity
    /// on the body's axes and the rates.
    pub fn sample(&self) -> ImuSample {
        let (sr, cr) = self.roll_rad.sin_cos();
        let (sp, cp) = self.pitch_rad.sin_cos();
        ImuSample {
            gyro_rad_s: [self.roll_rate_rps, self.pitch_rate_rps, 0.0],
            accel_m_s2: [
                -GRAVITY_M_S2 * sp,
                GRAVITY_M_S2 * sr * cp,
                GRAVITY_M_S2 * cr * cp,
            ],
        }
    }
}

/// The simulated IMU: its events, the body's true attitude, and the reading each step.
#[derive(Clone, Debug)]
pub struct SimImu {
    events: Vec<ImuEvent>,
    rng: Rng,
    /// The sample a [`ImuEventKind::Stuck`] window repeats, and that window's start.
    stuck: Option<(u64, ImuSample)>,
}

impl SimImu {
    /// An IMU on an upright body, no events; `seed` draws its noise.
    pub fn new(seed: u64) -> SimImu {
        SimImu {
            events: Vec::new(),
            rng: Rng::new(seed),
            stuck: None,
        }
    }

    /// Adds an event.
    pub fn push(&mut self, event: ImuEvent) {
        self.events.push(event);
    }

    /// The events still to come or under way.
    pub fn events(&self) -> &[ImuEvent] {
        &self.events
    }

    /// The event at `now_us` (the first listed, where they overlap).
    pub fn active(&self, now_us: u64) -> Option<&ImuEvent> {
        self.events.iter().find(|e| e.is_active(now_us))
    }

    /// Forgets the events that ended before `now_us`.
    pub fn retire(&mut self, now_us: u64) {
        self.events.retain(|e| e.end_us() > now_us);
    }

    /// The body's true attitude at `now_us`: upright, or in a tilt's window tipping over
    /// (within [`TIP_US`]), lying there, and righted again (the last [`TIP_US`]).
    pub fn attitude(&self, now_us: u64) -> Attitude {
        let tilt = self.events.iter().find_map(|e| match e.kind {
            ImuEventKind::Tilt {
                roll_rad,
                pitch_rad,
            } if e.is_active(now_us) => Some((e, roll_rad, pitch_rad)),
            _ => None,
        });
        let Some((event, roll, pitch)) = tilt else {
            return Attitude::default();
        };
        let ramp = TIP_US.min(event.duration_us / 2).max(1);
        let into = now_us - event.start_us;
        let left = event.end_us() - now_us;
        let rate_per_s = 1e6 / ramp as f32;
        // The fraction of the way over, and its rate.
        let (k, dk) = if into < ramp {
            (into as f32 / ramp as f32, rate_per_s)
        } else if left < ramp {
            (left as f32 / ramp as f32, -rate_per_s)
        } else {
            (1.0, 0.0)
        };
        Attitude {
            roll_rad: k * roll,
            pitch_rad: k * pitch,
            roll_rate_rps: dk * roll,
            pitch_rate_rps: dk * pitch,
        }
    }

    /// What the board hands the robot application before the step at `now_us`: nothing, the
    /// IMU's error, or its sample of the true attitude (noisy, or stuck).
    pub fn reading(&mut self, now_us: u64) -> Option<Result<ImuSample, ImuError>> {
        let active = self.active(now_us).map(|e| (e.kind, e.start_us));
        if !matches!(active, Some((ImuEventKind::Stuck, _))) {
            self.stuck = None;
        }
        match active {
            Some((ImuEventKind::Silent, _)) => None,
            Some((ImuEventKind::Bus(e), _)) => Some(Err(ImuError::Bus(e))),
            Some((ImuEventKind::Implausible, _)) => Some(Err(ImuError::Implausible)),
            Some((ImuEventKind::Stuck, start)) => match self.stuck {
                Some((since, sample)) if since == start => Some(Ok(sample)),
                _ => {
                    let sample = self.sample(now_us, QUIET);
                    self.stuck = Some((start, sample));
                    Some(Ok(sample))
                }
            },
            Some((ImuEventKind::Noisy, _)) => Some(Ok(self.sample(now_us, NOISY))),
            Some((ImuEventKind::Tilt { .. }, _)) | None => Some(Ok(self.sample(now_us, QUIET))),
        }
    }

    /// The true attitude's sample with `(accel, gyro)` noise.
    fn sample(&mut self, now_us: u64, (accel, gyro): (f32, f32)) -> ImuSample {
        let mut sample = self.attitude(now_us).sample();
        for a in &mut sample.accel_m_s2 {
            *a += accel * self.rng.signed_unit();
        }
        for g in &mut sample.gyro_rad_s {
            *g += gyro * self.rng.signed_unit();
        }
        sample
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tilt(start_us: u64, duration_us: u64) -> ImuEvent {
        ImuEvent {
            kind: ImuEventKind::Tilt {
                roll_rad: 0.6,
                pitch_rad: 0.0,
            },
            start_us,
            duration_us,
        }
    }

    #[test]
    fn a_tilt_tips_the_body_over_holds_it_and_rights_it_by_the_window_end() {
        let mut imu = SimImu::new(1);
        imu.push(tilt(1_000_000, 2_000_000));
        assert_eq!(imu.attitude(999_999), Attitude::default());
        let half = imu.attitude(1_100_000);
        assert!((half.roll_rad - 0.3).abs() < 1e-6, "{half:?}");
        assert!((half.roll_rate_rps - 3.0).abs() < 1e-4, "{half:?}");
        let over = imu.attitude(2_000_000);
        assert_eq!((over.roll_rad, over.roll_rate_rps), (0.6, 0.0));
        assert!((over.tilt_rad() - 0.6).abs() < 1e-6);
        assert!(imu.attitude(2_900_000).roll_rate_rps < 0.0);
        assert_eq!(imu.attitude(3_000_000), Attitude::default());
        // The accelerometer sees gravity on the body's axes: the left side up, +y.
        let a = over.sample().accel_m_s2;
        assert!(a[1] > 5.0 && a[2] > 7.0 && a[0] == 0.0, "{a:?}");
        imu.retire(3_000_000);
        assert!(imu.events().is_empty());
    }

    #[test]
    fn faults_stop_fail_refuse_or_freeze_the_readings() {
        let mut imu = SimImu::new(1);
        let at = |kind, start_us| ImuEvent {
            kind,
            start_us,
            duration_us: 100,
        };
        imu.push(at(ImuEventKind::Silent, 100));
        imu.push(at(ImuEventKind::Bus(BusError::Nack), 200));
        imu.push(at(ImuEventKind::Implausible, 300));
        imu.push(at(ImuEventKind::Stuck, 400));
        imu.push(at(ImuEventKind::Noisy, 500));
        let quiet = imu.reading(0).unwrap().unwrap();
        assert!((quiet.accel_m_s2[2] - GRAVITY_M_S2).abs() <= 0.05);
        assert_eq!(imu.reading(100), None);
        assert_eq!(imu.reading(200), Some(Err(ImuError::Bus(BusError::Nack))));
        assert_eq!(imu.reading(300), Some(Err(ImuError::Implausible)));
        let stuck = imu.reading(400).unwrap().unwrap();
        assert_eq!(imu.reading(450), Some(Ok(stuck)));
        let fresh = imu.reading(600).unwrap().unwrap();
        assert_ne!(fresh, stuck, "noise again once unstuck");
        let noisy: Vec<_> = (500..600)
            .map(|t| imu.reading(t).unwrap().unwrap())
            .collect();
        assert!(
            noisy
                .iter()
                .any(|s| (s.accel_m_s2[2] - GRAVITY_M_S2).abs() > 0.1),
            "{noisy:?}"
        );
    }
}
