// NmpcFormulation::set_input: the stage data of one call (xi_0, r_i, E_i, the known CMP shift d_i) and the bounds of
// every stage (paper eqs. (8)-(12)).
#include "dcmpc/controllers/nmpc/formulation.hpp"

#include "dcmpc/controllers/zmp_range.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>

namespace dcmpc {

using namespace nmpc;

void NmpcFormulation::set_input(const ControllerInput& in) {
  static std::atomic<unsigned long long> generations{0};
  generation_ = ++generations;
  const bool consistent = p_.variant == NmpcVariant::kConsistent;
  const NmpcLimits& L = p_.limits;
  const double w = p_.omega;
  xi0_ = in.dcm_error;
  const HorizonReference* ref = in.horizon;
  const int last_phase = in.phase_count - 1;
  const double rate0 = in.control_period;  // eq. (11): one control period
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
  // disturbance feedforward (docs/formulation.md §11): the estimated shift s over the first K stages, i.e.
  // for h_i = (K - i) Delta from stage i's start: in its error map, and in its end-of-step relation as the
  // term -s (1 - e^{-omega h_i}) E_i e^{omega dT} (the closed form with the CMP shifted by s for h_i, exact
  // while the touchdown is at least h_i away)
  const int dist_stages = consistent ? std::min(p_.disturbance_stages, H_) : 0;
  for (int i = 0; i < H_; ++i) {
    const bool on = i < dist_stages;
    dist_[static_cast<size_t>(i)] = on ? disturbance_ : Vec2::Zero();
    dist_factor_[static_cast<size_t>(i)] = on ? 1.0 - std::exp(-w * (dist_stages - i) * p_.stage_time) : 0.0;
  }
  // the hip command interval of this tick: the robot's torso interval minus the return PD
  Vec2 hip_in_lo, hip_in_hi;
  hip_command_interval(in, p_.return_kp, p_.return_kd, hip_in_lo, hip_in_hi);
  for (int i = 0; i < H_; ++i) {
    const bool have = ref && i < ref->length;
    const int phase = have ? ref->phase[static_cast<size_t>(i)] : in.phase;
    const bool current = phase == in.phase;
    const double tau = have ? ref->time_in_phase[static_cast<size_t>(i)] : in.time_in_phase + i * p_.stage_time;
    const double T = have ? ref->step_duration[static_cast<size_t>(i)] : in.step_duration_ref;
    const Vec2 xi_ref = have ? ref->dcm[static_cast<size_t>(i)] : in.dcm_ref;
    const Vec2 foot = have ? ref->foothold[static_cast<size_t>(i)] : in.support_foot;
    T_[static_cast<size_t>(i)] = T;
    if (consistent) {
      r_[static_cast<size_t>(i)] = xi_ref - foot;
      E_[static_cast<size_t>(i)] = std::exp(w * std::max(T - tau, 0.0));
    } else {
      r_[static_cast<size_t>(i)] = xi_ref;
      E_[static_cast<size_t>(i)] = std::exp(w * (T - in.time_in_phase));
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
    // eqs. (9), (11), (12): step range and foot speed around delta_u_prev; the current step's
    // range also within the loop's interval (ControllerInput::step_position_change_min/max: the
    // minimum lateral foot distance), which always contains 0; in the landing foot's axes for the stages of the current phase
    // (consistent variant): delta u = R(swing_yaw) delta u', the loop's interval applied to delta u' (an
    // approximation on turns: it is given in the stance axes, docs/formulation.md §9)
    const double phi = (consistent && current && !p_.step_box_in_stance_axes) ? in.swing_yaw : 0.0;
    step_axes_[static_cast<size_t>(i)] = phi == 0.0 ? Vec2(1.0, 0.0) : Vec2(std::cos(phi), std::sin(phi));
    Vec2 ulo = -L.step_position_change_max, uhi = L.step_position_change_max;
    bool adjustable = !p_.disable_step_position;
    // (a later stage: a single-support phase; the final and intermediate double supports land no foot)
    const bool later_double = have && ref->double_support[static_cast<size_t>(i)];
    if (consistent)
      adjustable = adjustable && (current ? in.step_adjustable : (phase >= 1 && phase < last_phase && !later_double));
    if (!adjustable) {
      ulo.setZero();
      uhi.setZero();
    } else if (!consistent || current) {
      ulo = ulo.cwiseMax(in.step_position_change_min);
      uhi = uhi.cwiseMin(in.step_position_change_max);
      const Vec2 range_lo = ulo, range_hi = uhi;
      // consistent: stage 0 one control period, stage i >= 1 i Delta (paper);
      // reference (released code): stage i gets (i+1) Delta, and stage 0 also one control period.
      const double horizon_time = consistent ? (i == 0 ? rate0 : i * p_.stage_time)
                                             : (i == 0 ? std::min(rate0, p_.stage_time) : (i + 1) * p_.stage_time);
      const Vec2 reach = L.foot_speed_max * horizon_time;
      const Vec2 prev = step_in_swing_axes(i, in.previous_step_position_change);
      ulo = ulo.cwiseMax(prev - reach);
      uhi = uhi.cwiseMin(prev + reach);
      for (int a = 0; a < 2; ++a)
        if (ulo[a] > uhi[a]) ulo[a] = uhi[a] = std::clamp(prev[a], range_lo[a], range_hi[a]);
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
    // eq. (9): hip acceleration; consistent stage 0 also within this tick's hip command interval
    // (the torso's interval minus the return PD, hip_command_interval())
    Vec2 hlo = p_.disable_hip ? Vec2::Zero() : Vec2(-L.hip_accel_max);
    Vec2 hhi = p_.disable_hip ? Vec2::Zero() : Vec2(L.hip_accel_max);
    if (consistent && i == 0) {
      hlo = hlo.cwiseMax(hip_in_lo);
      hhi = hhi.cwiseMin(hip_in_hi);
      for (int a = 0; a < 2; ++a)  // empty intersection: the executable value nearest to the range
        if (hlo[a] > hhi[a])
          hlo[a] = hhi[a] = std::clamp(0.5 * (hip_in_lo[a] + hip_in_hi[a]),
                                       p_.disable_hip ? 0.0 : -L.hip_accel_max[a], p_.disable_hip ? 0.0 : L.hip_accel_max[a]);
    }
    lb_.segment<2>(o + kHipRoll) = hlo;
    ub_.segment<2>(o + kHipRoll) = hhi;
  }
  // Nominal offset of the adapted duration (docs/formulation.md §12): stage i's nominal stride u_next - u_i
  // when its phase is a single support (not an intermediate double support) followed by one before the
  // final phase, from the phase table (without one: the input's next foothold, current phase only)
  for (int i = 0; i < H_; ++i) {
    Vec2& L_i = stride_[static_cast<size_t>(i)];
    L_i.setZero();
    if (adapted_ == 0) continue;
    const bool have = ref && i < ref->length;
    const int phase = have ? ref->phase[static_cast<size_t>(i)] : in.phase;
    if (phase < 1 || phase + 1 >= last_phase || (have && ref->double_support[static_cast<size_t>(i)])) continue;
    const Vec2 foot = have ? ref->foothold[static_cast<size_t>(i)] : in.support_foot;
    const int k = have ? phase - ref->phase[0] + 1 : -1;
    if (have && ref->phase_table_length > 0) {
      if (k < 1 || k >= ref->phase_table_length || ref->phase_double_support[static_cast<size_t>(k)]) continue;
      L_i = ref->phase_foothold[static_cast<size_t>(k)] - foot;
    } else if (phase == in.phase && !in.double_support) {
      L_i = in.next_foothold - in.support_foot;
    }
  }
  // Multi-step lookahead (docs/formulation.md §10): stage i in phase p plans the steps q = p + 1 .. p + N
  // while each is a single support before the final phase that the phase table covers. rho^1 is the
  // nominal DCM offset at the start of phase p + 1 relative to its foothold, u_p + r_i E_i - u_{p+1}
  // (the closed form of the stage's relation), rho^{j+1} = u_q + rho^j E^j - u_{q+1}, E^j = e^{omega T_q}.
  for (int i = 0; i < H_; ++i) {
    auto& steps = look_[static_cast<size_t>(i)];
    for (auto& st : steps) st = LookaheadStep{};
    if (N_ == 0) continue;
    const bool have = ref && i < ref->length;
    const int phase = have ? ref->phase[static_cast<size_t>(i)] : 0;
    const int k0 = have ? phase - ref->phase[0] : -1;
    const bool table = have && k0 >= 0 && k0 < ref->phase_table_length;
    Vec2 rho = table ? Vec2(ref->foothold[static_cast<size_t>(i)] + r_[static_cast<size_t>(i)] * E_[static_cast<size_t>(i)])
                     : Vec2::Zero();
    for (int j = 0; table && j < N_; ++j) {
      const int q = phase + j + 1, kq = k0 + j + 1;
      if (kq >= ref->phase_table_length || q < 1 || q >= last_phase || ref->phase_double_support[static_cast<size_t>(kq)])
        break;
      LookaheadStep& st = steps[static_cast<size_t>(j)];
      st.valid = true;
      st.rho = rho - ref->phase_foothold[static_cast<size_t>(kq)];
      st.E = std::exp(w * ref->phase_duration[static_cast<size_t>(kq)]);
      rho = ref->phase_foothold[static_cast<size_t>(kq)] + st.rho * st.E;
    }
    // bounds: delta u^j within +-delta_u_max and the foot's reach over its shortest swing (the whole
    // single support of step q, around its nominal foothold); delta T^j within the step-time range
    const double shorten = p_.disable_step_timing ? 0.0 : L.step_time_change_min;
    for (int j = 0; j < N_; ++j) {
      const LookaheadStep& st = steps[static_cast<size_t>(j)];
      const size_t kq = static_cast<size_t>(std::max(k0 + j + 1, 0));
      Vec2 ulo = Vec2::Zero(), uhi = Vec2::Zero();
      double tlo = 0.0, thi = 0.0;
      if (st.valid) {
        if (!p_.disable_step_position) {
          const double swing = std::max(ref->phase_duration[kq] + shorten, 0.0);
          uhi = L.step_position_change_max.cwiseMin(L.foot_speed_max * swing);
          ulo = -uhi;
        }
        if (!p_.disable_step_timing) {
          tlo = L.step_time_change_min;
          thi = L.step_time_change_max;
        }
      }
      lb_.segment<2>(lookahead_index(i, j, kLStepX)) = ulo;
      ub_.segment<2>(lookahead_index(i, j, kLStepX)) = uhi;
      lb_[lookahead_index(i, j, kLTime)] = tlo;
      ub_[lookahead_index(i, j, kLTime)] = thi;
      lb_.segment<2>(lookahead_index(i, j, kLOffsetX)).setConstant(-kFree);
      ub_.segment<2>(lookahead_index(i, j, kLOffsetX)).setConstant(kFree);
    }
  }
  // Slack weights (docs/formulation.md §10): w_db on every delta b, unless a lookahead_slack_* option is
  // on: at_end puts it on the chain's last planned delta b^j only (the stage's own delta b keeps it when
  // no later step is planned), normalised divides a later delta b^j's by (E^1 ... E^j)^2.
  if (slack_options_)
    for (int i = 0; i < H_; ++i) {
      const auto& steps = look_[static_cast<size_t>(i)];
      int count = 0;
      while (count < N_ && steps[static_cast<size_t>(count)].valid) ++count;
      offset_w_[static_cast<size_t>(i)] =
          p_.lookahead_slack_at_end && count > 0 ? Vec2::Zero() : Vec2(p_.weights.dcm_offset);
      double growth = 1.0;
      for (int j = 0; j < N_; ++j) {
        Vec2& wj = later_w_[static_cast<size_t>(i)][static_cast<size_t>(j)];
        wj = p_.weights.dcm_offset;  // a step not planned: delta b^j = 0, its weight only keeps the full QP definite
        if (j >= count) continue;
        growth *= steps[static_cast<size_t>(j)].E;
        if (p_.lookahead_slack_normalised) wj /= growth * growth;
        if (p_.lookahead_slack_at_end && j < count - 1) wj.setZero();
      }
    }
  // Chain-end capture bound (lookahead_capture, docs/formulation.md §10): delta b^n is the offset at the start
  // of the step after the chain's last step q (n planned later steps), relative to its moved foothold; the
  // steps after it can remove the N-step capture bound of §8 (with q's nominal duration), and the chain's
  // own later steps j, planned with the CMP on the foot, could have held it up to zmp_offset_max off the
  // foot, which moves delta b^n by up to zmp_offset_max (E^j - 1) E^{j+1} ... E^n.
  if (chain_capture_on_) {
    const int first = H_ - std::clamp(p_.terminal_capture_stages, 1, H_);
    for (int i = 0; i < H_; ++i) {
      Vec2& bound = chain_bound_[static_cast<size_t>(i)];
      bound.setZero();
      const auto& steps = look_[static_cast<size_t>(i)];
      int n = 0;
      while (n < N_ && steps[static_cast<size_t>(n)].valid) ++n;
      if (i < first || n == 0) continue;
      const bool have = ref && i < ref->length;
      const int q = (have ? ref->phase[static_cast<size_t>(i)] : in.phase) + n;  // the chain's last step
      const double Tq = std::log(steps[static_cast<size_t>(n - 1)].E) / w;
      const Vec2 ankle = p_.disable_ankle ? Vec2::Zero() : Vec2(L.zmp_offset_max);
      bound = ankle;
      if (!p_.disable_step_position && q + 1 >= 1 && q + 1 < last_phase) {
        const double shorten = p_.disable_step_timing ? 0.0 : L.step_time_change_min;
        const double g = std::exp(w * std::max(Tq + shorten, p_.stage_time));
        bound += L.step_position_change_max * ((1.0 - std::pow(g, -p_.terminal_capture_steps)) / (g - 1.0));
      }
      if (p_.lookahead_capture_ankles) {
        double after = 1.0;  // E^{j+1} ... E^n
        for (int j = n - 1; j >= 0; --j) {
          const double E = steps[static_cast<size_t>(j)].E;
          bound += ankle * ((E - 1.0) * after);
          after *= E;
        }
      }
    }
  }
  // Terminal capture bound (docs/formulation.md §8): delta_b_{H-1} is the DCM offset left at the
  // start of the step after the last stage's phase, relative to its (moved) foothold. Later steps of
  // nominal duration T (shortened by at most -step_time_change_min) each remove up to delta u_max,
  // the ankle holds the CMP up to zmp_offset_max: an offset e stays bounded over infinitely many such
  // steps iff |e| <= zmp_max + du_max / (e^{omega T_min} - 1) (the fixed point of
  // e' = e^{omega T_min} (e - c) + c - du); it is brought inside the ankle's range |e| <= zmp_max in
  // N steps iff |e| <= zmp_max + du_max sum_{k=1..N} e^{-k omega T_min} (N = terminal_capture_steps).
  // No adjustable step after it (the final phase): zmp_max.
  for (int i = 0; i < H_; ++i) {
    Vec2& bound = terminal_bound_[static_cast<size_t>(i)];
    bound.setZero();
    if (i < capture_first_) continue;
    const bool have = ref && i < ref->length;
    const int phase = have ? ref->phase[static_cast<size_t>(i)] : in.phase;
    const double T = have ? ref->step_duration[static_cast<size_t>(i)] : in.step_duration_ref;
    bound = p_.disable_ankle ? Vec2::Zero() : Vec2(L.zmp_offset_max);
    const bool steps_follow = !p_.disable_step_position && phase + 1 >= 1 && phase + 1 < last_phase;
    if (steps_follow) {
      const double shorten = p_.disable_step_timing ? 0.0 : L.step_time_change_min;
      const double g = std::exp(w * std::max(T + shorten, p_.stage_time));
      // N later steps: sum_{k=1..N} g^{-k} = (1 - g^{-N}) / (g - 1)
      bound += L.step_position_change_max * ((1.0 - std::pow(g, -p_.terminal_capture_steps)) / (g - 1.0));
    }
  }
}

}  // namespace dcmpc
