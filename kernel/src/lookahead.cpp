// PlanRetimer compiled (see lookahead.hpp), in retiming.py's and lookahead.py's order.
#include "lookahead.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

namespace flexarm_kernel {

namespace {

constexpr double kMinRate = 0.05;  // retiming.MIN_RATE
constexpr double kInf = std::numeric_limits<double>::infinity();

/// min f vbar_j / |theta_dot_j| over the moving joints (retiming._rate, before its min with 1).
double rate_of(const Vector& cap, const Vector& need) {
  double out = kInf;
  for (long j = 0; j < need.size(); ++j)
    if (need(j) > 0) out = std::min(out, cap(j) / need(j));
  return out;
}

/// sqrt(lambda_min / lambda_max)(G) < t from the bounds on the Cholesky factor (lookahead._singular).
bool singular(const Matrix& G, const Eigen::LLT<Matrix>& llt, double t) {
  const long n = G.rows();
  const Matrix L_inv = llt.matrixL().solve(Matrix::Identity(n, n));
  if (!L_inv.allFinite()) return true;
  const double bound = 1.0 / (L_inv.squaredNorm() * G.trace());
  const double t2 = t * t;
  if (bound >= t2) return false;
  if (double(n * n) * bound < t2) return true;
  Eigen::SelfAdjointEigenSolver<Matrix> eig(G, Eigen::EigenvaluesOnly);
  const Vector& e = eig.eigenvalues();
  return std::sqrt(std::max(e(0), 0.0) / e(n - 1)) < t;
}

}  // namespace

Vector3 QuinticPlan::position(double t) const {
  const double tau = std::min(std::max((t - t0) / duration, 0.0), 1.0);
  const double s = tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau);
  return start + (goal - start) * s;
}

Vector3 QuinticPlan::velocity(double t) const {
  const double tau = (t - t0) / duration;
  if (tau <= 0.0 || tau >= 1.0) return Vector3::Zero();
  const double ds = 30.0 * tau * tau * (1.0 - tau) * (1.0 - tau) / duration;
  return (goal - start) * ds;
}

void PlanRetimer::reset() {
  tau_ = 0.0;
  rate_ = 1.0;
  rate_dot_ = 0.0;
  last_target_ = 1.0;
  have_path_ = false;
  age_ = 0;
  needs_.clear();
}

bool PlanRetimer::joint_rate(LawKinematics& kin, const Vector& q, const Vector3& p_dot,
                             Vector& out) {
  kin.position_jacobian(q, J0_);
  const Matrix& J = J0_;
  const bool wide = J.cols() >= 12;
  Vector b = Vector::Zero(12);
  for (int i = 0; i < 3; ++i) b(i) = spec_.selection3(i) * p_dot(i);
  G_ = wide ? Matrix(J * J.transpose()) : Matrix(J.transpose() * J);
  const double lambda = spec_.inverse.damping;
  if (lambda > 0) G_.diagonal().array() += lambda * lambda;
  Eigen::LLT<Matrix> llt(G_);
  if (llt.info() != Eigen::Success) return false;
  if (lambda == 0 && singular(G_, llt, spec_.inverse.singular_threshold)) return false;
  if (wide) {
    out = J.transpose() * llt.solve(b);
  } else {
    out = llt.solve(J.transpose() * b);
  }
  return out.allFinite();
}

void PlanRetimer::predict_path(LawKinematics& kin, const Vector& q0, const Vector& first) {
  const double h = spec_.horizon / spec_.steps;
  const int extra =
      static_cast<int>(std::ceil((spec_.refresh - 1) * spec_.control_period / h - 1e-9));
  needs_.assign(1, first.cwiseAbs());
  Vector joint = first, q = q0, v = Vector::Zero(kin.nv()), next;
  const auto& th = kin.theta();
  for (int i = 1; i <= spec_.steps + extra; ++i) {
    for (size_t k = 0; k < th.size(); ++k) v(th[k]) = joint(static_cast<long>(k));
    q = kin.integrate(q, h * v);
    if (!joint_rate(kin, q, spec_.plan.velocity(tau_ + i * h), next)) break;
    joint = next;
    needs_.push_back(joint.cwiseAbs());
  }
  path_tau_ = tau_;
  have_path_ = true;
  age_ = 0;
}

double PlanRetimer::rate_needed(LawKinematics& kin, const Vector& q) {
  Vector first;
  if (!joint_rate(kin, q, spec_.plan.velocity(tau_), first)) return 1.0;  // the law decides
  if (!have_path_ || age_ >= spec_.refresh) predict_path(kin, q, first);
  ++age_;
  const double h = spec_.horizon / spec_.steps;
  const double ahead = (tau_ - path_tau_) / h;
  const long lo = static_cast<long>(std::floor(ahead)) + 1;
  const long hi = std::min<long>(static_cast<long>(std::floor(spec_.steps + ahead + 1e-9)) + 1,
                                 static_cast<long>(needs_.size()));
  double window = kInf;
  for (long i = std::max<long>(lo, 0); i < hi; ++i)
    window = std::min(window, rate_of(spec_.cap, needs_[static_cast<size_t>(i)]));
  return std::min({std::min(rate_of(spec_.cap, first.cwiseAbs()), 1.0), std::min(window, 1.0),
                   1.0});
}

void PlanRetimer::retime(LawKinematics& kin, const Vector& q, double* z, double* zdot,
                         double* zdot_next) {
  const double T = spec_.control_period, w = spec_.bandwidth;
  const double target = rate_needed(kin, q);
  const double rate_ddot = w * w * (target - rate_) - 2.0 * w * rate_dot_;
  const double rate_next = std::min(1.0, std::max(kMinRate, rate_ + T * rate_dot_));
  const double tau_next = tau_ + T * rate_;
  const Vector3 p = spec_.plan.position(tau_);
  const Vector3 pd = rate_ * spec_.plan.velocity(tau_);
  const Vector3 pn = rate_next * spec_.plan.velocity(tau_next);
  for (int i = 0; i < 3; ++i) {
    z[i] = p(i);
    zdot[i] = pd(i);
    zdot_next[i] = pn(i);
  }
  for (int i = 3; i < 12; ++i) zdot[i] = zdot_next[i] = 0.0;
  tau_ = tau_next;
  rate_ = rate_next;
  rate_dot_ = rate_dot_ + T * rate_ddot;
  last_target_ = target;
}

}  // namespace flexarm_kernel
