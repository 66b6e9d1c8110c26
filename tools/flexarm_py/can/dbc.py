"""The CAN bus description (firmware/drivers/can/*.dbc) on the Python side: paths, loading, the
invariants the firmware relies on, the E2E CRC, decoding of frames for the tools, and the
C++ that the build generates from the DBC files.

The DBC files are the single source of the frame layout (docs/can.md): the firmware and the
plant pack and unpack with C code that `cantools generate_c_source` generates from them; the
metadata the C code does not carry (ids, E2E data ids, cycle times in ticks, heartbeat slots,
bit rates, signal ranges) reaches the C++ through `render_header`, and which SensorSample /
ActuatorCommand field (firmware/core/interfaces.hpp) each signal carries (attributes FlexarmCarries
on the frames, FlexarmField on the signals) through `render_frames`, the C++ between the
structs and the codec. SIGNAL_FIELDS and COMMAND_FRAMES are read from the same attributes.

Top level: standard library only (cantools is imported where it is used).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, Iterator, List, Mapping, Optional, Set, Tuple, TypeVar, Union

from ..supervisor import network
from ..paths import REPO

DBC_DIR: Path = REPO / "firmware" / "drivers" / "can"
PROFILES: Dict[str, Path] = {"fd": DBC_DIR / "flexarm.dbc", "classic": DBC_DIR / "flexarm_classic.dbc"}
#: Frames present in both profiles with the same id, length and signals (only the frame format,
#: the E2E data id and the SYNC cycle differ).
COMMON_FRAMES = ("RUN_CONTROL", "SYNC", "HB_FC", "HB_JD1", "HB_JD2", "HB_JD3", "HB_BASE", "HB_SGU",
                 "HB_PIEZO", "HB_GRIP")
FD_LENGTHS = (0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64)
DEFAULT_GROUP = network.CAN_GROUP
DEFAULT_PORT = network.CAN_PORT

#: Signals of the state and command frames that are protocol rather than values: the E2E header,
#: the encoding status, the actuator mode and the low bits of the tick.
PROTOCOL_SIGNALS = ("Crc", "Counter", "Status", "Mode", "TickLow")
#: Values of the frame attribute FlexarmCarries: the struct (firmware/core/interfaces.hpp) whose fields
#: the frame's signals carry (attribute FlexarmField per signal, e.g. "joint_angle[0]").
CARRIERS = ("SensorSample", "ActuatorCommand")
INTERFACES: Path = REPO / "firmware" / "core" / "interfaces.hpp"


def dbc_path(profile: str = "fd") -> Path:
    return PROFILES[profile]


def load(profile: str = "fd", path: Optional[Path] = None) -> Any:
    """The cantools database of a profile (or of an explicit DBC file), strict."""
    import cantools

    return cantools.database.load_file(str(path or PROFILES[profile]), strict=True)


# --- E2E (same definition as firmware/drivers/can/e2e.cpp) ---------------------------------------------

def _crc8_table() -> List[int]:
    table = []
    for b in range(256):
        c = b
        for _ in range(8):
            c = ((c << 1) ^ 0x1D) & 0xFF if c & 0x80 else (c << 1) & 0xFF
        table.append(c)
    return table


_CRC8_TABLE = _crc8_table()


def crc8_sae_j1850(data: Union[bytes, bytearray]) -> int:
    """CRC-8 SAE J1850: polynomial 0x1D, initial value 0xFF, final XOR 0xFF (AUTOSAR Crc_CalculateCRC8)."""
    c = 0xFF
    for b in data:
        c = _CRC8_TABLE[c ^ b]
    return c ^ 0xFF


def e2e_crc(data_id: int, frame: Union[bytes, bytearray]) -> int:
    """The E2E CRC of a frame: CRC-8 SAE J1850 over the data id (low byte, high byte) and bytes 1..n-1."""
    return crc8_sae_j1850(bytes([data_id & 0xFF, (data_id >> 8) & 0xFF]) + bytes(frame[1:]))


def e2e_protect(data_id: int, frame: bytearray, counter: int) -> bytearray:
    """Writes the rolling counter (byte 1, bits 0-3) and the CRC (byte 0) into frame, in place."""
    frame[1] = (frame[1] & 0xF0) | (counter & 0x0F)
    frame[0] = e2e_crc(data_id, frame)
    return frame


def data_id(message: Any) -> int:
    return int(message.dbc.attributes["E2E_DataID"].value)


# --- profile metadata and invariants -------------------------------------------------------

@dataclass
class FrameInfo:
    id: int
    name: str
    length: int
    fd: bool
    brs: bool
    cycle_ms: int
    period_ticks: int
    slot_ticks: int
    data_id: int
    sender: str


@dataclass
class ProfileInfo:
    name: str
    dbc_file: str
    tick_rate_hz: int
    nominal_bps: int
    data_bps: int
    frames: List[FrameInfo] = field(default_factory=list)


def _db_attr(db: Any, name: str, default: Optional[int] = None) -> int:
    attrs = db.dbc.attributes
    if name in attrs:
        return int(attrs[name].value)
    if default is None:
        raise ValueError(f"DBC attribute {name} missing")
    return default


def _msg_attr(message: Any, name: str, default: Any = 0) -> Any:
    attrs = message.dbc.attributes
    return attrs[name].value if name in attrs else default


def profile_info(profile: str, db: Any) -> ProfileInfo:
    rate = _db_attr(db, "FlexarmTickRateHz")
    nominal = _db_attr(db, "Baudrate")
    data = _db_attr(db, "BaudrateCANFD", nominal)
    info = ProfileInfo(profile, PROFILES[profile].name, rate, nominal, data)
    for m in db.messages:
        cycle = int(m.cycle_time or 0)
        period = cycle * rate // 1000
        brs = str(_msg_attr(m, "CANFD_BRS", "0")) == "1" if m.is_fd else False
        info.frames.append(FrameInfo(m.frame_id, m.name, m.length, bool(m.is_fd), brs, cycle, period,
                                     int(_msg_attr(m, "FlexarmSlotTicks", 0)), data_id(m), m.senders[0]))
    return info


def check_database(profile: str, db: Any) -> List[str]:
    """Violations of what the firmware and the bus budget assume about a profile's DBC."""
    problems: List[str] = []
    rate = _db_attr(db, "FlexarmTickRateHz")
    for m in db.messages:
        where = f"{PROFILES[profile].name}: {m.name}"
        sigs = {s.name: s for s in m.signals}
        crc, ctr = sigs.get("Crc"), sigs.get("Counter")
        if crc is None or (crc.start, crc.length, crc.byte_order, crc.is_signed) != (0, 8, "little_endian", False):
            problems.append(f"{where}: needs an unsigned Crc signal at 0|8 (Intel)")
        if ctr is None or (ctr.start, ctr.length, ctr.byte_order, ctr.is_signed) != (8, 4, "little_endian", False):
            problems.append(f"{where}: needs an unsigned Counter signal at 8|4 (Intel)")
        if m.is_extended_frame or m.frame_id > 0x7FF:
            problems.append(f"{where}: standard 11-bit ids only")
        if "E2E_DataID" not in m.dbc.attributes:
            problems.append(f"{where}: no E2E_DataID attribute")
        if len(m.senders) != 1:
            problems.append(f"{where}: exactly one sender per frame id (E2E counters and arbitration)")
        if profile == "fd":
            if not m.is_fd or str(_msg_attr(m, "CANFD_BRS", "0")) != "1" or m.length not in FD_LENGTHS:
                problems.append(f"{where}: FD profile frames are CAN FD with BRS and a valid FD length")
        elif m.is_fd or m.length > 8:
            problems.append(f"{where}: classical profile frames are classical CAN, at most 8 bytes")
        cycle = int(m.cycle_time or 0)
        if cycle and (cycle * rate) % 1000 != 0:
            problems.append(f"{where}: cycle time {cycle} ms is not a whole number of ticks at {rate} Hz")
        slot = int(_msg_attr(m, "FlexarmSlotTicks", 0))
        if cycle and slot >= cycle * rate // 1000:
            problems.append(f"{where}: FlexarmSlotTicks {slot} outside its period")
        for s in m.signals:
            if s.is_float and (s.length != 32 or s.scale != 1 or s.offset != 0):
                problems.append(f"{where}.{s.name}: float signals are unscaled IEEE float32")
    ids = [data_id(m) for m in db.messages if "E2E_DataID" in m.dbc.attributes]
    if len(ids) != len(set(ids)):
        problems.append(f"{PROFILES[profile].name}: E2E data ids not unique")
    return problems + check_fields(profile, db)


def check_common_frames(fd_db: Any, classic_db: Any) -> List[str]:
    problems: List[str] = []
    for name in COMMON_FRAMES:
        a, b = fd_db.get_message_by_name(name), classic_db.get_message_by_name(name)
        if (a.frame_id, a.length, a.senders) != (b.frame_id, b.length, b.senders):
            problems.append(f"{name}: id, length or sender differ between the profiles")
        sa = [(s.name, s.start, s.length, s.is_signed, s.scale, s.offset, s.unit) for s in a.signals]
        sb = [(s.name, s.start, s.length, s.is_signed, s.scale, s.offset, s.unit) for s in b.signals]
        if sa != sb:
            problems.append(f"{name}: signals differ between the profiles")
    fd_ids = {data_id(m) for m in fd_db.messages}
    if fd_ids & {data_id(m) for m in classic_db.messages}:
        problems.append("E2E data ids shared between the profiles (a frame of the wrong profile must fail its CRC)")
    return problems


# --- what the frames carry: SensorSample / ActuatorCommand fields -------------------------------

def frame_carrier(message: Any) -> str:
    """The struct whose fields a frame carries (attribute FlexarmCarries), "" for the other frames."""
    return str(_msg_attr(message, "FlexarmCarries", ""))


def signal_field(signal: Any) -> str:
    """The field a signal carries (attribute FlexarmField, e.g. "joint_angle[0]"), "" if none."""
    attrs = signal.dbc.attributes if signal.dbc is not None else {}
    return str(attrs["FlexarmField"].value) if "FlexarmField" in attrs else ""


def value_signals(message: Any) -> List[Any]:
    """The signals of a carrying frame that hold a field's value (all but PROTOCOL_SIGNALS)."""
    return [s for s in message.signals if s.name not in PROTOCOL_SIGNALS] if frame_carrier(message) else []


def struct_fields(struct: str) -> List[str]:
    """The physical (double) fields of a struct of firmware/core/interfaces.hpp, element by element
    ("joint_angle[0]"), in declaration order, without t_s (not transmitted: tick / rate)."""
    body = re.search(r"struct " + struct + r" \{(.*?)\n\};", INTERFACES.read_text(), re.S)
    if body is None:
        raise ValueError(f"struct {struct} not found in {INTERFACES.name}")
    out: List[str] = []
    for m in re.finditer(r"^\s*double (\w+)(?:\[(\d+)\])?", body.group(1), re.M):
        if m.group(1) != "t_s":
            out += [f"{m.group(1)}[{i}]" for i in range(int(m.group(2)))] if m.group(2) else [m.group(1)]
    return out


def _signal_fields_of(profile: str) -> Dict[str, Dict[str, str]]:
    return {m.name: {s.name: signal_field(s) for s in value_signals(m)}
            for m in load(profile).messages if frame_carrier(m)}


def _command_frames_of(profile: str) -> Tuple[str, ...]:
    return tuple(m.name for m in load(profile).messages if frame_carrier(m) == "ActuatorCommand")


_V = TypeVar("_V")


class _PerProfile(Mapping[str, _V]):
    """profile -> value, read from the profile's DBC file at first use (so that importing this
    module needs no cantools)."""

    def __init__(self, make: Callable[[str], _V]) -> None:
        self._make = make
        self._cache: Dict[str, _V] = {}

    def __getitem__(self, profile: str) -> _V:
        if profile not in PROFILES:
            raise KeyError(profile)
        if profile not in self._cache:
            self._cache[profile] = self._make(profile)
        return self._cache[profile]

    def __iter__(self) -> Iterator[str]:
        return iter(PROFILES)

    def __len__(self) -> int:
        return len(PROFILES)


#: profile -> frame -> signal -> the field it carries, for the frames that carry the sample or
#: the command (FlexarmCarries), in DBC order: the FlexarmField attributes of the DBC files.
SIGNAL_FIELDS: Mapping[str, Dict[str, Dict[str, str]]] = _PerProfile(_signal_fields_of)
#: profile -> the frames that carry the actuator command (the others of SIGNAL_FIELDS: the sample).
COMMAND_FRAMES: Mapping[str, Tuple[str, ...]] = _PerProfile(_command_frames_of)


def _check_frame_fields(where: str, m: Any, valid: Dict[str, List[str]]) -> List[str]:
    carrier = frame_carrier(m)
    if carrier and carrier not in CARRIERS:
        return [f"{where}: FlexarmCarries {carrier!r} is none of {', '.join(CARRIERS)}"]
    names = {s.name for s in m.signals}
    values = {s.name for s in value_signals(m)}
    problems = [f"{where}.{s.name}: FlexarmField on a signal that carries no field"
                for s in m.signals if signal_field(s) and s.name not in values]
    for s in value_signals(m):
        if signal_field(s) not in valid[carrier]:
            problems.append(f"{where}.{s.name}: FlexarmField {signal_field(s)!r} is not a field of {carrier}")
    if carrier and "Status" not in names:
        problems.append(f"{where}: a frame that carries {carrier} needs a Status signal")
    if "Mode" in names and carrier != "ActuatorCommand":
        problems.append(f"{where}: only frames that carry ActuatorCommand have a Mode signal")
    return problems


def check_fields(profile: str, db: Any) -> List[str]:
    """Every value signal of a carrying frame names a field of its struct; together the signals
    carry every field of SensorSample and ActuatorCommand exactly once."""
    valid = {c: struct_fields(c) for c in CARRIERS}
    problems: List[str] = []
    for m in db.messages:
        problems += _check_frame_fields(f"{PROFILES[profile].name}: {m.name}", m, valid)
    for c in CARRIERS:
        carried = [signal_field(s) for m in db.messages if frame_carrier(m) == c for s in value_signals(m)]
        if sorted(carried) != sorted(valid[c]):
            problems.append(f"{PROFILES[profile].name}: the signals do not carry every field of {c} exactly once")
    return problems


# --- the ids the C++ names ---------------------------------------------------------------------

#: CANopen COB-IDs: a function code above a 7-bit node id.
NODE_ID_BITS = 7


@dataclass
class BusIds:
    sync: int
    run_control: int
    heartbeat_base: int             # heartbeat of node n: heartbeat_base + n
    pdo_function_codes: List[int]   # state / command frames of node n: code + n
    nodes: Dict[str, int]           # NodeId of the DBC nodes that have one


def _node_ids(db: Any) -> Dict[str, int]:
    return {n.name: int(n.dbc.attributes["NodeId"].value) for n in db.nodes
            if n.dbc is not None and "NodeId" in n.dbc.attributes}


def is_heartbeat(message: Any) -> bool:
    """The heartbeat of a node: the frame HB_<node> sent by that node."""
    return bool(message.name == f"HB_{message.senders[0]}")


def bus_ids(dbs: Dict[str, Any]) -> Tuple[BusIds, List[str]]:
    """The shared ids of both profiles and where a heartbeat or a state / command frame is not
    function code + NodeId of its sender (one heartbeat base for all nodes, the same NodeIds in
    both profiles)."""
    problems: List[str] = []
    if _node_ids(dbs["fd"]) != _node_ids(dbs["classic"]):
        problems.append("NodeId: the profiles give the nodes different ids")
    bases: Set[int] = set()
    codes: Set[int] = set()
    for p, db in dbs.items():
        nodes = _node_ids(db)
        for m in db.messages:
            sender = m.senders[0]
            if not is_heartbeat(m) and not frame_carrier(m):
                continue
            code = m.frame_id - nodes.get(sender, 0)
            (bases if is_heartbeat(m) else codes).add(code)
            if nodes.get(sender, 0) == 0 or code % (1 << NODE_ID_BITS) != 0:
                problems.append(f"{PROFILES[p].name}: {m.name}: id is not a function code + the NodeId of {sender}")
    if len(bases) != 1:
        problems.append("heartbeats: not one base id (base + NodeId) for every node of both profiles")
    fd = dbs["fd"]
    ids = BusIds(fd.get_message_by_name("SYNC").frame_id, fd.get_message_by_name("RUN_CONTROL").frame_id,
                 min(bases, default=0), sorted(codes), _node_ids(fd))
    return ids, problems


# --- the generated C++ -------------------------------------------------------------------------

def _cxx_double(x: float) -> str:
    r = repr(float(x))
    return r if ("e" in r or "." in r or "inf" in r or "nan" in r) else r + ".0"


def checked_databases() -> Tuple[Dict[str, Any], BusIds]:
    """Both profiles' databases and their shared ids, or FlexarmError if a DBC check fails."""
    dbs = {p: load(p) for p in PROFILES}
    ids, problems = bus_ids(dbs)
    problems += [x for p, db in dbs.items() for x in check_database(p, db)]
    problems += check_common_frames(dbs["fd"], dbs["classic"])
    if problems:
        from ..errors import FlexarmError
        raise FlexarmError("DBC check failed:\n  " + "\n  ".join(problems))
    return dbs, ids


def _generated_banner(what: str) -> List[str]:
    return [f"// {what}.", "// Generated by `tools/flexarm can codegen` from firmware/drivers/can/flexarm.dbc and",
            "// firmware/drivers/can/flexarm_classic.dbc. Do not edit: change the DBC files."]


def _render_shared(dbs: Dict[str, Any], ids: BusIds) -> List[str]:
    def most(carrier: str) -> int:
        return max(sum(frame_carrier(m) == carrier for m in db.messages) for db in dbs.values())
    codes = ", ".join(f"0x{c:03X}u" for c in ids.pdo_function_codes)
    nodes = ", ".join(f"k{name.capitalize()} = {n}" for name, n in sorted(ids.nodes.items(), key=lambda x: x[1]))
    return ["// The CANopen-style node ids (NodeId of the DBC nodes).",
            f"enum class Node : std::uint8_t {{ {nodes} }};",
            "// CANopen-style ids of both profiles: heartbeat kHeartbeatBase + node id, the state and",
            "// command frames of a node one of kPdoFunctionCodes + node id (kNodeIdMask).",
            f"inline constexpr std::uint32_t kSyncId = 0x{ids.sync:03X}u;",
            f"inline constexpr std::uint32_t kRunControlId = 0x{ids.run_control:03X}u;",
            f"inline constexpr std::uint32_t kHeartbeatBase = 0x{ids.heartbeat_base:03X}u;",
            f"inline constexpr std::uint32_t kPdoFunctionCodes[] = {{{codes}}};",
            f"inline constexpr std::uint32_t kNodeIdMask = 0x{(1 << NODE_ID_BITS) - 1:02X}u;",
            "// Frames of a sample / of a command, the most of both profiles.",
            f"inline constexpr std::size_t kMaxSampleFrames = {most('SensorSample')};",
            f"inline constexpr std::size_t kMaxCommandFrames = {most('ActuatorCommand')};", ""]


def _render_profile(p: str, db: Any) -> List[str]:
    info = profile_info(p, db)
    out = [f"namespace {p} {{", "", "inline constexpr FrameSpec kFrames[] = {"]
    for f in info.frames:
        out.append(f'    {{0x{f.id:03X}u, "{f.name}", {f.length}u, {str(f.fd).lower()}, {str(f.brs).lower()}, '
                   f'{f.cycle_ms}u, {f.period_ticks}u, {f.slot_ticks}u, 0x{f.data_id:04X}u, "{f.sender}"}},')
    out.append("};")
    out.append(f'inline constexpr ProfileSpec kProfile{{"{p}", "{info.dbc_file}", {info.tick_rate_hz}u, '
               f'{info.nominal_bps}u, {info.data_bps}u, kFrames, sizeof(kFrames) / sizeof(kFrames[0])}};')
    out.append("")
    for m in db.messages:
        out.append(f"namespace {m.name} {{")
        out.append(f"inline constexpr std::uint32_t kId = 0x{m.frame_id:03X}u;")
        out.append(f"inline constexpr std::uint16_t kDataId = 0x{data_id(m):04X}u;")
        out.append(f"inline constexpr std::uint8_t kLength = {m.length}u;")
        for s in m.signals:
            lo = s.minimum if s.minimum is not None else 0.0
            hi = s.maximum if s.maximum is not None else 0.0
            out.append(f'inline constexpr SignalSpec {s.name}{{"{s.name}", {s.start}u, {s.length}u, '
                       f'{str(s.is_signed).lower()}, {str(s.is_float).lower()}, {_cxx_double(s.scale)}, '
                       f'{_cxx_double(s.offset)}, {_cxx_double(lo)}, {_cxx_double(hi)}}};')
        out.append(f"}}  // namespace {m.name}")
    out += [f"}}  // namespace {p}", ""]
    return out


def render_header() -> str:
    """C++ metadata of both profiles (shared ids, frames and signals), for firmware/drivers/can
    (can_profile.hpp types)."""
    dbs, ids = checked_databases()
    out = _generated_banner("CAN metadata") + [
        "#pragma once", "", "#include <cstddef>", "#include <cstdint>", "", '#include "drivers/can/can_profile.hpp"', "",
        "namespace flexarm::can::dbc {", ""]
    out += _render_shared(dbs, ids)
    for p, db in dbs.items():
        out += _render_profile(p, db)
    out.append("}  // namespace flexarm::can::dbc")
    return "\n".join(out) + "\n"


def _c_names(p: str, m: Any) -> Tuple[str, str, str]:
    """cantools' C prefix of a frame ("flexarm_jd1_state"), the C++ function prefix of the
    frame ("fd_jd1_state") and the frame's metadata namespace ("dbc::fd::JD1_STATE")."""
    from cantools.database.can.c_source import camel_to_snake_case

    snake = camel_to_snake_case(m.name)
    return f"{PROFILES[p].stem}_{snake}", f"{p}_{snake}", f"dbc::{p}::{m.name}"


def _render_tx(p: str, m: Any) -> List[str]:
    from cantools.database.can.c_source import camel_to_snake_case

    c, fn, spec = _c_names(p, m)
    names = {s.name for s in m.signals}
    out = [f"bool {fn}_tx(const {frame_carrier(m)}& v, E2eTx& tx, CanFrame& f) {{", f"  {c}_t m{{}};", "  Encode e;"]
    if "TickLow" in names:
        out.append("  m.tick_low = low16(v.tick);")
    if "Mode" in names:
        out.append("  m.mode = mode_bits(v.mode);")
    for s in value_signals(m):
        sn = camel_to_snake_case(s.name)
        out.append(f"  m.{sn} = {c}_{sn}_encode(e(v.{signal_field(s)}, {spec}::{s.name}));")
    fd = str(bool(m.is_fd)).lower()
    return out + ["  m.status = e.status;", f"  return finish({c}_pack, m, {spec}::kId, {fd}, tx, f);", "}"]


def _render_rx(p: str, m: Any) -> List[str]:
    from cantools.database.can.c_source import camel_to_snake_case

    c, fn, spec = _c_names(p, m)
    names = {s.name for s in m.signals}
    out = [f"bool {fn}_rx(const CanFrame& f, {frame_carrier(m)}& v, Meta& meta) {{", f"  {c}_t m{{}};",
           f"  if ({c}_unpack(&m, f.data, f.len) != 0) return false;", "  const Decode d{m.status};"]
    for s in value_signals(m):
        sn = camel_to_snake_case(s.name)
        out.append(f"  v.{signal_field(s)} = d({c}_{sn}_decode(m.{sn}), {spec}::{s.name});")
    out.append("  meta.status = m.status;")
    if "TickLow" in names:
        out += ["  meta.tick_low = m.tick_low;", "  meta.has_tick_low = true;"]
    if "Mode" in names:
        out.append("  meta.mode = m.mode;")
    return out + ["  return true;", "}"]


def _render_tables(p: str, db: Any) -> List[str]:
    out = [f"const HeartbeatDef k{p.capitalize()}Heartbeats[] = {{"]
    for m in db.messages:
        if is_heartbeat(m):
            c, _, spec = _c_names(p, m)
            out.append(f"    {{{spec}::kId, hb_tx<{c}_t, {c}_pack>, hb_rx<{c}_t, {c}_unpack>}},")
    out.append("};")
    for carrier, table in zip(CARRIERS, ("Sample", "Command")):
        out.append(f"const FrameDef<{carrier}> k{p.capitalize()}{table}[] = {{")
        for m in db.messages:
            if frame_carrier(m) == carrier:
                _, fn, spec = _c_names(p, m)
                out.append(f"    {{{spec}::kId, {fn}_tx, {fn}_rx}},")
        out.append("};")
    return out


def render_frames() -> str:
    """The C++ between SensorSample / ActuatorCommand and the cantools codec, frame by frame:
    a pack (tx) and an unpack (rx) function per carrying frame and the tables kFdSample,
    kFdCommand, kClassicSample, kClassicCommand (frames in DBC order), and the heartbeat tables
    kFdHeartbeats, kClassicHeartbeats. Included by firmware/drivers/can/can_messages.cpp, whose helpers
    (Encode, Decode, Meta, FrameDef, HeartbeatDef, hb_tx, hb_rx, finish, low16, mode_bits) it uses."""
    dbs, _ = checked_databases()
    out = _generated_banner("SensorSample / ActuatorCommand <-> frames") + [
        "// Included by can_messages.cpp inside its anonymous namespace.", ""]
    for p, db in dbs.items():
        for m in db.messages:
            if frame_carrier(m):
                out += [f"// {PROFILES[p].name} {m.name}: {frame_carrier(m)}"] + _render_tx(p, m) + _render_rx(p, m)
                out.append("")
        out += _render_tables(p, db) + [""]
    return "\n".join(out)


# --- decoding for the tools -------------------------------------------------------------------

@dataclass
class Decoded:
    name: Optional[str]                 # None: id unknown to the profile's DBC
    signals: Dict[str, Any]
    units: Dict[str, str]
    e2e: str                            # "ok", "crc", "len" (wrong length) or "-" (not decoded)
    error: Optional[str] = None


class BusDecoder:
    """Decodes python-can messages with the DBC of their profile: CAN FD frames with flexarm.dbc,
    classical frames with flexarm_classic.dbc (profile "auto"), or one given DBC."""

    def __init__(self, profile: str = "auto", dbc: Optional[Path] = None) -> None:
        if dbc is not None:
            db = load(path=dbc)
            self._dbs: Dict[bool, Any] = {True: db, False: db}
        elif profile == "auto":
            self._dbs = {True: load("fd"), False: load("classic")}
        else:
            db = load(profile)
            self._dbs = {True: db, False: db}

    def decode(self, msg: Any) -> Decoded:
        db = self._dbs[bool(msg.is_fd)]
        try:
            m = db.get_message_by_frame_id(msg.arbitration_id)
        except KeyError:
            return Decoded(None, {}, {}, "-")
        data = bytes(msg.data)
        if len(data) != m.length:
            return Decoded(m.name, {}, {}, "len", f"{len(data)} bytes, DBC says {m.length}")
        try:
            values = m.decode(data, decode_choices=True, scaling=True)
        except Exception as e:  # cantools raises several error types
            return Decoded(m.name, {}, {}, "-", str(e))
        e2e = "ok" if e2e_crc(data_id(m), data) == data[0] else "crc"
        return Decoded(m.name, dict(values), {s.name: s.unit or "" for s in m.signals}, e2e)


def format_value(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.9g}"
    return str(v)


def format_decoded(msg: Any, d: Decoded) -> str:
    head = f"{msg.timestamp:17.6f} {msg.arbitration_id:03X} {'FD ' if msg.is_fd else 'CAN'} {len(msg.data):2d}"
    if d.name is None:
        return f"{head} <unknown id> {bytes(msg.data).hex()}"
    if d.error:
        return f"{head} {d.name} <not decodable: {d.error}> {bytes(msg.data).hex()}"
    body = " ".join(f"{k}={format_value(v)}{(' ' + d.units[k]) if d.units.get(k) else ''}"
                    for k, v in d.signals.items() if k != "Crc")
    return f"{head} {d.name:<12} e2e={d.e2e:<3} {body}"


@dataclass
class DecodeSummary:
    frames: int = 0
    decoded: int = 0
    unknown: Dict[int, int] = field(default_factory=dict)
    undecodable: int = 0
    e2e_bad: int = 0
    per_name: Dict[str, int] = field(default_factory=dict)

    def add(self, msg: Any, d: Decoded) -> None:
        self.frames += 1
        if d.name is None:
            self.unknown[msg.arbitration_id] = self.unknown.get(msg.arbitration_id, 0) + 1
            return
        if d.error:
            self.undecodable += 1
            return
        self.decoded += 1
        self.per_name[d.name] = self.per_name.get(d.name, 0) + 1
        if d.e2e != "ok":
            self.e2e_bad += 1

    def lines(self) -> List[str]:
        unknown = sum(self.unknown.values())
        ids = ", ".join(f"0x{i:03X} x{n}" for i, n in sorted(self.unknown.items()))
        out = [f"frames: {self.frames}, decoded: {self.decoded}, unknown ids: {unknown}"
               + (f" ({ids})" if ids else "") + f", undecodable: {self.undecodable}, e2e crc errors: {self.e2e_bad}"]
        if self.per_name:
            out.append("per frame: " + ", ".join(f"{k} {v}" for k, v in sorted(self.per_name.items())))
        return out

