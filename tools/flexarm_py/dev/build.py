"""CMake build trees: configure (only when needed) and build with Ninja.

Quiet unless verbose (proc.verbose): nothing at all when the tree is up to date, one line
("flexarm: building build/release ...") when something is configured or built, and the
captured output of a step that fails. The build's output never goes to stdout, which carries
a command's result only; in verbose mode it is streamed to stderr with the command lines.
"""

from __future__ import annotations

import contextlib
import fcntl
import shlex
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator, Optional

from .bootstrap import bootstrap, venv_platlib
from ..errors import FlexarmError
from ..paths import BUILD, REPO, build_dir, venv_python
from ..proc import echo, log, verbose


@dataclass(frozen=True)
class Tree:
    name: str
    build_type: str
    sanitize: bool
    fuzz: bool = False  # the clang tree of the libFuzzer harnesses (tests/fuzz) only
    cross: bool = False  # the Cortex-M7 tree: firmware/target with the Arm toolchain (docs/target.md)


TREES: dict[str, Tree] = {
    "release": Tree("release", "Release", sanitize=False),
    "asan": Tree("asan", "RelWithDebInfo", sanitize=True),
    "fuzz": Tree("fuzz", "RelWithDebInfo", sanitize=False, fuzz=True),
    "m7": Tree("m7", "Release", sanitize=False, cross=True),
}

# The Cortex-M7 tree's project and toolchain file (arm-none-eabi GCC, newlib-nano).
M7_SOURCE = REPO / "firmware" / "target"
M7_TOOLCHAIN = REPO / "cmake" / "arm-none-eabi-cortex-m7.cmake"

# The fuzz tree's compilers: libFuzzer comes with clang only (Debian: clang, libclang-rt-dev).
FUZZ_CC, FUZZ_CXX = "clang", "clang++"

# Arguments of the last successful configure of a tree. Re-configuring is skipped while
# they are unchanged: Ninja re-runs CMake by itself when a CMakeLists.txt changes.
_CONFIGURE_STAMP = ".flexarm-configure-args"


@contextlib.contextmanager
def build_lock() -> Iterator[None]:
    """Serialise bootstrap/configure/build between concurrent flexarm processes."""
    BUILD.mkdir(parents=True, exist_ok=True)
    with open(BUILD / ".flexarm.lock", "w") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        yield


def _tree(name: str) -> Tree:
    try:
        return TREES[name]
    except KeyError:
        raise FlexarmError(f"unknown build tree {name!r} (known: {', '.join(TREES)})")


def _configure_args(tree: Tree) -> list[str]:
    if tree.cross:
        return ["cmake", "-G", "Ninja", "-S", str(M7_SOURCE), "-B", str(build_dir(tree.name)),
                f"-DCMAKE_BUILD_TYPE={tree.build_type}", f"-DCMAKE_TOOLCHAIN_FILE={M7_TOOLCHAIN}",
                f"-DFLEXARM_PYTHON={venv_python()}"]
    args = [
        "cmake", "-G", "Ninja", "-S", str(REPO), "-B", str(build_dir(tree.name)),
        f"-DCMAKE_BUILD_TYPE={tree.build_type}",
        f"-DFLEXARM_SANITIZE={'ON' if tree.sanitize else 'OFF'}",
        f"-DFLEXARM_PYTHON={venv_python()}",
        f"-DCMAKE_PREFIX_PATH={venv_platlib()}",
    ]
    if tree.fuzz:
        args += ["-DFLEXARM_FUZZ=ON", f"-DCMAKE_C_COMPILER={FUZZ_CC}", f"-DCMAKE_CXX_COMPILER={FUZZ_CXX}"]
    return args


def fuzz_unavailable() -> Optional[str]:
    """Why the fuzz tree cannot be built here (no clang, or no libFuzzer), or None."""
    for tool in (FUZZ_CC, FUZZ_CXX):
        if shutil.which(tool) is None:
            return f"{tool} not found (Debian packages clang and libclang-rt-dev)"
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "probe.cpp"
        src.write_text("#include <cstddef>\n#include <cstdint>\n"
                       "extern \"C\" int LLVMFuzzerTestOneInput(const std::uint8_t*, std::size_t) "
                       "{ return 0; }\n")
        r = subprocess.run([FUZZ_CXX, "-fsanitize=fuzzer,address,undefined", str(src),
                            "-o", str(Path(tmp) / "probe")],
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if r.returncode != 0:
        last = r.stderr.strip().splitlines()[-1:] or ["(no message)"]
        return f"{FUZZ_CXX} cannot link libFuzzer ({last[0]}; Debian package libclang-rt-dev)"
    return None


def _cached_generator(cache: Path) -> str:
    for line in cache.read_text(errors="replace").splitlines():
        if line.startswith("CMAKE_GENERATOR:INTERNAL="):
            return line.split("=", 1)[1]
    return ""


class _Announce:
    """Says "building build/<tree> ..." once, when the first step with work to do starts."""

    def __init__(self, tree: str) -> None:
        self.tree, self.done = tree, False

    def __call__(self) -> None:
        if not self.done:
            log(f"building build/{self.tree} ...")
            self.done = True


def _is_work(line: str) -> bool:
    """A line of a build step that means something is rebuilt: not ninja's "no work to do",
    nor its "[0/N]" steps (CMake's re-check of globbed directories, on every build)."""
    s = line.strip()
    return bool(s) and s != "ninja: no work to do." and not s.startswith("[0/")


def _step(argv: list[str], announce: _Announce, *, work: bool) -> None:
    """Runs one configure or build step (work: it is known to have work), its output on stderr
    (streamed when verbose, else kept and shown only if it fails); FlexarmError if it fails."""
    echo(argv)
    if work:
        announce()
    kept: list[str] = []
    with subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                          errors="replace") as p:
        assert p.stdout is not None
        for line in p.stdout:
            if verbose():
                sys.stderr.write(line)
                sys.stderr.flush()
            else:
                kept.append(line)
            if _is_work(line):
                announce()
    if p.returncode != 0:
        sys.stderr.write("".join(kept))
        raise FlexarmError(f"build of build/{announce.tree} failed (exit {p.returncode}): {shlex.join(argv)}",
                           p.returncode)


def configure(tree_name: str, announce: _Announce) -> Path:
    """Configure a tree unless it is already configured with the same arguments."""
    tree = _tree(tree_name)
    bdir = build_dir(tree.name)
    args = _configure_args(tree)
    stamp = bdir / _CONFIGURE_STAMP
    wanted = "\n".join(args) + "\n"
    if (bdir / "build.ninja").exists() and stamp.exists() and stamp.read_text() == wanted:
        return bdir
    cache = bdir / "CMakeCache.txt"
    if cache.exists() and _cached_generator(cache) not in ("", "Ninja"):
        # CMake cannot switch generators in place; this is the only case we wipe.
        log(f"{bdir} was configured with another generator: removing it")
        shutil.rmtree(bdir)
    stamp.unlink(missing_ok=True)
    _step(args, announce, work=True)
    stamp.write_text(wanted)
    return bdir


def ensure_built(tree: str = "release") -> Path:
    """Bootstrap (Debian packages, venv), configure if needed, build; return the build dir."""
    announce = _Announce(tree)
    with build_lock():
        bootstrap()
        bdir = configure(tree, announce)
        _step(["cmake", "--build", str(bdir)], announce, work=False)
    return bdir
