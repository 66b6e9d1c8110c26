// Configuration validation: defaults are the paper scenario, and bad input is a clear error.

#include <gtest/gtest.h>

#include <toml++/toml.h>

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

TEST(Config, UnreachableInitialPoseIsAnError) {
  PlantConfig cfg;
  ConfigErrors errors;
  ASSERT_TRUE(load("[scenario]\ntraj_center = [20.0, 4.0, 0.0]\n", cfg, errors));
  PlantState s;
  std::string err;
  EXPECT_FALSE(make_initial_state(cfg, s, err));
  EXPECT_NE(err.find("reach"), std::string::npos);
}

}  // namespace
}  // namespace flexarm
