#pragma once
// Kajita/Katayama preview control of the cart-table model (released code: findPreviewGain.m,
// previewControl.m). Per axis, jerk input u, state s = (c, c', c''), sampling h:
//   s+ = A s + B u,  A = [[1,h,h^2/2],[0,1,h],[0,0,1]],  B = (h^3/6, h^2/2, h),
//   ZMP output y = C s,  C = (1, 0, -1/omega^2).
// Control law with integrated tracking error e_k = sum_{i<k} (C s_i - w_i):
//   u_k = -G_i e_k - G_x s_k - sum_{l=1..NL} G_p(l) w_{k+l}
// Gains from the stabilising solution K of the discrete algebraic Riccati equation of the
// augmented system (e, s), solved here by the structure-preserving doubling algorithm.
//
// | parameter      | unit  | default | allowed range  | meaning                              |
// |----------------|-------|---------|----------------|--------------------------------------|
// | sample_time    | s     | 0.001   | [1e-4, 0.1]    | h                                    |
// | preview_time   | s     | 1.6     | [h, 10]        | preview length; NL = round(T/h)      |
// | error_weight   | -     | 10      | (0, 1e6]       | Q_e on the integrated ZMP error      |
// | jerk_weight    | -     | 0.01    | (0, 1e6]       | R on the jerk                        |
#include <Eigen/Core>
#include <vector>

namespace dcmpc {

struct PreviewSettings {
  double sample_time = 0.001;
  double preview_time = 1.6;
  double error_weight = 10.0;
  double jerk_weight = 0.01;
};

struct PreviewGains {
  double sample_time = 0.0;
  double integral_gain = 0.0;           ///< G_i
  Eigen::RowVector3d state_gain;        ///< G_x
  std::vector<double> preview_gain;     ///< G_p(l), l = 1..NL (index l-1)
  Eigen::Matrix3d A;                    ///< cart-table transition
  Eigen::Vector3d B;                    ///< jerk input
  Eigen::RowVector3d C;                 ///< ZMP output
  int preview_length() const { return static_cast<int>(preview_gain.size()); }
};

/// Computes the preview gains (throws std::invalid_argument on bad settings or if the Riccati
/// iteration does not converge).
PreviewGains compute_preview_gains(const PreviewSettings& settings, double omega);

/// Cart-table state of both axes: columns x and y, rows (c, c', c'').
struct CartTableState {
  Eigen::Matrix<double, 3, 2> s = Eigen::Matrix<double, 3, 2>::Zero();
  Eigen::Vector2d integral = Eigen::Vector2d::Zero();  ///< e per axis
};

/// One preview-control update: reads the ZMP window w (w.col(0) is the current sample, NL+1
/// samples per axis, rows = samples), advances the state by one sample.
void preview_step(const PreviewGains& gains, const Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, 2>>& window,
                  CartTableState& state);

}  // namespace dcmpc
