//! The recorder's `/tf` writer: the same JSON as [`crate::FrameTransformsMsg`], with the
//! constant parts (every link's translation, the feet's identity rotation) serialised once at
//! creation and spliced in as raw JSON every tick.

use crate::messages::{BODY_FRAME, QuaternionMsg, TimeMsg, Vector3Msg, WORLD_FRAME, micro};
use quadwalk_core::leg::{JointAngles, link_names, link_transforms};
use quadwalk_core::{Geometry, Isometry3, LegId, TickOutput};
use serde::ser::{SerializeSeq, SerializeStruct};
use serde::{Serialize, Serializer};
use serde_json::value::RawValue;

/// `/tf` of the current tick, ready to serialise.
pub(crate) struct TfWriter {
    geometry: Geometry,
    stamp: TimeMsg,
    body: (Vector3Msg, QuaternionMsg),
    /// Rotations of each leg's coax, femur and tibia links.
    rotations: [[QuaternionMsg; 3]; 4],
    /// Each leg's four link translations: constant (geometry only).
    translations: [[Box<RawValue>; 4]; 4],
    /// The foot link's rotation: always the identity.
    identity: Box<RawValue>,
}

fn vector(iso: &Isometry3<f32>) -> Vector3Msg {
    let t = iso.translation.vector;
    Vector3Msg {
        x: micro(t.x),
        y: micro(t.y),
        z: micro(t.z),
    }
}

fn quaternion(iso: &Isometry3<f32>) -> QuaternionMsg {
    let q = iso.rotation.coords;
    QuaternionMsg {
        x: micro(q.x),
        y: micro(q.y),
        z: micro(q.z),
        w: micro(q.w),
    }
}

/// `value` serialised as the recorder serialises it, to splice in later.
fn raw<T: Serialize>(value: &T) -> Result<Box<RawValue>, serde_json::Error> {
    let mut out = Vec::new();
    crate::json::write(&mut out, value)?;
    RawValue::from_string(String::from_utf8_lossy(&out).into_owned())
}

impl TfWriter {
    pub(crate) fn new(geometry: &Geometry) -> Result<TfWriter, serde_json::Error> {
        let identity = quaternion(&Isometry3::identity());
        let zero = JointAngles::default();
        let mut translations = Vec::with_capacity(4);
        for leg in LegId::ALL {
            let links = link_transforms(geometry, leg, &zero);
            let [a, b, c, d] = links.map(|iso| raw(&vector(&iso)));
            translations.push([a?, b?, c?, d?]);
        }
        let translations: [[Box<RawValue>; 4]; 4] = translations
            .try_into()
            .map_err(|_| serde::ser::Error::custom("four legs"))?;
        Ok(TfWriter {
            geometry: *geometry,
            stamp: TimeMsg { sec: 0, nsec: 0 },
            body: (vector(&Isometry3::identity()), identity),
            rotations: [[identity; 3]; 4],
            translations,
            identity: raw(&identity)?,
        })
    }

    pub(crate) fn fill(&mut self, time_ns: u64, out: &TickOutput) {
        self.stamp = TimeMsg::from_ns(time_ns);
        self.body = (
            vector(&out.world_from_body),
            quaternion(&out.world_from_body),
        );
        for leg in LegId::ALL {
            let angles = out.angles(leg);
            let links = link_transforms(&self.geometry, leg, &angles);
            for (slot, iso) in self.rotations[leg.index()].iter_mut().zip(&links) {
                *slot = quaternion(iso);
            }
        }
    }
}

/// A value serialised now, or a constant serialised before.
enum Part<'a, T> {
    Value(&'a T),
    Raw(&'a RawValue),
}

impl<T: Serialize> Serialize for Part<'_, T> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Part::Value(v) => v.serialize(s),
            Part::Raw(r) => r.serialize(s),
        }
    }
}

/// One transform, field for field [`crate::FrameTransformMsg`].
#[derive(Serialize)]
struct Transform<'a> {
    timestamp: &'a TimeMsg,
    parent_frame_id: &'static str,
    child_frame_id: &'static str,
    translation: Part<'a, Vector3Msg>,
    rotation: Part<'a, QuaternionMsg>,
}

struct Transforms<'a>(&'a TfWriter);

impl Serialize for Transforms<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let tf = self.0;
        let mut seq = s.serialize_seq(Some(crate::TRANSFORMS_PER_TICK))?;
        seq.serialize_element(&Transform {
            timestamp: &tf.stamp,
            parent_frame_id: WORLD_FRAME,
            child_frame_id: BODY_FRAME,
            translation: Part::Value(&tf.body.0),
            rotation: Part::Value(&tf.body.1),
        })?;
        for leg in LegId::ALL {
            let names = link_names(leg);
            let i = leg.index();
            let mut parent = BODY_FRAME;
            for (k, child) in names.into_iter().enumerate() {
                let rotation = match tf.rotations[i].get(k) {
                    Some(q) => Part::Value(q),
                    None => Part::Raw(&tf.identity),
                };
                seq.serialize_element(&Transform {
                    timestamp: &tf.stamp,
                    parent_frame_id: parent,
                    child_frame_id: child,
                    translation: Part::Raw(&tf.translations[i][k]),
                    rotation,
                })?;
                parent = child;
            }
        }
        seq.end()
    }
}

impl Serialize for TfWriter {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut st = s.serialize_struct("FrameTransforms", 1)?;
        st.serialize_field("transforms", &Transforms(self))?;
        st.end()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use quadwalk_core::{Body, Command, Gait, RobotConfig, Steering};

    #[test]
    fn spliced_json_equals_the_message_types_json() {
        let config = RobotConfig::SEED;
        let mut body = Body::new(config).unwrap();
        let command = Command {
            steering: Steering {
                forward: 0.7,
                turn: 0.4,
                roll: 0.3,
                ..Steering::STAND
            },
            gait: Gait::Trot,
            ..Command::STAND
        };
        let mut tf = TfWriter::new(&config.geometry).unwrap();
        for i in 0..300u64 {
            let out = body.tick(0.01, &command);
            let time_ns = 1_234_567_890 + i * 10_000_000;
            tf.fill(time_ns, &out);
            let (mut fast, mut slow) = (Vec::new(), Vec::new());
            crate::json::write(&mut fast, &tf).unwrap();
            let reference = crate::FrameTransformsMsg::from_tick(&config.geometry, time_ns, &out);
            crate::json::write(&mut slow, &reference).unwrap();
            assert_eq!(
                String::from_utf8(fast),
                String::from_utf8(slow),
                "tick {}",
                out.tick
            );
        }
    }
}
