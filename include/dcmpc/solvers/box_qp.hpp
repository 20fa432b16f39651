#pragma once
// Our own QP solver for strictly convex, bound-constrained QPs
//   min 1/2 x'Hx + g'x   s.t.  lb <= x <= ub      (n_eq = n_in = 0)
// which is what the NMPC's sub-QP becomes once the DCM-error dynamics are condensed and the
// free, penalised DCM-offset change delta_b is eliminated (docs/solver.md).
//
// Method: primal active set. Every index is free, at its lower or at its upper bound; per
// iteration the free block H_FF is factorised (in-place Cholesky in a buffer sized at
// construction) and the free subproblem solved; a blocking bound is added (step to the
// boundary) or, at a subproblem optimum, the bound with the most negative multiplier is
// released. Finite termination at the exact optimum (no tolerance on the solution beyond
// round-off); cost O(|F|^3/6) per iteration. Warm start: the working set of the previous
// solve (index by index), which after a small change of the data needs 1-2 iterations.
// Fixed variables (lb == ub) never enter the free set. No allocation after construction.
// QpSettings::deadline: read once per iteration after the first; when it has passed, the last
// (feasible) iterate is returned with QpStatus::kTimeLimit.
#include "dcmpc/solvers/qp.hpp"

#include <vector>

namespace dcmpc {

class BoxQpSolver final : public QpSolver {
 public:
  explicit BoxQpSolver(int n);
  const char* name() const noexcept override { return "box-active-set"; }
  QpStatus solve(const DenseQp& qp, QpSolution& solution, const QpSettings& settings) noexcept override;
  void reset() noexcept override;
  /// Working set of the last solve: 0 free, -1 at lower bound, +1 at upper bound.
  const std::vector<signed char>& working_set() const { return state_; }

 private:
  bool solve_free_subproblem(const DenseQp& qp) noexcept;
  int n_;
  std::vector<signed char> state_;
  bool have_state_ = false;
  std::vector<int> free_;
  // Cholesky buffer (top-left |F| x |F| used), row-major so that the inner products of the
  // factorisation run over contiguous memory.
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> L_;
  Eigen::VectorXd rhs_, xf_, x_, grad_;
};

}  // namespace dcmpc
