// Configuration validation: defaults are the paper scenario, and bad input is a clear error.

#include <gtest/gtest.h>

#include <toml++/toml.h>

#include <cstdio>
#include <string>
#include <vector>

#include "platform/command_line.hpp"
#include "config/controller_config.hpp"
#include "config/safety_config.hpp"
#include "config/transport_config.hpp"
#include "plant_config.hpp"

namespace flexarm {
namespace {

bool load(const std::string& text, PlantConfig& cfg, ConfigErrors& errors) {
  ConfigDocument doc;
  if (!doc.load_string(text, errors)) return false;
  read_plant_config(doc.root(), cfg, errors);
  return errors.ok();
}

TEST(Config, EmptyMeansPaperScenario) {
  PlantConfig cfg;
  ConfigErrors errors;
  ASSERT_TRUE(load("", cfg, errors)) << errors.joined();
  EXPECT_EQ(cfg.scenario.name, "paper");
  EXPECT_EQ(cfg.params.substeps, 2);
  EXPECT_DOUBLE_EQ(cfg.params.modal_damping_ratio, 0.005);
  EXPECT_DOUBLE_EQ(cfg.params.gripper.actuator_gain, 0.8);
  EXPECT_TRUE(cfg.params.disturbances.enabled);
}

TEST(Config, ShippedPaperFileEqualsDefaults) {
  PlantConfig from_file, defaults;
  ConfigErrors errors;
  ASSERT_TRUE(load_plant_config(FLEXARM_SOURCE_DIR "/config/paper.toml", from_file, errors)) << errors.joined();
  ASSERT_TRUE(load("", defaults, errors));
  EXPECT_EQ(from_file.params.arm.link3_EI_Nm2, defaults.params.arm.link3_EI_Nm2);
  EXPECT_EQ(from_file.params.gripper.contact_stiffness_N_m, defaults.params.gripper.contact_stiffness_N_m);
  EXPECT_EQ(from_file.base_pose0, defaults.base_pose0);
  EXPECT_EQ(from_file.scenario.traj_center, defaults.scenario.traj_center);
}

// Every key any reader knows, with the value it uses: [scenario], [plant], [controller] and
// [transport], [safety] of a document.
ConfigTrace trace_of(const std::string& text) {
  ConfigTrace trace;
  ConfigErrors errors;
  errors.trace = &trace;
  ConfigDocument doc;
  EXPECT_TRUE(doc.load_string(text, errors)) << errors.joined();
  PlantConfig plant;
  ControllerParams controller;
  TransportConfig transport;
  SafetyConfig safety;
  read_plant_config(doc.root(), plant, errors);
  read_controller_config(doc.root(), controller, errors);
  read_transport_config(doc.root(), transport, errors);
  read_safety_config(doc.root(), safety, errors);
  EXPECT_TRUE(errors.ok()) << errors.joined();
  return trace;
}

// config/paper.toml documents the built-in defaults: it sets every key, to the default value.
TEST(Config, ShippedPaperFileStatesEveryDefault) {
  std::string text, err;
  ASSERT_TRUE(read_text_file(FLEXARM_SOURCE_DIR "/config/paper.toml", text, err)) << err;
  const ConfigTrace defaults = trace_of("");
  const ConfigTrace file = trace_of(text);
  ASSERT_GT(defaults.keys.size(), 80u);  // the readers were traced
  for (const auto& [key, d] : defaults.keys) {
    const auto f = file.keys.find(key);
    ASSERT_NE(f, file.keys.end()) << key;
    EXPECT_TRUE(f->second.set) << "config/paper.toml does not set " << key << " (default " << d.value << ")";
    EXPECT_EQ(f->second.value, d.value) << key;
    EXPECT_FALSE(d.set) << key;
  }
  EXPECT_EQ(file.keys.size(), defaults.keys.size());
}

TEST(Config, ErrorsNameTheKey) {
  struct Case {
    const char* toml;
    const char* expect;
  } cases[] = {
      {"[plant]\nsubstepz = 2\n", "plant.substepz: unknown key"},
      {"[plantt]\n", "plantt: unknown section"},
      {"[plant]\nsubsteps = 0\n", "plant.substeps: value 0 out of range"},
      {"[plant]\nsubsteps = 1.5\n", "plant.substeps: expected an integer"},
      {"[plant.arm]\nlink_mass_kg = [1, 2]\n", "plant.arm.link_mass_kg: expected an array of 3 numbers"},
      {"[plant.arm]\nlink_mass_kg = [1, -2, 1]\n", "plant.arm.link_mass_kg[1]: value -2 out of range"},
      {"[plant.disturbances]\nenabled = 1\n", "plant.disturbances.enabled: expected true or false"},
      {"[plant.gripper]\nhook_mass_kg = nan\n", "plant.gripper.hook_mass_kg: value nan out of range"},
      {"[scenario]\nrate_hz = 100.0\n", "plant.substeps: RK4 step"},
      {"[plant\n", "TOML: line 1"},
  };
  for (const Case& c : cases) {
    PlantConfig cfg;
    ConfigErrors errors;
    EXPECT_FALSE(load(c.toml, cfg, errors)) << c.toml;
    EXPECT_NE(errors.joined().find(c.expect), std::string::npos) << "got:\n" << errors.joined() << "for:\n" << c.toml;
  }
}

TEST(Config, MissingFileIsAnError) {
  PlantConfig cfg;
  ConfigErrors errors;
  EXPECT_FALSE(load_plant_config("/nonexistent/flexarm.toml", cfg, errors));
  EXPECT_NE(errors.joined().find("cannot open"), std::string::npos);
}

TEST(Config, ADirectoryIsNotAConfigurationFile) {
  PlantConfig cfg;
  ConfigErrors errors;
  EXPECT_FALSE(load_plant_config(FLEXARM_SOURCE_DIR "/config", cfg, errors));
  EXPECT_NE(errors.joined().find("is a directory"), std::string::npos) << errors.joined();
  std::string text, err;
  EXPECT_FALSE(read_text_file(FLEXARM_SOURCE_DIR "/config", text, err));
  EXPECT_NE(err.find("is a directory"), std::string::npos) << err;
}

TEST(Config, UnreachableInitialPoseIsAnError) {
  PlantConfig cfg;
  ConfigErrors errors;
  ASSERT_TRUE(load("[scenario]\ntraj_center = [20.0, 4.0, 0.0]\n", cfg, errors));
  PlantState s;
  std::string err;
  EXPECT_FALSE(make_initial_state(cfg, s, err));
  EXPECT_NE(err.find("reach"), std::string::npos);
}

TEST(Config, SafetyHoldTicksHasOneValue) {
  auto read = [](const std::string& text, SafetyConfig& s) {
    ConfigErrors errors;
    ConfigDocument doc;
    EXPECT_TRUE(doc.load_string(text, errors));
    read_safety_config(doc.root(), s, errors);
    return errors;
  };
  SafetyConfig a, b, c;
  EXPECT_TRUE(read("[transport.can]\nhold_ticks = 7\n", a).ok());
  EXPECT_EQ(a.hold_ticks, 7);  // the older key alone still sets it
  EXPECT_TRUE(read("[safety]\nhold_ticks = 7\n[transport.can]\nhold_ticks = 7\n", b).ok());
  const ConfigErrors e = read("[safety]\nhold_ticks = 7\n[transport.can]\nhold_ticks = 8\n", c);
  ASSERT_FALSE(e.ok());
  EXPECT_NE(e.joined().find("transport.can.hold_ticks"), std::string::npos) << e.joined();
  SafetyConfig d;
  const ConfigErrors f = read("[safety]\nhold_ticks = 60\nfreeze_ticks = 50\n", d);
  EXPECT_NE(f.joined().find("safety.freeze_ticks"), std::string::npos) << f.joined();
  SafetyConfig g;
  const ConfigErrors h = read("[safety.limits]\njoint_angle_rad = [6.3]\n", g);
  EXPECT_NE(h.joined().find("safety.limits.joint_angle_rad"), std::string::npos) << h.joined();
}

}  // namespace
}  // namespace flexarm

// ---- the command line of the C++ programs ----------------------------------------------------

namespace {

flexarm::CommandLine::Result parse(flexarm::CommandLine& cl, std::vector<std::string> args) {
  args.insert(args.begin(), "prog");
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  return cl.parse(static_cast<int>(argv.size()), argv.data());
}

}  // namespace

TEST(CommandLine, ReadsEveryKindOfOption) {
  std::string file, clock = "lockstep";
  double t = -1;
  int cpu = -1;
  bool quiet = false;
  std::vector<std::string> pos;
  int custom = 0;
  flexarm::CommandLine cl;
  cl.text("--config", &file, "a file");
  cl.choice("--clock", &clock, {"lockstep", "realtime"});
  cl.number("--duration", &t, 0.0, 100.0, "a positive number of seconds");
  cl.integer("--cpu", &cpu, 0, 1023, "a CPU number");
  cl.toggle("--quiet", &quiet);
  cl.custom("--pair", [&](const std::string& v) { return std::sscanf(v.c_str(), "%d", &custom) == 1; }, "N");
  cl.positional(&pos, 1, "LOG");
  ASSERT_EQ(parse(cl, {"--config", "a.toml", "--clock", "realtime", "--duration", "2.5", "--cpu", "1", "--quiet",
                       "--pair", "7", "run.lcmlog"}),
            flexarm::CommandLine::Result::kOk)
      << cl.error();
  EXPECT_EQ(file, "a.toml");
  EXPECT_EQ(clock, "realtime");
  EXPECT_EQ(t, 2.5);
  EXPECT_EQ(cpu, 1);
  EXPECT_TRUE(quiet);
  EXPECT_EQ(custom, 7);
  EXPECT_EQ(pos, std::vector<std::string>{"run.lcmlog"});
}

TEST(CommandLine, ErrorsAreOneSentenceNamingTheOption) {
  struct Case {
    std::vector<std::string> args;
    const char* error;
  };
  const Case cases[] = {
      {{"--bogus"}, "unknown argument '--bogus'"},
      {{"--config"}, "--config needs a file"},
      {{"--clock", "fast"}, "--clock: lockstep, realtime or paced"},
      {{"--duration", "0"}, "--duration needs a positive number of seconds"},
      {{"--duration", "101"}, "--duration needs a positive number of seconds"},
      {{"--duration", "2s"}, "--duration needs a positive number of seconds"},
      {{"--duration", "nan"}, "--duration needs a positive number of seconds"},
      {{"--cpu", "-1"}, "--cpu needs a CPU number"},
      {{"--cpu", "1.5"}, "--cpu needs a CPU number"},
      {{"a", "b"}, "at most 1 LOG (got 'b' too)"},
  };
  for (const Case& c : cases) {
    std::string file, clock;
    double t = 0;
    int cpu = 0;
    std::vector<std::string> pos;
    flexarm::CommandLine cl;
    cl.text("--config", &file, "a file");
    cl.choice("--clock", &clock, {"lockstep", "realtime", "paced"});
    cl.number("--duration", &t, 0.0, 100.0, "a positive number of seconds");
    cl.integer("--cpu", &cpu, 0, 1023, "a CPU number");
    cl.positional(&pos, 1, "LOG");
    EXPECT_EQ(parse(cl, c.args), flexarm::CommandLine::Result::kError) << c.args[0];
    EXPECT_EQ(cl.error(), c.error);
  }
  flexarm::CommandLine cl;
  EXPECT_EQ(parse(cl, {"-h"}), flexarm::CommandLine::Result::kHelp);
  EXPECT_EQ(parse(cl, {"--help"}), flexarm::CommandLine::Result::kHelp);
}
