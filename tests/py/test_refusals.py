"""Every front-door command's refusal paths end with the exit code the table gives (README "Exit
codes", docs/sil.md): 2 for bad configuration, arguments or usage (nothing ran, no output
written), 7 for an output path that cannot be written; each with flexarm's one-line message
naming what is wrong, never a traceback."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from support.paths import FRONT_DOOR, REPO
PAPER_MC = "config/dispersions/paper-mc.toml"

# (argv, exit code, a fragment of the message). {tmp}: a scratch directory; {bad}: a file that is
# not TOML; {full}: a non-empty directory; {none}: a path that does not exist.
CASES: list[tuple[list[str], int, str]] = [
    (["no-such-command"], 2, "invalid choice"),
    (["run", "--duration", "0.19"], 2, "--duration must be in"),
    (["run", "--duration", "x"], 2, "invalid float value"),
    (["run", "--controller", "pid"], 2, "invalid choice"),
    (["run", "--config", "{none}"], 2, "no such configuration file"),
    (["run", "--config", "{bad}"], 2, "not valid TOML"),
    (["run", "--set", "plant.no_such_key=1"], 2, "plant.no_such_key"),
    (["run", "--peer-timeout", "-1", "--out", "{tmp}/r"], 2, "--peer-timeout must be positive"),
    (["run", "--out", "{full}"], 2, "not empty"),
    (["run", "--requirements", "{bad}"], 2, "not valid TOML"),
    (["sim", "--duration", "1"], 2, "--out"),
    (["sim", "--compare", "--controller", "smc", "--out", "{tmp}/s"], 2, "--compare runs its four cases"),
    (["sim", "--out", "/proc/flexarm-cannot-write/x"], 7, "/proc/flexarm-cannot-write"),
    (["compare", "--transport", "lcm", "--duration", "10"], 2, "--out"),
    (["compare", "--configs", "{bad}", "--config", "{bad}", "--out", "{tmp}/c"], 2, "--configs compares"),
    (["gains", "--config", "{none}", "--out", "{tmp}/g.json"], 2, "no such configuration file"),
    (["plant", "--commands", "{none}", "--duration", "1", "--out", "{tmp}/p.csv"], 2, "no such"),
    (["replay", "{none}"], 2, "{none}"),
    (["export", "{none}", "--mcap", "{tmp}/x.mcap"], 2, "not a run directory"),
    (["campaign", "run", "--runs", "0", "--dispersions", PAPER_MC, "--out", "{tmp}/mc"], 2, "--runs must be"),
    (["campaign", "run", "--runs", "2", "--dispersions", "{none}", "--out", "{tmp}/mc"], 2, "no such file"),
    (["campaign", "run", "--runs", "2", "--dispersions", "{bad}", "--out", "{tmp}/mc"], 2, "not valid TOML"),
    (["campaign", "run", "--runs", "2", "--dispersions", PAPER_MC, "--out", "{tmp}/mc", "--workers", "0"], 2,
     "--workers must be >= 1"),
    (["campaign", "resume", "{none}"], 2, "not a campaign directory"),
    (["campaign", "report", "{none}"], 2, "{none}"),
    (["campaign", "rerun", "{none}", "1", "--out", "{tmp}/rr"], 2, "not a campaign directory"),
    (["pil", "replay", "{none}"], 2, "{none}"),
    (["can", "decode", "{none}"], 2, "{none}"),
    (["netns", "down", "flexarm-no-such-ns"], 2, "does not exist"),
    (["run", "--netns", "flexarm-no-such-ns", "--duration", "1"], 2, "does not exist"),
    (["lcm", "spy", "--netns", "flexarm-no-such-ns"], 2, "does not exist"),
    (["fuzz", "no_such_target", "--time", "1"], 2, "no_such_target"),
    (["bench", "--repetitions", "0"], 2, "--repetitions must be >= 1"),
]


@pytest.mark.parametrize("argv,code,why", CASES, ids=lambda v: " ".join(v) if isinstance(v, list) else str(v))
def test_a_refusal_ends_with_the_tables_exit_code(tmp_path: Path, argv: list[str], code: int, why: str) -> None:
    full = tmp_path / "full"
    full.mkdir()
    (full / "x").write_text("x")
    bad = tmp_path / "bad.toml"
    bad.write_text("[not toml\n")
    fill = {"{tmp}": str(tmp_path), "{bad}": str(bad), "{full}": str(full), "{none}": str(tmp_path / "none")}

    def sub(s: str) -> str:
        for k, v in fill.items():
            s = s.replace(k, v)
        return s

    r = subprocess.run([sys.executable, str(FRONT_DOOR), *map(sub, argv)], capture_output=True, text=True, timeout=600,
                       cwd=REPO)
    assert r.returncode == code, f"exit {r.returncode}, the table says {code}: {r.stderr[-2000:]}"
    assert sub(why) in r.stderr, r.stderr[-2000:]
    assert "Traceback" not in r.stderr, r.stderr[-3000:]
    assert not (tmp_path / "mc").exists() and not (tmp_path / "r").exists()
