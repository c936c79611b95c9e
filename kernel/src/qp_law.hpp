// The QP law (flexarm.control.laws.qp_law.QPHybridController) compiled: the
// pseudo-inverse hybrid law's command (eqs. 27-29 with the velocity feed-forward and
// the posture task), its box (limits.py: velocity, position, effort bounds, earlier
// limits winning), the box QP through ProxSuite (box_qp.hpp), the re-timing
// (lookahead.hpp), the gravity compensation and the inertia feed-forward toward the
// QP's predicted next command (qp_prediction.py); and a sampled run of it on a
// StepKernel that never returns to Python between samples (qp_run.cpp).
//
// Not bit for bit the Python law: Eigen's products and SVDs round otherwise than
// NumPy's, and ProxSuite stops within eps_abs. flexarm/kernel_qp_law.py says how close.
#pragma once

#include <memory>
#include <vector>

#include "box_qp.hpp"
#include "kernel.hpp"
#include "law_kinematics.hpp"
#include "law_terms.hpp"
#include "lookahead.hpp"

namespace flexarm_kernel {

/// One limit of the law's box (limits.py), in list order.
struct LimitSpec {
  int kind = 1;      // 1 velocity, 2 position, 3 effort (BOUND_KINDS' index)
  Vector a, b;       // velocity: -vbar, vbar; position: theta_min + m_p, theta_max - m_p;
                     // effort: tau_max, Lambda
  double gain = 0.0; // position: k_p / T_s [1/s]
};

/// Everything of the Python law the compiled one needs (set from flexarm/kernel_qp_law.py).
struct QPLawConfig {
  // the pseudo-inverse hybrid law (hybrid.py)
  Vector rate_gain, force_gain, xi_gain, integral_gain;  // (12,) each
  Vector servo_gain;                                     // Lambda (n_theta,) [N m s/rad]
  Vector selection;                                      // S (12,)
  bool integral = false;
  int rank = 0;
  double damping = 0.0, singular_threshold = 1e-3, control_period = 0.01;
  // the QP (qp_law.py)
  Vector row_weights;  // (12,)
  double posture_weight = 1e-2, eps_abs = 1e-10;
  bool always_solve = false;
  std::vector<LimitSpec> limits;
  // the terms
  bool velocity_feedforward = false, gravity = false, inertia = false;
  PostureSpec posture;
  bool retime = false;
  RetimeSpec retimer;
  // the kinematics
  std::string model;
  std::array<int, 2> object_frames{};
  std::vector<int> theta_idx_v, theta_idx_q;
};

/// What one sample hands the law (the record's row, the kernel's state, the targets).
struct QPSample {
  long k = 0;
  const double* z = nullptr;         // (12,) [m, rad]
  const double* h = nullptr;         // (12,) [N, N m]
  const double* rotation = nullptr;  // R_a, column-major
  const SampleBuffers* b = nullptr;  // J, U, s, Vt of the sample
  Vector q, v;                       // the sampled state (nq,), (nv,)
  Vector theta, theta_dot;           // (n_theta,) [rad], [rad/s]
  Vector pre;                        // the sample torque g_theta (empty: none) [N m]
  double z_d[12] = {}, zdot[12] = {}, zdot_next[12] = {};
  bool has_next = false;             // zdot_next given (not while settling)
  const double* h_d = nullptr;       // (12,) [N, N m]
};

/// The law's per-sample record (qp_law.LOG_COLUMNS).
struct QPLogRow {
  double task_rate_error = 0, active = 0, iterations = 0, solved = 1, pose_error = 0,
         change = 0, accuracy = 0, rate = 1;
};

/// The QP law's constants and state for one run.
class QPLaw {
 public:
  explicit QPLaw(const QPLawConfig& config);
  const QPLawConfig& config() const { return c_; }
  LawKinematics& kinematics() { return kin_; }
  PlanRetimer* retimer() { return retimer_.get(); }
  Vector& xi() { return xi_; }
  /// g_theta(q) if gravity compensation is on, else empty [N m].
  Vector sample_torque(const Vector& q);
  /// QPHybridController.command: the command [rad/s], the feed-forward (empty: none)
  /// [N m], the log row (k >= 0).
  void command(QPSample& s, Vector& x, Vector& ff, QPLogRow& row);

 private:
  struct Box {
    Vector lo, hi;
    Eigen::VectorXi lo_kind, hi_kind;
  };
  void box(const Vector& theta, const Vector& theta_dot, const Vector& pre, Box& out) const;
  bool inside(const Vector& theta, const Vector& theta_dot, const Vector& pre,
              const Vector& c) const;
  /// H, g (= -H c) and lambda_min of the sample's QP (QPHybridController.build).
  double build(const QPSample& s, const Vector& c);
  Vector unconstrained(QPSample& s, Vector& force_part, double& pose_error);
  Vector predict(const QPSample& s, const Vector& x, const Vector& c_next);

  QPLawConfig c_;
  LawKinematics kin_;
  LawInverse inv_;
  WarmBoxQP qp_, predictor_;
  std::unique_ptr<PlanRetimer> retimer_;
  Vector xi_;
  Matrix H_;
  Vector g_;
  Box box_;
};

/// A sampled run's inputs and outputs beyond the record arrays.
struct QPRun {
  long begin = 0, end = 0;            // samples k = begin .. end - 1 (k < 0: settling)
  int first_steps = 0, n_sub = 1;     // physics steps before sample 0 / the others
  const double* z_desired = nullptr;  // (rows, 12) [m, rad]
  const double* zdot_desired = nullptr;  // (rows, 12) [m/s, rad/s]
  Vector h_desired;                   // (12,) [N, N m]
  double* commands = nullptr;         // (rows, n_theta) written [rad/s]
  double* torques = nullptr;          // (rows, n_theta) the feed-forward, written [N m]
  double* log = nullptr;              // (rows, 8) QPLogRow, written
  // the held inputs of the next period, updated
  Vector command, ff, tau_period;     // [rad/s], [N m] (empty: none), [N m] (empty: none)
  // settling (k < 0): at most `rest_periods`, until every |v| < rest_tolerance
  long rest_periods = 0;
  double rest_tolerance = 1e-6, v_max = 0.0;
  long periods = 0;                   // settling periods run
  double law_seconds = 0.0;           // wall time in the law's command [s]
};

/// Samples run.begin .. end - 1 with the compiled QP law (sample_loop._sample_run).
void run_qp(StepKernel& kernel, QPLaw& law, const Vector& gain, const SampleBuffers& b,
            QPRun& run);
/// The rest start before t = 0 (rest.settle's loop) into the one-row record b.
void settle_qp(StepKernel& kernel, QPLaw& law, const Vector& gain, const SampleBuffers& b,
               QPRun& run);

}  // namespace flexarm_kernel
