// Fault injection (include/dcmpc/simulation/fault_injection.hpp): every fault class through the
// walking loop with the NMPC and the baseline; commands stay finite and within the limits, the
// status counts say what happened, the walk ends recovered or with a reported fall.
#include "allocation_counter.hpp"
#include "dcmpc/controllers/ankle.hpp"
#include "dcmpc/controllers/baseline.hpp"
#include "dcmpc/simulation/fault_injection.hpp"
#include "dcmpc/simulation/recording_controller.hpp"
#include "test_utils.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

using namespace dcmpc;
using test::channel;
using test::push;

constexpr double kWindowStart = 2.2;   // s: inside step 2 (starts about 2.1 s), after the push
constexpr double kWindow = 0.05;       // s: 50 controller calls at 1 kHz
constexpr long kWindowTicks = 50;

struct WalkRun {
  SimulationSummary summary;
  FaultStats stats;
  std::vector<double> zmp_x, zmp_y, du_x, du_y, dT, status, qp_iters, hip_roll, hip_pitch;
};

void expect_commands_within_limits(const WalkRun& r, const NmpcLimits& L, const std::string& what) {
  long bad = 0;
  for (size_t k = 0; k < r.zmp_x.size(); ++k) {
    const double v[] = {r.zmp_x[k], r.zmp_y[k], r.du_x[k], r.du_y[k], r.dT[k], r.hip_roll[k], r.hip_pitch[k]};
    for (double x : v) bad += std::isfinite(x) ? 0 : 1;
    bad += std::abs(r.zmp_x[k]) > L.zmp_offset_max.x() + 1e-9;
    bad += std::abs(r.zmp_y[k]) > L.zmp_offset_max.y() + 1e-9;
    bad += std::abs(r.du_x[k]) > L.step_position_change_max.x() + 1e-9;
    bad += std::abs(r.du_y[k]) > L.step_position_change_max.y() + 1e-9;
    bad += r.dT[k] < L.step_time_change_min - 1e-9 || r.dT[k] > L.step_time_change_max + 1e-9;
    bad += r.status[k] < 0 || r.status[k] > 3;
  }
  EXPECT_EQ(bad, 0) << what;
  EXPECT_EQ(r.stats.unsafe_commands, 0) << what;
  // the walk either finished or reported a fall with its time
  EXPECT_TRUE(r.summary.finished || (r.summary.fell && r.summary.fall_time > 0.0)) << what;
}

WalkRun run_walk(Controller& inner, const FaultSettings& f, std::vector<PushParameters> pushes) {
  FaultInjectingController c(inner, f);
  WalkingSimulation sim(RobotParameters{}, GaitParameters{}, std::move(pushes), LoopSettings{}, c);
  WalkRun r;
  r.summary = sim.run();
  r.stats = c.stats();
  const SignalLog& log = sim.log();
  r.zmp_x = channel(log, "zmp_offset_x");
  r.zmp_y = channel(log, "zmp_offset_y");
  r.du_x = channel(log, "step_position_change_x");
  r.du_y = channel(log, "step_position_change_y");
  r.dT = channel(log, "step_time_change");
  r.status = channel(log, "status");
  r.qp_iters = channel(log, "qp_iterations");
  r.hip_roll = channel(log, "hip_accel_roll");
  r.hip_pitch = channel(log, "hip_accel_pitch");
  return r;
}

FaultSettings measurement(MeasurementFault m) {
  FaultSettings f;
  f.measurement = m;
  f.measurement_start = kWindowStart;
  f.measurement_duration = kWindow;
  return f;
}

FaultSettings solver(InjectedSolverFault s) {
  FaultSettings f;
  f.solver = s;
  f.solver_start = kWindowStart;
  f.solver_duration = kWindow;
  return f;
}

const char* outcome(const SimulationSummary& s) { return s.recovered() ? "recovered" : s.fell ? "fell" : "not finished"; }

void print(const std::string& what, const WalkRun& r) {
  std::cout << "[ " << what << " ] " << outcome(r.summary) << ", status ok/cap/qp_failure/invalid = "
            << r.summary.status_counts[0] << "/" << r.summary.status_counts[1] << "/" << r.summary.status_counts[2]
            << "/" << r.summary.status_counts[3] << ", max |xi_err| " << r.summary.max_dcm_error << " m\n";
}

TEST(FaultInjection, InvalidMeasurementsGiveInvalidInputForTheWindowOnly) {
  const NmpcParameters p = test::nmpc_for(RobotParameters{});
  for (MeasurementFault m : {MeasurementFault::kNan, MeasurementFault::kInf, MeasurementFault::kOutOfRange}) {
    NmpcController nmpc(p);
    const WalkRun r = run_walk(nmpc, measurement(m), {push(300.0, 0.0)});
    const std::string what = "measurement " + std::to_string(static_cast<int>(m));
    print(what, r);
    EXPECT_EQ(r.stats.measurement_faults, kWindowTicks) << what;
    EXPECT_EQ(r.summary.status_counts[static_cast<int>(Status::kInvalidInput)], kWindowTicks) << what;
    expect_commands_within_limits(r, p.limits, what);
  }
}

TEST(FaultInjection, StaleMeasurementIsValidInputAndRecorded) {
  const NmpcParameters p = test::nmpc_for(RobotParameters{});
  NmpcController nmpc(p);
  const WalkRun r = run_walk(nmpc, measurement(MeasurementFault::kStale), {push(300.0, 0.0)});
  print("stale", r);
  EXPECT_EQ(r.stats.measurement_faults, kWindowTicks);
  EXPECT_EQ(r.summary.status_counts[static_cast<int>(Status::kInvalidInput)], 0);
  expect_commands_within_limits(r, p.limits, "stale");
  // a stale measurement changes the commands (the controller reacts to an old DCM)
  NmpcController clean(p);
  const WalkRun c = run_walk(clean, FaultSettings{}, {push(300.0, 0.0)});
  double diff = 0.0;
  for (size_t k = 0; k < std::min(r.zmp_x.size(), c.zmp_x.size()); ++k) diff = std::max(diff, std::abs(r.zmp_x[k] - c.zmp_x[k]));
  EXPECT_GT(diff, 1e-6);
}

TEST(FaultInjection, NoiseAndBiasAreSeededAndDeterministic) {
  const NmpcParameters p = test::nmpc_for(RobotParameters{});
  FaultSettings f;
  f.noise_std = Vec2(0.002, 0.002);
  f.bias = Vec2(0.005, -0.003);
  f.seed = 7;
  NmpcController a(p), b(p), c(p);
  const WalkRun ra = run_walk(a, f, {push(200.0, 0.0)});
  const WalkRun rb = run_walk(b, f, {push(200.0, 0.0)});
  f.seed = 8;
  const WalkRun rc = run_walk(c, f, {push(200.0, 0.0)});
  print("noise+bias", ra);
  EXPECT_EQ(ra.stats.noisy_calls, ra.stats.calls);
  EXPECT_EQ(ra.zmp_x, rb.zmp_x);  // same seed: identical walk
  EXPECT_NE(ra.zmp_x, rc.zmp_x);  // other seed: other noise
  expect_commands_within_limits(ra, p.limits, "noise+bias");
}

TEST(FaultInjection, QpFailureRunsTheFallbackForTheWindow) {
  const NmpcParameters p = test::nmpc_for(RobotParameters{});
  // riccati and the dense active set (ProxQP allocates and takes about a minute per walk here)
  for (QpBackend backend : {QpBackend::kRiccati, QpBackend::kActiveSet}) {
    NmpcController nmpc(p, backend);
    const WalkRun r = run_walk(nmpc, solver(InjectedSolverFault::kQpFailure), {push(300.0, 0.0)});
    print("qp_failure", r);
    EXPECT_EQ(r.stats.solver_faults, kWindowTicks);
    EXPECT_EQ(r.summary.status_counts[static_cast<int>(Status::kQpFailure)], kWindowTicks);
    expect_commands_within_limits(r, p.limits, "qp_failure");
  }
  BaselineParameters bp;
  BaselineController base(bp);
  const WalkRun r = run_walk(base, solver(InjectedSolverFault::kQpFailure), {push(300.0, 0.0)});
  print("baseline qp_failure", r);
  EXPECT_EQ(r.summary.status_counts[static_cast<int>(Status::kQpFailure)], kWindowTicks);
  expect_commands_within_limits(r, bp.limits, "baseline qp_failure");
}

TEST(FaultInjection, IterationCapLimitsEveryCallInTheWindowToOneQpIteration) {
  const NmpcParameters p = test::nmpc_for(RobotParameters{});
  NmpcController nmpc(p);
  // the window covers the push itself, where one iteration is not enough
  FaultSettings f = solver(InjectedSolverFault::kIterationCap);
  f.solver_start = 2.05;
  f.solver_duration = 0.2;
  const WalkRun r = run_walk(nmpc, f, {push(300.0, 0.0)});
  print("iteration_cap", r);
  EXPECT_EQ(r.stats.solver_faults, 200);
  EXPECT_GT(r.summary.status_counts[static_cast<int>(Status::kIterationCap)], 0);
  long over = 0;
  for (size_t k = 2050; k < 2250 && k < r.qp_iters.size(); ++k) over += r.qp_iters[k] > 1.0;
  EXPECT_EQ(over, 0);
  expect_commands_within_limits(r, p.limits, "iteration_cap");
}

TEST(FaultInjection, OverrunHoldsThePreviousCommandAndReportsIterationCap) {
  const NmpcParameters p = test::nmpc_for(RobotParameters{});
  NmpcController nmpc(p);
  const WalkRun r = run_walk(nmpc, solver(InjectedSolverFault::kOverrun), {push(300.0, 0.0)});
  print("overrun", r);
  EXPECT_EQ(r.stats.overruns, kWindowTicks);
  EXPECT_GE(r.summary.status_counts[static_cast<int>(Status::kIterationCap)], kWindowTicks);
  expect_commands_within_limits(r, p.limits, "overrun");
}

TEST(FaultInjection, PushesAtTouchdownOnTheLastStepAndBackToBack) {
  const RobotParameters robot;
  const GaitParameters gait;
  const NmpcParameters p = test::nmpc_for(robot);
  struct Case {
    const char* name;
    std::vector<PushParameters> pushes;
  };
  const double T = gait.step_duration;
  const Case cases[] = {
      {"touchdown", {push(250.0, 0.0, 2, T - 0.02, 0.05)}},          // spans the end of step 2
      {"last step", {push(250.0, 0.0, gait.number_of_steps, 0.1)}},
      {"consecutive", {push(200.0, 0.0, 2, 0.0), push(0.0, 150.0, 2, 0.3), push(-200.0, 0.0, 3, 0.1)}},
  };
  for (const Case& c : cases) {
    NmpcController nmpc(p);
    BaselineController base(BaselineParameters{});
    for (Controller* ctrl : {static_cast<Controller*>(&nmpc), static_cast<Controller*>(&base)}) {
      const WalkRun r = run_walk(*ctrl, FaultSettings{}, c.pushes);
      const std::string what = std::string(c.name) + " " + ctrl->name();
      print(what, r);
      EXPECT_GT(r.summary.applied_impulse.norm(), 0.0) << what;
      expect_commands_within_limits(r, p.limits, what);
    }
  }
}

TEST(FaultInjection, NoHeapAllocationPerTick) {
  const NmpcParameters p = test::nmpc_for(RobotParameters{});
  NmpcController recorded(p);
  RecordingController rec(recorded, 800, 10);
  WalkingSimulation sim(RobotParameters{}, GaitParameters{}, {push(300.0, 0.0)}, LoopSettings{}, rec);
  sim.run();
  ASSERT_GT(rec.records().size(), 500u);
  for (InjectedSolverFault solver : {InjectedSolverFault::kQpFailure, InjectedSolverFault::kOverrun}) {
    FaultSettings f;
    f.noise_std = Vec2(0.001, 0.001);
    f.bias = Vec2(0.002, 0.0);
    f.measurement = MeasurementFault::kStale;
    f.measurement_start = 2.0;
    f.measurement_duration = 0.5;
    f.solver = solver;
    f.solver_start = 3.0;
    f.solver_duration = 0.5;
    NmpcController inner(p);
    FaultInjectingController c(inner, f);
    ControllerOutput out;
    ControllerInput first = rec.records().front().input;
    first.horizon = &rec.records().front().horizon;
    c.compute(first, out);
    long allocations = 0;
    {
      dcmpc::test::AllocationGuard guard;
      for (const auto& r : rec.records()) {
        ControllerInput in = r.input;
        in.horizon = r.has_horizon ? &r.horizon : nullptr;
        c.compute(in, out);
      }
      allocations = static_cast<long>(guard.allocations());
    }
    EXPECT_EQ(allocations, 0);
    EXPECT_GT(c.stats().measurement_faults, 0);
    EXPECT_GT(c.stats().solver_faults + c.stats().overruns, 0);
    EXPECT_EQ(c.stats().unsafe_commands, 0);
  }
}

TEST(FaultInjection, RejectsInvalidSettings) {
  NmpcController nmpc(test::nmpc_for(RobotParameters{}));
  FaultSettings f;
  f.noise_std.x() = std::nan("");
  EXPECT_THROW(FaultInjectingController(nmpc, f), std::invalid_argument);
  f = FaultSettings{};
  f.measurement_duration = -1.0;
  EXPECT_NE(validate(f).find("faults.measurement_duration"), std::string::npos);
  f = FaultSettings{};
  f.out_of_range_value = 1.0;  // would be a valid measurement
  EXPECT_NE(validate(f).find("faults.out_of_range_value"), std::string::npos);
  // a QP fault needs a controller with a QP
  AnkleParameters ap;
  AnkleController ankle(ap);
  EXPECT_THROW(FaultInjectingController(ankle, solver(InjectedSolverFault::kQpFailure)), std::invalid_argument);
  EXPECT_NO_THROW(FaultInjectingController(ankle, solver(InjectedSolverFault::kOverrun)));
}

}  // namespace
