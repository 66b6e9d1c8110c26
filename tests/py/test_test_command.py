"""`tools/flexarm test` says what pytest skipped and why (ctest shows pytest's output only on
failure): the skip reasons of real-time tests the machine could not judge reach the CI log."""

from __future__ import annotations

from flexarm_py.commands.test import pytest_outcome

LOG = """1/1 Testing: pytest
........s...
SKIPPED [1] ../../tests/py/support/realtime.py:80: real time not judged, the machine cannot hold 1 kHz now: ...
SKIPPED [2] ../../tests/py/test_export.py:162: a CAN run's channels
============================= slowest 25 durations =============================
61.20s call     ../../tests/py/test_campaign.py::test_a_campaign
870 passed, 4 skipped in 1473.82s (0:24:33)
<end of output>
"""


def test_the_summary_and_every_skip_reason_are_told() -> None:
    assert pytest_outcome(LOG) == [
        "pytest: 870 passed, 4 skipped in 1473.82s",
        "pytest skipped: ../../tests/py/support/realtime.py:80: real time not judged, the machine cannot hold 1 kHz "
        "now: ...",
        "pytest skipped: ../../tests/py/test_export.py:162: a CAN run's channels"]


def test_a_failed_run_is_told_as_failed() -> None:
    assert pytest_outcome("==== 2 failed, 868 passed, 4 skipped in 1500.10s ====\n") == [
        "pytest: 2 failed, 868 passed, 4 skipped in 1500.10s"]


def test_a_log_without_pytest_tells_nothing() -> None:
    assert pytest_outcome("100% tests passed, 0 tests failed out of 229\n") == []
