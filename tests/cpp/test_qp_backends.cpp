// The QP backends behind include/dcmpc/solvers/qp.hpp: ProxQpBackend (proxsuite, dense) and
// BoxQpSolver agree on box-only QPs; ProxQP solves equality + box problems (KKT check);
// non-finite data yield kFailed without throwing; and one ProxQpBackend solving a sequence of
// changing problems (its update path, as inside the NMPC) gives the same answers as fresh solves.
#include "dcmpc/controllers/nmpc/condensed_qp.hpp"
#include "dcmpc/controllers/nmpc/formulation.hpp"
#include "dcmpc/solvers/box_qp.hpp"
#include "dcmpc/solvers/proxqp_backend.hpp"
#include "test_utils.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <limits>
#include <random>
#include <vector>

namespace {

using dcmpc::BoxQpSolver;
using dcmpc::DenseQp;
using dcmpc::ProxQpBackend;
using dcmpc::QpSettings;
using dcmpc::QpSolution;
using dcmpc::QpStatus;
using dcmpc::Vec2;
using dcmpc::test::random_box_qp;

const double kInf = std::numeric_limits<double>::infinity();
const double kNaN = std::numeric_limits<double>::quiet_NaN();

QpSettings tight(int max_iterations = 1000) {
  QpSettings s;
  s.tolerance = 1e-12;
  s.max_iterations = max_iterations;
  return s;
}

TEST(QpBackends, ProxQpAndBoxQpAgreeOnBoxOnlyProblems) {
  std::mt19937 rng(21);
  double worst = 0.0;
  int count = 0;
  for (int n : {5, 12, 30, 60, 105}) {
    for (int rep = 0; rep < 4; ++rep) {
      DenseQp qp(n, 0, 0);
      random_box_qp(rng, qp, 0.1, 0.15, rep % 2 ? kInf : 1e20);
      BoxQpSolver box(n);
      QpSolution sb(n, 0, 0);
      ASSERT_EQ(box.solve(qp, sb, QpSettings{}), QpStatus::kSolved);
      ProxQpBackend prox(n, 0, 0);
      QpSolution sp(n, 0, 0);
      const QpStatus st = prox.solve(qp, sp, tight());
      EXPECT_EQ(st, QpStatus::kSolved) << "n " << n << " rep " << rep << ": " << dcmpc::to_string(st);
      EXPECT_TRUE(sp.valid);
      const double d = (sp.x - sb.x).cwiseAbs().maxCoeff();
      worst = std::max(worst, d);
      EXPECT_LT(d, 1e-8) << "n " << n << " rep " << rep;
      // same multiplier convention (z_box = -gradient on active bounds)
      EXPECT_LT((sp.z_box - sb.z_box).cwiseAbs().maxCoeff(), 1e-6) << "n " << n << " rep " << rep;
      ++count;
    }
  }
  std::cout << "[ proxqp vs box qp ] " << count << " box-only problems, max |x difference| " << worst << "\n";
}

TEST(QpBackends, ProxQpSolvesEqualityAndBoxProblems) {
  std::mt19937 rng(22);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  double worst_eq = 0.0, worst_stat = 0.0, worst_compl = 0.0;
  int active = 0;
  for (int n : {8, 20, 50, 100}) {
    for (int rep = 0; rep < 3; ++rep) {
      const int m = std::max(1, n / 4);
      DenseQp qp(n, m, 0);
      random_box_qp(rng, qp, 0.0, 0.1);
      for (int i = 0; i < m; ++i)
        for (int j = 0; j < n; ++j) qp.A(i, j) = U(rng);
      // b from a point strictly inside the box: the problem is feasible
      Eigen::VectorXd x0(n);
      for (int j = 0; j < n; ++j) {
        const double lo = std::max(qp.lb[j], -1.0), hi = std::min(qp.ub[j], 1.0);
        x0[j] = lo + (0.25 + 0.5 * (0.5 + 0.5 * U(rng))) * (hi - lo);
      }
      qp.b = qp.A * x0;
      ProxQpBackend prox(n, m, 0);
      QpSolution s(n, m, 0);
      ASSERT_EQ(prox.solve(qp, s, tight()), QpStatus::kSolved) << "n " << n;
      const Eigen::VectorXd& x = s.x;
      const double eq = (qp.A * x - qp.b).cwiseAbs().maxCoeff();
      const double box = std::max((qp.lb - x).maxCoeff(), (x - qp.ub).maxCoeff());
      const Eigen::VectorXd grad = qp.H * x + qp.g;
      const double scale = 1.0 + grad.cwiseAbs().maxCoeff() + qp.g.cwiseAbs().maxCoeff();
      const double stat = (grad + qp.A.transpose() * s.y + s.z_box).cwiseAbs().maxCoeff() / scale;
      double compl_viol = 0.0;
      for (int j = 0; j < n; ++j) {
        // z_box > 0 only at the upper bound, < 0 only at the lower bound (ProxQP's convention)
        if (s.z_box[j] > 1e-7) {
          compl_viol = std::max(compl_viol, qp.ub[j] - x[j]);
          ++active;
        }
        if (s.z_box[j] < -1e-7) {
          compl_viol = std::max(compl_viol, x[j] - qp.lb[j]);
          ++active;
        }
      }
      EXPECT_LT(eq, 1e-9) << "n " << n;
      EXPECT_LT(box, 1e-9) << "n " << n;
      EXPECT_LT(stat, 1e-8) << "n " << n;
      EXPECT_LT(compl_viol, 1e-8) << "n " << n;
      // no worse than the feasible point the data were built from
      EXPECT_LE(0.5 * x.dot(qp.H * x) + qp.g.dot(x), 0.5 * x0.dot(qp.H * x0) + qp.g.dot(x0) + 1e-9);
      worst_eq = std::max(worst_eq, eq);
      worst_stat = std::max(worst_stat, stat);
      worst_compl = std::max(worst_compl, compl_viol);
    }
  }
  std::cout << "[ proxqp equality + box ] max |Ax - b| " << worst_eq << ", max relative stationarity " << worst_stat
            << ", max complementarity violation " << worst_compl << ", active bounds " << active << "\n";
  EXPECT_GT(active, 10);
}

DenseQp small_equality_problem() {
  const int n = 10, m = 3;
  std::mt19937 rng(23);
  DenseQp qp(n, m, 0);
  random_box_qp(rng, qp, 0.0, 0.0);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < n; ++j) qp.A(i, j) = U(rng);
  qp.b = qp.A * (0.5 * (qp.lb + qp.ub));
  return qp;
}

// NaN or inf anywhere in the data (H, g, A, b): kFailed, solution marked invalid, no exception
// (solve() is noexcept: a throw would terminate the test binary), and the backend recovers.
TEST(QpBackends, ProxQpNonFiniteDataYieldFailedWithoutThrowing) {
  const DenseQp good = small_equality_problem();
  ProxQpBackend prox(good.n, good.n_eq, 0);
  QpSettings settings;  // the controller's defaults
  settings.max_iterations = 50;
  for (int field = 0; field < 4; ++field) {
    for (double bad : {kNaN, kInf, -kInf}) {
      DenseQp qp = good;
      const char* name = "";
      switch (field) {
        case 0: qp.H(1, 1) = bad; name = "H"; break;
        case 1: qp.g[2] = bad; name = "g"; break;
        case 2: qp.A(0, 1) = bad; name = "A"; break;
        case 3: qp.b[1] = bad; name = "b"; break;
      }
      qp.hessian_changed = true;
      QpSolution s(qp.n, qp.n_eq, 0);
      QpStatus st = QpStatus::kSolved;
      EXPECT_NO_THROW(st = prox.solve(qp, s, settings)) << name;
      EXPECT_EQ(st, QpStatus::kFailed) << name << " = " << bad;
      EXPECT_EQ(s.status, st);
      EXPECT_FALSE(s.valid) << name;
    }
  }
  DenseQp qp = good;
  qp.hessian_changed = true;
  QpSolution s(qp.n, qp.n_eq, 0);
  EXPECT_EQ(prox.solve(qp, s, tight()), QpStatus::kSolved) << "the backend recovers after failures";
  EXPECT_TRUE(s.x.allFinite());
}

// A NaN bound is as invalid as a NaN in the data (BoxQpSolver: kInfeasible, since lb <= ub does
// not hold); +-inf bounds are legitimate "no bound".
TEST(QpBackends, ProxQpNanBoundsAreRejectedInfiniteBoundsAccepted) {
  const DenseQp good = small_equality_problem();
  ProxQpBackend prox(good.n, good.n_eq, 0);
  QpSettings settings;
  settings.max_iterations = 50;
  for (int side = 0; side < 2; ++side) {
    DenseQp qp = good;
    (side == 0 ? qp.lb : qp.ub)[3] = kNaN;
    qp.hessian_changed = true;
    QpSolution s(qp.n, qp.n_eq, 0);
    QpStatus st = QpStatus::kSolved;
    EXPECT_NO_THROW(st = prox.solve(qp, s, settings));
    // proxsuite itself drops a NaN bound silently and reports "solved" (measured before the
    // backend checked its bounds: 13-14 iterations, a finite x); the backend must report kFailed,
    // as for NaN data.
    EXPECT_EQ(st, QpStatus::kFailed) << (side == 0 ? "lb" : "ub") << " = NaN: got " << dcmpc::to_string(st);
  }
  // infinite bounds: the same solution as with the bound removed by a huge finite value
  DenseQp inf_qp = good, big_qp = good;
  inf_qp.lb[3] = -kInf;
  inf_qp.ub[5] = kInf;
  big_qp.lb[3] = -1e20;
  big_qp.ub[5] = 1e20;
  ProxQpBackend p1(good.n, good.n_eq, 0), p2(good.n, good.n_eq, 0);
  QpSolution s1(good.n, good.n_eq, 0), s2(good.n, good.n_eq, 0);
  ASSERT_EQ(p1.solve(inf_qp, s1, tight()), QpStatus::kSolved);
  ASSERT_EQ(p2.solve(big_qp, s2, tight()), QpStatus::kSolved);
  EXPECT_LT((s1.x - s2.x).cwiseAbs().maxCoeff(), 1e-8);
}

// The NMPC's ProxQP backend keeps one proxsuite object and, after the first solve, only calls
// update() with new data. Solving a sequence of changing NMPC sub-QPs (full multiple-shooting
// form, linearised at 0, recorded from a pushed walk) with one backend must give the same
// answers as a fresh backend per problem and as the exact condensed solution (BoxQpSolver).
TEST(QpBackends, ProxQpRepeatedSolvesMatchFreshSolves) {
  using namespace dcmpc;
  const RobotParameters robot;
  GaitParameters gait;
  gait.number_of_steps = 3;
  const NmpcParameters p = test::nmpc_for(robot);
  test::RecordedWalk walk(robot, gait, {test::push(400.0, 0.0, 1)}, p);
  ASSERT_TRUE(walk.run().recovered());
  const std::vector<ControllerInput> inputs = test::replay_inputs(walk.recorder.records());
  ASSERT_GT(inputs.size(), 2400u);

  NmpcFormulation f(p);
  DenseQp full(f.variables(), f.equalities(), 0), reduced(f.reduced_variables(), 0, 0);
  f.fill_cost(full);
  ProxQpBackend persistent(full.n, full.n_eq, 0);
  BoxQpSolver box(reduced.n);
  CondensedQpBuilder condenser(f);
  QpSolution sp(full.n, full.n_eq, 0), sf(full.n, full.n_eq, 0), sb(reduced.n, 0, 0);
  const QpSettings settings;  // the controller's: 200 iterations, tolerance 1e-10
  const Eigen::VectorXd v0 = Eigen::VectorXd::Zero(f.variables());
  Eigen::VectorXd exact(f.variables());
  int n = 0, persistent_unsolved = 0, fresh_unsolved = 0, persistent_off = 0;
  double persistent_max = 0.0, fresh_max = 0.0;
  // every 4th call from the push (phase 2 begins near call 1400) through the next step
  for (size_t k = 1400; k < 2400; k += 4, ++n) {
    f.set_input(inputs[k]);
    f.fill_bounds(full);
    f.fill_equalities(v0, full);
    condenser.fill(f, v0, reduced);
    ASSERT_EQ(box.solve(reduced, sb, QpSettings{}), QpStatus::kSolved);
    f.expand(sb.x, v0, exact);
    const QpStatus a = persistent.solve(full, sp, settings);
    ProxQpBackend fresh(full.n, full.n_eq, 0);
    full.hessian_changed = true;
    const QpStatus b = fresh.solve(full, sf, settings);
    full.hessian_changed = false;
    if (a != QpStatus::kSolved) ++persistent_unsolved;
    if (b != QpStatus::kSolved) ++fresh_unsolved;
    if (a == QpStatus::kSolved || a == QpStatus::kIterationCap) {
      const double d = (sp.x - exact).cwiseAbs().maxCoeff();
      persistent_max = std::max(persistent_max, d);
      if (d > 1e-6) ++persistent_off;
    }
    if (b == QpStatus::kSolved) fresh_max = std::max(fresh_max, (sf.x - exact).cwiseAbs().maxCoeff());
  }
  std::cout << "[ proxqp update path ] " << n << " sub-QPs: one backend (update): " << persistent_unsolved
            << " not solved, " << persistent_off << " off by > 1e-6, max |x - exact| " << persistent_max
            << "; fresh backend per QP: " << fresh_unsolved << " not solved, max |x - exact| " << fresh_max << "\n";
  RecordProperty("persistent_unsolved", persistent_unsolved);
  RecordProperty("fresh_unsolved", fresh_unsolved);
  EXPECT_EQ(fresh_unsolved, 0);
  EXPECT_LT(fresh_max, 1e-6);
  // proxsuite's update() keeps the Ruiz equilibration of the FIRST problem unless it is told to
  // update the preconditioner; on these sub-QPs (whose end-of-step rows scale with
  // e^{omega (T - t)}, 1 .. 12.8) that gave false "primal infeasible" reports, iteration caps and
  // wrong iterates (measured without update_preconditioner: 57 of 250 not solved, max
  // |x - exact| 0.08). The backend updates it: every solve matches a fresh backend's.
  EXPECT_EQ(persistent_unsolved, 0);
  EXPECT_LT(persistent_max, 1e-6);
}

}  // namespace
