#include "core/control/onboard_model.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <cmath>

namespace flexarm {

OnboardModel::OnboardModel(const ArmParams& nominal, double modal_damping_ratio) : arm_(nominal) {
  for (int i = 0; i < kNModes; ++i) c_modal_[i] = arm_.modal_damping(i, modal_damping_ratio);
}

void OnboardModel::evaluate(const SensorSample& s, PayloadSpaceModel& m) const {
  for (int i = 0; i < 3; ++i) {
    m.q(kXb + i) = s.base_pose[i];
    m.qd(kXb + i) = s.base_rate[i];
    m.q(kTh1 + i) = s.joint_angle[i];
    m.qd(kTh1 + i) = s.joint_rate[i];
  }
  for (int i = 0; i < kNModes; ++i) {
    m.q(kEta1 + i) = s.modal_coord[i];
    m.qd(kEta1 + i) = s.modal_rate[i];
  }
  ArmKinematics kin;
  ArmDynamicsTerms dyn;
  arm_.kinematics(m.q, m.qd, kin);
  arm_.dynamics(m.q, m.qd, kin, dyn);
  m.Xc = kin.Xc;
  m.Xc_dot = kin.Jc * m.qd;

  // Tau-free generalized forces Q0: elastic and (nominal) modal damping.
  Vec8 Q0 = Vec8::Zero();
  Vec2 elastic_damping;
  for (int i = 0; i < kNModes; ++i) {
    elastic_damping(i) = arm_.modal_stiffness(i) * m.q(kEta1 + i) + c_modal_[i] * m.qd(kEta1 + i);
    Q0(kEta1 + i) = -elastic_damping(i);
  }
  const Eigen::LLT<Mat8> llt(dyn.M);
  const Vec8 qdd0 = llt.solve(Q0 - dyn.h);
  Eigen::Matrix<double, kNq, 3> B = Eigen::Matrix<double, kNq, 3>::Zero();
  B.middleRows<3>(kTh1).setIdentity();
  const Eigen::Matrix<double, kNq, 3> MinvB = llt.solve(B);
  const Mat3 Phi = kin.Jc * MinvB;
  m.A_k = Phi.inverse();  // closed-form 3x3 inverse; |det| stays well away from 0 (section 3)
  m.f1 = kin.Jc * qdd0 + kin.Jc_dot_qd;
  m.eta_ddot0 = qdd0.segment<2>(kEta1);

  // Base elimination: M* = Mmm - Mbm^T Mbb^-1 Mbm, J* = Jcm - Jcb Mbb^-1 Mbm.
  const Mat3 Mbb = dyn.M.topLeftCorner<3, 3>();
  const Eigen::Matrix<double, 3, 5> Mbm = dyn.M.topRightCorner<3, 5>();
  const Eigen::Matrix<double, 5, 5> Mmm = dyn.M.bottomRightCorner<5, 5>();
  const Eigen::LLT<Mat3> lbb(Mbb);
  const Eigen::Matrix<double, 3, 5> MbbInvMbm = lbb.solve(Mbm);
  const Eigen::Matrix<double, 5, 5> Ms = Mmm - Mbm.transpose() * MbbInvMbm;
  const Eigen::Matrix<double, 3, 5> Js = kin.Jc.rightCols<5>() - kin.Jc.leftCols<3>() * MbbInvMbm;
  const Mat3 Jt_inv = Js.leftCols<3>().inverse();
  const Mat32 Je = Js.rightCols<2>();
  m.H1 = Ms.topLeftCorner<3, 3>() * Jt_inv;
  m.H2 = Ms.topRightCorner<3, 2>() - m.H1 * Je;
  m.N1 = Ms.bottomLeftCorner<2, 3>() * Jt_inv;
  m.N2 = Ms.bottomRightCorner<2, 2>() - m.N1 * Je;
  // eta rows at tau = 0, F_m = 0: N1 f1 + N2 eta_dd0 + v_eta + C eta_d + K eta = 0.
  m.v_eta = -(m.N1 * m.f1 + m.N2 * m.eta_ddot0 + elastic_damping);
}

}  // namespace flexarm
