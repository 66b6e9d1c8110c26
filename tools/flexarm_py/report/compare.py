"""The comparison report: out_dir/report.md with one metrics row and one configuration row per
case, the conclusions computed from the metrics (conclusions.py), the paper's claims with
their verdicts (claims.py) and the overlay figures (compare_plots.py) under out_dir/plots/.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..errors import FlexarmError
from ..logs.lcmlog import RunLog
from ..analysis.metrics import window_label
from . import compare_plots as cp
from .cases import make_case
from .claims import claims_markdown
from .conclusions import conclusions
from .markdown import clear_stale, embed, fmt, fmt_metric, get, make_dirs, table, write_md
from .plotting import style
from .series import TRACK_BOUND_MM

COMPARE_PLOTS = ("compare_error_norm", "compare_eta1", "compare_tau2_zoom", "compare_tau_tv",
                 "compare_eta1_envelope")
_CMP_COLUMNS: tuple[tuple[str, str], ...] = (
    ("t_settle [s]", "tracking.t_settle_1mm_s"),
    ("pos_rms [mm]", "tracking.pos_rms_mm"),
    ("pos_max [mm]", "tracking.pos_max_mm"),
    ("att_rms [mrad]", "tracking.att_rms_mrad"),
    ("eta1_rms [mm]", "vibration.eta1_rms_mm"),
    ("eta1_max [mm]", "vibration.eta1_max_mm"),
    ("fg_mean [N]", "grasp.fg_mean_N"),
    ("fg_std [N]", "grasp.fg_std_N"),
    ("tau_TV [N m/s]", "effort.tau_tv_Nm_per_s"),
    ("RTF", "realtime_factor"),
)
_CFG_KEYS = ("controller", "switching", "avsc", "ntsmc_regularized", "duration_s", "config", "gain_hash")


def write_compare_report(out_dir: Path, cases: list[tuple[str, RunLog, dict[str, Any]]], title: str) -> Path:
    """out_dir/report.md + out_dir/plots/*.png comparing runs (label, log, metrics); returns the path."""
    if not cases:
        raise FlexarmError("compare report: no cases")
    cs = [make_case(i, label, log, m) for i, (label, log, m) in enumerate(cases)]
    plots_dir = make_dirs(out_dir)
    with style():
        plots = [cp.fig_cmp_error(cs, plots_dir / "compare_error_norm.png"),
                 cp.fig_cmp_eta1(cs, plots_dir / "compare_eta1.png"),
                 cp.fig_cmp_tau2(cs, plots_dir / "compare_tau2_zoom.png"),
                 cp.fig_cmp_tv(cs, plots_dir / "compare_tau_tv.png"),
                 cp.fig_cmp_envelope(cs, plots_dir / "compare_eta1_envelope.png")]
    clear_stale(plots_dir, COMPARE_PLOTS, (p.name for p in plots))

    lines = [f"# {title}", "",
             f"{len(cs)} runs. Windowed figures are over {window_label(cs[0].metrics)}; t_settle is the time "
             f"after which the payload x-y error stays below {fmt(TRACK_BOUND_MM)} mm.", "",
             "## Metrics", ""]
    lines += table(["case"] + [h for h, _ in _CMP_COLUMNS],
                   [[c.label] + [fmt_metric(p, get(c.metrics, p)) for _, p in _CMP_COLUMNS] for c in cs])
    lines += ["", "## Configurations", ""]
    lines += table(["case"] + list(_CFG_KEYS),
                   [[c.label] + [(c.metrics.get("configuration") or {}).get(k) for k in _CFG_KEYS] for c in cs])
    lines += ["", "## Conclusions (computed from the metrics above)", ""]
    concl = conclusions(cs)
    lines += [f"- {s}" for s in concl] if concl else ["- (no comparable pairs of cases)"]
    lines += ["", "## The paper's claims (verdicts computed from the metrics above)", ""]
    lines += claims_markdown([(c.label, c.metrics) for c in cs])
    lines += ["", "## Plots", ""]
    embed(lines, plots)
    return write_md(out_dir / "report.md", lines)
