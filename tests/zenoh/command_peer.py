"""An independent Zenoh peer on a bridge's endpoint (eclipse-zenoh from
PyPI): with or without a user and password, it listens for the bridge's
exported poses and puts position commands on flightstack/<vehicle>/position-command,
packed by the layout in docs/file-formats.md ("Zenoh bridge"):

- --fresh commands stamped now, sequence 1, 2, ...;
- then one stamped 2 s in the past (a replayed old sample), sequence 1000;
- then the last fresh one again, as sent (a duplicate: a retransmission);
- then one with no timestamp at all, sequence 2000.

    python3 tests/zenoh/command_peer.py --connect tcp/127.0.0.1:7447 [--user U --password P]

Prints one JSON line: {"poses": N, "fresh_sent": N, "session": true|false}.
"""

import argparse
import datetime
import json
import struct
import time

import zenoh

from peer_config import client_config

# PositionCommand: header (timestamp_ns, sequence), position_m[3],
# velocity_ff_mps[3], yaw_rad, segment_id, phase, 3 bytes of padding.
COMMAND = struct.Struct("<2Q7dIB3x")
ENCODING = "application/octet-stream;flightstack.PositionCommand"
HOLDING = 2


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--connect", required=True)
    parser.add_argument("--vehicle", default="cf1")
    parser.add_argument("--user")
    parser.add_argument("--password")
    parser.add_argument("--fresh", type=int, default=50, help="fresh commands to put, 20 ms apart")
    args = parser.parse_args()

    config = client_config(args.connect)
    # A client that cannot open its session gives up after 2 s instead of retrying for ever.
    config.insert_json5("connect/timeout_ms", "2000")
    config.insert_json5("connect/exit_on_failure", "true")
    if args.user:
        config.insert_json5("transport/auth/usrpwd/user", json.dumps(args.user))
        config.insert_json5("transport/auth/usrpwd/password", json.dumps(args.password))
    try:
        session = zenoh.open(config)
    except zenoh.ZError:
        print(json.dumps({"poses": 0, "fresh_sent": 0, "session": False}))
        return
    poses = []
    with session:
        subscriber = session.declare_subscriber(f"flightstack/{args.vehicle}/pose", lambda s: poses.append(s))
        key = f"flightstack/{args.vehicle}/position-command"
        publisher = session.declare_publisher(key, encoding=zenoh.Encoding(ENCODING))
        time.sleep(0.5)

        def put(sequence, stamp):
            payload = COMMAND.pack(0, sequence, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1, HOLDING)  # hold at 1 m
            publisher.put(payload, timestamp=stamp)

        for sequence in range(1, args.fresh + 1):
            last = session.new_timestamp()
            put(sequence, last)
            time.sleep(0.02)
        now = datetime.datetime.now(datetime.timezone.utc)
        put(1000, zenoh.Timestamp(now - datetime.timedelta(seconds=2), last.get_id()))
        put(args.fresh, last)
        put(2000, None)
        time.sleep(0.5)
        subscriber.undeclare()
    print(json.dumps({"poses": len(poses), "fresh_sent": args.fresh, "session": True}))


if __name__ == "__main__":
    main()
