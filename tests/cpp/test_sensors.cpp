// Sensor model: ideal by default; seeded noise with the configured spread, reproducible
// per (seed, tick, channel); quantization to the configured step.

#include <gtest/gtest.h>

#include <cmath>

#include "plant_config.hpp"
#include "round_trip.hpp"

namespace flexarm {
namespace {

struct Rig {
  PlantConfig cfg;
  PlantState s;
  Rig() {
    ConfigErrors e;
    EXPECT_TRUE(load_plant_config("", cfg, e));
    std::string err;
    EXPECT_TRUE(make_initial_state(cfg, s, err));
    s.q(kEta1) = 0.0123456789;
    s.qd(kTh1) = 0.25;
  }
};

TEST(Sensors, IdealByDefault) {
  Rig r;
  const Plant plant(r.cfg.params);
  SensorSample out;
  SensorModel(r.cfg.sensors).measure(plant, r.s, 7, 0.007, out);
  EXPECT_EQ(out.tick, 7);
  EXPECT_EQ(out.joint_angle[0], r.s.q(kTh1));
  EXPECT_EQ(out.joint_rate[0], r.s.qd(kTh1));
  EXPECT_EQ(out.modal_coord[0], r.s.q(kEta1));
  EXPECT_EQ(out.base_pose[0], r.s.q(kXb));
  EXPECT_EQ(out.hook_pos_m, r.s.q(kSj));
  EXPECT_EQ(out.grip_force_N, plant.contact_force(r.s.q, r.s.qd));
}

TEST(Sensors, SeededNoiseHasTheConfiguredSpreadAndIsReproducible) {
  Rig r;
  r.cfg.sensors.joint_angle_noise = 1e-4;
  r.cfg.sensors.seed = 42;
  const Plant plant(r.cfg.params);
  SensorModel sensors(r.cfg.sensors);
  double sum = 0.0, sum2 = 0.0;
  const int n = 20000;
  for (int k = 0; k < n; ++k) {
    SensorSample out;
    sensors.measure(plant, r.s, k, 0.0, out);
    const double d = out.joint_angle[1] - r.s.q(kTh2);
    sum += d;
    sum2 += d * d;
    EXPECT_EQ(out.joint_rate[1], r.s.qd(kTh2));  // other channels stay ideal
  }
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(sd, 1e-4, 3e-6);      // ~ 4 sigma of the estimate of a standard deviation
  EXPECT_NEAR(mean, 0.0, 3e-6);
  SensorSample a, b, c;
  sensors.measure(plant, r.s, 123, 0.0, a);
  sensors.measure(plant, r.s, 123, 0.0, b);
  sensors.measure(plant, r.s, 124, 0.0, c);
  EXPECT_EQ(a.joint_angle[0], b.joint_angle[0]);  // a function of (seed, tick, channel)
  EXPECT_NE(a.joint_angle[0], c.joint_angle[0]);
  EXPECT_NE(a.joint_angle[0] - r.s.q(kTh1), a.joint_angle[1] - r.s.q(kTh2));  // channels independent
  r.cfg.sensors.seed = 43;
  SensorSample other;
  SensorModel(r.cfg.sensors).measure(plant, r.s, 123, 0.0, other);
  EXPECT_NE(other.joint_angle[0], a.joint_angle[0]);
}

TEST(Sensors, QuantizationRoundsToTheStep) {
  Rig r;
  r.cfg.sensors.modal_quantum_m = 1e-5;
  r.cfg.sensors.joint_angle_quantum_rad = 1e-3;
  const Plant plant(r.cfg.params);
  SensorSample out;
  SensorModel(r.cfg.sensors).measure(plant, r.s, 0, 0.0, out);
  EXPECT_NEAR(out.modal_coord[0], 0.01235, 1e-15);
  EXPECT_NEAR(std::remainder(out.joint_angle[0], 1e-3), 0.0, 1e-12);
  EXPECT_LE(std::abs(out.joint_angle[0] - r.s.q(kTh1)), 0.5e-3 + 1e-15);
}

}  // namespace
}  // namespace flexarm

namespace flexarm {
namespace {

// The SIL plants' round-trip record: preallocated and capped, then full (never reallocated).
TEST(RoundTrips, CappedPreallocationAndNoGrowth) {
  std::vector<double> v;
  reserve_round_trips(v, 5);
  const std::size_t cap = v.capacity();
  ASSERT_GE(cap, 5u);
  for (int i = 0; i < 100; ++i) keep_round_trip(v, i);
  EXPECT_EQ(v.size(), cap);
  EXPECT_EQ(v.capacity(), cap);
  EXPECT_EQ(v.front(), 0.0);
  std::vector<double> big;
  reserve_round_trips(big, std::size_t{1} << 40);  // a huge --duration: bounded, no bad_alloc
  EXPECT_LE(big.capacity(), kMaxRttSamples + 16);
  EXPECT_GE(big.capacity(), kMaxRttSamples);
}

}  // namespace
}  // namespace flexarm
