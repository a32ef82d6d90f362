#!/usr/bin/env python3
"""Checks a recording with readers that are not the project's own: the `mcap` package of
the MCAP authors (the Foxglove family) reads its summary, chunk indexes and messages, and
`jsonschema` validates every message against its channel's JSON Schema.

Usage: check_recording.py FILE [--max-per-channel N] [--layout LAYOUT.json --namespace NS]
With --layout, every plot path of the Foxglove layout (written for the namespace
`vessel`) must name a topic of the recording (in namespace NS) and a field of its schema.
Prints one line per channel (topic, schema, messages, fields) and exits non-zero on the
first problem: no chunk index, a channel without schema fields, a message its schema
rejects, or a channel with no message.
"""
import json
import sys

import jsonschema
from mcap.reader import make_reader

WELL_KNOWN = {"foxglove.FrameTransform", "foxglove.PoseInFrame", "foxglove.SceneUpdate"}


def fields(schema, prefix=""):
    """Every leaf field of an object schema, dotted."""
    out = []
    for name, sub in schema.get("properties", {}).items():
        if sub.get("type") == "object" and "properties" in sub:
            out += fields(sub, f"{prefix}{name}.")
        else:
            out.append(prefix + name)
    return out


def check_layout(layout_path, namespace, topics):
    """Every message path of the layout's plots resolves in the recording's schemas."""
    layout = json.load(open(layout_path))
    checked = 0
    for panel, config in layout["configById"].items():
        for entry in config.get("paths", []):
            topic, _, field = entry["value"].partition(".")
            topic = topic.replace("/vessel/", f"/{namespace}/", 1)
            if topic not in topics:
                sys.exit(f"layout {panel}: no topic {topic} in the recording")
            if field not in topics[topic]:
                sys.exit(f"layout {panel}: {topic} has no field {field}")
            checked += 1
        for topic in config.get("topics", {}):
            if topic.replace("/vessel/", f"/{namespace}/", 1) not in topics:
                sys.exit(f"layout {panel}: no topic {topic} in the recording")
    print(f"layout: {checked} plot paths resolve")


def main():
    path = sys.argv[1]
    limit = int(sys.argv[sys.argv.index("--max-per-channel") + 1]) if "--max-per-channel" in sys.argv else 2000
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        if summary is None or not summary.chunk_indexes:
            sys.exit(f"{path}: no summary or no chunk index: a viewer cannot seek")
        compressions = {c.compression for c in summary.chunk_indexes}
        print(f"{len(summary.chunk_indexes)} chunks, compression {sorted(compressions)}")
        validators, seen, topics = {}, {}, {}
        for channel in summary.channels.values():
            schema = summary.schemas[channel.schema_id]
            if schema.encoding != "jsonschema" or channel.message_encoding != "json":
                sys.exit(f"{channel.topic}: schema {schema.encoding}, messages {channel.message_encoding}")
            parsed = json.loads(schema.data)
            leaves = fields(parsed)
            if not leaves:
                sys.exit(f"{channel.topic}: schema {schema.name} names no field")
            validators[channel.id] = jsonschema.Draft202012Validator(parsed)
            topics[channel.topic] = set(leaves)
            seen[channel.id] = 0
            print(f"{channel.topic}: {schema.name}, {len(leaves)} fields")
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if seen[channel.id] >= limit:
                continue
            seen[channel.id] += 1
            data = json.loads(message.data)
            errors = sorted(validators[channel.id].iter_errors(data), key=str)
            if errors:
                sys.exit(f"{channel.topic}: message {message.sequence} fails its schema: {errors[0].message}")
            if schema.name in WELL_KNOWN and "timestamp" not in data and "entities" not in data:
                sys.exit(f"{channel.topic}: a {schema.name} without its timestamp")
            if message.log_time < message.publish_time:
                sys.exit(f"{channel.topic}: log time before publish time")
        for channel in summary.channels.values():
            count = summary.statistics.channel_message_counts.get(channel.id, 0)
            if count == 0:
                sys.exit(f"{channel.topic}: no message")
            print(f"  {channel.topic}: {count} messages, {seen[channel.id]} validated")
    if "--layout" in sys.argv:
        namespace = sys.argv[sys.argv.index("--namespace") + 1]
        check_layout(sys.argv[sys.argv.index("--layout") + 1], namespace, topics)
    print("ok")


if __name__ == "__main__":
    main()
