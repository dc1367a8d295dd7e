"""The Zenoh configuration both test clients start from: a client of the
bridge at one endpoint, no multicast scouting (tests talk on loopback only)."""

import json

import zenoh


def client_config(endpoint):
    """A client connecting to `endpoint` (e.g. tcp/127.0.0.1:7447) only."""
    config = zenoh.Config()
    config.insert_json5("mode", json.dumps("client"))
    config.insert_json5("connect/endpoints", json.dumps([endpoint]))
    config.insert_json5("scouting/multicast/enabled", "false")
    return config
