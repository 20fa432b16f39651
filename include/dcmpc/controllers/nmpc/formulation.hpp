#pragma once
// The NMPC problem of paper Sec. III as data: variables, cost, constraints and their Jacobians.
// Derivation and the differences to the paper and to the released code: docs/formulation.md.
//
// Stage i = 0..H-1 owns 11 variables (stage-wise layout):
//   [ xi_{i+1} (2) | p_c (2) | delta_u (2) | delta_b (2) | delta_T | theta''_roll | theta''_pitch ]
// xi_0 is the measured DCM error (a parameter). CMP offset c_i = p_c,i + k .* (theta''_pitch,
// theta''_roll) + d_i with k = J/(m g) (x gets pitch, y gets roll) and d_i the known CMP shift of
// the loop's return-to-upright PD (consistent variant with return_kp/kd > 0, else 0): k .* pd_i,
// pd_i = -kp theta - kd theta' along the torso's free motion under that PD from the measured
// torso state (docs/formulation.md §4).
//
// Equalities per stage and axis:
//   dynamics:  xi_{i+1} = alpha xi_i - beta c_i
//       consistent: alpha = e^{omega Delta}, beta = alpha - 1 (exact for a constant CMP over Delta)
//       reference:  alpha = 1 + omega Delta, beta = omega Delta (paper eq. (6), forward Euler)
//   end of step (paper eq. (7), derived in docs/formulation.md):
//     delta_u + delta_b = r_i E_i (e^{omega delta_T} - 1) + (xi_i - c_i) E_i e^{omega delta_T} + c_i
//       consistent: r_i = xi_ref,i - u_i (reference DCM relative to the support foot of stage i's
//                   phase), E_i = e^{omega (T_i - tau_i)} with tau_i the stage's own time in its
//                   phase (t_s + i Delta in the current step); a stage that lies in a later phase
//                   refers to the end of that phase;
//       reference:  r_i = xi_ref,i (world frame), E_i = e^{omega (T_i - t_s)} (one t_s for all).
// Bounds (eqs. (8)-(12)) are simple bounds on single variables; see build_bounds().
// Swing-foot axes (consistent variant): the delta u variables of the stages in the current phase are
//   in the axes of the swing foot's landing heading (ControllerInput::swing_yaw = phi, relative to the
//   input's axes), delta u = R(phi) delta u', so that their box (eqs. (9), (11), (12)) is the landing
//   foot's; the relation above reads (R(phi) delta u')_a. Later phases and phi = 0: R = I.
// Terminal capture condition (NmpcParameters::terminal_capture, consistent variant): the cost gets
//   W_cap dist(delta_b_{i,a}, [-b_cap,a, b_cap,a])^2 per axis for the last K = terminal_capture_stages
//   stages i (K = 1: delta_b_{H-1} only; docs/formulation.md §8), written in each
//   sub-QP as W_cap (delta_b_{H-1,a} - s_a)^2 with s_a = +-b_cap,a when delta_b_{H-1,a}(v) lies beyond
//   that side at the linearisation point v, and no term when it lies inside (a Gauss-Newton model of
//   the squared distance; terminal_target()).
// Disturbance feedforward (NmpcParameters::disturbance_stages = K, consistent variant; docs/formulation.md §11):
//   the shift s (set_disturbance_shift) on stages i < K, held for h_i = (K - i) Delta: dynamics
//   xi_{i+1} = alpha xi_i - beta (c_i + s), relation term -s (1 - e^{-omega h_i}) E_i e^{omega delta_T} (with xi_i - c_i).
// Multi-step lookahead (NmpcParameters::lookahead_steps = N, consistent variant; docs/formulation.md §10):
//   per stage i and later step j = 1..N (the single supports q = p_i + j before the final phase, from the
//   horizon's phase table) the variables delta_u^j (2), delta_T^j, delta_b^j (2) after the H stage blocks,
//   and the chained relation
//     delta_u^j + delta_b^j = delta_u^{j-1} + rho^j E^j (e^{omega delta_T^j} - 1) + delta_b^{j-1} E^j e^{omega delta_T^j}
//   (j - 1 = 0: the stage's own delta_u (input axes) and delta_b), E^j = e^{omega T_q},
//   rho^1 = u_p + r_i E_i - u_{p+1}, rho^{j+1} = u_q + rho^j E^j - u_{q+1}; cost w_du, w_dT, w_db on them;
//   bounds +-delta_u_max within the reach foot_speed_max (T_q + delta_T_min), delta_T in its range; a step not
//   planned: all 0. Only stage 0's current-step command is applied.
//   Slack weights (offset_weight(), later_offset_weight()): w_db on every delta b by default;
//   lookahead_slack_at_end: only on the chain's last planned delta b^j (the stage's own delta b too when
//   no later step is planned); lookahead_slack_normalised: a later delta b^j weighted w_db / (E^1..E^j)^2.
// Nominal offset of the adapted duration (NmpcParameters::adapted_offset, consistent variant, no lookahead;
//   docs/formulation.md §12): the relation's right-hand side less Delta_a(delta_T) = b_a(T_i + delta_T) - b_a(T_i)
//   of the periodic gait with stage i's nominal stride L_i = u_next - u_i (T_i its phase's nominal duration):
//     1: x  L_x / (e^{omega T'} - 1),                     y  -L_y / (1 + e^{omega T'})
//     2: x  L_x delta_T / T + (L_x T'/T) / (e^{omega T'} - 1),  y as 1     (T' = T_i + delta_T)
//   so that delta b is the offset against the gait of the adapted duration (adapted_offset_term()).
#include "dcmpc/controllers/controller.hpp"
#include "dcmpc/controllers/nmpc/nmpc_parameters.hpp"
#include "dcmpc/solvers/qp.hpp"
#include "dcmpc/solvers/stagewise_qp.hpp"

#include <array>

namespace dcmpc {

/// The variable layout of one stage (offsets inside the stage's block).
namespace nmpc {
inline constexpr int kStageSize = 11;
// full layout
inline constexpr int kStateX = 0, kStateY = 1;    ///< xi_{i+1}
inline constexpr int kZmpX = 2, kZmpY = 3;        ///< p_c
inline constexpr int kStepX = 4, kStepY = 5;      ///< delta_u
inline constexpr int kOffsetX = 6, kOffsetY = 7;  ///< delta_b
inline constexpr int kTime = 8;                   ///< delta_T
inline constexpr int kHipRoll = 9, kHipPitch = 10;
inline constexpr double kFree = 1e3;  ///< magnitude used as "unbounded" for states and delta_b
// reduced layout (states and delta_b eliminated), 7 variables per stage
inline constexpr int kReducedStageSize = 7;
inline constexpr int kRZmpX = 0, kRZmpY = 1, kRStepX = 2, kRStepY = 3, kRTime = 4, kRHipRoll = 5, kRHipPitch = 6;
/// Full-layout index of each reduced variable.
inline constexpr int kReducedToFull[kReducedStageSize] = {kZmpX, kZmpY, kStepX, kStepY, kTime, kHipRoll, kHipPitch};
/// The reduced variables that enter the stage dynamics x_{i+1} = alpha x_i - beta c_i (the CMP
/// c_i = p_c + k hip''; delta u and delta T do not): bit j set for reduced variable j. Only these
/// columns of fill_stagewise's B can be nonzero (the Riccati kernel skips the others).
inline constexpr unsigned kReducedDynamicsInputs = (1u << kRZmpX) | (1u << kRZmpY) | (1u << kRHipRoll) | (1u << kRHipPitch);
// multi-step lookahead (NmpcParameters::lookahead_steps = N > 0): after the H stage blocks, per stage i
// and later step j = 0..N-1 one block, stage-major (block index N i + j):
//   full layout    [ delta_u^j (2) | delta_T^j | delta_b^j (2) ]   (5 per step)
//   reduced layout [ delta_u^j (2) | delta_T^j ]                   (3 per step)
inline constexpr int kLookaheadSize = 5, kLookaheadReducedSize = 3;
inline constexpr int kLStepX = 0, kLStepY = 1, kLTime = 2, kLOffsetX = 3, kLOffsetY = 4;
/// Inputs per stage of the stage-wise QP with lookahead: the 7 reduced variables, then 3 per later step
/// (padded to kMaxLookaheadSteps; unused inputs are fixed at 0).
inline constexpr int kLookaheadStageSize = kReducedStageSize + kLookaheadReducedSize * kMaxLookaheadSteps;
}  // namespace nmpc

/// The end-of-step relation of stage i, axis a, linearised at an iterate v:
///   delta_b = rhs + gT (dT - dT_bar) + gc (c - c_bar) + gx (xi_i - xi_bar) - delta_u
/// (rhs = r E (e^{omega dT_bar} - 1) + (xi_bar - c_bar) E e^{omega dT_bar} + c_bar).
struct LinearisedRelation {
  double rhs, gT, gc, gx;  ///< value and derivatives wrt delta_T, the CMP offset and xi_i
  double dT_bar, c_bar, xi_bar;  ///< c_bar: the whole CMP offset, known part included
  double c_known;                ///< the known part d_i of c_bar (the return PD's CMP shift)
};

/// The relations of every stage and axis linearised at one iterate (fill_stagewise writes them,
/// expand reads them: the same values, computed once per SQP iteration).
using StageRelations = std::array<std::array<LinearisedRelation, 2>, kMaxHorizon>;

/// The NMPC's sub-QP in stage-wise form: state = DCM error (2), input = the 7 reduced variables.
using NmpcStageQp = StagewiseQp<2, nmpc::kReducedStageSize, kMaxHorizon>;
/// The same with the multi-step lookahead: input = the 7 reduced variables and 3 per later step.
using NmpcLookaheadStageQp = StagewiseQp<2, nmpc::kLookaheadStageSize, kMaxHorizon>;

/// An affine function of stage i's own quantities (the multi-step lookahead's rows):
///   c0 + x . xi_i + u . (the stage's 7 reduced variables, then its later steps' (delta_u^j, delta_T^j))
struct StageRow {
  double c0 = 0.0;
  Vec2 x = Vec2::Zero();
  std::array<double, nmpc::kLookaheadStageSize> u{};
};

/// The problem's constants (parameters, alpha, beta, scales) and the stage data of the current
/// call (xi_0, r_i, E_i, the bounds), plus the three ways to write its sub-QP: full
/// (fill_cost/fill_bounds/fill_equalities), condensed (CondensedQpBuilder, condensed_qp.hpp) and
/// stage-wise (fill_stagewise). Sized at construction; no allocation afterwards.
class NmpcFormulation {
 public:
  explicit NmpcFormulation(const NmpcParameters& p);

  int horizon() const { return H_; }
  int variables() const { return (nmpc::kStageSize + nmpc::kLookaheadSize * N_) * H_; }
  int equalities() const { return (4 + 2 * N_) * H_; }
  /// N = lookahead_steps (consistent variant), else 0.
  int lookahead() const { return N_; }
  /// Full-layout index of entry k (kLStepX .. kLOffsetY) of stage i's later step j.
  int lookahead_index(int i, int j, int k) const {
    return nmpc::kStageSize * H_ + nmpc::kLookaheadSize * (N_ * i + j) + k;
  }
  /// Reduced-layout index of entry k (kLStepX .. kLTime) of stage i's later step j.
  int reduced_lookahead_index(int i, int j, int k) const {
    return nmpc::kReducedStageSize * H_ + nmpc::kLookaheadReducedSize * (N_ * i + j) + k;
  }
  /// Whether stage i plans its later step j (a single-support step before the final phase, the
  /// earlier ones planned too, and the phase table covers it); set_input().
  bool lookahead_valid(int i, int j) const { return look_[static_cast<size_t>(i)][static_cast<size_t>(j)].valid; }
  /// rho^j (x, y): the nominal DCM offset at the start of stage i's later step j relative to its
  /// support foot [m]; E^j = e^{omega T^j} of its nominal duration.
  const Vec2& lookahead_offset(int i, int j) const { return look_[static_cast<size_t>(i)][static_cast<size_t>(j)].rho; }
  double lookahead_growth(int i, int j) const { return look_[static_cast<size_t>(i)][static_cast<size_t>(j)].E; }
  /// delta_b_{i,a} (the stage's own end-of-step offset) and, for j = 0 .. count-1, delta_b^j_{i,a} of its
  /// later steps, each linearised at v as a StageRow; returns count (the valid later steps).
  int lookahead_rows(const Eigen::VectorXd& v, int i, int a, StageRow& offset, StageRow* later) const;
  /// Stage i of the stage-wise sub-QP with the lookahead: `base` (fill_stagewise's stage i) extended
  /// by the later steps' inputs, weights, bounds and delta_b rows.
  void fill_stagewise_lookahead(const Eigen::VectorXd& v, int i, const NmpcStageQp& base,
                                NmpcLookaheadStageQp& qp) const;
  static int index(int stage, int k) { return nmpc::kStageSize * stage + k; }
  /// Weight of stage i's own delta b (axis a) in the current call [1/m^2]: w_db, or 0 with
  /// lookahead_slack_at_end when the stage plans a later step (set_input()).
  double offset_weight(int i, int a) const { return offset_w_[static_cast<size_t>(i)][a]; }
  /// Weight of stage i's later delta b^j (axis a) in the current call [1/m^2] (see the header comment).
  double later_offset_weight(int i, int j, int a) const {
    return later_w_[static_cast<size_t>(i)][static_cast<size_t>(j)][a];
  }
  /// Whether the slack weights depend on the call (a lookahead_slack_* option with lookahead_steps > 0):
  /// then the full QP's delta b diagonal is rewritten every call (fill_offset_cost()).
  bool offset_weights_vary() const { return slack_options_; }

  /// Reads the controller input: xi_0, per-stage r_i, E_i and the bounds. No allocation.
  void set_input(const ControllerInput& in);
  /// A number unique to the last set_input() call (process-wide, never reused; 0 before the
  /// first): the stage data a sub-QP was filled from are current while it is unchanged.
  unsigned long long input_generation() const { return generation_; }
  /// Cost Hessian (2 diag(Q, R), constant) and gradient (0) into qp.
  void fill_cost(DenseQp& qp) const;
  /// Bounds lb/ub into qp.
  void fill_bounds(DenseQp& qp) const;
  /// Equalities linearised at v:  A(v) w = A(v) v - F(v)  (the QP is solved for the new iterate w).
  void fill_equalities(const Eigen::VectorXd& v, DenseQp& qp) const;
  /// Full-layout iterate from a reduced solution z (states by the dynamics, delta_b by the
  /// relation linearised at v).
  void expand(const Eigen::VectorXd& z, const Eigen::VectorXd& v, Eigen::VectorXd& out) const;
  /// The same with the relations at v given (`lin`: fill_stagewise's output for this v; bit-identical
  /// to expand() without it, which computes them).
  void expand(const Eigen::VectorXd& z, const Eigen::VectorXd& v, Eigen::VectorXd& out,
              const StageRelations& lin) const;
  int reduced_variables() const { return (nmpc::kReducedStageSize + nmpc::kLookaheadReducedSize * N_) * H_; }
  /// The same condensed sub-QP in stage-wise (optimal-control) form for the Riccati solver:
  /// x_{i+1} = alpha x_i - beta c_i, stage cost from the state rows, the delta_b rows (which
  /// couple x_i and u_i) and the input weights.
  /// With `lin` not null, the linearised relations of every stage and axis are also written there
  /// (for expand()).
  /// With constants_current, qp already holds this call's iterate-independent stage data (the
  /// dynamics A, B, c, the bounds and the terminal cost, written by a fill_stagewise since the last
  /// set_input(): same input_generation()); only the linearised cost terms are written.
  void fill_stagewise(const Eigen::VectorXd& v, NmpcStageQp& qp, StageRelations* lin = nullptr,
                      bool constants_current = false) const;
  /// Stage i of fill_stagewise alone (stage 0 is the only one that depends on xi_0; qp.x0 and
  /// the terminal cost are not touched).
  void fill_stagewise_stage(const Eigen::VectorXd& v, int i, NmpcStageQp& qp, StageRelations* lin = nullptr,
                            bool constants_current = false) const;
  /// The SQP's KKT stop (docs/solver.md, "Stopping without the extra iteration"): v_new is the
  /// solution of the sub-QP linearised at v_old; true when it is also the solution of the sub-QP
  /// linearised at v_new, so that another SQP iteration would return v_new again. The sub-QP
  /// depends on its linearisation point only through delta T (E e^{omega dT} and the slope
  /// gT = omega E e^{omega dT} (r + xi - c)) and the capture term's active side: when no stage's
  /// delta T moved and each is at a bound, the relation is linear in the other variables at that
  /// delta T, so the relinearised sub-QP differs only in the delta T column, and v_new satisfies
  /// its KKT conditions iff every delta T bound's multiplier keeps its sign (with the new gT)
  /// and no capture term changed side. O(H), one exp per stage; never allocates.
  bool relinearised_optimum_unchanged(const Eigen::VectorXd& v_old, const Eigen::VectorXd& v_new) const;
  /// Whether stage i's delta u variables are in rotated (swing-foot) axes.
  bool step_rotated(int i) const { return step_axes_[static_cast<size_t>(i)].y() != 0.0; }
  /// R_i(a, b): the input-axes component a of delta u per unit of stage i's variable b.
  double step_axis(int i, int a, int b) const {
    const Vec2& cs = step_axes_[static_cast<size_t>(i)];
    return a == b ? cs.x() : (a == 0 ? -cs.y() : cs.y());
  }
  /// Stage i's delta u in the input's axes from its variables u' (the landing foot's axes): R_i u'.
  Vec2 step_in_input_axes(int i, const Vec2& u) const {
    const Vec2& cs = step_axes_[static_cast<size_t>(i)];
    return cs.y() == 0.0 ? u : Vec2(cs.x() * u.x() - cs.y() * u.y(), cs.y() * u.x() + cs.x() * u.y());
  }
  /// The inverse: R_i^T u.
  Vec2 step_in_swing_axes(int i, const Vec2& u) const {
    const Vec2& cs = step_axes_[static_cast<size_t>(i)];
    return cs.y() == 0.0 ? u : Vec2(cs.x() * u.x() + cs.y() * u.y(), -cs.y() * u.x() + cs.x() * u.y());
  }
  /// Terminal capture condition of axis a at the iterate v: true (and the target s = +-b_cap,a)
  /// when the last stage's end-of-step offset delta_b_{H-1,a}(v) = rhs(v) - delta_u(v) lies
  /// outside [-b_cap,a, b_cap,a]; false when inside or when the condition is off.
  bool terminal_target(const Eigen::VectorXd& v, int a, double& target) const {
    return terminal_target(v, H_ - 1, a, target);
  }
  /// The same for stage i (the term is on the last terminal_capture_stages stages, i >= capture_first_stage()).
  bool terminal_target(const Eigen::VectorXd& v, int i, int a, double& target) const;
  /// First stage with the capture term (H when the condition is off).
  int capture_first_stage() const { return capture_first_; }
  /// W_cap when the terminal capture condition is on (consistent variant), else 0.
  double terminal_weight() const { return terminal_on_ ? p_.terminal_capture_weight : 0.0; }
  /// b_cap (x, y) of the current call [m] (set_input; zero when off).
  const Vec2& terminal_bound() const { return terminal_bound_[static_cast<size_t>(H_ - 1)]; }
  /// b_cap of stage i (zero for stages without the term).
  const Vec2& terminal_bound(int i) const { return terminal_bound_[static_cast<size_t>(i)]; }
  /// The full QP's cost terms of the terminal condition at v: H and g entries of delta_b_i, i >= capture_first_stage()
  /// (2 (W_db + W_cap), -2 W_cap s when active, else 2 W_db and 0). Sets qp.hessian_changed when
  /// the diagonal changed. fill_cost() must have been called once before.
  void fill_terminal_cost(const Eigen::VectorXd& v, DenseQp& qp) const;
  /// The chain-end capture condition (NmpcParameters::lookahead_capture) of stage i, axis a, at v: true
  /// (and the target s = +-b_end) when the chain's last planned delta b^n(v) (the nonlinear chain at v's
  /// inputs) lies outside [-b_end, b_end]; *last = n - 1 (the later step's index). False when off,
  /// inside, or no later step planned.
  bool chain_capture_target(const Eigen::VectorXd& v, int i, int a, double& target, int* last = nullptr) const;
  /// Whether the chain-end capture condition is on (lookahead_capture with lookahead_steps > 0).
  bool chain_capture_on() const { return chain_capture_on_; }
  /// b_end of stage i (zero where the condition is not applied).
  const Vec2& chain_capture_bound(int i) const { return chain_bound_[static_cast<size_t>(i)]; }
  /// The full QP's delta b diagonal of the current call (2 offset_weight(), 2 later_offset_weight()); sets
  /// qp.hessian_changed when it changed. fill_cost() writes the same; fill_terminal_cost() adds W_cap after.
  void fill_offset_cost(DenseQp& qp) const;
  /// The disturbance feedforward's CMP shift [m] (NmpcParameters::disturbance_stages), added to the known
  /// CMP shift d_i of the first disturbance_stages stages by the next set_input().
  void set_disturbance_shift(const Vec2& shift) { disturbance_ = shift; }
  const Vec2& disturbance_shift() const { return disturbance_; }
  /// Replaces xi_0 = xi_err of the last set_input (the feedback phase of NmpcController).
  void set_initial_error(const Vec2& dcm_error) { xi0_ = dcm_error; }

  /// The adapted-offset term of stage i, axis a at delta_T = dT (NmpcParameters::adapted_offset): value
  /// Delta_a(dT) [m] (subtracted from the relation's right-hand side) and its slope d Delta_a / d dT [m/s];
  /// both 0 when the option is off or the stage has no stride (no single support followed by one).
  void adapted_offset_term(int i, int a, double dT, double& value, double& slope) const;
  /// Stage i's nominal stride L_i = u_next - u_i [m] used by adapted_offset (zero: no term).
  const Vec2& adapted_stride(int i) const { return stride_[static_cast<size_t>(i)]; }
  /// Nominal duration T_i of stage i's phase [s] (set_input).
  double phase_duration(int i) const { return T_[static_cast<size_t>(i)]; }

  /// The relation of stage i, axis a (0 = x, 1 = y) linearised at v.
  LinearisedRelation linearise_relation(const Eigen::VectorXd& v, int i, int a) const;
  /// The same with E_i e^{omega dT_bar} given (it is shared by both axes of a stage).
  LinearisedRelation linearise_relation(const Eigen::VectorXd& v, int i, int a, double EeT) const;
  /// E_i e^{omega dT_bar_i}: the growth factor of stage i at the iterate v.
  double stage_growth(const Eigen::VectorXd& v, int i) const;

  /// Residual of all equalities at v (4H values: dynamics x,y then end-of-step x,y per stage).
  void residual(const Eigen::VectorXd& v, Eigen::Ref<Eigen::VectorXd> out) const;
  /// Cost value at v.
  double cost(const Eigen::VectorXd& v) const;
  /// Scale of every variable for the convergence test (bound ranges, or 0.1 m / 1 rad/s^2).
  const Eigen::VectorXd& scale() const { return scale_; }

  // Stage data (for tests, the Python layer and the attribution analysis).
  const Vec2& initial_error() const { return xi0_; }
  const Vec2& dcm_ref_lever(int i) const { return r_[static_cast<size_t>(i)]; }
  double time_lever(int i) const { return E_[static_cast<size_t>(i)]; }
  double alpha() const { return alpha_; }
  double beta() const { return beta_; }
  /// Known CMP shift d_i of stage i (x, y) [m]: the loop's return PD along the torso's free motion.
  const Vec2& known_cmp_shift(int i) const { return d_[static_cast<size_t>(i)]; }
  /// The known shift in stage i's DCM-error map (x, y) [m]: d_i plus the disturbance feedforward's shift
  /// over its first disturbance_stages stages (NmpcParameters::disturbance_stages).
  Vec2 dynamics_shift(int i) const { return d_[static_cast<size_t>(i)] + dist_[static_cast<size_t>(i)]; }
  const Eigen::VectorXd& lower() const { return lb_; }
  const Eigen::VectorXd& upper() const { return ub_; }
  const NmpcParameters& parameters() const { return p_; }

 private:
  Vec2 stage_cmp(const Eigen::VectorXd& v, int i) const;
  void expand_impl(const Eigen::VectorXd& z, const Eigen::VectorXd& v, Eigen::VectorXd& out,
                   const StageRelations* lin) const;
  /// Later step j of stage i linearised at v, axis a: growth G = E^j e^{omega dT_bar}, gT = d/d delta_T^j,
  /// and the iterate's delta_T^j (dT_bar) and delta_b^{j-1} (db_prev).
  void lookahead_linearise(const Eigen::VectorXd& v, int i, int j, int a, double& G, double& gT, double& dT_bar) const;
  struct LookaheadStep {
    bool valid = false;
    Vec2 rho = Vec2::Zero();
    double E = 1.0;
  };
  NmpcParameters p_;
  int H_;
  int N_ = 0;  // lookahead_steps (consistent variant), else 0
  std::array<std::array<LookaheadStep, kMaxLookaheadSteps>, kMaxHorizon> look_{};
  bool slack_options_ = false;  // a lookahead_slack_* option is on (with N_ > 0)
  bool chain_capture_on_ = false;  // lookahead_capture with N_ > 0
  std::array<Vec2, kMaxHorizon> chain_bound_{};  // b_end per stage (zero: no term)
  std::array<Vec2, kMaxHorizon> offset_w_{};  // weight of each stage's own delta b (current call)
  std::array<std::array<Vec2, kMaxLookaheadSteps>, kMaxHorizon> later_w_{};  // weight of delta b^j
  double alpha_, beta_;
  Vec2 xi0_ = Vec2::Zero();
  std::array<Vec2, kMaxHorizon> r_{};
  std::array<double, kMaxHorizon> E_{};
  std::array<double, kMaxHorizon> T_{};        // nominal duration of each stage's phase
  std::array<Vec2, kMaxHorizon> stride_{};     // adapted_offset: nominal stride u_next - u_i (zero: no term)
  int adapted_ = 0;                            // NmpcParameters::adapted_offset (consistent, no lookahead), else 0
  std::array<Vec2, kMaxHorizon> d_{};
  Vec2 disturbance_ = Vec2::Zero();   // disturbance feedforward's CMP shift (set_disturbance_shift)
  std::array<Vec2, kMaxHorizon> dist_{};          // that shift on the stages it covers, else 0
  std::array<double, kMaxHorizon> dist_factor_{}; // 1 - e^{-omega h_i}: its weight in stage i's relation  // known CMP shift per stage (return PD), zero without it
  Eigen::Matrix2d torso_free_;         // (theta, theta') over one stage under the return PD alone
  bool predict_return_pd_ = false;
  std::array<Vec2, kMaxHorizon> step_axes_{};  // (cos phi, sin phi) of each stage's delta u axes
  bool terminal_on_ = false;            // terminal capture condition (consistent variant)
  int capture_first_ = 0;               // first stage with the capture term (H_ when off)
  std::array<Vec2, kMaxHorizon> terminal_bound_{};  // b_cap per stage of the current call
  Eigen::VectorXd lb_, ub_, scale_;
  unsigned long long generation_ = 0;  // input_generation()
};

}  // namespace dcmpc
