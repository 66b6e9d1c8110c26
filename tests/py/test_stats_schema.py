"""The stats files have one schema and their reader asks for it strictly (issue: a renamed
counter silently became 0 through `.get(k, 0)`).

The C++ stats structs pair each counter with its key once (`visit_fields`; tests/cpp
test_stats_fields.cpp holds each struct's field count to its size). Here, on a real lockstep run
of each transport: every key the metrics read is there, and removing any one of them from a stats
file makes the metrics fail with a StatsError naming that file and key, never a quiet default."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import pytest

from flexarm_py.analysis.metrics import timing_metrics
from flexarm_py.logs.lcmlog import read_log
from flexarm_py.logs.stats import Stats, StatsError, load_stats
from support.paths import BUILD_DIR
from support.sil import front_door, needs_netns

# Keys the metrics must read from each stats file (a subset: the test fails if one is not read).
MUST_READ = {
    "lcm": {"firmware_stats.json": {"transport", "cycle_slips", "commands_sent", "rejected_samples", "safety"},
            "plant_stats.json": {"clock", "samples_sent", "held_ticks", "commands_rejected", "stale_ticks"}},
    "can": {"firmware_stats.json": {"transport", "cycle_slips", "bus", "e2e", "injected", "safety", "foreign_syncs"},
            "plant_stats.json": {"clock", "profile", "held_ticks", "implausible_syncs", "bus_load_max_pct"}},
}


def test_a_missing_key_names_the_file_and_the_key(tmp_path: Path) -> None:
    s = Stats({"a": 1, "safety": {"held_ticks": 3}}, "firmware_stats.json")
    assert s["a"] == 1 and s["safety"]["held_ticks"] == 3
    with pytest.raises(StatsError, match=r"firmware_stats\.json: no 'b'"):
        s["b"]
    with pytest.raises(StatsError, match=r"firmware_stats\.json\.safety: no 'hold'"):
        s["safety"]["hold"]
    with pytest.raises(StatsError, match="no 'b'"):  # no default hides a renamed counter
        s.get("b", 0)
    with pytest.raises(StatsError, match="missing"):
        load_stats(tmp_path / "firmware_stats.json")
    (tmp_path / "plant_stats.json").write_text("[1]")
    with pytest.raises(StatsError, match="not a JSON object"):
        load_stats(tmp_path / "plant_stats.json")


def _without(stats: dict[str, Any], path: tuple[str, ...]) -> dict[str, Any]:
    out = copy.deepcopy(stats)
    node = out
    for k in path[:-1]:
        node = node[k]
    del node[path[-1]]
    return out


def _keys(d: dict[str, Any], top: tuple[str, ...] = ()) -> list[tuple[str, ...]]:
    """Top-level keys and those of "safety" (the flight cycle's counters, read one by one)."""
    out = [(*top, k) for k in d]
    if not top and isinstance(d.get("safety"), dict):
        out += _keys(d["safety"], ("safety",))
    return out


@needs_netns
@pytest.mark.parametrize("transport", ["lcm", "can"])
def test_every_key_the_metrics_read_is_required(tmp_path: Path, transport: str) -> None:
    out = tmp_path / "run"
    r = front_door("run", "--out", str(out), "--transport", transport, "--clock", "lockstep", "--duration", "0.3",
                   "--no-report")
    assert r.rc == 0, r.stderr[-3000:]
    log = read_log(out / "run.lcmlog", BUILD_DIR)
    files = {name: dict(load_stats(out / name)) for name in ("firmware_stats.json", "plant_stats.json")}

    def metrics(fw: dict[str, Any], pl: dict[str, Any]) -> dict[str, Any]:
        return timing_metrics(log, Stats(fw, "firmware_stats.json"), Stats(pl, "plant_stats.json"))

    metrics(files["firmware_stats.json"], files["plant_stats.json"])  # whole: no error
    read: dict[str, set[str]] = {}
    for name, stats in files.items():
        read[name] = set()
        for path in _keys(stats):
            cut = {n: (_without(s, path) if n == name else s) for n, s in files.items()}
            try:
                metrics(cut["firmware_stats.json"], cut["plant_stats.json"])
            except StatsError as e:
                where = ".".join((name, *path[:-1]))
                assert f"{where}: no '{path[-1]}'" in str(e), (path, str(e))
                read[name].add(".".join(path))
            # else: a key the metrics do not read (the process's own record)
    for name, keys in MUST_READ[transport].items():
        assert keys <= read[name], (name, sorted(keys - read[name]))
    print({n: len(k) for n, k in read.items()}, "keys required")
