// Per-step double support (footstep_plan.hpp, Footstep::double_support): the phase table, the ZMP
// reference and the DCM reference window follow it, the walker and the NMPC walk it, pushes keep
// their step numbering, and bad values are rejected naming the field and the range.
#include "dcmpc/controllers/nmpc/formulation.hpp"
#include "dcmpc/controllers/nmpc/nmpc_controller.hpp"
#include "dcmpc/model/robot.hpp"
#include "dcmpc/pattern/dcm_reference.hpp"
#include "dcmpc/pattern/footstep_plan.hpp"
#include "dcmpc/pattern/zmp_window.hpp"
#include "dcmpc/simulation/walker.hpp"
#include "dcmpc/simulation/walking_loop.hpp"
#include "test_utils.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace {

using namespace dcmpc;

const RobotParameters kRobot{};
constexpr double kTick = 0.001;
constexpr int kStep = 3;      // the step that waits in double support
constexpr double kDs = 0.5;   // [s]

FootstepPlanData straight() { return straight_walk(GaitParameters{}, kRobot.pelvis_width); }
FootstepPlanData with_long_double_support() {
  FootstepPlanData d = straight();
  d.steps[kStep].double_support = kDs;
  return d;
}

TEST(DoubleSupport, DefaultPlansHaveNoIntermediateDoubleSupport) {
  const FootstepPlan a(straight());
  EXPECT_EQ(a.phase_count(), a.step_count() + 2);
  for (int k = 0; k < a.step_count(); ++k) {
    EXPECT_EQ(a.phase_of_step(k), k + 1);
    EXPECT_EQ(a.first_phase_of_step(k), k + 1);
    EXPECT_EQ(a.push_phase(k + 1), k + 1);
    EXPECT_EQ(a.double_support_before(k), k == 0 ? a.duration(0) : 0.0);
  }
}

TEST(DoubleSupport, PhaseTableGetsOneDoubleSupportPhase) {
  const FootstepPlan a(straight()), b(with_long_double_support());
  const int ds = kStep + 1;  // the new phase: where step 3's single support was
  ASSERT_EQ(b.phase_count(), a.phase_count() + 1);
  ASSERT_EQ(b.step_count(), a.step_count());
  for (int j = 0; j < ds; ++j) {
    EXPECT_EQ(b.foothold(j), a.foothold(j)) << j;
    EXPECT_EQ(b.duration(j), a.duration(j)) << j;
    EXPECT_EQ(b.support(j), a.support(j)) << j;
  }
  EXPECT_EQ(b.support(ds), Support::kDouble);
  EXPECT_DOUBLE_EQ(b.duration(ds), kDs);
  // both feet after step 2: step 2's support foot and where step 2 landed
  EXPECT_TRUE(b.foothold(ds).isApprox(0.5 * (a.foothold(kStep) + a.swing_target(kStep)), 1e-15));
  for (int j = ds + 1; j < b.phase_count(); ++j) {
    EXPECT_EQ(b.foothold(j), a.foothold(j - 1)) << j;
    EXPECT_EQ(b.duration(j), a.duration(j - 1)) << j;
    EXPECT_EQ(b.support(j), a.support(j - 1)) << j;
  }
  for (int k = 0; k < b.step_count(); ++k) {
    EXPECT_EQ(b.phase_of_step(k), k < kStep ? k + 1 : k + 2) << k;
    EXPECT_TRUE(b.swing_target(b.phase_of_step(k)).isApprox(a.swing_target(a.phase_of_step(k)), 1e-15)) << k;
    EXPECT_EQ(b.push_phase(b.phase_of_step(k)), k + 1) << k;
  }
  EXPECT_EQ(b.first_phase_of_step(kStep), ds);
  EXPECT_EQ(b.push_phase(ds), -1);
  EXPECT_EQ(b.push_phase(b.phase_count() - 1), b.step_count() + 1);
  EXPECT_DOUBLE_EQ(b.double_support_before(kStep), kDs);
  EXPECT_DOUBLE_EQ(b.double_support_before(kStep + 1), 0.0);
  EXPECT_NEAR(b.nominal_total_time(), a.nominal_total_time() + kDs, 1e-12);
  EXPECT_NEAR(b.nominal_start_time(ds + 1), a.nominal_start_time(ds) + kDs, 1e-12);
}

TEST(DoubleSupport, ZmpReferenceWaitsAtTheCentreForTheDoubleSupport) {
  const FootstepPlan a(straight()), b(with_long_double_support());
  const int n = static_cast<int>(std::ceil(b.nominal_total_time() / kTick)) + 100;
  Eigen::Matrix<double, Eigen::Dynamic, 2> za(n, 2), zb(n, 2);
  fill_zmp_window(a, 0, 0.0, kTick, kTick, Vec2::Zero(), za);
  fill_zmp_window(b, 0, 0.0, kTick, kTick, Vec2::Zero(), zb);
  const double t0 = a.nominal_start_time(kStep + 1);  // 2.8 s: step 2 ends, the double support begins
  const Vec2 centre = b.foothold(kStep + 1);
  int checked_before = 0, checked_during = 0, checked_after = 0;
  for (int k = 0; k < n - static_cast<int>(kDs / kTick) - 1; ++k) {
    const double t = k * kTick;
    // samples within two ticks of a phase boundary are left out (the half-tick rule decides them)
    bool near_boundary = false;
    for (int j = 0; j <= b.phase_count(); ++j) near_boundary |= std::abs(t - b.nominal_start_time(j)) < 2.0 * kTick;
    if (near_boundary) continue;
    if (t < t0) {
      EXPECT_EQ(Vec2(zb.row(k).transpose()), Vec2(za.row(k).transpose())) << t;
      ++checked_before;
    } else if (t < t0 + kDs) {
      EXPECT_EQ(Vec2(zb.row(k).transpose()), centre) << t;
      ++checked_during;
    } else {  // the rest of the walk, kDs later
      const int ka = k - static_cast<int>(std::lround(kDs / kTick));
      EXPECT_EQ(Vec2(zb.row(k).transpose()), Vec2(za.row(ka).transpose())) << t;
      ++checked_after;
    }
  }
  EXPECT_GT(checked_before, 2700);
  EXPECT_GT(checked_during, 490);
  EXPECT_GT(checked_after, 4000);
}

TEST(DoubleSupport, DcmReferenceWindowSeesTheDoubleSupportPhase) {
  const FootstepPlan b(with_long_double_support());
  PreviewSettings ps;
  ps.sample_time = 0.025;
  DcmReferenceWindow win(compute_preview_gains(ps, kRobot.omega()), kRobot.omega(), kTick, kTick / 0.025);
  HorizonReference h;
  // 0.6 s into step 2 (phase 3): 4 stages of step 2, then the double support for 0.5 s (20 stages)
  win.compute(b, kStep, 0.6, CartTableState{}, b.origin(), 30, h);
  for (int j = 0; j < 30; ++j) {
    const int expected = j < 4 ? kStep : j < 24 ? kStep + 1 : kStep + 2;
    EXPECT_EQ(h.phase[static_cast<size_t>(j)], expected) << j;
    EXPECT_EQ(h.foothold[static_cast<size_t>(j)], b.foothold(expected)) << j;
    EXPECT_DOUBLE_EQ(h.step_duration[static_cast<size_t>(j)], b.duration(expected)) << j;
  }
  EXPECT_NEAR(h.time_in_phase[4], 0.0, 1e-9);
  EXPECT_NEAR(h.time_in_phase[23], 0.475, 1e-9);
  for (int j = 0; j < 30; ++j) EXPECT_EQ(h.double_support[static_cast<size_t>(j)], j >= 4 && j < 24) << j;
  // the initial and the final double support are not flagged
  win.compute(b, 0, 0.0, CartTableState{}, b.origin(), 10, h);
  for (int j = 0; j < 10; ++j) EXPECT_FALSE(h.double_support[static_cast<size_t>(j)]) << j;
}

TEST(DoubleSupport, NmpcPlansNoStepChangeForADoubleSupportStage) {
  const FootstepPlan b(with_long_double_support());
  NmpcParameters p = test::nmpc_for(kRobot);
  p.horizon = 30;
  NmpcController nmpc(p);
  PreviewSettings ps;
  ps.sample_time = p.stage_time;
  DcmReferenceWindow win(compute_preview_gains(ps, kRobot.omega()), kRobot.omega(), kTick, kTick / p.stage_time);
  HorizonReference h;
  win.compute(b, kStep, 0.6, CartTableState{}, b.origin(), p.horizon, h);
  ControllerInput in;
  in.phase = kStep;
  in.phase_count = b.phase_count();
  in.double_support = false;
  in.step_adjustable = true;
  in.time_in_phase = 0.6;
  in.step_duration_ref = b.duration(kStep);
  in.dcm_error = Vec2(0.02, 0.01);
  in.support_foot = b.foothold(kStep);
  in.zmp_offset_min = Vec2(-0.1, -0.05);
  in.zmp_offset_max = Vec2(0.1, 0.05);
  in.horizon = &h;
  ControllerOutput out;
  ASSERT_TRUE(nmpc.validate_input(in).ok()) << nmpc.validate_input(in).message();
  nmpc.compute(in, out);
  const Eigen::VectorXd& lo = nmpc.formulation().lower();
  const Eigen::VectorXd& hi = nmpc.formulation().upper();
  for (int i = 0; i < p.horizon; ++i) {
    const int o = nmpc::kStageSize * i + nmpc::kStepX;
    const bool ds = i >= 4 && i < 24;  // the stages of the 0.5 s double support: no foot lands at its end
    for (int a = 0; a < 2; ++a) {
      if (ds) {
        EXPECT_EQ(lo[o + a], 0.0) << i;
        EXPECT_EQ(hi[o + a], 0.0) << i;
      } else {
        EXPECT_LT(lo[o + a], hi[o + a]) << i;  // step 2 now, step 3 after the double support
      }
    }
  }
  // without the flag (a hand-filled horizon), those stages would be adjustable as before
  for (int j = 0; j < p.horizon; ++j) h.double_support[static_cast<size_t>(j)] = false;
  nmpc.compute(in, out);
  EXPECT_LT(nmpc.formulation().lower()[nmpc::kStageSize * 10 + nmpc::kStepX],
            nmpc.formulation().upper()[nmpc::kStageSize * 10 + nmpc::kStepX]);
}

TEST(DoubleSupport, NmpcWalksThePlanAndAPushKeepsItsStep) {
  NmpcController nmpc(test::nmpc_for(kRobot));
  PushParameters push;
  push.force = Vec2(150.0, 0.0);
  push.step = kStep + 1;  // the step after the double support
  push.time_in_phase = 0.1;
  push.duration = 0.05;
  WalkingSimulation sim(kRobot, with_long_double_support(), {push}, LoopSettings{}, nmpc);
  const SimulationSummary& s = sim.run();
  EXPECT_TRUE(s.recovered());
  const FootstepPlan& plan = sim.initial_plan();
  ASSERT_EQ(static_cast<int>(s.phase_start_times.size()), plan.phase_count());
  // up to the push the walk follows the nominal timing: the double support lasts kDs up to the
  // NMPC's delta T (free in every phase but the last, as in the initial double support; measured
  // here: -13 ms on the 0.5 s double support)
  for (int j = 0; j <= plan.phase_of_step(kStep + 1); ++j)
    EXPECT_NEAR(s.phase_start_times[static_cast<size_t>(j)], plan.nominal_start_time(j), 0.03) << j;
  EXPECT_GT(s.phase_start_times[kStep + 2] - s.phase_start_times[kStep + 1], kDs - 0.03);
  // the push starts 0.1 s into step 4's single support (phase 6), not into the phase numbered 5
  EXPECT_NEAR(s.push_start_time, s.phase_start_times[static_cast<size_t>(plan.phase_of_step(kStep + 1))] + 0.1, 1e-9);
  // in the double support the support is double and no step change is applied
  const SignalLog& log = sim.log();
  const int c_phase = log.index("phase"), c_du = log.index("step_position_change_x"), c_step = log.index("step");
  ASSERT_GE(c_phase, 0);
  ASSERT_GE(c_du, 0);
  ASSERT_GE(c_step, 0);
  auto at = [&](long r, int c) { return log.data()[r * log.channel_count() + c]; };
  int ds_ticks = 0;
  for (long r = 0; r < log.rows(); ++r) {
    if (static_cast<int>(at(r, c_phase)) != kStep + 1) continue;
    ++ds_ticks;
    EXPECT_EQ(at(r, c_du), 0.0);
    EXPECT_EQ(at(r, c_step), kStep);  // logged as part of the step it precedes
  }
  EXPECT_NEAR(ds_ticks * kTick, kDs, 0.02);
}

TEST(DoubleSupport, WalkerReplacesStepsAfterADoubleSupport) {
  NmpcController nmpc(test::nmpc_for(kRobot));
  const FootstepPlanData d = with_long_double_support();
  Walker w(kRobot, d, LoopSettings{}, nmpc, 20);
  std::vector<Footstep> tail(d.steps.begin() + kStep + 1, d.steps.end());
  for (auto& s : tail) s.double_support = 0.3;
  EXPECT_EQ(w.replace_steps(kStep + 1, tail), "");
  const FootstepPlan& p = w.plan();
  EXPECT_EQ(p.phase_count(), static_cast<int>(d.steps.size()) + 2 + 1 + static_cast<int>(tail.size()));
  for (int k = kStep + 1; k < p.step_count(); ++k) {
    EXPECT_DOUBLE_EQ(p.double_support_before(k), 0.3) << k;
    EXPECT_TRUE(p.swing_target(p.phase_of_step(k)).isApprox(d.steps[static_cast<size_t>(k)].position, 1e-15)) << k;
  }
  // steps that have begun cannot be replaced: walk into step 3's double support
  while (w.phase() < kStep + 1) {
    ASSERT_TRUE(w.begin_tick());
    w.update(w.targets().dcm_ref, Vec2::Zero(), Vec2::Zero());
  }
  const std::string err = w.replace_steps(kStep, std::vector<Footstep>(d.steps.begin() + kStep, d.steps.end()));
  EXPECT_NE(err.find("step 3 has begun"), std::string::npos) << err;
}

TEST(DoubleSupport, BadValuesNameTheFieldAndTheRange) {
  FootstepPlanData d = straight();
  d.steps[2].double_support = 0.01;
  EXPECT_EQ(validate(d), "gait.steps[2].double_support: must be 0 (none) or in [0.05, 5] s (unset: the plan's "
                         "double_support), got 0.01");
  d.steps[2].double_support = std::numeric_limits<double>::infinity();
  EXPECT_NE(validate(d).find("gait.steps[2].double_support: must be 0 (none) or in [0.05, 5] s"), std::string::npos);
  d.steps[2].double_support = 0.0;
  EXPECT_EQ(validate(d), "");
  d.steps[0].double_support = 0.3;
  EXPECT_EQ(validate(d), "gait.steps[0].double_support: the first step follows the initial double support "
                         "(gait.initial_double_support); must be unset or 0, got 0.3");
  d = straight();
  d.double_support = -0.1;
  EXPECT_EQ(validate(d), "gait.double_support: must be 0 (none) or in [0.05, 5] s, got -0.1");
  d.double_support = 0.2;  // the default of every step k >= 1
  ASSERT_EQ(validate(d), "");
  const FootstepPlan p(d);
  EXPECT_EQ(p.phase_count(), 2 * p.step_count() + 1);
  for (int k = 1; k < p.step_count(); ++k) EXPECT_DOUBLE_EQ(p.double_support_before(k), 0.2) << k;
}

}  // namespace
