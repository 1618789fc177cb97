//! The verdict of a run: did the robot fall, how far and which way did it go against what the
//! core believes (its odometry), how much did it tilt and slip.

use crate::physics::MeasuredState;
use core::fmt;

/// When the robot counts as fallen (after Stanford Pupper's simulator: the body tipped beyond
/// a roll or pitch, or sunk below a height).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FallRule {
    /// |roll| or |pitch| beyond this is a fall, rad (default 0.4, about 23°).
    pub max_tilt_rad: f32,
    /// `base_link` lower than this fraction of its starting height above the ground below it
    /// is a fall (default 0.5).
    pub min_height_fraction: f32,
}

impl Default for FallRule {
    fn default() -> Self {
        FallRule {
            max_tilt_rad: 0.4,
            min_height_fraction: 0.5,
        }
    }
}

/// Where a body went: its displacement in the ground plane, in the frame of its heading at the
/// first pose (x: the way it faced then), and its heading change, unwrapped (two turns are 4π,
/// not 0). Two tracks of one run that start at the same moment compare in their own frames: the
/// core's odometry starts from its own identity wherever the body is.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Track {
    start: Option<[f32; 2]>,
    start_yaw: f32,
    last: [f32; 2],
    last_yaw: f32,
    heading_rad: f32,
}

impl Track {
    /// Adds a pose: the position `(x, y)` and the yaw about z, rad.
    pub fn push(&mut self, xy: [f32; 2], yaw_rad: f32) {
        if self.start.is_none() {
            self.start = Some(xy);
            self.start_yaw = yaw_rad;
            self.last_yaw = yaw_rad;
        }
        let mut d = yaw_rad - self.last_yaw;
        d -= core::f32::consts::TAU * (d / core::f32::consts::TAU).round();
        self.heading_rad += d;
        self.last_yaw = yaw_rad;
        self.last = xy;
    }

    /// The displacement from the first pose, in the first pose's heading frame, m.
    pub fn displacement_m(&self) -> [f32; 2] {
        let s = self.start.unwrap_or(self.last);
        let [dx, dy] = [self.last[0] - s[0], self.last[1] - s[1]];
        let (sin, cos) = self.start_yaw.sin_cos();
        [cos * dx + sin * dy, -sin * dx + cos * dy]
    }

    /// The straight-line distance from the first pose, m.
    pub fn distance_m(&self) -> f32 {
        let [x, y] = self.displacement_m();
        (x * x + y * y).sqrt()
    }

    /// The heading change since the first pose, rad, counter-clockwise positive.
    pub fn heading_rad(&self) -> f32 {
        self.heading_rad
    }
}

/// Why the robot counts as fallen.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FallReason {
    /// |roll| or |pitch| beyond [`FallRule::max_tilt_rad`].
    Tipped,
    /// The body below [`FallRule::min_height_fraction`] of its starting height.
    Sunk,
}

/// Watches every physics step of a run and gives its [`Verdict`].
#[derive(Clone, Debug)]
pub struct Judge {
    rule: FallRule,
    start_height_m: Option<f32>,
    track: Track,
    steps: u64,
    start_s: Option<f64>,
    end_s: f64,
    tilt_sum: f64,
    worst_tilt_rad: f32,
    worst_slip_m_s: f32,
    fell: Option<(f64, FallReason)>,
}

impl Judge {
    /// A judge applying `rule`.
    pub fn new(rule: FallRule) -> Judge {
        Judge {
            rule,
            start_height_m: None,
            track: Track::default(),
            steps: 0,
            start_s: None,
            end_s: 0.0,
            tilt_sum: 0.0,
            worst_tilt_rad: 0.0,
            worst_slip_m_s: 0.0,
            fell: None,
        }
    }

    /// One physics step's state; `ground_m` is the ground's height below the body.
    pub fn observe(&mut self, s: &MeasuredState, ground_m: f32) {
        let [roll, pitch, yaw] = s.roll_pitch_yaw();
        let [x, y, z] = s.position_m;
        self.track.push([x, y], yaw);
        let height = z - ground_m;
        let start_height = *self.start_height_m.get_or_insert(height);
        self.start_s.get_or_insert(s.time_s);
        self.end_s = s.time_s;
        let tilt = s.tilt_rad();
        self.steps += 1;
        self.tilt_sum += f64::from(tilt);
        self.worst_tilt_rad = self.worst_tilt_rad.max(tilt);
        for foot in s.feet.iter().filter(|f| f.on) {
            self.worst_slip_m_s = self.worst_slip_m_s.max(foot.slip_speed_m_s);
        }
        if self.fell.is_none() {
            let reason =
                if roll.abs() > self.rule.max_tilt_rad || pitch.abs() > self.rule.max_tilt_rad {
                    Some(FallReason::Tipped)
                } else if height < self.rule.min_height_fraction * start_height {
                    Some(FallReason::Sunk)
                } else {
                    None
                };
            if let Some(reason) = reason {
                self.fell = Some((s.time_s, reason));
            }
        }
    }

    /// The core restarted (a new tick count): where the body went is measured again from its
    /// pose at the next step, as the core's new odometry is. Falls, tilt and slip keep counting.
    pub fn restart_track(&mut self) {
        self.track = Track::default();
    }

    /// Fallen so far: when and why.
    pub fn fell(&self) -> Option<(f64, FallReason)> {
        self.fell
    }

    /// The verdict on the steps seen, against the core's `odometry` over the same time.
    pub fn verdict(&self, odometry: &Track) -> Verdict {
        Verdict {
            duration_s: self.end_s - self.start_s.unwrap_or(self.end_s),
            fell: self.fell,
            displacement_m: self.track.displacement_m(),
            heading_rad: self.track.heading_rad(),
            odometry_displacement_m: odometry.displacement_m(),
            odometry_heading_rad: odometry.heading_rad(),
            mean_tilt_rad: if self.steps > 0 {
                (self.tilt_sum / self.steps as f64) as f32
            } else {
                0.0
            },
            worst_tilt_rad: self.worst_tilt_rad,
            worst_slip_m_s: self.worst_slip_m_s,
            contact: None,
        }
    }
}

/// A run's result. A fall is a result, not an error.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Verdict {
    /// Simulated time judged, s.
    pub duration_s: f64,
    /// When and why the robot fell; `None`: it stayed up.
    pub fell: Option<(f64, FallReason)>,
    /// The true body's displacement in the ground plane, in the frame of its heading at the
    /// start (the world's at power-on, or the body's when the core restarted), m.
    pub displacement_m: [f32; 2],
    /// The true body's heading change, rad.
    pub heading_rad: f32,
    /// The core's odometry's displacement over the same time, m.
    pub odometry_displacement_m: [f32; 2],
    /// The core's odometry's heading change, rad.
    pub odometry_heading_rad: f32,
    /// Mean tilt of the body's up axis from the vertical, rad.
    pub mean_tilt_rad: f32,
    /// Worst tilt, rad.
    pub worst_tilt_rad: f32,
    /// Worst horizontal speed of a foot in contact, m/s.
    pub worst_slip_m_s: f32,
    /// The feet against the core's gait, when the run had a gait to compare with.
    pub contact: Option<ContactStats>,
}

/// The feet against the core's gait, sampled every physics step: where the robot's walk is not
/// the core's (a stance foot in the air: the body rocks or hops; a swing foot on the ground:
/// it drags).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ContactStats {
    /// Fraction of the samples of feet the core has in stance that the ground carried.
    pub stance_on: f32,
    /// Fraction of the samples of feet the core has in swing that touched the ground.
    pub swing_on: f32,
    /// Mean horizontal speed of the stance feet on the ground, m/s.
    pub mean_stance_slip_m_s: f32,
}

fn norm2([x, y]: [f32; 2]) -> f32 {
    (x * x + y * y).sqrt()
}

impl Verdict {
    /// Stayed up.
    pub fn upright(&self) -> bool {
        self.fell.is_none()
    }

    /// The true distance travelled, m.
    pub fn distance_m(&self) -> f32 {
        norm2(self.displacement_m)
    }

    /// The odometry's distance, m.
    pub fn odometry_distance_m(&self) -> f32 {
        norm2(self.odometry_displacement_m)
    }

    /// The true displacement along the odometry's, as a fraction of the odometry's distance
    /// (1: as far as the core believes; `None` when the odometry moved less than 5 cm).
    pub fn distance_ratio(&self) -> Option<f32> {
        let o = self.odometry_displacement_m;
        let d = norm2(o);
        (d >= 0.05)
            .then(|| (self.displacement_m[0] * o[0] + self.displacement_m[1] * o[1]) / (d * d))
    }

    /// The angle between the true displacement and the odometry's, rad (`None` when either
    /// moved less than 5 cm): how much the robot veered.
    pub fn veer_rad(&self) -> Option<f32> {
        let (a, b) = (self.displacement_m, self.odometry_displacement_m);
        (norm2(a) >= 0.05 && norm2(b) >= 0.05).then(|| {
            (a[0] * b[1] - a[1] * b[0])
                .atan2(a[0] * b[0] + a[1] * b[1])
                .abs()
        })
    }

    /// The true heading change as a fraction of the odometry's (`None` when the odometry
    /// turned less than 0.1 rad).
    pub fn heading_ratio(&self) -> Option<f32> {
        (self.odometry_heading_rad.abs() >= 0.1)
            .then(|| self.heading_rad / self.odometry_heading_rad)
    }
}

impl fmt::Display for Verdict {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.fell {
            None => write!(f, "upright for {:.1} s", self.duration_s)?,
            Some((t, reason)) => write!(
                f,
                "FALLEN at {t:.2} s ({})",
                match reason {
                    FallReason::Tipped => "tipped",
                    FallReason::Sunk => "body too low",
                }
            )?,
        }
        write!(
            f,
            "; travelled {:.3} m (odometry {:.3} m",
            self.distance_m(),
            self.odometry_distance_m()
        )?;
        if let Some(r) = self.distance_ratio() {
            write!(f, ", {:.0} % of it", 100.0 * r)?;
        }
        if let Some(v) = self.veer_rad() {
            write!(f, ", veered {:.1}°", v.to_degrees())?;
        }
        write!(
            f,
            "); heading {:+.1}° (odometry {:+.1}°); tilt mean {:.1}° worst {:.1}°; worst slip {:.3} m/s",
            self.heading_rad.to_degrees(),
            self.odometry_heading_rad.to_degrees(),
            self.mean_tilt_rad.to_degrees(),
            self.worst_tilt_rad.to_degrees(),
            self.worst_slip_m_s
        )?;
        if let Some(c) = self.contact {
            write!(
                f,
                "; stance feet down {:.0} %, swing feet down {:.0} %, stance slip {:.3} m/s",
                100.0 * c.stance_on,
                100.0 * c.swing_on,
                c.mean_stance_slip_m_s
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_track_unwraps_its_heading() {
        let mut t = Track::default();
        for k in 0..=400 {
            let yaw = (k as f32 * 0.05).sin().atan2((k as f32 * 0.05).cos());
            t.push([k as f32 * 0.01, 0.0], yaw);
        }
        assert!((t.heading_rad() - 20.0).abs() < 1e-3, "{}", t.heading_rad());
        assert!((t.distance_m() - 4.0).abs() < 1e-5);
    }

    #[test]
    fn ratios_need_enough_motion() {
        let v = Verdict {
            duration_s: 1.0,
            fell: None,
            displacement_m: [0.8, 0.1],
            heading_rad: 0.0,
            odometry_displacement_m: [1.0, 0.0],
            odometry_heading_rad: 0.05,
            mean_tilt_rad: 0.0,
            worst_tilt_rad: 0.0,
            worst_slip_m_s: 0.0,
            contact: None,
        };
        assert!((v.distance_ratio().unwrap() - 0.8).abs() < 1e-6);
        assert!((v.veer_rad().unwrap() - 0.125f32.atan()).abs() < 1e-5);
        assert_eq!(v.heading_ratio(), None);
        assert!(
            v.to_string()
                .starts_with("upright for 1.0 s; travelled 0.806 m (odometry 1.000 m, 80 % of it")
        );
    }
}
