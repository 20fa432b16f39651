// Controllers (include/dcmpc/controllers/): the interface contract, "none" and "ankle".
#include "dcmpc/controllers/ankle.hpp"
#include "dcmpc/controllers/controller.hpp"
#include "dcmpc/controllers/no_reaction.hpp"
#include "dcmpc/model/lipfm.hpp"
#include "dcmpc/model/robot.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>

namespace {

using dcmpc::AnkleController;
using dcmpc::AnkleLaw;
using dcmpc::AnkleParameters;
using dcmpc::ControllerInput;
using dcmpc::ControllerOutput;
using dcmpc::Status;
using dcmpc::Vec2;

const double kOmega = dcmpc::RobotParameters{}.omega();
const double kNaN = std::numeric_limits<double>::quiet_NaN();
const double kInf = std::numeric_limits<double>::infinity();

// A valid single-support input: phase 3 of the default walk, 0.2 s into the step.
ControllerInput single_support(const Vec2& err) {
  ControllerInput in;
  in.time = 2.3;
  in.phase = 3;
  in.phase_count = 11;
  in.double_support = false;
  in.step_adjustable = true;
  in.time_in_phase = 0.2;
  in.step_duration_ref = 0.7;
  in.dcm_error = err;
  in.dcm = Vec2(0.25, -0.08) + err;
  in.dcm_ref = Vec2(0.25, -0.08);
  in.support_foot = Vec2(0.225, -0.11);
  in.next_foothold = Vec2(0.375, 0.11);
  in.zmp_offset_min = Vec2(-0.09, -0.065);
  in.zmp_offset_max = Vec2(0.09, 0.065);
  in.control_period = 0.001;
  return in;
}

AnkleParameters deadbeat() {
  AnkleParameters p;
  p.omega = kOmega;
  return p;
}

bool all_finite(const ControllerOutput& o) {
  auto f = [](const Vec2& v) { return std::isfinite(v.x()) && std::isfinite(v.y()); };
  return f(o.zmp_offset) && f(o.hip_acceleration) && f(o.step_position_change) && std::isfinite(o.step_time_change) &&
         f(o.dcm_offset_change) && f(o.unsaturated_zmp_offset) && std::isfinite(o.planned_step_duration) && std::isfinite(o.step_time_factor);
}

bool all_zero_command(const ControllerOutput& o) {
  return o.zmp_offset.isZero(0) && o.hip_acceleration.isZero(0) && o.step_position_change.isZero(0) &&
         o.step_time_change == 0.0 && o.dcm_offset_change.isZero(0);
}

ControllerOutput garbage_output() {
  ControllerOutput o;
  o.zmp_offset = Vec2(7, 7);
  o.hip_acceleration = Vec2(kNaN, 3);
  o.step_position_change = Vec2(1, -1);
  o.step_time_change = -0.5;
  o.dcm_offset_change = Vec2(2, 2);
  o.status = Status::kQpFailure;
  return o;
}

TEST(Controllers, ComputeIsNoexcept) {
  AnkleController ankle(deadbeat());
  dcmpc::NoReactionController none;
  ControllerInput in;
  ControllerOutput out;
  static_assert(noexcept(ankle.compute(in, out)), "compute must be noexcept");
  static_assert(noexcept(none.compute(in, out)), "compute must be noexcept");
  EXPECT_STREQ(ankle.name(), "ankle");
  EXPECT_STREQ(none.name(), "none");
  EXPECT_EQ(ankle.horizon_length(), 0);
}

TEST(Controllers, StatusNames) {
  EXPECT_STREQ(dcmpc::to_string(Status::kOk), "ok");
  EXPECT_STREQ(dcmpc::to_string(Status::kIterationCap), "iteration_cap");
  EXPECT_STREQ(dcmpc::to_string(Status::kQpFailure), "qp_failure");
  EXPECT_STREQ(dcmpc::to_string(Status::kInvalidInput), "invalid_input");
}

TEST(AnkleController, DeadbeatLawUnsaturated) {
  AnkleController ankle(deadbeat());
  const Vec2 err(0.004, -0.003);
  const ControllerInput in = single_support(err);
  ControllerOutput out = garbage_output();
  ASSERT_EQ(ankle.compute(in, out), Status::kOk);
  EXPECT_EQ(out.status, Status::kOk);
  const double dt = in.step_duration_ref - in.time_in_phase;  // 0.5 s left
  const double e = std::exp(kOmega * dt);
  EXPECT_NEAR(out.zmp_offset.x(), err.x() * e / (e - 1.0), 1e-15);
  EXPECT_NEAR(out.zmp_offset.y(), err.y() * e / (e - 1.0), 1e-15);
  // Nothing else is commanded.
  EXPECT_TRUE(out.hip_acceleration.isZero(0));
  EXPECT_TRUE(out.step_position_change.isZero(0));
  EXPECT_EQ(out.step_time_change, 0.0);
  EXPECT_TRUE(out.dcm_offset_change.isZero(0));
  // With that control ZMP held constant, the DCM error is zero at the end of the step:
  // in one closed-form evaluation ...
  for (int a = 0; a < 2; ++a) EXPECT_NEAR(dcmpc::propagate_dcm(err[a], out.zmp_offset[a], kOmega, dt), 0.0, 1e-15);
  // ... and tick by tick on the LIPM (error dynamics = COM dynamics relative to the reference).
  dcmpc::AxisState s{err.x(), 0.0};  // xi_err = x (zero velocity), CMP offset p_c
  for (int k = 0; k < 500; ++k) s = dcmpc::propagate_lipm(s, out.zmp_offset.x(), kOmega, 0.001);
  EXPECT_NEAR(dcmpc::dcm(s, kOmega), 0.0, 1e-12);
  // A positive error moves the control ZMP forward (in the direction of the error), by more
  // than the error itself.
  EXPECT_GT(out.zmp_offset.x(), err.x());
  EXPECT_LT(out.zmp_offset.y(), err.y());
}

TEST(AnkleController, DeadbeatRemainingTimeFloor) {
  AnkleController ankle(deadbeat());
  ControllerInput in = single_support(Vec2(0.001, 0.0005));
  ControllerOutput out;
  in.time_in_phase = 0.69;  // 10 ms left < min_remaining_time (25 ms)
  ankle.compute(in, out);
  const double e = std::exp(kOmega * 0.025);
  EXPECT_NEAR(out.zmp_offset.x(), 0.001 * e / (e - 1.0), 1e-12);
  // Past the planned end (a lengthened step) the floor still applies.
  in.time_in_phase = 0.9;
  ControllerOutput late;
  ankle.compute(in, late);
  EXPECT_NEAR(late.zmp_offset.x(), out.zmp_offset.x(), 1e-15);
  // A different floor changes it.
  AnkleParameters p = deadbeat();
  p.min_remaining_time = 0.1;
  AnkleController slow(p);
  ControllerOutput o2;
  slow.compute(in, o2);
  const double e2 = std::exp(kOmega * 0.1);
  EXPECT_NEAR(o2.zmp_offset.x(), 0.001 * e2 / (e2 - 1.0), 1e-12);
}

TEST(AnkleController, SaturatesToTheSupportRegion) {
  AnkleController ankle(deadbeat());
  ControllerInput in = single_support(Vec2(0.2, -0.3));
  in.zmp_offset_min = Vec2(-0.05, -0.04);
  in.zmp_offset_max = Vec2(0.07, 0.02);
  ControllerOutput out;
  ASSERT_EQ(ankle.compute(in, out), Status::kOk);
  EXPECT_DOUBLE_EQ(out.zmp_offset.x(), 0.07);
  EXPECT_DOUBLE_EQ(out.zmp_offset.y(), -0.04);
  // The unsaturated value is reported in unsaturated_zmp_offset.
  const double e = std::exp(kOmega * 0.5);
  EXPECT_NEAR(out.unsaturated_zmp_offset.x(), 0.2 * e / (e - 1.0), 1e-12);
  EXPECT_NEAR(out.unsaturated_zmp_offset.y(), -0.3 * e / (e - 1.0), 1e-12);
  // Opposite signs saturate at the other corner.
  in.dcm_error = Vec2(-0.2, 0.3);
  ankle.compute(in, out);
  EXPECT_DOUBLE_EQ(out.zmp_offset.x(), -0.05);
  EXPECT_DOUBLE_EQ(out.zmp_offset.y(), 0.02);
  // Point foot: the region is a point, the command is zero.
  in.zmp_offset_min = in.zmp_offset_max = Vec2::Zero();
  ankle.compute(in, out);
  EXPECT_TRUE(out.zmp_offset.isZero(0));
  EXPECT_EQ(out.status, Status::kOk);
}

TEST(AnkleController, ProportionalLaw) {
  AnkleParameters p;
  p.law = AnkleLaw::kProportional;
  p.gain = 2.5;
  p.omega = kOmega;
  AnkleController ankle(p);
  ControllerInput in = single_support(Vec2(0.01, -0.02));
  ControllerOutput out;
  ASSERT_EQ(ankle.compute(in, out), Status::kOk);
  EXPECT_NEAR(out.zmp_offset.x(), 0.025, 1e-15);
  EXPECT_NEAR(out.zmp_offset.y(), -0.05, 1e-15);
  // Independent of the time in the step.
  in.time_in_phase = 0.6;
  ControllerOutput later;
  ankle.compute(in, later);
  EXPECT_EQ(later.zmp_offset, out.zmp_offset);
  // ... and saturated.
  in.dcm_error = Vec2(0.1, 0.1);
  ankle.compute(in, out);
  EXPECT_DOUBLE_EQ(out.zmp_offset.x(), 0.09);
  EXPECT_DOUBLE_EQ(out.zmp_offset.y(), 0.065);
  EXPECT_EQ(dcmpc::ankle_zmp_offset(p, in), Vec2(0.25, 0.25));
}

TEST(AnkleController, InvalidInputGivesFiniteZeroCommand) {
  AnkleController ankle(deadbeat());
  dcmpc::NoReactionController none;
  dcmpc::Controller* controllers[] = {&ankle, &none};
  ControllerInput in = single_support(Vec2(kNaN, 0.01));
  for (dcmpc::Controller* c : controllers) {
    ControllerOutput out = garbage_output();
    EXPECT_EQ(c->compute(in, out), Status::kInvalidInput) << c->name();
    EXPECT_EQ(out.status, Status::kInvalidInput) << c->name();
    EXPECT_TRUE(all_finite(out)) << c->name();
    EXPECT_TRUE(all_zero_command(out)) << c->name();
  }
  // Infinite time, inverted support region: same.
  ControllerInput inf = single_support(Vec2(0.01, 0.0));
  inf.time_in_phase = kInf;
  ControllerOutput out = garbage_output();
  EXPECT_EQ(ankle.compute(inf, out), Status::kInvalidInput);
  EXPECT_TRUE(all_zero_command(out));
  ControllerInput inv = single_support(Vec2(0.01, 0.0));
  inv.zmp_offset_min = Vec2(0.1, 0.0);
  EXPECT_EQ(ankle.compute(inv, out), Status::kInvalidInput);
  EXPECT_TRUE(all_zero_command(out));
}

TEST(NoReactionController, ReturnsZeros) {
  dcmpc::NoReactionController none;
  ControllerOutput out = garbage_output();
  ASSERT_EQ(none.compute(single_support(Vec2(0.3, -0.2)), out), Status::kOk);
  EXPECT_EQ(out.status, Status::kOk);
  EXPECT_TRUE(all_zero_command(out));
  EXPECT_TRUE(all_finite(out));
  EXPECT_EQ(out.sqp_iterations, 0);
  EXPECT_EQ(out.qp_iterations, 0);
}

TEST(AnkleController, ConstructorValidatesParameters) {
  auto bad = [](auto modify, const char* field) {
    AnkleParameters p = deadbeat();
    modify(p);
    try {
      AnkleController c(p);
      ADD_FAILURE() << "no exception for " << field;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  bad([](AnkleParameters& p) { p.gain = -1.0; }, "gain");
  bad([](AnkleParameters& p) { p.gain = 101.0; }, "gain");
  bad([](AnkleParameters& p) { p.gain = kNaN; }, "gain");
  bad([](AnkleParameters& p) { p.min_remaining_time = 0.0; }, "min_remaining_time");
  bad([](AnkleParameters& p) { p.min_remaining_time = 2.0; }, "min_remaining_time");
  bad([](AnkleParameters& p) { p.omega = 0.0; }, "omega");
  bad([](AnkleParameters& p) { p.omega = kNaN; }, "omega");
  EXPECT_NO_THROW(AnkleController{deadbeat()});
}

// ------------------------------------------------------------------------------------------------
// input_is_valid

// Note: `HorizonReference h;` leaves the Vec2 arrays uninitialised (std::array<Vec2, N>{} value-
// initialises Eigen vectors, whose default constructor does not zero them), so fill it.
dcmpc::HorizonReference zero_horizon(int length) {
  dcmpc::HorizonReference h;
  h.length = length;
  for (int j = 0; j < dcmpc::kMaxHorizon; ++j) {
    const size_t i = static_cast<size_t>(j);
    h.dcm[i] = Vec2::Zero();
    h.foothold[i] = Vec2::Zero();
    h.phase[i] = 0;
    h.time_in_phase[i] = 0.0;
    h.step_duration[i] = 0.7;
  }
  return h;
}

TEST(InputIsValid, AcceptsValidInputs) {
  EXPECT_TRUE(dcmpc::input_is_valid(single_support(Vec2(0.01, 0.0))));
  ControllerInput in = single_support(Vec2::Zero());
  in.time_in_phase = 0.0;
  EXPECT_TRUE(dcmpc::input_is_valid(in));
  in.time_in_phase = 1.5;  // a lengthened step is fine
  EXPECT_TRUE(dcmpc::input_is_valid(in));
  dcmpc::HorizonReference h = zero_horizon(20);
  in.horizon = &h;
  EXPECT_TRUE(dcmpc::input_is_valid(in));
  // Non-finite values beyond the valid stages are ignored.
  h.dcm[25] = Vec2(kNaN, kNaN);
  EXPECT_TRUE(dcmpc::input_is_valid(in));
}

TEST(InputIsValid, RejectsNonFiniteFields) {
  struct Field {
    const char* name;
    void (*spoil)(ControllerInput&, double);
  };
  const Field fields[] = {
      {"time", [](ControllerInput& i, double v) { i.time = v; }},
      {"time_in_phase", [](ControllerInput& i, double v) { i.time_in_phase = v; }},
      {"step_duration_ref", [](ControllerInput& i, double v) { i.step_duration_ref = v; }},
      {"control_period", [](ControllerInput& i, double v) { i.control_period = v; }},
      {"dcm_error.x", [](ControllerInput& i, double v) { i.dcm_error.x() = v; }},
      {"dcm_error.y", [](ControllerInput& i, double v) { i.dcm_error.y() = v; }},
      {"dcm", [](ControllerInput& i, double v) { i.dcm.y() = v; }},
      {"dcm_ref", [](ControllerInput& i, double v) { i.dcm_ref.x() = v; }},
      {"support_foot", [](ControllerInput& i, double v) { i.support_foot.x() = v; }},
      {"next_foothold", [](ControllerInput& i, double v) { i.next_foothold.y() = v; }},
      {"zmp_offset_min", [](ControllerInput& i, double v) { i.zmp_offset_min.x() = v; }},
      {"zmp_offset_max", [](ControllerInput& i, double v) { i.zmp_offset_max.y() = v; }},
      {"torso_angle", [](ControllerInput& i, double v) { i.torso_angle.x() = v; }},
      {"torso_velocity", [](ControllerInput& i, double v) { i.torso_velocity.y() = v; }},
      {"previous_step_position_change",
       [](ControllerInput& i, double v) { i.previous_step_position_change.x() = v; }},
      {"previous_step_time_change", [](ControllerInput& i, double v) { i.previous_step_time_change = v; }},
  };
  for (const Field& f : fields) {
    for (double v : {kNaN, kInf, -kInf}) {
      ControllerInput in = single_support(Vec2(0.01, 0.0));
      f.spoil(in, v);
      EXPECT_FALSE(dcmpc::input_is_valid(in)) << f.name << " = " << v;
    }
  }
}

TEST(InputIsValid, RejectsInconsistentValues) {
  ControllerInput in = single_support(Vec2::Zero());
  in.time_in_phase = -0.001;
  EXPECT_FALSE(dcmpc::input_is_valid(in));
  in = single_support(Vec2::Zero());
  in.step_duration_ref = 0.0;
  EXPECT_FALSE(dcmpc::input_is_valid(in));
  in = single_support(Vec2::Zero());
  in.control_period = 0.0;
  EXPECT_FALSE(dcmpc::input_is_valid(in));
  in = single_support(Vec2::Zero());
  in.zmp_offset_min.y() = in.zmp_offset_max.y() + 1e-6;
  EXPECT_FALSE(dcmpc::input_is_valid(in));
}

TEST(InputIsValid, RejectsFiniteValuesOutsideTheirRange) {
  namespace r = dcmpc::input_range;
  struct Case {
    const char* name;
    void (*spoil)(ControllerInput&);
  };
  const Case cases[] = {
      {"time", [](ControllerInput& i) { i.time = 2 * r::kMaxTime; }},
      {"time_in_phase", [](ControllerInput& i) { i.time_in_phase = r::kMaxTimeInStep + 1.0; }},
      {"step_duration_ref", [](ControllerInput& i) { i.step_duration_ref = r::kMaxStepDuration + 1.0; }},
      {"control_period", [](ControllerInput& i) { i.control_period = r::kMaxPeriod * 2.0; }},
      {"dcm", [](ControllerInput& i) { i.dcm.x() = 1e9; }},
      {"dcm_ref", [](ControllerInput& i) { i.dcm_ref.y() = -1e9; }},
      {"support_foot", [](ControllerInput& i) { i.support_foot.x() = 2 * r::kMaxPosition; }},
      {"next_foothold", [](ControllerInput& i) { i.next_foothold.y() = 2 * r::kMaxPosition; }},
      {"dcm_error", [](ControllerInput& i) { i.dcm_error.x() = r::kMaxDcmError + 1.0; }},
      {"zmp_offset_min", [](ControllerInput& i) { i.zmp_offset_min.x() = -r::kMaxRegion - 1.0; }},
      {"zmp_offset_max", [](ControllerInput& i) { i.zmp_offset_max.y() = r::kMaxRegion + 1.0; }},
      {"torso_angle", [](ControllerInput& i) { i.torso_angle[1] = 4.0; }},
      {"torso_velocity", [](ControllerInput& i) { i.torso_velocity[0] = 2 * r::kMaxRate; }},
      {"hip_accel_min", [](ControllerInput& i) { i.hip_accel_min[0] = -2 * r::kMaxAccel; }},
      {"hip_accel_max", [](ControllerInput& i) { i.hip_accel_max[1] = 2 * r::kMaxAccel; }},
      {"previous_step_position_change", [](ControllerInput& i) { i.previous_step_position_change.y() = 11.0; }},
      {"previous_step_time_change", [](ControllerInput& i) { i.previous_step_time_change = -11.0; }},
      {"step_position_change_min", [](ControllerInput& i) { i.step_position_change_min.y() = -11.0; }},
      {"step_position_change_max", [](ControllerInput& i) { i.step_position_change_max.x() = 11.0; }},
      {"phase_count", [](ControllerInput& i) { i.phase_count = -1; }},
  };
  for (const Case& c : cases) {
    ControllerInput in = single_support(Vec2(0.01, 0.0));
    ASSERT_TRUE(dcmpc::input_is_valid(in));
    c.spoil(in);
    EXPECT_FALSE(dcmpc::input_is_valid(in)) << c.name;
  }
  // the horizon's stage values have ranges too
  ControllerInput in = single_support(Vec2::Zero());
  dcmpc::HorizonReference h = zero_horizon(10);
  in.horizon = &h;
  ASSERT_TRUE(dcmpc::input_is_valid(in));
  h.step_duration[3] = r::kMaxStepDuration + 1.0;
  EXPECT_FALSE(dcmpc::input_is_valid(in));
  h = zero_horizon(10);
  h.time_in_phase[9] = -1e-3;
  EXPECT_FALSE(dcmpc::input_is_valid(in));
  h = zero_horizon(10);
  h.dcm[0].x() = 1e9;
  EXPECT_FALSE(dcmpc::input_is_valid(in));
  h = zero_horizon(10);
  h.phase[2] = -1;
  EXPECT_FALSE(dcmpc::input_is_valid(in));
  h = zero_horizon(10);
  h.stage_time = 0.0;
  EXPECT_FALSE(dcmpc::input_is_valid(in));
}

TEST(InputIsValid, RejectsBadHorizon) {
  ControllerInput in = single_support(Vec2::Zero());
  dcmpc::HorizonReference h = zero_horizon(0);
  in.horizon = &h;
  h.length = dcmpc::kMaxHorizon + 1;
  EXPECT_FALSE(dcmpc::input_is_valid(in));
  h.length = -1;
  EXPECT_FALSE(dcmpc::input_is_valid(in));
  h.length = 15;
  h.dcm[14] = Vec2(kNaN, 0.0);
  EXPECT_FALSE(dcmpc::input_is_valid(in));
  h.dcm[14] = Vec2::Zero();
  h.foothold[3] = Vec2(0.0, kInf);
  EXPECT_FALSE(dcmpc::input_is_valid(in));
  h.foothold[3] = Vec2::Zero();
  h.time_in_phase[0] = kNaN;
  EXPECT_FALSE(dcmpc::input_is_valid(in));
  h.time_in_phase[0] = 0.0;
  h.step_duration[7] = kInf;
  EXPECT_FALSE(dcmpc::input_is_valid(in));
  h.step_duration[7] = 0.7;
  EXPECT_TRUE(dcmpc::input_is_valid(in));
}

// controller.hpp: "True when every numeric field of the input is finite (and the time/phase
// fields make sense)". A negative phase or a phase beyond the walk does not make sense.
TEST(InputIsValid, RejectsPhaseOutsideTheWalk) {
  ControllerInput in = single_support(Vec2::Zero());
  in.phase = -1;
  EXPECT_FALSE(dcmpc::input_is_valid(in)) << "phase = -1";
  in.phase = in.phase_count;  // one past the last phase
  EXPECT_FALSE(dcmpc::input_is_valid(in)) << "phase = phase_count";
}

// ------------------------------------------------------------------------------------------------
// validate(input): which field, which rule, the value and the allowed range, one line.

TEST(ValidateInput, ValidInputIsOkWithEmptyMessage) {
  const dcmpc::InputCheck c = dcmpc::validate(single_support(Vec2(0.01, 0.0)));
  EXPECT_TRUE(c.ok());
  EXPECT_TRUE(static_cast<bool>(c));
  EXPECT_EQ(c.message(), "");
}

TEST(ValidateInput, EachRuleNamesFieldValueAndRange) {
  struct Case {
    const char* name;
    void (*spoil)(ControllerInput&);
    dcmpc::InputRule rule;
    const char* field;
    const char* message;
  };
  using R = dcmpc::InputRule;
  const Case cases[] = {
      {"dcm_error.x NaN", [](ControllerInput& i) { i.dcm_error.x() = kNaN; }, R::kRange, "dcm_error.x",
       "dcm_error.x: must be in [-100, 100] m, got nan"},
      {"dcm_error.y too large", [](ControllerInput& i) { i.dcm_error.y() = 150.0; }, R::kRange, "dcm_error.y",
       "dcm_error.y: must be in [-100, 100] m, got 150"},
      {"time_in_phase negative", [](ControllerInput& i) { i.time_in_phase = -0.001; }, R::kRange, "time_in_phase",
       "time_in_phase: must be in [0, 20] s, got -0.001"},
      {"step_duration_ref zero", [](ControllerInput& i) { i.step_duration_ref = 0.0; }, R::kOpenRange,
       "step_duration_ref", "step_duration_ref: must be in (0, 10] s, got 0"},
      {"control_period inf", [](ControllerInput& i) { i.control_period = kInf; }, R::kOpenRange, "control_period",
       "control_period: must be in (0, 1] s, got inf"},
      {"phase beyond the walk", [](ControllerInput& i) { i.phase = 11; }, R::kRange, "phase",
       "phase: must be in [0, 10], got 11"},
      {"phase_count negative", [](ControllerInput& i) { i.phase_count = -1; }, R::kRange, "phase_count",
       "phase_count: must be in [0, 2147483647], got -1"},
      {"support region inverted", [](ControllerInput& i) { i.zmp_offset_min.y() = 0.07; }, R::kOrder,
       "zmp_offset_min.y", "zmp_offset_min.y: must be <= zmp_offset_max.y = 0.065 m, got 0.07"},
      {"hip interval inverted",
       [](ControllerInput& i) {
         i.hip_accel_min[1] = 5.0;
         i.hip_accel_max[1] = 4.0;
       },
       R::kOrder, "hip_accel_min.pitch", "hip_accel_min.pitch: must be <= hip_accel_max.pitch = 4 rad/s^2, got 5"},
      {"delta u interval without the nominal foothold", [](ControllerInput& i) { i.step_position_change_min.y() = 0.05; },
       R::kRange, "step_position_change_min.y", "step_position_change_min.y: must be in [-10, 0] m, got 0.05"},
      {"delta u interval max below 0", [](ControllerInput& i) { i.step_position_change_max.x() = -0.01; }, R::kRange,
       "step_position_change_max.x", "step_position_change_max.x: must be in [0, 10] m, got -0.01"},
      {"torso roll beyond pi", [](ControllerInput& i) { i.torso_angle[0] = 4.0; }, R::kRange, "torso_angle.roll",
       "torso_angle.roll: must be in [-3.14159265359, 3.14159265359] rad, got 4"},
  };
  for (const Case& k : cases) {
    ControllerInput in = single_support(Vec2(0.01, 0.0));
    k.spoil(in);
    const dcmpc::InputCheck c = dcmpc::validate(in);
    EXPECT_EQ(c.rule, k.rule) << k.name;
    EXPECT_STREQ(c.field, k.field) << k.name;
    EXPECT_EQ(c.message(), k.message) << k.name;
    EXPECT_FALSE(dcmpc::input_is_valid(in)) << k.name;
  }
}

TEST(ValidateInput, HorizonStagesAreNamedWithTheirIndex) {
  ControllerInput in = single_support(Vec2::Zero());
  dcmpc::HorizonReference h = zero_horizon(10);
  in.horizon = &h;
  h.dcm[3].y() = kNaN;
  dcmpc::InputCheck c = dcmpc::validate(in);
  EXPECT_EQ(c.stage, 3);
  EXPECT_EQ(c.message(), "horizon.dcm[3].y: must be in [-10000000, 10000000] m, got nan");
  h = zero_horizon(10);
  h.step_duration[7] = 0.0;
  EXPECT_EQ(dcmpc::validate(in).message(), "horizon.step_duration[7]: must be in (0, 10] s, got 0");
  h = zero_horizon(10);
  h.phase[2] = -1;
  EXPECT_EQ(dcmpc::validate(in).message(), "horizon.phase[2]: must be in [0, 2147483647], got -1");
  h = zero_horizon(10);
  h.length = dcmpc::kMaxHorizon + 1;
  EXPECT_EQ(dcmpc::validate(in).message(), "horizon.length: must be in [0, 64], got 65");
}

TEST(ValidateInput, FormatTruncatesWithoutOverrunning) {
  ControllerInput in = single_support(Vec2::Zero());
  in.dcm_error.x() = kNaN;
  const dcmpc::InputCheck c = dcmpc::validate(in);
  char buf[12];
  std::fill(buf, buf + sizeof buf, 'z');
  const int n = c.format(buf, 8);
  EXPECT_EQ(n, static_cast<int>(c.message().size()));
  EXPECT_STREQ(buf, "dcm_err");
  EXPECT_EQ(buf[8], 'z');
}

// Every controller's compute() applies its validate_input(): invalid exactly when it is not ok().
TEST(ValidateInput, ComputeReportsInvalidInputExactlyWhenValidateInputFails) {
  dcmpc::AnkleController ankle(deadbeat());
  dcmpc::NoReactionController none;
  for (dcmpc::Controller* c : {static_cast<dcmpc::Controller*>(&ankle), static_cast<dcmpc::Controller*>(&none)}) {
    ControllerInput in = single_support(Vec2(0.01, 0.0));
    ControllerOutput out;
    EXPECT_TRUE(c->validate_input(in).ok());
    EXPECT_EQ(c->compute(in, out), Status::kOk) << c->name();
    in.torso_velocity[1] = kNaN;
    EXPECT_EQ(c->validate_input(in).message(), "torso_velocity.pitch: must be in [-1000, 1000] rad/s, got nan");
    EXPECT_EQ(c->compute(in, out), Status::kInvalidInput) << c->name();
  }
}

}  // namespace
