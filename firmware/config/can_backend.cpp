#include "config/can_backend.hpp"

#include "drivers/can/bus_timing.hpp"
#include "drivers/can/socketcan_bus.hpp"
#include "drivers/can/udp_multicast_bus.hpp"

namespace flexarm {

std::unique_ptr<can::CanBus> open_can_backend(const CanTransportConfig& cfg, std::string& err) {
  if (cfg.backend == "socketcan") {
    auto bus = std::make_unique<can::SocketCanBus>();
    can::SocketCanConfig c;
    c.interface = cfg.interface;
    if (!bus->open(c, err)) return nullptr;
    return bus;
  }
  auto bus = std::make_unique<can::UdpMulticastCanBus>();
  can::UdpMulticastConfig c;
  c.group = cfg.group;
  c.port = static_cast<std::uint16_t>(cfg.port);
  c.pace = cfg.pace;
  c.rates = can::rates_of(can::profile_spec(cfg.profile));
  c.receive_buffer_bytes = 1 << 20;  // a lockstep burst must not overflow the socket queue
  if (!bus->open(c, err)) return nullptr;
  return bus;
}

}  // namespace flexarm
