"""Lockstep retransmission over LCM (docs/sil.md, "Retransmission"): UDP drops a datagram when a
socket's buffer is full (2 shared cores, a flood of other traffic), and a lockstep pair that
waits for it would wait forever. A lost sample or a lost command is recovered: the firmware,
quiet for 20 ms, heartbeats; the plant sends the sample again; the firmware answers a copy of
the sample it answered with the same command's bytes again. Nothing of it enters the run: the
log holds each message once and the digest is the clean run's.

Each side is tested against a scripted peer (tests/py/support/lossy_peer.py) that replays a clean run
and loses the datagrams at chosen ticks, so the losses are where the test says, not where the
scheduler puts them.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

from support.paths import BUILD_DIR, FRONT_DOOR, LCM_PY
from support.sil import needs_netns

from flexarm_py.logs.lcmlog import read_log  # noqa: E402

PEER = Path(__file__).resolve().parent / "support" / "lossy_peer.py"
RUN_ID = 4711
DURATION_S = 1.0
TICKS = 1000
# Message faults on, so that both sides mark every tick's end, at a rate that never fires.
MARKED = "[faults]\ndrop_rate = 1e-12\nseed = 1\n"


def clean_run(tmp_path: Path) -> tuple[Path, str]:
    out = tmp_path / "clean"
    r = subprocess.run([sys.executable, str(FRONT_DOOR), "run", "--duration", str(DURATION_S), "--out", str(out),
                        "--no-report"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return out / "run.lcmlog", json.loads((out / "metrics.json").read_text())["log_digest"]


def against_peer(tmp_path: Path, role: str, lose: str, dut: list[str],
                 markers: bool = False) -> tuple[dict[str, Any], dict[str, Any]]:
    """Runs the real program `dut` and the lossy peer playing `role` in one private namespace:
    (the peer's report, the program's stats). markers: the protocol of a run with message
    faults (the program gets a [faults] whose rate never fires)."""
    log, _ = clean_run(tmp_path)
    name = f"flexarm-rtx-{os.getpid()}"
    up = subprocess.run([sys.executable, str(FRONT_DOOR), "netns", "up", name], capture_output=True, text=True)
    assert up.returncode == 0, up.stderr
    stats = tmp_path / "stats.json"
    report = tmp_path / "peer.json"
    try:
        peer = subprocess.Popen(["ip", "netns", "exec", name, sys.executable, str(PEER), role, "--lcm-py", str(LCM_PY),
                                 "--log", str(log), "--run-id", str(RUN_ID), "--lose", lose, "--out", str(report),
                                 *(["--markers"] if markers else [])],
                                stderr=subprocess.PIPE, text=True)
        config = []
        if markers:
            (tmp_path / "faults.toml").write_text(MARKED)
            config = ["--config", str(tmp_path / "faults.toml")]
        prog = subprocess.run(["ip", "netns", "exec", name, *dut, "--clock", "lockstep", "--run-id", str(RUN_ID),
                               "--stats", str(stats), *config], capture_output=True, text=True, timeout=120)
        _, peer_err = peer.communicate(timeout=60)
    finally:
        subprocess.run([sys.executable, str(FRONT_DOOR), "netns", "down", name], capture_output=True)
    assert peer.returncode == 0, peer_err
    assert prog.returncode == 0, prog.stderr
    return json.loads(report.read_text()), json.loads(stats.read_text())


@needs_netns
def test_the_firmware_answers_a_lost_sample_and_resends_a_lost_command(tmp_path: Path) -> None:
    peer, fw = against_peer(tmp_path, "plant", "sample:300,command:600",
                            [str(BUILD_DIR / "firmware" / "flexarm_firmware")])
    assert peer["commands"] == TICKS and peer["identical"] == TICKS, peer  # every command the clean run's
    assert peer["resent_identical"] == [True], peer  # the lost command again, the same bytes
    assert peer["heartbeats_seen"] >= 3, peer  # boot, and one quiet heartbeat per loss
    assert fw["commands_sent"] == TICKS and fw["commands_resent"] == 1, fw
    assert fw["samples_received"] == TICKS and fw["duplicate_samples"] == 1, fw
    assert fw["rejected_samples"] == 0 and fw["lost_samples"] == 0, fw


@needs_netns
def test_the_plant_resends_a_lost_sample_and_keeps_one_copy_of_a_command(tmp_path: Path) -> None:
    log = tmp_path / "dut.lcmlog"
    peer, pl = against_peer(tmp_path, "firmware", "command:250,sample:500,dup:750",
                            [str(BUILD_DIR / "plant_sil" / "flexarm_plant_sil"), "--duration", str(DURATION_S),
                             "--log", str(log), "--quiet"])
    assert peer["samples"] == TICKS and peer["identical"] == TICKS, peer  # the plant computed the clean run
    assert peer["retransmitted_identical"] == [True, True], peer
    # Two asked for; under load a boot heartbeat still queued can ask once more (harmless: a copy).
    assert pl["samples_sent"] == TICKS and pl["samples_retransmitted"] >= 2, pl
    assert pl["commands_received"] == TICKS and pl["duplicate_commands"] == 1 and pl["commands_rejected"] == 0, pl
    # The log holds the run once: the clean run's digest.
    _, clean_digest = clean_run(tmp_path / "again")
    got = read_log(log, BUILD_DIR)
    assert got.counts["FLEXARM_SAMPLE"] == TICKS and got.counts["FLEXARM_COMMAND"] == TICKS, got.counts
    assert got.digest[:16] == clean_digest[:16], (got.digest, clean_digest)


@needs_netns
def test_under_message_faults_the_firmware_ends_a_lost_tick_and_a_tick_whose_end_was_lost(tmp_path: Path) -> None:
    """With message faults a sample's fate is the run's, so nothing is sent again but the ends of
    ticks: a lost TICK_DONE is sent again, and a tick whose sample and marker were both lost ends
    on the marker sent again (its sample held, as for an injected drop)."""
    peer, fw = against_peer(tmp_path, "plant", "done:300,tick:600",
                            [str(BUILD_DIR / "firmware" / "flexarm_firmware")], markers=True)
    assert peer["commands"] == TICKS and peer["tick_done_again"] == 1, peer
    assert peer["identical_before_loss"] == 600, peer  # the clean run's commands up to the lost tick
    assert fw["tick_done_resent"] == 1 and fw["ticks_without_sample"] == 1, fw
    assert fw["commands_sent"] == TICKS and fw["commands_resent"] == 0, fw


@needs_netns
def test_under_message_faults_the_plant_sends_a_lost_ticks_marker_again(tmp_path: Path) -> None:
    log = tmp_path / "dut.lcmlog"
    peer, pl = against_peer(tmp_path, "firmware", "done:250,tick:500",
                            [str(BUILD_DIR / "plant_sil" / "flexarm_plant_sil"), "--duration", str(DURATION_S),
                             "--log", str(log), "--quiet"], markers=True)
    assert peer["samples"] == TICKS and peer["markers_again"] == 2, peer
    assert pl["markers_resent"] >= 2 and pl["samples_retransmitted"] == 0, pl  # never a sample: its fate is the run's
    assert pl["commands_received"] == TICKS and pl["commands_rejected"] == 0, pl
    _, clean_digest = clean_run(tmp_path / "again")
    assert read_log(log, BUILD_DIR).digest[:16] == clean_digest[:16]  # no fault fired: the clean run's
