#pragma once
// Switching term of the sliding-mode laws (paper eq. 24, 28, 30-31):
//   sgn:   -Ks sgn(s)
//   sat:   -Ks sat(s / delta)
//   fuzzy: Ks du(s_hat), s_hat = s / delta, du from 7 triangular sets NB..PB with singleton
//          outputs and weighted-average defuzzification (eq. 31). With evenly spaced sets
//          and outputs -centre, du = -sat(s_hat) exactly.

#include <Eigen/Core>

namespace flexarm {

constexpr int kFuzzySets = 7;

enum class SwitchingKind { kSgn, kSat, kFuzzy };

struct FuzzyRuleBase {
  // Centres strictly increasing; the first and last sets are shoulders (membership 1
  // beyond their centre). outputs[i] is the singleton of rule "s_hat is set i".
  double centre[kFuzzySets] = {-1.0, -2.0 / 3.0, -1.0 / 3.0, 0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0};
  double half_width[kFuzzySets] = {1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0};
  double output[kFuzzySets] = {1.0, 2.0 / 3.0, 1.0 / 3.0, 0.0, -1.0 / 3.0, -2.0 / 3.0, -1.0};
};

struct SwitchingParams {
  SwitchingKind kind = SwitchingKind::kFuzzy;
  double Ks = 5.0;      // switching gain
  double delta = 0.05;  // boundary-layer thickness
  FuzzyRuleBase rules;
};

// Membership of set i at x (triangles; shoulders at both ends).
double fuzzy_membership(const FuzzyRuleBase& r, int i, double x);
// Defuzzified output du(s_hat) of eq. 31. Requires a covering rule base (validated at boot).
double fuzzy_switching(const FuzzyRuleBase& r, double s_hat);
// Checks that every s_hat has non-zero total membership; false with a reason otherwise.
bool fuzzy_rule_base_valid(const FuzzyRuleBase& r, const char** reason);

double sat(double x);
double sgn(double x);

// The additive switching term of u1, per component.
Eigen::Vector3d switching_term(const SwitchingParams& p, const Eigen::Vector3d& s);

}  // namespace flexarm
