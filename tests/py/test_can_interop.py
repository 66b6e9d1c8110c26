"""Interop of the C++ CAN transport with the unmodified python-can udp_multicast bus, cantools
and the python-can logger, over real sockets, each test inside a fresh private network
namespace (`unshare -n`, lo up with multicast routed over it: docs/sil.md), so no
datagram leaves it. Skipped as a whole when `unshare -n` does not work here.

- C++ -> python: build/release/tests/cpp/flexarm_can_probe sends RUN_CONTROL, heartbeats and per
  tick SYNC, a SensorSample as node frames and an ActuatorCommand; an unmodified
  can.Bus(interface="udp_multicast", channel="239.74.163.2") receives every frame and cantools
  decodes it with the DBC to the values sent, within the stated quantization (FD: float32
  exact; classical: half a scale step), with valid E2E CRCs and counters;
- python -> C++: python-can sends frames encoded by cantools (E2E computed in Python); the C++
  receiver assembles the samples and commands bit for bit as cantools decodes them;
- malformed datagrams from a raw UDP socket are rejected and counted by the C++ receiver (and
  by python-can), which keeps working;
- `python -m can.logger` records C++ frames (SIGINT) and `tools/flexarm can decode` decodes them;
  `tools/flexarm can log` (.asc, .blf) and `can monitor` (also with --netns NAME);
- the socket gtests (test_can_udp_bus, test_can_no_allocation) inside the namespace.

This file is also the program run inside the namespace: `python test_can_interop.py
--netns-child SCENARIO ARGS...` prints `RESULT <json>` as its last line.
"""

from __future__ import annotations

import json
import math
import os
import queue
import random
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple

from support.netns import NETNS_SETUP, netns_problem  # noqa: E402
from support.paths import BUILD_DIR, FRONT_DOOR, REPO
PROBE = BUILD_DIR / "tests" / "cpp" / "flexarm_can_probe"
GTEST_DIR = BUILD_DIR / "tests" / "cpp"
sys.path.insert(0, str(REPO / "tools"))

from flexarm_py.can import dbc as can_dbc  # noqa: E402
from flexarm_py.supervisor import network  # noqa: E402

GROUP, PORT = network.CAN_GROUP, network.CAN_PORT


# ============================================================================================
# The namespace side (runs as `python test_can_interop.py --netns-child ...`)
# ============================================================================================

class Lines:
    """Lines of a child's stream, read by a thread, awaited with a timeout."""

    def __init__(self, stream: Any) -> None:
        self.q: "queue.Queue[Optional[str]]" = queue.Queue()
        self.all: List[str] = []
        threading.Thread(target=self._read, args=(stream,), daemon=True).start()

    def _read(self, stream: Any) -> None:
        for line in stream:
            self.q.put(line.rstrip("\n"))
        self.q.put(None)

    def wait_for(self, prefix: str, timeout: float = 10.0) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            try:
                line = self.q.get(timeout=max(0.0, end - time.monotonic()))
            except queue.Empty:
                return False
            if line is None:
                return False
            self.all.append(line)
            if line.startswith(prefix):
                return True
        return False

    def rest(self, timeout: float = 10.0) -> List[str]:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            try:
                line = self.q.get(timeout=max(0.0, end - time.monotonic()))
            except queue.Empty:
                break
            if line is None:
                break
            self.all.append(line)
        return self.all


def field_value(obj: Dict[str, Any], field: str) -> float:
    if "[" in field:
        name, idx = field[:-1].split("[")
        return float(obj[name][int(idx)])
    return float(obj[field])


def f32(x: float) -> float:
    return struct.unpack("<f", struct.pack("<f", x))[0]


def analyze_bus(profile: str, msgs: List[Any], sent: Dict[int, Dict[str, Any]]) -> Dict[str, Any]:
    """Decodes python-can messages with cantools and the DBC and compares them with what was sent."""
    import cantools

    db = cantools.database.load_file(str(can_dbc.dbc_path(profile)))
    fields = can_dbc.SIGNAL_FIELDS[profile]
    res: Dict[str, Any] = {"frames": len(msgs), "decoded": 0, "e2e_bad": 0, "counter_bad": 0, "wrong_format": 0,
                           "values_checked": 0, "mismatches": [], "syncs": 0, "ticklow_bad": 0, "per_name": {},
                           "mode_safe": 0, "max_rel_err_fd": 0.0, "max_err_over_tol_classic": 0.0}
    last_counter: Dict[int, int] = {}
    tick = -1
    for msg in msgs:
        m = db.get_message_by_frame_id(msg.arbitration_id)
        data = bytes(msg.data)
        if bool(msg.is_fd) != m.is_fd or msg.is_extended_id or len(data) != m.length or \
                (m.is_fd and not msg.bitrate_switch):
            res["wrong_format"] += 1
        values = m.decode(data, decode_choices=False)
        res["decoded"] += 1
        res["per_name"][m.name] = res["per_name"].get(m.name, 0) + 1
        if can_dbc.e2e_crc(can_dbc.data_id(m), data) != values["Crc"]:
            res["e2e_bad"] += 1
        prev = last_counter.get(m.frame_id)
        if prev is not None and values["Counter"] != (prev + 1) % 16:
            res["counter_bad"] += 1
        last_counter[m.frame_id] = values["Counter"]
        if m.name == "SYNC":
            tick = values["Tick"]
            res["syncs"] += 1
            continue
        if m.name not in fields:
            continue
        if "TickLow" in values and values["TickLow"] != tick % 65536:
            res["ticklow_bad"] += 1
        is_cmd = m.name in can_dbc.COMMAND_FRAMES[profile]
        ref = sent[tick]["command" if is_cmd else "sample"]
        if is_cmd and values["Mode"] != ref["mode"]:
            res["mismatches"].append((tick, m.name, "Mode", values["Mode"], ref["mode"]))
        if is_cmd and values["Mode"] == 1:
            res["mode_safe"] += 1
        for sig, field in fields[m.name].items():
            x, y = field_value(ref, field), values[sig]
            res["values_checked"] += 1
            if profile == "fd":
                ok = y == f32(x) and abs(y - x) <= abs(x) * 2.0 ** -24
                if x != 0:
                    res["max_rel_err_fd"] = max(res["max_rel_err_fd"], abs(y - x) / abs(x))
            else:
                tol = m.get_signal_by_name(sig).scale / 2
                ok = abs(y - x) <= tol * (1 + 1e-9)
                res["max_err_over_tol_classic"] = max(res["max_err_over_tol_classic"], abs(y - x) / tol)
            if not ok and len(res["mismatches"]) < 10:
                res["mismatches"].append((tick, m.name, sig, y, x))
    return res


def child_cpp_to_python(profile: str, ticks: str) -> Dict[str, Any]:
    import can

    bus = can.Bus(interface="udp_multicast", channel=GROUP)  # unmodified python-can, default port
    out = tempfile.NamedTemporaryFile("w+", suffix=".jsonl", delete=False)
    p = subprocess.Popen([str(PROBE), "send", "--profile", profile, "--ticks", ticks, "--gap-us", "2000"], stdout=out)
    msgs: List[Any] = []
    py_errors = 0
    while True:
        try:
            m = bus.recv(timeout=0.3)
        except can.CanOperationError:
            py_errors += 1
            continue
        if m is not None:
            msgs.append(m)
        elif p.poll() is not None:
            break
    bus.shutdown()
    out.seek(0)
    lines = [json.loads(line) for line in out.read().splitlines()]
    os.unlink(out.name)
    sent = {row["tick"]: row for row in lines if "tick" in row}
    res = analyze_bus(profile, msgs, sent)
    res.update(probe_rc=p.returncode, python_can_errors=py_errors, sent_frames=lines[-1]["sent"], ticks=len(sent))
    return res


def _random_sample(rng: random.Random, k: int) -> Dict[str, Any]:
    return {"tick": k, "base_pose": [rng.uniform(1.4, 1.6), rng.uniform(-2e-3, 2e-3), rng.uniform(-0.2, 0.2)],
            "base_rate": [rng.uniform(-3e-3, 3e-3), rng.uniform(-3e-3, 3e-3), rng.uniform(-0.13, 0.13)],
            "joint_angle": [rng.uniform(2.8, 3.1), rng.uniform(-1.8, -1.1), rng.uniform(-1.7, -1.1)],
            "joint_rate": [rng.uniform(-0.6, 0.6) for _ in range(3)],
            "modal_coord": [rng.uniform(-8e-3, 8e-3), rng.uniform(-3e-5, 3e-5)],
            "modal_rate": [rng.uniform(-0.25, 0.25), rng.uniform(-2e-3, 2e-3)],
            "grip_force_N": rng.uniform(0, 12), "hook_pos_m": rng.uniform(0.999, 1.0),
            "hook_rate_mps": rng.uniform(-0.08, 0.003)}


def _random_command(rng: random.Random, k: int) -> Dict[str, Any]:
    return {"tick": k, "tau_Nm": [rng.uniform(-400, 400) for _ in range(3)],
            "fm_N": [rng.uniform(-50, 50) for _ in range(2)], "uj_N": rng.uniform(0, 40), "mode": k % 5 == 2}


def _encode(db: Any, name: str, values: Dict[str, Any], counters: Dict[int, int]) -> Tuple[Any, bytes]:
    m = db.get_message_by_name(name)
    full = {s.name: 0 for s in m.signals}
    full.update(values)
    data = bytearray(m.encode(full, strict=True))
    c = counters.get(m.frame_id, 0)
    counters[m.frame_id] = (c + 1) % 16
    return m, bytes(can_dbc.e2e_protect(can_dbc.data_id(m), data, c))


def child_python_to_cpp(profile: str, ticks: str) -> Dict[str, Any]:
    import can
    import cantools

    n = int(ticks)
    db = cantools.database.load_file(str(can_dbc.dbc_path(profile)))
    # until RUN_CONTROL STOP (or 3 s of silence)
    p = subprocess.Popen([str(PROBE), "recv", "--profile", profile, "--ticks", "0", "--timeout-ms", "3000"],
                         stdout=subprocess.PIPE, text=True)
    lines = Lines(p.stdout)
    if not lines.wait_for("READY"):
        return {"error": "probe not ready"}
    bus = can.Bus(interface="udp_multicast", channel=GROUP)
    fields = can_dbc.SIGNAL_FIELDS[profile]
    fd = profile == "fd"
    rng = random.Random(5)
    counters: Dict[int, int] = {}
    expected: Dict[int, Dict[str, Dict[str, float]]] = {}

    def send(name: str, values: Dict[str, Any]) -> Dict[str, Any]:
        m, data = _encode(db, name, values, counters)
        bus.send(can.Message(arbitration_id=m.frame_id, is_extended_id=False, is_fd=fd, bitrate_switch=fd, data=data))
        return dict(m.decode(data, decode_choices=False))

    for k in range(n):
        s, c = _random_sample(rng, k), _random_command(rng, k)
        send("SYNC", {"Tick": k})
        exp: Dict[str, Dict[str, float]] = {"sample": {}, "command": {}}
        for name, sigs in fields.items():
            is_cmd = name in can_dbc.COMMAND_FRAMES[profile]
            src = c if is_cmd else s
            values: Dict[str, Any] = {sig: field_value(src, f) for sig, f in sigs.items()}
            if fd:
                values["TickLow"] = k % 65536
            if is_cmd:
                values["Mode"] = int(c["mode"])
            decoded = send(name, values)
            for sig, f in sigs.items():
                exp["command" if is_cmd else "sample"][f] = decoded[sig]
        exp["command"]["mode"] = int(c["mode"])
        expected[k] = exp
        time.sleep(0.001)
    send("RUN_CONTROL", {"Command": 1, "RunToken": 0, "Tick": n - 1})
    rc = p.wait(timeout=20)
    bus.shutdown()
    out = lines.rest(timeout=5)
    rows = [json.loads(x) for x in out if x.startswith("{")]
    got_samples = [r["sample"] for r in rows if "sample" in r]
    got_commands = [r["command"] for r in rows if "command" in r]
    counters_row = [r["counters"] for r in rows if "counters" in r]
    mismatches: List[Any] = []
    checked = 0
    for kind, got in (("sample", got_samples), ("command", got_commands)):
        for g in got:
            k = g["tick"]
            if g["t_s"] != k / float(db.dbc.attributes["FlexarmTickRateHz"].value):
                mismatches.append((k, kind, "t_s", g["t_s"]))
            for f, v in expected[k][kind].items():
                got_v = float(g["mode"]) if f == "mode" else field_value(g, f)
                checked += 1
                if got_v != v:
                    mismatches.append((k, kind, f, got_v, v))
    return {"probe_rc": rc, "samples": len(got_samples), "commands": len(got_commands), "values_checked": checked,
            "mismatches": mismatches[:10], "counters": counters_row[0] if counters_row else None}


def child_malformed() -> Dict[str, Any]:
    import can
    import cantools
    import msgpack

    from can.interfaces.udp_multicast.utils import pack_message

    p = subprocess.Popen([str(PROBE), "recv", "--profile", "fd", "--ticks", "1", "--timeout-ms", "3000"],
                         stdout=subprocess.PIPE, text=True)
    lines = Lines(p.stdout)
    if not lines.wait_for("READY"):
        return {"error": "probe not ready"}
    pyrx = can.Bus(interface="udp_multicast", channel=GROUP)
    raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    raw.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)  # never beyond this host
    valid = pack_message(can.Message(arbitration_id=0x182, is_extended_id=False, is_fd=True, bitrate_switch=True,
                                     data=bytes(12)))
    d = msgpack.unpackb(valid)

    def variant(**over: Any) -> bytes:
        x = dict(d)
        x.update(over)
        return msgpack.packb(x, use_bin_type=True)

    bad = {"garbage": b"\xde\xad\xbe\xef\x00\x01", "not_a_map": msgpack.packb([1, 2, 3]),
           "unknown_key": variant(priority=7), "data_as_str": variant(data="abcdefghijkl"),
           "dlc_mismatch": variant(dlc=8), "std_id_over_0x7ff": variant(arbitration_id=0x800),
           "truncated": valid[:-5], "trailing_bytes": valid + b"\x00", "oversize": b"\x80" * 5000}
    for b in bad.values():
        raw.sendto(b, (GROUP, PORT))
    py_rejected = 0
    for _ in bad:  # python-can agrees that they are malformed
        try:
            if pyrx.recv(timeout=2.0) is None:
                break
        except can.CanOperationError:
            py_rejected += 1
    # then a valid tick: the receiver still works
    db = cantools.database.load_file(str(can_dbc.dbc_path("fd")))
    counters: Dict[int, int] = {}
    tx = can.Bus(interface="udp_multicast", channel=GROUP)
    s, c = _random_sample(random.Random(1), 0), _random_command(random.Random(2), 0)
    for name, values in [("SYNC", {"Tick": 0})] + [
            (n, {**{sig: field_value(c if n == "ACT_CMD" else s, f) for sig, f in sigs.items()}, "TickLow": 0})
            for n, sigs in can_dbc.SIGNAL_FIELDS["fd"].items()]:
        m, data = _encode(db, name, values, counters)
        tx.send(can.Message(arbitration_id=m.frame_id, is_extended_id=False, is_fd=True, bitrate_switch=True, data=data))
    rc = p.wait(timeout=20)
    out = lines.rest(timeout=5)
    tx.shutdown()
    pyrx.shutdown()
    rows = [json.loads(x) for x in out if x.startswith("{")]
    cnt = [r["counters"] for r in rows if "counters" in r][0]
    return {"probe_rc": rc, "sent_malformed": len(bad), "python_can_rejected": py_rejected, "counters": cnt}


def child_e2e_faults() -> Dict[str, Any]:
    """python-can sends E2E-faulty frames of tick 0; the C++ receiver must reject and count each."""
    import can
    import cantools

    p = subprocess.Popen([str(PROBE), "recv", "--profile", "fd", "--ticks", "0", "--timeout-ms", "3000"],
                         stdout=subprocess.PIPE, text=True)
    lines = Lines(p.stdout)
    if not lines.wait_for("READY"):
        return {"error": "probe not ready"}
    bus = can.Bus(interface="udp_multicast", channel=GROUP)
    db = cantools.database.load_file(str(can_dbc.dbc_path("fd")))
    counters: Dict[int, int] = {}

    def frame(name: str, counter: int, **values: Any) -> bytearray:
        m = db.get_message_by_name(name)
        full = {sg.name: 0 for sg in m.signals}
        full.update(values)
        return can_dbc.e2e_protect(can_dbc.data_id(m), bytearray(m.encode(full)), counter)

    def send(name: str, data: bytes) -> None:
        fid = db.get_message_by_name(name).frame_id
        bus.send(can.Message(arbitration_id=fid, is_extended_id=False, is_fd=True, bitrate_switch=True, data=data))
        time.sleep(0.002)

    send("SYNC", frame("SYNC", 0, Tick=0))
    bad_crc = frame("JD1_STATE", 0, Angle=1.0)
    bad_crc[0] ^= 0x5A
    send("JD1_STATE", bad_crc)                                   # wrong CRC
    send("JD1_STATE", frame("JD1_STATE", 0, Angle=1.0))          # ok
    send("JD1_STATE", frame("JD1_STATE", 0, Angle=2.0))          # repeated counter
    send("JD2_STATE", frame("JD2_STATE", 4, Angle=1.0))          # ok (first)
    send("JD2_STATE", frame("JD2_STATE", 6, Angle=1.0))          # skipped counter (5 lost)
    long = frame("JD3_STATE", 0) + bytearray(4)                   # 16 bytes, CRC valid over them
    long = can_dbc.e2e_protect(can_dbc.data_id(db.get_message_by_name("JD3_STATE")), long, 0)
    send("JD3_STATE", bytes(long))                                # wrong length
    send("BASE_STATE", frame("BASE_STATE", 0, TickLow=7))         # E2E ok, but of another tick
    send("RUN_CONTROL", frame("RUN_CONTROL", 0, Command=1, Tick=0))
    rc = p.wait(timeout=20)
    bus.shutdown()
    rows = [json.loads(x) for x in lines.rest(timeout=5) if x.startswith("{")]
    return {"probe_rc": rc, "counters": [r["counters"] for r in rows if "counters" in r][0],
            "samples": sum(1 for r in rows if "sample" in r)}


def _start(argv: List[str], **env: str) -> Tuple[subprocess.Popen[str], Lines, Lines]:
    p = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env={**os.environ, "PYTHONUNBUFFERED": "1", **env})
    return p, Lines(p.stdout), Lines(p.stderr)


def _probe_send(profile: str, ticks: int) -> List[Dict[str, Any]]:
    r = subprocess.run([str(PROBE), "send", "--profile", profile, "--ticks", str(ticks), "--gap-us", "2000"],
                       capture_output=True, text=True, timeout=60)
    return [json.loads(x) for x in r.stdout.splitlines()]


def child_can_logger(path: str, ticks: str) -> Dict[str, Any]:
    p, out, err = _start([sys.executable, "-m", "can.logger", "-i", "udp_multicast", "-c", GROUP, "-f", path])
    if not out.wait_for("Connected to", timeout=20):
        p.kill()
        return {"error": "can.logger did not start", "stderr": err.rest(1)}
    time.sleep(0.3)
    sent = _probe_send("fd", int(ticks))
    time.sleep(0.5)
    p.send_signal(signal.SIGINT)
    rc = p.wait(timeout=20)
    return {"rc": rc, "sent": sent}


def child_flexarm_log(path: str, ticks: str, stop: str) -> Dict[str, Any]:
    """stop: int (SIGINT), term (SIGTERM) or a duration in seconds (--duration, no signal)."""
    duration = [] if stop in ("int", "term") else ["--duration", stop]
    p, out, err = _start([sys.executable, str(FRONT_DOOR), "can", "log", "--out", path, *duration])
    if not err.wait_for("log: recording", timeout=30):
        p.kill()
        return {"error": "flexarm can log did not start", "stderr": err.rest(1)}
    sent: List[Dict[str, Any]] = []
    if int(ticks) > 0:
        time.sleep(0.2)
        sent = _probe_send("fd", int(ticks))
        time.sleep(0.5)
    if not duration:
        p.send_signal(signal.SIGINT if stop == "int" else signal.SIGTERM)
    rc = p.wait(timeout=30)
    return {"rc": rc, "sent": sent, "stderr": err.rest(2)}


def child_monitor(ticks: str) -> Dict[str, Any]:
    p, out, err = _start([sys.executable, str(FRONT_DOOR), "can", "monitor"])
    if not err.wait_for("monitor: listening", timeout=30):
        p.kill()
        return {"error": "monitor did not start", "stderr": err.rest(1)}
    time.sleep(0.2)
    sent = _probe_send("fd", int(ticks))
    expected = sent[-1]["sent"]
    end = time.monotonic() + 10
    while len(out.all) < expected and time.monotonic() < end:
        out.wait_for("\0", timeout=0.2)  # collect lines
    p.send_signal(signal.SIGINT)
    rc = p.wait(timeout=20)
    return {"rc": rc, "expected": expected, "lines": out.rest(2), "stderr": err.rest(2)}


def child_gtests() -> Dict[str, Any]:
    res = {}
    for binary in ("test_can_udp_bus", "test_can_no_allocation"):
        r = subprocess.run([str(GTEST_DIR / binary)], capture_output=True, text=True, timeout=120)
        res[binary] = {"rc": r.returncode, "skipped": "[  SKIPPED ]" in r.stdout, "tail": r.stdout[-1500:]}
    return res


def netns_child_main(argv: List[str]) -> int:
    scenario, args = argv[0], argv[1:]
    fn = {"cpp_to_python": child_cpp_to_python, "python_to_cpp": child_python_to_cpp, "malformed": child_malformed,
          "e2e_faults": child_e2e_faults,
          "can_logger": child_can_logger, "flexarm_log": child_flexarm_log, "monitor": child_monitor,
          "gtests": child_gtests}[scenario]
    result = fn(*args)  # type: ignore[operator]
    print("RESULT " + json.dumps(result), flush=True)
    return 0


if __name__ == "__main__" and len(sys.argv) > 1 and sys.argv[1] == "--netns-child":
    sys.exit(netns_child_main(sys.argv[2:]))


# ============================================================================================
# The tests (pytest side)
# ============================================================================================

import pytest  # noqa: E402


_NETNS_PROBLEM = netns_problem()
pytestmark = [
    pytest.mark.skipif(_NETNS_PROBLEM is not None, reason=f"no private network namespace here: {_NETNS_PROBLEM}"),
    pytest.mark.skipif(not PROBE.exists(), reason=f"{PROBE} not built (ninja -C {BUILD_DIR})"),
]


def in_netns(scenario: str, *args: str, timeout: float = 120) -> Dict[str, Any]:
    """Runs a scenario of this file in a fresh private network namespace; its RESULT."""
    script = NETNS_SETUP + 'exec "$PY" "$SELF" --netns-child "$@"\n'
    env = {**os.environ, "PY": sys.executable, "SELF": str(Path(__file__).resolve()),
           "FLEXARM_BUILD_DIR": str(BUILD_DIR), "FLEXARM_REPO": str(REPO)}
    p = subprocess.Popen(["unshare", "-n", "sh", "-c", script, "sh", scenario, *args], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, env=env, start_new_session=True)
    try:
        out, err = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        out, err = p.communicate()
        pytest.fail(f"{scenario} did not finish within {timeout} s\nstdout:\n{out}\nstderr:\n{err}")
    results = [line for line in out.splitlines() if line.startswith("RESULT ")]
    assert p.returncode == 0 and results, f"{scenario} failed (exit {p.returncode})\nstdout:\n{out}\nstderr:\n{err}"
    result: Dict[str, Any] = json.loads(results[-1][len("RESULT "):])
    assert "error" not in result, result
    return result


@pytest.mark.parametrize("profile", ["fd", "classic"])
def test_cpp_frames_decode_in_python_can_and_cantools(profile: str) -> None:
    ticks = 60
    r = in_netns("cpp_to_python", profile, str(ticks))
    n_frames_tick = 1 + len(can_dbc.SIGNAL_FIELDS[profile])  # SYNC + node frames + command frames
    assert r["probe_rc"] == 0
    assert r["python_can_errors"] == 0
    assert r["ticks"] == ticks
    assert r["frames"] == r["sent_frames"] == 1 + 8 + ticks * n_frames_tick + 1  # START, heartbeats, ticks, STOP
    assert r["decoded"] == r["frames"]
    assert r["syncs"] == ticks
    assert r["e2e_bad"] == 0 and r["counter_bad"] == 0 and r["wrong_format"] == 0 and r["ticklow_bad"] == 0
    assert r["mismatches"] == []
    n_values = 25  # 19 sample + 6 command values per tick
    assert r["values_checked"] == ticks * n_values
    assert r["mode_safe"] == len([k for k in range(ticks) if k % 7 == 3]) * len(can_dbc.COMMAND_FRAMES[profile])
    if profile == "fd":
        assert r["max_rel_err_fd"] <= 2.0 ** -24
    else:
        assert r["max_err_over_tol_classic"] <= 1.0 + 1e-9


@pytest.mark.parametrize("profile", ["fd", "classic"])
def test_python_can_frames_reach_the_cpp_side(profile: str) -> None:
    ticks = 40
    r = in_netns("python_to_cpp", profile, str(ticks))
    assert r["probe_rc"] == 0
    assert r["samples"] == ticks and r["commands"] == ticks
    assert r["mismatches"] == []
    assert r["values_checked"] == ticks * (19 + 7)
    c = r["counters"]
    assert c["rejected"] == 0 and c["by_reason"] == {}
    assert c["syncs"] == ticks
    n_node = len(can_dbc.SIGNAL_FIELDS[profile])
    assert c["e2e_node_frames"]["ok"] == ticks * n_node
    assert sum(v for k, v in c["e2e_node_frames"].items() if k != "ok") == 0
    assert c["e2e_control_frames"]["ok"] == ticks + 1  # SYNCs and the STOP
    assert c["wrong_tick"] == 0 and c["no_tick"] == 0


def test_malformed_datagrams_are_rejected_and_counted() -> None:
    r = in_netns("malformed")
    assert r["probe_rc"] == 0
    assert r["python_can_rejected"] == r["sent_malformed"]  # python-can's recv() raises for each one too
    c = r["counters"]
    assert c["rejected"] == r["sent_malformed"] == 9
    by = c["by_reason"]
    assert by.get("unknown_key") == 1
    assert by.get("bad_type") == 1          # data as str
    assert by.get("dlc_mismatch") == 1
    assert by.get("id_out_of_range") == 1
    assert by.get("trailing_bytes") == 1
    assert by.get("oversize") == 1
    assert by.get("not_a_map", 0) + by.get("truncated", 0) == 3  # garbage, an array, a cut datagram
    assert c["samples"] == 1 and c["commands"] == 1  # and it still works


def test_e2e_faults_from_python_can_are_rejected_and_counted_by_the_cpp_receiver() -> None:
    r = in_netns("e2e_faults")
    assert r["probe_rc"] == 0
    c = r["counters"]
    assert c["rejected"] == 0  # well-formed datagrams: the E2E layer rejects
    assert c["e2e_node_frames"] == {"ok": 3, "wrong_crc": 1, "repeated": 1, "skipped": 1, "wrong_length": 1,
                                    "stale": 0}
    assert c["wrong_tick"] == 1
    assert r["samples"] == 0 and c["samples"] == 0  # nothing incomplete or faulty was delivered


def test_python_can_logger_records_cpp_frames_and_flexarm_decodes_them(tmp_path: Path) -> None:
    log = tmp_path / "x.asc"
    ticks = 20
    r = in_netns("can_logger", str(log), str(ticks))
    assert r["rc"] == 0
    _check_decoded_log(log, r["sent"], ticks)


@pytest.mark.parametrize("suffix", [".asc", ".blf"])
def test_flexarm_can_log_records_and_decodes(tmp_path: Path, suffix: str) -> None:
    log = tmp_path / f"x{suffix}"
    ticks = 15
    r = in_netns("flexarm_log", str(log), str(ticks), "int")
    assert r["rc"] == 0, r
    n = r["sent"][-1]["sent"]
    assert any(f"log: {n} frames recorded" in line for line in r["stderr"]), r["stderr"]
    _check_decoded_log(log, r["sent"], ticks)


def test_flexarm_can_log_stops_after_its_duration(tmp_path: Path) -> None:
    log = tmp_path / "timed.blf"
    t0 = time.monotonic()
    r = in_netns("flexarm_log", str(log), "5", "4")
    assert r["rc"] == 0, r
    assert time.monotonic() - t0 < 30
    _check_decoded_log(log, r["sent"], 5)


@pytest.mark.parametrize("suffix", [".asc", ".blf"])
@pytest.mark.parametrize("stop", ["int", "term"])
def test_flexarm_can_log_stopped_at_once_leaves_a_valid_empty_file(tmp_path: Path, suffix: str, stop: str) -> None:
    log = tmp_path / f"empty{suffix}"
    r = in_netns("flexarm_log", str(log), "0", stop)
    assert r["rc"] == 0, r
    assert log.is_file()
    d = subprocess.run([sys.executable, str(FRONT_DOOR), "can", "decode", "--json", str(log)], capture_output=True,
                       text=True, timeout=120)
    assert d.returncode == 0, d.stderr
    assert json.loads(d.stdout.splitlines()[-1])["summary"]["frames"] == 0


def _check_decoded_log(log: Path, sent_rows: List[Dict[str, Any]], ticks: int) -> None:
    d = subprocess.run([sys.executable, str(FRONT_DOOR), "can", "decode", "--json", str(log)], capture_output=True,
                       text=True, timeout=120)
    assert d.returncode == 0, d.stderr
    rows = [json.loads(x) for x in d.stdout.splitlines()]
    summary = rows[-1]["summary"]
    frames = rows[:-1]
    n_sent = sent_rows[-1]["sent"]
    assert summary["frames"] == summary["decoded"] == n_sent
    assert summary["unknown_ids"] == {} and summary["e2e_crc_errors"] == 0 and summary["undecodable"] == 0
    sent = {row["tick"]: row for row in sent_rows if "tick" in row}
    assert len(sent) == ticks
    tick = -1
    checked = 0
    for f in frames:
        assert f["fd"] is True and f["e2e"] == "ok"
        if f["name"] == "SYNC":
            tick = f["signals"]["Tick"]
            continue
        sigs = can_dbc.SIGNAL_FIELDS["fd"].get(f["name"])
        if not sigs:
            continue
        ref = sent[tick]["command" if f["name"] == "ACT_CMD" else "sample"]
        for sig, field in sigs.items():
            assert f["signals"][sig] == f32(field_value(ref, field)), (tick, f["name"], sig)
            checked += 1
    assert checked == ticks * 25


def test_flexarm_can_monitor_prints_decoded_frames_and_stops_on_sigint() -> None:
    r = in_netns("monitor", "3")
    assert r["rc"] == 0, r
    lines = [ln for ln in r["lines"] if ln.strip()]
    assert len(lines) == r["expected"]
    assert sum(" SYNC " in ln for ln in lines) == 3
    assert all("e2e=ok" in ln for ln in lines), lines[:5]
    assert any("JD1_STATE" in ln and "Angle=" in ln and " rad" in ln for ln in lines)
    assert any("RUN_CONTROL" in ln and "Command=STOP" in ln for ln in lines)
    assert any(f"frames: {r['expected']}, decoded: {r['expected']}, unknown ids: 0" in ln for ln in r["stderr"])


def test_flexarm_can_monitor_in_a_named_namespace() -> None:
    name = f"flexarm-cantest-{os.getpid()}"
    up = subprocess.run([sys.executable, str(FRONT_DOOR), "netns", "up", name], capture_output=True, text=True,
                        timeout=60)
    if up.returncode != 0:
        pytest.skip(f"cannot create a named network namespace: {up.stderr.strip()}")
    try:
        p = subprocess.Popen([sys.executable, str(FRONT_DOOR), "can", "monitor", "--netns", name, "--count", "12"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             env={**os.environ, "PYTHONUNBUFFERED": "1"}, start_new_session=True)
        err = Lines(p.stderr)
        assert err.wait_for("monitor: listening", timeout=30), err.rest(1)
        s = subprocess.run(["ip", "netns", "exec", name, str(PROBE), "send", "--ticks", "2"], capture_output=True,
                           text=True, timeout=60)
        assert s.returncode == 0, s.stderr
        try:
            out, _ = p.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            raise
        assert p.returncode == 0
        lines = out.splitlines()
        assert len(lines) == 12 and "RUN_CONTROL" in lines[0] and all("e2e=ok" in ln for ln in lines)
    finally:
        subprocess.run([sys.executable, str(FRONT_DOOR), "netns", "down", name], capture_output=True, timeout=60)


def test_socket_gtests_pass_inside_the_namespace() -> None:
    r = in_netns("gtests")
    for binary, res in r.items():
        assert res["rc"] == 0, f"{binary}:\n{res['tail']}"
        assert not res["skipped"], f"{binary} skipped inside the namespace:\n{res['tail']}"
