//! Each tick's messages, filled in place: the recorder and the live server encode the same
//! messages with prost, and steady-state ticks allocate nothing (the names are written once,
//! the vectors keep their capacity).

use crate::proto;
use foxglove::messages::{FrameTransform, FrameTransforms, Quaternion, Timestamp, Vector3};
use quadwalk_core::leg::{link_names, link_transforms};
use quadwalk_core::{Clamp, Command, Gait, Geometry, Isometry3, Joint, LegId, Mode, Steering};
use quadwalk_core::{TickOutput, Vector3 as CoreVector3};

/// The world frame's name in `/tf`.
pub const WORLD_FRAME: &str = "world";
/// The body frame's name in `/tf` and the URDF.
pub const BODY_FRAME: &str = "base_link";
/// Transforms per `/tf` message: `world → base_link` and each leg's three moving links.
pub const TRANSFORMS_PER_TICK: usize = 1 + 3 * 4;
/// Transforms in `/tf_static`: each leg's foot, fixed to its tibia.
pub const STATIC_TRANSFORMS: usize = 4;

/// One `/imu` message ([`crate::Recorder::record_imu`]; with the feature `live`, also
/// `LiveServer::record_imu`):
/// the IMU sample tick `tick` ran on — the gyroscope's `gyro_rad_s` (rad/s) and the
/// accelerometer's `accel_m_s2` (specific force, m/s²), body frame (REP-103), each `None` on
/// a step without a sample — and the IMU's `status`: `ok`, `lost` (with the reason in `error`,
/// one line) or `absent` (`error` empty unless lost). The values are written exactly.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuRecord<'a> {
    /// The control tick the sample fed.
    pub tick: u64,
    /// Angular rate, rad/s.
    pub gyro_rad_s: Option<[f32; 3]>,
    /// Specific force, m/s².
    pub accel_m_s2: Option<[f32; 3]>,
    /// `ok`, `lost` or `absent`.
    pub status: &'a str,
    /// Why it is lost; empty otherwise.
    pub error: &'a str,
}

/// The messages of one tick, reused from tick to tick.
#[derive(Clone, Debug)]
pub struct TickMessages {
    geometry: Geometry,
    /// `/joint_commands`.
    pub joint_commands: proto::JointCommands,
    /// `/body_state`.
    pub body_state: proto::BodyState,
    /// `/tf`.
    pub tf: FrameTransforms,
    /// `/imu`: the last sample [`TickMessages::update_imu`] filled in.
    pub imu: proto::ImuSample,
}

impl TickMessages {
    /// Messages for a robot of `geometry`, with every name in place and the values zero.
    pub fn new(geometry: &Geometry) -> TickMessages {
        let joints = LegId::ALL
            .into_iter()
            .flat_map(|leg| Joint::ALL.map(|joint| leg.joint_name(joint)))
            .map(|name| proto::JointCommand {
                name: name.to_owned(),
                ..Default::default()
            })
            .collect();
        let feet = LegId::ALL
            .into_iter()
            .map(|leg| proto::Foot {
                leg: leg.short_name().to_owned(),
                position: Some(proto::Vector3f::default()),
                target: Some(proto::Vector3f::default()),
                ..Default::default()
            })
            .collect();
        let mut transforms = Vec::with_capacity(TRANSFORMS_PER_TICK);
        transforms.push(frame(WORLD_FRAME, BODY_FRAME));
        for leg in LegId::ALL {
            let mut parent = BODY_FRAME;
            for child in link_names(leg).into_iter().take(3) {
                transforms.push(frame(parent, child));
                parent = child;
            }
        }
        TickMessages {
            geometry: *geometry,
            joint_commands: proto::JointCommands { tick: 0, joints },
            body_state: proto::BodyState {
                feet,
                com: Some(proto::Vector3f::default()),
                support_polygon: Vec::with_capacity(4),
                pose: Some(proto::Pose {
                    position: Some(proto::Vector3f::default()),
                    orientation: Some(proto::Quaternionf::default()),
                }),
                compensation: Some(proto::Vector2f::default()),
                levelling: Some(proto::Vector2f::default()),
                ..Default::default()
            },
            tf: FrameTransforms { transforms },
            imu: proto::ImuSample::default(),
        }
    }

    /// Fills the messages from the tick `out` at `time_ns`.
    pub fn update(&mut self, time_ns: u64, out: &TickOutput) {
        self.update_joint_commands(out);
        self.update_body_state(out);
        self.update_tf(time_ns, out);
    }

    /// Every value exact.
    fn update_joint_commands(&mut self, out: &TickOutput) {
        let msg = &mut self.joint_commands;
        msg.tick = out.tick;
        let commands = LegId::ALL
            .into_iter()
            .flat_map(|leg| Joint::ALL.map(|joint| out.joint(leg, joint)));
        for (slot, cmd) in msg.joints.iter_mut().zip(commands) {
            slot.position = cmd.angle_rad;
            slot.servo_degrees = cmd.servo_deg;
            slot.pulse = u32::from(cmd.pulse_ticks);
            slot.channel = u32::from(cmd.channel);
            slot.set_clamp(clamp(cmd.clamp));
        }
    }

    /// Every value [`quantize`]d.
    fn update_body_state(&mut self, out: &TickOutput) {
        let msg = &mut self.body_state;
        msg.tick = out.tick;
        set_text(&mut msg.state, out.state.name());
        set_text(&mut msg.gait, out.gait.name());
        msg.phase = quantize(out.phase);
        for (slot, foot) in msg.feet.iter_mut().zip(&out.feet) {
            slot.position = Some(vector3f(&foot.position_m));
            slot.target = Some(vector3f(&foot.target_m));
            slot.phase = quantize(foot.phase);
            slot.stance = foot.stance;
            slot.reachable = foot.reachable;
        }
        msg.com = Some(vector3f(&out.com_m));
        msg.support_polygon.clear();
        msg.support_polygon
            .extend(out.support.points().iter().map(|p| proto::Vector2f {
                x: quantize(p.x),
                y: quantize(p.y),
            }));
        msg.stability_margin = quantize(out.stability_margin_m);
        msg.pose = Some(pose(&out.world_from_body));
        msg.compensation = Some(proto::Vector2f {
            x: quantize(out.compensation_m.x),
            y: quantize(out.compensation_m.y),
        });
        msg.ground_speed = quantize(out.ground_speed_mps);
        msg.speed_limited = out.speed_limited;
        msg.attitude = out.measurement.map(|m| proto::Attitude {
            roll: quantize(m.roll_rad),
            pitch: quantize(m.pitch_rad),
            roll_rate: quantize(m.roll_rate_rps),
            pitch_rate: quantize(m.pitch_rate_rps),
        });
        msg.levelling = Some(proto::Vector2f {
            x: quantize(out.levelling_rad.x),
            y: quantize(out.levelling_rad.y),
        });
    }

    /// Fills `/imu` (every value exact): the sample of tick `tick` — the gyroscope's
    /// `gyro_rad_s` and the accelerometer's `accel_m_s2`, body frame, each `None` without a
    /// sample — and the IMU's `status` (`ok`, `lost` or `absent`) with, when lost, its `error`.
    pub fn update_imu(&mut self, imu: &ImuRecord<'_>) {
        let msg = &mut self.imu;
        msg.tick = imu.tick;
        msg.angular_velocity = imu.gyro_rad_s.map(exact3);
        msg.linear_acceleration = imu.accel_m_s2.map(exact3);
        set_text(&mut msg.status, imu.status);
        set_text(&mut msg.error, imu.error);
    }

    fn update_tf(&mut self, time_ns: u64, out: &TickOutput) {
        let time = timestamp(time_ns);
        let mut slots = self.tf.transforms.iter_mut();
        if let Some(slot) = slots.next() {
            set_transform(slot, time, &out.world_from_body);
        }
        for leg in LegId::ALL {
            let angles = out.angles(leg);
            for iso in link_transforms(&self.geometry, leg, &angles).iter().take(3) {
                if let Some(slot) = slots.next() {
                    set_transform(slot, time, iso);
                }
            }
        }
    }

    /// `/tf_static`: each foot fixed to its tibia link, stamped `time_ns`.
    pub fn tf_static(&self, time_ns: u64) -> FrameTransforms {
        let zero = quadwalk_core::JointAngles::default();
        let transforms = LegId::ALL
            .into_iter()
            .map(|leg| {
                let [.., tibia, foot] = link_names(leg);
                let [.., fixed] = link_transforms(&self.geometry, leg, &zero);
                let mut slot = frame(tibia, foot);
                set_transform(&mut slot, timestamp(time_ns), &fixed);
                slot
            })
            .collect();
        FrameTransforms { transforms }
    }
}

/// How much an event on `/events` matters (Foxglove's log levels).
pub use foxglove::messages::log::Level as EventLevel;

/// The `/events` message of one event.
pub fn event(time_ns: u64, level: EventLevel, source: &str, text: &str) -> foxglove::messages::Log {
    foxglove::messages::Log {
        timestamp: Some(timestamp(time_ns)),
        level: level as i32,
        message: text.to_owned(),
        name: source.to_owned(),
        file: String::new(),
        line: 0,
    }
}

/// Replaces `text` by `new` without allocating when it fits.
fn set_text(text: &mut String, new: &str) {
    if text != new {
        text.clear();
        text.push_str(new);
    }
}

fn clamp(clamp: Clamp) -> proto::Clamp {
    match clamp {
        Clamp::None => proto::Clamp::None,
        Clamp::Low => proto::Clamp::Low,
        Clamp::High => proto::Clamp::High,
    }
}

/// `/body_state` and `/tf` values rounded to a multiple of 2⁻²⁰ (0.95 µm for lengths, 0.95e-6
/// for quaternion components and phases), far below anything the robot can do: the values keep
/// their unit, and their low mantissa bits are zero, which zstd compresses (23 MB per hour
/// less). `/joint_commands` is never rounded.
pub fn quantize(x: f32) -> f32 {
    const SCALE: f32 = 1_048_576.0;
    let scaled = x * SCALE;
    if scaled.is_nan() || scaled.abs() >= 9.0e18 {
        // Non-finite values, and those beyond 8.6e12 (never a length), pass unchanged.
        return x;
    }
    // Half away from zero by a cast (`f32::round` is a libm call on x86-64, a fifth of the
    // encoding's time); the cast cannot overflow within the bound above.
    let half = if scaled >= 0.0 { 0.5 } else { -0.5 };
    let r = ((scaled + half) as i64) as f32 / SCALE;
    // -0 is written as 0.
    if r == 0.0 { 0.0 } else { r }
}

/// A vector as it is, not rounded.
fn exact3([x, y, z]: [f32; 3]) -> proto::Vector3f {
    proto::Vector3f { x, y, z }
}

fn vector3f(v: &CoreVector3<f32>) -> proto::Vector3f {
    proto::Vector3f {
        x: quantize(v.x),
        y: quantize(v.y),
        z: quantize(v.z),
    }
}

fn pose(iso: &Isometry3<f32>) -> proto::Pose {
    let q = iso.rotation.coords;
    proto::Pose {
        position: Some(vector3f(&iso.translation.vector)),
        orientation: Some(proto::Quaternionf {
            x: quantize(q.x),
            y: quantize(q.y),
            z: quantize(q.z),
            w: quantize(q.w),
        }),
    }
}

/// A log time as a Foxglove timestamp (seconds saturate at `u32::MAX`, 136 years).
pub fn timestamp(time_ns: u64) -> Timestamp {
    let sec = u32::try_from(time_ns / 1_000_000_000).unwrap_or(u32::MAX);
    let nsec = (time_ns % 1_000_000_000) as u32;
    Timestamp::new_checked(sec, nsec).unwrap_or_default()
}

fn frame(parent: &str, child: &str) -> FrameTransform {
    FrameTransform {
        timestamp: Some(Timestamp::default()),
        parent_frame_id: parent.to_owned(),
        child_frame_id: child.to_owned(),
        translation: Some(Vector3::default()),
        rotation: Some(Quaternion {
            w: 1.0,
            ..Default::default()
        }),
    }
}

/// Sets a transform from an `f32` isometry, [`quantize`]d (exact as `f64`s).
fn set_transform(slot: &mut FrameTransform, time: Timestamp, iso: &Isometry3<f32>) {
    let t = iso.translation.vector;
    let q = iso.rotation.coords;
    slot.timestamp = Some(time);
    slot.translation = Some(Vector3 {
        x: f64::from(quantize(t.x)),
        y: f64::from(quantize(t.y)),
        z: f64::from(quantize(t.z)),
    });
    slot.rotation = Some(Quaternion {
        x: f64::from(quantize(q.x)),
        y: f64::from(quantize(q.y)),
        z: f64::from(quantize(q.z)),
        w: f64::from(quantize(q.w)),
    });
}

/// The name of a [`Mode`] in logs.
pub fn mode_name(mode: Mode) -> &'static str {
    match mode {
        Mode::Walk => "walk",
        Mode::Stand => "stand",
        Mode::Home => "home",
    }
}

impl From<&Command> for proto::Command {
    fn from(c: &Command) -> proto::Command {
        let s = &c.steering;
        proto::Command {
            steering: Some(proto::Steering {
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
            }),
            gait: c.gait.name().to_owned(),
            gait_offsets: c.gait.offsets().to_vec(),
            mode: mode_name(c.mode).to_owned(),
        }
    }
}

impl From<&proto::Command> for Command {
    /// The command a `/command` message records (a gait name the core does not know is the
    /// custom gait of the recorded offsets, missing offsets are 0; an unknown mode is `walk`).
    fn from(m: &proto::Command) -> Command {
        let s = m.steering.unwrap_or_default();
        let mut offsets = [0.0; 4];
        for (slot, offset) in offsets.iter_mut().zip(&m.gait_offsets) {
            *slot = *offset;
        }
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
            gait: Gait::from_name(&m.gait).unwrap_or(Gait::Custom(offsets)),
            mode: match m.mode.as_str() {
                "stand" => Mode::Stand,
                "home" => Mode::Home,
                _ => Mode::Walk,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::quantize;

    #[test]
    fn quantize_rounds_to_the_binary_micro_grid() {
        let step = 1.0 / 1_048_576.0;
        assert_eq!(quantize(0.1), (0.1f32 / step).round() * step);
        assert!((quantize(0.123_456_7) - 0.123_456_7).abs() <= step / 2.0);
        // The low mantissa bits are zero: a multiple of 2^-20 below 1 has at most 20 bits.
        assert_eq!(quantize(0.3).to_bits() & 0x7, 0);
        assert_eq!(quantize(-0.0).to_bits(), 0);
        assert_eq!(quantize(-1e-9).to_bits(), 0);
        assert!(quantize(f32::NAN).is_nan());
        assert_eq!(quantize(f32::INFINITY), f32::INFINITY);
        assert_eq!(quantize(1e35), 1e35);
        assert_eq!(quantize(-2.5), -2.5);
        for x in [
            0.123_456_7f32,
            -0.987_654_3,
            0.5 / 1_048_576.0,
            1e-3,
            -3.25e-4,
            7.0,
        ] {
            assert_eq!(quantize(x), (x * 1_048_576.0).round() / 1_048_576.0, "{x}");
        }
        assert_eq!(quantize(2.5), 2.5);
    }
}
