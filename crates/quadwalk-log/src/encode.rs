//! The recorder's per-tick messages, written straight into the batch buffer: the same JSON as
//! serialising [`crate::JointCommandsMsg`], [`crate::BodyStateMsg`] and
//! [`crate::FrameTransformsMsg`] (the tests compare them byte for byte), without filling those
//! structs or going through serde. The constant text — keys, names, every link's translation,
//! the feet's identity rotation — is built once, when the recorder is created; each tick writes
//! only the numbers, and `/tf` writes its timestamp once and copies it to the other transforms.

use crate::json::{boolean, f32, micro, string, uint};
use crate::messages::{BODY_FRAME, TimeMsg, WORLD_FRAME};
use quadwalk_core::leg::{JointAngles, link_names, link_transforms};
use quadwalk_core::{Geometry, Isometry3, Joint, LegId, TickOutput, Vector3};
use std::io;

/// Transforms per leg in `/tf`: coax, femur, tibia, foot.
const LINKS: usize = 4;

/// The constant parts of the per-tick messages.
pub(crate) struct TickEncoder {
    geometry: Geometry,
    /// Per joint, `{"name":"lf_coax","position":`, with the separating comma from the second
    /// joint on.
    joint_heads: Vec<Vec<u8>>,
    /// Per leg, `{"leg":"lf","position":`, with the separating comma from the second leg on.
    foot_heads: Vec<Vec<u8>>,
    /// Per leg and link, everything of the transform before its timestamp:
    /// `{"parent_frame_id":…,"child_frame_id":…,"translation":{…},"timestamp":`, with the
    /// separating comma.
    link_heads: Vec<[Vec<u8>; LINKS]>,
    /// The foot link's constant end: `,"rotation":{"x":0,"y":0,"z":0,"w":1}}`.
    foot_tail: Vec<u8>,
}

/// Appends `{"parent_frame_id":…,"child_frame_id":…,"translation":` (after a comma unless first).
fn frame_head(out: &mut Vec<u8>, first: bool, parent: &str, child: &str) -> io::Result<()> {
    out.extend_from_slice(if first { b"{" } else { b",{" });
    out.extend_from_slice(b"\"parent_frame_id\":");
    string(out, parent)?;
    out.extend_from_slice(b",\"child_frame_id\":");
    string(out, child)?;
    out.extend_from_slice(b",\"translation\":");
    Ok(())
}

/// `{"k":…,…}` of `fields`, the values rounded to 1e-6.
fn micro_object(out: &mut Vec<u8>, fields: &[(&[u8], f32)]) -> io::Result<()> {
    for (i, (key, value)) in fields.iter().enumerate() {
        out.extend_from_slice(if i == 0 { b"{\"" } else { b",\"" });
        out.extend_from_slice(key);
        out.extend_from_slice(b"\":");
        micro(out, *value)?;
    }
    out.push(b'}');
    Ok(())
}

/// `foxglove.Vector3`: `{"x":…,"y":…,"z":…}`, rounded to 1e-6.
fn vector3(out: &mut Vec<u8>, v: &Vector3<f32>) -> io::Result<()> {
    micro_object(out, &[(b"x", v.x), (b"y", v.y), (b"z", v.z)])
}

/// `,"rotation":{"x":…,"y":…,"z":…,"w":…}}`: a transform's rotation and its end.
fn rotation_tail(out: &mut Vec<u8>, iso: &Isometry3<f32>) -> io::Result<()> {
    let q = iso.rotation.coords;
    out.extend_from_slice(b",\"rotation\":");
    micro_object(out, &[(b"x", q.x), (b"y", q.y), (b"z", q.z), (b"w", q.w)])?;
    out.push(b'}');
    Ok(())
}

/// A JSON array of rounded numbers: `[a,b,…]`.
fn micro_array(out: &mut Vec<u8>, values: &[f32]) -> io::Result<()> {
    out.push(b'[');
    for (i, &v) in values.iter().enumerate() {
        if i > 0 {
            out.push(b',');
        }
        micro(out, v)?;
    }
    out.push(b']');
    Ok(())
}

fn micro3(out: &mut Vec<u8>, v: &Vector3<f32>) -> io::Result<()> {
    micro_array(out, &[v.x, v.y, v.z])
}

impl TickEncoder {
    pub(crate) fn new(geometry: &Geometry) -> io::Result<TickEncoder> {
        let mut joint_heads = Vec::with_capacity(12);
        let mut foot_heads = Vec::with_capacity(4);
        let mut link_heads = Vec::with_capacity(4);
        for leg in LegId::ALL {
            for joint in Joint::ALL {
                let mut head = Vec::new();
                head.extend_from_slice(if joint_heads.is_empty() { b"{" } else { b",{" });
                head.extend_from_slice(b"\"name\":");
                string(&mut head, leg.joint_name(joint))?;
                head.extend_from_slice(b",\"position\":");
                joint_heads.push(head);
            }

            let mut head = Vec::new();
            head.extend_from_slice(if foot_heads.is_empty() { b"{" } else { b",{" });
            head.extend_from_slice(b"\"leg\":");
            string(&mut head, leg.short_name())?;
            head.extend_from_slice(b",\"position\":");
            foot_heads.push(head);

            // The translations depend on the geometry only.
            let zero = link_transforms(geometry, leg, &JointAngles::default());
            let mut heads: [Vec<u8>; LINKS] = Default::default();
            let mut parent = BODY_FRAME;
            for ((head, child), iso) in heads.iter_mut().zip(link_names(leg)).zip(&zero) {
                frame_head(head, false, parent, child)?;
                vector3(head, &iso.translation.vector)?;
                head.extend_from_slice(b",\"timestamp\":");
                parent = child;
            }
            link_heads.push(heads);
        }
        let mut foot_tail = Vec::new();
        rotation_tail(&mut foot_tail, &Isometry3::identity())?;
        Ok(TickEncoder {
            geometry: *geometry,
            joint_heads,
            foot_heads,
            link_heads,
            foot_tail,
        })
    }

    /// Appends the `/joint_commands` message of `tick`.
    pub(crate) fn joint_commands(&self, out: &mut Vec<u8>, tick: &TickOutput) -> io::Result<()> {
        out.extend_from_slice(b"{\"tick\":");
        uint(out, tick.tick)?;
        out.extend_from_slice(b",\"joints\":[");
        let commands = LegId::ALL
            .into_iter()
            .flat_map(|leg| Joint::ALL.map(|joint| tick.joint(leg, joint)));
        for (head, cmd) in self.joint_heads.iter().zip(commands) {
            out.extend_from_slice(head);
            f32(out, cmd.angle_rad)?;
            out.extend_from_slice(b",\"servo_degrees\":");
            f32(out, cmd.servo_deg)?;
            out.extend_from_slice(b",\"pulse\":");
            uint(out, u64::from(cmd.pulse_ticks))?;
            out.extend_from_slice(b",\"channel\":");
            uint(out, u64::from(cmd.channel))?;
            out.extend_from_slice(b",\"clamped\":");
            boolean(out, cmd.clamp.is_clamped());
            out.push(b'}');
        }
        out.extend_from_slice(b"]}");
        Ok(())
    }

    /// Appends the `/body_state` message of `tick`.
    pub(crate) fn body_state(&self, out: &mut Vec<u8>, tick: &TickOutput) -> io::Result<()> {
        out.extend_from_slice(b"{\"tick\":");
        uint(out, tick.tick)?;
        out.extend_from_slice(b",\"state\":");
        string(out, tick.state.name())?;
        out.extend_from_slice(b",\"gait\":");
        string(out, tick.gait.name())?;
        out.extend_from_slice(b",\"phase\":");
        micro(out, tick.phase)?;
        out.extend_from_slice(b",\"feet\":[");
        for (head, foot) in self.foot_heads.iter().zip(&tick.feet) {
            out.extend_from_slice(head);
            micro3(out, &foot.position_m)?;
            out.extend_from_slice(b",\"target\":");
            micro3(out, &foot.target_m)?;
            out.extend_from_slice(b",\"phase\":");
            micro(out, foot.phase)?;
            out.extend_from_slice(b",\"stance\":");
            boolean(out, foot.stance);
            out.extend_from_slice(b",\"reachable\":");
            boolean(out, foot.reachable);
            out.push(b'}');
        }
        out.extend_from_slice(b"],\"com\":");
        micro3(out, &tick.com_m)?;
        out.extend_from_slice(b",\"support_polygon\":[");
        for (i, p) in tick.support.points().iter().enumerate() {
            if i > 0 {
                out.push(b',');
            }
            micro_array(out, &[p.x, p.y])?;
        }
        out.extend_from_slice(b"],\"stability_margin\":");
        micro(out, tick.stability_margin_m)?;
        out.extend_from_slice(b",\"pose\":{\"position\":");
        micro3(out, &tick.world_from_body.translation.vector)?;
        out.extend_from_slice(b",\"orientation\":");
        let q = tick.world_from_body.rotation.coords;
        micro_array(out, &[q.x, q.y, q.z, q.w])?;
        out.extend_from_slice(b"},\"compensation\":");
        micro_array(out, &[tick.compensation_m.x, tick.compensation_m.y])?;
        out.extend_from_slice(b",\"ground_speed\":");
        micro(out, tick.ground_speed_mps)?;
        out.push(b'}');
        Ok(())
    }

    /// Appends the `/tf` message of `tick` at `time_ns`.
    pub(crate) fn tf(&self, out: &mut Vec<u8>, time_ns: u64, tick: &TickOutput) -> io::Result<()> {
        out.extend_from_slice(b"{\"transforms\":[");
        frame_head(out, true, WORLD_FRAME, BODY_FRAME)?;
        vector3(out, &tick.world_from_body.translation.vector)?;
        out.extend_from_slice(b",\"timestamp\":");
        // Every transform has the same timestamp: written once, copied after.
        let stamp = TimeMsg::from_ns(time_ns);
        let start = out.len();
        out.extend_from_slice(b"{\"sec\":");
        uint(out, u64::from(stamp.sec))?;
        out.extend_from_slice(b",\"nsec\":");
        uint(out, u64::from(stamp.nsec))?;
        out.push(b'}');
        let stamp = start..out.len();
        rotation_tail(out, &tick.world_from_body)?;
        for (leg, heads) in LegId::ALL.into_iter().zip(&self.link_heads) {
            let links = link_transforms(&self.geometry, leg, &tick.angles(leg));
            for (k, (head, iso)) in heads.iter().zip(&links).enumerate() {
                out.extend_from_slice(head);
                out.extend_from_within(stamp.clone());
                if k + 1 == LINKS {
                    // The foot is fixed to the tibia: its rotation is the identity.
                    out.extend_from_slice(&self.foot_tail);
                } else {
                    rotation_tail(out, iso)?;
                }
            }
        }
        out.extend_from_slice(b"]}");
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{BodyStateMsg, FrameTransformsMsg, JointCommandsMsg};
    use quadwalk_core::{Body, Command, Gait, Mode, RobotConfig, Steering};

    /// Commands that walk, trot, turn, lean to the limits, stand and home.
    fn commands() -> Vec<Command> {
        let walk = |gait, steering| Command {
            steering,
            gait,
            mode: Mode::Walk,
        };
        vec![
            walk(
                Gait::Walk,
                Steering {
                    forward: 1.0,
                    speed_mps: 0.2,
                    ..Steering::STAND
                },
            ),
            walk(
                Gait::Trot,
                Steering {
                    forward: 0.7,
                    turn: 0.4,
                    roll: 0.3,
                    ..Steering::STAND
                },
            ),
            walk(
                Gait::Custom([0.0, 0.3, 0.6, 0.9]),
                Steering {
                    forward: -0.5,
                    left: 0.8,
                    height: -1.0,
                    pitch: 1.0,
                    ..Steering::STAND
                },
            ),
            Command {
                steering: Steering {
                    roll: -1.0,
                    yaw: 1.0,
                    height: 1.0,
                    shift_x: 1.0,
                    shift_y: -1.0,
                    ..Steering::STAND
                },
                ..Command::STAND
            },
            Command {
                mode: Mode::Home,
                ..Command::STAND
            },
        ]
    }

    fn reference<T: serde::Serialize>(msg: &T) -> String {
        let mut out = Vec::new();
        crate::json::write(&mut out, msg).unwrap();
        String::from_utf8(out).unwrap()
    }

    fn direct(f: impl FnOnce(&mut Vec<u8>) -> io::Result<()>) -> String {
        let mut out = b"[earlier messages]".to_vec();
        f(&mut out).unwrap();
        String::from_utf8(out.split_off(18)).unwrap()
    }

    #[test]
    fn direct_json_equals_the_message_types_json() {
        // Narrow coax limits, so that leaning and turning clamp joints.
        let mut config = RobotConfig::SEED;
        for leg in &mut config.servos {
            leg[0].min_deg = leg[0].zero_deg - 6.0;
            leg[0].max_deg = leg[0].zero_deg + 6.0;
        }
        let mut body = Body::new(config).unwrap();
        let encoder = TickEncoder::new(&config.geometry).unwrap();
        let (mut clamped, mut states) = (0, std::collections::BTreeSet::new());
        for (i, command) in commands().iter().enumerate() {
            for j in 0..300u64 {
                let out = body.tick(0.01, command);
                let time_ns = 1_234_567_890 + (i as u64 * 300 + j) * 10_000_000;
                let at = format!("command {i}, tick {}", out.tick);
                assert_eq!(
                    direct(|o| encoder.joint_commands(o, &out)),
                    reference(&JointCommandsMsg::from_tick(&out)),
                    "{at}"
                );
                assert_eq!(
                    direct(|o| encoder.body_state(o, &out)),
                    reference(&BodyStateMsg::from_tick(&out)),
                    "{at}"
                );
                let tf = FrameTransformsMsg::from_tick(&config.geometry, time_ns, &out);
                assert_eq!(
                    direct(|o| encoder.tf(o, time_ns, &out)),
                    reference(&tf),
                    "{at}"
                );
                clamped += out
                    .joints
                    .iter()
                    .flatten()
                    .filter(|c| c.clamp.is_clamped())
                    .count();
                states.insert(out.state.name());
            }
        }
        // The run covers clamped joints and every way the body moves.
        assert!(clamped > 0);
        assert!(states.len() >= 4, "{states:?}");
    }
}
