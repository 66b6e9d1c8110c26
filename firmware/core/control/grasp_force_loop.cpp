#include "core/control/grasp_force_loop.hpp"

namespace flexarm {

double grasp_force_step(const GraspParams& p, GraspState& st, double fc_N, double dt) {
  const double err = fc_N - p.force_desired_N;
  const double trial_integral = st.integral_Ns + err * dt;
  const double trial = p.force_desired_N - p.KI * trial_integral;
  double uj = trial;
  if (trial > p.uj_max_N) {
    uj = p.uj_max_N;
  } else if (trial < p.uj_min_N) {
    uj = p.uj_min_N;
  } else {
    st.integral_Ns = trial_integral;
  }
  // Saturated: integrate only if that moves the output back inside the limits.
  if (uj != trial) {
    const bool unwinds = (uj == p.uj_max_N && err > 0.0) || (uj == p.uj_min_N && err < 0.0);
    if (unwinds) st.integral_Ns = trial_integral;
  }
  return uj;
}

}  // namespace flexarm
