// ProxSuite dense KKT solve with flexarm's rank handling (see flexarm/kkt.py).
//
// ProxSuite is used header-only without PROXSUITE_VECTORIZE: its portable code
// path, which is the bit-reproducible one flexarm's Python side loads too.
#include "kkt.hpp"

#include <cmath>
#include <limits>
#include <string>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <proxsuite/proxqp/dense/dense.hpp>

#ifdef PROXSUITE_VECTORIZE
#error "flexarm's kernel needs ProxSuite's portable (non-SIMD) code path for reproducibility"
#endif

namespace flexarm_kernel {

namespace dense = proxsuite::proxqp::dense;

struct KKTSolver::QPHolder {
  QPHolder(long n, long m) : qp(n, m, 0) {}
  dense::QP<double> qp;
  bool fresh = true;
};

KKTSolver::KKTSolver(double eps_abs, double rank_tol, int max_iter)
    : eps_abs_(eps_abs), rank_tol_(rank_tol), max_iter_(max_iter) {}

KKTSolver::~KKTSolver() = default;

// The same operations as Eigen's maxCoeff(&i) (the first largest) and outer
// product update (G_ab -= G_bj G_aj, column by column) in plain loops: the
// factorised block is 6 x 6 or so, where Eigen's dynamic-size expressions cost
// more than their arithmetic.
int pivoted_cholesky_rank(Matrix& G, double tol) {
  const long r = G.rows();
  for (long j = 0; j < r; ++j) {
    long p = j;
    double ajj = G(j, j);
    for (long i = j + 1; i < r; ++i)
      if (G(i, i) > ajj) {
        ajj = G(i, i);
        p = i;
      }
    if (j == 0 && (!(ajj > 0.0))) return 0;
    if (ajj <= tol) return static_cast<int>(j);
    if (p != j) {
      G.row(p).swap(G.row(j));
      G.col(p).swap(G.col(j));
    }
    const double l = std::sqrt(ajj);
    for (long a = j + 1; a < r; ++a) G(a, j) /= l;
    for (long b = j + 1; b < r; ++b) {
      const double gb = G(b, j);
      for (long a = j + 1; a < r; ++a) G(a, b) -= gb * G(a, j);
    }
  }
  return static_cast<int>(r);
}

// Weyl's inequality and the tests' rounding, as flexarm.row_certificate.RowCertificate
// (its docstring gives the bound): the kept rows' radius rho = s / 2, s their smallest
// singular value less the SVD's error bound; a dropped row's rho_z = tol (1 - 1e-6)
// less the largest dropped row's norm; no certificate where rho^2 is within the
// tolerance's or the rounding's reach.
void RowCertificate::make(const Matrix& A, const std::vector<long>& kept, bool every,
                          double rank_tol) {
  valid = false;
  answered = 0;
  const long m = A.rows(), n = A.cols(), r = static_cast<long>(kept.size());
  if (!r) return;
  Matrix A_K(r, n);
  for (long k = 0; k < r; ++k) A_K.row(k) = A.row(kept[k]);
  constexpr double eps = std::numeric_limits<double>::epsilon();
  const double s_min = Eigen::JacobiSVD<Matrix>(A_K).singularValues()(r - 1);
  const double norm = A.norm();
  const double rho = 0.5 * (s_min - 64.0 * n * eps * norm);
  std::vector<bool> dropped(m, true);
  for (long i : kept) dropped[i] = false;
  double a_z = 0.0;
  for (long i = 0; i < m; ++i)
    if (dropped[i]) a_z = std::max(a_z, A.row(i).norm());
  const double rank_tol2 = rank_tol * rank_tol;
  const double rho_z = every ? std::numeric_limits<double>::infinity()
                             : std::sqrt(rank_tol2) * (1.0 - 1e-6) - a_z;
  const double a = norm + rho + (every ? 0.0 : std::sqrt(static_cast<double>(m)) * rho_z);
  const double bound = 2.0 * rank_tol2 * std::max(1.0, a * a) +
                       100.0 * static_cast<double>(n + r * r) * eps * a * a;
  if (!(rho > 0.0 && rho * rho > bound && rho_z > 0.0)) return;
  A0 = A;
  w2.resize(m);
  for (long i = 0; i < m; ++i) w2(i) = dropped[i] ? 1.0 / (rho_z * rho_z) : 1.0 / (rho * rho);
  limit = 1.0 - 1e-10;  // the computed sum is low by at most ~(n + 4) eps of it
  all = every;
  rows = kept;
  valid = true;
}

bool RowCertificate::covers(const Matrix& A) const {
  if (!valid || A.rows() != A0.rows() || A.cols() != A0.cols()) return false;
  // column by column (the storage order); any order is within the limit's slack
  const long m = A.rows(), size = A.size();
  const double *a = A.data(), *a0 = A0.data(), *w = w2.data();
  double sum = 0.0;
  for (long j = 0; j < size; j += m)
    for (long i = 0; i < m; ++i) {
      const double d = a[j + i] - a0[j + i];
      sum += w[i] * (d * d);
    }
  return sum < limit;  // NaN is not
}

void RowReduction::take_rows(const Matrix& A_in, const Vector& b_in) {
  const long n = A_in.cols();
  mode = 1;
  Ar.resize(rows.size(), n);
  br.resize(rows.size());
  for (size_t k = 0; k < rows.size(); ++k) {
    Ar.row(k) = A_in.row(rows[k]);
    br(k) = b_in(rows[k]);
  }
  A = &Ar;
  b = &br;
}

// A new certificate after the tests, unless the last one did not last (then the next
// 64 tested steps make none: an SVD for a few steps' answers would cost more).
void RowReduction::certify(const Matrix& A_in, double rank_tol) {
  if (cert_.backoff > 0) {
    --cert_.backoff;
    return;
  }
  const bool lasted = !cert_.valid || cert_.answered >= 8;
  cert_.make(A_in, rows, mode == 0, rank_tol);
  if (!lasted || !cert_.valid) cert_.backoff = 64;
}

void RowReduction::reduce(const Matrix& A_in, const Vector& b_in, double rank_tol) {
  const long m = A_in.rows();
  mode = 0;
  certified = false;
  r = m;
  A = &A_in;
  b = &b_in;
  if (!m) {
    rows.clear();
    return;
  }
  if (use_certificate && cert_.covers(A_in)) {
    ++cert_.answered;
    certified = true;
    rows = cert_.rows;
    if (!cert_.all) take_rows(A_in, b_in);
    r = A->rows();
    return;
  }
  rows.clear();
  rn_ = A_in.rowwise().squaredNorm();
  const double tol2 = rank_tol * rank_tol * std::max(1.0, rn_.maxCoeff());
  for (long i = 0; i < m; ++i)
    if (rn_(i) > tol2) rows.push_back(i);
  if (static_cast<long>(rows.size()) != m) take_rows(A_in, b_in);
  r = A->rows();
  if (r > 1) {
    G_.noalias() = A->lazyProduct(A->transpose());
    const int rank = pivoted_cholesky_rank(G_, tol2);
    if (rank < r) {
      Matrix AAt = A_in * A_in.transpose();
      Eigen::SelfAdjointEigenSolver<Matrix> eig(AAt);
      const Vector& s2 = eig.eigenvalues();
      long keep = 0;
      for (long i = 0; i < m; ++i)
        if (s2(i) > tol2) ++keep;
      Ur.resize(m, keep);
      long c = 0;
      for (long i = 0; i < m; ++i)
        if (s2(i) > tol2) Ur.col(c++) = eig.eigenvectors().col(i);
      mode = 2;
      Ar = Ur.transpose() * A_in;
      br = Ur.transpose() * b_in;
      A = &Ar;
      b = &br;
      r = keep;
      cert_.valid = false;
      return;
    }
  }
  if (use_certificate) certify(A_in, rank_tol);
}

void RowReduction::expand(const Vector& y, long m, Vector& out) const {
  if (mode == 2) {
    out.noalias() = Ur * y;
  } else if (mode == 1) {
    out.setZero(m);
    for (size_t k = 0; k < rows.size(); ++k) out(rows[k]) = y(k);
  } else {
    out = y;
  }
}

void KKTSolver::solve(const Matrix& H, const Vector& g, const Matrix& A, const Vector& b,
                      KKTResult& out) {
  const long n = H.rows();
  const long m = A.rows();
  red_.reduce(A, b, rank_tol_);
  const Matrix* Ause = red_.A;
  const Vector* buse = red_.b;
  const long r = red_.r;
  // Whitening (flexarm.kkt.KKTSolver, whiten=None): decided on the first solve of each size.
  auto wit = whiten_by_size_.find(n);
  if (wit == whiten_by_size_.end()) {
    Eigen::SelfAdjointEigenSolver<Matrix> eigH(H, Eigen::EigenvaluesOnly);
    const Vector& w = eigH.eigenvalues();
    const bool wh = n > 0 && (w(0) <= 0.0 || w(n - 1) > WHITEN_CONDITION * w(0));
    wit = whiten_by_size_.emplace(n, wh).first;
  }
  const bool whiten = wit->second;
  Eigen::LLT<Matrix> llt;
  Matrix Hw, Aw;
  Vector gw;
  const Matrix* Hq = &H;
  const Vector* gq = &g;
  const Matrix* Aq = Ause;
  if (whiten) {
    llt.compute(H);
    if (llt.info() != Eigen::Success)
      throw SolverError("H is not positive definite (Cholesky failed)");
    Hw = Matrix::Identity(n, n);
    gw = llt.matrixL().solve(g);
    Hq = &Hw;
    gq = &gw;
    if (r) {
      Aw = llt.matrixL().solve(Ause->transpose()).transpose();
      Aq = &Aw;
    }
  }
  auto key = std::make_pair(n, r);
  auto it = qps_.find(key);
  if (it == qps_.end()) {
    auto holder = std::make_unique<QPHolder>(n, r);
    auto& s = holder->qp.settings;
    s.eps_abs = eps_abs_;
    s.eps_rel = 0.0;
    s.max_iter = max_iter_;
    s.verbose = false;
    s.initial_guess = proxsuite::proxqp::InitialGuessStatus::WARM_START_WITH_PREVIOUS_RESULT;
    it = qps_.emplace(key, std::move(holder)).first;
  }
  QPHolder& h = *it->second;
  if (h.fresh) {
    h.qp.init(*Hq, *gq, *Aq, *buse, proxsuite::nullopt, proxsuite::nullopt, proxsuite::nullopt);
    h.fresh = false;
  } else {
    h.qp.update(*Hq, *gq, *Aq, *buse, proxsuite::nullopt, proxsuite::nullopt, proxsuite::nullopt,
                false);
  }
  h.qp.solve();
  const auto& res = h.qp.results;
  if (res.info.status != proxsuite::proxqp::QPSolverOutput::PROXQP_SOLVED) {
    throw SolverError("ProxSuite did not solve the step's KKT system after " +
                      std::to_string(res.info.iter) + " iterations");
  }
  out.x = res.x;
  if (whiten) out.x = llt.matrixU().solve(out.x);
  out.rank = static_cast<int>(r);
  out.iterations = static_cast<int>(res.info.iter);
  red_.expand(res.y, m, out.multiplier);
}

}  // namespace flexarm_kernel
