"""CMake build trees: configure (only when needed) and build with Ninja."""

from __future__ import annotations

import contextlib
import fcntl
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator, Optional

from .bootstrap import bootstrap, venv_platlib
from .errors import FlexarmError
from .paths import BUILD, REPO, build_dir, venv_python
from .proc import log, run


@dataclass(frozen=True)
class Tree:
    name: str
    build_type: str
    sanitize: bool
    fuzz: bool = False  # the clang tree of the libFuzzer harnesses (tests/fuzz) only


TREES: dict[str, Tree] = {
    "release": Tree("release", "Release", sanitize=False),
    "asan": Tree("asan", "RelWithDebInfo", sanitize=True),
    "fuzz": Tree("fuzz", "RelWithDebInfo", sanitize=False, fuzz=True),
}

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


def configure(tree_name: str) -> Path:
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
    run(args)
    stamp.write_text(wanted)
    return bdir


def ensure_built(tree: str = "release") -> Path:
    """Bootstrap (Debian packages, venv), configure if needed, build; return the build dir."""
    with build_lock():
        bootstrap()
        bdir = configure(tree)
        run(["cmake", "--build", bdir])
    return bdir
