// Walker (include/dcmpc/simulation/walker.hpp): the per-tick pattern/controller API. A loop of
// Walker + LipfmPlant + Disturbance written here must reproduce WalkingSimulation exactly (the
// simulation is built on the walker), the walk ends after the last phase, and bad parameters
// are rejected with the field's name.
#include "dcmpc/controllers/ankle.hpp"
#include "dcmpc/controllers/no_reaction.hpp"
#include "dcmpc/controllers/nmpc/nmpc_controller.hpp"
#include "dcmpc/simulation/walker.hpp"
#include "dcmpc/simulation/walking_loop.hpp"
#include "test_utils.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace {

using namespace dcmpc;
using dcmpc::test::channel;

struct ExternalRun {
  std::vector<double> dcm_x, dcm_y, cmp_x, cmp_y, left_y, right_x, hip_pitch;
  bool finished = false;
  std::vector<double> phase_starts;
};

ExternalRun run_external(Controller& ctl, const std::vector<PushParameters>& pushes) {
  const RobotParameters robot;
  const GaitParameters gait;
  const LoopSettings settings;
  Walker walker(robot, gait, settings, ctl);
  LipfmPlant plant(robot);
  plant.state().com = gait.origin;
  Disturbance dist(pushes, settings.tick);
  ExternalRun out;
  Vec2 err_prev = Vec2::Zero();
  for (long k = 0; k < walker.max_ticks(); ++k) {
    if (!walker.begin_tick()) break;
    if (err_prev.norm() > settings.fall_dcm_error) break;
    dist.set_time(walker.time());
    const Vec2 f = dist.force(walker.phase(), walker.time_in_phase());
    if (f.x() != 0.0 || f.y() != 0.0) plant.apply_push_increment(f, settings.tick);
    const WalkerTargets& w = walker.update(plant.dcm(), plant.state().torso_angle, plant.state().torso_velocity);
    out.dcm_x.push_back(w.dcm.x());
    out.dcm_y.push_back(w.dcm.y());
    out.cmp_x.push_back(w.cmp.x());
    out.cmp_y.push_back(w.cmp.y());
    out.left_y.push_back(w.left_foot.y());
    out.right_x.push_back(w.right_foot.x());
    out.hip_pitch.push_back(w.hip_accel.y());
    plant.step_com(w.cmp, settings.tick);
    plant.step_torso(w.hip_accel, settings.tick);
    err_prev = w.dcm_error;
  }
  out.finished = walker.stats().finished;
  out.phase_starts = walker.stats().phase_start_times;
  return out;
}

void expect_same_as_simulation(Controller& ctl, const std::vector<PushParameters>& pushes) {
  const ExternalRun ext = run_external(ctl, pushes);
  WalkingSimulation sim(RobotParameters{}, GaitParameters{}, pushes, LoopSettings{}, ctl);
  const SimulationSummary& s = sim.run();
  ASSERT_EQ(ext.finished, s.finished);
  ASSERT_EQ(static_cast<long>(ext.dcm_x.size()), sim.log().rows());
  EXPECT_EQ(ext.dcm_x, channel(sim.log(), "dcm_x"));
  EXPECT_EQ(ext.dcm_y, channel(sim.log(), "dcm_y"));
  EXPECT_EQ(ext.cmp_x, channel(sim.log(), "cmp_x"));
  EXPECT_EQ(ext.cmp_y, channel(sim.log(), "cmp_y"));
  EXPECT_EQ(ext.left_y, channel(sim.log(), "left_foot_y"));
  EXPECT_EQ(ext.right_x, channel(sim.log(), "right_foot_x"));
  EXPECT_EQ(ext.hip_pitch, channel(sim.log(), "hip_accel_pitch"));
  EXPECT_EQ(ext.phase_starts, s.phase_start_times);
}

TEST(Walker, ExternalLoopReproducesSimulationNmpcPushed) {
  const RobotParameters robot;
  NmpcController nmpc(test::nmpc_for(robot));
  expect_same_as_simulation(nmpc, {test::push(470.0, 0.0)});
}

TEST(Walker, ExternalLoopReproducesSimulationAnkleSidePush) {
  AnkleParameters p;
  p.omega = RobotParameters{}.omega();
  AnkleController ankle(p);
  expect_same_as_simulation(ankle, {test::push(0.0, 60.0, 3, 0.1)});
}

TEST(Walker, EndsAfterLastPhaseAndTargetsFollowTheInput) {
  const RobotParameters robot;
  const GaitParameters gait;
  AnkleParameters p;
  p.omega = robot.omega();
  AnkleController ankle(p);
  Walker walker(robot, gait, LoopSettings{}, ankle);
  ASSERT_TRUE(walker.begin_tick());
  const Vec2 xi(0.03, -0.02);
  const WalkerTargets& w = walker.update(xi, Vec2::Zero(), Vec2::Zero());
  EXPECT_EQ(w.dcm_error, xi - w.dcm_ref);
  EXPECT_TRUE(w.controller_called);
  EXPECT_EQ(walker.tick_index(), 1);
  long ticks = 1;
  // Feed the reference back (a perfect plant): the walk must finish in the nominal time.
  Vec2 dcm = w.dcm_ref;
  while (walker.begin_tick()) {
    dcm = walker.update(dcm, Vec2::Zero(), Vec2::Zero()).dcm_ref;
    ASSERT_LT(++ticks, walker.max_ticks());
  }
  EXPECT_TRUE(walker.stats().finished);
  EXPECT_FALSE(walker.begin_tick());
  EXPECT_NEAR(static_cast<double>(ticks) * 0.001, walker.initial_plan().nominal_total_time(), 0.0015);
  EXPECT_EQ(static_cast<int>(walker.stats().phase_start_times.size()), walker.plan().phase_count());
  walker.reset();
  EXPECT_EQ(walker.tick_index(), 0);
  EXPECT_EQ(walker.phase(), 0);
  EXPECT_TRUE(walker.begin_tick());
}

TEST(Walker, RejectsBadParametersNamingTheField) {
  AnkleController ankle(AnkleParameters{});
  LoopSettings s;
  s.tick = 0.5;
  try {
    Walker w(RobotParameters{}, GaitParameters{}, s, ankle);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("simulation.tick"), std::string::npos) << e.what();
  }
}

}  // namespace

// RobotParameters::min_foot_distance: the NMPC's delta u (through ControllerInput::
// step_position_change_min/max, and the walker's clamp) keeps every landing foothold that far
// from the stance foothold laterally. A -y push at the 2nd step makes the NMPC step the swinging
// left foot next to the right one (2 cm apart) without it.
double min_lateral_gap(double min_foot_distance, double push_y) {
  RobotParameters robot;
  robot.min_foot_distance = min_foot_distance;
  NmpcController nmpc(test::nmpc_for(robot));
  WalkingSimulation sim(robot, GaitParameters{}, {test::push(0.0, push_y)}, LoopSettings{}, nmpc);
  sim.run();
  const FootstepPlan& plan = sim.plan();
  double gap = 1e9;
  for (int k = 1; k + 2 < plan.phase_count(); ++k)  // single support k -> landing foothold k + 1
    gap = std::min(gap, std::abs(plan.foothold(k + 1).y() - plan.foothold(k).y()));
  return gap;
}

TEST(Walker, MinFootDistanceKeepsTheLandingFootAwayFromTheStanceFoot) {
  EXPECT_LT(min_lateral_gap(0.0, -400.0), 0.1);  // without it the feet come within 10 cm (measured 2 cm)
  EXPECT_GE(min_lateral_gap(0.15, -400.0), 0.15 - 1e-9);
  EXPECT_GE(min_lateral_gap(0.15, 400.0), 0.15 - 1e-9);
  // inactive where the walk never comes that close: the same walk as without it
  EXPECT_EQ(min_lateral_gap(0.05, -200.0), min_lateral_gap(0.0, -200.0));
}

// RobotParameters::step_change_hold_time: in the last hold time of each single support the applied
// delta u does not move (the landing swing foot cannot follow it); a +x push at the 2nd step makes the
// NMPC move the foothold until the last tick without it. Returns the largest delta u change inside
// those windows [m] and the largest anywhere.
std::pair<double, double> step_change_moves(double hold) {
  RobotParameters robot;
  robot.step_change_hold_time = hold;
  NmpcController nmpc(test::nmpc_for(robot));
  WalkingSimulation sim(robot, GaitParameters{}, {test::push(300.0, 0.0)}, LoopSettings{}, nmpc);
  sim.run();
  const auto ux = channel(sim.log(), "step_position_change_x"), uy = channel(sim.log(), "step_position_change_y");
  const auto tis = channel(sim.log(), "time_in_phase"), dur = channel(sim.log(), "step_duration");
  const auto phase = channel(sim.log(), "phase");
  double inside = 0.0, any = 0.0;
  for (size_t k = 1; k < ux.size(); ++k) {
    if (phase[k] != phase[k - 1]) continue;  // a touchdown resets delta u
    const double move = std::max(std::abs(ux[k] - ux[k - 1]), std::abs(uy[k] - uy[k - 1]));
    any = std::max(any, move);
    // the window as the walker sees it: the previous tick's adapted duration (0.1 ms margin)
    if (dur[k - 1] - tis[k] < 0.05 - 1e-4) inside = std::max(inside, move);
  }
  return {inside, any};
}

TEST(Walker, StepChangeHoldTimeKeepsTheFootholdInTheLandingWindow) {
  const auto free = step_change_moves(0.0);
  EXPECT_GT(free.first, 1e-5);  // without it the NMPC moves the foothold in the last 50 ms (0.2 mm per tick)
  const auto held = step_change_moves(0.05);
  EXPECT_EQ(held.first, 0.0);
  EXPECT_GT(held.second, 1e-4);  // and still adjusts the step before the window
}

TEST(Walker, StepChangeHoldTimeIsValidated) {
  RobotParameters robot;
  robot.step_change_hold_time = 1.5;
  NmpcController nmpc(test::nmpc_for(RobotParameters{}));
  try {
    Walker w(robot, GaitParameters{}, LoopSettings{}, nmpc);
    FAIL() << "accepted step_change_hold_time 1.5 s";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("robot.step_change_hold_time: must be in [0, 1] s"), std::string::npos) << e.what();
  }
}

TEST(Walker, MinFootDistanceIsValidated) {
  RobotParameters robot;
  robot.min_foot_distance = -0.01;
  NmpcController nmpc(test::nmpc_for(RobotParameters{}));
  try {
    Walker w(robot, GaitParameters{}, LoopSettings{}, nmpc);
    FAIL() << "accepted a negative min_foot_distance";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("robot.min_foot_distance: must be in [0, 2] m"), std::string::npos) << e.what();
  }
}

// LoopSettings::final_stance_over_feet: a lateral push in the last step makes the NMPC move that step
// (delta u); the final double support's reference ZMP is then the centre between the feet where they
// landed (on), or the planned centre shifted by every delta u, the last step's included (off: delta u / 2
// of the last step away from the feet's centre). Both walks come to rest over their reference.
TEST(Walker, FinalStanceIsCentredOnThePlacedFeet) {
  for (bool on : {true, false}) {
    LoopSettings settings;
    settings.final_stance_over_feet = on;
    NmpcController nmpc(test::nmpc_for(RobotParameters{}));
    WalkingSimulation sim(RobotParameters{}, GaitParameters{}, {test::push(0.0, 150.0, 8, 0.2)}, settings, nmpc);
    sim.run();
    const FootstepPlan& plan = sim.plan();
    const int last = plan.phase_count() - 1;
    const Vec2 centre = 0.5 * (plan.foothold(last - 1) + plan.swing_target(last - 1));  // the feet as placed
    const Vec2 off_centre = plan.foothold(last) - centre;
    ASSERT_TRUE(sim.summary().came_to_rest) << on;
    if (on) {
      EXPECT_LT(off_centre.norm(), 1e-12);
    } else {
      EXPECT_GT(std::abs(off_centre.y()), 0.003);  // measured 7.1 mm: half the last step's lateral change
    }
  }
}

// LoopSettings::retimed_reference: a scripted controller changes one step's duration (and its foothold);
// the walker's reference (COM, DCM, reference CMP = cart-table ZMP c - c''/omega^2) is compared with the
// nominal walk (the same script with delta T = 0).
class ScriptedController : public Controller {
 public:
  ScriptedController(int phase, double step_time_change, Vec2 step_change)
      : phase_(phase), dT_(step_time_change), du_(std::move(step_change)) {}
  const char* name() const noexcept override { return "scripted"; }
  Status compute(const ControllerInput& in, ControllerOutput& out) noexcept override {
    out = ControllerOutput{};
    if (in.phase == phase_) {
      out.step_time_change = dT_;
      out.step_position_change = du_;
    }
    return out.status;
  }

 private:
  int phase_;
  double dT_;
  Vec2 du_;
};

struct ReferenceRun {
  std::vector<int> phase;
  std::vector<double> time_in_phase;
  std::vector<Vec2> com, dcm_ref, zmp_ref_rel;  // zmp_ref_rel: reference CMP minus the phase's foothold
  std::vector<double> phase_starts;
};

// replace_at >= 0: at that time into `phase`, the next step not begun is replaced by itself moved 2 cm to +y
ReferenceRun run_reference(bool retimed, double step_time_change, const Vec2& step_change, int phase = 3,
                           double replace_at = -1.0) {
  const RobotParameters robot;
  const GaitParameters gait;
  LoopSettings settings;
  settings.retimed_reference = retimed;
  ScriptedController ctl(phase, step_time_change, step_change);
  Walker walker(robot, gait, settings, ctl);
  const double w2 = robot.omega() * robot.omega();
  ReferenceRun out;
  Vec2 dcm = Vec2::Zero();
  while (walker.begin_tick()) {
    const WalkerTargets& w = walker.update(dcm, Vec2::Zero(), Vec2::Zero());
    dcm = w.dcm_ref;  // a perfect plant (the reference does not depend on the measurement)
    out.phase.push_back(w.phase);
    out.time_in_phase.push_back(w.time_in_phase);
    out.com.push_back(w.com_ref);
    out.dcm_ref.push_back(w.dcm_ref);
    out.zmp_ref_rel.push_back(w.com_ref - w.com_ref_acceleration / w2 - w.support_foothold);
    if (static_cast<long>(out.phase.size()) > walker.max_ticks()) break;
    if (replace_at >= 0.0 && w.phase == phase && std::abs(w.time_in_phase - replace_at) < 0.25e-3) {
      const FootstepPlan& plan = walker.plan();
      int k = 0;
      while (plan.first_phase_of_step(k) <= phase) ++k;
      const int q = plan.first_phase_of_step(k);
      Footstep st;
      st.foot = plan.support(q) == Support::kLeft ? Foot::kRight : Foot::kLeft;
      st.position = plan.swing_target(q) + Vec2(0.0, 0.02);
      st.yaw = plan.swing_target_yaw(q);
      st.duration = plan.duration(q);
      EXPECT_EQ(walker.replace_steps(k, &st, 1), "");
    }
  }
  out.phase_starts = walker.stats().phase_start_times;
  return out;
}

/// The first tick of `phase` in a run.
long first_tick_of(const ReferenceRun& r, int phase) {
  return static_cast<long>(std::find(r.phase.begin(), r.phase.end(), phase) - r.phase.begin());
}

TEST(Walker, RetimedReferenceIsTodaysWithoutStepTimeChange) {
  // delta T = 0 everywhere (a step change delta u only): the option changes nothing, bit for bit
  for (const Vec2& du : {Vec2(0.0, 0.0), Vec2(0.04, -0.03)}) {
    const ReferenceRun off = run_reference(false, 0.0, du);
    const ReferenceRun on = run_reference(true, 0.0, du);
    ASSERT_EQ(off.phase.size(), on.phase.size());
    EXPECT_EQ(off.phase_starts, on.phase_starts);
    for (size_t k = 0; k < off.phase.size(); ++k) {
      ASSERT_EQ(off.com[k], on.com[k]) << k;
      ASSERT_EQ(off.dcm_ref[k], on.dcm_ref[k]) << k;
    }
  }
  // and with the NMPC in a pushed walk that does not change its step times (timing disabled)
  NmpcParameters p = test::nmpc_for(RobotParameters{});
  p.disable_step_timing = true;
  std::vector<double> ref[2];
  for (int on = 0; on < 2; ++on) {
    LoopSettings s;
    s.retimed_reference = on == 1;
    NmpcController nmpc(p);
    WalkingSimulation sim(RobotParameters{}, GaitParameters{}, {test::push(300.0, 120.0)}, s, nmpc);
    sim.run();
    ref[on] = channel(sim.log(), "dcm_ref_y");
  }
  EXPECT_EQ(ref[0], ref[1]);
}

TEST(Walker, RetimedReferenceKeepsTheReferenceCmpOnTheFootholdAfterAShortenedStep) {
  const int phase = 3;  // the 3rd step's single support
  const Vec2 du(0.05, 0.04);
  const double dT = -0.15;
  const ReferenceRun nominal = run_reference(true, 0.0, du, phase);  // the same foothold change, on time
  const ReferenceRun on = run_reference(true, dT, du, phase);
  const ReferenceRun off = run_reference(false, dT, du, phase);
  const long n0 = first_tick_of(nominal, phase + 1), k0 = first_tick_of(on, phase + 1);
  ASSERT_EQ(k0, first_tick_of(off, phase + 1));
  ASSERT_EQ(n0 - k0, 150);  // the step ended 0.15 s early
  // after the re-timed touchdown the reference is the nominal one at the same phase time: the
  // reference CMP relative to the foothold and the DCM reference (nominal + d, d = delta u here) agree
  const long span = 700;  // the whole next phase (0.7 s)
  double max_on = 0.0, max_off = 0.0, max_nominal_100ms = 0.0;
  for (long j = 0; j < span; ++j) {
    ASSERT_EQ(on.phase[static_cast<size_t>(k0 + j)], phase + 1);
    const Vec2 a = on.zmp_ref_rel[static_cast<size_t>(k0 + j)], b = nominal.zmp_ref_rel[static_cast<size_t>(n0 + j)];
    EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-9) << j;
    EXPECT_LT((on.dcm_ref[static_cast<size_t>(k0 + j)] - nominal.dcm_ref[static_cast<size_t>(n0 + j)]).cwiseAbs().maxCoeff(),
              1e-9)
        << j;
    if (j < 100) {
      max_on = std::max(max_on, a.cwiseAbs().maxCoeff());
      max_off = std::max(max_off, off.zmp_ref_rel[static_cast<size_t>(k0 + j)].cwiseAbs().maxCoeff());
      max_nominal_100ms = std::max(max_nominal_100ms, b.cwiseAbs().maxCoeff());
    }
  }
  // the stated tolerance: in the 100 ms after the touchdown the reference CMP is as close to the
  // foothold as the nominal pattern's at a phase start (measured 0.110 m: preview control moves its ZMP
  // across the foothold switch smoothly, in the unpushed walk too); without the option the preview
  // controller's transient after the early touchdown is ten times that (measured 1.084 m)
  EXPECT_LE(max_on, max_nominal_100ms + 1e-9);
  EXPECT_LT(max_on, 0.15);
  EXPECT_GT(max_off, 0.5) << "without the option the reference CMP leaves the foothold";
  std::printf("reference CMP - foothold, 100 ms after the touchdown: on %.4f m, off %.4f m, nominal %.4f m\n", max_on,
              max_off, max_nominal_100ms);
}

TEST(Walker, RetimedReferenceHoldsTheCmpOnTheFootholdPastTheNominalEnd) {
  // a lengthened step (delta T > 0): from the nominal end to the touchdown the reference CMP is the foothold
  const int phase = 3;
  const ReferenceRun on = run_reference(true, 0.1, Vec2::Zero(), phase);
  const ReferenceRun nominal = run_reference(true, 0.0, Vec2::Zero(), phase);
  const long k0 = first_tick_of(on, phase + 1), n0 = first_tick_of(nominal, phase + 1);
  ASSERT_EQ(k0 - n0, 100);
  for (long k = n0 + 1; k < k0; ++k) EXPECT_LT(on.zmp_ref_rel[static_cast<size_t>(k)].cwiseAbs().maxCoeff(), 1e-9) << k;
  for (long j = 0; j < 700; ++j)
    EXPECT_LT((on.dcm_ref[static_cast<size_t>(k0 + j)] - nominal.dcm_ref[static_cast<size_t>(n0 + j)]).cwiseAbs().maxCoeff(),
              1e-9)
        << j;
}

TEST(Walker, RetimedReferenceAfterAReplacedStepIsStillTheOnTimeWalks) {
  // replace_steps 50 ms before a touchdown 0.15 s early: the phase's continuation restarts from the
  // reference (the new step is within the windows' reach), catches up one preview step per tick and is
  // finished at the touchdown; the reference after it equals the on-time walk's with the same replace
  const int phase = 3;
  const Vec2 du(0.03, -0.02);
  const ReferenceRun nominal = run_reference(true, 0.0, du, phase, 0.5);
  const ReferenceRun on = run_reference(true, -0.15, du, phase, 0.5);
  const ReferenceRun unreplaced = run_reference(true, 0.0, du, phase);
  const long n0 = first_tick_of(nominal, phase + 1), k0 = first_tick_of(on, phase + 1);
  ASSERT_EQ(n0 - k0, 150);
  double moved = 0.0;
  for (long j = 0; j < 700; ++j) {
    const size_t a = static_cast<size_t>(k0 + j), b = static_cast<size_t>(n0 + j);
    ASSERT_EQ(on.phase[a], phase + 1);
    EXPECT_LT((on.dcm_ref[a] - nominal.dcm_ref[b]).cwiseAbs().maxCoeff(), 1e-9) << j;
    EXPECT_LT((on.zmp_ref_rel[a] - nominal.zmp_ref_rel[b]).cwiseAbs().maxCoeff(), 1e-9) << j;
    moved = std::max(moved, (nominal.dcm_ref[b] - unreplaced.dcm_ref[b]).cwiseAbs().maxCoeff());
  }
  EXPECT_GT(moved, 1e-3) << "the replaced step must change the reference, or the test shows nothing";
}

// ---- Walker::set_landed_foothold / touch_down (a body's measured landing) ------------------------

// A LIPFM walk driven by the walker, pushed +x at the 2nd step (the NMPC moves that step), that reports
// at the end of single support `report_phase` a landing `offset` away from the planned point
// (set_landed_foothold on every tick of that phase) and, when `touch_at` > 0, a touchdown once
// time_in_phase >= touch_at (touch_down). Returns the walker after the walk (or after `stop_after`
// ticks when > 0) with the plan before that phase's end.
struct LandedRun {
  std::vector<Vec2> footholds_before;  // plan footholds of every phase on the last tick of report_phase
  std::vector<Vec2> footholds_after;   // ... on the first tick after it
  Vec2 swing_target = Vec2::Zero();    // the planned (adapted) landing point on that last tick
  Vec2 applied = Vec2::Zero();         // the delta u applied on that last tick
  Vec2 landed_foot = Vec2::Zero();     // the walker's landed foot after the phase end
  Vec2 support_after = Vec2::Zero();   // the next phase's support foothold (targets)
  Vec2 controller_stance = Vec2::Zero();
  double end_time_in_phase = 0.0;      // time_in_phase of the last tick of report_phase
  double phase_start = 0.0;            // start of the next phase
  double report_start = 0.0;           // start of report_phase
  Status last_status = Status::kOk;
  bool finished = false;
  bool recovered = true;
};

class StanceSpy final : public Controller {
 public:
  explicit StanceSpy(Controller& inner) : inner_(inner) {}
  const char* name() const noexcept override { return "stance-spy"; }
  int horizon_length() const noexcept override { return inner_.horizon_length(); }
  void reset() noexcept override { inner_.reset(); }
  Status compute(const ControllerInput& in, ControllerOutput& out) noexcept override {
    support_foot = in.support_foot;
    phase = in.phase;
    return inner_.compute(in, out);
  }
  Vec2 support_foot = Vec2::Zero();
  int phase = -1;

 private:
  Controller& inner_;
};

LandedRun run_landed(int report_phase, const Vec2& offset, double touch_at, double push_x = 200.0) {
  const RobotParameters robot;
  const GaitParameters gait;
  const LoopSettings settings;
  NmpcController nmpc(test::nmpc_for(robot));
  StanceSpy spy(nmpc);
  Walker walker(robot, gait, settings, spy);
  LipfmPlant plant(robot);
  plant.state().com = gait.origin;
  Disturbance dist({test::push(push_x, 0.0)}, settings.tick);
  LandedRun r;
  auto footholds = [&walker] {
    std::vector<Vec2> f;
    for (int j = 0; j < walker.plan().phase_count(); ++j) f.push_back(walker.plan().foothold(j));
    return f;
  };
  bool was_in = false;
  for (long k = 0; k < walker.max_ticks(); ++k) {
    if (walker.phase() == report_phase && k > 0) {
      r.last_status = walker.set_landed_foothold(walker.targets().swing_target + offset);
      if (touch_at > 0.0 && walker.time_in_phase() >= touch_at) walker.touch_down(0.5);
      r.footholds_before = footholds();
      r.swing_target = walker.targets().swing_target;
      r.applied = walker.targets().applied_step_change;
      r.end_time_in_phase = walker.targets().time_in_phase;
      was_in = true;
    }
    if (!walker.begin_tick()) break;
    dist.set_time(walker.time());
    const Vec2 f = dist.force(walker.phase(), walker.time_in_phase());
    if (f.x() != 0.0 || f.y() != 0.0) plant.apply_push_increment(f, settings.tick);
    const WalkerTargets& w = walker.update(plant.dcm(), plant.state().torso_angle, plant.state().torso_velocity);
    if (was_in && walker.phase() == report_phase + 1 && w.time_in_phase == 0.0) {
      r.footholds_after = footholds();
      const bool left_landed = walker.plan().support(report_phase) == Support::kRight;
      r.landed_foot = (left_landed ? w.left_foot : w.right_foot).head<2>();
      r.support_after = w.support_foothold;
      r.controller_stance = spy.support_foot;
      r.phase_start = w.time;
    }
    plant.step_com(w.cmp, settings.tick);
    plant.step_torso(w.hip_accel, settings.tick);
    if (w.dcm_error.norm() > settings.fall_dcm_error) {
      r.recovered = false;
      break;
    }
  }
  r.finished = walker.stats().finished;
  r.report_start = walker.stats().phase_start_times.at(static_cast<size_t>(report_phase));
  return r;
}

TEST(Walker, LandedFootholdShiftsTheLaterFootholdsLikeADeltaU) {
  // phase 2: the pushed 2nd step's single support (the default gait has no intermediate double support)
  const GaitParameters gait;
  NoReactionController none;
  ASSERT_NE(Walker(RobotParameters{}, gait, LoopSettings{}, none).plan().support(2), Support::kDouble);
  const Vec2 offset(0.02, -0.015);
  const LandedRun planned = run_landed(2, Vec2::Zero(), 0.0);
  const LandedRun measured = run_landed(2, offset, 0.0);
  ASSERT_EQ(measured.last_status, Status::kOk);
  ASSERT_FALSE(measured.footholds_after.empty());
  ASSERT_EQ(measured.footholds_before.size(), measured.footholds_after.size());
  // the foot lands where it was measured; the next support, the controller's stance foot, every later
  // foothold move by delta u + (measured - planned); the earlier ones stay
  const Vec2 landed = measured.swing_target + offset;
  EXPECT_LT((measured.landed_foot - landed).norm(), 1e-12);
  EXPECT_LT((measured.support_after - landed).norm(), 1e-12);
  EXPECT_LT((measured.controller_stance - landed).norm(), 1e-12);
  const Vec2 shift = measured.applied + offset;
  EXPECT_GT(measured.applied.norm(), 1e-3);  // the push moved the step
  for (size_t j = 0; j < measured.footholds_before.size(); ++j) {
    const Vec2 expected = j <= 2 ? measured.footholds_before[j] : Vec2(measured.footholds_before[j] + shift);
    EXPECT_LT((measured.footholds_after[j] - expected).norm(), 1e-12) << "phase " << j;
  }
  // a zero offset is the planned landing: the same walk as without the call
  EXPECT_LT((planned.landed_foot - planned.swing_target).norm(), 1e-12);
  EXPECT_TRUE(planned.finished && measured.finished);
  EXPECT_TRUE(measured.recovered);
}

TEST(Walker, LandedFootholdZeroOffsetIsTheWalkWithoutIt) {
  NmpcController a(test::nmpc_for(RobotParameters{}));
  const ExternalRun without = run_external(a, {test::push(200.0, 0.0)});
  const LandedRun with = run_landed(2, Vec2::Zero(), 0.0);
  ASSERT_TRUE(without.finished);
  EXPECT_TRUE(with.finished);
  EXPECT_DOUBLE_EQ(with.phase_start, without.phase_starts.at(3));
}

// A 50 N push at the 2nd step, its touchdown reported at 0.8 T (0.14 s early): the phase ends on the
// next tick, the walk goes on and recovers. (Reported at 0.55 T, 0.32 s early, the LIPFM walk fell: a
// step that short is outside what the NMPC's delta T range plans for; not a case the body produces.)
TEST(Walker, TouchDownEndsTheStepWhenReported) {
  const GaitParameters gait;
  const double t_touch = 0.8 * gait.step_duration;  // past half the step, before its end
  const LandedRun free = run_landed(2, Vec2::Zero(), 0.0, 50.0);
  const LandedRun early = run_landed(2, Vec2::Zero(), t_touch, 50.0);
  ASSERT_TRUE(free.finished);
  // the phase ended on the tick after the report (the report is taken at time_in_phase >= t_touch)
  EXPECT_LT(early.phase_start, free.phase_start - 0.01);
  EXPECT_NEAR(early.end_time_in_phase, t_touch, 1.5e-3);
  // the next phase starts one tick after the last tick of the shortened one
  EXPECT_NEAR(early.phase_start, early.report_start + early.end_time_in_phase + 0.001, 1e-9);
  EXPECT_TRUE(early.finished);
  EXPECT_TRUE(early.recovered);
}

TEST(Walker, LandedFootholdAndTouchDownRejectInvalidInput) {
  NmpcController nmpc(test::nmpc_for(RobotParameters{}));
  Walker w(RobotParameters{}, GaitParameters{}, LoopSettings{}, nmpc);
  LipfmPlant plant{RobotParameters{}};
  plant.state().com = GaitParameters{}.origin;
  // phase 0 (initial double support): neither applies
  ASSERT_TRUE(w.begin_tick());
  w.update(plant.dcm(), Vec2::Zero(), Vec2::Zero());
  EXPECT_EQ(w.set_landed_foothold(Vec2::Zero()), Status::kInvalidInput);
  EXPECT_EQ(w.touch_down(), Status::kInvalidInput);
  while (w.phase() == 0) {
    ASSERT_TRUE(w.begin_tick());
    w.update(plant.dcm(), Vec2::Zero(), Vec2::Zero());
  }
  ASSERT_NE(w.plan().support(w.phase()), Support::kDouble);
  const Vec2 target = w.targets().swing_target;
  const double nan = std::nan("");
  EXPECT_EQ(w.set_landed_foothold(Vec2(nan, 0.0)), Status::kInvalidInput);
  EXPECT_EQ(w.set_landed_foothold(target + Vec2(Walker::kMaxLandingCorrection + 0.01, 0.0)), Status::kInvalidInput);
  EXPECT_EQ(w.set_landed_foothold(target + Vec2(0.01, 0.0)), Status::kOk);
  // too early in the swing, or a min_share out of [0, 1]
  EXPECT_EQ(w.touch_down(0.5), Status::kInvalidInput);
  EXPECT_FALSE(w.touchdown_pending());
  EXPECT_EQ(w.touch_down(1.5), Status::kInvalidInput);
  EXPECT_EQ(w.touch_down(nan), Status::kInvalidInput);
  EXPECT_EQ(w.touch_down(0.0), Status::kOk);
  EXPECT_TRUE(w.touchdown_pending());
  ASSERT_TRUE(w.begin_tick());  // the phase ends now, the request is cleared
  EXPECT_EQ(w.phase(), 2);
  EXPECT_FALSE(w.touchdown_pending());
  w.update(plant.dcm(), Vec2::Zero(), Vec2::Zero());
  EXPECT_LT((w.targets().support_foothold - (target + Vec2(0.01, 0.0))).norm(), 1e-12);
}
