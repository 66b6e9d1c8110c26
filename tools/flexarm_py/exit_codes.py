"""The exit codes of the flexarm processes and of `tools/flexarm run`, one meaning each.

The C++ twin is firmware/platform/exit_codes.hpp; tests/py/test_exit_codes.py holds the two
equal and checks that docs/sil.md lists each. `tools/flexarm run` exits with the code of the
process that ended the run (the plant's or the firmware's), so a script can tell a lost peer
from a diverged plant from an interrupted run. Standard library only.
"""

from __future__ import annotations

OK = 0                  # the run completed
TOOL_ERROR = 1          # the front door (tools/flexarm) failed: its message says why
BAD_CONFIGURATION = 2   # bad configuration, arguments or usage: nothing ran
PEER_LOST = 3           # the peer process went silent for the peer timeout
TRANSPORT = 4           # the LCM or CAN transport failed
PLANT_DIVERGED = 5      # the plant state became non-finite
INTERRUPTED = 6         # SIGINT or SIGTERM: stopped at a tick boundary, files written
IO = 7                  # a file (log, stats, metrics, report) could not be written completely
REQUIREMENTS_FAIL = 8   # the run completed but failed its requirements (a campaign: its pass-rate criterion)
CRASHED = 9             # a process died of a signal nobody injected (a crash, an outside SIGKILL)
RUNS_LOST = 10          # a campaign: runs failed to run (rows with their reason), the summary says how many

# name -> code, in the order of the table in docs/sil.md.
CODES: dict[str, int] = {
    "OK": OK, "TOOL_ERROR": TOOL_ERROR, "BAD_CONFIGURATION": BAD_CONFIGURATION, "PEER_LOST": PEER_LOST,
    "TRANSPORT": TRANSPORT, "PLANT_DIVERGED": PLANT_DIVERGED, "INTERRUPTED": INTERRUPTED, "IO": IO,
    "REQUIREMENTS_FAIL": REQUIREMENTS_FAIL, "CRASHED": CRASHED, "RUNS_LOST": RUNS_LOST,
}


def meaning(code: int) -> str:
    """A few words for a process's exit code (for messages and status.json)."""
    return {
        OK: "completed", TOOL_ERROR: "tool error", BAD_CONFIGURATION: "bad configuration or arguments",
        PEER_LOST: "peer lost", TRANSPORT: "transport error", PLANT_DIVERGED: "plant diverged",
        INTERRUPTED: "interrupted", IO: "file write error", REQUIREMENTS_FAIL: "requirements failed",
        CRASHED: "crashed or killed by a signal", RUNS_LOST: "runs failed to run",
    }.get(code, signal_text(-code) if code < 0 else f"unexpected exit code {code}")


def signal_text(signum: int) -> str:
    """"killed by signal 9 (SIGKILL)": a child's negative return code, in words."""
    import signal
    try:
        return f"killed by signal {signum} ({signal.Signals(signum).name})"
    except ValueError:
        return f"killed by signal {signum}"
