// The symmetric hybrid law (flexarm.control.laws.hybrid, paper eqs. 27-29) compiled,
// and a sampled run of it on a StepKernel that never returns to Python between samples.
//
// Bit for bit the Python law: every elementwise operation is the one NumPy does, in
// its order, and every product NumPy hands to BLAS (the 3x3 rotation product of the
// orientation error, the pseudo-inverse's product, the two matrix-vector products)
// goes to the very BLAS routines NumPy calls, with NumPy's arguments (its matmul's
// cblas_dgemm / cblas_dgemv calls for these layouts). Those routines are given by
// address (flexarm/kernel_law.py finds NumPy's own and checks them against NumPy).
// Two exceptions: the friction feed-forward's tanh is the C library's, which NumPy's own
// (SIMD) tanh differs from by an ulp at some arguments; and, by default (HybridLaw::
// least_squares), the undamped law at full column rank solves theta_z = J^+ task_rate by
// Householder QR instead of the SVD's pseudo-inverse (the same least-squares solution, a
// quarter of the SVD's cost). A law with either agrees with the Python law to rounding,
// not bit for bit (tests/test_compiled_law.py and tests/test_compiled_terms.py derive how far).
#pragma once

#include <cstdint>

#include "kernel.hpp"
#include "hybrid_terms.hpp"

namespace flexarm_kernel {

/// NumPy's CBLAS (cblas_dgemm, cblas_dgemv) with 64-bit or 32-bit integers.
struct Blas {
  using Gemm64 = void (*)(int, int, int, int64_t, int64_t, int64_t, double, const double*,
                          int64_t, const double*, int64_t, double, double*, int64_t);
  using Gemv64 = void (*)(int, int, int64_t, int64_t, double, const double*, int64_t,
                          const double*, int64_t, double, double*, int64_t);
  using Gemm32 = void (*)(int, int, int, int, int, int, double, const double*, int,
                          const double*, int, double, double*, int);
  using Gemv32 = void (*)(int, int, int, int, double, const double*, int, const double*, int,
                          double, double*, int);
  std::uintptr_t gemm = 0, gemv = 0;
  bool ilp64 = true;

  /// C = A B (row-major, neither transposed), as NumPy's matmul of two C-ordered arrays.
  void matmul(long m, long n, long k, const double* A, long lda, const double* B, long ldb,
              double* C, long ldc) const;
  /// y = A^T x, A column-major (rows, cols): NumPy's matmul of the C-ordered A^T and x.
  void matvec_t(long rows, long cols, const double* A, long lda, const double* x,
                double* y) const;
};

/// The law's constants (SymmetricHybridController's, formed once in Python).
struct HybridLaw {
  Vector rate_gain;      // S K_zp (12,) [1/s]
  Vector force_gain;     // (I - S) K_hp (12,) [-]
  Vector xi_gain;        // T_s (I - S) controllable (12,) [s]
  Vector integral_gain;  // (I - S) K_i (12,) [1/s]
  Vector servo_gain;     // Lambda (n_theta,) [N m s/rad]
  bool integral = false; // law "integral" (else "paper")
  int rank = 0;          // rank of J_Dtheta kept by the pseudo-inverse
  double damping_sq = 0.0;             // lambda^2 of the damped inverse (0: none)
  bool damped = false;
  double singular_threshold = 1e-3;    // relative
  // The undamped law at full column rank (rank == n_theta <= 12) solves theta_z =
  // J^+ task_rate by Householder QR where J's condition is certified far from the
  // singular threshold (hybrid_law.cpp, least_squares_ready); false: always the
  // SVD's pseudo-inverse, the Python law's arithmetic bit for bit.
  bool least_squares = true;
  Blas blas;
};

/// A sampled run's inputs and outputs beyond the record arrays.
struct HybridRun {
  long begin = 0, end = 0;         // samples k = begin .. end - 1
  int first_steps = 0;             // physics steps before sample 0 (0 or n_sub)
  int n_sub = 1;                   // physics steps per control period
  const double* z_desired = nullptr;  // (rows, 12) row-major [m, rad]
  Vector h_desired;                // (12,) [N, N m]
  double* commands = nullptr;      // (rows, n_theta) row-major, written [rad/s]
  const double* z_dot = nullptr;   // (rows, 12) planned task velocity (the terms') [m/s, rad/s]
  double* torques = nullptr;       // (rows, n_theta) the feed-forward torque, written [N m]
  Vector command;                  // the command held into sample `begin`, updated [rad/s]
  Vector xi;                       // the integral state (12,), updated [N s, N m s]
  Vector zeta;                     // the K_zi integral's state (12,), updated [m s, rad s]
  Vector feedforward;              // held into sample `begin`, updated (empty: none) [N m]
  Vector period_torque;            // held over the period before `begin` (empty: none) [N m]
  long singular = -1;              // the sample whose J_Dtheta was singular (-1: none)
};

/// Samples run.begin .. run.end - 1 of the scenario's loop (sample_loop._sample_run with
/// the hybrid law and its built-in terms on the kernel plant): the period with the command
/// and its torque held (the last sample torque plus feed-forward), the sample torque at the
/// new state, the sample into b, the law and its feed-forward. Stops before the command of
/// a sample whose J_Dtheta is singular (run.singular set; the caller raises as the Python
/// law does).
void run_hybrid(StepKernel& kernel, const HybridLaw& law, const HybridTerms& terms,
                const Vector& gain, const SampleBuffers& b, HybridRun& run);

}  // namespace flexarm_kernel
