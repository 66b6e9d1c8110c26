"""`campaign rerun DIR INDEX`: one run of a campaign again, from (seed, index) alone, with its
full logs, checked against the table's log_digest."""

from __future__ import annotations

from pathlib import Path

from ..errors import FlexarmError
from .runner import CampaignSpec, run_one


def recorded_row(directory: Path, index: int) -> dict[str, object]:
    from .results import read_results

    table = read_results(directory)
    rows = [] if table is None else [r for r in table.select(["index", "status", "log_digest"]).to_pylist()
                                     if r["index"] == index]
    if not rows:
        raise FlexarmError(f"{directory}: run {index} is not in the table (resume the campaign first?)", 2)
    row: dict[str, object] = rows[0]
    return row


def rerun(directory: Path, spec: CampaignSpec, index: int, transport: str, out: Path, build: Path) -> int:
    if not 0 <= index < spec.runs:
        raise FlexarmError(f"INDEX {index}: the campaign has runs 0..{spec.runs - 1}", 2)
    want = recorded_row(directory, index)
    row, metrics = run_one(spec, index, build, out=out, transport=transport)
    if metrics is None:
        print(f"run {index}: {row['status']} (the table says: {want['status']})")
        return 0 if row["status"] == want["status"] else 1
    digest = row["log_digest"]
    print(f"run {index}: seed {row['seed']}, log_digest {digest}; full logs in {out}")
    from ..report import write_animation
    write_animation(out, out / str(metrics["configuration"].get("log") or "sim.lcmlog"), build)  # SIL or in process
    print(f"animation: {out / 'arm.gif'}, filmstrip: {out / 'plots' / 'filmstrip.png'}")
    if transport == "can" and spec.transport != "can":
        print("over CAN the commands are float32 on the bus: its own digest, not the table's (by design)")
        return 0
    if digest == want["log_digest"]:
        print(f"identical to the campaign's run {index} (log_digest {want['log_digest']})")
        return 0
    print(f"DIFFERS from the campaign's run {index}: log_digest {want['log_digest']} in the table")
    return 1
