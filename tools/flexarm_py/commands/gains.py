"""`flexarm gains`: design the AVSC LQR gain from a configuration and write it as JSON
(and, for the build, as a C++ header)."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(subparsers: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    p = subparsers.add_parser(
        "gains", help="compute the AVSC LQR gain (P, gain, poles) from a configuration",
        description="Solve the CARE of the modal model of [controller.lqr] / [controller.arm] "
                    "and write P (4x4), gain (2x4, u2 = -gain x, x = [eta, eta_dot]) and the "
                    "closed-loop poles as [re, im] pairs.")
    p.add_argument("--config", type=Path, help="TOML configuration (default: the paper scenario)")
    p.add_argument("--out", type=Path, required=True, help="JSON file to write")
    p.add_argument("--header", type=Path, help="also write the C++ header the firmware compiles in")
    p.set_defaults(func=run, needs_venv=True)


def run(args: argparse.Namespace) -> int:
    from ..analysis.gains import design_gain, read_design, to_header, to_json

    if args.config is not None and not args.config.is_file():
        from ..errors import ConfigError, FlexarmError
        raise ConfigError(f"{args.config}: no such configuration file")
    from ..out_path import check_writable_file
    for option, path in (("--out", args.out), ("--header", args.header)):
        if path is not None and path.is_dir():
            from ..errors import ConfigError, FlexarmError
            raise ConfigError(f"{path}: is a directory (expected a file name)")
        if path is not None:
            check_writable_file(path, option)
    result = design_gain(read_design(args.config))
    source = str(args.config) if args.config else "built-in paper defaults"
    args.out.parent.mkdir(parents=True, exist_ok=True)
    from ..out_path import write_json_atomic
    write_json_atomic(args.out, to_json(result, source))
    if args.header:
        args.header.parent.mkdir(parents=True, exist_ok=True)
        text = to_header(result, source)
        if not args.header.exists() or args.header.read_text() != text:  # keep mtime: no needless rebuilds
            args.header.write_text(text)
    g = result.gain
    print(f"AVSC gain (design {result.hash:016x}): rate gains {g[0, 2]:.5f}, {g[1, 3]:.5f}; "
          f"poles " + ", ".join(f"{p.real:.4f}{p.imag:+.3f}j" for p in result.poles[::2]))
    return 0
