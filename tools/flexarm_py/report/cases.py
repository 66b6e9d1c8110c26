"""The runs of a comparison: each case's series, metrics and what it is (tracking law,
switching, AVSC, regularized NTSMC or as written), from its metrics' configuration or, for
metrics without one, from its label; plus the colour and line style it is drawn with.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

from ..errors import FlexarmError
from ..logs.lcmlog import RunLog
from .series import Run, extract


@dataclass
class Kind:
    """What a case runs."""
    controller: str    # "ntsmc" / "smc" / ""
    switching: str
    avsc: str          # "on" / "off" / ""
    regularized: bool  # False only for an NTSMC as written

    @property
    def family(self) -> tuple[str, str, bool]:
        """The tracking law whatever the AVSC setting."""
        return self.controller, self.switching, self.regularized

    @property
    def family_name(self) -> str:
        s = f"{self.controller.upper() or '?'} {self.switching}".strip()
        return s if self.regularized else s + " (unregularized)"


@dataclass
class Case(Kind):
    """One run of a comparison, drawn in its own colour."""
    label: str
    run: Run
    metrics: dict[str, Any]
    color: str
    style: str


def kind_of(label: str, metrics: dict[str, Any]) -> Kind:
    """The case's kind from metrics["configuration"], else guessed from its label."""
    if not isinstance(metrics, dict):
        raise FlexarmError(f"case {label!r}: metrics is not a dict")
    cfg = metrics.get("configuration") if isinstance(metrics.get("configuration"), dict) else {}
    assert isinstance(cfg, dict)
    low = label.lower()
    ctrl = str(cfg.get("controller") or ("ntsmc" if "ntsmc" in low else "smc" if "smc" in low else ""))
    sw = str(cfg.get("switching") or next((s for s in ("fuzzy", "sat", "sgn") if s in low), ""))
    avsc = str(cfg.get("avsc") or ("off" if re.search(r"avsc\W*off", low) else "on" if "avsc" in low else ""))
    reg = cfg.get("ntsmc_regularized")
    regularized = bool(reg) if isinstance(reg, bool) else "unregularized" not in low
    return Kind(ctrl, sw, avsc, regularized or ctrl != "ntsmc")


def make_case(i: int, label: str, log: RunLog, metrics: dict[str, Any]) -> Case:
    """The i-th case of a comparison (its colour is C<i>, dashed when AVSC is off)."""
    k = kind_of(label, metrics)
    return Case(k.controller, k.switching, k.avsc, k.regularized, label=label, run=extract(log, f"case {label!r}"),
                metrics=metrics, color=f"C{i % 10}", style="--" if k.avsc == "off" else "-")
