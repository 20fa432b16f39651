// Per-tick NMPC solve time over the default pushed walk (200 N forward, 0.05 s, start of step 2),
// C++ only (no Python): the driver of benchmarks/native_build.sh.
//
//   nmpc_walk_timing [H=15] [walks=5]   prints one JSON object: median/p90/p99/max [us] over all
//                                        controller calls of all walks, and the per-walk medians.
#include "dcmpc/controllers/nmpc/nmpc_controller.hpp"
#include "dcmpc/simulation/walking_loop.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <vector>

using namespace dcmpc;

static double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const double pos = q / 100.0 * static_cast<double>(v.size() - 1);
  const size_t i = static_cast<size_t>(pos);
  const double f = pos - static_cast<double>(i);
  return i + 1 < v.size() ? v[i] * (1.0 - f) + v[i + 1] * f : v[i];
}

int main(int argc, char** argv) {
  const int H = argc > 1 ? std::atoi(argv[1]) : 15;
  const int walks = argc > 2 ? std::atoi(argv[2]) : 5;
  RobotParameters robot;
  GaitParameters gait;
  PushParameters push;  // defaults: 200 N forward, step 2, 0.05 s
  LoopSettings settings;
  std::vector<double> all, medians;
  bool recovered = true;
  for (int w = 0; w < walks; ++w) {
    NmpcParameters p;
    p.horizon = H;
    p.omega = robot.omega();
    NmpcController controller(p);
    WalkingSimulation sim(robot, gait, {push}, settings, controller);
    const SimulationSummary& s = sim.run();
    recovered = recovered && s.recovered();
    const SignalLog& log = sim.log();
    const int col = log.index("solve_time_us"), cols = log.channel_count();
    const long every = std::max(1L, static_cast<long>(settings.control_period / settings.tick + 0.5));
    std::vector<double> t;
    for (long r = 0; r < log.rows(); r += every) t.push_back(log.data()[r * cols + col]);
    medians.push_back(percentile(t, 50));
    all.insert(all.end(), t.begin(), t.end());
  }
  std::printf("{\"horizon\": %d, \"walks\": %d, \"calls\": %zu, \"recovered\": %s, \"median_us\": %.3f, "
              "\"p90_us\": %.3f, \"p99_us\": %.3f, \"max_us\": %.3f, \"walk_medians_us\": [",
              H, walks, all.size(), recovered ? "true" : "false", percentile(all, 50), percentile(all, 90),
              percentile(all, 99), *std::max_element(all.begin(), all.end()));
  for (size_t i = 0; i < medians.size(); ++i) std::printf("%s%.3f", i ? ", " : "", medians[i]);
  std::printf("]}\n");
  return 0;
}
