#include "sim_run.hpp"

#include "drivers/lcm/run_info.hpp"

namespace flexarm {

std::string configure_sim(const SimRequest& r, SimSetup& s) {
  ConfigDocument doc;
  ConfigErrors errors;
  if (!doc.load_string(r.config_text, errors, r.config_name)) return "invalid configuration:\n" + errors.joined();
  read_plant_config(doc.root(), s.plant, errors);
  read_controller_config(doc.root(), s.ctrl, errors);
  read_safety_config(doc.root(), s.safety, errors);
  if (errors.ok()) {
    if (r.gain_table) resolve_avsc_gain_text(s.ctrl, *r.gain_table, "the gain table", s.gain, errors);
    else resolve_avsc_gain(s.ctrl, r.gain_path, s.gain, errors);
  }
  if (!errors.ok()) return "invalid configuration " + r.config_name + ":\n" + errors.joined();
  const std::pair<const char*, const std::string*> overrides[] = {
      {"controller", &r.controller}, {"switching", &r.switching}, {"avsc", &r.avsc}};
  for (const auto& [key, value] : overrides)
    if (!value->empty() && !apply_controller_override(s.ctrl, key, *value))
      return std::string("--") + key + " " + *value + ": not a choice (flexarm_sim --help)";
  s.config_text = doc.text();
  return "";
}

run_info_t sim_run_info(const SimSetup& s, const std::string& git_commit, const std::string& tool_versions) {
  return make_run_info("sim " + controller_role(s.ctrl), s.config_text, hex16(s.gain.design_hash),
                       gain_bits_text(s.gain.gain), git_commit, tool_versions);
}

long long sim_ticks(const SimSetup& s, double duration_s) {
  return std::llround(duration_s * s.plant.scenario.rate_hz);
}

void PayloadBuffers::reserve(long long n_ticks) {
  const auto n = static_cast<std::size_t>(n_ticks);
  const std::size_t per_tick[] = {static_cast<std::size_t>(plant_truth_t{}.getEncodedSize()),
                                  static_cast<std::size_t>(sensor_sample_t{}.getEncodedSize()),
                                  static_cast<std::size_t>(actuator_cmd_t{}.getEncodedSize())};
  for (std::size_t i = 0; i < 3; ++i) buf_[i].reserve(n * per_tick[i]);
  buf_[3].reserve(static_cast<std::size_t>(sim_telemetry_batches(n_ticks)) *
                  static_cast<std::size_t>(ctrl_telemetry_batch_t{}.getEncodedSize()));
  buf_[4].reserve(2 * n * static_cast<std::size_t>(mode_event_t{}.getEncodedSize()));  // at most two a tick
}

}  // namespace flexarm
