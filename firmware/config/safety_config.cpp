#include "config/safety_config.hpp"

#include <toml++/toml.h>

namespace flexarm {

const char* const kSensorGroupKeys[kSensorGroups] = {
    "base_position_m", "base_attitude_rad", "base_speed_mps", "base_rate_radps", "joint_angle_rad", "joint_rate_radps",
    "modal_coord_m",   "modal_rate_mps",    "grip_force_N",   "hook_pos_m",      "hook_rate_mps"};

void read_safety_config(const toml::table& root, SafetyConfig& c, ConfigErrors& errors) {
  TableReader r(root["safety"].as_table(), "safety", errors);
  c.hold_ticks = r.integer("hold_ticks", c.hold_ticks, 0, 1000);
  c.recover_ticks = r.integer("recover_ticks", c.recover_ticks, 1, 10000);
  c.freeze_ticks = r.integer("freeze_ticks", c.freeze_ticks, 2, 1000000);
  c.on_peer_restart = r.choice("on_peer_restart", c.on_peer_restart, {"stop", "resync"});
  TableReader l(r.subtable("limits"), "safety.limits", errors);
  for (int g = 0; g < kSensorGroups; ++g) {
    double v[2] = {c.limits[g].max_abs, c.limits[g].max_step};
    l.numbers(kSensorGroupKeys[g], v, 2, 1e-12, 1e9);
    c.limits[g] = ChannelLimit{v[0], v[1]};
  }
  l.finish();
  r.finish();
  // [transport.can] hold_ticks: the same fact, kept where it was first configured.
  const auto* can = root["transport"]["can"].as_table();
  const auto* legacy = can != nullptr ? can->get("hold_ticks") : nullptr;
  const auto* own = root["safety"]["hold_ticks"].node();
  if (legacy != nullptr && legacy->is_integer()) {
    const std::int64_t v = legacy->as_integer()->get();
    if (own == nullptr)
      c.hold_ticks = v;
    else if (v != c.hold_ticks)
      errors.add("transport.can.hold_ticks", "is " + std::to_string(v) + " but safety.hold_ticks is " +
                                                 std::to_string(c.hold_ticks) + ": one hold time, set it in [safety]");
  }
  if (c.freeze_ticks <= c.hold_ticks)
    errors.add("safety.freeze_ticks", "must exceed safety.hold_ticks (held data repeats for hold_ticks by design)");
}

}  // namespace flexarm
