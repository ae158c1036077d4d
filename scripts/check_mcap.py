#!/usr/bin/env python3
"""Cross-check a heli run log with the official Python MCAP reader.

Usage: check_mcap.py LOG.mcap

Reads LOG with `mcap` (the reference implementation, not our Rust reader),
validates every JSON message against its channel's JSON Schema with
`jsonschema` (draft 2020-12), decodes every CDR message (log schema 2's frame
channels) with `mcap_ros2`, the reference ROS 2 decoder that Foxglove's
matches, against its channel's `ros2msg` schema, requiring its `k` to count
the channel's messages from 0, checks the channel/schema encodings and the
metadata records (see src/log/schema.rs), and prints one JSON summary:

  {"messages": {topic: count}, "metadata": [names], "failures": [..],
   "failure_count": n, "stop": {stop event} | null}

Exit status: 0 when there are no failures, 1 otherwise, 2 when the file
cannot be read at all. Failures are capped at 50 listed (the count is exact).
"""

import json
import sys

import jsonschema
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

MAX_LISTED = 50
EXPECTED_METADATA = {"heli.versions", "heli.scenario", "heli.controller", "heli.models", "heli.run"}


def validator_for(schema, channel, fail):
    """("json", JSON Schema validator) or ("cdr", ROS 2 decoder) for a channel, or None."""
    topic = channel.topic
    if schema is None:
        fail({"topic": topic, "error": "channel has no schema"})
        return None
    if channel.message_encoding == "json" and schema.encoding == "jsonschema":
        spec = json.loads(schema.data)
        jsonschema.Draft202012Validator.check_schema(spec)
        return ("json", jsonschema.Draft202012Validator(spec))
    if channel.message_encoding == "cdr" and schema.encoding == "ros2msg":
        return ("cdr", CDR_DECODERS.decoder_for("cdr", schema))
    fail({"topic": topic, "error": "channel is neither json with a jsonschema schema nor cdr with a ros2msg one"})
    return None


CDR_DECODERS = DecoderFactory()


def check_cdr(decode, topic, message, index, fail):
    """A CDR frame message decodes, and its `k` is the message's index."""
    try:
        decoded = decode(message.data)
    except Exception as e:
        fail({"topic": topic, "log_time": message.log_time, "error": f"not CDR of its schema: {e}"})
        return
    if getattr(decoded, "k", None) != index:
        fail({"topic": topic, "log_time": message.log_time, "error": f"k = {getattr(decoded, 'k', None)}, expected {index}"})


def main(argv):
    if len(argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    failures = []
    failure_count = 0

    def fail(what):
        nonlocal failure_count
        failure_count += 1
        if len(failures) < MAX_LISTED:
            failures.append(what)

    counts = {}
    validators = {}
    metadata_names = []
    stop = None
    try:
        with open(argv[1], "rb") as f:
            reader = make_reader(f)
            for record in reader.iter_metadata():
                metadata_names.append(record.name)
            for schema, channel, message in reader.iter_messages():
                topic = channel.topic
                counts[topic] = counts.get(topic, 0) + 1
                if channel.id not in validators:
                    validators[channel.id] = validator_for(schema, channel, fail)
                validator = validators[channel.id]
                if validator is None:
                    continue
                if validator[0] == "cdr":
                    check_cdr(validator[1], topic, message, counts[topic] - 1, fail)
                    continue
                validator = validator[1]
                try:
                    doc = json.loads(message.data)
                except ValueError as e:
                    fail({"topic": topic, "log_time": message.log_time, "error": f"not JSON: {e}"})
                    continue
                for err in validator.iter_errors(doc):
                    fail({"topic": topic, "log_time": message.log_time, "path": list(err.path), "error": err.message})
                if topic == "/events" and doc.get("kind") == "stop":
                    stop = doc
    except Exception as e:  # the official reader refused the file
        print(json.dumps({"error": f"{type(e).__name__}: {e}"}))
        return 2

    missing = EXPECTED_METADATA - set(metadata_names)
    if missing:
        fail({"error": f"missing metadata records {sorted(missing)}"})
    if stop is None:
        fail({"error": "no final stop event on /events"})

    print(json.dumps({
        "messages": counts,
        "metadata": metadata_names,
        "failures": failures,
        "failure_count": failure_count,
        "stop": stop,
    }))
    return 0 if failure_count == 0 else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
