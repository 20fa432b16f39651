#pragma once
// Stage-wise QP solver for box-constrained linear-quadratic optimal-control problems
//
//   min  sum_{i<H} ( 1/2 x_i'Q_i x_i + u_i'S_i x_i + 1/2 u_i'R_i u_i + q_i'x_i + r_i'u_i )
//        + 1/2 x_H'Q_H x_H + q_H'x_H
//   s.t. x_{i+1} = A_i x_i + B_i u_i + c_i,   x_0 given,   lb_i <= u_i <= ub_i
//
// (the NMPC's sub-QP: state = the 2-D DCM error, input = (p_c, du, dT, hip) per stage, with
// delta_b eliminated as in the condensed form; docs/solver.md).
//
// Method: primal active set over the input bounds, as BoxQpSolver, but every subproblem (free
// inputs optimal, fixed inputs at their bounds) is solved by one backward Riccati recursion and
// one forward pass: O(H (NU^3 + NU^2 NX)) per iteration instead of O((NU H)^3). After a
// working-set change at stage k only stages k..0 are recomputed (the later stages' factors are
// still valid). Adding bounds: the first blocking bound of the ratio test, or, when several free
// inputs violate their bounds, all those clamped by a projection P(u + s d) onto the box whose
// cost is below the ratio-test step's (the projected step; cost never increases, every iterate
// feasible, so an iteration cap returns the best point found); at a subproblem optimum every bound
// whose multiplier has the wrong sign is released at once. Multipliers of the fixed inputs come
// from the costate lambda_{i+1} = P_{i+1} x_{i+1} + p_{i+1}:
//   dJ/du_i = R_i u_i + S_i x_i + r_i + B_i' lambda_{i+1}.
// The working set is warm-started from the previous solve; with set_primal_dual_iterations(k) a
// primal-dual active-set phase (at most k iterations, every violated bound added and every
// wrong-sign bound released at once) runs first from that working set and, when it reaches the KKT
// point, answers; otherwise the primal active set above runs from the untouched warm start.
// Fixed-size storage, no allocation.
// docs/solver.md has the details and the cost.
#include "dcmpc/solvers/qp.hpp"
#include "dcmpc/solvers/stagewise_qp.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace dcmpc {


// BCols: bit j set when column j of the stages' B may be nonzero (default: all). A compile-time
// fact of a formulation (the NMPC: only the CMP offset and the hip inputs enter the dynamics):
// the stage kernel skips the products with the other columns, which are exact zeros, so the
// results do not change; prepare() returns kFailed when a stage's B has a nonzero entry in a
// column outside BCols.
template <int NX, int NU, int MaxStages = 64, unsigned BCols = ~0u>
class RiccatiBoxQpSolver {
 public:
  using Problem = StagewiseQp<NX, NU, MaxStages>;
  using VecX = Eigen::Matrix<double, NX, 1>;
  using VecU = Eigen::Matrix<double, NU, 1>;

  /// Solves `qp`; u/x hold the solution afterwards. warm_start reuses the previous working set.
  /// With a deadline (qp.hpp), its clock is read once per active-set iteration after the first;
  /// once it has passed the solve stops with kTimeLimit and u/x hold the last iterate, which
  /// is feasible (every iterate of the primal active set keeps the bounds).
  StagewiseStatus solve(const Problem& qp, int max_iterations, bool warm_start,
                        const Deadline* deadline = nullptr) noexcept;
  /// The two halves of solve() (real-time iteration split; solve() = prepare + solve_prepared,
  /// the same operations in the same order): prepare() starts the working set and runs the first
  /// iteration's backward Riccati recursion over stages H-1 .. 1, which depend neither on qp.x0
  /// nor on stage 0's data; solve_prepared() then runs stage 0's recursion, the forward pass and
  /// the rest of the active-set iterations. Between the two only qp.x0 and qp.stage[0]'s costs
  /// (Q, S, R, q, r; not its bounds or dynamics) may change. Never allocate.
  StagewiseStatus prepare(const Problem& qp, bool warm_start) noexcept;
  StagewiseStatus solve_prepared(const Problem& qp, int max_iterations, const Deadline* deadline = nullptr) noexcept;
  void reset() noexcept { have_state_ = false; }
  /// Warm start of one stage's working set from another stage's (e.g. when stage `to` has just
  /// moved into the phase that stage `from` already belonged to).
  void copy_stage_working_set(int to, int from) noexcept {
    if (to >= 0 && to < MaxStages && from >= 0 && from < MaxStages) state_[static_cast<size_t>(to)] = state_[static_cast<size_t>(from)];
  }

  int iterations() const { return iterations_; }
  /// The fallback with an a-priori iteration count (docs/solver.md, "The fallback"): when the
  /// active set reaches max_iterations, `k` primal-dual interior-point iterations (Mehrotra
  /// predictor-corrector on the same Riccati structure: each one factorisation sweep with the
  /// barrier's diagonal added to R, one right-hand-side sweep and two forward passes), then one
  /// crossover sweep on the working set read off the interior-point result, verified like the
  /// active set's own stop (feasible, every multiplier's sign right). k in [0, 100] (clamped),
  /// 0 = off (the default here; the NMPC sets NmpcParameters::qp_fallback_iterations).
  void set_fallback_iterations(int k) noexcept { fallback_iterations_ = std::min(std::max(k, 0), 100); }
  int fallback_iterations() const noexcept { return fallback_iterations_; }
  /// Which path answered the last solve (stagewise_qp.hpp).
  StagewisePath path() const noexcept { return path_; }
  /// The KKT residual of the returned inputs when the fallback answered: the natural residual
  /// max_ij |u_ij - clamp(u_ij - dJ/du_ij, lb_ij, ub_ij)| (0 at the optimum; in the units of u);
  /// -1 when the active set answered (kkt_residual() computes it on request).
  double fallback_residual() const noexcept { return fallback_residual_; }
  /// The natural residual above of the current inputs u(i) for `qp` (O(H NU NX), no allocation).
  double kkt_residual(const Problem& qp) noexcept {
    gradient(qp, u_);
    return natural_residual(qp, u_);
  }
  /// Interior-point iterations run by the last solve's fallback (0: it did not run).
  int fallback_iterations_run() const noexcept { return ip_iterations_; }
  /// Iterations of the last solve that added several bounds by the projected step (docs/solver.md).
  int projected_steps() const { return projected_steps_; }
  /// Iterations of the last solve whose projected-step candidates were all rejected (the
  /// ratio-test step followed), and the cost evaluations the projected step made (diagnostics).
  int projected_rejected() const { return projected_rejected_; }
  int cost_evaluations() const { return cost_evaluations_; }
  /// The primal-dual warm-start phase (docs/solver.md): before the primal active set, at most `k`
  /// primal-dual active-set iterations from the warm working set (each one subproblem; every
  /// violated bound added and every wrong-sign bound released at once). If they reach the KKT
  /// point, that is the unique optimum (the active set's own stop test); otherwise the active set
  /// runs from the warm start as without the phase (so at most k more subproblems). The
  /// iterations count in iterations() and in max_iterations. k in [0, 100] (clamped); 0 = off
  /// (the default here; RiccatiSubQp sets kPrimalDualIterations).
  void set_primal_dual_iterations(int k) noexcept { primal_dual_max_ = std::min(std::max(k, 0), 100); }
  int primal_dual_iterations() const noexcept { return primal_dual_max_; }
  /// Primal-dual iterations the last solve ran, and whether they reached the optimum.
  int primal_dual_iterations_run() const noexcept { return primal_dual_iterations_; }
  bool primal_dual_converged() const noexcept { return primal_dual_converged_; }
  /// The projected step (default on); off: one blocking bound per iteration, as before.
  void set_projected_add(bool on) noexcept { projected_add_ = on; }
  /// The projected step's smallest candidate s (candidates s = 1, 1/2, ... down to it; default
  /// 1/64; clamped to [1/1024, 1]).
  void set_projected_min_step(double s) noexcept { projected_min_s_ = std::min(std::max(s, 1.0 / 1024), 1.0); }
  const VecU& u(int i) const { return u_[static_cast<size_t>(i)]; }
  const VecX& x(int i) const { return x_[static_cast<size_t>(i)]; }
  /// Working set of input j of stage i: 0 free, -1 lower, +1 upper.
  signed char state(int i, int j) const { return state_[static_cast<size_t>(i)][static_cast<size_t>(j)]; }

 private:
  // Fills us_/xs_ (subproblem optimum), P_, p_, factor_. The backward recursion runs over stages
  // `from`..0 only: stages after `from` kept their working set since the last call within this
  // solve (same problem data), so their P_, p_, factor_ are still valid.
  bool subproblem(const Problem& qp, int from) noexcept { return backward(qp, from, 0) && (forward(qp), true); }
  // The backward recursion over stages from .. to (descending); false when a factor fails.
  bool backward(const Problem& qp, int from, int to) noexcept;
  void forward(const Problem& qp) noexcept;
  // The cost of the inputs u (states from the dynamics; constant terms left out).
  double cost(const Problem& qp, const std::array<VecU, MaxStages>& u) const noexcept;
  // Several bounds in one iteration (docs/solver.md): the projection of the subproblem optimum
  // us_ onto the box, taken when its cost is below that of the ratio-test step u_ + t (us_ - u_);
  // every clamped input joins the working set. Returns false (nothing changed) otherwise.
  bool projected_step(const Problem& qp, double t, int& dirty) noexcept;
  // The right-hand side of the last backward recursion over all stages again (the y_u column of
  // Y and p), for new linear terms r with the same R, working set and factors.
  void backward_rhs(const Problem& qp) noexcept;
  // dJ/du at the inputs u (states from the dynamics, costates backwards) into gu_.
  void gradient(const Problem& qp, const std::array<VecU, MaxStages>& u) noexcept;
  double natural_residual(const Problem& qp, const std::array<VecU, MaxStages>& u) const noexcept;
  // At the subproblem optimum (us_, xs_, costate P x + p): dJ/du_j of every fixed input into g_ (the
  // multipliers of the working set); returns the largest |dJ/du_j| (the scale of the release tolerance).
  double fixed_input_gradients(const Problem& qp) noexcept;
  // The fallback: interior-point pass and crossover (set_fallback_iterations); u_ holds the active
  // set's last (feasible) iterate on entry.
  StagewiseStatus fallback(const Problem& qp) noexcept;
  // The primal-dual warm-start phase (set_primal_dual_iterations): at most that many iterations
  // from the prepared first subproblem; kNotConverged restores the warm working set (u_ untouched).
  enum class PrimalDual { kOptimal, kNotConverged, kTimeLimit, kFailed };
  PrimalDual primal_dual_phase(const Problem& qp, int max_iterations, const Deadline* deadline) noexcept;
  int primal_dual_max_ = 0;
  int primal_dual_iterations_ = 0;
  bool primal_dual_converged_ = false;
  std::array<std::array<signed char, NU>, MaxStages> start_state_{};
  int fallback_iterations_ = 0;
  int ip_iterations_ = 0;
  StagewisePath path_ = StagewisePath::kActiveSet;
  double fallback_residual_ = -1.0;
  Problem ip_{};  // the barrier-modified copy of the problem (R + Sigma, r)
  std::array<VecU, MaxStages> ui_{}, zl_{}, zu_{}, du_{}, gu_{};
  std::array<VecX, MaxStages + 1> xg_{};
  bool projected_add_ = true;
  double projected_min_s_ = 1.0 / 1024;
  bool cost_valid_ = false;  // J_ holds the cost of u_ (within this solve)
  double J_ = 0.0;
  int projected_steps_ = 0;
  mutable int projected_rejected_ = 0, cost_evaluations_ = 0;
  StagewiseStatus prepared_ = StagewiseStatus::kFailed;  // prepare()'s outcome (kSolved: ready)
  std::array<std::array<signed char, NU>, MaxStages> state_{};
  bool have_state_ = false;
  int iterations_ = 0;
  std::array<VecU, MaxStages> u_{}, us_{}, up_{};
  std::array<VecX, MaxStages + 1> x_{}, xs_{};
  std::array<Eigen::Matrix<double, NX, NX>, MaxStages + 1> P_{};
  std::array<VecX, MaxStages + 1> p_{};
  // Per stage of the last backward recursion: the fixed inputs' values, the free indices, the
  // Cholesky factor of the free block of Quu and Y = L^{-1} [Qux_F  qu_F].
  //
  // NU <= kMaskedMaxNU (the NMPC's NU = 7) and at least kMaskedMinFree free inputs: the masked layout. Row/column a of L and row a of Y
  // belong to input a; a fixed input's row and column of Quu are those of the identity and its
  // row of Y is zero (mask[a] = 0), so every loop has a compile-time trip count and is unrolled
  // (masked pivots); L is stored by columns there (L[b][a] = entry (a, b)). Each free entry gets exactly the operations of the compact factorisation, in
  // the same order: the extra terms are products with exact zeros, which leave a sum unchanged
  // (results bit-identical to the compact layout). Larger NU (the lookahead's 13 inputs, most of
  // them fixed when few later steps are planned): the compact layout, free_idx[a] = the a-th free
  // input.
  static constexpr int kMaskedMaxNU = 8;
  static constexpr bool bcol(int j) noexcept { return ((BCols >> j) & 1u) != 0u; }
  static constexpr bool kMasked = NU <= kMaskedMaxNU;
  // The masked layout costs the same for every working set, the compact one shrinks with the free
  // inputs: a stage with fewer free inputs than this is factorised in the compact layout.
  static constexpr int kMaskedMinFree = 5;
  struct StageFactor {
    VecU ufix = VecU::Zero();
    int free_idx[NU] = {};
    int m = 0;
    bool masked = false;   // this stage's factor is in the masked layout
    double mask[NU] = {};  // masked layout: 1 free, 0 fixed
    double L[NU][NU] = {};
    double inv_diag[NU] = {};
    double Y[NU][NX + 1] = {};
  };
  // One stage of the backward recursion in the masked layout (kMasked): f from the working set s,
  // P_i, p_i from P_{i+1}, p_{i+1}; false when a pivot is not positive.
  static bool backward_stage_masked(const typename Problem::Stage& st, const std::array<signed char, NU>& s,
                                    const Eigen::Matrix<double, NX, NX>& P, const VecX& p, StageFactor& f,
                                    Eigen::Matrix<double, NX, NX>& P_out, VecX& p_out) noexcept;
  std::array<StageFactor, MaxStages> factor_{};
  std::array<VecU, MaxStages> g_{};  // gradient of the cost w.r.t. u_i at the subproblem optimum
};

// ------------------------------------------------------------------------------------------------

template <int NX, int NU, int MaxStages, unsigned BCols>
bool RiccatiBoxQpSolver<NX, NU, MaxStages, BCols>::backward(const Problem& qp, int from, int to) noexcept {
  const int H = qp.horizon;
  if (from >= H - 1) {
    from = H - 1;
    P_[static_cast<size_t>(H)] = qp.QN;
    p_[static_cast<size_t>(H)] = qp.qN;
  }
  for (int i = from; i >= to; --i) {
    const auto& st = qp.stage[static_cast<size_t>(i)];
    const auto& s = state_[static_cast<size_t>(i)];
    const auto& P = P_[static_cast<size_t>(i + 1)];
    const auto& p = p_[static_cast<size_t>(i + 1)];
    StageFactor& f = factor_[static_cast<size_t>(i)];
    if constexpr (kMasked) {
      int free = 0;
#pragma GCC unroll 8
      for (int j = 0; j < NU; ++j) free += s[static_cast<size_t>(j)] == 0 ? 1 : 0;
      f.masked = free >= kMaskedMinFree;
      if (f.masked) {
        if (!backward_stage_masked(st, s, P, p, f, P_[static_cast<size_t>(i)], p_[static_cast<size_t>(i)])) return false;
        continue;
      }
    }
    VecU& ufix = f.ufix;
    int m = 0;
    for (int j = 0; j < NU; ++j) {
      ufix[j] = s[static_cast<size_t>(j)] < 0 ? st.lb[j] : (s[static_cast<size_t>(j)] > 0 ? st.ub[j] : 0.0);
      if (s[static_cast<size_t>(j)] == 0) f.free_idx[m++] = j;
    }
    f.m = m;
    const VecX cw = st.c + st.B * ufix;  // affine part of the dynamics with the fixed inputs
    const VecX lam = P * cw + p;         // costate contribution of the affine part
    const Eigen::Matrix<double, NX, NU> PB = P * st.B;
    const Eigen::Matrix<double, NX, NX> PA = P * st.A;
    Eigen::Matrix<double, NX, NX> Pi = st.Q + st.A.transpose() * PA;  // Qxx
    VecX pi = st.q + st.S.transpose() * ufix + st.A.transpose() * lam;  // qx
    if (m > 0) {
      // Free block only: Quu_FF (lower triangle) = R_FF + B_F' P B_F, Qux_F = S_F + B_F' P A,
      // qu_F = r_F + R_F. ufix + B_F' lam. Cholesky Quu_FF = L L' in place, then
      // Y = L^{-1} [Qux_F  qu_F] by forward substitution: P = Qxx - Y_x' Y_x, p = qx - Y_x' y_u;
      // the forward pass gets u_F = -L^{-T} (Y_x x + y_u) (plain loops: faster than Eigen's
      // general solvers at m <= NU).
      auto& L = f.L;
      auto& Y = f.Y;
      for (int a = 0; a < m; ++a) {
        const int ja = f.free_idx[a];
        for (int b = 0; b <= a; ++b) {
          const int jb = f.free_idx[b];
          double v = st.R(ja, jb);
          for (int r = 0; r < NX; ++r) v += st.B(r, ja) * PB(r, jb);
          L[a][b] = v;
        }
        for (int c = 0; c < NX; ++c) {
          double v = st.S(ja, c);
          for (int r = 0; r < NX; ++r) v += PB(r, ja) * st.A(r, c);
          Y[a][c] = v;
        }
        double v = st.r[ja] + st.R.row(ja).dot(ufix);
        for (int r = 0; r < NX; ++r) v += st.B(r, ja) * lam[r];
        Y[a][NX] = v;
      }
      for (int a = 0; a < m; ++a) {
        for (int b = 0; b < a; ++b) {
          double v = L[a][b];
          for (int c = 0; c < b; ++c) v -= L[a][c] * L[b][c];
          L[a][b] = v * f.inv_diag[b];
        }
        double d = L[a][a];
        for (int c = 0; c < a; ++c) d -= L[a][c] * L[a][c];
        if (!(d > 1e-300)) return false;
        L[a][a] = std::sqrt(d);
        f.inv_diag[a] = 1.0 / L[a][a];
        // row a of Y: the NX + 1 columns side by side (a fixed-size inner loop; per column the
        // same subtractions in the same order as one column at a time)
        double y[NX + 1];
        for (int col = 0; col <= NX; ++col) y[col] = Y[a][col];
        for (int c = 0; c < a; ++c) {
          const double l = L[a][c];
          for (int col = 0; col <= NX; ++col) y[col] -= l * Y[c][col];
        }
        for (int col = 0; col <= NX; ++col) Y[a][col] = y[col] * f.inv_diag[a];
      }
      // P -= Y_x' Y_x (lower triangle), p -= Y_x' y_u: every sum over the free inputs in one pass
      // (each sum in the same order as on its own)
      double acc[NX][NX + 1] = {};
      for (int a = 0; a < m; ++a)
        for (int r = 0; r < NX; ++r) {
          for (int c = 0; c <= r; ++c) acc[r][c] += Y[a][r] * Y[a][c];
          acc[r][NX] += Y[a][r] * Y[a][NX];
        }
      for (int r = 0; r < NX; ++r) {
        for (int c = 0; c <= r; ++c) Pi(r, c) -= acc[r][c];
        pi[r] -= acc[r][NX];
      }
    }
    // symmetric: the lower triangle is the result, mirror it
    for (int r = 0; r < NX; ++r)
      for (int c = r + 1; c < NX; ++c) Pi(r, c) = Pi(c, r);
    P_[static_cast<size_t>(i)] = Pi;
    p_[static_cast<size_t>(i)] = pi;
  }
  return true;
}

template <int NX, int NU, int MaxStages, unsigned BCols>
bool RiccatiBoxQpSolver<NX, NU, MaxStages, BCols>::backward_stage_masked(const typename Problem::Stage& st,
                                                                   const std::array<signed char, NU>& s,
                                                                   const Eigen::Matrix<double, NX, NX>& P,
                                                                   const VecX& p, StageFactor& f,
                                                                   Eigen::Matrix<double, NX, NX>& P_out,
                                                                   VecX& p_out) noexcept {
  // The operations of the compact branch of backward(), in its order, over all NU rows with the
  // fixed rows masked (StageFactor): see there for the formulas.
  VecU& ufix = f.ufix;
  int m = 0;
#pragma GCC unroll 8
  for (int j = 0; j < NU; ++j) {
    const signed char sj = s[static_cast<size_t>(j)];
    ufix[j] = sj < 0 ? st.lb[j] : (sj > 0 ? st.ub[j] : 0.0);
    f.mask[j] = sj == 0 ? 1.0 : 0.0;
    m += sj == 0 ? 1 : 0;
  }
  f.m = m;
  const VecX cw = st.c + st.B * ufix;
  const VecX lam = P * cw + p;
  const Eigen::Matrix<double, NX, NX> PA = P * st.A;
  Eigen::Matrix<double, NX, NX> Pi = st.Q + st.A.transpose() * PA;
  VecX pi = st.q + st.S.transpose() * ufix + st.A.transpose() * lam;
  if (m > 0) {
    auto& L = f.L;
    auto& Y = f.Y;
    const double* mask = f.mask;
    // P B, the columns in BCols only (the others are zero); the sums of Eigen's P * B, in its order
    double PB[NX][NU];
#pragma GCC unroll 8
    for (int j = 0; j < NU; ++j) {
      if (!bcol(j)) continue;
      for (int r = 0; r < NX; ++r) {
        double v = P(r, 0) * st.B(0, j);
        for (int k = 1; k < NX; ++k) v += P(r, k) * st.B(k, j);
        PB[r][j] = v;
      }
    }
    // R ufix from the nonzero fixed values only (the free inputs' ufix are 0), summed in column
    // order; the compact branch's R.row(a).dot(ufix) sums the same terms in Eigen's order, which
    // can differ by round-off when three or more fixed values are nonzero
    double Ru[NU] = {};
#pragma GCC unroll 8
    for (int j = 0; j < NU; ++j) {
      const double uj = ufix[j];
      if (uj == 0.0) continue;
#pragma GCC unroll 8
      for (int a = 0; a < NU; ++a) Ru[a] += st.R(a, j) * uj;
    }
    // (masked layout: L is stored by columns, L[b][a] = the factor's entry (a, b), a >= b)
#pragma GCC unroll 8
    for (int a = 0; a < NU; ++a) {
#pragma GCC unroll 8
      for (int b = 0; b < a; ++b) {
        double v = st.R(a, b);
        if (bcol(a) && bcol(b))
          for (int r = 0; r < NX; ++r) v += st.B(r, a) * PB[r][b];
        L[b][a] = v * (mask[a] * mask[b]);
      }
      double d = st.R(a, a);
      if (bcol(a))
        for (int r = 0; r < NX; ++r) d += st.B(r, a) * PB[r][a];
      L[a][a] = mask[a] != 0.0 ? d : 1.0;
      for (int c = 0; c < NX; ++c) {
        double v = st.S(a, c);
        if (bcol(a))
          for (int r = 0; r < NX; ++r) v += PB[r][a] * st.A(r, c);
        Y[a][c] = v * mask[a];
      }
      double v = st.r[a] + Ru[a];
      if (bcol(a))
        for (int r = 0; r < NX; ++r) v += st.B(r, a) * lam[r];
      Y[a][NX] = v * mask[a];
    }
    // Column by column (left-looking): column b's pivot from row b's entries left of it, then Y's
    // row b, then the entries below the pivot; per entry the subtractions of the row-by-row
    // factorisation, in the same order (c = 0, 1, ...), so the same values; the entries below a
    // pivot are contiguous (vectorisable across rows).
#pragma GCC unroll 8
    for (int b = 0; b < NU; ++b) {
      double d = L[b][b];
#pragma GCC unroll 8
      for (int c = 0; c < b; ++c) d -= L[c][b] * L[c][b];
      if (!(d > 1e-300)) return false;
      L[b][b] = std::sqrt(d);
      const double inv = 1.0 / L[b][b];
      f.inv_diag[b] = inv;
      // Y's row b: its NX state columns as one fixed-size vector (SIMD packets; per element the
      // same operations), the y_u column as a scalar
      using RowX = Eigen::Map<VecX, Eigen::Unaligned>;
      VecX yx = RowX(Y[b]);
      double yu = Y[b][NX];
#pragma GCC unroll 8
      for (int c = 0; c < b; ++c) {
        const double l = L[c][b];
        yx -= l * RowX(Y[c]);
        yu -= l * Y[c][NX];
      }
      RowX yb(Y[b]);
      yb = yx * inv;
      Y[b][NX] = yu * inv;
#pragma GCC unroll 8
      for (int a = b + 1; a < NU; ++a) {
        double v = L[b][a];
#pragma GCC unroll 8
        for (int c = 0; c < b; ++c) v -= L[c][a] * L[c][b];
        L[b][a] = v * inv;
      }
    }
    // P -= Y_x' Y_x, p -= Y_x' y_u, the sums over the inputs in order, a column of Y_x' Y_x at a
    // time (SIMD packets; the entries above the diagonal are overwritten by the mirror below)
    Eigen::Matrix<double, NX, NX> acc = Eigen::Matrix<double, NX, NX>::Zero();
    VecX accp = VecX::Zero();
#pragma GCC unroll 8
    for (int a = 0; a < NU; ++a) {
      const Eigen::Map<const VecX, Eigen::Unaligned> yx(Y[a]);
      for (int c = 0; c < NX; ++c) acc.col(c) += yx * Y[a][c];
      accp += yx * Y[a][NX];
    }
    Pi -= acc;
    pi -= accp;
  }
  for (int r = 0; r < NX; ++r)
    for (int c = r + 1; c < NX; ++c) Pi(r, c) = Pi(c, r);
  P_out = Pi;
  p_out = pi;
  return true;
}

template <int NX, int NU, int MaxStages, unsigned BCols>
void RiccatiBoxQpSolver<NX, NU, MaxStages, BCols>::forward(const Problem& qp) noexcept {
  const int H = qp.horizon;
  xs_[0] = qp.x0;
  for (int i = 0; i < H; ++i) {
    const auto& st = qp.stage[static_cast<size_t>(i)];
    const StageFactor& f = factor_[static_cast<size_t>(i)];
    VecU& u = us_[static_cast<size_t>(i)];
    const VecX& x = xs_[static_cast<size_t>(i)];
    u = f.ufix;
    if (kMasked && f.masked) {
      if (f.m > 0) {  // the compact branch's operations over all rows (fixed rows: w = 0)
        double w[NU];
#pragma GCC unroll 8
        for (int a = 0; a < NU; ++a) {
          double v = f.Y[a][NX];
          for (int c = 0; c < NX; ++c) v += f.Y[a][c] * x[c];
          w[a] = v;
        }
#pragma GCC unroll 8
        for (int a = NU - 1; a >= 0; --a) {
          double v = w[a];
#pragma GCC unroll 8
          for (int c = a + 1; c < NU; ++c) v -= f.L[a][c] * w[c];  // (by columns: entry (c, a))
          w[a] = v * f.inv_diag[a];
          u[a] = f.mask[a] != 0.0 ? -w[a] : u[a];
        }
      }
    } else if (f.m > 0) {
      double w[NU];
      for (int a = 0; a < f.m; ++a) {
        double v = f.Y[a][NX];
        for (int c = 0; c < NX; ++c) v += f.Y[a][c] * x[c];
        w[a] = v;
      }
      for (int a = f.m - 1; a >= 0; --a) {
        double v = w[a];
        for (int c = a + 1; c < f.m; ++c) v -= f.L[c][a] * w[c];
        w[a] = v * f.inv_diag[a];
        u[f.free_idx[a]] = -w[a];
      }
    }
    xs_[static_cast<size_t>(i + 1)] = st.A * x + st.B * u + st.c;
  }
}

template <int NX, int NU, int MaxStages, unsigned BCols>
double RiccatiBoxQpSolver<NX, NU, MaxStages, BCols>::cost(const Problem& qp, const std::array<VecU, MaxStages>& u) const noexcept {
  const int H = qp.horizon;
  ++cost_evaluations_;
  VecX x = qp.x0;
  double J = 0.0;
  for (int i = 0; i < H; ++i) {
    const auto& st = qp.stage[static_cast<size_t>(i)];
    const VecU& ui = u[static_cast<size_t>(i)];
    J += 0.5 * x.dot(st.Q * x) + ui.dot(st.S * x) + 0.5 * ui.dot(st.R * ui) + st.q.dot(x) + st.r.dot(ui);
    x = st.A * x + st.B * ui + st.c;
  }
  return J + 0.5 * x.dot(qp.QN * x) + qp.qN.dot(x);
}

template <int NX, int NU, int MaxStages, unsigned BCols>
bool RiccatiBoxQpSolver<NX, NU, MaxStages, BCols>::projected_step(const Problem& qp, double t, int& dirty) noexcept {
  // u_ and us_ lie on the same face (the fixed inputs at the same bounds) and us_ minimises the
  // cost there, so along the segment J(u + s d) = J(u) - (2 s - s^2) (J(u) - J(us)), d = us - u.
  // Candidates: the projections P(u + s d) for s = 1, 1/2, 1/4 (while s > t), the first whose
  // cost is below the ratio-test step's is taken.
  const int H = qp.horizon;
  const double tol = 1e-12;
  if (!cost_valid_) J_ = cost(qp, u_);  // the cost of the current iterate u_, kept across iterations
  const double Ju = J_, Js = cost(qp, us_);
  const double J_ratio = Ju - (2.0 * t - t * t) * (Ju - Js);
  cost_valid_ = true;
  for (double sv = 1.0; sv > t && sv >= projected_min_s_; sv *= 0.5) {
    int last = -1;
    for (int i = 0; i < H; ++i) {
      const auto& st = qp.stage[static_cast<size_t>(i)];
      for (int j = 0; j < NU; ++j) {
        double v = u_[static_cast<size_t>(i)][j];
        if (state_[static_cast<size_t>(i)][static_cast<size_t>(j)] == 0) {
          v += sv * (us_[static_cast<size_t>(i)][j] - v);
          if (v < st.lb[j] - tol || v > st.ub[j] + tol) last = i;
          v = std::min(std::max(v, st.lb[j]), st.ub[j]);
        }
        up_[static_cast<size_t>(i)][j] = v;
      }
    }
    const double Jp = last < 0 ? J_ratio : cost(qp, up_);
    if (!(Jp < J_ratio)) continue;
    for (int i = 0; i <= last; ++i) {
      const auto& st = qp.stage[static_cast<size_t>(i)];
      for (int j = 0; j < NU; ++j) {
        signed char& s = state_[static_cast<size_t>(i)][static_cast<size_t>(j)];
        if (s != 0) continue;
        const double u0 = u_[static_cast<size_t>(i)][j], v = u0 + sv * (us_[static_cast<size_t>(i)][j] - u0);
        if (v < st.lb[j] - tol) s = -1;
        else if (v > st.ub[j] + tol) s = 1;
      }
    }
    for (int i = 0; i < H; ++i) u_[static_cast<size_t>(i)] = up_[static_cast<size_t>(i)];
    dirty = last;
    ++projected_steps_;
    J_ = Jp;
    return true;
  }
  J_ = J_ratio;  // the ratio-test step follows
  ++projected_rejected_;
  return false;
}

template <int NX, int NU, int MaxStages, unsigned BCols>
void RiccatiBoxQpSolver<NX, NU, MaxStages, BCols>::backward_rhs(const Problem& qp) noexcept {
  const int H = qp.horizon;
  p_[static_cast<size_t>(H)] = qp.qN;
  for (int i = H - 1; i >= 0; --i) {
    const auto& st = qp.stage[static_cast<size_t>(i)];
    StageFactor& f = factor_[static_cast<size_t>(i)];
    const VecX cw = st.c + st.B * f.ufix;
    const VecX lam = P_[static_cast<size_t>(i + 1)] * cw + p_[static_cast<size_t>(i + 1)];
    VecX pi = st.q + st.S.transpose() * f.ufix + st.A.transpose() * lam;
    if (kMasked && f.masked) {  // all rows, the fixed ones masked (StageFactor)
      if (f.m > 0)
        for (int a = 0; a < NU; ++a) {
          double v = st.r[a] + st.R.row(a).dot(f.ufix);
          for (int r = 0; r < NX; ++r) v += st.B(r, a) * lam[r];
          v *= f.mask[a];
          for (int c = 0; c < a; ++c) v -= f.L[c][a] * f.Y[c][NX];  // (by columns: entry (a, c))
          f.Y[a][NX] = v * f.inv_diag[a];
          for (int r = 0; r < NX; ++r) pi[r] -= f.Y[a][r] * f.Y[a][NX];
        }
      p_[static_cast<size_t>(i)] = pi;
      continue;
    }
    for (int a = 0; a < f.m; ++a) {
      const int ja = f.free_idx[a];
      double v = st.r[ja] + st.R.row(ja).dot(f.ufix);
      for (int r = 0; r < NX; ++r) v += st.B(r, ja) * lam[r];
      for (int c = 0; c < a; ++c) v -= f.L[a][c] * f.Y[c][NX];
      f.Y[a][NX] = v * f.inv_diag[a];
      for (int r = 0; r < NX; ++r) pi[r] -= f.Y[a][r] * f.Y[a][NX];
    }
    p_[static_cast<size_t>(i)] = pi;
  }
}

template <int NX, int NU, int MaxStages, unsigned BCols>
void RiccatiBoxQpSolver<NX, NU, MaxStages, BCols>::gradient(const Problem& qp, const std::array<VecU, MaxStages>& u) noexcept {
  const int H = qp.horizon;
  xg_[0] = qp.x0;
  for (int i = 0; i < H; ++i) {
    const auto& st = qp.stage[static_cast<size_t>(i)];
    xg_[static_cast<size_t>(i + 1)] = st.A * xg_[static_cast<size_t>(i)] + st.B * u[static_cast<size_t>(i)] + st.c;
  }
  VecX lam = qp.QN * xg_[static_cast<size_t>(H)] + qp.qN;  // costate lambda_{i+1}
  for (int i = H - 1; i >= 0; --i) {
    const auto& st = qp.stage[static_cast<size_t>(i)];
    const VecU& ui = u[static_cast<size_t>(i)];
    const VecX& xi = xg_[static_cast<size_t>(i)];
    gu_[static_cast<size_t>(i)] = st.R * ui + st.S * xi + st.r + st.B.transpose() * lam;
    lam = st.Q * xi + st.S.transpose() * ui + st.q + st.A.transpose() * lam;
  }
}

template <int NX, int NU, int MaxStages, unsigned BCols>
double RiccatiBoxQpSolver<NX, NU, MaxStages, BCols>::natural_residual(const Problem& qp,
                                                                const std::array<VecU, MaxStages>& u) const noexcept {
  double r = 0.0;
  for (int i = 0; i < qp.horizon; ++i) {
    const auto& st = qp.stage[static_cast<size_t>(i)];
    for (int j = 0; j < NU; ++j) {
      const double v = u[static_cast<size_t>(i)][j];
      const double proj = std::min(std::max(v - gu_[static_cast<size_t>(i)][j], st.lb[j]), st.ub[j]);
      r = std::max(r, std::abs(v - proj));
    }
  }
  return std::isfinite(r) ? r : std::numeric_limits<double>::infinity();
}

template <int NX, int NU, int MaxStages, unsigned BCols>
StagewiseStatus RiccatiBoxQpSolver<NX, NU, MaxStages, BCols>::fallback(const Problem& qp) noexcept {
  // Primal-dual interior point on  min J(u)  s.t.  lb <= u <= ub  (the inputs with lb = ub stay
  // fixed), slacks sl = u - lb, su = ub - u kept positive by the fraction-to-boundary rule, so
  // every iterate is strictly feasible. The Newton step of the perturbed KKT conditions
  //   dJ/du - zl + zu = 0,  sl zl = sigma mu,  su zu = sigma mu
  // is the optimum u+ of the same LQ problem with R + Sigma (Sigma = zl / sl + zu / su, diagonal)
  // and r - Sigma u - Tl + Tu (Tl = (sigma mu - du_a dzl_a) / sl, Tu = (sigma mu + du_a dzu_a) / su;
  // predictor: Tl = Tu = 0): one Riccati factorisation for both the predictor and the corrector
  // (backward_rhs for the second), as many iterations as set, no test that could extend them.
  const int H = qp.horizon;
  const double J_as = cost(qp, u_);  // the active set's last iterate (feasible)
  const auto finite = [](double b) { return std::abs(b) < 1e19; };
  ip_.horizon = H;
  ip_.x0 = qp.x0;
  ip_.QN = qp.QN;
  ip_.qN = qp.qN;
  for (int i = 0; i < H; ++i) ip_.stage[static_cast<size_t>(i)] = qp.stage[static_cast<size_t>(i)];
  // start: the active set's iterate pushed into the interior, duals from the gradient there
  gradient(qp, u_);
  double gscale = 0.0;
  for (int i = 0; i < H; ++i) gscale = std::max(gscale, gu_[static_cast<size_t>(i)].cwiseAbs().maxCoeff());
  if (!std::isfinite(gscale)) gscale = 1.0;
  const double z0 = 1e-2 * (1.0 + gscale);
  int m = 0;  // bound terms
  for (int i = 0; i < H; ++i) {
    const auto& st = qp.stage[static_cast<size_t>(i)];
    for (int j = 0; j < NU; ++j) {
      signed char& s = state_[static_cast<size_t>(i)][static_cast<size_t>(j)];
      double& z_l = zl_[static_cast<size_t>(i)][j];
      double& z_u = zu_[static_cast<size_t>(i)][j];
      double& v = ui_[static_cast<size_t>(i)][j];
      z_l = z_u = 0.0;
      if (st.lb[j] == st.ub[j]) {
        s = -1;
        v = st.lb[j];
        continue;
      }
      s = 0;
      const bool hl = finite(st.lb[j]), hu = finite(st.ub[j]);
      const double w = hl && hu ? st.ub[j] - st.lb[j] : 1.0;
      v = u_[static_cast<size_t>(i)][j];
      if (hl) v = std::max(v, st.lb[j] + 0.05 * w);
      if (hu) v = std::min(v, st.ub[j] - 0.05 * w);
      if (hl && hu && !(v > st.lb[j] && v < st.ub[j])) v = 0.5 * (st.lb[j] + st.ub[j]);
      const double g = gu_[static_cast<size_t>(i)][j];
      if (hl) { z_l = std::max(g, 0.0) + z0; ++m; }
      if (hu) { z_u = std::max(-g, 0.0) + z0; ++m; }
    }
  }
  const double frac = 0.995;
  for (int k = 0; k < fallback_iterations_ && m > 0; ++k) {
    double mu = 0.0;
    for (int i = 0; i < H; ++i) {
      const auto& st = qp.stage[static_cast<size_t>(i)];
      auto& is = ip_.stage[static_cast<size_t>(i)];
      for (int j = 0; j < NU; ++j) {
        if (state_[static_cast<size_t>(i)][static_cast<size_t>(j)] != 0) continue;
        const double v = ui_[static_cast<size_t>(i)][j], z_l = zl_[static_cast<size_t>(i)][j], z_u = zu_[static_cast<size_t>(i)][j];
        double sig = 0.0;
        if (z_l > 0.0) { sig += z_l / (v - st.lb[j]); mu += (v - st.lb[j]) * z_l; }
        if (z_u > 0.0) { sig += z_u / (st.ub[j] - v); mu += (st.ub[j] - v) * z_u; }
        is.R(j, j) = st.R(j, j) + sig;
        is.r[j] = st.r[j] - sig * v;
      }
    }
    mu /= m;
    if (!backward(ip_, H - 1, 0)) break;
    forward(ip_);
    ip_iterations_ = k + 1;
    // predictor (affine) step and its fraction to the boundary
    double ap = 1.0, ad = 1.0;
    for (int i = 0; i < H; ++i) {
      const auto& st = qp.stage[static_cast<size_t>(i)];
      for (int j = 0; j < NU; ++j) {
        if (state_[static_cast<size_t>(i)][static_cast<size_t>(j)] != 0) continue;
        const double v = ui_[static_cast<size_t>(i)][j], d = us_[static_cast<size_t>(i)][j] - v;
        du_[static_cast<size_t>(i)][j] = d;
        const double z_l = zl_[static_cast<size_t>(i)][j], z_u = zu_[static_cast<size_t>(i)][j];
        if (z_l > 0.0) {
          const double sl = v - st.lb[j], dz = -z_l - z_l * d / sl;
          if (d < 0.0) ap = std::min(ap, -sl / d);
          if (dz < 0.0) ad = std::min(ad, -z_l / dz);
        }
        if (z_u > 0.0) {
          const double su = st.ub[j] - v, dz = -z_u + z_u * d / su;
          if (d > 0.0) ap = std::min(ap, su / d);
          if (dz < 0.0) ad = std::min(ad, -z_u / dz);
        }
      }
    }
    double mu_aff = 0.0;
    for (int i = 0; i < H; ++i) {
      const auto& st = qp.stage[static_cast<size_t>(i)];
      for (int j = 0; j < NU; ++j) {
        if (state_[static_cast<size_t>(i)][static_cast<size_t>(j)] != 0) continue;
        const double v = ui_[static_cast<size_t>(i)][j], d = du_[static_cast<size_t>(i)][j];
        const double z_l = zl_[static_cast<size_t>(i)][j], z_u = zu_[static_cast<size_t>(i)][j];
        if (z_l > 0.0) {
          const double sl = v - st.lb[j];
          mu_aff += (sl + ap * d) * (z_l + ad * (-z_l - z_l * d / sl));
        }
        if (z_u > 0.0) {
          const double su = st.ub[j] - v;
          mu_aff += (su - ap * d) * (z_u + ad * (-z_u + z_u * d / su));
        }
      }
    }
    mu_aff /= m;
    const double ratio = mu > 0.0 ? std::min(std::max(mu_aff / mu, 0.0), 1.0) : 0.0;
    const double smu = ratio * ratio * ratio * mu;
    // corrector: the same factors, new linear terms
    for (int i = 0; i < H; ++i) {
      const auto& st = qp.stage[static_cast<size_t>(i)];
      auto& is = ip_.stage[static_cast<size_t>(i)];
      for (int j = 0; j < NU; ++j) {
        if (state_[static_cast<size_t>(i)][static_cast<size_t>(j)] != 0) continue;
        const double v = ui_[static_cast<size_t>(i)][j], d = du_[static_cast<size_t>(i)][j];
        const double z_l = zl_[static_cast<size_t>(i)][j], z_u = zu_[static_cast<size_t>(i)][j];
        double t = 0.0;
        if (z_l > 0.0) {
          const double sl = v - st.lb[j], dz = -z_l - z_l * d / sl;
          t -= (smu - d * dz) / sl;
        }
        if (z_u > 0.0) {
          const double su = st.ub[j] - v, dz = -z_u + z_u * d / su;
          t += (smu + d * dz) / su;
        }
        is.r[j] = st.r[j] - (is.R(j, j) - st.R(j, j)) * v + t;
      }
    }
    backward_rhs(ip_);
    forward(ip_);
    ap = 1.0;
    ad = 1.0;
    for (int i = 0; i < H; ++i) {
      const auto& st = qp.stage[static_cast<size_t>(i)];
      for (int j = 0; j < NU; ++j) {
        if (state_[static_cast<size_t>(i)][static_cast<size_t>(j)] != 0) continue;
        const double v = ui_[static_cast<size_t>(i)][j], da = du_[static_cast<size_t>(i)][j];
        const double d = us_[static_cast<size_t>(i)][j] - v;
        const double z_l = zl_[static_cast<size_t>(i)][j], z_u = zu_[static_cast<size_t>(i)][j];
        double dzl = 0.0, dzu = 0.0;
        if (z_l > 0.0) {
          const double sl = v - st.lb[j], dza = -z_l - z_l * da / sl;
          dzl = (smu - da * dza - sl * z_l - z_l * d) / sl;
          if (d < 0.0) ap = std::min(ap, -frac * sl / d);
          if (dzl < 0.0) ad = std::min(ad, -frac * z_l / dzl);
        }
        if (z_u > 0.0) {
          const double su = st.ub[j] - v, dza = -z_u + z_u * da / su;
          dzu = (smu + da * dza - su * z_u + z_u * d) / su;
          if (d > 0.0) ap = std::min(ap, frac * su / d);
          if (dzu < 0.0) ad = std::min(ad, -frac * z_u / dzu);
        }
        du_[static_cast<size_t>(i)][j] = d;
        g_[static_cast<size_t>(i)][j] = dzl;  // (scratch: the dual steps)
        up_[static_cast<size_t>(i)][j] = dzu;
      }
    }
    for (int i = 0; i < H; ++i) {
      const auto& st = qp.stage[static_cast<size_t>(i)];
      for (int j = 0; j < NU; ++j) {
        if (state_[static_cast<size_t>(i)][static_cast<size_t>(j)] != 0) continue;
        double& v = ui_[static_cast<size_t>(i)][j];
        v += ap * du_[static_cast<size_t>(i)][j];
        // strictly inside (round-off near a bound)
        if (zl_[static_cast<size_t>(i)][j] > 0.0) {
          zl_[static_cast<size_t>(i)][j] = std::max(zl_[static_cast<size_t>(i)][j] + ad * g_[static_cast<size_t>(i)][j], 1e-300);
          if (!(v > st.lb[j])) v = std::nextafter(st.lb[j], st.ub[j]);
        }
        if (zu_[static_cast<size_t>(i)][j] > 0.0) {
          zu_[static_cast<size_t>(i)][j] = std::max(zu_[static_cast<size_t>(i)][j] + ad * up_[static_cast<size_t>(i)][j], 1e-300);
          if (!(v < st.ub[j])) v = std::nextafter(st.ub[j], st.lb[j]);
        }
      }
    }
  }
  // crossover: the working set read off the interior-point result (a bound whose multiplier
  // exceeds its slack), one subproblem, verified as the active set's stop
  for (int i = 0; i < H; ++i) {
    const auto& st = qp.stage[static_cast<size_t>(i)];
    for (int j = 0; j < NU; ++j) {
      signed char& s = state_[static_cast<size_t>(i)][static_cast<size_t>(j)];
      if (s != 0) continue;
      const double v = ui_[static_cast<size_t>(i)][j];
      if (zl_[static_cast<size_t>(i)][j] > v - st.lb[j]) s = -1;
      else if (zu_[static_cast<size_t>(i)][j] > st.ub[j] - v) s = 1;
    }
  }
  const double tol = 1e-12;
  bool optimal = subproblem(qp, H - 1);
  if (optimal) {
    double worst = 0.0, scale = 0.0;
    for (int i = 0; i < H && optimal; ++i) {
      const auto& st = qp.stage[static_cast<size_t>(i)];
      const VecX lam = P_[static_cast<size_t>(i + 1)] * xs_[static_cast<size_t>(i + 1)] + p_[static_cast<size_t>(i + 1)];
      const VecU& u = us_[static_cast<size_t>(i)];
      const VecX& x = xs_[static_cast<size_t>(i)];
      for (int j = 0; j < NU; ++j) {
        const signed char s = state_[static_cast<size_t>(i)][static_cast<size_t>(j)];
        if (s == 0) {
          if (!(u[j] >= st.lb[j] - tol && u[j] <= st.ub[j] + tol)) optimal = false;
          continue;
        }
        const double gj = st.R.row(j).dot(u) + st.S.row(j).dot(x) + st.r[j] + st.B.col(j).dot(lam);
        scale = std::max(scale, std::abs(gj));
        if (st.lb[j] == st.ub[j]) continue;
        worst = std::max(worst, s < 0 ? -gj : gj);
      }
    }
    if (!(worst <= 1e-12 * (1.0 + scale))) optimal = false;
  }
  StagewiseStatus status = StagewiseStatus::kIterationCap;
  if (optimal) {
    for (int i = 0; i < H; ++i) {
      const auto& st = qp.stage[static_cast<size_t>(i)];
      u_[static_cast<size_t>(i)] = us_[static_cast<size_t>(i)].cwiseMax(st.lb).cwiseMin(st.ub);
    }
    path_ = StagewisePath::kCrossover;
    status = StagewiseStatus::kSolved;
  } else {
    path_ = StagewisePath::kInteriorPoint;
    bool finite_ip = true;
    for (int i = 0; i < H; ++i) finite_ip = finite_ip && ui_[static_cast<size_t>(i)].allFinite();
    if (finite_ip && cost(qp, ui_) < J_as)
      for (int i = 0; i < H; ++i) u_[static_cast<size_t>(i)] = ui_[static_cast<size_t>(i)];
  }
  gradient(qp, u_);
  fallback_residual_ = natural_residual(qp, u_);
  return status;
}

template <int NX, int NU, int MaxStages, unsigned BCols>
double RiccatiBoxQpSolver<NX, NU, MaxStages, BCols>::fixed_input_gradients(const Problem& qp) noexcept {
  double scale = 0.0;
  for (int i = 0; i < qp.horizon; ++i) {
    if (factor_[static_cast<size_t>(i)].m == NU) continue;  // no fixed input (the free rows of dJ/du are zero)
    const auto& st = qp.stage[static_cast<size_t>(i)];
    const VecX lam = P_[static_cast<size_t>(i + 1)] * xs_[static_cast<size_t>(i + 1)] + p_[static_cast<size_t>(i + 1)];
    const VecU& u = us_[static_cast<size_t>(i)];
    const VecX& x = xs_[static_cast<size_t>(i)];
    VecU& g = g_[static_cast<size_t>(i)];
    for (int j = 0; j < NU; ++j) {
      if (state_[static_cast<size_t>(i)][static_cast<size_t>(j)] == 0) continue;
      // dJ/du_j = R_j. u + S_j. x + r_j + B_.j' lam  (costate lam)
      g[j] = st.R.row(j).dot(u) + st.S.row(j).dot(x) + st.r[j] + st.B.col(j).dot(lam);
      scale = std::max(scale, std::abs(g[j]));
    }
  }
  return scale;
}

template <int NX, int NU, int MaxStages, unsigned BCols>
typename RiccatiBoxQpSolver<NX, NU, MaxStages, BCols>::PrimalDual RiccatiBoxQpSolver<NX, NU, MaxStages, BCols>::primal_dual_phase(
    const Problem& qp, int max_iterations, const Deadline* deadline) noexcept {
  // Primal-dual active-set iterations (docs/solver.md, "The primal-dual warm-start phase"): from
  // the warm working set, solve the subproblem, then fix every free input beyond a bound at that
  // bound and free every fixed input whose multiplier has the wrong sign, all at once; stop when
  // nothing changes, which is exactly the active set's own stop (every free input inside its
  // bounds to 1e-12, every multiplier of the right sign to 1e-12 relative): the unique optimum.
  // u_ (the feasible start) is not touched unless the phase converges; otherwise the working set
  // is restored and the active set starts from it as without the phase.
  const int H = qp.horizon;
  const double tol = 1e-12;
  start_state_ = state_;
  int dirty = 0;  // prepare() ran stages H-1 .. 1 of the first subproblem
  const int kmax = std::min(primal_dual_max_, max_iterations);
  for (int k = 0; k < kmax; ++k) {
    if (k > 0 && deadline && deadline->passed()) {
      state_ = start_state_;
      return PrimalDual::kTimeLimit;  // u_: the feasible start
    }
    iterations_ = k + 1;
    primal_dual_iterations_ = k + 1;
    if (!subproblem(qp, dirty)) return PrimalDual::kFailed;
    const double release_tol = 1e-12 * (1.0 + fixed_input_gradients(qp));
    dirty = -1;
    for (int i = 0; i < H; ++i) {
      const auto& st = qp.stage[static_cast<size_t>(i)];
      const bool has_fixed = factor_[static_cast<size_t>(i)].m < NU;
      for (int j = 0; j < NU; ++j) {
        signed char& s = state_[static_cast<size_t>(i)][static_cast<size_t>(j)];
        if (st.lb[j] == st.ub[j]) continue;
        const double v = us_[static_cast<size_t>(i)][j];
        signed char n = s;
        if (s == 0) n = v < st.lb[j] - tol ? -1 : (v > st.ub[j] + tol ? 1 : 0);
        else if (has_fixed && (s < 0 ? -g_[static_cast<size_t>(i)][j] : g_[static_cast<size_t>(i)][j]) > release_tol) n = 0;
        if (n != s) {
          s = n;
          dirty = i;
        }
      }
    }
    if (dirty < 0) {  // KKT: the optimum
      for (int i = 0; i < H; ++i) {
        const auto& st = qp.stage[static_cast<size_t>(i)];
        u_[static_cast<size_t>(i)] = us_[static_cast<size_t>(i)].cwiseMax(st.lb).cwiseMin(st.ub);
      }
      primal_dual_converged_ = true;
      return PrimalDual::kOptimal;
    }
  }
  state_ = start_state_;
  return PrimalDual::kNotConverged;
}

template <int NX, int NU, int MaxStages, unsigned BCols>
StagewiseStatus RiccatiBoxQpSolver<NX, NU, MaxStages, BCols>::solve(const Problem& qp, int max_iterations,
                                                              bool warm_start, const Deadline* deadline) noexcept {
  const StagewiseStatus s = prepare(qp, warm_start);
  return s == StagewiseStatus::kSolved ? solve_prepared(qp, max_iterations, deadline) : s;
}

template <int NX, int NU, int MaxStages, unsigned BCols>
StagewiseStatus RiccatiBoxQpSolver<NX, NU, MaxStages, BCols>::prepare(const Problem& qp, bool warm_start) noexcept {
  const int H = qp.horizon;
  iterations_ = 0;
  prepared_ = StagewiseStatus::kFailed;
  if (H < 1 || H > MaxStages) return prepared_;
  for (int i = 0; i < H; ++i)
    for (int j = 0; j < NU; ++j)
      if (!(qp.stage[static_cast<size_t>(i)].lb[j] <= qp.stage[static_cast<size_t>(i)].ub[j]))
        return prepared_ = StagewiseStatus::kInfeasible;
  if constexpr (kMasked && (BCols & ((1u << NU) - 1u)) != ((1u << NU) - 1u)) {  // B outside BCols: not this solver's problem
    for (int i = 0; i < H; ++i)
      for (int j = 0; j < NU; ++j)
        if (!bcol(j))
          for (int r = 0; r < NX; ++r)
            if (qp.stage[static_cast<size_t>(i)].B(r, j) != 0.0) return prepared_ = StagewiseStatus::kFailed;
  }
  const bool warm = warm_start && have_state_;
  // Initial feasible point: the working set's bound values, free inputs at the clamped
  // previous solution.
  for (int i = 0; i < H; ++i) {
    const auto& st = qp.stage[static_cast<size_t>(i)];
    for (int j = 0; j < NU; ++j) {
      signed char s = warm ? state_[static_cast<size_t>(i)][static_cast<size_t>(j)] : 0;
      if (st.lb[j] == st.ub[j]) s = -1;
      state_[static_cast<size_t>(i)][static_cast<size_t>(j)] = s;
      double v = warm && std::isfinite(u_[static_cast<size_t>(i)][j]) ? u_[static_cast<size_t>(i)][j] : 0.0;
      u_[static_cast<size_t>(i)][j] = s < 0 ? st.lb[j] : (s > 0 ? st.ub[j] : std::min(std::max(v, st.lb[j]), st.ub[j]));
    }
  }
  // the first iteration's backward recursion down to stage 1 (stage 0 in solve_prepared)
  if (!backward(qp, H - 1, 1)) {
    have_state_ = false;
    return prepared_;
  }
  return prepared_ = StagewiseStatus::kSolved;
}

template <int NX, int NU, int MaxStages, unsigned BCols>
StagewiseStatus RiccatiBoxQpSolver<NX, NU, MaxStages, BCols>::solve_prepared(const Problem& qp, int max_iterations,
                                                                       const Deadline* deadline) noexcept {
  const int H = qp.horizon;
  iterations_ = 0;
  projected_steps_ = 0;
  projected_rejected_ = cost_evaluations_ = 0;
  cost_valid_ = false;
  const StagewiseStatus ready = prepared_;
  prepared_ = StagewiseStatus::kFailed;  // one solve per prepare
  if (ready != StagewiseStatus::kSolved) return ready;
  const double tol = 1e-12;
  StagewiseStatus status = StagewiseStatus::kIterationCap;
  int dirty = 0;  // last stage whose data or working set changed since the last backward recursion
  int first = 0;  // the active set's first iteration (after the primal-dual phase)
  primal_dual_iterations_ = 0;
  primal_dual_converged_ = false;
  if (primal_dual_max_ > 0 && max_iterations > 0) {
    switch (primal_dual_phase(qp, max_iterations, deadline)) {
      case PrimalDual::kOptimal: status = StagewiseStatus::kSolved; first = max_iterations; break;
      case PrimalDual::kFailed: have_state_ = false; return StagewiseStatus::kFailed;
      case PrimalDual::kTimeLimit: status = StagewiseStatus::kTimeLimit; first = max_iterations; break;
      case PrimalDual::kNotConverged:  // the active set from the warm start, as without the phase
        first = iterations_;
        dirty = qp.horizon - 1;
        break;
    }
  }
  for (int it = first; it < max_iterations; ++it) {
    if (it > 0 && deadline && deadline->passed()) {  // u_ is feasible after every iteration
      status = StagewiseStatus::kTimeLimit;
      break;
    }
    iterations_ = it + 1;
    if (!subproblem(qp, dirty)) {
      have_state_ = false;
      return StagewiseStatus::kFailed;
    }
    // largest step toward the subproblem optimum that keeps the bounds
    double t = 1.0;
    int bi = -1, bj = -1, violated = 0;
    signed char bside = 0;
    for (int i = 0; i < H; ++i) {
      const auto& st = qp.stage[static_cast<size_t>(i)];
      for (int j = 0; j < NU; ++j) {
        if (state_[static_cast<size_t>(i)][static_cast<size_t>(j)] != 0) continue;
        const double target = us_[static_cast<size_t>(i)][j], cur = u_[static_cast<size_t>(i)][j];
        if (target < st.lb[j] - tol) {
          ++violated;
          const double ti = (st.lb[j] - cur) / (target - cur);
          if (ti < t) { t = ti; bi = i; bj = j; bside = -1; }
        } else if (target > st.ub[j] + tol) {
          ++violated;
          const double ti = (st.ub[j] - cur) / (target - cur);
          if (ti < t) { t = ti; bi = i; bj = j; bside = 1; }
        }
      }
    }
    t = std::min(std::max(t, 0.0), 1.0);
    // several violated bounds: try the projected step (one violated bound: the ratio-test step
    // adds it, as the projection would)
    if (violated > 1 && projected_add_) {
      if (projected_step(qp, t, dirty)) continue;  // else J_ = the ratio-test step's cost
    } else {
      cost_valid_ = false;
    }
    for (int i = 0; i < H; ++i) {
      const auto& st = qp.stage[static_cast<size_t>(i)];
      for (int j = 0; j < NU; ++j) {
        if (state_[static_cast<size_t>(i)][static_cast<size_t>(j)] != 0) continue;
        double& u = u_[static_cast<size_t>(i)][j];
        u = std::min(std::max(u + t * (us_[static_cast<size_t>(i)][j] - u), st.lb[j]), st.ub[j]);
      }
    }
    if (bi >= 0) {
      state_[static_cast<size_t>(bi)][static_cast<size_t>(bj)] = bside;
      const auto& st = qp.stage[static_cast<size_t>(bi)];
      u_[static_cast<size_t>(bi)][bj] = bside < 0 ? st.lb[bj] : st.ub[bj];
      dirty = bi;
      continue;
    }
    // subproblem optimum: u_ == us_; multipliers of the fixed inputs from the costate
    const double release_tol = 1e-12 * (1.0 + fixed_input_gradients(qp));
    int ri = -1;
    double worst = 0.0;
    for (int i = 0; i < H; ++i) {
      if (factor_[static_cast<size_t>(i)].m == NU) continue;  // no fixed input
      const auto& st = qp.stage[static_cast<size_t>(i)];
      const VecU& g = g_[static_cast<size_t>(i)];
      for (int j = 0; j < NU; ++j) {
        const signed char s = state_[static_cast<size_t>(i)][static_cast<size_t>(j)];
        if (s == 0 || st.lb[j] == st.ub[j]) continue;
        const double viol = s < 0 ? -g[j] : g[j];
        if (viol > worst) { worst = viol; ri = i; }
      }
    }
    if (ri < 0 || worst <= release_tol) {
      status = StagewiseStatus::kSolved;
      break;
    }
    // Release every bound whose multiplier has the wrong sign (one iteration instead of one per
    // bound; the next step is still a descent direction from this feasible point).
    dirty = -1;
    for (int i = 0; i < H; ++i) {
      if (factor_[static_cast<size_t>(i)].m == NU) continue;
      const auto& st = qp.stage[static_cast<size_t>(i)];
      const VecU& g = g_[static_cast<size_t>(i)];
      for (int j = 0; j < NU; ++j) {
        signed char& s = state_[static_cast<size_t>(i)][static_cast<size_t>(j)];
        if (s == 0 || st.lb[j] == st.ub[j]) continue;
        const double viol = s < 0 ? -g[j] : g[j];
        if (viol > release_tol) {
          s = 0;
          dirty = i;
        }
      }
    }
  }
  path_ = StagewisePath::kActiveSet;
  fallback_residual_ = -1.0;
  ip_iterations_ = 0;
  if (status == StagewiseStatus::kIterationCap && fallback_iterations_ > 0) status = fallback(qp);
  // states of the returned (feasible) inputs
  x_[0] = qp.x0;
  for (int i = 0; i < H; ++i) {
    const auto& st = qp.stage[static_cast<size_t>(i)];
    x_[static_cast<size_t>(i + 1)] = st.A * x_[static_cast<size_t>(i)] + st.B * u_[static_cast<size_t>(i)] + st.c;
  }
  have_state_ = true;
  return status;
}

}  // namespace dcmpc
