// Minimal downstream program: a short default walk with the ankle controller.
// Exit code 0 iff the walk finishes recovered.
#include <dcmpc/controllers/ankle.hpp>
#include <dcmpc/model/robot.hpp>
#include <dcmpc/pattern/footstep_plan.hpp>
#include <dcmpc/simulation/walking_loop.hpp>

#include <cstdio>
#include <exception>

int main() {
  try {
    const dcmpc::RobotParameters robot;
    dcmpc::GaitParameters gait;
    gait.number_of_steps = 3;
    dcmpc::AnkleParameters ankle_params;
    ankle_params.omega = robot.omega();
    dcmpc::AnkleController ankle(ankle_params);
    dcmpc::WalkingSimulation sim(robot, gait, {}, dcmpc::LoopSettings{}, ankle);
    const dcmpc::SimulationSummary& s = sim.run();
    std::printf("dcmpc consumer: %ld ticks, finished=%d fell=%d, max |xi_err| = %.4f m\n", s.ticks,
                static_cast<int>(s.finished), static_cast<int>(s.fell), s.max_dcm_error);
    return s.recovered() && s.ticks == 4200 ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dcmpc consumer: %s\n", e.what());
    return 2;
  }
}
