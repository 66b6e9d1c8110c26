"""One value per network default: the Python side (tools/flexarm_py/supervisor/network.py), the C++ side
and config/paper.toml agree. The C++ built-in defaults equal paper.toml in every key
(tests/cpp/test_config.cpp, Config.ShippedPaperFileStatesEveryDefault); this closes the
triangle, and no Python source outside network.py spells an address."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
from flexarm_py.supervisor import network  # noqa: E402


def test_paper_toml_states_the_python_defaults() -> None:
    cfg = tomllib.loads((REPO / "config" / "paper.toml").read_text())
    assert cfg["transport"]["lcm_url"] == network.LCM_URL
    assert cfg["transport"]["can"]["group"] == network.CAN_GROUP
    assert cfg["transport"]["can"]["port"] == network.CAN_PORT
    assert cfg["transport"]["peer_timeout_s"] == network.PEER_TIMEOUT_S


def test_the_cxx_defaults_are_the_same_literals() -> None:
    lcm = (REPO / "firmware" / "drivers" / "lcm" / "lcm_messages.hpp").read_text()
    udp = (REPO / "firmware" / "drivers" / "can" / "udp_multicast_bus.hpp").read_text()
    assert f'kDefaultLcmUrl = "{network.LCM_URL}"' in lcm
    assert f'kDefaultGroup = "{network.CAN_GROUP}"' in udp
    assert f"kDefaultPort = {network.CAN_PORT};" in udp
    transport = (REPO / "firmware" / "config" / "transport_config.hpp").read_text()
    assert f"kDefaultPeerTimeoutS = {network.PEER_TIMEOUT_S};" in transport


def test_no_other_source_states_the_peer_timeout() -> None:
    """The peer timeout's default is one constant per language: no `peer_timeout_s = 2.0` or
    `.get("peer_timeout_s", 2.0)` elsewhere."""
    spelled = re.compile(r"peer[-_]timeout[^\n]{0,40}\b2\.0\b")
    homes = {"tools/flexarm_py/supervisor/network.py", "firmware/config/transport_config.hpp"}
    offenders = [rel for top in ("tools/flexarm_py", "firmware", "plant_sil")
                 for p in (REPO / top).rglob("*") if p.suffix in (".py", ".hpp", ".cpp")
                 for rel in [str(p.relative_to(REPO))] if rel not in homes and spelled.search(p.read_text())]
    assert offenders == []


def test_no_other_python_source_spells_an_address() -> None:
    addresses = re.compile(r"239\.\d+\.\d+\.\d+")
    offenders = [str(p.relative_to(REPO)) for p in (REPO / "tools" / "flexarm_py").rglob("*.py")
                 if p.name != "network.py" and addresses.search(p.read_text())]
    assert offenders == []
