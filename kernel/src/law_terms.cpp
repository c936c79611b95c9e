// The QP law's inverse and terms (see law_terms.hpp), in the Python code's order.
#include "law_terms.hpp"

#include <cstdio>
#include <string>

#include <Eigen/SVD>

namespace flexarm_kernel {

void pinv_apply(const LawInverse& inv, const Eigen::Ref<const Matrix>& U, const Vector& s,
                const Eigen::Ref<const Matrix>& V, const Vector& b, Vector& out) {
  const long r_full = s.size();
  Vector w = U.transpose() * b;  // U^T b (r_full,)
  if (inv.damping > 0) {
    const double d2 = inv.damping * inv.damping;
    for (long j = 0; j < r_full; ++j) w(j) *= s(j) / (s(j) * s(j) + d2);
    out = V * w;
    return;
  }
  const int r = inv.rank;
  if (s(r - 1) < inv.singular_threshold * s(0)) {
    char msg[160];
    std::snprintf(msg, sizeof msg,
                  "J_Dtheta is singular: sigma_%d / sigma_1 = %.2e < %g (set damping > 0 for a "
                  "damped inverse)",
                  r, s(r - 1) / s(0), inv.singular_threshold);
    throw SingularError(msg);
  }
  for (long j = 0; j < r; ++j) w(j) /= s(j);
  out = V.leftCols(r) * w.head(r);
}

void pinv_apply(const LawInverse& inv, const Matrix& J, const Vector& b, Vector& out) {
  Eigen::JacobiSVD<Matrix> svd(J, Eigen::ComputeThinU | Eigen::ComputeThinV);
  pinv_apply(inv, svd.matrixU(), svd.singularValues(), svd.matrixV(), b, out);
}

Vector posture_rate(const PostureSpec& p, LawKinematics& kin, const Vector& q) {
  const auto& th = kin.theta();
  const long nt = static_cast<long>(th.size());
  Vector out = Vector::Zero(nt);
  const Vector diff = kin.difference(q, p.q_nominal);  // theta_n - theta on the manifold
  Vector err(nt);
  for (long k = 0; k < nt; ++k) err(k) = p.gain(k) * diff(th[k]);
  Matrix J_object;
  kin.object_jacobians(q, J_object);
  for (size_t a = 0; a < p.arm_v.size(); ++a) {
    const auto& cols = p.arm_cols[a];
    const auto& iv = p.arm_v[a];
    const long n = static_cast<long>(iv.size());
    Matrix J(6, n);
    Vector e(n);
    for (long k = 0; k < n; ++k) {
      J.col(k) = J_object.col(iv[k]).segment<6>(6 * p.arm_index[a]);
      e(k) = err(cols[k]);
    }
    // N = V_2 V_2^T, V_2 the right singular vectors beyond the nominal rank.
    Eigen::JacobiSVD<Matrix> svd(J, Eigen::ComputeFullV);
    const long r = p.arm_rank[a];
    const auto V2 = svd.matrixV().rightCols(n - r);
    const Vector rate = V2 * (V2.transpose() * e);
    for (long k = 0; k < n; ++k) out(cols[k]) = rate(k);
  }
  return out;
}

bool planned_acceleration(const LawInverse& inv, LawKinematics& kin,
                          const Eigen::Ref<const Matrix>& U, const Vector& s,
                          const Eigen::Ref<const Matrix>& V, const Vector& selection,
                          const Vector& q, const Vector& v, const double* zdot,
                          const double* zdot_next, double T, Vector& out) {
  if (zdot == nullptr || zdot_next == nullptr) return false;
  Vector now(12), nxt(12);
  for (int i = 0; i < 12; ++i) {
    now(i) = selection(i) * zdot[i];
    nxt(i) = selection(i) * zdot_next[i];
  }
  if (!((now.array() != 0.0).any() || (nxt.array() != 0.0).any())) return false;
  const Vector q_next = kin.integrate(q, T * v);
  Matrix J_next;
  kin.task_jacobian(q_next, J_next);
  Vector theta_now, theta_next;
  pinv_apply(inv, U, s, V, now, theta_now);
  pinv_apply(inv, J_next, nxt, theta_next);
  out = (theta_next - theta_now) / T;
  return true;
}

}  // namespace flexarm_kernel
