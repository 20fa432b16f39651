// LIPFM model (include/dcmpc/model/lipfm.hpp): exact one-tick propagation of x'' = w^2 (x - p) + a,
// the DCM xi = x + x'/w and its dynamics xi' = w (xi - p).
#include "dcmpc/model/lipfm.hpp"
#include "dcmpc/model/robot.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace {

using dcmpc::AxisState;

const double kOmega = dcmpc::RobotParameters{}.omega();  // sqrt(9.81 / 0.74) = 3.6410 1/s
constexpr double kTick = 0.001;
constexpr int kTicksPerStep = 700;                        // 0.7 s step at 1 ms
constexpr double kStep = 0.7;

// Closed-form LIPM solution, written out here independently of the library.
AxisState closed_form(const AxisState& s0, double p, double w, double t) {
  AxisState s;
  s.position = p + (s0.position - p) * std::cosh(w * t) + (s0.velocity / w) * std::sinh(w * t);
  s.velocity = w * (s0.position - p) * std::sinh(w * t) + s0.velocity * std::cosh(w * t);
  return s;
}

// Classical RK4 on x'' = w^2 (x - p) + a: an independent numerical reference.
AxisState rk4(AxisState s, double p, double w, double a, double t, int n) {
  const double h = t / n;
  auto f = [&](double x, double v, double& dx, double& dv) {
    dx = v;
    dv = w * w * (x - p) + a;
  };
  for (int i = 0; i < n; ++i) {
    double k1x, k1v, k2x, k2v, k3x, k3v, k4x, k4v;
    f(s.position, s.velocity, k1x, k1v);
    f(s.position + 0.5 * h * k1x, s.velocity + 0.5 * h * k1v, k2x, k2v);
    f(s.position + 0.5 * h * k2x, s.velocity + 0.5 * h * k2v, k3x, k3v);
    f(s.position + h * k3x, s.velocity + h * k3v, k4x, k4v);
    s.position += h / 6.0 * (k1x + 2 * k2x + 2 * k3x + k4x);
    s.velocity += h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v);
  }
  return s;
}

struct Case {
  AxisState s0;
  double cmp;
};
// Typical single-support situations: COM between the feet moving over the support foot, a
// pushed state, a state at rest away from the CMP, and a lateral state far from the origin.
const std::vector<Case> kCases = {
    {{0.0, 0.0}, 0.0},      {{0.05, 0.1}, 0.0},      {{0.075, 0.35}, 0.225},
    {{-0.02, 0.05}, -0.11}, {{0.3, -0.4}, 0.375},    {{1.0005, 0.12}, 1.05},
};

TEST(Lipfm, ChainedTicksOverAStepMatchClosedForm) {
  for (const Case& c : kCases) {
    AxisState s = c.s0;
    double worst = 0.0;
    for (int k = 1; k <= kTicksPerStep; ++k) {
      s = dcmpc::propagate_lipm(s, c.cmp, kOmega, kTick);
      const AxisState ref = closed_form(c.s0, c.cmp, kOmega, k * kTick);
      worst = std::max(worst, std::abs(s.position - ref.position));
      EXPECT_NEAR(s.velocity, ref.velocity, 1e-11) << "tick " << k;
    }
    const AxisState one_shot = dcmpc::propagate_lipm(c.s0, c.cmp, kOmega, kStep);
    const AxisState ref = closed_form(c.s0, c.cmp, kOmega, kStep);
    EXPECT_LT(std::abs(s.position - one_shot.position), 1e-12) << "x0=" << c.s0.position << " p=" << c.cmp;
    EXPECT_LT(std::abs(s.position - ref.position), 1e-12);
    EXPECT_LT(std::abs(one_shot.position - ref.position), 1e-12);
    EXPECT_LT(std::abs(one_shot.velocity - ref.velocity), 1e-12);
    EXPECT_LT(worst, 1e-12);
  }
}

TEST(Lipfm, MatchesIndependentRk4) {
  for (const Case& c : kCases) {
    const AxisState exact = dcmpc::propagate_lipm(c.s0, c.cmp, kOmega, kStep);
    const AxisState num = rk4(c.s0, c.cmp, kOmega, 0.0, kStep, 20000);
    EXPECT_NEAR(exact.position, num.position, 1e-10);
    EXPECT_NEAR(exact.velocity, num.velocity, 1e-10);
  }
}

TEST(Lipfm, ZeroDurationAndEquilibrium) {
  const AxisState s0{0.1234, -0.4321};
  const AxisState same = dcmpc::propagate_lipm(s0, 0.2, kOmega, 0.0);
  EXPECT_DOUBLE_EQ(same.position, s0.position);
  EXPECT_DOUBLE_EQ(same.velocity, s0.velocity);
  // The COM resting on the CMP stays there; displaced from it, it moves away (unstable).
  const AxisState rest = dcmpc::propagate_lipm({0.2, 0.0}, 0.2, kOmega, kStep);
  EXPECT_NEAR(rest.position, 0.2, 1e-15);
  EXPECT_NEAR(rest.velocity, 0.0, 1e-15);
  const AxisState away = dcmpc::propagate_lipm({0.21, 0.0}, 0.2, kOmega, kStep);
  EXPECT_GT(away.position, 0.21);
  EXPECT_GT(away.velocity, 0.0);
}

TEST(Lipfm, DcmDefinition) {
  EXPECT_DOUBLE_EQ(dcmpc::dcm({0.1, 0.0}, kOmega), 0.1);
  EXPECT_DOUBLE_EQ(dcmpc::dcm({0.1, 0.5}, 2.0), 0.35);
  EXPECT_DOUBLE_EQ(dcmpc::dcm({-0.1, -0.5}, 4.0), -0.225);
}

TEST(Lipfm, DcmEvolvesExponentiallyAlongTheStep) {
  for (const Case& c : kCases) {
    const double xi0 = dcmpc::dcm(c.s0, kOmega);
    AxisState s = c.s0;
    for (int k = 1; k <= kTicksPerStep; ++k) {
      s = dcmpc::propagate_lipm(s, c.cmp, kOmega, kTick);
      const double t = k * kTick;
      const double expected = c.cmp + (xi0 - c.cmp) * std::exp(kOmega * t);
      ASSERT_NEAR(dcmpc::dcm(s, kOmega), expected, 1e-12) << "tick " << k;
    }
  }
}

TEST(Lipfm, DcmFiniteDifferenceDerivative) {
  // xi' = w (xi - p), checked with central differences of the propagated state.
  const double h = 1e-5;
  for (const Case& c : kCases) {
    for (double t : {0.0005, 0.1, 0.35, 0.6995}) {
      const double xm = dcmpc::dcm(dcmpc::propagate_lipm(c.s0, c.cmp, kOmega, t - h), kOmega);
      const double x0 = dcmpc::dcm(dcmpc::propagate_lipm(c.s0, c.cmp, kOmega, t), kOmega);
      const double xp = dcmpc::dcm(dcmpc::propagate_lipm(c.s0, c.cmp, kOmega, t + h), kOmega);
      const double derivative = (xp - xm) / (2 * h);
      const double expected = kOmega * (x0 - c.cmp);
      EXPECT_NEAR(derivative, expected, 1e-7 * (1.0 + std::abs(expected))) << "t=" << t;
    }
  }
  // The convergent part x - x'/w decays: w.r.t. it the DCM is the only unstable mode.
  const AxisState s0{0.05, 0.1};
  const AxisState s1 = dcmpc::propagate_lipm(s0, 0.0, kOmega, kStep);
  const double conv0 = s0.position - s0.velocity / kOmega;
  const double conv1 = s1.position - s1.velocity / kOmega;
  EXPECT_NEAR(conv1, conv0 * std::exp(-kOmega * kStep), 1e-12);
}

TEST(Lipfm, ExternalAccelerationEqualsShiftedCmp) {
  // A constant external acceleration a acts like the CMP moved by -a/w^2.
  for (const Case& c : kCases) {
    for (double a : {2.27, -1.5, 10.0}) {
      const AxisState with_force = dcmpc::propagate_lipm(c.s0, c.cmp, kOmega, kStep, a);
      const AxisState shifted = dcmpc::propagate_lipm(c.s0, c.cmp - a / (kOmega * kOmega), kOmega, kStep);
      EXPECT_NEAR(with_force.position, shifted.position, 1e-12);
      EXPECT_NEAR(with_force.velocity, shifted.velocity, 1e-12);
      // ... and matches an independent integration of x'' = w^2 (x - p) + a.
      const AxisState num = rk4(c.s0, c.cmp, kOmega, a, kStep, 20000);
      EXPECT_NEAR(with_force.position, num.position, 1e-10);
      EXPECT_NEAR(with_force.velocity, num.velocity, 1e-10);
      // A positive push accelerates the COM forward relative to the unforced motion.
      const AxisState free = dcmpc::propagate_lipm(c.s0, c.cmp, kOmega, kStep);
      EXPECT_EQ(with_force.position > free.position, a > 0);
    }
  }
  // Tick by tick with the force held: same as one evaluation.
  AxisState s{0.0, 0.0};
  for (int k = 0; k < kTicksPerStep; ++k) s = dcmpc::propagate_lipm(s, 0.0, kOmega, kTick, 2.27);
  const AxisState one = dcmpc::propagate_lipm({0.0, 0.0}, 0.0, kOmega, kStep, 2.27);
  EXPECT_NEAR(s.position, one.position, 1e-12);
}

TEST(Lipfm, PropagateDcm) {
  // Agrees with the DCM of the propagated LIPM state.
  for (const Case& c : kCases) {
    for (double t : {0.001, 0.025, 0.3, 0.7}) {
      const double xi0 = dcmpc::dcm(c.s0, kOmega);
      const double via_lipm = dcmpc::dcm(dcmpc::propagate_lipm(c.s0, c.cmp, kOmega, t), kOmega);
      EXPECT_NEAR(dcmpc::propagate_dcm(xi0, c.cmp, kOmega, t), via_lipm, 1e-12);
    }
  }
  // Semigroup property, fixed point, divergence and the step-time factor e^{w 0.7} = 12.79.
  const double a = dcmpc::propagate_dcm(dcmpc::propagate_dcm(0.03, 0.01, kOmega, 0.2), 0.01, kOmega, 0.5);
  EXPECT_NEAR(a, dcmpc::propagate_dcm(0.03, 0.01, kOmega, 0.7), 1e-15);
  EXPECT_DOUBLE_EQ(dcmpc::propagate_dcm(0.2, 0.2, kOmega, 0.7), 0.2);
  EXPECT_NEAR(dcmpc::propagate_dcm(0.01, 0.0, kOmega, 0.7) / 0.01, 12.79, 0.005);
  EXPECT_DOUBLE_EQ(dcmpc::propagate_dcm(0.05, 0.0, kOmega, 0.0), 0.05);
  EXPECT_LT(dcmpc::propagate_dcm(-0.01, 0.0, kOmega, 0.7), -0.1);
}

TEST(Lipfm, OmegaOfDefaultRobot) {
  EXPECT_NEAR(kOmega, 3.6410, 5e-5);
  EXPECT_NEAR(std::exp(kOmega * 0.7), 12.79, 0.005);
}

}  // namespace
