"""`flexarm pil replay`: processor-in-the-loop replay of a recorded run on the Cortex-M7 image
under QEMU (tools/flexarm_py/pil.py, firmware/target, docs/target.md)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .errors import FlexarmError

_DESCRIPTION = """\
Feed the sensor samples (FLEXARM_SAMPLE) of a recorded run through the controller step of the
Cortex-M7 image (build/m7/flexarm_m7_pil.elf: the core cross-built with arm-none-eabi GCC for
FPv5-D16 hard float) running bare metal on QEMU's mps2-an500 board, and compare its commands
with the recorded ones (FLEXARM_COMMAND) bit for bit.

LOG is an LCM event log (DIR/sim.lcmlog of `flexarm sim`, DIR/run.lcmlog of `flexarm run`) or
the run directory. The image flies the paper scenario: only a run of the default controller is
replayed (its run info's gain_hash is the compiled gain's design, its [controller] and the
controller's [scenario] keys are the defaults, its role's controller=, switching=, avsc= too);
a run whose firmware left normal mode, or a CAN run, is refused with the reason.

Until the core computes its elementary functions itself (firmware/core/math/), newlib's sin, cos
and pow on the target differ from glibc's on the host in the last bits: the commands then agree
to about 1e-13 relative, not bit for bit, and the replay says so (exit status 1).

Exit status: 0 every command bit-identical; 1 a command differs (the first differing tick and
its fields on stderr); 2 the log is missing, unreadable, or its run cannot be replayed on the
image (the reason); 3 the image could not be built or run (no cross toolchain, no QEMU, a fault,
the timeout)."""

_EPILOG = """\
--json OUT writes {"target": "cortex-m7", "board": "mps2-an500", "commands": N, "identical": bool,
"max_abs_diff", "max_rel_diff" (each field's difference relative to its largest recorded
magnitude), "first_mismatch_tick", "fields" (of the first differing
command), "wall_s", "instructions" (per step, from SysTick under QEMU
-icount, and the share of a 1 kHz frame at 480 MHz and the stated CPI), "stack" (measured by
the painted stack, and the static worst case of the step), "size" (.text/.data/.bss of the
image and of the core)}.

Examples:
  tools/flexarm sim --duration 3 --out runs/sim3 && tools/flexarm pil replay runs/sim3
  tools/flexarm pil replay runs/<time>-paper-lockstep --json pil.json
"""


def register(subparsers: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    p = subparsers.add_parser("pil", help="processor in the loop: the controller step on the Cortex-M7 image under QEMU",
                              description="Processor-in-the-loop runs of the Cortex-M7 image (docs/target.md).")
    sub = p.add_subparsers(dest="pil_command", metavar="SUBCOMMAND", required=True)
    r = sub.add_parser("replay", help="replay a run's samples on the Cortex-M7 image, compare its commands bit for bit",
                       description=_DESCRIPTION, epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    r.add_argument("log", type=Path, metavar="LOG|RUN_DIR",
                   help="LCM event log of a run (sim.lcmlog or run.lcmlog), or the run's directory")
    r.add_argument("--json", type=Path, metavar="OUT", help="also write the result as JSON to OUT")
    r.add_argument("--timeout", type=float, default=300.0, metavar="S",
                   help="give the image under QEMU at most S seconds (default 300)")
    r.set_defaults(func=run, needs_venv=True)


def run(args: argparse.Namespace) -> int:
    from . import pil, stack_usage
    from .build import ensure_built
    from .cmd_replay import log_of
    from .lcmlog import COMMAND, SAMPLE, lcm_types, read_log

    log_path = log_of(args.log)
    if args.json is not None:
        if args.json.is_dir():
            raise FlexarmError(f"--json {args.json}: is a directory (needs a file)", pil.BAD_INPUT)
        from .out_path import check_writable_file
        check_writable_file(args.json, "--json")
    if not args.timeout > 0:
        raise FlexarmError(f"--timeout {args.timeout:g}: must be > 0 seconds", pil.BAD_INPUT)
    missing = pil.tools_missing()
    if missing:
        raise FlexarmError(f"cannot build or run the Cortex-M7 image: {missing}", pil.UNRUNNABLE)
    try:
        release = ensure_built("release")  # the LCM types the log is decoded with
        m7 = ensure_built("m7")
    except FlexarmError as e:
        raise FlexarmError(str(e), pil.UNRUNNABLE)

    try:
        log = read_log(log_path, release)
    except FlexarmError as e:
        raise FlexarmError(str(e), pil.BAD_INPUT)
    if SAMPLE not in log.channels or not len(log.channels[SAMPLE]["tick"]):
        raise FlexarmError(f"{log_path}: no sensor samples (FLEXARM_SAMPLE) in the log: nothing to replay", pil.BAD_INPUT)
    if COMMAND not in log.channels or not len(log.channels[COMMAND]["tick"]):
        raise FlexarmError(f"{log_path}: no commands (FLEXARM_COMMAND) in the log: nothing to compare", pil.BAD_INPUT)
    infos = [i for kind in ("firmware", "sim") for i in log.run_info if i["role"].split()[:1] == [kind]]
    if not infos:
        raise FlexarmError(f"{log_path}: no run info of the firmware or the sim (FLEXARM_RUN_INFO): the run's "
                           "controller is unknown", pil.BAD_INPUT)
    compiled = pil.compiled_design_hash(m7)
    why = pil.refusal(infos[0], compiled) or pil.mode_refusal(log, lcm_types(release))
    if why:
        raise FlexarmError(f"{log_path}: not replayed on the {pil.TARGET} image: {why}", pil.BAD_INPUT)

    index = pil.stepped_samples(log)
    rep = pil.run_image(m7 / pil.IMAGE, log, index, args.timeout)
    if f"{rep.hashes[0]:016x}" != compiled or rep.hashes[0] != rep.hashes[1]:
        raise FlexarmError(f"the image's gain design {rep.hashes[0]:016x} and parameters' design {rep.hashes[1]:016x} "
                           f"are not the compiled {compiled}: rebuild build/m7", pil.UNRUNNABLE)
    result = {"target": pil.TARGET, "board": pil.MACHINE, "log": str(log_path), **pil.compare(log, rep),
              "wall_s": round(rep.wall_s, 3),
              "instructions": pil.instruction_figures(rep.trailer),
              "stack": {"size": rep.trailer["stack_size"], "used": rep.trailer["stack_used"],
                        "step_measured": rep.trailer["step_stack"],
                        "step_static": stack_usage.step_stack(m7, m7 / pil.IMAGE)},
              "size": pil.sizes(m7)}
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=2) + "\n")
    ins = result["instructions"]
    summary = (f"{pil.TARGET} ({pil.MACHINE}): {result['commands']} commands, "
               f"max |diff| {result['max_abs_diff']:.3g}, max rel {result['max_rel_diff']:.3g}; "
               f"{ins['instructions_per_step_mean']:.0f} instructions per step (max {ins['instructions_per_step_max']:.0f}), "
               f"{100 * ins['frame_share_max']:.2f} % of a 1 kHz frame at 480 MHz, CPI {pil.ASSUMED_CPI:g}; "
               f"step stack {rep.trailer['step_stack']} B measured")
    if result["identical"]:
        print(f"pil replay: {result['commands']} commands bit-identical on the {summary}")
        return 0
    first = result["first_mismatch_tick"]
    print(f"pil replay: {result['mismatching_commands']} of {result['commands']} commands differ "
          f"(first at tick {first}) on the {summary}")
    for name, v in result["fields"].items():
        print(f"  tick {first} {name}: recorded {v['recorded']!r}, replayed {v['replayed']!r}", file=sys.stderr)
    return pil.MISMATCH
