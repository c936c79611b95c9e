// The hybrid law's built-in terms compiled (flexarm.control.laws: gravity compensation,
// velocity feed-forward, the K_zi position integral, friction feed-forward, the posture
// task), each the Python term's NumPy operations in their order, so that the compiled law
// with the first three gives the Python law's doubles; friction's tanh and the posture
// task's SVD are another library's, to rounding (hybrid_law.hpp says why). Gravity and
// the posture task use the QP law's LawKinematics and posture_rate (law_terms.hpp).
#pragma once

#include <memory>
#include <vector>

#include "kernel.hpp"
#include "law_kinematics.hpp"
#include "law_terms.hpp"

namespace flexarm_kernel {

/// A task-rate term, in the law's list order (TermList.task_rate adds them in that order).
enum class TaskRateKind { VelocityFeedforward, PositionIntegral };

/// The active built-in terms of a compiled hybrid law (absent ones empty).
struct HybridTerms {
  std::unique_ptr<LawKinematics> kin;      // the law's own model (gravity, posture; null: neither)
  bool gravity = false;                    // the sample torque g_theta(q)
  PostureSpec posture;                     // the null-space posture rate (inactive: empty)
  std::vector<TaskRateKind> task_rates;    // task-rate terms in list order
  Vector selection;      // VelocityFeedforward: diagonal of S (12,) [-]
  Vector zi_gain;        // PositionIntegral: S K_zi (12,) [1/s]
  Vector zi_step;        // T_s S (12,) [s]
  Vector zi_max;         // anti-windup bound r / K_zi, 0 where K_zi = 0 (12,) [m s, rad s]
  bool friction = false; // FrictionFeedforward: c v + F_c tanh(v / v_b)
  Vector fr_damping, fr_friction, fr_band;  // c [N m s/rad], F_c [N m], v_b [rad/s] (n_theta,)

  bool has_feedforward() const { return friction; }
};

/// The task rate of the terms at sample k, added to rate (12,) in list order:
/// S z_dot_d (z_dot: the sample's planned velocity, 12) and K_zi zeta, zeta advanced
/// by T_s S e_z and clipped as numpy.clip does.
void add_task_rates(const HybridTerms& terms, const Vector& ez, const double* z_dot,
                    Vector& zeta, Vector& rate);

/// The friction feed-forward at the commanded motion v (n_theta,): written into out [N m].
void friction_torque(const HybridTerms& terms, const Vector& motion, Vector& out);

}  // namespace flexarm_kernel
