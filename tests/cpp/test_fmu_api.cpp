// The FMUs' shared libraries through their C interface, FMI 2.0 and 3.0, as an importer calls
// them (dlopen): the plant FMU and the controller FMU stepped as docs/fmi.md says are the
// in-process closed loop bit for bit; misuse is an error status with a logged message, never a
// crash (this test runs in the ASan tree too); FMU states roll a step back; instances are
// independent; everything is freed (ASan's leak check).

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "closed_loop.hpp"
#include "config/controller_config.hpp"
#include "support/fmu_library.hpp"

namespace flexarm {
namespace {

using test_support::FmuInstance;

constexpr std::uint32_t kVrTime = 0, kVrSample = 1, kVrCommand = 100, kVrMode = 106, kVrPayloadMass = 304;
constexpr double kH = 1e-3;
constexpr int kOk = 0, kError = 3;

class FmuApi : public testing::TestWithParam<int> {
 protected:
  void SetUp() override {
    plant_lib_ = test_support::open_library(test_support::fmu_library(GetParam(), "plant"));
    ctrl_lib_ = test_support::open_library(test_support::fmu_library(GetParam(), "controller"));
    resources_ = test_support::resources_dir();
  }
  void TearDown() override {
    if (plant_lib_) dlclose(plant_lib_);
    if (ctrl_lib_) dlclose(ctrl_lib_);
  }
  std::unique_ptr<FmuInstance> plant(const char* name = "plant") {
    return test_support::instantiate(GetParam(), plant_lib_, name, "plant", resources_);
  }
  std::unique_ptr<FmuInstance> controller(const char* name = "controller") {
    return test_support::instantiate(GetParam(), ctrl_lib_, name, "controller", resources_);
  }
  // One Gauss-Seidel step of the pair at tick k: sample -> controller -> command -> plant.
  static void tick(FmuInstance& p, FmuInstance& c, int k, double cmd[6]) {
    const double t = k * kH;
    for (std::uint32_t i = 0; i < 19; ++i) {
      double y = 0;
      ASSERT_EQ(p.get_real(kVrSample + i, y), kOk);
      ASSERT_EQ(c.set_real(kVrSample + i, y), kOk);
    }
    ASSERT_EQ(c.do_step(t, kH), kOk);
    for (std::uint32_t i = 0; i < 6; ++i) {
      ASSERT_EQ(c.get_real(kVrCommand + i, cmd[i]), kOk);
      ASSERT_EQ(p.set_real(kVrCommand + i, cmd[i]), kOk);
    }
    ASSERT_EQ(p.do_step(t, kH), kOk);
  }
  void* plant_lib_ = nullptr;
  void* ctrl_lib_ = nullptr;
  std::string resources_;
};

bool same(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

TEST_P(FmuApi, ThePairIsTheInProcessLoopBitForBit) {
  auto p = plant();
  auto c = controller();
  ASSERT_TRUE(p->ok() && c->ok());
  ASSERT_EQ(p->enter_init(), kOk);
  ASSERT_EQ(c->enter_init(), kOk);
  ASSERT_EQ(p->exit_init(), kOk);
  ASSERT_EQ(c->exit_init(), kOk);
  PlantConfig pc;
  ControllerParams cp;
  ConfigErrors errors;
  ASSERT_TRUE(load_plant_config("", pc, errors) && load_controller_config("", cp, errors)) << errors.joined();
  ClosedLoop loop(pc, cp, compiled_avsc_gain());
  int differ = 0;
  for (int k = 0; k < 2000; ++k) {
    double cmd[6];
    tick(*p, *c, k, cmd);
    loop.step();
    const ActuatorCommand& r = loop.command();
    const double want[6] = {r.tau_Nm[0], r.tau_Nm[1], r.tau_Nm[2], r.fm_N[0], r.fm_N[1], r.uj_N};
    for (int i = 0; i < 6; ++i) differ += same(cmd[i], want[i]) ? 0 : 1;
  }
  EXPECT_EQ(differ, 0);
  double t = 0;
  EXPECT_EQ(p->get_real(kVrTime, t), kOk);
  EXPECT_EQ(t, 2.0);
  EXPECT_EQ(p->log.errors + c->log.errors, 0);
}

TEST_P(FmuApi, MisuseIsAnErrorWithAMessageNeverACrash) {
  auto p = plant();
  auto c = controller();
  ASSERT_TRUE(p->ok() && c->ok());
  EXPECT_EQ(p->do_step(0.0, kH), kError) << "doStep before initialization";
  EXPECT_EQ(p->exit_init(), kError) << "exit before enter";
  ASSERT_EQ(p->enter_init(), kOk);
  ASSERT_EQ(c->enter_init(), kOk);
  EXPECT_EQ(p->set_real(kVrPayloadMass, -1.0), kError) << "a mass out of its domain";
  EXPECT_EQ(p->set_real(kVrPayloadMass, 25.0), kOk) << "a parameter before exitInitializationMode";
  ASSERT_EQ(p->exit_init(), kOk);
  ASSERT_EQ(c->exit_init(), kOk);
  EXPECT_EQ(p->set_real(kVrPayloadMass, 30.0), kError) << "a fixed parameter after initialization";
  EXPECT_EQ(p->do_step(0.0, 1.5e-3), kError) << "not a whole number of plant steps";
  EXPECT_EQ(p->do_step(0.5, kH), kError) << "not the plant's time";
  EXPECT_EQ(p->do_step(0.0, std::numeric_limits<double>::quiet_NaN()), kError);
  EXPECT_EQ(p->do_step(0.0, -kH), kError);
  EXPECT_EQ(c->do_step(0.0, 2e-3), kError) << "the controller steps one control period";
  EXPECT_EQ(p->set_real(kVrCommand, std::numeric_limits<double>::quiet_NaN()), kError) << "a NaN torque";
  double v = 0;
  EXPECT_EQ(p->get_real(9999, v), kError) << "an unknown value reference";
  EXPECT_EQ(c->get_real(kVrMode, v), kError) << "an Int32 read as a Float64";
  std::int32_t m = -1;
  EXPECT_EQ(c->get_int(kVrMode, m), kOk);
  EXPECT_EQ(m, 0);
  EXPECT_GE(p->log.errors, 9);
  EXPECT_GE(c->log.errors, 2);
  // Each message names the function as the version's header spells it.
  const std::string ver = std::to_string(GetParam());
  auto logged = [&](const std::string& text) {
    for (const std::string& s : p->log.messages)
      if (s.find(text) != std::string::npos) return true;
    return false;
  };
  EXPECT_TRUE(logged("fmi" + ver + "DoStep: communication step 0.0015")) << p->log.messages[0];
  EXPECT_TRUE(logged(std::string(GetParam() == 2 ? "fmi2GetReal" : "fmi3GetFloat64") + ": unknown value reference 9999"));
  EXPECT_TRUE(logged("fmi" + ver + "ExitInitializationMode: not allowed in instantiated"));
  // The refused calls changed nothing: the pair still steps from t = 0 (with the heavier payload).
  double cmd[6];
  for (int k = 0; k < 10; ++k) tick(*p, *c, k, cmd);
  // NaN samples: the flight software's own monitor holds, then goes safe.
  for (int k = 10; k < 40; ++k) {
    ASSERT_EQ(c->set_real(kVrSample + 7, std::numeric_limits<double>::quiet_NaN()), kOk);
    ASSERT_EQ(c->do_step(k * kH, kH), kOk);
  }
  EXPECT_EQ(c->get_int(kVrMode, m), kOk);
  EXPECT_EQ(m, 2) << "safe";
}

TEST_P(FmuApi, AWrongTokenOrResourcesIsRefusedAtInstantiation) {
  const std::string other = test_support::resources_dir("[plant.arm]\npayload_mass_kg = 30.0\n");
  const std::string token = test_support::token_of("plant", other);
  std::unique_ptr<FmuInstance> f;
  if (GetParam() == 3) f = std::make_unique<test_support::Fmi3Instance>(plant_lib_, "p", token, resources_);
  else f = std::make_unique<test_support::Fmi2Instance>(plant_lib_, "p", token, resources_);
  EXPECT_FALSE(f->ok());
  ASSERT_FALSE(f->log.messages.empty());
  EXPECT_NE(f->log.messages[0].find("instantiation token"), std::string::npos) << f->log.messages[0];
  std::unique_ptr<FmuInstance> g;
  if (GetParam() == 3) g = std::make_unique<test_support::Fmi3Instance>(plant_lib_, "p", token, "/nonexistent/");
  else g = std::make_unique<test_support::Fmi2Instance>(plant_lib_, "p", token, "/nonexistent/");
  EXPECT_FALSE(g->ok());
  ASSERT_FALSE(g->log.messages.empty());
  EXPECT_NE(g->log.messages[0].find("config.toml"), std::string::npos) << g->log.messages[0];
}

TEST_P(FmuApi, AnFmuStateRollsTheStepsBack) {
  auto p = plant();
  auto c = controller();
  ASSERT_EQ(p->enter_init() | c->enter_init() | p->exit_init() | c->exit_init(), kOk);
  double cmd[6];
  for (int k = 0; k < 300; ++k) tick(*p, *c, k, cmd);
  void* ps = nullptr;
  void* cs = nullptr;
  ASSERT_EQ(p->get_state(&ps), kOk);
  ASSERT_EQ(c->get_state(&cs), kOk);
  std::vector<double> first, second;
  for (int k = 300; k < 600; ++k) {
    tick(*p, *c, k, cmd);
    first.insert(first.end(), cmd, cmd + 6);
  }
  ASSERT_EQ(p->set_state(ps), kOk);
  ASSERT_EQ(c->set_state(cs), kOk);
  for (int k = 300; k < 600; ++k) {
    tick(*p, *c, k, cmd);
    second.insert(second.end(), cmd, cmd + 6);
  }
  EXPECT_EQ(std::memcmp(first.data(), second.data(), first.size() * sizeof(double)), 0);
  EXPECT_EQ(p->free_state(&ps), kOk);
  EXPECT_EQ(c->free_state(&cs), kOk);
  EXPECT_EQ(ps, nullptr);
  EXPECT_EQ(p->set_state(nullptr), kError);
}

TEST_P(FmuApi, InstancesAreIndependent) {
  auto a = plant("a");
  auto b = plant("b");
  auto ref = plant("ref");
  ASSERT_EQ(a->enter_init() | b->enter_init() | ref->enter_init(), kOk);
  ASSERT_EQ(b->set_real(kVrPayloadMass, 40.0), kOk);
  ASSERT_EQ(a->exit_init() | b->exit_init() | ref->exit_init(), kOk);
  for (auto* f : {a.get(), b.get(), ref.get()}) ASSERT_EQ(f->set_real(kVrCommand, 5.0), kOk);
  for (int k = 0; k < 200; ++k) {
    ASSERT_EQ(a->do_step(k * kH, kH), kOk);
    ASSERT_EQ(b->do_step(k * kH, kH), kOk);
    if (k % 2 == 1) {
      ASSERT_EQ(ref->do_step((k - 1) * kH, 2 * kH), kOk);  // two plant steps per doStep
    }
  }
  double qa = 0, qb = 0, qr = 0;
  ASSERT_EQ(a->get_real(200 + 3, qa), kOk);  // truth.q[3] = th1
  ASSERT_EQ(b->get_real(200 + 3, qb), kOk);
  ASSERT_EQ(ref->get_real(200 + 3, qr), kOk);
  EXPECT_TRUE(same(qa, qr)) << qa << " " << qr;
  EXPECT_NE(qa, qb);
}

INSTANTIATE_TEST_SUITE_P(Fmi, FmuApi, testing::Values(2, 3),
                         [](const testing::TestParamInfo<int>& i) { return "fmi" + std::to_string(i.param); });

}  // namespace
}  // namespace flexarm
