// Configuration validation: defaults are the paper scenario, and bad input is a clear error.

#include <gtest/gtest.h>

#include <toml++/toml.h>

#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <string>
#include <vector>

#include "platform/command_line.hpp"
#include "config/controller_config.hpp"
#include "config/process_fault_config.hpp"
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
      {"[plant]\nsubstepz = 2\n", "plant.substepz: unknown key; did you mean 'substeps'?"},
      {"[plant]\nmodal_dampin_ratio = 0.1\n", "did you mean 'modal_damping_ratio'?"},
      {"[plantt]\n", "plantt: unknown section (expected scenario, plant, controller, transport, safety, faults, "
                     "requirements); did you mean 'plant'?"},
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

TEST(Config, NoSuggestionForAKeyThatIsNoTypo) {
  PlantConfig cfg;
  ConfigErrors errors;
  EXPECT_FALSE(load("[plant]\nwobble = 2\n", cfg, errors));
  EXPECT_NE(errors.joined().find("plant.wobble: unknown key"), std::string::npos) << errors.joined();
  EXPECT_EQ(errors.joined().find("did you mean"), std::string::npos) << errors.joined();
}

TEST(Config, ATomlErrorInAFileNamesFileLineAndColumn) {
  const std::string path = ::testing::TempDir() + "/flexarm_bad_syntax.toml";
  std::FILE* f = std::fopen(path.c_str(), "w");
  ASSERT_NE(f, nullptr);
  std::fputs("[plant]\nsubsteps = 2\n[plant.arm\n", f);
  std::fclose(f);
  PlantConfig cfg;
  ConfigErrors errors;
  EXPECT_FALSE(load_plant_config(path, cfg, errors));
  EXPECT_NE(errors.joined().find(path + ":3:"), std::string::npos) << errors.joined();
  EXPECT_NE(errors.joined().find("invalid TOML"), std::string::npos) << errors.joined();
  std::remove(path.c_str());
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

// [[faults.process]]: each process keeps its own entries; every entry is checked by both.
TEST(Config, ProcessFaultsAreReadPerTargetAndValidated) {
  auto read = [](const std::string& text, const char* target, ProcessFaultPlan& plan) {
    ConfigErrors errors;
    ConfigDocument doc;
    EXPECT_TRUE(doc.load_string(text, errors));
    read_process_faults(doc.root(), 1000.0, target, plan, errors);
    return errors;
  };
  const std::string two =
      "[[faults.process]]\ntarget = \"firmware\"\nkind = \"stall\"\nat_s = 1.2345\nduration_s = 0.3\n"
      "[[faults.process]]\ntarget = \"plant\"\nkind = \"kill\"\nat_s = 2\n";
  ProcessFaultPlan fw, pl;
  EXPECT_TRUE(read(two, "firmware", fw).ok());
  ASSERT_EQ(fw.n, 1);
  EXPECT_EQ(fw.faults[0].kind, ProcessFaultKind::kStall);
  EXPECT_EQ(fw.faults[0].tick, 1235);  // the tick boundary of at_s
  EXPECT_DOUBLE_EQ(fw.faults[0].duration_s, 0.3);
  EXPECT_TRUE(read(two, "plant", pl).ok());
  ASSERT_EQ(pl.n, 1);
  EXPECT_EQ(pl.faults[0].kind, ProcessFaultKind::kKill);
  EXPECT_EQ(pl.faults[0].tick, 2000);
  // The plant's reader knows the table too (and still refuses what it does not know).
  PlantConfig cfg;
  ConfigErrors e0;
  EXPECT_TRUE(load(two, cfg, e0)) << e0.joined();
  ConfigErrors e1;
  EXPECT_FALSE(load("[faults]\nproces = 1\n", cfg, e1));
  EXPECT_NE(e1.joined().find("faults.proces: unknown key"), std::string::npos) << e1.joined();
  struct Case {
    const char* toml;
    const char* expect;
  } cases[] = {
      {"[[faults.process]]\ntarget = \"gripper\"\nkind = \"kill\"\nat_s = 1\n", "faults.process[0].target: 'gripper'"},
      {"[[faults.process]]\ntarget = \"plant\"\nkind = \"hang\"\nat_s = 1\n", "faults.process[0].kind: 'hang'"},
      {"[[faults.process]]\ntarget = \"plant\"\nkind = \"kill\"\nat_s = -1\n", "faults.process[0].at_s: value -1 out of range"},
      {"[[faults.process]]\ntarget = \"plant\"\nkind = \"stall\"\nat_s = 1\nduration_s = -0.5\n",
       "faults.process[0].duration_s: value -0.5 out of range"},
      {"[[faults.process]]\ntarget = \"plant\"\nkind = \"stall\"\nat_s = 1\n", "faults.process[0].duration_s: required"},
      {"[[faults.process]]\ntarget = \"plant\"\nkind = \"kill\"\nat_s = 1\nduration_s = 1\n",
       "faults.process[0].duration_s: only for a stall"},
      {"[[faults.process]]\ntarget = \"plant\"\nkind = \"kill\"\n", "faults.process[0].at_s: required"},
      {"[[faults.process]]\ntarget = \"plant\"\nkind = \"kill\"\nat_s = 1\nsignal = 9\n",
       "faults.process[0].signal: unknown key"},
      {"[faults]\nprocess = 1\n", "faults.process: expected an array of tables"},
  };
  for (const Case& c : cases)
    for (const char* target : {"firmware", "plant"}) {
      ProcessFaultPlan plan;
      const ConfigErrors e = read(c.toml, target, plan);
      EXPECT_NE(e.joined().find(c.expect), std::string::npos) << "got:\n" << e.joined() << "for:\n" << c.toml;
    }
}

// The injector is one comparison until a fault is due; a plan is fired in tick order.
TEST(ProcessFaults, NothingFiresBeforeItsTick) {
  ProcessFaultPlan plan;
  plan.n = 1;
  plan.faults[0].kind = ProcessFaultKind::kKill;
  plan.faults[0].tick = 1000000;
  ProcessFaultInjector inj;
  inj.arm(plan, "test");
  for (std::int64_t k = 0; k < 1000; ++k) EXPECT_EQ(inj.at_tick(k), 0);
  EXPECT_EQ(inj.stalls(), 0);
}

// A stall stops the process at its tick until SIGCONT (the supervisor's part, here the test's),
// then at_tick returns the time stopped; a kill ends it by SIGKILL at its tick.
TEST(ProcessFaults, AStallStopsAtItsTickUntilContinuedAndAKillKills) {
  ProcessFaultPlan plan;
  plan.n = 2;
  plan.faults[0] = ProcessFault{ProcessFaultKind::kKill, 20, 0.02, 0.0};
  plan.faults[1] = ProcessFault{ProcessFaultKind::kStall, 10, 0.01, 0.05};  // sorted by arm()
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ProcessFaultInjector inj;
    inj.arm(plan, "test");
    for (std::int64_t k = 0; k < 20; ++k)
      if (inj.at_tick(k) > 0 && (k != 10 || inj.stalls() != 1 || inj.last_stall_tick() != 10)) _exit(3);
    inj.at_tick(20);  // the kill
    _exit(4);
  }
  int st = 0;
  ASSERT_EQ(waitpid(pid, &st, WUNTRACED), pid);
  ASSERT_TRUE(WIFSTOPPED(st)) << st;
  usleep(50000);
  kill(pid, SIGCONT);
  ASSERT_EQ(waitpid(pid, &st, 0), pid);
  ASSERT_TRUE(WIFSIGNALED(st)) << (WIFEXITED(st) ? WEXITSTATUS(st) : -1);
  EXPECT_EQ(WTERMSIG(st), SIGKILL);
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
