#include "config/flood_fault_config.hpp"

#include <toml++/toml.h>

namespace flexarm {

int read_flood_faults(const toml::table& root, const std::string& transport_kind, ConfigErrors& errors) {
  const toml::table* faults = root["faults"].as_table();
  const toml::node* list = faults != nullptr ? faults->get("flood") : nullptr;
  if (list == nullptr) return 0;
  const toml::array* arr = list->as_array();
  if (arr == nullptr) {
    errors.add("faults.flood", "expected an array of tables [[faults.flood]]");
    return 0;
  }
  if (arr->size() > static_cast<std::size_t>(kMaxFloods))
    errors.add("faults.flood", "at most " + std::to_string(kMaxFloods) + " floods");
  for (std::size_t i = 0; i < arr->size(); ++i) {
    const std::string path = "faults.flood[" + std::to_string(i) + "]";
    const toml::table* t = (*arr)[i].as_table();
    if (t == nullptr) {
      errors.add(path, "expected a table");
      continue;
    }
    for (const char* key : {"channel", "kind", "rate_hz", "at_s", "duration_s"})
      if (t->get(key) == nullptr) errors.add(path + "." + key, "required");
    TableReader f(t, path, errors);
    const std::string channel =
        f.choice("channel", "can", {"FLEXARM_SAMPLE", "FLEXARM_COMMAND", "FLEXARM_RUN_CONTROL", "can"});
    f.choice("kind", "garbage", {"garbage", "foreign"});
    f.number("rate_hz", 1.0, 1e-3, 1e5);
    f.number("at_s", 0.0, 0.0, 1e6);
    f.number("duration_s", 1.0, 1e-3, 1e6);
    f.finish();
    if (t->get("channel") == nullptr) continue;
    if (channel == "can" && transport_kind != "can")
      errors.add(path + ".channel", "\"can\" floods the CAN bus: only with the CAN transport");
    if (channel != "can" && transport_kind == "can")
      errors.add(path + ".channel", "an LCM channel: only with the LCM transport (the CAN bus is \"can\")");
  }
  return static_cast<int>(arr->size());
}

}  // namespace flexarm
