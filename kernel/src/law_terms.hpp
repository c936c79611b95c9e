// The compiled QP law's pieces beyond its QP: the law's inverse of J_Dtheta (eq. 29's
// J^+, SymmetricHybridController.pinv) and the terms panda_limits uses: the posture
// task (posture.py), gravity compensation (gravity_compensation.py), the inertia
// feed-forward's planned acceleration and torque (inertia_feedforward.py). The velocity
// feed-forward S zdot_d (velocity_feedforward.py) is one line of qp_law.cpp.
#pragma once

#include <stdexcept>
#include <vector>

#include "kernel.hpp"
#include "law_kinematics.hpp"

namespace flexarm_kernel {

/// J_Dtheta is singular for the law's inverse (flexarm.exceptions.SingularityError).
struct SingularError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// The law's inverse of J_Dtheta: truncated to `rank`, or damped (damping > 0).
struct LawInverse {
  int rank = 0;
  double damping = 0.0;             // lambda [-]
  double singular_threshold = 1e-3; // relative [-]
};

/// J^+ b from the thin SVD J = U diag(s) V^T (U (12, r), V (n_theta, r)); throws
/// SingularError with the Python law's message where sigma_rank / sigma_1 < threshold.
void pinv_apply(const LawInverse& inv, const Eigen::Ref<const Matrix>& U, const Vector& s,
                const Eigen::Ref<const Matrix>& V, const Vector& b, Vector& out);

/// J^+ b with an SVD of J of its own (the Python law's pinv(J, None)).
void pinv_apply(const LawInverse& inv, const Matrix& J, const Vector& b, Vector& out);

/// The posture task of the redundant arms (posture.PostureTask, its active arms only).
struct PostureSpec {
  Vector gain;                             // K_n (n_theta,) [1/s]
  Vector q_nominal;                        // configuration holding theta_n (nq,)
  std::vector<int> arm_index;              // the active arms (0, 1)
  std::vector<std::vector<int>> arm_v;     // each active arm's actuated joints in v
  std::vector<std::vector<int>> arm_cols;  // their positions in theta
  std::vector<int> arm_rank;               // rank of J_bi_theta at the nominal posture
  bool active() const { return !arm_v.empty(); }
};

/// N K_n (theta_n - theta) at q [rad/s] (PostureTask.rate).
Vector posture_rate(const PostureSpec& p, LawKinematics& kin, const Vector& q);

/// The inertia feed-forward's planned joint acceleration (InertiaFeedforward.acceleration)
/// [rad/s^2]: (J^+(q (+) T v) S zdot_next - J^+(q) S zdot) / T; false where the plan is
/// at rest at both samples (no torque).
bool planned_acceleration(const LawInverse& inv, LawKinematics& kin,
                          const Eigen::Ref<const Matrix>& U, const Vector& s,
                          const Eigen::Ref<const Matrix>& V, const Vector& selection,
                          const Vector& q, const Vector& v, const double* zdot,
                          const double* zdot_next, double T, Vector& out);

}  // namespace flexarm_kernel
