#pragma once
// Opens the arm's CAN bus backend named by [transport.can] (udp_multicast: the virtual bus of
// the SIL; socketcan: vcan0, can0). Init time only: allocates.

#include <memory>
#include <string>

#include "drivers/can/can_bus.hpp"
#include "config/transport_config.hpp"

namespace flexarm {

// nullptr with err set when the backend cannot be opened.
std::unique_ptr<can::CanBus> open_can_backend(const CanTransportConfig& cfg, std::string& err);

}  // namespace flexarm
