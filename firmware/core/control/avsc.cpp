#include "core/control/avsc.hpp"

#include <Eigen/LU>
#include <cstring>

#include "avsc_gain_generated.hpp"

namespace flexarm {

std::uint64_t avsc_design_hash(const AvscDesign& d) {
  const double values[] = {d.W_diag[0], d.W_diag[1], d.W_diag[2], d.W_diag[3], d.R_diag[0],
                           d.R_diag[1], d.modal_damping_ratio, d.link3_EI_Nm2, d.link3_mass_kg,
                           d.link3_length_m};
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (double v : values) {
    std::uint64_t bits;
    std::memcpy(&bits, &v, sizeof bits);
    for (int byte = 0; byte < 8; ++byte) {  // little-endian byte order, fixed
      h ^= (bits >> (8 * byte)) & 0xffu;
      h *= 0x100000001b3ull;
    }
  }
  return h;
}

AvscGain compiled_avsc_gain() {
  AvscGain G;
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 4; ++c) G(r, c) = generated::kAvscGain[r][c];
  return G;
}

std::uint64_t compiled_avsc_design_hash() { return generated::kAvscDesignHash; }

AvscOutput avsc_step(const AvscGain& G, const PayloadSpaceModel& m, const Vec3& xc_dd_est) {
  AvscOutput o;
  Eigen::Vector4d x;
  x << m.q(kEta1), m.q(kEta2), m.qd(kEta1), m.qd(kEta2);
  o.u2 = -G * x;
  const Mat2 N2inv = m.N2.inverse();
  o.fm = o.u2 + N2inv * (m.N1 * xc_dd_est + m.v_eta);
  o.tau = m.H2 * (N2inv * o.fm);
  return o;
}

}  // namespace flexarm
