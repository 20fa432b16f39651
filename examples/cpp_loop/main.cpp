// The NMPC in your own 1 kHz loop around your own plant.
//
// The plant here is the user's: a linear inverted pendulum with flywheel (LIPFM) integrated in
// this file (COM height z_c, omega = sqrt(g / z_c)): c'' = omega^2 (c - cmp) + f_push / m, the
// torso a double integrator of the hip acceleration. dcmpc provides the pattern and the
// controller (dcmpc::Walker around a dcmpc::NmpcController); per tick the loop
//   1. asks the Walker whether the walk goes on (begin_tick),
//   2. measures the DCM xi = c + c'/omega and the torso state of its plant,
//   3. calls Walker::update(), which calls NmpcController::compute() and returns the targets,
//   4. applies the CMP and the hip acceleration to its plant for one tick.
// A 470 N forward push for 50 ms at the start of the 2nd step (as in the paper's Fig. 3a).
// Exit code 0 iff the walk finished at rest and every controller call had a valid input.
#include <dcmpc/controllers/nmpc/nmpc_controller.hpp>
#include <dcmpc/simulation/presets.hpp>
#include <dcmpc/simulation/walker.hpp>

#include <cmath>
#include <cstdio>
#include <exception>

namespace {

// The user's plant: exact one-tick LIPM propagation for a CMP p held over dt. With
// xi = c + c'/omega and eta = c - c'/omega: xi' = omega (xi - p), eta' = -omega (eta - p).
struct MyPendulum {
  double omega, mass;
  dcmpc::Vec2 com = dcmpc::Vec2::Zero(), com_velocity = dcmpc::Vec2::Zero();
  dcmpc::Vec2 torso_angle = dcmpc::Vec2::Zero(), torso_velocity = dcmpc::Vec2::Zero();

  dcmpc::Vec2 dcm() const { return com + com_velocity / omega; }
  void step(const dcmpc::Vec2& cmp, const dcmpc::Vec2& hip_accel, const dcmpc::Vec2& push_force, double dt) {
    const dcmpc::Vec2 p = cmp - push_force / (mass * omega * omega);  // the push as a CMP shift
    const dcmpc::Vec2 xi = p + std::exp(omega * dt) * (dcm() - p);
    const dcmpc::Vec2 eta = p + std::exp(-omega * dt) * (com - com_velocity / omega - p);
    com = 0.5 * (xi + eta);
    com_velocity = 0.5 * omega * (xi - eta);
    torso_angle += dt * torso_velocity + 0.5 * dt * dt * hip_accel;
    torso_velocity += dt * hip_accel;
  }
};

}  // namespace

int main() {
  try {
    // Table I "flat foot" (the same preset as `dcmpc presets flat-foot`): robot, gait (8 straight
    // steps of 0.15 m, 0.7 s each), loop settings (1 kHz, horizon sampled at 25 ms) and the NMPC
    // parameters made consistent with them (omega, J/(m g), half the foot, the stage time, the
    // loop's torso return PD).
    const dcmpc::Preset preset = dcmpc::preset("flat-foot");
    const dcmpc::RobotParameters& robot = preset.robot;
    const dcmpc::GaitParameters& gait = preset.gait;
    const dcmpc::LoopSettings& loop = preset.loop;
    dcmpc::NmpcController controller(preset.nmpc);  // all memory allocated here

    dcmpc::Walker walker(robot, gait, loop, controller);
    MyPendulum plant{robot.omega(), robot.mass};
    plant.com = gait.origin;

    const int push_phase = 3;  // "the 2nd step" = step 2 = phase 3 (footstep_plan.hpp)
    const double push_duration = 0.05;
    const dcmpc::Vec2 push_force(470.0, 0.0);
    double max_error = 0.0;
    long invalid = 0, ticks = 0;
    while (walker.begin_tick()) {
      const double t = walker.time();
      const bool pushing = walker.phase() == push_phase && walker.time_in_phase() < push_duration - 0.5 * loop.tick;
      const bool push_starts = pushing && walker.time_in_phase() < 0.5 * loop.tick;
      walker.hold_standing(pushing);
      const dcmpc::WalkerTargets& out = walker.update(plant.dcm(), plant.torso_angle, plant.torso_velocity);
      if (out.controller_called && out.command.status == dcmpc::Status::kInvalidInput) ++invalid;
      max_error = std::fmax(max_error, out.dcm_error.norm());
      if (ticks % 1000 == 0 || push_starts)
        std::printf("t = %5.3f s  phase %2d  |xi_err| = %6.4f m  p_c = (%+.4f, %+.4f) m  dT = %+.3f s  %s%s\n", t,
                    out.phase, out.dcm_error.norm(), out.command.zmp_offset.x(), out.command.zmp_offset.y(),
                    out.command.step_time_change, dcmpc::to_string(out.command.status),
                    push_starts ? "  <- 470 N push starts" : "");
      plant.step(out.cmp, out.hip_accel, pushing ? push_force : dcmpc::Vec2::Zero(), loop.tick);
      ++ticks;
    }
    const dcmpc::WalkerStats& s = walker.stats();
    std::printf("walked %ld ticks, %ld NMPC calls (%ld ok, %ld iteration_cap, %ld invalid_input), max |xi_err| = "
                "%.4f m, at rest: %s\n",
                ticks, s.controller_calls, s.status_counts[0], s.status_counts[1], s.status_counts[3], max_error,
                s.came_to_rest ? "yes" : "no");
    return s.finished && s.came_to_rest && invalid == 0 ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cpp_loop: %s\n", e.what());
    return 2;
  }
}
