// Continuous walking from a velocity command: the plan stays ahead of the preview window until the
// stop command, the walk stops at rest in double support, and pushes at an absolute walk time.
#include "dcmpc/pattern/velocity_footsteps.hpp"
#include "dcmpc/simulation/walking_loop.hpp"
#include "test_utils.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace dcmpc;

namespace {
const RobotParameters kRobot{};

ContinuousWalk walk(double vx, double vy, double wz, double stop) {
  ContinuousWalk w;
  w.command.vx = vx;
  w.command.vy = vy;
  w.command.yaw_rate = wz;
  w.stop_time = stop;
  return w;
}
}  // namespace

TEST(VelocityFootsteps, StepsFollowTheCommand) {
  const VelocityFootstepGenerator gen(0.7, 0.22);
  VelocityCommand c;
  c.vx = 0.3;
  c.yaw_rate = 0.2;
  // from a right support foot at the origin facing +x, the left foot lands ahead and turned
  const Footstep s = gen.next(Foot::kLeft, Vec2(0.0, -0.11), 0.0, c);
  EXPECT_NEAR(s.yaw, 0.14, 1e-15);
  const Vec2 centre(0.21 * std::cos(0.07), 0.21 * std::sin(0.07));
  EXPECT_NEAR((s.position - centre - Vec2(-0.11 * std::sin(0.14), 0.11 * std::cos(0.14))).norm(), 0.0, 1e-15);
  const Footstep stop = gen.stop(Foot::kRight, s.position, s.yaw);
  EXPECT_NEAR((stop.position - s.position).norm(), 0.22, 1e-15);
  EXPECT_EQ(stop.yaw, s.yaw);
  EXPECT_EQ(validate(c, 0.7), "");
  c.vx = 2.0;
  EXPECT_EQ(validate(c, 0.7).rfind("walk.velocity.vx", 0), 0u);
}

TEST(ContinuousWalk, PreviewWindowNeverRunsEmptyAndTheWalkStopsAtRest) {
  NmpcController c(test::nmpc_for(kRobot));
  WalkingSimulation sim(kRobot, GaitParameters{}, walk(0.3, 0.0, 0.2, 20.0), {}, LoopSettings{}, c);
  const SimulationSummary& s = sim.run();
  EXPECT_TRUE(s.recovered());
  EXPECT_EQ(s.status_counts[static_cast<int>(Status::kInvalidInput)], 0);  // the inputs follow the growing plan
  EXPECT_EQ(s.status_counts[static_cast<int>(Status::kQpFailure)], 0);
  EXPECT_GE(sim.min_plan_ahead(), sim.lookahead());  // the window (preview + horizon) always inside the plan
  EXPECT_GT(s.end_time, 20.0);
  EXPECT_LT(s.end_time, 20.0 + 4.0);  // at most the step in progress, the stop step, the double support
  const std::vector<double> yaw = test::channel(sim.log(), "frame_yaw");
  EXPECT_NEAR(yaw.back(), 0.2 * 0.7 * (sim.plan().step_count() - 1), 0.2 * 0.7 + 1e-9);  // it turned
  std::cout << "[ continuous 0.3 0 0.2, 20 s ] steps " << sim.plan().step_count() << ", min plan ahead "
            << sim.min_plan_ahead() << " s (lookahead " << sim.lookahead() << " s), end " << s.end_time << " s\n";
}

TEST(ContinuousWalk, IntermediateDoubleSupportsKeepThePreviewWindowFilledAndStopInDoubleSupport) {
  NmpcController c(test::nmpc_for(kRobot));
  ContinuousWalk w = walk(0.3, 0.0, 0.2, 12.0);
  w.double_support = 0.1;
  WalkingSimulation sim(kRobot, GaitParameters{}, w, {}, LoopSettings{}, c);
  const SimulationSummary& s = sim.run();
  EXPECT_TRUE(s.recovered());
  EXPECT_TRUE(s.came_to_rest);
  EXPECT_EQ(s.status_counts[static_cast<int>(Status::kInvalidInput)], 0);
  EXPECT_EQ(s.status_counts[static_cast<int>(Status::kQpFailure)], 0);
  EXPECT_GE(sim.min_plan_ahead(), sim.lookahead());  // the lookahead counts the double supports
  const FootstepPlan& plan = sim.plan();
  // every step but the first follows a 0.1 s double support, the stop step too
  ASSERT_GE(plan.step_count(), 10);
  EXPECT_EQ(plan.phase_count(), 2 * plan.step_count() + 1);
  for (int k = 1; k < plan.step_count(); ++k) {
    EXPECT_NEAR(plan.double_support_before(k), 0.1, 1e-15) << "step " << k;
    EXPECT_EQ(plan.support(plan.first_phase_of_step(k)), Support::kDouble) << "step " << k;
  }
  // the phase the walk ends in is the final double support, and the last step is the stop step
  // (the swing foot beside the support foot: step_width apart, the same heading)
  const std::vector<double> phase = test::channel(sim.log(), "phase");
  EXPECT_EQ(static_cast<int>(phase.back()), plan.phase_count() - 1);
  EXPECT_EQ(plan.support(plan.phase_count() - 1), Support::kDouble);
  Vec2 l, r;
  double ly, ry;
  plan.feet_after(plan.step_count(), l, ly, r, ry);
  EXPECT_NEAR((l - r).norm(), GaitParameters{}.step_width, 0.05);  // delta u may move the last step a little
  EXPECT_NEAR(ly, ry, 1e-12);
  EXPECT_GT(s.end_time, 12.0);
  EXPECT_LT(s.end_time, 12.0 + 4.0);
  // the double-support phases are in the log: support 0 between single supports
  const std::vector<double> support = test::channel(sim.log(), "support");
  int switches_through_double = 0;
  for (size_t i = 1; i + 1 < support.size(); ++i)
    if (support[i] == 0.0 && support[i - 1] != 0.0) ++switches_through_double;
  EXPECT_GE(switches_through_double, plan.step_count() - 1);
  std::cout << "[ continuous 0.3 0 0.2, ds 0.1 s, 12 s ] steps " << plan.step_count() << ", min plan ahead "
            << sim.min_plan_ahead() << " s (lookahead " << sim.lookahead() << " s), end " << s.end_time << " s\n";
  // an invalid double support names the field
  w.double_support = 0.01;
  try {
    WalkingSimulation bad(kRobot, GaitParameters{}, w, {}, LoopSettings{}, c);
    ADD_FAILURE() << "accepted double_support 0.01";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()).rfind("gait.double_support", 0), 0u) << e.what();
  }
}

TEST(ContinuousWalk, PushAtAnAbsoluteWalkTime) {
  NmpcController c(test::nmpc_for(kRobot));
  PushParameters p = test::push(0.0, 200.0);
  p.start_time = 5.55;
  WalkingSimulation sim(kRobot, GaitParameters{}, walk(0.3, 0.0, 0.0, 8.0), {p}, LoopSettings{}, c);
  const SimulationSummary& s = sim.run();
  EXPECT_TRUE(s.recovered());
  EXPECT_EQ(s.status_counts[static_cast<int>(Status::kInvalidInput)], 0);
  EXPECT_NEAR(s.push_start_time, 5.55, 1e-9);
  p.start_time = -3.0;
  EXPECT_NE(validate(p, 10, 0.7).find("push.at"), std::string::npos);
}

TEST(ContinuousWalk, RejectsBadCommandsNamingTheField) {
  NmpcController c(test::nmpc_for(kRobot));
  try {
    WalkingSimulation sim(kRobot, GaitParameters{}, walk(0.3, 0.9, 0.0, 8.0), {}, LoopSettings{}, c);
    FAIL() << "accepted vy = 0.9";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()).rfind("walk.velocity.vy", 0), 0u) << e.what();
  }
}
