"""The run's network defaults on the Python side: the LCM URL and the udp_multicast CAN group and
port. The C++ defaults (firmware/drivers/lcm/lcm_messages.hpp, firmware/drivers/can/
udp_multicast_bus.hpp) and config/paper.toml state the same values; tests/py/test_network_defaults.py
holds the three together. Every address is multicast that stays on the host or in the run's
private namespace (TTL 0 for LCM).

Standard library only (imported for --help before any venv exists).
"""

LCM_URL = "udpm://239.255.76.67:7667?ttl=0"
CAN_GROUP = "239.74.163.2"
CAN_PORT = 43113
