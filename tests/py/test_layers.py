"""The dependency rule (README, "Architecture") as a test over every C++ include, and over every
import of the Python side (at the end).

Each folder is one layer and arrows point down only:

    core/math < core/model < core/control < core/cycle < platform < drivers < config < fsw | plant_sil < tools/ground,
    tools/fmu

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
  Nothing includes it but the ground tools and the host firmware's cycle on the image
  (`fsw/image_cycle.hpp`), and those only its file format (`pil_format.hpp`).
- `tools/fmu/` (the FMUs, docs/fmi.md) is a host on top: its plant unit sits on `plant_sil/`, its
  controller unit on the flight software's cycle and configuration, and neither sees the other's
  side (files named `plant*` include no cycle, `controller*` no plant).

Standard library only: runs without a build.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Optional

REPO = Path(__file__).resolve().parents[2]
SOURCES = ("firmware", "plant_sil", "tools/ground", "tools/fmu")
INCLUDE = re.compile(r'^\s*#\s*include\s*([<"])([^>"]+)[>"]', re.M)

# Rank of each layer: a file may include its own layer and those of lower rank.
RANK = {"core/math": -1, "core/model": 0, "core": 1, "core/control": 1, "core/cycle": 1.5, "platform": 2,
        "drivers": 3, "config": 4, "fsw": 5, "plant_sil": 5, "ground": 6, "fmu": 6, "target": 2}
# Headers of the C++ library a freestanding (bare-metal) build of the core may use.
CORE_STD = {"cmath", "cstdint", "cstddef", "cstring", "cfloat", "climits", "limits", "type_traits",
            "array", "utility", "algorithm"}
# The image's file format: the ground tools that read its files, and the host firmware's cycle on
# the image (fsw/image_cycle.hpp), include it too.
PIL_FORMAT = "target/pil_format.hpp"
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
    if rel.startswith("tools/fmu/"):
        return "fmu"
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
    if includer == "fmu" and "/" not in name:
        if (REPO / "tools" / "fmu" / name).exists() or name.startswith("fmi"):
            return None  # its own folder, or the FMI standard's headers
        return "plant_sil"  # the plant's headers, by their bare names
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
    if target == "target" and includer != "target" and not (includer in ("ground", "fsw") and name == PIL_FORMAT):
        return f"{includer} includes target: the board support is the image's alone"
    if includer == "target" and not (target.startswith("core") or target == "target"):
        return f"target includes {target}: the image is the core and its board support only"
    if {includer, target} == {"fsw", "plant_sil"}:
        return f"{includer} includes {target}: the plant and the flight software never see each other"
    if RANK[target] > RANK[includer]:
        return f"{includer} (layer {RANK[includer]}) includes {target} (layer {RANK[target]}): arrows point down"
    return None


def fmu_side_violation(path: Path, quoted: bool, name: str) -> Optional[str]:
    """The FMUs' two units keep to their sides: the plant's files no flight software, the
    controller's no plant."""
    if not quoted:
        return None
    target = layer_of_include(True, name, "fmu")
    stem = path.name
    if stem.startswith("plant") and target in ("core/cycle", "fsw") or stem.startswith("plant") and name.startswith(
            ("config/controller", "controller_")):
        return f"{stem} (the plant FMU) includes {name}: flight software"
    if stem.startswith("controller") and (target == "plant_sil" or name.startswith("plant")):
        return f"{stem} (the controller FMU) includes {name}: the plant"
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
                if why is None and includer == "fmu":
                    why = fmu_side_violation(path, m.group(1) == '"', m.group(2))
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
    assert violation("ground", True, "target/board.hpp")
    assert violation("ground", True, "target/pil_format.hpp") is None  # the file format, shared
    assert violation("plant_sil", True, "target/pil_format.hpp")
    assert violation("core/control", True, "core/cycle/flight_cycle.hpp")  # the law knows no cycle
    assert violation("core/cycle", True, "config/safety_config.hpp")
    assert violation("core/cycle", True, "platform/clock.hpp")
    assert violation("core/cycle", False, "string")
    assert violation("core/cycle", True, "core/control/composite_controller.hpp") is None
    assert violation("plant_sil", True, "core/cycle/flight_cycle.hpp") is None  # the in-process host
    assert violation("target", True, "core/cycle/flight_cycle.hpp") is None
    assert violation("fsw", True, PIL_FORMAT) is None  # the host's end of the image's files
    assert violation("drivers", True, PIL_FORMAT)
    assert violation("fmu", True, "plant.hpp") is None and violation("fmu", True, "core/cycle/flight_cycle.hpp") is None
    fmu = REPO / "tools" / "fmu"
    assert fmu_side_violation(fmu / "plant_unit.cpp", True, "core/cycle/flight_cycle.hpp")
    assert fmu_side_violation(fmu / "controller_unit.cpp", True, "plant.hpp")
    assert fmu_side_violation(fmu / "controller_unit.cpp", True, "core/cycle/flight_cycle.hpp") is None


def test_every_layer_has_sources() -> None:
    """The scan sees every layer (a moved folder would otherwise pass vacuously)."""
    seen = {layer_of_file(p) for top in SOURCES for p in (REPO / top).rglob("*.cpp")}
    assert {"core/math", "core/model", "core/control", "core/cycle", "platform", "drivers", "config", "fsw", "plant_sil",
            "ground", "fmu", "target"} <= seen, seen


def test_the_plant_links_no_flight_software() -> None:
    """Build targets follow the folders: no plant target links the flight software's."""
    text = (REPO / "plant_sil" / "CMakeLists.txt").read_text()
    assert "flexarm_fsw" not in text and "flexarm_firmware" not in text
    core = (REPO / "firmware" / "core" / "CMakeLists.txt").read_text()
    for above in ("flexarm_platform", "flexarm_lcm_bus", "flexarm_can", "flexarm_config", "flexarm_fsw",
                  "tomlplusplus"):
        assert above not in core, f"the core links {above}"


# The Python side (tools/flexarm_py), the same rule over its packages and top-level modules:
#
#     base modules < supervisor, dev < can < logs < analysis < report < runs, target < campaign
#                  < commands < cli, api
#
# (base: errors, exit codes, paths, version, output paths, processes, progress, the sample layout,
# the generated LCM types). Lazy imports inside functions count: an arrow is an arrow.
PY = REPO / "tools" / "flexarm_py"
PY_BASE = ("errors", "exit_codes", "paths", "version", "out_path", "proc", "progress", "sample_layout", "lcm_gen")
PY_RANK: dict[str, float] = {**{m: 0 for m in PY_BASE}, "supervisor": 1, "dev": 1, "can": 2, "logs": 3,
                             "analysis": 4, "report": 5, "runs": 6, "target": 6, "view": 6, "campaign": 7, "fmu": 7, "commands": 8,
                             "cli": 9, "api": 9, "__init__": 9}


def py_layer(path: Path, root: Path = PY) -> str:
    """The layer of a module of tools/flexarm_py: its package, or its own name at the top."""
    rel = path.relative_to(root).parts
    return rel[0] if len(rel) > 1 else rel[0].removesuffix(".py")


def py_imports(path: Path, root: Path = PY) -> list[tuple[int, str, list[str]]]:
    """(line, the flexarm_py module imported, the names taken from it) of every import of a
    flexarm_py module in the file, relative or absolute, at any depth."""
    import ast

    tree = ast.parse(path.read_text(), str(path))
    package = path.relative_to(root.parent).with_suffix("").parts[:-1]  # e.g. ("flexarm_py", "runs")
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - node.level + 1]
                module = ".".join((*base, node.module)) if node.module else ".".join(base)
            else:
                module = node.module or ""
            if module.split(".")[0] == "flexarm_py":
                out.append((node.lineno, module, [a.name for a in node.names]))
        elif isinstance(node, ast.Import):
            out += [(node.lineno, a.name, []) for a in node.names if a.name.split(".")[0] == "flexarm_py"]
    return out


def py_module_file(module: str, root: Path = PY) -> Optional[Path]:
    parts = module.split(".")[1:]
    f = root.joinpath(*parts)
    if (f / "__init__.py").is_file():
        return f / "__init__.py"
    return f.with_suffix(".py") if f.with_suffix(".py").is_file() else None


def py_defines(path: Path) -> set[str]:
    """The names a module defines or imports at its top level (what `from it import x` can take)."""
    import ast

    names: set[str] = set()
    for node in ast.parse(path.read_text(), str(path)).body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            for t in (node.targets if isinstance(node, ast.Assign) else [node.target]):
                names |= {n.id for n in ast.walk(t) if isinstance(n, ast.Name)}
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            names |= {(a.asname or a.name).split(".")[0] for a in node.names}
        elif isinstance(node, ast.If):  # `if TYPE_CHECKING:` and the like
            for sub in ast.walk(node):
                if isinstance(sub, (ast.Import, ast.ImportFrom)):
                    names |= {(a.asname or a.name).split(".")[0] for a in sub.names}
    return names


def py_violations(root: Path = PY) -> list[str]:
    found = []
    for path in sorted(root.rglob("*.py")):
        layer = py_layer(path, root)
        where0 = path.relative_to(root.parent)
        if layer not in PY_RANK:
            found.append(f"{where0}: layer {layer!r} has no rank (add it to PY_RANK)")
            continue
        for line, module, names in py_imports(path, root):
            where = f"{where0}:{line}"
            target = py_module_file(module, root)
            submodules = [py_module_file(f"{module}.{n}", root) for n in names]
            if target is None and not (names and all(submodules)):
                found.append(f"{where}: imports {module}, which does not exist")
                continue
            if target is not None:
                defined = py_defines(target)
                missing = [n for n, sub in zip(names, submodules) if n not in defined and sub is None]
                if missing:
                    found.append(f"{where}: {module} has no {', '.join(missing)}")
            # The layers reached: the module's, or for `from package import module` each module's.
            reached = {py_layer(sub, root) for sub in submodules if sub is not None}
            if target is not None and target.name != "__init__.py" or not reached:
                reached = {py_layer(target, root)} if target is not None else reached
            for t in reached:
                if t != layer and PY_RANK.get(t, 99) > PY_RANK[layer]:
                    found.append(f"{where}: {layer} (rank {PY_RANK[layer]}) imports {t} (rank {PY_RANK.get(t)}): "
                                 "arrows point down")
    return found


def test_no_python_import_points_up_or_is_broken() -> None:
    assert py_violations() == []


def test_the_python_rule_sees_every_package_and_catches_what_it_forbids(tmp_path: Path) -> None:
    assert {py_layer(p) for p in PY.rglob("*.py")} == set(PY_RANK), "every module has a rank, every rank a module"
    assert PY_RANK["analysis"] < PY_RANK["runs"] < PY_RANK["commands"]  # metrics below the runs below the CLI
    root = tmp_path / "flexarm_py"
    for f in ("__init__.py", "errors.py", "logs/__init__.py", "logs/lcmlog.py", "analysis/__init__.py",
              "commands/__init__.py", "commands/run.py"):
        (root / f).parent.mkdir(parents=True, exist_ok=True)
        (root / f).write_text("")
    (root / "errors.py").write_text("class FlexarmError(Exception):\n    pass\n")
    (root / "commands" / "run.py").write_text("def main():\n    pass\n")
    (root / "logs" / "lcmlog.py").write_text("from ..errors import FlexarmError\n\ndef read_log():\n    pass\n")
    assert py_violations(root) == []
    (root / "analysis" / "metrics.py").write_text(
        "from ..logs.lcmlog import read_log\n"            # down: fine
        "def f():\n"
        "    from ..commands.run import main\n"            # up, lazily: refused
        "    from ..logs.lcmlog import nothing\n"          # a name the module lacks
        "    from ..logs import gone\n"                   # a module that does not exist
        "    from flexarm_py.commands import run\n")      # up, absolute, a module of a package
    found = py_violations(root)
    assert len(found) == 4, found
    assert found[0].endswith("metrics.py:3: analysis (rank 4) imports commands (rank 8): arrows point down"), found
    assert found[1].endswith("metrics.py:4: flexarm_py.logs.lcmlog has no nothing"), found
    assert found[2].endswith("metrics.py:5: flexarm_py.logs has no gone"), found
    assert found[3].endswith("metrics.py:6: analysis (rank 4) imports commands (rank 8): arrows point down"), found
