"""The run's network defaults on the Python side: the LCM URL, the udp_multicast CAN group and
port, and the peer timeout. The C++ defaults (firmware/drivers/lcm/lcm_messages.hpp, firmware/drivers/can/
udp_multicast_bus.hpp) and config/paper.toml state the same values; tests/py/test_network_defaults.py
holds the three together. Every address is multicast that stays on the host or in the run's
private namespace (TTL 0 for LCM).

Standard library only (imported for --help before any venv exists).
"""

LCM_URL = "udpm://239.255.76.67:7667?ttl=0"
PEER_TIMEOUT_S = 2.0  # [transport] peer_timeout_s: a peer silent this long is lost
CAN_GROUP = "239.74.163.2"
CAN_PORT = 43113
