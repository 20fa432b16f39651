// libFuzzer harness for the controllers' real-time entry (Controller::compute): bytes -> a
// sequence of 1..4 ControllerInputs (fields of a plausible single-support state, each kept,
// replaced by raw bytes, scaled, or set to a special value: NaN, +-inf, 0, huge, tiny) with a
// horizon reference -> NmpcController (consistent/riccati, consistent/proxqp, reference/riccati,
// consistent/riccati with a 1 ns time budget),
// BaselineController, AnkleController. Every output must be finite, carry a valid status and
// stay inside the controller's limits (the contract in docs/input-contract.md); a violation
// aborts with a message (libFuzzer records the input).
//   build: scripts/fuzz (clang, -fsanitize=fuzzer,address,undefined); replay without libFuzzer:
//   fuzz_controller_replay FILE|DIR ... (fuzz/replay_main.cpp, used by ctest for fuzz/regressions)
#include "dcmpc/controllers/ankle.hpp"
#include "dcmpc/controllers/baseline.hpp"
#include "dcmpc/controllers/nmpc/nmpc_controller.hpp"
#include "dcmpc/controllers/zmp_range.hpp"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>

using namespace dcmpc;

namespace {

class Bytes {
 public:
  Bytes(const uint8_t* d, size_t n) : d_(d), n_(n) {}
  uint8_t byte() { return i_ < n_ ? d_[i_++] : 0; }
  double raw_double() {
    uint64_t u = 0;
    for (int k = 0; k < 8; ++k) u |= static_cast<uint64_t>(byte()) << (8 * k);
    double v;
    std::memcpy(&v, &u, sizeof v);
    return v;
  }
  bool empty() const { return i_ >= n_; }

 private:
  const uint8_t* d_;
  size_t n_;
  size_t i_ = 0;
};

double special(uint8_t k) {
  static const double values[] = {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                                  -std::numeric_limits<double>::infinity(), 0.0, -0.0, 1e308, -1e308, 1e-308,
                                  std::numeric_limits<double>::denorm_min(), 1e7, -1e7, 100.0, -100.0, 10.0, 1.0, -1.0};
  return values[k % 16];
}

// One mutation of a field: keep, raw bytes, scale, offset, special value.
double mutate(Bytes& b, double v) {
  const uint8_t sel = b.byte();
  switch (sel % 8) {
    case 0: case 1: case 2: return v;
    case 3: return b.raw_double();
    case 4: return v * (static_cast<double>(static_cast<int8_t>(b.byte())) / 16.0);
    case 5: return v + static_cast<double>(static_cast<int8_t>(b.byte())) / 64.0;
    case 6: return v + static_cast<double>(static_cast<int8_t>(b.byte())) * 1e-3;
    default: return special(b.byte());
  }
}
void mutate2(Bytes& b, Vec2& v) {
  v.x() = mutate(b, v.x());
  v.y() = mutate(b, v.y());
}
int mutate_int(Bytes& b, int v, int span) {
  const uint8_t sel = b.byte();
  if (sel % 4 != 3) return v;
  return v + static_cast<int>(static_cast<int8_t>(b.byte())) % span;
}

constexpr int kH = 15;
constexpr double kStage = 0.025;

// A plausible input: single support of phase 5 of an 11-phase walk, pushed forward.
void base_input(ControllerInput& in, HorizonReference& h, double ts) {
  in = ControllerInput{};
  in.time = 3.5 + ts;
  in.phase = 5;
  in.phase_count = 11;
  in.double_support = false;
  in.step_adjustable = true;
  in.time_in_phase = ts;
  in.step_duration_ref = 0.7;
  in.dcm_ref = Vec2(0.6 + 0.2 * ts, 0.05);
  in.dcm = in.dcm_ref + Vec2(0.08, -0.01);
  in.dcm_error = in.dcm - in.dcm_ref;
  in.support_foot = Vec2(0.6, 0.11);
  in.next_foothold = Vec2(0.75, -0.11);
  in.zmp_offset_min = Vec2(-0.09, -0.065);
  in.zmp_offset_max = Vec2(0.09, 0.065);
  in.torso_angle = Vec2(0.01, -0.02);
  in.torso_velocity = Vec2(0.1, -0.2);
  in.torso_accel_min = Vec2(-17.4, -17.4);
  in.torso_accel_max = Vec2(17.4, 17.4);
  in.control_period = 0.001;
  h = HorizonReference{};
  h.length = kH;
  h.stage_time = kStage;
  double tau = ts;
  int q = 5;
  for (int j = 0; j < kH; ++j) {
    if (tau >= 0.7) { tau -= 0.7; ++q; }
    const size_t i = static_cast<size_t>(j);
    h.phase[i] = q;
    h.time_in_phase[i] = tau;
    h.step_duration[i] = 0.7;
    h.dcm[i] = in.dcm_ref + Vec2(0.2 * kStage * j, 0.0);
    h.foothold[i] = q == 5 ? in.support_foot : in.next_foothold;
    tau += kStage;
  }
  in.horizon = &h;
}

void mutate_input(Bytes& b, ControllerInput& in, HorizonReference& h) {
  in.time = mutate(b, in.time);
  in.phase = mutate_int(b, in.phase, 16);
  in.phase_count = mutate_int(b, in.phase_count, 16);
  const uint8_t flags = b.byte();
  if (flags & 0x80) {
    in.double_support = flags & 1;
    in.step_adjustable = flags & 2;
  }
  in.time_in_phase = mutate(b, in.time_in_phase);
  in.step_duration_ref = mutate(b, in.step_duration_ref);
  mutate2(b, in.dcm_error);
  mutate2(b, in.dcm);
  mutate2(b, in.dcm_ref);
  mutate2(b, in.support_foot);
  mutate2(b, in.next_foothold);
  mutate2(b, in.zmp_offset_min);
  mutate2(b, in.zmp_offset_max);
  mutate2(b, in.torso_angle);
  mutate2(b, in.torso_velocity);
  mutate2(b, in.torso_accel_min);
  mutate2(b, in.torso_accel_max);
  mutate2(b, in.hip_accel_min);
  mutate2(b, in.hip_accel_max);
  mutate2(b, in.previous_step_position_change);
  in.previous_step_time_change = mutate(b, in.previous_step_time_change);
  in.control_period = mutate(b, in.control_period);
  const uint8_t hsel = b.byte();
  if (hsel % 16 == 15) in.horizon = nullptr;
  else if (hsel % 16 == 14) h.length = mutate_int(b, h.length, 80);
  h.stage_time = mutate(b, h.stage_time);
  // a few stages
  for (int k = 0; k < 3; ++k) {
    const size_t i = static_cast<size_t>(b.byte() % kMaxHorizon);
    mutate2(b, h.dcm[i]);
    mutate2(b, h.foothold[i]);
    h.phase[i] = mutate_int(b, h.phase[i], 16);
    h.time_in_phase[i] = mutate(b, h.time_in_phase[i]);
    h.step_duration[i] = mutate(b, h.step_duration[i]);
  }
  // the loop's delta u interval (last, so that the older corpus keeps its meaning)
  mutate2(b, in.step_position_change_min);
  mutate2(b, in.step_position_change_max);
}

[[noreturn]] void fail(const char* who, const char* what, const ControllerOutput& o) {
  std::fprintf(stderr, "fuzz_controller: %s: %s (status %s, zmp %g %g, du %g %g, dT %g, hip %g %g)\n", who, what,
               to_string(o.status), o.zmp_offset.x(), o.zmp_offset.y(), o.step_position_change.x(),
               o.step_position_change.y(), o.step_time_change, o.hip_acceleration.x(), o.hip_acceleration.y());
  std::abort();
}

bool finite2(const Vec2& v) { return std::isfinite(v.x()) && std::isfinite(v.y()); }

void check(const char* who, const ControllerInput& in, const ControllerOutput& o, Status returned, const NmpcLimits* L,
           const Controller* hip_relative = nullptr) {
  const double tol = 1e-9;
  if (returned != o.status) fail(who, "returned status differs from out.status", o);
  const int st = static_cast<int>(o.status);
  if (st < 0 || st >= kStatusCount) fail(who, "invalid status", o);
  if (!finite2(o.zmp_offset) || !finite2(o.hip_acceleration) || !finite2(o.step_position_change) ||
      !std::isfinite(o.step_time_change) || !finite2(o.dcm_offset_change))
    fail(who, "non-finite command", o);
  if (!input_is_valid(in) && o.status != Status::kInvalidInput) fail(who, "invalid input not reported", o);
  // validate(): an explanation exactly when the input is invalid, written without overrunning
  char message[64];
  message[sizeof message - 1] = 'z';
  const InputCheck ic = validate(in);
  const int length = ic.format(message, sizeof message - 1);
  if (ic.ok() != (length == 0) || message[sizeof message - 1] != 'z') fail(who, "validate() message", o);
  if (L) {
    // the foot limit, or in double support the support region between the feet when it is a
    // valid one (control_zmp_range; also the fallback's range on an invalid input)
    Vec2 lo, hi;
    control_zmp_range(in, L->zmp_offset_max, false, lo, hi);
    lo = lo.cwiseMin(-L->zmp_offset_max);
    hi = hi.cwiseMax(L->zmp_offset_max);
    if ((o.zmp_offset.array() < lo.array() - tol).any() || (o.zmp_offset.array() > hi.array() + tol).any())
      fail(who, "zmp_offset beyond limit", o);
    if ((o.step_position_change.cwiseAbs().array() > L->step_position_change_max.array() + tol).any())
      fail(who, "step_position_change beyond limit", o);
    if (o.step_time_change < L->step_time_change_min - tol || o.step_time_change > L->step_time_change_max + tol)
      fail(who, "step_time_change beyond limit", o);
    // the NMPC bounds its hip command by the limit; the baseline's command is relative to the
    // return PD the loop adds, so it is bounded by the interval of the input instead
    if (!hip_relative && (o.hip_acceleration.cwiseAbs().array() > L->hip_accel_max.array() + tol).any())
      fail(who, "hip_acceleration beyond limit", o);
  }
  if (hip_relative && input_is_valid(in)) {
    Vec2 hlo, hhi;  // the torso's interval minus the controller's return PD
    hip_relative->hip_interval(in, hlo, hhi);
    if ((o.hip_acceleration.array() < hlo.array() - tol).any() || (o.hip_acceleration.array() > hhi.array() + tol).any())
      fail(who, "hip_acceleration outside the input's interval", o);
  }
  if (input_is_valid(in) && L == nullptr) {  // ankle: inside the support region it was given
    if ((o.zmp_offset.array() < in.zmp_offset_min.array() - tol).any() ||
        (o.zmp_offset.array() > in.zmp_offset_max.array() + tol).any())
      fail(who, "zmp_offset outside the support region", o);
  }
}

// a wall-clock budget smaller than one QP: time_budget_exceeded with the first feasible iterate
NmpcParameters budget_1ns() {
  NmpcParameters p;
  p.time_budget = 1e-9;
  return p;
}

struct Controllers {
  NmpcParameters consistent{};
  NmpcParameters reference = NmpcParameters::reference_defaults();
  BaselineParameters baseline{};
  NmpcParameters budgeted = budget_1ns();
  std::unique_ptr<NmpcController> riccati, proxqp, ref, budget;
  std::unique_ptr<BaselineController> base;
  std::unique_ptr<AnkleController> ankle;
  Controllers() {
    reference.horizon = kH;
    riccati = std::make_unique<NmpcController>(consistent, QpBackend::kRiccati);
    proxqp = std::make_unique<NmpcController>(consistent, QpBackend::kProxQp);
    ref = std::make_unique<NmpcController>(reference, QpBackend::kRiccati);
    budget = std::make_unique<NmpcController>(budgeted, QpBackend::kRiccati);
    base = std::make_unique<BaselineController>(baseline);
    ankle = std::make_unique<AnkleController>(AnkleParameters{});
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static Controllers c;
  Bytes b(data, size);
  const uint8_t head = b.byte();
  const int calls = 1 + head % 4;
  const bool use_proxqp = (head & 0x70) == 0x70;  // ProxQP is slow (dense, ~100x under ASan): 1/8 of the inputs
  c.riccati->reset();
  c.proxqp->reset();
  c.ref->reset();
  c.budget->reset();
  c.base->reset();
  ControllerInput in;
  HorizonReference h;
  for (int k = 0; k < calls; ++k) {
    base_input(in, h, 0.1 + 0.001 * k);
    if (k > 0 || !(head & 0x20)) mutate_input(b, in, h);
    ControllerOutput o;
    Status s = c.riccati->compute(in, o);
    check("nmpc/riccati", in, o, s, &c.consistent.limits);
    if (use_proxqp) {
      s = c.proxqp->compute(in, o);
      check("nmpc/proxqp", in, o, s, &c.consistent.limits);
    }
    s = c.ref->compute(in, o);
    check("nmpc/reference", in, o, s, &c.reference.limits);
    s = c.budget->compute(in, o);
    check("nmpc/budget", in, o, s, &c.budgeted.limits);
    s = c.base->compute(in, o);
    check("baseline", in, o, s, &c.baseline.limits, c.base.get());
    s = c.ankle->compute(in, o);
    check("ankle", in, o, s, nullptr);
    if (b.empty()) break;
  }
  return 0;
}
