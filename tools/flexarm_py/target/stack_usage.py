"""The worst-case stack of a function of the Cortex-M7 image, from the compiler's figures and
the call graph (docs/target.md).

Each object file of build/m7 has its GCC call graph (`-fcallgraph-info=su`: a .ci file per
object; a node per function with its frame in bytes, "static" or "dynamic", and an edge per
call). The functions of the libraries (newlib's libm and libc, libgcc) have no .ci: their frame
is read off their code in the linked image, the sum of every `push`/`stmdb sp!`, `vpush` and
`sub sp` in them (their prologues are shrink-wrapped, past early returns; where two paths
push separately the sum is an upper bound), and their calls from their `bl`/`b.w` to other
functions. The worst case is the deepest path from the
root; a "dynamic" frame (alloca) is counted at its static part and named.
The painted stack of the image (firmware/target/board.hpp) measures what the steps really used.
"""

from __future__ import annotations

import re
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

OBJDUMP = "arm-none-eabi-objdump"
# The image steps the flight cycle (core/cycle/flight_cycle.hpp): FlightCycle::step.
STEP = "_ZN7flexarm11FlightCycle4stepERKNS_10CycleInputE"

_NODE = re.compile(r'node: \{ title: "([^"]+)" label: "(?:[^"\\]|\\.)*?(\d+) bytes \((static|dynamic[^)]*)\)"')
_EDGE = re.compile(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"')
_FUNC = re.compile(r"^[0-9a-f]+ <([^>]+)>:$")
_CALL = re.compile(r"\s(?:bl|b\.w|b)\s+[0-9a-f]+ <([^>+]+)>$")
_PUSH = re.compile(r"\s(?:push(?:\.w)?|stmdb(?:\.w)?\s+sp!,)\s*\{([^}]*)\}")
_VPUSH = re.compile(r"\svpush\s*\{([^}]*)\}")
_SUB = re.compile(r"\ssub(?:\.w|w)?\s+sp,\s*(?:sp,\s*)?#(\d+)")


@dataclass
class Graph:
    frame: dict[str, int] = field(default_factory=dict)
    dynamic: set[str] = field(default_factory=set)
    calls: dict[str, set[str]] = field(default_factory=dict)
    from_code: set[str] = field(default_factory=set)


def _registers(spec: str) -> int:
    n = 0
    for part in spec.replace(" ", "").split(","):
        if "-" in part:
            lo, hi = part.split("-")
            n += int(hi[1:]) - int(lo[1:]) + 1
        elif part:
            n += 1
    return n


def _read_callgraphs(build: Path, g: Graph) -> None:
    for ci in sorted(build.rglob("*.ci")):
        text = ci.read_text(errors="replace")
        for name, size, kind in _NODE.findall(text):
            g.frame[name] = int(size)
            if kind != "static":
                g.dynamic.add(name)
        for src, dst in _EDGE.findall(text):
            g.calls.setdefault(src, set()).add(dst)


def _read_image(image: Path, g: Graph) -> None:
    """Frames (from their stack adjustments) and calls of the functions without a .ci node."""
    out = subprocess.run([OBJDUMP, "-d", "--no-show-raw-insn", str(image)], stdout=subprocess.PIPE, text=True,
                         check=True).stdout
    name = ""
    for line in out.splitlines():
        m = _FUNC.match(line)
        if m:
            name = m.group(1)
            if name not in g.frame:
                g.frame[name] = 0
                g.from_code.add(name)
            continue
        if not name or name not in g.from_code:
            continue
        if (p := _PUSH.search(line)):
            g.frame[name] += 4 * _registers(p.group(1))
        elif (v := _VPUSH.search(line)):
            g.frame[name] += 8 * _registers(v.group(1))
        elif (s := _SUB.search(line)):
            g.frame[name] += int(s.group(1))
        c = _CALL.search(line)
        if c and c.group(1) != name:
            g.calls.setdefault(name, set()).add(c.group(1))


def graph(build: Path, image: Path) -> Graph:
    g = Graph()
    _read_callgraphs(build, g)
    _read_image(image, g)
    return g


def worst_path(g: Graph, root: str) -> tuple[int, list[str]]:
    """The deepest stack from root (its bytes, the path). Recursion would be unbounded: refused."""
    memo: dict[str, tuple[int, list[str]]] = {}

    def deepest(f: str, on_path: tuple[str, ...]) -> tuple[int, list[str]]:
        if f in on_path:
            raise ValueError(f"recursion through {f}: the stack has no static bound")
        if f not in memo:
            best: tuple[int, list[str]] = (0, [])
            for callee in sorted(g.calls.get(f, ())):
                if callee in g.frame:
                    best = max(best, deepest(callee, on_path + (f,)), key=lambda b: b[0])
            memo[f] = (g.frame.get(f, 0) + best[0], [f] + best[1])
        return memo[f]

    return deepest(root, ())


def step_stack(build: Path, image: Path) -> dict[str, object]:
    """The worst-case stack of FlightCycle::step, with the path and its dynamic frames."""
    g = graph(build, image)
    total, path = worst_path(g, STEP)
    return {"bytes": total, "path": path, "frames": [g.frame[f] for f in path],
            "dynamic": sorted(f for f in path if f in g.dynamic),
            "from_code": sorted(f for f in path if f in g.from_code)}
