#!/usr/bin/env python3
"""Regenerate the fuzz harnesses' seed corpora (tests/fuzz/corpus/<harness>/) from real runs.

    .venv/bin/python tests/fuzz/make_corpus.py [--build build/release] [--keep DIR] [--out DIR]

Runs, each for 2.5 s and in a temporary directory (kept with --keep): the in-process loop
(`flexarm sim`), the SIL over LCM (`flexarm run`), over CAN FD and over classical CAN
(`flexarm run --transport can`), then writes, replacing what was there:

- lcm_sample: FLEXARM_SAMPLE payloads of the sim log, as the firmware receives them;
- lcm_command: FLEXARM_COMMAND payloads of the sim log and FLEXARM_RUN_CONTROL payloads of
  the LCM run's log (what the plant and the firmware receive);
- udp_datagram: frames of the CAN runs (FLEXARM_CAN) packed by python-can's own
  udp_multicast `pack_message`, one per frame kind and profile;
- can_frames: two consecutive ticks of a CAN run's traffic from a SYNC on (valid E2E CRCs and
  counters), in the harness's input format (harness_can_frames.cpp);
- config: config/paper.toml, the runs' configurations and small valid variants;
- cli: the command lines the runs gave the firmware and the plant (sil_spec.json), their
  file names reduced to base names (no machine's paths in the corpus).

Every seed must be accepted by today's code: the test fuzz_seeds.<harness> checks it, so a
change of a message format (e.g. a new header field) fails there until this is re-run.

The output is deterministic for given code and configuration: the runs are lockstep, and each
has a fixed run id (`flexarm run --run-id`, derived from CORPUS_SEED and the run's name), so
the run ids in the messages and the CAN RunToken (and the E2E CRCs over it) are the same on
every regeneration; the processes' boot epochs (drawn at random at each boot) in the run
control seeds are replaced by fixed ones, and the git commit in the command lines is a fixed
one. Run twice, it writes
the same bytes (tests/py/test_fuzz_corpus.py checks it). --out writes the corpus elsewhere
(default: tests/fuzz/corpus, in place).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any, Dict, Iterator, List, Sequence, Set, Tuple

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tools"))

from flexarm_py.can import dbc as can_dbc  # noqa: E402
from flexarm_py.lcm_gen import lcm_types  # noqa: E402
from flexarm_py.logs.lcmlog import CAN, COMMAND, SAMPLE  # noqa: E402

CORPUS = REPO / "tests" / "fuzz" / "corpus"
FLEXARM = REPO / "tools" / "flexarm"
RUN_CONTROL = "FLEXARM_RUN_CONTROL"
# Ticks of the runs whose messages become seeds (spread over the transient and the hold).
SEED_TICKS = (0, 1, 2, 3, 10, 50, 100, 333, 750, 1000, 1800, 2499)
CAN_WINDOW_TICKS = 2
CORPUS_SEED = 19  # the runs' ids derive from it (_run_id)
RUN_SECONDS = "2.5"  # the shortest run the tools take (their metrics window starts at 2 s)
CLASSIC_CONFIG = """[scenario]
rate_hz = 250.0

[transport]
kind = "can"

[transport.can]
profile = "classic"
"""
CONFIG_VARIANTS: Dict[str, str] = {
    "empty.toml": "",
    "scenario.toml": "[scenario]\nrate_hz = 1000.0\n",
    "can.toml": "[transport]\nkind = \"can\"\n",
    "classic.toml": CLASSIC_CONFIG,
}


def _run(args: Sequence[str]) -> None:
    print("+ " + " ".join(args), flush=True)
    subprocess.run([sys.executable, str(FLEXARM), *args], check=True, cwd=REPO)


def _events(log: Path, channel: str) -> Iterator[bytes]:
    import lcm

    for ev in lcm.EventLog(str(log), "r"):
        if ev.channel == channel:
            yield bytes(ev.data)


def _run_id(name: str) -> str:
    """The fixed run id of the corpus run `name`: 63 bits of SHA-256(CORPUS_SEED, name), never 0."""
    digest = hashlib.sha256(f"flexarm-corpus {CORPUS_SEED} {name}".encode()).digest()
    return str(int.from_bytes(digest[:8], "big") & 0x7FFF_FFFF_FFFF_FFFF or 1)


_EPOCHS: Dict[int, int] = {}


def _epoch(drawn: int) -> int:
    """A fixed boot epoch for the one a process drew at random (new_boot_epoch): 1, 2, ... in
    the order the epochs first appear, so the senders stay told apart."""
    return _EPOCHS.setdefault(drawn, len(_EPOCHS) + 1)


def _write(corpus: Path, harness: str, files: Dict[str, bytes]) -> None:
    out = corpus / harness
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    for name, data in sorted(files.items()):
        (out / name).write_bytes(data)
    print(f"{harness}: {len(files)} seeds in {out}")


def _by_tick(payloads: Iterator[bytes], decode: Any) -> Dict[int, bytes]:
    found: Dict[int, bytes] = {}
    for data in payloads:
        tick = int(decode(data).tick)
        if tick in SEED_TICKS and tick not in found:
            found[tick] = data
    return found


def _frames(log: Path, types: Any) -> List[Any]:
    """The CAN frames of a run from its first SYNC on, in the order the plant saw them."""
    return without_copies([f for f in (types.can_frame_t.decode(d) for d in _events(log, CAN)) if f.tick >= 0])


def without_copies(frames: List[Any]) -> List[Any]:
    """The frames without the retransmitted copies (a SYNC again, TICK_DONE again: the same bytes
    in the same tick), which a loaded machine adds where a peer was slow (docs/sil.md,
    "Retransmission"), so that the seeds do not depend on the machine's load."""
    seen: Set[Tuple[int, int, bytes]] = set()
    out: List[Any] = []
    for f in frames:
        key = (f.tick, f.id, _frame_bytes(f))
        if key not in seen:
            seen.add(key)
            out.append(f)
    return out


def _frame_bytes(f: Any) -> bytes:
    return bytes(f.data[:f.len])


def _datagrams(frames: List[Any], profile: str) -> Dict[str, bytes]:
    import can
    from can.interfaces.udp_multicast.utils import pack_message

    out: Dict[str, bytes] = {}
    for f in frames:
        name = f"{profile}-{f.id:03x}"
        if name in out:
            continue
        msg = can.Message(timestamp=1.0 + f.tick * 1e-3, arbitration_id=f.id, is_extended_id=bool(f.extended),
                          is_fd=bool(f.fd), bitrate_switch=bool(f.brs), data=_frame_bytes(f))
        out[name] = pack_message(msg)
    return out


def _can_windows(frames: List[Any], profile: str, sync_id: int, count: int) -> Dict[str, bytes]:
    """Windows of CAN_WINDOW_TICKS ticks of traffic, each from a SYNC on, spread over the run."""
    syncs = [i for i, f in enumerate(frames) if f.id == sync_id]
    if len(syncs) <= CAN_WINDOW_TICKS:
        raise SystemExit(f"{profile}: only {len(syncs)} SYNC frames in the run")
    starts = sorted({syncs[(len(syncs) - CAN_WINDOW_TICKS - 1) * i // max(count - 1, 1)] for i in range(count)})
    out: Dict[str, bytes] = {}
    for start in starts:
        end = syncs[syncs.index(start) + CAN_WINDOW_TICKS]
        blob = bytearray([1 if profile == "classic" else 0])
        for f in frames[start:end]:
            flags = (1 if f.fd else 0) | (2 if f.brs else 0)
            blob += bytes([f.id & 0xFF, (f.id >> 8) & 0xFF, flags, f.len]) + _frame_bytes(f)
        out[f"{profile}-tick{frames[start].tick:04d}"] = bytes(blob)
    return out


def _command_lines(spec: Path, tag: str) -> Dict[str, bytes]:
    """The programs' arguments: paths reduced to base names, the commit to a fixed one."""
    def clean(prev: str, arg: str) -> str:
        if prev == "--git-commit":
            return "0" * 40
        return Path(arg).name if arg.startswith("/") else arg

    argv = json.loads(spec.read_text())
    out: Dict[str, bytes] = {}
    for program, selector in (("firmware", 0), ("plant", 1)):
        given = argv[program][1:]
        args = [clean(prev, a) for prev, a in zip(["", *given], given)]
        out[f"{tag}-{program}"] = bytes([selector]) + "\0".join(args).encode()
    return out


def _runs(tmp: Path) -> Tuple[Path, Path, Path, Path]:
    sim, lcm_run, fd_run, classic_run = tmp / "sim", tmp / "lcm", tmp / "can-fd", tmp / "can-classic"
    (tmp / "classic.toml").write_text(CLASSIC_CONFIG)
    _run(["sim", "--duration", RUN_SECONDS, "--out", str(sim)])
    _run(["run", "--duration", RUN_SECONDS, "--run-id", _run_id("lcm"), "--no-report", "--out", str(lcm_run)])
    _run(["run", "--transport", "can", "--duration", RUN_SECONDS, "--run-id", _run_id("can-fd"), "--no-report",
          "--out", str(fd_run)])
    _run(["run", "--transport", "can", "--duration", RUN_SECONDS, "--config", str(tmp / "classic.toml"),
          "--run-id", _run_id("can-classic"), "--no-report", "--out", str(classic_run)])
    return sim, lcm_run, fd_run, classic_run


def make(build: Path, tmp: Path, corpus: Path = CORPUS) -> None:
    types = lcm_types(build)
    sim, lcm_run, fd_run, classic_run = _runs(tmp)

    samples = _by_tick(_events(sim / "sim.lcmlog", SAMPLE), types.sensor_sample_t.decode)
    _write(corpus, "lcm_sample", {f"sample-tick{t:04d}": d for t, d in samples.items()})

    commands = _by_tick(_events(sim / "sim.lcmlog", COMMAND), types.actuator_cmd_t.decode)
    seeds = {f"command-tick{t:04d}": d for t, d in commands.items()}
    for data in _events(lcm_run / "run.lcmlog", RUN_CONTROL):
        m = types.run_control_t.decode(data)
        # Each process draws its boot epoch at random (a restart is a new one): a fixed one.
        m.epoch = _epoch(m.epoch)
        if m.command == types.run_control_t.CMD_HEARTBEAT:
            # How many heartbeats went before the log began depends on wall time: seq 0.
            m.seq = 0
        seeds.setdefault(f"run-control-cmd{m.command}", bytes(m.encode()))
    _write(corpus, "lcm_command", seeds)

    fd_frames, classic_frames = _frames(fd_run / "run.lcmlog", types), _frames(classic_run / "run.lcmlog", types)
    _write(corpus, "udp_datagram", {**_datagrams(fd_frames, "fd"), **_datagrams(classic_frames, "classic")})

    sync_fd = can_dbc.load("fd").get_message_by_name("SYNC").frame_id
    sync_classic = can_dbc.load("classic").get_message_by_name("SYNC").frame_id
    _write(corpus, "can_frames", {**_can_windows(fd_frames, "fd", sync_fd, 8),
                          **_can_windows(classic_frames, "classic", sync_classic, 4)})

    configs = {name: text.encode() for name, text in CONFIG_VARIANTS.items()}
    configs["paper.toml"] = (REPO / "config" / "paper.toml").read_bytes()
    _write(corpus, "config", configs)

    cli: Dict[str, bytes] = {}
    for run_dir, tag in ((lcm_run, "lcm"), (fd_run, "can-fd"), (classic_run, "can-classic")):
        cli.update(_command_lines(run_dir / "sil_spec.json", tag))
    _write(corpus, "cli", cli)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0] if __doc__ else None)
    p.add_argument("--build", type=Path, default=REPO / "build" / "release",
                   help="build tree whose generated LCM types decode the logs (default build/release)")
    p.add_argument("--keep", type=Path, help="run directory to keep (default: a temporary one)")
    p.add_argument("--out", type=Path, default=CORPUS,
                   help="where the corpora go, one folder per harness (default tests/fuzz/corpus)")
    args = p.parse_args()
    if args.keep is not None:
        args.keep.mkdir(parents=True, exist_ok=True)
        make(args.build.resolve(), args.keep.resolve(), args.out.resolve())
    else:
        with tempfile.TemporaryDirectory() as tmp:
            make(args.build.resolve(), Path(tmp), args.out.resolve())
    return 0


if __name__ == "__main__":
    sys.exit(main())
