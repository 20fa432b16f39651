// Footstep plan (include/dcmpc/pattern/footstep_plan.hpp): the footstep table and phases of the
// released code (zmpTotal.m, stepTimeTotal.m), 0-based phases.
#include "dcmpc/model/robot.hpp"
#include "dcmpc/pattern/footstep_plan.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace {

using dcmpc::FootstepPlan;
using dcmpc::GaitParameters;
using dcmpc::Support;
using dcmpc::Vec2;

const double kPelvis = dcmpc::RobotParameters{}.pelvis_width;  // 0.22

// The default plan's footholds p(1..11), as the released MATLAB code's pattern generator
// (github.com/DrcdKAIST/Gazelle_NMPC_controller, main.m / zmpTotal.m) places them with PARA.m's defaults.
const std::vector<Vec2> kDefaultFootholds = {
    {0.0, 0.0},     {0.0, -0.11},  {0.075, 0.11}, {0.225, -0.11}, {0.375, 0.11}, {0.525, -0.11},
    {0.675, 0.11},  {0.825, -0.11}, {0.975, 0.11}, {1.05, -0.11},  {1.05, 0.0},
};

void expect_vec_near(const Vec2& a, const Vec2& b, double tol, const std::string& what) {
  EXPECT_NEAR(a.x(), b.x(), tol) << what;
  EXPECT_NEAR(a.y(), b.y(), tol) << what;
}

TEST(FootstepPlan, DefaultGaitParameters) {
  const GaitParameters g;
  EXPECT_EQ(g.number_of_steps, 8);
  EXPECT_DOUBLE_EQ(g.step_length, 0.15);
  EXPECT_DOUBLE_EQ(g.step_width, 0.22);
  EXPECT_DOUBLE_EQ(g.step_duration, 0.7);
  EXPECT_TRUE(g.first_swing_left);
  EXPECT_EQ(g.origin, Vec2(0, 0));
  EXPECT_DOUBLE_EQ(kPelvis, 0.22);
}

TEST(FootstepPlan, DefaultFootholdTable) {
  const FootstepPlan plan(GaitParameters{}, kPelvis);
  ASSERT_EQ(plan.phase_count(), 11);
  for (int j = 0; j < plan.phase_count(); ++j)
    expect_vec_near(plan.foothold(j), kDefaultFootholds[static_cast<size_t>(j)], 1e-12, "phase " + std::to_string(j));
}

TEST(FootstepPlan, SupportSides) {
  const FootstepPlan plan(GaitParameters{}, kPelvis);
  EXPECT_EQ(plan.support(0), Support::kDouble);
  EXPECT_EQ(plan.support(10), Support::kDouble);
  // The left foot swings first, so the half step (phase 1) is on the right foot.
  EXPECT_EQ(plan.support(1), Support::kRight);
  for (int j = 1; j <= 9; ++j) {
    EXPECT_EQ(plan.support(j), j % 2 == 1 ? Support::kRight : Support::kLeft) << "phase " << j;
    // The support side agrees with the lateral position of the foothold.
    EXPECT_EQ(plan.foothold(j).y() > 0.0, plan.support(j) == Support::kLeft) << "phase " << j;
  }
}

TEST(FootstepPlan, PhaseCountAndStepIndex) {
  for (int n : {2, 3, 8, 20}) {
    GaitParameters g;
    g.number_of_steps = n;
    const FootstepPlan plan(g, kPelvis);
    EXPECT_EQ(plan.phase_count(), n + 3);
    EXPECT_EQ(plan.support(0), Support::kDouble);
    EXPECT_EQ(plan.support(n + 2), Support::kDouble);
    for (int j = 1; j <= n + 1; ++j) EXPECT_NE(plan.support(j), Support::kDouble);
    // The walk ends at the centre line, half a pelvis width beside the last support foot, and
    // advanced by L/2 + (n - 2) L + L/2 = (n - 1) L.
    expect_vec_near(plan.foothold(n + 2), Vec2((n - 1) * g.step_length, 0.0), 1e-12, "last");
  }
  const FootstepPlan plan(GaitParameters{}, kPelvis);
  EXPECT_EQ(plan.phase_of_step(0), 1);
  EXPECT_EQ(plan.phase_of_step(2), 3);  // "the 2nd step" of the paper, starts at 2.1 s
}

TEST(FootstepPlan, NominalTimes) {
  const FootstepPlan plan(GaitParameters{}, kPelvis);
  for (int j = 0; j <= plan.phase_count(); ++j) EXPECT_NEAR(plan.nominal_start_time(j), 0.7 * j, 1e-12) << j;
  EXPECT_NEAR(plan.nominal_start_time(3), 2.1, 1e-12);
  EXPECT_NEAR(plan.nominal_total_time(), 7.7, 1e-12);
  for (int j = 0; j < plan.phase_count(); ++j) EXPECT_DOUBLE_EQ(plan.duration(j), 0.7);
  GaitParameters g;
  g.step_duration = 0.5;
  g.number_of_steps = 4;
  const FootstepPlan p2(g, kPelvis);
  EXPECT_NEAR(p2.nominal_total_time(), 0.5 * 7, 1e-12);
}

TEST(FootstepPlan, OutOfRangePhasesAreClamped) {
  const FootstepPlan plan(GaitParameters{}, kPelvis);
  EXPECT_EQ(plan.foothold(-3), plan.foothold(0));
  EXPECT_EQ(plan.foothold(11), plan.foothold(10));
  EXPECT_EQ(plan.foothold(1000), plan.foothold(10));
  EXPECT_EQ(plan.support(-1), Support::kDouble);
  EXPECT_EQ(plan.support(42), Support::kDouble);
  EXPECT_DOUBLE_EQ(plan.duration(99), 0.7);
}

TEST(FootstepPlan, InitialFeet) {
  const FootstepPlan plan(GaitParameters{}, kPelvis);
  expect_vec_near(plan.initial_left_foot(), Vec2(0.0, 0.11), 1e-15, "left");
  expect_vec_near(plan.initial_right_foot(), Vec2(0.0, -0.11), 1e-15, "right");
  // The first support foot is the initial right foot.
  expect_vec_near(plan.foothold(1), plan.initial_right_foot(), 1e-15, "first support");
}

TEST(FootstepPlan, FirstSwingRightMirrorsY) {
  GaitParameters g;
  g.first_swing_left = false;
  const FootstepPlan plan(g, kPelvis);
  ASSERT_EQ(plan.phase_count(), 11);
  for (int j = 0; j < plan.phase_count(); ++j) {
    const Vec2 e = kDefaultFootholds[static_cast<size_t>(j)];
    expect_vec_near(plan.foothold(j), Vec2(e.x(), -e.y()), 1e-12, "phase " + std::to_string(j));
  }
  EXPECT_EQ(plan.support(1), Support::kLeft);
  EXPECT_EQ(plan.support(2), Support::kRight);
  EXPECT_EQ(plan.support(0), Support::kDouble);
  EXPECT_EQ(plan.support(10), Support::kDouble);
}

TEST(FootstepPlan, OriginShiftsEverything) {
  GaitParameters g;
  g.origin = Vec2(1.0, 0.5);
  const FootstepPlan plan(g, kPelvis);
  const FootstepPlan base(GaitParameters{}, kPelvis);
  for (int j = 0; j < plan.phase_count(); ++j)
    expect_vec_near(plan.foothold(j), kDefaultFootholds[static_cast<size_t>(j)] + g.origin, 1e-12,
                    "phase " + std::to_string(j));
  expect_vec_near(plan.initial_left_foot(), Vec2(1.0, 0.61), 1e-12, "left");
  expect_vec_near(plan.initial_right_foot(), Vec2(1.0, 0.39), 1e-12, "right");
  expect_vec_near(plan.final_swing_target(), base.final_swing_target() + g.origin, 1e-12, "final target");
  for (int j = 0; j < plan.phase_count(); ++j) {
    EXPECT_EQ(plan.support(j), base.support(j));
    EXPECT_DOUBLE_EQ(plan.nominal_start_time(j), base.nominal_start_time(j));
  }
}

TEST(FootstepPlan, StepWidthAndPelvisWidthAreDistinct) {
  GaitParameters g;
  g.step_width = 0.3;  // different from the pelvis width 0.22
  const FootstepPlan plan(g, kPelvis);
  EXPECT_NEAR(plan.foothold(1).y(), -0.11, 1e-12);                           // p(2) = p(1) - Wp/2
  EXPECT_NEAR(plan.foothold(2).y() - plan.foothold(1).y(), 0.3, 1e-12);      // + W
  EXPECT_NEAR(plan.foothold(3).y() - plan.foothold(2).y(), -0.3, 1e-12);     // - W
  EXPECT_NEAR(plan.foothold(10).y() - plan.foothold(9).y(), 0.11, 1e-12);    // back by Wp/2
  EXPECT_NEAR(plan.foothold(2).x() - plan.foothold(1).x(), 0.075, 1e-12);    // half step
  EXPECT_NEAR(plan.foothold(9).x() - plan.foothold(8).x(), 0.075, 1e-12);    // closing half step
  EXPECT_NEAR(plan.foothold(10).x() - plan.foothold(9).x(), 0.0, 1e-12);
}

TEST(FootstepPlan, ShiftFrom) {
  FootstepPlan plan(GaitParameters{}, kPelvis);
  const Vec2 d(0.1, -0.05);
  plan.shift_from(3, d);
  for (int j = 0; j < plan.phase_count(); ++j) {
    const Vec2 e = kDefaultFootholds[static_cast<size_t>(j)] + (j >= 3 ? d : Vec2::Zero());
    expect_vec_near(plan.foothold(j), e, 1e-12, "phase " + std::to_string(j));
    EXPECT_DOUBLE_EQ(plan.duration(j), 0.7);
  }
  // Shifts accumulate; out-of-range first phases shift everything / nothing.
  plan.shift_from(9, d);
  expect_vec_near(plan.foothold(9), kDefaultFootholds[9] + 2 * d, 1e-12, "twice");
  expect_vec_near(plan.foothold(8), kDefaultFootholds[8] + d, 1e-12, "once");
  FootstepPlan all(GaitParameters{}, kPelvis);
  all.shift_from(-4, d);
  expect_vec_near(all.foothold(0), d, 1e-15, "all");
  FootstepPlan none(GaitParameters{}, kPelvis);
  none.shift_from(11, d);
  for (int j = 0; j < none.phase_count(); ++j)
    expect_vec_near(none.foothold(j), kDefaultFootholds[static_cast<size_t>(j)], 1e-15, "none");
  // The initial feet are not footholds and do not move.
  expect_vec_near(all.initial_left_foot(), Vec2(0.0, 0.11), 1e-15, "left");
}

TEST(FootstepPlan, FinalSwingTarget) {
  // The swing foot of the last single-support phase lands beside the last support foot, so that
  // the final double-support centre is the midpoint of both feet.
  const FootstepPlan plan(GaitParameters{}, kPelvis);
  expect_vec_near(plan.final_swing_target(), Vec2(1.05, 0.11), 1e-12, "default");
  for (bool left_first : {true, false}) {
    for (int n : {2, 3, 8, 9}) {
      GaitParameters g;
      g.first_swing_left = left_first;
      g.number_of_steps = n;
      g.step_width = 0.25;
      g.origin = Vec2(-0.3, 0.2);
      const FootstepPlan p(g, kPelvis);
      const Vec2 last_support = p.foothold(n + 1);
      const Vec2 target = p.final_swing_target();
      expect_vec_near(0.5 * (last_support + target), p.foothold(n + 2), 1e-12, "midpoint n=" + std::to_string(n));
      EXPECT_NEAR((target - last_support).norm(), kPelvis, 1e-12);
      // On the other side of the centre line than the support foot.
      EXPECT_EQ(target.y() > p.foothold(n + 2).y(), p.support(n + 1) == Support::kRight) << n;
    }
  }
}

TEST(FootstepPlan, ValidateAcceptsDefaultsAndRanges) {
  EXPECT_EQ(dcmpc::validate(GaitParameters{}), "");
  GaitParameters g;
  g.number_of_steps = 2;
  g.step_length = -1.0;
  g.step_width = 1.0;
  g.step_duration = 0.2;
  EXPECT_EQ(dcmpc::validate(g), "");
  g.number_of_steps = 200;
  g.step_length = 1.0;
  g.step_duration = 5.0;
  EXPECT_EQ(dcmpc::validate(g), "");
}

TEST(FootstepPlan, ValidateMessagesNameTheField) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  struct Bad {
    const char* field;
    GaitParameters g;
  };
  std::vector<Bad> bad;
  auto add = [&](const char* field, auto modify) {
    GaitParameters g;
    modify(g);
    bad.push_back({field, g});
  };
  add("gait.number_of_steps", [](GaitParameters& g) { g.number_of_steps = 1; });
  add("gait.number_of_steps", [](GaitParameters& g) { g.number_of_steps = 201; });
  add("gait.number_of_steps", [](GaitParameters& g) { g.number_of_steps = -5; });
  add("gait.step_length", [](GaitParameters& g) { g.step_length = 1.01; });
  add("gait.step_length", [&](GaitParameters& g) { g.step_length = nan; });
  add("gait.step_width", [](GaitParameters& g) { g.step_width = 0.0; });
  add("gait.step_width", [](GaitParameters& g) { g.step_width = -0.2; });
  add("gait.step_width", [](GaitParameters& g) { g.step_width = 1.5; });
  add("gait.step_duration", [](GaitParameters& g) { g.step_duration = 0.1; });
  add("gait.step_duration", [](GaitParameters& g) { g.step_duration = 5.1; });
  add("gait.step_duration", [&](GaitParameters& g) { g.step_duration = nan; });
  add("gait.origin", [&](GaitParameters& g) { g.origin = Vec2(nan, 0.0); });
  add("gait.origin", [](GaitParameters& g) { g.origin = Vec2(0.0, std::numeric_limits<double>::infinity()); });
  add("gait.origin", [](GaitParameters& g) { g.origin = Vec2(2e6, 0.0); });
  for (const Bad& b : bad) {
    const std::string msg = dcmpc::validate(b.g);
    EXPECT_NE(msg.find(b.field), std::string::npos) << "expected '" << b.field << "' in '" << msg << "'";
    EXPECT_EQ(msg.find('\n'), std::string::npos) << "one-line message: " << msg;
  }
}

}  // namespace
