"""Docs that are tests: every command README.md and docs/*.md show is run as written, or, when it
shows syntax, checked against the program's --help (tests/py/support/doc_commands.py says what counts as a
command, a synopsis and a reference, and the placeholder convention).

How a command runs: from a scratch directory that shows the checkout's entries by symlink
(.venv, tools, config, build, tests, ... but not runs/), so that a relative output (`--out mc/`,
`runs/sim3`) lands in the scratch directory while the programs and the build are the checkout's;
a block that configures a build tree (cmake) runs from the checkout itself (_in_checkout).
The commands of one fenced block run as one bash script (`set -e`, in order, background jobs
waited for at the end), as a reader pasting the block; the inline commands of one document run
in document order in one directory of their own. Placeholders: RUN, RUN_DIR and runs/<dir> are a
run directory made for the purpose (a 1 s lockstep run over LCM), LOG its run.lcmlog, HOST and
SCHEDULER 127.0.0.1. Every command must exit 0 unless EXPECTED_EXIT says otherwise.

SKIP lists what is not run here, with the reason: GUIs, a program that runs until interrupted,
the test suite itself, and what another test already runs line for line. A skip entry that no
document shows any more fails the test (no stale list), and so does a shown command that is
neither run nor skipped (every one is one of the two).
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path
from typing import Callable, Iterator

import pytest

from support import doc_commands  # noqa: E402
from support.doc_commands import Shown, shown  # noqa: E402
from support.paths import FRONT_DOOR, REPO


# Entries of the checkout a scratch directory shows (runs/ is left out: outputs stay in scratch).
MIRRORED = (".venv", ".git", "build", "cmake", "config", "docs", "firmware", "lcm_types", "plant_sil", "tests", "tools",
            "CMakeLists.txt", "VERSION", "requirements.txt", "pyproject.toml", "README.md", "LICENSE", "CHANGELOG.md")
TIMEOUT_S = 1200

SKIP: dict[str, str] = {
    "tools/flexarm test": "the test suite itself: .ci/run runs it, and this test is part of it",
    "tools/flexarm lcm spy --netns fa": "a GUI (lcm-spy's window); tests/py/test_lcm_tools.py checks it finds the types",
    "tools/flexarm lcm logger --netns fa -- out.lcmlog": "runs until interrupted; tests/py/test_lcm_tools.py runs it",
    ".venv/bin/dask scheduler --host 0.0.0.0 --port 8786":
        "run line for line by test_campaign.py::test_the_documented_cluster_procedure_works_as_written",
    ".venv/bin/dask worker tcp://SCHEDULER:8786 --nworkers auto --nthreads 1":
        "run line for line by test_campaign.py::test_the_documented_cluster_procedure_works_as_written",
    "tools/flexarm campaign run --scheduler tcp://SCHEDULER:8786 --runs 100 --dispersions "
    "config/dispersions/paper-mc.toml --out mc/":
        "run line for line by test_campaign.py::test_the_documented_cluster_procedure_works_as_written",
    "tools/flexarm view RUN": "a server that waits for a Foxglove client, then plays the run to it; "
                              "test_arm_view.py::test_the_server_plays_the_run_to_a_foxglove_client runs it with one",
    "tools/flexarm fuzz --time 180": "three minutes per harness, a fuzzing session; `tools/flexarm test` fuzzes "
                                     "each harness for a bounded time in build/fuzz, and the one-target form runs here",
    "qemu-system-arm -M mps2-an500 -nographic -monitor none -serial none -icount shift=0 -semihosting-config "
    "enable=on,target=native,arg=flexarm_m7_pil,arg=samples.bin,arg=commands.bin,arg=1000 -kernel build/m7/flexarm_m7_pil.elf":
        "the raw invocation `pil replay` makes with its own samples.bin; `tools/flexarm pil replay` runs it (this block's "
        "neighbour above and tests/py/test_pil.py)",
}
# Commands the text says end otherwise than with 0.
EXPECTED_EXIT: dict[str, int] = {}

SHOWN = shown(REPO)
PATHS = doc_commands.command_paths()


def is_reference(s: Shown) -> bool:
    return doc_commands.is_reference(s, PATHS)


def runnable(s: Shown) -> bool:
    return not s.synopsis and not is_reference(s) and s.text not in SKIP


def test_every_skip_names_a_shown_command() -> None:
    texts = {s.text for s in SHOWN}
    assert not [k for k in SKIP if k not in texts], "SKIP entries no document shows any more"
    assert not [k for k in EXPECTED_EXIT if k not in texts]


def test_the_harness_sees_what_the_docs_show() -> None:
    """A self-test of the extraction, on the README's first block and its kinds."""
    first = [s for s in SHOWN if s.block == SHOWN[0].block]
    assert [s.text for s in first] == ["tools/flexarm test", "tools/flexarm run"], first
    kinds = {(s.synopsis, is_reference(s)) for s in SHOWN}
    assert kinds >= {(False, False), (True, False), (False, True)}, kinds
    assert len([s for s in SHOWN if runnable(s)]) >= 30


# --- synopses and references: checked against the program's --help ------------------------------

def _path_of(text: str) -> list[str]:
    words = text.split()[1:]
    path = []
    for w in words:
        if not re.fullmatch(r"[a-z][a-z-]*", w):
            break
        path.append(w)
    return path


def _help(path: tuple[str, ...], cache: dict[tuple[str, ...], str] = {}) -> str:
    if path not in cache:
        r = subprocess.run([sys.executable, str(FRONT_DOOR), *path, "--help"], capture_output=True, text=True,
                           timeout=120)
        assert r.returncode == 0, f"tools/flexarm {' '.join(path)} --help: exit {r.returncode}: {r.stderr[-1500:]}"
        cache[path] = r.stdout
    return cache[path]


@pytest.mark.parametrize("s", [s for s in SHOWN if s.text.startswith("tools/flexarm ") and (s.synopsis or is_reference(s))],
                         ids=lambda s: f"{s.doc}:{s.line}")
def test_a_synopsis_or_reference_names_what_the_program_has(s: Shown) -> None:
    path = tuple(_path_of(s.text))
    text = _help(path)
    missing = [o for o in re.findall(r"(?<![\w-])--[a-z][a-z-]*", s.text) if o not in text]
    assert not missing, f"{s.doc}:{s.line}: `{s.text}` names {missing}, which `tools/flexarm {' '.join(path)} --help` has not"


# --- commands: run as written -----------------------------------------------------------------------

@pytest.fixture(scope="module")
def fixture_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The run directory RUN, RUN_DIR and runs/<dir> stand for (LOG: its run.lcmlog)."""
    out = tmp_path_factory.mktemp("docs") / "run"
    r = subprocess.run([sys.executable, str(FRONT_DOOR), "run", "--duration", "1", "--out", str(out)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    return out


def _placeholders(text: str, run: Path) -> str:
    subs = {"runs/<dir>": str(run), "RUN_DIR": str(run), "RUN": str(run), "LOG": str(run / "run.lcmlog"),
            "HOST": "127.0.0.1", "SCHEDULER": "127.0.0.1"}
    for k, v in subs.items():
        text = re.sub(rf"(?<![\w/.<-]){re.escape(k)}(?![\w>-])", v, text)
    return text


def _scratch(d: Path) -> Path:
    d.mkdir(parents=True, exist_ok=True)
    for entry in MIRRORED:
        if (REPO / entry).exists() and not (d / entry).exists():
            (d / entry).symlink_to(REPO / entry)
    return d


@pytest.fixture(scope="module", autouse=True)
def _no_namespace_left() -> Iterator[None]:
    """The docs create the network namespace `fa` (`tools/flexarm netns up fa`): removed afterwards."""
    yield
    subprocess.run(["ip", "netns", "del", "fa"], capture_output=True)


def _run_script(lines: list[str], cwd: Path, what: str, expected: int = 0) -> str:
    """The lines as one bash script in cwd; its stdout."""
    script = "set -e\n" + "\n".join(lines) + "\nwait\n"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "FLEXARM_REEXECED")}
    r = subprocess.run(["bash", "-c", script], cwd=cwd, capture_output=True, text=True, timeout=TIMEOUT_S, env=env)
    assert r.returncode == expected, (f"{what}: exit {r.returncode}, the docs expect {expected}\n$ " + "\n$ ".join(lines)
                                      + f"\n--- stdout\n{r.stdout[-2500:]}\n--- stderr\n{r.stderr[-3500:]}")
    return r.stdout


# --- the figures the README quotes, against what the commands print ---------------------------------

def _readme_table(after: str) -> list[list[str]]:
    """The cells of the first Markdown table after the line that contains `after`."""
    text = (REPO / "README.md").read_text()
    rows, seen = [], False
    for line in text[text.index(after):].splitlines()[1:]:
        if line.startswith("|"):
            seen = True
            cells = [c.strip() for c in line.strip("|").split("|")]
            if not set("".join(cells)) <= set("-: "):
                rows.append(cells)
        elif seen and line.strip() and not line.startswith("|"):
            break
    return rows[1:]  # the header off


def _same(quoted: str, value: float) -> bool:
    """The README's number is the printed one rounded to the README's digits."""
    digits = len(quoted.split(".")[1]) if "." in quoted else 0
    return f"{value:.{digits}f}" == quoted


def check_paper_scenario_table(stdout: str, cwd: Path) -> None:
    """README "What the paper scenario gives": every cell is what `compare --out runs/compare` prints."""
    printed = {}
    for line in stdout.splitlines():
        m = re.match(r"^(.*?)\s{2,}([\d.]+(?:\s+[\d.]+){9})\s*$", line)
        if m:
            printed[m.group(1).strip()] = [float(x) for x in m.group(2).split()]
    rows = _readme_table("## What the paper scenario gives")
    assert len(rows) == 5 and set(r[0] for r in rows) <= set(printed), (rows, printed)
    for case, settle, pos, eta1, grasp, tv in rows:
        v = printed[case]
        mean, std = grasp.split(" +- ")
        pairs = [(settle, v[0]), (pos, v[1]), (eta1, v[4]), (mean, v[6]), (std, v[7]), (tv, v[8])]
        assert all(_same(q, x) for q, x in pairs), f"README's {case}: {[q for q, _ in pairs]}, printed {v}"


def check_campaign_table(stdout: str, cwd: Path) -> None:
    """README "What the paper's controller tolerates": the pass rates and Wilson intervals are mc/report.md's."""
    report = (cwd / "mc" / "report.md").read_text()
    ours = {}
    for m in re.finditer(r"^\| (\w+) \| [^|]+ \| [^|]+ \| ([\d.]+) % \| ([\d.]+) \.\. ([\d.]+) % \|", report, re.M):
        ours[m.group(1)] = [float(m.group(i)) for i in (2, 3, 4)]
    overall = re.search(r"Overall: \*\*([\d.]+) %\*\*", report)
    wilson = re.search(r"\| Wilson score \| ([\d.]+) \.\. ([\d.]+) % \|", report)
    assert overall and wilson, report[:3000]
    ours["all"] = [float(overall.group(1)), float(wilson.group(1)), float(wilson.group(2))]
    names = [n for n in ours if n != "all"] + ["all"]
    rows = _readme_table("**What the paper's controller tolerates**")
    assert len(rows) == len(names), (rows, names)
    for name, row in zip(names, rows):
        m = re.match(r"\**([\d.]+) %\** \(([\d.]+) \.\. ([\d.]+)", row[1])
        assert m, row
        assert all(_same(q, x) for q, x in zip(m.groups(), ours[name])), f"README's {row[0]}: {row[1]}, report {ours[name]}"


def check_corpus_unchanged(stdout: str, cwd: Path) -> None:
    """docs/fuzzing.md: make_corpus.py is deterministic, so run in place it rewrites no committed seed."""
    r = subprocess.run(["git", "-C", str(REPO), "status", "--porcelain", "--", "tests/fuzz"], capture_output=True,
                       text=True, check=True)
    if r.stdout.strip():
        subprocess.run(["git", "-C", str(REPO), "checkout", "--", "tests/fuzz"], check=True)  # leave the tree as it was
    assert not r.stdout.strip(), f"make_corpus.py rewrote committed seeds:\n{r.stdout[:2000]}"


# (document, command) -> a check of what the command printed or wrote, run after it.
FIGURE_CHECKS: dict[tuple[str, str], Callable[[str, Path], None]] = {
    ("README.md", "tools/flexarm compare --out runs/compare"): check_paper_scenario_table,
    ("README.md", "tools/flexarm campaign report mc/"): check_campaign_table,
    ("docs/fuzzing.md", ".venv/bin/python tests/fuzz/make_corpus.py"): check_corpus_unchanged,
}


BLOCKS: dict[str, list[Shown]] = {}
for _s in SHOWN:
    if _s.block:
        BLOCKS.setdefault(_s.block, []).append(_s)
RUNNABLE_BLOCKS = {k: [s for s in v if runnable(s)] for k, v in BLOCKS.items()}
RUNNABLE_BLOCKS = {k: v for k, v in RUNNABLE_BLOCKS.items() if v}


def _in_checkout(lines: list[Shown]) -> bool:
    """A block that configures a build tree (cmake) runs from the checkout itself, as the docs say
    ("from the repository root"): CMake records its source and binary paths, and a scratch
    directory's would leave the checkout's tree pointing at a directory that is gone."""
    return any(s.text.startswith("cmake ") for s in lines)


@pytest.mark.parametrize("block", list(RUNNABLE_BLOCKS), ids=str)
def test_a_shown_block_runs_as_written(block: str, fixture_run: Path, tmp_path: Path) -> None:
    cwd = REPO if _in_checkout(RUNNABLE_BLOCKS[block]) else _scratch(tmp_path / "scratch")
    stdout = _run_script([_placeholders(s.text, fixture_run) for s in RUNNABLE_BLOCKS[block]], cwd,
                         f"the block at {block}",
                         max((EXPECTED_EXIT.get(s.text, 0) for s in RUNNABLE_BLOCKS[block]), default=0))
    for s in RUNNABLE_BLOCKS[block]:
        if (s.doc, s.text) in FIGURE_CHECKS:
            FIGURE_CHECKS[(s.doc, s.text)](stdout, cwd)


INLINE = [s for s in SHOWN if not s.block and runnable(s)]
_seen: set[str] = set()
INLINE_ONCE = [s for s in INLINE if not (s.text in _seen or _seen.add(s.text))]  # type: ignore[func-returns-value]


@pytest.fixture(scope="module")
def doc_dirs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    return {}


@pytest.mark.parametrize("s", INLINE_ONCE, ids=lambda s: f"{s.doc}:{s.line}")
def test_a_shown_inline_command_runs_as_written(s: Shown, fixture_run: Path, doc_dirs: dict[str, Path],
                                                tmp_path_factory: pytest.TempPathFactory) -> None:
    cwd = doc_dirs.setdefault(s.doc, _scratch(tmp_path_factory.mktemp("inline")))
    stdout = _run_script([_placeholders(s.text, fixture_run)], cwd, f"{s.doc}:{s.line}", EXPECTED_EXIT.get(s.text, 0))
    if (s.doc, s.text) in FIGURE_CHECKS:
        FIGURE_CHECKS[(s.doc, s.text)](stdout, cwd)


def test_every_figure_check_is_of_a_shown_command() -> None:
    assert set(FIGURE_CHECKS) <= {(s.doc, s.text) for s in SHOWN if runnable(s)}


def test_shlex_reads_every_command() -> None:
    """Every command is one a shell can read (balanced quotes): a typo in the docs fails here first."""
    for s in SHOWN:
        shlex.split(s.text)
