//! Scene building: the body state → line and point [`Batches`] in world coordinates. Pure code,
//! no GPU: the renderer draws what this returns and knows nothing of robots.
//!
//! Drawn: the ground grid (following the robot), the body outline and its frame axes, every
//! leg's coax, femur and tibia segments with their joints (clamped joints in red), the feet
//! (stance green, swing yellow) and their trails, the support polygon, the COM and its ground
//! projection.

use crate::render::batch::{Batches, Rgba};
use quadwalk_core::{Isometry3, LegId, LegPoints, TickOutput, Vector2, Vector3};
use std::collections::VecDeque;

/// The palette.
pub mod color {
    use super::Rgba;
    /// Clear colour.
    pub const BACKGROUND: Rgba = [0.10, 0.11, 0.13, 1.0];
    /// Minor grid lines.
    pub const GRID: Rgba = [0.20, 0.22, 0.25, 1.0];
    /// Major grid lines (every 0.5 m).
    pub const GRID_MAJOR: Rgba = [0.30, 0.32, 0.36, 1.0];
    /// Body outline.
    pub const BODY: Rgba = [0.85, 0.86, 0.90, 1.0];
    /// Body frame +x.
    pub const AXIS_X: Rgba = [0.95, 0.25, 0.25, 1.0];
    /// Body frame +y.
    pub const AXIS_Y: Rgba = [0.30, 0.90, 0.30, 1.0];
    /// Body frame +z.
    pub const AXIS_Z: Rgba = [0.30, 0.50, 1.00, 1.0];
    /// Left legs.
    pub const LEG_LEFT: Rgba = [1.00, 0.60, 0.15, 1.0];
    /// Right legs.
    pub const LEG_RIGHT: Rgba = [0.20, 0.75, 1.00, 1.0];
    /// Joints within limits.
    pub const JOINT: Rgba = [1.00, 1.00, 1.00, 1.0];
    /// Joints clamped to a servo limit.
    pub const JOINT_CLAMPED: Rgba = [1.00, 0.10, 0.10, 1.0];
    /// Feet in stance.
    pub const FOOT_STANCE: Rgba = [0.30, 0.95, 0.40, 1.0];
    /// Feet in swing.
    pub const FOOT_SWING: Rgba = [1.00, 0.90, 0.20, 1.0];
    /// Support polygon.
    pub const SUPPORT: Rgba = [0.30, 0.95, 0.40, 1.0];
    /// Centre of mass and its projection.
    pub const COM: Rgba = [1.00, 0.25, 0.90, 1.0];
    /// The ground's force on a foot, on the physics.
    pub const FORCE: Rgba = [1.00, 0.35, 0.20, 1.0];
}

/// Joint point diameter, pixels.
pub const JOINT_PX: f32 = 9.0;
/// Clamped joint point diameter, pixels.
pub const JOINT_CLAMPED_PX: f32 = 13.0;
/// Leg segment width, pixels.
pub const LEG_PX: f32 = 4.0;

/// What the scene needs of one moment of the body: from a [`TickOutput`] live, or from a log.
#[derive(Clone, Debug, PartialEq)]
pub struct BodyView {
    /// `world → base_link`.
    pub world_from_body: Isometry3<f32>,
    /// `world → footprint` (odometry only).
    pub world_from_footprint: Isometry3<f32>,
    /// Every leg's joint points, body frame.
    pub legs: [LegPoints; 4],
    /// Which feet are in stance.
    pub stance: [bool; 4],
    /// Which joints are clamped, `[leg][coax, femur, tibia]`.
    pub clamped: [[bool; 3]; 4],
    /// Centre of mass, body frame.
    pub com_m: Vector3<f32>,
    /// Support polygon corners, footprint frame.
    pub support: Vec<Vector2<f32>>,
}

impl From<&TickOutput> for BodyView {
    fn from(out: &TickOutput) -> Self {
        BodyView {
            world_from_body: out.world_from_body,
            world_from_footprint: out.world_from_footprint,
            legs: out.legs,
            stance: out.feet.map(|f| f.stance),
            clamped: out.joints.map(|leg| leg.map(|j| j.clamp.is_clamped())),
            com_m: out.com_m,
            support: out.support.points().to_vec(),
        }
    }
}

impl BodyView {
    /// A body-frame point in the world.
    pub fn world(&self, p: &Vector3<f32>) -> Vector3<f32> {
        self.world_from_body.transform_point(&(*p).into()).coords
    }

    /// A footprint-frame ground point in the world.
    pub fn ground(&self, p: &Vector2<f32>) -> Vector3<f32> {
        self.world_from_footprint
            .transform_point(&Vector3::new(p.x, p.y, 0.0).into())
            .coords
    }

    /// Every joint point in the world with the colour it is drawn in: `[leg][coax, femur,
    /// tibia]` (the foot is not a joint).
    pub fn joints_in_world(&self) -> [[(Vector3<f32>, Rgba); 3]; 4] {
        let mut out = [[(Vector3::zeros(), color::JOINT); 3]; 4];
        for (i, leg) in self.legs.iter().enumerate() {
            for (j, p) in [leg.coax, leg.femur, leg.tibia].iter().enumerate() {
                let c = if self.clamped[i][j] {
                    color::JOINT_CLAMPED
                } else {
                    color::JOINT
                };
                out[i][j] = (self.world(p), c);
            }
        }
        out
    }
}

/// The last few seconds of each foot's path in the world.
#[derive(Clone, Debug, Default)]
pub struct Trails {
    feet: [VecDeque<Vector3<f32>>; 4],
    capacity: usize,
}

impl Trails {
    /// Trails of at most `capacity` points each.
    pub fn new(capacity: usize) -> Trails {
        Trails {
            feet: Default::default(),
            capacity,
        }
    }

    /// Appends the feet of `view` (skipping points closer than 2 mm to the last one).
    pub fn push(&mut self, view: &BodyView) {
        for (trail, leg) in self.feet.iter_mut().zip(&view.legs) {
            let p = view.world(&leg.foot);
            if trail.back().is_some_and(|q| (q - p).norm() < 0.002) {
                continue;
            }
            if trail.len() >= self.capacity {
                trail.pop_front();
            }
            trail.push_back(p);
        }
    }

    /// Forgets every trail (after a seek in a replay).
    pub fn clear(&mut self) {
        for t in &mut self.feet {
            t.clear();
        }
    }

    /// One leg's trail, oldest first.
    pub fn trail(&self, leg: LegId) -> impl Iterator<Item = &Vector3<f32>> {
        self.feet[leg.index()].iter()
    }

    /// Number of points in one leg's trail.
    pub fn len(&self, leg: LegId) -> usize {
        self.feet[leg.index()].len()
    }
}

/// Scene toggles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SceneOptions {
    /// Grid spacing, metres.
    pub grid_step_m: f32,
    /// Grid half-extent, metres.
    pub grid_half_m: f32,
    /// Draw the foot trails.
    pub trails: bool,
    /// Draw the commanded robot as a ghost (dim, thin): the true one is drawn over it.
    pub ghost: bool,
}

impl Default for SceneOptions {
    fn default() -> Self {
        SceneOptions {
            grid_step_m: 0.1,
            grid_half_m: 1.5,
            trails: true,
            ghost: false,
        }
    }
}

fn arr(v: &Vector3<f32>) -> [f32; 3] {
    [v.x, v.y, v.z]
}

fn dim(c: Rgba, f: f32) -> Rgba {
    [c[0] * f, c[1] * f, c[2] * f, c[3]]
}

/// The colour of a leg's segments.
pub fn leg_color(leg: LegId) -> Rgba {
    if leg.is_right() {
        color::LEG_RIGHT
    } else {
        color::LEG_LEFT
    }
}

/// Builds the frame's batches into `out` (cleared first).
pub fn build(view: &BodyView, trails: &Trails, options: &SceneOptions, out: &mut Batches) {
    out.clear();
    grid(view, options, out);

    // The commanded robot: drawn dim and thin as a ghost under a true one.
    let (leg_px, g) = if options.ghost {
        (2.0, GHOST_DIM)
    } else {
        (LEG_PX, 1.0)
    };
    outline(
        &view.world_from_body,
        |leg| view.world(&view.legs[leg.index()].coax),
        g,
        out,
    );

    // Trails under the legs.
    if options.trails {
        for leg in LegId::ALL {
            let points: Vec<[f32; 3]> = trails.trail(leg).map(arr).collect();
            out.polyline(&points, false, 1.5, dim(leg_color(leg), 0.6));
        }
    }

    // Support polygon, slightly above the ground so it wins over the grid.
    let lift = Vector3::new(0.0, 0.0, 0.001);
    let support: Vec<[f32; 3]> = view
        .support
        .iter()
        .map(|p| arr(&(view.ground(p) + lift)))
        .collect();
    out.polyline(&support, true, 2.5, dim(color::SUPPORT, g));

    // Legs and joints.
    for leg in LegId::ALL {
        let i = leg.index();
        let p = &view.legs[i];
        let chain = [p.coax, p.femur, p.tibia, p.foot].map(|q| arr(&view.world(&q)));
        out.polyline(&chain, false, leg_px, dim(leg_color(leg), g));
        let foot = if view.stance[i] {
            color::FOOT_STANCE
        } else {
            color::FOOT_SWING
        };
        out.point(chain[3], 10.0, dim(foot, g));
    }
    for leg in view.joints_in_world() {
        for (p, c) in leg {
            let size = if c == color::JOINT_CLAMPED {
                JOINT_CLAMPED_PX
            } else {
                JOINT_PX
            };
            out.point(arr(&p), size, dim(c, g));
        }
    }

    // Centre of mass, its ground projection and the plumb line between them.
    let com = view.world(&view.com_m);
    let com_ground = Vector3::new(com.x, com.y, 0.001);
    out.line(arr(&com), arr(&com_ground), 1.5, dim(color::COM, 0.7 * g));
    out.point(arr(&com), 12.0, dim(color::COM, g));
    out.point(arr(&com_ground), 8.0, dim(color::COM, 0.8 * g));
}

/// The body's outline through the four coax points (`coax`: a leg's, in the world) and its
/// frame's axes.
fn outline(
    world_from_body: &Isometry3<f32>,
    coax: impl Fn(LegId) -> Vector3<f32>,
    brightness: f32,
    out: &mut Batches,
) {
    let corners = [
        LegId::LeftFront,
        LegId::RightFront,
        LegId::RightRear,
        LegId::LeftRear,
    ]
    .map(|leg| arr(&coax(leg)));
    out.polyline(&corners, true, 3.0, dim(color::BODY, brightness));
    let origin = world_from_body.translation.vector;
    for (axis, c) in [
        (Vector3::x(), color::AXIS_X),
        (Vector3::y(), color::AXIS_Y),
        (Vector3::z(), color::AXIS_Z),
    ] {
        let tip = world_from_body
            .transform_point(&(axis * 0.08).into())
            .coords;
        out.line(arr(&origin), arr(&tip), 3.0, dim(c, brightness));
    }
}

/// How bright the commanded robot is drawn under the true one.
pub const GHOST_DIM: f32 = 0.4;

/// An arrow's length per newton of the ground's force on a foot, metres (a foot carrying a
/// quarter of the 1.39 kg robot's weight, 3.4 N: 34 mm).
pub const ARROW_M_PER_N: f32 = 0.01;

/// The robot as the physics has it, drawn over the commanded one.
#[derive(Clone, Debug, PartialEq)]
pub struct TrueBody {
    /// `world → base_link`.
    pub world_from_body: Isometry3<f32>,
    /// Each leg's coax, femur and tibia joint and its foot, world frame, `[leg][point]`.
    pub legs: [[Vector3<f32>; 4]; 4],
    /// Each foot's contact point and the ground's force on it, N (zero when off).
    pub contacts: [(Vector3<f32>, Vector3<f32>); 4],
    /// The centre of mass, world frame.
    pub com: Vector3<f32>,
    /// The true support polygon: the convex hull of the feet on the ground, counter-clockwise,
    /// at their contact points, world frame (fewer than three corners with fewer feet down).
    pub support: Vec<Vector3<f32>>,
}

/// Draws the true robot into `out` (after [`build`] with [`SceneOptions::ghost`]): the body's
/// outline and axes, the legs at full width, the feet, the contact forces as arrows, the true
/// support polygon and the centre of mass with its plumb line.
pub fn true_body(body: &TrueBody, out: &mut Batches) {
    outline(
        &body.world_from_body,
        |leg| body.legs[leg.index()][0],
        1.0,
        out,
    );
    for leg in LegId::ALL {
        let chain = body.legs[leg.index()].map(|p| arr(&p));
        out.polyline(&chain, false, LEG_PX, leg_color(leg));
        for p in &chain[..3] {
            out.point(*p, JOINT_PX, color::JOINT);
        }
        let (point, force) = body.contacts[leg.index()];
        let on = force.norm() > 0.0;
        out.point(
            chain[3],
            10.0,
            if on {
                color::FOOT_STANCE
            } else {
                color::FOOT_SWING
            },
        );
        if on {
            out.line(
                arr(&point),
                arr(&(point + force * ARROW_M_PER_N)),
                3.0,
                color::FORCE,
            );
        }
    }
    let lift = Vector3::new(0.0, 0.0, 0.001);
    let support: Vec<[f32; 3]> = body.support.iter().map(|p| arr(&(p + lift))).collect();
    out.polyline(&support, true, 2.5, color::SUPPORT);
    let ground = Vector3::new(body.com.x, body.com.y, 0.001);
    out.line(arr(&body.com), arr(&ground), 1.5, dim(color::COM, 0.7));
    out.point(arr(&body.com), 12.0, color::COM);
}

fn grid(view: &BodyView, options: &SceneOptions, out: &mut Batches) {
    let step = options.grid_step_m.max(0.01);
    let n = (options.grid_half_m / step).ceil() as i32;
    // Centred under the body (a replayed tick has no footprint frame of its own).
    let centre = view.world_from_body.translation.vector;
    // Snap to the grid so lines stay put in the world while the grid follows the robot.
    let cx = (centre.x / step).round() * step;
    let cy = (centre.y / step).round() * step;
    let half = n as f32 * step;
    let major_every = (0.5 / step).round().max(1.0) as i32;
    for k in -n..=n {
        let off = k as f32 * step;
        let major = ((cx / step).round() as i32 + k).rem_euclid(major_every) == 0;
        let c = if major {
            color::GRID_MAJOR
        } else {
            color::GRID
        };
        out.line(
            [cx + off, cy - half, 0.0],
            [cx + off, cy + half, 0.0],
            1.0,
            c,
        );
        let major = ((cy / step).round() as i32 + k).rem_euclid(major_every) == 0;
        let c = if major {
            color::GRID_MAJOR
        } else {
            color::GRID
        };
        out.line(
            [cx - half, cy + off, 0.0],
            [cx + half, cy + off, 0.0],
            1.0,
            c,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use quadwalk_core::{Body, Command, RobotConfig, Steering};

    fn standing() -> TickOutput {
        let mut body = Body::new(RobotConfig::SEED).unwrap();
        body.tick(0.01, &Command::STAND)
    }

    #[test]
    fn every_joint_and_foot_is_a_point_in_the_world() {
        let out = standing();
        let view = BodyView::from(&out);
        let mut b = Batches::default();
        build(&view, &Trails::new(10), &SceneOptions::default(), &mut b);
        // 12 joints + 4 feet + COM and its projection.
        assert_eq!(b.points.len(), 18);
        for leg in LegId::ALL {
            let foot = view.world(&out.legs[leg.index()].foot);
            assert!(
                b.points.iter().any(|p| p.position == arr(&foot)),
                "{leg:?} foot"
            );
            // Standing: every foot is on the ground.
            assert!(foot.z.abs() < 2e-3, "{leg:?} {foot:?}");
        }
    }

    #[test]
    fn legs_are_coloured_by_side_and_segments_join() {
        let view = BodyView::from(&standing());
        let mut b = Batches::default();
        build(&view, &Trails::new(10), &SceneOptions::default(), &mut b);
        let legs: Vec<_> = b.lines.iter().filter(|l| l.width_px == LEG_PX).collect();
        assert_eq!(legs.len(), 12);
        for leg in LegId::ALL {
            let segs: Vec<_> = legs.iter().filter(|l| l.color == leg_color(leg)).collect();
            assert_eq!(segs.len(), 6, "two legs per side, three segments each");
        }
        for w in legs.chunks(3) {
            assert_eq!(w[0].b, w[1].a);
            assert_eq!(w[1].b, w[2].a);
        }
    }

    #[test]
    fn clamped_joints_are_red_and_larger() {
        let mut view = BodyView::from(&standing());
        view.clamped[2][1] = true;
        let mut b = Batches::default();
        build(&view, &Trails::new(10), &SceneOptions::default(), &mut b);
        let red: Vec<_> = b
            .points
            .iter()
            .filter(|p| p.color == color::JOINT_CLAMPED)
            .collect();
        assert_eq!(red.len(), 1);
        assert_eq!(red[0].size_px, JOINT_CLAMPED_PX);
        assert_eq!(red[0].position, arr(&view.world(&view.legs[2].femur)));
    }

    #[test]
    fn support_polygon_is_closed_on_the_ground_and_com_projects_down() {
        let view = BodyView::from(&standing());
        let mut b = Batches::default();
        build(&view, &Trails::new(10), &SceneOptions::default(), &mut b);
        let support: Vec<_> = b
            .lines
            .iter()
            .filter(|l| l.color == color::SUPPORT)
            .collect();
        assert_eq!(support.len(), 4);
        assert!(support.iter().all(|l| l.a[2] < 0.01 && l.b[2] < 0.01));
        let com = view.world(&view.com_m);
        assert!(b.points.iter().any(|p| p.position == [com.x, com.y, 0.001]));
    }

    #[test]
    fn the_grid_follows_the_robot_snapped_to_its_spacing() {
        let mut view = BodyView::from(&standing());
        view.world_from_body.translation.vector = Vector3::new(1.234, -0.51, 0.17);
        let options = SceneOptions::default();
        let mut b = Batches::default();
        grid(&view, &options, &mut b);
        assert_eq!(b.lines.len(), 2 * 31);
        let xs: Vec<f32> = b.lines.iter().step_by(2).map(|l| l.a[0]).collect();
        assert!(xs.iter().any(|x| (x - 1.2).abs() < 1e-4));
        assert!(
            xs.iter()
                .all(|x| ((x / 0.1) - (x / 0.1).round()).abs() < 1e-3)
        );
    }

    #[test]
    fn trails_follow_walking_feet_and_are_bounded() {
        let mut body = Body::new(RobotConfig::SEED).unwrap();
        let walk = Command {
            steering: Steering {
                forward: 1.0,
                ..Steering::STAND
            },
            ..Command::STAND
        };
        let mut trails = Trails::new(50);
        for _ in 0..600 {
            let out = body.tick(0.01, &walk);
            trails.push(&BodyView::from(&out));
        }
        for leg in LegId::ALL {
            assert!(trails.len(leg) > 10 && trails.len(leg) <= 50, "{leg:?}");
        }
        let last = trails.trail(LegId::LeftFront).last().copied().unwrap();
        assert!(last.x > 0.1, "the robot walked forward: {last:?}");
        trails.clear();
        assert_eq!(trails.len(LegId::LeftFront), 0);
    }
}
