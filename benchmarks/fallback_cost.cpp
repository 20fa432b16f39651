// What the QP fallback costs (docs/solver.md, "The fallback"): sub-QPs of the reference replay set
// (benchmarks/replay_sets.hpp) at horizon H, taken from the controller as it solves them
// (NmpcController::set_sub_qp_observer, every k-th), solved again cold by the Riccati active set
//   (a) with a budget of 1 iteration and no fallback: one full Riccati sweep (backward over all H
//       stages + forward pass) and the ratio test / projected-step candidates of that iteration;
//   (b) with a budget of 1 and the fallback of K interior-point iterations (+ crossover);
//   (c) without a budget (to optimality): time / iterations = the cost of one active-set iteration.
// Each timing is the fastest of R repeats (steady_clock), pin with taskset. Prints one JSON object:
// median and max over the sampled QPs of (a), (b), (b - a) / K per interior-point iteration, (c) per
// iteration, the fallback's paths, and the largest residual of an interior-point answer.
//
//   fallback_cost [H=15] [K=20] [every=10] [R=5]
#include "dcmpc/controllers/nmpc/formulation.hpp"
#include "dcmpc/controllers/nmpc/nmpc_controller.hpp"
#include "replay_sets.hpp"
#include "solvers/riccati_box_qp.hpp"  // private to the core (src/)

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <vector>

using namespace dcmpc;
using namespace dcmpc::nmpc;

namespace {
struct Collect {
  int every = 10;
  long long seen = 0;
  std::vector<std::unique_ptr<NmpcStageQp>> qps;
  static void observe(void* ctx, const SubQpReport& r) {
    auto& c = *static_cast<Collect*>(ctx);
    if (!r.qp || c.seen++ % c.every != 0) return;
    c.qps.push_back(std::make_unique<NmpcStageQp>(*static_cast<const NmpcStageQp*>(r.qp)));
  }
};
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}
double maxv(const std::vector<double>& v) { return v.empty() ? 0.0 : *std::max_element(v.begin(), v.end()); }
}  // namespace

int main(int argc, char** argv) {
  const int H = argc > 1 ? std::atoi(argv[1]) : 15;
  const int K = argc > 2 ? std::atoi(argv[2]) : 20;
  const int every = argc > 3 ? std::max(1, std::atoi(argv[3])) : 10;
  const int R = argc > 4 ? std::max(1, std::atoi(argv[4])) : 5;
  dcmpc_bench::RecordedSet set = dcmpc_bench::record_set(H, false);
  Collect col;
  col.every = every;
  {
    NmpcParameters p;
    p.horizon = H;
    p.omega = RobotParameters{}.omega();
    NmpcController ctl(p);
    ctl.set_sub_qp_observer(&Collect::observe, &col);
    for (const RecordedProblem& pr : set.problems) {
      ControllerOutput o;
      ctl.compute(pr.input, o);
    }
  }
  auto solver = std::make_unique<RiccatiBoxQpSolver<2, kReducedStageSize, kMaxHorizon>>();
  auto time_solve = [&](const NmpcStageQp& qp, int budget, int k, StagewiseStatus& st) {
    solver->set_fallback_iterations(k);
    double best = 1e300;
    for (int r = 0; r < R; ++r) {
      const auto t0 = std::chrono::steady_clock::now();
      st = solver->solve(qp, budget, false);
      best = std::min(best, std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
    }
    return best;
  };
  std::vector<double> one, fb, per_ip, per_it;
  int crossover = 0, interior = 0, within = 0, it_max = 0;
  double worst_res = 0.0;
  for (const auto& q : col.qps) {
    StagewiseStatus st;
    const double t1 = time_solve(*q, 1, 0, st);
    const double tf = time_solve(*q, 1, K, st);
    const StagewisePath path = solver->path();
    if (path == StagewisePath::kActiveSet) ++within;
    else if (path == StagewisePath::kCrossover) ++crossover;
    else {
      ++interior;
      worst_res = std::max(worst_res, solver->fallback_residual());
    }
    const double tc = time_solve(*q, 100000, 0, st);
    const int its = solver->iterations();
    it_max = std::max(it_max, its);
    one.push_back(t1);
    if (path != StagewisePath::kActiveSet) {
      fb.push_back(tf);
      per_ip.push_back((tf - t1) / K);
    }
    per_it.push_back(tc / its);
  }
  std::printf("{\"horizon\": %d, \"K\": %d, \"qps\": %zu, \"repeats\": %d, \"one_iteration_us\": {\"median\": %.2f, \"max\": %.2f}, "
              "\"budget1_fallback_us\": {\"median\": %.2f, \"max\": %.2f}, \"per_ip_iteration_us\": {\"median\": %.2f, \"max\": %.2f}, "
              "\"per_active_set_iteration_us\": {\"median\": %.2f, \"max\": %.2f}, \"cold_iterations_max\": %d, "
              "\"paths\": {\"solved_in_1\": %d, \"crossover\": %d, \"interior_point\": %d}, \"interior_point_residual_max\": %.3g}\n",
              H, K, col.qps.size(), R, median(one), maxv(one), median(fb), maxv(fb), median(per_ip), maxv(per_ip),
              median(per_it), maxv(per_it), it_max, within, crossover, interior, worst_res);
  return 0;
}
