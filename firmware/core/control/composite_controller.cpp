#include "core/control/composite_controller.hpp"

#include "core/control/desired_trajectory.hpp"

namespace flexarm {
namespace {

inline double clamp(double v, double lim, std::int32_t& flags, int bit) {
  if (v > lim) {
    flags |= 1 << bit;
    return lim;
  }
  if (v < -lim) {
    flags |= 1 << bit;
    return -lim;
  }
  return v;
}

}  // namespace

CompositeController::CompositeController(const ControllerParams& params, const AvscGain& gain)
    : params_(params), model_(params.arm, params.avsc_design.modal_damping_ratio), gain_(gain) {}

void CompositeController::step(ControllerState& st, const SensorSample& s, ActuatorCommand& cmd,
                               ControllerTelemetry& tm) const {
  const ControllerParams& p = params_;
  PayloadSpaceModel m;
  model_.evaluate(s, m);

  const double t = p.scenario.tick_time(s.tick);  // time from the tick, never a clock
  const DesiredPose des = desired_pose(p.scenario, t);
  TrackingError te;
  te.e = m.Xc - des.x;
  te.e_dot = m.Xc_dot - des.xd;
  te.xdd_des = des.xdd;
  te.f1_hat = p.f1_hat_scale * m.f1;
  const SlidingModeOutput sm =
      p.law == TrackingLaw::kNtsmc ? ntsmc_law(te, p.ntsmc, p.switching) : smc_law(te, p.smc, p.switching);

  Vec3 tau = m.A_k * sm.u1;
  tm.tau_tracking = tau;
  tm.tau_avsc.setZero();
  Vec2 fm = Vec2::Zero();
  if (p.avsc_enabled) {
    const AvscOutput av = avsc_step(gain_, m, te.f1_hat + sm.u1);
    fm = av.fm;
    tau += av.tau;
    tm.tau_avsc = av.tau;
  }
  tm.fm_unsat = fm;

  std::int32_t flags = 0;
  cmd.tick = s.tick;
  cmd.t_s = t;
  for (int i = 0; i < 3; ++i) cmd.tau_Nm[i] = clamp(tau(i), p.tau_max_Nm(i), flags, i);
  for (int i = 0; i < 2; ++i) cmd.fm_N[i] = clamp(fm(i), p.fm_max_N(i), flags, 3 + i);
  const double uj = grasp_force_step(p.grasp, st.grasp, s.grip_force_N, p.scenario.tick_s());
  if (uj == p.grasp.uj_max_N || uj == p.grasp.uj_min_N) flags |= 1 << 5;
  cmd.uj_N = uj;
  cmd.mode = ActuatorMode::kNormal;

  tm.tick = s.tick;
  tm.xc = m.Xc;
  tm.xc_des = des.x;
  tm.err = te.e;
  tm.err_dot = te.e_dot;
  tm.s = sm.s;
  tm.u1 = sm.u1;
  tm.f1_hat = te.f1_hat;
  tm.grip_integral_Ns = st.grasp.integral_Ns;
  tm.saturated = flags;
}

}  // namespace flexarm
