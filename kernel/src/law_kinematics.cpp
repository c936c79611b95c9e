// The QP law's own Pinocchio passes (see law_kinematics.hpp), one Data of its own.
#include "law_kinematics.hpp"

#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/spatial.hpp>

#include "model_io.hpp"

namespace flexarm_kernel {

struct LawKinematics::Impl {
  pinocchio::Model model;
  pinocchio::Data data;
  std::array<pinocchio::FrameIndex, 2> frames{};
  Eigen::Matrix<double, 6, Eigen::Dynamic> J6;
};

LawKinematics::LawKinematics(const std::string& model_bytes, std::array<int, 2> object_frames,
                             std::vector<int> theta_idx_v)
    : impl_(std::make_unique<Impl>()), theta_(std::move(theta_idx_v)) {
  load_model(model_bytes, impl_->model);
  const auto& m = impl_->model;
  for (int i = 0; i < 2; ++i) {
    if (object_frames[i] < 0 || object_frames[i] >= static_cast<int>(m.nframes))
      throw InputError("an object frame id is not a frame of the model");
    impl_->frames[i] = static_cast<pinocchio::FrameIndex>(object_frames[i]);
  }
  for (int iv : theta_)
    if (iv < 0 || iv >= m.nv) throw InputError("an actuated joint index is outside v");
  impl_->data = pinocchio::Data(m);
  impl_->J6.setZero(6, m.nv);
  J_.setZero(12, m.nv);
}

LawKinematics::~LawKinematics() = default;

int LawKinematics::nq() const { return impl_->model.nq; }
int LawKinematics::nv() const { return impl_->model.nv; }

void LawKinematics::object_jacobians(const Vector& q, Matrix& J) {
  auto& d = *impl_;
  pinocchio::computeJointJacobians(d.model, d.data, q);  // forward kinematics included
  J.resize(12, d.model.nv);
  for (int i = 0; i < 2; ++i) {
    d.J6.setZero();
    pinocchio::getFrameJacobian(d.model, d.data, d.frames[i], pinocchio::LOCAL_WORLD_ALIGNED,
                                d.J6);
    J.middleRows<6>(6 * i) = d.J6;
  }
}

void LawKinematics::position_jacobian(const Vector& q, Matrix& J0) {
  object_jacobians(q, J_);
  const long nt = static_cast<long>(theta_.size());
  J0.resize(12, nt);
  for (long k = 0; k < nt; ++k) {
    const auto c1 = J_.col(theta_[k]).head<6>();
    const auto c2 = J_.col(theta_[k]).tail<6>();
    J0.col(k).head<6>() = 0.5 * (c1 + c2);
    J0.col(k).tail<6>() = c1 - c2;
  }
}

void LawKinematics::task_jacobian(const Vector& q, Matrix& J) {
  position_jacobian(q, J);
  auto& d = *impl_;
  const Matrix3 R1 = pinocchio::updateFramePlacement(d.model, d.data, d.frames[0]).rotation();
  const Matrix3 R2 = pinocchio::updateFramePlacement(d.model, d.data, d.frames[1]).rotation();
  // absolute_rotation: R_a = R1 exp(log(R1^T R2) / 2) (flexarm.workspace)
  const Matrix3 R12 = R1.transpose() * R2;
  const Vector3 half = 0.5 * pinocchio::log3(R12);
  const Matrix3 R_a = R1 * pinocchio::exp3(half);
  J.middleRows<3>(6) = (R_a.transpose() * J.middleRows<3>(6)).eval();
  J.middleRows<3>(9) = (R_a.transpose() * J.middleRows<3>(9)).eval();
}

Vector LawKinematics::integrate(const Vector& q, const Vector& dv) const {
  return pinocchio::integrate(impl_->model, q, dv);
}

Vector LawKinematics::difference(const Vector& q0, const Vector& q1) const {
  return pinocchio::difference(impl_->model, q0, q1);
}

Vector LawKinematics::gravity_theta(const Vector& q) {
  auto& d = *impl_;
  const Vector& g = pinocchio::computeGeneralizedGravity(d.model, d.data, q);
  Vector out(static_cast<long>(theta_.size()));
  for (size_t k = 0; k < theta_.size(); ++k) out(static_cast<long>(k)) = g(theta_[k]);
  return out;
}

Matrix LawKinematics::mass_theta(const Vector& q) {
  auto& d = *impl_;
  pinocchio::crba(d.model, d.data, q);  // the upper triangle
  d.data.M.triangularView<Eigen::StrictlyLower>() = d.data.M.transpose();
  const long nt = static_cast<long>(theta_.size());
  Matrix out(nt, nt);
  for (long i = 0; i < nt; ++i)
    for (long j = 0; j < nt; ++j) out(i, j) = d.data.M(theta_[i], theta_[j]);
  return out;
}

}  // namespace flexarm_kernel
