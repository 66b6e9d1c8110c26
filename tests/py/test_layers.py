"""The dependency rule (README, "Architecture") as a test over every C++ include.

Each folder is one layer and arrows point down only:

    core/math < core/model < core/control < core/cycle < platform < drivers < config < fsw | plant_sil < tools/ground

- `core/cycle/` (the flight software's cycle, every host's) sits on the laws and knows no
  platform, transport or configuration parser;
- `firmware/core/` includes nothing but Eigen and the C++ library headers a bare-metal target
  has (no I/O, no strings, no containers that allocate), and the model knows no control law;
- `core/math/` (the core's own elementary functions, docs/determinism.md) includes no libm
  (`<cmath>`): only integer, memcpy and numeric-limits headers;
- `platform/` knows no law, no bus and no configuration of the layers above it;
- `plant_sil/` (the truth side of the SIL) never includes flight software (`fsw/`), and the
  flight software never includes the plant;
- the LCM types (`<flexarm/...>`) and the generated CAN codec start at the drivers;
- `target/` (the Cortex-M7 board support and image, docs/target.md) includes the core and
  itself only, and its system headers are the core's freestanding ones.

Standard library only: runs without a build.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Optional

REPO = Path(__file__).resolve().parents[2]
SOURCES = ("firmware", "plant_sil", "tools/ground")
INCLUDE = re.compile(r'^\s*#\s*include\s*([<"])([^>"]+)[>"]', re.M)

# Rank of each layer: a file may include its own layer and those of lower rank.
RANK = {"core/math": -1, "core/model": 0, "core": 1, "core/control": 1, "core/cycle": 1.5, "platform": 2,
        "drivers": 3, "config": 4, "fsw": 5, "plant_sil": 5, "ground": 6, "target": 2}
# Headers of the C++ library a freestanding (bare-metal) build of the core may use.
CORE_STD = {"cmath", "cstdint", "cstddef", "cstring", "cfloat", "climits", "limits", "type_traits",
            "array", "utility", "algorithm"}
# The only C++ library headers of core/math: no libm there.
MATH_STD = {"cstdint", "cstring", "limits"}
# Generated headers and where they belong.
GENERATED = {"avsc_gain_generated.hpp": "core/control", "flexarm_can_dbc.hpp": "drivers",
             "flexarm_can_frames.inc": "drivers", "flexarm.h": "drivers", "flexarm_classic.h": "drivers"}


def layer_of_file(path: Path) -> str:
    rel = path.relative_to(REPO).as_posix()
    if rel.startswith("plant_sil/"):
        return "plant_sil"
    if rel.startswith("tools/ground/"):
        return "ground"
    parts = rel.split("/")
    assert parts[0] == "firmware", rel
    if parts[1] == "core":
        return "core/" + parts[2] if len(parts) > 3 else "core"
    return parts[1]


def layer_of_include(quoted: bool, name: str, includer: str) -> Optional[str]:
    """The layer an include reaches, or None for a system header or the includer's own folder."""
    if name in GENERATED:
        return GENERATED[name]
    if not quoted:
        return "drivers" if name.startswith("flexarm/") else None  # LCM types, or a system header
    if includer in ("plant_sil", "ground") and "/" not in name:
        return includer  # a header of its own folder
    head = name.split("/")
    if head[0] == "core":
        return "core/" + head[1] if len(head) > 2 else "core"
    if head[0] in RANK:
        return head[0]
    raise AssertionError(f"include \"{name}\" names no layer")


def violation(includer: str, quoted: bool, name: str) -> Optional[str]:
    """Why `includer` may not include `name` (None if it may)."""
    target = layer_of_include(quoted, name, includer)
    if includer == "core/math" and not quoted and name not in MATH_STD:
        return f"core/math includes <{name}>: only {', '.join(sorted(MATH_STD))}, no libm"
    if (includer.startswith("core") or includer == "target") and not quoted and target is None:
        if not (name.startswith("Eigen/") or name in CORE_STD):
            return f"{includer} includes <{name}>: only Eigen and freestanding C++ headers"
    if target is None:
        return None
    if target == "target" and includer != "target":
        return f"{includer} includes target: the board support is the image's alone"
    if includer == "target" and not (target.startswith("core") or target == "target"):
        return f"target includes {target}: the image is the core and its board support only"
    if {includer, target} == {"fsw", "plant_sil"}:
        return f"{includer} includes {target}: the plant and the flight software never see each other"
    if RANK[target] > RANK[includer]:
        return f"{includer} (layer {RANK[includer]}) includes {target} (layer {RANK[target]}): arrows point down"
    return None


def all_violations() -> list[str]:
    found = []
    for top in SOURCES:
        for path in sorted((REPO / top).rglob("*")):
            if path.suffix not in (".hpp", ".cpp", ".h", ".c"):
                continue
            includer = layer_of_file(path)
            for m in INCLUDE.finditer(path.read_text()):
                why = violation(includer, m.group(1) == '"', m.group(2))
                if why:
                    found.append(f"{path.relative_to(REPO)}: {why}")
    return found


def test_no_include_points_up_or_across() -> None:
    assert all_violations() == []


def test_the_rule_catches_what_it_forbids() -> None:
    assert violation("core/control", True, "config/scenario_config.hpp")
    assert violation("core/model", True, "core/control/avsc.hpp")
    assert violation("core/math", True, "core/model/arm_model.hpp")
    assert violation("core/math", False, "cmath")
    assert violation("core/control", False, "string")
    assert violation("core/control", False, "cstdio")
    assert violation("core/control", False, "flexarm/actuator_cmd_t.hpp")
    assert violation("platform", True, "drivers/can/can_bus.hpp")
    assert violation("drivers", True, "fsw/executive.hpp")
    assert violation("config", True, "fsw/telemetry_link.hpp")
    assert violation("plant_sil", True, "fsw/executive.hpp")
    assert violation("fsw", True, "plant_sil/plant.hpp")
    assert violation("platform", True, "flexarm_can_dbc.hpp")
    assert violation("core/control", True, "core/model/arm_model.hpp") is None
    assert violation("core/control", False, "Eigen/Core") is None
    assert violation("plant_sil", True, "drivers/can/fault_injector.hpp") is None
    assert violation("ground", True, "config/controller_config.hpp") is None
    assert violation("target", True, "platform/clock.hpp")
    assert violation("target", False, "cstdio")
    assert violation("target", True, "core/control/composite_controller.hpp") is None
    assert violation("target", True, "target/board.hpp") is None
    assert violation("fsw", True, "target/board.hpp")
    assert violation("core/control", True, "core/cycle/flight_cycle.hpp")  # the law knows no cycle
    assert violation("core/cycle", True, "config/safety_config.hpp")
    assert violation("core/cycle", True, "platform/clock.hpp")
    assert violation("core/cycle", False, "string")
    assert violation("core/cycle", True, "core/control/composite_controller.hpp") is None
    assert violation("plant_sil", True, "core/cycle/flight_cycle.hpp") is None  # the in-process host
    assert violation("target", True, "core/cycle/flight_cycle.hpp") is None


def test_every_layer_has_sources() -> None:
    """The scan sees every layer (a moved folder would otherwise pass vacuously)."""
    seen = {layer_of_file(p) for top in SOURCES for p in (REPO / top).rglob("*.cpp")}
    assert {"core/math", "core/model", "core/control", "core/cycle", "platform", "drivers", "config", "fsw", "plant_sil",
            "ground", "target"} <= seen, seen


def test_the_plant_links_no_flight_software() -> None:
    """Build targets follow the folders: no plant target links the flight software's."""
    text = (REPO / "plant_sil" / "CMakeLists.txt").read_text()
    assert "flexarm_fsw" not in text and "flexarm_firmware" not in text
    core = (REPO / "firmware" / "core" / "CMakeLists.txt").read_text()
    for above in ("flexarm_platform", "flexarm_lcm_bus", "flexarm_can", "flexarm_config", "flexarm_fsw",
                  "tomlplusplus"):
        assert above not in core, f"the core links {above}"
