#pragma once
// Pushes: rectangular (force, step, time since that step began, duration) or a force profile
// (samples of time since the push began, fx, fy; linear interpolation, zero after the last
// sample). A push starts on the first tick of phase step+1 with t_s >= time_in_phase (released code
// section 8.5) and, once started, continues across phase changes. A rectangular push lasts
// floor(duration/tick) + 1 ticks as in the released code (0.05 s -> 51 ticks at 1 ms, i.e. 2 %
// more impulse than F * duration; the applied impulse is reported). A rectangular push with
// duration 0 or zero force is no push at all (it never starts).
//
// | parameter     | unit | default     | allowed range               |
// |---------------|------|-------------|-----------------------------|
// | force         | N    | (200, 0)    | finite, |F| <= 1e5           |
// | step          | -    | 2           | [0, number_of_steps]        |
// | start_time    | s    | -1 (unused) | -1 or [0, 1e4]: absolute walk time of the push's start |
// | time_in_phase  | s    | 0.0         | [0, step_duration)          |
// | duration      | s    | 0.05        | [0, 10] (rectangular)       |
// | profile_*     | s, N | empty       | times increasing, >= 0      |
#include "dcmpc/model/vec2.hpp"

#include <Eigen/Core>
#include <string>
#include <vector>

namespace dcmpc {

struct PushParameters {
  Vec2 force{200.0, 0.0};
  int step = 2;
  double time_in_phase = 0.0;
  double duration = 0.05;
  double start_time = -1.0;  ///< >= 0: the push starts at this walk time [s] (step, time_in_phase unused)
  std::vector<double> profile_time;  ///< non-empty: a profile push (force ignored)
  std::vector<double> profile_fx;
  std::vector<double> profile_fy;
  bool is_profile() const { return !profile_time.empty(); }
};

/// Empty when valid, else a one-line message naming the field and its range.
std::string validate(const PushParameters& p, int number_of_steps, double step_duration);

class Disturbance {
 public:
  explicit Disturbance(std::vector<PushParameters> pushes, double tick);
  /// Force to apply on this tick [N] (advances the internal push counters).
  Vec2 force(int phase, double time_in_phase);
  /// Impulse applied so far [N s].
  Vec2 applied_impulse() const { return impulse_; }
  /// Impulse of every push applied in full, as the loop samples it [N s] (fixed at construction).
  Vec2 planned_impulse() const { return planned_; }
  /// Every push has been applied in full (a push that never started, or is still going, is not).
  bool complete() const;
  /// A push has started and is not complete yet.
  bool acting() const;
  /// Time of the first tick of the first push that started (NaN if none) [s since the walk began].
  double first_start_time() const { return first_start_; }
  void set_time(double t) { now_ = t; }
  void reset();

 private:
  struct Active {
    bool started = false;
    bool finished = false;
    long ticks = 0;
  };
  std::vector<PushParameters> pushes_;
  std::vector<Active> state_;
  double tick_;
  double now_ = 0.0;
  double first_start_;
  Vec2 impulse_ = Vec2::Zero();
  Vec2 planned_ = Vec2::Zero();
  bool is_push(const PushParameters& p) const;
  bool push_done(size_t k) const;
};

}  // namespace dcmpc
