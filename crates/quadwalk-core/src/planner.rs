//! The motion planner: the gait's timing chosen so the servos can follow it
//! ([`crate::GaitTiming::Servo`]).
//!
//! The seed times a gait by its cadence alone (a cycle of `stride / speed`), so the swing's
//! joints are asked for several times their servos' no-load speed and the robot hops. Here the
//! cycle, the swing's duration and the step length are chosen per command so that every joint
//! stays within [`MotionLimits::servo_speed_fraction`] of its servo's no-load speed `ω₀`.
//!
//! # The timing law
//! A joint's speed is its leg's Jacobian inverse applied to the foot's velocity relative to the
//! body: `q̇ = J⁻¹·v`. [`Planner::new`] bounds it once for the robot: `K` is the largest
//! `‖row_j(J⁻¹)‖ / ω₀_j` over a grid of foot positions covering the steps, the swing heights and
//! the posture limits, so `max_j |q̇_j| / ω₀_j ≤ K·|v|` wherever the feet go.
//!
//! Let `u` be the stance feet's speed over the ground (the body's speed, plus the turn at the
//! farthest foot), `σ` the swing's fraction of the cycle `T`, `h` the swing height and `v_b` the
//! COM compensation's body speed limit. A stance foot moves `u·T` over the ground per cycle; the
//! swing ([`swing_point`]) covers that in `σ·T` with the quintic time law, peaking at
//! `c_h = 15/8` times the mean, while the body moves at `u`: the swing foot's horizontal speed
//! relative to the body is at most `h_v = u·(c_h/σ + 1)`. Its lift `h·(4τ(1−τ))²` peaks at
//! `c_z·h/(σT)` vertically, `c_z = 16/(3√3)`. Requiring `K·(√(h_v² + v_z²) + v_b) ≤ 0.85·f`
//! (the rest is headroom for what the law leaves out: a steering change moving the touchdown
//! point, a turn's curvature) gives
//!
//! ```text
//! σ·T ≥ c_z·h / √((0.85·f/K − v_b)² − h_v²)        (feasible while h_v < 0.85·f/K − v_b)
//! ```
//!
//! the swing's shortest duration at speed `u`. The cycle is that over `σ`, and no shorter than
//! the COM compensation's own shortest cycle (its path at the body's speed and acceleration
//! limits, [`Planner::new`]). A stance foot then travels `β·u·T` per stance (`β = 1 − σ`); the
//! legs' reach allows the seed's `½·stride`. Since `T` grows with `u`, the fastest feasible
//! speed is where the two meet: [`Planner::top_speed_mps`], found once by bisection. A command
//! faster than that is walked at it, and the tick says so ([`crate::TickOutput::speed_limited`]).
//!
//! The steering keeps its meaning: the speed a command asks for is the seed's
//! (`½·stride·input` per stance, a cycle of `stride / speed`); only the timing that delivers it
//! changes.

use crate::config::{MotionLimits, RobotConfig};
use crate::gait::{Gait, StepMotion, frac};
use crate::leg::{self, Joint, JointAngles, LegId};
use crate::stability::{Handover, handover};
use nalgebra::{Matrix3, Vector2, Vector3};

/// The quintic time law's peak speed over its mean: `s'(½)` of `10τ³ − 15τ⁴ + 6τ⁵`.
const C_H: f32 = 1.875;
/// The lift's peak rate: the largest `|d/dτ (4τ(1−τ))²|`, `16/(3√3)`.
const C_Z: f32 = 3.079_201_4;
/// The share of the joints' speed budget the timing law plans with: the rest is headroom for
/// what it does not model (a steering change moving the touchdown point, a turn's curvature).
const PLANNED_SHARE: f32 = 0.85;
/// Angle step of the Jacobian's central differences, rad.
const JACOBIAN_STEP_RAD: f32 = 1e-3;
/// The shortest four-foot phase, as a fraction of the cycle, between two swings of a gait with
/// COM compensation: the COM crosses a diagonal in it.
pub const MIN_FOUR_FOOT: f32 = 0.08;

/// The timing of one tick's gait.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timing {
    /// The gait cycle, seconds.
    pub cycle_s: f32,
    /// The factor on the seed's step motion.
    pub scale: f32,
    /// The command asked for more than the fastest feasible speed.
    pub limited: bool,
}

/// The robot's bounds, computed once from its configuration.
#[derive(Clone, Copy, Debug)]
pub struct Planner {
    /// `K`: joint speed over its servo's no-load speed, per m/s of foot speed, s/m.
    joint_per_foot_speed: f32,
    /// A stance foot's longest travel per stance, m (the seed's `½·stride`).
    max_travel_m: f32,
    /// The farthest neutral foot from the body's origin, m.
    radius_m: f32,
    /// The highest swing, m.
    swing_height_m: f32,
    /// `f`: the fraction of no-load speed allowed.
    fraction: f32,
    /// The COM compensation's body speed limit, m/s.
    body_speed_mps: f32,
}

impl Planner {
    /// The planner of `config`, its feet standing at `neutral`.
    pub fn new(config: &RobotConfig, neutral: &[Vector2<f32>; 4]) -> Planner {
        let g = &config.gait;
        let radius_m = neutral.iter().map(crate::fpu::norm).fold(0.0, f32::max);
        let swing_height_m = g.swing_height_front_m.max(g.swing_height_rear_m);
        Planner {
            joint_per_foot_speed: joint_per_foot_speed(config, neutral, swing_height_m),
            max_travel_m: 0.5 * g.stride_m,
            radius_m,
            swing_height_m,
            fraction: config.limits.servo_speed_fraction,
            body_speed_mps: config.limits.body_speed_mps,
        }
    }

    /// `K`: the worst joint speed, as a fraction of its servo's no-load speed, per m/s of foot
    /// speed relative to the body.
    pub fn joint_per_foot_speed(&self) -> f32 {
        self.joint_per_foot_speed
    }

    /// The fastest stance foot's travel per stance of `motion`, m: the translation plus the
    /// turn at the farthest foot (exact for a translation, an upper bound with a turn).
    pub fn travel_m(&self, motion: &StepMotion) -> f32 {
        crate::fpu::norm(&motion.translation_m) + libm::fabsf(motion.rotation_rad) * self.radius_m
    }

    /// The shortest cycle at stance-foot speed `u_mps`, for swing fraction `swing` and a COM
    /// compensation whose own shortest cycle is `shift_cycle_s` (0 without one); `None`
    /// where no cycle keeps the joints within their limit.
    pub fn cycle_s(&self, u_mps: f32, swing: f32, shift_cycle_s: f32) -> Option<f32> {
        let body = if shift_cycle_s > 0.0 {
            self.body_speed_mps
        } else {
            0.0
        };
        let avail = PLANNED_SHARE * self.fraction / self.joint_per_foot_speed.max(1e-6) - body;
        let h_v = u_mps * (C_H / swing + 1.0);
        let room = avail * avail - h_v * h_v;
        if !(avail > 0.0 && room > 0.0) {
            return None;
        }
        let swing_s = C_Z * self.swing_height_m / crate::fpu::sqrtf(room);
        Some((swing_s / swing).max(shift_cycle_s))
    }

    /// The fastest stance-foot speed this robot walks at with swing fraction `swing` and the
    /// COM compensation's shortest cycle `shift_cycle_s` (0 without one), m/s: where the
    /// cycle's step reaches the legs' `½·stride`.
    pub fn top_speed_mps(&self, swing: f32, shift_cycle_s: f32) -> f32 {
        let stance = 1.0 - swing;
        let reach = |u: f32| match self.cycle_s(u, swing, shift_cycle_s) {
            Some(t) => stance * u * t <= self.max_travel_m,
            None => false,
        };
        let (mut lo, mut hi) = (0.0f32, 1.0f32);
        for _ in 0..40 {
            let mid = 0.5 * (lo + hi);
            if reach(mid) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    }

    /// The timing for the seed's `motion` at its cycle `seed_cycle_s`, with stance fraction
    /// `stance`, swing fraction `swing` (`1 − stance` or shorter), the top speed `top_mps`
    /// ([`Planner::top_speed_mps`]) and the compensation's shortest cycle `shift_cycle_s`.
    pub fn timing(
        &self,
        motion: &StepMotion,
        seed_cycle_s: f32,
        stance: f32,
        swing: f32,
        top_mps: f32,
        shift_cycle_s: f32,
    ) -> Timing {
        let travel = self.travel_m(motion);
        let wanted = travel / (stance * seed_cycle_s).max(1e-6);
        let u = wanted.min(top_mps);
        let cycle_s = self
            .cycle_s(u, swing, shift_cycle_s)
            .unwrap_or(seed_cycle_s)
            .max(1e-3);
        let scale = if travel > 0.0 {
            crate::fpu::clamp(stance * u * cycle_s / travel, 0.0, 1.0)
        } else {
            1.0
        };
        Timing {
            cycle_s,
            scale,
            limited: wanted > top_mps,
        }
    }
}

/// `K` ([`Planner::joint_per_foot_speed`]): the worst `‖row_j(J⁻¹)‖ / ω₀_j` over every leg and a
/// grid of foot positions around its neutral point where the gait takes it: `¼·stride` either
/// way (where a foot lifts and lands), from the ground to the swing's height, at the standing
/// height. Posture inputs move the feet off this grid; near the legs' reach (the body raised
/// and tilted to its limits) the joints are faster per foot speed than `K` says.
fn joint_per_foot_speed(
    config: &RobotConfig,
    neutral: &[Vector2<f32>; 4],
    swing_height_m: f32,
) -> f32 {
    let reach = 0.25 * config.gait.stride_m;
    let h = config.stand.height_m;
    let heights = [h, h - 0.5 * swing_height_m, h - swing_height_m];
    let offsets = [-reach, 0.0, reach];
    let mut worst = 0.0f32;
    for leg in LegId::ALL {
        let n = neutral[leg.index()];
        let no_load = Joint::ALL.map(|j| config.limits.no_load_rad_s(config.servo(leg, j).kind));
        for dx in offsets {
            for dy in offsets {
                for z in heights {
                    let foot = Vector3::new(n.x + dx, n.y + dy, -z);
                    let Ok(angles) = leg::inverse_kinematics(&config.geometry, leg, &foot) else {
                        continue;
                    };
                    let Some(inv) = jacobian(config, leg, &angles).try_inverse() else {
                        continue;
                    };
                    for (row, w) in no_load.iter().enumerate() {
                        let r = inv.row(row);
                        worst = worst.max(crate::fpu::sqrtf(r.dot(&r)) / w);
                    }
                }
            }
        }
    }
    worst
}

/// The foot's Jacobian `∂foot/∂(coax, femur, tibia)` at `angles`, body frame, by central
/// differences.
fn jacobian(config: &RobotConfig, leg: LegId, angles: &JointAngles) -> Matrix3<f32> {
    let foot = |a: &JointAngles| leg::forward_kinematics(&config.geometry, leg, a).foot;
    let mut j = Matrix3::zeros();
    for (col, joint) in Joint::ALL.iter().enumerate() {
        let (mut lo, mut hi) = (*angles, *angles);
        lo.set(*joint, angles.get(*joint) - JACOBIAN_STEP_RAD);
        hi.set(*joint, angles.get(*joint) + JACOBIAN_STEP_RAD);
        j.set_column(col, &((foot(&hi) - foot(&lo)) / (2.0 * JACOBIAN_STEP_RAD)));
    }
    j
}

/// The quintic time law `10τ³ − 15τ⁴ + 6τ⁵` on `[0, 1]`: position, velocity and acceleration
/// continuous, zero velocity and acceleration at both ends (the minimum-jerk profile, Flash &
/// Hogan 1985).
pub fn quintic(t: f32) -> f32 {
    let t = crate::fpu::clamp(t, 0.0, 1.0);
    t * t * t * (10.0 + t * (-15.0 + 6.0 * t))
}

/// The swing foot at normalised swing time `t` between `liftoff` and `touchdown`, both points
/// fixed on the ground given in the footprint frame of this tick: the horizontal progress by
/// [`quintic`], the lift `height_m·(4t(1−t))²`. The foot leaves and meets the ground at rest
/// relative to it, with no jump in position or velocity where stance and swing join.
pub fn swing_point(
    liftoff: &Vector2<f32>,
    touchdown: &Vector2<f32>,
    t: f32,
    height_m: f32,
) -> Vector3<f32> {
    let p = liftoff + (touchdown - liftoff) * quintic(t);
    let b = 4.0 * t * (1.0 - t);
    Vector3::new(p.x, p.y, height_m * b * b)
}

/// The support a COM path is planned on: the gait's swing order, its feet's neutral points and
/// the ground's motion per stance; the feet where they stand on the ground now (`planted`) until
/// they step again, and where the steady gait puts them after that (and always, without
/// `planted`).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Support<'a> {
    /// The swing order (leg, start phase), by start phase.
    pub seq: &'a [(LegId, f32); 4],
    /// The gait's phase offsets.
    pub offsets: [f32; 4],
    /// The stance fraction.
    pub stance: f32,
    /// The feet's neutral points, footprint frame.
    pub neutral: &'a [Vector2<f32>; 4],
    /// The ground's motion per stance.
    pub motion: &'a StepMotion,
    /// The feet on the ground now, if the path is planned from where they stand.
    pub planted: Option<Planted<'a>>,
}

/// Where the feet stand now: in the first cycle of a walk they stand where the robot stood,
/// after a steering change where the old steps put them, not where the steady gait would.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Planted<'a> {
    /// The gait phase now.
    pub phase: f32,
    /// Each foot's point on the ground now, footprint frame: a stance foot's own, a swinging
    /// foot's lift-off point (carried with the ground).
    pub points: &'a [Vector2<f32>; 4],
}

impl Support<'_> {
    /// Every foot on the ground at `phase`, footprint frame (each foot's stance extended
    /// through its swing: where it lifted, carried on): where it stands now, carried with the
    /// ground, while that is its stance (within half a cycle of now, either way); where the
    /// steady gait has it otherwise.
    fn feet_at(&self, phase: f32) -> [Vector2<f32>; 4] {
        // From now to `phase` (one rigid motion of the ground for every planted foot).
        let planted = self.planted.map(|now| {
            let from_now = frac(phase - now.phase + 0.5) - 0.5;
            (now, from_now, self.motion.rigid(-from_now / self.stance))
        });
        LegId::ALL.map(|leg| {
            let i = leg.index();
            if let Some((now, from_now, carry)) = &planted {
                let q = frac(now.phase + self.offsets[i]);
                if -q <= *from_now
                    && *from_now < self.stance - q
                    && let Some(point) = now.points.get(i)
                {
                    return carry.apply(point);
                }
            }
            let q = frac(phase + self.offsets[i]);
            self.motion
                .ground_point(&self.neutral[i], 0.5 - q / self.stance)
        })
    }
}

/// The COM compensation's path ([`crate::GaitTiming::Servo`]): the COM's target, ground plane,
/// at `phase` of a one-foot-at-a-time gait.
///
/// Each swing of the support's order has two waypoints: where the COM is when the foot lifts
/// and when it lands, both inside the support triangle of that swing with `inset`. Between
/// swings whose triangles share a region the two meet at one point of it ([`handover`]);
/// between swings whose triangles share only a diagonal, the COM leaves the one `crossing`
/// before the diagonal and enters the next `crossing` past it, crossing in the four-foot
/// phase. Each hand-over is planned on the feet where they are in the four-foot phase of that
/// hand-over ([`Support`]: where they stand now, carried with the ground, until they step
/// again; where the steady gait has them after that), so the plan moves with the ground and
/// never jumps when a foot lifts or lands. Through the eight waypoints a monotone cubic
/// Hermite curve (tangents by the harmonic mean of the neighbouring slopes, zero where a
/// coordinate turns back: Fritsch & Butland 1984) gives position and velocity continuous over the whole cycle, no
/// overshoot past a waypoint in either coordinate, and the COM moving all cycle long instead
/// of within the four-foot phase alone. `near` is the COM the body would have unshifted.
pub(crate) fn com_target(
    support: &Support<'_>,
    inset: f32,
    crossing: f32,
    near: &Vector2<f32>,
    phase: f32,
) -> Vector2<f32> {
    let w = waypoints(support, inset, crossing, near);
    let start = w[0].0;
    let phase = start + frac(phase - start);
    let k = w.iter().rposition(|(t, _)| *t <= phase).unwrap_or(0);
    let seg = Segment::of(&w, k);
    seg.at((phase - seg.t0) / seg.h)
}

/// One piece of the COM path: from `p0` at phase `t0` to `p1` at `t0 + h`, with the tangents
/// `m0`, `m1` per unit phase.
struct Segment {
    t0: f32,
    h: f32,
    p0: Vector2<f32>,
    p1: Vector2<f32>,
    m0: Vector2<f32>,
    m1: Vector2<f32>,
}

impl Segment {
    /// The segment from waypoint `k` of `w` to the next (cyclically).
    fn of(w: &[(f32, Vector2<f32>); 8], k: usize) -> Segment {
        let at = |i: isize| -> (f32, Vector2<f32>) {
            let n = w.len() as isize;
            let wrap = i.div_euclid(n) as f32;
            let (t, p) = w[i.rem_euclid(n) as usize];
            (t + wrap, p)
        };
        let slope = |i: isize| {
            let (a, b) = (at(i), at(i + 1));
            (b.1 - a.1) / (b.0 - a.0).max(1e-6)
        };
        let k = k as isize;
        let ((t0, p0), (t1, p1)) = (at(k), at(k + 1));
        let (d_prev, d, d_next) = (slope(k - 1), slope(k), slope(k + 1));
        Segment {
            t0,
            h: (t1 - t0).max(1e-6),
            p0,
            p1,
            m0: d_prev.zip_map(&d, harmonic),
            m1: d.zip_map(&d_next, harmonic),
        }
    }

    /// The point at `s` in `[0, 1]` of the segment (cubic Hermite).
    fn at(&self, s: f32) -> Vector2<f32> {
        let s = crate::fpu::clamp(s, 0.0, 1.0);
        let (s2, s3) = (s * s, s * s * s);
        self.p0 * (2.0 * s3 - 3.0 * s2 + 1.0)
            + self.m0 * (self.h * (s3 - 2.0 * s2 + s))
            + self.p1 * (3.0 * s2 - 2.0 * s3)
            + self.m1 * (self.h * (s3 - s2))
    }

    /// The largest speed and acceleration per unit phase along the segment: the acceleration
    /// is linear in `s` (largest at an end), the speed quadratic (sampled finely).
    fn peaks(&self) -> (f32, f32) {
        let d = self.p1 - self.p0;
        let h = self.h;
        let a0 = (d * 6.0 - (self.m0 * 4.0 + self.m1 * 2.0) * h) / (h * h);
        let a1 = (d * -6.0 + (self.m0 * 2.0 + self.m1 * 4.0) * h) / (h * h);
        let accel = crate::fpu::norm(&a0).max(crate::fpu::norm(&a1));
        let mut speed = 0.0f32;
        for i in 0..=16 {
            let s = i as f32 / 16.0;
            let v = (d * (6.0 * s - 6.0 * s * s)) / h
                + self.m0 * (3.0 * s * s - 4.0 * s + 1.0)
                + self.m1 * (3.0 * s * s - 2.0 * s);
            speed = speed.max(crate::fpu::norm(&v));
        }
        (speed, accel)
    }
}

/// The eight waypoints of [`com_target`]: (phase, COM), lift-off and touch-down of each swing
/// in the support's order, phases increasing from the first lift-off.
fn waypoints(
    support: &Support<'_>,
    inset: f32,
    crossing: f32,
    near: &Vector2<f32>,
) -> [(f32, Vector2<f32>); 8] {
    let seq = support.seq;
    let swing = 1.0 - support.stance;
    let start = seq[0].1;
    let mut w = [(0.0, Vector2::zeros()); 8];
    for i in 0..4 {
        let j = (i + 1) % 4;
        let lift = start + frac(seq[i].1 - start);
        // The middle of the four-foot phase between the two swings.
        let gap = frac(seq[j].1 - seq[i].1) - swing;
        let ground = support.feet_at(seq[i].1 + swing + 0.5 * gap);
        let (exit, entry) = match handover(&ground, seq[i].0, seq[j].0, inset, crossing, near) {
            Handover::Shared(p) => (p, p),
            Handover::Across { exit, entry } => (exit, entry),
        };
        w[2 * i + 1] = (lift + swing, exit);
        w[(2 * j) % 8].1 = entry;
        w[2 * i].0 = lift;
    }
    w
}

/// The tangent of a monotone cubic from the slopes either side: their harmonic mean, zero where
/// they differ in sign.
fn harmonic(a: f32, b: f32) -> f32 {
    if a * b <= 0.0 {
        0.0
    } else {
        2.0 * a * b / (a + b)
    }
}

/// The shortest cycle over which the COM path of `support` stays within the body's speed and
/// acceleration limits (a path at phase rate `1/T` moves at `v/T` and accelerates at `a/T²`),
/// and the largest distance of a waypoint from `near` (what the shift before the first step
/// covers).
pub(crate) fn com_bounds(
    support: &Support<'_>,
    inset: f32,
    crossing: f32,
    near: &Vector2<f32>,
    limits: &MotionLimits,
) -> (f32, f32) {
    let w = waypoints(support, inset, crossing, near);
    let mut cycle_s = 0.0f32;
    let mut reach_m = 0.0f32;
    for (k, (_, p)) in w.iter().enumerate() {
        let (speed, accel) = Segment::of(&w, k).peaks();
        cycle_s = cycle_s
            .max(speed / limits.body_speed_mps)
            .max(crate::fpu::sqrtf(accel / limits.body_accel_mps2));
        reach_m = reach_m.max(crate::fpu::norm(&(p - near)));
    }
    (cycle_s, reach_m)
}

/// The stance fraction a gait with COM compensation walks at under the planner: the
/// configured one, raised where needed so that every two swings are at least
/// [`MIN_FOUR_FOOT`] apart (the walk's swings start a quarter cycle apart: at the seed's 0.75
/// there is no four-foot phase, and the COM could only touch the diagonal at the hand-over).
pub fn compensated_stance(gait: &Gait, stance: f32) -> f32 {
    let Some(seq) = gait.swing_sequence(stance) else {
        return stance;
    };
    let spacing = (0..4)
        .map(|i| frac(seq[(i + 1) % 4].1 - seq[i].1))
        .fold(1.0f32, f32::min);
    if spacing > MIN_FOUR_FOOT {
        stance.max(1.0 - (spacing - MIN_FOUR_FOOT))
    } else {
        stance
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn planner() -> (RobotConfig, Planner) {
        let c = RobotConfig::PLANNED;
        let neutral = LegId::ALL.map(|leg| c.neutral_foot(leg));
        (c, Planner::new(&c, &neutral))
    }

    #[test]
    fn the_swing_leaves_and_lands_at_rest() {
        let (a, b) = (Vector2::new(0.0, 0.0), Vector2::new(0.05, 0.01));
        let v =
            |t: f32| (swing_point(&a, &b, t + 1e-3, 0.03) - swing_point(&a, &b, t, 0.03)) / 1e-3;
        assert!(v(0.0).norm() < 1e-3 && v(1.0 - 1e-3).norm() < 1e-3);
        assert!((swing_point(&a, &b, 0.5, 0.03).z - 0.03).abs() < 1e-6);
        assert_eq!(
            swing_point(&a, &b, 1.0, 0.03),
            Vector3::new(0.05, 0.01, 0.0)
        );
    }

    #[test]
    fn the_peak_factors_are_the_curves_own() {
        let n = 10_000;
        let (mut h, mut z) = (0.0f32, 0.0f32);
        for i in 0..n {
            let (t0, t1) = (i as f32 / n as f32, (i + 1) as f32 / n as f32);
            h = h.max((quintic(t1) - quintic(t0)) * n as f32);
            let lift = |t: f32| (4.0 * t * (1.0 - t)).powi(2);
            z = z.max((lift(t1) - lift(t0)).abs() * n as f32);
        }
        assert!((h - C_H).abs() < 5e-3, "{h}");
        assert!((z - C_Z).abs() < 1e-2, "{z}");
    }

    #[test]
    fn the_top_speed_reaches_the_legs_stride() {
        let (c, p) = planner();
        let swing = 1.0 - c.gait.stance_fraction;
        let top = p.top_speed_mps(swing, 0.0);
        assert!(top > 0.0);
        let t = p.cycle_s(top, swing, 0.0).unwrap();
        let travel = c.gait.stance_fraction * top * t;
        assert!((travel - 0.5 * c.gait.stride_m).abs() < 1e-4, "{travel}");
        // Slower is shorter steps at a shorter or equal cycle.
        assert!(p.cycle_s(0.5 * top, swing, 0.0).unwrap() <= t);
    }

    #[test]
    fn a_command_beyond_the_top_speed_is_capped_and_says_so() {
        let (c, p) = planner();
        let swing = 1.0 - c.gait.stance_fraction;
        let top = p.top_speed_mps(swing, 0.0);
        let m = StepMotion {
            translation_m: Vector2::new(0.04, 0.0),
            rotation_rad: 0.0,
        };
        let fast = p.timing(&m, 0.2, c.gait.stance_fraction, swing, top, 0.0);
        assert!(fast.limited);
        let speed = 0.04 * fast.scale / (c.gait.stance_fraction * fast.cycle_s);
        assert!((speed - top).abs() < 1e-4, "{speed} vs {top}");
        let slow = p.timing(&m, 400.0, c.gait.stance_fraction, swing, top, 0.0);
        assert!(!slow.limited);
    }
}
