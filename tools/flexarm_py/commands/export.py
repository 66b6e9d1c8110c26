"""`flexarm export`: a run directory's LCM log as an MCAP file (Foxglove, PlotJuggler) and / or
CSV files (PlotJuggler, spreadsheets); the tables are logs/tables.py's, the formats logs/exporters.py's."""

from __future__ import annotations

import argparse
from pathlib import Path

_DESCRIPTION = """\
Write the LCM log of a run directory (RUN/run.lcmlog of `tools/flexarm run`, RUN/sim.lcmlog of
`tools/flexarm sim`; after a restarted plant the log metrics.json names) as

  --mcap OUT.mcap  one MCAP channel per LCM channel (truth, samples, commands, telemetry, timing,
                   mode events, run info, run control; CAN runs: the raw frames on FLEXARM_CAN and
                   one channel per DBC frame, FLEXARM_CAN/<FRAME>, with its signals by name),
                   JSON messages with a JSON schema per channel named after the LCM type; and the
                   arm's scene in Foxglove's schemas (protobuf): /arm/tf (foxglove.FrameTransforms),
                   /arm/scene (foxglove.SceneUpdate: base, links, link 3's deflected shape, payload,
                   paths, mode), /arm/events and /arm/requirements (foxglove.Log); open it in
                   Foxglove (File > Open local file; its 3D panel shows the arm) or PlotJuggler;
  --csv DIR        one CSV file per channel (DIR/<channel>.csv, FLEXARM_CAN/<FRAME> as
                   FLEXARM_CAN.<FRAME>.csv), a header row of the field names, arrays as name[0],
                   name[1], ...; DIR must be new or empty.

Every message keeps every field of its LCM type by name, plus log_time_us (the event's time in
the log) and, where it has a tick, tick_time_s = tick / rate (the deterministic time). Telemetry
and timing batches are one message (one row) per control cycle they carry. Prints the messages
written per channel. Exit 2 when RUN is not a run directory or its log is not an LCM log, 7 when
an output cannot be written."""


def register(subparsers: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    p = subparsers.add_parser("export", help="a run's log as MCAP (Foxglove, PlotJuggler) and / or CSV files",
                              description=_DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dir", type=Path, metavar="RUN", help="a run directory written by `run` or `sim`")
    p.add_argument("--mcap", type=Path, metavar="OUT.mcap", help="MCAP file to write")
    p.add_argument("--csv", type=Path, metavar="DIR", help="directory of CSV files to write (new or empty)")
    p.add_argument("--build", type=Path, metavar="DIR",
                   help="build tree with the generated LCM types (default build/release)")
    p.set_defaults(func=run, needs_venv=True)


def _check_outputs(args: argparse.Namespace) -> None:
    from ..errors import FlexarmError
    from ..exit_codes import BAD_CONFIGURATION, IO
    from ..runs.directory import check_fresh

    if args.mcap is not None:
        if args.mcap.suffix != ".mcap":
            raise FlexarmError(f"--mcap {args.mcap}: the file name must end in .mcap", BAD_CONFIGURATION)
        if args.mcap.is_dir():
            raise FlexarmError(f"--mcap {args.mcap}: is a directory", BAD_CONFIGURATION)
    if args.csv is not None:
        check_fresh(args.csv, "--csv")
    for d in [x for x in (args.mcap.parent if args.mcap else None, args.csv) if x is not None]:
        try:
            d.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise FlexarmError(f"{d}: cannot create the directory: {e.strerror or e}", IO) from e


def _metadata(run_dir: Path) -> dict[str, str]:
    out: dict[str, str] = {}
    for name in ("metrics.json", "status.json"):
        try:
            out[name] = (run_dir / name).read_text()
        except OSError:
            continue  # a run that did not complete has no metrics.json
    return out


def run(args: argparse.Namespace) -> int:
    from ..errors import FlexarmError
    from ..exit_codes import BAD_CONFIGURATION
    from ..logs.exporters import csv_name, write_csv, write_mcap
    from ..logs.tables import read_tables, run_log
    from ..paths import build_dir

    if args.mcap is None and args.csv is None:
        raise FlexarmError("export: give --mcap OUT.mcap, --csv DIR or both", BAD_CONFIGURATION)
    log = run_log(args.run_dir)
    _check_outputs(args)
    tables = read_tables(log, args.build or build_dir("release"))
    for topic, t in tables.tables.items():
        batched = f" ({t.events} events)" if t.events != t.rows else ""
        print(f"{topic:<28} {t.schema:<34} {t.rows:8d} messages{batched}")
    for ch, n in tables.undecodable.items():
        print(f"{ch:<28} {'(no LCM type of this build)':<34} {n:8d} events skipped")
    if tables.can_undecoded:
        print(f"{'FLEXARM_CAN':<28} {'(no DBC frame)':<34} {tables.can_undecoded:8d} frames not decoded")
    if args.mcap is not None:
        from ..logs.lcmlog import TRUTH
        from ..logs.tables import LOG_TIME
        from ..report.scene import run_scene
        truth = tables.tables.get(TRUTH)
        scene = run_scene(log, args.run_dir, args.build or build_dir("release"),
                          truth.columns[LOG_TIME] if truth is not None else None)
        counts = write_mcap(tables.tables.values(), args.mcap, _metadata(args.run_dir), scene)
        print(f"mcap: {args.mcap}: {len(counts)} channels, {sum(counts.values())} messages"
              + (f", the arm's scene in Foxglove's schemas on {', '.join(sorted({e.topic for e in scene}))}"
                 if scene else ", no scene (the log has no truth channel)"))
    if args.csv is not None:
        counts = write_csv(tables.tables.values(), args.csv)
        print(f"csv: {args.csv}: {len(counts)} files ({', '.join(csv_name(t) for t in counts)})")
    return 0
