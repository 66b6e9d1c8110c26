"""`flexarm fmu`: the plant and the flight controller as FMI 2.0 and 3.0 Co-Simulation FMUs of
a configuration (docs/fmi.md)."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..runs.options import add_config

_DESCRIPTION = """\
Build the FMUs of the configuration (default: the paper scenario, --config and --set as for
`run` and `sim`): the plant and the flight controller, each for FMI 3.0 and FMI 2.0
Co-Simulation, x86-64 Linux. The shared libraries are built by CMake from the programs' own
sources (build/release/fmu); each FMU carries the resolved configuration in resources/ and
says which it is (its instantiation token, resources/flexarm_fmu.json). docs/fmi.md: the
variables, the stepping rule (controller then plant, one control period per step), imports
into Simulink, OpenModelica, Dymola and FMPy."""

_EPILOG = """\
Writes:
  DIR/fmi3/flexarm_plant.fmu   DIR/fmi3/flexarm_controller.fmu   (binaries/x86_64-linux)
  DIR/fmi2/flexarm_plant.fmu   DIR/fmi2/flexarm_controller.fmu   (binaries/linux64)
  DIR/fmu.json                 {"fmus", "configuration", "avsc_design_hash", "version"}
Exit 0; 2 for a configuration the programs or the FMUs refuse (nothing written).

Example:
  tools/flexarm fmu --out fmus --set plant.arm.payload_mass_kg=30.0
"""


def register(subparsers: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    p = subparsers.add_parser("fmu", help="build the plant and controller FMUs (FMI 2.0 and 3.0 Co-Simulation)",
                              description=_DESCRIPTION, epilog=_EPILOG,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    add_config(p)
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="sets",
                   help="override one configuration key (repeatable), as for `run`")
    p.add_argument("--out", type=Path, required=True, metavar="DIR",
                   help="output directory (created; existing FMUs in it are replaced)")
    p.add_argument("--docs", action="store_true",
                   help="also rewrite the generated variables tables of docs/fmi.md")
    p.set_defaults(func=run, needs_venv=True)


def run(args: argparse.Namespace) -> int:
    from ..dev.build import ensure_built
    from ..fmu.package import build_fmus
    from ..out_path import write_json_atomic
    from ..runs.config import check, label
    from ..runs.options import check_config, resolve_config
    from ..runs.sim import sim_program
    from ..version import version
    from ..runs.provenance import git_commit

    check_config(args.config)
    build = ensure_built("release")
    rc = resolve_config(build, args)
    check(rc, [([str(sim_program(build))], True)])  # the programs' own readers first, naming the key
    args.out.mkdir(parents=True, exist_ok=True)
    fmus = build_fmus(build, rc, args.out, version(), git_commit(),
                      progress=lambda p: print(f"flexarm: wrote {p}", flush=True))
    write_json_atomic(args.out / "fmu.json", {"fmus": [str(p.relative_to(args.out)) for p in fmus],
                                              "configuration": label(rc), "avsc_design_hash": rc.design_hash,
                                              "version": version()})
    if args.docs:
        from ..fmu.package import update_docs
        from ..paths import REPO
        update_docs(build, REPO / "docs" / "fmi.md")
        print(f"flexarm: rewrote the variables tables of {REPO / 'docs' / 'fmi.md'}")
    return 0
