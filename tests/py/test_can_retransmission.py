"""Lockstep retransmission over CAN (docs/sil.md, "Retransmission"): a lost SYNC or a lost EGSE
TICK_DONE no longer stalls a lockstep CAN run until the heartbeat timeout. The flight computer,
quiet for 20 ms after SYNC k without the tick's end, sends SYNC k again (the same bytes); the
nodes take the first copy they see, and EGSE answers a copy of the SYNC it answered with
TICK_DONE k again (the same bytes). Nothing of it enters the run: the commands are the clean
run's bit for bit, and the plant's log keeps the clean run's log_digest and can_digest (a copy
is left out of can_digest).

Each side is tested against a scripted peer (tests/py/support/lossy_can_peer.py) that replays a clean
run and loses the frames at chosen ticks, so the losses are where the test says. The peer is a
Python process: on a loaded machine it can be quiet for 20 ms where nothing was lost, and the
flight computer then sends a SYNC again that nobody needed. Such a copy is the protocol working
(it changes no command, which the tests check); so the tests require a copy at each loss and
accept others, printed.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

from support.paths import BUILD_DIR, FRONT_DOOR
from support.sil import needs_netns

from flexarm_py.logs.lcmlog import read_log  # noqa: E402

PEER = Path(__file__).resolve().parent / "support" / "lossy_can_peer.py"
DURATION_S = 1.0
TICKS = 1000


def clean_run(out: Path) -> tuple[Path, dict[str, Any]]:
    r = subprocess.run([sys.executable, str(FRONT_DOOR), "run", "--transport", "can", "--duration", str(DURATION_S),
                        "--out", str(out), "--no-report"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return out / "run.lcmlog", json.loads((out / "metrics.json").read_text())


def against_peer(tmp_path: Path, role: str, lose: str, dut: list[str]) -> tuple[dict[str, Any], dict[str, Any]]:
    """The real program `dut` and the lossy peer playing `role` in one private namespace, against
    the clean run of tmp_path / "clean": (the peer's report, the program's stats)."""
    log = tmp_path / "clean" / "run.lcmlog"
    run_id = json.loads((tmp_path / "clean" / "metrics.json").read_text())["configuration"]["run_id"]
    name = f"flexarm-canrtx-{os.getpid()}"
    up = subprocess.run([sys.executable, str(FRONT_DOOR), "netns", "up", name], capture_output=True, text=True)
    assert up.returncode == 0, up.stderr
    tag = lose.replace(":", "").replace(",", "_") or "none"
    stats = tmp_path / f"stats-{role}-{tag}.json"
    report = tmp_path / f"peer-{role}-{tag}.json"
    try:
        peer = subprocess.Popen(["ip", "netns", "exec", name, sys.executable, str(PEER), role, "--build",
                                 str(BUILD_DIR), "--log", str(log), "--lose", lose, "--out", str(report)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert peer.stdout is not None and peer.stdout.readline().strip() == "ready", peer.stderr
        prog = subprocess.run(["ip", "netns", "exec", name, *dut, "--clock", "lockstep", "--transport", "can",
                               "--run-id", str(run_id), "--stats", str(stats)], capture_output=True, text=True,
                              timeout=120)
        _, peer_err = peer.communicate(timeout=60)
    finally:
        subprocess.run([sys.executable, str(FRONT_DOOR), "netns", "down", name], capture_output=True)
    assert peer.returncode == 0, peer_err
    assert prog.returncode == 0, prog.stderr
    return json.loads(report.read_text()), json.loads(stats.read_text())


FIRMWARE = [str(BUILD_DIR / "firmware" / "flexarm_firmware")]


def check_copies(peer: dict[str, Any], fw: dict[str, Any], needed: set[int]) -> None:
    """A SYNC copy at every tick in `needed`, each copy sent counted by the flight computer."""
    copies = peer["sync_copy_ticks"]
    assert needed <= set(copies), (sorted(needed), copies)
    assert fw["syncs_resent"] == len(copies) == peer["sync_copies"], (fw["syncs_resent"], copies)
    unneeded = [k for k in copies if k not in needed]
    if unneeded:
        print(f"SYNC copies nobody needed (a slow peer on a loaded machine): ticks {unneeded}")


@needs_netns
def test_the_firmware_sends_a_lost_sync_again_and_computes_the_clean_run(tmp_path: Path) -> None:
    clean_run(tmp_path / "clean")
    peer, fw = against_peer(tmp_path, "nodes", "sync:300,sync:600", FIRMWARE)
    assert peer["syncs_lost"] == 2, peer
    check_copies(peer, fw, {300, 600})
    assert peer["commands"] == TICKS and peer["identical"] == TICKS, peer  # every command the clean run's
    assert fw["syncs_sent"] == TICKS + 1, fw  # a copy is no tick
    assert fw["complete_samples"] == TICKS and fw["held_ticks"] == 0 and fw["safe_ticks"] == 0, fw
    assert fw["foreign_syncs"] == 0 and fw["implausible_run_control"] == 0, fw


@needs_netns
def test_a_lost_tick_done_is_recovered_and_the_commands_are_those_of_the_tick_done_that_came(tmp_path: Path) -> None:
    """JD2_STATE of tick 400 lost, so the tick ends on TICK_DONE 400: once with it arriving, once
    with it lost too (recovered by SYNC 400 again and TICK_DONE 400 again). The two runs' commands
    are the same bit for bit; up to the lost frame they are the clean run's."""
    clean_run(tmp_path / "clean")
    ref, fw_ref = against_peer(tmp_path, "nodes", "drop:400", FIRMWARE)
    peer, fw = against_peer(tmp_path, "nodes", "done:400", FIRMWARE)
    check_copies(peer, fw, {400})
    check_copies(ref, fw_ref, set())
    assert peer["tick_done_again"] == 1 and ref["tick_done_again"] == 0, (peer, ref)
    assert ref["first_difference"] == 400 and peer["first_difference"] == 400, (ref, peer)  # the held frame
    assert peer["command_frames"] == ref["command_frames"], "the commands differ from the run whose TICK_DONE came"
    assert peer["commands"] == TICKS, peer
    for k in ("held_ticks", "complete_samples", "safe_ticks", "cycles"):
        assert fw[k] == fw_ref[k], (k, fw, fw_ref)
    assert fw["held_ticks"] == 2, fw  # tick 400 and the counter gap at 401
    assert fw["frames"]["other_e2e_rejected"] == 0 and fw["implausible_run_control"] == 0, fw


PLANT = [str(BUILD_DIR / "plant_sil" / "flexarm_plant_sil"), "--duration", str(DURATION_S), "--quiet"]


@needs_netns
def test_the_plant_answers_a_late_sync_and_sends_tick_done_again_and_its_log_is_the_clean_runs(tmp_path: Path) -> None:
    _, clean = clean_run(tmp_path / "clean")
    log = tmp_path / "dut.lcmlog"
    peer, pl = against_peer(tmp_path, "fc", "sync:250,done:500,done:750", [*PLANT, "--log", str(log)])
    assert peer["ticks"] == TICKS and peer["identical"] == TICKS, peer  # the plant computed the clean run
    assert peer["tick_done_again_identical"] == [True, True], peer  # the same bytes again
    assert peer.get("stopped"), peer
    assert pl["steps"] == TICKS and pl["syncs"] == TICKS and pl["commands_complete"] == TICKS, pl
    assert pl["duplicate_syncs"] == 2 and pl["tick_done_resent"] == 2, pl
    assert pl["implausible_syncs"] == 0 and pl["stale_syncs"] == 0 and pl["held_ticks"] == 0, pl
    got = read_log(log, BUILD_DIR)
    # The copies are in the log (the bus the plant saw) and out of the digests.
    assert got.counts["FLEXARM_CAN"] == pl["frames_recorded"], (got.counts, pl["frames_recorded"])
    assert got.digest == clean["log_digest"], (got.digest, clean["log_digest"])
    assert got.can_digest == clean["transport"]["can_digest"], (got.can_digest, clean["transport"]["can_digest"])
