// The executive's cycle on the Cortex-M7 image (fsw/image_cycle.hpp) allocates nothing in steady
// state: each operation is one write of an input record and one read of the output record. The
// image is QEMU's (FLEXARM_M7_IMAGE, the build/m7 ELF; tests/py/test_pil.py runs this test with
// it, after building the image); without it the test skips. Its commands are the in-process
// cycle's, bit for bit, in the same run.

#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "core/control/avsc.hpp"
#include "fsw/cycle_runner.hpp"
#include "fsw/image_cycle.hpp"
#include "support/malloc_counter.hpp"
#include "support/paper_samples.hpp"

namespace flexarm {
namespace {

using test_support::sample_input;

bool same(const ActuatorCommand& a, const ActuatorCommand& b) {  // bit for bit, field by field (not the padding)
  const auto eq = [](double x, double y) { return std::memcmp(&x, &y, sizeof x) == 0; };
  bool ok = a.tick == b.tick && eq(a.t_s, b.t_s) && eq(a.uj_N, b.uj_N) && a.mode == b.mode;
  for (int i = 0; i < 3; ++i) ok = ok && eq(a.tau_Nm[i], b.tau_Nm[i]);
  for (int i = 0; i < 2; ++i) ok = ok && eq(a.fm_N[i], b.fm_N[i]);
  return ok;
}

TEST(ImageCycleNoAllocation, StepsOnTheImageAllocateNothing) {
  const char* image = std::getenv("FLEXARM_M7_IMAGE");
  if (image == nullptr || *image == '\0') GTEST_SKIP() << "FLEXARM_M7_IMAGE not set (tests/py/test_pil.py sets it)";
  ASSERT_TRUE(testing::malloc_counter_works());
  ControllerParams cp;
  const std::vector<SensorSample> samples = test_support::paper_samples(2500, cp);
  const SafetyPolicy safety{};
  ImageCycle on_image(cp, safety, compiled_avsc_design_hash());
  InProcessCycle here(cp, compiled_avsc_gain(), safety);
  std::string err;
  ASSERT_TRUE(on_image.boot(image, "qemu-system-arm", err)) << err;
  std::size_t differ = 0;
  auto fly = [&](std::size_t from, std::size_t to) {
    for (std::size_t k = from; k < to; ++k) {
      const CycleInput in = sample_input(samples[k]);
      const ActuatorCommand a = on_image.step(in).command;
      const ActuatorCommand b = here.step(in).command;
      if (!same(a, b)) ++differ;
    }
  };
  fly(0, 500);  // warm-up
  {
    testing::MallocCounter counter;
    fly(500, samples.size());
    EXPECT_EQ(counter.allocations(), 0u);
    EXPECT_EQ(counter.frees(), 0u);
  }
  EXPECT_EQ(on_image.failure(), nullptr) << on_image.failure();
  EXPECT_EQ(differ, 0u);
  ASSERT_TRUE(on_image.finish(err)) << err;
  EXPECT_EQ(on_image.stats().steps, static_cast<std::int64_t>(samples.size()));
}

}  // namespace
}  // namespace flexarm
