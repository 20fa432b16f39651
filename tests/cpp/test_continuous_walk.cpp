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
