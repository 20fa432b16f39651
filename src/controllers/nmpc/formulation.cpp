#include "dcmpc/controllers/nmpc/formulation.hpp"

#include "dcmpc/controllers/zmp_range.hpp"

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
      lb_(Eigen::VectorXd::Zero(kStageSize * H_)), ub_(Eigen::VectorXd::Zero(kStageSize * H_)),
      scale_(Eigen::VectorXd::Ones(kStageSize * H_)),
      gamma_(Eigen::MatrixXd::Zero(H_ + 1, H_)), alpha_pow_(H_ + 1), row_(H_) {
  for (int a = 0; a < 2; ++a) {
    gram_[a] = Eigen::MatrixXd::Zero(H_, H_);
    cross_u_[a] = Eigen::MatrixXd::Zero(H_, H_);
    cross_t_[a] = Eigen::MatrixXd::Zero(H_, H_);
    lin_c_[a] = Eigen::VectorXd::Zero(H_);
  }
  if (p.variant == NmpcVariant::kConsistent) {
    alpha_ = std::exp(p.omega * p.stage_time);
    beta_ = alpha_ - 1.0;
  } else {
    alpha_ = 1.0 + p.omega * p.stage_time;
    beta_ = p.omega * p.stage_time;
  }
  // xi_k = alpha^k xi_0 + sum_{j<k} gamma(k, j) c_j with gamma(k, j) = -beta alpha^{k-1-j}
  alpha_pow_[0] = 1.0;
  for (int k = 1; k <= H_; ++k) alpha_pow_[k] = alpha_pow_[k - 1] * alpha_;
  for (int k = 1; k <= H_; ++k)
    for (int j = 0; j < k; ++j) gamma_(k, j) = -beta_ * alpha_pow_[k - 1 - j];
  // The loop adds the return PD theta'' = -kp theta - kd theta' to the hip command; its CMP shift is
  // predicted along the torso's free motion under that PD: (theta, theta')' = [0 1; -kp -kd] (theta, theta').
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
  L.rhs = r * (EeT - E_[static_cast<size_t>(i)]) + (L.xi_bar - L.c_bar) * EeT + L.c_bar;
  L.gT = p_.omega * EeT * (r + L.xi_bar - L.c_bar);
  L.gc = 1.0 - EeT;
  L.gx = EeT;
  return L;
}

void NmpcFormulation::set_input(const ControllerInput& in) {
  const bool consistent = p_.variant == NmpcVariant::kConsistent;
  const NmpcLimits& L = p_.limits;
  const double w = p_.omega;
  xi0_ = in.dcm_error;
  const HorizonReference* ref = in.horizon;
  const int last_phase = in.phase_count - 1;
  const double rate0 = in.tick;  // eq. (11): one control period
  // known CMP shift of the return PD per stage: columns (roll, pitch) of (theta, theta')
  Eigen::Matrix2d torso;
  torso << in.torso_angle[0], in.torso_angle[1], in.torso_velocity[0], in.torso_velocity[1];
  for (int i = 0; i < H_; ++i) {
    if (!predict_return_pd_) {
      d_[static_cast<size_t>(i)].setZero();
      continue;
    }
    const Eigen::RowVector2d pd = -p_.return_kp * torso.row(0) - p_.return_kd * torso.row(1);  // (roll, pitch)
    d_[static_cast<size_t>(i)] = Vec2(p_.cmp_per_hip_accel[1] * pd[1], p_.cmp_per_hip_accel[0] * pd[0]);
    torso = torso_free_ * torso;
  }
  for (int i = 0; i < H_; ++i) {
    const bool have = ref && i < ref->length;
    const int phase = have ? ref->phase[static_cast<size_t>(i)] : in.phase;
    const bool current = phase == in.phase;
    const double tau = have ? ref->time_in_phase[static_cast<size_t>(i)] : in.time_in_step + i * p_.stage_time;
    const double T = have ? ref->step_duration[static_cast<size_t>(i)] : in.step_duration_ref;
    const Vec2 xi_ref = have ? ref->dcm[static_cast<size_t>(i)] : in.dcm_ref;
    const Vec2 foot = have ? ref->foothold[static_cast<size_t>(i)] : in.support_foot;
    if (consistent) {
      r_[static_cast<size_t>(i)] = xi_ref - foot;
      E_[static_cast<size_t>(i)] = std::exp(w * std::max(T - tau, 0.0));
    } else {
      r_[static_cast<size_t>(i)] = xi_ref;
      E_[static_cast<size_t>(i)] = std::exp(w * (T - in.time_in_step));
    }

    // --- bounds of stage i ---
    const int o = kStageSize * i;
    lb_.segment<2>(o + kStateX).setConstant(-kFree);
    ub_.segment<2>(o + kStateX).setConstant(kFree);
    // eq. (8): control ZMP inside the foot; consistent, current phase: the range of this tick
    // (double support: the support region between the feet; single support: foot and region)
    Vec2 zlo = p_.disable_ankle ? Vec2::Zero() : Vec2(-L.zmp_offset_max);
    Vec2 zhi = p_.disable_ankle ? Vec2::Zero() : Vec2(L.zmp_offset_max);
    if (consistent && current) control_zmp_range(in, L.zmp_offset_max, p_.disable_ankle, zlo, zhi);
    lb_.segment<2>(o + kZmpX) = zlo;
    ub_.segment<2>(o + kZmpX) = zhi;
    // eqs. (9), (11), (12): step range and foot speed around delta_u_prev
    Vec2 ulo = -L.step_position_change_max, uhi = L.step_position_change_max;
    bool adjustable = !p_.disable_step_position;
    if (consistent) adjustable = adjustable && (current ? in.step_adjustable : (phase >= 1 && phase < last_phase));
    if (!adjustable) {
      ulo.setZero();
      uhi.setZero();
    } else if (!consistent || current) {
      // consistent: stage 0 one control period, stage i >= 1 i Delta (paper);
      // reference (released code): stage i gets (i+1) Delta, and stage 0 also one control period.
      const double horizon_time = consistent ? (i == 0 ? rate0 : i * p_.stage_time)
                                             : (i == 0 ? std::min(rate0, p_.stage_time) : (i + 1) * p_.stage_time);
      const Vec2 reach = L.foot_speed_max * horizon_time;
      const Vec2 prev = in.previous_step_position_change;
      ulo = ulo.cwiseMax(prev - reach);
      uhi = uhi.cwiseMin(prev + reach);
      for (int a = 0; a < 2; ++a)
        if (ulo[a] > uhi[a]) ulo[a] = uhi[a] = std::clamp(prev[a], -L.step_position_change_max[a], L.step_position_change_max[a]);
    }
    lb_.segment<2>(o + kStepX) = ulo;
    ub_.segment<2>(o + kStepX) = uhi;
    // delta_b: free (penalised only)
    lb_.segment<2>(o + kOffsetX).setConstant(-kFree);
    ub_.segment<2>(o + kOffsetX).setConstant(kFree);
    // eq. (10): step time range; consistent: the step cannot end before the stage's own time,
    // and the final phase (after which the walk ends) has no step time to change.
    double tlo = p_.disable_step_timing ? 0.0 : L.step_time_change_min;
    double thi = p_.disable_step_timing ? 0.0 : L.step_time_change_max;
    if (consistent) {
      if (phase >= last_phase) tlo = thi = 0.0;
      tlo = std::min(std::max(tlo, tau - T), thi);
    }
    lb_[o + kTime] = tlo;
    ub_[o + kTime] = thi;
    // eq. (9): hip acceleration; consistent stage 0 also within the torso's current interval
    Vec2 hlo = p_.disable_hip ? Vec2::Zero() : Vec2(-L.hip_accel_max);
    Vec2 hhi = p_.disable_hip ? Vec2::Zero() : Vec2(L.hip_accel_max);
    if (consistent && i == 0) {
      hlo = hlo.cwiseMax(in.hip_accel_min);
      hhi = hhi.cwiseMin(in.hip_accel_max);
      for (int a = 0; a < 2; ++a)  // empty intersection: the executable value nearest to the range
        if (hlo[a] > hhi[a])
          hlo[a] = hhi[a] = std::clamp(0.5 * (in.hip_accel_min[a] + in.hip_accel_max[a]),
                                       p_.disable_hip ? 0.0 : -L.hip_accel_max[a], p_.disable_hip ? 0.0 : L.hip_accel_max[a]);
    }
    lb_.segment<2>(o + kHipRoll) = hlo;
    ub_.segment<2>(o + kHipRoll) = hhi;
  }
}

void NmpcFormulation::fill_cost(DenseQp& qp) const {
  qp.H.setZero();
  qp.g.setZero();
  const NmpcWeights& W = p_.weights;
  for (int i = 0; i < H_; ++i) {
    const int o = kStageSize * i;
    const double w[kStageSize] = {W.dcm_error.x(), W.dcm_error.y(), W.zmp_offset.x(), W.zmp_offset.y(),
                                  W.step_position.x(), W.step_position.y(), W.dcm_offset.x(), W.dcm_offset.y(),
                                  W.step_time, W.hip[0], W.hip[1]};
    for (int k = 0; k < kStageSize; ++k) qp.H(o + k, o + k) = 2.0 * w[k];
  }
  qp.hessian_changed = true;
}

void NmpcFormulation::fill_bounds(DenseQp& qp) const {
  qp.lb = lb_;
  qp.ub = ub_;
}

void NmpcFormulation::fill_equalities(const Eigen::VectorXd& v, DenseQp& qp) const {
  qp.A.setZero();
  const Vec2 k(p_.cmp_per_hip_accel[1], p_.cmp_per_hip_accel[0]);  // x: pitch, y: roll
  for (int i = 0; i < H_; ++i) {
    const int o = kStageSize * i;
    for (int a = 0; a < 2; ++a) {
      const int hip = (a == 0) ? kHipPitch : kHipRoll;
      const int zmp = kZmpX + a;
      // dynamics: xi_{i+1} - alpha xi_i + beta c_i = 0  (xi_0 is the parameter)
      const int rd = 4 * i + a;
      qp.A(rd, o + kStateX + a) = 1.0;
      if (i > 0) qp.A(rd, kStageSize * (i - 1) + kStateX + a) = -alpha_;
      qp.A(rd, o + zmp) = beta_;
      qp.A(rd, o + hip) = beta_ * k[a];
      qp.b[rd] = ((i == 0) ? alpha_ * xi0_[a] : 0.0) - beta_ * d_[static_cast<size_t>(i)][a];
      // end of step: F = du + db - rhs(dT, c, xi_i) = 0 (the relation), linearised at v
      const int rr = 4 * i + 2 + a;
      const LinearisedRelation L = linearise_relation(v, i, a);
      const double F = v[o + kStepX + a] + v[o + kOffsetX + a] - L.rhs;
      qp.A(rr, o + kStepX + a) = 1.0;
      qp.A(rr, o + kOffsetX + a) = 1.0;
      qp.A(rr, o + kTime) = -L.gT;
      qp.A(rr, o + zmp) = -L.gc;
      qp.A(rr, o + hip) = -L.gc * k[a];
      double lin = v[o + kStepX + a] + v[o + kOffsetX + a] - L.gT * L.dT_bar - L.gc * (L.c_bar - L.c_known);
      if (i > 0) {
        qp.A(rr, kStageSize * (i - 1) + kStateX + a) = -L.gx;
        lin -= L.gx * L.xi_bar;
      }
      qp.b[rr] = lin - F;
    }
  }
}

void NmpcFormulation::residual(const Eigen::VectorXd& v, Eigen::Ref<Eigen::VectorXd> out) const {
  for (int i = 0; i < H_; ++i) {
    const int o = kStageSize * i;
    const Vec2 c = stage_cmp(v, i);
    for (int a = 0; a < 2; ++a) {
      const double xi_i = (i == 0) ? xi0_[a] : v[kStageSize * (i - 1) + kStateX + a];
      out[4 * i + a] = v[o + kStateX + a] - alpha_ * xi_i + beta_ * c[a];
      out[4 * i + 2 + a] = v[o + kStepX + a] + v[o + kOffsetX + a] - linearise_relation(v, i, a).rhs;
    }
  }
}

double NmpcFormulation::cost(const Eigen::VectorXd& v) const {
  const NmpcWeights& W = p_.weights;
  double J = 0.0;
  for (int i = 0; i < H_; ++i) {
    const int o = kStageSize * i;
    const double w[kStageSize] = {W.dcm_error.x(), W.dcm_error.y(), W.zmp_offset.x(), W.zmp_offset.y(),
                                  W.step_position.x(), W.step_position.y(), W.dcm_offset.x(), W.dcm_offset.y(),
                                  W.step_time, W.hip[0], W.hip[1]};
    for (int k = 0; k < kStageSize; ++k) J += w[k] * v[o + k] * v[o + k];
  }
  return J;
}

}  // namespace dcmpc

namespace dcmpc {

using namespace nmpc;

// Condensing. For axis a, with c_j the CMP offset of stage j and s_k = alpha^k xi_0:
//   state rows   xi_k = s_k + sum_{j<k} gamma(k,j) c_j                       weight Q_a
//   offset rows  delta_b_i = F0_i + gT_i dT_i + gc_i c_i + gx_i xi_i - du_i   weight Wb_a
// (delta_b from the end-of-step relation linearised at v: F0 = the relation's right-hand side
// at v minus its linear part, gT, gc, gx its derivatives), plus the diagonal input weights.
// The Hessian is 2 sum w rho rho' over these affine rows; CMP coefficients expand to the
// control ZMP (factor 1) and the hip acceleration (factor k_a).
void NmpcFormulation::fill_condensed(const Eigen::VectorXd& v, DenseQp& qp) {
  const int H = H_;
  const NmpcWeights& W = p_.weights;
  const Vec2 k(p_.cmp_per_hip_accel[1], p_.cmp_per_hip_accel[0]);  // x: pitch, y: roll
  const int hip_of_axis[2] = {kRHipPitch, kRHipRoll};
  qp.H.setZero();
  qp.g.setZero();
  double tt_diag[kMaxHorizon];   // delta_T_i - delta_T_i (both axes)
  double t_lin[kMaxHorizon];     // gradient wrt delta_T_i
  for (int i = 0; i < H; ++i) tt_diag[i] = t_lin[i] = 0.0;
  for (int a = 0; a < 2; ++a) {
    Eigen::MatrixXd& G = gram_[a];
    Eigen::MatrixXd& CU = cross_u_[a];  // CU(j, i): c_j - du_i
    Eigen::MatrixXd& CT = cross_t_[a];  // CT(j, i): c_j - dT_i
    Eigen::VectorXd& lc = lin_c_[a];
    G.setZero();
    CU.setZero();
    CT.setZero();
    lc.setZero();
    const double Q = W.dcm_error[a], Wb = W.dcm_offset[a];
    // free response s_k of the state (no inputs): s_0 = xi_0, s_{k+1} = alpha s_k - beta d_k
    double free[kMaxHorizon + 1];
    free[0] = xi0_[a];
    for (int kk = 0; kk < H; ++kk) free[kk + 1] = alpha_ * free[kk] - beta_ * d_[static_cast<size_t>(kk)][a];
    // state rows k = 1..H
    for (int kk = 1; kk <= H; ++kk) {
      const double s0 = free[kk];
      for (int i = 0; i < kk; ++i) {
        const double gi = gamma_(kk, i);
        lc[i] += Q * gi * s0;
        for (int j = 0; j <= i; ++j) G(i, j) += Q * gi * gamma_(kk, j);
      }
    }
    // offset rows i = 0..H-1
    for (int i = 0; i < H; ++i) {
      const LinearisedRelation L = linearise_relation(v, i, a);
      const double gT = L.gT, gc = L.gc, gx = L.gx;
      // constant part: rhs - gT dT - gc cbar - gx xbar + gx s_i (cbar without its known part d_i)
      const double c0 = L.rhs - gT * L.dT_bar - gc * (L.c_bar - L.c_known) - gx * L.xi_bar + gx * free[i];
      // c coefficients of the row
      for (int j = 0; j < H; ++j) row_[j] = 0.0;
      for (int j = 0; j < i; ++j) row_[j] = gx * gamma_(i, j);
      row_[i] = gc;
      for (int j = 0; j <= i; ++j) {
        lc[j] += Wb * row_[j] * c0;
        for (int l = 0; l <= j; ++l) G(j, l) += Wb * row_[j] * row_[l];
        CU(j, i) += -Wb * row_[j];
        CT(j, i) += Wb * row_[j] * gT;
      }
      // du_i and dT_i terms
      const int ou = kReducedStageSize * i;
      qp.H(ou + kRStepX + a, ou + kRStepX + a) += 2.0 * Wb;
      qp.H(ou + kRStepX + a, ou + kRTime) += -2.0 * Wb * gT;
      qp.H(ou + kRTime, ou + kRStepX + a) += -2.0 * Wb * gT;
      qp.g[ou + kRStepX + a] += -2.0 * Wb * c0;
      tt_diag[i] += Wb * gT * gT;
      t_lin[i] += Wb * gT * c0;
    }
    // scatter the c blocks into the z Hessian (c_j = pc_j + k hip_j)
    const int pc = kRZmpX + a, hp = hip_of_axis[a];
    const double kc[2] = {1.0, k[a]};
    const int idx[2] = {pc, hp};
    for (int j = 0; j < H; ++j) {
      for (int l = 0; l <= j; ++l) {
        const double gjl = G(j, l);
        for (int p1 = 0; p1 < 2; ++p1)
          for (int p2 = 0; p2 < 2; ++p2) {
            const double val = 2.0 * gjl * kc[p1] * kc[p2];
            const int r1 = kReducedStageSize * j + idx[p1], c1 = kReducedStageSize * l + idx[p2];
            qp.H(r1, c1) += val;
            if (j != l) qp.H(c1, r1) += val;
          }
      }
      for (int p1 = 0; p1 < 2; ++p1) {
        const int r1 = kReducedStageSize * j + idx[p1];
        qp.g[r1] += 2.0 * kc[p1] * lc[j];
        for (int i = 0; i < H; ++i) {
          if (CU(j, i) != 0.0) {
            const int c1 = kReducedStageSize * i + kRStepX + a;
            qp.H(r1, c1) += 2.0 * kc[p1] * CU(j, i);
            qp.H(c1, r1) += 2.0 * kc[p1] * CU(j, i);
          }
          if (CT(j, i) != 0.0) {
            const int c1 = kReducedStageSize * i + kRTime;
            qp.H(r1, c1) += 2.0 * kc[p1] * CT(j, i);
            qp.H(c1, r1) += 2.0 * kc[p1] * CT(j, i);
          }
        }
      }
    }
  }
  for (int i = 0; i < H; ++i) {
    const int ou = kReducedStageSize * i;
    qp.H(ou + kRTime, ou + kRTime) += 2.0 * tt_diag[i];
    qp.g[ou + kRTime] += 2.0 * t_lin[i];
    // diagonal input weights
    const double wz[kReducedStageSize] = {W.zmp_offset.x(), W.zmp_offset.y(), W.step_position.x(), W.step_position.y(),
                                          W.step_time, W.hip[0], W.hip[1]};
    for (int q = 0; q < kReducedStageSize; ++q) {
      qp.H(ou + q, ou + q) += 2.0 * wz[q];
      qp.lb[ou + q] = lb_[kStageSize * i + kReducedToFull[q]];
      qp.ub[ou + q] = ub_[kStageSize * i + kReducedToFull[q]];
    }
  }
  qp.hessian_changed = true;
}

void NmpcFormulation::expand(const Eigen::VectorXd& z, const Eigen::VectorXd& v, Eigen::VectorXd& out) const {
  const Vec2 k(p_.cmp_per_hip_accel[1], p_.cmp_per_hip_accel[0]);
  Vec2 xi = xi0_;
  for (int i = 0; i < H_; ++i) {
    const int o = kStageSize * i, ou = kReducedStageSize * i;
    for (int q = 0; q < kReducedStageSize; ++q) out[o + kReducedToFull[q]] = z[ou + q];
    const Vec2 c = Vec2(z[ou + kRZmpX] + k[0] * z[ou + kRHipPitch], z[ou + kRZmpY] + k[1] * z[ou + kRHipRoll]) +
                   d_[static_cast<size_t>(i)];
    for (int a = 0; a < 2; ++a) {
      const LinearisedRelation L = linearise_relation(v, i, a);
      out[o + kOffsetX + a] = L.rhs + L.gT * (z[ou + kRTime] - L.dT_bar) + L.gc * (c[a] - L.c_bar) +
                              L.gx * (xi[a] - L.xi_bar) - z[ou + kRStepX + a];
    }
    xi = alpha_ * xi - beta_ * c;
    out[o + kStateX] = xi.x();
    out[o + kStateY] = xi.y();
  }
}

}  // namespace dcmpc

namespace dcmpc {

using namespace nmpc;

void NmpcFormulation::fill_stagewise(const Eigen::VectorXd& v, NmpcStageQp& qp) const {
  const int H = H_;
  const NmpcWeights& W = p_.weights;
  const Vec2 k(p_.cmp_per_hip_accel[1], p_.cmp_per_hip_accel[0]);  // x: pitch, y: roll
  const int hip_of_axis[2] = {kRHipPitch, kRHipRoll};
  const int zmp_of_axis[2] = {kRZmpX, kRZmpY};
  const int step_of_axis[2] = {kRStepX, kRStepY};
  qp.horizon = H;
  qp.x0 = xi0_;
  const double wz[kReducedStageSize] = {W.zmp_offset.x(), W.zmp_offset.y(), W.step_position.x(), W.step_position.y(),
                                        W.step_time, W.hip[0], W.hip[1]};
  for (int i = 0; i < H; ++i) {
    auto& st = qp.stage[static_cast<size_t>(i)];
    const int o = kStageSize * i;
    st.A = alpha_ * Eigen::Matrix2d::Identity();
    st.B.setZero();
    st.c = -beta_ * d_[static_cast<size_t>(i)];
    for (int a = 0; a < 2; ++a) {
      st.B(a, zmp_of_axis[a]) = -beta_;
      st.B(a, hip_of_axis[a]) = -beta_ * k[a];
    }
    // state cost of x_i (i >= 1; x_0 is given), 1/2 x'(2Q)x
    st.Q.setZero();
    if (i > 0) st.Q.diagonal() = 2.0 * W.dcm_error;
    st.S.setZero();
    st.R.setZero();
    st.q.setZero();
    st.r.setZero();
    for (int q = 0; q < kReducedStageSize; ++q) {
      st.R(q, q) = 2.0 * wz[q];
      st.lb[q] = lb_[o + kReducedToFull[q]];
      st.ub[q] = ub_[o + kReducedToFull[q]];
    }
    const double EeT = stage_growth(v, i);  // shared by both axes
    for (int a = 0; a < 2; ++a) {
      // delta_b_{i,a} = e0 + gx x_{i,a} + rho_u . u_i   (the linearised relation); rho_u has four
      // nonzeros (dT, p_c, hip, du of axis a): the rank-one terms touch only those entries
      const LinearisedRelation L = linearise_relation(v, i, a, EeT);
      const double gT = L.gT, gc = L.gc, gx = L.gx;
      const double e0 = L.rhs - gT * L.dT_bar - gc * (L.c_bar - L.c_known) - gx * L.xi_bar;
      const int idx[4] = {kRTime, zmp_of_axis[a], hip_of_axis[a], step_of_axis[a]};
      const double ru[4] = {gT, gc, gc * k[a], -1.0};
      const double Wb2 = 2.0 * W.dcm_offset[a];
      for (int b = 0; b < 4; ++b) {
        const double wr = Wb2 * ru[b];
        for (int c = 0; c < 4; ++c) st.R(idx[b], idx[c]) += wr * ru[c];
        st.r[idx[b]] += wr * e0;
        st.S(idx[b], a) += wr * gx;
      }
      st.Q(a, a) += Wb2 * gx * gx;
      st.q[a] += Wb2 * e0 * gx;
    }
  }
  qp.QN.setZero();
  qp.QN.diagonal() = 2.0 * W.dcm_error;
  qp.qN.setZero();
}

}  // namespace dcmpc
