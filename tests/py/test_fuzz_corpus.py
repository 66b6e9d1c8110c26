"""The fuzz harnesses' seed corpora (tests/fuzz/corpus/, docs/fuzzing.md) and their checker.

The ctest tests fuzz_seeds.<harness> run each harness's seed checker over its committed corpus
(every seed must still be accepted). Here: that checker really fails on a seed today's code
refuses (one broken copy per harness, the way a format change would break it), the corpora
stay small and free of machine paths, every harness has seeds, and the generator is typed.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace
from typing import Callable, Dict

import pytest

from support.paths import BUILD_DIR, REPO
FUZZ = REPO / "tests" / "fuzz"
CORPUS = FUZZ / "corpus"
HARNESSES = sorted(p.stem[len("harness_"):] for p in FUZZ.glob("harness_*.cpp"))
MAX_SEEDS = 48
MAX_SEED_BYTES = 16 * 1024


def _flip_fingerprint(b: bytes) -> bytes:
    return bytes([b[0] ^ 0xFF]) + b[1:]  # the LCM type hash: another message type


def _unknown_section(b: bytes) -> bytes:
    return b + b"\n[telemetry]\nrate = 1\n"


def _unknown_option(b: bytes) -> bytes:
    return b + b"\0--no-such-option"


def _drop_last_byte(b: bytes) -> bytes:
    return b[:-1]  # msgpack: truncated inside the map


def _bad_crcs(b: bytes) -> bytes:
    # Every frame's E2E CRC (first data byte) flipped: no sample and no command completes.
    out, i = bytearray(b), 1
    while i + 4 <= len(out):
        n = out[i + 3]
        if n > 0 and i + 4 < len(out):
            out[i + 4] ^= 0x5A
        i += 4 + n
    return bytes(out)


BREAK: Dict[str, Callable[[bytes], bytes]] = {
    "lcm_sample": _flip_fingerprint, "lcm_command": _flip_fingerprint, "udp_datagram": _drop_last_byte,
    "can_frames": _bad_crcs, "config": _unknown_section, "cli": _unknown_option,
}


def _checker(harness: str) -> Path:
    exe = BUILD_DIR / "fuzz" / f"fuzz_seeds_{harness}"
    if not exe.exists():
        pytest.fail(f"{exe} not built (tests/fuzz/CMakeLists.txt builds it in every tree)")
    return exe


def test_every_harness_has_seeds_and_a_way_to_break_them() -> None:
    assert HARNESSES == sorted(BREAK), HARNESSES
    for h in HARNESSES:
        seeds = sorted((CORPUS / h).iterdir())
        assert 1 <= len(seeds) <= MAX_SEEDS, (h, len(seeds))
        for s in seeds:
            data = s.read_bytes()
            assert len(data) <= MAX_SEED_BYTES, s  # the empty configuration: the defaults
            assert b"/tmp/" not in data and b"/home/" not in data and b"/work/" not in data, s


@pytest.mark.parametrize("harness", HARNESSES)
def test_checker_accepts_the_corpus(harness: str) -> None:
    r = subprocess.run([str(_checker(harness)), "--accept", str(CORPUS / harness)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    assert f"{len(list((CORPUS / harness).iterdir()))} inputs, 0 not accepted" in r.stdout


@pytest.mark.parametrize("harness", HARNESSES)
def test_checker_fails_on_a_seed_the_code_refuses(harness: str, tmp_path: Path) -> None:
    shutil.copytree(CORPUS / harness, tmp_path / harness)
    victim = sorted((tmp_path / harness).iterdir())[-1]
    victim.write_bytes(BREAK[harness](victim.read_bytes()))
    r = subprocess.run([str(_checker(harness)), "--accept", str(tmp_path / harness)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 1, r.stdout + r.stderr
    assert f"not accepted by today's code: {victim}" in r.stderr
    assert "make_corpus.py" in r.stderr
    # Replaying (regression inputs need not be accepted) only fails on a crash.
    r = subprocess.run([str(_checker(harness)), "--replay", str(tmp_path / harness)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr


def test_checker_refuses_an_empty_directory(tmp_path: Path) -> None:
    r = subprocess.run([str(_checker(HARNESSES[0])), "--accept", str(tmp_path)], capture_output=True, text=True)
    assert r.returncode == 2 and "no inputs" in r.stderr


def test_make_corpus_passes_mypy_strict() -> None:
    r = subprocess.run([sys.executable, "-m", "mypy", "--strict", "--ignore-missing-imports", "--no-error-summary",
                        "--cache-dir", str(BUILD_DIR / "mypy_cache"), str(FUZZ / "make_corpus.py")],
                       cwd=REPO / "tools", capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-2000:]


def test_fuzz_command_has_help_naming_every_harness() -> None:
    r = subprocess.run([sys.executable, str(REPO / "tools" / "flexarm"), "fuzz", "--help"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    for h in HARNESSES:
        assert h in r.stdout, h


def test_fuzz_tree_without_clang_is_reported_skipped(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    sys.path.insert(0, str(REPO / "tools"))
    from flexarm_py.commands import test as cmd_test

    def no_clang() -> str:
        return "clang++ not found (Debian packages clang and libclang-rt-dev)"

    def must_not_build(tree: str) -> Path:
        raise AssertionError(f"built {tree} without clang")

    monkeypatch.setattr(cmd_test, "fuzz_unavailable", no_clang)
    monkeypatch.setattr(cmd_test, "ensure_built", must_not_build)
    r = cmd_test._fuzz_tree(None)
    assert r.skipped and r.ok and r.passed == 0 and r.failed == 0
    assert r.note.startswith("SKIPPED: clang++ not found")
    assert "SKIPPED" in capsys.readouterr().err


@pytest.mark.parametrize("value", ["inf:1", "1e300:1", "1500:100x", "1500", "-1:5", "1500:0", "1500:99999999999"])
def test_firmware_refuses_a_bad_inject_load(value: str) -> None:
    # Found while fuzzing the command line: sscanf took "inf:1" (undefined once turned into
    # nanoseconds) and ignored trailing characters. tests/fuzz/regressions/cli holds the inputs.
    fw = BUILD_DIR / "firmware" / "flexarm_firmware"
    r = subprocess.run([str(fw), "--inject-load", value], capture_output=True, text=True, timeout=30)
    assert r.returncode == 2, (value, r.stderr)
    assert "--inject-load needs US:EVERY" in r.stderr, r.stderr


def _netns_problem() -> str:
    """Why `flexarm run` could not make its private network namespace here ("": it can)."""
    if shutil.which("unshare") is None or shutil.which("ip") is None:
        return "`unshare` or `ip` not installed"
    cmd = ["unshare", "-n"] if os.geteuid() == 0 else ["unshare", "-rn"]  # as runs/sil.py netns_prefix
    r = subprocess.run([*cmd, "true"], capture_output=True, text=True, timeout=20)
    return "" if r.returncode == 0 else f"`{' '.join(cmd)}` failed: {r.stderr.strip()}"


def _tree(root: Path) -> Dict[str, bytes]:
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def _differing(a: Dict[str, bytes], b: Dict[str, bytes]) -> list[str]:
    return sorted(k for k in a.keys() | b.keys() if a.get(k) != b.get(k))


def test_make_corpus_is_deterministic_and_reproduces_the_committed_corpus(tmp_path: Path) -> None:
    """docs/fuzzing.md: make_corpus.py writes the same bytes on every run (fixed run ids, so the
    same run ids, RunTokens and CRCs), so run in place it leaves the committed seeds as they are."""
    problem = _netns_problem()
    if problem:
        pytest.skip(f"no private network namespace here: {problem}")
    outs = []
    for i in range(2):
        out = tmp_path / f"corpus{i}"
        r = subprocess.run([sys.executable, str(FUZZ / "make_corpus.py"), "--build", str(BUILD_DIR), "--out", str(out)],
                           cwd=REPO, capture_output=True, text=True, timeout=900)
        assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-4000:]
        outs.append(_tree(out))
    assert outs[0], "make_corpus.py wrote nothing"
    assert sorted({k.split("/")[0] for k in outs[0]}) == HARNESSES
    assert _differing(outs[0], outs[1]) == [], "two runs of make_corpus.py differ"
    assert _differing(outs[0], _tree(CORPUS)) == [], \
        "make_corpus.py does not reproduce tests/fuzz/corpus: regenerate it (docs/fuzzing.md) and commit"


def test_retransmitted_copies_leave_the_can_seeds_as_they_are() -> None:
    """A loaded machine makes a lockstep CAN run retransmit (SYNC k again, TICK_DONE k again, the
    same bytes): the seed windows are those of the run without the copies (ci: fd-tick1069 once,
    fd-tick1070 else)."""
    sys.path.insert(0, str(FUZZ))
    try:
        import make_corpus
    finally:
        sys.path.remove(str(FUZZ))
    SYNC, STATE, DONE = 0x080, 0x181, 0x0F0

    def frame(tick: int, can_id: int, byte: int) -> SimpleNamespace:
        return SimpleNamespace(tick=tick, id=can_id, data=bytes([byte, tick & 0xFF]) + bytes(62), len=2, fd=1, brs=1)

    clean = [frame(k, i, b) for k in range(40) for i, b in ((SYNC, 1), (STATE, 2), (DONE, 3))]
    copies = list(clean)
    copies.insert(3 * 5 + 2, frame(5, SYNC, 1))   # SYNC 5 again before TICK_DONE 5
    copies.insert(3 * 9 + 4, frame(9, DONE, 3))   # TICK_DONE 9 again after it
    assert make_corpus.without_copies(copies) == clean
    assert make_corpus.without_copies(clean) == clean
    windows = make_corpus._can_windows(make_corpus.without_copies(copies), "fd", SYNC, 8)
    assert windows == make_corpus._can_windows(clean, "fd", SYNC, 8) and len(windows) == 8


@pytest.mark.parametrize("value", ["0", "-5", str(2 ** 63)])
def test_run_refuses_a_run_id_out_of_range(value: str) -> None:
    """`flexarm run --run-id` (what make_corpus.py fixes the runs' identity with): 1..2^63-1, else
    a bad argument (exit 2), before anything runs."""
    r = subprocess.run([sys.executable, str(REPO / "tools" / "flexarm"), "run", "--run-id", value, "--duration", "1"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and f"--run-id {value}: must be in 1..{2 ** 63 - 1}" in r.stderr, r.stderr
