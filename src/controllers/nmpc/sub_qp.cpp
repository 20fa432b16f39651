// The three sub-QP backends of the NMPC (sub_qp.hpp): the stage-wise QP and the Riccati active
// set (default), the condensed QP and the dense active set, the full QP and ProxQP.
#include "sub_qp.hpp"

#include "dcmpc/controllers/nmpc/condensed_qp.hpp"
#include "dcmpc/solvers/box_qp.hpp"
#include "dcmpc/solvers/proxqp_backend.hpp"
#include "../../solvers/riccati_box_qp.hpp"

#include <chrono>
#include <stdexcept>

namespace dcmpc {

using namespace nmpc;

namespace {

/// The QP returned an iterate the SQP can use (solved, or its last feasible iterate).
bool usable(QpStatus s) { return s == QpStatus::kSolved || s == QpStatus::kIterationCap || s == QpStatus::kTimeLimit; }

QpStatus to_qp_status(StagewiseStatus s) {
  switch (s) {
    case StagewiseStatus::kSolved: return QpStatus::kSolved;
    case StagewiseStatus::kIterationCap: return QpStatus::kIterationCap;
    case StagewiseStatus::kInfeasible: return QpStatus::kInfeasible;
    case StagewiseStatus::kTimeLimit: return QpStatus::kTimeLimit;
    case StagewiseStatus::kFailed: break;
  }
  return QpStatus::kFailed;
}

double now_us() noexcept {
  return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

/// The primal-dual warm-start phase of the Riccati solvers (RiccatiBoxQpSolver::
/// set_primal_dual_iterations, docs/solver.md): at most 10 primal-dual active-set iterations from
/// the warm working set before the primal active set (measured on the replay sets: 10 and more
/// give the same counts on the reference set, fewer leave more sub-QPs to the active set).
constexpr int kPrimalDualIterations = 10;

/// Stage-wise sub-QP (fill_stagewise) solved by the Riccati active set, warm-started from the
/// previous working set (with the primal-dual phase first).
class RiccatiSubQp final : public SubQp {
 public:
  explicit RiccatiSubQp(const NmpcFormulation& f) : z_(Eigen::VectorXd::Zero(f.reduced_variables())) {
    solver_.set_primal_dual_iterations(kPrimalDualIterations);
  }
  QpStatus solve(const NmpcFormulation& f, const Eigen::VectorXd& v, Eigen::VectorXd& v_next,
                 int max_iterations) noexcept override {
    fill(f, v);
    const double t0 = observer_ ? now_us() : 0.0;
    const QpStatus qs = to_qp_status(solver_.solve(qp_, max_iterations, true, deadline_));
    solve_us_ = observer_ ? now_us() - t0 : 0.0;
    return finish(f, v, v_next, qs);
  }
  // The stages 1 .. H-1 and their backward Riccati recursion do not depend on xi_0; stage 0's
  // linearised relation does (xi_bar = xi_0), so it is filled again in solve_prepared().
  QpStatus prepare(const NmpcFormulation& f, const Eigen::VectorXd& v) noexcept override {
    fill(f, v);
    const double t0 = observer_ ? now_us() : 0.0;
    const QpStatus qs = to_qp_status(solver_.prepare(qp_, true));
    prepare_us_ = observer_ ? now_us() - t0 : 0.0;
    return qs;
  }
  QpStatus solve_prepared(const NmpcFormulation& f, const Eigen::VectorXd& v, Eigen::VectorXd& v_next,
                          int max_iterations) noexcept override {
    qp_.x0 = f.initial_error();
    f.fill_stagewise_stage(v, 0, qp_, &lin_, f.input_generation() == filled_generation_);  // (prepare() wrote them)
    const double t0 = observer_ ? now_us() : 0.0;
    const QpStatus qs = to_qp_status(solver_.solve_prepared(qp_, max_iterations, deadline_));
    solve_us_ = observer_ ? now_us() - t0 + prepare_us_ : 0.0;
    return finish(f, v, v_next, qs);
  }
  int iterations() const noexcept override { return solver_.iterations(); }
  bool answered_by_fallback() const noexcept override { return solver_.path() != StagewisePath::kActiveSet; }
  void set_fallback_iterations(int k) noexcept override { solver_.set_fallback_iterations(k); }
  void stage_entered_next_phase(int stage) noexcept override { solver_.copy_stage_working_set(stage, stage + 1); }
  void reset() noexcept override { solver_.reset(); }

 private:
  // fill_stagewise; the iterate-independent stage data once per call (set_input)
  void fill(const NmpcFormulation& f, const Eigen::VectorXd& v) noexcept {
    const bool current = f.input_generation() != 0 && f.input_generation() == filled_generation_;
    f.fill_stagewise(v, qp_, &lin_, current);
    filled_generation_ = f.input_generation();
  }
  QpStatus finish(const NmpcFormulation& f, const Eigen::VectorXd& v, Eigen::VectorXd& v_next, QpStatus qs) noexcept {
    for (int i = 0; i < f.horizon(); ++i) z_.segment<kReducedStageSize>(kReducedStageSize * i) = solver_.u(i);
    if (!z_.allFinite()) qs = QpStatus::kFailed;
    if (usable(qs)) f.expand(z_, v, v_next, lin_);
    if (observer_) {
      SubQpReport r;
      r.qp = &qp_;
      r.z = &z_;
      r.status = static_cast<int>(qs);
      r.iterations = solver_.iterations();
      r.path = static_cast<int>(solver_.path());
      r.projected_steps = solver_.projected_steps();
      r.projected_rejected = solver_.projected_rejected();
      r.cost_evaluations = solver_.cost_evaluations();
      r.solve_us = solve_us_;
      observer_(observer_context_, r);
    }
    return qs;
  }
  double solve_us_ = 0.0, prepare_us_ = 0.0;
  NmpcStageQp qp_;
  StageRelations lin_{};  // the relations qp_ was linearised with (fill_stagewise), for expand()
  unsigned long long filled_generation_ = 0;  // input_generation() of qp_'s constant stage data
  RiccatiBoxQpSolver<2, kReducedStageSize, kMaxHorizon, kReducedDynamicsInputs> solver_;
  Eigen::VectorXd z_;
};

/// The stage-wise sub-QP with the multi-step lookahead (fill_stagewise, then fill_stagewise_lookahead
/// per stage: 7 + 3 kMaxLookaheadSteps inputs per stage), solved by the Riccati active set.
class LookaheadRiccatiSubQp final : public SubQp {
 public:
  explicit LookaheadRiccatiSubQp(const NmpcFormulation& f) : z_(Eigen::VectorXd::Zero(f.reduced_variables())) {
    solver_.set_primal_dual_iterations(kPrimalDualIterations);
  }
  QpStatus solve(const NmpcFormulation& f, const Eigen::VectorXd& v, Eigen::VectorXd& v_next,
                 int max_iterations) noexcept override {
    fill(f, v);
    return finish(f, v, v_next, to_qp_status(solver_.solve(qp_, max_iterations, true, deadline_)));
  }
  QpStatus prepare(const NmpcFormulation& f, const Eigen::VectorXd& v) noexcept override {
    fill(f, v);
    return to_qp_status(solver_.prepare(qp_, true));
  }
  QpStatus solve_prepared(const NmpcFormulation& f, const Eigen::VectorXd& v, Eigen::VectorXd& v_next,
                          int max_iterations) noexcept override {
    qp_.x0 = f.initial_error();
    base_.x0 = f.initial_error();
    f.fill_stagewise_stage(v, 0, base_);
    f.fill_stagewise_lookahead(v, 0, base_, qp_);
    return finish(f, v, v_next, to_qp_status(solver_.solve_prepared(qp_, max_iterations, deadline_)));
  }
  int iterations() const noexcept override { return solver_.iterations(); }
  bool answered_by_fallback() const noexcept override { return solver_.path() != StagewisePath::kActiveSet; }
  void set_fallback_iterations(int k) noexcept override { solver_.set_fallback_iterations(k); }
  void stage_entered_next_phase(int stage) noexcept override { solver_.copy_stage_working_set(stage, stage + 1); }
  void reset() noexcept override { solver_.reset(); }

 private:
  void fill(const NmpcFormulation& f, const Eigen::VectorXd& v) noexcept {
    f.fill_stagewise(v, base_);
    qp_.horizon = base_.horizon;
    qp_.x0 = base_.x0;
    qp_.QN = base_.QN;
    qp_.qN = base_.qN;
    for (int i = 0; i < f.horizon(); ++i) f.fill_stagewise_lookahead(v, i, base_, qp_);
  }
  QpStatus finish(const NmpcFormulation& f, const Eigen::VectorXd& v, Eigen::VectorXd& v_next, QpStatus qs) noexcept {
    const int N = f.lookahead();
    for (int i = 0; i < f.horizon(); ++i) {
      const auto& u = solver_.u(i);
      z_.segment<kReducedStageSize>(kReducedStageSize * i) = u.head<kReducedStageSize>();
      for (int j = 0; j < N; ++j)
        for (int q = 0; q < kLookaheadReducedSize; ++q)
          z_[f.reduced_lookahead_index(i, j, q)] = u[kReducedStageSize + kLookaheadReducedSize * j + q];
    }
    if (!z_.allFinite()) qs = QpStatus::kFailed;
    if (usable(qs)) f.expand(z_, v, v_next);
    return qs;
  }
  NmpcStageQp base_;
  NmpcLookaheadStageQp qp_;
  RiccatiBoxQpSolver<2, kLookaheadStageSize, kMaxHorizon> solver_;
  Eigen::VectorXd z_;
};

/// Condensed sub-QP (CondensedQpBuilder) solved by the dense active set.
class CondensedSubQp final : public SubQp {
 public:
  CondensedSubQp(const NmpcFormulation& f, const QpSettings& settings)
      : builder_(f), qp_(f.reduced_variables(), 0, 0), solution_(qp_.n, 0, 0), solver_(qp_.n), settings_(settings) {}
  QpStatus solve(const NmpcFormulation& f, const Eigen::VectorXd& v, Eigen::VectorXd& v_next,
                 int max_iterations) noexcept override {
    builder_.fill(f, v, qp_);
    if (!qp_.H.allFinite() || !qp_.g.allFinite()) {
      solution_.iterations = 0;
      return QpStatus::kFailed;
    }
    settings_.max_iterations = max_iterations;
    settings_.deadline = deadline_;
    const QpStatus qs = solver_.solve(qp_, solution_, settings_);
    if (usable(qs)) f.expand(solution_.x, v, v_next);
    return qs;
  }
  int iterations() const noexcept override { return solution_.iterations; }
  void cold_start() noexcept override { solution_.valid = false; }
  void reset() noexcept override {
    solution_.valid = false;
    solver_.reset();
  }

 private:
  CondensedQpBuilder builder_;
  DenseQp qp_;
  QpSolution solution_;
  BoxQpSolver solver_;
  QpSettings settings_;
};

/// Full (multiple-shooting) sub-QP solved by ProxQP. The cost Hessian is constant: it is written
/// once and ProxQP re-reads it only after a reset.
class FullSubQp final : public SubQp {
 public:
  FullSubQp(const NmpcFormulation& f, const QpSettings& settings)
      : qp_(f.variables(), f.equalities(), 0), solution_(qp_.n, qp_.n_eq, 0), solver_(qp_.n, qp_.n_eq, 0),
        settings_(settings) {
    f.fill_cost(qp_);
  }
  QpStatus solve(const NmpcFormulation& f, const Eigen::VectorXd& v, Eigen::VectorXd& v_next,
                 int max_iterations) noexcept override {
    f.fill_bounds(qp_);
    f.fill_equalities(v, qp_);
    if (f.offset_weights_vary()) f.fill_offset_cost(qp_);  // the delta b weights of this call
    if (f.terminal_weight() > 0.0 || f.chain_capture_on()) f.fill_terminal_cost(v, qp_);  // the Hessian changes only with the active side
    if (!qp_.A.allFinite() || !qp_.b.allFinite()) {
      solution_.iterations = 0;
      return QpStatus::kFailed;
    }
    solution_.x = v;
    settings_.max_iterations = max_iterations;
    const QpStatus qs = solver_.solve(qp_, solution_, settings_);
    qp_.hessian_changed = false;
    if (qs == QpStatus::kSolved || qs == QpStatus::kIterationCap) v_next = solution_.x;
    return qs;
  }
  int iterations() const noexcept override { return solution_.iterations; }
  void cold_start() noexcept override { solution_.valid = false; }
  void reset() noexcept override {
    solution_.valid = false;
    solver_.reset();
    qp_.hessian_changed = true;
  }

 private:
  DenseQp qp_;
  QpSolution solution_;
  ProxQpBackend solver_;
  QpSettings settings_;
};

}  // namespace

std::unique_ptr<SubQp> make_sub_qp(QpBackend backend, const NmpcFormulation& f, const QpSettings& settings) {
  switch (backend) {
    case QpBackend::kRiccati:
      if (f.lookahead() > 0) return std::make_unique<LookaheadRiccatiSubQp>(f);
      return std::make_unique<RiccatiSubQp>(f);
    case QpBackend::kActiveSet: return std::make_unique<CondensedSubQp>(f, settings);
    case QpBackend::kProxQp: return std::make_unique<FullSubQp>(f, settings);
  }
  throw std::invalid_argument("controller.qp_backend: unknown backend");
}

}  // namespace dcmpc
