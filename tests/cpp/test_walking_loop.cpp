// Walking loop (include/dcmpc/simulation/walking_loop.hpp): closed-loop behaviour of the default
// walk, pushes, translation invariance, parameter validation and the log.
#include "dcmpc/controllers/ankle.hpp"
#include "dcmpc/controllers/no_reaction.hpp"
#include "dcmpc/model/lipfm.hpp"
#include "dcmpc/model/robot.hpp"
#include "dcmpc/simulation/walking_loop.hpp"
#include "test_utils.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <iomanip>
#include <iostream>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace {

using dcmpc::GaitParameters;
using dcmpc::LoopSettings;
using dcmpc::PushParameters;
using dcmpc::RobotParameters;
using dcmpc::SimulationSummary;
using dcmpc::Vec2;
using dcmpc::WalkingSimulation;

constexpr double kTick = 0.001;
const double kNaN = std::numeric_limits<double>::quiet_NaN();

dcmpc::AnkleParameters ankle_params() {
  dcmpc::AnkleParameters p;
  p.omega = RobotParameters{}.omega();
  return p;
}

using dcmpc::test::channel;
using dcmpc::test::push;

TEST(WalkingLoop, NominalWalkWithAnkleFinishesRecovered) {
  dcmpc::AnkleController ankle(ankle_params());
  WalkingSimulation sim(RobotParameters{}, GaitParameters{}, {push(0.0, 0.0)}, LoopSettings{}, ankle);
  const SimulationSummary& s = sim.run();
  std::cout << std::setprecision(5) << "[ nominal ankle ] max |xi_err| = " << s.max_dcm_error * 1e3
            << " mm, end_time " << s.end_time << " s, ticks " << s.ticks << ", zmp outside " << s.zmp_outside_ticks
            << " ticks\n";
  RecordProperty("nominal_max_dcm_error_um", static_cast<int>(std::lround(s.max_dcm_error * 1e6)));
  EXPECT_TRUE(s.finished);
  EXPECT_FALSE(s.fell);
  EXPECT_TRUE(s.recovered());
  EXPECT_EQ(s.fall_time, -1.0);
  // The released code's nominal walk has a DCM error of up to 1.4 cm (its main.m, no double support).
  EXPECT_GE(s.max_dcm_error, 0.005);
  EXPECT_LE(s.max_dcm_error, 0.03);
  // 11 phases of 0.7 s: 7700 ticks, the last at 7.699 s.
  EXPECT_EQ(s.ticks, 7700);
  EXPECT_NEAR(s.end_time, 7.699, 1e-9);
  EXPECT_EQ(s.controller_calls, 7700);
  EXPECT_EQ(s.status_counts[0], 7700);
  EXPECT_EQ(s.applied_impulse, Vec2::Zero());
  ASSERT_EQ(s.phase_start_times.size(), 11u);
  for (size_t j = 0; j < 11; ++j) EXPECT_NEAR(s.phase_start_times[j], 0.7 * static_cast<double>(j), kTick + 1e-9) << j;
  // The ankle never needs more than the foot.
  EXPECT_EQ(s.zmp_outside_ticks, 0);
}

// Without any reaction the walk cannot even be completed undisturbed: the plant's ZMP is the
// piecewise-constant foothold while the reference ZMP of the preview controller is smooth, so
// the DCM error of the nominal walk (about 1 cm by the end of phase 0) diverges as e^{omega t}
// (in the released code the ankle term absorbs it). Measured: "none" falls at 1.35 s.
TEST(WalkingLoop, NoReactionFallsEvenUndisturbed) {
  dcmpc::NoReactionController none;
  WalkingSimulation sim(RobotParameters{}, GaitParameters{}, {}, LoopSettings{}, none);
  const SimulationSummary& s = sim.run();
  std::cout << "[ none, no push ] fell " << s.fell << " at " << s.fall_time << " s\n";
  EXPECT_TRUE(s.fell);
  EXPECT_GT(s.fall_time, 0.7);
  EXPECT_LT(s.fall_time, 2.0);
}

TEST(WalkingLoop, NoReactionFallsWithAPush) {
  dcmpc::NoReactionController none;
  WalkingSimulation sim(RobotParameters{}, GaitParameters{}, {push(100.0, 0.0)}, LoopSettings{}, none);
  const SimulationSummary& s = sim.run();
  std::cout << "[ none, 100 N at step 2 ] fell " << s.fell << " at " << s.fall_time << " s\n";
  EXPECT_TRUE(s.fell);
  EXPECT_FALSE(s.finished);
  EXPECT_FALSE(s.recovered());
  EXPECT_LT(s.fall_time, 7.7);
  // The walk stops at the fall: the last logged error exceeds the threshold.
  const std::vector<double> ex = channel(sim.log(), "dcm_error_x"), ey = channel(sim.log(), "dcm_error_y");
  ASSERT_FALSE(ex.empty());
  EXPECT_GT(std::hypot(ex.back(), ey.back()), 1.0);
  EXPECT_NEAR(s.end_time, s.fall_time - kTick, 1e-9);
  // A push early enough to be applied before the fall (step 0, at 0.7 s) changes the fall time.
  dcmpc::NoReactionController none2;
  WalkingSimulation early(RobotParameters{}, GaitParameters{}, {push(100.0, 0.0, 0)}, LoopSettings{}, none2);
  const SimulationSummary& se = early.run();
  std::cout << "[ none, 100 N at step 0 ] fell " << se.fell << " at " << se.fall_time << " s\n";
  EXPECT_TRUE(se.fell);
  EXPECT_NEAR(se.push_start_time, 0.7, 1e-9);
  EXPECT_NE(se.fall_time, s.fall_time);
}

TEST(WalkingLoop, AnkleRecoversAForwardPushAtStep2) {
  dcmpc::AnkleController ankle(ankle_params());
  WalkingSimulation sim(RobotParameters{}, GaitParameters{}, {push(100.0, 0.0, 2, 0.0)}, LoopSettings{}, ankle);
  const SimulationSummary& s = sim.run();
  std::cout << "[ ankle, 100 N ] recovered " << s.recovered() << ", max |xi_err| " << s.max_dcm_error << " m\n";
  EXPECT_TRUE(s.recovered());
  // The push raises the error well above the nominal level.
  EXPECT_GT(s.max_dcm_error, 0.025);
}

TEST(WalkingLoop, RectangularPushTiming) {
  dcmpc::AnkleController ankle(ankle_params());
  const double F = 100.0;
  WalkingSimulation sim(RobotParameters{}, GaitParameters{}, {push(F, -40.0, 2, 0.0, 0.05)}, LoopSettings{}, ankle);
  const SimulationSummary& s = sim.run();
  const std::vector<double> fx = channel(sim.log(), "push_force_x"), fy = channel(sim.log(), "push_force_y");
  const std::vector<double> t = channel(sim.log(), "t");
  int pushed = 0;
  long first = -1, last = -1;
  for (size_t k = 0; k < fx.size(); ++k) {
    if (fx[k] != 0.0 || fy[k] != 0.0) {
      ++pushed;
      if (first < 0) first = static_cast<long>(k);
      last = static_cast<long>(k);
      EXPECT_EQ(fx[k], F);
      EXPECT_EQ(fy[k], -40.0);
    }
  }
  EXPECT_EQ(pushed, 51);                 // counter 0..50 (the released code's push counter, main.m)
  EXPECT_EQ(last - first + 1, 51);       // contiguous
  ASSERT_GE(first, 0);
  EXPECT_NEAR(t[static_cast<size_t>(first)], 2.1, 1e-9);
  EXPECT_NEAR(s.push_start_time, 2.1, 1e-9);
  EXPECT_NEAR(s.applied_impulse.x(), 1.02 * F * 0.05, 1e-9);  // 2 % more than F * duration
  EXPECT_NEAR(s.applied_impulse.y(), 1.02 * -40.0 * 0.05, 1e-9);
  // The push is applied before the measurement, as increments v += a dt, x += 1.5 a dt^2: on the
  // first pushed tick the measured DCM error differs from the undisturbed walk's by exactly
  // (F/m) dt (1/omega + 1.5 dt) (the runs are identical before).
  dcmpc::AnkleController ankle2(ankle_params());
  WalkingSimulation nominal(RobotParameters{}, GaitParameters{}, {}, LoopSettings{}, ankle2);
  nominal.run();
  const std::vector<double> ex = channel(sim.log(), "dcm_error_x"), ex0 = channel(nominal.log(), "dcm_error_x");
  const std::vector<double> ey = channel(sim.log(), "dcm_error_y"), ey0 = channel(nominal.log(), "dcm_error_y");
  const double m = RobotParameters{}.mass, w = RobotParameters{}.omega();
  const size_t f0 = static_cast<size_t>(first);
  EXPECT_EQ(ex[f0 - 1], ex0[f0 - 1]);
  EXPECT_NEAR(ex[f0] - ex0[f0], F / m * kTick * (1.0 / w + 1.5 * kTick), 1e-12);
  EXPECT_NEAR(ey[f0] - ey0[f0], -40.0 / m * kTick * (1.0 / w + 1.5 * kTick), 1e-12);
}

TEST(WalkingLoop, PushLaterInTheStepAndAcrossAPhaseChange) {
  dcmpc::AnkleController ankle(ankle_params());
  // Starts 0.68 s into step 4 (phase 5, starts at 3.5 s) and lasts into phase 6.
  WalkingSimulation sim(RobotParameters{}, GaitParameters{}, {push(50.0, 0.0, 4, 0.68, 0.05)}, LoopSettings{}, ankle);
  const SimulationSummary& s = sim.run();
  EXPECT_NEAR(s.push_start_time, 3.5 + 0.68, 1e-9);
  EXPECT_NEAR(s.applied_impulse.x(), 51 * kTick * 50.0, 1e-9);
  const std::vector<double> fx = channel(sim.log(), "push_force_x"), phase = channel(sim.log(), "phase");
  int in5 = 0, in6 = 0;
  for (size_t k = 0; k < fx.size(); ++k)
    if (fx[k] != 0.0) (phase[k] == 5 ? in5 : in6) += 1;
  EXPECT_EQ(in5, 20);
  EXPECT_EQ(in6, 31);
}

TEST(WalkingLoop, ProfilePushAppliesTheInterpolatedForce) {
  dcmpc::AnkleController ankle(ankle_params());
  PushParameters p;
  p.step = 2;
  p.time_in_phase = 0.1;
  p.profile_time = {0.0, 0.02, 0.04};
  p.profile_fx = {0.0, 100.0, 0.0};
  p.profile_fy = {10.0, -50.0, 10.0};
  WalkingSimulation sim(RobotParameters{}, GaitParameters{}, {p}, LoopSettings{}, ankle);
  const SimulationSummary& s = sim.run();
  EXPECT_TRUE(s.recovered());
  const std::vector<double> fx = channel(sim.log(), "push_force_x"), fy = channel(sim.log(), "push_force_y");
  const std::vector<double> t = channel(sim.log(), "t");
  EXPECT_NEAR(s.push_start_time, 2.2, 1e-9);
  auto interp = [](const std::vector<double>& tt, const std::vector<double>& ff, double x) {
    for (size_t i = 1; i < tt.size(); ++i)
      if (x <= tt[i] + 1e-12) return ff[i - 1] + (x - tt[i - 1]) / (tt[i] - tt[i - 1]) * (ff[i] - ff[i - 1]);
    return 0.0;
  };
  double impulse_x = 0.0;
  int active = 0;
  for (size_t k = 0; k < t.size(); ++k) {
    const double elapsed = t[k] - 2.2;
    if (elapsed < -1e-9 || elapsed > 0.04 + 1e-9) {
      EXPECT_EQ(fx[k], 0.0) << "t=" << t[k];
      EXPECT_EQ(fy[k], 0.0) << "t=" << t[k];
      continue;
    }
    ++active;
    EXPECT_NEAR(fx[k], interp(p.profile_time, p.profile_fx, elapsed), 1e-6) << "t=" << t[k];
    EXPECT_NEAR(fy[k], interp(p.profile_time, p.profile_fy, elapsed), 1e-6) << "t=" << t[k];
    impulse_x += fx[k] * kTick;
  }
  EXPECT_EQ(active, 41);  // samples at 0, 1, ..., 40 ms
  EXPECT_NEAR(impulse_x, 2.0, 1e-6);  // triangle 100 N x 40 ms / 2
  EXPECT_NEAR(s.applied_impulse.x(), 2.0, 1e-6);
  // The applied y impulse is the tick sum of the interpolated fy samples at 0, 1, ..., 40 ms.
  double impulse_y = 0.0;
  for (int k = 0; k <= 40; ++k) impulse_y += kTick * interp(p.profile_time, p.profile_fy, k * kTick);
  EXPECT_NEAR(s.applied_impulse.y(), impulse_y, 1e-9);
  EXPECT_LT(impulse_y, -0.5);  // mostly negative
}

TEST(WalkingLoop, TranslationInvariance) {
  const Vec2 origin(1.0, 0.5);
  GaitParameters shifted;
  shifted.origin = origin;
  const std::vector<PushParameters> pushes = {push(80.0, 60.0, 3, 0.2, 0.05)};
  dcmpc::AnkleController a1(ankle_params()), a2(ankle_params());
  WalkingSimulation base(RobotParameters{}, GaitParameters{}, pushes, LoopSettings{}, a1);
  WalkingSimulation moved(RobotParameters{}, shifted, pushes, LoopSettings{}, a2);
  const SimulationSummary& sb = base.run();
  const SimulationSummary& sm = moved.run();
  EXPECT_TRUE(sb.recovered());
  EXPECT_TRUE(sm.recovered());
  ASSERT_EQ(base.log().rows(), moved.log().rows());
  EXPECT_NEAR(sb.max_dcm_error, sm.max_dcm_error, 1e-9);
  const std::vector<double> ebx = channel(base.log(), "dcm_error_x"), emx = channel(moved.log(), "dcm_error_x");
  const std::vector<double> eby = channel(base.log(), "dcm_error_y"), emy = channel(moved.log(), "dcm_error_y");
  const std::vector<double> cbx = channel(base.log(), "com_x"), cmx = channel(moved.log(), "com_x");
  const std::vector<double> cby = channel(base.log(), "com_y"), cmy = channel(moved.log(), "com_y");
  const std::vector<double> rbx = channel(base.log(), "com_ref_x"), rmx = channel(moved.log(), "com_ref_x");
  const std::vector<double> zbx = channel(base.log(), "zmp_x"), zmx = channel(moved.log(), "zmp_x");
  double worst_err = 0.0, worst_com = 0.0, worst_other = 0.0;
  for (size_t k = 0; k < ebx.size(); ++k) {
    worst_err = std::max({worst_err, std::abs(ebx[k] - emx[k]), std::abs(eby[k] - emy[k])});
    worst_com = std::max({worst_com, std::abs(cmx[k] - cbx[k] - origin.x()), std::abs(cmy[k] - cby[k] - origin.y())});
    worst_other = std::max({worst_other, std::abs(rmx[k] - rbx[k] - origin.x()), std::abs(zmx[k] - zbx[k] - origin.x())});
  }
  std::cout << "[ translation ] max |d xi_err| " << worst_err << " m, max |d com - origin| " << worst_com << " m\n";
  EXPECT_LT(worst_err, 1e-9);
  EXPECT_LT(worst_com, 1e-9);
  EXPECT_LT(worst_other, 1e-9);
}

// ------------------------------------------------------------------------------------------------
// Validation

template <typename F>
void expect_invalid(F make, const std::string& field) {
  try {
    make();
    ADD_FAILURE() << "no exception, expected one naming " << field;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << "message '" << e.what() << "' should name " << field;
  } catch (const std::exception& e) {
    ADD_FAILURE() << "wrong exception type for " << field << ": " << e.what();
  }
}

TEST(WalkingLoop, InvalidParametersThrowNamingTheField) {
  dcmpc::AnkleController ankle(ankle_params());
  auto make = [&](RobotParameters r, GaitParameters g, std::vector<PushParameters> p, LoopSettings l) {
    return [=, &ankle]() { WalkingSimulation sim(r, g, p, l, ankle); };
  };
  const RobotParameters R{};
  const GaitParameters G{};
  const LoopSettings L{};
  {
    RobotParameters r;
    r.mass = 0.0;
    expect_invalid(make(r, G, {}, L), "robot.mass");
    r = RobotParameters{};
    r.com_height = kNaN;
    expect_invalid(make(r, G, {}, L), "robot.com_height");
    r = RobotParameters{};
    r.foot_length = -0.1;
    expect_invalid(make(r, G, {}, L), "robot.foot_length");
    r = RobotParameters{};
    r.torso.accel_max[1] = -1.0;
    expect_invalid(make(r, G, {}, L), "robot.torso.accel_max");
  }
  {
    GaitParameters g;
    g.number_of_steps = 1;
    expect_invalid(make(R, g, {}, L), "gait.number_of_steps");
    g = GaitParameters{};
    g.step_duration = kNaN;
    expect_invalid(make(R, g, {}, L), "gait.step_duration");
  }
  // Pushes.
  expect_invalid(make(R, G, {push(100, 0, 9)}, L), "push.step");   // the default walk has steps 0..8
  expect_invalid(make(R, G, {push(100, 0, -1)}, L), "push.step");
  expect_invalid(make(R, G, {push(100, 0, 2, -0.1)}, L), "push.time");
  expect_invalid(make(R, G, {push(100, 0, 2, 0.7)}, L), "push.time");  // beyond the step
  expect_invalid(make(R, G, {push(100, 0, 2, 0.0, kNaN)}, L), "push.duration");
  expect_invalid(make(R, G, {push(100, 0, 2, 0.0, -0.01)}, L), "push.duration");
  expect_invalid(make(R, G, {push(kNaN, 0, 2)}, L), "push.force");
  {
    PushParameters p;
    p.profile_time = {0.0, 0.01};
    p.profile_fx = {1.0};
    p.profile_fy = {1.0, 2.0};
    expect_invalid(make(R, G, {p}, L), "push.profile");
    p.profile_fx = {1.0, 2.0};
    p.profile_time = {0.02, 0.01};
    expect_invalid(make(R, G, {p}, L), "push.profile");
  }
  // A valid push in the second of two pushes is still checked.
  expect_invalid(make(R, G, {push(10, 0, 1), push(10, 0, 2, 0.0, kNaN)}, L), "push.duration");
  // Loop settings.
  {
    LoopSettings l;
    l.tick = 0.0;
    expect_invalid(make(R, G, {}, l), "simulation.tick");
    l = LoopSettings{};
    l.tick = kNaN;
    expect_invalid(make(R, G, {}, l), "simulation.tick");
    l = LoopSettings{};
    l.control_period = 0.0015;
    expect_invalid(make(R, G, {}, l), "simulation.control_period");
    l = LoopSettings{};
    l.control_period = 0.0005;
    expect_invalid(make(R, G, {}, l), "simulation.control_period");
    l = LoopSettings{};
    l.horizon_stage_time = 0.5;
    expect_invalid(make(R, G, {}, l), "simulation.horizon_stage_time");
    l = LoopSettings{};
    l.preview_time = 0.0;
    expect_invalid(make(R, G, {}, l), "simulation.preview_time");
    l = LoopSettings{};
    l.integrator_scale = 2.0;
    expect_invalid(make(R, G, {}, l), "simulation.integrator_scale");
    l = LoopSettings{};
    l.integrator_scale = -0.5;
    expect_invalid(make(R, G, {}, l), "simulation.integrator_scale");
    l = LoopSettings{};
    l.fall_dcm_error = 0.0;
    expect_invalid(make(R, G, {}, l), "simulation.fall_dcm_error");
    l = LoopSettings{};
    l.preview_error_weight = 0.0;
    expect_invalid(make(R, G, {}, l), "error_weight");
    l = LoopSettings{};
    l.preview_jerk_weight = kNaN;
    expect_invalid(make(R, G, {}, l), "jerk_weight");
  }
  EXPECT_NO_THROW(make(R, G, {push(100, 0, 8, 0.69)}, L)());  // the last step, late in it
}

// ------------------------------------------------------------------------------------------------
// The log

TEST(WalkingLoop, LogHasOneFiniteRowPerTick) {
  dcmpc::AnkleController ankle(ankle_params());
  WalkingSimulation sim(RobotParameters{}, GaitParameters{}, {push(100.0, 30.0)}, LoopSettings{}, ankle);
  const SimulationSummary& s = sim.run();
  const dcmpc::SignalLog& log = sim.log();
  EXPECT_EQ(log.rows(), s.ticks);
  EXPECT_EQ(log.rows(), 7700);
  EXPECT_EQ(log.dropped_rows(), 0);
  EXPECT_EQ(log.channel_count(), static_cast<int>(log.channels().size()));
  for (long k = 0; k < log.rows(); ++k)
    for (int c = 0; c < log.channel_count(); ++c)
      ASSERT_TRUE(std::isfinite(log.data()[k * log.channel_count() + c])) << log.channels()[static_cast<size_t>(c)] << " row " << k;
  // Rows are consecutive ticks.
  const std::vector<double> t = channel(log, "t");
  for (size_t k = 0; k < t.size(); ++k) ASSERT_NEAR(t[k], static_cast<double>(k) * kTick, 1e-9) << k;
  // Consistency between channels: xi_err = xi - xi_ref, phase/step numbering.
  const std::vector<double> e = channel(log, "dcm_error_x"), xi = channel(log, "dcm_x"), xr = channel(log, "dcm_ref_x");
  const std::vector<double> phase = channel(log, "phase"), step = channel(log, "step");
  for (size_t k = 0; k < e.size(); ++k) {
    ASSERT_NEAR(e[k], xi[k] - xr[k], 1e-12) << k;
    ASSERT_EQ(step[k], phase[k] - 1.0) << k;
  }
  EXPECT_EQ(phase.front(), 0.0);
  EXPECT_EQ(phase.back(), 10.0);
  // Running again gives the same log (run() resets).
  const std::vector<double> first = channel(log, "com_x");
  sim.run();
  EXPECT_EQ(channel(sim.log(), "com_x"), first);
  EXPECT_EQ(sim.summary().phase_start_times.size(), 11u);
}

// A log row describes one instant t: the logged DCM is the DCM of the logged COM state
// (xi = x + x'/omega), and the COM row of tick k + 1 follows from row k by one exact LIPM step
// with the logged CMP.
TEST(WalkingLoop, LogRowIsOneInstant) {
  dcmpc::AnkleController ankle(ankle_params());
  WalkingSimulation sim(RobotParameters{}, GaitParameters{}, {}, LoopSettings{}, ankle);
  sim.run();
  const double w = RobotParameters{}.omega();
  const std::vector<double> xi = channel(sim.log(), "dcm_x"), x = channel(sim.log(), "com_x"),
                            v = channel(sim.log(), "com_velocity_x");
  double worst = 0.0;
  size_t at = 0;
  for (size_t k = 0; k < xi.size(); ++k) {
    const double d = std::abs(xi[k] - (x[k] + v[k] / w));
    if (d > worst) {
      worst = d;
      at = k;
    }
  }
  std::cout << "[ log ] max |dcm_x - (com_x + com_velocity_x/omega)| = " << worst << " m at row " << at << "\n";
  EXPECT_LT(worst, 1e-12) << "the COM channels are not from the same tick as the DCM channels";
  // Row k + 1 = one exact LIPM step from row k under the CMP of row k (no push in this walk).
  const std::vector<double> cmp = channel(sim.log(), "cmp_x");
  double worst_step = 0.0;
  for (size_t k = 0; k + 1 < x.size(); ++k) {
    const dcmpc::AxisState next = dcmpc::propagate_lipm({x[k], v[k]}, cmp[k], w, kTick);
    worst_step = std::max(worst_step, std::abs(next.position - x[k + 1]));
  }
  std::cout << "[ log ] max |com_x[k+1] - lipm(com[k], cmp[k])| = " << worst_step << " m\n";
  EXPECT_LT(worst_step, 1e-12);
  // The first row is the initial state: the robot at rest over the origin.
  EXPECT_EQ(x.front(), 0.0);
  EXPECT_EQ(v.front(), 0.0);
}

// disturbance.hpp: "A rectangular push lasts floor(duration/tick) + 1 ticks as in the released
// code" (counter 0 .. duration/tick).
TEST(WalkingLoop, RectangularPushTickCount) {
  for (const auto& c : std::vector<std::pair<double, int>>{{0.05, 51}, {0.0105, 11}, {0.001, 2}, {0.0999, 100}}) {
    dcmpc::AnkleController ankle(ankle_params());
    WalkingSimulation sim(RobotParameters{}, GaitParameters{}, {push(30.0, 0.0, 1, 0.3, c.first)}, LoopSettings{}, ankle);
    const SimulationSummary& s = sim.run();
    int pushed = 0;
    for (double f : channel(sim.log(), "push_force_x")) pushed += f != 0.0;
    EXPECT_EQ(pushed, c.second) << "duration " << c.first;
    EXPECT_NEAR(s.applied_impulse.x(), 30.0 * kTick * c.second, 1e-9) << "duration " << c.first;
  }
}

// The same formula for duration 0 gives one tick (the released code's counter 0 <= 0/dt); the
// implementation applies nothing. One of the two (header or code) is wrong.
TEST(WalkingLoop, ZeroDurationOrZeroForcePushIsNoPush) {
  dcmpc::AnkleController ankle(ankle_params());
  for (const auto& p : {push(30.0, 0.0, 1, 0.3, 0.0), push(0.0, 0.0, 1, 0.3, 0.05)}) {
    WalkingSimulation sim(RobotParameters{}, GaitParameters{}, {p}, LoopSettings{}, ankle);
    const SimulationSummary& s = sim.run();
    int pushed = 0;
    for (double f : channel(sim.log(), "push_force_x")) pushed += f != 0.0;
    EXPECT_EQ(pushed, 0) << "disturbance.hpp: duration 0 or zero force is no push";
    EXPECT_EQ(s.applied_impulse.x(), 0.0);
    EXPECT_LT(s.push_start_time, 0.0) << "a push that is no push never starts";
  }
}

TEST(WalkingLoop, FallThresholdIsRespected) {
  dcmpc::NoReactionController none;
  LoopSettings l;
  l.fall_dcm_error = 0.2;
  WalkingSimulation sim(RobotParameters{}, GaitParameters{}, {push(100.0, 0.0)}, l, none);
  const SimulationSummary& s = sim.run();
  ASSERT_TRUE(s.fell);
  const std::vector<double> ex = channel(sim.log(), "dcm_error_x"), ey = channel(sim.log(), "dcm_error_y");
  // Every tick before the last stayed below the threshold; the last one crossed it.
  for (size_t k = 0; k + 1 < ex.size(); ++k) ASSERT_LE(std::hypot(ex[k], ey[k]), 0.2) << k;
  EXPECT_GT(std::hypot(ex.back(), ey.back()), 0.2);
}

}  // namespace
