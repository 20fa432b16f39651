#pragma once
// The project's small dense QP interface. The problem
//   min  1/2 x'Hx + g'x   s.t.  A x = b,   l <= C x <= u,   lb <= x <= ub
// lives in one block sized at construction (n variables, n_eq equalities, n_in general
// inequality rows); a backend solves it into a QpSolution that is also sized at construction
// and doubles as the warm start (primal x, multipliers y for A, z for C, z_box for the bounds).
// solve() is noexcept, leaves the problem unchanged and must not allocate after the first call.
#include <Eigen/Core>

namespace dcmpc {

enum class QpStatus : int {
  kSolved = 0,
  kIterationCap = 1,  ///< iteration cap reached; x is the last iterate
  kInfeasible = 2,
  kFailed = 3,        ///< numerical failure or a non-finite result
  kTimeLimit = 4,     ///< QpSettings::deadline passed; x is the last iterate (feasible: the
                      ///< active-set solvers keep every iterate inside the bounds)
};
const char* to_string(QpStatus s);

/// A wall-clock deadline for a solve: time is up once clock(context) >= at. The clock returns
/// seconds of a monotonic time base (e.g. std::chrono::steady_clock; an injected clock in
/// tests); it must not allocate or throw. A null clock never expires.
struct Deadline {
  using Clock = double (*)(void* context) noexcept;
  Clock clock = nullptr;
  void* context = nullptr;
  double at = 0.0;  ///< [s] on the clock's time base
  /// Reads the clock once.
  bool passed() const noexcept { return clock != nullptr && clock(context) >= at; }
};

/// | setting         | unit | default | range      | meaning                                  |
/// |-----------------|------|---------|------------|------------------------------------------|
/// | max_iterations  | -    | 200     | [1, 1e5]   | cap on the backend's iterations          |
/// | tolerance       | -    | 1e-10   | (0, 1e-2]  | absolute primal/dual residual tolerance  |
/// | warm_start      | -    | true    | bool       | start from the QpSolution passed in      |
/// | deadline        | -    | null    | pointer    | optional wall-clock deadline: the active-set solvers read it once per iteration after the first and stop with kTimeLimit (ProxQP ignores it) |
struct QpSettings {
  int max_iterations = 200;
  double tolerance = 1e-10;
  bool warm_start = true;
  const Deadline* deadline = nullptr;
};

struct DenseQp {
  DenseQp(int n, int n_eq, int n_in);
  int n, n_eq, n_in;
  Eigen::MatrixXd H;
  Eigen::VectorXd g;
  Eigen::MatrixXd A;
  Eigen::VectorXd b;
  Eigen::MatrixXd C;
  Eigen::VectorXd l, u;
  Eigen::VectorXd lb, ub;
  /// True when H differs from the H of the previous solve by the same backend (the caller sets
  /// and clears it; backends only read it; true is always safe: H is then re-read).
  bool hessian_changed = true;
};

struct QpSolution {
  QpSolution(int n, int n_eq, int n_in);
  Eigen::VectorXd x, y, z, z_box;
  int iterations = 0;
  QpStatus status = QpStatus::kFailed;
  bool valid = false;  ///< x/y/z hold a previous solution usable as a warm start
};

class QpSolver {
 public:
  virtual ~QpSolver() = default;
  virtual const char* name() const noexcept = 0;
  /// Solves `qp` into `solution` (which is also the warm start). Never changes the problem.
  virtual QpStatus solve(const DenseQp& qp, QpSolution& solution, const QpSettings& settings) noexcept = 0;
  /// Forget factorizations / warm-start data (e.g. after a structural change).
  virtual void reset() noexcept {}
};

/// Max violation of the QP's constraints at x (equalities, rows, bounds).
double qp_constraint_violation(const DenseQp& qp, const Eigen::VectorXd& x);

}  // namespace dcmpc
