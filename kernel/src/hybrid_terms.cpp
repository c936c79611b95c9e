// The hybrid law's built-in terms compiled (see hybrid_terms.hpp).
#include "hybrid_terms.hpp"

#include <cmath>

#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>

#include "model_io.hpp"

namespace flexarm_kernel {

struct GravityTorque::Impl {
  pinocchio::Model model;
  pinocchio::Data data;
  std::vector<int> theta;
};

GravityTorque::GravityTorque(const std::string& model_bytes, std::vector<int> theta_idx_v)
    : impl_(std::make_unique<Impl>()) {
  load_model(model_bytes, impl_->model);
  impl_->data = pinocchio::Data(impl_->model);
  for (int i : theta_idx_v)
    if (i < 0 || i >= impl_->model.nv) throw InputError("a joint index is outside v");
  impl_->theta = std::move(theta_idx_v);
}

GravityTorque::~GravityTorque() = default;

int GravityTorque::nq() const { return impl_->model.nq; }

void GravityTorque::torque(const Vector& q, Vector& out) {
  const Vector& g = pinocchio::computeGeneralizedGravity(impl_->model, impl_->data, q);
  out.resize(static_cast<Eigen::Index>(impl_->theta.size()));
  for (size_t i = 0; i < impl_->theta.size(); ++i) out(static_cast<Eigen::Index>(i)) = g(impl_->theta[i]);
}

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
