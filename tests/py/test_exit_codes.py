"""The exit codes, one meaning each and defined once per language: the C++ constants
(firmware/platform/exit_codes.hpp) and the Python ones (tools/flexarm_py/exit_codes.py) are
the same names with the same values, no two names share a value, and the table in
docs/sil.md lists each with its value. The processes use the names, never a bare number.

Standard library only: runs without a build.
"""

from __future__ import annotations

import re

from support.paths import REPO

from flexarm_py import exit_codes  # noqa: E402

HEADER = REPO / "firmware" / "platform" / "exit_codes.hpp"
DOC = REPO / "docs" / "sil.md"
# The processes whose exit codes the table defines.
MAINS = ("firmware/fsw/firmware_app.cpp", "plant_sil/sil_main.cpp", "plant_sil/sim_main.cpp",
         "plant_sil/lcm_plant_node.cpp", "plant_sil/can_arm_nodes.cpp")


def cpp_codes() -> dict[str, int]:
    """kExitFooBar = N -> FOO_BAR: N."""
    found = re.findall(r"inline constexpr int kExit(\w+) = (\d+);", HEADER.read_text())
    assert found, f"no kExit constants in {HEADER}"
    return {re.sub(r"(?<!^)(?=[A-Z])", "_", name).upper(): int(v) for name, v in found}


def doc_codes() -> dict[str, int]:
    """| N | `NAME` | meaning | rows of docs/sil.md."""
    return {name: int(v) for v, name in re.findall(r"^\| (\d+) \| `([A-Z_]+)` \| .+ \|$", DOC.read_text(), re.M)}


def test_cpp_and_python_define_the_same_codes() -> None:
    assert cpp_codes() == exit_codes.CODES
    for name, value in exit_codes.CODES.items():
        assert getattr(exit_codes, name) == value, name


def test_one_meaning_each() -> None:
    values = list(exit_codes.CODES.values())
    assert len(set(values)) == len(values), exit_codes.CODES
    meanings = [exit_codes.meaning(v) for v in values]
    assert len(set(meanings)) == len(meanings), meanings
    assert all(0 <= v < 126 for v in values)  # not a shell's "killed by signal" (128 + n)


def test_docs_list_every_code() -> None:
    assert doc_codes() == exit_codes.CODES, f"the exit code table of {DOC.relative_to(REPO)}"


def test_the_processes_use_the_names() -> None:
    """A bare `return 3;` or `fail(2, ...)` would be a second definition of a code."""
    bare = re.compile(r"\b(?:return|fail)\s*\(?\s*[1-9]\b\s*[,;)]")
    for rel in MAINS:
        for n, line in enumerate((REPO / rel).read_text().splitlines(), 1):
            assert not bare.search(line), f"{rel}:{n}: a bare exit code: {line.strip()}"


def test_the_cortex_m7_image_exits_with_the_tables_meanings() -> None:
    """The image's own constants (firmware/target/pil_format.hpp: the board support cannot include
    the platform layer) mean what the table says: 3 there was once an exception."""
    text = (REPO / "firmware" / "target" / "pil_format.hpp").read_text()
    image = {name: int(v) for name, v in re.findall(r"constexpr int kExit(\w+) = (\d+);", text)}
    assert image == {"Ok": exit_codes.OK, "BadInput": exit_codes.BAD_CONFIGURATION, "Fault": exit_codes.CRASHED}, image
