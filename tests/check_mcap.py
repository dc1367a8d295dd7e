#!/usr/bin/env python3
"""Opens a flightstack MCAP recording with the Python `mcap` reader and checks
each stream's rate: every channel has a schema, every message parses as JSON,
and the rates given as TOPIC=HZ[:TOLERANCE] hold.

    python3 tests/check_mcap.py out.mcap /cf1/setpoint=200:2 /cf1/position-command=50:1 /cf1/pose=120:3

With --summary it checks the rates of `flightstack launch --json`'s summary instead:

    python3 tests/check_mcap.py --summary summary.json cf1/setpoint=200:2
"""

import json
import sys

from mcap.reader import make_reader


def rate_of(times):
    span = (max(times) - min(times)) * 1e-9 if len(times) > 1 else 0.0
    return (len(times) - 1) / span if span > 0 else 0.0


def check(rates, expectations):
    failed = False
    for expectation in expectations:
        topic, _, target = expectation.partition("=")
        hz, _, tolerance = target.partition(":")
        rate = rates.get(topic, 0.0)
        if abs(rate - float(hz)) > float(tolerance or 1):
            print(f"FAIL {topic}: {rate:.2f} Hz, expected {hz} +- {tolerance or 1}")
            failed = True
    return 1 if failed else 0


def check_summary(path, expectations):
    with open(path) as f:
        streams = json.load(f)["streams"]
    for name, s in sorted(streams.items()):
        print(f"{name:<32} {s['count']:>7} samples {s['rate_hz']:>8.2f} Hz")
    return check({name: s["rate_hz"] for name, s in streams.items()}, expectations)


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
        print(f"{topic:<32} {len(times):>7} messages {rate_of(times):>8.2f} Hz")
    return check({topic: rate_of(times) for topic, times in stamps.items()}, expectations)


if __name__ == "__main__":
    if len(sys.argv) < 2:
        raise SystemExit(__doc__)
    if sys.argv[1] == "--summary":
        sys.exit(check_summary(sys.argv[2], sys.argv[3:]))
    sys.exit(main(sys.argv[1], sys.argv[2:]))
