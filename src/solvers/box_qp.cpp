#include "dcmpc/solvers/box_qp.hpp"

#include <algorithm>
#include <cmath>

namespace dcmpc {

BoxQpSolver::BoxQpSolver(int n)
    : n_(n), state_(static_cast<size_t>(n), 0), free_(static_cast<size_t>(n), 0), L_(n, n), rhs_(n), xf_(n), x_(n),
      grad_(n) {}

void BoxQpSolver::reset() noexcept { have_state_ = false; }

// Solves H_FF x_F = -(g_F + H_FW x_W) for the current working set into xf_ (indexed like free_).
bool BoxQpSolver::solve_free_subproblem(const DenseQp& qp) noexcept {
  int m = 0;
  for (int i = 0; i < n_; ++i)
    if (state_[static_cast<size_t>(i)] == 0) free_[static_cast<size_t>(m++)] = i;
  for (int a = 0; a < m; ++a) {
    const int i = free_[static_cast<size_t>(a)];
    double r = -qp.g[i];
    for (int j = 0; j < n_; ++j)
      if (state_[static_cast<size_t>(j)] != 0) r -= qp.H(i, j) * x_[j];
    rhs_[a] = r;
  }
  // Gather H_FF, then in-place Cholesky L L' = H_FF (lower triangle of L_, row by row).
  for (int r = 0; r < m; ++r) {
    const int ir = free_[static_cast<size_t>(r)];
    for (int c = 0; c <= r; ++c) L_(r, c) = qp.H(ir, free_[static_cast<size_t>(c)]);
  }
  for (int r = 0; r < m; ++r) {
    for (int c = 0; c < r; ++c)
      L_(r, c) = (L_(r, c) - L_.row(r).head(c).dot(L_.row(c).head(c))) / L_(c, c);
    const double d = L_(r, r) - L_.row(r).head(r).squaredNorm();
    if (!(d > 1e-300)) return false;
    L_(r, r) = std::sqrt(d);
  }
  for (int a = 0; a < m; ++a)  // forward
    xf_[a] = (rhs_[a] - L_.row(a).head(a).dot(xf_.head(a))) / L_(a, a);
  for (int a = m - 1; a >= 0; --a) {  // backward
    double v = xf_[a];
    for (int k = a + 1; k < m; ++k) v -= L_(k, a) * xf_[k];
    xf_[a] = v / L_(a, a);
  }
  return true;
}

QpStatus BoxQpSolver::solve(const DenseQp& qp, QpSolution& s, const QpSettings& settings) noexcept {
  s.iterations = 0;
  if (qp.n != n_ || qp.n_eq != 0 || qp.n_in != 0) {
    s.status = QpStatus::kFailed;
    s.valid = false;
    return s.status;
  }
  for (int i = 0; i < n_; ++i)
    if (!(qp.lb[i] <= qp.ub[i])) {
      s.status = QpStatus::kInfeasible;
      s.valid = false;
      return s.status;
    }
  const bool warm = settings.warm_start && have_state_;
  // Initial point: the warm start projected onto the bounds, with its working set.
  for (int i = 0; i < n_; ++i) {
    signed char st = warm ? state_[static_cast<size_t>(i)] : 0;
    if (qp.lb[i] == qp.ub[i]) st = -1;
    if (st == -1) x_[i] = qp.lb[i];
    else if (st == 1) x_[i] = qp.ub[i];
    else x_[i] = std::clamp(s.x.size() == n_ && std::isfinite(s.x[i]) ? s.x[i] : 0.0, qp.lb[i], qp.ub[i]);
    state_[static_cast<size_t>(i)] = st;
  }
  const double tol = 1e-12;
  QpStatus status = QpStatus::kIterationCap;
  for (int it = 0; it < settings.max_iterations; ++it) {
    if (it > 0 && settings.deadline && settings.deadline->passed()) {  // x_ is feasible after every iteration
      status = QpStatus::kTimeLimit;
      break;
    }
    s.iterations = it + 1;
    if (!solve_free_subproblem(qp)) {
      status = QpStatus::kFailed;
      break;
    }
    int m = 0;
    for (int i = 0; i < n_; ++i)
      if (state_[static_cast<size_t>(i)] == 0) ++m;
    // Largest step toward the subproblem optimum that keeps the bounds.
    double t = 1.0;
    int block = -1;
    signed char block_side = 0;
    for (int a = 0; a < m; ++a) {
      const int i = free_[static_cast<size_t>(a)];
      const double target = xf_[a], cur = x_[i];
      if (target < qp.lb[i] - tol) {
        const double ti = (qp.lb[i] - cur) / (target - cur);
        if (ti < t) { t = ti; block = i; block_side = -1; }
      } else if (target > qp.ub[i] + tol) {
        const double ti = (qp.ub[i] - cur) / (target - cur);
        if (ti < t) { t = ti; block = i; block_side = 1; }
      }
    }
    t = std::clamp(t, 0.0, 1.0);
    for (int a = 0; a < m; ++a) {
      const int i = free_[static_cast<size_t>(a)];
      x_[i] = std::clamp(x_[i] + t * (xf_[a] - x_[i]), qp.lb[i], qp.ub[i]);
    }
    if (block >= 0) {
      state_[static_cast<size_t>(block)] = block_side;
      x_[block] = block_side < 0 ? qp.lb[block] : qp.ub[block];
      continue;
    }
    // Subproblem optimum reached: check the multipliers of the bounds in the working set.
    grad_.noalias() = qp.H * x_;  // product first: H * x + g would evaluate into a temporary
    grad_ += qp.g;
    int release = -1;
    double worst = 0.0;
    const double gtol = 1e-12 * (1.0 + grad_.cwiseAbs().maxCoeff());
    for (int i = 0; i < n_; ++i) {
      const signed char st = state_[static_cast<size_t>(i)];
      if (st == 0 || qp.lb[i] == qp.ub[i]) continue;
      // at the lower bound the gradient must be >= 0, at the upper bound <= 0
      const double viol = (st < 0) ? -grad_[i] : grad_[i];
      if (viol > gtol && viol > worst) { worst = viol; release = i; }
    }
    if (release < 0) {
      status = QpStatus::kSolved;
      break;
    }
    // Release every bound whose multiplier has the wrong sign, not only the worst one (as the
    // Riccati active set, docs/solver.md): from this subproblem optimum the step to the new
    // subproblem optimum is still a descent direction and the ratio test keeps the iterate
    // feasible (a released bound that would be violated blocks and is added again). One bound
    // per iteration made long release chains: 200-iteration caps on replay QPs at H = 30.
    for (int i = 0; i < n_; ++i) {
      const signed char st = state_[static_cast<size_t>(i)];
      if (st == 0 || qp.lb[i] == qp.ub[i]) continue;
      if (((st < 0) ? -grad_[i] : grad_[i]) > gtol) state_[static_cast<size_t>(i)] = 0;
    }
  }
  if (status == QpStatus::kSolved || status == QpStatus::kIterationCap || status == QpStatus::kTimeLimit) {
    // multipliers of the bounds: z_box = -gradient on active bounds (lower: <= 0, upper: >= 0)
    if (status != QpStatus::kSolved) {
      grad_.noalias() = qp.H * x_;
      grad_ += qp.g;
    }
    for (int i = 0; i < n_; ++i) s.z_box[i] = state_[static_cast<size_t>(i)] != 0 ? -grad_[i] : 0.0;
    s.x = x_;
    have_state_ = true;
    s.valid = x_.allFinite();
    if (!s.valid) status = QpStatus::kFailed;
  } else {
    have_state_ = false;
    s.valid = false;
  }
  s.status = status;
  return status;
}

}  // namespace dcmpc
