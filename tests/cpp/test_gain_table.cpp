// The AVSC gain a controller runs with (config/gain_table.hpp): the compiled-in one for its own
// design, a checked gain table for any other, and every refusal naming what to do.

#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>

#include "config/gain_table.hpp"
#include "drivers/lcm/run_info.hpp"

namespace flexarm {
namespace {

ControllerParams params_of(const std::string& toml) {
  ControllerParams cp;
  ConfigErrors errors;
  EXPECT_TRUE(load_controller_config_text(toml, cp, errors)) << errors.joined();
  return cp;
}

AvscGain some_gain() {
  AvscGain G;
  G << 0.1, 0.0, 1.5, -0.0, 1e-300, 2.0, 0.0, 3.25;
  return G;
}

std::string table_json(std::uint64_t design, const AvscGain& G, std::uint64_t table) {
  return "{\"design_hash\": \"" + hex16(design) + "\", \"gain_bits\": \"" + gain_bits_text(G) +
         "\", \"table_hash\": \"" + hex16(table) + "\"}";
}

TEST(GainTable, TheDefaultDesignRunsTheCompiledInGain) {
  ResolvedGain g;
  ConfigErrors errors;
  ASSERT_TRUE(resolve_avsc_gain(params_of(""), "", g, errors)) << errors.joined();
  EXPECT_TRUE(g.compiled);
  EXPECT_EQ(g.design_hash, compiled_avsc_design_hash());
  EXPECT_TRUE(g.gain == compiled_avsc_gain());
}

TEST(GainTable, AnotherDesignWithoutATableIsRefusedNamingTheWayOut) {
  for (const char* toml : {"[controller.lqr]\nW_diag = [60.0, 6.0, 6.0, 6.0]\n", "[controller.arm]\nlink3_EI_Nm2 = 250.0\n"}) {
    ResolvedGain g;
    ConfigErrors errors;
    EXPECT_FALSE(resolve_avsc_gain(params_of(toml), "", g, errors)) << toml;
    EXPECT_NE(errors.joined().find("controller.lqr"), std::string::npos) << errors.joined();
    EXPECT_NE(errors.joined().find("--gain FILE"), std::string::npos) << errors.joined();
    EXPECT_NE(errors.joined().find("tools/flexarm gains"), std::string::npos) << errors.joined();
  }
}

TEST(GainTable, BitsRoundTripExactlyIncludingSignedZeroAndSubnormalScale) {
  const AvscGain G = some_gain();
  AvscGain back;
  ASSERT_TRUE(parse_gain_bits(gain_bits_text(G), back));
  for (int i = 0; i < 8; ++i) {
    const double a = G(i / 4, i % 4), b = back(i / 4, i % 4);
    EXPECT_EQ(0, std::memcmp(&a, &b, sizeof a)) << i;
  }
  EXPECT_FALSE(parse_gain_bits("", back));
  EXPECT_FALSE(parse_gain_bits(gain_bits_text(G) + ",", back));
  std::string upper = gain_bits_text(G);
  upper[0] = 'G';
  EXPECT_FALSE(parse_gain_bits(upper, back));
  std::string nan_bits = gain_bits_text(G);
  nan_bits.replace(0, 16, "7ff8000000000000");
  EXPECT_FALSE(parse_gain_bits(nan_bits, back));
}

TEST(GainTable, AnIntactTableOfTheDesignIsAccepted) {
  const ControllerParams cp = params_of("[controller.arm]\nlink3_EI_Nm2 = 100.0\n");
  const std::uint64_t design = avsc_design_hash(cp.avsc_design);
  const AvscGain G = some_gain();
  const std::string path = ::testing::TempDir() + "/gain_table_ok.json";
  std::ofstream(path) << table_json(design, G, gain_table_hash(design, G));
  ResolvedGain g;
  ConfigErrors errors;
  ASSERT_TRUE(resolve_avsc_gain(cp, path, g, errors)) << errors.joined();
  EXPECT_FALSE(g.compiled);
  EXPECT_EQ(g.design_hash, design);
  EXPECT_TRUE(g.gain == G);
  std::remove(path.c_str());
}

TEST(GainTable, EveryDamagedOrForeignTableIsRefusedWithItsReason) {
  const ControllerParams cp = params_of("[controller.arm]\nlink3_EI_Nm2 = 100.0\n");
  const std::uint64_t design = avsc_design_hash(cp.avsc_design);
  const AvscGain G = some_gain();
  AvscGain edited = G;
  edited(0, 2) = 1.6;
  struct Case {
    std::string text, expect;
  } cases[] = {
      {"not json", "not a JSON object"},
      {"[1, 2]", "not a JSON object"},
      {"{\"gain_bits\": \"" + gain_bits_text(G) + "\", \"table_hash\": \"0000000000000000\"}", "no \"design_hash\""},
      {table_json(design, edited, gain_table_hash(design, G)), "was edited or damaged"},
      {table_json(design + 1, G, gain_table_hash(design + 1, G)), "is the gain of AVSC design"},
      {"{\"design_hash\": \"XYZ\", \"gain_bits\": \"\", \"table_hash\": \"\"}", "16 lower-case hex digits"},
      {"{\"design_hash\": \"" + hex16(design) + "\", \"gain_bits\": \"1,2\", \"table_hash\": \"" + hex16(design) + "\"}",
       "gain_bits must be"},
  };
  for (const Case& c : cases) {
    AvscGain out;
    ConfigErrors errors;
    EXPECT_FALSE(parse_gain_table(c.text, "t.json", design, out, errors)) << c.text;
    EXPECT_NE(errors.joined().find(c.expect), std::string::npos) << "got: " << errors.joined() << "\nfor: " << c.text;
    EXPECT_NE(errors.joined().find("t.json: "), std::string::npos) << errors.joined();
  }
  ResolvedGain g;
  ConfigErrors errors;
  EXPECT_FALSE(resolve_avsc_gain(cp, "/nonexistent/gain.json", g, errors));
  EXPECT_NE(errors.joined().find("/nonexistent/gain.json: cannot open"), std::string::npos) << errors.joined();
}

}  // namespace
}  // namespace flexarm
