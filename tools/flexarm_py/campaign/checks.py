"""A campaign's dispersions checked before any run: the configuration at each end of every
distribution (the others nominal; a segment key's in each chosen scenario) must pass the
programs' own readers (`--check-config`, as a run would: the reach and the limits of a
maneuver too), so a distribution that reaches out of a key's range is refused naming the key."""

from __future__ import annotations

from pathlib import Path

from ..errors import FlexarmError
from ..runs.scenarios import SCENARIO_KEY, segment_key
from .runner import CampaignSpec


def check_extremes(build: Path, spec: CampaignSpec) -> None:
    from ..runs.sil import check_programs
    from ..runs.sim import sim_program
    from ..runs.config import check, resolve_doc

    programs = ([([str(sim_program(build))], True)] if spec.transport == "inproc" else
                check_programs(build, "lockstep", spec.transport, None, None, None))
    base = Path(spec.base_path) if spec.base_path else None
    # With the scenario chosen per run, a segment key's ends are checked in every scenario.
    chosen = next((d.params["values"] for d in spec.dispersions.items if d.path == SCENARIO_KEY), [None])
    for d in spec.dispersions.items:
        for end, scenario in ((e, s) for e in d.extremes()
                              for s in (chosen if segment_key(d.path) is not None else [None])):
            sets = dict(spec.dispersions.fixed)
            if scenario is not None:
                sets[SCENARIO_KEY] = scenario
            d.apply(sets, end)
            where = (f"--dispersions {spec.dispersions.path}: dispersions.\"{d.key}\" reaches {end!r}"
                     + (f" in scenario {scenario}" if scenario is not None else ""))
            try:
                rc = resolve_doc(build, base, spec.base_doc, sets)
                check(rc, programs)
            except FlexarmError as e:
                hint = (" (an untruncated normal is checked at mean +- 6 sigma: give low and high)"
                        if d.dist == "normal" and "low" not in d.params else "")
                raise FlexarmError(f"{where}, which is refused{hint}:\n{e}", 2) from e
