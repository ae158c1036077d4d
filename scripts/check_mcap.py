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
   "failure_count": n, "stop": {stop event} | null,
   "first": {frame topic: its frame k = 0 as JSON, CDR decoded, NaN as null}}

`first` lets a caller compare the two encodings of one run as this reader
decodes them.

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
    """("json", JSON Schema validator) or ("cdr", (ROS 2 decoder, layout)) for a channel, or None."""
    topic = channel.topic
    if schema is None:
        fail({"topic": topic, "error": "channel has no schema"})
        return None
    if channel.message_encoding == "json" and schema.encoding == "jsonschema":
        spec = json.loads(schema.data)
        jsonschema.Draft202012Validator.check_schema(spec)
        return ("json", jsonschema.Draft202012Validator(spec))
    if channel.message_encoding == "cdr" and schema.encoding == "ros2msg":
        try:
            return ("cdr", (CDR_DECODERS.decoder_for("cdr", schema), cdr_layout(schema.data.decode())))
        except Exception as e:
            fail({"topic": topic, "error": f"ros2msg schema {schema.name!r} does not parse: {type(e).__name__}: {e}"})
            return None
    fail({"topic": topic, "error": "channel is neither json with a jsonschema schema nor cdr with a ros2msg one"})
    return None


CDR_DECODERS = DecoderFactory()
CDR_LE = b"\x00\x01\x00\x00"
PRIMITIVE_BYTES = {"uint64": 8, "float64": 8, "bool": 1}


def cdr_layout(text):
    """(message length, offsets of the bools) of a heli ros2msg schema: its
    primitives in order, nested types expanded, each aligned to its size
    after the 4-byte encapsulation header (src/log/schema.rs, "Encodings")."""
    sections = text.split("=" * 80 + "\n")
    defs = {}
    for section in sections[1:]:
        head, _, body = section.partition("\n")
        defs[head.removeprefix("MSG: ")] = body

    def fields(body):
        for line in body.splitlines():
            line = line.split("#", 1)[0].strip()
            if line:
                ty, name = line.split()
                yield ty, name

    offset, bools = 0, []

    def walk(body):
        nonlocal offset
        for ty, _ in fields(body):
            if ty in PRIMITIVE_BYTES:
                size = PRIMITIVE_BYTES[ty]
                offset += -offset % size
                if ty == "bool":
                    bools.append(4 + offset)
                offset += size
            else:
                walk(defs[ty])

    walk(sections[0])
    return 4 + offset, bools


def plain(value):
    """A decoded ROS 2 message as JSON-like data, NaN as None (JSON's null)."""
    if hasattr(value, "__slots__"):
        return {k: plain(getattr(value, k)) for k in value.__slots__}
    if isinstance(value, float) and value != value:
        return None
    return value


def check_cdr(validator, topic, message, index, fail):
    """A CDR frame message has its schema's length, header and 0/1 flags,
    decodes with the ROS 2 decoder, and its `k` is the message's index;
    returns it decoded."""
    decode, (length, bools) = validator
    data = message.data
    where = {"topic": topic, "log_time": message.log_time}
    if len(data) != length or data[:4] != CDR_LE or any(data[b] > 1 for b in bools if b < len(data)):
        fail({**where, "error": f"{len(data)} bytes starting {data[:4].hex()}, where the schema gives {length} "
              f"starting {CDR_LE.hex()} with flag bytes 0 or 1"})
        return None
    try:
        decoded = plain(decode(data))
    except Exception as e:
        fail({**where, "error": f"not CDR of its schema: {e}"})
        return None
    if decoded.get("k") != index:
        fail({**where, "error": f"k = {decoded.get('k')}, expected {index}"})
    return decoded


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
    first = {}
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
                    doc = check_cdr(validator[1], topic, message, counts[topic] - 1, fail)
                    if doc is not None and doc["k"] == 0:
                        first[topic] = doc
                    continue
                validator = validator[1]
                try:
                    doc = json.loads(message.data)
                except ValueError as e:
                    fail({"topic": topic, "log_time": message.log_time, "error": f"not JSON: {e}"})
                    continue
                for err in validator.iter_errors(doc):
                    fail({"topic": topic, "log_time": message.log_time, "path": list(err.path), "error": err.message})
                if doc.get("k") == 0 and topic not in ("/events", "/log", "/tf"):
                    first[topic] = doc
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
        "first": first,
    }))
    return 0 if failure_count == 0 else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
