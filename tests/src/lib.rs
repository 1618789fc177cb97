//! Shared fixtures of the workspace tests.
//!
//! - [`seed`]: the seed simulator's reference data (`data/seed/*.json`) and the conversions from
//!   its millimetres, degrees and leg frame into quadwalk's SI body frame. Per docs/design.md §2 these
//!   conversions exist only in the tests.
//! - [`body`]: small helpers for driving a [`Body`]: commands, the neutral (standing) foot
//!   points, joint-limit checks and a visitor over every `f32` of a [`TickOutput`].
//! - [`fingerprint`]: an FNV-1a hash over a tick's exact bits, for the snapshot test.
#![allow(
    clippy::expect_used,
    clippy::unwrap_used,
    reason = "test fixtures: a file that fails to load is a failing test"
)]

use std::path::PathBuf;

pub use quadwalk_core::{
    Body, BodyState, Command, Gait, Joint, LegId, Mode, RobotConfig, Steering, TickOutput, Vector2,
    Vector3,
};

/// The test crate's data folder (`tests/data`).
pub fn data_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data")
}

/// The seed's reference data and the conversions from its conventions.
///
/// The seed works in millimetres and degrees, in a leg frame whose origin is the femur axis of the
/// zero pose, with +x forward, +y down and +z outward (for the IK file) or +z left (for the
/// step-curve file). quadwalk's body frame is REP-103: metres, +x forward, +y left, +z up.
pub mod seed {
    use super::data_dir;
    use quadwalk_core::{Geometry, Joint, LegId, Vector3};
    use serde::Deserialize;
    use std::collections::BTreeMap;

    /// The seed's `myconfig` numbers as the reference files record them (millimetres, grams).
    #[derive(Clone, Debug, Deserialize)]
    #[allow(missing_docs)]
    pub struct Robot {
        #[serde(rename = "COAX_SIZE")]
        pub coax_size: f64,
        #[serde(rename = "FEMUR_SIZE")]
        pub femur_size: f64,
        #[serde(rename = "TIBIA_SIZE")]
        pub tibia_size: f64,
        #[serde(rename = "BODY_LENGTH")]
        pub body_length: f64,
        #[serde(rename = "BODY_WIDTH")]
        pub body_width: f64,
        #[serde(rename = "STEP_SIZE")]
        pub step_size: f64,
        #[serde(rename = "STEP_STANCE_TIME_PERCENTAGE")]
        pub stance_fraction: f64,
        #[serde(rename = "STEP_SWING_HEIGHT_FRONT")]
        pub swing_height_front: f64,
        #[serde(rename = "STEP_SWING_HEIGHT_REAR")]
        pub swing_height_rear: f64,
        #[serde(rename = "WALK_POSITION_FRONT_X")]
        pub walk_front_x: f64,
        #[serde(rename = "WALK_POSITION_REAR_X")]
        pub walk_rear_x: f64,
        #[serde(rename = "WALK_POSITION_FRONT_Y")]
        pub walk_front_y: f64,
        #[serde(rename = "WALK_POSITION_REAR_Y")]
        pub walk_rear_y: f64,
        #[serde(rename = "COM_X_OFFSET")]
        pub com_x_offset: f64,
        #[serde(rename = "COM_WEIGHT")]
        pub com_weight: f64,
        #[serde(rename = "MAX_TURN_RADIUS")]
        pub max_turn_radius: f64,
    }

    /// `seed-ik-left-front.json`: the seed's `IKSolver` over a grid of left-front foot targets.
    #[derive(Clone, Debug, Deserialize)]
    pub struct IkFile {
        /// The robot the data was made with.
        pub robot: Robot,
        /// Every reachable grid point with its raw servo degrees.
        pub results: Vec<IkPoint>,
        /// The grid points where the seed crashed (out of reach).
        pub unreachable: Vec<IkUnreachable>,
    }

    /// One reachable grid point: a target in the seed's leg frame (mm) and the servo degrees the
    /// seed computed for it, before clamping.
    #[derive(Clone, Debug, Deserialize)]
    #[allow(missing_docs)]
    pub struct IkPoint {
        pub x: f64,
        pub y: f64,
        pub z: f64,
        pub coax_degree: f64,
        pub femur_degree: f64,
        pub tibia_degree: f64,
    }

    impl IkPoint {
        /// The target, seed leg frame, millimetres.
        pub fn target_mm(&self) -> [f64; 3] {
            [self.x, self.y, self.z]
        }

        /// The seed's servo degrees of one joint.
        pub fn degrees(&self, joint: Joint) -> f64 {
            match joint {
                Joint::Coax => self.coax_degree,
                Joint::Femur => self.femur_degree,
                Joint::Tibia => self.tibia_degree,
            }
        }
    }

    /// A grid point the seed could not solve.
    #[derive(Clone, Debug, Deserialize)]
    #[allow(missing_docs)]
    pub struct IkUnreachable {
        pub x: f64,
        pub y: f64,
        pub z: f64,
        pub error: String,
    }

    impl IkUnreachable {
        /// The target, seed leg frame, millimetres.
        pub fn target_mm(&self) -> [f64; 3] {
            [self.x, self.y, self.z]
        }
    }

    /// `seed-step-curve-straight.json`: the seed's `step_curve` for straight walking.
    #[derive(Clone, Debug, Deserialize)]
    pub struct StepCurveFile {
        /// The robot the data was made with.
        pub robot: Robot,
        /// One case per steering input.
        pub cases: Vec<StepCase>,
    }

    /// One straight-walking case: steering `x` (forward) and `z` (left) in −1..1, and the paw's
    /// offset from its standing point at each sampled cycle percentage, per leg (`"LF"`, …).
    #[derive(Clone, Debug, Deserialize)]
    #[allow(missing_docs)]
    pub struct StepCase {
        pub x: f64,
        pub z: f64,
        pub legs: BTreeMap<String, Vec<StepSample>>,
    }

    impl StepCase {
        /// The samples of every leg, with the leg they belong to.
        pub fn samples(&self) -> impl Iterator<Item = (LegId, &StepSample)> {
            self.legs.iter().flat_map(|(name, samples)| {
                let leg = leg_from_name(name);
                samples.iter().map(move |s| (leg, s))
            })
        }
    }

    /// One sample of the step curve: cycle percentage 0..=1 and the paw's delta (mm, seed axes:
    /// +x forward, +y down, +z left).
    #[derive(Clone, Debug, Deserialize)]
    #[allow(missing_docs)]
    pub struct StepSample {
        pub percentage: f64,
        pub delta: [f64; 3],
    }

    fn read(name: &str) -> String {
        let path = data_dir().join("seed").join(name);
        std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("reading {}: {e}", path.display()))
    }

    /// Loads `seed-ik-left-front.json`.
    pub fn load_ik() -> IkFile {
        serde_json::from_str(&read("seed-ik-left-front.json")).expect("seed IK file parses")
    }

    /// Loads `seed-step-curve-straight.json`.
    pub fn load_step_curve() -> StepCurveFile {
        serde_json::from_str(&read("seed-step-curve-straight.json"))
            .expect("seed step-curve file parses")
    }

    /// The leg with the seed's upper-case short name (`"LF"`, `"RF"`, `"LR"`, `"RR"`).
    pub fn leg_from_name(name: &str) -> LegId {
        LegId::ALL
            .into_iter()
            .find(|leg| leg.short_name().eq_ignore_ascii_case(name))
            .unwrap_or_else(|| panic!("unknown seed leg name {name:?}"))
    }

    /// The femur axis point of `leg` in the zero pose, body frame, metres: the origin of the
    /// seed's leg frame. For LF on the seed robot: (0.141, 0.109, 0).
    pub fn femur_axis_in_body(geometry: &Geometry, leg: LegId) -> Vector3<f64> {
        let coax = leg.coax_in_body(geometry).cast::<f64>();
        coax + Vector3::new(0.0, leg.side() as f64 * geometry.leg.coax_m as f64, 0.0)
    }

    /// A target in the seed's IK leg frame of `leg` (mm; +x forward, +y down, +z outward) as a
    /// foot position in quadwalk's body frame (metres): origin + (x, side·z, −y)/1000.
    ///
    /// For LF: (0.141 + x, 0.109 + z, −y); for RF the mirror image (0.141 + x, −(0.109 + z), −y);
    /// the rear legs the same at −0.141.
    pub fn ik_target_in_body(geometry: &Geometry, leg: LegId, target_mm: [f64; 3]) -> Vector3<f32> {
        let [x, y, z] = target_mm;
        let side = leg.side() as f64;
        let p = femur_axis_in_body(geometry, leg) + Vector3::new(x, side * z, -y) / 1000.0;
        p.cast::<f32>()
    }

    /// A step-curve delta of the seed (mm; +x forward, +y down, +z left) in quadwalk's body axes,
    /// metres: (dx, dz, −dy)/1000.
    pub fn step_delta_in_body(delta_mm: [f64; 3]) -> Vector3<f64> {
        let [dx, dy, dz] = delta_mm;
        Vector3::new(dx, dz, -dy) / 1000.0
    }
}

/// Helpers for driving a [`Body`] and inspecting its output.
pub mod body {
    use quadwalk_core::{Command, Gait, LegId, Mode, RobotConfig, Steering, TickOutput, Vector3};

    /// A walk-mode command in `gait` with the given motion inputs and otherwise default
    /// steering (speed 0.2 m/s, ramp 0.16, slew 4/s).
    pub fn walk(gait: Gait, forward: f32, left: f32, turn: f32) -> Command {
        Command {
            steering: Steering {
                forward,
                left,
                turn,
                ..Steering::STAND
            },
            gait,
            mode: Mode::Walk,
        }
    }

    /// A command in `mode` that keeps the default steering (no motion).
    pub fn mode(mode: Mode) -> Command {
        Command {
            mode,
            ..Command::STAND
        }
    }

    /// The mean distance of the neutral points from the body origin: the radius the core uses
    /// for turning in place.
    pub fn neutral_radius(config: &RobotConfig) -> f32 {
        LegId::ALL
            .iter()
            .map(|leg| config.neutral_foot(*leg).norm())
            .sum::<f32>()
            / 4.0
    }

    /// The swing height of `leg` (front or rear) in `config`.
    pub fn swing_height(config: &RobotConfig, leg: LegId) -> f32 {
        if leg.is_front() {
            config.gait.swing_height_front_m
        } else {
            config.gait.swing_height_rear_m
        }
    }

    /// Checks every joint command of `out` against its servo's calibration: the servo degrees
    /// lie within `[min + offset, max + offset] ∩ [0, range]` and the pulse within
    /// `[pulse_min, pulse_max]` and equals the calibration's ticks for those degrees.
    pub fn check_joint_limits(config: &RobotConfig, out: &TickOutput) -> Result<(), String> {
        for leg in LegId::ALL {
            for joint in quadwalk_core::Joint::ALL {
                let s = config.servo(leg, joint);
                let cmd = out.joint(leg, joint);
                let lo = (s.min_deg + s.offset_deg).clamp(0.0, s.range_deg);
                let hi = (s.max_deg + s.offset_deg).clamp(0.0, s.range_deg);
                let name = leg.joint_name(joint);
                if !(lo..=hi).contains(&cmd.servo_deg) {
                    return Err(format!(
                        "{name}: servo {} deg outside [{lo}, {hi}]",
                        cmd.servo_deg
                    ));
                }
                if !(s.pulse_min..=s.pulse_max).contains(&cmd.pulse_ticks) {
                    return Err(format!(
                        "{name}: pulse {} outside [{}, {}]",
                        cmd.pulse_ticks, s.pulse_min, s.pulse_max
                    ));
                }
                if cmd.pulse_ticks != s.ticks(cmd.servo_deg) {
                    return Err(format!(
                        "{name}: pulse {} is not the calibration's {} for {} deg",
                        cmd.pulse_ticks,
                        s.ticks(cmd.servo_deg),
                        cmd.servo_deg
                    ));
                }
                if cmd.channel != s.channel {
                    return Err(format!("{name}: channel {} != {}", cmd.channel, s.channel));
                }
            }
        }
        Ok(())
    }

    fn visit_vector3(name: &'static str, v: &Vector3<f32>, f: &mut impl FnMut(&'static str, f32)) {
        for c in v.iter() {
            f(name, *c);
        }
    }

    fn visit_isometry(
        name: &'static str,
        iso: &quadwalk_core::Isometry3<f32>,
        f: &mut impl FnMut(&'static str, f32),
    ) {
        visit_vector3(name, &iso.translation.vector, f);
        for c in iso.rotation.coords.iter() {
            f(name, *c);
        }
    }

    /// Calls `f(field name, value)` for every `f32` of `out`, in a fixed order (the support
    /// polygon contributes only its actual corners).
    pub fn for_each_f32(out: &TickOutput, mut f: impl FnMut(&'static str, f32)) {
        for o in out.gait.offsets() {
            f("gait", o);
        }
        f("phase", out.phase);
        for v in out.steering.values() {
            f("steering", v);
        }
        for j in out.joints.iter().flatten() {
            f("joint.angle_rad", j.angle_rad);
            f("joint.servo_deg", j.servo_deg);
        }
        for l in &out.legs {
            for p in [&l.coax, &l.femur, &l.tibia, &l.foot] {
                visit_vector3("legs", p, &mut f);
            }
        }
        for foot in &out.feet {
            visit_vector3("feet.position_m", &foot.position_m, &mut f);
            visit_vector3("feet.target_m", &foot.target_m, &mut f);
            visit_vector3(
                "feet.target_in_footprint_m",
                &foot.target_in_footprint_m,
                &mut f,
            );
            f("feet.phase", foot.phase);
        }
        visit_vector3("com_m", &out.com_m, &mut f);
        f("com_ground_m", out.com_ground_m.x);
        f("com_ground_m", out.com_ground_m.y);
        for p in out.support.points() {
            f("support", p.x);
            f("support", p.y);
        }
        f("stability_margin_m", out.stability_margin_m);
        f("compensation_m", out.compensation_m.x);
        f("compensation_m", out.compensation_m.y);
        visit_isometry("world_from_body", &out.world_from_body, &mut f);
        visit_isometry("world_from_footprint", &out.world_from_footprint, &mut f);
        f("ground_speed_mps", out.ground_speed_mps);
        f("yaw_rate_rps", out.yaw_rate_rps);
    }

    /// The name of the first non-finite `f32` of `out`, if any.
    pub fn first_non_finite(out: &TickOutput) -> Option<&'static str> {
        let mut bad = None;
        for_each_f32(out, |name, v| {
            if bad.is_none() && !v.is_finite() {
                bad = Some(name);
            }
        });
        bad
    }

    /// The yaw of an isometry's rotation about +z, radians.
    pub fn yaw(iso: &quadwalk_core::Isometry3<f32>) -> f32 {
        iso.rotation.euler_angles().2
    }

    /// The change from yaw `last` to yaw `now`, unwrapped into (−π, π].
    pub fn yaw_step(last: f32, now: f32) -> f32 {
        let dy = now - last;
        if dy > core::f32::consts::PI {
            dy - core::f32::consts::TAU
        } else if dy < -core::f32::consts::PI {
            dy + core::f32::consts::TAU
        } else {
            dy
        }
    }
}

/// A fingerprint of a body's trajectory: FNV-1a (64 bit) over the exact bits of its outputs.
pub mod fingerprint {
    use crate::body::for_each_f32;
    use quadwalk_core::TickOutput;

    /// The 64-bit FNV-1a hash of the Cortex-M7 comparison (`quadwalk-scenario`), fed
    /// little-endian words.
    pub use quadwalk_scenario::Fnv1a64 as Fnv1a;

    /// Feeds a whole tick output into a hash.
    pub trait WriteOutput {
        /// Feeds everything a tick output holds: tick, state, gait, every joint's channel,
        /// pulse and clamp, the error, and the bits of every `f32` (see
        /// [`crate::body::for_each_f32`]).
        fn write_output(&mut self, out: &TickOutput);
    }

    impl WriteOutput for Fnv1a {
        fn write_output(&mut self, out: &TickOutput) {
            self.write_u64(out.tick);
            self.write(out.state.name().as_bytes());
            self.write(out.gait.name().as_bytes());
            for j in out.joints.iter().flatten() {
                self.write(&[j.channel, j.clamp as u8]);
                self.write(&j.pulse_ticks.to_le_bytes());
            }
            for foot in &out.feet {
                self.write(&[u8::from(foot.stance), u8::from(foot.reachable)]);
            }
            self.write_u64(out.support.points().len() as u64);
            let error = out.error.map(|e| format!("{e:?}")).unwrap_or_default();
            self.write(error.as_bytes());
            for_each_f32(out, |_, v| self.write_f32(v));
        }
    }
}
