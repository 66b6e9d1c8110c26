"""A campaign's dispersion file and the configuration of each of its runs.

    [campaign]                       # optional
    duration_s = 10.0                # simulated seconds per run (--duration overrides)
    pass_rate_min = 0.7              # the campaign's acceptance criterion (needs [requirements]):
                                     # the lower end of the 95 % Wilson interval of the pass rate
                                     # must reach it (engine.criterion), else exit 8

    [set]                            # fixed for every run: "dotted.key" = value
    "plant.sensors.joint_angle_noise" = 1.0e-5

    [dispersions."plant.arm.payload_mass_kg"]
    dist = "uniform"                 # uniform (low, high), normal (mean, sigma, optional low/high
    low = 0.9                        # truncation), choice (values, optional weights)
    high = 1.1
    relative = true                  # the draw multiplies the key's nominal value

    [dispersions."plant.eta0_m"]     # a vector key: per component (scalars broadcast), or
    dist = "normal"                  # one component as "plant.base_pose0[2]"
    mean = 0.0
    sigma = [0.002, 0.0005]

    [dispersions.scenario]           # the maneuver flown, per run: names of config/scenarios/
    dist = "choice"                  # or files holding [scenario] (its [scenario] replaces the
    values = ["stowage", "slew"]     # base's trajectory; the rate and limits stay the base's)

    [dispersions."scenario.segment[1].duration_s"]   # a key a segment writes (runs/scenarios.py),
    dist = "uniform"                 # or one component: "scenario.segment[1].to[0]"; with the
    low = 3.5                        # scenario chosen, every choice must write it, and the values
    high = 5.0                       # are absolute (no relative)

    [requirements]                   # as in a configuration (flexarm_py/analysis/requirements.py)

Keys are those of the configuration (config/paper.toml states every one). Run i's values come
from numpy's SeedSequence(seed, spawn_key=(i,)) alone, drawn in file order, so they do not depend
on the worker count, the completion order or the scheduler; the run's sensor noise seed
(plant.sensors.seed) is drawn from it too unless the file sets it. Everything is checked before
any run: names, types, parameters, and the extremes of every distribution by the programs'
own configuration readers (flexarm_py/run_config.check).
"""

from __future__ import annotations

import difflib
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

from ..errors import ConfigError, FlexarmError
from ..runs.scenarios import SCENARIO_KEY, scenario_table, segment_key, segment_value

DISTS = {"uniform": ("low", "high"), "normal": ("mean", "sigma"), "choice": ("values",)}
OPTIONAL = {"uniform": ("relative",), "normal": ("low", "high", "relative"), "choice": ("weights",)}
NORMAL_UNTRUNCATED_SIGMAS = 6.0  # an untruncated normal is checked at mean +- 6 sigma
SEED_KEY = "plant.sensors.seed"
# A component of a vector key: "plant.base_pose0[2]", "scenario.segment[1].to[0]".
_INDEXED = re.compile(r"^(?P<key>[A-Za-z0-9_.\-]+(?:\[\d+\]\.[A-Za-z0-9_]+)?)\[(?P<i>\d+)\]$")


@dataclass
class Dispersion:
    key: str                 # as written: "plant.eta0_m" or "plant.base_pose0[2]"
    path: str                # the configuration key
    index: Optional[int]     # one component of a vector key
    size: int                # 1 for a scalar or one component, else the vector's length
    dist: str
    params: dict[str, Any]
    relative: bool
    nominal: Any             # the key's value in the base configuration

    def columns(self) -> list[str]:
        """The result table's columns of this dispersion's values."""
        if self.index is not None or not isinstance(self.nominal, list):
            return [self.key]
        return [f"{self.key}[{i}]" for i in range(self.size)]

    def extremes(self) -> list[Any]:
        """The values at the ends of the distribution's support (what the programs must accept)."""
        p = self.params
        if self.dist == "choice":
            return list(p["values"])
        if self.dist == "uniform":
            lo, hi = p["low"], p["high"]
        elif "low" in p:
            lo, hi = p["low"], p["high"]
        else:
            lo = [m - NORMAL_UNTRUNCATED_SIGMAS * s for m, s in zip(p["mean"], p["sigma"])]
            hi = [m + NORMAL_UNTRUNCATED_SIGMAS * s for m, s in zip(p["mean"], p["sigma"])]
        return [self._value(lo), self._value(hi)]

    def draw(self, rng: Any) -> Any:
        import numpy as np

        p = self.params
        if self.dist == "choice":
            w = p.get("weights")
            prob = None if w is None else np.asarray(w, float) / float(sum(w))
            return p["values"][int(rng.choice(len(p["values"]), p=prob))]
        if self.dist == "uniform":
            x = rng.uniform(np.asarray(p["low"]), np.asarray(p["high"]))
        else:
            mean, sigma = np.asarray(p["mean"]), np.asarray(p["sigma"])
            if "low" in p:
                from scipy.stats import truncnorm
                a, b = (np.asarray(p["low"]) - mean) / sigma, (np.asarray(p["high"]) - mean) / sigma
                x = truncnorm.rvs(a, b, loc=mean, scale=sigma, size=self.size, random_state=rng)
            else:
                x = rng.normal(mean, sigma)
        return self._value([float(v) for v in np.atleast_1d(x)])

    def _value(self, draws: list[float]) -> Any:
        """The configuration value of draws (one per component): relative ones times the nominal."""
        if self.relative:
            nominal = self.nominal if isinstance(self.nominal, list) else [self.nominal]
            draws = [d * float(n) for d, n in zip(draws, nominal)]
        if self.index is not None or not isinstance(self.nominal, list):
            return draws[0]
        return draws

    def apply(self, doc_sets: dict[str, Any], value: Any) -> None:
        """Into the run's key -> value overrides (a component into a copy of the vector)."""
        if self.index is None:
            doc_sets[self.path] = value
            return
        vec = list(doc_sets.get(self.path, self.nominal))
        vec[self.index] = value
        doc_sets[self.path] = vec


@dataclass
class Dispersions:
    path: Path
    duration_s: Optional[float]
    fixed: dict[str, Any]
    items: list[Dispersion]
    requirements: Optional[dict[str, Any]]
    text: str = ""
    seeds_noise: bool = True   # plant.sensors.seed drawn per run
    columns: list[str] = field(default_factory=list)
    pass_rate_min: Optional[float] = None  # [campaign] pass_rate_min: the acceptance criterion

    def nominal(self) -> "Dispersions":
        """No draw: the fixed keys, with the scenario chosen per run its first choice."""
        fixed = dict(self.fixed)
        fixed.update({d.path: d.nominal for d in self.items if d.path == SCENARIO_KEY})
        return Dispersions(self.path, self.duration_s, fixed, [], self.requirements, seeds_noise=False)

    def draw(self, seed: int, index: int) -> tuple[int, dict[str, Any], dict[str, Any]]:
        """Run index's (run seed, configuration overrides by key, values by result column)."""
        import numpy as np

        ss = np.random.SeedSequence(seed, spawn_key=(index,))
        run_seed = int(ss.generate_state(1, np.uint32)[0])
        rng = np.random.default_rng(ss)
        sets = dict(self.fixed)
        values: dict[str, Any] = {}
        for d in self.items:
            v = d.draw(rng)
            d.apply(sets, v)
            for col, x in zip(d.columns(), v if isinstance(v, list) else [v]):
                values[col] = x
        if self.seeds_noise:
            sets[SEED_KEY] = run_seed
        return run_seed, sets, values


def _near(word: str, words: Any) -> str:
    m = difflib.get_close_matches(word, list(words), n=1)
    return f"; did you mean '{m[0]}'?" if m else ""


def _flatten(doc: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in doc.items():
        if isinstance(v, dict):
            out.update(_flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _vector(v: Any, n: int, where: str) -> list[float]:
    """A parameter as n numbers (a scalar broadcasts)."""
    if _is_number(v):
        return [float(v)] * n
    if isinstance(v, list) and len(v) == n and all(_is_number(x) for x in v):
        return [float(x) for x in v]
    raise ConfigError(f"{where}: expected a finite number or an array of {n} numbers, got {v!r}")


def _parse_item(key: str, spec: Any, known: dict[str, Any], fixed: dict[str, Any]) -> Dispersion:
    where = f"dispersions.\"{key}\""
    m = _INDEXED.match(key)
    path, index = (m.group("key"), int(m.group("i"))) if m else (key, None)
    if path not in known:
        tables = {k.rsplit(".", 1)[0] for k in known}
        what = "a table, not a value" if path in tables else "not a key of the configuration"
        raise ConfigError(f"{where}: {path} is {what}{_near(path, known)}")
    if path in fixed:
        raise ConfigError(f"{where}: {path} is also in [set]: fixed or dispersed, not both")
    nominal = known[path]
    if index is not None and (not isinstance(nominal, list) or index >= len(nominal)):
        n = len(nominal) if isinstance(nominal, list) else 0
        raise ConfigError(f"{where}: {path} " + (f"has {n} components (0..{n - 1})" if n else "is not a vector"))
    if not isinstance(spec, dict):
        raise ConfigError(f"{where}: expected a table with dist = \"uniform\" | \"normal\" | \"choice\"")
    dist = spec.get("dist")
    if dist not in DISTS:
        raise ConfigError(f"{where}.dist: {dist!r} is not one of {', '.join(DISTS)}{_near(str(dist), DISTS)}")
    allowed = {"dist", *DISTS[dist], *OPTIONAL[dist]}
    for k in spec:
        if k not in allowed:
            raise ConfigError(f"{where}.{k}: not a parameter of {dist} ({', '.join(sorted(allowed - {'dist'}))})"
                               f"{_near(k, allowed)}")
    for k in DISTS[dist]:
        if k not in spec:
            raise ConfigError(f"{where}: {dist} needs {k}")
    component = nominal[index] if index is not None else nominal
    relative = bool(spec.get("relative", False))
    if "relative" in spec and not isinstance(spec["relative"], bool):
        raise ConfigError(f"{where}.relative: expected true or false")
    if dist == "choice":
        return _parse_choice(key, path, index, spec, nominal, where)
    if path == SCENARIO_KEY:
        raise ConfigError(f"{where}: the scenario is chosen (dist = \"choice\", values = library names or files)")
    numbers = component if isinstance(component, list) else [component]
    if not all(isinstance(x, float) for x in numbers):
        kind = "an integer" if all(isinstance(x, int) and not isinstance(x, bool) for x in numbers) else \
            type(numbers[0]).__name__
        raise ConfigError(f"{where}: {path} is {kind}, not a real number: only dist = \"choice\" disperses it")
    n = len(numbers) if isinstance(component, list) else 1
    params: dict[str, Any] = {k: _vector(spec[k], n, f"{where}.{k}") for k in (*DISTS[dist], "low", "high")
                              if k in spec}
    if dist == "normal":
        if ("low" in params) != ("high" in params):
            raise ConfigError(f"{where}: a truncated normal needs both low and high")
        if any(s <= 0 for s in params["sigma"]):
            raise ConfigError(f"{where}.sigma: must be > 0")
    if "low" in params and any(lo >= hi for lo, hi in zip(params["low"], params["high"])):
        raise ConfigError(f"{where}: low must be < high")
    if dist == "normal" and "low" in params and any(
            not lo <= mu <= hi for lo, mu, hi in zip(params["low"], params["mean"], params["high"])):
        raise ConfigError(f"{where}: the mean must lie within [low, high]")
    return Dispersion(key, path, index, n, dist, params, relative, nominal)


def _parse_choice(key: str, path: str, index: Optional[int], spec: dict[str, Any], nominal: Any,
                  where: str) -> Dispersion:
    values = spec["values"]
    if not isinstance(values, list) or not values:
        raise ConfigError(f"{where}.values: expected a non-empty array")
    ref = nominal[index] if index is not None else nominal
    if path == SCENARIO_KEY:
        for v in values:
            if not isinstance(v, str):
                raise ConfigError(f"{where}.values: {v!r} is not a scenario name or file")
            try:
                scenario_table(v)
            except ConfigError as e:
                raise ConfigError(f"{where}.values: {e}") from e
    for v in values:
        same = type(v) is type(ref) or (isinstance(ref, float) and _is_number(v))
        if not same or (isinstance(ref, list) and len(v) != len(ref)):
            raise ConfigError(f"{where}.values: {v!r} is not of {path}'s type ({type(ref).__name__}"
                               + (f" of {len(ref)}" if isinstance(ref, list) else "") + ")")
    w = spec.get("weights")
    if w is not None and (not isinstance(w, list) or len(w) != len(values) or not all(_is_number(x) and x >= 0 for x in w)
                          or sum(w) <= 0):
        raise ConfigError(f"{where}.weights: expected {len(values)} non-negative numbers, not all 0")
    if spec.get("relative"):
        raise ConfigError(f"{where}.relative: a choice names values, not factors")
    values = [float(v) if isinstance(ref, float) else v for v in values]
    if path == SCENARIO_KEY:
        nominal = values[0]  # the nominal run flies the first scenario (engine.nominal_row)
    return Dispersion(key, path, index, 1, "choice", {"values": values, **({"weights": w} if w else {})},
                      False, nominal)


def _scenario_keys(base_doc: dict[str, Any]) -> dict[str, Any]:
    """The maneuver's keys a campaign may disperse, with the base's values: the scenario (its
    name) and each key its segments write (runs/scenarios.py)."""
    scenario = base_doc.get("scenario", {})
    keys: dict[str, Any] = {SCENARIO_KEY: str(scenario.get("name", "paper"))}
    for i, seg in enumerate(scenario.get("segment", [])):
        keys.update({f"scenario.segment[{i}].{k}": v for k, v in seg.items() if k != "kind"})
    return keys


def _chosen_scenario_keys(disp: dict[str, Any]) -> dict[str, Any]:
    """The keys of the scenarios a choice names (values: the first scenario's, else the first
    to write each); a choice that does not read is refused when it is parsed, naming it."""
    spec = disp.get(SCENARIO_KEY)
    keys: dict[str, Any] = {}
    for name in spec.get("values", []) if isinstance(spec, dict) and isinstance(spec.get("values"), list) else []:
        try:
            table = scenario_table(name) if isinstance(name, str) else {}
        except ConfigError:
            continue
        keys.update({k: v for k, v in _scenario_keys({"scenario": table}).items() if k not in keys})
    return keys


def _check_segments_of_choices(items: list[Dispersion], where: str) -> None:
    """With the scenario chosen per run, a dispersed segment key must be written by every choice,
    and be absolute (a factor would multiply the base's value, not the run's scenario's)."""
    choice = next((d for d in items if d.path == SCENARIO_KEY), None)
    if choice is None:
        return
    for d in items:
        if segment_key(d.path) is None:
            continue
        if d.relative:
            raise ConfigError(f"{where}: dispersions.\"{d.key}\": relative = true with the scenario chosen per run: "
                              "give absolute values")
        for name in choice.params["values"]:
            try:
                segment_value({"scenario": scenario_table(name)}, d.path)
            except ConfigError as e:
                raise ConfigError(f"{where}: dispersions.\"{d.key}\": scenario {name}: {e}") from e


def parse_dispersions(path: Path, base_doc: dict[str, Any]) -> Dispersions:
    """The file checked against the configuration's keys (config/paper.toml's, with the base's
    values as nominal). Every refusal names the entry and the key."""
    import tomllib

    from ..runs.config import read_toml
    from ..paths import REPO

    text, doc = read_toml(path, "--dispersions")
    unknown = sorted(set(doc) - {"campaign", "set", "dispersions", "requirements"})
    if unknown:
        raise ConfigError(f"--dispersions {path}: unknown table [{unknown[0]}] (expected [campaign], [set], "
                           f"[dispersions.\"key\"], [requirements]){_near(unknown[0], ['campaign', 'set', 'dispersions', 'requirements'])}")
    camp = doc.get("campaign", {})
    if not isinstance(camp, dict) or set(camp) - {"duration_s", "pass_rate_min"}:
        extra = sorted(set(camp) - {"duration_s", "pass_rate_min"}) if isinstance(camp, dict) else ["?"]
        raise ConfigError(f"--dispersions {path}: campaign.{extra[0]}: [campaign] takes duration_s and pass_rate_min"
                          f"{_near(extra[0], ['duration_s', 'pass_rate_min'])}")
    pass_rate_min = camp.get("pass_rate_min")
    if pass_rate_min is not None and (not _is_number(pass_rate_min) or not 0 < pass_rate_min <= 1):
        raise ConfigError(f"--dispersions {path}: campaign.pass_rate_min must be a number in (0, 1] (a fraction of "
                          f"the runs, not a percentage), got {pass_rate_min!r}")
    duration = camp.get("duration_s")
    if duration is not None and (not _is_number(duration) or not 0 < duration <= 1e5):
        raise ConfigError(f"--dispersions {path}: campaign.duration_s must be a number in (0, 1e5]")
    known = _flatten(tomllib.loads((REPO / "config" / "paper.toml").read_text()))
    known.update({k: v for k, v in _flatten(base_doc).items() if k in known})
    known.update(_scenario_keys(base_doc))
    fixed = doc.get("set", {})
    if not isinstance(fixed, dict):
        raise ConfigError(f"--dispersions {path}: [set] is a table of \"dotted.key\" = value")
    fixed = _flatten(fixed)
    for k in fixed:
        if k not in known:
            raise ConfigError(f"--dispersions {path}: set.\"{k}\": not a key of the configuration{_near(k, known)}")
    disp = doc.get("dispersions", {})
    if not isinstance(disp, dict) or not disp:
        raise ConfigError(f"--dispersions {path}: no [dispersions.\"key\"] entries: nothing to disperse")
    known.update(_chosen_scenario_keys(disp))  # a choice's nominal run flies its first scenario
    items = [_parse_item(k, v, known, fixed) for k, v in disp.items()]
    paths = [d.path for d in items]
    for p in set(paths):
        if paths.count(p) > 1 and any(d.index is None for d in items if d.path == p):
            raise ConfigError(f"--dispersions {path}: {p} is dispersed twice (whole and by component)")
    _check_segments_of_choices(items, f"--dispersions {path}")
    req = doc.get("requirements")
    if req is not None:
        from ..analysis.requirements import parse_requirements
        parse_requirements(req)
    d = Dispersions(path, float(duration) if duration is not None else None, fixed, items, req, text,
                    seeds_noise=SEED_KEY not in fixed and SEED_KEY not in paths,
                    pass_rate_min=float(pass_rate_min) if pass_rate_min is not None else None)
    d.columns = [c for it in items for c in it.columns()]
    return d
