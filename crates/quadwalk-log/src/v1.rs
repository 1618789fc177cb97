//! Logs of version 1 (quadwalk 0.1 until the protobuf log): every channel JSON, read into the
//! version 2 messages so that old logs replay. Nothing writes version 1 any more.
//!
//! Version 1 rounded `/body_state` and `/tf` to 1 µm and 1e-6; `/joint_commands` was exact.

use crate::proto;
use foxglove::messages::{FrameTransform, FrameTransforms, Quaternion, Vector3};
use serde::Deserialize;

/// `message_encoding` of every version 1 channel.
pub const MESSAGE_ENCODING: &str = "json";
/// `encoding` of every version 1 schema.
pub const SCHEMA_ENCODING: &str = "jsonschema";
/// The schema name of version 1's `/robot_description`.
pub const ROBOT_DESCRIPTION_SCHEMA: &str = "std_msgs/String";

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct JointCommands {
    tick: u64,
    joints: Vec<Joint>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Joint {
    name: String,
    position: f32,
    servo_degrees: f32,
    pulse: u16,
    channel: u8,
    clamped: bool,
}

impl From<JointCommands> for proto::JointCommands {
    fn from(m: JointCommands) -> proto::JointCommands {
        let joints = m
            .joints
            .into_iter()
            .map(|j| {
                let mut joint = proto::JointCommand {
                    name: j.name,
                    position: j.position,
                    servo_degrees: j.servo_degrees,
                    pulse: u32::from(j.pulse),
                    channel: u32::from(j.channel),
                    clamp: 0,
                };
                // Version 1 did not say which limit. The servo degrees tell, for a servo whose
                // limits lie either side of the middle of a 270° range (every servo of the
                // shipped calibration).
                if j.clamped {
                    joint.set_clamp(if j.servo_degrees < 135.0 {
                        proto::Clamp::Low
                    } else {
                        proto::Clamp::High
                    });
                }
                joint
            })
            .collect();
        proto::JointCommands {
            tick: m.tick,
            joints,
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct BodyState {
    tick: u64,
    state: String,
    gait: String,
    phase: f32,
    feet: Vec<Foot>,
    com: [f32; 3],
    support_polygon: Vec<[f32; 2]>,
    stability_margin: f32,
    pose: Pose,
    compensation: [f32; 2],
    ground_speed: f32,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Foot {
    leg: String,
    position: [f32; 3],
    target: [f32; 3],
    phase: f32,
    stance: bool,
    reachable: bool,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Pose {
    position: [f32; 3],
    orientation: [f32; 4],
}

fn v3([x, y, z]: [f32; 3]) -> Option<proto::Vector3f> {
    Some(proto::Vector3f { x, y, z })
}

fn v2([x, y]: [f32; 2]) -> proto::Vector2f {
    proto::Vector2f { x, y }
}

impl From<BodyState> for proto::BodyState {
    fn from(m: BodyState) -> proto::BodyState {
        let [x, y, z, w] = m.pose.orientation;
        proto::BodyState {
            tick: m.tick,
            state: m.state,
            gait: m.gait,
            phase: m.phase,
            feet: m
                .feet
                .into_iter()
                .map(|f| proto::Foot {
                    leg: f.leg,
                    position: v3(f.position),
                    target: v3(f.target),
                    phase: f.phase,
                    stance: f.stance,
                    reachable: f.reachable,
                })
                .collect(),
            com: v3(m.com),
            support_polygon: m.support_polygon.into_iter().map(v2).collect(),
            stability_margin: m.stability_margin,
            pose: Some(proto::Pose {
                position: v3(m.pose.position),
                orientation: Some(proto::Quaternionf { x, y, z, w }),
            }),
            compensation: Some(v2(m.compensation)),
            ground_speed: m.ground_speed,
            // Not in logs before version 4, as in a version 2 or 3 log read.
            attitude: None,
            levelling: None,
            speed_limited: false,
        }
    }
}

/// Version 1's `/command` is the JSON of the version 2 message's fields, `gait_offsets` an
/// array of four: it reads straight into [`proto::Command`] (its serde derive, see `build.rs`).
pub(crate) type Command = proto::Command;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct Transforms {
    transforms: Vec<Transform>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Transform {
    parent_frame_id: String,
    child_frame_id: String,
    translation: Xyz,
    timestamp: Time,
    rotation: Xyzw,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Time {
    sec: u32,
    nsec: u32,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Xyz {
    x: f32,
    y: f32,
    z: f32,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Xyzw {
    x: f32,
    y: f32,
    z: f32,
    w: f32,
}

impl From<Transforms> for FrameTransforms {
    fn from(m: Transforms) -> FrameTransforms {
        let transforms = m
            .transforms
            .into_iter()
            .map(|t| FrameTransform {
                timestamp: foxglove::messages::Timestamp::new_checked(
                    t.timestamp.sec,
                    t.timestamp.nsec,
                ),
                parent_frame_id: t.parent_frame_id,
                child_frame_id: t.child_frame_id,
                translation: Some(Vector3 {
                    x: f64::from(t.translation.x),
                    y: f64::from(t.translation.y),
                    z: f64::from(t.translation.z),
                }),
                rotation: Some(Quaternion {
                    x: f64::from(t.rotation.x),
                    y: f64::from(t.rotation.y),
                    z: f64::from(t.rotation.z),
                    w: f64::from(t.rotation.w),
                }),
            })
            .collect();
        FrameTransforms { transforms }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RobotDescription {
    data: String,
}

impl From<RobotDescription> for crate::RobotDescription {
    fn from(m: RobotDescription) -> crate::RobotDescription {
        crate::RobotDescription { data: m.data }
    }
}
