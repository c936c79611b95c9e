// The physics step of flexarm.integrator.SemiImplicitEuler on Pinocchio's C++ library
// (the wrist-sensor solve and the kinematics are in sensors.cpp).
//
// One step (Delta t = dt):
//
//   (M + dt D + [dt^2 K]) v+ + A^T mu = M v + dt (L tau + L Lambda theta_c - K (e - e0) - h - g)
//   A v+ = -beta c(q) / dt,        q+ = q (+) dt v+
//
// with D the structural damping C (deflection block) and the servo gains Lambda
// (actuated joints), both implicit; the bracketed dt^2 K only with
// implicit_springs. URDF joint friction tau_f(theta_dot) enters linearised about
// the current velocity: D += dtau_f/dtheta_dot, f += tau_f + D theta_dot
// (flexarm.joint_dynamics.JointDynamics.linearization).
//
// StepSolver::Tree (the default) solves the step for dv = v+ - v,
//
//   H dv + A^T mu = dt f - (H - M) v,      A dv = -beta c(q) / dt - A v,
//
// directly: H factorised on the kinematic tree (tree.hpp, M never formed) and the
// Schur complement of the constraint rows (schur.hpp); per step one pass of
// Pinocchio's joint visitors (forward_pass: placements, world joint Jacobians,
// inertias, and the bias forces whose J^T sum is nle, which enters the solve as
// body forces), O(nv). StepSolver::ProxSuite is the earlier step: M from crba, the KKT
// system to ProxSuite's tolerance (kkt.cpp). The operations follow the Python
// code's order so that both paths agree to rounding.
#include "step_impl.hpp"

namespace flexarm_kernel {

StepKernel::StepKernel(const Config& config) : impl_(std::make_unique<Impl>(config)) {}
StepKernel::~StepKernel() = default;

int StepKernel::nq() const { return static_cast<int>(impl_->nq); }
int StepKernel::nv() const { return static_cast<int>(impl_->nv); }
int StepKernel::n_constraints() const { return static_cast<int>(impl_->m); }
std::string StepKernel::model_string() const { return save_model(impl_->model); }

void StepKernel::set_state(const Vector& q, const Vector& v) {
  Impl& s = *impl_;
  if (q.size() != s.nq || v.size() != s.nv) throw InputError("q or v has the wrong size");
  if (!q.allFinite() || !v.allFinite()) throw InputError("q and v must be finite");
  s.q = q;
  s.v = v;
  s.update();
}

const Vector& StepKernel::q() const { return impl_->q; }
const Vector& StepKernel::v() const { return impl_->v; }
Vector6 StepKernel::closure_error() const { return impl_->closure_now; }

Period StepKernel::advance(int n, const Vector& tau, const Vector& gain, const Vector& command) {
  Impl& s = *impl_;
  if (n < 0) throw InputError("n must be >= 0");
  if ((tau.size() && tau.size() != s.n_theta) || (gain.size() && gain.size() != s.n_theta) ||
      (command.size() && command.size() != s.n_theta))
    throw InputError("tau, gain and command must have one entry per actuated joint");
  Period out;
  out.impulse.setZero(s.m);
  for (int k = 0; k < n; ++k) {
    s.step(tau, gain, command);
    out.closure_last = s.closure_now.cwiseAbs().maxCoeff();
    out.closure_max = std::max(out.closure_max, out.closure_last);
    out.impulse = s.sol.multiplier;
    out.iterations = s.sol.iterations;
  }
  if (n == 0) out.closure_last = s.closure_now.cwiseAbs().maxCoeff();
  return out;
}

}  // namespace flexarm_kernel
