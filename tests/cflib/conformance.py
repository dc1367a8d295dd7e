#!/usr/bin/env python3
"""Bitcraze's own Python cflib (from PyPI) against `sim-crazyflie`.

Everything here goes through cflib's public API, as a lab user's script
would: its UDP scan, its connect sequence (link source, protocol version,
log and parameter TOCs, memories, every parameter value), parameter writes,
log blocks, the legacy commander, external poses, the high-level commander
and the supervisor. Each check prints its figure; the exit status is the
number of failed checks.

    python3 tests/cflib/conformance.py --uri udp://127.0.0.1:19850

`tests/cflib/run.sh` installs cflib in a virtual environment, starts
`sim-crazyflie` and runs this script (CI does that).
"""

import argparse
import statistics
import sys
import threading
import time

import cflib.crtp
from cflib.crazyflie import Crazyflie
from cflib.crazyflie.log import LogConfig
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie

results = []


def check(name, ok, figure):
    """Records and prints one check."""
    results.append((name, bool(ok)))
    print(f"{'PASS' if ok else 'FAIL'}  {name}: {figure}", flush=True)


class Telemetry:
    """The newest logged values and every sample's arrival, from one 100 Hz block."""

    VARIABLES = [
        ("stabilizer.roll", "float"),
        ("stateEstimate.x", "float"),
        ("stateEstimate.y", "float"),
        ("stateEstimate.z", "float"),
        ("fsAtt.m1", "uint16_t"),
        ("fsAtt.m2", "uint16_t"),
        ("fsAtt.m3", "uint16_t"),
        ("fsAtt.m4", "uint16_t"),
    ]

    def __init__(self, cf):
        self.lock = threading.Lock()
        self.latest = {}
        self.arrivals = []
        self.history = []
        config = LogConfig(name="conformance", period_in_ms=10)
        for name, fetch_as in self.VARIABLES:
            config.add_variable(name, fetch_as)
        cf.log.add_config(config)
        config.data_received_cb.add_callback(self._sample)
        config.start()
        self.config = config

    def _sample(self, _timestamp, data, _config):
        with self.lock:
            self.latest = dict(data)
            now = time.monotonic()
            self.arrivals.append(now)
            self.history.append((now, dict(data)))

    def value(self, name):
        with self.lock:
            return self.latest.get(name)

    def since(self, t0):
        with self.lock:
            return [d for (t, d) in self.history if t >= t0]

    def motors(self):
        with self.lock:
            return [self.latest.get(f"fsAtt.m{i}", 0) for i in range(1, 5)]


def feed_external_pose(cf, telemetry, stop):
    """Sends the vehicle's own estimate back as its external pose at 50 Hz,
    as a motion-capture bridge would send Motive's poses."""
    while not stop.is_set():
        pos = [telemetry.value(f"stateEstimate.{axis}") or 0.0 for axis in "xyz"]
        cf.extpos.send_extpose(pos[0], pos[1], pos[2], 0.0, 0.0, 0.0, 1.0)
        time.sleep(0.02)


def wait_for(predicate, timeout_s):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.02)
    return predicate()


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--uri", default="udp://127.0.0.1:19850", help="the simulated Crazyflie (default %(default)s)")
    args = parser.parse_args()

    cflib.crtp.init_drivers()
    t0 = time.monotonic()
    found = [uri for uri, _ in cflib.crtp.scan_interfaces()]
    check("UDP scan finds it", args.uri in found, f"{found} in {time.monotonic() - t0:.2f} s")

    cf = Crazyflie(rw_cache=None)
    t0 = time.monotonic()
    with SyncCrazyflie(args.uri, cf=cf) as scf:
        scf.wait_for_params()
        check("connects (TOCs and every parameter value)", True, f"in {time.monotonic() - t0:.2f} s, "
              f"protocol version {cf.platform.get_protocol_version()}")
        log_names = {f"{g}.{n}" for g, items in cf.log.toc.toc.items() for n in items}
        param_names = {f"{g}.{n}" for g, items in cf.param.toc.toc.items() for n in items}
        wanted_log = {"stabilizer.roll", "stateEstimate.z", "fsAtt.m1", "pm.vbat", "supervisor.info"}
        wanted_param = {"stabilizer.estimator", "kalman.resetEstimation", "flightmode.stabModeYaw",
                        "commander.enHighLevel"}
        check("log TOC", wanted_log <= log_names, f"{len(log_names)} variables, missing {wanted_log - log_names or 'none'}")
        check("parameter TOC", wanted_param <= param_names,
              f"{len(param_names)} parameters, missing {wanted_param - param_names or 'none'}")

        updated = threading.Event()
        cf.param.add_update_callback(group="stabilizer", name="estimator", cb=lambda name, value: updated.set())
        cf.param.set_value("stabilizer.estimator", 2)
        got_echo = updated.wait(2.0)
        updated.clear()
        cf.param.request_param_update("stabilizer.estimator")
        got_read = updated.wait(2.0)
        value = cf.param.get_value("stabilizer.estimator")
        check("sets and reads back stabilizer.estimator = 2 (Kalman)", got_echo and got_read and value == "2",
              f"read back {value!r}")

        telemetry = Telemetry(cf)
        time.sleep(0.5)
        start = time.monotonic()
        time.sleep(5.0)
        n = sum(1 for t in telemetry.arrivals if start <= t < start + 5.0)
        gaps = [b - a for a, b in zip(telemetry.arrivals, telemetry.arrivals[1:]) if a >= start]
        check("a 100 Hz log block over 5 s delivers at least 95 %", n >= 475,
              f"{n} of 500 samples, median gap {1000 * statistics.median(gaps):.1f} ms")

        stop_feeding = threading.Event()
        feeder = threading.Thread(target=feed_external_pose, args=(cf, telemetry, stop_feeding), daemon=True)
        feeder.start()
        time.sleep(0.5)
        resting_z = telemetry.value("stateEstimate.z")
        cf.high_level_commander.takeoff(0.3, 2.0)
        time.sleep(3.5)
        z = telemetry.value("stateEstimate.z")
        check("high-level take-off to 0.3 m (external pose fed)", z is not None and abs(z - 0.3) < 0.05,
              f"at {z:.3f} m after 3.5 s")

        recent = telemetry.since(time.monotonic() - 0.5)
        hover = statistics.mean(statistics.mean(d[f"fsAtt.m{i}"] for i in range(1, 5)) for d in recent)
        cf.commander.send_setpoint(0, 0, 0, 0)
        t_roll = time.monotonic()
        # The thesis's attitude law reaches 63 % of a step in about 0.35 s (a
        # lockstep step response: 5.9 deg at 0.3 s, 9.2 at 0.8, 9.9 at 1.5).
        reached = None
        while time.monotonic() - t_roll < 1.2:
            cf.commander.send_setpoint(10.0, 0.0, 0.0, int(hover))
            if reached is None and (telemetry.value("stabilizer.roll") or 0.0) > 9.0:
                reached = time.monotonic() - t_roll
            time.sleep(0.01)
        rolls = [d["stabilizer.roll"] for d in telemetry.since(t_roll + 1.0)]
        check("legacy setpoints with a 10-degree roll show in the logged roll",
              reached is not None and rolls and abs(statistics.mean(rolls) - 10.0) < 1.0,
              f"{statistics.mean(rolls):.1f} deg on average from 1.0 to 1.2 s, 9 deg reached after "
              f"{reached if reached is None else f'{reached:.2f} s'} (thrust {int(hover)} PWM)")

        cf.high_level_commander.land(0.0, 3.0)
        landed = wait_for(lambda: max(telemetry.motors()) == 0, 6.0)
        time.sleep(0.5)
        z = telemetry.value("stateEstimate.z")
        check("high-level land ends on the floor with the motors off",
              landed and z is not None and abs(z - resting_z) < 0.01,
              f"at {z:.3f} m (resting before take-off at {resting_z:.3f} m), motors {telemetry.motors()}")
        stop_feeding.set()
        feeder.join()

        cf.supervisor.send_emergency_stop()
        time.sleep(0.1)
        locked = cf.supervisor.is_locked
        cf.commander.send_setpoint(0, 0, 0, 0)
        t_lock = time.monotonic()
        while time.monotonic() - t_lock < 0.5:
            cf.commander.send_setpoint(0.0, 0.0, 0.0, 45000)
            time.sleep(0.01)
        spun = max((max(d[f"fsAtt.m{i}"] for i in range(1, 5)) for d in telemetry.since(t_lock)), default=0)
        check("an emergency stop locks the motors until restart", locked and spun == 0,
              f"supervisor says locked: {locked}; largest motor command after it {spun}")
        telemetry.config.stop()

    failed = [name for name, ok in results if not ok]
    print(f"{len(results) - len(failed)} passed, {len(failed)} failed")
    return len(failed)


if __name__ == "__main__":
    sys.exit(main())
