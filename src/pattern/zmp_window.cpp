#include "dcmpc/pattern/zmp_window.hpp"

namespace dcmpc {

void fill_zmp_window(const FootstepPlan& plan, int phase, double time_in_phase, double sample_time,
                     double tick, const Vec2& frame_origin,
                     Eigen::Ref<Eigen::Matrix<double, Eigen::Dynamic, 2>> out) {
  int q = phase;
  double T = plan.duration(q);
  double tau = time_in_phase;
  const int last = plan.phase_count() - 1;
  Vec2 foot = plan.foothold(q) - frame_origin;
  const Eigen::Index n = out.rows();
  for (Eigen::Index k = 0; k < n; ++k) {
    while (tau + 0.5 * tick > T) {
      tau -= T;
      if (q < last) {
        ++q;
        T = plan.duration(q);
        foot = plan.foothold(q) - frame_origin;
      } else {
        tau = 0.0;  // hold the last foothold
        T = 1e300;
      }
      if (tau < 1e-6) tau = 0.0;
    }
    out(k, 0) = foot.x();
    out(k, 1) = foot.y();
    tau += sample_time;
  }
}

}  // namespace dcmpc
