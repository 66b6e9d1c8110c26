"""The Java types that lcm-spy uses decode what the Python (and C++) side encodes: same
fingerprints, same fields. Skipped where no JDK is installed (the build then has no jar)."""

from __future__ import annotations

import importlib
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from support.paths import BUILD_DIR
JAR = BUILD_DIR / "flexarm_lcmtypes.jar"

CHECK = """
import java.io.*;
public class Check {
  public static void main(String[] a) throws Exception {
    byte[] b = java.nio.file.Files.readAllBytes(java.nio.file.Paths.get(a[0]));
    flexarm.sensor_sample_t m = new flexarm.sensor_sample_t(new DataInputStream(new ByteArrayInputStream(b)));
    System.out.println(m.tick + " " + m.joint_angle[2] + " " + m.grip_force_N);
  }
}
"""


@pytest.mark.skipif(not JAR.exists() or shutil.which("java") is None, reason="no JDK: Java LCM types not built")
def test_java_types_decode_python_encoded_sample(tmp_path: Path) -> None:
    sys.path.insert(0, str(BUILD_DIR / "lcm_gen" / "python"))
    flexarm = importlib.import_module("flexarm")
    m = flexarm.sensor_sample_t()
    m.tick = 123456789012
    m.joint_angle = [0.0, 0.0, -1.1745815163403357]
    m.grip_force_N = 9.995197654970973
    (tmp_path / "sample.bin").write_bytes(m.encode())
    (tmp_path / "Check.java").write_text(CHECK)
    lcm_jar = next(Path(p) for p in sys.path if (Path(p) / "share" / "java" / "lcm.jar").exists()) \
        / "share" / "java" / "lcm.jar"
    r = subprocess.run(["java", "-cp", f"{lcm_jar}:{JAR}", str(tmp_path / "Check.java"), str(tmp_path / "sample.bin")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    tick, angle, force = r.stdout.split()
    assert int(tick) == 123456789012
    assert float(angle) == -1.1745815163403357 and float(force) == 9.995197654970973
