#include "dcmpc/pattern/swing_foot.hpp"

#include <algorithm>

namespace dcmpc {

Eigen::Vector3d swing_foot_position(const Eigen::Vector2d& start, const Eigen::Vector2d& target,
                                    double time_in_phase, double step_duration, double tick,
                                    double lift_height) {
  const double span = std::max(step_duration - tick, tick);
  const double s = std::clamp(time_in_phase / span, 0.0, 1.0);
  const Eigen::Vector3d p0(start.x(), start.y(), 0.0);
  const Eigen::Vector3d p3(target.x(), target.y(), 0.0);
  const Eigen::Vector2d mid = 0.5 * (start + target);
  const Eigen::Vector3d p12(mid.x(), mid.y(), lift_height);
  const double u = 1.0 - s;
  return u * u * u * p0 + 3.0 * u * u * s * p12 + 3.0 * u * s * s * p12 + s * s * s * p3;
}

}  // namespace dcmpc
