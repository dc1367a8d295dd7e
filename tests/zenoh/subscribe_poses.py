"""A client of its own, independent of flightstack's code: connects to a
bridge's Zenoh endpoint as a Zenoh client (eclipse-zenoh from PyPI), takes
poses from flightstack/<vehicle>/pose and decodes each with `struct` by the
layout in docs/file-formats.md ("Zenoh bridge").

    python3 tests/zenoh/subscribe_poses.py --connect tcp/127.0.0.1:7447 --count 100

Exits 0 after --count poses, each 88 bytes with the encoding naming the
type, a finite position, a unit quaternion and a sequence number above the
one before; otherwise exits 1 saying why.
"""

import argparse
import math
import queue
import struct
import sys
import time

import zenoh

from peer_config import client_config

# Pose: header (timestamp_ns, sequence), position_m[3], orientation_wxyz[4],
# latency_s, rigid_body_id, tracking_valid, 7 bytes of padding.
POSE = struct.Struct("<2Q7dfiB7x")
ENCODING = "application/octet-stream;flightstack.Pose"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--connect", required=True, help="the bridge's Zenoh endpoint, e.g. tcp/127.0.0.1:7447")
    parser.add_argument("--vehicle", default="cf1")
    parser.add_argument("--count", type=int, default=100, help="poses to receive")
    parser.add_argument("--timeout", type=float, default=20.0, help="seconds to wait for them")
    args = parser.parse_args()

    config = client_config(args.connect)
    key = f"flightstack/{args.vehicle}/pose"
    received = queue.Queue()
    with zenoh.open(config) as session:
        # Kept in a name: a subscriber that is dropped is undeclared.
        subscriber = session.declare_subscriber(key, lambda s: received.put((str(s.encoding), s.payload.to_bytes())))
        deadline = time.monotonic() + args.timeout
        poses = []
        while len(poses) < args.count:
            try:
                encoding, payload = received.get(timeout=max(deadline - time.monotonic(), 0.001))
            except queue.Empty:
                fail(f"{len(poses)} of {args.count} poses from {key} within {args.timeout} s")
            if encoding != ENCODING:
                fail(f"encoding {encoding!r}, expected {ENCODING!r}")
            if len(payload) != POSE.size:
                fail(f"a {len(payload)}-byte pose, expected {POSE.size}")
            poses.append(POSE.unpack(payload))
        subscriber.undeclare()

    sequences = [p[1] for p in poses]
    for before, after in zip(sequences, sequences[1:]):
        if after <= before:
            fail(f"sequence {after} after {before}")
    for pose in poses:
        position, orientation = pose[2:5], pose[5:9]
        if not all(math.isfinite(v) for v in position):
            fail(f"position {position}")
        if abs(math.sqrt(sum(q * q for q in orientation)) - 1.0) > 1e-3:
            fail(f"orientation {orientation} is no unit quaternion")
    x, y, z = poses[-1][2:5]
    print(f"{len(poses)} poses from {key}, sequence {sequences[0]}..{sequences[-1]}, last at ({x:.3f}, {y:.3f}, {z:.3f}) m")


def fail(reason):
    print(f"subscribe_poses.py: {reason}", file=sys.stderr)
    sys.exit(1)


if __name__ == "__main__":
    main()
