#pragma once
// ProxQP (proxsuite, dense backend, box constraints) behind the project's QP interface.
// The proxsuite objects are created at construction; the first solve initialises them, later
// solves update the data and warm start from the QpSolution passed in.
#include "dcmpc/solvers/qp.hpp"

#include <memory>

namespace dcmpc {

class ProxQpBackend final : public QpSolver {
 public:
  ProxQpBackend(int n, int n_eq, int n_in);
  ~ProxQpBackend() override;
  const char* name() const noexcept override { return "proxqp"; }
  QpStatus solve(const DenseQp& qp, QpSolution& solution, const QpSettings& settings) noexcept override;
  void reset() noexcept override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dcmpc
