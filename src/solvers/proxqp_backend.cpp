#include "dcmpc/solvers/proxqp_backend.hpp"

#include <proxsuite/proxqp/dense/dense.hpp>

#include <cmath>

namespace dcmpc {

namespace pq = proxsuite::proxqp;

struct ProxQpBackend::Impl {
  Impl(int n, int n_eq, int n_in) : qp(n, n_eq, n_in, true) { clear_active_sets(); }
  // proxsuite 0.7 resizes its workspace's active-set flags without initialising them and reads
  // them in the first dual-residual computation (UBSan: "load of value 190 ... type 'const bool'",
  // found by fuzz/fuzz_controller.cpp); start them at false.
  void clear_active_sets() {
    qp.work.active_set_up.setConstant(false);
    qp.work.active_set_low.setConstant(false);
    qp.work.active_inequalities.setConstant(false);
  }
  pq::dense::QP<double> qp;
  bool initialised = false;
};

ProxQpBackend::ProxQpBackend(int n, int n_eq, int n_in) : impl_(std::make_unique<Impl>(n, n_eq, n_in)) {}
ProxQpBackend::~ProxQpBackend() = default;

void ProxQpBackend::reset() noexcept { impl_->initialised = false; }

QpStatus ProxQpBackend::solve(const DenseQp& d, QpSolution& s, const QpSettings& settings) noexcept {
  // Reject non-finite data up front (NaN bounds would otherwise be "solved").
  if (!d.H.allFinite() || !d.g.allFinite() || !d.A.allFinite() || !d.b.allFinite() || !d.C.allFinite() ||
      d.lb.hasNaN() || d.ub.hasNaN() || d.l.hasNaN() || d.u.hasNaN()) {
    s.iterations = 0;
    s.valid = false;
    s.status = QpStatus::kFailed;
    return s.status;
  }
  try {
    auto& qp = impl_->qp;
    qp.settings.eps_abs = settings.tolerance;
    qp.settings.eps_rel = 0.0;
    qp.settings.max_iter = settings.max_iterations;
    qp.settings.verbose = false;
    // ProxQP's warm start (WARM_START, WARM_START_WITH_PREVIOUS_RESULT) diverged on the NMPC's
    // sub-QPs here (false primal-infeasibility reports, then NaN), while cold solves of the same
    // data were exact; so this backend always cold-starts (settings.warm_start is ignored).
    qp.settings.initial_guess = pq::InitialGuessStatus::NO_INITIAL_GUESS;
    if (!impl_->initialised) {
      qp.init(d.H, d.g, d.A, d.b, d.C, d.l, d.u, d.lb, d.ub);
      impl_->clear_active_sets();
      impl_->initialised = true;
    } else if (d.hessian_changed) {
      // update_preconditioner = true: otherwise every later problem is solved with the first
      // problem's Ruiz scaling (false infeasibility reports, wrong solutions).
      qp.update(d.H, d.g, d.A, d.b, d.C, d.l, d.u, d.lb, d.ub, true);
    } else {
      qp.update(proxsuite::nullopt, d.g, d.A, d.b, d.C, d.l, d.u, d.lb, d.ub, true);
    }
    qp.solve();
    const auto& r = qp.results;
    s.iterations = static_cast<int>(r.info.iter);
    s.x = r.x;
    s.y = r.y;
    s.z = r.z.head(d.n_in);
    s.z_box = r.z.tail(d.n);
    if (!s.x.allFinite()) {
      s.status = QpStatus::kFailed;
    } else if (r.info.status == pq::QPSolverOutput::PROXQP_SOLVED) {
      s.status = QpStatus::kSolved;
    } else if (r.info.status == pq::QPSolverOutput::PROXQP_MAX_ITER_REACHED) {
      s.status = QpStatus::kIterationCap;
    } else if (r.info.status == pq::QPSolverOutput::PROXQP_PRIMAL_INFEASIBLE ||
               r.info.status == pq::QPSolverOutput::PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE) {
      s.status = QpStatus::kInfeasible;
    } else {
      s.status = QpStatus::kFailed;
    }
    s.valid = s.status == QpStatus::kSolved || s.status == QpStatus::kIterationCap;
    if (!s.valid) impl_->initialised = false;  // re-initialise (fresh proximal parameters) next time
    return s.status;
  } catch (...) {
    impl_->initialised = false;
    s.valid = false;
    s.status = QpStatus::kFailed;
    return s.status;
  }
}

}  // namespace dcmpc
