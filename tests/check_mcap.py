#!/usr/bin/env python3
"""Opens a flightstack MCAP recording with the Python `mcap` reader and checks
each stream's rate: every channel has a schema, every message parses as JSON,
and the rates given as TOPIC=HZ[:TOLERANCE] hold.

    python3 tests/check_mcap.py out.mcap /cf1/setpoint=200:2 /cf1/position-command=50:1 /cf1/pose=120:3
"""

import json
import sys

from mcap.reader import make_reader


def main(path, expectations):
    stamps = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages():
            if schema is None or schema.encoding != "jsonschema":
                raise SystemExit(f"{channel.topic}: no jsonschema schema")
            json.loads(message.data)
            stamps.setdefault(channel.topic, []).append(message.publish_time)
    for topic, times in sorted(stamps.items()):
        span = (max(times) - min(times)) * 1e-9
        rate = (len(times) - 1) / span if span > 0 else 0.0
        print(f"{topic:<32} {len(times):>7} messages {rate:>8.2f} Hz")
    failed = False
    for expectation in expectations:
        topic, _, target = expectation.partition("=")
        hz, _, tolerance = target.partition(":")
        times = stamps.get(topic, [])
        span = (max(times) - min(times)) * 1e-9 if len(times) > 1 else 0.0
        rate = (len(times) - 1) / span if span > 0 else 0.0
        if abs(rate - float(hz)) > float(tolerance or 1):
            print(f"FAIL {topic}: {rate:.2f} Hz, expected {hz} +- {tolerance or 1}")
            failed = True
    return 1 if failed else 0


if __name__ == "__main__":
    if len(sys.argv) < 2:
        raise SystemExit(__doc__)
    sys.exit(main(sys.argv[1], sys.argv[2:]))
