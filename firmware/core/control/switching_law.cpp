#include "core/control/switching_law.hpp"

#include <cmath>

namespace flexarm {

double sat(double x) { return x > 1.0 ? 1.0 : (x < -1.0 ? -1.0 : x); }
double sgn(double x) { return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : 0.0); }

double fuzzy_membership(const FuzzyRuleBase& r, int i, double x) {
  if (i == 0 && x <= r.centre[0]) return 1.0;
  if (i == kFuzzySets - 1 && x >= r.centre[kFuzzySets - 1]) return 1.0;
  const double m = 1.0 - std::abs(x - r.centre[i]) / r.half_width[i];
  return m > 0.0 ? m : 0.0;
}

double fuzzy_switching(const FuzzyRuleBase& r, double s_hat) {
  double num = 0.0, den = 0.0;
  for (int i = 0; i < kFuzzySets; ++i) {
    const double mu = fuzzy_membership(r, i, s_hat);
    num += mu * r.output[i];
    den += mu;
  }
  return den > 0.0 ? num / den : 0.0;
}

bool fuzzy_rule_base_valid(const FuzzyRuleBase& r, const char** reason) {
  for (int i = 0; i < kFuzzySets; ++i) {
    if (!(r.half_width[i] > 0.0)) {
      *reason = "half widths must be positive";
      return false;
    }
    if (i > 0 && !(r.centre[i] > r.centre[i - 1])) {
      *reason = "centres must be strictly increasing";
      return false;
    }
    // Neighbouring triangles must overlap, or s_hat between them fires no rule.
    if (i > 0 && !(r.centre[i] - r.centre[i - 1] < r.half_width[i] + r.half_width[i - 1] + 1e-12)) {
      *reason = "neighbouring sets must overlap (centre spacing <= sum of half widths)";
      return false;
    }
  }
  return true;
}

Eigen::Vector3d switching_term(const SwitchingParams& p, const Eigen::Vector3d& s) {
  Eigen::Vector3d out;
  for (int i = 0; i < 3; ++i) {
    switch (p.kind) {
      case SwitchingKind::kSgn: out(i) = -p.Ks * sgn(s(i)); break;
      case SwitchingKind::kSat: out(i) = -p.Ks * sat(s(i) / p.delta); break;
      case SwitchingKind::kFuzzy: out(i) = p.Ks * fuzzy_switching(p.rules, s(i) / p.delta); break;
    }
  }
  return out;
}

}  // namespace flexarm
