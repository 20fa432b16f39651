#pragma once
// LIPFM: linear inverted pendulum with flywheel, per horizontal axis (paper eq. (1), (2)):
//   x'' = omega^2 (x - p_cmp),   p_cmp = p_zmp + J theta'' / (m g),   xi = x + x'/omega.
// The DCM then obeys xi' = omega (xi - p_cmp).
#include <cmath>

namespace dcmpc {

/// Position [m] and velocity [m/s] of the COM along one axis.
struct AxisState {
  double position = 0.0;
  double velocity = 0.0;
};

/// DCM xi = x + x'/omega [m].
inline double dcm(const AxisState& s, double omega) { return s.position + s.velocity / omega; }

/// Exact solution of x'' = omega^2 (x - p) + a over a duration dt with the CMP p [m] and an
/// external acceleration a [m/s^2] held constant (closed form, no numerical integration):
///   x(t) = p_eff + (x0 - p_eff) cosh(omega t) + (v0/omega) sinh(omega t),  p_eff = p - a/omega^2
///   v(t) = omega (x0 - p_eff) sinh(omega t) + v0 cosh(omega t)
AxisState propagate_lipm(const AxisState& s, double cmp, double omega, double dt,
                         double external_accel = 0.0);

/// DCM after a duration dt under a constant CMP (exact): xi(t) = p + (xi0 - p) e^{omega t}.
inline double propagate_dcm(double xi0, double cmp, double omega, double dt) {
  return cmp + (xi0 - cmp) * std::exp(omega * dt);
}

}  // namespace dcmpc
