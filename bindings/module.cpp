// nanobind module dcmpc._core: a thin translation layer (numpy in/out), no logic.
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include "dcmpc/controllers/ankle.hpp"
#include "dcmpc/controllers/baseline.hpp"
#include "dcmpc/controllers/no_reaction.hpp"
#include "dcmpc/controllers/switching.hpp"
#include "dcmpc/controllers/nmpc/formulation.hpp"
#include "dcmpc/controllers/nmpc/nmpc_controller.hpp"
#include "dcmpc/simulation/fault_injection.hpp"
#include "dcmpc/simulation/presets.hpp"
#include "dcmpc/simulation/recording_controller.hpp"
#include "dcmpc/pattern/footstep_plan.hpp"
#include "dcmpc/pattern/preview_control.hpp"
#include "dcmpc/simulation/walking_loop.hpp"
#include "dcmpc/simulation/walker.hpp"

#include <cmath>
#include <cstring>
#include <type_traits>
#include <nanobind/stl/unique_ptr.h>

namespace nb = nanobind;
using namespace nb::literals;
using namespace dcmpc;

namespace {

nb::ndarray<nb::numpy, double, nb::ndim<2>> log_array(const SignalLog& log) {
  const size_t rows = static_cast<size_t>(log.rows()), cols = static_cast<size_t>(log.channel_count());
  double* buf = new double[std::max<size_t>(rows * cols, 1)];
  if (rows * cols) std::memcpy(buf, log.data(), rows * cols * sizeof(double));
  nb::capsule owner(buf, [](void* p) noexcept { delete[] static_cast<double*>(p); });
  return nb::ndarray<nb::numpy, double, nb::ndim<2>>(buf, {rows, cols}, owner);
}

Eigen::MatrixX2d footholds(const FootstepPlan& plan) {
  Eigen::MatrixX2d m(plan.phase_count(), 2);
  for (int j = 0; j < plan.phase_count(); ++j) m.row(j) = plan.foothold(j).transpose();
  return m;
}

nb::dict summary_dict(const SimulationSummary& s) {
  nb::dict d;
  d["finished"] = s.finished;
  d["fell"] = s.fell;
  d["recovered"] = s.recovered();
  d["push_complete"] = s.push_complete;
  d["came_to_rest"] = s.came_to_rest;
  d["standing_time_s"] = s.standing_time;
  d["final_dcm_error_m"] = std::vector<double>{s.final_dcm_error.x(), s.final_dcm_error.y()};
  d["planned_impulse_Ns"] = std::vector<double>{s.planned_impulse.x(), s.planned_impulse.y()};
  d["fall_time_s"] = s.fall_time < 0.0 ? nb::none() : nb::cast(s.fall_time);
  d["end_time_s"] = s.end_time;
  d["max_dcm_error_m"] = s.max_dcm_error;
  d["ticks"] = s.ticks;
  d["controller_calls"] = s.controller_calls;
  d["zmp_outside_support_ticks"] = s.zmp_outside_ticks;
  d["cmp_outside_support_ticks"] = s.cmp_outside_ticks;
  d["first_cmp_outside_support_time_s"] = s.first_cmp_outside_time < 0.0 ? nb::none() : nb::cast(s.first_cmp_outside_time);
  nb::dict st;
  for (int i = 0; i < kStatusCount; ++i) st[to_string(static_cast<Status>(i))] = s.status_counts[i];
  d["status_counts"] = st;
  d["applied_impulse_Ns"] = std::vector<double>{s.applied_impulse.x(), s.applied_impulse.y()};
  d["push_start_time_s"] = s.push_start_time < 0.0 ? nb::none() : nb::cast(s.push_start_time);
  d["max_solve_time_us"] = s.max_solve_time_us;
  d["phase_start_times_s"] = s.phase_start_times;
  return d;
}


// ---- single-problem access (numpy dicts <-> ControllerInput) --------------------------------
nb::dict input_dict(const ControllerInput& in, const HorizonReference* h) {
  nb::dict d;
  d["time"] = in.time;
  d["phase"] = in.phase;
  d["phase_count"] = in.phase_count;
  d["double_support"] = in.double_support;
  d["step_adjustable"] = in.step_adjustable;
  d["time_in_phase"] = in.time_in_phase;
  d["step_duration_ref"] = in.step_duration_ref;
  d["dcm_error"] = Eigen::Vector2d(in.dcm_error);
  d["dcm"] = Eigen::Vector2d(in.dcm);
  d["dcm_ref"] = Eigen::Vector2d(in.dcm_ref);
  d["support_foot"] = Eigen::Vector2d(in.support_foot);
  d["next_foothold"] = Eigen::Vector2d(in.next_foothold);
  d["zmp_offset_min"] = Eigen::Vector2d(in.zmp_offset_min);
  d["zmp_offset_max"] = Eigen::Vector2d(in.zmp_offset_max);
  d["torso_angle"] = Eigen::Vector2d(in.torso_angle);
  d["torso_velocity"] = Eigen::Vector2d(in.torso_velocity);
  d["torso_accel_min"] = Eigen::Vector2d(in.torso_accel_min);
  d["torso_accel_max"] = Eigen::Vector2d(in.torso_accel_max);
  d["hip_accel_min"] = Eigen::Vector2d(in.hip_accel_min);
  d["hip_accel_max"] = Eigen::Vector2d(in.hip_accel_max);
  d["previous_step_position_change"] = Eigen::Vector2d(in.previous_step_position_change);
  d["previous_step_time_change"] = in.previous_step_time_change;
  d["step_position_change_min"] = Eigen::Vector2d(in.step_position_change_min);
  d["step_position_change_max"] = Eigen::Vector2d(in.step_position_change_max);
  d["swing_yaw"] = in.swing_yaw;
  d["control_period"] = in.control_period;
  if (h) {
    const int n = h->length;
    Eigen::MatrixX2d dcm(n, 2), foot(n, 2);
    Eigen::VectorXi phase(n);
    Eigen::VectorXd tau(n), T(n);
    Eigen::Matrix<bool, Eigen::Dynamic, 1> ds(n);
    for (int j = 0; j < n; ++j) {
      dcm.row(j) = h->dcm[static_cast<size_t>(j)].transpose();
      foot.row(j) = h->foothold[static_cast<size_t>(j)].transpose();
      phase[j] = h->phase[static_cast<size_t>(j)];
      tau[j] = h->time_in_phase[static_cast<size_t>(j)];
      T[j] = h->step_duration[static_cast<size_t>(j)];
      ds[j] = h->double_support[static_cast<size_t>(j)];
    }
    d["horizon_stage_time"] = h->stage_time;
    d["horizon_dcm"] = dcm;
    d["horizon_foothold"] = foot;
    d["horizon_phase"] = phase;
    d["horizon_time_in_phase"] = tau;
    d["horizon_step_duration"] = T;
    d["horizon_double_support"] = ds;
    if (h->phase_table_length > 0) {  // the phase table (the NMPC's multi-step lookahead)
      const int m = std::clamp(h->phase_table_length, 0, kMaxPhaseTable);
      Eigen::MatrixX2d pf(m, 2);
      Eigen::VectorXd pT(m);
      Eigen::Matrix<bool, Eigen::Dynamic, 1> pds(m);
      for (int k = 0; k < m; ++k) {
        pf.row(k) = h->phase_foothold[static_cast<size_t>(k)].transpose();
        pT[k] = h->phase_duration[static_cast<size_t>(k)];
        pds[k] = h->phase_double_support[static_cast<size_t>(k)];
      }
      d["horizon_phase_foothold"] = pf;
      d["horizon_phase_duration"] = pT;
      d["horizon_phase_double_support"] = pds;
    }
  }
  return d;
}

template <typename T>
const char* expected_type() {
  if constexpr (std::is_same_v<T, bool>) return "true or false";
  else if constexpr (std::is_same_v<T, int>) return "an integer";
  else if constexpr (std::is_same_v<T, double>) return "a number";
  else if constexpr (std::is_same_v<T, Eigen::Vector2d>) return "an array of 2 numbers";
  else if constexpr (std::is_same_v<T, Eigen::MatrixX2d>) return "an (n, 2) array of numbers";
  else if constexpr (std::is_same_v<T, Eigen::VectorXi>) return "a 1-D array of integers";
  else if constexpr (std::is_same_v<T, Eigen::Matrix<bool, Eigen::Dynamic, 1>>) return "a 1-D array of true/false";
  else return "a 1-D array of numbers";
}

// A field of a problem dict; a value of the wrong type or shape is a ValueError naming the key.
template <typename T>
T cast_field(const nb::dict& d, const char* key) {
  try {
    return nb::cast<T>(d[key]);
  } catch (const std::exception&) {
    throw nb::value_error((std::string("problem.") + key + ": must be " + expected_type<T>()).c_str());
  }
}

template <typename T>
T get(const nb::dict& d, const char* key, T fallback) {
  return d.contains(key) ? cast_field<T>(d, key) : fallback;
}

void input_from_dict(const nb::dict& d, ControllerInput& in, HorizonReference& h) {
  for (auto item : d) {
    const std::string k = nb::cast<std::string>(item.first);
    static const char* known[] = {"time", "phase", "phase_count", "double_support", "step_adjustable", "time_in_phase",
                                  "step_duration_ref", "dcm_error", "dcm", "dcm_ref", "support_foot", "next_foothold",
                                  "zmp_offset_min", "zmp_offset_max", "torso_angle", "torso_velocity", "torso_accel_min", "torso_accel_max", "hip_accel_min",
                                  "hip_accel_max", "previous_step_position_change", "previous_step_time_change", "swing_yaw", "control_period",
                                  "step_position_change_min", "step_position_change_max", "horizon_stage_time", "horizon_dcm",
                                  "horizon_foothold", "horizon_phase", "horizon_time_in_phase", "horizon_step_duration",
                                  "horizon_double_support", "horizon_phase_foothold", "horizon_phase_duration",
                                  "horizon_phase_double_support",
                                  // not an input field: the recording NMPC's disturbance estimate
                                  // (RecordedProblem), given back by _core.bench_controller
                                  "disturbance_estimate"};
    bool ok = false;
    for (const char* q : known) ok = ok || k == q;
    if (!ok) throw nb::value_error(("problem: unknown key '" + k + "'").c_str());
  }
  in.time = get(d, "time", in.time);
  in.phase = get(d, "phase", in.phase);
  in.phase_count = get(d, "phase_count", in.phase_count);
  in.double_support = get(d, "double_support", in.double_support);
  in.step_adjustable = get(d, "step_adjustable", in.step_adjustable);
  in.time_in_phase = get(d, "time_in_phase", in.time_in_phase);
  in.step_duration_ref = get(d, "step_duration_ref", in.step_duration_ref);
  in.dcm_error = get<Eigen::Vector2d>(d, "dcm_error", in.dcm_error);
  in.dcm = get<Eigen::Vector2d>(d, "dcm", in.dcm);
  in.dcm_ref = get<Eigen::Vector2d>(d, "dcm_ref", in.dcm_ref);
  in.support_foot = get<Eigen::Vector2d>(d, "support_foot", in.support_foot);
  in.next_foothold = get<Eigen::Vector2d>(d, "next_foothold", in.next_foothold);
  in.zmp_offset_min = get<Eigen::Vector2d>(d, "zmp_offset_min", in.zmp_offset_min);
  in.zmp_offset_max = get<Eigen::Vector2d>(d, "zmp_offset_max", in.zmp_offset_max);
  in.torso_angle = get<Eigen::Vector2d>(d, "torso_angle", in.torso_angle);
  in.torso_velocity = get<Eigen::Vector2d>(d, "torso_velocity", in.torso_velocity);
  in.torso_accel_min = get<Eigen::Vector2d>(d, "torso_accel_min", in.torso_accel_min);
  in.torso_accel_max = get<Eigen::Vector2d>(d, "torso_accel_max", in.torso_accel_max);
  in.hip_accel_min = get<Eigen::Vector2d>(d, "hip_accel_min", in.hip_accel_min);
  in.hip_accel_max = get<Eigen::Vector2d>(d, "hip_accel_max", in.hip_accel_max);
  in.previous_step_position_change = get<Eigen::Vector2d>(d, "previous_step_position_change", in.previous_step_position_change);
  in.previous_step_time_change = get(d, "previous_step_time_change", in.previous_step_time_change);
  in.step_position_change_min = get<Eigen::Vector2d>(d, "step_position_change_min", in.step_position_change_min);
  in.step_position_change_max = get<Eigen::Vector2d>(d, "step_position_change_max", in.step_position_change_max);
  in.swing_yaw = get(d, "swing_yaw", in.swing_yaw);
  in.control_period = get(d, "control_period", in.control_period);
  in.horizon = nullptr;
  if (d.contains("horizon_dcm")) {
    const Eigen::MatrixX2d dcm = cast_field<Eigen::MatrixX2d>(d, "horizon_dcm");
    const int n = static_cast<int>(dcm.rows());
    if (n < 1 || n > kMaxHorizon) throw nb::value_error("problem.horizon_dcm: must have 1..64 rows");
    const Eigen::MatrixX2d foot = cast_field<Eigen::MatrixX2d>(d, "horizon_foothold");
    const Eigen::VectorXi phase = cast_field<Eigen::VectorXi>(d, "horizon_phase");
    const Eigen::VectorXd tau = cast_field<Eigen::VectorXd>(d, "horizon_time_in_phase");
    const Eigen::VectorXd T = cast_field<Eigen::VectorXd>(d, "horizon_step_duration");
    if (foot.rows() != n || phase.size() != n || tau.size() != n || T.size() != n)
      throw nb::value_error("problem.horizon_*: all horizon arrays must have the same length");
    using Bools = Eigen::Matrix<bool, Eigen::Dynamic, 1>;
    const Bools ds = d.contains("horizon_double_support") ? cast_field<Bools>(d, "horizon_double_support")
                                                          : Bools::Zero(n).eval();
    if (ds.size() != n) throw nb::value_error("problem.horizon_double_support: must have one entry per horizon stage");
    h.length = n;
    h.stage_time = get(d, "horizon_stage_time", 0.025);
    for (int j = 0; j < n; ++j) {
      h.dcm[static_cast<size_t>(j)] = dcm.row(j).transpose();
      h.foothold[static_cast<size_t>(j)] = foot.row(j).transpose();
      h.phase[static_cast<size_t>(j)] = phase[j];
      h.time_in_phase[static_cast<size_t>(j)] = tau[j];
      h.step_duration[static_cast<size_t>(j)] = T[j];
      h.double_support[static_cast<size_t>(j)] = ds[j];
    }
    // optional phase table (the NMPC's multi-step lookahead): foothold and duration together
    h.phase_table_length = 0;
    if (d.contains("horizon_phase_foothold") || d.contains("horizon_phase_duration")) {
      const Eigen::MatrixX2d pf = cast_field<Eigen::MatrixX2d>(d, "horizon_phase_foothold");
      const Eigen::VectorXd pT = cast_field<Eigen::VectorXd>(d, "horizon_phase_duration");
      const int m = static_cast<int>(pT.size());
      if (m > kMaxPhaseTable || pf.rows() != m)
        throw nb::value_error("problem.horizon_phase_foothold/horizon_phase_duration: must have the same number of "
                              "rows, at most 8");
      const Bools pds = d.contains("horizon_phase_double_support")
                            ? cast_field<Bools>(d, "horizon_phase_double_support") : Bools::Zero(m).eval();
      if (pds.size() != m)
        throw nb::value_error("problem.horizon_phase_double_support: must have one entry per phase-table row");
      h.phase_table_length = m;
      for (int k = 0; k < m; ++k) {
        h.phase_foothold[static_cast<size_t>(k)] = pf.row(k).transpose();
        h.phase_duration[static_cast<size_t>(k)] = pT[k];
        h.phase_double_support[static_cast<size_t>(k)] = pds[k];
      }
    }
    in.horizon = &h;
  }
}

nb::dict output_dict(const ControllerOutput& o) {
  nb::dict d;
  d["zmp_offset"] = Eigen::Vector2d(o.zmp_offset);
  d["hip_acceleration"] = Eigen::Vector2d(o.hip_acceleration);
  d["step_position_change"] = Eigen::Vector2d(o.step_position_change);
  d["step_time_change"] = o.step_time_change;
  d["dcm_offset_change"] = Eigen::Vector2d(o.dcm_offset_change);
  d["status"] = std::string(to_string(o.status));
  d["sqp_iterations"] = o.sqp_iterations;
  d["qp_iterations"] = o.qp_iterations;
  return d;
}


// ---- bound classes: ControllerInput (owning its horizon), reprs, the Walker's target row ----
// The C++ ControllerInput points to a HorizonReference it does not own; the Python class owns one.
struct BoundInput : ControllerInput {
  HorizonReference horizon_storage;
  bool has_horizon = false;
  const ControllerInput& get() {
    horizon = has_horizon ? &horizon_storage : nullptr;
    return *this;
  }
};

BoundInput bound_input(const ControllerInput& in, const HorizonReference* h) {
  BoundInput b;
  static_cast<ControllerInput&>(b) = in;
  if (h) b.horizon_storage = *h, b.has_horizon = true;
  b.horizon = nullptr;
  return b;
}

// A problem given as a ControllerInput or as a problem dict (the older form): into (in, h).
void read_problem(nb::handle problem, ControllerInput& in, HorizonReference& h) {
  if (nb::isinstance<BoundInput>(problem)) {
    BoundInput& b = nb::cast<BoundInput&>(problem);
    in = b;
    if (b.has_horizon) h = b.horizon_storage;
    in.horizon = b.has_horizon ? &h : nullptr;
  } else if (nb::isinstance<nb::dict>(problem)) {
    input_from_dict(nb::borrow<nb::dict>(problem), in, h);
  } else {
    throw nb::type_error("problem: must be a dcmpc._core.ControllerInput or a dict of its fields");
  }
}

Eigen::MatrixX2d stage_rows(const std::array<Vec2, kMaxHorizon>& a, int n) {
  Eigen::MatrixX2d m(n, 2);
  for (int j = 0; j < n; ++j) m.row(j) = a[static_cast<size_t>(j)].transpose();
  return m;
}
template <typename T>
Eigen::Matrix<T, Eigen::Dynamic, 1> stage_values(const std::array<T, kMaxHorizon>& a, int n) {
  Eigen::Matrix<T, Eigen::Dynamic, 1> v(n);
  for (int j = 0; j < n; ++j) v[j] = a[static_cast<size_t>(j)];
  return v;
}

std::string fmt2(const Vec2& v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "[%.6g, %.6g]", v.x(), v.y());
  return buf;
}
std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

std::string repr_input(const ControllerInput& in, bool has_horizon, int stages) {
  return "ControllerInput(time=" + fmt(in.time) + ", phase=" + std::to_string(in.phase) + "/" +
         std::to_string(in.phase_count) + ", double_support=" + (in.double_support ? "True" : "False") +
         ", time_in_phase=" + fmt(in.time_in_phase) + ", step_duration_ref=" + fmt(in.step_duration_ref) +
         ", dcm_error=" + fmt2(in.dcm_error) + ", support_foot=" + fmt2(in.support_foot) + ", horizon=" +
         (has_horizon ? std::to_string(stages) + " stages" : std::string("None")) + ")";
}

std::string repr_output(const ControllerOutput& o) {
  return std::string("ControllerOutput(status=") + to_string(o.status) + ", zmp_offset=" + fmt2(o.zmp_offset) +
         ", hip_acceleration=" + fmt2(o.hip_acceleration) + ", step_position_change=" + fmt2(o.step_position_change) +
         ", step_time_change=" + fmt(o.step_time_change) + ", sqp_iterations=" + std::to_string(o.sqp_iterations) +
         ", qp_iterations=" + std::to_string(o.qp_iterations) + ")";
}

const char* support_name(Support s) { return s == Support::kDouble ? "double" : s == Support::kLeft ? "left" : "right"; }

// Walker.target_names, in the order write_target_row() writes them.
const std::vector<std::string>& target_names() {
  static const std::vector<std::string> names = {
      "t", "phase", "support", "time_in_phase", "step_duration",
      "dcm_x", "dcm_y", "dcm_error_x", "dcm_error_y", "dcm_ref_x", "dcm_ref_y",
      "com_ref_x", "com_ref_y", "com_ref_velocity_x", "com_ref_velocity_y",
      "com_ref_acceleration_x", "com_ref_acceleration_y",
      "support_foothold_x", "support_foothold_y", "zmp_x", "zmp_y", "cmp_x", "cmp_y",
      "zmp_offset_x", "zmp_offset_y",
      "hip_accel_cmd_roll", "hip_accel_cmd_pitch", "hip_accel_roll", "hip_accel_pitch",
      "next_foothold_x", "next_foothold_y", "swing_target_x", "swing_target_y",
      "left_foot_x", "left_foot_y", "left_foot_z", "right_foot_x", "right_foot_y", "right_foot_z",
      "step_position_change_x", "step_position_change_y", "step_time_change", "dcm_offset_change_x",
      "dcm_offset_change_y", "status", "sqp_iterations", "qp_iterations", "controller_called", "solve_time_us",
      "zmp_outside_support", "cmp_outside_support", "frame_yaw", "left_foot_yaw", "right_foot_yaw"};
  return names;
}

// The targets as one flat row (len(target_names()) values; r must hold that many).
void write_target_row(const WalkerTargets& t, double* r) {
  int i = 0;
  auto put = [&](double v) { r[i++] = v; };
  auto put2 = [&](const Vec2& v) { r[i++] = v.x(); r[i++] = v.y(); };
  const ControllerOutput& c = t.command;
  put(t.time); put(t.phase); put(static_cast<double>(t.support)); put(t.time_in_phase); put(t.step_duration);
  put2(t.dcm); put2(t.dcm_error); put2(t.dcm_ref);
  put2(t.com_ref); put2(t.com_ref_velocity); put2(t.com_ref_acceleration);
  put2(t.support_foothold); put2(t.zmp); put2(t.cmp); put2(c.zmp_offset);
  put2(t.hip_accel_cmd); put2(t.hip_accel);
  put2(t.next_foothold); put2(t.swing_target);
  put(t.left_foot.x()); put(t.left_foot.y()); put(t.left_foot.z());
  put(t.right_foot.x()); put(t.right_foot.y()); put(t.right_foot.z());
  put2(c.step_position_change); put(c.step_time_change); put2(c.dcm_offset_change);
  put(static_cast<double>(c.status)); put(c.sqp_iterations); put(c.qp_iterations);
  put(t.controller_called ? 1.0 : 0.0); put(t.solve_time_us);
  put(t.zmp_outside ? 1.0 : 0.0); put(t.cmp_outside ? 1.0 : 0.0);
  put(t.frame_yaw); put(t.left_foot_yaw); put(t.right_foot_yaw);
}

}  // namespace

void dcmpc_register_bench(nb::module_& m, void (*read_problem)(nb::handle, ControllerInput&, HorizonReference&));  // bench.cpp

NB_MODULE(_core, m) {
  m.doc() = "dcmpc C++ core (LIPFM model, walking pattern, controllers, simulation loop)";

  nb::class_<TorsoLimits>(m, "TorsoLimits")
      .def(nb::init<>())
      .def_rw("angle_min", &TorsoLimits::angle_min)
      .def_rw("angle_max", &TorsoLimits::angle_max)
      .def_rw("velocity_max", &TorsoLimits::velocity_max)
      .def_rw("accel_max", &TorsoLimits::accel_max)
      .def_rw("return_kp", &TorsoLimits::return_kp)
      .def_rw("return_kd", &TorsoLimits::return_kd);

  nb::class_<RobotParameters>(m, "RobotParameters")
      .def(nb::init<>())
      .def_rw("mass", &RobotParameters::mass)
      .def_rw("com_height", &RobotParameters::com_height)
      .def_rw("gravity", &RobotParameters::gravity)
      .def_rw("inertia_roll", &RobotParameters::inertia_roll)
      .def_rw("inertia_pitch", &RobotParameters::inertia_pitch)
      .def_rw("foot_length", &RobotParameters::foot_length)
      .def_rw("foot_width", &RobotParameters::foot_width)
      .def_rw("pelvis_width", &RobotParameters::pelvis_width)
      .def_rw("min_foot_distance", &RobotParameters::min_foot_distance)
      .def_rw("step_change_hold_time", &RobotParameters::step_change_hold_time)
      .def_rw("torso", &RobotParameters::torso)
      .def("omega", &RobotParameters::omega)
      .def("validate", [](const RobotParameters& p) { return validate(p); });

  nb::class_<GaitParameters>(m, "GaitParameters")
      .def(nb::init<>())
      .def_rw("number_of_steps", &GaitParameters::number_of_steps)
      .def_rw("step_length", &GaitParameters::step_length)
      .def_rw("step_width", &GaitParameters::step_width)
      .def_rw("step_duration", &GaitParameters::step_duration)
      .def_rw("first_swing_left", &GaitParameters::first_swing_left)
      .def_rw("origin", &GaitParameters::origin)
      .def("validate", [](const GaitParameters& g) { return validate(g); });

  nb::enum_<Foot>(m, "Foot").value("left", Foot::kLeft).value("right", Foot::kRight);
  nb::class_<Footstep>(m, "Footstep", "One footstep: the foot that lands, where [m], its heading [rad], the "
                                      "single-support duration that places it [s] (footstep_plan.hpp).")
      .def(nb::init<>())
      .def_rw("foot", &Footstep::foot)
      .def_rw("position", &Footstep::position)
      .def_rw("yaw", &Footstep::yaw)
      .def_rw("duration", &Footstep::duration, "single-support duration [s], [0.2, 5]")
      .def_rw("double_support", &Footstep::double_support,
              "double support before this step lifts off [s]: NaN = the plan's double_support, 0 = none, else "
              "[0.05, 5]; step 0: NaN or 0");
  nb::class_<FootstepPlanData>(m, "FootstepPlanData", "A footstep plan as data: initial stance and footsteps.")
      .def(nb::init<>())
      .def_rw("left_foot", &FootstepPlanData::left_foot)
      .def_rw("right_foot", &FootstepPlanData::right_foot)
      .def_rw("left_yaw", &FootstepPlanData::left_yaw)
      .def_rw("right_yaw", &FootstepPlanData::right_yaw)
      .def_rw("initial_double_support", &FootstepPlanData::initial_double_support)
      .def_rw("final_double_support", &FootstepPlanData::final_double_support)
      .def_rw("double_support", &FootstepPlanData::double_support,
              "double support before each step k >= 1 without its own [s]: 0 (none, default) or [0.05, 5]")
      .def_rw("origin", &FootstepPlanData::origin)
      .def_rw("steps", &FootstepPlanData::steps)
      .def("validate", [](const FootstepPlanData& p) { return validate(p); });
  nb::class_<VelocityCommand>(m, "VelocityCommand", "vx, vy [m/s], yaw_rate [rad/s] (velocity_footsteps.hpp).")
      .def(nb::init<>())
      .def_rw("vx", &VelocityCommand::vx)
      .def_rw("vy", &VelocityCommand::vy)
      .def_rw("yaw_rate", &VelocityCommand::yaw_rate);
  nb::class_<ContinuousWalk>(m, "ContinuousWalk", "Continuous walking: a velocity command until stop_time [s].")
      .def(nb::init<>())
      .def_rw("command", &ContinuousWalk::command)
      .def_rw("stop_time", &ContinuousWalk::stop_time)
      .def_rw("double_support", &ContinuousWalk::double_support,
              "double support before every step but the first [s]: 0 (none, default) or [0.05, 5]");
  nb::class_<VelocityFootstepGenerator>(m, "VelocityFootstepGenerator",
                                        "Footsteps from a velocity command (velocity_footsteps.hpp).")
      .def(nb::init<double, double>(), "step_duration"_a, "step_width"_a)
      .def("next", &VelocityFootstepGenerator::next, "swing"_a, "support"_a, "support_yaw"_a, "command"_a)
      .def("stop", &VelocityFootstepGenerator::stop, "swing"_a, "support"_a, "support_yaw"_a);
  m.def("validate_velocity", [](const VelocityCommand& c, double T) { return validate(c, T); }, "command"_a,
        "step_duration"_a, "Empty when the command is valid for steps of this duration, else why.");
  m.def("straight_walk", &straight_walk, "gait"_a, "pelvis_width"_a,
        "The straight walk of GaitParameters as a FootstepPlanData.");

  nb::class_<PushParameters>(m, "PushParameters")
      .def(nb::init<>())
      .def_rw("force", &PushParameters::force)
      .def_rw("step", &PushParameters::step)
      .def_rw("start_time", &PushParameters::start_time)
      .def_rw("time_in_phase", &PushParameters::time_in_phase)
      .def_rw("duration", &PushParameters::duration)
      .def_rw("profile_time", &PushParameters::profile_time)
      .def_rw("profile_fx", &PushParameters::profile_fx)
      .def_rw("profile_fy", &PushParameters::profile_fy)
      .def("validate", [](const PushParameters& p, int n, double T) { return validate(p, n, T); });

  nb::class_<LoopSettings>(m, "LoopSettings")
      .def(nb::init<>())
      .def_rw("tick", &LoopSettings::tick)
      .def_rw("control_period", &LoopSettings::control_period)
      .def_rw("horizon_stage_time", &LoopSettings::horizon_stage_time)
      .def_rw("preview_time", &LoopSettings::preview_time)
      .def_rw("preview_error_weight", &LoopSettings::preview_error_weight)
      .def_rw("preview_jerk_weight", &LoopSettings::preview_jerk_weight)
      .def_rw("integrator_scale", &LoopSettings::integrator_scale)
      .def_rw("carry_step_change_over_touchdown", &LoopSettings::carry_step_change_over_touchdown)
      .def_rw("torso_return_pd", &LoopSettings::torso_return_pd)
      .def_rw("fall_dcm_error", &LoopSettings::fall_dcm_error)
      .def_rw("standing_time_max", &LoopSettings::standing_time_max)
      .def_rw("rest_dcm_error", &LoopSettings::rest_dcm_error)
      .def_rw("final_stance_over_feet", &LoopSettings::final_stance_over_feet)
      .def_rw("retimed_reference", &LoopSettings::retimed_reference)
      .def("validate", [](const LoopSettings& s) { return validate(s); });

  nb::class_<PreviewGains>(m, "PreviewGains")
      .def_ro("sample_time", &PreviewGains::sample_time)
      .def_ro("integral_gain", &PreviewGains::integral_gain)
      .def_prop_ro("state_gain", [](const PreviewGains& g) { return Eigen::Vector3d(g.state_gain.transpose()); })
      .def_ro("preview_gain", &PreviewGains::preview_gain);
  m.def(
      "preview_gains",
      [](double sample_time, double preview_time, double error_weight, double jerk_weight, double omega) {
        PreviewSettings s{sample_time, preview_time, error_weight, jerk_weight};
        return compute_preview_gains(s, omega);
      },
      "sample_time"_a, "preview_time"_a = 1.6, "error_weight"_a = 10.0, "jerk_weight"_a = 0.01, nb::kw_only(),
      "omega"_a, "Preview-control gains for a sampling [s], a preview time [s] and omega [1/s] (keyword).");

  // ---- the controller interface as bound classes (controller.hpp, dcm_reference.hpp) ----------
  nb::enum_<Status>(m, "Status", "Status of one controller call (controller.hpp).")
      .value("ok", Status::kOk, "converged / solved")
      .value("iteration_cap", Status::kIterationCap, "SQP or QP iteration cap reached; the last feasible iterate")
      .value("qp_failure", Status::kQpFailure, "the QP failed; a safe fallback command")
      .value("invalid_input", Status::kInvalidInput, "NaN/inf or out-of-range input; a safe fallback command")
      .value("time_budget_exceeded", Status::kTimeBudgetExceeded,
             "the wall-clock budget (NmpcParameters.time_budget) was spent; the last feasible iterate");
  nb::enum_<Support>(m, "Support", "The support of a gait phase.")
      .value("double", Support::kDouble)
      .value("left", Support::kLeft)
      .value("right", Support::kRight);

  nb::class_<HorizonReference>(m, "HorizonReference",
                               "The reference over the NMPC horizon, one row per stage (dcm_reference.hpp). World "
                               "frame; all arrays have `length` rows (1..64).")
      .def(
          "__init__",
          [](HorizonReference* h, double stage_time, const Eigen::MatrixX2d& dcm, const Eigen::MatrixX2d& foothold,
             const Eigen::VectorXi& phase, const Eigen::VectorXd& time_in_phase, const Eigen::VectorXd& step_duration,
             std::optional<Eigen::Matrix<bool, Eigen::Dynamic, 1>> double_support) {
            const auto n = dcm.rows();
            if (n < 1 || n > kMaxHorizon) throw nb::value_error("HorizonReference.dcm: must have 1..64 rows");
            if (foothold.rows() != n || phase.size() != n || time_in_phase.size() != n || step_duration.size() != n ||
                (double_support && double_support->size() != n))
              throw nb::value_error("HorizonReference: dcm, foothold, phase, time_in_phase, step_duration (and "
                                    "double_support) must have the same number of stages");
            new (h) HorizonReference();
            h->length = static_cast<int>(n);
            h->stage_time = stage_time;
            for (int j = 0; j < h->length; ++j) {
              const size_t k = static_cast<size_t>(j);
              h->dcm[k] = dcm.row(j).transpose();
              h->foothold[k] = foothold.row(j).transpose();
              h->phase[k] = phase[j];
              h->time_in_phase[k] = time_in_phase[j];
              h->step_duration[k] = step_duration[j];
              h->double_support[k] = double_support ? (*double_support)[j] : false;
            }
          },
          "stage_time"_a, "dcm"_a, "foothold"_a, "phase"_a, "time_in_phase"_a, "step_duration"_a,
          "double_support"_a = nb::none(),
          "stage_time [s] (0, 1]; dcm, foothold (n, 2) [m]; phase (n,); time_in_phase, step_duration (n,) [s]; "
          "double_support (n,) bool, default all false.")
      .def_ro("length", &HorizonReference::length, "number of stages H")
      .def_ro("stage_time", &HorizonReference::stage_time, "Delta, the sampling of the stages [s]")
      .def_prop_ro("dcm", [](const HorizonReference& h) { return stage_rows(h.dcm, h.length); },
                   "(H, 2) reference DCM at each stage's start [m]")
      .def_prop_ro("foothold", [](const HorizonReference& h) { return stage_rows(h.foothold, h.length); },
                   "(H, 2) reference ZMP of each stage's phase [m]")
      .def_prop_ro("phase", [](const HorizonReference& h) { return stage_values<int>(h.phase, h.length); },
                   "(H,) phase index of each stage")
      .def_prop_ro("time_in_phase",
                   [](const HorizonReference& h) { return stage_values<double>(h.time_in_phase, h.length); },
                   "(H,) time since that phase began [s]")
      .def_prop_ro("step_duration",
                   [](const HorizonReference& h) { return stage_values<double>(h.step_duration, h.length); },
                   "(H,) nominal duration of that phase [s]")
      .def_prop_ro("double_support",
                   [](const HorizonReference& h) { return stage_values<bool>(h.double_support, h.length); },
                   "(H,) that phase is an intermediate double support (no step change planned for it)")
      .def("__repr__", [](const HorizonReference& h) {
        return "HorizonReference(length=" + std::to_string(h.length) + ", stage_time=" + fmt(h.stage_time) + ")";
      });

  nb::class_<BoundInput>(m, "ControllerInput",
                         "Everything a controller may read in one tick (controller.hpp): SI units, world frame. "
                         "Vector fields are 2-element float64 arrays (x, y) or (roll, pitch), writable in place. "
                         "from_dict()/to_dict() convert from/to the problem dicts of dcmpc.NMPC.solve.")
      .def(nb::init<>())
      .def_rw("time", &ControllerInput::time, "time since the walk started [s], [0, 1e6]")
      .def_rw("phase", &ControllerInput::phase, "current gait phase, [0, phase_count)")
      .def_rw("phase_count", &ControllerInput::phase_count, "number of phases of the walk")
      .def_rw("double_support", &ControllerInput::double_support, "the current phase is a double-support phase")
      .def_rw("step_adjustable", &ControllerInput::step_adjustable, "the next foothold may still be moved")
      .def_rw("time_in_phase", &ControllerInput::time_in_phase, "t_s, time since the phase began [s], [0, 20]")
      .def_rw("step_duration_ref", &ControllerInput::step_duration_ref, "T_ref, nominal phase duration [s], (0, 10]")
      .def_rw("dcm_error", &ControllerInput::dcm_error, "xi - xi_ref [m], |.| <= 100")
      .def_rw("dcm", &ControllerInput::dcm, "measured DCM xi [m]")
      .def_rw("dcm_ref", &ControllerInput::dcm_ref, "reference DCM now [m]")
      .def_rw("support_foot", &ControllerInput::support_foot, "reference ZMP of the current phase [m]")
      .def_rw("next_foothold", &ControllerInput::next_foothold, "nominal next foothold [m]")
      .def_rw("zmp_offset_min", &ControllerInput::zmp_offset_min, "support region's lower corner, rel. support_foot [m]")
      .def_rw("zmp_offset_max", &ControllerInput::zmp_offset_max, "support region's upper corner, rel. support_foot [m]")
      .def_rw("torso_angle", &ControllerInput::torso_angle, "(roll, pitch) [rad]")
      .def_rw("torso_velocity", &ControllerInput::torso_velocity, "(roll, pitch) [rad/s]")
      .def_rw("torso_accel_min", &ControllerInput::torso_accel_min,
              "(roll, pitch) the robot's torso angular-acceleration interval, lower end [rad/s^2] (the controller "
              "subtracts its own return PD)")
      .def_rw("torso_accel_max", &ControllerInput::torso_accel_max,
              "(roll, pitch) the robot's torso angular-acceleration interval, upper end [rad/s^2]")
      .def_rw("hip_accel_min", &ControllerInput::hip_accel_min,
              "(roll, pitch) compatible path: an executable command interval intersected with the torso's [rad/s^2]")
      .def_rw("hip_accel_max", &ControllerInput::hip_accel_max,
              "(roll, pitch) compatible path: an executable command interval intersected with the torso's [rad/s^2]")
      .def_rw("previous_step_position_change", &ControllerInput::previous_step_position_change,
              "delta u applied on the previous tick [m]")
      .def_rw("previous_step_time_change", &ControllerInput::previous_step_time_change,
              "delta T applied on the previous tick [s]")
      .def_rw("step_position_change_min", &ControllerInput::step_position_change_min,
              "the loop's delta u interval, lower end, in the input's axes [m], [-10, 0] (default -10: none)")
      .def_rw("step_position_change_max", &ControllerInput::step_position_change_max,
              "the loop's delta u interval, upper end [m], [0, 10] (default 10: none; the minimum foot distance)")
      .def_rw("swing_yaw", &ControllerInput::swing_yaw,
              "heading of the swing foot's landing in the input's axes [rad], [-1e3, 1e3] (the NMPC's delta u box axes)")
      .def_rw("control_period", &ControllerInput::control_period, "time until the next controller call [s], (0, 1]")
      .def_prop_rw(
          "horizon",
          [](const BoundInput& b) -> std::optional<HorizonReference> {
            if (!b.has_horizon) return std::nullopt;
            return b.horizon_storage;
          },
          [](BoundInput& b, std::optional<HorizonReference> h) {
            b.has_horizon = h.has_value();
            if (h) b.horizon_storage = *h;
          },
          "the reference over the horizon (a copy), or None (the NMPC needs one)")
      .def_static(
          "from_dict",
          [](const nb::dict& d) {
            BoundInput b;
            input_from_dict(d, b, b.horizon_storage);
            b.has_horizon = b.horizon != nullptr;
            b.horizon = nullptr;
            return b;
          },
          "problem"_a, "From a problem dict (ControllerInput fields and horizon_* arrays); ValueError naming a bad key.")
      .def("to_dict", [](const BoundInput& b) { return input_dict(b, b.has_horizon ? &b.horizon_storage : nullptr); },
           "The problem dict (the form dcmpc.NMPC.solve and record_problems use).")
      .def("__repr__", [](const BoundInput& b) { return repr_input(b, b.has_horizon, b.horizon_storage.length); });

  nb::class_<ControllerOutput>(m, "ControllerOutput",
                               "Everything a controller commands in one tick (controller.hpp), SI units.")
      .def(nb::init<>())
      .def_rw("zmp_offset", &ControllerOutput::zmp_offset, "control ZMP p_c relative to the support foot [m]")
      .def_rw("hip_acceleration", &ControllerOutput::hip_acceleration, "(roll, pitch) body angular acceleration [rad/s^2]")
      .def_rw("step_position_change", &ControllerOutput::step_position_change, "delta u of the next foothold [m]")
      .def_rw("step_time_change", &ControllerOutput::step_time_change, "delta T of the current step [s]")
      .def_rw("dcm_offset_change", &ControllerOutput::dcm_offset_change, "delta b (slack, not applied) [m]")
      .def_rw("status", &ControllerOutput::status, "the call's Status")
      .def_rw("sqp_iterations", &ControllerOutput::sqp_iterations, "SQP iterations of the call")
      .def_rw("qp_iterations", &ControllerOutput::qp_iterations, "QP iterations of the call")
      .def_rw("qp_iterations_max", &ControllerOutput::qp_iterations_max,
              "the most QP iterations of one sub-QP in the call (nmpc)")
      .def_rw("qp_capped", &ControllerOutput::qp_capped,
              "sub-QPs of the call stopped by max_qp_iterations (their last feasible iterate used)")
      .def_rw("qp_fallback", &ControllerOutput::qp_fallback,
              "sub-QPs of the call that reached max_qp_iterations and were finished by the fallback (riccati)")
      .def_rw("unsaturated_zmp_offset", &ControllerOutput::unsaturated_zmp_offset,
              "the ankle law's p_c before saturation (ankle; baseline stage 1) [m]")
      .def_rw("planned_step_duration", &ControllerOutput::planned_step_duration,
              "T the controller planned the step with (baseline) [s]")
      .def_rw("step_time_factor", &ControllerOutput::step_time_factor, "tau = e^{omega T} of that plan (baseline)")
      .def("to_dict", &output_dict, "The command as a dict (status as its name), as RecordingController.outputs().")
      .def("__repr__", &repr_output);

  nb::class_<Controller>(m, "Controller")
      .def_prop_ro("name", [](const Controller& c) { return std::string(c.name()); })
      .def("horizon_length", &Controller::horizon_length)
      .def(
          "validate_input",
          [](const Controller& c, nb::handle problem) {
            ControllerInput in;
            HorizonReference h;
            read_problem(problem, in, h);
            return c.validate_input(in).message();
          },
          "problem"_a, nb::sig("def validate_input(self, problem: ControllerInput | dict[str, typing.Any]) -> str"),
          "What is wrong with a problem (ControllerInput or dict) for this controller: one line naming the field, the "
          "rule, the value and the allowed range (the C++ Controller::validate_input); '' when compute() accepts it.")
      .def(
          "compute",
          [](Controller& c, BoundInput& in) {
            ControllerOutput out;
            c.compute(in.get(), out);
            return out;
          },
          "input"_a, "One control tick (the C++ Controller::compute): the command for this input.");
  nb::class_<NoReactionController, Controller>(m, "NoReactionController").def(nb::init<>());

  nb::enum_<AnkleLaw>(m, "AnkleLaw").value("deadbeat", AnkleLaw::kDeadbeat).value("proportional", AnkleLaw::kProportional);
  nb::class_<AnkleParameters>(m, "AnkleParameters")
      .def(nb::init<>())
      .def_rw("law", &AnkleParameters::law)
      .def_rw("gain", &AnkleParameters::gain)
      .def_rw("min_remaining_time", &AnkleParameters::min_remaining_time)
      .def_rw("omega", &AnkleParameters::omega);
  nb::class_<AnkleController, Controller>(m, "AnkleController").def(nb::init<const AnkleParameters&>());


  nb::enum_<NmpcVariant>(m, "NmpcVariant").value("consistent", NmpcVariant::kConsistent).value("reference", NmpcVariant::kReference);
  nb::enum_<QpBackend>(m, "QpBackend")
      .value("riccati", QpBackend::kRiccati)
      .value("active_set", QpBackend::kActiveSet)
      .value("proxqp", QpBackend::kProxQp);
  nb::class_<NmpcWeights>(m, "NmpcWeights")
      .def(nb::init<>())
      .def_rw("dcm_error", &NmpcWeights::dcm_error)
      .def_rw("zmp_offset", &NmpcWeights::zmp_offset)
      .def_rw("step_position", &NmpcWeights::step_position)
      .def_rw("dcm_offset", &NmpcWeights::dcm_offset)
      .def_rw("step_time", &NmpcWeights::step_time)
      .def_rw("hip", &NmpcWeights::hip);
  nb::class_<NmpcLimits>(m, "NmpcLimits")
      .def(nb::init<>())
      .def_rw("zmp_offset_max", &NmpcLimits::zmp_offset_max)
      .def_rw("step_position_change_max", &NmpcLimits::step_position_change_max)
      .def_rw("hip_accel_max", &NmpcLimits::hip_accel_max)
      .def_rw("step_time_change_min", &NmpcLimits::step_time_change_min)
      .def_rw("step_time_change_max", &NmpcLimits::step_time_change_max)
      .def_rw("foot_speed_max", &NmpcLimits::foot_speed_max);
  nb::class_<NmpcParameters>(m, "NmpcParameters")
      .def(nb::init<>())
      .def_static("reference_defaults", &NmpcParameters::reference_defaults)
      .def_rw("variant", &NmpcParameters::variant)
      .def_rw("horizon", &NmpcParameters::horizon)
      .def_rw("stage_time", &NmpcParameters::stage_time)
      .def_rw("weights", &NmpcParameters::weights)
      .def_rw("limits", &NmpcParameters::limits)
      .def_rw("max_sqp_iterations", &NmpcParameters::max_sqp_iterations)
      .def_rw("sqp_tolerance", &NmpcParameters::sqp_tolerance)
      .def_rw("max_qp_iterations", &NmpcParameters::max_qp_iterations)
      .def_rw("qp_tolerance", &NmpcParameters::qp_tolerance)
      .def_rw("warm_start", &NmpcParameters::warm_start)
      .def_rw("time_budget", &NmpcParameters::time_budget)
      .def_rw("predictive_prepare", &NmpcParameters::predictive_prepare)
      .def_rw("kkt_stop", &NmpcParameters::kkt_stop)
      .def_rw("qp_fallback_iterations", &NmpcParameters::qp_fallback_iterations)
      .def_rw("predicted_stop", &NmpcParameters::predicted_stop)
      .def_rw("omega", &NmpcParameters::omega)
      .def_rw("cmp_per_hip_accel", &NmpcParameters::cmp_per_hip_accel)
      .def_rw("return_kp", &NmpcParameters::return_kp)
      .def_rw("return_kd", &NmpcParameters::return_kd)
      .def_rw("disable_ankle", &NmpcParameters::disable_ankle)
      .def_rw("disable_hip", &NmpcParameters::disable_hip)
      .def_rw("disable_step_position", &NmpcParameters::disable_step_position)
      .def_rw("disable_step_timing", &NmpcParameters::disable_step_timing)
      .def_rw("terminal_capture", &NmpcParameters::terminal_capture)
      .def_rw("terminal_capture_weight", &NmpcParameters::terminal_capture_weight)
      .def_rw("terminal_capture_steps", &NmpcParameters::terminal_capture_steps)
      .def_rw("terminal_capture_stages", &NmpcParameters::terminal_capture_stages)
      .def_rw("lookahead_steps", &NmpcParameters::lookahead_steps)
      .def_rw("lookahead_slack_at_end", &NmpcParameters::lookahead_slack_at_end)
      .def_rw("lookahead_slack_normalised", &NmpcParameters::lookahead_slack_normalised)
      .def_rw("lookahead_capture", &NmpcParameters::lookahead_capture)
      .def_rw("lookahead_capture_ankles", &NmpcParameters::lookahead_capture_ankles)
      .def_rw("step_box_in_stance_axes", &NmpcParameters::step_box_in_stance_axes)
      .def_rw("disturbance_stages", &NmpcParameters::disturbance_stages)
      .def_rw("disturbance_filter_time", &NmpcParameters::disturbance_filter_time)
      .def_rw("adapted_offset", &NmpcParameters::adapted_offset)
      .def("validate", [](const NmpcParameters& p) { return validate(p); });
  nb::class_<NmpcController, Controller>(m, "NmpcController")
      .def(nb::init<const NmpcParameters&, QpBackend>(), "parameters"_a, "backend"_a = QpBackend::kRiccati)
      .def("reset", &NmpcController::reset)
      .def_prop_ro("disturbance_estimate", [](const NmpcController& c) { return Eigen::Vector2d(c.disturbance_estimate()); },
                   "The disturbance feedforward's current estimate (CMP shift [m], x, y; zero with disturbance_stages = 0).")
      .def("set_disturbance_estimate", [](NmpcController& c, const Eigen::Vector2d& s) { c.set_disturbance_estimate(s); },
           "shift"_a, "The next call plans with this disturbance estimate [m] (a replayed problem; the C++ "
           "NmpcController::set_disturbance_estimate).")
      .def(
          "solve",
          [](NmpcController& c, nb::handle problem) {
            ControllerInput in;
            HorizonReference h;
            read_problem(problem, in, h);
            // a recorded problem's disturbance estimate (disturbance_stages > 0): this call plans with it
            if (nb::isinstance<nb::dict>(problem) && nb::borrow<nb::dict>(problem).contains("disturbance_estimate"))
              c.set_disturbance_estimate(nb::cast<Eigen::Vector2d>(nb::borrow<nb::dict>(problem)["disturbance_estimate"]));
            ControllerOutput out;
            c.compute(in, out);
            nb::dict d = output_dict(out);
            d["solution"] = Eigen::VectorXd(c.solution());
            d["lower"] = Eigen::VectorXd(c.formulation().lower());
            d["upper"] = Eigen::VectorXd(c.formulation().upper());
            d["residual"] = c.last_residual();
            d["last_step"] = c.last_step();
            d["input_error"] = c.validate_input(in).message();
            Eigen::VectorXd E(c.formulation().horizon());
            Eigen::MatrixX2d r(c.formulation().horizon(), 2);
            for (int i = 0; i < c.formulation().horizon(); ++i) {
              E[i] = c.formulation().time_lever(i);
              r.row(i) = c.formulation().dcm_ref_lever(i).transpose();
            }
            d["time_lever"] = E;
            d["dcm_ref_lever"] = r;
            d["alpha"] = c.formulation().alpha();
            d["beta"] = c.formulation().beta();
            return d;
          },
          "problem"_a, nb::sig("def solve(self, problem: ControllerInput | dict[str, typing.Any]) -> dict[str, typing.Any]"),
          "Solve one problem (a ControllerInput, or a dict of its fields and horizon_* arrays): the command "
                       "and the solver's internals as a dict.");

  nb::enum_<BaselineAnkleLaw>(m, "BaselineAnkleLaw")
      .value("deadbeat_ref", BaselineAnkleLaw::kDeadbeatRef)
      .value("deadbeat_prev", BaselineAnkleLaw::kDeadbeatPrev)
      .value("proportional", BaselineAnkleLaw::kProportional);
  nb::class_<BaselineParameters>(m, "BaselineParameters")
      .def(nb::init<>())
      .def_rw("ankle_law", &BaselineParameters::ankle_law)
      .def_rw("ankle_gain", &BaselineParameters::ankle_gain)
      .def_rw("weights", &BaselineParameters::weights)
      .def_rw("limits", &BaselineParameters::limits)
      .def_rw("omega", &BaselineParameters::omega)
      .def_rw("cmp_per_hip_accel", &BaselineParameters::cmp_per_hip_accel)
      .def_rw("return_kp", &BaselineParameters::return_kp)
      .def_rw("return_kd", &BaselineParameters::return_kd)
      .def_rw("max_qp_iterations", &BaselineParameters::max_qp_iterations)
      .def("validate", [](const BaselineParameters& p) { return validate(p); });
  nb::class_<BaselineController, Controller>(m, "BaselineController")
      .def(nb::init<const BaselineParameters&>(), "parameters"_a)
      .def("reset", &BaselineController::reset)
      .def("solve", [](BaselineController& c, nb::handle problem) {
        ControllerInput in;
        HorizonReference h;
        read_problem(problem, in, h);
        ControllerOutput out;
        c.compute(in, out);
        nb::dict d = output_dict(out);
        d["stage1_zmp_offset"] = Eigen::Vector2d(out.unsaturated_zmp_offset);
        d["relation_residual"] = Eigen::Vector2d(c.last_relation_residual());
        return d;
      }, "problem"_a, nb::sig("def solve(self, problem: ControllerInput | dict[str, typing.Any]) -> dict[str, typing.Any]"),
      "Solve one problem (a ControllerInput or its dict): the command, the stage-1 ZMP offset and the relation residual.");

  nb::class_<SwitchingController, Controller>(
      m, "SwitchingController",
      "One of several controllers is active; select(i) changes which from the next compute() (switching.hpp). "
      "horizon_length is the largest of all; the controllers must outlive it (the list passed is kept alive: do "
      "not change it).")
      .def(nb::init<const std::vector<Controller*>&, int>(), "controllers"_a, "active"_a = 0, nb::keep_alive<1, 2>())
      .def("select", &SwitchingController::select, "index"_a,
           "Make controller index the active one (it is reset); False (no change) outside [0, count).")
      .def_prop_ro("active", &SwitchingController::active)
      .def_prop_ro("count", &SwitchingController::count);

  nb::class_<RecordingController, Controller>(m, "RecordingController")
      .def(nb::init<Controller&, int, int>(), "inner"_a, "capacity"_a, "every"_a = 1, nb::keep_alive<1, 2>())
      .def("problems", [](const RecordingController& r) {
        nb::list out;
        for (const auto& rec : r.records()) {
          nb::dict d = input_dict(rec.input, rec.has_horizon ? &rec.horizon : nullptr);
          if (rec.has_disturbance_estimate) d["disturbance_estimate"] = Eigen::Vector2d(rec.disturbance_estimate);
          out.append(d);
        }
        return out;
      })
      .def("outputs", [](const RecordingController& r) {
        nb::list out;
        for (const auto& rec : r.records()) out.append(output_dict(rec.output));
        return out;
      })
      .def(
          "inputs",
          [](const RecordingController& r) {
            std::vector<BoundInput> out;
            out.reserve(r.records().size());
            for (const auto& rec : r.records()) {
              out.push_back(bound_input(rec.input, rec.has_horizon ? &rec.horizon : nullptr));
            }
            return out;
          },
          "The recorded inputs as ControllerInput objects (problems() gives them as dicts).")
      .def(
          "commands",
          [](const RecordingController& r) {
            std::vector<ControllerOutput> out;
            out.reserve(r.records().size());
            for (const auto& rec : r.records()) out.push_back(rec.output);
            return out;
          },
          "The recorded commands as ControllerOutput objects (outputs() gives them as dicts).");

  nb::enum_<MeasurementFault>(m, "MeasurementFault")
      .value("none", MeasurementFault::kNone)
      .value("nan", MeasurementFault::kNan)
      .value("inf", MeasurementFault::kInf)
      .value("stale", MeasurementFault::kStale)
      .value("out_of_range", MeasurementFault::kOutOfRange);
  nb::enum_<InjectedSolverFault>(m, "InjectedSolverFault")
      .value("none", InjectedSolverFault::kNone)
      .value("qp_failure", InjectedSolverFault::kQpFailure)
      .value("iteration_cap", InjectedSolverFault::kIterationCap)
      .value("overrun", InjectedSolverFault::kOverrun);
  nb::class_<FaultSettings>(m, "FaultSettings")
      .def(nb::init<>())
      .def_rw("measurement", &FaultSettings::measurement)
      .def_rw("measurement_start", &FaultSettings::measurement_start)
      .def_rw("measurement_duration", &FaultSettings::measurement_duration)
      .def_rw("out_of_range_value", &FaultSettings::out_of_range_value)
      .def_rw("noise_std", &FaultSettings::noise_std)
      .def_rw("bias", &FaultSettings::bias)
      .def_rw("noise_start", &FaultSettings::noise_start)
      .def_rw("noise_duration", &FaultSettings::noise_duration)
      .def_rw("solver", &FaultSettings::solver)
      .def_rw("solver_start", &FaultSettings::solver_start)
      .def_rw("solver_duration", &FaultSettings::solver_duration)
      .def_rw("seed", &FaultSettings::seed)
      .def("validate", [](const FaultSettings& f) { return validate(f); });
  nb::class_<FaultInjectingController, Controller>(m, "FaultInjectingController")
      .def(nb::init<Controller&, const FaultSettings&>(), "inner"_a, "settings"_a, nb::keep_alive<1, 2>())
      .def("stats", [](const FaultInjectingController& c) {
        const FaultStats& s = c.stats();
        nb::dict d;
        d["calls"] = s.calls;
        d["noisy_calls"] = s.noisy_calls;
        d["measurement_faults"] = s.measurement_faults;
        d["solver_faults"] = s.solver_faults;
        d["overruns"] = s.overruns;
        d["unsafe_commands"] = s.unsafe_commands;
        return d;
      });

  nb::class_<WalkingSimulation>(m, "WalkingSimulation")
      .def(nb::init<const RobotParameters&, const GaitParameters&, std::vector<PushParameters>, const LoopSettings&,
                    Controller&>(),
           "robot"_a, "gait"_a, "pushes"_a, "settings"_a, "controller"_a, nb::keep_alive<1, 6>())
      .def(nb::init<const RobotParameters&, const FootstepPlanData&, std::vector<PushParameters>, const LoopSettings&,
                    Controller&>(),
           "robot"_a, "plan"_a, "pushes"_a, "settings"_a, "controller"_a, nb::keep_alive<1, 6>())
      .def(nb::init<const RobotParameters&, const GaitParameters&, const ContinuousWalk&, std::vector<PushParameters>,
                    const LoopSettings&, Controller&>(),
           "robot"_a, "gait"_a, "walk"_a, "pushes"_a, "settings"_a, "controller"_a, nb::keep_alive<1, 7>())
      .def_prop_ro("min_plan_ahead", &WalkingSimulation::min_plan_ahead)
      .def_prop_ro("lookahead", &WalkingSimulation::lookahead)
      .def("run", [](WalkingSimulation& s) {
        nb::gil_scoped_release release;
        s.run();
      })
      .def("summary", [](const WalkingSimulation& s) { return summary_dict(s.summary()); })
      .def("log", [](const WalkingSimulation& s) { return log_array(s.log()); })
      .def("channels", [](const WalkingSimulation& s) { return s.log().channels(); })
      .def("footholds", [](const WalkingSimulation& s) { return footholds(s.plan()); })
      .def("nominal_footholds", [](const WalkingSimulation& s) { return footholds(s.initial_plan()); })
      .def("nominal_phase_start_times", [](const WalkingSimulation& s) {
        std::vector<double> t;
        for (int j = 0; j <= s.initial_plan().phase_count(); ++j) t.push_back(s.initial_plan().nominal_start_time(j));
        return t;
      });

  // ---- per-tick walker (any plant): numpy in, one preallocated numpy row out -----------------
  using Vec2In = nb::ndarray<const double, nb::shape<2>, nb::device::cpu>;
  using RowOut = nb::ndarray<double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
  nb::class_<WalkerTargets>(m, "WalkerTargets",
                            "Everything a plant needs from the pattern and the controller at one tick (walker.hpp), "
                            "all at time t, SI units, world frame. Returned by Walker.step() and Walker.targets.")
      .def_ro("time", &WalkerTargets::time, "t [s]")
      .def_ro("phase", &WalkerTargets::phase, "phase index (0: initial double support)")
      .def_ro("support", &WalkerTargets::support, "the phase's support")
      .def_ro("time_in_phase", &WalkerTargets::time_in_phase, "t_s [s]")
      .def_ro("step_duration", &WalkerTargets::step_duration, "T_step of this phase incl. delta T [s]")
      .def_ro("dcm", &WalkerTargets::dcm, "measured DCM (the input) [m]")
      .def_ro("dcm_error", &WalkerTargets::dcm_error, "xi - xi_ref [m]")
      .def_ro("dcm_ref", &WalkerTargets::dcm_ref, "reference DCM [m]")
      .def_ro("com_ref", &WalkerTargets::com_ref, "preview-control COM [m]")
      .def_ro("com_ref_velocity", &WalkerTargets::com_ref_velocity, "[m/s]")
      .def_ro("com_ref_acceleration", &WalkerTargets::com_ref_acceleration, "[m/s^2]")
      .def_ro("support_foothold", &WalkerTargets::support_foothold, "foothold of this phase (ZMP reference) [m]")
      .def_ro("zmp", &WalkerTargets::zmp, "control ZMP = foothold + p_c [m]")
      .def_ro("cmp", &WalkerTargets::cmp, "CMP with the applied hip acceleration [m]")
      .def_ro("hip_accel_cmd", &WalkerTargets::hip_accel_cmd, "(roll, pitch) command + return PD [rad/s^2]")
      .def_ro("hip_accel", &WalkerTargets::hip_accel, "(roll, pitch) after the torso clamp [rad/s^2]")
      .def_ro("next_foothold", &WalkerTargets::next_foothold, "foothold of the next phase + applied delta u [m]")
      .def_ro("swing_target", &WalkerTargets::swing_target, "where the swing foot lands [m]")
      .def_ro("left_foot", &WalkerTargets::left_foot, "left foot position (x, y, z) [m]")
      .def_ro("right_foot", &WalkerTargets::right_foot, "right foot position (x, y, z) [m]")
      .def_ro("applied_step_change", &WalkerTargets::applied_step_change, "delta u applied this tick [m]")
      .def_ro("frame_yaw", &WalkerTargets::frame_yaw, "heading psi of the controller's axes (stance foot) [rad]")
      .def_ro("left_foot_yaw", &WalkerTargets::left_foot_yaw, "[rad]")
      .def_ro("right_foot_yaw", &WalkerTargets::right_foot_yaw, "[rad]")
      .def_ro("zmp_outside", &WalkerTargets::zmp_outside, "ZMP outside the support region")
      .def_ro("cmp_outside", &WalkerTargets::cmp_outside, "CMP outside the support region")
      .def_ro("controller_called", &WalkerTargets::controller_called, "the controller ran this tick")
      .def_ro("solve_time_us", &WalkerTargets::solve_time_us, "controller time this tick [us] (0: not called)")
      .def_ro("command", &WalkerTargets::command, "the controller output in effect")
      .def(
          "row",
          [](const WalkerTargets& t) {
            Eigen::VectorXd r(static_cast<Eigen::Index>(target_names().size()));
            write_target_row(t, r.data());
            return r;
          },
          "The flat float64 row Walker.tick() writes (order: Walker.target_names).")
      .def("__repr__", [](const WalkerTargets& t) {
        return "WalkerTargets(time=" + fmt(t.time) + ", phase=" + std::to_string(t.phase) + ", support=" +
               support_name(t.support) + ", time_in_phase=" + fmt(t.time_in_phase) + ", dcm_error=" +
               fmt2(t.dcm_error) + ", zmp=" + fmt2(t.zmp) + ", next_foothold=" + fmt2(t.next_foothold) +
               ", status=" + to_string(t.command.status) + ")";
      });
  nb::class_<Walker>(m, "Walker",
                     "The pattern/controller half of the walking loop, one tick per call (see walker.hpp). "
                     "tick(dcm, torso_angle, torso_velocity, out) writes the targets into out "
                     "(float64, len(Walker.target_names)) and returns False when the walk is finished.")
      .def(nb::init<const RobotParameters&, const GaitParameters&, const LoopSettings&, Controller&>(), "robot"_a,
           "gait"_a, "settings"_a, "controller"_a, nb::keep_alive<1, 5>())
      .def(nb::init<const RobotParameters&, const FootstepPlanData&, const LoopSettings&, Controller&, int>(),
           "robot"_a, "plan"_a, "settings"_a, "controller"_a, "step_capacity"_a = 0, nb::keep_alive<1, 5>())
      .def(
          "replace_steps",
          [](Walker& w, int first_step, const std::vector<Footstep>& steps) {
            const std::string err = w.replace_steps(first_step, steps);
            if (!err.empty()) throw nb::value_error(err.c_str());
          },
          "first_step"_a, "steps"_a, "Replace the steps first_step.. (not begun yet); ValueError naming the step.")
      .def(
          "append_steps",
          [](Walker& w, const std::vector<Footstep>& steps) {
            const std::string err = w.append_steps(steps);
            if (!err.empty()) throw nb::value_error(err.c_str());
          },
          "steps"_a, "Append steps after the last one; ValueError naming the step.")
      .def_prop_ro("step_count", [](const Walker& w) { return w.plan().step_count(); })
      .def_prop_ro("step_capacity", [](const Walker& w) { return w.plan().step_capacity(); })
      .def_prop_ro_static("target_names", [](nb::handle) { return target_names(); })
      .def("reset", &Walker::reset)
      .def(
          "tick",
          [](Walker& w, Vec2In dcm, Vec2In torso_angle, Vec2In torso_velocity, RowOut out) {
            if (out.shape(0) < target_names().size())
              throw nb::value_error("Walker.tick: out must have at least len(Walker.target_names) elements");
            if (!w.begin_tick()) return false;
            write_target_row(w.update(Vec2(dcm(0), dcm(1)), Vec2(torso_angle(0), torso_angle(1)),
                                      Vec2(torso_velocity(0), torso_velocity(1))),
                             out.data());
            return true;
          },
          "dcm"_a, "torso_angle"_a, "torso_velocity"_a, "out"_a.noconvert())
      .def(
          "step",
          [](Walker& w, const Eigen::Vector2d& dcm, const Eigen::Vector2d& torso_angle,
             const Eigen::Vector2d& torso_velocity) -> std::optional<WalkerTargets> {
            if (!w.begin_tick()) return std::nullopt;
            return w.update(dcm, torso_angle, torso_velocity);
          },
          "dcm"_a, "torso_angle"_a, "torso_velocity"_a,
          "One tick as tick() does, returning the targets (a WalkerTargets copy) or None when the walk is finished.")
      .def_prop_ro("targets", [](const Walker& w) { return w.targets(); },
                   "The targets of the last updated tick (a copy).")
      .def_prop_ro("time", &Walker::time)
      .def_prop_ro("phase", &Walker::phase)
      .def_prop_ro("time_in_phase", &Walker::time_in_phase)
      .def_prop_ro("step_duration", &Walker::step_duration)
      .def_prop_ro("max_ticks", &Walker::max_ticks)
      .def_prop_ro("finished", [](const Walker& w) { return w.stats().finished; })
      .def(
          "set_landed_foothold",
          [](Walker& w, const Eigen::Vector2d& foothold) {
            if (!std::isfinite(foothold.x()) || !std::isfinite(foothold.y()))
              throw nb::value_error("Walker.set_landed_foothold: foothold must be finite (x, y) [m]");
            const bool single = !w.stats().finished && w.phase() < w.plan().phase_count() - 1 &&
                                w.plan().support(w.phase()) != Support::kDouble;
            if (single && (foothold - w.targets().swing_target).norm() > Walker::kMaxLandingCorrection)
              throw nb::value_error(("Walker.set_landed_foothold: foothold must be within " +
                                     std::to_string(Walker::kMaxLandingCorrection) +
                                     " m of the planned landing point (targets.swing_target)").c_str());
            return w.set_landed_foothold(foothold) == Status::kOk;
          },
          "foothold"_a,
          "The swing foot's landed foothold as measured (world xy [m]): at this single support's end it lands "
          "there, and every later foothold and the COM reference shift by delta u + (foothold - planned), as a "
          "delta u does. False (nothing changed) outside a single support before the final double support; "
          "ValueError when not finite or farther than Walker.max_landing_correction from the planned point.")
      .def(
          "touch_down",
          [](Walker& w, double min_share) {
            if (!(min_share >= 0.0 && min_share <= 1.0))
              throw nb::value_error("Walker.touch_down: min_share must be in [0, 1] (share of the step duration)");
            return w.touch_down(min_share) == Status::kOk;
          },
          "min_share"_a = 0.5,
          "Event-based touchdown (the swing foot's force sensor reports the landing): in a single support past "
          "min_share of the adapted step duration the phase ends at the next tick. True when accepted; False "
          "(nothing changed) in a double support, the final one, or before min_share of the step.")
      .def_prop_ro("touchdown_pending", &Walker::touchdown_pending)
      .def_prop_ro_static("max_landing_correction", [](nb::handle) { return Walker::kMaxLandingCorrection; },
                          "The largest |measured - planned| landing set_landed_foothold accepts [m].")
      .def("hold_standing", &Walker::hold_standing, "acting"_a,
           "A push is still acting: the final double support does not end yet (up to standing_time_max).")
      .def_prop_ro("phase_count", [](const Walker& w) { return w.plan().phase_count(); })
      .def("push_phase", [](const Walker& w, int phase) { return w.plan().push_phase(phase); }, "phase"_a,
           "The phase number Disturbance.force() takes for a phase (step k's single support: k + 1; an intermediate "
           "double support: -1, where no push starts).")
      .def("phase_of_step", [](const Walker& w, int step) { return w.plan().phase_of_step(step); }, "step"_a,
           "The single-support phase of step k (k + 1 without intermediate double support).")
      .def("support", [](const Walker& w, int phase) { return static_cast<int>(w.plan().support(phase)); }, "phase"_a)
      .def("stats", [](const Walker& w) {
        const WalkerStats& s = w.stats();
        nb::dict d;
        d["finished"] = s.finished;
        d["came_to_rest"] = s.came_to_rest;
        d["standing_time_s"] = s.standing_time;
        d["final_dcm_error_m"] = std::vector<double>{s.final_dcm_error.x(), s.final_dcm_error.y()};
        d["controller_calls"] = s.controller_calls;
        nb::dict st;
        for (int i = 0; i < kStatusCount; ++i) st[to_string(static_cast<Status>(i))] = s.status_counts[i];
        d["status_counts"] = st;
        d["max_solve_time_us"] = s.max_solve_time_us;
        d["max_step_interval_correction_m"] = s.max_step_interval_correction;
        d["phase_start_times_s"] = s.phase_start_times;
        return d;
      })
      .def("footholds", [](const Walker& w) { return footholds(w.plan()); })
      .def("nominal_footholds", [](const Walker& w) { return footholds(w.initial_plan()); })
      .def("nominal_phase_start_times", [](const Walker& w) {
        std::vector<double> t;
        for (int j = 0; j <= w.initial_plan().phase_count(); ++j) t.push_back(w.initial_plan().nominal_start_time(j));
        return t;
      });

  m.def("preset_names", &preset_names, "The C++ Table I presets (generated from the TOML files), Table I order.");
  m.def(
      "preset",
      [](const std::string& name) {
        try {
          const Preset p = preset(name);
          nb::dict d;
          d["name"] = p.name;
          d["description"] = p.description;
          d["robot"] = p.robot;
          d["gait"] = p.gait;
          d["loop"] = p.loop;
          d["nmpc"] = p.nmpc;
          return d;
        } catch (const std::invalid_argument& e) {
          throw nb::value_error(e.what());
        }
      },
      "name"_a, "The C++ preset (dcmpc::preset): dict of name, description, robot, gait, loop, nmpc (bound structs).");

  nb::class_<Disturbance>(m, "Disturbance", "The pushes of a walk (force per tick by phase and time in step).")
      .def(nb::init<std::vector<PushParameters>, double>(), "pushes"_a, "tick"_a)
      .def("force", [](Disturbance& d, double t, int phase, double time_in_phase) {
        d.set_time(t);
        return Eigen::Vector2d(d.force(phase, time_in_phase));
      }, "t"_a, "phase"_a, "time_in_phase"_a)
      .def("applied_impulse", [](const Disturbance& d) { return Eigen::Vector2d(d.applied_impulse()); })
      .def("planned_impulse", [](const Disturbance& d) { return Eigen::Vector2d(d.planned_impulse()); })
      .def("complete", &Disturbance::complete, "Every push applied in full.")
      .def("acting", &Disturbance::acting, "A push has started and is not complete.")
      .def("first_start_time", [](const Disturbance& d) {
        return std::isnan(d.first_start_time()) ? nb::none() : nb::cast(d.first_start_time());
      })
      .def("reset", &Disturbance::reset);
  dcmpc_register_bench(m, &read_problem);
}
