#include "drivers/lcm/run_identity.hpp"

#include <random>

namespace flexarm {

std::int32_t new_boot_epoch() {
  std::random_device rd;
  std::int32_t e = 0;
  while (e == 0) e = static_cast<std::int32_t>(rd() & 0x7fffffffu);
  return e;
}

}  // namespace flexarm
