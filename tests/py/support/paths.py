"""Where the tests find the repository, the build tree under test and its generated LCM types:
FLEXARM_REPO, FLEXARM_BUILD_DIR and FLEXARM_LCM_PY (ctest sets all three, tests/CMakeLists.txt),
else this checkout and its build/release."""

from __future__ import annotations

import os
from pathlib import Path

REPO = Path(os.environ.get("FLEXARM_REPO", Path(__file__).resolve().parents[3]))
BUILD_DIR = Path(os.environ.get("FLEXARM_BUILD_DIR", REPO / "build" / "release"))
LCM_PY = Path(os.environ.get("FLEXARM_LCM_PY", BUILD_DIR / "lcm_gen" / "python"))
TOOLS = REPO / "tools"  # on sys.path (conftest.py): flexarm_py
FRONT_DOOR = TOOLS / "flexarm"
PLANT = BUILD_DIR / "plant_sil" / "flexarm_plant_sil"
FIRMWARE = BUILD_DIR / "firmware" / "flexarm_firmware"
