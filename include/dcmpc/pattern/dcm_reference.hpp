#pragma once
// DCM reference over the NMPC horizon (released code: dcmRefWindow.m, stepTimeRefHorizon.m).
// From the current 1 kHz cart-table reference state, a preview controller with the horizon's
// sampling (25 ms) is simulated forward; stage j (j = 0..H-1) holds the reference DCM
// xi_ref(t + j Delta) ~ c + c'/omega of the predicted state before its update (an estimate:
// the 25 ms predictor differs from the 1 kHz controller by up to ~3 cm in the default walk,
// see tests/cpp/test_dcm_reference.cpp), the phase and the
// time in that phase, the phase's reference ZMP (foothold) and its nominal duration.
//
// | parameter         | unit | default      | allowed range | meaning                                      |
// |-------------------|------|--------------|---------------|----------------------------------------------|
// | horizon           | -    | 15           | [1, 64]       | number of stages H                           |
// | stage_time        | s    | 0.025        | [1e-3, 0.2]   | Delta, the horizon's sampling                |
// | integrator_scale  | -    | tick/Delta   | [0, 1]        | factor applied to the 1 kHz integrator before|
// |                   |      |              |               | it enters the 25 ms predictor (released code:|
// |                   |      |              |               | 1, a unit mismatch; tick/Delta converts it)  |
#include "dcmpc/pattern/footstep_plan.hpp"
#include "dcmpc/pattern/preview_control.hpp"

#include <array>

namespace dcmpc {

constexpr int kMaxHorizon = 64;
/// Capacity of HorizonReference's phase table (the phases from the first stage's on).
constexpr int kMaxPhaseTable = 8;

/// Reference quantities of every horizon stage. Fixed capacity, no allocation.
struct HorizonReference {
  HorizonReference();  ///< all stages zero (Eigen vectors are not zeroed by {})
  int length = 0;                                 ///< number of valid stages H
  double stage_time = 0.025;                      ///< Delta [s]
  std::array<Vec2, kMaxHorizon> dcm{};            ///< xi_ref at the stage's start [m, world]
  std::array<Vec2, kMaxHorizon> foothold{};       ///< reference ZMP of the stage's phase [m, world]
  std::array<int, kMaxHorizon> phase{};           ///< phase index of the stage
  std::array<double, kMaxHorizon> time_in_phase{};///< time since that phase began [s]
  std::array<double, kMaxHorizon> step_duration{};///< nominal duration of that phase [s]
  /// That phase is an intermediate double support (a Footstep::double_support; not the initial or
  /// the final one): its end lands no foot, so the NMPC plans no step change for it. Default false.
  std::array<bool, kMaxHorizon> double_support{};
  /// Phase table: the phases phase[0], phase[0] + 1, ... (up to kMaxPhaseTable, not past the last
  /// phase), which the NMPC's multi-step lookahead (NmpcParameters::lookahead_steps) reads for the
  /// steps after a stage's phase. phase_table_length = 0 (default): no table (the lookahead then
  /// plans no later step).
  int phase_table_length = 0;                         ///< [0, kMaxPhaseTable]
  std::array<Vec2, kMaxPhaseTable> phase_foothold{};  ///< reference ZMP (foothold) of phase phase[0] + k [m, world]
  std::array<double, kMaxPhaseTable> phase_duration{};///< nominal duration of phase phase[0] + k [s], (0, 10]
  std::array<bool, kMaxPhaseTable> phase_double_support{};  ///< phase phase[0] + k is an intermediate double support
};

class DcmReferenceWindow {
 public:
  /// gains: preview gains at the stage time (25 ms). tick: the loop's control period.
  DcmReferenceWindow(PreviewGains gains, double omega, double tick, double integrator_scale);

  /// Fills `out` with `horizon` stages starting at the current reference state `now`, which is
  /// expressed in the walk's frame (world minus frame_origin); `out` is in world coordinates.
  void compute(const FootstepPlan& plan, int phase, double time_in_phase, const CartTableState& now,
               const Vec2& frame_origin, int horizon, HorizonReference& out);

  const PreviewGains& gains() const { return gains_; }

 private:
  PreviewGains gains_;
  double omega_;
  double tick_;
  double integrator_scale_;
  Eigen::Matrix<double, Eigen::Dynamic, 2> window_;  // sized at construction
};

}  // namespace dcmpc
