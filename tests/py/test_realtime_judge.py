"""The judge of the real-time tests (tests/py/support/realtime.py): a failure is skipped only
when a clean run measured right after shows the machine cannot hold real time, a failure on a
machine that holds it is retried once and then fails, and a pass is a pass."""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Optional

import pytest

from support import realtime


def machine(busy: list[Optional[str]]) -> tuple[Callable[[Path, str], Optional[str]], list[str]]:
    """A stand-in for the clean-run measurement that answers `busy` in turn, and counts."""
    calls: list[str] = []

    def measure(out: Path, transport: str) -> Optional[str]:
        calls.append(transport)
        return busy[len(calls) - 1]
    return measure, calls


def checks(results: list[bool]) -> tuple[Callable[[Path], int], Callable[[int], None], list[Path]]:
    made: list[Path] = []

    def make(out: Path) -> int:
        made.append(out)
        return len(made) - 1

    def check(i: int) -> None:
        assert results[i], f"run {i} failed"
    return make, check, made


def test_a_pass_measures_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    measure, calls = machine([])
    monkeypatch.setattr(realtime, "machine_cannot_hold_real_time", measure)
    make, check, made = checks([True])
    assert realtime.judged(check, make, tmp_path, "lcm") == 0
    assert calls == [] and len(made) == 1


def test_a_failure_on_a_busy_machine_is_skipped_with_its_reason(tmp_path: Path,
                                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    measure, calls = machine(["a clean run slipped 900 of 2000"])
    monkeypatch.setattr(realtime, "machine_cannot_hold_real_time", measure)
    make, check, _ = checks([False])
    with pytest.raises(pytest.skip.Exception, match="slipped 900 of 2000.*run 0 failed"):
        realtime.judged(check, make, tmp_path, "can")
    assert calls == ["can"]


def test_a_failure_on_a_machine_that_holds_is_retried_once_then_fails(tmp_path: Path,
                                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    measure, calls = machine([None, None])
    monkeypatch.setattr(realtime, "machine_cannot_hold_real_time", measure)
    make, check, made = checks([False, False])
    with pytest.raises(AssertionError, match="twice(.|\n)*run 0 failed(.|\n)*run 1 failed"):
        realtime.judged(check, make, tmp_path, "lcm")
    assert len(made) == 2 and len(calls) == 2


def test_a_burst_of_load_is_retried_and_the_second_run_counts(tmp_path: Path,
                                                              monkeypatch: pytest.MonkeyPatch) -> None:
    measure, _ = machine([None])
    monkeypatch.setattr(realtime, "machine_cannot_hold_real_time", measure)
    make, check, made = checks([False, True])
    assert realtime.judged(check, make, tmp_path, "lcm") == 1 and len(made) == 2


def test_a_run_given_first_is_checked_before_any_new_one(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    measure, _ = machine([None])
    monkeypatch.setattr(realtime, "machine_cannot_hold_real_time", measure)
    make, check, made = checks([True, True])
    assert realtime.judged(check, make, tmp_path, "lcm", first=0) == 0 and made == []


def test_a_clean_run_measures_the_machine(tmp_path: Path) -> None:
    """The real measurement: a clean real-time run whose figures are named when they are over."""
    from support.sil import NETNS_PROBLEM
    if NETNS_PROBLEM is not None:
        pytest.skip(f"no private network namespace here: {NETNS_PROBLEM}")
    got = realtime.machine_cannot_hold_real_time(tmp_path / "clean", "lcm")
    assert (tmp_path / "clean" / "metrics.json").is_file()
    assert got is None or "clean real-time lcm run" in got, got


def test_an_invariant_that_fails_is_never_skipped(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    measure, calls = machine(["a clean run slipped 900 of 2000"])
    monkeypatch.setattr(realtime, "machine_cannot_hold_real_time", measure)
    make, check, _ = checks([False])

    def invariant(i: int) -> None:
        assert False, "syncs + skipped != steps"
    with pytest.raises(AssertionError, match="syncs"):
        realtime.judged(check, make, tmp_path, "can", always=invariant)
    assert calls == []
