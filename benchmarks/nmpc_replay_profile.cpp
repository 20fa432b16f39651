// Per-call cost of the NMPC (C++ only, no Python): the replay set of `dcmpc bench` (every 20th
// controller call of a nominal walk and of three pushed walks: 470 N forward at step 2, t = 0;
// 320 N +y at step 2, t = 0.1 s; 320 N -y at step 3, t = 0.2 s; all 0.05 s) and the default pushed
// walk (200 N forward, step 2, t = 0). Per call: wall time (steady_clock) and, where the kernel
// allows it (perf_event_open, user space only), the retired instructions, which do not depend on
// what else runs on the machine. The profiling driver of docs/benchmarks.md ("Where the time goes").
//
//   nmpc_replay_profile [H=15] [repeats=3] [calls.csv|-] [kkt_stop=1] [backend=riccati|active-set]
//                       [set=reference|ceiling] [disturbance_stages=default]
//     prints one JSON object (replay and walk: median/p90/p99/max of time [us] and instructions,
//     SQP/QP iterations per call, subqp_it_median/p99/max = per call the largest sub-QP's QP
//     iterations (max: over all sub-QPs), subqp_capped = sub-QPs stopped by the QP iteration
//     budget (-1: the core does not report these); replay also max_of_min_us = the largest over
//     problems of each problem's fastest repeat, the worst case without preemption). set=ceiling
//     records the second set instead: the same recording (every 20th call, 0.05 s pushes) of four
//     walks pushed near the ceiling (95 % of the 21-point map's largest recovered pushes: 560 N +x
//     at step 2, t = 0; 840 N +x at t = 0.4 s; 620 N +y at 0.4 s; 520 N -y at 0.5 s;
//     recorded_walk_recovered says which of them this loop recovers); with calls.csv, one line per replayed
//     call of the first repeat: index, phase change, time_us, instructions, sqp, qp, status and
//     the stage-0 command. kkt_stop=0 times the controller with
//     NmpcParameters::kkt_stop off (ignored by a core without that parameter); backend: the QP
//     backend of the replayed controller (the problems are recorded with the default one).
//     disturbance_stages: NmpcParameters::disturbance_stages of the recording and the timed
//     controller (default: the parameter's default). With K > 0 every replayed call first gets the
//     recording controller's disturbance estimate of that call (RecordedProblem::disturbance_estimate,
//     NmpcController::set_disturbance_estimate), as dcmpc bench does: the replayed problems are 20
//     control periods apart, and the estimator would read their DCM jump as a disturbance.
//   With DCMPC_REPLAY_SOLUTIONS=FILE, the full plan (NmpcController::solution(), every stage) after
//   each replayed call of the first repeat goes to FILE, one line per call (%.17g): the input of
//   benchmarks/compare_replay_solutions.py, which compares two builds' plans.
//   Instruction counts on machines without a PMU: under callgrind, compute() alone is collected
//   (valgrind --tool=callgrind --collect-atstart=no ...); with DCMPC_CALLGRIND_PER_CALL=1 and
//   --combine-dumps=yes every call is one dump ("totals:" line per call, in call order: replay
//   calls of all repeats, then the walk's calls).
#include "dcmpc/controllers/nmpc/nmpc_controller.hpp"
#include "dcmpc/simulation/recording_controller.hpp"
#include "dcmpc/simulation/walking_loop.hpp"
#include "replay_sets.hpp"

#include <linux/perf_event.h>
#include <sys/ioctl.h>
#include <sys/syscall.h>
#include <unistd.h>

#if __has_include(<valgrind/callgrind.h>)
#include <valgrind/callgrind.h>
#define DCMPC_HAVE_CALLGRIND 1
#endif

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

using namespace dcmpc;

namespace {

/// Retired user-space instructions of this thread (perf_event_open); -1 when unavailable.
class InstructionCounter {
 public:
  InstructionCounter() {
    perf_event_attr a;
    std::memset(&a, 0, sizeof(a));
    a.type = PERF_TYPE_HARDWARE;
    a.size = sizeof(a);
    a.config = PERF_COUNT_HW_INSTRUCTIONS;
    a.disabled = 0;
    a.exclude_kernel = 1;
    a.exclude_hv = 1;
    fd_ = static_cast<int>(syscall(SYS_perf_event_open, &a, 0, -1, -1, 0));
  }
  ~InstructionCounter() {
    if (fd_ >= 0) close(fd_);
  }
  long long read_count() const {
    long long v = -1;
    if (fd_ < 0 || ::read(fd_, &v, sizeof(v)) != sizeof(v)) return -1;
    return v;
  }

 private:
  int fd_ = -1;
};

struct Call {
  double time_us;
  long long instructions;
  int sqp, qp, status;
  int qp_max, qp_capped;  // the call's largest sub-QP (QP iterations), sub-QPs stopped by the QP budget
};

// ControllerOutput::qp_iterations_max / qp_capped where the core has them (-1 otherwise)
template <class O>
auto qp_max_of(const O& o, int) -> decltype(o.qp_iterations_max, int()) { return o.qp_iterations_max; }
template <class O>
int qp_max_of(const O&, long) { return -1; }
template <class O>
auto qp_capped_of(const O& o, int) -> decltype(o.qp_capped, int()) { return o.qp_capped; }
template <class O>
int qp_capped_of(const O&, long) { return -1; }

/// Times (and counts) each compute() of the wrapped controller.
class TimedController final : public Controller {
 public:
  TimedController(Controller& inner, const InstructionCounter& ic, std::vector<Call>& calls)
      : inner_(inner), ic_(ic), calls_(calls) {}
  const char* name() const noexcept override { return inner_.name(); }
  void reset() noexcept override { inner_.reset(); }
  int horizon_length() const noexcept override { return inner_.horizon_length(); }
  Status compute(const ControllerInput& in, ControllerOutput& out) noexcept override {
    const long long i0 = ic_.read_count();
#ifdef DCMPC_HAVE_CALLGRIND
    CALLGRIND_TOGGLE_COLLECT;
#endif
    const auto t0 = std::chrono::steady_clock::now();
    const Status s = inner_.compute(in, out);
    const auto t1 = std::chrono::steady_clock::now();
#ifdef DCMPC_HAVE_CALLGRIND
    CALLGRIND_TOGGLE_COLLECT;
    if (per_call_dump) CALLGRIND_DUMP_STATS;
#endif
    const long long i1 = ic_.read_count();
    calls_.push_back({std::chrono::duration<double, std::micro>(t1 - t0).count(), i0 >= 0 ? i1 - i0 : -1,
                      out.sqp_iterations, out.qp_iterations, static_cast<int>(s), qp_max_of(out, 0),
                      qp_capped_of(out, 0)});
    return s;
  }

 private:
  static inline bool per_call_dump = std::getenv("DCMPC_CALLGRIND_PER_CALL") != nullptr;
  Controller& inner_;
  const InstructionCounter& ic_;
  std::vector<Call>& calls_;
};

// NmpcParameters::kkt_stop where the core has it (so that this driver also builds against
// older cores for before/after runs)
template <class P>
auto set_kkt_stop(P& p, bool on, int) -> decltype(p.kkt_stop = on, void()) { p.kkt_stop = on; }
template <class P>
void set_kkt_stop(P&, bool, long) {}

double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const double pos = q / 100.0 * static_cast<double>(v.size() - 1);
  const size_t i = static_cast<size_t>(pos);
  const double f = pos - static_cast<double>(i);
  return i + 1 < v.size() ? v[i] * (1.0 - f) + v[i + 1] * f : v[i];
}

void print_stats(const char* key, const std::vector<Call>& calls, double max_of_min = -1.0) {
  std::vector<double> t, ins, sqp, qp, qpm;
  long long capped = 0;
  for (const Call& c : calls) {
    t.push_back(c.time_us);
    ins.push_back(static_cast<double>(c.instructions));
    sqp.push_back(c.sqp);
    qp.push_back(c.qp);
    qpm.push_back(c.qp_max);
    capped += c.qp_capped;
  }
  std::printf("\"%s\": {\"calls\": %zu, \"median_us\": %.2f, \"p90_us\": %.2f, \"p99_us\": %.2f, \"p999_us\": %.2f, \"max_us\": %.2f, "
              "\"instr_median\": %.0f, \"instr_p90\": %.0f, \"instr_p99\": %.0f, \"instr_max\": %.0f, "
              "\"instr_mean\": %.0f, \"sqp_median\": %.0f, \"sqp_max\": %.0f, \"qp_median\": %.0f, \"qp_p99\": %.0f, "
              "\"qp_max\": %.0f, \"subqp_it_median\": %.0f, \"subqp_it_p99\": %.0f, \"subqp_it_max\": %.0f, "
              "\"subqp_capped\": %lld%s",
              key, calls.size(), percentile(t, 50), percentile(t, 90), percentile(t, 99), percentile(t, 99.9),
              *std::max_element(t.begin(), t.end()), percentile(ins, 50), percentile(ins, 90), percentile(ins, 99),
              *std::max_element(ins.begin(), ins.end()),
              [&] { double s = 0; for (double x : ins) s += x; return s / static_cast<double>(ins.size()); }(),
              percentile(sqp, 50), *std::max_element(sqp.begin(), sqp.end()), percentile(qp, 50),
              percentile(qp, 99), *std::max_element(qp.begin(), qp.end()), percentile(qpm, 50), percentile(qpm, 99),
              *std::max_element(qpm.begin(), qpm.end()), calls[0].qp_capped < 0 ? -1LL : capped,
              max_of_min >= 0.0 ? "" : "}");
  if (max_of_min >= 0.0) std::printf(", \"max_of_min_us\": %.2f}", max_of_min);
}

#ifdef DCMPC_HAVE_SUB_QP_OBSERVER
/// Per sub-QP of the replay (NmpcController::set_sub_qp_observer): the solver time and counts.
struct SubQpLog {
  size_t call = 0;  // the replayed problem the next sub-QPs belong to
  int index = 0;    // sub-QP index within that call
  struct Entry { size_t call; int index; double us; int iterations, path, projected, rejected, costs; };
  std::vector<Entry> entries;
  static void observe(void* ctx, const SubQpReport& r) {
    auto& log = *static_cast<SubQpLog*>(ctx);
    log.entries.push_back({log.call, log.index++, r.solve_us, r.iterations, r.path, r.projected_steps,
                           r.projected_rejected, r.cost_evaluations});
  }
};
#endif

}  // namespace

int main(int argc, char** argv) {
  const int H = argc > 1 ? std::atoi(argv[1]) : 15;
  const int repeats = argc > 2 ? std::max(1, std::atoi(argv[2])) : 3;
  const char* csv = argc > 3 && std::strcmp(argv[3], "-") != 0 ? argv[3] : nullptr;
  const bool kkt_stop = argc > 4 ? std::atoi(argv[4]) != 0 : true;
  const QpBackend backend = argc > 5 && std::strcmp(argv[5], "active-set") == 0 ? QpBackend::kActiveSet : QpBackend::kRiccati;
  const bool ceiling = argc > 6 && std::strcmp(argv[6], "ceiling") == 0;
  if (argc > 6 && !ceiling && std::strcmp(argv[6], "reference") != 0) {
    std::fprintf(stderr, "set must be reference or ceiling, got %s\n", argv[6]);
    return 2;
  }
  RobotParameters robot;
  GaitParameters gait;
  LoopSettings settings;
  NmpcParameters p;
  p.horizon = H;
  if (argc > 7) {
    p.disturbance_stages = std::atoi(argv[7]);
    if (p.disturbance_stages < 0 || p.disturbance_stages > kMaxHorizon) {
      std::fprintf(stderr, "disturbance_stages must be in [0, %d], got %s\n", kMaxHorizon, argv[7]);
      return 2;
    }
  }
  p.omega = robot.omega();
  InstructionCounter ic;
  NmpcParameters timed_p = p;  // the recorded set comes from the default controller
  set_kkt_stop(timed_p, kkt_stop, 0);

  // the recorded set (benchmarks/replay_sets.hpp)
  dcmpc_bench::RecordedSet set = dcmpc_bench::record_set(H, ceiling);
  std::vector<RecordedProblem>& problems = set.problems;
  const int walks_recovered = set.walks_recovered;
  char recovered_list[16] = "[";  // per recorded walk
  for (int wi = 0; wi < 4; ++wi) std::strcat(recovered_list, set.recovered[wi] ? (wi ? ",1" : "1") : (wi ? ",0" : "0"));

  std::vector<Call> replay, first;
  replay.reserve(problems.size() * static_cast<size_t>(repeats));
  std::vector<ControllerOutput> outs(problems.size());
  const char* solutions_path = std::getenv("DCMPC_REPLAY_SOLUTIONS");
  std::vector<std::vector<double>> solutions;
#ifdef DCMPC_HAVE_SUB_QP_OBSERVER
  std::vector<SubQpLog> subqp(static_cast<size_t>(repeats));
  for (SubQpLog& l : subqp) l.entries.reserve(problems.size() * 4);
#endif
  {
    NmpcController controller(timed_p, backend);
    std::vector<Call> calls;
    calls.reserve(problems.size());
    TimedController timed(controller, ic, calls);
    for (int r = 0; r < repeats; ++r) {
      calls.clear();
      timed.reset();
#ifdef DCMPC_HAVE_SUB_QP_OBSERVER
      // the per-sub-QP times (two clock reads per sub-QP; off with DCMPC_NO_SUBQP_TIMES=1)
      if (!std::getenv("DCMPC_NO_SUBQP_TIMES")) controller.set_sub_qp_observer(&SubQpLog::observe, &subqp[static_cast<size_t>(r)]);
#endif
      for (size_t k = 0; k < problems.size(); ++k) {
        if (problems[k].has_disturbance_estimate) controller.set_disturbance_estimate(problems[k].disturbance_estimate);
#ifdef DCMPC_HAVE_SUB_QP_OBSERVER
        subqp[static_cast<size_t>(r)].call = k;
        subqp[static_cast<size_t>(r)].index = 0;
#endif
        timed.compute(problems[k].input, outs[k]);
        if (r == 0 && solutions_path) {
          const Eigen::VectorXd& v = controller.solution();
          solutions.emplace_back(v.data(), v.data() + v.size());
        }
      }
      replay.insert(replay.end(), calls.begin(), calls.end());
      if (r == 0) first = calls;
    }
  }
  // the default pushed walk, timed per call inside the loop
  std::vector<Call> walk;
  bool recovered = true;
  for (int r = 0; r < repeats; ++r) {
    NmpcController controller(timed_p);
    TimedController timed(controller, ic, walk);
    WalkingSimulation sim(robot, gait, {PushParameters{}}, settings, timed);
    recovered = recovered && sim.run().recovered();
  }
  std::strcat(recovered_list, "]");
  std::printf("{\"horizon\": %d, \"repeats\": %d, \"set\": \"%s\", \"problems\": %zu, \"recorded_walks_recovered\": %d, "
              "\"recorded_walk_recovered\": %s, \"instructions_counted\": %s, ", H, repeats, ceiling ? "ceiling" : "reference",
              problems.size(), walks_recovered, recovered_list, first.empty() || first[0].instructions < 0 ? "false" : "true");
  double max_of_min = 0.0;
  size_t worst_call = 0;
  for (size_t k = 0; k < problems.size(); ++k) {
    double best = replay[k].time_us;
    for (int r = 1; r < repeats; ++r) best = std::min(best, replay[static_cast<size_t>(r) * problems.size() + k].time_us);
    if (best > max_of_min) worst_call = k;
    max_of_min = std::max(max_of_min, best);
  }
  print_stats("replay", replay, max_of_min);
  std::printf(", \"worst_call\": {\"problem\": %zu, \"min_us\": %.2f, \"sqp\": %d, \"qp\": %d, \"qp_max\": %d}", worst_call,
              max_of_min, first[worst_call].sqp, first[worst_call].qp, first[worst_call].qp_max);
#ifdef DCMPC_HAVE_SUB_QP_OBSERVER
  if (!subqp[0].entries.empty()) {
    // per sub-QP over all repeats; max_of_min over sub-QPs (call, index) of the fastest repeat
    std::vector<double> t;
    long long fallback = 0;
    for (const SubQpLog& l : subqp)
      for (const auto& e : l.entries) {
        t.push_back(e.us);
        fallback += e.path != 0;
      }
    const auto& e0 = subqp[0].entries;
    double mom = 0.0;
    size_t worst = 0;
    bool aligned = true;
    for (size_t q = 0; q < e0.size(); ++q) {
      double best = e0[q].us;
      for (size_t r = 1; r < subqp.size(); ++r) {
        const auto& er = subqp[r].entries;
        if (er.size() != e0.size() || er[q].call != e0[q].call || er[q].index != e0[q].index) { aligned = false; continue; }
        best = std::min(best, er[q].us);
      }
      if (best > mom) worst = q;
      mom = std::max(mom, best);
    }
    int it_max = 0;
    long long it_total = 0, rejected_total = 0, costs_total = 0;
    for (const auto& e : e0) {
      it_max = std::max(it_max, e.iterations);
      it_total += e.iterations;
      rejected_total += e.rejected;
      costs_total += e.costs;
    }
    const auto& w = e0[worst];
    std::printf(", \"subqp\": {\"count\": %zu, \"median_us\": %.2f, \"p90_us\": %.2f, \"p99_us\": %.2f, \"p999_us\": %.2f, "
                "\"max_us\": %.2f, \"max_of_min_us\": %.2f, \"repeats_aligned\": %s, \"iterations_max\": %d, "
                "\"fallback\": %lld, \"iterations_total\": %lld, \"rejected_total\": %lld, \"cost_evaluations_total\": %lld, \"worst\": {\"problem\": %zu, \"index\": %d, \"iterations\": %d, \"projected\": %d, "
                "\"rejected\": %d, \"cost_evaluations\": %d, \"path\": %d}}",
                e0.size(), percentile(t, 50), percentile(t, 90), percentile(t, 99), percentile(t, 99.9),
                *std::max_element(t.begin(), t.end()), mom, aligned ? "true" : "false", it_max, fallback, it_total, rejected_total, costs_total, w.call, w.index,
                w.iterations, w.projected, w.rejected, w.costs, w.path);
  }
#endif
  std::printf(", ");
  print_stats("walk", walk);
  std::printf(", \"walk_recovered\": %s}\n", recovered ? "true" : "false");
  if (solutions_path) {
    FILE* f = std::fopen(solutions_path, "w");
    if (!f) return 1;
    for (const std::vector<double>& v : solutions) {
      for (size_t q = 0; q < v.size(); ++q) std::fprintf(f, q ? " %.17g" : "%.17g", v[q]);
      std::fprintf(f, "\n");
    }
    std::fclose(f);
  }
  if (csv) {
    FILE* f = std::fopen(csv, "w");
    if (!f) return 1;
    std::fprintf(f, "k,phase_change,time_us,instructions,sqp,qp,status,pcx,pcy,hipr,hipp,dux,duy,dT\n");
    int prev_phase = -1;
    for (size_t k = 0; k < problems.size(); ++k) {
      const ControllerInput& in = problems[k].input;
      const ControllerOutput& o = outs[k];
      std::fprintf(f, "%zu,%d,%.3f,%lld,%d,%d,%d,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", k,
                   in.phase != prev_phase ? 1 : 0, first[k].time_us, first[k].instructions, first[k].sqp, first[k].qp,
                   first[k].status, o.zmp_offset.x(), o.zmp_offset.y(), o.hip_acceleration.x(), o.hip_acceleration.y(),
                   o.step_position_change.x(), o.step_position_change.y(), o.step_time_change);
      prev_phase = in.phase;
    }
    std::fclose(f);
  }
  return 0;
}
