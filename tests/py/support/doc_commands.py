"""The commands that README.md and docs/*.md show, extracted from the Markdown (test_docs.py runs
them). Standard library only.

What counts as a command shown:
- every line of a fenced ```sh (or bash, console, shell) block, comments removed, backslash
  continuations joined; the commands of one block are one script, run in order in one
  directory, as a user pasting the block would;
- every inline code span that starts with `tools/flexarm ` and a subcommand.

Each one is one of:
- a **synopsis** when it shows syntax rather than a command: `[...]`, `a|b`, `...`, or an
  upper-case placeholder that stands for "any such file" (FILE, F, T, S, N, G, P, COMMAND, REGEX,
  TARGET, CMD.csv, STATE.csv, GAINS.json, BENCH.json, OUT, URL, ARGS, KEY=VALUE, K=V). A synopsis
  is checked against the program: every `--option` it names is in the subcommand's `--help`.
- a **command**, run as written (test_docs.py). The placeholders it may hold stand for the
  things a reader has at hand (PLACEHOLDERS): RUN, RUN_DIR and runs/<dir> a run directory, LOG its
  run.lcmlog, HOST and SCHEDULER the machine's own address, OUT.mcap and DIR new paths. Every
  command ends with exit 0 unless the text beside it says otherwise (EXPECTED_EXIT in test_docs.py);
- a **reference** when an inline span only names a command in prose (`tools/flexarm replay`: no
  option, no argument): its `--help` must work;
- **skipped**, with its reason, in SKIP of test_docs.py (a GUI, hardware, the test suite itself, a
  program that runs until it is interrupted).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

FENCE = re.compile(r"^```(sh|bash|console|shell)\n(.*?)^```", re.S | re.M)
INLINE = re.compile(r"(?<!`)`(tools/flexarm [a-z][^`]*)`(?!`)")
# Placeholders a command may hold (a token, or a token's path part), and what stands for them.
PLACEHOLDERS = ("RUN_DIR", "RUN", "runs/<dir>", "LOG", "HOST", "SCHEDULER", "OUT.mcap", "DIR")
# Upper-case words that make a line a synopsis: any file, number, name of the reader's choosing.
SYNOPSIS_WORDS = re.compile(r"(?<![\w/.-])(FILE|F|T|S|N|G|P|COMMAND|REGEX|TARGET|CMD\.csv|STATE\.csv|GAINS\.json|"
                            r"BENCH\.json|OUT|URL|ARGS|KEY=VALUE|K=V|NAME|FILE\.asc|FILE\.blf)(?![\w-])")


@dataclass(frozen=True)
class Shown:
    doc: str          # README.md, docs/sil.md, ...
    line: int         # 1-based line of the command (of the block's first line for a block)
    text: str         # the command, whitespace collapsed
    block: str        # "README.md:20" for a line of the fenced block that starts there, "" inline

    @property
    def synopsis(self) -> bool:
        return is_synopsis(self.text)



def is_synopsis(text: str) -> bool:
    plain = re.sub(r'"[^"]*"', '""', text)  # a quoted value may hold anything
    return bool(re.search(r"\[|\||\.\.\.| / ", plain) or SYNOPSIS_WORDS.search(plain))


def command_paths() -> set[tuple[str, ...]]:
    """Every (sub)command of the front door, ("run",), ("campaign", "run"), ..., from its parser."""
    import argparse

    from flexarm_py.cli import build_parser

    paths: set[tuple[str, ...]] = set()

    def walk(p: argparse.ArgumentParser, path: tuple[str, ...]) -> None:
        for a in p._actions:
            if isinstance(a, argparse._SubParsersAction):
                for name, sub in a.choices.items():
                    paths.add(path + (name,))
                    walk(sub, path + (name,))
    walk(build_parser(), ())
    return paths


def is_reference(s: "Shown", paths: set[tuple[str, ...]]) -> bool:
    """An inline name of a command in prose (`tools/flexarm replay`): the program and one of its
    (sub)commands, no option or argument. Checked by its --help, not run."""
    return not s.block and tuple(s.text.split()[1:]) in paths


def _block_lines(body: str) -> list[tuple[int, str]]:
    """(offset of the line in the block, command) of each command line."""
    lines, pending, first = [], "", 0
    for i, raw in enumerate(body.splitlines()):
        if not pending:
            first = i
        line = pending + raw.strip()
        if line.endswith("\\"):
            pending = line[:-1].rstrip() + " "
            continue
        pending = ""
        code = re.sub(r"\s+#\s.*$", "", line) if not line.startswith("#") else ""
        if code.strip():
            lines.append((first, " ".join(code.split())))
    return lines


def shown(repo: Path) -> list[Shown]:
    """Every command shown in README.md and docs/*.md, in document order."""
    out: list[Shown] = []
    for path in [repo / "README.md", *sorted((repo / "docs").glob("*.md"))]:
        text = path.read_text()
        doc = str(path.relative_to(repo))
        taken: list[tuple[int, int]] = []
        for m in FENCE.finditer(text):
            taken.append(m.span())
            start = text.count("\n", 0, m.start()) + 2
            for offset, line in _block_lines(m.group(2)):
                out.append(Shown(doc, start + offset, line, f"{doc}:{start - 1}"))
        for m in INLINE.finditer(text):
            if any(a <= m.start() < b for a, b in taken):
                continue
            out.append(Shown(doc, text.count("\n", 0, m.start()) + 1, " ".join(m.group(1).split()), ""))
    return out
