#include "dcmpc/solvers/qp.hpp"

#include <algorithm>

namespace dcmpc {

const char* to_string(QpStatus s) {
  switch (s) {
    case QpStatus::kSolved: return "solved";
    case QpStatus::kIterationCap: return "iteration_cap";
    case QpStatus::kInfeasible: return "infeasible";
    case QpStatus::kFailed: return "failed";
    case QpStatus::kTimeLimit: return "time_limit";
  }
  return "unknown";
}

DenseQp::DenseQp(int n_, int n_eq_, int n_in_)
    : n(n_), n_eq(n_eq_), n_in(n_in_),
      H(Eigen::MatrixXd::Zero(n_, n_)), g(Eigen::VectorXd::Zero(n_)),
      A(Eigen::MatrixXd::Zero(n_eq_, n_)), b(Eigen::VectorXd::Zero(n_eq_)),
      C(Eigen::MatrixXd::Zero(n_in_, n_)), l(Eigen::VectorXd::Zero(n_in_)), u(Eigen::VectorXd::Zero(n_in_)),
      lb(Eigen::VectorXd::Zero(n_)), ub(Eigen::VectorXd::Zero(n_)) {}

QpSolution::QpSolution(int n, int n_eq, int n_in)
    : x(Eigen::VectorXd::Zero(n)), y(Eigen::VectorXd::Zero(n_eq)), z(Eigen::VectorXd::Zero(n_in)),
      z_box(Eigen::VectorXd::Zero(n)) {}

double qp_constraint_violation(const DenseQp& qp, const Eigen::VectorXd& x) {
  double v = 0.0;
  if (qp.n_eq > 0) v = std::max(v, (qp.A * x - qp.b).cwiseAbs().maxCoeff());
  if (qp.n_in > 0) {
    const Eigen::VectorXd cx = qp.C * x;
    v = std::max(v, (qp.l - cx).maxCoeff());
    v = std::max(v, (cx - qp.u).maxCoeff());
  }
  v = std::max(v, (qp.lb - x).maxCoeff());
  v = std::max(v, (x - qp.ub).maxCoeff());
  return v;
}

}  // namespace dcmpc
