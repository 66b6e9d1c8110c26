"""Tests of the paper's claims and their verdicts (tools/flexarm_py/report/claims.py) and of
the README section `tools/flexarm compare --readme` writes, on synthetic metrics: the five
cases of `tools/flexarm compare` with today's figures give the expected verdicts, and each
claim's verdict flips when the numbers it is decided by flip. No build is needed.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import pytest


from flexarm_py.commands.compare import README_BEGIN, README_END, update_readme  # noqa: E402
from flexarm_py.errors import FlexarmError  # noqa: E402
from flexarm_py.report.claims import (CORRECTED, NOT_TESTABLE, REFUTED, REPRODUCED,  # noqa: E402
                                      evaluate)

Metrics = dict[str, Any]

# Claim -> its index in claims.CLAIMS.
CONVERGENCE, ACCURACY, CHATTER, CHATTER_VS_SMC, FUZZY_VS_SGN, SINGULAR, VIBRATION, GRASP = range(8)


def case(controller: str, switching: str, avsc: str, regularized: bool = True, *, settle: float,
         pos_max: float, tv: float, eta1: float, tau_max: float = 40.0) -> Metrics:
    return {
        "tracking": {"t_settle_1mm_s": settle, "pos_rms_mm": pos_max / 2, "pos_max_mm": pos_max},
        "vibration": {"eta1_rms_mm": eta1},
        "grasp": {"fg_min_after_1s_N": 9.958, "fg_max_after_1s_N": 10.05},
        "effort": {"tau_tv_Nm_per_s": tv, "tau_max_Nm": [tau_max, tau_max / 2, tau_max / 4]},
        "configuration": {"controller": controller, "switching": switching, "avsc": avsc,
                          "ntsmc_regularized": regularized},
    }


def compare_cases() -> list[tuple[str, Metrics]]:
    """The cases of `tools/flexarm compare` with the figures of a 10 s comparison."""
    return [
        ("NTSMC fuzzy + AVSC (paper)", case("ntsmc", "fuzzy", "on", settle=0.449, pos_max=0.458, tv=78.5, eta1=0.0179)),
        ("NTSMC fuzzy, AVSC off", case("ntsmc", "fuzzy", "off", settle=0.448, pos_max=0.402, tv=107.8, eta1=0.817)),
        ("SMC sat + AVSC", case("smc", "sat", "on", settle=0.879, pos_max=0.168, tv=78.4, eta1=0.0179)),
        ("SMC sat, AVSC off", case("smc", "sat", "off", settle=0.882, pos_max=0.141, tv=131.1, eta1=1.076)),
        ("NTSMC as written (unregularized)",
         case("ntsmc", "fuzzy", "on", False, settle=0.452, pos_max=0.580, tv=6855.0, eta1=0.0179)),
    ]


def verdicts(cases: list[tuple[str, Metrics]]) -> list[str]:
    return [f.verdict for _, f in evaluate(cases)]


def metrics_of(cases: list[tuple[str, Metrics]], label: str) -> Metrics:
    return next(m for lbl, m in cases if lbl == label)


def test_todays_figures_give_the_expected_verdicts() -> None:
    assert verdicts(compare_cases()) == [REPRODUCED, REPRODUCED, CORRECTED, REFUTED, NOT_TESTABLE, REPRODUCED,
                                         CORRECTED, CORRECTED]


def test_convergence_flips_with_the_settle_times() -> None:
    cases = compare_cases()
    metrics_of(cases, "NTSMC as written (unregularized)")["tracking"]["t_settle_1mm_s"] = 1.2
    assert verdicts(cases)[CONVERGENCE] == CORRECTED   # only the regularized law is faster
    metrics_of(cases, "NTSMC fuzzy + AVSC (paper)")["tracking"]["t_settle_1mm_s"] = 1.0
    assert verdicts(cases)[CONVERGENCE] == REFUTED
    metrics_of(cases, "NTSMC fuzzy + AVSC (paper)")["tracking"]["t_settle_1mm_s"] = float("nan")  # never settles
    assert verdicts(cases)[CONVERGENCE] == REFUTED


def test_accuracy_flips_with_the_error_bound() -> None:
    cases = compare_cases()
    metrics_of(cases, "NTSMC as written (unregularized)")["tracking"]["pos_max_mm"] = 1.5
    assert verdicts(cases)[ACCURACY] == CORRECTED
    metrics_of(cases, "NTSMC fuzzy + AVSC (paper)")["tracking"]["pos_max_mm"] = 1.5
    assert verdicts(cases)[ACCURACY] == REFUTED


def test_chattering_verdicts_follow_the_torque_variation() -> None:
    cases = compare_cases()
    metrics_of(cases, "NTSMC as written (unregularized)")["effort"]["tau_tv_Nm_per_s"] = 80.0
    assert verdicts(cases)[CHATTER] == REPRODUCED       # the law as written does not chatter
    metrics_of(cases, "NTSMC as written (unregularized)")["effort"]["tau_tv_Nm_per_s"] = 6855.0
    metrics_of(cases, "NTSMC fuzzy + AVSC (paper)")["effort"]["tau_tv_Nm_per_s"] = 400.0
    assert verdicts(cases)[CHATTER] == REFUTED           # neither form stays within 3x the SMC's
    # Reduction against the SMC: needs less variation in both AVSC settings.
    cases = compare_cases()
    metrics_of(cases, "NTSMC fuzzy + AVSC (paper)")["effort"]["tau_tv_Nm_per_s"] = 60.0
    assert verdicts(cases)[CHATTER_VS_SMC] == CORRECTED
    metrics_of(cases, "NTSMC as written (unregularized)")["effort"]["tau_tv_Nm_per_s"] = 60.0
    assert verdicts(cases)[CHATTER_VS_SMC] == CORRECTED  # AVSC off was run with the regularized law only
    metrics_of(cases, "NTSMC fuzzy, AVSC off")["effort"]["tau_tv_Nm_per_s"] = 140.0
    assert verdicts(cases)[CHATTER_VS_SMC] == REFUTED


def test_fuzzy_vs_sgn_is_testable_only_with_a_sgn_case() -> None:
    cases = compare_cases()
    sgn = case("ntsmc", "sgn", "on", settle=0.45, pos_max=0.5, tv=300.0, eta1=0.0179)
    assert verdicts(cases + [("NTSMC sgn + AVSC", sgn)])[FUZZY_VS_SGN] == REPRODUCED
    sgn["effort"]["tau_tv_Nm_per_s"] = 70.0
    assert verdicts(cases + [("NTSMC sgn + AVSC", sgn)])[FUZZY_VS_SGN] == REFUTED


def test_singularity_flips_with_the_peak_torque() -> None:
    cases = compare_cases()
    metrics_of(cases, "NTSMC as written (unregularized)")["effort"]["tau_max_Nm"] = [float("inf"), 1.0, 1.0]
    assert verdicts(cases)[SINGULAR] == CORRECTED
    metrics_of(cases, "NTSMC fuzzy + AVSC (paper)")["effort"]["tau_max_Nm"] = [4000.0, 1.0, 1.0]
    assert verdicts(cases)[SINGULAR] == REFUTED


def test_vibration_and_grasp_flip_with_their_figures() -> None:
    cases = compare_cases()
    metrics_of(cases, "SMC sat, AVSC off")["vibration"]["eta1_rms_mm"] = 0.1   # 5.6x: not an order of magnitude
    assert verdicts(cases)[VIBRATION] == REFUTED
    cases = compare_cases()
    metrics_of(cases, "SMC sat + AVSC")["grasp"]["fg_max_after_1s_N"] = 10.5
    assert verdicts(cases)[GRASP] == REFUTED


def test_missing_cases_are_not_testable() -> None:
    only_paper = compare_cases()[:1]
    v = verdicts(only_paper)
    for claim in (CONVERGENCE, CHATTER, CHATTER_VS_SMC, FUZZY_VS_SGN, SINGULAR, VIBRATION):
        assert v[claim] == NOT_TESTABLE, (claim, v)
    assert v[ACCURACY] == CORRECTED and v[GRASP] == CORRECTED


README = """# project

## What the paper scenario gives (10 s)

table

### Over the arm's CAN bus

more

## Performance

bench
"""


def test_readme_section_is_created_then_rewritten(tmp_path: Path) -> None:
    readme = tmp_path / "README.md"
    readme.write_text(README)
    update_readme(compare_cases(), "inproc", 10.0, readme)
    text = readme.read_text()
    assert text.count(README_BEGIN) == 1 and text.count(README_END) == 1
    # After the whole "What the paper scenario gives" section (its subsections included).
    assert text.index("more") < text.index("## The paper's claims, measured") < text.index(README_BEGIN)
    assert text.index(README_END) < text.index("## Performance")
    assert "| refuted |" in text and "`tools/flexarm compare --transport inproc --duration 10 --out runs/claims`" in text
    # Rewritten in place from other numbers: the verdict changes, nothing else moves.
    cases = compare_cases()
    metrics_of(cases, "NTSMC fuzzy + AVSC (paper)")["tracking"]["t_settle_1mm_s"] = 1.0
    metrics_of(cases, "NTSMC as written (unregularized)")["tracking"]["t_settle_1mm_s"] = 1.0
    before = copy.copy(text)
    update_readme(cases, "inproc", 10.0, readme)
    after = readme.read_text()
    assert after.count(README_BEGIN) == 1 and after.split(README_BEGIN)[0] == before.split(README_BEGIN)[0]
    assert after.split(README_END)[1] == before.split(README_END)[1]
    assert after != before


def test_readme_without_markers_or_section_is_an_error(tmp_path: Path) -> None:
    readme = tmp_path / "README.md"
    readme.write_text("# project\n\n## Performance\n")
    with pytest.raises(FlexarmError, match="What the paper scenario gives"):
        update_readme(compare_cases(), "inproc", 10.0, readme)
