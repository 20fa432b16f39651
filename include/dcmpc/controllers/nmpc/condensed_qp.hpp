#pragma once
// The NMPC's sub-QP in condensed form, for the dense active-set backend (docs/solver.md): at the
// linearisation point v the dynamics give the states and the linearised end-of-step relation
// gives delta_b as affine functions of the 7H remaining inputs, so the QP is
//   min 1/2 z'Hz + g'z   s.t.  lb <= z <= ub      (no equalities),
// whose solution equals the full sub-QP's (NmpcFormulation::fill_equalities) exactly.
// The builder owns the condensing workspace (O(H^2), sized at construction), so that only the
// backend that needs it pays for it; fill() does not allocate.
#include "dcmpc/controllers/nmpc/formulation.hpp"

#include <Eigen/Core>

namespace dcmpc {

class CondensedQpBuilder {
 public:
  /// Workspace for a formulation of `formulation.horizon()` stages.
  explicit CondensedQpBuilder(const NmpcFormulation& formulation);
  /// The condensed sub-QP of `f` (its current stage data) linearised at v into qp, which must be
  /// sized (7H, 0, 0). Sets qp.hessian_changed (H changes with v).
  void fill(const NmpcFormulation& f, const Eigen::VectorXd& v, DenseQp& qp);

 private:
  int H_;
  double alpha_;
  Eigen::MatrixXd gamma_;                    // gamma_(k, j): d xi_k / d c_j (k = 0..H, j < k)
  Eigen::VectorXd alpha_pow_;                // alpha^k
  Eigen::MatrixXd gram_[2];                  // per axis: c-c block
  Eigen::MatrixXd cross_u_[2], cross_t_[2];  // per axis: c - delta_u_i, c - delta_T_i
  Eigen::VectorXd lin_c_[2];                 // per axis: gradient wrt c
  Eigen::VectorXd row_;                      // scratch row (c coefficients)
  // multi-step lookahead: the later steps' weights, bounds and delta_b rows (f.lookahead() > 0)
  void fill_lookahead(const NmpcFormulation& f, const Eigen::VectorXd& v, DenseQp& qp);
  Eigen::VectorXd zrow_;                     // scratch row over z
  Eigen::VectorXi nonzero_;                  // its nonzero entries
};

}  // namespace dcmpc
