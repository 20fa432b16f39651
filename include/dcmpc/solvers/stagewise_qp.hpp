#pragma once
// A box-constrained linear-quadratic optimal-control problem in stage-wise form (the data only;
// the solver is RiccatiBoxQpSolver in src/solvers/riccati_box_qp.hpp):
//
//   min  sum_{i<H} ( 1/2 x_i'Q_i x_i + u_i'S_i x_i + 1/2 u_i'R_i u_i + q_i'x_i + r_i'u_i )
//        + 1/2 x_H'Q_H x_H + q_H'x_H
//   s.t. x_{i+1} = A_i x_i + B_i u_i + c_i,   x_0 given,   lb_i <= u_i <= ub_i
//
// Fixed-size storage for up to MaxStages stages (no allocation).
#include <Eigen/Core>

#include <array>

namespace dcmpc {

template <int NX, int NU, int MaxStages = 64>
struct StagewiseQp {
  using VecX = Eigen::Matrix<double, NX, 1>;
  using VecU = Eigen::Matrix<double, NU, 1>;
  struct Stage {
    Eigen::Matrix<double, NX, NX> Q, A;
    Eigen::Matrix<double, NU, NX> S;
    Eigen::Matrix<double, NU, NU> R;
    Eigen::Matrix<double, NX, NU> B;
    VecX q, c;
    VecU r, lb, ub;
  };
  int horizon = 0;
  VecX x0 = VecX::Zero();
  std::array<Stage, MaxStages> stage{};
  Eigen::Matrix<double, NX, NX> QN = Eigen::Matrix<double, NX, NX>::Zero();
  VecX qN = VecX::Zero();
};

/// kTimeLimit: the deadline passed; the inputs are the last (feasible) iterate.
enum class StagewiseStatus : int { kSolved = 0, kIterationCap = 1, kInfeasible = 2, kFailed = 3, kTimeLimit = 4 };

/// Which path of RiccatiBoxQpSolver answered the last solve (docs/solver.md, "The fallback"):
/// kActiveSet: the active set (solved, or stopped by the deadline or, with the fallback off, by
/// its iteration budget); kCrossover: the budget was reached, the fixed-count interior-point pass
/// ran and the working set read off its result was verified optimal (KKT to round-off, status
/// kSolved); kInteriorPoint: as kCrossover but the verification failed, the answer is the better
/// (lower cost) of the interior-point point and the active set's last iterate, both feasible
/// (status kIterationCap).
enum class StagewisePath : int { kActiveSet = 0, kCrossover = 1, kInteriorPoint = 2 };

}  // namespace dcmpc
