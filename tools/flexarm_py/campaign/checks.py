"""A campaign's dispersions checked before any run: the configuration at each end of every
distribution (the others nominal) must pass the programs' own readers (`--check-config`, as a run
would), so a distribution that reaches out of a key's range is refused naming the key."""

from __future__ import annotations

from pathlib import Path

from ..errors import FlexarmError
from .runner import CampaignSpec


def check_extremes(build: Path, spec: CampaignSpec) -> None:
    from ..runs.sil import check_programs
    from ..runs.sim import sim_program
    from ..runs.config import check, resolve_doc

    programs = ([([str(sim_program(build))], True)] if spec.transport == "inproc" else
                check_programs(build, "lockstep", spec.transport, None, None, None))
    base = Path(spec.base_path) if spec.base_path else None
    for d in spec.dispersions.items:
        for end in d.extremes():
            sets = dict(spec.dispersions.fixed)
            d.apply(sets, end)
            where = f"--dispersions {spec.dispersions.path}: dispersions.\"{d.key}\" reaches {end!r}"
            try:
                rc = resolve_doc(build, base, spec.base_doc, sets)
                check(rc, programs)
            except FlexarmError as e:
                hint = (" (an untruncated normal is checked at mean +- 6 sigma: give low and high)"
                        if d.dist == "normal" and "low" not in d.params else "")
                raise FlexarmError(f"{where}, which is refused{hint}:\n{e}", 2) from e
