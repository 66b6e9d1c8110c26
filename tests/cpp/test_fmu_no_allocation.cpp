// The FMUs' doStep allocates nothing: the plant FMU and the controller FMU, FMI 2.0 and 3.0,
// stepped as a pair through their C interface (dlopen) under the malloc counter, as the
// firmware's and the cycle's no-allocation tests count theirs.

#include <gtest/gtest.h>

#include "support/fmu_library.hpp"
#include "support/malloc_counter.hpp"

namespace flexarm {
namespace {

class FmuNoAllocation : public ::testing::TestWithParam<int> {};

TEST_P(FmuNoAllocation, DoStepOfThePair) {
  ASSERT_TRUE(testing::malloc_counter_works());
  void* pl = test_support::open_library(test_support::fmu_library(GetParam(), "plant"));
  void* cl = test_support::open_library(test_support::fmu_library(GetParam(), "controller"));
  const std::string res = test_support::resources_dir();
  {
    auto p = test_support::instantiate(GetParam(), pl, "plant", "plant", res);
    auto c = test_support::instantiate(GetParam(), cl, "controller", "controller", res);
    ASSERT_EQ(p->enter_init() | c->enter_init() | p->exit_init() | c->exit_init(), 0);
    auto fly = [&](int from, int to) {
      for (int k = from; k < to; ++k) {
        double y;
        for (std::uint32_t i = 0; i < 19; ++i) {
          p->get_real(1 + i, y);
          c->set_real(1 + i, y);
        }
        if (c->do_step(k * 1e-3, 1e-3) != 0) return false;
        for (std::uint32_t i = 0; i < 6; ++i) {
          c->get_real(100 + i, y);
          p->set_real(100 + i, y);
        }
        if (p->do_step(k * 1e-3, 1e-3) != 0) return false;
      }
      return true;
    };
    ASSERT_TRUE(fly(0, 200));
    testing::MallocCounter counter;
    ASSERT_TRUE(fly(200, 2200));
    EXPECT_EQ(counter.allocations(), 0u);
    EXPECT_EQ(counter.frees(), 0u);
  }
  dlclose(pl);
  dlclose(cl);
}

INSTANTIATE_TEST_SUITE_P(Fmi, FmuNoAllocation, ::testing::Values(2, 3),
                         [](const ::testing::TestParamInfo<int>& i) { return "fmi" + std::to_string(i.param); });

}  // namespace
}  // namespace flexarm
