#pragma once
// The composite law (paper eq. 32, 43; docs/model.md §4-§6):
//   tau = A_k u1 + H2 N2^-1 F_m,  F_m from the AVSC,  uj from the grasp-force loop,
// with u1 from the NTSMC (default) or the SMC baseline. One step is a pure function of
// (parameters, state, sample) -> (command, telemetry): no clock, no globals, no I/O, no
// allocation. Outputs are saturated to the configured limits.

#include <Eigen/Core>

#include "core/control/scenario.hpp"
#include "core/control/avsc.hpp"
#include "core/control/grasp_force_loop.hpp"
#include "core/control/onboard_model.hpp"
#include "core/control/sliding_mode_laws.hpp"
#include "core/interfaces.hpp"

namespace flexarm {

enum class TrackingLaw { kSmc, kNtsmc };

struct ControllerParams {
  ScenarioParams scenario;
  ArmParams arm;                 // nominal model
  double f1_hat_scale = 0.8;     // f1_hat = scale * f1 (the paper's model error)
  TrackingLaw law = TrackingLaw::kNtsmc;
  SmcParams smc;
  NtsmcParams ntsmc;
  SwitchingParams switching;
  GraspParams grasp;
  bool avsc_enabled = true;
  AvscDesign avsc_design;        // the design of the gain it runs with (checked at boot: config/gain_table.hpp)
  Vec3 tau_max_Nm = Vec3::Constant(500.0);
  Vec2 fm_max_N = Vec2::Constant(50.0);
};

struct ControllerState {
  GraspState grasp;
};

struct ControllerTelemetry {
  std::int64_t tick = 0;
  // Zero until the controller first runs (Eigen leaves a vector uninitialized): a record is
  // the same bits wherever it is copied (core/cycle/cycle_records.hpp).
  Vec3 xc = Vec3::Zero(), xc_des = Vec3::Zero(), err = Vec3::Zero(), err_dot = Vec3::Zero(), s = Vec3::Zero(),
       u1 = Vec3::Zero(), f1_hat = Vec3::Zero();
  Vec3 tau_tracking = Vec3::Zero();  // A_k u1
  Vec3 tau_avsc = Vec3::Zero();      // H2 N2^-1 F_m
  Vec2 fm_unsat = Vec2::Zero();      // F_m before saturation
  double grip_integral_Ns = 0.0;
  std::int32_t saturated = 0;  // bit i: tau_i (0-2), fm_i (3-4), uj (5)
};

class CompositeController {
 public:
  CompositeController(const ControllerParams& params, const AvscGain& gain);

  const ControllerParams& params() const { return params_; }
  const OnboardModel& model() const { return model_; }

  void step(ControllerState& st, const SensorSample& s, ActuatorCommand& cmd, ControllerTelemetry& tm) const;

 private:
  ControllerParams params_;
  OnboardModel model_;
  AvscGain gain_;
};

}  // namespace flexarm
