// Footstep plans as data and turning: the straight walk as a generated plan, plan validation
// (each rule names the step and the field), replacing/appending steps online without allocation,
// and rotation invariance of every controller (a walk rotated by any yaw about any point gives the
// same commands in the rotated frame).
#define DCMPC_DEFINE_ALLOCATION_COUNTER
#include "allocation_counter.hpp"
#include "dcmpc/controllers/ankle.hpp"
#include "dcmpc/controllers/baseline.hpp"
#include "dcmpc/controllers/stance_frame.hpp"
#include "dcmpc/pattern/footstep_plan.hpp"
#include "dcmpc/simulation/walker.hpp"
#include "dcmpc/simulation/walking_loop.hpp"
#include "test_utils.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <memory>
#include <string>
#include <vector>

using namespace dcmpc;

namespace {

const RobotParameters kRobot{};

/// A walk that goes straight, then turns by `turn` per step for `turning` steps, then straight:
/// centre-line advance `length` per full step (a half step first, a closing step beside the last).
FootstepPlanData turning_walk(int before, int turning, double turn, int after, double length = 0.15,
                              double width = 0.22) {
  FootstepPlanData d;
  d.left_foot = Vec2(0.0, 0.11);
  d.right_foot = Vec2(0.0, -0.11);
  std::vector<double> turns;
  for (int k = 0; k < before; ++k) turns.push_back(0.0);
  for (int k = 0; k < turning; ++k) turns.push_back(turn);
  for (int k = 0; k < after; ++k) turns.push_back(0.0);
  double cx = 0.0, cy = 0.0, heading = 0.0;
  Foot foot = Foot::kLeft;
  for (size_t k = 0; k <= turns.size(); ++k) {
    if (k < turns.size()) {
      const double frac = k == 0 ? 0.5 : 1.0;
      const double dpsi = turns[k] * frac, mid = heading + 0.5 * dpsi;
      cx += length * frac * std::cos(mid);
      cy += length * frac * std::sin(mid);
      heading += dpsi;
    }
    const double side = foot == Foot::kLeft ? 1.0 : -1.0;
    Footstep s;
    s.foot = foot;
    s.position = Vec2(cx - side * 0.5 * width * std::sin(heading), cy + side * 0.5 * width * std::cos(heading));
    s.yaw = heading;
    s.duration = 0.7;
    d.steps.push_back(s);
    foot = foot == Foot::kLeft ? Foot::kRight : Foot::kLeft;
  }
  return d;
}

Vec2 rotate(const Vec2& v, double yaw) { return from_yawed_axes(v, yaw); }

/// The same plan rotated by yaw about `centre`.
FootstepPlanData rotated(FootstepPlanData d, double yaw, const Vec2& centre) {
  auto pt = [&](const Vec2& p) { return Vec2(centre + rotate(p - centre, yaw)); };
  d.origin = pt(d.resolved_origin());
  d.left_foot = pt(d.left_foot);
  d.right_foot = pt(d.right_foot);
  d.left_yaw += yaw;
  d.right_yaw += yaw;
  for (Footstep& s : d.steps) {
    s.position = pt(s.position);
    s.yaw += yaw;
  }
  return d;
}

struct WalkRun {
  std::vector<std::vector<double>> ch;
  bool recovered = false;
  long ticks = 0;
};

WalkRun walk(Controller& c, const FootstepPlanData& plan, PushParameters push) {
  WalkingSimulation sim(kRobot, plan, {push}, LoopSettings{}, c);
  const SimulationSummary& s = sim.run();
  WalkRun r;
  for (const char* name : {"zmp_offset_x", "zmp_offset_y", "step_position_change_x", "step_position_change_y",
                           "dcm_offset_change_x", "dcm_offset_change_y", "dcm_error_x", "dcm_error_y", "cmp_x",
                           "cmp_y", "hip_accel_cmd_roll", "hip_accel_cmd_pitch", "step_time_change"})
    r.ch.push_back(test::channel(sim.log(), name));
  r.recovered = s.recovered();
  r.ticks = s.ticks;
  EXPECT_EQ(s.status_counts[static_cast<int>(Status::kInvalidInput)], 0) << c.name();
  return r;
}

/// Largest difference between run b and run a rotated by yaw about centre (vectors rotated,
/// positions rotated about the centre, scalars equal).
double rotation_difference(const WalkRun& a, const WalkRun& b, double yaw, const Vec2& centre) {
  double worst = 0.0;
  const size_t n = std::min(a.ch[0].size(), b.ch[0].size());
  for (size_t k = 0; k < n; ++k) {
    for (int v = 0; v < 5; ++v) {  // pairs: zmp offset, delta u, delta b, dcm error (vectors), cmp (point)
      Vec2 pa(a.ch[2 * v][k], a.ch[2 * v + 1][k]);
      const Vec2 pb(b.ch[2 * v][k], b.ch[2 * v + 1][k]);
      pa = v == 4 ? Vec2(centre + rotate(pa - centre, yaw)) : rotate(pa, yaw);
      worst = std::max(worst, (pa - pb).cwiseAbs().maxCoeff());
    }
    for (int c = 10; c < 13; ++c) worst = std::max(worst, std::abs(a.ch[c][k] - b.ch[c][k]));
  }
  return worst;
}

void expect_rotation_invariant(const std::function<std::unique_ptr<Controller>()>& make, const char* name) {
  const FootstepPlanData plan = turning_walk(2, 8, 0.2, 2);
  const double yaw = 2.1;
  const Vec2 centre(1.7, -0.6);
  const Vec2 force(150.0, 160.0);
  PushParameters p = test::push(force.x(), force.y(), 5, 0.1);
  auto ca = make();
  const WalkRun a = walk(*ca, plan, p);
  p.force = rotate(force, yaw);
  auto cb = make();
  const WalkRun b = walk(*cb, rotated(plan, yaw, centre), p);
  EXPECT_EQ(a.ticks, b.ticks) << name;
  EXPECT_EQ(a.recovered, b.recovered) << name;
  const double d = rotation_difference(a, b, yaw, centre);
  EXPECT_LT(d, 1e-9) << name;
  std::cout << "[ rotation 2.1 rad about (1.7, -0.6) ] " << name << ": recovered " << a.recovered
            << ", max |difference| " << d << "\n";
}

}  // namespace

TEST(FootstepPlanData, StraightWalkIsTheGaitTable) {
  GaitParameters g;
  const FootstepPlan from_gait(g, kRobot.pelvis_width);
  const FootstepPlanData d = straight_walk(g, kRobot.pelvis_width);
  EXPECT_EQ(static_cast<int>(d.steps.size()), g.number_of_steps + 1);
  EXPECT_EQ(validate(d), "");
  const FootstepPlan from_data(d);
  ASSERT_EQ(from_gait.phase_count(), g.number_of_steps + 3);
  ASSERT_EQ(from_data.phase_count(), from_gait.phase_count());
  for (int j = 0; j < from_gait.phase_count(); ++j) {
    EXPECT_EQ(from_data.foothold(j), from_gait.foothold(j)) << j;
    EXPECT_EQ(from_data.support(j), from_gait.support(j)) << j;
    EXPECT_EQ(from_data.duration(j), from_gait.duration(j)) << j;
    EXPECT_EQ(from_data.yaw(j), 0.0);
  }
  // the last landing is beside the last support foot, the final reference ZMP between them
  const int last_single = from_gait.phase_count() - 2;
  EXPECT_EQ(from_gait.final_swing_target(), from_gait.foothold(last_single) + Vec2(0.0, kRobot.pelvis_width));
  EXPECT_EQ(from_gait.foothold(last_single + 1), from_gait.foothold(last_single) + Vec2(0.0, 0.11));
}

TEST(FootstepPlanData, ValidationNamesTheStepAndTheField) {
  FootstepPlanData d = turning_walk(2, 2, 0.2, 2);
  ASSERT_EQ(validate(d), "");
  auto expect = [&](FootstepPlanData bad, const std::string& key) {
    const std::string msg = validate(bad);
    EXPECT_EQ(msg.rfind(key, 0), 0u) << "got: " << msg;
  };
  {
    FootstepPlanData b = d;
    b.steps[3].foot = b.steps[2].foot;
    expect(b, "gait.steps[3].foot: feet must alternate");
  }
  {
    FootstepPlanData b = d;
    b.steps[2].position.x() += 1.5;
    expect(b, "gait.steps[2].position: step length");
  }
  {
    FootstepPlanData b = d;
    b.steps[4].position = d.steps[3].position - rotate(Vec2(0.0, 0.05), d.steps[3].yaw) *
                                                     (d.steps[4].foot == Foot::kLeft ? 1.0 : -1.0);
    expect(b, "gait.steps[4].position: step width");
  }
  {
    FootstepPlanData b = d;
    b.steps[1].yaw = 2.0;
    expect(b, "gait.steps[1].yaw: turn");
  }
  {
    FootstepPlanData b = d;
    b.steps[5].duration = 0.1;
    expect(b, "gait.steps[5].duration: must be in [0.2, 5] s");
  }
  {
    FootstepPlanData b = d;
    b.steps[0].position.y() = std::nan("");
    expect(b, "gait.steps[0].position: must be finite");
  }
  {
    FootstepPlanData b = d;
    b.steps.clear();
    expect(b, "gait.steps: must hold 1 to");
  }
  EXPECT_THROW(FootstepPlan{FootstepPlanData{}}, std::invalid_argument);  // no steps
}

TEST(FootstepPlanData, TurningPhasesCarryTheSupportFootHeading) {
  const FootstepPlanData d = turning_walk(1, 3, 0.3, 1);
  const FootstepPlan plan(d);
  ASSERT_EQ(plan.step_count(), 6);
  for (int k = 0; k < plan.step_count(); ++k) {
    const int phase = plan.phase_of_step(k);
    EXPECT_DOUBLE_EQ(plan.swing_target_yaw(phase), d.steps[static_cast<size_t>(k)].yaw);
    EXPECT_TRUE(plan.swing_target(phase).isApprox(d.steps[static_cast<size_t>(k)].position, 1e-15));
    if (k >= 1) {
      EXPECT_DOUBLE_EQ(plan.yaw(phase), d.steps[static_cast<size_t>(k - 1)].yaw);
    }
  }
  EXPECT_NEAR(plan.yaw(plan.phase_count() - 1), d.steps.back().yaw, 1e-15);  // both feet turned alike
}

TEST(Walker, ReplacesAndAppendsStepsOnlineWithoutAllocation) {
  const FootstepPlanData d = turning_walk(2, 0, 0.0, 2);  // 5 steps
  AnkleParameters ap;
  ap.omega = kRobot.omega();
  AnkleController ankle(ap);
  Walker w(kRobot, d, LoopSettings{}, ankle, 40);
  EXPECT_EQ(w.plan().step_count(), 5);
  EXPECT_EQ(w.plan().step_capacity(), 40);
  const FootstepPlanData more = turning_walk(2, 6, 0.25, 30);  // a longer walk on the same first steps
  std::vector<Footstep> tail(more.steps.begin() + 3, more.steps.end());
  // walk into step 1 (phase 2), then replace the steps from 3 on
  Vec2 dcm = d.resolved_origin();
  while (w.phase() < 2) {
    ASSERT_TRUE(w.begin_tick());
    dcm = w.update(dcm, Vec2::Zero(), Vec2::Zero()).dcm_ref;
  }
  EXPECT_NE(w.replace_steps(1, tail), "");  // step 1 has begun
  std::string err;
  std::int64_t allocations = -1;
  {
    test::AllocationGuard guard;
    err = w.replace_steps(3, tail);
    allocations = guard.allocations();
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ(err, "");
  EXPECT_EQ(w.plan().step_count(), static_cast<int>(more.steps.size()));
  for (int k = 3; k < w.plan().step_count(); ++k)
    EXPECT_TRUE(w.plan().swing_target(w.plan().phase_of_step(k)).isApprox(more.steps[static_cast<size_t>(k)].position, 1e-12)) << k;
  // a step that does not alternate is refused and the plan stays
  std::vector<Footstep> bad(1, more.steps.back());
  EXPECT_NE(w.append_steps(bad).find("feet must alternate"), std::string::npos);
  EXPECT_EQ(w.plan().step_count(), static_cast<int>(more.steps.size()));
  // beyond the capacity
  std::vector<Footstep> many(10, more.steps.back());
  EXPECT_NE(w.append_steps(many).find("capacity"), std::string::npos);
  // walk the whole plan
  long ticks = 0;
  while (w.begin_tick() && ticks < w.max_ticks()) {
    dcm = w.update(dcm, Vec2::Zero(), Vec2::Zero()).dcm_ref;
    ++ticks;
  }
  EXPECT_TRUE(w.stats().finished);
  EXPECT_NEAR(w.targets().frame_yaw, more.steps.back().yaw, 1e-12);
}

TEST(Turning, AnkleIsRotationInvariant) {
  expect_rotation_invariant([] {
    AnkleParameters p;
    p.omega = kRobot.omega();
    return std::make_unique<AnkleController>(p);
  }, "ankle");
}

TEST(Turning, BaselineIsRotationInvariant) {
  expect_rotation_invariant([] {
    BaselineParameters p;
    p.omega = kRobot.omega();
    return std::make_unique<BaselineController>(p);
  }, "baseline");
}

TEST(Turning, NmpcIsRotationInvariant) {
  expect_rotation_invariant([] { return std::make_unique<NmpcController>(test::nmpc_for(kRobot)); }, "nmpc");
}

TEST(Turning, NmpcWithTerminalCaptureIsRotationInvariant) {
  expect_rotation_invariant([] {
    NmpcParameters p = test::nmpc_for(kRobot);
    p.terminal_capture = true;
    return std::make_unique<NmpcController>(p);
  }, "nmpc + terminal capture");
}

TEST(Turning, NmpcRecoversAPushInsideATurn) {
  const FootstepPlanData plan = turning_walk(2, 10, 0.157, 2);  // 90 degrees over 10 steps
  NmpcController c(test::nmpc_for(kRobot));
  const WalkRun r = walk(c, plan, test::push(0.0, 250.0, 6, 0.2));
  EXPECT_TRUE(r.recovered);
}

// The loop's delta u interval (robot.min_foot_distance) on a turn: the Walker gives it in the
// stance foot's axes, the NMPC's QP holds it on the landing foot's axes (delta u', rotated by the
// landing heading phi relative to the stance foot). The applied foothold keeps the distance in the
// stance axes exactly (the Walker clamps any controller's delta u there); the clamp's correction
// is the error of the QP's approximation, 0 on a straight walk (phi = 0: the QP's interval is the
// true one) and at most |sin phi| |delta u'_x| + (1 - cos phi) |delta u'_y| on a turn.
namespace {
struct GapRun {
  double gap = 1e9;          // least lateral distance, stance axes, of a landing from its stance foot [m]
  double correction = 0.0;   // WalkerStats::max_step_interval_correction [m]
  bool recovered = false;
};

GapRun min_distance_walk(const FootstepPlanData& plan, double d, double push_lateral, int step) {
  RobotParameters robot;
  robot.min_foot_distance = d;
  NmpcController nmpc(test::nmpc_for(robot));
  // the push toward the stance foot's side (its -y for a right stance foot): the swing foot steps inward
  const double psi = plan.steps[static_cast<size_t>(step - 1)].yaw;
  const Vec2 f = from_yawed_axes(Vec2(0.0, push_lateral), psi);
  WalkingSimulation sim(robot, plan, {test::push(f.x(), f.y(), step, 0.1)}, LoopSettings{}, nmpc);
  GapRun r;
  r.recovered = sim.run().recovered();
  r.correction = sim.walker_stats().max_step_interval_correction;
  const FootstepPlan& p = sim.plan();
  for (int k = 1; k + 2 < p.phase_count(); ++k) {  // single support k -> the foothold landed, k + 1
    if (p.support(k) == Support::kDouble) continue;
    r.gap = std::min(r.gap, std::abs(to_yawed_axes(p.foothold(k + 1) - p.foothold(k), p.yaw(k)).y()));
  }
  return r;
}
}  // namespace

TEST(Turning, MinFootDistanceHoldsInTheStanceAxesAndTheQpApproximationIsBounded) {
  const double d = 0.15, phi = 0.157;
  const FootstepPlanData turn = turning_walk(2, 10, phi, 2);  // 90 degrees over 10 steps
  const FootstepPlanData straight = turning_walk(2, 10, 0.0, 2);
  // step 6 swings the left foot (steps alternate from the left), a push to the right of the heading
  const GapRun free_turn = min_distance_walk(turn, 0.0, -300.0, 6);
  const GapRun t = min_distance_walk(turn, d, -300.0, 6);
  const GapRun s = min_distance_walk(straight, d, -300.0, 6);
  std::cout << "[ min foot distance 0.15 m, 300 N inward at step 6 ] turn: gap without " << free_turn.gap
            << " m, with " << t.gap << " m, clamp correction " << t.correction << " m; straight: gap " << s.gap
            << " m, correction " << s.correction << " m\n";
  EXPECT_LT(free_turn.gap, d);  // the push does bring the feet closer than d without the limit
  EXPECT_TRUE(t.recovered);
  EXPECT_GE(t.gap, d - 1e-9);  // exact in the stance axes, on the turn too
  EXPECT_GE(s.gap, d - 1e-9);
  EXPECT_LE(s.correction, 1e-6);  // straight: the QP's interval is the true one
  // the NMPC's box: |delta u'_x| <= 0.3 m, |delta u'_y| <= 0.2 m (NmpcParameters' defaults)
  EXPECT_LE(t.correction, std::abs(std::sin(phi)) * 0.3 + (1.0 - std::cos(phi)) * 0.2);
}
