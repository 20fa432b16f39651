#pragma once
// One SQP iteration's sub-QP, behind one face for the three QP backends of the NMPC
// (nmpc_controller.hpp, QpBackend). Each backend owns exactly the memory it needs (its QP, its
// workspace, its warm start), allocated at construction. Private to the controller.
#include "dcmpc/controllers/nmpc/formulation.hpp"
#include "dcmpc/controllers/nmpc/nmpc_controller.hpp"
#include "dcmpc/solvers/qp.hpp"

#include <Eigen/Core>
#include <memory>

namespace dcmpc {

class SubQp {
 public:
  virtual ~SubQp() = default;
  /// Builds the sub-QP of `f` linearised at the iterate v and solves it (at most max_iterations
  /// QP iterations); the new iterate, in the full layout, goes to v_next (also on kIterationCap
  /// and kTimeLimit: the last feasible QP iterate). Never allocates (except inside proxsuite).
  virtual QpStatus solve(const NmpcFormulation& f, const Eigen::VectorXd& v, Eigen::VectorXd& v_next,
                         int max_iterations) noexcept = 0;
  /// Real-time iteration split of the first sub-QP of a call: prepare() does what does not
  /// depend on xi_0 (f.initial_error()), solve_prepared() the rest with f's xi_0 at that time;
  /// together the same as solve() (default: prepare nothing, solve everything in solve_prepared).
  virtual QpStatus prepare(const NmpcFormulation& f, const Eigen::VectorXd& v) noexcept {
    (void)f;
    (void)v;
    return QpStatus::kSolved;
  }
  virtual QpStatus solve_prepared(const NmpcFormulation& f, const Eigen::VectorXd& v, Eigen::VectorXd& v_next,
                                  int max_iterations) noexcept {
    return solve(f, v, v_next, max_iterations);
  }
  /// QP iterations of the last solve.
  virtual int iterations() const noexcept = 0;
  /// The last solve reached its iteration budget and the fallback answered (riccati backend).
  virtual bool answered_by_fallback() const noexcept { return false; }
  /// Interior-point iterations of the fallback (riccati backend, docs/solver.md; 0 = off).
  virtual void set_fallback_iterations(int k) noexcept { (void)k; }
  /// The SQP starts from scratch (cold start): the QP's warm-start point is no longer valid.
  virtual void cold_start() noexcept {}
  /// Stage `stage` has just moved into the phase stage `stage + 1` was in at the previous call:
  /// a backend with a per-stage working set may copy it from there.
  virtual void stage_entered_next_phase(int stage) noexcept { (void)stage; }
  /// Forget all warm-start data.
  virtual void reset() noexcept = 0;
  /// The wall-clock deadline the active-set backends check once per QP iteration after the
  /// first (null: none; ProxQP never checks it). The pointee must outlive the sub-QP; its `at`
  /// may change between solves.
  void set_deadline(const Deadline* deadline) noexcept { deadline_ = deadline; }
  /// Diagnostics (NmpcController::set_sub_qp_observer): riccati backend only.
  void set_observer(NmpcController::SubQpObserver observer, void* context) noexcept {
    observer_ = observer;
    observer_context_ = context;
  }

 protected:
  const Deadline* deadline_ = nullptr;
  NmpcController::SubQpObserver observer_ = nullptr;
  void* observer_context_ = nullptr;
};

/// The backend's sub-QP for `f`. Throws std::invalid_argument on an unknown backend.
std::unique_ptr<SubQp> make_sub_qp(QpBackend backend, const NmpcFormulation& f, const QpSettings& settings);

}  // namespace dcmpc
