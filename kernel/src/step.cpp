// The physics step of flexarm.integrator.SemiImplicitEuler and the wrist-sensor
// solve of flexarm.dynamics.forward_dynamics, on Pinocchio's C++ library.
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
#include <cmath>

#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/spatial.hpp>

#include "kernel.hpp"
#include "kkt.hpp"
#include "model_io.hpp"
#include "schur.hpp"
#include "tree.hpp"

namespace flexarm_kernel {

namespace {
constexpr auto LWA = pinocchio::LOCAL_WORLD_ALIGNED;

Matrix3 skew(const Vector3& x) {
  Matrix3 S;
  S << 0.0, -x(2), x(1), x(2), 0.0, -x(0), -x(1), x(0), 0.0;
  return S;
}
}  // namespace

struct StepKernel::Impl {
  Config cfg;
  pinocchio::Model model;
  pinocchio::Data data;
  KKTSolver step_solver, sensor_solver;
  bool tree_mode = true;  // StepSolver::Tree
  TreeFactor tree;
  SchurKKT schur;
  bool m_current = false;     // M holds the mass matrix of the current state
  bool nle_current = false;   // nle holds the nonlinear effects of the current state
  bool pass_current = false;  // data holds forward_pass() of the current state
  long nv = 0, nq = 0, m = 0, n_theta = 0, n_e = 0;
  Vector q, v;
  Matrix M;
  Vector nle;
  std::array<Eigen::Matrix<double, 6, Eigen::Dynamic>, 2> J;
  std::array<pinocchio::SE3, 2> oMb;
  Vector d_struct;  // structural damping on the diagonal (uncoupled springs), or zero
  Matrix H_extra;   // dt C (coupled springs) + dt^2 K (implicit springs), as SemiImplicitEuler
  bool has_extra = false;
  // H_extra's nonzero entries (the tree step's H_extra v, O(nv) for the link models)
  std::vector<std::array<long, 2>> extra_at;
  std::vector<double> extra_value;
  // scratch
  Matrix H, A;
  Vector f, g, bvec, e, dq, Ke, dvec, q_next, zero_a;
  Vector6 closure_now = Vector6::Zero();  // c(q) of the current state
  bool a_current = false;
  KKTResult sol, sensor_sol;  // the step's and the wrist sensors' solutions (reused)

  explicit Impl(const Config& c)
      : cfg(c),
        step_solver(c.eps_abs, c.rank_tol, c.max_iter),
        sensor_solver(c.eps_abs, c.rank_tol, c.max_iter),
        tree_mode(c.step_solver == StepSolver::Tree),
        schur(c.rank_tol) {
    load_model(cfg.model, model);
    data = pinocchio::Data(model);
    nv = model.nv;
    nq = model.nq;
    m = static_cast<long>(cfg.constrained.size());
    n_theta = static_cast<long>(cfg.theta_idx_v.size());
    n_e = static_cast<long>(cfg.e_idx_v.size());
    check();
    J[0].setZero(6, nv);
    J[1].setZero(6, nv);
    M.setZero(nv, nv);
    A.setZero(m, nv);
    bvec.setZero(m);
    d_struct.setZero(nv);
    H_extra.setZero(nv, nv);
    // FlexibleModel.coupled: any off-diagonal entry in K_ee or C_ee.
    const bool coupled = !cfg.K_ee.isDiagonal(0.0) || !cfg.C_ee.isDiagonal(0.0);
    if (cfg.damping) {
      if (coupled) {
        for (long a = 0; a < n_e; ++a)
          for (long b = 0; b < n_e; ++b)
            H_extra(cfg.e_idx_v[a], cfg.e_idx_v[b]) += cfg.dt * cfg.C_ee(a, b);
      } else {
        for (long k = 0; k < n_e; ++k) d_struct(cfg.e_idx_v[k]) = cfg.C_ee(k, k);
      }
    }
    if (cfg.implicit_springs) {
      const double dt2 = cfg.dt * cfg.dt;
      for (long a = 0; a < n_e; ++a)
        for (long b = 0; b < n_e; ++b)
          H_extra(cfg.e_idx_v[a], cfg.e_idx_v[b]) += dt2 * cfg.K_ee(a, b);
    }
    has_extra = (H_extra.array() != 0.0).any();
    for (long j = 0; j < nv; ++j)
      for (long i = 0; i < nv; ++i)
        if (H_extra(i, j) != 0.0) {
          extra_at.push_back({i, j});
          extra_value.push_back(H_extra(i, j));
        }
    if (tree_mode) tree = TreeFactor(model, H_extra);
    q = pinocchio::neutral(model);
    v.setZero(nv);
    update();
  }

  void check() const {
    auto in_range = [](const std::vector<int>& idx, long hi, const char* name) {
      for (int i : idx)
        if (i < 0 || i >= hi) throw InputError(std::string(name) + " holds an index out of range");
    };
    in_range(cfg.constrained, 6, "constrained");
    in_range(cfg.theta_idx_v, nv, "theta_idx_v");
    in_range(cfg.e_idx_v, nv, "e_idx_v");
    in_range(cfg.e_idx_q, nq, "e_idx_q");
    for (int fid : cfg.object_frames)
      if (fid < 0 || fid >= static_cast<int>(model.nframes))
        throw InputError("object_frames holds a frame id out of range");
    if (cfg.e_idx_q.size() != cfg.e_idx_v.size() || cfg.K_ee.rows() != n_e ||
        cfg.K_ee.cols() != n_e || cfg.C_ee.rows() != n_e || cfg.C_ee.cols() != n_e ||
        cfg.e_rest.size() != n_e)
      throw InputError("K_ee, C_ee, e_rest and the index sets disagree in size");
    if (cfg.joint_damping.size() != cfg.joint_friction.size() ||
        (cfg.joint_damping.size() && cfg.joint_damping.size() != n_theta) ||
        !(cfg.friction_band > 0.0))
      throw InputError("joint_damping and joint_friction need one entry per actuated joint "
                       "(or none), friction_band > 0");
    if (!(cfg.dt > 0.0) || !(cfg.beta >= 0.0) || !(cfg.eps_abs > 0.0) || cfg.max_iter < 1)
      throw InputError("dt, eps_abs must be > 0, beta >= 0, max_iter >= 1");
  }

  // Pinocchio passes at (q, v), as flexarm.state.SystemState.update. The step
  // needs nle, the object-frame Jacobians and placements, and (ProxSuite step) M.
  // Tree step: forward_pass (tree.hpp: placements, world Jacobians and inertias,
  // bias forces), M and nle only when asked for (mass(), nonlinear(): the wrist
  // sensors and the checks). ProxSuite step: crba (world convention, which also fills
  // the joint Jacobians and placements) and nonLinearEffects give them bit for
  // bit as computeAllTerms does. The zero-acceleration bias of the wrist-sensor
  // solve (data.a) is computed only there (bias_accelerations()).
  void update() {
    if (tree_mode) {
      tree.forward_pass(model, data, q, v);
      pass_current = true;
      m_current = nle_current = false;
    } else {
      pinocchio::crba(model, data, q, pinocchio::Convention::WORLD);
      symmetric_mass_matrix();
      pinocchio::nonLinearEffects(model, data, q, v);
      nle = data.nle;
      nle_current = true;
    }
    a_current = false;
    for (int i = 0; i < 2; ++i) {
      const auto fid = static_cast<pinocchio::FrameIndex>(cfg.object_frames[i]);
      J[i].setZero();
      pinocchio::getFrameJacobian(model, data, fid, LWA, J[i]);
      oMb[i] = pinocchio::updateFramePlacement(model, data, fid);
    }
    closure_now = closure();
  }

  // nle of the current state (the tree step folds it into the solve as body forces).
  const Vector& nonlinear() {
    if (!nle_current) {
      pinocchio::nonLinearEffects(model, data, q, v);
      nle = data.nle;
      nle_current = true;
      pass_current = false;
    }
    return nle;
  }

  void symmetric_mass_matrix() {
    M = data.M;
    M.triangularView<Eigen::StrictlyLower>() = M.transpose().triangularView<Eigen::StrictlyLower>();
    m_current = true;
  }

  // The mass matrix of the current state (the tree step does not form it).
  const Matrix& mass() {
    if (!m_current) {
      pinocchio::crba(model, data, q, pinocchio::Convention::WORLD);
      symmetric_mass_matrix();
      pass_current = false;
    }
    return M;
  }

  // data.a (classical accelerations at zero ddq), as computeAllTerms leaves it.
  void bias_accelerations() {
    if (a_current) return;
    zero_a.setZero(nv);
    pinocchio::forwardKinematics(model, data, q, v, zero_a);
    a_current = true;
    pass_current = false;
  }

  Vector6 closure() const {
    Vector6 c;
    c.head<3>() = oMb[0].translation() - oMb[1].translation();
    const Matrix3 R = oMb[0].rotation() * oMb[1].rotation().transpose();
    c.tail<3>() = pinocchio::log3(R);
    return c;
  }

  void constraint_rows(const Vector6& rhs_full, Vector& rhs) {
    for (long k = 0; k < m; ++k) {
      const int d = cfg.constrained[k];
      A.row(k) = J[0].row(d) - J[1].row(d);
      rhs(k) = rhs_full(d);
    }
  }

  void deflection(Vector& out) const {
    out.resize(n_e);
    for (long k = 0; k < n_e; ++k) out(k) = q(cfg.e_idx_q[k]) - cfg.e_rest(k);
  }

  void step(const Vector& tau, const Vector& gain, const Vector& command) {
    const double dt = cfg.dt;
    // f = -nle; f[e] -= K (q_e - e0); f[th] += tau; f[th] += Lambda theta_c (the
    // tree step leaves -nle out of f: it enters the solve as the bodies' bias forces)
    if (tree_mode)
      f.setZero(nv);
    else
      f = -nle;
    deflection(e);
    Ke.noalias() = cfg.K_ee * e;  // FlexibleModel.elastic_force(e) = -K_ee e
    for (long k = 0; k < n_e; ++k) f(cfg.e_idx_v[k]) -= Ke(k);
    if (tau.size())
      for (long k = 0; k < n_theta; ++k) f(cfg.theta_idx_v[k]) += tau(k);
    dvec = d_struct;
    if (gain.size()) {
      for (long k = 0; k < n_theta; ++k) dvec(cfg.theta_idx_v[k]) += gain(k);
      if (command.size())
        for (long k = 0; k < n_theta; ++k) f(cfg.theta_idx_v[k]) += gain(k) * command(k);
    }
    if (cfg.joint_damping.size()) {
      // JointDynamics.linearization about v: D = c + F_c/v_b sech^2, tau_0 + D v.
      for (long k = 0; k < n_theta; ++k) {
        const int i = cfg.theta_idx_v[k];
        const double vk = v(i);
        const double c = cfg.joint_damping(k), Fc = cfg.joint_friction(k);
        const double th = std::tanh(vk / cfg.friction_band);
        const double torque = -c * vk - Fc * th;
        const double slope = c + (Fc / cfg.friction_band) * (1.0 - th * th);
        dvec(i) += slope;
        f(i) += torque + slope * vk;
      }
    }
    constraint_rows(closure_now, bvec);
    bvec *= (-cfg.beta / dt);
    if (tree_mode) {
      // H dv + A^T mu = dt f - (H - M) v, A dv = b - A v.
      // -dt nle = sum_i J_i^T (-dt of_i): the bodies' bias forces of forward_pass().
      if (!pass_current) tree.forward_pass(model, data, q, v);
      dvec *= dt;
      tree.factorize(data, dvec);
      auto& w = tree.body_forces();
      for (size_t i = 1; i < w.size(); ++i) w[i] = -dt * data.of[i].toVector();
      g.noalias() = dt * f;
      g -= dvec.cwiseProduct(v);
      for (size_t k = 0; k < extra_at.size(); ++k)
        g(extra_at[k][0]) -= extra_value[k] * v(extra_at[k][1]);
      bvec.noalias() -= A * v;
      schur.solve(tree, g, A, bvec, sol, true);
      v += sol.x;
    } else {
      H = M;
      H.diagonal() += dt * dvec;
      if (has_extra) H += H_extra;
      g.noalias() = M * v;
      g += dt * f;
      g = -g;
      step_solver.solve(H, g, A, bvec, sol);
      v = sol.x;
    }
    dq = v * dt;
    q_next.resize(nq);
    pinocchio::integrate(model, q, dq, q_next);
    q.swap(q_next);
    update();
  }
};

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

Sensors StepKernel::sense(const Vector& tau) {
  Sensors out;
  sense_into(tau, out);
  return out;
}

void StepKernel::sense_into(const Vector& tau, Sensors& out) {
  Impl& s = *impl_;
  if (tau.size() != s.n_theta) throw InputError("tau must have one entry per actuated joint");
  // generalized_force (flexarm.dynamics): -nle, springs and damping, tau.
  Vector f = -s.nonlinear();
  Vector e;
  s.deflection(e);
  Vector ve(s.n_e);
  for (long k = 0; k < s.n_e; ++k) ve(k) = s.v(s.cfg.e_idx_v[k]);
  Vector spring = -(s.cfg.K_ee * e);
  spring -= s.cfg.C_ee * ve;
  for (long k = 0; k < s.n_e; ++k) f(s.cfg.e_idx_v[k]) += spring(k);
  for (long k = 0; k < s.n_theta; ++k) f(s.cfg.theta_idx_v[k]) += tau(k);
  if (s.cfg.joint_damping.size())  // JointDynamics.torque at the current velocity
    for (long k = 0; k < s.n_theta; ++k) {
      const int i = s.cfg.theta_idx_v[k];
      const double vk = s.v(i);
      f(i) += -s.cfg.joint_damping(k) * vk -
              s.cfg.joint_friction(k) * std::tanh(vk / s.cfg.friction_band);
    }
  // A ddq = bias_2 - bias_1 (eq. 19)
  std::array<Vector6, 2> bias;
  s.bias_accelerations();
  for (int i = 0; i < 2; ++i)
    bias[i] = pinocchio::getFrameClassicalAcceleration(
                  s.model, s.data, static_cast<pinocchio::FrameIndex>(s.cfg.object_frames[i]), LWA)
                  .toVector();
  const Vector6 rhs = bias[1] - bias[0];
  Vector b(s.m);
  s.constraint_rows(rhs, b);
  const Vector g = -f;
  KKTResult& sol = s.sensor_sol;
  s.sensor_solver.solve(s.mass(), g, s.A, b, sol);
  out.ddq = sol.x;
  out.rank = sol.rank;
  out.f_r.setZero();
  for (long k = 0; k < s.m; ++k) out.f_r(s.cfg.constrained[k]) = sol.multiplier(k);
  // hand_wrenches (flexarm.dynamics): half of the object's Newton-Euler wrench +- f_r.
  const double m_half = 0.5 * s.cfg.object_mass;
  const Matrix3 I_half = 0.5 * s.cfg.object_inertia;
  const Vector3 g0 = s.model.gravity.linear();
  for (int i = 0; i < 2; ++i) {
    const double sign = i == 0 ? 1.0 : -1.0;
    const Vector6 acc = s.J[i] * sol.x + bias[i];
    const Vector6 twist = s.J[i] * s.v;
    const Matrix3& R = s.oMb[i].rotation();
    const Matrix3 Iw = R * I_half * R.transpose();
    const Vector3 w = twist.tail<3>();
    Vector6 fb;
    fb.head<3>() = m_half * (acc.head<3>() - g0) + sign * out.f_r.head<3>();
    fb.tail<3>() = Iw * acc.tail<3>() + skew(w) * (Iw * w) + sign * out.f_r.tail<3>();
    out.f_b.row(i) = fb.transpose();
    const Vector3 stick = -(R * s.cfg.grasp_translations[i]);
    Vector6 fh = fb;
    fh.tail<3>() += skew(stick) * fh.head<3>();
    out.f_h.row(i) = fh.transpose();
  }
}

Kinematics StepKernel::kinematics() const {
  const Impl& s = *impl_;
  Kinematics k;
  k.J_object.resize(12, s.nv);
  k.J_object.topRows<6>() = s.J[0];
  k.J_object.bottomRows<6>() = s.J[1];
  for (int i = 0; i < 2; ++i) {
    k.rotation[i] = s.oMb[i].rotation();
    k.translation[i] = s.oMb[i].translation();
  }
  return k;
}

const std::vector<int>& StepKernel::theta_indices() const { return impl_->cfg.theta_idx_v; }
std::array<Vector3, 2> StepKernel::grasp_translations() const {
  return impl_->cfg.grasp_translations;
}

Matrix StepKernel::mass_matrix() const { return impl_->mass(); }
Vector StepKernel::nonlinear_effects() const { return impl_->nonlinear(); }

void StepKernel::tree_factorize(const Vector& d) {
  Impl& s = *impl_;
  if (d.size() != s.nv || !d.allFinite()) throw InputError("d must be finite, one entry per v");
  if (!s.tree_mode) s.tree = TreeFactor(s.model, s.H_extra);
  s.tree.forward_pass(s.model, s.data, s.q, s.v);
  s.pass_current = true;
  s.tree.factorize(s.data, d);
}

Matrix StepKernel::tree_solve(const Matrix& R) {
  if (R.rows() != impl_->nv) throw InputError("R must have nv rows");
  Matrix X = R;
  impl_->tree.solve_in_place(X);
  return X;
}

void StepKernel::tree_kkt(const Vector& rhs, const Matrix& A, const Vector& b, Vector& x,
                          Vector& mu, int& rank) {
  Impl& s = *impl_;
  if (rhs.size() != s.nv || A.cols() != s.nv || b.size() != A.rows())
    throw InputError("rhs (nv,), A (m, nv) and b (m,) disagree in size");
  KKTResult r;
  SchurKKT kkt(s.cfg.rank_tol);
  kkt.solve(s.tree, rhs, A, b, r);
  x = r.x;
  mu = r.multiplier;
  rank = r.rank;
}

}  // namespace flexarm_kernel
