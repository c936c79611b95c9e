// The KKT solve of flexarm.kkt.KKTSolver in C++ (ProxSuite dense, warm-started).
#pragma once

#include <map>
#include <memory>
#include <utility>
#include <vector>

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

/// How far rows may move from where RowReduction's tests last ran with their answer
/// unchanged (flexarm/row_certificate.py, the same bound): with D = A - A0,
/// sum_i w2_i |D_i|^2 < limit certifies the kept rows (rows) and that they are
/// independent. Decision only: within it the reduction is the tests' own, bit for bit.
struct RowCertificate {
  bool valid = false;
  Matrix A0;
  Vector w2;             // the squared weight of each row
  double limit = 0.0;
  bool all = false;      // every row kept (mode 0)
  std::vector<long> rows;
  int answered = 0;      // steps answered since it was made
  int backoff = 0;       // tested steps before certifying again (a radius that did not last)
  bool covers(const Matrix& A) const;
  /// A certificate about A for the tests' answer (rows kept, every row if all), or none.
  void make(const Matrix& A, const std::vector<long>& kept, bool every, double rank_tol);
};

/// The constraint rows as flexarm.kkt.KKTSolver reduces them: numerically zero
/// rows dropped, the rest checked by a pivoted Cholesky of A A^T, replaced by the
/// range basis of the eigendecomposition A A^T = U S^2 U^T if dependent. Where a
/// RowCertificate of the last tests covers A, their answer without them.
struct RowReduction {
  int mode = 0;               // 0: the rows as given, 1: zero rows dropped, 2: eigen basis
  std::vector<long> rows;     // mode 1: the rows kept
  Matrix Ur;                  // mode 2: the range basis (m x r)
  Matrix Ar;                  // modes 1 and 2: the reduced rows (r x n)
  Vector br;
  const Matrix* A = nullptr;  // the rows to solve with (the given A in mode 0)
  const Vector* b = nullptr;
  long r = 0;                 // their number (the rank)
  void reduce(const Matrix& A_in, const Vector& b_in, double rank_tol);
  /// The minimum-norm multiplier of all m rows from that of the reduced rows.
  void expand(const Vector& y, long m, Vector& out) const;

  bool certified = false;     // the last reduce() was answered by the certificate
  bool use_certificate = true;

 private:
  void take_rows(const Matrix& A_in, const Vector& b_in);
  void certify(const Matrix& A_in, double rank_tol);
  Matrix G_;
  Vector rn_;
  RowCertificate cert_;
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
  RowReduction red_;
};

/// Rank of a symmetric positive semi-definite matrix by a pivoted Cholesky
/// factorisation that stops at the first pivot <= tol (LAPACK dpstrf's rule).
/// G is overwritten (scratch).
int pivoted_cholesky_rank(Matrix& G, double tol);

}  // namespace flexarm_kernel
