// The sequential baseline (Jeong et al. 2019 as reconstructed in docs/baseline.md).
#define DCMPC_DEFINE_ALLOCATION_COUNTER
#include "allocation_counter.hpp"
#include "dcmpc/controllers/baseline.hpp"
#include "dcmpc/simulation/recording_controller.hpp"
#include "dcmpc/simulation/walking_loop.hpp"
#include "test_utils.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace dcmpc;
using dcmpc::test::channel;
using dcmpc::test::push;

namespace {

BaselineParameters params() {
  BaselineParameters p;
  p.omega = RobotParameters{}.omega();
  return p;
}

}  // namespace

// Sequential activation: within the pushed step, hip, delta u and delta T stay exactly zero until
// the stage-1 control ZMP saturates for the first time. Exact when the torso return term is zero
// (docs/baseline.md: unsaturated ankle and hip_ret = 0 make y = y_ref feasible at zero cost), so
// the loop's return PD and the baseline's copy of it are switched off here.
TEST(Baseline, OtherStrategiesWaitForTheAnkleToSaturate) {
  BaselineParameters p = params();
  p.return_kp = p.return_kd = 0.0;
  BaselineController ctl(p);
  LoopSettings loop;
  loop.torso_return_pd = false;
  WalkingSimulation sim(RobotParameters{}, GaitParameters{}, {push(280.0, 0.0)}, loop, ctl);
  ASSERT_TRUE(sim.run().recovered());
  const auto t = channel(sim.log(), "t"), phase = channel(sim.log(), "phase"), raw = channel(sim.log(), "unsaturated_zmp_offset_x");
  const auto du = channel(sim.log(), "step_position_change_x"), dT = channel(sim.log(), "step_time_change");
  const auto hip = channel(sim.log(), "hip_accel_cmd_pitch"), ts = channel(sim.log(), "time_in_phase");
  const double limit = 0.09;
  int checked = 0;
  bool saturated = false;
  double later_du = 0.0;
  for (size_t k = 0; k < t.size(); ++k) {
    if (phase[k] != 3.0) continue;  // the pushed step (step 2)
    // the dead-beat law is exact only while more than its 25 ms floor remains of the step
    if (ts[k] > 0.7 - 0.025 - 1e-9) break;
    saturated = saturated || std::abs(raw[k]) >= limit;
    if (saturated) {
      later_du = std::max(later_du, std::abs(du[k]));
      continue;
    }
    EXPECT_NEAR(dT[k], 0.0, 1e-9) << "t=" << t[k];
    EXPECT_NEAR(du[k], 0.0, 1e-9) << "t=" << t[k];
    EXPECT_NEAR(hip[k], 0.0, 1e-9) << "t=" << t[k];
    ++checked;
  }
  EXPECT_GT(checked, 20) << "the push must leave a stretch of unsaturated ankle control";
  EXPECT_GT(later_du, 1e-3) << "after the ankle saturates, stepping must take over";
}

TEST(Baseline, UsesStepTimeAndPositionForALargePush) {
  BaselineController ctl(params());
  WalkingSimulation sim(RobotParameters{}, GaitParameters{}, {push(350.0, 0.0)}, LoopSettings{}, ctl);
  ASSERT_TRUE(sim.run().recovered());
  double max_du = 0.0;
  for (double v : channel(sim.log(), "step_position_change_x")) max_du = std::max(max_du, v);
  EXPECT_GT(max_du, 0.1) << "a 350 N forward push needs a longer step";
}

TEST(Baseline, StepRelationHoldsAtTheSolution) {
  BaselineController inner(params());
  RecordingController rec(inner, 400, 20);
  WalkingSimulation sim(RobotParameters{}, GaitParameters{}, {push(400.0, 0.0)}, LoopSettings{}, rec);
  sim.run();
  ASSERT_GT(rec.records().size(), 200u);
  BaselineController ctl(params());
  int solved = 0;
  for (const auto& r : rec.records()) {
    ControllerInput in = r.input;
    ControllerOutput out;
    ctl.reset();
    if (ctl.compute(in, out) != Status::kOk) continue;
    ++solved;
    EXPECT_LT(ctl.last_relation_residual().cwiseAbs().maxCoeff(), 1e-9);
  }
  EXPECT_GT(solved, 200);
}

TEST(Baseline, ZeroAllocationsPerTick) {
  BaselineController inner(params());
  RecordingController rec(inner, 800, 10);
  WalkingSimulation sim(RobotParameters{}, GaitParameters{}, {push(400.0, 0.0)}, LoopSettings{}, rec);
  sim.run();
  BaselineController ctl(params());
  ControllerOutput out;
  ctl.compute(rec.records().front().input, out);
  dcmpc::test::AllocationGuard guard;
  for (const auto& r : rec.records()) ctl.compute(r.input, out);
  const auto allocations = guard.allocations();
  EXPECT_EQ(allocations, 0);
}

TEST(Baseline, InvalidInputGivesStatusAndBoundedCommand) {
  BaselineController ctl(params());
  ControllerInput in;
  in.phase_count = 11;
  in.phase = 3;
  in.step_adjustable = true;
  in.zmp_offset_min = Vec2(-0.09, -0.065);
  in.zmp_offset_max = Vec2(0.09, 0.065);
  in.dcm_error = Vec2(std::nan(""), 0.0);
  ControllerOutput out;
  EXPECT_EQ(ctl.compute(in, out), Status::kInvalidInput);
  EXPECT_TRUE(out.zmp_offset.allFinite());
  EXPECT_TRUE(out.hip_acceleration.allFinite());
  EXPECT_TRUE(std::isfinite(out.step_time_change));
  EXPECT_LE(out.step_position_change.cwiseAbs().maxCoeff(), 0.3);
}

// Found by fuzz/fuzz_controller.cpp: a support region that misses the foot box gave a control ZMP
// at the region's edge, beyond the foot limit.
TEST(Baseline, SupportRegionOutsideTheFootKeepsTheZmpInsideTheLimit) {
  BaselineController ctl(params());
  ControllerInput in;
  in.phase_count = 11;
  in.phase = 3;
  in.double_support = false;
  in.step_adjustable = true;
  in.time_in_phase = 0.3;
  in.zmp_offset_min = Vec2(-0.09, 0.15);
  in.zmp_offset_max = Vec2(0.09, 0.20);
  in.dcm_error = Vec2(0.02, 0.05);
  ControllerOutput out;
  const Status s = ctl.compute(in, out);
  EXPECT_NE(s, Status::kInvalidInput);
  EXPECT_LE(std::abs(out.zmp_offset.y()), params().limits.zmp_offset_max.y() + 1e-12);
  EXPECT_LE(std::abs(out.zmp_offset.x()), params().limits.zmp_offset_max.x() + 1e-12);
}
