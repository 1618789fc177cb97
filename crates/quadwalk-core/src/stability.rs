//! Centre of mass, support polygon, static stability margin and COM compensation.
//!
//! The COM (seed §2.6, with the seed's defects fixed) is the mass-weighted mean of the body's own
//! COM and the midpoints of every leg segment, in the body frame, from the same forward
//! kinematics that draws the legs. The support polygon is the convex hull of the feet in stance
//! (any gait, any number of feet); the static stability margin is the signed distance from the
//! COM's ground projection to the polygon's nearest edge: positive inside, negative outside.

use crate::config::MassModel;
use crate::fpu::{norm, sqrtf};
use crate::leg::{LegId, LegPoints};
use nalgebra::{Vector2, Vector3};

/// The support polygon: the convex hull of the feet in stance, counter-clockwise, ground plane.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(try_from = "SupportWire", into = "SupportWire")
)]
pub struct SupportPolygon {
    points: [Vector2<f32>; 4],
    len: usize,
}

/// [`SupportPolygon`] as serialised: all four slots and the corner count, checked on the way in
/// (a count above four is refused), so a decoded polygon is exactly the one that was sent.
#[cfg(feature = "serde")]
#[derive(serde::Serialize, serde::Deserialize)]
struct SupportWire {
    len: u8,
    points: [Vector2<f32>; 4],
}

#[cfg(feature = "serde")]
impl From<SupportPolygon> for SupportWire {
    fn from(p: SupportPolygon) -> SupportWire {
        SupportWire {
            len: p.points().len() as u8,
            points: p.points,
        }
    }
}

#[cfg(feature = "serde")]
impl TryFrom<SupportWire> for SupportPolygon {
    type Error = &'static str;

    fn try_from(w: SupportWire) -> Result<SupportPolygon, &'static str> {
        if w.len > 4 {
            return Err("a support polygon has at most four corners");
        }
        Ok(SupportPolygon {
            points: w.points,
            len: usize::from(w.len),
        })
    }
}

impl SupportPolygon {
    /// The convex hull of the given ground points (at most four are used).
    pub fn hull(points: &[Vector2<f32>]) -> SupportPolygon {
        let mut p = [Vector2::zeros(); 4];
        let mut n = 0;
        for (slot, q) in p.iter_mut().zip(points) {
            *slot = *q;
            n += 1;
        }
        let sorted = &mut p[..n];
        sorted.sort_unstable_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
        if n < 3 {
            return SupportPolygon { points: p, len: n };
        }
        // Andrew's monotone chain on at most four points: the lower chain, then the upper one.
        let mut hull = [Vector2::zeros(); 8];
        let mut k = 0usize;
        for pass in 0..2 {
            let start = k;
            for i in 0..n {
                let q = if pass == 0 { p[i] } else { p[n - 1 - i] };
                while k >= start + 2 && cross(&hull[k - 2], &hull[k - 1], &q) <= 0.0 {
                    k -= 1;
                }
                hull[k] = q;
                k += 1;
            }
            k = k.saturating_sub(1); // each chain's last point starts the other
        }
        let len = k.min(4);
        let mut points = [Vector2::zeros(); 4];
        for (slot, q) in points.iter_mut().zip(&hull[..len]) {
            *slot = *q;
        }
        SupportPolygon { points, len }
    }

    /// The polygon of points already in counter-clockwise order around a convex outline (the
    /// feet in the order LF, LR, RR, RF), checked in a few cross products; any other input
    /// falls back to [`SupportPolygon::hull`].
    pub fn from_ccw(points: &[Vector2<f32>]) -> SupportPolygon {
        let n = points.len();
        if !(3..=4).contains(&n) {
            return SupportPolygon::hull(points);
        }
        let mut corners = [Vector2::zeros(); 4];
        for (slot, q) in corners.iter_mut().zip(points) {
            *slot = *q;
        }
        let convex =
            (0..n).all(|i| cross(&corners[i], &corners[(i + 1) % n], &corners[(i + 2) % n]) > 0.0);
        if convex {
            SupportPolygon {
                points: corners,
                len: n,
            }
        } else {
            SupportPolygon::hull(points)
        }
    }

    /// The polygon's corners, counter-clockwise (fewer than three when fewer feet are down).
    pub fn points(&self) -> &[Vector2<f32>] {
        &self.points[..self.len.min(4)]
    }

    /// Signed distance from `p` to the polygon's nearest edge: positive inside. With fewer than
    /// three corners the polygon has no inside: the result is minus the distance to the segment
    /// or point; with none it is `f32::MIN`.
    pub fn margin(&self, p: &Vector2<f32>) -> f32 {
        match self.points() {
            [] => f32::MIN,
            [a] => -norm(&(p - a)),
            [a, b] => -distance_to_segment(p, a, b),
            corners => {
                // The nearest edge by the signed square of the distance (monotone in the
                // distance), so only the winner needs a square root.
                let mut best = f32::MAX;
                for (i, a) in corners.iter().enumerate() {
                    let b = &corners[(i + 1) % corners.len()];
                    let edge = b - a;
                    let length2 = edge.norm_squared();
                    if length2 > 0.0 {
                        let c = edge.perp(&(p - a));
                        best = best.min(libm::copysignf(c * c / length2, c));
                    }
                }
                libm::copysignf(sqrtf(libm::fabsf(best)), best)
            }
        }
    }
}

fn cross(o: &Vector2<f32>, a: &Vector2<f32>, b: &Vector2<f32>) -> f32 {
    (a - o).perp(&(b - o))
}

fn distance_to_segment(p: &Vector2<f32>, a: &Vector2<f32>, b: &Vector2<f32>) -> f32 {
    norm(&(p - closest_on_segment(p, a, b)))
}

/// The point of segment `a`–`b` closest to `p`.
pub fn closest_on_segment(p: &Vector2<f32>, a: &Vector2<f32>, b: &Vector2<f32>) -> Vector2<f32> {
    let ab = b - a;
    let l2 = ab.norm_squared();
    if l2 <= 0.0 {
        return *a;
    }
    a + ab * ((p - a).dot(&ab) / l2).clamp(0.0, 1.0)
}

/// The COM of the robot in the body frame, from the legs' joint points.
pub fn center_of_mass(mass: &MassModel, legs: &[LegPoints; 4]) -> Vector3<f32> {
    let body = Vector3::from(mass.body_com_m);
    let mut sum = body * mass.body_kg;
    for leg in legs {
        sum += (leg.coax + leg.femur) * (0.5 * mass.coax_kg);
        sum += (leg.femur + leg.tibia) * (0.5 * mass.femur_kg);
        sum += (leg.tibia + leg.foot) * (0.5 * mass.tibia_kg);
    }
    let total = mass.total_kg();
    if total > 0.0 { sum / total } else { body }
}

/// How much of a horizontal body shift reaches the COM relative to the feet on the ground.
///
/// When the body moves by `s` over fixed feet, the body and coax links move by `s`; the femur's
/// midpoint by about ¾·s and the tibia's by about ¼·s. Compensation divides by this gain.
pub fn shift_gain(mass: &MassModel) -> f32 {
    let total = mass.total_kg();
    if total <= 0.0 {
        return 1.0;
    }
    let moving = mass.body_kg + 4.0 * (mass.coax_kg + 0.75 * mass.femur_kg + 0.25 * mass.tibia_kg);
    (moving / total).clamp(0.1, 1.0)
}

/// The point of triangle `t` inset by `inset` that lies closest to `p`; the incentre when the
/// triangle is too small for the inset.
pub fn closest_safe_point(t: &[Vector2<f32>; 3], inset: f32, p: &Vector2<f32>) -> Vector2<f32> {
    let [a, b, c] = t;
    let (la, lb, lc) = (norm(&(b - c)), norm(&(c - a)), norm(&(a - b)));
    let perimeter = la + lb + lc;
    if perimeter <= 0.0 {
        return *a;
    }
    let incentre = (a * la + b * lb + c * lc) / perimeter;
    let area2 = libm::fabsf((b - a).perp(&(c - a)));
    let inradius = area2 / perimeter;
    if inradius <= inset {
        return incentre;
    }
    let k = (inradius - inset) / inradius;
    let shrink = |v: &Vector2<f32>| incentre + (v - incentre) * k;
    let (a, b, c) = (shrink(a), shrink(b), shrink(c));
    // Inside (either orientation)?
    let d1 = (b - a).perp(&(p - a));
    let d2 = (c - b).perp(&(p - b));
    let d3 = (a - c).perp(&(p - c));
    let has_neg = d1 < 0.0 || d2 < 0.0 || d3 < 0.0;
    let has_pos = d1 > 0.0 || d2 > 0.0 || d3 > 0.0;
    if !(has_neg && has_pos) {
        return *p;
    }
    let mut best = closest_on_segment(p, &a, &b);
    for q in [closest_on_segment(p, &b, &c), closest_on_segment(p, &c, &a)] {
        if (q - p).norm_squared() < (best - p).norm_squared() {
            best = q;
        }
    }
    best
}

/// The four feet of a hand-over from `from`'s swing to `to`'s: `a` and `b` stay down through
/// both swings, `c` (`to`) while `from` swings, `d` (`from`) while `to` swings; `side_c` and
/// `side_d` tell which side of a–b each lies on (the sign of a cross product).
struct HandoverFeet {
    a: Vector2<f32>,
    b: Vector2<f32>,
    c: Vector2<f32>,
    d: Vector2<f32>,
    side_c: f32,
    side_d: f32,
}

impl HandoverFeet {
    fn of(ground: &[Vector2<f32>; 4], from: LegId, to: LegId) -> HandoverFeet {
        let mut shared = [Vector2::zeros(); 2];
        for (slot, leg) in shared
            .iter_mut()
            .zip(LegId::ALL.iter().filter(|leg| **leg != from && **leg != to))
        {
            *slot = ground[leg.index()];
        }
        let [a, b] = shared;
        let (c, d) = (ground[to.index()], ground[from.index()]);
        let ab = b - a;
        HandoverFeet {
            a,
            b,
            c,
            d,
            side_c: ab.perp(&(c - a)),
            side_d: ab.perp(&(d - a)),
        }
    }

    /// The two triangles share a region, not only the diagonal a–b.
    fn overlap(&self) -> bool {
        self.side_c * self.side_d > 0.0
    }

    /// [`handover_point`] of these feet.
    fn point(&self, inset: f32, near: &Vector2<f32>) -> Vector2<f32> {
        let HandoverFeet { a, b, c, d, .. } = self;
        if !self.overlap() {
            return closest_on_segment(near, a, b);
        }
        // The crossing of the quadrilateral's diagonals: a–c with b–d, or a–d with b–c,
        // whichever pair of segments really crosses.
        match segment_crossing(a, c, b, d).or_else(|| segment_crossing(a, d, b, c)) {
            Some(x) => closest_safe_point(&[*a, *b, x], inset, near),
            None => closest_on_segment(near, a, b),
        }
    }
}

/// A point in both support triangles of a hand-over from `from`'s swing to `to`'s, closest to
/// `near`: on the diagonal the two triangles share when `from` and `to` are diagonal to each
/// other, else inside the triangle of the two shared feet and the diagonals' crossing.
pub(crate) fn handover_point(
    ground: &[Vector2<f32>; 4],
    from: LegId,
    to: LegId,
    inset: f32,
    near: &Vector2<f32>,
) -> Vector2<f32> {
    HandoverFeet::of(ground, from, to).point(inset, near)
}

/// Where segments p0–p1 and q0–q1 cross, if they do.
fn segment_crossing(
    p0: &Vector2<f32>,
    p1: &Vector2<f32>,
    q0: &Vector2<f32>,
    q1: &Vector2<f32>,
) -> Option<Vector2<f32>> {
    let (r, q) = (p1 - p0, q1 - q0);
    let denom = r.perp(&q);
    if libm::fabsf(denom) < 1e-9 {
        return None;
    }
    let t = (q0 - p0).perp(&q) / denom;
    let u = (q0 - p0).perp(&r) / denom;
    ((0.0..=1.0).contains(&t) && (0.0..=1.0).contains(&u)).then(|| p0 + r * t)
}

/// Where the COM passes from one swing's support triangle to the next's
/// ([`crate::GaitTiming::Servo`]'s COM path).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Handover {
    /// Both triangles hold this point with the inset: the COM may rest there.
    Shared(Vector2<f32>),
    /// The triangles share only a diagonal: the first swing ends with the COM at `exit`, the
    /// next begins with it at `entry`, either side of the diagonal; it crosses in the four-foot
    /// phase between.
    Across {
        /// Inside the first swing's triangle.
        exit: Vector2<f32>,
        /// Inside the next swing's triangle.
        entry: Vector2<f32>,
    },
}

/// The hand-over from `from`'s swing to `to`'s with the feet on the ground at `ground`: the
/// point of [`handover_point`] when both triangles hold one with `inset`, else the point of the
/// shared diagonal nearest `near`, moved `crossing` to either side.
pub(crate) fn handover(
    ground: &[Vector2<f32>; 4],
    from: LegId,
    to: LegId,
    inset: f32,
    crossing: f32,
    near: &Vector2<f32>,
) -> Handover {
    let feet = HandoverFeet::of(ground, from, to);
    if feet.overlap() {
        return Handover::Shared(feet.point(inset, near));
    }
    let ab = feet.b - feet.a;
    let p = closest_on_segment(near, &feet.a, &feet.b);
    let length = crate::fpu::norm(&ab).max(1e-9);
    // The unit normal of a–b on c's side: c stays down while `from` swings.
    let normal = Vector2::new(-ab.y, ab.x) * (libm::copysignf(1.0, feet.side_c) / length);
    Handover::Across {
        exit: p + normal * crossing,
        entry: p - normal * crossing,
    }
}

/// 3t² − 2t³ on `[0, 1]`: continuous position and velocity at both ends.
pub fn smoothstep(t: f32) -> f32 {
    let t = t.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f32, y: f32) -> Vector2<f32> {
        Vector2::new(x, y)
    }

    #[test]
    fn margin_of_a_square() {
        let sq = SupportPolygon::hull(&[v(1.0, 1.0), v(-1.0, 1.0), v(-1.0, -1.0), v(1.0, -1.0)]);
        assert_eq!(sq.points().len(), 4);
        assert!((sq.margin(&v(0.0, 0.0)) - 1.0).abs() < 1e-6);
        assert!((sq.margin(&v(0.5, 0.0)) - 0.5).abs() < 1e-6);
        assert!((sq.margin(&v(2.0, 0.0)) + 1.0).abs() < 1e-6);
    }

    #[test]
    fn margin_of_a_triangle_in_any_input_order() {
        let t = SupportPolygon::hull(&[v(0.0, 0.0), v(0.0, 2.0), v(2.0, 0.0)]);
        assert_eq!(t.points().len(), 3);
        assert!((t.margin(&v(0.5, 0.5)) - 0.5).abs() < 1e-6);
        assert!(t.margin(&v(1.5, 1.5)) < 0.0);
    }

    #[test]
    fn degenerate_polygons_have_negative_margins() {
        let two = SupportPolygon::hull(&[v(1.0, 1.0), v(-1.0, -1.0)]);
        assert_eq!(two.margin(&v(0.0, 0.0)), 0.0);
        assert!((two.margin(&v(1.0, -1.0)) + 2f32.sqrt()).abs() < 1e-6);
        let one = SupportPolygon::hull(&[v(0.0, 0.0)]);
        assert!((one.margin(&v(0.0, 3.0)) + 3.0).abs() < 1e-6);
        assert_eq!(SupportPolygon::hull(&[]).margin(&v(0.0, 0.0)), f32::MIN);
        let line = SupportPolygon::hull(&[v(0.0, 0.0), v(1.0, 0.0), v(2.0, 0.0)]);
        assert!(line.margin(&v(1.0, 0.5)) <= 0.0);
    }

    #[test]
    fn safe_point_keeps_the_inset() {
        let t = [v(0.0, 0.0), v(0.3, 0.0), v(0.0, 0.3)];
        let poly = SupportPolygon::hull(&t);
        for p in [v(-1.0, -1.0), v(0.05, 0.05), v(1.0, 1.0), v(0.15, -0.2)] {
            let q = closest_safe_point(&t, 0.02, &p);
            assert!(poly.margin(&q) >= 0.02 - 1e-5, "{p:?} -> {q:?}");
        }
        assert_eq!(closest_safe_point(&t, 0.02, &v(0.05, 0.05)), v(0.05, 0.05));
    }

    #[test]
    fn ordered_corners_match_the_hull() {
        let quad = [v(1.0, 1.0), v(-1.0, 1.2), v(-1.1, -1.0), v(0.9, -1.0)];
        let tri = [quad[0], quad[2], quad[3]];
        for points in [&quad[..], &tri[..]] {
            let (a, b) = (
                SupportPolygon::from_ccw(points),
                SupportPolygon::hull(points),
            );
            assert_eq!(a.points().len(), b.points().len());
            for p in [v(0.0, 0.0), v(0.5, -0.3), v(2.0, 2.0), v(-0.9, 0.9)] {
                assert!((a.margin(&p) - b.margin(&p)).abs() < 1e-6);
            }
        }
        // Clockwise or crossed input falls back to the hull.
        let cw = [quad[3], quad[2], quad[1], quad[0]];
        assert_eq!(SupportPolygon::from_ccw(&cw).points().len(), 4);
        assert!((SupportPolygon::from_ccw(&cw).margin(&v(0.0, 0.0)) - 0.95).abs() < 0.06);
    }

    #[test]
    fn smoothstep_ends() {
        assert_eq!(smoothstep(0.0), 0.0);
        assert_eq!(smoothstep(1.0), 1.0);
        assert_eq!(smoothstep(0.5), 0.5);
    }
}
