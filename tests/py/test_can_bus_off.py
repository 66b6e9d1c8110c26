"""Bus-off over CAN, end to end (docs/can.md, "Bus-off"): `tools/flexarm run --transport can`
lockstep with a transmit-error window on the strain-gauge unit ([transport.can.faults]
error_node = "sgu"): its TEC climbs +8 per frame to bus-off (above 255), it is silent for the
recovery time (128 x 11 bits at 1 Mbit/s = 1.408 ms: 2 ticks at 1 kHz), tries again, and so on
until the window ends.

- the counters (plant's stats, metrics.json faults.injected and transport.injected) are those a
  model of the window, the recovery time and the SGU's frame schedule computes, and the SGU's
  frames are on the wire exactly where the model sends them;
- the flight computer sees stale SGU data: hold, then safe after hold_ticks, recovering with the
  SGU's second frame after the window (the first is an E2E counter jump), normal after
  recover_ticks, and the payload tracked within 1 mm again; no heartbeat loss (the window
  takes only one of the SGU's heartbeats, 100 ms apart);
- a window that takes two of its heartbeats makes it a lost node as well, until the second
  heartbeat after the window (the first is a counter jump): safe again after its data is back;
- a window shorter than hold_ticks gives transmit errors (no bus-off) and only a hold; a bus-off
  within a longer hold_ticks only a hold too;
- the same configuration gives the same digests; bad values are refused with exit 2.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from support.faults import HOLD, MODE, RECOVER, Run, mode_events
from support.paths import BUILD_DIR
from support.sil import NETNS_PROBLEM, config_with, flexarm_run, front_door

from flexarm_py.can import dbc as can_dbc  # noqa: E402
from flexarm_py.logs.lcmlog import read_log  # noqa: E402
from flexarm_py.analysis.metrics import desired_pose, position_error_mm  # noqa: E402
from flexarm_py.report.faults import timeline  # noqa: E402

pytestmark = pytest.mark.skipif(NETNS_PROBLEM is not None, reason=f"no private network namespace: {NETNS_PROBLEM}")

RATE = 1000
START = 1000         # error_start_s = 1.0
DURATION_S = 4.0
SGU_IDS = (0x186, 0x706)  # SGU_STATE, HB_SGU
CAUSE = {"good_data": 1, "missing_data": 2, "stale_data": 3, "lost_node": 5}  # ModeCause (firmware/core/cycle/mode_manager.hpp)


def fd_profile() -> Any:
    return can_dbc.profile_info("fd", can_dbc.load("fd"))


def recovery_ticks() -> int:
    p = fd_profile()
    return math.ceil(128 * 11 * p.tick_rate_hz / p.nominal_bps)


def model(start: int, length: int, n_ticks: int) -> tuple[dict[str, int], list[int]]:
    """The fault confinement of docs/can.md over the SGU's frames (its heartbeat, then its state
    frame, in each tick): the counters, and the ticks in which its frames go out."""
    hb = next(f for f in fd_profile().frames if f.name == "HB_SGU")
    recovery = recovery_ticks()
    c = dict(tx_errors=0, bus_off_frames=0, bus_off_events=0, bus_off_ticks=0, bus_off_recoveries=0, tec_max=0)
    tec, off_since, out = 0, None, []
    for k in range(n_ticks):
        if off_since is not None and k >= off_since + recovery:
            off_since, tec = None, 0
            c["bus_off_recoveries"] += 1
            c["bus_off_ticks"] += recovery
        for _ in range(2 if k % hb.period_ticks == hb.slot_ticks else 1):
            if off_since is not None:
                c["bus_off_frames"] += 1
            elif start <= k < start + length:
                c["tx_errors"] += 1
                tec += 8
                c["tec_max"] = max(c["tec_max"], tec)
                if tec > 255:
                    off_since = k
                    c["bus_off_events"] += 1
            else:
                tec = max(tec - 1, 0)
                out.append(k)
    assert off_since is None, "the model's window must end before the run"
    return c, out


@dataclass
class BusOffRun(Run):
    stdout: str = ""  # tools/flexarm run's summary


def bus_off_run(out: Path, duration_s: float, hold_ticks: int = HOLD) -> BusOffRun:
    """config/paper.toml with an error window on the SGU from t = 1 s, lockstep over CAN FD."""
    cfg = config_with(out.parent / f"{out.name}.toml", {
        "transport.can.faults.error_node": '"sgu"', "transport.can.faults.error_start_s": str(START / RATE),
        "transport.can.faults.error_duration_s": str(duration_s),
        "transport.can.hold_ticks": str(hold_ticks), "safety.hold_ticks": str(hold_ticks)})
    r = flexarm_run(out, "--transport", "can", "--duration", str(DURATION_S), "--config", str(cfg))
    return BusOffRun(out, r.metrics, mode_events(out / "run.lcmlog"), r.proc.stdout)


@pytest.fixture(scope="module")
def long_window(tmp_path_factory: pytest.TempPathFactory) -> tuple[BusOffRun, BusOffRun]:
    """150 ms of transmit errors on the SGU from t = 1 s, twice."""
    d = tmp_path_factory.mktemp("bus_off")
    return bus_off_run(d / "a", 0.15), bus_off_run(d / "b", 0.15)


def plant_injected(r: Run) -> dict[str, Any]:
    return json.loads((r.dir / "plant_stats.json").read_text())["injected"]


def test_the_counters_are_the_model_s_and_the_node_is_silent_where_it_says(long_window: tuple[BusOffRun, BusOffRun]) -> None:
    r = long_window[0]
    assert recovery_ticks() == 2, "1.408 ms at 1 Mbit/s, rounded up to whole 1 ms ticks"
    want, out_ticks = model(START, 150, int(DURATION_S * RATE))
    # Hand-checked: 4 bus-offs (errors in ticks 1000..1031, 1033..1063 with the heartbeat of
    # tick 1062, 1065..1096, 1098..1129, each followed by one silent tick), then 19 errors.
    assert want == {"tx_errors": 4 * 32 + 19, "bus_off_frames": 4, "bus_off_events": 4, "bus_off_ticks": 8,
                    "bus_off_recoveries": 4, "tec_max": 256}, want
    inj = plant_injected(r)
    assert {k: inj[k] for k in want} == want, inj
    f = r.metrics["faults"]["injected"]
    assert {k: f[f"frame_{k}"] for k in want} == want, f
    tp = r.metrics["transport"]["injected"]
    assert {k: tp[k] for k in want} == want, tp
    # On the wire: the SGU's frames exactly in the ticks the model sends them.
    log = read_log(r.dir / "run.lcmlog", BUILD_DIR)
    can = log.channels["FLEXARM_CAN"]
    sgu = (can["tick"] >= 0) & np.isin(can["id"], SGU_IDS)
    assert can["tick"][sgu].tolist() == out_ticks
    assert out_ticks[out_ticks.index(START - 1) + 1] == START + 150, "silent from the window's start to its end"
    # What the user sees: the run's summary and the report's timeline.
    assert "CAN bus-off: 147 transmit errors, 4 bus-off (8 ticks), 4 recoveries, largest TEC 256" in r.stdout, r.stdout
    assert ("1.000", "injected", "CAN transmit errors (bus-off) sgu", "from 1.000 s until 1.150 s") in timeline(log, RATE)


def test_the_flight_computer_holds_goes_safe_and_recovers(long_window: tuple[BusOffRun, BusOffRun]) -> None:
    r = long_window[0]
    fw = r.firmware_events()
    assert [(e["from_mode"], e["to_mode"]) for e in fw] == [
        (MODE["normal"], MODE["hold"]), (MODE["hold"], MODE["safe"]), (MODE["safe"], MODE["recovering"]),
        (MODE["recovering"], MODE["normal"])], fw
    hold, safe, recovering, normal = (e["tick"] for e in fw)
    assert hold == START and fw[0]["cause"] == CAUSE["missing_data"], fw
    assert safe == START + HOLD and fw[1]["cause"] == CAUSE["stale_data"], "held hold_ticks, then safe"
    # The SGU sends again in tick 1150; E2E refuses that frame (its counter jumped), takes the next.
    assert recovering == START + 150 + 1 and normal == recovering + RECOVER - 1, fw
    modes = r.metrics["modes"]["firmware"]
    assert modes["safe_entries"] == 1 and modes["recoveries"] == 1, modes
    assert modes["safe_ticks"] == modes["stale_data_ticks"] == recovering - safe, modes
    assert modes["lost_node_ticks"] == 0, "stale data, not a lost node: one heartbeat missed of three"
    assert r.metrics["transport"]["firmware"]["node_losses"] == 0
    # The actuators got every command: they never held; the payload is never released.
    assert r.metrics["modes"]["plant"]["hold_ticks"] == 0 and r.metrics["modes"]["plant"]["safe_entries"] == 0
    assert r.metrics["grasp"]["fg_min_after_1s_N"] > 5.0, r.metrics["grasp"]


def test_tracking_is_back_within_requirements_after_the_recovery(long_window: tuple[BusOffRun, BusOffRun]) -> None:
    r = long_window[0]
    log = read_log(r.dir / "run.lcmlog", BUILD_DIR)
    truth = log.channels["FLEXARM_TRUTH"]
    t = truth["t_s"]
    pos_mm = position_error_mm(truth["payload_pose"] - desired_pose(log, t))
    normal = r.firmware_events()[-1]["tick"] / RATE
    assert pos_mm[(t >= 0.6) & (t < START / RATE)].max() < 1.0  # before: the paper's 1 mm
    # 150 ms without torques lets the payload drift some 5 mm (measured 5.2 mm, 40 ms after the
    # recovery ends); the controller brings it back within the paper's 1 mm in 1.3 s (measured)
    # and keeps it there to the end of the run.
    fault = t >= START / RATE
    assert pos_mm[fault].max() < 10.0, pos_mm[fault].max()
    after = t >= normal + 1.5
    assert after.sum() >= 1000 and pos_mm[after].max() < 1.0, (pos_mm[fault].max(), pos_mm[after].max())
    assert r.metrics["grasp"]["fg_min_after_1s_N"] > 5.0, "the payload is never released"


def test_a_window_that_takes_two_heartbeats_makes_the_node_lost_after_its_data_is_back(tmp_path: Path) -> None:
    """300 ms: the SGU's heartbeats of ticks 1062, 1162 and 1262 fail, that of 1362 is refused
    (counter jump), that of 1462 accepted: 500 ms after the last one (962), beyond
    heartbeat_timeout_s (0.35 s). So after its data is back and the mode normal again, the node
    is lost from tick 1313 (962 + 350 + 1) to 1462: safe again, then recovering (docs/can.md,
    "Bus-off")."""
    r = bus_off_run(tmp_path / "lost", 0.3)
    fw = [(e["tick"], e["from_mode"], e["to_mode"], e["cause"]) for e in r.firmware_events()]
    n, h, s, rc = MODE["normal"], MODE["hold"], MODE["safe"], MODE["recovering"]
    assert fw == [(START, n, h, CAUSE["missing_data"]), (START + HOLD, h, s, CAUSE["stale_data"]),
                  (1301, s, rc, CAUSE["good_data"]), (1301 + RECOVER - 1, rc, n, CAUSE["good_data"]),
                  (1313, n, s, CAUSE["lost_node"]), (1462, s, rc, CAUSE["good_data"]),
                  (1462 + RECOVER - 1, rc, n, CAUSE["good_data"])], fw
    assert r.metrics["transport"]["firmware"]["node_losses"] == 1
    assert r.metrics["modes"]["firmware"]["lost_node_ticks"] == 1462 - 1313, r.metrics["modes"]


def test_the_same_configuration_gives_the_same_digests(long_window: tuple[BusOffRun, BusOffRun]) -> None:
    a, b = (x.metrics for x in long_window)
    assert a["faults"]["injected"]["frame_bus_off_events"] == 4, a["faults"]["injected"]  # with its bus-offs
    assert a["faults"] == b["faults"] and a["transport"]["injected"] == b["transport"]["injected"]
    assert a["log_digest"] == b["log_digest"]
    assert a["transport"]["can_digest"] == b["transport"]["can_digest"]


def test_a_bus_off_run_is_not_replayed(long_window: tuple[BusOffRun, BusOffRun]) -> None:
    """Its flight computer held data the log does not show, as with every injected bus fault."""
    r = front_door("replay", str(long_window[0].dir / "run.lcmlog"), timeout=120)
    assert r.rc == 2 and "injected CAN bus faults" in r.stderr and "Traceback" not in r.stderr, r.stderr


def test_a_window_shorter_than_the_hold_gives_transmit_errors_and_only_a_hold(tmp_path: Path) -> None:
    r = bus_off_run(tmp_path / "short", 0.005)
    inj = plant_injected(r)
    assert inj["tx_errors"] == 5 and inj["tec_max"] == 40 and inj["bus_off_events"] == 0, inj
    fw = r.firmware_events()
    # Missing in ticks 1000..1004, the frame of 1005 refused (counter jump): 6 held ticks.
    assert [(e["from_mode"], e["to_mode"], e["tick"]) for e in fw] == [
        (MODE["normal"], MODE["hold"], START), (MODE["hold"], MODE["normal"], START + 6)], fw
    assert r.metrics["modes"]["firmware"]["hold_ticks"] == 6 and r.metrics["modes"]["firmware"]["safe_entries"] == 0
    assert r.metrics["tracking"]["pos_max_after_0p6s_mm"] < 1.0, r.metrics["tracking"]


def test_a_bus_off_within_a_longer_hold_is_only_a_hold(tmp_path: Path) -> None:
    """hold_ticks = 45 (below the paper's freeze_ticks 50, as it must be): a 40 ms window (one bus-off, errors in 1000..1031, silent in 1032, 7 more
    errors) leaves the SGU silent 40 ticks, plus the refused first frame: 41 held ticks."""
    r = bus_off_run(tmp_path / "held", 0.04, hold_ticks=45)
    inj = plant_injected(r)
    want, _ = model(START, 40, int(DURATION_S * RATE))
    assert want["bus_off_events"] == 1 and {k: inj[k] for k in want} == want, (inj, want)
    fw = r.firmware_events()
    assert [(e["from_mode"], e["to_mode"], e["tick"]) for e in fw] == [
        (MODE["normal"], MODE["hold"], START), (MODE["hold"], MODE["normal"], START + 41)], fw
    assert r.metrics["modes"]["firmware"]["safe_entries"] == 0


E = "transport.can.faults."


@pytest.mark.parametrize("changes, message", [
    ({E + "error_node": '"fc"'}, E + "error_node: \"fc\" is not supported: the flight computer's bus-off would "
                                 "silence SYNC"),
    ({E + "error_node": '"arm"'}, E + "error_node: 'arm' is not one of: none, fc, jd1"),
    ({E + "error_node": '"sgu"', E + "error_duration_s": "-0.1"}, E + "error_duration_s: value -0.1 out of range"),
    ({E + "error_node": '"sgu"', E + "error_start_s": '"soon"'}, E + "error_start_s: expected a number"),
])
def test_a_bad_error_window_is_refused_with_exit_2(tmp_path: Path, changes: dict[str, str], message: str) -> None:
    cfg = config_with(tmp_path / "bad.toml", changes)
    r = front_door("run", "--transport", "can", "--duration", "1", "--no-report", "--out", str(tmp_path / "r"),
                   "--config", str(cfg), timeout=120)
    assert r.rc == 2 and message in r.stderr and "Traceback" not in r.stderr, (r.rc, r.stderr[-2000:])
    assert "unknown key" not in r.stderr, r.stderr[-2000:]
