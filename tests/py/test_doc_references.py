"""The repository is self-contained: no tracked text file cites a document outside it, and every
repository path a comment, docstring or page names (`firmware/...`, `docs/...`, ... ending in a
file extension) is a tracked file, relative to the repository root or to firmware/ (the C++
include root). Markdown links to relative targets must resolve too.

The binding model decisions are in docs/model.md (sections §1-§8); cite those.
Standard library only: runs without a build.
"""

from __future__ import annotations

import os
import re
import subprocess
from typing import Iterator, List, Set, Tuple

from support.paths import REPO

# Top-level folders whose paths are checked, and the extensions that make a token a file path.
ROOTS = ("firmware", "plant_sil", "tools", "tests", "docs", "config", "lcm_types", "cmake")
EXTENSIONS = ("hpp", "cpp", "h", "c", "inc", "py", "md", "dbc", "toml", "lcm", "txt", "cmake",
              "json", "csv", "sh", "java", "yml", "yaml")
# A root-relative path: not part of a longer path (build/release/tests/...), a variable
# ($DIR/docs/...) or a URL, with no wildcard or placeholder (tests/py/test_*.py, commands/<name>.py).
PATH_TOKEN = re.compile(
    r"(?<![\w./$@:~<>{}*-])"
    r"((?:%s)(?:/[\w.+-]+)+\.(?:%s))"
    r"(?![\w/*<>{}+-])" % ("|".join(ROOTS), "|".join(EXTENSIONS)))
# A Markdown link to a relative target: [text](target) or [text](target#anchor).
MD_LINK = re.compile(r"\]\(([^)\s#]+)(?:#[^)\s]*)?\)")
# Documents that live outside the repository (built here so this file does not match itself).
FORBIDDEN = ("plant-" "model.md", ".." "/shared", "shared" "/design")


def path_tokens(text: str) -> List[str]:
    """The repository paths that `text` names."""
    return [m.group(1) for m in PATH_TOKEN.finditer(text)]


def tracked_files() -> List[str]:
    out = subprocess.run(["git", "ls-files", "-z"], cwd=REPO, capture_output=True, check=True).stdout
    return [p for p in out.decode("utf-8").split("\0") if p]


def text_of(rel: str) -> str | None:
    """The file's text, or None for a binary (NUL byte, not UTF-8) or missing file."""
    try:
        data = (REPO / rel).read_bytes()
    except OSError:
        return None
    if b"\0" in data:
        return None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return None


def known_paths(files: List[str]) -> Set[str]:
    """Tracked files and every folder above one."""
    known = set(files)
    for f in files:
        parts = f.split("/")
        known.update("/".join(parts[:i]) for i in range(1, len(parts)))
    return known


def bad_references(rel: str, text: str, known: Set[str]) -> Iterator[Tuple[int, str]]:
    """(line, what) for every forbidden citation and every path that is not in the repository."""
    for n, line in enumerate(text.splitlines(), 1):
        for word in FORBIDDEN:
            if word in line:
                yield n, f"cites {word!r}, a document outside the repository (use docs/model.md §N)"
        for token in path_tokens(line):
            # firmware/ is also the C++ include root: "config/transport_config.hpp" is firmware's.
            if token not in known and "firmware/" + token not in known:
                yield n, f"names {token}, which is not in the repository"
        if rel.endswith(".md"):
            for target in MD_LINK.findall(line):
                if re.match(r"^[a-z][a-z0-9+.-]*:", target) or target.startswith("/"):
                    continue  # a URL, or an absolute path (not ours to check)
                resolved = os.path.normpath(os.path.join(os.path.dirname(rel), target))
                if resolved not in known:
                    yield n, f"links to {target}, which is not in the repository"


def test_extraction_finds_paths_and_skips_non_paths() -> None:
    text = ("see firmware/core/model/arm_model.cpp and `docs/model.md` (section 2), "
            "docs/can.md#tests, tests/py/test_layers.py::test_x.\n"
            "not: build/release/tests/cpp/probe.json, $DIR/docs/report.md, tests/py/test_*.py, "
            "tools/flexarm_py/commands/<name>.py, firmware/drivers/can/posix_can_bus.*, tools/flexarm, "
            "https://example.org/docs/x.md, core/control/avsc.hpp")
    assert path_tokens(text) == ["firmware/core/model/arm_model.cpp", "docs/model.md", "docs/can.md",
                                 "tests/py/test_layers.py"]


def test_checker_catches_planted_bad_references() -> None:
    # The planted references are split ("a" "b") so that this file does not contain them.
    known = known_paths(tracked_files())
    good = ("The squeeze loop (docs/model.md §4, firmware/core/control/grasp_force_loop.cpp).\n"
            '#include "config/transport_config.hpp"\n')
    assert list(bad_references("x.hpp", good, known)) == []
    planted = ("// moved: firmware/" "control/avsc.hpp\n"
               "// outside: see plant-" "model.md section 8\n"
               "// outside: .." "/shared/notes.txt\n"
               '#include "config/' 'nope_config.hpp"\n')
    found = list(bad_references("x.hpp", planted, known))
    assert [n for n, _ in found] == [1, 2, 3, 4], found
    page = "docs/" "page.md"  # a page in docs/ (split so this file does not name it)
    assert list(bad_references(page, "[the CAN page](can.md#tests)\n", known)) == []
    assert [n for n, _ in bad_references(page, "[gone](plant.md)\n", known)] == [1]


def test_every_reference_is_in_the_repository() -> None:
    files = tracked_files()
    known = known_paths(files)
    problems = []
    for rel in files:
        text = text_of(rel)
        if text is None:
            continue
        problems += [f"{rel}:{n}: {what}" for n, what in bad_references(rel, text, known)]
    assert not problems, "\n".join(problems)
