#include "dcmpc/model/torso.hpp"

#include <algorithm>
#include <cmath>

namespace dcmpc {

AccelInterval torso_accel_interval(double angle, double velocity, double angle_min, double angle_max,
                                   double velocity_max, double accel_max, double dt) {
  // Braking distance argument: from angle q with velocity v the torso can still stop before the
  // limit if v <= sqrt(2 a_max (q_max - q)).
  const double hi = std::min({accel_max, (velocity_max - velocity) / dt,
                              (std::sqrt(2.0 * accel_max * std::max(angle_max - angle, 0.0)) - velocity) / dt});
  const double lo = std::max({-accel_max, (-velocity_max - velocity) / dt,
                              (-std::sqrt(2.0 * accel_max * std::max(angle - angle_min, 0.0)) - velocity) / dt});
  if (lo > hi) {  // contradictory limits (e.g. outside the angle range): brake as hard as allowed
    const double brake = std::clamp(-velocity / dt, -accel_max, accel_max);
    return {brake, brake};
  }
  return {lo, hi};
}

}  // namespace dcmpc
