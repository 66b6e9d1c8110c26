"""`flexarm view RUN`: a run in Foxglove (report/scene.py): written as an MCAP recording, or
served to the Foxglove app over its WebSocket protocol (foxglove-sdk's server), played back."""

from __future__ import annotations

import argparse
from pathlib import Path

_DESCRIPTION = """\
Show a run directory (`tools/flexarm run`, `sim`, a campaign's `rerun`) in Foxglove: the arm in
3D (its scene in Foxglove's schemas: /arm/tf frame transforms, /arm/scene the base, links 1-2,
link 3's deflected shape (the deflection times a stated exaggeration), the payload, the desired
path and the payload's path so far, the mode), every channel of its log as a time series under
its LCM name (FLEXARM_SAMPLE, FLEXARM_TRUTH, ...; CAN runs FLEXARM_CAN/<FRAME>), mode changes and
injected faults on /arm/events and the requirements' verdicts on /arm/requirements (Log panel).

  --out FILE.mcap  write the recording (the same file as `tools/flexarm export RUN --mcap`);
                   open it in Foxglove: File > Open local file
  (no --out)       serve it on ws://HOST:PORT (Foxglove: Open connection > Foxglove WebSocket),
                   played back at --speed times real time once the first client subscribes
                   (--no-wait: at once), then exit

Exit 0; 2 when RUN is not a run directory, its log cannot be read or the port is taken; 6 when
interrupted; 7 when the file cannot be written."""


def register(subparsers: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    p = subparsers.add_parser("view", help="a run in Foxglove: the arm in 3D, every channel, events, verdicts",
                              description=_DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dir", type=Path, metavar="RUN", help="a run directory written by `run` or `sim`")
    p.add_argument("--out", type=Path, metavar="FILE.mcap", help="write the recording instead of serving it")
    p.add_argument("--host", default="127.0.0.1", help="address to serve on (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=8765, help="port to serve on (default 8765, Foxglove's; 0: any free)")
    p.add_argument("--speed", type=float, default=1.0, help="playback speed, times real time (default 1)")
    p.add_argument("--no-wait", action="store_true", help="play at once, not when the first client subscribes")
    p.add_argument("--build", type=Path, metavar="DIR", help="build tree with the LCM types (default build/release)")
    p.set_defaults(func=run, needs_venv=True)


def run(args: argparse.Namespace) -> int:
    from ..errors import FlexarmError
    from ..exit_codes import BAD_CONFIGURATION
    from ..logs.lcmlog import TRUTH
    from ..logs.tables import LOG_TIME, read_tables, run_log
    from ..paths import build_dir
    from ..report.scene import run_scene

    if args.out is not None and args.out.suffix != ".mcap":
        raise FlexarmError(f"--out {args.out}: the file name must end in .mcap", BAD_CONFIGURATION)
    if not 0 < args.speed <= 1e4:
        raise FlexarmError("--speed must be in (0, 1e4]", BAD_CONFIGURATION)
    if not 0 <= args.port <= 65535:
        raise FlexarmError("--port must be in [0, 65535]", BAD_CONFIGURATION)
    log = run_log(args.run_dir)
    build = args.build or build_dir("release")
    tables = read_tables(log, build)
    truth = tables.tables.get(TRUTH)
    scene = run_scene(log, args.run_dir, build, truth.columns[LOG_TIME] if truth is not None else None)
    if not scene:
        raise FlexarmError(f"{args.run_dir}: its log has no truth channel: nothing to draw", BAD_CONFIGURATION)
    if args.out is not None:
        from ..logs.exporters import write_mcap
        from .export import _metadata
        counts = write_mcap(tables.tables.values(), args.out, _metadata(args.run_dir), scene)
        print(f"view: {args.out}: {len(counts)} channels, {sum(counts.values())} messages; open it in Foxglove "
              "(File > Open local file): the 3D panel shows /arm/scene, the Log panel /arm/events")
        return 0
    from ..view.serve import serve
    assert truth is not None  # a scene has a truth channel
    clock = (truth.columns[LOG_TIME] * 1000, truth.columns["t_s"])
    return serve(tables.tables.values(), scene, clock, args.host, args.port, args.speed, wait=not args.no_wait)
