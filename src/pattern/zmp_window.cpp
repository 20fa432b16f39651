#include "dcmpc/pattern/zmp_window.hpp"

namespace dcmpc {

void fill_zmp_window(const FootstepPlan& plan, int phase, double time_in_phase, double sample_time,
                     double tick, const Vec2& frame_origin,
                     Eigen::Ref<Eigen::Matrix<double, Eigen::Dynamic, 2>> out) {
  int q = phase;
  double T = plan.duration(q);
  double tau = time_in_phase;
  const int last = plan.phase_count() - 1;
  for (Eigen::Index k = 0; k < out.rows(); ++k) {
    while (tau + 0.5 * tick > T) {
      tau -= T;
      if (q < last) {
        ++q;
        T = plan.duration(q);
      } else {
        tau = 0.0;  // hold the last foothold
        T = 1e300;
      }
      if (tau < 1e-6) tau = 0.0;
    }
    out.row(k) = (plan.foothold(q) - frame_origin).transpose();
    tau += sample_time;
  }
}

}  // namespace dcmpc
