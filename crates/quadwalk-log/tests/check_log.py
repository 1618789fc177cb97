#!/usr/bin/env python3
"""Cross-check a quadwalk log with the PyPI `mcap` and `jsonschema` packages.

Usage: check_log.py LOG.mcap

Reads every message with mcap's reader (an independent implementation of the format), prints the
message count per channel, and validates every message against the JSON Schema its channel
carries. Exits 0 when every message is JSON on a `jsonschema` channel and valid, and the log has
quadwalk's channels and `robot` metadata record; 1 on any mismatch; 2 on bad usage.

Needs: pip install mcap jsonschema (cargo's test `python_mcap_reads_the_log` runs this script
when QUADWALK_PYTHON names a Python that has them).
"""

import json
import sys
from collections import Counter

import jsonschema
from mcap.reader import make_reader

CHANNELS = {
    "/joint_commands": "quadwalk.JointCommands",
    "/body_state": "quadwalk.BodyState",
    "/tf": "foxglove.FrameTransforms",
    "/command": "quadwalk.Command",
    "/robot_description": "std_msgs/String",
}
MAX_REPORTED = 10


def main(argv):
    if len(argv) != 2:
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    path = argv[1]
    problems = []
    counts = Counter()
    schema_names = {}
    validators = {}

    def problem(text):
        problems.append(text)
        if len(problems) <= MAX_REPORTED:
            print(f"{path}: {text}", file=sys.stderr)

    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        if summary is None:
            problem("no summary section (the recorder did not finish the file)")
        else:
            for channel in summary.channels.values():
                schema = summary.schemas.get(channel.schema_id)
                counts[channel.topic] += 0
                schema_names[channel.topic] = schema.name if schema else ""

        for schema, channel, message in reader.iter_messages(log_time_order=False):
            topic = channel.topic
            counts[topic] += 1
            schema_names[topic] = schema.name if schema else ""
            where = f"{topic} message at {message.log_time} ns"
            if channel.message_encoding != "json":
                problem(f"{where}: message encoding {channel.message_encoding!r}, not json")
                continue
            if schema is None or schema.encoding != "jsonschema":
                problem(f"{where}: the channel has no jsonschema schema")
                continue
            validator = validators.get(schema.id)
            if validator is None:
                document = json.loads(schema.data)
                cls = jsonschema.validators.validator_for(document)
                cls.check_schema(document)
                validator = cls(document)
                validators[schema.id] = validator
            try:
                value = json.loads(message.data)
            except ValueError as e:
                problem(f"{where}: not JSON: {e}")
                continue
            error = jsonschema.exceptions.best_match(validator.iter_errors(value))
            if error is not None:
                at = "/".join(str(p) for p in error.absolute_path) or "(root)"
                problem(f"{where}: {at}: {error.message}")
            if message.log_time != message.publish_time:
                problem(f"{where}: publish time {message.publish_time} differs from log time")

        robot = [m for m in reader.iter_metadata() if m.name == "robot"]
        if not robot:
            problem("no `robot` metadata record")
        else:
            keys = sorted(robot[0].metadata)
            for key in ("name", "calibration", "software_version"):
                if key not in keys:
                    problem(f"the `robot` metadata record has no `{key}`")
            print(f"metadata robot: name={robot[0].metadata.get('name', '')!r} keys={keys}")

    for topic, schema_name in CHANNELS.items():
        if topic not in counts:
            problem(f"no {topic} channel")
        elif schema_names.get(topic) != schema_name:
            problem(f"{topic} has schema {schema_names.get(topic)!r}, expected {schema_name!r}")

    for topic in sorted(counts):
        print(f"{topic}\t{schema_names.get(topic, '')}\t{counts[topic]}")
    if problems:
        print(f"{path}: {len(problems)} problem(s)", file=sys.stderr)
        return 1
    print(f"{path}: {sum(counts.values())} messages, all valid")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
