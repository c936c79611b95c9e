// The task-space measurement of flexarm.control.hybrid at one control sample
// (SymmetricHybridController.measure and task_jacobian, paper eqs. 1-6, 26, 30)
// on the kernel's wrist sensors and kinematics, with the SVD of J_Dtheta. The
// law itself (eqs. 27-29) stays in Python, so that both paths share one
// implementation of it; the order of operations follows the Python code.
#include <algorithm>

#include <Eigen/SVD>
#include <pinocchio/spatial.hpp>

#include "kernel.hpp"

namespace flexarm_kernel {

TaskSample StepKernel::task_sample(const Vector& tau) {
  TaskSample out;
  task_sample_into(tau, out);
  return out;
}

void StepKernel::task_sample_into(const Vector& tau, TaskSample& out, bool with_svd) {
  Sensors& sens = sensors_;
  sense_into(tau, sens);
  Kinematics& kin = kin_;  // scratch (no allocations per sample)
  kinematics_into(kin);
  const std::array<Vector3, 2> grasp = grasp_translations();
  out.f_r = sens.f_r;
  // measure(): wrist wrenches to the stick tips (eq. 1), task forces (eq. 5).
  std::array<Vector6, 2> f_b;
  for (int i = 0; i < 2; ++i) {
    const Vector3 stick = -(kin.rotation[i] * grasp[i]);
    Vector6 f = sens.f_h.row(i).transpose();
    f.tail<3>() -= pinocchio::skew(stick) * f.head<3>();
    f_b[i] = f;
  }
  Vector& h = out.h;
  h.resize(12);
  h.head<6>() = f_b[0] + f_b[1];
  h.tail<6>() = 0.5 * (f_b[0] - f_b[1]);
  // workspace_position(): z = [p_a; log R_a; p_r; log(R1 R2^T)].
  const Matrix3& R1 = kin.rotation[0];
  const Matrix3& R2 = kin.rotation[1];
  const Matrix3 R12 = R1.transpose() * R2;
  const Vector3 half = 0.5 * pinocchio::log3(R12);
  const Matrix3 R_a = R1 * pinocchio::exp3(half);
  Vector& z = out.z;
  z.resize(12);
  z.segment<3>(0) = 0.5 * (kin.translation[0] + kin.translation[1]);
  z.segment<3>(3) = pinocchio::log3(R_a);
  z.segment<3>(6) = kin.translation[0] - kin.translation[1];
  const Matrix3 Rr = R1 * R2.transpose();
  z.segment<3>(9) = pinocchio::log3(Rr);
  for (int s = 6; s < 12; s += 3) {
    h.segment<3>(s) = (R_a.transpose() * h.segment<3>(s)).eval();
    z.segment<3>(s) = (R_a.transpose() * z.segment<3>(s)).eval();
  }
  // task_jacobian(): J = U^T diag(J_b1theta, J_b2theta), internal rows in Sigma_a (eq. 30).
  const auto& th = theta_indices();
  const long nt = static_cast<long>(th.size());
  Matrix& J = out.task_jacobian;
  J.resize(12, nt);
  for (long k = 0; k < nt; ++k) {
    const auto c1 = kin.J_object.col(th[k]).head<6>();
    const auto c2 = kin.J_object.col(th[k]).tail<6>();
    J.col(k).head<6>() = 0.5 * c1 + 0.5 * c2;
    J.col(k).tail<6>() = c1 - c2;
  }
  J.middleRows<3>(6) = (R_a.transpose() * J.middleRows<3>(6)).eval();
  J.middleRows<3>(9) = (R_a.transpose() * J.middleRows<3>(9)).eval();
  out.rotation_object_to_world = R_a;
  // Its SVD, for the law's pseudo-inverse (SymmetricHybridController._pinv).
  if (!with_svd) return;
  Eigen::JacobiSVD<Matrix>& svd = svd_;
  svd.compute(J, Eigen::ComputeThinU | Eigen::ComputeThinV);
  out.svd_U = svd.matrixU();
  out.svd_s = svd.singularValues();
  out.svd_Vt = svd.matrixV().transpose();
}

void StepKernel::record_sample(long k, double closure, const Vector& gain, const Vector& command,
                               const Vector& tau_ff, const SampleBuffers& b, bool with_svd) {
  const auto& th = theta_indices();
  const long nt = static_cast<long>(th.size());
  const long r = std::min<long>(12, nt);
  if (k < 0 || k >= b.rows) throw InputError("the sample index is outside the record arrays");
  if (gain.size() != nt || command.size() != nt || (tau_ff.size() && tau_ff.size() != nt))
    throw InputError("gain, command and tau_ff must have one entry per actuated joint");
  // The scenario's servo torque: gain * (command - v[theta]) (+ tau_ff), elementwise.
  const Vector& vel = v();
  Vector& tau = tau_;
  tau.resize(nt);
  for (long i = 0; i < nt; ++i) tau(i) = gain(i) * (command(i) - vel(th[i]));
  if (tau_ff.size()) tau += tau_ff;
  TaskSample& ts = sample_;
  task_sample_into(tau, ts, with_svd);
  Eigen::Map<Vector>(b.z + 12 * k, 12) = ts.z;
  Eigen::Map<Vector>(b.h + 12 * k, 12) = ts.h;
  Eigen::Map<Matrix3>(b.rotation + 9 * k) = ts.rotation_object_to_world;
  Eigen::Map<Vector>(b.f_r + 6 * k, 6) = ts.f_r;
  Eigen::Map<Vector>(b.q + nq() * k, nq()) = q();
  for (long i = 0; i < nt; ++i) b.v_theta[nt * k + i] = vel(th[i]);
  Eigen::Map<Vector>(b.tau + nt * k, nt) = tau;
  b.closure[k] = closure;
  Eigen::Map<Matrix>(b.J, 12, nt) = ts.task_jacobian;
  if (!with_svd) return;
  Eigen::Map<Matrix>(b.U, 12, r) = ts.svd_U;
  Eigen::Map<Vector>(b.s, r) = ts.svd_s;
  Eigen::Map<Matrix>(b.Vt, r, nt) = ts.svd_Vt;
}

}  // namespace flexarm_kernel
