"""`flexarm test`: bootstrap, build the release and ASan trees, run ctest in both; then the
clang tree of the fuzz harnesses (build/fuzz, a bounded run of each), or say loudly that it
is skipped when clang / libFuzzer is missing."""

from __future__ import annotations

import argparse
import hashlib
import re
import subprocess
import tempfile
import time
from pathlib import Path
from dataclasses import dataclass
from typing import Optional

from ..dev.build import ensure_built, fuzz_unavailable
from ..errors import FlexarmError
from ..paths import build_dir
from ..proc import log, run_tee, set_verbose

# Trees in test order, with extra ctest arguments. Tests labelled no_asan (malloc
# counting, Python tests that drive the release binaries) are skipped under ASan.
_TREES: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("release", ()),
    ("asan", ("-LE", "no_asan")),
)
# The clang tree: only the fuzz harnesses, each fuzzed for a bounded time (tests/fuzz).
_FUZZ_TREE: tuple[str, tuple[str, ...]] = ("fuzz", ())
# Backstop against a hung test (e.g. an LCM self-test blocking): a test's own TIMEOUT
# property takes precedence.
_DEFAULT_TEST_TIMEOUT_S = 600

_CTEST_SUMMARY = re.compile(r"(\d+)% tests passed, (\d+) tests? failed out of (\d+)")
_PYTEST_SUMMARY = re.compile(r"^=*\s*(\d+ (?:passed|failed)[^\n]*? in [\d.]+s)", re.MULTILINE)
_PYTEST_SKIP = re.compile(r"^SKIPPED \[\d+\] (.*)$", re.MULTILINE)


@dataclass
class Result:
    tree: str
    passed: int
    failed: int
    ok: bool
    note: str = ""
    skipped: bool = False


def register(subparsers: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    p = subparsers.add_parser(
        "test", help="bootstrap, build build/release and build/asan, run ctest in both",
        description="Install missing Debian packages (root) or say which, create/update "
        ".venv from requirements.txt, configure and build build/release (Release) and "
        "build/asan (RelWithDebInfo + ASan/UBSan) with Ninja, then run ctest in both "
        "(tests labelled no_asan are skipped in build/asan), then build/fuzz with clang "
        "(the libFuzzer harnesses of tests/fuzz, each fuzzed for a bounded time; SKIPPED, "
        "and said so, where clang or libFuzzer is missing). Idempotent; a re-run with "
        "nothing changed only re-runs the tests.")
    p.add_argument("--release-only", action="store_true",
                   help="build and test build/release only (no asan, no fuzz tree)")
    p.add_argument("-R", dest="regex", metavar="REGEX",
                   help="run only tests matching REGEX (forwarded to ctest -R)")
    p.set_defaults(func=run, needs_venv=False)


def _ctest(tree: str, extra: tuple[str, ...], regex: Optional[str]) -> Result:
    cmd = ["ctest", "--output-on-failure", "-j2", "--timeout", str(_DEFAULT_TEST_TIMEOUT_S),
           *extra]
    if regex is not None:
        cmd += ["-R", regex]
    # The release and fuzz trees always have tests; an empty selection there means something broke.
    # The ASan tree may legitimately select none (e.g. with -R matching only no_asan tests).
    cmd += ["--no-tests=error" if tree in ("release", "fuzz") and regex is None else "--no-tests=ignore"]
    start = time.monotonic()
    rc, out = run_tee(cmd, cwd=build_dir(tree))
    seconds = time.monotonic() - start
    log(f"build/{tree}: ctest exit {rc} after {seconds:.1f} s")
    summaries = list(_CTEST_SUMMARY.finditer(out))
    if not summaries:
        return Result(tree, 0, 0, rc == 0, note="no tests selected" if rc == 0
                      else f"ctest exit {rc}")
    failed, total = int(summaries[-1].group(2)), int(summaries[-1].group(3))
    return Result(tree, total - failed, failed, rc == 0)


def pytest_outcome(ctest_log: str) -> list[str]:
    """pytest's summary and every skip's reason, from a ctest log that ran it (LastTest.log;
    ctest shows pytest's output only on failure): a real-time test the machine could not judge
    is a skip, and the CI log says so."""
    summary = _PYTEST_SUMMARY.findall(ctest_log)
    if not summary:
        return []
    skips = _PYTEST_SKIP.findall(ctest_log)
    return [f"pytest: {summary[-1]}"] + [f"pytest skipped: {reason}" for reason in skips]


def _cross_build_determinism() -> Result:
    """The in-process harness of the Release and the sanitizer build write byte-identical
    logs: floating-point contraction and fast-math are off, no -march (docs/model.md)."""
    digests: dict[str, str] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for tree, _ in _TREES:
            out = Path(tmp) / tree
            out.mkdir()
            sim = build_dir(tree) / "plant_sil" / "flexarm_sim"
            r = subprocess.run([str(sim), "--out", str(out), "--duration", "3", "--quiet", "--git-commit", "x",
                                "--tool-versions", "x"], capture_output=True, text=True)
            if r.returncode != 0:
                return Result("determinism", 0, 1, False, note=f"{tree} sim failed: {r.stderr.strip()[-500:]}")
            digests[tree] = hashlib.sha256((out / "sim.lcmlog").read_bytes()).hexdigest()
    same = len(set(digests.values())) == 1
    log("release and asan in-process logs " + ("identical" if same else "DIFFER") + ": " +
        ", ".join(f"{t} {d[:16]}" for t, d in digests.items()))
    return Result("determinism", 1 if same else 0, 0 if same else 1, same)


def _fuzz_tree(regex: Optional[str]) -> Result:
    """Build and test build/fuzz, or a skipped result that says why (never a silent pass)."""
    name, extra = _FUZZ_TREE
    why = fuzz_unavailable()
    if why is not None:
        log(f"build/{name}: SKIPPED, the fuzz harnesses were not run: {why}")
        return Result(name, 0, 0, True, note=f"SKIPPED: {why}", skipped=True)
    try:
        ensure_built(name)
    except FlexarmError as e:
        raise FlexarmError(str(e), e.exit_code or 1)
    return _ctest(name, extra, regex)


def run(args: argparse.Namespace) -> int:
    set_verbose()  # the CI log: every build step and command in full
    trees = _TREES[:1] if args.release_only else _TREES
    for name, _ in trees:
        try:
            ensure_built(name)
        except FlexarmError as e:
            raise FlexarmError(str(e), e.exit_code or 1)
    results = [_ctest(name, extra, args.regex) for name, extra in trees]
    try:
        outcome = pytest_outcome((build_dir("release") / "Testing" / "Temporary" / "LastTest.log")
                                 .read_text(errors="replace"))
    except OSError:
        outcome = []
    if not args.release_only:
        results.append(_fuzz_tree(args.regex))
    if not args.release_only and args.regex is None:
        results.append(_cross_build_determinism())

    # One summary line per tree, then the total, as plain "N passed, N failed" lines.
    print()
    for r in results:
        if r.note:
            log(f"build/{r.tree}: {r.note}")
        print(f"{r.tree}: SKIPPED ({r.note})" if r.skipped else
              f"{r.tree}: {r.passed} passed, {r.failed} failed")
    for line in outcome:
        print(line)
    print(f"total: {sum(r.passed for r in results)} passed, "
          f"{sum(r.failed for r in results)} failed")
    return 0 if all(r.ok for r in results) else 1
