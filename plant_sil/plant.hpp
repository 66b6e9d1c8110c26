#pragma once
// The truth model of the SIL: free-floating base + 3-link arm (link 3 flexible, 2 assumed
// modes) + grasped payload + gripper hook, integrated with fixed-step RK4.
// q9 = [xb, yb, thb, th1, th2, th3, eta1, eta2, sj]; SI units. See docs/model.md §1-§4 and §7.
// After construction nothing allocates: step() is safe for a real-time loop.

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <cstdint>

#include "core/interfaces.hpp"
#include "core/model/arm_model.hpp"

namespace flexarm {

constexpr int kNqPlant = 9;
constexpr int kSj = 8;  // index of the hook coordinate
using Vec9 = Eigen::Matrix<double, kNqPlant, 1>;
using Mat9 = Eigen::Matrix<double, kNqPlant, kNqPlant>;

struct GripperParams {
  double hook_mass_kg = 0.25;
  double contact_gap_m = 1.0;             // palm-to-far-side distance (payload diameter)
  double contact_stiffness_N_m = 1.0e4;   // kc
  double contact_damping_Ns_m = 70.0;     // cc
  double hook_damping_Ns_m = 0.5;         // bj
  double actuator_gain = 0.8;             // kg: true force per unit command (controller assumes 1)
};

struct DisturbanceParams {
  bool enabled = true;
  double joint_friction_Nm = 0.1;    // d1 = a sgn(th_dot)
  double joint_harmonic_Nm = 0.01;   // d2 = a cos(w t) on each joint
  double joint_harmonic_rad_s = 5.0;
  double modal_friction_N = 0.01;    // d3 = a sgn(eta_dot)
  double sgn_smoothing = 1.0e-3;     // sgn(v) ~ tanh(v / this)
};

struct PlantParams {
  ArmParams arm;
  GripperParams gripper;
  DisturbanceParams disturbances;
  double modal_damping_ratio = kModalDampingRatio;  // zeta of each mode (modal mass 1)
  double tick_s = 1.0e-3;              // control period
  int substeps = 2;                    // RK4 steps per tick
};

struct PlantInput {
  Vec3 tau_Nm = Vec3::Zero();    // joint torques on th1..th3
  Vec2 fm_N = Vec2::Zero();      // modal actuator forces on eta1, eta2
  double uj_N = 0.0;             // gripper command (force pulling the hook toward the palm)
};

// What the actuators apply over [t_k, t_k+1) for command k: the one mapping from the
// flight computer's command to the plant's input (the true gripper gain is the plant's).
inline PlantInput to_plant_input(const ActuatorCommand& c) {
  PlantInput in;
  in.tau_Nm = Vec3(c.tau_Nm[0], c.tau_Nm[1], c.tau_Nm[2]);
  in.fm_N = Vec2(c.fm_N[0], c.fm_N[1]);
  in.uj_N = c.uj_N;
  return in;
}

// Full state plus energy bookkeeping integrated with the same RK4.
struct PlantState {
  Vec9 q = Vec9::Zero();
  Vec9 qd = Vec9::Zero();
  double work_actuators_J = 0.0;     // int (tau . th_dot + fm . eta_dot - kg uj sj_dot) dt
  double work_nonconservative_J = 0.0;  // disturbances, damping and contact damping
};

// Quantities derived from a state (for logging, sensors and tests).
struct PlantOutputs {
  Vec3 payload_pose;
  double contact_force_N;       // hook-payload contact force (>= 0)
  double kinetic_energy_J;
  double potential_energy_J;    // elastic + contact spring
  Vec3 momentum;                // linear (2) and angular about the base centre (1)
};

class Plant {
 public:
  explicit Plant(const PlantParams& params);

  const PlantParams& params() const { return p_; }
  const ArmModel& model() const { return model_; }

  // Advances the state over tick k: [t_k, t_k+1) with the input held, t_k = k * tick_s.
  void step(PlantState& s, const PlantInput& u, std::int64_t tick) const;

  // Accelerations and work rates at (state, input, time). Exposed for tests.
  struct Derivative {
    Vec9 qdd;
    double power_actuators_W;
    double power_nonconservative_W;
  };
  void derivative(const Vec9& q, const Vec9& qd, const PlantInput& u, double t, Derivative& out) const;

  // Mass matrix and bias of the 9 coordinates (arm + hook).
  void mass_and_bias(const Vec9& q, const Vec9& qd, Mat9& M, Vec9& h) const;

  double contact_force(const Vec9& q, const Vec9& qd) const;
  void outputs(const PlantState& s, PlantOutputs& out) const;

 private:
  PlantParams p_;
  ArmModel model_;
  double modal_damping_[kNModes];
  double h_;

  // mass_and_bias() with only the lower triangle of M written (what the solver reads).
  void mass_and_bias_lower(const Vec9& q, const Vec9& qd, Mat9& M, Vec9& h) const;
};

}  // namespace flexarm
