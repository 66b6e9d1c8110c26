#include "replay_config.hpp"

#include "config/gain_table.hpp"
#include "config/transport_config.hpp"
#include "drivers/lcm/run_info.hpp"
#include "platform/config_reader.hpp"

namespace flexarm::replay {
namespace {

// The controller and transport sections of the run's configuration text.
std::string read_run_config(const std::string& toml, ControllerParams& params, TransportConfig& transport) {
  ConfigErrors errors;
  ConfigDocument doc;
  if (!doc.load_string(toml, errors)) return "the run info's configuration does not parse:\n" + errors.joined();
  read_controller_config(doc.root(), params, errors);
  read_transport_config(doc.root(), transport, errors);
  if (!errors.ok()) return "the run info's configuration is invalid:\n" + errors.joined();
  return "";
}

// The gain the run's controller ran with: the run info's, of the design its configuration names.
std::string read_run_gain(const RunInfo& info, const ControllerParams& params, AvscGain& gain) {
  const std::string design = hex16(avsc_design_hash(params.avsc_design));
  if (info.gain_hash != design)
    return "the run info is inconsistent: its gain_hash \"" + info.gain_hash +
           "\" is not the hash of its configuration's AVSC design (" + design + ")";
  if (!parse_gain_bits(info.avsc_gain, gain))
    return "the run info's avsc_gain \"" + info.avsc_gain +
           "\" is not 8 comma-separated hex16 IEEE-754 patterns of finite numbers";
  return "";
}

// The role's overrides, exactly as the firmware's and the sim's command-line options.
std::string apply_role(const RunInfo& info, const Role& role, ControllerParams& params) {
  for (const char* key : {"controller", "switching", "avsc"}) {
    if (const std::string* v = role.get(key))
      if (!apply_controller_override(params, key, *v))
        return "run info role \"" + info.role + "\": bad " + key + " '" + *v + "'";
  }
  if (const std::string* v = role.get("regularized")) {
    const std::string have = params.ntsmc.regularized ? "true" : "false";
    if (*v != have)
      return "run info role \"" + info.role + "\" says regularized=" + *v + " but its configuration gives " + have +
             ": the run info is inconsistent";
  }
  return "";
}

// A CAN run's codec profile; a run with injected bus faults cannot be replayed.
std::string configure_can(const RunInfo& info, const Role& role, TransportConfig& transport, ReplayConfig& cfg) {
  const std::string* p = role.get("profile");
  if (p == nullptr || !can::parse_profile(p->c_str(), cfg.profile))
    return "run info role \"" + info.role + "\": a CAN run without a valid profile=";
  set_can_ticks(transport.can, cfg.params.scenario.rate_hz);
  if (transport.can.faults.any())
    return "the run injected CAN bus faults ([transport.can.faults]): its flight computer held data that "
           "the log does not show, so its commands cannot be replayed from the logged samples";
  return "";
}

}  // namespace

const std::string* Role::get(const std::string& key) const {
  for (const auto& p : kv)
    if (p.first == key) return &p.second;
  return nullptr;
}

Role parse_role(const std::string& role) {
  Role r;
  std::size_t i = 0;
  bool first = true;
  while (i < role.size()) {
    while (i < role.size() && role[i] == ' ') ++i;
    std::size_t j = i;
    while (j < role.size() && role[j] != ' ') ++j;
    if (j > i) {
      const std::string word = role.substr(i, j - i);
      if (first) {
        r.kind = word;
        first = false;
      } else {
        const std::size_t eq = word.find('=');
        if (eq != std::string::npos) r.kv.emplace_back(word.substr(0, eq), word.substr(eq + 1));
      }
    }
    i = j;
  }
  return r;
}

const RunInfo* choose_run_info(const std::vector<RunInfo>& infos, const std::string& log_path, std::string& err) {
  for (const char* kind : {"firmware", "sim"})
    for (const RunInfo& ri : infos)
      if (parse_role(ri.role).kind == kind) return &ri;
  bool plant = false;
  for (const RunInfo& ri : infos) plant = plant || parse_role(ri.role).kind == "plant";
  if (plant)
    err = log_path + ": the log has the plant's run info but not the firmware's (FLEXARM_RUN_INFO with role "
                     "\"firmware ...\"; the firmware publishes it once at boot, and it is lost when the plant "
                     "subscribes later): the firmware's configuration (controller=, switching=, avsc=) is "
                     "unknown, nothing to replay with";
  else
    err = log_path + ": no run info of the firmware or the sim (FLEXARM_RUN_INFO with role \"firmware ...\" or "
                     "\"sim ...\"): the controller configuration of the run is unknown";
  return nullptr;
}

std::string configure(const RunInfo& info, ReplayConfig& cfg) {
  const Role role = parse_role(info.role);
  TransportConfig transport;
  if (std::string why = read_run_config(info.config_toml, cfg.params, transport); !why.empty()) return why;
  if (std::string why = read_run_gain(info, cfg.params, cfg.gain); !why.empty()) return why;
  if (std::string why = apply_role(info, role, cfg.params); !why.empty()) return why;
  cfg.profile = transport.can.profile;
  const std::string* transport_kind = role.get("transport");
  cfg.over_can = transport_kind != nullptr && *transport_kind == "can";
  if (cfg.over_can) return configure_can(info, role, transport, cfg);
  return "";
}

}  // namespace flexarm::replay
