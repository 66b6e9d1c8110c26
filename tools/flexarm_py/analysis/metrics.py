"""Figures of merit of a closed-loop run, from its log (shared by `sim` and `run`).

Windowed figures are over t in [2 s, T] (after the initial transient), or [T/2, T] in a run
shorter than 4 s (`window_s` in metrics.json says which); `t_settle_1mm_s` is the time after
which the payload position error, the Euclidean norm of its x-y components (true pose minus
desired pose), stays below 1 mm (None, null in JSON: not settled within the run).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import FlexarmError
from ..logs.lcmlog import CAN, COMMAND, MODE, SAMPLE, TELEMETRY, TIMING, TRUTH, RunLog, config_toml_of
from ..paths import REPO
from ..logs.stats import Stats

WINDOW_START_S = 2.0  # after the initial transient (the paper scenario settles in well under 1 s)


def run_length(t: np.ndarray) -> float:
    """T of a run from its tick times t_k = k / rate, k = 0 .. n-1 (at least 2): n / rate."""
    dt = float(t[-1] - t[0]) / (t.size - 1)
    return round(float(t[-1]) + dt, 9)


def window_start(duration_s: float) -> float:
    """Where the windowed figures start: 2 s, or half the run when it is shorter than 4 s, so
    that a short smoke run still has a window; from 4 s on always 2 s, so that the reference
    numbers do not move."""
    return min(WINDOW_START_S, 0.5 * duration_s)


def window_label(metrics: dict[str, Any]) -> str:
    """The metrics' window as the summaries and reports say it: "[2 s, T]", "[0.5 s, T]"."""
    start = metrics.get("window_s", [WINDOW_START_S])[0]
    return f"[{start:.4g} s, T]"


def rms(x: np.ndarray) -> float:
    """Root mean square (nan for no samples)."""
    return float(np.sqrt(np.mean(np.square(x)))) if x.size else float("nan")


def largest(x: np.ndarray) -> float:
    """max of x (nan when empty: a window the run does not reach, e.g. "after 1 s" of a 1 s run)."""
    return float(x.max()) if x.size else float("nan")


def position_error_mm(err: np.ndarray) -> np.ndarray:
    """The payload position error [mm]: Euclidean norm of the x-y components of pose error rows [m]."""
    norm: np.ndarray = 1e3 * np.hypot(err[:, 0], err[:, 1])
    return norm


def total_variation_rate(t: np.ndarray, y: np.ndarray) -> float:
    """sum |y[k+1] - y[k]| over the samples (all columns) per second of their span: the chattering measure."""
    span = max(float(t[-1] - t[0]), 1e-12) if t.size > 1 else 1e-12
    return float(np.abs(np.diff(y, axis=0)).sum() / span)


def settle_time(t: np.ndarray, err: np.ndarray, bound: float) -> float:
    """First time after which err < bound for good (t[0] if always, nan if not within the run)."""
    above = np.nonzero(err >= bound)[0]
    if above.size == 0:
        return float(t[0])
    if above[-1] + 1 >= t.size:
        return float("nan")
    return float(t[above[-1] + 1])


def desired_pose(log: RunLog, t: np.ndarray) -> np.ndarray:
    """Xc^d(t) of the run's [scenario] (from its run info; the paper's when absent): the circle or
    the maneuver (analysis/maneuver.py)."""
    from .maneuver import desired, scenario_of

    return desired(scenario_of(config_toml_of(log)), t)


def compute_metrics(log: RunLog) -> dict[str, Any]:
    """Tracking, vibration and grasp from the plant's truth at every tick; effort from the
    commands the firmware sent (in real time it may skip samples: commands keep their ticks)."""
    for ch in (TRUTH, COMMAND):
        if ch not in log.channels:
            raise FlexarmError(f"log has no {ch} messages")
    truth = log.channels[TRUTH]
    # The commands the plant accepted: strictly increasing ticks (duplicates are rejected).
    cmd_all = log.channels[COMMAND]
    keep = cmd_all["tick"] > np.maximum.accumulate(np.concatenate(([-1], cmd_all["tick"][:-1])))
    cmd = {k: v[keep] for k, v in cmd_all.items()}
    n = truth["tick"].size
    if n < 2 or cmd["tick"].size < 2:
        raise FlexarmError("log holds fewer than 2 ticks")
    t = truth["t_s"]
    err = truth["payload_pose"] - desired_pose(log, t)
    pos_mm = position_error_mm(err)
    att_mrad = 1e3 * np.abs(err[:, 2])
    duration = run_length(t)
    start = window_start(duration)
    w = t >= start
    if not w.any():
        raise FlexarmError(f"run of {duration:g} s has no tick in its window [{start:g} s, T]")
    eta_mm = 1e3 * truth["q"][:, 6:8]
    fc = truth["contact_force_N"]
    mom = truth["momentum"]
    wc = cmd["t_s"] >= start
    tau = cmd["tau_Nm"]
    fm = cmd["fm_N"]
    out = {
        "tracking": {
            "pos_rms_mm": rms(pos_mm[w]),
            "pos_max_mm": float(pos_mm[w].max()),
            "att_rms_mrad": rms(att_mrad[w]),
            "att_max_mrad": float(att_mrad[w].max()),
            "t_settle_1mm_s": settle_time(t, pos_mm, 1.0),
            "pos_max_after_0p6s_mm": largest(pos_mm[t >= 0.6]),
        },
        "vibration": {
            "eta1_rms_mm": rms(eta_mm[w, 0]),
            "eta1_max_mm": float(np.abs(eta_mm[w, 0]).max()),
            "eta2_rms_mm": rms(eta_mm[w, 1]),
        },
        "grasp": {
            "fg_mean_N": float(fc[w].mean()),
            "fg_std_N": float(fc[w].std()),
            "fg_min_after_1s_N": -largest(-fc[t >= 1.0]),
            "fg_max_after_1s_N": largest(fc[t >= 1.0]),
        },
        "effort": {
            "tau_rms_Nm": [rms(tau[wc, i]) for i in range(3)],
            "tau_tv_Nm_per_s": total_variation_rate(cmd["t_s"][wc], tau[wc]),
            "fm_rms_N": [rms(fm[wc, i]) for i in range(2)],
            "tau_max_Nm": [float(np.abs(tau[:, i]).max()) for i in range(3)],
        },
        "momentum_drift": {
            "linear": float(np.linalg.norm(mom[:, :2] - mom[0, :2], axis=1).max()),
            "angular": float(np.abs(mom[:, 2] - mom[0, 2]).max()),
        },
        "ticks": int(n),
        "window_s": [start, duration],
        "log_digest": log.digest,
        "log_events": log_events(log),
    }
    figures = segment_figures(log, t, pos_mm, att_mrad, eta_mm[:, 0])
    if figures:
        out["maneuver"] = {"segments": figures}
    return out


def segment_figures(log: RunLog, t: np.ndarray, pos_mm: np.ndarray, att_mrad: np.ndarray,
                    eta1_mm: np.ndarray) -> list[dict[str, Any]]:
    """Each segment's figures over its own window [start, end) of the run ([] without a maneuver)."""
    from .maneuver import scenario_of, segments

    out = []
    for g in segments(scenario_of(config_toml_of(log))):
        w = (t >= g.start_s) & (t < g.end_s)
        end = np.flatnonzero(t >= g.end_s)
        row: dict[str, Any] = {"index": g.index, "kind": g.kind, "start_s": g.start_s, "end_s": g.end_s,
                               "flown": bool(w.any())}
        if w.any():
            row.update({"pos_rms_mm": rms(pos_mm[w]), "pos_max_mm": float(pos_mm[w].max()),
                        "att_max_mrad": float(att_mrad[w].max()), "eta1_rms_mm": rms(eta1_mm[w]),
                        "eta1_max_mm": float(np.abs(eta1_mm[w]).max()),
                        "pos_err_at_end_mm": float(pos_mm[end[0]]) if end.size else None})
        out.append(row)
    return out


def log_events(log: RunLog) -> dict[str, int]:
    """What the log holds, counted: events per kind, and the controller and timing records the
    batches carry (the nothing-lost tests reconcile them with the processes' counters)."""
    def records(ch: str) -> int:
        return int(log.channels[ch]["tick"].size) if ch in log.channels else 0
    c = log.counts
    return {"events": sum(c.values()), "samples": c.get(SAMPLE, 0), "commands": c.get(COMMAND, 0),
            "truth": c.get(TRUTH, 0), "telemetry_batches": c.get(TELEMETRY, 0),
            "telemetry_records": records(TELEMETRY), "timing_batches": c.get(TIMING, 0),
            "timing_records": records(TIMING), "can_frames": c.get(CAN, 0),
            "undecodable": sum(log.undecodable.values())}


def timing_metrics(log: RunLog, firmware_stats: dict[str, Any], plant_stats: dict[str, Any]) -> dict[str, Any]:
    """`timing` and `transport` of a SIL run (FLEXARM_TIMING channel and the processes' counters).
    The wake-up latency is None in lockstep: no timer wakes the firmware there (its cycle is the
    sample's arrival), so the zeros it records are no measurement."""
    timing = log.channels.get(TIMING)
    out: dict[str, Any] = {}
    if timing is not None and timing["exec_us"].size:
        ex = timing["exec_us"]
        lat = None if plant_stats["clock"] == "lockstep" else timing["wake_latency_us"]
        out["timing"] = {
            "exec_us_p50": float(np.percentile(ex, 50)),
            "exec_us_p99": float(np.percentile(ex, 99)),
            "exec_us_p999": float(np.percentile(ex, 99.9)),
            "exec_us_max": float(ex.max()),
            "wake_latency_us_p50": None if lat is None else float(np.percentile(lat, 50)),
            "wake_latency_us_p99": None if lat is None else float(np.percentile(lat, 99)),
            "wake_latency_us_p999": None if lat is None else float(np.percentile(lat, 99.9)),
            "wake_latency_us_max": None if lat is None else float(lat.max()),
            "cycle_slips": int(firmware_stats["cycle_slips"]),
            "deadline_misses": int(firmware_stats["deadline_misses"]),
        }
    out.update(safety_metrics(log, firmware_stats, plant_stats))
    if firmware_stats["transport"] == "can":
        out["transport"] = can_transport_metrics(log, firmware_stats, plant_stats)
        return out
    out["transport"] = {
        "sent": int(plant_stats["samples_sent"]) + int(firmware_stats["commands_sent"]),
        "received": int(firmware_stats["samples_received"]) + int(plant_stats["commands_received"]),
        "rejected": int(firmware_stats["rejected_samples"]) + int(plant_stats["commands_rejected"]),
        "lost": int(firmware_stats["lost_samples"]),
        "command_stale_ticks": int(plant_stats["stale_ticks"]),
        "max_command_age_ticks": int(plant_stats["max_command_age_ticks"]),
    }
    if plant_stats["rtt_us_p50"]:  # lockstep: sample -> command round trip seen by the plant
        out["transport"].update({k: float(plant_stats[k]) for k in
                                 ("rtt_us_p50", "rtt_us_p99", "rtt_us_p999", "rtt_us_max")})
    return out


_MODE_KEYS = ("hold_ticks", "safe_ticks", "safe_entries", "recoveries")
# metrics.json's "hold_ticks" is the stats files' "held_ticks" (ModeStats, ActuatorHoldStats).
_HOLD_KEY = {"hold_ticks": "held_ticks"}
# The flight cycle's mode counters, as every host's stats write them ("safety",
# firmware/drivers/cycle_stats_json.hpp).
_CYCLE_MODE_KEYS = (*_MODE_KEYS, "recovering_ticks", "stale_data_ticks", "invalid_samples", "lost_node_ticks",
                    "bad_outputs", "mode_changes")


def cycle_modes(safety: dict[str, Any]) -> dict[str, int]:
    """The flight cycle's mode counters of a stats file's "safety" (a missing key is an error)."""
    s = safety if isinstance(safety, Stats) else Stats(safety, "safety")
    return {k: int(s[_HOLD_KEY.get(k, k)]) for k in _CYCLE_MODE_KEYS}


def sim_modes(log: RunLog, safety: dict[str, Any]) -> dict[str, Any]:
    """`modes` of an in-process run: the flight cycle's counters and its mode events (the plant
    applies every command as it comes: no actuator hold in process)."""
    events = log.channels.get(MODE)
    return {"firmware": cycle_modes(safety), "events": int(events["tick"].size) if events is not None else 0}


# What a CAN sender's fault injector writes (firmware/drivers/can/can_link_json.cpp, "injected"):
# the faults it injected, summed over the senders, and the frames it let through untouched.
_CAN_FRAME_FAULTS = ("dropped", "corrupted", "delayed", "duplicated", "outage", "tx_errors", "bus_off_frames",
                     "bus_off_events", "bus_off_ticks", "bus_off_recoveries")
_CAN_FRAME_UNTOUCHED = ("passed", "exempt")


def _add_can_frame_faults(counts: dict[str, Any], injected: dict[str, int]) -> None:
    """Adds one CAN sender's injected frame faults to `injected` (frame_<kind>). Every key is
    known: a renamed or new counter is an error here, never a fault report of frames that passed."""
    unknown = set(counts) - set(_CAN_FRAME_FAULTS) - set(_CAN_FRAME_UNTOUCHED) - {"tec_max"}
    if unknown:
        raise ValueError(f"CAN stats: unknown fault injector counters {sorted(unknown)}")
    for k in _CAN_FRAME_FAULTS:
        injected[f"frame_{k}"] = injected.get(f"frame_{k}", 0) + int(counts[k])
    # The largest transmit error counter a sender reached (bus-off: 256).
    injected["frame_tec_max"] = max(injected.get("frame_tec_max", 0), int(counts["tec_max"]))


def safety_metrics(log: RunLog, fw: dict[str, Any], pl: dict[str, Any]) -> dict[str, Any]:
    """`modes` (the flight software's mode manager and the plant's actuators: hold, safe, entries,
    recoveries) and `faults` (what was injected and what detected it, counts per kind) of a SIL run
    (docs/sil.md, "Safety")."""
    safety = fw["safety"]
    firmware = cycle_modes(safety)
    plant = {k: int(pl[_HOLD_KEY.get(k, k)]) for k in _MODE_KEYS}
    # The message and sensor faults (the CAN flight computer's are its sender's frame faults, below).
    injected = {k: int(v) for side in (pl, fw) if "faults_injected" in side for k, v in side["faults_injected"].items()}
    for side, name in ((fw, "firmware"), (pl, "plant")):  # [[faults.process]]: the stalls each process took
        if int(side["process_faults"]["stalls"]) > 0:
            injected[f"stall_{name}"] = int(side["process_faults"]["stalls"])
        if int(side["process_faults"]["restarts"]) > 0:  # the stats of the restarted process
            injected[f"restart_{name}"] = int(side["process_faults"]["restarts"])
    for side in (fw, pl):  # the CAN senders' frame faults
        if "injected" in side:
            _add_can_frame_faults(side["injected"], injected)
    detected = {k: int(v) for k, v in safety["monitor"].items() if k != "checked"}
    if fw["transport"] == "lcm":  # what the LCM links refused
        for k in ("rejected_samples", "late_samples", "ticks_without_sample"):
            detected[k] = int(fw[k])
        detected["rejected_commands"] = int(pl["commands_rejected"])
        detected["rejected_control"] = int(fw["control_rejected"]) + int(pl["control_rejected"])
        detected["foreign_messages"] = int(fw["foreign_messages"]) + int(pl["foreign_messages"])
    else:  # CAN: the E2E verdicts, and the SYNC and run control frames refused for their content
        # The LCM links' refusals have no CAN counterpart (CAN refuses frames, by E2E verdict):
        # their keys stay, as 0, so every run's metrics.json has the same "detected".
        for k in ("rejected_samples", "late_samples", "ticks_without_sample", "rejected_control", "foreign_messages"):
            detected[k] = 0
        detected["rejected_commands"] = int(pl["non_finite_commands"])
        for k in ("foreign_syncs", "implausible_run_control"):
            detected[k] = int(fw[k])
        for k in ("implausible_syncs", "duplicate_syncs"):
            detected[k] = int(pl[k])
        for side in (fw, pl):
            for k, v in side["e2e"].items():
                if k != "ok":
                    detected[f"e2e_{k}"] = detected.get(f"e2e_{k}", 0) + int(v)
    events = log.channels.get(MODE)
    return {"modes": {"firmware": firmware, "plant": plant,
                      "events": int(events["tick"].size) if events is not None else 0},
            "faults": {"injected": injected, "detected": detected}}


def can_transport_metrics(log: RunLog, fw: dict[str, Any], pl: dict[str, Any]) -> dict[str, Any]:
    """`transport` of a SIL run over CAN: frames, E2E verdicts, injected faults, hold and safe
    state on both sides, bus load measured by the plant, and the CAN log's digest."""
    out: dict[str, Any] = {
        "kind": "can",
        "profile": pl["profile"],
        "sent": int(fw["bus"]["frames_sent"]) + int(pl["bus"]["frames_sent"]),
        "received": int(fw["bus"]["frames_received"]) + int(pl["bus"]["frames_received"]),
        "rejected": sum(int(s["frames"]["e2e_rejected"]) + int(s["frames"]["wrong_tick"]) +
                        int(s["frames"]["other_e2e_rejected"]) + int(s["bus"]["rejected"]) for s in (fw, pl)),
        "lost": int(fw["cycles"]) - int(fw["complete_samples"]),
        "e2e": {k: int(fw["e2e"][k]) + int(pl["e2e"][k]) for k in fw["e2e"]},
        "wrong_tick": int(fw["frames"]["wrong_tick"]) + int(pl["frames"]["wrong_tick"]),
        "injected": {k: (max if k == "tec_max" else sum)((int(fw["injected"][k]), int(pl["injected"][k])))
                     for k in fw["injected"]},
        "firmware": {k: int(fw[k]) for k in ("complete_samples", "held_ticks", "safe_ticks", "safe_entries",
                                             "stale_data_ticks", "invalid_samples", "node_losses", "foreign_syncs",
                                             "implausible_run_control", "foreign_run_control", "syncs_resent")},
        "actuators": {k: int(pl[k]) for k in ("commands_complete", "held_ticks", "safe_ticks", "safe_entries",
                                              "fc_safe_ticks", "fc_heartbeat_losses", "skipped_sync_ticks",
                                              "implausible_syncs", "duplicate_syncs", "stale_syncs",
                                              "tick_done_resent")},
        "bus_load_max_pct": float(pl["bus_load_max_pct"]),
        "bus_load_mean_pct": float(pl["bus_load_mean_pct"]),
        "can_digest": log.can_digest,
    }
    if "sync_interval_us" in pl:  # SYNC period as the nodes saw it (real time: its jitter; 1 us bins)
        out["sync_interval_us"] = {k: float(v) for k, v in pl["sync_interval_us"].items()}
    if pl["rtt_us_p50"]:
        out.update({k: float(pl[k]) for k in ("rtt_us_p50", "rtt_us_p99", "rtt_us_p999", "rtt_us_max")})
    return out
