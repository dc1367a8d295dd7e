#!/usr/bin/env python3
"""Opens a flightstack MCAP recording with the Python `mcap` reader and checks
each stream's rate: every channel has a schema, every message parses as JSON,
and the rates given as TOPIC=HZ[:TOLERANCE] hold. A rate is the publisher's:
how far the samples' sequence numbers advanced over their span, so samples a
loaded recorder did not keep still count; they must also come in order.

    python3 tests/check_mcap.py out.mcap /cf1/setpoint=200:2 /cf1/position-command=50:1 /cf1/pose=120:3

A VEHICLE=HZ:TOLERANCE:MS expectation (no leading slash) checks the
vehicle's controller from the recorded samples' own fields: its deadline steps
(controller telemetry with trigger 0) at HZ less the deadlines the controller
counted as missed (its telemetry's deadline_misses: a loaded machine may
miss some, and the design promises they are counted), and for each pose the first
setpoint computed from it (the setpoint's pose_timestamp_ns) published within
MS of mocap receiving the pose's NatNet datagram (the pose's capture time plus
its latency_s) at the median; the 99th percentile is printed:

    python3 tests/check_mcap.py out.mcap /cf1/pose=120:3 cf1=200:2:0.5

With --summary it checks the rates of `flightstack launch --json`'s summary instead:

    python3 tests/check_mcap.py --summary summary.json cf1/pose=120:3
"""

import json
import math
import sys

from mcap.reader import make_reader


def rate_of(times):
    span = (max(times) - min(times)) * 1e-9 if len(times) > 1 else 0.0
    return (len(times) - 1) / span if span > 0 else 0.0


def publisher_rate(times, samples):
    """The publisher's rate (Hz) from the samples' header sequence numbers
    over the span of their publish times, and how many came out of order."""
    sequences = [s["header"]["sequence"] for s in samples if "header" in s]
    span = (max(times) - min(times)) * 1e-9 if len(times) > 1 else 0.0
    if len(sequences) < 2 or span <= 0:
        return rate_of(times), 0
    out_of_order = sum(1 for a, b in zip(sequences, sequences[1:]) if b <= a)
    return (sequences[-1] - sequences[0]) / span, out_of_order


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


def percentile(values, q):
    """Nearest rank."""
    ordered = sorted(values)
    return ordered[max(0, math.ceil(q * len(ordered)) - 1)]


def check_controller(vehicle, target, samples):
    """The deadline steps' rate (against HZ less the deadlines counted as
    missed) and the median of NatNet datagram to first setpoint."""
    hz, tolerance, limit_ms = (float(v) for v in target.split(":"))
    steps = [t for t in samples.get(f"/{vehicle}/controller-telemetry", []) if t["trigger"] == 0]
    deadlines = [t["header"]["timestamp_ns"] for t in steps]
    span_s = (max(deadlines) - min(deadlines)) * 1e-9 if len(deadlines) > 1 else 0.0
    missed_per_s = (steps[-1]["deadline_misses"] - steps[0]["deadline_misses"]) / span_s if span_s > 0 else 0.0
    received = {p["header"]["timestamp_ns"]: p["header"]["timestamp_ns"] + p["latency_s"] * 1e9 for p in samples.get(f"/{vehicle}/pose", [])}
    delays = {}
    for sp in samples.get(f"/{vehicle}/setpoint", []):
        pose = sp["pose_timestamp_ns"]
        if pose in received and pose not in delays:
            delays[pose] = (sp["header"]["timestamp_ns"] + sp["compute_ns"] - received[pose]) * 1e-6
    rate = rate_of(deadlines)
    median, p99 = (percentile(list(delays.values()), q) if delays else float("inf") for q in (0.5, 0.99))
    print(f"{vehicle}: deadline steps {rate:.2f} Hz, {missed_per_s:.2f} a second missed; {len(delays)} poses, each to its first setpoint: median {median:.3f} ms, p99 {p99:.3f} ms")
    failed = abs(rate + missed_per_s - hz) > tolerance or median > limit_ms
    if failed:
        print(f"FAIL {vehicle}: expected deadline steps and missed deadlines at {hz} +- {tolerance} Hz together and a median <= {limit_ms} ms")
    return failed


def main(path, expectations):
    stamps, samples = {}, {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages():
            if schema is None or schema.encoding != "jsonschema":
                raise SystemExit(f"{channel.topic}: no jsonschema schema")
            samples.setdefault(channel.topic, []).append(json.loads(message.data))
            stamps.setdefault(channel.topic, []).append(message.publish_time)
    published = {topic: publisher_rate(times, samples[topic]) for topic, times in stamps.items()}
    for topic, times in sorted(stamps.items()):
        rate, out_of_order = published[topic]
        print(f"{topic:<32} {len(times):>7} messages {rate_of(times):>8.2f} Hz kept, {rate:>8.2f} Hz published")
    rates = [e for e in expectations if e.startswith("/")]
    disordered = [t for t in (e.partition("=")[0] for e in rates) if published.get(t, (0, 0))[1] > 0]
    for topic in disordered:
        print(f"FAIL {topic}: {published[topic][1]} samples out of order")
    controllers = [e.partition("=") for e in expectations if not e.startswith("/")]
    failed = [check_controller(vehicle, target, samples) for vehicle, _, target in controllers]
    rates_failed = check({topic: rate for topic, (rate, _) in published.items()}, rates)
    return max([rates_failed, int(bool(disordered)), *map(int, failed)])


if __name__ == "__main__":
    if len(sys.argv) < 2:
        raise SystemExit(__doc__)
    if sys.argv[1] == "--summary":
        sys.exit(check_summary(sys.argv[2], sys.argv[3:]))
    sys.exit(main(sys.argv[1], sys.argv[2:]))
