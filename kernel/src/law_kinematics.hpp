// The compiled QP law's kinematics and dynamics at any configuration (its own Pinocchio
// model and data): what flexarm.control.laws.task_kinematics, lookahead, posture,
// gravity_compensation and inertia_feedforward compute in Python.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "kernel.hpp"

namespace flexarm_kernel {

/// Pinocchio's passes the QP law needs, at a configuration it is given (not the
/// kernel's state: the look-ahead's and the inertia feed-forward's predictions).
class LawKinematics {
 public:
  /// model_bytes: pinocchio.Model.saveToBinary; object_frames: the two object frames'
  /// ids; theta_idx_v: the actuated joints in v.
  LawKinematics(const std::string& model_bytes, std::array<int, 2> object_frames,
                std::vector<int> theta_idx_v);
  ~LawKinematics();
  LawKinematics(const LawKinematics&) = delete;
  LawKinematics& operator=(const LawKinematics&) = delete;

  int nq() const;
  int nv() const;
  const std::vector<int>& theta() const { return theta_; }

  /// J_b1 (rows 0-5) and J_b2 (rows 6-11), world-aligned at the object frames (12, nv).
  void object_jacobians(const Vector& q, Matrix& J);
  /// Eq. (30) without the rotation R_a^T of the relative rows (12, n_theta): the
  /// look-ahead's J_0 (lookahead.py).
  void position_jacobian(const Vector& q, Matrix& J0);
  /// Eq. (30), J_Dtheta (12, n_theta) (TaskKinematics.task_jacobian).
  void task_jacobian(const Vector& q, Matrix& J);
  /// q (+) dv (pin.integrate).
  Vector integrate(const Vector& q, const Vector& dv) const;
  /// pin.difference(q0, q1) (nv).
  Vector difference(const Vector& q0, const Vector& q1) const;
  /// g(q) of eq. (8) at the actuated joints [N m] (pin.computeGeneralizedGravity).
  Vector gravity_theta(const Vector& q);
  /// M(q)'s actuated rows and columns (crba, symmetric) [kg m^2].
  Matrix mass_theta(const Vector& q);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::vector<int> theta_;
  Matrix J_;  // (12, nv) scratch
};

}  // namespace flexarm_kernel
