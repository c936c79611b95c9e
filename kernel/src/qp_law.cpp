// The QP law compiled (see qp_law.hpp), step by step as QPHybridController.command.
#include "qp_law.hpp"

#include <algorithm>
#include <cmath>

#include <pinocchio/spatial.hpp>

namespace flexarm_kernel {

namespace {

constexpr double kUnbounded = 1e6;  // limits.UNBOUNDED_RATE [rad/s]
using RowMatrix3 = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;

double clip(double a, double lo, double hi) { return std::min(std::max(a, lo), hi); }

void check_size(const Vector& x, long n, const char* what) {
  if (x.size() != n)
    throw InputError(std::string("the QP law's ") + what + " has the wrong size");
}

}  // namespace

QPLaw::QPLaw(const QPLawConfig& config)
    : c_(config),
      kin_(config.model, config.object_frames, config.theta_idx_v),
      qp_(static_cast<long>(config.theta_idx_v.size()), config.eps_abs),
      predictor_(static_cast<long>(config.theta_idx_v.size()), config.eps_abs),
      xi_(Vector::Zero(12)) {
  const long nt = static_cast<long>(c_.theta_idx_v.size());
  for (const Vector* x : {&c_.rate_gain, &c_.force_gain, &c_.xi_gain, &c_.integral_gain,
                          &c_.selection, &c_.row_weights})
    check_size(*x, 12, "12-vectors");
  check_size(c_.servo_gain, nt, "servo_gain");
  if (static_cast<long>(c_.theta_idx_q.size()) != nt)
    throw InputError("the QP law's theta_idx_q has the wrong size");
  if (c_.rank < 1 || c_.rank > std::min<long>(12, nt))
    throw InputError("the QP law's rank is outside 1 .. min(12, n_theta)");
  for (const LimitSpec& lim : c_.limits) {
    if (lim.kind < 1 || lim.kind > 3) throw InputError("a limit's kind is not 1, 2 or 3");
    check_size(lim.a, nt, "limit bounds");
    check_size(lim.b, nt, "limit bounds");
  }
  if (c_.posture.active()) {
    check_size(c_.posture.gain, nt, "posture gain");
    check_size(c_.posture.q_nominal, kin_.nq(), "nominal posture");
  }
  inv_ = LawInverse{c_.rank, c_.damping, c_.singular_threshold};
  if (c_.retime) {
    check_size(c_.retimer.cap, nt, "re-timing cap");
    retimer_ = std::make_unique<PlanRetimer>(c_.retimer);
  }
}

Vector QPLaw::sample_torque(const Vector& q) {
  return c_.gravity ? kin_.gravity_theta(q) : Vector();
}

namespace {
/// Joint j's interval of one limit (limits.py's interval): velocity (kind 1), position as
/// a rate over the next sample (kind 2), effort through the servo (kind 3).
void limit_interval(const LimitSpec& lim, long j, const Vector& theta, const Vector& theta_dot,
                    const Vector& pre, double& l, double& u) {
  if (lim.kind == 1) {
    l = lim.a(j), u = lim.b(j);
  } else if (lim.kind == 2) {
    l = lim.gain * (lim.a(j) - theta(j)), u = lim.gain * (lim.b(j) - theta(j));
  } else {
    const double g = pre.size() ? pre(j) : 0.0;
    l = theta_dot(j) + (-lim.a(j) - g) / lim.b(j);
    u = theta_dot(j) + (lim.a(j) - g) / lim.b(j);
  }
}
}  // namespace

void QPLaw::box(const Vector& theta, const Vector& theta_dot, const Vector& pre,
                Box& out) const {
  const long n = theta.size();
  out.lo = Vector::Constant(n, -kUnbounded);
  out.hi = Vector::Constant(n, kUnbounded);
  out.lo_kind = Eigen::VectorXi::Zero(n);
  out.hi_kind = Eigen::VectorXi::Zero(n);
  for (const LimitSpec& lim : c_.limits) {
    for (long j = 0; j < n; ++j) {
      double l, u;
      limit_interval(lim, j, theta, theta_dot, pre, l, u);
      const double new_lo = clip(l, out.lo(j), out.hi(j));
      const double new_hi = clip(u, new_lo, out.hi(j));
      if (new_lo > out.lo(j)) out.lo_kind(j) = lim.kind;
      if (new_hi < out.hi(j)) out.hi_kind(j) = lim.kind;
      out.lo(j) = new_lo;
      out.hi(j) = new_hi;
    }
  }
}

bool QPLaw::inside(const Vector& theta, const Vector& theta_dot, const Vector& pre,
                   const Vector& c) const {
  const long n = c.size();
  bool velocity = false;
  for (const LimitSpec& lim : c_.limits) velocity = velocity || lim.kind == 1;
  if (!velocity)
    for (long j = 0; j < n; ++j)
      if (!(std::abs(c(j)) < kUnbounded)) return false;
  for (const LimitSpec& lim : c_.limits) {
    for (long j = 0; j < n; ++j) {
      double l, u;
      limit_interval(lim, j, theta, theta_dot, pre, l, u);
      if (!(l < c(j) && c(j) < u)) return false;  // a NaN fails
    }
  }
  return true;
}

double QPLaw::build(const QPSample& s, const Vector& c) {
  const long nt = c.size(), r_full = std::min<long>(12, nt);
  const Eigen::Map<const Matrix> J(s.b->J, 12, nt);
  const Eigen::Map<const Vector> sv(s.b->s, r_full);
  const Eigen::Map<const Matrix> Vt(s.b->Vt, r_full, nt);
  const int r = c_.rank;
  const double w = c_.posture_weight * sv(0) * sv(0);
  const Matrix WJ = c_.row_weights.asDiagonal() * J;
  const auto Vr = Vt.topRows(r);
  H_ = WJ.transpose() * WJ;
  H_.noalias() -= w * (Vr.transpose() * Vr);
  H_.diagonal().array() += w;
  H_ = (0.5 * (H_ + H_.transpose())).eval();
  g_ = -(H_ * c);
  const double s2 = sv(r - 1) * sv(r - 1);
  return r < nt ? std::min(s2, w) : s2;
}

Vector QPLaw::unconstrained(QPSample& s, Vector& force_part, double& pose_error) {
  const long nt = s.theta.size(), r_full = std::min<long>(12, nt);
  Vector ez(12), eh(12), rate(12), force(12);
  for (int i = 0; i < 12; ++i) ez(i) = s.z_d[i] - s.z[i];
  const RowMatrix3 E = pinocchio::exp3(Vector3(s.z_d[3], s.z_d[4], s.z_d[5]));
  const Eigen::Map<const Matrix3> R_a(s.rotation);
  const Matrix3 Rd = E * R_a.transpose();
  ez.segment<3>(3) = pinocchio::log3(Rd);  // eq. (28)'s orientation error
  for (int i = 0; i < 12; ++i) eh(i) = s.h_d[i] - s.h[i];
  rate = c_.rate_gain.cwiseProduct(ez);  // S K_zp e_z
  if (c_.velocity_feedforward)
    for (int i = 0; i < 12; ++i) rate(i) += c_.selection(i) * s.zdot[i];  // S zdot_d
  const Eigen::Map<const Matrix> U(s.b->U, 12, r_full);
  const Eigen::Map<const Vector> sv(s.b->s, r_full);
  const Eigen::Map<const Matrix> Vt(s.b->Vt, r_full, nt);
  Vector theta_z;
  pinv_apply(inv_, U, sv, Vt.transpose(), rate, theta_z);  // eq. (29)'s position part
  force = c_.force_gain.cwiseProduct(eh);
  if (c_.integral) {
    xi_ += c_.xi_gain.cwiseProduct(eh);
    force += c_.integral_gain.cwiseProduct(xi_);
  }
  const Eigen::Map<const Matrix> J(s.b->J, 12, nt);
  force_part = (J.transpose() * force).cwiseQuotient(c_.servo_gain);
  Vector cmd = theta_z + force_part;
  if (c_.posture.active()) cmd += posture_rate(c_.posture, kin_, s.q);
  pose_error = c_.selection.cwiseProduct(ez).norm();
  return cmd;
}

Vector QPLaw::predict(const QPSample& s, const Vector& x, const Vector& c_next) {
  const Vector theta_next = s.theta + c_.control_period * x;
  if (inside(theta_next, x, s.pre, c_next)) return c_next;
  Box b;
  box(theta_next, x, s.pre, b);
  build(s, c_next);
  const BoxResult& res = predictor_.solve(H_, g_, b.lo, b.hi);
  const Vector& y = res.solved ? res.x : c_next;
  return y.cwiseMax(b.lo).cwiseMin(b.hi);
}

void QPLaw::command(QPSample& s, Vector& x, Vector& ff, QPLogRow& row) {
  row = QPLogRow();
  if (retimer_ && s.k >= 0) {
    row.rate = retimer_->rate();
    retimer_->retime(kin_, s.q, s.z_d, s.zdot, s.zdot_next);
  }
  Vector force_part;
  const Vector c = unconstrained(s, force_part, row.pose_error);
  const long nt = c.size();
  if (!c_.always_solve && inside(s.theta, s.theta_dot, s.pre, c)) {
    x = c;  // the QP's exact minimiser
  } else {
    box(s.theta, s.theta_dot, s.pre, box_);
    const double lambda_min = build(s, c);
    const BoxResult& res = qp_.solve(H_, g_, box_.lo, box_.hi);
    long active = 0;
    if (res.solved) {
      x = res.x.cwiseMax(box_.lo).cwiseMin(box_.hi);
      const double scale = std::max(1.0, g_.cwiseAbs().maxCoeff());
      for (long j = 0; j < nt; ++j) {
        const bool beyond = c(j) < box_.lo(j) || c(j) > box_.hi(j);
        active += (std::abs(res.z(j)) > 1e3 * c_.eps_abs * scale) || beyond;
      }
    } else {
      x = c.cwiseMax(box_.lo).cwiseMin(box_.hi);
      for (long j = 0; j < nt; ++j) active += x(j) == box_.lo(j) || x(j) == box_.hi(j);
    }
    const Eigen::Map<const Matrix> J(s.b->J, 12, nt);
    row.task_rate_error = (J * (x - c)).norm();
    row.active = double(active);
    row.iterations = res.iterations;
    row.solved = res.solved ? 1.0 : 0.0;
    row.change = (x - c).cwiseAbs().maxCoeff();
    row.accuracy = std::sqrt(double(nt)) * c_.eps_abs / lambda_min;
  }
  ff.resize(0);
  if (!c_.inertia) return;
  const long r_full = std::min<long>(12, nt);
  const Eigen::Map<const Matrix> U(s.b->U, 12, r_full);
  const Eigen::Map<const Vector> sv(s.b->s, r_full);
  const Eigen::Map<const Matrix> Vt(s.b->Vt, r_full, nt);
  Vector planned;
  if (!planned_acceleration(inv_, kin_, U, sv, Vt.transpose(), c_.selection, s.q, s.v, s.zdot,
                            s.has_next ? s.zdot_next : nullptr, c_.control_period, planned))
    return;
  const double T = c_.control_period;
  const Vector acc = (predict(s, x, c + T * planned) - x) / T;  // qp_prediction.py
  ff = kin_.mass_theta(s.q) * acc;
}

}  // namespace flexarm_kernel
