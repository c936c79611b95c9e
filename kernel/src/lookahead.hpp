// The QP law's re-timing of the plan ahead of the velocity limits, compiled:
// flexarm.control.laws.retiming.PlanRetimer with the Gram-Cholesky look-ahead of
// flexarm.control.laws.lookahead.PositionLookahead (its "gram" path, refresh as given).
#pragma once

#include <vector>

#include "kernel.hpp"
#include "law_kinematics.hpp"
#include "law_terms.hpp"

namespace flexarm_kernel {

/// The run's plan: QuinticTrajectory (straight line, quintic timing) [m, s].
struct QuinticPlan {
  Vector3 start = Vector3::Zero(), goal = Vector3::Zero();
  double t0 = 0.0, duration = 1.0;
  Vector3 position(double t) const;
  Vector3 velocity(double t) const;
};

/// PlanRetimer's constants.
struct RetimeSpec {
  QuinticPlan plan;
  Vector selection3;        // S's first three entries
  Vector cap;               // f * vbar (n_theta,) [rad/s]
  double control_period = 0.01, horizon = 0.6, bandwidth = 8.0;
  int steps = 12, refresh = 1;
  LawInverse inverse;       // the law's (damped, or undamped of full rank)
};

/// tau, r, rdot and r* of retiming.py for one run.
class PlanRetimer {
 public:
  explicit PlanRetimer(const RetimeSpec& spec) : spec_(spec) { reset(); }
  void reset();
  /// r_k, the plan rate of this sample (before retime advances it).
  double rate() const { return rate_; }
  double tau() const { return tau_; }
  double rate_dot() const { return rate_dot_; }
  double last_target() const { return last_target_; }
  /// PlanRetimer.retimed: z_d[:3], zdot_d and zdot_d of the next sample from q, the plan
  /// advanced by one period (z, zdot, zdot_next: 12 entries, only the first 3 written).
  void retime(LawKinematics& kin, const Vector& q, double* z, double* zdot, double* zdot_next);

 private:
  /// J^+(q) S [p_dot; 0] [rad/s] through the Gram matrix; false where q is singular.
  bool joint_rate(LawKinematics& kin, const Vector& q, const Vector3& p_dot, Vector& out);
  double rate_needed(LawKinematics& kin, const Vector& q);
  void predict_path(LawKinematics& kin, const Vector& q, const Vector& first);

  RetimeSpec spec_;
  double tau_ = 0.0, rate_ = 1.0, rate_dot_ = 0.0, last_target_ = 1.0;
  bool have_path_ = false;
  int age_ = 0;
  double path_tau_ = 0.0;
  std::vector<Vector> needs_;  // |joint rate| of each node of the predicted path
  Matrix J0_, G_;
};

}  // namespace flexarm_kernel
