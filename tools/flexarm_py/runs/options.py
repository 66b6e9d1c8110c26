"""The closed-loop run options shared by `run`, `sim` and `compare`, and their plumbing.

One definition of each option (name, choices, help) and of its validation; a command picks
the ones it has, with its own default and wording where they differ (`run` simulates 20 s by
default, `sim` and `compare` 10 s; `--out` is optional for `run` only). Standard library only:
the subcommands register their options with whatever python3 started tools/flexarm.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Optional

from ..errors import ConfigError
from .scenarios import SCENARIOS, scenario_names, scenario_path

if TYPE_CHECKING:
    from .config import Fragment, RunConfig

CONTROLLERS = ("ntsmc", "smc")
SWITCHINGS = ("fuzzy", "sat", "sgn")
AVSC = ("on", "off")
# The windowed metrics are over [min(2 s, T/2), T] (metrics.window_start): from 0.2 s on the
# window [T/2, T] holds 100 controller ticks (10 telemetry batches) at the paper's 1 kHz, enough
# for its RMS and extremes; a shorter run is no smoke test of anything.
MIN_DURATION_S = 0.2
MAX_DURATION_S = 1e5


def add_law_options(p: argparse.ArgumentParser, default: str = "from the configuration") -> None:
    """--controller, --switching, --avsc (unset: the configuration's); `default` words that."""
    p.add_argument("--controller", choices=list(CONTROLLERS), help="tracking law (default: from the configuration)")
    p.add_argument("--switching", choices=list(SWITCHINGS), help=f"switching term (default: {default})")
    p.add_argument("--avsc", choices=list(AVSC), help=f"vibration suppression (default: {default})")


def add_duration(p: argparse.ArgumentParser, default: float, what: str = "simulated seconds") -> None:
    p.add_argument("--duration", type=float, default=default, help=f"{what} (default {default:g})")


def add_config(p: argparse.ArgumentParser, what: str = "TOML configuration") -> None:
    p.add_argument("--config", type=Path, help=f"{what} (default: the paper scenario)")


def add_overrides(p: argparse.ArgumentParser) -> None:
    """--set KEY=VALUE (repeatable) and --requirements FILE (flexarm_py/runs/config.py)."""
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="sets",
                   help="override one configuration key, e.g. --set controller.arm.link3_EI_Nm2=100.0 "
                        "(repeatable; VALUE is a TOML value or a bare word; checked like the file)")
    p.add_argument("--requirements", type=Path, metavar="FILE",
                   help="a TOML file of [requirements] added to the configuration, e.g. "
                        "config/requirements/paper.toml: every run is then PASS or FAIL (exit 8)")




def add_scenario(p: argparse.ArgumentParser) -> None:
    """--scenario NAME_OR_FILE: a maneuver of the mission library (a file of config/scenarios/, by its name) or a
    file holding [scenario] (docs/model.md §9)."""
    p.add_argument("--scenario", metavar="NAME_OR_FILE",
                   help=f"the scenario to fly: a name of the library ({SCENARIOS}/NAME.toml: "
                        f"{', '.join(scenario_names()) or 'none'}) or a TOML file holding [scenario]")


def scenario_fragment(name_or_file: str) -> "Fragment":
    """--scenario as a fragment of the configuration: its [scenario] only."""
    from .config import Fragment

    return Fragment("--scenario", scenario_path(name_or_file), ("scenario",))


def resolve_config(build: Path, args: argparse.Namespace, faults: Optional[Path] = None,
                   extra: Optional[dict[str, object]] = None) -> "RunConfig":
    """The run's configuration from --config, --scenario, --faults, --requirements and --set (and
    a command's own `extra` keys)."""
    from .config import Fragment, resolve

    fragments = []
    if getattr(args, "scenario", None):
        fragments.append(scenario_fragment(args.scenario))
    if faults is not None:
        fragments.append(Fragment("--faults", faults, ("faults", "safety")))
    if getattr(args, "requirements", None) is not None:
        fragments.append(Fragment("--requirements", args.requirements, ("requirements",)))
    return resolve(build, args.config, getattr(args, "sets", []), fragments, extra)


def add_out(p: argparse.ArgumentParser, help_text: str, required: bool = True) -> None:
    p.add_argument("--out", type=Path, required=required, help=help_text)


def check_duration(duration: float) -> None:
    if not MIN_DURATION_S <= duration <= MAX_DURATION_S:
        raise ConfigError(f"--duration must be in [{MIN_DURATION_S:g}, {MAX_DURATION_S:g}] s "
                           "(windowed metrics are over [min(2 s, T/2), T])")


def check_config(config: Optional[Path]) -> None:
    if config is not None and not config.is_file():
        raise ConfigError(f"{config}: no such configuration file")


def check_out(out: Path) -> None:
    """--out must be new or an empty directory (a run directory is never reused, directory.py) that
    can be created and written (out_path.py)."""
    from ..out_path import check_writable_dir
    from .directory import check_fresh
    check_fresh(out)
    check_writable_dir(out)


def law_argv(controller: Optional[str], switching: Optional[str], avsc: Optional[str]) -> list[str]:
    """The law options for a flexarm binary (flexarm_sim, flexarm_firmware); unset ones left out."""
    argv: list[str] = []
    for flag, value in (("--controller", controller), ("--switching", switching), ("--avsc", avsc)):
        if value:
            argv += [flag, value]
    return argv
