"""One batch of a campaign's runs, on whichever Dask worker gets it: each run's configuration is
drawn from (campaign seed, index) alone (dispersions.py), run (in process, or as a full SIL over
LCM or CAN), checked against the requirements and flattened into one result row. A run that fails
(a refused configuration, a diverged plant, a crashed process) is a row with its reason; nothing
here writes into the campaign directory (a worker may be another machine)."""

from __future__ import annotations

import os
import socket
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional

from .dispersions import Dispersions

FIXED_COLUMNS = ("index", "seed", "status", "passed", "log_digest")
TAIL_COLUMNS = ("worker", "wall_s", "config_toml")


@dataclass(frozen=True)
class CampaignSpec:
    """What every worker needs (pickled once to each): no path of the client's machine is used
    but the base configuration's name, for the record."""
    seed: int
    runs: int
    duration_s: float
    transport: str
    base_path: Optional[str]
    base_doc: dict[str, Any]
    dispersions: Dispersions


def flatten_metrics(m: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """metrics.json under dotted names (a list of numbers as name[i]); configuration and the
    requirements' detail are kept out (the row has its own columns for them)."""
    out: dict[str, Any] = {}
    for k, v in m.items():
        name = f"{prefix}{k}"
        if not prefix and k in ("configuration", "requirements"):
            continue
        if isinstance(v, dict):
            out.update(flatten_metrics(v, name + "."))
        elif isinstance(v, list) and all(isinstance(x, (int, float)) or x is None for x in v):
            out.update({f"{name}[{i}]": x for i, x in enumerate(v)})
        elif isinstance(v, (int, float, str, bool)) or v is None:
            out[name] = v
    return out


def requirement_columns(req: Any) -> dict[str, Any]:
    """requirements.<name>.passed and the figure it judged (.value, or .lo and .hi of a band)."""
    out: dict[str, Any] = {}
    for name, e in (req or {}).get("results", {}).items() if isinstance(req, dict) else []:
        out[f"requirements.{name}.passed"] = None if e["verdict"] == "n/a" else e["verdict"] == "PASS"
        v = e.get("value")
        if isinstance(v, list):
            out[f"requirements.{name}.lo"], out[f"requirements.{name}.hi"] = v
        else:
            out[f"requirements.{name}.value"] = v
    return out


def worker_name() -> str:
    try:
        from distributed import get_worker
        return str(get_worker().name)
    except (ImportError, ValueError):
        return f"{socket.gethostname()}:{os.getpid()}"


def run_one(spec: CampaignSpec, index: int, build: Path, out: Optional[Path] = None,
            transport: Optional[str] = None) -> tuple[dict[str, Any], Optional[dict[str, Any]]]:
    """Run index: its row and its metrics (None when it failed). out: keep its full logs there
    (a rerun), else a scratch directory that is removed."""
    from ..errors import FlexarmError
    from ..runs.config import config_text, resolve_doc

    t0 = time.perf_counter()
    run_seed, sets, values = spec.dispersions.draw(spec.seed, index)
    row: dict[str, Any] = {"index": index, "seed": run_seed, "status": "ok", "passed": None, "log_digest": None,
                           **values}
    metrics: Optional[dict[str, Any]] = None
    try:
        base = Path(spec.base_path) if spec.base_path else None
        rc = resolve_doc(build, base, spec.base_doc, sets)
        # The maneuver flown: the drawn choice as written, else the configuration's name.
        row.setdefault("scenario", str(rc.doc.get("scenario", {}).get("name", "paper")))
        row["config_toml"] = config_text(rc)
        metrics = _execute(build, rc, spec.duration_s, transport or spec.transport, out)
        row.update(flatten_metrics(metrics))
        req = metrics.get("requirements")
        row["passed"] = req["passed"] if isinstance(req, dict) else None
        row.update(requirement_columns(req))
        row["log_digest"] = metrics.get("log_digest")
    except FlexarmError as e:
        # One line, every part of the message (the last lines name the key).
        row["status"] = " ".join(x.strip() for x in str(e).splitlines() if x.strip())[:1000] or \
            f"failed (exit {e.exit_code})"
        metrics = None
    row["worker"] = worker_name()
    row["wall_s"] = time.perf_counter() - t0
    return row, metrics


def _execute(build: Path, rc: Any, duration: float, transport: str, out: Optional[Path]) -> dict[str, Any]:
    if transport == "inproc" and out is None:
        # In this process (flexarm_native): no process, no log file; the same metrics and digest as
        # flexarm_sim's (tests/py/test_native.py). The full logs of a rerun come from flexarm_sim.
        from ..runs.native_sim import simulate_metrics
        return simulate_metrics(rc, duration, build=build)[0]
    with tempfile.TemporaryDirectory(prefix="flexarm-mc-") as tmp:
        where = out if out is not None else Path(tmp) / "run"
        if transport == "inproc":
            from ..runs.sim import simulate
            return simulate(build, where, None, None, None, duration, rc.base, quiet=True, run_config=rc)
        from ..runs.sil import sil_run
        return sil_run(build, where, controller=None, switching=None, avsc=None, clock="lockstep",
                       duration=duration, config=rc.base, netns=None, peer_timeout=None, quiet=True,
                       transport=transport, run_config=rc)


def run_batch(spec: CampaignSpec, indices: list[int]) -> list[dict[str, Any]]:
    """The rows of these runs (the Dask task: one batch, to amortize scheduling)."""
    from ..paths import REPO

    build = REPO / "build" / "release"
    return [run_one(spec, i, build)[0] for i in indices]
