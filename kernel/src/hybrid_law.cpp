// The symmetric hybrid law compiled (see hybrid_law.hpp), one operation for each of
// SymmetricHybridController.update_measured's NumPy operations, in its order.
#include "hybrid_law.hpp"

#include <algorithm>
#include <vector>

#include <pinocchio/spatial.hpp>

namespace flexarm_kernel {

namespace {
// CBLAS's enumerations.
constexpr int kRowMajor = 101, kColMajor = 102, kNoTrans = 111, kTrans = 112;
using RowMatrix3 = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;
}  // namespace

void Blas::matmul(long m, long n, long k, const double* A, long lda, const double* B, long ldb,
                  double* C, long ldc) const {
  // NumPy's DOUBLE_matmul_matrixmatrix for C-ordered A, B, C.
  if (ilp64)
    reinterpret_cast<Gemm64>(gemm)(kRowMajor, kNoTrans, kNoTrans, m, n, k, 1.0, A, lda, B, ldb,
                                   0.0, C, ldc);
  else
    reinterpret_cast<Gemm32>(gemm)(kRowMajor, kNoTrans, kNoTrans, int(m), int(n), int(k), 1.0, A,
                                   int(lda), B, int(ldb), 0.0, C, int(ldc));
}

void Blas::matvec_t(long rows, long cols, const double* A, long lda, const double* x,
                    double* y) const {
  // NumPy's DOUBLE_gemv for the C-ordered (cols, rows) matrix A^T: ColMajor, Trans.
  if (ilp64)
    reinterpret_cast<Gemv64>(gemv)(kColMajor, kTrans, rows, cols, 1.0, A, lda, x, 1, 0.0, y, 1);
  else
    reinterpret_cast<Gemv32>(gemv)(kColMajor, kTrans, int(rows), int(cols), 1.0, A, int(lda), x,
                                   1, 0.0, y, 1);
}

namespace {

/// Scratch of the law, sized once per run.
struct LawScratch {
  Vector ez, eh, task_rate, force, w;
  Vector theta_z, theta_h;
  std::vector<double> A, P;  // (Vt^T / s) row-major (nt, r); J^+ row-major (nt, 12)
  LawScratch(long nt, long r)
      : ez(12), eh(12), task_rate(12), force(12), w(r), theta_z(nt), theta_h(nt),
        A(static_cast<size_t>(nt * r)), P(static_cast<size_t>(nt * 12)) {}
};

/// e_z = z_d - z with the orientation error log(exp(z_d[3:6]) R_a^T) (eq. 28).
void position_error(const HybridLaw& law, const double* z_d, const double* z, const double* R,
                    Vector& ez) {
  for (int i = 0; i < 12; ++i) ez(i) = z_d[i] - z[i];
  const RowMatrix3 E = pinocchio::exp3(Vector3(z_d[3], z_d[4], z_d[5]));
  RowMatrix3 C;  // E @ R_a.T: R_a column-major is R_a^T row-major (lda 3)
  law.blas.matmul(3, 3, 3, E.data(), 3, R, 3, C.data(), 3);
  const Matrix3 Rd = C;
  ez.segment<3>(3) = pinocchio::log3(Rd);
}

/// J^+ row-major (nt, 12) from the thin SVD (SymmetricHybridController.pinv);
/// false if J is singular (no damping).
bool pseudo_inverse(const HybridLaw& law, const SampleBuffers& b, long nt, long r_full,
                    LawScratch& w) {
  const double* s = b.s;
  const double* Vt = b.Vt;  // column-major (r_full, nt)
  long r = r_full;
  if (law.damped) {
    for (long j = 0; j < r_full; ++j) w.w(j) = s[j] / (s[j] * s[j] + law.damping_sq);
    for (long i = 0; i < nt; ++i)
      for (long j = 0; j < r_full; ++j) w.A[i * r_full + j] = Vt[j + r_full * i] * w.w(j);
  } else {
    if (s[law.rank - 1] < law.singular_threshold * s[0]) return false;
    r = law.rank;  // r == r_full: the same products without the slices
    for (long i = 0; i < nt; ++i)
      for (long j = 0; j < r; ++j) w.A[i * r + j] = Vt[j + r_full * i] / s[j];
  }
  // (nt, r) @ U[:, :r].T: U column-major (12, r_full) is U^T row-major (lda 12)
  law.blas.matmul(nt, 12, r, w.A.data(), r, b.U, 12, w.P.data(), 12);
  return true;
}

/// The law at sample k of the record: the command (eqs. 27-29), xi advanced.
bool law_command(const HybridLaw& law, const SampleBuffers& b, long k, long nt,
                 const double* z_d, const Vector& h_d, Vector& xi, LawScratch& w,
                 double* command) {
  position_error(law, z_d, b.z + 12 * k, b.rotation + 9 * k, w.ez);
  const double* h = b.h + 12 * k;
  for (int i = 0; i < 12; ++i) w.eh(i) = h_d(i) - h[i];
  if (!pseudo_inverse(law, b, nt, std::min<long>(12, nt), w)) return false;
  for (int i = 0; i < 12; ++i) w.task_rate(i) = law.rate_gain(i) * w.ez(i);
  law.blas.matvec_t(12, nt, w.P.data(), 12, w.task_rate.data(), w.theta_z.data());
  for (int i = 0; i < 12; ++i) w.force(i) = law.force_gain(i) * w.eh(i);
  if (law.integral) {
    for (int i = 0; i < 12; ++i) xi(i) += law.xi_gain(i) * w.eh(i);
    for (int i = 0; i < 12; ++i) w.force(i) = w.force(i) + law.integral_gain(i) * xi(i);
  }
  law.blas.matvec_t(12, nt, b.J, 12, w.force.data(), w.theta_h.data());
  for (long i = 0; i < nt; ++i)
    command[i] = w.theta_z(i) + w.theta_h(i) / law.servo_gain(i);
  return true;
}

}  // namespace

void run_hybrid(StepKernel& kernel, const HybridLaw& law, const Vector& gain,
                const SampleBuffers& b, HybridRun& run) {
  const long nt = static_cast<long>(kernel.theta_indices().size());
  if (run.begin < 0 || run.end > b.rows || run.begin > run.end)
    throw InputError("the samples to run are outside the record arrays");
  if (run.command.size() != nt || run.xi.size() != 12 || run.h_desired.size() != 12 ||
      gain.size() != nt || law.servo_gain.size() != nt || law.rank < 1 ||
      law.rank > std::min<long>(12, nt))
    throw InputError("the hybrid law's or the run's inputs have the wrong size");
  if (!law.blas.gemm || !law.blas.gemv) throw InputError("the BLAS routines are not given");
  LawScratch w(nt, std::min<long>(12, nt));
  const Vector none;
  Vector next(nt);
  run.singular = -1;
  for (long k = run.begin; k < run.end; ++k) {
    const int n = k ? run.n_sub : run.first_steps;
    const double closure = n > 0 ? kernel.advance(n, none, gain, run.command).closure_max : 0.0;
    kernel.record_sample(k, closure, gain, run.command, none, b);
    if (!law_command(law, b, k, nt, run.z_desired + 12 * k, run.h_desired, run.xi, w,
                     next.data())) {
      run.singular = k;
      return;
    }
    run.command = next;
    std::copy(next.data(), next.data() + nt, run.commands + nt * k);
  }
}

}  // namespace flexarm_kernel
