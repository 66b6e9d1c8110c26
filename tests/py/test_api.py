"""The notebook API (tools/flexarm_py/api.py) as a notebook uses it: `import flexarm_py` in a plain
python with PYTHONPATH=tools (numpy imported only when used), simulate() with the law options and
with a configuration dict, load_run() of a `run` directory, Run.dataframe() with and without
pandas; and pyproject.toml: a wheel builds, and an editable install imports the checkout's package.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from typing import Any

import pytest

from support.paths import BUILD_DIR, FRONT_DOOR, REPO


def python(code: str, *, path: str = str(REPO / "tools"), timeout: float = 600) -> Any:
    """Runs code in a fresh python (the venv's) with PYTHONPATH=path; returns what it printed last, as JSON."""
    env = {**os.environ, "PYTHONPATH": path, "BUILD": str(BUILD_DIR)}
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout, env=env)
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout.splitlines()[-1])


def test_simulate_returns_the_run_as_arrays(tmp_path: Path) -> None:
    out = tmp_path / "smc"
    got = python(f"""
import json, os, sys
import flexarm_py
lazy = "numpy" not in sys.modules and "flexarm_py.api" not in sys.modules
r = flexarm_py.simulate(duration=3, controller="smc", switching="sat", out={str(out)!r}, build=os.environ["BUILD"])
s, tel = r.channels["FLEXARM_SAMPLE"], r.channels["FLEXARM_TELEMETRY"]
df = r.dataframe("FLEXARM_SAMPLE")
print(json.dumps({{"lazy": lazy, "dir": str(r.dir), "channels": sorted(r.channels),
    "shapes": {{k: list(v.shape) for k, v in s.items()}}, "tel_xc": list(tel["xc"].shape),
    "truth_q": list(r.channels["FLEXARM_TRUTH"]["q"].shape),
    "ticks": s["tick"].tolist() == list(range(3000)), "times": (s["tick_time_s"] == s["tick"] / 1000.0).all().item(),
    "metrics": r.metrics, "status": r.status["status"], "roles": [i["role"] for i in r.info],
    "df": list(df.shape), "df_equal": (df["joint_angle[2]"].to_numpy() == s["joint_angle"][:, 2]).all().item(),
    "df_columns": list(df.columns)[:8]}}))
""")
    assert got["lazy"], "import flexarm_py imported numpy or the API module"
    assert got["dir"] == str(out)
    assert got["channels"] == ["FLEXARM_COMMAND", "FLEXARM_RUN_INFO", "FLEXARM_SAMPLE", "FLEXARM_TELEMETRY",
                               "FLEXARM_TRUTH"]
    assert got["shapes"]["joint_angle"] == [3000, 3] and got["shapes"]["modal_rate"] == [3000, 2]
    assert got["shapes"]["grip_force_N"] == [3000] and got["tel_xc"] == [3000, 3] and got["truth_q"] == [3000, 9]
    assert got["ticks"] and got["times"]
    assert got["metrics"] == json.loads((out / "metrics.json").read_text())
    assert got["metrics"]["configuration"]["controller"] == "smc" and got["metrics"]["ticks"] == 3000
    assert got["status"] == "complete" and got["roles"] and got["roles"][0].startswith("sim")
    assert got["df"][0] == 3000 and got["df_equal"]
    assert got["df_columns"][:8] == ["log_time_us", "tick_time_s", "run_id", "epoch", "tick", "t_s", "base_pose[0]",
                                     "base_pose[1]"]


def test_simulate_writes_a_configuration_dict_as_toml(tmp_path: Path) -> None:
    out = tmp_path / "small"
    got = python(f"""
import json, os
import flexarm_py
r = flexarm_py.simulate({{"scenario": {{"traj_amplitude": [0.05, 0.05, 0.05]}}}}, 3.0, out={str(out)!r},
                        build=os.environ["BUILD"])
print(json.dumps({{"x_des_max": r.channels["FLEXARM_TELEMETRY"]["xc_des"][:, 0].max().item(),
                   "config": r.metrics["configuration"]["config"], "toml": r.info[0]["config_toml"]}}))
""")
    assert (out / "config.toml").read_text() == "[scenario]\ntraj_amplitude = [\n    0.05,\n    0.05,\n    0.05,\n]\n"
    assert got["config"] == str(out / "config.toml") and "traj_amplitude" in got["toml"]
    assert abs(got["x_des_max"] - 2.55) < 1e-12  # x_des = 2.5 + 0.05 cos(2 t): the dict was the run's


def test_simulate_flies_a_scenario_of_the_library_as_the_front_door_does(tmp_path: Path) -> None:
    got = python(f"""
import json, os
import flexarm_py
r = flexarm_py.simulate(duration=3, scenario="stowage", out={str(tmp_path / "api")!r}, build=os.environ["BUILD"])
print(json.dumps({{"digest": r.metrics["log_digest"], "segments": len(r.metrics["maneuver"]["segments"])}}))
""")
    r = subprocess.run([sys.executable, str(FRONT_DOOR), "sim", "--duration", "3", "--scenario", "stowage", "--out",
                        str(tmp_path / "cli")], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    assert got["digest"] == json.loads((tmp_path / "cli" / "metrics.json").read_text())["log_digest"]
    assert got["segments"] == 3


def test_load_run_of_a_sil_run_and_dataframe_without_pandas(tmp_path: Path) -> None:
    out = tmp_path / "lcm"
    r = subprocess.run([sys.executable, str(FRONT_DOOR), "run", "--duration", "3", "--no-report", "--out", str(out)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    got = python(f"""
import json, os, sys
import flexarm_py
r = flexarm_py.load_run({str(out)!r}, build=os.environ["BUILD"])
t = r.channels["FLEXARM_TIMING"]
sys.modules["pandas"] = None  # as if pandas were not installed
try:
    r.dataframe("FLEXARM_SAMPLE")
    error = ""
except ImportError as e:
    error = str(e)
print(json.dumps({{"channels": sorted(r.channels), "log": str(r.log), "timing": list(t["exec_us"].shape),
                   "metrics": r.metrics, "roles": sorted(i["role"].split()[0] for i in r.info), "error": error}}))
""")
    assert {"FLEXARM_TIMING", "FLEXARM_RUN_CONTROL", "FLEXARM_SAMPLE", "FLEXARM_COMMAND"} <= set(got["channels"])
    assert got["log"] == str(out / "run.lcmlog") and got["timing"] == [3000]
    assert got["metrics"] == json.loads((out / "metrics.json").read_text())
    assert set(got["roles"]) == {"firmware", "plant"}
    assert "needs pandas" in got["error"]


def _package_copy(tmp_path: Path) -> Path:
    """The files pyproject.toml packages, copied (a build writes its scratch next to them)."""
    src = tmp_path / "src"
    shutil.copytree(REPO / "tools" / "flexarm_py", src / "tools" / "flexarm_py",
                    ignore=shutil.ignore_patterns("__pycache__"))
    for name in ("pyproject.toml", "README.md", "requirements.txt"):
        shutil.copy(REPO / name, src / name)
    return src


def _pip(*args: str) -> None:
    r = subprocess.run([sys.executable, "-m", "pip", "--disable-pip-version-check", *args], capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]


def test_pyproject_builds_a_wheel_of_the_package(tmp_path: Path) -> None:
    _pip("wheel", "--no-deps", "--no-build-isolation", "--wheel-dir", str(tmp_path / "dist"), str(_package_copy(tmp_path)))
    (wheel,) = (tmp_path / "dist").glob("flexarm_py-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    for module in ("__init__.py", "api.py", "logs/tables.py", "cli.py", "report/__init__.py"):
        assert f"flexarm_py/{module}" in names, module
    metadata = zipfile.ZipFile(wheel).read(next(n for n in names if n.endswith("METADATA"))).decode()
    assert re.search(r"^Name: flexarm[-_]py$", metadata, re.M) and "Requires-Dist: numpy==" in metadata


def test_an_editable_install_imports_the_checkout(tmp_path: Path) -> None:
    src = _package_copy(tmp_path)
    prefix = tmp_path / "prefix"
    _pip("install", "--no-deps", "--no-build-isolation", "--prefix", str(prefix), "-e", str(src))
    (site,) = prefix.glob("lib/python3*/site-packages")
    got = python(f"""
import json, site, sys
# The project venv's own flexarm.pth names its checkout (flexarm_py/dev/bootstrap.py); a venv without it is the case here.
sys.path[:] = [p for p in sys.path if p != {str(REPO / "tools")!r}]
site.addsitedir({str(site)!r})  # as the venv's site-packages would, .pth files included
import flexarm_py, flexarm_py.paths
print(json.dumps({{"file": flexarm_py.__file__, "repo": str(flexarm_py.paths.REPO), "api": callable(flexarm_py.load_run)}}))
""", path="")
    assert got["file"] == str(src / "tools" / "flexarm_py" / "__init__.py")
    assert got["repo"] == str(src) and got["api"]
