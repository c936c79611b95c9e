// The KKT solve of flexarm.kkt.KKTSolver in C++ (ProxSuite dense, warm-started).
#pragma once

#include <map>
#include <memory>
#include <utility>

#include "kernel.hpp"

namespace flexarm_kernel {

/// Result of KKTSolver::solve: x and the minimum-norm multiplier (all m rows).
constexpr double WHITEN_CONDITION = 1e5;

struct KKTResult {
  Vector x;
  Vector multiplier;
  int rank = 0;
  int iterations = 0;
};

/// Mirrors flexarm.kkt.KKTSolver: zero rows dropped, a pivoted Cholesky of
/// A A^T checks the rest, an eigen-basis reduction if they are dependent; one
/// ProxSuite dense QP per (n, rank), warm-started with its previous result;
/// whitened (y = L^T x, H = L L^T) when the condition number of H at the first
/// solve of its size exceeds WHITEN_CONDITION (flexarm.kkt.WHITEN_CONDITION).
class KKTSolver {
 public:
  KKTSolver(double eps_abs, double rank_tol, int max_iter);
  ~KKTSolver();
  KKTSolver(const KKTSolver&) = delete;
  KKTSolver& operator=(const KKTSolver&) = delete;

  /// min 1/2 x'Hx + g'x s.t. A x = b; H x + g + A' lambda = 0.
  void solve(const Matrix& H, const Vector& g, const Matrix& A, const Vector& b, KKTResult& out);

 private:
  struct QPHolder;
  double eps_abs_, rank_tol_;
  int max_iter_;
  std::map<std::pair<long, long>, std::unique_ptr<QPHolder>> qps_;
  std::map<long, bool> whiten_by_size_;
  // scratch
  Matrix Ar_, G_, Ur_;
  Vector br_, rn_;
  std::vector<long> rows_;
};

/// Rank of a symmetric positive semi-definite matrix by a pivoted Cholesky
/// factorisation that stops at the first pivot <= tol (LAPACK dpstrf's rule).
/// G is overwritten (scratch).
int pivoted_cholesky_rank(Matrix& G, double tol);

}  // namespace flexarm_kernel
