"""Tests of `tools/flexarm replay LOG` (binary firmware/flexarm_replay of build/release): the
sensor samples of a recorded run go through the firmware's controller step again and every
command must come out bit for bit as recorded.

Logs: fresh `tools/flexarm sim --duration 3` runs (NTSMC fuzzy, SMC sat), SIL runs over LCM
(`tools/flexarm run`, lockstep and real time, in a private network namespace), and copies of
the sim log altered with python `lcm.EventLog` (one command, one sample, the run info, a cut
tail); run directories in place of their log. Reference: issue "Timing and determinism", part Replay; docs/sil.md (tick semantics).
"""

from __future__ import annotations

import importlib
import json
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any, Callable, Optional

import pytest

from support.paths import BUILD_DIR
from support.front_door import front_door

SAMPLE = "FLEXARM_SAMPLE"
COMMAND = "FLEXARM_COMMAND"
RUN_INFO = "FLEXARM_RUN_INFO"
TICKS_3S = 3000
# SIL runs: a generous peer timeout so that a loaded machine does not fail the run's start.
SIL_ARGS = ("--duration", "3", "--no-report", "--peer-timeout", "10")




@dataclass
class Replay:
    rc: int
    stdout: str
    stderr: str
    result: Optional[dict[str, Any]]  # the --json output (None when not written)

    def describe(self) -> str:
        return f"exit {self.rc}\nstdout:\n{self.stdout}\nstderr:\n{self.stderr}"


def replay(log: Path, tmp_path: Path) -> Replay:
    out = tmp_path / f"replay-{log.parent.name}-{log.stem}.json"
    out.unlink(missing_ok=True)
    r = front_door("replay", str(log), "--json", str(out))
    assert "Traceback" not in r.stderr, r.stderr
    result = json.loads(out.read_text()) if out.exists() else None
    return Replay(r.returncode, r.stdout, r.stderr, result)


def assert_identical(rp: Replay, n: Optional[int] = None) -> None:
    assert rp.rc == 0, rp.describe()
    assert rp.result is not None
    assert rp.result["identical"] is True and rp.result["first_mismatch_tick"] is None
    assert rp.result["fields"] == {}
    assert f"replay: {rp.result['commands']} commands reproduced bit for bit (ticks " in rp.stdout, rp.stdout
    if n is not None:
        assert rp.result["commands"] == n, rp.describe()
        assert f"replay: {n} commands reproduced bit for bit (ticks 0..{n - 1})" in rp.stdout, rp.stdout


# --- logs ---------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def lcm_module() -> ModuleType:
    import lcm  # the venv's lcm wheel (the python running pytest)
    return lcm


@pytest.fixture(scope="module")
def lcm_types() -> ModuleType:
    py_dir = Path(os.environ.get("FLEXARM_LCM_PY", BUILD_DIR / "lcm_gen" / "python"))
    if not (py_dir / "flexarm" / "__init__.py").is_file():
        pytest.fail(f"no generated LCM python package under {py_dir}")
    if str(py_dir) not in sys.path:
        sys.path.insert(0, str(py_dir))
    return importlib.import_module("flexarm")


def sim_log(out: Path, *args: str) -> Path:
    r = front_door("sim", "--duration", "3", "--out", str(out), *args)
    assert r.returncode == 0, f"flexarm sim {' '.join(args)} failed (exit {r.returncode}):\n{r.stderr}"
    return out / "sim.lcmlog"


def sil_log(out: Path, *args: str) -> Path:
    r = front_door("run", *SIL_ARGS, "--out", str(out), *args)
    assert r.returncode == 0, f"flexarm run {' '.join(args)} failed (exit {r.returncode}):\n{r.stdout}\n{r.stderr}"
    return out / "run.lcmlog"


@pytest.fixture(scope="module")
def paper_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return sim_log(tmp_path_factory.mktemp("replay") / "paper")


@pytest.fixture(scope="module")
def smc_sat_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return sim_log(tmp_path_factory.mktemp("replay") / "smc_sat", "--controller", "smc", "--switching", "sat")


Rewrite = Callable[[str, bytes], Optional[bytes]]  # (channel, payload) -> new payload, or None: drop


def rewrite_log(lcm: ModuleType, src: Path, dst: Path, change: Rewrite) -> int:
    """Copies src to dst event by event through `change`; returns how many events it changed."""
    changed = 0
    reader = lcm.EventLog(str(src), "r")
    writer = lcm.EventLog(str(dst), "w", overwrite=True)
    for ev in reader:
        data = change(ev.channel, ev.data)
        if data != ev.data:
            changed += 1
        if data is not None:
            writer.write_event(ev.timestamp, ev.channel, data)
    writer.close()
    reader.close()
    return changed


def tick_of(types: ModuleType, channel: str, data: bytes) -> Optional[int]:
    if channel == COMMAND:
        return int(types.actuator_cmd_t.decode(data).tick)
    if channel == SAMPLE:
        return int(types.sensor_sample_t.decode(data).tick)
    return None


# --- (1), (2) fresh sim logs -------------------------------------------------------------------

def test_sim_log_replays_bit_for_bit(paper_log: Path, tmp_path: Path) -> None:
    rp = replay(paper_log, tmp_path)
    assert_identical(rp, TICKS_3S)
    assert rp.result is not None and rp.result["samples_skipped"] == 0
    assert "sim controller=ntsmc switching=fuzzy avsc=on" in rp.result["role"]


def test_smc_sat_sim_log_replays_bit_for_bit(smc_sat_log: Path, tmp_path: Path) -> None:
    rp = replay(smc_sat_log, tmp_path)
    assert_identical(rp, TICKS_3S)
    assert rp.result is not None and "controller=smc switching=sat" in rp.result["role"]


def test_role_overrides_are_applied(smc_sat_log: Path, tmp_path: Path, lcm_module: ModuleType,
                                    lcm_types: ModuleType) -> None:
    """The SMC-sat run's configuration text is the default (NTSMC fuzzy): only the role's
    controller= / switching= make the replay reproduce it. Claiming NTSMC fuzzy in the role
    must therefore make every command differ."""
    def change(channel: str, data: bytes) -> Optional[bytes]:
        if channel != RUN_INFO:
            return data
        info = lcm_types.run_info_t.decode(data)
        info.role = info.role.replace("controller=smc", "controller=ntsmc").replace("switching=sat", "switching=fuzzy")
        return info.encode()
    lied = tmp_path / "lied.lcmlog"
    assert rewrite_log(lcm_module, smc_sat_log, lied, change) == 1
    rp = replay(lied, tmp_path)
    assert rp.rc == 1, rp.describe()
    assert rp.result is not None and rp.result["first_mismatch_tick"] == 0


# --- (3), (4) altered logs ---------------------------------------------------------------------

def test_altered_command_is_reported_with_its_tick_and_field(paper_log: Path, tmp_path: Path,
                                                             lcm_module: ModuleType,
                                                             lcm_types: ModuleType) -> None:
    values: dict[str, float] = {}

    def change(channel: str, data: bytes) -> Optional[bytes]:
        if channel != COMMAND or tick_of(lcm_types, channel, data) != 1234:
            return data
        cmd = lcm_types.actuator_cmd_t.decode(data)
        tau = list(cmd.tau_Nm)  # decoded fixed arrays are tuples
        values["old"] = tau[1]
        tau[1] = tau[1] * (1.0 + 1e-12)
        values["new"] = tau[1]
        cmd.tau_Nm = tau
        return cmd.encode()

    altered = tmp_path / "command1234.lcmlog"
    assert rewrite_log(lcm_module, paper_log, altered, change) == 1
    assert values["new"] != values["old"]  # the change is representable
    rp = replay(altered, tmp_path)
    assert rp.rc == 1, rp.describe()
    assert "tick 1234" in rp.stdout and "tau_Nm[1]" in rp.stdout, rp.stdout
    # The report prints 17 significant digits (%.17g): enough to tell any two doubles apart.
    assert f"recorded {values['new']:.17g}" in rp.stdout and f"replayed {values['old']:.17g}" in rp.stdout, rp.stdout
    res = rp.result
    assert res is not None
    assert res["identical"] is False and res["first_mismatch_tick"] == 1234
    assert set(res["fields"]) == {"tau_Nm[1]"}, res["fields"]
    assert res["fields"]["tau_Nm[1]"] == {"recorded": values["new"], "replayed": values["old"]}
    # Commands do not feed back into the replay: only that command differs.
    assert res["mismatching_commands"] == 1 and res["commands"] == TICKS_3S


def _alter_sample(paper_log: Path, dst: Path, lcm: ModuleType, types: ModuleType, tick: int,
                  field: str, index: Optional[int], delta: float) -> None:
    def change(channel: str, data: bytes) -> Optional[bytes]:
        if channel != SAMPLE or tick_of(types, channel, data) != tick:
            return data
        s = types.sensor_sample_t.decode(data)
        if index is None:
            setattr(s, field, getattr(s, field) + delta)
        else:
            values = list(getattr(s, field))  # decoded fixed arrays are tuples
            values[index] += delta
            setattr(s, field, values)
        return s.encode()
    assert rewrite_log(lcm, paper_log, dst, change) == 1


def test_altered_sample_changes_the_commands_from_its_tick(paper_log: Path, tmp_path: Path,
                                                           lcm_module: ModuleType,
                                                           lcm_types: ModuleType) -> None:
    altered = tmp_path / "sample500.lcmlog"
    _alter_sample(paper_log, altered, lcm_module, lcm_types, 500, "joint_angle", 0, 1e-9)
    rp = replay(altered, tmp_path)
    assert rp.rc == 1, rp.describe()
    res = rp.result
    assert res is not None and res["first_mismatch_tick"] == 500, rp.describe()
    assert "tick 500" in rp.stdout
    assert any(k.startswith("tau_Nm[") for k in res["fields"]), res["fields"]
    # The controller's state (the grasp integral) does not depend on the joint angles: the
    # commands after tick 500 are reproduced again.
    assert res["last_mismatch_tick"] == 500 and res["mismatching_commands"] == 1, res


def test_altered_grip_force_changes_every_later_command(paper_log: Path, tmp_path: Path,
                                                        lcm_module: ModuleType, lcm_types: ModuleType) -> None:
    """The grip force feeds the grasp loop's integrator (the controller state): replay is
    stateful, and a changed sample at tick 500 changes uj from tick 500 to the end."""
    altered = tmp_path / "grip500.lcmlog"
    _alter_sample(paper_log, altered, lcm_module, lcm_types, 500, "grip_force_N", None, 1e-6)
    rp = replay(altered, tmp_path)
    assert rp.rc == 1, rp.describe()
    res = rp.result
    assert res is not None and res["first_mismatch_tick"] == 500 and "uj_N" in res["fields"], rp.describe()
    assert res["last_mismatch_tick"] == TICKS_3S - 1
    assert res["mismatching_commands"] == TICKS_3S - 500, res


# --- (5), (6) SIL logs -------------------------------------------------------------------------

def test_sil_lockstep_log_replays_bit_for_bit(tmp_path: Path) -> None:
    log = sil_log(tmp_path / "lockstep", "--clock", "lockstep")
    rp = replay(log, tmp_path)
    assert_identical(rp, TICKS_3S)
    assert rp.result is not None and rp.result["role"].startswith("firmware clock=lockstep")
    # The run directory `flexarm run` prints stands for its run.lcmlog.
    rp_dir = replay(log.parent, tmp_path)
    assert_identical(rp_dir, TICKS_3S)
    assert rp_dir.result == rp.result


def check_realtime_replay(log: Path, tmp_path: Path, lcm: ModuleType, types: ModuleType) -> dict[str, Any]:
    commands, samples = set(), set()
    for ev in lcm.EventLog(str(log), "r"):
        if ev.channel == COMMAND:
            commands.add(tick_of(types, ev.channel, ev.data))
        elif ev.channel == SAMPLE:
            samples.add(tick_of(types, ev.channel, ev.data))
    rp = replay(log, tmp_path)
    assert_identical(rp)
    res = rp.result
    assert res is not None and res["role"].startswith("firmware clock=realtime")
    # Exactly the processed samples (those with a command) are replayed, the others skipped.
    assert res["commands"] == len(commands) and res["samples"] == len(samples) == TICKS_3S
    assert res["samples_skipped"] == len(samples - commands)
    assert res["first_tick"] == min(commands) and res["last_tick"] == max(commands)
    print(f"{log}: {len(commands)} commands for {len(samples)} samples, "
          f"{res['samples_skipped']} samples skipped by the firmware")
    return res


def test_sil_realtime_log_replays_bit_for_bit(tmp_path: Path, lcm_module: ModuleType,
                                              lcm_types: ModuleType) -> None:
    check_realtime_replay(sil_log(tmp_path / "realtime", "--clock", "realtime"), tmp_path, lcm_module, lcm_types)


def test_overloaded_realtime_log_replays_bit_for_bit(tmp_path: Path, lcm_module: ModuleType,
                                                     lcm_types: ModuleType) -> None:
    """The firmware busy-waits 1.5 ms every 20th cycle: it misses deadlines and skips many
    samples (overrun policy: skip); the commands it did send are still reproduced."""
    log = sil_log(tmp_path / "overload", "--clock", "realtime", "--inject-load", "1500:20")
    res = check_realtime_replay(log, tmp_path, lcm_module, lcm_types)
    assert res["samples_skipped"] >= 50, res


# --- killed runs and bad inputs ------------------------------------------------------------------

def test_truncated_last_event_is_tolerated(paper_log: Path, tmp_path: Path) -> None:
    data = paper_log.read_bytes()
    cut = tmp_path / "killed.lcmlog"
    start = data.index(b"\xed\xa1\xda\x01", len(data) * 2 // 3)  # an event's magic number
    cut.write_bytes(data[: start + 40])  # ends inside that event, as a killed run's log may
    rp = replay(cut, tmp_path)
    assert_identical(rp)
    assert rp.result is not None and rp.result["truncated"] is True
    assert "truncated" in rp.stdout and 1000 < rp.result["commands"] < TICKS_3S


def test_a_run_info_whose_gain_is_not_of_its_design_is_refused(paper_log: Path, tmp_path: Path,
                                                                lcm_module: ModuleType, lcm_types: ModuleType) -> None:
    """The replay takes the gain from the run info (any design replays, tests/py/test_controller_models.py);
    a gain_hash that is not its configuration's design, or a damaged gain, is refused."""
    def change(channel: str, data: bytes) -> Optional[bytes]:
        if channel != RUN_INFO:
            return data
        info = lcm_types.run_info_t.decode(data)
        info.gain_hash = "0123456789abcdef"
        return info.encode()
    other = tmp_path / "other_gain.lcmlog"
    assert rewrite_log(lcm_module, paper_log, other, change) == 1
    rp = replay(other, tmp_path)
    assert rp.rc == 2 and rp.result is None, rp.describe()
    assert "0123456789abcdef" in rp.stderr and "the run info is inconsistent" in rp.stderr, rp.stderr

    def damage(channel: str, data: bytes) -> Optional[bytes]:
        if channel != RUN_INFO:
            return data
        info = lcm_types.run_info_t.decode(data)
        info.avsc_gain = info.avsc_gain[:-1]
        return info.encode()
    damaged = tmp_path / "damaged_gain.lcmlog"
    assert rewrite_log(lcm_module, paper_log, damaged, damage) == 1
    rp = replay(damaged, tmp_path)
    assert rp.rc == 2 and "avsc_gain" in rp.stderr and "not 8 comma-separated" in rp.stderr, rp.describe()


def test_bad_inputs_exit_2_with_a_message(paper_log: Path, tmp_path: Path, lcm_module: ModuleType) -> None:
    text = tmp_path / "notes.txt"
    text.write_text("this is not an LCM event log\n" * 20)
    no_info = tmp_path / "no_info.lcmlog"
    assert rewrite_log(lcm_module, paper_log, no_info,
                       lambda ch, data: None if ch == RUN_INFO else data) == 1
    no_samples = tmp_path / "no_samples.lcmlog"
    assert rewrite_log(lcm_module, paper_log, no_samples,
                       lambda ch, data: None if ch == SAMPLE else data) == TICKS_3S
    empty = tmp_path / "empty.lcmlog"
    empty.write_bytes(b"")
    cases = {
        tmp_path / "does_not_exist.lcmlog": "no such",
        text: "not an LCM event log",
        empty: "not an LCM event log",
        no_info: "no run info",
        no_samples: "no sensor samples",
        tmp_path: "not a regular file",
    }
    for path, message in cases.items():
        rp = replay(path, tmp_path)
        assert rp.rc == 2, f"{path}: {rp.describe()}"
        assert message in rp.stderr, f"{path}: {rp.describe()}"
        assert rp.result is None


def test_run_directory_stands_for_its_log(paper_log: Path, tmp_path: Path) -> None:
    """A run directory is replayed through the log in it; without one (or with both kinds)
    the error names what is missing, exit 2."""
    rp = replay(paper_log.parent, tmp_path)   # `flexarm sim --out DIR`: DIR/sim.lcmlog
    assert_identical(rp, TICKS_3S)
    empty = tmp_path / "empty_run"
    empty.mkdir()
    (empty / "metrics.json").write_text("{}\n")
    rp = replay(empty, tmp_path)
    assert rp.rc == 2 and rp.result is None, rp.describe()
    assert "run.lcmlog" in rp.stderr and "sim.lcmlog" in rp.stderr, rp.stderr
    both = tmp_path / "both"
    both.mkdir()
    for name in ("run.lcmlog", "sim.lcmlog"):
        (both / name).write_bytes(paper_log.read_bytes())
    rp = replay(both, tmp_path)
    assert rp.rc == 2 and "holds both" in rp.stderr, rp.describe()


def test_help_exits_0() -> None:
    r = front_door("replay", "--help")
    assert r.returncode == 0, r.stderr
    assert "bit for bit" in r.stdout and "--json" in r.stdout
    assert "run directory" in r.stdout
