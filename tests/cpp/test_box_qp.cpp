// BoxQpSolver (include/dcmpc/solvers/box_qp.hpp): the primal active-set solver of the condensed
// NMPC sub-QP. Random strictly convex box QPs against an exact reference (enumeration of all
// working sets for n <= 8) and the KKT conditions (n up to 120), warm start, iteration cap,
// infeasible and malformed problems, and zero heap allocations per solve.
#define DCMPC_DEFINE_ALLOCATION_COUNTER
#include "allocation_counter.hpp"

#include "dcmpc/solvers/box_qp.hpp"
#include "test_utils.hpp"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>

#include <cmath>
#include <cstdint>
#include <iostream>
#include <limits>
#include <random>
#include <vector>

namespace {

using dcmpc::BoxQpSolver;
using dcmpc::DenseQp;
using dcmpc::QpSettings;
using dcmpc::QpSolution;
using dcmpc::QpStatus;
using dcmpc::test::box_kkt;
using dcmpc::test::random_box_qp;

const double kInf = std::numeric_limits<double>::infinity();
const double kNaN = std::numeric_limits<double>::quiet_NaN();

double objective(const DenseQp& qp, const Eigen::VectorXd& x) { return 0.5 * x.dot(qp.H * x) + qp.g.dot(x); }

// Exact reference for small n: every variable free, at its lower or at its upper bound (3^n
// working sets; fixed variables at their value, infinite bounds never active). For each set the
// free subproblem is solved exactly (LLT); the optimum is the feasible candidate of least cost,
// because the optimum is the solution of its own working set's subproblem.
Eigen::VectorXd enumerate_reference(const DenseQp& qp) {
  const int n = qp.n;
  std::vector<int> state(static_cast<size_t>(n), 0);  // 0 free, 1 lower, 2 upper
  Eigen::VectorXd best(n);
  double best_f = kInf;
  long total = 1;
  for (int i = 0; i < n; ++i) total *= 3;
  for (long code = 0; code < total; ++code) {
    long c = code;
    bool skip = false;
    for (int i = 0; i < n; ++i) {
      state[static_cast<size_t>(i)] = static_cast<int>(c % 3);
      c /= 3;
      const bool fixed = qp.lb[i] == qp.ub[i];
      const int s = state[static_cast<size_t>(i)];
      if (fixed && s != 1) skip = true;                      // fixed: only "at lower"
      if (s == 1 && std::abs(qp.lb[i]) >= 1e19) skip = true;  // unbounded side never active
      if (s == 2 && std::abs(qp.ub[i]) >= 1e19) skip = true;
    }
    if (skip) continue;
    Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
    std::vector<int> F;
    for (int i = 0; i < n; ++i) {
      const int s = state[static_cast<size_t>(i)];
      if (s == 0) F.push_back(i);
      else x[i] = s == 1 ? qp.lb[i] : qp.ub[i];
    }
    const int m = static_cast<int>(F.size());
    if (m > 0) {
      Eigen::MatrixXd HFF(m, m);
      Eigen::VectorXd rhs(m);
      for (int a = 0; a < m; ++a) {
        rhs[a] = -qp.g[F[static_cast<size_t>(a)]];
        for (int j = 0; j < n; ++j)
          if (state[static_cast<size_t>(j)] != 0) rhs[a] -= qp.H(F[static_cast<size_t>(a)], j) * x[j];
        for (int b = 0; b < m; ++b) HFF(a, b) = qp.H(F[static_cast<size_t>(a)], F[static_cast<size_t>(b)]);
      }
      const Eigen::VectorXd xf = HFF.llt().solve(rhs);
      for (int a = 0; a < m; ++a) x[F[static_cast<size_t>(a)]] = xf[a];
    }
    bool feasible = true;
    for (int i = 0; i < n; ++i)
      if (x[i] < qp.lb[i] - 1e-12 || x[i] > qp.ub[i] + 1e-12) feasible = false;
    if (!feasible) continue;
    const double f = objective(qp, x);
    if (f < best_f) {
      best_f = f;
      best = x;
    }
  }
  return best;
}

TEST(BoxQp, SmallRandomProblemsMatchEnumeration) {
  std::mt19937 rng(11);
  double worst = 0.0;
  int cases = 0, at_lower = 0, at_upper = 0, interior = 0;
  for (int n = 5; n <= 8; ++n) {
    for (int rep = 0; rep < 10; ++rep) {
      DenseQp qp(n, 0, 0);
      random_box_qp(rng, qp, 0.15, 0.15, rep % 2 ? 1e20 : kInf);
      const Eigen::VectorXd ref = enumerate_reference(qp);
      BoxQpSolver solver(n);
      QpSolution s(n, 0, 0);
      const QpStatus st = solver.solve(qp, s, QpSettings{});
      ASSERT_EQ(st, QpStatus::kSolved) << "n " << n << " rep " << rep;
      EXPECT_TRUE(s.valid);
      const double d = (s.x - ref).cwiseAbs().maxCoeff() / (1.0 + ref.cwiseAbs().maxCoeff());
      worst = std::max(worst, d);
      for (int i = 0; i < n; ++i) {
        if (qp.lb[i] == qp.ub[i]) continue;
        if (s.x[i] == qp.lb[i]) ++at_lower;
        else if (s.x[i] == qp.ub[i]) ++at_upper;
        else ++interior;
      }
      EXPECT_LT(d, 1e-9) << "n " << n << " rep " << rep << "\nx   " << s.x.transpose() << "\nref " << ref.transpose();
      ++cases;
    }
  }
  std::cout << "[ box qp vs enumeration ] " << cases << " problems, max relative difference " << worst
            << "; variables at lower " << at_lower << ", at upper " << at_upper << ", interior " << interior << "\n";
  // the problems exercise both bounds and free variables
  EXPECT_GT(at_lower, 10);
  EXPECT_GT(at_upper, 10);
  EXPECT_GT(interior, 10);
}

TEST(BoxQp, RandomProblemsSatisfyKkt) {
  std::mt19937 rng(12);
  const int sizes[] = {5, 9, 17, 33, 60, 105, 120};
  double worst_stat = 0.0, worst_sign = 0.0;
  int max_iterations = 0;
  for (int n : sizes) {
    for (int rep = 0; rep < 6; ++rep) {
      DenseQp qp(n, 0, 0);
      random_box_qp(rng, qp, 0.1, 0.15, rep % 3 == 0 ? kInf : 1e20);
      BoxQpSolver solver(n);
      QpSolution s(n, 0, 0);
      QpSettings settings;
      settings.max_iterations = 10 * n + 50;
      const QpStatus st = solver.solve(qp, s, settings);
      ASSERT_EQ(st, QpStatus::kSolved) << "n " << n << " rep " << rep;
      max_iterations = std::max(max_iterations, s.iterations);
      const dcmpc::test::BoxKkt k = box_kkt(qp, s.x, &s.z_box);
      EXPECT_EQ(k.infeasibility, 0.0) << "n " << n;  // the iterate is clamped onto the box
      EXPECT_LT(k.stationarity, 1e-9) << "n " << n << " rep " << rep;
      EXPECT_LT(k.sign, 1e-9) << "n " << n << " rep " << rep;
      EXPECT_LT(k.multiplier_mismatch, 1e-12) << "z_box = -gradient on active bounds";
      EXPECT_LE(k.multiplier_sign, 0.0) << "lower: z_box <= 0, upper: z_box >= 0";
      // multipliers of free variables are zero; fixed variables sit at their value
      for (int i = 0; i < n; ++i) {
        if (qp.lb[i] == qp.ub[i]) { EXPECT_EQ(s.x[i], qp.lb[i]); }
        if (s.x[i] > qp.lb[i] && s.x[i] < qp.ub[i]) { EXPECT_EQ(s.z_box[i], 0.0); }
      }
      // the working set agrees with the solution
      const auto& ws = solver.working_set();
      for (int i = 0; i < n; ++i) {
        if (ws[static_cast<size_t>(i)] < 0) { EXPECT_EQ(s.x[i], qp.lb[i]); }
        if (ws[static_cast<size_t>(i)] > 0) { EXPECT_EQ(s.x[i], qp.ub[i]); }
      }
      worst_stat = std::max(worst_stat, k.stationarity);
      worst_sign = std::max(worst_sign, k.sign);
    }
  }
  std::cout << "[ box qp KKT ] max relative stationarity " << worst_stat << ", max wrong-sign gradient " << worst_sign
            << ", max iterations " << max_iterations << "\n";
}

TEST(BoxQp, WarmStartGivesSameSolutionWithFewerIterations) {
  std::mt19937 rng(13);
  std::normal_distribution<double> N(0.0, 1.0);
  long cold_total = 0, warm_total = 0;
  for (int n : {20, 60, 105}) {
    for (int rep = 0; rep < 4; ++rep) {
      DenseQp qp(n, 0, 0);
      random_box_qp(rng, qp, 0.05, 0.05);
      BoxQpSolver warm(n);
      QpSolution sw(n, 0, 0);
      ASSERT_EQ(warm.solve(qp, sw, QpSettings{}), QpStatus::kSolved);
      // The same problem again from its own working set: one iteration.
      const Eigen::VectorXd first = sw.x;
      ASSERT_EQ(warm.solve(qp, sw, QpSettings{}), QpStatus::kSolved);
      EXPECT_EQ(sw.iterations, 1);
      EXPECT_LT((sw.x - first).cwiseAbs().maxCoeff(), 1e-12);
      // A slightly perturbed problem (as between two control ticks).
      for (int i = 0; i < n; ++i) qp.g[i] += 0.01 * N(rng);
      ASSERT_EQ(warm.solve(qp, sw, QpSettings{}), QpStatus::kSolved);
      BoxQpSolver cold(n);
      QpSolution sc(n, 0, 0);
      ASSERT_EQ(cold.solve(qp, sc, QpSettings{}), QpStatus::kSolved);
      EXPECT_LT((sw.x - sc.x).cwiseAbs().maxCoeff(), 1e-10 * (1.0 + sc.x.cwiseAbs().maxCoeff()));
      EXPECT_LE(sw.iterations, sc.iterations) << "n " << n;
      // warm_start = false ignores the stored working set: same path as a fresh solver
      QpSettings no_warm;
      no_warm.warm_start = false;
      QpSolution s0(n, 0, 0);
      ASSERT_EQ(warm.solve(qp, s0, no_warm), QpStatus::kSolved);
      EXPECT_EQ(s0.iterations, sc.iterations);
      // reset() forgets it too
      warm.reset();
      QpSolution s1(n, 0, 0);
      ASSERT_EQ(warm.solve(qp, s1, QpSettings{}), QpStatus::kSolved);
      EXPECT_EQ(s1.iterations, sc.iterations);
      cold_total += sc.iterations;
      warm_total += sw.iterations;
    }
  }
  std::cout << "[ box qp warm start ] iterations after a small change: warm " << warm_total << " vs cold "
            << cold_total << "\n";
  EXPECT_LT(warm_total * 3, cold_total);
}

TEST(BoxQp, IterationCapReturnsFeasibleIterate) {
  std::mt19937 rng(14);
  const int n = 60;
  DenseQp qp(n, 0, 0);
  random_box_qp(rng, qp, 0.05, 0.0);
  BoxQpSolver ref(n);
  QpSolution sr(n, 0, 0);
  ASSERT_EQ(ref.solve(qp, sr, QpSettings{}), QpStatus::kSolved);
  ASSERT_GT(sr.iterations, 3);
  for (int cap = 1; cap < std::min(sr.iterations, 6); ++cap) {
    BoxQpSolver solver(n);
    QpSolution s(n, 0, 0);
    QpSettings settings;
    settings.max_iterations = cap;
    EXPECT_EQ(solver.solve(qp, s, settings), QpStatus::kIterationCap) << "cap " << cap;
    EXPECT_EQ(s.status, QpStatus::kIterationCap);
    EXPECT_EQ(s.iterations, cap);
    EXPECT_TRUE(s.valid);
    EXPECT_TRUE(s.x.allFinite());
    EXPECT_EQ(box_kkt(qp, s.x).infeasibility, 0.0) << "cap " << cap;
    // continuing from the capped working set reaches the optimum
    QpSolution s2 = s;
    ASSERT_EQ(solver.solve(qp, s2, QpSettings{}), QpStatus::kSolved);
    EXPECT_LT((s2.x - sr.x).cwiseAbs().maxCoeff(), 1e-10);
  }
}

TEST(BoxQp, InfeasibleBoundsAndMalformedProblems) {
  const int n = 6;
  DenseQp qp(n, 0, 0);
  qp.H = Eigen::MatrixXd::Identity(n, n);
  qp.g.setOnes();
  qp.lb.setConstant(-1.0);
  qp.ub.setConstant(1.0);
  BoxQpSolver solver(n);
  QpSolution s(n, 0, 0);
  ASSERT_EQ(solver.solve(qp, s, QpSettings{}), QpStatus::kSolved);
  EXPECT_TRUE(s.valid);

  DenseQp bad = qp;
  bad.lb[2] = 0.5;
  bad.ub[2] = 0.4;  // lb > ub
  EXPECT_EQ(solver.solve(bad, s, QpSettings{}), QpStatus::kInfeasible);
  EXPECT_EQ(s.status, QpStatus::kInfeasible);
  EXPECT_FALSE(s.valid);
  bad = qp;
  bad.ub[4] = kNaN;  // not comparable: treated as infeasible too
  EXPECT_EQ(solver.solve(bad, s, QpSettings{}), QpStatus::kInfeasible);

  // wrong dimensions for this solver
  DenseQp bigger(n + 1, 0, 0);
  bigger.H = Eigen::MatrixXd::Identity(n + 1, n + 1);
  EXPECT_EQ(solver.solve(bigger, s, QpSettings{}), QpStatus::kFailed);
  EXPECT_FALSE(s.valid);
  DenseQp with_eq(n, 1, 0);
  with_eq.H = qp.H;
  EXPECT_EQ(solver.solve(with_eq, s, QpSettings{}), QpStatus::kFailed);
  DenseQp with_rows(n, 0, 2);
  with_rows.H = qp.H;
  EXPECT_EQ(solver.solve(with_rows, s, QpSettings{}), QpStatus::kFailed);
  // not positive definite on the free block
  bad = qp;
  bad.H(3, 3) = -1.0;
  EXPECT_EQ(solver.solve(bad, s, QpSettings{}), QpStatus::kFailed);
  EXPECT_FALSE(s.valid);
  // non-finite data never produce a "solved" non-finite x
  bad = qp;
  bad.g[1] = kNaN;
  const QpStatus st = solver.solve(bad, s, QpSettings{});
  EXPECT_TRUE(st == QpStatus::kFailed || (s.x.allFinite() && st != QpStatus::kSolved)) << dcmpc::to_string(st);

  // after all of that the solver still solves the good problem
  QpSolution s_ok(n, 0, 0);
  ASSERT_EQ(solver.solve(qp, s_ok, QpSettings{}), QpStatus::kSolved);
  EXPECT_LT((s_ok.x + Eigen::VectorXd::Ones(n)).cwiseAbs().maxCoeff(), 1e-15);  // x = -g clipped
}

TEST(BoxQp, SolveDoesNotAllocate) {
  std::mt19937 rng(15);
  const int n = 105;
  std::vector<DenseQp> problems;
  for (int k = 0; k < 8; ++k) {
    problems.emplace_back(n, 0, 0);
    random_box_qp(rng, problems.back(), 0.1, 0.1);
  }
  BoxQpSolver solver(n);
  QpSolution s(n, 0, 0);
  QpSettings capped;
  capped.max_iterations = 2;
  DenseQp infeasible = problems[0];
  infeasible.lb[0] = 1.0;
  infeasible.ub[0] = 0.0;
  int solved = 0;
  dcmpc::test::AllocationGuard g;  // includes the very first solve of the solver
  for (int rep = 0; rep < 3; ++rep) {
    for (DenseQp& qp : problems) solved += solver.solve(qp, s, QpSettings{}) == QpStatus::kSolved;  // warm
    solver.reset();
    solved += solver.solve(problems[rep], s, QpSettings{}) == QpStatus::kSolved;  // cold
    solver.solve(problems[rep + 1], s, capped);
    solver.solve(infeasible, s, QpSettings{});
  }
  const std::int64_t allocations = g.allocations();
  EXPECT_EQ(solved, 27);
  EXPECT_EQ(allocations, 0) << "malloc counted: " << dcmpc::test::malloc_counted();
}

}  // namespace
