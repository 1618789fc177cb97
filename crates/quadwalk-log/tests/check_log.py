#!/usr/bin/env python3
"""Cross-check a quadwalk log with the PyPI `mcap`, `mcap-protobuf-support` and `mcap-ros2-support`.

Usage: check_log.py LOG.mcap

Reads every message with mcap's reader (an independent implementation of the format) and decodes
it with the schema its channel carries: a FileDescriptorSet through Google's protobuf runtime,
or, for /robot_description, the ROS 2 definition through mcap-ros2-support. Prints the message count per channel and, for the first /joint_commands message, each
joint's name, position (its float32 bits) and pulse, the URDF's length, how many /body_state
messages hold an attitude estimate, and the first /imu sample (its tick, status and the float32
bits of its angular velocity and linear acceleration). Exits 0 when every protobuf message
decodes with no unknown field and encodes back to the bytes written, the URDF decodes, and the
log has quadwalk's channels (those of its log version) and `robot` metadata record; 1 on any
mismatch; 2 on bad usage.

Needs: pip install mcap mcap-protobuf-support mcap-ros2-support (cargo's test `python_mcap_reads_the_log` runs
this script when QUADWALK_PYTHON names a Python that has them).
"""

import struct
import sys
from collections import Counter

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory
from mcap_ros2.decoder import DecoderFactory as Ros2DecoderFactory

# Every channel: its schema and the first log version that has it.
CHANNELS = {
    "/joint_commands": ("quadwalk.JointCommands", 2),
    "/body_state": ("quadwalk.BodyState", 2),
    "/tf": ("foxglove.FrameTransforms", 2),
    "/tf_static": ("foxglove.FrameTransforms", 2),
    "/command": ("quadwalk.Command", 2),
    "/events": ("foxglove.Log", 2),
    "/robot_description": ("std_msgs/msg/String", 2),
    "/imu": ("quadwalk.ImuSample", 4),
}
MAX_REPORTED = 10


def unknown_fields(message):
    """The number of unknown fields in `message` and every message inside it."""
    try:
        from google.protobuf.unknown_fields import UnknownFieldSet

        count = len(UnknownFieldSet(message))
    except ImportError:  # protobuf < 4.22
        count = len(message.UnknownFields())
    for field, value in message.ListFields():
        if field.message_type is None:
            continue
        repeated = getattr(field, "is_repeated", None)
        if repeated is None:  # protobuf < 5.28
            repeated = field.label == field.LABEL_REPEATED
        if repeated:
            count += sum(unknown_fields(v) for v in value)
        else:
            count += unknown_fields(value)
    return count


def main(argv):
    if len(argv) != 2:
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    path = argv[1]
    try:
        open(path, "rb").close()
    except OSError as e:
        print(f"{path}: {e.strerror}", file=sys.stderr)
        return 2
    problems = []
    counts = Counter()
    schema_names = {}
    first_joints = None
    first_imu = None
    attitudes = 0
    log_version = None

    def problem(text):
        problems.append(text)
        if len(problems) <= MAX_REPORTED:
            print(f"{path}: {text}", file=sys.stderr)

    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        if summary is None:
            problem("no summary section (the recorder did not finish the file)")
        else:
            for channel in summary.channels.values():
                schema = summary.schemas.get(channel.schema_id)
                counts[channel.topic] += 0
                schema_names[channel.topic] = schema.name if schema else ""

        decoders = DecoderFactory()
        ros2_decoders = Ros2DecoderFactory()
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            topic = channel.topic
            counts[topic] += 1
            schema_names[topic] = schema.name if schema else ""
            where = f"{topic} message at {message.log_time} ns"
            if topic == "/robot_description":
                if channel.message_encoding != "cdr" or schema is None or schema.encoding != "ros2msg":
                    problem(f"{where}: not a ROS 2 CDR message")
                    continue
                try:
                    urdf = ros2_decoders.decoder_for("cdr", schema)(message.data).data
                except Exception as e:
                    problem(f"{where}: does not decode as {schema.name}: {e}")
                    continue
                print(f"urdf\t{len(urdf)} characters")
                continue
            if channel.message_encoding != "protobuf":
                problem(f"{where}: message encoding {channel.message_encoding!r}, not protobuf")
                continue
            if schema is None or schema.encoding != "protobuf":
                problem(f"{where}: the channel has no protobuf schema")
                continue
            decode = decoders.decoder_for(channel.message_encoding, schema)
            try:
                decoded = decode(message.data)
            except Exception as e:  # google.protobuf.message.DecodeError and kin
                problem(f"{where}: does not decode as {schema.name}: {e}")
                continue
            unknown = unknown_fields(decoded)
            if unknown:
                problem(f"{where}: {unknown} field(s) the schema does not define")
            elif decoded.SerializeToString() != message.data:
                problem(f"{where}: encodes back to other bytes than those written")
            # (A log of before version 4 has no attitude in its schema.)
            fields = decoded.DESCRIPTOR.fields_by_name
            if topic == "/body_state" and "attitude" in fields and decoded.HasField("attitude"):
                attitudes += 1
            if topic == "/imu" and first_imu is None and decoded.HasField("angular_velocity"):
                bits = [
                    struct.unpack("<I", struct.pack("<f", x))[0]
                    for v in (decoded.angular_velocity, decoded.linear_acceleration)
                    for x in (v.x, v.y, v.z)
                ]
                first_imu = (decoded.tick, decoded.status, bits)
            if topic == "/joint_commands" and first_joints is None:
                first_joints = [(j.name, j.position, j.pulse) for j in decoded.joints]
                if len(first_joints) != 12:
                    problem(f"{where}: {len(first_joints)} joints, not 12")
            if message.log_time != message.publish_time:
                problem(f"{where}: publish time {message.publish_time} differs from log time")

        robot = [m for m in reader.iter_metadata() if m.name == "robot"]
        if not robot:
            problem("no `robot` metadata record")
        else:
            keys = sorted(robot[0].metadata)
            for key in ("name", "calibration", "software_version", "log_version"):
                if key not in keys:
                    problem(f"the `robot` metadata record has no `{key}`")
            print(f"metadata robot: name={robot[0].metadata.get('name', '')!r} keys={keys}")
            try:
                log_version = int(robot[0].metadata.get("log_version", ""))
            except ValueError:
                problem(f"log_version {robot[0].metadata.get('log_version')!r} is not a number")

    for topic, (schema_name, since) in CHANNELS.items():
        if log_version is not None and log_version < since:
            continue
        if topic not in counts:
            problem(f"no {topic} channel")
        elif schema_names.get(topic) != schema_name:
            problem(f"{topic} has schema {schema_names.get(topic)!r}, expected {schema_name!r}")

    for topic in sorted(counts):
        print(f"{topic}\t{schema_names.get(topic, '')}\t{counts[topic]}")
    for name, position, pulse in first_joints or []:
        # The position's float bits, to compare exactly with what Rust wrote.
        bits = struct.unpack("<I", struct.pack("<f", position))[0]
        print(f"joint\t{name}\t{bits:#010x}\t{pulse}")
    print(f"attitude\t{attitudes}")
    if first_imu is not None:
        tick, status, bits = first_imu
        print(f"imu\t{tick}\t{status}\t" + "\t".join(f"{b:#010x}" for b in bits))
    if problems:
        print(f"{path}: {len(problems)} problem(s)", file=sys.stderr)
        return 1
    print(f"{path}: {sum(counts.values())} messages, all decoded")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
