// The sample's one table (core/sample_channels.hpp) through what derives from it: each channel
// set by index lands in the LCM message's field of its name, comes back, is checked for
// finiteness, and reaches the monitor's pass. The values are the channel indices, so a channel
// out of place shows which. tests/py/test_sample_layout.py holds the LCM type and the DBC.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "core/sample_channels.hpp"
#include "drivers/lcm/lcm_messages.hpp"
#include "fsw/sample_validation.hpp"

namespace flexarm {
namespace {

TEST(SampleLayout, EachChannelIsTheLcmFieldOfItsName) {
  SensorSample s;
  for (int c = 0; c < kSampleChannels; ++c) sample_channel(s, c) = 100.0 + c;
  sensor_sample_t m{};
  to_lcm(s, m);
  // By name, not by the table: base_pose[2] is channel 2, joint_angle[1] 7, modal_rate[0] 14, ...
  EXPECT_EQ(m.base_pose[2], 102.0);
  EXPECT_EQ(m.base_rate[0], 103.0);
  EXPECT_EQ(m.joint_angle[1], 107.0);
  EXPECT_EQ(m.joint_rate[2], 111.0);
  EXPECT_EQ(m.modal_coord[1], 113.0);
  EXPECT_EQ(m.modal_rate[0], 114.0);
  EXPECT_EQ(m.grip_force_N, 116.0);
  EXPECT_EQ(m.hook_pos_m, 117.0);
  EXPECT_EQ(m.hook_rate_mps, 118.0);
  SensorSample back;
  from_lcm(m, back);
  for (int c = 0; c < kSampleChannels; ++c) EXPECT_EQ(sample_channel(back, c), 100.0 + c) << sample_channel_name(c);
  EXPECT_STREQ(sample_channel_name(7), "joint_angle[1]");
  EXPECT_STREQ(sample_channel_name(kSampleChannels), "none");
}

TEST(SampleLayout, EveryChannelIsCheckedForFiniteness) {
  for (int c = 0; c < kSampleChannels; ++c) {
    SensorSample s;
    EXPECT_TRUE(all_finite(s));
    sample_channel(s, c) = std::numeric_limits<double>::quiet_NaN();
    EXPECT_FALSE(all_finite(s)) << sample_channel_name(c);
  }
}

TEST(SampleLayout, TheFieldsCoverTheChannelsInOrder) {
  int next = 0;
  SensorSample s;
  for_each_sample_field(s, [&next](SampleField f, double*, int length) {
    EXPECT_EQ(first_channel(f), next);
    next += length;
  });
  EXPECT_EQ(next, kSampleChannels);
  EXPECT_EQ(kSampleChannels, 19);
}

}  // namespace
}  // namespace flexarm
