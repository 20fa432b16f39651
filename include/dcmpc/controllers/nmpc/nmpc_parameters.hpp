#pragma once
// Parameters of the seamless-reaction NMPC (paper Sec. III, Table I). Defaults: Table I
// "flat foot", H = 15, Delta = 25 ms, variant "consistent".
//
// Weights (eq. (4); cost = sum_i xi_i' Q xi_i + sum_i v_i' R v_i, no factor 1/2):
// | parameter              | unit      | default       | range      |
// |------------------------|-----------|---------------|------------|
// | dcm_error (x, y)       | 1/m^2     | (1, 1)        | (0, 1e8]   |
// | zmp_offset (x, y)      | 1/m^2     | (10, 50)      | (0, 1e8]   |
// | step_position (x, y)   | 1/m^2     | (1, 100)      | (0, 1e8]   |
// | dcm_offset (x, y)      | 1/m^2     | (1000, 1000)  | (0, 1e8]   |
// | step_time              | 1/s^2     | 100           | (0, 1e8]   |
// | hip (roll, pitch)      | s^4/rad^2 | (0.1, 0.01)   | (0, 1e8]   |
//
// Limits (eqs. (8)-(12)):
// | parameter                     | unit     | default          | range          |
// |-------------------------------|----------|------------------|----------------|
// | zmp_offset_max (x, y)         | m        | (0.09, 0.065)    | [0, 1]         | half foot size
// | step_position_change_max (x,y)| m        | (0.3, 0.2)       | [0, 2]         |
// | hip_accel_max (roll, pitch)   | rad/s^2  | 17.4533 (1000 deg/s^2) | [0, 1000] |
// | step_time_change_min          | s        | -0.2             | [-5, 0]        |
// | step_time_change_max          | s        | 0.0              | [0, 5]         |
// | foot_speed_max (x, y)         | m/s      | (0.7, 0.6)       | [0, 100]       |
//
// Solver and model:
// | parameter            | unit | default     | range         | meaning                                 |
// |----------------------|------|-------------|---------------|-----------------------------------------|
// | variant              | -    | consistent  | enum          | consistent / reference (released code)  |
// | horizon              | -    | 15          | [1, 64]       | H stages                                |
// | stage_time           | s    | 0.025       | [1e-3, 0.2]   | Delta                                   |
// | max_sqp_iterations   | -    | 3           | [1, 200]      | SQP cap (reference variant: 101)        |
// | sqp_tolerance        | -    | 1e-5        | (0, 10]       | stop when the scaled step's inf-norm is below (reference: 2-norm of the raw step < 1) |
// | max_qp_iterations    | -    | 200         | [1, 1e5]      | cap per QP                              |
// | qp_tolerance         | -    | 1e-10       | (0, 1e-2]     | QP residual tolerance                   |
// | qp_fallback_iterations | -  | 20          | [0, 100]      | riccati backend: when a sub-QP reaches max_qp_iterations, this many interior-point iterations + one crossover sweep finish it (docs/solver.md, "The fallback"); 0 = off (the capped active-set iterate is returned) |
// | warm_start           | -    | true        | bool          | shift the previous solution (reference: cold start) |
// | time_budget          | s    | 0 (off)     | [0, 1]        | wall-clock budget per compute()/feedback() call: when spent, the last feasible SQP/QP iterate is returned with Status::kTimeBudgetExceeded (nmpc_controller.hpp) |
// | predictive_prepare   | -    | false       | bool          | prepare() also runs the SQP at the previous plan's predicted DCM error for this tick, so that feedback() starts from that plan (opt-in: changes the commands; nmpc_controller.hpp) |
// | kkt_stop             | -    | true        | bool          | consistent variant: stop the SQP as soon as the sub-QP relinearised at the new iterate provably has that iterate as its solution (no delta T moved, each at a bound with its multiplier's sign kept; NmpcFormulation::relinearised_optimum_unchanged; not with lookahead_steps > 0), instead of one more iteration that would return it again (docs/solver.md); false: the step test alone |
// | predicted_stop       | -    | true        | bool          | consistent variant: stop the SQP one iteration early when the step is small and shrinking fast enough that the next one is predicted below sqp_tolerance: after SQP iteration k >= 2 whose QP was solved, with scaled steps s_k < 3 sqp_tolerance and 30 s_k^2 / s_{k-1} < sqp_tolerance (an empirical rate test, not a proof; changes the plan by the step not taken, measured < sqp_tolerance; docs/solver.md); false: the step test (and kkt_stop) alone |
// | omega                | 1/s  | 3.641       | (0, 100]      | sqrt(g / z_c)                           |
// | cmp_per_hip_accel    | m s^2/rad | (J_x, J_y)/(m g) = 4.629e-3 | [0, 1] | CMP shift per (roll, pitch) accel |
// | return_kp            | 1/s^2| 0           | [0, 1e4]      | the loop's return-to-upright PD on the torso, which it adds |
// | return_kd            | 1/s  | 0           | [0, 1e3]      | to the hip command (0, 0: none); consistent variant: its CMP shift is predicted (docs/formulation.md §4) |
// | disable_*            | -    | false       | bool          | ablation: bounds of that strategy set to 0 |
//
// Terminal capture condition (consistent variant only; docs/formulation.md §8):
// | parameter               | unit  | default | range       | meaning                                   |
// |-------------------------|-------|---------|-------------|-------------------------------------------|
// | terminal_capture        | -     | false   | bool        | penalise the last stage's end-of-step DCM offset delta_b_{H-1} outside the capture bound b_cap (ankle range + what later steps of delta u_max can still remove) |
// | terminal_capture_weight | 1/m^2 | 1e5     | (0, 1e8]    | weight W_cap of dist(delta_b_{H-1}, [-b_cap, b_cap])^2 |
// | terminal_capture_stages | -     | 1       | [1, 64]     | K: the term is on the last K stages' delta_b (each with its own phase's b_cap; 1: the terminal condition) |
// | terminal_capture_steps  | -     | 100     | [0, 100]    | N: later steps counted in b_cap (N-step capture region; 100: the infinite-step limit to round-off) |
//
// Landing-axes step box (consistent variant; docs/formulation.md §9):
// | parameter               | unit  | default | range       | meaning                                   |
// |-------------------------|-------|---------|-------------|-------------------------------------------|
// | step_box_in_stance_axes | -     | false   | bool        | ablation: the delta u box in the stance foot's axes instead of the landing foot's |
//
// Multi-step lookahead (consistent variant; docs/formulation.md §10):
// | parameter               | unit  | default | range       | meaning                                   |
// |-------------------------|-------|---------|-------------|-------------------------------------------|
// | lookahead_steps         | -     | 0       | [0, 2]      | N: every stage also plans the N steps after its phase (their delta u (x, y) and delta T, the end-of-step relation chained analytically, delta b of each penalised); 0: off. The reference variant: 0 only |
// | lookahead_slack_at_end  | -     | false   | bool        | the slack weight w_db only on the chain's last planned delta b^j of each stage (the stage's own delta b and the intermediate delta b^j unweighted); stages with no later step planned keep w_db on their own delta b |
// | lookahead_capture       | -     | false   | bool        | the capture term W_cap dist(delta b^n, [-b_end, b_end])^2 on the chain's last planned delta b^n of the last terminal_capture_stages stages (W_cap = terminal_capture_weight, b_end: the capture bound of the steps after the chain (terminal_capture_steps of them) plus, with lookahead_capture_ankles, what the chain's own steps' ankles can remove) |
// | lookahead_capture_ankles | -    | true    | bool        | b_end credits every later step's ankle: + zmp_offset_max (E^j - 1) E^{j+1} ... E^n |
// | lookahead_slack_normalised | -  | false   | bool        | every weighted later delta b^j costs w_db / (E^1 ... E^j)^2 instead of w_db (E^l = e^{omega T_l} of the later steps' nominal durations): the offset counted back to the stage's own touchdown, so that the chain credits the later steps' delta u, delta T without a steeper terminal cost |
//
// Disturbance feedforward (consistent variant; docs/formulation.md §11):
// | parameter               | unit  | default | range       | meaning                                   |
// |-------------------------|-------|---------|-------------|-------------------------------------------|
// | disturbance_stages      | -     | 0       | [0, 64]     | K: the CMP shift s [m] that explains the last control period's DCM against the previous call's one-period prediction (on the DCM itself, not the error: the reference's own motion is no disturbance) is held over the first K stages (h_i = (K - i) Delta): in their error map and in their end-of-step relation as -s (1 - e^{-omega h_i}) E_i e^{omega dT}; restarted at every phase change; 0: off |
// | disturbance_filter_time | s     | 0       | [0, 1]      | first-order low-pass of that estimate: each call moves it by 1 - e^{-dt/tau} of the way to the last period's shift (0: no filter, the last period's shift as is) |
//
// Nominal offset of the adapted step duration (consistent variant; docs/formulation.md §12):
// | parameter               | unit  | default | range       | meaning                                   |
// |-------------------------|-------|---------|-------------|-------------------------------------------|
// | adapted_offset          | -     | 0       | [0, 2]      | delta b measured against the periodic gait's end-of-step DCM offset at the adapted duration T + delta T instead of at T (Khadiv et al. 2016): 1 = at the nominal stride L (x: L_x / (e^{omega T'} - 1); y: -L_y / (1 + e^{omega T'}), the alternating lateral stride); 2 = x at the nominal walking speed (stride L_x T'/T, the foothold L_x delta T / T nearer), y as 1; 0: off. With lookahead_steps = 0 only |
#include "dcmpc/model/vec2.hpp"

#include <Eigen/Core>
#include <string>

namespace dcmpc {

enum class NmpcVariant : int { kConsistent = 0, kReference = 1 };

/// Largest NmpcParameters::lookahead_steps.
constexpr int kMaxLookaheadSteps = 2;

struct NmpcWeights {
  Vec2 dcm_error{1.0, 1.0};
  Vec2 zmp_offset{10.0, 50.0};
  Vec2 step_position{1.0, 100.0};
  Vec2 dcm_offset{1000.0, 1000.0};
  double step_time = 100.0;
  Vec2 hip{0.1, 0.01};  ///< (roll, pitch)
};

struct NmpcLimits {
  Vec2 zmp_offset_max{0.09, 0.065};
  Vec2 step_position_change_max{0.3, 0.2};
  Vec2 hip_accel_max{17.453292519943295, 17.453292519943295};  ///< (roll, pitch)
  double step_time_change_min = -0.2;
  double step_time_change_max = 0.0;
  Vec2 foot_speed_max{0.7, 0.6};
};

struct NmpcParameters {
  NmpcVariant variant = NmpcVariant::kConsistent;
  int horizon = 15;
  double stage_time = 0.025;
  NmpcWeights weights{};
  NmpcLimits limits{};
  int max_sqp_iterations = 3;
  double sqp_tolerance = 1e-5;
  int max_qp_iterations = 200;
  double qp_tolerance = 1e-10;
  int qp_fallback_iterations = 20;  ///< riccati: interior-point iterations after the QP budget (0 = off)
  bool warm_start = true;
  double time_budget = 0.0;  ///< [s] wall-clock budget per call, 0 = off (nmpc_controller.hpp)
  bool predictive_prepare = false;  ///< prepare() solves at the predicted error (nmpc_controller.hpp)
  bool kkt_stop = true;  ///< stop the SQP when the relinearised sub-QP keeps the iterate (docs/solver.md)
  bool predicted_stop = true;  ///< stop one SQP iteration early when the next step is predicted below sqp_tolerance (docs/solver.md)
  double omega = 3.6410;
  Vec2 cmp_per_hip_accel{2.0 / (44.04 * 9.81), 2.0 / (44.04 * 9.81)};  ///< (roll -> y, pitch -> x)
  double return_kp = 0.0;  ///< [1/s^2] the loop's return PD stiffness (adds -kp theta - kd theta' to the hip)
  double return_kd = 0.0;  ///< [1/s] its damping
  bool disable_ankle = false;
  bool disable_hip = false;
  bool disable_step_position = false;
  bool disable_step_timing = false;
  /// Terminal capture condition (consistent variant; off by default): adds
  /// W_cap * dist(delta_b_{H-1,a}, [-b_cap,a, b_cap,a])^2 per axis to the cost, with
  /// b_cap,a = zmp_offset_max_a + step_position_change_max_a (1 - g^{-N}) / (g - 1),
  /// g = e^{omega (T + step_time_change_min)} (T the nominal duration of the last stage's phase,
  /// N = terminal_capture_steps; only the ankle term when no adjustable step follows).
  /// Derivation: docs/formulation.md §8.
  bool terminal_capture = false;
  double terminal_capture_weight = 1e5;  ///< [1/m^2] W_cap, range (0, 1e8]
  int terminal_capture_steps = 100;      ///< N, range [0, 100]
  int terminal_capture_stages = 1;       ///< K: the last K stages get the term, range [1, 64]
  /// Ablation: the delta u box in the stance foot's axes, ignoring ControllerInput::swing_yaw
  /// (docs/formulation.md §9). Default false: the landing foot's axes.
  bool step_box_in_stance_axes = false;
  /// Multi-step lookahead (consistent variant; docs/formulation.md §10): N in [0, kMaxLookaheadSteps]
  /// later steps per stage, each with its delta u (x, y) [m], delta T [s] and delta b [m]; 0 = off.
  int lookahead_steps = 0;
  /// With lookahead_steps > 0: w_db only on the last planned later step's delta b^j of each stage (the
  /// stage's own delta b and the intermediate ones unweighted; stages without a planned later step keep
  /// w_db on their own delta b). Default false: w_db on every delta b (docs/formulation.md §10).
  bool lookahead_slack_at_end = false;
  /// With lookahead_steps > 0: the weight of a later step's delta b^j is w_db / (E^1 ... E^j)^2 (E^l the
  /// nominal growth e^{omega T_l} of the later steps) instead of w_db. Default false.
  bool lookahead_slack_normalised = false;
  /// With lookahead_steps > 0: a capture condition on each stage's chain end (the last planned delta b^n,
  /// the last terminal_capture_stages stages): W_cap dist(delta b^n_a, [-b_end,a, b_end,a])^2, W_cap =
  /// terminal_capture_weight, b_end,a = b_cap,a of the steps after the chain (terminal_capture's bound,
  /// terminal_capture_steps, the chain's last step's nominal duration) + (lookahead_capture_ankles)
  /// zmp_offset_max_a sum_j (E^j - 1) E^{j+1} ... E^n (the chain's later steps' ankles at their limit).
  /// Independent of terminal_capture (which is on the stage's own delta b). Default false.
  bool lookahead_capture = false;
  bool lookahead_capture_ankles = true;  ///< see lookahead_capture
  /// Disturbance feedforward (consistent variant; docs/formulation.md §11; 0 = off, range [0, 64]): the
  /// DCM's unexplained change over the last control period, as a CMP shift [m], held over the first K
  /// stages of the next call's plan.
  int disturbance_stages = 0;
  /// Time constant tau [s] of a first-order low-pass on the disturbance estimate (default 0 = none,
  /// range [0, 1]): each call moves the estimate by 1 - e^{-dt/tau} towards the shift that explains
  /// the last control period (dt = the input's control_period).
  double disturbance_filter_time = 0.0;
  /// Nominal end-of-step DCM offset of the adapted step duration (consistent variant; docs/formulation.md §12;
  /// range [0, 2], 0 = off): every stage's delta b is taken against b_nom(T + delta T) - b_nom(T) of the
  /// periodic gait with the stage's nominal stride L = u_next - u (1: the stride kept; 2: the forward stride
  /// scaled to keep the walking speed, L_x (T + delta T) / T, its foothold change L_x delta T / T included),
  /// b_nom,x = L_x / (e^{omega T} - 1), b_nom,y = -L_y / (1 + e^{omega T}). Needs lookahead_steps = 0.
  int adapted_offset = 0;

  /// The released code's settings (H = 20, cold start, ||dv|| < 1, at most 101 QPs).
  static NmpcParameters reference_defaults();
};

/// Empty when valid, else a one-line message naming the field (prefix "controller.").
std::string validate(const NmpcParameters& p);

}  // namespace dcmpc
