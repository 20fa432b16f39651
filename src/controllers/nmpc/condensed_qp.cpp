// CondensedQpBuilder: the NMPC's sub-QP condensed onto the 7H inputs (condensed_qp.hpp).
#include "dcmpc/controllers/nmpc/condensed_qp.hpp"

#include <cmath>

namespace dcmpc {

using namespace nmpc;

CondensedQpBuilder::CondensedQpBuilder(const NmpcFormulation& formulation)
    : H_(formulation.horizon()), alpha_(formulation.alpha()),
      gamma_(Eigen::MatrixXd::Zero(H_ + 1, H_)), alpha_pow_(H_ + 1), row_(H_),
      zrow_(Eigen::VectorXd::Zero(formulation.reduced_variables())),
      nonzero_(Eigen::VectorXi::Zero(formulation.reduced_variables())) {
  for (int a = 0; a < 2; ++a) {
    gram_[a] = Eigen::MatrixXd::Zero(H_, H_);
    cross_u_[a] = Eigen::MatrixXd::Zero(H_, H_);
    cross_t_[a] = Eigen::MatrixXd::Zero(H_, H_);
    lin_c_[a] = Eigen::VectorXd::Zero(H_);
  }
  // xi_k = alpha^k xi_0 + sum_{j<k} gamma(k, j) c_j with gamma(k, j) = -beta alpha^{k-1-j}
  const double beta = formulation.beta();
  alpha_pow_[0] = 1.0;
  for (int k = 1; k <= H_; ++k) alpha_pow_[k] = alpha_pow_[k - 1] * alpha_;
  for (int k = 1; k <= H_; ++k)
    for (int j = 0; j < k; ++j) gamma_(k, j) = -beta * alpha_pow_[k - 1 - j];
}

// Condensing. For axis a, with c_j the CMP offset of stage j (its known part d_j apart) and s_k
// the free response (s_0 = xi_0, s_{k+1} = alpha s_k - beta d_k):
//   state rows   xi_k = s_k + sum_{j<k} gamma(k,j) c_j                       weight Q_a
//   offset rows  delta_b_i = F0_i + gT_i dT_i + gc_i c_i + gx_i xi_i - du_i   weight Wb_a
// (delta_b from the end-of-step relation linearised at v: F0 = the relation's right-hand side
// at v minus its linear part, gT, gc, gx its derivatives), plus the diagonal input weights.
// The Hessian is 2 sum w rho rho' over these affine rows; CMP coefficients expand to the
// control ZMP (factor 1) and the hip acceleration (factor k_a).
void CondensedQpBuilder::fill(const NmpcFormulation& f, const Eigen::VectorXd& v, DenseQp& qp) {
  const int H = H_;
  const NmpcParameters& p = f.parameters();
  const NmpcWeights& W = p.weights;
  const Vec2 k(p.cmp_per_hip_accel[1], p.cmp_per_hip_accel[0]);  // x: pitch, y: roll
  const Eigen::VectorXd& lb = f.lower();
  const Eigen::VectorXd& ub = f.upper();
  const int hip_of_axis[2] = {kRHipPitch, kRHipRoll};
  qp.H.setZero();
  qp.g.setZero();
  double tt_diag[kMaxHorizon];   // delta_T_i - delta_T_i (both axes)
  double t_lin[kMaxHorizon];     // gradient wrt delta_T_i
  for (int i = 0; i < H; ++i) tt_diag[i] = t_lin[i] = 0.0;
  for (int a = 0; a < 2; ++a) {
    Eigen::MatrixXd& G = gram_[a];
    Eigen::MatrixXd& CU = cross_u_[a];  // CU(j, i): c_j - du_i
    Eigen::MatrixXd& CT = cross_t_[a];  // CT(j, i): c_j - dT_i
    Eigen::VectorXd& lc = lin_c_[a];
    G.setZero();
    CU.setZero();
    CT.setZero();
    lc.setZero();
    const double Q = W.dcm_error[a];
    // free response s_k of the state (no inputs): s_0 = xi_0, s_{k+1} = alpha s_k - beta d_k
    const double beta = f.beta();
    double free[kMaxHorizon + 1];
    free[0] = f.initial_error()[a];
    for (int kk = 0; kk < H; ++kk) free[kk + 1] = alpha_ * free[kk] - beta * f.dynamics_shift(kk)[a];
    // state rows k = 1..H
    for (int kk = 1; kk <= H; ++kk) {
      const double s0 = free[kk];
      for (int i = 0; i < kk; ++i) {
        const double gi = gamma_(kk, i);
        lc[i] += Q * gi * s0;
        for (int j = 0; j <= i; ++j) G(i, j) += Q * gi * gamma_(kk, j);
      }
    }
    // offset rows i = 0..H-1: Wb (delta_b_i - s)^2 with the slack's weight (s = 0); the last stage's
    // row once more with W_cap and s = +-b_cap when the terminal capture condition is active at v
    auto add_offset_row = [&](int i, double Wb, double s) {
      const LinearisedRelation L = f.linearise_relation(v, i, a);
      const double gT = L.gT, gc = L.gc, gx = L.gx;
      // constant part: rhs - gT dT - gc cbar - gx xbar + gx s_i - s (cbar without its known part d_i)
      const double c0 = L.rhs - gT * L.dT_bar - gc * (L.c_bar - L.c_known) - gx * L.xi_bar + gx * free[i] - s;
      // c coefficients of the row
      for (int j = 0; j < H; ++j) row_[j] = 0.0;
      for (int j = 0; j < i; ++j) row_[j] = gx * gamma_(i, j);
      row_[i] = gc;
      for (int j = 0; j <= i; ++j) {
        lc[j] += Wb * row_[j] * c0;
        for (int l = 0; l <= j; ++l) G(j, l) += Wb * row_[j] * row_[l];
        CU(j, i) += -Wb * row_[j];
        CT(j, i) += Wb * row_[j] * gT;
      }
      // du_i and dT_i terms (rotated delta u axes: du_{i,a} = sum_b R(a, b) du'_{i,b})
      const int ou = kReducedStageSize * i;
      if (!f.step_rotated(i)) {
        qp.H(ou + kRStepX + a, ou + kRStepX + a) += 2.0 * Wb;
        qp.H(ou + kRStepX + a, ou + kRTime) += -2.0 * Wb * gT;
        qp.H(ou + kRTime, ou + kRStepX + a) += -2.0 * Wb * gT;
        qp.g[ou + kRStepX + a] += -2.0 * Wb * c0;
      } else {
        for (int b = 0; b < 2; ++b) {
          const double rb = f.step_axis(i, a, b);
          for (int c = 0; c < 2; ++c) qp.H(ou + kRStepX + b, ou + kRStepX + c) += 2.0 * Wb * rb * f.step_axis(i, a, c);
          qp.H(ou + kRStepX + b, ou + kRTime) += -2.0 * Wb * gT * rb;
          qp.H(ou + kRTime, ou + kRStepX + b) += -2.0 * Wb * gT * rb;
          qp.g[ou + kRStepX + b] += -2.0 * Wb * c0 * rb;
        }
      }
      tt_diag[i] += Wb * gT * gT;
      t_lin[i] += Wb * gT * c0;
    };
    for (int i = 0; i < H; ++i)
      if (f.offset_weight(i, a) > 0.0) add_offset_row(i, f.offset_weight(i, a), 0.0);
    for (int i = f.capture_first_stage(); i < H; ++i) {
      double s_cap = 0.0;
      if (f.terminal_target(v, i, a, s_cap)) add_offset_row(i, p.terminal_capture_weight, s_cap);
    }
    // scatter the c blocks into the z Hessian (c_j = pc_j + k hip_j)
    const int pc = kRZmpX + a, hp = hip_of_axis[a];
    const double kc[2] = {1.0, k[a]};
    const int idx[2] = {pc, hp};
    for (int j = 0; j < H; ++j) {
      for (int l = 0; l <= j; ++l) {
        const double gjl = G(j, l);
        for (int p1 = 0; p1 < 2; ++p1)
          for (int p2 = 0; p2 < 2; ++p2) {
            const double val = 2.0 * gjl * kc[p1] * kc[p2];
            const int r1 = kReducedStageSize * j + idx[p1], c1 = kReducedStageSize * l + idx[p2];
            qp.H(r1, c1) += val;
            if (j != l) qp.H(c1, r1) += val;
          }
      }
      for (int p1 = 0; p1 < 2; ++p1) {
        const int r1 = kReducedStageSize * j + idx[p1];
        qp.g[r1] += 2.0 * kc[p1] * lc[j];
        for (int i = 0; i < H; ++i) {
          if (CU(j, i) != 0.0) {
            if (!f.step_rotated(i)) {
              const int c1 = kReducedStageSize * i + kRStepX + a;
              qp.H(r1, c1) += 2.0 * kc[p1] * CU(j, i);
              qp.H(c1, r1) += 2.0 * kc[p1] * CU(j, i);
            } else {
              for (int b = 0; b < 2; ++b) {
                const int c1 = kReducedStageSize * i + kRStepX + b;
                const double val = 2.0 * kc[p1] * CU(j, i) * f.step_axis(i, a, b);
                qp.H(r1, c1) += val;
                qp.H(c1, r1) += val;
              }
            }
          }
          if (CT(j, i) != 0.0) {
            const int c1 = kReducedStageSize * i + kRTime;
            qp.H(r1, c1) += 2.0 * kc[p1] * CT(j, i);
            qp.H(c1, r1) += 2.0 * kc[p1] * CT(j, i);
          }
        }
      }
    }
  }
  for (int i = 0; i < H; ++i) {
    const int ou = kReducedStageSize * i;
    qp.H(ou + kRTime, ou + kRTime) += 2.0 * tt_diag[i];
    qp.g[ou + kRTime] += 2.0 * t_lin[i];
    // diagonal input weights
    const double wz[kReducedStageSize] = {W.zmp_offset.x(), W.zmp_offset.y(), W.step_position.x(), W.step_position.y(),
                                          W.step_time, W.hip[0], W.hip[1]};
    for (int q = 0; q < kReducedStageSize; ++q) {
      qp.H(ou + q, ou + q) += 2.0 * wz[q];
      qp.lb[ou + q] = lb[kStageSize * i + kReducedToFull[q]];
      qp.ub[ou + q] = ub[kStageSize * i + kReducedToFull[q]];
    }
  }
  if (f.lookahead() > 0) fill_lookahead(f, v, qp);
  qp.hessian_changed = true;
}

// The later steps of every stage (docs/formulation.md §10): their diagonal weights and bounds, and per
// stage, axis and planned later step the row w_db (delta_b^j)^2 with delta_b^j the StageRow of
// lookahead_rows(), its xi_i expanded as in the state rows: xi_{i,b} = s_{i,b} + sum_{j<i} gamma(i,j) c_{j,b}.
void CondensedQpBuilder::fill_lookahead(const NmpcFormulation& f, const Eigen::VectorXd& v, DenseQp& qp) {
  const int H = H_, N = f.lookahead();
  const NmpcParameters& p = f.parameters();
  const NmpcWeights& W = p.weights;
  const Vec2 k(p.cmp_per_hip_accel[1], p.cmp_per_hip_accel[0]);  // x: pitch, y: roll
  const int hip_of_axis[2] = {kRHipPitch, kRHipRoll};
  const Eigen::VectorXd& lb = f.lower();
  const Eigen::VectorXd& ub = f.upper();
  // free response per axis (no inputs): s_0 = xi_0, s_{k+1} = alpha s_k - beta d_k
  double free[2][kMaxHorizon + 1];
  for (int a = 0; a < 2; ++a) {
    free[a][0] = f.initial_error()[a];
    for (int kk = 0; kk < H; ++kk) free[a][kk + 1] = alpha_ * free[a][kk] - f.beta() * f.dynamics_shift(kk)[a];
  }
  for (int i = 0; i < H; ++i)
    for (int j = 0; j < N; ++j) {
      const double w[kLookaheadReducedSize] = {W.step_position.x(), W.step_position.y(), W.step_time};
      for (int q = 0; q < kLookaheadReducedSize; ++q) {
        const int z = f.reduced_lookahead_index(i, j, q);
        qp.H(z, z) += 2.0 * w[q];
        qp.lb[z] = lb[f.lookahead_index(i, j, q)];
        qp.ub[z] = ub[f.lookahead_index(i, j, q)];
      }
    }
  StageRow offset, later[kMaxLookaheadSteps];
  for (int i = 0; i < H; ++i)
    for (int a = 0; a < 2; ++a) {
      const int count = f.lookahead_rows(v, i, a, offset, later);
      double s_cap = 0.0;
      const bool capture = f.chain_capture_target(v, i, a, s_cap);
      // the weighted rows w (delta b^j)^2, then the chain end's capture row W_cap (delta b^n - s)^2 when active
      for (int jr = 0; jr < count + (capture ? 1 : 0); ++jr) {
        const int j = jr < count ? jr : count - 1;
        const double W2 = jr < count ? 2.0 * f.later_offset_weight(i, j, a) : 2.0 * p.terminal_capture_weight;
        if (W2 == 0.0) continue;
        const StageRow& r = later[j];
        int m = 0;
        double c0 = jr < count ? r.c0 : r.c0 - s_cap;
        auto add = [&](int z, double val) {
          if (val == 0.0) return;
          if (zrow_[z] == 0.0) nonzero_[m++] = z;
          zrow_[z] += val;
        };
        for (int b = 0; b < 2; ++b) {
          if (r.x[b] == 0.0) continue;
          c0 += r.x[b] * free[b][i];
          for (int l = 0; l < i; ++l) {
            const double gl = r.x[b] * gamma_(i, l);
            add(kReducedStageSize * l + kRZmpX + b, gl);
            add(kReducedStageSize * l + hip_of_axis[b], gl * k[b]);
          }
        }
        for (int q = 0; q < kReducedStageSize; ++q) add(kReducedStageSize * i + q, r.u[static_cast<size_t>(q)]);
        for (int jj = 0; jj < N; ++jj)
          for (int q = 0; q < kLookaheadReducedSize; ++q)
            add(f.reduced_lookahead_index(i, jj, q), r.u[static_cast<size_t>(kReducedStageSize + kLookaheadReducedSize * jj + q)]);
        for (int s1 = 0; s1 < m; ++s1) {
          const int z1 = nonzero_[s1];
          const double w1 = W2 * zrow_[z1];
          qp.g[z1] += w1 * c0;
          for (int s2 = 0; s2 < m; ++s2) qp.H(z1, nonzero_[s2]) += w1 * zrow_[nonzero_[s2]];
        }
        for (int s1 = 0; s1 < m; ++s1) zrow_[nonzero_[s1]] = 0.0;
      }
    }
}

}  // namespace dcmpc
