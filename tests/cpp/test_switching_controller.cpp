// SwitchingController (include/dcmpc/controllers/switching.hpp): a walk through it with the NMPC
// active is the NMPC's walk exactly; after select() it computes what the newly selected controller
// computes (reset first); bad arguments are rejected naming the field; select() and compute()
// never allocate.
#define DCMPC_DEFINE_ALLOCATION_COUNTER
#include "allocation_counter.hpp"

#include "dcmpc/controllers/ankle.hpp"
#include "dcmpc/controllers/switching.hpp"
#include "dcmpc/simulation/recording_controller.hpp"
#include "dcmpc/simulation/walker.hpp"
#include "dcmpc/simulation/walking_loop.hpp"
#include "test_utils.hpp"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>
#include <vector>

namespace {

using namespace dcmpc;
using dcmpc::test::channel;

AnkleParameters ankle_for(const RobotParameters& robot) {
  AnkleParameters p;
  p.omega = robot.omega();
  return p;
}

TEST(SwitchingController, WalkWithTheNmpcActiveIsTheNmpcWalk) {
  const RobotParameters robot;
  NmpcController nmpc_alone(test::nmpc_for(robot));
  NmpcController nmpc(test::nmpc_for(robot));
  AnkleController ankle(ankle_for(robot));
  SwitchingController sw({&nmpc, &ankle}, 0);
  EXPECT_EQ(sw.horizon_length(), nmpc.horizon_length());
  EXPECT_STREQ(sw.name(), nmpc.name());
  const std::vector<PushParameters> pushes{test::push(0.0, 120.0, 2, 0.1, 0.1)};
  WalkingSimulation a(robot, GaitParameters{}, pushes, LoopSettings{}, nmpc_alone);
  WalkingSimulation b(robot, GaitParameters{}, pushes, LoopSettings{}, sw);
  const SimulationSummary sa = a.run();
  const SimulationSummary sb = b.run();
  ASSERT_EQ(a.log().rows(), b.log().rows());
  EXPECT_EQ(sa.fell, sb.fell);
  for (const char* ch : {"dcm_x", "dcm_y", "zmp_x", "zmp_y", "next_foothold_x", "next_foothold_y", "step_time_change",
                         "hip_accel_roll", "hip_accel_pitch"})
    EXPECT_EQ(channel(a.log(), ch), channel(b.log(), ch)) << ch;
}

TEST(SwitchingController, AfterSelectItComputesWhatTheSelectedControllerComputes) {
  const RobotParameters robot;
  NmpcController nmpc(test::nmpc_for(robot));
  AnkleController ankle(ankle_for(robot));
  RecordingController recorded(ankle, 4000, 1);  // the ankle's inputs and outputs inside the switch
  SwitchingController sw({&nmpc, &recorded}, 0);
  Walker walker(robot, GaitParameters{}, LoopSettings{}, sw);
  LipfmPlant plant(robot);
  plant.state().com = GaitParameters{}.origin;
  for (int k = 0; k < 3000 && walker.begin_tick(); ++k) {
    if (k == 1500) {
      ASSERT_TRUE(sw.select(1));
      EXPECT_STREQ(sw.name(), "ankle");
    }
    if (k > 900 && k < 1000) plant.apply_push_increment(Vec2(0.0, 100.0), 0.001);
    const WalkerTargets& w = walker.update(plant.dcm(), plant.state().torso_angle, plant.state().torso_velocity);
    if (k < 1500) {
      EXPECT_TRUE(recorded.records().empty());  // inactive: never called
    }
    plant.step_com(w.cmp, 0.001);
    plant.step_torso(w.hip_accel, 0.001);
  }
  ASSERT_GT(recorded.records().size(), 100u);
  // the commands the walk got after the switch are those of an ankle controller on the same inputs
  AnkleController alone(ankle_for(robot));
  const std::vector<ControllerInput> inputs = test::replay_inputs(recorded.records());
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    ControllerOutput out;
    alone.compute(inputs[i], out);
    EXPECT_EQ(out.zmp_offset, recorded.records()[i].output.zmp_offset) << i;
    EXPECT_EQ(out.status, recorded.records()[i].output.status) << i;
  }
  EXPECT_EQ(sw.active(), 1);
}

TEST(SwitchingController, RejectsBadArgumentsNamingTheField) {
  AnkleController ankle(ankle_for(RobotParameters{}));
  try {
    SwitchingController sw({}, 0);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("controllers"), std::string::npos) << e.what();
  }
  try {
    SwitchingController sw({&ankle, nullptr}, 0);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("controllers[1]"), std::string::npos) << e.what();
  }
  try {
    SwitchingController sw({&ankle}, 1);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("active"), std::string::npos) << e.what();
  }
  SwitchingController sw({&ankle}, 0);
  EXPECT_FALSE(sw.select(1));
  EXPECT_FALSE(sw.select(-1));
  EXPECT_EQ(sw.active(), 0);
}

TEST(SwitchingController, SelectAndComputeDoNotAllocate) {
  const RobotParameters robot;
  NmpcController nmpc(test::nmpc_for(robot));
  AnkleController ankle(ankle_for(robot));
  SwitchingController sw({&nmpc, &ankle}, 0);
  Walker walker(robot, GaitParameters{}, LoopSettings{}, sw);
  LipfmPlant plant(robot);
  plant.state().com = GaitParameters{}.origin;
  long allocations = 0;
  for (int k = 0; k < 2500 && walker.begin_tick(); ++k) {
    const bool measure = k > 200;  // after the warm-up
    dcmpc::test::AllocationGuard guard;
    if (k % 400 == 399) sw.select(sw.active() == 0 ? 1 : 0);
    const WalkerTargets& w = walker.update(plant.dcm(), plant.state().torso_angle, plant.state().torso_velocity);
    plant.step_com(w.cmp, 0.001);
    plant.step_torso(w.hip_accel, 0.001);
    if (measure) allocations += guard.allocations();
  }
  EXPECT_EQ(allocations, 0);
}

}  // namespace
