"""The campaign's Dask cluster: a LocalCluster of single-threaded worker processes here, or a
running scheduler (--scheduler), and the check that it can run the campaign before any run.

The check (check_cluster): the scheduler must import the same flexarm as the client (it
unpickles the task graph, which names flexarm's functions), and every worker must import the
same flexarm (version and commit) and complete one short in-process run with its own build tree.
Anything else is refused with exit 2 and a message that says what is missing and how to start the
scheduler and the workers (docs/campaigns.md, "More than one machine"): nothing is written, no
run starts. The probe is a closure, so cloudpickle ships it by value: it reaches a process that
cannot import flexarm and says so, instead of failing to unpickle.

The LocalCluster's processes ignore SIGINT: a Ctrl-C reaches the client only, which stops the
campaign with flexarm's one-line message (exit 6), not with a KeyboardInterrupt traceback from
every worker; and its logs below CRITICAL stay in the workers (the campaign's failures are rows).
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import pickle
import signal
from contextlib import contextmanager
from dataclasses import replace
from typing import Any, Callable, Iterator, Optional

from ..errors import ConfigError
from .runner import CampaignSpec

PROBE_DURATION_S = 0.2  # the trivial run of each worker: 200 ticks, in process
CONNECT_TIMEOUT = "10s"

HOW_TO_START = (
    "start the scheduler and every worker from a checkout of the same commit, built (`tools/flexarm test`, or "
    "`tools/flexarm sim --duration 1 --out runs/build-check`), with that checkout's venv:\n"
    "  .venv/bin/dask scheduler --host 0.0.0.0 --port 8786\n"
    "  .venv/bin/dask worker tcp://SCHEDULER:8786 --nworkers auto --nthreads 1\n"
    "(docs/campaigns.md, \"More than one machine\")")


@contextmanager
def cluster(scheduler: Optional[str], workers: Optional[int]) -> Iterator[Any]:
    """A Dask client, on the scheduler given or on a LocalCluster started here (and stopped
    when the block ends)."""
    dask: Any = importlib.import_module("distributed")  # untyped: used through Any
    if scheduler:
        try:
            client = dask.Client(scheduler, timeout=CONNECT_TIMEOUT)
        except (OSError, TimeoutError) as e:
            raise ConfigError(f"--scheduler {scheduler}: no Dask scheduler answers there ({e})\n{HOW_TO_START}") from e
        try:
            yield client
        finally:
            client.close()
        return
    from ..paths import REPO
    # The workers are new processes: they find flexarm where this process does.
    tools = str(REPO / "tools")
    if tools not in os.environ.get("PYTHONPATH", "").split(os.pathsep):
        os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (tools, os.environ.get("PYTHONPATH")) if p)
    n = workers or os.cpu_count() or 1
    dashboard = ":0" if importlib.util.find_spec("bokeh") else None  # the dashboard needs bokeh
    before = signal.signal(signal.SIGINT, signal.SIG_IGN)  # inherited: Python keeps an ignored SIGINT ignored
    try:
        local = dask.LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=dashboard,
                                  silence_logs=50)
    finally:
        signal.signal(signal.SIGINT, before)
    client = dask.Client(local)
    try:
        yield client
    finally:
        client.close()
        local.close()


def _probe() -> Callable[[bytes], dict[str, Any]]:
    """The function each cluster process runs (shipped by value: see the module docstring)."""

    def probe(spec_blob: bytes) -> dict[str, Any]:
        import importlib as il
        import socket
        import sys
        where = {"host": socket.gethostname(), "python": sys.executable}
        try:
            version = il.import_module("flexarm_py.version").version()
            commit = il.import_module("flexarm_py.runs.provenance").git_commit()
            paths = il.import_module("flexarm_py.paths")
            il.import_module("flexarm_py.campaign.runner")  # what the task graph names
        except Exception as e:  # any import failure is the answer, not an error of the probe
            return {**where, "error": f"cannot import flexarm ({type(e).__name__}: {e})"}
        out = {**where, "version": version, "commit": commit, "repo": str(paths.REPO)}
        if spec_blob:
            try:
                runner = il.import_module("flexarm_py.campaign.runner")
                row, _ = runner.run_one(pickle.loads(spec_blob), 0, paths.REPO / "build" / "release")
            except Exception as e:
                row = {"status": f"{type(e).__name__}: {e}"}
            if row["status"] != "ok":
                out["error"] = (f"its trivial in-process run ({PROBE_DURATION_S:g} s, build tree "
                                f"{paths.REPO / 'build' / 'release'}) failed: {row['status']}"[:600])
        return out

    return probe


def check_cluster(client: Any, spec: CampaignSpec) -> int:
    """Refuses (exit 2) a cluster that cannot run this campaign; the number of workers."""
    from ..runs.provenance import git_commit
    from ..version import version

    want = (version(), git_commit())
    probe = _probe()
    problems: list[str] = []
    try:
        sched = client.run_on_scheduler(probe, b"")
    except Exception as e:
        sched = {"error": f"the probe could not run there ({type(e).__name__}: {e})"}
    problems += _mismatch("the scheduler", sched, want)
    # The base configuration undispersed (the nominal run, which the client has run already): a
    # run that fails by its draw is the campaign's result, not the cluster's fault.
    d = spec.dispersions
    trivial = replace(spec, runs=1, duration_s=PROBE_DURATION_S, transport="inproc", dispersions=d.nominal())
    answers: dict[str, Any] = client.run(probe, pickle.dumps(trivial), on_error="return")
    if not answers:
        problems.append("the scheduler has no workers")
    for addr, a in sorted(answers.items()):
        if isinstance(a, BaseException):
            a = {"error": f"the probe failed ({type(a).__name__}: {a})"}
        problems += _mismatch(f"worker {addr}", a, want)
    if problems:
        raise ConfigError("the Dask cluster cannot run this campaign (nothing was run):\n  " + "\n  ".join(problems)
                          + f"\n{HOW_TO_START}")
    return len(answers)


def _mismatch(who: str, a: dict[str, Any], want: tuple[str, str]) -> list[str]:
    where = f" (host {a['host']}, {a['python']})" if "host" in a else ""
    if "error" in a and "version" not in a:
        return [f"{who}{where}: {a['error']}"]
    out = []
    if (a["version"], a["commit"]) != want:
        out.append(f"{who}{where}: flexarm {a['version']} at commit {a['commit']} in {a['repo']}, the client's is "
                   f"{want[0]} at {want[1]}")
    if "error" in a:
        out.append(f"{who}{where}: {a['error']}")
    return out


def lost_workers(client: Any, seen: set[str]) -> list[str]:
    """Workers that were in `seen` and are gone now (seen is updated): for a one-line message."""
    now = set(client.scheduler_info().get("workers", {}))
    gone = sorted(seen - now)
    seen.clear()
    seen.update(now)
    return gone

