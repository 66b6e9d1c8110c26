#pragma once
// [scenario] and [controller] sections: the controller's parameters, read and validated
// at boot, never in the loop. Which AVSC gain the design needs: config/gain_table.hpp.

#include <string>

#include "config/scenario_config.hpp"
#include "core/control/composite_controller.hpp"
#include "platform/command_line.hpp"
#include "platform/config_reader.hpp"

namespace flexarm {

class CommandLine;

void read_controller_config(const toml::table& root, ControllerParams& out, ConfigErrors& errors);

// Loads a file ("" = built-in defaults: the `paper` scenario). False with errors filled (each
// line names the key) otherwise.
bool load_controller_config(const std::string& path, ControllerParams& out, ConfigErrors& errors);
bool load_controller_config_text(const std::string& text, ControllerParams& out, ConfigErrors& errors);

// Command-line / run-info overrides of the configuration: key "controller" (ntsmc|smc),
// "switching" (fuzzy|sat|sgn) or "avsc" (on|off). False for an unknown key or value.
bool apply_controller_override(ControllerParams& p, const std::string& key, const std::string& value);

// The command line's --controller ntsmc|smc, --switching fuzzy|sat|sgn, --avsc on|off, each
// "" when not given; the values apply_controller_override takes.
void add_controller_options(CommandLine& cl, std::string* controller, std::string* switching, std::string* avsc);

// The command line's overrides (each "" = keep the configuration's); values already checked.
void apply_controller_overrides(ControllerParams& p, const std::string& controller, const std::string& switching,
                                const std::string& avsc);

// "controller=ntsmc switching=fuzzy avsc=on regularized=true": the run-info role text that
// apply_controller_override (and `tools/flexarm replay`) reads back.
std::string controller_role(const ControllerParams& p);

}  // namespace flexarm
