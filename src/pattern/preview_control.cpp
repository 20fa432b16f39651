#include "dcmpc/pattern/preview_control.hpp"

#include <Eigen/LU>
#include <cmath>
#include <stdexcept>
#include <string>

namespace dcmpc {

namespace {
using Mat4 = Eigen::Matrix<long double, 4, 4>;
using Vec4 = Eigen::Matrix<long double, 4, 1>;

// Structure-preserving doubling algorithm for X = A'XA - A'XB (R + B'XB)^-1 B'XA + Q.
// Converges quadratically; works with a singular Q (here only the integrator is weighted).
Mat4 solve_dare(const Mat4& A, const Vec4& B, const Mat4& Q, long double R) {
  Mat4 Ak = A;
  Mat4 Gk = B * B.transpose() / R;
  Mat4 Hk = Q;
  const Mat4 I = Mat4::Identity();
  for (int it = 0; it < 200; ++it) {
    const Mat4 W = (I + Gk * Hk).inverse();
    const Mat4 A1 = Ak * W * Ak;
    const Mat4 G1 = Gk + Ak * W * Gk * Ak.transpose();
    const Mat4 H1 = Hk + Ak.transpose() * Hk * W * Ak;
    const long double change = (H1 - Hk).cwiseAbs().maxCoeff();
    const long double scale = H1.cwiseAbs().maxCoeff();
    Ak = A1;
    Gk = G1;
    Hk = H1;
    if (change <= 1e-15L * (1.0L + scale)) {
      Mat4 X = 0.5L * (Hk + Hk.transpose());
      const long double denom = R + (B.transpose() * X * B)(0, 0);
      const Mat4 residual = A.transpose() * X * A -
                            (A.transpose() * X * B) * (B.transpose() * X * A) / denom + Q - X;
      if (residual.cwiseAbs().maxCoeff() > 1e-6L * (1.0L + scale))
        throw std::invalid_argument(
            "simulation.preview_error_weight: the preview-control Riccati equation has no accurate solution for "
            "this preview_error_weight / preview_jerk_weight ratio and sample time; use a smaller ratio");
      return X;
    }
  }
  throw std::invalid_argument(
      "simulation.preview_error_weight: the preview-control Riccati iteration did not converge for this "
      "preview_error_weight / preview_jerk_weight ratio and sample time; use a smaller ratio");
}
}  // namespace

PreviewGains compute_preview_gains(const PreviewSettings& settings, double omega) {
  const double h = settings.sample_time;
  if (!(h >= 1e-4 && h <= 0.1))
    throw std::invalid_argument("preview.sample_time: must be in [1e-4, 0.1] s, got " + std::to_string(h));
  if (!(settings.preview_time >= h && settings.preview_time <= 10.0))
    throw std::invalid_argument("preview.preview_time: must be in [sample_time, 10] s, got " +
                                std::to_string(settings.preview_time));
  if (!(settings.error_weight > 0.0 && settings.error_weight <= 1e6))
    throw std::invalid_argument("preview.error_weight: must be in (0, 1e6], got " + std::to_string(settings.error_weight));
  if (!(settings.jerk_weight > 0.0 && settings.jerk_weight <= 1e6))
    throw std::invalid_argument("preview.jerk_weight: must be in (0, 1e6], got " + std::to_string(settings.jerk_weight));
  if (!(omega > 0.0 && std::isfinite(omega))) throw std::invalid_argument("preview: omega must be positive");

  PreviewGains g;
  g.sample_time = h;
  g.A << 1, h, h * h / 2, 0, 1, h, 0, 0, 1;
  g.B << h * h * h / 6, h * h / 2, h;
  g.C << 1, 0, -1.0 / (omega * omega);

  // Augmented system (Katayama): state (e, s), A~ = [[1, CA], [0, A]], B~ = [CB; B].
  Mat4 At = Mat4::Zero();
  Vec4 Bt;
  const Eigen::Matrix<long double, 3, 3> A = g.A.cast<long double>();
  const Eigen::Matrix<long double, 3, 1> B = g.B.cast<long double>();
  const Eigen::Matrix<long double, 1, 3> C = g.C.cast<long double>();
  At(0, 0) = 1;
  At.block<1, 3>(0, 1) = C * A;
  At.block<3, 3>(1, 1) = A;
  Bt(0) = (C * B)(0, 0);
  Bt.tail<3>() = B;
  Mat4 Qt = Mat4::Zero();
  Qt(0, 0) = settings.error_weight;
  const long double R = settings.jerk_weight;

  const Mat4 K = solve_dare(At, Bt, Qt, R);
  const long double M = 1.0L / (R + (Bt.transpose() * K * Bt)(0, 0));
  Vec4 I1 = Vec4::Zero();
  I1(0) = 1;
  const Eigen::Matrix<long double, 4, 3> Ft = At.block<4, 3>(0, 1);
  g.integral_gain = static_cast<double>(M * (Bt.transpose() * K * I1)(0, 0));
  g.state_gain = (M * (Bt.transpose() * K * Ft)).cast<double>();
  const Mat4 Ac = At - Bt * (M * (Bt.transpose() * K * At));
  const int NL = static_cast<int>(std::lround(settings.preview_time / h));
  g.preview_gain.resize(static_cast<size_t>(NL));
  g.preview_gain[0] = -g.integral_gain;
  Vec4 X = -Ac.transpose() * K * I1;
  for (int l = 2; l <= NL; ++l) {
    g.preview_gain[static_cast<size_t>(l - 1)] = static_cast<double>(M * (Bt.transpose() * X)(0, 0));
    X = Ac.transpose() * X;
  }
  return g;
}

void preview_step(const PreviewGains& gains, const Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, 2>>& window,
                  CartTableState& state) {
  const int NL = gains.preview_length();
  for (int a = 0; a < 2; ++a) {
    double preview = 0.0;
    for (int l = 1; l <= NL; ++l) preview += gains.preview_gain[static_cast<size_t>(l - 1)] * window(l, a);
    const Eigen::Vector3d s = state.s.col(a);
    const double u = -gains.integral_gain * state.integral[a] - gains.state_gain.dot(s) - preview;
    // The integrator uses the output of the current state and is updated after u (released code).
    state.integral[a] += gains.C.dot(s) - window(0, a);
    state.s.col(a) = gains.A * s + gains.B * u;
  }
}

}  // namespace dcmpc
