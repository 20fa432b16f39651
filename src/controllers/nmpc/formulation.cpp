// NmpcFormulation: the problem's constants, the end-of-step relation (paper eq. (7)) linearised
// at an iterate, the residual and cost of an iterate, and the reduced -> full layout.
#include "dcmpc/controllers/nmpc/formulation.hpp"

#include <algorithm>
#include <cmath>

namespace dcmpc {

using namespace nmpc;

namespace {

// exp(M) of a 2x2 matrix: scaling and squaring with a 16-term Taylor series (set-up only).
Eigen::Matrix2d expm2(const Eigen::Matrix2d& M) {
  int squarings = 0;
  double norm = M.cwiseAbs().rowwise().sum().maxCoeff();
  while (norm > 0.5 && squarings < 60) {
    norm *= 0.5;
    ++squarings;
  }
  const Eigen::Matrix2d A = M / std::ldexp(1.0, squarings);
  Eigen::Matrix2d term = Eigen::Matrix2d::Identity(), sum = Eigen::Matrix2d::Identity();
  for (int n = 1; n <= 16; ++n) {
    term = term * A / static_cast<double>(n);
    sum += term;
  }
  for (int k = 0; k < squarings; ++k) sum = sum * sum;
  return sum;
}

}  // namespace

NmpcFormulation::NmpcFormulation(const NmpcParameters& p)
    : p_(p), H_(std::clamp(p.horizon, 1, kMaxHorizon)),
      N_(p.variant == NmpcVariant::kConsistent ? std::clamp(p.lookahead_steps, 0, kMaxLookaheadSteps) : 0),
      lb_(Eigen::VectorXd::Zero(variables())), ub_(Eigen::VectorXd::Zero(variables())),
      scale_(Eigen::VectorXd::Ones(variables())) {
  if (p.variant == NmpcVariant::kConsistent) {
    alpha_ = std::exp(p.omega * p.stage_time);
    beta_ = alpha_ - 1.0;
  } else {
    alpha_ = 1.0 + p.omega * p.stage_time;
    beta_ = p.omega * p.stage_time;
  }
  // The loop adds the return PD theta'' = -kp theta - kd theta' to the hip command; its CMP shift is
  // predicted along the torso's free motion under that PD: (theta, theta')' = [0 1; -kp -kd] (theta, theta').
  terminal_on_ = p.variant == NmpcVariant::kConsistent && p.terminal_capture;
  adapted_ = p.variant == NmpcVariant::kConsistent && N_ == 0 ? std::clamp(p.adapted_offset, 0, 2) : 0;
  slack_options_ = N_ > 0 && (p.lookahead_slack_at_end || p.lookahead_slack_normalised);
  chain_capture_on_ = N_ > 0 && p.lookahead_capture;
  for (int i = 0; i < kMaxHorizon; ++i) {
    offset_w_[static_cast<size_t>(i)] = p.weights.dcm_offset;
    for (auto& wj : later_w_[static_cast<size_t>(i)]) wj = p.weights.dcm_offset;
  }
  capture_first_ = terminal_on_ ? std::max(H_ - std::clamp(p.terminal_capture_stages, 1, H_), 0) : H_;
  predict_return_pd_ = p.variant == NmpcVariant::kConsistent && (p.return_kp > 0.0 || p.return_kd > 0.0);
  Eigen::Matrix2d free_motion;
  free_motion << 0.0, 1.0, -p.return_kp, -p.return_kd;
  torso_free_ = expm2(free_motion * p.stage_time);
  const NmpcLimits& L = p.limits;
  auto positive_or = [](double v, double fallback) { return v > 0.0 ? v : fallback; };
  for (int i = 0; i < H_; ++i) {
    scale_[index(i, kStateX)] = scale_[index(i, kStateY)] = 0.1;
    scale_[index(i, kZmpX)] = positive_or(L.zmp_offset_max.x(), 0.1);
    scale_[index(i, kZmpY)] = positive_or(L.zmp_offset_max.y(), 0.1);
    scale_[index(i, kStepX)] = positive_or(L.step_position_change_max.x(), 0.1);
    scale_[index(i, kStepY)] = positive_or(L.step_position_change_max.y(), 0.1);
    scale_[index(i, kOffsetX)] = scale_[index(i, kOffsetY)] = 0.1;
    scale_[index(i, kTime)] = positive_or(L.step_time_change_max - L.step_time_change_min, 0.1);
    scale_[index(i, kHipRoll)] = positive_or(L.hip_accel_max[0], 1.0);
    scale_[index(i, kHipPitch)] = positive_or(L.hip_accel_max[1], 1.0);
    for (int j = 0; j < N_; ++j) {
      scale_[lookahead_index(i, j, kLStepX)] = positive_or(L.step_position_change_max.x(), 0.1);
      scale_[lookahead_index(i, j, kLStepY)] = positive_or(L.step_position_change_max.y(), 0.1);
      scale_[lookahead_index(i, j, kLTime)] = positive_or(L.step_time_change_max - L.step_time_change_min, 0.1);
      scale_[lookahead_index(i, j, kLOffsetX)] = scale_[lookahead_index(i, j, kLOffsetY)] = 0.1;
    }
  }
}

Vec2 NmpcFormulation::stage_cmp(const Eigen::VectorXd& v, int i) const {
  return Vec2(v[index(i, kZmpX)] + p_.cmp_per_hip_accel[1] * v[index(i, kHipPitch)],
              v[index(i, kZmpY)] + p_.cmp_per_hip_accel[0] * v[index(i, kHipRoll)]) +
         d_[static_cast<size_t>(i)];
}

double NmpcFormulation::stage_growth(const Eigen::VectorXd& v, int i) const {
  return E_[static_cast<size_t>(i)] * std::exp(p_.omega * v[kStageSize * i + kTime]);  // E e^{omega dT}
}

LinearisedRelation NmpcFormulation::linearise_relation(const Eigen::VectorXd& v, int i, int a) const {
  return linearise_relation(v, i, a, stage_growth(v, i));
}

LinearisedRelation NmpcFormulation::linearise_relation(const Eigen::VectorXd& v, int i, int a, double EeT) const {
  const int o = kStageSize * i;
  const double k = a == 0 ? p_.cmp_per_hip_accel[1] : p_.cmp_per_hip_accel[0];  // x: pitch, y: roll
  LinearisedRelation L;
  L.dT_bar = v[o + kTime];
  L.c_known = d_[static_cast<size_t>(i)][a];
  L.c_bar = v[o + kZmpX + a] + k * v[o + (a == 0 ? kHipPitch : kHipRoll)] + L.c_known;
  L.xi_bar = (i == 0) ? xi0_[a] : v[kStageSize * (i - 1) + kStateX + a];
  const double r = r_[static_cast<size_t>(i)][a];
  // the disturbance feedforward's shift s over h_i: -s (1 - e^{-omega h_i}) E e^{omega dT} (0 without it)
  const double ds = -dist_[static_cast<size_t>(i)][a] * dist_factor_[static_cast<size_t>(i)];
  L.rhs = r * (EeT - E_[static_cast<size_t>(i)]) + (L.xi_bar - L.c_bar + ds) * EeT + L.c_bar;
  L.gT = p_.omega * EeT * (r + L.xi_bar - L.c_bar + ds);
  if (adapted_ != 0) {  // delta b against the periodic gait's offset at T + delta T (docs/formulation.md §12)
    double value, slope;
    adapted_offset_term(i, a, L.dT_bar, value, slope);
    L.rhs -= value;
    L.gT -= slope;
  }
  L.gc = 1.0 - EeT;
  L.gx = EeT;
  return L;
}

void NmpcFormulation::adapted_offset_term(int i, int a, double dT, double& value, double& slope) const {
  value = slope = 0.0;
  const double Lw = stride_[static_cast<size_t>(i)][a];
  if (adapted_ == 0 || Lw == 0.0) return;
  const double w = p_.omega, T = T_[static_cast<size_t>(i)];
  // T' >= one stage: the step-time bounds keep T + delta T >= T + step_time_change_min > 0; the floor only
  // keeps the term finite for an iterate outside them
  const double Tp = std::max(T + dT, p_.stage_time);
  const double E0 = std::exp(w * T), Ep = std::exp(w * Tp);
  if (a == 1) {  // alternating lateral stride: b = -L_y / (1 + e^{omega T})
    value = -Lw / (1.0 + Ep) + Lw / (1.0 + E0);
    slope = Lw * w * Ep / ((1.0 + Ep) * (1.0 + Ep));
  } else if (adapted_ == 1) {  // forward, the stride kept: b = L_x / (e^{omega T} - 1)
    value = Lw / (Ep - 1.0) - Lw / (E0 - 1.0);
    slope = -Lw * w * Ep / ((Ep - 1.0) * (Ep - 1.0));
  } else {  // forward, the speed kept: stride L_x T'/T, the foothold L_x delta T / T nearer
    const double s = Lw / T;
    value = s * (Tp - T) + s * Tp / (Ep - 1.0) - Lw / (E0 - 1.0);
    slope = s * (1.0 + 1.0 / (Ep - 1.0) - Tp * w * Ep / ((Ep - 1.0) * (Ep - 1.0)));
  }
}

void NmpcFormulation::residual(const Eigen::VectorXd& v, Eigen::Ref<Eigen::VectorXd> out) const {
  for (int i = 0; i < H_; ++i) {
    const int o = kStageSize * i;
    const Vec2 c = stage_cmp(v, i);
    for (int a = 0; a < 2; ++a) {
      const double xi_i = (i == 0) ? xi0_[a] : v[kStageSize * (i - 1) + kStateX + a];
      out[4 * i + a] = v[o + kStateX + a] - alpha_ * xi_i + beta_ * (c[a] + dist_[static_cast<size_t>(i)][a]);
      out[4 * i + 2 + a] = step_in_input_axes(i, v.segment<2>(o + kStepX))[a] + v[o + kOffsetX + a] -
                           linearise_relation(v, i, a).rhs;
    }
  }
  // later steps: du^j + db^j = du^{j-1} + rho^j E^j (e^{omega dT^j} - 1) + db^{j-1} E^j e^{omega dT^j}
  for (int i = 0; i < H_; ++i)
    for (int j = 0; j < N_; ++j)
      for (int a = 0; a < 2; ++a) {
        const int row = 4 * H_ + 2 * (N_ * i + j) + a;
        const double db = v[lookahead_index(i, j, kLOffsetX + a)];
        if (!lookahead_valid(i, j)) {
          out[row] = db;
          continue;
        }
        const double du_prev = j == 0 ? step_in_input_axes(i, v.segment<2>(index(i, kStepX)))[a]
                                      : v[lookahead_index(i, j - 1, kLStepX + a)];
        const double db_prev = j == 0 ? v[index(i, kOffsetX + a)] : v[lookahead_index(i, j - 1, kLOffsetX + a)];
        const double E = lookahead_growth(i, j), rho = lookahead_offset(i, j)[a];
        const double G = E * std::exp(p_.omega * v[lookahead_index(i, j, kLTime)]);
        out[row] = v[lookahead_index(i, j, kLStepX + a)] + db - du_prev - rho * (G - E) - db_prev * G;
      }
}

void NmpcFormulation::lookahead_linearise(const Eigen::VectorXd& v, int i, int j, int a, double& G, double& gT,
                                          double& dT_bar) const {
  const double db_prev = j == 0 ? v[index(i, kOffsetX + a)] : v[lookahead_index(i, j - 1, kLOffsetX + a)];
  dT_bar = v[lookahead_index(i, j, kLTime)];
  G = lookahead_growth(i, j) * std::exp(p_.omega * dT_bar);
  gT = p_.omega * G * (lookahead_offset(i, j)[a] + db_prev);
}

int NmpcFormulation::lookahead_rows(const Eigen::VectorXd& v, int i, int a, StageRow& offset, StageRow* later) const {
  // the stage's own delta_b_{i,a} = e0 + gx xi_{i,a} + gT dT + gc (p_c + k hip) - (R du')_a
  const LinearisedRelation L = linearise_relation(v, i, a);
  const double k = a == 0 ? p_.cmp_per_hip_accel[1] : p_.cmp_per_hip_accel[0];  // x: pitch, y: roll
  offset = StageRow{};
  offset.c0 = L.rhs - L.gT * L.dT_bar - L.gc * (L.c_bar - L.c_known) - L.gx * L.xi_bar;
  offset.x[a] = L.gx;
  offset.u[kRTime] = L.gT;
  offset.u[kRZmpX + a] = L.gc;
  offset.u[a == 0 ? kRHipPitch : kRHipRoll] = L.gc * k;
  for (int b = 0; b < 2; ++b) offset.u[kRStepX + b] = -step_axis(i, a, b);
  // later step j: db^j = G db^{j-1} + du^{j-1}_a - du^j_a + gT (dT^j - dT_bar) + rho (G - E)
  int count = 0;
  const StageRow* prev = &offset;
  for (int j = 0; j < N_ && lookahead_valid(i, j); ++j) {
    double G, gT, dT_bar;
    lookahead_linearise(v, i, j, a, G, gT, dT_bar);
    StageRow& r = later[j];
    r.c0 = G * prev->c0 + lookahead_offset(i, j)[a] * (G - lookahead_growth(i, j)) - gT * dT_bar;
    r.x = G * prev->x;
    for (int q = 0; q < kLookaheadStageSize; ++q) r.u[static_cast<size_t>(q)] = G * prev->u[static_cast<size_t>(q)];
    if (j == 0)
      for (int b = 0; b < 2; ++b) r.u[kRStepX + b] += step_axis(i, a, b);
    else
      r.u[kReducedStageSize + kLookaheadReducedSize * (j - 1) + kLStepX + a] += 1.0;
    r.u[kReducedStageSize + kLookaheadReducedSize * j + kLStepX + a] -= 1.0;
    r.u[kReducedStageSize + kLookaheadReducedSize * j + kLTime] += gT;
    prev = &r;
    ++count;
  }
  return count;
}

bool NmpcFormulation::terminal_target(const Eigen::VectorXd& v, int i, int a, double& target) const {
  target = 0.0;
  if (!terminal_on_ || i < capture_first_ || i >= H_) return false;
  const double db = linearise_relation(v, i, a).rhs -
                    step_in_input_axes(i, v.segment<2>(index(i, kStepX)))[a];  // delta_b(v)
  const double b = terminal_bound_[static_cast<size_t>(i)][a];
  if (db > b) target = b;
  else if (db < -b) target = -b;
  else return false;
  return true;
}

bool NmpcFormulation::chain_capture_target(const Eigen::VectorXd& v, int i, int a, double& target, int* last) const {
  target = 0.0;
  if (!chain_capture_on_ || i < 0 || i >= H_) return false;
  const double b = chain_bound_[static_cast<size_t>(i)][a];
  if (b <= 0.0) return false;
  // the chain at v: delta b = rhs - du, then delta b^j = du^{j-1} + rho (G - E) + G delta b^{j-1} - du^j
  double du_prev = step_in_input_axes(i, v.segment<2>(index(i, kStepX)))[a];
  double db = linearise_relation(v, i, a).rhs - du_prev;
  int n = 0;
  for (; n < N_ && lookahead_valid(i, n); ++n) {
    const double E = lookahead_growth(i, n), G = E * std::exp(p_.omega * v[lookahead_index(i, n, kLTime)]);
    const double du = v[lookahead_index(i, n, kLStepX + a)];
    db = du_prev + lookahead_offset(i, n)[a] * (G - E) + G * db - du;
    du_prev = du;
  }
  if (n == 0) return false;
  if (last) *last = n - 1;
  if (db > b) target = b;
  else if (db < -b) target = -b;
  else return false;
  return true;
}

void NmpcFormulation::fill_terminal_cost(const Eigen::VectorXd& v, DenseQp& qp) const {
  // the chain-end capture condition: 2 (w + W_cap) on the chain's last delta b^n, gradient -2 W_cap s
  if (chain_capture_on_)
    for (int i = 0; i < H_; ++i)
      for (int a = 0; a < 2; ++a) {
        for (int j = 0; j < N_; ++j) {
          const int k = lookahead_index(i, j, kLOffsetX + a);
          if (qp.H(k, k) != 2.0 * later_offset_weight(i, j, a)) qp.hessian_changed = true;
          qp.H(k, k) = 2.0 * later_offset_weight(i, j, a);
          qp.g[k] = 0.0;
        }
        double s = 0.0;
        int last = 0;
        if (!chain_capture_target(v, i, a, s, &last)) continue;
        const int k = lookahead_index(i, last, kLOffsetX + a);
        qp.H(k, k) += 2.0 * p_.terminal_capture_weight;
        qp.hessian_changed = true;
        qp.g[k] = -2.0 * p_.terminal_capture_weight * s;
      }
  for (int i = capture_first_; i < H_; ++i)
  for (int a = 0; a < 2; ++a) {
    const int k = index(i, kOffsetX + a);
    double s = 0.0;
    const bool active = terminal_target(v, i, a, s);
    const double h = 2.0 * (offset_weight(i, a) + (active ? p_.terminal_capture_weight : 0.0));
    if (qp.H(k, k) != h) qp.hessian_changed = true;
    qp.H(k, k) = h;
    qp.g[k] = active ? -2.0 * p_.terminal_capture_weight * s : 0.0;
  }
}

void NmpcFormulation::fill_offset_cost(DenseQp& qp) const {
  for (int i = 0; i < H_; ++i)
    for (int a = 0; a < 2; ++a) {
      auto set = [&](int k, double w) {
        if (qp.H(k, k) != 2.0 * w) qp.hessian_changed = true;
        qp.H(k, k) = 2.0 * w;
      };
      set(index(i, kOffsetX + a), offset_weight(i, a));
      for (int j = 0; j < N_; ++j) set(lookahead_index(i, j, kLOffsetX + a), later_offset_weight(i, j, a));
    }
}

double NmpcFormulation::cost(const Eigen::VectorXd& v) const {
  const NmpcWeights& W = p_.weights;
  double J = 0.0;
  // W_cap dist(delta_b_i, [-b_cap, b_cap])^2 with the iterate's own delta_b
  for (int i = capture_first_; i < H_; ++i)
    for (int a = 0; a < 2; ++a) {
      const double db = v[index(i, kOffsetX + a)], b = terminal_bound_[static_cast<size_t>(i)][a];
      const double out = db > b ? db - b : (db < -b ? db + b : 0.0);
      J += p_.terminal_capture_weight * out * out;
    }
  // the chain-end capture condition with the iterate's own delta b^n
  if (chain_capture_on_)
    for (int i = 0; i < H_; ++i) {
      int n = 0;
      while (n < N_ && lookahead_valid(i, n)) ++n;
      if (n == 0) continue;
      for (int a = 0; a < 2; ++a) {
        const double db = v[lookahead_index(i, n - 1, kLOffsetX + a)], b = chain_bound_[static_cast<size_t>(i)][a];
        if (b <= 0.0) continue;
        const double out = db > b ? db - b : (db < -b ? db + b : 0.0);
        J += p_.terminal_capture_weight * out * out;
      }
    }
  for (int i = 0; i < H_; ++i) {
    const int o = kStageSize * i;
    const double w[kStageSize] = {W.dcm_error.x(), W.dcm_error.y(), W.zmp_offset.x(), W.zmp_offset.y(),
                                  W.step_position.x(), W.step_position.y(), W.dcm_offset.x(), W.dcm_offset.y(),
                                  W.step_time, W.hip[0], W.hip[1]};
    for (int k = 0; k < kStageSize; ++k) {
      const double wk = k == kOffsetX || k == kOffsetY ? offset_weight(i, k - kOffsetX) : w[k];
      J += wk * v[o + k] * v[o + k];
    }
    for (int j = 0; j < N_; ++j) {
      const double wl[kLookaheadSize] = {W.step_position.x(), W.step_position.y(), W.step_time,
                                         later_offset_weight(i, j, 0), later_offset_weight(i, j, 1)};
      for (int k = 0; k < kLookaheadSize; ++k) J += wl[k] * v[lookahead_index(i, j, k)] * v[lookahead_index(i, j, k)];
    }
  }
  return J;
}

void NmpcFormulation::expand(const Eigen::VectorXd& z, const Eigen::VectorXd& v, Eigen::VectorXd& out) const {
  expand_impl(z, v, out, nullptr);
}

void NmpcFormulation::expand(const Eigen::VectorXd& z, const Eigen::VectorXd& v, Eigen::VectorXd& out,
                             const StageRelations& lin) const {
  expand_impl(z, v, out, &lin);
}

void NmpcFormulation::expand_impl(const Eigen::VectorXd& z, const Eigen::VectorXd& v, Eigen::VectorXd& out,
                                  const StageRelations* lin) const {
  const Vec2 k(p_.cmp_per_hip_accel[1], p_.cmp_per_hip_accel[0]);
  Vec2 xi = xi0_;
  for (int i = 0; i < H_; ++i) {
    const int o = kStageSize * i, ou = kReducedStageSize * i;
    for (int q = 0; q < kReducedStageSize; ++q) out[o + kReducedToFull[q]] = z[ou + q];
    const Vec2 c = Vec2(z[ou + kRZmpX] + k[0] * z[ou + kRHipPitch], z[ou + kRZmpY] + k[1] * z[ou + kRHipRoll]) +
                   d_[static_cast<size_t>(i)];
    const Vec2 du = step_in_input_axes(i, z.segment<2>(ou + kRStepX));
    for (int a = 0; a < 2; ++a) {
      const LinearisedRelation L = lin ? (*lin)[static_cast<size_t>(i)][static_cast<size_t>(a)] : linearise_relation(v, i, a);
      out[o + kOffsetX + a] = L.rhs + L.gT * (z[ou + kRTime] - L.dT_bar) + L.gc * (c[a] - L.c_bar) +
                              L.gx * (xi[a] - L.xi_bar) - du[a];
    }
    xi = alpha_ * xi - beta_ * (c + dist_[static_cast<size_t>(i)]);
    out[o + kStateX] = xi.x();
    out[o + kStateY] = xi.y();
    // later steps: the chained relation linearised at v, from the new delta_b and delta_u
    for (int j = 0; j < N_; ++j) {
      for (int q = 0; q < kLookaheadReducedSize; ++q) out[lookahead_index(i, j, q)] = z[reduced_lookahead_index(i, j, q)];
      for (int a = 0; a < 2; ++a) {
        double& db = out[lookahead_index(i, j, kLOffsetX + a)];
        if (!lookahead_valid(i, j)) {
          db = 0.0;
          continue;
        }
        double G, gT, dT_bar;
        lookahead_linearise(v, i, j, a, G, gT, dT_bar);
        const double du_prev = j == 0 ? du[a] : out[lookahead_index(i, j - 1, kLStepX + a)];
        const double db_prev = j == 0 ? out[o + kOffsetX + a] : out[lookahead_index(i, j - 1, kLOffsetX + a)];
        db = G * db_prev + du_prev - out[lookahead_index(i, j, kLStepX + a)] +
             gT * (out[lookahead_index(i, j, kLTime)] - dT_bar) +
             lookahead_offset(i, j)[a] * (G - lookahead_growth(i, j));
      }
    }
  }
}

}  // namespace dcmpc
