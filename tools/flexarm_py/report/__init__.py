"""Markdown + PNG reports of closed-loop runs (the paper's figures 5-13) and of comparisons.

`write_run_report` (run.py) reproduces, for one run, the paper's section-5 figures for that
run's controller (figs. 5-7 for SMC, 8-10 for NTSMC, 11-13 for both) plus joint torques, the
payload's x-y path and, for a SIL run whose log holds FLEXARM_TIMING, a timing panel (over CAN also
the bus load); a maneuver's run adds its per-segment table (maneuver.py) and segment marks. Every
run report starts with the arm at key moments (animation.py: plots/filmstrip.png, and arm.gif
beside report.md); `write_animation` draws those two alone (`sim`, a campaign's `rerun`).
`write_compare_report` (compare.py) overlays a set of runs (SMC / NTSMC x AVSC on / off, ...)
and states the conclusions measured from their metrics. Both take a decoded log
(lcmlog.RunLog) and its metrics dict (analysis/metrics.py, plus `configuration` and
`realtime_factor` from the commands). A missing channel or field raises FlexarmError.

Library package with third-party imports (numpy, matplotlib through its Agg canvas, no
pyplot); import it only inside a subcommand's run(). Figures of merit are analysis/metrics.py's (one
implementation per metric); this package only draws and words them.
"""

from .compare import write_compare_report
from .run import write_animation, write_run_report

__all__ = ["write_animation", "write_compare_report", "write_run_report"]
