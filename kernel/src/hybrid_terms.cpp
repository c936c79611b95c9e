// The hybrid law's built-in terms compiled (see hybrid_terms.hpp).
#include "hybrid_terms.hpp"

#include <cmath>

namespace flexarm_kernel {

namespace {
// numpy.clip of doubles: _NPY_MIN(_NPY_MAX(x, lo), hi), NaN kept.
double numpy_clip(double x, double lo, double hi) {
  const double m = std::isnan(x) ? x : (x > lo ? x : lo);
  return std::isnan(m) ? m : (m < hi ? m : hi);
}
}  // namespace

void add_task_rates(const HybridTerms& terms, const Vector& ez, const double* z_dot,
                    Vector& zeta, Vector& rate) {
  for (TaskRateKind kind : terms.task_rates) {
    if (kind == TaskRateKind::VelocityFeedforward) {
      for (int i = 0; i < 12; ++i) rate(i) = rate(i) + terms.selection(i) * z_dot[i];
    } else {  // PositionIntegral.rate: zeta = clip(zeta + T_s S e_z, -max, max); K_zi zeta
      for (int i = 0; i < 12; ++i) {
        const double next = zeta(i) + terms.zi_step(i) * ez(i);
        zeta(i) = numpy_clip(next, -terms.zi_max(i), terms.zi_max(i));
      }
      for (int i = 0; i < 12; ++i) rate(i) = rate(i) + terms.zi_gain(i) * zeta(i);
    }
  }
}

void friction_torque(const HybridTerms& terms, const Vector& motion, Vector& out) {
  // -(JointDynamics.torque(v)) = -((-c) v - F_c tanh(v / v_b))
  const Eigen::Index n = motion.size();
  out.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double v = motion(i);
    out(i) = -((-terms.fr_damping(i)) * v - terms.fr_friction(i) * std::tanh(v / terms.fr_band(i)));
  }
}

}  // namespace flexarm_kernel
