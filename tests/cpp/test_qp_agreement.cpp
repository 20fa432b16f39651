// Agreement of our QP solvers with ProxQP on sub-QPs recorded from pushed and nominal walks
// (both variants): the stage-wise Riccati active set (default backend) and the dense condensed
// active set against ProxQP on the full multiple-shooting sub-QP. The count of recorded QPs per
// walk is reduced in CI (every 100th tick); DCMPC_AGREEMENT_EVERY=7 compares >= 10^4 QPs.
#include "dcmpc/controllers/nmpc/condensed_qp.hpp"
#include "dcmpc/controllers/nmpc/formulation.hpp"
#include "dcmpc/controllers/nmpc/nmpc_controller.hpp"
#include "dcmpc/simulation/recording_controller.hpp"
#include "dcmpc/simulation/walking_loop.hpp"
#include "dcmpc/solvers/box_qp.hpp"
#include "dcmpc/solvers/proxqp_backend.hpp"
#include "solvers/riccati_box_qp.hpp"  // private to the core (src/)

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <algorithm>
#include <iostream>
#include <utility>
#include <vector>

using namespace dcmpc;
using namespace dcmpc::nmpc;

namespace {

struct Stats {
  int qps = 0;
  double max_riccati_vs_proxqp = 0.0;
  double max_dense_vs_riccati = 0.0;
  int active_set_mismatches = 0;
  int compared_bounds = 0;
  int proxqp_unsolved = 0;
  int beyond_1e8 = 0;             // QPs whose solutions differ by more than 1e-8
  int beyond_1e8_ours_better = 0; // ... where ours is feasible and has a cost <= ProxQP's
  int terminal_active = 0;        // axes on which the terminal capture term was active
  std::vector<double> diffs;
};

void compare_walk_inner(NmpcParameters p, const Vec2& force, LoopSettings loop, int every, Stats& st);
// The problems an NMPC with parameters p solved in the default walk pushed by `force` `time` s into step
// `step` (the push's default duration); every `every`-th call recorded.
std::vector<RecordedProblem> pushed_walk_problems(const NmpcParameters& p, const Vec2& force, int every,
                                                  double time = 0.0, int step = 2,
                                                  const LoopSettings& loop = LoopSettings{}) {
  NmpcController inner(p);
  RecordingController rec(inner, 20000, every);
  PushParameters push;
  push.force = force;
  push.step = step;
  push.time_in_phase = time;
  WalkingSimulation sim(RobotParameters{}, GaitParameters{}, {push}, loop, rec);
  sim.run();
  return rec.records();
}

// One recorded problem replayed: the controller solves it (its iterate, ctl.solution(), is the
// linearisation point of the compared QPs) and the formulation is set to its input.
void replay(const RecordedProblem& r, NmpcController& ctl, NmpcFormulation& f) {
  ControllerInput in = r.input;
  in.horizon = r.has_horizon ? &r.horizon : nullptr;
  ControllerOutput out;
  ctl.compute(in, out);
  f.set_input(in);
}

void compare_walk(NmpcParameters p, const Vec2& force, LoopSettings loop, int every, Stats& st) {
  const int before = st.proxqp_unsolved, qps = st.qps;
  compare_walk_inner(p, force, loop, every, st);
  std::cout << "[agreement] walk " << (p.variant == NmpcVariant::kReference ? "reference" : p.terminal_capture ? "capture" : "consistent")
            << " force (" << force.x() << ", " << force.y() << "): QPs " << st.qps - qps << ", ProxQP unsolved "
            << st.proxqp_unsolved - before << "\n";
}
void compare_walk_inner(NmpcParameters p, const Vec2& force, LoopSettings loop, int every, Stats& st) {
  const std::vector<RecordedProblem> records = pushed_walk_problems(p, force, every, 0.0, 2, loop);
  // Replay: the linearisation point of each compared QP is the controller's own iterate.
  NmpcController ctl(p);
  NmpcFormulation f(p);
  const int n = f.variables(), nr = f.reduced_variables();
  DenseQp full(n, f.equalities(), 0), dense(nr, 0, 0);
  QpSolution full_sol(n, f.equalities(), 0), dense_sol(nr, 0, 0);
  ProxQpBackend proxqp(n, f.equalities(), 0);
  BoxQpSolver box(nr);
  CondensedQpBuilder condenser(f);
  RiccatiBoxQpSolver<2, kReducedStageSize, kMaxHorizon> riccati;
  auto stage_qp = std::make_unique<NmpcStageQp>();
  QpSettings tight;
  tight.tolerance = 1e-12;
  tight.max_iterations = 10000;  // (was 2000; the ProxQP reference solves skipped as unsolved are not iteration caps here)
  f.fill_cost(full);
  for (const RecordedProblem& r : records) {
    replay(r, ctl, f);
    const Eigen::VectorXd v = ctl.solution();
    // full QP by ProxQP
    f.fill_bounds(full);
    f.fill_equalities(v, full);
    if (f.terminal_weight() > 0.0) {
      f.fill_terminal_cost(v, full);
      for (int a = 0; a < 2; ++a) {
        double s = 0.0;
        if (f.terminal_target(v, a, s)) ++st.terminal_active;
      }
    }
    full.hessian_changed = true;
    const QpStatus ps = proxqp.solve(full, full_sol, tight);
    if (ps != QpStatus::kSolved) {
      ++st.proxqp_unsolved;
      continue;  // counted and reported; the comparison needs a solved reference
    }
    // stage-wise Riccati
    f.fill_stagewise(v, *stage_qp);
    ASSERT_EQ(riccati.solve(*stage_qp, 1000, true), StagewiseStatus::kSolved);
    // dense condensed active set
    condenser.fill(f, v, dense);
    QpSettings cold;
    cold.max_iterations = 5000;
    ASSERT_EQ(box.solve(dense, dense_sol, cold), QpStatus::kSolved);
    double diff = 0.0;
    for (int i = 0; i < f.horizon(); ++i)
      for (int q = 0; q < kReducedStageSize; ++q) {
        const int k = NmpcFormulation::index(i, kReducedToFull[q]);
        const double zr = riccati.u(i)[q];
        diff = std::max(diff, std::abs(zr - full_sol.x[k]));
        st.max_dense_vs_riccati = std::max(st.max_dense_vs_riccati, std::abs(zr - dense_sol.x[kReducedStageSize * i + q]));
        // active set: compare the bounds that are strictly active in ProxQP's solution
        // (|multiplier| > 1e-7) and the non-degenerate free ones; fixed variables are skipped.
        const double lb = full.lb[k], ub = full.ub[k];
        if (lb == ub) continue;
        const double z = full_sol.z_box[k];
        const signed char ours = riccati.state(i, q);
        if (std::abs(z) > 1e-7) {
          ++st.compared_bounds;
          const signed char theirs = z < 0 ? -1 : 1;
          if (ours != theirs) ++st.active_set_mismatches;
        } else if (full_sol.x[k] > lb + 1e-7 && full_sol.x[k] < ub - 1e-7) {
          ++st.compared_bounds;
          if (ours != 0) ++st.active_set_mismatches;
        }
      }
    st.max_riccati_vs_proxqp = std::max(st.max_riccati_vs_proxqp, diff);
    st.diffs.push_back(diff);
    if (diff > 1e-8) {
      ++st.beyond_1e8;
      // Which one is the better solution of the same QP? Expand ours to the full layout and
      // compare cost (g = 0: 1/2 v'Hv) and feasibility.
      Eigen::VectorXd z(nr), ours(n);
      for (int i = 0; i < f.horizon(); ++i) z.segment<kReducedStageSize>(kReducedStageSize * i) = riccati.u(i);
      f.expand(z, v, ours);
      const double cost_ours = 0.5 * ours.dot(full.H * ours) + full.g.dot(ours),
                   cost_theirs = 0.5 * full_sol.x.dot(full.H * full_sol.x) + full.g.dot(full_sol.x);
      const double viol_ours = qp_constraint_violation(full, ours), viol_theirs = qp_constraint_violation(full, full_sol.x);
      if (viol_ours < 1e-10 && cost_ours <= cost_theirs + 1e-12 * (1.0 + std::abs(cost_theirs))) ++st.beyond_1e8_ours_better;
      else
        std::cout << "[agreement] worse: cost ours " << cost_ours << " theirs " << cost_theirs << " viol ours " << viol_ours
                  << " theirs " << viol_theirs << "\n";
    }
    ++st.qps;
  }
}

int every_from_env(int fallback) {
  const char* e = std::getenv("DCMPC_AGREEMENT_EVERY");
  return e ? std::max(1, std::atoi(e)) : fallback;
}

}  // namespace

TEST(QpAgreement, RiccatiAndDenseActiveSetMatchProxQp) {
  const int every = every_from_env(100);
  Stats st;
  NmpcParameters consistent;
  consistent.omega = RobotParameters{}.omega();
  NmpcParameters reference = NmpcParameters::reference_defaults();
  reference.omega = consistent.omega;
  LoopSettings ref_loop;
  ref_loop.carry_step_change_over_touchdown = true;
  ref_loop.integrator_scale = 1.0;
  NmpcParameters capture = consistent;  // with the terminal capture condition
  capture.terminal_capture = true;
  for (const Vec2& force : {Vec2(0, 0), Vec2(470, 0), Vec2(0, 320), Vec2(0, -320), Vec2(300, 200)}) {
    compare_walk(consistent, force, LoopSettings{}, every, st);
    compare_walk(reference, force, ref_loop, every, st);
  }
  // pushes beyond what the plan keeps inside the capture bound: the terminal term is active (-y: 300 N,
  // a walk that falls early, e.g. 340 N, gives mostly QPs that ProxQP leaves unsolved)
  for (const Vec2& force : {Vec2(0, 0), Vec2(560, 0), Vec2(0, 400), Vec2(0, -300)})
    compare_walk(capture, force, LoopSettings{}, every, st);
  std::cout << "[agreement] QPs " << st.qps << ", max |riccati - proxqp| " << st.max_riccati_vs_proxqp
            << ", max |dense - riccati| " << st.max_dense_vs_riccati << ", active-set mismatches "
            << st.active_set_mismatches << " of " << st.compared_bounds << " compared bounds, ProxQP unsolved "
            << st.proxqp_unsolved << ", terminal capture term active on " << st.terminal_active << " axes\n";
  RecordProperty("qps", st.qps);
  EXPECT_GT(st.qps, 500);
  EXPECT_GT(st.terminal_active, 0);  // the terminal capture term is part of the comparison
  // ProxQP itself sometimes stops at its iteration cap at this tight tolerance; those QPs are
  // skipped (no reference) and must stay rare.
  EXPECT_LE(st.proxqp_unsolved, st.qps / 50 + 1);
  std::sort(st.diffs.begin(), st.diffs.end());
  const double p95 = st.diffs[st.diffs.size() * 95 / 100];
  std::cout << "[agreement] |riccati - proxqp|: median " << st.diffs[st.diffs.size() / 2] << ", p95 " << p95
            << "; QPs beyond 1e-8: " << st.beyond_1e8 << ", of which ours is feasible with a cost <= ProxQP's: "
            << st.beyond_1e8_ours_better << "\n";
  EXPECT_LT(st.diffs[st.diffs.size() / 2], 1e-10);
  EXPECT_LT(p95, 1e-8);
  EXPECT_LT(st.max_riccati_vs_proxqp, 1e-8);
  // Beyond 1e-8 the difference is ProxQP's accuracy (its residual tolerance, not the solution
  // error, is 1e-12): ours must then be at least as good a solution of the same QP.
  EXPECT_EQ(st.beyond_1e8, st.beyond_1e8_ours_better);
  EXPECT_LT(st.max_dense_vs_riccati, 1e-9);
  EXPECT_EQ(st.active_set_mismatches, 0);
}

// The multi-step lookahead (lookahead_steps = 1, 2): the stage-wise Riccati active set with the later
// steps' inputs (13 per stage) and the dense condensed active set against ProxQP on the full sub-QP
// (with the later steps' delta u, delta T, delta b and their chained relations), on sub-QPs recorded
// from pushed walks of the controller with the option on. Compared: every variable of the full layout
// except the states and delta_b (the sub-QP's inputs), to 1e-5.
TEST(QpAgreement, LookaheadBackendsMatchProxQp) {
  // every 120th tick (DCMPC_AGREEMENT_EVERY overrides): about 250 QPs; ProxQP on the 16H / 21H-variable
  // full QP is the slow part (about 1 s per QP on the shared 2-core machine)
  const int every = every_from_env(120);
  int qps = 0, unsolved = 0, planned = 0;
  double worst_riccati = 0.0, worst_dense = 0.0;
  std::vector<double> diffs;
  // (N, push, slack options: 0 w_db on every delta b, 1 at the chain's end, 2 normalised, 3 both; + 4: the
  // chain-end capture condition on every stage)
  struct LookaheadWalk {
    int N;
    Vec2 force;
    int slack;
  };
  const LookaheadWalk walks[] = {{1, Vec2(0, 0), 0},   {1, Vec2(0, 400), 0},  {2, Vec2(500, 0), 0},
                                 {2, Vec2(0, -350), 0}, {1, Vec2(0, 420), 1},  {2, Vec2(520, 0), 3},
                                 {1, Vec2(0, -380), 2}, {1, Vec2(0, 450), 7},  {2, Vec2(0, -400), 7}};
  for (const auto& [N, force, slack] : walks) {
    {
      NmpcParameters p;
      p.omega = RobotParameters{}.omega();
      p.lookahead_steps = N;
      p.lookahead_slack_at_end = slack & 1;
      p.lookahead_slack_normalised = slack & 2;
      p.lookahead_capture = slack & 4;
      if (p.lookahead_capture) p.terminal_capture_stages = p.horizon;
      const std::vector<RecordedProblem> records = pushed_walk_problems(p, force, every);
      NmpcController ctl(p);
      NmpcFormulation f(p);
      const int n = f.variables(), nr = f.reduced_variables(), H = f.horizon();
      DenseQp full(n, f.equalities(), 0), dense(nr, 0, 0);
      QpSolution full_sol(n, f.equalities(), 0), dense_sol(nr, 0, 0);
      ProxQpBackend proxqp(n, f.equalities(), 0);
      BoxQpSolver box(nr);
      CondensedQpBuilder condenser(f);
      auto riccati = std::make_unique<RiccatiBoxQpSolver<2, kLookaheadStageSize, kMaxHorizon>>();
      auto base = std::make_unique<NmpcStageQp>();
      auto stage = std::make_unique<NmpcLookaheadStageQp>();
      QpSettings tight;
      tight.tolerance = 1e-12;
      tight.max_iterations = 3000;
      f.fill_cost(full);
      Eigen::VectorXd z(nr), ours(n), dense_full(n);
      for (const RecordedProblem& r : records) {
        replay(r, ctl, f);
        const Eigen::VectorXd v = ctl.solution();
        for (int i = 0; i < H; ++i)
          for (int j = 0; j < N; ++j) planned += f.lookahead_valid(i, j);
        f.fill_bounds(full);
        f.fill_equalities(v, full);
        f.fill_offset_cost(full);  // the delta b weights of this call (the slack options)
        if (f.chain_capture_on()) f.fill_terminal_cost(v, full);  // the chain-end capture rows active at v
        full.hessian_changed = true;
        if (proxqp.solve(full, full_sol, tight) != QpStatus::kSolved) {
          ++unsolved;
          continue;
        }
        f.fill_stagewise(v, *base);
        stage->horizon = base->horizon;
        stage->x0 = base->x0;
        stage->QN = base->QN;
        stage->qN = base->qN;
        for (int i = 0; i < H; ++i) f.fill_stagewise_lookahead(v, i, *base, *stage);
        ASSERT_EQ(riccati->solve(*stage, 1000, true), StagewiseStatus::kSolved);
        for (int i = 0; i < H; ++i) {
          z.segment<kReducedStageSize>(kReducedStageSize * i) = riccati->u(i).head<kReducedStageSize>();
          for (int j = 0; j < N; ++j)
            for (int q = 0; q < kLookaheadReducedSize; ++q)
              z[f.reduced_lookahead_index(i, j, q)] = riccati->u(i)[kReducedStageSize + kLookaheadReducedSize * j + q];
        }
        f.expand(z, v, ours);
        condenser.fill(f, v, dense);
        QpSettings cold;
        cold.max_iterations = 5000;
        ASSERT_EQ(box.solve(dense, dense_sol, cold), QpStatus::kSolved);
        f.expand(dense_sol.x, v, dense_full);
        double d_r = 0.0, d_d = 0.0;
        for (int k = 0; k < n; ++k) {
          const bool state_or_offset =
              k < kStageSize * H ? (k % kStageSize == kStateX || k % kStageSize == kStateY || k % kStageSize == kOffsetX ||
                                    k % kStageSize == kOffsetY)
                                 : ((k - kStageSize * H) % kLookaheadSize >= kLOffsetX);
          if (state_or_offset) continue;
          d_r = std::max(d_r, std::abs(ours[k] - full_sol.x[k]));
          d_d = std::max(d_d, std::abs(dense_full[k] - full_sol.x[k]));
        }
        worst_riccati = std::max(worst_riccati, d_r);
        worst_dense = std::max(worst_dense, d_d);
        diffs.push_back(d_r);
        ++qps;
      }
    }
  }
  std::sort(diffs.begin(), diffs.end());
  std::cout << "[agreement lookahead] QPs " << qps << " (" << planned << " planned later steps), ProxQP unsolved "
            << unsolved << ": max |riccati - proxqp| " << worst_riccati << " (median " << diffs[diffs.size() / 2]
            << "), max |dense - proxqp| " << worst_dense << "\n";
  RecordProperty("qps", qps);
  EXPECT_GE(qps, 200);
  EXPECT_GT(planned, qps);
  // ProxQP at 1e-12 stops at its cap more often than on the 11H problem (the later steps' rows carry
  // E^j ~ 12.8 per step): measured 25 of 530 at a 10000-iteration cap; those QPs have no reference and are skipped
  EXPECT_LE(unsolved, qps / 5 + 1);
  EXPECT_LT(worst_riccati, 1e-5);
  EXPECT_LT(worst_dense, 1e-5);
}

// Several bounds per active-set iteration (the projected step, docs/solver.md) against one bound
// per iteration, on sub-QPs recorded from walks pushed near the ceiling of the max-push map (the
// hardest QPs) at H = 30: both warm-started along the walk as in the controller and both solved
// to optimality; the optimum of the strictly convex QP is unique, so the solutions must agree to
// round-off; the projected step must actually be taken (and is reported with the iteration counts).
TEST(QpAgreement, ProjectedStepMatchesOneBoundPerIteration) {
  const int every = every_from_env(20);
  NmpcParameters p;
  p.omega = RobotParameters{}.omega();
  p.horizon = 30;
  int qps = 0, projected = 0;
  long long it_on = 0, it_off = 0, rejected = 0, cost_evaluations = 0;
  int max_on = 0, max_off = 0;
  double worst = 0.0;
  struct Push { Vec2 force; int step; double time; };
  for (const Push& w : {Push{Vec2(0, 0), 2, 0.0}, Push{Vec2(590, 0), 2, 0.0}, Push{Vec2(880, 0), 2, 0.4},
                        Push{Vec2(0, 650), 2, 0.4}, Push{Vec2(0, -550), 2, 0.5}}) {
    const std::vector<RecordedProblem> records = pushed_walk_problems(p, w.force, every, w.time, w.step);
    NmpcController ctl(p);
    NmpcFormulation f(p);
    auto on = std::make_unique<RiccatiBoxQpSolver<2, kReducedStageSize, kMaxHorizon>>();
    auto off = std::make_unique<RiccatiBoxQpSolver<2, kReducedStageSize, kMaxHorizon>>();
    off->set_projected_add(false);
    if (const char* e = std::getenv("DCMPC_PROJECTED_MIN_STEP")) on->set_projected_min_step(std::atof(e));
    auto stage_qp = std::make_unique<NmpcStageQp>();
    for (const RecordedProblem& r : records) {
      replay(r, ctl, f);
      f.fill_stagewise(ctl.solution(), *stage_qp);
      ASSERT_EQ(on->solve(*stage_qp, 10000, true), StagewiseStatus::kSolved);
      ASSERT_EQ(off->solve(*stage_qp, 10000, true), StagewiseStatus::kSolved);
      double d = 0.0;
      for (int i = 0; i < f.horizon(); ++i) d = std::max(d, (on->u(i) - off->u(i)).cwiseAbs().maxCoeff());
      worst = std::max(worst, d);
      it_on += on->iterations();
      it_off += off->iterations();
      max_on = std::max(max_on, on->iterations());
      max_off = std::max(max_off, off->iterations());
      projected += on->projected_steps();
      rejected += on->projected_rejected();
      cost_evaluations += on->cost_evaluations();
      ++qps;
    }
  }
  std::cout << "[projected step] QPs " << qps << " at H = 30: max |on - off| " << worst << "; QP iterations total "
            << it_on << " (off " << it_off << "), max per QP " << max_on << " (off " << max_off << "), projected steps "
            << projected << " (iterations whose candidates were all rejected " << rejected << ", cost evaluations "
            << cost_evaluations << ")\n";
  EXPECT_GT(qps, 200);
  EXPECT_GT(projected, 0);
  EXPECT_LT(worst, 1e-9);
}

// The primal-dual warm-start phase (docs/solver.md) against the primal active set alone, on the
// sub-QPs of ProjectedStepMatchesOneBoundPerIteration (H = 30, walks pushed near the ceiling):
//  - warm-started along each walk as in the controller (phase on: 10 iterations, the controller's
//    setting): both solve every QP, the solutions agree to 1e-9 (the optimum is unique);
//  - cold-started with a phase of 1 iteration: where it does not converge, the active set must
//    run from the untouched start exactly as without the phase (bit-identical inputs, one
//    iteration more); where it converges, that iteration is the only one.
TEST(QpAgreement, PrimalDualPhaseMatchesActiveSet) {
  const int every = every_from_env(20);
  NmpcParameters p;
  p.omega = RobotParameters{}.omega();
  p.horizon = 30;
  int qps = 0, converged = 0, restored = 0, converged1 = 0;
  long long it_on = 0, it_off = 0;
  int max_on = 0, max_off = 0;
  double worst = 0.0, worst1 = 0.0;
  struct Push { Vec2 force; int step; double time; };
  for (const Push& w : {Push{Vec2(0, 0), 2, 0.0}, Push{Vec2(590, 0), 2, 0.0}, Push{Vec2(880, 0), 2, 0.4},
                        Push{Vec2(0, 650), 2, 0.4}, Push{Vec2(0, -550), 2, 0.5}}) {
    const std::vector<RecordedProblem> records = pushed_walk_problems(p, w.force, every, w.time, w.step);
    NmpcController ctl(p);
    NmpcFormulation f(p);
    using Solver = RiccatiBoxQpSolver<2, kReducedStageSize, kMaxHorizon>;
    auto on = std::make_unique<Solver>(), off = std::make_unique<Solver>();
    auto one = std::make_unique<Solver>(), cold = std::make_unique<Solver>();
    on->set_primal_dual_iterations(10);
    one->set_primal_dual_iterations(1);
    auto stage_qp = std::make_unique<NmpcStageQp>();
    for (const RecordedProblem& r : records) {
      replay(r, ctl, f);
      f.fill_stagewise(ctl.solution(), *stage_qp);
      ASSERT_EQ(on->solve(*stage_qp, 10000, true), StagewiseStatus::kSolved);
      ASSERT_EQ(off->solve(*stage_qp, 10000, true), StagewiseStatus::kSolved);
      EXPECT_EQ(off->primal_dual_iterations_run(), 0);
      double d = 0.0;
      for (int i = 0; i < f.horizon(); ++i) d = std::max(d, (on->u(i) - off->u(i)).cwiseAbs().maxCoeff());
      worst = std::max(worst, d);
      it_on += on->iterations();
      it_off += off->iterations();
      max_on = std::max(max_on, on->iterations());
      max_off = std::max(max_off, off->iterations());
      converged += on->primal_dual_converged() ? 1 : 0;
      // cold, one primal-dual iteration
      ASSERT_EQ(one->solve(*stage_qp, 10000, false), StagewiseStatus::kSolved);
      ASSERT_EQ(cold->solve(*stage_qp, 10000, false), StagewiseStatus::kSolved);
      EXPECT_EQ(one->primal_dual_iterations_run(), 1);
      if (one->primal_dual_converged()) {
        ++converged1;
        EXPECT_EQ(one->iterations(), 1);
        for (int i = 0; i < f.horizon(); ++i) worst1 = std::max(worst1, (one->u(i) - cold->u(i)).cwiseAbs().maxCoeff());
      } else {
        ++restored;
        EXPECT_EQ(one->iterations(), cold->iterations() + 1);
        for (int i = 0; i < f.horizon(); ++i) {
          ASSERT_EQ(one->u(i), cold->u(i)) << "stage " << i;
          for (int j = 0; j < kReducedStageSize; ++j) ASSERT_EQ(one->state(i, j), cold->state(i, j));
        }
      }
      ++qps;
    }
  }
  std::cout << "[primal-dual phase] QPs " << qps << " at H = 30: max |on - off| " << worst << "; QP iterations total "
            << it_on << " (off " << it_off << "), max per QP " << max_on << " (off " << max_off << "), phase converged on "
            << converged << "; cold with 1 phase iteration: converged " << converged1 << " (max |diff| " << worst1
            << "), restored and finished by the active set " << restored << "\n";
  EXPECT_GT(qps, 200);
  EXPECT_GT(converged, qps / 2);
  EXPECT_GT(restored, 0);
  EXPECT_LT(worst, 1e-9);
  EXPECT_LT(worst1, 1e-9);
}

// The fallback with an a-priori iteration count (docs/solver.md, "The fallback"): sub-QPs recorded
// from walks pushed near the ceiling, solved with a small active-set budget (cold start, so that
// most of them reach it) and the fixed-count interior-point pass + crossover, against ProxQP on
// the full sub-QP (H = 15) and against the same solver without a budget (H = 15 and 30). Every answer must be feasible; a
// crossover answer (status solved) must be the optimum; an interior-point answer (iteration_cap)
// no worse than the active set's last iterate, with the residual it reports.
TEST(QpAgreement, FallbackAfterTheBudgetMatchesProxQp) {
  const int every = every_from_env(80);
  const int budget = std::getenv("DCMPC_FALLBACK_BUDGET") ? std::atoi(std::getenv("DCMPC_FALLBACK_BUDGET")) : 1;
  const int ip_iterations = std::getenv("DCMPC_FALLBACK_K") ? std::atoi(std::getenv("DCMPC_FALLBACK_K")) : 20;
  int qps = 0, fallbacks = 0, crossover = 0, interior = 0, proxqp_unsolved = 0;
  double worst_crossover = 0.0, worst_ip = 0.0, worst_residual_ip = 0.0, worst_residual_crossover = 0.0, worst_vs_exact = 0.0;
  struct Walk { int H; Vec2 force; int step; double time; };
  for (const Walk& w : {Walk{15, Vec2(560, 0), 2, 0.0}, Walk{15, Vec2(0, 620), 2, 0.4}, Walk{30, Vec2(840, 0), 2, 0.4},
                        Walk{30, Vec2(0, -520), 2, 0.5}}) {
    NmpcParameters p;
    p.omega = RobotParameters{}.omega();
    p.horizon = w.H;
    const std::vector<RecordedProblem> records = pushed_walk_problems(p, w.force, every, w.time, w.step);
    NmpcController ctl(p);
    NmpcFormulation f(p);
    const int n = f.variables();
    DenseQp full(n, f.equalities(), 0);
    QpSolution full_sol(n, f.equalities(), 0);
    ProxQpBackend proxqp(n, f.equalities(), 0);
    QpSettings tight;
    tight.tolerance = 1e-12;
    tight.max_iterations = 10000;
    f.fill_cost(full);
    auto capped = std::make_unique<RiccatiBoxQpSolver<2, kReducedStageSize, kMaxHorizon>>();
    auto exact = std::make_unique<RiccatiBoxQpSolver<2, kReducedStageSize, kMaxHorizon>>();
    auto plain = std::make_unique<RiccatiBoxQpSolver<2, kReducedStageSize, kMaxHorizon>>();  // the budget without the fallback
    capped->set_fallback_iterations(ip_iterations);
    auto stage_qp = std::make_unique<NmpcStageQp>();
    for (const RecordedProblem& r : records) {
      replay(r, ctl, f);
      const Eigen::VectorXd v = ctl.solution();
      f.fill_stagewise(v, *stage_qp);
      ASSERT_EQ(exact->solve(*stage_qp, 10000, false), StagewiseStatus::kSolved);
      const StagewiseStatus s = capped->solve(*stage_qp, budget, false);
      const StagewiseStatus s_plain = plain->solve(*stage_qp, budget, false);
      ++qps;
      if (capped->path() == StagewisePath::kActiveSet) {  // solved within the budget: as without the fallback
        ASSERT_EQ(s, StagewiseStatus::kSolved);
        ASSERT_EQ(s_plain, StagewiseStatus::kSolved);
        continue;
      }
      ASSERT_EQ(s_plain, StagewiseStatus::kIterationCap);
      ++fallbacks;
      EXPECT_EQ(capped->fallback_iterations_run(), ip_iterations);
      // feasible, and the residual it reports is that of the returned point
      double d_exact = 0.0;
      for (int i = 0; i < f.horizon(); ++i) {
        const auto& st = stage_qp->stage[static_cast<size_t>(i)];
        ASSERT_TRUE(((capped->u(i) - st.lb).array() >= 0.0).all() && ((st.ub - capped->u(i)).array() >= 0.0).all());
        d_exact = std::max(d_exact, (capped->u(i) - exact->u(i)).cwiseAbs().maxCoeff());
      }
      const double reported = capped->fallback_residual();
      EXPECT_NEAR(capped->kkt_residual(*stage_qp), reported, 1e-15 + 1e-12 * reported);
      if (w.H > 15) {  // ProxQP on the 330-variable full QP is slow: H = 30 against the unbudgeted solver only
        if (capped->path() == StagewisePath::kCrossover) {
          EXPECT_EQ(s, StagewiseStatus::kSolved);
          ++crossover;
          worst_vs_exact = std::max(worst_vs_exact, d_exact);
          worst_residual_crossover = std::max(worst_residual_crossover, reported);
        } else {
          EXPECT_EQ(s, StagewiseStatus::kIterationCap);
          ++interior;
          worst_residual_ip = std::max(worst_residual_ip, reported);
        }
        continue;
      }
      f.fill_bounds(full);
      f.fill_equalities(v, full);
      full.hessian_changed = true;
      if (proxqp.solve(full, full_sol, tight) != QpStatus::kSolved) {
        ++proxqp_unsolved;
        continue;
      }
      double d = 0.0;
      for (int i = 0; i < f.horizon(); ++i)
        for (int q = 0; q < kReducedStageSize; ++q)
          d = std::max(d, std::abs(capped->u(i)[q] - full_sol.x[NmpcFormulation::index(i, kReducedToFull[q])]));
      if (capped->path() == StagewisePath::kCrossover) {
        EXPECT_EQ(s, StagewiseStatus::kSolved);
        ++crossover;
        worst_crossover = std::max(worst_crossover, d);
        worst_vs_exact = std::max(worst_vs_exact, d_exact);
        worst_residual_crossover = std::max(worst_residual_crossover, reported);
      } else {
        EXPECT_EQ(s, StagewiseStatus::kIterationCap);
        ++interior;
        worst_ip = std::max(worst_ip, d);
        worst_residual_ip = std::max(worst_residual_ip, reported);
        // no worse than the active set's last iterate (the budget without the fallback)
        double J_capped = 0.0, J_plain = 0.0;
        {
          for (int pass = 0; pass < 2; ++pass) {
            auto& solver = pass == 0 ? *capped : *plain;
            Eigen::Vector2d x = stage_qp->x0;
            double J = 0.0;
            for (int i = 0; i < f.horizon(); ++i) {
              const auto& st = stage_qp->stage[static_cast<size_t>(i)];
              const auto& u = solver.u(i);
              J += 0.5 * x.dot(st.Q * x) + u.dot(st.S * x) + 0.5 * u.dot(st.R * u) + st.q.dot(x) + st.r.dot(u);
              x = st.A * x + st.B * u + st.c;
            }
            J += 0.5 * x.dot(stage_qp->QN * x) + stage_qp->qN.dot(x);
            (pass == 0 ? J_capped : J_plain) = J;
          }
        }
        EXPECT_LE(J_capped, J_plain + 1e-12 * (1.0 + std::abs(J_plain)));
      }
    }
  }
  std::cout << "[fallback] QPs " << qps << ", active-set budget " << budget << ", interior-point iterations "
            << ip_iterations << ": fallback on " << fallbacks << " (crossover verified " << crossover
            << ", interior-point answer " << interior << ", ProxQP unsolved " << proxqp_unsolved
            << "); at H = 15: max |crossover - proxqp| " << worst_crossover << ", max |crossover - exact| " << worst_vs_exact
            << ", max residual crossover " << worst_residual_crossover << "; max |interior point - proxqp| (H = 15) " << worst_ip
            << ", max residual " << worst_residual_ip << "\n";
  EXPECT_GT(qps, 100);
  EXPECT_GT(fallbacks, qps / 2);  // the small budget forces the fallback on most of them
  EXPECT_LT(worst_crossover, 1e-8);
  EXPECT_LT(worst_vs_exact, 1e-9);
  EXPECT_GE(crossover, (fallbacks - proxqp_unsolved) * 9 / 10);
}
