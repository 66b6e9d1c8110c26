#include "config/process_fault_config.hpp"

#include <toml++/toml.h>

#include <cmath>
#include <string>

namespace flexarm {

void read_process_faults(const toml::table& root, double rate_hz, const char* target, ProcessFaultPlan& out,
                         ConfigErrors& errors) {
  out = ProcessFaultPlan{};
  const toml::table* faults = root["faults"].as_table();
  const toml::node* list = faults != nullptr ? faults->get("process") : nullptr;
  if (list == nullptr) return;
  const toml::array* arr = list->as_array();
  if (arr == nullptr) return errors.add("faults.process", "expected an array of tables [[faults.process]]");
  int per_target[2] = {0, 0};
  for (std::size_t i = 0; i < arr->size(); ++i) {
    const std::string path = "faults.process[" + std::to_string(i) + "]";
    const toml::table* t = (*arr)[i].as_table();
    if (t == nullptr) {
      errors.add(path, "expected a table");
      continue;
    }
    for (const char* key : {"target", "kind", "at_s"})
      if (t->get(key) == nullptr) errors.add(path + "." + key, "required");
    TableReader f(t, path, errors);
    const std::string who = f.choice("target", "firmware", {"firmware", "plant"});
    const std::string kind = f.choice("kind", "stall", {"stall", "kill", "restart"});
    const double at_s = f.number("at_s", 0.0, 0.0, 1e6);
    const bool stall = kind == "stall", restart = kind == "restart";
    if ((stall || restart) && t->get("duration_s") == nullptr)
      errors.add(path + ".duration_s", stall ? "required for a stall" : "required for a restart (the downtime)");
    if (kind == "kill" && t->get("duration_s") != nullptr)
      errors.add(path + ".duration_s", "only for a stall or a restart (a kill is for good)");
    const double duration_s = f.number("duration_s", 0.0, 1e-3, 1e4);
    f.finish();
    int& n = per_target[who == "plant" ? 1 : 0];
    if (++n > kMaxProcessFaults) {
      errors.add(path, "at most " + std::to_string(kMaxProcessFaults) + " process faults per target");
      continue;
    }
    if (who != target) continue;
    ProcessFault& pf = out.faults[out.n++];
    pf.kind = stall ? ProcessFaultKind::kStall : restart ? ProcessFaultKind::kRestart : ProcessFaultKind::kKill;
    pf.tick = std::llround(at_s * rate_hz);
    pf.at_s = static_cast<double>(pf.tick) / rate_hz;
    pf.duration_s = stall || restart ? duration_s : 0.0;
  }
}

}  // namespace flexarm
