//! The channels of a quadwalk log: topics, schema names and schema data, and the metadata keys.
//!
//! Every channel of version 2 but one is protobuf (`message_encoding: protobuf`) with a
//! serialised `FileDescriptorSet` as its schema (`encoding: protobuf`) named by the message's
//! full name, as Foxglove, Rerun and `mcap-protobuf-support` read them. `/robot_description` is
//! ROS 2's `std_msgs/msg/String` in CDR, the only form in which both Foxglove and Rerun draw
//! the URDF it carries ([`crate::robot_description`]).

use crate::robot_description;
use foxglove::Encode;
use std::borrow::Cow;

/// The version of the log's contract: the channels and the `.proto` messages. It moves with
/// every change of a message (the test `the_schemas_are_those_of_this_log_version` holds the
/// descriptors' fingerprint of each version) and is written into every log's metadata.
pub const LOG_VERSION: u32 = 5;

/// `message_encoding` of the protobuf channels.
pub const MESSAGE_ENCODING: &str = "protobuf";
/// `encoding` of the protobuf channels' schemas.
pub const SCHEMA_ENCODING: &str = "protobuf";

/// Name of the metadata record holding the robot's name, calibration and software version.
pub const METADATA_NAME: &str = "robot";
/// Metadata key: the robot's name.
pub const METADATA_ROBOT_NAME: &str = "name";
/// Metadata key: the calibration file (TOML text).
pub const METADATA_CALIBRATION: &str = "calibration";
/// Metadata key: the software version that recorded the log.
pub const METADATA_SOFTWARE_VERSION: &str = "software_version";
/// Metadata key: the log's [`LOG_VERSION`] (absent in version 1 logs).
pub const METADATA_LOG_VERSION: &str = "log_version";

/// Where a channel's schema comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Source {
    /// quadwalk's own `.proto` files ([`crate::proto`]).
    Quadwalk,
    /// Foxglove's `foxglove.FrameTransforms`, as the Foxglove SDK ships it.
    FoxgloveFrameTransforms,
    /// Foxglove's `foxglove.Log`, as the Foxglove SDK ships it.
    FoxgloveLog,
    /// ROS 2's `std_msgs/msg/String`.
    Ros2String,
}

/// One channel of a quadwalk log.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ChannelSpec {
    /// The topic.
    pub topic: &'static str,
    /// The schema's name: the protobuf message's full name (the ROS 2 type's name).
    pub schema_name: &'static str,
    source: Source,
}

impl ChannelSpec {
    /// The schema data: a serialised `FileDescriptorSet` that defines
    /// [`ChannelSpec::schema_name`] and everything it uses (the ROS 2 message definition).
    pub fn schema_data(&self) -> Cow<'static, [u8]> {
        match self.source {
            Source::Quadwalk => Cow::Borrowed(crate::proto::FILE_DESCRIPTOR_SET),
            Source::FoxgloveFrameTransforms => foxglove::messages::FrameTransforms::get_schema()
                .map(|schema| schema.data)
                .unwrap_or_default(),
            Source::FoxgloveLog => foxglove::messages::Log::get_schema()
                .map(|schema| schema.data)
                .unwrap_or_default(),
            Source::Ros2String => Cow::Borrowed(robot_description::SCHEMA.as_bytes()),
        }
    }

    /// The schema's `encoding`: `protobuf` (`ros2msg`).
    pub fn schema_encoding(&self) -> &'static str {
        match self.source {
            Source::Ros2String => robot_description::SCHEMA_ENCODING,
            _ => SCHEMA_ENCODING,
        }
    }

    /// The channel's `message_encoding`: `protobuf` (`cdr`).
    pub fn message_encoding(&self) -> &'static str {
        match self.source {
            Source::Ros2String => robot_description::MESSAGE_ENCODING,
            _ => MESSAGE_ENCODING,
        }
    }
}

/// `/joint_commands`: every tick, all twelve joints ([`crate::proto::JointCommands`]).
pub const JOINT_COMMANDS: ChannelSpec = ChannelSpec {
    topic: "/joint_commands",
    schema_name: "quadwalk.JointCommands",
    source: Source::Quadwalk,
};

/// `/body_state`: every tick, the gait, feet, COM, support polygon, margin and pose
/// ([`crate::proto::BodyState`]).
pub const BODY_STATE: ChannelSpec = ChannelSpec {
    topic: "/body_state",
    schema_name: "quadwalk.BodyState",
    source: Source::Quadwalk,
};

/// `/tf`: every tick, the body in the world and every moving link
/// (`foxglove.FrameTransforms`).
pub const TF: ChannelSpec = ChannelSpec {
    topic: "/tf",
    schema_name: "foxglove.FrameTransforms",
    source: Source::FoxgloveFrameTransforms,
};

/// `/tf_static`: once, before the first tick, the links fixed to their parents (the feet).
pub const TF_STATIC: ChannelSpec = ChannelSpec {
    topic: "/tf_static",
    schema_name: "foxglove.FrameTransforms",
    source: Source::FoxgloveFrameTransforms,
};

/// `/command`: every command received ([`crate::proto::Command`]).
pub const COMMAND: ChannelSpec = ChannelSpec {
    topic: "/command",
    schema_name: "quadwalk.Command",
    source: Source::Quadwalk,
};

/// `/events`: what happened to the run, as it happened (a robot's reset and its reason, a lost
/// link, a fault; `foxglove.Log`, which Foxglove's Log panel lists). Not in version 1 logs.
pub const EVENTS: ChannelSpec = ChannelSpec {
    topic: "/events",
    schema_name: "foxglove.Log",
    source: Source::FoxgloveLog,
};

/// `/robot_description`: the URDF, once, before the first tick
/// ([`crate::RobotDescription`], ROS 2's `std_msgs/msg/String`).
pub const ROBOT_DESCRIPTION: ChannelSpec = ChannelSpec {
    topic: "/robot_description",
    schema_name: robot_description::SCHEMA_NAME,
    source: Source::Ros2String,
};

/// `/physics/state`: in runs on the physics simulation, every control tick, what the physics
/// measured at the tick's last physics step ([`crate::proto::PhysicsState`]). Since version 3.
pub const PHYSICS_STATE: ChannelSpec = ChannelSpec {
    topic: "/physics/state",
    schema_name: "quadwalk.PhysicsState",
    source: Source::Quadwalk,
};

/// `/physics/verdict`: in runs on the physics simulation, once at the end, the run's verdict
/// ([`crate::proto::Verdict`]). Since version 3.
pub const PHYSICS_VERDICT: ChannelSpec = ChannelSpec {
    topic: "/physics/verdict",
    schema_name: "quadwalk.Verdict",
    source: Source::Quadwalk,
};

/// `/imu`: every IMU sample the robot took into its attitude filter, and every change of the
/// IMU's status ([`crate::proto::ImuSample`], [`crate::Recorder::record_imu`]). Empty in runs
/// without an IMU (the kinematic simulation). Since version 4: a log of before has no `/imu`.
pub const IMU: ChannelSpec = ChannelSpec {
    topic: "/imu",
    schema_name: "quadwalk.ImuSample",
    source: Source::Quadwalk,
};

/// The channels of a run on the physics, registered beside [`CHANNELS`] when the recorder is
/// asked for them ([`crate::RecorderOptions::physics`]).
pub const PHYSICS_CHANNELS: [ChannelSpec; 2] = [PHYSICS_STATE, PHYSICS_VERDICT];

/// Where each channel is in [`CHANNELS`] (the recorder's and the live server's arrays of
/// channels are in that order).
pub(crate) mod index {
    pub const JOINT_COMMANDS: usize = 0;
    pub const BODY_STATE: usize = 1;
    pub const TF: usize = 2;
    pub const TF_STATIC: usize = 3;
    pub const COMMAND: usize = 4;
    pub const EVENTS: usize = 5;
    pub const ROBOT_DESCRIPTION: usize = 6;
    pub const IMU: usize = 7;
    /// In [`super::PHYSICS_CHANNELS`].
    pub const PHYSICS_STATE: usize = 0;
    /// In [`super::PHYSICS_CHANNELS`].
    pub const PHYSICS_VERDICT: usize = 1;
}

/// Every channel, in the order the recorder registers them.
pub const CHANNELS: [ChannelSpec; 8] = [
    JOINT_COMMANDS,
    BODY_STATE,
    TF,
    TF_STATIC,
    COMMAND,
    EVENTS,
    ROBOT_DESCRIPTION,
    IMU,
];

/// The first log version that has `channel` (for the channels of [`CHANNELS`]: every log of
/// that version or later has it).
pub(crate) fn since_version(channel: ChannelSpec) -> u32 {
    match channel.topic {
        t if t == TF_STATIC.topic || t == EVENTS.topic => 2,
        t if t == PHYSICS_STATE.topic || t == PHYSICS_VERDICT.topic => 3,
        t if t == IMU.topic => 4,
        _ => 1,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use prost::Message;
    use prost_types::FileDescriptorSet;

    fn defines(fds: &FileDescriptorSet, full_name: &str) -> bool {
        fds.file.iter().any(|file| {
            file.message_type
                .iter()
                .any(|m| format!("{}.{}", file.package(), m.name()) == full_name)
        })
    }

    #[test]
    fn the_indices_name_their_channels() {
        assert_eq!(CHANNELS[index::JOINT_COMMANDS], JOINT_COMMANDS);
        assert_eq!(CHANNELS[index::BODY_STATE], BODY_STATE);
        assert_eq!(CHANNELS[index::TF], TF);
        assert_eq!(CHANNELS[index::TF_STATIC], TF_STATIC);
        assert_eq!(CHANNELS[index::COMMAND], COMMAND);
        assert_eq!(CHANNELS[index::EVENTS], EVENTS);
        assert_eq!(CHANNELS[index::ROBOT_DESCRIPTION], ROBOT_DESCRIPTION);
        assert_eq!(CHANNELS[index::IMU], IMU);
        assert_eq!(PHYSICS_CHANNELS[index::PHYSICS_STATE], PHYSICS_STATE);
        assert_eq!(PHYSICS_CHANNELS[index::PHYSICS_VERDICT], PHYSICS_VERDICT);
    }

    #[test]
    fn every_schema_defines_its_message() {
        for spec in CHANNELS.into_iter().chain(PHYSICS_CHANNELS) {
            if spec.schema_encoding() != SCHEMA_ENCODING {
                continue;
            }
            let fds = FileDescriptorSet::decode(spec.schema_data().as_ref()).unwrap();
            assert!(defines(&fds, spec.schema_name), "{}", spec.topic);
        }
    }

    /// The fingerprint (FNV-1a, 64 bits) of the descriptors of each log version: a message
    /// that changes without [`LOG_VERSION`] moving fails this test. When you change a
    /// `.proto` file, move `LOG_VERSION`, add its fingerprint here and say in the crate
    /// README what changed; keep the earlier lines, they are the history of the contract.
    const FINGERPRINTS: [(u32, u64); 4] = [
        (2, 0xc15d_3d3a_cd74_d615),
        (3, 0xf6bb_d8d4_edff_94d8),
        (4, 0xe81c_08ea_3412_4e6c),
        (5, 0x9e33_0305_d348_eb8a),
    ];

    fn fnv1a(bytes: &[u8]) -> u64 {
        bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
            (h ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3)
        })
    }

    #[test]
    fn the_schemas_are_those_of_this_log_version() {
        let mut all = Vec::new();
        for spec in CHANNELS.into_iter().chain(PHYSICS_CHANNELS) {
            all.extend_from_slice(spec.topic.as_bytes());
            all.extend_from_slice(spec.schema_name.as_bytes());
            all.extend_from_slice(spec.schema_encoding().as_bytes());
            all.extend_from_slice(spec.message_encoding().as_bytes());
            all.extend_from_slice(&spec.schema_data());
        }
        let fingerprint = fnv1a(&all);
        let recorded = FINGERPRINTS.iter().find(|(v, _)| *v == LOG_VERSION);
        assert_eq!(
            recorded.map(|(_, f)| *f),
            Some(fingerprint),
            "the log's channels or messages changed: move LOG_VERSION ({LOG_VERSION}) and \
             record the new fingerprint {fingerprint:#018x} in FINGERPRINTS"
        );
    }
}
