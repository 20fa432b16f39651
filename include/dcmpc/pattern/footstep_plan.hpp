#pragma once
// Footstep plan and gait phases of the pattern-based walker (released code: zmpTotal.m,
// stepTimeTotal.m, checkStepEnd.m).
//
// Phases (0-based here; the released code counts from 1):
//   phase 0            initial double support, reference ZMP at the centre between the feet;
//   phase 1            step 0, the half step (support foot on the side opposite the first swing foot);
//   phase k+1          step k (k = 1 .. N-1 are full steps, step N the closing half step);
//   phase N+2          final double support, reference ZMP back at the centre line.
// "The 2nd step" of the paper (starts about 2.1 s into the default walk) is step 2 = phase 3.
//
// | parameter          | unit | default | allowed range | meaning                                  |
// |--------------------|------|---------|---------------|------------------------------------------|
// | number_of_steps    | -    | 8       | [2, 200]      | N, steps after the initial half step     |
// | step_length        | m    | 0.15    | [-1, 1]       | forward stride L (full steps)            |
// | step_width         | m    | 0.22    | (0, 1]        | lateral distance between footholds W     |
// | step_duration      | s    | 0.7     | [0.2, 5]      | nominal duration T of every phase        |
// | first_swing_left   | -    | true    | bool          | the first swing foot is the left foot    |
// | origin             | m    | (0, 0)  | finite        | world position of the walk's start centre|
// | pelvis_width       | m    | robot   | (0, 2]        | foot spacing at rest (from the robot)    |
#include "dcmpc/model/vec2.hpp"

#include <Eigen/Core>
#include <string>
#include <vector>

namespace dcmpc {

struct GaitParameters {
  int number_of_steps = 8;
  double step_length = 0.15;
  double step_width = 0.22;
  double step_duration = 0.7;
  bool first_swing_left = true;
  Vec2 origin{0.0, 0.0};
};

std::string validate(const GaitParameters& g);

enum class Support : int { kDouble = 0, kLeft = 1, kRight = 2 };

/// The footstep (reference ZMP) table and the nominal phase durations. Memory is allocated at
/// construction only; shifting the footholds (step adaptation) does not allocate.
class FootstepPlan {
 public:
  FootstepPlan(const GaitParameters& gait, double pelvis_width);

  int phase_count() const { return static_cast<int>(footholds_.size()); }
  /// Phase index of step k (step 0 = the half step): k + 1.
  static int phase_of_step(int step) { return step + 1; }

  /// Reference ZMP of a phase: the support foot in single support, the centre in double support.
  const Vec2& foothold(int phase) const { return footholds_[static_cast<size_t>(clamp_phase(phase))]; }
  double duration(int phase) const { return durations_[static_cast<size_t>(clamp_phase(phase))]; }
  Support support(int phase) const;
  /// Nominal start time of a phase in an unadapted walk [s].
  double nominal_start_time(int phase) const;
  /// Total nominal duration of the walk [s].
  double nominal_total_time() const { return nominal_start_time(phase_count()); }

  /// Add delta to the footholds of all phases >= first_phase (touchdown pattern shift).
  void shift_from(int first_phase, const Vec2& delta);

  /// Positions of the left and right foot at rest before the walk starts.
  Vec2 initial_left_foot() const { return initial_left_; }
  Vec2 initial_right_foot() const { return initial_right_; }
  /// Where the swing foot of the last single-support phase lands: beside the last support foot.
  Vec2 final_swing_target() const;

  const GaitParameters& gait() const { return gait_; }
  double pelvis_width() const { return pelvis_width_; }

 private:
  int clamp_phase(int phase) const;
  GaitParameters gait_;
  double pelvis_width_;
  std::vector<Vec2> footholds_;
  std::vector<double> durations_;
  std::vector<Support> support_;
  Vec2 initial_left_, initial_right_;
};

}  // namespace dcmpc
