// nanobind module dcmpc._core: a thin translation layer (numpy in/out), no logic.
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include "dcmpc/controllers/ankle.hpp"
#include "dcmpc/controllers/baseline.hpp"
#include "dcmpc/controllers/no_reaction.hpp"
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
  d["hip_accel_min"] = Eigen::Vector2d(in.hip_accel_min);
  d["hip_accel_max"] = Eigen::Vector2d(in.hip_accel_max);
  d["previous_step_position_change"] = Eigen::Vector2d(in.previous_step_position_change);
  d["previous_step_time_change"] = in.previous_step_time_change;
  d["step_position_change_min"] = Eigen::Vector2d(in.step_position_change_min);
  d["step_position_change_max"] = Eigen::Vector2d(in.step_position_change_max);
  d["control_period"] = in.control_period;
  if (h) {
    const int n = h->length;
    Eigen::MatrixX2d dcm(n, 2), foot(n, 2);
    Eigen::VectorXi phase(n);
    Eigen::VectorXd tau(n), T(n);
    for (int j = 0; j < n; ++j) {
      dcm.row(j) = h->dcm[static_cast<size_t>(j)].transpose();
      foot.row(j) = h->foothold[static_cast<size_t>(j)].transpose();
      phase[j] = h->phase[static_cast<size_t>(j)];
      tau[j] = h->time_in_phase[static_cast<size_t>(j)];
      T[j] = h->step_duration[static_cast<size_t>(j)];
    }
    d["horizon_stage_time"] = h->stage_time;
    d["horizon_dcm"] = dcm;
    d["horizon_foothold"] = foot;
    d["horizon_phase"] = phase;
    d["horizon_time_in_phase"] = tau;
    d["horizon_step_duration"] = T;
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
                                  "zmp_offset_min", "zmp_offset_max", "torso_angle", "torso_velocity", "hip_accel_min",
                                  "hip_accel_max", "previous_step_position_change", "previous_step_time_change", "control_period",
                                  "step_position_change_min", "step_position_change_max", "horizon_stage_time", "horizon_dcm", "horizon_foothold", "horizon_phase",
                                  "horizon_time_in_phase", "horizon_step_duration"};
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
  in.hip_accel_min = get<Eigen::Vector2d>(d, "hip_accel_min", in.hip_accel_min);
  in.hip_accel_max = get<Eigen::Vector2d>(d, "hip_accel_max", in.hip_accel_max);
  in.previous_step_position_change = get<Eigen::Vector2d>(d, "previous_step_position_change", in.previous_step_position_change);
  in.previous_step_time_change = get(d, "previous_step_time_change", in.previous_step_time_change);
  in.step_position_change_min = get<Eigen::Vector2d>(d, "step_position_change_min", in.step_position_change_min);
  in.step_position_change_max = get<Eigen::Vector2d>(d, "step_position_change_max", in.step_position_change_max);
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
    h.length = n;
    h.stage_time = get(d, "horizon_stage_time", 0.025);
    for (int j = 0; j < n; ++j) {
      h.dcm[static_cast<size_t>(j)] = dcm.row(j).transpose();
      h.foothold[static_cast<size_t>(j)] = foot.row(j).transpose();
      h.phase[static_cast<size_t>(j)] = phase[j];
      h.time_in_phase[static_cast<size_t>(j)] = tau[j];
      h.step_duration[static_cast<size_t>(j)] = T[j];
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

}  // namespace

void dcmpc_register_bench(nb::module_& m, void (*input_from_dict)(const nb::dict&, ControllerInput&, HorizonReference&));  // bench.cpp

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
      .def_rw("duration", &Footstep::duration);
  nb::class_<FootstepPlanData>(m, "FootstepPlanData", "A footstep plan as data: initial stance and footsteps.")
      .def(nb::init<>())
      .def_rw("left_foot", &FootstepPlanData::left_foot)
      .def_rw("right_foot", &FootstepPlanData::right_foot)
      .def_rw("left_yaw", &FootstepPlanData::left_yaw)
      .def_rw("right_yaw", &FootstepPlanData::right_yaw)
      .def_rw("initial_double_support", &FootstepPlanData::initial_double_support)
      .def_rw("final_double_support", &FootstepPlanData::final_double_support)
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
      .def_rw("stop_time", &ContinuousWalk::stop_time);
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
      "sample_time"_a, "preview_time"_a = 1.6, "error_weight"_a = 10.0, "jerk_weight"_a = 0.01, "omega"_a);

  nb::class_<Controller>(m, "Controller")
      .def_prop_ro("name", [](const Controller& c) { return std::string(c.name()); })
      .def("horizon_length", &Controller::horizon_length)
      .def(
          "validate_input",
          [](const Controller& c, const nb::dict& problem) {
            ControllerInput in;
            HorizonReference h;
            input_from_dict(problem, in, h);
            return c.validate_input(in).message();
          },
          "problem"_a,
          "What is wrong with a problem dict for this controller: one line naming the field, the rule, the value "
          "and the allowed range (the C++ Controller::validate_input); '' when compute() accepts it.");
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
      .def_rw("omega", &NmpcParameters::omega)
      .def_rw("cmp_per_hip_accel", &NmpcParameters::cmp_per_hip_accel)
      .def_rw("return_kp", &NmpcParameters::return_kp)
      .def_rw("return_kd", &NmpcParameters::return_kd)
      .def_rw("disable_ankle", &NmpcParameters::disable_ankle)
      .def_rw("disable_hip", &NmpcParameters::disable_hip)
      .def_rw("disable_step_position", &NmpcParameters::disable_step_position)
      .def_rw("disable_step_timing", &NmpcParameters::disable_step_timing)
      .def("validate", [](const NmpcParameters& p) { return validate(p); });
  nb::class_<NmpcController, Controller>(m, "NmpcController")
      .def(nb::init<const NmpcParameters&, QpBackend>(), "parameters"_a, "backend"_a = QpBackend::kRiccati)
      .def("reset", &NmpcController::reset)
      .def(
          "solve",
          [](NmpcController& c, const nb::dict& problem) {
            ControllerInput in;
            HorizonReference h;
            input_from_dict(problem, in, h);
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
          "problem"_a, "Solve one problem (dict of ControllerInput fields and horizon_* arrays).");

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
      .def("solve", [](BaselineController& c, const nb::dict& problem) {
        ControllerInput in;
        HorizonReference h;
        input_from_dict(problem, in, h);
        ControllerOutput out;
        c.compute(in, out);
        nb::dict d = output_dict(out);
        d["stage1_zmp_offset"] = Eigen::Vector2d(out.unsaturated_zmp_offset);
        d["relation_residual"] = Eigen::Vector2d(c.last_relation_residual());
        return d;
      }, "problem"_a);

  nb::class_<RecordingController, Controller>(m, "RecordingController")
      .def(nb::init<Controller&, int, int>(), "inner"_a, "capacity"_a, "every"_a = 1, nb::keep_alive<1, 2>())
      .def("problems", [](const RecordingController& r) {
        nb::list out;
        for (const auto& rec : r.records()) {
          nb::dict d = input_dict(rec.input, rec.has_horizon ? &rec.horizon : nullptr);
          out.append(d);
        }
        return out;
      })
      .def("outputs", [](const RecordingController& r) {
        nb::list out;
        for (const auto& rec : r.records()) out.append(output_dict(rec.output));
        return out;
      });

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
  static const std::vector<std::string> target_names = {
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
  using Vec2In = nb::ndarray<const double, nb::shape<2>, nb::device::cpu>;
  using RowOut = nb::ndarray<double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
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
      .def_prop_ro_static("target_names", [](nb::handle) { return target_names; })
      .def("reset", &Walker::reset)
      .def(
          "tick",
          [](Walker& w, Vec2In dcm, Vec2In torso_angle, Vec2In torso_velocity, RowOut out) {
            if (out.shape(0) < target_names.size())
              throw nb::value_error("Walker.tick: out must have at least len(Walker.target_names) elements");
            if (!w.begin_tick()) return false;
            const WalkerTargets& t = w.update(Vec2(dcm(0), dcm(1)), Vec2(torso_angle(0), torso_angle(1)),
                                              Vec2(torso_velocity(0), torso_velocity(1)));
            double* r = out.data();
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
            return true;
          },
          "dcm"_a, "torso_angle"_a, "torso_velocity"_a, "out"_a.noconvert())
      .def_prop_ro("time", &Walker::time)
      .def_prop_ro("phase", &Walker::phase)
      .def_prop_ro("time_in_phase", &Walker::time_in_phase)
      .def_prop_ro("step_duration", &Walker::step_duration)
      .def_prop_ro("max_ticks", &Walker::max_ticks)
      .def_prop_ro("finished", [](const Walker& w) { return w.stats().finished; })
      .def("hold_standing", &Walker::hold_standing, "acting"_a,
           "A push is still acting: the final double support does not end yet (up to standing_time_max).")
      .def_prop_ro("phase_count", [](const Walker& w) { return w.plan().phase_count(); })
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
  dcmpc_register_bench(m, &input_from_dict);
}
