//! The channels: topics, schema names and the JSON-Schema documents written into every log.

/// `message_encoding` of every channel.
pub const MESSAGE_ENCODING: &str = "json";
/// `encoding` of every schema.
pub const SCHEMA_ENCODING: &str = "jsonschema";

/// Name of the metadata record holding the robot's name, calibration and software version.
pub const METADATA_NAME: &str = "robot";
/// Metadata key: the robot's name.
pub const METADATA_ROBOT_NAME: &str = "name";
/// Metadata key: the calibration file (TOML text).
pub const METADATA_CALIBRATION: &str = "calibration";
/// Metadata key: the software version that recorded the log.
pub const METADATA_SOFTWARE_VERSION: &str = "software_version";

/// One channel of a quadwalk log.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ChannelSpec {
    /// The topic.
    pub topic: &'static str,
    /// The schema's name.
    pub schema_name: &'static str,
    /// The JSON-Schema document.
    pub schema: &'static str,
}

/// `/joint_commands`: every tick, all twelve joints.
pub const JOINT_COMMANDS: ChannelSpec = ChannelSpec {
    topic: "/joint_commands",
    schema_name: "quadwalk.JointCommands",
    schema: include_str!("../schemas/joint_commands.json"),
};

/// `/body_state`: every tick, the gait, feet, COM, support polygon, margin and pose.
pub const BODY_STATE: ChannelSpec = ChannelSpec {
    topic: "/body_state",
    schema_name: "quadwalk.BodyState",
    schema: include_str!("../schemas/body_state.json"),
};

/// `/tf`: every tick, Foxglove's frame transforms of the body and every link.
pub const TF: ChannelSpec = ChannelSpec {
    topic: "/tf",
    schema_name: "foxglove.FrameTransforms",
    schema: include_str!("../schemas/frame_transforms.json"),
};

/// `/command`: every command received.
pub const COMMAND: ChannelSpec = ChannelSpec {
    topic: "/command",
    schema_name: "quadwalk.Command",
    schema: include_str!("../schemas/command.json"),
};

/// `/robot_description`: the URDF, once.
pub const ROBOT_DESCRIPTION: ChannelSpec = ChannelSpec {
    topic: "/robot_description",
    schema_name: "std_msgs/String",
    schema: include_str!("../schemas/robot_description.json"),
};

/// Every channel, in the order the recorder registers them.
pub const CHANNELS: [ChannelSpec; 5] = [JOINT_COMMANDS, BODY_STATE, TF, COMMAND, ROBOT_DESCRIPTION];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_schema_is_json_titled_with_its_name() {
        for spec in CHANNELS {
            let doc: serde_json::Value = serde_json::from_str(spec.schema).unwrap();
            assert_eq!(doc["title"], spec.schema_name, "{}", spec.topic);
            assert_eq!(doc["type"], "object", "{}", spec.topic);
        }
    }
}
