"""`tools/flexarm fmu`'s work: the four FMUs of a configuration, each a zip of the model
description (written by flexarm_fmu_describe from the units' own variable tables), the shared
library built by CMake (tools/fmu), and resources/ carrying the resolved configuration."""

from __future__ import annotations

import json
import shutil
import subprocess
import tempfile
import zipfile
from pathlib import Path
from typing import Any, Optional

from ..errors import FlexarmError
from ..runs.config import RunConfig, config_text, label

UNITS = ("plant", "controller")
# The platform folders of the standard: FMI 3.0 `<arch>-<os>`, FMI 2.0 `linux64`.
PLATFORM = {2: "linux64", 3: "x86_64-linux"}
DESCRIBE = Path("fmu") / "flexarm_fmu_describe"


def model_identifier(unit: str) -> str:
    return f"flexarm_{unit}"


def library(build: Path, version: int, unit: str) -> Path:
    return build / "fmu" / f"fmi{version}" / f"{model_identifier(unit)}.so"


def fmu_path(out: Path, version: int, unit: str) -> Path:
    return out / f"fmi{version}" / f"{model_identifier(unit)}.fmu"


def write_resources(rc: RunConfig, into: Path, design_hash: str, git_commit: str) -> None:
    """resources/: config.toml (the text the programs read; empty: the built-in paper defaults),
    avsc_gain.json when the design is not the compiled-in one, flexarm_fmu.json saying which
    configuration this is."""
    into.mkdir(parents=True, exist_ok=True)
    (into / "config.toml").write_text(config_text(rc))
    if rc.gain_table is not None:
        (into / "avsc_gain.json").write_text(json.dumps(rc.gain_table, indent=2) + "\n")
    info: dict[str, Any] = {"configuration": label(rc), "overrides": list(rc.overrides),
                            "avsc_design_hash": design_hash,
                            "avsc_gain": "avsc_gain.json" if rc.gain_table is not None else "compiled in",
                            "git_commit": git_commit}
    (into / "flexarm_fmu.json").write_text(json.dumps(info, indent=2) + "\n")


def describe(build: Path, unit: str, version: int, resources: Path, out: Path, text_version: str,
             markdown: bool = False) -> None:
    argv = [str(build / DESCRIBE), "--unit", unit, "--fmi", str(version), "--resources", str(resources),
            "--out", str(out), "--version", text_version] + (["--markdown"] if markdown else [])
    r = subprocess.run(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if r.returncode != 0:
        from ..exit_codes import BAD_CONFIGURATION
        raise FlexarmError(f"the {unit} FMU refuses the configuration: {r.stdout.strip()}", BAD_CONFIGURATION)


def build_fmus(build: Path, rc: RunConfig, out: Path, text_version: str, git_commit: str,
               progress: Optional[Any] = None) -> list[Path]:
    """The four FMUs into out/fmi{2,3}/; the paths written."""
    written = []
    with tempfile.TemporaryDirectory(prefix="flexarm-fmu-") as tmp:
        for version in (3, 2):
            for unit in UNITS:
                lib = library(build, version, unit)
                if not lib.is_file():
                    raise FlexarmError(f"{lib}: not built (the FMI headers come with the venv's FMPy; rebuild)")
                stage = Path(tmp) / f"fmi{version}-{unit}"
                write_resources(rc, stage / "resources", rc.design_hash, git_commit)
                describe(build, unit, version, stage / "resources", stage / "modelDescription.xml", text_version)
                bin_dir = stage / "binaries" / PLATFORM[version]
                bin_dir.mkdir(parents=True)
                shutil.copy2(lib, bin_dir / lib.name)
                target = fmu_path(out, version, unit)
                target.parent.mkdir(parents=True, exist_ok=True)
                partial = target.with_suffix(".fmu.partial")
                with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as z:
                    for f in sorted(stage.rglob("*")):
                        if f.is_file():
                            z.write(f, f.relative_to(stage).as_posix())
                partial.replace(target)
                written.append(target)
                if progress is not None:
                    progress(target)
    return written
