// NmpcController (include/dcmpc/controllers/nmpc/nmpc_controller.hpp) in the loop and on recorded
// problems: zero heap allocations per compute(), invalid input, bounded commands over pushed
// walks, push recovery (paper Fig. 3), translation invariance (consistent) versus the world-frame
// reference variant, the point-foot robot, SQP convergence and the iteration cap, and agreement
// of the QP backends in closed loop.
#define DCMPC_DEFINE_ALLOCATION_COUNTER
#include "allocation_counter.hpp"

#include "test_utils.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstdint>
#include <functional>
#include <iomanip>
#include <iostream>
#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace {

using namespace dcmpc;
using namespace dcmpc::nmpc;
using test::RecordedWalk;

const RobotParameters kRobot{};
const double kNaN = std::numeric_limits<double>::quiet_NaN();
const double kInf = std::numeric_limits<double>::infinity();

NmpcParameters consistent() { return test::nmpc_for(kRobot); }

GaitParameters short_walk() {
  GaitParameters g;
  g.number_of_steps = 3;
  return g;
}

// The command is finite and inside the NMPC's own limits (eqs. (8)-(10)).
::testing::AssertionResult within_limits(const ControllerOutput& o, const NmpcParameters& p) {
  const NmpcLimits& L = p.limits;
  const double eps = 1e-12;
  if (!test::finite(o)) return ::testing::AssertionFailure() << "non-finite command";
  for (int a = 0; a < 2; ++a) {
    const double zmax = p.disable_ankle ? 0.0 : L.zmp_offset_max[a];
    if (std::abs(o.zmp_offset[a]) > zmax + eps)
      return ::testing::AssertionFailure() << "zmp_offset[" << a << "] = " << o.zmp_offset[a];
    if (std::abs(o.hip_acceleration[a]) > L.hip_accel_max[a] + eps)
      return ::testing::AssertionFailure() << "hip[" << a << "] = " << o.hip_acceleration[a];
    if (std::abs(o.step_position_change[a]) > L.step_position_change_max[a] + eps)
      return ::testing::AssertionFailure() << "step_position_change[" << a << "] = " << o.step_position_change[a];
  }
  if (o.step_time_change < L.step_time_change_min - eps || o.step_time_change > L.step_time_change_max + eps)
    return ::testing::AssertionFailure() << "step_time_change = " << o.step_time_change;
  return ::testing::AssertionSuccess();
}

// The command is inside the stage-0 bounds of the formulation for this input.
::testing::AssertionResult within_stage0_bounds(const ControllerOutput& o, const NmpcFormulation& f) {
  const double eps = 1e-12;
  const double vals[7] = {o.zmp_offset.x(),           o.zmp_offset.y(),       o.step_position_change.x(),
                          o.step_position_change.y(), o.step_time_change,     o.hip_acceleration[0],
                          o.hip_acceleration[1]};
  for (int q = 0; q < kReducedStageSize; ++q) {
    const int k = kReducedToFull[q];
    if (vals[q] < f.lower()[k] - eps || vals[q] > f.upper()[k] + eps)
      return ::testing::AssertionFailure() << "variable " << k << " = " << vals[q] << " outside [" << f.lower()[k]
                                           << ", " << f.upper()[k] << "]";
  }
  return ::testing::AssertionSuccess();
}

// ------------------------------------------------------------------------------------------------
// (a) Zero heap allocations per compute(): inputs recorded from a walk with a 470 N push at step 2
// (RecordingController around an NmpcController), replayed into a fresh controller with the
// counter armed after the first call.
TEST(NmpcController, ComputeDoesNotAllocateOnRecordedPushedWalk) {
  const NmpcParameters p = consistent();
  RecordedWalk walk(kRobot, GaitParameters{}, {test::push(470.0, 0.0, 2)}, p);  // default backend (Riccati)
  ASSERT_TRUE(walk.run().recovered());
  const auto& records = walk.recorder.records();
  const std::vector<ControllerInput> inputs = test::replay_inputs(records);
  ASSERT_EQ(static_cast<long>(inputs.size()), walk.sim.summary().controller_calls);
  const size_t n = inputs.size();
  std::vector<ControllerOutput> outputs(n);
  for (const QpBackend backend : {QpBackend::kRiccati, QpBackend::kActiveSet}) {
    NmpcController c(p, backend);
    c.compute(inputs[0], outputs[0]);  // not counted
    test::AllocationGuard guard;
    for (size_t k = 1; k < n; ++k) c.compute(inputs[k], outputs[k]);
    const std::int64_t allocations = guard.allocations();
    const char* name = backend == QpBackend::kRiccati ? "riccati" : "active-set";
    double diff = 0.0;
    long statuses[kStatusCount] = {};
    for (size_t k = 0; k < n; ++k) {
      const ControllerOutput& a = outputs[k];
      const ControllerOutput& b = records[k].output;
      diff = std::max({diff, (a.zmp_offset - b.zmp_offset).cwiseAbs().maxCoeff(),
                       (a.hip_acceleration - b.hip_acceleration).cwiseAbs().maxCoeff(),
                       (a.step_position_change - b.step_position_change).cwiseAbs().maxCoeff(),
                       std::abs(a.step_time_change - b.step_time_change)});
      ++statuses[static_cast<int>(a.status)];
    }
    std::cout << "[ allocations per compute ] " << name << ": " << allocations << " allocations over " << n - 1
              << " calls (malloc counted: " << test::malloc_counted() << "); replay vs recording max |diff| " << diff
              << "; statuses ok " << statuses[0] << ", iteration_cap " << statuses[1] << ", qp_failure " << statuses[2]
              << "\n";
    EXPECT_EQ(allocations, 0) << name;
    EXPECT_EQ(statuses[2] + statuses[3], 0) << name;
    // the recording was made with the Riccati backend: its replay is bit-identical; the dense
    // active set solves the same sub-QPs
    if (backend == QpBackend::kRiccati) {
      EXPECT_EQ(diff, 0.0);
    } else {
      EXPECT_LT(diff, 1e-8);
    }
  }
}

// The same with the adapted nominal offset (adapted_offset 1 and 2): no allocation per compute().
TEST(NmpcController, ComputeWithAdaptedOffsetDoesNotAllocate) {
  for (const int mode : {1, 2}) {
    NmpcParameters p = consistent();
    p.adapted_offset = mode;
    RecordedWalk walk(kRobot, GaitParameters{}, {test::push(0.0, 400.0, 2, 0.4)}, p);
    ASSERT_TRUE(walk.run().recovered()) << mode;
    const std::vector<ControllerInput> inputs = test::replay_inputs(walk.recorder.records());
    NmpcController c(p, QpBackend::kRiccati);
    ControllerOutput out;
    c.compute(inputs[0], out);  // not counted
    test::AllocationGuard guard;
    for (size_t k = 1; k < inputs.size(); ++k) c.compute(inputs[k], out);
    const std::int64_t allocations = guard.allocations();
    std::cout << "[ allocations per compute ] adapted_offset " << mode << ": " << allocations << " over "
              << inputs.size() - 1 << " calls\n";
    EXPECT_EQ(allocations, 0) << mode;
  }
}

// The ProxQP backend's commands stay within the limits through a push; the allocations it makes
// inside proxsuite (the header says "tens per call") are counted and printed.
TEST(NmpcController, ProxQpBackendStaysWithinLimitsAndItsAllocationsAreCounted) {
  const NmpcParameters p = consistent();
  RecordedWalk walk(kRobot, short_walk(), {test::push(470.0, 0.0, 1)}, p);
  ASSERT_TRUE(walk.run().recovered());
  const std::vector<ControllerInput> inputs = test::replay_inputs(walk.recorder.records());
  // 60 calls from just before the push (phase 2 starts at call ~1400)
  const size_t first = 1395, count = 60;
  ASSERT_GT(inputs.size(), first + count);
  NmpcController c(p, QpBackend::kProxQp);
  std::vector<ControllerOutput> outputs(count);
  c.compute(inputs[first], outputs[0]);
  test::AllocationGuard guard;
  for (size_t k = 1; k < count; ++k) c.compute(inputs[first + k], outputs[k]);
  const std::int64_t allocations = guard.allocations();
  const std::int64_t bytes = guard.bytes();
  long statuses[kStatusCount] = {};
  for (const auto& o : outputs) {
    ++statuses[static_cast<int>(o.status)];
    EXPECT_TRUE(within_limits(o, p));
  }
  std::cout << "[ allocations per compute ] proxqp: " << allocations << " allocations (" << bytes << " bytes) over "
            << count - 1 << " calls = " << static_cast<double>(allocations) / static_cast<double>(count - 1)
            << " per call; statuses ok " << statuses[0] << ", iteration_cap " << statuses[1] << ", qp_failure "
            << statuses[2] << "\n";
  RecordProperty("proxqp_allocations", static_cast<int>(allocations));
  // the counter sees proxsuite's allocations (nmpc_controller.hpp documents them; if proxsuite
  // stops allocating, the documentation changes with this line)
  if (test::malloc_counted()) {
    EXPECT_GE(allocations, static_cast<std::int64_t>(count - 1)) << "at least one per call";
  }
}

// ------------------------------------------------------------------------------------------------
// (b) Invalid input: NaN/inf in each numeric field, and out-of-range values.
struct Mutation {
  std::string name;
  std::function<void(ControllerInput&, HorizonReference&, double)> apply;
};

std::vector<Mutation> numeric_fields() {
  using In = ControllerInput;
  using Hz = HorizonReference;
  return {
      {"time", [](In& in, Hz&, double v) { in.time = v; }},
      {"time_in_phase", [](In& in, Hz&, double v) { in.time_in_phase = v; }},
      {"step_duration_ref", [](In& in, Hz&, double v) { in.step_duration_ref = v; }},
      {"control_period", [](In& in, Hz&, double v) { in.control_period = v; }},
      {"dcm_error.x", [](In& in, Hz&, double v) { in.dcm_error.x() = v; }},
      {"dcm_error.y", [](In& in, Hz&, double v) { in.dcm_error.y() = v; }},
      {"dcm.x", [](In& in, Hz&, double v) { in.dcm.x() = v; }},
      {"dcm_ref.y", [](In& in, Hz&, double v) { in.dcm_ref.y() = v; }},
      {"support_foot.x", [](In& in, Hz&, double v) { in.support_foot.x() = v; }},
      {"next_foothold.y", [](In& in, Hz&, double v) { in.next_foothold.y() = v; }},
      {"zmp_offset_min.x", [](In& in, Hz&, double v) { in.zmp_offset_min.x() = v; }},
      {"zmp_offset_max.y", [](In& in, Hz&, double v) { in.zmp_offset_max.y() = v; }},
      {"torso_angle.roll", [](In& in, Hz&, double v) { in.torso_angle[0] = v; }},
      {"torso_velocity.pitch", [](In& in, Hz&, double v) { in.torso_velocity[1] = v; }},
      {"hip_accel_min.roll", [](In& in, Hz&, double v) { in.hip_accel_min[0] = v; }},
      {"hip_accel_max.pitch", [](In& in, Hz&, double v) { in.hip_accel_max[1] = v; }},
      {"previous_step_position_change.x", [](In& in, Hz&, double v) { in.previous_step_position_change.x() = v; }},
      {"previous_step_time_change", [](In& in, Hz&, double v) { in.previous_step_time_change = v; }},
      {"horizon.dcm[3].x", [](In&, Hz& h, double v) { h.dcm[3].x() = v; }},
      {"horizon.dcm[14].y", [](In&, Hz& h, double v) { h.dcm[14].y() = v; }},
      {"horizon.foothold[0].y", [](In&, Hz& h, double v) { h.foothold[0].y() = v; }},
      {"horizon.time_in_phase[5]", [](In&, Hz& h, double v) { h.time_in_phase[5] = v; }},
      {"horizon.step_duration[14]", [](In&, Hz& h, double v) { h.step_duration[14] = v; }},
  };
}

std::vector<Mutation> out_of_range() {
  using In = ControllerInput;
  using Hz = HorizonReference;
  return {
      {"negative time_in_phase", [](In& in, Hz&, double) { in.time_in_phase = -0.01; }},
      {"zmp_offset_min.x > zmp_offset_max.x", [](In& in, Hz&, double) { in.zmp_offset_min.x() = 0.05; in.zmp_offset_max.x() = 0.01; }},
      // an invalid region must not reach the ankle-only fallback's clamp: it once gave
      // p_c,y = 0.2 m with a foot half-width l_y = 0.065 m (within_limits checks the foot bound)
      {"zmp_offset_min.y > zmp_offset_max.y", [](In& in, Hz&, double) { in.zmp_offset_min.y() = 0.2; }},
      {"phase = phase_count", [](In& in, Hz&, double) { in.phase = in.phase_count; }},
      {"phase = -1", [](In& in, Hz&, double) { in.phase = -1; }},
      {"hip_accel_min > hip_accel_max", [](In& in, Hz&, double) { in.hip_accel_min[1] = 5.0; in.hip_accel_max[1] = 4.0; }},
      {"control_period = 0", [](In& in, Hz&, double) { in.control_period = 0.0; }},
      {"step_duration_ref = 0", [](In& in, Hz&, double) { in.step_duration_ref = 0.0; }},
      {"horizon shorter than H", [](In&, Hz& h, double) { h.length = 5; }},
      {"horizon length > kMaxHorizon", [](In&, Hz& h, double) { h.length = kMaxHorizon + 1; }},
      {"horizon missing", [](In& in, Hz&, double) { in.horizon = nullptr; }},
      {"horizon.stage_time != NmpcParameters::stage_time", [](In&, Hz& h, double) { h.stage_time = 0.02; }},
      // finite but outside input_range (a corrupted or mis-scaled measurement)
      {"dcm.x = 1e9 m", [](In& in, Hz&, double) { in.dcm.x() = 1e9; in.dcm_error.x() = 1e9; }},
      {"dcm_error.y = 200 m", [](In& in, Hz&, double) { in.dcm_error.y() = 200.0; }},
      {"step_duration_ref = 1e3 s", [](In& in, Hz&, double) { in.step_duration_ref = 1e3; }},
      {"horizon.step_duration[4] = 1e3 s", [](In&, Hz& h, double) { h.step_duration[4] = 1e3; }},
  };
}

TEST(NmpcController, InvalidInputGivesInvalidInputStatusAndBoundedCommand) {
  const NmpcParameters p = consistent();
  const int H = p.horizon;
  const test::RandomProblem base = test::walk_problem(3, 0.3, H, p.stage_time);
  {
    NmpcController c(p);
    ControllerOutput o;
    const Status s = c.compute(base.in, o);
    ASSERT_TRUE(s == Status::kOk || s == Status::kIterationCap) << to_string(s);
  }
  int cases = 0;
  auto check = [&](const Mutation& m, double value, bool after_valid_call) {
    test::RandomProblem pb = base;
    m.apply(pb.in, pb.horizon, value);
    NmpcController c(p);
    ControllerOutput o;
    if (after_valid_call) c.compute(base.in, o);
    o.zmp_offset = Vec2(kNaN, kNaN);  // compute() must overwrite everything
    const Status s = c.compute(pb.in, o);
    EXPECT_EQ(s, Status::kInvalidInput) << m.name << " = " << value;
    EXPECT_EQ(o.status, Status::kInvalidInput) << m.name;
    EXPECT_TRUE(within_limits(o, p)) << m.name << " = " << value << (after_valid_call ? " (after a valid call)" : "");
    if (!pb.in.step_adjustable) { EXPECT_EQ(o.step_position_change, Vec2::Zero()); }
    ++cases;
  };
  for (const Mutation& m : numeric_fields())
    for (double bad : {kNaN, kInf, -kInf})
      for (bool after : {false, true}) check(m, bad, after);
  for (const Mutation& m : out_of_range())
    for (bool after : {false, true}) check(m, 0.0, after);

  // the fallback keeps the previous delta u, clipped to the range
  {
    test::RandomProblem pb = base;
    pb.in.dcm_error.x() = kNaN;
    pb.in.previous_step_position_change = Vec2(5.0, -5.0);
    NmpcController c(p);
    ControllerOutput o;
    EXPECT_EQ(c.compute(pb.in, o), Status::kInvalidInput);
    EXPECT_TRUE(within_limits(o, p));
    EXPECT_EQ(o.step_position_change, Vec2(0.3, -0.2));
  }
  // an invalid call between two valid ones changes nothing
  {
    test::RandomProblem second = test::walk_problem(3, 0.301, H, p.stage_time);
    second.in.dcm_error = Vec2(0.05, 0.01);
    test::RandomProblem bad = base;
    bad.horizon.dcm[2].x() = kNaN;
    NmpcController a(p), b(p);
    ControllerOutput oa, ob;
    a.compute(base.in, oa);
    b.compute(base.in, ob);
    a.compute(bad.in, oa);
    a.compute(second.in, oa);
    b.compute(second.in, ob);
    EXPECT_EQ(oa.zmp_offset, ob.zmp_offset);
    EXPECT_EQ(oa.hip_acceleration, ob.hip_acceleration);
    EXPECT_EQ(oa.step_position_change, ob.step_position_change);
    EXPECT_EQ(oa.step_time_change, ob.step_time_change);
    EXPECT_EQ(oa.status, ob.status);
  }
  // extreme but finite errors: valid input up to input_range::kMaxDcmError (100 m), invalid
  // beyond; either way the command stays finite and bounded
  for (double e : {1.0, 100.0, 1e3, 1e8}) {
    test::RandomProblem pb = base;
    pb.in.dcm_error = Vec2(e, -e);
    NmpcController c(p);
    ControllerOutput o;
    const Status s = c.compute(pb.in, o);
    if (e <= input_range::kMaxDcmError) EXPECT_NE(s, Status::kInvalidInput) << e;
    else EXPECT_EQ(s, Status::kInvalidInput) << e;
    EXPECT_TRUE(within_limits(o, p)) << "dcm_error " << e << ", status " << to_string(s);
    std::cout << "[ extreme input ] dcm_error (" << e << ", " << -e << "): status " << to_string(s) << "\n";
  }
  std::cout << "[ invalid input ] " << cases << " cases\n";
}

// Found by fuzz/fuzz_controller.cpp: a support region that misses the foot box (valid input, or
// the fallback of an invalid one) gave a control ZMP at the region's edge, beyond the foot limit.
TEST(NmpcController, SupportRegionOutsideTheFootKeepsTheZmpInsideTheLimit) {
  const NmpcParameters p = consistent();
  for (bool invalid : {false, true}) {
    for (QpBackend backend : {QpBackend::kRiccati, QpBackend::kActiveSet}) {
      test::RandomProblem pb = test::walk_problem(3, 0.3, p.horizon, p.stage_time);
      pb.in.zmp_offset_min = Vec2(-0.09, 0.15);
      pb.in.zmp_offset_max = Vec2(0.09, 0.20);
      pb.in.dcm_error = Vec2(0.02, 0.05);
      if (invalid) pb.in.dcm.x() = kNaN;
      NmpcController c(p, backend);
      ControllerOutput o;
      const Status s = c.compute(pb.in, o);
      EXPECT_EQ(s == Status::kInvalidInput, invalid);
      EXPECT_TRUE(within_limits(o, p)) << (invalid ? "invalid" : "valid") << " input, status " << to_string(s);
    }
  }
  // Found by fuzz/fuzz_controller.cpp: an invalid input in double support whose support region is
  // finite but far outside the contract (|component| > kMaxRegion) gave the fallback a control
  // ZMP of -1.7e47 m: such a region is ignored like a non-finite one (the foot limit holds).
  for (double edge : {-1.66e47, -11.0, 1e300}) {
    test::RandomProblem pb = test::walk_problem(3, 0.3, p.horizon, p.stage_time);
    pb.in.double_support = true;
    pb.in.zmp_offset_min = Vec2(std::min(edge, -0.09), -0.065);
    pb.in.zmp_offset_max = Vec2(std::max(edge, 0.09), 0.065);
    pb.in.dcm_error = Vec2(-0.5, 0.0);
    pb.in.time = kNaN;
    NmpcController c(p);
    ControllerOutput o;
    EXPECT_EQ(c.compute(pb.in, o), Status::kInvalidInput);
    EXPECT_TRUE(within_limits(o, p)) << "region edge " << edge << ": p_c " << o.zmp_offset.transpose();
  }
}

// ------------------------------------------------------------------------------------------------
// (c) + (d) Pushed walks: every command of every tick is finite and within bounds, the statuses
// are only ok / iteration_cap, and the pushes of paper Fig. 3 are recovered.
struct WalkCheck {
  bool recovered = false;
  double max_dcm_error = 0.0;
  long iteration_caps = 0;
};

WalkCheck check_pushed_walk(const std::string& label, const PushParameters& push) {
  const NmpcParameters p = consistent();
  const NmpcLimits& L = p.limits;
  RecordedWalk walk(kRobot, GaitParameters{}, {push}, p);
  const SimulationSummary& s = walk.run();
  const SignalLog& log = walk.sim.log();
  const auto zx = test::channel(log, "zmp_offset_x"), zy = test::channel(log, "zmp_offset_y");
  const auto ux = test::channel(log, "step_position_change_x"), uy = test::channel(log, "step_position_change_y");
  const auto dT = test::channel(log, "step_time_change");
  const auto bx = test::channel(log, "dcm_offset_change_x"), by = test::channel(log, "dcm_offset_change_y");
  const auto st = test::channel(log, "status");
  const auto ts = test::channel(log, "time_in_phase"), Tstep = test::channel(log, "step_duration");
  long bad = 0;
  for (long k = 0; k < log.rows(); ++k) {
    const size_t i = static_cast<size_t>(k);
    const bool ok = std::isfinite(zx[i]) && std::isfinite(zy[i]) && std::abs(zx[i]) <= L.zmp_offset_max.x() + 1e-12 &&
                    std::abs(zy[i]) <= L.zmp_offset_max.y() + 1e-12 && std::abs(ux[i]) <= L.step_position_change_max.x() + 1e-12 &&
                    std::abs(uy[i]) <= L.step_position_change_max.y() + 1e-12 && dT[i] >= L.step_time_change_min - 1e-12 &&
                    dT[i] <= L.step_time_change_max + 1e-12 && std::isfinite(bx[i]) && std::isfinite(by[i]) &&
                    (st[i] == 0.0 || st[i] == 1.0) && Tstep[i] >= ts[i] - 1e-9;
    if (!ok && bad++ < 5)
      ADD_FAILURE() << label << " tick " << k << ": p_c (" << zx[i] << ", " << zy[i] << "), du (" << ux[i] << ", " << uy[i]
                    << "), dT " << dT[i] << ", db (" << bx[i] << ", " << by[i] << "), status " << st[i] << ", t_s " << ts[i]
                    << ", T " << Tstep[i];
  }
  EXPECT_EQ(bad, 0) << label;
  EXPECT_EQ(s.status_counts[2], 0) << label;
  EXPECT_EQ(s.status_counts[3], 0) << label;
  EXPECT_EQ(s.zmp_outside_ticks, 0) << label << ": the control ZMP stays inside the support region";
  // the raw controller outputs (the log's hip channel includes the loop's return PD)
  long bad_out = 0;
  for (const RecordedProblem& r : walk.recorder.records()) {
    const ControllerInput& in = r.input;
    const ControllerOutput& o = r.output;
    ::testing::AssertionResult lim = within_limits(o, p);
    bool ok = static_cast<bool>(lim);
    // support region of this tick, torso interval (unless it lies outside the limits),
    // foot speed over one control period (eq. (11)), step end not in the past
    ok = ok && (o.zmp_offset.array() >= in.zmp_offset_min.array() - 1e-12).all() &&
         (o.zmp_offset.array() <= in.zmp_offset_max.array() + 1e-12).all();
    for (int a = 0; a < 2; ++a) {
      const double lo = std::max(in.hip_accel_min[a], -L.hip_accel_max[a]);
      const double hi = std::min(in.hip_accel_max[a], L.hip_accel_max[a]);
      if (lo <= hi) ok = ok && o.hip_acceleration[a] >= lo - 1e-12 && o.hip_acceleration[a] <= hi + 1e-12;
      if (in.step_adjustable)
        ok = ok && std::abs(o.step_position_change[a] - in.previous_step_position_change[a]) <=
                       L.foot_speed_max[a] * in.control_period + 1e-12;
    }
    ok = ok && in.step_duration_ref + o.step_time_change >= in.time_in_phase - 1e-12;
    if (!ok && bad_out++ < 5)
      ADD_FAILURE() << label << " t " << in.time << ": " << lim.message() << " p_c " << o.zmp_offset.transpose() << " hip "
                    << o.hip_acceleration.transpose() << " du " << o.step_position_change.transpose() << " (prev "
                    << in.previous_step_position_change.transpose() << ") dT " << o.step_time_change;
  }
  EXPECT_EQ(bad_out, 0) << label;
  WalkCheck w;
  w.recovered = s.recovered();
  w.max_dcm_error = s.max_dcm_error;
  w.iteration_caps = s.status_counts[1];
  std::cout << "[ pushed walk ] " << label << ": recovered " << w.recovered << ", max |xi_err| " << s.max_dcm_error
            << " m, impulse " << s.applied_impulse.transpose() << " N s, statuses ok " << s.status_counts[0]
            << " / iteration_cap " << s.status_counts[1] << ", " << log.rows() << " ticks\n";
  return w;
}

TEST(NmpcController, ForwardPush470NIsRecoveredWithBoundedCommands) {
  // paper Fig. 3a: 470 N for 0.05 s at the beginning of the 2nd step
  const WalkCheck w = check_pushed_walk("forward 470 N", test::push(470.0, 0.0, 2, 0.0, 0.05));
  EXPECT_TRUE(w.recovered);
  RecordProperty("forward470_max_dcm_error_mm", static_cast<int>(std::lround(w.max_dcm_error * 1e3)));
}

TEST(NmpcController, SidePush320NIsRecoveredInAtLeastOneDirection) {
  // paper Fig. 3b: 320 N for 0.05 s at the beginning of the 2nd step (direction not stated)
  const WalkCheck left = check_pushed_walk("side +y 320 N", test::push(0.0, 320.0, 2, 0.0, 0.05));
  const WalkCheck right = check_pushed_walk("side -y 320 N", test::push(0.0, -320.0, 2, 0.0, 0.05));
  std::cout << "[ side push ] 320 N recovered: +y (left) " << left.recovered << ", -y (right) " << right.recovered << "\n";
  RecordProperty("side320_left_recovered", left.recovered ? 1 : 0);
  RecordProperty("side320_right_recovered", right.recovered ? 1 : 0);
  EXPECT_TRUE(left.recovered || right.recovered);
}

// ------------------------------------------------------------------------------------------------
// (e) Translation invariance: the whole walk moved by (+1, +0.5) m.
struct Histories {
  std::vector<std::vector<double>> channels;
  bool recovered = false;
  double max_dcm_error = 0.0;
};

Histories run_walk(const NmpcParameters& p, const Vec2& origin, QpBackend backend = QpBackend::kRiccati,
                   GaitParameters gait = GaitParameters{}, PushParameters push = test::push(470.0, 0.0, 2),
                   LoopSettings loop = LoopSettings{}, SimulationSummary* summary = nullptr) {
  gait.origin = origin;
  NmpcController c(p, backend);
  WalkingSimulation sim(kRobot, gait, {push}, loop, c);
  const SimulationSummary& s = sim.run();
  Histories h;
  for (const std::string& name : test::command_channels()) h.channels.push_back(test::channel(sim.log(), name));
  h.channels.push_back(test::channel(sim.log(), "dcm_error_x"));
  h.channels.push_back(test::channel(sim.log(), "dcm_error_y"));
  h.recovered = s.recovered();
  h.max_dcm_error = s.max_dcm_error;
  if (summary) *summary = s;
  return h;
}

std::vector<std::string> compared_channels() {
  std::vector<std::string> names = test::command_channels();
  names.push_back("dcm_error_x");
  names.push_back("dcm_error_y");
  return names;
}

// max over the compared channels of |a - b|; each channel's difference checked against tolerance(name).
template <class Tolerance>
double max_channel_difference(const Histories& a, const Histories& b, Tolerance tolerance) {
  const auto names = compared_channels();
  double worst = 0.0;
  for (size_t c = 0; c < names.size(); ++c) {
    EXPECT_EQ(a.channels[c].size(), b.channels[c].size()) << names[c];
    if (a.channels[c].size() != b.channels[c].size()) continue;
    const double d = test::max_abs_diff(a.channels[c], b.channels[c]);
    worst = std::max(worst, d);
    EXPECT_LT(d, tolerance(names[c])) << names[c];
  }
  return worst;
}

TEST(NmpcController, ConsistentVariantIsTranslationInvariant) {
  const NmpcParameters p = consistent();
  const Histories a = run_walk(p, Vec2(0.0, 0.0));
  const Histories b = run_walk(p, Vec2(1.0, 0.5));
  EXPECT_TRUE(a.recovered);
  EXPECT_EQ(a.recovered, b.recovered);
  const double worst = max_channel_difference(a, b, [](const std::string&) { return 1e-9; });
  std::cout << "[ translation (+1, +0.5) ] consistent: max |difference| over the command channels " << worst << "\n";
}

// The same with the terminal capture condition (its bound and active side are relative quantities).
TEST(NmpcController, ConsistentVariantWithTerminalCaptureIsTranslationInvariant) {
  NmpcParameters p = consistent();
  p.terminal_capture = true;
  const PushParameters push = test::push(0.0, 400.0, 2);  // the term is active in this walk
  const Histories a = run_walk(p, Vec2(0.0, 0.0), QpBackend::kRiccati, GaitParameters{}, push);
  const Histories b = run_walk(p, Vec2(1.0, 0.5), QpBackend::kRiccati, GaitParameters{}, push);
  EXPECT_EQ(a.recovered, b.recovered);
  // positions and times: 1e-9 m / s. The hip commands (rad/s^2, up to 17.45): 1e-9 of their bound,
  // i.e. 8e-11 m of CMP: the steep W_cap (1e5 against w_db 1e3) amplifies the round-off of the
  // translated footholds in the least-weighted input (3.0e-9 rad/s^2 measured; 3.8e-10 without the term)
  const double worst = max_channel_difference(a, b, [&](const std::string& name) {
    return name.rfind("hip_accel", 0) == 0 ? 1e-9 * p.limits.hip_accel_max[0] : 1e-9;
  });
  std::cout << "[ translation (+1, +0.5) ] consistent + terminal capture: recovered " << a.recovered
            << ", max |difference| over the command channels " << worst << "\n";
}

// The same with the disturbance feedforward (its estimate is a difference of DCMs and CMPs).
TEST(NmpcController, ConsistentVariantWithDisturbanceFeedforwardIsTranslationInvariant) {
  for (const int K : {1, 15}) {
    NmpcParameters p = consistent();
    p.disturbance_stages = K;
    const PushParameters push = test::push(0.0, 400.0, 2);
    const Histories a = run_walk(p, Vec2(0.0, 0.0), QpBackend::kRiccati, GaitParameters{}, push);
    const Histories b = run_walk(p, Vec2(1.0, 0.5), QpBackend::kRiccati, GaitParameters{}, push);
    EXPECT_TRUE(a.recovered) << K;
    EXPECT_EQ(a.recovered, b.recovered) << K;
    // positions and times 1e-9 m / s; the hip 1e-9 of its bound (as with the capture term)
    const double worst = max_channel_difference(a, b, [&](const std::string& name) {
      return name.rfind("hip_accel", 0) == 0 ? 1e-9 * p.limits.hip_accel_max[0] : 1e-9;
    });
    std::cout << "[ translation (+1, +0.5) ] consistent + disturbance feedforward K = " << K << ": recovered "
              << a.recovered << ", max |difference| over the command channels " << worst << "\n";
    // the estimate itself (the CMP shift each call's plan held) is translation-invariant, and not zero
    GaitParameters ga, gb;
    gb.origin = Vec2(1.0, 0.5);
    RecordedWalk ra(kRobot, ga, {push}, p), rb(kRobot, gb, {push}, p);
    ra.run();
    rb.run();
    ASSERT_EQ(ra.recorder.records().size(), rb.recorder.records().size()) << K;
    double largest = 0.0, diff = 0.0;
    int nonzero = 0;
    for (size_t k = 0; k < ra.recorder.records().size(); ++k) {
      const RecordedProblem& x = ra.recorder.records()[k];
      const RecordedProblem& y = rb.recorder.records()[k];
      ASSERT_TRUE(x.has_disturbance_estimate && y.has_disturbance_estimate);
      largest = std::max(largest, x.disturbance_estimate.cwiseAbs().maxCoeff());
      diff = std::max(diff, (x.disturbance_estimate - y.disturbance_estimate).cwiseAbs().maxCoeff());
      nonzero += x.disturbance_estimate.cwiseAbs().maxCoeff() > 1e-3;
    }
    EXPECT_LT(diff, 1e-9) << K;
    EXPECT_GT(largest, 0.01) << K;  // the push makes the estimate non-zero (a CMP shift of cm)
    EXPECT_GT(nonzero, 20) << K;
    std::cout << "    disturbance estimate: largest |s| " << largest << " m, " << nonzero
              << " calls with |s| > 1 mm, max |difference| " << diff << " m\n";
  }
}

// The same with the adapted nominal offset (adapted_offset 1 and 2; its stride u_next - u is a difference of
// footholds), alone and with the disturbance feedforward (K = 1).
TEST(NmpcController, ConsistentVariantWithAdaptedOffsetIsTranslationInvariant) {
  for (const int mode : {1, 2})
    for (const int K : {0, 1}) {
      NmpcParameters p = consistent();
      p.adapted_offset = mode;
      p.disturbance_stages = K;
      const PushParameters push = test::push(0.0, 400.0, 2, 0.4);  // a shortened pushed step: the term is non-zero
      const Histories a = run_walk(p, Vec2(0.0, 0.0), QpBackend::kRiccati, GaitParameters{}, push);
      const Histories b = run_walk(p, Vec2(1.0, 0.5), QpBackend::kRiccati, GaitParameters{}, push);
      EXPECT_TRUE(a.recovered) << mode << " " << K;
      EXPECT_EQ(a.recovered, b.recovered) << mode << " " << K;
      const double worst = max_channel_difference(a, b, [&](const std::string& name) {
        return name.rfind("hip_accel", 0) == 0 ? 1e-9 * p.limits.hip_accel_max[0] : 1e-9;
      });
      // the option changes the walk (it is not a no-op on this push)
      NmpcParameters q = p;
      q.adapted_offset = 0;
      const Histories c = run_walk(q, Vec2(0.0, 0.0), QpBackend::kRiccati, GaitParameters{}, push);
      double changed = 0.0;
      for (size_t k = 0; k < a.channels.size(); ++k)  // over the ticks both walks have (their lengths may differ)
        for (size_t t = 0; t < std::min(a.channels[k].size(), c.channels[k].size()); ++t)
          changed = std::max(changed, std::abs(a.channels[k][t] - c.channels[k][t]));
      EXPECT_GT(changed, 1e-4) << mode << " " << K;
      std::cout << "[ translation (+1, +0.5) ] consistent + adapted_offset " << mode << ", K = " << K << ": recovered "
                << a.recovered << ", max |difference| " << worst << " (against adapted_offset 0: " << changed << ")\n";
    }
}

// Replaying recorded problems (dcmpc bench, benchmarks/nmpc_replay_profile.cpp): with the recording's
// estimate given back (set_disturbance_estimate) a replay of every call reproduces the walk's commands
// bit for bit, and a replay of every 20th call plans with the recorded estimate, where the estimator
// alone would read the 20-period DCM jumps as a disturbance.
TEST(NmpcController, ReplayWithTheRecordedDisturbanceEstimate) {
  NmpcParameters p = consistent();
  p.disturbance_stages = 1;
  RecordedWalk walk(kRobot, GaitParameters{}, {test::push(0.0, 320.0, 2, 0.1)}, p);
  ASSERT_TRUE(walk.run().recovered());
  const std::vector<RecordedProblem>& recs = walk.recorder.records();
  const std::vector<ControllerInput> inputs = test::replay_inputs(recs);
  NmpcController c(p);
  ControllerOutput out;
  int nonzero = 0;
  for (size_t k = 0; k < inputs.size(); ++k) {
    ASSERT_TRUE(recs[k].has_disturbance_estimate);
    c.set_disturbance_estimate(recs[k].disturbance_estimate);
    c.compute(inputs[k], out);
    ASSERT_EQ(c.formulation().disturbance_shift(), recs[k].disturbance_estimate) << k;
    ASSERT_EQ(out.step_position_change, recs[k].output.step_position_change) << k;
    ASSERT_EQ(out.zmp_offset, recs[k].output.zmp_offset) << k;
    ASSERT_EQ(out.hip_acceleration, recs[k].output.hip_acceleration) << k;
    ASSERT_EQ(out.step_time_change, recs[k].output.step_time_change) << k;
    nonzero += recs[k].disturbance_estimate.cwiseAbs().maxCoeff() > 1e-3;
  }
  EXPECT_GT(nonzero, 20);
  // every 20th call: with the estimate given, each plan holds the recorded one (a phase change does not
  // zero it); without, the estimator's values move away from the recording's
  NmpcController given(p), alone(p);
  double off_given = 0.0, off_alone = 0.0;
  for (size_t k = 0; k < inputs.size(); k += 20) {
    given.set_disturbance_estimate(recs[k].disturbance_estimate);
    given.compute(inputs[k], out);
    off_given = std::max(off_given, (given.formulation().disturbance_shift() - recs[k].disturbance_estimate).cwiseAbs().maxCoeff());
    alone.compute(inputs[k], out);
    off_alone = std::max(off_alone, (alone.formulation().disturbance_shift() - recs[k].disturbance_estimate).cwiseAbs().maxCoeff());
  }
  EXPECT_EQ(off_given, 0.0);
  EXPECT_GT(off_alone, 0.05);
  std::cout << "[ replay every 20th call ] max |plan's estimate - recorded| with the estimate given " << off_given
            << " m, by the estimator alone " << off_alone << " m\n";
}

// The estimate is the CMP shift that explains the DCM: a DCM advanced over one control period by the
// model of the NMPC's own command with an extra CMP shift s gives back s.
TEST(NmpcController, DisturbanceEstimateIsTheShiftThatExplainsTheDcm) {
  NmpcParameters p = consistent();
  p.disturbance_stages = 1;
  RecordedWalk walk(kRobot, GaitParameters{}, {test::push(470.0, 0.0, 2)}, consistent());
  walk.run();
  const std::vector<ControllerInput> inputs = test::replay_inputs(walk.recorder.records());
  size_t k = 0;  // a tick in the middle of a single support
  while (k < inputs.size() && !(inputs[k].phase == 3 && std::abs(inputs[k].time_in_phase - 0.3) < 1e-9)) ++k;
  ASSERT_LT(k, inputs.size());
  for (const Vec2& s : {Vec2(0.0, 0.0), Vec2(0.05, -0.3), Vec2(-0.8, 0.4)}) {
    NmpcController c(p);
    ControllerInput in = inputs[k];
    ControllerOutput out;
    c.compute(in, out);
    EXPECT_EQ(c.disturbance_estimate(), Vec2(0.0, 0.0));  // no prediction before the first call
    const double dt = in.control_period;
    const Vec2 kh = p.cmp_per_hip_accel;
    const Vec2 cmp = in.support_foot + out.zmp_offset +
                     Vec2(kh[1] * out.hip_acceleration[1], kh[0] * out.hip_acceleration[0]) +
                     c.formulation().known_cmp_shift(0) + s;
    ControllerInput next = in;
    next.time += dt;
    next.time_in_phase += dt;
    next.dcm = cmp + (in.dcm - cmp) * std::exp(p.omega * dt);
    next.dcm_error = next.dcm - next.dcm_ref;
    next.previous_step_position_change = out.step_position_change;
    next.previous_step_time_change = out.step_time_change;
    c.compute(next, out);
    EXPECT_LT((c.disturbance_estimate() - s).cwiseAbs().maxCoeff(), 1e-9) << s.transpose();
    // with the low-pass (disturbance_filter_time tau) the first estimate is the fraction 1 - e^{-dt/tau} of s
    {
      NmpcParameters pf = p;
      pf.disturbance_filter_time = 0.02;
      NmpcController cf(pf);
      ControllerOutput of;
      cf.compute(in, of);
      const Vec2 cmp_f = in.support_foot + of.zmp_offset +
                         Vec2(kh[1] * of.hip_acceleration[1], kh[0] * of.hip_acceleration[0]) +
                         cf.formulation().known_cmp_shift(0) + s;
      ControllerInput nf = next;
      nf.dcm = cmp_f + (in.dcm - cmp_f) * std::exp(p.omega * dt);
      nf.dcm_error = nf.dcm - nf.dcm_ref;
      nf.previous_step_position_change = of.step_position_change;
      nf.previous_step_time_change = of.step_time_change;
      cf.compute(nf, of);
      const double a = 1.0 - std::exp(-dt / pf.disturbance_filter_time);
      EXPECT_LT((cf.disturbance_estimate() - a * s).cwiseAbs().maxCoeff(), 1e-9) << s.transpose();
    }
    // a new phase restarts it
    ControllerInput other = next;
    other.phase += 1;
    c.compute(other, out);
    EXPECT_EQ(c.formulation().disturbance_shift(), Vec2(0.0, 0.0));
  }
}

// The same with the multi-step lookahead (its offsets rho^j and footholds are relative quantities).
// N = 1: the tolerances above (1e-9; hip 1e-9 of its bound). N = 2: the later steps' delta_b^2 rows carry
// the factor E^1 E^2 ~ 164 (two 0.7 s steps) under w_db = 1e3, which amplifies the translated footholds'
// round-off in the least-weighted inputs: measured 5.8e-9 m (step_position_change_x) and 5.2e-8 rad/s^2
// (hip roll); 3e-7 rad/s^2 with a converged SQP (50 iterations, tolerance 1e-12), so it is the sub-QP's
// conditioning, not the SQP stop. With several bounds per active-set iteration (the projected step,
// docs/solver.md) the solver's path depends on a comparison of two costs, so the translated walk's
// round-off can take a different path to the same optimum: measured 2.7e-8 (dcm_offset_change_y) and
// 6.5e-7 rad/s^2 (hip roll). Tolerances for N = 2: 1e-7 (positions, times), 2e-6 rad/s^2 (hip).
TEST(NmpcController, ConsistentVariantWithLookaheadIsTranslationInvariant) {
  // N = 1, 2 with w_db on every delta b; then N = 1 and 2 with the slack options (slack 1: at the chain's end,
  // 3: at the end and normalised), the tolerances of their N
  // (+ 4: the chain-end capture condition on every stage)
  const std::pair<int, int> cases[] = {{1, 0}, {2, 0}, {1, 1}, {1, 3}, {2, 3}, {1, 7}};
  for (const auto& [N, slack] : cases) {
    NmpcParameters p = consistent();
    p.lookahead_steps = N;
    p.lookahead_slack_at_end = slack & 1;
    p.lookahead_slack_normalised = slack & 2;
    p.lookahead_capture = slack & 4;
    if (p.lookahead_capture) p.terminal_capture_stages = p.horizon;
    const PushParameters push = test::push(0.0, 400.0, 2);
    const Histories a = run_walk(p, Vec2(0.0, 0.0), QpBackend::kRiccati, GaitParameters{}, push);
    const Histories b = run_walk(p, Vec2(1.0, 0.5), QpBackend::kRiccati, GaitParameters{}, push);
    EXPECT_EQ(a.recovered, b.recovered);
    const double worst = max_channel_difference(a, b, [&](const std::string& name) {
      const bool hip = name.rfind("hip_accel", 0) == 0;
      if (N == 1) return hip ? 1e-9 * p.limits.hip_accel_max[0] : 1e-9;
      return hip ? 2e-6 : 1e-7;
    });
    std::cout << "[ translation (+1, +0.5) ] consistent + lookahead " << N << " slack " << slack << ": recovered "
              << a.recovered
              << ", max |difference| over the command channels " << worst << "\n";
  }
}

// Zero heap allocations per compute() with the lookahead, for the Riccati (13 inputs per stage) and
// the dense active-set backends; a replay of the Riccati recording is bit-identical.
TEST(NmpcController, LookaheadComputeDoesNotAllocate) {
  for (const int N : {1, 2}) {
    NmpcParameters p = consistent();
    p.lookahead_steps = N;
    RecordedWalk walk(kRobot, GaitParameters{}, {test::push(0.0, 400.0, 2)}, p);
    walk.run();
    const auto& records = walk.recorder.records();
    const std::vector<ControllerInput> inputs = test::replay_inputs(records);
    const size_t n = inputs.size();
    for (const QpBackend backend : {QpBackend::kRiccati, QpBackend::kActiveSet}) {
      NmpcController c(p, backend);
      std::vector<ControllerOutput> outputs(n);
      c.compute(inputs[0], outputs[0]);  // not counted
      test::AllocationGuard guard;
      for (size_t k = 1; k < n; ++k) c.compute(inputs[k], outputs[k]);
      const std::int64_t allocations = guard.allocations();
      double diff = 0.0;
      long failures = 0;
      for (size_t k = 0; k < n; ++k) {
        const ControllerOutput& a = outputs[k];
        const ControllerOutput& b = records[k].output;
        diff = std::max({diff, (a.zmp_offset - b.zmp_offset).cwiseAbs().maxCoeff(),
                         (a.hip_acceleration - b.hip_acceleration).cwiseAbs().maxCoeff(),
                         (a.step_position_change - b.step_position_change).cwiseAbs().maxCoeff(),
                         std::abs(a.step_time_change - b.step_time_change)});
        failures += a.status == Status::kQpFailure || a.status == Status::kInvalidInput;
      }
      const char* name = backend == QpBackend::kRiccati ? "riccati" : "active-set";
      std::cout << "[ allocations per compute ] lookahead " << N << ", " << name << ": " << allocations << " over "
                << n - 1 << " calls; replay vs recording max |diff| " << diff << "\n";
      EXPECT_EQ(allocations, 0) << name;
      EXPECT_EQ(failures, 0) << name;
      if (backend == QpBackend::kRiccati) {
        EXPECT_EQ(diff, 0.0);
      }
    }
  }
}

TEST(NmpcController, ReferenceVariantDependsOnTheWorldFrame) {
  const NmpcParameters p = test::reference_for(kRobot);
  const Histories a = run_walk(p, Vec2(0.0, 0.0));
  const Histories b = run_walk(p, Vec2(1.0, 0.5));
  const auto names = compared_channels();
  std::cout << "[ translation (+1, +0.5) ] reference variant, 470 N at step 2: recovered at the origin " << a.recovered
            << ", translated " << b.recovered << " (max |xi_err| " << a.max_dcm_error << " vs " << b.max_dcm_error
            << " m)\n";
  const size_t common = std::min(a.channels[0].size(), b.channels[0].size());
  std::cout << "    " << a.channels[0].size() << " vs " << b.channels[0].size() << " ticks; max |difference| over the first "
            << common << " ticks:\n";
  double worst = 0.0;
  for (size_t c = 0; c < names.size(); ++c) {
    const double d = test::max_abs_diff_prefix(a.channels[c], b.channels[c]);
    std::cout << "    " << std::left << std::setw(24) << names[c] << " " << d << "\n";
    RecordProperty("reference_translation_diff_um_" + names[c], static_cast<int>(std::lround(std::min(d, 1e3) * 1e6)));
    worst = std::max(worst, d);
  }
  RecordProperty("reference_translated_recovered", b.recovered ? 1 : 0);
  EXPECT_TRUE(a.recovered);
  // the released code's world-frame xi_ref (docs/formulation.md section 3, item 3): moving the
  // walk changes the commands
  EXPECT_GT(worst, 1e-6);
}

// ------------------------------------------------------------------------------------------------
// (f) Point foot (paper Fig. 6): foot 0 x 0, zmp_offset_max = 0, Table I point-foot weights;
// stride 0.1 m, 290 N for 0.05 s at 0.4 s of the 2nd step. The control ZMP is always zero.
// A point foot has no ankle: in single support the control ZMP is always 0 (paper Fig. 6). In double
// support the centre of pressure can still move between the two feet (control_zmp_range).
TEST(NmpcController, PointFootCommandsAControlZmpOnlyBetweenTheFeetInDoubleSupport) {
  RobotParameters robot;
  robot.foot_length = 0.0;
  robot.foot_width = 0.0;
  NmpcParameters p = test::nmpc_for(robot);
  ASSERT_EQ(p.limits.zmp_offset_max, Vec2::Zero());
  p.weights.dcm_error = Vec2(10.0, 10.0);
  p.weights.step_position = Vec2(1.0, 10.0);
  p.weights.dcm_offset = Vec2(1e5, 1e5);
  p.weights.step_time = 100.0;
  p.weights.hip = Vec2(0.1, 0.1);
  GaitParameters gait;
  gait.step_length = 0.1;
  gait.step_duration = 0.6;  // Fig. 6 caption: 0.6 s steps, push at 0.4 s of the 2nd step = 2.199 s
  RecordedWalk walk(robot, gait, {test::push(290.0, 0.0, 2, 0.4, 0.05)}, p);
  const SimulationSummary& s = walk.run();
  const auto zx = test::channel(walk.sim.log(), "zmp_offset_x"), zy = test::channel(walk.sim.log(), "zmp_offset_y");
  const auto support = test::channel(walk.sim.log(), "support");
  long nonzero = 0, double_support_used = 0, outside = 0;
  for (size_t k = 0; k < zx.size(); ++k)
    if (support[k] != 0.0) nonzero += (zx[k] != 0.0 || zy[k] != 0.0);
  double max_du = 0.0, min_dT = 0.0, max_hip = 0.0;
  for (const RecordedProblem& r : walk.recorder.records()) {
    const Vec2 pc = r.output.zmp_offset;
    if (r.input.double_support) {
      double_support_used += (pc.x() != 0.0 || pc.y() != 0.0);
      outside += ((pc.array() < r.input.zmp_offset_min.array() - 1e-12).any() ||
                  (pc.array() > r.input.zmp_offset_max.array() + 1e-12).any());
    } else {
      nonzero += (pc.x() != 0.0 || pc.y() != 0.0);
    }
    max_du = std::max(max_du, r.output.step_position_change.cwiseAbs().maxCoeff());
    min_dT = std::min(min_dT, r.output.step_time_change);
    max_hip = std::max(max_hip, r.output.hip_acceleration.cwiseAbs().maxCoeff());
  }
  std::cout << "[ point foot ] 290 N at step 2, 0.4 s (push from " << s.push_start_time << " s): recovered "
            << s.recovered() << ", max |xi_err| "
            << s.max_dcm_error << " m, nonzero control ZMP in single support " << nonzero << " times, in double support "
            << double_support_used << " times; other strategies: max |du| " << max_du
            << " m, min dT " << min_dT << " s, max |hip| " << max_hip << " rad/s^2\n";
  RecordProperty("point_foot_recovered", s.recovered() ? 1 : 0);
  EXPECT_EQ(nonzero, 0);
  EXPECT_GT(double_support_used, 0);  // the initial double support shifts the weight to the first stance foot
  EXPECT_EQ(outside, 0);
  EXPECT_EQ(s.status_counts[2] + s.status_counts[3], 0);
  EXPECT_GT(s.applied_impulse.x(), 14.0);
  // nominally 2.2 s (3 phases of 0.6 s + 0.4 s); earlier if the controller shortened steps before
  EXPECT_GT(s.push_start_time, 2.0);
  EXPECT_LE(s.push_start_time, 2.2 + 1e-9);
  EXPECT_TRUE(s.recovered()) << "paper Fig. 6: the point-foot model overcomes the push";
  // The paper's text says 0.7 s steps (its caption 0.6 s): measured, not asserted.
  gait.step_duration = 0.7;
  RecordedWalk slow(robot, gait, {test::push(290.0, 0.0, 2, 0.4, 0.05)}, p);
  const SimulationSummary& s7 = slow.run();
  long nonzero7 = 0;
  for (const RecordedProblem& r : slow.recorder.records())
    if (!r.input.double_support) nonzero7 += (r.output.zmp_offset.x() != 0.0 || r.output.zmp_offset.y() != 0.0);
  std::cout << "[ point foot ] same with 0.7 s steps: recovered " << s7.recovered() << ", max |xi_err| " << s7.max_dcm_error
            << " m, fall time " << s7.fall_time << " s, nonzero control ZMP in single support " << nonzero7 << " times\n";
  EXPECT_EQ(nonzero7, 0);
}

// ------------------------------------------------------------------------------------------------
// (g) + (h) SQP convergence and the iteration cap on recorded problems.
std::vector<ControllerInput> recorded_problems(std::vector<RecordedProblem>& storage) {
  const NmpcParameters p = consistent();
  RecordedWalk walk(kRobot, short_walk(), {test::push(470.0, 0.0, 1)}, p);
  EXPECT_TRUE(walk.run().recovered());
  const auto& records = walk.recorder.records();
  // every 50th call, and every 5th call of the 0.3 s from the push on (phase 2 starts near 1400)
  for (size_t k = 0; k < records.size(); ++k)
    if (k % 50 == 0 || (k >= 1400 && k < 1700 && k % 5 == 0)) storage.push_back(records[k]);
  return test::replay_inputs(storage);
}

TEST(NmpcController, SqpConvergesWithALargeIterationCap) {
  std::vector<RecordedProblem> storage;
  const std::vector<ControllerInput> inputs = recorded_problems(storage);
  NmpcParameters p = consistent();
  p.max_sqp_iterations = 200;
  int max_iterations = 0, not_ok = 0;
  double worst_residual = 0.0, worst_step = 0.0;
  for (const bool warm_sequence : {false, true}) {
    NmpcController sequence(p);
    for (size_t k = 0; k < inputs.size(); ++k) {
      NmpcController fresh(p);
      NmpcController& c = warm_sequence ? sequence : fresh;
      ControllerOutput o;
      const Status s = c.compute(inputs[k], o);
      if (s != Status::kOk) ++not_ok;
      EXPECT_EQ(s, Status::kOk) << "problem " << k << " (t " << inputs[k].time << "): " << to_string(s) << " after "
                                << o.sqp_iterations << " SQP iterations, last step " << c.last_step();
      EXPECT_LT(c.last_step(), p.sqp_tolerance) << "problem " << k;
      EXPECT_LT(c.last_residual(), 1e-9) << "problem " << k;
      EXPECT_TRUE(within_stage0_bounds(o, c.formulation())) << "problem " << k;
      max_iterations = std::max(max_iterations, o.sqp_iterations);
      worst_residual = std::max(worst_residual, c.last_residual());
      worst_step = std::max(worst_step, c.last_step());
    }
  }
  std::cout << "[ sqp convergence ] " << inputs.size() << " recorded problems (cold and as a sequence): max SQP "
            << "iterations " << max_iterations << ", max final scaled step " << worst_step << ", max equality residual "
            << worst_residual << ", not converged " << not_ok << "\n";
}

// One SQP stop test against another on the recorded problems, each solved cold (a fresh controller
// per problem) and warm-started as in the loop: the same statuses, never more SQP iterations with
// `on`, a converged stop (last step below sqp_tolerance) wherever it is ok; `difference(a, oa, b, ob)`
// measures one pair of solves (the largest is kept).
struct StopComparison {
  size_t solves = 0;
  long sqp_on = 0, sqp_off = 0, stopped_early = 0;
  double worst = 0.0;
};
template <class Difference>
StopComparison compare_stops(const NmpcParameters& on, const NmpcParameters& off, Difference difference) {
  std::vector<RecordedProblem> storage;
  const std::vector<ControllerInput> inputs = recorded_problems(storage);
  StopComparison c;
  for (const bool warm_sequence : {false, true}) {
    NmpcController seq_on(on), seq_off(off);
    for (size_t k = 0; k < inputs.size(); ++k) {
      NmpcController fresh_on(on), fresh_off(off);
      NmpcController& a = warm_sequence ? seq_on : fresh_on;
      NmpcController& b = warm_sequence ? seq_off : fresh_off;
      ControllerOutput oa, ob;
      const Status sa = a.compute(inputs[k], oa), sb = b.compute(inputs[k], ob);
      EXPECT_EQ(sa, sb) << "problem " << k;
      EXPECT_LE(oa.sqp_iterations, ob.sqp_iterations) << "problem " << k;
      c.worst = std::max(c.worst, difference(a, oa, b, ob));
      c.sqp_on += oa.sqp_iterations;
      c.sqp_off += ob.sqp_iterations;
      c.stopped_early += oa.sqp_iterations < ob.sqp_iterations;
      ++c.solves;
      if (sa == Status::kOk) {
        EXPECT_LT(a.last_step(), on.sqp_tolerance) << "problem " << k;
      }
    }
  }
  return c;
}

// The KKT stop (NmpcParameters::kkt_stop, docs/solver.md) ends the SQP only where one more
// iteration would return the same iterate: the same commands (to round-off) and statuses as the
// step test alone, with fewer SQP iterations, warm-started as in the loop and cold.
TEST(NmpcController, KktStopChangesNoCommandAndSavesIterations) {
  NmpcParameters on = consistent(), off = consistent();
  off.kkt_stop = false;
  ASSERT_TRUE(on.kkt_stop);  // the default
  on.predicted_stop = off.predicted_stop = false;  // (its own test below)
  const StopComparison c = compare_stops(on, off, [](const NmpcController&, const ControllerOutput& oa,
                                                     const NmpcController&, const ControllerOutput& ob) {
    return std::max({(oa.zmp_offset - ob.zmp_offset).cwiseAbs().maxCoeff(),
                     (oa.hip_acceleration - ob.hip_acceleration).cwiseAbs().maxCoeff(),
                     (oa.step_position_change - ob.step_position_change).cwiseAbs().maxCoeff(),
                     (oa.dcm_offset_change - ob.dcm_offset_change).cwiseAbs().maxCoeff(),
                     std::abs(oa.step_time_change - ob.step_time_change)});
  });
  std::cout << "[ kkt stop ] " << c.solves << " solves: SQP iterations " << c.sqp_off << " -> " << c.sqp_on << " ("
            << c.stopped_early << " calls stopped earlier), max |command difference| " << c.worst << "\n";
  EXPECT_LT(c.worst, 1e-12);
  EXPECT_GT(c.stopped_early, 0);
}

// The predicted stop (NmpcParameters::predicted_stop, docs/solver.md) ends the SQP one iteration
// early only when the next step is predicted below sqp_tolerance: the same statuses as without it,
// never more SQP iterations, fewer in total, and every plan within sqp_tolerance (scaled, all
// stages) of the plan with one more iteration, cold and warm-started as in the loop.
TEST(NmpcController, PredictedStopKeepsPlansWithinToleranceAndSavesIterations) {
  NmpcParameters on = consistent(), off = consistent();
  off.predicted_stop = false;
  ASSERT_TRUE(on.predicted_stop);  // the default
  const StopComparison c = compare_stops(on, off, [](const NmpcController& a, const ControllerOutput&,
                                                     const NmpcController& b, const ControllerOutput&) {
    return (a.solution() - b.solution()).cwiseQuotient(a.formulation().scale()).cwiseAbs().maxCoeff();
  });
  std::cout << "[ predicted stop ] " << c.solves << " solves: SQP iterations " << c.sqp_off << " -> " << c.sqp_on
            << " (" << c.stopped_early << " calls stopped earlier), max scaled plan difference " << c.worst << "\n";
  EXPECT_LT(c.worst, on.sqp_tolerance);
  EXPECT_GT(c.stopped_early, 0);
  EXPECT_LT(c.sqp_on, c.sqp_off);
}

TEST(NmpcController, SingleSqpIterationReportsIterationCapAndStaysBounded) {
  std::vector<RecordedProblem> storage;
  const std::vector<ControllerInput> inputs = recorded_problems(storage);
  NmpcParameters p = consistent();
  p.max_sqp_iterations = 1;
  long caps = 0, oks = 0;
  for (const bool warm_sequence : {false, true}) {
    NmpcController sequence(p);
    for (size_t k = 0; k < inputs.size(); ++k) {
      NmpcController fresh(p);
      NmpcController& c = warm_sequence ? sequence : fresh;
      ControllerOutput o;
      const Status s = c.compute(inputs[k], o);
      EXPECT_EQ(o.sqp_iterations, 1);
      if (c.last_step() < p.sqp_tolerance) {
        EXPECT_EQ(s, Status::kOk) << "problem " << k << ", step " << c.last_step();
        ++oks;
      } else {
        EXPECT_EQ(s, Status::kIterationCap) << "problem " << k << ", step " << c.last_step();
        ++caps;
      }
      EXPECT_TRUE(within_limits(o, p)) << "problem " << k;
      EXPECT_TRUE(within_stage0_bounds(o, c.formulation())) << "problem " << k;
    }
  }
  std::cout << "[ one SQP iteration ] " << 2 * inputs.size() << " solves: iteration_cap " << caps << ", ok " << oks << "\n";
  EXPECT_GT(caps, 0);
}

// ------------------------------------------------------------------------------------------------
// (i) The QP backends in closed loop: the same push (400 N at the beginning of step 1 of a 2-step
// walk), the same result. The controller runs every 10 ms here to keep the ProxQP run short
// (ProxQP needs ~10-40 ms per call at 1 kHz in this build).
TEST(NmpcController, BackendsAgreeInClosedLoop) {
  const NmpcParameters p = consistent();
  GaitParameters gait;
  gait.number_of_steps = 2;
  LoopSettings loop;
  loop.control_period = 0.01;
  const PushParameters push = test::push(400.0, 0.0, 1);
  SimulationSummary sr, sa, sp;
  const Histories riccati = run_walk(p, Vec2::Zero(), QpBackend::kRiccati, gait, push, loop, &sr);
  const Histories dense = run_walk(p, Vec2::Zero(), QpBackend::kActiveSet, gait, push, loop, &sa);
  const Histories prox = run_walk(p, Vec2::Zero(), QpBackend::kProxQp, gait, push, loop, &sp);
  const auto names = compared_channels();
  double d_dense = 0.0, d_prox = 0.0;
  for (size_t c = 0; c < names.size(); ++c) {
    const double a = test::max_abs_diff(riccati.channels[c], dense.channels[c]);
    const double b = test::max_abs_diff(riccati.channels[c], prox.channels[c]);
    std::cout << "    " << std::left << std::setw(24) << names[c] << " |riccati - active-set| " << std::setw(12) << a
              << " |riccati - proxqp| " << b << "\n";
    d_dense = std::max(d_dense, a);
    d_prox = std::max(d_prox, b);
  }
  auto statuses = [](const SimulationSummary& s) {
    return std::to_string(s.status_counts[0]) + "/" + std::to_string(s.status_counts[1]) + "/" +
           std::to_string(s.status_counts[2]) + "/" + std::to_string(s.status_counts[3]);
  };
  std::cout << "[ backends, closed loop ] recovered: riccati " << riccati.recovered << ", active-set " << dense.recovered
            << ", proxqp " << prox.recovered << "; statuses ok/cap/qp_failure/invalid: " << statuses(sr) << ", "
            << statuses(sa) << ", " << statuses(sp) << "; max |difference| vs riccati: active-set " << d_dense
            << ", proxqp " << d_prox << "\n";
  RecordProperty("closed_loop_active_set_vs_riccati_e12", static_cast<int>(std::lround(std::min(d_dense, 1e-3) * 1e12)));
  RecordProperty("closed_loop_proxqp_vs_riccati_um", static_cast<int>(std::lround(std::min(d_prox, 1e3) * 1e6)));
  EXPECT_TRUE(riccati.recovered);
  EXPECT_EQ(dense.recovered, riccati.recovered);
  EXPECT_EQ(prox.recovered, riccati.recovered);
  EXPECT_LT(d_dense, 1e-8);
  EXPECT_EQ(sp.status_counts[3], 0);
  // ProxQP must not report QP failures here: with the first problem's Ruiz equilibration kept
  // across updates it did (false "primal infeasible"; test_qp_backends,
  // ProxQpRepeatedSolvesMatchFreshSolves) and its commands differed by up to 0.2 s in delta T.
  EXPECT_EQ(sp.status_counts[2], 0);
  EXPECT_LT(d_prox, 1e-6);
}

}  // namespace

namespace {

// What an integrator writes by hand: single support of step 2, the reference DCM and the foothold
// held over the horizon, the time in the step advancing by Delta per stage.
struct HandFilled {
  ControllerInput in;
  HorizonReference h;
  explicit HandFilled(const NmpcParameters& p, const Vec2& dcm_error) {
    in.time = 2.3;
    in.phase = 3;
    in.phase_count = 11;
    in.double_support = false;
    in.step_adjustable = true;
    in.time_in_phase = 0.2;
    in.step_duration_ref = 0.7;
    in.dcm_ref = Vec2(0.25, -0.08);
    in.support_foot = Vec2(0.225, -0.11);
    in.next_foothold = Vec2(0.375, 0.11);
    in.dcm_error = dcm_error;
    in.dcm = in.dcm_ref + dcm_error;
    in.zmp_offset_min = -p.limits.zmp_offset_max;
    in.zmp_offset_max = p.limits.zmp_offset_max;
    h.length = p.horizon;
    h.stage_time = p.stage_time;
    for (int i = 0; i < p.horizon; ++i) {
      const size_t k = static_cast<size_t>(i);
      h.dcm[k] = in.dcm_ref;
      h.foothold[k] = in.support_foot;
      h.phase[k] = in.phase;
      h.time_in_phase[k] = in.time_in_phase + i * p.stage_time;
      h.step_duration[k] = in.step_duration_ref;
    }
    in.horizon = &h;
  }
  HandFilled(const HandFilled&) = delete;
};

// Each NMPC-specific rule of the input contract gives invalid_input with its explanation, and the
// ankle-only fallback of docs/input-contract.md.
TEST(NmpcValidateInput, MissingHorizonShortHorizonAndStageTimeMismatchAreExplained) {
  const NmpcParameters p = consistent();
  NmpcController c(p);
  HandFilled pb(p, Vec2(0.02, 0.0));
  EXPECT_TRUE(c.validate_input(pb.in).ok()) << c.validate_input(pb.in).message();
  struct Case {
    const char* name;
    void (*spoil)(HandFilled&);
    InputRule rule;
    const char* message;
  };
  const Case cases[] = {
      {"null horizon", [](HandFilled& x) { x.in.horizon = nullptr; }, InputRule::kMissing,
       "horizon: required (15 stages), got null"},
      {"horizon shorter than H", [](HandFilled& x) { x.h.length = 5; }, InputRule::kRange,
       "horizon.length: must be in [15, 64], got 5"},
      {"20 ms stages", [](HandFilled& x) { x.h.stage_time = 0.02; }, InputRule::kMismatch,
       "horizon.stage_time: must equal NmpcParameters::stage_time = 0.025 s, got 0.02"},
      {"a generic rule first", [](HandFilled& x) { x.h.step_duration[4] = 0.0; }, InputRule::kOpenRange,
       "horizon.step_duration[4]: must be in (0, 10] s, got 0"},
  };
  for (const Case& k : cases) {
    HandFilled bad(p, Vec2(0.02, 0.0));
    k.spoil(bad);
    const InputCheck check = c.validate_input(bad.in);
    EXPECT_EQ(check.rule, k.rule) << k.name;
    EXPECT_EQ(check.message(), k.message) << k.name;
    ControllerOutput o;
    EXPECT_EQ(c.compute(bad.in, o), Status::kInvalidInput) << k.name;
    // the fallback: dead-beat ankle feedback inside the foot, nothing else
    EXPECT_GT(o.zmp_offset.x(), 0.0) << k.name;
    EXPECT_LE(o.zmp_offset.x(), p.limits.zmp_offset_max.x()) << k.name;
    EXPECT_EQ(o.hip_acceleration, Vec2::Zero()) << k.name;
    EXPECT_EQ(o.step_time_change, 0.0) << k.name;
  }
  // a stage time equal up to rounding is the same problem
  pb.h.stage_time = p.stage_time * (1.0 + 1e-12);
  EXPECT_TRUE(c.validate_input(pb.in).ok());
  // the generic contract alone does not know the controller's H or Delta
  pb.in.horizon = nullptr;
  EXPECT_TRUE(dcmpc::validate(pb.in).ok());
}

// Why a hand-filled horizon gave iteration_cap on the first call: not the input (it is valid)
// but the cold start. From the zero iterate, the Gauss-Newton SQP needs more than the default 3
// iterations when the DCM error is not zero (the step-time lever e^{omega dT} is nonlinear); the
// command is the last iterate, inside its bounds and close to the converged one, and the next
// call, warm-started from it, converges. With no DCM error the zero plan is optimal at once.
TEST(NmpcValidateInput, HandFilledHorizonFirstCallIterationCapIsTheColdStart) {
  const NmpcParameters p = consistent();
  ASSERT_EQ(p.max_sqp_iterations, 3);
  {
    HandFilled still(p, Vec2::Zero());
    NmpcController c(p);
    ControllerOutput o;
    EXPECT_EQ(c.compute(still.in, o), Status::kOk);
  }
  HandFilled pb(p, Vec2(0.05, 0.0));
  NmpcController c(p);
  ASSERT_TRUE(c.validate_input(pb.in).ok());
  ControllerOutput first, second;
  EXPECT_EQ(c.compute(pb.in, first), Status::kIterationCap);
  EXPECT_EQ(first.sqp_iterations, p.max_sqp_iterations);
  EXPECT_GT(c.last_step(), p.sqp_tolerance);  // NmpcController::last_step() says how far
  EXPECT_TRUE(within_stage0_bounds(first, c.formulation()));
  EXPECT_EQ(c.compute(pb.in, second), Status::kOk);  // warm start
  NmpcParameters many = p;
  many.max_sqp_iterations = 50;
  NmpcController converged(many);
  ControllerOutput ref;
  EXPECT_EQ(converged.compute(pb.in, ref), Status::kOk);
  EXPECT_LT(ref.sqp_iterations, 50);
  EXPECT_NEAR(first.zmp_offset.x(), ref.zmp_offset.x(), 1e-3);
  EXPECT_NEAR(first.hip_acceleration[1], ref.hip_acceleration[1], 1e-2);
  EXPECT_NEAR(second.zmp_offset.x(), ref.zmp_offset.x(), 1e-6);
}

}  // namespace

namespace {

// The real-time-iteration split: prepare() with the previous tick's DCM error (the new one is
// not measured yet), then feedback() with the measured one, gives compute()'s commands over a
// recorded pushed walk, for every backend; neither half allocates (riccati, active-set).
void expect_split_equals_compute(const NmpcParameters& p, const PushParameters& push) {
  RecordedWalk walk(kRobot, GaitParameters{}, {push}, p);
  ASSERT_TRUE(walk.run().recovered());
  const std::vector<ControllerInput> inputs = test::replay_inputs(walk.recorder.records());
  const size_t n = inputs.size();
  ASSERT_GT(n, 1000u);
  for (const QpBackend backend : {QpBackend::kRiccati, QpBackend::kActiveSet, QpBackend::kProxQp}) {
    // ProxQP is slow: the 200 calls around the push (step 2 starts at call ~2100), from a cold start
    const size_t first = backend == QpBackend::kProxQp ? 2050 : 0, last = backend == QpBackend::kProxQp ? 2250 : n;
    NmpcController whole(p, backend), split(p, backend);
    std::vector<ControllerOutput> a(n), b(n);
    for (size_t k = first; k < last; ++k) whole.compute(inputs[k], a[k]);
    ControllerInput stale = inputs[first];
    split.compute(inputs[first], b[first]);  // not counted
    test::AllocationGuard guard;
    for (size_t k = first + 1; k < last; ++k) {
      stale = inputs[k];
      stale.dcm_error = inputs[k - 1].dcm_error;  // what is known before the measurement
      stale.dcm = inputs[k - 1].dcm;
      EXPECT_EQ(split.prepare(stale), Status::kOk);
      split.feedback(inputs[k].dcm_error, b[k]);
    }
    const std::int64_t allocations = guard.allocations();
    double diff = 0.0;
    long differing_status = 0, moved = 0;
    for (size_t k = first; k < last; ++k) {
      diff = std::max({diff, (a[k].zmp_offset - b[k].zmp_offset).cwiseAbs().maxCoeff(),
                       (a[k].hip_acceleration - b[k].hip_acceleration).cwiseAbs().maxCoeff(),
                       (a[k].step_position_change - b[k].step_position_change).cwiseAbs().maxCoeff(),
                       (a[k].dcm_offset_change - b[k].dcm_offset_change).cwiseAbs().maxCoeff(),
                       std::abs(a[k].step_time_change - b[k].step_time_change)});
      differing_status += a[k].status != b[k].status || a[k].sqp_iterations != b[k].sqp_iterations;
      moved += k > first && inputs[k].dcm_error != inputs[k - 1].dcm_error;
    }
    const char* name = backend == QpBackend::kRiccati ? "riccati" : backend == QpBackend::kActiveSet ? "active-set" : "proxqp";
    std::cout << "[ prepare/feedback ] " << name << ": max |diff| vs compute() " << diff << " over " << last - first
              << " calls (" << moved << " with a new DCM error), " << allocations << " allocations\n";
    EXPECT_GT(moved, static_cast<long>((last - first) / 2)) << "the stale error must differ from the measured one";
    EXPECT_LE(diff, 1e-12) << name;
    EXPECT_EQ(differing_status, 0) << name;
    if (backend != QpBackend::kProxQp) {
      EXPECT_EQ(allocations, 0) << name;
    }
  }
}

TEST(NmpcPrepareFeedback, EqualsComputeOnRecordedPushedWalkWithoutAllocating) {
  expect_split_equals_compute(consistent(), test::push(470.0, 0.0, 2));
}

// The terminal capture term on every stage: stage 0's term depends on the measured error (its
// relation is linearised at xi_0) and is refilled in the feedback phase.
TEST(NmpcPrepareFeedback, EqualsComputeWithTheTerminalCaptureTermOnEveryStage) {
  NmpcParameters p = consistent();
  p.terminal_capture = true;
  p.terminal_capture_stages = p.horizon;
  expect_split_equals_compute(p, test::push(0.0, 400.0, 2));
}

// The disturbance feedforward: its estimate comes from the feedback phase's error, its shift enters the
// next prepare.
TEST(NmpcPrepareFeedback, EqualsComputeWithTheDisturbanceFeedforward) {
  NmpcParameters p = consistent();
  p.disturbance_stages = 1;
  expect_split_equals_compute(p, test::push(0.0, 400.0, 2));
}

// The multi-step lookahead: stage 0's later-step rows depend on the measured error too (through its
// relation, linearised at xi_0) and are refilled in the feedback phase.
TEST(NmpcPrepareFeedback, EqualsComputeWithTheLookahead) {
  NmpcParameters p = consistent();
  p.lookahead_steps = 2;
  expect_split_equals_compute(p, test::push(0.0, 400.0, 2));
}

TEST(NmpcPrepareFeedback, FeedbackWithoutPrepareOrWithABadMeasurementIsInvalidInput) {
  const NmpcParameters p = consistent();
  HandFilled pb(p, Vec2(0.03, 0.01));
  NmpcController c(p);
  ControllerOutput o;
  EXPECT_EQ(c.feedback(Vec2(0.03, 0.01), o), Status::kInvalidInput);  // nothing prepared
  EXPECT_TRUE(test::finite(o));
  ASSERT_EQ(c.prepare(pb.in), Status::kOk);
  EXPECT_NE(c.feedback(Vec2(0.03, 0.01), o), Status::kInvalidInput);
  EXPECT_EQ(c.feedback(Vec2(0.03, 0.01), o), Status::kInvalidInput);  // one feedback per prepare
  ASSERT_EQ(c.prepare(pb.in), Status::kOk);
  EXPECT_EQ(c.feedback(Vec2(kNaN, 0.0), o), Status::kInvalidInput);
  EXPECT_TRUE(within_limits(o, p));
  ASSERT_EQ(c.prepare(pb.in), Status::kOk);
  EXPECT_EQ(c.feedback(Vec2(0.0, 150.0), o), Status::kInvalidInput);
  EXPECT_TRUE(within_limits(o, p));
  // an invalid prepared input stays invalid whatever the measurement
  pb.h.stage_time = 0.02;
  EXPECT_EQ(c.prepare(pb.in), Status::kInvalidInput);
  EXPECT_EQ(c.feedback(Vec2(0.03, 0.01), o), Status::kInvalidInput);
}

}  // namespace

namespace {

// ------------------------------------------------------------------------------------------------
// The wall-clock budget (NmpcParameters::time_budget), made deterministic with an injected clock.

// A fake clock: every read advances it by `step` seconds; counts the reads.
struct FakeClock {
  double t = 0.0;
  double step = 1.0;
  long reads = 0;
  static double read(void* self) noexcept {
    auto* c = static_cast<FakeClock*>(self);
    ++c->reads;
    return c->t += c->step;
  }
};

const char* backend_name(QpBackend b) {
  return b == QpBackend::kRiccati ? "riccati" : b == QpBackend::kActiveSet ? "active-set" : "proxqp";
}

// Every variable of the controller's last plan inside its bounds (the states are free).
::testing::AssertionResult plan_within_bounds(const NmpcController& c) {
  const Eigen::VectorXd& v = c.solution();
  const NmpcFormulation& f = c.formulation();
  if (!v.allFinite()) return ::testing::AssertionFailure() << "non-finite plan";
  for (Eigen::Index k = 0; k < v.size(); ++k)
    if (v[k] < f.lower()[k] - 1e-12 || v[k] > f.upper()[k] + 1e-12)
      return ::testing::AssertionFailure() << "plan variable " << k << " = " << v[k] << " outside [" << f.lower()[k]
                                           << ", " << f.upper()[k] << "]";
  return ::testing::AssertionSuccess();
}

// A budget smaller than one QP (1 ns; the fake clock advances 1 s per read): every call stops
// after one active-set iteration of the first sub-QP with status time_budget_exceeded (unless
// that first iterate already converged), a bounded command, a plan inside its bounds, and
// exactly the command of a budget-less controller capped at one QP iteration and one SQP
// iteration (the same iterate). The clock is read at most 3 times per call.
TEST(NmpcTimeBudget, ABudgetSmallerThanOneQpGivesTheFirstFeasibleIterateAndItsStatus) {
  std::vector<RecordedProblem> storage;
  const std::vector<ControllerInput> inputs = recorded_problems(storage);
  NmpcParameters p = consistent();
  p.time_budget = 1e-9;
  NmpcParameters capped = consistent();
  capped.max_sqp_iterations = 1;
  capped.max_qp_iterations = 1;
  capped.qp_fallback_iterations = 0;  // the active set's first iterate, not the fallback's answer at its budget
  for (const QpBackend backend : {QpBackend::kRiccati, QpBackend::kActiveSet}) {
    long exceeded = 0, ok = 0, max_reads = 0;
    for (const bool warm_sequence : {false, true}) {
      NmpcController seq_budget(p, backend), seq_capped(capped, backend);
      FakeClock seq_clock;
      seq_budget.set_clock(&FakeClock::read, &seq_clock);
      for (size_t k = 0; k < inputs.size(); ++k) {
        NmpcController fresh_budget(p, backend), fresh_capped(capped, backend);
        FakeClock fresh_clock;
        fresh_budget.set_clock(&FakeClock::read, &fresh_clock);
        NmpcController& c = warm_sequence ? seq_budget : fresh_budget;
        NmpcController& ref = warm_sequence ? seq_capped : fresh_capped;
        FakeClock& clock = warm_sequence ? seq_clock : fresh_clock;
        const long reads0 = clock.reads;
        ControllerOutput o, r;
        const Status s = c.compute(inputs[k], o);
        ref.compute(inputs[k], r);
        max_reads = std::max(max_reads, clock.reads - reads0);
        EXPECT_LE(clock.reads - reads0, 3) << "problem " << k;
        EXPECT_EQ(o.sqp_iterations, 1) << "problem " << k;
        EXPECT_EQ(o.qp_iterations, 1) << "problem " << k;
        if (c.last_step() < p.sqp_tolerance) {
          ++ok;
          EXPECT_EQ(s, Status::kOk) << "problem " << k;
        } else {
          ++exceeded;
          EXPECT_EQ(s, Status::kTimeBudgetExceeded) << "problem " << k << ": " << to_string(s);
        }
        EXPECT_EQ(o.status, s);
        // (in double support the control ZMP may use the support region between the feet)
        if (!inputs[k].double_support) {
          EXPECT_TRUE(within_limits(o, p)) << "problem " << k;
        }
        EXPECT_TRUE(within_stage0_bounds(o, c.formulation())) << "problem " << k;
        EXPECT_TRUE(plan_within_bounds(c)) << "problem " << k;
        EXPECT_EQ(o.zmp_offset, r.zmp_offset) << "problem " << k;
        EXPECT_EQ(o.hip_acceleration, r.hip_acceleration) << "problem " << k;
        EXPECT_EQ(o.step_position_change, r.step_position_change) << "problem " << k;
        EXPECT_EQ(o.step_time_change, r.step_time_change) << "problem " << k;
      }
    }
    std::cout << "[ time budget 1 ns ] " << backend_name(backend) << ": " << 2 * inputs.size()
              << " solves: time_budget_exceeded " << exceeded << ", ok " << ok << ", max clock reads per call "
              << max_reads << "\n";
    EXPECT_GT(exceeded, static_cast<long>(inputs.size()));
  }
}

// ProxQP's QP is not interrupted: the budget stops the SQP after its first QP.
TEST(NmpcTimeBudget, ProxQpStopsAfterItsFirstQp) {
  std::vector<RecordedProblem> storage;
  const std::vector<ControllerInput> inputs = recorded_problems(storage);
  NmpcParameters p = consistent();
  p.time_budget = 1e-9;
  long exceeded = 0;
  for (size_t k = 0; k < inputs.size(); k += 4) {
    NmpcController c(p, QpBackend::kProxQp);
    FakeClock clock;
    c.set_clock(&FakeClock::read, &clock);
    ControllerOutput o;
    const Status s = c.compute(inputs[k], o);
    EXPECT_EQ(o.sqp_iterations, 1) << "problem " << k;
    EXPECT_LE(clock.reads, 2) << "problem " << k;
    EXPECT_TRUE(s == Status::kTimeBudgetExceeded || s == Status::kOk) << "problem " << k << ": " << to_string(s);
    exceeded += s == Status::kTimeBudgetExceeded;
    EXPECT_TRUE(within_stage0_bounds(o, c.formulation())) << "problem " << k;
    if (!inputs[k].double_support) {
      EXPECT_TRUE(within_limits(o, p)) << "problem " << k;
    }
  }
  EXPECT_GT(exceeded, 0);
}

// A budget that is never spent (a clock that stands still) changes nothing: the same commands,
// statuses and iterations as without a budget, over a recorded pushed walk, without allocating;
// the clock is read at most 1 + SQP iterations + QP iterations times per call.
TEST(NmpcTimeBudget, AnUnspentBudgetChangesNothingAndDoesNotAllocate) {
  const NmpcParameters off = consistent();
  RecordedWalk walk(kRobot, GaitParameters{}, {test::push(470.0, 0.0, 2)}, off);
  ASSERT_TRUE(walk.run().recovered());
  const std::vector<ControllerInput> inputs = test::replay_inputs(walk.recorder.records());
  NmpcParameters on = off;
  on.time_budget = 1e-3;
  for (const QpBackend backend : {QpBackend::kRiccati, QpBackend::kActiveSet}) {
    NmpcController a(off, backend), b(on, backend);
    FakeClock still;
    still.step = 0.0;
    b.set_clock(&FakeClock::read, &still);
    ControllerOutput oa, ob;
    a.compute(inputs[0], oa);
    b.compute(inputs[0], ob);  // not counted
    long differing = 0, excess_reads = 0;
    test::AllocationGuard guard;
    for (size_t k = 1; k < inputs.size(); ++k) {
      a.compute(inputs[k], oa);
      const long reads0 = still.reads;
      b.compute(inputs[k], ob);
      excess_reads += still.reads - reads0 > 1 + ob.sqp_iterations + ob.qp_iterations;
      differing += oa.status != ob.status || oa.sqp_iterations != ob.sqp_iterations ||
                   oa.qp_iterations != ob.qp_iterations || oa.zmp_offset != ob.zmp_offset ||
                   oa.hip_acceleration != ob.hip_acceleration || oa.step_position_change != ob.step_position_change ||
                   oa.step_time_change != ob.step_time_change;
    }
    EXPECT_EQ(guard.allocations(), 0) << backend_name(backend);
    EXPECT_EQ(differing, 0) << backend_name(backend);
    EXPECT_EQ(excess_reads, 0) << backend_name(backend);
    EXPECT_GT(still.reads, static_cast<long>(inputs.size())) << "the clock is read";
  }
  // the default steady clock and a budget of 1 s (never spent here): no allocation either
  NmpcParameters long_budget = off;
  long_budget.time_budget = 1.0;
  NmpcController steady(long_budget);
  ControllerOutput o;
  steady.compute(inputs[0], o);
  test::AllocationGuard guard;
  for (size_t k = 1; k < inputs.size(); ++k) steady.compute(inputs[k], o);
  EXPECT_EQ(guard.allocations(), 0);
}

// The real steady clock with a 1 ns budget gives the same as the fake clock (the budget is
// spent by the time of the first check); feedback() alone starts its own budget.
TEST(NmpcTimeBudget, SteadyClockOneNanosecondAndFeedbackAlone) {
  std::vector<RecordedProblem> storage;
  const std::vector<ControllerInput> inputs = recorded_problems(storage);
  NmpcParameters p = consistent();
  p.time_budget = 1e-9;
  long exceeded = 0;
  for (size_t k = 0; k < inputs.size(); ++k) {
    NmpcController real(p), fake(p), split(p);
    FakeClock clock, clock2;
    fake.set_clock(&FakeClock::read, &clock);
    split.set_clock(&FakeClock::read, &clock2);
    ControllerOutput a, b, c;
    const Status sa = real.compute(inputs[k], a);
    const Status sb = fake.compute(inputs[k], b);
    ASSERT_EQ(split.prepare(inputs[k]), Status::kOk);
    EXPECT_EQ(clock2.reads, 0) << "prepare() does not read the clock";
    const Status sc = split.feedback(inputs[k].dcm_error, c);
    EXPECT_EQ(sa, sb) << "problem " << k;
    EXPECT_EQ(sc, sb) << "problem " << k;
    EXPECT_EQ(a.zmp_offset, b.zmp_offset) << "problem " << k;
    EXPECT_EQ(c.zmp_offset, b.zmp_offset) << "problem " << k;
    EXPECT_EQ(c.hip_acceleration, b.hip_acceleration) << "problem " << k;
    exceeded += sa == Status::kTimeBudgetExceeded;
  }
  EXPECT_GT(exceeded, 0);
  EXPECT_STREQ(to_string(Status::kTimeBudgetExceeded), "time_budget_exceeded");
}

TEST(NmpcTimeBudget, OutOfRangeBudgetIsRejectedNamingTheField) {
  NmpcParameters p = consistent();
  for (const double bad : {-1e-3, 1.5, kNaN}) {
    p.time_budget = bad;
    EXPECT_NE(validate(p).find("controller.time_budget: must be in [0, 1] s"), std::string::npos) << validate(p);
    EXPECT_THROW(NmpcController c(p), std::invalid_argument);
  }
  p.time_budget = 0.0;
  EXPECT_EQ(validate(p), "");
}

}  // namespace

namespace {

// predictive_prepare (opt-in): prepare() runs the SQP at the previous plan's prediction, so it
// does not depend on the DCM error it is given: compute() equals prepare(stale) + feedback() to
// the last bit over a recorded pushed walk, neither half allocates, the commands stay inside
// their limits, and the pushed walk is recovered in closed loop.
TEST(NmpcPredictivePrepare, EqualsComputeRecoversThePushAndDoesNotAllocate) {
  NmpcParameters p = consistent();
  p.predictive_prepare = true;
  RecordedWalk walk(kRobot, GaitParameters{}, {test::push(470.0, 0.0, 2)}, p);
  ASSERT_TRUE(walk.run().recovered());
  const std::vector<ControllerInput> inputs = test::replay_inputs(walk.recorder.records());
  const size_t n = inputs.size();
  NmpcController whole(p), split(p);
  std::vector<ControllerOutput> a(n), b(n);
  for (size_t k = 0; k < n; ++k) whole.compute(inputs[k], a[k]);
  split.compute(inputs[0], b[0]);
  test::AllocationGuard guard;
  for (size_t k = 1; k < n; ++k) {
    ControllerInput stale = inputs[k];
    stale.dcm_error = inputs[k - 1].dcm_error;
    stale.dcm = inputs[k - 1].dcm;
    EXPECT_EQ(split.prepare(stale), Status::kOk);
    split.feedback(inputs[k].dcm_error, b[k]);
  }
  EXPECT_EQ(guard.allocations(), 0);
  long differing = 0, outside = 0;
  for (size_t k = 0; k < n; ++k) {
    differing += a[k].zmp_offset != b[k].zmp_offset || a[k].hip_acceleration != b[k].hip_acceleration ||
                 a[k].step_position_change != b[k].step_position_change ||
                 a[k].step_time_change != b[k].step_time_change || a[k].status != b[k].status ||
                 a[k].sqp_iterations != b[k].sqp_iterations;
    outside += !within_limits(a[k], p);
  }
  EXPECT_EQ(differing, 0);
  EXPECT_EQ(outside, 0);
}

}  // namespace

// The QP fallback (docs/solver.md, "The fallback"): with a QP budget far below what the sub-QPs
// need (2 active-set iterations, each problem from a fresh controller), the fixed-count
// interior-point pass + crossover finishes the sub-QPs that reach it, counted in qp_fallback; the
// ones it verifies optimal are solved, so those calls give the unbudgeted controller's command,
// while without the fallback (qp_fallback_iterations = 0) the capped iterates change it.
TEST(NmpcController, QpFallbackFinishesSubQpsThatReachTheBudget) {
  std::vector<RecordedProblem> storage;
  const std::vector<ControllerInput> inputs = recorded_problems(storage);
  NmpcParameters base = consistent();
  NmpcParameters with = base, without = base;
  with.max_qp_iterations = without.max_qp_iterations = 2;
  without.qp_fallback_iterations = 0;
  ASSERT_EQ(with.qp_fallback_iterations, 20);  // the default
  long fallbacks = 0, capped_with = 0, capped_without = 0, same_with = 0, same_without = 0, compared = 0;
  auto cmd_diff = [](const ControllerOutput& a, const ControllerOutput& b) {
    return std::max({(a.zmp_offset - b.zmp_offset).cwiseAbs().maxCoeff(), (a.hip_acceleration - b.hip_acceleration).cwiseAbs().maxCoeff(),
                     (a.step_position_change - b.step_position_change).cwiseAbs().maxCoeff(),
                     std::abs(a.step_time_change - b.step_time_change)});
  };
  for (size_t k = 0; k < inputs.size(); ++k) {
    NmpcController c0(base), c1(with), c2(without);
    ControllerOutput o0, o1, o2;
    c0.compute(inputs[k], o0);
    const Status s1 = c1.compute(inputs[k], o1);
    c2.compute(inputs[k], o2);
    EXPECT_EQ(o0.qp_fallback, 0);
    EXPECT_EQ(o2.qp_fallback, 0);
    EXPECT_TRUE(within_limits(o1, with)) << "problem " << k;
    EXPECT_TRUE(within_stage0_bounds(o1, c1.formulation())) << "problem " << k;
    EXPECT_TRUE(s1 == Status::kOk || s1 == Status::kIterationCap) << to_string(s1);
    fallbacks += o1.qp_fallback;
    capped_with += o1.qp_capped;
    capped_without += o2.qp_capped;
    ++compared;
    same_with += cmd_diff(o0, o1) < 1e-9;
    same_without += cmd_diff(o0, o2) < 1e-9;
  }
  std::cout << "[ qp fallback ] " << inputs.size() << " calls at a QP budget of 2: fallback on " << fallbacks
            << " sub-QPs, capped sub-QPs " << capped_with << " (without the fallback " << capped_without
            << "); command of the unbudgeted controller to 1e-9 on " << same_with << " of " << compared
            << " calls (without the fallback " << same_without << ")\n";
  EXPECT_GT(fallbacks, 0);
  EXPECT_LT(capped_with, capped_without);
  EXPECT_GT(same_with, same_without);
  EXPECT_GE(same_with, compared * 9 / 10);
}
