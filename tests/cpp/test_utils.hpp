#pragma once
// Shared helpers of the C++ tests (walking loop, baseline, NMPC, QP solvers): parameters matched
// to the robot, pushes, random problems, walks with a recorder, log access. Header-only, no
// allocation counter (the including test decides).
#include "dcmpc/controllers/controller.hpp"
#include "dcmpc/controllers/nmpc/formulation.hpp"
#include "dcmpc/controllers/nmpc/nmpc_controller.hpp"
#include "dcmpc/controllers/nmpc/nmpc_parameters.hpp"
#include "dcmpc/model/robot.hpp"
#include "dcmpc/simulation/recording_controller.hpp"
#include "dcmpc/simulation/walking_loop.hpp"
#include "dcmpc/solvers/qp.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <ostream>
#include <random>
#include <string>
#include <vector>

namespace dcmpc {

// gtest printers (statuses by name in failure messages).
inline void PrintTo(QpStatus s, std::ostream* os) { *os << to_string(s); }
inline void PrintTo(Status s, std::ostream* os) { *os << to_string(s); }

namespace test {

/// NMPC parameters whose model constants match the robot (omega, J/(m g), half foot size).
inline NmpcParameters nmpc_for(const RobotParameters& robot, NmpcParameters p = NmpcParameters{}) {
  p.omega = robot.omega();
  p.cmp_per_hip_accel = Vec2(robot.cmp_per_roll_accel(), robot.cmp_per_pitch_accel());
  p.limits.zmp_offset_max = Vec2(0.5 * robot.foot_length, 0.5 * robot.foot_width);
  return p;
}

inline NmpcParameters reference_for(const RobotParameters& robot) {
  return nmpc_for(robot, NmpcParameters::reference_defaults());
}

inline PushParameters push(double fx, double fy, int step = 2, double time_in_phase = 0.0, double duration = 0.05) {
  PushParameters p;
  p.force = Vec2(fx, fy);
  p.step = step;
  p.time_in_phase = time_in_phase;
  p.duration = duration;
  return p;
}

/// Column of a log channel (fails the test if the channel does not exist).
inline std::vector<double> channel(const SignalLog& log, const std::string& name) {
  const int c = log.index(name);
  EXPECT_GE(c, 0) << "no log channel " << name;
  std::vector<double> v;
  if (c < 0) return v;
  v.reserve(static_cast<size_t>(log.rows()));
  for (long k = 0; k < log.rows(); ++k) v.push_back(log.data()[k * log.channel_count() + c]);
  return v;
}

/// The command channels compared between runs (controller outputs as logged).
inline const std::vector<std::string>& command_channels() {
  static const std::vector<std::string> names = {
      "zmp_offset_x",           "zmp_offset_y",           "hip_accel_cmd_roll", "hip_accel_cmd_pitch",
      "step_position_change_x", "step_position_change_y", "step_time_change",   "dcm_offset_change_x",
      "dcm_offset_change_y"};
  return names;
}

/// A walk with an NMPC wrapped in a RecordingController (records every controller call).
struct RecordedWalk {
  RecordedWalk(const RobotParameters& robot, const GaitParameters& gait, std::vector<PushParameters> pushes,
               const NmpcParameters& p, QpBackend backend = QpBackend::kRiccati, int capacity = 12000)
      : nmpc(p, backend), recorder(nmpc, capacity), sim(robot, gait, std::move(pushes), LoopSettings{}, recorder) {}
  const SimulationSummary& run() { return sim.run(); }
  NmpcController nmpc;
  RecordingController recorder;
  WalkingSimulation sim;
};

/// Inputs of a recording with the horizon pointer restored to the record's copy.
inline std::vector<ControllerInput> replay_inputs(const std::vector<RecordedProblem>& records) {
  std::vector<ControllerInput> in;
  in.reserve(records.size());
  for (const auto& r : records) {
    in.push_back(r.input);
    in.back().horizon = r.has_horizon ? &r.horizon : nullptr;
  }
  return in;
}

inline double max_abs_diff(const std::vector<double>& a, const std::vector<double>& b) {
  double m = 0.0;
  const size_t n = std::min(a.size(), b.size());
  for (size_t k = 0; k < n; ++k) m = std::max(m, std::abs(a[k] - b[k]));
  if (a.size() != b.size()) m = std::max(m, 1e300);
  return m;
}

/// Max |a - b| over the common prefix (e.g. up to the fall of the shorter run).
inline double max_abs_diff_prefix(const std::vector<double>& a, const std::vector<double>& b) {
  double m = 0.0;
  const size_t n = std::min(a.size(), b.size());
  for (size_t k = 0; k < n; ++k) m = std::max(m, std::abs(a[k] - b[k]));
  return m;
}

inline bool finite(const Vec2& v) { return std::isfinite(v.x()) && std::isfinite(v.y()); }
inline bool finite(const ControllerOutput& o) {
  return finite(o.zmp_offset) && finite(o.hip_acceleration) && finite(o.step_position_change) &&
         std::isfinite(o.step_time_change) && finite(o.dcm_offset_change);
}

/// A random, valid single-support controller input with a horizon of H stages that may cross
/// into the next phase(s); `u` is the support foot of the current phase.
struct RandomProblem {
  ControllerInput in;
  HorizonReference horizon;
  RandomProblem() = default;
  // copies keep in.horizon pointing at their own horizon
  RandomProblem(const RandomProblem& o) : in(o.in), horizon(o.horizon) { rebind(o); }
  RandomProblem& operator=(const RandomProblem& o) {
    in = o.in;
    horizon = o.horizon;
    rebind(o);
    return *this;
  }

 private:
  void rebind(const RandomProblem& o) {
    if (o.in.horizon == &o.horizon) in.horizon = &horizon;
  }
};

inline RandomProblem random_problem(std::mt19937& rng, int H, double stage_time, int phase_count = 11) {
  std::uniform_real_distribution<double> U(-1.0, 1.0), P(0.0, 1.0);
  RandomProblem r;
  ControllerInput& in = r.in;
  in.phase_count = phase_count;
  in.phase = 2 + static_cast<int>(P(rng) * (phase_count - 4));  // single support 2..phase_count-3
  in.double_support = false;
  in.step_adjustable = true;
  in.step_duration_ref = 0.5 + 0.4 * P(rng);
  in.time_in_phase = 0.95 * in.step_duration_ref * P(rng);
  in.time = 0.7 * in.phase + in.time_in_phase;
  in.control_period = 0.001;
  const double side = (in.phase % 2 == 0) ? 1.0 : -1.0;
  in.support_foot = Vec2(0.15 * (in.phase - 1) + 0.5 * U(rng), side * 0.11 + 0.3 * U(rng));
  in.next_foothold = in.support_foot + Vec2(0.15, -side * 0.22);
  in.dcm_ref = in.support_foot + Vec2(0.05 * U(rng), 0.05 * U(rng));
  in.dcm_error = Vec2(0.05 * U(rng), 0.05 * U(rng));
  in.dcm = in.dcm_ref + in.dcm_error;
  in.zmp_offset_min = Vec2(-0.09, -0.065);
  in.zmp_offset_max = Vec2(0.09, 0.065);
  in.hip_accel_min = Vec2::Constant(-17.0);
  in.hip_accel_max = Vec2::Constant(17.0);
  in.previous_step_position_change = Vec2(0.05 * U(rng), 0.05 * U(rng));
  HorizonReference& h = r.horizon;
  h.length = H;
  h.stage_time = stage_time;
  int phase = in.phase;
  double tau = in.time_in_phase, T = in.step_duration_ref;
  Vec2 foot = in.support_foot, dcm = in.dcm_ref;
  for (int i = 0; i < H; ++i) {
    if (i > 0) {
      tau += stage_time;
      while (tau >= T && phase < phase_count - 1) {
        tau -= T;
        ++phase;
        foot = foot + Vec2(0.15, (phase % 2 == 0 ? 1.0 : -1.0) * 0.22);
        T = 0.7;
      }
      dcm = foot + Vec2(0.05 * U(rng), 0.05 * U(rng));
    }
    h.phase[static_cast<size_t>(i)] = phase;
    h.time_in_phase[static_cast<size_t>(i)] = tau;
    h.step_duration[static_cast<size_t>(i)] = T;
    h.foothold[static_cast<size_t>(i)] = foot;
    h.dcm[static_cast<size_t>(i)] = dcm;
  }
  // the phase table (multi-step lookahead) from the first stage's phase on, by the same foothold rule
  Vec2 table_foot = h.foothold[0];
  for (int k = 0; k < kMaxPhaseTable && h.phase[0] + k < phase_count; ++k) {
    const int q = h.phase[0] + k;
    if (k > 0) table_foot = table_foot + Vec2(0.15, (q % 2 == 0 ? 1.0 : -1.0) * 0.22);
    h.phase_foothold[static_cast<size_t>(k)] = table_foot;
    h.phase_duration[static_cast<size_t>(k)] = k == 0 ? h.step_duration[0] : 0.7;
    h.phase_table_length = k + 1;
  }
  in.horizon = &r.horizon;
  return r;
}

/// A deterministic input of a straight walk (stride 0.15 m, footholds +-0.11 m, phases of
/// duration T; phase 0 and the last phase are double support at the centre line), `t_s` into
/// `phase`, with a horizon of H stages following the nominal phase sequence; every position is
/// offset by `origin`.
inline RandomProblem walk_problem(int phase, double t_s, int H, double stage_time, int phase_count = 11,
                                  const Vec2& origin = Vec2::Zero(), double T = 0.7) {
  auto foot = [&](int p) {
    const bool dbl = p == 0 || p == phase_count - 1;
    return Vec2(origin.x() + 0.15 * p, origin.y() + (dbl ? 0.0 : (p % 2 ? -0.11 : 0.11)));
  };
  auto dcm_ref = [&](int p, double tau) {
    const Vec2 u = foot(p);
    return Vec2(u.x() + 0.02 + 0.05 * tau, u.y() - 0.2 * (u.y() - origin.y()) * (1.0 - tau));
  };
  RandomProblem r;
  ControllerInput& in = r.in;
  in.phase_count = phase_count;
  in.phase = phase;
  in.double_support = phase == 0 || phase == phase_count - 1;
  in.step_adjustable = phase >= 1 && phase < phase_count - 1;
  in.time_in_phase = t_s;
  in.step_duration_ref = T;
  in.time = T * phase + t_s;
  in.control_period = 0.001;
  in.support_foot = foot(phase);
  in.next_foothold = foot(phase + 1);
  in.dcm_ref = dcm_ref(phase, t_s);
  in.dcm_error = Vec2(0.03, -0.02);
  in.dcm = in.dcm_ref + in.dcm_error;
  in.zmp_offset_min = Vec2(-0.09, -0.065);
  in.zmp_offset_max = Vec2(0.09, 0.065);
  in.previous_step_position_change = Vec2(0.01, -0.005);
  HorizonReference& h = r.horizon;
  h.length = H;
  h.stage_time = stage_time;
  int p = phase;
  double tau = t_s;
  for (int i = 0; i < H; ++i) {
    if (i > 0) {
      tau += stage_time;
      if (tau + 1e-12 >= T && p < phase_count - 1) {
        tau = std::max(tau - T, 0.0);
        ++p;
      }
    }
    h.phase[static_cast<size_t>(i)] = p;
    h.time_in_phase[static_cast<size_t>(i)] = tau;
    h.step_duration[static_cast<size_t>(i)] = T;
    h.foothold[static_cast<size_t>(i)] = foot(p);
    h.dcm[static_cast<size_t>(i)] = dcm_ref(p, tau);
  }
  for (int k = 0; k < kMaxPhaseTable && h.phase[0] + k < phase_count; ++k) {  // the phase table
    h.phase_foothold[static_cast<size_t>(k)] = foot(h.phase[0] + k);
    h.phase_duration[static_cast<size_t>(k)] = T;
    h.phase_table_length = k + 1;
  }
  in.horizon = &r.horizon;
  return r;
}

/// random_point() extended to f's full layout: the later steps' entries of the multi-step lookahead
/// (delta u, delta T within reach, delta b) drawn after the stage entries.
inline Eigen::VectorXd random_point_lookahead(std::mt19937& rng, const NmpcFormulation& f, double scale = 1.0);

/// A random linearisation point of the full layout (states, inputs, delta_T within reach).
inline Eigen::VectorXd random_point(std::mt19937& rng, int H, double scale = 1.0) {
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  Eigen::VectorXd v(nmpc::kStageSize * H);
  for (int i = 0; i < H; ++i) {
    const int o = nmpc::kStageSize * i;
    v[o + nmpc::kStateX] = 0.05 * scale * U(rng);
    v[o + nmpc::kStateY] = 0.05 * scale * U(rng);
    v[o + nmpc::kZmpX] = 0.09 * scale * U(rng);
    v[o + nmpc::kZmpY] = 0.065 * scale * U(rng);
    v[o + nmpc::kStepX] = 0.3 * scale * U(rng);
    v[o + nmpc::kStepY] = 0.2 * scale * U(rng);
    v[o + nmpc::kOffsetX] = 0.05 * scale * U(rng);
    v[o + nmpc::kOffsetY] = 0.05 * scale * U(rng);
    v[o + nmpc::kTime] = 0.1 * scale * (U(rng) - 1.0);  // [-0.2, 0]
    v[o + nmpc::kHipRoll] = 15.0 * scale * U(rng);
    v[o + nmpc::kHipPitch] = 15.0 * scale * U(rng);
  }
  return v;
}

inline Eigen::VectorXd random_point_lookahead(std::mt19937& rng, const NmpcFormulation& f, double scale) {
  const int H = f.horizon();
  Eigen::VectorXd v = Eigen::VectorXd::Zero(f.variables());
  v.head(nmpc::kStageSize * H) = random_point(rng, H, scale);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  for (int i = 0; i < H; ++i)
    for (int j = 0; j < f.lookahead(); ++j) {
      v[f.lookahead_index(i, j, nmpc::kLStepX)] = 0.3 * scale * U(rng);
      v[f.lookahead_index(i, j, nmpc::kLStepY)] = 0.2 * scale * U(rng);
      v[f.lookahead_index(i, j, nmpc::kLTime)] = 0.1 * scale * (U(rng) - 1.0);
      v[f.lookahead_index(i, j, nmpc::kLOffsetX)] = 0.05 * scale * U(rng);
      v[f.lookahead_index(i, j, nmpc::kLOffsetY)] = 0.05 * scale * U(rng);
    }
  return v;
}

/// Random strictly convex box QP: H = M M' / n + eps I (condition number up to ~1e6), some fixed
/// variables (lb == ub), some (practically) unbounded ones.
inline void random_box_qp(std::mt19937& rng, DenseQp& qp, double fixed_fraction = 0.1, double free_fraction = 0.15,
                          double unbounded = 1e20) {
  std::uniform_real_distribution<double> U(-1.0, 1.0), P(0.0, 1.0);
  const int n = qp.n;
  Eigen::MatrixXd M(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) M(i, j) = U(rng);
  const double eps = std::pow(10.0, -3.0 * P(rng));
  qp.H = M * M.transpose() / n + eps * Eigen::MatrixXd::Identity(n, n);
  for (int i = 0; i < n; ++i) qp.g[i] = 3.0 * U(rng);
  for (int i = 0; i < n; ++i) {
    const double c = 0.5 * U(rng), w = 0.05 + P(rng);
    const double kind = P(rng);
    if (kind < fixed_fraction) {
      qp.lb[i] = qp.ub[i] = c;
    } else if (kind < fixed_fraction + free_fraction) {
      qp.lb[i] = -unbounded;
      qp.ub[i] = P(rng) < 0.5 ? unbounded : c + w;
    } else {
      qp.lb[i] = c - w;
      qp.ub[i] = c + w;
    }
  }
  qp.hessian_changed = true;
}

/// KKT conditions of a box QP at x: returns the max violation of (feasibility, stationarity on
/// the free variables relative to the gradient scale, sign of the gradient on active bounds).
struct BoxKkt {
  double infeasibility = 0.0;      ///< max(lb - x, x - ub, 0)
  double stationarity = 0.0;       ///< max |grad_i| over strictly interior i, / scale
  double sign = 0.0;               ///< max wrong-sign gradient at an active bound, / scale
  double multiplier_mismatch = 0.0;///< max |z_box_i + grad_i| at active bounds (solver convention)
  double multiplier_sign = 0.0;    ///< lower: z_box <= 0, upper: z_box >= 0 (solver convention)
};

inline BoxKkt box_kkt(const DenseQp& qp, const Eigen::VectorXd& x, const Eigen::VectorXd* z_box = nullptr) {
  BoxKkt k;
  const Eigen::VectorXd grad = qp.H * x + qp.g;
  const double scale = 1.0 + qp.g.cwiseAbs().maxCoeff() + (qp.H * x).cwiseAbs().maxCoeff();
  for (int i = 0; i < qp.n; ++i) {
    k.infeasibility = std::max({k.infeasibility, qp.lb[i] - x[i], x[i] - qp.ub[i]});
    if (qp.lb[i] == qp.ub[i]) continue;  // fixed: any multiplier
    const bool at_lb = x[i] <= qp.lb[i], at_ub = x[i] >= qp.ub[i];
    if (!at_lb && !at_ub) {
      k.stationarity = std::max(k.stationarity, std::abs(grad[i]) / scale);
    } else if (at_lb) {
      k.sign = std::max(k.sign, -grad[i] / scale);
      if (z_box) {
        k.multiplier_mismatch = std::max(k.multiplier_mismatch, std::abs((*z_box)[i] + grad[i]) / scale);
        k.multiplier_sign = std::max(k.multiplier_sign, (*z_box)[i] / scale);
      }
    } else {
      k.sign = std::max(k.sign, grad[i] / scale);
      if (z_box) {
        k.multiplier_mismatch = std::max(k.multiplier_mismatch, std::abs((*z_box)[i] + grad[i]) / scale);
        k.multiplier_sign = std::max(k.multiplier_sign, -(*z_box)[i] / scale);
      }
    }
  }
  return k;
}

}  // namespace test
}  // namespace dcmpc
