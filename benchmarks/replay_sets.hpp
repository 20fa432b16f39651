#pragma once
// The two recorded problem sets of the real-time benchmarks (docs/benchmarks.md), shared by
// benchmarks/nmpc_replay_profile.cpp, benchmarks/subqp_agreement.cpp and benchmarks/realtime_table.py:
//   reference: every 20th controller call of a nominal walk and of three pushed walks (470 N forward
//     at step 2, t = 0; 320 N +y at step 2, t = 0.1 s; 320 N -y at step 3, t = 0.2 s; all 0.05 s),
//     as python/dcmpc/experiments/bench.py (RECORDED_WALKS, every = 20);
//   ceiling: the same recording of four walks pushed near the ceiling (95 % of the 21-point
//     max-push map's largest recovered pushes, benchmarks/straight_map.py, 2nd step, 0.05 s: 560 N +x
//     at t = 0; 840 N +x at t = 0.4 s; 620 N +y at 0.4 s; 520 N -y at 0.5 s). Some of these walks fall
//     in this loop; their problems up to the fall are part of the set.
// Recorded with the default NmpcController at horizon H.
#include "dcmpc/controllers/nmpc/nmpc_controller.hpp"
#include "dcmpc/simulation/recording_controller.hpp"
#include "dcmpc/simulation/walking_loop.hpp"

#include <vector>

namespace dcmpc_bench {

struct RecordedSet {
  std::vector<dcmpc::RecordedProblem> problems;  // input.horizon points into problems[k].horizon
  int walks_recovered = 0;
  bool recovered[4] = {};
};

inline RecordedSet record_set(int H, bool ceiling) {
  using namespace dcmpc;
  struct Walk { Vec2 force; int step; double time; };
  const Walk reference[] = {{Vec2(0, 0), 2, 0.0}, {Vec2(470, 0), 2, 0.0}, {Vec2(0, 320), 2, 0.1}, {Vec2(0, -320), 3, 0.2}};
  const Walk ceiling_walks[] = {{Vec2(560, 0), 2, 0.0}, {Vec2(840, 0), 2, 0.4}, {Vec2(0, 620), 2, 0.4}, {Vec2(0, -520), 2, 0.5}};
  const Walk* walks = ceiling ? ceiling_walks : reference;
  RobotParameters robot;
  GaitParameters gait;
  LoopSettings settings;
  NmpcParameters p;
  p.horizon = H;
  p.omega = robot.omega();
  RecordedSet set;
  for (int wi = 0; wi < 4; ++wi) {
    const Walk& w = walks[wi];
    NmpcController inner(p);
    RecordingController rec(inner, 20000, 20);
    PushParameters push;
    push.force = w.force;
    push.step = w.step;
    push.time_in_phase = w.time;
    WalkingSimulation sim(robot, gait, {push}, settings, rec);
    set.recovered[wi] = sim.run().recovered();
    set.walks_recovered += set.recovered[wi] ? 1 : 0;
    set.problems.insert(set.problems.end(), rec.records().begin(), rec.records().end());
  }
  for (RecordedProblem& r : set.problems) r.input.horizon = r.has_horizon ? &r.horizon : nullptr;
  return set;
}

}  // namespace dcmpc_bench
