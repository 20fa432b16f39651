#pragma once
// The planar vector every layer uses: (x, y) positions, velocities and errors in the ground
// plane [m, m/s, ...], or (roll, pitch) pairs of torso quantities [rad, rad/s, rad/s^2].
#include <Eigen/Core>

namespace dcmpc {

using Vec2 = Eigen::Vector2d;

}  // namespace dcmpc
