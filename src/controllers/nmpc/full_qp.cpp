// The full (multiple-shooting) sub-QP: cost, bounds and the equalities (dynamics and the
// end-of-step relation) linearised at an iterate, for the ProxQP backend and the tests.
#include "dcmpc/controllers/nmpc/formulation.hpp"

#include <algorithm>
#include <cmath>

namespace dcmpc {

using namespace nmpc;

void NmpcFormulation::fill_cost(DenseQp& qp) const {
  qp.H.setZero();
  qp.g.setZero();
  const NmpcWeights& W = p_.weights;
  for (int i = 0; i < H_; ++i) {
    const int o = kStageSize * i;
    const double w[kStageSize] = {W.dcm_error.x(), W.dcm_error.y(), W.zmp_offset.x(), W.zmp_offset.y(),
                                  W.step_position.x(), W.step_position.y(), W.dcm_offset.x(), W.dcm_offset.y(),
                                  W.step_time, W.hip[0], W.hip[1]};
    for (int k = 0; k < kStageSize; ++k) qp.H(o + k, o + k) = 2.0 * w[k];
    const double wl[kLookaheadSize] = {W.step_position.x(), W.step_position.y(), W.step_time, W.dcm_offset.x(),
                                       W.dcm_offset.y()};
    for (int j = 0; j < N_; ++j)
      for (int k = 0; k < kLookaheadSize; ++k) qp.H(lookahead_index(i, j, k), lookahead_index(i, j, k)) = 2.0 * wl[k];
  }
  fill_offset_cost(qp);  // the delta b weights of the current call (the lookahead_slack_* options)
  qp.hessian_changed = true;
}

void NmpcFormulation::fill_bounds(DenseQp& qp) const {
  qp.lb = lb_;
  qp.ub = ub_;
}

void NmpcFormulation::fill_equalities(const Eigen::VectorXd& v, DenseQp& qp) const {
  qp.A.setZero();
  const Vec2 k(p_.cmp_per_hip_accel[1], p_.cmp_per_hip_accel[0]);  // x: pitch, y: roll
  for (int i = 0; i < H_; ++i) {
    const int o = kStageSize * i;
    for (int a = 0; a < 2; ++a) {
      const int hip = (a == 0) ? kHipPitch : kHipRoll;
      const int zmp = kZmpX + a;
      // dynamics: xi_{i+1} - alpha xi_i + beta c_i = 0  (xi_0 is the parameter)
      const int rd = 4 * i + a;
      qp.A(rd, o + kStateX + a) = 1.0;
      if (i > 0) qp.A(rd, kStageSize * (i - 1) + kStateX + a) = -alpha_;
      qp.A(rd, o + zmp) = beta_;
      qp.A(rd, o + hip) = beta_ * k[a];
      qp.b[rd] = ((i == 0) ? alpha_ * xi0_[a] : 0.0) - beta_ * dynamics_shift(i)[a];
      // end of step: F = du + db - rhs(dT, c, xi_i) = 0 (the relation), linearised at v
      const int rr = 4 * i + 2 + a;
      const LinearisedRelation L = linearise_relation(v, i, a);
      const double du_a = step_in_input_axes(i, v.segment<2>(o + kStepX))[a];
      const double F = du_a + v[o + kOffsetX + a] - L.rhs;
      qp.A(rr, o + kStepX + a) = 1.0;
      if (step_rotated(i))  // delta u = R delta u' (swing-foot axes)
        for (int b = 0; b < 2; ++b) qp.A(rr, o + kStepX + b) = step_axis(i, a, b);
      qp.A(rr, o + kOffsetX + a) = 1.0;
      qp.A(rr, o + kTime) = -L.gT;
      qp.A(rr, o + zmp) = -L.gc;
      qp.A(rr, o + hip) = -L.gc * k[a];
      double lin = du_a + v[o + kOffsetX + a] - L.gT * L.dT_bar - L.gc * (L.c_bar - L.c_known);
      if (i > 0) {
        qp.A(rr, kStageSize * (i - 1) + kStateX + a) = -L.gx;
        lin -= L.gx * L.xi_bar;
      }
      qp.b[rr] = lin - F;
    }
  }
  // later steps (multi-step lookahead), linearised at v:
  //   du^j + db^j - du^{j-1} - G db^{j-1} - gT dT^j = rho (G - E) - gT dT_bar;  a step not planned: db^j = 0
  for (int i = 0; i < H_; ++i)
    for (int j = 0; j < N_; ++j)
      for (int a = 0; a < 2; ++a) {
        const int row = 4 * H_ + 2 * (N_ * i + j) + a;
        qp.A(row, lookahead_index(i, j, kLOffsetX + a)) = 1.0;
        if (!lookahead_valid(i, j)) {
          qp.b[row] = 0.0;
          continue;
        }
        double G, gT, dT_bar;
        lookahead_linearise(v, i, j, a, G, gT, dT_bar);
        qp.A(row, lookahead_index(i, j, kLStepX + a)) = 1.0;
        qp.A(row, lookahead_index(i, j, kLTime)) = -gT;
        if (j == 0) {
          for (int b = 0; b < 2; ++b) qp.A(row, index(i, kStepX + b)) = -step_axis(i, a, b);
          qp.A(row, index(i, kOffsetX + a)) = -G;
        } else {
          qp.A(row, lookahead_index(i, j - 1, kLStepX + a)) = -1.0;
          qp.A(row, lookahead_index(i, j - 1, kLOffsetX + a)) = -G;
        }
        qp.b[row] = lookahead_offset(i, j)[a] * (G - lookahead_growth(i, j)) - gT * dT_bar;
      }
}

}  // namespace dcmpc
