"""The report of a campaign (`tools/flexarm campaign report DIR`): DIR/report.md and DIR/plots/,
from DIR/campaign.json and DIR/results.parquet alone (no build, no rerun).

Sections: a summary (runs, failures to run by reason, wall time, workers); the pass rate overall
and per requirement with 95 % intervals (Wilson score, and Clopper-Pearson for the overall
rate); the same by scenario (the maneuver each run flew); a histogram of every metric that varies (nominal value and requirement bounds marked);
each requirement's figure against each dispersed parameter; the Spearman rank correlation of
every requirement figure and key metric with every dispersed parameter, sorted by |rho|; the
worst runs by each of those figures, with the command that reruns each with its full logs.

Everything works on whole columns (numpy arrays from the Arrow table, config_toml never read),
so a campaign of 10 000 runs reports in seconds; scatter plots show at most MAX_SCATTER_POINTS
runs (every failing one first).
"""

from __future__ import annotations

import json
import math
import re
import warnings
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

import numpy as np

from ..errors import FlexarmError
from ..report.markdown import Plot, embed, fmt, make_dirs, table, unit, write_md
from ..report.plotting import finish, new_figure, style

SPEC_FILE = "campaign.json"       # engine.SPEC_FILE (not imported: engine pulls in the runner)
REPORT = "report.md"
MAX_SCATTER_POINTS = 5000         # per panel; failing runs are drawn first, then a fixed sample of the others
WORST = 5                         # worst runs listed per figure
HIST_COLS = 3                     # histogram panels per row
SCATTER_COLS = 4
TOP_PAIRS = 20                    # rows of the overall sensitivity table
_BOOK = {"index", "seed", "status", "passed", "log_digest", "worker", "wall_s", "config_toml"}
# The metrics ranked besides the requirement figures: name (or name prefix of a vector, "x[") -> what is
# worst: "high" the largest, "low" the smallest, "dev" the farthest from the nominal run's value.
KEY_METRICS: dict[str, str] = {
    "tracking.pos_rms_mm": "high", "tracking.pos_max_mm": "high", "tracking.att_rms_mrad": "high",
    "tracking.t_settle_1mm_s": "high", "vibration.eta1_rms_mm": "high", "vibration.eta2_rms_mm": "high",
    "grasp.fg_mean_N": "dev", "grasp.fg_std_N": "high", "effort.tau_rms_Nm[": "high",
    "effort.tau_tv_Nm_per_s": "high", "momentum_drift.angular": "high",
}
_NUMERIC = ("double", "float", "int64", "int32", "int16", "int8", "uint64", "uint32", "uint16", "uint8", "bool")


@dataclass
class Figure:
    """A column ranked for sensitivity and worst runs: a requirement's figure or a key metric."""
    column: str
    label: str
    worst: str                       # "high", "low", "band" or "dev"
    lo: Optional[float] = None       # the requirement's bounds (None: a metric)
    hi: Optional[float] = None
    requirement: Optional[str] = None
    no_value_is_worst: bool = False  # a null in a run that ran (never settled) fails: ranks worst


@dataclass
class Campaign:
    directory: Path
    rec: dict[str, Any]
    n: int                                   # finished runs (rows)
    index: np.ndarray                        # int64
    ok: np.ndarray                           # bool: the run ran
    cols: dict[str, np.ndarray] = field(default_factory=dict)   # numeric columns as float (nan: null)
    types: dict[str, str] = field(default_factory=dict)
    status: list[str] = field(default_factory=list)
    workers: list[Optional[str]] = field(default_factory=list)
    passed: Optional[np.ndarray] = None      # float: 1, 0, nan (null)
    scenario: list[Optional[str]] = field(default_factory=list)  # the maneuver each run flew

    def num(self, name: str) -> np.ndarray:
        return self.cols[name]

    def nominal(self, name: str) -> Optional[float]:
        v = (self.rec.get("nominal") or {}).get(name)
        return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else None


# ---------------------------------------------------------------------------------------------- loading

def _load(directory: Path) -> Campaign:
    import pyarrow as pa
    import pyarrow.compute as pc
    import pyarrow.parquet as pq

    from .results import TABLE

    spec = directory / SPEC_FILE
    if not spec.is_file():
        raise FlexarmError(f"{directory}: not a campaign directory (no {SPEC_FILE})", 2)
    try:
        rec = json.loads(spec.read_text())
    except (OSError, ValueError) as e:
        raise FlexarmError(f"{spec}: unreadable ({e})", 2) from e
    if not isinstance(rec, dict) or not isinstance(rec.get("columns"), list):
        raise FlexarmError(f"{spec}: not a campaign record (no columns)", 2)
    table_dir = directory / TABLE
    parts = sorted(table_dir.glob("part-*.parquet")) if table_dir.is_dir() else []
    if not parts:
        raise FlexarmError(f"{directory}: no finished run yet (no part in {TABLE}): run or resume the campaign", 2)
    try:
        names = [n for n in pq.read_schema(parts[0]).names if n != "config_toml"]
        t = pq.read_table(table_dir, columns=names).sort_by("index")
    except (OSError, pa.ArrowException) as e:
        raise FlexarmError(f"{table_dir}: unreadable result table ({e})", 2) from e
    if t.num_rows == 0:
        raise FlexarmError(f"{directory}: no finished run yet ({TABLE} has no row)", 2)
    status = [s if s is not None else "no status" for s in t.column("status").to_pylist()]
    c = Campaign(directory, rec, t.num_rows, np.asarray(t.column("index").to_numpy(), dtype=np.int64),
                 np.array([s == "ok" for s in status]), status=status)
    c.workers = t.column("worker").to_pylist() if "worker" in names else [None] * c.n
    c.scenario = t.column("scenario").to_pylist() if "scenario" in names else [None] * c.n
    for name in names:
        typ = str(t.schema.field(name).type)
        c.types[name] = typ
        if typ in _NUMERIC and name != "index":
            col = pc.cast(t.column(name), pa.float64())
            c.cols[name] = np.asarray(pc.fill_null(col, math.nan).to_numpy(), dtype=float)
    c.passed = c.cols.get("passed")
    return c


def _requirements(rec: dict[str, Any]) -> list[Any]:
    from ..analysis.requirements import parse_requirements

    doc = (rec.get("base_doc") or {}).get("requirements")
    if doc is None:
        return []
    try:
        return parse_requirements(doc)
    except FlexarmError as e:
        raise FlexarmError(f"{SPEC_FILE}: base_doc.requirements: {e}", 2) from e


def _figures(c: Campaign, reqs: list[Any]) -> tuple[list[Figure], list[Figure]]:
    """(the requirements' figures, the key metrics present) as columns of the table."""
    req_figs: list[Figure] = []
    for r in reqs:
        base = f"requirements.{r.name}"
        if f"{base}.value" in c.cols:
            worst = "band" if r.min is not None and r.max is not None else ("high" if r.max is not None else "low")
            req_figs.append(Figure(f"{base}.value", f"{r.name}: {r.what()}", worst, r.min, r.max, r.name, True))
        else:
            if f"{base}.lo" in c.cols:
                req_figs.append(Figure(f"{base}.lo", f"{r.name}: min of {r.what()}", "low", r.min, None, r.name, True))
            if f"{base}.hi" in c.cols:
                req_figs.append(Figure(f"{base}.hi", f"{r.name}: max of {r.what()}", "high", None, r.max, r.name, True))
    from ..analysis.requirements import SERIES

    judged = {r.metric for r in reqs if r.metric not in SERIES}  # already a requirement's figure
    keys: list[Figure] = []
    for name in c.cols:
        if name in judged:
            continue
        for k, worst in KEY_METRICS.items():
            if name == k or (k.endswith("[") and name.startswith(k)):
                keys.append(Figure(name, name, worst, no_value_is_worst=_is_settle(name)))
    return req_figs, keys


def _is_settle(name: str) -> bool:
    return name.split(".")[-1].startswith("t_settle")


def _metric_columns(c: Campaign) -> list[str]:
    values = set(c.rec.get("value_columns") or [])
    return [n for n in c.cols if n not in _BOOK and n not in values and not n.startswith("requirements.")
            and c.types[n] != "bool"]


def _constant(x: np.ndarray) -> Optional[str]:
    """Why a column is not plotted ("constant 3", "no value"), None if it varies."""
    f = x[np.isfinite(x)]
    if f.size == 0:
        return "no value in any run"
    if float(f.min()) == float(f.max()):
        v = float(f[0])
        return f"constant {fmt(int(v) if v.is_integer() and abs(v) < 2**53 else v)}"
    return None


# ------------------------------------------------------------------------------------------ statistics

def clopper_pearson(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """The exact (Clopper-Pearson) interval of k successes in n."""
    from scipy.stats import beta

    if n == 0:
        return math.nan, math.nan
    a = (1 - level) / 2
    lo = 0.0 if k == 0 else float(beta.ppf(a, k, n - k + 1))
    hi = 1.0 if k == n else float(beta.ppf(1 - a, k + 1, n - k))
    return lo, hi


def _pct(x: float) -> str:
    return f"{fmt(100 * x)} %"


def _rate_text(k: int, n: int) -> tuple[str, str, str]:
    from .engine import pass_rate

    p, lo, hi = pass_rate(k, n)
    return _pct(p), f"{fmt(100 * lo)} .. {fmt(100 * hi)} %", f"{k} / {n}"


def _score(fig: Figure, x: np.ndarray, nominal: Optional[float]) -> np.ndarray:
    """How bad each run is by this figure (higher is worse; nan: not ranked)."""
    if fig.worst == "high":
        s = x.copy()
    elif fig.worst == "low":
        s = -x
    elif fig.worst == "band":
        assert fig.lo is not None and fig.hi is not None
        s = np.maximum(fig.lo - x, x - fig.hi)
    else:
        s = np.abs(x - nominal) if nominal is not None else np.full_like(x, math.nan)
    if fig.no_value_is_worst:
        s = np.where(np.isnan(x), math.inf, s)
    return s


def _ranked(fig: Figure, c: Campaign) -> np.ndarray:
    """The figure for ranking: in runs that ran, a missing value (never settled) as the worst end."""
    x = c.num(fig.column)
    if fig.no_value_is_worst:
        bad = -math.inf if fig.worst == "low" else math.inf
        x = np.where(np.isnan(x) & c.ok, bad, x)
    return x


@dataclass
class Pair:
    figure: str
    parameter: str
    rho: float
    p: float
    n: int


def _sensitivity(c: Campaign, figs: list[Figure], params: list[str]) -> list[Pair]:
    from scipy.stats import spearmanr

    out: list[Pair] = []
    for fig in figs:
        y = _ranked(fig, c)
        for p in params:
            x = c.num(p)
            m = c.ok & np.isfinite(x) & ~np.isnan(y)
            n = int(m.sum())
            if n < 3 or _constant(x[m]) is not None or np.unique(y[m]).size < 2:
                continue
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                res = spearmanr(x[m], y[m])
            rho, pv = float(res.statistic), float(res.pvalue)
            if math.isfinite(rho):
                out.append(Pair(fig.column, p, rho, pv, n))
    out.sort(key=lambda q: (-abs(q.rho), q.p, q.figure, q.parameter))
    return out


# -------------------------------------------------------------------------------------------- plots

def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_")


def _hist(ax: Any, x: np.ndarray, title: str, nominal: Optional[float], lo: Optional[float],
          hi: Optional[float], missing: int) -> None:
    f = x[np.isfinite(x)]
    bins = int(min(60, max(10, math.sqrt(f.size))))
    counts, edges = np.histogram(f, bins=bins)
    ax.stairs(counts, edges, fill=True, color="tab:blue", alpha=0.8)  # one patch: fast for many bins
    if nominal is not None and math.isfinite(nominal):
        ax.axvline(nominal, color="black", ls="--", lw=1.2, label="nominal")
    for b in (lo, hi):
        if b is not None:
            ax.axvline(b, color="tab:red", lw=1.4, label="requirement")
    u = unit(title.split(".")[-1].split("[")[0])
    ax.set_title(title + (f" [{u}]" if u else "") + (f"\n{missing} runs without a value" if missing else ""),
                 fontsize=8)
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        uniq = dict(zip(labels, handles))
        ax.legend(uniq.values(), uniq.keys(), fontsize=7)


def _grid(n: int, cols: int) -> tuple[int, int]:
    k = min(cols, n)
    return (n + k - 1) // k, k


def _hist_figure(c: Campaign, name: str, title: str, panels: list[tuple[str, str, Optional[float],
                 Optional[float]]], plots_dir: Path, note: str) -> Plot:
    rows, cols = _grid(len(panels), HIST_COLS)
    fig, axes = new_figure(rows, cols, height_per_row=2.3, width=3.2 * cols, sharex=False)
    for ax, (column, label, lo, hi) in zip(axes, panels):
        x = c.num(column)
        missing = int((np.isnan(x) & c.ok).sum())
        _hist(ax, x[c.ok], label, c.nominal(column), lo, hi, missing)
    for ax in axes[len(panels):]:
        ax.set_visible(False)
    return finish(fig, title, plots_dir / f"{name}.png", note)


def _bounds_by_metric(reqs: list[Any]) -> dict[str, tuple[Optional[float], Optional[float]]]:
    """A requirement on a number of metrics.json: its bounds, marked on that metric's histogram."""
    from ..analysis.requirements import SERIES

    return {r.metric: (r.min, r.max) for r in reqs if r.metric not in SERIES}


def _scatter_sample(c: Campaign, fail: np.ndarray) -> tuple[np.ndarray, bool]:
    """The runs drawn (ran; every failing one first, then a fixed sample), and whether capped."""
    ran = np.flatnonzero(c.ok)
    if ran.size <= MAX_SCATTER_POINTS:
        return ran, False
    bad = np.flatnonzero(c.ok & fail)[:MAX_SCATTER_POINTS]
    good = np.flatnonzero(c.ok & ~fail)
    rng = np.random.default_rng(0)
    take = rng.choice(good, size=min(good.size, MAX_SCATTER_POINTS - bad.size), replace=False)
    return np.sort(np.concatenate([bad, take])), True


def _scatter_figure(c: Campaign, fig_: Figure, params: list[str], plots_dir: Path) -> Plot:
    from matplotlib.ticker import MaxNLocator

    req_passed = c.cols.get(f"requirements.{fig_.requirement}.passed")
    fail = (req_passed == 0.0) if req_passed is not None else np.zeros(c.n, bool)
    idx, capped = _scatter_sample(c, fail)
    y = c.num(fig_.column)
    rows, cols = _grid(len(params), SCATTER_COLS)
    fig, axes = new_figure(rows, cols, height_per_row=2.2, width=2.9 * cols, sharex=False)
    for ax, p in zip(axes, params):
        x = c.num(p)
        for mask, colour, label in ((~fail[idx], "tab:blue", "pass"), (fail[idx], "tab:red", "FAIL")):
            sel = idx[mask]
            if sel.size:
                ax.plot(x[sel], y[sel], ".", ms=3, color=colour, alpha=0.6, mew=0, label=label)
        for b in (fig_.lo, fig_.hi):
            if b is not None:
                ax.axhline(b, color="tab:red", lw=1.0, ls="--")
        nom = c.nominal(p)
        if nom is not None:
            ax.axvline(nom, color="black", lw=0.8, ls=":")
        ax.set_xlabel(p, fontsize=7)
        ax.xaxis.set_major_locator(MaxNLocator(4))
    short = fig_.column.removeprefix("requirements.")
    for ax in axes[::cols]:
        ax.set_ylabel(short, fontsize=7)
    axes[0].legend(fontsize=7, markerscale=2)
    for ax in axes[len(params):]:
        ax.set_visible(False)
    nfail = int((fail & c.ok).sum())
    missing = int((np.isnan(y) & c.ok).sum())
    note = (f"{fig_.label} (required {_bound_text(fig_)}) against each dispersed parameter: red, the "
            f"{nfail} runs that fail this requirement; dashed, the bound; dotted, the nominal value.")
    if missing:
        note += f" {missing} runs without a value (e.g. never settled) are not shown."
    if capped:
        note += (f" {idx.size} of {int(c.ok.sum())} runs shown (at most {MAX_SCATTER_POINTS}: every failing "
                 f"one, then a fixed random sample of the others).")
    return finish(fig, f"{short} against the dispersed parameters", plots_dir / f"scatter_{_safe(short)}.png", note)


def _sensitivity_figure(pairs: list[Pair], figs: list[str], params: list[str], plots_dir: Path) -> Optional[Plot]:
    if not pairs:
        return None
    m = np.full((len(figs), len(params)), math.nan)
    fi, pi = {f: i for i, f in enumerate(figs)}, {p: i for i, p in enumerate(params)}
    for q in pairs:
        m[fi[q.figure], pi[q.parameter]] = q.rho
    fig, axes = new_figure(1, 1, height_per_row=0.32 * len(figs) + 1.6, width=max(7.0, 0.55 * len(params) + 4.0))
    ax = axes[0]
    im = ax.imshow(m, cmap="RdBu_r", vmin=-1, vmax=1, aspect="auto")
    ax.set_xticks(range(len(params)), params, rotation=60, ha="right", fontsize=7)
    ax.set_yticks(range(len(figs)), [f.removeprefix("requirements.") for f in figs], fontsize=7)
    ax.grid(False)
    for (i, j), v in np.ndenumerate(m):
        if math.isfinite(v) and abs(v) >= 0.1:
            ax.text(j, i, f"{v:.2f}", ha="center", va="center", fontsize=6,
                    color="white" if abs(v) > 0.6 else "black")
    fig.colorbar(im, ax=ax, label="Spearman rho")
    return finish(fig, "Sensitivity: Spearman rank correlation", plots_dir / "sensitivity.png",
                  "Spearman's rho of each figure (rows) with each dispersed parameter (columns), over the runs "
                  "that ran; |rho| < 0.1 is not written.")


# ------------------------------------------------------------------------------------------- sections

def _bound_text(f: Figure) -> str:
    if f.lo is not None and f.hi is not None:
        return f"in [{f.lo:g}, {f.hi:g}]"
    if f.hi is not None:
        return f"<= {f.hi:g}"
    return f">= {f.lo:g}" if f.lo is not None else "-"


def _summary(c: Campaign) -> tuple[list[str], list[str]]:
    rec = c.rec
    lines = ["## Summary", ""]
    nok = int(c.ok.sum())
    planned = rec.get("runs")
    rows: list[tuple[str, Any]] = [
        ("runs finished", f"{c.n}" + (f" of {planned}" if isinstance(planned, int) else "")),
        ("ran", nok), ("failed to run", c.n - nok),
        ("seed", rec.get("seed")), ("transport", rec.get("transport")),
        ("simulated per run", f"{fmt(rec.get('duration_s'))} s"),
        ("dispersions", f"`{Path(str(rec.get('dispersions_file', '?'))).name}`, "
                        f"{len(rec.get('value_columns') or [])} dispersed values"),
        ("base configuration", f"`{Path(str(rec['base_config'])).name}`" if rec.get("base_config") else "the paper scenario"),
        ("flexarm", f"{rec.get('flexarm_version', '?')} ({str(rec.get('git_commit') or '?')[:12]})"),
    ]
    wall = c.cols.get("wall_s")
    workers = Counter(w for w in c.workers if w is not None)
    if wall is not None and np.isfinite(wall).any():
        w = wall[np.isfinite(wall)]
        rows.append(("run wall time", f"{fmt(float(w.sum()))} s in all (sum over runs); per run mean "
                                      f"{fmt(float(w.mean()))} s, median {fmt(float(np.median(w)))} s, "
                                      f"max {fmt(float(w.max()))} s"))
        if workers:
            rows.append(("elapsed, at least", f"{fmt(float(w.sum()) / len(workers))} s (the sum over "
                                              f"{len(workers)} workers)"))
    rows.append(("workers used", len(workers)))
    verdict = _verdict(c)
    rows += [("criterion", verdict[0]), ("verdict", verdict[1])]
    lines += table(["", ""], rows)
    if isinstance(planned, int) and c.n < planned:
        lines += ["", f"{planned - c.n} runs have not finished: `tools/flexarm campaign resume {c.directory}` "
                      "runs them."]
    out = [f"campaign {c.directory}: {c.n} runs finished, {nok} ran, {c.n - nok} failed to run; "
           f"verdict: {verdict[1]}"]
    if c.n > nok:
        reasons = Counter(s for s in c.status if s != "ok")
        lines += ["", "### Runs that failed to run", "", "By reason (each run's `status`):", ""]
        first: dict[str, list[int]] = {}
        for i, s in zip(c.index.tolist(), c.status):
            if s != "ok" and len(first.setdefault(s, [])) < 5:
                first[s].append(i)
        lines += table(["runs", "reason", "first runs", "rerun the first"],
                       [(k, s, ", ".join(map(str, first[s])), _rerun(c, first[s][0]))
                        for s, k in reasons.most_common()])
        out.append("failed to run: " + "; ".join(f"{k} x {s[:80]}" for s, k in reasons.most_common(3))
                   + (" ..." if len(reasons) > 3 else ""))
    if workers:
        lines += ["", "Runs per worker:", ""]
        top = workers.most_common(10)
        lines += table(["worker", "runs"], top)
        if len(workers) > 10:
            lines.append(f"({len(workers) - 10} more workers)")
    return lines, out


def _verdict(c: Campaign) -> tuple[str, str]:
    """The acceptance criterion and the verdict, as the campaign's own summary gives them
    (engine.outcome: the exit code of `campaign run` and `resume`)."""
    from .engine import outcome, read_spec

    spec, _ = read_spec(c.directory)
    _, said = outcome(c.directory, spec)
    crit = next((line.removeprefix("criterion: ") for line in said if line.startswith("criterion: ")),
                "none (`[campaign] pass_rate_min` not given)")
    return crit, said[-1].removeprefix("verdict: ")


def _rerun(c: Campaign, i: int) -> str:
    return f"`tools/flexarm campaign rerun {c.directory} {i} --out runs/rerun-{i}`"


def _logs(c: Campaign, i: int) -> str:
    d = f"runs/{i:06d}"
    return f"[{d}/]({d}/)" if (c.directory / d).is_dir() else "-"


def _pass_rates(c: Campaign, reqs: list[Any]) -> tuple[list[str], list[str]]:
    lines = ["", "## Pass rates", ""]
    if not reqs:
        return lines + ["The campaign has no `[requirements]`: no run passes or fails, no pass rate."], \
            ["requirements: none (no pass rate)"]
    passed = c.passed if c.passed is not None else np.full(c.n, math.nan)
    k = int((passed == 1.0).sum())
    p, wil, cnt = _rate_text(k, c.n)
    cp_lo, cp_hi = clopper_pearson(k, c.n)
    cp = f"{fmt(100 * cp_lo)} .. {fmt(100 * cp_hi)} %"
    nok = int(c.ok.sum())
    lines += [f"Overall: **{p}** of the runs pass every requirement ({cnt}; a run that failed to run counts as "
              f"not passed; {int((passed[c.ok] == 1.0).sum())} of the {nok} runs that ran pass).", "",
              "95 % confidence intervals of the overall pass rate:", ""]
    lines += table(["interval", "95 %"], [("Wilson score", wil), ("Clopper-Pearson (exact, conservative)", cp)])
    lines += ["", "Per requirement, over the runs that ran and where it applies (n/a: a figure the run does not "
                  "have), with the Wilson score interval:", ""]
    rows: list[tuple[Any, ...]] = []
    out = [f"pass rate {p} ({cnt}); 95 % Wilson {wil}, Clopper-Pearson {cp}"]
    for r in reqs:
        col = c.cols.get(f"requirements.{r.name}.passed")
        if col is None:
            rows.append((r.name, r.what(), r.bound_text(), "not in the table", "", "", ""))
            continue
        judged = c.ok & ~np.isnan(col)
        kr, nr = int((col[judged] == 1.0).sum()), int(judged.sum())
        pr, wr, cr = _rate_text(kr, nr)
        rows.append((r.name, r.what(), r.bound_text(), pr, wr, cr, int((c.ok & np.isnan(col)).sum())))
        out.append(f"  {r.name}: {pr} ({cr}), Wilson {wr}")
    lines += table(["requirement", "figure", "required", "pass rate", "95 % Wilson", "passed / judged", "n/a"], rows)
    return lines, out


def _by_scenario(c: Campaign, req_figs: list[Figure], key_figs: list[Figure]) -> tuple[list[str], list[str]]:
    """Each maneuver's runs apart (the scenario column: a choice among scenarios, or the one the
    campaign flew): how many, the pass rate with its Wilson interval, and each requirement's figure
    (else the key tracking figures) as median and worst."""
    names = sorted({s for s in c.scenario if s is not None})
    lines = ["", "## By scenario", ""]
    if not names:
        return lines + ["The table has no `scenario` column (a campaign of an earlier flexarm)."], []
    figs = req_figs or [f for f in key_figs if f.column in ("tracking.pos_rms_mm", "vibration.eta1_rms_mm")]
    passed = c.passed if c.passed is not None else np.full(c.n, math.nan)
    rows: list[tuple[Any, ...]] = []
    out: list[str] = []
    for name in names:
        mine = np.array([s == name for s in c.scenario])
        ran = mine & c.ok
        k, n = int((passed[mine] == 1.0).sum()), int(mine.sum())
        p, wil, cnt = _rate_text(k, n) if np.isfinite(passed[mine]).any() else ("-", "-", "no requirements")
        cells: list[Any] = [f"`{name}`", n, int(ran.sum()), p, wil]
        for f in figs:
            x = _ranked(f, c)[ran]
            finite = x[np.isfinite(x)]
            worst = (float(finite.min()) if f.worst == "low" else float(finite.max())) if finite.size else math.nan
            cells.append(f"{fmt(float(np.median(finite)))} / {fmt(worst)}" if finite.size else "-")
        rows.append(tuple(cells))
        out.append(f"scenario {name}: {n} runs, pass rate {p} ({cnt})")
    lines += [f"{len(names)} scenario(s). Each figure as median / worst over the runs of the scenario that ran.", ""]
    lines += table(["scenario", "runs", "ran", "pass rate", "95 % Wilson", *[f.label for f in figs]], rows)
    return lines, out


def _histograms(c: Campaign, reqs: list[Any], req_figs: list[Figure], plots_dir: Path) -> tuple[list[str], list[Plot]]:
    bounds = _bounds_by_metric(reqs)
    groups: dict[str, list[tuple[str, str, Optional[float], Optional[float]]]] = {}
    skipped: list[tuple[str, str]] = []
    for name in _metric_columns(c):
        why = _constant(c.num(name)[c.ok])
        if why is not None:
            skipped.append((name, why))
            continue
        g = name.split(".")[0] if "." in name.split("[")[0] else "run"
        lo, hi = bounds.get(name, (None, None))
        groups.setdefault(g, []).append((name, name, lo, hi))
    plots: list[Plot] = []
    for g, panels in groups.items():
        plots.append(_hist_figure(c, f"hist_{_safe(g)}", f"Metrics: {g}", panels, plots_dir,
                                  f"Over the {int(c.ok.sum())} runs that ran: " + ", ".join(f"`{p[0]}`" for p in panels)
                                  + ". Dashed black: the nominal run; red: a requirement's bound."))
    rpanels = []
    for f in req_figs:
        why = _constant(c.num(f.column)[c.ok])
        if why is not None:
            skipped.append((f.column, why))
            continue
        rpanels.append((f.column, f.column.removeprefix("requirements."), f.lo, f.hi))
    if rpanels:
        plots.append(_hist_figure(c, "hist_requirements", "Requirement figures", rpanels, plots_dir,
                                  "The figure each requirement judges, per run: " +
                                  ", ".join(f"`{p[0]}`" for p in rpanels) +
                                  ". Dashed black: the nominal run; red: the bound."))
    lines = ["", "## Distributions", ""]
    if skipped:
        lines += [f"Not plotted (the same in every run that ran, or never given): "
                  + ", ".join(f"`{n}` ({why})" for n, why in skipped) + ".", ""]
    return lines, plots


def _sensitivity_section(c: Campaign, figs: list[Figure], params: list[str], skipped_params: list[tuple[str, str]],
                         plots_dir: Path) -> tuple[list[str], list[Plot], list[str]]:
    pairs = _sensitivity(c, figs, params)
    lines = ["", "## Sensitivity", "",
             "Spearman's rank correlation rho of each requirement figure and key metric with each dispersed "
             "parameter, over the runs that ran (scipy.stats.spearmanr; a figure without a value, e.g. never "
             "settled, ranks as its worst end), sorted by |rho|. The p-value is that of no monotonic relation; "
             f"with {len(pairs)} pairs tested, p < {fmt(0.05 / max(len(pairs), 1))} (Bonferroni) is marked *.", ""]
    if skipped_params:
        lines += ["Parameters left out: " + ", ".join(f"`{n}` ({w})" for n, w in skipped_params) + ".", ""]
    if not pairs:
        return lines + ["No pair to rank (no varying parameter or figure)."], [], []
    cut = 0.05 / len(pairs)

    def row(q: Pair) -> tuple[Any, ...]:
        return (f"`{q.figure}`", f"`{q.parameter}`", f"{q.rho:+.3f}", _p(q.p) + (" *" if q.p < cut else ""), q.n)

    lines += [f"Strongest {min(TOP_PAIRS, len(pairs))} of {len(pairs)} pairs:", ""]
    lines += table(["figure", "parameter", "rho", "p", "runs"], [row(q) for q in pairs[:TOP_PAIRS]])
    lines += ["", "Per figure, every parameter by |rho|:", ""]
    for f in figs:
        mine = [q for q in pairs if q.figure == f.column]
        if mine:
            lines += [f"#### `{f.column}`", ""]
            lines += table(["parameter", "rho", "p", "runs"], [row(q)[1:] for q in mine]) + [""]
    order = [f.column for f in figs if any(q.figure == f.column for q in pairs)]
    plot = _sensitivity_figure(pairs, order, params, plots_dir)
    top = pairs[0]
    out = [f"most sensitive: {top.figure} ~ {top.parameter} (Spearman rho {top.rho:+.3f}, p {_p(top.p)})"]
    return lines, [plot] if plot else [], out


def _p(p: float) -> str:
    return "< 1e-300" if p == 0 else fmt(p)


def _worst_section(c: Campaign, figs: list[Figure]) -> list[str]:
    lines = ["", "## Worst runs", "",
             f"The {WORST} worst runs that ran by each requirement figure (beyond its bound is worse; no value, "
             "e.g. never settled, is the worst) and each key metric (the largest; grasp.fg_mean_N: the farthest "
             "from the nominal run). Each can be rerun bit for bit with its full logs; the logs of the failing "
             "runs and of the worst by each requirement are kept in `runs/`.", ""]
    for f in figs:
        x = c.num(f.column)
        s = _score(f, x, c.nominal(f.column))
        s = np.where(c.ok, s, math.nan)
        cand = np.flatnonzero(~np.isnan(s))
        if cand.size == 0:
            continue
        order = cand[np.lexsort((c.index[cand], -s[cand]))][:WORST]
        req_ok = c.cols.get(f"requirements.{f.requirement}.passed") if f.requirement else c.passed
        head = f"#### `{f.column}`" + (f" ({f.requirement}: required {_bound_text(f)})" if f.requirement else "")
        settle = _is_settle(f.column) or "t_settle" in f.label
        rows = []
        for j in order:
            i = int(c.index[j])
            v = x[j]
            val = fmt(float(v)) if not math.isnan(v) else "not settled" if settle else "no value"
            verdict = "n/a" if req_ok is None or math.isnan(req_ok[j]) else ("pass" if req_ok[j] == 1.0 else "FAIL")
            rows.append((i, val, verdict, _rerun(c, i), _logs(c, i)))
        lines += [head, ""] + table(["run", "value", "requirement" if f.requirement else "passed", "rerun", "logs"],
                                    rows) + [""]
    return lines


# ---------------------------------------------------------------------------------------------- entry

def write_report(directory: Path) -> Path:
    """DIR/report.md and DIR/plots/*.png from the campaign directory alone; prints a short summary."""
    c = _load(directory)
    reqs = _requirements(c.rec)
    req_figs, key_figs = _figures(c, reqs)
    plots_dir = make_dirs(directory)
    params: list[str] = []
    skipped_params: list[tuple[str, str]] = []
    for v in c.rec.get("value_columns") or []:
        if v not in c.cols:
            skipped_params.append((v, "not numeric" if v in c.types else "not in the table"))
            continue
        why = _constant(c.num(v)[c.ok])
        if why is not None:
            skipped_params.append((v, why))
        else:
            params.append(v)

    lines = [f"# Campaign report: {directory.name}", "",
             f"{c.n} runs of `{directory}` (campaign.json and results.parquet); regenerate with "
             f"`tools/flexarm campaign report {directory}`.", ""]
    summary, out = _summary(c)
    lines += summary
    rate_lines, rate_out = _pass_rates(c, reqs)
    lines += rate_lines
    out += rate_out
    scenario_lines, scenario_out = _by_scenario(c, req_figs, key_figs)
    lines += scenario_lines
    out += scenario_out
    written: list[Plot] = []
    with style():
        hist_lines, hist_plots = _histograms(c, reqs, req_figs, plots_dir)
        written += hist_plots
        lines += hist_lines
        embed(lines, hist_plots)
        scatter: list[Plot] = []
        if req_figs and params:
            lines += ["", "## Requirement figures against the dispersed parameters", ""]
            for f in req_figs:
                if _constant(c.num(f.column)[c.ok]) is None:
                    scatter.append(_scatter_figure(c, f, params, plots_dir))
            embed(lines, scatter)
            written += scatter
        sens_figs = req_figs + [f for f in key_figs if _constant(_ranked(f, c)[c.ok]) is None]
        sens_lines, sens_plots, sens_out = _sensitivity_section(c, sens_figs, params, skipped_params, plots_dir)
        lines += sens_lines
        embed(lines, sens_plots)
        written += sens_plots
        out += sens_out
    lines += _worst_section(c, sens_figs)
    keep = {p.name for p in written}
    for stale in plots_dir.glob("*.png"):
        if stale.stem not in keep and re.match(r"^(hist_|scatter_|sensitivity$)", stale.stem):
            stale.unlink()
    path = write_md(directory / REPORT, lines)
    for line in out:
        print(line)
    return path
