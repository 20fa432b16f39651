// Reference-ZMP window (zmp_window.hpp) and DCM reference over the horizon (dcm_reference.hpp),
// released code zmpTrajWindow.m / dcmRefWindow.m.
#include "dcmpc/controllers/ankle.hpp"
#include "dcmpc/model/robot.hpp"
#include "dcmpc/pattern/dcm_reference.hpp"
#include "dcmpc/pattern/footstep_plan.hpp"
#include "dcmpc/pattern/preview_control.hpp"
#include "dcmpc/pattern/zmp_window.hpp"
#include "dcmpc/simulation/walking_loop.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <new>
#include <iomanip>
#include <iostream>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

using dcmpc::CartTableState;
using dcmpc::DcmReferenceWindow;
using dcmpc::FootstepPlan;
using dcmpc::GaitParameters;
using dcmpc::HorizonReference;
using dcmpc::PreviewGains;
using dcmpc::Vec2;
using Window = Eigen::Matrix<double, Eigen::Dynamic, 2>;

constexpr double kTick = 0.001;
constexpr double kDelta = 0.025;
const dcmpc::RobotParameters kRobot{};
const double kOmega = kRobot.omega();

FootstepPlan default_plan(const Vec2& origin = Vec2::Zero()) {
  GaitParameters g;
  g.origin = origin;
  return FootstepPlan(g, kRobot.pelvis_width);
}

PreviewGains gains_at(double h) {
  dcmpc::PreviewSettings s;
  s.sample_time = h;
  return dcmpc::compute_preview_gains(s, kOmega);
}

// Phase that contains absolute nominal time t under the half-tick rule, computed from the
// nominal start times (independent of the library's incremental wrapping).
int expected_phase(const FootstepPlan& plan, double t) {
  int q = 0;
  while (q + 1 < plan.phase_count() && t + 0.5 * kTick > plan.nominal_start_time(q + 1)) ++q;
  return q;
}

// ------------------------------------------------------------------------------------------------
// fill_zmp_window

TEST(ZmpWindow, SamplesFollowTheNominalPhases) {
  const FootstepPlan plan = default_plan();
  for (double h : {kTick, kDelta}) {
    // Start times chosen away from the half-tick boundaries (those are tested separately).
    for (int phase : {0, 1, 4, 8, 9, 10}) {
      for (double ts : {0.0, 0.0123, 0.3337, 0.6888}) {
        Window w(1601, 2);
        dcmpc::fill_zmp_window(plan, phase, ts, h, kTick, Vec2::Zero(), w);
        const double t0 = plan.nominal_start_time(phase) + ts;
        for (int k = 0; k < w.rows(); ++k) {
          const double t = t0 + k * h;
          // Skip samples within 1 us of a half-tick boundary (rounding of the running sum).
          const double rel = std::fmod(t + 0.5 * kTick, 0.7);
          if (rel < 1e-6 || rel > 0.7 - 1e-6) continue;
          const int q = expected_phase(plan, t);
          ASSERT_EQ(w(k, 0), plan.foothold(q).x()) << "h=" << h << " phase " << phase << " ts " << ts << " k " << k;
          ASSERT_EQ(w(k, 1), plan.foothold(q).y()) << "h=" << h << " phase " << phase << " ts " << ts << " k " << k;
        }
      }
    }
  }
}

TEST(ZmpWindow, HalfTickPhaseTest) {
  const FootstepPlan plan = default_plan();
  Window w(3, 2);
  // 0.6994 + 0.0005 < 0.7: still phase 1; the next 1 ms sample is in phase 2.
  dcmpc::fill_zmp_window(plan, 1, 0.6994, kTick, kTick, Vec2::Zero(), w);
  EXPECT_EQ(Vec2(w.row(0).transpose()), plan.foothold(1));
  EXPECT_EQ(Vec2(w.row(1).transpose()), plan.foothold(2));
  // 0.6996 + 0.0005 > 0.7: already phase 2.
  dcmpc::fill_zmp_window(plan, 1, 0.6996, kTick, kTick, Vec2::Zero(), w);
  EXPECT_EQ(Vec2(w.row(0).transpose()), plan.foothold(2));
  // At t_s = T exactly (where the loop's phase-end test fires) the sample is in the next phase.
  dcmpc::fill_zmp_window(plan, 3, 0.7, kTick, kTick, Vec2::Zero(), w);
  EXPECT_EQ(Vec2(w.row(0).transpose()), plan.foothold(4));
  // One tick before T it is still the current phase.
  dcmpc::fill_zmp_window(plan, 3, 0.699, kTick, kTick, Vec2::Zero(), w);
  EXPECT_EQ(Vec2(w.row(0).transpose()), plan.foothold(3));
  EXPECT_EQ(Vec2(w.row(1).transpose()), plan.foothold(4));
  // The half-tick margin belongs to the loop's tick, not the sampling: 25 ms samples.
  Window w25(30, 2);
  dcmpc::fill_zmp_window(plan, 2, 0.0, kDelta, kTick, Vec2::Zero(), w25);
  for (int k = 0; k < 28; ++k) EXPECT_EQ(Vec2(w25.row(k).transpose()), plan.foothold(2)) << k;  // 0 .. 0.675 s
  EXPECT_EQ(Vec2(w25.row(28).transpose()), plan.foothold(3));                                  // 0.700 s
  EXPECT_EQ(Vec2(w25.row(29).transpose()), plan.foothold(3));
}

TEST(ZmpWindow, LastFootholdIsHeld) {
  const FootstepPlan plan = default_plan();
  Window w(1601, 2);
  dcmpc::fill_zmp_window(plan, 9, 0.2, kTick, kTick, Vec2::Zero(), w);
  for (int k = 0; k < 500; ++k) ASSERT_EQ(Vec2(w.row(k).transpose()), plan.foothold(9)) << k;
  for (int k = 501; k < w.rows(); ++k) ASSERT_EQ(Vec2(w.row(k).transpose()), plan.foothold(10)) << k;
  // From inside the last phase (and even past its end) every sample is the last foothold.
  for (double ts : {0.0, 0.69, 0.75, 3.0}) {
    dcmpc::fill_zmp_window(plan, 10, ts, kDelta, kTick, Vec2::Zero(), w);
    for (int k = 0; k < w.rows(); ++k) ASSERT_EQ(Vec2(w.row(k).transpose()), plan.foothold(10)) << ts << " " << k;
  }
}

TEST(ZmpWindow, FrameOriginIsSubtracted) {
  const Vec2 origin(1.0, 0.5);
  const FootstepPlan shifted = default_plan(origin);
  const FootstepPlan base = default_plan();
  Window a(1601, 2), b(1601, 2), c(1601, 2);
  dcmpc::fill_zmp_window(shifted, 2, 0.3, kTick, kTick, origin, a);
  dcmpc::fill_zmp_window(base, 2, 0.3, kTick, kTick, Vec2::Zero(), b);
  EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-12);
  // With another frame origin the window is offset by it.
  dcmpc::fill_zmp_window(base, 2, 0.3, kTick, kTick, Vec2(0.2, -0.1), c);
  for (int k = 0; k < c.rows(); ++k) {
    ASSERT_NEAR(c(k, 0), b(k, 0) - 0.2, 1e-15);
    ASSERT_NEAR(c(k, 1), b(k, 1) + 0.1, 1e-15);
  }
}

TEST(ZmpWindow, FollowsAShiftedPlan) {
  FootstepPlan plan = default_plan();
  plan.shift_from(4, Vec2(0.05, -0.02));
  Window w(1601, 2);
  dcmpc::fill_zmp_window(plan, 3, 0.0, kTick, kTick, Vec2::Zero(), w);
  EXPECT_EQ(Vec2(w.row(0).transpose()), plan.foothold(3));
  EXPECT_NEAR(w(700, 0), 0.375 + 0.05, 1e-12);
  EXPECT_NEAR(w(700, 1), 0.11 - 0.02, 1e-12);
}

// ------------------------------------------------------------------------------------------------
// DcmReferenceWindow

// dcm_reference.hpp declares every stage array with `{}`, i.e. a default-constructed
// HorizonReference is meant to be all zeros. Checked on memory pre-filled with garbage, so that
// the result does not depend on what the stack happened to contain.
TEST(HorizonReference, DefaultConstructedIsZero) {
  alignas(HorizonReference) unsigned char buffer[sizeof(HorizonReference)];
  std::memset(buffer, 0xAB, sizeof buffer);
  HorizonReference* h = new (buffer) HorizonReference;
  EXPECT_EQ(h->length, 0);
  EXPECT_DOUBLE_EQ(h->stage_time, 0.025);
  int nonzero = 0;
  for (int j = 0; j < dcmpc::kMaxHorizon; ++j) {
    const size_t i = static_cast<size_t>(j);
    nonzero += !(h->dcm[i].x() == 0.0 && h->dcm[i].y() == 0.0);
    nonzero += !(h->foothold[i].x() == 0.0 && h->foothold[i].y() == 0.0);
    nonzero += h->phase[i] != 0;
    nonzero += h->time_in_phase[i] != 0.0;
    nonzero += h->step_duration[i] != 0.0;
  }
  h->~HorizonReference();
  EXPECT_EQ(nonzero, 0) << "entries not zero-initialised (Eigen vectors are not zeroed by {})";
}

TEST(DcmReferenceWindow, InvalidIntegratorScaleThrows) {
  EXPECT_THROW(DcmReferenceWindow(gains_at(kDelta), kOmega, kTick, -0.01), std::invalid_argument);
  EXPECT_THROW(DcmReferenceWindow(gains_at(kDelta), kOmega, kTick, 1.01), std::invalid_argument);
  EXPECT_THROW(DcmReferenceWindow(gains_at(kDelta), kOmega, kTick, std::numeric_limits<double>::quiet_NaN()),
               std::invalid_argument);
  EXPECT_NO_THROW(DcmReferenceWindow(gains_at(kDelta), kOmega, kTick, 0.0));
  EXPECT_NO_THROW(DcmReferenceWindow(gains_at(kDelta), kOmega, kTick, 1.0));
}

CartTableState some_state() {
  CartTableState s;
  s.s << 0.21, -0.07, 0.35, 0.22, 0.4, -1.1;  // rows c, c', c''; columns x, y
  s.integral << 0.013, -0.004;
  return s;
}

TEST(DcmReferenceWindow, StageZeroIsTheCurrentReferenceDcm) {
  const Vec2 origin(1.0, 0.5);
  const FootstepPlan plan = default_plan(origin);
  DcmReferenceWindow win(gains_at(kDelta), kOmega, kTick, kTick / kDelta);
  HorizonReference out;
  const CartTableState now = some_state();
  win.compute(plan, 3, 0.123, now, origin, 20, out);
  EXPECT_EQ(out.length, 20);
  EXPECT_DOUBLE_EQ(out.stage_time, kDelta);
  const Vec2 expected = origin + Vec2(now.s(0, 0), now.s(0, 1)) + Vec2(now.s(1, 0), now.s(1, 1)) / kOmega;
  EXPECT_DOUBLE_EQ(out.dcm[0].x(), expected.x());
  EXPECT_DOUBLE_EQ(out.dcm[0].y(), expected.y());
  // Later stages differ (the state evolves).
  EXPECT_GT((out.dcm[5] - out.dcm[0]).norm(), 1e-3);
}

TEST(DcmReferenceWindow, StagesAdvanceAcrossAPhaseBoundary) {
  const FootstepPlan plan = default_plan();
  DcmReferenceWindow win(gains_at(kDelta), kOmega, kTick, kTick / kDelta);
  HorizonReference out;
  win.compute(plan, 1, 0.6, some_state(), Vec2::Zero(), 20, out);
  for (int j = 0; j < 20; ++j) {
    const size_t i = static_cast<size_t>(j);
    const bool next = j >= 4;  // 0.6 + 4 * 0.025 = 0.7: the boundary
    EXPECT_EQ(out.phase[i], next ? 2 : 1) << j;
    EXPECT_NEAR(out.time_in_phase[i], next ? (j - 4) * kDelta : 0.6 + j * kDelta, 1e-9) << j;
    EXPECT_EQ(out.foothold[i], plan.foothold(next ? 2 : 1)) << j;
    EXPECT_DOUBLE_EQ(out.step_duration[i], 0.7) << j;
  }
  // A horizon spanning two boundaries (phase 5 from t_s = 0.65, H = 64 -> 1.6 s).
  win.compute(plan, 5, 0.65, some_state(), Vec2::Zero(), 64, out);
  EXPECT_EQ(out.length, 64);
  for (int j = 0; j < 64; ++j) {
    const double t = plan.nominal_start_time(5) + 0.65 + j * kDelta;
    const int q = expected_phase(plan, t);
    EXPECT_EQ(out.phase[static_cast<size_t>(j)], q) << j;
    EXPECT_NEAR(out.time_in_phase[static_cast<size_t>(j)], t - plan.nominal_start_time(q), 1e-9) << j;
  }
  EXPECT_EQ(out.phase[63], 8);  // 3.5 + 0.65 + 63 * 0.025 = 5.725 s
}

TEST(DcmReferenceWindow, LastPhaseAndHorizonClamp) {
  const FootstepPlan plan = default_plan();
  DcmReferenceWindow win(gains_at(kDelta), kOmega, kTick, kTick / kDelta);
  HorizonReference out;
  win.compute(plan, 10, 0.6, some_state(), Vec2::Zero(), 15, out);
  for (int j = 0; j < 15; ++j) {
    EXPECT_EQ(out.phase[static_cast<size_t>(j)], 10);
    EXPECT_NEAR(out.time_in_phase[static_cast<size_t>(j)], 0.6 + j * kDelta, 1e-9);
    EXPECT_EQ(out.foothold[static_cast<size_t>(j)], plan.foothold(10));
  }
  win.compute(plan, 2, 0.0, some_state(), Vec2::Zero(), 0, out);
  EXPECT_EQ(out.length, 1);
  win.compute(plan, 2, 0.0, some_state(), Vec2::Zero(), 500, out);
  EXPECT_EQ(out.length, dcmpc::kMaxHorizon);
}

TEST(DcmReferenceWindow, WorldFrameOutputIsTranslationInvariant) {
  const Vec2 origin(1.0, 0.5);
  DcmReferenceWindow win(gains_at(kDelta), kOmega, kTick, kTick / kDelta);
  HorizonReference a, b;
  win.compute(default_plan(origin), 4, 0.31, some_state(), origin, 20, a);
  win.compute(default_plan(), 4, 0.31, some_state(), Vec2::Zero(), 20, b);
  for (int j = 0; j < 20; ++j) {
    EXPECT_LT((a.dcm[static_cast<size_t>(j)] - b.dcm[static_cast<size_t>(j)] - origin).norm(), 1e-12) << j;
    EXPECT_LT((a.foothold[static_cast<size_t>(j)] - b.foothold[static_cast<size_t>(j)] - origin).norm(), 1e-12) << j;
  }
}

TEST(DcmReferenceWindow, IntegratorScaleMatters) {
  // The integrator value enters only through the scale: scale 0 and 1 differ for e != 0.
  const FootstepPlan plan = default_plan();
  DcmReferenceWindow w0(gains_at(kDelta), kOmega, kTick, 0.0), w1(gains_at(kDelta), kOmega, kTick, 1.0);
  HorizonReference a, b;
  w0.compute(plan, 4, 0.31, some_state(), Vec2::Zero(), 20, a);
  w1.compute(plan, 4, 0.31, some_state(), Vec2::Zero(), 20, b);
  EXPECT_EQ(a.dcm[0], b.dcm[0]);
  EXPECT_GT((a.dcm[19] - b.dcm[19]).norm(), 1e-4);
}

// ------------------------------------------------------------------------------------------------
// Measured prediction quality: the 25 ms predictor against the actual 1 kHz reference.

// The 1 kHz cart-table reference of the default walk, replayed exactly as the walking loop
// computes it (nominal phases: the ankle controller never changes step position or timing).
struct Replay {
  std::vector<CartTableState> state;  // state at the start of tick k (before its update)
  std::vector<int> phase;
  std::vector<double> time_in_phase;
  std::vector<Vec2> dcm_ref;          // c + c'/omega of state[k]
};

Replay replay_default_walk(const FootstepPlan& plan) {
  const PreviewGains g = gains_at(kTick);
  Window w(g.preview_length() + 1, 2);
  Replay r;
  CartTableState s;
  int phase = 0;
  double ts = 0.0;
  for (;;) {
    if (ts + 0.5 * kTick > plan.duration(phase)) {
      ++phase;
      ts = 0.0;
      if (phase >= plan.phase_count()) break;
    }
    r.state.push_back(s);
    r.phase.push_back(phase);
    r.time_in_phase.push_back(ts);
    r.dcm_ref.push_back(Vec2(s.s(0, 0), s.s(0, 1)) + Vec2(s.s(1, 0), s.s(1, 1)) / kOmega);
    dcmpc::fill_zmp_window(plan, phase, ts, kTick, kTick, Vec2::Zero(), w);
    dcmpc::preview_step(g, w, s);
    ts += kTick;
  }
  return r;
}

struct PredictionError {
  double max = 0.0;        // max over ticks and stages of |stage_j - xi_ref(t + j Delta)|
  double max_last = 0.0;   // ... at the last stage
  double max_stage1 = 0.0; // ... at stage 1 (25 ms ahead)
  double rms = 0.0;
};

PredictionError measure(const FootstepPlan& plan, const Replay& r, double scale, int horizon) {
  DcmReferenceWindow win(gains_at(kDelta), kOmega, kTick, scale);
  HorizonReference out;
  PredictionError e;
  const int per_stage = static_cast<int>(std::lround(kDelta / kTick));
  double sum2 = 0.0;
  long n = 0;
  const int ticks = static_cast<int>(r.state.size());
  for (int k = 0; k + per_stage * (horizon - 1) < ticks; ++k) {
    win.compute(plan, r.phase[static_cast<size_t>(k)], r.time_in_phase[static_cast<size_t>(k)],
                r.state[static_cast<size_t>(k)], Vec2::Zero(), horizon, out);
    for (int j = 0; j < horizon; ++j) {
      const double d = (out.dcm[static_cast<size_t>(j)] - r.dcm_ref[static_cast<size_t>(k + per_stage * j)]).norm();
      e.max = std::max(e.max, d);
      if (j == horizon - 1) e.max_last = std::max(e.max_last, d);
      if (j == 1) e.max_stage1 = std::max(e.max_stage1, d);
      sum2 += d * d;
      ++n;
    }
  }
  e.rms = std::sqrt(sum2 / static_cast<double>(n));
  return e;
}

class DcmPrediction : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    plan_ = new FootstepPlan(default_plan());
    replay_ = new Replay(replay_default_walk(*plan_));
  }
  static void TearDownTestSuite() {
    delete replay_;
    delete plan_;
  }
  static FootstepPlan* plan_;
  static Replay* replay_;
};
FootstepPlan* DcmPrediction::plan_ = nullptr;
Replay* DcmPrediction::replay_ = nullptr;

TEST_F(DcmPrediction, ReplayMatchesTheWalkingLoopLog) {
  // The replayed reference is the walking loop's: compare with the log channels dcm_ref_x/y of
  // an undisturbed default walk with the ankle controller.
  dcmpc::AnkleParameters ap;
  ap.omega = kOmega;
  dcmpc::AnkleController ankle(ap);
  dcmpc::WalkingSimulation sim(kRobot, GaitParameters{}, {}, dcmpc::LoopSettings{}, ankle);
  const dcmpc::SimulationSummary& sum = sim.run();
  ASSERT_TRUE(sum.recovered());
  const dcmpc::SignalLog& log = sim.log();
  ASSERT_EQ(log.rows(), static_cast<long>(replay_->state.size()));
  const int cx = log.index("dcm_ref_x"), cy = log.index("dcm_ref_y"), cp = log.index("phase");
  ASSERT_GE(cx, 0);
  ASSERT_GE(cy, 0);
  double worst = 0.0;
  for (long k = 0; k < log.rows(); ++k) {
    const double* row = log.data() + k * log.channel_count();
    worst = std::max(worst, (Vec2(row[cx], row[cy]) - replay_->dcm_ref[static_cast<size_t>(k)]).norm());
    ASSERT_EQ(static_cast<int>(row[cp]), replay_->phase[static_cast<size_t>(k)]) << k;
  }
  EXPECT_LT(worst, 1e-12);
}

// Measured on the default walk (every tick of the walk as the starting point, all stages,
// compared with the 1 kHz reference at t + j Delta):
//   integrator_scale = tick/Delta = 0.04 (default): max 29.6 mm for H = 15 and H = 20
//     (rms 6.8 / 7.3 mm; stage 1, 25 ms ahead: 6.1 mm);
//   integrator_scale = 1 (released code): max 203 mm (rms 56 / 57 mm).
// The default's error is not an integrator-units issue (scale 0 gives 31.7 mm, 0.1 gives
// 28.3 mm): the 25 ms preview controller with the same Q_e, R is a different closed loop than
// the 1 kHz one (from the all-zero state at t = 0 it is already 12 mm off after 50 ms). The error
// is step-periodic: about 22.7 mm in y and 18-19 mm in x in every full step (phases 2-7). With
// scale 1 the x error instead grows with the distance walked (33 mm in phase 1 to 110 mm in
// phase 7): the steady-state integrator compensates the truncated preview's bias, which is
// proportional to the position, and the 25 ms gain multiplies the 1 kHz sum 25 times too much.
// The asserted bounds are the measurement + ~35 % (stage 1: +30 %): a stage shifted by one Delta
// (stage 1 would then show the stage-2 error, 12 mm), a lost integrator conversion (scale 1) or a
// wrong phase wrap fails them.
TEST_F(DcmPrediction, StagesPredictTheActualReference) {
  const std::vector<int> horizons = {15, 20};
  for (int H : horizons) {
    const PredictionError consistent = measure(*plan_, *replay_, kTick / kDelta, H);
    const PredictionError released = measure(*plan_, *replay_, 1.0, H);
    std::cout << std::setprecision(4) << "[ dcm window H=" << H << " ] integrator_scale=0.04: max "
              << consistent.max * 1e3 << " mm (stage 1 " << consistent.max_stage1 * 1e3 << " mm, last stage "
              << consistent.max_last * 1e3 << " mm, rms " << consistent.rms * 1e3
              << " mm); integrator_scale=1: max " << released.max * 1e3 << " mm (stage 1 "
              << released.max_stage1 * 1e3 << " mm, last stage " << released.max_last * 1e3 << " mm, rms "
              << released.rms * 1e3 << " mm)\n";
    const std::string h = std::to_string(H);
    RecordProperty("max_error_um_scale_0.04_H" + h, static_cast<int>(std::lround(consistent.max * 1e6)));
    RecordProperty("max_error_um_scale_1_H" + h, static_cast<int>(std::lround(released.max * 1e6)));
    EXPECT_LT(consistent.max, 0.040) << "H=" << H;
    EXPECT_LT(consistent.rms, 0.010) << "H=" << H;
    EXPECT_LT(consistent.max_stage1, 0.008) << "H=" << H;
    EXPECT_LT(3.0 * consistent.max, released.max) << "the unit conversion should improve the prediction";
  }
}

}  // namespace
