//! The messages of every channel as serde types: the reader deserialises them, the recorder
//! writes exactly their JSON (serialising `/command` and `/robot_description` with serde, and
//! writing the per-tick messages directly, see `crate::encode`), and the JSON schemas in
//! `schemas/` describe exactly these fields.
//!
//! Names are `Cow<'static, str>`: the constructors borrow the core's static names, the reader
//! owns what it parsed. Every struct rejects unknown fields, like the schemas'
//! `additionalProperties: false`.

use quadwalk_core::leg::{link_names, link_transforms};
use quadwalk_core::{Command, Gait, Geometry, Isometry3, Joint, LegId, Mode, Steering, TickOutput};
use serde::{Deserialize, Serialize};
use std::borrow::Cow;

/// `x · 10⁶` rounded half away from zero (saturating far beyond the callers' |x| < 1e9): a
/// cast rather than `f64::round`, which is a libm call on x86-64.
pub(crate) fn millionths(x: f64) -> i64 {
    let scaled = x * 1e6;
    if scaled >= 0.0 {
        (scaled + 0.5) as i64
    } else {
        (scaled - 0.5) as i64
    }
}

/// Rounds `x` to a multiple of 10⁻⁶ (and `-0` to `0`); non-finite values pass through.
fn round_micro(x: f32) -> f32 {
    if !x.is_finite() || x.abs() >= 1e9 {
        return x;
    }
    let r = (millionths(f64::from(x)) as f64 / 1e6) as f32;
    if r == 0.0 { 0.0 } else { r }
}

/// Lengths (m), phases, quaternion components and speeds in `/body_state` and `/tf`: 1 µm, 1e-6.
pub(crate) fn micro(x: f32) -> f32 {
    round_micro(x)
}

fn micro3(v: &quadwalk_core::Vector3<f32>) -> [f32; 3] {
    [micro(v.x), micro(v.y), micro(v.z)]
}

/// `/joint_commands`: what every servo was told in one tick.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointCommandsMsg {
    /// Control tick of the motion core, from 1.
    pub tick: u64,
    /// All twelve joints, legs in [`LegId::ALL`] order and joints in [`Joint::ALL`] order.
    pub joints: Vec<JointMsg>,
}

/// One joint's command in [`JointCommandsMsg`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointMsg {
    /// Joint name as in the URDF, e.g. `lf_coax`.
    pub name: Cow<'static, str>,
    /// Commanded joint angle after the limits, radians.
    pub position: f32,
    /// Servo degrees sent, after the limits and the offset.
    pub servo_degrees: f32,
    /// Pulse width in PCA9685 ticks.
    pub pulse: u16,
    /// PCA9685 output channel.
    pub channel: u8,
    /// The command was clamped to the servo's limits.
    pub clamped: bool,
}

impl JointCommandsMsg {
    /// The message of one tick.
    pub fn from_tick(out: &TickOutput) -> JointCommandsMsg {
        let joints = LegId::ALL
            .into_iter()
            .flat_map(|leg| Joint::ALL.map(|joint| (leg, joint)))
            .map(|(leg, joint)| {
                let cmd = out.joint(leg, joint);
                JointMsg {
                    name: Cow::Borrowed(leg.joint_name(joint)),
                    position: cmd.angle_rad,
                    servo_degrees: cmd.servo_deg,
                    pulse: cmd.pulse_ticks,
                    channel: cmd.channel,
                    clamped: cmd.clamp.is_clamped(),
                }
            })
            .collect();
        JointCommandsMsg {
            tick: out.tick,
            joints,
        }
    }
}

/// `/body_state`: the motion core's state after one tick. Metres, radians, m/s.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyStateMsg {
    /// Control tick of the motion core, from 1.
    pub tick: u64,
    /// The body's state after the tick (`home`, `moving`, `standing`, `starting`, `walking`,
    /// `stopping`).
    pub state: Cow<'static, str>,
    /// The active gait's name (`walk`, `trot`, …, `custom`).
    pub gait: Cow<'static, str>,
    /// Gait clock phase in `[0, 1)`.
    pub phase: f32,
    /// The four feet in [`LegId::ALL`] order.
    pub feet: Vec<FootMsg>,
    /// Centre of mass, body frame, metres.
    pub com: [f32; 3],
    /// Convex hull of the feet in stance, counter-clockwise, footprint frame, metres.
    pub support_polygon: Vec<[f32; 2]>,
    /// Signed distance from the COM's ground projection to the nearest support edge, positive
    /// inside, metres.
    pub stability_margin: f32,
    /// The body's pose in the world (`world → base_link`).
    pub pose: PoseMsg,
    /// Body shift of the COM compensation, footprint frame, metres.
    pub compensation: [f32; 2],
    /// Ground speed from the step and the stance time, m/s.
    pub ground_speed: f32,
}

/// One foot in [`BodyStateMsg`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FootMsg {
    /// Leg short name: `lf`, `rf`, `lr`, `rr`.
    pub leg: Cow<'static, str>,
    /// Where the commanded joint angles put the foot, body frame, metres.
    pub position: [f32; 3],
    /// The foot target the gait asked for, body frame, metres.
    pub target: [f32; 3],
    /// The leg's gait phase in `[0, 1)`.
    pub phase: f32,
    /// On the ground.
    pub stance: bool,
    /// The target was reachable.
    pub reachable: bool,
}

/// A pose: position in metres and orientation as a unit quaternion.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseMsg {
    /// Origin `[x, y, z]`, metres.
    pub position: [f32; 3],
    /// Orientation `[x, y, z, w]`.
    pub orientation: [f32; 4],
}

impl PoseMsg {
    fn from_isometry(iso: &Isometry3<f32>) -> PoseMsg {
        let t = iso.translation.vector;
        let q = iso.rotation.coords;
        PoseMsg {
            position: micro3(&t),
            orientation: [micro(q.x), micro(q.y), micro(q.z), micro(q.w)],
        }
    }
}

impl BodyStateMsg {
    /// The message of one tick.
    pub fn from_tick(out: &TickOutput) -> BodyStateMsg {
        let feet = LegId::ALL
            .iter()
            .zip(&out.feet)
            .map(|(leg, foot)| FootMsg {
                leg: Cow::Borrowed(leg.short_name()),
                position: micro3(&foot.position_m),
                target: micro3(&foot.target_m),
                phase: micro(foot.phase),
                stance: foot.stance,
                reachable: foot.reachable,
            })
            .collect();
        let support_polygon = out
            .support
            .points()
            .iter()
            .map(|p| [micro(p.x), micro(p.y)])
            .collect();
        BodyStateMsg {
            tick: out.tick,
            state: Cow::Borrowed(out.state.name()),
            gait: Cow::Borrowed(out.gait.name()),
            phase: micro(out.phase),
            feet,
            com: micro3(&out.com_m),
            support_polygon,
            stability_margin: micro(out.stability_margin_m),
            pose: PoseMsg::from_isometry(&out.world_from_body),
            compensation: [micro(out.compensation_m.x), micro(out.compensation_m.y)],
            ground_speed: micro(out.ground_speed_mps),
        }
    }
}

/// `/command`: one command the motion core received.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CommandMsg {
    /// The steering targets.
    pub steering: SteeringMsg,
    /// The gait's name.
    pub gait: Cow<'static, str>,
    /// The gait's phase offsets per leg, `[lf, rf, lr, rr]`.
    pub gait_offsets: [f32; 4],
    /// `walk`, `stand` or `home`.
    pub mode: Cow<'static, str>,
}

/// The steering inputs of a [`CommandMsg`]: dimensionless in `[−1, 1]` unless a unit is given.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SteeringMsg {
    /// Walk forward (+) or backward (−).
    pub forward: f32,
    /// Walk left (+) or right (−).
    pub left: f32,
    /// Turn left (+) or right (−).
    pub turn: f32,
    /// Raise (+) or lower (−) the body.
    pub height: f32,
    /// Roll about +x.
    pub roll: f32,
    /// Pitch about +y.
    pub pitch: f32,
    /// Yaw about +z.
    pub yaw: f32,
    /// Shift the body forward (+) or back (−).
    pub shift_x: f32,
    /// Shift the body left (+) or right (−).
    pub shift_y: f32,
    /// Cadence, m/s.
    pub speed: f32,
    /// Ramp fraction of timed servo moves.
    pub ramp: f32,
    /// Largest change of each input per second, 1/s.
    pub slew: f32,
}

/// The name of a [`Mode`] in logs.
pub fn mode_name(mode: Mode) -> &'static str {
    match mode {
        Mode::Walk => "walk",
        Mode::Stand => "stand",
        Mode::Home => "home",
    }
}

impl From<&Command> for CommandMsg {
    fn from(c: &Command) -> CommandMsg {
        let s = &c.steering;
        CommandMsg {
            steering: SteeringMsg {
                forward: s.forward,
                left: s.left,
                turn: s.turn,
                height: s.height,
                roll: s.roll,
                pitch: s.pitch,
                yaw: s.yaw,
                shift_x: s.shift_x,
                shift_y: s.shift_y,
                speed: s.speed_mps,
                ramp: s.ramp,
                slew: s.slew_per_s,
            },
            gait: Cow::Borrowed(c.gait.name()),
            gait_offsets: c.gait.offsets(),
            mode: Cow::Borrowed(mode_name(c.mode)),
        }
    }
}

impl From<&CommandMsg> for Command {
    /// The command a `/command` message records (a gait name the core does not know is the
    /// custom gait of the recorded offsets; an unknown mode is `walk`).
    fn from(m: &CommandMsg) -> Command {
        let s = &m.steering;
        Command {
            steering: Steering {
                forward: s.forward,
                left: s.left,
                turn: s.turn,
                height: s.height,
                roll: s.roll,
                pitch: s.pitch,
                yaw: s.yaw,
                shift_x: s.shift_x,
                shift_y: s.shift_y,
                speed_mps: s.speed,
                ramp: s.ramp,
                slew_per_s: s.slew,
            },
            gait: Gait::from_name(&m.gait).unwrap_or(Gait::Custom(m.gait_offsets)),
            mode: match m.mode.as_ref() {
                "stand" => Mode::Stand,
                "home" => Mode::Home,
                _ => Mode::Walk,
            },
        }
    }
}

/// `/tf`: Foxglove's `foxglove.FrameTransforms`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameTransformsMsg {
    /// The transforms: `world → base_link`, then every leg's links from the body outward.
    pub transforms: Vec<FrameTransformMsg>,
}

/// One `foxglove.FrameTransform`: the child frame's pose in the parent frame.
///
/// The fields are in the order written: the frames and the translation (constant for every
/// link) before the timestamp and the rotation (which change), so that zstd finds each link's
/// constant text in one piece (about 11 B per tick less than Foxglove's order at level 9).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameTransformMsg {
    /// The parent frame.
    pub parent_frame_id: Cow<'static, str>,
    /// The child frame.
    pub child_frame_id: Cow<'static, str>,
    /// The child's origin in the parent frame, metres.
    pub translation: Vector3Msg,
    /// When the transform holds.
    pub timestamp: TimeMsg,
    /// The child's orientation in the parent frame.
    pub rotation: QuaternionMsg,
}

/// `foxglove.Time`-style timestamp.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeMsg {
    /// Whole seconds.
    pub sec: u32,
    /// Nanoseconds, `0..1e9`.
    pub nsec: u32,
}

impl TimeMsg {
    /// Splits nanoseconds into seconds and nanoseconds (seconds saturate at `u32::MAX`).
    pub fn from_ns(time_ns: u64) -> TimeMsg {
        TimeMsg {
            sec: u32::try_from(time_ns / 1_000_000_000).unwrap_or(u32::MAX),
            nsec: (time_ns % 1_000_000_000) as u32,
        }
    }
}

/// `foxglove.Vector3`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Vector3Msg {
    /// x.
    pub x: f32,
    /// y.
    pub y: f32,
    /// z.
    pub z: f32,
}

/// `foxglove.Quaternion`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuaternionMsg {
    /// x.
    pub x: f32,
    /// y.
    pub y: f32,
    /// z.
    pub z: f32,
    /// w.
    pub w: f32,
}

/// The world frame's name in `/tf`.
pub const WORLD_FRAME: &str = "world";
/// The body frame's name in `/tf` and the URDF.
pub const BODY_FRAME: &str = "base_link";
/// Transforms per `/tf` message: `world → base_link` and four links per leg.
pub const TRANSFORMS_PER_TICK: usize = 1 + 4 * 4;

impl FrameTransformMsg {
    fn new(parent: &'static str, child: &'static str) -> FrameTransformMsg {
        FrameTransformMsg {
            parent_frame_id: Cow::Borrowed(parent),
            child_frame_id: Cow::Borrowed(child),
            translation: Vector3Msg {
                x: 0.0,
                y: 0.0,
                z: 0.0,
            },
            timestamp: TimeMsg { sec: 0, nsec: 0 },
            rotation: QuaternionMsg {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            },
        }
    }

    fn set(&mut self, time: TimeMsg, iso: &Isometry3<f32>) {
        let t = iso.translation.vector;
        let q = iso.rotation.coords;
        self.timestamp = time;
        self.translation = Vector3Msg {
            x: micro(t.x),
            y: micro(t.y),
            z: micro(t.z),
        };
        self.rotation = QuaternionMsg {
            x: micro(q.x),
            y: micro(q.y),
            z: micro(q.z),
            w: micro(q.w),
        };
    }
}

impl FrameTransformsMsg {
    /// The `/tf` message of one tick: `world → base_link` from [`TickOutput::world_from_body`],
    /// then each leg's links ([`link_names`]) posed by [`link_transforms`] at the commanded angles.
    pub fn from_tick(geometry: &Geometry, time_ns: u64, out: &TickOutput) -> FrameTransformsMsg {
        let mut msg = FrameTransformsMsg::frames();
        msg.fill(geometry, time_ns, out);
        msg
    }

    /// The frames, in order, with identity transforms.
    fn frames() -> FrameTransformsMsg {
        let mut transforms = Vec::with_capacity(TRANSFORMS_PER_TICK);
        transforms.push(FrameTransformMsg::new(WORLD_FRAME, BODY_FRAME));
        for leg in LegId::ALL {
            let names = link_names(leg);
            let mut parent = BODY_FRAME;
            for child in names {
                transforms.push(FrameTransformMsg::new(parent, child));
                parent = child;
            }
        }
        FrameTransformsMsg { transforms }
    }

    /// Overwrites the transforms of a message made by [`FrameTransformsMsg::frames`].
    fn fill(&mut self, geometry: &Geometry, time_ns: u64, out: &TickOutput) {
        let time = TimeMsg::from_ns(time_ns);
        let mut slots = self.transforms.iter_mut();
        if let Some(slot) = slots.next() {
            slot.set(time, &out.world_from_body);
        }
        for leg in LegId::ALL {
            let angles = out.angles(leg);
            for iso in link_transforms(geometry, leg, &angles) {
                if let Some(slot) = slots.next() {
                    slot.set(time, &iso);
                }
            }
        }
    }
}

/// `/robot_description`: the URDF, shaped like `std_msgs/String` (`{ "data": … }`), which is
/// what Foxglove's 3D panel reads from a topic of that name.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotDescriptionMsg {
    /// The URDF XML text.
    pub data: String,
}
