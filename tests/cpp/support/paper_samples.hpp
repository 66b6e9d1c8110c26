#pragma once
// The first n sensor samples of the paper's closed loop (default configuration), for tests that
// drive a flight cycle with realistic data (cp receives the controller's parameters), and a
// sample as the tick's input of a cycle: new, whole, of its own tick.

#include <gtest/gtest.h>

#include <vector>

#include "closed_loop.hpp"
#include "config/controller_config.hpp"
#include "core/cycle/flight_cycle.hpp"
#include "plant_config.hpp"

namespace flexarm::test_support {

inline std::vector<SensorSample> paper_samples(int n, ControllerParams& cp) {
  PlantConfig pc;
  ConfigErrors errors;
  EXPECT_TRUE(load_plant_config("", pc, errors)) << errors.joined();
  EXPECT_TRUE(load_controller_config("", cp, errors)) << errors.joined();
  ClosedLoop loop(pc, cp, compiled_avsc_gain());
  std::vector<SensorSample> samples;
  for (int k = 0; k < n; ++k) {
    loop.step();
    samples.push_back(loop.sample());
  }
  return samples;
}

inline CycleInput sample_input(const SensorSample& s, CycleInput::Data data = CycleInput::Data::kSample) {
  CycleInput in;
  in.tick = s.tick;
  in.data = data;
  in.sample = s;
  in.age = DataAge{true, s.tick, false};
  return in;
}

}  // namespace flexarm::test_support
