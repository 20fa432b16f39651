#pragma once
// Reference-ZMP preview window seen from the current phase (released code: zmpTrajWindow.m,
// zmpTrajWindowMPC.m). Sample 0 is at the current time in phase t_s; sample k at t_s + k h.
// A sample belongs to the next phase once tau + tick/2 > T_q (the same half-tick test as the
// phase-end test of the walking loop), tau then restarts at tau - T_q (the duration of the phase
// that ended; the released code subtracts the new phase's duration, which is the same number
// while all durations are equal) and snaps to 0 below 1e-6 s. After the last phase the last
// foothold is held. The window is built from the nominal durations (steps shortened by the
// controller restart the window at the next phase through the actual phase index).
#include "dcmpc/pattern/footstep_plan.hpp"

#include <Eigen/Core>

namespace dcmpc {

/// Fills rows 0..out.rows()-1 of out (columns x, y) with the reference ZMP minus frame_origin
/// (the preview controller runs in the walk's own frame, which makes the pattern exactly
/// invariant to where the walk is placed in the world).
/// tick: the walking loop's control period (for the half-tick phase test) [s].
void fill_zmp_window(const FootstepPlan& plan, int phase, double time_in_phase, double sample_time,
                     double tick, const Vec2& frame_origin,
                     Eigen::Ref<Eigen::Matrix<double, Eigen::Dynamic, 2>> out);

}  // namespace dcmpc
