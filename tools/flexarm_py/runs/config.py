"""The configuration a run-like command (`run`, `sim`, `compare`) runs with, resolved and
validated before anything starts, so that a bad one leaves no run directory behind.

    --config FILE          the base (absent: the paper scenario, config/paper.toml's defaults)
    --faults FILE          a fragment of [faults] / [safety] only
    --requirements FILE    a fragment of [requirements] only (flexarm_py/analysis/requirements.py)
    --set KEY=VALUE        one key (repeatable, applied last, in order), VALUE a TOML value or a
                           bare word (a string)

Fragments and overrides give one document, written as RUN/config.toml (the processes read
that, and `rerun` can too); without any, the processes read the base file itself. The AVSC gain
(config/gain_table.hpp): the compiled-in one when the document's design is the compiled one,
else a gain table designed here (flexarm_py/analysis/gains.py) into RUN/avsc_gain.json and given to the
controller with --gain. Validation is the programs' own (`--check-config`: the same readers as
at boot), run on a staged copy before the run directory exists.
"""

from __future__ import annotations

import json
import re
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional, Sequence

from ..errors import ConfigError, FlexarmError

_BARE_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_\-]*$")
_KEY = re.compile(r"[A-Za-z0-9_\-]+(\.[A-Za-z0-9_\-]+)*$")


def read_toml(path: Path, what: str) -> tuple[str, dict[str, Any]]:
    """A TOML file's text and document; errors name the option, the file and the line."""
    import tomllib

    try:
        text = path.read_text()
    except IsADirectoryError as e:
        raise ConfigError(f"{what} {path}: is a directory (expected a TOML file)") from e
    except FileNotFoundError as e:
        raise ConfigError(f"{what} {path}: no such file") from e
    except OSError as e:
        raise ConfigError(f"{what} {path}: cannot read: {e.strerror or e}") from e
    except UnicodeDecodeError as e:
        raise ConfigError(f"{what} {path}: not UTF-8 text ({e.reason} at byte {e.start})") from e
    try:
        return text, tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:  # its message ends "(at line L, column C)"
        raise ConfigError(f"{what} {path}: not valid TOML: {e}") from e


def parse_set(item: str) -> tuple[str, Any]:
    """KEY=VALUE of --set: a dotted key and a TOML value (a bare word is a string)."""
    import tomllib

    key, eq, value = item.partition("=")
    key, value = key.strip(), value.strip()
    if not eq or not key or not value:
        raise FlexarmError(f"--set {item!r}: expected KEY=VALUE, e.g. --set plant.modal_damping_ratio=0.004")
    if not _KEY.match(key):
        raise FlexarmError(f"--set {item!r}: {key!r} is not a dotted key such as controller.lqr.R_diag")
    try:
        return key, tomllib.loads(f"v = {value}")["v"]
    except tomllib.TOMLDecodeError:
        if _BARE_WORD.match(value):
            return key, value
        raise FlexarmError(f"--set {item!r}: {value!r} is not a TOML value (a number, true/false, "
                           "\"text\", [1.0, 2.0] or a bare word)") from None


def _set_key(doc: dict[str, Any], key: str, value: Any, item: str) -> None:
    parts = key.split(".")
    table = doc
    for i, part in enumerate(parts[:-1]):
        nxt = table.setdefault(part, {})
        if not isinstance(nxt, dict):
            raise FlexarmError(f"--set {item!r}: {'.'.join(parts[:i + 1])} is a value, not a table")
        table = nxt
    if isinstance(table.get(parts[-1]), dict):
        raise FlexarmError(f"--set {item!r}: {key} is a table; set one of its keys")
    table[parts[-1]] = value


def _merge(doc: dict[str, Any], frag: dict[str, Any], where: str, path: str = "") -> None:
    """frag into doc; the same key in both is an error naming it (no silent precedence)."""
    for k, v in frag.items():
        dotted = f"{path}{k}"
        if k not in doc:
            doc[k] = v
        elif isinstance(doc[k], dict) and isinstance(v, dict):
            _merge(doc[k], v, where, dotted + ".")
        else:
            raise FlexarmError(f"{where} and the configuration both set {dotted}: put it in one of them")


@dataclass
class Fragment:
    """A --faults or --requirements file: the tables it may hold."""
    flag: str
    path: Path
    tables: tuple[str, ...]


def merge_fragment(doc: dict[str, Any], frag: Fragment) -> None:
    """frag's file into doc: only its tables, and no key that doc sets too."""
    fdoc = read_toml(frag.path, frag.flag)[1]
    other = sorted(set(fdoc) - set(frag.tables))
    if other:
        allowed = " and ".join(f"[{t}]" for t in frag.tables)
        raise FlexarmError(f"{frag.flag} {frag.path}: only {allowed} belong there, not {', '.join(other)}")
    _merge(doc, fdoc, f"{frag.flag} {frag.path}")


@dataclass
class RunConfig:
    base: Optional[Path]
    doc: dict[str, Any]
    merged: bool                # fragments or overrides: the document is written out
    overrides: list[str] = field(default_factory=list)
    sources: list[str] = field(default_factory=list)   # "--faults F", "--set" ...: what was merged
    checked: set[str] = field(default_factory=set)      # the command lines check() accepted it for
    design_hash: str = ""
    gain_table: Optional[dict[str, Any]] = None   # None: the compiled-in gain is the design's
    path: Optional[Path] = None       # what the processes read (after materialize)
    gain_path: Optional[Path] = None

    def config_argv(self) -> list[str]:
        argv: list[str] = []
        if self.path is not None:
            argv += ["--config", str(self.path.resolve())]
        return argv

    def gain_argv(self) -> list[str]:
        return ["--gain", str(self.gain_path.resolve())] if self.gain_path is not None else []

    def requirements(self) -> Optional[Any]:
        """The document's [requirements], or None."""
        return self.doc.get("requirements")

    def info(self) -> dict[str, Any]:
        """For metrics.json configuration and the report: where the configuration came from."""
        return {"overrides": list(self.overrides), "avsc_design_hash": self.design_hash,
                "avsc_gain": "compiled in" if self.gain_table is None else "gain table avsc_gain.json"}


def compiled_design_hash(build: Path) -> str:
    """The design hash of the gain compiled into the build tree (written there by the build)."""
    path = build / "generated" / "avsc_gain.json"
    try:
        return str(json.loads(path.read_text())["design_hash"])
    except (OSError, ValueError, KeyError) as e:
        raise FlexarmError(f"{path}: the build's gain record is missing or unreadable ({e}); rebuild") from e


def resolve(build: Path, config: Optional[Path], sets: Sequence[str] = (), fragments: Sequence[Fragment] = (),
            extra: Optional[dict[str, Any]] = None) -> RunConfig:
    """The document of --config + fragments + --set (+ extra, a command's own overrides) and the
    gain it needs. Nothing is written. Every refusal is a bad configuration (exit 2)."""
    compiled = compiled_design_hash(build)
    try:
        return _resolve(compiled, config, sets, fragments, extra)
    except FlexarmError as e:
        from ..exit_codes import BAD_CONFIGURATION, TOOL_ERROR
        if e.exit_code != TOOL_ERROR:
            raise
        raise FlexarmError(str(e), BAD_CONFIGURATION) from e


def _resolve(compiled: str, config: Optional[Path], sets: Sequence[str], fragments: Sequence[Fragment],
             extra: Optional[dict[str, Any]]) -> RunConfig:
    doc: dict[str, Any] = read_toml(config, "--config")[1] if config is not None else {}
    for frag in fragments:
        merge_fragment(doc, frag)
    overrides: list[str] = []
    for item in sets:
        key, value = parse_set(item)
        _set_key(doc, key, value, item)
        overrides.append(f"{key}={value!r}" if isinstance(value, str) else item.strip())
    sources = [f"{f.flag} {f.path}" for f in fragments] + (["--set"] if sets else [])
    return _finish(compiled, config, doc, extra, overrides, sources, bool(fragments or sets))


def resolve_doc(build: Path, base: Optional[Path], doc: dict[str, Any], extra: dict[str, Any]) -> RunConfig:
    """A run of a campaign: its base document (already read from `base`) with the drawn keys."""
    import copy

    from . import scenarios

    try:
        doc = copy.deepcopy(doc)
        extra = scenarios.apply(doc, extra)  # the scenario, a segment's key: not dotted paths
        return _finish(compiled_design_hash(build), base, doc, extra, [], ["dispersions"], True)
    except FlexarmError as e:
        from ..exit_codes import BAD_CONFIGURATION
        raise FlexarmError(str(e), BAD_CONFIGURATION) from e


def _finish(compiled: str, config: Optional[Path], doc: dict[str, Any], extra: Optional[dict[str, Any]],
            overrides: list[str], sources: list[str], merged: bool) -> RunConfig:
    from ..analysis.gains import design_gain, design_hash, design_of, to_json

    for key, value in (extra or {}).items():
        _set_key(doc, key, value, f"{key}={value}")
    rc = RunConfig(base=config, doc=doc, merged=merged or bool(extra), overrides=overrides, sources=sources)
    if rc.requirements() is not None:
        from ..analysis.requirements import parse_requirements
        parse_requirements(rc.requirements())  # refused now, naming the requirement
    try:
        design = design_of(doc)
    except FlexarmError as e:
        raise FlexarmError(f"{config or 'the configuration'}: {e}") from e
    rc.design_hash = f"{design_hash(design):016x}"
    if rc.design_hash != compiled:  # only then is the LQR solved (a campaign resolves every run)
        rc.gain_table = to_json(design_gain(design), str(config) if config else "built-in paper defaults")
    return rc



def merged_text(rc: RunConfig) -> str:
    """The text of a merged document's config.toml (its sources as comments, then the document)."""
    import tomli_w

    head = f"# --config {rc.base}\n" if rc.base else "# the paper scenario's defaults\n"
    head += "".join(f"# --set {o}\n" for o in rc.overrides)
    return head + tomli_w.dumps(rc.doc)


def config_text(rc: RunConfig) -> str:
    """The configuration text the programs read for rc: the merged document, the base file, or
    "" (the built-in defaults)."""
    if rc.merged:
        return merged_text(rc)
    return rc.base.read_text() if rc.base is not None else ""


def label(rc: RunConfig) -> str:
    """The configuration's name in messages: its base and what was merged into it."""
    return str(rc.base or "the paper scenario") + "".join(f" + {src}" for src in rc.sources)


def _write(rc: RunConfig, into: Path) -> tuple[Optional[Path], Optional[Path]]:
    config = rc.base
    if rc.merged:
        config = into / "config.toml"
        config.write_text(merged_text(rc))
    gain = None
    if rc.gain_table is not None:
        gain = into / "avsc_gain.json"
        gain.write_text(json.dumps(rc.gain_table, indent=2) + "\n")
    return config, gain


def check(rc: RunConfig, programs: Sequence[tuple[Sequence[str], bool]]) -> None:
    """Runs each program (argv without --config / --gain; True if it runs a controller, which
    takes the gain) with --check-config on a staged copy of the configuration: its boot-time
    readers refuse what it would refuse, naming the key."""
    name = label(rc)
    with tempfile.TemporaryDirectory(prefix="flexarm-config-") as tmp:
        config, gain = _write(rc, Path(tmp))
        for argv, controller in programs:
            if " ".join(argv) in rc.checked:
                continue
            cmd = [*argv, "--check-config"]
            if config is not None:
                cmd += ["--config", str(config)]
            if gain is not None and controller:
                cmd += ["--gain", str(gain)]
            r = subprocess.run(cmd, capture_output=True, text=True)
            if r.returncode != 0:
                msg = r.stderr.strip().replace(str(config), name)
                from ..exit_codes import BAD_CONFIGURATION
                raise FlexarmError(f"the configuration is refused before anything starts:\n{msg}",
                                   r.returncode if r.returncode == BAD_CONFIGURATION else BAD_CONFIGURATION)
            rc.checked.add(" ".join(argv))


def materialize(rc: RunConfig, out: Path) -> RunConfig:
    """Writes the run's config.toml (when merged) and avsc_gain.json (when needed) into out."""
    out.mkdir(parents=True, exist_ok=True)
    rc.path, rc.gain_path = _write(rc, out)
    return rc
