#include "dcmpc/model/lipfm.hpp"

namespace dcmpc {

AxisState propagate_lipm(const AxisState& s, double cmp, double omega, double dt,
                         double external_accel) {
  const double p_eff = cmp - external_accel / (omega * omega);
  const double c = std::cosh(omega * dt);
  const double sh = std::sinh(omega * dt);
  const double dx = s.position - p_eff;
  AxisState out;
  out.position = p_eff + dx * c + (s.velocity / omega) * sh;
  out.velocity = omega * dx * sh + s.velocity * c;
  return out;
}

}  // namespace dcmpc
