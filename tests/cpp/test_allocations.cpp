// Zero heap allocations on the real-time paths (controller compute, reference window, preview
// step, ZMP window) and in the walking loop's ticks. Uses the replacement global operator new /
// delete of allocation_counter.hpp (defined in this translation unit).
#define DCMPC_DEFINE_ALLOCATION_COUNTER
#include "allocation_counter.hpp"

#include "dcmpc/controllers/ankle.hpp"
#include "dcmpc/controllers/no_reaction.hpp"
#include "dcmpc/controllers/nmpc/nmpc_controller.hpp"
#include "dcmpc/model/robot.hpp"
#include "dcmpc/pattern/dcm_reference.hpp"
#include "dcmpc/pattern/footstep_plan.hpp"
#include "dcmpc/pattern/preview_control.hpp"
#include "dcmpc/pattern/zmp_window.hpp"
#include "dcmpc/simulation/plant.hpp"
#include "dcmpc/simulation/walker.hpp"
#include "dcmpc/simulation/walking_loop.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <iostream>
#include <limits>
#include <memory>
#include <thread>
#include <vector>

namespace {

using dcmpc::Vec2;
using dcmpc::test::AllocationGuard;
using Window = Eigen::Matrix<double, Eigen::Dynamic, 2>;

constexpr double kTick = 0.001;
const dcmpc::RobotParameters kRobot{};
const double kOmega = kRobot.omega();

// Keeps a pointer observable so that the optimiser cannot drop an allocation.
void escape(void* p) {
#if defined(__GNUC__) || defined(__clang__)
  asm volatile("" : : "g"(p) : "memory");
#else
  static void* volatile sink;
  sink = p;
#endif
}

// ------------------------------------------------------------------------------------------------
// The counter itself

TEST(AllocationCounter, IsInstalled) { EXPECT_TRUE(dcmpc::test::allocation_counter_installed()); }

TEST(AllocationCounter, CountsEveryVariant) {
  struct alignas(64) OverAligned {
    double v[8];
  };
  AllocationGuard g;
  int* a = new int(3);
  escape(a);
  int* b = new int[17];
  escape(b);
  int* c = new (std::nothrow) int(4);
  escape(c);
  int* d = new (std::nothrow) int[5];
  escape(d);
  OverAligned* e = new OverAligned;
  escape(e);
  OverAligned* f = new OverAligned[3];
  escape(f);
  OverAligned* h = new (std::nothrow) OverAligned;
  escape(h);
  void* raw = ::operator new(100, std::align_val_t{128});
  escape(raw);
  const std::int64_t allocs = g.allocations();
  const std::int64_t bytes = g.bytes();
  delete a;
  delete[] b;
  delete c;
  delete[] d;
  delete e;
  delete[] f;
  delete h;
  ::operator delete(raw, std::align_val_t{128});
  EXPECT_EQ(allocs, 8);
  EXPECT_GE(bytes, static_cast<std::int64_t>(sizeof(int) * 23 + sizeof(OverAligned) * 5 + 100));
  EXPECT_EQ(g.deallocations(), 8);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(e) % 64, 0u);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(f) % 64, 0u);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(h) % 64, 0u);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(raw) % 128, 0u);
}

TEST(AllocationCounter, CountsLibraryContainers) {
  AllocationGuard g;
  std::vector<double> v;
  for (int i = 0; i < 100; ++i) v.push_back(i);  // 1, 2, 4, ..., 128: 8 reallocations
  escape(v.data());
  EXPECT_EQ(g.allocations(), 8);
}

// Eigen's dynamic-size storage calls std::malloc directly (not operator new): counted only with
// the malloc hook (glibc).
TEST(AllocationCounter, CountsEigenAndMallocFamily) {
  if (!dcmpc::test::malloc_counted()) GTEST_SKIP() << "malloc hook not available on this platform";
  AllocationGuard g;
  {
    Eigen::MatrixXd m(50, 50);
    escape(m.data());
    Eigen::VectorXd v = m.col(3) * 2.0;  // a dynamic temporary
    escape(v.data());
  }
  const std::int64_t eigen = g.allocations();
  EXPECT_EQ(g.deallocations(), 2);
  g.reset();
  void* a = std::malloc(10);
  escape(a);
  void* b = std::calloc(4, 8);
  escape(b);
  a = std::realloc(a, 1000);
  escape(a);
  void* c = nullptr;
  ASSERT_EQ(posix_memalign(&c, 64, 100), 0);
  escape(c);
  void* d = std::aligned_alloc(64, 128);
  escape(d);
  const std::int64_t n = g.allocations();
  std::free(a);
  std::free(b);
  std::free(c);
  std::free(d);
  EXPECT_EQ(eigen, 2);
  EXPECT_EQ(n, 5);  // malloc, calloc, realloc, posix_memalign, aligned_alloc
  EXPECT_EQ(g.deallocations(), 5);  // realloc's old block + 4 frees
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(c) % 64, 0u);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(d) % 64, 0u);
}

TEST(AllocationCounter, GuardResetAndNoCountWithoutAllocation) {
  AllocationGuard g;
  double x = 0.0;
  for (int i = 0; i < 1000; ++i) x += std::sqrt(static_cast<double>(i));
  escape(&x);
  EXPECT_EQ(g.allocations(), 0);
  std::unique_ptr<int> p(new int(1));
  escape(p.get());
  EXPECT_EQ(g.allocations(), 1);
  g.reset();
  EXPECT_EQ(g.allocations(), 0);
}

TEST(AllocationCounter, CountsArePerThread) {
  const std::int64_t global_before = dcmpc::test::global_allocation_count();
  AllocationGuard g;
  std::int64_t worker_count = -1;
  std::thread* t = new std::thread([&] {
    AllocationGuard inner;
    std::vector<int> v(1000, 1);
    escape(v.data());
    worker_count = inner.allocations();
  });
  const std::int64_t mine_after_spawn = g.allocations();  // the std::thread object and its state
  t->join();
  delete t;
  EXPECT_EQ(worker_count, 1);
  // The worker's vector is not counted in this thread.
  EXPECT_EQ(g.allocations(), mine_after_spawn);
  EXPECT_GE(dcmpc::test::global_allocation_count() - global_before, mine_after_spawn + 1);
}

// ------------------------------------------------------------------------------------------------
// Real-time paths

dcmpc::ControllerInput typical_input(int k) {
  dcmpc::ControllerInput in;
  in.time = 2.1 + k * kTick;
  in.phase = 3;
  in.phase_count = 11;
  in.double_support = false;
  in.step_adjustable = true;
  in.time_in_phase = std::fmod(k * kTick, 0.7);
  in.step_duration_ref = 0.7;
  in.dcm_error = Vec2(0.01 * std::sin(0.01 * k), -0.005);
  in.dcm_ref = Vec2(0.3, -0.05);
  in.dcm = in.dcm_ref + in.dcm_error;
  in.support_foot = Vec2(0.225, -0.11);
  in.next_foothold = Vec2(0.375, 0.11);
  in.zmp_offset_min = Vec2(-0.09, -0.065);
  in.zmp_offset_max = Vec2(0.09, 0.065);
  return in;
}

TEST(Allocations, ControllersComputeDoesNotAllocate) {
  dcmpc::AnkleParameters ap;
  ap.omega = kOmega;
  dcmpc::AnkleController ankle(ap);
  ap.law = dcmpc::AnkleLaw::kProportional;
  dcmpc::AnkleController proportional(ap);
  dcmpc::NoReactionController none;
  dcmpc::Controller* controllers[] = {&ankle, &proportional, &none};
  std::vector<dcmpc::ControllerInput> inputs;
  for (int k = 0; k < 5000; ++k) inputs.push_back(typical_input(k));
  inputs[17].dcm_error.x() = std::numeric_limits<double>::quiet_NaN();  // the invalid-input path too
  dcmpc::ControllerOutput out;
  for (dcmpc::Controller* c : controllers) {
    double sum = 0.0;
    AllocationGuard g;
    for (const auto& in : inputs) {
      c->compute(in, out);
      sum += out.zmp_offset.x();
    }
    const std::int64_t n = g.allocations();
    escape(&sum);
    EXPECT_EQ(n, 0) << c->name();
  }
}

// The measurement pattern above does catch allocating controllers (std::vector through
// operator new, an Eigen dynamic temporary through malloc).
class AllocatingController final : public dcmpc::Controller {
 public:
  const char* name() const noexcept override { return "allocating"; }
  dcmpc::Status compute(const dcmpc::ControllerInput& in, dcmpc::ControllerOutput& out) noexcept override {
    out = dcmpc::ControllerOutput{};
    std::vector<double> scratch(8, in.dcm_error.x());
    escape(scratch.data());
    if (dcmpc::test::malloc_counted()) {
      Eigen::VectorXd tmp = Eigen::VectorXd::Constant(16, in.dcm_error.y());
      escape(tmp.data());
      out.zmp_offset.y() = 0.0 * tmp.sum();
    }
    out.zmp_offset.x() = 0.0 * scratch[3];
    return dcmpc::Status::kOk;
  }
};

TEST(Allocations, MeasurementDetectsAnAllocatingController) {
  AllocatingController c;
  dcmpc::ControllerOutput out;
  const dcmpc::ControllerInput in = typical_input(3);
  AllocationGuard g;
  for (int k = 0; k < 10; ++k) c.compute(in, out);
  const std::int64_t n = g.allocations();
  EXPECT_EQ(n, dcmpc::test::malloc_counted() ? 20 : 10);
}

TEST(Allocations, PreviewStepAndZmpWindowDoNotAllocate) {
  const dcmpc::FootstepPlan plan(dcmpc::GaitParameters{}, kRobot.pelvis_width);
  dcmpc::PreviewSettings ps;
  const dcmpc::PreviewGains g1 = dcmpc::compute_preview_gains(ps, kOmega);
  Window w(g1.preview_length() + 1, 2);
  dcmpc::CartTableState s;
  int phase = 0;
  double ts = 0.0;
  Window big(3000, 2);
  AllocationGuard g;
  for (int k = 0; k < 7700; ++k) {
    if (ts + 0.5 * kTick > plan.duration(phase)) {
      ++phase;
      ts = 0.0;
    }
    dcmpc::fill_zmp_window(plan, phase, ts, kTick, kTick, Vec2(0.0, 0.0), w);
    dcmpc::preview_step(g1, w, s);
    ts += kTick;
  }
  // Blocks of a larger matrix through Eigen::Ref (no temporary copy).
  dcmpc::fill_zmp_window(plan, 2, 0.1, 0.025, kTick, Vec2(0.1, 0.0), big.topRows(65));
  const std::int64_t n = g.allocations();
  EXPECT_EQ(n, 0);
  EXPECT_NEAR(s.s(0, 0), 1.05, 0.01);  // the replay did walk
}

TEST(Allocations, DcmReferenceWindowComputeDoesNotAllocate) {
  const dcmpc::FootstepPlan plan(dcmpc::GaitParameters{}, kRobot.pelvis_width);
  dcmpc::PreviewSettings ps;
  ps.sample_time = 0.025;
  dcmpc::DcmReferenceWindow win(dcmpc::compute_preview_gains(ps, kOmega), kOmega, kTick, 0.04);
  dcmpc::HorizonReference out;
  dcmpc::CartTableState now;
  now.s << 0.2, -0.05, 0.3, 0.1, 0.0, 0.5;
  double sum = 0.0;
  AllocationGuard g;
  for (int k = 0; k < 2000; ++k) {
    const int phase = 1 + (k / 200) % 10;
    win.compute(plan, phase, (k % 200) * 0.0035, now, Vec2(0.5, 0.0), 1 + k % dcmpc::kMaxHorizon, out);
    sum += out.dcm[0].x();
  }
  const std::int64_t n = g.allocations();
  escape(&sum);
  EXPECT_EQ(n, 0);
}

// ------------------------------------------------------------------------------------------------
// The walking loop

// A controller that reads this thread's allocation counter on every call: the difference between
// the first and the last call is what the loop's ticks allocate (run()'s reset before the first
// tick and the bookkeeping after the last one are excluded). It asks for a horizon so that the
// loop also computes the DCM reference window on every tick.
class AllocationSpy final : public dcmpc::Controller {
 public:
  explicit AllocationSpy(dcmpc::Controller& inner) : inner_(inner) {}
  const char* name() const noexcept override { return "spy"; }
  int horizon_length() const noexcept override { return 20; }
  void reset() noexcept override {
    first_ = -1;
    last_ = -1;
    inner_.reset();
  }
  dcmpc::Status compute(const dcmpc::ControllerInput& in, dcmpc::ControllerOutput& out) noexcept override {
    const std::int64_t now = dcmpc::test::thread_allocation_counts().allocations;
    if (first_ < 0) first_ = now;
    last_ = now;
    return inner_.compute(in, out);
  }
  std::int64_t between_first_and_last_call() const { return last_ - first_; }

 private:
  dcmpc::Controller& inner_;
  std::int64_t first_ = -1, last_ = -1;
};

struct RunAllocations {
  std::int64_t first_run = 0;     // whole run() on a fresh simulation
  std::int64_t second_run = 0;    // whole run() again
  std::int64_t ticks_first = 0;   // between the first and the last controller call, first run
  std::int64_t ticks_second = 0;
};

RunAllocations measure_walk(int steps) {
  dcmpc::AnkleParameters ap;
  ap.omega = kOmega;
  dcmpc::AnkleController ankle(ap);
  AllocationSpy spy(ankle);
  dcmpc::GaitParameters gait;
  gait.number_of_steps = steps;
  dcmpc::PushParameters push;  // a push, so that the disturbance path runs too
  push.force = Vec2(60.0, 20.0);
  push.step = 1;
  dcmpc::WalkingSimulation sim(kRobot, gait, {push}, dcmpc::LoopSettings{}, spy);
  RunAllocations r;
  {
    AllocationGuard g;
    sim.run();
    r.first_run = g.allocations();
  }
  r.ticks_first = spy.between_first_and_last_call();
  {
    AllocationGuard g;
    sim.run();
    r.second_run = g.allocations();
  }
  r.ticks_second = spy.between_first_and_last_call();
  EXPECT_TRUE(sim.summary().recovered()) << steps << " steps";
  EXPECT_EQ(sim.summary().phase_start_times.size(), static_cast<size_t>(steps + 3));
  return r;
}

// The constructor reserves phase_start_times (phase_count + 1 entries) and every other buffer is
// sized at construction, so a run allocates nothing, and in particular the count does not grow
// with the number of ticks (3-step walk: 4200 ticks, 8-step walk: 7700 ticks).
// Measured with the current core: first run 4 (3 steps) vs 5 (8 steps) allocations, of which 3
// vs 4 during the ticks; every later run 1. They all come from phase_start_times: reset() does
// `const auto starts = std::move(summary_.phase_start_times); ... = std::move(starts);`, and
// moving from a const object copies, so the reserved capacity is lost (first run: capacity 0,
// push_back grows 1, 2, 4, 8, 16 at the phase changes; later runs: one exact-size copy).
TEST(Allocations, WalkingSimulationRunDoesNotAllocatePerTick) {
  const RunAllocations short_walk = measure_walk(3);
  const RunAllocations long_walk = measure_walk(8);
  std::cout << "[ allocations run() ] 3 steps: first run " << short_walk.first_run << " (ticks "
            << short_walk.ticks_first << "), second run " << short_walk.second_run << " (ticks "
            << short_walk.ticks_second << "); 8 steps: first run " << long_walk.first_run << " (ticks "
            << long_walk.ticks_first << "), second run " << long_walk.second_run << " (ticks "
            << long_walk.ticks_second << ")\n";
  RecordProperty("allocs_run1_3steps", static_cast<int>(short_walk.first_run));
  RecordProperty("allocs_run1_8steps", static_cast<int>(long_walk.first_run));
  RecordProperty("allocs_run2_3steps", static_cast<int>(short_walk.second_run));
  RecordProperty("allocs_run2_8steps", static_cast<int>(long_walk.second_run));
  EXPECT_EQ(short_walk.first_run, long_walk.first_run) << "allocations grow with the walk length";
  EXPECT_EQ(short_walk.second_run, long_walk.second_run) << "allocations grow with the walk length";
  EXPECT_EQ(short_walk.ticks_first, 0);
  EXPECT_EQ(long_walk.ticks_first, 0);
  EXPECT_EQ(short_walk.ticks_second, 0);
  EXPECT_EQ(long_walk.ticks_second, 0);
  EXPECT_EQ(long_walk.first_run, 0);
  EXPECT_EQ(long_walk.second_run, 0);
}

// LoopSettings::retimed_reference: the phase's nominal continuation runs in the walker's own state;
// the ticks (re-anchoring at a re-timed touchdown, the held CMP past a nominal end) allocate nothing. The
// NMPC shortens the pushed step here (checked), so the re-anchoring path runs.
TEST(Allocations, RetimedReferenceDoesNotAllocatePerTick) {
  dcmpc::NmpcParameters p;
  p.omega = kOmega;
  p.cmp_per_hip_accel = Vec2(kRobot.cmp_per_roll_accel(), kRobot.cmp_per_pitch_accel());
  p.limits.zmp_offset_max = Vec2(0.5 * kRobot.foot_length, 0.5 * kRobot.foot_width);
  dcmpc::NmpcController nmpc(p);
  dcmpc::LoopSettings settings;
  settings.retimed_reference = true;
  dcmpc::PushParameters push;
  push.force = Vec2(400.0, 0.0);
  push.step = 2;
  dcmpc::WalkingSimulation sim(kRobot, dcmpc::GaitParameters{}, {push}, settings, nmpc);
  sim.run();  // first run: warm-up
  AllocationGuard g;
  sim.run();
  const std::int64_t allocations = g.allocations();
  ASSERT_TRUE(sim.summary().recovered());
  const auto& starts = sim.summary().phase_start_times;
  const dcmpc::FootstepPlan nominal(dcmpc::GaitParameters{}, kRobot.pelvis_width);
  bool retimed = false;
  for (size_t q = 1; q < starts.size(); ++q)
    retimed = retimed || std::abs(starts[q] - nominal.nominal_start_time(static_cast<int>(q))) > 0.0015;
  EXPECT_TRUE(retimed) << "the NMPC did not change a step time";
  EXPECT_EQ(allocations, 0) << "allocations in a whole run";
}

// A body's walk reports its measured landing and touchdown to the walker on every single-support tick
// (Walker::set_landed_foothold, Walker::touch_down): the ticks allocate nothing (the walker is built
// and reset outside the count; its phase_start_times capacity is reserved at construction).
TEST(Allocations, WalkerLandedFootholdAndTouchDownDoNotAllocate) {
  dcmpc::AnkleParameters ap;
  ap.omega = kOmega;
  dcmpc::AnkleController ankle(ap);
  dcmpc::GaitParameters gait;
  gait.number_of_steps = 4;
  const dcmpc::LoopSettings settings;
  dcmpc::Walker walker(kRobot, gait, settings, ankle);
  dcmpc::LipfmPlant plant(kRobot);
  plant.state().com = gait.origin;
  long ticks = 0, accepted = 0, touchdowns = 0;
  double sum = 0.0;
  AllocationGuard g;
  for (long k = 0; k < walker.max_ticks(); ++k) {
    if (k > 0 && walker.set_landed_foothold(walker.targets().swing_target + Vec2(0.003, -0.002)) ==
                     dcmpc::Status::kOk)
      ++accepted;
    if (k > 0 && walker.time_in_phase() >= 0.6 * walker.step_duration() &&
        walker.touch_down(0.5) == dcmpc::Status::kOk)
      ++touchdowns;
    if (!walker.begin_tick()) break;
    const dcmpc::WalkerTargets& w = walker.update(plant.dcm(), plant.state().torso_angle, plant.state().torso_velocity);
    plant.step_com(w.cmp, settings.tick);
    plant.step_torso(w.hip_accel, settings.tick);
    sum += w.cmp.x();
    ++ticks;
  }
  const std::int64_t n = g.allocations();
  escape(&sum);
  EXPECT_TRUE(walker.stats().finished);
  EXPECT_GT(ticks, 1000);
  EXPECT_GT(accepted, 100);
  EXPECT_GE(touchdowns, 4);
  EXPECT_EQ(n, 0);
}

}  // namespace
