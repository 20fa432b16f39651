// The verdict of a walk (walking_loop.hpp): recovered = finished, no fall, the whole push applied and
// at rest at the end; the final double support is a standing phase extended until the walk is at rest
// (walker.hpp), by at most standing_time_max; the pushes' planned impulse and completion.
#include "dcmpc/controllers/ankle.hpp"
#include "dcmpc/model/robot.hpp"
#include "dcmpc/simulation/disturbance.hpp"
#include "dcmpc/simulation/walking_loop.hpp"
#include "test_utils.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

namespace {

using dcmpc::GaitParameters;
using dcmpc::LoopSettings;
using dcmpc::RobotParameters;
using dcmpc::SimulationSummary;
using dcmpc::WalkingSimulation;
using dcmpc::test::push;

dcmpc::AnkleController ankle() {
  dcmpc::AnkleParameters p;
  p.omega = RobotParameters{}.omega();
  return dcmpc::AnkleController(p);
}

constexpr long kNominalTicks = 7700;  // 11 phases of 0.7 s

TEST(Verdict, AnUnpushedWalkComesToRestWithoutStanding) {
  auto a = ankle();
  WalkingSimulation sim(RobotParameters{}, GaitParameters{}, {}, LoopSettings{}, a);
  const SimulationSummary& s = sim.run();
  EXPECT_TRUE(s.finished && s.push_complete && s.came_to_rest && s.recovered());
  EXPECT_EQ(s.standing_time, 0.0);
  EXPECT_EQ(s.ticks, kNominalTicks);  // the walk is as long as before the standing phase existed
  EXPECT_LE(s.final_dcm_error.norm(), LoopSettings{}.rest_dcm_error);
}

TEST(Verdict, ALatePushIsJudgedAfterTheRobotHadTimeToSettle) {
  // 300 N at 0.6 s of the last step: at the nominal end the DCM has not settled; standing, it does
  auto a = ankle();
  WalkingSimulation sim(RobotParameters{}, GaitParameters{}, {push(300.0, 0.0, 8, 0.6)}, LoopSettings{}, a);
  const SimulationSummary& s = sim.run();
  std::cout << "[ late push ] standing " << s.standing_time << " s, final |xi_err| " << s.final_dcm_error.norm()
            << " m, recovered " << s.recovered() << "\n";
  EXPECT_TRUE(s.recovered());
  EXPECT_GT(s.standing_time, 0.05);
  EXPECT_LT(s.standing_time, LoopSettings{}.standing_time_max);
  EXPECT_GT(s.ticks, kNominalTicks);
  EXPECT_LE(s.final_dcm_error.norm(), LoopSettings{}.rest_dcm_error);

  // without the standing phase the same walk ends unsettled: not recovered (the released code's
  // "did not fall" would have called it recovered)
  LoopSettings no_standing;
  no_standing.standing_time_max = 0.0;
  auto b = ankle();
  WalkingSimulation cut(RobotParameters{}, GaitParameters{}, {push(300.0, 0.0, 8, 0.6)}, no_standing, b);
  const SimulationSummary& c = cut.run();
  EXPECT_TRUE(c.finished && !c.fell && c.push_complete);
  EXPECT_FALSE(c.came_to_rest);
  EXPECT_FALSE(c.recovered());
  EXPECT_EQ(c.ticks, kNominalTicks);
  EXPECT_GT(c.final_dcm_error.norm(), no_standing.rest_dcm_error);
}

TEST(Verdict, APushThatOutlastsTheWalkIsNotComplete) {
  // 30 N for 10 s from 0.6 s of the last step: the standing phase holds while it acts, up to its limit
  auto a = ankle();
  LoopSettings settings;
  WalkingSimulation sim(RobotParameters{}, GaitParameters{}, {push(30.0, 0.0, 8, 0.6, 10.0)}, settings, a);
  const SimulationSummary& s = sim.run();
  EXPECT_FALSE(s.push_complete);
  EXPECT_FALSE(s.recovered());
  EXPECT_NEAR(s.planned_impulse.x(), 30.0 * 10.001, 1e-6);  // floor(10 / 0.001) + 1 ticks
  EXPECT_LT(s.applied_impulse.x(), 0.5 * s.planned_impulse.x());
  if (!s.fell) {
    EXPECT_NEAR(s.standing_time, settings.standing_time_max, 2e-3);
  }
}

TEST(Verdict, DisturbanceReportsPlannedImpulseAndCompletion) {
  const double tick = 0.001;
  dcmpc::PushParameters profile = push(0.0, 0.0, 1, 0.0);
  profile.profile_time = {0.0, 0.01};
  profile.profile_fx = {100.0, 100.0};
  profile.profile_fy = {0.0, -50.0};
  dcmpc::Disturbance d({push(100.0, 0.0, 1, 0.0, 0.005), profile}, tick);
  EXPECT_NEAR(d.planned_impulse().x(), 100.0 * 6 * tick + 100.0 * 11 * tick, 1e-12);
  EXPECT_FALSE(d.complete());
  EXPECT_FALSE(d.acting());
  for (int k = 0; k < 20; ++k) {
    d.set_time(k * tick);
    d.force(2, k * tick);  // phase 2 = step 1
    if (k == 0) {
      EXPECT_TRUE(d.acting());
    }
  }
  EXPECT_TRUE(d.complete());
  EXPECT_FALSE(d.acting());
  EXPECT_NEAR(d.applied_impulse().x(), d.planned_impulse().x(), 1e-12);
  EXPECT_NEAR(d.applied_impulse().y(), d.planned_impulse().y(), 1e-12);
  dcmpc::Disturbance none({push(0.0, 0.0)}, tick);
  EXPECT_TRUE(none.complete());  // a zero push is no push
}

TEST(Verdict, StandingSettingsAreValidated) {
  LoopSettings s;
  s.standing_time_max = -1.0;
  EXPECT_NE(dcmpc::validate(s).find("simulation.standing_time_max"), std::string::npos);
  s = LoopSettings{};
  s.rest_dcm_error = 0.0;
  EXPECT_NE(dcmpc::validate(s).find("simulation.rest_dcm_error"), std::string::npos);
}

}  // namespace
