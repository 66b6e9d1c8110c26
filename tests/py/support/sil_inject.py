"""Bad-message injector for tests/py/test_sil_lcm.py (run inside the test's private network
namespace, next to a SIL plant and firmware; never on a shared network).

Listens to the plant's FLEXARM_SAMPLE and the firmware's FLEXARM_COMMAND and, once the run is
under way, publishes every `--interval-ms` (with random jitter, so the injections fall at
every phase of the control cycle) one bad message, cycling through:
  - on FLEXARM_SAMPLE: random bytes (undecodable), a copy of the latest real sample with one
    field NaN (decodable, invalid), and the exact bytes of a real sample of an old tick
    (decodable, a duplicate);
  - on FLEXARM_COMMAND (only with --commands): random bytes, and the exact bytes of an old
    real command (a duplicate).
Writes what it sent as JSON to --out. Usage:
  python sil_inject.py --lcm-py DIR --out COUNTS.json [--duration S] [--interval-ms MS] [--commands]
                       [--kinds K1,K2]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import select
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "tools"))
from flexarm_py.supervisor import network  # noqa: E402

URL = network.LCM_URL
SAMPLE = "FLEXARM_SAMPLE"
COMMAND = "FLEXARM_COMMAND"
START_AFTER_TICK = 100   # inject only once the loop runs (the firmware has accepted samples)
DUP_AGE_TICKS = 50       # duplicates are of a tick this much older than the newest


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--lcm-py", required=True, help="directory of the generated python package `flexarm`")
    ap.add_argument("--out", required=True)
    ap.add_argument("--duration", type=float, default=1.0, help="seconds of injection")
    ap.add_argument("--interval-ms", type=float, default=5.0)
    ap.add_argument("--commands", action="store_true", help="also inject on FLEXARM_COMMAND")
    ap.add_argument("--kinds", help="comma-separated subset of sample_garbage,sample_nan,sample_dup,"
                                    "command_garbage,command_dup (default: all of the enabled channels)")
    ap.add_argument("--wait-s", type=float, default=10.0, help="give up if the run has not started by then")
    args = ap.parse_args()
    sys.path.insert(0, args.lcm_py)
    import lcm
    from flexarm import actuator_cmd_t, sensor_sample_t

    rng = random.Random(1234)
    lc = lcm.LCM(URL)
    real_samples: dict[int, bytes] = {}
    real_cmds: dict[int, bytes] = {}
    newest = {"sample": -1, "cmd": -1}
    sent_by_us: set[bytes] = set()

    def on_sample(_ch: str, data: bytes) -> None:
        if data in sent_by_us:
            return  # our own injection, looped back
        try:
            m = sensor_sample_t.decode(data)
        except Exception:
            return
        if m.tick > newest["sample"] and math.isfinite(m.t_s):
            newest["sample"] = m.tick
            real_samples[m.tick] = data
            real_samples.pop(m.tick - 2 * DUP_AGE_TICKS, None)

    def on_cmd(_ch: str, data: bytes) -> None:
        if data in sent_by_us:
            return
        try:
            m = actuator_cmd_t.decode(data)
        except Exception:
            return
        if m.tick > newest["cmd"]:
            newest["cmd"] = m.tick
            real_cmds[m.tick] = data
            real_cmds.pop(m.tick - 2 * DUP_AGE_TICKS, None)

    if lc.subscribe(SAMPLE, on_sample) is None or lc.subscribe(COMMAND, on_cmd) is None:
        print("sil_inject: cannot subscribe (LCM self-test failed?)", file=sys.stderr)
        return 4
    fd = lc.fileno()

    def pump(timeout_s: float) -> None:
        end = time.monotonic() + timeout_s
        while True:
            left = end - time.monotonic()
            r, _, _ = select.select([fd], [], [], max(left, 0.0))
            if r:
                lc.handle()
            if left <= 0:
                return

    t_wait = time.monotonic()
    wants_cmds = args.commands or bool(args.kinds and "command" in args.kinds)
    while newest["sample"] < START_AFTER_TICK or (wants_cmds and newest["cmd"] < START_AFTER_TICK):
        if time.monotonic() - t_wait > args.wait_s:
            print("sil_inject: the run did not start", file=sys.stderr)
            return 3
        pump(0.01)

    counts = {"sample_garbage": 0, "sample_nan": 0, "sample_dup": 0, "command_garbage": 0, "command_dup": 0,
              "first_tick": newest["sample"]}
    kinds = ["sample_garbage", "sample_nan", "sample_dup"]
    if args.commands:
        kinds += ["command_garbage", "command_dup"]
    if args.kinds:
        kinds = args.kinds.split(",")
    t_end = time.monotonic() + args.duration
    i = 0
    while time.monotonic() < t_end:
        kind = kinds[i % len(kinds)]
        i += 1
        if kind.endswith("garbage"):
            data = os.urandom(rng.choice([1, 7, 40, 141, 149, 300]))
        elif kind == "sample_nan":
            m = sensor_sample_t.decode(real_samples[newest["sample"]])
            field = rng.choice(["t_s", "grip_force_N", "base_pose", "joint_angle", "modal_rate"])
            value = getattr(m, field)
            if isinstance(value, (list, tuple)):  # decoded arrays are tuples
                value = list(value)
                value[rng.randrange(len(value))] = math.nan
                setattr(m, field, value)
            else:
                setattr(m, field, math.nan)
            data = m.encode()
        else:
            table = real_samples if kind == "sample_dup" else real_cmds
            newest_tick = newest["sample" if kind == "sample_dup" else "cmd"]
            old = max(t for t in table if t <= newest_tick - DUP_AGE_TICKS) if any(
                t <= newest_tick - DUP_AGE_TICKS for t in table) else min(table)
            data = table[old]
        sent_by_us.add(data)
        lc.publish(SAMPLE if kind.startswith("sample") else COMMAND, data)
        counts[kind] += 1
        pump(args.interval_ms * 1e-3 * rng.uniform(0.5, 1.5))
    counts["last_tick"] = newest["sample"]
    with open(args.out, "w") as f:
        json.dump(counts, f)
    return 0


if __name__ == "__main__":
    sys.exit(main())
