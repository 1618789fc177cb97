//! Gaits: per-leg phase offsets, the step's ground motion and the seed's Bézier step curve.
//!
//! A gait cycle has a continuous phase in `[0, 1)`. Leg `i` is at phase `frac(φ + offset_i)`; it is
//! in stance while its phase is ≤ the stance fraction β, in swing after. During stance the foot
//! moves with the ground, from the touchdown point (`u = +½`) to the lift-off point (`u = −½`) of
//! the [`StepMotion`]; during swing it returns along the seed's cubic Bézier (seed §2.17, figure 8).

use crate::leg::LegId;
use nalgebra::{Vector2, Vector3};

/// The fractional part of `x`, in `[0, 1)`.
pub(crate) fn frac(x: f32) -> f32 {
    // Phases are nearly always in [0, 2): skip the general floor there.
    let f = if (0.0..1.0).contains(&x) {
        x
    } else if (1.0..2.0).contains(&x) {
        x - 1.0
    } else {
        x - libm::floorf(x)
    };
    if f >= 1.0 { 0.0 } else { f }
}

/// A gait: which legs move together (seed `setGait`, §2.1).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Gait {
    /// Walk (crawl): one foot at a time. Offsets LF 0, RF .5, LR .75, RR .25.
    Walk,
    /// Trot: diagonal pairs. 0, .5, .5, 0.
    Trot,
    /// Pace: lateral pairs. 0, .5, 0, .5.
    Pace,
    /// Canter: 0, .3, .7, 0.
    Canter,
    /// The seed's "jack sparrow": 0, .75, .25, .5.
    JackSparrow,
    /// Bound: front and rear pairs, 0, 0, .5, .5 (the seed's fallback).
    Bound,
    /// Any offsets in `[0, 1)`, indexed by [`LegId::index`].
    Custom([f32; 4]),
}

impl Gait {
    /// A number per kind of gait: the named gaits 0–5 in [`Gait::NAMED`] order, custom 6.
    pub const fn kind(&self) -> u8 {
        match self {
            Gait::Walk => 0,
            Gait::Trot => 1,
            Gait::Pace => 2,
            Gait::Canter => 3,
            Gait::JackSparrow => 4,
            Gait::Bound => 5,
            Gait::Custom(_) => 6,
        }
    }

    /// The six named gaits, in the order of the viewer's keys 1–6.
    pub const NAMED: [Gait; 6] = [
        Gait::Walk,
        Gait::Trot,
        Gait::Pace,
        Gait::Canter,
        Gait::JackSparrow,
        Gait::Bound,
    ];

    /// Phase offsets per leg, `[LF, RF, LR, RR]`.
    pub fn offsets(&self) -> [f32; 4] {
        match self {
            Gait::Walk => [0.0, 0.5, 0.75, 0.25],
            Gait::Trot => [0.0, 0.5, 0.5, 0.0],
            Gait::Pace => [0.0, 0.5, 0.0, 0.5],
            Gait::Canter => [0.0, 0.3, 0.7, 0.0],
            Gait::JackSparrow => [0.0, 0.75, 0.25, 0.5],
            Gait::Bound => [0.0, 0.0, 0.5, 0.5],
            Gait::Custom(o) => *o,
        }
    }

    /// The gait's name as used in scripts and logs.
    pub fn name(&self) -> &'static str {
        match self {
            Gait::Walk => "walk",
            Gait::Trot => "trot",
            Gait::Pace => "pace",
            Gait::Canter => "canter",
            Gait::JackSparrow => "jack-sparrow",
            Gait::Bound => "bound",
            Gait::Custom(_) => "custom",
        }
    }

    /// The named gait with this name.
    pub fn from_name(name: &str) -> Option<Gait> {
        Gait::NAMED.into_iter().find(|g| g.name() == name)
    }

    /// True when every offset is finite and in `[0, 1)`.
    pub fn is_valid(&self) -> bool {
        match self {
            // The named gaits' tables are valid.
            Gait::Custom(offsets) => offsets
                .iter()
                .all(|o| o.is_finite() && (0.0..1.0).contains(o)),
            _ => true,
        }
    }

    /// The phase of `leg` at global phase `phase`.
    pub fn leg_phase(&self, leg: LegId, phase: f32) -> f32 {
        frac(phase + self.offsets()[leg.index()])
    }

    /// The order in which the legs swing, with the global phase at which each swing starts, when no
    /// two swings overlap at stance fraction `stance`; `None` when two feet are ever in the air at
    /// once (trot, pace, bound, canter: static stability is then impossible).
    pub fn swing_sequence(&self, stance: f32) -> Option<[(LegId, f32); 4]> {
        let offsets = self.offsets();
        let mut seq = LegId::ALL.map(|leg| (leg, frac(stance - offsets[leg.index()])));
        seq.sort_unstable_by(|a, b| a.1.total_cmp(&b.1));
        let swing = 1.0 - stance;
        for i in 0..4 {
            let (_, start) = seq[i];
            let (_, next) = seq[(i + 1) % 4];
            let gap = frac(next - start);
            if gap + 1e-6 < swing {
                return None;
            }
        }
        Some(seq)
    }
}

/// The ground's motion under the body during one stance: a planar rigid motion (a twist).
///
/// `translation_m` is the body's displacement per stance (½·stride·(forward, left) at most),
/// `rotation_rad` its yaw per stance. With a rotation, every stance foot moves on its own arc about
/// the one turn centre [`StepMotion::center`], at the same angular rate.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct StepMotion {
    /// Body displacement per stance, body frame, metres.
    pub translation_m: Vector2<f32>,
    /// Body yaw per stance, radians (positive: counter-clockwise, turning left).
    pub rotation_rad: f32,
}

/// Below this yaw per stance the motion is treated as a pure translation (the arc's sagitta is
/// then under a micrometre).
const MIN_ROTATION_RAD: f32 = 1e-4;

impl StepMotion {
    /// No motion: the feet stand.
    pub const NONE: StepMotion = StepMotion {
        translation_m: Vector2::new(0.0, 0.0),
        rotation_rad: 0.0,
    };

    /// The motion with its translation and its turn both times `k`: the same turn centre.
    pub fn scaled(&self, k: f32) -> StepMotion {
        StepMotion {
            translation_m: self.translation_m * k,
            rotation_rad: self.rotation_rad * k,
        }
    }

    /// True when this motion moves the feet at all.
    pub fn is_moving(&self) -> bool {
        self.translation_m.x != 0.0 || self.translation_m.y != 0.0 || self.rotation_rad != 0.0
    }

    /// The turn centre in the body frame, when the motion turns.
    pub fn center(&self) -> Option<Vector2<f32>> {
        if libm::fabsf(self.rotation_rad) < MIN_ROTATION_RAD {
            None
        } else {
            let t = self.translation_m;
            Some(Vector2::new(-t.y, t.x) / self.rotation_rad)
        }
    }

    /// The rigid motion of the ground plane through stance parameter change `u` (in stances):
    /// `u` of a stance's yaw about the turn centre, or `u` of its translation.
    pub fn rigid(&self, u: f32) -> PlanarMove {
        match self.center() {
            None => PlanarMove {
                pivot: Vector2::zeros(),
                sin: 0.0,
                cos: 1.0,
                translation: self.translation_m * u,
            },
            Some(pivot) => {
                let angle = u * self.rotation_rad;
                PlanarMove {
                    pivot,
                    sin: libm::sinf(angle),
                    cos: libm::cosf(angle),
                    translation: Vector2::zeros(),
                }
            }
        }
    }

    /// Where a foot whose neutral (standing) point is `neutral` is at stance parameter `u`
    /// (+½ at touchdown, −½ at lift-off), ground plane, body frame.
    pub fn ground_point(&self, neutral: &Vector2<f32>, u: f32) -> Vector2<f32> {
        self.rigid(u).apply(neutral)
    }

    /// Moves a stance foot at `p` with the ground through `fraction` of a stance.
    pub fn carry(&self, p: &Vector2<f32>, fraction: f32) -> Vector2<f32> {
        self.rigid(-fraction).apply(p)
    }

    /// The body's own displacement (in its frame at the start) and yaw through `fraction` of a
    /// stance: the inverse of [`StepMotion::carry`], used for odometry.
    pub fn body_motion(&self, fraction: f32) -> (Vector2<f32>, f32) {
        let yaw = if self.center().is_some() {
            fraction * self.rotation_rad
        } else {
            0.0
        };
        (self.rigid(fraction).apply(&Vector2::zeros()), yaw)
    }
}

/// A rigid motion of the ground plane: a rotation about `pivot` followed by a translation. Made
/// by [`StepMotion::rigid`] once per tick and applied to every foot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanarMove {
    pivot: Vector2<f32>,
    sin: f32,
    cos: f32,
    translation: Vector2<f32>,
}

impl PlanarMove {
    /// The moved point.
    pub fn apply(&self, p: &Vector2<f32>) -> Vector2<f32> {
        let d = p - self.pivot;
        let r = Vector2::new(
            self.cos * d.x - self.sin * d.y,
            self.sin * d.x + self.cos * d.y,
        );
        self.pivot + r + self.translation
    }
}

/// Horizontal progress 0..1 of a swing at normalised swing time `t`: a cubic Bézier with control
/// points at ⅕ and ⅘ of the way (the seed's ±0.3·step around the middle of a ±½ step).
pub fn swing_progress(t: f32) -> f32 {
    bezier(t, 0.0, 0.2, 0.8, 1.0)
}

/// Height 0..1 (of the swing height) of a swing at normalised time `t`: a cubic Bézier with both
/// control points at ⁴⁄₃, so the peak at `t = ½` is exactly 1.
pub fn swing_lift(t: f32) -> f32 {
    const K: f32 = 4.0 / 3.0;
    bezier(t, 0.0, K, K, 0.0)
}

fn bezier(t: f32, p0: f32, p1: f32, p2: f32, p3: f32) -> f32 {
    let t = t.clamp(0.0, 1.0);
    let s = 1.0 - t;
    s * s * s * p0 + 3.0 * s * s * t * p1 + 3.0 * s * t * t * p2 + t * t * t * p3
}

/// The swing foot at normalised swing time `t`, from lift-off point `from` to touchdown point
/// `to` (ground plane), lifted by at most `height_m`.
pub fn swing_point(from: &Vector2<f32>, to: &Vector2<f32>, t: f32, height_m: f32) -> Vector3<f32> {
    let p = from + (to - from) * swing_progress(t);
    Vector3::new(p.x, p.y, height_m * swing_lift(t))
}

/// The seed's `step_curve`: the foot's position at leg phase `phase` of a steady gait with stance
/// fraction `stance`, for a foot standing at `neutral` (ground plane, body frame).
///
/// The body's tick follows exactly this curve while the steering is constant; it is also what
/// the seed-parity tests compare with the reference data.
pub fn step_curve(
    phase: f32,
    stance: f32,
    motion: &StepMotion,
    neutral: &Vector2<f32>,
    height_m: f32,
) -> Vector3<f32> {
    let phase = frac(phase);
    if phase <= stance {
        let p = motion.ground_point(neutral, 0.5 - phase / stance);
        Vector3::new(p.x, p.y, 0.0)
    } else {
        let t = (phase - stance) / (1.0 - stance);
        swing_point(
            &motion.ground_point(neutral, -0.5),
            &motion.ground_point(neutral, 0.5),
            t,
            height_m,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn named_gaits_round_trip_by_name() {
        for g in Gait::NAMED {
            assert_eq!(Gait::from_name(g.name()), Some(g));
            // `is_valid` trusts the named tables: check them as custom offsets.
            assert!(g.is_valid() && Gait::Custom(g.offsets()).is_valid());
        }
        assert_eq!(Gait::from_name("gallop"), None);
        assert!(!Gait::Custom([0.0, 1.0, 0.0, 0.0]).is_valid());
    }

    #[test]
    fn one_foot_gaits_are_recognised() {
        assert!(Gait::Walk.swing_sequence(0.8).is_some());
        assert!(Gait::Walk.swing_sequence(0.75).is_some());
        assert!(Gait::JackSparrow.swing_sequence(0.8).is_some());
        assert!(Gait::Walk.swing_sequence(0.7).is_none());
        for g in [Gait::Trot, Gait::Pace, Gait::Bound, Gait::Canter] {
            assert!(g.swing_sequence(0.8).is_none(), "{g:?}");
        }
        let seq = Gait::Walk.swing_sequence(0.8).unwrap();
        let legs = seq.map(|(leg, _)| leg);
        assert_eq!(
            legs,
            [
                LegId::LeftRear,
                LegId::RightFront,
                LegId::RightRear,
                LegId::LeftFront
            ]
        );
    }

    #[test]
    fn swing_peaks_at_the_swing_height_and_lands() {
        assert!((swing_lift(0.5) - 1.0).abs() < 1e-6);
        assert_eq!(swing_lift(0.0), 0.0);
        assert_eq!(swing_lift(1.0), 0.0);
        assert_eq!(swing_progress(1.0), 1.0);
    }

    #[test]
    fn stance_runs_from_plus_to_minus_half_step() {
        let m = StepMotion {
            translation_m: Vector2::new(0.04, 0.0),
            rotation_rad: 0.0,
        };
        let n = Vector2::new(0.1, 0.1);
        assert!((step_curve(0.0, 0.75, &m, &n, 0.035).x - 0.12).abs() < 1e-6);
        assert!((step_curve(0.75, 0.75, &m, &n, 0.035).x - 0.08).abs() < 1e-6);
    }

    #[test]
    fn turning_feet_share_one_centre_and_rate() {
        let m = StepMotion {
            translation_m: Vector2::new(0.04, 0.0),
            rotation_rad: 0.04 / 0.5,
        };
        let c = m.center().unwrap();
        assert!((c - Vector2::new(0.0, 0.5)).norm() < 1e-6);
        for n in [Vector2::new(0.14, 0.1), Vector2::new(-0.14, -0.1)] {
            let a = m.ground_point(&n, 0.5);
            let b = m.carry(&a, 0.25);
            assert!(((a - c).norm() - (b - c).norm()).abs() < 1e-6);
            let angle = libm::atan2f((a - c).perp(&(b - c)), (a - c).dot(&(b - c)));
            assert!((angle + 0.25 * m.rotation_rad).abs() < 1e-5);
        }
    }
}
