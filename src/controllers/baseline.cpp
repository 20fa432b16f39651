#include "dcmpc/controllers/baseline.hpp"

#include "dcmpc/controllers/zmp_range.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace dcmpc {

namespace {
// Variables of the reduced (delta_b eliminated) QP.
enum : int { kUx = 0, kUy = 1, kTau = 2, kRoll = 3, kPitch = 4, kN = 5 };
}  // namespace

std::string validate(const BaselineParameters& p) {
  NmpcParameters n;  // reuse the NMPC's checks for the shared fields
  n.weights = p.weights;
  n.limits = p.limits;
  n.omega = p.omega;
  n.cmp_per_hip_accel = p.cmp_per_hip_accel;
  std::string m = validate(n);
  std::ostringstream s;
  if (!m.empty()) return m;
  if (!(p.ankle_gain >= 0.0 && p.ankle_gain <= 100.0)) s << "controller.ankle_gain: must be in [0, 100], got " << p.ankle_gain;
  else if (!(p.return_kp >= 0.0 && p.return_kp <= 1e4)) s << "controller.return_kp: must be in [0, 1e4], got " << p.return_kp;
  else if (!(p.return_kd >= 0.0 && p.return_kd <= 1e3)) s << "controller.return_kd: must be in [0, 1e3], got " << p.return_kd;
  else if (p.max_qp_iterations < 1 || p.max_qp_iterations > 100000)
    s << "controller.max_qp_iterations: must be in [1, 100000], got " << p.max_qp_iterations;
  return s.str();
}

namespace {
const BaselineParameters& checked(const BaselineParameters& p) {
  const std::string m = validate(p);
  if (!m.empty()) throw std::invalid_argument(m);
  return p;
}
}  // namespace

BaselineController::BaselineController(const BaselineParameters& p)
    : p_(checked(p)), qp_(kN, 0, 0), solution_(kN, 0, 0), solver_(kN) {
  settings_.max_iterations = p_.max_qp_iterations;
}

void BaselineController::set_solver_fault(SolverFault fault) noexcept {
  fault_ = fault;
  settings_.max_iterations = fault == SolverFault::kIterationCap ? 1 : p_.max_qp_iterations;
}

void BaselineController::reset() noexcept {
  solver_.reset();
  phase_ = -1;
  tau_prev_ = 0.0;
  residual_.setZero();
}

Status BaselineController::compute(const ControllerInput& in, ControllerOutput& out) noexcept {
  out = ControllerOutput{};
  const NmpcLimits& L = p_.limits;
  const double w = p_.omega;
  if (!validate_input(in).ok()) {  // zero command, next step held
    out.status = Status::kInvalidInput;
    const Vec2& prev = in.previous_step_position_change;
    if (std::isfinite(prev.x()) && std::isfinite(prev.y()) && in.step_adjustable)
      out.step_position_change = prev.cwiseMax(-L.step_position_change_max).cwiseMin(L.step_position_change_max);
    return out.status;
  }
  const double T_ref = in.step_duration_ref;
  const double tau_ref = std::exp(w * T_ref);
  if (in.phase != phase_) {  // new step: the previous step time is the nominal one
    phase_ = in.phase;
    tau_prev_ = tau_ref;
  } else {
    tau_prev_ = std::exp(w * (T_ref + in.previous_step_time_change));
  }

  // ---- stage 1: ankle first ----
  AnkleParameters ap;
  ap.omega = w;
  ap.law = p_.ankle_law == BaselineAnkleLaw::kProportional ? AnkleLaw::kProportional : AnkleLaw::kDeadbeat;
  ap.gain = p_.ankle_gain;
  ControllerInput ain = in;
  if (p_.ankle_law == BaselineAnkleLaw::kDeadbeatPrev) ain.step_duration_ref = std::log(tau_prev_) / w;
  const Vec2 raw = ankle_zmp_offset(ap, ain);
  // the range of this tick: double support the support region, single support foot and region
  Vec2 zlo, zhi;
  control_zmp_range(in, L.zmp_offset_max, false, zlo, zhi);
  const Vec2 pc = raw.cwiseMax(zlo).cwiseMin(zhi);

  // ---- stage 2: the single-step QP ----
  const double a = std::exp(-w * in.time_in_phase);
  const Vec2 r = in.dcm_ref - in.support_foot;
  const Vec2 k(p_.cmp_per_hip_accel[1], p_.cmp_per_hip_accel[0]);  // x: pitch, y: roll
  // hip_ret and the total-acceleration interval (the loop adds the return PD to our command)
  const Vec2 ret = -p_.return_kp * in.torso_angle - p_.return_kd * in.torso_velocity;
  Vec2 cmd_lo, cmd_hi;  // this tick's hip command interval (the torso's interval minus ret)
  hip_command_interval(in, p_.return_kp, p_.return_kd, cmd_lo, cmd_hi);
  const Vec2 hip_lo = (cmd_lo + ret).cwiseMax(-L.hip_accel_max);
  const Vec2 hip_hi = (cmd_hi + ret).cwiseMin(L.hip_accel_max).cwiseMax(hip_lo);
  // db_a = f_a + gt_a tau + gh_a hip_a - du_a  (affine), from the relation above
  double f[2], gt[2], gh[2];
  for (int ax = 0; ax < 2; ++ax) {
    f[ax] = -r[ax] * a * tau_ref + pc[ax];
    gt[ax] = a * (r[ax] + in.dcm_error[ax] - pc[ax]);
    gh[ax] = k[ax] * (1.0 - a * tau_prev_);
  }
  const int hip_idx[2] = {kPitch, kRoll};
  const NmpcWeights& W = p_.weights;
  const double w_tau = W.step_time / ((w * tau_ref) * (w * tau_ref));
  qp_.H.setZero();
  qp_.g.setZero();
  // (tau - tau_ref)^2 w_tau, (hip - ret)^2 w_hip, du^2 w_du, db^2 w_db, all times 2 (1/2 x'Hx)
  qp_.H(kTau, kTau) += 2.0 * w_tau;
  qp_.g[kTau] += -2.0 * w_tau * tau_ref;
  qp_.H(kRoll, kRoll) += 2.0 * W.hip[0];
  qp_.g[kRoll] += -2.0 * W.hip[0] * ret[0];
  qp_.H(kPitch, kPitch) += 2.0 * W.hip[1];
  qp_.g[kPitch] += -2.0 * W.hip[1] * ret[1];
  for (int ax = 0; ax < 2; ++ax) {
    const int u = ax == 0 ? kUx : kUy, h = hip_idx[ax];
    const double wb = W.dcm_offset[ax];
    qp_.H(u, u) += 2.0 * W.step_position[ax];
    // db row rho = (-1 on du, gt on tau, gh on hip), constant f
    const int idx[3] = {u, kTau, h};
    const double rho[3] = {-1.0, gt[ax], gh[ax]};
    for (int i = 0; i < 3; ++i) {
      qp_.g[idx[i]] += 2.0 * wb * rho[i] * f[ax];
      for (int j = 0; j < 3; ++j) qp_.H(idx[i], idx[j]) += 2.0 * wb * rho[i] * rho[j];
    }
  }
  // bounds (same limits as the NMPC preset in use)
  const double tick = in.control_period;
  for (int ax = 0; ax < 2; ++ax) {
    const int u = ax == 0 ? kUx : kUy;
    // the step range within the loop's interval (the minimum lateral foot distance; contains 0)
    const double range_lo = std::max(-L.step_position_change_max[ax], in.step_position_change_min[ax]);
    const double range_hi = std::min(L.step_position_change_max[ax], in.step_position_change_max[ax]);
    double lo = range_lo, hi = range_hi;
    const double prev = in.previous_step_position_change[ax];
    lo = std::max(lo, prev - L.foot_speed_max[ax] * tick);
    hi = std::min(hi, prev + L.foot_speed_max[ax] * tick);
    if (lo > hi) lo = hi = std::clamp(prev, range_lo, range_hi);
    if (!in.step_adjustable) lo = hi = 0.0;
    qp_.lb[u] = lo;
    qp_.ub[u] = hi;
  }
  const bool last = in.phase_count > 0 && in.phase >= in.phase_count - 1;
  double tlo = std::exp(w * std::max(T_ref + L.step_time_change_min, in.time_in_phase));
  double thi = std::exp(w * (T_ref + L.step_time_change_max));
  if (last) tlo = thi = tau_ref;
  tlo = std::min(tlo, thi);
  qp_.lb[kTau] = tlo;
  qp_.ub[kTau] = thi;
  qp_.lb[kRoll] = hip_lo[0];
  qp_.ub[kRoll] = hip_hi[0];
  qp_.lb[kPitch] = hip_lo[1];
  qp_.ub[kPitch] = hip_hi[1];
  qp_.hessian_changed = true;

  QpStatus qs = solver_.solve(qp_, solution_, settings_);
  if (fault_ == SolverFault::kQpFailure) qs = QpStatus::kFailed;
  out.zmp_offset = pc;
  out.unsaturated_zmp_offset = raw;  // stage-1 control ZMP before saturation (saturated: zmp_offset)
  out.qp_iterations = solution_.iterations;
  out.sqp_iterations = 1;
  if (qs != QpStatus::kSolved && qs != QpStatus::kIterationCap) {
    // fall back to the feasible nominal step (reactive_planners): ankle only, next step held
    out.status = Status::kQpFailure;
    out.step_position_change = in.step_adjustable ? Vec2(std::clamp(in.previous_step_position_change.x(), qp_.lb[kUx], qp_.ub[kUx]),
                                                         std::clamp(in.previous_step_position_change.y(), qp_.lb[kUy], qp_.ub[kUy]))
                                                  : Vec2::Zero();
    return out.status;
  }
  const Eigen::VectorXd& y = solution_.x;
  out.step_position_change = Vec2(y[kUx], y[kUy]);
  const double T = std::log(std::clamp(y[kTau], tlo, thi)) / w;
  out.step_time_change = last ? 0.0 : T - T_ref;
  const Vec2 hip_total(y[kRoll], y[kPitch]);
  out.hip_acceleration = (hip_total - ret).cwiseMax(cmd_lo).cwiseMin(cmd_hi);
  for (int ax = 0; ax < 2; ++ax) {
    const int u = ax == 0 ? kUx : kUy, h = hip_idx[ax];
    out.dcm_offset_change[ax] = f[ax] + gt[ax] * y[kTau] + gh[ax] * y[h] - y[u];
    // residual of the relation (should be round-off): du + db - (r a (tau - tau_ref) + (xi - pc) a tau + pc + k hip (1 - a tau_prev))
    residual_[ax] = y[u] + out.dcm_offset_change[ax] -
                    (r[ax] * a * (y[kTau] - tau_ref) + (in.dcm_error[ax] - pc[ax]) * a * y[kTau] + pc[ax] +
                     k[ax] * y[h] * (1.0 - a * tau_prev_));
  }
  out.planned_step_duration = T;
  out.step_time_factor = y[kTau];
  out.status = qs == QpStatus::kSolved ? Status::kOk : Status::kIterationCap;
  return out.status;
}

void BaselineController::hip_interval(const ControllerInput& in, Vec2& lo, Vec2& hi) const noexcept {
  hip_command_interval(in, p_.return_kp, p_.return_kd, lo, hi);
}

}  // namespace dcmpc
