"""The mission library's scenarios by name (`--scenario NAME_OR_FILE`), and the keys of a maneuver
that a dotted `--set` path cannot name: the scenario as a whole, and one segment's key. A campaign
disperses them (campaign/dispersions.py):

    "scenario"                         a library name or a file (scenario_path): its
                                       [scenario] replaces the base configuration's
    "scenario.segment[I].KEY"          KEY of the I-th [[scenario.segment]] (duration_s, to, ...)
    "scenario.segment[I].KEY[J]"       one component of a vector KEY (to[0])

apply() takes them out of a run's overrides and writes them into its document, the scenario
first; everything else stays for the dotted keys."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any, Optional

from ..errors import ConfigError

SCENARIOS = "config/scenarios"  # the mission library, one file per scenario
SCENARIO_KEY = "scenario"
# What a scenario file's [scenario] replaces in the base's: the trajectory and its name.
_TRAJECTORY_KEYS = ("name", "segment", "start_pose", "traj_center", "traj_amplitude", "traj_omega_rad_s")
_SEGMENT = re.compile(r"^scenario\.segment\[(?P<i>\d+)\]\.(?P<key>[A-Za-z0-9_]+)(?:\[(?P<j>\d+)\])?$")


def scenario_names() -> list[str]:
    from ..paths import REPO
    return sorted(p.stem for p in (REPO / SCENARIOS).glob("*.toml"))


def scenario_path(name_or_file: str) -> Path:
    """The file of --scenario: the file itself, else the library's NAME; an error listing the names."""
    from ..paths import REPO
    given = Path(name_or_file)
    if given.suffix == ".toml" or "/" in name_or_file:
        if not given.is_file():
            raise ConfigError(f"--scenario {name_or_file}: no such file")
        return given
    lib = REPO / SCENARIOS / f"{name_or_file}.toml"
    if not lib.is_file():
        import difflib
        near = difflib.get_close_matches(name_or_file, scenario_names(), n=1)
        raise ConfigError(f"--scenario {name_or_file}: not a scenario of the library ({', '.join(scenario_names())})"
                          + (f"; did you mean '{near[0]}'?" if near else "") + ", nor a file")
    return lib


def segment_key(key: str) -> Optional[tuple[int, str, Optional[int]]]:
    """(segment index, key, component or None) of a segment key, else None."""
    m = _SEGMENT.match(key)
    if m is None:
        return None
    return int(m.group("i")), m.group("key"), None if m.group("j") is None else int(m.group("j"))


def is_scenario_key(key: str) -> bool:
    return key == SCENARIO_KEY or segment_key(key) is not None


def scenario_table(name_or_file: str) -> dict[str, Any]:
    """The [scenario] of a library name or file (a file holding anything else is refused)."""
    import tomllib

    path = scenario_path(name_or_file)
    try:
        doc = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise ConfigError(f"scenario {name_or_file}: {path}: {e}") from e
    other = sorted(set(doc) - {"scenario"})
    if other or not isinstance(doc.get("scenario"), dict):
        raise ConfigError(f"scenario {name_or_file}: {path} must hold [scenario] only"
                          + (f", not [{other[0]}]" if other else ""))
    table: dict[str, Any] = doc["scenario"]
    return table


def segment_value(doc: dict[str, Any], key: str) -> Any:
    """The value a segment key names in doc (its [scenario]); ConfigError when there is none."""
    where = segment_key(key)
    assert where is not None
    i, name, j = where
    segments = doc.get("scenario", {}).get("segment", [])
    if i >= len(segments):
        raise ConfigError(f"{key}: the scenario has {len(segments)} segment(s) (0..{len(segments) - 1})")
    if name not in segments[i]:
        raise ConfigError(f"{key}: segment {i} ({segments[i].get('kind', 'hold')}) does not write {name} "
                          f"(it writes {', '.join(sorted(segments[i]))}): write it in the scenario to disperse it")
    value = segments[i][name]
    if j is None:
        return value
    if not isinstance(value, list) or j >= len(value):
        raise ConfigError(f"{key}: {name} is not a vector of more than {j} components")
    return value[j]


def apply(doc: dict[str, Any], sets: dict[str, Any]) -> dict[str, Any]:
    """Writes the scenario keys of sets into doc (a copy the caller owns); returns the other keys."""
    if SCENARIO_KEY in sets:  # the base's rate and limits stay unless the scenario sets them
        kept = {k: v for k, v in doc.get("scenario", {}).items() if k not in _TRAJECTORY_KEYS}
        doc["scenario"] = {**kept, **scenario_table(str(sets[SCENARIO_KEY]))}
    for key, value in sets.items():
        where = segment_key(key)
        if where is None:
            continue
        segment_value(doc, key)  # it exists
        i, name, j = where
        seg = doc["scenario"]["segment"][i]
        if j is None:
            seg[name] = value
        else:
            seg[name] = [*seg[name][:j], value, *seg[name][j + 1:]]
    return {k: v for k, v in sets.items() if not is_scenario_key(k)}
