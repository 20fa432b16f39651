#include "dcmpc/simulation/disturbance.hpp"

#include <cmath>
#include <limits>
#include <sstream>

namespace dcmpc {

std::string validate(const PushParameters& p, int number_of_steps, double step_duration) {
  std::ostringstream s;
  if (!std::isfinite(p.force.x()) || !std::isfinite(p.force.y()) || p.force.norm() > 1e5) {
    s << "push.force: must be finite with magnitude <= 1e5 N";
  } else if (p.start_time != -1.0 && !(p.start_time >= 0.0 && p.start_time <= 1e4)) {
    s << "push.at: must be in [0, 10000] s (walk time), got " << p.start_time;
  } else if (p.start_time < 0.0 && (p.step < 0 || p.step > number_of_steps)) {
    s << "push.step: must be in [0, " << number_of_steps << "] (steps of the walk), got " << p.step;
  } else if (p.start_time < 0.0 &&
             (!std::isfinite(p.time_in_phase) || p.time_in_phase < 0.0 || p.time_in_phase >= step_duration)) {
    s << "push.time: must be in [0, " << step_duration << ") s (time since the step began), got " << p.time_in_phase;
  } else if (!p.is_profile() && (!std::isfinite(p.duration) || p.duration < 0.0 || p.duration > 10.0)) {
    s << "push.duration: must be in [0, 10] s, got " << p.duration;
  } else if (p.is_profile()) {
    if (p.profile_fx.size() != p.profile_time.size() || p.profile_fy.size() != p.profile_time.size()) {
      s << "push.profile: time, fx and fy must have the same length";
    } else {
      for (size_t i = 0; i < p.profile_time.size(); ++i) {
        if (!std::isfinite(p.profile_time[i]) || p.profile_time[i] < 0.0 || p.profile_time[i] > 60.0 ||
            (i > 0 && p.profile_time[i] <= p.profile_time[i - 1])) {
          s << "push.profile: times must be finite, in [0, 60] s and strictly increasing (row " << i + 1 << ")";
          break;
        }
        if (!std::isfinite(p.profile_fx[i]) || !std::isfinite(p.profile_fy[i]) ||
            std::hypot(p.profile_fx[i], p.profile_fy[i]) > 1e5) {
          s << "push.profile: forces must be finite with magnitude <= 1e5 N (row " << i + 1 << ")";
          break;
        }
      }
    }
  }
  return s.str();
}

namespace {
long rectangular_ticks(const PushParameters& p, double tick) {
  return static_cast<long>(std::floor(p.duration / tick + 1e-9)) + 1;
}
double interpolate(const std::vector<double>& t, const std::vector<double>& f, double x);
}  // namespace

Disturbance::Disturbance(std::vector<PushParameters> pushes, double tick)
    : pushes_(std::move(pushes)), state_(pushes_.size()), tick_(tick),
      first_start_(std::numeric_limits<double>::quiet_NaN()) {
  for (const PushParameters& p : pushes_) {  // what force() will apply, tick by tick
    if (!is_push(p)) continue;
    if (!p.is_profile()) {
      planned_ += p.force * (static_cast<double>(rectangular_ticks(p, tick_)) * tick_);
      continue;
    }
    for (long k = 0; static_cast<double>(k) * tick_ <= p.profile_time.back() + 1e-12; ++k) {
      const double e = static_cast<double>(k) * tick_;
      planned_ += Vec2(interpolate(p.profile_time, p.profile_fx, e), interpolate(p.profile_time, p.profile_fy, e)) * tick_;
    }
  }
}

bool Disturbance::is_push(const PushParameters& p) const {
  return p.is_profile() || (p.duration > 0.0 && (p.force.x() != 0.0 || p.force.y() != 0.0));
}

bool Disturbance::push_done(size_t k) const {
  const PushParameters& p = pushes_[k];
  const Active& a = state_[k];
  if (!is_push(p) || a.finished) return true;
  if (!a.started) return false;
  if (p.is_profile()) return static_cast<double>(a.ticks) * tick_ > p.profile_time.back() + 1e-12;
  return a.ticks >= rectangular_ticks(p, tick_);
}

bool Disturbance::complete() const {
  for (size_t k = 0; k < pushes_.size(); ++k)
    if (!push_done(k)) return false;
  return true;
}

bool Disturbance::acting() const {
  for (size_t k = 0; k < pushes_.size(); ++k)
    if (state_[k].started && !push_done(k)) return true;
  return false;
}

void Disturbance::reset() {
  for (auto& a : state_) a = Active{};
  first_start_ = std::numeric_limits<double>::quiet_NaN();
  impulse_.setZero();
}

namespace {
double interpolate(const std::vector<double>& t, const std::vector<double>& f, double x) {
  if (x < t.front()) return 0.0;
  if (x > t.back()) return 0.0;
  size_t i = 1;
  while (i < t.size() && t[i] < x) ++i;
  if (i >= t.size()) return f.back();
  const double w = (x - t[i - 1]) / (t[i] - t[i - 1]);
  return f[i - 1] + w * (f[i] - f[i - 1]);
}
}  // namespace

Vec2 Disturbance::force(int phase, double time_in_phase) {
  Vec2 total = Vec2::Zero();
  for (size_t k = 0; k < pushes_.size(); ++k) {
    const PushParameters& p = pushes_[k];
    Active& a = state_[k];
    if (a.finished) continue;
    if (!is_push(p)) {
      a.finished = true;  // no push
      continue;
    }
    if (!a.started) {
      const bool due = p.start_time >= 0.0 ? now_ >= p.start_time - 1e-9
                                           : (phase == p.step + 1 && time_in_phase >= p.time_in_phase - 1e-9);
      if (due) {
        a.started = true;
        if (std::isnan(first_start_)) first_start_ = now_;
      } else {
        continue;
      }
    }
    Vec2 f;
    if (p.is_profile()) {
      const double elapsed = static_cast<double>(a.ticks) * tick_;
      if (elapsed > p.profile_time.back() + 1e-12) {
        a.finished = true;
        continue;
      }
      f = Vec2(interpolate(p.profile_time, p.profile_fx, elapsed), interpolate(p.profile_time, p.profile_fy, elapsed));
    } else {
      const long n_ticks = rectangular_ticks(p, tick_);
      if (a.ticks >= n_ticks) {
        a.finished = true;
        continue;
      }
      f = p.force;
    }
    ++a.ticks;
    total += f;
  }
  impulse_ += total * tick_;
  return total;
}

}  // namespace dcmpc
