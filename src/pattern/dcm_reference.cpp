#include "dcmpc/pattern/dcm_reference.hpp"

#include "dcmpc/pattern/zmp_window.hpp"

#include <algorithm>
#include <stdexcept>

namespace dcmpc {

HorizonReference::HorizonReference() {
  for (int j = 0; j < kMaxHorizon; ++j) {
    dcm[static_cast<size_t>(j)].setZero();
    foothold[static_cast<size_t>(j)].setZero();
  }
  for (int k = 0; k < kMaxPhaseTable; ++k) phase_foothold[static_cast<size_t>(k)].setZero();
}

DcmReferenceWindow::DcmReferenceWindow(PreviewGains gains, double omega, double tick, double integrator_scale)
    : gains_(std::move(gains)), omega_(omega), tick_(tick), integrator_scale_(integrator_scale),
      window_(gains_.preview_length() + 1, 2) {
  if (!(integrator_scale >= 0.0 && integrator_scale <= 1.0))
    throw std::invalid_argument("dcm_reference.integrator_scale: must be in [0, 1]");
}

void DcmReferenceWindow::compute(const FootstepPlan& plan, int phase, double time_in_phase,
                                 const CartTableState& now,
                                 const Vec2& frame_origin, int horizon, HorizonReference& out) {
  horizon = std::clamp(horizon, 1, kMaxHorizon);
  const double delta = gains_.sample_time;
  CartTableState s = now;
  s.integral *= integrator_scale_;
  int q = phase;
  double T = plan.duration(q);
  double tau = time_in_phase;
  const int last = plan.phase_count() - 1;
  out.length = horizon;
  out.stage_time = delta;
  for (int j = 0; j < horizon; ++j) {
    while (tau + 0.5 * tick_ > T && q < last) {  // same half-tick test as the phase-end test
      tau -= T;
      ++q;
      T = plan.duration(q);
      if (tau < 1e-6) tau = 0.0;
    }
    out.dcm[static_cast<size_t>(j)] = frame_origin + s.s.row(0).transpose() + s.s.row(1).transpose() / omega_;
    out.phase[static_cast<size_t>(j)] = q;
    out.time_in_phase[static_cast<size_t>(j)] = tau;
    out.foothold[static_cast<size_t>(j)] = plan.foothold(q);
    out.step_duration[static_cast<size_t>(j)] = T;
    out.double_support[static_cast<size_t>(j)] = q > 0 && q < last && plan.support(q) == Support::kDouble;
    fill_zmp_window(plan, q, tau, delta, tick_, frame_origin, window_);
    preview_step(gains_, window_, s);
    tau += delta;
  }
  // the phase table from the first stage's phase on (the NMPC's multi-step lookahead)
  out.phase_table_length = 0;
  for (int k = 0; k < kMaxPhaseTable && out.phase[0] + k <= last; ++k) {
    const int qk = out.phase[0] + k;
    out.phase_foothold[static_cast<size_t>(k)] = plan.foothold(qk);
    out.phase_duration[static_cast<size_t>(k)] = plan.duration(qk);
    out.phase_double_support[static_cast<size_t>(k)] = qk > 0 && qk < last && plan.support(qk) == Support::kDouble;
    out.phase_table_length = k + 1;
  }
}

}  // namespace dcmpc
