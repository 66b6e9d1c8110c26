"""The sensor- and message-fault runs of test_faults.py as other tests read them too: a run's
metrics and its mode events (FLEXARM_MODE, in log order), and the [safety] counts of
config/paper.toml."""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from support.paths import LCM_PY

HOLD, RECOVER, FREEZE = 10, 10, 50  # [safety] of config/paper.toml


@dataclass
class Run:
    dir: Path
    metrics: dict[str, Any]
    events: list[dict[str, int]]  # FLEXARM_MODE, in log order

    def firmware_events(self) -> list[dict[str, int]]:
        return [e for e in self.events if e["source"] == 0]


def mode_events(log: Path) -> list[dict[str, int]]:
    sys.path.insert(0, str(LCM_PY))
    import lcm
    from flexarm import mode_event_t
    out = []
    ev_log = lcm.EventLog(str(log), "r")
    for ev in ev_log:
        if ev.channel == "FLEXARM_MODE":
            m = mode_event_t.decode(ev.data)
            out.append({k: int(getattr(m, k)) for k in ("tick", "source", "from_mode", "to_mode", "cause",
                                                         "plausibility", "channel")})
    ev_log.close()
    return out
MODE = {"normal": 0, "hold": 1, "safe": 2, "recovering": 3}
