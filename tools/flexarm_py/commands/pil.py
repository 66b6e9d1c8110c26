"""`flexarm pil replay`: processor-in-the-loop replay of a recorded run on the Cortex-M7 image
under QEMU (tools/flexarm_py/target/replay.py, firmware/target, docs/target.md)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any, Optional

from ..errors import FlexarmError
from ..runs.options import add_config, add_duration, add_out, add_scenario
from ..supervisor.network import PEER_TIMEOUT_S

_DESCRIPTION = """\
Feed the sensor samples (FLEXARM_SAMPLE) of a recorded run through the flight cycle (with the
run's [safety]) of the Cortex-M7 image (build/m7/flexarm_m7_pil.elf: the core cross-built with arm-none-eabi GCC for
FPv5-D16 hard float) running bare metal on QEMU's mps2-an500 board, and compare its commands
with the recorded ones (FLEXARM_COMMAND) bit for bit.

LOG is an LCM event log (DIR/sim.lcmlog of `flexarm sim`, DIR/run.lcmlog of `flexarm run`) or
the run directory. The image flies the paper's controller on the run's maneuver (its
[[scenario.segment]]) or the paper's circle: only a run of the default controller is
replayed (its run info's gain_hash is the compiled gain's design, its [controller] and the
controller's [scenario] keys are the defaults but for rate_hz, its role's controller=,
switching=, avsc= too);
a run whose firmware left normal mode is refused with the reason.

A CAN run (`flexarm run --transport can`, either profile) logs the sample as the flight
computer decoded it from the state frames (float32 widened to double in the FD profile, scaled
integers in the classical one) and the command as the actuator nodes decoded it: its samples
are stepped as logged, and each command of the image goes through the same C++ CAN codec (the
flight computer's packing, the nodes' assembler: build/release/firmware/flexarm_pil_can_commands)
before the comparison, as `flexarm replay` does with the host's. Refused: a CAN run with
injected bus faults or one that held data (its flight computer stepped data the log does not
show). The image is given the run's control rate ([scenario] rate_hz, a whole number of hertz:
250 in the classical profile) on its command line.

The core computes its elementary functions itself (firmware/core/math/, docs/determinism.md),
so the image's commands are the host's bit for bit; any difference is a defect, and the replay
says so (exit status 1) with the largest absolute and relative differences.

Exit status: 0 every command bit-identical; 1 a command differs (the first differing tick and
its fields on stderr); 2 the log is missing, unreadable, or its run cannot be replayed on the
image (the reason); 3 the image could not be built or run (no cross toolchain, no QEMU, a fault,
the timeout)."""

_EPILOG = """\
--json OUT writes {"target": "cortex-m7", "board": "mps2-an500", "transport": "lcm", "can fd" or
"can classic", "rate_hz", "commands": N, "identical": bool,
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


_RUN_DESCRIPTION = """\
Run the SIL with the Cortex-M7 image computing the flight cycle: the plant (flexarm_plant_sil,
lockstep, LCM) and the host firmware (flexarm_firmware --cycle-image) in a private network
namespace, the firmware keeping the LCM link (its protocol, retransmission, message faults), the
telemetry and the stats, and handing every tick's input to the image under QEMU mps2-an500
through a named pipe (fsw/image_cycle.hpp): the image's cycle (sample monitor, mode manager,
controller, output check, with the run's [safety]) computes every command and mode change.
The plant's log is the run's (run.lcmlog); its log_digest is compared with the host's: the same
configuration run again with the cycle in the host firmware (into DIR/host). Equal digests mean
every sample and every command of the closed loop, flown by the flight CPU's arithmetic, are the
host's bit for bit.

The image flies the paper's controller (its gain compiled in) at the run's control rate, on the
run's maneuver (--scenario, [[scenario.segment]]) or the paper's circle: the plant may be
configured (--config, --set: masses, stiffness, disturbances, sensors, initial state, [safety])
and the trajectory, the controller not. [[faults.sensor]] and the [faults] message faults fly as
on the host; [[faults.process]] and [[faults.flood]] are refused.

Exit status: 0 the digests are equal (or --no-reference); 1 they differ; 2 a bad or refused
configuration; 3 the image, QEMU or the run failed (the reason); 8 the digests are equal and the
run fails its [requirements] (named)."""

_RUN_EPILOG = """\
The run directory is a SIL run's (run.lcmlog, config.toml, metrics.json, firmware_stats.json
with the image's figures under "cycle_image", plant_stats.json, status.json) with
pil_policy.bin (the image's [safety] policy and maneuver records), pil_bridge.json (the link's
counts and the image's trailer: steps, SysTick counts, stack), host/ (the host's reference run) and
pil_run.json: {"target", "board", "ticks", "commands", "log_digest", "host_log_digest",
"identical" (null with --no-reference), "wall_s", "instructions", "stack", "retransmissions",
"modes", "faults"}.

Examples:
  tools/flexarm pil run --duration 10
  tools/flexarm pil run --duration 3 --set plant.arm.payload_mass_kg=6.0 --json pil_run.json
  tools/flexarm pil run --duration 3 --scenario stowage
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

    c = sub.add_parser("run", help="the image computing the flight cycle of a lockstep SIL run over LCM",
                       description=_RUN_DESCRIPTION, epilog=_RUN_EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    add_duration(c, 10.0)
    add_config(c, "TOML configuration of the plant (the controller must be the default one)")
    add_scenario(c)
    c.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="sets",
                   help="override one configuration key (repeatable; checked like the file)")
    add_out(c, "run directory, new or empty (default runs/<UTC time>-pil-m7-<random>)", required=False)
    c.add_argument("--json", type=Path, metavar="OUT", help="also write the result (pil_run.json) to OUT")
    c.add_argument("--netns", help="run inside this existing network namespace (see `flexarm netns`)")
    c.add_argument("--no-reference", action="store_true",
                   help="skip the in-process host run whose log_digest the closed loop is compared with")
    c.set_defaults(func=run_closed_loop, needs_venv=True)


def _write_json(path: Optional[Path], result: dict[str, Any]) -> None:
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(result, indent=2) + "\n")


def run(args: argparse.Namespace) -> int:
    from ..target import replay as pil_replay, stack_usage
    from ..dev.build import ensure_built
    from .replay import log_of
    from ..lcm_gen import lcm_types
    from ..logs.lcmlog import COMMAND, SAMPLE, config_toml_of, read_log

    log_path = log_of(args.log)
    if args.json is not None:
        if args.json.is_dir():
            raise FlexarmError(f"--json {args.json}: is a directory (needs a file)", pil_replay.BAD_INPUT)
        from ..out_path import check_writable_file
        check_writable_file(args.json, "--json")
    if not args.timeout > 0:
        raise FlexarmError(f"--timeout {args.timeout:g}: must be > 0 seconds", pil_replay.BAD_INPUT)
    missing = pil_replay.tools_missing()
    if missing:
        raise FlexarmError(f"cannot build or run the Cortex-M7 image: {missing}", pil_replay.UNRUNNABLE)
    try:
        release = ensure_built("release")  # the LCM types the log is decoded with
        m7 = ensure_built("m7")
    except FlexarmError as e:
        raise FlexarmError(str(e), pil_replay.UNRUNNABLE)

    try:
        log = read_log(log_path, release)
    except FlexarmError as e:
        raise FlexarmError(str(e), pil_replay.BAD_INPUT)
    if SAMPLE not in log.channels or not len(log.channels[SAMPLE]["tick"]):
        raise FlexarmError(f"{log_path}: no sensor samples (FLEXARM_SAMPLE) in the log: nothing to replay", pil_replay.BAD_INPUT)
    if COMMAND not in log.channels or not len(log.channels[COMMAND]["tick"]):
        raise FlexarmError(f"{log_path}: no commands (FLEXARM_COMMAND) in the log: nothing to compare", pil_replay.BAD_INPUT)
    infos = [i for kind in ("firmware", "sim") for i in log.run_info if i["role"].split()[:1] == [kind]]
    if not infos:
        raise FlexarmError(f"{log_path}: no run info of the firmware or the sim (FLEXARM_RUN_INFO): the run's "
                           "controller is unknown", pil_replay.BAD_INPUT)
    compiled = pil_replay.compiled_design_hash(m7)
    profile = pil_replay.can_profile(infos[0])
    why = pil_replay.refusal(infos[0], compiled) or pil_replay.mode_refusal(log, lcm_types(release), over_can=profile is not None)
    if why:
        raise FlexarmError(f"{log_path}: not replayed on the {pil_replay.TARGET} image: {why}", pil_replay.BAD_INPUT)
    rate_hz = pil_replay.run_rate_hz(infos[0])  # given to the image (RATE_HZ) and to the codec
    codec = None
    if profile is not None:
        tool = release / pil_replay.CAN_COMMANDS_TOOL
        if not tool.is_file():
            raise FlexarmError(f"{tool}: not built (the CAN codec the image's commands go through)", pil_replay.UNRUNNABLE)
        codec = pil_replay.CanCodec(tool, profile, float(rate_hz))

    index = pil_replay.stepped_samples(log)
    policy = pil_replay.policy_record(release, None, config_toml_of(log))  # the run's [safety]
    rep = pil_replay.run_image(m7 / pil_replay.IMAGE, log, index, args.timeout, policy, codec, rate_hz)
    if f"{rep.hashes[0]:016x}" != compiled or rep.hashes[0] != rep.hashes[1]:
        raise FlexarmError(f"the image's gain design {rep.hashes[0]:016x} and parameters' design {rep.hashes[1]:016x} "
                           f"are not the compiled {compiled}: rebuild build/m7", pil_replay.UNRUNNABLE)
    result = {"target": pil_replay.TARGET, "board": pil_replay.MACHINE, "log": str(log_path),
              "transport": "lcm" if profile is None else f"can {profile}", "rate_hz": rate_hz,
              **pil_replay.compare(log, rep),
              "wall_s": round(rep.wall_s, 3),
              "instructions": pil_replay.instruction_figures(rep.trailer),
              "stack": {**pil_replay.stack_figures(rep.trailer), "step_static": stack_usage.step_stack(m7, m7 / pil_replay.IMAGE)},
              "size": pil_replay.sizes(m7)}
    _write_json(args.json, result)
    ins = result["instructions"]
    summary = (f"{pil_replay.TARGET} ({pil_replay.MACHINE}): {result['commands']} commands, "
               f"max |diff| {result['max_abs_diff']:.3g}, max rel {result['max_rel_diff']:.3g}; "
               f"{ins['instructions_per_step_mean']:.0f} instructions per step (max {ins['instructions_per_step_max']:.0f}), "
               f"{100 * ins['frame_share_max']:.2f} % of a 1 kHz frame at 480 MHz, CPI {pil_replay.ASSUMED_CPI:g}; "
               f"step stack {rep.trailer['step_stack']} B measured")
    if result["identical"]:
        print(f"pil replay: {result['commands']} commands bit-identical on the {summary}")
        return 0
    first = result["first_mismatch_tick"]
    print(f"pil replay: {result['mismatching_commands']} of {result['commands']} commands differ "
          f"(first at tick {first}) on the {summary}")
    for name, v in result["fields"].items():
        print(f"  tick {first} {name}: recorded {v['recorded']!r}, replayed {v['replayed']!r}", file=sys.stderr)
    return pil_replay.MISMATCH


def _fault_refusal(doc: dict[str, Any]) -> Optional[str]:
    """Why the closed loop does not fly this configuration's [faults], or None: sensor and message
    faults fly as on the host (the plant and the host firmware inject them); process faults and
    floods are not flown on the image (a killed or restarted firmware would restart QEMU)."""
    faults = doc.get("faults", {})
    kinds = [k for k in ("process", "flood") if faults.get(k)]
    return f"it has [[faults.{kinds[0]}]]: the closed loop flies sensor and message faults only" if kinds else None


def run_closed_loop(args: argparse.Namespace) -> int:
    from ..target import replay as pil_replay
    from ..dev.build import ensure_built
    from ..errors import ConfigError
    from ..paths import REPO
    from ..out_path import write_json_atomic
    from ..runs.directory import unique_dir
    from ..runs.options import check_config, check_duration, check_out, resolve_config
    from ..runs.sil import sil_run
    from ..logs.stats import load_stats

    check_duration(args.duration)
    check_config(args.config)
    if args.out is not None:
        check_out(args.out)
    if args.json is not None:
        from ..out_path import check_writable_file
        check_writable_file(args.json, "--json")
    missing = pil_replay.tools_missing()
    if missing:
        raise FlexarmError(f"cannot build or run the Cortex-M7 image: {missing}", pil_replay.UNRUNNABLE)
    try:
        release = ensure_built("release")
        m7 = ensure_built("m7")
    except FlexarmError as e:
        raise FlexarmError(str(e), pil_replay.UNRUNNABLE)
    rc = resolve_config(release, args)
    why = pil_replay.controller_refusal(rc.doc, any_rate=True) or _fault_refusal(rc.doc)
    if why is None and rc.gain_table is not None:
        why = "its AVSC gain is not the one compiled into the image"
    if why:
        raise FlexarmError(f"not run on the {pil_replay.TARGET} image: {why}", pil_replay.BAD_INPUT)
    out: Path = args.out or unique_dir(REPO / "runs", "pil-m7")
    image = m7 / pil_replay.IMAGE
    common = dict(controller=None, switching=None, avsc=None, clock="lockstep", duration=args.duration, config=None,
                  netns=args.netns, peer_timeout=None, transport="lcm", run_config=rc)
    import time
    t0 = time.monotonic()
    try:
        m = sil_run(release, out, firmware_args=["--cycle-image", str(image), "--qemu", pil_replay.QEMU],
                    label="pil run", **common)
    except ConfigError as e:
        raise FlexarmError(str(e), pil_replay.BAD_INPUT)
    except FlexarmError as e:
        raise FlexarmError(f"PIL closed loop failed: {e}", pil_replay.UNRUNNABLE)
    wall_s = round(time.monotonic() - t0, 3)
    (out / "pil_policy.bin").write_bytes(pil_replay.policy_record(release, rc.path))  # [safety], maneuver
    fw = load_stats(out / "firmware_stats.json")
    cycle = fw["cycle_image"]
    trailer = {"magic": pil_replay.TRAILER_MAGIC, **cycle["figures"]}
    bridge = {"target": pil_replay.TARGET, "board": pil_replay.MACHINE,
              **{k: fw[k] for k in ("samples_received", "commands_sent", "commands_resent", "duplicate_samples",
                                    "rejected_samples", "crc_failures", "foreign_messages", "suspect_messages",
                                    "control_rejected", "quiet_heartbeats", "last_tick")},
              "steps": cycle["figures"]["steps"], "trailer": {k: trailer[k] for k in pil_replay.TRAILER_FIELDS},
              "wall_s": wall_s,
              "exit_code": 0, "reason": ""}
    write_json_atomic(out / "pil_bridge.json", bridge)
    host = None
    if not args.no_reference:
        try:
            host = sil_run(release, out / "host", label="pil run: the host's", **common)["log_digest"]
        except FlexarmError as e:
            raise FlexarmError(f"the host's reference run failed: {e}", pil_replay.UNRUNNABLE)
    result = {"target": pil_replay.TARGET, "board": pil_replay.MACHINE, "ticks": int(m["ticks"]),
              "commands": int(fw["commands_sent"]), "log_digest": m["log_digest"],
              "host_log_digest": host, "identical": None if host is None else host == m["log_digest"],
              "wall_s": bridge["wall_s"], "instructions": pil_replay.instruction_figures(bridge["trailer"]),
              "stack": pil_replay.stack_figures(bridge["trailer"]),
              "retransmissions": {"commands_resent": fw["commands_resent"],
                                  "duplicate_samples": fw["duplicate_samples"]},
              "modes": m.get("modes"), "faults": m.get("faults")}
    write_json_atomic(out / "pil_run.json", result)
    _write_json(args.json, result)
    ins = result["instructions"]
    head = (f"pil run: {result['ticks']} ticks in closed loop with the {pil_replay.TARGET} image ({pil_replay.MACHINE}) in "
            f"{result['wall_s']:.1f} s; {ins['instructions_per_step_mean']:.0f} instructions per step; "
            f"log_digest {m['log_digest'][:16]}")
    if host is not None and not result["identical"]:
        print(f"{head}, the host's is {host[:16]}: the closed loop differs from the host's run", file=sys.stderr)
        return pil_replay.MISMATCH
    print(head if host is None else f"{head}, the host's (bit-identical samples and commands)")
    from ..analysis.requirements import exit_code
    code = exit_code(m)
    if code:  # the closed loop is the host's, and the run it flew fails its [requirements]
        print(f"pil run: requirements failed: {', '.join(m['requirements']['failed'])}", file=sys.stderr)
    return code
