"""The one version (VERSION): `tools/flexarm --version`, the front door's provenance and every
C++ program's run info say the same, and CHANGELOG.md has its entry."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from support.paths import BUILD_DIR, REPO
VERSION = (REPO / "VERSION").read_text().strip()


def test_the_front_door_says_its_version() -> None:
    r = subprocess.run([sys.executable, str(REPO / "tools" / "flexarm"), "--version"], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 0 and r.stdout.strip() == f"flexarm {VERSION}", r.stdout + r.stderr


def test_every_run_records_the_version_and_the_changelog_has_it(tmp_path: Path) -> None:
    sys.path.insert(0, str(REPO / "tools"))
    from flexarm_py.logs.lcmlog import read_log

    out = tmp_path / "sim"
    r = subprocess.run([sys.executable, str(REPO / "tools" / "flexarm"), "sim", "--duration", "0.5", "--out",
                        str(out)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    info = read_log(out / "sim.lcmlog", BUILD_DIR).run_info[0]
    assert f"flexarm {VERSION}" in info["tool_versions"], info["tool_versions"]  # the front door's
    assert f"## [{VERSION}]" in (REPO / "CHANGELOG.md").read_text()


def test_the_programs_are_built_with_the_version() -> None:
    """The firmware and the plant say "<program> <version>, lcm ..." in their run info
    (drivers/lcm/run_info.cpp tool_versions_of, FLEXARM_VERSION from CMake)."""
    for program in (BUILD_DIR / "firmware" / "flexarm_firmware", BUILD_DIR / "plant_sil" / "flexarm_plant_sil"):
        assert f" {VERSION}, lcm ".encode() in program.read_bytes(), program
