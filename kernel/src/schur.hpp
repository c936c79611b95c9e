// The step's KKT system solved directly on the tree factorisation of H.
//
//   [H  A^T] [dx]   [rhs]
//   [A   0 ] [mu] = [ b ]
//
// The constraint rows are reduced as flexarm.kkt.KKTSolver does (RowReduction),
// then, with Y = H^{-1} A_r^T and x0 = H^{-1} rhs from one pass of the tree
// solve over 1 + r right-hand sides, the r x r Schur complement S = A_r Y is
// factorised with ProxSuite's dense LDLT (proxsuite::linalg::dense::Ldlt, the
// factorisation ProxSuite's dense QP solver runs on): S mu_r = A_r x0 - b_r,
// dx = x0 - Y mu_r. Exact to rounding (no iterations, no tolerance).
#pragma once

#include <memory>

#include "kkt.hpp"
#include "tree.hpp"

namespace flexarm_kernel {

class SchurKKT {
 public:
  explicit SchurKKT(double rank_tol);
  ~SchurKKT();
  SchurKKT(const SchurKKT&) = delete;
  SchurKKT& operator=(const SchurKKT&) = delete;

  /// Solve with H factorised in `tree`: dx in out.x, the multiplier of all m rows
  /// in out.multiplier (minimum norm), out.rank the number of rows solved with.
  /// With body_forces, rhs is completed by tree.body_forces() (TreeFactor::solve_in_place).
  void solve(TreeFactor& tree, const Vector& rhs, const Matrix& A, const Vector& b,
             KKTResult& out, bool body_forces = false);

 private:
  struct Ldlt;
  double rank_tol_;
  RowReduction red_;
  std::unique_ptr<Ldlt> ldlt_;
  Matrix R_, S_;
  Vector mu_;
};

}  // namespace flexarm_kernel
