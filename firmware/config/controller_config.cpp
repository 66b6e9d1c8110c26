#include "config/controller_config.hpp"

#include <cstdio>
#include <toml++/toml.h>

#include "platform/command_line.hpp"

namespace flexarm {

void read_controller_config(const toml::table& root, ControllerParams& c, ConfigErrors& errors) {
  check_sections(root, errors);
  ScenarioConfig scenario;
  static_cast<ScenarioParams&>(scenario) = c.scenario;
  read_scenario(root, scenario, errors);
  c.scenario = scenario;
  TableReader r(root["controller"].as_table(), "controller", errors);
  c.law = r.choice("law", "ntsmc", {"ntsmc", "smc"}) == "smc" ? TrackingLaw::kSmc : TrackingLaw::kNtsmc;
  const std::string sw = r.choice("switching", "fuzzy", {"fuzzy", "sat", "sgn"});
  c.switching.kind = sw == "sgn" ? SwitchingKind::kSgn : (sw == "sat" ? SwitchingKind::kSat : SwitchingKind::kFuzzy);
  c.avsc_enabled = r.boolean("avsc", c.avsc_enabled);
  c.f1_hat_scale = r.number("f1_hat_scale", c.f1_hat_scale, 0.0, 2.0);
  read_arm_params(r, "arm", c.arm, errors);
  {
    TableReader t(r.subtable("smc"), "controller.smc", errors);
    t.numbers("K1", c.smc.K1.data(), 3, 1e-6, 1e4);
    t.finish();
  }
  {
    TableReader t(r.subtable("ntsmc"), "controller.ntsmc", errors);
    c.ntsmc.p = static_cast<int>(t.integer("p", c.ntsmc.p, 1, 99));
    c.ntsmc.q = static_cast<int>(t.integer("q", c.ntsmc.q, 1, 99));
    if (c.ntsmc.p % 2 == 0 || c.ntsmc.q % 2 == 0 || !(c.ntsmc.q < c.ntsmc.p && c.ntsmc.p < 2 * c.ntsmc.q))
      errors.add("controller.ntsmc", "p and q must be odd with q < p < 2q (paper eq. 26)");
    t.numbers("Ke", c.ntsmc.Ke.data(), 3, 1e-6, 1e4);
    c.ntsmc.regularized = t.boolean("regularized", c.ntsmc.regularized);
    c.ntsmc.eps = t.number("eps", c.ntsmc.eps, 0.0, 1.0);
    if (c.ntsmc.regularized && !(c.ntsmc.eps > 0.0)) errors.add("controller.ntsmc.eps", "must be > 0 when regularized");
    t.finish();
  }
  {
    TableReader t(r.subtable("switching_term"), "controller.switching_term", errors);
    c.switching.Ks = t.number("Ks", c.switching.Ks, 0.0, 1e4);
    c.switching.delta = t.number("delta", c.switching.delta, 1e-9, 1e3);
    t.numbers("fuzzy_centres", c.switching.rules.centre, kFuzzySets, -1e3, 1e3);
    t.numbers("fuzzy_half_widths", c.switching.rules.half_width, kFuzzySets, 0.0, 1e3);
    t.numbers("fuzzy_outputs", c.switching.rules.output, kFuzzySets, -1e3, 1e3);
    const char* why = nullptr;
    if (!fuzzy_rule_base_valid(c.switching.rules, &why)) errors.add("controller.switching_term", why);
    t.finish();
  }
  {
    TableReader t(r.subtable("grasp"), "controller.grasp", errors);
    c.grasp.force_desired_N = t.number("force_desired_N", c.grasp.force_desired_N, 0.0, 1e4);
    c.grasp.KI = t.number("KI", c.grasp.KI, 0.0, 1e4);
    c.grasp.uj_min_N = t.number("uj_min_N", c.grasp.uj_min_N, 0.0, 1e4);
    c.grasp.uj_max_N = t.number("uj_max_N", c.grasp.uj_max_N, 0.0, 1e4);
    if (!(c.grasp.uj_min_N < c.grasp.uj_max_N)) errors.add("controller.grasp", "uj_min_N must be < uj_max_N");
    t.finish();
  }
  {
    TableReader t(r.subtable("lqr"), "controller.lqr", errors);
    t.numbers("W_diag", c.avsc_design.W_diag, 4, 1e-12, 1e12);
    t.numbers("R_diag", c.avsc_design.R_diag, 2, 1e-12, 1e12);
    c.avsc_design.modal_damping_ratio = t.number("modal_damping_ratio", c.avsc_design.modal_damping_ratio, 0.0, 1.0);
    t.finish();
  }
  c.avsc_design.link3_EI_Nm2 = c.arm.link3_EI_Nm2;
  c.avsc_design.link3_mass_kg = c.arm.link_mass_kg[2];
  c.avsc_design.link3_length_m = c.arm.link_length_m[2];
  {
    TableReader t(r.subtable("limits"), "controller.limits", errors);
    t.numbers("tau_max_Nm", c.tau_max_Nm.data(), 3, 0.0, 1e6);
    t.numbers("fm_max_N", c.fm_max_N.data(), 2, 0.0, 1e6);
    t.finish();
  }
  r.finish();
}

bool apply_controller_override(ControllerParams& p, const std::string& key, const std::string& value) {
  if (key == "controller") {
    if (value != "ntsmc" && value != "smc") return false;
    p.law = value == "smc" ? TrackingLaw::kSmc : TrackingLaw::kNtsmc;
  } else if (key == "switching") {
    if (value == "sgn") p.switching.kind = SwitchingKind::kSgn;
    else if (value == "sat") p.switching.kind = SwitchingKind::kSat;
    else if (value == "fuzzy") p.switching.kind = SwitchingKind::kFuzzy;
    else return false;
  } else if (key == "avsc") {
    if (value != "on" && value != "off") return false;
    p.avsc_enabled = value == "on";
  } else {
    return false;
  }
  return true;
}

void add_controller_options(CommandLine& cl, std::string* controller, std::string* switching, std::string* avsc) {
  cl.choice("--controller", controller, {"ntsmc", "smc"});
  cl.choice("--switching", switching, {"fuzzy", "sat", "sgn"});
  cl.choice("--avsc", avsc, {"on", "off"});
}

void apply_controller_overrides(ControllerParams& p, const std::string& controller, const std::string& switching,
                                const std::string& avsc) {
  if (!controller.empty()) apply_controller_override(p, "controller", controller);
  if (!switching.empty()) apply_controller_override(p, "switching", switching);
  if (!avsc.empty()) apply_controller_override(p, "avsc", avsc);
}

std::string controller_role(const ControllerParams& p) {
  const char* sw = p.switching.kind == SwitchingKind::kSgn ? "sgn" : p.switching.kind == SwitchingKind::kSat ? "sat" : "fuzzy";
  return std::string("controller=") + (p.law == TrackingLaw::kSmc ? "smc" : "ntsmc") + " switching=" + sw +
         " avsc=" + (p.avsc_enabled ? "on" : "off") + " regularized=" + (p.ntsmc.regularized ? "true" : "false");
}

bool load_controller_config_text(const std::string& text, ControllerParams& out, ConfigErrors& errors) {
  ConfigDocument doc;
  if (!doc.load_string(text, errors)) return false;
  read_controller_config(doc.root(), out, errors);
  return errors.ok();
}

bool load_controller_config(const std::string& path, ControllerParams& out, ConfigErrors& errors) {
  ConfigDocument doc;
  if (path.empty() ? !doc.load_string("", errors) : !doc.load_file(path, errors)) return false;
  read_controller_config(doc.root(), out, errors);
  return errors.ok();
}

}  // namespace flexarm
