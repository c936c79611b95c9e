// The symmetric hybrid law compiled (see hybrid_law.hpp), one operation for each of
// SymmetricHybridController.update_measured's NumPy operations, in its order.
#include "hybrid_law.hpp"

#include <algorithm>
#include <vector>

#include <Eigen/QR>
#include <Eigen/SVD>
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
  Vector theta_z, theta_h, pre, sample_torque, motion;
  std::vector<double> A, P;  // (Vt^T / s) row-major (nt, r); J^+ row-major (nt, 12)
  // The least-squares route (least_squares_ready): J = Q R and R^{-1}; whether the
  // record's SVD arrays are written by record_sample (else the law fills them itself
  // when it needs them).
  Eigen::HouseholderQR<Matrix> qr;
  Matrix R, R_inv;
  bool svd_in_record = true;
  LawScratch(long nt, long r)
      : ez(12), eh(12), task_rate(12), force(12), w(r), theta_z(nt), theta_h(nt),
        A(static_cast<size_t>(nt * r)), P(static_cast<size_t>(nt * 12)), qr(12, nt),
        R(nt, nt), R_inv(nt, nt) {}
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

/// Whether the law may take the least-squares route at all: undamped, full column rank.
bool least_squares_law(const HybridLaw& law, long nt) {
  return law.least_squares && !law.damped && nt <= 12 && law.rank == nt;
}

/// The least-squares route at this sample: J = Q R (Householder QR of the record's
/// J_Dtheta), taken when J is certified far from the SVD route's singular test
/// (s_r < threshold s_1): with the Frobenius norm bounding the 2-norm,
///
///   s_min / s_max >= 1 / (||R||_F ||R^{-1}||_F) >= 2 threshold,
///
/// the factor 2 covering the SVD's own rounding of the ratio it would test (relative
/// ~1e-15 cond(J)). Then theta_z = R^{-1} Q^T task_rate is the pseudo-inverse's
/// least-squares solution to rounding. False (NaN included): the SVD route decides.
bool least_squares_ready(const HybridLaw& law, const SampleBuffers& b, long nt,
                         LawScratch& w) {
  w.qr.compute(Eigen::Map<const Matrix>(b.J, 12, nt));
  w.R = w.qr.matrixQR().topRows(nt).triangularView<Eigen::Upper>();
  w.R_inv.setIdentity(nt, nt);
  w.R.triangularView<Eigen::Upper>().solveInPlace(w.R_inv);
  const double bound = w.R.norm() * w.R_inv.norm();
  return bound * (2.0 * law.singular_threshold) <= 1.0;
}

/// The record's SVD arrays of J_Dtheta, as record_sample writes them (the same
/// JacobiSVD of the same matrix), when record_sample was told not to.
void fill_record_svd(const SampleBuffers& b, long nt) {
  const long r = std::min<long>(12, nt);
  const Matrix J = Eigen::Map<const Matrix>(b.J, 12, nt);
  Eigen::JacobiSVD<Matrix> svd(J, Eigen::ComputeThinU | Eigen::ComputeThinV);
  Eigen::Map<Matrix>(b.U, 12, r) = svd.matrixU();
  Eigen::Map<Vector>(b.s, r) = svd.singularValues();
  Eigen::Map<Matrix>(b.Vt, r, nt) = svd.matrixV().transpose();
}

/// The law at sample k of the record: the command (eqs. 27-29), xi advanced.
bool law_command(const HybridLaw& law, const HybridTerms& terms, const SampleBuffers& b,
                 long k, long nt, const Vector& q, HybridRun& run, LawScratch& w,
                 double* command) {
  position_error(law, run.z_desired + 12 * k, b.z + 12 * k, b.rotation + 9 * k, w.ez);
  const double* h = b.h + 12 * k;
  const Vector& h_d = run.h_desired;
  Vector& xi = run.xi;
  for (int i = 0; i < 12; ++i) w.eh(i) = h_d(i) - h[i];
  const bool qr = least_squares_law(law, nt) && least_squares_ready(law, b, nt, w);
  if (!qr) {
    if (!w.svd_in_record) fill_record_svd(b, nt);
    if (!pseudo_inverse(law, b, nt, std::min<long>(12, nt), w)) return false;
  }
  for (int i = 0; i < 12; ++i) w.task_rate(i) = law.rate_gain(i) * w.ez(i);
  if (!terms.task_rates.empty())
    add_task_rates(terms, w.ez, run.z_dot + 12 * k, run.zeta, w.task_rate);
  if (qr)
    w.theta_z.noalias() = w.qr.solve(w.task_rate);
  else
    law.blas.matvec_t(12, nt, w.P.data(), 12, w.task_rate.data(), w.theta_z.data());
  for (int i = 0; i < 12; ++i) w.force(i) = law.force_gain(i) * w.eh(i);
  if (law.integral) {
    for (int i = 0; i < 12; ++i) xi(i) += law.xi_gain(i) * w.eh(i);
    for (int i = 0; i < 12; ++i) w.force(i) = w.force(i) + law.integral_gain(i) * xi(i);
  }
  law.blas.matvec_t(12, nt, b.J, 12, w.force.data(), w.theta_h.data());
  for (long i = 0; i < nt; ++i)
    command[i] = w.theta_z(i) + w.theta_h(i) / law.servo_gain(i);
  w.motion = w.theta_z;
  if (terms.posture.active()) {  // cmd = theta_z + theta_h + theta_n; motion theta_z + theta_n
    const Vector theta_n = posture_rate(terms.posture, *terms.kin, q);
    for (long i = 0; i < nt; ++i) command[i] = command[i] + theta_n(i);
    for (long i = 0; i < nt; ++i) w.motion(i) = w.theta_z(i) + theta_n(i);
  }
  return true;
}

/// The torque held at the sample (the sample torque plus the held feed-forward) and over
/// the next period (the sample torque plus the new feed-forward): sample_loop's add_torques.
void add_torques(const Vector& a, const Vector& b, Vector& out) {
  if (b.size() == 0)
    out = a;
  else if (a.size() == 0)
    out = b;
  else
    out = a + b;
}

void check_run(const StepKernel& kernel, const HybridLaw& law, const HybridTerms& terms,
               const Vector& gain, const SampleBuffers& b, const HybridRun& run, long nt) {
  if (run.begin < 0 || run.end > b.rows || run.begin > run.end)
    throw InputError("the samples to run are outside the record arrays");
  if (run.command.size() != nt || run.xi.size() != 12 || run.h_desired.size() != 12 ||
      gain.size() != nt || law.servo_gain.size() != nt || law.rank < 1 ||
      law.rank > std::min<long>(12, nt))
    throw InputError("the hybrid law's or the run's inputs have the wrong size");
  for (const Vector* t : {&run.feedforward, &run.period_torque})
    if (t->size() != 0 && t->size() != nt) throw InputError("a held torque has the wrong size");
  if (!terms.task_rates.empty() && (run.zeta.size() != 12 || !run.z_dot))
    throw InputError("the terms' task rates need zeta (12) and the planned velocities");
  if (terms.friction && (!run.torques || terms.fr_damping.size() != nt))
    throw InputError("the friction feed-forward needs its record and n_theta constants");
  if ((terms.gravity || terms.posture.active()) && (!terms.kin || terms.kin->nq() != kernel.nq()))
    throw InputError("the gravity or posture term's model is not the kernel's");
  if (!law.blas.gemm || !law.blas.gemv) throw InputError("the BLAS routines are not given");
}

}  // namespace

void run_hybrid(StepKernel& kernel, const HybridLaw& law, const HybridTerms& terms,
                const Vector& gain, const SampleBuffers& b, HybridRun& run) {
  const long nt = static_cast<long>(kernel.theta_indices().size());
  check_run(kernel, law, terms, gain, b, run, nt);
  LawScratch w(nt, std::min<long>(12, nt));
  w.svd_in_record = !least_squares_law(law, nt);  // the QR route reads no SVD
  Vector next(nt);
  run.singular = -1;
  for (long k = run.begin; k < run.end; ++k) {
    const int n = k ? run.n_sub : run.first_steps;
    const double closure =
        n > 0 ? kernel.advance(n, run.period_torque, gain, run.command).closure_max : 0.0;
    if (terms.gravity) w.pre = terms.kin->gravity_theta(kernel.q());
    add_torques(w.pre, run.feedforward, w.sample_torque);
    kernel.record_sample(k, closure, gain, run.command, w.sample_torque, b, w.svd_in_record);
    if (!law_command(law, terms, b, k, nt, kernel.q(), run, w, next.data())) {
      run.singular = k;
      return;
    }
    run.command = next;
    std::copy(next.data(), next.data() + nt, run.commands + nt * k);
    if (terms.friction) {  // the feed-forward at the commanded motion
      friction_torque(terms, w.motion, run.feedforward);
      std::copy(run.feedforward.data(), run.feedforward.data() + nt, run.torques + nt * k);
    }
    add_torques(w.pre, run.feedforward, run.period_torque);
  }
}

}  // namespace flexarm_kernel
