// NmpcFormulation::fill_stagewise: the condensed sub-QP in stage-wise (optimal-control) form for
// the Riccati backend: x_{i+1} = alpha x_i - beta c_i, stage cost from the state rows, the delta_b
// rows (which couple x_i and u_i) and the input weights.
#include "dcmpc/controllers/nmpc/formulation.hpp"

#include <algorithm>
#include <cmath>
#include <type_traits>

namespace dcmpc {

using namespace nmpc;

namespace {

// The rank-one terms of the row W (delta_b_a - s)^2 of axis A: delta_b_a = e0 + gx x_a + ru . u over
// the N inputs idx (kRTime, p_c, hip and delta u of axis A, then the other axis' delta u in
// rotated axes); Wb2 = 2 W, off = e0 - s. Compile-time indices: straight-line code.
template <int A, int N>
inline void add_relation_row(NmpcStageQp::Stage& st, const double (&ru)[5], double Wb2, double off, double gx) {
  constexpr int idx[5] = {kRTime, A == 0 ? kRZmpX : kRZmpY, A == 0 ? kRHipPitch : kRHipRoll,
                          A == 0 ? kRStepX : kRStepY, A == 0 ? kRStepY : kRStepX};
  for (int b = 0; b < N; ++b) {
    const double wr = Wb2 * ru[b];
    for (int c = 0; c < N; ++c) st.R(idx[b], idx[c]) += wr * ru[c];
    st.r[idx[b]] += wr * off;
    st.S(idx[b], A) += wr * gx;
  }
  st.Q(A, A) += Wb2 * gx * gx;
  st.q[A] += Wb2 * off * gx;
}

}  // namespace

void NmpcFormulation::fill_stagewise(const Eigen::VectorXd& v, NmpcStageQp& qp, StageRelations* lin,
                                     bool constants_current) const {
  const NmpcWeights& W = p_.weights;
  qp.horizon = H_;
  qp.x0 = xi0_;
  for (int i = 0; i < H_; ++i) fill_stagewise_stage(v, i, qp, lin, constants_current);
  if (constants_current) return;
  qp.QN.setZero();
  qp.QN.diagonal() = 2.0 * W.dcm_error;
  qp.qN.setZero();
}

void NmpcFormulation::fill_stagewise_stage(const Eigen::VectorXd& v, int i, NmpcStageQp& qp, StageRelations* lin,
                                           bool constants_current) const {
  const NmpcWeights& W = p_.weights;
  const Vec2 k(p_.cmp_per_hip_accel[1], p_.cmp_per_hip_accel[0]);  // x: pitch, y: roll
  const int hip_of_axis[2] = {kRHipPitch, kRHipRoll};
  const int zmp_of_axis[2] = {kRZmpX, kRZmpY};
  const double wz[kReducedStageSize] = {W.zmp_offset.x(), W.zmp_offset.y(), W.step_position.x(), W.step_position.y(),
                                        W.step_time, W.hip[0], W.hip[1]};
  {
    auto& st = qp.stage[static_cast<size_t>(i)];
    const int o = kStageSize * i;
    if (!constants_current) {  // the iterate-independent data of this call (fill_stagewise)
      st.A = alpha_ * Eigen::Matrix2d::Identity();
      st.B.setZero();
      st.c = -beta_ * dynamics_shift(i);
      for (int a = 0; a < 2; ++a) {
        st.B(a, zmp_of_axis[a]) = -beta_;
        st.B(a, hip_of_axis[a]) = -beta_ * k[a];
      }
      for (int q = 0; q < kReducedStageSize; ++q) {
        st.lb[q] = lb_[o + kReducedToFull[q]];
        st.ub[q] = ub_[o + kReducedToFull[q]];
      }
    }
    // state cost of x_i (i >= 1; x_0 is given), 1/2 x'(2Q)x
    st.Q.setZero();
    if (i > 0) st.Q.diagonal() = 2.0 * W.dcm_error;
    st.S.setZero();
    st.R.setZero();
    st.q.setZero();
    st.r.setZero();
    for (int q = 0; q < kReducedStageSize; ++q) st.R(q, q) = 2.0 * wz[q];
    const double EeT = stage_growth(v, i);  // shared by both axes
    // both axes, each with compile-time indices (std::integral_constant: the axis a), in the order
    // axis 0, then axis 1
    auto axis = [&](auto tag) {
      constexpr int a = decltype(tag)::value;
      // delta_b_{i,a} = e0 + gx x_{i,a} + rho_u . u_i   (the linearised relation); rho_u has four
      // nonzeros (dT, p_c, hip, du of axis a; five in rotated delta u axes): the rank-one terms touch
      // only those entries
      const LinearisedRelation L = linearise_relation(v, i, a, EeT);
      if (lin) (*lin)[static_cast<size_t>(i)][static_cast<size_t>(a)] = L;
      const double gT = L.gT, gc = L.gc, gx = L.gx;
      const double e0 = L.rhs - gT * L.dT_bar - gc * (L.c_bar - L.c_known) - gx * L.xi_bar;
      // (rotated delta u axes: the fifth entry, the other axis' delta u' variable)
      const bool rotated = step_rotated(i);
      const double ru[5] = {gT, gc, gc * k[a], rotated ? -step_axis(i, a, a) : -1.0,
                            rotated ? -step_axis(i, a, 1 - a) : 0.0};
      // the row W (delta_b - s)^2: the slack's weight (s = 0) and, on the last stage, the terminal
      // capture condition's term when it is active at v (s = +-b_cap)
      auto add_row = [&](double Wrow, double s) {
        if (rotated) add_relation_row<a, 5>(st, ru, 2.0 * Wrow, e0 - s, gx);
        else add_relation_row<a, 4>(st, ru, 2.0 * Wrow, e0 - s, gx);
      };
      if (offset_weight(i, a) > 0.0) add_row(offset_weight(i, a), 0.0);
      double s = 0.0;
      if (i >= capture_first_ && terminal_target(v, i, a, s)) add_row(p_.terminal_capture_weight, s);
    };
    axis(std::integral_constant<int, 0>{});
    axis(std::integral_constant<int, 1>{});
  }
}

bool NmpcFormulation::relinearised_optimum_unchanged(const Eigen::VectorXd& v_old, const Eigen::VectorXd& v_new) const {
  // The test covers the current step's delta T and capture rows only; with the lookahead the later
  // steps' delta T and chained relations are linearised too, so there it never claims convergence
  // (the step test alone decides).
  if (N_ > 0) return false;
  const NmpcWeights& W = p_.weights;
  for (int i = 0; i < H_; ++i) {
    const int k = index(i, kTime);
    const double dT = v_new[k];
    if (dT != v_old[k]) return false;  // delta T moved: the relation's linearisation changed
    const bool fixed = lb_[k] == ub_[k], at_lo = dT == lb_[k], at_hi = dT == ub_[k];
    if (!fixed && !at_lo && !at_hi) return false;  // free delta T: its stationarity moves with gT
    // dJ/d dT_i of the relinearised sub-QP at v_new: the delta T weight and the delta_b rows
    // W (delta_b - s)^2 with the new slope gT (delta T enters no dynamics)
    const double EeT = stage_growth(v_new, i);
    double mu = 2.0 * W.step_time * dT, magnitude = std::abs(mu);
    const Vec2 du = step_in_input_axes(i, v_new.segment<2>(index(i, kStepX)));
    for (int a = 0; a < 2; ++a) {
      const LinearisedRelation L = linearise_relation(v_new, i, a, EeT);
      const double db = L.rhs - du[a];  // delta_b(v_new)
      double term = 2.0 * offset_weight(i, a) * db * L.gT;
      if (i >= capture_first_) {
        double s_old = 0.0, s_new = 0.0;
        const bool was = terminal_target(v_old, i, a, s_old), is = terminal_target(v_new, i, a, s_new);
        if (was != is || s_old != s_new) return false;  // the capture row changed
        if (is) term += 2.0 * p_.terminal_capture_weight * (db - s_new) * L.gT;
      }
      mu += term;
      magnitude += std::abs(term);
    }
    if (fixed) continue;
    // at the upper bound dJ/d dT <= 0, at the lower bound >= 0 (as the QP's release test)
    const double wrong = at_hi ? mu : -mu;
    if (wrong > 1e-12 * (1.0 + magnitude)) return false;
  }
  return true;
}

}  // namespace dcmpc

namespace dcmpc {

using namespace nmpc;

// Stage i with the multi-step lookahead: the 7-input stage of fill_stagewise in the first block, the
// later steps' inputs after it (weights w_du, w_dT; unused ones fixed at 0), and per axis and planned
// later step the row w_db (delta_b^j)^2, delta_b^j an affine function of (xi_i, u_i) (lookahead_rows).
void NmpcFormulation::fill_stagewise_lookahead(const Eigen::VectorXd& v, int i, const NmpcStageQp& base,
                                               NmpcLookaheadStageQp& qp) const {
  constexpr int n7 = kReducedStageSize, n = kLookaheadStageSize;
  const NmpcWeights& W = p_.weights;
  const auto& b = base.stage[static_cast<size_t>(i)];
  auto& st = qp.stage[static_cast<size_t>(i)];
  st.A = b.A;
  st.c = b.c;
  st.Q = b.Q;
  st.q = b.q;
  st.B.setZero();
  st.B.leftCols<n7>() = b.B;
  st.S.setZero();
  st.S.topRows<n7>() = b.S;
  st.R.setZero();
  st.R.topLeftCorner<n7, n7>() = b.R;
  st.r.setZero();
  st.r.head<n7>() = b.r;
  st.lb.head<n7>() = b.lb;
  st.ub.head<n7>() = b.ub;
  for (int j = 0; j < kMaxLookaheadSteps; ++j) {
    const int o = n7 + kLookaheadReducedSize * j;
    const double w[kLookaheadReducedSize] = {W.step_position.x(), W.step_position.y(), W.step_time};
    for (int q = 0; q < kLookaheadReducedSize; ++q) {
      st.R(o + q, o + q) = 2.0 * (j < N_ ? w[q] : 1.0);
      const bool used = j < N_;
      st.lb[o + q] = used ? lb_[lookahead_index(i, j, q)] : 0.0;
      st.ub[o + q] = used ? ub_[lookahead_index(i, j, q)] : 0.0;
    }
  }
  StageRow offset, later[kMaxLookaheadSteps];
  for (int a = 0; a < 2; ++a) {
    const int count = lookahead_rows(v, i, a, offset, later);
    double s_cap = 0.0;
    const bool capture = chain_capture_target(v, i, a, s_cap);
    // the weighted rows w (delta b^j)^2, then the chain end's capture row W_cap (delta b^n - s)^2 when active
    for (int jr = 0; jr < count + (capture ? 1 : 0); ++jr) {
      const int j = jr < count ? jr : count - 1;
      const double W2 = jr < count ? 2.0 * later_offset_weight(i, j, a) : 2.0 * p_.terminal_capture_weight;
      if (W2 == 0.0) continue;
      const StageRow& r = later[j];
      const double c0 = jr < count ? r.c0 : r.c0 - s_cap;
      for (int p = 0; p < n; ++p) {
        const double wp = W2 * r.u[static_cast<size_t>(p)];
        if (wp == 0.0) continue;
        for (int q = 0; q < n; ++q) st.R(p, q) += wp * r.u[static_cast<size_t>(q)];
        st.r[p] += wp * c0;
        st.S(p, 0) += wp * r.x[0];
        st.S(p, 1) += wp * r.x[1];
      }
      st.Q += W2 * r.x * r.x.transpose();
      st.q += W2 * c0 * r.x;
    }
  }
}

}  // namespace dcmpc
