"""Bootstrap: Debian packages, the project venv, and re-exec into the venv."""

from __future__ import annotations

import functools
import hashlib
import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

from ..errors import FlexarmError
from ..paths import ENTRY_SCRIPT, REPO, REQUIREMENTS, VENV, venv_python
from ..proc import capture, log, run, stdout_to_stderr

# Debian packages the build and the tests need.
DEBIAN_PACKAGES: tuple[str, ...] = (
    "libeigen3-dev",
    "libgtest-dev",
    "libbenchmark-dev",
    "libtomlplusplus-dev",
    "nlohmann-json3-dev",  # JSON of the stats files (init and shutdown only)
    "libglib2.0-dev",  # LCM's static library links glib
    "pkg-config",
    "python3-venv",
    "iproute2",  # `ip` inside the private network namespace of SIL runs
    "valgrind",
    "ninja-build",
    "zlib1g-dev",  # CRC-32 of the LCM control messages
    "clang",  # the fuzz tree (build/fuzz): libFuzzer harnesses, docs/fuzzing.md
    "libclang-rt-dev",  # libFuzzer and the sanitizer runtimes of Debian's default clang
    "default-jdk-headless",  # the Java LCM types lcm-spy decodes with (`tools/flexarm lcm spy`)
    "pybind11-dev",  # the Python module flexarm_native: in-process runs without a process or a log
    "python3-dev",  # its Python headers
    "gcc-arm-none-eabi",  # the Cortex-M7 cross build of the core (build/m7, docs/target.md)
    "libstdc++-arm-none-eabi-newlib",
    "libnewlib-arm-none-eabi",
    "qemu-system-arm",  # runs the Cortex-M7 image (mps2-an500): `tools/flexarm pil replay`
)
# Tools checked by command rather than by package, since they may come from elsewhere
# than Debian (e.g. a newer cmake in /usr/local); installed from Debian when absent.
REQUIRED_COMMANDS: dict[str, str] = {"g++": "g++", "cmake": "cmake"}

# Written into .venv after a successful `pip install -r requirements.txt`.
REQUIREMENTS_STAMP: Path = VENV / ".flexarm-requirements.sha256"
# In the venv's site-packages: the checkout's tools/ on every venv program's sys.path.
PATH_FILE = "flexarm.pth"
# Set on re-exec, to catch a venv whose interpreter is not the venv (would loop).
_REEXEC_ENV = "FLEXARM_REEXECED"


def _missing_debian_packages() -> list[str]:
    missing = [pkg for cmd, pkg in REQUIRED_COMMANDS.items() if shutil.which(cmd) is None]
    # One dpkg-query for all: unknown packages go to stderr (non-zero exit) and simply
    # produce no line; known ones print their status.
    r = subprocess.run(
        ["dpkg-query", "-W", "-f=${Package} ${Status}\n", *DEBIAN_PACKAGES],
        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    installed = {line.split()[0].split(":")[0] for line in r.stdout.splitlines()
                 if line.endswith(" install ok installed")}
    missing += [pkg for pkg in DEBIAN_PACKAGES if pkg not in installed]
    return missing


def ensure_debian_packages() -> None:
    """Install missing Debian packages (as root), or tell the exact command (exit 2)."""
    if shutil.which("dpkg-query") is None:
        log("warning: not a Debian system (no dpkg-query); make sure these are installed: "
            + " ".join([*REQUIRED_COMMANDS.values(), *DEBIAN_PACKAGES]))
        return
    missing = _missing_debian_packages()
    if not missing:
        return
    install = ["apt-get", "install", "-y", "--no-install-recommends", *missing]
    if os.geteuid() != 0:
        raise FlexarmError("missing Debian packages: " + " ".join(missing) + "\n"
                           "install them with:\n  sudo " + shlex.join(install), exit_code=2)
    log("installing missing Debian packages: " + " ".join(missing))
    env = {"DEBIAN_FRONTEND": "noninteractive"}
    # Package lists on a fresh machine may be absent or stale: refresh before installing.
    run(["apt-get", "update"], env=env)
    run(install, env=env)
    still = _missing_debian_packages()
    if still:
        raise FlexarmError("still missing after apt-get install: " + " ".join(still))


def _base_python() -> str:
    """Interpreter to create the venv from: Debian's python3 (the one python3-venv
    equips) when present, so the venv does not depend on which python3 is first on
    PATH (e.g. a pyenv shim); else the interpreter running us."""
    debian = Path("/usr/bin/python3")
    return str(debian) if debian.exists() else sys.executable


def _requirements_hash() -> str:
    return hashlib.sha256(REQUIREMENTS.read_bytes()).hexdigest()


def ensure_venv() -> Path:
    """Create .venv if missing (or broken) and install requirements.txt when it changed
    since the last successful install. Returns the venv's python."""
    py = venv_python()
    if not py.exists():  # also catches a dangling symlink to a removed base interpreter
        if VENV.exists():
            log(f"{VENV} is broken (no working bin/python): recreating it")
            shutil.rmtree(VENV)
        run([_base_python(), "-m", "venv", VENV])
    want = _requirements_hash()
    have = REQUIREMENTS_STAMP.read_text().strip() if REQUIREMENTS_STAMP.exists() else ""
    if have != want:
        log("installing Python requirements into .venv (requirements.txt changed)")
        run([py, "-m", "pip", "install", "--disable-pip-version-check", "--quiet",
             "-r", REQUIREMENTS])
        REQUIREMENTS_STAMP.write_text(want + "\n")
    _install_path_file()
    return py


def _install_path_file() -> None:
    """<venv site-packages>/flexarm.pth naming this checkout's tools/: every program of the venv
    imports flexarm_py without PYTHONPATH, `.venv/bin/dask scheduler` and `dask worker` too
    (docs/campaigns.md, "More than one machine"). Rewritten only when it names another place."""
    pth = venv_platlib() / PATH_FILE
    want = f"{REPO / 'tools'}\n"
    if not pth.is_file() or pth.read_text() != want:
        pth.write_text(want)


@functools.lru_cache(maxsize=None)
def bootstrap() -> Path:
    """Debian packages + venv; done once per process. Returns the venv's python. What apt-get
    and pip say goes to stderr: stdout carries a command's result only."""
    with stdout_to_stderr():
        ensure_debian_packages()
        return ensure_venv()


@functools.lru_cache(maxsize=None)
def venv_platlib() -> Path:
    """The venv's site-packages; the lcm wheel installs its CMake prefix there."""
    return Path(capture([venv_python(), "-c",
                         "import sysconfig; print(sysconfig.get_paths()['platlib'])"]))


def in_venv() -> bool:
    return Path(sys.prefix).resolve() == VENV.resolve()


def reexec_in_venv() -> None:
    """Replace this process by the same flexarm command run with the venv's python."""
    if in_venv():
        return
    if os.environ.get(_REEXEC_ENV):
        raise FlexarmError(f"re-exec into {VENV} did not land in the venv "
                           f"(sys.prefix={sys.prefix})")
    py = bootstrap()
    sys.stdout.flush()
    sys.stderr.flush()
    os.environ[_REEXEC_ENV] = "1"
    os.execv(str(py), [str(py), str(ENTRY_SCRIPT), *sys.argv[1:]])
