// nanobind module dcmpc._core: a thin translation layer (numpy in/out), no logic.
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include "dcmpc/controllers/ankle.hpp"
#include "dcmpc/controllers/no_reaction.hpp"
#include "dcmpc/pattern/footstep_plan.hpp"
#include "dcmpc/pattern/preview_control.hpp"
#include "dcmpc/simulation/walking_loop.hpp"

#include <cstring>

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
  d["fall_time_s"] = s.fall_time < 0.0 ? nb::none() : nb::cast(s.fall_time);
  d["end_time_s"] = s.end_time;
  d["max_dcm_error_m"] = s.max_dcm_error;
  d["ticks"] = s.ticks;
  d["controller_calls"] = s.controller_calls;
  d["zmp_outside_support_ticks"] = s.zmp_outside_ticks;
  d["cmp_outside_support_ticks"] = s.cmp_outside_ticks;
  d["first_cmp_outside_support_time_s"] = s.first_cmp_outside_time < 0.0 ? nb::none() : nb::cast(s.first_cmp_outside_time);
  nb::dict st;
  for (int i = 0; i < 4; ++i) st[to_string(static_cast<Status>(i))] = s.status_counts[i];
  d["status_counts"] = st;
  d["applied_impulse_Ns"] = std::vector<double>{s.applied_impulse.x(), s.applied_impulse.y()};
  d["push_start_time_s"] = s.push_start_time < 0.0 ? nb::none() : nb::cast(s.push_start_time);
  d["max_solve_time_us"] = s.max_solve_time_us;
  d["phase_start_times_s"] = s.phase_start_times;
  return d;
}

}  // namespace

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

  nb::class_<PushParameters>(m, "PushParameters")
      .def(nb::init<>())
      .def_rw("force", &PushParameters::force)
      .def_rw("step", &PushParameters::step)
      .def_rw("time_in_step", &PushParameters::time_in_step)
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
      .def("horizon_length", &Controller::horizon_length);
  nb::class_<NoReactionController, Controller>(m, "NoReactionController").def(nb::init<>());

  nb::enum_<AnkleLaw>(m, "AnkleLaw").value("deadbeat", AnkleLaw::kDeadbeat).value("proportional", AnkleLaw::kProportional);
  nb::class_<AnkleParameters>(m, "AnkleParameters")
      .def(nb::init<>())
      .def_rw("law", &AnkleParameters::law)
      .def_rw("gain", &AnkleParameters::gain)
      .def_rw("min_remaining_time", &AnkleParameters::min_remaining_time)
      .def_rw("omega", &AnkleParameters::omega);
  nb::class_<AnkleController, Controller>(m, "AnkleController").def(nb::init<const AnkleParameters&>());

  nb::class_<WalkingSimulation>(m, "WalkingSimulation")
      .def(nb::init<const RobotParameters&, const GaitParameters&, std::vector<PushParameters>, const LoopSettings&,
                    Controller&>(),
           "robot"_a, "gait"_a, "pushes"_a, "settings"_a, "controller"_a, nb::keep_alive<1, 6>())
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
}
