// Preview control (include/dcmpc/pattern/preview_control.hpp) against the released code's gains
// (the released code's findPreviewGain.m; values computed with Octave's dare).
#include "dcmpc/model/robot.hpp"
#include "dcmpc/pattern/footstep_plan.hpp"
#include "dcmpc/pattern/preview_control.hpp"
#include "dcmpc/pattern/zmp_window.hpp"

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include <cmath>
#include <iomanip>
#include <iostream>
#include <limits>
#include <numeric>
#include <stdexcept>

namespace {

using dcmpc::CartTableState;
using dcmpc::PreviewGains;
using dcmpc::PreviewSettings;
using Window = Eigen::Matrix<double, Eigen::Dynamic, 2>;

const double kOmega = dcmpc::RobotParameters{}.omega();

PreviewGains gains_at(double h) {
  PreviewSettings s;
  s.sample_time = h;
  return dcmpc::compute_preview_gains(s, kOmega);
}

double preview_sum(const PreviewGains& g) {
  return std::accumulate(g.preview_gain.begin(), g.preview_gain.end(), 0.0);
}

// Printed values carry 5 to 7 significant digits; a relative tolerance of 5e-5 accepts any
// value that rounds to the printed digits (and a little more), and rejects e.g. a weight or
// sampling mistake, which changes the gains by percent.
constexpr double kRel = 5e-5;
void expect_rel(double value, double printed, const char* what) {
  EXPECT_NEAR(value, printed, kRel * std::abs(printed)) << what << std::setprecision(10) << " = " << value;
}

TEST(PreviewControl, GainsAt1kHzMatchReleasedCode) {
  const PreviewGains g = gains_at(0.001);
  std::cout << std::setprecision(10) << "[ preview 1 ms ] G_i=" << g.integral_gain << " G_x=(" << g.state_gain(0)
            << ", " << g.state_gain(1) << ", " << g.state_gain(2) << ") sum G_p=" << preview_sum(g)
            << " NL=" << g.preview_length() << "\n";
  EXPECT_EQ(g.preview_length(), 1600);
  EXPECT_DOUBLE_EQ(g.sample_time, 0.001);
  expect_rel(g.integral_gain, 30.441, "G_i");
  expect_rel(g.state_gain(0), 17600.92, "G_x(1)");
  expect_rel(g.state_gain(1), 5097.192, "G_x(2)");
  expect_rel(g.state_gain(2), 75.886, "G_x(3)");
  expect_rel(preview_sum(g), -17546.1, "sum G_p");
  EXPECT_DOUBLE_EQ(g.preview_gain[0], -g.integral_gain);  // G_p(1) = -G_i
}

TEST(PreviewControl, GainsAt25msMatchReleasedCode) {
  const PreviewGains g = gains_at(0.025);
  std::cout << std::setprecision(10) << "[ preview 25 ms ] G_i=" << g.integral_gain << " G_x=(" << g.state_gain(0)
            << ", " << g.state_gain(1) << ", " << g.state_gain(2) << ") sum G_p=" << preview_sum(g)
            << " NL=" << g.preview_length() << "\n";
  EXPECT_EQ(g.preview_length(), 64);
  expect_rel(g.integral_gain, 24.550, "G_i");
  expect_rel(g.state_gain(0), 677.431, "G_x(1)");
  expect_rel(g.state_gain(1), 242.133, "G_x(2)");
  expect_rel(g.state_gain(2), 18.849, "G_x(3)");
  expect_rel(preview_sum(g), -674.78, "sum G_p");
  EXPECT_DOUBLE_EQ(g.preview_gain[0], -g.integral_gain);
}

TEST(PreviewControl, TruncatedPreviewBias) {
  // The truncated preview does not cancel the state's position gain: G_x(1) + sum G_p = 54.8 at
  // 1 kHz and 2.65 at 25 ms (not 0). The gains are those of the preview controller of Katayama et al.
  // (1985) as Kajita et al. (2003) use it, computed as the released MATLAB code's findPreviewGain.m
  // (github.com/DrcdKAIST/Gazelle_NMPC_controller) does; the values below are this implementation's.
  const PreviewGains g1 = gains_at(0.001), g25 = gains_at(0.025);
  EXPECT_NEAR(g1.state_gain(0) + preview_sum(g1), 54.8, 0.1);
  EXPECT_NEAR(g25.state_gain(0) + preview_sum(g25), 2.65, 0.05);
}

TEST(PreviewControl, ModelMatrices) {
  const double h = 0.025;
  const PreviewGains g = gains_at(h);
  Eigen::Matrix3d A;
  A << 1, h, h * h / 2, 0, 1, h, 0, 0, 1;
  EXPECT_TRUE(g.A.isApprox(A, 1e-15));
  EXPECT_NEAR(g.B(0), h * h * h / 6, 1e-18);
  EXPECT_NEAR(g.B(1), h * h / 2, 1e-16);
  EXPECT_NEAR(g.B(2), h, 1e-16);
  EXPECT_DOUBLE_EQ(g.C(0), 1.0);
  EXPECT_DOUBLE_EQ(g.C(1), 0.0);
  EXPECT_NEAR(g.C(2), -0.74 / 9.81, 1e-15);
}

TEST(PreviewControl, ClosedLoopIsStableAndPreviewGainsDecay) {
  for (double h : {0.001, 0.025}) {
    const PreviewGains g = gains_at(h);
    // Augmented closed loop (e, s): e+ = e + C s - w, s+ = A s + B u, u = -G_i e - G_x s.
    Eigen::Matrix4d Acl = Eigen::Matrix4d::Zero();
    Acl(0, 0) = 1.0;
    Acl.block<1, 3>(0, 1) = g.C;
    Acl.block<3, 1>(1, 0) = -g.B * g.integral_gain;
    Acl.block<3, 3>(1, 1) = g.A - g.B * g.state_gain;
    const double rho = Acl.eigenvalues().cwiseAbs().maxCoeff();
    EXPECT_LT(rho, 1.0) << "h=" << h;
    const int NL = g.preview_length();
    // Gains look ahead with decreasing weight: the last one is small against the largest.
    double peak = 0.0;
    for (double v : g.preview_gain) peak = std::max(peak, std::abs(v));
    std::cout << "[ preview h=" << h << " ] max |G_p| = " << peak << ", |G_p(NL)| = "
              << std::abs(g.preview_gain[static_cast<size_t>(NL - 1)]) << "\n";
    EXPECT_LT(std::abs(g.preview_gain[static_cast<size_t>(NL - 1)]), 0.02 * peak) << h;  // measured 0.4 % and 0.8 %
    for (double v : g.preview_gain) EXPECT_TRUE(std::isfinite(v));
  }
}

TEST(PreviewControl, InvalidSettingsThrow) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto bad = [&](auto modify, double omega = 3.641) {
    PreviewSettings s;
    modify(s);
    EXPECT_THROW(dcmpc::compute_preview_gains(s, omega), std::invalid_argument);
  };
  bad([](PreviewSettings& s) { s.sample_time = 0.0; });
  bad([](PreviewSettings& s) { s.sample_time = 5e-5; });
  bad([](PreviewSettings& s) { s.sample_time = 0.2; });
  bad([&](PreviewSettings& s) { s.sample_time = nan; });
  bad([](PreviewSettings& s) { s.preview_time = 0.0005; });  // shorter than one sample
  bad([](PreviewSettings& s) { s.preview_time = 11.0; });
  bad([&](PreviewSettings& s) { s.preview_time = nan; });
  bad([](PreviewSettings& s) { s.error_weight = 0.0; });
  bad([](PreviewSettings& s) { s.error_weight = -1.0; });
  bad([](PreviewSettings& s) { s.error_weight = 2e6; });
  bad([](PreviewSettings& s) { s.jerk_weight = 0.0; });
  bad([&](PreviewSettings& s) { s.jerk_weight = nan; });
  bad([](PreviewSettings&) {}, 0.0);
  bad([](PreviewSettings&) {}, -3.0);
  bad([](PreviewSettings&) {}, std::numeric_limits<double>::infinity());
  // each weight in range, but no accurate Riccati solution: also invalid_argument (was runtime_error)
  bad([](PreviewSettings& s) { s.sample_time = 0.001; s.error_weight = 1e6; s.jerk_weight = 1e-6; });
  EXPECT_NO_THROW(dcmpc::compute_preview_gains(PreviewSettings{}, kOmega));
}

TEST(PreviewControl, TracksAConstantZmpReference) {
  for (double h : {0.001, 0.025}) {
    const PreviewGains g = gains_at(h);
    Window w(g.preview_length() + 1, 2);
    w.col(0).setConstant(0.3);
    w.col(1).setConstant(-0.2);
    CartTableState s;
    const int n = static_cast<int>(std::lround(8.0 / h));
    for (int k = 0; k < n; ++k) dcmpc::preview_step(g, w, s);
    for (int a = 0; a < 2; ++a) {
      const double target = w(0, a);
      EXPECT_NEAR(s.s(0, a), target, 1e-6) << "COM, h=" << h << " axis " << a;
      EXPECT_NEAR(s.s(1, a), 0.0, 1e-6) << "velocity";
      EXPECT_NEAR(s.s(2, a), 0.0, 1e-5) << "acceleration";
      EXPECT_NEAR(g.C.dot(s.s.col(a).transpose()), target, 1e-6) << "ZMP output";
    }
  }
}

TEST(PreviewControl, IntegratorUsesCurrentOutputAndIsUpdatedAfterTheInput) {
  // One step from a known state, computed by hand from the documented law.
  const PreviewGains g = gains_at(0.025);
  Window w(g.preview_length() + 1, 2);
  for (int k = 0; k < w.rows(); ++k) {
    w(k, 0) = 0.01 * k;
    w(k, 1) = -0.002 * k;
  }
  CartTableState s;
  s.s << 0.1, -0.05, 0.2, 0.01, 0.5, -0.3;
  s.integral << 0.02, -0.01;
  CartTableState expected = s;
  for (int a = 0; a < 2; ++a) {
    const Eigen::Vector3d x = s.s.col(a);
    double u = -g.integral_gain * s.integral[a] - g.state_gain.dot(x);
    for (int l = 1; l <= g.preview_length(); ++l) u -= g.preview_gain[static_cast<size_t>(l - 1)] * w(l, a);
    expected.integral[a] = s.integral[a] + g.C.dot(x) - w(0, a);
    expected.s.col(a) = g.A * x + g.B * u;
  }
  dcmpc::preview_step(g, w, s);
  EXPECT_TRUE(s.s.isApprox(expected.s, 1e-12));
  EXPECT_NEAR(s.integral[0], expected.integral[0], 1e-15);
  EXPECT_NEAR(s.integral[1], expected.integral[1], 1e-15);
}

TEST(PreviewControl, AnticipatesAFootstepAndFollowsTheWalk) {
  // Cart-table reference along the default walk at 1 kHz: the COM starts moving towards the
  // first support foot before the ZMP jumps there (preview), its ZMP output follows the footholds,
  // and it ends at rest over the final centre.
  const dcmpc::FootstepPlan plan(dcmpc::GaitParameters{}, 0.22);
  const PreviewGains g = gains_at(0.001);
  Window w(g.preview_length() + 1, 2);
  CartTableState s;
  int phase = 0;
  double ts = 0.0;
  double y_before_first_step = 0.0;
  double max_zmp_dev_mid = 0.0;
  for (int k = 0; k < 7700 + 3000; ++k) {
    if (ts + 0.0005 > plan.duration(phase) && phase < plan.phase_count() - 1) {
      ++phase;
      ts = 0.0;
    }
    if (k == 690) y_before_first_step = s.s(0, 1);
    dcmpc::fill_zmp_window(plan, phase, ts, 0.001, 0.001, dcmpc::Vec2::Zero(), w);
    // Mid-step (away from the ZMP jumps) the output ZMP is near the support foot.
    if (phase >= 2 && phase <= 8 && std::abs(ts - 0.35) < 0.05)
      max_zmp_dev_mid = std::max(max_zmp_dev_mid, std::abs(g.C.dot(s.s.col(1).transpose()) - w(0, 1)));
    dcmpc::preview_step(g, w, s);
    ts += 0.001;
  }
  std::cout << "[ preview walk ] y(0.69 s) = " << y_before_first_step << " m, max mid-step |ZMP_y - foothold_y| = "
            << max_zmp_dev_mid << " m\n";
  EXPECT_LT(y_before_first_step, -0.005);  // moving towards the right foot (y = -0.11) in advance
  EXPECT_LT(max_zmp_dev_mid, 0.05);
  EXPECT_NEAR(s.s(0, 0), 1.05, 2e-3);
  EXPECT_NEAR(s.s(0, 1), 0.0, 2e-3);
  EXPECT_NEAR(s.s(1, 0), 0.0, 2e-3);
}

}  // namespace
