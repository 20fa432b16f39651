// Torso acceleration clamp (include/dcmpc/model/torso.hpp, released code ddthetaMaxMin.m).
#include "dcmpc/model/torso.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <random>

namespace {

using dcmpc::AccelInterval;
using dcmpc::kDegToRad;
using dcmpc::torso_accel_interval;

constexpr double kDt = 0.001;
const dcmpc::TorsoLimits kLimits{};
// Pitch axis (index 1) of the default limits: angle in [-30, 15] deg.
const double kQmin = kLimits.angle_min[1];
const double kQmax = kLimits.angle_max[1];
const double kVmax = kLimits.velocity_max[1];
const double kAmax = kLimits.accel_max[1];

AccelInterval pitch(double q, double v) { return torso_accel_interval(q, v, kQmin, kQmax, kVmax, kAmax, kDt); }

TEST(Torso, DefaultLimitsMatchReleasedCode) {
  EXPECT_NEAR(kLimits.angle_min[0], -40.0 * kDegToRad, 1e-15);
  EXPECT_NEAR(kLimits.angle_max[0], 40.0 * kDegToRad, 1e-15);
  EXPECT_NEAR(kLimits.angle_min[1], -30.0 * kDegToRad, 1e-15);
  EXPECT_NEAR(kLimits.angle_max[1], 15.0 * kDegToRad, 1e-15);
  EXPECT_NEAR(kLimits.velocity_max[0], 3.4906585, 1e-7);  // 200 deg/s
  EXPECT_NEAR(kLimits.accel_max[1], 17.4532925, 1e-7);    // 1000 deg/s^2
  EXPECT_DOUBLE_EQ(kLimits.return_kp, 6.0);
  EXPECT_DOUBLE_EQ(kLimits.return_kd, 4.0);
}

TEST(Torso, AtRestInTheMiddleTheAccelerationLimitBinds) {
  const AccelInterval iv = pitch(0.0, 0.0);
  EXPECT_DOUBLE_EQ(iv.hi, kAmax);
  EXPECT_DOUBLE_EQ(iv.lo, -kAmax);
}

TEST(Torso, VelocityLimit) {
  // 1 mrad/s below the velocity limit: one tick may add at most 1 mrad/s, i.e. 1 rad/s^2.
  const double v = kVmax - 1e-3;
  const AccelInterval iv = pitch(-0.3, v);  // far from the upper angle limit
  EXPECT_NEAR(iv.hi, (kVmax - v) / kDt, 1e-9);
  EXPECT_NEAR(iv.hi, 1.0, 1e-6);
  EXPECT_LE(v + iv.hi * kDt, kVmax + 1e-12);
  EXPECT_DOUBLE_EQ(iv.lo, -kAmax);
  // Mirror: negative velocity limit.
  const AccelInterval neg = pitch(0.1, -v);
  EXPECT_NEAR(neg.lo, -1.0, 1e-6);
  EXPECT_DOUBLE_EQ(neg.hi, kAmax);
}

TEST(Torso, BrakingDistanceLimit) {
  // 10 mrad below the upper angle limit with 0.59 rad/s: stopping needs v^2/(2 a) = 9.97 mrad,
  // so only (sqrt(2 a 0.01) - v)/dt = 0.82 rad/s^2 of further acceleration is allowed.
  const double q = kQmax - 0.01, v = 0.59;
  const AccelInterval iv = pitch(q, v);
  const double expected = (std::sqrt(2.0 * kAmax * 0.01) - v) / kDt;
  EXPECT_NEAR(iv.hi, expected, 1e-9);
  EXPECT_GT(iv.hi, 0.0);
  EXPECT_LT(iv.hi, 1.0);
  // Moving towards the lower limit instead: the braking limit is on lo.
  const double q2 = kQmin + 0.01;
  const AccelInterval iv2 = pitch(q2, -v);
  EXPECT_NEAR(iv2.lo, (-std::sqrt(2.0 * kAmax * 0.01) + v) / kDt, 1e-9);
  EXPECT_LT(iv2.lo, 0.0);
  // Faster than the braking velocity: the interval forces deceleration.
  const AccelInterval iv3 = pitch(q, 0.6);
  EXPECT_LT(iv3.hi, 0.0);
  EXPECT_LE(iv3.lo, iv3.hi);
}

TEST(Torso, NeverLoAboveHiAndAlwaysWithinAccelLimit) {
  std::mt19937 rng(12345);
  std::uniform_real_distribution<double> uq(kQmin - 0.3, kQmax + 0.3), uv(-2.0 * kVmax, 2.0 * kVmax);
  int collapsed = 0;
  for (int i = 0; i < 200000; ++i) {
    const double q = uq(rng), v = uv(rng);
    const AccelInterval iv = pitch(q, v);
    ASSERT_LE(iv.lo, iv.hi) << "q=" << q << " v=" << v;
    ASSERT_GE(iv.lo, -kAmax - 1e-12);
    ASSERT_LE(iv.hi, kAmax + 1e-12);
    ASSERT_TRUE(std::isfinite(iv.lo) && std::isfinite(iv.hi));
    if (iv.lo == iv.hi) ++collapsed;
  }
  EXPECT_GT(collapsed, 0);  // the sweep did reach contradictory limits
}

TEST(Torso, OutsideTheAngleRange) {
  // Beyond the upper limit at rest: it may not move further out, may come back.
  const AccelInterval rest = pitch(kQmax + 0.05, 0.0);
  EXPECT_LE(rest.hi, 0.0);
  EXPECT_DOUBLE_EQ(rest.lo, -kAmax);
  // Beyond the upper limit moving outward: contradictory limits collapse to braking as hard as
  // allowed, towards the inside.
  const AccelInterval out = pitch(kQmax + 0.05, 1.0);
  EXPECT_DOUBLE_EQ(out.lo, out.hi);
  EXPECT_DOUBLE_EQ(out.hi, -kAmax);
  // Slowly moving outward (|v| < a_max dt): it may stop in one tick (hi = -v/dt) or return.
  const AccelInterval slow = pitch(kQmax + 0.05, 0.005);
  EXPECT_NEAR(slow.hi, -5.0, 1e-9);
  EXPECT_DOUBLE_EQ(slow.lo, -kAmax);
  // Below the lower limit moving further down: brake upwards.
  const AccelInterval low = pitch(kQmin - 0.05, -1.0);
  EXPECT_DOUBLE_EQ(low.lo, kAmax);
  EXPECT_DOUBLE_EQ(low.hi, kAmax);
  // Above the velocity limit in the middle of the range: decelerate.
  const AccelInterval fast = pitch(-0.1, 1.5 * kVmax);
  EXPECT_LE(fast.hi, 0.0);
  EXPECT_GE(fast.lo, -kAmax);
}

TEST(Torso, MirrorSymmetry) {
  for (double q : {-0.4, -0.1, 0.0, 0.2, 0.26}) {
    for (double v : {-3.0, -0.5, 0.0, 0.7, 3.4}) {
      const AccelInterval a = torso_accel_interval(q, v, kQmin, kQmax, kVmax, kAmax, kDt);
      const AccelInterval b = torso_accel_interval(-q, -v, -kQmax, -kQmin, kVmax, kAmax, kDt);
      EXPECT_NEAR(a.lo, -b.hi, 1e-9) << q << " " << v;
      EXPECT_NEAR(a.hi, -b.lo, 1e-9) << q << " " << v;
    }
  }
}

TEST(Torso, ZeroAccelerationLimit) {
  const AccelInterval iv = torso_accel_interval(0.0, 0.5, kQmin, kQmax, kVmax, 0.0, kDt);
  EXPECT_DOUBLE_EQ(iv.lo, 0.0);
  EXPECT_DOUBLE_EQ(iv.hi, 0.0);
}

// Closed loop with the plant's explicit Euler (theta' += theta'' dt, theta += theta'_old dt):
// always commanding the largest allowed acceleration keeps the velocity within its limit and the
// angle within its limit up to a discretisation overshoot. Measured: 5.24e-3 rad (0.30 deg) =
// 1.5 v_max dt: the braking test bounds the NEW velocity by the distance left, but the angle then
// moves with the OLD velocity (one tick of lag, v_max dt) and the discrete braking ramp adds about
// v dt / 2. This is the released code's behaviour (ddthetaMaxMin.m with the same integration);
// the bound below is 1.6 v_max dt, so a clamp that loses the braking term (overshoot of tens of
// mrad) fails.
TEST(Torso, SaturatedCommandRespectsLimitsInClosedLoop) {
  double worst_angle = -1e9, worst_velocity = 0.0;
  int runs = 0;
  for (double q0 : {-0.5, -0.2, 0.0, 0.2}) {
    for (double v0 : {-1.0, -0.3, 0.0, 0.5, 1.2}) {
      // Only initial states from which the limits can still be kept (braking distance).
      if (v0 > 0 && v0 * v0 / (2 * kAmax) > kQmax - q0) continue;
      if (v0 < 0 && v0 * v0 / (2 * kAmax) > q0 - kQmin) continue;
      for (int sign : {+1, -1}) {
        double q = q0, v = v0;
        ++runs;
        for (int k = 0; k < 3000; ++k) {
          const AccelInterval iv = pitch(q, v);
          const double a = sign > 0 ? iv.hi : iv.lo;
          const double v_old = v;
          v += a * kDt;
          q += v_old * kDt;
          worst_velocity = std::max(worst_velocity, std::abs(v));
          worst_angle = std::max(worst_angle, sign > 0 ? q - kQmax : kQmin - q);
        }
      }
    }
  }
  std::cout << "[ torso ] max angle overshoot " << worst_angle << " rad, max |velocity| " << worst_velocity
            << " rad/s (limit " << kVmax << ")\n";
  EXPECT_GE(runs, 20);
  EXPECT_GT(worst_angle, -1e-3);  // the saturated command did drive the torso to its limits
  EXPECT_LE(worst_velocity, kVmax + 1e-9);
  EXPECT_LE(worst_angle, 1.6 * kVmax * kDt);
}

}  // namespace
