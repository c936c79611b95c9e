// flexarm step kernel: the public C++ interface (Eigen types only).
//
// The kernel advances the closed chain of a flexarm CooperativeSystem with the
// scheme of flexarm.integrator.SemiImplicitEuler (see step.cpp) and solves the
// KKT systems as flexarm.kkt.KKTSolver does (see kkt.cpp). Pinocchio and
// ProxSuite stay behind the pimpl so that the bindings compile quickly.
#pragma once

#include <array>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SVD>

namespace flexarm_kernel {

using Vector = Eigen::VectorXd;
using Matrix = Eigen::MatrixXd;
using Matrix3 = Eigen::Matrix3d;
using Vector3 = Eigen::Vector3d;
using Vector6 = Eigen::Matrix<double, 6, 1>;
// Row-major so that NumPy sees the same (2, 6) layout as flexarm's arrays.
using Wrenches = Eigen::Matrix<double, 2, 6, Eigen::RowMajor>;

/// ProxSuite did not reach its tolerance (flexarm.exceptions.SolverError in Python).
struct SolverError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Bad configuration or input (flexarm.exceptions.InvalidInputError in Python).
struct InputError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

/// The task-space measurement at a control sample (flexarm.control.hybrid).
struct TaskSample {
  Vector z, h;                  // task position / force vectors (12) [m, rad] / [N, N m]
  Matrix3 rotation_object_to_world;    // R_a
  Matrix task_jacobian;         // J_Dtheta (12, n_theta), eq. (30)
  Matrix svd_U;                 // its thin SVD J = U diag(s) V^T (Eigen's JacobiSVD)
  Vector svd_s;
  Matrix svd_Vt;
  Vector6 f_r;                  // solver internal force, world-aligned at the object frame
};

/// Caller-owned record arrays that StepKernel::record_sample fills (NumPy
/// arrays in Python, see kernel/bindings.cpp). Row k of each record array is
/// control sample k (row-major); each rotation block and J, U, Vt (the latest
/// sample only) are column-major, the layout the Python law has always been
/// given (pybind11's for Eigen matrices): NumPy's BLAS rounds by layout.
struct SampleBuffers {
  long rows = 0;                // samples the record arrays hold
  double* z = nullptr;          // (rows, 12) task positions [m, rad]
  double* h = nullptr;          // (rows, 12) task forces [N, N m]
  double* rotation = nullptr;   // (rows, 3, 3) R_a, each block column-major
  double* f_r = nullptr;        // (rows, 6) solver internal force, world-aligned [N, N m]
  double* q = nullptr;          // (rows, nq) configuration [rad, m]
  double* v_theta = nullptr;    // (rows, n_theta) joint rates [rad/s]
  double* tau = nullptr;        // (rows, n_theta) servo torque held over the sample [N m]
  double* closure = nullptr;    // (rows,) largest |c(q)| of the period before [m, rad]
  double* J = nullptr;          // (12, n_theta) J_Dtheta of the latest sample
  double* U = nullptr;          // (12, r) its thin SVD, r = min(12, n_theta)
  double* s = nullptr;          // (r,)
  double* Vt = nullptr;         // (r, n_theta)
};

/// How the step's KKT system is solved.
enum class StepSolver {
  Tree,       // directly: H factorised on the kinematic tree, Schur complement (tree.hpp)
  ProxSuite,  // as flexarm.kkt.KKTSolver: dense M (crba), ProxSuite's dense QP (eps_abs)
};

/// Everything the kernel needs of a CooperativeSystem and its integrator.
struct Config {
  std::string model;                // pinocchio::Model binary serialization (saveToBinary)
  std::vector<int> constrained;     // selected constraint directions, out of 0..5
  std::array<int, 2> object_frames; // frame ids of the two object frames
  std::vector<int> theta_idx_v;     // actuated joints in v
  std::vector<int> e_idx_v;         // deflections in v
  std::vector<int> e_idx_q;         // deflections in q
  Matrix K_ee;                      // stiffness of the deflection block [N/m or N m/rad]
  Matrix C_ee;                      // structural damping of the deflection block
  Vector e_rest;                    // rest deflections
  double dt = 1e-3;                 // physics step [s]
  double beta = 0.2;                // loop-closure gain [-]
  bool damping = true;              // structural damping in the step (implicit)
  bool implicit_springs = false;    // add dt^2 K to the step matrix
  double eps_abs = 1e-10;           // ProxSuite absolute tolerance
  double rank_tol = 1e-7;           // relative rank tolerance of the constraint rows
  int max_iter = 1000;              // ProxSuite iteration limit
  StepSolver step_solver = StepSolver::Tree;
  // URDF joint dynamics of the actuated joints (flexarm.joint_dynamics; empty: none):
  // tau_f = -c theta_dot - F_c tanh(theta_dot / v_b), implicit in the step
  // (linearised about the current velocity, as SemiImplicitEuler).
  Vector joint_damping;             // c [N m s/rad]
  Vector joint_friction;            // F_c [N m]
  double friction_band = 1e-3;      // v_b [rad/s]
  double object_mass = 0.0;         // [kg]
  Matrix3 object_inertia = Matrix3::Zero();            // about the CoM, object frame
  std::array<Vector3, 2> grasp_translations{};         // grasp points in the object frame [m]
};

/// What one control period (n steps) returns.
struct Period {
  double closure_max = 0.0;   // largest |c(q)| over the period (all six directions)
  double closure_last = 0.0;  // |c(q)| at the end
  Vector impulse;             // last constraint impulse mu (selected rows) [N s, N m s]
  int iterations = 0;         // ProxSuite iterations of the last step
};

/// The wrist-sensor solve (forward dynamics, eqs. 20-22) at the current state.
struct Sensors {
  Vector ddq;       // accelerations
  Vector6 f_r;      // internal force, world-aligned at the object frame (6,)
  Wrenches f_b;     // wrench of each hand on the object at O_bi
  Wrenches f_h;     // the same at the hand frames (the wrist sensors)
  int rank = 0;     // rank of the constraint rows
};

/// The kinematic quantities the controller reads at the current state.
struct Kinematics {
  Eigen::Matrix<double, 12, Eigen::Dynamic> J_object;  // rows 0-5: J_b1, rows 6-11: J_b2
  std::array<Matrix3, 2> rotation;                     // R_b1, R_b2
  std::array<Vector3, 2> translation;                  // p_b1, p_b2 [m]
};

class StepKernel {
 public:
  explicit StepKernel(const Config& config);
  ~StepKernel();
  StepKernel(const StepKernel&) = delete;
  StepKernel& operator=(const StepKernel&) = delete;

  int nq() const;
  int nv() const;
  int n_constraints() const;
  /// The model as the kernel holds it, serialized again (for checks).
  std::string model_string() const;

  /// Set (q, v) and run the Pinocchio passes.
  void set_state(const Vector& q, const Vector& v);
  const Vector& q() const;
  const Vector& v() const;
  /// Closure error c(q) of the current state, all six directions [m, rad].
  Vector6 closure_error() const;

  /// Advance n steps with feed-forward torques tau and servo (gain, command)
  /// held over the period (empty vectors: none).
  Period advance(int n, const Vector& tau, const Vector& gain, const Vector& command);

  /// Closed-chain forward dynamics at the current state with joint torques tau.
  Sensors sense(const Vector& tau);
  void sense_into(const Vector& tau, Sensors& out);

  Kinematics kinematics() const;
  void kinematics_into(Kinematics& k) const;

  /// The wrist-sensor solve of sense(), task_sample() and record_sample() with the
  /// tree step: false (default) as flexarm.dynamics.forward_dynamics (dense M, ProxSuite
  /// to eps_abs); true directly on the step's forward pass (M factorised on the tree,
  /// the rows by their Schur complement), exact to rounding (docs/kernel.md).
  void set_tree_sensors(bool on);

  /// Wrist sensors with joint torques tau, then the task vectors z, h, R_a and
  /// J_Dtheta (as SymmetricHybridController.measure and task_jacobian).
  TaskSample task_sample(const Vector& tau);
  /// with_svd false: out's SVD is left as it was (the compiled hybrid law's
  /// least-squares route does not read it).
  void task_sample_into(const Vector& tau, TaskSample& out, bool with_svd = true);

  /// Control sample k into the buffers b: the velocity servo's torque
  /// tau = gain (command - theta_dot) (+ tau_ff if not empty) at the current
  /// state, then task_sample(tau); closure is recorded as given. with_svd false:
  /// b's SVD arrays are not written (task_sample_into).
  void record_sample(long k, double closure, const Vector& gain, const Vector& command,
                     const Vector& tau_ff, const SampleBuffers& b, bool with_svd = true);

  /// Indices of the actuated joints in v; grasp points in the object frame.
  const std::vector<int>& theta_indices() const;
  std::array<Vector3, 2> grasp_translations() const;

  /// Joint-space mass matrix (symmetric) and nonlinear effects h + g of the current state.
  Matrix mass_matrix() const;
  Vector nonlinear_effects() const;

  /// The tree solve, for checks: factorise H = M + diag(d) + X at the current
  /// state (X the constant springs' and damping's part of the step matrix), then
  /// H^{-1} R, or the step's KKT system [H A^T; A 0] [x; mu] = [rhs; b].
  void tree_factorize(const Vector& d);
  Matrix tree_solve(const Matrix& R);
  void tree_kkt(const Vector& rhs, const Matrix& A, const Vector& b, Vector& x, Vector& mu,
                int& rank);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  // Scratch of record_sample (reused: no allocations per sample).
  Sensors sensors_;
  TaskSample sample_;
  Eigen::JacobiSVD<Matrix> svd_;
  Vector tau_;
  Kinematics kin_;

};

}  // namespace flexarm_kernel
